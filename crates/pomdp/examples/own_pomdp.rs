//! Defining one's own POMDP: a machine that wears out and a wear sensor that is often wrong.
//!
//! The same program, line for line, is the doc-test of "Defining a POMDP" in the crate
//! documentation (`src/lib.rs`), so `cargo test -p pomdp` compiles and runs it.
//!
//! ```sh
//! cargo run -p pomdp --example own_pomdp
//! ```
//!
//! The problem: the machine is `Ok` or `Worn` (hidden). `Produce` earns +10 on an `Ok`
//! machine, which then wears out with probability 0.2, and costs -40 on a `Worn` one (scrap),
//! which stays worn. `Repair` costs -5 and leaves the machine `Ok`. After every step a sensor
//! reads the machine as it is now: it raises an alarm with probability 0.7 if it is worn and
//! 0.1 if it is fine. The machine starts worn with probability 0.5; discount 0.9.
//!
//! Two facts follow by hand, and the program checks them on both planners:
//!
//! - Repair whenever P(worn) = p > 0.3. Producing earns 10 - 50 p in expectation now,
//!   repairing -5; the first is smaller for p > 0.3. Afterwards, repairing leaves the
//!   machine known to be fine (belief "Ok"), and no belief is worth more than that: from
//!   "Worn" the best move is to repair (producing costs -40 and learns nothing), worth
//!   -5 + 0.9 V(Ok) <= V(Ok), and the value function is convex in the belief, so
//!   V(b) <= max(V(Ok), V(Worn)) = V(Ok) for every b. So repairing wins now and loses
//!   nothing later. At the start (p = 0.5) producing earns -15 against -5.
//! - Produce when the machine is known to be fine (p = 0). If repairing were best there,
//!   V(Ok) = -5 + 0.9 V(Ok), so V(Ok) = -50; but producing and repairing in turn earns
//!   (10 - 0.9 * 5) / (1 - 0.81) > 0 from there.
//!
//! Between the two (0 < p <= 0.3) the answer needs the whole value function, so the program
//! only prints what the planners do there (value iteration on a belief grid: repairing is
//! best from p = 0.14 on; without an alarm the belief goes 0.077, 0.106, ... towards 0.125,
//! where producing is better by 4.1 at first and by less than 1 in the limit).

// Only the rand that pomdp re-exports, so that the generator's traits are the ones the
// model's traits name, whatever rand version the caller's own dependencies pull in.
use pomdp::rand::rngs::Xoshiro256PlusPlus;
use pomdp::rand::{Rng, RngExt, SeedableRng};
use pomdp::solvers::{Pomcp, PomcpConfig, Pomcpow, PomcpowConfig, SearchConfig};
use pomdp::{
    BootstrapFilter, FilterConfig, ObservationModel, PlanInfo, Planner, Pomdp, Step, Updater,
};

/// The hidden state.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Machine {
    Ok,
    Worn,
}

/// The two actions.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Act {
    Produce,
    Repair,
}

/// P(Ok -> Worn) in one production run.
const P_WEAR: f64 = 0.2;

/// P(alarm | the machine, as the step leaves it).
fn p_alarm(m: Machine) -> f64 {
    match m {
        Machine::Ok => 0.1,
        Machine::Worn => 0.7,
    }
}

struct Maintenance;

impl Pomdp for Maintenance {
    type State = Machine;
    type Action = Act;
    /// The sensor's alarm.
    type Obs = bool;

    fn discount(&self) -> f64 {
        0.9
    }

    fn initial_state<R: Rng + ?Sized>(&self, rng: &mut R) -> Machine {
        // `random_bool` is on `RngExt`: in rand 0.10 `Rng` is the generator itself.
        if rng.random_bool(0.5) {
            Machine::Worn
        } else {
            Machine::Ok
        }
    }

    fn step<R: Rng + ?Sized>(&self, s: &Machine, a: &Act, rng: &mut R) -> Step<Machine, bool> {
        let (state, reward) = match (a, s) {
            (Act::Repair, _) => (Machine::Ok, -5.0),
            (Act::Produce, Machine::Worn) => (Machine::Worn, -40.0),
            (Act::Produce, Machine::Ok) if rng.random_bool(P_WEAR) => (Machine::Worn, 10.0),
            (Act::Produce, Machine::Ok) => (Machine::Ok, 10.0),
        };
        let obs = rng.random_bool(p_alarm(state));
        Step { state, obs, reward }
    }

