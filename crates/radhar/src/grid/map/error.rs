//! Errors of reading a map: one enum, every message naming the file and what to fix.

use std::io;
use std::path::PathBuf;

use super::IN_MEMORY;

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
