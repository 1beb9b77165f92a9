//! Multivariate dynamic time warping (DTW) with squared-Euclidean local cost.
//!
//! Sequences are row-major `&[f64]` slices of `len × dims` values (one sample
//! per row, any `dims ≥ 1`), the layout of [`Trajectory::data`]. The DTW
//! *cost* is the smallest sum, over a monotone, continuous warping path from
//! `(0, 0)` to `(n−1, m−1)`, of the squared Euclidean distances between the
//! paired samples:
//!
//! `D[i][j] = |a_i − b_j|² + min(D[i−1][j−1], D[i−1][j], D[i][j−1])`, cost = `D[n−1][m−1]`.
//!
//! It is the *square* of the "DTW distance" dtaidistance and tslearn return
//! (they take the square root at the end); DBA minimises sums of it.
//!
//! * [`dtw_cost`] / [`dtw_path`] — one-off calls (they allocate a workspace);
//! * [`DtwWorkspace`] — the same, reusing its buffers across calls (DBA and
//!   any loop over many pairs);
//! * [`align_trajectories`] and [`aligned_rmse`] — for [`Trajectory`] values,
//!   e.g. DTW-aligned RMSE of a learned motion against the ideal one;
//! * [`Band`] — the optional Sakoe–Chiba constraint.
//!
//! ```
//! use alfd_learners::dtw::{dtw_cost, dtw_path, Band};
//! // two 2-D sequences: b is a with its second sample held twice
//! let a = [0.0, 0.0, 1.0, 1.0, 2.0, 0.0];
//! let b = [0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 2.0, 0.0];
//! assert_eq!(dtw_cost(&a, &b, 2, Band::Full).unwrap(), 0.0);
//! let al = dtw_path(&a, &b, 2, Band::Full).unwrap();
//! assert_eq!(al.path, vec![(0, 0), (1, 1), (1, 2), (2, 3)]);
//! ```
//!
//! Speed: the unbanded kernel sweeps 8 (cost) or 16 (path) rows at once as
//! a wavefront (see `kernel.rs`) with AVX-512 / AVX2 chosen at run time; the
//! cost-only call keeps two rolling rows, the path call one direction byte
//! per cell. `docs/perf/dtw.md` has the measurements against
//! dtaidistance, tslearn and a strip-mined C reference. Local costs are
//! computed as `Σ (a − b)²` directly rather than from precomputed norms
//! (`|a|² + |b|² − 2a·b`): the norm trick saves one subtraction per
//! dimension but cancels catastrophically for nearly equal samples — the
//! common case in DTW — can go negative, and breaks `DTW(x, x) = 0`.

mod band;
mod kernel;

use alfd_skill::Trajectory;
use band::BandBuffers;
pub use kernel::Isa;
use kernel::{COST_LANES, MAX_LANES, PATH_LANES};

pub(crate) const INF: f64 = f64::INFINITY;

/// Sakoe–Chiba band: how far the warping path may stray from the diagonal.
///
/// The band follows the straight line from `(0, 0)` to `(n−1, m−1)`, so it
/// works for sequences of different lengths: cell `(i, j)` is inside when
/// `|i·(m−1) − j·(n−1)| ≤ W`, with `W = r·min(n−1, m−1)` for a radius of `r`
/// samples (of the longer sequence). For unequal lengths `W` is never below
/// `max(n−1, m−1)`, about the slope of that line, so the corner stays
/// reachable (a radius of 1 between lengths 1000 and 4000 is widened to ±4
/// columns). It is symmetric: `DTW(a, b) = DTW(b, a)` for every band.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Band {
    /// No constraint.
    #[default]
    Full,
    /// Radius in samples of the longer sequence: for equal lengths, the
    /// classic `|i − j| ≤ r`.
    Samples(usize),
    /// Radius as a fraction of the longer sequence's length (`≥ 0`; `≥ 1`
    /// is no constraint).
    Fraction(f64),
}

impl Band {
    /// The band a config value describes: `0` = none, a value in `(0, 1)` is
    /// a fraction of the longer length, a value `≥ 1` a radius in samples
    /// (rounded to the nearest integer).
    ///
    /// # Errors
    /// [`DtwError::BadBand`] for a negative or non-finite value.
    pub fn from_param(value: f64) -> Result<Band, DtwError> {
        if !(value >= 0.0 && value.is_finite()) {
            return Err(DtwError::BadBand { value });
        }
        Ok(if value == 0.0 {
            Band::Full
        } else if value < 1.0 {
            Band::Fraction(value)
        } else {
            Band::Samples(value.round() as usize)
        })
    }

    /// The integer band width `W` (cells with `|i(m−1) − j(n−1)| ≤ W`) for
    /// an `n × m` problem, or `None` when the band covers every cell.
    fn width(self, n: usize, m: usize) -> Result<Option<u64>, DtwError> {
        if n < 2 || m < 2 {
            return Ok(None);
        }
        let (n1, m1) = ((n - 1) as u64, (m - 1) as u64);
        let all = n1.saturating_mul(m1);
        let w = match self {
            Band::Full => return Ok(None),
            Band::Samples(r) => (r as u64).saturating_mul(n1.min(m1)),
            Band::Fraction(f) => {
                if !(f >= 0.0 && f.is_finite()) {
                    return Err(DtwError::BadBand { value: f });
                }
                if f >= 1.0 { all } else { (f * all as f64).floor() as u64 }
            }
        };
        // Equal lengths: every width connects (the diagonal is in every
        // band). Otherwise the band must be at least as wide as the slope.
        let w = if n == m { w } else { w.max(n1.max(m1)) };
        Ok(if w >= all { None } else { Some(w) })
    }
}

