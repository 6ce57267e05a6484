//! Offline construction of the collision table.

use rayon::prelude::*;

use super::{
    dwell_coordinate, CollisionTable, Dwell, Layer, ABSENT, DWELL_ALL, DWELL_BINS, MAX_STEPS, PAD,
    WINDOW,
};
use crate::geometry::{Footprint, Point};
use crate::grid::raster::{spans_of_piece, Coverage, RowRanges, Span};
use crate::grid::GridSpec;
use crate::paths::{CircularPath, PathSet};

/// Errors of table construction.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BuildError {
    /// A table needs at least one footprint.
    #[error("no footprint given; give at least one")]
    NoFootprint,
    /// Too many footprints (indices are 8-bit in queries and files).
    #[error("{0} footprints exceed the limit of 255")]
    TooManyFootprints(usize),
    /// A path would need more pose steps than a table holds.
    #[error("path {index} needs {} pose steps (its fastest footprint point travels {} m at half a cell per step); the limit is {MAX_STEPS}: shorten its horizon or coarsen the grid", steps_text(*.steps), metres_text(*.travel))]
    PathTooLong {
        /// Index of the path (user order).
        index: usize,
        /// Steps it would need.
        steps: usize,
        /// Distance its fastest point travels [m].
        travel: f64,
    },
    /// The grid must hold the chair where it stands.
    #[error("footprint {footprint} does not fit inside the local grid at the start pose; enlarge the grid")]
    FootprintOutsideGrid {
        /// Index of the footprint.
        footprint: usize,
    },
    /// The table would not fit the 32-bit offsets of its layout.
    #[error(
        "the table would hold {0} entries, more than 2³² − 1; use fewer paths or a coarser grid"
    )]
    TooLarge(usize),
}

/// One internal path's sampling: `steps` poses `dt` [s] apart.
#[derive(Clone, Copy)]
struct Sampling {
    steps: usize,
    dt: f64,
    /// Largest footprint-point displacement between two poses [m] (≤ r/2).
    dil: f64,
}

fn sampling(
    p: &CircularPath,
    fps: &[Footprint],
    r: f64,
    index: usize,
) -> Result<Sampling, BuildError> {
    // A rigid motion with constant twist moves each point at a constant speed, the
    // largest at a vertex (the farthest point from the centre of rotation).
    let speed = fps
        .iter()
        .flat_map(|f| f.vertices())
        .map(|v| p.point_speed(v))
        .fold(0.0, f64::max);
    let travel = speed * p.horizon;
    let steps = ((travel / (0.5 * r)).ceil() as usize).max(1);
    if steps > MAX_STEPS {
        return Err(BuildError::PathTooLong {
            index,
            steps,
            travel,
        });
    }
    let dt = p.horizon / steps as f64;
    Ok(Sampling {
        steps,
        dt,
        dil: speed * dt,
    })
}

/// Internal order: by the direction θ = atan2(ω, v) of the path in the (v, ω) plane,
/// then by its length there. The paths that cross a cell share a narrow band of
/// curvatures (and a direction of travel) above some speed, so this order packs them
/// into few 32-path blocks: on the paper's corridor it needs 30 % fewer windows than
/// tiles of 4 speeds × 8 turn rates, and 6 % less memory.
fn internal_order(paths: &PathSet) -> Vec<u16> {
    let p = paths.paths();
    let mut order: Vec<u16> = (0..p.len() as u16).collect();
    order.sort_by(|&a, &b| {
        let key = |k: u16| {
            let q = &p[k as usize];
            (q.omega.atan2(q.v), q.v.hypot(q.omega), q.horizon)
        };
        let (ka, kb) = (key(a), key(b));
        ka.0.total_cmp(&kb.0)
            .then(ka.1.total_cmp(&kb.1))
            .then(ka.2.total_cmp(&kb.2))
            .then(a.cmp(&b))
    });
    order
}

/// Per-thread scratch of the sweep.
struct Sweep {
    cover: Coverage,
    rr: RowRanges,
    spans: Vec<Span>,
    pose_start: Vec<u32>,
    first: Vec<u16>,
    last: Vec<u16>,
    cells: Vec<u32>,
    coords: Vec<f32>,
    verts: Vec<Point>,
}

impl Sweep {
    fn new(spec: &GridSpec) -> Self {
        Self {
            cover: Coverage::new(spec.ny),
            rr: RowRanges::default(),
            spans: Vec::new(),
            pose_start: Vec::new(),
            first: vec![0; spec.cells()],
            last: vec![0; spec.cells()],
            cells: Vec::new(),
            coords: Vec::new(),
            verts: Vec::new(),
        }
    }
}

