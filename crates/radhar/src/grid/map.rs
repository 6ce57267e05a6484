//! World maps in ROS map_server format (YAML + PGM), and the robot-centred local grid
//! cut from them at a pose.
//!
//! A map is read as ROS map_server reads it: the YAML names the image, the resolution
//! [m/pixel], the pose of the lower-left pixel, and how pixel shades become occupancy
//! values (`negate`, `occupied_thresh`, `free_thresh`, `mode`). Cell values follow ROS
//! `OccupancyGrid`: [`FREE`] (0), [`OCCUPIED`] (100), [`UNKNOWN`] (−1), and in `scale` or
//! `raw` mode the values in between.
//!
//! ```
//! use radhar::geometry::Pose2;
//! use radhar::grid::{map::OccupancyMap, GridSpec};
//! // A 2 m × 2 m map at 0.1 m/pixel, one occupied cell over [1.0, 1.1]² m.
//! let mut values = vec![0i8; 20 * 20];
//! values[10 * 20 + 10] = 100;
//! let map = OccupancyMap::from_values(0.1, Pose2::default(), 20, 20, values).unwrap();
//! assert_eq!(map.world_to_cell(1.05, 1.05), Some((10, 10)));
//! // Seen from (1, 1) heading along x, the cell covers 5 × 5 local cells of 2 cm.
//! let spec = GridSpec::centred(0.02, 1.0, 1.0).unwrap();
//! let occ = map.local_occupancy(Pose2::new(1.0, 1.0, 0.0), &spec, false);
//! assert_eq!(occ.cells().len(), 25);
//! ```

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use serde_yaml_ng::Value;

use super::{GridSpec, Occupancy};
use crate::geometry::{Point, Pose2};

/// Cell value of a free cell (ROS `OccupancyGrid`).
pub const FREE: i8 = 0;
/// Cell value of an occupied cell (ROS `OccupancyGrid`); values ≥ this count as occupied.
pub const OCCUPIED: i8 = 100;
/// Cell value of an unknown cell (ROS `OccupancyGrid`); negative values count as unknown.
pub const UNKNOWN: i8 = -1;

/// Tolerance of the local-grid rasteriser [cells]: overlaps thinner than this are
/// rounding noise of aligned grids, not contact.
const EPS: f64 = 1e-6;

/// Name given to maps built in memory, in place of a file.
const IN_MEMORY: &str = "<in-memory map>";

/// How pixel shades become cell values (the YAML's `mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MapMode {
    /// Occupied (100), free (0) or unknown (−1) by the two thresholds (the default).
    #[default]
    Trinary,
    /// As trinary, but cells between the thresholds get 0..100 in proportion.
    Scale,
    /// The pixel value itself (0..=255 scaled to 8 bits) when in 0..=100, else unknown.
    Raw,
}

impl MapMode {
    /// The YAML spelling: `trinary`, `scale` or `raw`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Trinary => "trinary",
            Self::Scale => "scale",
            Self::Raw => "raw",
        }
    }

    fn parse(s: &str) -> Option<Self> {
        [Self::Trinary, Self::Scale, Self::Raw]
            .into_iter()
            .find(|m| m.as_str() == s)
    }
}

/// Errors of reading a map; every message names the file and what to fix.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MapError {
    /// The YAML file cannot be read: check its path and permissions.
    #[error("{}: cannot read the map YAML: {source}", .yaml.display())]
    YamlUnreadable {
        /// The YAML file.
        yaml: PathBuf,
        /// What the system said.
        source: io::Error,
    },
    /// The YAML is not well-formed, or not a mapping of keys: fix it at the line given.
    #[error("{}{}: malformed YAML: {message}", .yaml.display(), at(.line, .column))]
    YamlMalformed {
        /// The YAML file.
        yaml: PathBuf,
        /// Line of the fault (1-based), when known.
        line: Option<usize>,
        /// Column of the fault (1-based), when known.
        column: Option<usize>,
        /// What the parser said.
        message: String,
    },
    /// A required key is missing: add it (map_server needs `image`, `resolution`,
    /// `origin`, `negate`, `occupied_thresh` and `free_thresh`; `mode` is optional).
    #[error("{}: missing key `{key}`; add e.g. `{key}: {example}`", .yaml.display())]
    MissingKey {
        /// The YAML file.
        yaml: PathBuf,
        /// The key.
        key: &'static str,
        /// A typical value.
        example: &'static str,
    },
    /// A key's value has the wrong type: give a value of the type named.
    #[error("{}{}: `{key}` should be {expected}, found {found}", .yaml.display(), at(.line, &None))]
    WrongType {
        /// The YAML file.
        yaml: PathBuf,
        /// The key.
        key: &'static str,
        /// Line of the key (1-based), when found.
        line: Option<usize>,
        /// The type wanted.
        expected: &'static str,
        /// What was there.
        found: String,
    },
    /// `resolution` [m/pixel] is not positive and finite: give e.g. 0.05.
    #[error(
        "{}{}: resolution {value} m/pixel is not positive and finite; give e.g. 0.05",
        .yaml.display(), at(.line, &None)
    )]
    BadResolution {
        /// The YAML file (or `<in-memory map>`).
        yaml: PathBuf,
        /// Line of the key (1-based), when found.
        line: Option<usize>,
        /// The value given [m/pixel].
        value: f64,
    },
    /// A threshold is not a probability in [0, 1]: give e.g. `occupied_thresh: 0.65`,
    /// `free_thresh: 0.196`.
    #[error("{}{}: {key} {value} is outside [0, 1]; give a probability such as {example}",
        .yaml.display(), at(.line, &None))]
    BadThreshold {
        /// The YAML file.
        yaml: PathBuf,
        /// Line of the key (1-based), when found.
        line: Option<usize>,
        /// `occupied_thresh` or `free_thresh`.
        key: &'static str,
        /// The value given.
        value: f64,
        /// A typical value.
        example: &'static str,
    },
    /// `free_thresh` is not below `occupied_thresh`: lower the one or raise the other.
    #[error(
        "{}: free_thresh {free} must be below occupied_thresh {occupied}; e.g. 0.196 and 0.65",
        .yaml.display()
    )]
    ThresholdOrder {
        /// The YAML file.
        yaml: PathBuf,
        /// `free_thresh`.
        free: f64,
        /// `occupied_thresh`.
        occupied: f64,
    },
    /// `mode` is not one of `trinary`, `scale`, `raw` (lower case): fix or remove it.
    #[error("{}{}: unknown mode {mode:?}; give trinary (the default), scale or raw",
        .yaml.display(), at(.line, &None))]
    UnknownMode {
        /// The YAML file.
        yaml: PathBuf,
        /// Line of the key (1-based), when found.
        line: Option<usize>,
        /// The mode given.
        mode: String,
    },
    /// `origin` is not three finite numbers: give `[x, y, yaw]` in [m, m, rad], the
    /// pose of the lower-left pixel.
    #[error("{}{}: origin should be 3 finite numbers [x, y, yaw] (m, m, rad), found {found}",
        .yaml.display(), at(.line, &None))]
    BadOrigin {
        /// The YAML file (or `<in-memory map>`).
        yaml: PathBuf,
        /// Line of the key (1-based), when found.
        line: Option<usize>,
        /// What was there.
        found: String,
    },
    /// The image named by `image:` is not there: fix `image:` (a relative path is
    /// taken from the YAML's folder).
    #[error("{}: image {} not found (`image:` is relative to the YAML's folder)",
        .yaml.display(), .image.display())]
    MissingImage {
        /// The YAML file.
        yaml: PathBuf,
        /// The image path as resolved.
        image: PathBuf,
    },
    /// The image exists but cannot be read: check its permissions.
    #[error("{}: cannot read the map image {}: {source}", .yaml.display(), .image.display())]
    ImageUnreadable {
        /// The map's YAML file, which names the image.
        yaml: PathBuf,
        /// The image file.
        image: PathBuf,
        /// What the system said.
        source: io::Error,
    },
    /// The image is in a format not read here (PNG, JPEG, …): convert it to PGM,
    /// e.g. `convert map.png map.pgm`, and point `image:` at the PGM.
    #[error("{}: {format} images are not supported; convert it to PGM (P5), e.g. `convert map.png map.pgm`",
        .image.display())]
    UnsupportedImage {
        /// The image file.
        image: PathBuf,
        /// The format recognised.
        format: &'static str,
    },
    /// The file is not a PGM/PPM image: give a P5, P2, P6 or P3 file.
    #[error("{}: not a PGM/PPM image: starts with {found}; expected P5, P2, P6 or P3",
        .image.display())]
    BadMagic {
        /// The image file.
        image: PathBuf,
        /// Its first bytes.
        found: String,
    },
    /// The PGM/PPM header, or a pixel, is malformed: re-save the image.
    #[error("{}: malformed image: {message}", .image.display())]
    MalformedImage {
        /// The image file.
        image: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The image ends before all its pixels: the file was cut short; copy it again.
    #[error("{}: truncated image: expected {expected} {unit}, found {found}", .image.display())]
    Truncated {
        /// The image file.
        image: PathBuf,
        /// What the header's size needs.
        expected: u64,
        /// What the file holds.
        found: u64,
        /// `bytes of pixels` (binary) or `pixel values` (ASCII).
        unit: &'static str,
    },
    /// The image holds more pixel data than its header's size: fix the width and
    /// height in the header.
    #[error("{}: header says {width}×{height} pixels, which need {expected} {unit}, but the file holds {found}",
        .image.display())]
    SizeMismatch {
        /// The image file.
        image: PathBuf,
        /// Width in the header [pixels].
        width: u32,
        /// Height in the header [pixels].
        height: u32,
        /// What the header's size needs.
        expected: u64,
        /// What the file holds.
        found: u64,
        /// `bytes of pixels` (binary) or `pixel values` (ASCII).
        unit: &'static str,
    },
    /// In-memory values do not fill `width × height` cells: give one value per cell,
    /// bottom row first, and a size of at least 1 × 1.
    #[error("{IN_MEMORY}: {len} values for {width}×{height} cells; give width·height values, width and height ≥ 1")]
    ValuesShape {
        /// Width given [cells].
        width: u32,
        /// Height given [cells].
        height: u32,
        /// Number of values given.
        len: usize,
    },
}

