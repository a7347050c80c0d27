//! An acceleration lane: the ego's lane running on beside T's from the merge point (`s = 0`)
//! to an end, where the ego must have changed into T's lane or stop. Three rules live here,
//! shared by every world that has such a lane and by the planner's model of it, so that the
//! world and the model agree on what the lane's end does:
//!
//! - *the end is a wall*: the ego's front never passes [`AccelerationLane::end_s`] while the
//!   ego is on the lane ([`AccelerationLane::wall_speed`]); nothing moves it across;
//! - *the lane-end guard*: the last-resort braking that stops the ego before the end once
//!   braking at `b_hard` after a reaction time would no longer do
//!   ([`AccelerationLane::guard_decel`]), the acceleration lane's counterpart of the safety
//!   layer;
//! - *gap acceptance* ([`gap_accepted`]): MOBIL's safety criterion (Kesting, Treiber and
//!   Helbing, "General lane-changing model MOBIL for car-following models", Transportation
//!   Research Record 1999, 2007): a lane change is safe when neither the car that would
//!   follow the ego in the target lane nor the ego itself would have to brake harder than
//!   `b_safe`. A world may change lanes by its own rules (SUMO's lane-change model does);
//!   this is the planner's model of when a gap is taken.

use crate::idm::{IdmParams, Leader};
use crate::vehicle::Lon;

/// Distance the lane-end guard keeps between the ego's front and the lane's end, m.
pub const END_MARGIN: f64 = 0.5;

/// An ego slower than this, m/s, stands still (a failed merge when it stands at the end).
pub const STANDSTILL_SPEED: f64 = 0.1;

/// The hardest braking the lane-end guard asks for, m/s^2: 1 g, about what tyres on dry
/// asphalt give. An ego that even this does not stop in time is held by the wall.
pub const MAX_BRAKE: f64 = 9.81;

/// An acceleration lane from the merge point to its end.
///
/// # Example
/// ```
/// use traffic::accel_lane::AccelerationLane;
/// let lane = AccelerationLane { end_s: 200.0 };
/// // An ego (4.5 m long) at s = 150 m, 20 m/s: 47.75 m of room to the end.
/// assert_eq!(lane.room(150.0, 2.25), 47.75);
/// // Stopping at the margin needs 20^2 / (2 47.25) = 4.2 m/s^2: not the guard's yet.
/// assert_eq!(lane.guard_decel(150.0, 20.0, 2.25, 6.0), None);
/// // 15 m later: 20^2 / (2 32.25) = 6.2 m/s^2.
/// let b = lane.guard_decel(165.0, 20.0, 2.25, 6.0).unwrap();
/// assert!((b - 400.0 / 64.5).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccelerationLane {
    /// Path coordinate of the lane's end, m: the ego's front bumper stops before it.
    pub end_s: f64,
}

impl AccelerationLane {
    /// Room from the front bumper of an ego with centre `s` and half length `half_length`
    /// to the end, m (negative past it).
    #[inline]
    pub fn room(&self, s: f64, half_length: f64) -> f64 {
        self.end_s - s - half_length
    }

    /// The lane-end guard's deceleration for an ego at centre `s` with speed `v`, m/s^2
    /// (positive), or `None` while the ego need not brake for the end.
    ///
    /// With `d` the room to the end less [`END_MARGIN`], the constant deceleration that
    /// stops the front at the margin is `v^2 / (2 d)`. The guard brakes at it once it
    /// reaches `b_hard`: before that a softer stop is still possible, and it is the
    /// planner's to plan. Braking at it keeps it constant (it rises when the braking lags),
    /// so the guard, once engaged, holds on to the stop, and a last-resort stop is always a
    /// hard one. It asks for at most [`MAX_BRAKE`].
    #[inline]
    pub fn guard_decel(&self, s: f64, v: f64, half_length: f64, b_hard: f64) -> Option<f64> {
        if v <= 0.0 {
            return None;
        }
        let d = self.room(s, half_length) - END_MARGIN;
        let need = if d > 0.0 {
            v * v / (2.0 * d)
        } else {
            f64::INFINITY
        };
        (need >= b_hard).then_some(need.min(MAX_BRAKE))
    }

    /// The highest speed at which an ego whose centre is at `s` may move for `dt` without
    /// its front passing the end: the wall. A step whose speed exceeds it ends against
    /// the wall, at a standstill.
    ///
    /// # Example
    /// ```
    /// use traffic::accel_lane::AccelerationLane;
    /// let lane = AccelerationLane { end_s: 200.0 };
    /// assert_eq!(lane.wall_speed(190.0, 2.25, 0.5), (200.0 - 192.25) / 0.5);
    /// assert_eq!(lane.wall_speed(198.0, 2.25, 0.5), 0.0);
    /// ```
    #[inline]
    pub fn wall_speed(&self, s: f64, half_length: f64, dt: f64) -> f64 {
        (self.room(s, half_length) / dt).max(0.0)
    }

    /// Whether an ego at centre `s` with speed `v` stands at the end: still (below
    /// [`STANDSTILL_SPEED`]) with at most [`END_MARGIN`] plus 1 m of room left. An ego
    /// that stands there has failed to merge.
    #[inline]
    pub fn stands_at_end(&self, s: f64, v: f64, half_length: f64) -> bool {
        v < STANDSTILL_SPEED && self.room(s, half_length) <= END_MARGIN + 1.0
    }
}

