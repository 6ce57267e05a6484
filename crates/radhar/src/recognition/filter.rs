//! The Bayesian plan filter: posterior over the local plans, tick after tick.

use crate::paths::PathSet;

use super::model::{TransitionPrior, UserModel};
use super::RecognitionError;

/// Kernel weights below this fraction of a plan's own are dropped (sparse rows).
const KERNEL_CUT: f64 = 1e-3;

/// What an update did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FilterStatus {
    /// The posterior was updated.
    Updated,
    /// Every plan is blocked right away: the posterior was reset to uniform over all
    /// plans (nothing can be recognised; the chair must stop).
    AllBlocked,
    /// Every plan's likelihood underflowed (a signal no plan explains): the
    /// posterior was reset to the transition prior alone.
    Underflow,
}

impl FilterStatus {
    /// Name, as in logs.
    pub fn as_str(self) -> &'static str {
        match self {
            FilterStatus::Updated => "updated",
            FilterStatus::AllBlocked => "all_blocked",
            FilterStatus::Underflow => "underflow",
        }
    }
}

/// The posterior over a path set's plans given the joystick signals so far.
///
/// One update costs a sparse kernel product (the prior) and one likelihood per plan,
/// allocation-free once built.
#[derive(Debug, Clone)]
pub struct PlanFilter {
    paths: PathSet,
    model: UserModel,
    prior_model: TransitionPrior,
    /// CSR rows of the column-normalised transition kernel: plan i draws from plans
    /// `cols[rows[i]..rows[i + 1]]` with weights `vals[..]`.
    rows: Vec<u32>,
    cols: Vec<u32>,
    vals: Vec<f32>,
    post: Vec<f64>,
    prior: Vec<f64>,
    loglik: Vec<f64>,
    prev: [f64; 2],
    started: bool,
    evidence: f64,
}

impl PlanFilter {
    /// A filter over the plans of `paths`, uniform to start with.
    pub fn new(
        paths: &PathSet,
        model: UserModel,
        prior: TransitionPrior,
    ) -> Result<Self, RecognitionError> {
        model.validate(paths)?;
        prior.validate()?;
        let cmds = prior.commands(paths);
        let n = cmds.len();
        let [wv, ww] = prior.width;
        let k = |a: [f64; 2], b: [f64; 2]| {
            let (x, y) = ((a[0] - b[0]) / wv, (a[1] - b[1]) / ww);
            (-0.5 * (x * x + y * y)).exp()
        };
        // Columns normalised: all of plan j's probability goes somewhere.
        let col_sum: Vec<f64> = (0..n)
            .map(|j| {
                (0..n)
                    .map(|i| k(cmds[i], cmds[j]))
                    .filter(|&w| w >= KERNEL_CUT)
                    .sum()
            })
            .collect();
        let (mut rows, mut cols, mut vals) = (vec![0u32], Vec::new(), Vec::new());
        for i in 0..n {
            for j in 0..n {
                let w = k(cmds[i], cmds[j]);
                if w >= KERNEL_CUT {
                    cols.push(j as u32);
                    vals.push((w / col_sum[j]) as f32);
                }
            }
            rows.push(cols.len() as u32);
        }
        Ok(Self {
            paths: paths.clone(),
            model,
            prior_model: prior,
            rows,
            cols,
            vals,
            post: vec![1.0 / n as f64; n],
            prior: vec![0.0; n],
            loglik: vec![0.0; n],
            prev: [0.0; 2],
            started: false,
            evidence: f64::NAN,
        })
    }

    /// The plans.
    pub fn paths(&self) -> &PathSet {
        &self.paths
    }

    /// The user model.
    pub fn user_model(&self) -> &UserModel {
        &self.model
    }

    /// The transition prior.
    pub fn transition_prior(&self) -> &TransitionPrior {
        &self.prior_model
    }

    /// Probability of each plan [1], summing to 1.
    pub fn posterior(&self) -> &[f64] {
        &self.post
    }

    /// The most probable plan.
    pub fn most_likely(&self) -> usize {
        let mut best = 0;
        for (i, &p) in self.post.iter().enumerate() {
            if p > self.post[best] {
                best = i;
            }
        }
        best
    }

    /// Back to the uniform posterior (a new episode).
    pub fn reset(&mut self) {
        let n = self.post.len();
        self.post.fill(1.0 / n as f64);
        self.started = false;
        self.evidence = f64::NAN;
    }

    /// ln p(u_k | u_1..k−1) of the last update [ln of 1 / deflection²]: how well
    /// the model foresaw the joystick signal, the plans summed out. Summed over a
    /// drive it is the log-likelihood of the whole signal under the model (the
    /// DBN's, with the plans hidden), which fitting maximises and which tells two
    /// models apart online. NaN before the first update and after one that found
    /// every plan blocked (nothing to foresee); −∞ after an underflow.
    pub fn log_evidence(&self) -> f64 {
        self.evidence
    }

