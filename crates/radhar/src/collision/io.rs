//! Table files: a versioned header with the build parameters, the arrays, a checksum;
//! and a cache directory that rebuilds a table whose file is missing or spoiled.
//!
//! Layout (little-endian): magic `RADHARCT`, format version `u32`, header length
//! `u32`, header JSON, then per footprint the arrays `zero_cells` (u32), `offsets`
//! (u32), `data` (u8), dwell `lo`, `scale` (f32), `moving`, `zero` (u16), each
//! preceded by its element count (`u64`), and last a CRC-32 of everything before it.

use std::io::Write;
use std::path::{Path, PathBuf};

use super::{BuildError, CollisionTable, Dwell, Layer, ABSENT, DWELL_BINS, MAX_STEPS, PAD, WINDOW};
use crate::geometry::{Footprint, Point, Polygon};
use crate::grid::GridSpec;
use crate::paths::PathSet;

const MAGIC: &[u8; 8] = b"RADHARCT";
/// Version of the file layout; bump it whenever the layout or the build changes.
pub const FORMAT_VERSION: u32 = 3;

/// Errors of reading, writing and caching table files; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum TableIoError {
    /// The file cannot be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Not a table file, another version, truncated or corrupt; delete it or rebuild.
    #[error("{path}: {why}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// A sound table built for other parameters than those asked for.
    #[error("{path}: built for other {what}; rebuild it for these parameters")]
    Mismatch {
        /// The file.
        path: PathBuf,
        /// What differs: paths, footprints or grid.
        what: &'static str,
    },
    /// Rebuilding failed.
    #[error(transparent)]
    Build(#[from] BuildError),
}

/// How [`CollisionTable::cached`] got its table.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CacheStatus {
    /// Loaded from a sound cache file.
    Loaded,
    /// Built, as no cache file was there.
    Built,
    /// Built again, as the cache file was refused for this reason.
    Rebuilt(String),
}

#[derive(serde::Serialize, serde::Deserialize, PartialEq)]
struct Header {
    crate_version: String,
    spec: GridSpec,
    paths: Vec<[f64; 3]>,
    footprints: Vec<Vec<Vec<Point>>>,
    order: Vec<u16>,
    dt: Vec<f32>,
    steps: Vec<i16>,
}

fn params_of(paths: &PathSet, footprints: &[Footprint]) -> (Vec<[f64; 3]>, Vec<Vec<Vec<Point>>>) {
    (
        paths
            .paths()
            .iter()
            .map(|p| [p.v, p.omega, p.horizon])
            .collect(),
        footprints
            .iter()
            .map(|f| f.polygons().iter().map(|p| p.vertices().to_vec()).collect())
            .collect(),
    )
}

impl CollisionTable {
    /// Writes the table to `path`, atomically (a temporary file renamed into place).
    pub fn save(&self, path: &Path) -> Result<(), TableIoError> {
        let io = |source| TableIoError::Io {
            path: path.to_path_buf(),
            source,
        };
        let (paths, footprints) = params_of(&self.paths, &self.footprints);
        let header = Header {
            crate_version: env!("CARGO_PKG_VERSION").to_string(),
            spec: self.spec,
            paths,
            footprints,
            order: self.order.clone(),
            dt: self.dt.clone(),
            steps: self.steps.clone(),
        };
        let json = serde_json::to_vec(&header).expect("a header always serialises");
        let mut buf = Vec::with_capacity(self.bytes() + json.len() + 64);
        buf.extend_from_slice(MAGIC);
        buf.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        buf.extend_from_slice(&(json.len() as u32).to_le_bytes());
        buf.extend_from_slice(&json);
        for l in &self.layers {
            put_u32(&mut buf, &l.zero_cells);
            put_u32(&mut buf, &l.offsets);
            let data = &l.data[..l.data.len() - PAD];
            put(&mut buf, data, data.len());
            put_u32(
                &mut buf,
                &l.dwell.lo.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            );
            put_u32(
                &mut buf,
                &l.dwell
                    .scale
                    .iter()
                    .map(|x| x.to_bits())
                    .collect::<Vec<_>>(),
            );
            put_u16(&mut buf, &l.dwell.moving);
            put_u16(&mut buf, &l.dwell.zero);
            put_u16(
                &mut buf,
                &l.visible.iter().map(|&v| v as u16).collect::<Vec<_>>(),
            );
        }
        let crc = crc32fast::hash(&buf);
        buf.extend_from_slice(&crc.to_le_bytes());
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let tmp = path.with_extension(format!("tmp{}", std::process::id()));
        let mut f = std::fs::File::create(&tmp).map_err(io)?;
        f.write_all(&buf).map_err(io)?;
        f.sync_all().map_err(io)?;
        drop(f);
        std::fs::rename(&tmp, path).map_err(io)
    }

