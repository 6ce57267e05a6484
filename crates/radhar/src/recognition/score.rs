//! How well a posterior names the plan the driver means: one scorer, one tie rule,
//! one blocked rule, for the episode's metrics and for `radhar.recognition.score`
//! alike.
//!
//! **Ties count against the true plan**: its rank is the number of *other* plans at
//! least as probable, so it is a top-1 hit only when it is strictly the most
//! probable. A uniform posterior names no plan and scores no hit; counting a tie as a
//! hit would credit it with one for every tick (and picking the first index of a tie
//! would credit it whenever the true plan happens to come first).
//!
//! **Blocked ticks are counted apart**: a tick is *blocked* when every plan's
//! collision-free time the filter saw is 0 s (the filter's
//! [`FilterStatus::AllBlocked`](super::FilterStatus::AllBlocked): it resets the
//! posterior to uniform, which carries no information). Such a tick is never a hit
//! and is left out of every rate and mean; [`RecognitionScore::blocked_ticks`] says
//! how many there were.
//!
//! **In command space**: among 1000 plans many neighbours command nearly the same
//! motion, so beside the index the scorer asks whether the posterior names the
//! right *command*. A plan's command is its joystick deflection
//! ([`plan_commands`](super::plan_commands)): v / v_max forward, v / v_reverse_max
//! backward, ω / ω_max, each clamped to [−1, 1]; distances between commands are
//! Euclidean in that square [1]. Plan j is *within δ* of the meant plan k when
//! d(c_j, c_k) ≤ δ (the boundary counts as within).
//!
//! ```
//! use radhar::recognition::score::{rank, score, Tally};
//! assert_eq!(rank(&[0.5, 0.5], 1), 1); // a tie is no hit
//! assert_eq!(rank(&[0.2, 0.8], 1), 0);
//! let s = score(&[0.5, 0.5, 0.2, 0.8], 2, &[1, 1], None, None, 0.1).unwrap();
//! assert_eq!((s.ticks, s.top1), (2, 0.5));
//! // Plan 0 commands (0.95, 0), plan 1 (1, 0): within 0.1 of each other.
//! let mut t = Tally::new(Some(vec![[0.95, 0.0], [1.0, 0.0]]), 0.1).unwrap();
//! t.add(&[0.7, 0.3], 1);
//! t.add_blocked();
//! let s = t.finish().unwrap();
//! assert_eq!((s.ticks, s.blocked_ticks, s.top1, s.top1_within), (1, 1, 0.0, Some(1.0)));
//! ```

use super::RecognitionError;

/// Probability floor in the log loss [1], so that one tick with zero mass on the true
/// plan does not make it infinite.
pub const LOG_LOSS_FLOOR: f64 = 1e-12;

/// The default tolerance δ in command space [1, normalised deflection] (see the
/// module's documentation): a tenth of the joystick's half-range.
pub const DEFAULT_DELTA: f64 = 0.1;

/// Rank of plan `plan` in `posterior` [1]: how many other plans are at least as
/// probable (0: strictly the most probable). A NaN on either side counts against it.
pub fn rank(posterior: &[f64], plan: usize) -> usize {
    let p = posterior[plan];
    posterior
        .iter()
        .enumerate()
        .filter(|&(k, &q)| k != plan && q.partial_cmp(&p) != Some(std::cmp::Ordering::Less))
        .count()
}

/// Whether a tick is blocked (see the module's documentation): every plan's
/// collision-free time is 0 s (a negative or NaN one counts as not free too).
///
/// The filter's own verdict ([`FilterStatus::AllBlocked`](super::FilterStatus)) is
/// the same for its free-time weight 1 − exp(−t / free_scale) with free_scale > 0,
/// since the collision table's times are 0 or at least one pose step; with
/// free_scale = 0 the filter ignores free times and never says so. The episode
/// counts the filter's verdict, a follower of the acting filter this rule.
pub fn blocked(free_time: &[f32]) -> bool {
    !free_time.iter().any(|&t| t > 0.0)
}

/// The plan whose command (of `commands`, normalised deflections) is nearest to the
/// deflection `c` [1] (the first of a tie); `None` when there is no plan or `c` is
/// not finite.
pub fn nearest(commands: &[[f64; 2]], c: [f64; 2]) -> Option<usize> {
    if !c.iter().all(|x| x.is_finite()) {
        return None;
    }
    let mut best: Option<(usize, f64)> = None;
    for (k, &q) in commands.iter().enumerate() {
        let d = distance(q, c);
        if best.is_none_or(|(_, b)| d < b) {
            best = Some((k, d));
        }
    }
    best.map(|(k, _)| k)
}

