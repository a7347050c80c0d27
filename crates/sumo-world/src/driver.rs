//! The trailing driver of one trial: drawn from the `[sumo]` population, written as a SUMO
//! vehicle type, and reported as the trial's ground truth.
//!
//! A draw takes exactly eight uniforms from the trial's parameter stream, whatever the
//! population: one to pick the driver type by weight, then one each for `max_speed`,
//! `speed_factor`, `accel`, `decel`, `tau`, `min_gap` and `sigma` (a fixed value ignores its
//! draw), so that the streams stay aligned across populations and trials.

use std::collections::BTreeMap;

use rand::{Rng, RngExt};
use traci::routes::VehicleType;
use traffic::idm::IdmParams;
use traffic::sim::DriverTruth;

pub use crate::config::RESERVED_ATTRS;
use crate::config::{DEFAULT_SIGMA, DriverType, Param};

/// The models of SUMO's IDM family (their equilibrium gap is IDM's).
const IDM_FAMILY: &[&str] = &["IDM", "IDMM", "EIDM"];

/// The models that use `sigma` (SUMO 1.28 ignores it for the others, e.g. IDM, EIDM,
/// BKerner, Wiedemann: it is not written for them); the models of
/// [`crate::config::CAR_FOLLOWING_MODELS`] whose parameters include it.
const SIGMA_MODELS: &[&str] = &[
    "Krauss",
    "KraussOrig1",
    "KraussPS",
    "KraussX",
    "SmartSK",
    "Daniel1",
    "PWagner2009",
    "NaSch",
];

/// One trial's trailing driver: a driver type with every parameter drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct DrawnDriver {
    /// The driver type's name.
    pub name: String,
    /// SUMO's `carFollowModel`.
    pub model: String,
    /// `lcCooperative`: the trial's c.
    pub cooperation: f64,
    /// `maxSpeed`, m/s.
    pub max_speed: f64,
    /// `speedFactor`.
    pub speed_factor: f64,
    /// `accel`, m/s^2.
    pub accel: f64,
    /// `decel`, m/s^2.
    pub decel: f64,
    /// `tau`, s.
    pub tau: f64,
    /// `minGap`, m.
    pub min_gap: f64,
    /// `sigma`.
    pub sigma: f64,
    /// Further attributes, as configured.
    pub attrs: BTreeMap<String, f64>,
}

impl DrawnDriver {
    /// Draws the driver of a trial with cooperation `c` from `population` (non-empty, weights
    /// positive: [`crate::config::SumoSection::validate`]).
    pub fn draw<R: Rng + ?Sized>(population: &[DriverType], c: f64, rng: &mut R) -> Self {
        let mut u = || rng.random::<f64>();
        let total: f64 = population.iter().map(|d| d.weight).sum();
        let pick = u() * total;
        let mut acc = 0.0;
        let d = population
            .iter()
            .find(|d| {
                acc += d.weight;
                pick < acc
            })
            .unwrap_or(&population[population.len() - 1]);
        let draws: [f64; 7] = std::array::from_fn(|_| u());
        DrawnDriver {
            name: d.name.clone(),
            model: d.model.clone(),
            cooperation: c,
            max_speed: d.max_speed.at(draws[0]),
            speed_factor: d.speed_factor.at(draws[1]),
            accel: d.accel.at(draws[2]),
            decel: d.decel.at(draws[3]),
            tau: d.tau.at(draws[4]),
            min_gap: d.min_gap.at(draws[5]),
            sigma: d.sigma.unwrap_or(Param::Fixed(DEFAULT_SIGMA)).at(draws[6]),
            attrs: d.attrs.clone(),
        }
    }

    /// Its desired speed on a lane with speed limit `limit`: `min(maxSpeed, speedFactor *
    /// limit)`.
    pub fn desired_speed(&self, limit: f64) -> f64 {
        self.max_speed.min(self.speed_factor * limit)
    }

    /// True for SUMO's IDM family.
    pub fn is_idm(&self) -> bool {
        IDM_FAMILY.contains(&self.model.as_str())
    }

    /// True when its model uses `sigma`.
    pub fn uses_sigma(&self) -> bool {
        SIGMA_MODELS.contains(&self.model.as_str())
    }

    /// IDM parameters whose equilibrium gap is the driver's at a given speed, for placing the
    /// lead car ahead of it: the IDM family's own (`delta` from `attrs`, default 4); for
    /// the others `minGap + v tau` (an infinite desired speed), about the gap Krauss keeps.
    pub fn gap_model(&self, limit: f64) -> IdmParams {
        let base = IdmParams {
            time_headway: self.tau,
            s0: self.min_gap,
            a_max: self.accel,
            b_comf: self.decel,
            ..IdmParams::default()
        };
        if self.is_idm() {
            IdmParams {
                v0: self.desired_speed(limit),
                delta: self.attrs.get("delta").copied().unwrap_or(4.0),
                ..base
            }
        } else {
            IdmParams {
                v0: f64::INFINITY,
                ..base
            }
        }
    }