    fn actions(&self) -> &[Act] {
        &[Act::Produce, Act::Repair]
    }
}

// The filter weighs particles by this, and POMCPOW its state buckets.
impl ObservationModel for Maintenance {
    fn obs_likelihood(&self, _s: &Machine, _a: &Act, sp: &Machine, alarm: &bool) -> f64 {
        if *alarm {
            p_alarm(*sp)
        } else {
            1.0 - p_alarm(*sp)
        }
    }
}

/// The exact Bayes filter of this two-state problem, to check the particle filter against:
/// P(worn) after taking `a` and then hearing `alarm`.
fn exact_update(p_worn: f64, a: Act, alarm: bool) -> f64 {
    let prior = match a {
        Act::Repair => 0.0,
        Act::Produce => p_worn + (1.0 - p_worn) * P_WEAR,
    };
    let like = |m| Maintenance.obs_likelihood(&m, &a, &m, &alarm);
    let worn = prior * like(Machine::Worn);
    worn / (worn + (1.0 - prior) * like(Machine::Ok))
}

/// The root's value estimates, for printing.
fn root_q(info: &PlanInfo<Act>) -> String {
    let q: Vec<String> = info
        .root
        .iter()
        .map(|a| format!("Q({:?}) = {:.1}", a.action, a.q))
        .collect();
    q.join(", ")
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = Maintenance;
    // The UCB constant should be of the size of the spread of returns: a random rollout that
    // scraps a few times costs -100 or more. With 50, an action whose first rollout went that
    // badly was never tried again in some runs.
    let search = SearchConfig {
        exploration: 100.0,
        max_depth: Some(10),
        max_queries: Some(4000),
        ..SearchConfig::default()
    };
    let mut pomcpow = Pomcpow::new(
        &model,
        PomcpowConfig {
            search: search.clone(),
            ..PomcpowConfig::default()
        },
    )?;
    // The alarm is a bool, so POMCP (one tree node per distinct observation) applies too.
    let mut pomcp = Pomcp::new(
        &model,
        PomcpConfig {
            search,
            ..PomcpConfig::default()
        },
    )?;
    let mut filter = BootstrapFilter::new(FilterConfig {
        n_particles: 2000,
        ..FilterConfig::default()
    })?;

    // Separate generators for the world and for the agent (filter and planners), so that
    // changing a planner setting does not change what the world does.
    let mut world = Xoshiro256PlusPlus::seed_from_u64(1);
    let mut agent = Xoshiro256PlusPlus::seed_from_u64(2);
    let mut state = model.initial_state(&mut world);
    let mut belief = filter.initial_belief(&model, &mut agent);
    let mut p_worn = 0.5;
    let mut total = 0.0;

    for t in 0..8 {
        let (action, info) = pomcpow.plan(&model, &belief, &mut agent);
        let (pomcp_action, pomcp_info) = pomcp.plan(&model, &belief, &mut agent);
        println!("t={t} machine {state:?}, P(worn) = {p_worn:.3}:");
        println!("  POMCPOW {action:?} ({})", root_q(&info));
        println!("  POMCP {pomcp_action:?} ({})", root_q(&pomcp_info));
        // The two facts worked out by hand above.
        if p_worn > 0.3 {
            assert_eq!((action, pomcp_action), (Act::Repair, Act::Repair));
        }
        if p_worn == 0.0 {
            assert_eq!((action, pomcp_action), (Act::Produce, Act::Produce));
        }

        let step = model.step(&state, &action, &mut world);
        total += model.discount().powi(t) * step.reward;
        filter.update(&model, &mut belief, &action, &step.obs, &mut agent);
        state = step.state;
        p_worn = exact_update(p_worn, action, step.obs);
        // 2000 particles: a standard error of at most 0.011 in P(worn).
        let estimate = belief.mean(|m| f64::from(*m == Machine::Worn));
        assert!((estimate - p_worn).abs() < 0.05, "{estimate} vs {p_worn}");
    }
    println!("discounted return {total:.1}");
    Ok(())
}
