//! A merge into a stream of traffic in the planner's point-mass dynamics
//! ([`crate::stream`]): traffic drawn from a population ([`StreamTraffic`]), a sensor with
//! a range and noise, and what a trial measures (collision, timeout, time to merge, the gap
//! taken, the drivers who braked hard). The world steps the model the planner plans in, as
//! AutonomousMerging.jl's simulator is its planners' model: the comparison is of
//! decisions, not of model fidelity (the built-in three-car world's noise, lag and safety
//! layer are not here).
//!
//! The main lane is straight and long enough for the trial (AutonomousMerging.jl's loop
//! road wraps its 150 m around): vehicles are placed over a stretch upstream and
//! downstream of the merge point at the density of the loop, so the ego meets the same
//! flow for as long as a trial lasts (50 s at 5 m/s is 250 m of traffic).

use crate::cidm::Cidm;
use crate::idm::IdmParams;
use crate::scene::SceneModel;
use crate::stream::{MainDriver, MainVehicle, StreamScene};
use crate::vehicle::Lon;
use rand::{Rng, RngExt};
use rand_distr::{Distribution, Normal};

/// How the main-lane traffic of a trial is drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamTraffic {
    /// Vehicles per 150 m, drawn uniformly from this range for each trial.
    pub per_150m: (usize, usize),
    /// The stretch of the main lane filled with vehicles, path coordinates, m.
    pub from_s: f64,
    /// Its downstream end, m.
    pub to_s: f64,
    /// Initial speeds: normal with this mean and standard deviation, m/s (at least 0).
    pub speed_mean: f64,
    /// Standard deviation of the initial speeds, m/s.
    pub speed_std: f64,
    /// Desired speeds v0 with their weights.
    pub desired_speeds: Vec<(f64, f64)>,
    /// Probability that a driver is cooperative (c = 1; otherwise c = 0).
    pub cooperative: f64,
    /// Every driver's IDM but its desired speed.
    pub idm: IdmParams,
    /// Warm-up steps of the traffic alone before the trial, drawn uniformly from this range.
    pub warmup_steps: (usize, usize),
}

impl StreamTraffic {
    /// AutonomousMerging.jl's traffic (Bouton et al. 2019): 10 to 14 cars per 150 m,
    /// desired speeds 4, 5 or 6 m/s (weights 0.2, 0.3, 0.5), initial speeds N(5, 1), C-IDM
    /// with T = 1.5 s, s0 = 2 m, a = b = 2 m/s^2, c = 0 or 1 at 50/50, 10 to 20 warm-up
    /// steps.
    pub fn autonomous_merging() -> Self {
        StreamTraffic {
            per_150m: (10, 14),
            from_s: -300.0,
            to_s: 100.0,
            speed_mean: 5.0,
            speed_std: 1.0,
            desired_speeds: vec![(0.2, 4.0), (0.3, 5.0), (0.5, 6.0)],
            cooperative: 0.5,
            idm: IdmParams {
                time_headway: 1.5,
                s0: 2.0,
                a_max: 2.0,
                b_comf: 2.0,
                ..IdmParams::default()
            },
            warmup_steps: (10, 20),
        }
    }

