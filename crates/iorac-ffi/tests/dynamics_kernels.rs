//! The multibody kernels through the C interface: each gives the numbers of the Rust
//! kernel bit for bit, in place in the workspace, without allocating; bad input is a
//! status with a message, never a crash.

use std::ffi::{CStr, CString};
use std::ptr::{null, null_mut};

use iorac_dynamics::{
    coriolis_matrix, forward_dynamics, generalized_gravity, inertia_matrix, inverse_dynamics,
    model_from_urdf_file, regressor, Data, Factorisation,
};
use iorac_ffi::*;

#[global_allocator]
static ALLOCATOR: iorac_testkit::CountingAllocator = iorac_testkit::CountingAllocator;

const URDF: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../iorac-dynamics/tests/data/ur5_like.urdf"
);

struct Loaded {
    model: *mut IoracModel,
    data: *mut IoracDynamicsData,
}

impl Drop for Loaded {
    fn drop(&mut self) {
        unsafe {
            iorac_dynamics_data_destroy(self.data);
            iorac_model_destroy(self.model);
        }
    }
}

fn load(path: &str) -> Loaded {
    let path = CString::new(path).unwrap();
    let (mut model, mut data) = (null_mut(), null_mut());
    unsafe {
        assert_eq!(
            iorac_model_load_urdf(path.as_ptr(), &mut model),
            IoracStatus::Ok
        );
        assert_eq!(
            iorac_dynamics_data_create(model, &mut data),
            IoracStatus::Ok
        );
    }
    Loaded { model, data }
}

fn last_error() -> String {
    unsafe { CStr::from_ptr(iorac_last_error_message()) }
        .to_string_lossy()
        .into_owned()
}

/// The values, rows and columns of a result (copied out).
fn result(data: *const IoracDynamicsData, which: IoracDynamicsResult) -> (Vec<f64>, usize, usize) {
    let (mut values, mut rows, mut cols) = (null(), 0, 0);
    unsafe {
        assert_eq!(
            iorac_dynamics_result(data, which as u32, &mut values, &mut rows, &mut cols),
            IoracStatus::Ok
        );
        (
            std::slice::from_raw_parts(values, rows * cols).to_vec(),
            rows,
            cols,
        )
    }
}

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

/// A state of `n` coordinates, entries of the pattern `scale * sin(k + offset)`.
fn state(n: usize, offset: f64, scale: f64) -> Vec<f64> {
    (0..n).map(|k| scale * (k as f64 + offset).sin()).collect()
}

