//! Randomized property test: the driver can always overrule the haptic guidance
//! with a bounded hand force, and the haptic loop is deterministic.
//!
//! On random encodings (random stretches of the path set blocked at random times),
//! a hand that pushes toward a random target deflection with at most the spring's
//! force there plus 1.2 × the guidance's largest force brings the stick there
//! within 3 s of the 1 kHz loop (the guidance recomputed every millisecond),
//! against the guidance's pull.
//!
//! Count and seed from the command line:
//! `RADHAR_TEST_CASES=500 RADHAR_TEST_SEED=7 cargo test --test haptic_overrule`.

use radhar::control::{HapticGuidance, Joystick, JoystickMap, JoystickParams};
use radhar::paths::PathSet;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn env(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// Runs the loop for 3 s; returns the final deflection and the largest hand force.
fn drive(
    guidance: &HapticGuidance,
    encoding: &[([f64; 2], f64)],
    target: [f64; 2],
) -> ([f64; 2], f64, Vec<[f64; 2]>) {
    let params = JoystickParams::default();
    let mut stick = Joystick::new(params).unwrap();
    let hold = params.holding_force(target);
    let push = 1.2 * guidance.max_force;
    let mut most = 0.0f64;
    let mut trace = Vec::new();
    for _ in 0..3000 {
        let d = stick.deflection();
        let (ex, ey) = (target[0] - d[0], target[1] - d[1]);
        let e = ex.hypot(ey);
        let extra = if e > 0.0 {
            push * (e / 0.02).min(1.0) / e
        } else {
            0.0
        };
        let hand = [hold[0] + extra * ex, hold[1] + extra * ey];
        most = most.max(hand[0].hypot(hand[1]));
        let motor = guidance.force(d, encoding).force;
        stick.step(1e-3, hand, motor).unwrap();
        trace.push(stick.deflection());
    }
    (stick.deflection(), most, trace)
}

/// Collision-free times [s]: the paths that move with a turn rate in `band` [rad/s]
/// blocked at `t_block`, the rest free for 4 s.
fn blocked(paths: &PathSet, band: std::ops::Range<f64>, t_block: f32) -> Vec<f32> {
    paths
        .paths()
        .iter()
        .map(|p| {
            if p.v != 0.0 && band.contains(&p.omega) {
                t_block
            } else {
                4.0
            }
        })
        .collect()
}

/// Cases where the guidance, its resistance not yet the gradient of a potential,
/// pumped energy into an orbit around the target: seed 99 case 2097, seed 9 case 679.
#[test]
fn the_guidance_does_not_drive_the_stick_around_the_target() {
    let paths = PathSet::paper_200();
    let map = JoystickMap::default();
    let cases = [
        (
            (0.40711927039151186, 1.6342718958027997, 0.10609502),
            [-0.533096599022666, 0.7840470575344728],
            (3.8618347002447635, 0.6044652926420246, 2.5537431791527068),
        ),
        (
            (-1.1152939777189916, 0.45527215142792987, 0.24341397),
            [0.30801748806817864, -0.8290698769396215],
            (2.5491888659944477, 0.1938489876323961, 2.191747729539919),
        ),
    ];
    for ((w0, w1, t_block), target, (resist, bend, max_force)) in cases {
        let guidance = HapticGuidance {
            resist,
            bend,
            max_force,
            ..Default::default()
        };
        let free = blocked(&paths, w0..w1, t_block);
        let encoding = guidance.encode(&paths, &free, &map, 0.6).unwrap();
        let (end, _, _) = drive(&guidance, &encoding, target);
        let err = (end[0] - target[0]).hypot(end[1] - target[1]);
        assert!(
            err < 0.05,
            "{err}: target {target:?} end {end:?} {guidance:?}"
        );
    }
}

#[test]
fn a_bounded_hand_force_always_overrules_the_guidance() {
    let cases = env("RADHAR_TEST_CASES", 40) as usize;
    let seed = env("RADHAR_TEST_SEED", 2012);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let paths = PathSet::paper_200();
    let map = JoystickMap::default();
    let params = JoystickParams::default();
    let mut against = 0usize;
    for case in 0..cases {
        let guidance = HapticGuidance {
            resist: rng.random_range(0.0..4.0),
            bend: rng.random_range(0.0..1.0),
            max_force: rng.random_range(0.5..3.0),
            ..Default::default()
        };
        // A random band of turn rates blocked early, forward and backward, the
        // rest free.
        let (w0, w1) = {
            let a = rng.random_range(-1.2..0.8);
            (a, a + rng.random_range(0.4..1.6))
        };
        let t_block = rng.random_range(0.0..1.0) as f32;
        let free = blocked(&paths, w0..w1, t_block);
        let encoding = guidance.encode(&paths, &free, &map, 0.6).unwrap();
        let (r, a) = (
            rng.random_range(0.2..0.95f64),
            rng.random_range(0.0..std::f64::consts::TAU),
        );
        let target = [r * a.cos(), r * a.sin()];
        let (end, most, trace) = drive(&guidance, &encoding, target);
        let err = (end[0] - target[0]).hypot(end[1] - target[1]);
        let bound = params.stiffness * params.travel * r + 1.2 * guidance.max_force + 1e-9;
        let ctx = format!("seed {seed} case {case} target {target:?} end {end:?} {guidance:?}");
        assert!(
            most <= bound,
            "hand force {most} over its bound {bound}; {ctx}"
        );
        assert!(err < 0.05, "the driver did not get there: {err}; {ctx}");
        // Where the guidance pushes back, the test means something.
        let f = guidance.force(target, &encoding).force;
        if f[0] * target[0] + f[1] * target[1] < -0.1 * guidance.max_force * r {
            against += 1;
        }
        // The whole loop is deterministic, bit for bit.
        assert_eq!(trace, drive(&guidance, &encoding, target).2, "{ctx}");
    }
    println!("{cases} cases ({against} against the guidance), seed {seed}");
    assert!(against * 4 > cases, "too few targets the guidance resists");
}
