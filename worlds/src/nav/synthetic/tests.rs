//! Tests of `synthetic-terrain`: determinism, terrain content, features.

use super::classes::*;
use super::layout::{Ctx, river_centreline};
use super::*;
use crate::nav::noise;
use alfd_framework::params::ParamDocs;
use alfd_framework::rng::stream;
use alfd_nav::grid::Shape;
use alfd_nav::test_utils::SimpleDijkstra;

fn params(size: usize) -> SyntheticTerrainParams {
    SyntheticTerrainParams { size, ..Default::default() }
}

fn class_counts(d: &SyntheticTerrainData) -> Vec<usize> {
    let mut counts = vec![0usize; CLASSES.len()];
    for &k in d.classes.classes.as_slice() {
        counts[k as usize] += 1;
    }
    counts
}

#[test]
fn same_seed_same_world_and_different_seed_different_world() {
    let a = synthesize(&params(96), 11).unwrap();
    let b = synthesize(&params(96), 11).unwrap();
    assert_eq!(a.features, b.features);
    assert_eq!(a.classes, b.classes);
    assert_eq!(a.slope_deg, b.slope_deg);
    let c = synthesize(&params(96), 12).unwrap();
    assert_ne!(a.features.as_slice(), c.features.as_slice());
    assert_ne!(a.classes.classes, c.classes.classes);
}

#[test]
fn thread_count_does_not_change_the_world() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| synthesize(&SyntheticTerrainParams { rows: 150, cols: 170, ..params(64) }, 5).unwrap())
    };
    let (one, two) = (run(1), run(2));
    // bit-identical, not just equal as floats
    let bits = |d: &SyntheticTerrainData| d.features.as_slice().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&one), bits(&two));
    assert_eq!(one.classes, two.classes);
    assert_eq!(one.slope_deg, two.slope_deg);
}

#[test]
fn world_draws_its_seed_from_the_stream() {
    let w = SyntheticTerrain::new(params(64));
    let tools: Arc<dyn Planner> = Arc::new(SimpleDijkstra);
    let a = w.generate(&tools, &mut stream(1, "world", 0)).unwrap();
    let b = w.generate(&tools, &mut stream(1, "world", 0)).unwrap();
    let c = w.generate(&tools, &mut stream(1, "world", 1)).unwrap();
    assert_eq!(a.view.features, b.view.features);
    assert_ne!(a.view.features, c.view.features);
    assert_eq!(a.view.min_separation, 8);
    assert_eq!(a.view.cell_size_m, 3.0);
    assert!(a.truth.classes.is_some() && a.truth.slope_deg.is_some() && a.truth.true_cost.is_none());
}

#[test]
fn every_class_appears_at_default_and_small_sizes() {
    let cases: Vec<(usize, u64)> = vec![(512, 1), (256, 1), (256, 2), (256, 3)];
    for (size, seed) in cases {
        let d = synthesize(&params(size), seed).unwrap();
        let counts = class_counts(&d);
        for (c, n) in CLASSES.iter().zip(&counts) {
            assert!(*n > 0, "{size}² seed {seed}: no {}", c.name);
        }
        let share = |k: u8| counts[k as usize] as f64 / d.classes.classes.as_slice().len() as f64;
        // sanity of the mix: grass dominates, roads and buildings are thin
        assert!(share(SHORT_GRASS) + share(TALL_GRASS) > 0.3, "{size}² seed {seed}: {counts:?}");
        assert!(share(DECIDUOUS) + share(CONIFER) > 0.05, "{size}² seed {seed}: {counts:?}");
        assert!(share(ROAD) < 0.05 && share(BUILDING) < 0.03, "{size}² seed {seed}: {counts:?}");
        assert_eq!(d.classes.names.len(), CLASSES.len());
        assert_eq!(d.classes.colors.len(), CLASSES.len());
    }
}

