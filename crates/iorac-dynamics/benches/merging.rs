//! Criterion benchmarks of fixed-link merging: every kernel (CRBA M, Coriolis matrix,
//! Slotine-Li inverse dynamics, gravity, regressor, forward dynamics, frame Jacobian) on a
//! description with fixed links, loaded with the links merged at build
//! (`model_from_urdf_file`), against the same description merged by hand (the moving bodies
//! built with `ModelBuilder`, each carrying the summed inertia of its fixed links, the links
//! added as frames), and, for comparison, loaded without merging. Descriptions: the UR5-like
//! arm of tests/data (6 joints, 5 fixed links) and the exoskeleton of models/upper_limb
//! (7 joints with a prismatic one, 9 fixed links).
//!
//! Run: `cargo bench -p iorac-dynamics --bench merging`; the acceptance is
//! `merged at build <= 1.05 x merged by hand` for every kernel. Besides criterion's
//! per-benchmark estimates, the run prints a table measured interleaved (201 batches of 500
//! calls per variant, the three variants alternating batch by batch; medians and fastest
//! batches), which is what the ratio should be read from on a shared machine: back-to-back
//! criterion runs of two identical kernels can differ by tens of per cent under load.

use std::collections::HashMap;
use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use iorac_dynamics::*;

/// The model of `unmerged` with its fixed links merged by hand: each moving body gets the
/// inertia of the fixed links rigidly attached to it, moved to its frame; the links become
/// frames; links fixed to the world become world frames.
fn merged_by_hand(unmerged: &Model) -> Model {
    let bodies = unmerged.bodies();
    // For each body: the moving body (or the world) it is rigid with, and its placement there.
    let mut owner: Vec<(Option<usize>, Pose)> = Vec::with_capacity(bodies.len());
    for (i, b) in bodies.iter().enumerate() {
        let (parent_owner, parent_pose) = b.parent.map_or((None, Pose::identity()), |p| owner[p]);
        owner.push(match b.joint.kind {
            JointKind::Fixed => (parent_owner, parent_pose.compose(&b.placement)),
            _ => (Some(i), Pose::identity()),
        });
    }
    let mut inertia: HashMap<usize, SpatialInertia> = HashMap::new();
    for (i, b) in bodies.iter().enumerate() {
        if let (Some(o), JointKind::Fixed) = (owner[i].0, b.joint.kind) {
            *inertia.entry(o).or_insert_with(|| bodies[o].inertia) +=
                b.inertia.to_parent(&owner[i].1);
        }
    }
    let mut builder = ModelBuilder::new().validate_inertia(false);
    for (i, b) in bodies.iter().enumerate() {
        if b.joint.kind == JointKind::Fixed {
            continue;
        }
        let (parent, placement) = match b.parent {
            None => (None, b.placement),
            Some(p) => (
                owner[p].0.map(|o| bodies[o].name.as_str()),
                owner[p].1.compose(&b.placement),
            ),
        };
        let mut spec = BodySpec::fixed(
            &b.name,
            parent,
            placement,
            *inertia.get(&i).unwrap_or(&b.inertia),
        )
        .with_joint_name(&b.joint.name);
        spec.joint = b.joint.kind;
        builder.add_body(spec).unwrap();
    }
    for f in unmerged.frames() {
        let (o, pose) = f.body.map_or((None, Pose::identity()), |b| owner[b]);
        let placement = pose.compose(&f.placement);
        match o {
            Some(o) => builder
                .add_frame(&f.name, &bodies[o].name, placement)
                .unwrap(),
            None => builder.add_world_frame(&f.name, placement).unwrap(),
        };
    }
    builder.build()
}

/// The benchmarked descriptions, each as (merged at build, merged by hand, unmerged).
fn descriptions() -> Vec<(&'static str, [Model; 3])> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    [
        ("ur5_like", root.join("tests/data/ur5_like.urdf")),
        (
            "upper_limb_exo",
            root.join("../../models/upper_limb/upper_limb_exo.urdf"),
        ),
    ]
    .into_iter()
    .map(|(name, path)| {
        let at_build = model_from_urdf_file(&path).unwrap();
        let options = UrdfOptions {
            merge_fixed_links: false,
            ..UrdfOptions::default()
        };
        let unmerged = load_urdf_file(&path, &options).unwrap().model;
        let by_hand = merged_by_hand(&unmerged);
        assert_eq!(at_build.nbodies(), by_hand.nbodies());
        assert_eq!(at_build.parameters().len(), by_hand.parameters().len());
        (name, [at_build, by_hand, unmerged])
    })
    .collect()
}

/// The state of a bench call: q, qdot, v, a.
fn state(n: usize) -> [Vec<f64>; 4] {
    [
        (0..n).map(|i| 0.3 * i as f64 - 0.5).collect(),
        (0..n).map(|i| 0.2 - 0.1 * i as f64).collect(),
        (0..n).map(|i| 0.1 * i as f64).collect(),
        (0..n).map(|i| 1.0 - 0.3 * i as f64).collect(),
    ]
}

