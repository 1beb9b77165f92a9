//! Statistics for comparing arms: paired t-test, Wilcoxon signed-rank test,
//! tests of equal variances (Brown–Forsythe/Levene and the paired
//! Pitman–Morgan test), and the special functions behind their p-values.
//!
//! All tests are two-sided. Values are checked against scipy 1.17 in the
//! unit tests (`scipy.stats.ttest_rel`, `wilcoxon`, `levene`).

#![allow(clippy::excessive_precision, reason = "published coefficients and reference values are kept digit for digit")]

use serde::{Deserialize, Serialize};

/// The outcome of a hypothesis test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TestResult {
    /// The test statistic (t, W, F, ...).
    pub statistic: f64,
    /// Two-sided p-value (NaN when the test is undefined, e.g. n < 2).
    pub p_value: f64,
    /// Number of pairs or observations used.
    pub n: usize,
}

impl TestResult {
    fn undefined(n: usize) -> Self {
        Self { statistic: f64::NAN, p_value: f64::NAN, n }
    }
    /// `**` below 1 %, `*` below 5 %, empty otherwise.
    pub fn stars(&self) -> &'static str {
        if self.p_value < 0.01 {
            "**"
        } else if self.p_value < 0.05 {
            "*"
        } else {
            ""
        }
    }
}

/// Paired t-test of `a` against `b` (same length; pairs with a non-finite
/// value are dropped). t = mean(d) / (sd(d)/√n), n − 1 degrees of freedom.
pub fn paired_t_test(a: &[f64], b: &[f64]) -> TestResult {
    let d: Vec<f64> = pairs(a, b).map(|(x, y)| x - y).collect();
    let n = d.len();
    if n < 2 {
        return TestResult::undefined(n);
    }
    let mean = d.iter().sum::<f64>() / n as f64;
    let var = d.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64;
    if var == 0.0 {
        // All differences equal: no variability. Identical samples give no
        // evidence (p = 1); a constant non-zero shift is infinitely significant.
        return if mean == 0.0 {
            TestResult { statistic: f64::NAN, p_value: f64::NAN, n }
        } else {
            TestResult { statistic: mean.signum() * f64::INFINITY, p_value: 0.0, n }
        };
    }
    let t = mean / (var / n as f64).sqrt();
    TestResult { statistic: t, p_value: student_t_two_sided(t, (n - 1) as f64), n }
}

fn pairs<'a>(a: &'a [f64], b: &'a [f64]) -> impl Iterator<Item = (f64, f64)> + 'a {
    a.iter().zip(b).map(|(&x, &y)| (x, y)).filter(|(x, y)| x.is_finite() && y.is_finite())
}

/// Wilcoxon signed-rank test of the paired differences `a − b`.
///
/// As scipy's default (`zero_method="wilcox"`, `method="auto"`): zero
/// differences are dropped; with n ≤ 50 and no ties the exact null
/// distribution is used, otherwise the normal approximation with the tie
/// correction of the variance and no continuity correction. The statistic is
/// W = min(W+, W−).
pub fn wilcoxon_signed_rank(a: &[f64], b: &[f64]) -> TestResult {
    let d: Vec<f64> = pairs(a, b).map(|(x, y)| x - y).filter(|&x| x != 0.0).collect();
    let n = d.len();
    if n == 0 {
        return TestResult::undefined(0);
    }
    let abs: Vec<f64> = d.iter().map(|x| x.abs()).collect();
    let (ranks, tie_term, has_ties) = average_ranks(&abs);
    let w_plus: f64 = d.iter().zip(&ranks).filter(|(x, _)| **x > 0.0).map(|(_, r)| r).sum();
    let total = (n * (n + 1)) as f64 / 2.0;
    let w_minus = total - w_plus;
    let w = w_plus.min(w_minus);
    let p = if n <= 50 && !has_ties {
        // Exact: number of subsets of {1..n} with each rank sum.
        let max = n * (n + 1) / 2;
        let mut counts = vec![0f64; max + 1];
        counts[0] = 1.0;
        for k in 1..=n {
            for s in (k..=max).rev() {
                counts[s] += counts[s - k];
            }
        }
        let all: f64 = counts.iter().sum();
        let w_int = w.round() as usize;
        let cdf: f64 = counts[..=w_int].iter().sum::<f64>() / all;
        (2.0 * cdf).min(1.0)
    } else {
        let mean = total / 2.0;
        let var = (n * (n + 1) * (2 * n + 1)) as f64 / 24.0 - tie_term / 48.0;
        if var <= 0.0 {
            return TestResult::undefined(n);
        }
        let z = (w - mean) / var.sqrt();
        2.0 * normal_cdf(-z.abs())
    };
    TestResult { statistic: w, p_value: p.min(1.0), n }
}

