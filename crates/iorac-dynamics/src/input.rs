//! Bounded reading of description files: a file larger than a limit (or a stream that
//! never ends, such as `/dev/zero`) is refused after reading at most the limit plus one
//! byte, instead of being read until memory runs out; and a bound on how deeply the arrays
//! and tables of a TOML or JSON text nest, checked by a scan before the text is parsed.

use std::io::Read;
use std::path::Path;

use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// Largest URDF document read (bytes): 32 MiB, far above any robot description (the largest
/// published ones, with many links and inline geometry, are a few MiB).
pub const MAX_URDF_BYTES: u64 = 32 * 1024 * 1024;

/// Largest TOML model description read (bytes): 8 MiB.
pub const MAX_MODEL_FILE_BYTES: u64 = 8 * 1024 * 1024;

/// Deepest XML element nesting accepted in a URDF document (`<robot>` is level 1). Robot
/// descriptions nest 5 to 8 levels (`robot/link/visual/geometry/mesh`, Gazebo plugins); the
/// limit keeps the recursive XML parser far from overflowing its stack.
pub const MAX_XML_DEPTH: usize = 100;

/// Deepest nesting of arrays and tables (inline tables, JSON objects) accepted in a TOML or
/// JSON document (`[[1]]` nests 2 levels). Model descriptions, scenarios and state files
/// nest at most 4 levels (a matrix in a table in an array of tables); the limit keeps the
/// recursive parsers far from overflowing their stacks.
pub const MAX_NESTING_DEPTH: usize = 32;

/// Reads the text file at `path`, refusing more than `limit` bytes. The error is one line
/// in the user's terms (`cannot read the file: ...`, `the file is larger than ... bytes`).
pub fn read_text_file(path: &Path, limit: u64) -> std::result::Result<String, String> {
    let file = std::fs::File::open(path).map_err(|e| format!("cannot read the file: {e}"))?;
    read_text(file, limit)
}

/// Reads a whole text stream (a file, standard input), refusing more than `limit` bytes;
/// errors as [`read_text_file`].
pub fn read_text(stream: impl Read, limit: u64) -> std::result::Result<String, String> {
    let mut bytes = Vec::new();
    stream
        .take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read the file: {e}"))?;
    if bytes.len() as u64 > limit {
        return Err(format!(
            "the file is larger than {limit} bytes ({} MiB), the most this input may have; is \
             it the right file?",
            limit / (1024 * 1024)
        ));
    }
    String::from_utf8(bytes)
        .map_err(|e| format!("cannot read the file: it is not UTF-8 text ({e})"))
}

/// A number as messages show it: shortest round-trip form, with an exponent when it is
/// large or small (`1e300`, `2.5e-7`, not 300 digits), `inf`, `-inf` and `NaN` as such.
pub fn number(x: f64) -> String {
    let magnitude = x.abs();
    if x.is_finite() && x != 0.0 && !(1e-4..1e6).contains(&magnitude) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// A parser's message as one line in the user's terms: runs of white space (line breaks
/// included) folded into single spaces and long numbers shortened ([`shorten_numbers`]).
pub fn one_line(text: &str) -> String {
    shorten_numbers(&text.split_whitespace().collect::<Vec<_>>().join(" "))
}

/// `text` with every decimal number of more than 20 digits (a parser's rendering of `1e300`
/// as 300 digits) shown as [`number`] shows it; other text is unchanged.
pub fn shorten_numbers(text: &str) -> String {
    let bytes = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < bytes.len() {
        if !bytes[i].is_ascii_digit() {
            let next = text[i..].chars().next().map_or(1, char::len_utf8);
            out.push_str(&text[i..i + next]);
            i += next;
            continue;
        }
        let start = i;
        while i < bytes.len() && (bytes[i].is_ascii_digit() || bytes[i] == b'.') {
            i += 1;
        }
        let run = &text[start..i];
        let digits = run.bytes().filter(u8::is_ascii_digit).count();
        match run.parse::<f64>() {
            Ok(x) if digits > 20 => out.push_str(&number(x)),
            _ => out.push_str(run),
        }
    }
    out
}

/// The syntax of a text whose nesting [`check_nesting`] bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Syntax {
    /// TOML: `#` comments, basic (`"`, `"""`) and literal (`'`, `'''`) strings.
    Toml,
    /// JSON: `"` strings.
    Json,
}

