//! The exact reference checker: continuous geometry, independent of the table.
//!
//! A footprint polygon moving along a circular path first touches a static box when a
//! vertex of one meets an edge of the other. Along a circular path every robot-frame
//! point turns about the instantaneous centre of rotation (ICR) at (0, v/ω), and every
//! world point turns about it the other way in the robot frame; so each candidate
//! contact is a circle (or, for ω = 0, a line) crossing a segment or circle, solved in
//! closed form. For the footprint grown by `grow` [m] the same holds with the edges
//! offset by `grow` and the vertices widened into circles of radius `grow`.
//!
//! This is slow (every vertex against every box) and only meant for tests and
//! cross-checks.

use crate::geometry::{
    point_in_polygon, point_segment_distance, segments_intersect, Footprint, Point,
};
use crate::paths::CircularPath;

/// Whether the convex polygon `poly` [m] (counter-clockwise) meets the closed box
/// `[xmin, ymin, xmax, ymax]` [m] (separating-axis test).
pub fn convex_meets_box(poly: &[Point], b: [f64; 4]) -> bool {
    let (mut x0, mut y0, mut x1, mut y1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for v in poly {
        x0 = x0.min(v[0]);
        y0 = y0.min(v[1]);
        x1 = x1.max(v[0]);
        y1 = y1.max(v[1]);
    }
    if x1 < b[0] || x0 > b[2] || y1 < b[1] || y0 > b[3] {
        return false;
    }
    let corners = box_corners(b);
    let n = poly.len();
    for i in 0..n {
        let (p, q) = (poly[i], poly[(i + 1) % n]);
        // Every box corner strictly outside this edge: separated.
        if corners
            .iter()
            .all(|&c| crate::geometry::cross(p, q, c) < 0.0)
        {
            return false;
        }
    }
    true
}

fn box_corners(b: [f64; 4]) -> [Point; 4] {
    [[b[0], b[1]], [b[2], b[1]], [b[2], b[3]], [b[0], b[3]]]
}

fn box_edges(b: [f64; 4]) -> [(Point, Point); 4] {
    let c = box_corners(b);
    [(c[0], c[1]), (c[1], c[2]), (c[2], c[3]), (c[3], c[0])]
}

/// Distance between a simple polygon and a closed box [m]; 0 when they overlap.
pub fn polygon_box_distance(poly: &[Point], b: [f64; 4]) -> f64 {
    let n = poly.len();
    let corners = box_corners(b);
    let inside_box = |p: Point| p[0] >= b[0] && p[0] <= b[2] && p[1] >= b[1] && p[1] <= b[3];
    if poly.iter().any(|&p| inside_box(p)) || corners.iter().any(|&c| point_in_polygon(poly, c)) {
        return 0.0;
    }
    let mut d = f64::INFINITY;
    for i in 0..n {
        let (p, q) = (poly[i], poly[(i + 1) % n]);
        for (r, s) in box_edges(b) {
            if segments_intersect(p, q, r, s) {
                return 0.0;
            }
            d = d
                .min(point_segment_distance(p, r, s))
                .min(point_segment_distance(r, p, q));
        }
    }
    d
}

/// The motion of a point under the path: a circle about `centre` at angular rate
/// `rate` [rad/s], or (when `rate` is 0) a line at velocity `vel` [m/s].
#[derive(Clone, Copy)]
enum Motion {
    Turn { centre: Point, rate: f64 },
    Slide { vel: Point },
}

impl Motion {
    /// Motion of robot-frame points seen in the world (sign +1), or of world points
    /// seen in the robot frame (sign −1).
    fn of(path: &CircularPath, sign: f64) -> Self {
        if path.omega.abs() < 1e-12 {
            Motion::Slide {
                vel: [sign * path.v, 0.0],
            }
        } else {
            Motion::Turn {
                centre: [0.0, path.v / path.omega],
                rate: sign * path.omega,
            }
        }
    }

    /// Earliest time in [t_start, t_end] at which point `p0` (its position at t = 0)
    /// lies on the closed segment ab.
    fn hit_segment(&self, p0: Point, a: Point, b: Point, t_start: f64, t_end: f64) -> Option<f64> {
        match *self {
            Motion::Slide { vel } => {
                // p0 + vel·t = a + s·(b − a), s in [0, 1].
                let (ux, uy) = (b[0] - a[0], b[1] - a[1]);
                let den = vel[0] * uy - vel[1] * ux;
                if den.abs() < 1e-300 {
                    return None; // parallel: the endpoints' own events cover it
                }
                let (wx, wy) = (a[0] - p0[0], a[1] - p0[1]);
                let t = (wx * uy - wy * ux) / den;
                let s = (wx * vel[1] - wy * vel[0]) / den;
                (t >= t_start && t <= t_end && (-1e-12..=1.0 + 1e-12).contains(&s)).then_some(t)
            }
            Motion::Turn { centre, rate } => {
                let radius = (p0[0] - centre[0]).hypot(p0[1] - centre[1]);
                let mut best: Option<f64> = None;
                for q in circle_segment(centre, radius, a, b) {
                    best = earliest(best, self.time_to(p0, q, rate, centre, t_start, t_end));
                }
                best
            }
        }
    }

    /// Earliest time in [t_start, t_end] at which point `p0` comes within `rad` [m]
    /// of the fixed point `q`.
    fn hit_circle(&self, p0: Point, q: Point, rad: f64, t_start: f64, t_end: f64) -> Option<f64> {
        match *self {
            Motion::Slide { vel } => {
                // |p0 + vel·t − q| = rad: the smaller root.
                let (dx, dy) = (p0[0] - q[0], p0[1] - q[1]);
                let a = vel[0] * vel[0] + vel[1] * vel[1];
                if a == 0.0 {
                    return None;
                }
                let bb = 2.0 * (dx * vel[0] + dy * vel[1]);
                let c = dx * dx + dy * dy - rad * rad;
                let disc = bb * bb - 4.0 * a * c;
                if disc < 0.0 {
                    return None;
                }
                let t = (-bb - disc.sqrt()) / (2.0 * a);
                (t >= t_start && t <= t_end).then_some(t)
            }
            Motion::Turn { centre, rate } => {
                let radius = (p0[0] - centre[0]).hypot(p0[1] - centre[1]);
                let mut best = None;
                for z in circle_circle(centre, radius, q, rad) {
                    best = earliest(best, self.time_to(p0, z, rate, centre, t_start, t_end));
                }
                best
            }
        }
    }

    /// Time in [t_start, t_end] when `p0`, turning about `centre` at `rate`, first
    /// reaches the point `q` of its circle.
    fn time_to(
        &self,
        p0: Point,
        q: Point,
        rate: f64,
        centre: Point,
        t_start: f64,
        t_end: f64,
    ) -> Option<f64> {
        let a0 = (p0[1] - centre[1]).atan2(p0[0] - centre[0]);
        let a1 = (q[1] - centre[1]).atan2(q[0] - centre[0]);
        let tau = std::f64::consts::TAU;
        let mut d = ((a1 - a0) * rate.signum()).rem_euclid(tau);
        // A point that starts on the target shows an angle a rounding error short of
        // a full turn: that is the start, not a turn later.
        if d > tau - 1e-9 {
            d = 0.0;
        }
        let period = tau / rate.abs();
        let mut t = d / rate.abs();
        // The first passage at or after t_start.
        if t < t_start {
            t += ((t_start - t) / period).ceil() * period;
        }
        (t <= t_end).then_some(t)
    }
}

fn earliest(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(x), Some(y)) => Some(x.min(y)),
        (x, None) => x,
        (None, y) => y,
    }
}

