//! `mergeplan config`'s text ([`Config::commented_default`]) against the defaults in force:
//! a commented-out key line marked `# default` shows the value its absence means, and one
//! marked `# example; absent: ...` shows a value that is not the default, because absence
//! derives the value from other settings (or turns the feature off).

use mergeplan::config::Config;
use mergeplan::settings::Setting;
use traffic::config::WorldKind;

/// The marker of a commented-out key line that shows its default.
const DEFAULT: &str = "  # default";
/// The start of the marker of a commented-out key line that shows an example.
const EXAMPLE: &str = "  # example; absent: ";

/// A commented-out `key = value` line of the text.
#[derive(Debug)]
struct Commented {
    /// Its table (`scenario.lead`, `sumo.drivers`).
    table: String,
    /// The line uncommented: `key = value`, with its marker as a TOML comment.
    line: String,
}

impl Commented {
    fn is_default(&self) -> bool {
        self.line.ends_with(DEFAULT)
    }

    fn is_example(&self) -> bool {
        self.line.contains(EXAMPLE)
    }
}

/// The line without its comment prefix, when it is a commented-out `key = value` line (a
/// doc comment line is prose, whose start is no bare key followed by ` = ` that parses).
fn uncommented_key(line: &str) -> Option<&str> {
    let rest = line.strip_prefix("# ")?;
    let (key, _) = rest.split_once(" = ")?;
    let bare = !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
    (bare && toml::from_str::<toml::Table>(rest).is_ok()).then_some(rest)
}

/// The text's two parts: the file proper and, commented out as a whole, the `[sumo]`
/// section with one level of `# ` taken off (so that its lines read as in a file of the
/// SUMO world: keys, their comments, its own commented-out optional keys).
fn parts(text: &str) -> (String, String) {
    let start = text
        .find("\n# [sumo]\n")
        .expect("the commented-out [sumo] section");
    let (main, sumo) = text.split_at(start + 1);
    let sumo = sumo
        .lines()
        .map(|l| {
            l.strip_prefix("# ")
                .or_else(|| l.strip_prefix('#'))
                .expect("every line of the [sumo] block is commented out")
        })
        .collect::<Vec<_>>()
        .join("\n");
    (main.to_string(), sumo)
}

/// The commented-out key lines of `text`, each with the table it is in.
fn commented_keys(text: &str) -> Vec<Commented> {
    let mut table = String::new();
    let mut out = Vec::new();
    for line in text.lines() {
        if line.starts_with('[') {
            table = line.trim_matches(|c| c == '[' || c == ']').to_string();
        } else if let Some(rest) = uncommented_key(line) {
            out.push(Commented {
                table: table.clone(),
                line: rest.to_string(),
            });
        }
    }
    out
}

/// `text` with every commented-out key line that claims to be the default uncommented: all
/// but the examples (the header promises the defaults, and a line not marked as an example
/// is read as one; [`no_commented_line_claims_a_default_not_in_force`] wants every line
/// marked).
fn uncomment_defaults(text: &str) -> String {
    let mut out = String::new();
    for line in text.lines() {
        match uncommented_key(line) {
            Some(rest) if !rest.contains(EXAMPLE) => out.push_str(rest),
            _ => out.push_str(line),
        }
        out.push('\n');
    }
    out
}

