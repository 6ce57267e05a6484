//! The tick record: the fields one control tick gives its caller (a [`StepOutput`]
//! as the Python binding hands it out and an episode log stores it), with their
//! kinds, units and bounds. The one list: the binding's record, the log's JSON
//! schema and the log's checks all derive from [`TICK_FIELDS`].
//!
//! [`StepOutput`]: super::StepOutput

/// What kind of value a tick record's field holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TickKind {
    /// A real number.
    Number,
    /// A list of exactly this many reals; the entries' names (`"x, y, theta"`).
    Vector(usize, &'static str),
    /// An integer.
    Integer,
    /// An index into the episode's path set, −1 for none.
    PlanIndex,
    /// A string.
    Text,
    /// true or false.
    Flag,
    /// Rows `[x, y, vx, vy]` [m, m, m/s, m/s], world frame, one per person.
    People,
    /// One collision-free time per path [s], non-finite allowed (no contact within
    /// the horizon).
    Plans,
    /// One probability per path [1].
    Posterior,
    /// The scans taken this tick (name, time, mount, angles, ranges).
    Scans,
}

impl TickKind {
    /// The kind's name, as the binding exports it.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Number => "number",
            Self::Vector(..) => "vector",
            Self::Integer => "integer",
            Self::PlanIndex => "plan_index",
            Self::Text => "text",
            Self::Flag => "flag",
            Self::People => "people",
            Self::Plans => "plans",
            Self::Posterior => "posterior",
            Self::Scans => "scans",
        }
    }
}

/// One field of the tick record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickField {
    /// Its name in the record.
    pub name: &'static str,
    /// Its kind.
    pub kind: TickKind,
    /// Whether every record has it (the others may be absent or null).
    pub required: bool,
    /// Bounds of the value, or of each entry, where there are any (lowest, highest).
    pub range: Option<(f64, f64)>,
    /// What it is, with its unit and frame.
    pub doc: &'static str,
}

const fn field(
    name: &'static str,
    kind: TickKind,
    required: bool,
    range: Option<(f64, f64)>,
    doc: &'static str,
) -> TickField {
    TickField {
        name,
        kind,
        required,
        range,
        doc,
    }
}

const AT_LEAST_0: Option<(f64, f64)> = Some((0.0, f64::INFINITY));

/// The tick record's fields, in the order a record lists them: the required ones
/// first. Where a field is a [`super::StepOutput`] field of another name it says so
/// (`force` is `guidance_force`); `status` is the step's [`super::Status`],
/// `people` the episode's people, `scans` its scanners' new scans, and `posterior`
/// a plan filter's (added by whoever runs one).
pub const TICK_FIELDS: &[TickField] = &[
    field(
        "t",
        TickKind::Number,
        true,
        AT_LEAST_0,
        "Simulation time [s]",
    ),
    field(
        "pose",
        TickKind::Vector(3, "x, y, theta"),
        true,
        None,
        "True world pose: x [m], y [m], theta [rad]",
    ),
    field(
        "odom",
        TickKind::Vector(3, "x, y, theta"),
        true,
        None,
        "Odometry estimate of the world pose: x [m], y [m], theta [rad]",
    ),
    field(
        "velocity",
        TickKind::Vector(2, "v, omega"),
        true,
        None,
        "Chair velocity: v [m/s], omega [rad/s]",
    ),
    field(
        "joystick",
        TickKind::Vector(2, "forward, turn"),
        true,
        Some((-1.0, 1.0)),
        "Joystick deflection: forward, turn (> 0 left), each in [-1, 1]",
    ),
    field(
        "user_command",
        TickKind::Vector(2, "v, omega"),
        true,
        None,
        "The driver's joystick mapped to a command: v [m/s], omega [rad/s]",
    ),
    field(
        "command",
        TickKind::Vector(2, "v, omega"),
        true,
        None,
        "Executed command: v [m/s], omega [rad/s]",
    ),
    field(
        "intended_plan",
        TickKind::PlanIndex,
        true,
        Some((-1.0, f64::INFINITY)),
        "Path index, -1 for none",
    ),
    field("status", TickKind::Text, true, None, ""),
    field("posture", TickKind::Text, true, None, ""),
    field(
        "people",
        TickKind::People,
        true,
        None,
        "A person: x [m], y [m], vx [m/s], vy [m/s] in the world frame",
    ),
    field(
        "plans",
        TickKind::Plans,
        false,
        None,
        "Collision-free time of each path [s]",
    ),
    field(
        "posterior",
        TickKind::Posterior,
        false,
        Some((0.0, 1.0)),
        "Probability of each path",
    ),
    field(
        "force",
        TickKind::Vector(2, "forward, turn"),
        false,
        None,
        "Haptic guidance's motor force on the joystick: forward, turn [N]",
    ),
    field(
        "aim",
        TickKind::Vector(2, "forward, turn"),
        false,
        None,
        "Where the driver's hand aims the joystick: forward, turn in [-1, 1]",
    ),
    field(
        "hand_force",
        TickKind::Number,
        false,
        AT_LEAST_0,
        "The driver's hand force on the joystick [N]",
    ),
    field("scans", TickKind::Scans, false, None, ""),
    field(
        "perception_stale",
        TickKind::Flag,
        false,
        None,
        "A scanner is overdue",
    ),
    field(
        "clearance",
        TickKind::Number,
        false,
        None,
        "Clearance of the true footprint to the world and people [m]",
    ),
    field(
        "goal",
        TickKind::Integer,
        false,
        AT_LEAST_0,
        "Index of the goal driven to",
    ),
    field(
        "occupied_cells",
        TickKind::Integer,
        false,
        AT_LEAST_0,
        "Cells of the local grid",
    ),
];

/// The field named `name`, if the record has one.
pub fn tick_field(name: &str) -> Option<&'static TickField> {
    TICK_FIELDS.iter().find(|f| f.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_the_required_fields_come_first() {
        for (i, f) in TICK_FIELDS.iter().enumerate() {
            assert!(
                TICK_FIELDS[..i].iter().all(|g| g.name != f.name),
                "{} twice",
                f.name
            );
            if i > 0 && f.required {
                assert!(
                    TICK_FIELDS[i - 1].required,
                    "{} after an optional field",
                    f.name
                );
            }
        }
        assert_eq!(tick_field("force").map(|f| f.kind.name()), Some("vector"));
        assert!(tick_field("guidance_force").is_none());
    }
}
