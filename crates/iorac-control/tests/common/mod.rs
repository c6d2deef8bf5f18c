//! Test support: a deterministic random generator and a 4-joint arm with a paper-body
//! payload (load tetrahedron), a rigid-body tool, joint damping.
#![allow(dead_code)]

use iorac_control::{ParameterBlock, PhysicalSet};
use iorac_dynamics::{BodySpec, Model, ModelBuilder, Pose, SpatialInertia};
use nalgebra::{DMatrix, Matrix3, Vector3};

/// xorshift64* (deterministic, no dependency).
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (v >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
    /// Approximately standard normal (sum of 12 uniforms).
    pub fn normal(&mut self) -> f64 {
        (0..12).map(|_| self.uniform()).sum::<f64>() - 6.0
    }
    /// A random SPD matrix with eigenvalues in [lo, hi].
    pub fn spd(&mut self, n: usize, lo: f64, hi: f64) -> DMatrix<f64> {
        let a = DMatrix::from_fn(n, n, |_, _| self.normal());
        let q = a.qr().q();
        let d = DMatrix::from_diagonal(&nalgebra::DVector::from_fn(n, |_, _| self.range(lo, hi)));
        let m = &q * d * q.transpose();
        (&m + m.transpose()) * 0.5
    }
}

/// Body-frame positions of the payload's tetrahedron vertices.
pub const VERTICES: [[f64; 3]; 4] = [
    [0.05, 0.10, -0.02],
    [0.25, 0.12, 0.01],
    [0.12, 0.30, 0.03],
    [0.14, 0.15, 0.22],
];

/// A 4-joint arm: links l0..l3 (revolute), a payload fixed on l3 with four vertex frames
/// (paper body), a tool fixed on l2 (rigid body), damping 0.01 on every joint.
pub fn arm() -> Model {
    let mut b = ModelBuilder::new().validate_inertia(false);
    let axes = [Vector3::z(), Vector3::y(), Vector3::y(), Vector3::x()];
    let mut parent: Option<String> = None;
    for (i, axis) in axes.iter().enumerate() {
        let name = format!("l{i}");
        let inertia = SpatialInertia::from_com(
            1.0 + 0.3 * i as f64,
            Vector3::new(0.0, 0.12, 0.01),
            Matrix3::from_diagonal(&Vector3::new(0.02, 0.01, 0.02)),
        );
        b.add_body(
            BodySpec::revolute(
                &name,
                parent.as_deref(),
                Pose::from_translation(Vector3::new(0.0, 0.25, 0.0)),
                *axis,
                inertia,
            )
            .with_damping(0.01),
        )
        .unwrap();
        parent = Some(name);
    }
    b.add_body(
        BodySpec::fixed(
            "payload",
            Some("l3"),
            Pose::from_translation(Vector3::new(0.0, 0.05, 0.0)),
            SpatialInertia::zero(),
        )
        .with_gravity(false),
    )
    .unwrap();
    b.add_body(BodySpec::fixed(
        "tool",
        Some("l2"),
        Pose::from_translation(Vector3::new(0.0, 0.1, 0.0)),
        SpatialInertia::zero(),
    ))
    .unwrap();
    for (j, v) in VERTICES.iter().enumerate() {
        b.add_frame(
            &format!("v{j}"),
            "payload",
            Pose::from_translation(Vector3::new(v[0], v[1], v[2])),
        )
        .unwrap();
    }
    b.build()
}

pub fn paper_block(model: &Model) -> ParameterBlock {
    ParameterBlock::PaperBody {
        name: "payload".into(),
        body: model.body_index("payload").unwrap(),
        vertices: [0, 1, 2, 3].map(|j| model.frame_index(&format!("v{j}")).unwrap()),
    }
}

pub fn full_block(model: &Model) -> ParameterBlock {
    ParameterBlock::PaperBodyFullInertia {
        name: "payload_full".into(),
        body: model.body_index("payload").unwrap(),
        vertices: [0, 1, 2, 3].map(|j| model.frame_index(&format!("v{j}")).unwrap()),
    }
}

pub fn rigid_block(model: &Model) -> ParameterBlock {
    ParameterBlock::RigidBody {
        name: "tool".into(),
        body: model.body_index("tool").unwrap(),
    }
}

pub fn damping_block() -> ParameterBlock {
    ParameterBlock::JointDamping {
        name: "damping".into(),
        coordinates: vec![0, 1, 2, 3],
    }
}

pub fn bmflc_block() -> ParameterBlock {
    ParameterBlock::Bmflc {
        name: "tremor".into(),
        coordinates: vec![0, 1],
        frequencies: vec![25.0, 40.0],
        time_in_regressor: true,
    }
}

/// The payload's centre-of-mass box.
pub fn com_box() -> iorac_control::AxisBox {
    iorac_control::AxisBox {
        lower: [0.0, 0.05, -0.05],
        upper: [0.2, 0.25, 0.15],
    }
}

pub fn paper_set() -> PhysicalSet {
    PhysicalSet::PaperBody {
        minimum_mass: 0.5,
        centre_of_mass: Some(com_box()),
    }
}

