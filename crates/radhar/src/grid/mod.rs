//! Occupancy grids: the robot-centred local grid of the collision engine, and world
//! maps in ROS map_server format from which a local grid is cut.
//!
//! Local-grid cell (i, j) covers [i·r, (i+1)·r) × [j·r, (j+1)·r) in the robot frame
//! (r the resolution [m]); an occupied cell is an obstacle over its whole square.
//! Cells are numbered row by row, as a ROS `OccupancyGrid` and a numpy array of shape
//! `(ny, nx)`: index = (j − j_min)·nx + (i − i_min).

mod distance;
mod local;
pub mod map;
pub(crate) mod raster;

pub use distance::{distance_transform, DistanceScratch};
pub use local::{Cloud, LocalGridBuilder};

use crate::geometry::Point;

/// Most cells a local grid may have (2²⁸, 1 GiB of `u32` counters): beyond this the
/// lookup table cannot fit in memory.
pub const MAX_CELLS: usize = 1 << 28;

/// Errors of grid geometry and occupancy input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GridError {
    /// The resolution must be a positive, finite number of metres.
    #[error("resolution {0} m is not positive and finite; give e.g. 0.02")]
    BadResolution(f64),
    /// A size must be positive and finite.
    #[error("grid size {0} m is not positive and finite")]
    BadSize(f64),
    /// The grid would not fit in memory.
    #[error(
        "grid of {nx} × {ny} cells exceeds {max} cells; use a coarser resolution or a smaller area"
    )]
    TooLarge {
        /// Cells along x.
        nx: u64,
        /// Cells along y.
        ny: u64,
        /// The limit.
        max: usize,
    },
    /// A point is NaN or infinite.
    #[error("point {index} is not finite ({x}, {y})")]
    NonFinitePoint {
        /// Index of the point.
        index: usize,
        /// Its x [m].
        x: f64,
        /// Its y [m].
        y: f64,
    },
    /// A cell index lies outside the grid.
    #[error("cell index {index} is outside the grid of {cells} cells")]
    CellOutOfRange {
        /// The index given.
        index: u64,
        /// Number of cells of the grid.
        cells: usize,
    },
    /// A mask does not have the grid's shape.
    #[error("occupancy mask has {got} cells; the grid has {ny} × {nx} = {want} (shape (ny, nx))")]
    ShapeMismatch {
        /// Cells given.
        got: usize,
        /// Cells wanted.
        want: usize,
        /// Rows (y).
        ny: usize,
        /// Columns (x).
        nx: usize,
    },
    /// A time window is empty, negative or not finite.
    #[error("time window {index} [{t0}, {t1}] s is invalid; give finite 0 ≤ t0 ≤ t1")]
    BadWindow {
        /// Index of the timed cell.
        index: usize,
        /// Start [s].
        t0: f32,
        /// End [s].
        t1: f32,
    },
}

/// Geometry of a robot-centred local grid: resolution and the range of cell indices.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GridSpec {
    /// Cell side [m].
    pub resolution: f64,
    /// Index i of the first column (cells at x ≥ i_min·r).
    pub i_min: i32,
    /// Index j of the first row (cells at y ≥ j_min·r).
    pub j_min: i32,
    /// Number of columns (along x).
    pub nx: u32,
    /// Number of rows (along y).
    pub ny: u32,
}

impl GridSpec {
    /// A grid of `length` × `width` [m] centred on the robot origin, at `resolution` [m].
    /// The paper's grid is `centred(0.02, 9.8, 7.0)`: 490 × 350 = 171,500 cells.
    pub fn centred(resolution: f64, length: f64, width: f64) -> Result<Self, GridError> {
        check_resolution(resolution)?;
        for s in [length, width] {
            if !(s.is_finite() && s > 0.0) {
                return Err(GridError::BadSize(s));
            }
        }
        let hx = (length / 2.0 / resolution - 1e-9).ceil().max(1.0);
        let hy = (width / 2.0 / resolution - 1e-9).ceil().max(1.0);
        Self::from_bounds(resolution, -hx, -hy, hx, hy)
    }