    /// The main-lane vehicles of one trial, rear first: evenly spaced at the drawn density
    /// from a random phase, speeds and drivers drawn per vehicle, then `warmup` steps of
    /// the traffic alone (the ego far up its ramp, so nobody reacts to it).
    pub fn sample<const N: usize, R: Rng + ?Sized>(
        &self,
        model: &SceneModel,
        dt: f64,
        rng: &mut R,
    ) -> Vec<MainVehicle> {
        let n150 = rng.random_range(self.per_150m.0..=self.per_150m.1).max(1);
        let spacing = 150.0 / n150 as f64;
        let phase = rng.random_range(0.0..spacing);
        let speed = Normal::new(self.speed_mean, self.speed_std).expect("a valid normal");
        let total_w: f64 = self.desired_speeds.iter().map(|(w, _)| w).sum();
        let mut out = Vec::new();
        let mut s = self.from_s + phase;
        let mut id = 0u32;
        while s <= self.to_s && out.len() < N {
            let mut u = rng.random_range(0.0..total_w);
            let mut v0 = self.desired_speeds[0].1;
            for &(w, v) in &self.desired_speeds {
                if u < w {
                    v0 = v;
                    break;
                }
                u -= w;
            }
            let c = if rng.random_bool(self.cooperative) {
                1.0
            } else {
                0.0
            };
            out.push(MainVehicle {
                lon: Lon {
                    s,
                    v: speed.sample(rng).max(0.0),
                    a: 0.0,
                },
                driver: MainDriver::Cidm(Cidm {
                    idm: IdmParams { v0, ..self.idm },
                    c,
                }),
                id,
            });
            id += 1;
            s += spacing;
        }
        let far = Lon {
            s: -1e6,
            v: 0.0,
            a: 0.0,
        };
        let mut sc = StreamScene::<N>::new(far, &out).expect("evenly spaced, in lane order");
        let warmup = rng.random_range(self.warmup_steps.0..=self.warmup_steps.1);
        for _ in 0..warmup {
            sc = sc.step(model, 0.0, dt);
        }
        sc.vehicles().to_vec()
    }
}

/// The world's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamWorldConfig {
    /// Step, s.
    pub dt: f64,
    /// Timeout: a trial not ended by then did not merge in time, s.
    pub max_time: f64,
    /// Success: the ego this far past the merge point, m.
    pub end_past_merge: f64,
    /// The sensor sees vehicles within this distance of the ego's projection, m.
    pub sensing_range: f64,
    /// Sensor noise on positions (m) and speeds (m/s), standard deviations.
    pub position_std: f64,
    /// Speed noise, m/s.
    pub speed_std: f64,
    /// A main-lane driver braking at least this hard has braked hard, m/s^2.
    pub hard_brake_decel: f64,
}

/// How a trial ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StreamEnd {
    /// The ego got `end_past_merge` past the merge point.
    Merged,
    /// The ego touched a main-lane vehicle.
    Collision,
    /// `max_time` passed first.
    Timeout,
}

/// What a trial measured. A collision is the ego in the main lane (past the merge point)
/// less than a vehicle length from a main-lane car, centre to centre; before the merge
/// point the ramp is a lane of its own.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamOutcome {
    /// How it ended (None while running).
    pub end: Option<StreamEnd>,
    /// Time when it ended (or now), s.
    pub time: f64,
    /// When the ego reached the merge point, s.
    pub time_to_merge: Option<f64>,
    /// The gap the ego entered, as [`StreamScene::gap_rank`] from the vehicle nearest to
    /// the ego's projection at the start.
    pub gap_rank: Option<i64>,
    /// Main-lane drivers who braked hard for the ego at least once: at least
    /// `hard_brake_decel` in a step that began with them reacting to it
    /// ([`StreamScene::reacts_to_ego`]). Braking in the traffic's own waves does not count.
    pub hard_braked: usize,
    /// The smallest centre distance between the ego and a main-lane vehicle, m.
    pub min_distance: f64,
}

/// The world of one trial.
#[derive(Debug, Clone)]
pub struct StreamWorld<const N: usize> {
    scene: StreamScene<N>,
    model: SceneModel,
    cfg: StreamWorldConfig,
    reference: Option<u32>,
    braked: Vec<bool>,
    outcome: StreamOutcome,
}

impl<const N: usize> StreamWorld<N> {
    /// The trial of `scene` (the ego and the traffic) in `model`'s road and limits.
    pub fn new(model: SceneModel, cfg: StreamWorldConfig, scene: StreamScene<N>) -> Self {
        let reference = scene.nearest_to_ego().map(|i| scene.vehicles()[i].id);
        let ids = scene
            .vehicles()
            .iter()
            .map(|v| v.id as usize + 1)
            .max()
            .unwrap_or(0);
        let mut w = StreamWorld {
            scene,
            model,
            cfg,
            reference,
            braked: vec![false; ids],
            outcome: StreamOutcome {
                end: None,
                time: 0.0,
                time_to_merge: None,
                gap_rank: None,
                hard_braked: 0,
                min_distance: f64::INFINITY,
            },
        };
        w.measure();
        w
    }

    /// The true scene.
    pub fn scene(&self) -> &StreamScene<N> {
        &self.scene
    }

