//! Principal component analysis by the covariance route, with faer.
//!
//! One parallel pass over fixed chunks of rows forms, per chunk, the sum of
//! the rows and their Gram matrix `XᵀX` (a faer matrix product), both shifted
//! by a provisional mean (that of the first rows) so that the `f64`
//! accumulation does not cancel when features have large offsets. The chunk
//! results are added in chunk order (deterministic for any thread count), the
//! covariance `(G − n δδᵀ) / (n − 1)` is formed, and faer's self-adjoint
//! eigen-solver (sequential) gives its eigenvectors. The components are the
//! eigenvectors of the `dims` largest eigenvalues, each signed so that its
//! largest-magnitude entry is positive.
//!
//! This is what scikit-learn's `PCA(svd_solver="covariance_eigh")` computes.
//! linfa-reduction's PCA is not used: its LOBPCG solver panicked ("NaN values
//! in array") on 10⁴–10⁵ rows of correlated 30-D data (issue 3).

use super::error::DensityError;
use super::kmeans::SoaPoints;
use alfd_framework::density::Samples;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{ComputeEigenvectors, self_adjoint_evd, self_adjoint_evd_scratch};
use faer::{Accum, Mat, MatMut, MatRef, Par};
use rayon::prelude::*;

/// Rows per parallel work item of the covariance and projection passes.
const ROWS: usize = 2048;

/// A fitted PCA: mean, orthonormal components, explained variances.
#[derive(Debug, Clone, PartialEq)]
pub struct Pca {
    dim: usize,
    dims: usize,
    whiten: bool,
    n_samples: usize,
    mean: Vec<f64>,
    mean32: Vec<f32>,
    components: Vec<f64>,
    explained_variance: Vec<f64>,
    total_variance: f64,
    /// `dim × dims`: entry `(j, c)` is component `c`'s weight of input `j`,
    /// divided by `sqrt(λ_c)` when whitening.
    proj_t: Vec<f32>,
}

