//! Randomized property test of the safety limiter, on the real geometry.
//!
//! On random scenes (a few random occupied cells and boxes' worth of cells around
//! the chair, none under it now) and random commands: the command the limiter lets
//! through, alone or with its deflection onto another curve, never leads into a
//! static obstacle within its stopping distance, and never reverses the driver's
//! forward command. Checked with the exact, table-free reference
//! (`collision::reference::first_contact`) along the executed path, against every
//! occupied cell's square.
//!
//! Count and seed from the command line:
//! `RADHAR_TEST_CASES=5000 RADHAR_TEST_SEED=7 cargo test --test limiter_safety`.

use radhar::collision::{reference::first_contact, CollisionTable, QueryScratch};
use radhar::control::{Deflection, DeflectionState, LimitReason, SafetyLimiter};
use radhar::geometry::{Footprint, Point};
use radhar::grid::{GridSpec, Occupancy};
use radhar::paths::{CircularPath, PathSet};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn env(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

#[test]
fn the_limited_command_never_leads_into_an_obstacle_within_its_stopping_distance() {
    let cases = env("RADHAR_TEST_CASES", 300) as usize;
    let seed = env("RADHAR_TEST_SEED", 2012);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let fp = Footprint::wheelchair();
    // A coarse set and grid, so that the table builds in a debug test.
    let paths = PathSet::grid(9, 15, 1.0, 1.0, 3.0).unwrap();
    let spec = GridSpec::centred(0.05, 8.0, 8.0).unwrap();
    let table = CollisionTable::build(&paths, std::slice::from_ref(&fp), &spec).unwrap();
    let limiter = SafetyLimiter::default();
    let mut scratch = QueryScratch::default();
    let mut free = vec![0f32; paths.len()];
    let deflection = Deflection::default();
    let mut side = DeflectionState::default();
    let (mut moved, mut slowed, mut blocked, mut contacts) = (0usize, 0usize, 0usize, 0usize);
    let mut deflected = 0usize;
    for case in 0..cases {
        // Clusters of points 0.6–3 m from the chair, in any direction.
        let mut pts: Vec<Point> = Vec::new();
        for _ in 0..rng.random_range(1..5) {
            let a = rng.random_range(0.0..std::f64::consts::TAU);
            let d = rng.random_range(0.6..3.0);
            let (cx, cy) = (d * a.cos(), d * a.sin());
            let (w, h) = (rng.random_range(0.02..0.6), rng.random_range(0.02..0.6));
            for _ in 0..rng.random_range(1..40) {
                pts.push([cx + rng.random_range(-w..w), cy + rng.random_range(-h..h)]);
            }
        }
        let occ = Occupancy::from_points(&spec, &pts).unwrap();
        table.query(&occ, 0, &mut scratch, &mut free).unwrap();
        let boxes: Vec<[f64; 4]> = occ.cells().iter().map(|&c| spec.cell_box(c)).collect();
        let asked = [
            if rng.random_range(0..5) == 0 {
                0.0
            } else {
                rng.random_range(-1.0..1.0)
            },
            rng.random_range(-1.0..1.0),
        ];
        // The limiter alone, and with the deflection (which may pick another curve).
        let outs = [
            limiter.limit(asked, &paths, &free).unwrap(),
            deflection
                .limit(
                    &limiter,
                    asked,
                    &paths,
                    &free,
                    [1.0, 1.0, 1.0],
                    &[],
                    &mut side,
                )
                .unwrap(),
        ];
        for out in outs {
            let [v, w] = out.command;
            match out.reason {
                LimitReason::Blocked => {
                    blocked += 1;
                    assert_eq!(out.command, [0.0, 0.0]);
                    continue;
                }
                LimitReason::Slowed => slowed += 1,
                LimitReason::Deflected => deflected += 1,
                LimitReason::Escaped => panic!("the limiter and the deflection never escape"),
                LimitReason::Free => {}
            }
            if asked[0] != 0.0 {
                assert!(
                    v * asked[0] >= 0.0,
                    "never reverses the driver's forward command"
                );
            }
            if v == 0.0 && w == 0.0 {
                continue;
            }
            moved += 1;
            // The executed path over the same stretch of curve as the set's path (at
            // another speed: the same arc, the same cells).
            let k = out.path.unwrap();
            let p = paths.paths()[k];
            let scale = if p.v != 0.0 { v / p.v } else { w / p.omega };
            assert!(scale > 0.0, "along the path's curve, the same way");
            assert!((v * p.omega - w * p.v).abs() < 1e-9, "the path's curvature");
            let exec = CircularPath {
                v,
                omega: w,
                horizon: p.horizon / scale,
            };
            let ctx = || format!("seed {seed} case {case} asked {asked:?} out {out:?}");
            let contact = first_contact(&exec, &fp, &boxes, 0.0, 0.0);
            if let Some(t) = contact {
                contacts += 1;
                let (room, need) = if v != 0.0 {
                    (v.abs() * t, limiter.stopping_distance(v))
                } else {
                    (w.abs() * t, limiter.stopping_angle(w))
                };
                assert!(
                    room + 1e-6 >= need,
                    "contact after {room} but stopping needs {need}; {}",
                    ctx()
                );
            }
        }
    }
    println!(
        "{moved} moved ({slowed} slowed, {deflected} deflected, {contacts} with an obstacle \
         ahead on their path), {blocked} blocked, of {cases} cases × 2 (limiter, deflection), \
         seed {seed}"
    );
    assert!(
        moved * 3 > cases && slowed * 50 > cases && deflected * 50 > cases && contacts * 4 > moved,
        "too few cases that test anything"
    );
}
