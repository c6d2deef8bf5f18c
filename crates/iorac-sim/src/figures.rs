//! The generic figure of any scenario: every feedback variant overlaid, one panel per
//! controlled coordinate with its tracking error ε, a parameter panel (‖p̂ - p‖ where the
//! scenario gives p, otherwise p̂ when there are few parameters) and a motor-command panel,
//! labelled with the model's joint, parameter and motor names. Ranges come from the data.

use crate::analysis::RunView;
use crate::error::SimResult;
use crate::plot::{Figure, FigureOut, Panel};
use crate::runner::RunOutput;
use crate::scenario::description::RunDescription;

/// Most lines drawn in the parameter and command panels.
pub const MAX_LINES: usize = 12;

/// The generic figure of the runs of `d` (module doc), saved as `<name>_overview`.
pub fn generic_figure(d: &RunDescription, runs: &[RunOutput]) -> SimResult<FigureOut> {
    let names = d.controlled_names();
    let m = names.len();
    let c = &d.controller;
    let known: Vec<usize> = (0..c.np()).filter(|&i| c.p_true[i].is_finite()).collect();
    let parameter_panel = !known.is_empty() || (c.np() > 0 && c.np() * runs.len() <= MAX_LINES);
    let panels = m + usize::from(parameter_panel) + 1;
    let cols = if panels > 1 { 2 } else { 1 };
    let mut figure = Figure::new(panels.div_ceil(cols), cols)?.with_title(format!(
        "{}: {}",
        d.name(),
        d.file.description.clone().unwrap_or_default()
    ));
    let views: Vec<RunView> = runs.iter().map(|r| RunView::new(d, r)).collect();
    for (k, joint) in names.iter().enumerate() {
        let mut p = Panel::new(format!("tracking error of {joint}"))
            .with_x_label("t (s)")
            .with_y_label(format!("ε_{joint} (rad)"));
        for v in &views {
            p.add_line(v.output.name.clone(), &v.t()?, &v.eps(k)?)?;
        }
        figure.add_panel(p)?;
    }
    if parameter_panel {
        let mut p = Panel::new(if known.is_empty() {
            "parameter estimates p_hat".to_string()
        } else {
            format!(
                "parameter error ‖p_hat - p‖ over {} parameters",
                known.len()
            )
        })
        .with_x_label("t (s)");
        for v in &views {
            if known.is_empty() {
                for name in &c.parameter_names {
                    let label = if views.len() > 1 {
                        format!("{} {name}", v.output.name)
                    } else {
                        name.clone()
                    };
                    p.add_line(label, &v.t()?, &v.p_hat(name)?)?;
                }
            } else {
                // One column at a time (a long run is not held whole).
                let mut norm = vec![0.0; v.len()];
                for &i in &known {
                    let column = v.p_hat(&c.parameter_names[i])?;
                    for (n, x) in norm.iter_mut().zip(column.iter()) {
                        *n += (x - c.p_true[i]).powi(2);
                    }
                }
                norm.iter_mut().for_each(|n| *n = n.sqrt());
                p.add_line(v.output.name.clone(), &v.t()?, &norm)?;
            }
        }
        figure.add_panel(p)?;
    }
    let motors = &d.plant.motor_names;
    let mut p = Panel::new("motor commands u")
        .with_x_label("t (s)")
        .with_y_label("u (N m)");
    let mut lines = 0;
    'outer: for v in &views {
        for motor in motors {
            if lines == MAX_LINES {
                break 'outer;
            }
            let label = if views.len() > 1 {
                format!("{} u.{motor}", v.output.name)
            } else {
                format!("u.{motor}")
            };
            p.add_line(label, &v.t()?, &v.column(&format!("u.{motor}"))?)?;
            lines += 1;
        }
    }
    figure.add_panel(p)?;
    let rows = panels.div_ceil(cols) as u32;
    Ok(FigureOut {
        stem: format!("{}_overview", d.name()),
        figure,
        size: (1600, 360 * rows + 80),
    })
}