    /// Reads a table file, checking its version, checksum and every invariant that
    /// queries rely on; a file that fails any check is refused, never half-used.
    pub fn load(path: &Path) -> Result<Self, TableIoError> {
        let bytes = std::fs::read(path).map_err(|source| TableIoError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        parse(&bytes).map_err(|why| TableIoError::Corrupt {
            path: path.to_path_buf(),
            why,
        })
    }

    /// Reads a table file and checks that it was built for exactly these parameters.
    pub fn load_matching(
        path: &Path,
        paths: &PathSet,
        footprints: &[Footprint],
        spec: &GridSpec,
    ) -> Result<Self, TableIoError> {
        let t = Self::load(path)?;
        let mismatch = |what| TableIoError::Mismatch {
            path: path.to_path_buf(),
            what,
        };
        if &t.spec != spec {
            return Err(mismatch("grid"));
        }
        if &t.paths != paths {
            return Err(mismatch("paths"));
        }
        if t.footprints != footprints {
            return Err(mismatch("footprints"));
        }
        Ok(t)
    }

    /// The cache file name for these parameters: a hash of them, so that tables for
    /// different parameters live side by side.
    pub fn cache_name(paths: &PathSet, footprints: &[Footprint], spec: &GridSpec) -> String {
        let (p, f) = params_of(paths, footprints);
        let key = serde_json::to_vec(&(FORMAT_VERSION, env!("CARGO_PKG_VERSION"), spec, p, f))
            .expect("serialises");
        let (a, b) = key.split_at(key.len() / 2);
        format!(
            "table-{:08x}{:08x}{:08x}.rct",
            crc32fast::hash(&key),
            crc32fast::hash(a),
            crc32fast::hash(b)
        )
    }

    /// Loads the table for these parameters from `dir`, or builds it and saves it
    /// there when the file is missing, corrupt or built for other parameters.
    pub fn cached(
        dir: &Path,
        paths: &PathSet,
        footprints: &[Footprint],
        spec: &GridSpec,
    ) -> Result<(Self, CacheStatus), TableIoError> {
        let file = dir.join(Self::cache_name(paths, footprints, spec));
        let status = match Self::load_matching(&file, paths, footprints, spec) {
            Ok(t) => return Ok((t, CacheStatus::Loaded)),
            Err(TableIoError::Io { source, .. })
                if source.kind() == std::io::ErrorKind::NotFound =>
            {
                CacheStatus::Built
            }
            Err(e) => CacheStatus::Rebuilt(e.to_string()),
        };
        let t = Self::build(paths, footprints, spec)?;
        t.save(&file)?;
        Ok((t, status))
    }
}

fn put_u32(buf: &mut Vec<u8>, v: &[u32]) {
    buf.extend_from_slice(&(v.len() as u64).to_le_bytes());
    buf.extend(v.iter().flat_map(|x| x.to_le_bytes()));
}

fn put_u16(buf: &mut Vec<u8>, v: &[u16]) {
    buf.extend_from_slice(&(v.len() as u64).to_le_bytes());
    buf.extend(v.iter().flat_map(|x| x.to_le_bytes()));
}

fn put(buf: &mut Vec<u8>, bytes: &[u8], len: usize) {
    buf.extend_from_slice(&(len as u64).to_le_bytes());
    buf.extend_from_slice(bytes);
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], String> {
        if self.b.len() - self.at < n {
            return Err(format!(
                "truncated: {what} needs {n} bytes, {} left",
                self.b.len() - self.at
            ));
        }
        let s = &self.b[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }
    fn u32(&mut self, what: &str) -> Result<u32, String> {
        Ok(u32::from_le_bytes(
            self.take(4, what)?.try_into().expect("4 bytes"),
        ))
    }
    fn array(&mut self, width: usize, what: &str) -> Result<&'a [u8], String> {
        let len = u64::from_le_bytes(self.take(8, what)?.try_into().expect("8 bytes"));
        let n = usize::try_from(len)
            .ok()
            .and_then(|l| l.checked_mul(width))
            .ok_or(format!("{what}: bad length"))?;
        self.take(n, what)
    }
}

