//! What every model here does before fitting: the data-dependent checks,
//! the seeded fit subsample, the PCA and the projection of the fit vectors.

use super::error::DensityError;
use super::kmeans::SoaPoints;
use super::pca::Pca;
use alfd_framework::density::Samples;
use alfd_framework::error::ParamError;
use alfd_framework::params::{Params, check};
use alfd_framework::rng::StreamRng;
use rayon::prelude::*;
use std::borrow::Cow;
use std::collections::HashSet;

alfd_framework::params! {
    /// The preparation every density model here runs before it fits: a
    /// seeded fit subsample and a PCA (keys at the top of the model's table).
    #[derive(Debug, Clone, PartialEq)]
    pub struct PcaPrepParams {
        /// PCA target dimension (the paper: 3), at least 1 and at most the feature dimension
        #[max = 1_000]
        pub dims: usize = 3,
        /// scale each PCA coordinate to unit variance before fitting
        pub whiten: bool = false,
        /// fit on a seeded uniform subsample of this many vectors when there
        /// are more (0 = fit on all; else at least the model's cluster count);
        /// scoring always covers every vector
        #[max = 10_000_000]
        pub fit_sample: usize = 200_000,
    }
}

impl Params for PcaPrepParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::at_least("dims", self.dims, 1)
    }
}

impl PcaPrepParams {
    /// Checks `fit_sample` against the model's cluster count (`field`).
    pub fn validate_for(&self, field: &str, clusters: usize) -> Result<(), ParamError> {
        self.check()?;
        if self.fit_sample != 0 && self.fit_sample < clusters {
            return Err(ParamError::new(
                "fit_sample",
                self.fit_sample,
                format!("0 (all) or at least {field} ({clusters})"),
            ));
        }
        Ok(())
    }
}

/// Rows per parallel work item of the checks and of scoring.
pub(crate) const ROWS: usize = 4096;

/// The first non-finite value, in row order.
pub(crate) fn check_finite(samples: Samples<'_>) -> Result<(), DensityError> {
    let d = samples.dim;
    let bad = samples.data.par_chunks(ROWS * d).enumerate().find_map_first(|(c, rows)| {
        rows.iter().position(|v| !v.is_finite()).map(|p| {
            let at = c * ROWS * d + p;
            DensityError::NonFinite { row: at / d, column: at % d, value: samples.data[at] }
        })
    });
    bad.map_or(Ok(()), Err)
}

/// Distinct vectors among `samples`, counted up to `cap` (stops there).
/// `-0.0` and `0.0` count as equal.
pub(crate) fn count_distinct(samples: Samples<'_>, cap: usize) -> usize {
    let mut seen: HashSet<Vec<u32>> = HashSet::new();
    for i in 0..samples.len() {
        if seen.len() >= cap {
            break;
        }
        seen.insert(samples.row(i).iter().map(|&v| if v == 0.0 { 0 } else { v.to_bits() }).collect());
    }
    seen.len()
}

/// The fit rows: all of them, or a seeded uniform subsample (without
/// replacement, kept in their original order) of `fit_sample` rows when there
/// are more (`fit_sample == 0` keeps all).
pub(crate) fn fit_rows<'a>(samples: Samples<'a>, fit_sample: usize, rng: &mut StreamRng) -> Cow<'a, [f32]> {
    let n = samples.len();
    if fit_sample == 0 || n <= fit_sample {
        return Cow::Borrowed(samples.data);
    }
    let mut idx = rand::seq::index::sample(rng, n, fit_sample).into_vec();
    idx.sort_unstable();
    let mut out = Vec::with_capacity(fit_sample * samples.dim);
    for i in idx {
        out.extend_from_slice(samples.row(i));
    }
    Cow::Owned(out)
}

/// The reduced fit data.
pub(crate) struct Reduced {
    /// The fitted PCA.
    pub pca: Pca,
    /// The fit vectors in the reduced space.
    pub points: SoaPoints,
}

/// Checks `samples` (dimension, emptiness, finiteness, at least `clusters`
/// distinct fit vectors), subsamples, fits the PCA and projects the fit rows.
/// `field` names the cluster-count parameter in errors.
pub(crate) fn reduce(
    samples: Samples<'_>,
    prep: &PcaPrepParams,
    field: &'static str,
    clusters: usize,
    rng: &mut StreamRng,
) -> Result<Reduced, DensityError> {
    let dims = prep.dims;
    if dims > samples.dim {
        return Err(DensityError::TooManyDims { dims, input_dim: samples.dim });
    }
    if samples.len() < clusters {
        return Err(DensityError::TooManyClusters { field, clusters, distinct: samples.len() });
    }
    check_finite(samples)?;
    let rows = fit_rows(samples, prep.fit_sample, rng);
    let fit = Samples::new(&rows, samples.dim);
    let distinct = count_distinct(fit, clusters);
    if distinct < clusters {
        return Err(DensityError::TooManyClusters { field, clusters, distinct });
    }
    let pca = Pca::fit(fit, dims, prep.whiten)?;
    let points = pca.project_soa(fit);
    Ok(Reduced { pca, points })
}

/// The checks of a `try_score_many` call.
pub(crate) fn check_score_input(pca: Option<&Pca>, samples: Samples<'_>, out: &[f64]) -> Result<(), DensityError> {
    let pca = pca.ok_or(DensityError::NotFitted)?;
    if samples.dim != pca.dim() {
        return Err(DensityError::WrongDimension { expected: pca.dim(), got: samples.dim });
    }
    if out.len() != samples.len() {
        return Err(DensityError::WrongDimension { expected: samples.len(), got: out.len() });
    }
    check_finite(samples)
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_framework::rng::stream;

    #[test]
    fn finds_the_first_non_finite_value() {
        let mut x = vec![0.5f32; 3 * 10_000];
        x[3 * 9000 + 1] = f32::INFINITY;
        x[3 * 7001 + 2] = f32::NAN;
        match check_finite(Samples::new(&x, 3)) {
            Err(DensityError::NonFinite { row, column, .. }) => assert_eq!((row, column), (7001, 2)),
            other => panic!("{other:?}"),
        }
        assert!(check_finite(Samples::new(&x[..3 * 7000], 3)).is_ok());
    }

    #[test]
    fn counts_distinct_rows_up_to_the_cap() {
        let x = [1.0f32, 2.0, 1.0, 2.0, 0.0, -0.0, -0.0, 0.0, 3.0, 3.0];
        assert_eq!(count_distinct(Samples::new(&x, 2), 10), 3);
        assert_eq!(count_distinct(Samples::new(&x, 2), 2), 2);
    }

    #[test]
    fn subsample_is_seeded_and_without_replacement() {
        let x: Vec<f32> = (0..1000).map(|v| v as f32).collect();
        let s = Samples::new(&x, 1);
        let a = fit_rows(s, 100, &mut stream(1, "sub", 0));
        let b = fit_rows(s, 100, &mut stream(1, "sub", 0));
        let c = fit_rows(s, 100, &mut stream(2, "sub", 0));
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_eq!(a.len(), 100);
        assert!(a.windows(2).all(|w| w[0] < w[1]), "sorted, distinct");
        assert!(matches!(fit_rows(s, 0, &mut stream(1, "sub", 0)), Cow::Borrowed(_)));
        assert!(matches!(fit_rows(s, 5000, &mut stream(1, "sub", 0)), Cow::Borrowed(_)));
    }
}
