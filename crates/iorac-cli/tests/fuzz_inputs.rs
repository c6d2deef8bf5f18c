//! Generated hostile inputs (issue 10): deterministic mutations (fixed seed, SplitMix64) of
//! the project's own files — the URDF robots of `models/` and of the crates' test data, the
//! TOML model descriptions of `models/`, the scenarios of `scenarios/` and the
//! `iorac dynamics` states file — with numbers set to 0, negative, NaN, infinite, 1e300,
//! 1e-300 or 2^62, keys removed, renamed and retyped, arrays shortened, strings changed,
//! texts truncated and nested deeply. Every case goes through the library's parsers
//! (scenario `parse` + `compile` + the analysis' `compile`, the URDF and model loaders) and a
//! sample of them through the binary (`iorac run --check`, `iorac dynamics`, and `iorac run`
//! of some accepted scenarios cut to 0.1 s), asserting:
//!
//! * no panic, no crash (a signal), no hang;
//! * success, or an error of one line that names no internal function (no `::`, no
//!   `VecStorage` dump, no number printed with 40 digits);
//! * the binary agrees with the library (exit code 0 exactly when the library accepts);
//! * no wrong verdict: a NaN anywhere in a scenario or model, and a negative, NaN or infinite
//!   analysis threshold, window or span, is rejected before any run;
//! * an accepted URDF or model has finite dynamics at rest; `iorac dynamics` prints no
//!   `null` result.

// symbolic links put the mutated scenarios next to the repository's models
#![cfg(unix)]

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Instant;

use iorac_dynamics::model_file::{constrained_model_from_toml_str, model_from_toml_str};
use iorac_dynamics::urdf::{load_urdf_str, UrdfOptions};
use iorac_dynamics::{generalized_gravity, inertia_matrix, Data, Model};
use serde_json::Value as Json;
use toml::Value as Toml;

/// The fixed seed of the generator (the cases are the same on every run).
const SEED: u64 = 0x1010_2025_0010;
/// Mutations per scenario, model, URDF and states file.
const SCENARIO_CASES: usize = 60;
const MODEL_CASES: usize = 30;
const URDF_CASES: usize = 30;
const STATES_CASES: usize = 100;

/// SplitMix64 (Steele, Lea and Flood 2014): a small, fixed, well-mixed generator.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

const FLOATS: [f64; 10] = [
    0.0,
    -1.0,
    -0.5,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    1e300,
    -1e300,
    1e-300,
    4_611_686_018_427_387_904.0,
];
const INTEGERS: [i64; 6] = [0, -1, 1 << 62, i64::MAX, 1_000_000_000, 2];
/// Number texts for XML attributes and JSON (NaN and infinity are not JSON numbers).
const NUMBER_TEXTS: [&str; 12] = [
    "0",
    "-1",
    "-0.5",
    "nan",
    "inf",
    "-inf",
    "1e300",
    "-1e300",
    "1e-300",
    "4611686018427387904",
    "1e400",
    "x",
];

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("the repository")
}

/// Files under `dir` (recursively) whose name ends with `suffix`, in name order.
fn files(dir: &Path, suffix: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|r| r.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            out.extend(files(&p, suffix));
        } else if p.to_string_lossy().ends_with(suffix) {
            out.push(p);
        }
    }
    out
}

/// One step of a path into a TOML or JSON document.
#[derive(Clone, Debug, PartialEq)]
enum Step {
    Key(String),
    Index(usize),
}

