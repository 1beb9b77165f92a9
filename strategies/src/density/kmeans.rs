//! K-means in a low-dimensional space: k-means++ seeding and Lloyd iterations.
//!
//! The points live in a [`SoaPoints`] (one `f32` array per coordinate), the
//! layout the nearest-centre kernel wants: it loads a SIMD register of one
//! coordinate of 8 (AVX2) consecutive points, and for each centre computes
//! `‖c‖² − 2 x·c` with one fused multiply-add per coordinate, keeping the best
//! value and index per lane (the `‖x‖²` term is the same for every centre).
//! Two registers are processed together to hide the FMA latency. The kernel is
//! compiled for the CPU found at run time through `pulp`'s dispatch (safe
//! code: AVX2+FMA on x86-64, a scalar fallback elsewhere); every lane does the
//! same fused operations in the same order on every path, so labels do not
//! depend on which path ran.
//!
//! Determinism: work is split into fixed chunks of [`CHUNK`] points. Per-chunk
//! partial sums (`f64`) are formed sequentially inside a chunk and added in
//! chunk order, so centres are bit-identical whatever the rayon thread count.
//! All buffers are allocated once per fit, not per iteration.
//!
//! Inertia (sum of squared distances to the assigned centre) is computed
//! exactly in `f64` from the per-cluster sums:
//! `Σ‖x‖² + Σ_k (n_k ‖c_k‖² − 2 c_k·S_k)`, with no extra pass.

use alfd_framework::rng::StreamRng;
use pulp::{Arch, Simd, WithSimd};
use rand::Rng;
use rayon::prelude::*;

/// Points per parallel work item (a multiple of [`PAD`]).
pub const CHUNK: usize = 8192;
/// Coordinate arrays are padded with zeros to a multiple of this many points,
/// so the kernel never needs a scalar tail (it covers 2 registers of 16 lanes).
pub const PAD: usize = 64;

/// Points stored coordinate by coordinate ("structure of arrays"), `f32`.
///
/// Coordinate `e` of point `i` is at `data[e * stride + i]`; `stride` is
/// `len` rounded up to [`PAD`], and the padding is zero.
#[derive(Debug, Clone, PartialEq)]
pub struct SoaPoints {
    dims: usize,
    len: usize,
    stride: usize,
    data: Vec<f32>,
}

impl SoaPoints {
    /// `len` points of `dims` coordinates, all zero.
    pub fn zeros(len: usize, dims: usize) -> Self {
        let stride = len.div_ceil(PAD) * PAD;
        Self { dims, len, stride, data: vec![0.0; stride * dims] }
    }

    /// From row-major `f32` values (`rows.len() / dims` points).
    ///
    /// # Panics
    /// If `dims == 0` or `rows.len()` is not a multiple of `dims`.
    pub fn from_rows(rows: &[f32], dims: usize) -> Self {
        assert!(
            dims > 0 && rows.len().is_multiple_of(dims),
            "SoaPoints::from_rows: length must be a multiple of dims > 0"
        );
        let mut p = Self::zeros(rows.len() / dims, dims);
        let len = p.len;
        p.data.par_chunks_mut(p.stride).enumerate().for_each(|(e, col)| {
            for (dst, row) in col[..len].iter_mut().zip(rows.chunks_exact(dims)) {
                *dst = row[e];
            }
        });
        p
    }

    /// From row-major `f64` values, rounded to `f32`.
    ///
    /// # Panics
    /// If `dims == 0` or `rows.len()` is not a multiple of `dims`.
    pub fn from_rows_f64(rows: &[f64], dims: usize) -> Self {
        assert!(
            dims > 0 && rows.len().is_multiple_of(dims),
            "SoaPoints::from_rows_f64: length must be a multiple of dims > 0"
        );
        let mut p = Self::zeros(rows.len() / dims, dims);
        let len = p.len;
        p.data.par_chunks_mut(p.stride).enumerate().for_each(|(e, col)| {
            for (dst, row) in col[..len].iter_mut().zip(rows.chunks_exact(dims)) {
                *dst = row[e] as f32;
            }
        });
        p
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.len
    }
    /// True when there is no point.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Coordinates per point.
    pub fn dims(&self) -> usize {
        self.dims
    }
    /// Coordinate `e` of every point (length [`len`](Self::len)).
    pub fn coord(&self, e: usize) -> &[f32] {
        &self.data[e * self.stride..e * self.stride + self.len]
    }
    /// Point `i` as a vector.
    pub fn point(&self, i: usize) -> Vec<f32> {
        (0..self.dims).map(|e| self.data[e * self.stride + i]).collect()
    }
    /// Point `i`, coordinate `e`.
    pub fn get(&self, i: usize, e: usize) -> f32 {
        self.data[e * self.stride + i]
    }
    /// Coordinate `e` including the zero padding.
    fn padded(&self, e: usize) -> &[f32] {
        &self.data[e * self.stride..(e + 1) * self.stride]
    }
    /// Mutable coordinate `e` including the padding (callers keep the padding zero).
    pub(crate) fn padded_mut(&mut self, e: usize) -> &mut [f32] {
        &mut self.data[e * self.stride..(e + 1) * self.stride]
    }
    /// Number of work chunks.
    fn n_chunks(&self) -> usize {
        self.stride.div_ceil(CHUNK)
    }
    /// Point range `[start, start + valid)` of chunk `c` and its padded length.
    fn chunk_range(&self, c: usize) -> (usize, usize, usize) {
        let start = c * CHUNK;
        let padded = CHUNK.min(self.stride - start);
        let valid = self.len.saturating_sub(start).min(padded);
        (start, valid, padded)
    }

