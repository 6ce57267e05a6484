//! Scenario files: a world drawn as vector geometry (or standing on a map file), a
//! start, goals, a time limit, a success condition and people, in versioned YAML.
//!
//! ```yaml
//! radhar_scenario: 1            # format version
//! name: doorway
//! world:
//!   bounds: [-1.0, -3.0, 8.0, 3.0]   # [x0, y0, x1, y1] of the drawn world [m]
//!   map: null                       # or a map_server YAML, relative to this file
//!   walls: [{points: [[0, 1], [5, 1]], thickness: 0.1}]
//!   boxes: [{name: post, centre: [2, 0], size: [0.1, 0.3], angle: 0}]
//!   polygons: [{name: table, points: [[3, -1], [4, -1], [4, -0.5]]}]
//!   circles: [{name: bin, centre: [1, -1], radius: 0.2}]
//! start: [0.0, 0.0, 0.0]            # [x m, y m, θ rad]
//! goals:
//!   - {name: through, pose: [6, 0, 0], tolerance: [0.25, 0.5], direction: any}
//! time_limit: 60                    # [s]
//! success: all_goals                # or first_goal
//! chair: whill_model_cr             # optional: the chair preset it is meant for
//! people:
//!   - {name: walker, waypoints: [[6, -2], [0, -2]], speed: 1.1, radius: 0.25,
//!      start_time: 0, loop: true, trigger_distance: null}
//! ```
//!
//! A malformed file is refused with [`ScenarioError`], which names the file, the line
//! and column, and the field (`goals[0].tolerance`).

use std::fmt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Deserializer};

use crate::geometry::{Point, Polygon, Pose2};

/// The scenario format version this build reads.
pub const SCENARIO_VERSION: u32 = 1;
/// Most people a scenario may hold: each is stepped and drawn into the scans every tick.
pub const MAX_PEOPLE: usize = 1000;

/// A scenario file that cannot be used; the message names the file, line and field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// The file cannot be read.
    #[error("{file}: cannot read: {reason}")]
    Unreadable {
        /// The scenario file.
        file: PathBuf,
        /// What the OS said.
        reason: String,
    },
    /// A field is missing, of the wrong type or out of range.
    #[error("{file}: {}field {field}: {reason}", line.map(|l| format!("line {l}, ")).unwrap_or_default())]
    Invalid {
        /// The scenario file.
        file: PathBuf,
        /// 1-based line, when known.
        line: Option<usize>,
        /// Dotted path of the field (`goals[0].pose`), `.` for the whole file.
        field: String,
        /// What is wrong and how to fix it.
        reason: String,
    },
}

/// How a goal must be reached.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// Either way.
    #[default]
    Any,
    /// Driving forward (v ≥ 0).
    Forward,
    /// Driving backward (v ≤ 0), as into the paper's elevator.
    Backward,
}

/// When an episode succeeds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Success {
    /// Every goal reached, in order.
    #[default]
    AllGoals,
    /// The first goal reached.
    FirstGoal,
}

/// A destination: a pose with tolerances.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Goal {
    /// Name, for reports.
    #[serde(default)]
    pub name: String,
    /// Target pose of the robot origin [m, m, rad].
    #[serde(deserialize_with = "pose")]
    pub pose: Pose2,
    /// Position [m] and heading [rad] tolerance; a heading tolerance ≥ π ignores heading.
    #[serde(default = "default_tolerance", deserialize_with = "tolerance")]
    pub tolerance: [f64; 2],
    /// How the goal must be approached.
    #[serde(default)]
    pub direction: Direction,
}

fn default_tolerance() -> [f64; 2] {
    [0.25, std::f64::consts::PI]
}

/// A wall: a polyline of `thickness` [m], square-capped.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Wall {
    /// Name, for reports.
    #[serde(default)]
    pub name: String,
    /// Corner points [m], at least two.
    #[serde(deserialize_with = "polyline")]
    pub points: Vec<Point>,
    /// Thickness [m].
    #[serde(default = "default_thickness", deserialize_with = "positive")]
    pub thickness: f64,
}

fn default_thickness() -> f64 {
    0.1
}

/// A rectangle: door posts, furniture.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct BoxShape {
    /// Name, for reports.
    #[serde(default)]
    pub name: String,
    /// Centre [m].
    #[serde(deserialize_with = "point")]
    pub centre: Point,
    /// Side lengths along its own x and y [m].
    #[serde(deserialize_with = "size")]
    pub size: [f64; 2],
    /// Rotation [rad].
    #[serde(default, deserialize_with = "finite")]
    pub angle: f64,
}

