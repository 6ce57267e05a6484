//! Closed-loop episodes on the built-in scenarios: determinism bit for bit, refused
//! input, stale perception, posture and collision counting.

mod common;
use common::{scenario, table};

use radhar::sim::{
    DriverParams, Episode, EpisodeConfig, ScannerParams, Scenario, Status, StepInput, StepOutput,
};

fn run(s: &Scenario, config: EpisodeConfig, max_ticks: usize) -> (Vec<StepOutput>, Episode) {
    let mut ep = Episode::new(s, config, table()).unwrap();
    let mut outs = Vec::new();
    let mut out = StepOutput::default();
    for _ in 0..max_ticks {
        let st = ep.step(&StepInput::default(), &mut out);
        outs.push(out.clone());
        if st.is_terminal() {
            break;
        }
    }
    (outs, ep)
}

#[test]
fn every_built_in_scenario_loads_and_the_expert_reaches_the_elevator() {
    for name in ["elevator", "doorway", "corridor", "docking", "home_tour"] {
        let s = scenario(name);
        assert_eq!(s.name, name);
        assert!(!s.goals.is_empty() && s.time_limit > 0.0);
    }
    let (outs, ep) = run(&scenario("elevator"), EpisodeConfig::default(), 6000);
    let m = ep.metrics();
    assert!(m.success && m.collisions == 0, "{m:?}");
    // Entered backwards, as in the paper.
    let last = outs.last().unwrap();
    assert!(
        outs[outs.len() - 20].velocity[0] < 0.0,
        "{:?}",
        last.velocity
    );
    assert!(last.pose.x < 0.0, "inside the cabin: {:?}", last.pose);
}

#[test]
fn runs_are_deterministic_bit_for_bit() {
    let s = scenario("corridor");
    let cfg = |seed| EpisodeConfig {
        seed,
        ..EpisodeConfig::default()
    };
    let (a, _) = run(&s, cfg(7), 600);
    let (b, _) = run(&s, cfg(7), 600);
    let (c, _) = run(&s, cfg(8), 600);
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.pose, y.pose);
        assert_eq!(x.odom, y.odom);
        assert_eq!(x.free_time, y.free_time);
        assert_eq!(x.joystick, y.joystick);
    }
    assert!(
        a.iter().zip(&c).any(|(x, y)| x.odom != y.odom),
        "another seed differs"
    );
}

/// A restart shares the navigation fields its episode built (one per goal reached),
/// and must drive exactly as a new episode does: the fields carry no state.
#[test]
fn a_restarted_episode_drives_as_a_new_one_bit_for_bit() {
    let s = scenario("home_tour");
    let cfg = EpisodeConfig {
        seed: 4,
        ..EpisodeConfig::default()
    };
    // Far enough for the first run to build the fields of later goals too.
    let ticks = 4000;
    let (first, ep) = run(&s, cfg.clone(), ticks);
    let goals = first
        .iter()
        .flat_map(|o| &o.events)
        .filter(|e| e.kind == "goal")
        .count();
    assert!(
        goals >= 2,
        "the first run passes {goals} goals, not several"
    );
    let (fresh, _) = run(&s, cfg, ticks);
    let mut again = ep.restarted();
    let mut out = StepOutput::default();
    for (k, want) in fresh.iter().enumerate() {
        let st = again.step(&StepInput::default(), &mut out);
        assert_eq!(out.pose, want.pose, "tick {k}");
        assert_eq!(out.joystick, want.joystick, "tick {k}");
        assert_eq!(out.free_time, want.free_time, "tick {k}");
        assert_eq!(out.intended_plan, want.intended_plan, "tick {k}");
        if st.is_terminal() {
            assert_eq!(k + 1, fresh.len());
        }
    }
}

#[test]
fn profiling_times_every_phase_across_restarts_and_is_off_by_default() {
    let s = scenario("corridor");
    let mut ep = Episode::new(&s, EpisodeConfig::default(), table()).unwrap();
    let mut out = StepOutput::default();
    ep.step(&StepInput::default(), &mut out);
    assert_eq!(ep.phase_times(), None);
    ep.set_profiling(true);
    let t0 = std::time::Instant::now();
    for _ in 0..200 {
        ep.step(&StepInput::default(), &mut out);
    }
    let mut ep = ep.restarted();
    for _ in 0..100 {
        ep.step(&StepInput::default(), &mut out);
    }
    let wall = t0.elapsed().as_secs_f64();
    let p = ep.phase_times().expect("profiling is on");
    assert_eq!(p.ticks, 300, "both episodes' ticks");
    let phases = [
        ("scanners", p.scanners),
        ("local_grid", p.local_grid),
        ("query", p.query),
        ("driver_and_control", p.driver_and_control),
        ("motion", p.motion),
    ];
    for (name, t) in phases {
        assert!(t > 0.0, "{name}: {t}");
    }
    let sum: f64 = phases.iter().map(|x| x.1).sum();
    assert!(
        sum <= wall,
        "the phases lie inside the stepping: {sum} > {wall}"
    );
    ep.set_profiling(false);
    assert_eq!(ep.phase_times(), None);
}

#[test]
fn non_finite_or_out_of_range_input_is_refused_and_nothing_integrated() {
    let mut ep = Episode::new(&scenario("doorway"), EpisodeConfig::default(), table()).unwrap();
    let mut out = StepOutput::default();
    ep.step(&StepInput::default(), &mut out);
    let (t, pose) = (ep.time(), ep.chair().pose);
    for input in [
        StepInput {
            joystick: Some([f64::NAN, 0.0]),
            command: None,
            meant_plan: None,
        },
        StepInput {
            joystick: Some([1.5, 0.0]),
            command: None,
            meant_plan: None,
        },
        StepInput {
            joystick: None,
            command: Some([0.2, f64::INFINITY]),
            meant_plan: None,
        },
    ] {
        assert_eq!(ep.step(&input, &mut out), Status::InvalidInput);
        assert_eq!((ep.time(), ep.chair().pose), (t, pose));
    }
}

