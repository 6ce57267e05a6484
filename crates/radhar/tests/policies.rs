//! The shared-control policies in closed-loop episodes: names, the haptic stick held
//! by the driver's hand, the visual-guidance screen, people as timed obstacles, the
//! autonomy per driver, and the metrics and trajectory an episode keeps.

mod common;
use common::{scenario, table};

use radhar::assist::Escape;
use radhar::collision::QueryScratch;
use radhar::control::Deflection;
use radhar::sim::{
    DriverParams, Episode, EpisodeConfig, PlanAssist, Policy, StepInput, StepOutput,
    TRAJECTORY_PERIOD,
};

fn config(policy: &str, driver: &str) -> EpisodeConfig {
    EpisodeConfig {
        policy: Policy::parse(policy).unwrap(),
        driver: DriverParams::group(driver).unwrap(),
        ..Default::default()
    }
}

#[test]
fn policy_names_combine_components_and_refuse_unknown_ones() {
    for name in [
        "none",
        "safety_limiter",
        "plan_assist",
        "haptic",
        "visual",
        "haptic+safety_limiter",
        "plan_assist+haptic+visual+safety_limiter",
    ] {
        assert_eq!(Policy::parse(name).unwrap().name(), name);
    }
    let p = Policy::parse("safety_limiter + haptic").unwrap();
    assert_eq!(p.name(), "haptic+safety_limiter");
    assert!(p.limits() && p.haptic && !p.visual);
    assert!(
        Policy::PLAN_ASSIST.limits(),
        "plan assist always ends in the limiter"
    );
    let e = Policy::parse("haptic+telepathy").unwrap_err();
    assert!(e.contains("telepathy"), "{e}");
    assert!(Policy::parse("haptic+haptic")
        .unwrap_err()
        .contains("twice"));
    let json: EpisodeConfig = serde_json::from_str(r#"{"policy": "visual+haptic"}"#).unwrap();
    assert_eq!(json.policy.name(), "haptic+visual");
    assert!(serde_json::from_str::<EpisodeConfig>(r#"{"policy": "autopilot"}"#).is_err());
}

#[test]
fn the_haptic_motor_moves_the_stick_off_the_aim_and_the_hand_holds_it() {
    let mut ep = Episode::new(&scenario("doorway"), config("haptic", "expert"), table()).unwrap();
    let mut out = StepOutput::default();
    let (mut pushed, mut off) = (0, 0.0f64);
    let p = ep.config().joystick;
    while !ep.step(&StepInput::default(), &mut out).is_terminal() {
        let f = out.guidance_force[0].hypot(out.guidance_force[1]);
        assert!(f <= ep.config().haptic.max_force + 1e-9);
        assert!(out.hand_force.is_finite() && out.hand_force >= 0.0);
        if f > 0.2 {
            pushed += 1;
            let d = (out.joystick[0] - out.aim[0]).hypot(out.joystick[1] - out.aim[1]);
            off = off.max(d);
        }
    }
    assert!(pushed > 50, "the guidance pushed on {pushed} ticks");
    // 2.5 N against the centring spring and the hand's grip moves the stick at most
    // (1 + compliance) · F / ((k_stick + k_hand) · travel), plus the stick's dynamics.
    let d = &ep.config().driver;
    let bound = (1.0 + d.compliance) * 2.5 / ((p.stiffness + d.hand_stiffness) * p.travel);
    assert!(
        off > 0.02 && off < 1.5 * bound,
        "off aim by {off} (bound {bound})"
    );
    let m = ep.metrics();
    assert!(m.guidance_force > 0.0 && m.interventions >= 1 && m.disagreement > 0.0);
    assert!(m.recognition_top1.is_none());
    // Without the motor the hand only holds the stick where it aims.
    let mut plain = Episode::new(&scenario("doorway"), config("none", "expert"), table()).unwrap();
    while !plain.step(&StepInput::default(), &mut out).is_terminal() {
        assert_eq!(out.joystick, out.aim);
        assert_eq!(out.guidance_force, [0.0, 0.0]);
    }
    let m = plain.metrics();
    assert!(m.effort > 0.0 && m.disagreement == 0.0 && m.interventions == 0);
}

#[test]
fn the_screen_shows_the_driver_what_is_behind_it() {
    // Backing into the elevator without looking back: the driver sees nothing behind
    // the chair, the screen shows the door posts.
    let mut blind = DriverParams::group("no_look_back").unwrap();
    blind.screen_noise = 0.0;
    let make = |policy: &str| {
        let c = EpisodeConfig {
            driver: blind.clone(),
            ..config(policy, "expert")
        };
        Episode::new(&scenario("elevator"), c, table()).unwrap()
    };
    let (mut seen, mut shown) = (make("none"), make("visual"));
    let mut out = StepOutput::default();
    seen.step(&StepInput::default(), &mut out);
    shown.step(&StepInput::default(), &mut out);
    let (a, b) = (seen.driver_free_time(), shown.driver_free_time());
    assert!(
        a.iter().zip(b).all(|(x, y)| y <= x),
        "the screen only adds obstacles"
    );
    let paths = table().paths().clone();
    let shorter = paths
        .paths()
        .iter()
        .enumerate()
        .filter(|(k, p)| p.v < 0.0 && b[*k] < a[*k] - 0.5)
        .count();
    assert!(
        shorter > 10,
        "{shorter} reverse paths shortened by the screen"
    );
}

#[test]
fn walking_people_block_the_paths_they_are_predicted_on() {
    let mut ep = Episode::new(
        &scenario("corridor"),
        config("safety_limiter", "expert"),
        table(),
    )
    .unwrap();
    let mut out = StepOutput::default();
    let mut scratch = QueryScratch::default();
    let (mut ticks, mut shortened) = (0, 0);
    let horizon = ep.config().prediction.horizon as f32;
    while !ep.step(&StepInput::default(), &mut out).is_terminal() && ep.time() < 20.0 {
        let timed = ep.predicted_cells();
        if timed.is_empty() {
            continue;
        }
        ticks += 1;
        assert!(timed
            .iter()
            .all(|c| c.t0 >= 0.0 && c.t1 > c.t0 && c.t1 <= horizon));
        // The same grid without the predictions: never shorter, sometimes longer.
        let mut plain = ep.local_grid().clone();
        plain.set_timed(&[]).unwrap();
        let mut free = vec![0.0f32; ep.table().len()];
        ep.table()
            .query(&plain, 0, &mut scratch, &mut free)
            .unwrap();
        assert!(out.free_time.iter().zip(&free).all(|(a, b)| a <= b));
        if out.free_time.iter().zip(&free).any(|(a, b)| *a < b - 0.2) {
            shortened += 1;
        }
    }
    assert!(ticks > 100, "people predicted on {ticks} ticks");
    assert!(
        shortened > 20,
        "paths shortened by predictions on {shortened} ticks"
    );
    // Switched off while people are predicted: none are left over.
    assert!(!ep.predicted_cells().is_empty() || ep.status().is_terminal());
    ep.set_policy(Policy::NONE).unwrap();
    ep.step(&StepInput::default(), &mut out);
    assert!(ep.predicted_cells().is_empty() && ep.local_grid().timed().is_empty());
    // Policy none checks the scans only.
    let mut none = Episode::new(&scenario("corridor"), config("none", "expert"), table()).unwrap();
    for _ in 0..500 {
        none.step(&StepInput::default(), &mut out);
        assert!(none.predicted_cells().is_empty());
    }
}

#[test]
fn autonomy_is_set_per_driver_and_recognition_is_scored() {
    let a = PlanAssist::default();
    assert!(a.autonomy_for("expert") < a.autonomy_for("no_left_turn"));
    assert_eq!(a.autonomy_for("someone new"), radhar::sim::DEFAULT_AUTONOMY);
    let all = PlanAssist {
        autonomy: Some(0.9),
        ..PlanAssist::default()
    };
    assert_eq!(all.autonomy_for("expert"), 0.9);
    let mut c = config("plan_assist", "expert");
    c.assist.levels.insert("expert".into(), 1.5);
    assert!(Episode::new(&scenario("doorway"), c, table()).is_err());

    let mut ep = Episode::new(
        &scenario("doorway"),
        config("plan_assist", "expert"),
        table(),
    )
    .unwrap();
    let mut out = StepOutput::default();
    while !ep.step(&StepInput::default(), &mut out).is_terminal() {}
    let m = ep.metrics();
    let (top1, mass) = (m.recognition_top1.unwrap(), m.recognition_mass.unwrap());
    assert!(
        top1 > 0.0 && top1 <= 1.0 && mass > 0.0 && mass <= 1.0,
        "{m:?}"
    );
}

#[test]
fn the_trajectory_is_kept_every_tenth_of_a_second() {
    let mut ep = Episode::new(&scenario("doorway"), config("none", "expert"), table()).unwrap();
    let mut out = StepOutput::default();
    while !ep.step(&StepInput::default(), &mut out).is_terminal() {}
    let tr = ep.trajectory();
    let s = &scenario("doorway").start;
    assert_eq!(tr[0], [0.0, s.x, s.y, s.theta]);
    for w in tr.windows(2).take(tr.len() - 2) {
        assert!((w[1][0] - w[0][0] - TRAJECTORY_PERIOD).abs() < 1e-9);
    }
    let end = tr[tr.len() - 1];
    assert_eq!(end, [out.t, out.pose.x, out.pose.y, out.pose.theta]);
}

#[test]
fn bad_reaction_settings_are_refused_by_name() {
    let bad = |f: fn(&mut EpisodeConfig), what: &str| {
        let mut c = config("haptic", "expert");
        f(&mut c);
        let e = Episode::new(&scenario("doorway"), c, table())
            .err()
            .unwrap();
        assert!(e.to_string().contains(what), "{e}");
    };
    bad(|c| c.driver.compliance = 1.5, "driver.compliance");
    bad(|c| c.driver.hand_stiffness = 1e6, "hand_stiffness");
    bad(|c| c.driver.screen_rate = 0.0, "driver.screen_rate");
    bad(|c| c.driver.blind_drift = f64::NAN, "driver.blind_drift");
    bad(|c| c.haptic.spread = 0.0, "haptic.");
    bad(|c| c.screen.sectors = 0, "screen.sectors");
    bad(|c| c.prediction.window = 0.0, "prediction.window");
}

#[test]
fn every_policy_together_is_deterministic_bit_for_bit() {
    let run = || {
        let mut c = config("plan_assist+haptic+visual+safety_limiter", "no_look_back");
        c.seed = 7;
        let mut ep = Episode::new(&scenario("corridor"), c, table()).unwrap();
        let mut out = StepOutput::default();
        let mut ticks = Vec::new();
        while !ep.step(&StepInput::default(), &mut out).is_terminal() && ep.time() < 15.0 {
            ticks.push((
                out.joystick,
                out.command,
                out.guidance_force,
                out.hand_force,
            ));
        }
        (
            ticks,
            ep.trajectory().to_vec(),
            format!("{:?}", ep.metrics()),
        )
    };
    let (a, b) = (run(), run());
    assert!(a.0.len() > 100);
    assert_eq!(a, b);
}

#[test]
fn a_broken_joystick_signal_under_a_policy_brakes_the_chair_and_says_why() {
    for policy in ["safety_limiter", "haptic", "visual"] {
        let mut ep = Episode::new(&scenario("doorway"), config(policy, "expert"), table()).unwrap();
        let mut out = StepOutput::default();
        let push = StepInput {
            joystick: Some([1.0, 0.0]),
            command: None,
            meant_plan: None,
        };
        for _ in 0..150 {
            ep.step(&push, &mut out);
        }
        let v0 = ep.chair().v;
        assert!(v0 > 0.5, "{policy}: driving at {v0}");
        let mut stops = Vec::new();
        let mut speeds = Vec::new();
        for k in 0..200 {
            let bad = [f64::NAN, 0.0];
            let input = StepInput {
                joystick: Some(if k % 2 == 0 { bad } else { [3.0, 0.0] }),
                command: None,
                meant_plan: None,
            };
            let st = ep.step(&input, &mut out);
            assert!(!matches!(st, radhar::sim::Status::InvalidInput));
            stops.extend(
                out.events
                    .iter()
                    .filter(|e| e.kind == "assistance_stop")
                    .cloned(),
            );
            speeds.push(ep.chair().v);
            if st.is_terminal() {
                break;
            }
        }
        assert_eq!(stops.len(), 1, "{policy}: {stops:?}");
        assert_eq!(stops[0].detail, "invalid joystick signal");
        // It slows tick by tick within the chair's braking, to a stop.
        let decel = ep.config().chair.decel;
        let dt = 1.0 / ep.config().tick_hz;
        assert!(speeds
            .windows(2)
            .all(|w| w[1] <= w[0] + 1e-9 && w[0] - w[1] <= decel * dt + 1e-9));
        // (The motors' first-order response takes the last mm/s away exponentially.)
        assert!(speeds.last().unwrap().abs() < 1e-3, "{policy}: {speeds:?}");
    }
    // Without a policy the signal is refused, as before.
    let mut ep = Episode::new(&scenario("doorway"), config("none", "expert"), table()).unwrap();
    let input = StepInput {
        joystick: Some([f64::NAN, 0.0]),
        command: None,
        meant_plan: None,
    };
    assert_eq!(
        ep.step(&input, &mut StepOutput::default()),
        radhar::sim::Status::InvalidInput
    );
}

#[test]
fn a_driver_held_by_the_limiter_tries_other_ways_then_backs_off() {
    // The expert drives its front corner to a few cm of the doorway's post, where the
    // plain limiter (no deflection, no release from contact) lets no forward curve
    // through: it gives up curve after curve, then backs off and comes again.
    let plain = EpisodeConfig {
        deflection: Deflection {
            reach: 0.0,
            ..Deflection::default()
        },
        escape: Escape {
            speed: 0.0,
            rate: 0.0,
            ..Escape::default()
        },
        ..config("safety_limiter", "expert")
    };
    let mut ep = Episode::new(&scenario("doorway"), plain, table()).unwrap();
    let mut out = StepOutput::default();
    let (mut held_from, mut plans_while_held) = (None, Vec::new());
    let mut backed_off_at = None;
    while !ep.step(&StepInput::default(), &mut out).is_terminal() && ep.time() < 20.0 {
        let pushing = out.user_command[0].abs() > 0.1;
        if pushing && out.command == [0.0, 0.0] {
            held_from.get_or_insert(out.t);
            if plans_while_held.last() != Some(&out.intended_plan) {
                plans_while_held.push(out.intended_plan);
            }
        }
        if held_from.is_some() && out.velocity[0] < -0.1 {
            backed_off_at = Some(out.t);
            break;
        }
    }
    let held = held_from.expect("the limiter held the chair at the post");
    assert!(plans_while_held.len() >= 3, "{plans_while_held:?}");
    let back = backed_off_at.expect("it backed off");
    let p = &ep.config().driver;
    assert!(
        back - held >= 3.0 * p.held_patience - 0.5,
        "held at {held}, backed at {back}"
    );
}

#[test]
fn the_deflection_takes_the_expert_through_the_door_the_plain_limiter_holds_it_at() {
    // The same drives with the limiter's default deflection: it steers the command
    // onto a free curve past the post instead of stopping it, so the expert gets
    // through without colliding, held for a fraction of the time that the plain
    // limiter (no deflection, no release from contact) holds it.
    let drive = |seed: u64, reach: f64| {
        let c = EpisodeConfig {
            seed,
            deflection: Deflection {
                reach,
                ..Deflection::default()
            },
            escape: if reach > 0.0 {
                Escape::default()
            } else {
                Escape {
                    speed: 0.0,
                    rate: 0.0,
                    ..Escape::default()
                }
            },
            ..config("safety_limiter", "expert")
        };
        let mut ep = Episode::new(&scenario("doorway"), c, table()).unwrap();
        let mut out = StepOutput::default();
        let (mut held, mut deflected) = (0u32, 0u32);
        while !ep.step(&StepInput::default(), &mut out).is_terminal() {
            if out.user_command[0].abs() > 0.1 && out.command == [0.0, 0.0] {
                held += 1;
            }
            let (u, c) = (out.user_command, out.command);
            if c[0] > 0.05 && (c[1] / c[0] - u[1] / u[0].max(1e-9)).abs() > 0.05 {
                deflected += 1;
            }
        }
        (ep.metrics(), held, deflected)
    };
    for seed in [0, 1] {
        let (m, held, deflected) = drive(seed, Deflection::default().reach);
        let (_, held_plain, _) = drive(seed, 0.0);
        assert!(m.success && m.collisions == 0, "seed {seed}: {m:?}");
        assert!(
            held * 3 < held_plain,
            "seed {seed}: held {held} ticks, {held_plain} without deflection"
        );
        assert!(deflected > 0, "seed {seed}: the deflection never acted");
    }
}

#[test]
fn the_scoring_filter_scores_every_policy_and_does_not_act() {
    for policy in ["none", "haptic", "plan_assist"] {
        let run = |hz: f64| {
            let c = EpisodeConfig {
                score_recognition_hz: hz,
                ..config(policy, "tremor")
            };
            let mut ep = Episode::new(&scenario("doorway"), c, table()).unwrap();
            let mut out = StepOutput::default();
            while !ep.step(&StepInput::default(), &mut out).is_terminal() && ep.time() < 12.0 {}
            (ep.trajectory().to_vec(), ep.metrics())
        };
        let (plain, m0) = run(0.0);
        let (scored, m1) = run(10.0);
        assert_eq!(plain, scored, "{policy}: the scorer changed the drive");
        assert_eq!(m0.recognition_top1.is_some(), policy == "plan_assist");
        let (top1, mass) = (m1.recognition_top1.unwrap(), m1.recognition_mass.unwrap());
        assert!(
            (0.0..=1.0).contains(&top1) && mass > 0.0 && mass <= 1.0,
            "{policy}: {m1:?}"
        );
    }
    let c = EpisodeConfig {
        score_recognition_hz: 1000.0,
        ..EpisodeConfig::default()
    };
    let e = Episode::new(&scenario("doorway"), c, table())
        .err()
        .unwrap();
    assert!(e.to_string().contains("score_recognition_hz"), "{e}");
}
