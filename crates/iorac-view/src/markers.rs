//! Marks on the replay's time line, from data alone, so that any later source of events
//! shows without a change to the page:
//!
//! * every column `<variant>.supervisor.<name>` of the time series: each stretch of samples
//!   where it is finite and not zero is one mark, a *fault* when `<name>` starts with
//!   `fault` (e.g. `supervisor.fault.velocity`), an *intervention* otherwise;
//! * an `events.json` file beside the time series (optional):
//!   `{"events": [{"t_s": 12.5, "end_s": 13.0, "variant": "iorac", "kind": "fault",
//!   "label": "torque limit"}]}`, with `end_s` and `variant` optional and `kind` one of
//!   `fault`, `intervention`, `event`;
//! * a run that ended early: a fault at its time.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Result, ViewError};
use crate::time_series::TimeSeries;

/// What a mark stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MarkerKind {
    /// Something failed (a fault, a run that ended early).
    Fault,
    /// A safety layer changed the command.
    Intervention,
    /// Anything else worth seeing.
    Event,
}

/// A mark on the time line: an instant or a span.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Marker {
    /// The feedback variant it concerns (`None`: all).
    pub variant: Option<String>,
    /// Kind.
    pub kind: MarkerKind,
    /// What happened.
    pub label: String,
    /// Start (s).
    pub start_s: f64,
    /// End (s); equal to the start for an instant.
    pub end_s: f64,
}