/// A text nested deeper than allowed: the line of the first bracket too deep and the limit.
/// Its message (`Display`) is one line without the line number, for the caller's location.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TooDeep {
    /// 1-based line of the first opening bracket or brace beyond the limit.
    pub line: usize,
    /// The limit.
    pub limit: usize,
}

impl std::fmt::Display for TooDeep {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "arrays and tables are nested more than {0} levels deep; a description nests a \
             few levels, at most {0} are accepted",
            self.limit
        )
    }
}

/// Checks that the arrays and tables of a TOML or JSON `text` nest at most `limit` levels
/// (brackets and braces outside strings and comments are counted; `[table]` headers of TOML
/// count as one level). It is a bound, not a parser: a malformed text is left to the parser.
pub fn check_nesting(text: &str, syntax: Syntax, limit: usize) -> std::result::Result<(), TooDeep> {
    let bytes = text.as_bytes();
    let (mut depth, mut line, mut i) = (0usize, 1usize, 0usize);
    while i < bytes.len() {
        let c = bytes[i];
        match c {
            b'\n' => line += 1,
            b'#' if syntax == Syntax::Toml => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            b'"' | b'\'' if c == b'"' || syntax == Syntax::Toml => {
                let triple = syntax == Syntax::Toml && bytes[i..].starts_with(&[c, c, c]);
                let escapes = c == b'"';
                i += if triple { 3 } else { 1 };
                while i < bytes.len() {
                    let b = bytes[i];
                    if b == b'\n' {
                        if !triple {
                            break;
                        }
                        line += 1;
                    }
                    if escapes && b == b'\\' {
                        if bytes.get(i + 1) == Some(&b'\n') {
                            line += 1;
                        }
                        i += 2;
                        continue;
                    }
                    if b == c && (!triple || bytes[i..].starts_with(&[c, c, c])) {
                        i += if triple { 3 } else { 1 };
                        break;
                    }
                    i += 1;
                }
                continue;
            }
            b'[' | b'{' => {
                depth += 1;
                if depth > limit {
                    return Err(TooDeep { line, limit });
                }
            }
            b']' | b'}' => depth = depth.saturating_sub(1),
            _ => {}
        }
        i += 1;
    }
    Ok(())
}

/// The dotted key (`timing.duration_s`, `blocks[1].p_true[2]`) of the innermost value of
/// the TOML `text` whose text contains byte `offset` (where a parser's error points);
/// `None` if the text does not parse or no value contains it. Call it on a text whose
/// nesting [`check_nesting`] has bounded.
pub fn toml_key_at(text: &str, offset: usize) -> Option<String> {
    let root = DeTable::parse(text).ok()?;
    let mut found = None;
    let entries = root
        .get_ref()
        .iter()
        .map(|(k, v)| (k.get_ref().to_string(), v))
        .collect();
    innermost(entries, offset, 0, &mut found);
    found.map(|(_, key)| key)
}