/// `:line` or `:line:column` after a file name, or nothing.
fn at(line: &Option<usize>, column: &Option<usize>) -> String {
    match (line, column) {
        (Some(l), Some(c)) => format!(":{l}:{c}"),
        (Some(l), None) => format!(":{l}"),
        _ => String::new(),
    }
}

/// A world occupancy map, as ROS map_server loads it.
///
/// Cell (col, row) covers [col·r, (col+1)·r) × [row·r, (row+1)·r) in the map frame,
/// whose pose in the world is [`origin`](Self::origin) (r the resolution [m]). Row 0 is
/// the lowest (bottom) row: the image, stored top row first, is flipped.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyMap {
    source: PathBuf,
    resolution: f64,
    origin: Pose2,
    width: u32,
    height: u32,
    mode: MapMode,
    /// Row-major, bottom row first: `data[row·width + col]`.
    data: Vec<i8>,
}

impl OccupancyMap {
    /// Reads a map from its map_server YAML and the image it names.
    ///
    /// Keys: `image` (relative to the YAML's folder, or absolute), `resolution`
    /// [m/pixel], `origin` [x m, y m, yaw rad] (pose of the lower-left pixel), `negate`
    /// (0/1 or a boolean), `occupied_thresh` and `free_thresh` (probabilities), and
    /// optionally `mode` (`trinary`, `scale`, `raw`). Images are PGM (P5 8- or 16-bit,
    /// P2) or PPM (P6, P3; read as grey, the mean of the channels).
    pub fn load(yaml: &Path) -> Result<Self, MapError> {
        let max = crate::limits::MAX_MAP_YAML_BYTES;
        if let Ok(meta) = fs::metadata(yaml) {
            if meta.is_file() && meta.len() > max {
                return Err(MapError::YamlMalformed {
                    yaml: yaml.to_path_buf(),
                    line: None,
                    column: None,
                    message: format!(
                        "{} bytes; a map YAML holds a few keys, at most {max} bytes (the limit of the map reader)",
                        meta.len()
                    ),
                });
            }
        }
        let text = fs::read_to_string(yaml).map_err(|source| MapError::YamlUnreadable {
            yaml: yaml.to_path_buf(),
            source,
        })?;
        let meta = MapYaml::parse(yaml, &text)?;
        let bytes = fs::read(&meta.image).map_err(|source| match source.kind() {
            io::ErrorKind::NotFound => MapError::MissingImage {
                yaml: yaml.to_path_buf(),
                image: meta.image.clone(),
            },
            _ => MapError::ImageUnreadable {
                yaml: yaml.to_path_buf(),
                image: meta.image.clone(),
                source,
            },
        })?;
        let image = Pnm::parse(&bytes).map_err(|e| e.at(&meta.image))?;
        Ok(Self {
            source: yaml.to_path_buf(),
            resolution: meta.resolution,
            origin: meta.origin,
            width: image.width,
            height: image.height,
            mode: meta.reading.mode,
            data: meta.reading.cells(&image),
        })
    }

