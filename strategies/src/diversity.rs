//! Batch diversity for the pool strategies: the `diversity` key of every
//! pool strategy's table (`novelty`, `qbb`, `plan-divergence`, a user's own
//! [`PoolScore`](crate::pool::PoolScore)).
//!
//! Silver, Bagnell & Stentz ask the expert for batches of 5–10 paths at
//! once. Scored one by one, the best candidates of a round often follow the
//! same corridor (they share a start group, and their novelty comes from the
//! same unfamiliar terrain), so a batch spends several demonstrations on
//! one lesson. With `diversity = { kind = "path-overlap", weight = w }` the
//! batch is chosen one candidate at a time (greedy in the batch), and each
//! remaining candidate's score is discounted by the share of its planned
//! path already covered by the chosen ones:
//!
//! ```text
//! score'_i = score_i · (1 − w · |cells(P_i) ∩ covered| / |cells(P_i)|)
//! ```
//!
//! `P_i` is the candidate's plan under the current learned cost (the
//! learner's prediction of the path the expert will be asked to improve);
//! `covered` is the union of the cells of the chosen plans. The selection
//! rule applies to the discounted scores: `greedy` takes the largest,
//! `proportional` draws one with probability proportional to it, from the
//! same stream as without diversity. With w = 1 a candidate entirely on
//! chosen paths scores 0. Off by default (no key): the batch is then chosen
//! exactly as before, with the same random draws.

use alfd_framework::query::SelectionRule;
use alfd_nav::prelude::*;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// How a batch is spread (the `diversity` table of a pool strategy).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Diversity {
    /// The penalty: `path-overlap` (the only one).
    pub kind: DiversityKind,
    /// Strength w of the discount, in (0, 1].
    pub weight: f64,
}

/// Which penalty spreads the batch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DiversityKind {
    /// Discount by the share of a candidate's planned cells already on chosen plans.
    PathOverlap,
}

impl Diversity {
    /// Rejects a weight outside (0, 1] (NaN too), naming the key `diversity.weight`.
    pub fn validate(&self) -> Result<(), ParamError> {
        if self.weight > 0.0 && self.weight <= 1.0 {
            Ok(())
        } else {
            Err(ParamError::new("diversity.weight", self.weight, "a number in (0, 1]"))
        }
    }
}

/// `k` distinct indices chosen one at a time under `rule` from the scores
/// discounted by path overlap with the ones chosen before ([module docs](self)).
/// `paths[i]` holds the row-major cell indices of candidate i's plan (empty
/// when it has none: no discount). Greedy ties go to the lower index and
/// NaN scores come last, as in [`top_k`](alfd_framework::query::top_k);
/// proportional draws treat non-finite or negative scores as 0 and draw
/// uniformly among the rest when every remaining weight is 0, as
/// [`proportional`](alfd_framework::query::proportional) does.
///
/// ```
/// use alfd_framework::query::SelectionRule;
/// use alfd_framework::rng::stream;
/// use alfd_strategies::diversity::choose_diverse;
/// // the three best share one path; 3 and 4 go elsewhere
/// let paths = vec![vec![1, 2, 3], vec![1, 2, 3], vec![1, 2, 3], vec![7, 8], vec![9]];
/// let scores = [10.0, 9.0, 8.0, 5.0, 4.0];
/// let batch = choose_diverse(SelectionRule::Greedy, &scores, &paths, 10, 0.5, 3, &mut stream(0, "s", 0));
/// assert_eq!(batch, vec![0, 3, 1]); // 9 · (1 − 0.5) = 4.5 < 5, then 4.5 > 4
/// ```
pub fn choose_diverse(
    rule: SelectionRule,
    scores: &[f64],
    paths: &[Vec<u32>],
    cells: usize,
    weight: f64,
    k: usize,
    rng: &mut StreamRng,
) -> Vec<usize> {
    let mut covered = vec![false; cells];
    let mut left: Vec<usize> = (0..scores.len()).collect();
    let mut out = Vec::with_capacity(k.min(scores.len()));
    let mut adjusted = vec![0.0f64; scores.len()];
    while out.len() < k && !left.is_empty() {
        for &i in &left {
            let p = &paths[i];
            let overlap = if p.is_empty() {
                0.0
            } else {
                p.iter().filter(|&&c| covered[c as usize]).count() as f64 / p.len() as f64
            };
            adjusted[i] = scores[i] * (1.0 - weight * overlap);
        }
        let pos = match rule {
            SelectionRule::Greedy => greedy_pick(&left, &adjusted),
            SelectionRule::Proportional => proportional_pick(&left, &adjusted, rng),
        };
        let i = left.remove(pos);
        for &c in &paths[i] {
            covered[c as usize] = true;
        }
        out.push(i);
    }
    out
}

/// Position in `left` of the largest score (lower index on ties, NaN last).
fn greedy_pick(left: &[usize], s: &[f64]) -> usize {
    let mut best = 0;
    for p in 1..left.len() {
        let (x, y) = (s[left[p]], s[left[best]]);
        let better = match (x.is_nan(), y.is_nan()) {
            (false, true) => true,
            (true, _) => false,
            (false, false) => x > y || (x == y && left[p] < left[best]),
        };
        if better {
            best = p;
        }
    }
    best
}