/// The normalised distance between two commands [1] (Euclidean, in deflections).
fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Scores of a run of posteriors against the plan meant at each tick.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RecognitionScore {
    /// Ticks scored [1]: those with a true plan that were not blocked. Every rate and
    /// mean below is over these.
    pub ticks: usize,
    /// Ticks with a true plan on which every plan was blocked [1]: counted apart,
    /// never hits, in no rate.
    pub blocked_ticks: usize,
    /// Mean posterior probability of the true plan [1].
    pub true_plan_mass: f64,
    /// Share of ticks whose true plan has rank 0 ([`rank`]) [1].
    pub top1: f64,
    /// Share of ticks whose true plan has rank below 5 [1].
    pub top5: f64,
    /// Mean of −ln p(true plan), p floored at [`LOG_LOSS_FLOOR`] [nat].
    pub log_loss: f64,
    /// Share of ticks on which the most probable plan (rank 0: strictly the most
    /// probable, so a tie at the top is no hit) commands within δ of the true plan
    /// [1]; `None` without the plans' commands.
    pub top1_within: Option<f64>,
    /// Share of ticks on which some plan of rank below 5 commands within δ of the
    /// true plan [1]; `None` without the plans' commands.
    pub top5_within: Option<f64>,
    /// Mean posterior mass of the plans commanding within δ of the true plan [1]
    /// (the true plan's own included); `None` without the plans' commands.
    pub mass_within: Option<f64>,
    /// Mean expected command error: Σ_j p_j · d(c_j, c_true), the posterior-weighted
    /// normalised distance of each plan's command to the true plan's [1, deflection];
    /// `None` without the plans' commands.
    pub command_error: Option<f64>,
    /// The tolerance δ of the `_within` scores [1, deflection].
    pub delta: f64,
    /// Per scored tick: the true plan's probability [1].
    pub mass: Vec<f64>,
    /// Per scored tick: the true plan's rank [1].
    pub rank: Vec<usize>,
}

/// The running sums of a [`RecognitionScore`], fed one tick at a time (the episode
/// scores its recognition updates with it, [`score`] a table of posteriors).
#[derive(Debug, Clone)]
pub struct Tally {
    commands: Option<Vec<[f64; 2]>>,
    delta: f64,
    count: u64,
    blocked: usize,
    mass: f64,
    top1: u64,
    top5: u64,
    log_loss: f64,
    top1_within: u64,
    top5_within: u64,
    mass_within: f64,
    command_error: f64,
    per_mass: Vec<f64>,
    per_rank: Vec<usize>,
    keep: bool,
}

impl Tally {
    /// A tally against plans commanding `commands` (normalised deflections, in plan
    /// order; `None`: no command-space scores) with tolerance `delta` [1], finite
    /// and ≥ 0. Keeps the per-tick mass and rank.
    pub fn new(commands: Option<Vec<[f64; 2]>>, delta: f64) -> Result<Self, RecognitionError> {
        if !(delta.is_finite() && delta >= 0.0) {
            return Err(RecognitionError::BadParameter {
                what: "delta",
                value: delta,
                why: "finite and ≥ 0",
            });
        }
        if let Some((k, c)) = commands
            .iter()
            .flatten()
            .enumerate()
            .find(|(_, c)| !c.iter().all(|x| x.is_finite()))
        {
            return Err(RecognitionError::BadScore(format!(
                "plan {k}'s command ({}, {}) must be finite",
                c[0], c[1]
            )));
        }
        Ok(Self {
            commands,
            delta,
            count: 0,
            blocked: 0,
            mass: 0.0,
            top1: 0,
            top5: 0,
            log_loss: 0.0,
            top1_within: 0,
            top5_within: 0,
            mass_within: 0.0,
            command_error: 0.0,
            per_mass: Vec::new(),
            per_rank: Vec::new(),
            keep: true,
        })
    }

    /// The tally without the per-tick arrays (for an endless run).
    pub fn without_per_tick(mut self) -> Self {
        self.keep = false;
        self
    }

    /// Ticks scored so far.
    pub fn ticks(&self) -> usize {
        self.count as usize
    }

    /// Counts a blocked tick apart.
    pub fn add_blocked(&mut self) {
        self.blocked += 1;
    }

