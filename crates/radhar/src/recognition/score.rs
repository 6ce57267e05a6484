//! How well a posterior names the plan the driver means: one scorer, one tie rule,
//! for the episode's metrics and for `radhar.recognition.score` alike.
//!
//! **Ties count against the true plan**: its rank is the number of *other* plans at
//! least as probable, so it is a top-1 hit only when it is strictly the most
//! probable. A uniform posterior names no plan and scores no hit; counting a tie as a
//! hit would credit it with one for every tick (and picking the first index of a tie
//! would credit it whenever the true plan happens to come first).
//!
//! ```
//! use radhar::recognition::score::{rank, score};
//! assert_eq!(rank(&[0.5, 0.5], 1), 1); // a tie is no hit
//! assert_eq!(rank(&[0.2, 0.8], 1), 0);
//! let s = score(&[0.5, 0.5, 0.2, 0.8], 2, &[1, 1]).unwrap();
//! assert_eq!((s.ticks, s.top1), (2, 0.5));
//! ```

use super::RecognitionError;

/// Probability floor in the log loss [1], so that one tick with zero mass on the true
/// plan does not make it infinite.
pub const LOG_LOSS_FLOOR: f64 = 1e-12;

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

/// Scores of a run of posteriors against the plan meant at each tick.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RecognitionScore {
    /// Ticks scored (those with a true plan) [1].
    pub ticks: usize,
    /// Mean posterior probability of the true plan [1].
    pub true_plan_mass: f64,
    /// Share of ticks whose true plan has rank 0 ([`rank`]) [1].
    pub top1: f64,
    /// Share of ticks whose true plan has rank below 5 [1].
    pub top5: f64,
    /// Mean of −ln p(true plan), p floored at [`LOG_LOSS_FLOOR`] [nat].
    pub log_loss: f64,
    /// Per scored tick: the true plan's probability [1].
    pub mass: Vec<f64>,
    /// Per scored tick: the true plan's rank [1].
    pub rank: Vec<usize>,
}

/// Scores `posteriors` (T rows of `plans` probabilities, row after row) against
/// `truth` (T plan indices; negative: no plan meant yet, left out).
pub fn score(
    posteriors: &[f64],
    plans: usize,
    truth: &[i64],
) -> Result<RecognitionScore, RecognitionError> {
    let bad = |m: String| Err(RecognitionError::BadTable(m));
    if plans == 0 || posteriors.len() != plans * truth.len() {
        return bad(format!(
            "posteriors must be {} ticks × {plans} plans, got {} values",
            truth.len(),
            posteriors.len()
        ));
    }
    let mut out = RecognitionScore {
        ticks: 0,
        true_plan_mass: 0.0,
        top1: 0.0,
        top5: 0.0,
        log_loss: 0.0,
        mass: Vec::new(),
        rank: Vec::new(),
    };
    for (row, &t) in posteriors.chunks_exact(plans).zip(truth) {
        if t < 0 {
            continue;
        }
        let Some(k) = usize::try_from(t).ok().filter(|&k| k < plans) else {
            return bad(format!(
                "a true plan index ({t}) is not a plan of the posteriors"
            ));
        };
        let (p, r) = (row[k], rank(row, k));
        out.mass.push(p);
        out.rank.push(r);
        out.true_plan_mass += p;
        out.top1 += (r < 1) as u8 as f64;
        out.top5 += (r < 5) as u8 as f64;
        out.log_loss -= p.max(LOG_LOSS_FLOOR).ln();
    }
    out.ticks = out.rank.len();
    if out.ticks == 0 {
        return bad("no tick has a true plan".into());
    }
    let n = out.ticks as f64;
    out.true_plan_mass /= n;
    out.top1 /= n;
    out.top5 /= n;
    out.log_loss /= n;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ties_count_against_the_true_plan() {
        // A uniform posterior is never a hit, whichever plan is meant.
        for k in 0..4 {
            assert_eq!(rank(&[0.25; 4], k), 3);
        }
        let s = score(&[0.5, 0.5], 2, &[1]).unwrap();
        assert_eq!((s.top1, s.top5), (0.0, 1.0));
        // Tied for second: rank 2, not 1.
        assert_eq!(rank(&[0.6, 0.2, 0.2], 2), 2);
        assert_eq!(rank(&[0.6, 0.2, 0.2], 0), 0);
    }

    #[test]
    fn refuses_what_it_cannot_score() {
        assert!(score(&[0.5, 0.5], 2, &[2]).is_err());
        assert!(score(&[0.5, 0.5], 2, &[-1]).is_err());
        assert!(score(&[0.5], 2, &[0]).is_err());
    }
}
