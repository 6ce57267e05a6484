//! The robot-centred local grid cut from a world map at a pose: a conservative
//! rasteriser of the map's blocked cells (and, optionally, of what lies off the map)
//! into the local grid's cells.

use super::{OccupancyMap, OCCUPIED};
use crate::geometry::{Point, Pose2};
use crate::grid::{GridSpec, Occupancy};

/// Tolerance of the local-grid rasteriser [cells]: overlaps thinner than this are
/// rounding noise of aligned grids, not contact.
const EPS: f64 = 1e-6;

impl OccupancyMap {
    /// The robot-centred local grid `spec` cut at the robot's world `pose` [m, rad].
    ///
    /// Conservative: every local cell whose square overlaps (with positive area, to
    /// within 10⁻⁶ of a local cell) the square of an occupied map cell is occupied.
    /// With `unknown_is_occupied`, unknown cells and everything outside the map count
    /// as occupied too; otherwise both count as free. A non-finite pose occupies every
    /// cell. Visits only the map cells under the local grid.
    pub fn local_occupancy(
        &self,
        pose: Pose2,
        spec: &GridSpec,
        unknown_is_occupied: bool,
    ) -> Occupancy {
        let mut cells = Vec::new();
        self.local_occupancy_into(pose, spec, unknown_is_occupied, &mut cells);
        Occupancy::from_cells(spec, &cells).expect("cells are marked only inside the grid")
    }

    /// As [`local_occupancy`](Self::local_occupancy), writing the occupied local cell
    /// indices, sorted and unique, into `out` (cleared first; its allocation is reused).
    pub fn local_occupancy_into(
        &self,
        pose: Pose2,
        spec: &GridSpec,
        unknown_is_occupied: bool,
        out: &mut Vec<u32>,
    ) {
        let mut marks = Marks::new(spec);
        if [pose.x, pose.y, pose.theta].iter().all(|v| v.is_finite()) {
            let offset = [spec.i_min as f64, spec.j_min as f64];
            let to_local = CellAffine::new(
                self.origin,
                self.resolution,
                [0.0; 2],
                pose,
                spec.resolution,
                offset,
            );
            let to_map = CellAffine::new(
                pose,
                spec.resolution,
                offset,
                self.origin,
                self.resolution,
                [0.0; 2],
            );
            let blocked = |v: i8| v >= OCCUPIED || (unknown_is_occupied && v < 0);
            self.mark_cells(&mut marks, &to_local, &to_map, blocked);
            if unknown_is_occupied {
                self.mark_outside(&mut marks, &to_map);
            }
        } else {
            marks.fill_all();
        }
        marks.collect_into(out);
    }

    /// Marks the local cells under the blocked map cells, walking runs of blocked cells
    /// in each map row (a run is one rectangle) inside the local grid's bounding box.
    fn mark_cells(
        &self,
        marks: &mut Marks,
        to_local: &CellAffine,
        to_map: &CellAffine,
        blocked: impl Fn(i8) -> bool,
    ) {
        let (nx, ny) = (marks.nx as f64, marks.ny as f64);
        let corners = [[0.0, 0.0], [nx, 0.0], [0.0, ny], [nx, ny]].map(|p| to_map.apply(p));
        let (cols, rows) = bounds(&corners);
        let (c0, c1) = (floor_in(cols[0], self.width), ceil_in(cols[1], self.width));
        let (r0, r1) = (
            floor_in(rows[0], self.height),
            ceil_in(rows[1], self.height),
        );
        let w = self.width as usize;
        for r in r0..r1 {
            let row = &self.data[r * w..(r + 1) * w];
            let mut c = c0;
            while c < c1 {
                if !blocked(row[c]) {
                    c += 1;
                    continue;
                }
                let start = c;
                while c < c1 && blocked(row[c]) {
                    c += 1;
                }
                let (a, b, y) = (start as f64, c as f64, r as f64);
                let quad = [[a, y], [b, y], [b, y + 1.0], [a, y + 1.0]].map(|p| to_local.apply(p));
                marks.fill_convex(&quad);
            }
        }
    }