fn path_text(path: &[Step]) -> String {
    let mut s = String::new();
    for step in path {
        match step {
            Step::Key(k) if s.is_empty() => s.push_str(k),
            Step::Key(k) => {
                s.push('.');
                s.push_str(k);
            }
            Step::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// A document tree both formats are mutated through.
trait Tree: Sized + Clone {
    fn children(&self) -> Vec<(Step, &Self)>;
    fn child_mut(&mut self, step: &Step) -> Option<&mut Self>;
    fn remove(&mut self, step: &Step);
    fn rename(&mut self, step: &Step, to: &str);
    fn is_number(&self) -> bool;
    fn is_array(&self) -> bool;
    fn is_string(&self) -> bool;
    fn shorten(&mut self, keep: usize);
    /// A special number for this node (`int` for an integer node), and whether it is NaN.
    fn special_number(&self, rng: &mut Rng) -> (Self, String, bool);
    /// A value of another type.
    fn retyped(&self, rng: &mut Rng) -> Self;
    fn string(text: &str) -> Self;
}

impl Tree for Toml {
    fn children(&self) -> Vec<(Step, &Self)> {
        match self {
            Toml::Table(t) => t.iter().map(|(k, v)| (Step::Key(k.clone()), v)).collect(),
            Toml::Array(a) => a
                .iter()
                .enumerate()
                .map(|(i, v)| (Step::Index(i), v))
                .collect(),
            _ => Vec::new(),
        }
    }
    fn child_mut(&mut self, step: &Step) -> Option<&mut Self> {
        match (self, step) {
            (Toml::Table(t), Step::Key(k)) => t.get_mut(k),
            (Toml::Array(a), Step::Index(i)) => a.get_mut(*i),
            _ => None,
        }
    }
    fn remove(&mut self, step: &Step) {
        match (self, step) {
            (Toml::Table(t), Step::Key(k)) => {
                t.remove(k);
            }
            (Toml::Array(a), Step::Index(i)) => {
                a.remove(*i);
            }
            _ => {}
        }
    }
    fn rename(&mut self, step: &Step, to: &str) {
        if let (Toml::Table(t), Step::Key(k)) = (self, step) {
            if let Some(v) = t.remove(k) {
                t.insert(to.to_string(), v);
            }
        }
    }
    fn is_number(&self) -> bool {
        matches!(self, Toml::Integer(_) | Toml::Float(_))
    }
    fn is_array(&self) -> bool {
        matches!(self, Toml::Array(_))
    }
    fn is_string(&self) -> bool {
        matches!(self, Toml::String(_))
    }
    fn shorten(&mut self, keep: usize) {
        if let Toml::Array(a) = self {
            a.truncate(keep);
        }
    }
    fn special_number(&self, rng: &mut Rng) -> (Self, String, bool) {
        let integer = matches!(self, Toml::Integer(_));
        if (integer && rng.below(10) < 7) || (!integer && rng.below(10) < 2) {
            let i = *rng.pick(&INTEGERS);
            (Toml::Integer(i), i.to_string(), false)
        } else {
            let x = *rng.pick(&FLOATS);
            (Toml::Float(x), format!("{x:e}"), x.is_nan())
        }
    }
    fn retyped(&self, rng: &mut Rng) -> Self {
        let options = [
            Toml::String("x".into()),
            Toml::Integer(3),
            Toml::Float(0.5),
            Toml::Boolean(true),
            Toml::Array(vec![Toml::Integer(1)]),
            Toml::Table(toml::Table::new()),
        ];
        loop {
            let v = rng.pick(&options).clone();
            if std::mem::discriminant(&v) != std::mem::discriminant(self) {
                return v;
            }
        }
    }
    fn string(text: &str) -> Self {
        Toml::String(text.into())
    }
}

impl Tree for Json {
    fn children(&self) -> Vec<(Step, &Self)> {
        match self {
            Json::Object(t) => t.iter().map(|(k, v)| (Step::Key(k.clone()), v)).collect(),
            Json::Array(a) => a
                .iter()
                .enumerate()
                .map(|(i, v)| (Step::Index(i), v))
                .collect(),
            _ => Vec::new(),
        }
    }
    fn child_mut(&mut self, step: &Step) -> Option<&mut Self> {
        match (self, step) {
            (Json::Object(t), Step::Key(k)) => t.get_mut(k),
            (Json::Array(a), Step::Index(i)) => a.get_mut(*i),
            _ => None,
        }
    }
    fn remove(&mut self, step: &Step) {
        match (self, step) {
            (Json::Object(t), Step::Key(k)) => {
                t.remove(k);
            }
            (Json::Array(a), Step::Index(i)) => {
                a.remove(*i);
            }
            _ => {}
        }
    }
    fn rename(&mut self, step: &Step, to: &str) {
        if let (Json::Object(t), Step::Key(k)) = (self, step) {
            if let Some(v) = t.remove(k) {
                t.insert(to.to_string(), v);
            }
        }
    }
    fn is_number(&self) -> bool {
        matches!(self, Json::Number(_))
    }
    fn is_array(&self) -> bool {
        matches!(self, Json::Array(_))
    }
    fn is_string(&self) -> bool {
        matches!(self, Json::String(_))
    }
    fn shorten(&mut self, keep: usize) {
        if let Json::Array(a) = self {
            a.truncate(keep);
        }
    }
    fn special_number(&self, rng: &mut Rng) -> (Self, String, bool) {
        let options: [Json; 8] = [
            0.into(),
            (-1).into(),
            (-0.5).into(),
            1e300.into(),
            (-1e300).into(),
            1e200.into(),
            1e-300.into(),
            (1u64 << 62).into(),
        ];
        let v = rng.pick(&options).clone();
        let text = v.to_string();
        (v, text, false)
    }
    fn retyped(&self, rng: &mut Rng) -> Self {
        let options = [
            Json::String("x".into()),
            Json::Null,
            Json::Bool(true),
            Json::from(1.5),
            Json::Array(vec![]),
            Json::Object(serde_json::Map::new()),
        ];
        loop {
            let v = rng.pick(&options).clone();
            if std::mem::discriminant(&v) != std::mem::discriminant(self) {
                return v;
            }
        }
    }
    fn string(text: &str) -> Self {
        Json::String(text.into())
    }
}

/// Every node's path (the root excluded).
fn node_paths<T: Tree>(root: &T) -> Vec<Vec<Step>> {
    let mut out = Vec::new();
    let mut stack = vec![(Vec::new(), root)];
    while let Some((path, node)) = stack.pop() {
        for (step, child) in node.children() {
            let mut p: Vec<Step> = path.clone();
            p.push(step);
            out.push(p.clone());
            stack.push((p, child));
        }
    }
    out
}

fn node<'a, T: Tree>(root: &'a T, path: &[Step]) -> &'a T {
    let mut n = root;
    for step in path {
        n = n
            .children()
            .into_iter()
            .find(|(s, _)| s == step)
            .map(|(_, c)| c)
            .expect("path exists");
    }
    n
}

fn node_mut<'a, T: Tree>(root: &'a mut T, path: &[Step]) -> &'a mut T {
    let mut n = root;
    for step in path {
        n = n.child_mut(step).expect("path exists");
    }
    n
}

