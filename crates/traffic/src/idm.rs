//! The Intelligent Driver Model (Treiber, Hennecke, Helbing 2000): the longitudinal
//! acceleration of a driver who wants speed `v0` and keeps a safe gap to its leader.
//!
//! As implemented (docs/model.md section 1):
//! `a = a_max (1 - (v/v0)^delta - (s*/s)^2)`,
//! `s* = s0 + max(0, v T + v dv / (2 sqrt(a_max b)))` with `dv = v - v_leader`,
//! clamped to `[-b_max, a_max]`; with no leader only the free-road term; a gap `s <= 0`
//! gives the hardest braking `-b_max`. Speeds are kept non-negative by the integrators
//! ([`crate::vehicle`]), not here.

use bounds::{Interval, check_in, check_order, join};
use serde::{Deserialize, Serialize};

use crate::error::TrafficConfigError;

/// The vehicle ahead as the follower sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leader {
    /// Bumper-to-bumper gap to the leader in m (may be <= 0 when overlapping).
    pub gap: f64,
    /// The leader's speed in m/s.
    pub v: f64,
}

bounds::key_docs! {
    /// IDM parameters. `Default` gives the main-lane driver of docs/model.md.
    ///
    /// # Example
    /// ```
    /// use traffic::idm::{IdmParams, Leader};
    /// let idm = IdmParams::default();
    /// idm.validate("idm").unwrap();
    /// // At the equilibrium gap the acceleration vanishes.
    /// let s_e = idm.equilibrium_gap(25.0).unwrap();
    /// let a = idm.accel(25.0, Some(Leader { gap: s_e, v: 25.0 }));
    /// assert!(a.abs() < 1e-12);
    /// ```
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    pub struct IdmParams {
        /// Desired speed v0, m/s; (0, 100].
        pub v0: f64,
        /// Desired time headway T, s; [0, 10].
        pub time_headway: f64,
        /// Minimum (jam) gap s0, m; [0, 50].
        pub s0: f64,
        /// Maximum acceleration a_max, m/s^2; (0, 20].
        pub a_max: f64,
        /// Comfortable deceleration b (positive), m/s^2; (0, 20], at most b_max.
        pub b_comf: f64,
        /// Hardest deceleration b_max (positive), the lower clamp of the output, m/s^2; (0, 50].
        pub b_max: f64,
        /// Free-road exponent delta; (0, 20].
        pub delta: f64,
    }
}

impl Default for IdmParams {
    fn default() -> Self {
        Self {
            v0: 30.0,
            time_headway: 1.5,
            s0: 2.0,
            a_max: 2.0,
            b_comf: 2.0,
            b_max: 8.0,
            delta: 4.0,
        }
    }
}

impl IdmParams {
    /// Checks every field; `path` is the dotted prefix used in the error (e.g.
    /// `scenario.trailing.idm`).
    pub fn validate(&self, path: &str) -> Result<(), TrafficConfigError> {
        check_in(path, "v0", self.v0, Interval::open_closed(0.0, 100.0))?;
        check_in(
            path,
            "time_headway",
            self.time_headway,
            Interval::closed(0.0, 10.0),
        )?;
        check_in(path, "s0", self.s0, Interval::closed(0.0, 50.0))?;
        check_in(path, "a_max", self.a_max, Interval::open_closed(0.0, 20.0))?;
        check_in(
            path,
            "b_comf",
            self.b_comf,
            Interval::open_closed(0.0, 20.0),
        )?;
        check_in(path, "b_max", self.b_max, Interval::open_closed(0.0, 50.0))?;
        check_order(
            &join(path, "b_comf"),
            self.b_comf,
            &join(path, "b_max"),
            self.b_max,
        )?;
        check_in(path, "delta", self.delta, Interval::open_closed(0.0, 20.0))?;
        Ok(())
    }

    /// `(v / v0)^delta`, with the default delta = 4 done by two squarings (powf is the
    /// slowest operation in the model and the planner calls this millions of times).
    #[inline(always)]
    fn speed_ratio_term(&self, v: f64) -> f64 {
        let r = v / self.v0;
        if self.delta == 4.0 {
            let r2 = r * r;
            r2 * r2
        } else {
            r.powf(self.delta)
        }
    }

    /// Desired gap `s*(v, dv) = s0 + max(0, v T + v dv / (2 sqrt(a_max b)))`.
    #[inline(always)]
    pub fn desired_gap(&self, v: f64, dv: f64) -> f64 {
        let dynamic = v * self.time_headway + v * dv / (2.0 * (self.a_max * self.b_comf).sqrt());
        self.s0 + dynamic.max(0.0)
    }

    /// Free-road acceleration `a_max (1 - (v/v0)^delta)`, clamped to `[-b_max, a_max]`.
    #[inline(always)]
    pub fn free_accel(&self, v: f64) -> f64 {
        (self.a_max * (1.0 - self.speed_ratio_term(v))).clamp(-self.b_max, self.a_max)
    }

    /// IDM acceleration at speed `v` behind `leader` (or on a free road for `None`),
    /// clamped to `[-b_max, a_max]`; a gap `<= 0` gives `-b_max`.
    #[inline(always)]
    pub fn accel(&self, v: f64, leader: Option<Leader>) -> f64 {
        match leader {
            None => self.free_accel(v),
            Some(l) => {
                if l.gap <= 0.0 {
                    return -self.b_max;
                }
                let ratio = self.desired_gap(v, v - l.v) / l.gap;
                (self.a_max * (1.0 - self.speed_ratio_term(v) - ratio * ratio))
                    .clamp(-self.b_max, self.a_max)
            }
        }
    }

