//! The cost of one trial in SUMO against one trial in the built-in world, side by side: the
//! same trials (strategy, c, seed) run in turn in the built-in world, in SUMO without the
//! no-ego replay and in SUMO with it (the default), in one thread, interleaved so that a
//! change in the machine's load hits all three alike. Prints the mean wall time per trial
//! with a 95 % interval (normal approximation), the part of it spent planning (summed from the
//! trace) and the rest (the world, the estimator, the loop).
//!
//! ```sh
//! export SUMO_HOME="$(scripts/install-sumo.sh --print-home)"
//! cargo run --release -p mergeplan --example world_cost -- sumo/experiment-idm.toml 20
//! ```
//!
//! Arguments: a configuration with `world.kind = "sumo"` (its scenario serves both worlds),
//! trials per strategy (default 10).

use mergeplan::config::Config;
use mergeplan::record::{StrategyName, TrialSpec};
use mergeplan::trial::run_trial;
use std::time::Instant;
use traffic::config::WorldKind;

/// Mean and half-width of its 95 % interval.
fn mean_ci(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, 1.96 * (var / n).sqrt())
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args
        .first()
        .ok_or_else(|| anyhow::anyhow!("usage: world_cost CONFIG.toml [TRIALS]"))?;
    let trials: u64 = args.get(1).map_or(Ok(10), |s| s.parse())?;
    let sumo = Config::from_toml_str(&std::fs::read_to_string(path)?)?;
    anyhow::ensure!(
        sumo.world.kind == WorldKind::Sumo,
        "{path}: world.kind is not sumo"
    );
    let mut builtin = sumo.clone();
    builtin.set_world(WorldKind::Builtin);
    let mut no_replay = sumo.clone();
    no_replay.sumo.as_mut().expect("sumo world").replay = false;
    let worlds = [
        ("built-in", &builtin),
        ("SUMO, no replay", &no_replay),
        ("SUMO + replay", &sumo),
    ];
    mergeplan::trial::check_world(&sumo)?;
    // Warm-up: the network is built and the thread's SUMO started outside the timings.
    let warm = TrialSpec {
        strategy: StrategyName::Sidm,
        c_true: 1.0,
        trial_id: 0,
        seed: 1,
    };
    run_trial(&sumo, &warm, false)?;
    println!(
        "{trials} trials per strategy (c alternating 1, 0), one thread, mean per trial with 95 % interval"
    );
    println!("| strategy | world | wall ms | planning ms | rest ms | planner steps |");
    println!("|---|---|---:|---:|---:|---:|");
    for strategy in StrategyName::ALL {
        let mut wall = vec![Vec::new(); worlds.len()];
        let mut plan = vec![Vec::new(); worlds.len()];
        let mut steps = vec![Vec::new(); worlds.len()];
        for i in 0..trials {
            let spec = TrialSpec {
                strategy,
                c_true: if i % 2 == 0 { 1.0 } else { 0.0 },
                trial_id: i,
                seed: 1000 + i,
            };
            for (k, (_, cfg)) in worlds.iter().enumerate() {
                let t0 = Instant::now();
                let out = run_trial(cfg, &spec, true)?;
                wall[k].push(t0.elapsed().as_secs_f64() * 1e3);
                let rows = out.trace.unwrap_or_default();
                plan[k].push(rows.iter().map(|r| r.plan_ms).sum::<f64>());
                steps[k].push(f64::from(out.record.steps));
            }
        }
        for (k, (name, _)) in worlds.iter().enumerate() {
            let (w, wh) = mean_ci(&wall[k]);
            let (p, ph) = mean_ci(&plan[k]);
            let rest: Vec<f64> = wall[k].iter().zip(&plan[k]).map(|(a, b)| a - b).collect();
            let (r, rh) = mean_ci(&rest);
            let (s, _) = mean_ci(&steps[k]);
            println!(
                "| {strategy} | {name} | {w:.1} +- {wh:.1} | {p:.1} +- {ph:.1} | {r:.1} +- {rh:.1} | {s:.1} |"
            );
        }
    }
    Ok(())
}
