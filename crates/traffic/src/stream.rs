//! The planner's point-mass model of a merge into a stream: the ego on the merge lane and
//! up to `N` main-lane vehicles, each with its own driver, in a fixed-capacity array (no
//! allocation, `Copy`), the main lane's order rear to front. The paper's scene
//! ([`crate::scene`]: T, and L at constant speed) is the stream of two vehicles
//! `[T: C-IDM, L: constant speed]`, and its step is [`SceneModel::step`] bit for bit.
//!
//! One step of length `dt` with jerk `j`: every main-lane vehicle's acceleration at the
//! start of the step, then point mass; the ego by the explicit-Euler jerk step. A vehicle's
//! real leader is the next vehicle of the lane ahead of it, or the ego once the ego has
//! merged (`s >= 0`) and is between them. A C-IDM driver also yields to the ego's
//! projection as [`Cidm::accel`] says, each with its own c; a driver ahead of the ego, or
//! past the merge point, never does (C-IDM's own rule). Vehicles keep their lane order:
//! one lane, no overtaking.

use crate::cidm::{Cidm, YieldDecision};
use crate::idm::Leader;
use crate::scene::SceneModel;
use crate::vehicle::{Lon, ego_jerk_step, point_mass_step};

/// How a main-lane vehicle drives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MainDriver {
    /// C-IDM with its own IDM parameters and cooperation level.
    Cidm(Cidm),
    /// Constant speed (the paper's lead car).
    ConstantSpeed,
}

/// A main-lane vehicle: its state, its driver and a name that stays with it (for a
/// per-vehicle estimate and for records).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MainVehicle {
    /// Longitudinal state, path coordinates (merge point at 0).
    pub lon: Lon,
    /// How it drives.
    pub driver: MainDriver,
    /// Its identifier, unique in a trial.
    pub id: u32,
}

const EMPTY: MainVehicle = MainVehicle {
    lon: Lon {
        s: 0.0,
        v: 0.0,
        a: 0.0,
    },
    driver: MainDriver::ConstantSpeed,
    id: u32::MAX,
};

/// The ego and up to `N` main-lane vehicles, rear first.
///
/// # Example
/// ```
/// use traffic::cidm::Cidm;
/// use traffic::config::ScenarioConfig;
/// use traffic::idm::IdmParams;
/// use traffic::scene::SceneModel;
/// use traffic::stream::{MainDriver, MainVehicle, StreamScene};
/// use traffic::vehicle::Lon;
/// let m = SceneModel::from_config(&ScenarioConfig::default()).unwrap();
/// let car = |id, s: f64, c: f64| MainVehicle {
///     lon: Lon { s, v: 25.0, a: 0.0 },
///     driver: MainDriver::Cidm(Cidm { idm: IdmParams::default(), c }),
///     id,
/// };
/// let ego = Lon { s: -140.0, v: 20.0, a: 0.0 };
/// // Three cars, the ego's projection between the first two.
/// let stream = |c0| {
///     StreamScene::<4>::new(ego, &[car(0, -181.25, c0), car(1, -121.85, 1.0), car(2, -60.0, 1.0)])
///         .unwrap()
/// };
/// let (yielding, not) = (stream(1.0), stream(0.0));
/// // The car behind the ego brakes for it if it cooperates; the cars ahead of it never do.
/// assert!(yielding.accel(0, m.length) < not.accel(0, m.length));
/// assert_eq!(yielding.accel(1, m.length), not.accel(1, m.length));
/// let next = yielding.step(&m, 0.6, 0.2);
/// assert_eq!((next.len(), next.ego.s), (3, -136.0));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamScene<const N: usize> {
    /// The merging ego (its `s` the projection on the main lane, its `a` the commanded
    /// acceleration).
    pub ego: Lon,
    main: [MainVehicle; N],
    len: usize,
}

/// Why a stream scene cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StreamError {
    /// More vehicles than the scene holds.
    #[error("{given} main-lane vehicles; this scene holds at most {capacity}")]
    Capacity {
        /// Vehicles given.
        given: usize,
        /// The scene's capacity.
        capacity: usize,
    },
    /// Vehicles not in lane order (rear first, each strictly ahead of the one before).
    #[error("main-lane vehicle {index} (s = {s}) is not ahead of the one before it (s = {before})")]
    Order {
        /// Its index.
        index: usize,
        /// Its position.
        s: f64,
        /// The position of the one before it.
        before: f64,
    },
}