    /// Mean over coordinates of the per-coordinate variance (population),
    /// the scale of the relative `tolerance` (as in scikit-learn).
    pub fn mean_variance(&self) -> f64 {
        if self.len == 0 {
            return 0.0;
        }
        let n = self.len as f64;
        let mut total = 0.0;
        for e in 0..self.dims {
            let parts: Vec<(f64, f64)> = self
                .coord(e)
                .par_chunks(CHUNK)
                .map(|c| c.iter().fold((0.0, 0.0), |(s, q), &v| (s + f64::from(v), q + f64::from(v) * f64::from(v))))
                .collect();
            let (s, q) = parts.iter().fold((0.0, 0.0), |(s, q), &(a, b)| (s + a, q + b));
            let mean = s / n;
            total += (q / n - mean * mean).max(0.0);
        }
        total / self.dims as f64
    }

    /// Sum of squared norms of all points, `f64`, in chunk order.
    fn sum_sq_norms(&self) -> f64 {
        let parts: Vec<f64> = (0..self.n_chunks())
            .into_par_iter()
            .map(|c| {
                let (start, valid, _) = self.chunk_range(c);
                let mut s = 0.0;
                for e in 0..self.dims {
                    s += self.coord(e)[start..start + valid].iter().map(|&v| f64::from(v) * f64::from(v)).sum::<f64>();
                }
                s
            })
            .collect();
        parts.iter().sum()
    }
}

/// Centres as the kernel reads them: `‖c‖²` and `−2c`, rounded to `f32`.
#[derive(Debug, Clone)]
pub(crate) struct CentreTables {
    k: usize,
    dims: usize,
    cc: Vec<f32>,
    m2: Vec<f32>,
}

impl CentreTables {
    /// Tables of `centres` (`k × dims` row-major, `f64`).
    pub(crate) fn new(centres: &[f64], dims: usize) -> Self {
        let k = centres.len() / dims;
        let cc = centres.chunks_exact(dims).map(|c| c.iter().map(|v| v * v).sum::<f64>() as f32).collect();
        let m2 = centres.iter().map(|&v| (-2.0 * v) as f32).collect();
        Self { k, dims, cc, m2 }
    }
}

/// The SIMD nearest-centre search over `D`-dimensional points.
struct Nearest<'a, const D: usize> {
    coords: [&'a [f32]; D],
    tables: &'a CentreTables,
    labels: &'a mut [u32],
}

