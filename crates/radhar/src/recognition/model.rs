//! The user model p(u | plan) and the transition prior of the plan filter.

use crate::paths::PathSet;

use super::RecognitionError;

/// Density of the outlier component: uniform over the joystick's square [−1, 1]².
pub(super) const OUTLIER_DENSITY: f64 = 0.25;

/// The joystick signal each plan predicts for a chair whose full deflection gives
/// `limits` = [forward speed, backward speed, turn rate] [m/s, m/s, rad/s]: the
/// plan's command as deflections (v / forward or v / backward, ω / turn rate),
/// each clamped to [−1, 1] [1] (a plan faster than the chair is meant by full
/// deflection). The parametric user model's mean, and the base a learned table's
/// means depart from (`radhar.learn` fits against these).
pub fn plan_commands(paths: &PathSet, limits: [f64; 3]) -> Vec<[f64; 2]> {
    paths
        .paths()
        .iter()
        .map(|p| clamped(p.deflection(limits)))
        .collect()
}

fn clamped(d: [f64; 2]) -> [f64; 2] {
    [d[0].clamp(-1.0, 1.0), d[1].clamp(-1.0, 1.0)]
}

/// The likelihood of a joystick signal under each plan.
///
/// A mixture: with probability 1 − `outlier` the signal is Gaussian around what the
/// plan predicts (per [`UserModelKind`]), with probability `outlier` it comes from no
/// plan at all (a spasm, a slip of the hand) and is uniform over the joystick's
/// square, which keeps one wild sample from wiping out the posterior. With a
/// [`Spasm`] the model has memory: a hidden spasm state, so that a push lasting many
/// ticks is one unlikely event rather than many.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UserModel {
    /// What the joystick is expected to show under each plan.
    pub kind: UserModelKind,
    /// Probability that a sample belongs to no plan [1], in [0, 1).
    pub outlier: f64,
    /// The hidden spasm state; None (the default, left out of the JSON): none, each
    /// sample an outlier on its own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spasm: Option<Spasm>,
}

/// A spasm: a push of the hand that follows no plan, as a two-state Markov chain.
///
/// Spasms start at rate `onset_rate` and last an exponentially distributed time of
/// mean `duration`. A spasm's first sample is uniform over the joystick's square (it
/// jumps anywhere, like an outlier); while it lasts the hand holds the push, each
/// sample as predictable as driving is (the density the model gives it outside a
/// spasm, the plans summed out), and the driver goes on meaning the plan they meant
/// when it began. So a held push is one event: a spasm that starts, and lasts.
/// (A spasm uniform at every sample would explain a held push some 20 times worse
/// per tick than a plan that commands it, so 40 ticks of one would still move the
/// posterior to that plan, whatever the spasm's duration.)
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spasm {
    /// Rate at which a spasm starts [1/s], finite and ≥ 0.
    pub onset_rate: f64,
    /// Mean length of a spasm [s], finite and > 0 (exponentially distributed).
    pub duration: f64,
}

impl Spasm {
    /// Per tick of `dt` [s]: the probability that a spasm goes on, and that one
    /// starts [1].
    pub(super) fn transition(&self, dt: f64) -> (f64, f64) {
        (
            (-dt / self.duration).exp(),
            -(-self.onset_rate * dt).exp_m1(),
        )
    }
}

/// The two kinds of user model.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum UserModelKind {
    /// The default: the joystick signal is a noisy, delayed version of the command
    /// that would drive the plan. The plan's command (v, ω) maps to the deflection
    /// (v / v_max or v / v_reverse_max, ω / ω_max); the hand follows it with a
    /// first-order lag of time constant `delay` [s], which the model undoes by
    /// looking `delay` ahead along the signal's trend (u + delay · du/dt, clamped
    /// to ±1.2); the noise is Gaussian with standard deviations `sigma` [forward,
    /// turn] [deflection].
    Parametric {
        /// Standard deviation of the forward and turn deflection [1].
        sigma: [f64; 2],
        /// Time constant of the hand's lag [s]; 0 = none.
        delay: f64,
        /// The chair's largest forward speed [m/s] (full forward deflection).
        v_max: f64,
        /// The chair's largest backward speed [m/s] (full backward deflection).
        v_reverse_max: f64,
        /// The chair's largest turn rate [rad/s] (full turn deflection).
        omega_max: f64,
    },
    /// Learned: per plan and per band of collision-free time, the predictive mean
    /// and standard deviation of the joystick (e.g. a Gaussian process evaluated on
    /// every plan's features, exported from Python). Entry `plan · bins + b` holds
    /// plan `plan` when its free time is at most `bins[b]` [s] (the last band takes
    /// everything beyond).
    Table {
        /// Upper edges of the free-time bands [s], ascending.
        bins: Vec<f64>,
        /// Mean deflection [forward, turn] per plan and band [1].
        mean: Vec<[f64; 2]>,
        /// Standard deviation per plan and band [1], positive.
        std: Vec<[f64; 2]>,
        /// Lag of the hand [s], undone as in the parametric model before the table
        /// is read; 0 (the default) = none.
        #[serde(default)]
        delay: f64,
    },
}

