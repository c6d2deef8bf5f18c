//! The `<visual>` elements of a URDF description (read with `urdf-rs`; the dynamics crate
//! reads only the kinematics and inertias): per link, the origin of each visual in the link
//! frame, its geometry (box, cylinder, capsule, sphere, or a mesh file read by
//! [`crate::mesh`]) and its colour.
//!
//! Mesh file names are resolved as ROS tools do, without a ROS installation:
//! `package://<pkg>/<rest>` is `<dir>/<pkg>/<rest>` for the first directory `<dir>` from
//! the URDF's own directory upwards that holds `<pkg>`, else `<rest>` beside the URDF;
//! `file://<path>` is `<path>`; any other name is relative to the URDF's directory.

use std::path::{Path, PathBuf};

use iorac_dynamics::input::{read_text_file, MAX_URDF_BYTES};
use iorac_dynamics::urdf::rotation_from_rpy;
use iorac_dynamics::Pose;
use nalgebra::Vector3;
use serde::Serialize;

use crate::error::{Result, ViewError};
use crate::mesh::{read_mesh, TriangleMesh};

/// A primitive shape in the conventions of URDF: centred on its origin, cylinders and
/// capsules along the local z axis (serialised with its `kind` for the page).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Primitive {
    /// A box of these side lengths (m).
    Box {
        /// Side lengths along x, y, z.
        size: [f64; 3],
    },
    /// A cylinder along z.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Length (m).
        length: f64,
    },
    /// A capsule along z (a cylinder of `length` with hemispherical ends).
    Capsule {
        /// Radius (m).
        radius: f64,
        /// Length of the cylindrical part (m).
        length: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
}

/// The shape of a visual.
#[derive(Clone, Debug, PartialEq)]
pub enum Geometry {
    /// A box, cylinder, capsule or sphere.
    Primitive(Primitive),
    /// A triangle mesh scaled per axis.
    Mesh {
        /// The `filename` attribute as written.
        filename: String,
        /// The file it was read from.
        path: PathBuf,
        /// The triangles.
        mesh: TriangleMesh,
        /// Scale per axis (URDF `scale`, default 1 1 1).
        scale: [f64; 3],
    },
}

/// One `<visual>` of a link.
#[derive(Clone, Debug, PartialEq)]
pub struct Visual {
    /// The link.
    pub link: String,
    /// Its index among the link's visuals.
    pub index: usize,
    /// Placement of the geometry in the link frame.
    pub origin: Pose,
    /// The geometry.
    pub geometry: Geometry,
    /// RGBA colour of its material, when it has one.
    pub color: Option<[f64; 4]>,
}

/// The visuals of a URDF document and its root link (the world).
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfVisuals {
    /// The link that is no joint's child (`None` if there is not exactly one).
    pub root_link: Option<String>,
    /// Every `<visual>`, links in file order.
    pub visuals: Vec<Visual>,
}

/// The URDF a model description builds on: the file itself for a `.urdf`, the `urdf` key of
/// a TOML model description (relative to it), or `None` (no URDF, so no visuals).
pub fn urdf_of_model_source(source: &Path) -> Result<Option<PathBuf>> {
    let is_urdf = source
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("urdf"));
    if is_urdf {
        return Ok(Some(source.to_path_buf()));
    }
    let text = read_text_file(source, iorac_dynamics::input::MAX_MODEL_FILE_BYTES)
        .map_err(|m| ViewError::input(source, m))?;
    let file = iorac_dynamics::model_file::parse_model_file(&text, &source.display().to_string())
        .map_err(|e| ViewError::input(source, e.to_string()))?;
    let dir = source.parent().unwrap_or_else(|| Path::new("."));
    Ok(file.urdf.map(|u| dir.join(u)))
}

