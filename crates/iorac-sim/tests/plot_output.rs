//! Writes PNG and SVG figures and checks that the files are real, non-trivial images.

use std::f64::consts::PI;
use std::path::PathBuf;

use iorac_sim::error::SimError;
use iorac_sim::plot::{Figure, Panel};
use iorac_sim::signals::{AmplitudeConfig, FrequencyConfig, MultiSine, SignalConfig};

fn out_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("plot_output");
    std::fs::create_dir_all(&dir).expect("create output dir");
    dir
}

/// A four-panel figure in the style of the paper's Figs. 2 and 4: reference and response,
/// tracking errors with a fixed range, a long chattering signal, and an empty panel.
fn example_figure() -> Figure {
    let reference = SignalConfig {
        frequencies: FrequencyConfig::Linspace {
            lo_hz: 0.2,
            hi_hz: 0.4,
            n: 10,
        },
        amplitudes: AmplitudeConfig::Seeded {
            dims: 4,
            base: 0.4,
            seed: 1,
        },
        scale: Some(vec![1.0, 1.0, 0.5, 1.0]),
        offset: Some(vec![PI / 6.0, -PI / 3.0, -PI / 4.0, PI / 3.0]),
    }
    .build()
    .expect("reference");
    let n = 30_001; // 60 s at 500 Hz
    let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.002).collect();
    let mut r1 = Vec::with_capacity(n);
    let mut q1 = Vec::with_capacity(n);
    let mut e: Vec<Vec<f64>> = (0..4).map(|_| Vec::with_capacity(n)).collect();
    let (mut v, mut rate, mut acc) = ([0.0; 4], [0.0; 4], [0.0; 4]);
    for &tk in &t {
        reference
            .eval(tk, &mut v, &mut rate, &mut acc)
            .expect("eval");
        let decay = (-tk / 4.0).exp();
        r1.push(v[0] - PI / 6.0);
        q1.push(v[0] - PI / 6.0 - 0.3 * decay * (3.0 * tk).cos());
        for (j, ej) in e.iter_mut().enumerate() {
            ej.push(0.45 * decay * ((j + 1) as f64 * tk).cos() * (1.0 - 0.2 * j as f64));
        }
    }
    let chatter_signal = MultiSine::seeded(1, vec![4.0, 6.5, 8.9], 1.0, 3).expect("signal");
    let u_t: Vec<f64> = (0..60_000).map(|k| 120.0 + k as f64 * 0.0005).collect();
    let u: Vec<f64> = u_t
        .iter()
        .enumerate()
        .map(|(k, &tk)| {
            let mut x = [0.0];
            chatter_signal.eval_value(tk, &mut x).expect("eval");
            x[0] + if k % 2 == 0 { 0.4 } else { -0.4 } + if k == 31_000 { 2.5 } else { 0.0 }
        })
        .collect();

    let mut figure = Figure::new(2, 2)
        .expect("grid")
        .with_title("iorac-sim plot example");
    figure
        .add_panel(
            Panel::new("(a) joint 1")
                .with_x_label("time t (s)")
                .with_y_label("θ1 - θ1(0) (rad)")
                .with_x_range(0.0, 60.0)
                .with_line("θ1", &t, &q1)
                .expect("line")
                .with_dashed_line("r1", &t, &r1)
                .expect("line"),
        )
        .expect("panel a");
    let mut errors = Panel::new("(e) tracking errors ε")
        .with_x_label("time t (s)")
        .with_y_label("ε (rad)")
        .with_x_range(0.0, 60.0)
        .with_y_range(-0.4, 0.5);
    for (j, ej) in e.iter().enumerate() {
        errors
            .add_line(format!("ε{}", j + 1), &t, ej)
            .expect("line");
    }
    figure.add_panel(errors).expect("panel e");
    figure
        .add_panel(
            Panel::new("(f) SMC feedback u_b,1 (60 000 points)")
                .with_x_label("time t (s)")
                .with_y_label("u_b (N·m)")
                .with_line("SMC", &u_t, &u)
                .expect("line"),
        )
        .expect("panel f");
    figure
        .add_panel(Panel::new("(g) no data").with_x_label("t (s)"))
        .expect("panel g");
    figure
}

#[test]
fn png_is_written_and_non_trivial() {
    let path = out_dir().join("example.png");
    let _ = std::fs::remove_file(&path);
    example_figure()
        .save_png(&path, 1400, 1000)
        .expect("save png");
    let bytes = std::fs::read(&path).expect("read png");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    // IHDR: width and height big-endian at offsets 16 and 20.
    let width = u32::from_be_bytes([bytes[16], bytes[17], bytes[18], bytes[19]]);
    let height = u32::from_be_bytes([bytes[20], bytes[21], bytes[22], bytes[23]]);
    assert_eq!((width, height), (1400, 1000));
    // A blank 1400x1000 PNG compresses to a few kB; lines and text need far more.
    assert!(bytes.len() > 40_000, "PNG only {} bytes", bytes.len());
}

#[test]
fn svg_is_written_with_text_and_lines() {
    let path = out_dir().join("example.svg");
    example_figure()
        .save_svg(&path, 1400, 1000)
        .expect("save svg");
    let text = std::fs::read_to_string(&path).expect("read svg");
    assert!(text.starts_with("<svg"));
    assert!(text.contains("(e) tracking errors ε"));
    assert!(text.contains("time t (s)"));
    assert!(text.contains("SMC"));
    assert!(text.matches("<polyline").count() >= 8);
    assert!(text.len() > 50_000);
    // Same figure, same bytes.
    let again = example_figure().render_svg(1400, 1000).expect("render");
    assert_eq!(again, text);
}

#[test]
fn png_rendering_is_deterministic() {
    let dir = out_dir();
    let (a, b) = (dir.join("det-a.png"), dir.join("det-b.png"));
    let figure = example_figure();
    figure.save_png(&a, 700, 500).expect("a");
    figure.save_png(&b, 700, 500).expect("b");
    assert_eq!(std::fs::read(a).expect("a"), std::fs::read(b).expect("b"));
}

#[test]
fn output_errors_are_typed() {
    let figure = example_figure();
    let missing = out_dir().join("no-such-dir").join("x.png");
    assert!(matches!(
        figure.save_png(&missing, 300, 200),
        Err(SimError::Io { .. })
    ));
    let missing_svg = out_dir().join("no-such-dir").join("x.svg");
    assert!(matches!(
        figure.save_svg(&missing_svg, 300, 200),
        Err(SimError::Io { .. })
    ));
    assert!(matches!(
        figure.save_png(out_dir().join("x.jpg"), 300, 200),
        Err(SimError::FigureLayout { .. })
    ));
    assert!(matches!(
        figure.save_png(out_dir().join("big.png"), 300, 50_000),
        Err(SimError::FigureLayout { .. })
    ));
}
