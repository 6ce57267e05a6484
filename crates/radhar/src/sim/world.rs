//! The static world of the simulator: a raster of occupied cells in the world frame,
//! with its distance field for fast ray casting, contact tests and clearance.

use crate::geometry::{Footprint, Point, Pose2};
use crate::grid::map::OccupancyMap;
use crate::grid::raster::{spans_of_piece, RowRanges};
use crate::grid::{distance_transform, DistanceScratch, GridSpec};
use crate::kernel::{self, Kernel};

use super::scenario::Scenario;
use super::SimError;

/// The static world: cell (i, j) covers [i·r, (i+1)·r) × [j·r, (j+1)·r) of the world
/// frame [m], as the local grid's cells do in the robot frame. Everything outside the
/// raster is a wall.
#[derive(Debug, Clone)]
pub struct World {
    spec: GridSpec,
    occ: Vec<u8>,
    /// Distance from each cell centre to the nearest occupied cell centre [m].
    dist: Vec<f32>,
    /// The same in cells, 0 exactly at occupied cells: the ray caster's one lookup.
    skip: Vec<f32>,
}

/// Where a footprint touches the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Touch {
    /// Mean centre of the touched cells [m, world frame].
    pub at: Point,
    /// Number of touched cells.
    pub cells: u32,
}

impl World {
    /// Rasterises a scenario's world at `resolution` [m]: its drawn shapes, on top of
    /// its map file when it names one (unknown map cells count as occupied). Every
    /// cell that an obstacle's closed region meets is occupied (conservative).
    pub fn from_scenario(s: &Scenario, resolution: f64) -> Result<Self, SimError> {
        let map = match s.map_path() {
            Some(p) => Some(OccupancyMap::load(&p)?),
            None => None,
        };
        let bounds = match (s.world.bounds, &map) {
            (Some(b), _) => b,
            (None, Some(m)) => map_extent(m),
            (None, None) => unreachable!("checked when the scenario was read"),
        };
        let mut w = Self::empty(bounds, resolution)?;
        if let Some(m) = &map {
            w.add_map(m);
        }
        for piece in s.convex_obstacles() {
            w.add_convex(&piece);
        }
        w.finish();
        Ok(w)
    }

    /// A world from a map alone at the map's resolution (unknown counts as occupied).
    pub fn from_map(map: &OccupancyMap) -> Result<Self, SimError> {
        let mut w = Self::empty(map_extent(map), map.resolution())?;
        w.add_map(map);
        w.finish();
        Ok(w)
    }

    /// A world of the given convex obstacles [m] inside `bounds` `[x0, y0, x1, y1]`.
    pub fn from_convex(
        bounds: [f64; 4],
        resolution: f64,
        pieces: &[Vec<Point>],
    ) -> Result<Self, SimError> {
        let mut w = Self::empty(bounds, resolution)?;
        for p in pieces {
            w.add_convex(p);
        }
        w.finish();
        Ok(w)
    }

    fn empty(b: [f64; 4], resolution: f64) -> Result<Self, SimError> {
        let spec = GridSpec::covering(resolution, b[0], b[1], b[2], b[3])?;
        let mut w = Self {
            spec,
            occ: vec![0; spec.cells()],
            dist: Vec::new(),
            skip: Vec::new(),
        };
        // Outside the bounds is a wall: occupy every cell not inside the box.
        let r = resolution;
        for idx in 0..spec.cells() as u32 {
            let (i, j) = spec.ij(idx);
            let (x, y) = ((i as f64 + 0.5) * r, (j as f64 + 0.5) * r);
            if !(x > b[0] && x < b[2] && y > b[1] && y < b[3]) {
                w.occ[idx as usize] = 1;
            }
        }
        Ok(w)
    }

    fn add_convex(&mut self, piece: &[Point]) {
        let mut spans = Vec::new();
        spans_of_piece(
            &self.spec,
            piece,
            0.0,
            &mut RowRanges::default(),
            &mut spans,
        );
        let nx = self.spec.nx as usize;
        for s in spans {
            let row = s.row as usize * nx;
            for i in s.a..=s.b {
                self.occ[row + (i - self.spec.i_min) as usize] = 1;
            }
        }
    }

