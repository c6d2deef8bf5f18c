//! Triangle meshes of URDF `<visual>` elements, read from STL (binary or ASCII, by
//! `stl_io`) and Wavefront OBJ files (by `tobj`; materials are not read): vertex positions
//! in the mesh file's own units and axes, and three vertex indices per triangle.

use std::io::{Cursor, Read};
use std::path::Path;

/// Largest mesh file read (bytes): 64 MiB.
pub const MAX_MESH_FILE_BYTES: u64 = 64 * 1024 * 1024;

/// An indexed triangle mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct TriangleMesh {
    /// Vertex positions, `x y z` per vertex.
    pub positions: Vec<f32>,
    /// Three vertex indices per triangle.
    pub indices: Vec<u32>,
}

impl TriangleMesh {
    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len() / 3
    }
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }
    /// Bytes the mesh takes in a replay (positions and indices, 4 bytes each).
    pub fn byte_size(&self) -> usize {
        4 * (self.positions.len() + self.indices.len())
    }
}

/// The mesh formats read, by file extension.
pub const MESH_EXTENSIONS: [&str; 2] = ["stl", "obj"];

/// Reads the mesh file at `path` (format by extension, see [`MESH_EXTENSIONS`]). The error
/// is one line in the user's terms: what could not be read and what is allowed.
pub fn read_mesh(path: &Path) -> Result<TriangleMesh, String> {
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    if !MESH_EXTENSIONS.contains(&extension.as_str()) {
        return Err(format!(
            "the format '.{extension}' is not read; allowed: {} (convert the mesh, e.g. a \
             COLLADA .dae file, to one of them)",
            MESH_EXTENSIONS.map(|e| format!(".{e}")).join(", ")
        ));
    }
    let bytes = read_bounded(path)?;
    let mesh = if extension == "stl" {
        stl_mesh(&bytes)?
    } else {
        obj_mesh(&bytes)?
    };
    check(&mesh)?;
    Ok(mesh)
}

fn read_bounded(path: &Path) -> Result<Vec<u8>, String> {
    let file =
        std::fs::File::open(path).map_err(|e| format!("cannot read '{}': {e}", path.display()))?;
    let mut bytes = Vec::new();
    file.take(MAX_MESH_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read '{}': {e}", path.display()))?;
    if bytes.len() as u64 > MAX_MESH_FILE_BYTES {
        return Err(format!(
            "'{}' is larger than {} MiB, the most a replay reads for one mesh (simplify it)",
            path.display(),
            MAX_MESH_FILE_BYTES / (1024 * 1024)
        ));
    }
    Ok(bytes)
}

fn stl_mesh(bytes: &[u8]) -> Result<TriangleMesh, String> {
    let mesh = stl_io::read_stl(&mut Cursor::new(bytes))
        .map_err(|e| format!("not a readable STL file: {e}"))?;
    let positions = mesh.vertices.iter().flat_map(|v| v.0).collect();
    let mut indices = Vec::with_capacity(3 * mesh.faces.len());
    for face in &mesh.faces {
        for &v in &face.vertices {
            indices.push(u32::try_from(v).map_err(|_| "more than 2^32 vertices".to_string())?);
        }
    }
    Ok(TriangleMesh { positions, indices })
}

fn obj_mesh(bytes: &[u8]) -> Result<TriangleMesh, String> {
    let (models, _materials) =
        tobj::load_obj_buf(&mut Cursor::new(bytes), &tobj::GPU_LOAD_OPTIONS, |_| {
            Ok(Default::default())
        })
        .map_err(|e| format!("not a readable OBJ file: {e}"))?;
    let mut positions = Vec::new();
    let mut indices = Vec::new();
    for model in models {
        let base = u32::try_from(positions.len() / 3)
            .map_err(|_| "more than 2^32 vertices".to_string())?;
        positions.extend_from_slice(&model.mesh.positions);
        indices.extend(model.mesh.indices.iter().map(|i| i + base));
    }
    Ok(TriangleMesh { positions, indices })
}

fn check(mesh: &TriangleMesh) -> Result<(), String> {
    if mesh.triangle_count() == 0 {
        return Err("the mesh has no triangle".into());
    }
    if mesh.positions.iter().any(|x| !x.is_finite()) {
        return Err("a vertex coordinate is not a finite number".into());
    }
    let n = mesh.vertex_count() as u32;
    if mesh.indices.iter().any(|&i| i >= n) {
        return Err(format!("a triangle names a vertex beyond the {n} vertices"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str, bytes: &[u8]) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("iorac-view-mesh-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    }

    const TETRA_STL: &str = "solid t
facet normal 0 0 -1
 outer loop
  vertex 0 0 0
  vertex 0 1 0
  vertex 1 0 0
 endloop
endfacet
facet normal 0 -1 0
 outer loop
  vertex 0 0 0
  vertex 1 0 0
  vertex 0 0 1
 endloop
endfacet
facet normal -1 0 0
 outer loop
  vertex 0 0 0
  vertex 0 0 1
  vertex 0 1 0
 endloop
endfacet
facet normal 1 1 1
 outer loop
  vertex 1 0 0
  vertex 0 1 0
  vertex 0 0 1
 endloop
endfacet
endsolid t
";

    #[test]
    fn an_ascii_stl_tetrahedron_has_four_shared_vertices() {
        let mesh = read_mesh(&temp("t.stl", TETRA_STL.as_bytes())).unwrap();
        assert_eq!(mesh.triangle_count(), 4);
        assert_eq!(
            mesh.vertex_count(),
            4,
            "the STL reader merges equal vertices"
        );
        let mut corners: Vec<[f32; 3]> = mesh
            .positions
            .chunks(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        corners.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert_eq!(
            corners,
            [[0., 0., 0.], [0., 0., 1.], [0., 1., 0.], [1., 0., 0.]]
        );
    }

    #[test]
    fn an_obj_quad_is_two_triangles() {
        let obj = "v 0 0 0\nv 2 0 0\nv 2 3 0\nv 0 3 0\nf 1 2 3 4\n";
        let mesh = read_mesh(&temp("q.obj", obj.as_bytes())).unwrap();
        assert_eq!(mesh.triangle_count(), 2);
        assert_eq!(mesh.vertex_count(), 4);
        assert_eq!(&mesh.positions[6..9], &[2.0, 3.0, 0.0]);
    }

    #[test]
    fn unsupported_empty_and_missing_meshes_are_errors() {
        let e = read_mesh(&temp("m.dae", b"<COLLADA/>")).unwrap_err();
        assert!(
            e.contains("'.dae' is not read") && e.contains(".stl, .obj"),
            "{e}"
        );
        let e = read_mesh(&temp("e.obj", b"# nothing\n")).unwrap_err();
        assert!(e.contains("no triangle"), "{e}");
        let e = read_mesh(Path::new("/nonexistent/x.stl")).unwrap_err();
        assert!(e.starts_with("cannot read"), "{e}");
        let e = read_mesh(&temp("bad.stl", b"solid x\nfacet garbage\n")).unwrap_err();
        assert!(e.contains("STL"), "{e}");
    }
}
