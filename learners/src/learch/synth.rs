//! Synthetic smooth random worlds for LEARCH benchmarks and tests: bands of
//! blurred noise, a hidden log-linear cost over them, and demonstrations that
//! are optimal under it. Not a terrain model (see `alfd-worlds` for that):
//! just features with spatial structure at several scales, generated fast
//! and deterministically at any size.

use alfd_framework::rng::stream;
use alfd_nav::grid::{CostGrid, FeatureRaster, Shape};
use alfd_nav::planner::Planner;
use alfd_nav::{Demonstration, NavDataset, PathQuery};
use rand::Rng;
use rayon::prelude::*;

/// Blur radii (cells) the bands cycle through.
const RADII: [usize; 5] = [2, 4, 8, 16, 32];

/// `bands` bands of smooth noise over `shape`: white noise blurred by two
/// passes of a separable box filter (radius cycling through 2–32 cells),
/// each band scaled to zero mean and unit standard deviation. Band `b`
/// draws from stream `("learch/synth/band", b)` of `seed`.
pub fn smooth_raster(shape: Shape, bands: usize, seed: u64) -> FeatureRaster {
    let grids: Vec<Vec<f32>> = (0..bands)
        .into_par_iter()
        .map(|b| {
            let mut rng = stream(seed, "learch/synth/band", b as u64);
            let mut v: Vec<f32> = (0..shape.len()).map(|_| rng.gen_range(-1.0f32..1.0)).collect();
            let r = RADII[b % RADII.len()];
            for _ in 0..2 {
                blur_rows(&mut v, shape, r);
                transpose_blur(&mut v, shape, r);
            }
            let n = v.len() as f64;
            let mean = v.iter().map(|&x| f64::from(x)).sum::<f64>() / n;
            let var = v.iter().map(|&x| (f64::from(x) - mean).powi(2)).sum::<f64>() / n;
            let s = var.sqrt().max(1e-12);
            v.iter_mut().for_each(|x| *x = ((f64::from(*x) - mean) / s) as f32);
            v
        })
        .collect();
    let named = grids.into_iter().enumerate().map(|(b, g)| (format!("noise_{b}"), g)).collect();
    FeatureRaster::from_bands(shape, named).expect("synthetic bands are finite and sized")
}

/// Box blur of radius `r` along each row (clamped at the borders).
fn blur_rows(v: &mut [f32], shape: Shape, r: usize) {
    let cols = shape.cols;
    v.par_chunks_mut(cols).for_each(|row| {
        let src = row.to_vec();
        let mut acc = 0.0f64;
        let at = |i: isize| f64::from(src[i.clamp(0, cols as isize - 1) as usize]);
        for i in -(r as isize)..=(r as isize) {
            acc += at(i);
        }
        let norm = 1.0 / (2 * r + 1) as f64;
        for (c, out) in row.iter_mut().enumerate() {
            *out = (acc * norm) as f32;
            let c = c as isize;
            acc += at(c + r as isize + 1) - at(c - r as isize);
        }
    });
}

/// Box blur of radius `r` along each column.
fn transpose_blur(v: &mut [f32], shape: Shape, r: usize) {
    let (rows, cols) = (shape.rows, shape.cols);
    let mut t = vec![0.0f32; v.len()];
    for i in 0..rows {
        for j in 0..cols {
            t[j * rows + i] = v[i * cols + j];
        }
    }
    blur_rows(&mut t, Shape::new(cols, rows), r);
    for i in 0..rows {
        for j in 0..cols {
            v[i * cols + j] = t[j * rows + i];
        }
    }
}

/// The hidden cost `exp(bias + Σ_k weights[k] · x_k)` over the first
/// `weights.len()` bands.
pub fn log_linear_cost(features: &FeatureRaster, bias: f64, weights: &[f64]) -> CostGrid {
    let costs: Vec<f64> = (0..features.shape().len())
        .into_par_iter()
        .map(|i| {
            let x = features.at(i);
            (bias + weights.iter().zip(x).map(|(w, &v)| w * f64::from(v)).sum::<f64>()).exp()
        })
        .collect();
    CostGrid::new(features.shape(), costs).expect("exp of finite values is positive")
}

/// `n` demonstrations optimal under `cost` between random pairs at least
/// `min_separation` cells apart (Chebyshev), from stream `("learch/synth/demos", 0)`.
///
/// # Panics
/// If the planner finds no path between two cells of the grid (an exact
/// planner always does: costs are finite and positive).
pub fn optimal_demos(planner: &dyn Planner, cost: &CostGrid, n: usize, min_separation: u32, seed: u64) -> NavDataset {
    let s = cost.shape();
    let mut rng = stream(seed, "learch/synth/demos", 0);
    let sep = min_separation.min((s.rows.max(s.cols) as u32).saturating_sub(1) / 2).max(1);
    let queries: Vec<PathQuery> = (0..n)
        .map(|_| {
            let mut cell =
                || alfd_nav::grid::Cell::new(rng.gen_range(0..s.rows as u32), rng.gen_range(0..s.cols as u32));
            for _ in 0..alfd_nav::DRAW_TRIES {
                let (a, b) = (cell(), cell());
                if a.chebyshev(b) >= sep {
                    return PathQuery::new(a, b);
                }
            }
            let a = cell();
            PathQuery::new(a, alfd_nav::exact_goal(s, None, a, sep, &mut rng).unwrap_or(a))
        })
        .collect();
    let plans = planner.plan_many(cost, &queries);
    NavDataset {
        demos: queries
            .into_iter()
            .zip(plans)
            .map(|(query, p)| Demonstration { query, path: p.expect("cells inside the grid are reachable").path })
            .collect(),
    }
}