    /// One tick: the joystick signal `u` [forward, turn] in [−1, 1], every plan's
    /// collision-free time `free_time` [s] (from the collision table, in path
    /// order), `dt` [s] since the last update.
    pub fn update(
        &mut self,
        u: [f64; 2],
        free_time: &[f32],
        dt: f64,
    ) -> Result<FilterStatus, RecognitionError> {
        if !u.iter().all(|x| x.is_finite() && x.abs() <= 1.0) {
            return Err(RecognitionError::BadJoystick(u[0], u[1]));
        }
        let n = self.post.len();
        if free_time.len() != n {
            return Err(RecognitionError::LengthMismatch {
                got: free_time.len(),
                want: n,
            });
        }
        if let Some((index, &value)) = free_time
            .iter()
            .enumerate()
            .find(|(_, t)| !(t.is_finite() && **t >= 0.0))
        {
            return Err(RecognitionError::BadFreeTime { index, value });
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(RecognitionError::BadDt(dt));
        }
        let prev = if self.started { self.prev } else { u };
        self.prev = u;
        self.started = true;

        // The prior: the posterior spread over similar plans, a chance to switch,
        // then weighted by how far each plan is free.
        let eps = 1.0 - (-self.prior_model.switch_rate * dt).exp();
        let scale = self.prior_model.free_scale;
        let mut any_free = false;
        for (i, &tf) in free_time.iter().enumerate() {
            let (a, b) = (self.rows[i] as usize, self.rows[i + 1] as usize);
            let mut s = 0.0f64;
            for (&j, &w) in self.cols[a..b].iter().zip(&self.vals[a..b]) {
                s += w as f64 * self.post[j as usize];
            }
            let tf = tf as f64;
            let free = if scale > 0.0 {
                1.0 - (-tf / scale).exp()
            } else {
                1.0
            };
            any_free |= free > 0.0;
            self.prior[i] = ((1.0 - eps) * s + eps / n as f64) * free;
        }
        if !any_free {
            self.post.fill(1.0 / n as f64);
            self.evidence = f64::NAN;
            return Ok(FilterStatus::AllBlocked);
        }

        // Times the likelihood, in log space.
        self.model
            .log_likelihood(u, prev, dt, &self.paths, free_time, &mut self.loglik);
        let mut top = f64::NEG_INFINITY;
        for (l, &p) in self.loglik.iter_mut().zip(&self.prior) {
            *l += p.ln();
            if *l > top {
                top = *l;
            }
        }
        if !top.is_finite() {
            // No plan explains the signal: keep the prior alone.
            let total: f64 = self.prior.iter().sum();
            for (q, &p) in self.post.iter_mut().zip(&self.prior) {
                *q = p / total;
            }
            self.evidence = f64::NEG_INFINITY;
            return Ok(FilterStatus::Underflow);
        }
        let mut total = 0.0;
        for (q, &l) in self.post.iter_mut().zip(&self.loglik) {
            *q = (l - top).exp();
            total += *q;
        }
        for q in &mut self.post {
            *q /= total;
        }
        let prior_total: f64 = self.prior.iter().sum();
        self.evidence = top + total.ln() - prior_total.ln();
        Ok(FilterStatus::Updated)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recognition::UserModelKind;

    fn filter() -> PlanFilter {
        PlanFilter::new(
            &PathSet::paper_200(),
            UserModel::default(),
            TransitionPrior::default(),
        )
        .unwrap()
    }

    #[test]
    fn the_posterior_follows_the_joystick_and_stays_normalised() {
        let mut f = filter();
        let free = vec![4.0f32; f.paths().len()];
        for _ in 0..20 {
            assert_eq!(
                f.update([0.5, -0.5], &free, 0.1).unwrap(),
                FilterStatus::Updated
            );
            let s: f64 = f.posterior().iter().sum();
            assert!((s - 1.0).abs() < 1e-9);
        }
        let p = f.paths().paths()[f.most_likely()];
        assert!(
            (p.v - 0.5).abs() < 0.15 && (p.omega + 0.5).abs() < 0.15,
            "{p:?}"
        );
    }

    #[test]
    fn the_evidence_is_the_likelihood_summed_over_the_prior() {
        let mut f = filter();
        let free = vec![4.0f32; f.paths().len()];
        assert!(f.log_evidence().is_nan());
        // The likelihood's mean under the (normalised) prior of the update.
        f.update([0.5, -0.5], &free, 0.1).unwrap();
        let mut ll = vec![0.0; f.paths().len()];
        f.model
            .log_likelihood([0.5, -0.5], [0.5, -0.5], 0.1, &f.paths, &free, &mut ll);
        let total: f64 = f.prior.iter().sum();
        let mean = ll
            .iter()
            .zip(&f.prior)
            .map(|(l, p)| l.exp() * p)
            .sum::<f64>()
            / total;
        assert!((f.log_evidence() - mean.ln()).abs() < 1e-9);
        // A signal the posterior expects is better foreseen than one it does not.
        let mut g = f.clone();
        f.update([0.5, -0.5], &free, 0.1).unwrap();
        g.update([-0.5, 0.9], &free, 0.1).unwrap();
        assert!(f.log_evidence() > g.log_evidence() + 1.0);
        f.reset();
        assert!(f.log_evidence().is_nan());
    }

    #[test]
    fn a_table_of_the_plans_commands_with_a_lag_is_the_parametric_model() {
        let paths = PathSet::paper_200();
        let (sigma, delay) = ([0.1, 0.15], 0.08);
        let parametric = UserModel {
            kind: UserModelKind::Parametric {
                sigma,
                delay,
                v_max: 1.0,
                v_reverse_max: 0.6,
                omega_max: 1.0,
            },
            outlier: 0.05,
        };
        let cmds = TransitionPrior::default().commands(&paths);
        let table = UserModel {
            kind: UserModelKind::Table {
                bins: vec![1e9],
                mean: cmds
                    .iter()
                    .map(|c| [c[0].clamp(-1.0, 1.0), c[1].clamp(-1.0, 1.0)])
                    .collect(),
                std: vec![sigma; paths.len()],
                delay,
            },
            outlier: 0.05,
        };
        let free = vec![4.0f32; paths.len()];
        let (mut a, mut b) = (vec![0.0; paths.len()], vec![0.0; paths.len()]);
        // A signal on its way: the lag is undone the same way in both.
        let (u, prev) = ([0.42, -0.3], [0.4, -0.25]);
        parametric.log_likelihood(u, prev, 0.01, &paths, &free, &mut a);
        table.log_likelihood(u, prev, 0.01, &paths, &free, &mut b);
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-12, "{x} vs {y}");
        }
        // The same table with another lag [s].
        let with_delay = |m: &UserModel, d: f64| UserModel {
            kind: match m.kind.clone() {
                UserModelKind::Table {
                    bins, mean, std, ..
                } => UserModelKind::Table {
                    bins,
                    mean,
                    std,
                    delay: d,
                },
                k => k,
            },
            ..m.clone()
        };
        let lagless = with_delay(&table, 0.0);
        lagless.log_likelihood(u, prev, 0.01, &paths, &free, &mut b);
        assert!(a.iter().zip(&b).any(|(x, y)| (x - y).abs() > 0.1));
        let bad = with_delay(&table, -1.0);
        assert!(bad.validate(&paths).is_err());
    }

    #[test]
    fn blocked_plans_lose_probability_and_all_blocked_is_reported() {
        let mut f = filter();
        let n = f.paths().len();
        let mut free = vec![4.0f32; n];
        // Straight ahead is blocked at once: the driver's forward push goes to the
        // nearest free plans instead.
        for (i, p) in f.paths().paths().iter().enumerate() {
            if p.v > 0.0 && p.omega.abs() < 0.2 {
                free[i] = 0.0;
            }
        }
        for _ in 0..10 {
            f.update([1.0, 0.0], &free, 0.1).unwrap();
        }
        let best = f.most_likely();
        assert!(free[best] > 0.0);
        assert_eq!(
            f.update([1.0, 0.0], &vec![0.0; n], 0.1).unwrap(),
            FilterStatus::AllBlocked
        );
        assert!(f.posterior().iter().all(|p| p.is_finite()));
    }

    #[test]
    fn an_outlier_free_model_underflows_and_recovers() {
        let model = UserModel {
            kind: UserModelKind::Parametric {
                sigma: [1e-3, 1e-3],
                delay: 0.0,
                v_max: 1.0,
                v_reverse_max: 0.6,
                omega_max: 1.0,
            },
            outlier: 0.0,
        };
        let paths = PathSet::paper_200();
        let mut f = PlanFilter::new(&paths, model, TransitionPrior::default()).unwrap();
        let free = vec![4.0f32; paths.len()];
        // Between every plan's command by far more than the noise.
        let st = f.update([0.25, 0.987], &free, 0.1).unwrap();
        assert_eq!(st, FilterStatus::Underflow);
        let s: f64 = f.posterior().iter().sum();
        assert!((s - 1.0).abs() < 1e-9 && f.posterior().iter().all(|p| p.is_finite()));
        assert!(f.update([f64::NAN, 0.0], &free, 0.1).is_err());
        assert!(f.update([0.0, 0.0], &free[1..], 0.1).is_err());
        assert!(f.update([0.0, 0.0], &free, 0.0).is_err());
        let mut nan = free.clone();
        nan[7] = f32::NAN;
        // NaN is not equal to itself: match the variant.
        assert!(matches!(
            f.update([0.0, 0.0], &nan, 0.1),
            Err(RecognitionError::BadFreeTime { index: 7, value }) if value.is_nan()
        ));
        nan[7] = -1.0;
        assert!(f.update([0.0, 0.0], &nan, 0.1).is_err());
    }
}
