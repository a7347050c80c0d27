//! Bad configuration files, through [`Config::from_toml_str`] (what the binary reads):
//! every numeric field of every section, found by walking the default configuration's
//! TOML, is set to NaN, +-inf and +-1e300 (integers: -1 and 2^63 - 1) in turn and must be
//! rejected with a message naming the field and the value; every key, misspelt, must be
//! rejected with a message naming the nearest valid key; a syntax error names its line and
//! column.

use mergeplan::config::{Config, ConfigError};

fn leaves(prefix: &str, t: &toml::Table, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in t {
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(sub) => leaves(&path, sub, out),
            _ => out.push((path, v.clone())),
        }
    }
}

fn table_at<'a>(t: &'a mut toml::Table, path: &[&str]) -> &'a mut toml::Table {
    let mut cur = t;
    for p in path {
        cur = cur
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .unwrap();
    }
    cur
}

fn set(t: &mut toml::Table, path: &str, v: toml::Value) {
    let parts: Vec<&str> = path.split('.').collect();
    let (last, dirs) = parts.split_last().unwrap();
    table_at(t, dirs).insert(last.to_string(), v);
}

/// The default configuration with the keys that default to absent or derived written out.
fn full_default() -> toml::Table {
    let mut t: toml::Table = toml::from_str(&Config::default().to_toml_string()).unwrap();
    set(&mut t, "scenario.lead.speed", toml::Value::Float(25.0));
    set(&mut t, "scenario.lead.gap", toml::Value::Float(40.0));
    set(&mut t, "experiment.threads", toml::Value::Integer(2));
    // The settings derived from the world ("auto") written as numbers, so that their range
    // checks are covered too.
    for (key, v) in [
        ("filter.position_std", 0.45),
        ("filter.speed_std", 0.35),
        ("planner.obs_position_std", 0.3),
        ("planner.obs_speed_std", 0.2),
        ("planner.likelihood_position_std", 0.45),
    ] {
        set(&mut t, key, toml::Value::Float(v));
    }
    Config::from_toml_str(&t.to_string()).expect("the full default validates");
    t
}

