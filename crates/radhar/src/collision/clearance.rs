//! Clearance of each path: how far its swept footprint keeps from the obstacles.

use super::query::check_len;
use super::{CollisionTable, QueryError};
use crate::geometry::{Point, Pose2};
use crate::grid::{distance_transform, DistanceScratch, Occupancy};

/// Reusable working memory of [`CollisionTable::clearance`].
#[derive(Debug, Default, Clone)]
pub struct ClearanceScratch {
    dist: Vec<f32>,
    edt: DistanceScratch,
}

impl CollisionTable {
    /// Clearance of every path [m], user order: the distance from the footprint
    /// swept from t = 0 up to `free_time[k]` [s] to the nearest occupied static cell,
    /// accurate to about one cell; 0 for a path blocked at once, `f32::INFINITY` when
    /// the grid holds no obstacle.
    ///
    /// A swept region's boundary consists of the start and end footprints and the
    /// curves traced by the boundary points at a locally extreme distance from the
    /// centre of rotation (the vertices, and the feet of the perpendiculars from the
    /// centre onto the edges). Obstacles lie outside the swept region up to the
    /// collision-free time, so the nearest one is nearest to that boundary, which is
    /// sampled every cell against a distance transform of the grid.
    pub fn clearance(
        &self,
        occ: &Occupancy,
        footprint: usize,
        free_time: &[f32],
        scratch: &mut ClearanceScratch,
        out: &mut [f32],
    ) -> Result<(), QueryError> {
        self.layer(footprint)?;
        if occ.spec() != &self.spec {
            return Err(QueryError::GridMismatch {
                got: *occ.spec(),
                want: self.spec,
            });
        }
        check_len(free_time.len(), self.len())?;
        check_len(out.len(), self.len())?;
        if occ.cells().is_empty() {
            out.fill(f32::INFINITY);
            return Ok(());
        }
        distance_transform(&self.spec, occ.cells(), &mut scratch.dist, &mut scratch.edt);
        let fp = &self.footprints[footprint];
        let r = self.spec.resolution;
        let dist = &scratch.dist;
        // Distance from a point to the nearest occupied square, from cell centres.
        let at = |p: Point| -> f32 {
            match self.spec.cell_of(p) {
                Some(c) => (dist[c as usize] - r as f32).max(0.0),
                None => f32::INFINITY,
            }
        };
        for (k, path) in self.paths.paths().iter().enumerate() {
            let t_free = (free_time[k] as f64).clamp(0.0, path.horizon);
            let mut best = f32::INFINITY;
            // Start and end footprints.
            for pose in [Pose2::default(), path.pose_at(t_free)] {
                for poly in fp.polygons() {
                    for (a, b) in poly.edges() {
                        let (pa, pb) = (pose.transform(a), pose.transform(b));
                        let n = ((pa[0] - pb[0]).hypot(pa[1] - pb[1]) / r).ceil().max(1.0) as usize;
                        for s in 0..=n {
                            let u = s as f64 / n as f64;
                            best = best.min(at([
                                pa[0] + u * (pb[0] - pa[0]),
                                pa[1] + u * (pb[1] - pa[1]),
                            ]));
                        }
                    }
                }
            }
            // Curves traced by the locally extreme boundary points.
            if t_free > 0.0 {
                let centre = (path.omega.abs() > 1e-12).then(|| [0.0, path.v / path.omega]);
                for poly in fp.polygons() {
                    let mut tracers: Vec<Point> = poly.vertices().to_vec();
                    if let Some(c) = centre {
                        for (a, b) in poly.edges() {
                            let (ux, uy) = (b[0] - a[0], b[1] - a[1]);
                            let s = ((c[0] - a[0]) * ux + (c[1] - a[1]) * uy) / (ux * ux + uy * uy);
                            if s > 0.0 && s < 1.0 {
                                tracers.push([a[0] + s * ux, a[1] + s * uy]);
                            }
                        }
                    }
                    for p in tracers {
                        let travel = path.point_speed(p) * t_free;
                        let n = (travel / r).ceil() as usize;
                        for s in 1..n {
                            let pose = path.pose_at(t_free * s as f64 / n as f64);
                            best = best.min(at(pose.transform(p)));
                        }
                    }
                }
            }
            out[k] = if free_time[k] <= 0.0 { 0.0 } else { best };
        }
        Ok(())
    }
}
