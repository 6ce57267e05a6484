//! Randomized property test: the table against the exact, table-free reference.
//!
//! On random scenes (convex, non-convex and two-polygon footprints; random paths,
//! resolutions and occupied cells), for every path:
//! * never late: the table's collision-free time is at most the exact first contact
//!   of the footprint with an occupied cell's square;
//! * never more cautious than one cell: it is at least the first contact of the
//!   footprint grown by one cell width on every side;
//! * timed cells block only a path that covers them inside their window (never late
//!   there either).
//!
//! Count and seed come from the command line:
//! `RADHAR_TEST_CASES=20000 RADHAR_TEST_SEED=7 cargo test --test collision_reference`.

use radhar::collision::{reference::first_contact, CollisionTable, PlainTable, QueryScratch};
use radhar::geometry::{Footprint, Point, Polygon};
use radhar::grid::{GridSpec, Occupancy, TimedCell};
use radhar::kernel;
use radhar::paths::{CircularPath, PathSet};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn env(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// Slack for f32 times [s].
const TOL: f64 = 1e-4;

fn random_footprint(rng: &mut ChaCha8Rng) -> Footprint {
    let (cx, cy) = (rng.random_range(-0.3..0.3), rng.random_range(-0.2..0.2));
    match rng.random_range(0..3) {
        0 => {
            // Convex: points on an ellipse at sorted angles.
            let (a, b) = (rng.random_range(0.1..0.6), rng.random_range(0.1..0.5));
            let n = rng.random_range(3..9);
            let mut th: Vec<f64> = (0..n)
                .map(|_| rng.random_range(0.0..std::f64::consts::TAU))
                .collect();
            th.sort_by(f64::total_cmp);
            let v: Vec<Point> = th
                .iter()
                .map(|t| [cx + a * t.cos(), cy + b * t.sin()])
                .collect();
            Footprint::from_vertices(v).unwrap_or_else(|_| Footprint::wheelchair())
        }
        1 => {
            // Non-convex: a star around (cx, cy).
            let n = rng.random_range(5..11);
            let r = rng.random_range(0.2..0.6);
            let v: Vec<Point> = (0..n)
                .map(|k| {
                    let t =
                        std::f64::consts::TAU * (k as f64 + rng.random_range(0.0..0.6)) / n as f64;
                    let rr = r * rng.random_range(0.35..1.0);
                    [cx + rr * t.cos(), cy + rr * t.sin()]
                })
                .collect();
            Footprint::from_vertices(v).unwrap_or_else(|_| Footprint::wheelchair())
        }
        _ => {
            // Two overlapping rectangles: a chair with an arm out.
            let body = Polygon::rectangle(-0.5, -0.25, 0.2, 0.25).unwrap();
            let y = rng.random_range(0.2..0.3);
            let arm = Polygon::rectangle(
                -0.2,
                y,
                rng.random_range(-0.1..0.1),
                y + rng.random_range(0.05..0.2),
            )
            .unwrap();
            Footprint::new(vec![body, arm]).unwrap()
        }
    }
}

fn random_path(rng: &mut ChaCha8Rng) -> CircularPath {
    let mut v = rng.random_range(-1.0..1.0);
    let mut omega = rng.random_range(-1.0..1.0);
    match rng.random_range(0..6) {
        0 => v = 0.0,
        1 => omega = 0.0,
        _ => {}
    }
    if v == 0.0 && omega == 0.0 {
        omega = 0.5;
    }
    CircularPath {
        v,
        omega,
        horizon: rng.random_range(0.3..2.5),
    }
}

/// Every kernel path gives the free times `want`, bit for bit; so does the plain
/// Algorithm 1 where no cell is timed.
fn assert_every_path_agrees(table: &CollisionTable, occ: &Occupancy, want: &[f32]) {
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let mut got = vec![0f32; want.len()];
    for k in kernel::available() {
        table
            .query_on(k, occ, 0, &mut QueryScratch::default(), &mut got)
            .unwrap();
        assert_eq!(bits(&got), bits(want), "{k}, cells {:?}", occ.cells());
    }
    if occ.timed().is_empty() {
        let plain = PlainTable::new(table, 0).unwrap();
        plain.query(occ, &mut Vec::new(), &mut got).unwrap();
        assert_eq!(bits(&got), bits(want), "plain, cells {:?}", occ.cells());
    }
}

/// On the paper's table (1000 paths, 2 cm) and random scenes of every kind (walls,
/// solid blobs that the query prunes, scattered cells, timed cells), every kernel
/// path gives the same free times, bit for bit, and the plain Algorithm 1 too.
#[test]
fn every_kernel_path_gives_the_same_free_times_on_the_paper_table() {
    let cases = env("RADHAR_TEST_CASES", 600) / 20;
    let seed = env("RADHAR_TEST_SEED", 2012) ^ 0xcafe;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let spec = GridSpec::paper();
    let fp = Footprint::wheelchair();
    let table =
        CollisionTable::build(&PathSet::paper_1000(), std::slice::from_ref(&fp), &spec).unwrap();
    let [x0, y0, x1, y1] = fp.bounds();
    let mut scratch = QueryScratch::default();
    let mut want = vec![0f32; table.len()];
    for case in 0..cases {
        let mut pts: Vec<Point> = Vec::new();
        let kind = case % 4;
        // Walls either side at random distances, a box ahead.
        if kind == 0 || kind == 3 {
            let (a, b) = (rng.random_range(0.4..2.0), rng.random_range(0.4..2.0));
            for i in 0..490 {
                let x = -4.89 + 0.02 * i as f64;
                pts.push([x, a]);
                pts.push([x, -b]);
            }
        }
        // Solid blobs, thick enough to prune.
        if kind == 1 || kind == 3 {
            for _ in 0..rng.random_range(1..5) {
                let (cx, cy, r) = (
                    rng.random_range(-4.0..4.0),
                    rng.random_range(-3.0..3.0),
                    rng.random_range(0.2..1.2),
                );
                let n = (r / 0.02) as i32;
                for i in -n..=n {
                    for j in -n..=n {
                        let (x, y) = (cx + 0.02 * i as f64, cy + 0.02 * j as f64);
                        if (x - cx).hypot(y - cy) < r {
                            pts.push([x, y]);
                        }
                    }
                }
            }
        }
        // Scattered cells.
        if kind == 2 || kind == 3 {
            for _ in 0..rng.random_range(10..20000) {
                pts.push([rng.random_range(-4.9..4.9), rng.random_range(-3.5..3.5)]);
            }
        }
        // Sometimes a cell under the chair (every path blocked at once); else none.
        let under = rng.random_range(0..8) == 0;
        pts.retain(|p| {
            under || !(p[0] > x0 - 0.05 && p[0] < x1 + 0.05 && p[1] > y0 - 0.05 && p[1] < y1 + 0.05)
        });
        let mut occ = Occupancy::from_points(&spec, &pts).unwrap();
        if rng.random_range(0..3) == 0 {
            let timed: Vec<TimedCell> = (0..rng.random_range(1..200))
                .filter_map(|_| {
                    let c =
                        spec.cell_of([rng.random_range(-3.0..3.0), rng.random_range(-2.0..2.0)])?;
                    let t0 = rng.random_range(0.0..3.0f32);
                    Some(TimedCell {
                        cell: c,
                        t0,
                        t1: t0 + rng.random_range(0.0..1.0f32),
                    })
                })
                .collect();
            occ.set_timed(&timed).unwrap();
        }
        table.query(&occ, 0, &mut scratch, &mut want).unwrap();
        assert_every_path_agrees(&table, &occ, &want);
    }
}

#[test]
fn table_is_never_late_and_at_most_one_cell_early() {
    let cases = env("RADHAR_TEST_CASES", 600);
    let seed = env("RADHAR_TEST_SEED", 2012);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut checked, mut contacts) = (0usize, 0usize);
    for case in 0..cases {
        // One scene in three is mirror-symmetric (a footprint symmetric about the x
        // axis, paths (v, ±ω), a centred grid): the table reflects one sweep of each
        // pair there, and that must hold to the same promise.
        let symmetric = rng.random_range(0..3) == 0;
        let (fp, paths) = if symmetric {
            let (a, b) = (rng.random_range(0.1..0.6), rng.random_range(0.05..0.4));
            let x0 = rng.random_range(-0.4..0.0);
            let fp = Footprint::from_vertices(vec![[x0, -b], [a, -b * 0.6], [a, b * 0.6], [x0, b]])
                .unwrap();
            let p = random_path(&mut rng);
            let q = random_path(&mut rng);
            let mirror = |c: CircularPath| CircularPath {
                omega: -c.omega,
                ..c
            };
            (fp, PathSet::new(vec![p, mirror(p), q]).unwrap())
        } else {
            (
                random_footprint(&mut rng),
                PathSet::new((0..3).map(|_| random_path(&mut rng)).collect()).unwrap(),
            )
        };
        let r = [0.02, 0.03, 0.05][rng.random_range(0..3)];
        let reach = fp.radius()
            + paths
                .paths()
                .iter()
                .map(|p| p.v.abs() * p.horizon)
                .fold(0.0, f64::max)
            + 0.2;
        let spec = if symmetric {
            GridSpec::centred(r, 2.0 * reach, 2.0 * reach).unwrap()
        } else {
            GridSpec::covering(r, -reach, -reach, reach, reach).unwrap()
        };
        let table = CollisionTable::build(&paths, std::slice::from_ref(&fp), &spec).unwrap();
        // Occupied cells near where the footprint goes, and a few anywhere.
        let mut pts: Vec<Point> = Vec::new();
        for _ in 0..rng.random_range(1..6) {
            let p = &paths.paths()[rng.random_range(0..3)];
            let pose = p.pose_at(rng.random_range(0.0..p.horizon));
            let verts: Vec<Point> = fp.vertices().collect();
            let v = verts[rng.random_range(0..verts.len())];
            let w = pose.transform(v);
            pts.push([
                w[0] + rng.random_range(-0.1..0.1),
                w[1] + rng.random_range(-0.1..0.1),
            ]);
        }
        if rng.random_range(0..3) == 0 {
            pts.push([
                rng.random_range(-reach..reach),
                rng.random_range(-reach..reach),
            ]);
        }
        let occ = Occupancy::from_points(&spec, &pts).unwrap();
        let boxes: Vec<[f64; 4]> = occ.cells().iter().map(|&c| spec.cell_box(c)).collect();
        let mut out = vec![0f32; 3];
        table
            .query(&occ, 0, &mut QueryScratch::default(), &mut out)
            .unwrap();
        assert_every_path_agrees(&table, &occ, &out);
        for (k, p) in paths.paths().iter().enumerate() {
            let t = out[k] as f64;
            let exact = first_contact(p, &fp, &boxes, 0.0, 0.0);
            let grown = first_contact(p, &fp, &boxes, r, 0.0);
            let ctx = || {
                format!(
                    "seed {seed} case {case} path {k} {p:?} r {r} fp {fp:?} cells {:?}",
                    occ.cells()
                )
            };
            if let Some(te) = exact {
                contacts += 1;
                assert!(t <= te + TOL, "late: table {t} > exact {te}; {}", ctx());
            } else {
                assert!(t <= p.horizon + TOL, "beyond the horizon: {t}; {}", ctx());
            }
            match grown {
                Some(tg) => assert!(t >= tg - TOL, "early: table {t} < grown {tg}; {}", ctx()),
                None => assert!(
                    (t - p.horizon).abs() <= TOL,
                    "blocked though the grown footprint is free: {t}; {}",
                    ctx()
                ),
            }
            checked += 1;
        }
    }
    println!(
        "checked {checked} paths ({contacts} with a contact) over {cases} scenes, seed {seed}"
    );
    assert!(
        contacts * 4 > checked,
        "too few contacts ({contacts} of {checked}) for the test to mean much"
    );
}

