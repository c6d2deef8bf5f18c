//! Criterion benchmark of one Arm4D IO-RAC control update (paper Eqs. 14-15, spec arm4d.md
//! §5): the controller_both model (both uncertain bodies, 14 parameters), evaluation of the
//! feed-forward `J_p^T p_hat + u_f`, the regressor `J_p`, the feedback `u_b`, the motor
//! command and the Euler adaptation step, for the skew-consistent (Christoffel) controller
//! and the authors' forward-difference form. Also the plant's forward dynamics (4 per RK4
//! step of the simulator) for the simulation budget.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use iorac_control::{Controller, CoriolisMode, Feedback, Gains, ParameterBlock, TreePlant};
use iorac_dynamics::model_file::load_model_file;
use iorac_dynamics::{forward_dynamics, Data, Factorisation, Model};
use nalgebra::{DMatrix, DVector};

fn model(name: &str) -> Model {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../models/arm4d")
        .join(name);
    load_model_file(&path).expect("Arm4D model file")
}

fn controller(mode: CoriolisMode) -> Controller<TreePlant> {
    let m = model("controller_both.toml");
    let block = |name: &str, body: &str, link: &str| ParameterBlock::PaperBody {
        name: name.into(),
        body: m.body_index(body).expect("body"),
        vertices: [1, 2, 3, 4].map(|j| m.frame_index(&format!("{link}Tetra{j}")).expect("vertex")),
    };
    let blocks = vec![
        block("body1", "upper_arm", "Link3"),
        block("body2", "forearm", "Link4"),
    ];
    let plant =
        TreePlant::new(m.clone(), blocks, mode, DMatrix::identity(4, 4)).expect("plant view");
    let gamma = [
        2.0, 0.2, 0.2, 0.2, 2.0, 2.0, 2.0, 2.0, 0.2, 0.2, 0.2, 2.0, 2.0, 2.0,
    ];
    let gains = Gains {
        k1: DMatrix::identity(4, 4) * 4.0,
        k2: DMatrix::identity(4, 4) * 0.25,
        k3: DMatrix::identity(4, 4) * 2.0,
        c1: 2.0,
        c2: 2.0,
        jw: DMatrix::from_diagonal(&DVector::from_column_slice(&[1.2, 0.4, 1.2, 0.4])),
        gamma_inv: DMatrix::from_diagonal(&DVector::from_column_slice(&gamma)),
    };
    let p0 = [
        3.0, 0.1, 0.05, 0.1, 0.4, 1.5, 0.9, 4.0, 0.8, 0.2, 0.9, -0.2, 1.6, 0.6,
    ];
    Controller::new(plant, gains, Feedback::IoRac, &p0, vec![true; 14]).expect("controller")
}

fn bench(c: &mut Criterion) {
    let q = [0.55, -1.0, -0.8, 1.1];
    let qd = [0.3, -0.2, 0.5, -0.4];
    let r = [0.5, -1.05, -0.75, 1.05];
    let rd = [0.25, -0.3, 0.45, -0.35];
    let rdd = [-0.8, 0.6, 0.4, -0.9];
    for (label, mode) in [
        (
            "arm4d_iorac_step_christoffel",
            CoriolisMode::Exact(Factorisation::Christoffel),
        ),
        (
            "arm4d_iorac_step_reference_fd",
            CoriolisMode::Reference { fd_step: 0.002 },
        ),
    ] {
        let mut ctl = controller(mode);
        c.bench_function(label, |b| {
            b.iter(|| {
                let out = ctl
                    .step(0.1, black_box(&q), black_box(&qd), &r, &rd, &rdd, 0.004)
                    .expect("step");
                black_box(out.u[0]);
            })
        });
    }
    let plant = model("plant.toml");
    let mut data = Data::new(&plant);
    let tau = [70.0, 5.0, -6.0, -7.0];
    c.bench_function("arm4d_plant_forward_dynamics", |b| {
        b.iter(|| {
            let qdd = forward_dynamics(&plant, &mut data, black_box(&q), black_box(&qd), &tau)
                .expect("fd");
            black_box(qdd[0]);
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
