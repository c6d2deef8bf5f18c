//! The replay in a real browser: Debian's Chromium, headless, driven by `web/test/drive.mjs`
//! (playwright-core). Needs `/usr/bin/chromium` (or `CHROMIUM`) and `npm ci` in
//! `crates/iorac-view/web`, so the tests are ignored by default; `.ci/run` runs them with
//! `cargo test -p iorac-view --release --test browser -- --ignored`.
//!
//! * Fig. 2: the page opens from disk with no network request, has one body object per body
//!   and one tetrahedron per paper-body block; at t = 100 s on the slider every body, frame
//!   and capsule tip of the scene graph is where the forward kinematics of the CSV row at
//!   t = 100 s puts it (1e-6 m), and so are the tetrahedron's vertices; the 3D view's
//!   screenshot is not blank.
//! * A URDF with meshes of its own (`tests/data/mesh_arm`: STL and OBJ, scaled, offset,
//!   on moving, merged and world links): every visual is at its link frame composed with its
//!   `<origin>`, and every vertex of each mesh is where that pose puts the file's vertex.

use std::path::{Path, PathBuf};
use std::process::Command;

use iorac_dynamics::urdf::rotation_from_rpy;
use iorac_dynamics::{forward_kinematics, frame_pose, Data, Model, Pose};
use iorac_sim::runner::{run_all, RunOutput};
use iorac_sim::scenario::RunDescription;
use iorac_sim::warmup::WarmupCache;
use nalgebra::{Matrix3, Vector3};
use serde_json::Value;

mod common;
use common::root;

fn scratch(name: &str) -> PathBuf {
    common::scratch("browser", name)
}

/// The distance from `p` to the nearest of `points`.
fn nearest(points: &[Vector3<f64>], p: &Vector3<f64>) -> f64 {
    points
        .iter()
        .map(|x| (x - p).norm())
        .fold(f64::INFINITY, f64::min)
}

/// Points `[[x, y, z], ..]` of the page's report.
fn points(v: &Value) -> Vec<Vector3<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| {
            Vector3::new(
                p[0].as_f64().unwrap(),
                p[1].as_f64().unwrap(),
                p[2].as_f64().unwrap(),
            )
        })
        .collect()
}

/// Runs `scenario`, writes its CSV and its replay into `dir`.
fn run_and_replay(scenario: &Path, dir: &Path) -> (RunDescription, Vec<RunOutput>, PathBuf) {
    let d = iorac_sim::scenario::load(scenario, None).unwrap();
    let runs = run_all(&d, 1, &WarmupCache::new(), &|_, _, _| {}).unwrap();
    iorac_sim::output::write_data(&d, &runs, &[], dir).unwrap();
    let page = iorac_view::write_replay(&d, &runs, dir).unwrap();
    (d, runs, page)
}

/// What the page reported (`web/test/drive.mjs`).
struct Report {
    json: Value,
    view_shot: PathBuf,
    plot_shot: PathBuf,
}

fn drive(page: &Path, seek: f64, dir: &Path) -> Report {
    let web = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("web");
    assert!(
        web.join("node_modules/playwright-core").is_dir(),
        "run `npm ci` in {} first",
        web.display()
    );
    let view_shot = dir.join("view.png");
    let plot_shot = dir.join("plot.png");
    let output = Command::new("node")
        .current_dir(&web)
        .arg("test/drive.mjs")
        .args(["--html", &page.display().to_string()])
        .args(["--seek", &seek.to_string()])
        .args(["--page-shot", &dir.join("page.png").display().to_string()])
        .args(["--view-shot", &view_shot.display().to_string()])
        .args(["--plot-shot", &plot_shot.display().to_string()])
        .output()
        .expect("node runs");
    assert!(
        output.status.success(),
        "drive.mjs failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let json: Value = serde_json::from_slice(&output.stdout).expect("drive.mjs prints JSON");
    assert_eq!(json["pageError"], Value::Null, "{}", json["pageError"]);
    assert_eq!(json["errors"], serde_json::json!([]), "page errors");
    assert_eq!(
        json["requests"],
        serde_json::json!([]),
        "the page asked the network"
    );
    let played = json["played"].as_f64().unwrap();
    assert!(
        played > 0.1 && played < 5.0,
        "0.7 s of play at 1x moved the replay by {played} s"
    );
    Report {
        json,
        view_shot,
        plot_shot,
    }
}

fn objects<'a>(r: &'a Report, kind: &str) -> Vec<&'a Value> {
    r.json["objects"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|o| o["kind"] == kind)
        .collect()
}

