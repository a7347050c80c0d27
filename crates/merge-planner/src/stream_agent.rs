//! The ego's strategies in a stream: POMCPOW over the `K` main-lane vehicles nearest to the
//! ego's projection ([`StreamPomdp`]), each vehicle's driver drawn, root state by root
//! state, from what the strategy knows of it:
//! - `learned`: its own grid filter ([`StreamBelief`]), the prior U(0, 1) for a vehicle not
//!   tracked (out of range, or past the merge point);
//! - `oracle`: the true driver (c and IDM parameters);
//! - `fixed(c)`: c for every driver, with the model's nominal IDM.
//!
//! The gap the ego takes is not chosen by a rule: it is whichever the search finds best.
//! Leaf values come from a rollout of the ego following the vehicle ahead of its projection
//! by its IDM ([`FollowAhead`]), the gap it is heading for.

use crate::model::MergePomdp;
use crate::stream_belief::StreamBelief;
use crate::stream_model::StreamPomdp;
use pomdp::solvers::{PlanInfo, PolicyRollout, Pomcpow, PomcpowConfig, SolverConfigError};
use pomdp::{Belief, Planner, Policy};
use rand::{Rng, RngExt};
use traffic::cidm::Cidm;
use traffic::idm::{IdmParams, Leader};
use traffic::stream::{MainDriver, StreamScene};

/// What the ego knows of the main-lane drivers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StreamStrategy {
    /// One filter per driver.
    Learned,
    /// Every driver as it is.
    Oracle,
    /// Every driver C-IDM with this c and the model's nominal IDM.
    Fixed(f64),
}

/// The rollout policy: the ego's jerk toward its IDM acceleration behind the nearest
/// vehicle ahead of its projection (free road without one), within its jerk limits; and,
/// before the merge point, stopping at it (a standing obstacle there) while the gap it
/// would enter is not clear: the vehicle behind its projection within a length plus the
/// IDM's standstill gap once it has driven on for a time headway, or the one ahead within
/// that now. A driver's rule of thumb, so that rollouts merge into
/// gaps that exist rather than through cars.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowAhead {
    /// The ego's IDM.
    pub idm: IdmParams,
}

impl<const K: usize> Policy<StreamPomdp<K>> for FollowAhead {
    #[inline]
    fn action<R: Rng + ?Sized>(
        &self,
        model: &StreamPomdp<K>,
        s: &StreamScene<K>,
        _rng: &mut R,
    ) -> f64 {
        let m = &model.base.scene_model;
        let e = s.ego;
        let vs = s.vehicles();
        let ahead = vs.iter().find(|v| v.lon.s > e.s);
        let behind = vs.iter().rev().find(|v| v.lon.s <= e.s);
        let leader = ahead.map(|v| Leader {
            gap: v.lon.s - e.s - m.length,
            v: v.lon.v,
        });
        let mut a = self.idm.accel(e.v, leader);
        if e.s < 0.0 {
            let clear_by = m.length + self.idm.s0;
            // The follower where it will be when the ego, at its time headway, is in.
            let t = self.idm.time_headway;
            let clear = behind.is_none_or(|b| e.s - (b.lon.s + b.lon.v * t) > clear_by)
                && ahead.is_none_or(|f| f.lon.s - e.s > clear_by);
            if !clear {
                let stop = Leader {
                    gap: -e.s - 0.5 * m.length,
                    v: 0.0,
                };
                a = a.min(self.idm.accel(e.v, Some(stop)));
            }
        }
        ((a - e.a) / model.base.dt).clamp(m.limits.jerk_min, m.limits.jerk_max)
    }
}

/// The root belief of one planning step.
struct Root<'a, const N: usize, const K: usize> {
    scene: StreamScene<K>,
    source: Source<'a, N, K>,
    idm: IdmParams,
}

enum Source<'a, const N: usize, const K: usize> {
    Filters(&'a StreamBelief<N>),
    /// The drivers of the root scene as they are.
    Known,
}

impl<const N: usize, const K: usize> Belief<StreamScene<K>> for Root<'_, N, K> {
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> StreamScene<K> {
        match &self.source {
            Source::Known => self.scene,
            Source::Filters(b) => self.scene.map_vehicles(|v| {
                let c = b.sample(v.id, rng).unwrap_or_else(|| rng.random::<f64>());
                v.driver = MainDriver::Cidm(Cidm { idm: self.idm, c });
            }),
        }
    }
}

/// The ego of a stream: its strategy, planner and (for `learned`) filters.
pub struct StreamAgent<const N: usize, const K: usize> {
    model: StreamPomdp<K>,
    filter_model: MergePomdp,
    planner: Pomcpow<StreamPomdp<K>, PolicyRollout<FollowAhead>>,
    belief: StreamBelief<N>,
    strategy: StreamStrategy,
}

impl<const N: usize, const K: usize> StreamAgent<N, K> {
    /// The agent of `strategy` planning in `model` (on the paper's planner model: road,
    /// reward, noise, actions; its `trailing_idm` is the nominal driver) with `search`, its filters
    /// from `belief` (a fresh [`StreamBelief`]) weighing observations in `filter_model`
    /// (the paper's filter model, [`MergePomdp::for_filter`]).
    pub fn new(
        model: StreamPomdp<K>,
        filter_model: MergePomdp,
        search: PomcpowConfig,
        belief: StreamBelief<N>,
        strategy: StreamStrategy,
    ) -> Result<Self, SolverConfigError> {
        let idm = model.base.scene_model.trailing_idm;
        let planner =
            Pomcpow::new(&model, search)?.with_estimator(PolicyRollout(FollowAhead { idm }));
        Ok(StreamAgent {
            model,
            filter_model,
            planner,
            belief,
            strategy,
        })
    }

