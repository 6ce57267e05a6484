//! Example 1: build the paper's table (1000 paths, 2 cm, 9.8 m × 7 m) and check a
//! corridor: walls 0.9 m either side of the chair and a box 2 m ahead.
//!
//! Run: `cargo run --release --example 01_corridor`
use std::time::Instant;

use radhar::collision::{CollisionTable, QueryScratch};
use radhar::geometry::Footprint;
use radhar::grid::{GridSpec, Occupancy};
use radhar::paths::PathSet;

fn main() {
    let spec = GridSpec::paper();
    let paths = PathSet::paper_1000();
    let t0 = Instant::now();
    let table = CollisionTable::build(&paths, &[Footprint::wheelchair()], &spec).expect("builds");
    let build_s = t0.elapsed().as_secs_f64();
    let stats = table.stats();
    println!(
        "built in {build_s:.3} s: {} entries in {} windows, {:.2} MB",
        stats.entries,
        stats.windows,
        stats.bytes as f64 / 1e6
    );

    // Walls at y = ±0.9 m, a 0.4 m box 2 m ahead.
    let mut pts = Vec::new();
    for k in 0..490 {
        let x = -4.9 + 0.02 * k as f64 + 0.01;
        pts.push([x, 0.91]);
        pts.push([x, -0.91]);
    }
    for a in 0..20 {
        for b in 0..20 {
            pts.push([2.0 + 0.02 * a as f64 + 0.01, -0.2 + 0.02 * b as f64 + 0.01]);
        }
    }
    let occ = Occupancy::from_points(&spec, &pts).expect("finite points");
    let mut scratch = QueryScratch::default();
    let mut free = vec![0f32; paths.len()];
    let mut times = Vec::new();
    let repeats: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(2000);
    for _ in 0..repeats {
        let t = Instant::now();
        table
            .query(&occ, 0, &mut scratch, &mut free)
            .expect("query");
        times.push(t.elapsed().as_secs_f64() * 1e6);
    }
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let free_paths = free.iter().filter(|&&t| t >= 4.0).count();
    let (windows, entries) = table.visit_counts(occ.cells(), 0);
    println!("the query visits {windows} windows holding {entries} (cell, path) entries");
    println!(
        "corridor: {} occupied cells, query median {:.2} µs (min {:.2}), {} of {} paths free for 4 s",
        occ.cells().len(),
        times[times.len() / 2],
        times[0],
        free_paths,
        paths.len()
    );
}
