//! The replay document end to end, without a browser: the page of runs in memory equals the
//! page of their written outputs byte for byte; a 300 s Fig. 2 run fits in 20 MB with the
//! recorded coordinates at t = 100 s kept exactly; the size budget lowers the frame rate;
//! runs that ended early, supervisor columns and `events.json` become time-line marks;
//! errors name the file and what is wrong.

use std::path::{Path, PathBuf};

use base64::Engine;
use iorac_sim::output::{summary_document, write_data, write_summary};
use iorac_sim::runner::{run_all, RunOutput};
use iorac_sim::scenario::RunDescription;
use iorac_sim::warmup::WarmupCache;
use iorac_view::{replay_document, EndedEarly, ReplayOptions, TimeSeries};
use serde_json::Value;

mod common;
use common::{root, short_fig4};

fn scratch(name: &str) -> PathBuf {
    common::scratch("replay", name)
}

fn run(path: &Path) -> (RunDescription, Vec<RunOutput>) {
    let d = iorac_sim::scenario::load(path, None).unwrap();
    let runs = run_all(&d, 2, &WarmupCache::new(), &|_, _, _| {}).unwrap();
    (d, runs)
}

/// Writes the outputs `iorac run` writes that the replay reads (CSV, summary.json).
fn write_outputs(d: &RunDescription, runs: &[RunOutput], dir: &Path) {
    let files = write_data(d, runs, &[], dir).unwrap();
    let doc = summary_document(
        d,
        runs,
        &Value::Null,
        None,
        &Value::Array(Vec::new()),
        &files,
    );
    write_summary(&doc, dir).unwrap();
}

/// The JSON document inside a replay page.
fn document_of(page: &str) -> Value {
    let start = page.find("id=\"iorac-replay\">").unwrap() + "id=\"iorac-replay\">".len();
    let end = start + page[start..].find("</script>").unwrap();
    serde_json::from_str(&page[start..end]).unwrap()
}

