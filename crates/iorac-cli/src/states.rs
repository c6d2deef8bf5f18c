//! Reads the joint-space states of `iorac dynamics` from a STATES.json document:
//! `{"states": [state, ...]}` or a bare `[state, ...]`, each state
//! `{"q": [...], "qdot": [...], "v": [...]?, "a": [...]?}` (Slotine-Li `v`, `a` of paper
//! Eq. 16, defaulting to `v = qdot`, `a = 0`).

use std::path::Path;

use iorac_dynamics::input::{check_nesting, read_text, Syntax, MAX_NESTING_DEPTH};
use serde_json::Value;

use crate::error::CliError;

/// The keys a state may have.
const STATE_KEYS: &str = "q, qdot, v, a, zeta, zeta_dot";

/// One state as written in the file (lengths not yet checked).
#[derive(Debug, Clone, PartialEq)]
pub struct StateInput {
    /// Joint angles (rad).
    pub q: Vec<f64>,
    /// Joint rates (rad/s).
    pub qdot: Vec<f64>,
    /// Slotine-Li reference velocity (rad/s), if given.
    pub v: Option<Vec<f64>>,
    /// Slotine-Li reference acceleration (rad/s^2), if given.
    pub a: Option<Vec<f64>>,
    /// Controller reference velocity zeta of Eq. (15a), if given.
    pub zeta: Option<Vec<f64>>,
    /// Its rate zeta_dot, if given.
    pub zeta_dot: Option<Vec<f64>>,
}

/// A state whose vectors all have one entry per joint.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// Joint angles (rad).
    pub q: Vec<f64>,
    /// Joint rates (rad/s).
    pub qdot: Vec<f64>,
    /// Slotine-Li reference velocity (rad/s); `qdot` when not given.
    pub v: Vec<f64>,
    /// Slotine-Li reference acceleration (rad/s^2); zero when not given.
    pub a: Vec<f64>,
    /// Controller vectors (zeta, zeta_dot) of Eq. (15a), when both are given.
    pub zeta: Option<(Vec<f64>, Vec<f64>)>,
}

/// Largest STATES.json document read (bytes): 64 MiB, about a million states of a 7-joint
/// arm (their results are bounded separately: `dynamics_cmd::MAX_RESULT_VALUES`).
pub const MAX_STATES_BYTES: u64 = 64 * 1024 * 1024;

/// Reads the states of file `path` (`-` reads standard input), at most
/// [`MAX_STATES_BYTES`].
pub fn read_states(path: &Path) -> Result<Vec<StateInput>, CliError> {
    if path == Path::new("-") {
        let text = read_text(std::io::stdin().lock(), MAX_STATES_BYTES)
            .map_err(|e| CliError::input("<stdin>", format!("states: {e}")))?;
        return parse_states(&text, "<stdin>");
    }
    let source = path.display().to_string();
    let file = std::fs::File::open(path)
        .map_err(|e| CliError::input(&source, format!("cannot read the states file: {e}")))?;
    let text = read_text(file, MAX_STATES_BYTES).map_err(|e| CliError::input(&source, e))?;
    parse_states(&text, &source)
}

/// Parses a STATES.json document (nested at most [`MAX_NESTING_DEPTH`] levels); `source`
/// names it in errors.
pub fn parse_states(text: &str, source: &str) -> Result<Vec<StateInput>, CliError> {
    check_nesting(text, Syntax::Json, MAX_NESTING_DEPTH)
        .map_err(|e| CliError::input(format!("{source}, line {}", e.line), e.to_string()))?;
    let document: Value = serde_json::from_str(text)
        .map_err(|e| CliError::input(source, format!("not valid JSON: {e}")))?;
    let list = match &document {
        Value::Array(list) => list,
        Value::Object(map) => {
            if let Some(key) = map.keys().find(|k| k.as_str() != "states") {
                return Err(CliError::input(
                    source,
                    format!("unknown top-level key '{key}' (allowed: states)"),
                ));
            }
            match map.get("states") {
                Some(Value::Array(list)) => list,
                Some(other) => {
                    return Err(CliError::input(
                        source,
                        format!("'states' must be an array of states, found {}", kind(other)),
                    ))
                }
                None => return Err(CliError::input(
                    source,
                    "missing key 'states' (expected {\"states\": [...]} or a bare array of states)",
                )),
            }
        }
        other => {
            return Err(CliError::input(
                source,
                format!(
                    "expected {{\"states\": [...]}} or an array of states, found {}",
                    kind(other)
                ),
            ))
        }
    };
    list.iter()
        .enumerate()
        .map(|(index, value)| parse_state(value, &format!("{source}: state {index}")))
        .collect()
}