    /// Equilibrium gap `s_e(v) = s*(v, 0) / sqrt(1 - (v/v0)^delta)`: the gap at which a
    /// driver following a leader of the same speed `v` neither accelerates nor brakes.
    /// `None` when `v >= v0` (no finite gap gives zero acceleration) or `v < 0`.
    pub fn equilibrium_gap(&self, v: f64) -> Option<f64> {
        if !(0.0..self.v0).contains(&v) {
            return None;
        }
        Some(self.desired_gap(v, 0.0) / (1.0 - self.speed_ratio_term(v)).sqrt())
    }
}

/// The constant-speed driver (the lead vehicle): zero acceleration whatever happens.
///
/// # Example
/// ```
/// use traffic::idm::ConstantSpeed;
/// assert_eq!(ConstantSpeed.accel(), 0.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ConstantSpeed;

impl ConstantSpeed {
    /// Its acceleration: always 0.
    #[inline(always)]
    pub fn accel(&self) -> f64 {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn equilibrium_gap_matches_hand_calculation() {
        let p = IdmParams::default();
        // s* = 2 + 25 * 1.5 = 39.5; 1 - (25/30)^4 = 1 - 0.482253... ; sqrt = 0.719546...
        let hand = 39.5 / (1.0f64 - (25.0f64 / 30.0).powi(4)).sqrt();
        assert_relative_eq!(p.equilibrium_gap(25.0).unwrap(), hand, max_relative = 1e-14);
        assert_relative_eq!(hand, 54.8958, epsilon = 1e-3);
        assert!(p.equilibrium_gap(30.0).is_none());
        assert!(p.equilibrium_gap(-1.0).is_none());
        // Zero acceleration at (v, s_e(v)) for a range of speeds, and also with delta != 4.
        for delta in [4.0, 2.5] {
            let p = IdmParams {
                delta,
                ..IdmParams::default()
            };
            for i in 0..30 {
                let v = i as f64;
                let s = p.equilibrium_gap(v).unwrap();
                let a = p.accel(v, Some(Leader { gap: s, v }));
                assert!(a.abs() < 1e-12, "v = {v}, a = {a}");
                // Slightly closer: brakes; slightly farther: accelerates.
                assert!(p.accel(v, Some(Leader { gap: s * 0.99, v })) < 0.0);
                assert!(p.accel(v, Some(Leader { gap: s * 1.01, v })) > 0.0);
            }
        }
    }

    #[test]
    fn free_road_acceleration_closed_form() {
        let p = IdmParams::default();
        assert_relative_eq!(p.free_accel(0.0), 2.0);
        assert_relative_eq!(
            p.free_accel(15.0),
            2.0 * (1.0 - 0.0625),
            max_relative = 1e-15
        );
        assert_relative_eq!(p.free_accel(30.0), 0.0);
        assert_eq!(p.accel(15.0, None), p.free_accel(15.0));
        // Far above v0 the free term would be -30: clamped to -b_max.
        assert_eq!(p.free_accel(60.0), -8.0);
        let p = IdmParams { delta: 1.0, ..p };
        assert_relative_eq!(p.free_accel(15.0), 1.0, max_relative = 1e-15);
    }

    #[test]
    fn desired_gap_never_below_s0_with_faster_leader() {
        let p = IdmParams::default();
        // dv = -20: v T + v dv / (2 sqrt(4)) = 10*1.5 - 10*20/4 = 15 - 50 < 0 -> max(0, .) = 0.
        assert_eq!(p.desired_gap(10.0, -20.0), 2.0);
        for i in 0..100 {
            let v = i as f64 * 0.4;
            for k in 0..100 {
                let dv = -40.0 + k as f64 * 0.8;
                assert!(p.desired_gap(v, dv) >= p.s0);
            }
        }
        // Without the max(0, .) this would give s* < 0 and spurious braking: here, at a
        // gap well above s0 behind a much faster leader, the driver accelerates.
        assert!(p.accel(10.0, Some(Leader { gap: 20.0, v: 30.0 })) > 0.0);
        // Hand value: s* = 2 + 15 + 10*5/4 = 29.5 at dv = 5.
        assert_relative_eq!(p.desired_gap(10.0, 5.0), 29.5, max_relative = 1e-15);
    }

    #[test]
    fn clamps_and_nonpositive_gaps() {
        let p = IdmParams::default();
        assert_eq!(p.accel(20.0, Some(Leader { gap: 0.0, v: 20.0 })), -8.0);
        assert_eq!(p.accel(20.0, Some(Leader { gap: -3.0, v: 20.0 })), -8.0);
        assert_eq!(p.accel(20.0, Some(Leader { gap: 1e-6, v: 20.0 })), -8.0);
        // Hand value inside the clamp: v = 20, gap 40, leader 20: s* = 32,
        // a = 2 (1 - (2/3)^4 - 0.64) = 2 (1 - 0.197531 - 0.64).
        let hand = 2.0 * (1.0 - (2.0f64 / 3.0).powi(4) - 0.64);
        assert_relative_eq!(
            p.accel(20.0, Some(Leader { gap: 40.0, v: 20.0 })),
            hand,
            max_relative = 1e-14
        );
    }

    #[test]
    fn validation_names_field() {
        let p = IdmParams {
            b_comf: 9.0,
            ..IdmParams::default()
        };
        assert!(matches!(
            p.validate("x"),
            Err(TrafficConfigError::Misordered(_))
        ));
        let p = IdmParams {
            v0: f64::NAN,
            ..IdmParams::default()
        };
        match p.validate("scenario.trailing.idm") {
            Err(TrafficConfigError::OutOfRange(e)) => {
                assert_eq!(e.field, "scenario.trailing.idm.v0")
            }
            other => panic!("{other:?}"),
        }
    }
}
