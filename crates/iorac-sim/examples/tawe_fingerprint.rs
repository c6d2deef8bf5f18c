//! Fingerprint of closed-loop TAWE runs: 2000 control instants (8 s at 250 Hz, after the
//! full warm-up) of Fig. 6(e), Fig. 6(f) and Fig. 6(f) with the controller's model following
//! the filter at every instant; prints a hash of the bits of every recorded value
//! (states, estimates, parameter estimates, commanded torques, ...), of the regressor
//! snapshots and of the final estimates. Two builds give the same numbers exactly when
//! their runs are bit-identical.
//!
//! `cargo run --release -p iorac-sim --example tawe_fingerprint`

use std::path::PathBuf;

use iorac_sim::runner::Simulation;
use iorac_sim::scenario::{compile, parse};
use iorac_sim::warmup::warm_up;

/// FNV-1a over 64-bit words.
struct Fingerprint(u64);

impl Fingerprint {
    fn add(&mut self, x: f64) {
        for byte in x.to_bits().to_le_bytes() {
            self.0 ^= u64::from(byte);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

fn fingerprint(name: &str, follow_every_step: bool) -> (u64, usize) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(format!("{name}.toml"));
    let text = std::fs::read_to_string(&path).expect("scenario");
    let mut file = parse(&text, name).expect("parses");
    // 2000 control instants at 250 Hz: samples t = 0 ... 8 s.
    file.timing.duration_s = 8.0;
    file.metrics.windows = None;
    if follow_every_step {
        if let Some(e) = &mut file.estimator {
            e.geometry_tolerance = Some(f64::MIN_POSITIVE);
        }
    }
    let d = compile(file, &path, &text, None).expect("compiles");
    let warmup = d.warmup.as_ref().map(|_| warm_up(&d).expect("warm-up"));
    let mut simulation = Simulation::new(&d, 0, warmup.as_ref()).expect("run");
    let result = simulation.run(None, &mut |_, _| {});
    let output = simulation.into_output(result.as_ref().err());
    assert!(output.failure.is_none(), "the run failed");
    let mut hash = Fingerprint(0xcbf2_9ce4_8422_2325);
    let recorder = &output.recorder;
    for index in 0..recorder.column_count() {
        let column = recorder.column_at(index).expect("column").expect("column");
        for &x in column.iter() {
            hash.add(x);
        }
    }
    for &x in output
        .regressors
        .times
        .iter()
        .chain(&output.regressors.values)
    {
        hash.add(x);
    }
    for &x in &output.final_estimates {
        hash.add(x);
    }
    (hash.0, recorder.len())
}

fn main() {
    for (name, follow) in [("fig6e", false), ("fig6f", false), ("fig6f", true)] {
        let (hash, rows) = fingerprint(name, follow);
        let label = if follow { " (follow every step)" } else { "" };
        println!("{name}{label}: {rows} samples, fingerprint {hash:016x}");
    }
}
