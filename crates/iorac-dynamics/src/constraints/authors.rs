//! The authors' velocity-product term of a closed chain (departure TAWE-D1 in
//! docs/departures.md), only to reproduce their trajectories: doubled on position rows and on
//! scalar rows, `Jdot qdot` plus the rate of the orientation map on orientation rows. It is
//! not part of the [`Constraint`] trait: a constraint set computes it here when the
//! constrained-dynamics settings ask for [`VelocityProduct::Reference`].

use std::any::Any;

use super::*;

/// The authors' term of constraint `c` given its exact `jdot_qdot` (`c.rows()` entries),
/// into `out`.
pub(crate) fn velocity_product(
    c: &dyn Constraint,
    model: &Model,
    data: &mut Data,
    q: &[f64],
    qdot: &[f64],
    jdot_qdot: &[f64],
    out: &mut [f64],
) -> Result<()> {
    check_len("the authors' velocity product", out.len(), jdot_qdot.len())?;
    let any: &dyn Any = c;
    let Some(fc) = any.downcast_ref::<FrameCoincidence>() else {
        for (o, k) in out.iter_mut().zip(jdot_qdot) {
            *o = 2.0 * k;
        }
        return Ok(());
    };
    fc.check_model(model, q)?;
    check_vector("qdot", qdot, model.nq())?;
    check_len("the authors' velocity product", out.len(), fc.rows())?;
    let row = fc.kind().position_rows();
    for k in 0..row {
        out[k] = 2.0 * jdot_qdot[k];
    }
    if fc.kind().orientation() {
        update_placements(model, data, q);
        update_velocities(model, data, qdot);
        let err = fc.orientation_error(model, data, q);
        let (frame_a, frame_b) = fc.frames();
        let w_a = frame_state(model, data, frame_a, true).angular_velocity;
        let w_b = frame_state(model, data, frame_b, true).angular_velocity;
        let (ad_a, ad_b) = FrameCoincidence::orientation_rates(&err, &w_a, &w_b);
        let extra = ad_a * w_a + ad_b * w_b;
        for k in 0..3 {
            out[row + k] = jdot_qdot[row + k] + extra[k];
        }
    }
    Ok(())
}
