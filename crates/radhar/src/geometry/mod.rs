//! Poses, polygons and robot footprints in the plane.
//!
//! All coordinates are metres in the robot frame unless said otherwise: x forward,
//! y left, origin at the point that follows the path.

mod polygon;

pub use polygon::{Footprint, Polygon};

/// Most vertices a polygon may have: the simplicity check compares every pair of
/// edges, and a footprint or an obstacle needs far fewer.
pub const MAX_VERTICES: usize = 4096;

/// A point in the plane [m].
pub type Point = [f64; 2];

/// Errors of geometric input; each says what to fix.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// A polygon needs at least three vertices.
    #[error("polygon has {count} vertices; give at least 3")]
    TooFewVertices {
        /// Number of vertices given.
        count: usize,
    },
    /// More vertices than [`MAX_VERTICES`].
    #[error("polygon has {count} vertices; give at most {MAX_VERTICES}")]
    TooManyVertices {
        /// Number of vertices given.
        count: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("vertex {index} is not finite ({x}, {y}); give finite coordinates in metres")]
    NonFinite {
        /// Index of the offending vertex.
        index: usize,
        /// Its x coordinate [m].
        x: f64,
        /// Its y coordinate [m].
        y: f64,
    },
    /// Two edges cross or touch where they are not neighbours.
    #[error("polygon is self-intersecting: edge {a} meets edge {b}; give a simple polygon")]
    SelfIntersecting {
        /// First edge (from vertex `a` to `a + 1`).
        a: usize,
        /// Second edge.
        b: usize,
    },
    /// The polygon encloses (almost) no area or repeats a vertex.
    #[error("polygon is degenerate ({why}); give vertices that enclose an area")]
    Degenerate {
        /// What is degenerate.
        why: String,
    },
    /// A footprint needs at least one polygon.
    #[error("footprint has no polygon; give at least one")]
    EmptyFootprint,
}

/// A rigid pose in the plane: position [m] and heading [rad].
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Pose2 {
    /// Position along x [m].
    pub x: f64,
    /// Position along y [m].
    pub y: f64,
    /// Heading, counter-clockwise from x [rad].
    pub theta: f64,
}

impl Pose2 {
    /// A pose from position [m] and heading [rad].
    pub const fn new(x: f64, y: f64, theta: f64) -> Self {
        Self { x, y, theta }
    }

    /// Maps a point given in this pose's frame into the parent frame [m].
    #[inline]
    pub fn transform(&self, p: Point) -> Point {
        let (s, c) = self.theta.sin_cos();
        [self.x + c * p[0] - s * p[1], self.y + s * p[0] + c * p[1]]
    }

    /// Maps a point of the parent frame into this pose's frame [m].
    #[inline]
    pub fn inverse_transform(&self, p: Point) -> Point {
        let (s, c) = self.theta.sin_cos();
        let (dx, dy) = (p[0] - self.x, p[1] - self.y);
        [c * dx + s * dy, -s * dx + c * dy]
    }

    /// The pose reached from the origin by driving constant `v` [m/s] and `omega`
    /// [rad/s] for `t` [s]: exact integration of the unicycle (a circular arc).
    ///
    /// ```
    /// let p = radhar::geometry::Pose2::after_arc(1.0, 0.0, 2.0);
    /// assert!((p.x - 2.0).abs() < 1e-12 && p.y == 0.0);
    /// ```
    pub fn after_arc(v: f64, omega: f64, t: f64) -> Self {
        let th = omega * t;
        if omega.abs() < 1e-12 {
            return Self::new(v * t, 0.0, th);
        }
        let r = v / omega;
        Self::new(r * th.sin(), r * (1.0 - th.cos()), th)
    }

    /// Composition `self ∘ other`: `other` expressed in `self`'s frame, mapped out.
    pub fn compose(&self, other: &Pose2) -> Pose2 {
        let [x, y] = self.transform([other.x, other.y]);
        Pose2::new(x, y, self.theta + other.theta)
    }
}

/// Twice the signed area of triangle (a, b, c) [m²]: > 0 when counter-clockwise.
#[inline]
pub fn cross(a: Point, b: Point, c: Point) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Whether closed segments ab and cd share a point.
pub fn segments_intersect(a: Point, b: Point, c: Point, d: Point) -> bool {
    let d1 = cross(c, d, a);
    let d2 = cross(c, d, b);
    let d3 = cross(a, b, c);
    let d4 = cross(a, b, d);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let on = |p: Point, q: Point, r: Point, dd: f64| {
        dd == 0.0
            && r[0] >= p[0].min(q[0])
            && r[0] <= p[0].max(q[0])
            && r[1] >= p[1].min(q[1])
            && r[1] <= p[1].max(q[1])
    };
    on(c, d, a, d1) || on(c, d, b, d2) || on(a, b, c, d3) || on(a, b, d, d4)
}

/// Whether point `p` lies inside or on the boundary of the simple polygon `poly`
/// (vertices in either orientation) [m]: even-odd crossings, boundary included.
pub fn point_in_polygon(poly: &[Point], p: Point) -> bool {
    let n = poly.len();
    let mut inside = false;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if point_segment_distance(p, a, b) == 0.0 {
            return true;
        }
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// Distance from point `p` to the closed segment ab [m].
pub fn point_segment_distance(p: Point, a: Point, b: Point) -> f64 {
    let (ux, uy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = ux * ux + uy * uy;
    let s = if len2 > 0.0 {
        (((p[0] - a[0]) * ux + (p[1] - a[1]) * uy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (dx, dy) = (a[0] + s * ux - p[0], a[1] + s * uy - p[1]);
    (dx * dx + dy * dy).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arc_matches_rotation_about_icr() {
        let (v, w, t) = (0.7, -0.4, 3.0);
        let p = Pose2::after_arc(v, w, t);
        // The ICR sits at (0, v/ω); the origin stays at distance |v/ω| from it.
        let r = v / w;
        assert!(((p.x).hypot(p.y - r) - r.abs()).abs() < 1e-12);
        assert!((p.theta - w * t).abs() < 1e-15);
    }

    #[test]
    fn transform_round_trip() {
        let pose = Pose2::new(1.0, -2.0, 0.3);
        let q = pose.inverse_transform(pose.transform([0.4, 0.9]));
        assert!((q[0] - 0.4).abs() < 1e-12 && (q[1] - 0.9).abs() < 1e-12);
    }

    #[test]
    fn segment_cases() {
        assert!(segments_intersect([0., 0.], [1., 1.], [0., 1.], [1., 0.]));
        assert!(!segments_intersect([0., 0.], [1., 0.], [0., 1.], [1., 1.]));
        assert!(segments_intersect([0., 0.], [1., 0.], [1., 0.], [2., 5.]));
        assert!((point_segment_distance([0.5, 1.0], [0., 0.], [1., 0.]) - 1.0).abs() < 1e-15);
    }
}
