//! The repository's own rules, checked on every test run: each rule holds on the repository,
//! holds on a small valid repository built here, and fails on that repository once one
//! violation of it is planted (so a rule that checks nothing cannot pass for one that holds).

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};
use tidy::*;

fn holds(rule: &str, wrong: Vec<String>) {
    assert!(wrong.is_empty(), "{rule}:\n{}", wrong.join("\n"));
}

#[test]
fn the_repository_follows_its_layering_tables() {
    let root = repo_root();
    // The planner and the study are among the crates checked (a crate cannot drop out of the
    // check by losing its table: it then fails for want of one).
    let layered = layered_crates(&root);
    for c in [
        "pomdp",
        "traffic",
        "merge-planner",
        "mergeplan",
        "mergeplan-viz",
    ] {
        assert!(layered.iter().any(|l| l == c), "{c} is not checked");
    }
    holds("layering", layering(&root));
    holds("module graphs", module_graph_docs(&root));
}

#[test]
fn the_repository_follows_its_crate_graph() {
    let root = repo_root();
    holds("crate graph", crate_graph(&root));
    holds("edge dependencies", edge_dependencies(&root));
}

#[test]
fn no_crate_knows_what_it_must_not() {
    let root = repo_root();
    holds(
        "forbidden dependencies",
        forbidden_dependencies(&root, |c| normal_tree(&root, c)),
    );
}

#[test]
fn the_repository_text_names_no_outside_path_broken_link_or_issue() {
    let root = repo_root();
    holds("paths a clone lacks", paths_a_clone_lacks(&root));
    holds("broken links", broken_markdown_links(&root));
    holds("issue numbers", issue_numbers(&root));
}

/// A small repository that follows every rule: crate `core` (modules `a`, `b`: `b` may
/// import `a`), crate `app` on `core`, both with a library, `app` with a binary too.
struct Planted {
    root: PathBuf,
}

const CORE_LIB: &str = "//! Core.\n//!\n//! # Layering\n//!\n//! ```text\n//! a:\n//! b: a\n//! ```\n\npub mod a;\npub mod b;\n";
const ARCHITECTURE: &str = "# Architecture\n\nSee [the core](../crates/core/src/lib.rs).\n\n## Crates\n\n```text\ncore:\napp: core  # the application\n```\n\n## Forbidden dependencies\n\n```text\ncore: csv clap\n```\n\n## Module graphs\n\n### core\n\n```text\na:\nb: a\n```\n";

impl Planted {
    fn new(name: &str) -> Planted {
        let root = std::env::temp_dir().join(format!("tidy-planted-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&root);
        let p = Planted { root };
        p.write("docs/architecture.md", ARCHITECTURE);
        p.write(
            "crates/core/Cargo.toml",
            "[package]\nname = \"core\"\n\n[dependencies]\nrand = \"0.10\"\n",
        );
        p.write("crates/core/src/lib.rs", CORE_LIB);
        p.write("crates/core/src/a.rs", "pub fn f() {}\n");
        p.write("crates/core/src/b.rs", "pub fn g() { crate::a::f() }\n");
        p.write(
            "crates/app/Cargo.toml",
            "[package]\nname = \"app\"\n\n[dependencies]\ncore = { path = \"../core\" }\n",
        );
        p.write("crates/app/src/lib.rs", "//! App.\n");
        p.write("crates/app/src/main.rs", "fn main() {}\n");
        p.write(
            "README.md",
            "# Planted\n\nRead [the architecture](docs/architecture.md).\n",
        );
        p
    }

    fn write(&self, path: &str, text: &str) {
        let f = self.root.join(path);
        fs::create_dir_all(f.parent().unwrap()).unwrap();
        fs::write(f, text).unwrap();
    }

    fn append(&self, path: &str, text: &str) {
        let old = fs::read_to_string(self.root.join(path)).unwrap();
        self.write(path, &(old + text));
    }

    /// A stand-in for `cargo tree`: each crate's own `[dependencies]` and itself.
    fn tree(&self, krate: &str) -> Result<BTreeSet<String>, String> {
        let toml = fs::read_to_string(self.root.join("crates").join(krate).join("Cargo.toml"))
            .map_err(|e| e.to_string())?;
        let mut deps = dependencies(&toml);
        deps.insert(krate.to_string());
        Ok(deps)
    }

    /// Every rule's violations on this repository.
    fn all(&self) -> Vec<String> {
        let r = &self.root;
        [
            layering(r),
            module_graph_docs(r),
            crate_graph(r),
            edge_dependencies(r),
            forbidden_dependencies(r, |c| self.tree(c)),
            paths_a_clone_lacks(r),
            broken_markdown_links(r),
            issue_numbers(r),
        ]
        .concat()
    }
}

impl Drop for Planted {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.root);
    }
}

