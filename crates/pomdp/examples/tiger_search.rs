//! How well does one POMCP search decide on continuing Tiger?
//!
//! Every belief a Tiger episode reaches is fixed by the net count `k` of "left" over
//! "right" since the last open, so a planner that looks only at the belief is a table
//! `pi(action | k)`. This example estimates that table for POMCP by running `--searches`
//! independent searches from the exact belief at each `|k| <= 4` (by symmetry, `k >= 0`), and
//! then computes the exact expected 100-step discounted return of the table from the uniform
//! belief: what `pomdp-bench --problem tiger --reuse-tree false` measures with an exact
//! belief, without the episode noise. It also prints the root's Q difference between
//! opening the far door and listening (exact value: +0.70 at `k = 2`, see the tests of
//! `problems::tiger`).
//!
//! ```sh
//! cargo run --release -p pomdp --example tiger_search -- --sims 4096 --searches 200
//! ```
//! Options: `--sims N` (queries per search, 4096), `--searches N` (per count, 200),
//! `--c X` (UCB constant, 110), `--depth N` (depth cap, 15), `--leaf X` (constant leaf
//! value, 0), `--most-visited` (final action by visits instead of best Q).

use pomdp::problems::{Tiger, TigerAction, TigerExactBelief};
use pomdp::solvers::{FinalAction, Pomcp, PomcpConfig, SearchConfig, ValueFunction};
use pomdp::{Planner, Pomdp};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::process::ExitCode;

/// Largest `|k|` with its own row in the table; larger counts use this row (the searches
/// there are as sure as at 4, and an episode rarely gets that far).
const K_TABLE: usize = 4;
/// Steps per episode, as in `pomdp-bench`.
const STEPS: usize = 100;

/// P(tiger left) after a net `k` "left" observations.
fn p_left(tiger: &Tiger, k: i64) -> f64 {
    let acc = tiger.listen_accuracy();
    1.0 / (1.0 + ((1.0 - acc) / acc).powi(k as i32))
}

struct Options {
    sims: u64,
    searches: u64,
    c: f64,
    depth: usize,
    leaf: f64,
    most_visited: bool,
}

fn parse() -> Result<Options, String> {
    let mut o = Options {
        sims: 4096,
        searches: 200,
        c: 110.0,
        depth: 15,
        leaf: 0.0,
        most_visited: false,
    };
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        if flag == "--most-visited" {
            o.most_visited = true;
            continue;
        }
        let value = args.next().ok_or(format!("{flag} needs a value"))?;
        let bad = || format!("{flag} {value}: not a number");
        match flag.as_str() {
            "--sims" => o.sims = value.parse().map_err(|_| bad())?,
            "--searches" => o.searches = value.parse().map_err(|_| bad())?,
            "--c" => o.c = value.parse().map_err(|_| bad())?,
            "--depth" => o.depth = value.parse().map_err(|_| bad())?,
            "--leaf" => o.leaf = value.parse().map_err(|_| bad())?,
            _ => return Err(format!("unknown option {flag}")),
        }
    }
    if o.searches < 2 {
        return Err("--searches must be at least 2".into());
    }
    Ok(o)
}

/// `[listen, open the likely tiger door, open the far door]` frequencies of the searches
/// at count `k >= 0`, and the mean and standard deviation of Q(far door) - Q(listen).
fn search_table(tiger: &Tiger, o: &Options, k: usize) -> Result<([f64; 3], f64, f64), String> {
    let config = PomcpConfig {
        search: SearchConfig {
            exploration: o.c,
            eps: None,
            max_depth: Some(o.depth),
            max_queries: Some(o.sims),
            final_action: if o.most_visited {
                FinalAction::MostVisited
            } else {
                FinalAction::BestQ
            },
            ..SearchConfig::default()
        },
        ..PomcpConfig::default()
    };
    let leaf = o.leaf;
    let belief = TigerExactBelief {
        p_left: p_left(tiger, k as i64),
        done: false,
    };
    let mut freq = [0.0; 3];
    let mut diffs = Vec::with_capacity(o.searches as usize);
    for i in 0..o.searches {
        let mut planner = Pomcp::new(tiger, config.clone())
            .map_err(|e| e.to_string())?
            .with_estimator(ValueFunction(move |_: &Tiger, _: &_, _: usize| leaf));
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1_000_000 * k as u64 + i);
        let (a, info) = planner.plan(tiger, &belief, &mut rng);
        // k >= 0: the tiger is more likely on the left (at k = 0 both doors are equal).
        let (tiger_door, far_door) = (1, 2);
        match a {
            TigerAction::Listen => freq[0] += 1.0,
            TigerAction::OpenLeft => freq[tiger_door] += 1.0,
            TigerAction::OpenRight => freq[far_door] += 1.0,
        }
        diffs.push(info.root[far_door].q - info.root[0].q);
    }
    let n = o.searches as f64;
    freq.iter_mut().for_each(|f| *f /= n);
    let mean = diffs.iter().sum::<f64>() / n;
    let sd = (diffs.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    Ok((freq, mean, sd))
}

