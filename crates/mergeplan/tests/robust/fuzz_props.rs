//! The fuzz targets' cores (`robust_fuzz_core`, beside this file) as proptest properties, so that the
//! ordinary test suite (and CI, which has no cargo-fuzz) runs them on every change. The
//! long fuzz runs are `cargo fuzz run config_parse` / `model_step` (see ROBUSTNESS.md).

mod robust_fuzz_core;

use proptest::prelude::*;
use robust_fuzz_core::{config_bytes, encode, step_numbers};

/// Numbers that break naive code: signed zeros, the extremes, NaN, infinities, subnormals,
/// and plain road-scale values so that valid paths are taken too.
fn nasty() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -250.0..250.0f64,
        2 => 0.0..1.0f64,
        1 => any::<f64>(),
        2 => prop::sample::select(vec![
            0.0,
            -0.0,
            1.0,
            f64::NAN,
            -f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            5e-324,
            1e300,
            -1e300,
        ]),
    ]
}

/// Lines of keys and values drawn from the real configuration's vocabulary, so the parser
/// gets past the syntax into the range checks.
fn config_text() -> impl Strategy<Value = String> {
    let sections = prop::sample::select(vec![
        "",
        "[scenario.ego]",
        "[scenario.trailing]",
        "[scenario.trailing.idm]",
        "[scenario.lead]",
        "[scenario.road]",
        "[world]",
        "[world.safety]",
        "[world.sensor]",
        "[reward]",
        "[planner]",
        "[filter]",
        "[experiment]",
    ]);
    let keys = prop::sample::select(vec![
        "speed",
        "gap",
        "v0",
        "s0",
        "dt",
        "planner_dt",
        "max_time",
        "jerk_min",
        "jerk_max",
        "discount",
        "d_safety",
        "b_hard",
        "max_queries",
        "max_depth",
        "exploration",
        "actions",
        "particles",
        "grid_points",
        "dither",
        "trials",
        "c_values",
        "threads",
        "kind",
        "enabled",
        "merge_length",
        "bogus",
    ]);
    let values = prop_oneof![
        nasty().prop_map(|x| {
            // TOML spells the specials nan / inf; Rust's Display gives NaN / inf.
            if x.is_nan() {
                "nan".to_string()
            } else {
                format!("{x:?}")
            }
        }),
        (-3i64..2_000_000).prop_map(|i| i.to_string()),
        Just("true".to_string()),
        Just("\"grid\"".to_string()),
        Just("[0.0, 1.0]".to_string()),
        Just("[]".to_string()),
        Just("[-0.6, 0.6, nan]".to_string()),
        "[ -~]{0,12}",
    ];
    prop::collection::vec((sections, keys, values), 0..8).prop_map(|lines| {
        lines
            .into_iter()
            .map(|(s, k, v)| format!("{s}\n{k} = {v}\n"))
            .collect::<String>()
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn config_parse_on_arbitrary_bytes(data in prop::collection::vec(any::<u8>(), 0..200)) {
        config_bytes(&data);
    }

    #[test]
    fn config_parse_on_config_like_text(text in config_text()) {
        config_bytes(text.as_bytes());
    }

    #[test]
    fn model_step_on_arbitrary_bytes(data in prop::collection::vec(any::<u8>(), 0..260)) {
        step_numbers(&data);
    }

    #[test]
    fn model_step_on_nasty_numbers(selector in any::<u8>(), xs in prop::collection::vec(nasty(), 32)) {
        let mut data = vec![selector];
        data.extend(encode(&xs));
        step_numbers(&data);
    }
}

#[test]
fn model_step_on_a_valid_start_is_exercised_to_the_end() {
    // A start that the world accepts, so that every stage of the core really runs (the
    // random cases above mostly stop at construction).
    let scene = [-140.0, 20.0, 0.0, -180.0, 25.0, 0.0, -120.0, 25.0, 0.0];
    let obs = [-139.0, 20.0, 0.0, -178.0, 25.0, -118.0, 25.0];
    for selector in 0..=255u8 {
        let mut xs = scene.to_vec();
        xs.extend([0.5, 0.3]);
        xs.extend(obs);
        xs.extend(obs);
        // A NaN-laden second observation for half of the selectors.
        if selector & 16 == 0 {
            xs.extend(obs);
        } else {
            xs.extend([
                f64::NAN,
                f64::INFINITY,
                0.0,
                f64::NAN,
                -1.0,
                f64::NAN,
                1e308,
            ]);
        }
        let mut data = vec![selector];
        data.extend(encode(&xs));
        step_numbers(&data);
    }
}

#[test]
fn config_core_accepts_the_default_and_rejects_garbage() {
    use mergeplan::config::Config;
    let text = Config::default().to_toml_string();
    assert_eq!(Config::from_toml_str(&text).unwrap(), Config::default());
    config_bytes(text.as_bytes());
    assert!(Config::from_toml_str("[planner]\nmax_queries = nan\n").is_err());
    config_bytes(b"[planner]\nmax_queries = nan\n");
    config_bytes(&[0xff, 0xfe, 0x00]);
}
