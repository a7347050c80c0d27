//! The merge POMDP over the ego and `K` main-lane vehicles of a stream
//! ([`traffic::stream::StreamScene`]), each with its own latent driver: the paper's model
//! ([`MergePomdp`]) with the one trailing car replaced by every vehicle of the scene. The
//! reward's distance term is the ego's distance to the nearest vehicle in conflict (a
//! C-IDM driver: one who reacts to the ego; a constant-speed vehicle, the paper's lead car,
//! is not, as in the paper's reward); an observation is every vehicle's position and speed
//! with the model's noise on those of the C-IDM drivers, whose likelihoods multiply.
//!
//! For the paper's scene, `[T: C-IDM, L: constant speed]`, every step, reward, observation
//! and likelihood is the paper's model's bit for bit, and so is a search over it from the
//! same seed (tested): the k-vehicle planner is the three-car one where they coincide.

use crate::driver::Nominal;
use crate::model::MergePomdp;
use pomdp::{ObservationModel, Pomdp, Step};
use rand::{Rng, RngExt};
use traffic::cidm::Cidm;
use traffic::stream::{MainDriver, MainVehicle, StreamScene};

/// The stream's POMDP: the paper's planner model for the road, dynamics, reward weights,
/// noise and actions, over scenes of up to `K` main-lane vehicles.
#[derive(Clone, Debug)]
pub struct StreamPomdp<const K: usize> {
    /// The paper's model whose settings this one uses.
    pub base: MergePomdp,
    /// Penalty of a collision, which then ends the episode; 0 (the paper's model, which has
    /// no collision term): none, and a collision ends nothing.
    pub collision_penalty: f64,
    /// The ramp is a lane of its own up to the merge point (AutonomousMerging.jl's road):
    /// the reward's distance counts from the merge point on, along the lane. `false` (the
    /// paper's): the Euclidean distance on the converging merge lane, from the start.
    pub ramp_is_a_lane: bool,
}

impl<const K: usize> StreamPomdp<K> {
    /// The stream model of the paper's planner model `base`, without a collision term.
    pub fn new(base: MergePomdp) -> Self {
        StreamPomdp {
            base,
            collision_penalty: 0.0,
            ramp_is_a_lane: false,
        }
    }

    /// The ego is in the main lane (past the merge point) less than a vehicle length from
    /// a main-lane vehicle, centre to centre (the stream world's collision).
    #[inline]
    pub fn collided(&self, s: &StreamScene<K>) -> bool {
        s.ego_collides(self.base.scene_model.length)
    }

    /// The reward of a state: the paper's, with the distance to the nearest vehicle in
    /// conflict.
    #[inline]
    pub fn state_reward(&self, s: &StreamScene<K>) -> f64 {
        let b = &self.base;
        let e = s.ego;
        let mut dist = f64::INFINITY;
        for v in s.vehicles() {
            if matches!(v.driver, MainDriver::ConstantSpeed) {
                continue;
            }
            if self.ramp_is_a_lane {
                if e.s >= 0.0 {
                    dist = dist.min((e.s - v.lon.s).abs());
                }
                continue;
            }
            // The paper's model's shortcut: the path coordinates alone prove the distance
            // above d_safety (the reward then is as with the distance computed).
            let far = e.s >= -b.scene_model.road.merge_length()
                && (e.s - v.lon.s).abs() > b.reward.d_safety + b.arc_x_offset();
            if !far {
                dist = dist.min(b.scene_model.road.merge_main_distance(e.s, v.lon.s));
            }
        }
        let r = b.reward.reward(e.v, e.a, dist, b.v_ref);
        if self.collision_penalty > 0.0 && self.collided(s) {
            r - self.collision_penalty
        } else {
            r
        }
    }

    /// The planner's episode is over: the ego `end_past_merge` past the merge point.
    #[inline]
    pub fn done(&self, s: &StreamScene<K>) -> bool {
        s.ego.s >= self.base.end_past_merge
    }