#[test]
fn a_silent_scanner_makes_perception_stale() {
    let scanners = vec![ScannerParams {
        fails_at: Some(0.3),
        ..ScannerParams::radhar_three().remove(0)
    }];
    let cfg = EpisodeConfig {
        scanners,
        ..EpisodeConfig::default()
    };
    let (outs, _) = run(&scenario("doorway"), cfg, 150);
    assert!(!outs[50].perception_stale);
    assert!(outs[149].perception_stale);
    assert!(outs
        .iter()
        .flat_map(|o| &o.events)
        .any(|e| e.kind == "stale_perception"));
}

#[test]
fn the_arm_out_of_the_chair_does_not_pass_a_door_the_chair_passes() {
    // A door 0.80 m wide straight ahead: the chair (0.66 m) fits, the arm (out to
    // y = 0.45 m on the left) does not.
    let text = "radhar_scenario: 1\nname: narrow door\nworld:\n  bounds: [-1.5, -2, 5, 2]\n  \
                boxes: [{centre: [2, 1.2], size: [0.1, 1.6]}, {centre: [2, -1.2], size: [0.1, 1.6]}]\n\
                start: [0, 0, 0]\ngoals: [{pose: [4, 0, 0]}]\ntime_limit: 10\n";
    let s = Scenario::parse(text, "door.yaml".as_ref()).unwrap();
    for (arm, contact) in [(false, false), (true, true)] {
        let driver = DriverParams {
            arm_out: if arm { vec![[0.0, 100.0]] } else { Vec::new() },
            ..DriverParams::default()
        };
        let cfg = EpisodeConfig {
            driver,
            stop_on_collision: false,
            ..EpisodeConfig::default()
        };
        let mut ep = Episode::new(&s, cfg, table()).unwrap();
        let mut out = StepOutput::default();
        let push = StepInput {
            joystick: Some([0.5, 0.0]),
            command: None,
            meant_plan: None,
        };
        for _ in 0..800 {
            ep.step(&push, &mut out);
        }
        assert_eq!(ep.metrics().collisions > 0, contact, "arm out: {arm}");
        assert!(ep.chair().pose.x > 2.5, "went on through the door");
    }
}

/// Every kernel path (collision query, ray walk, cell binning) drives the same
/// episode, bit for bit: a policy on, people walking, 15 s of the corridor.
#[test]
fn every_kernel_path_drives_the_same_episode() {
    use radhar::kernel;
    let s = scenario("corridor");
    let cfg = EpisodeConfig {
        seed: 3,
        ..EpisodeConfig::default()
    };
    let mut runs = Vec::new();
    for k in kernel::available() {
        kernel::set_active(k).unwrap();
        let (outs, ep) = run(&s, cfg.clone(), 1500);
        // Debug prints every float exactly (the shortest form that reads back).
        runs.push((k, format!("{outs:?}"), format!("{:?}", ep.metrics())));
    }
    kernel::set_active(kernel::best()).unwrap();
    let (k0, outs0, m0) = &runs[0];
    for (k, outs, m) in &runs[1..] {
        assert!(outs == outs0, "{k} drives another episode than {k0}");
        assert_eq!(m, m0, "{k} vs {k0}");
    }
}

#[test]
fn an_outside_driver_is_scored_against_the_plan_it_says_it_means() {
    let config = EpisodeConfig {
        score_recognition_hz: 10.0,
        ..EpisodeConfig::default()
    };
    let mut ep = Episode::new(&scenario("doorway"), config.clone(), table()).unwrap();
    // Slowly straight ahead, meaning the plan nearest to that command.
    let k = ep.nearest_plan([0.4, 0.0]).unwrap();
    let p = ep.table().paths().paths()[k];
    assert!((p.v - 0.4).abs() < 0.15 && p.omega.abs() < 0.1, "{p:?}");
    let mut out = StepOutput::default();
    let says = StepInput {
        joystick: Some([0.4 / config.chair.v_max, 0.0]),
        command: None,
        meant_plan: Some(k),
    };
    for _ in 0..300 {
        ep.step(&says, &mut out);
    }
    assert_eq!(out.intended_plan, k as i32);
    let m = ep.metrics();
    assert_eq!(
        (m.recognition_ticks, m.recognition_unscored),
        (Some(30), Some(0))
    );
    assert!(m.recognition_top1_within.unwrap() > 0.5, "{m:?}");
    // Saying nothing: every update unscored, no score at all.
    let mut ep = Episode::new(&scenario("doorway"), config, table()).unwrap();
    let silent = StepInput {
        meant_plan: None,
        ..says
    };
    for _ in 0..300 {
        ep.step(&silent, &mut out);
    }
    assert_eq!(out.intended_plan, -1);
    let m = ep.metrics();
    assert_eq!(
        (m.recognition_ticks, m.recognition_unscored),
        (Some(0), Some(30))
    );
    assert_eq!(
        (m.recognition_top1, m.recognition_top1_within),
        (None, None)
    );
    // A plan that is not one is refused.
    let bad = StepInput {
        meant_plan: Some(ep.table().len()),
        ..says
    };
    assert_eq!(ep.step(&bad, &mut out), Status::InvalidInput);
}