/// Every `<visual>` of the URDF at `urdf`, links in file order, meshes read.
pub fn read_visuals(urdf: &Path) -> Result<UrdfVisuals> {
    let text = read_text_file(urdf, MAX_URDF_BYTES).map_err(|m| ViewError::input(urdf, m))?;
    let robot = urdf_rs::read_from_string(&text)
        .map_err(|e| ViewError::input(urdf, format!("not a readable URDF document: {e}")))?;
    let dir = urdf.parent().unwrap_or_else(|| Path::new("."));
    let mut out = Vec::new();
    for link in &robot.links {
        for (index, v) in link.visual.iter().enumerate() {
            let bad = |message: String| {
                ViewError::input(
                    urdf,
                    format!("link '{}', visual {}: {message}", link.name, index + 1),
                )
            };
            let [x, y, z] = v.origin.xyz.0;
            let [roll, pitch, yaw] = v.origin.rpy.0;
            if ![x, y, z, roll, pitch, yaw].iter().all(|a| a.is_finite()) {
                return Err(bad("<origin> xyz and rpy must be finite numbers".into()));
            }
            let origin = Pose::new(rotation_from_rpy(roll, pitch, yaw), Vector3::new(x, y, z));
            let positive = |what: &str, value: f64| {
                if value.is_finite() && value > 0.0 {
                    Ok(value)
                } else {
                    Err(bad(format!("{what} is {value}; it must be a number > 0")))
                }
            };
            let geometry = match &v.geometry {
                urdf_rs::Geometry::Box { size } => Geometry::Primitive(Primitive::Box {
                    size: [
                        positive("box size x", size.0[0])?,
                        positive("box size y", size.0[1])?,
                        positive("box size z", size.0[2])?,
                    ],
                }),
                urdf_rs::Geometry::Cylinder { radius, length } => {
                    Geometry::Primitive(Primitive::Cylinder {
                        radius: positive("cylinder radius", *radius)?,
                        length: positive("cylinder length", *length)?,
                    })
                }
                urdf_rs::Geometry::Capsule { radius, length } => {
                    Geometry::Primitive(Primitive::Capsule {
                        radius: positive("capsule radius", *radius)?,
                        length: positive("capsule length", *length)?,
                    })
                }
                urdf_rs::Geometry::Sphere { radius } => Geometry::Primitive(Primitive::Sphere {
                    radius: positive("sphere radius", *radius)?,
                }),
                urdf_rs::Geometry::Mesh { filename, scale } => {
                    let scale = scale.map_or([1.0; 3], |s| s.0);
                    if !scale.iter().all(|s| s.is_finite() && *s != 0.0) {
                        return Err(bad(format!(
                            "mesh scale {scale:?} must be three finite non-zero numbers"
                        )));
                    }
                    let mesh_error = |message: String| ViewError::Mesh {
                        urdf: urdf.to_path_buf(),
                        link: link.name.clone(),
                        filename: filename.clone(),
                        message,
                    };
                    let path = resolve_mesh(filename, dir).map_err(mesh_error)?;
                    let mesh = read_mesh(&path).map_err(mesh_error)?;
                    Geometry::Mesh {
                        filename: filename.clone(),
                        path,
                        mesh,
                        scale,
                    }
                }
            };
            let color = v
                .material
                .as_ref()
                .and_then(|m| {
                    m.color.clone().or_else(|| {
                        robot
                            .materials
                            .iter()
                            .find(|g| g.name == m.name)
                            .and_then(|g| g.color.clone())
                    })
                })
                .map(|c| c.rgba.0)
                .filter(|c| c.iter().all(|x| x.is_finite()));
            out.push(Visual {
                link: link.name.clone(),
                index,
                origin,
                geometry,
                color,
            });
        }
    }
    let roots: Vec<&str> = robot
        .links
        .iter()
        .filter(|l| !robot.joints.iter().any(|j| j.child.link == l.name))
        .map(|l| l.name.as_str())
        .collect();
    Ok(UrdfVisuals {
        root_link: (roots.len() == 1).then(|| roots[0].to_string()),
        visuals: out,
    })
}

