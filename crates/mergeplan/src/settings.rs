//! Settings given on the command line instead of in a file: `--set section.key=value`
//! ([`Setting`]), applied to a configuration's TOML table before it is parsed and validated
//! (so a bad key or value gets the configuration's own error, naming the key), and the axes
//! of a sweep, `--set section.key=v1,v2,...` ([`SweepAxis`]), with the grid of their points
//! ([`grid`]) and the directory name of each point ([`point_name`]).
//!
//! A value is TOML: `300`, `0.5`, `true`, `"commit"`, `[0.0, 1.0]`. A bare word that is not
//! TOML (`commit`, `fixed:0.3`) is read as a string, so quotes are needed only around text
//! with spaces or TOML punctuation. The key is the dotted path of the configuration file
//! (`scenario.trailing.speed` is `speed` in `[scenario.trailing]`).
//!
//! ```
//! use mergeplan::settings::{Setting, SweepAxis, grid, point_name};
//! let s: Setting = "planner.max_queries=300".parse().unwrap();
//! let mut table: toml::Table = toml::from_str("[planner]\nleaf = \"hold\"\n").unwrap();
//! s.apply(&mut table).unwrap();
//! assert_eq!(table["planner"]["max_queries"].as_integer(), Some(300));
//! assert_eq!(table["planner"]["leaf"].as_str(), Some("hold"));
//!
//! let budgets: SweepAxis = "planner.max_queries=100,1000".parse().unwrap();
//! let leaves: SweepAxis = "planner.leaf=hold,commit".parse().unwrap();
//! let points = grid(&[budgets, leaves]);
//! assert_eq!(points.len(), 4);
//! assert_eq!(point_name(&points[1]), "planner.max_queries=100,planner.leaf=commit");
//! ```

use std::fmt;
use std::str::FromStr;

/// A `--set` that cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SettingError {
    /// No `=` between key and value.
    #[error("--set `{0}`: expected section.key=value, e.g. planner.max_queries=300")]
    NoEquals(String),
    /// The key is empty or has an empty or unusable part.
    #[error(
        "--set `{text}`: `{key}` is not a configuration key; expected dotted names of letters, \
         digits, `_` and `-`, e.g. planner.max_queries or scenario.trailing.speed"
    )]
    BadKey {
        /// The whole argument.
        text: String,
        /// Its key.
        key: String,
    },
    /// The value is missing or does not read as one TOML value.
    #[error("--set `{text}`: the value `{value}` is not a TOML value ({reason})")]
    BadValue {
        /// The whole argument.
        text: String,
        /// Its value text.
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// A part of the key names a value that is not a table.
    #[error("--set {setting}: `{at}` is a value, not a section, so it has no key `{rest}`")]
    NotATable {
        /// The setting, `key=value`.
        setting: String,
        /// The prefix that is a value.
        at: String,
        /// The rest of the key.
        rest: String,
    },
}

/// One `--set section.key=value`: a dotted key and its TOML value.
#[derive(Clone, Debug, PartialEq)]
pub struct Setting {
    /// The dotted key, e.g. `planner.max_queries`.
    pub key: String,
    /// The value.
    pub value: toml::Value,
}

impl Setting {
    /// Sets the key in `table` (a whole configuration), creating the sections on its path
    /// that are absent; a value already there is replaced.
    pub fn apply(&self, table: &mut toml::Table) -> Result<(), SettingError> {
        let parts: Vec<&str> = self.key.split('.').collect();
        let (last, sections) = parts.split_last().expect("a key has at least one part");
        let mut cur = table;
        for (i, part) in sections.iter().enumerate() {
            let entry = cur
                .entry(part.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            cur = match entry {
                toml::Value::Table(t) => t,
                _ => {
                    return Err(SettingError::NotATable {
                        setting: self.to_string(),
                        at: parts[..=i].join("."),
                        rest: parts[i + 1..].join("."),
                    });
                }
            };
        }
        cur.insert(last.to_string(), self.value.clone());
        Ok(())
    }

    /// A configuration holding only this setting: `[section]` and `key = value`. Parsed on
    /// its own, its errors point at the setting rather than at a line of the merged text.
    pub fn alone(&self) -> toml::Table {
        let mut t = toml::Table::new();
        self.apply(&mut t)
            .expect("an empty table has no value in the way of any key");
        t
    }

    /// The value as written in a directory name or a table: strings without quotes, other
    /// values as TOML.
    pub fn value_label(&self) -> String {
        value_label(&self.value)
    }
}

impl fmt::Display for Setting {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}={}", self.key, self.value)
    }
}

impl FromStr for Setting {
    type Err = SettingError;
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let (key, value) = split_key(text)?;
        Ok(Setting {
            key,
            value: parse_value(text, value)?,
        })
    }
}