    /// Scores one tick's `posterior` against the true plan `truth`, an index into it
    /// (the caller checks it: it panics outside). With commands, their number must
    /// be the posterior's (checked by [`score`]; the episode's come from its table).
    pub fn add(&mut self, posterior: &[f64], truth: usize) {
        let p = posterior[truth];
        // The 2nd and 6th largest values (NaN as +∞, so that it counts against):
        // plan j has rank < k exactly when p_j > the (k+1)-th largest value.
        let mut top = [f64::NEG_INFINITY; 6];
        for &q in posterior {
            let q = if q.is_nan() { f64::INFINITY } else { q };
            if q > top[5] {
                let mut i = 5;
                while i > 0 && top[i - 1] < q {
                    top[i] = top[i - 1];
                    i -= 1;
                }
                top[i] = q;
            }
        }
        let r = if self.keep { rank(posterior, truth) } else { 0 };
        self.count += 1;
        self.mass += p;
        self.top1 += (p > top[1]) as u64;
        self.top5 += (p > top[5]) as u64;
        self.log_loss -= p.max(LOG_LOSS_FLOOR).ln();
        if let Some(cmds) = &self.commands {
            let meant = cmds[truth];
            let (mut hit1, mut hit5) = (false, false);
            for (&q, &c) in posterior.iter().zip(cmds) {
                let d = distance(c, meant);
                let near = d <= self.delta;
                if near {
                    self.mass_within += q;
                    hit1 |= q > top[1];
                    hit5 |= q > top[5];
                }
                self.command_error += q * d;
            }
            self.top1_within += hit1 as u64;
            self.top5_within += hit5 as u64;
        }
        if self.keep {
            self.per_mass.push(p);
            self.per_rank.push(r);
        }
    }

    /// The score so far; `None` when no tick was scored.
    pub fn finish(&self) -> Option<RecognitionScore> {
        if self.count == 0 {
            return None;
        }
        let n = self.count as f64;
        let cmd = |x: f64| self.commands.as_ref().map(|_| x / n);
        Some(RecognitionScore {
            ticks: self.count as usize,
            blocked_ticks: self.blocked,
            true_plan_mass: self.mass / n,
            top1: self.top1 as f64 / n,
            top5: self.top5 as f64 / n,
            log_loss: self.log_loss / n,
            top1_within: cmd(self.top1_within as f64),
            top5_within: cmd(self.top5_within as f64),
            mass_within: cmd(self.mass_within),
            command_error: cmd(self.command_error),
            delta: self.delta,
            mass: self.per_mass.clone(),
            rank: self.per_rank.clone(),
        })
    }

    /// Blocked ticks so far.
    pub fn blocked_ticks(&self) -> usize {
        self.blocked
    }

    /// The plans' commands it scores against (normalised deflections).
    pub fn commands(&self) -> Option<&[[f64; 2]]> {
        self.commands.as_deref()
    }
}

