//! What planning costs against k, the vehicles the planner plans over: the learned agent
//! (filters and POMCPOW, 1000 queries) on AutonomousMerging.jl's traffic, median and 99th
//! percentile of the wall time per step over at least 1000 steps, one thread.
//!
//! `cargo run --release -p mergeplan --example stream_planning_cost -- [QUERIES] [STEPS]`
//! (defaults 1000, 1000).

use merge_planner::stream_agent::StreamStrategy;
use mergeplan::stream_study::{autonomous_merging, run_traced};

fn main() {
    let args: Vec<u64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("numbers: QUERIES STEPS"))
        .collect();
    let queries = args.first().copied().unwrap_or(1000);
    let want = args.get(1).copied().unwrap_or(1000) as usize;
    println!("| k | steps | median ms | p99 ms | max ms |");
    println!("|---:|---:|---:|---:|---:|");
    for k in [1, 2, 4, 8] {
        let mut study = autonomous_merging();
        study.k = k;
        study.config.planner.search.max_queries = Some(queries);
        let mut ms = Vec::new();
        let mut trial = 0;
        while ms.len() < want {
            let mut steps = Vec::new();
            run_traced(&study, StreamStrategy::Learned, 99, trial, Some(&mut steps));
            ms.extend(steps.iter().map(|s| s.plan_ms));
            trial += 1;
        }
        ms.sort_by(f64::total_cmp);
        let q = |p: f64| ms[((ms.len() - 1) as f64 * p).round() as usize];
        println!(
            "| {k} | {} | {:.2} | {:.2} | {:.2} |",
            ms.len(),
            q(0.5),
            q(0.99),
            ms[ms.len() - 1]
        );
    }
}