    /// The paper's local grid: 2 cm cells over 9.8 m × 7 m.
    pub fn paper() -> Self {
        Self::centred(0.02, 9.8, 7.0).expect("valid")
    }

    /// The smallest grid at `resolution` [m] that covers the box
    /// [x0, x1] × [y0, y1] [m] of the robot frame.
    pub fn covering(
        resolution: f64,
        x0: f64,
        y0: f64,
        x1: f64,
        y1: f64,
    ) -> Result<Self, GridError> {
        check_resolution(resolution)?;
        for s in [x0, y0, x1, y1] {
            if !s.is_finite() {
                return Err(GridError::BadSize(s));
            }
        }
        Self::from_bounds(
            resolution,
            (x0 / resolution).floor() - 1.0,
            (y0 / resolution).floor() - 1.0,
            (x1 / resolution).floor() + 2.0,
            (y1 / resolution).floor() + 2.0,
        )
    }

    fn from_bounds(resolution: f64, i0: f64, j0: f64, i1: f64, j1: f64) -> Result<Self, GridError> {
        let (nx, ny) = ((i1 - i0).max(1.0), (j1 - j0).max(1.0));
        if nx * ny > MAX_CELLS as f64 || i0 < i32::MIN as f64 / 2.0 || j0 < i32::MIN as f64 / 2.0 {
            return Err(GridError::TooLarge {
                nx: nx as u64,
                ny: ny as u64,
                max: MAX_CELLS,
            });
        }
        Ok(Self {
            resolution,
            i_min: i0 as i32,
            j_min: j0 as i32,
            nx: nx as u32,
            ny: ny as u32,
        })
    }

    /// Checks a spec that did not come from a constructor (e.g. read from a file).
    pub fn validate(&self) -> Result<(), GridError> {
        check_resolution(self.resolution)?;
        if self.nx == 0 || self.ny == 0 || self.cells() > MAX_CELLS {
            return Err(GridError::TooLarge {
                nx: self.nx as u64,
                ny: self.ny as u64,
                max: MAX_CELLS,
            });
        }
        Ok(())
    }

    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.nx as usize * self.ny as usize
    }

    /// Index of the cell (i, j), if inside the grid.
    #[inline]
    pub fn index(&self, i: i32, j: i32) -> Option<u32> {
        let (a, b) = (i.wrapping_sub(self.i_min), j.wrapping_sub(self.j_min));
        ((a as u32) < self.nx && (b as u32) < self.ny).then(|| b as u32 * self.nx + a as u32)
    }

    /// Cell coordinates (i, j) of an index.
    #[inline]
    pub fn ij(&self, index: u32) -> (i32, i32) {
        (
            (index % self.nx) as i32 + self.i_min,
            (index / self.nx) as i32 + self.j_min,
        )
    }

    /// Index of the cell that contains point `p` [m, robot frame], if inside the grid.
    #[inline]
    pub fn cell_of(&self, p: Point) -> Option<u32> {
        let (u, v) = (p[0] / self.resolution, p[1] / self.resolution);
        // NaN fails both comparisons.
        if !(u.abs() <= 1e9 && v.abs() <= 1e9) {
            return None;
        }
        // ⌊x⌋ without a libm call (the baseline x86-64 target has no rounding
        // instruction): truncate, then step down for negative non-integers.
        let floor = |x: f64| {
            let t = x as i64;
            (t - (x < t as f64) as i64) as i32
        };
        self.index(floor(u), floor(v))
    }

    /// The square of cell `index`: `[xmin, ymin, xmax, ymax]` [m].
    pub fn cell_box(&self, index: u32) -> [f64; 4] {
        let (i, j) = self.ij(index);
        let r = self.resolution;
        [
            i as f64 * r,
            j as f64 * r,
            (i + 1) as f64 * r,
            (j + 1) as f64 * r,
        ]
    }

    /// The robot-frame box the grid covers: `[xmin, ymin, xmax, ymax]` [m].
    pub fn extent(&self) -> [f64; 4] {
        let r = self.resolution;
        [
            self.i_min as f64 * r,
            self.j_min as f64 * r,
            (self.i_min + self.nx as i32) as f64 * r,
            (self.j_min + self.ny as i32) as f64 * r,
        ]
    }
}