impl<const N: usize> StreamScene<N> {
    /// The scene of `ego` and `main` (rear first, strictly increasing positions).
    pub fn new(ego: Lon, main: &[MainVehicle]) -> Result<Self, StreamError> {
        if main.len() > N {
            return Err(StreamError::Capacity {
                given: main.len(),
                capacity: N,
            });
        }
        for (i, w) in main.windows(2).enumerate() {
            if w[1].lon.s.partial_cmp(&w[0].lon.s) != Some(std::cmp::Ordering::Greater) {
                return Err(StreamError::Order {
                    index: i + 1,
                    s: w[1].lon.s,
                    before: w[0].lon.s,
                });
            }
        }
        Ok(Self::unordered(ego, main))
    }

    /// The scene of `ego` and `vehicles`, their order not checked: what a sensor reports (its
    /// noise may misorder two vehicles that overlap), or a run of a scene already in order.
    /// Panics beyond the capacity.
    pub fn unordered(ego: Lon, vehicles: &[MainVehicle]) -> Self {
        let mut out = StreamScene {
            ego,
            main: [EMPTY; N],
            len: vehicles.len(),
        };
        out.main[..vehicles.len()].copy_from_slice(vehicles);
        out
    }

    /// The main-lane vehicles, rear first.
    #[inline]
    pub fn vehicles(&self) -> &[MainVehicle] {
        &self.main[..self.len]
    }