    fn add_map(&mut self, m: &OccupancyMap) {
        let (o, r) = (m.origin(), m.resolution());
        for row in 0..m.height() {
            let mut col = 0;
            while col < m.width() {
                let blocked = |c: u32| m.value(c, row) < 0 || m.is_occupied(c, row);
                if !blocked(col) {
                    col += 1;
                    continue;
                }
                let start = col;
                while col < m.width() && blocked(col) {
                    col += 1;
                }
                let (x0, x1) = (start as f64 * r, col as f64 * r);
                let (y0, y1) = (row as f64 * r, (row + 1) as f64 * r);
                let piece: Vec<Point> = [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
                    .iter()
                    .map(|&p| o.transform(p))
                    .collect();
                self.add_convex(&piece);
            }
        }
    }

    fn finish(&mut self) {
        let occupied: Vec<u32> = (0..self.occ.len() as u32)
            .filter(|&k| self.occ[k as usize] != 0)
            .collect();
        distance_transform(
            &self.spec,
            &occupied,
            &mut self.dist,
            &mut DistanceScratch::default(),
        );
        let inv = (1.0 / self.spec.resolution) as f32;
        self.skip = self
            .dist
            .iter()
            .zip(&self.occ)
            .map(|(&d, &o)| if o != 0 { 0.0 } else { (d * inv).max(1.0) })
            .collect();
    }

    /// The raster's grid (world frame).
    pub fn spec(&self) -> &GridSpec {
        &self.spec
    }

    /// Occupancy, row-major (ny, nx), 1 = occupied.
    pub fn occupancy(&self) -> &[u8] {
        &self.occ
    }

    /// Cell index holding world point `p` [m], if inside the raster.
    #[inline]
    fn cell(&self, p: Point) -> Option<usize> {
        self.spec.cell_of(p).map(|c| c as usize)
    }

    /// Whether the world point `p` [m] lies in an occupied cell (outside counts).
    pub fn occupied_at(&self, p: Point) -> bool {
        self.cell(p).is_none_or(|c| self.occ[c] != 0)
    }

    /// Distance from `p` [m] to the nearest occupied cell's square [m], within one
    /// cell's diagonal (0 inside an occupied cell).
    pub fn distance_at(&self, p: Point) -> f64 {
        match self.cell(p) {
            Some(c) if self.occ[c] == 0 => (self.dist[c] as f64
                - std::f64::consts::FRAC_1_SQRT_2 * self.spec.resolution)
                .max(0.0),
            _ => 0.0,
        }
    }

    /// Range [m] along the ray from `p` [m] at heading `angle` [rad] to the first
    /// occupied cell, or `f64::INFINITY` past `max_range` [m].
    ///
    /// Exact on the raster: the ray jumps through free space by the distance field
    /// less one cell diagonal (it cannot skip an occupied square), then walks cell by
    /// cell near obstacles.
    pub fn raycast(&self, p: Point, angle: f64, max_range: f64) -> f64 {
        let (dy, dx) = angle.sin_cos();
        self.raycast_dir(p, [dx, dy], max_range)
    }

    /// [`World::raycast`] along the unit vector `dir`.
    pub fn raycast_dir(&self, p: Point, dir: Point, max_range: f64) -> f64 {
        let g = self.ray_grid(p, max_range);
        let mut ray = Ray::new(dir);
        while !ray.done {
            g.advance(&mut ray);
        }
        ray.range
    }

    /// The raster as a ray walker from `p` [m] sees it.
    fn ray_grid(&self, p: Point, max_range: f64) -> RayGrid<'_> {
        let inv = 1.0 / self.spec.resolution;
        RayGrid {
            skip: &self.skip,
            nx: self.spec.nx as i64,
            ny: self.spec.ny as i64,
            // In cell units, from the raster's corner.
            gx0: p[0] * inv - self.spec.i_min as f64,
            gy0: p[1] * inv - self.spec.j_min as f64,
            t_max: max_range * inv,
            r: self.spec.resolution,
        }
    }

    /// Ranges [m] of many rays from `p` [m] along the unit vectors `dirs`, into `out`:
    /// the same as [`World::raycast_dir`] for each, computed several rays at a time
    /// so that their memory look-ups overlap (one ray alone waits on each of them).
    /// The long jumps through free space go sixteen rays at a time in f32 (the same
    /// arithmetic on every kernel path, a fused multiply-add included); the walks near
    /// obstacles then go on in f64, eight rays to a register with AVX-512, else
    /// one ray at a time, interleaved. Runs the kernel path [`kernel::active`];
    /// every path gives the same ranges bit for bit.
    pub fn raycast_many(&self, p: Point, dirs: &[Point], max_range: f64, out: &mut [f64]) {
        self.raycast_many_on(kernel::active(), p, dirs, max_range, out)
    }

    /// [`World::raycast_many`] on the kernel path `kernel` (the portable one when this
    /// CPU lacks it).
    pub fn raycast_many_on(
        &self,
        kernel: Kernel,
        p: Point,
        dirs: &[Point],
        max_range: f64,
        out: &mut [f64],
    ) {
        const LANES: usize = 16;
        // Rays walked together: the vector walk refills a finished lane from them.
        const BATCH: usize = 4 * LANES;
        let kernel = if kernel.is_available() {
            kernel
        } else {
            Kernel::Portable
        };
        let g = self.ray_grid(p, max_range);
        // One buffer for every batch: `Ray::new` sets a ray whole, so a batch needs
        // no clearing (clearing 64 rays per batch was a tenth of a scan).
        let mut buffer = [Ray::default(); BATCH];
        for (dirs, out) in dirs.chunks(BATCH).zip(out.chunks_mut(BATCH)) {
            let rays = &mut buffer[..dirs.len()];
            for (ray, d) in rays.iter_mut().zip(dirs) {
                *ray = Ray::new(*d);
            }
            // The long jumps through free space, whole groups of sixteen rays.
            for group in rays.chunks_exact_mut(LANES) {
                let group: &mut [Ray; LANES] = group.try_into().expect("16 rays");
                let t = match kernel {
                    #[cfg(target_arch = "x86_64")]
                    // SAFETY: the CPU has AVX-512F (the path is available); `jumps`
                    // reads `skip` only at indices of cells inside the raster.
                    Kernel::Avx512 => unsafe { avx512::jumps(&g, group) },
                    #[cfg(target_arch = "x86_64")]
                    // SAFETY: the CPU has AVX2 and FMA (the path is available).
                    Kernel::Avx2 => unsafe { jumps_avx2(&g, group) },
                    _ => jumps(&g, group),
                };
                for (ray, &t) in group.iter_mut().zip(&t) {
                    ray.t = t as f64;
                }
            }
            #[cfg(target_arch = "x86_64")]
            if kernel == Kernel::Avx512 {
                // SAFETY: the CPU has AVX-512F and DQ (the path is available); the
                // walk reads `skip` only at cells inside the raster.
                unsafe { avx512::walk(&g, rays) };
            }
            #[cfg(target_arch = "x86_64")]
            if kernel == Kernel::Avx2 {
                // SAFETY: the CPU has AVX2 (the path is available).
                unsafe { walk_avx2(&g, rays) };
            } else if kernel == Kernel::Portable {
                walk(&g, rays);
            }
            #[cfg(not(target_arch = "x86_64"))]
            walk(&g, rays);
            for (o, ray) in out.iter_mut().zip(rays.iter()) {
                *o = ray.range;
            }
        }
    }

