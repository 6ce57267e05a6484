//! Every numeric leaf of the episode configuration, and of every built-in driver
//! group, set to NaN, ±inf, −1, 0 and 1e12 (issue 18): each configuration is either
//! refused with an error that names the leaf's path, or accepted and runs, every
//! component on; none panics. Then random configurations, two leaves at a time.

use std::sync::Arc;

use radhar::collision::CollisionTable;
use radhar::geometry::Footprint;
use radhar::grid::GridSpec;
use radhar::paths::PathSet;
use radhar::sim::{
    DriverParams, Episode, EpisodeConfig, Scenario, SimError, StepInput, StepOutput, DRIVER_GROUPS,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_yaml_ng::Value;

const VALUES: [f64; 6] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1.0, 0.0, 1e12];

/// A small room with a walking person, so that the prediction and the memory work.
fn scenario() -> Scenario {
    let text = "radhar_scenario: 1\nname: room\nworld: {bounds: [-2, -2, 5, 2]}\n\
                start: [0, 0, 0]\ngoals: [{pose: [3, 0, 0]}, {pose: [0, 0, 0]}]\n\
                success: all_goals\ntime_limit: 20\n\
                people: [{waypoints: [[3, 1.5], [3, -1.5]], speed: 0.8}]\n";
    Scenario::parse(text, "room.yaml".as_ref()).unwrap()
}

fn table() -> Arc<CollisionTable> {
    Arc::new(
        CollisionTable::build(
            &PathSet::paper_200(),
            &[
                Footprint::wheelchair(),
                Footprint::wheelchair_arm_out_left(),
            ],
            &GridSpec::paper(),
        )
        .unwrap(),
    )
}

/// Every number (and every unset optional number) of `v`, by its path as serde
/// names it (`scanners[0].fov`).
fn numeric_leaves(v: &Value, path: String, out: &mut Vec<String>) {
    match v {
        Value::Number(_) | Value::Null => out.push(path),
        Value::Sequence(items) => {
            for (k, item) in items.iter().enumerate() {
                numeric_leaves(item, format!("{path}[{k}]"), out);
            }
        }
        Value::Mapping(m) => {
            for (key, item) in m {
                let key = key.as_str().unwrap();
                let p = if path.is_empty() {
                    key.to_string()
                } else {
                    format!("{path}.{key}")
                };
                numeric_leaves(item, p, out);
            }
        }
        _ => {}
    }
}

/// `root` with the leaf at `path` replaced by `x`.
fn with_leaf(root: &Value, path: &str, x: f64) -> Value {
    let mut v = root.clone();
    let mut at = &mut v;
    for part in path.split('.') {
        let (key, indices) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        at = at.get_mut(key).unwrap();
        for k in indices
            .split(['[', ']'])
            .filter(|s| !s.is_empty())
            .map(|s| s.parse::<usize>().unwrap())
        {
            at = at.get_mut(k).unwrap();
        }
    }
    *at = Value::from(x);
    v
}

/// Whether `e` names `path`: its parameter error's path, or, for a rule between
/// fields (`range_max` above `range_min`, the hand's step against `tick_hz`), the
/// other field's path with this one named in what is allowed; any other refusal in
/// its message.
fn names(e: &SimError, path: &str) -> bool {
    let leaf = path.rsplit('.').next().unwrap_or(path);
    match e {
        SimError::Param(p) => p.path == path || p.allowed.contains(leaf),
        other => other.to_string().contains(path),
    }
}

/// Runs one configuration: refused naming `path`, or accepted and stepped.
fn try_config(
    s: &Scenario,
    table: &Arc<CollisionTable>,
    root: &Value,
    path: &str,
    x: f64,
) -> Result<bool, String> {
    let v = with_leaf(root, path, x);
    let config: EpisodeConfig = match from_value(v) {
        Ok(c) => c,
        // Refused by its type (a negative count, a float where an integer goes).
        Err(e) if e.path().to_string() == path => return Ok(false),
        Err(e) => return Err(format!("{path} = {x}: refused at {}: {e}", e.path())),
    };
    match Episode::new(s, config, table.clone()) {
        Err(e) if names(&e, path) => Ok(false),
        Err(e) => Err(format!("{path} = {x}: refused without naming it: {e}")),
        Ok(mut ep) => {
            let mut out = StepOutput::default();
            for _ in 0..30 {
                if ep.step(&StepInput::default(), &mut out).is_terminal() {
                    break;
                }
            }
            let _ = ep.metrics();
            let _ = ep.restarted();
            Ok(true)
        }
    }
}

fn base(driver: DriverParams) -> Value {
    let config = EpisodeConfig {
        policy: radhar::sim::Policy::parse("plan_assist+haptic+visual+safety_limiter").unwrap(),
        score_recognition_hz: 10.0,
        driver,
        ..EpisodeConfig::default()
    };
    to_value(&config)
}

/// The configuration as plain data, enums as maps of one key (as JSON and Python
/// write them: `kind: {parametric: {...}}`).
fn to_value(config: &EpisodeConfig) -> Value {
    serde_yaml_ng::with::singleton_map_recursive::serialize(
        config,
        serde_yaml_ng::value::Serializer,
    )
    .unwrap()
}

