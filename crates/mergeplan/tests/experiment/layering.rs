//! The layering table of the crate documentation (`src/lib.rs`, *Layering*) holds: every
//! module of the library has a row, its rows name only modules of earlier rows (so the table
//! has no circle), and every `crate::` path in a module's code is to a module its row allows.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// The rows of the table, in order: module and the modules it may import.
fn table() -> Vec<(String, BTreeSet<String>)> {
    let lib = fs::read_to_string(src().join("lib.rs")).unwrap();
    let docs: Vec<&str> = lib
        .lines()
        .filter_map(|l| l.strip_prefix("//!"))
        .map(str::trim)
        .collect();
    let start = docs
        .iter()
        .position(|l| *l == "# Layering")
        .expect("a Layering section");
    let open = start + docs[start..].iter().position(|l| *l == "```text").unwrap();
    let close = open + 1 + docs[open + 1..].iter().position(|l| *l == "```").unwrap();
    docs[open + 1..close]
        .iter()
        .map(|row| {
            let rule = row.split('#').next().unwrap();
            let (name, imports) = rule.split_once(':').expect("`module: imports`");
            (
                name.trim().to_string(),
                imports.split_whitespace().map(String::from).collect(),
            )
        })
        .collect()
}

/// Top-level module of each library source file (`src/a.rs`, `src/a/mod.rs`, `src/a/b.rs`
/// are all `a`), with the file; the binary (`src/bin/`) and `lib.rs` are not modules.
fn modules() -> Vec<(String, PathBuf)> {
    let mut out = Vec::new();
    for entry in fs::read_dir(src()).unwrap() {
        let p = entry.unwrap().path();
        let name = p.file_stem().unwrap().to_string_lossy().into_owned();
        if p.is_dir() {
            if name == "bin" {
                continue;
            }
            for f in fs::read_dir(&p).unwrap() {
                out.push((name.clone(), f.unwrap().path()));
            }
        } else if name != "lib" && p.extension().is_some_and(|e| e == "rs") {
            out.push((name, p));
        }
    }
    out
}

/// The modules a file's code names as `crate::m` (also in `crate::{a, b}` groups), outside
/// comments and the `#[cfg(test)]` module.
fn imports(path: &Path) -> BTreeSet<String> {
    let text = fs::read_to_string(path).unwrap();
    let code: String = text
        .lines()
        .take_while(|l| l.trim() != "#[cfg(test)]")
        .map(|l| l.split("//").next().unwrap())
        .collect::<Vec<_>>()
        .join("\n");
    let mut out = BTreeSet::new();
    for (i, _) in code.match_indices("crate::") {
        let rest = &code[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let group = &group[..group.find('}').unwrap()];
            for item in group.split(',') {
                let m = item.trim().split("::").next().unwrap();
                if !m.is_empty() {
                    out.insert(m.to_string());
                }
            }
        } else {
            let m: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            out.insert(m);
        }
    }
    out
}

#[test]
fn the_table_is_ordered_and_covers_every_module() {
    let rows = table();
    assert!(rows.len() >= 10, "{rows:?}");
    let mut seen = BTreeSet::new();
    for (name, allowed) in &rows {
        for m in allowed {
            assert!(
                seen.contains(m),
                "`{name}` may import `{m}`, which is not in an earlier row: a circle is possible"
            );
        }
        assert!(seen.insert(name.clone()), "`{name}` has two rows");
    }
    for (m, path) in modules() {
        assert!(
            seen.contains(&m),
            "module `{m}` ({}) has no row in the layering table of src/lib.rs",
            path.display()
        );
    }
}

#[test]
fn every_module_imports_only_what_its_row_allows() {
    let rows: BTreeMap<String, BTreeSet<String>> = table().into_iter().collect();
    let mut wrong = Vec::new();
    for (m, path) in modules() {
        let Some(allowed) = rows.get(&m) else {
            continue;
        };
        for used in imports(&path) {
            if used != m && !allowed.contains(&used) {
                wrong.push(format!("{} imports crate::{used}", path.display()));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "not allowed by src/lib.rs:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn the_import_scanner_sees_paths_groups_and_skips_comments_and_tests() {
    let dir = std::env::temp_dir().join(format!("mergeplan-layering-{}", std::process::id()));
    fs::create_dir_all(&dir).unwrap();
    let f = dir.join("m.rs");
    fs::write(
        &f,
        "use crate::{a::X, b};\n// crate::c\nfn f() { crate::d::g(); } // crate::e\n\
         #[cfg(test)]\nmod tests { use crate::f; }\n",
    )
    .unwrap();
    let want: BTreeSet<String> = ["a", "b", "d"].iter().map(|s| s.to_string()).collect();
    assert_eq!(imports(&f), want);
    fs::remove_dir_all(dir).unwrap();
}