/// Points where the circle (c, rad) meets the closed segment ab.
fn circle_segment(c: Point, rad: f64, a: Point, b: Point) -> Vec<Point> {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let (fx, fy) = (a[0] - c[0], a[1] - c[1]);
    let qa = dx * dx + dy * dy;
    let qb = 2.0 * (fx * dx + fy * dy);
    let qc = fx * fx + fy * fy - rad * rad;
    let disc = qb * qb - 4.0 * qa * qc;
    if qa == 0.0 || disc < 0.0 {
        return Vec::new();
    }
    let sq = disc.sqrt();
    [(-qb - sq) / (2.0 * qa), (-qb + sq) / (2.0 * qa)]
        .into_iter()
        .filter(|s| (-1e-12..=1.0 + 1e-12).contains(s))
        .map(|s| [a[0] + s * dx, a[1] + s * dy])
        .collect()
}

/// Points where circles (c0, r0) and (c1, r1) meet.
fn circle_circle(c0: Point, r0: f64, c1: Point, r1: f64) -> Vec<Point> {
    let (dx, dy) = (c1[0] - c0[0], c1[1] - c0[1]);
    let d = dx.hypot(dy);
    if d == 0.0 || d > r0 + r1 || d < (r0 - r1).abs() {
        return Vec::new();
    }
    let a = (r0 * r0 - r1 * r1 + d * d) / (2.0 * d);
    let h = (r0 * r0 - a * a).max(0.0).sqrt();
    let (mx, my) = (c0[0] + a * dx / d, c0[1] + a * dy / d);
    vec![
        [mx - h * dy / d, my + h * dx / d],
        [mx + h * dy / d, my - h * dx / d],
    ]
}