    /// Where `footprint` at world pose `pose` touches an occupied cell, if it does:
    /// every cell whose closed square meets the footprint is looked at.
    pub fn touch(&self, pieces: &[Vec<Point>], pose: Pose2) -> Option<Touch> {
        let mut spans = Vec::new();
        let mut rr = RowRanges::default();
        let nx = self.spec.nx as usize;
        let (mut n, mut sx, mut sy) = (0u32, 0.0, 0.0);
        for piece in pieces {
            let world: Vec<Point> = piece.iter().map(|&q| pose.transform(q)).collect();
            spans.clear();
            spans_of_piece(&self.spec, &world, 0.0, &mut rr, &mut spans);
            for s in &spans {
                let row = s.row as usize * nx;
                for i in s.a..=s.b {
                    if self.occ[row + (i - self.spec.i_min) as usize] != 0 {
                        let r = self.spec.resolution;
                        n += 1;
                        sx += (i as f64 + 0.5) * r;
                        sy += ((s.row as i32 + self.spec.j_min) as f64 + 0.5) * r;
                    }
                }
            }
        }
        (n > 0).then(|| Touch {
            at: [sx / n as f64, sy / n as f64],
            cells: n,
        })
    }

    /// Clearance and contact of a footprint at `pose` in one pass: the outline is
    /// sampled every two cells (see [`World::outline`]); only when a sample comes near an
    /// occupied square can an occupied cell meet the outline, and only then are the
    /// footprint's cells looked at one by one ([`World::touch`]). An obstacle can get
    /// inside the footprint only through its outline: motion of a tick is far less
    /// than the chair's size.
    pub fn clearance_and_touch(
        &self,
        outline: &[Point],
        pieces: &[Vec<Point>],
        pose: Pose2,
    ) -> (f64, Option<Touch>) {
        let mut best = f64::INFINITY;
        for &q in outline {
            best = best.min(self.distance_at(pose.transform(q)));
        }
        // `distance_at` may exceed the true distance by half a cell diagonal (0.71
        // cells); with samples two cells apart, a square that meets the outline lies
        // within one cell of a sample. Beyond both, nothing meets the outline.
        if best > 1.75 * self.spec.resolution {
            return (best, None);
        }
        match self.touch(pieces, pose) {
            Some(t) => (0.0, Some(t)),
            None => (best, None),
        }
    }

    /// Points along the outline of `footprint` every `step` [m] (robot frame).
    pub fn outline(footprint: &Footprint, step: f64) -> Vec<Point> {
        let mut out = Vec::new();
        for poly in footprint.polygons() {
            for (a, b) in poly.edges() {
                let len = (b[0] - a[0]).hypot(b[1] - a[1]);
                let n = (len / step).ceil().max(1.0) as usize;
                for k in 0..n {
                    let u = k as f64 / n as f64;
                    out.push([a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1])]);
                }
            }
        }
        out
    }
}

/// The raster as a ray walker sees it (cell units from the raster's corner).
struct RayGrid<'a> {
    skip: &'a [f32],
    nx: i64,
    ny: i64,
    gx0: f64,
    gy0: f64,
    t_max: f64,
    r: f64,
}

/// One ray of [`World::raycast_dir`] and [`World::raycast_many`] between steps.
#[derive(Clone, Copy, Default)]
struct Ray {
    dx: f64,
    dy: f64,
    tdx: f64,
    tdy: f64,
    t: f64,
    tx: f64,
    ty: f64,
    ci: i64,
    cj: i64,
    /// The walk must be set up again at `t` (after a jump, or at the start).
    fresh: bool,
    done: bool,
    range: f64,
}

impl Ray {
    fn new(d: Point) -> Self {
        Self {
            dx: d[0],
            dy: d[1],
            tdx: 1.0 / d[0].abs(),
            tdy: 1.0 / d[1].abs(),
            fresh: true,
            ..Self::default()
        }
    }
}

/// Distance along a ray [cells] from coordinate `g` in cell `c` to the cell's next
/// boundary in direction `d` (`td` = 1 / |d|); infinite when `d` is 0.
#[inline(always)]
fn to_boundary(g: f64, c: i64, d: f64, td: f64) -> f64 {
    if d > 0.0 {
        (c as f64 + 1.0 - g) * td
    } else if d < 0.0 {
        (g - c as f64) * td
    } else {
        f64::INFINITY
    }
}

/// The walk jumps where the distance field exceeds this [cells]...
const JUMP_BEYOND: f32 = 2.5;
/// ...by the distance less this [cells]: √2 (the field is read per cell, and the
/// ray's point may lie anywhere in it) and a hair more.
const JUMP_MARGIN: f64 = 1.4143;