/// 8-connected components of the cells where `mask` holds.
fn components(mask: &[bool], s: Shape) -> usize {
    let mut seen = vec![false; mask.len()];
    let mut n = 0;
    for start in 0..mask.len() {
        if !mask[start] || seen[start] {
            continue;
        }
        n += 1;
        let mut stack = vec![start];
        seen[start] = true;
        while let Some(i) = stack.pop() {
            let (r, c) = ((i / s.cols) as i64, (i % s.cols) as i64);
            for dr in -1..=1 {
                for dc in -1..=1 {
                    let (rr, cc) = (r + dr, c + dc);
                    if rr < 0 || cc < 0 || rr >= s.rows as i64 || cc >= s.cols as i64 {
                        continue;
                    }
                    let j = rr as usize * s.cols + cc as usize;
                    if mask[j] && !seen[j] {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
    }
    n
}

#[test]
fn roads_form_one_connected_network() {
    for (size, seed) in [(512, 1), (256, 2), (256, 9)] {
        let d = synthesize(&params(size), seed).unwrap();
        let s = d.classes.classes.shape();
        let road: Vec<bool> = d.classes.classes.as_slice().iter().map(|&k| k == ROAD).collect();
        assert!(road.iter().filter(|&&r| r).count() > size, "{size}² seed {seed}: too little road");
        assert_eq!(components(&road, s), 1, "{size}² seed {seed}: road network is not connected");
    }
    // the check can fail: two separate lines are two components
    let s = Shape::new(5, 5);
    let two: Vec<bool> = (0..25).map(|i| i / 5 == 0 || i / 5 == 4).collect();
    assert_eq!(components(&two, s), 2);
}

#[test]
fn the_river_is_water_and_crosses_the_map() {
    for (size, seed) in [(512, 1), (256, 4)] {
        let p = params(size);
        let d = synthesize(&p, seed).unwrap();
        let s = p.shape();
        let centre = river_centreline(&Ctx { shape: s, cell_m: p.cell_size_m, seed });
        let ks = d.classes.classes.as_slice();
        let on: Vec<u8> = centre.iter().zip(ks).filter(|(c, _)| **c).map(|(_, &k)| k).collect();
        assert!(on.len() >= size / 2, "{size}²: river of {} cells", on.len());
        let water = on.iter().filter(|&&k| k == WATER).count();
        assert!(on.iter().all(|&k| k == WATER || k == ROAD), "{size}²: river cells that are neither water nor bridge");
        assert!(water as f64 >= 0.95 * on.len() as f64, "{size}²: {water} of {} river cells are water", on.len());
        // it enters and leaves through the border
        let border = |i: usize| {
            let (r, c) = (i / s.cols, i % s.cols);
            [r == 0, r == s.rows - 1, c == 0, c == s.cols - 1]
        };
        let mut sides = [false; 4];
        for (i, _) in centre.iter().enumerate().filter(|(_, c)| **c) {
            for (k, b) in border(i).iter().enumerate() {
                sides[k] |= b;
            }
        }
        assert!(sides.iter().filter(|&&x| x).count() >= 2, "{size}²: river touches sides {sides:?}");
    }
}

#[test]
fn features_are_about_thirty_named_finite_bands() {
    let d = synthesize(&params(128), 3).unwrap();
    let f = &d.features;
    assert_eq!(f.bands(), 30);
    assert_eq!(f.names(), features::band_names().as_slice());
    let mut names = f.names().to_vec();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), f.bands(), "band names are not unique");
    for want in ["ms_red", "ms_green", "ms_blue", "ms_nir", "rgb2_red", "ndvi", "elevation", "slope", "roughness"] {
        assert!(f.band_index(want).is_some(), "no band {want}");
    }
    assert!(f.as_slice().iter().all(|v| v.is_finite()));
    // every band varies over the map
    for b in 0..f.bands() {
        let band = f.band(b);
        let v = band.as_slice();
        let (lo, hi) = v.iter().fold((f32::MAX, f32::MIN), |(a, z), &x| (a.min(x), z.max(x)));
        assert!(hi > lo, "band {} is constant", f.names()[b]);
    }
}

#[test]
fn shapes_noise_and_slope_truth() {
    let p = SyntheticTerrainParams { rows: 80, cols: 150, noise: 0.0, ..params(64) };
    let d = synthesize(&p, 2).unwrap();
    assert_eq!(d.features.shape(), Shape::new(80, 150));
    assert_eq!(d.classes.classes.shape(), Shape::new(80, 150));
    assert!(d.features.as_slice().iter().all(|v| v.is_finite()));
    let slope = d.slope_deg.as_slice();
    assert!(slope.iter().all(|&s| (0.0..90.0).contains(&s)));
    assert!(slope.iter().any(|&s| s > 1.0), "hills give some slope");
    let flat = synthesize(&SyntheticTerrainParams { relief_m: 0.0, ..p.clone() }, 2).unwrap();
    // only the pond floors and the river valley are not flat then
    let steep = flat.slope_deg.as_slice().iter().filter(|&&s| s > 2.0).count();
    assert!(steep * 50 < slope.len(), "{steep} steep cells without relief");
    assert!(synthesize(&SyntheticTerrainParams { size: 8, ..params(64) }, 1).is_err());
}

/// How classes sit in feature space (features standardised over the map).
#[derive(Debug)]
struct Separability {
    /// Per class pair: the best single-band separation |Δmean| / pooled std.
    pair_d: Vec<f64>,
    /// Balanced accuracy (mean per-class recall) of a nearest-class-mean rule.
    nearest_mean_accuracy: f64,
}

fn separability(features: &FeatureRaster, classes: &[u8], n_classes: usize) -> Separability {
    let nb = features.bands();
    let n = classes.len();
    let data = features.as_slice();
    let mut mu = vec![0.0f64; nb];
    let mut sd = vec![0.0f64; nb];
    for b in 0..nb {
        let m = (0..n).map(|i| f64::from(data[i * nb + b])).sum::<f64>() / n as f64;
        let v = (0..n).map(|i| (f64::from(data[i * nb + b]) - m).powi(2)).sum::<f64>() / n as f64;
        mu[b] = m;
        sd[b] = v.sqrt().max(1e-12);
    }
    let z = |i: usize, b: usize| (f64::from(data[i * nb + b]) - mu[b]) / sd[b];
    let mut count = vec![0usize; n_classes];
    let mut sum = vec![vec![0.0f64; nb]; n_classes];
    let mut sum2 = vec![vec![0.0f64; nb]; n_classes];
    for (i, &k) in classes.iter().enumerate() {
        let k = k as usize;
        count[k] += 1;
        for b in 0..nb {
            let x = z(i, b);
            sum[k][b] += x;
            sum2[k][b] += x * x;
        }
    }
    let present: Vec<usize> = (0..n_classes).filter(|&k| count[k] >= 20).collect();
    let mean = |k: usize, b: usize| sum[k][b] / count[k] as f64;
    let var = |k: usize, b: usize| (sum2[k][b] / count[k] as f64 - mean(k, b).powi(2)).max(0.0);
    let mut pair_d = Vec::new();
    for (x, &a) in present.iter().enumerate() {
        for &c in &present[x + 1..] {
            let d = (0..nb)
                .map(|b| (mean(a, b) - mean(c, b)).abs() / (0.5 * (var(a, b) + var(c, b))).sqrt().max(1e-9))
                .fold(0.0, f64::max);
            pair_d.push(d);
        }
    }
    let mut correct = vec![0usize; n_classes];
    for i in 0..n {
        let best = present
            .iter()
            .map(|&k| (k, (0..nb).map(|b| (z(i, b) - mean(k, b)).powi(2)).sum::<f64>()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(k, _)| k);
        if best == Some(classes[i] as usize) {
            correct[classes[i] as usize] += 1;
        }
    }
    let nearest_mean_accuracy =
        present.iter().map(|&k| correct[k] as f64 / count[k] as f64).sum::<f64>() / present.len() as f64;
    Separability { pair_d, nearest_mean_accuracy }
}

/// Realistic imagery: most class pairs differ by more than the within-class
/// spread somewhere, yet not every pair is trivially apart, and a simple
/// classifier is clearly better than chance but far from perfect.
fn realistic(s: &Separability) -> Result<(), String> {
    let pairs = s.pair_d.len() as f64;
    let apart = s.pair_d.iter().filter(|&&d| d > 1.0).count() as f64 / pairs;
    let close = s.pair_d.iter().filter(|&&d| d < 3.0).count();
    if apart < 0.8 {
        return Err(format!("only {:.0}% of class pairs have means a within-class std apart", 100.0 * apart));
    }
    if close < 2 {
        return Err(format!("{close} class pairs within 3 within-class stds: features are nearly class labels"));
    }
    if !(0.4..=0.95).contains(&s.nearest_mean_accuracy) {
        return Err(format!("nearest-class-mean balanced accuracy {:.3} outside [0.4, 0.95]", s.nearest_mean_accuracy));
    }
    Ok(())
}

#[test]
fn classes_overlap_in_feature_space_but_separate_on_average() {
    let d = synthesize(&params(256), 1).unwrap();
    let ks = d.classes.classes.as_slice();
    let s = separability(&d.features, ks, CLASSES.len());
    realistic(&s).unwrap_or_else(|e| panic!("{e}: {s:?}"));

    // The check fails for features that are pure class indicators ...
    let shape = d.features.shape();
    let k_noise = crate::nav::noise::key(0, "t");
    let onehot: Vec<f32> = ks
        .iter()
        .enumerate()
        .flat_map(|(i, &k)| {
            (0..CLASSES.len())
                .map(move |b| f32::from(u8::from(b == k as usize)) + 0.01 * noise::gauss(k_noise, (i * 10 + b) as u64))
        })
        .collect();
    let names: Vec<String> = (0..CLASSES.len()).map(|b| format!("is_{b}")).collect();
    let indicators = FeatureRaster::new(shape, names.clone(), onehot).unwrap();
    assert!(realistic(&separability(&indicators, ks, CLASSES.len())).is_err());
    // ... and for features that are noise.
    let pure: Vec<f32> = (0..ks.len() * CLASSES.len()).map(|i| noise::gauss(k_noise, i as u64)).collect();
    let noisy = FeatureRaster::new(shape, names, pure).unwrap();
    assert!(realistic(&separability(&noisy, ks, CLASSES.len())).is_err());
}

#[test]
fn params_registered_defaults_build() {
    let mut reg = alfd_framework::registry::Registry::new();
    reg.add_domain(alfd_nav::Navigation::domain_plugins(Default::default(), "dijkstra")).unwrap();
    reg.add_domain(alfd_skill::Skill::domain_plugins(Default::default())).unwrap();
    crate::nav::register(&mut reg).unwrap();
    let e = reg.domain::<alfd_nav::Navigation>().unwrap().worlds.get("synthetic-terrain").unwrap();
    assert_eq!(e.defaults().get("size").and_then(|v| v.as_integer()), Some(512));
    for (field, _) in SyntheticTerrainParams::DOCS {
        assert!(e.defaults().contains_key(*field), "{field} not in the defaults");
    }
    assert_eq!(e.defaults().len(), SyntheticTerrainParams::DOCS.len());
}