/// Offsets segment ab by `g` [m] to both sides.
fn offsets(a: Point, b: Point, g: f64) -> [(Point, Point); 2] {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l = dx.hypot(dy);
    let (nx, ny) = (-dy / l * g, dx / l * g);
    [
        ([a[0] + nx, a[1] + ny], [b[0] + nx, b[1] + ny]),
        ([a[0] - nx, a[1] - ny], [b[0] - nx, b[1] - ny]),
    ]
}

/// First time in [t_start, horizon] [s] at which `footprint`, grown by `grow` [m] on
/// every side, touches one of the closed `boxes` `[xmin, ymin, xmax, ymax]` [m] (in
/// the frame of the path's start) while driving `path`; `None` if it never does.
pub fn first_contact(
    path: &CircularPath,
    footprint: &Footprint,
    boxes: &[[f64; 4]],
    grow: f64,
    t_start: f64,
) -> Option<f64> {
    let t_end = path.horizon;
    if t_start > t_end {
        return None;
    }
    let fwd = Motion::of(path, 1.0);
    let back = Motion::of(path, -1.0);
    let pose0 = path.pose_at(t_start);
    let mut best: Option<f64> = None;
    for poly in footprint.polygons() {
        let verts = poly.vertices();
        let world0: Vec<Point> = verts.iter().map(|&v| pose0.transform(v)).collect();
        let start_world: Vec<Point> = verts
            .iter()
            .map(|&v| path.pose_at(0.0).transform(v))
            .collect();
        for &b in boxes {
            // A touch at the start within rounding (1e-12 m) is a touch.
            if polygon_box_distance(&world0, b) <= grow + 1e-12 {
                return Some(t_start);
            }
            // Footprint vertices (world frame) against the box's edges (offset).
            for &v in &start_world {
                for (a, e) in box_edges(b) {
                    if grow == 0.0 {
                        best = earliest(best, fwd.hit_segment(v, a, e, t_start, t_end));
                    } else {
                        for (oa, ob) in offsets(a, e, grow) {
                            best = earliest(best, fwd.hit_segment(v, oa, ob, t_start, t_end));
                        }
                    }
                }
                if grow > 0.0 {
                    for c in box_corners(b) {
                        best = earliest(best, fwd.hit_circle(v, c, grow, t_start, t_end));
                    }
                }
            }
            // Box corners (robot frame) against the footprint's edges (offset).
            let n = verts.len();
            for c in box_corners(b) {
                for i in 0..n {
                    let (a, e) = (verts[i], verts[(i + 1) % n]);
                    if grow == 0.0 {
                        best = earliest(best, back.hit_segment(c, a, e, t_start, t_end));
                    } else {
                        for (oa, ob) in offsets(a, e, grow) {
                            best = earliest(best, back.hit_segment(c, oa, ob, t_start, t_end));
                        }
                    }
                }
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square_fp() -> Footprint {
        Footprint::from_vertices(vec![[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]).unwrap()
    }

    #[test]
    fn straight_into_a_box() {
        let p = CircularPath {
            v: 1.0,
            omega: 0.0,
            horizon: 4.0,
        };
        let t = first_contact(&p, &square_fp(), &[[2.0, -0.1, 2.1, 0.1]], 0.0, 0.0).unwrap();
        assert!((t - 1.5).abs() < 1e-12);
        let g = first_contact(&p, &square_fp(), &[[2.0, -0.1, 2.1, 0.1]], 0.25, 0.0).unwrap();
        assert!((g - 1.25).abs() < 1e-12);
        // Beside the path, farther than half the width: never.
        assert!(first_contact(&p, &square_fp(), &[[2.0, 0.6, 2.1, 0.7]], 0.0, 0.0).is_none());
        // Grown by 0.2 m it reaches a box 0.1 m off its side at 1.5 − √(0.2² − 0.1²).
        let g = first_contact(&p, &square_fp(), &[[2.0, 0.6, 2.1, 0.7]], 0.2, 0.0).unwrap();
        assert!((g - (1.5 - (0.04f64 - 0.01).sqrt())).abs() < 1e-12);
    }

    #[test]
    fn turning_on_the_spot() {
        // A 1 × 0.2 bar turning about its centre meets a box at distance 0.45 from the
        // centre on the y axis after its corner sweeps there.
        let bar =
            Footprint::from_vertices(vec![[-0.5, -0.1], [0.5, -0.1], [0.5, 0.1], [-0.5, 0.1]])
                .unwrap();
        let p = CircularPath {
            v: 0.0,
            omega: 1.0,
            horizon: 4.0,
        };
        let t = first_contact(&p, &bar, &[[-0.01, 0.45, 0.01, 0.47]], 0.0, 0.0).unwrap();
        // Corner (0.5, 0.1) at radius √0.26 reaches y = 0.45 first... check by sampling.
        let mut ts = None;
        for k in 0..400_000 {
            let tt = k as f64 * 1e-5;
            let pose = p.pose_at(tt);
            let w: Vec<Point> = bar.polygons()[0]
                .vertices()
                .iter()
                .map(|&v| pose.transform(v))
                .collect();
            if polygon_box_distance(&w, [-0.01, 0.45, 0.01, 0.47]) == 0.0 {
                ts = Some(tt);
                break;
            }
        }
        assert!((t - ts.unwrap()).abs() < 2e-5, "{t} vs {ts:?}");
    }

    #[test]
    fn touching_at_the_start_within_rounding_is_a_touch() {
        // The box sits exactly `grow` below the footprint's bottom edge (0.3 − 0.25
        // is 0.05 plus a rounding error): grown by 0.05 m it touches at once.
        let fp =
            Footprint::from_vertices(vec![[-0.5, -0.25], [0.2, -0.25], [0.2, 0.25], [-0.5, 0.25]])
                .unwrap();
        let p = CircularPath {
            v: -0.81,
            omega: 0.48,
            horizon: 1.7,
        };
        assert_eq!(
            first_contact(&p, &fp, &[[-0.30, -0.35, -0.25, -0.30]], 0.05, 0.0),
            Some(0.0)
        );
    }

    #[test]
    fn start_overlap_is_time_zero() {
        let p = CircularPath {
            v: 1.0,
            omega: 0.5,
            horizon: 4.0,
        };
        assert_eq!(
            first_contact(&p, &square_fp(), &[[0.0, 0.0, 0.1, 0.1]], 0.0, 0.0),
            Some(0.0)
        );
    }
}