impl<const D: usize> WithSimd for Nearest<'_, D> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) -> Self::Output {
        let Self { coords, tables, labels } = self;
        let k = tables.k;
        let cc = &tables.cc[..k];
        let m2 = &tables.m2[..k * D];
        let xv: [&[S::f32s]; D] = core::array::from_fn(|e| S::as_simd_f32s(coords[e]).0);
        let (lv, _) = S::as_mut_simd_u32s(labels);
        let inf = simd.splat_f32s(f32::INFINITY);
        let zero = simd.splat_u32s(0);
        let nv = lv.len();
        let mut b = 0;
        // Two registers of points per centre loop: the FMA chains of one hide
        // the latency of the other.
        while b + 2 <= nv {
            let x0: [S::f32s; D] = core::array::from_fn(|e| xv[e][b]);
            let x1: [S::f32s; D] = core::array::from_fn(|e| xv[e][b + 1]);
            let (mut b0, mut b1, mut i0, mut i1) = (inf, inf, zero, zero);
            for (q, (&c2, m)) in cc.iter().zip(m2.chunks_exact(D)).enumerate() {
                let mut d0 = simd.splat_f32s(c2);
                let mut d1 = d0;
                for e in 0..D {
                    let me = simd.splat_f32s(m[e]);
                    d0 = simd.mul_add_f32s(x0[e], me, d0);
                    d1 = simd.mul_add_f32s(x1[e], me, d1);
                }
                let qv = simd.splat_u32s(q as u32);
                let l0 = simd.less_than_f32s(d0, b0);
                let l1 = simd.less_than_f32s(d1, b1);
                // min, not a select: one µop instead of two (blendv); the
                // lanes where it matters (d < b) agree, d is never NaN for
                // finite points, and a NaN point keeps label 0 either way.
                b0 = simd.min_f32s(d0, b0);
                b1 = simd.min_f32s(d1, b1);
                i0 = simd.select_u32s(l0, qv, i0);
                i1 = simd.select_u32s(l1, qv, i1);
            }
            lv[b] = i0;
            lv[b + 1] = i1;
            b += 2;
        }
        if b < nv {
            let x0: [S::f32s; D] = core::array::from_fn(|e| xv[e][b]);
            let (mut b0, mut i0) = (inf, zero);
            for (q, (&c2, m)) in cc.iter().zip(m2.chunks_exact(D)).enumerate() {
                let mut d0 = simd.splat_f32s(c2);
                for e in 0..D {
                    d0 = simd.mul_add_f32s(x0[e], simd.splat_f32s(m[e]), d0);
                }
                let l0 = simd.less_than_f32s(d0, b0);
                b0 = simd.min_f32s(d0, b0);
                i0 = simd.select_u32s(l0, simd.splat_u32s(q as u32), i0);
            }
            lv[b] = i0;
        }
    }
}

/// The same search for any dimension, one point at a time: the operations
/// of one SIMD lane above, so its labels are identical.
fn nearest_scalar(coords: &[&[f32]], tables: &CentreTables, labels: &mut [u32]) {
    let dims = tables.dims;
    for (i, lab) in labels.iter_mut().enumerate() {
        let mut best = f32::INFINITY;
        let mut bi = 0u32;
        for (q, (&c2, m)) in tables.cc.iter().zip(tables.m2.chunks_exact(dims)).enumerate() {
            let mut d = c2;
            for (x, &me) in coords.iter().zip(m) {
                d = x[i].mul_add(me, d);
            }
            if d < best {
                best = d;
                bi = q as u32;
            }
        }
        *lab = bi;
    }
}

/// Labels of the padded points `[start, start + labels.len())`: index of the
/// nearest centre, ties to the lowest index.
pub(crate) fn nearest_chunk(points: &SoaPoints, start: usize, tables: &CentreTables, labels: &mut [u32]) {
    let len = labels.len();
    debug_assert!(len.is_multiple_of(PAD) && start.is_multiple_of(PAD));
    macro_rules! go {
        ($d:literal) => {{
            let coords: [&[f32]; $d] = core::array::from_fn(|e| &points.padded(e)[start..start + len]);
            Arch::new().dispatch(Nearest::<$d> { coords, tables, labels })
        }};
    }
    match points.dims {
        1 => go!(1),
        2 => go!(2),
        3 => go!(3),
        4 => go!(4),
        5 => go!(5),
        6 => go!(6),
        7 => go!(7),
        8 => go!(8),
        _ => {
            let coords: Vec<&[f32]> = (0..points.dims).map(|e| &points.padded(e)[start..start + len]).collect();
            nearest_scalar(&coords, tables, labels)
        }
    }
}

/// Nearest centre of every point (ties to the lowest index), in parallel.
pub fn assign(points: &SoaPoints, centres: &[f64]) -> Vec<u32> {
    let tables = CentreTables::new(centres, points.dims);
    let mut labels = vec![0u32; points.stride];
    labels.par_chunks_mut(CHUNK).enumerate().for_each(|(c, lab)| nearest_chunk(points, c * CHUNK, &tables, lab));
    labels.truncate(points.len);
    labels
}

