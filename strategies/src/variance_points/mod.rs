//! `variance-points`: label queries where the demonstrations disagree most —
//! the comparison strategy for `change-point` (Lekha's thesis §3.7 asks at
//! change points; asking where the teacher was least consistent is the
//! usual uncertainty heuristic of learning from demonstration).
//!
//! Every demonstration is aligned to M_LfD (the motion learned from them)
//! with DTW ([`alfd_learners::dtw`], squared Euclidean over joints,
//! optional Sakoe–Chiba band). For each sample `i` of M_LfD, each
//! demonstration contributes the mean of its samples aligned to `i`; the
//! score of `i` is the variance across demonstrations of those states,
//! summed over joints (rad²) — [`aligned_variance`]. The scores are averaged
//! over the same `window_s` windows the change-point detector uses, and the
//! `n_points` windows of highest mean variance are picked greedily, each
//! pick ruling out its two neighbours (so the points are separate peaks, not
//! one long stretch around the largest disagreement); `n_points` defaults
//! to as many as the detector finds change points, so both strategies ask
//! about as many segments. From there the query loop is
//! the same as `change-point`'s ([`crate::segment_loop`]): segment
//! boundaries at the slowest instant of each picked window, a label query
//! per segment, a correction on "no", until every segment is confirmed.
//!
//! Deterministic: alignments run in parallel over demonstrations and are
//! summed in demonstration order; the random stream is only used if M_LfD
//! has to be refitted.

mod params;

pub use params::VariancePointsParams;

use crate::change_point::change_points;
use crate::segment_loop::{FigureNames, PointFinder, QueryPoints, ScoreTrace, SegmentQueries};
use alfd_learners::dtw::{Band, DtwError, DtwWorkspace};
use alfd_skill::prelude::*;
use rayon::prelude::*;

/// Per sample of `motion`: the variance across `demos` of their DTW-aligned
/// states, summed over dimensions (see the [module docs](self)). All zeros
/// for fewer than two demonstrations.
///
/// # Errors
/// [`DtwError`] for a demonstration of another dimension, non-finite values
/// or a bad band.
pub fn aligned_variance(motion: &Trajectory, demos: &[Trajectory], band: Band) -> Result<Vec<f64>, DtwError> {
    let (n, d) = (motion.len(), motion.dims());
    if demos.len() < 2 {
        return Ok(vec![0.0; n]);
    }
    let per_demo: Vec<Result<Vec<f64>, DtwError>> = demos
        .par_iter()
        .map(|demo| {
            if demo.dims() != d {
                return Err(DtwError::DimsMismatch { a: d, b: demo.dims() });
            }
            let mut path = Vec::new();
            DtwWorkspace::new().align(&motion.data, &demo.data, d, band, &mut path)?;
            let mut mean = vec![0.0; n * d];
            let mut count = vec![0usize; n];
            for &(i, j) in &path {
                count[i] += 1;
                for (m, x) in mean[i * d..(i + 1) * d].iter_mut().zip(demo.sample(j)) {
                    *m += x;
                }
            }
            for (i, &c) in count.iter().enumerate() {
                // Every motion sample is on the path (it is continuous), so c >= 1.
                let c = c.max(1) as f64;
                for m in &mut mean[i * d..(i + 1) * d] {
                    *m /= c;
                }
            }
            Ok(mean)
        })
        .collect();
    let mut sum = vec![0.0; n * d];
    let mut sq = vec![0.0; n * d];
    for m in per_demo {
        for ((s, q), x) in sum.iter_mut().zip(sq.iter_mut()).zip(m?) {
            *s += x;
            *q += x * x;
        }
    }
    let k = demos.len() as f64;
    Ok((0..n).map(|i| (0..d).map(|j| (sq[i * d + j] / k - (sum[i * d + j] / k).powi(2)).max(0.0)).sum()).collect())
}

/// `(start_s, end_s, mean score)` of one window.
type ScoredWindow = (f64, f64, f64);