/// One structural mutation of `root`: what it did (`path = value`), the path, and whether it
/// put a NaN there. `None` if the document has no node of the kind drawn.
fn mutate_tree<T: Tree>(root: &mut T, rng: &mut Rng) -> Option<(String, String, bool)> {
    let paths = node_paths(root);
    let of = |f: &dyn Fn(&T) -> bool| -> Vec<&Vec<Step>> {
        paths.iter().filter(|p| f(node(root, p))).collect()
    };
    let kind = rng.below(10);
    let chosen: Vec<&Vec<Step>> = match kind {
        0..=4 => of(&|n: &T| n.is_number()),
        5 | 6 => paths.iter().collect(),
        7 => of(&|n: &T| n.is_array()),
        8 => of(&|n: &T| n.is_string()),
        _ => paths
            .iter()
            .filter(|p| matches!(p.last(), Some(Step::Key(_))))
            .collect(),
    };
    if chosen.is_empty() {
        return None;
    }
    let path = (*rng.pick(&chosen)).clone();
    let text = path_text(&path);
    let (last, parent) = path.split_last().expect("non-root");
    Some(match kind {
        0..=4 => {
            let (value, shown, nan) = node(root, &path).special_number(rng);
            *node_mut(root, &path) = value;
            (format!("{text} = {shown}"), text, nan)
        }
        5 => {
            node_mut(root, parent).remove(last);
            (format!("{text} removed"), text, false)
        }
        6 => {
            let value = node(root, &path).retyped(rng);
            *node_mut(root, &path) = value;
            (format!("{text} retyped"), text, false)
        }
        7 => {
            let n = node_mut(root, &path);
            let keep = n.children().len().saturating_sub(1 + rng.below(2));
            n.shorten(keep);
            (format!("{text} shortened to {keep}"), text, false)
        }
        8 => {
            let to = *rng.pick(&["nosuch", "", "../nosuch.toml", "robot"]);
            *node_mut(root, &path) = T::string(to);
            (format!("{text} = \"{to}\""), text, false)
        }
        _ => {
            let Step::Key(k) = last else { unreachable!() };
            let to = format!("{k}x");
            node_mut(root, parent).rename(last, &to);
            (format!("{text} renamed {to}"), text, false)
        }
    })
}