/// Exact (`f64`) sum of squared distances of each point to `centres[labels[i]]`.
pub fn inertia_of(points: &SoaPoints, centres: &[f64], labels: &[u32]) -> f64 {
    let dims = points.dims;
    let parts: Vec<f64> = labels
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(c, lab)| {
            let start = c * CHUNK;
            let mut s = 0.0;
            for (i, &q) in lab.iter().enumerate() {
                let ctr = &centres[q as usize * dims..(q as usize + 1) * dims];
                for (e, &cv) in ctr.iter().enumerate() {
                    let d = f64::from(points.get(start + i, e)) - cv;
                    s += d * d;
                }
            }
            s
        })
        .collect();
    parts.iter().sum()
}

/// Per-chunk accumulators of one Lloyd step.
#[derive(Debug, Clone)]
struct Partial {
    sums: Vec<f64>,
    counts: Vec<u64>,
}

/// Adds the points of one chunk into per-cluster sums (sequential, fixed order).
fn accumulate(points: &SoaPoints, start: usize, labels: &[u32], part: &mut Partial) {
    let dims = points.dims;
    part.sums.fill(0.0);
    part.counts.fill(0);
    macro_rules! go {
        ($d:literal) => {{
            let coords: [&[f32]; $d] = core::array::from_fn(|e| &points.coord(e)[start..start + labels.len()]);
            for (i, &q) in labels.iter().enumerate() {
                let q = q as usize;
                part.counts[q] += 1;
                let s = &mut part.sums[q * $d..q * $d + $d];
                for e in 0..$d {
                    s[e] += f64::from(coords[e][i]);
                }
            }
        }};
    }
    match dims {
        1 => go!(1),
        2 => go!(2),
        3 => go!(3),
        4 => go!(4),
        _ => {
            for (i, &q) in labels.iter().enumerate() {
                let q = q as usize;
                part.counts[q] += 1;
                for e in 0..dims {
                    part.sums[q * dims + e] += f64::from(points.get(start + i, e));
                }
            }
        }
    }
}

/// What one Lloyd run did.
#[derive(Debug, Clone, PartialEq)]
pub struct LloydReport {
    /// Lloyd iterations run (assignment + centre update each).
    pub iterations: usize,
    /// True when the squared centre shift fell to the tolerance before `max_iter`.
    pub converged: bool,
    /// `inertia[t]`: sum of squared distances of the points to their assigned
    /// centre at the start of iteration `t` (never increases, up to rounding).
    pub inertia: Vec<f64>,
    /// Inertia of the final centres with a final assignment.
    pub final_inertia: f64,
    /// Points per cluster in the final assignment.
    pub counts: Vec<u64>,
    /// Empty clusters re-seeded (at the point farthest from its centre).
    pub reseeded: usize,
}

/// Lloyd's algorithm from `centres` (`k × dims`, row-major, updated in place).
///
/// Runs at most `max_iter` iterations; stops early when the sum over centres
/// of the squared shift is `<= tol_abs` (use 0 to run all iterations unless
/// a fixed point is reached). An empty cluster is re-seeded at the point
/// farthest from its assigned centre (deterministic; ties to the lowest index).
///
/// # Panics
/// If `centres.len()` is not a positive multiple of `points.dims()`.
pub fn lloyd(points: &SoaPoints, centres: &mut [f64], max_iter: usize, tol_abs: f64) -> LloydReport {
    let dims = points.dims;
    assert!(!centres.is_empty() && centres.len().is_multiple_of(dims), "lloyd: centres must be k x dims with k >= 1");
    let k = centres.len() / dims;
    let sum_sq = points.sum_sq_norms();
    let mut labels = vec![0u32; points.stride];
    let mut partials = vec![Partial { sums: vec![0.0; k * dims], counts: vec![0; k] }; points.n_chunks()];
    let mut sums = vec![0.0; k * dims];
    let mut counts = vec![0u64; k];
    let mut report = LloydReport {
        iterations: 0,
        converged: false,
        inertia: Vec::with_capacity(max_iter),
        final_inertia: 0.0,
        counts: Vec::new(),
        reseeded: 0,
    };
    let step = |centres: &[f64], labels: &mut [u32], partials: &mut [Partial], sums: &mut [f64], counts: &mut [u64]| {
        let tables = CentreTables::new(centres, dims);
        labels.par_chunks_mut(CHUNK).zip(partials.par_iter_mut()).enumerate().for_each(|(c, (lab, part))| {
            let (start, valid, _) = points.chunk_range(c);
            nearest_chunk(points, start, &tables, lab);
            accumulate(points, start, &lab[..valid], part);
        });
        sums.fill(0.0);
        counts.fill(0);
        for p in partials.iter() {
            for (s, v) in sums.iter_mut().zip(&p.sums) {
                *s += v;
            }
            for (s, v) in counts.iter_mut().zip(&p.counts) {
                *s += v;
            }
        }
        // Σ‖x − c_q‖² = Σ‖x‖² + Σ_q (n_q ‖c_q‖² − 2 c_q·S_q)
        let mut inertia = sum_sq;
        for ((c, s), &n) in centres.chunks_exact(dims).zip(sums.chunks_exact(dims)).zip(counts.iter()) {
            let cc: f64 = c.iter().map(|v| v * v).sum();
            let cs: f64 = c.iter().zip(s).map(|(a, b)| a * b).sum();
            inertia += n as f64 * cc - 2.0 * cs;
        }
        inertia.max(0.0)
    };
    for _ in 0..max_iter {
        let inertia = step(centres, &mut labels, &mut partials, &mut sums, &mut counts);
        report.inertia.push(inertia);
        report.iterations += 1;
        let empty: Vec<usize> = (0..k).filter(|&q| counts[q] == 0).collect();
        let mut shift = 0.0;
        for ((c, s), &n) in centres.chunks_exact_mut(dims).zip(sums.chunks_exact(dims)).zip(counts.iter()) {
            if n > 0 {
                for (cv, &sv) in c.iter_mut().zip(s) {
                    let new = sv / n as f64;
                    shift += (new - *cv) * (new - *cv);
                    *cv = new;
                }
            }
        }
        if !empty.is_empty() {
            let far = farthest_points(points, &labels[..points.len], centres, empty.len());
            for (&q, &(i, d)) in empty.iter().zip(&far) {
                if d > 0.0 {
                    for e in 0..dims {
                        let new = f64::from(points.get(i, e));
                        shift += (new - centres[q * dims + e]).powi(2);
                        centres[q * dims + e] = new;
                    }
                    report.reseeded += 1;
                }
            }
        }
        if shift <= tol_abs {
            report.converged = true;
            break;
        }
    }
    report.final_inertia = step(centres, &mut labels, &mut partials, &mut sums, &mut counts);
    report.counts = counts;
    report
}

