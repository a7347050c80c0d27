//! The factored belief over a stream's drivers: one exact Bayes filter on a grid of c per
//! main-lane vehicle that may still be in conflict with the ego. Given the observed scene,
//! a vehicle's acceleration depends on its own c alone, so the joint posterior of the
//! point-mass model is the product of the per-vehicle ones (the test checks it against the
//! joint posterior by enumeration). Each vehicle's filter is the paper's grid filter
//! ([`crate::estimator::GridEstimator`]: the same likelihood, dithering and recovery), and
//! for the paper's scene it is that filter bit for bit.
//!
//! A vehicle's filter is created, from the uniform prior, when the vehicle is first observed
//! within the sensing range and may still be in conflict; it is updated at each step in
//! which the vehicle was observed at both ends; it is kept unchanged while the vehicle is
//! out of range; and it is dropped once the vehicle can no longer be in conflict: the ego
//! has merged (its `s >= 0`), or the vehicle has passed the merge point (C-IDM's driver
//! never yields from there).

use crate::config::{ConfigError, FilterSection, RecoveryKind};
use crate::estimator::{
    Axis, Estimate, cumulate, dither_kernel, grid_estimate, grid_point, grid_sample,
    normalise_log_weights, switch_kernel,
};
use crate::model::MergePomdp;
use traffic::cidm::Cidm;
use traffic::stream::{MainDriver, StreamScene};
use traffic::vehicle::{Lon, point_mass_step};

/// One tracked vehicle.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Track {
    id: u32,
    /// Where it was last observed and whether that was at the previous update.
    last: Lon,
    seen_last_step: bool,
}

/// The per-vehicle filters of a stream of at most `N` tracked vehicles (buffers allocated
/// once, at construction).
#[derive(Clone, Debug)]
pub struct StreamBelief<const N: usize> {
    points: usize,
    dither_cells: usize,
    switch_rate: f64,
    recovery: RecoveryKind,
    range: f64,
    tracks: Vec<Track>,
    /// Probabilities, `points` per track in track order.
    p: Vec<f64>,
    cum: Vec<f64>,
    buf: Vec<f64>,
    scratch: Vec<f64>,
    prev: Option<StreamScene<N>>,
    created: u64,
    dropped: u64,
}