impl RayGrid<'_> {
    fn finish(&self, ray: &mut Ray, hit: bool) {
        ray.done = true;
        ray.range = if hit && ray.t <= self.t_max {
            ray.t * self.r
        } else {
            f64::INFINITY
        };
    }

    /// One step of [`World::raycast_dir`]'s walk: set up at `t` if needed, then look
    /// at the cell and jump or step to the next.
    #[inline(always)]
    fn advance(&self, ray: &mut Ray) {
        if ray.fresh {
            let (gx, gy) = (self.gx0 + ray.t * ray.dx, self.gy0 + ray.t * ray.dy);
            if !(gx >= 0.0 && gy >= 0.0 && gx < self.nx as f64 && gy < self.ny as f64) {
                return self.finish(ray, true);
            }
            let (ci, cj) = (gx as i64, gy as i64);
            ray.ci = ci;
            ray.cj = cj;
            ray.tx = ray.t + to_boundary(gx, ci, ray.dx, ray.tdx);
            ray.ty = ray.t + to_boundary(gy, cj, ray.dy, ray.tdy);
            ray.fresh = false;
        }
        let d = self.skip[(ray.cj * self.nx + ray.ci) as usize];
        if d == 0.0 {
            return self.finish(ray, true);
        }
        if d > JUMP_BEYOND {
            ray.t += d as f64 - JUMP_MARGIN;
            ray.fresh = true;
        } else if ray.tx < ray.ty {
            ray.t = ray.tx;
            ray.tx += ray.tdx;
            ray.ci += if ray.dx > 0.0 { 1 } else { -1 };
            if ray.ci < 0 || ray.ci >= self.nx {
                return self.finish(ray, true);
            }
        } else {
            ray.t = ray.ty;
            ray.ty += ray.tdy;
            ray.cj += if ray.dy > 0.0 { 1 } else { -1 };
            if ray.cj < 0 || ray.cj >= self.ny {
                return self.finish(ray, true);
            }
        }
        if ray.t > self.t_max {
            self.finish(ray, false);
        }
    }
}

/// Every unfinished ray of `rays` walked to its end, one step of each in turn, so
/// that their memory look-ups overlap.
#[inline(always)]
fn walk(g: &RayGrid<'_>, rays: &mut [Ray]) {
    let mut active = rays.iter().filter(|r| !r.done).count();
    while active > 0 {
        for ray in rays.iter_mut() {
            if !ray.done {
                g.advance(ray);
                active -= ray.done as usize;
            }
        }
    }
}

/// [`walk`] compiled for AVX2. (Four rays to a register in the AVX-512 walk's way,
/// with gathers, timed no faster than this: without mask registers every step
/// converts masks both ways, and sixteen lanes' state does not fit the registers.)
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn walk_avx2(g: &RayGrid<'_>, rays: &mut [Ray]) {
    walk(g, rays)
}

/// For 16 rays from the grid's origin: how far [cells] each may jump through free
/// space before a walk must take over (as [`RayGrid::advance`] jumps: by the
/// distance field less √2 cells, while it exceeds 2.5 cells). A ray stops where it
/// leaves the raster or passes its range; the walk then finishes it. In f32 with a
/// fused multiply-add, lane by lane the arithmetic of the AVX-512 path, so that every
/// path starts the walks at the same points, bit for bit.
///
/// All sixteen lanes take one jump per round, branch-free (a lane that has stopped
/// keeps its `t` and reads cell 0): a jump waits on its cell's load, and sixteen
/// independent loads in flight cost about what one does. Lane after lane, each
/// ray's chain of loads ran alone (the scanners' largest cost without AVX-512).
#[inline(always)]
fn jumps(g: &RayGrid<'_>, rays: &[Ray; 16]) -> [f32; 16] {
    let (gx0, gy0) = (g.gx0 as f32, g.gy0 as f32);
    let (nx, ny) = (g.nx as f32, g.ny as f32);
    let nxi = g.nx as i32;
    let t_max = g.t_max as f32;
    // √2 cells and a hair more than the scalar walk's: f32 positions of up to 2¹²
    // cells are off by less than 10⁻³ cells.
    let margin = JUMP_MARGIN_F32;
    let dx: [f32; 16] = std::array::from_fn(|i| rays[i].dx as f32);
    let dy: [f32; 16] = std::array::from_fn(|i| rays[i].dy as f32);
    let mut t = [0f32; 16];
    let mut active = [true; 16];
    loop {
        let mut any = false;
        for l in 0..16 {
            let gx = t[l].mul_add(dx[l], gx0);
            let gy = t[l].mul_add(dy[l], gy0);
            let inside = gx >= 0.0 && gy >= 0.0 && gx < nx && gy < ny;
            // Truncations of values in [0, n): the conversions are exact.
            let idx = if inside {
                (gy as i32).wrapping_mul(nxi).wrapping_add(gx as i32) as usize
            } else {
                0
            };
            let d = g.skip[idx];
            // NaN never jumps: as the AVX-512 compare (ordered) says.
            let jump = active[l] && inside && d > JUMP_BEYOND;
            let next = t[l] + (d - margin);
            t[l] = if jump { next } else { t[l] };
            active[l] = jump && next <= t_max;
            any |= active[l];
        }
        if !any {
            break;
        }
    }
    t
}