/// Average ranks (1-based) of `x`, the tie term Σ(t³ − t), and whether any tie exists.
fn average_ranks(x: &[f64]) -> (Vec<f64>, f64, bool) {
    let mut idx: Vec<usize> = (0..x.len()).collect();
    idx.sort_by(|&i, &j| x[i].total_cmp(&x[j]));
    let mut ranks = vec![0.0; x.len()];
    let mut tie_term = 0.0;
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && x[idx[j + 1]] == x[idx[i]] {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0;
        for &k in &idx[i..=j] {
            ranks[k] = avg;
        }
        let t = (j - i + 1) as f64;
        tie_term += t * t * t - t;
        i = j + 1;
    }
    (ranks, tie_term, tie_term > 0.0)
}

/// Brown–Forsythe test of equal variances (Levene's test with the median,
/// scipy's `levene` default) over `groups`.
pub fn levene_median(groups: &[&[f64]]) -> TestResult {
    let groups: Vec<Vec<f64>> = groups.iter().map(|g| g.iter().copied().filter(|v| v.is_finite()).collect()).collect();
    let k = groups.len();
    let n: usize = groups.iter().map(Vec::len).sum();
    if k < 2 || n <= k || groups.iter().any(Vec::is_empty) {
        return TestResult::undefined(n);
    }
    let z: Vec<Vec<f64>> = groups
        .iter()
        .map(|g| {
            let m = median(g);
            g.iter().map(|v| (v - m).abs()).collect()
        })
        .collect();
    let zbar_i: Vec<f64> = z.iter().map(|g| g.iter().sum::<f64>() / g.len() as f64).collect();
    let zbar = z.iter().flatten().sum::<f64>() / n as f64;
    let between: f64 = z.iter().zip(&zbar_i).map(|(g, m)| g.len() as f64 * (m - zbar) * (m - zbar)).sum();
    let within: f64 = z.iter().zip(&zbar_i).map(|(g, m)| g.iter().map(|v| (v - m) * (v - m)).sum::<f64>()).sum();
    if within == 0.0 {
        return TestResult::undefined(n);
    }
    let (d1, d2) = ((k - 1) as f64, (n - k) as f64);
    let w = (d2 * between) / (d1 * within);
    TestResult { statistic: w, p_value: f_sf(w, d1, d2), n }
}

/// Pitman–Morgan test of equal variances of two *paired* samples: the
/// variances are equal exactly when a+b and a−b are uncorrelated; tested by
/// t = r √(n−2) / √(1−r²) with n − 2 degrees of freedom.
pub fn pitman_morgan(a: &[f64], b: &[f64]) -> TestResult {
    let p: Vec<(f64, f64)> = pairs(a, b).map(|(x, y)| (x + y, x - y)).collect();
    let n = p.len();
    if n < 3 {
        return TestResult::undefined(n);
    }
    let (ms, md) = (p.iter().map(|q| q.0).sum::<f64>() / n as f64, p.iter().map(|q| q.1).sum::<f64>() / n as f64);
    let sxy: f64 = p.iter().map(|q| (q.0 - ms) * (q.1 - md)).sum();
    let sxx: f64 = p.iter().map(|q| (q.0 - ms) * (q.0 - ms)).sum();
    let syy: f64 = p.iter().map(|q| (q.1 - md) * (q.1 - md)).sum();
    if sxx == 0.0 || syy == 0.0 {
        return TestResult::undefined(n);
    }
    let r = sxy / (sxx * syy).sqrt();
    let df = (n - 2) as f64;
    let t = r * df.sqrt() / (1.0 - r * r).max(f64::MIN_POSITIVE).sqrt();
    TestResult { statistic: t, p_value: student_t_two_sided(t, df), n }
}