    /// The SUMO vehicle type `id` of this driver, `length` x `width` m.
    pub fn vtype(&self, id: &str, length: f64, width: f64) -> VehicleType {
        let mut t = VehicleType::new(id)
            .attr("carFollowModel", &self.model)
            .attr("maxSpeed", self.max_speed)
            .attr("speedFactor", self.speed_factor)
            .attr("speedDev", 0)
            .attr("accel", self.accel)
            .attr("decel", self.decel)
            .attr("tau", self.tau)
            .attr("minGap", self.min_gap)
            .attr("length", length)
            .attr("width", width)
            .attr("lcCooperative", self.cooperation);
        if self.uses_sigma() {
            t = t.attr("sigma", self.sigma);
        }
        for (k, v) in &self.attrs {
            t = t.attr(k, v);
        }
        t
    }

    /// The ground truth of this driver (no replay yet: `gave_way` and `speed_loss` empty).
    pub fn truth(&self, limit: f64) -> DriverTruth {
        DriverTruth {
            name: Some(self.name.clone()),
            model: self.model.clone(),
            cooperation: self.cooperation,
            desired_speed: self.desired_speed(limit),
            accel: self.accel,
            decel: self.decel,
            time_headway: self.tau,
            min_gap: self.min_gap,
            sigma: self.uses_sigma().then_some(self.sigma),
            speed_factor: Some(self.speed_factor),
            gave_way: None,
            speed_loss: None,
            lane_change_time: None,
            switch_time: None,
            switches: 0,
            behaviour_changed: None,
            switch_speed_difference: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Param;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn population() -> Vec<DriverType> {
        vec![
            DriverType {
                name: "a".into(),
                weight: 3.0,
                accel: Param::Uniform(1.0, 2.0),
                ..DriverType::default()
            },
            DriverType {
                name: "b".into(),
                weight: 1.0,
                model: "Krauss".into(),
                sigma: Some(Param::Uniform(0.0, 0.5)),
                ..DriverType::default()
            },
        ]
    }

    #[test]
    fn draws_take_eight_uniforms_and_follow_the_weights() {
        let pop = population();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let mut twin = rng.clone();
        let d = DrawnDriver::draw(&pop, 1.0, &mut rng);
        let u: Vec<f64> = (0..8).map(|_| twin.random::<f64>()).collect();
        // Eight draws consumed, no more.
        assert_eq!(rng.random::<u64>(), twin.random::<u64>());
        // The pick: weight 3 of 4 for "a" below 0.75.
        let expect_a = u[0] * 4.0 < 3.0;
        assert_eq!(d.name == "a", expect_a);
        if expect_a {
            assert_eq!(d.accel, 1.0 + u[3]);
        } else {
            assert_eq!(d.sigma, 0.5 * u[7]);
        }
        // Over many draws about a quarter are "b" (n = 4000: sd 0.7 %, 4 % is > 5 sd).
        let n = 4000;
        let b = (0..n)
            .filter(|_| DrawnDriver::draw(&pop, 0.0, &mut rng).name == "b")
            .count();
        assert!((b as f64 / n as f64 - 0.25).abs() < 0.04, "{b}");
    }

    #[test]
    fn vtype_carries_the_drawn_values_and_sigma_only_where_used() {
        let pop = population();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let d = loop {
            let d = DrawnDriver::draw(&pop, 1.0, &mut rng);
            if d.name == "a" {
                break d;
            }
        };
        let t = d.vtype("T", 4.5, 1.8);
        let get = |k: &str| t.attrs.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone());
        assert_eq!(get("carFollowModel").as_deref(), Some("IDM"));
        assert_eq!(get("accel"), Some(d.accel.to_string()));
        assert_eq!(get("lcCooperative").as_deref(), Some("1"));
        assert_eq!(get("speedDev").as_deref(), Some("0"));
        assert_eq!(get("sigma"), None);
        assert_eq!(d.truth(30.0).sigma, None);
        // IDM's equilibrium gap at 25 m/s with SUMO's defaults: (2.5 + 25) / sqrt(1 - (25/30)^4).
        let g = d.gap_model(30.0).equilibrium_gap(25.0).unwrap();
        let want = (2.5 + 25.0 * 1.0) / (1.0 - (25.0f64 / 30.0).powi(4)).sqrt();
        assert!((g - want).abs() < 1e-9, "{g} {want}");
        let k = DriverType {
            model: "Krauss".into(),
            ..DriverType::default()
        };
        let kd = DrawnDriver::draw(&[k], 0.0, &mut rng);
        assert_eq!(kd.gap_model(30.0).equilibrium_gap(25.0), Some(2.5 + 25.0));
        assert_eq!(kd.truth(30.0).sigma, Some(0.5));
        assert!(
            kd.vtype("T", 4.5, 1.8)
                .attrs
                .iter()
                .any(|(n, _)| n == "sigma")
        );
    }

    #[test]
    fn sigma_is_written_for_the_models_of_the_table_that_read_it() {
        let from_table: Vec<&str> = crate::config::CAR_FOLLOWING_MODELS
            .iter()
            .filter(|m| m.uses_sigma())
            .map(|m| m.name)
            .collect();
        assert_eq!(from_table, SIGMA_MODELS);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        for model in crate::config::MODELS {
            let d = DriverType {
                model: model.to_string(),
                ..DriverType::default()
            };
            let drawn = DrawnDriver::draw(&[d], 0.5, &mut rng);
            let written = drawn
                .vtype("T", 4.5, 1.8)
                .attrs
                .iter()
                .any(|(n, _)| n == "sigma");
            let reads = SIGMA_MODELS.contains(model);
            assert_eq!(written, reads, "{model}");
            assert_eq!(drawn.truth(30.0).sigma, reads.then_some(0.5), "{model}");
        }
    }
}
