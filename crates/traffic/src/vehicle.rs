//! Vehicle states and the longitudinal integrators shared by the world and the planner's
//! model: the main-lane point mass and the jerk-driven ego.
//!
//! Point mass (the paper, section III-C): `v' = v + a dt`, `x' = x + v dt + a dt^2 / 2`.
//! A vehicle stops rather than reverses: if `v + a dt < 0` it stops after `v / |a|` and its
//! position advances by the stopping distance `v^2 / (2 |a|)`.
//!
//! Ego (the paper's explicit Euler): `a' = clamp(a + j dt, a_min, a_max)`,
//! `v' = max(0, v + a dt)`, `s' = s + v dt`, each right-hand side using the values at the
//! start of the step. Positions therefore never go backwards and speeds never go negative.

use serde::{Deserialize, Serialize};

use crate::road::{Lane, Road};

/// Longitudinal state along a path: path coordinate (signed distance to the merge point,
/// see [`crate::road`]), speed and acceleration.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Lon {
    /// Path coordinate s in m (merge point at 0).
    pub s: f64,
    /// Speed in m/s, never negative.
    pub v: f64,
    /// Acceleration in m/s^2 (for the ego: the commanded acceleration that jerk integrates).
    pub a: f64,
}

impl Lon {
    /// Its position and speed.
    #[inline(always)]
    pub fn path_state(self) -> PathState {
        PathState {
            s: self.s,
            v: self.v,
        }
    }
}

/// Where a vehicle is on its path and how fast it goes: what the C-IDM rule
/// ([`crate::cidm`]) and the projected TTC ([`crate::metrics::projected_ttc`]) read of the
/// ego and of T. A named pair, so that functions of both vehicles cannot take one's
/// position for the other's speed; they take the ego's first, then T's.
///
/// # Example
/// ```
/// use traffic::cidm::{YieldDecision, decide};
/// use traffic::vehicle::{Lon, PathState};
/// let ego = PathState { s: -140.0, v: 20.0 };
/// assert_eq!(Lon { s: -140.0, v: 20.0, a: 0.5 }.path_state(), ego);
/// let trailing = PathState { s: -181.25, v: 25.0 };
/// assert_eq!(decide(1.0, ego, trailing), YieldDecision::Yield);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PathState {
    /// Path coordinate s in m (merge point at 0; for the ego, its projection on the main
    /// lane).
    pub s: f64,
    /// Speed in m/s.
    pub v: f64,
}

/// One point-mass step of a main-lane vehicle under constant acceleration `a` over `dt`.
/// Returns `Lon { s', v', a }`.
///
/// # Example
/// ```
/// use traffic::vehicle::{point_mass_step, Lon};
/// let n = point_mass_step(Lon { s: 0.0, v: 10.0, a: 0.0 }, 1.0, 0.2);
/// assert_eq!((n.s, n.v), (0.0 + 10.0 * 0.2 + 0.5 * 0.04, 10.0 + 0.2));
/// // Braking to a stop inside the step: stops at v^2 / (2 b), does not reverse.
/// let n = point_mass_step(Lon { s: 0.0, v: 1.0, a: 0.0 }, -8.0, 0.2);
/// assert_eq!((n.s, n.v), (1.0 / 16.0, 0.0));
/// ```
#[inline]
pub fn point_mass_step(x: Lon, a: f64, dt: f64) -> Lon {
    let v = x.v + a * dt;
    if v >= 0.0 {
        Lon {
            s: x.s + x.v * dt + 0.5 * a * dt * dt,
            v,
            a,
        }
    } else {
        // Only reachable with a < 0 (v >= 0 at the start).
        Lon {
            s: x.s + x.v * x.v / (-2.0 * a),
            v: 0.0,
            a,
        }
    }
}

/// Ego limits: jerk and commanded-acceleration bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EgoLimits {
    /// Lowest jerk in m/s^3.
    pub jerk_min: f64,
    /// Highest jerk in m/s^3.
    pub jerk_max: f64,
    /// Lowest commanded acceleration in m/s^2.
    pub accel_min: f64,
    /// Highest commanded acceleration in m/s^2.
    pub accel_max: f64,
}