/// The `m` points farthest from their assigned centre, `(index, squared distance)`,
/// farthest first, ties to the lowest index.
fn farthest_points(points: &SoaPoints, labels: &[u32], centres: &[f64], m: usize) -> Vec<(usize, f64)> {
    let dims = points.dims;
    let top = |mut v: Vec<(usize, f64)>| {
        v.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        v.truncate(m);
        v
    };
    let parts: Vec<Vec<(usize, f64)>> = labels
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(c, lab)| {
            let start = c * CHUNK;
            let all = lab
                .iter()
                .enumerate()
                .map(|(i, &q)| {
                    let ctr = &centres[q as usize * dims..(q as usize + 1) * dims];
                    let d: f64 =
                        ctr.iter().enumerate().map(|(e, &cv)| (f64::from(points.get(start + i, e)) - cv).powi(2)).sum();
                    (start + i, d)
                })
                .collect();
            top(all)
        })
        .collect();
    top(parts.into_iter().flatten().collect())
}

/// k-means++ seeding (Arthur & Vassilvitskii 2007): the first centre is a
/// uniformly drawn point, each next one a point drawn with probability
/// proportional to its squared distance to the nearest centre chosen so far.
///
/// Each step is one parallel pass that updates the per-point minimum distance
/// with the newest centre only (`O(n·k)` in total) and sums it per chunk; the
/// draw walks the chunk sums in order, so the result depends only on `rng`.
/// If every point already coincides with a centre, the next one is drawn
/// uniformly. Returns `k × dims` centres, row-major; empty if there is no point.
pub fn kmeans_plus_plus(points: &SoaPoints, k: usize, rng: &mut StreamRng) -> Vec<f64> {
    let n = points.len;
    let dims = points.dims;
    if n == 0 || k == 0 {
        return Vec::new();
    }
    let mut centres = Vec::with_capacity(k * dims);
    let mut mind = vec![f32::INFINITY; n];
    let mut chunk_sums = vec![0.0f64; n.div_ceil(CHUNK)];
    let mut next = rng.gen_range(0..n);
    for j in 0..k {
        let c: Vec<f32> = points.point(next);
        centres.extend(c.iter().map(|&v| f64::from(v)));
        if j + 1 == k {
            break;
        }
        mind.par_chunks_mut(CHUNK).zip(chunk_sums.par_iter_mut()).enumerate().for_each(|(ci, (md, cs))| {
            let start = ci * CHUNK;
            *cs = Arch::new().dispatch(|| update_min_dist(points, start, &c, md));
        });
        let total: f64 = chunk_sums.iter().sum();
        next = if total > 0.0 && total.is_finite() {
            let mut u = rng.r#gen::<f64>() * total;
            let mut chosen = None;
            for (ci, &cs) in chunk_sums.iter().enumerate() {
                if u < cs {
                    chosen = Some(ci);
                    break;
                }
                u -= cs;
            }
            // Rounding can leave u just above the last chunk sum: take the last chunk with weight.
            let ci = chosen.or_else(|| chunk_sums.iter().rposition(|&s| s > 0.0)).unwrap_or(0);
            let md = &mind[ci * CHUNK..((ci + 1) * CHUNK).min(n)];
            let mut pick = None;
            for (i, &d) in md.iter().enumerate() {
                let d = f64::from(d);
                if u < d {
                    pick = Some(i);
                    break;
                }
                u -= d;
            }
            ci * CHUNK + pick.or_else(|| md.iter().rposition(|&d| d > 0.0)).unwrap_or(0)
        } else {
            rng.gen_range(0..n)
        };
    }
    centres
}

