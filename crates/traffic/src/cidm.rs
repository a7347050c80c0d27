//! The Cooperative IDM (Bouton et al. 2019; the paper, section II-B): the trailing driver T
//! on the main lane follows IDM, and yields to the merging ego E by also treating E's
//! projection on the main lane as a leader when `TTM(E) < c * TTM(T)`.
//!
//! As implemented (docs/model.md section 1), in path coordinates of [`crate::road`] (merge point
//! at `s = 0`, projection = identity):
//! - `TTM(V) = -s / v`; infinite when `v = 0` and `-s > 0`; negative once past.
//! - E is considered only while E has not merged (`s_E < 0`), T has not passed the merge
//!   point (`s_T <= 0`) and `TTM(T)` is finite with `TTM(T) >= TTM(E)`.
//! - Yield iff considered and `TTM(E) < c * TTM(T)` (strict): then
//!   `a = min(IDM toward E's projection, IDM toward the real leader)`, else IDM toward the
//!   real leader. The real leader is the nearest main-lane vehicle ahead of T (the lead
//!   car, or the ego once it has merged ahead of T); see [`crate::scene`].
//!
//! Every function here of both vehicles takes the ego's [`PathState`] first, then T's.

use crate::idm::{IdmParams, Leader};
use crate::vehicle::PathState;

/// Time to reach the merge point at constant speed: `remaining / v`, infinite when stopped
/// short of the merge point, negative once past it, 0 at the merge point.
///
/// # Example
/// ```
/// use traffic::cidm::ttm;
/// assert_eq!(ttm(-140.0, 20.0), 7.0);
/// assert_eq!(ttm(-10.0, 0.0), f64::INFINITY);
/// assert!(ttm(5.0, 10.0) < 0.0);
/// ```
#[inline]
pub fn ttm(s: f64, v: f64) -> f64 {
    let remaining = -s;
    if remaining == 0.0 {
        0.0
    } else if v > 0.0 {
        remaining / v
    } else if remaining > 0.0 {
        f64::INFINITY
    } else {
        f64::NEG_INFINITY
    }
}

/// Why the merging vehicle was not considered at all.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IgnoreReason {
    /// E is at or past the merge point: it is an ordinary main-lane vehicle now.
    EgoMerged,
    /// T is past the merge point.
    TrailingPassed,
    /// T is stopped short of the merge point (TTM(T) infinite).
    TrailingStopped,
    /// E would arrive after T (TTM(T) < TTM(E), including E stopped).
    EgoArrivesLater,
}

/// Outcome of the C-IDM rule for one instant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum YieldDecision {
    /// T yields: it also follows E's projection.
    Yield,
    /// E is considered, but `TTM(E) >= c * TTM(T)`: T does not yield.
    NoYield,
    /// E is not considered.
    Ignored(IgnoreReason),
}

impl YieldDecision {
    /// True for [`YieldDecision::Yield`].
    #[inline]
    pub fn yields(self) -> bool {
        self == YieldDecision::Yield
    }
}

/// The C-IDM decision for cooperation level `c`, the ego at `ego` on the merge path and the
/// trailing car at `trailing` on the main lane.
///
/// # Example
/// ```
/// use traffic::cidm::{YieldDecision, decide};
/// use traffic::vehicle::PathState;
/// let ego = PathState { s: -140.0, v: 20.0 };
/// let trailing = PathState { s: -181.25, v: 25.0 };
/// // TTM(E) = 7 s, TTM(T) = 7.25 s: only a driver with c > 7/7.25 = 0.9655 yields.
/// assert_eq!(decide(1.0, ego, trailing), YieldDecision::Yield);
/// assert_eq!(decide(0.9, ego, trailing), YieldDecision::NoYield);
/// ```
#[inline]
pub fn decide(c: f64, ego: PathState, trailing: PathState) -> YieldDecision {
    if ego.s >= 0.0 {
        return YieldDecision::Ignored(IgnoreReason::EgoMerged);
    }
    if trailing.s > 0.0 {
        return YieldDecision::Ignored(IgnoreReason::TrailingPassed);
    }
    let ttm_t = ttm(trailing.s, trailing.v);
    if !ttm_t.is_finite() {
        return YieldDecision::Ignored(IgnoreReason::TrailingStopped);
    }
    let ttm_e = ttm(ego.s, ego.v);
    if matches!(
        ttm_t.partial_cmp(&ttm_e),
        Some(std::cmp::Ordering::Less) | None
    ) {
        return YieldDecision::Ignored(IgnoreReason::EgoArrivesLater);
    }
    if ttm_e < c * ttm_t {
        YieldDecision::Yield
    } else {
        YieldDecision::NoYield
    }
}