/// Position in `left` drawn with probability proportional to the
/// (non-negative, finite) score; uniform when all are 0.
fn proportional_pick(left: &[usize], s: &[f64], rng: &mut StreamRng) -> usize {
    let w = |i: usize| if s[i].is_finite() && s[i] > 0.0 { s[i] } else { 0.0 };
    let total: f64 = left.iter().map(|&i| w(i)).sum();
    if total <= 0.0 {
        return rng.gen_range(0..left.len());
    }
    let mut u = rng.r#gen::<f64>() * total;
    for (p, &i) in left.iter().enumerate() {
        if w(i) > 0.0 && u < w(i) {
            return p;
        }
        u -= w(i);
    }
    // rounding left u just above the last weight
    left.iter().rposition(|&i| w(i) > 0.0).unwrap_or(left.len() - 1)
}

/// The row-major cells of each plan (empty for none).
pub fn plan_cells(shape: Shape, plans: &[Option<Plan>]) -> Vec<Vec<u32>> {
    plans
        .iter()
        .map(|p| p.as_ref().map_or_else(Vec::new, |p| p.path.iter().map(|&c| shape.index(c) as u32).collect()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_framework::query::{choose, top_k};
    use alfd_framework::rng::stream;

    #[test]
    fn greedy_spreads_a_batch_whose_top_shares_one_path() {
        // candidates 0..4 share a path and score highest; 5..8 each go elsewhere
        let shared: Vec<u32> = (0..20).collect();
        let mut paths = vec![shared; 5];
        for k in 0..4u32 {
            paths.push((100 + 10 * k..110 + 10 * k).collect());
        }
        let scores = [10.0, 9.9, 9.8, 9.7, 9.6, 6.0, 5.9, 5.8, 5.7];
        assert_eq!(top_k(&scores, 4), vec![0, 1, 2, 3]);
        let spread = choose_diverse(SelectionRule::Greedy, &scores, &paths, 200, 0.5, 4, &mut stream(1, "s", 0));
        assert_eq!(spread, vec![0, 5, 6, 7]);
        let shared_count = spread.iter().filter(|&&i| i < 5).count();
        assert_eq!(shared_count, 1);
        // a weak penalty does not spread: 9.9 · 0.9 > 6
        let weak = choose_diverse(SelectionRule::Greedy, &scores, &paths, 200, 0.1, 4, &mut stream(1, "s", 0));
        assert_eq!(weak, vec![0, 1, 2, 3]);
    }

    #[test]
    fn proportional_draws_fewer_overlapping_candidates() {
        let mut paths = vec![(0..20).collect::<Vec<u32>>(); 5];
        for k in 0..5u32 {
            paths.push((100 + 10 * k..110 + 10 * k).collect());
        }
        let scores = [10.0, 10.0, 10.0, 10.0, 10.0, 3.0, 3.0, 3.0, 3.0, 3.0];
        let (mut plain, mut diverse) = (0usize, 0usize);
        for rep in 0..400 {
            let a = choose(SelectionRule::Proportional, &scores, 3, &mut stream(2, "s", rep));
            let b = choose_diverse(SelectionRule::Proportional, &scores, &paths, 200, 1.0, 3, &mut stream(2, "s", rep));
            plain += a.iter().filter(|&&i| i < 5).count();
            let shared = b.iter().filter(|&&i| i < 5).count();
            // w = 1: once one shared-path candidate is in, the others score 0
            assert!(shared <= 1, "rep {rep}: {b:?}");
            diverse += shared;
            let mut sorted = b.clone();
            sorted.sort_unstable();
            sorted.dedup();
            assert_eq!(sorted.len(), 3);
        }
        // without diversity about two of three come from the shared path
        assert!(plain > 700 && diverse < 400, "plain {plain}, diverse {diverse}");
    }

    #[test]
    fn no_paths_means_no_discount() {
        let paths = vec![Vec::new(); 4];
        let scores = [1.0, 4.0, 3.0, 2.0];
        let out = choose_diverse(SelectionRule::Greedy, &scores, &paths, 1, 1.0, 4, &mut stream(0, "s", 0));
        assert_eq!(out, top_k(&scores, 4));
    }

    #[test]
    fn rejects_weights_outside_zero_one() {
        for w in [0.0, -0.5, 1.5, f64::NAN] {
            let e = Diversity { kind: DiversityKind::PathOverlap, weight: w }.validate().unwrap_err();
            assert_eq!(e.field, "diversity.weight");
        }
        Diversity { kind: DiversityKind::PathOverlap, weight: 1.0 }.validate().unwrap();
    }

    #[test]
    fn parses_and_refuses_unknown_kinds_and_keys() {
        #[derive(Deserialize)]
        struct T {
            diversity: Diversity,
        }
        let t: T = toml::from_str("diversity = { kind = 'path-overlap', weight = 0.5 }").unwrap();
        assert_eq!(t.diversity, Diversity { kind: DiversityKind::PathOverlap, weight: 0.5 });
        let e = toml::from_str::<T>("diversity = { kind = 'cells', weight = 0.5 }").err().unwrap();
        assert!(e.to_string().contains("path-overlap"), "{e}");
        assert!(toml::from_str::<T>("diversity = { kind = 'path-overlap', weight = 0.5, radius = 2 }").is_err());
    }
}