impl Pca {
    /// Fits the PCA of `samples` to `dims` components; `whiten` scales each
    /// projected coordinate to unit variance.
    ///
    /// Any number of rows ≥ 1 works (one row gives a zero covariance).
    /// Errors: [`DensityError::TooManyDims`] if `dims` is 0, exceeds the
    /// vector length, or there is no row (reported with `input_dim` 0);
    /// [`DensityError::Eigen`] if the eigen-solver fails. Non-finite values
    /// must be rejected before (the models' `fit` does).
    pub fn fit(samples: Samples<'_>, dims: usize, whiten: bool) -> Result<Self, DensityError> {
        let d = samples.dim;
        let n = samples.len();
        if dims == 0 || dims > d || n == 0 {
            return Err(DensityError::TooManyDims { dims, input_dim: if n == 0 { 0 } else { d } });
        }
        // Provisional mean of the first rows: the shift that keeps the sums small.
        let head = n.min(1024);
        let mut shift = vec![0.0f64; d];
        for row in samples.data[..head * d].chunks_exact(d) {
            for (s, &v) in shift.iter_mut().zip(row) {
                *s += f64::from(v);
            }
        }
        shift.iter_mut().for_each(|s| *s /= head as f64);

        let parts: Vec<(Vec<f64>, Vec<f64>)> = samples
            .data
            .par_chunks(ROWS * d)
            .map_init(
                || vec![0.0f64; ROWS * d],
                |buf, rows| {
                    let r = rows.len() / d;
                    let buf = &mut buf[..r * d];
                    let mut sum = vec![0.0f64; d];
                    // Row-major r × d is column-major d × r: A = Xᵀ, and G = A Aᵀ
                    // needs no transposed copy.
                    for (dst, row) in buf.chunks_exact_mut(d).zip(rows.chunks_exact(d)) {
                        for ((o, &v), s) in dst.iter_mut().zip(row).zip(&shift) {
                            *o = f64::from(v) - s;
                        }
                    }
                    for row in buf.chunks_exact(d) {
                        sum.iter_mut().zip(row).for_each(|(s, &v)| *s += v);
                    }
                    let mut g = vec![0.0f64; d * d];
                    let a = MatRef::from_column_major_slice(&buf[..], d, r);
                    faer::linalg::matmul::matmul(
                        MatMut::from_column_major_slice_mut(&mut g, d, d),
                        Accum::Replace,
                        a,
                        a.transpose(),
                        1.0,
                        Par::Seq,
                    );
                    (sum, g)
                },
            )
            .collect();
        let mut sum = vec![0.0f64; d];
        let mut gram = vec![0.0f64; d * d];
        for (s, g) in &parts {
            sum.iter_mut().zip(s).for_each(|(a, b)| *a += b);
            gram.iter_mut().zip(g).for_each(|(a, b)| *a += b);
        }
        let nf = n as f64;
        let delta: Vec<f64> = sum.iter().map(|s| s / nf).collect();
        let mean: Vec<f64> = shift.iter().zip(&delta).map(|(s, dl)| s + dl).collect();
        let denom = if n > 1 { nf - 1.0 } else { 1.0 };
        let mut cov = vec![0.0f64; d * d];
        for j in 0..d {
            for i in j..d {
                // lower triangle (i >= j) of the column-major matrix, mirrored
                let v = (gram[j * d + i] - nf * delta[i] * delta[j]) / denom;
                cov[j * d + i] = v;
                cov[i * d + j] = v;
            }
        }
        let total_variance: f64 = (0..d).map(|i| cov[i * d + i].max(0.0)).sum();

        let a = MatRef::from_column_major_slice(&cov[..], d, d);
        let mut u = Mat::<f64>::zeros(d, d);
        let mut s = faer::diag::Diag::<f64>::zeros(d);
        let mut mem =
            MemBuffer::new(self_adjoint_evd_scratch::<f64>(d, ComputeEigenvectors::Yes, Par::Seq, Default::default()));
        self_adjoint_evd(a, s.as_mut(), Some(u.as_mut()), Par::Seq, MemStack::new(&mut mem), Default::default())
            .map_err(|_| DensityError::Eigen { dim: d })?;
        let eig: Vec<f64> = s.column_vector().iter().copied().collect();
        if eig.iter().any(|v| !v.is_finite()) {
            return Err(DensityError::Eigen { dim: d });
        }

        let mut components = Vec::with_capacity(dims * d);
        let mut explained_variance = Vec::with_capacity(dims);
        for c in 0..dims {
            let idx = d - 1 - c; // eigenvalues come in ascending order
            explained_variance.push(eig[idx].max(0.0));
            let mut v: Vec<f64> = (0..d).map(|r| u[(r, idx)]).collect();
            let (mut big, mut at) = (0.0f64, 0);
            for (r, x) in v.iter().enumerate() {
                if x.abs() > big {
                    big = x.abs();
                    at = r;
                }
            }
            if v[at] < 0.0 {
                v.iter_mut().for_each(|x| *x = -*x);
            }
            components.extend(v);
        }
        let floor = explained_variance[0] * 1e-12;
        let scales: Vec<f64> = explained_variance
            .iter()
            .map(|&l| if whiten && explained_variance[0] > 0.0 { 1.0 / l.max(floor).sqrt() } else { 1.0 })
            .collect();
        let mut proj_t = vec![0.0f32; d * dims];
        for c in 0..dims {
            for j in 0..d {
                proj_t[j * dims + c] = (components[c * d + j] * scales[c]) as f32;
            }
        }
        Ok(Self {
            dim: d,
            dims,
            whiten,
            n_samples: n,
            mean32: mean.iter().map(|&m| m as f32).collect(),
            mean,
            components,
            explained_variance,
            total_variance,
            proj_t,
        })
    }

