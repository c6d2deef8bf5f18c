//! Every repository path that a source comment, a scenario or a document cites must exist,
//! and every `#anchor` on a Markdown path must name a heading of that file (GitHub's slug of
//! the heading text) or an explicit `<a id="...">` in it.
//!
//! Scanned: the `.rs`, `.toml` and `.md` files of the repository (not `target/`, `.git/`,
//! `node_modules/`). A citation is
//! * a bare path starting with `docs/`, `models/`, `scenarios/` or `crates/` (relative to the
//!   repository root; in a Markdown file also accepted relative to the file's directory), with an optional
//!   `#anchor`;
//! * in `.toml` files, such a path after `../` steps, relative to the file;
//! * in Markdown, the target of a link `[text](target)` (relative to the file; `#anchor`
//!   alone is an anchor of the file itself; web addresses are skipped).
//!
//! Patterns are not citations: a path followed by `*`, `{` or `<`, or containing `...`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Component, Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("repository root")
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<_> = entries.flatten().map(|e| e.path()).collect();
    entries.sort();
    for p in entries {
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if p.is_dir() {
            if !matches!(name, "target" | ".git" | "node_modules") {
                walk(&p, out);
            }
        } else if name.ends_with(".rs") || name.ends_with(".toml") || name.ends_with(".md") {
            out.push(p);
        }
    }
}

/// `a/b/../c` -> `a/c` (no file-system access).
fn normalise(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            other => out.push(other.as_os_str()),
        }
    }
    out
}

/// GitHub's anchor of a heading: lower case, punctuation dropped (letters, digits, `-`, `_`
/// and spaces kept), spaces to `-`.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, '-' | '_' | ' '))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The anchors of a Markdown text: heading slugs (repeated headings get `-1`, `-2`, ...) and
/// explicit `<a id="...">` / `<a name="...">` anchors. Lines inside code fences are skipped.
fn anchors(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    let mut fence = false;
    for line in text.lines() {
        let trimmed = line.trim_start();
        if trimmed.starts_with("```") || trimmed.starts_with("~~~") {
            fence = !fence;
            continue;
        }
        if fence {
            continue;
        }
        let hashes = line.chars().take_while(|&c| c == '#').count();
        if (1..=6).contains(&hashes) && line[hashes..].starts_with(' ') {
            let text = line[hashes..].trim().trim_end_matches('#').trim();
            let base = slug(text);
            let n = seen.entry(base.clone()).or_insert(0);
            out.insert(if *n == 0 {
                base.clone()
            } else {
                format!("{base}-{n}")
            });
            *n += 1;
        }
        for attr in ["<a id=\"", "<a name=\""] {
            let mut rest = line;
            while let Some(i) = rest.find(attr) {
                rest = &rest[i + attr.len()..];
                if let Some(end) = rest.find('"') {
                    out.insert(rest[..end].to_string());
                }
            }
        }
    }
    out
}

/// One cited path: where it is cited, the candidate files (first existing one wins) and the
/// anchor.
struct Citation {
    at: String,
    text: String,
    candidates: Vec<PathBuf>,
    anchor: Option<String>,
}

fn is_path_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | '/')
}

fn is_anchor_char(c: char) -> bool {
    c.is_alphanumeric() || matches!(c, '_' | '-')
}

/// Splits `path#anchor`.
fn split_anchor(s: &str) -> (&str, Option<String>) {
    match s.split_once('#') {
        Some((p, a)) => (p, Some(a.to_string())),
        None => (s, None),
    }
}

/// The citations of one line of `file` (relative name `rel`, repository root `root`).
fn citations_of_line(
    root: &Path,
    file: &Path,
    rel: &str,
    line_no: usize,
    line: &str,
) -> Vec<Citation> {
    let mut out = Vec::new();
    let dir = file.parent().unwrap_or(root).to_path_buf();
    let markdown = rel.ends_with(".md");
    // `../` paths are relative to the file in a TOML file; in Markdown they are checked as
    // link targets only (a bare one is usually quoted from a scenario file).
    let relative_ok = rel.ends_with(".toml");
    let at = format!("{rel}:{line_no}");
    // Markdown link targets.
    if markdown {
        let mut rest = line;
        while let Some(i) = rest.find("](") {
            rest = &rest[i + 2..];
            let Some(end) = rest.find(')') else { break };
            let target = rest[..end].trim();
            rest = &rest[end..];
            let target = target.split_whitespace().next().unwrap_or("");
            // Only targets that look like a path (not `](0, 1)` in a formula, not a web
            // address).
            if target.is_empty()
                || target.contains("://")
                || !target
                    .chars()
                    .all(|c| is_path_char(c) || c == '#' || c.is_alphanumeric())
            {
                continue;
            }
            let (path, anchor) = split_anchor(target);
            let candidates = if path.is_empty() {
                vec![file.to_path_buf()]
            } else {
                vec![normalise(&dir.join(path))]
            };
            out.push(Citation {
                at: at.clone(),
                text: target.to_string(),
                candidates,
                anchor,
            });
        }
    }
    // Bare paths.
    let bytes: Vec<char> = line.chars().collect();
    let mut i = 0;
    while i < bytes.len() {
        let starts = ["docs/", "models/", "scenarios/", "crates/"]
            .iter()
            .find(|s| bytes[i..].iter().take(s.len()).copied().eq(s.chars()));
        let Some(start) = starts else {
            i += 1;
            continue;
        };
        // Walk back over `../` steps.
        let mut from = i;
        while from >= 3 && bytes[from - 3..from].iter().collect::<String>() == "../" {
            from -= 3;
        }
        let before = if from > 0 {
            Some(bytes[from - 1])
        } else {
            None
        };
        let mut end = i + start.len();
        while end < bytes.len() && is_path_char(bytes[end]) {
            end += 1;
        }
        let mut path: String = bytes[i..end].iter().collect();
        while path.ends_with('.') || path.ends_with('/') {
            path.pop();
        }
        let path_end = i + path.chars().count();
        let mut anchor = None;
        let mut after = path_end;
        if after < bytes.len() && bytes[after] == '#' {
            let mut e = after + 1;
            while e < bytes.len() && is_anchor_char(bytes[e]) {
                e += 1;
            }
            let mut a: String = bytes[after + 1..e].iter().collect();
            while a.ends_with('-') || a.ends_with('_') {
                a.pop();
            }
            if !a.is_empty() {
                anchor = Some(a);
            }
            after = e;
        }
        let next = bytes.get(path_end).copied();
        let pattern = path.contains("...") || matches!(next, Some('*' | '{' | '<'));
        let dotted = from < i;
        let boundary = before.is_none_or(|c| !(is_path_char(c) || c == '\\'));
        i = after.max(i + 1);
        if pattern || !boundary || path.len() <= start.len() || (dotted && !relative_ok) {
            continue;
        }
        let candidates = if dotted {
            let rel_path: String = bytes[from..path_end].iter().collect();
            vec![normalise(&dir.join(rel_path))]
        } else if markdown {
            vec![root.join(&path), normalise(&dir.join(&path))]
        } else {
            vec![root.join(&path)]
        };
        out.push(Citation {
            at: at.clone(),
            text: match &anchor {
                Some(a) => format!("{path}#{a}"),
                None => path.clone(),
            },
            candidates,
            anchor,
        });
    }
    out
}