/// A value as written in a directory name or a table: strings without quotes, other values
/// as TOML.
pub fn value_label(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// `key=value` into the checked dotted key and the value text.
fn split_key(text: &str) -> Result<(String, &str), SettingError> {
    let (key, value) = text
        .split_once('=')
        .ok_or_else(|| SettingError::NoEquals(text.to_string()))?;
    let key = key.trim();
    let ok_part = |p: &str| {
        !p.is_empty()
            && p.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    };
    if !key.split('.').all(ok_part) {
        return Err(SettingError::BadKey {
            text: text.to_string(),
            key: key.to_string(),
        });
    }
    Ok((key.to_string(), value.trim()))
}

/// One TOML value, or a bare word read as a string.
fn parse_value(text: &str, value: &str) -> Result<toml::Value, SettingError> {
    let bad = |reason: &str| SettingError::BadValue {
        text: text.to_string(),
        value: value.to_string(),
        reason: reason.to_string(),
    };
    if value.is_empty() {
        return Err(bad("empty"));
    }
    match toml::from_str::<toml::Table>(&format!("v = {value}")) {
        // Exactly one key: a value with a line break cannot smuggle in other keys.
        Ok(mut t) if t.len() == 1 => t.remove("v").ok_or_else(|| bad("no value")),
        Ok(_) => Err(bad("more than one value")),
        Err(_) if is_bare_word(value) => Ok(toml::Value::String(value.to_string())),
        Err(e) => Err(bad(e.message())),
    }
}

/// Text that is no TOML value but can only mean a string: no quotes, brackets, braces,
/// `=`, `#`, commas or white space.
fn is_bare_word(s: &str) -> bool {
    s.chars().all(|c| {
        !c.is_whitespace() && !matches!(c, '"' | '\'' | '[' | ']' | '{' | '}' | '=' | '#' | ',')
    })
}

/// One swept key of `mergeplan sweep`: `--set section.key=v1,v2,...` (commas inside
/// brackets, braces or quotes do not separate values, so arrays can be swept too). A single
/// value makes an axis of one point: a setting shared by every point.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepAxis {
    /// The dotted key.
    pub key: String,
    /// The values, in the order given.
    pub values: Vec<toml::Value>,
}

impl SweepAxis {
    /// The setting of the `i`-th value.
    pub fn setting(&self, i: usize) -> Setting {
        Setting {
            key: self.key.clone(),
            value: self.values[i].clone(),
        }
    }
}

impl FromStr for SweepAxis {
    type Err = SettingError;
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let (key, list) = split_key(text)?;
        let values = split_top_level(list)
            .into_iter()
            .map(|v| parse_value(text, v.trim()))
            .collect::<Result<Vec<_>, _>>()?;
        for (i, v) in values.iter().enumerate() {
            if values[..i].contains(v) {
                return Err(SettingError::BadValue {
                    text: text.to_string(),
                    value: value_label(v),
                    reason: "given twice".into(),
                });
            }
        }
        Ok(SweepAxis { key, values })
    }
}