    /// Length of the input vectors.
    pub fn dim(&self) -> usize {
        self.dim
    }
    /// Number of components (the reduced dimension).
    pub fn dims(&self) -> usize {
        self.dims
    }
    /// True if projections are scaled to unit variance per component.
    pub fn whiten(&self) -> bool {
        self.whiten
    }
    /// Rows the PCA was fitted on.
    pub fn n_samples(&self) -> usize {
        self.n_samples
    }
    /// Mean of the fit vectors (length [`dim`](Self::dim)).
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }
    /// The components, `dims × dim` row-major: unit vectors, mutually orthogonal,
    /// in decreasing order of explained variance.
    pub fn components(&self) -> &[f64] {
        &self.components
    }
    /// Component `c` (a unit vector of length [`dim`](Self::dim)).
    pub fn component(&self, c: usize) -> &[f64] {
        &self.components[c * self.dim..(c + 1) * self.dim]
    }
    /// Variance of the fit data along each component (the covariance
    /// eigenvalues, `n − 1` denominator), decreasing.
    pub fn explained_variance(&self) -> &[f64] {
        &self.explained_variance
    }
    /// Share of the total variance along each component, in [0, 1].
    pub fn explained_variance_ratio(&self) -> Vec<f64> {
        let t = self.total_variance;
        self.explained_variance.iter().map(|v| if t > 0.0 { v / t } else { 0.0 }).collect()
    }
    /// Total variance of the fit data (trace of the covariance).
    pub fn total_variance(&self) -> f64 {
        self.total_variance
    }

    /// Projects `x` into `out`: `out[c] = Σ_j (x_j − mean_j) w_cj` in `f32`
    /// (with `w` scaled by `1/sqrt(λ_c)` when whitening).
    ///
    /// # Panics
    /// If `x.len() != dim()` or `out.len() != dims()`.
    pub fn project_into(&self, x: &[f32], out: &mut [f32]) {
        assert!(x.len() == self.dim && out.len() == self.dims, "Pca::project_into: wrong vector length");
        // Fixed small dimensions keep the accumulators in registers; the
        // arithmetic (and so the result) is the same as the general loop.
        match self.dims {
            1 => return self.project_fixed::<1>(x, out),
            2 => return self.project_fixed::<2>(x, out),
            3 => return self.project_fixed::<3>(x, out),
            4 => return self.project_fixed::<4>(x, out),
            _ => {}
        }
        out.fill(0.0);
        for ((&v, &m), w) in x.iter().zip(&self.mean32).zip(self.proj_t.chunks_exact(self.dims)) {
            let c = v - m;
            for (o, &wc) in out.iter_mut().zip(w) {
                *o += c * wc;
            }
        }
    }

    fn project_fixed<const D: usize>(&self, x: &[f32], out: &mut [f32]) {
        let mut acc = [0.0f32; D];
        for ((&v, &m), w) in x.iter().zip(&self.mean32).zip(self.proj_t.chunks_exact(D)) {
            let c = v - m;
            for (o, &wc) in acc.iter_mut().zip(w) {
                *o += c * wc;
            }
        }
        out.copy_from_slice(&acc);
    }

    /// The projection of `x` (see [`project_into`](Self::project_into)).
    ///
    /// # Panics
    /// If `x.len() != dim()`.
    pub fn project(&self, x: &[f32]) -> Vec<f32> {
        let mut out = vec![0.0; self.dims];
        self.project_into(x, &mut out);
        out
    }

    /// Projections of all `samples`, row-major `len × dims`, in parallel.
    ///
    /// # Panics
    /// If `samples.dim != dim()`.
    pub fn project_rows(&self, samples: Samples<'_>) -> Vec<f32> {
        assert_eq!(samples.dim, self.dim, "Pca::project_rows: wrong vector length");
        let mut out = vec![0.0f32; samples.len() * self.dims];
        out.par_chunks_mut(ROWS * self.dims).zip(samples.data.par_chunks(ROWS * self.dim)).for_each(|(o, rows)| {
            for (oi, x) in o.chunks_exact_mut(self.dims).zip(rows.chunks_exact(self.dim)) {
                self.project_into(x, oi);
            }
        });
        out
    }

    /// Projections of all `samples` as [`SoaPoints`] (the K-means layout).
    ///
    /// # Panics
    /// If `samples.dim != dim()`.
    pub fn project_soa(&self, samples: Samples<'_>) -> SoaPoints {
        SoaPoints::from_rows(&self.project_rows(samples), self.dims)
    }
}

