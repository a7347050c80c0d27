//! Per-trial metrics: hard-brake events (when, which vehicle), collision, minimum TTC of
//! the ego in the main lane (and the older all-trial projected E-T variant), time to merge,
//! the ego's maximum |a| and |j|, and the discounted and undiscounted return under the
//! paper's reward. Also the Wilson score interval used to report rates.
//!
//! Definitions as implemented:
//! - *close approach* (the paper's hard-brake indicator, its Table II): the E-T centre
//!   distance fell below `d_safety` at some world step (with the safety layer on, exactly
//!   when the layer fired); `safety_events` lists each firing of the layer with its braking
//!   vehicle, start and end time. On a road with an acceleration lane
//!   ([`MetricsRecorder::with_acceleration_lane`]) only while the ego is in T's lane: before
//!   its lane change the ego drives one lane beside T, and T passing it there is closeness,
//!   not a conflict. Where the merge lane joins the main lane directly (the built-in road)
//!   the two converge and every approach counts.
//! - *hard brake* (the paper's words: "an uncomfortably abrupt deceleration that can be
//!   applied to prevent a collision"): a main-lane driver decelerated at `b_hard` or harder
//!   during a world step *because of the ego*: T's acceleration was at most `-b_hard` while
//!   its acceleration without the ego ([`Snapshot::trailing_accel_free`]) was above it, or
//!   the safety layer braked T. L drives at constant speed in every world and never
//!   brakes. A deceleration, not a distance: an ego that merges behind a faster T closes
//!   in on nobody, however near the gap it takes.
//! - *failed merge*: on a road with an acceleration lane, the ego stood still at the lane's
//!   end before it changed lanes ([`AccelerationLane::stands_at_end`]).
//! - *projected TTC* of two vehicles on the main-lane projection:
//!   `gap = |s_a - s_b| - length`; `gap / (v_behind - v_front)` while closing, infinite
//!   otherwise, 0 when the projections overlap.
//! - *minimum TTC* (`min_ttc`, the reported one): the minimum of [`lane_ttc`] over the
//!   world steps from the first one at which the ego shares the main lane (its footprint
//!   overlaps the main-lane vehicles' laterally, `|y_E| < width`, or it has passed the
//!   merge point) to the end of the trial. `lane_ttc` is the projected TTC between the ego
//!   and its neighbours in the lane order: the nearest main-lane vehicle (T or L) behind it
//!   and the nearest ahead of it. On a road with an acceleration lane the window opens with
//!   the ego's lane change. Infinite when nobody closes in that window, and when the
//!   ego never reached the main lane. Before that window the two lanes are apart and the
//!   projected E-T TTC is set by the initial placement (the scenario puts E and T on an
//!   intercept course), not by what the strategy did.
//! - *minimum projected E-T TTC over the whole trial* (`min_ttc_projected_all`, the
//!   definition `min_ttc` had before): from the initial state on, ego and T only. With a
//!   cooperative T its minimum usually falls at t = 0, before any action.
//! - *time to merge*: first time the ego's path coordinate reaches 0 (linear interpolation
//!   inside the world step).
//! - *max |a|*, *max |j|*: of the ego's actual acceleration and its finite-difference rate
//!   of change over world steps (so a safety-layer onset shows up as a jerk spike).
//! - *return*: `sum_k gamma^k R(s_{k+1})` over planner steps `k`, R evaluated on the true
//!   state at the end of each planner step (actual ego acceleration), and the plain sum.

use serde::{Deserialize, Serialize};

pub use crate::accel_lane::AccelerationLane;
use crate::road::Lane;
use crate::snapshot::Snapshot;
use crate::vehicle::{PathState, VehicleId};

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
pub fn projected_ttc(ego: PathState, trailing: PathState, length: f64) -> f64 {
    let gap = (ego.s - trailing.s).abs() - length;
    if ego.s >= trailing.s {
        ttc(gap, trailing.v, ego.v)
    } else {
        ttc(gap, ego.v, trailing.v)
    }
}