/// A C-IDM driver: IDM parameters and cooperation level `c` in `[0, 1]`.
///
/// # Example
/// ```
/// use traffic::cidm::Cidm;
/// use traffic::idm::{IdmParams, Leader};
/// use traffic::vehicle::PathState;
/// let t = Cidm { idm: IdmParams::default(), c: 1.0 };
/// let lead = Some(Leader { gap: 55.0, v: 25.0 });
/// // Ego at -140 m, 20 m/s; T at -181.25 m, 25 m/s: T yields and brakes for the ego.
/// let ego = PathState { s: -140.0, v: 20.0 };
/// let trailing = PathState { s: -181.25, v: 25.0 };
/// let a = t.accel(ego, trailing, lead, 4.5);
/// assert!(a < -1.0);
/// let t0 = Cidm { c: 0.0, ..t };
/// assert_eq!(t0.accel(ego, trailing, lead, 4.5), t0.idm.accel(25.0, lead));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cidm {
    /// The underlying IDM.
    pub idm: IdmParams,
    /// Cooperation level c in [0, 1].
    pub c: f64,
}

impl Cidm {
    /// The decision for this driver (see [`decide`]).
    #[inline(always)]
    pub fn decide(&self, ego: PathState, trailing: PathState) -> YieldDecision {
        decide(self.c, ego, trailing)
    }

    /// T's acceleration at `trailing`, with the ego at `ego` (path coordinate, i.e. its
    /// main-lane projection) and `leader` the real leader on the main lane; `length` is the
    /// centre-to-centre distance at which bumpers touch.
    #[inline(always)]
    pub fn accel(
        &self,
        ego: PathState,
        trailing: PathState,
        leader: Option<Leader>,
        length: f64,
    ) -> f64 {
        let base = self.idm.accel(trailing.v, leader);
        // c = 0 never yields (TTM(E) < 0 * TTM(T) = 0 is impossible before the merge
        // point), so its two divisions are skipped; the planner draws c = 0 often.
        if self.c > 0.0 && self.decide(ego, trailing).yields() {
            base.min(self.idm.accel(
                trailing.v,
                Some(Leader {
                    gap: ego.s - trailing.s - length,
                    v: ego.v,
                }),
            ))
        } else {
            base
        }
    }
}

/// How a driver gives way, beyond the paper's C-IDM: when the reaction starts and how
/// hard it may be. [`YieldShape::CIDM`] (both infinite) is the paper's C-IDM exactly; any
/// finite shape is the *shaped* rule of [`Cidm::accel_shaped`], where c no longer times the
/// reaction but sets its size.
///
/// - `onset_time`: T reacts to the ego only once the ego's time to the merge point,
///   TTM(E), is at most this (s). C-IDM's driver reacts from the first moment its rule
///   says so, with the ego 140 m out; SUMO's cooperative drivers react once the merging
///   car is about to merge: 0 means only when the ego reaches the merge point or drives
///   beside T on an acceleration lane ([`Cidm::accel_beside`]).
/// - `strength`: the braking for the ego is bounded by `c * strength * b_comf`: a fully
///   cooperative driver (c = 1, strength 1) spends up to its own comfortable deceleration
///   on letting the ego in, c = 0 nothing. The real leader's IDM is never bounded.
///
/// Why c sets the size and not the timing in the shaped rule: in C-IDM a small c already
/// means a late reaction (`TTM(E) < c TTM(T)` holds only close to the merge point), so a
/// late onset and a small c explain the same trajectory and a cooperative driver who
/// reacts late is read as barely cooperative. With the onset carrying the timing, c is
/// what the braking says it is.
///
/// # Example
/// ```
/// use traffic::cidm::{Cidm, YieldShape};
/// use traffic::idm::{IdmParams, Leader};
/// use traffic::vehicle::PathState;
/// let t = Cidm { idm: IdmParams::default(), c: 1.0 };
/// let lead = Some(Leader { gap: 55.0, v: 25.0 });
/// let ego = PathState { s: -140.0, v: 20.0 };
/// let trailing = PathState { s: -181.25, v: 25.0 };
/// // The special case: C-IDM.
/// assert_eq!(
///     t.accel_shaped(ego, trailing, lead, 4.5, &YieldShape::CIDM),
///     t.accel(ego, trailing, lead, 4.5)
/// );
/// // Braking bounded by one comfortable deceleration (2 m/s^2), half of it at c = 0.5.
/// let soft = YieldShape { onset_time: f64::INFINITY, strength: 1.0 };
/// assert_eq!(t.accel_shaped(ego, trailing, lead, 4.5, &soft), -2.0);
/// let half = Cidm { c: 0.5, ..t };
/// assert_eq!(half.accel_shaped(ego, trailing, lead, 4.5, &soft), -1.0);
/// // The ego is 140 m / 20 m/s = 7 s from the merge point: no reaction with a 5 s onset.
/// let late = YieldShape { onset_time: 5.0, strength: 1.0 };
/// assert_eq!(
///     t.accel_shaped(ego, trailing, lead, 4.5, &late),
///     t.idm.accel(25.0, lead)
/// );
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct YieldShape {
    /// The ego's time to the merge point at or below which T reacts, s (infinite: always).
    pub onset_time: f64,
    /// Bound on the braking for the ego, as a multiple of `c * b_comf` (infinite: none).
    pub strength: f64,
}