/// A random valid paper body of `paper_set()`: mass in [0.5, 4], second moments >= 0, centre
/// of mass uniform in the box.
pub fn random_paper_body(rng: &mut Rng) -> [f64; 7] {
    let m = rng.range(0.5, 4.0);
    let s = [
        rng.range(0.0, 0.2),
        rng.range(0.0, 0.2),
        rng.range(0.0, 0.2),
    ];
    let phi = [s[1] + s[2], s[0] + s[2], s[0] + s[1]];
    let b = com_box();
    let com = Vector3::from_fn(|k, _| rng.range(b.lower[k], b.upper[k]));
    let v: Vec<Vector3<f64>> = VERTICES.iter().map(|v| Vector3::from(*v)).collect();
    let d = Matrix3::from_columns(&[v[0] - v[3], v[1] - v[3], v[2] - v[3]]);
    let c = d.lu().solve(&((com - v[3]) * m)).unwrap();
    [m, phi[0], phi[1], phi[2], c[0], c[1], c[2]]
}

/// A plant inside the controller's model class: `M(q, p) qddot = u - C qdot - h` with `C qdot
/// + h` and `M` from a plant view at the true parameters `p`; RK4 with a held torque.
pub struct ModelClassPlant {
    pub view: iorac_control::TreePlant,
    pub p: Vec<f64>,
    bias: nalgebra::DVector<f64>,
    jp: DMatrix<f64>,
    inertia: DMatrix<f64>,
}

impl ModelClassPlant {
    pub fn new(view: iorac_control::TreePlant, p: Vec<f64>) -> Self {
        use iorac_control::PlantModel;
        let (nq, np) = (view.nq(), view.np());
        Self {
            view,
            p,
            bias: nalgebra::DVector::zeros(nq),
            jp: DMatrix::zeros(np, nq),
            inertia: DMatrix::zeros(nq, nq),
        }
    }

    pub fn acceleration(&mut self, t: f64, q: &[f64], qd: &[f64], u: &[f64]) -> Vec<f64> {
        use iorac_control::PlantModel;
        let nq = q.len();
        let zeros = vec![0.0; nq];
        self.view
            .evaluate(t, q, qd, qd, &zeros, &self.p, &mut self.bias, &mut self.jp)
            .unwrap();
        self.view
            .inertia_matrix_at(q, &self.p, &mut self.inertia)
            .unwrap();
        let rhs = nalgebra::DVector::from_iterator(nq, (0..nq).map(|i| u[i] - self.bias[i]));
        self.inertia
            .clone()
            .cholesky()
            .unwrap()
            .solve(&rhs)
            .as_slice()
            .to_vec()
    }

    /// One RK4 step of length `h` with torque `u` held.
    pub fn step(&mut self, t: f64, q: &mut [f64], qd: &mut [f64], u: &[f64], h: f64) {
        let n = q.len();
        let add = |a: &[f64], b: &[f64], s: f64| -> Vec<f64> {
            a.iter().zip(b).map(|(x, y)| x + s * y).collect()
        };
        let k1q = qd.to_vec();
        let k1v = self.acceleration(t, q, qd, u);
        let (q2, v2) = (add(q, &k1q, 0.5 * h), add(qd, &k1v, 0.5 * h));
        let k2v = self.acceleration(t + 0.5 * h, &q2, &v2, u);
        let (q3, v3) = (add(q, &v2, 0.5 * h), add(qd, &k2v, 0.5 * h));
        let k3v = self.acceleration(t + 0.5 * h, &q3, &v3, u);
        let (q4, v4) = (add(q, &v3, h), add(qd, &k3v, h));
        let k4v = self.acceleration(t + h, &q4, &v4, u);
        for i in 0..n {
            q[i] += h / 6.0 * (k1q[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            qd[i] += h / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
        }
    }
}

/// The skew-consistent (Christoffel) plant view of `model` with `blocks`, one motor per joint.
pub fn plant_view(model: &Model, blocks: &[ParameterBlock]) -> iorac_control::TreePlant {
    let nq = model.nq();
    iorac_control::TreePlant::new(
        model.clone(),
        blocks.to_vec(),
        iorac_control::CoriolisMode::Exact(iorac_dynamics::Factorisation::Christoffel),
        DMatrix::identity(nq, nq),
    )
    .unwrap()
}

/// Gains K1 = 4, K2 = 0.25, K3 = 2 (identity multiples), J_w = I, c2 = 1, the given c1 and
/// Gamma^-1.
pub fn gains(nq: usize, c1: f64, gamma_inv: DMatrix<f64>) -> iorac_control::Gains {
    iorac_control::Gains {
        k1: DMatrix::identity(nq, nq) * 4.0,
        k2: DMatrix::identity(nq, nq) * 0.25,
        k3: DMatrix::identity(nq, nq) * 2.0,
        c1,
        c2: 1.0,
        jw: DMatrix::identity(nq, nq),
        gamma_inv,
    }
}