    /// A generated observation of `s`: each C-IDM driver's position and speed with the
    /// model's noise (drawn in lane order, rear first, position then speed), the rest exact.
    pub fn observe<R: Rng + ?Sized>(&self, s: &StreamScene<K>, rng: &mut R) -> StreamScene<K> {
        let noise = self.base.obs_noise;
        s.map_vehicles(|v| {
            if matches!(v.driver, MainDriver::Cidm(_)) {
                v.lon.s = MergePomdp::<Nominal>::noisy(v.lon.s, noise.position_std, rng);
                v.lon.v = MergePomdp::<Nominal>::noisy(v.lon.v, noise.speed_std, rng);
            }
        })
    }

    /// The scene the planner plans over from the observed `obs`: its `K` vehicles nearest
    /// to the ego's projection, in the lane order of their observed positions (ties by id).
    /// `c(vehicle)` gives each one's cooperation (a draw from its estimator, say): `Some(c)`
    /// makes it a C-IDM driver with the model's nominal IDM, `None` keeps the driver it has
    /// in `obs` (a constant-speed lead car).
    pub fn root<const N: usize>(
        &self,
        obs: &StreamScene<N>,
        mut c: impl FnMut(&MainVehicle) -> Option<f64>,
    ) -> StreamScene<K> {
        let idm = self.base.scene_model.trailing_idm;
        let sorted = obs.sorted();
        let vs = sorted.vehicles();
        let n = vs.len();
        let k = K.min(n);
        // The k nearest form a contiguous run of the lane around the ego's projection.
        let e = obs.ego.s;
        let mut lo = vs.partition_point(|v| v.lon.s < e);
        let mut hi = lo;
        while hi - lo < k {
            let take_low = match (lo > 0, hi < n) {
                (true, true) => (e - vs[lo - 1].lon.s) <= (vs[hi].lon.s - e),
                (low, _) => low,
            };
            if take_low {
                lo -= 1;
            } else {
                hi += 1;
            }
        }
        StreamScene::unordered(obs.ego, &vs[lo..hi]).map_vehicles(|v| {
            if let Some(c) = c(v) {
                v.driver = MainDriver::Cidm(Cidm { idm, c });
            }
        })
    }
}

impl<const K: usize> Pomdp for StreamPomdp<K> {
    type State = StreamScene<K>;
    type Action = f64;
    type Obs = StreamScene<K>;

    fn discount(&self) -> f64 {
        self.base.reward.discount
    }

    /// The paper's initial scene as a stream: T with `c ~ U(0, 1)`, L at constant speed.
    fn initial_state<R: Rng + ?Sized>(&self, rng: &mut R) -> StreamScene<K> {
        let sc = self.base.initial_scene;
        let t = MainVehicle {
            lon: sc.trailing,
            driver: MainDriver::Cidm(Cidm {
                idm: self.base.scene_model.trailing_idm,
                c: rng.random::<f64>(),
            }),
            id: 0,
        };
        let l = MainVehicle {
            lon: sc.lead,
            driver: MainDriver::ConstantSpeed,
            id: 1,
        };
        StreamScene::new(sc.ego, &[t, l][..K.min(2)]).expect("T behind L")
    }

    #[inline]
    fn step<R: Rng + ?Sized>(
        &self,
        s: &StreamScene<K>,
        a: &f64,
        rng: &mut R,
    ) -> Step<StreamScene<K>, StreamScene<K>> {
        let step = self.step_observing(s, a, true, rng);
        Step {
            state: step.state,
            obs: step.obs.expect("observed"),
            reward: step.reward,
        }
    }

    #[inline]
    fn step_observing<R: Rng + ?Sized>(
        &self,
        s: &StreamScene<K>,
        a: &f64,
        observe: bool,
        rng: &mut R,
    ) -> Step<StreamScene<K>, Option<StreamScene<K>>> {
        let next = s.step(&self.base.scene_model, *a, self.base.dt);
        let reward = self.state_reward(&next);
        let obs = observe.then(|| self.observe(&next, rng));
        Step {
            state: next,
            obs,
            reward,
        }
    }