/// Keys of the case-study analyses that hold thresholds, windows or spans (not plot ranges),
/// by analysis kind.
fn thresholds(kind: &str) -> &'static [&'static str] {
    match kind {
        "arm4d_fig2" => &[
            "mass_tolerance",
            "convergence_ratio",
            "parameter_fraction",
            "settle_after_s",
            "mass_deadline_s",
            "late_window_s",
            "plot_window_s",
        ],
        "arm4d_fig3" => &[
            "c_phi_tolerance",
            "phi_zz_stall_fraction",
            "singular_value_threshold",
            "tracking_rms_limit_rad",
        ],
        "arm4d_fig4" => &[
            "chatter_ratio",
            "error_spread",
            "error_ratio_range",
            "comparison_windows",
        ],
        "tawe_fig6" => &[
            "tremor_window_s",
            "tremor_band_hz",
            "converged_rms_rad",
            "residual_limit",
            "ratio_limit",
            "spectrum_max_hz",
            "fft_lines_hz",
        ],
        "arm4d_long_run" => &["window_s", "reference_window", "rms_growth_limit"],
        _ => &[],
    }
}

/// Whether a scenario value at `path` must be rejected when negative, NaN or infinite:
/// every analysis key but plot ranges; the timing, output, warm-up, metrics and sensor-fault
/// keys; the supervisor's limits, gains and margins (not its joint ranges); the adaptation's
/// rates, widths, gains and minimum masses.
fn must_be_non_negative(path: &str) -> bool {
    let analysis = path.starts_with("analysis.") && !path.contains("y_ranges");
    let supervisor =
        path.starts_with("supervisor.") && !path.ends_with(".lower") && !path.ends_with(".upper");
    let adaptation = [".leakage.", ".dead_zone", ".natural_gain", ".minimum_mass"]
        .iter()
        .any(|k| path.contains(k));
    analysis
        || supervisor
        || adaptation
        || ["timing.", "output.", "warmup.", "metrics.", "sensor_faults"]
            .iter()
            .any(|p| path.starts_with(p))
}

/// A mutated scenario cut to a run of 0.1 s (warm-up 0.05 s) without the keys that refer
/// to the full run (analysis, metrics, sensor faults, J_p snapshots); `None` if the
/// mutation left no `[timing]` table.
fn short_run(doc: &Toml) -> Option<String> {
    let mut doc = doc.clone();
    let table = doc.as_table_mut()?;
    for key in ["analysis", "metrics", "sensor_faults"] {
        table.remove(key);
    }
    let timing = table.get_mut("timing")?.as_table_mut()?;
    timing.insert("duration_s".into(), Toml::Float(0.1));
    if let Some(w) = table.get_mut("warmup").and_then(Toml::as_table_mut) {
        w.insert("duration_s".into(), Toml::Float(0.05));
    }
    if let Some(o) = table.get_mut("output").and_then(Toml::as_table_mut) {
        o.insert("regressor_every_s".into(), Toml::Float(0.0));
    }
    toml::to_string(&doc).ok()
}

/// What the checks found.
#[derive(Default)]
struct Tally {
    cases: usize,
    accepted: usize,
    binary_runs: usize,
    /// Binary runs that simulated (the others check or evaluate dynamics).
    simulated: usize,
    failures: Vec<String>,
}

impl Tally {
    fn fail(&mut self, case: &str, what: String) {
        self.failures.push(format!("{case}: {what}"));
    }

    /// A library error message: one line, in the user's terms.
    fn check_message(&mut self, case: &str, message: &str) {
        let long_number = message
            .split(|c: char| !c.is_ascii_digit())
            .any(|run| run.len() > 40);
        if message.trim().is_empty()
            || message.contains("VecStorage")
            || message.contains("::")
            || long_number
        {
            self.fail(case, format!("message not in the user's terms: {message}"));
        }
    }