#[cfg(test)]
#[expect(
    clippy::needless_range_loop,
    reason = "index loops mirror the textbook formulas of the reference implementations"
)]
mod tests {
    use super::*;
    use alfd_framework::rng::stream;
    use rand::Rng;
    use rand_distr::{Distribution, StandardNormal};

    fn sample_normal(rng: &mut alfd_framework::rng::StreamRng) -> f64 {
        StandardNormal.sample(rng)
    }

    /// `n` rows of `d` values: `z W + noise` with `z` of rank `rank` (scaled
    /// per factor so the eigenvalues are well separated), plus an offset.
    fn low_rank(n: usize, d: usize, rank: usize, noise: f64, seed: u64) -> Vec<f32> {
        let mut rng = stream(seed, "pca-data", 0);
        let w: Vec<f64> = (0..rank * d).map(|_| StandardNormal.sample(&mut rng)).collect();
        let offset: Vec<f64> = (0..d).map(|_| rng.gen_range(-50.0..50.0)).collect();
        let mut out = Vec::with_capacity(n * d);
        for _ in 0..n {
            let z: Vec<f64> = (0..rank).map(|r| sample_normal(&mut rng) * (3.0 / (r as f64 + 1.0))).collect();
            for j in 0..d {
                let mut v = offset[j];
                for r in 0..rank {
                    v += z[r] * w[r * d + j];
                }
                let e: f64 = StandardNormal.sample(&mut rng);
                out.push((v + noise * e) as f32);
            }
        }
        out
    }

    /// Two-pass covariance in f64.
    fn naive_cov(x: &[f32], d: usize) -> Vec<f64> {
        let n = x.len() / d;
        let mut m = vec![0.0; d];
        for r in x.chunks_exact(d) {
            for j in 0..d {
                m[j] += f64::from(r[j]) / n as f64;
            }
        }
        let mut c = vec![0.0; d * d];
        for r in x.chunks_exact(d) {
            for i in 0..d {
                for j in 0..d {
                    c[i * d + j] += (f64::from(r[i]) - m[i]) * (f64::from(r[j]) - m[j]) / (n as f64 - 1.0);
                }
            }
        }
        c
    }

    /// Cyclic Jacobi eigen-decomposition of a symmetric matrix: (values, vectors as rows), descending.
    fn jacobi(mut a: Vec<f64>, d: usize) -> (Vec<f64>, Vec<Vec<f64>>) {
        let mut v = vec![0.0; d * d];
        for i in 0..d {
            v[i * d + i] = 1.0;
        }
        for _sweep in 0..100 {
            let off: f64 = (0..d)
                .flat_map(|i| (0..d).map(move |j| (i, j)))
                .filter(|(i, j)| i != j)
                .map(|(i, j)| a[i * d + j].powi(2))
                .sum();
            if off < 1e-22 {
                break;
            }
            for p in 0..d {
                for q in p + 1..d {
                    let apq = a[p * d + q];
                    if apq.abs() < 1e-300 {
                        continue;
                    }
                    let theta = (a[q * d + q] - a[p * d + p]) / (2.0 * apq);
                    let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                    let t = if theta == 0.0 { 1.0 } else { t };
                    let c = 1.0 / (t * t + 1.0).sqrt();
                    let s = t * c;
                    for k in 0..d {
                        let akp = a[k * d + p];
                        let akq = a[k * d + q];
                        a[k * d + p] = c * akp - s * akq;
                        a[k * d + q] = s * akp + c * akq;
                    }
                    for k in 0..d {
                        let apk = a[p * d + k];
                        let aqk = a[q * d + k];
                        a[p * d + k] = c * apk - s * aqk;
                        a[q * d + k] = s * apk + c * aqk;
                    }
                    for k in 0..d {
                        let vkp = v[k * d + p];
                        let vkq = v[k * d + q];
                        v[k * d + p] = c * vkp - s * vkq;
                        v[k * d + q] = s * vkp + c * vkq;
                    }
                }
            }
        }
        let mut idx: Vec<usize> = (0..d).collect();
        idx.sort_by(|&i, &j| a[j * d + j].total_cmp(&a[i * d + i]));
        let vals = idx.iter().map(|&i| a[i * d + i]).collect();
        let vecs = idx.iter().map(|&i| (0..d).map(|k| v[k * d + i]).collect()).collect();
        (vals, vecs)
    }