impl Default for UserModel {
    /// The parametric model of an ordinary hand on the default chair (1 m/s, 0.6 m/s
    /// back, 1 rad/s): noise of 0.049 forward and 0.037 turn, a lag of 0.12 s and
    /// 12.3 % outliers (the moments the hand is on its way to a new plan). Fitted
    /// once on the expert driver's simulated drives against the plans it meant
    /// (`radhar bench recognition --fit-default`: doorway and home tour, seeds
    /// 200–202, 12 453 ticks) and fixed, so that a model learned from a driver's own
    /// data is compared with an ordinary hand, not with a mis-tuned one.
    fn default() -> Self {
        Self {
            kind: UserModelKind::Parametric {
                sigma: [0.049, 0.037],
                delay: 0.12,
                v_max: 1.0,
                v_reverse_max: 0.6,
                omega_max: 1.0,
            },
            outlier: 0.123,
            spasm: None,
        }
    }
}

impl UserModel {
    /// A broad parametric model for a hand of no known kind, on the default chair:
    /// noise of 0.15 forward and 0.2 turn, no lag, 2 % outliers. The assistance acts
    /// with it by default ([`crate::assist::PlanAssist`]): the fitted ordinary
    /// hand of [`UserModel::default`] is sharp enough to follow a tremor, and plan
    /// assistance would then steer a tremulous driver after its tremor.
    pub fn broad() -> Self {
        Self {
            kind: UserModelKind::Parametric {
                sigma: [0.15, 0.2],
                delay: 0.0,
                v_max: 1.0,
                v_reverse_max: 0.6,
                omega_max: 1.0,
            },
            outlier: 0.02,
            spasm: None,
        }
    }

