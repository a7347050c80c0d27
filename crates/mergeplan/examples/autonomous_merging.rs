//! AutonomousMerging.jl's dense merge with our planner: every strategy on the same traffic,
//! collisions, timeouts and times with 95 % intervals, next to the published rows.
//!
//! `cargo run --release -p mergeplan --example autonomous_merging -- [TRIALS] [K] [QUERIES] [SEED]`
//! (defaults 200, 4, 300, 2026). Then the step-by-step trace of the first trial that
//! `learned` ended in a collision, and of the first that timed out.

use merge_planner::stream_agent::StreamStrategy;
use mergeplan::stream_study::{autonomous_merging, run_study, run_traced, summarize};
use std::time::Instant;
use traffic::stream_world::StreamEnd;

/// AutonomousMerging.jl's scripts/results.csv over 1000 episodes: collisions %, timeouts %,
/// mean steps of 0.5 s.
const PUBLISHED: [(&str, f64, f64, f64); 5] = [
    ("MCTS, fully observed", 0.0, 12.6, 58.6),
    ("MCTS, c = 0", 8.2, 78.4, 91.7),
    ("MCTS, c = 0.5", 19.5, 44.0, 71.8),
    ("MCTS, c = 1", 32.8, 6.8, 44.8),
    ("belief RL", 0.6, 3.7, 45.6),
];

fn main() {
    let args: Vec<u64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("numbers: TRIALS K QUERIES SEED"))
        .collect();
    let trials = args.first().copied().unwrap_or(200);
    let mut study = autonomous_merging();
    study.k = args.get(1).copied().unwrap_or(4) as usize;
    study.config.planner.search.max_queries = Some(args.get(2).copied().unwrap_or(300));
    let seed = args.get(3).copied().unwrap_or(2026);
    let strategies = [
        StreamStrategy::Oracle,
        StreamStrategy::Fixed(0.0),
        StreamStrategy::Fixed(0.5),
        StreamStrategy::Fixed(1.0),
        StreamStrategy::Learned,
    ];
    let start = Instant::now();
    let records = run_study(&study, &strategies, seed, trials);
    let wall = start.elapsed().as_secs_f64();
    println!(
        "AutonomousMerging.jl's scene, {trials} trials per strategy, k = {}, {} queries, seed {seed}, {wall:.0} s wall\n",
        study.k,
        study.config.planner.search.max_queries.unwrap_or(0)
    );
    println!(
        "| strategy | collisions % [95 %] | timeouts % [95 %] | mean time s [95 %] | mean steps | to merge point s | gap = oracle's | drivers braking hard | plan ms median / max |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for s in summarize(&records, &strategies) {
        let pct = |(k, (lo, hi)): (usize, (f64, f64))| {
            format!(
                "{:.1} [{:.1}, {:.1}]",
                100.0 * k as f64 / s.n as f64,
                100.0 * lo,
                100.0 * hi
            )
        };
        let (m, (lo, hi)) = s.mean_time;
        let (tm, (tlo, thi)) = s.mean_time_to_merge;
        let gap = s.oracle_gap.map_or("-".into(), |(a, b)| format!("{a}/{b}"));
        println!(
            "| {:?} | {} | {} | {m:.1} [{lo:.1}, {hi:.1}] | {:.1} | {tm:.1} [{tlo:.1}, {thi:.1}] | {gap} | {:.2} | {:.1} / {:.1} |",
            s.strategy,
            pct(s.collisions),
            pct(s.timeouts),
            m / study.world.dt,
            s.hard_braked_mean,
            s.plan_ms.0,
            s.plan_ms.1,
        );
    }
    for end in [StreamEnd::Collision, StreamEnd::Timeout] {
        let Some(r) = records
            .iter()
            .find(|r| r.strategy == StreamStrategy::Learned && r.end == end)
        else {
            continue;
        };
        let mut steps = Vec::new();
        run_traced(
            &study,
            StreamStrategy::Learned,
            seed,
            r.trial,
            Some(&mut steps),
        );
        println!(
            "\nLearned, trial {} ({end:?}): time, ego s / v / a, jerk, cars within 30 m (id: s @ v, c)",
            r.trial
        );
        for st in &steps {
            let near: Vec<String> = st
                .near
                .iter()
                .map(|(id, s, v, c)| format!("{id}: {s:.1} @ {v:.1}, c {c}"))
                .collect();
            println!(
                "  {:5.1}  {:7.2} / {:5.2} / {:5.2}  {:+.0}  {}",
                st.time,
                st.ego.s,
                st.ego.v,
                st.ego.a,
                st.jerk,
                near.join("; ")
            );
        }
    }
    println!("\nPublished (AutonomousMerging.jl, 1000 episodes):\n");
    println!("| policy | collisions % | timeouts % | mean steps |");
    println!("|---|---|---|---|");
    for (p, c, t, st) in PUBLISHED {
        println!("| {p} | {c} | {t} | {st} |");
    }
}