fn parse(bytes: &[u8]) -> Result<CollisionTable, String> {
    if bytes.len() < 20 || &bytes[..8] != MAGIC {
        return Err("not a radhar collision table (bad magic)".into());
    }
    let (body, tail) = bytes.split_at(bytes.len() - 4);
    let want = u32::from_le_bytes(tail.try_into().expect("4 bytes"));
    let mut r = Reader { b: body, at: 8 };
    let version = r.u32("version")?;
    if version != FORMAT_VERSION {
        return Err(format!(
            "format version {version}, this build reads {FORMAT_VERSION}; rebuild the table"
        ));
    }
    if crc32fast::hash(body) != want {
        return Err("checksum mismatch: the file is truncated or corrupt".into());
    }
    let hlen = r.u32("header length")? as usize;
    let header: Header =
        serde_json::from_slice(r.take(hlen, "header")?).map_err(|e| format!("header: {e}"))?;
    let paths = PathSet::from_triples(&header.paths).map_err(|e| format!("header: {e}"))?;
    let footprints = header
        .footprints
        .iter()
        .map(|f| {
            Footprint::new(
                f.iter()
                    .map(|p| Polygon::new(p.clone()))
                    .collect::<Result<_, _>>()?,
            )
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| format!("header footprint: {e}"))?;
    let spec = header.spec;
    spec.validate().map_err(|e| format!("header grid: {e}"))?;
    let np = paths.len();
    if header.order.len() != np || header.dt.len() != np || header.steps.len() != np {
        return Err("header: per-path arrays do not match the path count".into());
    }
    let mut seen = vec![false; np];
    for &u in &header.order {
        if (u as usize) >= np || std::mem::replace(&mut seen[u as usize], true) {
            return Err("header: path order is not a permutation".into());
        }
    }
    if header
        .steps
        .iter()
        .any(|&s| s < 1 || s as usize > MAX_STEPS)
        || header.dt.iter().any(|d| !(d.is_finite() && *d > 0.0))
    {
        return Err("header: bad step counts or durations".into());
    }
    let mut layers = Vec::with_capacity(footprints.len());
    for _ in &footprints {
        let zero_cells = le_u32(r.array(4, "zero cells")?);
        let offsets = le_u32(r.array(4, "offsets")?);
        let data = r.array(1, "data")?.to_vec();
        let dwell = Dwell {
            lo: le_u32(r.array(4, "dwell lo")?)
                .into_iter()
                .map(f32::from_bits)
                .collect(),
            scale: le_u32(r.array(4, "dwell scale")?)
                .into_iter()
                .map(f32::from_bits)
                .collect(),
            moving: le_u16(r.array(2, "dwell moving")?),
            zero: le_u16(r.array(2, "dwell zero")?),
        };
        let visible: Vec<i16> = le_u16(r.array(2, "visible")?)
            .into_iter()
            .map(|v| v as i16)
            .collect();
        if visible.len() != header.steps.len()
            || visible
                .iter()
                .zip(&header.steps)
                .any(|(&v, &n)| v < 0 || v > n)
        {
            return Err("visible steps do not match the paths".into());
        }
        let mut layer = validate_layer(&spec, &header.steps, zero_cells, offsets, data, dwell)?;
        layer.visible = visible;
        layer.prune_interior = super::build::prunable(&footprints[layers.len()], spec.resolution);
        layers.push(layer);
    }
    if r.at != body.len() {
        return Err(format!(
            "{} stray bytes after the last array",
            body.len() - r.at
        ));
    }
    Ok(CollisionTable {
        spec,
        paths,
        footprints,
        order: header.order,
        dt: header.dt,
        steps: header.steps,
        layers,
    })
}

fn le_u32(b: &[u8]) -> Vec<u32> {
    b.chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

fn le_u16(b: &[u8]) -> Vec<u16> {
    b.chunks_exact(2)
        .map(|c| u16::from_le_bytes([c[0], c[1]]))
        .collect()
}

fn validate_layer(
    spec: &GridSpec,
    steps: &[i16],
    zero_cells: Vec<u32>,
    offsets: Vec<u32>,
    data: Vec<u8>,
    dwell: Dwell,
) -> Result<Layer, String> {
    let (nc, np) = (spec.cells(), steps.len());
    if zero_cells.windows(2).any(|w| w[0] >= w[1]) || zero_cells.iter().any(|&c| c as usize >= nc) {
        return Err("zero cells are not sorted cells of the grid".into());
    }
    if offsets.len() != nc + 1 || offsets[0] != 0 || offsets.windows(2).any(|w| w[0] > w[1]) {
        return Err("offsets are not monotone over the grid's cells".into());
    }
    if *offsets.last().expect("non-empty") as usize != data.len() {
        return Err("data length does not match the offsets".into());
    }
    let mut data = data;
    data.extend_from_slice(&[0; PAD]);
    if dwell.lo.len() != np
        || dwell.scale.len() != np
        || dwell.moving.len() != np * DWELL_BINS
        || dwell.zero.len() != np * DWELL_BINS
        || dwell.lo.iter().chain(&dwell.scale).any(|x| !x.is_finite())
    {
        return Err("dwell arrays do not match the paths".into());
    }
    for c in 0..nc {
        let rec = &data[offsets[c] as usize..offsets[c + 1] as usize];
        if rec.is_empty() {
            continue;
        }
        if rec.len() < 6 {
            return Err(format!("cell {c}: record cut short"));
        }
        let u16_at = |p: usize| u16::from_le_bytes([rec[p], rec[p + 1]]);
        let (base, nwin, nwide) = (u16_at(0) as i32, u16_at(2) as usize, u16_at(4) as usize);
        let heads = 6 + 2 * nwin + 4 * nwide;
        if nwin + nwide == 0 || rec.len() != heads + WINDOW * nwin {
            return Err(format!(
                "cell {c}: record length does not match its headers"
            ));
        }
        let check = |k: usize, s: i32| -> Result<(), String> {
            if k >= np || s < 0 || s >= steps[k] as i32 {
                return Err(format!("cell {c}: path {k} step {s} out of range"));
            }
            Ok(())
        };
        for (h, w) in rec[6..6 + 2 * nwin]
            .chunks_exact(2)
            .zip(rec[heads..].chunks_exact(WINDOW))
        {
            let first = u16::from_le_bytes([h[0], h[1]]) as usize;
            // The kernels read and write the window's whole block of 32 paths.
            if !first.is_multiple_of(WINDOW) || first >= np || w.iter().all(|&b| b == ABSENT) {
                return Err(format!("cell {c}: window out of range"));
            }
            for (m, &b) in w.iter().enumerate() {
                if b != ABSENT {
                    check(first + m, base + b as i32)?;
                }
            }
        }
        for w in rec[6 + 2 * nwin..heads].chunks_exact(4) {
            check(
                u16::from_le_bytes([w[0], w[1]]) as usize,
                i16::from_le_bytes([w[2], w[3]]) as i32,
            )?;
        }
    }
    Ok(Layer {
        zero_mask: super::zero_mask_of(&zero_cells, nc),
        zero_cells,
        offsets,
        data,
        dwell,
        visible: Vec::new(),
        prune_interior: false,
    })
}
