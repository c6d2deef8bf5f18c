//! Line numbers of keys in a scenario's TOML text, for error messages: `controller.c1`,
//! `blocks[1].p_true`, `initial.q[2]` are found by walking the parsed document with spans.
//! A key that is absent is located at its nearest present parent.

use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// The source text of a scenario and its name (for `file, line N` locations).
#[derive(Clone, Debug)]
pub struct SourceText {
    /// Shown file name.
    pub name: String,
    /// The TOML text.
    pub text: String,
}

/// One step of a dotted key.
enum Step<'a> {
    Key(&'a str),
    Index(usize),
}

fn steps(key: &str) -> Vec<Step<'_>> {
    let mut out = Vec::new();
    for part in key.split('.') {
        let (name, rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if !name.is_empty() {
            out.push(Step::Key(name));
        }
        for index in rest.split('[').filter(|s| !s.is_empty()) {
            let digits = index.trim_end_matches(']');
            match digits.parse() {
                Ok(i) => out.push(Step::Index(i)),
                Err(_) => return out,
            }
        }
    }
    out
}

impl SourceText {
    /// The 1-based line of `key` (or of its nearest present parent); `None` if the text does
    /// not parse.
    pub fn line_of(&self, key: &str) -> Option<usize> {
        let root = DeTable::parse(&self.text).ok()?;
        let mut span = root.span();
        let mut table: Option<&DeTable<'_>> = Some(root.get_ref());
        let mut value: Option<&Spanned<DeValue<'_>>> = None;
        for step in steps(key) {
            let next = match (step, table, value) {
                (Step::Key(k), Some(t), _) => t.get(k),
                (Step::Key(k), None, Some(v)) => v.get_ref().get(k),
                (Step::Index(i), _, Some(v)) => v.get_ref().get(i),
                _ => None,
            };
            let Some(v) = next else { break };
            span = v.span();
            value = Some(v);
            table = None;
        }
        Some(
            self.text[..span.start.min(self.text.len())]
                .matches('\n')
                .count()
                + 1,
        )
    }

    /// The dotted key (`timing.duration_s`, `blocks[1].p_true[2]`) of the innermost value
    /// whose text contains byte `offset`; `None` if the text does not parse or no value
    /// contains it.
    pub fn key_at(&self, offset: usize) -> Option<String> {
        iorac_dynamics::input::toml_key_at(&self.text, offset)
    }

    /// `name, line N` of `key`.
    pub fn location(&self, key: &str) -> String {
        match self.line_of(key) {
            Some(line) => format!("{}, line {line}", self.name),
            None => self.name.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn source() -> SourceText {
        SourceText {
            name: "s.toml".into(),
            text: "name = \"x\"\n\n[controller]\nk1 = 4.0\nc1 = 2.0\n\n[[blocks]]\nname = \"a\"\n\n[[blocks]]\nname = \"b\"\np_true = [\n  1.0,\n  2.0,\n]\n".into(),
        }
    }

    #[test]
    fn keys_tables_and_indices_have_their_lines() {
        let s = source();
        assert_eq!(s.line_of("name"), Some(1));
        assert_eq!(s.line_of("controller.c1"), Some(5));
        assert_eq!(s.line_of("blocks[1].name"), Some(11));
        assert_eq!(s.line_of("blocks[1].p_true[1]"), Some(14));
        assert_eq!(s.location("controller.k1"), "s.toml, line 4");
    }

    #[test]
    fn an_absent_key_is_located_at_its_parent() {
        let s = source();
        assert_eq!(s.line_of("controller.k2"), s.line_of("controller"));
        assert_eq!(s.line_of("blocks[1].gamma_inv"), s.line_of("blocks[1]"));
    }

    #[test]
    fn the_key_of_a_byte_is_its_innermost_value() {
        let s = source();
        let at = |needle: &str| s.key_at(s.text.find(needle).expect("in the text"));
        assert_eq!(at("4.0").as_deref(), Some("controller.k1"));
        assert_eq!(at("2.0,").as_deref(), Some("blocks[1].p_true[1]"));
        assert_eq!(at("\"b\"").as_deref(), Some("blocks[1].name"));
        // a key's own text is inside no value
        assert_eq!(at("name = \"x\""), None);
    }
}