    /// Marks the local cells not wholly inside the map: a square lies inside the (convex)
    /// map rectangle exactly when its four corners do.
    fn mark_outside(&self, marks: &mut Marks, to_map: &CellAffine) {
        let (w, h) = (self.width as f64, self.height as f64);
        let inside = |u: usize, v: usize| {
            let [c, r] = to_map.apply([u as f64, v as f64]);
            (-EPS..=w + EPS).contains(&c) && (-EPS..=h + EPS).contains(&r)
        };
        let (nx, ny) = (marks.nx, marks.ny);
        if [(0, 0), (nx, 0), (0, ny), (nx, ny)]
            .iter()
            .all(|&(u, v)| inside(u, v))
        {
            return;
        }
        let mut below: Vec<bool> = (0..=nx).map(|u| inside(u, 0)).collect();
        let mut above = vec![false; nx + 1];
        for j in 0..ny {
            for (u, a) in above.iter_mut().enumerate() {
                *a = inside(u, j + 1);
            }
            for i in 0..nx {
                if !(below[i] && below[i + 1] && above[i] && above[i + 1]) {
                    marks.set_run(j, i, i + 1);
                }
            }
            std::mem::swap(&mut below, &mut above);
        }
    }
}

/// `[min, max]` of the first and of the second coordinates of `points`.
fn bounds(points: &[Point]) -> ([f64; 2], [f64; 2]) {
    let fold = |k: usize| {
        points
            .iter()
            .fold([f64::INFINITY, f64::NEG_INFINITY], |[lo, hi], p| {
                [lo.min(p[k]), hi.max(p[k])]
            })
    };
    (fold(0), fold(1))
}

/// ⌊x⌋ clamped to [0, n] (NaN gives 0).
fn floor_in(x: f64, n: impl Into<u64>) -> usize {
    x.floor().clamp(0.0, n.into() as f64) as usize
}

/// ⌈x⌉ clamped to [0, n] (NaN gives 0).
fn ceil_in(x: f64, n: impl Into<u64>) -> usize {
    x.ceil().clamp(0.0, n.into() as f64) as usize
}

/// The affine map from the cell coordinates of one grid to those of another, each grid
/// given by its frame's world pose, its cell side [m] and its index offset [cells].
struct CellAffine {
    o: Point,
    ex: Point,
    ey: Point,
}

impl CellAffine {
    fn new(
        from: Pose2,
        from_res: f64,
        from_off: Point,
        to: Pose2,
        to_res: f64,
        to_off: Point,
    ) -> Self {
        let [x, y] =
            to.inverse_transform(from.transform([from_off[0] * from_res, from_off[1] * from_res]));
        let (s, c) = (from.theta - to.theta).sin_cos();
        let k = from_res / to_res;
        Self {
            o: [x / to_res - to_off[0], y / to_res - to_off[1]],
            ex: [c * k, s * k],
            ey: [-s * k, c * k],
        }
    }

    #[inline]
    fn apply(&self, p: Point) -> Point {
        [
            self.o[0] + p[0] * self.ex[0] + p[1] * self.ey[0],
            self.o[1] + p[0] * self.ex[1] + p[1] * self.ey[1],
        ]
    }
}

/// Local cells marked so far: one bit per cell, in the grid's index order, so that
/// collecting them gives sorted, unique indices.
struct Marks {
    nx: usize,
    ny: usize,
    words: Vec<u64>,
}

impl Marks {
    fn new(spec: &GridSpec) -> Self {
        let (nx, ny) = (spec.nx as usize, spec.ny as usize);
        Self {
            nx,
            ny,
            words: vec![0; (nx * ny).div_ceil(64)],
        }
    }

    fn fill_all(&mut self) {
        for j in 0..self.ny {
            self.set_run(j, 0, self.nx);
        }
    }

    /// Marks cells i0..i1 of row j.
    fn set_run(&mut self, j: usize, i0: usize, i1: usize) {
        let (mut k, end) = (j * self.nx + i0, j * self.nx + i1);
        while k < end {
            let (word, bit) = (k / 64, k % 64);
            let n = (64 - bit).min(end - k);
            let mask = if n == 64 {
                !0
            } else {
                ((1u64 << n) - 1) << bit
            };
            self.words[word] |= mask;
            k += n;
        }
    }

