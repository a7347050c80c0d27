//! The sensor: turns the true state into a noisy observation. Gaussian noise is added to
//! each vehicle's path coordinate (along-track position, std `position_std`) and speed
//! (std `speed_std`); `(x, y, heading)` are then the road's pose at the noisy path
//! coordinate, so an observation always lies on its lane. Observed speeds are clamped at 0
//! (a speedometer does not read negative) so that observations are physical and NaN-free.
//! The ego's own accelerations (actual and commanded) are reported exactly.
//! Exactly six normal draws per observation (s and v of E, T, L in that order) when the
//! sensor is on, none when off, so that sensor streams stay aligned across strategies.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::accel_lane::AccelerationLane;
use crate::config::SensorConfig;
use crate::road::{Lane, Pose, Road};
use crate::scene::Scene;
use crate::vehicle::{Lon, VehicleState};

/// One observed vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObservedVehicle {
    /// Path coordinate (merge point at 0), m.
    pub s: f64,
    /// x in m.
    pub x: f64,
    /// y in m.
    pub y: f64,
    /// Heading in rad.
    pub heading: f64,
    /// Speed in m/s (>= 0).
    pub v: f64,
}

/// What the ego perceives at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Time in s.
    pub time: f64,
    /// The ego (noisy position and speed).
    pub ego: ObservedVehicle,
    /// The ego's actual acceleration (exact).
    pub ego_accel: f64,
    /// The ego's commanded acceleration, the state jerk integrates (exact).
    pub ego_accel_cmd: f64,
    /// The trailing vehicle.
    pub trailing: ObservedVehicle,
    /// The lead vehicle.
    pub lead: ObservedVehicle,
    /// The acceleration lane the ego is on, while its lane runs on beside the main lane
    /// past the merge point and it has not changed into the main lane yet: `Some` on the
    /// ramp and on the acceleration lane, `None` from the lane change on (exact: the ego
    /// knows its own lane and the map where it ends). The models then predict the ego
    /// beside T past the merge point, not in T's lane, and stopping at the lane's end.
    /// Always `None` on the built-in road, where the merge lane joins the main lane at the
    /// merge point.
    pub ego_accel_lane: Option<AccelerationLane>,
}

impl Observation {
    /// The observation as a planner scene: path coordinates and speeds, the ego's
    /// commanded acceleration, T's and L's accelerations 0 (the model recomputes T's).
    pub fn to_scene(&self) -> Scene {
        Scene {
            ego: Lon {
                s: self.ego.s,
                v: self.ego.v,
                a: self.ego_accel_cmd,
            },
            trailing: Lon {
                s: self.trailing.s,
                v: self.trailing.v,
                a: 0.0,
            },
            lead: Lon {
                s: self.lead.s,
                v: self.lead.v,
                a: 0.0,
            },
        }
    }
}

/// The sensor model.
///
/// # Example
/// ```
/// use rand::SeedableRng;
/// use traffic::config::SensorConfig;
/// use traffic::road::{Lane, Road, RoadConfig};
/// use traffic::sensor::Sensor;
/// use traffic::vehicle::VehicleState;
/// let road = Road::new(&RoadConfig::default()).unwrap();
/// let e = VehicleState::on_road(&road, Lane::Merge, -140.0, 20.0, 0.0);
/// let t = VehicleState::on_road(&road, Lane::Main, -180.0, 25.0, 0.0);
/// let l = VehicleState::on_road(&road, Lane::Main, -120.0, 25.0, 0.0);
/// let off = Sensor::new(SensorConfig { enabled: false, ..SensorConfig::default() });
/// let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0);
/// let o = off.observe(&road, 0.0, &e, 0.0, &t, &l, &mut rng);
/// assert_eq!((o.ego.s, o.ego.x, o.trailing.v), (e.s, e.x, t.v));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensor {
    cfg: SensorConfig,
}

impl Sensor {
    /// A sensor with the given noise.
    pub fn new(cfg: SensorConfig) -> Self {
        Self { cfg }
    }

