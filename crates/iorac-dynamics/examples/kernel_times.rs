//! Times the dynamics kernels on one URDF file, for `bench/pinocchio/compare.py` (which
//! runs it interleaved with the same measurement of Pinocchio and prints the ratios).
//!
//! Usage: `kernel_times URDF STATES BATCHES CALLS [KERNEL]` (KERNEL: time that one
//! only, e.g. under `valgrind --tool=callgrind`). STATES has one state a line, five
//! vectors of nq numbers: q, qdot, v, a, tau. Prints one line a kernel: its name, then the
//! time of each batch of CALLS calls (cycling through the states) in ns a call.

use std::hint::black_box;
use std::time::Instant;

use iorac_dynamics::{
    coriolis_matrix, forward_dynamics, generalized_gravity, inertia_matrix, inverse_dynamics,
    model_from_urdf_file, regressor, Data, Factorisation, Model,
};

/// One state of the benchmark: q, qdot, v, a, tau.
struct State {
    q: Vec<f64>,
    qdot: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    tau: Vec<f64>,
}

fn read_states(path: &str, nq: usize) -> Result<Vec<State>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let mut states = Vec::new();
    for (line_number, line) in text.lines().enumerate() {
        let x: Vec<f64> = line
            .split_whitespace()
            .map(|t| t.parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| format!("{path}:{}: {e}", line_number + 1))?;
        if x.is_empty() {
            continue;
        }
        if x.len() != 5 * nq {
            return Err(format!(
                "{path}:{}: {} numbers, expected 5 x {nq}",
                line_number + 1,
                x.len()
            ));
        }
        let part = |k: usize| x[k * nq..(k + 1) * nq].to_vec();
        states.push(State {
            q: part(0),
            qdot: part(1),
            v: part(2),
            a: part(3),
            tau: part(4),
        });
    }
    if states.is_empty() {
        return Err(format!("{path}: no states"));
    }
    Ok(states)
}

type Kernel = fn(&Model, &mut Data, &State) -> f64;

const KERNELS: [(&str, Kernel); 8] = [
    ("crba", |m, d, s| {
        inertia_matrix(m, d, &s.q).unwrap()[(0, 0)]
    }),
    ("coriolis_christoffel", |m, d, s| {
        coriolis_matrix(m, d, &s.q, &s.qdot, Factorisation::Christoffel).unwrap()[(0, 0)]
    }),
    ("coriolis_body_jacobian", |m, d, s| {
        coriolis_matrix(m, d, &s.q, &s.qdot, Factorisation::BodyJacobian).unwrap()[(0, 0)]
    }),
    ("rnea", |m, d, s| {
        inverse_dynamics(
            m,
            d,
            &s.q,
            &s.qdot,
            &s.qdot,
            &s.a,
            Factorisation::Christoffel,
        )
        .unwrap()[0]
    }),
    ("slotine_li", |m, d, s| {
        inverse_dynamics(m, d, &s.q, &s.qdot, &s.v, &s.a, Factorisation::Christoffel).unwrap()[0]
    }),
    ("gravity", |m, d, s| {
        generalized_gravity(m, d, &s.q).unwrap()[0]
    }),
    ("regressor", |m, d, s| {
        regressor(
            m,
            d,
            &s.q,
            &s.qdot,
            &s.qdot,
            &s.a,
            Factorisation::Christoffel,
        )
        .unwrap()[(0, 0)]
    }),
    ("forward_dynamics", |m, d, s| {
        forward_dynamics(m, d, &s.q, &s.qdot, &s.tau).unwrap()[0]
    }),
];

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 5 && args.len() != 6 {
        return Err("usage: kernel_times URDF STATES BATCHES CALLS [KERNEL]".into());
    }
    let only = args.get(5);
    let model = model_from_urdf_file(args[1].as_ref()).map_err(|e| e.to_string())?;
    let states = read_states(&args[2], model.nq())?;
    let batches: usize = args[3].parse().map_err(|_| "BATCHES: a count")?;
    let calls: usize = args[4].parse().map_err(|_| "CALLS: a count")?;
    let mut data = Data::new(&model);
    for (name, kernel) in KERNELS {
        if only.is_some_and(|k| k != name) {
            continue;
        }
        let batch = |data: &mut Data| {
            let start = Instant::now();
            let mut sink = 0.0;
            for k in 0..calls {
                sink += kernel(&model, data, black_box(&states[k % states.len()]));
            }
            black_box(sink);
            start.elapsed().as_secs_f64() * 1e9 / calls as f64
        };
        batch(&mut data); // warm-up
        let times: Vec<String> = (0..batches)
            .map(|_| format!("{}", batch(&mut data)))
            .collect();
        println!("{name} {}", times.join(" "));
    }
    Ok(())
}