/// The ego's TTC in the main lane: the smaller of the projected TTCs to its nearest
/// main-lane neighbour behind (`s <= s_E`) and its nearest neighbour ahead (`s > s_E`) among
/// `main` (each `(s, v)`); infinite when it has none or nobody closes. The positions are path
/// coordinates, so before the merge point this is the TTC of the ego's projection.
///
/// # Example
/// ```
/// use traffic::metrics::lane_ttc;
/// // Ego at 10 m (20 m/s); T behind at -20 m (25 m/s), L ahead at 60 m (25 m/s):
/// // T closes on the ego, (30 - 4.5) / 5 = 5.1 s; the ego does not close on L.
/// assert_eq!(lane_ttc(10.0, 20.0, &[(-20.0, 25.0), (60.0, 25.0)], 4.5), 25.5 / 5.0);
/// ```
pub fn lane_ttc(s_e: f64, v_e: f64, main: &[(f64, f64)], length: f64) -> f64 {
    let behind = main
        .iter()
        .filter(|(s, _)| *s <= s_e)
        .max_by(|a, b| a.0.total_cmp(&b.0));
    let ahead = main
        .iter()
        .filter(|(s, _)| *s > s_e)
        .min_by(|a, b| a.0.total_cmp(&b.0));
    let from_behind = behind.map_or(f64::INFINITY, |&(s, v)| ttc(s_e - s - length, v, v_e));
    let to_ahead = ahead.map_or(f64::INFINITY, |&(s, v)| ttc(s - s_e - length, v_e, v));
    from_behind.min(to_ahead)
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
    /// The E-T distance fell below `d_safety` at some world step while the ego was in T's
    /// lane (the paper's hard-brake indicator).
    pub close_approach: bool,
    /// First time it did.
    pub first_close_approach_time: Option<f64>,
    /// A main-lane driver braked at `b_hard` or harder because of the ego.
    pub hard_brake: bool,
    /// The end of the first world step in which it did, s.
    pub first_hard_brake_time: Option<f64>,
    /// The ego stood still at the end of its acceleration lane before changing lanes.
    pub failed_merge: bool,
    /// Firings of the safety layer.
    pub safety_events: Vec<HardBrakeEvent>,
    /// The first collision, if any.
    pub collision: Option<CollisionEvent>,
    /// Minimum TTC of the ego in the main lane, s ([`lane_ttc`] from the first world step
    /// at which the ego shares the main lane to the end; infinite if nobody closes then or
    /// the ego never got there).
    pub min_ttc: f64,
    /// Time the window of `min_ttc` opened (the ego first shared the main lane), s: the
    /// ego's entry into T's lane, from which the worlds also time the end of the trial
    /// (`world.observe_after_merge`).
    pub ttc_window_start: Option<f64>,
    /// Minimum projected E-T TTC over the whole trial from the initial state, s (infinite if
    /// never closing): the definition `min_ttc` had before, set by the initial placement
    /// in most cooperative trials.
    pub min_ttc_projected_all: f64,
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
    b_hard: f64,
    discount: f64,
    length: f64,
    width: f64,
    acceleration_lane: Option<AccelerationLane>,
    weight: f64,
    m: TrialMetrics,
}

