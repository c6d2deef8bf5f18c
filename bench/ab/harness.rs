//! Times one kernel of two builds of iorac-dynamics in one process: `old` (a git revision,
//! exported by `ab.py`) and `new` (the working tree), batch by batch in turn (the side that
//! goes first alternates by pair), on the same URDF file and states. Prints the median
//! batch of each side, their ratio (new over old) and the median of the ratios of the
//! batches of each pair, which cancels drifts of the machine slower than a pair.
//!
//! Usage: `harness URDF STATES KERNEL PAIRS CALLS` (STATES: one state a line, five vectors
//! of nq numbers: q, qdot, v, a, tau; KERNEL one of `KERNELS`). Built and run by `ab.py`.

use std::hint::black_box;
use std::time::Instant;

const KERNELS: [&str; 8] = [
    "crba",
    "coriolis_christoffel",
    "rnea",
    "slotine_li",
    "gravity",
    "regressor",
    "forward_dynamics",
    "coriolis_body_jacobian",
];

/// The kernel `$kernel` (an index into `KERNELS`) of the crate `$lib` at one state; its
/// first output.
macro_rules! kernel_of {
    ($lib:ident) => {{
        fn call(kernel: usize, m: &$lib::Model, d: &mut $lib::Data, s: &[&[f64]; 5]) -> f64 {
            use $lib::*;
            let [q, qdot, v, a, tau] = *s;
            let fail = |e: DynamicsError| -> f64 { panic!("kernel {}: {e}", KERNELS[kernel]) };
            match kernel {
                0 => inertia_matrix(m, d, q)
                    .map(|x| x[(0, 0)])
                    .unwrap_or_else(fail),
                1 => coriolis_matrix(m, d, q, qdot, Factorisation::Christoffel)
                    .map(|x| x[(0, 0)])
                    .unwrap_or_else(fail),
                2 => inverse_dynamics(m, d, q, qdot, qdot, a, Factorisation::Christoffel)
                    .map(|x| x[0])
                    .unwrap_or_else(fail),
                3 => inverse_dynamics(m, d, q, qdot, v, a, Factorisation::Christoffel)
                    .map(|x| x[0])
                    .unwrap_or_else(fail),
                4 => generalized_gravity(m, d, q)
                    .map(|x| x[0])
                    .unwrap_or_else(fail),
                5 => regressor(m, d, q, qdot, qdot, a, Factorisation::Christoffel)
                    .map(|x| x[(0, 0)])
                    .unwrap_or_else(fail),
                6 => forward_dynamics(m, d, q, qdot, tau)
                    .map(|x| x[0])
                    .unwrap_or_else(fail),
                _ => coriolis_matrix(m, d, q, qdot, Factorisation::BodyJacobian)
                    .map(|x| x[(0, 0)])
                    .unwrap_or_else(fail),
            }
        }
        call
    }};
}

fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().collect();
    let [_, urdf, states, kernel, pairs, calls] = args.as_slice() else {
        return Err("usage: harness URDF STATES KERNEL PAIRS CALLS".into());
    };
    let kernel = KERNELS.iter().position(|k| k == kernel).ok_or(format!(
        "unknown kernel {kernel}; one of {}",
        KERNELS.join(", ")
    ))?;
    let pairs: usize = pairs.parse().map_err(|_| "PAIRS: a count")?;
    let calls: usize = calls.parse().map_err(|_| "CALLS: a count")?;
    let old_model = old::model_from_urdf_file(urdf.as_ref()).map_err(|e| e.to_string())?;
    let new_model = new::model_from_urdf_file(urdf.as_ref()).map_err(|e| e.to_string())?;
    let nq = new_model.nq();
    let text = std::fs::read_to_string(states).map_err(|e| format!("{states}: {e}"))?;
    let mut numbers = Vec::new();
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        let x: Vec<f64> = line
            .split_whitespace()
            .map(str::parse)
            .collect::<Result<_, _>>()
            .map_err(|e| format!("{states}: {e}"))?;
        if x.len() != 5 * nq {
            return Err(format!(
                "{states}: a line of {} numbers, expected {}",
                x.len(),
                5 * nq
            ));
        }
        numbers.push(x);
    }
    if numbers.is_empty() || pairs == 0 || calls == 0 {
        return Err("no states, pairs or calls".into());
    }
    let state = |k: usize| -> [&[f64]; 5] {
        let x = &numbers[k % numbers.len()];
        std::array::from_fn(|j| &x[j * nq..(j + 1) * nq])
    };
    let (old_call, new_call) = (kernel_of!(old), kernel_of!(new));
    let mut old_data = old::Data::new(&old_model);
    let mut new_data = new::Data::new(&new_model);
    let differ = (0..numbers.len()).any(|k| {
        let s = state(k);
        old_call(kernel, &old_model, &mut old_data, &s).to_bits()
            != new_call(kernel, &new_model, &mut new_data, &s).to_bits()
    });
    let (mut old_times, mut new_times, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for pair in 0..pairs {
        let mut times = [0.0; 2];
        for side in [pair % 2, 1 - pair % 2] {
            let start = Instant::now();
            let mut sink = 0.0;
            for k in 0..calls {
                let s = black_box(state(k));
                sink += if side == 0 {
                    old_call(kernel, &old_model, &mut old_data, &s)
                } else {
                    new_call(kernel, &new_model, &mut new_data, &s)
                };
            }
            black_box(sink);
            times[side] = start.elapsed().as_secs_f64() * 1e9 / calls as f64;
        }
        old_times.push(times[0]);
        new_times.push(times[1]);
        ratios.push(times[1] / times[0]);
    }
    let (old_median, new_median) = (median(&old_times), median(&new_times));
    println!(
        "{} old {old_median:.1} ns new {new_median:.1} ns ratio {:.3} paired {:.3}{}",
        KERNELS[kernel],
        new_median / old_median,
        median(&ratios),
        if differ {
            " (first outputs differ)"
        } else {
            ""
        }
    );
    Ok(())
}