/// Entries of one path: (cell, first step) outside the zero cells, and its dwell bins.
#[derive(Default, Clone)]
struct PathEntries {
    cells: Vec<(u32, i16)>,
    /// Poses before the grown footprint first reaches past the grid (the path's step
    /// count when it never does).
    visible: u16,
    lo: f32,
    scale: f32,
    moving: Vec<u16>,
    zero: Vec<u16>,
}

fn sweep_path(
    spec: &GridSpec,
    pieces: &[Vec<Point>],
    path: &CircularPath,
    s: Sampling,
    zero_mask: &[u64],
    w: &mut Sweep,
) -> PathEntries {
    w.spans.clear();
    w.pose_start.clear();
    w.cells.clear();
    let nx = spec.nx;
    // Forward: cells met first at pose k get first = k. The pose at k·dt grown by the
    // largest displacement within a step covers everything swept until (k+1)·dt.
    w.cover.clear();
    let [gx0, gy0, gx1, gy1] = spec.extent();
    let mut visible = s.steps;
    for k in 0..s.steps {
        let pose = path.pose_at(k as f64 * s.dt);
        w.pose_start.push(w.spans.len() as u32);
        for piece in pieces {
            w.verts.clear();
            w.verts.extend(piece.iter().map(|&v| pose.transform(v)));
            if visible == s.steps
                && w.verts.iter().any(|v| {
                    v[0] - s.dil < gx0
                        || v[0] + s.dil > gx1
                        || v[1] - s.dil < gy0
                        || v[1] + s.dil > gy1
                })
            {
                visible = k;
            }
            spans_of_piece(spec, &w.verts, s.dil, &mut w.rr, &mut w.spans);
        }
        let (a, b) = (w.pose_start[k] as usize, w.spans.len());
        for sp in &w.spans[a..b] {
            let row = sp.row * nx;
            let (first, cells) = (&mut w.first, &mut w.cells);
            w.cover.insert(*sp, |x, y| {
                for i in x..=y {
                    let c = row + (i - spec.i_min) as u32;
                    first[c as usize] = k as u16;
                    cells.push(c);
                }
            });
        }
    }
    w.pose_start.push(w.spans.len() as u32);
    // Backward over the same spans: cells met first going back from the end get
    // last = k, the last pose whose grown footprint covers them.
    w.cover.clear();
    for k in (0..s.steps).rev() {
        let (a, b) = (w.pose_start[k] as usize, w.pose_start[k + 1] as usize);
        for sp in &w.spans[a..b] {
            let row = sp.row * nx;
            let last = &mut w.last;
            w.cover.insert(*sp, |x, y| {
                for i in x..=y {
                    last[(row + (i - spec.i_min) as u32) as usize] = k as u16;
                }
            });
        }
    }
    // Dwell bins over the distance coordinate of the cells' centres.
    let r = spec.resolution;
    let coord = |c: u32| {
        let (i, j) = spec.ij(c);
        dwell_coordinate(
            path.v,
            path.omega,
            (i as f64 + 0.5) * r,
            (j as f64 + 0.5) * r,
        )
    };
    w.coords.clear();
    w.coords.extend(w.cells.iter().map(|&c| coord(c) as f32));
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for &d in &w.coords {
        lo = lo.min(d);
        hi = hi.max(d);
    }
    let scale = DWELL_BINS as f32 / (hi - lo).max(1e-6) * (1.0 - 1e-6);
    let mut out = PathEntries {
        cells: Vec::with_capacity(w.cells.len()),
        visible: visible as u16,
        lo,
        scale,
        moving: vec![0; DWELL_BINS],
        zero: vec![0; DWELL_BINS],
    };
    for (&c, &d) in w.cells.iter().zip(&w.coords) {
        let (f, l) = (w.first[c as usize], w.last[c as usize]);
        let bin = dwell_bin(d, out.lo, out.scale);
        // Covered through the last pose: blocked until the horizon.
        let to_horizon = l as usize + 1 >= s.steps;
        if zero_mask[(c >> 6) as usize] >> (c & 63) & 1 != 0 {
            let z = &mut out.zero[bin];
            *z = if to_horizon { DWELL_ALL } else { (*z).max(l) };
        } else {
            let m = &mut out.moving[bin];
            *m = if to_horizon {
                DWELL_ALL
            } else {
                (*m).max(l - f)
            };
            out.cells.push((c, f as i16));
        }
    }
    out
}