    /// A map from cell values, row-major and bottom row first (`values[row·width + col]`),
    /// at `resolution` [m/cell] with the lower-left cell's corner at `origin` [m, rad].
    pub fn from_values(
        resolution: f64,
        origin: Pose2,
        width: u32,
        height: u32,
        values: Vec<i8>,
    ) -> Result<Self, MapError> {
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(MapError::BadResolution {
                yaml: IN_MEMORY.into(),
                line: None,
                value: resolution,
            });
        }
        if ![origin.x, origin.y, origin.theta]
            .iter()
            .all(|v| v.is_finite())
        {
            return Err(MapError::BadOrigin {
                yaml: IN_MEMORY.into(),
                line: None,
                found: format!("[{}, {}, {}]", origin.x, origin.y, origin.theta),
            });
        }
        if width == 0 || height == 0 || values.len() as u64 != width as u64 * height as u64 {
            return Err(MapError::ValuesShape {
                width,
                height,
                len: values.len(),
            });
        }
        Ok(Self {
            source: IN_MEMORY.into(),
            resolution,
            origin,
            width,
            height,
            mode: MapMode::Trinary,
            data: values,
        })
    }

    /// Side of a cell [m].
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// Pose of the map frame in the world: the lower-left corner of cell (0, 0) [m, rad].
    pub fn origin(&self) -> Pose2 {
        self.origin
    }

    /// Number of columns (along the map's x) [cells].
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Number of rows (along the map's y) [cells].
    pub fn height(&self) -> u32 {
        self.height
    }

    /// How the pixels were read.
    pub fn mode(&self) -> MapMode {
        self.mode
    }

    /// The YAML the map was read from (`<in-memory map>` for [`from_values`](Self::from_values)).
    pub fn source(&self) -> &Path {
        &self.source
    }

    /// All cell values, row-major and bottom row first: shape (height, width).
    pub fn data(&self) -> &[i8] {
        &self.data
    }

    /// Value of cell (col, row): 0 free … 100 occupied, −1 unknown; cells outside the
    /// map read as unknown.
    pub fn value(&self, col: u32, row: u32) -> i8 {
        if col < self.width && row < self.height {
            self.data[row as usize * self.width as usize + col as usize]
        } else {
            UNKNOWN
        }
    }

    /// Whether cell (col, row) is occupied: value ≥ 100, costmap_2d's default lethal
    /// threshold (partly occupied `scale`/`raw` values below 100 are not).
    pub fn is_occupied(&self, col: u32, row: u32) -> bool {
        self.value(col, row) >= OCCUPIED
    }

    /// Fraction of cells that are occupied (value ≥ 100) [0..1].
    pub fn occupied_fraction(&self) -> f64 {
        self.fraction(|v| v >= OCCUPIED)
    }

    /// Fraction of cells that are free (value 0) [0..1]. In `scale` and `raw` modes the
    /// three fractions may sum to less than 1: the rest are partly occupied.
    pub fn free_fraction(&self) -> f64 {
        self.fraction(|v| v == FREE)
    }

    /// Fraction of cells that are unknown (value < 0) [0..1].
    pub fn unknown_fraction(&self) -> f64 {
        self.fraction(|v| v < 0)
    }

    fn fraction(&self, pred: impl Fn(i8) -> bool) -> f64 {
        self.data.iter().filter(|&&v| pred(v)).count() as f64 / self.data.len().max(1) as f64
    }

    /// The cell (col, row) that contains the world point (x, y) [m], if on the map.
    pub fn world_to_cell(&self, x: f64, y: f64) -> Option<(u32, u32)> {
        let [mx, my] = self.origin.inverse_transform([x, y]);
        let (c, r) = (
            (mx / self.resolution).floor(),
            (my / self.resolution).floor(),
        );
        let inside = |v: f64, n: u32| (0.0..n as f64).contains(&v);
        (inside(c, self.width) && inside(r, self.height)).then_some((c as u32, r as u32))
    }

    /// World position of the centre of cell (col, row) [m].
    pub fn cell_centre(&self, col: u32, row: u32) -> Point {
        let r = self.resolution;
        self.origin
            .transform([(col as f64 + 0.5) * r, (row as f64 + 0.5) * r])
    }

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

// ---------------------------------------------------------------------------------
// The YAML

/// What a map YAML says.
struct MapYaml {
    image: PathBuf,
    resolution: f64,
    origin: Pose2,
    reading: Reading,
}

/// How pixel shades become cell values.
struct Reading {
    mode: MapMode,
    negate: bool,
    occupied_thresh: f64,
    free_thresh: f64,
}

impl MapYaml {
    fn parse(yaml: &Path, text: &str) -> Result<Self, MapError> {
        let doc = YamlDoc::parse(yaml, text)?;
        let image = doc.image()?;
        let resolution = doc.number("resolution")?;
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(MapError::BadResolution {
                yaml: doc.path(),
                line: doc.line("resolution"),
                value: resolution,
            });
        }
        let origin = doc.origin()?;
        let negate = doc.negate()?;
        let occupied_thresh = doc.threshold("occupied_thresh")?;
        let free_thresh = doc.threshold("free_thresh")?;
        if free_thresh >= occupied_thresh {
            return Err(MapError::ThresholdOrder {
                yaml: doc.path(),
                free: free_thresh,
                occupied: occupied_thresh,
            });
        }
        let mode = doc.mode()?;
        Ok(Self {
            image,
            resolution,
            origin,
            reading: Reading {
                mode,
                negate,
                occupied_thresh,
                free_thresh,
            },
        })
    }
}

/// A parsed YAML mapping, with its text kept to point at the lines of keys.
struct YamlDoc<'a> {
    yaml: &'a Path,
    text: &'a str,
    keys: serde_yaml_ng::Mapping,
}

impl<'a> YamlDoc<'a> {
    fn parse(yaml: &'a Path, text: &'a str) -> Result<Self, MapError> {
        let malformed = |line, column, message| MapError::YamlMalformed {
            yaml: yaml.to_path_buf(),
            line,
            column,
            message,
        };
        if let Some((line, column)) = crate::limits::check_yaml_depth(text) {
            return Err(malformed(
                Some(line),
                Some(column),
                format!(
                    "nested deeper than {} levels (the limit of the YAML readers)",
                    crate::limits::MAX_YAML_DEPTH
                ),
            ));
        }
        if let Some((line, column)) = crate::limits::find_yaml_alias(text) {
            return Err(malformed(
                Some(line),
                Some(column),
                "an alias (`*name`): a map's YAML is a few plain keys, and aliases are \
                 refused (expanded, a few of them can hold gigabytes)"
                    .into(),
            ));
        }
        match serde_yaml_ng::from_str::<Value>(text) {
            Ok(Value::Mapping(keys)) => Ok(Self { yaml, text, keys }),
            Ok(Value::Null) => Err(malformed(
                None,
                None,
                "the document is empty; give keys such as `image: map.pgm`".into(),
            )),
            Ok(other) => Err(malformed(
                None,
                None,
                format!(
                    "the document is {}, not a mapping of keys such as `image:`",
                    describe(&other)
                ),
            )),
            Err(e) => {
                let loc = e.location();
                Err(malformed(
                    loc.as_ref().map(|l| l.line()),
                    loc.map(|l| l.column()),
                    e.to_string(),
                ))
            }
        }
    }

    fn path(&self) -> PathBuf {
        self.yaml.to_path_buf()
    }

    /// Line (1-based) of a top-level `key:` in the text, for messages.
    fn line(&self, key: &str) -> Option<usize> {
        let quoted = [key.to_string(), format!("\"{key}\""), format!("'{key}'")];
        self.text
            .lines()
            .position(|l| {
                quoted.iter().any(|q| {
                    l.strip_prefix(q.as_str())
                        .is_some_and(|r| r.trim_start().starts_with(':'))
                })
            })
            .map(|n| n + 1)
    }

    fn get(&self, key: &'static str) -> Result<&Value, MapError> {
        self.keys.get(key).ok_or_else(|| MapError::MissingKey {
            yaml: self.path(),
            key,
            example: example(key),
        })
    }

    fn wrong_type(&self, key: &'static str, expected: &'static str, found: &Value) -> MapError {
        MapError::WrongType {
            yaml: self.path(),
            key,
            line: self.line(key),
            expected,
            found: describe(found),
        }
    }

    fn number(&self, key: &'static str) -> Result<f64, MapError> {
        let v = self.get(key)?;
        v.as_f64()
            .ok_or_else(|| self.wrong_type(key, "a number", v))
    }

    /// The image path, taken from the YAML's folder unless absolute.
    fn image(&self) -> Result<PathBuf, MapError> {
        let v = self.get("image")?;
        match v.as_str() {
            Some(s) if !s.is_empty() => {
                let folder = self.yaml.parent().unwrap_or(Path::new(""));
                Ok(folder.join(s))
            }
            _ => Err(self.wrong_type("image", "a file name such as map.pgm", v)),
        }
    }