/// A simple polygon (possibly non-convex): a table, a cupboard.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct PolygonShape {
    /// Name, for reports.
    #[serde(default)]
    pub name: String,
    /// Vertices [m].
    #[serde(deserialize_with = "simple_polygon")]
    pub points: Vec<Point>,
}

/// A disc: a bin, a pillar.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Circle {
    /// Name, for reports.
    #[serde(default)]
    pub name: String,
    /// Centre [m].
    #[serde(deserialize_with = "point")]
    pub centre: Point,
    /// Radius [m].
    #[serde(deserialize_with = "positive")]
    pub radius: f64,
}

/// The static world: drawn shapes, optionally on top of a map file.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct WorldSpec {
    /// The drawn world's box `[x0, y0, x1, y1]` [m]; outside it is a wall. Without a
    /// map it is required; with one it defaults to the map's extent.
    #[serde(default, deserialize_with = "bounds_opt")]
    pub bounds: Option<[f64; 4]>,
    /// A ROS map_server YAML, relative to the scenario file.
    #[serde(default)]
    pub map: Option<PathBuf>,
    /// Walls.
    #[serde(default)]
    pub walls: Vec<Wall>,
    /// Rectangles.
    #[serde(default)]
    pub boxes: Vec<BoxShape>,
    /// Polygons.
    #[serde(default)]
    pub polygons: Vec<PolygonShape>,
    /// Discs.
    #[serde(default)]
    pub circles: Vec<Circle>,
}

/// A pedestrian walking waypoints.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct PersonSpec {
    /// Name, for reports.
    #[serde(default)]
    pub name: String,
    /// Waypoints [m]; the person starts at the first.
    #[serde(deserialize_with = "polyline")]
    pub waypoints: Vec<Point>,
    /// Preferred walking speed [m/s].
    #[serde(default = "default_walk", deserialize_with = "positive")]
    pub speed: f64,
    /// Body radius [m].
    #[serde(default = "default_radius", deserialize_with = "positive")]
    pub radius: f64,
    /// Time the person starts walking [s].
    #[serde(default, deserialize_with = "nonnegative")]
    pub start_time: f64,
    /// Walk the waypoints again and again (back to the first).
    #[serde(default, rename = "loop")]
    pub looped: bool,
    /// Scripted crossing: wait until the chair is this close [m], then walk.
    #[serde(default, deserialize_with = "positive_opt")]
    pub trigger_distance: Option<f64>,
}

fn default_walk() -> f64 {
    1.1
}

fn default_radius() -> f64 {
    0.25
}

/// A scenario, validated.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Format version; must be [`SCENARIO_VERSION`].
    pub radhar_scenario: u32,
    /// Name.
    pub name: String,
    /// What the scenario tests.
    #[serde(default)]
    pub description: String,
    /// The static world.
    pub world: WorldSpec,
    /// Start pose of the robot origin [m, m, rad].
    #[serde(deserialize_with = "pose")]
    pub start: Pose2,
    /// Destinations, in order.
    pub goals: Vec<Goal>,
    /// Episode time limit [s].
    #[serde(deserialize_with = "positive")]
    pub time_limit: f64,
    /// When the episode succeeds.
    #[serde(default)]
    pub success: Success,
    /// Pedestrians.
    #[serde(default)]
    pub people: Vec<PersonSpec>,
    /// The built-in chair the scenario is meant for ([`super::CHAIR_PRESETS`]), if
    /// any. The episode's configuration and table say which chair drives; the Python
    /// layer (`radhar.sim.make_episode`, the suites) puts this one into them unless the
    /// configuration names a chair itself. A Rust caller applies it with
    /// [`super::ChairPreset::apply`] and [`super::Episode::table_for`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chair: Option<String>,
    /// Folder the file was read from (for the map path); not in the file.
    #[serde(skip)]
    pub folder: PathBuf,
}

