//! Fixtures of the map reader's tests: scratch folders, map YAMLs and images made by
//! hand, the shared real-world maps, and a seeded random source.

use std::fs;
use std::path::{Path, PathBuf};

use super::{MapError, OccupancyMap};

/// A scratch folder, removed when dropped.
pub(super) struct TempDir(pub(super) PathBuf);

impl TempDir {
    pub(super) fn new(name: &str) -> Self {
        let p = std::env::temp_dir().join(format!("radhar-map-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&p);
        fs::create_dir_all(&p).unwrap();
        Self(p)
    }

    pub(super) fn write(&self, file: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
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
pub(super) fn yaml(image: &str, overrides: &[(&str, &str)]) -> String {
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
pub(super) fn load_with(
    name: &str,
    image: &[u8],
    overrides: &[(&str, &str)],
) -> Result<OccupancyMap, MapError> {
    let dir = TempDir::new(name);
    dir.write("map.pgm", image);
    OccupancyMap::load(&dir.write("map.yaml", yaml("map.pgm", overrides)))
}

pub(super) fn p5(width: u32, height: u32, pixels: &[u8]) -> Vec<u8> {
    let mut b = format!("P5\n{width} {height}\n255\n").into_bytes();
    b.extend_from_slice(pixels);
    b
}

/// All values, top row first as in the image, for comparing with pixel lists.
pub(super) fn image_order(map: &OccupancyMap) -> Vec<i8> {
    let w = map.width() as usize;
    map.data().chunks(w).rev().flatten().copied().collect()
}

pub(super) fn message(r: Result<OccupancyMap, MapError>) -> (MapError, String) {
    let e = r.expect_err("the map should be refused");
    let m = e.to_string();
    (e, m)
}

pub(super) fn data_dir() -> PathBuf {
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

pub(super) fn real_map(rel: &str) -> OccupancyMap {
    let path = data_dir().join("maps").join(rel);
    OccupancyMap::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

pub(super) fn yamls(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            yamls(&p, out);
        } else if p.extension().is_some_and(|e| e == "yaml") {
            out.push(p);
        }
    }
}

/// Deterministic pseudo-random numbers (SplitMix64).
pub(super) struct Rng(u64);

impl Rng {
    pub(super) fn from_env() -> Self {
        let seed = std::env::var("RADHAR_TEST_SEED")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(7);
        Self(seed)
    }

    pub(super) fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    pub(super) fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

pub(super) fn cases() -> usize {
    std::env::var("RADHAR_TEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(200)
}