    fn origin(&self) -> Result<Pose2, MapError> {
        let v = self.get("origin")?;
        let xs: Option<Vec<f64>> = v
            .as_sequence()
            .map(|s| s.iter().map(Value::as_f64).collect())
            .unwrap_or(None);
        match xs.as_deref() {
            Some(&[x, y, yaw]) if [x, y, yaw].iter().all(|c| c.is_finite()) => {
                Ok(Pose2::new(x, y, yaw))
            }
            _ => Err(MapError::BadOrigin {
                yaml: self.path(),
                line: self.line("origin"),
                found: describe(v),
            }),
        }
    }

    /// `negate`: an integer (non-zero is true, as map_server reads it) or a boolean,
    /// including YAML 1.1's yes/no/on/off that map_server's yaml-cpp accepts.
    fn negate(&self) -> Result<bool, MapError> {
        let v = self.get("negate")?;
        let b = match v {
            Value::Bool(b) => Some(*b),
            Value::Number(n) => n.as_i64().map(|i| i != 0),
            Value::String(s) => match s.as_str() {
                "y" | "Y" | "yes" | "Yes" | "YES" | "on" | "On" | "ON" | "True" | "TRUE" => {
                    Some(true)
                }
                "n" | "N" | "no" | "No" | "NO" | "off" | "Off" | "OFF" | "False" | "FALSE" => {
                    Some(false)
                }
                _ => None,
            },
            _ => None,
        };
        b.ok_or_else(|| self.wrong_type("negate", "0, 1, true or false", v))
    }

    fn threshold(&self, key: &'static str) -> Result<f64, MapError> {
        let value = self.number(key)?;
        if (0.0..=1.0).contains(&value) {
            Ok(value)
        } else {
            Err(MapError::BadThreshold {
                yaml: self.path(),
                line: self.line(key),
                key,
                value,
                example: example(key),
            })
        }
    }

    fn mode(&self) -> Result<MapMode, MapError> {
        let Some(v) = self.keys.get("mode") else {
            return Ok(MapMode::Trinary);
        };
        let s = v
            .as_str()
            .ok_or_else(|| self.wrong_type("mode", "trinary, scale or raw", v))?;
        MapMode::parse(s).ok_or_else(|| MapError::UnknownMode {
            yaml: self.path(),
            line: self.line("mode"),
            mode: s.to_string(),
        })
    }
}

/// A typical value of a key, for messages.
fn example(key: &str) -> &'static str {
    match key {
        "image" => "map.pgm",
        "resolution" => "0.05",
        "origin" => "[0.0, 0.0, 0.0]",
        "negate" => "0",
        "occupied_thresh" => "0.65",
        "free_thresh" => "0.196",
        _ => "…",
    }
}

/// A YAML value in words, for messages.
fn describe(v: &Value) -> String {
    match v {
        Value::Null => "nothing".into(),
        Value::Sequence(_) => format!("the list {}", clip(&inline(v))),
        Value::Mapping(_) => format!("the mapping {}", clip(&inline(v))),
        Value::String(s) => format!("the string {:?}", clip(s)),
        _ => format!("`{}`", clip(&inline(v))),
    }
}

/// At most 60 characters of `s`: a file that is not a map (a whole text read as one
/// string) is named, not echoed.
fn clip(s: &str) -> String {
    const MAX: usize = 60;
    match s.char_indices().nth(MAX) {
        None => s.to_string(),
        Some((end, _)) => format!("{}… ({} characters)", &s[..end], s.chars().count()),
    }
}

/// A YAML value written inline, as in flow style.
fn inline(v: &Value) -> String {
    match v {
        Value::Null => "null".into(),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => n.to_string(),
        Value::String(s) => format!("{s:?}"),
        Value::Sequence(s) => format!("[{}]", s.iter().map(inline).collect::<Vec<_>>().join(", ")),
        Value::Mapping(m) => {
            let kv: Vec<String> = m
                .iter()
                .map(|(k, v)| format!("{}: {}", inline(k), inline(v)))
                .collect();
            format!("{{{}}}", kv.join(", "))
        }
        Value::Tagged(t) => format!("{} {}", t.tag, inline(&t.value)),
    }
}

impl Reading {
    /// Cell values of an image, flipped so that row 0 is the bottom row.
    fn cells(&self, image: &Pnm) -> Vec<i8> {
        let (w, ch) = (image.width as usize, image.channels as usize);
        let mut data = Vec::with_capacity(image.samples.len() / ch);
        for row in image.samples.chunks_exact(w * ch).rev() {
            data.extend(row.chunks_exact(ch).map(|px| self.cell(px, image.maxval)));
        }
        data
    }

    /// The value of one pixel, as map_server computes it: the shade is the mean of the
    /// channels; p = (maxval − shade)/maxval, or shade/maxval when negated.
    fn cell(&self, pixel: &[u16], maxval: u16) -> i8 {
        let max = maxval as f64;
        let shade = pixel.iter().map(|&s| s as u32).sum::<u32>() as f64 / pixel.len() as f64;
        if self.mode == MapMode::Raw {
            // nav2 map_io: the 8-bit value itself when a valid occupancy, else unknown.
            let v = (shade * 255.0 / max).round();
            return if (0.0..=100.0).contains(&v) {
                v as i8
            } else {
                UNKNOWN
            };
        }
        let p = if self.negate {
            shade / max
        } else {
            (max - shade) / max
        };
        if p > self.occupied_thresh {
            OCCUPIED
        } else if p < self.free_thresh {
            FREE
        } else if self.mode == MapMode::Trinary {
            UNKNOWN
        } else {
            let ratio = (p - self.free_thresh) / (self.occupied_thresh - self.free_thresh);
            (100.0 * ratio).round_ties_even() as i8
        }
    }
}

// ---------------------------------------------------------------------------------
// PGM / PPM images

/// A decoded PGM/PPM image: samples top row first, `channels` per pixel.
struct Pnm {
    width: u32,
    height: u32,
    channels: u8,
    maxval: u16,
    samples: Vec<u16>,
}