/// One kernel call on `model`; returns an entry of the result.
type Kernel = fn(&Model, &mut Data, &[Vec<f64>; 4], usize) -> f64;

const KERNELS: [(&str, Kernel); 7] = [
    ("inertia_matrix", |m, d, s, _| {
        inertia_matrix(m, d, black_box(&s[0])).unwrap()[(0, 0)]
    }),
    ("coriolis_matrix", |m, d, s, _| {
        coriolis_matrix(m, d, black_box(&s[0]), &s[1], Factorisation::Christoffel).unwrap()[(0, 0)]
    }),
    ("inverse_dynamics", |m, d, s, _| {
        inverse_dynamics(
            m,
            d,
            black_box(&s[0]),
            &s[1],
            &s[2],
            &s[3],
            Factorisation::Christoffel,
        )
        .unwrap()[0]
    }),
    ("generalized_gravity", |m, d, s, _| {
        generalized_gravity(m, d, black_box(&s[0])).unwrap()[0]
    }),
    ("regressor", |m, d, s, _| {
        regressor(
            m,
            d,
            black_box(&s[0]),
            &s[1],
            &s[2],
            &s[3],
            Factorisation::Christoffel,
        )
        .unwrap()[(0, 0)]
    }),
    ("forward_dynamics", |m, d, s, _| {
        forward_dynamics(m, d, black_box(&s[0]), &s[1], &s[3]).unwrap()[0]
    }),
    ("frame_jacobian", |m, d, s, f| {
        frame_jacobian(m, d, black_box(&s[0]), f).unwrap()[(0, 0)]
    }),
];

fn bench(c: &mut Criterion) {
    for (name, [at_build, by_hand, unmerged]) in descriptions() {
        let s = state(at_build.nq());
        // the variants of one kernel run back to back, so that drifts of the machine's speed
        // affect them alike
        let mut g = c.benchmark_group(name);
        for (kernel, call) in KERNELS {
            for (variant, model) in [
                ("merged_at_build", &at_build),
                ("merged_by_hand", &by_hand),
                ("unmerged", &unmerged),
            ] {
                let mut data = Data::new(model);
                let tool = model.frame_index("tool0").unwrap();
                g.bench_function(format!("{kernel}/{variant}"), |b| {
                    b.iter(|| call(model, &mut data, &s, tool))
                });
            }
        }
        g.finish();
    }
}

/// Medians and minima of 201 interleaved batches of 500 calls of each kernel on the three
/// variants (the batch order rotates, each batch uses the next of 7 workspaces), printed
/// with the ratios at build / by hand. Load from other processes only adds time, so the
/// fastest batch is the estimate least disturbed by a shared machine.
fn interleaved(_: &mut Criterion) {
    const BATCHES: usize = 201;
    const CALLS: usize = 500;
    const LAYOUTS: usize = 7;
    println!("interleaved ({BATCHES} batches of {CALLS} calls per variant):");
    for (name, [at_build, by_hand, unmerged]) in descriptions() {
        let models = [&at_build, &by_hand, &unmerged];
        let s = state(at_build.nq());
        for (kernel, call) in KERNELS {
            // Several workspaces per variant, allocated interleaved and used in turn: the
            // speed of the longer kernels depends on where the buffers land (measured: a
            // clone of one model ran its Coriolis matrix 0.45-1.02 times as fast as the
            // original with one workspace each); cycling through layouts averages that out.
            let mut data: Vec<Vec<Data>> = vec![Vec::new(), Vec::new(), Vec::new()];
            for _ in 0..LAYOUTS {
                for (v, m) in models.iter().enumerate() {
                    data[v].push(Data::new(m));
                }
            }
            let tools: Vec<usize> = models
                .iter()
                .map(|m| m.frame_index("tool0").unwrap())
                .collect();
            let mut times = [[0.0f64; BATCHES]; 3];
            for batch in 0..BATCHES {
                for k in 0..3 {
                    let v = (batch + k) % 3;
                    let workspace = &mut data[v][batch % LAYOUTS];
                    let start = std::time::Instant::now();
                    for _ in 0..CALLS {
                        black_box(call(models[v], workspace, &s, tools[v]));
                    }
                    times[v][batch] = start.elapsed().as_secs_f64() * 1e9 / CALLS as f64;
                }
            }
            for t in times.iter_mut() {
                t.sort_by(|a, b| a.total_cmp(b));
            }
            let [a, h, u] = times.map(|t| t[BATCHES / 2]);
            let [a_min, h_min, u_min] = times.map(|t| t[0]);
            println!(
                "  {name:15} {kernel:20} median: at build {a:7.1} ns, by hand {h:7.1} ns, ratio {:.3}, unmerged {u:7.1} ns | fastest batch: {a_min:7.1}, {h_min:7.1}, ratio {:.3}, {u_min:7.1} ns",
                a / h,
                a_min / h_min
            );
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(std::time::Duration::from_secs(1))
        .measurement_time(std::time::Duration::from_secs(3));
    targets = bench, interleaved
}
criterion_main!(benches);
