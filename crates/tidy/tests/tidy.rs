//! The repository's own rules, checked on every test run.

use std::collections::BTreeSet;
use std::fs;
use tidy::*;

const LAYERED: &[&str] = &[
    "pomdp",
    "traffic",
    "traci",
    "sumo-world",
    "merge-planner",
    "mergeplan",
    "mergeplan-viz",
];

#[test]
fn every_crate_follows_its_layering_table() {
    let root = repo_root();
    let mut wrong = Vec::new();
    for c in LAYERED {
        wrong.extend(layering_violations(&root.join("crates").join(c)));
    }
    assert!(wrong.is_empty(), "layering:\n{}", wrong.join("\n"));
}

#[test]
fn crate_dependencies_follow_docs_architecture_md() {
    let root = repo_root();
    let md = fs::read_to_string(root.join("docs/architecture.md")).unwrap();
    let rows = parse_rows(&markdown_block(&md, "## Crates").expect("a ## Crates table"));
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
        let toml = fs::read_to_string(root.join("crates").join(name).join("Cargo.toml"))
            .unwrap_or_else(|e| panic!("crates/{name}/Cargo.toml: {e}"));
        let deps = dependencies(&toml);
        for d in deps.intersection(&workspace) {
            if !allowed.contains(d) {
                wrong.push(format!(
                    "crates/{name} depends on `{d}`, which its row does not allow"
                ));
            }
        }
        let has_binary = root.join("crates").join(name).join("src/main.rs").exists()
            || root.join("crates").join(name).join("src/bin").exists();
        for edge_only in ["clap", "anyhow", "indicatif"] {
            if deps.contains(edge_only) && !has_binary {
                wrong.push(format!(
                    "library crate `{name}` depends on `{edge_only}`, which belongs at a binary's edge"
                ));
            }
        }
    }
    for entry in fs::read_dir(root.join("crates")).unwrap() {
        let n = entry.unwrap().file_name().to_string_lossy().into_owned();
        if !workspace.contains(&n) {
            wrong.push(format!(
                "crates/{n} has no row in docs/architecture.md's ## Crates table"
            ));
        }
    }
    assert!(wrong.is_empty(), "crate graph:\n{}", wrong.join("\n"));
}

#[test]
fn nothing_points_at_paths_a_clone_lacks() {
    let root = repo_root();
    // Built from pieces so that this file does not match itself.
    let bad = [
        format!("..{}shared", '/'),
        format!("shared{}docs", '/'),
        format!("shared{}bench", '/'),
        format!("{}work{}", '/', '/'),
    ];
    let mut hits = Vec::new();
    for f in repo_text_files(&root) {
        let Ok(text) = fs::read_to_string(&f) else {
            continue;
        };
        for (i, line) in text.lines().enumerate() {
            if bad.iter().any(|b| line.contains(b.as_str())) {
                hits.push(format!(
                    "{}:{}: {}",
                    f.strip_prefix(&root).unwrap().display(),
                    i + 1,
                    line.trim()
                ));
            }
        }
    }
    assert!(
        hits.is_empty(),
        "paths a clone does not have:\n{}",
        hits.join("\n")
    );
}

#[test]
fn markdown_links_point_at_files_that_exist() {
    let root = repo_root();
    let mut broken = Vec::new();
    for f in repo_text_files(&root) {
        if f.extension().is_none_or(|e| e != "md") {
            continue;
        }
        let text = fs::read_to_string(&f).unwrap();
        for target in markdown_links(&text) {
            if !f.parent().unwrap().join(&target).exists() {
                broken.push(format!(
                    "{}: ({target})",
                    f.strip_prefix(&root).unwrap().display()
                ));
            }
        }
    }
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

#[test]
fn the_scanners_see_what_they_should() {
    let roots = reexports("pub use a::{X, b::Y as Z};\npub use c::W;\n");
    assert_eq!(roots.get("X").map(String::as_str), Some("a"));
    assert_eq!(roots.get("Z").map(String::as_str), Some("a"));
    assert_eq!(roots.get("W").map(String::as_str), Some("c"));
    let code = "use crate::{a::X, b};\n// crate::c\nfn f() { crate::d::g(); crate::W; } // crate::e\n\
                #[cfg(test)]\nmod tests { use crate::f; }\n";
    let got = imports(code, &roots);
    let want: BTreeSet<String> = ["a", "b", "c", "d"].iter().map(|s| s.to_string()).collect();
    // `crate::W` resolves to module `c` through the re-export; the comment's crate::c does not count.
    assert_eq!(got, want);
    let rows = parse_rows(&["a:", "b: a   # note", "c: a b"]);
    assert_eq!(rows[2].1.len(), 2);
    assert_eq!(
        markdown_links(
            "see [x](docs/m.md#s) and [y](https://e.org) and [z](#a)\n```\n[q](no.md)\n```"
        ),
        vec!["docs/m.md".to_string()]
    );
    assert_eq!(
        dependencies(
            "[dependencies]\nrand.workspace = true\nserde = { version = \"1\" }\n[dev-dependencies]\nproptest = \"1\"\n"
        ),
        ["rand", "serde"].iter().map(|s| s.to_string()).collect()
    );
}

#[test]
fn docs_architecture_md_shows_each_crates_module_graph() {
    let root = repo_root();
    let md = fs::read_to_string(root.join("docs/architecture.md")).unwrap();
    let mut wrong = Vec::new();
    for c in LAYERED {
        let lib = fs::read_to_string(root.join("crates").join(c).join("src/lib.rs")).unwrap();
        let in_lib = parse_rows(&doc_block(&lib, "# Layering").unwrap_or_default());
        let in_md = parse_rows(&markdown_block(&md, &format!("### {c}")).unwrap_or_default());
        if in_lib != in_md {
            wrong.push(format!(
                "{c}: docs/architecture.md's `### {c}` table differs from crates/{c}/src/lib.rs's `# Layering` table"
            ));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}
