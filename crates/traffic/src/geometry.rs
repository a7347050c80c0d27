//! Vehicle footprints as oriented rectangles and their overlap test (separating axis
//! theorem: two convex polygons are disjoint iff their projections are disjoint on one of
//! the four edge normals). Rectangles are closed sets: touching counts as overlap, the
//! conservative choice for a collision check.

/// A rectangle centred at `(cx, cy)` whose length runs along `heading`.
///
/// # Example
/// ```
/// use traffic::geometry::Rect;
/// let a = Rect { cx: 0.0, cy: 0.0, heading: 0.0, length: 4.5, width: 1.8 };
/// let b = Rect { cx: 4.0, cy: 0.5, heading: 0.3, length: 4.5, width: 1.8 };
/// assert!(a.overlaps(&b));
/// assert!(!a.overlaps(&Rect { cx: 10.0, ..b }));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    /// Centre x in m.
    pub cx: f64,
    /// Centre y in m.
    pub cy: f64,
    /// Direction of the long side in rad.
    pub heading: f64,
    /// Extent along the heading in m.
    pub length: f64,
    /// Extent across the heading in m.
    pub width: f64,
}

impl Rect {
    /// Half-extent of the projection of this rectangle onto the unit axis `(ux, uy)`.
    #[inline]
    fn half_projection(&self, c: f64, s: f64, ux: f64, uy: f64) -> f64 {
        0.5 * self.length * (c * ux + s * uy).abs() + 0.5 * self.width * (-s * ux + c * uy).abs()
    }

    /// True when the two closed rectangles share at least one point.
    #[inline]
    pub fn overlaps(&self, other: &Rect) -> bool {
        let (sa, ca) = self.heading.sin_cos();
        let (sb, cb) = other.heading.sin_cos();
        let (dx, dy) = (other.cx - self.cx, other.cy - self.cy);
        let axes = [(ca, sa), (-sa, ca), (cb, sb), (-sb, cb)];
        for (ux, uy) in axes {
            let dist = (dx * ux + dy * uy).abs();
            let reach =
                self.half_projection(ca, sa, ux, uy) + other.half_projection(cb, sb, ux, uy);
            if dist > reach {
                return false;
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_4;

    fn car(cx: f64, cy: f64, heading: f64) -> Rect {
        Rect {
            cx,
            cy,
            heading,
            length: 4.0,
            width: 2.0,
        }
    }

    #[test]
    fn touching_separated_and_overlapping_axis_aligned() {
        let a = car(0.0, 0.0, 0.0);
        // Bumper to bumper exactly: touching (closed sets).
        assert!(a.overlaps(&car(4.0, 0.0, 0.0)));
        assert!(!a.overlaps(&car(4.0 + 1e-9, 0.0, 0.0)));
        assert!(a.overlaps(&car(3.9, 0.0, 0.0)));
        // Side by side: touching at width 2, separated just beyond.
        assert!(a.overlaps(&car(0.0, 2.0, 0.0)));
        assert!(!a.overlaps(&car(0.0, 2.0 + 1e-9, 0.0)));
        // Corner to corner.
        assert!(a.overlaps(&car(4.0, 2.0, 0.0)));
        assert!(!a.overlaps(&car(4.0, 2.0 + 1e-9, 0.0)));
        // Symmetric.
        assert_eq!(
            car(1.0, 1.0, 0.3).overlaps(&a),
            a.overlaps(&car(1.0, 1.0, 0.3))
        );
    }

    #[test]
    fn rotated_cases() {
        let a = car(0.0, 0.0, 0.0);
        // A 2x2 square rotated 45 deg has half-diagonal sqrt(2); its corner touches a's
        // front face (x = 2) when centred at x = 2 + sqrt(2).
        let sq = |cx: f64| Rect {
            cx,
            cy: 0.0,
            heading: FRAC_PI_4,
            length: 2.0,
            width: 2.0,
        };
        let touch = 2.0 + 2f64.sqrt();
        assert!(a.overlaps(&sq(touch - 1e-9)));
        assert!(!a.overlaps(&sq(touch + 1e-9)));
        // A case where the axis-aligned bounding boxes overlap but the rectangles do not:
        // two long thin bars crossing diagonally offset. Bar along 45 deg through (0,0);
        // point (3, 0) is at perpendicular distance 3/sqrt(2) = 2.12 from that line.
        let bar = Rect {
            cx: 0.0,
            cy: 0.0,
            heading: FRAC_PI_4,
            length: 10.0,
            width: 0.5,
        };
        let small = Rect {
            cx: 3.0,
            cy: 0.0,
            heading: FRAC_PI_4,
            length: 1.0,
            width: 0.5,
        };
        assert!(!bar.overlaps(&small));
        // Perpendicular distance 2.1213 must be <= 0.25 + 0.25 to touch: move it onto the line.
        assert!(bar.overlaps(&Rect {
            cx: 2.0,
            cy: 2.0,
            ..small
        }));
        // Crossing at right angles in the middle.
        assert!(a.overlaps(&car(0.0, 0.0, std::f64::consts::FRAC_PI_2)));
        // Rotated by 90 degrees, a 4x2 car at (3, 0) reaches back to x = 2: touching.
        assert!(a.overlaps(&car(3.0, 0.0, std::f64::consts::FRAC_PI_2)));
        assert!(!a.overlaps(&car(3.0 + 1e-9, 0.0, std::f64::consts::FRAC_PI_2)));
    }
}
