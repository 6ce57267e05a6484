//! Criterion benchmarks of the collision table on the paper's configuration
//! (1000 paths, 2 cm, 9.8 m × 7 m). The scene-level benchmark with real maps and the
//! MRPT peer is `radhar bench collision`; this one tracks the kernel itself, on
//! every kernel path this CPU runs (each forced) and the plain Algorithm 1.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use radhar::collision::{CollisionTable, PlainTable, QueryScratch};
use radhar::geometry::{Footprint, Point};
use radhar::grid::{GridSpec, Occupancy};
use radhar::kernel;
use radhar::paths::PathSet;

/// Walls 0.9 m either side of the chair and a 0.4 m box 2 m ahead.
fn corridor(spec: &GridSpec) -> Occupancy {
    let mut pts: Vec<Point> = Vec::new();
    for k in 0..490 {
        let x = -4.9 + 0.02 * k as f64 + 0.01;
        pts.push([x, 0.91]);
        pts.push([x, -0.91]);
    }
    for a in 0..20 {
        for b in 0..20 {
            pts.push([2.01 + 0.02 * a as f64, -0.19 + 0.02 * b as f64]);
        }
    }
    Occupancy::from_points(spec, &pts).unwrap()
}

/// `n` distinct cells scattered uniformly (a fixed LCG), none within a cell of the
/// chair's box: a cell under the chair would block every path at once and leave
/// nothing to measure.
fn scattered(spec: &GridSpec, fp: &Footprint, n: usize) -> Occupancy {
    let [x0, y0, x1, y1] = fp.bounds();
    let r = spec.resolution;
    let mut taken = vec![false; spec.cells()];
    let mut cells = Vec::with_capacity(n);
    let mut x: u64 = 12345;
    while cells.len() < n {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let c = ((x >> 33) % spec.cells() as u64) as u32;
        let b = spec.cell_box(c);
        let near = b[2] >= x0 - r && b[0] <= x1 + r && b[3] >= y0 - r && b[1] <= y1 + r;
        if !near && !std::mem::replace(&mut taken[c as usize], true) {
            cells.push(c);
        }
    }
    Occupancy::from_cells(spec, &cells).unwrap()
}

fn bench(c: &mut Criterion) {
    let spec = GridSpec::paper();
    let fp = Footprint::wheelchair();
    let paths = PathSet::paper_1000();
    let table = CollisionTable::build(&paths, std::slice::from_ref(&fp), &spec).unwrap();
    let mut scratch = QueryScratch::default();
    let mut out = vec![0f32; paths.len()];
    let scenes = [
        ("corridor", corridor(&spec)),
        ("scattered_20000", scattered(&spec, &fp, 20_000)),
    ];
    for (name, occ) in &scenes {
        table.query(occ, 0, &mut scratch, &mut out).unwrap();
        assert!(
            out.iter().all(|&t| t > 0.0),
            "{name}: a cell under the chair blocks every path"
        );
    }
    // Every kernel path this CPU runs, each forced, and the plain Algorithm 1.
    for (name, occ) in &scenes {
        for k in kernel::available() {
            c.bench_function(&format!("query_1000_{name}/{k}"), |b| {
                b.iter(|| {
                    table
                        .query_on(k, black_box(occ), 0, &mut scratch, &mut out)
                        .unwrap()
                })
            });
        }
    }
    let plain = PlainTable::new(&table, 0).unwrap();
    let mut steps = Vec::new();
    for (name, occ) in &scenes {
        c.bench_function(&format!("query_1000_{name}/plain"), |b| {
            b.iter(|| plain.query(black_box(occ), &mut steps, &mut out).unwrap())
        });
    }
    let mut g = c.benchmark_group("build");
    g.sample_size(10);
    g.bench_function("build_1000", |b| {
        b.iter(|| CollisionTable::build(&paths, std::slice::from_ref(&fp), &spec).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
