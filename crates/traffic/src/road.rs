//! Road geometry: a straight main lane along the x axis (y = 0) and a merge lane given as a
//! circular arc, parameterised by arc length, that joins the main lane tangentially at the
//! merge point (x = 0, y = 0) from the right (y < 0).
//!
//! Every vehicle carries one *path coordinate* `s`: the signed distance along its own path
//! to the merge point, so the merge point is `s = 0` on both paths. On the main lane `s = x`.
//! On the merge lane `s = sigma - L` (sigma the arc length from the start of the merge lane,
//! L its length); for `s >= 0` the merging vehicle is on the main lane with `x = s`. The
//! projection onto the main lane that keeps the remaining distance to the merge point is
//! therefore `x_proj = s` ([`Road::project_to_main`]), which is what C-IDM needs.
//!
//! Arc: heading `theta(s) = theta0 * (-s) / L` for `-L <= s <= 0` (curvature
//! `-theta0 / L`), radius `R = L / theta0`, position `x = -R sin(theta)`,
//! `y = -R (1 - cos(theta))`. Before the start of the merge lane (`s < -L`) the path
//! continues straight along the start heading.

use bounds::{Interval, check_in};
use serde::{Deserialize, Serialize};

use crate::error::TrafficConfigError;

/// Which path a vehicle follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Lane {
    /// The straight main lane.
    Main,
    /// The merge lane, continued by the main lane after the merge point.
    Merge,
}

/// Position, heading and curvature of a path at one path coordinate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// x in m.
    pub x: f64,
    /// y in m.
    pub y: f64,
    /// Heading in rad, counter-clockwise from +x.
    pub heading: f64,
    /// Signed curvature in 1/m (negative: turning clockwise).
    pub curvature: f64,
}

bounds::key_docs! {
    /// Shape of the merge lane as it appears in the configuration (`[scenario.road]`).
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    pub struct RoadConfig {
        /// Arc length L of the merge lane, m; (0, 5000].
        pub merge_length: f64,
        /// Angle between the merge lane's start heading and the main lane, degrees; (0, 60].
        pub start_heading_deg: f64,
    }
}

impl Default for RoadConfig {
    fn default() -> Self {
        Self {
            merge_length: 200.0,
            start_heading_deg: 12.0,
        }
    }
}

impl RoadConfig {
    /// Checks the fields; `path` is the dotted prefix (e.g. `scenario.road`).
    pub fn validate(&self, path: &str) -> Result<(), TrafficConfigError> {
        check_in(
            path,
            "merge_length",
            self.merge_length,
            Interval::open_closed(0.0, 5000.0),
        )?;
        check_in(
            path,
            "start_heading_deg",
            self.start_heading_deg,
            Interval::open_closed(0.0, 60.0),
        )?;
        Ok(())
    }
}

/// The merge road. Cheap to copy; all queries are closed forms without allocation.
///
/// # Example
/// ```
/// use traffic::road::{Lane, Road, RoadConfig};
/// let road = Road::new(&RoadConfig::default()).unwrap();
/// let p = road.pose(Lane::Merge, 0.0);
/// assert!(p.x.abs() < 1e-12 && p.y.abs() < 1e-12 && p.heading.abs() < 1e-12);
/// assert_eq!(road.project_to_main(-140.0), -140.0); // 140 m left to the merge point
/// let start = road.pose(Lane::Merge, -200.0);
/// assert!((start.heading - 12f64.to_radians()).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Road {
    length: f64,
    theta0: f64,
    radius: f64,
}

impl Road {
    /// Builds the road after validating its configuration.
    pub fn new(cfg: &RoadConfig) -> Result<Self, TrafficConfigError> {
        cfg.validate("scenario.road")?;
        let theta0 = cfg.start_heading_deg.to_radians();
        Ok(Self {
            length: cfg.merge_length,
            theta0,
            radius: cfg.merge_length / theta0,
        })
    }

    /// Arc length L of the merge lane.
    #[inline]
    pub fn merge_length(&self) -> f64 {
        self.length
    }

    /// Start heading theta0 in rad.
    #[inline]
    pub fn start_heading(&self) -> f64 {
        self.theta0
    }

    /// Radius of the merge arc.
    #[inline]
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Position, heading and curvature at path coordinate `s` on `lane`.
    #[inline]
    pub fn pose(&self, lane: Lane, s: f64) -> Pose {
        if lane == Lane::Main || s >= 0.0 {
            return Pose {
                x: s,
                y: 0.0,
                heading: 0.0,
                curvature: 0.0,
            };
        }
        if s >= -self.length {
            let theta = -s / self.radius;
            // One sin_cos of theta/2 gives both sin(theta) = 2 sin cos and
            // 1 - cos(theta) = 2 sin^2, the latter free of cancellation near the merge point.
            let (sh, ch) = (0.5 * theta).sin_cos();
            Pose {
                x: -self.radius * 2.0 * sh * ch,
                y: -self.radius * 2.0 * sh * sh,
                heading: theta,
                curvature: -1.0 / self.radius,
            }
        } else {
            let start = self.pose(Lane::Merge, -self.length);
            let back = -self.length - s;
            Pose {
                x: start.x - back * self.theta0.cos(),
                y: start.y - back * self.theta0.sin(),
                heading: self.theta0,
                curvature: 0.0,
            }
        }
    }

