//! Per-trial metrics: hard-brake events (when, which vehicle), collision, minimum
//! projected TTC between ego and trailing car, time to merge, the ego's maximum |a| and
//! |j|, and the discounted and undiscounted return under the paper's reward. Also the
//! Wilson score interval used to report rates.
//!
//! Definitions as implemented:
//! - *hard brake*: the E-T centre distance fell below `d_safety` at some world step
//!   (with the safety layer on, exactly when the layer fired); `safety_events` lists each
//!   firing of the layer with its braking vehicle, start and end time.
//! - *projected TTC*: on the main-lane projection, `gap = |s_E - s_T| - length`; `gap / (v_behind - v_front)`
//!   while closing, infinite otherwise, 0 when the projections overlap.
//! - *time to merge*: first time the ego's path coordinate reaches 0 (linear interpolation
//!   inside the world step).
//! - *max |a|*, *max |j|*: of the ego's actual acceleration and its finite-difference rate
//!   of change over world steps (so a safety-layer onset shows up as a jerk spike).
//! - *return*: `sum_k gamma^k R(s_{k+1})` over planner steps `k`, R evaluated on the true
//!   state at the end of each planner step (actual ego acceleration), and the plain sum.

use serde::{Deserialize, Serialize};

use crate::snapshot::Snapshot;
use crate::vehicle::VehicleId;

/// Time to collision from a bumper gap and two speeds: `gap / (v_behind - v_front)` while
/// closing, infinite otherwise; 0 when `gap <= 0`.
///
/// # Example
/// ```
/// use traffic::metrics::ttc;
/// assert_eq!(ttc(30.0, 25.0, 20.0), 6.0);
/// assert_eq!(ttc(30.0, 20.0, 20.0), f64::INFINITY);
/// ```
#[inline]
pub fn ttc(gap: f64, v_behind: f64, v_front: f64) -> f64 {
    if gap <= 0.0 {
        return 0.0;
    }
    let closing = v_behind - v_front;
    if closing > 0.0 {
        gap / closing
    } else {
        f64::INFINITY
    }
}

/// TTC between ego and trailing car projected onto the main lane (path coordinates).
#[inline]
pub fn projected_ttc(s_e: f64, v_e: f64, s_t: f64, v_t: f64, length: f64) -> f64 {
    let gap = (s_e - s_t).abs() - length;
    if s_e >= s_t {
        ttc(gap, v_t, v_e)
    } else {
        ttc(gap, v_e, v_t)
    }
}

/// The standard normal 97.5 % quantile, for two-sided 95 % intervals.
pub const Z95: f64 = 1.959_963_984_540_054;

/// Wilson score interval (Wilson 1927; Newcombe 1998, method 3) for `k` successes in `n`
/// trials at normal quantile `z` ([`Z95`] for 95 %). Unlike the Wald interval it stays inside
/// [0, 1] and is not degenerate at 0 % or 100 %; `n = 0` gives the uninformative (0, 1).
///
/// # Example
/// ```
/// use traffic::metrics::{Z95, wilson_interval};
/// let (lo, hi) = wilson_interval(0, 200, Z95);
/// assert_eq!(lo, 0.0);
/// assert!((hi - 0.01884).abs() < 1e-4);
/// ```
pub fn wilson_interval(k: u64, n: u64, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let n_f = n as f64;
    let p = k.min(n) as f64 / n_f;
    let z2 = z * z;
    let denom = 1.0 + z2 / n_f;
    let centre = (p + z2 / (2.0 * n_f)) / denom;
    let half = z / denom * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt();
    // At 0 and n the closed forms are exactly 0 and 1; rounding must not move them.
    let lo = if k == 0 { 0.0 } else { centre - half };
    let hi = if k >= n { 1.0 } else { centre + half };
    (lo.max(0.0), hi.min(1.0))
}

/// One firing of the safety layer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HardBrakeEvent {
    /// The vehicle that braked (the one behind in projected order).
    pub vehicle: VehicleId,
    /// Time the braking started, in s.
    pub start: f64,
    /// Time it ended (distance reopened), `None` if still braking at the end.
    pub end: Option<f64>,
    /// Smallest E-T centre distance during the event, in m.
    pub min_distance: f64,
}