/// Exact expected `STEPS`-step discounted return from the uniform belief of the stationary
/// policy `table[min(|k|, K_TABLE)]` (mirrored for k < 0). Counts stay within `|k| <= STEPS`.
fn policy_value(tiger: &Tiger, table: &[[f64; 3]; K_TABLE + 1]) -> f64 {
    let g = tiger.discount();
    let acc = tiger.listen_accuracy();
    let m = STEPS as i64 + 1;
    let at = |k: i64| (k.clamp(-m, m) + m) as usize;
    let mut w = vec![0.0; (2 * m + 1) as usize];
    for _ in 0..STEPS {
        let mut next = vec![0.0; w.len()];
        for k in -m..=m {
            let pi = table[(k.unsigned_abs() as usize).min(K_TABLE)];
            // Probability that the tiger is behind the likely door, and of hearing it there.
            let p = p_left(tiger, k.abs());
            let hear_likely = acc * p + (1.0 - acc) * (1.0 - p);
            let (towards, away) = if k >= 0 {
                (k + 1, k - 1)
            } else {
                (k - 1, k + 1)
            };
            let listen = Tiger::LISTEN_REWARD
                + g * (hear_likely * w[at(towards)] + (1.0 - hear_likely) * w[at(away)]);
            let open = |p_tiger: f64| {
                p_tiger * Tiger::TIGER_REWARD
                    + (1.0 - p_tiger) * Tiger::TREASURE_REWARD
                    + g * w[at(0)]
            };
            next[at(k)] = pi[0] * listen + pi[1] * open(p) + pi[2] * open(1.0 - p);
        }
        w = next;
    }
    w[at(0)]
}

fn main() -> ExitCode {
    let o = match parse() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("tiger_search: {e}");
            return ExitCode::from(2);
        }
    };
    let tiger = Tiger::new();
    let mut table = [[0.0; 3]; K_TABLE + 1];
    println!(
        "POMCP, {} queries, c = {}, depth {}, leaf {}, final action by {}; {} searches per count",
        o.sims,
        o.c,
        o.depth,
        o.leaf,
        if o.most_visited { "visits" } else { "Q" },
        o.searches
    );
    for (k, row) in table.iter_mut().enumerate() {
        let (freq, mean, sd) = match search_table(&tiger, &o, k) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("tiger_search: {e}");
                return ExitCode::from(2);
            }
        };
        *row = freq;
        println!(
            "|k| = {k} (P = {:.4}): listen {:.3}, open tiger door {:.3}, open far door {:.3}; \
             Q(far) - Q(listen) = {mean:.2} (sd {sd:.2})",
            p_left(&tiger, k as i64),
            freq[0],
            freq[1],
            freq[2]
        );
    }
    let mut optimal = [[1.0, 0.0, 0.0]; K_TABLE + 1];
    for row in optimal.iter_mut().skip(2) {
        *row = [0.0, 0.0, 1.0];
    }
    println!(
        "exact expected {STEPS}-step return of this policy: {:.3} (optimal policy: {:.3})",
        policy_value(&tiger, &table),
        policy_value(&tiger, &optimal)
    );
    ExitCode::SUCCESS
}
