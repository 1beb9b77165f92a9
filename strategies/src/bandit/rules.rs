//! The two bandit rules, on rewards in [0, 1]: [`Exp3`] and [`Ucb1`].
//! Pure arithmetic over counts and weights, so that their probabilities
//! and choices can be checked by hand.

use alfd_framework::rng::StreamRng;
use rand::Rng;

/// EXP3 (Auer, Cesa-Bianchi, Freund & Schapire 2002, *SIAM J. Comput.*
/// 32(1), Fig. 1) over `K` arms with exploration γ:
///
/// * p_i = (1 − γ) w_i / Σ_j w_j + γ / K;
/// * draw i ~ p; observe the reward x ∈ [0, 1] of i only;
/// * x̂ = x / p_i (the importance-weighted estimate: unbiased for every arm,
///   since an arm drawn rarely counts more when it is drawn);
/// * w_i ← w_i · exp(γ x̂ / K).
///
/// Weights are kept as logarithms (shifted by their maximum when
/// normalised), so long runs of high rewards cannot overflow.
#[derive(Debug, Clone, PartialEq)]
pub struct Exp3 {
    gamma: f64,
    log_w: Vec<f64>,
    /// p of the arm last drawn, at the moment it was drawn.
    drawn_p: f64,
}

impl Exp3 {
    /// Equal weights on `k` arms.
    pub fn new(k: usize, gamma: f64) -> Self {
        Self { gamma, log_w: vec![0.0; k], drawn_p: 1.0 }
    }

    /// The current draw probabilities.
    pub fn probabilities(&self) -> Vec<f64> {
        let k = self.log_w.len() as f64;
        let top = self.log_w.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let w: Vec<f64> = self.log_w.iter().map(|l| (l - top).exp()).collect();
        let total: f64 = w.iter().sum();
        w.iter().map(|wi| (1.0 - self.gamma) * wi / total + self.gamma / k).collect()
    }

    /// Draws an arm from [`probabilities`](Self::probabilities) (one uniform draw).
    pub fn choose(&mut self, rng: &mut StreamRng) -> usize {
        let p = self.probabilities();
        let mut u = rng.r#gen::<f64>();
        let mut chosen = p.len() - 1;
        for (i, &pi) in p.iter().enumerate() {
            if u < pi {
                chosen = i;
                break;
            }
            u -= pi;
        }
        self.drawn_p = p[chosen];
        chosen
    }

    /// Credits reward `x` (clamped to [0, 1]) to `arm`, the arm last drawn.
    pub fn update(&mut self, arm: usize, x: f64) {
        let x = x.clamp(0.0, 1.0);
        let k = self.log_w.len() as f64;
        self.log_w[arm] += self.gamma * (x / self.drawn_p) / k;
    }
}

/// UCB1 (Auer, Cesa-Bianchi & Fischer 2002, *Machine Learning* 47, Fig. 1):
/// play each arm once (in order), then the arm with the largest
/// x̄_i + c·√(ln n / n_i) (n plays in all, n_i of arm i; c = √2 is the
/// paper's). Deterministic; ties go to the lower index.
#[derive(Debug, Clone, PartialEq)]
pub struct Ucb1 {
    c: f64,
    plays: Vec<u64>,
    sums: Vec<f64>,
}

impl Ucb1 {
    /// No plays yet on `k` arms.
    pub fn new(k: usize, c: f64) -> Self {
        Self { c, plays: vec![0; k], sums: vec![0.0; k] }
    }

    /// Each arm's index (infinite for an arm not played yet).
    pub fn indices(&self) -> Vec<f64> {
        let n: u64 = self.plays.iter().sum();
        self.plays
            .iter()
            .zip(&self.sums)
            .map(
                |(&ni, &s)| {
                    if ni == 0 { f64::INFINITY } else { s / ni as f64 + self.c * ((n as f64).ln() / ni as f64).sqrt() }
                },
            )
            .collect()
    }

    /// The arm with the largest index.
    pub fn choose(&self) -> usize {
        let idx = self.indices();
        let mut best = 0;
        for (i, &v) in idx.iter().enumerate() {
            if v > idx[best] {
                best = i;
            }
        }
        best
    }

