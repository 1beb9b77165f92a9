//! The Sakoe–Chiba banded kernel: a row-by-row sweep over each row's column range.
//!
//! Cell `(i, j)` of an `n × m` problem is inside a band of integer width `W`
//! when `|i·(m−1) − j·(n−1)| ≤ W`: a strip around the straight line from
//! `(0, 0)` to `(n−1, m−1)`, defined in exact integer arithmetic so that the
//! band of `(a, b)` is the transpose of the band of `(b, a)` (DTW stays
//! symmetric). [`super::Band`] turns a radius into `W` and, for unequal
//! lengths, never lets it drop below `max(n−1, m−1)`: every row's range is
//! then non-empty, `lo` and `hi` never decrease, and `lo[i+1] ≤ hi[i] + 1`,
//! so the corner `(n−1, m−1)` is always reachable. (For equal lengths every
//! `W ≥ 0` contains the diagonal, so any width connects.)
//!
//! The band is for constraining the alignment, not for speed records: the
//! sweep is the plain textbook loop restricted to the band (costs summed
//! exactly like the unbanded kernel, so both give bit-identical results on
//! a band wide enough to cover everything).

use super::INF;

/// Column range `[lo, hi]` (inclusive) of row `i`; needs `n, m ≥ 2`.
pub(crate) fn row_range(i: usize, n: usize, m: usize, w: u64) -> (usize, usize) {
    let (n1, m1) = ((n - 1) as i128, (m - 1) as i128);
    let x = i as i128 * m1;
    let w = i128::from(w);
    let lo = -((w - x).div_euclid(n1)); // ceil((x - w) / n1)
    let hi = (x + w).div_euclid(n1);
    (lo.clamp(0, m1) as usize, hi.clamp(0, m1) as usize)
}

/// Reusable buffers of the banded sweep.
#[derive(Debug, Default, Clone)]
pub(crate) struct BandBuffers {
    ranges: Vec<(usize, usize)>,
    offsets: Vec<usize>,
    prev: Vec<f64>,
    cur: Vec<f64>,
    dirs: Vec<u8>,
}

/// Direction codes of the banded path.
const DIAG: u8 = 0;
const UP: u8 = 1;
const LEFT: u8 = 2;

impl BandBuffers {
    /// Accumulated cost of `a` (`n × dims`) against `b` (`m × dims`) inside
    /// band width `w`; with `PATH`, the directions are kept for [`Self::backtrack`].
    /// Needs `n, m ≥ 2`.
    pub(crate) fn run<const PATH: bool>(
        &mut self,
        a: &[f64],
        n: usize,
        b: &[f64],
        m: usize,
        dims: usize,
        w: u64,
    ) -> f64 {
        self.ranges.clear();
        self.ranges.extend((0..n).map(|i| row_range(i, n, m, w)));
        if PATH {
            self.offsets.clear();
            let mut total = 0;
            for &(lo, hi) in &self.ranges {
                self.offsets.push(total);
                total += hi - lo + 1;
            }
            if self.dirs.len() < total {
                self.dirs.resize(total, 0);
            }
        }
        self.prev.clear();
        self.prev.resize(m + 1, INF);
        self.cur.clear();
        self.cur.resize(m + 1, INF);
        // Row −1: D[-1][-1] = 0 at index 0, +∞ elsewhere.
        self.prev[0] = 0.0;
        let mut prev_written = (0, 0);
        let mut cur_written = (1, 0); // empty
        for i in 0..n {
            let (lo, hi) = self.ranges[i];
            if cur_written.0 <= cur_written.1 {
                self.cur[cur_written.0..=cur_written.1].fill(INF);
            }
            let ai = &a[i * dims..(i + 1) * dims];
            let prev = &self.prev;
            let cur = &mut self.cur;
            let mut left = INF;
            let off = if PATH { self.offsets[i] } else { 0 };
            for j in lo..=hi {
                let bj = &b[j * dims..(j + 1) * dims];
                let mut c = 0.0;
                for (x, y) in ai.iter().zip(bj) {
                    let t = x - y;
                    c += t * t;
                }
                let (diag, up) = (prev[j], prev[j + 1]);
                let from_up = up < diag;
                let m1 = if from_up { up } else { diag };
                let from_left = left < m1;
                let v = c + if from_left { left } else { m1 };
                cur[j + 1] = v;
                left = v;
                if PATH {
                    self.dirs[off + j - lo] = if from_left {
                        LEFT
                    } else if from_up {
                        UP
                    } else {
                        DIAG
                    };
                }
            }
            cur_written = (lo + 1, hi + 1);
            std::mem::swap(&mut self.prev, &mut self.cur);
            std::mem::swap(&mut prev_written, &mut cur_written);
        }
        self.prev[m]
    }

    /// The path of the last `run::<true>`, appended in forward order.
    pub(crate) fn backtrack(&self, n: usize, m: usize, path: &mut Vec<(usize, usize)>) {
        let start = path.len();
        let (mut i, mut j) = (n - 1, m - 1);
        loop {
            path.push((i, j));
            if i == 0 && j == 0 {
                break;
            }
            let (lo, _) = self.ranges[i];
            let code = self.dirs[self.offsets[i] + j - lo];
            if i == 0 || (j > 0 && code == LEFT) {
                j -= 1;
            } else if j == 0 || code == UP {
                i -= 1;
            } else {
                i -= 1;
                j -= 1;
            }
        }
        path[start..].reverse();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn connected(n: usize, m: usize, w: u64) {
        let r: Vec<_> = (0..n).map(|i| row_range(i, n, m, w)).collect();
        assert_eq!(r[0].0, 0);
        assert_eq!(r[n - 1].1, m - 1);
        for i in 0..n {
            assert!(r[i].0 <= r[i].1, "empty row {i} of {n}x{m} w={w}");
            if i + 1 < n {
                assert!(r[i + 1].0 >= r[i].0 && r[i + 1].1 >= r[i].1);
                assert!(r[i + 1].0 <= r[i].1 + 1, "gap after row {i} of {n}x{m} w={w}");
            }
        }
    }

    #[test]
    fn narrowest_band_is_connected() {
        for n in 2..30 {
            for m in 2..30 {
                connected(n, m, (n.max(m) - 1) as u64);
            }
        }
        connected(1000, 4000, 3999);
        connected(4000, 1000, 3999);
        for n in 2..30 {
            for w in 0..3 * n as u64 {
                connected(n, n, w);
            }
        }
    }

    #[test]
    fn band_is_symmetric_under_transpose() {
        for (n, m, w) in [(7, 19, 40u64), (19, 7, 40), (10, 10, 27), (3, 50, 49)] {
            for i in 0..n {
                for j in 0..m {
                    let (lo, hi) = row_range(i, n, m, w);
                    let (lo_t, hi_t) = row_range(j, m, n, w);
                    assert_eq!((lo..=hi).contains(&j), (lo_t..=hi_t).contains(&i), "{n}x{m} w={w} cell ({i},{j})");
                }
            }
        }
    }

    #[test]
    fn equal_lengths_give_the_classic_band() {
        // |i - j| <= r  <=>  |i (n-1) - j (n-1)| <= r (n-1)
        let n = 12;
        for r in 0..5usize {
            for i in 0..n {
                let (lo, hi) = row_range(i, n, n, (r * (n - 1)) as u64);
                assert_eq!((lo, hi), (i.saturating_sub(r), (i + r).min(n - 1)));
            }
        }
    }
}