/// The file's defaults, uncommented, are [`Config::default`]; `[driver]` included, whose
/// priors `DriverSection::default` holds whatever `learn` is (they are used only with
/// `learn = true`), so that turning `learn` on in the uncommented text gives what
/// `mergeplan config --set driver.learn=true` writes.
#[test]
fn the_commented_defaults_uncommented_are_the_defaults() {
    let text = Config::commented_default();
    let (main, _) = parts(&text);
    let uncommented = uncomment_defaults(&main);
    assert_eq!(
        Config::from_toml_str(&uncommented).unwrap(),
        Config::default(),
        "{uncommented}"
    );
    // The priors printed are those in force with learn = true: the same text with learn on is
    // the configuration `--set driver.learn=true` makes.
    assert!(
        uncommented.contains("\nlearn = false  # default\n"),
        "{uncommented}"
    );
    let learning = uncommented.replace("\nlearn = false  #", "\nlearn = true  #");
    let mut table = toml::Table::new();
    let set: Setting = "driver.learn=true".parse().unwrap();
    set.apply(&mut table).unwrap();
    let from_set = Config::from_toml_str(&table.to_string()).unwrap();
    assert!(from_set.driver.learn);
    assert_eq!(Config::from_toml_str(&learning).unwrap(), from_set);
    // The shaped yield model's priors (used only with yield_model = "shaped") alike.
    let shaped = learning.replace("yield_model = \"cidm\"", "yield_model = \"shaped\"");
    let mut expected = from_set;
    expected.driver.yield_model = mergeplan::config::YieldModelKind::Shaped;
    assert_eq!(Config::from_toml_str(&shaped).unwrap(), expected);
}

/// What went wrong with a commented-out line uncommented on its own.
fn outcome(parsed: &Result<Config, mergeplan::config::ConfigError>, example: bool) -> String {
    match (parsed, example) {
        (Err(e), _) => format!("refused: {e}"),
        (Ok(_), true) => "an example that is the default".into(),
        (Ok(_), false) => "claims the default, but is not it".into(),
    }
}

/// No commented-out line claims a default that is not the one in force: each line marked as
/// the default, uncommented on its own, leaves the configuration at its default; each
/// marked as an example is accepted and is not the default; no line is unmarked. The
/// `[sumo]` block, uncommented but for its examples, is the SUMO world's default section.
#[test]
fn no_commented_line_claims_a_default_not_in_force() {
    let text = Config::commented_default();
    let (main, sumo) = parts(&text);
    let mut sumo_default = Config::default();
    sumo_default.set_world(WorldKind::Sumo);
    let with_sumo = |body: &str| format!("[world]\nkind = \"sumo\"\n{body}");
    let keys = commented_keys(&main);
    assert!(keys.len() >= 20, "{keys:?}");
    let mut wrong = Vec::new();
    for k in &keys {
        let file = format!("[{}]\n{}\n", k.table, k.line);
        let parsed = Config::from_toml_str(&file);
        // A line not marked as an example claims the default (as the header once said of all).
        let right = match &parsed {
            Ok(cfg) if k.is_example() => *cfg != Config::default(),
            Ok(cfg) => *cfg == Config::default(),
            Err(_) => false,
        };
        if !right {
            wrong.push(format!("{file}-> {}", outcome(&parsed, k.is_example())));
        }
        if !k.is_example() && !k.is_default() {
            wrong.push(format!(
                "{file}(neither `# default` nor `# example; absent: ...`)"
            ));
        }
    }
    // The block's own keys are its defaults uncommented (the block says so); its commented-out
    // optional keys carry a marker as the file's do.
    for k in commented_keys(&sumo) {
        let table = if k.table == "sumo.drivers" {
            "[[sumo.drivers]]"
        } else {
            "[sumo]"
        };
        let file = with_sumo(&format!("{table}\n{}\n", k.line));
        let parsed = Config::from_toml_str(&file);
        let right = match &parsed {
            Ok(c) if k.is_example() => *c != sumo_default,
            Ok(c) if k.is_default() => *c == sumo_default,
            _ => false,
        };
        if !right {
            wrong.push(format!("{file}-> {}", outcome(&parsed, k.is_example())));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    let sumo = with_sumo(&uncomment_defaults(&sumo));
    assert_eq!(
        Config::from_toml_str(&sumo).unwrap(),
        sumo_default,
        "{sumo}"
    );
    // The header says what the file holds: commented-out keys are not all defaults.
    let header: String = text.lines().take_while(|l| !l.is_empty()).collect();
    assert!(!header.contains("every key with its default"), "{header}");
    assert!(
        header.contains("# default") && header.contains("# example"),
        "{header}"
    );
}