    #[test]
    fn components_match_an_independent_jacobi_decomposition() {
        let d = 8;
        let x = low_rank(5000, d, 4, 0.3, 1);
        let pca = Pca::fit(Samples::new(&x, d), 3, false).unwrap();
        let (vals, vecs) = jacobi(naive_cov(&x, d), d);
        for c in 0..3 {
            let dot: f64 = pca.component(c).iter().zip(&vecs[c]).map(|(a, b)| a * b).sum();
            assert!((dot.abs() - 1.0).abs() < 1e-6, "component {c}: |dot| = {}", dot.abs());
            let ev = pca.explained_variance()[c];
            assert!((ev - vals[c]).abs() < 1e-6 * vals[0], "eigenvalue {c}: {ev} vs {}", vals[c]);
        }
        let trace: f64 = vals.iter().sum();
        assert!((pca.total_variance() - trace).abs() < 1e-6 * trace);
        // orthonormal
        for a in 0..3 {
            for b in 0..3 {
                let dot: f64 = pca.component(a).iter().zip(pca.component(b)).map(|(x, y)| x * y).sum();
                assert!((dot - if a == b { 1.0 } else { 0.0 }).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn projected_variance_equals_the_top_eigenvalues() {
        let d = 10;
        let x = low_rank(8000, d, 5, 0.5, 2);
        for whiten in [false, true] {
            let pca = Pca::fit(Samples::new(&x, d), 4, whiten).unwrap();
            let y = pca.project_rows(Samples::new(&x, d));
            let n = y.len() / 4;
            for c in 0..4 {
                let m: f64 = y.chunks_exact(4).map(|r| f64::from(r[c])).sum::<f64>() / n as f64;
                let var: f64 = y.chunks_exact(4).map(|r| (f64::from(r[c]) - m).powi(2)).sum::<f64>() / (n as f64 - 1.0);
                let want = if whiten { 1.0 } else { pca.explained_variance()[c] };
                assert!(m.abs() < 1e-3 * want.sqrt(), "mean {m}");
                assert!((var - want).abs() < 1e-4 * want, "component {c}: var {var} want {want}");
            }
        }
    }

    #[test]
    fn known_rank_data_has_zero_residual() {
        let d = 6;
        let x = low_rank(3000, d, 2, 0.0, 3);
        let pca = Pca::fit(Samples::new(&x, d), 3, false).unwrap();
        let ev = pca.explained_variance();
        assert!(ev[2] < 1e-6 * ev[0], "third eigenvalue of rank-2 data: {ev:?}");
        // reconstruct from 2 components: residual ~ 0 (relative to the offsets of ~50)
        let mut worst = 0.0f64;
        for row in x.chunks_exact(d) {
            let y = pca.project(row);
            for j in 0..d {
                let rec = pca.mean()[j] + (0..2).map(|c| f64::from(y[c]) * pca.component(c)[j]).sum::<f64>();
                worst = worst.max((rec - f64::from(row[j])).abs());
            }
        }
        assert!(worst < 1e-3, "worst residual {worst}");
        let ratio = pca.explained_variance_ratio();
        assert!((ratio[0] + ratio[1] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn deterministic_and_thread_independent() {
        let d = 12;
        let x = low_rank(20_000, d, 3, 0.2, 4);
        let fit = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| Pca::fit(Samples::new(&x, d), 3, true).unwrap())
        };
        assert_eq!(fit(1), fit(2));
    }

    #[test]
    fn rejects_too_many_dims() {
        let x = vec![1.0f32; 20];
        assert_eq!(Pca::fit(Samples::new(&x, 4), 5, false), Err(DensityError::TooManyDims { dims: 5, input_dim: 4 }));
    }

    #[test]
    fn single_row_and_constant_data_do_not_fail() {
        let x = vec![2.0f32; 4];
        let p = Pca::fit(Samples::new(&x, 4), 2, true).unwrap();
        assert_eq!(p.explained_variance(), &[0.0, 0.0]);
        assert_eq!(p.project(&x), vec![0.0, 0.0]);
    }
}