    /// Runs a library check, catching panics; `Err` is the message.
    fn library(&mut self, case: &str, f: impl FnOnce() -> Result<(), String>) -> Option<bool> {
        self.cases += 1;
        match catch_unwind(AssertUnwindSafe(f)) {
            Ok(Ok(())) => {
                self.accepted += 1;
                Some(true)
            }
            Ok(Err(message)) => {
                self.check_message(case, &message);
                Some(false)
            }
            Err(_) => {
                self.fail(case, "the library panicked".into());
                None
            }
        }
    }

    /// A binary run: no signal, exit 0 or 1, on 1 one `error:` line after any warnings; the
    /// exit code agrees with `accepted` (the library's verdict) when given.
    fn binary(&mut self, case: &str, out: &Output, accepted: Option<bool>) -> bool {
        self.binary_runs += 1;
        let stderr = String::from_utf8_lossy(&out.stderr);
        let Some(code) = out.status.code() else {
            self.fail(case, format!("the binary was killed: {:?}", out.status));
            return false;
        };
        match code {
            0 => {}
            1 => {
                let lines: Vec<&str> = stderr.lines().collect();
                let errors = lines.iter().filter(|l| !l.starts_with("warning: ")).count();
                let last = lines.last().copied().unwrap_or("");
                if errors != 1 || !last.starts_with("error: ") {
                    self.fail(case, format!("stderr is not one error line: {stderr}"));
                }
                self.check_message(case, last);
            }
            other => self.fail(case, format!("exit code {other}: {stderr}")),
        }
        if let Some(a) = accepted {
            if a != (code == 0) {
                self.fail(
                    case,
                    format!("library accepted = {a}, binary exit code {code}: {stderr}"),
                );
            }
        }
        code == 0
    }
}

fn iorac(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_iorac"))
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("the iorac binary runs")
}

fn scratch() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fuzz_inputs");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// A states file of `nq` joints at rest and moving.
fn states_for(nq: usize) -> String {
    let zeros = vec!["0.0"; nq].join(", ");
    let rates = vec!["0.3"; nq].join(", ");
    format!(
        "[{{\"q\": [{zeros}], \"qdot\": [{zeros}]}}, {{\"q\": [{rates}], \"qdot\": [{rates}]}}]"
    )
}

/// Finite M(q) and g(q) at rest: an accepted model must give them.
fn finite_at_rest(model: &Model) -> Result<(), String> {
    let mut data = Data::new(model);
    let q = vec![0.0; model.nq()];
    let m = inertia_matrix(model, &mut data, &q).map_err(|e| e.to_string())?;
    if m.iter().any(|x| !x.is_finite()) {
        return Err("M(0) is not finite".into());
    }
    let g = generalized_gravity(model, &mut data, &q).map_err(|e| e.to_string())?;
    if g.iter().any(|x| !x.is_finite()) {
        return Err("g(0) is not finite".into());
    }
    Ok(())
}

/// `iorac dynamics` printed results without `null`.
fn no_null_results(tally: &mut Tally, case: &str, out: &Output) {
    let stdout = String::from_utf8_lossy(&out.stdout);
    match serde_json::from_str::<Json>(&stdout) {
        Ok(doc) => {
            if doc["states"].to_string().contains("null") {
                tally.fail(case, "a result is null".into());
            }
        }
        Err(e) => tally.fail(case, format!("the output is not JSON: {e}")),
    }
}