    /// Checks the parameters against a path set.
    pub fn validate(&self, paths: &PathSet) -> Result<(), RecognitionError> {
        let bad = |what, value, why| Err(RecognitionError::BadParameter { what, value, why });
        if !(0.0..1.0).contains(&self.outlier) {
            return bad("outlier", self.outlier, "a probability in [0, 1)");
        }
        if let Some(Spasm {
            onset_rate,
            duration,
        }) = self.spasm
        {
            if !(onset_rate.is_finite() && onset_rate >= 0.0) {
                return bad("spasm.onset_rate", onset_rate, "finite and ≥ 0 per s");
            }
            if !(duration.is_finite() && duration > 0.0) {
                return bad("spasm.duration", duration, "positive and finite [s]");
            }
        }
        match &self.kind {
            UserModelKind::Parametric {
                sigma,
                delay,
                v_max,
                v_reverse_max,
                omega_max,
            } => {
                for (what, v) in [
                    ("sigma[0]", sigma[0]),
                    ("sigma[1]", sigma[1]),
                    ("v_max", *v_max),
                    ("v_reverse_max", *v_reverse_max),
                    ("omega_max", *omega_max),
                ] {
                    if !(v.is_finite() && v > 0.0) {
                        return bad(what, v, "positive and finite");
                    }
                }
                if !(delay.is_finite() && *delay >= 0.0) {
                    return bad("delay", *delay, "finite and ≥ 0 s");
                }
            }
            UserModelKind::Table {
                bins,
                mean,
                std,
                delay,
            } => {
                if !(delay.is_finite() && *delay >= 0.0) {
                    return bad("delay", *delay, "finite and ≥ 0 s");
                }
                let n = paths.len() * bins.len();
                if bins.is_empty() || mean.len() != n || std.len() != n {
                    return Err(RecognitionError::BadTable(format!(
                        "{} bands × {} plans need {n} means and stds, got {} and {}",
                        bins.len(),
                        paths.len(),
                        mean.len(),
                        std.len()
                    )));
                }
                if !bins.windows(2).all(|w| w[0] < w[1]) || bins.iter().any(|b| !b.is_finite()) {
                    return Err(RecognitionError::BadTable(
                        "band edges must be finite and ascending".into(),
                    ));
                }
                if mean.iter().flatten().any(|m| !m.is_finite())
                    || std.iter().flatten().any(|s| !(s.is_finite() && *s > 0.0))
                {
                    return Err(RecognitionError::BadTable(
                        "means must be finite and standard deviations positive".into(),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Log-likelihood of joystick `u` (previous sample `prev`, `dt` [s] ago) under
    /// every plan, into `out`.
    pub(super) fn log_likelihood(
        &self,
        u: [f64; 2],
        prev: [f64; 2],
        dt: f64,
        paths: &PathSet,
        free_time: &[f32],
        out: &mut [f64],
    ) {
        self.mixture(u, prev, dt, paths, free_time, out, f64::ln);
    }

    /// The likelihood itself [1 / deflection²], as [`Self::log_likelihood`]: the
    /// spasm filter works in linear space (no logarithm per plan).
    pub(super) fn likelihood(
        &self,
        u: [f64; 2],
        prev: [f64; 2],
        dt: f64,
        paths: &PathSet,
        free_time: &[f32],
        out: &mut [f64],
    ) {
        self.mixture(u, prev, dt, paths, free_time, out, |l| l);
    }

    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn mixture(
        &self,
        u: [f64; 2],
        prev: [f64; 2],
        dt: f64,
        paths: &PathSet,
        free_time: &[f32],
        out: &mut [f64],
        map: impl Fn(f64) -> f64,
    ) {
        let keep = 1.0 - self.outlier;
        let floor = self.outlier * OUTLIER_DENSITY;
        let gauss = |x: [f64; 2], m: [f64; 2], s: [f64; 2]| {
            let (a, b) = ((x[0] - m[0]) / s[0], (x[1] - m[1]) / s[1]);
            (-0.5 * (a * a + b * b)).exp() / (std::f64::consts::TAU * s[0] * s[1])
        };
        // Undo the hand's lag of `delay` [s]: where the signal is heading.
        let lead = |delay: f64| {
            let at = |k: usize| (u[k] + delay / dt * (u[k] - prev[k])).clamp(-1.2, 1.2);
            [at(0), at(1)]
        };
        match &self.kind {
            UserModelKind::Parametric {
                sigma,
                delay,
                v_max,
                v_reverse_max,
                omega_max,
            } => {
                let x = lead(*delay);
                for (o, p) in out.iter_mut().zip(paths.paths()) {
                    let m = clamped(p.deflection([*v_max, *v_reverse_max, *omega_max]));
                    *o = map(keep * gauss(x, m, *sigma) + floor);
                }
            }
            UserModelKind::Table {
                bins,
                mean,
                std,
                delay,
            } => {
                let x = lead(*delay);
                let nb = bins.len();
                for (i, (o, &tf)) in out.iter_mut().zip(free_time).enumerate() {
                    let b = bins.partition_point(|&e| e < tf as f64).min(nb - 1);
                    let k = i * nb + b;
                    *o = map(keep * gauss(x, mean[k], std[k]) + floor);
                }
            }
        }
    }
}

/// How the previous posterior carries over to the plans of the new tick.
///
/// The path set is fixed in the robot frame, so after the chair has moved plan j of
/// the last tick most resembles plan j now, and plans with a similar command
/// resemble it too: the posterior is spread by a Gaussian kernel of `width` over the
/// plans' commands (normalised deflections), then mixed with a uniform choice at
/// rate `switch_rate` (the driver changes their mind), and weighted by how far each
/// plan is free: a plan blocked right away is seldom meant.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TransitionPrior {
    /// Kernel width over the normalised [forward, turn] command [1].
    pub width: [f64; 2],
    /// Rate of switching to any plan [1/s].
    pub switch_rate: f64,
    /// Weight 1 − exp(−free_time / free_scale) per plan [s]; 0 disables it.
    pub free_scale: f64,
    /// The chair's largest forward, backward speed and turn rate, for normalising
    /// commands [m/s, m/s, rad/s].
    pub limits: [f64; 3],
}

impl Default for TransitionPrior {
    fn default() -> Self {
        Self {
            width: [0.08, 0.08],
            switch_rate: 0.5,
            free_scale: 0.3,
            limits: [1.0, 0.6, 1.0],
        }
    }
}

impl TransitionPrior {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), RecognitionError> {
        let bad = |what, value, why| Err(RecognitionError::BadParameter { what, value, why });
        for (what, v) in [("width[0]", self.width[0]), ("width[1]", self.width[1])] {
            if !(v.is_finite() && v > 0.0) {
                return bad(what, v, "positive and finite");
            }
        }
        if !(self.switch_rate.is_finite() && self.switch_rate >= 0.0) {
            return bad("switch_rate", self.switch_rate, "finite and ≥ 0 per s");
        }
        if !(self.free_scale.is_finite() && self.free_scale >= 0.0) {
            return bad("free_scale", self.free_scale, "finite and ≥ 0 s");
        }
        for (what, v) in [
            ("limits[0]", self.limits[0]),
            ("limits[1]", self.limits[1]),
            ("limits[2]", self.limits[2]),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(what, v, "positive and finite");
            }
        }
        Ok(())
    }

    /// Each plan's command as normalised deflections.
    pub(super) fn commands(&self, paths: &PathSet) -> Vec<[f64; 2]> {
        paths
            .paths()
            .iter()
            .map(|p| p.deflection(self.limits))
            .collect()
    }
}