    /// `(x, y)` at path coordinate `s` on `lane`.
    #[inline]
    pub fn xy(&self, lane: Lane, s: f64) -> (f64, f64) {
        let p = self.pose(lane, s);
        (p.x, p.y)
    }

    /// Projection onto the main lane that keeps the remaining distance to the merge point:
    /// `x_proj = x_merge - remaining = s`. The identity in this coordinate system; kept as a
    /// function so that callers say what they mean.
    #[inline]
    pub fn project_to_main(&self, s: f64) -> f64 {
        s
    }

    /// Remaining path distance to the merge point (negative once past it).
    #[inline]
    pub fn remaining_to_merge(&self, s: f64) -> f64 {
        -s
    }

    /// Euclidean distance between the centres of a merge-lane vehicle at `s_merge` and a
    /// main-lane vehicle at `s_main` (the distance of the paper's hard-brake indicator).
    #[inline]
    pub fn merge_main_distance(&self, s_merge: f64, s_main: f64) -> f64 {
        let (x, y) = self.xy(Lane::Merge, s_merge);
        let dx = x - s_main;
        // Plain sqrt: hypot's overflow protection costs several times more and
        // road-scale numbers cannot overflow.
        (dx * dx + y * y).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn road() -> Road {
        Road::new(&RoadConfig::default()).unwrap()
    }

    #[test]
    fn numerically_integrated_length_equals_parameter() {
        for cfg in [
            RoadConfig::default(),
            RoadConfig {
                merge_length: 80.0,
                start_heading_deg: 30.0,
            },
            RoadConfig {
                merge_length: 500.0,
                start_heading_deg: 3.0,
            },
        ] {
            let r = Road::new(&cfg).unwrap();
            let n = 200_000;
            let h = cfg.merge_length / n as f64;
            let mut len = 0.0;
            let (mut px, mut py) = r.xy(Lane::Merge, -cfg.merge_length);
            for i in 1..=n {
                let (x, y) = r.xy(Lane::Merge, -cfg.merge_length + i as f64 * h);
                len += (x - px).hypot(y - py);
                (px, py) = (x, y);
            }
            // Chord sum underestimates an arc by ~ L h^2 kappa^2 / 24: negligible here.
            assert_relative_eq!(len, cfg.merge_length, max_relative = 1e-9);
        }
    }

    #[test]
    fn heading_continuous_and_tangent_at_merge() {
        let r = road();
        let p0 = r.pose(Lane::Merge, -1e-9);
        assert!(p0.heading.abs() < 1e-11 && p0.y.abs() < 1e-15 && (p0.x + 1e-9).abs() < 1e-15);
        // Heading equals the direction of the numerical derivative of the position.
        for i in 0..=400 {
            let s = -200.0 + i as f64 * 0.5 - 1e-3;
            let h = 1e-4;
            let (x1, y1) = r.xy(Lane::Merge, s - h);
            let (x2, y2) = r.xy(Lane::Merge, s + h);
            let dir = (y2 - y1).atan2(x2 - x1);
            assert!(
                (dir - r.pose(Lane::Merge, s).heading).abs() < 1e-6,
                "s = {s}"
            );
        }
        // No jump in heading anywhere (fine sweep across the start and the merge point).
        let mut prev = r.pose(Lane::Merge, -260.0).heading;
        for i in 1..=40_000 {
            let s = -260.0 + i as f64 * 0.01;
            let h = r.pose(Lane::Merge, s).heading;
            assert!((h - prev).abs() < 2e-5, "jump at s = {s}");
            prev = h;
        }
        // Start heading, start position of the arc (hand: R = 200 / (12 deg) = 954.93 m).
        let start = r.pose(Lane::Merge, -200.0);
        assert_relative_eq!(start.heading, 12f64.to_radians(), max_relative = 1e-14);
        assert_relative_eq!(
            start.x,
            -954.9297 * 12f64.to_radians().sin(),
            max_relative = 1e-6
        );
        assert_relative_eq!(
            start.y,
            -954.9297 * (1.0 - 12f64.to_radians().cos()),
            max_relative = 1e-6
        );
        assert_relative_eq!(
            r.pose(Lane::Merge, -100.0).curvature,
            -1.0 / 954.9297,
            max_relative = 1e-6
        );
    }

    #[test]
    fn curvature_matches_heading_derivative_and_projection_keeps_distance() {
        let r = road();
        let h = 1e-3;
        for s in [-199.0, -120.0, -3.0] {
            let k = (r.pose(Lane::Merge, s + h).heading - r.pose(Lane::Merge, s - h).heading)
                / (2.0 * h);
            assert_relative_eq!(k, r.pose(Lane::Merge, s).curvature, max_relative = 1e-6);
            assert_eq!(r.remaining_to_merge(s), -r.project_to_main(s));
        }
        // Main lane and post-merge path: straight along x.
        assert_eq!(
            r.pose(Lane::Main, -50.0),
            Pose {
                x: -50.0,
                y: 0.0,
                heading: 0.0,
                curvature: 0.0
            }
        );
        assert_eq!(r.pose(Lane::Merge, 30.0).x, 30.0);
        // Straight extension before the start keeps the start heading.
        let p = r.pose(Lane::Merge, -210.0);
        let q = r.pose(Lane::Merge, -200.0);
        assert_relative_eq!((q.x - p.x).hypot(q.y - p.y), 10.0, max_relative = 1e-12);
        assert!(
            Road::new(&RoadConfig {
                merge_length: 100.0,
                start_heading_deg: 0.0
            })
            .is_err()
        );
    }
}
