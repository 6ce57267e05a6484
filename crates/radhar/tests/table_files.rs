//! Table files and the cache: round trips, refusals, rebuilds; and the clearance.

use radhar::collision::{
    CacheStatus, ClearanceScratch, CollisionTable, QueryScratch, TableIoError,
};
use radhar::geometry::Footprint;
use radhar::grid::{GridSpec, Occupancy, TimedCell};
use radhar::paths::PathSet;

fn small() -> (PathSet, Vec<Footprint>, GridSpec) {
    (
        PathSet::grid(5, 8, 1.0, 1.0, 2.0).unwrap(),
        vec![
            Footprint::wheelchair(),
            Footprint::wheelchair_arm_out_left(),
        ],
        GridSpec::centred(0.05, 6.0, 5.0).unwrap(),
    )
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("radhar-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn answers(t: &CollisionTable, spec: &GridSpec) -> Vec<f32> {
    let mut occ = Occupancy::from_points(spec, &[[1.0, 0.3], [-1.2, -0.5], [0.2, 0.9]]).unwrap();
    occ.set_timed(&[TimedCell {
        cell: spec.cell_of([0.9, -0.2]).unwrap(),
        t0: 0.5,
        t1: 1.0,
    }])
    .unwrap();
    let mut out = vec![0f32; t.len() * 2];
    let (a, b) = out.split_at_mut(t.len());
    t.query(&occ, 0, &mut QueryScratch::default(), a).unwrap();
    t.query(&occ, 1, &mut QueryScratch::default(), b).unwrap();
    out
}

#[test]
fn save_load_round_trip() {
    let (p, f, s) = small();
    let t = CollisionTable::build(&p, &f, &s).unwrap();
    let d = tmp("rt");
    let file = d.join("t.rct");
    t.save(&file).unwrap();
    let u = CollisionTable::load(&file).unwrap();
    assert_eq!(t, u);
    assert_eq!(answers(&t, &s), answers(&u, &s));
    assert!(CollisionTable::load_matching(&file, &p, &f, &s).is_ok());
}

#[test]
fn spoiled_files_are_refused() {
    let (p, f, s) = small();
    let t = CollisionTable::build(&p, &f, &s).unwrap();
    let d = tmp("spoiled");
    let file = d.join("t.rct");
    t.save(&file).unwrap();
    let bytes = std::fs::read(&file).unwrap();
    let check = |b: &[u8], want: &str| {
        std::fs::write(&file, b).unwrap();
        match CollisionTable::load(&file) {
            Err(TableIoError::Corrupt { path, why }) => {
                assert_eq!(path, file);
                assert!(why.contains(want), "{why:?} lacks {want:?}");
            }
            other => panic!("expected a refusal, got {other:?}"),
        }
    };
    check(&bytes[..bytes.len() / 2], "checksum");
    let mut flipped = bytes.clone();
    flipped[bytes.len() / 3] ^= 0x40;
    check(&flipped, "checksum");
    check(b"not a table at all, just text", "magic");
    let mut version = bytes.clone();
    version[8] = 99;
    check(&version, "version");
    let e = CollisionTable::load(&d.join("missing.rct")).unwrap_err();
    assert!(matches!(e, TableIoError::Io { .. }) && e.to_string().contains("missing.rct"));
    // A sound file for other parameters.
    std::fs::write(&file, &bytes).unwrap();
    let other = PathSet::grid(3, 8, 1.0, 1.0, 2.0).unwrap();
    let e = CollisionTable::load_matching(&file, &other, &f, &s).unwrap_err();
    assert!(
        matches!(e, TableIoError::Mismatch { what: "paths", .. }),
        "{e}"
    );
}

#[test]
fn the_cache_builds_loads_and_rebuilds() {
    let (p, f, s) = small();
    let d = tmp("cache");
    let (t1, st) = CollisionTable::cached(&d, &p, &f, &s).unwrap();
    assert_eq!(st, CacheStatus::Built);
    let (t2, st) = CollisionTable::cached(&d, &p, &f, &s).unwrap();
    assert_eq!(st, CacheStatus::Loaded);
    assert_eq!(t1, t2);
    let file = d.join(CollisionTable::cache_name(&p, &f, &s));
    let mut b = std::fs::read(&file).unwrap();
    b.truncate(b.len() - 10);
    std::fs::write(&file, b).unwrap();
    let (t3, st) = CollisionTable::cached(&d, &p, &f, &s).unwrap();
    assert!(
        matches!(st, CacheStatus::Rebuilt(ref why) if why.contains("checksum")),
        "{st:?}"
    );
    assert_eq!(t1, t3);
    assert_eq!(
        CollisionTable::cached(&d, &p, &f, &s).unwrap().1,
        CacheStatus::Loaded
    );
}

#[test]
fn clearance_measures_the_gap_beside_a_straight_path() {
    // A wall 0.50 m to the left of the chair's side (y = 0.33 m), along x in [0, 3] m.
    let spec = GridSpec::centred(0.02, 8.0, 4.0).unwrap();
    let paths = PathSet::from_triples(&[[1.0, 0.0, 2.0], [0.0, 1.0, 1.0]]).unwrap();
    let t = CollisionTable::build(&paths, &[Footprint::wheelchair()], &spec).unwrap();
    let wall: Vec<[f64; 2]> = (0..150)
        .map(|k| [0.01 + 0.02 * k as f64, 0.83 + 0.01])
        .collect();
    let occ = Occupancy::from_points(&spec, &wall).unwrap();
    let mut free = vec![0f32; 2];
    t.query(&occ, 0, &mut QueryScratch::default(), &mut free)
        .unwrap();
    assert_eq!(free[0], 2.0, "the straight path passes the wall");
    let mut clear = vec![0f32; 2];
    t.clearance(&occ, 0, &free, &mut ClearanceScratch::default(), &mut clear)
        .unwrap();
    // The wall's cell row starts at y = 0.84 m: a gap of 0.51 m, to within a cell.
    assert!((clear[0] - 0.51).abs() <= 0.03, "clearance {}", clear[0]);
    // Turning on the spot by 1 rad to the left lifts the front-left corner (0.18, 0.33),
    // 0.376 m from the axle, to y = 0.376 m as it passes 90°: a gap of 0.464 m.
    let corner = 0.18f32.hypot(0.33);
    assert!(
        (clear[1] - (0.84 - corner)).abs() <= 0.03,
        "clearance {}",
        clear[1]
    );
    // No obstacle: infinite clearance.
    t.clearance(
        &Occupancy::empty(&spec),
        0,
        &free,
        &mut ClearanceScratch::default(),
        &mut clear,
    )
    .unwrap();
    assert!(clear.iter().all(|c| c.is_infinite()));
}

#[test]
fn beyond_the_grid_nothing_is_known() {
    // A 2 m × 2 m grid: the straight path at 1 m/s for 3 s leaves it. Its footprint
    // (front edge at x = 0.30 m) reaches the grid's edge at x = 1.0 m after about
    // 0.7 s, and it is free at most until then, though no cell is occupied.
    let spec = GridSpec::centred(0.02, 2.0, 2.0).unwrap();
    let paths = PathSet::from_triples(&[[1.0, 0.0, 3.0], [0.0, 0.5, 1.0]]).unwrap();
    let t = CollisionTable::build(&paths, &[Footprint::wheelchair()], &spec).unwrap();
    let mut free = vec![0f32; 2];
    t.query(
        &Occupancy::empty(&spec),
        0,
        &mut QueryScratch::default(),
        &mut free,
    )
    .unwrap();
    assert!(
        free[0] > 0.6 && free[0] <= 0.7,
        "left the grid at {}",
        free[0]
    );
    // Turning on the spot by 0.5 rad keeps the chair (radius 0.82 m) inside.
    assert_eq!(free[1], 1.0);
    // A grid that does not hold the chair itself is refused.
    let tiny = GridSpec::centred(0.02, 1.0, 1.0).unwrap();
    let e = CollisionTable::build(&paths, &[Footprint::wheelchair()], &tiny).unwrap_err();
    assert!(
        e.to_string().contains("does not fit inside the local grid"),
        "{e}"
    );
}

/// A file spoiled behind a valid checksum (a writer's bug, or one made on purpose) is
/// refused by the loader's checks, or else loads as a table whose queries stay in
/// bounds on every kernel path: never undefined behaviour. Bytes of the arrays are
/// flipped at random and the checksum written anew.
#[test]
fn spoiled_arrays_behind_a_valid_checksum_are_refused_or_harmless() {
    use rand::{RngExt, SeedableRng};
    let (p, f, s) = small();
    let t = CollisionTable::build(&p, &f, &s).unwrap();
    let d = tmp("spoiled-crc");
    let file = d.join("t.rct");
    t.save(&file).unwrap();
    let bytes = std::fs::read(&file).unwrap();
    let hlen = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let arrays = 16 + hlen..bytes.len() - 4;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(19);
    let all: Vec<u32> = (0..s.cells() as u32).collect();
    let occ = Occupancy::from_cells(&s, &all).unwrap();
    let ring: Vec<u32> = all
        .iter()
        .copied()
        .filter(|&c| {
            let b = s.cell_box(c);
            b[0].abs().max(b[2].abs()) > 1.0 || b[1].abs().max(b[3].abs()) > 0.8
        })
        .collect();
    let ring = Occupancy::from_cells(&s, &ring).unwrap();
    let (mut refused, mut loaded) = (0, 0);
    for _ in 0..400 {
        let mut b = bytes.clone();
        for _ in 0..rng.random_range(1..4) {
            let at = rng.random_range(arrays.clone());
            b[at] ^= 1 << rng.random_range(0..8);
        }
        let n = b.len();
        let crc = crc32fast::hash(&b[..n - 4]);
        b[n - 4..].copy_from_slice(&crc.to_le_bytes());
        std::fs::write(&file, &b).unwrap();
        match CollisionTable::load(&file) {
            Err(TableIoError::Corrupt { .. }) => refused += 1,
            Err(e) => panic!("{e}"),
            Ok(u) => {
                loaded += 1;
                let mut out = vec![0f32; u.len()];
                for k in radhar::kernel::available() {
                    for o in [&occ, &ring] {
                        for fp in 0..u.footprints().len() {
                            u.query_on(k, o, fp, &mut QueryScratch::default(), &mut out)
                                .unwrap();
                        }
                    }
                }
            }
        }
    }
    assert!(
        refused > 100 && loaded > 10,
        "{refused} refused, {loaded} loaded"
    );
}