#[test]
fn every_numeric_field_rejects_non_finite_and_absurd_values_by_name() {
    let base = full_default();
    let mut all = Vec::new();
    leaves("", &base, &mut all);
    let floats: Vec<&String> = all
        .iter()
        .filter(|(_, v)| v.is_float())
        .map(|(k, _)| k)
        .collect();
    let ints: Vec<&String> = all
        .iter()
        .filter(|(_, v)| v.is_integer())
        .map(|(k, _)| k)
        .collect();
    assert!(floats.len() >= 70, "{} float fields", floats.len());
    for must in [
        "planner.exploration",
        "filter.dither",
        "world.dt",
        "reward.discount",
    ] {
        assert!(floats.iter().any(|f| *f == must), "{must}");
    }
    for must in [
        "planner.max_queries",
        "filter.particles",
        "experiment.trials",
        "experiment.threads",
    ] {
        assert!(ints.iter().any(|f| *f == must), "{must}");
    }
    let mut failures = Vec::new();
    let mut check = |leaf: &str, v: toml::Value, shown: &str, base: &toml::Table| {
        let mut t = base.clone();
        set(&mut t, leaf, v.clone());
        match Config::from_toml_str(&t.to_string()) {
            Ok(_) => failures.push(format!("{leaf} = {v} accepted")),
            Err(e) => {
                let msg = e.to_string();
                // Range errors carry the dotted path; type errors (a negative integer for an
                // unsigned field) come from the parser, whose message quotes the line, key
                // included.
                let key = leaf.rsplit('.').next().unwrap();
                let named =
                    msg.contains(leaf) || (matches!(e, ConfigError::Parse(_)) && msg.contains(key));
                if !named || !msg.contains(shown) {
                    failures.push(format!("{leaf} = {v}: {msg}"));
                }
            }
        }
    };
    for leaf in &floats {
        for (bad, shown) in [
            (f64::NAN, "NaN"),
            (f64::INFINITY, "inf"),
            (f64::NEG_INFINITY, "-inf"),
            (1e300, "1000000000"),
            (-1e300, "-1000000000"),
        ] {
            check(leaf, toml::Value::Float(bad), shown, &base);
        }
    }
    for leaf in &ints {
        check(leaf, toml::Value::Integer(-1), "-1", &base);
        if *leaf != "experiment.seed" {
            check(
                leaf,
                toml::Value::Integer(i64::MAX),
                "9223372036854775807",
                &base,
            );
        }
    }
    // Numbers inside arrays.
    for (leaf, bad, name) in [
        ("planner.actions", "[0.0, nan]", "planner.actions[1]"),
        ("planner.actions", "[inf]", "planner.actions[0]"),
        ("planner.actions", "[0.3, 0.3]", "planner.actions[1]"),
        ("planner.actions", "[]", "planner.actions"),
        ("experiment.c_values", "[nan]", "experiment.c_values"),
        ("experiment.c_values", "[0.0, 1.5]", "experiment.c_values"),
    ] {
        let mut t = base.clone();
        let v: toml::Value =
            toml::from_str::<toml::Table>(&format!("x = {bad}")).unwrap()["x"].clone();
        set(&mut t, leaf, v);
        match Config::from_toml_str(&t.to_string()) {
            Ok(_) => failures.push(format!("{leaf} = {bad} accepted")),
            Err(e) if !e.to_string().contains(name) => {
                failures.push(format!("{leaf} = {bad}: {e}"))
            }
            Err(_) => {}
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn ranges_named_in_the_issue() {
    let err = |text: &str| Config::from_toml_str(text).unwrap_err().to_string();
    assert_eq!(
        err("[world]\ndt = 0.0"),
        "world.dt = 0 is out of range; allowed: (0, 1]"
    );
    // Jerk limits are ordered through their ranges (jerk_min <= 0 <= jerk_max); pairs
    // that can be on either side of each other have an order check.
    assert_eq!(
        err("[scenario.ego]\njerk_min = 0.6\njerk_max = 0.5"),
        "scenario.ego.jerk_min = 0.6 is out of range; allowed: [-50, 0]"
    );
    assert_eq!(
        err("[scenario.trailing]\nttm_offset_min = 0.6\nttm_offset_max = 0.5"),
        "scenario.trailing.ttm_offset_min = 0.6 must not exceed scenario.trailing.ttm_offset_max = 0.5"
    );
    assert_eq!(
        err("[filter]\nparticles = 0"),
        "filter.particles = 0 is out of range; allowed: 1 ..= 10000000"
    );
    assert!(err("[experiment]\nc_values = [1.5]").contains("experiment.c_values = 1.5"));
    Config::from_toml_str("[filter]\nparticles = 1").unwrap();
    Config::from_toml_str("[experiment]\nc_values = [0.0, 0.25, 1.0]\ntrials = 3").unwrap();
    // The cooperation level c is in [0, 1] wherever it appears.
    for c in ["-0.01", "1.01", "nan"] {
        assert!(err(&format!("[experiment]\nc_values = [{c}]")).contains("c_values"));
    }
}

/// Optimal-string-alignment distance, written out recursively with memoisation (an
/// implementation independent of the one in the crate).
fn osa(
    a: &[char],
    b: &[char],
    memo: &mut std::collections::HashMap<(usize, usize), usize>,
) -> usize {
    if a.is_empty() || b.is_empty() {
        return a.len() + b.len();
    }
    if let Some(&d) = memo.get(&(a.len(), b.len())) {
        return d;
    }
    let (n, m) = (a.len(), b.len());
    let mut d = (osa(&a[..n - 1], b, memo) + 1)
        .min(osa(a, &b[..m - 1], memo) + 1)
        .min(osa(&a[..n - 1], &b[..m - 1], memo) + usize::from(a[n - 1] != b[m - 1]));
    if n > 1 && m > 1 && a[n - 1] == b[m - 2] && a[n - 2] == b[m - 1] {
        d = d.min(osa(&a[..n - 2], &b[..m - 2], memo) + 1);
    }
    memo.insert((n, m), d);
    d
}

fn distance(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    osa(&a, &b, &mut std::collections::HashMap::new())
}

/// The key suggested in an unknown-key message.
fn suggestion(msg: &str) -> Option<String> {
    let i = msg.find("did you mean `")? + "did you mean `".len();
    let j = msg[i..].find('`')?;
    Some(msg[i..i + j].to_string())
}

#[test]
fn every_misspelt_key_is_rejected_naming_the_closest_valid_key() {
    let base = full_default();
    // Every table and every key in it (sub-tables are keys of their parent too).
    fn tables(prefix: Vec<String>, t: &toml::Table, out: &mut Vec<(Vec<String>, Vec<String>)>) {
        out.push((prefix.clone(), t.keys().cloned().collect()));
        for (k, v) in t {
            if let toml::Value::Table(sub) = v {
                let mut p = prefix.clone();
                p.push(k.clone());
                tables(p, sub, out);
            }
        }
    }
    let mut all = Vec::new();
    tables(Vec::new(), &base, &mut all);
    let mut checked = 0;
    let mut failures = Vec::new();
    for (path, keys) in &all {
        for key in keys {
            let chars: Vec<char> = key.chars().collect();
            let mut typos = vec![
                chars[..chars.len() - 1].iter().collect::<String>(), // dropped last letter
                format!("{key}s"),                                   // extra letter
            ];
            if chars.len() >= 2 {
                let mut sw = chars.clone();
                sw.swap(0, 1);
                typos.push(sw.into_iter().collect()); // swapped first two letters
            }
            for typo in typos {
                if typo.is_empty() || keys.contains(&typo) {
                    continue;
                }
                let mut t = base.clone();
                let dirs: Vec<&str> = path.iter().map(String::as_str).collect();
                table_at(&mut t, &dirs).insert(typo.clone(), toml::Value::Integer(1));
                let msg = match Config::from_toml_str(&t.to_string()) {
                    Ok(_) => {
                        failures.push(format!("{path:?}.{typo} accepted"));
                        continue;
                    }
                    Err(e) => e.to_string(),
                };
                assert!(msg.contains(&format!("unknown field `{typo}`")), "{msg}");
                let best = keys.iter().map(|k| distance(&typo, k)).min().unwrap();
                let nearest: Vec<&String> =
                    keys.iter().filter(|k| distance(&typo, k) == best).collect();
                match suggestion(&msg) {
                    Some(s) if nearest.len() == 1 && &s == key => {}
                    Some(s) if nearest.len() > 1 && nearest.contains(&&s) => {}
                    other => failures.push(format!(
                        "{path:?}: `{typo}` suggested {other:?}, nearest {nearest:?}: {msg}"
                    )),
                }
                checked += 1;
            }
        }
    }
    assert!(checked > 200, "only {checked} typos checked");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn unknown_key_message_names_the_key_the_nearest_one_and_the_line() {
    let e = Config::from_toml_str("[planner]\nmax_queries = 5\nmax_querys = 5\n").unwrap_err();
    let ConfigError::Parse(msg) = &e else {
        panic!("{e:?}")
    };
    assert!(msg.contains("line 3, column 1"), "{msg}");
    assert!(
        msg.contains("unknown field `max_querys`") && msg.contains("did you mean `max_queries`?"),
        "{msg}"
    );
    // An unknown section is named the same way.
    let msg = Config::from_toml_str("[planer]\nmax_queries = 5\n")
        .unwrap_err()
        .to_string();
    assert_eq!(suggestion(&msg).as_deref(), Some("planner"), "{msg}");
}

#[test]
fn syntax_errors_show_line_and_column() {
    // The second `=` on line 3 is the first character that cannot be parsed.
    let text = "[planner]\nmax_queries = 5\nmax_depth = = 5\n";
    let col = text.lines().nth(2).unwrap().rfind('=').unwrap() + 1;
    assert_eq!(col, 13);
    let msg = Config::from_toml_str(text).unwrap_err().to_string();
    assert!(msg.contains(&format!("line 3, column {col}")), "{msg}");
    // An unterminated table header.
    let msg = Config::from_toml_str("\n\n[world\ndt = 0.1\n")
        .unwrap_err()
        .to_string();
    assert!(msg.contains("line 3, column"), "{msg}");
    // A value of the wrong type names its line too.
    let msg = Config::from_toml_str("[filter]\n\nparticles = \"many\"\n")
        .unwrap_err()
        .to_string();
    assert!(msg.contains("line 3, column 13"), "{msg}");
}

/// The SUMO world's `[sumo]` section (`world.kind = "sumo"`): every number of the section and
/// of its driver type set to NaN, +-inf, +-1e300 in turn, a range `[low, high]` with a bad
/// end or reversed, an unknown car-following model, and the section without the SUMO world;
/// each rejected naming the field (these checks need no SUMO).
#[test]
fn every_sumo_field_rejects_bad_values_by_name() {
    use toml::Value;
    let mut t = full_default();
    set(&mut t, "world.kind", Value::String("sumo".into()));
    let filled = Config::from_toml_str(&t.to_string()).expect("world.kind = sumo alone");
    assert!(filled.sumo.is_some(), "an absent [sumo] takes its defaults");
    let mut base: toml::Table = toml::from_str(&filled.to_toml_string()).unwrap();
    set(&mut base, "sumo.step_length", Value::Float(0.05));
    Config::from_toml_str(&base.to_string()).expect("the full SUMO default validates");
    let mut all = Vec::new();
    leaves("", &base, &mut all);
    let floats: Vec<String> = all
        .iter()
        .filter(|(k, v)| k.starts_with("sumo.") && v.is_float())
        .map(|(k, _)| k.clone())
        .collect();
    assert!(floats.len() >= 6, "{floats:?}");
    let driver = |t: &mut toml::Table| -> toml::Table {
        t["sumo"]["drivers"].as_array().unwrap()[0]
            .as_table()
            .unwrap()
            .clone()
    };
    let set_driver = |t: &mut toml::Table, d: toml::Table| {
        t.get_mut("sumo").unwrap().as_table_mut().unwrap()["drivers"] =
            Value::Array(vec![Value::Table(d)]);
    };
    let mut failures = Vec::new();
    let mut expect =
        |t: &toml::Table, what: String, name: &str| match Config::from_toml_str(&t.to_string()) {
            Ok(_) => failures.push(format!("{what} accepted")),
            Err(e) if !e.to_string().contains(name) => failures.push(format!("{what}: {e}")),
            Err(_) => {}
        };
    let bad = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e300];
    for leaf in &floats {
        for x in bad {
            let mut t = base.clone();
            set(&mut t, leaf, Value::Float(x));
            expect(&t, format!("{leaf} = {x}"), leaf);
        }
    }
    // A Krauss driver: the one with every key, sigma included.
    let mut d0 = driver(&mut base.clone());
    d0.insert("model".into(), Value::String("Krauss".into()));
    d0.insert("sigma".into(), Value::Float(0.5));
    for key in [
        "weight",
        "max_speed",
        "speed_factor",
        "accel",
        "decel",
        "tau",
        "min_gap",
        "sigma",
    ] {
        let name = format!("sumo.drivers[0].{key}");
        for x in bad {
            let mut t = base.clone();
            let mut d = d0.clone();
            d.insert(key.into(), Value::Float(x));
            set_driver(&mut t, d);
            expect(&t, format!("{name} = {x}"), &name);
        }
        if key != "weight" {
            let v = d0[key].as_float().unwrap();
            for (range, which) in [
                (vec![v, f64::NAN], "[1]"),
                (vec![-1.0, v], "[0]"),
                (vec![v + 0.01, v], "[1]"),
            ] {
                let mut t = base.clone();
                let mut d = d0.clone();
                d.insert(
                    key.into(),
                    Value::Array(range.iter().map(|x| Value::Float(*x)).collect()),
                );
                set_driver(&mut t, d);
                expect(&t, format!("{name} = {range:?}"), &format!("{name}{which}"));
            }
        }
    }
    let mut t = base.clone();
    let mut d = d0.clone();
    d.insert("model".into(), Value::String("Kraus".into()));
    set_driver(&mut t, d);
    expect(&t, "model Kraus".into(), "sumo.drivers[0].model");
    let mut t = base.clone();
    let mut d = d0.clone();
    d.insert(
        "attrs".into(),
        Value::Table(
            [("lcCooperative".to_string(), Value::Float(0.5))]
                .into_iter()
                .collect(),
        ),
    );
    set_driver(&mut t, d);
    expect(
        &t,
        "attrs.lcCooperative".into(),
        "sumo.drivers[0].attrs.lcCooperative",
    );
    // A desired speed the trailing car's start exceeds (SUMO would refuse to insert it).
    let mut t = base.clone();
    let mut d = d0.clone();
    d.insert("max_speed".into(), Value::Float(20.0));
    set_driver(&mut t, d);
    expect(&t, "max_speed 20".into(), "sumo.drivers[0].max_speed");
    let mut t = base.clone();
    set(&mut t, "sumo.step_length", Value::Float(0.03));
    expect(&t, "step_length 0.03".into(), "sumo.step_length");
    // [sumo] without the SUMO world.
    let mut t = base.clone();
    set(&mut t, "world.kind", Value::String("builtin".into()));
    expect(&t, "[sumo] with the built-in world".into(), "world.kind");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
