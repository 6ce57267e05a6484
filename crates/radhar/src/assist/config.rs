//! The assistance's settings: which components run (the policy), and the settings of
//! plan assistance, the people's prediction and the visual-guidance screen.

use crate::params::{check, within, Checked, ParamError};
use crate::recognition::{PlanFilter, RecognitionError, TransitionPrior, UserModel, UserModelKind};

use super::AssistError;

/// The visual-guidance screen: the free reach around the chair
/// ([`crate::control::visual::sector_lengths`]), as the driver reads it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Screen {
    /// Directions drawn around the chair [1].
    pub sectors: usize,
    /// Time step at which the reader follows a path against the drawn reach [s].
    pub step: f64,
}

impl Default for Screen {
    /// 72 directions of 5°, paths followed every 0.1 s.
    fn default() -> Self {
        Self {
            sectors: 72,
            step: 0.1,
        }
    }
}

impl Screen {
    /// Checks the parameters: 1 to 3600 sectors, a step from 0.01 to 10 s (finer
    /// would cost a glance hundreds of thousands of steps).
    pub fn validate(&self) -> Checked {
        check(
            (1..=crate::control::visual::MAX_SECTORS).contains(&self.sectors),
            "sectors",
            self.sectors,
            "must be from 1 to 3600",
        )?;
        within("step", self.step, 0.01, 10.0, "s")
    }
}

/// The people around the chair as the collision engine's timed obstacles: each
/// walking person's disc at its position predicted at constant velocity, one time
/// window after another, grown by half the walk within its window. Standing people
/// are left to the scans. The positions and velocities are the simulator's own: a
/// perfect tracker.
///
/// A disc is marked by cells on its rim only, `spacing` apart, on the disc grown by
/// half the spacing: a footprint cannot reach the inside without crossing the rim
/// (the disc is narrower than the chair), and a corner of 90° or wider cannot cross
/// the grown rim between two marks without covering one. Every marked cell costs the
/// query a pass over the paths that cross it, hence the sparse rim.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Prediction {
    /// How far ahead people are predicted [s] (0: not at all).
    pub horizon: f64,
    /// Length of one window [s].
    pub window: f64,
    /// Room added round each person [m].
    pub margin: f64,
    /// Distance between the marked cells on a disc's rim [m].
    pub spacing: f64,
}

impl Default for Prediction {
    /// 2 s ahead (constant velocity is a fair guess of a walker for about that
    /// long; each second more halves the simulator's speed in the corridor) in
    /// windows of 0.5 s, 5 cm of room, marks 10 cm apart.
    fn default() -> Self {
        Self {
            horizon: 2.0,
            window: 0.5,
            margin: 0.05,
            spacing: 0.1,
        }
    }
}

impl Prediction {
    /// Checks the parameters: a horizon in [0, 60] s, windows of at least 0.05 s, a
    /// margin in [0, 1] m and marks from 0.005 to 0.2 m apart (finer marks cost the
    /// query, coarser ones let a footprint slip between them).
    pub fn validate(&self) -> Checked {
        within("horizon", self.horizon, 0.0, 60.0, "s")?;
        check(
            self.window >= 0.05 && self.window.is_finite(),
            "window",
            self.window,
            "must be finite and at least 0.05 s",
        )?;
        within("margin", self.margin, 0.0, 1.0, "m")?;
        within("spacing", self.spacing, 0.005, 0.2, "m")
    }
}

/// Plan-based assistance: the driver's command blended with the command of the plan
/// the recognition finds most probable, by `autonomy × its posterior probability`,
/// then the safety limiter.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlanAssist {
    /// Level of autonomy [1] for every driver, when set: 0 = advice only (the
    /// driver's command), 1 = the chair drives the recognised plan when it is sure of
    /// it. Unset, the level is the driver's own from `levels`.
    pub autonomy: Option<f64>,
    /// Level of autonomy per driver [1], by the driver's name; drivers not named get
    /// [`DEFAULT_AUTONOMY`]. The defaults give more to those who need more help.
    pub levels: std::collections::BTreeMap<String, f64>,
    /// The recognition's user model; by default the broad one
    /// ([`UserModel::broad`]), which suits a hand of no known kind.
    pub user_model: UserModel,
    /// The recognition's transition prior.
    pub prior: TransitionPrior,
}

/// Level of autonomy of a driver that [`PlanAssist::levels`] does not name [1].
pub const DEFAULT_AUTONOMY: f64 = 0.5;