impl MetricsRecorder {
    /// A recorder for the close-approach threshold `d_safety`, the hard-brake deceleration
    /// `b_hard` (m/s^2, positive), discount `discount` and the vehicles' `length` and
    /// `width` (the ego shares the main lane once its lateral offset is below the width).
    pub fn new(d_safety: f64, b_hard: f64, discount: f64, length: f64, width: f64) -> Self {
        Self {
            d_safety,
            b_hard,
            discount,
            length,
            width,
            acceleration_lane: None,
            weight: 1.0,
            m: TrialMetrics {
                close_approach: false,
                first_close_approach_time: None,
                hard_brake: false,
                first_hard_brake_time: None,
                failed_merge: false,
                safety_events: Vec::new(),
                collision: None,
                min_ttc: f64::INFINITY,
                ttc_window_start: None,
                min_ttc_projected_all: f64::INFINITY,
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

    /// The recorder of a road with an acceleration lane beside T's: the close-approach
    /// indicator counts only once the ego is in T's lane ([`Lane::Main`]), the TTC window
    /// opens at the ego's lane change (not when it is merely past the merge point), and an
    /// ego that stands at the lane's end before that is a failed merge.
    ///
    /// # Example
    /// ```
    /// use traffic::metrics::{AccelerationLane, MetricsRecorder};
    /// let lane = AccelerationLane { end_s: 200.0 };
    /// let rec = MetricsRecorder::new(15.0, 6.0, 0.95, 4.5, 1.8).with_acceleration_lane(lane);
    /// assert!(rec.metrics().min_ttc.is_infinite() && !rec.metrics().failed_merge);
    /// ```
    pub fn with_acceleration_lane(mut self, lane: AccelerationLane) -> Self {
        self.acceleration_lane = Some(lane);
        self
    }

    /// Whether the ego is in T's lane (or, on the built-in road, converging on it).
    fn in_t_lane(&self, s: &Snapshot) -> bool {
        self.acceleration_lane.is_none() || s.ego.lane == Lane::Main
    }

    fn observe_state(&mut self, s: &Snapshot) {
        let in_lane = self.in_t_lane(s);
        let half = 0.5 * self.length;
        let m = &mut self.m;
        m.min_distance = m.min_distance.min(s.distance_et);
        if in_lane && s.distance_et < self.d_safety && !m.close_approach {
            m.close_approach = true;
            m.first_close_approach_time = Some(s.time);
        }
        if let Some(lane) = self.acceleration_lane
            && s.ego.lane == Lane::Merge
            && lane.stands_at_end(s.ego.s, s.ego.v, half)
        {
            m.failed_merge = true;
        }
        let t = projected_ttc(s.ego.path_state(), s.trailing.path_state(), self.length);
        m.min_ttc_projected_all = m.min_ttc_projected_all.min(t);
        // The ego's path only ever approaches the main lane, so the window, once open,
        // stays open.
        let shares = if self.acceleration_lane.is_some() {
            s.ego.lane == Lane::Main
        } else {
            s.ego.s >= 0.0 || s.ego.y.abs() < self.width
        };
        if m.ttc_window_start.is_none() && shares {
            m.ttc_window_start = Some(s.time);
        }
        if m.ttc_window_start.is_some() {
            let main = [(s.trailing.s, s.trailing.v), (s.lead.s, s.lead.v)];
            m.min_ttc = m
                .min_ttc
                .min(lane_ttc(s.ego.s, s.ego.v, &main, self.length));
        }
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
        if !self.m.hard_brake && self.ego_braked_trailing(next) {
            self.m.hard_brake = true;
            self.m.first_hard_brake_time = Some(next.time);
        }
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

    /// Whether T braked at `b_hard` or harder during the step that led to `next` because of
    /// the ego: the safety layer braked it, or it decelerated that hard while without the
    /// ego it would not have.
    fn ego_braked_trailing(&self, next: &Snapshot) -> bool {
        let hard = -self.b_hard;
        next.safety == Some(VehicleId::Trailing)
            || (next.trailing.a <= hard && next.trailing_accel_free > hard)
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
        let at = |s: f64, v: f64| PathState { s, v };
        // Ego ahead at -100 (20 m/s), T at -140 (25 m/s): gap 40 - 4.5 = 35.5, closing 5.
        let ego = at(-100.0, 20.0);
        assert_eq!(projected_ttc(ego, at(-140.0, 25.0), 4.5), 35.5 / 5.0);
        // Opening (T slower).
        assert_eq!(projected_ttc(ego, at(-140.0, 15.0), 4.5), f64::INFINITY);
        // Equal speeds.
        assert_eq!(projected_ttc(ego, at(-140.0, 20.0), 4.5), f64::INFINITY);
        // Ego behind and faster: closing 3 over gap 10 - 4.5.
        assert_eq!(
            projected_ttc(at(-50.0, 28.0), at(-40.0, 25.0), 4.5),
            5.5 / 3.0
        );
        // Overlapping projections.
        assert_eq!(projected_ttc(at(-50.0, 20.0), at(-47.0, 25.0), 4.5), 0.0);
    }

    use crate::cidm::YieldDecision;
    use crate::road::Lane;
    use crate::vehicle::VehicleState;

    /// A vehicle at path coordinate `s`, lateral offset `y`, speed `v` (only the fields the
    /// recorder reads matter).
    fn veh(lane: Lane, s: f64, y: f64, v: f64) -> VehicleState {
        VehicleState {
            lane,
            s,
            x: s,
            y,
            heading: 0.0,
            v,
            a: 0.0,
        }
    }

    /// A snapshot with the ego at `(s, y, v)`, T at `(s, v)` and L at `(s, v)`, far apart
    /// (no hard brake).
    fn snap(time: f64, ego: (f64, f64, f64), t: (f64, f64), l: (f64, f64)) -> Snapshot {
        Snapshot {
            time,
            ego: veh(Lane::Merge, ego.0, ego.1, ego.2),
            ego_accel_cmd: 0.0,
            trailing: veh(Lane::Main, t.0, 0.0, t.1),
            trailing_accel_free: 0.0,
            lead: veh(Lane::Main, l.0, 0.0, l.1),
            distance_et: 100.0,
            safety: None,
            decision: YieldDecision::NoYield,
            collision: None,
        }
    }

    #[test]
    fn lane_ttc_takes_the_nearest_neighbour_on_each_side() {
        // Ego at 0 (20 m/s). T at -30 (26 m/s): (30 - 4.5) / 6 = 4.25 s. L at 40 (15 m/s):
        // the ego closes on it, (40 - 4.5) / 5 = 7.1 s. The minimum is T's.
        let main = [(-30.0, 26.0), (40.0, 15.0)];
        assert_eq!(lane_ttc(0.0, 20.0, &main, 4.5), 25.5 / 6.0);
        // L slower still (10 m/s): (40 - 4.5) / 10 = 3.55 s < 4.25 s.
        assert_eq!(
            lane_ttc(0.0, 20.0, &[(-30.0, 26.0), (40.0, 10.0)], 4.5),
            3.55
        );
        // Ego behind both: only the one directly ahead (T at 10 m, 18 m/s) counts, not L
        // further ahead even if slower: (10 - 4.5) / 2 = 2.75 s.
        assert_eq!(lane_ttc(0.0, 20.0, &[(10.0, 18.0), (30.0, 0.0)], 4.5), 2.75);
        // Nobody closing, and no neighbours at all.
        assert_eq!(
            lane_ttc(0.0, 20.0, &[(-30.0, 20.0), (40.0, 25.0)], 4.5),
            f64::INFINITY
        );
        assert_eq!(lane_ttc(0.0, 20.0, &[], 4.5), f64::INFINITY);
        // Level with T (s equal): T is behind, the footprints overlap, TTC 0.
        assert_eq!(lane_ttc(5.0, 20.0, &[(5.0, 25.0)], 4.5), 0.0);
    }

    #[test]
    fn min_ttc_counts_only_from_when_the_ego_shares_the_lane() {
        // Width 1.8 m: the window opens at the first snapshot with |y_E| < 1.8 or s_E >= 0.
        let mut rec = MetricsRecorder::new(15.0, 6.0, 0.95, 4.5, 1.8);
        // t = 0: ego's projection 36.5 m ahead of a T 5 m/s faster, lanes apart (y = -10):
        // projected TTC (41 - 4.5) / 5 = 7.3 s, outside the window.
        let s0 = snap(0.0, (-140.0, -10.0, 20.0), (-181.0, 25.0), (-100.0, 25.0));
        rec.record_initial(&s0);
        assert_eq!(rec.metrics().min_ttc, f64::INFINITY);
        assert_eq!(rec.metrics().ttc_window_start, None);
        assert_eq!(rec.metrics().min_ttc_projected_all, 36.5 / 5.0);
        // t = 1: still apart (y = -1.8 is not below the width); T has slowed to 21 m/s:
        // projected (21 - 4.5) / 1 = 16.5 s.
        let s1 = snap(1.0, (-50.0, -1.8, 20.0), (-71.0, 21.0), (-20.0, 25.0));
        rec.record_step(&s0, &s1);
        assert_eq!(rec.metrics().min_ttc, f64::INFINITY);
        // t = 2: in the lane (y = -1.7): T at -40 (22 m/s) behind the ego at -20 (20 m/s):
        // (20 - 4.5) / 2 = 7.75 s; L at 10 (25 m/s) opens.
        let s2 = snap(2.0, (-20.0, -1.7, 20.0), (-40.0, 22.0), (10.0, 25.0));
        rec.record_step(&s1, &s2);
        assert_eq!(rec.metrics().ttc_window_start, Some(2.0));
        assert_eq!(rec.metrics().min_ttc, 7.75);
        // t = 3: past the merge point, T slower (19 m/s): opening; the minimum stays.
        let s3 = snap(3.0, (1.0, 0.0, 20.0), (-18.0, 19.0), (35.0, 25.0));
        rec.record_step(&s2, &s3);
        assert_eq!(rec.metrics().min_ttc, 7.75);
        // The projected E-T minimum over the whole trial is still the initial 7.3 s.
        assert_eq!(rec.metrics().min_ttc_projected_all, 7.3);
    }

    #[test]
    fn min_ttc_window_opens_at_the_merge_point_without_lateral_overlap() {
        // A road whose lane never comes within the width laterally (y = -5 throughout, a
        // constructed case): the window opens when the ego passes s = 0.
        let mut rec = MetricsRecorder::new(15.0, 6.0, 0.95, 4.5, 1.8);
        let s0 = snap(0.0, (-10.0, -5.0, 20.0), (-40.0, 30.0), (200.0, 30.0));
        rec.record_initial(&s0);
        assert_eq!(rec.metrics().min_ttc, f64::INFINITY);
        let s1 = snap(0.5, (0.0, -5.0, 20.0), (-25.0, 30.0), (215.0, 30.0));
        rec.record_step(&s0, &s1);
        // (25 - 4.5) / 10 = 2.05 s; at t = 0, outside the window, it was (30 - 4.5) / 10.
        assert_eq!(rec.metrics().ttc_window_start, Some(0.5));
        assert_eq!(rec.metrics().min_ttc, 2.05);
        assert_eq!(rec.metrics().min_ttc_projected_all, 2.05);
    }

    #[test]
    fn acceleration_lane_counts_closeness_only_in_t_lane() {
        // T passes the ego one lane over (E on the acceleration lane past s = 0, 8 m apart):
        // a close approach on the built-in road, none beside an acceleration lane, even at
        // the lane's very end; once the ego has changed onto the main lane, 12 m behind T,
        // it is one.
        let close = |time: f64, lane: Lane, s: f64, d: f64| Snapshot {
            ego: veh(lane, s, if lane == Lane::Main { 0.0 } else { -3.2 }, 20.0),
            distance_et: d,
            ..snap(time, (s, 0.0, 20.0), (22.0, 25.0), (200.0, 25.0))
        };
        let beside = close(0.0, Lane::Merge, 30.0, 8.0);
        let mut plain = MetricsRecorder::new(15.0, 6.0, 0.95, 4.5, 1.8);
        plain.record_initial(&beside);
        assert!(plain.metrics().close_approach);
        let lane = AccelerationLane { end_s: 200.0 };
        let mut acc = MetricsRecorder::new(15.0, 6.0, 0.95, 4.5, 1.8).with_acceleration_lane(lane);
        acc.record_initial(&beside);
        assert!(!acc.metrics().close_approach);
        assert_eq!(acc.metrics().min_distance, 8.0);
        // Past the merge point but beside: the TTC window stays shut (it opens at s = 0 on
        // the built-in road).
        assert_eq!(acc.metrics().ttc_window_start, None);
        assert_eq!(plain.metrics().ttc_window_start, Some(0.0));
        let near_end = close(0.5, Lane::Merge, 190.0, 8.0);
        acc.record_step(&beside, &near_end);
        assert!(!acc.metrics().close_approach);
        let merged = close(1.0, Lane::Main, 30.0, 12.0);
        acc.record_step(&near_end, &merged);
        assert!(acc.metrics().close_approach);
        assert_eq!(acc.metrics().first_close_approach_time, Some(1.0));
        assert_eq!(acc.metrics().ttc_window_start, Some(1.0));
        // Nobody braked: a close approach is not a hard brake.
        assert!(!acc.metrics().hard_brake && !acc.metrics().failed_merge);
    }

    #[test]
    fn hard_brake_is_braking_the_ego_caused() {
        // b_hard = 6. Each case: T's acceleration in the step, its acceleration without the
        // ego, the safety layer's vehicle; whether that is a hard brake.
        let cases = [
            (-6.0, 0.0, None, true),                      // exactly b_hard, caused
            (-5.999, 0.0, None, false),                   // just softer
            (-9.0, -7.0, None, false),                    // as hard without the ego
            (-9.0, -5.9, None, true),                     // the ego made it hard
            (-2.0, 0.0, Some(VehicleId::Trailing), true), // the layer braked T
            (-8.0, 0.0, Some(VehicleId::Ego), true),      // T braked itself
            (-1.0, 0.0, Some(VehicleId::Ego), false),     // the layer braked the ego only
        ];
        for (i, (a, free, safety, want)) in cases.into_iter().enumerate() {
            let mut rec = MetricsRecorder::new(15.0, 6.0, 0.95, 4.5, 1.8);
            let s0 = snap(0.0, (-100.0, -5.0, 20.0), (-150.0, 25.0), (-80.0, 25.0));
            rec.record_initial(&s0);
            let mut s1 = snap(0.05, (-99.0, -5.0, 20.0), (-149.0, 25.0), (-79.0, 25.0));
            s1.trailing.a = a;
            s1.trailing_accel_free = free;
            s1.safety = safety;
            rec.record_step(&s0, &s1);
            assert_eq!(rec.metrics().hard_brake, want, "case {i}");
            assert_eq!(
                rec.metrics().first_hard_brake_time,
                want.then_some(0.05),
                "case {i}"
            );
            // Far apart (100 m): none of them is a close approach.
            assert!(!rec.metrics().close_approach);
        }
    }

    #[test]
    fn failed_merge_is_standing_at_the_lane_end() {
        let lane = AccelerationLane { end_s: 200.0 };
        let at = |s: f64, v: f64| Snapshot {
            ego: veh(Lane::Merge, s, -3.2, v),
            ..snap(1.0, (s, -3.2, v), (0.0, 25.0), (300.0, 25.0))
        };
        for (s, v, want) in [
            (196.5, 0.0, true),  // front 1.25 m from the end, still
            (196.5, 0.2, false), // still rolling
            (195.0, 0.0, false), // stopped 2.75 m short: not at the end
            (197.25, 0.0, true), // front at the margin
        ] {
            let mut rec =
                MetricsRecorder::new(15.0, 6.0, 0.95, 4.5, 1.8).with_acceleration_lane(lane);
            rec.record_initial(&at(s, v));
            assert_eq!(rec.metrics().failed_merge, want, "s = {s}, v = {v}");
        }
        // Without an acceleration lane nothing is a failed merge.
        let mut plain = MetricsRecorder::new(15.0, 6.0, 0.95, 4.5, 1.8);
        plain.record_initial(&at(196.5, 0.0));
        assert!(!plain.metrics().failed_merge);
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