/// Rotation, translation and per-axis scale of a three.js world matrix (column-major).
fn decompose(o: &Value) -> (Matrix3<f64>, Vector3<f64>, Vector3<f64>) {
    let e: Vec<f64> = o["matrix"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let columns = Matrix3::new(e[0], e[4], e[8], e[1], e[5], e[9], e[2], e[6], e[10]);
    let scale = Vector3::new(
        columns.column(0).norm(),
        columns.column(1).norm(),
        columns.column(2).norm(),
    );
    let rotation = Matrix3::from_columns(&[
        columns.column(0) / scale[0],
        columns.column(1) / scale[1],
        columns.column(2) / scale[2],
    ]);
    (rotation, Vector3::new(e[12], e[13], e[14]), scale)
}

fn assert_pose(what: &str, o: &Value, expected: &Pose) {
    let (r, t, _) = decompose(o);
    let dt = (t - expected.translation).norm();
    assert!(
        dt < 1e-6,
        "{what}: position off by {dt:e} m ({t:?} vs {:?})",
        expected.translation
    );
    let dr = (r - expected.rotation).norm();
    assert!(dr < 1e-6, "{what}: rotation off by {dr:e}");
}

/// The row of `csv` at time `t` exactly: column names and values, read as plain text.
fn csv_row(csv: &Path, t: f64) -> (Vec<String>, Vec<f64>) {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let row = lines
        .map(|l| {
            l.split(',')
                .map(|x| x.parse::<f64>().unwrap())
                .collect::<Vec<f64>>()
        })
        .find(|r| r[0] == t)
        .unwrap_or_else(|| panic!("no CSV row at t = {t}"));
    (header, row)
}

fn coordinates_at(model: &Model, variant: &str, header: &[String], row: &[f64]) -> Vec<f64> {
    model
        .coordinate_names()
        .iter()
        .map(|c| {
            let name = format!("{variant}.q.{c}");
            row[header.iter().position(|h| *h == name).unwrap()]
        })
        .collect()
}

/// The background of the 3D view (`assets/replay.js`).
const VIEW_BACKGROUND: [u8; 3] = [0xe9, 0xed, 0xf1];

/// A screenshot is not blank: many pixels differ from the background and from
/// each other.
fn assert_not_blank(png_path: &Path, background: [u8; 3]) {
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(png_path).unwrap(),
    ));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    let pixels: Vec<&[u8]> = buf[..info.buffer_size()].chunks(channels).collect();
    let differing = pixels
        .iter()
        .filter(|p| p.iter().zip(background).any(|(a, b)| a.abs_diff(b) > 8))
        .count();
    let mut colours: Vec<[u8; 3]> = pixels.iter().map(|p| [p[0], p[1], p[2]]).collect();
    colours.sort_unstable();
    colours.dedup();
    let share = differing as f64 / pixels.len() as f64;
    assert!(
        share > 0.02 && colours.len() > 50,
        "{}: blank-looking ({:.2}% non-background pixels, {} colours)",
        png_path.display(),
        100.0 * share,
        colours.len()
    );
    println!(
        "{}: {}x{}, {:.1}% non-background pixels, {} colours",
        png_path.display(),
        info.width,
        info.height,
        100.0 * share,
        colours.len()
    );
}

