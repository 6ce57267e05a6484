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
//!
//! The reader is split by job: [`MapError`] (`error.rs`), the map YAML (`yaml.rs`), the
//! PGM/PPM images (`image.rs`) and the cut of a local grid from the map (`cut.rs`).

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use crate::geometry::{Point, Pose2};

mod cut;
mod error;
#[cfg(test)]
mod fixtures;
mod image;
mod yaml;

pub use error::MapError;

use image::Pnm;
use yaml::MapYaml;

/// Cell value of a free cell (ROS `OccupancyGrid`).
pub const FREE: i8 = 0;
/// Cell value of an occupied cell (ROS `OccupancyGrid`); values ≥ this count as occupied.
pub const OCCUPIED: i8 = 100;
/// Cell value of an unknown cell (ROS `OccupancyGrid`); negative values count as unknown.
pub const UNKNOWN: i8 = -1;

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
}

#[cfg(test)]
mod tests {
    use super::fixtures::*;
    use super::*;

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
