//! The Fig. 6 (d)-(f) overview across scenarios: the tremor-band RMS of every run with
//! identified kinematics, the ratios tremor / no tremor and canceller / tremor (the paper:
//! greater than 1 and below 1), the variants next to them, the per-frequency amplitudes,
//! the identification errors and the damping estimates. Scenarios are recognised by their
//! `role`, not by name.

use std::path::PathBuf;

use crate::report::{sig4, Claim, ClaimKind, ReportSection, Table};

use super::fig6::{Merit, Role, Settings};

/// One scenario's part of the overview.
#[derive(Clone, Debug)]
pub struct Entry {
    /// Its settings (role, ratio limit).
    pub settings: Settings,
    /// Its figures of merit.
    pub merit: Merit,
}

fn band(m: &Merit) -> Option<f64> {
    m.tremor_band.as_ref().map(|b| b.final_rms_both_rad)
}

fn coordinate_values(
    m: &Merit,
    pick: impl Fn(&super::fig6::TremorBand) -> &Vec<f64>,
) -> Vec<String> {
    match &m.tremor_band {
        Some(b) => pick(b).iter().map(|x| sig4(x * 1e3)).collect(),
        None => vec!["-".into()],
    }
}

/// The overview section of `entries`; `None` without a no-tremor and a tremor run.
pub fn overview(entries: &[Entry]) -> Option<ReportSection> {
    let find = |r: Role| entries.iter().find(|e| e.settings.role == Some(r));
    let d = find(Role::NoTremor)?;
    let e = find(Role::Tremor)?;
    let (bd, be) = (band(&d.merit)?, band(&e.merit)?);
    let mut claims = vec![Claim {
        id: format!("{}.tremor_increases_oscillation", e.merit.name),
        kind: ClaimKind::Paper,
        statement: format!(
            "Fig. 6(e): tremor increases the error oscillations (criterion: tremor-band RMS of ε, all controlled coordinates, last {} s: {} / {} > 1)",
            sig4(e.settings.tremor_window_s),
            e.merit.name,
            d.merit.name
        ),
        measured: format!(
            "{} {} mrad / {} {} mrad = {}",
            e.merit.name,
            sig4(be * 1e3),
            d.merit.name,
            sig4(bd * 1e3),
            sig4(be / bd)
        ),
        holds: be / bd > 1.0,
        note: None,
    }];
    let row = |m: &Merit, b: f64, label: String| -> Vec<String> {
        let mut r = vec![m.name.clone()];
        r.push(coordinate_values(m, |x| &x.final_rms_rad).join(" / "));
        r.push(sig4(b * 1e3));
        r.push(label);
        r
    };
    let mut ratio_rows = vec![
        row(&d.merit, bd, "reference run".into()),
        row(
            &e.merit,
            be,
            format!("{} / {} = {}", e.merit.name, d.merit.name, sig4(be / bd)),
        ),
    ];
    let mut shown: Vec<&Merit> = vec![&e.merit];
    for role in [Role::Bmflc, Role::BmflcFineGrid, Role::BmflcTimeless] {
        for entry in entries.iter().filter(|x| x.settings.role == Some(role)) {
            let Some(b) = band(&entry.merit) else {
                continue;
            };
            let ratio = b / be;
            let label = format!("{} / {} = {}", entry.merit.name, e.merit.name, sig4(ratio));
            ratio_rows.push(row(&entry.merit, b, label.clone()));
            shown.push(&entry.merit);
            if let Some(limit) = entry.settings.ratio_limit {
                let grid = entry
                    .merit
                    .bmflc_frequencies_hz
                    .as_ref()
                    .map_or(String::new(), |f| format!(" ({} lines)", f.len()));
                claims.push(Claim {
                    id: format!("{}.bmflc_reduces_tremor", entry.merit.name),
                    kind: if role == Role::Bmflc {
                        ClaimKind::Paper
                    } else {
                        ClaimKind::Own
                    },
                    statement: if role == Role::Bmflc {
                        format!("Fig. 6(f): the BMFLC{grid} reduces the oscillation amplitude (criterion: tremor-band RMS, last {} s: {} / {} < {})", sig4(entry.settings.tremor_window_s), entry.merit.name, e.merit.name, sig4(limit))
                    } else {
                        format!("with a grid{grid} containing every tremor frequency the BMFLC cancels the tremor (criterion: {} / {} < {})", entry.merit.name, e.merit.name, sig4(limit))
                    },
                    measured: label,
                    holds: ratio < limit,
                    note: None,
                });
            }
        }
    }
    if let (Some(er), Some(fr)) = (find(Role::TremorAuthors), find(Role::BmflcAuthors)) {
        if let (Some(ber), Some(bfr)) = (band(&er.merit), band(&fr.merit)) {
            ratio_rows.push(row(
                &er.merit,
                ber,
                format!("{} / {} = {}", er.merit.name, e.merit.name, sig4(ber / be)),
            ));
            ratio_rows.push(row(
                &fr.merit,
                bfr,
                format!(
                    "{} / {} = {}",
                    fr.merit.name,
                    er.merit.name,
                    sig4(bfr / ber)
                ),
            ));
        }
    }
    let mut tables = vec![Table {
        title: format!(
            "Tremor-band ({}-{} Hz) RMS of ε on the last {} s of each run (mrad)",
            sig4(e.settings.tremor_band_hz[0]),
            sig4(e.settings.tremor_band_hz[1]),
            sig4(e.settings.tremor_window_s)
        ),
        header: ["run", "per coordinate", "all coordinates", "ratio"]
            .map(String::from)
            .to_vec(),
        rows: ratio_rows,
    }];
    if let Some(tb) = &e.merit.tremor_band {
        let mut header = vec!["frequency (Hz)".to_string()];
        for m in &shown {
            header.push(m.name.clone());
        }
        let rows = tb
            .lines
            .iter()
            .enumerate()
            .map(|(k, l)| {
                let mut r = vec![sig4(l.frequency_hz)];
                for m in &shown {
                    r.push(m.tremor_band.as_ref().and_then(|b| b.lines.get(k)).map_or(
                        "-".into(),
                        |l| {
                            l.amplitude_rad
                                .iter()
                                .map(|a| sig4(a * 1e3))
                                .collect::<Vec<_>>()
                                .join(" / ")
                        },
                    ));
                }
                r
            })
            .collect();
        tables.push(Table {
            title: "FFT amplitude of ε at the tremor frequencies on the error window (mrad, per controlled coordinate)".into(),
            header,
            rows,
        });
    }
    let mut wki_rows = Vec::new();
    let mut damping_rows = Vec::new();
    for entry in entries {
        let m = &entry.merit;
        if let Some(est) = &m.run.estimator {
            for (label, q) in [("warm-up", &est.after_warmup), ("run", &est.after_run)] {
                if let Some(q) = q {
                    wki_rows.push(vec![
                        format!("{} (end of {label})", m.name),
                        sig4(q.mu0_angle_error_deg),
                        format!(
                            "{} / {} / {}",
                            sig4(q.mu0_euler_error_deg[0]),
                            sig4(q.mu0_euler_error_deg[1]),
                            sig4(q.mu0_euler_error_deg[2])
                        ),
                        sig4(q.d0_error_mm),
                        sig4(q.d1_error_mm),
                        sig4(q.c_w),
                    ]);
                }
            }
        }
        let mut r = vec![m.name.clone()];
        for d in m.damping.iter().take(3) {
            r.push(format!(
                "{}: {} [{}, {}] (plant {})",
                d.name,
                sig4(d.last),
                sig4(d.min),
                sig4(d.max),
                d.truth.map_or("-".into(), sig4)
            ));
        }
        damping_rows.push(r);
    }
    tables.push(Table {
        title: "Wrist identification errors at the end of the warm-up and of each run".into(),
        header: [
            "run",
            "mu0 angle error (deg)",
            "mu0 Euler error roll / pitch / yaw (deg)",
            "|d0 error| (mm)",
            "|d1 error| (mm)",
            "c_w",
        ]
        .map(String::from)
        .to_vec(),
        rows: wki_rows,
    });
    tables.push(Table {
        title: "Damping estimates of the first three coordinates: final [min, max] over the run (no leakage or projection in the adaptive laws)".into(),
        header: ["run", "first", "second", "third"].map(String::from).to_vec(),
        rows: damping_rows,
    });
    Some(ReportSection {
        name: "fig6_overview".into(),
        description:
            "Fig. 6 (d)-(f): tremor suppression across the runs with identified kinematics".into(),
        scenario_file: PathBuf::from("scenarios/fig6*.toml"),
        output_dir: String::new(),
        figures: Vec::new(),
        settings: "the runs share the signal seed, so every tremor run sees the same tremor draw"
            .into(),
        claims,
        tables,
        wall_time_s: None,
        replay: None,
    })
}