    /// What the trial measured so far.
    pub fn outcome(&self) -> &StreamOutcome {
        &self.outcome
    }

    /// What the sensor sees: the vehicles within range of the ego's projection, positions
    /// and speeds with the sensor's noise; the ego exact.
    pub fn observe<R: Rng + ?Sized>(&self, rng: &mut R) -> StreamScene<N> {
        let e = self.scene.ego.s;
        let (range, pos_std, speed_std) = (
            self.cfg.sensing_range,
            self.cfg.position_std,
            self.cfg.speed_std,
        );
        let noise = |x: f64, std: f64, rng: &mut R| {
            if std > 0.0 {
                let z: f64 = rand_distr::StandardNormal.sample(rng);
                x + std * z
            } else {
                x
            }
        };
        self.scene
            .retain(|v| (v.lon.s - e).abs() <= range)
            .map_vehicles(|v| {
                v.lon.s = noise(v.lon.s, pos_std, rng);
                v.lon.v = noise(v.lon.v, speed_std, rng);
            })
    }

    /// One step with the ego holding `jerk`; the ending, once there is one.
    pub fn step(&mut self, jerk: f64) -> Option<StreamEnd> {
        if self.outcome.end.is_some() {
            return self.outcome.end;
        }
        let was_before = self.scene.ego.s < 0.0;
        // Who reacts to the ego at the step's start, by lane index (a step keeps the order).
        let mut reacting = [false; N];
        for (i, r) in reacting.iter_mut().enumerate().take(self.scene.len()) {
            *r = self.scene.reacts_to_ego(i);
        }
        self.scene = self.scene.step(&self.model, jerk, self.cfg.dt);
        for (v, &r) in self.scene.vehicles().iter().zip(&reacting) {
            if r && v.lon.a <= -self.cfg.hard_brake_decel && !self.braked[v.id as usize] {
                self.braked[v.id as usize] = true;
                self.outcome.hard_braked += 1;
            }
        }
        self.outcome.time += self.cfg.dt;
        if was_before && self.scene.ego.s >= 0.0 {
            self.outcome.time_to_merge = Some(self.outcome.time);
            self.outcome.gap_rank = self
                .reference
                .and_then(|id| self.scene.index_of(id))
                .and_then(|i| self.scene.gap_rank(i));
        }
        self.measure();
        self.outcome.end
    }

