//! Spec tawe.md §7.2: the TAWE input map, generalized input force `J_u^T u` for the user
//! (tremor) torques u1 (about the RUD axis `R_3 e_z` of ArmBaseDevFrame) and u2 (about the
//! FE axis `R_4 e_x` of ArmDevFlexFrame), both acting on the hand
//! (`J_w,hand^T axis u`), and the two servo torques u3, u4 acting directly on the exoskeleton
//! joints w1, w2. Rows are inputs, columns model coordinates (`n_u x n`), as
//! [`iorac_control::PlantModel::input_jacobian`] expects.

use iorac_dynamics::{frame_jacobian, frame_pose, Data, Model, Result};
use nalgebra::{DMatrix, Vector3};

/// Frames and joints of the TAWE inputs in one model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InputMap {
    /// Frame whose z axis is the RUD user-torque axis (ArmBaseDevFrame).
    pub rud_axis_frame: usize,
    /// Frame whose x axis is the FE user-torque axis (ArmDevFlexFrame).
    pub fe_axis_frame: usize,
    /// A frame on the hand (the body the user torques act on).
    pub hand_frame: usize,
    /// Coordinate of servo 1 (w1).
    pub servo1: usize,
    /// Coordinate of servo 2 (w2).
    pub servo2: usize,
}

impl InputMap {
    /// The map of the TAWE model files (frames `ArmBaseDevFrame`, `ArmDevFlexFrame`,
    /// `ArmIMU2AdjustFrame`, joints `w1`, `w2`).
    pub fn of_tawe_model(model: &Model) -> Result<Self> {
        Ok(Self {
            rud_axis_frame: model.frame_index("ArmBaseDevFrame")?,
            fe_axis_frame: model.frame_index("ArmDevFlexFrame")?,
            hand_frame: model.frame_index("ArmIMU2AdjustFrame")?,
            servo1: model.coordinate_index("w1")?,
            servo2: model.coordinate_index("w2")?,
        })
    }

    /// User-torque map `J_user` (2 x n) at `q`: row k = `(J_w,hand^T axis_k)^T`.
    /// Allocation-free.
    pub fn user_jacobian(
        &self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
        out: &mut DMatrix<f64>,
    ) -> Result<()> {
        iorac_dynamics::forward_kinematics(model, data, q)?;
        let rud_axis = frame_pose(model, data, self.rud_axis_frame)?.rotation * Vector3::z();
        let fe_axis = frame_pose(model, data, self.fe_axis_frame)?.rotation * Vector3::x();
        let j = frame_jacobian(model, data, q, self.hand_frame)?;
        for c in 0..model.nq() {
            let w = Vector3::new(j[(3, c)], j[(4, c)], j[(5, c)]);
            out[(0, c)] = w.dot(&rud_axis);
            out[(1, c)] = w.dot(&fe_axis);
        }
        Ok(())
    }

    /// Servo map `J_motor` (2 x n): u3 on w1, u4 on w2 (constant).
    pub fn motor_jacobian(&self, n: usize) -> DMatrix<f64> {
        let mut m = DMatrix::zeros(2, n);
        m[(0, self.servo1)] = 1.0;
        m[(1, self.servo2)] = 1.0;
        m
    }
}
