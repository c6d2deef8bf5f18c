//! `iorac dynamics --model`: a model that declares uncertain parameters prints J_p and u_f,
//! and Eq. (16) holds across two model files: J_p^T p_true + u_f of the controller model
//! equals tau + D qdot of the plant model at v = zeta, a = zeta_dot.

use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Stdio};

use serde_json::Value;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn run(model: &str, states: &str) -> Value {
    let mut child = Command::new(env!("CARGO_BIN_EXE_iorac"))
        .args([
            "dynamics",
            "--model",
            root().join(model).to_str().unwrap(),
            "--states",
            "-",
        ])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(states.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn vec_of(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn jp_and_eq16_through_the_cli() {
    let fixture: Value = serde_json::from_str(
        &std::fs::read_to_string(
            root().join("crates/iorac-control/tests/data/arm4d_model_points.json"),
        )
        .unwrap(),
    )
    .unwrap();
    // p_true in fixture order m1, phi1, m2, phi2, cm1, cm2 -> body 2 block [m, phi, c]
    let pt = vec_of(&fixture["p_true"]);
    let p2 = [pt[4], pt[5], pt[6], pt[7], pt[11], pt[12], pt[13]];
    let (q, qd, z, zd) = (
        [0.4, -1.2, -0.5, 0.9],
        [0.3, -0.2, 0.5, -0.4],
        [0.2, 0.1, -0.3, 0.6],
        [1.0, -0.5, 0.25, 0.8],
    );
    let states = format!(r#"[{{"q":{q:?},"qdot":{qd:?},"zeta":{z:?},"zeta_dot":{zd:?}}}]"#);
    let ctrl = run("models/arm4d/controller_body2.toml", &states);
    let names: Vec<&str> = ctrl["uncertain_parameter_names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "forearm.m",
            "forearm.phi_xx",
            "forearm.phi_yy",
            "forearm.phi_zz",
            "forearm.c1",
            "forearm.c2",
            "forearm.c3"
        ]
    );
    let s = &ctrl["states"][0];
    let jp: Vec<Vec<f64>> = s["J_p"].as_array().unwrap().iter().map(vec_of).collect();
    let uf = vec_of(&s["u_f"]);
    assert_eq!((jp.len(), jp[0].len()), (7, 4));
    let plant_states = format!(r#"[{{"q":{q:?},"qdot":{qd:?},"v":{z:?},"a":{zd:?}}}]"#);
    let plant = run("models/arm4d/plant.toml", &plant_states);
    let tau = vec_of(&plant["states"][0]["tau"]);
    let damping = vec_of(&plant["damping"]);
    for c in 0..4 {
        let lhs: f64 = (0..7).map(|k| jp[k][c] * p2[k]).sum::<f64>() + uf[c];
        let rhs = tau[c] + damping[c] * qd[c];
        assert!(
            (lhs - rhs).abs() < 1e-9 * (1.0 + rhs.abs()),
            "joint {c}: {lhs} vs {rhs}"
        );
    }
}

/// A closed-chain model (TAWE) prints the constraint terms and the reduced model; M_r, h_r
/// and T agree with the authors' values (fixture `tawe/model_points.json`; its coordinate
/// order is RUD, FE, SP, w1..w6, the model's is rud, sp, fe, w1..w6).
#[test]
fn closed_chain_terms_match_the_reference() {
    let fixture: Value = serde_json::from_str(
        &std::fs::read_to_string(
            root().join("crates/iorac-dynamics/tests/data/tawe_model_points.json"),
        )
        .unwrap(),
    )
    .unwrap();
    let perm = [0usize, 2, 1, 3, 4, 5, 6, 7, 8];
    for point in fixture["points"].as_array().unwrap() {
        let q = vec_of(&point["q"]);
        let qd = vec_of(&point["qdot"]);
        let qm: Vec<f64> = perm.iter().map(|&i| q[i]).collect();
        let qdm: Vec<f64> = perm.iter().map(|&i| qd[i]).collect();
        let out = run(
            "models/tawe/plant.toml",
            &format!(r#"[{{"q":{qm:?},"qdot":{qdm:?}}}]"#),
        );
        assert_eq!(out["independent_joints"], serde_json::json!(["rud", "fe"]));
        let s = &out["states"][0];
        assert!(vec_of(&s["constraint_residual"])
            .iter()
            .all(|r| r.abs() < 1e-12));
        let close = |a: f64, b: f64, scale: f64| (a - b).abs() <= 1e-9 * scale;
        let mr: Vec<Vec<f64>> = s["M_r"].as_array().unwrap().iter().map(vec_of).collect();
        let mr_ref: Vec<Vec<f64>> = point["sim"]["Mr"]
            .as_array()
            .unwrap()
            .iter()
            .map(vec_of)
            .collect();
        for i in 0..2 {
            for j in 0..2 {
                assert!(
                    close(mr[i][j], mr_ref[i][j], mr_ref[0][0].abs()),
                    "M_r {mr:?} vs {mr_ref:?}"
                );
            }
        }
        let hr = vec_of(&s["h_r"]);
        let hr_ref = vec_of(&point["sim"]["hr"]);
        let hscale = hr_ref.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for i in 0..2 {
            assert!(close(hr[i], hr_ref[i], hscale), "h_r {hr:?} vs {hr_ref:?}");
        }
        let t: Vec<Vec<f64>> = s["T"].as_array().unwrap().iter().map(vec_of).collect();
        let t_ref: Vec<Vec<f64>> = point["sim"]["T"]
            .as_array()
            .unwrap()
            .iter()
            .map(vec_of)
            .collect();
        for (model_row, &fixture_row) in perm.iter().enumerate() {
            for k in 0..2 {
                assert!(
                    close(t[model_row][k], t_ref[fixture_row][k], 1.0),
                    "T row {model_row}"
                );
            }
        }
    }
}