fn check_resolution(r: f64) -> Result<(), GridError> {
    if r.is_finite() && r > 0.0 {
        Ok(())
    } else {
        Err(GridError::BadResolution(r))
    }
}

/// A cell occupied only during a time window, e.g. where a walking person is predicted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedCell {
    /// Cell index in the grid.
    pub cell: u32,
    /// Window start, from now [s].
    pub t0: f32,
    /// Window end, from now [s].
    pub t1: f32,
}

/// The occupied cells of a local grid: static cells and timed cells.
///
/// Static cells are kept sorted and unique, which makes the query walk the table in
/// memory order.
#[derive(Debug, Clone, PartialEq)]
pub struct Occupancy {
    spec: GridSpec,
    cells: Vec<u32>,
    timed: Vec<TimedCell>,
}

impl Occupancy {
    /// No occupied cell.
    pub fn empty(spec: &GridSpec) -> Self {
        Self {
            spec: *spec,
            cells: Vec::new(),
            timed: Vec::new(),
        }
    }

    /// From cell indices (any order, repeats allowed); refuses indices outside the grid.
    pub fn from_cells(spec: &GridSpec, cells: &[u32]) -> Result<Self, GridError> {
        let mut o = Self::empty(spec);
        o.set_cells(cells)?;
        Ok(o)
    }

    /// Replaces the static cells, reusing the allocation (for a control loop).
    pub fn set_cells(&mut self, cells: &[u32]) -> Result<(), GridError> {
        let n = self.spec.cells();
        if let Some(&bad) = cells.iter().find(|&&c| c as usize >= n) {
            return Err(GridError::CellOutOfRange {
                index: bad as u64,
                cells: n,
            });
        }
        self.cells.clear();
        self.cells.extend_from_slice(cells);
        // Grids cut by this crate come sorted: skip the sort then.
        if !cells.windows(2).all(|w| w[0] < w[1]) {
            self.cells.sort_unstable();
            self.cells.dedup();
        }
        Ok(())
    }

    /// The static cells for a builder of this crate to fill in place; it must leave
    /// them sorted, unique and inside the grid.
    pub(crate) fn cells_mut(&mut self) -> &mut Vec<u32> {
        &mut self.cells
    }

    /// From robot-frame points [m], each marking the cell that contains it; points
    /// outside the grid are ignored, non-finite points refused.
    pub fn from_points(spec: &GridSpec, points: &[Point]) -> Result<Self, GridError> {
        let mut o = Self::empty(spec);
        o.set_points(points)?;
        Ok(o)
    }

    /// Replaces the static cells by those containing `points` [m, robot frame].
    pub fn set_points(&mut self, points: &[Point]) -> Result<(), GridError> {
        for (index, p) in points.iter().enumerate() {
            if !(p[0].is_finite() && p[1].is_finite()) {
                return Err(GridError::NonFinitePoint {
                    index,
                    x: p[0],
                    y: p[1],
                });
            }
        }
        self.cells.clear();
        self.cells
            .extend(points.iter().filter_map(|&p| self.spec.cell_of(p)));
        self.cells.sort_unstable();
        self.cells.dedup();
        Ok(())
    }

    /// From a row-major mask of shape (ny, nx): `mask[(j − j_min)·nx + (i − i_min)]`.
    pub fn from_mask(spec: &GridSpec, mask: &[bool]) -> Result<Self, GridError> {
        let mut o = Self::empty(spec);
        o.set_mask(mask)?;
        Ok(o)
    }

    /// Replaces the static cells by the true entries of a row-major (ny, nx) mask.
    pub fn set_mask(&mut self, mask: &[bool]) -> Result<(), GridError> {
        let want = self.spec.cells();
        if mask.len() != want {
            return Err(GridError::ShapeMismatch {
                got: mask.len(),
                want,
                ny: self.spec.ny as usize,
                nx: self.spec.nx as usize,
            });
        }
        self.cells.clear();
        self.cells.extend(
            mask.iter()
                .enumerate()
                .filter(|(_, &m)| m)
                .map(|(k, _)| k as u32),
        );
        Ok(())
    }