/// The 1-based line of the key of `field` (`goals[0].pose`) in `text`: the first key
/// of each part's name below the previous one (good enough for a message).
fn key_line(text: &str, field: &str) -> Option<usize> {
    let mut from = 0;
    let mut found = None;
    for part in field.split('.') {
        let key = part.split('[').next().unwrap_or(part);
        let at = text.lines().enumerate().skip(from).find(|(_, l)| {
            let t = l
                .trim_start()
                .trim_start_matches("- ")
                .trim_start_matches('{');
            t.starts_with(&format!("{key}:")) || l.contains(&format!(" {key}:"))
        });
        if let Some((k, _)) = at {
            from = k;
            found = Some(k + 1);
        }
    }
    found
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let max = crate::limits::MAX_SCENARIO_BYTES;
        if let Ok(meta) = std::fs::metadata(path) {
            if meta.is_file() && meta.len() > max {
                return Err(ScenarioError::Invalid {
                    file: path.to_path_buf(),
                    line: None,
                    field: ".".into(),
                    reason: format!(
                        "{} bytes; a scenario file holds at most {max} bytes (the limit of the scenario reader)",
                        meta.len()
                    ),
                });
            }
        }
        let bytes = std::fs::read(path).map_err(|e| ScenarioError::Unreadable {
            file: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        // Text that is not UTF-8 is a malformed scenario (where, so that it can be fixed),
        // not a file that cannot be read.
        let text = String::from_utf8(bytes).map_err(|e| {
            let at = e.utf8_error().valid_up_to();
            let before = &e.as_bytes()[..at];
            ScenarioError::Invalid {
                file: path.to_path_buf(),
                line: Some(before.iter().filter(|&&b| b == b'\n').count() + 1),
                field: ".".into(),
                reason: format!("not UTF-8 text (byte {at} of the file)"),
            }
        })?;
        let mut s = Self::parse(&text, path)?;
        s.folder = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Ok(s)
    }

    /// Parses scenario text; `file` is only used in messages.
    pub fn parse(text: &str, file: &Path) -> Result<Self, ScenarioError> {
        if let Some((line, column)) = crate::limits::check_yaml_depth(text) {
            return Err(ScenarioError::Invalid {
                file: file.to_path_buf(),
                line: Some(line),
                field: ".".into(),
                reason: format!(
                    "column {column}: nested deeper than {} levels (the limit of the YAML readers)",
                    crate::limits::MAX_YAML_DEPTH
                ),
            });
        }
        let de = serde_yaml_ng::Deserializer::from_str(text);
        let s: Scenario = serde_path_to_error::deserialize(de).map_err(|e| {
            let field = e.path().to_string();
            let inner = e.into_inner();
            // The reader puts a value refused by a field's own check at the start of
            // the mapping around it (line 1 for a top-level key): the key's own line,
            // when later, is the one to fix.
            let key = if field.is_empty() {
                None
            } else {
                key_line(text, &field)
            };
            let line = match (inner.location().map(|l| l.line()), key) {
                (Some(a), Some(b)) => Some(a.max(b)),
                (a, b) => a.or(b),
            };
            // The inner message repeats the location; keep only the reason.
            let mut reason = inner.to_string();
            if let Some(k) = reason.find(" at line ") {
                reason.truncate(k);
            }
            // The YAML reader may lead with a path of its own ("world: ..."): drop it.
            if let Some((head, rest)) = reason.split_once(": ") {
                if !head.contains(' ') && field.starts_with(head) {
                    reason = rest.to_string();
                }
            }
            let field = if field.is_empty() { ".".into() } else { field };
            ScenarioError::Invalid {
                file: file.to_path_buf(),
                line,
                field,
                reason,
            }
        })?;
        s.check(file, text)?;
        Ok(s)
    }

    fn check(&self, file: &Path, text: &str) -> Result<(), ScenarioError> {
        let line_of = |field: &str| key_line(text, field);
        let bad = |field: &str, reason: String| ScenarioError::Invalid {
            file: file.to_path_buf(),
            line: line_of(field),
            field: field.into(),
            reason,
        };
        if self.radhar_scenario != SCENARIO_VERSION {
            return Err(bad(
                "radhar_scenario",
                format!(
                    "version {} is not supported; this build reads version {SCENARIO_VERSION}",
                    self.radhar_scenario
                ),
            ));
        }
        if self.world.map.is_none() && self.world.bounds.is_none() {
            return Err(bad(
                "world.bounds",
                "a world without a map needs bounds [x0, y0, x1, y1]".into(),
            ));
        }
        if self.goals.is_empty() {
            return Err(bad("goals", "give at least one goal".into()));
        }
        if let Some(chair) = &self.chair {
            if let Err(e) = super::ChairPreset::named(chair) {
                return Err(bad("chair", format!("{} {}", e.value, e.allowed)));
            }
        }
        if self.people.len() > MAX_PEOPLE {
            return Err(bad(
                "people",
                format!(
                    "{} people; a scenario has at most {MAX_PEOPLE} (the simulator steps each every tick)",
                    self.people.len()
                ),
            ));
        }
        if let Some([x0, y0, x1, y1]) = self.world.bounds {
            let inside = |p: Point| p[0] > x0 && p[0] < x1 && p[1] > y0 && p[1] < y1;
            if !inside([self.start.x, self.start.y]) {
                return Err(bad("start", "the start lies outside world.bounds".into()));
            }
            for (k, g) in self.goals.iter().enumerate() {
                if !inside([g.pose.x, g.pose.y]) {
                    return Err(bad(
                        &format!("goals[{k}].pose"),
                        "the goal lies outside world.bounds".into(),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The map file named by the world, resolved against the scenario's folder.
    pub fn map_path(&self) -> Option<PathBuf> {
        self.world.map.as_ref().map(|m| {
            if m.is_absolute() {
                m.clone()
            } else {
                self.folder.join(m)
            }
        })
    }

    /// Every drawn obstacle as convex pieces [m, world frame] (walls and boxes as
    /// rectangles, polygons decomposed, discs as circumscribed 24-gons).
    pub fn convex_obstacles(&self) -> Vec<Vec<Point>> {
        let w = &self.world;
        let mut out = Vec::new();
        for wall in &w.walls {
            for s in wall.points.windows(2) {
                let (a, b) = (s[0], s[1]);
                let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                let len = dx.hypot(dy);
                if len == 0.0 {
                    continue;
                }
                let h = wall.thickness / 2.0;
                let (ux, uy) = (dx / len, dy / len);
                let (nx, ny) = (-uy * h, ux * h);
                let (a, b) = (
                    [a[0] - ux * h, a[1] - uy * h],
                    [b[0] + ux * h, b[1] + uy * h],
                );
                out.push(vec![
                    [a[0] - nx, a[1] - ny],
                    [b[0] - nx, b[1] - ny],
                    [b[0] + nx, b[1] + ny],
                    [a[0] + nx, a[1] + ny],
                ]);
            }
        }
        for b in &w.boxes {
            let pose = Pose2::new(b.centre[0], b.centre[1], b.angle);
            let (hx, hy) = (b.size[0] / 2.0, b.size[1] / 2.0);
            out.push(
                [[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]]
                    .iter()
                    .map(|&p| pose.transform(p))
                    .collect(),
            );
        }
        for p in &w.polygons {
            let poly = Polygon::new(p.points.clone()).expect("validated when read");
            out.extend(poly.convex_pieces());
        }
        for c in &w.circles {
            let n = 24;
            let rr = c.radius / (std::f64::consts::PI / n as f64).cos();
            out.push(
                (0..n)
                    .map(|k| {
                        let a = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                        [c.centre[0] + rr * a.cos(), c.centre[1] + rr * a.sin()]
                    })
                    .collect(),
            );
        }
        out
    }
}

// ---- validating field readers: each error is raised while the field is read, so
// the YAML reader attaches its line and the path reader its name.

fn finite_vec<'de, D: Deserializer<'de>>(d: D, n: usize, what: &str) -> Result<Vec<f64>, D::Error> {
    let v: Vec<f64> = Vec::deserialize(d)?;
    if v.len() != n {
        return Err(serde::de::Error::custom(format!(
            "expected {what}, got {} numbers",
            v.len()
        )));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(serde::de::Error::custom(format!(
            "{what} must be finite numbers"
        )));
    }
    Ok(v)
}

fn pose<'de, D: Deserializer<'de>>(d: D) -> Result<Pose2, D::Error> {
    let v = finite_vec(d, 3, "[x m, y m, theta rad]")?;
    Ok(Pose2::new(v[0], v[1], v[2]))
}

fn point<'de, D: Deserializer<'de>>(d: D) -> Result<Point, D::Error> {
    let v = finite_vec(d, 2, "[x m, y m]")?;
    Ok([v[0], v[1]])
}

fn size<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    let v = finite_vec(d, 2, "[length m, width m]")?;
    if v.iter().any(|&x| x <= 0.0) {
        return Err(serde::de::Error::custom("sizes must be positive [m]"));
    }
    Ok([v[0], v[1]])
}

fn tolerance<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    let v = finite_vec(d, 2, "[position m, heading rad]")?;
    if v.iter().any(|&x| x <= 0.0) {
        return Err(serde::de::Error::custom("tolerances must be positive"));
    }
    Ok([v[0], v[1]])
}

fn bounds_opt<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f64; 4]>, D::Error> {
    let v = finite_vec(d, 4, "[x0 m, y0 m, x1 m, y1 m]")?;
    if !(v[2] > v[0] && v[3] > v[1]) {
        return Err(serde::de::Error::custom("bounds need x1 > x0 and y1 > y0"));
    }
    Ok(Some([v[0], v[1], v[2], v[3]]))
}

fn points<'de, D: Deserializer<'de>>(d: D, min: usize) -> Result<Vec<Point>, D::Error> {
    let v: Vec<Vec<f64>> = Vec::deserialize(d)?;
    if v.len() < min {
        return Err(serde::de::Error::custom(format!(
            "give at least {min} points, got {}",
            v.len()
        )));
    }
    v.iter()
        .enumerate()
        .map(|(k, p)| match p[..] {
            [x, y] if x.is_finite() && y.is_finite() => Ok([x, y]),
            _ => Err(serde::de::Error::custom(format!(
                "point {k} must be [x m, y m] with finite numbers"
            ))),
        })
        .collect()
}

fn polyline<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Point>, D::Error> {
    points(d, 2)
}

fn simple_polygon<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Point>, D::Error> {
    let p = points(d, 3)?;
    Polygon::new(p.clone()).map_err(serde::de::Error::custom)?;
    Ok(p)
}

fn positive<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let x = f64::deserialize(d)?;
    if !(x.is_finite() && x > 0.0) {
        return Err(serde::de::Error::custom(format!(
            "{x} must be a positive, finite number"
        )));
    }
    Ok(x)
}

fn positive_opt<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    positive(d).map(Some)
}

fn nonnegative<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let x = f64::deserialize(d)?;
    if !(x.is_finite() && x >= 0.0) {
        return Err(serde::de::Error::custom(format!(
            "{x} must be a finite number ≥ 0"
        )));
    }
    Ok(x)
}

fn finite<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let x = f64::deserialize(d)?;
    if !x.is_finite() {
        return Err(serde::de::Error::custom(format!("{x} must be finite")));
    }
    Ok(x)
}