    fn one<R: Rng + ?Sized>(
        &self,
        pose: &impl Fn(Lane, f64) -> Pose,
        lane: Lane,
        s: f64,
        v: f64,
        rng: &mut R,
    ) -> ObservedVehicle {
        let (s, v) = if self.cfg.enabled {
            let ns: f64 = StandardNormal.sample(rng);
            let nv: f64 = StandardNormal.sample(rng);
            (
                s + self.cfg.position_std * ns,
                (v + self.cfg.speed_std * nv).max(0.0),
            )
        } else {
            (s, v)
        };
        let p = pose(lane, s);
        ObservedVehicle {
            s,
            x: p.x,
            y: p.y,
            heading: p.heading,
            v,
        }
    }

    /// Observes the three vehicles at `time`.
    #[allow(clippy::too_many_arguments)]
    pub fn observe<R: Rng + ?Sized>(
        &self,
        road: &Road,
        time: f64,
        ego: &VehicleState,
        ego_accel_cmd: f64,
        trailing: &VehicleState,
        lead: &VehicleState,
        rng: &mut R,
    ) -> Observation {
        self.observe_on(
            |lane, s| road.pose(lane, s),
            time,
            ego,
            ego_accel_cmd,
            trailing,
            lead,
            rng,
        )
    }

    /// [`Sensor::observe`] on another world's road: `pose(lane, s)` gives the pose at path
    /// coordinate `s` of `lane` (the same noise and draws; only the poses differ).
    #[allow(clippy::too_many_arguments)]
    pub fn observe_on<R: Rng + ?Sized>(
        &self,
        pose: impl Fn(Lane, f64) -> Pose,
        time: f64,
        ego: &VehicleState,
        ego_accel_cmd: f64,
        trailing: &VehicleState,
        lead: &VehicleState,
        rng: &mut R,
    ) -> Observation {
        Observation {
            time,
            ego: self.one(&pose, ego.lane, ego.s, ego.v, rng),
            ego_accel: ego.a,
            ego_accel_cmd,
            trailing: self.one(&pose, trailing.lane, trailing.s, trailing.v, rng),
            lead: self.one(&pose, lead.lane, lead.s, lead.v, rng),
            ego_accel_lane: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::road::RoadConfig;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn noise_has_configured_spread_and_stays_on_lane() {
        let road = Road::new(&RoadConfig::default()).unwrap();
        let sensor = Sensor::new(SensorConfig::default());
        let e = VehicleState::on_road(&road, Lane::Merge, -140.0, 20.0, 0.3);
        let t = VehicleState::on_road(&road, Lane::Main, -180.0, 25.0, 0.0);
        let l = VehicleState::on_road(&road, Lane::Main, -120.0, 0.0, 0.0);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let n = 40_000;
        let (mut se, mut se2, mut vt, mut vt2) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..n {
            let o = sensor.observe(&road, 0.0, &e, 0.1, &t, &l, &mut rng);
            let de = o.ego.s - e.s;
            se += de;
            se2 += de * de;
            let dv = o.trailing.v - t.v;
            vt += dv;
            vt2 += dv * dv;
            assert!(o.lead.v >= 0.0);
            let p = road.pose(Lane::Merge, o.ego.s);
            assert_eq!((o.ego.x, o.ego.y), (p.x, p.y));
            assert_eq!(o.trailing.y, 0.0);
            assert_eq!((o.ego_accel, o.ego_accel_cmd), (0.3, 0.1));
        }
        let nf = n as f64;
        let sd_s = (se2 / nf - (se / nf).powi(2)).sqrt();
        let sd_v = (vt2 / nf - (vt / nf).powi(2)).sqrt();
        // sd of an sd estimate over 4e4 draws ~ 0.35 %: 3 % is generous but catches a wrong scale.
        assert!((sd_s / 0.3 - 1.0).abs() < 0.03, "{sd_s}");
        assert!((sd_v / 0.2 - 1.0).abs() < 0.03, "{sd_v}");
    }
}