/// Median of non-empty `x`.
pub fn median(x: &[f64]) -> f64 {
    let mut v = x.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

// ------------------------------------------------------------ special functions

/// ln Γ(x) for x > 0 (Lanczos approximation, g = 7, 9 terms; ~1e-15 relative).
pub fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // reflection
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, &c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularised incomplete beta I_x(a, b), by the continued fraction
/// (modified Lentz), using the symmetry relation for fast convergence.
pub fn incomplete_beta(x: f64, a: f64, b: f64) -> f64 {
    if !(0.0..=1.0).contains(&x) || a <= 0.0 || b <= 0.0 {
        return f64::NAN;
    }
    if x == 0.0 || x == 1.0 {
        return x;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    if x < (a + 1.0) / (a + b + 2.0) {
        ln_front.exp() * beta_cf(x, a, b) / a
    } else {
        1.0 - ln_front.exp() * beta_cf(1.0 - x, b, a) / b
    }
}

fn beta_cf(x: f64, a: f64, b: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..500 {
        let m = f64::from(m);
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-16 {
            break;
        }
    }
    h
}

/// Two-sided p-value of Student's t with `df` degrees of freedom: P(|T| ≥ |t|).
pub fn student_t_two_sided(t: f64, df: f64) -> f64 {
    if t.is_nan() {
        return f64::NAN;
    }
    if t.is_infinite() {
        return 0.0;
    }
    incomplete_beta(df / (df + t * t), 0.5 * df, 0.5)
}

/// Survival function of the F distribution: P(F ≥ f).
pub fn f_sf(f: f64, d1: f64, d2: f64) -> f64 {
    if f.is_nan() {
        return f64::NAN;
    }
    if f <= 0.0 {
        return 1.0;
    }
    incomplete_beta(d2 / (d2 + d1 * f), 0.5 * d2, 0.5 * d1)
}

/// Standard normal CDF Φ(x), via erfc.
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * erfc(-x / std::f64::consts::SQRT_2)
}

/// Complementary error function (W. J. Cody's rational Chebyshev
/// approximations; relative error below 2e-13 against mpmath over
/// [-5, 26], median 5e-15: docs/perf/libraries.md).
pub fn erfc(x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    let ax = x.abs();
    let r = if ax < 0.5 {
        // erfc = 1 - erf; erf by its series-like rational form.
        const P: [f64; 5] = [
            3.209_377_589_138_469_4e3,
            3.774_852_376_853_020_2e2,
            1.138_641_541_510_501_6e2,
            3.161_123_743_870_565_6,
            1.857_777_061_846_031_5e-1,
        ];
        const Q: [f64; 5] = [
            2.844_236_833_439_170_6e3,
            1.282_616_526_077_372_3e3,
            2.440_246_379_344_441_7e2,
            2.360_129_095_234_412_1e1,
            1.0,
        ];
        let z = x * x;
        let num = (((P[4] * z + P[3]) * z + P[2]) * z + P[1]) * z + P[0];
        let den = (((Q[4] * z + Q[3]) * z + Q[2]) * z + Q[1]) * z + Q[0];
        return 1.0 - x * num / den;
    } else if ax < 4.0 {
        const P: [f64; 9] = [
            1.230_339_354_797_997_2e3,
            2.051_078_377_826_071_5e3,
            1.712_047_612_634_070_6e3,
            8.819_522_212_417_691e2,
            2.986_351_381_974_001_3e2,
            6.611_919_063_714_163e1,
            8.883_149_794_388_376,
            5.641_884_969_886_701e-1,
            2.153_115_354_744_038_5e-8,
        ];
        const Q: [f64; 9] = [
            1.230_339_354_803_749_5e3,
            3.439_367_674_143_721_6e3,
            4.362_619_090_143_247e3,
            3.290_799_235_733_459_7e3,
            1.621_389_574_566_690_2e3,
            5.371_811_018_620_098_5e2,
            1.176_939_508_913_125e2,
            1.574_492_611_070_983_5e1,
            1.0,
        ];
        let mut num = P[8];
        let mut den = Q[8];
        for i in (0..8).rev() {
            num = num * ax + P[i];
            den = den * ax + Q[i];
        }
        (-ax * ax).exp() * num / den
    } else {
        const P: [f64; 6] = [
            -6.587_491_615_298_378e-4,
            -1.608_378_514_874_227_5e-2,
            -1.257_817_261_112_292_6e-1,
            -3.603_448_999_498_044_4e-1,
            -3.053_266_349_612_323_4e-1,
            -1.631_538_713_730_709_7e-2,
        ];
        const Q: [f64; 6] = [
            2.335_204_976_268_691_8e-3,
            6.051_834_131_244_132e-2,
            5.279_051_029_514_284e-1,
            1.872_952_849_923_460_4,
            2.568_520_192_289_822,
            1.0,
        ];
        let z = 1.0 / (ax * ax);
        let mut num = P[5];
        let mut den = Q[5];
        for i in (0..5).rev() {
            num = num * z + P[i];
            den = den * z + Q[i];
        }
        let frac = z * num / den;
        (-ax * ax).exp() / ax * (1.0 / std::f64::consts::PI.sqrt() + frac)
    };
    if x < 0.0 { 2.0 - r } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs().max(1e-300)
    }

    #[test]
    fn special_functions_match_known_values() {
        // Γ(5) = 24, Γ(0.5) = √π
        assert!(close(ln_gamma(5.0), 24f64.ln(), 1e-14));
        assert!(close(ln_gamma(0.5), std::f64::consts::PI.sqrt().ln(), 1e-14));
        // erfc(1) = 0.157299207050285..., erfc(0.3) = 0.671373240540873...
        assert!(close(erfc(1.0), 0.157_299_207_050_285_13, 1e-13));
        assert!(close(erfc(0.3), 0.671_373_240_540_872_9, 1e-13));
        assert!(close(erfc(5.0), 1.537_459_794_428_034_8e-12, 1e-12), "{}", erfc(5.0));
        assert!(close(erfc(4.5), 1.966_160_441_542_887_8e-10, 1e-12), "{}", erfc(4.5));
        for (x, want) in [
            (0.1, 0.887_537_083_981_715_2),
            (0.49, 0.488_331_738_811_476_96),
            (0.51, 0.470_756_380_158_829_6),
            (1.5, 0.033_894_853_524_689_27),
            (2.7, 0.000_134_332_739_940_524_2),
            (3.99, 1.673_921_136_452_082_4e-8),
            (4.01, 1.419_693_942_137_105_7e-8),
            (6.0, 2.151_973_671_249_891_3e-17),
            (-1.2, 1.910_313_978_229_635_4),
            (10.0, 2.088_487_583_762_544_6e-45),
        ] {
            assert!(close(erfc(x), want, 1e-13), "erfc({x}) = {} vs {want}", erfc(x));
        }
        assert!(close(normal_cdf(1.959_963_984_540_054), 0.975, 1e-12));
        // I_0.5(2, 3) = 11/16
        assert!(close(incomplete_beta(0.5, 2.0, 3.0), 0.6875, 1e-13));
        // t = 2.228 with 10 df is the 97.5 % quantile: two-sided p = 0.05
        assert!(close(student_t_two_sided(2.228_138_851_986_273_5, 10.0), 0.05, 1e-10));
        // F(3, 20) upper 5 % point 3.098391
        assert!(close(f_sf(3.098_391_212_407_253, 3.0, 20.0), 0.05, 1e-9));
    }

    // Reference values: scipy 1.17.1 (`ttest_rel`, `wilcoxon`, `levene`) on
    // the same data; the script that produced them is in the test's comment.
    const A: [f64; 9] = [1.83, 0.50, 1.62, 2.48, 1.68, 1.88, 1.55, 3.06, 1.30];
    #[allow(clippy::approx_constant, reason = "3.14 is a data value, not pi")]
    const B: [f64; 9] = [0.878, 0.647, 0.598, 2.05, 1.06, 1.29, 1.06, 3.14, 1.29];
    const X: [f64; 60] = [
        1.61, 0.23, 1.13, 0.83, 0.86, 0.94, 0.39, 0.93, 0.74, 2.0, 1.07, 0.89, 0.92, 0.8, 0.68, 0.88, 1.14, 0.93, 1.29,
        0.94, 1.01, 1.46, 1.16, 0.85, 0.95, 1.16, 1.58, 0.92, 0.93, 1.3, 0.73, 0.91, 1.26, 1.17, 1.03, 1.2, 0.15, 1.31,
        0.71, 0.5, 1.08, 1.21, 0.87, 0.68, 1.01, 0.98, 1.42, 1.22, 1.06, 1.33, 0.94, 0.72, 1.18, 1.17, 0.94, 0.77,
        1.07, 0.25, 1.21, 1.15,
    ];
    const Y: [f64; 60] = [
        1.33, 0.29, 0.99, 1.03, 0.5, 0.81, 0.58, 1.21, 0.36, 1.95, 1.19, 0.82, 1.29, 0.61, 0.8, 0.72, 1.47, 0.98, 1.27,
        0.65, 1.4, 1.66, 1.36, 1.13, 1.07, 1.08, 1.47, 0.81, 1.25, 1.06, 0.66, 0.9, 1.35, 1.34, 0.83, 0.9, 0.2, 1.6,
        0.91, 0.59, 1.07, 1.32, 0.87, 0.89, 0.9, 1.06, 1.45, 1.38, 1.15, 1.89, 1.29, 1.07, 0.82, 1.15, 0.87, 0.93,
        0.66, 0.53, 1.47, 0.94,
    ];

    #[test]
    fn paired_t_matches_scipy() {
        let r = paired_t_test(&A, &B);
        assert!(close(r.statistic, 3.035_375_415_648_591_7, 1e-12), "{r:?}");
        assert!(close(r.p_value, 0.016_176_627_434_908_088, 1e-9), "{r:?}");
        let r = paired_t_test(&X, &Y);
        assert!(close(r.statistic, -1.387_757_801_070_223_4, 1e-10), "{r:?}");
        assert!(close(r.p_value, 0.170_429_795_737_096_88, 1e-8), "{r:?}");
        assert_eq!(r.stars(), "");
    }

    #[test]
    fn wilcoxon_exact_matches_scipy() {
        let r = wilcoxon_signed_rank(&A, &B);
        assert_eq!(r.statistic, 5.0);
        assert!(close(r.p_value, 0.039_062_5, 1e-12), "{r:?}");
        assert_eq!(r.stars(), "*");
    }

    #[test]
    fn wilcoxon_normal_approximation_with_ties_and_zeros_matches_scipy() {
        let r = wilcoxon_signed_rank(&X, &Y);
        assert_eq!(r.statistic, 706.0);
        assert!(close(r.p_value, 0.176_644_226_943_488_14, 1e-9), "{r:?}");
    }

    #[test]
    fn levene_matches_scipy() {
        let g1 = [8.88, 9.12, 9.04, 8.98, 9.00, 9.08, 9.01, 8.85, 9.06, 8.99];
        let g2 = [8.88, 8.95, 9.29, 9.44, 9.15, 9.58, 8.36, 9.18, 8.67, 9.05];
        let g3 = [8.95, 9.12, 8.95, 8.85, 9.03, 8.84, 9.07, 8.98, 8.86, 8.98];
        let r = levene_median(&[&g1, &g2, &g3]);
        assert!(close(r.statistic, 7.584_952_754_501_659, 1e-10), "{r:?}");
        assert!(close(r.p_value, 0.002_431_505_967_249_677, 1e-8), "{r:?}");
        let r = levene_median(&[&g1, &g2]);
        assert!(close(r.statistic, 8.461_374_333_228_711, 1e-10), "{r:?}");
        assert!(close(r.p_value, 0.009_364_737_715_584_381, 1e-8), "{r:?}");
        assert_eq!(r.stars(), "**");
    }

    #[test]
    fn pitman_morgan_detects_unequal_paired_variances() {
        // b = a scaled by 3 around its mean: variances differ, pairing is perfect.
        let a: Vec<f64> = (0..30).map(|i| (f64::from(i) * 0.37).sin()).collect();
        let b: Vec<f64> = a.iter().map(|v| 3.0 * v + 0.1 * (v * 7.0).cos()).collect();
        assert!(pitman_morgan(&a, &b).p_value < 1e-6);
        // equal variances: b is a shuffled copy of a
        let mut c = a.clone();
        c.reverse();
        assert!(pitman_morgan(&a, &c).p_value > 0.5);
    }

    #[test]
    fn degenerate_inputs_give_nan_not_panic() {
        assert!(paired_t_test(&[1.0], &[2.0]).p_value.is_nan());
        assert!(wilcoxon_signed_rank(&[1.0, 2.0], &[1.0, 2.0]).p_value.is_nan());
        assert!(levene_median(&[&[1.0]]).p_value.is_nan());
        assert_eq!(paired_t_test(&[1.0, 2.0, 3.0], &[0.0, 1.0, 2.0]).p_value, 0.0);
    }
}