/// [`jumps`] for AVX2 and FMA: two registers of eight lanes, their cell loads one
/// gather each; lane by lane the arithmetic of [`jumps`] (and of the AVX-512 path).
///
/// # Safety
/// The CPU must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn jumps_avx2(g: &RayGrid<'_>, rays: &[Ray; 16]) -> [f32; 16] {
    use std::arch::x86_64::*;
    let xs: [f32; 16] = std::array::from_fn(|i| rays[i].dx as f32);
    let ys: [f32; 16] = std::array::from_fn(|i| rays[i].dy as f32);
    // SAFETY: each array holds 16 f32.
    let (dx, dy) = unsafe {
        (
            [
                _mm256_loadu_ps(xs.as_ptr()),
                _mm256_loadu_ps(xs.as_ptr().add(8)),
            ],
            [
                _mm256_loadu_ps(ys.as_ptr()),
                _mm256_loadu_ps(ys.as_ptr().add(8)),
            ],
        )
    };
    let (gx0, gy0) = (_mm256_set1_ps(g.gx0 as f32), _mm256_set1_ps(g.gy0 as f32));
    let (nx, ny) = (_mm256_set1_ps(g.nx as f32), _mm256_set1_ps(g.ny as f32));
    let nxi = _mm256_set1_epi32(g.nx as i32);
    let zero = _mm256_setzero_ps();
    let t_max = _mm256_set1_ps(g.t_max as f32);
    let far = _mm256_set1_ps(JUMP_BEYOND);
    let margin = _mm256_set1_ps(JUMP_MARGIN_F32);
    let mut t = [zero; 2];
    let mut active = [_mm256_castsi256_ps(_mm256_set1_epi32(-1)); 2];
    loop {
        let mut any = 0;
        for h in 0..2 {
            let gx = _mm256_fmadd_ps(t[h], dx[h], gx0);
            let gy = _mm256_fmadd_ps(t[h], dy[h], gy0);
            let inside = _mm256_and_ps(
                _mm256_and_ps(
                    _mm256_cmp_ps::<_CMP_GE_OQ>(gx, zero),
                    _mm256_cmp_ps::<_CMP_GE_OQ>(gy, zero),
                ),
                _mm256_and_ps(
                    _mm256_cmp_ps::<_CMP_LT_OQ>(gx, nx),
                    _mm256_cmp_ps::<_CMP_LT_OQ>(gy, ny),
                ),
            );
            let live = _mm256_and_ps(active[h], inside);
            let idx = _mm256_add_epi32(
                _mm256_mullo_epi32(_mm256_cvttps_epi32(gy), nxi),
                _mm256_cvttps_epi32(gx),
            );
            // SAFETY: only lanes inside the raster are read (masked gather), and
            // their indices are cells of `skip`.
            let d = unsafe { _mm256_mask_i32gather_ps::<4>(zero, g.skip.as_ptr(), idx, live) };
            let jump = _mm256_and_ps(live, _mm256_cmp_ps::<_CMP_GT_OQ>(d, far));
            let next = _mm256_add_ps(t[h], _mm256_sub_ps(d, margin));
            t[h] = _mm256_blendv_ps(t[h], next, jump);
            active[h] = _mm256_and_ps(jump, _mm256_cmp_ps::<_CMP_LE_OQ>(t[h], t_max));
            any |= _mm256_movemask_ps(active[h]);
        }
        if any == 0 {
            break;
        }
    }
    let mut out = [0f32; 16];
    // SAFETY: `out` holds 16 f32.
    unsafe {
        _mm256_storeu_ps(out.as_mut_ptr(), t[0]);
        _mm256_storeu_ps(out.as_mut_ptr().add(8), t[1]);
    }
    out
}