#[test]
fn each_kernel_gives_the_rust_kernels_numbers_in_place() {
    let loaded = load(URDF);
    let mut dims = IoracModelDimensions::default();
    unsafe {
        assert_eq!(
            iorac_model_dimensions(loaded.model, &mut dims),
            IoracStatus::Ok
        );
    }
    let model = model_from_urdf_file(URDF.as_ref()).unwrap();
    let n = model.nq();
    assert_eq!(dims.n_coordinates, n);
    assert_eq!(dims.n_bodies, model.nbodies());
    assert_eq!(dims.n_parameters, 10 * model.nbodies());
    let mut data = Data::new(&model);
    let (q, qdot, v, a, tau) = (
        state(n, 0.3, 1.2),
        state(n, 1.1, 0.8),
        state(n, 2.0, 0.6),
        state(n, 0.7, 1.5),
        state(n, 1.9, 4.0),
    );
    let d = loaded.data;
    let m = loaded.model;
    // Zeros before the first call.
    let (before, rows, cols) = result(d, IoracDynamicsResult::InertiaMatrix);
    assert_eq!((rows, cols), (n, n));
    assert!(before.iter().all(|&x| x == 0.0));
    let mut place = null();
    unsafe {
        assert_eq!(
            iorac_dynamics_result(
                d,
                IoracDynamicsResult::InertiaMatrix as u32,
                &mut place,
                null_mut(),
                null_mut()
            ),
            IoracStatus::Ok
        );
    }
    unsafe {
        assert_eq!(iorac_inertia_matrix(m, d, q.as_ptr(), n), IoracStatus::Ok);
    }
    let expected = inertia_matrix(&model, &mut data, &q).unwrap();
    let (got, rows, cols) = result(d, IoracDynamicsResult::InertiaMatrix);
    // The result is read in place: the pointer of before the call sees the new values.
    assert_eq!(
        bits(unsafe { std::slice::from_raw_parts(place, n * n) }),
        bits(&got)
    );
    assert_eq!((rows, cols), (n, n));
    assert_eq!(bits(&got), bits(expected.as_slice()));
    assert!(got.iter().any(|&x| x != 0.0));

    for (code, factorisation) in [
        (IoracFactorisation::Christoffel, Factorisation::Christoffel),
        (
            IoracFactorisation::BodyJacobian,
            Factorisation::BodyJacobian,
        ),
    ] {
        unsafe {
            assert_eq!(
                iorac_coriolis_matrix(m, d, q.as_ptr(), qdot.as_ptr(), n, code as u32),
                IoracStatus::Ok
            );
        }
        let expected = coriolis_matrix(&model, &mut data, &q, &qdot, factorisation).unwrap();
        let (got, rows, cols) = result(d, IoracDynamicsResult::CoriolisMatrix);
        assert_eq!((rows, cols), (n, n));
        assert_eq!(bits(&got), bits(expected.as_slice()));

        unsafe {
            assert_eq!(
                iorac_inverse_dynamics(
                    m,
                    d,
                    q.as_ptr(),
                    qdot.as_ptr(),
                    v.as_ptr(),
                    a.as_ptr(),
                    n,
                    code as u32
                ),
                IoracStatus::Ok
            );
        }
        let expected =
            inverse_dynamics(&model, &mut data, &q, &qdot, &v, &a, factorisation).unwrap();
        let (got, rows, cols) = result(d, IoracDynamicsResult::Torque);
        assert_eq!((rows, cols), (n, 1));
        assert_eq!(bits(&got), bits(expected.as_slice()));

        unsafe {
            assert_eq!(
                iorac_regressor(
                    m,
                    d,
                    q.as_ptr(),
                    qdot.as_ptr(),
                    v.as_ptr(),
                    a.as_ptr(),
                    n,
                    code as u32
                ),
                IoracStatus::Ok
            );
        }
        let expected = regressor(&model, &mut data, &q, &qdot, &v, &a, factorisation)
            .unwrap()
            .clone();
        let (got, rows, cols) = result(d, IoracDynamicsResult::Regressor);
        assert_eq!((rows, cols), (n, dims.n_parameters));
        assert_eq!(bits(&got), bits(expected.as_slice()));
        let (inertial, _, _) = result(d, IoracDynamicsResult::RegressorInertial);
        assert_eq!(bits(&inertial), bits(data.regressor_inertial().as_slice()));
        let (gravity, _, _) = result(d, IoracDynamicsResult::RegressorGravity);
        assert_eq!(bits(&gravity), bits(data.regressor_gravity().as_slice()));
    }

    unsafe {
        assert_eq!(
            iorac_generalized_gravity(m, d, q.as_ptr(), n),
            IoracStatus::Ok
        );
    }
    let expected = generalized_gravity(&model, &mut data, &q).unwrap();
    let (got, rows, cols) = result(d, IoracDynamicsResult::Gravity);
    assert_eq!((rows, cols), (n, 1));
    assert_eq!(bits(&got), bits(expected.as_slice()));

    unsafe {
        assert_eq!(
            iorac_forward_dynamics(m, d, q.as_ptr(), qdot.as_ptr(), tau.as_ptr(), n),
            IoracStatus::Ok
        );
    }
    let expected = forward_dynamics(&model, &mut data, &q, &qdot, &tau).unwrap();
    let (got, rows, cols) = result(d, IoracDynamicsResult::Qddot);
    assert_eq!((rows, cols), (n, 1));
    assert_eq!(bits(&got), bits(expected.as_slice()));
}

#[test]
fn the_kernels_do_not_allocate() {
    let loaded = load(URDF);
    let (m, d) = (loaded.model, loaded.data);
    let mut dims = IoracModelDimensions::default();
    unsafe {
        assert_eq!(iorac_model_dimensions(m, &mut dims), IoracStatus::Ok);
    }
    let n = dims.n_coordinates;
    let (q, qdot, v, a) = (
        state(n, 0.1, 1.0),
        state(n, 0.9, 0.5),
        state(n, 1.7, 0.4),
        state(n, 2.5, 1.0),
    );
    let christoffel = IoracFactorisation::Christoffel as u32;
    let all = || unsafe {
        let statuses = [
            iorac_inertia_matrix(m, d, q.as_ptr(), n),
            iorac_coriolis_matrix(m, d, q.as_ptr(), qdot.as_ptr(), n, christoffel),
            iorac_inverse_dynamics(
                m,
                d,
                q.as_ptr(),
                qdot.as_ptr(),
                v.as_ptr(),
                a.as_ptr(),
                n,
                christoffel,
            ),
            iorac_generalized_gravity(m, d, q.as_ptr(), n),
            iorac_regressor(
                m,
                d,
                q.as_ptr(),
                qdot.as_ptr(),
                v.as_ptr(),
                a.as_ptr(),
                n,
                christoffel,
            ),
            iorac_forward_dynamics(m, d, q.as_ptr(), qdot.as_ptr(), a.as_ptr(), n),
        ];
        let mut values = null();
        let read = iorac_dynamics_result(
            d,
            IoracDynamicsResult::Regressor as u32,
            &mut values,
            null_mut(),
            null_mut(),
        );
        (statuses, read)
    };
    all(); // first calls (lazy one-time set-up of the thread, if any)
    let (allocations, (statuses, read)) = iorac_testkit::count_allocations(all);
    assert!(
        statuses.iter().all(|&s| s == IoracStatus::Ok),
        "{statuses:?}"
    );
    assert_eq!(read, IoracStatus::Ok);
    assert_eq!(allocations, 0, "the kernels allocated {allocations} times");
}