/// One ego step under jerk `j` (clamped to the limits) over `dt`, explicit Euler:
/// `a' = clamp(a + j dt)`, `v' = max(0, v + a dt)`, `s' = s + v dt`.
///
/// # Example
/// ```
/// use traffic::vehicle::{ego_jerk_step, EgoLimits, Lon};
/// let lim = EgoLimits { jerk_min: -0.6, jerk_max: 0.6, accel_min: -8.0, accel_max: 4.0 };
/// let n = ego_jerk_step(Lon { s: -140.0, v: 20.0, a: 1.0 }, 0.6, 0.2, &lim);
/// assert_eq!(n, Lon { s: -140.0 + 20.0 * 0.2, v: 20.0 + 1.0 * 0.2, a: 1.0 + 0.6 * 0.2 });
/// ```
#[inline]
pub fn ego_jerk_step(x: Lon, j: f64, dt: f64, lim: &EgoLimits) -> Lon {
    let j = j.clamp(lim.jerk_min, lim.jerk_max);
    Lon {
        s: x.s + x.v * dt,
        v: (x.v + x.a * dt).max(0.0),
        a: (x.a + j * dt).clamp(lim.accel_min, lim.accel_max),
    }
}

/// Which vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum VehicleId {
    /// The merging ego E.
    Ego,
    /// The trailing main-lane vehicle T.
    Trailing,
    /// The lead main-lane vehicle L.
    Lead,
}

impl VehicleId {
    /// Short lower-case name (`ego`, `trailing`, `lead`).
    pub fn name(self) -> &'static str {
        match self {
            VehicleId::Ego => "ego",
            VehicleId::Trailing => "trailing",
            VehicleId::Lead => "lead",
        }
    }
}

/// Full vehicle state as in the paper, `(x, y, v, a, heading)`, plus its lane and path
/// coordinate (from which `(x, y, heading)` are derived).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VehicleState {
    /// The path the vehicle follows.
    pub lane: Lane,
    /// Path coordinate in m (merge point at 0).
    pub s: f64,
    /// x in m.
    pub x: f64,
    /// y in m.
    pub y: f64,
    /// Heading in rad.
    pub heading: f64,
    /// Speed in m/s.
    pub v: f64,
    /// Acceleration actually applied in m/s^2.
    pub a: f64,
}

impl VehicleState {
    /// State at path coordinate `s` on `lane` with speed `v` and acceleration `a`.
    #[inline]
    pub fn on_road(road: &Road, lane: Lane, s: f64, v: f64, a: f64) -> Self {
        let p = road.pose(lane, s);
        Self {
            lane,
            s,
            x: p.x,
            y: p.y,
            heading: p.heading,
            v,
            a,
        }
    }

    /// Its longitudinal part.
    #[inline]
    pub fn lon(&self) -> Lon {
        Lon {
            s: self.s,
            v: self.v,
            a: self.a,
        }
    }

    /// Its position and speed.
    #[inline]
    pub fn path_state(&self) -> PathState {
        PathState {
            s: self.s,
            v: self.v,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_mass_hand_values() {
        let x = Lon {
            s: -180.0,
            v: 25.0,
            a: 0.0,
        };
        let n = point_mass_step(x, -2.0, 0.05);
        assert_eq!(n.v, 25.0 - 0.1);
        assert!((n.s - (-180.0 + 1.25 - 0.0025)).abs() < 1e-12);
        // Exactly reaching zero speed at the end of the step uses the ordinary formula.
        let n = point_mass_step(
            Lon {
                s: 0.0,
                v: 1.6,
                a: 0.0,
            },
            -8.0,
            0.2,
        );
        assert_eq!(n.v, 0.0);
        assert!((n.s - 0.16).abs() < 1e-15);
        // Stopped with braking: stays.
        let n = point_mass_step(
            Lon {
                s: 3.0,
                v: 0.0,
                a: 0.0,
            },
            -8.0,
            0.2,
        );
        assert_eq!((n.s, n.v), (3.0, 0.0));
    }

    #[test]
    fn ego_step_clamps() {
        let lim = EgoLimits {
            jerk_min: -0.6,
            jerk_max: 0.6,
            accel_min: -8.0,
            accel_max: 4.0,
        };
        let n = ego_jerk_step(
            Lon {
                s: 0.0,
                v: 0.1,
                a: -3.0,
            },
            -5.0,
            0.2,
            &lim,
        );
        assert_eq!(n.v, 0.0);
        assert_eq!(n.a, -3.0 - 0.12);
        assert_eq!(n.s, 0.1 * 0.2);
        let n = ego_jerk_step(
            Lon {
                s: 0.0,
                v: 10.0,
                a: 3.99,
            },
            0.6,
            0.2,
            &lim,
        );
        assert_eq!(n.a, 4.0);
    }
}