    /// Credits reward `x` (clamped to [0, 1]) to `arm`.
    pub fn update(&mut self, arm: usize, x: f64) {
        self.plays[arm] += 1;
        self.sums[arm] += x.clamp(0.0, 1.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_framework::rng::stream;

    #[test]
    fn exp3_probabilities_match_the_formula_by_hand() {
        // K = 2, γ = 0.2. Start: p = (0.5, 0.5).
        let mut b = Exp3::new(2, 0.2);
        assert_eq!(b.probabilities(), vec![0.5, 0.5]);
        // Arm 0 drawn with p 0.5, reward 1: x̂ = 2, w0 = exp(0.2 · 2 / 2) = e^0.2.
        b.drawn_p = 0.5;
        b.update(0, 1.0);
        let w0 = 0.2f64.exp();
        let p0 = 0.8 * w0 / (w0 + 1.0) + 0.1;
        let p = b.probabilities();
        assert!((p[0] - p0).abs() < 1e-15 && (p[0] - 0.539_867_2).abs() < 1e-7, "{p:?}");
        assert!((p[0] + p[1] - 1.0).abs() < 1e-15);
        // Arm 1 drawn with p[1], reward 0.5: w1 = exp(0.2 · (0.5 / p1) / 2).
        b.drawn_p = p[1];
        b.update(1, 0.5);
        let w1 = (0.2 * (0.5 / p[1]) / 2.0).exp();
        let q0 = 0.8 * w0 / (w0 + w1) + 0.1;
        let q = b.probabilities();
        assert!((q[0] - q0).abs() < 1e-15, "{q:?} vs {q0}");
        // A reward of 0 changes nothing; rewards above 1 count as 1.
        let before = b.clone();
        b.update(0, 0.0);
        assert_eq!(b, before);
        let mut c = before.clone();
        c.update(0, 7.0);
        let mut d = before;
        d.update(0, 1.0);
        assert_eq!(c, d);
    }

    #[test]
    fn exp3_draws_follow_the_probabilities() {
        let mut b = Exp3::new(3, 0.3);
        b.log_w = vec![0.0, 1.0, 2.0];
        let p = b.probabilities();
        let mut rng = stream(5, "t", 0);
        let mut n = [0usize; 3];
        for _ in 0..20_000 {
            n[b.choose(&mut rng)] += 1;
        }
        for (i, (&ni, &pi)) in n.iter().zip(&p).enumerate() {
            let share = ni as f64 / 20_000.0;
            assert!((share - pi).abs() < 0.015, "arm {i}: {share} vs {pi}");
        }
    }

    #[test]
    fn ucb1_plays_each_once_then_the_best_bound() {
        let mut b = Ucb1::new(3, std::f64::consts::SQRT_2);
        for (expect, reward) in [(0, 0.2), (1, 0.9), (2, 0.5)] {
            assert_eq!(b.choose(), expect);
            b.update(expect, reward);
        }
        // n = 3, each played once: index = x̄ + √2·√(ln 3): arm 1 is best
        let idx = b.indices();
        let bonus = (2.0 * 3f64.ln()).sqrt();
        assert!((idx[1] - (0.9 + bonus)).abs() < 1e-12);
        assert_eq!(b.choose(), 1);
    }

    /// Bernoulli rewards with means `means`: the share of the last half of
    /// `rounds` plays that went to the best arm.
    fn best_share(means: &[f64], rounds: usize, exp3: bool, seed: u64) -> f64 {
        let best = means.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).map(|(i, _)| i).unwrap();
        let mut e = Exp3::new(means.len(), 0.1);
        let mut u = Ucb1::new(means.len(), std::f64::consts::SQRT_2);
        let (mut pick, mut env) = (stream(seed, "pick", 0), stream(seed, "env", 0));
        let mut late = 0;
        for t in 0..rounds {
            let arm = if exp3 { e.choose(&mut pick) } else { u.choose() };
            let x = if env.r#gen::<f64>() < means[arm] { 1.0 } else { 0.0 };
            if exp3 {
                e.update(arm, x)
            } else {
                u.update(arm, x)
            }
            if t >= rounds / 2 && arm == best {
                late += 1;
            }
        }
        late as f64 / (rounds - rounds / 2) as f64
    }

    #[test]
    fn both_rules_converge_to_the_best_arm() {
        let means = [0.3, 0.3, 0.8];
        for seed in 0..3 {
            let e = best_share(&means, 600, true, seed);
            let u = best_share(&means, 600, false, seed);
            // EXP3 keeps γ/K = 3 % on each other arm; UCB1 explores less and less
            assert!(e > 0.75, "exp3 seed {seed}: {e}");
            assert!(u > 0.8, "ucb1 seed {seed}: {u}");
        }
        // with equal means no arm is favoured: the last arm, "best" by tie-breaking, gets about a third
        let e = best_share(&[0.5, 0.5, 0.5], 600, true, 0);
        assert!(e < 0.6, "{e}");
    }
}
