//! Signals measured by the metrics: the wrist exoskeleton's tremor (docs/experiments.md,
//! signals) sampled on the 500 Hz grid has the RMS and the per-frequency amplitudes its drawn
//! coefficients imply.

use iorac_sim::metrics::SampledSignal;
use iorac_sim::recorder::Recorder;
use iorac_sim::signals::{AmplitudeConfig, FrequencyConfig, SignalConfig};

#[test]
fn tremor_rms_band_and_line_amplitudes_match_the_coefficients() {
    let tremor = SignalConfig {
        frequencies: FrequencyConfig::Linspace {
            lo_hz: 3.0,
            hi_hz: 6.0,
            n: 7,
        },
        amplitudes: AmplitudeConfig::Seeded {
            dims: 2,
            base: 0.2,
            seed: 17,
        },
        scale: None,
        offset: None,
    }
    .build()
    .expect("tremor");
    // 120 s on t = 0.002 k; the window [20, 120) s holds 50 000 samples, so every
    // tremor frequency (3, 3.5, …, 6 Hz) is on an exact bin.
    let n = 60_001;
    let mut recorder = Recorder::new(["t", "tremor_rud", "tremor_fe"], n).expect("recorder");
    let mut value = [0.0; 2];
    for k in 0..n {
        let t = 0.002 * k as f64;
        tremor.eval_value(t, &mut value).expect("eval");
        recorder.push_row(&[t, value[0], value[1]]).expect("row");
    }
    let times = recorder.column("t").expect("t");
    for (dim, name) in ["tremor_rud", "tremor_fe"].iter().enumerate() {
        let values = recorder.column(name).expect("column");
        let signal = SampledSignal::with_times(&values, &times).expect("signal");
        let window = signal.window_half_open(20.0, 120.0).expect("window");
        assert_eq!(window.len(), 50_000);
        let expected_rms = tremor.long_run_rms(dim).expect("dim");
        let rms = window.rms().expect("rms");
        assert!(
            (rms - expected_rms).abs() < 1e-12,
            "{rms} vs {expected_rms}"
        );
        // All the power is in 2-7 Hz, none above 20 Hz.
        let band = window.band_rms(2.0, 7.0).expect("band");
        assert!((band - expected_rms).abs() < 1e-12);
        assert!(window.variance_share_above(20.0).expect("share") < 1e-24);
        let lines = window
            .amplitudes_at(tremor.frequencies_hz())
            .expect("lines");
        for (k, line) in lines.iter().enumerate() {
            let a = tremor.sine_amplitudes()[(dim, k)];
            let b = tremor.cosine_amplitudes()[(dim, k)];
            assert!(line.exact, "{line:?}");
            assert!((line.amplitude - a.hypot(b)).abs() < 1e-13, "{line:?}");
        }
    }
}
