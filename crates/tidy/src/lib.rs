//! Checks of the repository itself, run as ordinary tests (`cargo test -p tidy`), in the spirit
//! of rust-analyzer's `tidy` tests. Each rule is a function of a repository root that returns
//! its violations as messages (empty: the rule holds), so that the tests run every rule on the
//! repository and on small planted repositories that break it:
//!
//! - [`layering`]: each library crate's modules import only what its layering table allows;
//! - [`module_graph_docs`]: `docs/architecture.md` shows each crate's table as it is;
//! - [`crate_graph`]: each crate's workspace dependencies are those its row of
//!   `docs/architecture.md`'s `## Crates` table allows, every crate has a row, rows name only
//!   earlier rows;
//! - [`edge_dependencies`]: no crate with a library depends on a binary's edge (`clap`,
//!   `anyhow`, `indicatif`, `ctrlc`), even when it also builds a binary;
//! - [`forbidden_dependencies`]: what a crate must not know, as packages its normal
//!   dependency tree must not contain (the `## Forbidden dependencies` table);
//! - [`paths_a_clone_lacks`], [`broken_markdown_links`], [`issue_numbers`]: the text of the
//!   repository names no path outside it, no file that does not exist, and no issue of a
//!   tracker that is not part of it.
//!
//! A layering table is a fenced `text` block under a `# Layering` heading in a crate's
//! `src/lib.rs` docs, one row per top-level module: `name: modules it may import`, rows in an
//! order in which every row names only modules of earlier rows (so the table has no circle).
//! What counts as an import is any `crate::m` path in a module's code (comments and the
//! `#[cfg(test)]` module excluded), with `crate::Name` resolved through the crate root's
//! `pub use m::...` re-exports.
//!
//! It knows nothing of what the crates do; it reads their files as text (and asks `cargo tree`
//! for the dependency trees).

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

/// Packages that belong at a binary's edge: argument parsing, `anyhow` errors, progress bars,
/// signal handling. A crate with a library must not depend on them: Cargo gives a crate's
/// library and binary one dependency list, so the library would carry them too.
pub const EDGE_ONLY: &[&str] = &["clap", "anyhow", "indicatif", "ctrlc"];

