//! Counter-based random numbers and smooth noise fields.
//!
//! Every per-cell random value is a pure function of `(key, cell index)`
//! (a SplitMix64 hash), never the next draw of a sequential generator. So a
//! raster filled in parallel is bit-identical whatever the number of threads
//! and whatever order the rows are visited in.

use alfd_framework::rng::{fnv1a, mix64};
use alfd_nav::grid::Shape;
use rayon::prelude::*;

/// The key of a named noise source under `seed` (fixed hash, never `std`'s).
pub fn key(seed: u64, name: &str) -> u64 {
    mix64(seed ^ mix64(fnv1a(name.as_bytes())))
}

/// A 64-bit hash of `(key, i)`.
#[inline]
pub fn hash(key: u64, i: u64) -> u64 {
    mix64(key ^ i.wrapping_mul(0xd6e8_feb8_6659_fd93))
}

/// A uniform value in `[0, 1)` from `(key, i)`.
#[inline]
pub fn uniform(key: u64, i: u64) -> f32 {
    (hash(key, i) >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

/// An approximately standard normal value from `(key, i)`: the sum of four
/// 16-bit uniforms, centred and scaled to unit variance (Irwin–Hall; the
/// tails stop at ±3.46, which is all imagery noise needs, at a fraction of
/// the cost of Box–Muller).
#[inline]
pub fn gauss(key: u64, i: u64) -> f32 {
    let h = hash(key, i);
    let s = (h & 0xffff) + ((h >> 16) & 0xffff) + ((h >> 32) & 0xffff) + (h >> 48);
    // mean of the sum is 4 * 32767.5, variance 4 * (65536² - 1) / 12
    (s as f32 - 131_070.0) * (3.0f32.sqrt() / 65_536.0)
}

/// Smooth fractal noise (value noise, summed octaves): each octave is a
/// lattice of uniform values in `[-1, 1]` with spacing `scale / 2^o` cells,
/// interpolated with a smoothstep; octave `o` has weight `gain^o`. The sum is
/// divided by the total weight, so values lie in `[-1, 1]` (typical standard
/// deviation 0.25–0.35). Octaves finer than 1.5 cells are skipped.
pub fn fbm(shape: Shape, key: u64, scale: f64, octaves: u32, gain: f32) -> Vec<f32> {
    let cols = shape.cols;
    /// One octave: lattice geometry and, per lattice column, the run of grid
    /// columns between it and the next one (with their smoothstep weights).
    struct Octave {
        key: u64,
        inv: f64,
        oy: f64,
        j0: i64,
        /// `starts[j]..starts[j + 1]` are the grid columns in lattice cell j.
        starts: Vec<usize>,
        wx: Vec<f32>,
        amp: f32,
    }
    let mut octs = Vec::new();
    let mut total = 0.0f32;
    let mut amp = 1.0f32;
    for o in 0..octaves {
        let s = scale / f64::from(1u32 << o.min(30));
        if s < 1.5 {
            break;
        }
        let ok = hash(key, u64::from(o) + 1);
        let ox = f64::from(uniform(ok, 1)) * 997.0;
        let oy = f64::from(uniform(ok, 2)) * 997.0;
        let inv = 1.0 / s;
        let j0 = (ox * inv).floor() as i64;
        let mut starts = vec![0usize];
        let mut wx = Vec::with_capacity(cols);
        let mut last = 0i64;
        for c in 0..cols {
            let x = (c as f64 + ox) * inv;
            let j = x.floor();
            let t = (x - j) as f32;
            let j = j as i64 - j0;
            while last < j {
                starts.push(c);
                last += 1;
            }
            wx.push(t * t * (3.0 - 2.0 * t));
        }
        starts.push(cols);
        octs.push(Octave { key: ok, inv, oy, j0, starts, wx, amp });
        total += amp;
        amp *= gain;
    }
    let norm = if total > 0.0 { 1.0 / total } else { 0.0 };
    let mut out = vec![0.0f32; shape.len()];
    // Per task: for each octave the lattice rows i and i + 1 last used.
    // Lattice values are pure functions of (key, i, j), so the cache only
    // saves hashing; it cannot change a result.
    type Cache = Vec<(u64, Vec<f32>, Vec<f32>)>;
    let init = || -> Cache { octs.iter().map(|_| (u64::MAX, Vec::new(), Vec::new())).collect() };
    out.par_chunks_mut(cols.max(1)).enumerate().for_each_init(init, |cache, (r, row)| {
        for (oct, (ci, la, lb)) in octs.iter().zip(cache.iter_mut()) {
            let y = (r as f64 + oct.oy) * oct.inv;
            let fi = y.floor();
            let t = (y - fi) as f32;
            let wy = t * t * (3.0 - 2.0 * t);
            let i = fi as i64 as u64;
            let n_j = oct.starts.len(); // lattice columns j0 .. j0 + n_j - 1 (one past the last cell)
            let fill = |v: &mut Vec<f32>, i: u64| {
                v.clear();
                v.extend((0..n_j).map(|j| lattice(oct.key, i, (oct.j0 + j as i64) as u64)));
            };
            if *ci != i {
                if *ci != u64::MAX && ci.wrapping_add(1) == i {
                    std::mem::swap(la, lb);
                } else {
                    fill(la, i);
                }
                fill(lb, i.wrapping_add(1));
                *ci = i;
            }
            for j in 0..n_j - 1 {
                let (c0, c1) = (oct.starts[j], oct.starts[j + 1]);
                if c0 == c1 {
                    continue;
                }
                let a = la[j] + (lb[j] - la[j]) * wy;
                let b = la[j + 1] + (lb[j + 1] - la[j + 1]) * wy;
                let (base, step) = (oct.amp * a, oct.amp * (b - a));
                for (v, &w) in row[c0..c1].iter_mut().zip(&oct.wx[c0..c1]) {
                    *v += base + step * w;
                }
            }
        }
        for v in row.iter_mut() {
            *v *= norm;
        }
    });
    out
}

#[inline]
fn lattice(key: u64, i: u64, j: u64) -> f32 {
    uniform(key, i.wrapping_mul(0x1_0000_0001).wrapping_add(j.wrapping_mul(0x9e37_79b9))) * 2.0 - 1.0
}

/// Smooth 1-D value noise in `[-1, 1]` with unit lattice spacing (scale the
/// argument to choose the wavelength).
pub fn noise1(key: u64, s: f64) -> f32 {
    let i = s.floor();
    let t = (s - i) as f32;
    let w = t * t * (3.0 - 2.0 * t);
    let i = i as i64 as u64;
    let a = lattice(key, 0, i);
    let b = lattice(key, 0, i.wrapping_add(1));
    a + (b - a) * w
}

/// The value below which a share `q` of `values` lies, estimated from a
/// fixed, evenly strided sample of at most 65 536 values (deterministic).
pub fn quantile(values: &[f32], q: f64) -> f32 {
    if values.is_empty() {
        return 0.0;
    }
    let step = (values.len() / 65_536).max(1);
    let mut s: Vec<f32> = values.iter().step_by(step).copied().collect();
    s.sort_by(f32::total_cmp);
    let k = ((q.clamp(0.0, 1.0) * (s.len() - 1) as f64).round() as usize).min(s.len() - 1);
    s[k]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_has_unit_moments() {
        let k = key(3, "g");
        let n = 200_000u64;
        let (mut s, mut s2) = (0.0f64, 0.0f64);
        for i in 0..n {
            let g = f64::from(gauss(k, i));
            s += g;
            s2 += g * g;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "{mean}");
        assert!((var - 1.0).abs() < 0.02, "{var}");
    }

    #[test]
    fn fbm_is_smooth_bounded_and_seeded() {
        let shape = Shape::new(64, 80);
        let a = fbm(shape, key(1, "f"), 16.0, 4, 0.5);
        assert_eq!(a, fbm(shape, key(1, "f"), 16.0, 4, 0.5));
        assert_ne!(a, fbm(shape, key(2, "f"), 16.0, 4, 0.5));
        assert!(a.iter().all(|v| (-1.0..=1.0).contains(v)));
        // neighbouring cells are much closer than random pairs
        let near: f32 = a.windows(2).map(|w| (w[0] - w[1]).abs()).sum::<f32>() / a.len() as f32;
        let far: f32 = a.iter().zip(a.iter().rev()).map(|(x, y)| (x - y).abs()).sum::<f32>() / a.len() as f32;
        assert!(near * 5.0 < far, "near {near} far {far}");
    }

    #[test]
    fn quantile_of_uniform_ramp() {
        let v: Vec<f32> = (0..1000).map(|i| i as f32).collect();
        assert_eq!(quantile(&v, 0.0), 0.0);
        assert_eq!(quantile(&v, 1.0), 999.0);
        assert!((quantile(&v, 0.25) - 250.0).abs() < 2.0);
    }
}