/// The dwell bin of distance coordinate `d` [m]; the f32 rounding of the query side
/// is the same as here, so a cell always finds the bin it was counted in.
#[inline]
pub(super) fn dwell_bin(d: f32, lo: f32, scale: f32) -> usize {
    (((d - lo) * scale).max(0.0) as usize).min(DWELL_BINS - 1)
}

/// For each internal path, the internal index of its mirror image (v, −ω) when the
/// sweep may be reflected instead of swept: the footprint is symmetric about the x
/// axis, the grid's rows are symmetric about y = 0 (row j ↔ row −1−j), and the two
/// paths are sampled alike.
fn mirror_partners(
    spec: &GridSpec,
    paths: &PathSet,
    order: &[u16],
    samplings: &[Sampling],
    footprint: &Footprint,
) -> Vec<Option<usize>> {
    let mut none = vec![None; order.len()];
    let grid_symmetric = spec.ny.is_multiple_of(2) && spec.j_min == -(spec.ny as i32 / 2);
    let mirrored = |p: &crate::geometry::Polygon| -> Vec<Point> {
        p.vertices().iter().map(|v| [v[0], -v[1]]).collect()
    };
    let fp_symmetric = footprint.polygons().iter().all(|p| {
        let m = mirrored(p);
        footprint
            .polygons()
            .iter()
            .any(|q| same_vertex_set(q.vertices(), &m))
    });
    if !grid_symmetric || !fp_symmetric {
        return none;
    }
    let key = |k: usize| {
        let p = &paths.paths()[order[k] as usize];
        (p.v.to_bits(), p.omega.to_bits(), p.horizon.to_bits())
    };
    let index: std::collections::HashMap<_, usize> =
        (0..order.len()).map(|k| (key(k), k)).collect();
    for (k, slot) in none.iter_mut().enumerate() {
        let p = &paths.paths()[order[k] as usize];
        if p.omega != 0.0 {
            let want = (p.v.to_bits(), (-p.omega).to_bits(), p.horizon.to_bits());
            // The pair must also share its pose steps: another, asymmetric footprint
            // in the table may make one path's fastest point faster than its mirror's.
            let same_steps = |m: usize| {
                samplings[m].steps == samplings[k].steps && samplings[m].dt == samplings[k].dt
            };
            *slot = index
                .get(&want)
                .copied()
                .filter(|&m| m != k && same_steps(m));
        }
    }
    none
}

fn same_vertex_set(a: &[Point], b: &[Point]) -> bool {
    a.len() == b.len() && a.iter().all(|v| b.contains(v))
}

/// The entries of the mirror image of a swept path: cell (i, j) becomes (i, −1−j);
/// distances from the centre of rotation, hence the dwell bins, are unchanged.
fn reflect(spec: &GridSpec, e: &PathEntries) -> PathEntries {
    let nx = spec.nx;
    let ny = spec.ny;
    PathEntries {
        cells: e
            .cells
            .iter()
            .map(|&(c, f)| ((ny - 1 - c / nx) * nx + c % nx, f))
            .collect(),
        ..e.clone()
    }
}

/// Appends one cell's record (see [`Layer`]) for its entries, sorted by path.
fn encode_cell(ent_path: &[u16], ent_step: &[i16], data: &mut Vec<u8>) -> Result<(), BuildError> {
    if ent_path.is_empty() {
        return Ok(());
    }
    let n = ent_path.len();
    let base = *ent_step.iter().min().expect("non-empty") as u16;
    // Steps up to 254 above the base fit a byte; 255 is `ABSENT`.
    let narrow = |i: usize| (ent_step[i] as u16 - base) < ABSENT as u16;
    let mut wins: Vec<(u16, [u8; WINDOW])> = Vec::new();
    for i in (0..n).filter(|&i| narrow(i)) {
        // Windows sit on 32-path blocks, so that the query's vector loads and stores
        // of the paths' steps are whole, aligned blocks.
        let first = ent_path[i] / WINDOW as u16 * WINDOW as u16;
        if wins.last().is_none_or(|w| w.0 != first) {
            wins.push((first, [ABSENT; WINDOW]));
        }
        let w = wins.last_mut().expect("pushed");
        w.1[(ent_path[i] - first) as usize] = (ent_step[i] as u16 - base) as u8;
    }
    let wide: Vec<usize> = (0..n).filter(|&i| !narrow(i)).collect();
    if wins.len() > u16::MAX as usize || wide.len() > u16::MAX as usize {
        return Err(BuildError::TooLarge(n));
    }
    data.extend_from_slice(&base.to_le_bytes());
    data.extend_from_slice(&(wins.len() as u16).to_le_bytes());
    data.extend_from_slice(&(wide.len() as u16).to_le_bytes());
    for (first, _) in &wins {
        data.extend_from_slice(&first.to_le_bytes());
    }
    for &i in &wide {
        data.extend_from_slice(&ent_path[i].to_le_bytes());
        data.extend_from_slice(&ent_step[i].to_le_bytes());
    }
    for (_, bytes) in &wins {
        data.extend_from_slice(bytes);
    }
    Ok(())
}

