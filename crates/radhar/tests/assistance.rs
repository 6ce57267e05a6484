//! The assistance pipeline through its real-time entry, `Assistance::update`, on
//! scans made up in the robot frame (no simulator).

mod common;

use common::table;

use radhar::assist::{
    AssistConfig, AssistError, AssistInput, AssistOutput, Assistance, Perception, ScanView, Status,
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
        Err(AssistError::Config(m)) if m.contains("stale_after")
    ));
}