/// Picks up to `n` windows of `window_s` with the highest mean score,
/// greedily, each pick ruling out its neighbours (ties: the earlier; only
/// positive scores), in time order; also returns every window as
/// `(start, end, mean score)`.
fn top_windows(t: &[f64], score: &[f64], window_s: f64, n: usize) -> (Vec<(f64, f64)>, Vec<ScoredWindow>) {
    let (Some(&t0), Some(&t1)) = (t.first(), t.last()) else { return (Vec::new(), Vec::new()) };
    let duration = t1 - t0;
    let count = ((duration / window_s - 1e-9).ceil().max(1.0)) as usize;
    let mut sum = vec![0.0; count];
    let mut num = vec![0usize; count];
    for (&ti, &s) in t.iter().zip(score) {
        let k = (((ti - t0) / window_s + 1e-9).floor() as usize).min(count - 1);
        sum[k] += s;
        num[k] += 1;
    }
    let windows: Vec<ScoredWindow> = (0..count)
        .map(|k| {
            let mean = if num[k] > 0 { sum[k] / num[k] as f64 } else { 0.0 };
            (k as f64 * window_s, ((k + 1) as f64 * window_s).min(duration), mean)
        })
        .collect();
    let means: Vec<f64> = windows.iter().map(|w| w.2).collect();
    let mut free = vec![true; count];
    let mut picked = Vec::new();
    for k in alfd_framework::query::top_k(&means, count) {
        if picked.len() == n || means[k].is_nan() || means[k] <= 0.0 {
            break;
        }
        if free[k] {
            picked.push(k);
            free[k.saturating_sub(1)..=(k + 1).min(count - 1)].fill(false);
        }
    }
    picked.sort_unstable();
    (picked.into_iter().map(|k| (windows[k].0, windows[k].1)).collect(), windows)
}

/// Where `variance-points` asks: the windows where the DTW-aligned
/// demonstrations vary most.
#[derive(Debug, Clone)]
pub struct HighestVariance {
    params: VariancePointsParams,
    band: Band,
}

impl PointFinder for HighestVariance {
    const KIND: &'static str = "variance-points";
    fn find(
        &self,
        motion: &Trajectory,
        ctx: &QueryContext<'_, Skill>,
        _rng: &mut StreamRng,
    ) -> Result<QueryPoints, PluginError> {
        query_points(&self.params, self.band, motion, &ctx.data.demos)
    }
}

/// The `variance-points` strategy (see the [module docs](self)).
pub type VariancePoints = SegmentQueries<HighestVariance>;

impl VariancePoints {
    /// The strategy with validated `params`.
    ///
    /// # Errors
    /// The first parameter that fails [`VariancePointsParams::validate`].
    pub fn new(params: VariancePointsParams) -> Result<Self, ParamError> {
        params.check()?;
        let band =
            Band::from_param(params.band).map_err(|_| ParamError::new("band", params.band, "a finite number >= 0"))?;
        let names = FigureNames {
            points: "variance_points",
            points_title: "Query points of M_LfD: windows where the DTW-aligned demonstrations vary most",
        };
        Ok(Self::from_finder(
            HighestVariance { params: params.clone(), band },
            params.min_segment_s,
            params.stream_score,
            names,
        ))
    }
}

fn query_points(
    params: &VariancePointsParams,
    band: Band,
    motion: &Trajectory,
    demos: &[Trajectory],
) -> Result<QueryPoints, PluginError> {
    let var = aligned_variance(motion, demos, band)
        .map_err(|e| PluginError::precondition("variance-points", e.to_string()))?;
    let n = if params.n_points > 0 { params.n_points } else { change_points(motion, params.window_s).len().max(1) };
    let (windows, scores) = top_windows(&motion.t, &var, params.window_s, n);
    let score = ScoreTrace::steps("variance across aligned demonstrations per window", "rad²", scores.into_iter());
    Ok(QueryPoints { windows, score: Some(score) })
}