#[test]
fn timed_cells_block_only_inside_their_window() {
    let cases = env("RADHAR_TEST_CASES", 600) / 2;
    let seed = env("RADHAR_TEST_SEED", 2012) ^ 0x5eed;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut blocked, mut passed) = (0usize, 0usize);
    for case in 0..cases {
        let fp = random_footprint(&mut rng);
        let paths = PathSet::new((0..3).map(|_| random_path(&mut rng)).collect()).unwrap();
        let r = 0.05;
        let reach = fp.radius() + 2.6;
        let spec = GridSpec::covering(r, -reach, -reach, reach, reach).unwrap();
        let table = CollisionTable::build(&paths, std::slice::from_ref(&fp), &spec).unwrap();
        let p0 = &paths.paths()[rng.random_range(0..3)];
        let w = p0
            .pose_at(rng.random_range(0.0..p0.horizon))
            .transform([rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3)]);
        let Some(cell) = spec.cell_of(w) else {
            continue;
        };
        let t0 = rng.random_range(0.0..2.0f32);
        let t1 = t0 + rng.random_range(0.0..1.0f32);
        let mut occ = Occupancy::empty(&spec);
        occ.set_timed(&[TimedCell { cell, t0, t1 }]).unwrap();
        let mut out = vec![0f32; 3];
        table
            .query(&occ, 0, &mut QueryScratch::default(), &mut out)
            .unwrap();
        assert_every_path_agrees(&table, &occ, &out);
        let boxes = [spec.cell_box(cell)];
        for (k, p) in paths.paths().iter().enumerate() {
            let t = out[k] as f64;
            // The exact contact inside the window: first touch at or after t0, if by t1.
            let exact =
                first_contact(p, &fp, &boxes, 0.0, t0 as f64).filter(|&te| te <= t1 as f64 + 1e-9);
            let ctx = || {
                format!("seed {seed} case {case} path {k} {p:?} window [{t0}, {t1}] cell {cell}")
            };
            if let Some(te) = exact {
                assert!(t <= te + TOL, "late: table {t} > exact {te}; {}", ctx());
                blocked += 1;
            }
            // A cell the grown footprint never reaches never blocks; and a blocked
            // path is blocked no earlier than the window opens.
            if first_contact(p, &fp, &boxes, r, 0.0).is_none() {
                assert!(
                    (t - p.horizon).abs() <= TOL,
                    "blocked by an unreachable cell; {}",
                    ctx()
                );
                passed += 1;
            }
            if t < p.horizon - TOL {
                assert!(
                    t >= t0 as f64 - TOL,
                    "blocked before the window: {t} < {t0}; {}",
                    ctx()
                );
            }
        }
    }
    println!("timed: {blocked} exact contacts in windows, {passed} unreachable cells, seed {seed}");
    assert!(blocked > 10);
}