#[test]
#[ignore = "needs Chromium and `npm ci` in crates/iorac-view/web (run by .ci/run)"]
fn fig2_replay_matches_the_kinematics_of_the_csv_at_100_s() {
    let dir = scratch("fig2");
    let (d, _runs, page) = run_and_replay(&root().join("scenarios/fig2.toml"), &dir);
    let bytes = std::fs::metadata(&page).unwrap().len();
    assert!(bytes < 20_000_000, "the 300 s replay has {bytes} bytes");
    let r = drive(&page, 100.0, &dir);
    println!(
        "fig2 replay: {:.2} MB, first frame {:.0} ms after navigation start (ms: {})",
        bytes as f64 / 1e6,
        r.json["firstFrameMs"].as_f64().unwrap(),
        r.json["timings"]
    );
    assert_eq!(
        r.json["time"].as_f64(),
        Some(100.0),
        "the slider moved the replay to 100 s"
    );

    let model = &d.plant.model;
    let bodies = objects(&r, "body");
    assert_eq!(bodies.len(), model.nbodies(), "one object per body");
    let paper_bodies = d
        .controller
        .blocks
        .iter()
        .filter(|b| b.tetrahedron_vertices().is_some())
        .count();
    assert_eq!(paper_bodies, 1);
    let tetrahedra = objects(&r, "tetrahedron");
    assert_eq!(tetrahedra.len(), paper_bodies, "one object per tetrahedron");

    let (header, row) = csv_row(&dir.join("timeseries.csv"), 100.0);
    let q = coordinates_at(model, &d.controller.variants[0].name, &header, &row);
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, &q).unwrap();
    for o in &bodies {
        let name = o["name"].as_str().unwrap();
        let b = model.body_index(name).unwrap();
        assert_pose(&format!("body {name}"), o, data.body_pose(b).unwrap());
    }
    let frames = objects(&r, "frame");
    assert_eq!(frames.len(), model.frames().len());
    for o in &frames {
        let name = o["name"].as_str().unwrap();
        let pose = frame_pose(model, &data, model.frame_index(name).unwrap()).unwrap();
        assert_pose(&format!("frame {name}"), o, &pose);
    }
    // Link tips: each capsule's end is the origin of the child body or frame it reaches.
    let tips = objects(&r, "tip");
    assert_eq!(tips.len(), model.nbodies(), "one capsule per link of Arm4D");
    for o in &tips {
        let target = o["target"].as_str().unwrap();
        let expected = match model.body_index(target) {
            Ok(b) => data.body_pose(b).unwrap().translation,
            Err(_) => {
                frame_pose(model, &data, model.frame_index(target).unwrap())
                    .unwrap()
                    .translation
            }
        };
        let (_, t, _) = decompose(o);
        let dt = (t - expected).norm();
        assert!(dt < 1e-6, "tip {}: off by {dt:e} m", o["name"]);
        println!(
            "tip {:<14} at {:>10.6} {:>10.6} {:>10.6} m (off {dt:.1e})",
            o["name"].as_str().unwrap(),
            t.x,
            t.y,
            t.z
        );
    }
    // The tetrahedron's vertices are the controller model's vertex frames at the same q.
    let controller = &d.controller.model;
    let mut cdata = Data::new(controller);
    forward_kinematics(controller, &mut cdata, &q).unwrap();
    let vertices = d.controller.blocks[0].tetrahedron_vertices().unwrap();
    let seen = points(&tetrahedra[0]["vertices"]);
    for &f in vertices {
        let expected = frame_pose(controller, &cdata, f).unwrap().translation;
        let off = nearest(&seen, &expected);
        assert!(
            off < 1e-6,
            "tetrahedron vertex {} off by {off:e} m",
            controller.frames()[f].name
        );
    }
    assert_not_blank(&r.view_shot, VIEW_BACKGROUND);
    assert_not_blank(&r.plot_shot, [0xff; 3]);
}

/// A `<visual>` of the test URDF: its link, index, origin, scale and mesh file.
struct ExpectedVisual {
    link: &'static str,
    index: usize,
    xyz: [f64; 3],
    rpy: [f64; 3],
    scale: [f64; 3],
    mesh: Option<&'static str>,
}

/// The vertices of an ASCII STL or OBJ file (as written, in file units).
fn file_vertices(path: &Path) -> Vec<Vector3<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let prefix = if path.extension().unwrap() == "stl" {
        "vertex "
    } else {
        "v "
    };
    text.lines()
        .map(str::trim)
        .filter_map(|l| l.strip_prefix(prefix))
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            Vector3::new(v[0], v[1], v[2])
        })
        .collect()
}