impl YieldShape {
    /// The paper's C-IDM: no onset gate, no bound on the yielding deceleration.
    pub const CIDM: YieldShape = YieldShape {
        onset_time: f64::INFINITY,
        strength: f64::INFINITY,
    };

    /// True for [`YieldShape::CIDM`].
    #[inline]
    pub fn is_cidm(&self) -> bool {
        self.onset_time == f64::INFINITY && self.strength == f64::INFINITY
    }
}

impl Default for YieldShape {
    fn default() -> Self {
        Self::CIDM
    }
}

impl Cidm {
    /// T's acceleration under the yield reaction `shape`. [`YieldShape::CIDM`]:
    /// [`Cidm::accel`]. Otherwise the shaped rule: T gives way iff `c > 0`, the ego would
    /// reach the merge point first (C-IDM's decision at c = 1: [`decide`] yields) and
    /// `TTM(E) <= shape.onset_time`; the yielding term is `max(IDM toward the ego's
    /// projection, -c * strength * b_comf)`, then the minimum with the real leader's IDM as
    /// in [`Cidm::accel`].
    #[inline]
    pub fn accel_shaped(
        &self,
        ego: PathState,
        trailing: PathState,
        leader: Option<Leader>,
        length: f64,
        shape: &YieldShape,
    ) -> f64 {
        if shape.is_cidm() {
            return self.accel(ego, trailing, leader, length);
        }
        let base = self.idm.accel(trailing.v, leader);
        if self.c > 0.0
            && decide(1.0, ego, trailing).yields()
            && ttm(ego.s, ego.v) <= shape.onset_time
        {
            base.min(self.toward_ego(trailing.v, ego.s - trailing.s - length, ego.v, shape))
        } else {
            base
        }
    }

    /// T's acceleration while the ego is *beside* it: past the merge point on an
    /// acceleration lane, not yet in T's lane (`leader` is T's leader on its own lane, which
    /// is not the ego). The ego merges where it is, so its time to the conflict is 0: under
    /// C-IDM's rule `TTM(E) < c TTM(T)` every driver with `c > 0` gives way to an ego ahead
    /// of it and `c = 0` never does, and the shaped rule's onset has passed. Yielding is
    /// bounded as in [`Cidm::accel_shaped`] (unbounded for [`YieldShape::CIDM`]).
    ///
    /// # Example
    /// ```
    /// use traffic::cidm::{Cidm, YieldShape};
    /// use traffic::idm::{IdmParams, Leader};
    /// use traffic::vehicle::PathState;
    /// let lead = Some(Leader { gap: 60.0, v: 25.0 });
    /// let t = Cidm { idm: IdmParams::default(), c: 0.2 };
    /// let shape = YieldShape { onset_time: 0.0, strength: 1.0 };
    /// let ego = PathState { s: 14.5, v: 22.0 };
    /// let trailing = PathState { s: -10.0, v: 25.0 };
    /// // The ego 20 m ahead of T's front: T brakes, at most c b_comf = 0.4 m/s^2.
    /// assert_eq!(t.accel_beside(ego, trailing, lead, 4.5, &shape), -0.4);
    /// // c = 0 keeps following its own leader.
    /// let t0 = Cidm { c: 0.0, ..t };
    /// assert_eq!(t0.accel_beside(ego, trailing, lead, 4.5, &shape), t0.idm.accel(25.0, lead));
    /// ```
    #[inline]
    pub fn accel_beside(
        &self,
        ego: PathState,
        trailing: PathState,
        leader: Option<Leader>,
        length: f64,
        shape: &YieldShape,
    ) -> f64 {
        let base = self.idm.accel(trailing.v, leader);
        if self.c > 0.0 && ego.s > trailing.s {
            base.min(self.toward_ego(trailing.v, ego.s - trailing.s - length, ego.v, shape))
        } else {
            base
        }
    }

