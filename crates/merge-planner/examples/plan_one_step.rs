//! The planner alone on a recorded trial: feeds each observation of a trace (by default the
//! first steps of a `learned` trial at c = 0 recorded by `mergeplan run`, in
//! `tests/data/`) to a `learned` agent built from the default settings, and prints the jerk
//! it plans and its estimate of c next to what the trial recorded. With the trial's seed the
//! agent draws the same random numbers, so the two columns agree to the last bit:
//!
//! ```text
//! cargo run -p merge-planner --example plan_one_step [-- TRACE.csv SEED]
//! ```
//!
//! It needs nothing but this crate: no experiment, no file format beyond this reader, no
//! world (the observations stand in for one).

use merge_planner::config::AgentConfig;
use merge_planner::model::MergeObs;
use merge_planner::strategy::Agent;
use merge_planner::strategy_name::StrategyName;
use std::path::{Path, PathBuf};

/// One recorded step: what the sensor gave the agent, and what the agent then did.
pub struct Recorded {
    /// Time, s.
    pub time: f64,
    /// The observation.
    pub obs: MergeObs,
    /// The planned jerk, m/s^3.
    pub jerk: f64,
    /// The estimate of c after the observation: mean, 5 % and 95 % quantiles.
    pub c: [f64; 3],
}

/// The steps of a trace with the columns of `tests/data/recorded-learned-c0-seed3.csv`
/// (`#` lines are comments; columns are found by name).
pub fn read_recorded(path: &Path) -> Result<Vec<Recorded>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().ok_or("empty trace")?.split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or(format!("{}: no column {name}", path.display()))
    };
    let names = [
        "time",
        "obs_ego_s",
        "obs_ego_v",
        "obs_ego_a",
        "obs_trailing_s",
        "obs_trailing_v",
        "obs_lead_s",
        "obs_lead_v",
        "jerk",
        "c_mean",
        "c_q05",
        "c_q95",
    ];
    let idx: Vec<usize> = names.iter().map(|n| col(n)).collect::<Result<_, _>>()?;
    let beside = col("obs_ego_beside")?;
    let mut out = Vec::new();
    for (k, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        let v: Vec<f64> = idx
            .iter()
            .map(|&i| f.get(i).and_then(|s| s.parse().ok()))
            .collect::<Option<_>>()
            .ok_or(format!("{}: row {} is malformed", path.display(), k + 1))?;
        out.push(Recorded {
            time: v[0],
            obs: MergeObs {
                ego_s: v[1],
                ego_v: v[2],
                ego_a: v[3],
                trailing_s: v[4],
                trailing_v: v[5],
                lead_s: v[6],
                lead_v: v[7],
                ego_beside: f.get(beside) == Some(&"true"),
            },
            jerk: v[8],
            c: [v[9], v[10], v[11]],
        });
    }
    Ok(out)
}

/// The recording this crate ships.
pub fn default_recording() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/recorded-learned-c0-seed3.csv")
}

fn main() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(default_recording);
    let seed: u64 = args
        .next()
        .map_or(Ok(3), |s| s.parse())
        .map_err(|e| format!("SEED: {e}"))?;
    let steps = read_recorded(&path)?;
    // The true c only matters to the oracle strategies; `learned` must find it.
    let mut agent = Agent::new(&AgentConfig::default(), StrategyName::Learned, f64::NAN)
        .map_err(|e| e.to_string())?;
    // The stream a trial of this seed gives its strategy.
    let mut rng = traffic::rng::TrialStreams::new(seed).strategy;
    println!("time   jerk (recorded)   c mean (recorded)");
    for s in &steps {
        let d = agent.act(&s.obs, &mut rng);
        let c = d.estimate.map_or(f64::NAN, |e| e.mean);
        println!(
            "{:4.1} {:6.2} ({:6.2})   {c:.4} ({:.4})",
            s.time, d.jerk, s.jerk, s.c[0]
        );
    }
    Ok(())
}
