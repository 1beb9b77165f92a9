use super::*;
use proptest::prelude::*;

/// The textbook O(nm) DTW on a full (n+1) x (m+1) matrix, restricted to the
/// cells where `inside(i, j)`.
fn textbook(a: &[f64], b: &[f64], d: usize, inside: impl Fn(usize, usize) -> bool) -> f64 {
    let (n, m) = (a.len() / d, b.len() / d);
    let mut dm = vec![vec![f64::INFINITY; m + 1]; n + 1];
    dm[0][0] = 0.0;
    for i in 1..=n {
        for j in 1..=m {
            if !inside(i - 1, j - 1) {
                continue;
            }
            let mut c = 0.0;
            for k in 0..d {
                let t = a[(i - 1) * d + k] - b[(j - 1) * d + k];
                c += t * t;
            }
            dm[i][j] = c + dm[i - 1][j - 1].min(dm[i - 1][j]).min(dm[i][j - 1]);
        }
    }
    dm[n][m]
}

/// The band as documented on [`Band`], written out independently:
/// `|i(m-1) - j(n-1)| <= max(W_user, max(n-1, m-1))`.
fn in_band(band: Band, n: usize, m: usize) -> impl Fn(usize, usize) -> bool {
    move |i, j| {
        if n < 2 || m < 2 {
            return true;
        }
        let (n1, m1) = ((n - 1) as f64, (m - 1) as f64);
        let w = match band {
            Band::Full => return true,
            Band::Samples(r) => r as f64 * n1.min(m1),
            Band::Fraction(f) => (f.min(1.0) * (n1 * m1)).floor(),
        };
        let w = if n == m { w } else { w.max(n1.max(m1)) };
        (i as f64 * m1 - j as f64 * n1).abs() <= w
    }
}

fn local(a: &[f64], b: &[f64], d: usize, i: usize, j: usize) -> f64 {
    let mut c = 0.0;
    for k in 0..d {
        let t = a[i * d + k] - b[j * d + k];
        c += t * t;
    }
    c
}

fn close(x: f64, y: f64) -> bool {
    x == y || (x - y).abs() <= 1e-9 * x.abs().max(y.abs())
}

/// Checks that `path` is a valid warping path of an `n x m` problem whose
/// summed local cost equals `cost`.
fn check_path(a: &[f64], b: &[f64], d: usize, path: &[(usize, usize)], cost: f64) {
    let (n, m) = (a.len() / d, b.len() / d);
    assert_eq!(path.first(), Some(&(0, 0)));
    assert_eq!(path.last(), Some(&(n - 1, m - 1)));
    for w in path.windows(2) {
        let (di, dj) = (w[1].0 as isize - w[0].0 as isize, w[1].1 as isize - w[0].1 as isize);
        assert!(matches!((di, dj), (1, 0) | (0, 1) | (1, 1)), "step {:?} -> {:?}", w[0], w[1]);
    }
    let sum: f64 = path.iter().map(|&(i, j)| local(a, b, d, i, j)).sum();
    assert!(close(sum, cost), "path cost {sum} vs DTW cost {cost}");
}

fn seq(len: usize, d: usize, seed: u64) -> Vec<f64> {
    use rand::{Rng, SeedableRng};
    let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..len * d).map(|_| r.gen_range(-1.0..1.0)).collect()
}

fn bands() -> impl Strategy<Value = Band> {
    prop_oneof![Just(Band::Full), (0usize..12).prop_map(Band::Samples), (0.0f64..1.2).prop_map(Band::Fraction),]
}