/// An image fault, before the file name is attached.
#[derive(Debug)]
enum PnmError {
    Unsupported(&'static str),
    BadMagic(String),
    Malformed(String),
    Truncated {
        expected: u64,
        found: u64,
        unit: &'static str,
    },
    SizeMismatch {
        width: u32,
        height: u32,
        expected: u64,
        found: u64,
        unit: &'static str,
    },
}

const BYTES: &str = "bytes of pixels";
const VALUES: &str = "pixel values";

impl PnmError {
    fn at(self, image: &Path) -> MapError {
        let image = image.to_path_buf();
        match self {
            Self::Unsupported(format) => MapError::UnsupportedImage { image, format },
            Self::BadMagic(found) => MapError::BadMagic { image, found },
            Self::Malformed(message) => MapError::MalformedImage { image, message },
            Self::Truncated {
                expected,
                found,
                unit,
            } => MapError::Truncated {
                image,
                expected,
                found,
                unit,
            },
            Self::SizeMismatch {
                width,
                height,
                expected,
                found,
                unit,
            } => MapError::SizeMismatch {
                image,
                width,
                height,
                expected,
                found,
                unit,
            },
        }
    }
}

impl Pnm {
    fn parse(bytes: &[u8]) -> Result<Self, PnmError> {
        let (channels, binary) = match bytes.get(..2) {
            Some(b"P5") => (1u8, true),
            Some(b"P2") => (1, false),
            Some(b"P6") => (3, true),
            Some(b"P3") => (3, false),
            _ => return Err(identify(bytes)),
        };
        let mut cur = Cursor { bytes, pos: 2 };
        let width = cur.header_number("width")?;
        let height = cur.header_number("height")?;
        let maxval = cur.header_number("maxval")?;
        if width == 0 || height == 0 {
            return Err(PnmError::Malformed(format!(
                "size {width}×{height} has no pixels"
            )));
        }
        let maxval = u16::try_from(maxval)
            .ok()
            .filter(|&m| m > 0)
            .ok_or_else(|| PnmError::Malformed(format!("maxval {maxval} is outside 1..=65535")))?;
        let count = (width as u64)
            .checked_mul(height as u64)
            .and_then(|n| n.checked_mul(channels as u64))
            .filter(|&n| n <= isize::MAX as u64 / 2)
            .ok_or_else(|| PnmError::Malformed(format!("size {width}×{height} is too large")))?;
        let size = (width, height);
        let samples = if binary {
            cur.binary_samples(size, count, maxval, width as u64 * channels as u64)?
        } else {
            cur.ascii_samples(size, count, maxval)?
        };
        Ok(Self {
            width,
            height,
            channels,
            maxval,
            samples,
        })
    }
}

/// Why a file that is not PGM/PPM was refused.
fn identify(bytes: &[u8]) -> PnmError {
    const FORMATS: [(&[u8], &str); 9] = [
        (b"\x89PNG", "PNG"),
        (b"\xff\xd8", "JPEG"),
        (b"BM", "BMP"),
        (b"GIF8", "GIF"),
        (b"II*\0", "TIFF"),
        (b"MM\0*", "TIFF"),
        (b"P1", "PBM bitmap (P1)"),
        (b"P4", "PBM bitmap (P4)"),
        (b"P7", "PAM (P7)"),
    ];
    if let Some((_, name)) = FORMATS.iter().find(|(magic, _)| bytes.starts_with(magic)) {
        return PnmError::Unsupported(name);
    }
    if bytes.is_empty() {
        return PnmError::BadMagic("nothing (the file is empty)".into());
    }
    let head = &bytes[..bytes.len().min(8)];
    PnmError::BadMagic(format!("\"{}\"", head.escape_ascii()))
}

/// A read position in a PGM/PPM file.
struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl Cursor<'_> {
    fn peek(&self) -> Option<u8> {
        self.bytes.get(self.pos).copied()
    }

    /// Skips whitespace and `#` comments (to the end of their line).
    fn skip_blanks(&mut self) {
        while let Some(b) = self.peek() {
            if b == b'#' {
                while self.peek().is_some_and(|b| b != b'\n' && b != b'\r') {
                    self.pos += 1;
                }
            } else if b.is_ascii_whitespace() {
                self.pos += 1;
            } else {
                break;
            }
        }
    }

    /// A decimal number at the cursor (saturating at u32::MAX), if one is there.
    fn digits(&mut self) -> Option<u32> {
        let start = self.pos;
        let mut n = 0u32;
        while let Some(d) = self.peek().filter(u8::is_ascii_digit) {
            n = n.saturating_mul(10).saturating_add((d - b'0') as u32);
            self.pos += 1;
        }
        (self.pos > start).then_some(n)
    }

    /// What is at the cursor, for messages.
    fn here(&self) -> String {
        match self.bytes.get(self.pos..) {
            Some(rest) if !rest.is_empty() => {
                format!("\"{}\"", rest[..rest.len().min(8)].escape_ascii())
            }
            _ => "the end of the file".into(),
        }
    }

    fn header_number(&mut self, what: &str) -> Result<u32, PnmError> {
        self.skip_blanks();
        let n = self.digits().ok_or_else(|| {
            PnmError::Malformed(format!(
                "expected the {what} (a decimal number) in the header, found {}",
                self.here()
            ))
        })?;
        match self.peek() {
            None | Some(b'#') => Ok(n),
            Some(b) if b.is_ascii_whitespace() => Ok(n),
            Some(_) => Err(PnmError::Malformed(format!(
                "the {what} {n} is followed by {}",
                self.here()
            ))),
        }
    }

    /// The raster of a binary file: one whitespace byte after maxval, then 1 byte per
    /// sample (maxval < 256) or 2 bytes big-endian. A little trailing whitespace (less
    /// than one row, as some writers add a newline) is allowed.
    fn binary_samples(
        &mut self,
        size: (u32, u32),
        count: u64,
        maxval: u16,
        row: u64,
    ) -> Result<Vec<u16>, PnmError> {
        let wide = maxval > 255;
        let need = count * if wide { 2 } else { 1 };
        match self.peek() {
            Some(b'#') => {
                return Err(PnmError::Malformed(
                    "a comment follows the maxval; the raster must start after one whitespace byte"
                        .into(),
                ))
            }
            Some(_) => self.pos += 1,
            None => {}
        }
        let mut rest = &self.bytes[self.pos..];
        // Windows line ending after maxval: skip its '\n' when it is one byte too many.
        if self.bytes[self.pos - 1] == b'\r' && rest.len() as u64 == need + 1 && rest[0] == b'\n' {
            rest = &rest[1..];
        }
        let found = rest.len() as u64;
        if found < need {
            return Err(PnmError::Truncated {
                expected: need,
                found,
                unit: BYTES,
            });
        }
        let (raster, extra) = rest.split_at(need as usize);
        let row_bytes = row * if wide { 2 } else { 1 };
        if !(extra.iter().all(u8::is_ascii_whitespace) && (extra.len() as u64) < row_bytes) {
            let (width, height) = size;
            return Err(PnmError::SizeMismatch {
                width,
                height,
                expected: need,
                found,
                unit: BYTES,
            });
        }
        let samples: Vec<u16> = if wide {
            raster
                .chunks_exact(2)
                .map(|b| u16::from_be_bytes([b[0], b[1]]))
                .collect()
        } else {
            raster.iter().map(|&b| b as u16).collect()
        };
        check_samples(&samples, maxval)?;
        Ok(samples)
    }

    /// The raster of an ASCII file: decimal samples separated by whitespace (comments
    /// are skipped too).
    fn ascii_samples(
        &mut self,
        size: (u32, u32),
        count: u64,
        maxval: u16,
    ) -> Result<Vec<u16>, PnmError> {
        let left = self.bytes.len() - self.pos;
        let mut samples = Vec::with_capacity((count as usize).min(left / 2 + 1));
        while (samples.len() as u64) < count {
            self.skip_blanks();
            if self.peek().is_none() {
                return Err(PnmError::Truncated {
                    expected: count,
                    found: samples.len() as u64,
                    unit: VALUES,
                });
            }
            let v = self.sample()?;
            if v > maxval as u32 {
                return Err(PnmError::Malformed(format!(
                    "pixel value {v} exceeds maxval {maxval}"
                )));
            }
            samples.push(v as u16);
        }
        let mut extra = 0u64;
        loop {
            self.skip_blanks();
            if self.peek().is_none() {
                break;
            }
            self.sample()?;
            extra += 1;
        }
        if extra > 0 {
            let (width, height) = size;
            return Err(PnmError::SizeMismatch {
                width,
                height,
                expected: count,
                found: count + extra,
                unit: VALUES,
            });
        }
        Ok(samples)
    }

    /// One ASCII sample, ending at whitespace, a comment or the end.
    fn sample(&mut self) -> Result<u32, PnmError> {
        let v = self.digits();
        match (v, self.peek()) {
            (Some(v), None) => Ok(v),
            (Some(v), Some(b)) if b.is_ascii_whitespace() || b == b'#' => Ok(v),
            _ => Err(PnmError::Malformed(format!(
                "expected a pixel value (a decimal number), found {}",
                self.here()
            ))),
        }
    }
}