/// Registers `variance-points`.
pub fn register(registry: &mut Registry) -> Result<(), alfd_framework::error::RegistryError> {
    registry.domain_mut::<alfd_skill::Skill>()?.strategies.add(
        "variance-points",
        "label queries where the DTW-aligned demonstrations vary most, corrections where the answer is no",
        |p: VariancePointsParams, ctx| {
            Ok(Box::new(VariancePoints::new(p).map_err(|e| ConfigError::from_param(ctx.key, e))?))
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skill_test_utils::sampled;

    #[test]
    fn variance_is_where_the_demonstrations_disagree_whatever_their_timing() {
        // Joint 0 is a steep ramp (a clock DTW cannot cheat on); joint 1 a bump at
        // t = 2 s whose height differs; one demonstration is played 20 % slower.
        let bump = |t: f64, h: f64| h * (-(t - 2.0).powi(2) / 0.05).exp();
        let demo = |h: f64, slow: f64| {
            sampled(2, 4.0 * slow, 100.0, move |t, j| if j == 0 { 20.0 * t / slow } else { bump(t / slow, h) })
        };
        let demos = [demo(0.0, 1.0), demo(0.5, 1.0), demo(1.0, 1.2)];
        let motion = demo(0.5, 1.0);
        let v = aligned_variance(&motion, &demos, Band::Full).unwrap();
        assert_eq!(v.len(), motion.len());
        let peak = (0..v.len()).max_by(|&a, &b| v[a].total_cmp(&v[b])).unwrap();
        assert!((motion.t[peak] - 2.0).abs() < 0.05, "peak at {}", motion.t[peak]);
        assert!((v[peak] - 1.0 / 6.0).abs() < 0.01, "variance of 0, 0.5, 1: {}", v[peak]);
        // Away from the bump the aligned demonstrations agree, the slow one included.
        assert!(v[50] < 1e-3 * v[peak], "{} vs {}", v[50], v[peak]);
        // Bumps of 0 and 0.5: variance 0.0625 at the top.
        let v2 = aligned_variance(&motion, &demos[..2], Band::Full).unwrap();
        assert!((v2[200] - 0.0625).abs() < 5e-3, "{}", v2[200]);
        assert!(aligned_variance(&motion, &demos[..1], Band::Full).unwrap().iter().all(|&x| x == 0.0));
    }

    #[test]
    fn top_windows_picks_separate_peaks() {
        let t: Vec<f64> = (0..=400).map(|i| i as f64 / 100.0).collect();
        // Scores 1 everywhere, 5 in [1.0, 2.0), 3 in [3.0, 3.5).
        let s: Vec<f64> = t
            .iter()
            .map(|&t| {
                if (1.0..2.0).contains(&t) {
                    5.0
                } else if (3.0..3.5).contains(&t) {
                    3.0
                } else {
                    1.0
                }
            })
            .collect();
        let (w, scores) = top_windows(&t, &s, 0.5, 3);
        // [1.0, 1.5] rules out [1.5, 2.0]; then [3.0, 3.5]; then the earliest 1-window left.
        assert_eq!(w, vec![(0.0, 0.5), (1.0, 1.5), (3.0, 3.5)]);
        assert_eq!(scores.len(), 8);
        assert_eq!(top_windows(&t, &s, 0.5, 1).0, vec![(1.0, 1.5)]);
        // Never more than the windows that can be separated, never a zero score.
        assert_eq!(top_windows(&t, &s, 0.5, 100).0.len(), 4);
        assert!(top_windows(&t, &vec![0.0; t.len()], 0.5, 3).0.is_empty());
    }

    #[test]
    fn rejects_demonstrations_of_another_dimension() {
        let motion = sampled(2, 1.0, 100.0, |t, _| t);
        let demos = [sampled(2, 1.0, 100.0, |t, _| t), sampled(3, 1.0, 100.0, |t, _| t)];
        assert!(matches!(aligned_variance(&motion, &demos, Band::Full), Err(DtwError::DimsMismatch { .. })));
    }
}
