//! Density models for novelty: how unlike the data seen so far a feature
//! vector is ([`DensityModel`](alfd_framework::density::DensityModel)).
//!
//! * `pca-kmeans` ([`PcaKMeansDensity`]) — Silver, Bagnell & Stentz, "Active
//!   Learning from Demonstration for Robust Autonomous Navigation", §III:
//!   PCA of the recorded feature vectors to a few dimensions (3), K-means
//!   with many centres (30–50) there, novelty = squared Euclidean distance
//!   to the nearest centre in the reduced space.
//! * `gmm` ([`GmmDensity`]) — a diagonal Gaussian mixture in the same PCA
//!   space, seeded from K-means and refined by EM; novelty = −log-likelihood
//!   (shifted to be ≥ 0). It shows the trait is pluggable and gives softer,
//!   scale-aware novelty (a wide cluster is less novel at the same distance).
//! * `linfa-gmm` ([`LinfaGmmDensity`]) — linfa-clustering's full-covariance
//!   Gaussian mixture in the same PCA space; novelty as `gmm`. With
//!   [`LinfaDensity`], a user's own linfa `Fit`/`PredictInplace` model type is
//!   a density model in one constructor call (see its docs).
//!
//! Both run the same preparation: data checks (dimension, NaN/infinity with
//! the row and column, at least `clusters` distinct vectors), an optional
//! seeded uniform subsample for the fit (`fit_sample`; scoring always covers
//! every vector), a covariance PCA ([`Pca`]) and the projection into a
//! structure-of-arrays layout ([`SoaPoints`]) for the K-means kernels
//! ([`kmeans`]).
//!
//! Our choices beyond the paper:
//! * PCA by covariance + faer's symmetric eigen-solver (not linfa-reduction,
//!   whose LOBPCG solver panicked on correlated 30-D data of 10⁴–10⁵ rows);
//!   component signs fixed (largest entry positive); optional whitening.
//! * Our own k-means++ (incremental `O(n·k)`, linfa's recomputes the distance
//!   to every chosen centre each step, `O(n·k²)`) and our own Lloyd step
//!   (SIMD nearest-centre search in `f32`, sums in `f64`; linfa 0.8.1's was
//!   measured 3.3× slower than scikit-learn). linfa-clustering is the
//!   reference our tests compare against. See `docs/perf/density.md`.
//! * Empty clusters are re-seeded at the farthest point; the tolerance is
//!   relative to the data's variance, as in scikit-learn.
//! * Everything is deterministic per rng and independent of the thread count
//!   (fixed chunks, partial sums added in chunk order).
//!
//! ```
//! use alfd_nav::prelude::*;
//! use alfd_strategies::density::{PcaKMeansDensity, PcaKMeansParams, PcaPrepParams};
//! // Two clusters of 4-D vectors seen in training ...
//! let fit: Vec<f32> = (0..400).flat_map(|i| {
//!     let c = if i % 2 == 0 { 0.0 } else { 5.0 };
//!     [c + (i % 7) as f32 * 0.1, c, 1.0 + (i % 5) as f32 * 0.1, c]
//! }).collect();
//! let mut m = PcaKMeansDensity::new(PcaKMeansParams { pca: PcaPrepParams { dims: 2, ..Default::default() }, clusters: 4, ..Default::default() }).unwrap();
//! m.fit(Samples::new(&fit, 4), &mut stream(1, "density", 0)).unwrap();
//! // ... a vector far from both is novel, one inside them is not.
//! assert!(m.score(&[20.0, 20.0, 1.0, 20.0]) > 10.0 * m.score(&[0.3, 0.0, 1.2, 0.0]));
//! assert_eq!(m.centres().len(), 4 * 2);
//! ```

mod error;
mod gmm;
pub mod kmeans;
mod linfa;
mod pca;
mod pca_kmeans;
mod prep;

pub use error::{DensityError, in_context};
pub use gmm::{GmmDensity, GmmParams, GmmReport};
pub use kmeans::{LloydReport, SoaPoints};
pub use linfa::{LinfaDensity, LinfaGmmDensity, LinfaGmmParams, MakeParams};
pub use pca::Pca;
pub use pca_kmeans::{PcaKMeansDensity, PcaKMeansParams, PcaKMeansReport};
pub use prep::PcaPrepParams;

