//! The 4-DOF stationary exoskeleton of the paper (Section IV-A, Figs. 2-4; the model in
//! docs/models/arm4d.md): one analysis per figure, and a long run of the Fig. 4 setting
//! comparing update laws.

pub mod fig2;
pub mod fig3;
pub mod fig4;
pub mod identifiability;
pub mod long_run;

use iorac_sim::analysis::RunView;
use iorac_sim::plot::{Figure, Panel};

use crate::common::{Context, Result};

/// One panel per controlled coordinate: `θ - θ(0)` and `r - θ(0)` on the window `w`.
pub(crate) fn tracking_panels(v: &RunView, w: [f64; 2], figure: &mut Figure) -> Result<()> {
    const ANALYSIS: &str = "tracking panels";
    let t_column = v.t().within(ANALYSIS)?;
    let t: &[f64] = &t_column;
    let names = v.controlled_names();
    for (k, joint) in names.iter().enumerate() {
        let q = v.column(&format!("q.{joint}")).within(ANALYSIS)?;
        let r = v.column(&format!("r.{joint}")).within(ANALYSIS)?;
        let q0 = q[0];
        let dq: Vec<f64> = q.iter().map(|x| x - q0).collect();
        let dr: Vec<f64> = r.iter().map(|x| x - q0).collect();
        let panel = Panel::new(format!("({}) joint {joint}", (b'a' + k as u8) as char))
            .with_x_label("t (s)")
            .with_y_label("θ - θ(0), r - θ(0) (rad)")
            .with_x_range(w[0], w[1])
            .with_line(format!("θ {joint}"), t, &dq)
            .within(ANALYSIS)?
            .with_dashed_line(format!("r {joint}"), t, &dr)
            .within(ANALYSIS)?;
        figure.add_panel(panel).within(ANALYSIS)?;
    }
    Ok(())
}