fn parse_state(value: &Value, location: &str) -> Result<StateInput, CliError> {
    let Value::Object(map) = value else {
        return Err(CliError::input(
            location,
            format!(
                "expected an object with keys {STATE_KEYS}, found {}",
                kind(value)
            ),
        ));
    };
    if let Some(key) = map
        .keys()
        .find(|k| !matches!(k.as_str(), "q" | "qdot" | "v" | "a" | "zeta" | "zeta_dot"))
    {
        return Err(CliError::input(
            location,
            format!("unknown key '{key}' (allowed: {STATE_KEYS})"),
        ));
    }
    let vector = |key: &str| -> Result<Option<Vec<f64>>, CliError> {
        let Some(value) = map.get(key) else {
            return Ok(None);
        };
        let Value::Array(items) = value else {
            return Err(CliError::input(
                location,
                format!("'{key}' must be an array of numbers, found {}", kind(value)),
            ));
        };
        items
            .iter()
            .enumerate()
            .map(|(i, item)| {
                item.as_f64().ok_or_else(|| {
                    CliError::input(
                        location,
                        format!("{key}[{i}] must be a number, found {}", kind(item)),
                    )
                })
            })
            .collect::<Result<Vec<f64>, CliError>>()
            .map(Some)
    };
    let required = |key: &str| {
        vector(key)?.ok_or_else(|| {
            CliError::input(
                location,
                format!("missing key '{key}' (required: q, qdot; optional: v, a, zeta, zeta_dot)"),
            )
        })
    };
    Ok(StateInput {
        q: required("q")?,
        qdot: required("qdot")?,
        v: vector("v")?,
        a: vector("a")?,
        zeta: vector("zeta")?,
        zeta_dot: vector("zeta_dot")?,
    })
}

impl StateInput {
    /// Checks that every vector has one entry per joint (`joint_names`, in `q` order) and
    /// fills in the defaults `v = qdot`, `a = 0`. `location` names the state in errors.
    pub fn resolve(self, joint_names: &[String], location: &str) -> Result<State, CliError> {
        let n = joint_names.len();
        let check = |key: &str, values: &[f64]| {
            if values.len() == n {
                Ok(())
            } else {
                Err(CliError::input(
                    location,
                    format!(
                        "'{key}' has {} entries, expected {n} (one per joint: {})",
                        values.len(),
                        joint_names.join(", ")
                    ),
                ))
            }
        };
        check("q", &self.q)?;
        check("qdot", &self.qdot)?;
        let v = self.v.unwrap_or_else(|| self.qdot.clone());
        check("v", &v)?;
        let a = self.a.unwrap_or_else(|| vec![0.0; n]);
        check("a", &a)?;
        let zeta = match (self.zeta, self.zeta_dot) {
            (Some(z), Some(zd)) => {
                check("zeta", &z)?;
                check("zeta_dot", &zd)?;
                Some((z, zd))
            }
            (None, None) => None,
            _ => {
                return Err(CliError::input(
                    location,
                    "'zeta' and 'zeta_dot' go together: give both or neither",
                ))
            }
        };
        Ok(State {
            q: self.q,
            qdot: self.qdot,
            v,
            a,
            zeta,
        })
    }
}