/// The special functions against values computed with mpmath at 40 digits
/// (`docs/analysis/special_functions_truth.py` computes them; the grid
/// measurement there found alfd's within 1e-11 everywhere and statrs 0.19's
/// 1.5-400x further from the truth, so alfd keeps its own).
#[cfg(test)]
mod vs_mpmath {
    use super::*;

    #[test]
    fn special_functions_match_mpmath() {
        let cases: [(&str, f64, f64, f64); 17] = [
            ("erfc 0.3", erfc(0.3), 0.6713732405408726, 3e-13),
            ("erfc 4.5", erfc(4.5), 1.9661604415428876e-10, 3e-13),
            ("erfc 25", erfc(25.0), 8.300172571196523e-274, 3e-13),
            ("erfc -2", erfc(-2.0), 1.9953222650189528, 3e-13),
            ("normal_cdf -30", normal_cdf(-30.0), 4.906713927148187e-198, 5e-13),
            ("normal_cdf 1.7", normal_cdf(1.7), 0.955434537241457, 5e-13),
            ("ln_gamma 0.01", ln_gamma(0.01), 4.599479878042022, 3e-14),
            ("ln_gamma 7.5", ln_gamma(7.5), 7.534364236758733, 3e-14),
            ("ln_gamma 150.25", ln_gamma(150.25), 601.2615040324997, 3e-14),
            ("t 2.5, 3 df", student_t_two_sided(2.5, 3.0), 0.08770664700806555, 1e-11),
            ("t 40, 29 df", student_t_two_sided(40.0, 29.0), 6.346877329729348e-27, 1e-11),
            ("t 1, 5000 df", student_t_two_sided(1.0, 5000.0), 0.31735889958803004, 1e-11),
            ("F 3.2; 4, 13", f_sf(3.2, 4.0, 13.0), 0.049080671193799115, 2e-11),
            ("F 20; 1, 58", f_sf(20.0, 1.0, 58.0), 3.660868237617483e-05, 2e-11),
            ("I 0.3; 2.5, 20", incomplete_beta(0.3, 2.5, 20.0), 0.9886486268950913, 1e-12),
            ("I 0.58; 400, 300", incomplete_beta(0.58, 400.0, 300.0), 0.6755371131177962, 1e-12),
            ("I 0.02; 0.5, 0.5", incomplete_beta(0.02, 0.5, 0.5), 0.0903344706017331, 1e-12),
        ];
        // each tolerance is twice alfd's largest error on the grid for that
        // function; statrs 0.19's erfc and normal CDF (1e-10) would fail
        for (name, ours, truth, tol) in cases {
            let rel = (ours - truth).abs() / truth.abs();
            assert!(rel <= tol, "{name}: {ours:e} vs mpmath {truth:e}, relative error {rel:.1e} > {tol:.0e}");
        }
    }
}