/// `md[i] = min(md[i], ‖x_i − c‖²)` over one chunk; returns the chunk's sum of
/// `md` (eight interleaved `f64` accumulators combined in a fixed order).
#[inline(always)]
fn update_min_dist(points: &SoaPoints, start: usize, c: &[f32], md: &mut [f32]) -> f64 {
    let mut acc = [0.0f32; 256];
    // Squared distance accumulated coordinate by coordinate over sub-blocks of 256 points.
    let mut lanes = [0.0f64; 8];
    for (b, mdb) in md.chunks_mut(256).enumerate() {
        let s = start + b * 256;
        let l = mdb.len();
        let acc = &mut acc[..l];
        acc.fill(0.0);
        for (e, &ce) in c.iter().enumerate() {
            let x = &points.coord(e)[s..s + l];
            for (a, &xv) in acc.iter_mut().zip(x) {
                let d = xv - ce;
                *a += d * d;
            }
        }
        for (m, &a) in mdb.iter_mut().zip(acc.iter()) {
            *m = m.min(a);
        }
        for (i, &m) in mdb.iter().enumerate() {
            lanes[i % 8] += f64::from(m);
        }
    }
    ((lanes[0] + lanes[1]) + (lanes[2] + lanes[3])) + ((lanes[4] + lanes[5]) + (lanes[6] + lanes[7]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_framework::rng::stream;
    use rand_distr::{Distribution, StandardNormal};

    /// `per` points around each of `centres` (sd `sd`), row-major f64.
    fn blobs(centres: &[[f64; 3]], per: usize, sd: f64, seed: u64) -> Vec<f64> {
        let mut rng = stream(seed, "blobs", 0);
        let mut v = Vec::new();
        for _ in 0..per {
            for c in centres {
                for &ce in c {
                    let z: f64 = StandardNormal.sample(&mut rng);
                    v.push(ce + sd * z);
                }
            }
        }
        v
    }

    fn brute_inertia(rows: &[f64], dims: usize, centres: &[f64]) -> f64 {
        rows.chunks_exact(dims)
            .map(|x| {
                centres
                    .chunks_exact(dims)
                    .map(|c| x.iter().zip(c).map(|(a, b)| (a - b) * (a - b)).sum::<f64>())
                    .fold(f64::INFINITY, f64::min)
            })
            .sum()
    }

    #[test]
    fn soa_layout_round_trips_and_pads_with_zeros() {
        let rows: Vec<f32> = (0..30).map(|v| v as f32).collect();
        let p = SoaPoints::from_rows(&rows, 3);
        assert_eq!(p.len(), 10);
        assert_eq!(p.point(4), vec![12.0, 13.0, 14.0]);
        assert_eq!(p.coord(1)[2], 7.0);
        assert_eq!(p.stride % PAD, 0);
        assert!(p.padded(2)[10..].iter().all(|&v| v == 0.0));
    }

    #[test]
    fn nearest_matches_brute_force_for_every_dimension() {
        let mut rng = stream(5, "t", 0);
        for dims in [1usize, 2, 3, 4, 5, 8, 9, 12] {
            let n = 1000;
            let rows: Vec<f32> = (0..n * dims).map(|_| rng.gen_range(-3.0..3.0)).collect();
            let centres: Vec<f64> = (0..17 * dims).map(|_| rng.gen_range(-3.0..3.0)).collect();
            let p = SoaPoints::from_rows(&rows, dims);
            let labels = assign(&p, &centres);
            for (i, x) in rows.chunks_exact(dims).enumerate() {
                let d = |q: usize| -> f64 {
                    x.iter().zip(&centres[q * dims..(q + 1) * dims]).map(|(&a, b)| (f64::from(a) - b).powi(2)).sum()
                };
                let best = (0..17).map(d).fold(f64::INFINITY, f64::min);
                // f32 expanded form: the chosen centre is optimal up to rounding.
                assert!(d(labels[i] as usize) <= best + 1e-4, "dims {dims} point {i}");
            }
        }
    }

    #[test]
    fn inertia_never_increases() {
        let rows = blobs(&[[0.0, 0.0, 0.0], [1.0, 0.5, 0.0], [0.0, 1.0, 1.0], [2.0, 2.0, 2.0]], 3000, 0.6, 1);
        let p = SoaPoints::from_rows_f64(&rows, 3);
        let mut centres = kmeans_plus_plus(&p, 12, &mut stream(1, "init", 0));
        let r = lloyd(&p, &mut centres, 60, 0.0);
        let mut all = r.inertia.clone();
        all.push(r.final_inertia);
        for w in all.windows(2) {
            assert!(w[1] <= w[0] * (1.0 + 1e-9), "inertia rose: {} -> {}", w[0], w[1]);
        }
        assert!(all[all.len() - 1] < all[0] * 0.9, "Lloyd should improve on k-means++: {all:?}");
        // The sum-based inertia matches a direct evaluation.
        let labels = assign(&p, &centres);
        let direct = inertia_of(&p, &centres, &labels);
        assert!((direct - r.final_inertia).abs() <= 1e-9 * direct, "{direct} vs {}", r.final_inertia);
    }

    #[test]
    fn matches_brute_force_optimum_on_tiny_data() {
        // 9 points, 3 clusters: enumerate all 3^9 labelings for the optimal inertia.
        let pts: [[f64; 3]; 9] = [
            [0.0, 0.0, 0.0],
            [0.3, 0.1, 0.0],
            [0.1, 0.4, 0.2],
            [3.0, 3.1, 0.0],
            [3.2, 2.9, 0.3],
            [2.8, 3.0, 0.1],
            [0.0, 3.0, 3.0],
            [0.2, 3.3, 2.9],
            [5.0, 5.0, 5.0],
        ];
        let rows: Vec<f64> = pts.iter().flatten().copied().collect();
        let mut best = f64::INFINITY;
        for code in 0..3usize.pow(9) {
            let lab: Vec<usize> = (0..9).map(|i| code / 3usize.pow(i) % 3).collect();
            let mut cost = 0.0;
            for q in 0..3 {
                let members: Vec<&[f64; 3]> = pts.iter().zip(&lab).filter(|(_, l)| **l == q).map(|(p, _)| p).collect();
                if members.is_empty() {
                    continue;
                }
                let m: Vec<f64> =
                    (0..3).map(|e| members.iter().map(|p| p[e]).sum::<f64>() / members.len() as f64).collect();
                cost += members.iter().map(|p| (0..3).map(|e| (p[e] - m[e]).powi(2)).sum::<f64>()).sum::<f64>();
            }
            best = best.min(cost);
        }
        let p = SoaPoints::from_rows_f64(&rows, 3);
        // Lloyd finds a local optimum: started from every triple of points, the best run is the global one.
        let mut ours = f64::INFINITY;
        for a in 0..9 {
            for b in a + 1..9 {
                for c in b + 1..9 {
                    let mut ctr: Vec<f64> = [a, b, c].iter().flat_map(|&i| pts[i]).collect();
                    let r = lloyd(&p, &mut ctr, 50, 0.0);
                    assert!((brute_inertia(&rows, 3, &ctr) - r.final_inertia).abs() < 1e-4);
                    assert!(r.final_inertia >= best - 1e-4, "below the optimum: {}", r.final_inertia);
                    ours = ours.min(r.final_inertia);
                }
            }
        }
        assert!((ours - best).abs() < 1e-4 * best.max(1.0), "ours {ours}, optimum {best}");
        // seeded k-means++ runs never beat the optimum either
        for s in 0..8 {
            let mut c = kmeans_plus_plus(&p, 3, &mut stream(s, "init", 0));
            assert!(lloyd(&p, &mut c, 50, 0.0).final_inertia >= best - 1e-4);
        }
    }

    #[test]
    fn agrees_with_linfa_kmeans_on_small_data() {
        use linfa::prelude::*;
        use linfa_clustering::KMeans;
        let centres_true = [[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, 3.0], [3.0, 3.0, 3.0]];
        let rows = blobs(&centres_true, 400, 0.5, 9);
        let p = SoaPoints::from_rows_f64(&rows, 3);
        let mut ours = kmeans_plus_plus(&p, 5, &mut stream(2, "init", 0));
        let r = lloyd(&p, &mut ours, 100, 1e-10);
        let arr = ndarray::Array2::from_shape_vec((rows.len() / 3, 3), rows.clone()).unwrap();
        let model = KMeans::params_with_rng(5, stream(2, "linfa", 0))
            .n_runs(4)
            .max_n_iterations(100)
            .tolerance(1e-8)
            .fit(&DatasetBase::from(arr))
            .unwrap();
        let theirs: Vec<f64> = model.centroids().iter().copied().collect();
        let (a, b) = (brute_inertia(&rows, 3, &ours), brute_inertia(&rows, 3, &theirs));
        assert!((a - b).abs() <= 0.01 * b, "ours {a} linfa {b}");
        assert!((a - r.final_inertia).abs() <= 1e-3 * a);
    }

    #[test]
    fn kmeans_plus_plus_is_deterministic_per_rng() {
        let rows = blobs(&[[0.0, 0.0, 0.0], [4.0, 0.0, 0.0]], 20_000, 1.0, 3);
        let p = SoaPoints::from_rows_f64(&rows, 3);
        let a = kmeans_plus_plus(&p, 10, &mut stream(4, "init", 0));
        let b = kmeans_plus_plus(&p, 10, &mut stream(4, "init", 0));
        let c = kmeans_plus_plus(&p, 10, &mut stream(4, "init", 1));
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_eq!(a.len(), 30);
        // every seed is one of the points
        for ctr in a.chunks_exact(3) {
            assert!(rows.chunks_exact(3).any(|x| x.iter().zip(ctr).all(|(u, v)| (*u as f32) as f64 == *v)));
        }
    }

    #[test]
    fn kmeans_plus_plus_spreads_seeds_over_separated_blobs() {
        let cs = [[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 0.0, 10.0]];
        let rows = blobs(&cs, 500, 0.1, 4);
        let p = SoaPoints::from_rows_f64(&rows, 3);
        for s in 0..5 {
            let c = kmeans_plus_plus(&p, 4, &mut stream(s, "init", 0));
            let mut hit = [false; 4];
            for ctr in c.chunks_exact(3) {
                let q = cs.iter().position(|t| t.iter().zip(ctr).all(|(a, b)| (a - b).abs() < 1.0)).unwrap();
                hit[q] = true;
            }
            assert_eq!(hit, [true; 4], "seed {s}: {c:?}");
        }
    }

    #[test]
    fn identical_with_one_and_two_threads() {
        let rows = blobs(&[[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, 0.0, 1.0]], 15_000, 0.7, 6);
        let p = SoaPoints::from_rows_f64(&rows, 3);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let mut c = kmeans_plus_plus(&p, 9, &mut stream(8, "init", 0));
                let r = lloyd(&p, &mut c, 30, 0.0);
                (c, r)
            })
        };
        assert_eq!(run(1), run(2));
    }

    #[test]
    fn empty_clusters_are_reseeded() {
        // Two far groups; start with three centres, one of them far from every point.
        let mut rows = blobs(&[[0.0, 0.0, 0.0], [5.0, 5.0, 5.0]], 200, 0.2, 7);
        rows.extend([20.0, 20.0, 20.0]);
        let p = SoaPoints::from_rows_f64(&rows, 3);
        let mut c = vec![0.0, 0.0, 0.0, 5.0, 5.0, 5.0, -100.0, -100.0, -100.0];
        let r = lloyd(&p, &mut c, 20, 0.0);
        assert!(r.reseeded >= 1);
        assert!(r.counts.iter().all(|&n| n > 0), "{:?}", r.counts);
        // the outlier got its own centre
        assert!(c.chunks_exact(3).any(|x| (x[0] - 20.0).abs() < 1e-3));
    }

    #[test]
    fn duplicate_points_do_not_panic() {
        let rows = vec![1.0f32; 3 * 50];
        let p = SoaPoints::from_rows(&rows, 3);
        let mut c = kmeans_plus_plus(&p, 4, &mut stream(1, "init", 0));
        let r = lloyd(&p, &mut c, 10, 0.0);
        assert_eq!(r.final_inertia, 0.0);
        assert!(r.converged);
    }
}
