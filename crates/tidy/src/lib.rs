//! Checks of the repository itself, run as ordinary tests (`cargo test -p tidy`), in the spirit
//! of rust-analyzer's `tidy` tests: each crate's module graph against the layering table in its
//! crate documentation, each crate's workspace dependencies against `docs/architecture.md`, and
//! no reference to a path that a clone of the repository does not have.
//!
//! A layering table is a fenced `text` block under a `# Layering` heading in a crate's
//! `src/lib.rs` docs, one row per top-level module: `name: modules it may import`, rows in an
//! order in which every row names only modules of earlier rows (so the table has no circle).
//! What counts as an import is any `crate::m` path in a module's code (comments and the
//! `#[cfg(test)]` module excluded), with `crate::Name` resolved through the crate root's
//! `pub use m::...` re-exports.
//!
//! It knows nothing of what the crates do; it reads their files as text.

#![warn(missing_docs)]

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

/// The repository root (this crate lives in `crates/tidy`).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .nth(2)
        .expect("crates/tidy sits two levels below the root")
        .to_path_buf()
}

/// One row of a layering table: a module and the modules it may import.
pub type Row = (String, BTreeSet<String>);

/// The lines of a fenced `text` block that follows `heading` in the `//!` docs of `lib_rs`.
pub fn doc_block<'a>(lib_rs: &'a str, heading: &str) -> Option<Vec<&'a str>> {
    let docs: Vec<&str> = lib_rs
        .lines()
        .filter_map(|l| l.trim_start().strip_prefix("//!"))
        .map(str::trim)
        .collect();
    let start = docs.iter().position(|l| *l == heading)?;
    let open = start + docs[start..].iter().position(|l| *l == "```text")?;
    let close = open + 1 + docs[open + 1..].iter().position(|l| *l == "```")?;
    Some(docs[open + 1..close].to_vec())
}

/// Parses `name: a b c   # comment` rows.
pub fn parse_rows(lines: &[&str]) -> Vec<Row> {
    lines
        .iter()
        .filter(|l| !l.trim().is_empty())
        .map(|row| {
            let rule = row.split('#').next().unwrap_or("");
            let (name, imports) = rule
                .split_once(':')
                .unwrap_or_else(|| panic!("a layering row is `module: imports`, got `{row}`"));
            (
                name.trim().to_string(),
                imports.split_whitespace().map(String::from).collect(),
            )
        })
        .collect()
}

/// The top-level module of every library source file under `src` (`a.rs`, `a/mod.rs`,
/// `a/b/c.rs` all belong to `a`), with the file; `lib.rs`, `main.rs` and `src/bin` are not
/// library modules.
pub fn modules(src: &Path) -> Vec<(String, PathBuf)> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for entry in fs::read_dir(dir).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|e| e == "rs") {
                out.push(p);
            }
        }
    }
    let mut files = Vec::new();
    walk(src, &mut files);
    let mut out = Vec::new();
    for p in files {
        let rel = p.strip_prefix(src).unwrap();
        let first = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        if first == "bin" || rel == Path::new("lib.rs") || rel == Path::new("main.rs") {
            continue;
        }
        let top = first.trim_end_matches(".rs").to_string();
        out.push((top, p));
    }
    out.sort();
    out
}

/// Names the crate root re-exports (`pub use m::{A, b::C};` -> A and C come from `m`).
pub fn reexports(lib_rs: &str) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    let code = strip_comments(lib_rs);
    for stmt in code.split(';') {
        let Some(rest) = stmt.trim().strip_prefix("pub use ") else {
            continue;
        };
        let rest = rest.trim();
        let Some((module, items)) = rest.split_once("::") else {
            continue;
        };
        let names: Vec<&str> = if let Some(group) = items.trim().strip_prefix('{') {
            group.trim_end_matches('}').split(',').collect()
        } else {
            vec![items]
        };
        for n in names {
            let last = n.trim().rsplit("::").next().unwrap_or("").trim();
            let last = last.split(" as ").last().unwrap_or(last).trim();
            if !last.is_empty() {
                out.insert(last.to_string(), module.trim().to_string());
            }
        }
    }
    out
}

/// The text without `//` comments and without everything from `#[cfg(test)]` on (a test
/// module may use anything).
pub fn strip_comments(text: &str) -> String {
    text.lines()
        .take_while(|l| l.trim() != "#[cfg(test)]")
        .map(|l| l.split("//").next().unwrap())
        .collect::<Vec<_>>()
        .join("\n")
}

/// The modules of the crate a file's code names as `crate::m` (also inside `crate::{a, b}`
/// groups), with root re-exports resolved to their module.
pub fn imports(text: &str, roots: &BTreeMap<String, String>) -> BTreeSet<String> {
    let code = strip_comments(text);
    let mut out = BTreeSet::new();
    let mut add = |m: &str| {
        let m = m.trim();
        if m.is_empty() {
            return;
        }
        out.insert(roots.get(m).cloned().unwrap_or_else(|| m.to_string()));
    };
    for (i, _) in code.match_indices("crate::") {
        let rest = &code[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let group = &group[..group.find('}').unwrap_or(group.len())];
            for item in group.split(',') {
                add(item.trim().split("::").next().unwrap());
            }
        } else {
            let m: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            add(&m);
        }
    }
    out
}