    /// Replaces the timed cells; refuses indices outside the grid and bad windows.
    pub fn set_timed(&mut self, timed: &[TimedCell]) -> Result<(), GridError> {
        let n = self.spec.cells();
        for (index, t) in timed.iter().enumerate() {
            if t.cell as usize >= n {
                return Err(GridError::CellOutOfRange {
                    index: t.cell as u64,
                    cells: n,
                });
            }
            if !(t.t0.is_finite() && t.t1.is_finite() && t.t0 >= 0.0 && t.t1 >= t.t0) {
                return Err(GridError::BadWindow {
                    index,
                    t0: t.t0,
                    t1: t.t1,
                });
            }
        }
        self.timed.clear();
        self.timed.extend_from_slice(timed);
        Ok(())
    }

    /// The grid these cells belong to.
    pub fn spec(&self) -> &GridSpec {
        &self.spec
    }

    /// Static occupied cells, sorted and unique.
    pub fn cells(&self) -> &[u32] {
        &self.cells
    }

    /// Timed cells.
    pub fn timed(&self) -> &[TimedCell] {
        &self.timed
    }

    /// The static cells as a row-major (ny, nx) mask.
    pub fn to_mask(&self) -> Vec<bool> {
        let mut m = vec![false; self.spec.cells()];
        for &c in &self.cells {
            m[c as usize] = true;
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_grid_has_171500_cells() {
        let g = GridSpec::paper();
        assert_eq!((g.nx, g.ny, g.cells()), (490, 350, 171_500));
        assert_eq!(g.extent(), [-4.9, -3.5, 4.9, 3.5]);
    }

    #[test]
    fn cells_follow_the_half_open_convention() {
        let g = GridSpec::paper();
        let c = g.cell_of([0.0, 0.0]).unwrap();
        assert_eq!(g.ij(c), (0, 0));
        assert_eq!(g.ij(g.cell_of([-0.0001, 0.0199]).unwrap()), (-1, 0));
        assert_eq!(g.ij(g.cell_of([0.02, -0.02]).unwrap()), (1, -1));
        assert_eq!(g.cell_box(c), [0.0, 0.0, 0.02, 0.02]);
        assert!(g.cell_of([4.9, 0.0]).is_none());
        assert!(g.cell_of([f64::NAN, 0.0]).is_none());
    }

    #[test]
    fn bad_input_is_refused() {
        assert!(matches!(
            GridSpec::centred(0.0, 1.0, 1.0),
            Err(GridError::BadResolution(_))
        ));
        assert!(matches!(
            GridSpec::centred(-1.0, 1.0, 1.0),
            Err(GridError::BadResolution(_))
        ));
        assert!(matches!(
            GridSpec::centred(1e-6, 100.0, 100.0),
            Err(GridError::TooLarge { .. })
        ));
        let g = GridSpec::centred(0.1, 1.0, 1.0).unwrap();
        assert!(matches!(
            Occupancy::from_cells(&g, &[1000]),
            Err(GridError::CellOutOfRange { .. })
        ));
        assert!(matches!(
            Occupancy::from_mask(&g, &[true; 3]),
            Err(GridError::ShapeMismatch { .. })
        ));
        assert!(Occupancy::from_points(&g, &[[f64::INFINITY, 0.0]]).is_err());
        let mut o = Occupancy::empty(&g);
        assert!(o
            .set_timed(&[TimedCell {
                cell: 0,
                t0: 2.0,
                t1: 1.0
            }])
            .is_err());
    }

    #[test]
    fn mask_round_trip() {
        let g = GridSpec::centred(0.1, 1.0, 0.6).unwrap();
        let o = Occupancy::from_points(&g, &[[0.05, 0.05], [0.06, 0.01], [-0.3, 0.2]]).unwrap();
        assert_eq!(o.cells().len(), 2);
        assert_eq!(Occupancy::from_mask(&g, &o.to_mask()).unwrap(), o);
    }
}