/// Scores `posteriors` (T rows of `plans` probabilities, row after row) against
/// `truth` (T plan indices; negative: no plan meant yet, left out). `blocked`
/// (T flags, see [`blocked`]) marks the ticks counted apart; `commands` (one
/// normalised deflection per plan, [`plan_commands`](super::plan_commands)) gives
/// the command-space scores within `delta` [1].
pub fn score(
    posteriors: &[f64],
    plans: usize,
    truth: &[i64],
    blocked: Option<&[bool]>,
    commands: Option<&[[f64; 2]]>,
    delta: f64,
) -> Result<RecognitionScore, RecognitionError> {
    let bad = |m: String| Err(RecognitionError::BadScore(m));
    if plans == 0 || posteriors.len() != plans * truth.len() {
        return bad(format!(
            "posteriors must be {} ticks × {plans} plans, got {} values",
            truth.len(),
            posteriors.len()
        ));
    }
    if let Some(b) = blocked.filter(|b| b.len() != truth.len()) {
        return bad(format!(
            "blocked must have one flag per tick ({}), got {}",
            truth.len(),
            b.len()
        ));
    }
    if let Some(c) = commands.filter(|c| c.len() != plans) {
        return bad(format!(
            "commands must have one (forward, turn) per plan ({plans}), got {}",
            c.len()
        ));
    }
    let mut tally = Tally::new(commands.map(<[_]>::to_vec), delta)?;
    for (i, (row, &t)) in posteriors.chunks_exact(plans).zip(truth).enumerate() {
        if t < 0 {
            continue;
        }
        let Some(k) = usize::try_from(t).ok().filter(|&k| k < plans) else {
            return bad(format!(
                "a true plan index ({t}) is not a plan of the posteriors"
            ));
        };
        if blocked.is_some_and(|b| b[i]) {
            tally.add_blocked();
        } else {
            tally.add(row, k);
        }
    }
    match tally.finish() {
        Some(s) => Ok(s),
        None if tally.blocked_ticks() > 0 => bad(format!(
            "every tick with a true plan ({}) was blocked: nothing to score",
            tally.blocked_ticks()
        )),
        None => bad("no tick has a true plan".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(post: &[f64], plans: usize, truth: &[i64]) -> RecognitionScore {
        score(post, plans, truth, None, None, DEFAULT_DELTA).unwrap()
    }

    #[test]
    fn ties_count_against_the_true_plan() {
        // A uniform posterior is never a hit, whichever plan is meant.
        for k in 0..4 {
            assert_eq!(rank(&[0.25; 4], k), 3);
        }
        let r = s(&[0.5, 0.5], 2, &[1]);
        assert_eq!((r.top1, r.top5), (0.0, 1.0));
        // Tied for second: rank 2, not 1.
        assert_eq!(rank(&[0.6, 0.2, 0.2], 2), 2);
        assert_eq!(rank(&[0.6, 0.2, 0.2], 0), 0);
        // Six plans tied: no top-5 hit either (five others at least as probable).
        let r = s(&[1.0 / 6.0; 6], 6, &[3]);
        assert_eq!((r.top1, r.top5), (0.0, 0.0));
        // Five tied ahead of one: the fifth of them has rank 4, a top-5 hit.
        let r = s(&[0.19, 0.19, 0.19, 0.19, 0.19, 0.05], 6, &[4]);
        assert_eq!((r.top1, r.top5), (0.0, 1.0));
        assert_eq!(r.rank, vec![4]);
    }

    #[test]
    fn top_k_agrees_with_the_rank_everywhere() {
        // The threshold test (p > the (k+1)-th largest) against the rank itself.
        let rows: [&[f64]; 5] = [
            &[0.1, 0.3, 0.3, 0.2, 0.05, 0.05, 0.0],
            &[0.0; 7],
            &[f64::NAN, 0.5, 0.5, 0.0, 0.0, 0.0, 0.0],
            &[0.9, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0],
            &[0.2, 0.2, 0.2, 0.1, 0.1, 0.1, 0.1],
        ];
        for row in rows {
            for k in 0..row.len() {
                let r = s(row, row.len(), &[k as i64]);
                let want = rank(row, k);
                assert_eq!(r.top1, (want < 1) as u8 as f64, "{row:?} {k}");
                assert_eq!(r.top5, (want < 5) as u8 as f64, "{row:?} {k}");
            }
        }
    }

    #[test]
    fn blocked_ticks_are_counted_apart_and_in_no_rate() {
        // Tick 0: a hit; tick 1 blocked (uniform, and meant plan 0); tick 2 no
        // truth; tick 3 a miss.
        let post = [0.9, 0.1, 0.5, 0.5, 0.5, 0.5, 0.4, 0.6];
        let r = score(
            &post,
            2,
            &[0, 0, -1, 0],
            Some(&[false, true, false, false]),
            None,
            0.1,
        )
        .unwrap();
        assert_eq!((r.ticks, r.blocked_ticks), (2, 1));
        assert_eq!((r.top1, r.top5), (0.5, 1.0));
        assert!((r.true_plan_mass - 0.65).abs() < 1e-12);
        let ll = -(0.9f64.ln() + 0.4f64.ln()) / 2.0;
        assert!((r.log_loss - ll).abs() < 1e-12);
        assert_eq!(r.mass, vec![0.9, 0.4]);
        // All blocked: nothing to score, said so.
        let e = score(&[0.5, 0.5], 2, &[0], Some(&[true]), None, 0.1).unwrap_err();
        assert!(e.to_string().contains("blocked"), "{e}");
        assert!(blocked(&[0.0, 0.0]) && !blocked(&[0.0, 0.02]) && blocked(&[]));
    }

    #[test]
    fn command_space_scores_by_hand() {
        // Commands: plan 0 (1, 0), plan 1 (0.9, 0) at 0.1 exactly, plan 2 (0.5, 0.5)
        // at √0.5, plan 3 (0.85, 0) at 0.15.
        let cmds = [[1.0, 0.0], [0.9, 0.0], [0.5, 0.5], [0.85, 0.0]];
        // Meant plan 0, most probable plan 1: a miss by index, a hit within δ = 0.1
        // (on the boundary), a miss within δ = 0.09.
        let post = [0.2, 0.5, 0.1, 0.2];
        let r = score(&post, 4, &[0], None, Some(&cmds), 0.1).unwrap();
        assert_eq!(
            (r.top1, r.top1_within, r.top5_within),
            (0.0, Some(1.0), Some(1.0))
        );
        assert!((r.mass_within.unwrap() - 0.7).abs() < 1e-12);
        let err = 0.5 * 0.1 + 0.1 * 0.5f64.sqrt() + 0.2 * 0.15;
        assert!((r.command_error.unwrap() - err).abs() < 1e-12);
        let r = score(&post, 4, &[0], None, Some(&cmds), 0.09).unwrap();
        assert_eq!(r.top1_within, Some(0.0));
        // Plans 0 and 3 are within 0.15 of one another, plan 1 is not within 0.1 of 3.
        assert_eq!(r.top5_within, Some(1.0)); // the true plan itself is in the top 5
        assert!((r.mass_within.unwrap() - 0.2).abs() < 1e-12);
        // Meant plan 2: the top plan (1) is far; mass within δ is its own 0.1.
        let r = score(&post, 4, &[2], None, Some(&cmds), 0.1).unwrap();
        assert_eq!((r.top1_within, r.mass_within), (Some(0.0), Some(0.1)));
    }

    #[test]
    fn a_uniform_posterior_names_no_command() {
        // Every plan at the same command: a uniform posterior is still no top-1 hit
        // (a tie names no plan), but all its mass is within δ and the error is 0.
        let cmds = [[0.5, 0.0]; 4];
        let r = score(&[0.25; 4], 4, &[2], None, Some(&cmds), 0.1).unwrap();
        assert_eq!((r.top1_within, r.top5_within), (Some(0.0), Some(1.0)));
        assert_eq!((r.mass_within, r.command_error), (Some(1.0), Some(0.0)));
        // A tie at the top between two plans both within δ: still no top-1 hit.
        let cmds = [[0.5, 0.0], [0.55, 0.0], [-1.0, 0.0]];
        let r = score(&[0.4, 0.4, 0.2], 3, &[0], None, Some(&cmds), 0.1).unwrap();
        assert_eq!(r.top1_within, Some(0.0));
        // Broken strictly: a hit.
        let r = score(&[0.39, 0.41, 0.2], 3, &[0], None, Some(&cmds), 0.1).unwrap();
        assert_eq!(r.top1_within, Some(1.0));
        // No commands: no command-space scores.
        assert_eq!(s(&[0.25; 4], 4, &[2]).top1_within, None);
    }

    #[test]
    fn the_nearest_plan_in_command_space() {
        let cmds = [[1.0, 0.0], [0.9, 0.0], [0.5, 0.5]];
        assert_eq!(nearest(&cmds, [0.96, 0.0]), Some(0));
        assert_eq!(nearest(&cmds, [0.94, 0.0]), Some(1));
        assert_eq!(nearest(&cmds, [0.0, 1.0]), Some(2));
        assert_eq!(nearest(&cmds, [f64::NAN, 0.0]), None);
        assert_eq!(nearest(&[], [0.0, 0.0]), None);
    }

    #[test]
    fn refuses_what_it_cannot_score() {
        let ok = |b: Option<&[bool]>, c: Option<&[[f64; 2]]>, d| {
            score(&[0.5, 0.5], 2, &[0], b, c, d).is_ok()
        };
        assert!(score(&[0.5, 0.5], 2, &[2], None, None, 0.1).is_err());
        assert!(score(&[0.5, 0.5], 2, &[-1], None, None, 0.1).is_err());
        assert!(score(&[0.5], 2, &[0], None, None, 0.1).is_err());
        assert!(ok(None, None, 0.1));
        assert!(!ok(Some(&[false, false]), None, 0.1));
        assert!(!ok(None, Some(&[[0.0, 0.0]]), 0.1));
        assert!(!ok(None, Some(&[[0.0, f64::NAN], [0.0, 0.0]]), 0.1));
        assert!(!ok(None, None, -0.1));
        assert!(!ok(None, None, f64::NAN));
    }
}
