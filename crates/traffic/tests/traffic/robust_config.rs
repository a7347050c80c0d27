//! Bad configuration input for the `[scenario]`, `[world]` and `[reward]` sections: every
//! numeric field of the default configuration, found by walking its serialised TOML (so a
//! field added later is covered without touching this test), is set to NaN, +inf, -inf and
//! +-1e300 in turn; each must be rejected with an error that names exactly that field and
//! the value, and says what is allowed.

use traffic::config::TrafficConfig;
use traffic::error::TrafficConfigError;

/// Dotted paths of every numeric leaf of `t`.
fn numeric_leaves(prefix: &str, t: &toml::Table, out: &mut Vec<String>) {
    for (k, v) in t {
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(sub) => numeric_leaves(&path, sub, out),
            toml::Value::Float(_) | toml::Value::Integer(_) => out.push(path),
            _ => {}
        }
    }
}

fn set(t: &mut toml::Table, path: &str, v: toml::Value) {
    let mut parts: Vec<&str> = path.split('.').collect();
    let last = parts.pop().unwrap();
    let mut cur = t;
    for p in parts {
        cur = cur
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .unwrap();
    }
    cur.insert(last.to_string(), v);
}

/// The default configuration with the optional keys present (they default to absent and
/// would otherwise escape the walk).
fn full_default() -> toml::Table {
    let mut t: toml::Table = toml::from_str(&TrafficConfig::default().to_toml_string()).unwrap();
    set(&mut t, "scenario.lead.speed", toml::Value::Float(25.0));
    set(&mut t, "scenario.lead.gap", toml::Value::Float(40.0));
    let text = t.to_string();
    TrafficConfig::from_toml_str(&text).expect("the full default validates");
    t
}

/// The field(s) an error names.
fn named_fields(e: &TrafficConfigError) -> Vec<String> {
    match e {
        TrafficConfigError::OutOfRange(r) => vec![r.field.clone()],
        TrafficConfigError::Inconsistent { field, .. } => vec![field.clone()],
        TrafficConfigError::Misordered(o) => vec![o.low_field.clone(), o.high_field.clone()],
        TrafficConfigError::Parse(m) => vec![format!("parse error: {m}")],
    }
}

#[test]
fn every_numeric_field_rejects_non_finite_and_absurd_values_by_name() {
    let base = full_default();
    let mut leaves = Vec::new();
    numeric_leaves("", &base, &mut leaves);
    // The walk must really see the sections (a broken walk would pass vacuously).
    assert!(
        leaves.len() >= 50,
        "only {} numeric fields found",
        leaves.len()
    );
    for must in [
        "world.dt",
        "world.planner_dt",
        "scenario.ego.jerk_min",
        "scenario.trailing.idm.v0",
        "scenario.lead.gap",
        "reward.discount",
        "world.trailing_noise.q",
    ] {
        assert!(
            leaves.iter().any(|l| l == must),
            "{must} not among {leaves:?}"
        );
    }
    let mut failures = Vec::new();
    for leaf in &leaves {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e300] {
            let mut t = base.clone();
            set(&mut t, leaf, toml::Value::Float(bad));
            match TrafficConfig::from_toml_str(&t.to_string()) {
                Ok(_) => failures.push(format!("{leaf} = {bad} accepted")),
                Err(e) => {
                    let fields = named_fields(&e);
                    let msg = e.to_string();
                    // Every kind of error writes `FIELD = VALUE`; look for that pair, since
                    // the allowed range alone may already contain `inf`.
                    let value_shown = msg.contains(&format!("{leaf} = {bad}"));
                    // A bad value may legitimately trip a consistency check that names the
                    // other field (e.g. planner_dt / dt), but it must still name this one
                    // unless the other field's message names this one's value.
                    if !fields.iter().any(|f| f == leaf) {
                        failures.push(format!("{leaf} = {bad}: error names {fields:?}: {msg}"));
                    } else if !value_shown {
                        failures.push(format!("{leaf} = {bad}: value not shown: {msg}"));
                    }
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn out_of_range_message_names_field_value_and_allowed_range() {
    let e = TrafficConfig::from_toml_str("[world]\ndt = -0.05").unwrap_err();
    assert_eq!(
        e,
        TrafficConfigError::OutOfRange(bounds::RangeError {
            field: "world.dt".into(),
            value: "-0.05".into(),
            allowed: "(0, 1]".into()
        })
    );
    assert_eq!(
        e.to_string(),
        "world.dt = -0.05 is out of range; allowed: (0, 1]"
    );
}

#[test]
fn physical_ranges_of_the_issue() {
    // dt > 0.
    for dt in ["0.0", "-1.0", "nan"] {
        let e = TrafficConfig::from_toml_str(&format!("[world]\ndt = {dt}")).unwrap_err();
        assert_eq!(named_fields(&e), ["world.dt"], "{e}");
    }
    // Jerk limits ordered: the lower one must not be above the upper one (each is also
    // range-checked on its own side of 0, so the order check fires at jerk_min = jerk_max
    // = 0 only if both are allowed: that equal case is valid).
    TrafficConfig::from_toml_str("[scenario.ego]\njerk_min = 0.0\njerk_max = 0.0").unwrap();
    let e =
        TrafficConfig::from_toml_str("[scenario.ego]\njerk_min = 0.1\njerk_max = 0.6").unwrap_err();
    assert_eq!(named_fields(&e), ["scenario.ego.jerk_min"], "{e}");
    let e = TrafficConfig::from_toml_str("[scenario.ego]\naccel_min = 1.0").unwrap_err();
    assert_eq!(named_fields(&e), ["scenario.ego.accel_min"], "{e}");
    // Ordered pairs that can both be on either side.
    let e = TrafficConfig::from_toml_str(
        "[scenario.trailing]\nttm_offset_min = 1.0\nttm_offset_max = 0.5",
    )
    .unwrap_err();
    assert_eq!(
        e,
        TrafficConfigError::Misordered(bounds::OrderError {
            low_field: "scenario.trailing.ttm_offset_min".into(),
            low: 1.0,
            high_field: "scenario.trailing.ttm_offset_max".into(),
            high: 0.5
        })
    );
    // Discount in (0, 1].
    for d in ["0.0", "1.0000001"] {
        let e = TrafficConfig::from_toml_str(&format!("[reward]\ndiscount = {d}")).unwrap_err();
        assert_eq!(named_fields(&e), ["reward.discount"], "{e}");
    }
    TrafficConfig::from_toml_str("[reward]\ndiscount = 1.0").unwrap();
}

#[test]
fn wrong_types_and_syntax_errors_are_parse_errors_with_a_position() {
    let e = TrafficConfig::from_toml_str("[world]\ndt = \"fast\"").unwrap_err();
    let TrafficConfigError::Parse(m) = &e else {
        panic!("{e:?}")
    };
    assert!(m.contains("line 2"), "{m}");
    let e = TrafficConfig::from_toml_str("[world]\n\ndt = = 0.05").unwrap_err();
    let TrafficConfigError::Parse(m) = &e else {
        panic!("{e:?}")
    };
    assert!(m.contains("line 3, column"), "{m}");
}