#[test]
#[ignore = "needs Chromium and `npm ci` in crates/iorac-view/web (run by .ci/run)"]
fn urdf_meshes_are_drawn_at_their_link_poses() {
    let dir = scratch("mesh_arm");
    let data_dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/mesh_arm");
    let (d, _runs, page) = run_and_replay(&data_dir.join("mesh_arm.toml"), &dir);
    let t = 2.0;
    let r = drive(&page, t, &dir);
    let model = &d.plant.model;
    let (header, row) = csv_row(&dir.join("timeseries.csv"), t);
    let q = coordinates_at(model, &d.controller.variants[0].name, &header, &row);
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, &q).unwrap();
    let link_pose = |link: &str| match model.frame_index(link) {
        Ok(f) => frame_pose(model, &data, f).unwrap(),
        Err(_) => Pose::identity(), // the root link: the world
    };
    // The visuals as mesh_arm.urdf writes them.
    let v = |link, index, xyz, rpy, scale, mesh| ExpectedVisual {
        link,
        index,
        xyz,
        rpy,
        scale,
        mesh,
    };
    let half_pi = std::f64::consts::FRAC_PI_2;
    let visuals = [
        v("world", 0, [0.0, 0.0, 0.01], [0.0; 3], [1.0; 3], None),
        v(
            "column",
            0,
            [0.0, 0.0, -0.2],
            [0.0, 0.0, 0.3],
            [1.0; 3],
            None,
        ),
        v(
            "upper_arm",
            0,
            [0.01, 0.0, 0.02],
            [0.2, 0.0, 0.0],
            [1.0; 3],
            Some("meshes/upper_arm.stl"),
        ),
        v("upper_arm", 1, [0.0; 3], [0.0; 3], [1.0; 3], None),
        v(
            "forearm",
            0,
            [0.0; 3],
            [0.0, 0.0, 0.1],
            [0.001; 3],
            Some("meshes/forearm.obj"),
        ),
        v(
            "tool",
            0,
            [0.0; 3],
            [0.0, -half_pi, 0.0],
            [0.2, 0.5, 0.5],
            Some("meshes/upper_arm.stl"),
        ),
    ];
    let shapes: Vec<&Value> = objects(&r, "shape")
        .into_iter()
        .filter(|o| o["from"] == "visual")
        .collect();
    assert_eq!(
        shapes.len(),
        visuals.len(),
        "every visual of the URDF is drawn"
    );
    assert_eq!(
        objects(&r, "body").len(),
        2,
        "shoulder and elbow bodies; column and tool are merged"
    );
    for ExpectedVisual {
        link,
        index,
        xyz,
        rpy,
        scale,
        mesh,
    } in visuals
    {
        let o = shapes
            .iter()
            .find(|o| o["link"] == link && o["visual"] == index)
            .unwrap_or_else(|| panic!("no visual {index} of {link}"));
        let origin = Pose::new(
            rotation_from_rpy(rpy[0], rpy[1], rpy[2]),
            Vector3::from(xyz),
        );
        let expected = link_pose(link).compose(&origin);
        let what = format!("visual {index} of {link}");
        assert_pose(&what, o, &expected);
        let (_, _, s) = decompose(o);
        if let Some(file) = mesh {
            assert!(
                (s - Vector3::from(scale)).norm() < 1e-9,
                "{what}: scale {s:?}"
            );
            let mut corners = file_vertices(&data_dir.join(file));
            corners.sort_by(|a, b| a.as_slice().partial_cmp(b.as_slice()).unwrap());
            corners.dedup();
            let drawn = points(&o["vertices"]);
            assert_eq!(o["vertex_count"].as_u64(), Some(drawn.len() as u64));
            let placed: Vec<Vector3<f64>> = corners
                .iter()
                .map(|c| expected.transform_point(&c.component_mul(&Vector3::from(scale))))
                .collect();
            // Every drawn vertex is a file vertex at the visual's pose, and every file vertex is drawn.
            for v in &drawn {
                let off = nearest(&placed, v);
                assert!(
                    off < 1e-6,
                    "{what}: a drawn vertex is {off:e} m from the mesh"
                );
            }
            for p in &placed {
                let off = nearest(&drawn, p);
                assert!(off < 1e-6, "{what}: a mesh vertex is not drawn ({off:e} m)");
            }
            println!("{what}: {} vertices at their poses ({file})", drawn.len());
        }
    }
    assert_not_blank(&r.view_shot, VIEW_BACKGROUND);
    assert_not_blank(&r.plot_shot, [0xff; 3]);
}
