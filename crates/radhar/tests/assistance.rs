//! The assistance pipeline through its real-time entry, `Assistance::update`, on
//! scans made up in the robot frame (no simulator).

mod common;

use common::table;

use radhar::assist::{
    AssistConfig, AssistError, AssistInput, AssistOutput, Assistance, Perception, Policy, ScanView,
    Status,
};
use radhar::control::LimitReason;
use radhar::geometry::Pose2;
use radhar::grid::Cloud;

/// Points of a wall across the robot's x axis at `x` [m], from y = −1.5 to 1.5 m.
fn wall(x: f32) -> (Vec<f32>, Vec<f32>) {
    (0..151).map(|k| (x, -1.5 + 0.02 * k as f32)).unzip()
}

fn cycle(
    a: &mut Assistance,
    t: f64,
    pts: &(Vec<f32>, Vec<f32>),
    velocity: [f64; 2],
    joystick: [f64; 2],
) -> (Status, AssistOutput) {
    let origin = Pose2::new(0.0, 0.0, 0.0);
    let scans = [Some(ScanView {
        t,
        cloud: Cloud {
            pose: origin,
            xs: &pts.0,
            ys: &pts.1,
        },
        beams: None,
    })];
    let input = AssistInput {
        perception: Perception {
            t,
            odom: origin,
            velocity,
            scans: &scans,
            people: &[],
            footprint: 0,
        },
        joystick,
    };
    let mut out = AssistOutput::default();
    let s = a.update(&input, &mut out);
    (s, out)
}

#[test]
fn a_free_command_passes_and_one_toward_a_wall_is_held_short_of_it() {
    let mut a = Assistance::new(table(), AssistConfig::default()).unwrap();
    let (s, out) = cycle(&mut a, 0.0, &(vec![], vec![]), [0.0; 2], [0.5, 0.0]);
    assert_eq!(s, Status::Assisting);
    assert!((out.command[0] - 0.5).abs() < 1e-9, "{:?}", out.command);
    assert_eq!(out.limit, Some(LimitReason::Free));
    assert_eq!(out.free_time.len(), table().len());
    // A wall 0.6 m ahead, across the whole grid's width: full ahead is slowed.
    let (s, out) = cycle(&mut a, 0.1, &wall(0.6), [0.0; 2], [1.0, 0.0]);
    assert_eq!(s, Status::Assisting);
    assert!(out.command[0] < 0.7, "{:?}", out.command);
    assert_ne!(out.limit, Some(LimitReason::Free));
}

#[test]
fn a_chair_still_moving_toward_a_wall_slows_on_its_own_curve_first() {
    // Reversing at 0.6 m/s toward a wall behind it, the driver pushes forward: the
    // chair cannot leave its curve at once, so the assistance slows it along that
    // curve (backward, at a speed that stops in time), not on the forward curve.
    let behind = wall(-1.0);
    let mut a = Assistance::new(table(), AssistConfig::default()).unwrap();
    let (_, still) = cycle(&mut a, 0.0, &behind, [0.0; 2], [0.5, 0.0]);
    assert!(
        still.command[0] > 0.4,
        "standing, forward is free: {:?}",
        still.command
    );
    let (_, moving) = cycle(&mut a, 0.1, &behind, [-0.6, 0.0], [0.5, 0.0]);
    assert!(
        moving.command[0] <= 0.0 && moving.command[0] > -0.6,
        "slows backward first: {:?}",
        moving.command
    );
    assert!(matches!(
        moving.limit,
        Some(LimitReason::Slowed | LimitReason::Blocked)
    ));
}

/// Points of a post across the robot's x axis at `x` [m], from y = −0.2 to 0.2 m.
fn post(x: f32) -> (Vec<f32>, Vec<f32>) {
    (0..21).map(|k| (x, -0.2 + 0.02 * k as f32)).unzip()
}

#[test]
fn the_haptic_stick_leads_the_hand_toward_the_deflected_command() {
    // A post straight ahead, the stick pushed full ahead: the limiter deflects the
    // command round the post, and the haptic stick pulls the hand the same way.
    let pts = post(0.7);
    let with = |policy: &str, follow: f64| {
        let mut config = AssistConfig {
            policy: Policy::parse(policy).unwrap(),
            ..AssistConfig::default()
        };
        config.haptic.follow = follow;
        let mut a = Assistance::new(table(), config).unwrap();
        cycle(&mut a, 0.0, &pts, [0.0; 2], [1.0, 0.0]).1
    };
    let limited = with("safety_limiter", 2.0);
    assert_eq!(limited.limit, Some(LimitReason::Deflected));
    assert!(limited.command[1] != 0.0, "{:?}", limited.command);
    let plain = with("haptic", 0.0);
    let pulled = with("haptic", 2.0);
    // The pull is the spring from the stick to where it would command the deflected
    // curve: the field's force plus 2 N per unit deflection toward it.
    let [v, _, w] = AssistConfig::default().limits;
    let target = [limited.command[0] / v, limited.command[1] / w];
    let want = [
        plain.force[0] + 2.0 * (target[0] - 1.0),
        plain.force[1] + 2.0 * target[1],
    ];
    let max = AssistConfig::default().haptic.max_force;
    assert!(want[0].hypot(want[1]) < max, "not clipped: {want:?}");
    for k in 0..2 {
        assert!(
            (pulled.force[k] - want[k]).abs() < 1e-9,
            "pull {:?}, want {want:?} (toward {target:?})",
            pulled.force
        );
    }
    // With the limiter as well, the stick and the chair go the same way.
    let both = with("haptic+safety_limiter", 2.0);
    assert_eq!(both.force, pulled.force);
    assert_eq!(both.command, limited.command);
}