/// [`to_value`]'s inverse, with the path of a refused field.
fn from_value(v: Value) -> Result<EpisodeConfig, serde_path_to_error::Error<serde_yaml_ng::Error>> {
    let mut track = serde_path_to_error::Track::new();
    let de = serde_path_to_error::Deserializer::new(v, &mut track);
    serde_yaml_ng::with::singleton_map_recursive::deserialize(de)
        .map_err(|e| serde_path_to_error::Error::new(track.path(), e))
}

#[test]
fn every_numeric_leaf_is_refused_by_path_or_runs() {
    let (s, table) = (scenario(), table());
    let mut failures = Vec::new();
    let (mut refused, mut ran) = (0, 0);
    // The whole default configuration, then each driver group's parameters.
    let mut cases: Vec<(Value, String)> = Vec::new();
    let root = base(DriverParams::default());
    let mut leaves = Vec::new();
    numeric_leaves(&root, String::new(), &mut leaves);
    cases.extend(leaves.into_iter().map(|l| (root.clone(), l)));
    for g in DRIVER_GROUPS {
        let root = base(DriverParams::group(g).unwrap());
        let mut leaves = Vec::new();
        numeric_leaves(&root["driver"], "driver".into(), &mut leaves);
        cases.extend(leaves.into_iter().map(|l| (root.clone(), l)));
    }
    assert!(cases.len() > 400, "{} leaves", cases.len());
    for (root, path) in &cases {
        for x in VALUES {
            match try_config(&s, &table, root, path, x) {
                Ok(true) => ran += 1,
                Ok(false) => refused += 1,
                Err(e) => failures.push(e),
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // Both outcomes occur: the test is not vacuous either way.
    assert!(refused > 1000 && ran > 100, "refused {refused}, ran {ran}");
}

#[test]
fn the_issues_reproductions_are_refused_by_path() {
    let (s, table) = (scenario(), table());
    let cases: [(&str, f64, &str); 9] = [
        (
            "chair.v_max",
            -1.0,
            "chair.v_max: -1 must be in (0, 10] m/s",
        ),
        (
            "chair.motor_tau",
            -1.0,
            "chair.motor_tau: -1 must be in [0, 10] s",
        ),
        (
            "chair.decel",
            0.0,
            "chair.decel: 0 must be in (0, 100] m/s²",
        ),
        (
            "odometry.sigma_v",
            -1.0,
            "odometry.sigma_v: -1 must be in [0, 1]",
        ),
        (
            "nav_resolution",
            0.0,
            "nav_resolution: 0 must be in [0.01, 1] m",
        ),
        (
            "driver.reaction_time",
            -5.0,
            "driver.reaction_time: -5 must be in [0, 10] s",
        ),
        (
            "driver.hand_omega",
            -3.0,
            "driver.hand_omega: -3 must be in (0, 100] rad/s",
        ),
        (
            "driver.sight",
            -1.0,
            "driver.sight: -1 must be in (0, 1000] m",
        ),
        (
            "driver.fov",
            -2.0,
            "driver.fov: -2 must be in (0, 6.283185307179586] rad",
        ),
    ];
    let root = to_value(&EpisodeConfig::default());
    for (path, x, message) in cases {
        let config = from_value(with_leaf(&root, path, x)).unwrap();
        match Episode::new(&s, config, table.clone()) {
            Err(SimError::Param(p)) => {
                assert_eq!(p.path, path);
                assert_eq!(p.to_string(), message);
            }
            Err(e) => panic!("{path}: not a parameter error: {e}"),
            Ok(_) => panic!("{path} = {x} accepted"),
        }
    }
}

fn env(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// A random value: any bit pattern (NaN payloads, subnormals, huge) a third of the
/// time, else near the ranges' edges.
fn random_value(rng: &mut ChaCha8Rng) -> f64 {
    match rng.random_range(0..3) {
        0 => f64::from_bits(rng.random::<u64>()),
        1 => rng.random_range(-2.0..2.0),
        _ => [0.0, 1e-9, 0.005, 0.01, 1.0, 10.0, 100.0, 1e6][rng.random_range(0..8)],
    }
}

/// Random configurations, two leaves changed at once: refused naming one of them, or
/// accepted and run; never a panic. Count and seed from the command line:
/// `RADHAR_TEST_CASES=20000 RADHAR_TEST_SEED=7 cargo test --test config_params`.
#[test]
fn random_configs_never_panic() {
    let (s, table) = (scenario(), table());
    let cases = env("RADHAR_TEST_CASES", 600) / 2;
    let mut rng = ChaCha8Rng::seed_from_u64(env("RADHAR_TEST_SEED", 2012));
    let root = base(DriverParams::default());
    let mut leaves = Vec::new();
    numeric_leaves(&root, String::new(), &mut leaves);
    let mut failures = Vec::new();
    for _ in 0..cases {
        let a = &leaves[rng.random_range(0..leaves.len())];
        let b = &leaves[rng.random_range(0..leaves.len())];
        let (x, y) = (random_value(&mut rng), random_value(&mut rng));
        let v = with_leaf(&with_leaf(&root, a, x), b, y);
        let Ok(config) = from_value(v) else {
            continue; // refused by its type
        };
        match Episode::new(&s, config, table.clone()) {
            Err(e) if names(&e, a) || names(&e, b) => {}
            Err(e) => failures.push(format!("{a} = {x}, {b} = {y}: refused as {e}")),
            Ok(mut ep) => {
                let mut out = StepOutput::default();
                for _ in 0..20 {
                    if ep.step(&StepInput::default(), &mut out).is_terminal() {
                        break;
                    }
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