/// Every way a crate's layering can be wrong, as messages (empty: it holds).
pub fn layering_violations(crate_dir: &Path) -> Vec<String> {
    let lib = fs::read_to_string(crate_dir.join("src/lib.rs")).unwrap();
    let name = crate_dir.file_name().unwrap().to_string_lossy();
    let Some(block) = doc_block(&lib, "# Layering") else {
        return vec![format!("{name}: src/lib.rs has no `# Layering` table")];
    };
    let rows = parse_rows(&block);
    let mut wrong = Vec::new();
    let mut seen = BTreeSet::new();
    for (m, allowed) in &rows {
        for a in allowed {
            if !seen.contains(a) {
                wrong.push(format!(
                    "{name}: `{m}` may import `{a}`, which is not in an earlier row (a circle is possible)"
                ));
            }
        }
        if !seen.insert(m.clone()) {
            wrong.push(format!("{name}: `{m}` has two rows"));
        }
    }
    let table: BTreeMap<_, _> = rows.into_iter().collect();
    let roots = reexports(&lib);
    for (m, path) in modules(&crate_dir.join("src")) {
        let Some(allowed) = table.get(&m) else {
            wrong.push(format!(
                "{name}: module `{m}` ({}) has no row in the layering table",
                path.display()
            ));
            continue;
        };
        let text = fs::read_to_string(&path).unwrap();
        for used in imports(&text, &roots) {
            if used != m && !allowed.contains(&used) && table.contains_key(&used) {
                wrong.push(format!(
                    "{name}: {} imports crate::{used}, which its row does not allow",
                    path.display()
                ));
            }
        }
    }
    for m in table.keys() {
        if !modules(&crate_dir.join("src")).iter().any(|(n, _)| n == m) {
            wrong.push(format!(
                "{name}: the table names `{m}`, which is not a module"
            ));
        }
    }
    wrong
}

/// The `[dependencies]` names of a crate's Cargo.toml (not dev- or build-dependencies).
pub fn dependencies(cargo_toml: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut in_deps = false;
    for line in cargo_toml.lines() {
        let l = line.trim();
        if l.starts_with('[') {
            in_deps = l == "[dependencies]";
            continue;
        }
        if in_deps && !l.is_empty() && !l.starts_with('#') {
            let key = l.split(['=', '.']).next().unwrap().trim();
            out.insert(key.to_string());
        }
    }
    out
}

/// The lines of the fenced `text` block under the markdown heading `heading` (`## Name`).
pub fn markdown_block<'a>(md: &'a str, heading: &str) -> Option<Vec<&'a str>> {
    let lines: Vec<&str> = md.lines().collect();
    let start = lines.iter().position(|l| l.trim() == heading)?;
    let open = start + lines[start..].iter().position(|l| l.trim() == "```text")?;
    let close = open + 1 + lines[open + 1..].iter().position(|l| l.trim() == "```")?;
    Some(lines[open + 1..close].to_vec())
}

/// Files of the repository worth checking as text: everything but build output, virtual
/// environments, run directories and fuzz corpora.
pub fn repo_text_files(root: &Path) -> Vec<PathBuf> {
    const SKIP_DIRS: &[&str] = &[
        ".git",
        "target",
        "runs",
        "out",
        "node_modules",
        "corpus",
        "artifacts",
        "__pycache__",
    ];
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let Ok(entries) = fs::read_dir(dir) else {
            return;
        };
        for entry in entries.flatten() {
            let p = entry.path();
            let name = entry.file_name().to_string_lossy().into_owned();
            if p.is_dir() {
                let skip = SKIP_DIRS.contains(&name.as_str())
                    || name.starts_with("target-")
                    || name.starts_with(".venv");
                if !skip {
                    walk(&p, out);
                }
            } else if [
                ".rs", ".md", ".toml", ".sh", ".py", ".xml", ".yml", ".yaml", ".txt",
            ]
            .iter()
            .any(|e| name.ends_with(e))
                || name == "run"
            {
                out.push(p);
            }
        }
    }
    let mut out = Vec::new();
    walk(root, &mut out);
    out.sort();
    out
}

/// Relative link targets of a markdown text (`[text](target)`), without anchors; web
/// addresses, `mailto:` and pure anchors are left out.
pub fn markdown_links(md: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_code = false;
    for line in md.lines() {
        if line.trim_start().starts_with("```") {
            in_code = !in_code;
            continue;
        }
        if in_code {
            continue;
        }
        let mut rest = line;
        while let Some(i) = rest.find("](") {
            let after = &rest[i + 2..];
            let Some(end) = after.find(')') else { break };
            let target = after[..end].split('#').next().unwrap().trim();
            let web = target.contains("://") || target.starts_with("mailto:");
            if !target.is_empty() && !web && !target.contains(' ') {
                out.push(target.to_string());
            }
            rest = &after[end..];
        }
    }
    out
}
