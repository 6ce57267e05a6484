//! The walking people as the collision engine's timed obstacles (see
//! [`super::Prediction`]): each person's disc at constant velocity, window after
//! window, marked by cells on its rim.

use crate::grid::{GridSpec, TimedCell};

use super::{Prediction, TrackedPerson};

/// Writes into `out` the timed cells of the walking `people` (robot frame) predicted
/// by `pr` on the grid `spec`, leaving out windows that the chair, at most
/// `reach_speed` [m/s] with a body of reach `body` [m], cannot get to.
pub fn mark_people(
    pr: &Prediction,
    spec: &GridSpec,
    people: &[TrackedPerson],
    reach_speed: f64,
    body: f64,
    out: &mut Vec<TimedCell>,
) {
    out.clear();
    let windows = if pr.horizon > 0.0 {
        (pr.horizon / pr.window).ceil() as usize
    } else {
        0
    };
    for p in people {
        let speed = p.vel[0].hypot(p.vel[1]);
        if speed < 0.05 {
            continue;
        }
        let (q, v) = (p.pos, p.vel);
        for w in 0..windows {
            let t0 = w as f64 * pr.window;
            let t1 = ((w + 1) as f64 * pr.window).min(pr.horizon);
            let tm = 0.5 * (t0 + t1);
            let c = [q[0] + v[0] * tm, q[1] + v[1] * tm];
            let r = p.radius + 0.5 * speed * (t1 - t0) + pr.margin + 0.5 * pr.spacing;
            // Out of the chair's reach within the window: nothing to mark.
            if c[0].hypot(c[1]) - r > reach_speed * t1 + body {
                continue;
            }
            let n = ((std::f64::consts::TAU * r / pr.spacing).ceil() as usize).max(8);
            let mut last = u32::MAX;
            for k in 0..n {
                let (sa, ca) = (std::f64::consts::TAU * k as f64 / n as f64).sin_cos();
                if let Some(cell) = spec.cell_of([c[0] + r * ca, c[1] + r * sa]) {
                    if cell != last {
                        out.push(TimedCell {
                            cell,
                            t0: t0 as f32,
                            t1: t1 as f32,
                        });
                        last = cell;
                    }
                }
            }
        }
    }
}