    /// Marks every cell that a convex polygon (in cell coordinates from the grid's
    /// corner) overlaps with positive area: row by row, the polygon's x-extent within
    /// the row's strip gives the run of cells.
    fn fill_convex(&mut self, poly: &[Point]) {
        let (xs, ys) = bounds(poly);
        if xs[1] <= EPS || xs[0] >= self.nx as f64 - EPS {
            return;
        }
        let (j0, j1) = (
            floor_in(ys[0] + EPS, self.ny as u64),
            ceil_in(ys[1] - EPS, self.ny as u64),
        );
        for j in j0..j1 {
            let (lo, hi) = ((j as f64).max(ys[0]), (j as f64 + 1.0).min(ys[1]));
            let [xlo, xhi] = x_extent(poly, lo, hi);
            let (i0, i1) = (
                floor_in(xlo + EPS, self.nx as u64),
                ceil_in(xhi - EPS, self.nx as u64),
            );
            if i0 < i1 {
                self.set_run(j, i0, i1);
            }
        }
    }

    fn collect_into(&self, out: &mut Vec<u32>) {
        out.clear();
        for (w, &word) in self.words.iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                out.push((w * 64) as u32 + bits.trailing_zeros());
                bits &= bits - 1;
            }
        }
    }
}

/// `[min, max]` x of a convex polygon clipped to the strip lo ≤ y ≤ hi: over its
/// vertices inside the strip and its edges' crossings of the strip's two lines.
fn x_extent(poly: &[Point], lo: f64, hi: f64) -> [f64; 2] {
    let mut ext = [f64::INFINITY, f64::NEG_INFINITY];
    let mut take = |x: f64| ext = [ext[0].min(x), ext[1].max(x)];
    for (k, a) in poly.iter().enumerate() {
        let b = poly[(k + 1) % poly.len()];
        if (lo..=hi).contains(&a[1]) {
            take(a[0]);
        }
        for y in [lo, hi] {
            if (a[1] - y) * (b[1] - y) < 0.0 {
                take(a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]));
            }
        }
    }
    ext
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::*;
    use super::super::{FREE, UNKNOWN};
    use super::*;
    use std::f64::consts::PI;

    /// A free cell of `map` whose 1 m surroundings are all known, near the map's centre.
    fn free_pose(map: &OccupancyMap) -> Pose2 {
        let k = (1.0 / map.resolution()) as i64;
        let (w, h) = (map.width() as i64, map.height() as i64);
        let mut best = None;
        for row in k..h - k {
            for col in k..w - k {
                let clear = (-k..=k).step_by(k as usize / 4).all(|d| {
                    [(col + d, row), (col, row + d)]
                        .iter()
                        .all(|&(c, r)| map.value(c as u32, r as u32) == FREE)
                });
                let dist = (col - w / 2).pow(2) + (row - h / 2).pow(2);
                if clear && best.is_none_or(|(d, _)| dist < d) {
                    best = Some((dist, (col as u32, row as u32)));
                }
            }
        }
        let (_, (col, row)) = best.expect("a free pose");
        let [x, y] = map.cell_centre(col, row);
        Pose2::new(x, y, 0.7)
    }

    #[test]
    fn local_grid_of_a_real_map() {
        let spec = GridSpec::paper();
        for rel in [
            "nav2/warehouse.yaml",
            "nav2/tb3_sandbox.yaml",
            "mrpb/office02/map.yaml",
            "aws-small-house/map.yaml",
        ] {
            let map = real_map(rel);
            let pose = free_pose(&map);
            let t = std::time::Instant::now();
            let occ = map.local_occupancy(pose, &spec, false);
            let ms = t.elapsed().as_secs_f64() * 1e3;
            let n = occ.cells().len();
            eprintln!("{rel}: {n} occupied local cells at {pose:?} in {ms:.2} ms");
            assert!(n > 100 && n < spec.cells() / 2, "{rel}: {n} occupied cells");
            // The robot's own cell is free, and every occupied map cell near the robot
            // marks the local cell under its centre.
            assert!(!occ.cells().contains(&spec.cell_of([0.0, 0.0]).unwrap()));
            let (c0, r0) = map.world_to_cell(pose.x, pose.y).unwrap();
            let mut checked = 0;
            for row in r0.saturating_sub(60)..r0 + 60 {
                for col in c0.saturating_sub(60)..c0 + 60 {
                    if map.is_occupied(col, row) {
                        let local = pose.inverse_transform(map.cell_centre(col, row));
                        if let Some(cell) = spec.cell_of(local) {
                            assert!(
                                occ.cells().binary_search(&cell).is_ok(),
                                "{rel}: ({col}, {row}) missed"
                            );
                            checked += 1;
                        }
                    }
                }
            }
            assert!(checked > 0, "{rel}: no occupied map cell near the pose");
            let t = std::time::Instant::now();
            let unknown = map.local_occupancy(pose, &spec, true);
            let ms = t.elapsed().as_secs_f64() * 1e3;
            eprintln!(
                "{rel}: {} with unknown occupied, in {ms:.2} ms",
                unknown.cells().len()
            );
            assert!(unknown.cells().len() >= n);
        }
    }

    /// A square cell as four corners, counter-clockwise.
    fn square(x: f64, y: f64, side: f64) -> [Point; 4] {
        [[x, y], [x + side, y], [x + side, y + side], [x, y + side]]
    }

    /// How far apart two convex polygons are along their edge normals: > 0 when
    /// separated, < 0 when they overlap (by at least that much on every axis) [m].
    fn separation(a: &[Point], b: &[Point]) -> f64 {
        let mut gap = f64::NEG_INFINITY;
        for poly in [a, b] {
            for k in 0..poly.len() {
                let (p, q) = (poly[k], poly[(k + 1) % poly.len()]);
                let len = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
                let n = [-(q[1] - p[1]) / len, (q[0] - p[0]) / len];
                let proj = |s: &[Point]| {
                    bounds(
                        &s.iter()
                            .map(|v| [v[0] * n[0] + v[1] * n[1], 0.0])
                            .collect::<Vec<_>>(),
                    )
                    .0
                };
                let (pa, pb) = (proj(a), proj(b));
                gap = gap.max(pa[0] - pb[1]).max(pb[0] - pa[1]);
            }
        }
        gap
    }

    /// Reference cut by brute force: local cells that overlap a blocked map cell, or
    /// stick out of the map, by more than `tol` [m].
    fn reference(
        map: &OccupancyMap,
        pose: Pose2,
        spec: &GridSpec,
        unknown: bool,
        tol: f64,
    ) -> Vec<u32> {
        let to_world = |p: Point| pose.transform(p);
        let r = map.resolution();
        let map_cells: Vec<[Point; 4]> = (0..map.height())
            .flat_map(|row| (0..map.width()).map(move |col| (col, row)))
            .filter(|&(c, w)| map.is_occupied(c, w) || (unknown && map.value(c, w) < 0))
            .map(|(c, w)| square(c as f64 * r, w as f64 * r, r).map(|p| map.origin().transform(p)))
            .collect();
        let (mw, mh) = (map.width() as f64 * r, map.height() as f64 * r);
        (0..spec.cells() as u32)
            .filter(|&k| {
                let b = spec.cell_box(k);
                let sq = square(b[0], b[1], spec.resolution).map(to_world);
                let outside = sq.iter().any(|&p| {
                    let [x, y] = map.origin().inverse_transform(p);
                    x < -tol || y < -tol || x > mw + tol || y > mh + tol
                });
                (unknown && outside) || map_cells.iter().any(|m| separation(m, &sq) < -tol)
            })
            .collect()
    }

    fn assert_between(got: &[u32], strict: &[u32], loose: &[u32], what: &str) {
        let missed: Vec<_> = strict
            .iter()
            .filter(|c| got.binary_search(c).is_err())
            .collect();
        let extra: Vec<_> = got
            .iter()
            .filter(|c| loose.binary_search(c).is_err())
            .collect();
        assert!(
            missed.is_empty() && extra.is_empty(),
            "{what}: missed {missed:?}, extra {extra:?}"
        );
    }

    #[test]
    fn one_cell_seen_rotated_by_30_degrees() {
        // One occupied 0.1 m cell over [0.5, 0.6]² m, seen from (0.3, 0.2) heading 30°.
        let mut values = vec![FREE; 100];
        values[5 * 10 + 5] = OCCUPIED;
        let map = OccupancyMap::from_values(0.1, Pose2::default(), 10, 10, values).unwrap();
        let spec = GridSpec::centred(0.05, 1.0, 1.0).unwrap();
        let pose = Pose2::new(0.3, 0.2, PI / 6.0);
        let occ = map.local_occupancy(pose, &spec, false);
        let want = reference(&map, pose, &spec, false, 1e-9);
        assert_eq!(occ.cells(), want);
        // Robot frame: the cell's centre (0.55, 0.55) lies at (0.392, 0.178), its corners
        // at (0.323, 0.160), (0.410, 0.110), (0.460, 0.196), (0.373, 0.246): local columns
        // 6..=9 and rows 2..=4, less cell (9, 2), which the square's right corner misses
        // (at y = 0.15 the square ends at x = 0.433 < 0.45).
        let centre = spec.cell_of(pose.inverse_transform([0.55, 0.55])).unwrap();
        assert_eq!(spec.ij(centre), (7, 3));
        let ij: Vec<_> = occ.cells().iter().map(|&c| spec.ij(c)).collect();
        let want: Vec<_> = (2..=4)
            .flat_map(|j| (6..=9).map(move |i| (i, j)))
            .filter(|&c| c != (9, 2))
            .collect();
        assert_eq!(ij, want);
    }

    #[test]
    fn aligned_grids_mark_exactly_the_covered_cells() {
        let mut values = vec![FREE; 400];
        values[10 * 20 + 10] = OCCUPIED;
        let map =
            OccupancyMap::from_values(0.1, Pose2::new(-1.0, -1.0, 0.0), 20, 20, values).unwrap();
        let spec = GridSpec::centred(0.02, 1.0, 1.0).unwrap();
        let occ = map.local_occupancy(Pose2::default(), &spec, false);
        let ij: Vec<_> = occ.cells().iter().map(|&c| spec.ij(c)).collect();
        let want: Vec<_> = (0..5).flat_map(|j| (0..5).map(move |i| (i, j))).collect();
        assert_eq!(ij, want);
        let same = GridSpec::centred(0.1, 1.0, 1.0).unwrap();
        let occ = map.local_occupancy(Pose2::default(), &same, false);
        assert_eq!(
            occ.cells().iter().map(|&c| same.ij(c)).collect::<Vec<_>>(),
            [(0, 0)]
        );
    }

    #[test]
    fn random_cuts_match_the_brute_force_reference() {
        let mut rng = Rng::from_env();
        let (w, h) = (12u32, 9u32);
        let values: Vec<i8> = (0..w * h)
            .map(|_| match rng.next() % 10 {
                0 | 1 => OCCUPIED,
                2 => UNKNOWN,
                _ => FREE,
            })
            .collect();
        let map =
            OccupancyMap::from_values(0.07, Pose2::new(0.3, -0.2, 0.4), w, h, values).unwrap();
        let spec = GridSpec::covering(0.05, -0.4, -0.3, 0.7, 0.35).unwrap();
        let mut out = Vec::new();
        for case in 0..cases().div_ceil(4) {
            let pose = Pose2::new(
                rng.uniform(-0.6, 1.2),
                rng.uniform(-0.5, 1.1),
                rng.uniform(-PI, PI),
            );
            for unknown in [false, true] {
                map.local_occupancy_into(pose, &spec, unknown, &mut out);
                let strict = reference(&map, pose, &spec, unknown, 1e-7);
                let loose = reference(&map, pose, &spec, unknown, -1e-7);
                assert_between(
                    &out,
                    &strict,
                    &loose,
                    &format!("case {case}, {pose:?}, unknown {unknown}"),
                );
            }
        }
    }

    #[test]
    fn off_the_map_and_bad_poses() {
        let map =
            OccupancyMap::from_values(0.1, Pose2::default(), 10, 10, vec![FREE; 100]).unwrap();
        let spec = GridSpec::centred(0.05, 1.0, 1.0).unwrap();
        let far = Pose2::new(1e300, -5.0, 0.3);
        assert!(map.local_occupancy(far, &spec, false).cells().is_empty());
        assert_eq!(
            map.local_occupancy(far, &spec, true).cells().len(),
            spec.cells()
        );
        let nan = Pose2::new(f64::NAN, 0.0, 0.0);
        assert_eq!(
            map.local_occupancy(nan, &spec, false).cells().len(),
            spec.cells()
        );
        // Centred on the map's corner, three quarters of the local grid are off the map.
        let corner = map.local_occupancy(Pose2::default(), &spec, true);
        assert_eq!(corner.cells().len(), spec.cells() * 3 / 4);
        let small = GridSpec::centred(0.05, 0.5, 0.5).unwrap();
        assert!(map
            .local_occupancy(Pose2::new(0.5, 0.5, 1.0), &small, true)
            .cells()
            .is_empty());
    }
}