use alfd_framework::error::{ConfigError, RegistryError};
use alfd_framework::registry::Registry;

/// Registers `pca-kmeans`, `gmm` and `linfa-gmm` in `registry.densities`.
pub fn register(registry: &mut Registry) -> Result<(), RegistryError> {
    // The registry validates the params before calling these constructors;
    // `new` validates again and its error is mapped the same way.
    registry.densities.add(
        pca_kmeans::KIND,
        "PCA to a few dimensions + K-means; novelty = squared distance to the nearest centre (Silver et al.)",
        |p: PcaKMeansParams, ctx| {
            PcaKMeansDensity::new(p).map(|m| Box::new(m) as _).map_err(|e| ConfigError::from_param(ctx.key, e))
        },
    )?;
    registry.densities.add(
        gmm::KIND,
        "diagonal Gaussian mixture in PCA space seeded by K-means; novelty = -log-likelihood (>= 0)",
        |p: GmmParams, ctx| {
            GmmDensity::new(p).map(|m| Box::new(m) as _).map_err(|e| ConfigError::from_param(ctx.key, e))
        },
    )?;
    registry.densities.add(
        linfa::GMM_KIND,
        "linfa-clustering's full-covariance Gaussian mixture in PCA space; novelty = -log-likelihood (>= 0)",
        |p: LinfaGmmParams, ctx| {
            LinfaGmmDensity::new(p).map(|m| Box::new(m) as _).map_err(|e| ConfigError::from_param(ctx.key, e))
        },
    )?;
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests_common {
    use alfd_framework::rng::stream;
    use rand_distr::{Distribution, StandardNormal};

    /// A `d`-vector of zeros with `value` at `axis`.
    pub fn shifted(d: usize, axis: usize, value: f32) -> Vec<f32> {
        let mut v = vec![0.0; d];
        v[axis] = value;
        v
    }

    /// `per` samples around each centre (isotropic, sd `sd`), interleaved, row-major.
    pub fn blob_samples(centres: &[Vec<f32>], per: usize, sd: f32, seed: u64) -> Vec<f32> {
        let mut rng = stream(seed, "blobs", 0);
        let mut out = Vec::with_capacity(per * centres.len() * centres[0].len());
        for _ in 0..per {
            for c in centres {
                for &v in c {
                    let z: f32 = StandardNormal.sample(&mut rng);
                    out.push(v + sd * z);
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_framework::config::PluginSpec;

    fn spec(s: &str) -> PluginSpec {
        PluginSpec::from_table(toml::from_str(s).unwrap())
    }

    #[test]
    fn registers_every_kind_with_buildable_defaults() {
        let mut reg = Registry::new();
        register(&mut reg).unwrap();
        assert_eq!(reg.densities.kinds(), vec!["pca-kmeans", "gmm", "linfa-gmm"]);
        for kind in reg.densities.kinds() {
            let m = reg.densities.build(&spec(&format!("kind = '{kind}'")), &reg, "density").unwrap();
            assert_eq!(m.name(), kind);
            let entry = reg.densities.get(kind).unwrap();
            for key in entry.defaults().keys() {
                assert!(entry.docs().iter().any(|(f, _)| f == key), "{kind}: {key} undocumented");
            }
        }
    }

    #[test]
    fn config_errors_name_the_key() {
        let mut reg = Registry::new();
        register(&mut reg).unwrap();
        match reg.densities.build(&spec("kind = 'pca-kmeans'\nclusters = 0"), &reg, "arms[0].strategy.density") {
            Err(ConfigError::InvalidValue { key, .. }) => assert_eq!(key, "arms[0].strategy.density.clusters"),
            Err(other) => panic!("{other:?}"),
            Ok(_) => panic!("accepted clusters = 0"),
        }
        assert!(matches!(
            reg.densities.build(&spec("kind = 'gmm'\nclusters = 3"), &reg, "d"),
            Err(ConfigError::Schema { .. })
        ));
    }
}