/// The first collision.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CollisionEvent {
    /// Time in s.
    pub time: f64,
    /// One vehicle involved.
    pub first: VehicleId,
    /// The other.
    pub second: VehicleId,
}

/// Why a trial ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Termination {
    /// The ego reached `end_past_merge` past the merge point.
    PastMerge,
    /// The time limit was reached.
    TimeLimit,
    /// A collision happened (with `terminate_on_collision`).
    Collision,
}

/// The metrics of one trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialMetrics {
    /// The E-T distance fell below `d_safety` at some world step.
    pub hard_brake: bool,
    /// First time it did.
    pub first_hard_brake_time: Option<f64>,
    /// Firings of the safety layer.
    pub safety_events: Vec<HardBrakeEvent>,
    /// The first collision, if any.
    pub collision: Option<CollisionEvent>,
    /// Minimum projected E-T TTC in s (infinite if never closing).
    pub min_ttc: f64,
    /// Minimum E-T centre distance in m.
    pub min_distance: f64,
    /// Time until the ego reached the merge point, if it did.
    pub time_to_merge: Option<f64>,
    /// Maximum |a| of the ego's actual acceleration in m/s^2.
    pub max_abs_accel: f64,
    /// Maximum |j| of the ego (finite differences over world steps) in m/s^3.
    pub max_abs_jerk: f64,
    /// Discounted return.
    pub discounted_return: f64,
    /// Undiscounted return.
    pub undiscounted_return: f64,
    /// Planner steps taken.
    pub planner_steps: usize,
    /// Simulated time in s.
    pub duration: f64,
    /// Why the trial ended, `None` if it has not.
    pub termination: Option<Termination>,
}

/// Accumulates [`TrialMetrics`] from world snapshots. The world owns one and feeds it;
/// it is public so that other loops can record the same metrics.
#[derive(Debug, Clone, PartialEq)]
pub struct MetricsRecorder {
    d_safety: f64,
    discount: f64,
    length: f64,
    weight: f64,
    m: TrialMetrics,
}

impl MetricsRecorder {
    /// A recorder for threshold `d_safety`, discount `discount` and vehicle `length`.
    pub fn new(d_safety: f64, discount: f64, length: f64) -> Self {
        Self {
            d_safety,
            discount,
            length,
            weight: 1.0,
            m: TrialMetrics {
                hard_brake: false,
                first_hard_brake_time: None,
                safety_events: Vec::new(),
                collision: None,
                min_ttc: f64::INFINITY,
                min_distance: f64::INFINITY,
                time_to_merge: None,
                max_abs_accel: 0.0,
                max_abs_jerk: 0.0,
                discounted_return: 0.0,
                undiscounted_return: 0.0,
                planner_steps: 0,
                duration: 0.0,
                termination: None,
            },
        }
    }

    fn observe_state(&mut self, s: &Snapshot) {
        let m = &mut self.m;
        m.min_distance = m.min_distance.min(s.distance_et);
        if s.distance_et < self.d_safety && !m.hard_brake {
            m.hard_brake = true;
            m.first_hard_brake_time = Some(s.time);
        }
        let t = projected_ttc(s.ego.s, s.ego.v, s.trailing.s, s.trailing.v, self.length);
        m.min_ttc = m.min_ttc.min(t);
        m.max_abs_accel = m.max_abs_accel.max(s.ego.a.abs());
        if let (None, Some((first, second))) = (m.collision, s.collision) {
            m.collision = Some(CollisionEvent {
                time: s.time,
                first,
                second,
            });
        }
        m.duration = s.time;
    }

    /// Records the initial state.
    pub fn record_initial(&mut self, s: &Snapshot) {
        self.observe_state(s);
        if s.ego.s >= 0.0 && self.m.time_to_merge.is_none() {
            self.m.time_to_merge = Some(s.time);
        }
    }

