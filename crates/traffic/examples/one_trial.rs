//! Runs one trial with a simple ego and writes its trajectory (every world step) as CSV.
//!
//! `cargo run -p traffic --release --example one_trial -- --ego constant-jerk --c 0 --seed 1 --out trace.csv`

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;

use clap::{Parser, ValueEnum};
use traffic::config::TrafficConfig;
use traffic::ego::SimpleEgo;
use traffic::rng::TrialStreams;
use traffic::sidm::NoiseState;
use traffic::world::World;

#[derive(Clone, Copy, Debug, ValueEnum)]
enum EgoKind {
    ConstantSpeed,
    ConstantJerk,
    Idm,
    Sidm,
}

#[derive(Parser, Debug)]
#[command(about = "Run one merge trial with a simple ego and write its trajectory as CSV")]
struct Args {
    /// Ego driver.
    #[arg(long, value_enum, default_value = "constant-speed")]
    ego: EgoKind,
    /// True cooperation level of the trailing driver.
    #[arg(long, default_value_t = 0.0)]
    c: f64,
    /// Trial seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Jerk of the constant-jerk ego, m/s^3.
    #[arg(long, default_value_t = 0.6)]
    jerk: f64,
    /// Duration of the jerk ramp, s.
    #[arg(long, default_value_t = 4.0)]
    jerk_duration: f64,
    /// TOML file with [scenario], [world], [reward] sections (defaults if absent).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Output CSV path.
    #[arg(long, default_value = "trace.csv")]
    out: PathBuf,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let cfg = match &args.config {
        Some(p) => TrafficConfig::from_toml_str(&std::fs::read_to_string(p)?)?,
        None => TrafficConfig::default(),
    };
    let mut world = World::new(&cfg, args.c, args.seed)?;
    let mut rng = TrialStreams::new(args.seed).strategy;
    let mut ego = match args.ego {
        EgoKind::ConstantSpeed => SimpleEgo::ConstantSpeed,
        EgoKind::ConstantJerk => SimpleEgo::ConstantJerk {
            jerk: args.jerk,
            until: args.jerk_duration,
        },
        EgoKind::Idm => SimpleEgo::Idm,
        EgoKind::Sidm => SimpleEgo::Sidm(NoiseState::default()),
    };
    let mut out = BufWriter::new(File::create(&args.out)?);
    writeln!(out, "{}", traffic::snapshot::Snapshot::CSV_HEADER)?;
    writeln!(out, "{}", world.snapshot().csv_row())?;
    let h = cfg.world.planner_dt;
    while !world.is_done() {
        let cmd = ego.command(
            world.observation(),
            world.model(),
            &cfg.scenario.ego,
            h,
            &mut rng,
        );
        for _ in 0..cfg.world.substeps() {
            world.step(cmd);
            writeln!(out, "{}", world.snapshot().csv_row())?;
            if world.is_done() {
                break;
            }
        }
        world.finish_planner_step();
    }
    out.flush()?;
    let m = world.metrics();
    eprintln!(
        "wrote {}; close approach: {} (first at {:?} s), collision: {:?}, min distance {:.2} m, \
         min TTC {:.2} s, time to merge {:?} s, return {:.2} (discounted {:.2}), ended: {:?}",
        args.out.display(),
        m.close_approach,
        m.first_close_approach_time,
        m.collision,
        m.min_distance,
        m.min_ttc,
        m.time_to_merge,
        m.undiscounted_return,
        m.discounted_return,
        m.termination
    );
    Ok(())
}