/// The jumps' margin [cells]: see [`jumps`].
const JUMP_MARGIN_F32: f32 = 1.4153;

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use std::arch::x86_64::*;

    use super::{Ray, RayGrid, JUMP_BEYOND, JUMP_MARGIN, JUMP_MARGIN_F32};

    /// [`RayGrid::advance`] to the end for every ray of `rays`: lane by lane the same
    /// arithmetic in the same order, so that every range is the scalar walk's, bit
    /// for bit. Two registers of eight rays go at once, so that one's cell look-up
    /// (a gather, the step's longest wait) overlaps the other's; a lane whose ray
    /// finishes takes the next ray. No branches on the data, which the scalar walk
    /// mispredicts at every cell.
    ///
    /// # Safety
    /// The CPU must support AVX-512F and DQ.
    #[target_feature(enable = "avx512f,avx512dq")]
    pub(super) unsafe fn walk(g: &RayGrid<'_>, rays: &mut [Ray]) {
        let k = Consts::new(g);
        let (mut a, mut b) = (Lanes::new(), Lanes::new());
        let mut next = 0;
        loop {
            a.refill(g.nx, rays, &mut next);
            b.refill(g.nx, rays, &mut next);
            if a.done == 0xff && b.done == 0xff {
                break;
            }
            let (fa, fb) = (a.step(&k, g), b.step(&k, g));
            a.home(fa, rays, g);
            b.home(fb, rays, g);
        }
    }

    /// The walk's constants, in registers.
    struct Consts {
        zero: __m512d,
        one: __m512d,
        inf: __m512d,
        nxf: __m512d,
        nyf: __m512d,
        nxi: __m512i,
        nyi: __m512i,
        gx0: __m512d,
        gy0: __m512d,
        t_max: __m512d,
        far: __m512d,
        margin: __m512d,
    }

    impl Consts {
        #[target_feature(enable = "avx512f")]
        fn new(g: &RayGrid<'_>) -> Self {
            Self {
                zero: _mm512_setzero_pd(),
                one: _mm512_set1_pd(1.0),
                inf: _mm512_set1_pd(f64::INFINITY),
                nxf: _mm512_set1_pd(g.nx as f64),
                nyf: _mm512_set1_pd(g.ny as f64),
                nxi: _mm512_set1_epi64(g.nx),
                nyi: _mm512_set1_epi64(g.ny),
                gx0: _mm512_set1_pd(g.gx0),
                gy0: _mm512_set1_pd(g.gy0),
                t_max: _mm512_set1_pd(g.t_max),
                far: _mm512_set1_pd(JUMP_BEYOND as f64),
                margin: _mm512_set1_pd(JUMP_MARGIN),
            }
        }
    }

    /// Eight rays of the walk, lane by lane as [`Ray`] holds one, and the cell's
    /// index in the raster, kept up with the steps.
    struct Lanes {
        dx: __m512d,
        dy: __m512d,
        tdx: __m512d,
        tdy: __m512d,
        t: __m512d,
        tx: __m512d,
        ty: __m512d,
        ci: __m512i,
        cj: __m512i,
        idx: __m512i,
        /// Cell steps: ±1 along x, ±nx along y, by the direction's sign.
        sx: __m512i,
        sy: __m512i,
        /// Which ray each lane holds (none when `done`).
        ray_of: [usize; 8],
        fresh: __mmask8,
        done: __mmask8,
        hit: __mmask8,
    }

    impl Lanes {
        #[target_feature(enable = "avx512f")]
        fn new() -> Self {
            let (z, zi) = (_mm512_setzero_pd(), _mm512_setzero_si512());
            Self {
                dx: z,
                dy: z,
                tdx: z,
                tdy: z,
                t: z,
                tx: z,
                ty: z,
                ci: zi,
                cj: zi,
                idx: zi,
                sx: zi,
                sy: zi,
                ray_of: [0; 8],
                fresh: 0,
                done: 0xff,
                hit: 0,
            }
        }

        /// Loads the next unfinished rays of `rays` into the free lanes.
        #[target_feature(enable = "avx512f")]
        fn refill(&mut self, nx: i64, rays: &[Ray], next: &mut usize) {
            while self.done != 0 && *next < rays.len() {
                let r = &rays[*next];
                *next += 1;
                if r.done {
                    continue;
                }
                let lane = self.done.trailing_zeros() as usize;
                let m: __mmask8 = 1 << lane;
                let set =
                    |v: &mut __m512d, x: f64| *v = _mm512_mask_mov_pd(*v, m, _mm512_set1_pd(x));
                set(&mut self.dx, r.dx);
                set(&mut self.dy, r.dy);
                set(&mut self.tdx, r.tdx);
                set(&mut self.tdy, r.tdy);
                set(&mut self.t, r.t);
                set(&mut self.tx, r.tx);
                set(&mut self.ty, r.ty);
                let seti = |v: &mut __m512i, x: i64| {
                    *v = _mm512_mask_mov_epi64(*v, m, _mm512_set1_epi64(x))
                };
                seti(&mut self.ci, r.ci);
                seti(&mut self.cj, r.cj);
                seti(&mut self.idx, r.cj * nx + r.ci);
                seti(&mut self.sx, if r.dx > 0.0 { 1 } else { -1 });
                seti(&mut self.sy, (if r.dy > 0.0 { 1 } else { -1 }) * nx);
                self.ray_of[lane] = *next - 1;
                self.fresh = (self.fresh & !m) | ((r.fresh as u8) << lane);
                self.hit &= !m;
                self.done &= !m;
            }
        }

        /// One step of every live lane; returns the lanes that finished in it.
        #[inline]
        #[target_feature(enable = "avx512f,avx512dq")]
        fn step(&mut self, k: &Consts, g: &RayGrid<'_>) -> __mmask8 {
            let before = self.done;
            let (xpos, xneg) = (
                _mm512_cmp_pd_mask::<_CMP_GT_OQ>(self.dx, k.zero),
                _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.dx, k.zero),
            );
            let (ypos, yneg) = (
                _mm512_cmp_pd_mask::<_CMP_GT_OQ>(self.dy, k.zero),
                _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.dy, k.zero),
            );
            // Set up the lanes that start a walk at t (to_boundary: (c + 1 − g)·td
            // ahead, (g − c)·td behind, ∞ when still).
            let f = self.fresh & !self.done;
            if f != 0 {
                let gx = _mm512_add_pd(k.gx0, _mm512_mul_pd(self.t, self.dx));
                let gy = _mm512_add_pd(k.gy0, _mm512_mul_pd(self.t, self.dy));
                let inside = _mm512_cmp_pd_mask::<_CMP_GE_OQ>(gx, k.zero)
                    & _mm512_cmp_pd_mask::<_CMP_GE_OQ>(gy, k.zero)
                    & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(gx, k.nxf)
                    & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(gy, k.nyf);
                let out = f & !inside;
                self.hit |= out;
                self.done |= out;
                let set = f & inside;
                self.ci = _mm512_mask_mov_epi64(self.ci, set, _mm512_cvttpd_epi64(gx));
                self.cj = _mm512_mask_mov_epi64(self.cj, set, _mm512_cvttpd_epi64(gy));
                let (cif, cjf) = (_mm512_cvtepi64_pd(self.ci), _mm512_cvtepi64_pd(self.cj));
                // Exact: cell indices are integers far below 2⁵³.
                let at = _mm512_cvttpd_epi64(_mm512_add_pd(_mm512_mul_pd(cjf, k.nxf), cif));
                self.idx = _mm512_mask_mov_epi64(self.idx, set, at);
                let to_boundary = |gv, c, pos, neg, td| {
                    let ahead = _mm512_mul_pd(_mm512_sub_pd(_mm512_add_pd(c, k.one), gv), td);
                    let behind = _mm512_mul_pd(_mm512_sub_pd(gv, c), td);
                    _mm512_mask_blend_pd(pos, _mm512_mask_blend_pd(neg, k.inf, behind), ahead)
                };
                let bx = to_boundary(gx, cif, xpos, xneg, self.tdx);
                let by = to_boundary(gy, cjf, ypos, yneg, self.tdy);
                self.tx = _mm512_mask_add_pd(self.tx, set, self.t, bx);
                self.ty = _mm512_mask_add_pd(self.ty, set, self.t, by);
                self.fresh &= !set;
            }
            let live = !self.done;
            // SAFETY: live lanes are on cells inside the raster, indices of `skip`.
            let d = _mm512_cvtps_pd(unsafe {
                _mm512_mask_i64gather_ps::<4>(_mm256_setzero_ps(), live, self.idx, g.skip.as_ptr())
            });
            let wall = live & _mm512_cmp_pd_mask::<_CMP_EQ_OQ>(d, k.zero);
            let go = live & !wall;
            let jump = go & _mm512_cmp_pd_mask::<_CMP_GT_OQ>(d, k.far);
            self.t = _mm512_mask_add_pd(self.t, jump, self.t, _mm512_sub_pd(d, k.margin));
            self.fresh |= jump;
            let walk = go & !jump;
            let xs = walk & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.tx, self.ty);
            let ys = walk & !xs;
            let one = _mm512_set1_epi64(1);
            self.t = _mm512_mask_mov_pd(self.t, xs, self.tx);
            self.tx = _mm512_mask_add_pd(self.tx, xs, self.tx, self.tdx);
            self.ci = _mm512_mask_add_epi64(self.ci, xs, self.ci, self.sx);
            self.t = _mm512_mask_mov_pd(self.t, ys, self.ty);
            self.ty = _mm512_mask_add_pd(self.ty, ys, self.ty, self.tdy);
            let sj = _mm512_mask_blend_epi64(ypos, _mm512_set1_epi64(-1), one);
            self.cj = _mm512_mask_add_epi64(self.cj, ys, self.cj, sj);
            self.idx = _mm512_mask_add_epi64(self.idx, xs, self.idx, self.sx);
            self.idx = _mm512_mask_add_epi64(self.idx, ys, self.idx, self.sy);
            let zi = _mm512_setzero_si512();
            let off = (xs
                & (_mm512_cmplt_epi64_mask(self.ci, zi) | _mm512_cmpge_epi64_mask(self.ci, k.nxi)))
                | (ys
                    & (_mm512_cmplt_epi64_mask(self.cj, zi)
                        | _mm512_cmpge_epi64_mask(self.cj, k.nyi)));
            let past = go & !off & _mm512_cmp_pd_mask::<_CMP_GT_OQ>(self.t, k.t_max);
            self.hit |= wall | off;
            self.done |= wall | off | past;
            self.done & !before
        }

        /// Writes the rays of the lanes `fin` back, as [`RayGrid::finish`] leaves them.
        #[target_feature(enable = "avx512f")]
        fn home(&self, mut fin: __mmask8, rays: &mut [Ray], g: &RayGrid<'_>) {
            if fin == 0 {
                return;
            }
            let mut ts = [0f64; 8];
            // SAFETY: `ts` holds 8 f64.
            unsafe { _mm512_storeu_pd(ts.as_mut_ptr(), self.t) };
            while fin != 0 {
                let lane = fin.trailing_zeros() as usize;
                fin &= fin - 1;
                let ray = &mut rays[self.ray_of[lane]];
                ray.t = ts[lane];
                g.finish(ray, self.hit >> lane & 1 != 0);
            }
        }
    }

    /// For 16 rays from the grid's origin: how far [cells] each may jump through free
    /// space before a walk must take over (as [`RayGrid::advance`] jumps: by the
    /// distance field less √2 cells, while it exceeds 2.5 cells). A ray stops where
    /// it leaves the raster or passes its range; the walk then finishes it.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn jumps(g: &RayGrid<'_>, rays: &[Ray; 16]) -> [f32; 16] {
        let lanes =
            |f: fn(&Ray) -> f64| -> [f32; 16] { std::array::from_fn(|i| f(&rays[i]) as f32) };
        let (xs, ys) = (lanes(|r| r.dx), lanes(|r| r.dy));
        // SAFETY: each array holds 16 f32.
        let (dx, dy) = unsafe { (_mm512_loadu_ps(xs.as_ptr()), _mm512_loadu_ps(ys.as_ptr())) };
        let (gx0, gy0) = (_mm512_set1_ps(g.gx0 as f32), _mm512_set1_ps(g.gy0 as f32));
        let (nx, ny) = (_mm512_set1_ps(g.nx as f32), _mm512_set1_ps(g.ny as f32));
        let nxi = _mm512_set1_epi32(g.nx as i32);
        let zero = _mm512_setzero_ps();
        let t_max = _mm512_set1_ps(g.t_max as f32);
        let far = _mm512_set1_ps(JUMP_BEYOND);
        let margin = _mm512_set1_ps(JUMP_MARGIN_F32);
        let mut t = zero;
        let mut active: __mmask16 = 0xffff;
        while active != 0 {
            let gx = _mm512_fmadd_ps(t, dx, gx0);
            let gy = _mm512_fmadd_ps(t, dy, gy0);
            let inside = _mm512_cmp_ps_mask::<_CMP_GE_OQ>(gx, zero)
                & _mm512_cmp_ps_mask::<_CMP_GE_OQ>(gy, zero)
                & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(gx, nx)
                & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(gy, ny);
            let live = active & inside;
            let idx = _mm512_add_epi32(
                _mm512_mullo_epi32(_mm512_cvttps_epi32(gy), nxi),
                _mm512_cvttps_epi32(gx),
            );
            // SAFETY: only lanes inside the raster are read (masked gather), and
            // their indices are cells of `skip`.
            let d = unsafe { _mm512_mask_i32gather_ps::<4>(zero, live, idx, g.skip.as_ptr()) };
            let jump = live & _mm512_cmp_ps_mask::<_CMP_GT_OQ>(d, far);
            t = _mm512_mask_add_ps(t, jump, t, _mm512_sub_ps(d, margin));
            active = jump & _mm512_cmp_ps_mask::<_CMP_LE_OQ>(t, t_max);
        }
        let mut out = [0f32; 16];
        // SAFETY: `out` holds 16 f32.
        unsafe { _mm512_storeu_ps(out.as_mut_ptr(), t) };
        out
    }
}