/// Whether every polygon is too wide to fit inside one cell, at any rotation (its
/// bounding box exceeds the cell diagonal on some side), so that interior cells of
/// occupied regions may be skipped.
pub(super) fn prunable(footprint: &Footprint, r: f64) -> bool {
    footprint.polygons().iter().all(|p| {
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for v in p.vertices() {
            (x0, y0, x1, y1) = (x0.min(v[0]), y0.min(v[1]), x1.max(v[0]), y1.max(v[1]));
        }
        (x1 - x0).max(y1 - y0) > r * std::f64::consts::SQRT_2
    })
}

/// Cells whose closed square meets the footprint at the start pose, sorted.
fn zero_cells(spec: &GridSpec, pieces: &[Vec<Point>]) -> Vec<u32> {
    let mut spans = Vec::new();
    let mut rr = RowRanges::default();
    for p in pieces {
        spans_of_piece(spec, p, 0.0, &mut rr, &mut spans);
    }
    let mut cells: Vec<u32> = spans
        .iter()
        .flat_map(|s| (s.a..=s.b).map(move |i| s.row * spec.nx + (i - spec.i_min) as u32))
        .collect();
    cells.sort_unstable();
    cells.dedup();
    cells
}

impl CollisionTable {
    /// Builds the table of `paths` × `footprints` over the local grid `spec`, in
    /// parallel on all cores (rayon).
    ///
    /// Poses are `dt = Δt / ⌈travel / (r/2)⌉` apart, `travel` [m] being the distance
    /// the fastest footprint point moves along the path; each pose's footprint grown
    /// by that step's displacement covers every cell swept until the next pose, so no
    /// collision is missed.
    pub fn build(
        paths: &PathSet,
        footprints: &[Footprint],
        spec: &GridSpec,
    ) -> Result<Self, BuildError> {
        if footprints.is_empty() {
            return Err(BuildError::NoFootprint);
        }
        if footprints.len() > 255 {
            return Err(BuildError::TooManyFootprints(footprints.len()));
        }
        let order = internal_order(paths);
        let r = spec.resolution;
        let samplings: Vec<Sampling> = order
            .iter()
            .map(|&u| sampling(&paths.paths()[u as usize], footprints, r, u as usize))
            .collect::<Result<_, _>>()?;
        let [gx0, gy0, gx1, gy1] = spec.extent();
        for (index, f) in footprints.iter().enumerate() {
            let [x0, y0, x1, y1] = f.bounds();
            if x0 < gx0 || y0 < gy0 || x1 > gx1 || y1 > gy1 {
                return Err(BuildError::FootprintOutsideGrid { footprint: index });
            }
        }
        let layers = footprints
            .iter()
            .map(|f| build_layer(spec, paths, &order, &samplings, f))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            spec: *spec,
            paths: paths.clone(),
            footprints: footprints.to_vec(),
            dt: samplings.iter().map(|s| s.dt as f32).collect(),
            steps: samplings.iter().map(|s| s.steps as i16).collect(),
            order,
            layers,
        })
    }
}