impl<const N: usize> StreamBelief<N> {
    /// The filters of `cfg` (`grid_points`, `dither`, `switch_rate`, `recovery`) for
    /// vehicles within `range` m of the ego's projection; no vehicle tracked yet.
    pub fn new(cfg: &FilterSection, range: f64) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let n = cfg.grid_points;
        Ok(StreamBelief {
            points: n,
            dither_cells: cfg.dither_cells(),
            switch_rate: cfg.switch_rate,
            recovery: cfg.recovery,
            range,
            tracks: Vec::with_capacity(N),
            p: vec![0.0; N * n],
            cum: vec![0.0; N * n],
            buf: vec![0.0; n],
            scratch: vec![0.0; n],
            prev: None,
            created: 0,
            dropped: 0,
        })
    }

    /// Forgets every vehicle, keeping the buffers: a new trial.
    pub fn clear(&mut self) {
        self.tracks.clear();
        self.prev = None;
    }

    /// Track `k`'s probabilities and their cumulative sums.
    fn slices(&self, k: usize) -> (&[f64], &[f64]) {
        let r = k * self.points..(k + 1) * self.points;
        (&self.p[r.clone()], &self.cum[r])
    }

    fn track(&self, id: u32) -> Option<usize> {
        self.tracks.iter().position(|t| t.id == id)
    }

    /// The vehicles tracked (in no particular order).
    pub fn tracked(&self) -> impl Iterator<Item = u32> + '_ {
        self.tracks.iter().map(|t| t.id)
    }

    /// Filters created and dropped so far.
    pub fn counts(&self) -> (u64, u64) {
        (self.created, self.dropped)
    }

    /// The posterior probabilities of vehicle `id`'s grid points.
    pub fn probabilities(&self, id: u32) -> Option<&[f64]> {
        Some(self.slices(self.track(id)?).0)
    }

    /// Vehicle `id`'s posterior mean of c and its 5 % and 95 % quantiles (as
    /// [`crate::estimator::GridEstimator::estimate`]).
    pub fn estimate(&self, id: u32) -> Option<Estimate> {
        let (p, cum) = self.slices(self.track(id)?);
        Some(grid_estimate(p, cum))
    }

    /// Draws vehicle `id`'s c from its posterior (inverse CDF), `None` if it is not tracked.
    pub fn sample<R: rand::Rng + ?Sized>(&self, id: u32, rng: &mut R) -> Option<f64> {
        Some(grid_sample(self.slices(self.track(id)?).1, rng))
    }

    /// Updates on the observed scene `obs` (the vehicles the sensor sees, with their ids;
    /// their drivers unread), in `model`'s dynamics and likelihood (each candidate driver
    /// C-IDM with the model's nominal IDM).
    pub fn update<D: crate::driver::DriverSlot>(
        &mut self,
        model: &MergePomdp<D>,
        obs: &StreamScene<N>,
    ) {
        let ego = obs.ego;
        let merged = ego.s >= 0.0;
        // Drop what can no longer be in conflict: everything once the ego has merged, and
        // a vehicle seen (now, or last when out of range) past the merge point.
        let mut k = 0;
        while k < self.tracks.len() {
            let t = self.tracks[k];
            let now = obs.index_of(t.id).map(|i| obs.vehicles()[i].lon);
            let s = now.map_or(t.last.s, |l| l.s);
            if merged || s > 0.0 {
                self.remove(k);
            } else {
                k += 1;
            }
        }
        let prev = self.prev.take();
        for v in obs.vehicles() {
            let in_range = (v.lon.s - ego.s).abs() <= self.range;
            match self.track(v.id) {
                Some(k) => {
                    let before = prev.as_ref().and_then(|p| p.index_of(v.id).map(|j| (p, j)));
                    if let (true, Some((p, j))) = (self.tracks[k].seen_last_step, before) {
                        self.bayes(k, model, p, j, v.lon);
                    }
                    self.tracks[k].last = v.lon;
                }
                None if in_range && !merged && v.lon.s <= 0.0 && self.tracks.len() < N => {
                    let n = self.points;
                    let k = self.tracks.len();
                    self.tracks.push(Track {
                        id: v.id,
                        last: v.lon,
                        seen_last_step: true,
                    });
                    self.p[k * n..(k + 1) * n].fill(1.0 / n as f64);
                    cumulate(
                        &self.p[k * n..(k + 1) * n],
                        &mut self.cum[k * n..(k + 1) * n],
                    );
                    self.created += 1;
                }
                None => {}
            }
        }
        for t in &mut self.tracks {
            t.seen_last_step = obs.index_of(t.id).is_some();
        }
        self.prev = Some(*obs);
    }

    /// Bayes update of track `k`, seen at `seen`, from vehicle `j` of the previous scene.
    fn bayes<D: crate::driver::DriverSlot>(
        &mut self,
        k: usize,
        model: &MergePomdp<D>,
        prev: &StreamScene<N>,
        j: usize,
        seen: Lon,
    ) {
        let (idm, length) = (model.scene_model.trailing_idm, model.scene_model.length);
        let n = self.points;
        let from = prev.vehicles()[j].lon;
        let mut max_ll = f64::NEG_INFINITY;
        for i in 0..n {
            let p = self.p[k * n + i];
            let ll = if p > 0.0 {
                let driver = MainDriver::Cidm(Cidm {
                    idm,
                    c: grid_point(i, n),
                });
                let a = prev.accel_as(j, driver, length);
                let predicted = point_mass_step(from, a, model.dt);
                p.ln() + model.vehicle_log_likelihood(&predicted, seen.s, seen.v)
            } else {
                f64::NEG_INFINITY
            };
            self.buf[i] = ll;
            if ll > max_ll {
                max_ll = ll;
            }
        }
        let mut probs = std::mem::take(&mut self.scratch);
        probs.copy_from_slice(&self.p[k * n..(k + 1) * n]);
        if !normalise_log_weights(&mut self.buf, max_ll, &mut probs)
            && self.recovery == RecoveryKind::Reinitialize
        {
            probs.fill(1.0 / n as f64);
        }
        dither_kernel(
            &mut probs,
            &mut self.buf,
            n,
            1,
            Axis::Outer,
            self.dither_cells,
        );
        switch_kernel(
            &mut probs,
            n,
            1,
            crate::config::switch_probability(self.switch_rate, model.dt),
        );
        self.p[k * n..(k + 1) * n].copy_from_slice(&probs);
        cumulate(&probs, &mut self.cum[k * n..(k + 1) * n]);
        self.scratch = probs;
    }

    fn remove(&mut self, k: usize) {
        let n = self.points;
        let last = self.tracks.len() - 1;
        if k != last {
            self.p.copy_within(last * n..(last + 1) * n, k * n);
            self.cum.copy_within(last * n..(last + 1) * n, k * n);
        }
        self.tracks.swap_remove(k);
        self.dropped += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::AgentConfig;
    use crate::estimator::GridEstimator;
    use crate::model::MergeObs;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    use rand_xoshiro::Xoshiro256PlusPlus;
    use traffic::scene::Scene;
    use traffic::stream::MainVehicle;

    fn vehicle(id: u32, lon: Lon, driver: MainDriver) -> MainVehicle {
        MainVehicle { lon, driver, id }
    }

    fn as_stream(o: &MergeObs) -> StreamScene<4> {
        let sc: Scene = o.scene();
        StreamScene::new(
            sc.ego,
            &[
                vehicle(0, sc.trailing, MainDriver::ConstantSpeed),
                vehicle(1, sc.lead, MainDriver::ConstantSpeed),
            ],
        )
        .unwrap()
    }

    /// Observations of the paper's scene from its own model with T of cooperation `c`.
    fn paper_trace(model: &MergePomdp, c: f64, seed: u64) -> Vec<MergeObs> {
        use crate::model::MergeState;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut s = MergeState {
            scene: Scene {
                ego: Lon {
                    s: -140.0,
                    v: 20.0,
                    a: 0.0,
                },
                trailing: Lon {
                    s: -181.25,
                    v: 25.0,
                    a: 0.0,
                },
                lead: Lon {
                    s: -121.85,
                    v: 25.0,
                    a: 0.0,
                },
            },
            c,
            driver: model.nominal_driver(),
            beside: false,
        };
        let mut out = vec![];
        for k in 0..60 {
            let mut o = MergeObs::exact(&s.scene);
            let z: f64 = StandardNormal.sample(&mut rng);
            o.trailing_s += 0.3 * z;
            out.push(o);
            s = model.transition(&s, [0.6, 0.3, 0.0, -0.3][(k / 6) % 4]);
        }
        out
    }

    #[test]
    fn for_the_papers_scene_it_is_the_grid_filter_bit_for_bit() {
        let cfg = AgentConfig::default();
        let model = MergePomdp::for_filter(&cfg).unwrap();
        let mut compared = 0;
        for (c, seed) in [(1.0, 1), (0.0, 2), (0.4, 3)] {
            let obs = paper_trace(&model, c, seed);
            let mut grid = GridEstimator::new(&cfg.filter, &obs[0]).unwrap();
            let mut stream = StreamBelief::<4>::new(&cfg.filter, 1e6).unwrap();
            stream.update(&model, &as_stream(&obs[0]));
            for (k, o) in obs.iter().enumerate().skip(1) {
                grid.update(&model, 0.0, o);
                stream.update(&model, &as_stream(o));
                let Some(p) = stream.probabilities(0) else {
                    // Dropped: the ego merged or T passed the merge point.
                    assert!(o.ego_s >= 0.0 || o.trailing_s > 0.0, "step {k}");
                    break;
                };
                assert_eq!(p, grid.probabilities(), "c {c}, step {k}");
                assert_eq!(stream.estimate(0), Some(grid.estimate()));
                compared += 1;
            }
        }
        assert!(compared > 60, "{compared} steps compared");
    }

    #[test]
    fn the_factored_posterior_is_the_joint_one_by_enumeration() {
        let mut cfg = AgentConfig::default();
        cfg.filter.grid_points = 11;
        cfg.filter.dither = 0.0;
        let model = MergePomdp::for_filter(&cfg).unwrap();
        let m = &model.scene_model;
        let idm = m.trailing_idm;
        let truth = [1.0, 0.3];
        let cidm = |c| MainDriver::Cidm(Cidm { idm, c });
        // Two drivers behind the ego's projection, one ahead at constant speed.
        let mut world = StreamScene::<4>::new(
            Lon {
                s: -120.0,
                v: 20.0,
                a: 0.0,
            },
            &[
                vehicle(
                    0,
                    Lon {
                        s: -190.0,
                        v: 25.0,
                        a: 0.0,
                    },
                    cidm(truth[0]),
                ),
                vehicle(
                    1,
                    Lon {
                        s: -150.0,
                        v: 24.0,
                        a: 0.0,
                    },
                    cidm(truth[1]),
                ),
                vehicle(
                    2,
                    Lon {
                        s: -90.0,
                        v: 25.0,
                        a: 0.0,
                    },
                    MainDriver::ConstantSpeed,
                ),
            ],
        )
        .unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let mut observe = |w: &StreamScene<4>| {
            let mut v: Vec<MainVehicle> = w.vehicles().to_vec();
            for x in &mut v {
                let z: f64 = StandardNormal.sample(&mut rng);
                x.lon.s += 0.3 * z;
            }
            StreamScene::<4>::new(w.ego, &v).unwrap()
        };
        let mut belief = StreamBelief::<4>::new(&cfg.filter, 1e6).unwrap();
        let n = 11;
        let mut joint = vec![1.0 / (n * n) as f64; n * n];
        let mut prev = observe(&world);
        belief.update(&model, &prev);
        for _ in 0..25 {
            world = world.step(m, 0.0, model.dt);
            let o = observe(&world);
            // The joint Bayes update by enumeration: every pair of c, the whole scene.
            let mut total = 0.0;
            for a in 0..n {
                for b in 0..n {
                    let mut sc = prev;
                    let mut vs: Vec<MainVehicle> = sc.vehicles().to_vec();
                    vs[0].driver = cidm(a as f64 / 10.0);
                    vs[1].driver = cidm(b as f64 / 10.0);
                    sc = StreamScene::new(sc.ego, &vs).unwrap();
                    let next = sc.step(m, 0.0, model.dt);
                    let mut ll = 0.0;
                    for i in 0..2 {
                        let seen = o.vehicles()[i].lon;
                        ll += model.vehicle_log_likelihood(&next.vehicles()[i].lon, seen.s, seen.v);
                    }
                    joint[a * n + b] *= ll.exp();
                    total += joint[a * n + b];
                }
            }
            joint.iter_mut().for_each(|x| *x /= total);
            belief.update(&model, &o);
            let (p0, p1) = (
                belief.probabilities(0).unwrap(),
                belief.probabilities(1).unwrap(),
            );
            for a in 0..n {
                let m0: f64 = (0..n).map(|b| joint[a * n + b]).sum();
                let m1: f64 = (0..n).map(|b| joint[b * n + a]).sum();
                assert!(
                    (m0 - p0[a]).abs() < 1e-9,
                    "vehicle 0, c {a}: {m0} vs {}",
                    p0[a]
                );
                assert!(
                    (m1 - p1[a]).abs() < 1e-9,
                    "vehicle 1, c {a}: {m1} vs {}",
                    p1[a]
                );
            }
            prev = o;
        }
        // The data moved both beliefs towards their drivers.
        let (e0, e1) = (
            belief.estimate(0).unwrap().mean,
            belief.estimate(1).unwrap().mean,
        );
        assert!(e0 > 0.6 && e1 < e0, "{e0} {e1}");
    }

    #[test]
    fn filters_appear_in_range_and_go_when_no_longer_in_conflict() {
        let cfg = AgentConfig::default();
        let model = MergePomdp::for_filter(&cfg).unwrap();
        let car = |id, s: f64| vehicle(id, Lon { s, v: 20.0, a: 0.0 }, MainDriver::ConstantSpeed);
        let ego = |s: f64| Lon { s, v: 20.0, a: 0.0 };
        let mut b = StreamBelief::<8>::new(&cfg.filter, 50.0).unwrap();
        let scene = |e: f64, cars: &[MainVehicle]| StreamScene::<8>::new(ego(e), cars).unwrap();
        // Car 0 in range, car 1 out of it (80 m behind the ego).
        b.update(&model, &scene(-100.0, &[car(0, -180.0), car(1, -120.0)]));
        assert_eq!(b.tracked().collect::<Vec<_>>(), vec![1]);
        // Car 0 comes into range; car 2 appears ahead and is past the merge point: no filter.
        b.update(
            &model,
            &scene(-96.0, &[car(0, -140.0), car(1, -116.0), car(2, 5.0)]),
        );
        let mut ids: Vec<u32> = b.tracked().collect();
        ids.sort();
        assert_eq!(ids, vec![0, 1]);
        // Car 1 passes the merge point: dropped. Car 0 leaves the sensor's view: kept, frozen.
        let before = b.probabilities(0).unwrap().to_vec();
        b.update(&model, &scene(-10.0, &[car(1, 2.0)]));
        assert_eq!(b.tracked().collect::<Vec<_>>(), vec![0]);
        assert_eq!(b.probabilities(0).unwrap(), &before[..]);
        // Seen again: re-anchored, not updated across the gap in its track.
        b.update(&model, &scene(-8.0, &[car(0, -30.0)]));
        assert_eq!(b.probabilities(0).unwrap(), &before[..]);
        // The ego merges: nothing can be in conflict any more.
        b.update(&model, &scene(1.0, &[car(0, -25.0)]));
        assert_eq!(b.tracked().count(), 0);
        assert_eq!(b.counts(), (2, 2));
    }
}
