//! The time axis of the DBA average (issue 18).
//!
//! DBA (Petitjean et al. 2011) averages values only: the average has the
//! initial sequence's length, and giving its samples that sequence's clock
//! keeps the medoid's timing, however fast or slow the other demonstrations
//! were. [`DbaTiming::Aligned`] instead times every average sample by the
//! demonstration samples aligned to it — the same alignment its value is the
//! barycentre of — and resamples the result on a uniform clock.

use super::average::DbaResult;
use super::trajectory::resample;
use alfd_skill::Trajectory;
use serde::{Deserialize, Serialize};

/// Where the DBA average's times come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DbaTiming {
    /// Each average sample at the mean time of the demonstration samples
    /// aligned to it ([`DbaResult::positions`] / rate: per demonstration the
    /// mean time of its aligned samples, then the mean over demonstrations),
    /// the first sample at 0 and the last at the demonstrations' mean
    /// duration (every DTW path joins first to first and last to last);
    /// then linearly resampled at the rate. Two demonstrations of one motion,
    /// one slow and one fast, average to the middle speed.
    #[default]
    Aligned,
    /// The initial sequence's clock, `i / rate` (the medoid's timing with the
    /// default `init`): DBA as published, alfd's behaviour before issue 18.
    Initial,
}

/// The raw average on its time axis: `r.average` (`r.len` samples of
/// `names.len()` values) timed by `timing` for demonstrations of `lens`
/// samples, all sampled at `rate_hz`.
pub(crate) fn timed_average(
    r: DbaResult,
    lens: &[usize],
    names: &[String],
    rate_hz: f64,
    timing: DbaTiming,
) -> Trajectory {
    let clock = |n: usize| (0..n).map(|i| i as f64 / rate_hz).collect();
    match timing {
        DbaTiming::Initial => Trajectory { names: names.to_vec(), t: clock(r.len), data: r.average },
        DbaTiming::Aligned => {
            let d = names.len();
            let n = r.len;
            let end = lens.iter().map(|&l| (l - 1) as f64).sum::<f64>() / lens.len() as f64 / rate_hz;
            let mut t = Vec::with_capacity(n);
            let mut data = Vec::with_capacity(n * d);
            for i in 0..n {
                let ti = match i {
                    0 => 0.0,
                    _ if i == n - 1 => end,
                    _ => r.positions[i] / rate_hz,
                };
                // Positions never decrease, and a tie means both samples are
                // the barycentre of the same single sample of every
                // demonstration, i.e. equal: keep the first. (The pinned
                // last time is the largest a position can give, so the order
                // holds there too.)
                if t.last().is_some_and(|&last| ti <= last) {
                    continue;
                }
                t.push(ti);
                data.extend_from_slice(&r.average[i * d..(i + 1) * d]);
            }
            resample(&Trajectory { names: names.to_vec(), t, data }, rate_hz)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(average: Vec<f64>, positions: Vec<f64>) -> DbaResult {
        let len = positions.len();
        DbaResult { average, len, init_index: 0, costs: vec![0.0], iterations: 1, converged: true, positions }
    }

    #[test]
    fn initial_timing_is_the_sample_clock() {
        let names = vec!["x".to_string()];
        let tr =
            timed_average(result(vec![1.0, 2.0, 3.0], vec![0.0, 5.0, 9.0]), &[3], &names, 10.0, DbaTiming::Initial);
        assert_eq!(tr.t, vec![0.0, 0.1, 0.2]);
        assert_eq!(tr.data, vec![1.0, 2.0, 3.0]);
    }

    #[test]
    fn aligned_timing_maps_positions_to_time_and_pins_the_ends() {
        // Positions 0, 2, 4 in two demonstrations of 5 and 9 samples: the
        // end is pinned at the mean last index, (4 + 8) / 2 = 6 -> 0.6 s;
        // the middle sample sits at 0.2 s. Values are linear in between.
        let names = vec!["x".to_string()];
        let tr =
            timed_average(result(vec![0.0, 2.0, 8.0], vec![0.3, 2.0, 4.0]), &[5, 9], &names, 10.0, DbaTiming::Aligned);
        let want_t = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
        let want_x = [0.0, 1.0, 2.0, 3.5, 5.0, 6.5, 8.0];
        assert_eq!(tr.len(), want_t.len());
        for i in 0..tr.len() {
            assert!((tr.t[i] - want_t[i]).abs() < 1e-12, "t[{i}] = {}", tr.t[i]);
            assert!((tr.data[i] - want_x[i]).abs() < 1e-12, "x[{i}] = {}", tr.data[i]);
        }
    }

    #[test]
    fn aligned_timing_drops_tied_samples() {
        let names = vec!["x".to_string(), "y".to_string()];
        let r = result(vec![0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 3.0, 3.0], vec![0.0, 1.0, 1.0, 3.0]);
        let tr = timed_average(r, &[4], &names, 1.0, DbaTiming::Aligned);
        assert_eq!(tr.t, vec![0.0, 1.0, 2.0, 3.0]);
        assert_eq!(tr.data, vec![0.0, 0.0, 1.0, 1.0, 2.0, 2.0, 3.0, 3.0]);
    }
}