#[test]
fn bad_input_is_a_status_and_a_message() {
    // A missing file: a load error naming it.
    let missing = CString::new("/nonexistent/robot.urdf").unwrap();
    let mut model = null_mut();
    unsafe {
        assert_eq!(
            iorac_model_load_urdf(missing.as_ptr(), &mut model),
            IoracStatus::Load
        );
    }
    assert!(model.is_null());
    assert!(
        last_error().contains("/nonexistent/robot.urdf"),
        "{}",
        last_error()
    );
    unsafe {
        assert_eq!(
            iorac_model_load_urdf(null(), &mut model),
            IoracStatus::NullArgument
        );
    }

    let loaded = load(URDF);
    let (m, d) = (loaded.model, loaded.data);
    let mut dims = IoracModelDimensions::default();
    unsafe {
        assert_eq!(iorac_model_dimensions(m, &mut dims), IoracStatus::Ok);
    }
    let n = dims.n_coordinates;
    let q = state(n, 0.2, 1.0);
    unsafe {
        // A length that is not the model's.
        assert_eq!(
            iorac_inertia_matrix(m, d, q.as_ptr(), n - 1),
            IoracStatus::InvalidArgument
        );
        assert!(
            last_error().contains(&format!("expected {n}")),
            "{}",
            last_error()
        );
        // NULL arguments.
        assert_eq!(
            iorac_inertia_matrix(m, d, null(), n),
            IoracStatus::NullArgument
        );
        assert_eq!(
            iorac_inertia_matrix(null(), d, q.as_ptr(), n),
            IoracStatus::NullArgument
        );
        assert_eq!(
            iorac_inertia_matrix(m, null_mut(), q.as_ptr(), n),
            IoracStatus::NullArgument
        );
        // An unknown factorisation or result.
        assert_eq!(
            iorac_coriolis_matrix(m, d, q.as_ptr(), q.as_ptr(), n, 7),
            IoracStatus::InvalidArgument
        );
        assert!(
            last_error().contains("unknown factorisation 7"),
            "{}",
            last_error()
        );
        let mut values = null();
        assert_eq!(
            iorac_dynamics_result(d, 99, &mut values, null_mut(), null_mut()),
            IoracStatus::InvalidArgument
        );
        assert_eq!(
            iorac_dynamics_result(d, 0, null_mut(), null_mut(), null_mut()),
            IoracStatus::NullArgument
        );
    }
    // A non-finite state: the kernel's error.
    let mut bad = q.clone();
    bad[1] = f64::NAN;
    unsafe {
        assert_eq!(
            iorac_inertia_matrix(m, d, bad.as_ptr(), n),
            IoracStatus::Dynamics
        );
    }
    assert!(!last_error().is_empty());
    // A workspace made for another model.
    let chain = std::env::temp_dir().join(format!("iorac-ffi-chain-{}.urdf", std::process::id()));
    std::fs::write(&chain, two_link_chain()).unwrap();
    let other = load(chain.to_str().unwrap());
    let _ = std::fs::remove_file(&chain);
    unsafe {
        assert_eq!(
            iorac_inertia_matrix(m, other.data, q.as_ptr(), n),
            IoracStatus::InvalidArgument
        );
    }
    assert!(last_error().contains("workspace"), "{}", last_error());
}

/// A URDF of two revolute joints.
fn two_link_chain() -> String {
    let link = |name: &str| {
        format!(
            r#"<link name="{name}"><inertial><origin xyz="0 0 0.1"/><mass value="1"/>
            <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>"#
        )
    };
    let joint = |name: &str, parent: &str, child: &str| {
        format!(
            r#"<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>
            <origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>
            <limit lower="-3" upper="3" effort="10" velocity="5"/></joint>"#
        )
    };
    format!(
        r#"<robot name="chain2"><link name="base"/>{}{}{}{}</robot>"#,
        link("l1"),
        link("l2"),
        joint("j1", "base", "l1"),
        joint("j2", "l1", "l2")
    )
}