/// The JSON kind of a value, for messages.
fn kind(value: &Value) -> &'static str {
    match value {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(result: Result<Vec<StateInput>, CliError>) -> String {
        match result {
            Err(e) => e.to_string(),
            Ok(s) => panic!("expected an error, parsed {s:?}"),
        }
    }

    #[test]
    fn both_layouts_parse_to_the_same_states() {
        let bare = r#"[{"q": [0.1, 0.2], "qdot": [1, -2]}, {"q": [0, 0], "qdot": [0, 0], "v": [1, 2], "a": [3, 4]}]"#;
        let wrapped = format!("{{\"states\": {bare}}}");
        let a = parse_states(bare, "s.json").unwrap();
        let b = parse_states(&wrapped, "s.json").unwrap();
        assert_eq!(a, b);
        assert_eq!(a.len(), 2);
        assert_eq!(a[0].qdot, [1.0, -2.0]);
        assert_eq!(a[0].v, None);
        assert_eq!(a[1].a.as_deref(), Some(&[3.0, 4.0][..]));
    }

    #[test]
    fn defaults_are_v_equal_qdot_and_zero_a() {
        let s = parse_states(r#"[{"q": [0.1, 0.2], "qdot": [1, -2]}]"#, "s").unwrap();
        let names = ["j1".to_string(), "j2".to_string()];
        let state = s[0].clone().resolve(&names, "s: state 0").unwrap();
        assert_eq!(state.v, [1.0, -2.0]);
        assert_eq!(state.a, [0.0, 0.0]);
    }

    #[test]
    fn errors_name_the_state_and_the_key() {
        let cases = [
            (
                r#"[{"q": [0], "qdot": [0], "qdd": [0]}]"#,
                "s.json: state 0: unknown key 'qdd'",
            ),
            (
                r#"{"states": [], "extra": 1}"#,
                "s.json: unknown top-level key 'extra'",
            ),
            (r#"{"state": []}"#, "s.json: unknown top-level key 'state'"),
            (r#"{}"#, "s.json: missing key 'states'"),
            (
                r#"{"states": 3}"#,
                "'states' must be an array of states, found a number",
            ),
            (r#""x""#, "found a string"),
            (r#"[{"q": [0]}, 5]"#, "s.json: state 0: missing key 'qdot'"),
            (
                r#"[{"q": [0], "qdot": [0]}, 5]"#,
                "s.json: state 1: expected an object",
            ),
            (
                r#"[{"q": [0, "1"], "qdot": [0, 0]}]"#,
                "state 0: q[1] must be a number, found a string",
            ),
            (
                r#"[{"q": 0, "qdot": [0]}]"#,
                "state 0: 'q' must be an array of numbers",
            ),
            (r#"[{"q": [0], "qdot": [0]"#, "s.json: not valid JSON: "),
            (
                &format!("[\n{}{}]", "[".repeat(40), "]".repeat(40)),
                "s.json, line 2: arrays and tables are nested more than 32 levels deep",
            ),
        ];
        for (text, expected) in cases {
            let m = message(parse_states(text, "s.json"));
            assert!(m.contains(expected), "expected '{expected}' in '{m}'");
        }
    }

    #[test]
    fn wrong_lengths_name_the_key_and_the_joints() {
        let names = ["j1".to_string(), "j2".to_string()];
        let s = parse_states(r#"[{"q": [0, 0], "qdot": [0, 0], "a": [1]}]"#, "s").unwrap();
        let e = s[0].clone().resolve(&names, "s: state 0").unwrap_err();
        assert_eq!(
            e.to_string(),
            "s: state 0: 'a' has 1 entries, expected 2 (one per joint: j1, j2)"
        );
        let s = parse_states(r#"[{"q": [0, 0, 0], "qdot": [0, 0]}]"#, "s").unwrap();
        let e = s[0].clone().resolve(&names, "s: state 0").unwrap_err();
        assert!(e.to_string().contains("'q' has 3 entries, expected 2"));
    }
}