    /// How many main-lane vehicles there are.
    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }

    /// No main-lane vehicle.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The real leader of vehicle `i` on the main lane: the next vehicle ahead, or the ego
    /// when it has merged and is nearer (as [`SceneModel::trailing_leader`] for T).
    #[inline(always)]
    pub fn leader(&self, i: usize, length: f64) -> Option<Leader> {
        let me = self.main[i].lon.s;
        self.leader_state(i).map(|(b, _)| Leader {
            gap: b.s - me - length,
            v: b.v,
        })
    }

    /// The state of vehicle `i`'s real leader and whether it is the ego.
    #[inline(always)]
    fn leader_state(&self, i: usize) -> Option<(Lon, bool)> {
        let me = self.main[i].lon.s;
        let mut best: Option<(Lon, bool)> = None;
        if i + 1 < self.len && self.main[i + 1].lon.s > me {
            best = Some((self.main[i + 1].lon, false));
        }
        let e = self.ego;
        if e.s >= 0.0 && e.s > me && best.is_none_or(|(b, _)| e.s < b.s) {
            best = Some((e, true));
        }
        best
    }

    /// Vehicle `i` reacts to the ego: its real leader is the ego (merged ahead of it), or it
    /// yields to the ego's projection (C-IDM's decision).
    pub fn reacts_to_ego(&self, i: usize) -> bool {
        self.leader_state(i).is_some_and(|(_, ego)| ego)
            || self.decision(i).is_some_and(|d| d.yields())
    }

    /// The acceleration of vehicle `i` at the start of a step.
    #[inline(always)]
    pub fn accel(&self, i: usize, length: f64) -> f64 {
        self.accel_as(i, self.main[i].driver, length)
    }

    /// The acceleration vehicle `i` would have with `driver`, the scene otherwise as it is:
    /// what a filter weighs for each candidate driver of one vehicle.
    #[inline(always)]
    pub fn accel_as(&self, i: usize, driver: MainDriver, length: f64) -> f64 {
        let v = &self.main[i];
        match driver {
            MainDriver::ConstantSpeed => 0.0,
            MainDriver::Cidm(d) => d.accel(
                self.ego.path_state(),
                v.lon.path_state(),
                self.leader(i, length),
                length,
            ),
        }
    }

    /// The scene with `f` applied to each main-lane vehicle (a noisy observation of it, for
    /// example). The lane order is not checked again: an observation may misorder two
    /// vehicles that overlap, and [`StreamScene::new`] refuses what a step needs.
    pub fn map_vehicles(&self, mut f: impl FnMut(&mut MainVehicle)) -> Self {
        let mut out = *self;
        for v in &mut out.main[..self.len] {
            f(v);
        }
        out
    }

    /// The scene with only the vehicles `keep` accepts, in their order.
    pub fn retain(&self, mut keep: impl FnMut(&MainVehicle) -> bool) -> Self {
        let mut out = *self;
        out.len = 0;
        for v in self.vehicles() {
            if keep(v) {
                out.main[out.len] = *v;
                out.len += 1;
            }
        }
        out
    }

    /// The scene with its vehicles in the order of their positions, ties by id: the lane
    /// order an observation implies.
    pub fn sorted(&self) -> Self {
        let mut out = *self;
        // Unstable (no buffer to allocate), ties broken by id so the order is determined.
        out.main[..self.len]
            .sort_unstable_by(|a, b| a.lon.s.total_cmp(&b.lon.s).then(a.id.cmp(&b.id)));
        out
    }

    /// The ego is in the main lane (past the merge point) less than `length` from a
    /// main-lane vehicle, centre to centre: a collision where the ramp is a lane of its own
    /// up to the merge point.
    #[inline]
    pub fn ego_collides(&self, length: f64) -> bool {
        let e = self.ego.s;
        e >= 0.0 && self.vehicles().iter().any(|v| (e - v.lon.s).abs() < length)
    }

    /// The index of the vehicle named `id`, if it is in the scene.
    #[inline]
    pub fn index_of(&self, id: u32) -> Option<usize> {
        self.vehicles().iter().position(|v| v.id == id)
    }

    /// The C-IDM decision of vehicle `i` about the ego (`None` for a constant-speed driver).
    pub fn decision(&self, i: usize) -> Option<YieldDecision> {
        match self.main[i].driver {
            MainDriver::ConstantSpeed => None,
            MainDriver::Cidm(d) => {
                Some(d.decide(self.ego.path_state(), self.main[i].lon.path_state()))
            }
        }
    }

    /// One step of the point-mass model with jerk `jerk` over `dt`, in `model`'s road,
    /// vehicle length and ego limits (its `trailing_idm` is unused: each vehicle has its
    /// own).
    #[inline]
    pub fn step(&self, model: &SceneModel, jerk: f64, dt: f64) -> Self {
        let mut next = *self;
        for i in 0..self.len {
            let a = self.accel(i, model.length);
            next.main[i].lon = point_mass_step(self.main[i].lon, a, dt);
        }
        next.ego = ego_jerk_step(self.ego, jerk, dt, &model.limits);
        next
    }

    /// The vehicle nearest to the ego's projection on the main lane (by centre distance
    /// along the lane), if any: the reference of the gap the ego takes.
    pub fn nearest_to_ego(&self) -> Option<usize> {
        let e = self.ego.s;
        (0..self.len).min_by(|&a, &b| {
            let (da, db) = (
                (self.main[a].lon.s - e).abs(),
                (self.main[b].lon.s - e).abs(),
            );
            da.total_cmp(&db)
        })
    }

    /// The gap the ego is in, as a rank relative to vehicle `reference`: 0 when the ego is
    /// just ahead of `reference` (it would follow the vehicle ahead of it), 1 one gap
    /// further ahead, -1 behind `reference`, and so on. `None` without main-lane vehicles.
    pub fn gap_rank(&self, reference: usize) -> Option<i64> {
        if self.len == 0 {
            return None;
        }
        // Vehicles behind the ego's projection: the ego is in the gap after the last of them.
        let behind = self
            .vehicles()
            .iter()
            .filter(|v| v.lon.s <= self.ego.s)
            .count() as i64;
        Some(behind - 1 - reference as i64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::ScenarioConfig;
    use crate::idm::IdmParams;
    use crate::scene::Scene;
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn model() -> SceneModel {
        SceneModel::from_config(&ScenarioConfig::default()).unwrap()
    }

    fn cidm(idm: IdmParams, c: f64) -> MainDriver {
        MainDriver::Cidm(Cidm { idm, c })
    }

    #[test]
    fn the_papers_scene_steps_as_the_three_car_model_bit_for_bit() {
        let m = model();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let mut steps = 0;
        for _ in 0..2000 {
            let c = rng.random_range(0.0..=1.0);
            let lon = |rng: &mut Xoshiro256PlusPlus, lo: f64, hi: f64| Lon {
                s: rng.random_range(lo..hi),
                v: rng.random_range(0.0..35.0),
                a: rng.random_range(-3.0..2.0),
            };
            // Egos before and after the merge point, ahead of T, between T and L, past L.
            let mut sc = Scene {
                ego: lon(&mut rng, -200.0, 80.0),
                trailing: lon(&mut rng, -250.0, 40.0),
                lead: lon(&mut rng, -250.0, 40.0),
            };
            if sc.lead.s <= sc.trailing.s {
                std::mem::swap(&mut sc.lead, &mut sc.trailing);
            }
            if sc.lead.s == sc.trailing.s {
                continue;
            }
            let vehicles = [
                MainVehicle {
                    lon: sc.trailing,
                    driver: cidm(m.trailing_idm, c),
                    id: 0,
                },
                MainVehicle {
                    lon: sc.lead,
                    driver: MainDriver::ConstantSpeed,
                    id: 1,
                },
            ];
            let mut st = StreamScene::<4>::new(sc.ego, &vehicles).unwrap();
            let jerk = rng.random_range(-0.6..0.6);
            for _ in 0..20 {
                let next = m.step(&sc, c, jerk, 0.2);
                let nst = st.step(&m, jerk, 0.2);
                assert_eq!(nst.ego, next.ego);
                assert_eq!(nst.vehicles()[0].lon, next.trailing, "{sc:?}");
                assert_eq!(nst.vehicles()[1].lon, next.lead);
                assert_eq!(
                    st.accel(0, m.length).to_bits(),
                    m.trailing_accel(&sc, c).to_bits()
                );
                sc = next;
                st = nst;
                steps += 1;
                if sc.lead.s <= sc.trailing.s {
                    break;
                }
            }
        }
        assert!(steps > 20_000, "{steps} steps compared");
    }

    #[test]
    fn a_steady_platoon_stays_at_the_idm_equilibrium_gap() {
        let m = model();
        let idm = IdmParams::default();
        let v = 20.0;
        // The equilibrium gap in closed form: s* = s0 + v T at equal speeds, and
        // a = a_max (1 - (v/v0)^4 - (s*/s)^2) = 0.
        let gap = (idm.s0 + v * idm.time_headway) / (1.0 - (v / idm.v0).powi(4)).sqrt();
        let n = 8;
        let mut cars: Vec<MainVehicle> = (0..n)
            .map(|i| MainVehicle {
                lon: Lon {
                    s: -500.0 + i as f64 * (gap + m.length),
                    v,
                    a: 0.0,
                },
                driver: cidm(idm, 1.0),
                id: i as u32,
            })
            .collect();
        // The platoon's leader at constant speed.
        cars[n - 1].driver = MainDriver::ConstantSpeed;
        // An ego far upstream on its ramp: nobody yields to it (each arrives first).
        let ego = Lon {
            s: -2000.0,
            v: 1.0,
            a: 0.0,
        };
        let mut sc = StreamScene::<16>::new(ego, &cars).unwrap();
        for i in 0..n - 1 {
            assert!(sc.accel(i, m.length).abs() < 1e-12, "car {i}");
        }
        for _ in 0..100 {
            sc = sc.step(&m, 0.0, 0.2);
        }
        let vs = sc.vehicles();
        for i in 0..n - 1 {
            let g = vs[i + 1].lon.s - vs[i].lon.s - m.length;
            assert!((g - gap).abs() < 1e-9, "gap {i}: {g} vs {gap}");
            assert!((vs[i].lon.v - v).abs() < 1e-9);
        }
        // 20 s at 20 m/s.
        assert!((vs[0].lon.s - (-500.0 + 400.0)).abs() < 1e-9);
    }

    #[test]
    fn a_merged_ego_leads_the_car_behind_it_and_follows_the_one_ahead() {
        let m = model();
        let idm = IdmParams::default();
        let car = |id, s: f64| MainVehicle {
            lon: Lon { s, v: 25.0, a: 0.0 },
            driver: cidm(idm, 0.0),
            id,
        };
        let ego = Lon {
            s: 10.0,
            v: 25.0,
            a: 0.0,
        };
        let sc = StreamScene::<8>::new(ego, &[car(0, -30.0), car(1, -5.0), car(2, 40.0)]).unwrap();
        // Car 1 is behind the merged ego: its leader is the ego, 15 m ahead less a length.
        let l = sc.leader(1, m.length).unwrap();
        assert_eq!((l.gap, l.v), (10.0 - (-5.0) - m.length, 25.0));
        // Car 0 follows car 1; car 2 has nobody ahead.
        assert_eq!(sc.leader(0, m.length).unwrap().gap, 25.0 - m.length);
        assert!(sc.leader(2, m.length).is_none());
        // The ego is in the gap between cars 1 and 2: rank 0 from car 1, 1 from car 0.
        assert_eq!(sc.gap_rank(1), Some(0));
        assert_eq!(sc.gap_rank(0), Some(1));
        assert_eq!(sc.gap_rank(2), Some(-1));
        assert_eq!(sc.nearest_to_ego(), Some(1));
        // Before the merge point the ego leads nobody.
        let early = StreamScene {
            ego: Lon { s: -20.0, ..ego },
            ..sc
        };
        assert_eq!(early.leader(0, m.length).unwrap().gap, 25.0 - m.length);
    }

    #[test]
    fn bad_scenes_are_refused() {
        let car = |s: f64| MainVehicle {
            lon: Lon { s, v: 1.0, a: 0.0 },
            driver: MainDriver::ConstantSpeed,
            id: 0,
        };
        let ego = Lon::default();
        assert!(matches!(
            StreamScene::<2>::new(ego, &[car(0.0), car(1.0), car(2.0)]),
            Err(StreamError::Capacity {
                given: 3,
                capacity: 2
            })
        ));
        let e = StreamScene::<4>::new(ego, &[car(0.0), car(0.0)]).unwrap_err();
        assert!(e.to_string().contains("not ahead"), "{e}");
        assert!(StreamScene::<4>::new(ego, &[]).unwrap().is_empty());
    }
}