    #[inline]
    fn is_terminal(&self, s: &StreamScene<K>) -> bool {
        self.done(s) || (self.collision_penalty > 0.0 && self.collided(s))
    }

    fn actions(&self) -> &[f64] {
        self.base.actions()
    }

    fn sample_action<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        self.base.sample_action(rng)
    }
}

impl<const K: usize> ObservationModel for StreamPomdp<K> {
    /// The product of the C-IDM drivers' likelihoods.
    #[inline]
    fn obs_likelihood(
        &self,
        _s: &StreamScene<K>,
        _a: &f64,
        sp: &StreamScene<K>,
        o: &StreamScene<K>,
    ) -> f64 {
        let mut l = 1.0;
        for (v, seen) in sp.vehicles().iter().zip(o.vehicles()) {
            if matches!(v.driver, MainDriver::Cidm(_)) {
                l *= self.base.vehicle_likelihood(&v.lon, seen.lon.s, seen.lon.v);
            }
        }
        l
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::AgentConfig;
    use crate::model::{MergeObs, MergeState};
    use pomdp::solvers::{Pomcpow, PomcpowConfig};
    use pomdp::{Belief, Planner};
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;
    use traffic::scene::Scene;
    use traffic::vehicle::Lon;

    fn models() -> (MergePomdp, StreamPomdp<2>) {
        let m = MergePomdp::for_planner(&AgentConfig::default()).unwrap();
        (m.clone(), StreamPomdp::new(m))
    }

    fn stream_of(m: &MergePomdp, s: &MergeState) -> StreamScene<2> {
        let t = MainVehicle {
            lon: s.scene.trailing,
            driver: MainDriver::Cidm(Cidm {
                idm: m.scene_model.trailing_idm,
                c: s.c,
            }),
            id: 0,
        };
        let l = MainVehicle {
            lon: s.scene.lead,
            driver: MainDriver::ConstantSpeed,
            id: 1,
        };
        StreamScene::new(s.scene.ego, &[t, l]).unwrap()
    }

    fn obs_of(o: &StreamScene<2>) -> MergeObs {
        let v = o.vehicles();
        MergeObs::exact(&Scene {
            ego: o.ego,
            trailing: v[0].lon,
            lead: v[1].lon,
        })
    }

    fn random_state(m: &MergePomdp, rng: &mut Xoshiro256PlusPlus) -> MergeState {
        let lon = |rng: &mut Xoshiro256PlusPlus, lo: f64, hi: f64| Lon {
            s: rng.random_range(lo..hi),
            v: rng.random_range(0.0..35.0),
            a: rng.random_range(-3.0..2.0),
        };
        let t = lon(rng, -250.0, 0.0);
        let mut l = lon(rng, -200.0, 60.0);
        l.s = l.s.max(t.s + 1.0);
        MergeState {
            scene: Scene {
                ego: lon(rng, -200.0, 80.0),
                trailing: t,
                lead: l,
            },
            c: rng.random_range(0.0..=1.0),
            driver: m.nominal_driver(),
            beside: false,
        }
    }

    #[test]
    fn for_the_papers_scene_every_step_is_the_papers_model() {
        let (m, st) = models();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        for _ in 0..3000 {
            let s = random_state(&m, &mut rng);
            let ss = stream_of(&m, &s);
            let a = m.actions()[rng.random_range(0..m.actions().len())];
            let seed = rng.random::<u64>();
            let (mut r1, mut r2) = (
                Xoshiro256PlusPlus::seed_from_u64(seed),
                Xoshiro256PlusPlus::seed_from_u64(seed),
            );
            let p = m.step(&s, &a, &mut r1);
            let q = st.step(&ss, &a, &mut r2);
            let v = q.state.vehicles();
            assert_eq!(
                (
                    p.state.scene.ego,
                    p.state.scene.trailing,
                    p.state.scene.lead
                ),
                (q.state.ego, v[0].lon, v[1].lon)
            );
            assert_eq!(p.reward.to_bits(), q.reward.to_bits(), "{s:?}");
            assert_eq!(p.obs, obs_of(&q.obs));
            assert_eq!(m.is_terminal(&p.state), st.is_terminal(&q.state));
            let l1 = m.obs_likelihood(&s, &a, &p.state, &p.obs);
            let l2 = st.obs_likelihood(&ss, &a, &q.state, &q.obs);
            assert_eq!(l1.to_bits(), l2.to_bits());
        }
    }

    /// The root belief of a test search: the scene fixed, T's c uniform.
    struct Uniform<F>(F);
    impl<S, F: Fn(f64) -> S> Belief<S> for Uniform<F> {
        fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> S {
            (self.0)(rng.random::<f64>())
        }
    }

    #[test]
    fn for_the_papers_scene_a_search_is_the_papers_search() {
        let (m, st) = models();
        let mut cfg = PomcpowConfig::default();
        cfg.search.max_queries = Some(400);
        cfg.search.max_time = None;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
        for _ in 0..20 {
            let s0 = random_state(&m, &mut rng);
            let paper = Uniform(|c| MergeState { c, ..s0 });
            let stream = Uniform(|c| stream_of(&m, &MergeState { c, ..s0 }));
            let seed = rng.random::<u64>();
            let mut p1: Pomcpow<MergePomdp> = Pomcpow::new(&m, cfg.clone()).unwrap();
            let mut p2: Pomcpow<StreamPomdp<2>> = Pomcpow::new(&st, cfg.clone()).unwrap();
            let (a1, i1) = p1.plan(&m, &paper, &mut Xoshiro256PlusPlus::seed_from_u64(seed));
            let (a2, i2) = p2.plan(&st, &stream, &mut Xoshiro256PlusPlus::seed_from_u64(seed));
            assert_eq!(a1.to_bits(), a2.to_bits());
            assert_eq!(
                (i1.iterations, i1.tree_steps),
                (i2.iterations, i2.tree_steps)
            );
            assert_eq!(
                (i1.obs_nodes, i1.action_nodes),
                (i2.obs_nodes, i2.action_nodes)
            );
            let q = |i: &pomdp::solvers::PlanInfo<f64>| {
                i.root
                    .iter()
                    .map(|r| (r.n, r.q.to_bits()))
                    .collect::<Vec<_>>()
            };
            assert_eq!(q(&i1), q(&i2));
        }
    }

    #[test]
    fn the_root_takes_the_k_vehicles_nearest_to_the_ego() {
        let (_, st) = models();
        let st4: StreamPomdp<4> = StreamPomdp::new(st.base.clone());
        let car = |id: u32, s: f64| MainVehicle {
            lon: Lon { s, v: 20.0, a: 0.0 },
            driver: MainDriver::ConstantSpeed,
            id,
        };
        let ego = Lon {
            s: -100.0,
            v: 20.0,
            a: 0.0,
        };
        let cars: Vec<MainVehicle> = [-300.0, -180.0, -130.0, -95.0, -60.0, 20.0]
            .iter()
            .enumerate()
            .map(|(i, &s)| car(i as u32, s))
            .collect();
        let obs = StreamScene::<8>::new(ego, &cars).unwrap();
        let root = st4.root(&obs, |v| Some(v.id as f64 / 10.0));
        let ids: Vec<u32> = root.vehicles().iter().map(|v| v.id).collect();
        assert_eq!(ids, vec![1, 2, 3, 4]);
        let MainDriver::Cidm(d) = root.vehicles()[2].driver else {
            panic!("a C-IDM driver")
        };
        assert_eq!(d.c, 0.3);
        // None keeps the observed driver; fewer vehicles than K gives them all.
        let few = StreamScene::<8>::new(ego, &cars[4..]).unwrap();
        let r = st4.root(&few, |_| None);
        assert_eq!(r.len(), 2);
        assert!(matches!(r.vehicles()[0].driver, MainDriver::ConstantSpeed));
    }
}