/// Why a DTW call was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DtwError {
    /// `dims` was 0.
    #[error("dimension must be at least 1")]
    ZeroDims,
    /// A sequence without samples.
    #[error("sequence {which} has no samples")]
    Empty {
        /// `"a"` or `"b"` (first or second argument).
        which: &'static str,
    },
    /// A sequence whose length is not a multiple of `dims`.
    #[error("sequence {which} has {len} values, not a multiple of the dimension {dims}")]
    Ragged {
        /// `"a"` or `"b"`.
        which: &'static str,
        /// Number of values.
        len: usize,
        /// The dimension.
        dims: usize,
    },
    /// A NaN or infinite value.
    #[error("sequence {which} has a non-finite value at sample {sample}, dimension {dim}")]
    NonFinite {
        /// `"a"` or `"b"`.
        which: &'static str,
        /// 0-based sample.
        sample: usize,
        /// 0-based dimension.
        dim: usize,
    },
    /// Trajectories of different dimensions.
    #[error("trajectories have {a} and {b} dimensions")]
    DimsMismatch {
        /// Dimensions of the first.
        a: usize,
        /// Dimensions of the second.
        b: usize,
    },
    /// A band fraction that is negative or not finite.
    #[error("band must be a finite number >= 0, got {value}")]
    BadBand {
        /// The value.
        value: f64,
    },
}

/// Checks one sequence; returns its number of samples.
pub(crate) fn check(which: &'static str, x: &[f64], dims: usize) -> Result<usize, DtwError> {
    if x.is_empty() {
        return Err(DtwError::Empty { which });
    }
    if !x.len().is_multiple_of(dims) {
        return Err(DtwError::Ragged { which, len: x.len(), dims });
    }
    if let Some(p) = x.iter().position(|v| !v.is_finite()) {
        return Err(DtwError::NonFinite { which, sample: p / dims, dim: p % dims });
    }
    Ok(x.len() / dims)
}

/// An optimal alignment: its cost and its warping path.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Alignment {
    /// Accumulated squared-Euclidean cost along the path (the DTW cost).
    pub cost: f64,
    /// Index pairs `(i in a, j in b)` from `(0, 0)` to `(n−1, m−1)`; each step
    /// advances `i`, `j` or both by one.
    pub path: Vec<(usize, usize)>,
}

/// Reusable DTW buffers: after the first call of a given size, further calls
/// of that size or smaller do not allocate.
///
/// Not `Sync`-shared: give each thread its own (they are cheap when empty).
#[derive(Debug, Clone)]
pub struct DtwWorkspace {
    isa: Isa,
    bt: Vec<f64>,
    rows: Vec<f64>,
    lanes: Vec<f64>,
    dirs: Vec<u8>,
    band: BandBuffers,
}

impl Default for DtwWorkspace {
    fn default() -> Self {
        Self::new()
    }
}

impl DtwWorkspace {
    /// An empty workspace using the widest vector instructions this CPU has.
    pub fn new() -> Self {
        Self::with_isa(Isa::detect())
    }

    /// An empty workspace using `isa` (or the widest narrower one the CPU
    /// has). Results are bit-identical whatever the instruction set; this
    /// exists for benchmarks and tests.
    pub fn with_isa(isa: Isa) -> Self {
        Self {
            isa,
            bt: Vec::new(),
            rows: Vec::new(),
            lanes: Vec::new(),
            dirs: Vec::new(),
            band: BandBuffers::default(),
        }
    }

    /// DTW cost of `a` against `b` (both row-major, `dims` values per sample).
    ///
    /// # Errors
    /// [`DtwError`] for `dims = 0`, an empty or ragged sequence, a non-finite
    /// value, or a bad band fraction. The cost can be `+∞` only if squared
    /// differences overflow (values beyond ~1e150).
    pub fn cost(&mut self, a: &[f64], b: &[f64], dims: usize, band: Band) -> Result<f64, DtwError> {
        let (n, m) = self.prepare(a, b, dims)?;
        match band.width(n, m)? {
            Some(w) => Ok(self.band.run::<false>(a, n, b, m, dims, w)),
            None => {
                // The shorter sequence forms the strips (fewer wasted fill steps).
                let (a, n, b, m) = if n <= m { (a, n, b, m) } else { (b, m, a, n) };
                Ok(self.full::<COST_LANES, false>(a, n, b, m, dims))
            }
        }
    }

