//! Measures how often E and T come within d_safety for simple egos that ignore T, for a
//! non-cooperative (c = 0) and a cooperative (c = 1) trailing driver, over jittered trials
//! (seeds 0..n), with Wilson 95 % intervals.
//!
//! `cargo run -p traffic --release --example conflict -- --trials 200`

use clap::Parser;
use traffic::config::TrafficConfig;
use traffic::ego::SimpleEgo;
use traffic::metrics::{Z95, wilson_interval};
use traffic::rng::TrialStreams;
use traffic::sidm::NoiseState;
use traffic::world::World;

#[derive(Parser, Debug)]
struct Args {
    /// Trials per (ego, c) cell.
    #[arg(long, default_value_t = 200)]
    trials: u64,
    /// Optional TOML configuration.
    #[arg(long)]
    config: Option<std::path::PathBuf>,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let cfg = match &args.config {
        Some(p) => TrafficConfig::from_toml_str(&std::fs::read_to_string(p)?)?,
        None => TrafficConfig::default(),
    };
    let egos: [(&str, SimpleEgo); 6] = [
        ("constant-speed", SimpleEgo::ConstantSpeed),
        ("idm", SimpleEgo::Idm),
        ("sidm", SimpleEgo::Sidm(NoiseState::default())),
        (
            "jerk +0.6 for 4 s",
            SimpleEgo::ConstantJerk {
                jerk: 0.6,
                until: 4.0,
            },
        ),
        (
            "jerk -0.6 for 4 s",
            SimpleEgo::ConstantJerk {
                jerk: -0.6,
                until: 4.0,
            },
        ),
        (
            "pulse +-0.6, 3.5 s",
            SimpleEgo::JerkPulse {
                jerk: 0.6,
                half: 3.5,
            },
        ),
    ];
    println!(
        "{:<20} {:>4} {:>8} {:>18} {:>10} {:>10} {:>9}",
        "ego", "c", "close %", "Wilson 95 %", "collide %", "T brakes %", "E brakes %"
    );
    for (name, ego0) in egos {
        for c in [0.0, 1.0] {
            let (mut close, mut coll, mut tb, mut eb) = (0, 0, 0, 0);
            for seed in 0..args.trials {
                let mut w = World::new(&cfg, c, seed)?;
                let mut rng = TrialStreams::new(seed).strategy;
                let mut ego = ego0;
                while !w.is_done() {
                    let cmd = ego.command(
                        w.observation(),
                        w.model(),
                        &cfg.scenario.ego,
                        cfg.world.planner_dt,
                        &mut rng,
                    );
                    w.step_planner(cmd);
                }
                let m = w.metrics();
                close += usize::from(m.close_approach);
                coll += usize::from(m.collision.is_some());
                tb += usize::from(
                    m.safety_events
                        .iter()
                        .any(|e| e.vehicle == traffic::vehicle::VehicleId::Trailing),
                );
                eb += usize::from(
                    m.safety_events
                        .iter()
                        .any(|e| e.vehicle == traffic::vehicle::VehicleId::Ego),
                );
            }
            let n = args.trials as usize;
            let (lo, hi) = wilson_interval(close as u64, n as u64, Z95);
            let pct = |k: usize| 100.0 * k as f64 / n as f64;
            println!(
                "{:<20} {:>4} {:>8.1} {:>8.1} - {:>6.1} {:>10.1} {:>10.1} {:>9.1}",
                name,
                c,
                pct(close),
                100.0 * lo,
                100.0 * hi,
                pct(coll),
                pct(tb),
                pct(eb)
            );
        }
    }
    Ok(())
}