fn scenario_cases(rng: &mut Rng, tally: &mut Tally, dir: &Path) {
    let root = repo();
    std::os::unix::fs::symlink(root.join("models"), dir.join("models")).expect("symlink");
    for original in files(&root.join("scenarios"), ".toml") {
        let relative = original.strip_prefix(&root).expect("inside").to_path_buf();
        let text = std::fs::read_to_string(&original).expect("scenario");
        let document: Toml = toml::from_str(&text).expect("a valid scenario");
        let kind = document
            .get("analysis")
            .and_then(|a| a.get("kind"))
            .and_then(|k| k.as_str())
            .unwrap_or("")
            .to_string();
        let out_dir = dir.join(relative.parent().expect("parent"));
        std::fs::create_dir_all(&out_dir).expect("dir");
        for k in 0..SCENARIO_CASES {
            let mut doc = document.clone();
            // one case in eight sets an analysis threshold, the others mutate anything
            let mutation = if !kind.is_empty() && rng.below(8) == 0 {
                let key = *rng.pick(thresholds(&kind));
                let value = *rng.pick(&[f64::NAN, -1.0, -1e-3, f64::INFINITY, f64::NEG_INFINITY]);
                let table = doc["analysis"].as_table_mut().expect("table");
                table.insert(key.to_string(), Toml::Float(value));
                Some((
                    format!("analysis.{key} = {value}"),
                    format!("analysis.{key}"),
                    true,
                ))
            } else {
                mutate_tree(&mut doc, rng).map(|(what, path, nan)| {
                    let negative = what.contains("= -") || what.ends_with("= inf");
                    (what, path, nan || negative)
                })
            };
            let Some((what, path, hostile)) = mutation else {
                continue;
            };
            let nan = what.contains("NaN");
            let Ok(mutated) = toml::to_string(&doc) else {
                continue; // not representable as TOML text
            };
            let case = format!("{}#{k} ({what})", relative.display());
            let accepted = tally.library(&case, || {
                let name = original.display().to_string();
                let file =
                    iorac_sim::scenario::parse(&mutated, &name).map_err(|e| e.to_string())?;
                let d = iorac_sim::scenario::compile(file, &original, &mutated, None)
                    .map_err(|e| e.to_string())?;
                iorac_paper::compile(&d).map_err(|e| e.to_string())?;
                Ok(())
            });
            if accepted == Some(true) && nan {
                tally.fail(&case, "a NaN was accepted".into());
            }
            if accepted == Some(true) && hostile && must_be_non_negative(&path) {
                tally.fail(
                    &case,
                    "a negative, NaN or infinite threshold was accepted".into(),
                );
            }
            if k % 3 == 0 {
                let stem = original.file_stem().expect("stem").to_string_lossy();
                let file = out_dir.join(format!("{stem}_case{k}.toml"));
                std::fs::write(&file, &mutated).expect("write");
                let out = iorac(&["run", "--check", &file.display().to_string()]);
                tally.binary(&case, &out, accepted);
            }
            // an accepted case in four is simulated for a tenth of a second
            if accepted == Some(true) && k % 4 == 0 {
                if let Some(short) = short_run(&doc) {
                    let stem = original.file_stem().expect("stem").to_string_lossy();
                    let file = out_dir.join(format!("{stem}_short{k}.toml"));
                    std::fs::write(&file, short).expect("write");
                    let out = iorac(&[
                        "run",
                        &file.display().to_string(),
                        "--out",
                        &out_dir.join(format!("{stem}_out{k}")).display().to_string(),
                        "--quiet",
                    ]);
                    tally.simulated += 1;
                    tally.binary(&format!("{case}, simulated 0.1 s"), &out, None);
                }
            }
        }
    }
}

fn model_cases(rng: &mut Rng, tally: &mut Tally, dir: &Path) {
    let root = repo();
    for original in files(&root.join("models"), ".toml") {
        let relative = original.strip_prefix(&root).expect("inside").to_path_buf();
        let text = std::fs::read_to_string(&original).expect("model");
        let document: Toml = toml::from_str(&text).expect("a valid model");
        let base = original.parent().expect("dir").to_path_buf();
        let nq = model_from_toml_str(&text, "m", &base).expect("valid").nq();
        let states = dir.join(format!("states{nq}.json"));
        std::fs::write(&states, states_for(nq)).expect("write");
        for k in 0..MODEL_CASES {
            let mut doc = document.clone();
            let Some((what, _, nan)) = mutate_tree(&mut doc, rng) else {
                continue;
            };
            let Ok(mutated) = toml::to_string(&doc) else {
                continue;
            };
            let case = format!("{}#{k} ({what})", relative.display());
            let accepted = tally.library(&case, || {
                let model =
                    model_from_toml_str(&mutated, "case.toml", &base).map_err(|e| e.to_string())?;
                finite_at_rest(&model)?;
                constrained_model_from_toml_str(&mutated, "case.toml", &base)
                    .map_err(|e| e.to_string())?;
                Ok(())
            });
            if accepted == Some(true) && nan {
                tally.fail(&case, "a NaN was accepted".into());
            }
            if k % 2 == 0 {
                let file = dir.join(format!("model{k}.toml"));
                std::fs::write(&file, &mutated).expect("write");
                let out = iorac(&[
                    "dynamics",
                    "--model",
                    &file.display().to_string(),
                    "--states",
                    &states.display().to_string(),
                ]);
                // a model accepted by the library may still not fit the states (other nq)
                if tally.binary(&case, &out, (accepted == Some(false)).then_some(false)) {
                    no_null_results(tally, &case, &out);
                }
            }
        }
    }
}