    /// DTW cost and optimal warping path of `a` against `b`; the path
    /// replaces the contents of `path` (whose allocation is reused). On ties
    /// the diagonal move is preferred, then the move along `a`.
    ///
    /// # Errors
    /// As [`DtwWorkspace::cost`].
    pub fn align(
        &mut self,
        a: &[f64],
        b: &[f64],
        dims: usize,
        band: Band,
        path: &mut Vec<(usize, usize)>,
    ) -> Result<f64, DtwError> {
        let (n, m) = self.prepare(a, b, dims)?;
        path.clear();
        match band.width(n, m)? {
            Some(w) => {
                let cost = self.band.run::<true>(a, n, b, m, dims, w);
                self.band.backtrack(n, m, path);
                Ok(cost)
            }
            None => {
                let swap = n > m;
                let (a, n, b, m) = if swap { (b, m, a, n) } else { (a, n, b, m) };
                let need = kernel::dir_bytes::<PATH_LANES>(n, m);
                if self.dirs.len() < need {
                    self.dirs.resize(need, 0);
                }
                let cost = self.full::<PATH_LANES, true>(a, n, b, m, dims);
                kernel::backtrack::<PATH_LANES>(&self.dirs, n, m, swap, path);
                Ok(cost)
            }
        }
    }

    fn prepare(&mut self, a: &[f64], b: &[f64], dims: usize) -> Result<(usize, usize), DtwError> {
        if dims == 0 {
            return Err(DtwError::ZeroDims);
        }
        Ok((check("a", a, dims)?, check("b", b, dims)?))
    }

    fn full<const L: usize, const PATH: bool>(&mut self, a: &[f64], n: usize, b: &[f64], m: usize, dims: usize) -> f64 {
        kernel::fill_soa::<L>(b, m, dims, &mut self.bt);
        let width = 2 * kernel::row_len::<L>(m);
        if self.rows.len() < width {
            self.rows.resize(width, INF);
        }
        if self.lanes.len() < dims * MAX_LANES {
            self.lanes.resize(dims * MAX_LANES, 0.0);
        }
        let dirs: &mut [u8] = if PATH { &mut self.dirs[..kernel::dir_bytes::<L>(n, m)] } else { &mut [] };
        kernel::run::<L, PATH>(
            self.isa,
            kernel::Full {
                a,
                n,
                dims,
                bt: &self.bt,
                m,
                rows: &mut self.rows[..width],
                lanes: &mut self.lanes[..dims * L],
                dirs,
            },
        )
    }
}

/// DTW cost of `a` against `b` (row-major, `dims` values per sample); see
/// [`DtwWorkspace::cost`]. Allocates; use a [`DtwWorkspace`] in loops.
///
/// # Errors
/// As [`DtwWorkspace::cost`].
pub fn dtw_cost(a: &[f64], b: &[f64], dims: usize, band: Band) -> Result<f64, DtwError> {
    DtwWorkspace::new().cost(a, b, dims, band)
}

/// DTW cost and optimal warping path; see [`DtwWorkspace::align`].
///
/// # Errors
/// As [`DtwWorkspace::cost`].
pub fn dtw_path(a: &[f64], b: &[f64], dims: usize, band: Band) -> Result<Alignment, DtwError> {
    let mut path = Vec::new();
    let cost = DtwWorkspace::new().align(a, b, dims, band, &mut path)?;
    Ok(Alignment { cost, path })
}

/// Optimal alignment of two trajectories of the same dimension (times are
/// ignored: DTW pairs samples, whatever their timestamps).
///
/// # Errors
/// [`DtwError::DimsMismatch`] for different dimensions, [`DtwError::ZeroDims`]
/// for trajectories without dimension names, and as [`DtwWorkspace::cost`].
pub fn align_trajectories(a: &Trajectory, b: &Trajectory, band: Band) -> Result<Alignment, DtwError> {
    if a.dims() != b.dims() {
        return Err(DtwError::DimsMismatch { a: a.dims(), b: b.dims() });
    }
    dtw_path(&a.data, &b.data, a.dims(), band)
}

/// DTW-aligned root-mean-square error between two trajectories:
/// `sqrt(cost / (path length × dims))`, i.e. the RMS per-dimension
/// difference over the pairs of the optimal alignment (in the trajectories'
/// units, e.g. rad). Unlike a time-normalised RMSE it does not charge for
/// differences of timing, only of shape.
///
/// ```
/// use alfd_skill::Trajectory;
/// use alfd_learners::dtw::{aligned_rmse, Band};
/// let t = |data: Vec<f64>| Trajectory {
///     names: vec!["x".into()],
///     t: (0..data.len()).map(|i| i as f64 * 0.01).collect(),
///     data,
/// };
/// let a = t(vec![0.0, 1.0, 2.0]);
/// let b = t(vec![0.0, 0.0, 1.0, 2.0]); // same shape, held start
/// assert_eq!(aligned_rmse(&a, &b, Band::Full).unwrap(), 0.0);
/// ```
///
/// # Errors
/// As [`align_trajectories`].
pub fn aligned_rmse(a: &Trajectory, b: &Trajectory, band: Band) -> Result<f64, DtwError> {
    let al = align_trajectories(a, b, band)?;
    Ok((al.cost / (al.path.len() * a.dims()) as f64).sqrt())
}

#[cfg(test)]
mod tests;