/// Walks `entries` (key, value) and their children, keeping in `found` the deepest key
/// whose value's span contains `offset` (a table given by a `[header]` has no span around
/// its keys, so children are searched whatever their parent's span). The depth is bounded
/// by the nesting limit checked before parsing.
fn innermost(
    entries: Vec<(String, &Spanned<DeValue<'_>>)>,
    offset: usize,
    depth: usize,
    found: &mut Option<(usize, String)>,
) {
    for (key, value) in entries {
        if value.span().contains(&offset) && found.as_ref().is_none_or(|(d, _)| depth >= *d) {
            *found = Some((depth, key.clone()));
        }
        match value.get_ref() {
            DeValue::Table(t) => innermost(
                t.iter()
                    .map(|(k, v)| (format!("{key}.{}", k.get_ref()), v))
                    .collect(),
                offset,
                depth + 1,
                found,
            ),
            DeValue::Array(a) => innermost(
                a.iter()
                    .enumerate()
                    .map(|(i, v)| (format!("{key}[{i}]"), v))
                    .collect(),
                offset,
                depth + 1,
                found,
            ),
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_over_the_limit_is_refused_and_one_under_is_read() {
        let dir = std::env::temp_dir().join(format!("iorac-input-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("ten.txt");
        std::fs::write(&path, "0123456789").unwrap();
        assert_eq!(read_text_file(&path, 10).unwrap(), "0123456789");
        let e = read_text_file(&path, 9).unwrap_err();
        assert!(e.contains("larger than 9 bytes"), "{e}");
        let e = read_text_file(&dir.join("missing.txt"), 9).unwrap_err();
        assert!(e.starts_with("cannot read the file"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn numbers_are_shown_short() {
        assert_eq!(number(1e300), "1e300");
        assert_eq!(number(-2.5e-7), "-2.5e-7");
        assert_eq!(number(4611686018427387904.0), "4.611686018427388e18");
        assert_eq!(number(0.25), "0.25");
        assert_eq!(number(0.0), "0");
        assert_eq!(number(123456.5), "123456.5");
        assert_eq!(number(1234567.5), "1.2345675e6");
        assert_eq!(number(f64::INFINITY), "inf");
        assert_eq!(number(f64::NEG_INFINITY), "-inf");
        assert_eq!(number(f64::NAN), "NaN");
    }

    #[test]
    fn long_numbers_in_messages_are_shortened() {
        let long = format!(
            "invalid type: floating point `-1{}.0`, expected usize",
            "0".repeat(300)
        );
        assert_eq!(
            shorten_numbers(&long),
            "invalid type: floating point `-1e300`, expected usize"
        );
        let tiny = format!("`0.{}1`", "0".repeat(299));
        assert_eq!(shorten_numbers(&tiny), "`1e-300`");
        let plain = "line 12: 4611686018427387904 entries, 0.25 s, état 3";
        assert_eq!(shorten_numbers(plain), plain);
    }

    #[test]
    fn nesting_is_counted_outside_strings_and_comments() {
        let toml = "a = [[1, 2], [3]]\n[t]\nb = { c = [1] }\n";
        assert_eq!(check_nesting(toml, Syntax::Toml, 2), Ok(()));
        let e = check_nesting(toml, Syntax::Toml, 1).unwrap_err();
        assert_eq!(e, TooDeep { line: 1, limit: 1 });
        assert!(e.to_string().contains("more than 1 levels deep"), "{e}");
        // brackets in strings, literal strings, multi-line strings and comments do not count
        let quoted = "a = \"[[[\\\"[[\"\nb = '[[['\nc = \"\"\"\n[[[\n\"\"\"\n# [[[[\nd = [1]\n";
        assert_eq!(check_nesting(quoted, Syntax::Toml, 1), Ok(()));
        let e = check_nesting(&format!("{quoted}e = [[2]]\n"), Syntax::Toml, 1).unwrap_err();
        assert_eq!(e.line, 8);
        let json = r#"{"s": "[[[{{", "q": [[1], [2]]}"#;
        assert_eq!(check_nesting(json, Syntax::Json, 3), Ok(()));
        assert!(check_nesting(json, Syntax::Json, 2).is_err());
        // a JSON text has no comments and no single-quoted strings
        assert!(check_nesting("[\"#\", '[[[']", Syntax::Json, 3).is_err());
        let deep = "[".repeat(100_000);
        assert!(check_nesting(&deep, Syntax::Json, MAX_NESTING_DEPTH).is_err());
    }

    #[cfg(unix)]
    #[test]
    fn an_endless_stream_is_refused_after_the_limit() {
        let e = read_text_file(Path::new("/dev/zero"), 1 << 20).unwrap_err();
        assert!(e.contains("larger than 1048576 bytes"), "{e}");
    }
}