/// Byte offsets of the numbers inside attribute values of an XML text.
fn attribute_numbers(xml: &str) -> Vec<(usize, usize)> {
    let bytes = xml.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while let Some(k) = xml[i..].find("=\"") {
        let start = i + k + 2;
        let Some(len) = xml[start..].find('"') else {
            break;
        };
        let mut j = start;
        while j < start + len {
            if bytes[j].is_ascii_whitespace() {
                j += 1;
                continue;
            }
            let end = (j..start + len)
                .find(|&e| bytes[e].is_ascii_whitespace())
                .unwrap_or(start + len);
            if xml[j..end].parse::<f64>().is_ok() {
                out.push((j, end));
            }
            j = end;
        }
        i = start + len + 1;
    }
    out
}

/// One text mutation of a URDF document and what it did.
fn mutate_urdf(xml: &str, rng: &mut Rng) -> (String, String) {
    let lines: Vec<&str> = xml.lines().collect();
    let numbers = attribute_numbers(xml);
    match rng.below(10) {
        0..=4 if !numbers.is_empty() => {
            let (a, b) = *rng.pick(&numbers);
            let to = *rng.pick(&NUMBER_TEXTS);
            let what = format!("'{}' at byte {a} -> {to}", &xml[a..b]);
            (format!("{}{to}{}", &xml[..a], &xml[b..]), what)
        }
        5 => {
            let k = 1 + rng.below(lines.len().saturating_sub(2).max(1));
            let mut kept = lines.clone();
            let removed = kept.remove(k.min(kept.len() - 1));
            (kept.join("\n"), format!("line removed: {}", removed.trim()))
        }
        6 => {
            let tag = *rng.pick(&[
                "link", "joint", "inertial", "mass", "origin", "axis", "parent", "child", "robot",
                "limit", "inertia",
            ]);
            let from = format!("<{tag}");
            let to = format!("<{tag}x");
            (xml.replacen(&from, &to, 1), format!("{from} renamed {to}"))
        }
        7 => {
            let attribute = *rng.pick(&["name=\"", "link=\"", "type=\"", "value=\"", "xyz=\""]);
            match xml.find(attribute) {
                Some(a) => {
                    let end =
                        a + attribute.len() + xml[a + attribute.len()..].find('"').unwrap_or(0) + 1;
                    let what = format!("attribute removed: {}", &xml[a..end]);
                    (format!("{}{}", &xml[..a], &xml[end..]), what)
                }
                None => (xml.to_string(), "unchanged".into()),
            }
        }
        8 => {
            let depth = *rng.pick(&[50usize, 101, 5000]);
            let at = xml.find("<link").unwrap_or(0);
            let nested = format!("{}{}", "<x>".repeat(depth), "</x>".repeat(depth));
            (
                format!("{}{nested}{}", &xml[..at], &xml[at..]),
                format!("nested {depth} deep"),
            )
        }
        _ => {
            let mut cut = rng.below(xml.len());
            while !xml.is_char_boundary(cut) {
                cut -= 1;
            }
            (xml[..cut].to_string(), format!("truncated at byte {cut}"))
        }
    }
}

