//! The agent of a strategy (`learned` by default) on observations supplied from outside:
//! the planner in someone else's simulator. Seeded like a trial's agent (the `strategy`
//! stream of [`traffic::rng::TrialStreams`]), so that fed the observations of trial
//! `seed` it commands what `mergeplan run --seed SEED` commanded.

use merge_planner::strategy::Agent;
use merge_planner::strategy_name::StrategyName;
use mergeplan::config::Config;
use rand_xoshiro::Xoshiro256PlusPlus;
use traffic::rng::TrialStreams;

/// What the agent decided on one observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanStep {
    /// The jerk, m/s^3 (NaN when the agent commands an acceleration instead).
    pub jerk: f64,
    /// The commanded acceleration, m/s^2, when the agent commands one (`sidm`; every
    /// strategy once the planner's own episode is over); NaN otherwise.
    pub accel: f64,
    /// The posterior mean of c after this observation (NaN without an estimator).
    pub c_mean: f64,
    /// Its 5 % quantile.
    pub c_q05: f64,
    /// Its 95 % quantile.
    pub c_q95: f64,
    /// Wall time of the call's planning, ms.
    pub plan_ms: f64,
    /// Tree queries run.
    pub iterations: u64,
    /// The command came from the planner (not once the planner's episode is over).
    pub planned: bool,
}

/// An agent and its random stream.
pub struct PlannerCore {
    agent: Agent,
    rng: Xoshiro256PlusPlus,
}

impl PlannerCore {
    /// The agent of `strategy` (as the command spells it) for a trial of seed `seed`;
    /// `c_true` is read only by `oracle`.
    pub fn new(cfg: &Config, strategy: &str, seed: u64, c_true: f64) -> Result<Self, String> {
        let strategy: StrategyName = strategy.parse().map_err(|e| format!("{e}"))?;
        if strategy == StrategyName::OracleFull {
            return Err(
                "strategy oracle_full needs the world's driver parameters; use it in a trial"
                    .into(),
            );
        }
        cfg.validate().map_err(|e| e.to_string())?;
        let agent = Agent::new(&cfg.agent(), strategy, c_true).map_err(|e| e.to_string())?;
        Ok(PlannerCore {
            agent,
            rng: TrialStreams::new(seed).strategy,
        })
    }

    /// Updates on `obs` (ego s, v, a; trailing s, v; lead s, v, as the environment's
    /// observation) and decides the command for the coming planner step.
    pub fn act(&mut self, obs: [f64; 7]) -> PlanStep {
        let o = crate::env::obs_from_vector(obs);
        let d = self.agent.act(&o, &mut self.rng);
        let e = d.estimate;
        PlanStep {
            jerk: d.jerk,
            accel: match d.command {
                traffic::sim::EgoCommand::Accel(a) => a,
                traffic::sim::EgoCommand::Jerk(_) => f64::NAN,
            },
            c_mean: e.map_or(f64::NAN, |e| e.mean),
            c_q05: e.map_or(f64::NAN, |e| e.q05),
            c_q95: e.map_or(f64::NAN, |e| e.q95),
            plan_ms: d.plan_ms,
            iterations: d.iterations,
            planned: d.planned,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mergeplan::record::TrialSpec;
    use traffic::world::World;

    #[test]
    fn fed_a_trials_observations_it_commands_what_the_trial_commanded() {
        let mut cfg = Config::default();
        cfg.planner.search.max_queries = Some(40);
        let spec = TrialSpec {
            strategy: StrategyName::Learned,
            c_true: 0.0,
            trial_id: 0,
            seed: 4,
        };
        let rows = mergeplan::trial::run_trial(&cfg, &spec, true)
            .unwrap()
            .trace
            .unwrap();
        let mut world = World::new(&cfg.traffic(), 0.0, 4).unwrap();
        let mut planner = PlannerCore::new(&cfg, "learned", 4, 0.0).unwrap();
        for (i, row) in rows.iter().enumerate() {
            let o = merge_planner::model::MergeObs::from(world.observation());
            let p = planner.act(crate::env::obs_vector(&o));
            assert_eq!(p.jerk.to_bits(), row.jerk.to_bits(), "step {i}");
            assert_eq!(p.c_mean.to_bits(), row.c_mean.to_bits(), "step {i}");
            assert_eq!(p.accel.to_bits(), row.accel_cmd.to_bits(), "step {i}");
            world.step_planner(if p.jerk.is_nan() {
                traffic::sim::EgoCommand::Accel(p.accel)
            } else {
                traffic::sim::EgoCommand::Jerk(p.jerk)
            });
        }
    }
}
