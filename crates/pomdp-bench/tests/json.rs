//! The JSON line of `pomdp-bench` against the library's own run of the same episodes: the
//! returns the crate README quotes are what `pomdp::simulate` gives with the planner and
//! filter the bench says it used, bit for bit, at any thread count.

use pomdp::particle::{BootstrapFilter, FilterConfig, Recovery};
use pomdp::problems::{SimpleLightDark, Tiger};
use pomdp::solvers::{
    FinalAction, Pomcp, PomcpConfig, Pomcpow, PomcpowConfig, SearchConfig, ValueFunction, Widening,
};
use pomdp::{Planner, Pomdp, simulate};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde_json::Value;

/// Runs the bench with `args` and `--json` and parses its line (the returns, exactly, into
/// `exact`: serde_json's default float parser may miss the nearest double by an ulp).
fn bench(args: &[&str]) -> Value {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_pomdp-bench"))
        .args(args)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "pomdp-bench {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let mut json: Value = serde_json::from_str(&text).unwrap();
    let exact: serde_json::Map<String, Value> = ["mean_discounted_return", "stderr"]
        .iter()
        .map(|key| (key.to_string(), Value::from(raw_number(&text, key))))
        .collect();
    json["exact"] = Value::Object(exact);
    json
}

/// The number after `"key":` in `text`, parsed by the standard library (correctly rounded).
fn raw_number(text: &str, key: &str) -> f64 {
    let at = text.find(&format!("\"{key}\":")).unwrap() + key.len() + 3;
    let rest = &text[at..];
    let end = rest.find([',', '}']).unwrap();
    rest[..end].trim().parse().unwrap()
}

/// Episode `i`'s seed of stream `stream` under master seed `seed`, as the bench's help and
/// module documentation describe it (SplitMix64's finaliser over the three).
fn episode_seed(seed: u64, i: u64, stream: u64) -> u64 {
    let mut z = seed
        .wrapping_add(i.wrapping_mul(0x9E37_79B9_7F4A_7C15))
        .wrapping_add(stream.wrapping_mul(0xD1B5_4A32_D192_ED03));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The search settings the bench reports it used (`exploration`, `max_depth`, queries).
fn search(json: &Value) -> SearchConfig {
    SearchConfig {
        exploration: json["exploration"].as_f64().unwrap(),
        ucb_log_offset: json["ucb_log_offset"].as_f64().unwrap(),
        eps: None,
        max_depth: Some(json["max_depth"].as_u64().unwrap() as usize),
        max_queries: Some(json["sims_per_step"].as_u64().unwrap()),
        max_time: None,
        final_action: FinalAction::BestQ,
    }
}

/// The mean discounted return and the standard error of `episodes` episodes of `model`
/// planned by `planner()`, with the bench's filter settings from `json`.
fn library_run<M, P>(
    model: &M,
    json: &Value,
    episodes: u64,
    mut planner: impl FnMut() -> P,
) -> (f64, f64)
where
    M: pomdp::ObservationModel,
    P: Planner<M, pomdp::ParticleBelief<M::State>>,
{
    let config = FilterConfig {
        n_particles: json["particles"].as_u64().unwrap() as usize,
        resample_threshold: json["resample_threshold"].as_f64().unwrap(),
        recovery: Recovery::Reinitialize,
    };
    let seed = json["seed"].as_u64().unwrap();
    let max_steps = json["max_steps"].as_u64().unwrap() as usize;
    let returns: Vec<f64> = (0..episodes)
        .map(|i| {
            let mut filter = BootstrapFilter::new(config).unwrap();
            let mut world = Xoshiro256PlusPlus::seed_from_u64(episode_seed(seed, i, 1));
            let mut agent = Xoshiro256PlusPlus::seed_from_u64(episode_seed(seed, i, 2));
            let mut p = planner();
            simulate(
                model,
                &mut filter,
                &mut p,
                max_steps,
                &mut world,
                &mut agent,
            )
            .discounted_return
        })
        .collect();
    let n = returns.len() as f64;
    let mean = returns.iter().sum::<f64>() / n;
    let var = returns.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

fn assert_same(json: &Value, mean: f64, stderr: f64) {
    let got = json["exact"]["mean_discounted_return"].as_f64().unwrap();
    assert_eq!(got.to_bits(), mean.to_bits(), "bench {got}, library {mean}");
    let got = json["exact"]["stderr"].as_f64().unwrap();
    assert_eq!(
        got.to_bits(),
        stderr.to_bits(),
        "bench {got}, library {stderr}"
    );
    let ci = json["ci95"].as_array().unwrap();
    for (bound, want) in ci.iter().zip([mean - 1.96 * stderr, mean + 1.96 * stderr]) {
        let bound = bound.as_f64().unwrap();
        assert!(
            (bound - want).abs() <= 1e-12 * want.abs(),
            "{bound} vs {want}"
        );
    }
}

#[test]
fn tiger_with_fresh_pomcp_trees_is_the_librarys_run_at_one_and_two_threads() {
    let args = [
        "--problem",
        "tiger",
        "--solver",
        "pomcp",
        "--reuse-tree",
        "false",
        "--sims",
        "300",
        "--episodes",
        "4",
        "--max-steps",
        "25",
        "--particles",
        "400",
        "--seed",
        "7",
    ];
    let one = bench(&[&args[..], &["--threads", "1"]].concat());
    let two = bench(&[&args[..], &["--threads", "2"]].concat());
    assert_eq!(one["exact"], two["exact"], "threads change no result");
    assert_eq!(
        (one["episodes"].as_u64(), one["leaf"].as_str()),
        (Some(4), Some("zero"))
    );
    let config = PomcpConfig {
        search: search(&one),
        ..PomcpConfig::default()
    };
    let tiger = Tiger::new();
    let (mean, se) = library_run(&tiger, &one, 4, || {
        Pomcp::new(&tiger, config.clone())
            .unwrap()
            .with_estimator(ValueFunction(|_: &Tiger, _: &_, _| 0.0))
    });
    assert_same(&one, mean, se);
    // Not a constant: the discount is Tiger's, and 25 steps with 300 queries score
    // something other than 25 listens.
    let all_listen = (0..25).map(|k| -tiger.discount().powi(k)).sum::<f64>();
    assert_ne!(mean, all_listen);
}

#[test]
fn lightdark_with_pomcpow_is_the_librarys_run() {
    let json = bench(&[
        "--problem",
        "lightdark",
        "--solver",
        "pomcpow",
        "--sims",
        "300",
        "--episodes",
        "3",
        "--max-steps",
        "20",
        "--particles",
        "500",
        "--seed",
        "3",
    ]);
    assert_eq!(json["leaf"].as_str(), Some("mdp"));
    let config = PomcpowConfig {
        search: search(&json),
        action_widening: None,
        obs_widening: Widening {
            k: json["k_obs"].as_f64().unwrap(),
            alpha: json["alpha_obs"].as_f64().unwrap(),
        },
        ..PomcpowConfig::default()
    };
    let ld = SimpleLightDark::new();
    let (mean, se) = library_run(&ld, &json, 3, || {
        Pomcpow::new(&ld, config.clone())
            .unwrap()
            .with_estimator(ValueFunction(|m: &SimpleLightDark, s: &i32, _| {
                m.mdp_value(*s)
            }))
    });
    assert_same(&json, mean, se);
}