impl PlanAssist {
    /// A plan filter over `paths` with this user model and prior.
    pub fn filter(&self, paths: &crate::paths::PathSet) -> Result<PlanFilter, AssistError> {
        PlanFilter::new(paths, self.user_model.clone(), self.prior.clone())
            .map_err(|e| AssistError::Config(format!("assist: {e}")))
    }

    /// Checks the levels of autonomy (each in [0, 1]) and the user model and prior
    /// against `paths`, whether or not a filter runs: a setting is never accepted
    /// only because nothing reads it yet.
    pub fn validate(&self, paths: &crate::paths::PathSet) -> Checked {
        self.validate_levels()?;
        self.validate_models(paths)
    }

    /// Checks the levels of autonomy, each in [0, 1]: what needs no path set.
    pub fn validate_levels(&self) -> Checked {
        if let Some(v) = self.autonomy {
            within("autonomy", v, 0.0, 1.0, "")?;
        }
        for (name, &v) in &self.levels {
            within(&format!("levels.{name}"), v, 0.0, 1.0, "")?;
        }
        Ok(())
    }

    /// Checks the user model and the prior against `paths`.
    pub fn validate_models(&self, paths: &crate::paths::PathSet) -> Checked {
        // The kind's own fields sit under it, as the configuration writes them; the
        // model's own (`outlier`, `spasm.*`) beside it.
        let kind = match self.user_model.kind {
            UserModelKind::Parametric { .. } => "kind.parametric",
            UserModelKind::Table { .. } => "kind.table",
        };
        self.user_model.validate(paths).map_err(|e| {
            let p = recognition_param(e);
            let p = if p.path == "outlier" || p.path.starts_with("spasm.") {
                p
            } else {
                p.within(kind)
            };
            p.within("user_model")
        })?;
        self.prior
            .validate()
            .map_err(|e| recognition_param(e).within("prior"))
    }

    /// Makes the recognition's full-deflection limits `limits` (v_max [m/s],
    /// v_reverse_max [m/s], ω_max [rad/s]): the parametric user model's and the
    /// transition prior's. A chair's, whose joystick drives it through them.
    pub fn set_limits(&mut self, limits: [f64; 3]) {
        if let UserModelKind::Parametric {
            v_max,
            v_reverse_max,
            omega_max,
            ..
        } = &mut self.user_model.kind
        {
            (*v_max, *v_reverse_max, *omega_max) = (limits[0], limits[1], limits[2]);
        }
        self.prior.limits = limits;
    }

    /// The level of autonomy for the driver named `driver` [1].
    pub fn autonomy_for(&self, driver: &str) -> f64 {
        self.autonomy
            .or_else(|| self.levels.get(driver).copied())
            .unwrap_or(DEFAULT_AUTONOMY)
    }
}

impl Default for PlanAssist {
    fn default() -> Self {
        // A chosen starting point per group, not fitted: an expert wants advice,
        // drivers who cannot steer well or miss what is around them more help.
        let levels = [
            ("expert", 0.2),
            ("starter", 0.6),
            ("tremor", 0.5),
            ("spastic", 0.6),
            ("reduced_range", 0.5),
            ("no_left_turn", 0.7),
            ("ignores_people", 0.6),
            ("inattentive", 0.6),
            ("no_look_back", 0.4),
        ];
        Self {
            autonomy: None,
            levels: levels.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
            // Broad, not the fitted ordinary hand: the assistance meets every hand.
            user_model: UserModel::broad(),
            prior: TransitionPrior::default(),
        }
    }
}

/// The shared-control policy of an episode: a combination of components, named in
/// configurations and logs by their names joined with `+` (`none` for none), e.g.
/// `haptic+safety_limiter`.
///
/// * `safety_limiter`: [`crate::control::SafetyLimiter`] on the command; with stale perception or an
///   invalid command it brakes the chair to a stop;
/// * `plan_assist`: [`PlanAssist`], the command blended toward the recognised plan,
///   always followed by the safety limiter;
/// * `haptic`: the joystick is a haptic stick ([`crate::control::Joystick`]) whose
///   motor pushes with [`crate::control::HapticGuidance`]; the driver's hand holds it with its own
///   impedance ([`crate::sim::DriverParams::hand_stiffness`]);
/// * `visual`: a screen shows the free reach around the chair
///   ([`crate::control::visual`]); the driver reads it ([`crate::sim::DriverParams::screen_rate`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Policy {
    /// The safety limiter.
    pub safety_limiter: bool,
    /// Plan-based assistance (implies the safety limiter).
    pub plan_assist: bool,
    /// Haptic guidance on the joystick.
    pub haptic: bool,
    /// Visual guidance on a screen.
    pub visual: bool,
}

