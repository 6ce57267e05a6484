//! Criterion benchmarks of the simulator's phases on inputs recorded from an elevator
//! episode (the expert driver, seed 0): one scan, the local grid from the three
//! latest scans (one tick's repeated, and cycling over ticks 0.05 s apart), the
//! 1000-path query cycling over grids 0.5 s apart, and a whole tick. `radhar bench
//! sim` gives the real-time factor and the split of a tick in the loop; this one
//! times each phase alone, hot, which on a shared machine shows changes of a few per
//! cent that whole-loop runs hide in their noise. Each kernel path this CPU runs is
//! forced in turn (a group per path).

use std::hint::black_box;
use std::sync::Arc;

use criterion::{criterion_group, criterion_main, Criterion};
use radhar::collision::QueryScratch;
use radhar::grid::Occupancy;
use radhar::sim::{
    Episode, EpisodeConfig, LocalGridBuilder, Scanner, Scenario, StepInput, StepOutput,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The odometry pose and the scanners (their latest scans) of one tick.
type Scans = (radhar::geometry::Pose2, Vec<Scanner>);

/// The elevator episode after `ticks` ticks, with the local grids of every 50th and
/// the scans of every 5th.
fn elevator(ticks: usize) -> (Episode, Vec<Occupancy>, Vec<Scans>) {
    let file = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../bindings/python/python/radhar/scenarios/elevator.yaml"
    );
    let scenario = Scenario::load(file.as_ref()).expect("the built-in elevator loads");
    let table = Arc::new(Episode::default_table().expect("the default table builds"));
    let mut ep = Episode::new(&scenario, EpisodeConfig::default(), table).expect("valid");
    let mut out = StepOutput::default();
    let (mut grids, mut scans) = (Vec::new(), Vec::new());
    for k in 1..=ticks {
        ep.step(&StepInput::default(), &mut out);
        if k % 50 == 0 {
            grids.push(ep.local_grid().clone());
        }
        if k % 5 == 0 {
            scans.push((ep.odometry(), ep.scanners().to_vec()));
        }
    }
    (ep, grids, scans)
}

/// Every phase on every kernel path this CPU runs, each forced in turn.
fn phases(c: &mut Criterion) {
    for k in radhar::kernel::available() {
        radhar::kernel::set_active(k).expect("an available path");
        phases_on(c, k);
    }
}

fn phases_on(c: &mut Criterion, kernel: radhar::kernel::Kernel) {
    let (ep, grids, scans) = elevator(600);
    let mut g = c.benchmark_group(format!("sim elevator/{kernel}"));

    // One scan of 682 beams: ray casts, noise, dropout, points.
    let mut scanner: Scanner = ep.scanners()[0].clone();
    let (pose, odom, world) = (ep.chair().pose, ep.odometry(), ep.world().clone());
    let people = ep.people().to_vec();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut t = ep.time();
    g.bench_function("scan (682 beams)", |b| {
        b.iter(|| {
            t += 1.0; // always due
            black_box(scanner.update(t, pose, odom, &world, &people, &mut rng))
        })
    });

    // The local grid from the three latest scans.
    let spec = *ep.table().spec();
    let mut builder = LocalGridBuilder::new(spec);
    let mut occ = Occupancy::empty(&spec);
    g.bench_function("local grid (3 scans)", |b| {
        b.iter(|| {
            builder.build(
                odom,
                ep.scanners()
                    .iter()
                    .filter(|s| s.has_scan)
                    .map(|s| s.scan.cloud()),
                &mut occ,
            );
            black_box(occ.cells().len())
        })
    });

    // The local grid, each iteration from the next of the recorded scans: one grid
    // repeated lets the branch predictor learn its words.
    let mut k = 0;
    g.bench_function("local grid (3 scans, ticks 0.05 s apart)", |b| {
        b.iter(|| {
            k = (k + 1) % scans.len();
            let (odom, scanners) = &scans[k];
            builder.build(
                *odom,
                scanners
                    .iter()
                    .filter(|s| s.has_scan)
                    .map(|s| s.scan.cloud()),
                &mut occ,
            );
            black_box(occ.cells().len())
        })
    });

    // The query, each iteration on the next of the recorded grids: the cells change
    // from tick to tick, so one grid repeated would flatter it.
    let table = ep.table().clone();
    let mut scratch = QueryScratch::default();
    let mut free = vec![0f32; table.len()];
    let mut k = 0;
    g.bench_function("query (1000 paths, grids 0.5 s apart)", |b| {
        b.iter(|| {
            k = (k + 1) % grids.len();
            table
                .query(&grids[k], 0, &mut scratch, &mut free)
                .expect("the grid fits the table");
            black_box(free[0])
        })
    });

    // A whole tick of the episode, restarting it when it ends.
    let mut running = ep.restarted();
    let mut out = StepOutput::default();
    g.bench_function("tick", |b| {
        b.iter(|| {
            if running.step(&StepInput::default(), &mut out).is_terminal() {
                running = running.restarted();
            }
            black_box(out.t)
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(50)
        .measurement_time(std::time::Duration::from_secs(3));
    targets = phases
}
criterion_main!(benches);