impl fmt::Display for Direction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Direction::Any => "any",
            Direction::Forward => "forward",
            Direction::Backward => "backward",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const OK: &str = "radhar_scenario: 1
name: t
world:
  bounds: [-1, -2, 5, 2]
  walls: [{points: [[0, 1], [4, 1]]}]
  circles: [{centre: [2, -1], radius: 0.2}]
start: [0, 0, 0]
goals:
  - {pose: [3, 0, 0], tolerance: [0.2, 0.3], direction: backward}
time_limit: 30
";

    #[test]
    fn reads_a_scenario() {
        let s = Scenario::parse(OK, Path::new("t.yaml")).unwrap();
        assert_eq!(s.goals[0].direction, Direction::Backward);
        assert_eq!(s.world.walls[0].thickness, 0.1);
        assert_eq!(s.convex_obstacles().len(), 2);
    }

    fn err(text: &str) -> String {
        Scenario::parse(text, Path::new("s.yaml"))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn errors_name_line_and_field() {
        let e = err(&OK.replace("radius: 0.2", "radius: -0.2"));
        assert!(
            e.starts_with("s.yaml: line 6, field world.circles[0].radius:"),
            "{e}"
        );
        let e = err(&OK.replace("[0.2, 0.3]", "[0.2]"));
        assert!(
            e.contains("line 9") && e.contains("goals[0].tolerance"),
            "{e}"
        );
        let e = err(&OK.replace("time_limit: 30", "time_limit: soon"));
        assert!(
            e.contains("line 10") && e.contains("field time_limit"),
            "{e}"
        );
        let e = err(&OK.replace("direction: backward", "direction: sideways"));
        assert!(
            e.contains("goals[0].direction") && e.contains("sideways"),
            "{e}"
        );
        // A value refused by the field's own check: the key's line, not the mapping's.
        let e = err(&OK.replace("time_limit: 30", "time_limit: -5"));
        assert!(
            e.contains("line 10") && e.contains("field time_limit"),
            "{e}"
        );
        let e = err(&OK.replace("time_limit", "timelimit"));
        assert!(e.contains("timelimit"), "{e}");
        let e = err(&OK.replace("radhar_scenario: 1", "radhar_scenario: 7"));
        assert!(
            e.contains("radhar_scenario") && e.contains("version 7"),
            "{e}"
        );
        let e = err(&OK.replace("[3, 0, 0]", "[30, 0, 0]"));
        assert!(
            e.contains("line 9, field goals[0].pose") && e.contains("outside"),
            "{e}"
        );
        let e = err(&OK.replace(
            "walls: [{points: [[0, 1], [4, 1]]}]",
            "polygons: [{points: [[0, 0], [1, 1], [1, 0], [0, 1]]}]",
        ));
        assert!(
            e.contains("world.polygons[0].points") && e.contains("self-intersecting"),
            "{e}"
        );
    }
}