fn build_layer(
    spec: &GridSpec,
    paths: &PathSet,
    order: &[u16],
    samplings: &[Sampling],
    footprint: &Footprint,
) -> Result<Layer, BuildError> {
    let pieces = footprint.convex_pieces();
    let ncells = spec.cells();
    let zero_cells = zero_cells(spec, &pieces);
    let zero_mask = super::zero_mask_of(&zero_cells, ncells);
    // Mirror pairs: with a footprint and grid symmetric about the x axis, the sweep
    // of (v, −ω) is the mirror image of that of (v, ω); sweep one, reflect the other.
    let mirror = mirror_partners(spec, paths, order, samplings, footprint);
    let swept: Vec<Option<PathEntries>> = order
        .par_iter()
        .zip(samplings.par_iter())
        .enumerate()
        .map_init(
            || Sweep::new(spec),
            |w, (k, (&u, &s))| {
                (mirror[k].is_none_or(|m| m > k)).then(|| {
                    sweep_path(spec, &pieces, &paths.paths()[u as usize], s, &zero_mask, w)
                })
            },
        )
        .collect();
    let reflected: Vec<Option<PathEntries>> = (0..order.len())
        .into_par_iter()
        .map(|k| match (&swept[k], mirror[k]) {
            (None, Some(m)) => swept[m].as_ref().map(|e| reflect(spec, e)),
            _ => None,
        })
        .collect();
    let per_path: Vec<PathEntries> = swept
        .into_iter()
        .zip(reflected)
        .map(|(a, b)| a.or(b).expect("each path is swept or reflected"))
        .collect();
    let visible: Vec<i16> = per_path.iter().map(|e| e.visible as i16).collect();
    let mut dwell = Dwell::default();
    for e in &per_path {
        dwell.lo.push(e.lo);
        dwell.scale.push(e.scale);
        dwell.moving.extend_from_slice(&e.moving);
        dwell.zero.extend_from_slice(&e.zero);
    }
    // Transpose path-major entries into cell-major records (a counting sort by cell
    // keeps the internal path order inside each cell).
    let mut count = vec![0u32; ncells + 1];
    for e in &per_path {
        for &(c, _) in &e.cells {
            count[c as usize + 1] += 1;
        }
    }
    let total: usize = count.iter().map(|&c| c as usize).sum();
    if total > u32::MAX as usize / 4 {
        return Err(BuildError::TooLarge(total));
    }
    for c in 0..ncells {
        count[c + 1] += count[c];
    }
    let mut cursor = count.clone();
    let mut ent_path = vec![0u16; total];
    let mut ent_step = vec![0i16; total];
    for (k, e) in per_path.iter().enumerate() {
        for &(c, f) in &e.cells {
            let at = &mut cursor[c as usize];
            ent_path[*at as usize] = k as u16;
            ent_step[*at as usize] = f;
            *at += 1;
        }
    }
    drop(per_path);
    // Encode the cells' records in parallel chunks, then join them.
    let chunk = ncells.div_ceil(rayon::current_num_threads() * 8).max(1);
    let parts: Vec<(Vec<u32>, Vec<u8>)> = (0..ncells)
        .step_by(chunk)
        .collect::<Vec<_>>()
        .into_par_iter()
        .map(|c0| {
            let (mut offs, mut data) = (Vec::with_capacity(chunk), Vec::new());
            for c in c0..(c0 + chunk).min(ncells) {
                offs.push(data.len() as u32);
                encode_cell(
                    &ent_path[count[c] as usize..count[c + 1] as usize],
                    &ent_step[count[c] as usize..count[c + 1] as usize],
                    &mut data,
                )?;
            }
            Ok((offs, data))
        })
        .collect::<Result<_, BuildError>>()?;
    let total_bytes: usize = parts.iter().map(|p| p.1.len()).sum();
    if total_bytes > u32::MAX as usize {
        return Err(BuildError::TooLarge(total_bytes));
    }
    let mut offsets = Vec::with_capacity(ncells + 1);
    let mut data: Vec<u8> = Vec::with_capacity(total_bytes + PAD);
    for (offs, d) in parts {
        let at = data.len() as u32;
        offsets.extend(offs.iter().map(|o| o + at));
        data.extend_from_slice(&d);
    }
    if data.len() > u32::MAX as usize {
        return Err(BuildError::TooLarge(data.len()));
    }
    offsets.push(data.len() as u32);
    data.extend_from_slice(&[0; PAD]);
    data.shrink_to_fit();
    let prune_interior = prunable(footprint, spec.resolution);
    Ok(Layer {
        zero_mask,
        zero_cells,
        offsets,
        data,
        dwell,
        visible,
        prune_interior,
    })
}

/// A step count for a message: a saturated one (a path that overflows) says so.
fn steps_text(steps: usize) -> String {
    if steps == usize::MAX {
        "more than 2^64".into()
    } else {
        steps.to_string()
    }
}

/// A distance [m] for a message: one decimal, or 4 significant digits when huge
/// (not hundreds of digits for `omega: 1e300`).
fn metres_text(m: f64) -> String {
    if m.abs() < 1e6 {
        format!("{m:.1}")
    } else {
        format!("{m:.3e}")
    }
}