    fn measure(&mut self) {
        let m = &self.model;
        let e = self.scene.ego;
        for v in self.scene.vehicles() {
            let d = m.road.merge_main_distance(e.s, v.lon.s);
            self.outcome.min_distance = self.outcome.min_distance.min(d);
        }
        // The ramp is a lane of its own up to the merge point (AutonomousMerging.jl's road):
        // the ego touches a main-lane car once it is in their lane.
        self.outcome.end = if self.scene.ego_collides(m.length) {
            Some(StreamEnd::Collision)
        } else if e.s >= self.cfg.end_past_merge {
            Some(StreamEnd::Merged)
        } else if self.outcome.time >= self.cfg.max_time - 1e-9 {
            Some(StreamEnd::Timeout)
        } else {
            None
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::ScenarioConfig;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn model() -> SceneModel {
        SceneModel::from_config(&ScenarioConfig::default()).unwrap()
    }

    fn cfg() -> StreamWorldConfig {
        StreamWorldConfig {
            dt: 0.5,
            max_time: 5.0,
            end_past_merge: 20.0,
            sensing_range: 30.0,
            position_std: 0.0,
            speed_std: 0.0,
            hard_brake_decel: 4.0,
        }
    }

    fn car(id: u32, s: f64, v: f64) -> MainVehicle {
        MainVehicle {
            lon: Lon { s, v, a: 0.0 },
            driver: MainDriver::ConstantSpeed,
            id,
        }
    }

    fn world(ego: Lon, cars: &[MainVehicle]) -> StreamWorld<8> {
        StreamWorld::new(model(), cfg(), StreamScene::new(ego, cars).unwrap())
    }

    #[test]
    fn a_collision_is_in_the_main_lane_only() {
        let ego = |s| Lon { s, v: 0.0, a: 0.0 };
        // Beside a car on the ramp: its own lane.
        assert_eq!(world(ego(-1.0), &[car(0, -1.0, 0.0)]).outcome().end, None);
        // In the lane, centres 2 m apart: a collision; 10 m apart: none.
        assert_eq!(
            world(ego(1.0), &[car(0, 3.0, 0.0)]).outcome().end,
            Some(StreamEnd::Collision)
        );
        assert_eq!(world(ego(1.0), &[car(0, 11.0, 0.0)]).outcome().end, None);
    }

    #[test]
    fn a_trial_records_its_merge_its_gap_and_how_it_ended() {
        // The ego at 10 m/s, 15 m before the merge point, between car 0 (20 m behind its
        // projection, slow) and car 1 (ahead, fast): it enters the gap after car 0.
        let ego = Lon {
            s: -15.0,
            v: 10.0,
            a: 0.0,
        };
        let mut w = world(ego, &[car(0, -35.0, 5.0), car(1, 20.0, 12.0)]);
        let mut end = None;
        for _ in 0..10 {
            end = w.step(0.0);
            if end.is_some() {
                break;
            }
        }
        let o = *w.outcome();
        assert_eq!(end, Some(StreamEnd::Merged));
        assert_eq!(o.time_to_merge, Some(1.5)); // -15 + 10 t >= 0 at the third step
        // The vehicle nearest at the start was car 0 (20 m): the ego is just ahead of it.
        assert_eq!(o.gap_rank, Some(0));
        assert_eq!(o.time, 3.5); // 20 m past at 10 m/s: -15 + 35 = 20
        // A stopped ego never merges: the time limit.
        let mut stuck = world(
            Lon {
                s: -30.0,
                v: 0.0,
                a: 0.0,
            },
            &[car(0, -60.0, 5.0)],
        );
        let mut end = None;
        for _ in 0..20 {
            end = stuck.step(0.0);
            if end.is_some() {
                break;
            }
        }
        assert_eq!(end, Some(StreamEnd::Timeout));
        assert_eq!(stuck.outcome().time, 5.0);
    }

    #[test]
    fn the_sensor_sees_the_range_only() {
        let w = world(
            Lon {
                s: -10.0,
                v: 5.0,
                a: 0.0,
            },
            &[
                car(0, -50.0, 5.0),
                car(1, -20.0, 5.0),
                car(2, 15.0, 5.0),
                car(3, 21.0, 5.0),
            ],
        );
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let seen: Vec<u32> = w
            .observe(&mut rng)
            .vehicles()
            .iter()
            .map(|v| v.id)
            .collect();
        assert_eq!(seen, vec![1, 2]);
    }

    #[test]
    fn traffic_follows_its_population() {
        let t = StreamTraffic::autonomous_merging();
        let m = model();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let (mut coop, mut all) = (0usize, 0usize);
        let mut v0_counts = [0usize; 3];
        for _ in 0..200 {
            let cars = t.sample::<64, _>(&m, 0.5, &mut rng);
            // 400 m at 10 to 14 cars per 150 m: 26 to 38 cars, in lane order, none overlapping.
            assert!((25..=38).contains(&cars.len()), "{}", cars.len());
            for w in cars.windows(2) {
                assert!(w[1].lon.s - w[0].lon.s > m.length, "{w:?}");
            }
            for v in &cars {
                let MainDriver::Cidm(d) = v.driver else {
                    panic!("C-IDM drivers")
                };
                coop += usize::from(d.c == 1.0);
                all += 1;
                let i = [4.0, 5.0, 6.0].iter().position(|&x| x == d.idm.v0).unwrap();
                v0_counts[i] += 1;
            }
        }
        // Cooperative with probability 1/2: within 4.5 standard errors.
        let p = coop as f64 / all as f64;
        let se = (0.25 / all as f64).sqrt();
        assert!((p - 0.5).abs() < 4.5 * se, "{p}");
        for (k, w) in v0_counts.iter().zip([0.2, 0.3, 0.5]) {
            let p = *k as f64 / all as f64;
            let se = (w * (1.0 - w) / all as f64).sqrt();
            assert!((p - w).abs() < 4.5 * se, "{p} vs {w}");
        }
    }
}