fn check_samples(samples: &[u16], maxval: u16) -> Result<(), PnmError> {
    match samples.iter().find(|&&s| s > maxval) {
        Some(s) => Err(PnmError::Malformed(format!(
            "pixel value {s} exceeds maxval {maxval}"
        ))),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    // ---- fixtures ---------------------------------------------------------------

    /// A scratch folder, removed when dropped.
    struct TempDir(PathBuf);

    impl TempDir {
        fn new(name: &str) -> Self {
            let p = std::env::temp_dir().join(format!("radhar-map-{}-{name}", std::process::id()));
            let _ = fs::remove_dir_all(&p);
            fs::create_dir_all(&p).unwrap();
            Self(p)
        }

        fn write(&self, file: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
            let p = self.0.join(file);
            fs::write(&p, bytes).unwrap();
            p
        }
    }

    impl Drop for TempDir {
        fn drop(&mut self) {
            let _ = fs::remove_dir_all(&self.0);
        }
    }

    /// A map YAML naming `image`, with keys overridden (an empty value drops the key).
    fn yaml(image: &str, overrides: &[(&str, &str)]) -> String {
        let mut keys = vec![
            ("image", image),
            ("resolution", "0.1"),
            ("origin", "[0.0, 0.0, 0.0]"),
            ("negate", "0"),
            ("occupied_thresh", "0.65"),
            ("free_thresh", "0.196"),
        ];
        for &(k, v) in overrides {
            match keys.iter_mut().find(|(key, _)| *key == k) {
                Some(slot) => slot.1 = v,
                None => keys.push((k, v)),
            }
        }
        keys.iter()
            .filter(|(_, v)| !v.is_empty())
            .map(|(k, v)| format!("{k}: {v}\n"))
            .collect()
    }

    /// Writes an image and its YAML into a fresh folder and loads the map.
    fn load_with(
        name: &str,
        image: &[u8],
        overrides: &[(&str, &str)],
    ) -> Result<OccupancyMap, MapError> {
        let dir = TempDir::new(name);
        dir.write("map.pgm", image);
        OccupancyMap::load(&dir.write("map.yaml", yaml("map.pgm", overrides)))
    }

    fn p5(width: u32, height: u32, pixels: &[u8]) -> Vec<u8> {
        let mut b = format!("P5\n{width} {height}\n255\n").into_bytes();
        b.extend_from_slice(pixels);
        b
    }

    /// All values, top row first as in the image, for comparing with pixel lists.
    fn image_order(map: &OccupancyMap) -> Vec<i8> {
        let w = map.width() as usize;
        map.data().chunks(w).rev().flatten().copied().collect()
    }

    fn message(r: Result<OccupancyMap, MapError>) -> (MapError, String) {
        let e = r.expect_err("the map should be refused");
        let m = e.to_string();
        (e, m)
    }

    // ---- the shared real-world maps ----------------------------------------------

    fn data_dir() -> PathBuf {
        let dir = std::env::var_os("RADHAR_DATA")
            .map(PathBuf::from)
            .unwrap_or_else(|| {
                PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
            });
        assert!(
            dir.join("maps").is_dir(),
            "test data folder {} (with maps/ inside) is missing: set RADHAR_DATA to the shared data folder",
            dir.display()
        );
        dir
    }

    fn real_map(rel: &str) -> OccupancyMap {
        let path = data_dir().join("maps").join(rel);
        OccupancyMap::load(&path).unwrap_or_else(|e| panic!("{e}"))
    }

    fn yamls(dir: &Path, out: &mut Vec<PathBuf>) {
        for entry in fs::read_dir(dir).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                yamls(&p, out);
            } else if p.extension().is_some_and(|e| e == "yaml") {
                out.push(p);
            }
        }
    }

    #[test]
    fn every_shared_map_loads() {
        let mut files = Vec::new();
        yamls(&data_dir().join("maps"), &mut files);
        assert!(files.len() >= 11, "found only {} map YAMLs", files.len());
        for f in &files {
            let map = OccupancyMap::load(f).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(
                map.data().len(),
                map.width() as usize * map.height() as usize
            );
            let occ = map.occupied_fraction();
            assert!(
                occ > 0.0 && occ < 1.0,
                "{}: occupied fraction {occ}",
                f.display()
            );
            let sum = occ + map.free_fraction() + map.unknown_fraction();
            assert!(
                (sum - 1.0).abs() < 1e-12,
                "{}: trinary fractions sum to {sum}",
                f.display()
            );
            assert!(map
                .data()
                .iter()
                .all(|v| [FREE, OCCUPIED, UNKNOWN].contains(v)));
            assert_eq!(map.source(), f.as_path());
        }
    }

    #[test]
    fn shared_maps_match_the_readme() {
        let tb3 = real_map("nav2/tb3_sandbox.yaml");
        assert_eq!(
            (tb3.width(), tb3.height(), tb3.resolution()),
            (384, 384, 0.05)
        );
        assert_eq!(tb3.origin(), Pose2::new(-10.0, -10.0, 0.0));
        let depot = real_map("nav2/depot.yaml");
        assert_eq!(
            (depot.width(), depot.height(), depot.mode()),
            (604, 307, MapMode::Trinary)
        );
        let wh = real_map("nav2/warehouse.yaml");
        assert_eq!(
            (wh.width(), wh.height(), wh.resolution()),
            (1006, 1674, 0.03)
        );
        // Pixel counts of warehouse.pgm: 0 ×30951, 205 ×230801, 254 ×1318485, 255 ×103807;
        // with free_thresh 0.1 both 254 and 255 are free, 205 unknown.
        let count = |v: i8| wh.data().iter().filter(|&&x| x == v).count();
        assert_eq!(
            (count(OCCUPIED), count(UNKNOWN), count(FREE)),
            (30951, 230801, 1318485 + 103807)
        );
        // mrpb maps carry one trailing newline after the raster.
        let maze = real_map("mrpb/maze/map.yaml");
        assert_eq!((maze.width(), maze.height()), (600, 600));
        assert_eq!(
            maze.data().iter().filter(|&&x| x == OCCUPIED).count(),
            16170
        );
    }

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

    // ---- hand-made images ---------------------------------------------------------

    #[test]
    fn p2_with_comments_is_read_and_flipped() {
        let img = "P2\n# made by hand\n3 # width\n# height next\n2\n255 # maxval\n0 254 205\n# a comment in the raster\n254 254 0\n";
        let map = load_with("p2", img.as_bytes(), &[]).unwrap();
        assert_eq!((map.width(), map.height()), (3, 2));
        assert_eq!(
            image_order(&map),
            [OCCUPIED, FREE, UNKNOWN, FREE, FREE, OCCUPIED]
        );
        // Row 0 is the bottom row of the image.
        assert_eq!(map.value(2, 0), OCCUPIED);
        assert_eq!(map.value(0, 1), OCCUPIED);
        assert_eq!(map.value(3, 0), UNKNOWN);
        assert!(map.is_occupied(0, 1) && !map.is_occupied(1, 1));
        assert!((map.occupied_fraction() - 2.0 / 6.0).abs() < 1e-12);
        assert!((map.unknown_fraction() - 1.0 / 6.0).abs() < 1e-12);
    }

    #[test]
    fn negate_inverts_the_shades() {
        let img = p5(3, 1, &[0, 254, 205]);
        let plain = load_with("neg0", &img, &[]).unwrap();
        assert_eq!(plain.data(), [OCCUPIED, FREE, UNKNOWN]);
        for negate in ["1", "true", "yes"] {
            let map = load_with(&format!("neg-{negate}"), &img, &[("negate", negate)]).unwrap();
            // p = v/255: 0 → 0 free, 254 → 0.996 occupied, 205 → 0.80 occupied.
            assert_eq!(map.data(), [FREE, OCCUPIED, OCCUPIED], "negate: {negate}");
        }
    }

    #[test]
    fn p6_and_p3_named_pgm_are_read_as_grey() {
        let px: [[u8; 3]; 5] = [
            [255, 255, 255],
            [0, 0, 0],
            [205, 205, 205],
            [255, 0, 0],
            [0, 255, 255],
        ];
        let mut p6 = b"P6\n5 1\n255\n".to_vec();
        p6.extend(px.iter().flatten());
        // Means 255, 0, 205, 85 (p 0.667 > 0.65), 170 (p 0.333).
        let want = [FREE, OCCUPIED, UNKNOWN, OCCUPIED, UNKNOWN];
        assert_eq!(load_with("p6", &p6, &[]).unwrap().data(), want);
        let p3 = format!(
            "P3 5 1 255\n{}\n",
            px.iter()
                .flatten()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(" ")
        );
        assert_eq!(load_with("p3", p3.as_bytes(), &[]).unwrap().data(), want);
    }

    #[test]
    fn sixteen_bit_p5_is_big_endian() {
        let mut img = b"P5\n4 1\n65535\n".to_vec();
        for v in [0u16, 65535, 205 * 257, 65279] {
            img.extend(v.to_be_bytes());
        }
        let map = load_with("p5-16", &img, &[]).unwrap();
        assert_eq!(map.data(), [OCCUPIED, FREE, UNKNOWN, FREE]);
        // A small maxval scales too: 3 of 15 is p = 0.8.
        assert_eq!(
            load_with("p5-15", b"P5 2 1 15\n\x03\x0f", &[])
                .unwrap()
                .data(),
            [OCCUPIED, FREE]
        );
    }

    #[test]
    fn scale_and_raw_modes() {
        let img = p5(5, 1, &[0, 255, 128, 200, 230]);
        let th = [("occupied_thresh", "0.8"), ("free_thresh", "0.2")];
        let scale = load_with("scale", &img, &[th[0], th[1], ("mode", "scale")]).unwrap();
        // p = 127/255 → 100·(0.498 − 0.2)/0.6 = 49.7; 55/255 → 2.6; 25/255 < 0.2 free.
        assert_eq!(scale.data(), [OCCUPIED, FREE, 50, 3, FREE]);
        assert_eq!(scale.mode(), MapMode::Scale);
        assert_eq!(scale.free_fraction(), 0.4);
        let trinary = load_with("trinary", &img, &[th[0], th[1]]).unwrap();
        assert_eq!(trinary.data(), [OCCUPIED, FREE, UNKNOWN, UNKNOWN, FREE]);
        let raw = load_with(
            "raw",
            &p5(5, 1, &[0, 50, 100, 101, 255]),
            &[("mode", "raw")],
        )
        .unwrap();
        assert_eq!(raw.data(), [0, 50, 100, UNKNOWN, UNKNOWN]);
        assert!(raw.is_occupied(2, 0) && !raw.is_occupied(1, 0));
    }

    #[test]
    fn absolute_image_paths_and_yaw() {
        let dir = TempDir::new("abs");
        let img = dir.write("img.pgm", p5(2, 2, &[0, 254, 254, 254]));
        let other = TempDir::new("abs-yaml");
        let yaml_path = other.write(
            "m.yaml",
            yaml(
                img.to_str().unwrap(),
                &[
                    ("origin", "[1, 2, 1.5707963267948966]"),
                    ("negate", "false"),
                ],
            ),
        );
        let map = OccupancyMap::load(&yaml_path).unwrap();
        assert_eq!(map.origin(), Pose2::new(1.0, 2.0, PI / 2.0));
        // Map x points along world y, map y along world −x: cell (0, 1), the image's
        // top-left pixel, covers world x ∈ [0.8, 0.9], y ∈ [2.0, 2.1].
        assert_eq!(map.world_to_cell(0.85, 2.05), Some((0, 1)));
        assert_eq!(map.world_to_cell(0.95, 2.05), Some((0, 0)));
        assert_eq!(map.world_to_cell(1.05, 2.05), None);
        assert!(map.is_occupied(0, 1));
        let [x, y] = map.cell_centre(0, 1);
        assert!((x - 0.85).abs() < 1e-12 && (y - 2.05).abs() < 1e-12);
    }

    // ---- refusals ------------------------------------------------------------------

    #[test]
    fn bad_keys_are_refused_with_their_line() {
        let img = p5(1, 1, &[0]);
        let cases: &[(&[(&str, &str)], &str)] = &[
            (
                &[("occupied_thresh", "1.5")],
                ":5: occupied_thresh 1.5 is outside [0, 1]",
            ),
            (
                &[("free_thresh", "-0.1")],
                "free_thresh -0.1 is outside [0, 1]",
            ),
            (
                &[("free_thresh", "0.7")],
                "free_thresh 0.7 must be below occupied_thresh 0.65",
            ),
            (
                &[("resolution", "0")],
                ":2: resolution 0 m/pixel is not positive",
            ),
            (&[("resolution", "-0.05")], "resolution -0.05 m/pixel"),
            (&[("resolution", ".inf")], "resolution inf m/pixel"),
            (
                &[("resolution", "\"abc\"")],
                ":2: `resolution` should be a number, found the string \"abc\"",
            ),
            (
                &[("resolution", "")],
                "missing key `resolution`; add e.g. `resolution: 0.05`",
            ),
            (&[("negate", "")], "missing key `negate`"),
            (
                &[("negate", "maybe")],
                ":4: `negate` should be 0, 1, true or false",
            ),
            (
                &[("mode", "Scale")],
                ":7: unknown mode \"Scale\"; give trinary",
            ),
            (&[("mode", "[1]")], "`mode` should be trinary, scale or raw"),
            (
                &[("origin", "[1.0, 2.0]")],
                ":3: origin should be 3 finite numbers",
            ),
            (
                &[("origin", "[1.0, .nan, 0]")],
                "origin should be 3 finite numbers",
            ),
            (
                &[("origin", "[1.0, x, 0]")],
                "found the list [1.0, \"x\", 0]",
            ),
            (&[("image", "")], "missing key `image`"),
            (&[("image", "42")], "`image` should be a file name"),
        ];
        for (i, (overrides, want)) in cases.iter().enumerate() {
            let (_, m) = message(load_with(&format!("key{i}"), &img, overrides));
            assert!(m.contains(want), "{overrides:?}: {m:?} lacks {want:?}");
            assert!(m.contains("map.yaml"), "{m:?} does not name the file");
        }
    }

    #[test]
    fn malformed_yaml_names_the_line() {
        let dir = TempDir::new("malformed");
        let cases = [
            (
                "image: map.pgm\nresolution: 0.05\norigin: [0, 0, 0\nnegate: 0\n",
                ":4:",
            ),
            ("image: map.pgm\n  resolution: 0.05\n", ":2:"),
            ("image: a\nimage: b\n", "duplicate"),
            ("- 1\n- 2\n", "not a mapping"),
            ("", "the document is empty"),
            ("# only a comment\n", "the document is empty"),
        ];
        for (i, (text, want)) in cases.iter().enumerate() {
            let f = dir.write(&format!("m{i}.yaml"), text);
            let (e, m) = message(OccupancyMap::load(&f));
            assert!(matches!(e, MapError::YamlMalformed { .. }), "{m}");
            assert!(
                m.contains(want) && m.contains(&format!("m{i}.yaml")),
                "{m:?} lacks {want:?}"
            );
        }
        let (e, m) = message(OccupancyMap::load(&dir.0.join("absent.yaml")));
        assert!(
            matches!(e, MapError::YamlUnreadable { .. }) && m.contains("absent.yaml"),
            "{m}"
        );
    }

    #[test]
    fn missing_image_names_the_resolved_path() {
        let dir = TempDir::new("missing");
        let f = dir.write("map.yaml", yaml("sub/none.pgm", &[]));
        let (e, m) = message(OccupancyMap::load(&f));
        assert!(matches!(e, MapError::MissingImage { .. }), "{m}");
        assert!(
            m.contains(&dir.0.join("sub/none.pgm").display().to_string()),
            "{m}"
        );
    }

    #[test]
    fn bad_images_are_refused() {
        let cases: &[(&[u8], &str)] = &[
            (
                b"P5\n4 4\n255\n0123456789",
                "truncated image: expected 16 bytes of pixels, found 10",
            ),
            (
                b"P5\n4 4\n65535\n0123456789",
                "expected 32 bytes of pixels, found 10",
            ),
            (
                b"P5\n3 2\n255\n\0\0\0\0\0\0\0\0",
                "header says 3×2 pixels, which need 6 bytes of pixels, but the file holds 8",
            ),
            (b"P2\n2 2\n255\n0 0 0\n", "expected 4 pixel values, found 3"),
            (
                b"P2\n2 1\n255\n0 0 0\n",
                "header says 2×1 pixels, which need 2 pixel values, but the file holds 3",
            ),
            (
                b"P2\n2 1\n255\n0 300\n",
                "pixel value 300 exceeds maxval 255",
            ),
            (b"P2\n2 1\n255\n0 x\n", "expected a pixel value"),
            (b"P5\n2 1\n15\n\x00\x10", "pixel value 16 exceeds maxval 15"),
            (b"P5\n0 1\n255\n", "size 0×1 has no pixels"),
            (b"P5\n1 1\n0\n\0", "maxval 0 is outside"),
            (b"P5\n1 1\n70000\n\0", "maxval 70000 is outside"),
            (b"P5\n1x 1\n255\n\0", "the width 1 is followed by"),
            (
                b"P5\n1\n",
                "expected the height (a decimal number) in the header, found the end of the file",
            ),
            (
                b"P5\n4294967295 4294967295\n255\n\0",
                "size 4294967295×4294967295 is too large",
            ),
            (
                b"P5\n70000 70000\n255\n\0",
                "expected 4900000000 bytes of pixels, found 1",
            ),
            (b"\x89PNG\r\n\x1a\n", "PNG images are not supported"),
            (b"P4\n1 1\n\0", "PBM bitmap (P4) images are not supported"),
            (
                b"hello world",
                "not a PGM/PPM image: starts with \"hello wo\"",
            ),
            (b"", "the file is empty"),
        ];
        for (i, (img, want)) in cases.iter().enumerate() {
            let (_, m) = message(load_with(&format!("img{i}"), img, &[]));
            assert!(
                m.contains(want),
                "{:?}: {m:?} lacks {want:?}",
                img.escape_ascii().to_string()
            );
            assert!(m.contains("map.pgm"), "{m:?} does not name the image");
        }
    }

    #[test]
    fn trailing_newline_and_crlf_are_tolerated() {
        let mut img = p5(2, 1, &[0, 254]);
        img.push(b'\n');
        assert_eq!(
            load_with("trail", &img, &[]).unwrap().data(),
            [OCCUPIED, FREE]
        );
        assert_eq!(
            load_with("crlf", b"P5\r\n2 1\r\n255\r\n\x00\xfe", &[])
                .unwrap()
                .data(),
            [OCCUPIED, FREE]
        );
    }

    /// Deterministic pseudo-random numbers (SplitMix64).
    struct Rng(u64);

    impl Rng {
        fn from_env() -> Self {
            let seed = std::env::var("RADHAR_TEST_SEED")
                .ok()
                .and_then(|s| s.parse().ok())
                .unwrap_or(7);
            Self(seed)
        }

        fn next(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        }

        /// Uniform in [lo, hi).
        fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    fn cases() -> usize {
        std::env::var("RADHAR_TEST_CASES")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(200)
    }

    #[test]
    fn garbage_never_panics() {
        let dir = TempDir::new("garbage");
        let mut p6 = b"P6\n# c\n2 2\n255\n".to_vec();
        p6.extend([7u8; 12]);
        let images: Vec<Vec<u8>> = vec![
            p5(3, 2, &[0, 254, 205, 1, 2, 3]),
            b"P2\n# c\n3 2\n255\n0 254 205\n# c\n1 2 3\n".to_vec(),
            b"P5\n2 1\n65535\n\x01\x02\x03\x04".to_vec(),
            p6,
            b"P3 1 1 255 1 2 3".to_vec(),
        ];
        let y = dir.write("map.yaml", yaml("map.pgm", &[]));
        let mut rng = Rng::from_env();
        for img in &images {
            for cut in 0..=img.len() {
                dir.write("map.pgm", &img[..cut]);
                let _ = OccupancyMap::load(&y);
            }
            for _ in 0..cases() {
                let mut bad = img.clone();
                let k = rng.next() as usize % bad.len();
                bad[k] = rng.next() as u8;
                dir.write("map.pgm", &bad);
                let _ = OccupancyMap::load(&y);
            }
        }
        let text = yaml("map.pgm", &[("mode", "scale")]);
        for cut in 0..=text.len() {
            let _ = OccupancyMap::load(&dir.write("cut.yaml", &text.as_bytes()[..cut]));
        }
        for _ in 0..cases() {
            let mut bad = text.clone().into_bytes();
            let k = rng.next() as usize % bad.len();
            let junk = b" :[]{}-#'\"\n\t0.x!&*|>";
            bad[k] = junk[rng.next() as usize % junk.len()];
            let _ = OccupancyMap::load(&dir.write("bad.yaml", &bad));
            let noise: Vec<u8> = (0..rng.next() % 64).map(|_| rng.next() as u8).collect();
            let _ = OccupancyMap::load(&dir.write("noise.yaml", &noise));
        }
    }

    // ---- cutting local grids ---------------------------------------------------------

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

    #[test]
    fn in_memory_maps_are_checked() {
        let bad = |r: Result<OccupancyMap, MapError>| r.unwrap_err().to_string();
        assert!(bad(OccupancyMap::from_values(
            0.0,
            Pose2::default(),
            1,
            1,
            vec![0]
        ))
        .contains("resolution 0"));
        assert!(bad(OccupancyMap::from_values(
            0.1,
            Pose2::default(),
            2,
            2,
            vec![0]
        ))
        .contains("1 values for 2×2"));
        assert!(bad(OccupancyMap::from_values(
            0.1,
            Pose2::default(),
            0,
            0,
            vec![]
        ))
        .contains("0 values"));
        let nan = Pose2::new(0.0, f64::NAN, 0.0);
        assert!(bad(OccupancyMap::from_values(0.1, nan, 1, 1, vec![0])).contains("origin"));
    }
}