/// The crates under `root/crates`, by directory name, sorted.
pub fn crate_names(root: &Path) -> Vec<String> {
    let mut out: Vec<String> = fs::read_dir(root.join("crates"))
        .map(|d| {
            d.flatten()
                .filter(|e| e.path().join("Cargo.toml").is_file())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    out.sort();
    out
}

/// The crates that must have a layering table: those with a library of more than one module.
pub fn layered_crates(root: &Path) -> Vec<String> {
    crate_names(root)
        .into_iter()
        .filter(|c| {
            let src = root.join("crates").join(c).join("src");
            src.join("lib.rs").is_file() && !modules(&src).is_empty()
        })
        .collect()
}

/// Rule: every layered crate ([`layered_crates`]) follows its layering table.
pub fn layering(root: &Path) -> Vec<String> {
    layered_crates(root)
        .iter()
        .flat_map(|c| layering_violations(&root.join("crates").join(c)))
        .collect()
}

fn architecture_md(root: &Path) -> Result<String, String> {
    fs::read_to_string(root.join("docs/architecture.md"))
        .map_err(|e| format!("docs/architecture.md: {e}"))
}

/// Rule: `docs/architecture.md` has a `### name` block equal to each layered crate's table.
pub fn module_graph_docs(root: &Path) -> Vec<String> {
    let md = match architecture_md(root) {
        Ok(md) => md,
        Err(e) => return vec![e],
    };
    let mut wrong = Vec::new();
    for c in layered_crates(root) {
        let lib = fs::read_to_string(root.join("crates").join(&c).join("src/lib.rs")).unwrap();
        let in_lib = parse_rows(&doc_block(&lib, "# Layering").unwrap_or_default());
        let in_md = parse_rows(&markdown_block(&md, &format!("### {c}")).unwrap_or_default());
        if in_lib != in_md {
            wrong.push(format!(
                "{c}: docs/architecture.md's `### {c}` table differs from crates/{c}/src/lib.rs's `# Layering` table"
            ));
        }
    }
    wrong
}

fn cargo_toml(root: &Path, name: &str) -> Result<String, String> {
    fs::read_to_string(root.join("crates").join(name).join("Cargo.toml"))
        .map_err(|e| format!("crates/{name}/Cargo.toml: {e}"))
}

/// Rule: the crate graph of `docs/architecture.md`'s `## Crates` table holds.
pub fn crate_graph(root: &Path) -> Vec<String> {
    let md = match architecture_md(root) {
        Ok(md) => md,
        Err(e) => return vec![e],
    };
    let Some(block) = markdown_block(&md, "## Crates") else {
        return vec!["docs/architecture.md has no `## Crates` table".into()];
    };
    let rows = parse_rows(&block);
    let workspace: BTreeSet<String> = rows.iter().map(|(n, _)| n.clone()).collect();
    let mut seen = BTreeSet::new();
    let mut wrong = Vec::new();
    for (name, allowed) in &rows {
        for a in allowed {
            if !seen.contains(a) {
                wrong.push(format!("`{name}` may depend on `{a}`, not an earlier row"));
            }
        }
        seen.insert(name.clone());
        let toml = match cargo_toml(root, name) {
            Ok(t) => t,
            Err(e) => {
                wrong.push(format!("the ## Crates table names `{name}`: {e}"));
                continue;
            }
        };
        for d in dependencies(&toml).intersection(&workspace) {
            if !allowed.contains(d) {
                wrong.push(format!(
                    "crates/{name} depends on `{d}`, which its row does not allow"
                ));
            }
        }
    }
    for n in crate_names(root) {
        if !workspace.contains(&n) {
            wrong.push(format!(
                "crates/{n} has no row in docs/architecture.md's ## Crates table"
            ));
        }
    }
    wrong
}

/// Rule: no crate with a library (`src/lib.rs`) depends on an [`EDGE_ONLY`] package.
pub fn edge_dependencies(root: &Path) -> Vec<String> {
    let mut wrong = Vec::new();
    for name in crate_names(root) {
        if !root.join("crates").join(&name).join("src/lib.rs").is_file() {
            continue;
        }
        let Ok(toml) = cargo_toml(root, &name) else {
            continue;
        };
        let deps = dependencies(&toml);
        let has_binary = root
            .join("crates")
            .join(&name)
            .join("src/main.rs")
            .is_file()
            || root.join("crates").join(&name).join("src/bin").is_dir();
        for edge in EDGE_ONLY.iter().filter(|e| deps.contains(**e)) {
            let why = if has_binary {
                " (its binary's dependencies are its library's too: the command belongs in a crate of its own)"
            } else {
                ""
            };
            wrong.push(format!(
                "library crate `{name}` depends on `{edge}`, which belongs at a binary's edge{why}"
            ));
        }
    }
    wrong
}

/// The packages of `krate`'s normal dependency tree, itself included, as `cargo tree` resolves
/// them (features unified as for building that crate alone).
pub fn normal_tree(root: &Path, krate: &str) -> Result<BTreeSet<String>, String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = std::process::Command::new(cargo)
        .current_dir(root)
        .args([
            "tree",
            "--offline",
            "-e",
            "normal",
            "--prefix",
            "none",
            "-p",
            krate,
        ])
        .output()
        .map_err(|e| format!("cannot run cargo tree: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "cargo tree -p {krate}: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    Ok(String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .map(String::from)
        .collect())
}

/// Rule: no crate's normal dependency tree (`tree(crate)`, e.g. [`normal_tree`]) holds a
/// package its row of `docs/architecture.md`'s `## Forbidden dependencies` table names.
pub fn forbidden_dependencies(
    root: &Path,
    tree: impl Fn(&str) -> Result<BTreeSet<String>, String>,
) -> Vec<String> {
    let md = match architecture_md(root) {
        Ok(md) => md,
        Err(e) => return vec![e],
    };
    let Some(block) = markdown_block(&md, "## Forbidden dependencies") else {
        return vec!["docs/architecture.md has no `## Forbidden dependencies` table".into()];
    };
    let mut wrong = Vec::new();
    for (name, forbidden) in parse_rows(&block) {
        match tree(&name) {
            Ok(packages) => {
                for f in forbidden.intersection(&packages) {
                    wrong.push(format!(
                        "`{name}` must not depend on `{f}`, but its dependency tree holds it"
                    ));
                }
            }
            Err(e) => wrong.push(e),
        }
    }
    wrong
}

/// Every line of the repository's text files ([`repo_text_files`]) that `hit` flags, as
/// `path:line: text`.
fn scan_lines(root: &Path, hit: impl Fn(&str) -> bool) -> Vec<String> {
    let mut hits = Vec::new();
    for f in repo_text_files(root) {
        let Ok(text) = fs::read_to_string(&f) else {
            continue;
        };
        for (i, line) in text.lines().enumerate() {
            if hit(line) {
                hits.push(format!(
                    "{}:{}: {}",
                    f.strip_prefix(root).unwrap().display(),
                    i + 1,
                    line.trim()
                ));
            }
        }
    }
    hits
}

/// Rule: no text file names a path outside the repository (the work tree it was made in).
pub fn paths_a_clone_lacks(root: &Path) -> Vec<String> {
    // Built from pieces so that this file does not match itself.
    let bad = [
        format!("..{}shared", '/'),
        format!("shared{}docs", '/'),
        format!("shared{}bench", '/'),
        format!("{}work{}", '/', '/'),
    ];
    scan_lines(root, |line| bad.iter().any(|b| line.contains(b.as_str())))
}

/// Whether `line` cites an issue by number (the word, then a number, `#` allowed): the
/// tracker is not part of the repository, so such a line says nothing to its reader.
pub fn cites_issue(line: &str) -> bool {
    let lower = line.to_ascii_lowercase();
    let word = ["iss", "ue"].concat();
    lower.match_indices(word.as_str()).any(|(i, _)| {
        let before = lower[..i].chars().next_back();
        if before.is_some_and(|c| c.is_ascii_alphanumeric()) {
            return false;
        }
        let after = lower[i + word.len()..]
            .strip_prefix('s')
            .unwrap_or(&lower[i + word.len()..]);
        let number = after.trim_start_matches([' ', '#']);
        number.len() < after.len() && number.starts_with(|c: char| c.is_ascii_digit())
    })
}

/// Rule: no text file cites an issue by number ([`cites_issue`]).
pub fn issue_numbers(root: &Path) -> Vec<String> {
    scan_lines(root, cites_issue)
}

/// Rule: every relative link of every markdown file points at a file that exists.
pub fn broken_markdown_links(root: &Path) -> Vec<String> {
    let mut broken = Vec::new();
    for f in repo_text_files(root) {
        if f.extension().is_none_or(|e| e != "md") {
            continue;
        }
        let text = fs::read_to_string(&f).unwrap();
        for target in markdown_links(&text) {
            if !f.parent().unwrap().join(&target).exists() {
                broken.push(format!(
                    "{}: ({target})",
                    f.strip_prefix(root).unwrap().display()
                ));
            }
        }
    }
    broken
}