fn decode_f64(buffer: &Value) -> Vec<f64> {
    assert_eq!(buffer["dtype"], "f64");
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(buffer["base64"].as_str().unwrap())
        .unwrap();
    bytes
        .chunks(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

#[test]
fn the_replay_of_runs_in_memory_equals_the_replay_of_their_written_outputs() {
    let dir = scratch("same");
    let (d, runs) = run(&short_fig4(&dir, 3.0));
    let out = dir.join("out");
    write_outputs(&d, &runs, &out);
    let from_memory = iorac_view::write_replay(&d, &runs, &out).unwrap();
    let a = std::fs::read(&from_memory).unwrap();
    let from_files =
        iorac_view::write_replay_of_outputs(&out, None, &ReplayOptions::default()).unwrap();
    assert_eq!(from_memory, from_files);
    let b = std::fs::read(&from_files).unwrap();
    assert!(a == b, "the two pages differ");

    let doc = document_of(&String::from_utf8(a).unwrap());
    assert_eq!(doc["format"], 1);
    // 3 s at 250 written samples per second (csv_stride 2), 25 frames per second: every
    // 10th written sample and the last.
    assert_eq!(doc["time"]["stride"], 10);
    let t = decode_f64(&doc["time"]["t"]);
    assert_eq!(t.len(), 76);
    assert_eq!((t[0], t[1], t[75]), (0.0, 0.04, 3.0));
    assert_eq!(doc["variants"].as_array().unwrap().len(), 3);
    assert_eq!(doc["blocks"].as_array().unwrap().len(), 2);
    assert_eq!(doc["scene"]["bodies"].as_array().unwrap().len(), 4);
    // Each block on the plant body of its controller body's parent (upper_arm on Link3,
    // forearm on Link4), with the scenario's p_true drawn as the truth.
    for (b, body) in doc["blocks"].as_array().unwrap().iter().zip([2, 3]) {
        assert_eq!(b["body"], body);
        assert_eq!(b["kind"], "paper_body");
        assert_eq!(b["truth"].as_array().unwrap().len(), 19);
    }
    // q of the last frame is the last recorded sample, exactly.
    let q = decode_f64(&doc["variants"][1]["q"]);
    let q1 = runs[1]
        .recorder
        .column_names()
        .iter()
        .position(|n| n == "q.q1")
        .unwrap();
    let recorded = runs[1].recorder.column_at(q1).unwrap().unwrap();
    assert_eq!(q[75 * 4], recorded[recorded.len() - 1]);
    assert_eq!(doc["markers"], serde_json::json!([]));
}

#[test]
fn a_300_s_fig2_replay_is_under_20_mb_and_keeps_the_coordinates_at_100_s() {
    let dir = scratch("fig2");
    let (d, runs) = run(&root().join("scenarios/fig2.toml"));
    let page = iorac_view::write_replay(&d, &runs, &dir).unwrap();
    let bytes = std::fs::metadata(&page).unwrap().len();
    println!("fig2 replay: {bytes} bytes");
    assert!(bytes < 20_000_000, "{bytes} bytes");
    let doc = document_of(&std::fs::read_to_string(&page).unwrap());
    // The truth of body 2 is drawn: its mass is p_true[0] of the scenario.
    assert_eq!(doc["blocks"][0]["truth"][0], 4.5045);
    let t = decode_f64(&doc["time"]["t"]);
    let k = t
        .iter()
        .position(|&t| t == 100.0)
        .expect("a frame at t = 100 s");
    let q = decode_f64(&doc["variants"][0]["q"]);
    let names = runs[0].recorder.column_names();
    let row = 50_000; // t = 100 s at 500 Hz
    for (j, c) in ["q1", "q2", "q3", "q4"].iter().enumerate() {
        let col = names.iter().position(|n| n == &format!("q.{c}")).unwrap();
        assert_eq!(
            q[k * 4 + j],
            runs[0].recorder.column_at(col).unwrap().unwrap()[row],
            "{c}"
        );
    }
}

#[test]
fn the_size_budget_lowers_the_frame_rate() {
    let dir = scratch("budget");
    let (d, runs) = run(&short_fig4(&dir, 3.0));
    let series = TimeSeries::from_runs(&d, &runs).unwrap();
    let full = ReplayOptions {
        frame_rate_hz: 1000.0,
        max_bytes: 100_000_000,
    };
    let doc = replay_document(&d, &series, &[], &[], &full).unwrap();
    assert_eq!(doc["time"]["stride"], 1, "every written sample");
    let tight = ReplayOptions {
        frame_rate_hz: 1000.0,
        max_bytes: 2_700_000,
    };
    let html = iorac_view::replay_html(&d, &series, &[], &[], &tight).unwrap();
    let doc = document_of(&html);
    let stride = doc["time"]["stride"].as_u64().unwrap();
    assert!(stride > 1, "the budget halved the frame rate");
    assert!(html.len() < tight.max_bytes, "{} bytes", html.len());
}

#[test]
fn ended_runs_supervisor_columns_and_events_are_marks() {
    let dir = scratch("marks");
    let (d, runs) = run(&short_fig4(&dir, 1.0));
    let series = TimeSeries::from_runs(&d, &runs).unwrap();
    let mut names = series.names().to_vec();
    let mut columns: Vec<Vec<f64>> = names
        .iter()
        .map(|n| series.column(n).unwrap().to_vec())
        .collect();
    let t = series.times().unwrap().to_vec();
    names.push("iorac.supervisor.torque_limit".into());
    columns.push(
        t.iter()
            .map(|&t| if (0.2..0.3).contains(&t) { 1.0 } else { 0.0 })
            .collect(),
    );
    let series = TimeSeries::new(names, columns).unwrap();
    let ended = [EndedEarly {
        variant: "pd".into(),
        t_s: Some(0.7),
        message: "plant: not finite".into(),
    }];
    let events = vec![iorac_view::markers::Marker {
        variant: None,
        kind: iorac_view::markers::MarkerKind::Event,
        label: "wearer pushes".into(),
        start_s: 0.5,
        end_s: 0.5,
    }];
    let doc = replay_document(&d, &series, &ended, &events, &ReplayOptions::default()).unwrap();
    let marks = doc["markers"].as_array().unwrap();
    assert_eq!(marks.len(), 3, "{marks:?}");
    assert_eq!(marks[0]["kind"], "intervention");
    assert_eq!(marks[0]["variant"], "iorac");
    assert_eq!(marks[0]["start_s"], 0.2);
    assert!((marks[0]["end_s"].as_f64().unwrap() - 0.296).abs() < 1e-12);
    assert_eq!(
        (marks[1]["kind"].as_str(), marks[1]["start_s"].as_f64()),
        (Some("event"), Some(0.5))
    );
    assert_eq!(marks[2]["kind"], "fault");
    assert_eq!(marks[2]["variant"], "pd");
    assert!(marks[2]["label"].as_str().unwrap().contains("not finite"));
    assert!(
        doc["variants"][1]["ended_early"].is_object(),
        "pd ended early"
    );
    assert!(doc["variants"][2]["ended_early"].is_null());
}

#[test]
fn errors_name_the_file_and_what_to_do() {
    let dir = scratch("errors");
    let e = iorac_view::write_replay_of_outputs(&dir, None, &ReplayOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("summary.json") && e.contains("cannot read"),
        "{e}"
    );

    let (d, runs) = run(&short_fig4(&dir, 0.5));
    let out = dir.join("out");
    write_outputs(&d, &runs, &out);
    let e = iorac_view::write_replay_of_outputs(
        &out,
        Some(Path::new("/nonexistent/s.toml")),
        &ReplayOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("/nonexistent/s.toml") && e.contains("--scenario"),
        "{e}"
    );

    // A time series of another scenario lacks this one's columns.
    let series = TimeSeries::new(
        vec!["t".into(), "x.q.q1".into()],
        vec![vec![0.0, 0.1], vec![0.0, 0.0]],
    )
    .unwrap();
    let e = replay_document(&d, &series, &[], &[], &ReplayOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("'smc.q.q1'") && e.contains("missing"), "{e}");

    // A malformed events.json stops the replay with its reason.
    std::fs::write(out.join("events.json"), "{\"events\": 3}").unwrap();
    let e = iorac_view::write_replay(&d, &runs, &out)
        .unwrap_err()
        .to_string();
    assert!(e.contains("events.json"), "{e}");
}