fn pair() -> impl Strategy<Value = (usize, Vec<f64>, Vec<f64>)> {
    (1usize..9, 1usize..41, 1usize..41).prop_flat_map(|(d, n, m)| {
        (Just(d), prop::collection::vec(-3.0f64..3.0, n * d), prop::collection::vec(-3.0f64..3.0, m * d))
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn equals_textbook((d, a, b) in pair(), band in bands()) {
        let (n, m) = (a.len() / d, b.len() / d);
        let want = textbook(&a, &b, d, in_band(band, n, m));
        let mut ws = DtwWorkspace::new();
        let got = ws.cost(&a, &b, d, band).unwrap();
        prop_assert!(close(got, want), "{n}x{m} d{d} {band:?}: {got} vs {want}");
        let mut path = Vec::new();
        let pc = ws.align(&a, &b, d, band, &mut path).unwrap();
        prop_assert!(close(pc, want), "path call {pc} vs {want}");
        check_path(&a, &b, d, &path, want);
        let inside = in_band(band, n, m);
        prop_assert!(path.iter().all(|&(i, j)| inside(i, j)), "path leaves the band");
    }

    #[test]
    fn symmetric((d, a, b) in pair(), band in bands()) {
        let ab = dtw_cost(&a, &b, d, band).unwrap();
        let ba = dtw_cost(&b, &a, d, band).unwrap();
        prop_assert_eq!(ab, ba);
    }

    #[test]
    fn self_distance_is_zero((d, a, _b) in pair(), band in bands()) {
        prop_assert_eq!(dtw_cost(&a, &a, d, band).unwrap(), 0.0);
        let al = dtw_path(&a, &a, d, band).unwrap();
        let diagonal: Vec<_> = (0..a.len() / d).map(|i| (i, i)).collect();
        prop_assert_eq!(al.path, diagonal);
    }
}

#[test]
fn every_instruction_set_is_bit_identical() {
    for (n, m, d) in [(1, 1, 1), (1, 5, 3), (5, 1, 3), (9, 17, 7), (16, 16, 2), (33, 20, 9), (100, 300, 7), (64, 8, 12)]
    {
        let a = seq(n, d, 1);
        let b = seq(m, d, 2);
        let want = textbook(&a, &b, d, |_, _| true);
        let mut paths = Vec::new();
        for isa in [Isa::Baseline, Isa::Avx2, Isa::Avx512] {
            let mut ws = DtwWorkspace::with_isa(isa);
            assert_eq!(ws.cost(&a, &b, d, Band::Full).unwrap(), want, "{n}x{m} d{d} {isa:?}");
            let mut p = Vec::new();
            assert_eq!(ws.align(&a, &b, d, Band::Full, &mut p).unwrap(), want);
            paths.push(p);
        }
        assert!(paths.windows(2).all(|w| w[0] == w[1]));
    }
}

#[test]
fn workspace_reuse_across_sizes() {
    // Big, then small, then big again: stale buffer contents must not leak.
    let mut ws = DtwWorkspace::new();
    let mut path = Vec::new();
    for &(n, m, d, band) in &[
        (120, 90, 3, Band::Full),
        (7, 5, 3, Band::Full),
        (30, 41, 2, Band::Samples(3)),
        (5, 9, 2, Band::Samples(1)),
        (120, 90, 3, Band::Fraction(0.1)),
        (120, 90, 3, Band::Full),
    ] {
        let a = seq(n, d, n as u64);
        let b = seq(m, d, m as u64 + 7);
        let want = textbook(&a, &b, d, in_band(band, n, m));
        assert!(close(ws.cost(&a, &b, d, band).unwrap(), want));
        let c = ws.align(&a, &b, d, band, &mut path).unwrap();
        assert!(close(c, want));
        check_path(&a, &b, d, &path, want);
    }
}

#[test]
fn band_of_unequal_lengths_reaches_the_corner() {
    let a = seq(10, 2, 3);
    let b = seq(400, 2, 4);
    for band in [Band::Samples(0), Band::Samples(1), Band::Fraction(0.0), Band::Fraction(0.01)] {
        let c = dtw_cost(&a, &b, 2, band).unwrap();
        assert!(c.is_finite(), "{band:?}");
        let al = dtw_path(&a, &b, 2, band).unwrap();
        check_path(&a, &b, 2, &al.path, c);
    }
    // A band narrows the choice of paths: never cheaper than no band.
    let full = dtw_cost(&a, &b, 2, Band::Full).unwrap();
    assert!(dtw_cost(&a, &b, 2, Band::Samples(2)).unwrap() >= full);
}

#[test]
fn zero_radius_on_equal_lengths_is_euclidean() {
    let (a, b) = (seq(50, 3, 5), seq(50, 3, 6));
    let euclid: f64 = (0..50).map(|i| local(&a, &b, 3, i, i)).sum();
    assert!(close(dtw_cost(&a, &b, 3, Band::Samples(0)).unwrap(), euclid));
}

#[test]
fn band_from_param() {
    assert_eq!(Band::from_param(0.0), Ok(Band::Full));
    assert_eq!(Band::from_param(0.25), Ok(Band::Fraction(0.25)));
    assert_eq!(Band::from_param(10.4), Ok(Band::Samples(10)));
    assert!(matches!(Band::from_param(-1.0), Err(DtwError::BadBand { .. })));
    assert!(matches!(Band::from_param(f64::NAN), Err(DtwError::BadBand { .. })));
}

#[test]
fn rejects_bad_inputs() {
    let a = [0.0, 1.0, 2.0, 3.0];
    assert_eq!(dtw_cost(&a, &a, 0, Band::Full), Err(DtwError::ZeroDims));
    assert_eq!(dtw_cost(&[], &a, 2, Band::Full), Err(DtwError::Empty { which: "a" }));
    assert_eq!(dtw_cost(&a, &[], 2, Band::Full), Err(DtwError::Empty { which: "b" }));
    assert_eq!(dtw_cost(&a, &a[..3], 2, Band::Full), Err(DtwError::Ragged { which: "b", len: 3, dims: 2 }));
    let nan = [0.0, 1.0, f64::NAN, 3.0];
    assert_eq!(dtw_cost(&nan, &a, 2, Band::Full), Err(DtwError::NonFinite { which: "a", sample: 1, dim: 0 }));
    assert!(matches!(dtw_cost(&a, &a, 2, Band::Fraction(f64::NAN)), Err(DtwError::BadBand { .. })));
    let t = |names: &[&str]| Trajectory {
        names: names.iter().map(|s| s.to_string()).collect(),
        t: vec![0.0, 1.0],
        data: vec![0.0; 2 * names.len()],
    };
    assert_eq!(align_trajectories(&t(&["x"]), &t(&["x", "y"]), Band::Full), Err(DtwError::DimsMismatch { a: 1, b: 2 }));
    assert_eq!(align_trajectories(&t(&[]), &t(&[]), Band::Full), Err(DtwError::ZeroDims));
}

#[test]
fn aligned_rmse_matches_definition() {
    let mk = |data: Vec<f64>| Trajectory {
        names: vec!["a".into(), "b".into()],
        t: (0..data.len() / 2).map(|i| i as f64).collect(),
        data,
    };
    let (x, y) = (mk(seq(30, 2, 8)), mk(seq(45, 2, 9)));
    let al = align_trajectories(&x, &y, Band::Full).unwrap();
    let mean_sq: f64 =
        al.path.iter().map(|&(i, j)| local(&x.data, &y.data, 2, i, j)).sum::<f64>() / (al.path.len() * 2) as f64;
    assert!(close(aligned_rmse(&x, &y, Band::Full).unwrap(), mean_sq.sqrt()));
}

#[test]
fn workspace_is_send() {
    fn send<T: Send + Sync>() {}
    send::<DtwWorkspace>();
    send::<Alignment>();
}