fn urdf_cases(rng: &mut Rng, tally: &mut Tally, dir: &Path) {
    let root = repo();
    let mut originals = files(&root.join("models"), ".urdf");
    for krate in ["iorac-cli", "iorac-dynamics"] {
        originals.extend(files(
            &root.join("crates").join(krate).join("tests/data"),
            ".urdf",
        ));
    }
    for original in originals {
        let relative = original.strip_prefix(&root).expect("inside").to_path_buf();
        let xml = std::fs::read_to_string(&original).expect("urdf");
        let Ok(loaded) = load_urdf_str(&xml, "o", &UrdfOptions::default()) else {
            continue; // the invalid test robots are errors before any mutation
        };
        let nq = loaded.model.nq();
        let states = dir.join(format!("states{nq}.json"));
        std::fs::write(&states, states_for(nq)).expect("write");
        for k in 0..URDF_CASES {
            let (mutated, what) = mutate_urdf(&xml, rng);
            let case = format!("{}#{k} ({what})", relative.display());
            let accepted = tally.library(&case, || {
                let loaded = load_urdf_str(&mutated, "case.urdf", &UrdfOptions::default())
                    .map_err(|e| e.to_string())?;
                finite_at_rest(&loaded.model)
            });
            if k % 2 == 0 {
                let file = dir.join(format!("case{k}.urdf"));
                std::fs::write(&file, &mutated).expect("write");
                let out = iorac(&[
                    "dynamics",
                    "--urdf",
                    &file.display().to_string(),
                    "--states",
                    &states.display().to_string(),
                ]);
                if tally.binary(&case, &out, (accepted == Some(false)).then_some(false)) {
                    no_null_results(tally, &case, &out);
                }
            }
        }
    }
}

fn states_cases(rng: &mut Rng, tally: &mut Tally, dir: &Path) {
    let root = repo();
    let urdf = root
        .join("crates/iorac-cli/tests/data/arm3.urdf")
        .display()
        .to_string();
    let original = root.join("crates/iorac-cli/tests/data/states.json");
    let text = std::fs::read_to_string(&original).expect("states");
    let document: Json = serde_json::from_str(&text).expect("valid states");
    for k in 0..STATES_CASES {
        let (mutated, what) = match rng.below(6) {
            0 => {
                let mut cut = rng.below(text.len());
                while !text.is_char_boundary(cut) {
                    cut -= 1;
                }
                (text[..cut].to_string(), format!("truncated at byte {cut}"))
            }
            1 => {
                let depth = *rng.pick(&[20usize, 40, 100_000]);
                let t = format!("{}{text}{}", "[".repeat(depth), "]".repeat(depth));
                (t, format!("nested {depth} deep"))
            }
            _ => {
                let mut doc = document.clone();
                match mutate_tree(&mut doc, rng) {
                    Some((what, _, _)) => (doc.to_string(), what),
                    None => continue,
                }
            }
        };
        tally.cases += 1;
        let case = format!("states.json#{k} ({what})");
        let file = dir.join(format!("states_case{k}.json"));
        std::fs::write(&file, &mutated).expect("write");
        let out = iorac(&[
            "dynamics",
            "--urdf",
            &urdf,
            "--states",
            &file.display().to_string(),
        ]);
        if tally.binary(&case, &out, None) {
            tally.accepted += 1;
            no_null_results(tally, &case, &out);
        }
    }
}

/// The cases of one kind of file.
type Section = fn(&mut Rng, &mut Tally, &Path);

#[test]
fn mutated_project_files_are_accepted_or_rejected_in_one_line_never_crash() {
    let start = Instant::now();
    let dir = scratch();
    let mut rng = Rng(SEED);
    let mut tally = Tally::default();
    // the library's panics are caught and counted; keep their messages off the output
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let sections: [(&str, Section); 4] = [
        ("scenarios", scenario_cases),
        ("models", model_cases),
        ("urdf", urdf_cases),
        ("states", states_cases),
    ];
    for (name, cases) in sections {
        let before = tally.cases;
        let sub = dir.join(name);
        std::fs::create_dir_all(&sub).expect("dir");
        cases(&mut rng, &mut tally, &sub);
        println!("{name}: {} cases", tally.cases - before);
    }
    std::panic::set_hook(hook);
    println!(
        "{} cases ({} accepted, {} rejected), {} through the binary ({} simulated), {:.1} s",
        tally.cases,
        tally.accepted,
        tally.cases - tally.accepted,
        tally.binary_runs,
        tally.simulated,
        start.elapsed().as_secs_f64()
    );
    assert!(tally.cases >= 500, "only {} cases", tally.cases);
    assert!(
        tally.failures.is_empty(),
        "{} failure(s):\n{}",
        tally.failures.len(),
        tally.failures.join("\n")
    );
}