#[test]
fn bad_input_is_refused_by_name_and_brakes() {
    let mut a = Assistance::new(table(), AssistConfig::default()).unwrap();
    let none = (vec![], vec![]);
    let (s, out) = cycle(&mut a, 1.0, &none, [0.0; 2], [0.5, 0.0]);
    assert_eq!(s, Status::Assisting);
    assert!(out.command[0] > 0.0);
    let (s, out) = cycle(&mut a, 0.5, &none, [0.0; 2], [0.5, 0.0]);
    assert_eq!(s, Status::InvalidInput);
    assert_eq!(out.command, [0.0, 0.0]);
    assert!(out.error.contains("backwards"), "{}", out.error);
    let (s, out) = cycle(&mut a, 2.0, &none, [f64::NAN, 0.0], [0.5, 0.0]);
    assert_eq!(s, Status::InvalidInput);
    assert!(out.error.contains("velocity"), "{}", out.error);
    let (s, out) = cycle(
        &mut a,
        2.0,
        &(vec![f32::NAN], vec![0.0]),
        [0.0; 2],
        [0.5, 0.0],
    );
    assert_eq!(s, Status::InvalidInput);
    assert!(out.error.contains("point 0"), "{}", out.error);
    let bad = AssistConfig {
        stale_after: -1.0,
        ..AssistConfig::default()
    };
    assert!(matches!(
        Assistance::new(table(), bad),
        Err(AssistError::Param(p)) if p.path == "stale_after" && p.value == "-1"
    ));
    // One bound for stale perception, the assistance's own, which an episode's
    // configuration checks through it: at most an hour.
    let late = AssistConfig {
        stale_after: 4000.0,
        ..AssistConfig::default()
    };
    assert!(matches!(
        Assistance::new(table(), late),
        Err(AssistError::Param(p)) if p.path == "stale_after" && p.allowed.contains("3600")
    ));
}

#[test]
fn a_chair_set_down_15_mm_in_front_of_a_wall_is_not_held_there_for_good() {
    // The footprint's front edge is at x = 0.30 m: a wall at 0.315 m lies within the
    // table's margin, so every path of the set (backward and on the spot too) is
    // blocked at once. The plain limiter holds the chair against any push; the
    // release from contact lets it back away, slowly.
    let pts = wall(0.315);
    let plain = AssistConfig {
        escape: radhar::assist::Escape {
            speed: 0.0,
            rate: 0.0,
            ..Default::default()
        },
        ..AssistConfig::default()
    };
    let mut held = Assistance::new(table(), plain).unwrap();
    let (_, out) = cycle(&mut held, 0.0, &pts, [0.0; 2], [-0.5, 0.0]);
    assert!(
        out.free_time.iter().all(|&t| t == 0.0),
        "every path blocked"
    );
    assert_eq!(out.command, [0.0, 0.0]);
    assert_eq!(out.limit, Some(LimitReason::Blocked));

    let mut a = Assistance::new(table(), AssistConfig::default()).unwrap();
    let esc = a.config().escape;
    let (_, back) = cycle(&mut a, 0.0, &pts, [0.0; 2], [-0.5, 0.0]);
    assert_eq!(back.limit, Some(LimitReason::Escaped), "{back:?}");
    assert!(back.command[0] < 0.0 && back.command[0] >= -esc.speed - 1e-12);
    // A chair still moving (braking toward the wall) is not released: it stops first.
    let mut moving = Assistance::new(table(), AssistConfig::default()).unwrap();
    let (_, braking) = cycle(&mut moving, 0.0, &pts, [0.2, 0.0], [-0.5, 0.0]);
    assert_ne!(braking.limit, Some(LimitReason::Escaped), "{braking:?}");
    // Forward into the wall: held (its slowest creep, an eighth of 0.15 m/s, needs
    // 4 mm to stop: more than the 2 mm of `slack`).
    let (_, fwd) = cycle(&mut a, 0.01, &pts, [0.0; 2], [0.5, 0.0]);
    assert_eq!(fwd.command, [0.0, 0.0]);
    assert_eq!(fwd.limit, Some(LimitReason::Blocked));
    // A wall the scanners no longer see is only remembered, carried along by the
    // odometry with its drift: the escape does not measure millimetres against it, so
    // the chair stays held (by the table's conservative cells) however it pushes.
    let mut blind = Assistance::new(table(), AssistConfig::default()).unwrap();
    cycle(&mut blind, 0.0, &pts, [0.2, 0.0], [-0.5, 0.0]);
    let (_, out) = cycle(&mut blind, 0.01, &(vec![], vec![]), [0.0; 2], [-0.5, 0.0]);
    assert!(!blind.memory().is_empty(), "the wall is remembered");
    assert_eq!(out.limit, Some(LimitReason::Blocked), "{out:?}");
    assert_eq!(out.command, [0.0, 0.0]);
}