/// `s` split at the commas outside brackets, braces and quotes.
fn split_top_level(s: &str) -> Vec<&str> {
    let (mut depth, mut quote, mut start) = (0i32, None::<char>, 0);
    let mut out = Vec::new();
    for (i, c) in s.char_indices() {
        match (quote, c) {
            (Some(q), _) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(c),
            (None, '[' | '{') => depth += 1,
            (None, ']' | '}') => depth -= 1,
            (None, ',') if depth == 0 => {
                out.push(&s[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    out.push(&s[start..]);
    out
}

/// Every combination of the axes' values, the first axis varying slowest: the settings of
/// each point, one per axis in axis order.
pub fn grid(axes: &[SweepAxis]) -> Vec<Vec<Setting>> {
    let mut points: Vec<Vec<Setting>> = vec![Vec::new()];
    for axis in axes {
        points = points
            .into_iter()
            .flat_map(|p| {
                (0..axis.values.len()).map(move |i| {
                    let mut q = p.clone();
                    q.push(axis.setting(i));
                    q
                })
            })
            .collect();
    }
    points
}

/// The directory name of a sweep point: `key=value` per setting, joined by `,`, with every
/// character that is not a letter, a digit or one of `.`, `_`, `-`, `+`, `=`, `:` replaced by
/// `_` (so `[0.0, 1.0]` becomes `_0.0__1.0_`).
pub fn point_name(settings: &[Setting]) -> String {
    settings
        .iter()
        .map(|s| {
            format!("{}={}", s.key, s.value_label())
                .chars()
                .map(|c| {
                    if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-' | '+' | '=' | ':') {
                        c
                    } else {
                        '_'
                    }
                })
                .collect::<String>()
        })
        .collect::<Vec<_>>()
        .join(",")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(text: &str) -> Setting {
        text.parse().unwrap()
    }

    #[test]
    fn values_parse_as_toml_and_bare_words_as_strings() {
        use toml::Value::*;
        assert_eq!(set("planner.max_queries=300").value, Integer(300));
        assert_eq!(set("a.b = 0.25").value, Float(0.25));
        assert_eq!(set("a.b=1e3").value, Float(1000.0));
        assert_eq!(set("world.lag=true").value, Boolean(true));
        assert_eq!(set("planner.leaf=commit").value, String("commit".into()));
        assert_eq!(
            set("planner.leaf=\"commit\"").value,
            String("commit".into())
        );
        assert_eq!(set("e.s=fixed:0.3").value, String("fixed:0.3".into()));
        assert_eq!(
            set("experiment.c_values=[0, 0.5]").value,
            Array(vec![Integer(0), Float(0.5)])
        );
        // `=` inside the value belongs to the value.
        assert_eq!(set("a.b=\"x=y\"").value, String("x=y".into()));
    }

    #[test]
    fn bad_settings_are_refused_with_the_argument() {
        for (text, needle) in [
            ("planner.max_queries", "expected section.key=value"),
            ("=3", "`` is not a configuration key"),
            ("planner..max_queries=3", "is not a configuration key"),
            ("planner.max queries=3", "is not a configuration key"),
            ("planner.max_queries=", "empty"),
            ("planner.leaf=two words", "is not a TOML value"),
            ("planner.actions=[1, 2", "is not a TOML value"),
            ("a.b=1\nc = 2", "is not a TOML value"),
        ] {
            let e = text.parse::<Setting>().unwrap_err().to_string();
            assert!(e.contains(needle), "{text}: {e}");
        }
        let mut t: toml::Table = toml::from_str("[planner]\nmax_queries = 5\n").unwrap();
        let e = set("planner.max_queries.x=1").apply(&mut t).unwrap_err();
        assert_eq!(
            e.to_string(),
            "--set planner.max_queries.x=1: `planner.max_queries` is a value, not a section, \
             so it has no key `x`"
        );
    }

    #[test]
    fn apply_replaces_and_creates_sections() {
        let mut t: toml::Table =
            toml::from_str("[scenario.trailing]\nspeed = 25.0\n[planner]\nleaf = \"hold\"\n")
                .unwrap();
        set("scenario.trailing.speed=26.5").apply(&mut t).unwrap();
        set("filter.particles=200").apply(&mut t).unwrap();
        set("scenario.lead.gap=40.0").apply(&mut t).unwrap();
        let want: toml::Table = toml::from_str(
            "[scenario.trailing]\nspeed = 26.5\n[scenario.lead]\ngap = 40.0\n\
             [planner]\nleaf = \"hold\"\n[filter]\nparticles = 200\n",
        )
        .unwrap();
        assert_eq!(t, want);
        assert_eq!(
            set("filter.particles=200").alone(),
            toml::from_str::<toml::Table>("[filter]\nparticles = 200").unwrap()
        );
    }

    #[test]
    fn sweep_axes_split_at_top_level_commas_only() {
        use toml::Value::*;
        let a: SweepAxis = "experiment.c_values=[0.0, 1.0],[0.5],\"a,b\",x"
            .parse()
            .unwrap();
        assert_eq!(a.key, "experiment.c_values");
        assert_eq!(
            a.values,
            vec![
                Array(vec![Float(0.0), Float(1.0)]),
                Array(vec![Float(0.5)]),
                String("a,b".into()),
                String("x".into()),
            ]
        );
        assert_eq!(
            point_name(&[a.setting(0)]),
            "experiment.c_values=_0.0__1.0_"
        );
        assert_eq!(point_name(&[a.setting(2)]), "experiment.c_values=a_b");
        let e = "planner.max_queries=100,300,100"
            .parse::<SweepAxis>()
            .unwrap_err();
        assert!(e.to_string().contains("given twice"), "{e}");
        let one: SweepAxis = "planner.max_queries=100".parse().unwrap();
        assert_eq!(one.values, vec![Integer(100)]);
    }

    #[test]
    fn grid_varies_the_first_axis_slowest() {
        let a: SweepAxis = "p.a=1,2,3".parse().unwrap();
        let b: SweepAxis = "p.b=x,y".parse().unwrap();
        let names: Vec<String> = grid(&[a.clone(), b])
            .iter()
            .map(|p| point_name(p))
            .collect();
        assert_eq!(
            names,
            [
                "p.a=1,p.b=x",
                "p.a=1,p.b=y",
                "p.a=2,p.b=x",
                "p.a=2,p.b=y",
                "p.a=3,p.b=x",
                "p.a=3,p.b=y"
            ]
        );
        assert_eq!(grid(&[a]).len(), 3);
        assert_eq!(grid(&[]), vec![Vec::<Setting>::new()]);
    }
}