/// The component names, in the order [`Policy::name`] writes them.
pub const POLICY_COMPONENTS: [&str; 4] = ["plan_assist", "haptic", "visual", "safety_limiter"];

impl Policy {
    /// No assistance: the joystick drives.
    pub const NONE: Self = Self {
        safety_limiter: false,
        plan_assist: false,
        haptic: false,
        visual: false,
    };
    /// The safety limiter alone.
    pub const SAFETY_LIMITER: Self = Self {
        safety_limiter: true,
        ..Self::NONE
    };
    /// Plan-based assistance (with the safety limiter).
    pub const PLAN_ASSIST: Self = Self {
        plan_assist: true,
        ..Self::NONE
    };

    /// Whether the command passes the safety limiter.
    pub fn limits(&self) -> bool {
        self.safety_limiter || self.plan_assist
    }

    fn flags(&self) -> [bool; 4] {
        [
            self.plan_assist,
            self.haptic,
            self.visual,
            self.safety_limiter,
        ]
    }

    /// Name, as in configurations and logs: the components joined by `+`, or `none`.
    pub fn name(&self) -> String {
        let on: Vec<&str> = POLICY_COMPONENTS
            .iter()
            .zip(self.flags())
            .filter(|(_, f)| *f)
            .map(|(n, _)| *n)
            .collect();
        if on.is_empty() {
            "none".into()
        } else {
            on.join("+")
        }
    }

    /// Parses a name (components in any order, each at most once).
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut p = Self::NONE;
        if text.trim() == "none" {
            return Ok(p);
        }
        for part in text.split('+').map(str::trim) {
            let slot = match part {
                "plan_assist" => &mut p.plan_assist,
                "haptic" => &mut p.haptic,
                "visual" => &mut p.visual,
                "safety_limiter" => &mut p.safety_limiter,
                _ => {
                    return Err(format!(
                        "unknown policy component {part:?} in {text:?} (none, or any of {} joined by +)",
                        POLICY_COMPONENTS.join(", ")
                    ))
                }
            };
            if *slot {
                return Err(format!("policy component {part:?} given twice in {text:?}"));
            }
            *slot = true;
        }
        Ok(p)
    }
}

impl serde::Serialize for Policy {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.name())
    }
}

impl<'de> serde::Deserialize<'de> for Policy {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        Policy::parse(&text).map_err(serde::de::Error::custom)
    }
}

/// A recognition model's refusal as a parameter error (its field, value and range);
/// any other of its errors under the model's own path.
pub(crate) fn recognition_param(e: RecognitionError) -> ParamError {
    match e {
        RecognitionError::BadParameter { what, value, why } => {
            ParamError::new(what, value, format!("must be {why}"))
        }
        other => ParamError::new("", "the model", other.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::paths::PathSet;
    use crate::recognition::Spasm;

    /// The path of the first error of `assist`'s models.
    fn error_path(assist: &PlanAssist) -> String {
        assist
            .validate_models(&PathSet::paper_200())
            .unwrap_err()
            .path
    }

    #[test]
    fn a_user_models_errors_are_named_where_the_configuration_writes_them() {
        let mut a = PlanAssist::default();
        assert!(a.validate_models(&PathSet::paper_200()).is_ok());
        a.user_model.spasm = Some(Spasm {
            onset_rate: 0.2,
            duration: 0.4,
        });
        assert!(a.validate_models(&PathSet::paper_200()).is_ok());

        a.user_model.spasm = Some(Spasm {
            onset_rate: 0.2,
            duration: 0.0,
        });
        assert_eq!(error_path(&a), "user_model.spasm.duration");
        a.user_model.spasm = Some(Spasm {
            onset_rate: f64::NAN,
            duration: 0.4,
        });
        assert_eq!(error_path(&a), "user_model.spasm.onset_rate");

        let mut a = PlanAssist::default();
        a.user_model.outlier = 1.5;
        assert_eq!(error_path(&a), "user_model.outlier");
        let mut a = PlanAssist::default();
        if let UserModelKind::Parametric { delay, .. } = &mut a.user_model.kind {
            *delay = -1.0;
        }
        assert_eq!(error_path(&a), "user_model.kind.parametric.delay");
    }
}