/// Hand-written special functions against statrs 0.19 on a grid of inputs
/// (`--features statrs-check`; docs/perf/libraries.md has the commands).
#[cfg(all(test, feature = "statrs-check"))]
mod vs_statrs {
    use super::*;
    use statrs::distribution::{ContinuousCDF, FisherSnedecor, Normal, StudentsT};

    fn rel(a: f64, b: f64) -> f64 {
        if a == b { 0.0 } else { (a - b).abs() / b.abs().max(1e-300) }
    }

    #[test]
    #[ignore = "measurement: prints the largest relative differences"]
    fn hand_written_vs_statrs() {
        let mut worst = [0.0f64; 6];
        let normal = Normal::new(0.0, 1.0).unwrap();
        for i in 0..4000 {
            let x = -38.0 + 76.0 * f64::from(i) / 4000.0;
            let a = normal_cdf(x);
            if a > 1e-300 {
                worst[0] = worst[0].max(rel(a, normal.cdf(x)));
            }
            let xe = -5.0 + 31.0 * f64::from(i) / 4000.0;
            worst[1] = worst[1].max(rel(erfc(xe), statrs::function::erf::erfc(xe)));
            let g = 0.01 + 170.0 * f64::from(i) / 4000.0;
            worst[2] = worst[2].max(rel(ln_gamma(g), statrs::function::gamma::ln_gamma(g)));
        }
        for df in [1.0, 2.0, 3.0, 5.0, 8.0, 13.0, 29.0, 58.0, 100.0, 500.0, 5000.0] {
            let t_dist = StudentsT::new(0.0, 1.0, df).unwrap();
            for i in 0..2000 {
                let t = 60.0 * f64::from(i) / 2000.0;
                let a = student_t_two_sided(t, df);
                let b = 2.0 * t_dist.sf(t);
                if a > 1e-290 {
                    worst[3] = worst[3].max(rel(a, b.min(1.0)));
                }
            }
            for d1 in [1.0, 2.0, 4.0, 9.0] {
                let f_dist = FisherSnedecor::new(d1, df).unwrap();
                for i in 1..1000 {
                    let f = 40.0 * f64::from(i) / 1000.0;
                    let a = f_sf(f, d1, df);
                    if a > 1e-290 {
                        worst[4] = worst[4].max(rel(a, f_dist.sf(f)));
                    }
                }
            }
        }
        for a in [0.5, 1.0, 2.5, 10.0, 50.0, 400.0] {
            for b in [0.5, 1.0, 3.0, 20.0, 300.0] {
                for i in 1..500 {
                    let x = f64::from(i) / 500.0;
                    let ours = incomplete_beta(x, a, b);
                    if ours > 1e-290 {
                        worst[5] = worst[5].max(rel(ours, statrs::function::beta::beta_reg(a, b, x)));
                    }
                }
            }
        }
        println!(
            "largest relative difference: normal_cdf {:.2e}, erfc {:.2e}, ln_gamma {:.2e}, t two-sided {:.2e}, F sf {:.2e}, incomplete beta {:.2e}",
            worst[0], worst[1], worst[2], worst[3], worst[4], worst[5]
        );
    }