    /// The filters (`learned`).
    pub fn belief(&self) -> &StreamBelief<N> {
        &self.belief
    }

    /// Ready for a new trial: the filters forget every vehicle; the planner's and the
    /// filters' buffers are kept.
    pub fn reset(&mut self) {
        self.belief.clear();
    }

    /// Updates on the observation `obs` and plans the jerk for the coming step (with the
    /// search's record; none once the planner's episode is over and the ego follows the car
    /// ahead); `truth` is the true scene, read only by `oracle`.
    pub fn act<R: Rng + ?Sized>(
        &mut self,
        obs: &StreamScene<N>,
        truth: &StreamScene<N>,
        rng: &mut R,
    ) -> (f64, Option<PlanInfo<f64>>) {
        let idm = self.model.base.scene_model.trailing_idm;
        // The observed vehicles, each with the driver the strategy gives it: learned's are
        // drawn per root state, the oracle's are the true ones.
        let c = match self.strategy {
            StreamStrategy::Learned => Some(0.5),
            StreamStrategy::Fixed(c) => Some(c),
            StreamStrategy::Oracle => None,
        };
        let mut scene = self.model.root(obs, |_| c);
        if self.strategy == StreamStrategy::Oracle {
            scene = scene.map_vehicles(|v| {
                if let Some(i) = truth.index_of(v.id) {
                    v.driver = truth.vehicles()[i].driver;
                }
            });
        }
        let source = if self.strategy == StreamStrategy::Learned {
            self.belief.update(&self.filter_model, obs);
            Source::Filters(&self.belief)
        } else {
            Source::Known
        };
        if self.model.done(&scene) {
            // The planner's episode is over: the ego follows the car ahead, as the paper's
            // agent does after its episode (its IDM behind its leader).
            let jerk = FollowAhead { idm }.action(&self.model, &scene, rng);
            return (jerk, None);
        }
        let root = Root { scene, source, idm };
        let (jerk, info) = self.planner.plan(&self.model, &root, rng);
        (jerk, Some(info))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::AgentConfig;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;
    use traffic::stream::MainVehicle;
    use traffic::vehicle::Lon;

    fn agent(strategy: StreamStrategy) -> StreamAgent<8, 2> {
        let cfg = AgentConfig::default();
        let mut search = PomcpowConfig::default();
        search.search.max_queries = Some(200);
        search.search.max_time = None;
        StreamAgent::new(
            StreamPomdp::new(MergePomdp::for_planner(&cfg).unwrap()),
            MergePomdp::for_filter(&cfg).unwrap(),
            search,
            StreamBelief::new(&cfg.filter, 100.0).unwrap(),
            strategy,
        )
        .unwrap()
    }

    #[test]
    fn the_learned_agent_tracks_the_drivers_it_sees_and_plans_a_listed_jerk() {
        let mut a = agent(StreamStrategy::Learned);
        let idm = IdmParams::default();
        let car = |id, s: f64, c| MainVehicle {
            lon: Lon { s, v: 25.0, a: 0.0 },
            driver: MainDriver::Cidm(Cidm { idm, c }),
            id,
        };
        let sc = StreamScene::<8>::new(
            Lon {
                s: -140.0,
                v: 20.0,
                a: 0.0,
            },
            &[
                car(0, -200.0, 1.0),
                car(1, -181.0, 0.0),
                car(2, -120.0, 1.0),
                car(3, 10.0, 1.0),
            ],
        )
        .unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let (jerk, info) = a.act(&sc, &sc, &mut rng);
        assert!(pomdp::Pomdp::actions(&a.model.base).contains(&jerk));
        assert_eq!(info.unwrap().iterations, 200);
        // In range and before the merge point: 0, 1, 2; car 3 is past it.
        let mut ids: Vec<u32> = a.belief().tracked().collect();
        ids.sort();
        assert_eq!(ids, vec![0, 1, 2]);
    }

    #[test]
    fn past_the_planners_episode_the_ego_follows_the_car_ahead() {
        let mut a = agent(StreamStrategy::Fixed(0.5));
        let end = a.model.base.end_past_merge;
        let lead = MainVehicle {
            lon: Lon {
                s: end + 30.0,
                v: 20.0,
                a: 0.0,
            },
            driver: MainDriver::ConstantSpeed,
            id: 0,
        };
        let sc = StreamScene::<8>::new(
            Lon {
                s: end + 1.0,
                v: 25.0,
                a: 0.0,
            },
            &[lead],
        )
        .unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let (jerk, info) = a.act(&sc, &sc, &mut rng);
        assert!(info.is_none());
        let m = &a.model;
        let expect = FollowAhead {
            idm: m.base.scene_model.trailing_idm,
        }
        .action(m, &a.model.root(&sc, |_| None), &mut rng);
        assert_eq!(jerk, expect);
        // Faster than the car ahead and closing: it brakes.
        assert!(jerk < 0.0);
    }
}