#[test]
fn every_cited_repository_path_and_anchor_exists() {
    let root = root();
    let mut files = Vec::new();
    walk(&root, &mut files);
    assert!(
        files.len() > 50,
        "found only {} files under {}",
        files.len(),
        root.display()
    );
    let mut anchor_cache: BTreeMap<PathBuf, BTreeSet<String>> = BTreeMap::new();
    let mut problems = Vec::new();
    let mut checked = 0usize;
    for file in &files {
        let Ok(text) = std::fs::read_to_string(file) else {
            continue;
        };
        let rel = file
            .strip_prefix(&root)
            .unwrap_or(file)
            .display()
            .to_string();
        for (n, line) in text.lines().enumerate() {
            for c in citations_of_line(&root, file, &rel, n + 1, line) {
                checked += 1;
                let Some(target) = c.candidates.iter().find(|p| p.exists()) else {
                    problems.push(format!("{}: `{}`: no such file or directory", c.at, c.text));
                    continue;
                };
                let Some(anchor) = &c.anchor else { continue };
                if target.extension().and_then(|e| e.to_str()) != Some("md") {
                    continue;
                }
                let set = anchor_cache.entry(target.clone()).or_insert_with(|| {
                    anchors(&std::fs::read_to_string(target).unwrap_or_default())
                });
                if !set.contains(anchor.as_str()) {
                    problems.push(format!(
                        "{}: `{}`: {} has no heading or <a id> with anchor '#{anchor}'",
                        c.at,
                        c.text,
                        target.strip_prefix(&root).unwrap_or(target).display()
                    ));
                }
            }
        }
    }
    assert!(
        checked > 100,
        "only {checked} citations found: is the scanner broken?"
    );
    assert!(
        problems.is_empty(),
        "{} broken citation(s):\n{}",
        problems.len(),
        problems.join("\n")
    );
}

#[test]
fn slugs_follow_github() {
    assert_eq!(slug("Long run"), "long-run");
    assert_eq!(
        slug("Fig. 4: disturbance, PD vs SMC vs IO-RAC (`scenarios/fig4.toml`)"),
        "fig-4-disturbance-pd-vs-smc-vs-io-rac-scenariosfig4toml"
    );
    assert_eq!(
        slug("`iorac run` — simulate one scenario"),
        "iorac-run--simulate-one-scenario"
    );
    let a = anchors("# A\n## A\n```sh\n# not a heading\n```\n<a id=\"x-1\"></a>\n");
    assert!(a.contains("a") && a.contains("a-1") && a.contains("x-1"));
    assert!(!a.contains("not-a-heading"));
}

/// Nothing may cite the working notes that are not part of the repository (the project's
/// shared specification and fixtures outside it): such a citation cannot be followed from a
/// clone. The patterns are assembled from pieces so that this file does not match itself.
#[test]
fn nothing_cites_files_outside_the_repository() {
    let root = root();
    let mut files = Vec::new();
    walk(&root, &mut files);
    let shared = ["shared", "/"].concat();
    let patterns: Vec<String> = vec![
        format!("{shared}spec"),
        format!("{shared}fixtures"),
        format!("../{shared}"),
        ["spec", " arm4d.md"].concat(),
        ["spec", " tawe.md"].concat(),
        ["spec", " experiments.md"].concat(),
        ["spec", " estimation.md"].concat(),
    ];
    let mut problems = Vec::new();
    for file in &files {
        let Ok(text) = std::fs::read_to_string(file) else {
            continue;
        };
        let rel = file
            .strip_prefix(&root)
            .unwrap_or(file)
            .display()
            .to_string();
        for (n, line) in text.lines().enumerate() {
            for p in &patterns {
                if line.contains(p.as_str()) {
                    problems.push(format!("{rel}:{}: cites `{p}...`", n + 1));
                }
            }
        }
    }
    assert!(
        problems.is_empty(),
        "{} citation(s) of files outside the repository:\n{}",
        problems.len(),
        problems.join("\n")
    );
}