/// The marks of the `<variant>.supervisor.*` columns of `series` (module documentation).
pub fn supervisor_markers(series: &TimeSeries, variants: &[String]) -> Result<Vec<Marker>> {
    let t = series.times()?;
    let mut out = Vec::new();
    for name in series.names() {
        let Some(variant) = variants
            .iter()
            .find(|v| name.starts_with(&format!("{v}.supervisor.")))
        else {
            continue;
        };
        let what = &name[variant.len() + ".supervisor.".len()..];
        let kind = if what.starts_with("fault") {
            MarkerKind::Fault
        } else {
            MarkerKind::Intervention
        };
        let Some(column) = series.column(name) else {
            continue;
        };
        let active = |x: f64| x.is_finite() && x != 0.0;
        let mut k = 0;
        while k < column.len() {
            if !active(column[k]) {
                k += 1;
                continue;
            }
            let start = k;
            let mut peak = column[k];
            while k < column.len() && active(column[k]) {
                if column[k].abs() > peak.abs() {
                    peak = column[k];
                }
                k += 1;
            }
            let label = if peak == 1.0 {
                what.to_string()
            } else {
                format!("{what} (largest value {peak})")
            };
            out.push(Marker {
                variant: Some(variant.clone()),
                kind,
                label,
                start_s: t[start],
                end_s: t[k - 1],
            });
        }
    }
    Ok(out)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EventsFile {
    events: Vec<EventEntry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EventEntry {
    t_s: f64,
    end_s: Option<f64>,
    variant: Option<String>,
    kind: MarkerKind,
    label: String,
}

/// The marks of an `events.json` file (module documentation); none if the file does not
/// exist. Errors name the file and what is allowed.
pub fn read_events(path: &Path) -> Result<Vec<Marker>> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text = iorac_dynamics::input::read_text_file(path, 64 * 1024 * 1024)
        .map_err(|m| ViewError::input(path, m))?;
    let file: EventsFile = serde_json::from_str(&text).map_err(|e| {
        ViewError::input(
            path,
            format!(
                "{e}; expected {{\"events\": [{{\"t_s\": number, \"end_s\": number (optional), \
                 \"variant\": name (optional), \"kind\": \"fault\" | \"intervention\" | \"event\", \
                 \"label\": text}}]}}"
            ),
        )
    })?;
    file.events
        .into_iter()
        .enumerate()
        .map(|(i, e)| {
            let end = e.end_s.unwrap_or(e.t_s);
            if !e.t_s.is_finite() || !end.is_finite() || end < e.t_s {
                return Err(ViewError::input(
                    path,
                    format!(
                        "event {}: t_s = {} and end_s = {end} must be finite with end_s >= t_s",
                        i + 1,
                        e.t_s
                    ),
                ));
            }
            Ok(Marker {
                variant: e.variant,
                kind: e.kind,
                label: e.label,
                start_s: e.t_s,
                end_s: end,
            })
        })
        .collect()
}

/// The mark of a run of `variant` that ended early at `t_s` (or at the end of its record,
/// `last_s`, when the time is not known).
pub fn failure_marker(variant: &str, t_s: Option<f64>, last_s: f64, message: &str) -> Marker {
    let t = t_s.filter(|t| t.is_finite()).unwrap_or(last_s);
    Marker {
        variant: Some(variant.to_string()),
        kind: MarkerKind::Fault,
        label: format!("run ended early: {message}"),
        start_s: t,
        end_s: t,
    }
}

/// Sorts marks by start, end, variant, kind and label (the page lists them in this order).
pub fn sort_markers(markers: &mut [Marker]) {
    markers.sort_by(|a, b| {
        a.start_s
            .total_cmp(&b.start_s)
            .then(a.end_s.total_cmp(&b.end_s))
            .then(a.variant.cmp(&b.variant))
            .then(a.kind.cmp(&b.kind))
            .then(a.label.cmp(&b.label))
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn supervisor_columns_become_spans_faults_by_name() {
        let t = vec![0.0, 0.1, 0.2, 0.3, 0.4, 0.5];
        let series = TimeSeries::new(
            vec![
                "t".into(),
                "iorac.q.q1".into(),
                "iorac.supervisor.torque_clamp".into(),
                "iorac.supervisor.fault.velocity".into(),
                "pd.supervisor.torque_clamp".into(),
            ],
            vec![
                t,
                vec![0.0; 6],
                vec![0.0, 1.0, 1.0, 0.0, 1.0, 0.0],
                vec![0.0, 0.0, 0.0, 0.0, 0.0, 3.0],
                vec![0.0; 6],
            ],
        )
        .unwrap();
        let m = supervisor_markers(&series, &["iorac".into(), "pd".into()]).unwrap();
        assert_eq!(m.len(), 3, "{m:?}");
        assert_eq!((m[0].start_s, m[0].end_s), (0.1, 0.2));
        assert_eq!(m[0].kind, MarkerKind::Intervention);
        assert_eq!(m[0].label, "torque_clamp");
        assert_eq!((m[1].start_s, m[1].end_s), (0.4, 0.4));
        assert_eq!(m[2].kind, MarkerKind::Fault);
        assert_eq!(m[2].label, "fault.velocity (largest value 3)");
        assert_eq!(m[2].variant.as_deref(), Some("iorac"));
    }

    #[test]
    fn events_files_are_read_and_checked() {
        let dir = std::env::temp_dir().join(format!("iorac-view-ev-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        assert!(read_events(&dir.join("none.json")).unwrap().is_empty());
        let path = dir.join("events.json");
        std::fs::write(
            &path,
            r#"{"events": [{"t_s": 2.0, "kind": "event", "label": "wearer pushes"},
                           {"t_s": 1.0, "end_s": 1.5, "variant": "pd", "kind": "fault", "label": "x"}]}"#,
        )
        .unwrap();
        let mut m = read_events(&path).unwrap();
        sort_markers(&mut m);
        assert_eq!(m[0].label, "x");
        assert_eq!((m[0].start_s, m[0].end_s), (1.0, 1.5));
        assert_eq!(
            (m[1].start_s, m[1].end_s, m[1].variant.clone()),
            (2.0, 2.0, None)
        );
        std::fs::write(
            &path,
            r#"{"events": [{"t_s": 2.0, "kind": "alarm", "label": "x"}]}"#,
        )
        .unwrap();
        let e = read_events(&path).unwrap_err().to_string();
        assert!(
            e.contains("events.json") && e.contains("\"fault\" | \"intervention\""),
            "{e}"
        );
        std::fs::write(
            &path,
            r#"{"events": [{"t_s": 2.0, "end_s": 1.0, "kind": "event", "label": "x"}]}"#,
        )
        .unwrap();
        let e = read_events(&path).unwrap_err().to_string();
        assert!(e.contains("event 1") && e.contains("end_s >= t_s"), "{e}");
    }
}
