//! Per-band standardisation of a feature raster with the map's own
//! statistics, for the density models of the novelty strategy.
//!
//! The bands of a survey come in unrelated units (reflectance in 0–1,
//! elevation in metres, slope in degrees): a covariance PCA of the raw
//! values is dominated by the bands with the largest numbers, so novelty
//! would mostly measure elevation. Standardising every band to mean 0 and
//! standard deviation 1 *over the whole map* (as LEARCH standardises its
//! features) makes one unit mean "one typical spread of this band on this
//! site", whatever the fit data is. The map's statistics are what a real
//! learner sees: the raster, not any hidden truth.
//!
//! Scoring a whole map standardises it in fixed chunks of cells, so no
//! standardised copy of the raster is kept.

use alfd_framework::density::{DensityModel, Samples};
use alfd_nav::grid::FeatureRaster;
use rayon::prelude::*;

/// Cells standardised and scored per chunk of [`BandScaling::score_map`].
const CHUNK_CELLS: usize = 1 << 16;

/// `(x − mean) / std` per band.
#[derive(Debug, Clone, PartialEq)]
pub struct BandScaling {
    mean: Vec<f32>,
    inv_std: Vec<f32>,
}

impl BandScaling {
    /// The mean and (population) standard deviation of every band over all
    /// cells of `f`. A constant band keeps scale 1 (it standardises to 0).
    /// Row sums are formed in parallel and added in row order, so the result
    /// does not depend on the thread count.
    pub fn of_map(f: &FeatureRaster) -> Self {
        let b = f.bands();
        let cols = f.shape().cols;
        let rows: Vec<Vec<(f64, f64)>> = f
            .as_slice()
            .par_chunks(cols * b)
            .map(|row| {
                let mut acc = vec![(0.0f64, 0.0f64); b];
                for x in row.chunks_exact(b) {
                    for (a, &v) in acc.iter_mut().zip(x) {
                        let v = f64::from(v);
                        a.0 += v;
                        a.1 += v * v;
                    }
                }
                acc
            })
            .collect();
        let mut tot = vec![(0.0f64, 0.0f64); b];
        for r in &rows {
            for (t, a) in tot.iter_mut().zip(r) {
                t.0 += a.0;
                t.1 += a.1;
            }
        }
        let n = f.shape().len() as f64;
        let mut mean = Vec::with_capacity(b);
        let mut inv_std = Vec::with_capacity(b);
        for (s1, s2) in tot {
            let m = s1 / n;
            let var = (s2 / n - m * m).max(0.0);
            let sd = var.sqrt();
            mean.push(m as f32);
            // a (numerically) constant band: nothing to scale
            inv_std.push(if sd > 1e-12 * m.abs().max(1.0) { (1.0 / sd) as f32 } else { 1.0 });
        }
        Self { mean, inv_std }
    }

    /// The scaling that changes nothing, for `bands` bands.
    pub fn identity(bands: usize) -> Self {
        Self { mean: vec![0.0; bands], inv_std: vec![1.0; bands] }
    }

    /// Number of bands.
    pub fn bands(&self) -> usize {
        self.mean.len()
    }

    /// Appends the standardised `x` (one vector of [`bands`](Self::bands) values) to `out`.
    pub fn extend(&self, x: &[f32], out: &mut Vec<f32>) {
        out.extend(x.iter().zip(&self.mean).zip(&self.inv_std).map(|((&v, &m), &s)| (v - m) * s));
    }

    /// The standardised feature vector of `cell`.
    pub fn cell(&self, f: &FeatureRaster, cell: usize) -> Vec<f32> {
        let mut out = Vec::with_capacity(f.bands());
        self.extend(f.at(cell), &mut out);
        out
    }

    /// The standardised feature vectors of `cells`, row-major.
    pub fn gather(&self, f: &FeatureRaster, cells: impl IntoIterator<Item = usize>) -> Vec<f32> {
        let mut out = Vec::new();
        for c in cells {
            self.extend(f.at(c), &mut out);
        }
        out
    }

    /// `density`'s score of every cell of `f` after standardising, written
    /// row-major into `out` (length: the number of cells).
    pub fn score_map(&self, density: &dyn DensityModel, f: &FeatureRaster, out: &mut [f64]) {
        let b = f.bands();
        let mut buf = Vec::with_capacity(CHUNK_CELLS * b);
        for (o, cells) in out.chunks_mut(CHUNK_CELLS).zip(f.as_slice().chunks(CHUNK_CELLS * b)) {
            buf.clear();
            for x in cells.chunks_exact(b) {
                self.extend(x, &mut buf);
            }
            density.score_many(Samples::new(&buf, b), o);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_framework::rng::StreamRng;
    use alfd_nav::grid::Shape;

    fn raster() -> FeatureRaster {
        let s = Shape::new(7, 5);
        let data: Vec<f32> = (0..s.len()).flat_map(|i| [i as f32 * 10.0, 3.0, (i % 4) as f32 * 0.01]).collect();
        FeatureRaster::new(s, vec!["a".into(), "c".into(), "b".into()], data).unwrap()
    }

    #[test]
    fn standardised_bands_have_zero_mean_and_unit_std() {
        let f = raster();
        let s = BandScaling::of_map(&f);
        let all = s.gather(&f, 0..f.shape().len());
        for band in [0, 2] {
            let v: Vec<f64> = all.iter().skip(band).step_by(3).map(|&x| f64::from(x)).collect();
            let m = v.iter().sum::<f64>() / v.len() as f64;
            let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt();
            assert!(m.abs() < 1e-5 && (sd - 1.0).abs() < 1e-4, "band {band}: mean {m}, std {sd}");
        }
        // the constant band becomes 0
        assert!(all.iter().skip(1).step_by(3).all(|&x| x == 0.0));
        assert_eq!(s.cell(&f, 4), all[12..15].to_vec());
    }

    #[test]
    fn identity_changes_nothing() {
        let f = raster();
        assert_eq!(BandScaling::identity(3).gather(&f, 0..f.shape().len()), f.as_slice());
    }

    #[test]
    fn independent_of_the_thread_count() {
        let f = raster();
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| BandScaling::of_map(&f));
        let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap().install(|| BandScaling::of_map(&f));
        assert_eq!(one, two);
    }

    /// Score = first coordinate, to see what the density was given.
    struct First;
    impl DensityModel for First {
        fn name(&self) -> &'static str {
            "first"
        }
        fn fit(&mut self, _: Samples<'_>, _: &mut StreamRng) -> Result<(), alfd_framework::error::PluginError> {
            Ok(())
        }
        fn score(&self, x: &[f32]) -> f64 {
            f64::from(x[0])
        }
    }

    #[test]
    fn score_map_scores_the_standardised_cells() {
        let f = raster();
        let s = BandScaling::of_map(&f);
        let mut out = vec![0.0; f.shape().len()];
        s.score_map(&First, &f, &mut out);
        for (i, &o) in out.iter().enumerate() {
            assert_eq!(o, f64::from(s.cell(&f, i)[0]));
        }
    }
}