/// MOBIL's safety criterion for the ego changing from the acceleration lane into T's lane:
/// the new follower (`follower`: its state and IDM parameters, if a car would follow the
/// ego) must not brake harder than `b_safe` behind the ego, nor the ego (driven by
/// `ego_idm`) behind its new leader (`leader`), and neither gap may be closed (bumper
/// gaps: centre distance less `length`).
///
/// # Example
/// ```
/// use traffic::accel_lane::gap_accepted;
/// use traffic::idm::IdmParams;
/// use traffic::vehicle::Lon;
/// let idm = IdmParams::default(); // v0 30, T 1.5 s, s0 2 m, a 2, b 2
/// let ego = Lon { s: 100.0, v: 24.0, a: 0.0 };
/// let t = |s: f64| Lon { s, v: 24.0, a: 0.0 };
/// // T 24 m behind at the same speed: behind the ego T would brake at 6.4 m/s^2: refused.
/// assert!(!gap_accepted(&ego, Some((t(76.0), &idm)), None, &idm, 4.5, 4.0));
/// // T 60 m behind: it would still accelerate (0.24 m/s^2); accepted.
/// assert!(gap_accepted(&ego, Some((t(40.0), &idm)), None, &idm, 4.5, 4.0));
/// // Overlapping T: refused whatever b_safe.
/// assert!(!gap_accepted(&ego, Some((t(97.0), &idm)), None, &idm, 4.5, 100.0));
/// ```
#[inline]
pub fn gap_accepted(
    ego: &Lon,
    follower: Option<(Lon, &IdmParams)>,
    leader: Option<Lon>,
    ego_idm: &IdmParams,
    length: f64,
    b_safe: f64,
) -> bool {
    if let Some((f, idm)) = follower {
        let gap = ego.s - f.s - length;
        if gap <= 0.0 || idm.accel(f.v, Some(Leader { gap, v: ego.v })) < -b_safe {
            return false;
        }
    }
    if let Some(l) = leader {
        let gap = l.s - ego.s - length;
        if gap <= 0.0 || ego_idm.accel(ego.v, Some(Leader { gap, v: l.v })) < -b_safe {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The guard's stop, stepped as the planner's model steps the ego (explicit Euler,
    /// braking held at the guard's rate from each step's start): the front comes to rest
    /// before the end and within the reaction distance of the margin, and the braking never
    /// falls below b_hard once engaged.
    #[test]
    fn guard_stops_before_the_end() {
        let lane = AccelerationLane { end_s: 200.0 };
        let (half, b, dt) = (2.25, 6.0, 0.2);
        for v0 in [5.0, 15.0, 25.0, 35.0] {
            let (mut s, mut v) = (0.0, v0);
            let mut engaged = false;
            for _ in 0..2000 {
                let a = match lane.guard_decel(s, v, half, b) {
                    Some(d) => {
                        assert!((b..=MAX_BRAKE).contains(&d));
                        engaged = true;
                        -d
                    }
                    None => {
                        assert!(!engaged || v == 0.0, "released at v = {v}");
                        0.0
                    }
                };
                let v_next = (v + a * dt).max(0.0);
                let step = v.min(lane.wall_speed(s, half, dt));
                s += step * dt;
                v = v_next.min(lane.wall_speed(s, half, dt));
                if v == 0.0 {
                    break;
                }
            }
            let room = lane.room(s, half);
            assert!(
                v == 0.0 && (0.0..=END_MARGIN + 1e-9).contains(&room),
                "{v0}: {room}"
            );
            assert!(lane.stands_at_end(s, v, half));
        }
    }

    #[test]
    fn gap_acceptance_by_hand() {
        let idm = IdmParams::default();
        let ego = Lon {
            s: 100.0,
            v: 20.0,
            a: 0.0,
        };
        // T 30 m behind (bumper gap 25.5 m) at 25 m/s: s* = 2 + 25 * 1.5 + 25 * 5 / (2 * 2)
        // = 70.75 m; a = 2 (1 - (25/30)^4 - (70.75/25.5)^2) = -14.2 m/s^2, clamped at the
        // IDM's b_max = 8: refused.
        let t = Lon {
            s: 70.0,
            v: 25.0,
            a: 0.0,
        };
        let s_star: f64 = 2.0 + 25.0 * 1.5 + 25.0 * 5.0 / 4.0;
        let a = 2.0 * (1.0 - (25.0f64 / 30.0).powi(4) - (s_star / 25.5).powi(2));
        assert!(a < -14.0);
        let a = a.max(-idm.b_max);
        assert!((idm.accel(25.0, Some(Leader { gap: 25.5, v: 20.0 })) - a).abs() < 1e-12);
        assert!(!gap_accepted(&ego, Some((t, &idm)), None, &idm, 4.5, 4.0));
        assert!(gap_accepted(
            &ego,
            Some((t, &idm)),
            None,
            &idm,
            4.5,
            -a + 1e-9
        ));
        // No follower, leader L 40 m ahead at 25 m/s: the ego accelerates; accepted. L 5 m
        // ahead (bumper gap 0.5 m): refused.
        let l = |s: f64| Lon { s, v: 25.0, a: 0.0 };
        assert!(gap_accepted(&ego, None, Some(l(140.0)), &idm, 4.5, 4.0));
        assert!(!gap_accepted(&ego, None, Some(l(105.0)), &idm, 4.5, 4.0));
        assert!(gap_accepted(&ego, None, None, &idm, 4.5, 0.0));
    }
}