fn map_extent(m: &OccupancyMap) -> [f64; 4] {
    let o = m.origin();
    let (w, h) = (
        m.width() as f64 * m.resolution(),
        m.height() as f64 * m.resolution(),
    );
    let c = [[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]].map(|p| o.transform(p));
    [
        c.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min),
        c.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min),
        c.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max),
        c.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn room() -> World {
        // A 4 m × 3 m room with a 0.2 m post at (2, 0).
        let post = vec![[1.9, -0.1], [2.1, -0.1], [2.1, 0.1], [1.9, 0.1]];
        World::from_convex([-2.0, -1.5, 2.0, 1.5], 0.02, &[post]).unwrap()
    }

    #[test]
    fn raycast_matches_a_cell_walk() {
        let w = room();
        assert!((w.raycast([0.0, 0.0], 0.0, 10.0) - 1.9).abs() < 0.021);
        assert!((w.raycast([0.0, 0.0], std::f64::consts::FRAC_PI_2, 10.0) - 1.5).abs() < 0.021);
        assert!(w.raycast([0.0, 0.0], 0.0, 1.0).is_infinite());
        // Against a brute-force march with tiny steps, over many angles.
        for k in 0..720 {
            let a = k as f64 * std::f64::consts::PI / 360.0;
            let got = w.raycast([0.31, -0.27], a, 10.0);
            let mut t = 0.0;
            while !w.occupied_at([0.31 + t * a.cos(), -0.27 + t * a.sin()]) {
                t += 1e-4;
            }
            assert!((got - t).abs() < 2e-4 + 1e-6, "angle {a}: {got} vs {t}");
        }
    }

    /// Every kernel path gives the ranges `want`, bit for bit.
    fn assert_same_on_every_path(w: &World, p: Point, dirs: &[Point], range: f64, want: &[f64]) {
        for k in crate::kernel::available() {
            let mut got = vec![0.0; dirs.len()];
            w.raycast_many_on(k, p, dirs, range, &mut got);
            for (i, (g, w)) in got.iter().zip(want).enumerate() {
                assert_eq!(
                    g.to_bits(),
                    w.to_bits(),
                    "{k}, ray {i} from {p:?}: {g} vs {w}"
                );
            }
        }
    }

    #[test]
    fn many_rays_at_once_match_one_at_a_time() {
        let w = room();
        let dirs: Vec<Point> = (0..683)
            .map(|k| {
                let a = k as f64 * 0.0092;
                [a.cos(), a.sin()]
            })
            .collect();
        for (p, range) in [([0.31, -0.27], 10.0), ([1.5, 1.2], 0.8), ([-1.9, 0.0], 3.0)] {
            let mut many = vec![0.0; dirs.len()];
            w.raycast_many(p, &dirs, range, &mut many);
            assert_same_on_every_path(&w, p, &dirs, range, &many);
            for (d, &m) in dirs.iter().zip(&many) {
                let one = w.raycast_dir(p, *d, range);
                assert!(
                    m == one || (m - one).abs() < 1e-12,
                    "{p:?} {d:?}: {m} vs {one}"
                );
            }
        }
    }

    /// The vector walk agrees with the scalar one on its edge cases: directions along
    /// the axes (a component of 0 or −0), rays from outside the raster and from
    /// inside an obstacle, ranges that end in free space, and batches that are not
    /// whole registers.
    #[test]
    fn many_rays_at_once_match_one_at_a_time_at_the_edges() {
        let w = room();
        let mut dirs: Vec<Point> = vec![[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]];
        dirs.extend([[-1.0, -0.0], [-0.0, 1.0]]);
        dirs.extend((0..37).map(|k| {
            let a = k as f64 * 0.17 + 0.01;
            [a.cos(), a.sin()]
        }));
        let points = [
            ([0.0, 0.0], 10.0),
            ([0.0, 0.0], 0.3),
            ([5.0, 0.2], 10.0),
            ([-1.99, -1.49], 10.0),
            ([1.95, 0.0], 2.0),
        ];
        for (p, range) in points {
            for n in [1, 7, 8, 9, 16, 17, dirs.len()] {
                let mut many = vec![0.0; n];
                w.raycast_many(p, &dirs[..n], range, &mut many);
                assert_same_on_every_path(&w, p, &dirs[..n], range, &many);
                for (d, &m) in dirs.iter().zip(&many) {
                    let one = w.raycast_dir(p, *d, range);
                    assert!(
                        m == one || (m - one).abs() < 1e-12,
                        "{p:?} {d:?} ({n} rays): {m} vs {one}"
                    );
                }
            }
        }
    }

    #[test]
    fn touch_and_clearance() {
        let w = room();
        let f = Footprint::wheelchair();
        let pieces = f.convex_pieces();
        let outline = World::outline(&f, 0.04);
        let (c, t) = w.clearance_and_touch(&outline, &pieces, Pose2::new(0.0, 0.0, 0.0));
        assert!((c - 1.17).abs() < 0.03 && t.is_none(), "{c}"); // sides ±0.33, walls ±1.5
        let t = w.touch(&pieces, Pose2::new(1.65, 0.0, 0.0)).unwrap();
        assert!(
            (t.at[0] - 1.93).abs() < 0.05 && t.at[1].abs() < 0.2,
            "{t:?}"
        );
        // The one-pass check agrees with the full one along a drive into the post.
        for k in 0..200 {
            let pose = Pose2::new(1.0 + k as f64 * 0.005, 0.07, 0.1);
            let (c, t1) = w.clearance_and_touch(&outline, &pieces, pose);
            let t2 = w.touch(&pieces, pose);
            assert_eq!(t1, t2, "at {pose:?}");
            assert!(t1.is_some() || c > 0.0 || c == 0.0);
        }
    }
}
