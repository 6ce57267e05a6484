//! Drivers whose joystick signal is distorted (a signal map between the hand and the
//! joystick): without adaptation they drift into walls; adapting as a person does,
//! they get there. The identity map changes nothing.

mod common;
use common::{scenario, table};

use radhar::sim::{DriverParams, Episode, EpisodeConfig, Metrics, Policy, StepInput, StepOutput};

fn rotated(adapts: bool) -> DriverParams {
    DriverParams {
        name: "rotated".into(),
        signal_rotation: 10f64.to_radians(),
        adapts,
        ..DriverParams::default()
    }
}

/// A weak stick (gain 0.7) whose centre is off (it creeps forward and to the right)
/// with a dead zone of 0.1.
fn weak_off_centre(adapts: bool) -> DriverParams {
    DriverParams {
        name: "weak_off_centre".into(),
        signal_gain: [0.7, 0.7],
        signal_offset: [0.05, -0.1],
        signal_dead_zone: 0.1,
        adapts,
        ..DriverParams::default()
    }
}

fn drive(name: &str, driver: DriverParams, policy: &str, seed: u64) -> (Metrics, Episode) {
    let config = EpisodeConfig {
        seed,
        driver,
        policy: Policy::parse(policy).unwrap(),
        ..EpisodeConfig::default()
    };
    let mut ep = Episode::new(&scenario(name), config, table()).unwrap();
    let mut out = StepOutput::default();
    while !ep.step(&StepInput::default(), &mut out).is_terminal() {}
    (ep.metrics().clone(), ep)
}

/// Worst error [deflection, 1] of the signal the learned hand makes for signals it
/// wants while driving: forward 0.3–0.9, turning up to ±0.3.
fn miss(ep: &Episode) -> f64 {
    let map = ep.config().driver.signal_map();
    let a = ep.driver().adaptation().expect("it adapts");
    let mut worst = 0.0f64;
    for v in [0.3, 0.6, 0.9] {
        for w in [-0.3, -0.1, 0.0, 0.1, 0.3] {
            let got = map.apply(a.hand_for([v, w]));
            worst = worst.max((got[0] - v).hypot(got[1] - w));
        }
    }
    worst
}

#[test]
fn a_driver_on_a_rotated_stick_hits_the_door_unless_it_adapts() {
    for seed in 0..3 {
        let (m, _) = drive("doorway", rotated(false), "none", seed);
        assert!(!m.success && m.collisions > 0, "seed {seed}: {m:?}");
        let (m, ep) = drive("doorway", rotated(true), "none", seed);
        assert!(m.success && m.collisions == 0, "seed {seed}: {m:?}");
        // It pushes beside the stick: within 0.03 of the signals it wants after the
        // ~10 s drive (0.17 with the identity inverse).
        let e = miss(&ep);
        assert!(e < 0.03, "seed {seed}: {e}");
    }
}

#[test]
fn a_driver_on_a_weak_off_centre_stick_gets_through_the_door_when_it_adapts() {
    for seed in 0..3 {
        // Without adapting it hits the door post; under the limiter it is held there.
        let (m, _) = drive("doorway", weak_off_centre(false), "none", seed);
        assert!(!m.success && m.collisions > 0, "seed {seed}: {m:?}");
        let (m, _) = drive("doorway", weak_off_centre(false), "safety_limiter", seed);
        assert!(!m.success && m.collisions == 0, "seed {seed}: {m:?}");
        for policy in ["none", "safety_limiter"] {
            let (m, ep) = drive("doorway", weak_off_centre(true), policy, seed);
            assert!(
                m.success && m.collisions == 0,
                "{policy} seed {seed}: {m:?}"
            );
            // Within 0.04 of the signals it wants after the ~9 s drive (0.3 with
            // the identity inverse); under the limiter it learns on fewer ticks
            // (those it leaves alone), to within 0.1.
            let e = miss(&ep);
            let tol = if policy == "none" { 0.04 } else { 0.1 };
            assert!(e < tol, "{policy} seed {seed}: {e}");
        }
    }
}

#[test]
fn with_the_identity_map_adapting_changes_nothing_bit_for_bit() {
    for policy in ["none", "plan_assist+haptic+visual+safety_limiter"] {
        let run = |adapts| {
            let config = EpisodeConfig {
                seed: 3,
                driver: DriverParams {
                    adapts,
                    ..DriverParams::group("spastic").unwrap()
                },
                policy: Policy::parse(policy).unwrap(),
                ..EpisodeConfig::default()
            };
            let mut ep = Episode::new(&scenario("corridor"), config, table()).unwrap();
            assert!(ep.driver().adaptation().is_none());
            let mut out = StepOutput::default();
            let mut trace = Vec::new();
            for _ in 0..800 {
                let st = ep.step(&StepInput::default(), &mut out);
                trace.push((
                    out.pose,
                    out.joystick,
                    out.aim,
                    out.command,
                    out.intended_plan,
                ));
                if st.is_terminal() {
                    break;
                }
            }
            trace
        };
        assert_eq!(run(true), run(false), "{policy}");
    }
}