/// Asserts that the planted repository breaks exactly `rule`'s check with a message that
/// contains `says`.
fn fails(p: &Planted, rule: fn(&Path) -> Vec<String>, says: &str) {
    let wrong = rule(&p.root);
    assert!(
        wrong.iter().any(|w| w.contains(says)),
        "the rule did not catch the planted violation (`{says}`): {wrong:?}"
    );
}

#[test]
fn the_planted_repository_follows_every_rule() {
    let p = Planted::new("valid");
    assert_eq!(layered_crates(&p.root), ["core"]);
    holds("planted", p.all());
}

#[test]
fn layering_fails_on_an_import_against_the_table_and_on_a_module_without_a_row() {
    let p = Planted::new("layering");
    p.write("crates/core/src/a.rs", "pub fn f() { crate::b::g() }\n");
    fails(
        &p,
        layering,
        "imports crate::b, which its row does not allow",
    );
    let p = Planted::new("layering-row");
    p.write("crates/core/src/c.rs", "pub fn h() {}\n");
    fails(&p, layering, "module `c`");
    let p = Planted::new("layering-circle");
    p.write(
        "crates/core/src/lib.rs",
        &CORE_LIB.replace("//! a:\n", "//! a: b\n"),
    );
    fails(&p, layering, "not in an earlier row");
}

#[test]
fn module_graph_docs_fail_when_the_architecture_shows_another_table() {
    let p = Planted::new("module-docs");
    p.write(
        "docs/architecture.md",
        &ARCHITECTURE.replace("b: a\n```\n", "b:\n```\n"),
    );
    fails(&p, module_graph_docs, "differs from crates/core/src/lib.rs");
}

#[test]
fn crate_graph_fails_on_a_dependency_its_row_does_not_allow_and_on_a_crate_without_a_row() {
    let p = Planted::new("graph");
    p.append("crates/core/Cargo.toml", "app = { path = \"../app\" }\n");
    fails(&p, crate_graph, "crates/core depends on `app`");
    let p = Planted::new("graph-row");
    p.write("crates/extra/Cargo.toml", "[package]\nname = \"extra\"\n");
    fails(&p, crate_graph, "crates/extra has no row");
    let p = Planted::new("graph-order");
    p.write(
        "docs/architecture.md",
        &ARCHITECTURE.replace("core:\napp: core", "app: core\ncore:"),
    );
    fails(&p, crate_graph, "not an earlier row");
}

#[test]
fn edge_dependencies_fail_in_a_library_crate_even_with_a_binary() {
    let p = Planted::new("edge");
    p.append("crates/app/Cargo.toml", "clap = \"4\"\n");
    fails(
        &p,
        edge_dependencies,
        "library crate `app` depends on `clap`",
    );
    // Without the library the crate is a command, and the command may.
    fs::remove_file(p.root.join("crates/app/src/lib.rs")).unwrap();
    holds("edge dependencies", edge_dependencies(&p.root));
}

#[test]
fn forbidden_dependencies_fail_on_a_forbidden_package_in_the_tree() {
    let p = Planted::new("forbidden");
    p.append("crates/core/Cargo.toml", "csv = \"1\"\n");
    let wrong = forbidden_dependencies(&p.root, |c| p.tree(c));
    assert!(
        wrong
            .iter()
            .any(|w| w.contains("`core` must not depend on `csv`")),
        "{wrong:?}"
    );
}

#[test]
fn text_rules_fail_on_an_outside_path_a_broken_link_and_an_issue_number() {
    let p = Planted::new("text");
    p.append("README.md", &format!("Notes in {}work{}notes.\n", '/', '/'));
    fails(&p, paths_a_clone_lacks, "README.md:4");
    let p = Planted::new("link");
    p.append("README.md", "See [results](docs/results/none.md).\n");
    fails(&p, broken_markdown_links, "(docs/results/none.md)");
    let p = Planted::new("issue");
    let cite = format!("// Fixed in {} 12.\n", ["iss", "ue"].concat());
    p.append("crates/core/src/a.rs", &cite);
    fails(&p, issue_numbers, "crates/core/src/a.rs:2");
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
    let issue = ["iss", "ue"].concat();
    for cited in [
        format!("{issue} 12"),
        format!("see {issue} #3"),
        format!("{issue}s 3 and 4"),
    ] {
        assert!(cites_issue(&cited), "{cited}");
    }
    for not in [
        format!("t{issue} 5"),
        format!("the {issue}"),
        "trial #5".to_string(),
        format!("{issue}12"),
    ] {
        assert!(!cites_issue(&not), "{not}");
    }
}