/// The file a mesh `filename` names (module documentation), which must exist.
pub fn resolve_mesh(filename: &str, urdf_dir: &Path) -> std::result::Result<PathBuf, String> {
    let candidates: Vec<PathBuf> = if let Some(rest) = filename.strip_prefix("package://") {
        let (package, inside) = rest.split_once('/').unwrap_or((rest, ""));
        let mut c: Vec<PathBuf> = urdf_dir
            .ancestors()
            .map(|d| d.join(package).join(inside))
            .collect();
        c.push(urdf_dir.join(inside));
        c
    } else if let Some(path) = filename.strip_prefix("file://") {
        vec![PathBuf::from(path)]
    } else if filename.contains("://") {
        return Err(
            "only package://, file:// and plain file names are allowed (a replay reads no network)"
                .into(),
        );
    } else {
        vec![urdf_dir.join(filename)]
    };
    candidates
        .iter()
        .find(|p| p.is_file())
        .cloned()
        .ok_or_else(|| {
            format!(
                "no such file; looked for {}",
                candidates
                    .iter()
                    .map(|p| format!("'{}'", p.display()))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("iorac-view-vis-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// A URDF of one link with one visual of `geometry`, in its own directory.
    fn one_visual(name: &str, geometry: &str) -> PathBuf {
        let urdf = dir(name).join("r.urdf");
        let text = format!(
            r#"<robot name="r"><link name="base"><visual><geometry>{geometry}</geometry></visual></link></robot>"#
        );
        std::fs::write(&urdf, text).unwrap();
        urdf
    }

    const CUBE_OBJ: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n";

    #[test]
    fn primitives_meshes_origins_and_colours_are_read() {
        let d = dir("read");
        std::fs::create_dir_all(d.join("pkg/meshes")).unwrap();
        std::fs::write(d.join("pkg/meshes/tri.obj"), CUBE_OBJ).unwrap();
        std::fs::create_dir_all(d.join("robot")).unwrap();
        let urdf = d.join("robot/r.urdf");
        std::fs::write(
            &urdf,
            r#"<robot name="r">
  <material name="red"><color rgba="1 0 0 1"/></material>
  <link name="base">
    <visual><origin xyz="0 0 0.5" rpy="0 0 1.5707963267948966"/>
      <geometry><box size="0.1 0.2 0.3"/></geometry><material name="red"/></visual>
    <visual><geometry><mesh filename="package://pkg/meshes/tri.obj" scale="2 2 2"/></geometry></visual>
  </link>
  <link name="tip"><visual><geometry><cylinder radius="0.02" length="0.3"/></geometry></visual></link>
  <joint name="j" type="revolute"><parent link="base"/><child link="tip"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"#,
        )
        .unwrap();
        let all = read_visuals(&urdf).unwrap();
        assert_eq!(all.root_link.as_deref(), Some("base"));
        let v = all.visuals;
        assert_eq!(v.len(), 3);
        assert_eq!((v[0].link.as_str(), v[0].index), ("base", 0));
        assert_eq!(
            v[0].geometry,
            Geometry::Primitive(Primitive::Box {
                size: [0.1, 0.2, 0.3]
            })
        );
        assert_eq!(v[0].color, Some([1.0, 0.0, 0.0, 1.0]));
        assert!((v[0].origin.translation - Vector3::new(0.0, 0.0, 0.5)).norm() < 1e-15);
        // Yaw of 90 degrees maps x to y.
        assert!((v[0].origin.rotation * Vector3::x() - Vector3::y()).norm() < 1e-15);
        match &v[1].geometry {
            Geometry::Mesh {
                mesh, scale, path, ..
            } => {
                assert_eq!(mesh.triangle_count(), 1);
                assert_eq!(*scale, [2.0; 3]);
                assert!(path.ends_with("pkg/meshes/tri.obj"), "{}", path.display());
            }
            g => panic!("expected a mesh, got {g:?}"),
        }
        assert_eq!(v[2].link, "tip");
        assert_eq!(v[2].color, None);
    }

    #[test]
    fn missing_and_remote_meshes_are_errors_naming_link_and_file() {
        let urdf = one_visual("missing", r#"<mesh filename="meshes/gone.stl"/>"#);
        let e = read_visuals(&urdf).unwrap_err().to_string();
        assert!(
            e.contains("link 'base'")
                && e.contains("mesh 'meshes/gone.stl'")
                && e.contains("no such file"),
            "{e}"
        );
        let e = resolve_mesh("https://example.invalid/x.stl", urdf.parent().unwrap()).unwrap_err();
        assert!(e.contains("reads no network"), "{e}");
    }

    #[test]
    fn a_model_file_names_its_urdf_relative_to_itself() {
        let d = dir("toml");
        let toml = d.join("m.toml");
        std::fs::write(&toml, "urdf = \"robots/arm.urdf\"\n").unwrap();
        assert_eq!(
            urdf_of_model_source(&toml).unwrap(),
            Some(d.join("robots/arm.urdf"))
        );
        std::fs::write(&toml, "gravity = [0.0, 0.0, -9.81]\n").unwrap();
        assert_eq!(urdf_of_model_source(&toml).unwrap(), None);
        let urdf = d.join("x.URDF");
        assert_eq!(urdf_of_model_source(&urdf).unwrap(), Some(urdf.clone()));
        std::fs::write(&toml, "urdf = 3\n").unwrap();
        let e = urdf_of_model_source(&toml).unwrap_err().to_string();
        assert!(e.contains("m.toml"), "{e}");
    }

    #[test]
    fn a_non_positive_primitive_is_an_error() {
        let urdf = one_visual("bad", r#"<sphere radius="-1"/>"#);
        let e = read_visuals(&urdf).unwrap_err().to_string();
        assert!(
            e.contains("link 'base', visual 1: sphere radius is -1"),
            "{e}"
        );
    }
}