    /// The IDM toward the ego's projection at bumper gap `gap`, bounded by
    /// `c * strength * b_comf` (no bound for C-IDM's infinite strength).
    #[inline(always)]
    fn toward_ego(&self, v_t: f64, gap: f64, v_e: f64, shape: &YieldShape) -> f64 {
        let a = self.idm.accel(v_t, Some(Leader { gap, v: v_e }));
        if shape.strength == f64::INFINITY {
            a
        } else {
            a.max(-self.c * shape.strength * self.idm.b_comf)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(s: f64, v: f64) -> PathState {
        PathState { s, v }
    }

    #[test]
    fn decides_exactly_at_threshold() {
        // TTM(T) = 200/25 = 8 s. c = 0.75 -> threshold TTM(E) = 6 s exactly.
        let (t, c) = (at(-200.0, 25.0), 0.75);
        // TTM(E) = 120/20 = 6 exactly: equality does not yield.
        assert_eq!(decide(c, at(-120.0, 20.0), t), YieldDecision::NoYield);
        // Just below (one ulp of distance less) yields; just above does not.
        let below = f64::from_bits(120.0f64.to_bits() - 1);
        let above = f64::from_bits(120.0f64.to_bits() + 1);
        assert_eq!(decide(c, at(-below, 20.0), t), YieldDecision::Yield);
        assert_eq!(decide(c, at(-above, 20.0), t), YieldDecision::NoYield);
        assert_eq!(decide(c, at(-119.9, 20.0), t), YieldDecision::Yield);
        assert_eq!(decide(c, at(-120.1, 20.0), t), YieldDecision::NoYield);
    }

    #[test]
    fn c0_never_yields_and_c1_whenever_ego_first() {
        for i in 0..50 {
            for k in 0..50 {
                let s_e = -10.0 - 4.0 * i as f64;
                let s_t = -5.0 - 5.0 * k as f64;
                for v_e in [0.0, 5.0, 20.0, 30.0] {
                    for v_t in [0.0, 10.0, 25.0] {
                        let (e, t) = (at(s_e, v_e), at(s_t, v_t));
                        assert!(!decide(0.0, e, t).yields());
                        // So c = 0's acceleration (which skips the decision) is the IDM's.
                        let idm = IdmParams::default();
                        let lead = Some(Leader { gap: 30.0, v: 20.0 });
                        let a0 = Cidm { idm, c: 0.0 }.accel(e, t, lead, 4.5);
                        assert_eq!(a0, idm.accel(v_t, lead));
                        let first = ttm(s_e, v_e) < ttm(s_t, v_t) && ttm(s_t, v_t).is_finite();
                        assert_eq!(decide(1.0, e, t).yields(), first, "{e:?} {t:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn ignored_cases() {
        use IgnoreReason::*;
        assert_eq!(
            decide(1.0, at(-50.0, 20.0), at(0.5, 25.0)),
            YieldDecision::Ignored(TrailingPassed)
        );
        assert_eq!(
            decide(1.0, at(0.0, 20.0), at(-10.0, 25.0)),
            YieldDecision::Ignored(EgoMerged)
        );
        assert_eq!(
            decide(1.0, at(-50.0, 20.0), at(-60.0, 0.0)),
            YieldDecision::Ignored(TrailingStopped)
        );
        assert_eq!(
            decide(1.0, at(-50.0, 0.0), at(-60.0, 25.0)),
            YieldDecision::Ignored(EgoArrivesLater)
        );
        assert_eq!(
            decide(1.0, at(-100.0, 10.0), at(-60.0, 25.0)),
            YieldDecision::Ignored(EgoArrivesLater)
        );
        // T exactly at the merge point: TTM(T) = 0, ego cannot arrive before.
        assert!(!decide(1.0, at(-1.0, 30.0), at(0.0, 25.0)).yields());
    }

    #[test]
    fn shaped_yield_special_case_onset_and_bound() {
        let lead = Some(Leader { gap: 80.0, v: 25.0 });
        for c in [0.0, 0.5, 0.97, 1.0] {
            let d = Cidm {
                idm: IdmParams::default(),
                c,
            };
            for i in 0..40 {
                let t = at(-200.0 + 4.0 * i as f64, 25.0);
                for s_e in [-150.0, -100.0, -60.0, -10.0, 3.0] {
                    let e = at(s_e, 20.0);
                    let a = d.accel(e, t, lead, 4.5);
                    let b = d.accel_shaped(e, t, lead, 4.5, &YieldShape::CIDM);
                    assert_eq!(a.to_bits(), b.to_bits(), "c {c} T {t:?} E {e:?}");
                }
            }
        }
        let d = Cidm {
            idm: IdmParams::default(),
            c: 1.0,
        };
        let (e, t) = (at(-140.0, 20.0), at(-181.25, 25.0));
        // Gap 36.75 m (see the test below): C-IDM brakes at the hand value -5.41 m/s^2.
        let free = d.idm.accel(25.0, lead);
        let hard = d.accel(e, t, lead, 4.5);
        assert!(hard < -5.0);
        let gate = |onset: f64| YieldShape {
            onset_time: onset,
            strength: f64::INFINITY,
        };
        // TTM(E) = 140 / 20 = 7 s: an onset at 7 s reacts, one an ulp below does not.
        assert_eq!(d.accel_shaped(e, t, lead, 4.5, &gate(7.0)), hard);
        let below = f64::from_bits(7.0f64.to_bits() - 1);
        assert_eq!(d.accel_shaped(e, t, lead, 4.5, &gate(below)), free);
        // Strength 0.5: at most 0.5 * b_comf = 1 m/s^2 of braking for the ego.
        let half = YieldShape {
            onset_time: f64::INFINITY,
            strength: 0.5,
        };
        assert_eq!(d.accel_shaped(e, t, lead, 4.5, &half), -1.0);
        // The bound never softens the real leader: a tight leader still wins.
        let tight = Some(Leader { gap: 5.0, v: 10.0 });
        assert_eq!(d.accel_shaped(e, t, tight, 4.5, &half), -8.0);
        // A mild yield above the bound is unchanged.
        let e_far = at(-100.0, 24.0);
        let far = d.accel(e_far, t, lead, 4.5);
        assert!(far > -1.0 && far < free, "{far}");
        assert_eq!(d.accel_shaped(e_far, t, lead, 4.5, &half), far);
    }

    #[test]
    fn yielding_acceleration_is_min_of_both_leaders() {
        let d = Cidm {
            idm: IdmParams::default(),
            c: 1.0,
        };
        let lead = Some(Leader { gap: 80.0, v: 25.0 });
        let (e, t) = (at(-140.0, 20.0), at(-181.25, 25.0));
        let a = d.accel(e, t, lead, 4.5);
        let hand_ego = d.idm.accel(
            25.0,
            Some(Leader {
                gap: 36.75,
                v: 20.0,
            }),
        );
        assert_eq!(a, hand_ego.min(d.idm.accel(25.0, lead)));
        // Hand: s* = 2 + 37.5 + 25*5/4 = 70.75; a = 2 (1 - (25/30)^4 - (70.75/36.75)^2).
        let hand = 2.0 * (1.0 - (25.0f64 / 30.0).powi(4) - (70.75f64 / 36.75).powi(2));
        assert!((a - hand).abs() < 1e-12, "{a} vs {hand}");
        // If the lead car is the tighter constraint, it wins.
        let tight = Some(Leader { gap: 5.0, v: 10.0 });
        assert_eq!(d.accel(e, t, tight, 4.5), -8.0);
    }

    #[test]
    fn beside_the_ego_every_positive_c_gives_way_to_an_ego_ahead() {
        let lead = Some(Leader { gap: 60.0, v: 25.0 });
        let cidm = YieldShape::CIDM;
        let t = at(-10.0, 25.0);
        for c in [0.0, 1e-9, 0.3, 1.0] {
            let d = Cidm {
                idm: IdmParams::default(),
                c,
            };
            let base = d.idm.accel(25.0, lead);
            // Ego 20 m (bumper gap) ahead at 27 m/s: hand IDM toward it,
            // s* = 2 + 37.5 - 25 * 2 / 4 = 27, a = 2 (1 - (25/30)^4 - (27/20)^2) = -2.61.
            let hand = 2.0 * (1.0 - (25.0f64 / 30.0).powi(4) - (27.0f64 / 20.0).powi(2));
            let a = d.accel_beside(at(14.5, 27.0), t, lead, 4.5, &cidm);
            if c > 0.0 {
                assert!((a - hand.min(base)).abs() < 1e-12, "c {c}: {a} vs {hand}");
            } else {
                assert_eq!(a, base);
            }
            // An ego behind T (T has passed it) is not given way to.
            assert_eq!(d.accel_beside(at(-12.0, 22.0), t, lead, 4.5, &cidm), base);
        }
    }
}