    /// Records one world step from `prev` to `next` (`next.safety` is the layer's state
    /// during that step).
    pub fn record_step(&mut self, prev: &Snapshot, next: &Snapshot) {
        self.observe_state(next);
        let dt = next.time - prev.time;
        if dt > 0.0 {
            let j = (next.ego.a - prev.ego.a).abs() / dt;
            self.m.max_abs_jerk = self.m.max_abs_jerk.max(j);
        }
        if self.m.time_to_merge.is_none() && prev.ego.s < 0.0 && next.ego.s >= 0.0 {
            let frac = -prev.ego.s / (next.ego.s - prev.ego.s);
            self.m.time_to_merge = Some(prev.time + frac * dt);
        }
        let events = &mut self.m.safety_events;
        match (prev.safety, next.safety) {
            (Some(a), Some(b)) if a == b => {
                if let Some(last) = events.last_mut() {
                    last.min_distance = last.min_distance.min(next.distance_et);
                }
            }
            (_, Some(v)) => {
                if let Some(last) = events.last_mut().filter(|e| e.end.is_none()) {
                    last.end = Some(prev.time);
                }
                events.push(HardBrakeEvent {
                    vehicle: v,
                    start: prev.time,
                    end: None,
                    min_distance: prev.distance_et.min(next.distance_et),
                });
            }
            (Some(_), None) => {
                if let Some(last) = events.last_mut().filter(|e| e.end.is_none()) {
                    last.end = Some(prev.time);
                }
            }
            (None, None) => {}
        }
    }

    /// Records the reward of one planner step.
    pub fn record_reward(&mut self, r: f64) {
        self.m.discounted_return += self.weight * r;
        self.m.undiscounted_return += r;
        self.weight *= self.discount;
        self.m.planner_steps += 1;
    }

    /// Records the end of the trial.
    pub fn record_termination(&mut self, t: Termination) {
        self.m.termination = Some(t);
    }

    /// The metrics so far.
    pub fn metrics(&self) -> &TrialMetrics {
        &self.m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ttc_closing_opening_equal() {
        // Ego ahead at -100 (20 m/s), T at -140 (25 m/s): gap 40 - 4.5 = 35.5, closing 5.
        assert_eq!(projected_ttc(-100.0, 20.0, -140.0, 25.0, 4.5), 35.5 / 5.0);
        // Opening (T slower).
        assert_eq!(
            projected_ttc(-100.0, 20.0, -140.0, 15.0, 4.5),
            f64::INFINITY
        );
        // Equal speeds.
        assert_eq!(
            projected_ttc(-100.0, 20.0, -140.0, 20.0, 4.5),
            f64::INFINITY
        );
        // Ego behind and faster: closing 3 over gap 10 - 4.5.
        assert_eq!(projected_ttc(-50.0, 28.0, -40.0, 25.0, 4.5), 5.5 / 3.0);
        // Overlapping projections.
        assert_eq!(projected_ttc(-50.0, 20.0, -47.0, 25.0, 4.5), 0.0);
    }

    #[test]
    fn wilson_matches_hand_values() {
        // k = 10, n = 200, z = 1.96: p = 0.05, centre = (0.05 + 3.8416/400) / (1 + 3.8416/200)
        let z: f64 = 1.96;
        let (n, p) = (200.0f64, 0.05f64);
        let denom = 1.0 + z * z / n;
        let centre = (p + z * z / (2.0 * n)) / denom;
        let half = z / denom * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
        let (lo, hi) = wilson_interval(10, 200, z);
        assert!((lo - (centre - half)).abs() < 1e-15 && (hi - (centre + half)).abs() < 1e-15);
        // Published value (e.g. Newcombe 1998, 81/263): 0.2553 to 0.3662.
        let (lo, hi) = wilson_interval(81, 263, 1.959964);
        assert!(
            (lo - 0.2553).abs() < 5e-4 && (hi - 0.3662).abs() < 5e-4,
            "{lo} {hi}"
        );
        assert_eq!(wilson_interval(200, 200, 1.96).1, 1.0);
    }
}