    /// Writes ours and statrs's values on a grid to `$ALFD_SPECIAL_CSV`, for
    /// `docs/analysis/special_functions_truth.py` to compare both with mpmath.
    #[test]
    #[ignore = "measurement: writes a CSV for the mpmath truth check"]
    fn dump_for_mpmath() {
        use std::fmt::Write as _;
        let path = std::env::var("ALFD_SPECIAL_CSV").expect("set ALFD_SPECIAL_CSV to the output path");
        let mut out = String::from("function,a,b,x,ours,statrs\n");
        let mut row = |f: &str, a: f64, b: f64, x: f64, ours: f64, theirs: f64| {
            writeln!(out, "{f},{a:e},{b:e},{x:e},{ours:e},{theirs:e}").unwrap();
        };
        let normal = Normal::new(0.0, 1.0).unwrap();
        for i in 0..400 {
            let x = -38.0 + 76.0 * f64::from(i) / 400.0;
            row("normal_cdf", 0.0, 0.0, x, normal_cdf(x), normal.cdf(x));
            let xe = -5.0 + 31.0 * f64::from(i) / 400.0;
            row("erfc", 0.0, 0.0, xe, erfc(xe), statrs::function::erf::erfc(xe));
            let g = 0.01 + 170.0 * f64::from(i) / 400.0;
            row("ln_gamma", 0.0, 0.0, g, ln_gamma(g), statrs::function::gamma::ln_gamma(g));
        }
        for df in [1.0, 2.0, 3.0, 5.0, 8.0, 13.0, 29.0, 58.0, 100.0, 500.0, 5000.0] {
            let t_dist = StudentsT::new(0.0, 1.0, df).unwrap();
            for i in 0..100 {
                let t = 60.0 * f64::from(i) / 100.0;
                row("t_two_sided", df, 0.0, t, student_t_two_sided(t, df), (2.0 * t_dist.sf(t)).min(1.0));
            }
            for d1 in [1.0, 2.0, 4.0, 9.0] {
                let f_dist = FisherSnedecor::new(d1, df).unwrap();
                for i in 1..50 {
                    let f = 40.0 * f64::from(i) / 50.0;
                    row("f_sf", d1, df, f, f_sf(f, d1, df), f_dist.sf(f));
                }
            }
        }
        for a in [0.5, 1.0, 2.5, 10.0, 50.0, 400.0] {
            for b in [0.5, 1.0, 3.0, 20.0, 300.0] {
                for i in 1..50 {
                    let x = f64::from(i) / 50.0;
                    row(
                        "incomplete_beta",
                        a,
                        b,
                        x,
                        incomplete_beta(x, a, b),
                        statrs::function::beta::beta_reg(a, b, x),
                    );
                }
            }
        }
        std::fs::write(&path, out).unwrap();
    }
}
