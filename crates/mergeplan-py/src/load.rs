//! The configuration from TOML text and `--set` settings, in the order and with the messages
//! of the `mergeplan` command (`--config FILE --set key=value ...`): a Python user who
//! passes the same text and settings gets the same configuration, and the same line the
//! command prints after `error: `.

use mergeplan::config::Config;
use mergeplan::settings::Setting;

/// A configuration that cannot be used; the message is the command line's.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct LoadError(pub String);

/// Where the TOML text came from, as the messages name it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// No text: the defaults.
    Defaults,
    /// Text given directly (not from a file).
    Text,
    /// The text of a file (the command's `--config FILE`).
    File(String),
}

impl Source {
    fn label(&self) -> Option<String> {
        match self {
            Source::Defaults => None,
            Source::Text => Some("configuration".into()),
            Source::File(p) => Some(format!("configuration {p}")),
        }
    }
}

/// Parses without validating, so that a text or a setting on its own is blamed only for
/// its own syntax, unknown keys and types (the command does the same).
fn parse_only(text: &str) -> Result<(), String> {
    match toml::from_str::<Config>(text) {
        Ok(_) => Ok(()),
        // Again through the library, for its message with the key hints.
        Err(_) => Config::from_toml_str(text)
            .map(|_| ())
            .map_err(|e| e.to_string()),
    }
}

fn with_context(what: &str, e: impl std::fmt::Display) -> LoadError {
    LoadError(format!("{what}: {e}"))
}

/// The configuration of `text` (from `source`) with `sets` applied in order, validated.
///
/// ```
/// use mergeplan_py::load::{load_config, Source};
/// let sets = ["filter.particles=0".parse().unwrap()];
/// let err = load_config("", &Source::Defaults, &sets).unwrap_err();
/// assert!(err.0.starts_with("configuration with --set filter.particles=0: filter.particles = 0"));
/// ```
pub fn load_config(text: &str, source: &Source, sets: &[Setting]) -> Result<Config, LoadError> {
    let label = source.label();
    if sets.is_empty() {
        return match &label {
            None => Ok(Config::default()),
            Some(what) => Config::from_toml_str(text).map_err(|e| with_context(what, e)),
        };
    }
    if let Some(what) = &label {
        parse_only(text).map_err(|e| with_context(what, e))?;
    }
    for s in sets {
        parse_only(&s.alone().to_string()).map_err(|e| with_context(&format!("--set {s}"), e))?;
    }
    let mut table: toml::Table =
        toml::from_str(text).map_err(|e| with_context(label.as_deref().unwrap_or_default(), e))?;
    for s in sets {
        s.apply(&mut table).map_err(|e| LoadError(e.to_string()))?;
    }
    let sets: Vec<String> = sets.iter().map(|s| format!("--set {s}")).collect();
    let what = format!(
        "{} with {}",
        label.as_deref().unwrap_or("configuration"),
        sets.join(" ")
    );
    Config::from_toml_str(&table.to_string()).map_err(|e| with_context(&what, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(s: &str) -> Setting {
        s.parse().unwrap()
    }

    #[test]
    fn no_text_and_no_settings_is_the_default() {
        assert_eq!(
            load_config("", &Source::Defaults, &[]).unwrap(),
            Config::default()
        );
    }

    #[test]
    fn settings_apply_in_order_over_the_text() {
        let cfg = load_config(
            "[planner]\nmax_queries = 50\n",
            &Source::Text,
            &[set("planner.max_queries=70"), set("filter.particles=300")],
        )
        .unwrap();
        assert_eq!(cfg.planner.search.max_queries, Some(70));
        assert_eq!(cfg.filter.particles, 300);
    }

    #[test]
    fn a_misspelt_key_names_the_setting_and_the_key_meant() {
        let err = load_config("", &Source::Defaults, &[set("planner.max_querys=5")]).unwrap_err();
        assert!(err.0.starts_with("--set planner.max_querys=5: "), "{err}");
        assert!(err.0.contains("did you mean `max_queries`?"), "{err}");
    }

    #[test]
    fn a_value_out_of_range_names_the_field_and_the_text() {
        let err = load_config("[filter]\nparticles = 0\n", &Source::Text, &[]).unwrap_err();
        assert!(
            err.0
                .starts_with("configuration: filter.particles = 0 is out of range"),
            "{err}"
        );
        let err = load_config(
            "",
            &Source::File("a.toml".into()),
            &[set("world.max_time=-1")],
        )
        .unwrap_err();
        assert!(
            err.0
                .starts_with("configuration a.toml with --set world.max_time=-1: world.max_time"),
            "{err}"
        );
    }

    #[test]
    fn a_setting_below_a_value_is_refused_on_its_own() {
        let err = load_config(
            "",
            &Source::Defaults,
            &[set("planner.max_queries=5"), set("planner.max_queries.x=1")],
        )
        .unwrap_err();
        assert!(
            err.0
                .starts_with("--set planner.max_queries.x=1: invalid configuration"),
            "{err}"
        );
    }
}
