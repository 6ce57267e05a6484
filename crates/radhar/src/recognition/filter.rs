//! The Bayesian plan filter: posterior over the local plans, tick after tick.

use crate::paths::PathSet;

use super::model::{Spasm, TransitionPrior, UserModel, OUTLIER_DENSITY};
use super::spread::Spread;
use super::RecognitionError;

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
/// One update costs a kernel product (the prior's spread over similar plans: two
/// small matrix products on a grid of commands, see [`Spread`]) and one likelihood
/// per plan, allocation-free once built. With the user model's [`Spasm`] state it filters the
/// pair (plan, in a spasm) exactly: the plan meant while a spasm lasts is the one
/// meant when it began (it neither drifts nor switches), and the spasm's signal says
/// nothing about it. Not a product of the two marginals: the plan that a spasm
/// interrupts must keep its weight beside the plan that the push points at. Which
/// plans are free weighs the plan in both states alike, and not the state: the
/// prediction gives the two states exactly the chain's weights.
#[derive(Debug, Clone)]
pub struct PlanFilter {
    paths: PathSet,
    model: UserModel,
    prior_model: TransitionPrior,
    /// The transition kernel's product.
    spread: Spread,
    post: Vec<f64>,
    prior: Vec<f64>,
    loglik: Vec<f64>,
    prev: [f64; 2],
    started: bool,
    evidence: f64,
    /// With a spasm state, p(plan, not in a spasm) and p(plan, in a spasm) [1]
    /// (`post` is their sum); empty without.
    normal: Vec<f64>,
    held: Vec<f64>,
    /// P(in a spasm | signals so far) [1]: the sum of `held`.
    spasm: f64,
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
        let spread = Spread::new(&cmds, prior.width);
        Ok(Self {
            paths: paths.clone(),
            prior_model: prior,
            spread,
            post: vec![1.0 / n as f64; n],
            prior: vec![0.0; n],
            loglik: vec![0.0; n],
            prev: [0.0; 2],
            started: false,
            evidence: f64::NAN,
            normal: if model.spasm.is_some() {
                vec![1.0 / n as f64; n]
            } else {
                Vec::new()
            },
            held: if model.spasm.is_some() {
                vec![0.0; n]
            } else {
                Vec::new()
            },
            spasm: 0.0,
            model,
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
        self.normal.fill(1.0 / n as f64);
        self.held.fill(0.0);
        self.spasm = 0.0;
    }

    /// Probability that the driver is in a spasm after the last update [1], given
    /// the signals so far: 0 without the user model's spasm state, before the first
    /// update and after a reset. After an update that found every plan blocked or
    /// that underflowed it is the prediction alone (the signal was not weighed).
    pub fn spasm_probability(&self) -> f64 {
        self.spasm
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
        if let Some(spasm) = self.model.spasm {
            return Ok(self.update_spasm(spasm, u, prev, free_time, dt));
        }

        // The prior: the posterior spread over similar plans, a chance to switch,
        // then weighted by how far each plan is free.
        let eps = 1.0 - (-self.prior_model.switch_rate * dt).exp();
        let scale = self.prior_model.free_scale;
        let mut any_free = false;
        self.spread.apply(&self.post, &mut self.prior);
        for (i, &tf) in free_time.iter().enumerate() {
            let s = self.prior[i];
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

    /// [`Self::update`] with a spasm state, its input checked: the joint filter over
    /// (plan, in a spasm), in linear space (each plan's likelihood is at least its
    /// outlier floor; an underflow of the whole is caught below).
    fn update_spasm(
        &mut self,
        spasm: Spasm,
        u: [f64; 2],
        prev: [f64; 2],
        free_time: &[f32],
        dt: f64,
    ) -> FilterStatus {
        let n = self.post.len();
        let (stay, start) = spasm.transition(dt);
        let eps = 1.0 - (-self.prior_model.switch_rate * dt).exp();
        let scale = self.prior_model.free_scale;
        let free_of = |tf: f32| {
            if scale > 0.0 {
                1.0 - (-(tf as f64) / scale).exp()
            } else {
                1.0
            }
        };
        // The prediction, the standard HMM step over (plan, in a spasm): the chain
        // moves the state, and the plan in each state before the move is weighted by
        // how far it is free and normalised within that state. The driver means a
        // free plan, whatever the state; that which plans are free says nothing of
        // the state itself, so the two states' weights are exactly the chain's (a
        // weighting normalised only over the joint would take the weight that the
        // normal state's kernel and switching spread onto blocked plans from it, and
        // not from a held spasm, whose plans do not spread: steady driving among
        // blocked plans would drift into a spasm).
        // First the plan in each state, weighted, unnormalised: not in a spasm (the
        // plans' kernel and switching, in `prior`), in one (kept, in `held`).
        let m = self.spasm;
        let (mut any_free, mut z_normal, mut z_held, mut z_free) = (false, 0.0f64, 0.0f64, 0.0);
        self.spread.apply(&self.normal, &mut self.prior);
        for (i, &tf) in free_time.iter().enumerate() {
            let s = self.prior[i];
            let free = free_of(tf);
            any_free |= free > 0.0;
            // `normal` sums to 1 − m: the switch spreads that much.
            self.prior[i] = ((1.0 - eps) * s + eps * (1.0 - m) / n as f64) * free;
            self.held[i] *= free;
            z_normal += self.prior[i];
            z_held += self.held[i];
            z_free += free;
        }
        let q_pred = stay * m + start * (1.0 - m);
        if !any_free {
            // Nothing to weigh: the plans uniform, the spasm as predicted.
            self.post.fill(1.0 / n as f64);
            self.normal.fill((1.0 - q_pred) / n as f64);
            self.held.fill(q_pred / n as f64);
            self.spasm = q_pred;
            self.evidence = f64::NAN;
            return FilterStatus::AllBlocked;
        }
        // Then each state's plan normalised to its weight (1 − m and m) and moved by
        // the chain: not in a spasm (`prior`: one that goes on, or a spasm that ends,
        // its plan kept); in a spasm, one that starts (into `post`, its plan the
        // normal one) and one that goes on (`held`): their signals' densities differ.
        // A held spasm whose plans are all blocked takes the normal state's plan (the
        // driver means one that driving would); a normal state with no free plan in
        // its kernel (no switching), any free plan alike.
        let by_free = z_normal <= 0.0;
        let (c_normal, c_held) = (
            if by_free {
                1.0 / z_free
            } else {
                1.0 / z_normal
            },
            if z_held > 0.0 { m / z_held } else { 0.0 },
        );
        let held_as_normal = z_held <= 0.0 && m > 0.0;
        let mut prior_total = 0.0f64;
        for (i, &tf) in free_time.iter().enumerate() {
            let plan = if by_free { free_of(tf) } else { self.prior[i] } * c_normal;
            let held = if held_as_normal {
                m * plan
            } else {
                c_held * self.held[i]
            };
            let normal = (1.0 - m) * plan;
            self.prior[i] = (1.0 - start) * normal + (1.0 - stay) * held;
            self.post[i] = start * normal;
            self.held[i] = stay * held;
            prior_total += self.prior[i] + self.post[i] + self.held[i];
        }
        // `prior_total` is 1 but for rounding: the two states' weights.
        self.model
            .likelihood(u, prev, dt, &self.paths, free_time, &mut self.loglik);
        // Sums of the normal prior, of it times the likelihood, and of the spasms
        // that start and that go on.
        let (mut s_a, mut s_al, mut s_o, mut s_h) = (0.0, 0.0, 0.0, 0.0);
        for (((l, &p), &o), &h) in self
            .loglik
            .iter_mut()
            .zip(&self.prior)
            .zip(&self.post)
            .zip(&self.held)
        {
            *l *= p;
            s_a += p;
            s_al += *l;
            s_o += o;
            s_h += h;
        }
        // A spasm's first sample is uniform; a held one is as likely as driving.
        let onset = OUTLIER_DENSITY;
        let held = if s_a > 0.0 { s_al / s_a } else { 0.0 };
        let total = s_al + onset * s_o + held * s_h;
        if !(total.is_finite() && total >= f64::MIN_POSITIVE) {
            // No plan explains the signal: keep the prior alone, the spasm as
            // predicted.
            let mut q = 0.0;
            for (((post, a), b), &p) in self
                .post
                .iter_mut()
                .zip(&mut self.normal)
                .zip(&mut self.held)
                .zip(&self.prior)
            {
                *a = p / prior_total;
                *b = (*b + *post) / prior_total;
                *post = *a + *b;
                q += *b;
            }
            self.spasm = q.min(1.0);
            self.evidence = f64::NEG_INFINITY;
            return FilterStatus::Underflow;
        }
        let mut q = 0.0;
        for (((post, a), b), &l) in self
            .post
            .iter_mut()
            .zip(&mut self.normal)
            .zip(&mut self.held)
            .zip(&self.loglik)
        {
            *a = l / total;
            *b = (onset * *post + held * *b) / total;
            *post = *a + *b;
            q += *b;
        }
        self.spasm = q.min(1.0);
        self.evidence = total.ln() - prior_total.ln();
        FilterStatus::Updated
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
            spasm: None,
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
            spasm: None,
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
            spasm: None,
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

#[cfg(test)]
mod spasm_tests {
    use super::*;
    use crate::recognition::{plan_commands, Spasm};
    use proptest::prelude::*;

    const SPASM: Spasm = Spasm {
        onset_rate: 0.2,
        duration: 0.4,
    };

    /// The plan commanding nearest to `c` [1].
    fn nearest(cmds: &[[f64; 2]], c: [f64; 2]) -> usize {
        let d = |a: [f64; 2]| (a[0] - c[0]).hypot(a[1] - c[1]);
        (0..cmds.len())
            .min_by(|&i, &j| d(cmds[i]).total_cmp(&d(cmds[j])))
            .unwrap()
    }

    fn filter(spasm: Option<Spasm>) -> PlanFilter {
        let model = UserModel {
            spasm,
            ..UserModel::broad()
        };
        PlanFilter::new(&PathSet::paper_200(), model, TransitionPrior::default()).unwrap()
    }

    /// Posterior mass of the plans commanding within 0.1 of `c` [1].
    fn mass_near(f: &PlanFilter, cmds: &[[f64; 2]], c: [f64; 2]) -> f64 {
        f.posterior()
            .iter()
            .zip(cmds)
            .filter(|(_, d)| (d[0] - c[0]).hypot(d[1] - c[1]) <= 0.1)
            .map(|(p, _)| p)
            .sum()
    }

    #[test]
    fn without_a_spasm_the_model_and_filter_are_as_before() {
        // The old JSON reads as no spasm, and a model without one writes as it did.
        let old = r#"{"kind":{"parametric":{"sigma":[0.15,0.2],"delay":0.0,"v_max":1.0,"v_reverse_max":0.6,"omega_max":1.0}},"outlier":0.02}"#;
        let parsed: UserModel = serde_json::from_str(old).unwrap();
        assert_eq!(parsed, UserModel::broad());
        assert_eq!(serde_json::to_string(&UserModel::broad()).unwrap(), old);
        // Bit for bit the log-space filter: against the formula of one update.
        let mut f = filter(None);
        let n = f.paths().len();
        let free: Vec<f32> = (0..n).map(|i| (i % 7) as f32 * 0.5).collect();
        for k in 0..50 {
            let u = [0.6 * (k as f64 * 0.1).cos(), 0.5 * (k as f64 * 0.07).sin()];
            let before = f.clone();
            f.update(u, &free, 0.01).unwrap();
            let eps = 1.0 - (-0.5f64 * 0.01).exp();
            let mut ll = vec![0.0; n];
            let prev = if k == 0 { u } else { before.prev };
            f.model
                .log_likelihood(u, prev, 0.01, &f.paths, &free, &mut ll);
            let mut l = vec![0.0; n];
            let mut spread = vec![0.0; n];
            f.spread.clone().apply(&before.post, &mut spread);
            for i in 0..n {
                let s = spread[i];
                let p =
                    ((1.0 - eps) * s + eps / n as f64) * (1.0 - (-(free[i] as f64) / 0.3).exp());
                l[i] = ll[i] + p.ln();
            }
            let top = l.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let e: Vec<f64> = l.iter().map(|x| (x - top).exp()).collect();
            let total: f64 = e.iter().sum();
            for (x, y) in f.posterior().iter().zip(&e) {
                assert_eq!(*x, y / total);
            }
            assert_eq!(f.spasm_probability(), 0.0);
        }
    }

    /// Holds plan A for 1 s, pushes toward a far plan B for 0.4 s (40 ticks), then
    /// back to A: the mass near A at the push's last tick and at the first tick
    /// back, and the spasm probability before, at the end of and 1 s after it.
    fn push(spasm: Option<Spasm>) -> (f64, f64, [f64; 3]) {
        let mut f = filter(spasm);
        let cmds = plan_commands(f.paths(), [1.0, 0.6, 1.0]);
        let (a, b) = (
            cmds[nearest(&cmds, [0.6, 0.2])],
            cmds[nearest(&cmds, [0.2, -0.8])],
        );
        let free = vec![4.0f32; cmds.len()];
        let (mut end, mut back, mut q) = (0.0, 0.0, [0.0; 3]);
        for k in 0..240 {
            let u = if (100..140).contains(&k) { b } else { a };
            f.update(u, &free, 0.01).unwrap();
            match k {
                99 => q[0] = f.spasm_probability(),
                139 => (end, q[1]) = (mass_near(&f, &cmds, a), f.spasm_probability()),
                140 => back = mass_near(&f, &cmds, a),
                239 => q[2] = f.spasm_probability(),
                _ => {}
            }
        }
        (end, back, q)
    }

    #[test]
    fn a_held_push_is_one_event() {
        let (iid_end, iid_back, _) = push(None);
        let (end, back, q) = push(Some(SPASM));
        // The i.i.d. outliers give A up; the spasm keeps some of it through the push
        // and has it back on the first tick after.
        assert!(iid_end < 1e-3, "{iid_end}");
        assert!(end > 10.0 * iid_end && end > 0.01, "{end} vs {iid_end}");
        assert!(back > 0.15 && back > 2.0 * iid_back, "{back} vs {iid_back}");
        // The spasm is likelier in the push than in steady driving, and fades after.
        assert!(q[1] > 5.0 * q[0] && q[2] < q[1], "{q:?}");
    }

    #[test]
    fn a_real_switch_is_followed_within_a_second() {
        let mut f = filter(Some(SPASM));
        let cmds = plan_commands(f.paths(), [1.0, 0.6, 1.0]);
        let (a, b) = (
            cmds[nearest(&cmds, [0.6, 0.2])],
            cmds[nearest(&cmds, [0.2, -0.8])],
        );
        let free = vec![4.0f32; cmds.len()];
        for k in 0..200 {
            f.update(if k < 100 { a } else { b }, &free, 0.01).unwrap();
        }
        let m = cmds[f.most_likely()];
        assert!((m[0] - b[0]).hypot(m[1] - b[1]) <= 0.1, "{m:?}");
        assert!(mass_near(&f, &cmds, b) > 0.3 && f.spasm_probability() < 0.1);
    }

    #[test]
    fn a_bad_spasm_is_refused_by_name() {
        let paths = PathSet::paper_200();
        for (spasm, what) in [
            (
                Spasm {
                    onset_rate: -1.0,
                    duration: 0.4,
                },
                "spasm.onset_rate",
            ),
            (
                Spasm {
                    onset_rate: f64::NAN,
                    duration: 0.4,
                },
                "spasm.onset_rate",
            ),
            (
                Spasm {
                    onset_rate: 0.2,
                    duration: 0.0,
                },
                "spasm.duration",
            ),
            (
                Spasm {
                    onset_rate: 0.2,
                    duration: f64::INFINITY,
                },
                "spasm.duration",
            ),
        ] {
            let model = UserModel {
                spasm: Some(spasm),
                ..UserModel::broad()
            };
            let e = PlanFilter::new(&paths, model, TransitionPrior::default()).unwrap_err();
            assert!(
                matches!(e, RecognitionError::BadParameter { what: w, .. } if w == what),
                "{e}"
            );
        }
        let model: Result<UserModel, _> = serde_json::from_str(
            r#"{"kind":{"parametric":{"sigma":[0.1,0.1],"delay":0.0,"v_max":1.0,"v_reverse_max":0.6,"omega_max":1.0}},"outlier":0.02,"spasm":{"onset_rate":0.2,"duraton":0.4}}"#,
        );
        assert!(model.is_err());
    }

    /// The spasm probability over 2 s of steady driving of (0.5, 0.1) with a little
    /// noise (uniform within ±0.08, fixed seed) at 100 Hz, among plans free for
    /// `free` [s].
    fn steady_drive(free: &[f32]) -> Vec<f64> {
        let mut f = filter(Some(SPASM));
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut noise = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 0.16 - 0.08
        };
        (0..200)
            .map(|_| {
                let u = [0.5 + noise(), 0.1 + noise()];
                assert_eq!(f.update(u, free, 0.01).unwrap(), FilterStatus::Updated);
                f.spasm_probability()
            })
            .collect()
    }

    #[test]
    fn steady_driving_among_blocked_plans_is_not_taken_for_a_spasm() {
        use crate::collision::reference::first_contact;
        use crate::geometry::Footprint;
        let paths = PathSet::paper_200();
        let n = paths.len();
        let all_free = vec![4.0f32; n];
        let one_in_seven: Vec<f32> = (0..n).map(|i| if i % 7 == 0 { 0.0 } else { 4.0 }).collect();
        // A doorway 0.9 m wide 0.5 m ahead of the footrests, a wall 0.12 m right of
        // the chair: the exact free time of each plan for the wheelchair's footprint.
        let walls = [
            [0.8, -3.0, 0.9, -0.45],
            [0.8, 0.45, 0.9, 3.0],
            [-3.0, -0.55, 0.8, -0.45],
        ];
        let fp = Footprint::wheelchair();
        let scene: Vec<f32> = paths
            .paths()
            .iter()
            .map(|p| first_contact(p, &fp, &walls, 0.0, 0.0).unwrap_or(p.horizon) as f32)
            .collect();
        let short = scene.iter().filter(|&&t| t < 0.5).count();
        assert!(
            3 * short > n && scene.iter().any(|&t| t > 1.0),
            "{short} of {n}"
        );
        let mut peaks = [0.0; 3];
        for (k, free) in [&all_free, &one_in_seven, &scene].into_iter().enumerate() {
            let q = steady_drive(free);
            eprintln!(
                "scene {k}: q at 0.1, 0.5, 1, 2 s: {:.4} {:.4} {:.4} {:.4}",
                q[9], q[49], q[99], q[199]
            );
            peaks[k] = q.iter().copied().fold(0.0, f64::max);
        }
        // The chain alone would settle at 0.2 / (0.2 + 1 / 0.4) = 0.074; driving
        // that the plans explain keeps it below. Which plans are free changes that
        // little: blocked plans alone take no weight from driving.
        assert!(peaks.iter().all(|&q| q < 0.15), "{peaks:?}");
        assert!(
            peaks[1] < 2.0 * peaks[0] && peaks[2] < 2.0 * peaks[0],
            "{peaks:?}"
        );
    }

    #[test]
    fn a_held_plan_that_becomes_blocked_loses_its_mass_not_the_spasm() {
        let mut f = filter(Some(SPASM));
        let cmds = plan_commands(f.paths(), [1.0, 0.6, 1.0]);
        let (a, b) = (
            cmds[nearest(&cmds, [0.6, 0.2])],
            cmds[nearest(&cmds, [0.2, -0.8])],
        );
        let mut free = vec![4.0f32; cmds.len()];
        for k in 0..110 {
            f.update(if k < 100 { a } else { b }, &free, 0.01).unwrap();
        }
        let q = f.spasm_probability();
        assert!(mass_near(&f, &cmds, a) > 0.01 && q > 0.05, "{q}");
        // Plan A and its neighbours blocked in the push: no state keeps them, and
        // the spasm keeps its weight (which plans are free says nothing of it).
        for (t, c) in free.iter_mut().zip(&cmds) {
            if (c[0] - a[0]).hypot(c[1] - a[1]) <= 0.15 {
                *t = 0.0;
            }
        }
        f.update(b, &free, 0.01).unwrap();
        assert_eq!(mass_near(&f, &cmds, a), 0.0);
        let s: f64 = f.posterior().iter().sum();
        assert!((s - 1.0).abs() < 1e-9 && f.spasm_probability() > 0.05);
    }

    proptest! {
        #[test]
        fn the_spasm_probability_stays_a_probability(
            ticks in proptest::collection::vec(
                ((-1.0f64..=1.0, -1.0f64..=1.0), 0.0f32..2.0, 1e-4f64..0.5, 0u8..4),
                1..60,
            ),
            onset in 0.0f64..50.0,
            duration in 1e-3f64..10.0,
            outlier in 0.0f64..0.5,
        ) {
            let model = UserModel {
                spasm: Some(Spasm { onset_rate: onset, duration }),
                outlier,
                ..UserModel::broad()
            };
            let paths = PathSet::paper_200();
            let mut f = PlanFilter::new(&paths, model, TransitionPrior::default()).unwrap();
            // Each tick's plans all free for `tf`, all blocked, one in seven blocked,
            // or a few in fifty free (a held spasm's plans may all be blocked).
            for ((u0, u1), tf, dt, scene) in ticks {
                let blocked = scene == 1;
                let free: Vec<f32> = (0..paths.len())
                    .map(|i| match scene {
                        1 => 0.0,
                        2 if i % 7 == 0 => 0.0,
                        3 if i % 50 >= 3 => 0.0,
                        _ => tf,
                    })
                    .collect();
                f.update([u0, u1], &free, dt).unwrap();
                let q = f.spasm_probability();
                prop_assert!(q.is_finite() && (0.0..=1.0).contains(&q), "{}", q);
                let s: f64 = f.posterior().iter().sum();
                prop_assert!(f.posterior().iter().all(|p| p.is_finite()) && (s - 1.0).abs() < 1e-9);
                prop_assert!(!f.log_evidence().is_nan() || blocked || tf == 0.0);
            }
            f.reset();
            prop_assert_eq!(f.spasm_probability(), 0.0);
        }
    }
}
