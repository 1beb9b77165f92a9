//! LEARCH's regressor as a plugin: the [`LearchRegressor`] trait, the
//! registry's `regressor` table (`regressor = { kind = "...", ... }` in a
//! `learch` table) with linfa's elastic net, the built-in `linear` and
//! `tree` as trait objects, and [`LinfaRegressor`], which makes a user's own linfa regressor a
//! LEARCH regressor in one constructor call.
//!
//! Every regressor sees the same data: this iteration's points with
//! standardised features, targets ±1 (+1: raise the cost) and positive
//! weights that sum to 1 (each direction to ½ with `balance`).

use super::params::LearchParams;
use super::regress::{Fitted, Hypothesis, Points, RegressError, fit_ridge, fit_tree};
use alfd_framework::error::{ConfigError, ParamError, RegistryError};
use alfd_framework::params::{Params, check};
use alfd_framework::registry::Registry;
use linfa::DatasetBase;
use linfa::traits::{Fit, PredictInplace};
use ndarray::{Array1, Array2, ArrayView2};
use std::marker::PhantomData;
use std::sync::Arc;

/// Key of the registry table of regressors (the field of `learch`'s table).
pub const TABLE: &str = "regressor";

/// A regressor LEARCH fits to the functional gradient each iteration. Only
/// `fit` is required (and `name`, the registry kind); the hypothesis it
/// returns is evaluated over the whole map, so a plugin returns
/// [`Fitted::Model`] with a batch [`Hypothesis`].
pub trait LearchRegressor: Send + Sync {
    /// Registry name, identical to the TOML `kind`.
    fn name(&self) -> &'static str;
    /// The hypothesis fitted to `points` (see the module docs). `learch` is
    /// the learner's params: the built-in `linear` and `tree` read their
    /// `ridge`, `tree_depth` and `tree_min_leaf` there.
    fn fit(&self, points: &Points, learch: &LearchParams) -> Result<Fitted, RegressError>;
}

/// The built-in ridge regression as a table kind (`{ kind = "linear" }`,
/// the same as `regressor = "linear"`).
#[derive(Debug, Clone, Copy)]
pub struct LinearRegressor;

impl LearchRegressor for LinearRegressor {
    fn name(&self) -> &'static str {
        "linear"
    }
    fn fit(&self, points: &Points, learch: &LearchParams) -> Result<Fitted, RegressError> {
        fit_ridge(points, learch.ridge)
    }
}

/// The built-in regression tree as a table kind (`{ kind = "tree" }`, the
/// same as `regressor = "tree"`).
#[derive(Debug, Clone, Copy)]
pub struct TreeRegressor;

impl LearchRegressor for TreeRegressor {
    fn name(&self) -> &'static str {
        "tree"
    }
    fn fit(&self, points: &Points, learch: &LearchParams) -> Result<Fitted, RegressError> {
        Ok(Fitted::Tree(fit_tree(points, learch.tree_depth, learch.tree_min_leaf)))
    }
}

/// The points as a linfa dataset: an `n × p` matrix of standardised features,
/// the ±1 targets and the weights (linfa holds them as `f32`).
pub fn dataset(points: &Points) -> DatasetBase<Array2<f64>, Array1<f64>> {
    let x = Array2::from_shape_fn((points.len(), points.p), |(i, k)| points.z[i * points.p + k]);
    let w: Array1<f32> = points.w.iter().map(|&w| w as f32).collect();
    DatasetBase::new(x, Array1::from(points.y.clone())).with_weights(w)
}

/// A fitted linfa regressor as a [`Hypothesis`].
struct LinfaHypothesis<M>(M);

impl<M> Hypothesis for LinfaHypothesis<M>
where
    M: PredictInplace<Array2<f64>, Array1<f64>> + Send + Sync,
{
    fn predict(&self, z: &[f64], p: usize, out: &mut [f64]) {
        let Ok(x) = ArrayView2::from_shape((out.len(), p), z) else {
            // cannot happen: LEARCH passes out.len() × p values
            out.fill(f64::NAN);
            return;
        };
        let x = x.to_owned();
        let mut y = Array1::zeros(out.len());
        self.0.predict_inplace(&x, &mut y);
        out.iter_mut().zip(y.iter()).for_each(|(o, v)| *o = *v);
    }
}

/// Any linfa regressor as a LEARCH regressor: `P` is its hyper-parameter
/// type (anything implementing linfa's [`Fit`] on an `f64` matrix with `f64`
/// targets), and the fitted model predicts through [`PredictInplace`].
///
/// The dataset carries the point weights ([`dataset`]); a linfa model that
/// ignores weights fits every point alike (LEARCH's balancing then only
/// reaches it through the targets). A linfa error fails the iteration with
/// a message naming the kind.
///
/// A user's own linfa regressor registered as `kind = "mean"`, in a few lines
/// (here a trivial model: the weighted mean target everywhere):
///
/// ```
/// use alfd_framework::params::Params;
/// use alfd_framework::registry::Registry;
/// use alfd_learners::learch::{LearchRegressor, LinfaRegressor, REGRESSOR_TABLE};
/// use linfa::prelude::*;
/// use linfa::traits::{Fit, PredictInplace};
/// use ndarray::{Array1, Array2};
///
/// struct MeanParams;
/// struct Mean(f64);
/// impl Fit<Array2<f64>, Array1<f64>, linfa::Error> for MeanParams {
///     type Object = Mean;
///     fn fit(&self, d: &DatasetBase<Array2<f64>, Array1<f64>>) -> Result<Mean, linfa::Error> {
///         let w = d.weights().ok_or(linfa::Error::NotEnoughSamples)?;
///         let total: f32 = w.iter().sum();
///         Ok(Mean(d.targets().iter().zip(w).map(|(y, &w)| y * f64::from(w)).sum::<f64>() / f64::from(total)))
///     }
/// }
/// impl PredictInplace<Array2<f64>, Array1<f64>> for Mean {
///     fn predict_inplace(&self, _x: &Array2<f64>, y: &mut Array1<f64>) { y.fill(self.0) }
///     fn default_target(&self, x: &Array2<f64>) -> Array1<f64> { Array1::zeros(x.nrows()) }
/// }
///
/// alfd_framework::params! {
///     #[derive(Debug, Clone)]
///     struct NoParams {}
/// }
/// impl Params for NoParams {}
/// let mut registry = Registry::new();
/// registry.add_table::<dyn LearchRegressor>(REGRESSOR_TABLE, "LEARCH regressors").unwrap();
/// registry.table_mut::<dyn LearchRegressor>(REGRESSOR_TABLE).unwrap()
///     .add("mean", "the weighted mean target (a linfa model)", |_: NoParams, _| {
///         Ok(Box::new(LinfaRegressor::new("mean", MeanParams)))
///     })
///     .unwrap();
/// // now `[learner] kind = "learch"` takes `regressor = { kind = "mean" }`
/// ```
pub struct LinfaRegressor<P, E = linfa::Error> {
    name: &'static str,
    params: P,
    _error: PhantomData<fn() -> E>,
}

impl<P, E> LinfaRegressor<P, E> {
    /// A regressor named `name` (its registry kind) fitting with `params`.
    pub fn new(name: &'static str, params: P) -> Self {
        Self { name, params, _error: PhantomData }
    }
}

impl<P, E> LearchRegressor for LinfaRegressor<P, E>
where
    P: Fit<Array2<f64>, Array1<f64>, E> + Send + Sync,
    P::Object: PredictInplace<Array2<f64>, Array1<f64>> + Send + Sync + 'static,
    E: std::error::Error + From<linfa::Error>,
{
    fn name(&self) -> &'static str {
        self.name
    }
    fn fit(&self, points: &Points, _learch: &LearchParams) -> Result<Fitted, RegressError> {
        let model = self
            .params
            .fit(&dataset(points))
            .map_err(|e| RegressError::Plugin { regressor: self.name.into(), message: e.to_string() })?;
        Ok(Fitted::Model(Arc::new(LinfaHypothesis(model))))
    }
}

/// Registry name of [`ElasticNetRegressor`].
pub const ELASTICNET_KIND: &str = "linfa-elasticnet";

alfd_framework::params! {
    /// Parameters of [`ElasticNetRegressor`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct ElasticNetParams {
        /// overall penalty strength alpha, relative to the unit total point weight (> 0)
        pub penalty: f64 = 1e-3,
        /// share of the L1 penalty in [0, 1]: 0 = ridge, 1 = lasso
        pub l1_ratio: f64 = 0.5,
        /// coordinate descent sweeps, at least 1
        #[max = 1_000_000]
        pub max_iter: usize = 1000,
        /// coordinate descent stops when the duality gap falls below this; > 0
        pub tolerance: f64 = 1e-4,
    }
}

impl Params for ElasticNetParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::positive("penalty", self.penalty)?;
        check::in_range("l1_ratio", self.l1_ratio, 0.0, 1.0)?;
        check::at_least("max_iter", self.max_iter, 1)?;
        check::positive("tolerance", self.tolerance)
    }
}

/// linfa-elasticnet's coordinate-descent elastic net as LEARCH's regressor,
/// made weighted: linfa's elastic net ignores sample weights, so the
/// features and targets are centred on their weighted means and each row is
/// scaled by √(n wᵢ) before an intercept-free fit; the intercept is then
/// ȳ_w − θ·z̄_w. This minimises `½ Σ wᵢ (yᵢ − b − θ·zᵢ)² + penalty ·
/// (l1_ratio |θ|₁ + ½ (1 − l1_ratio) |θ|²)` exactly, with the intercept
/// unpenalised (as the built-in ridge).
#[derive(Debug, Clone)]
pub struct ElasticNetRegressor {
    params: ElasticNetParams,
}

impl ElasticNetRegressor {
    /// A regressor with validated `params`.
    pub fn new(params: ElasticNetParams) -> Result<Self, ParamError> {
        params.check()?;
        Ok(Self { params })
    }

    /// The weighted fit: `(intercept, θ)` in standardised feature space.
    pub fn fit_weighted(&self, points: &Points) -> Result<(f64, Vec<f64>), RegressError> {
        let (n, p) = (points.len(), points.p);
        let total: f64 = points.w.iter().sum();
        // written so that NaN fails too
        if n == 0 || total.is_nan() || total <= 0.0 {
            return Err(RegressError::Plugin {
                regressor: ELASTICNET_KIND.into(),
                message: "no points with positive weight".into(),
            });
        }
        let mut zbar = vec![0.0; p];
        let mut ybar = 0.0;
        for i in 0..n {
            let w = points.w[i] / total;
            ybar += w * points.y[i];
            for (m, z) in zbar.iter_mut().zip(points.row(i)) {
                *m += w * z;
            }
        }
        let scale: Vec<f64> = points.w.iter().map(|w| (n as f64 * w / total).sqrt()).collect();
        let x = Array2::from_shape_fn((n, p), |(i, k)| (points.z[i * p + k] - zbar[k]) * scale[i]);
        let y = Array1::from_shape_fn(n, |i| (points.y[i] - ybar) * scale[i]);
        let q = &self.params;
        let model = linfa_elasticnet::ElasticNet::params()
            .penalty(q.penalty)
            .l1_ratio(q.l1_ratio)
            .with_intercept(false)
            .max_iterations(u32::try_from(q.max_iter).unwrap_or(u32::MAX))
            .tolerance(q.tolerance)
            .fit(&DatasetBase::new(x, y))
            .map_err(|e| RegressError::Plugin { regressor: ELASTICNET_KIND.into(), message: e.to_string() })?;
        let theta: Vec<f64> = model.hyperplane().to_vec();
        let bias = ybar - theta.iter().zip(&zbar).map(|(t, m)| t * m).sum::<f64>();
        Ok((bias, theta))
    }
}

impl LearchRegressor for ElasticNetRegressor {
    fn name(&self) -> &'static str {
        ELASTICNET_KIND
    }
    /// A linear hypothesis, so the map is evaluated as fast as the built-in ridge.
    fn fit(&self, points: &Points, _learch: &LearchParams) -> Result<Fitted, RegressError> {
        let (bias, theta) = self.fit_weighted(points)?;
        Ok(Fitted::Linear { bias, theta })
    }
}

/// Adds the registry's `regressor` table with `linfa-elasticnet`. (The
/// built-in `linear` and `tree` are the string form, and `{ kind = "linear" }`
/// or `{ kind = "tree" }` alone mean the same: see [`super::Regressor`].)
pub fn register(registry: &mut Registry) -> Result<(), RegistryError> {
    registry.add_table::<dyn LearchRegressor>(TABLE, "LEARCH regressors")?;
    registry.table_mut::<dyn LearchRegressor>(TABLE)?.add(
        ELASTICNET_KIND,
        "linfa-elasticnet's elastic net (L1 + L2), fitted weighted; a linear hypothesis",
        |p: ElasticNetParams, ctx| {
            ElasticNetRegressor::new(p).map(|r| Box::new(r) as _).map_err(|e| ConfigError::from_param(ctx.key, e))
        },
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_framework::config::PluginSpec;
    use linfa::traits::Predict;
    use rand::{Rng, SeedableRng};

    fn points(n: usize, p: usize, seed: u64) -> Points {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut pts = Points { p, ..Default::default() };
        for _ in 0..n {
            let z: Vec<f64> = (0..p).map(|_| rng.gen_range(-2.0..2.0)).collect();
            let s = 0.8 * z[0] - 0.5 * z[1] + 0.3 + rng.gen_range(-0.3..0.3);
            pts.y.push(if s > 0.0 { 1.0 } else { -1.0 });
            pts.w.push(rng.gen_range(0.1..2.0));
            pts.z.extend(z);
        }
        let total: f64 = pts.w.iter().sum();
        pts.w.iter_mut().for_each(|w| *w /= total);
        pts
    }

    #[test]
    fn weighted_elastic_net_with_l1_zero_is_the_built_in_ridge() {
        // l1_ratio 0: penalty·½|θ|² with the loss ½ Σ w r², i.e. ridge = penalty
        let pts = points(2000, 4, 1);
        let ridge = 0.01;
        let Fitted::Linear { bias, theta } = fit_ridge(&pts, ridge).unwrap() else { panic!() };
        let en = ElasticNetRegressor::new(ElasticNetParams {
            penalty: ridge,
            l1_ratio: 0.0,
            tolerance: 1e-12,
            max_iter: 100_000,
        })
        .unwrap();
        let (b, t) = en.fit_weighted(&pts).unwrap();
        assert!((b - bias).abs() < 1e-6, "{b} vs {bias}");
        for (a, w) in t.iter().zip(&theta) {
            assert!((a - w).abs() < 1e-6, "{t:?} vs {theta:?}");
        }
    }

    #[test]
    fn lasso_zeroes_the_noise_features() {
        let pts = points(3000, 6, 2);
        let en =
            ElasticNetRegressor::new(ElasticNetParams { penalty: 0.05, l1_ratio: 1.0, ..Default::default() }).unwrap();
        let (_, t) = en.fit_weighted(&pts).unwrap();
        assert!(t[0] > 0.1 && t[1] < -0.05, "{t:?}");
        assert!(t[2..].iter().all(|&v| v.abs() < 0.02), "{t:?}");
    }

    #[test]
    fn generic_adapter_predicts_as_linfa_does() {
        let pts = points(500, 3, 3);
        let params = linfa_elasticnet::ElasticNet::<f64>::params().penalty(0.01);
        let r = LinfaRegressor::new("en", params.clone());
        let Fitted::Model(h) = r.fit(&pts, &LearchParams::default()).unwrap() else { panic!("a model") };
        let mut ours = vec![0.0; pts.len()];
        h.predict(&pts.z, 3, &mut ours);
        let ds = dataset(&pts);
        let direct = params.fit(&ds).unwrap();
        let want = direct.predict(ds.records());
        assert_eq!(ours, want.to_vec());
    }

    #[test]
    fn rejects_bad_elastic_net_params() {
        let field = |p: ElasticNetParams| ElasticNetRegressor::new(p).unwrap_err().field;
        assert_eq!(field(ElasticNetParams { penalty: 0.0, ..Default::default() }), "penalty");
        assert_eq!(field(ElasticNetParams { penalty: f64::NAN, ..Default::default() }), "penalty");
        assert_eq!(field(ElasticNetParams { l1_ratio: 1.5, ..Default::default() }), "l1_ratio");
        assert_eq!(field(ElasticNetParams { max_iter: 0, ..Default::default() }), "max_iter");
        assert_eq!(field(ElasticNetParams { tolerance: -1.0, ..Default::default() }), "tolerance");
    }

    #[test]
    fn table_errors_name_key_value_and_allowed() {
        let mut r = Registry::new();
        register(&mut r).unwrap();
        let t = r.table::<dyn LearchRegressor>(TABLE).unwrap();
        assert_eq!(t.kinds(), vec!["linfa-elasticnet"]);
        let spec = |s: &str| PluginSpec::from_table(toml::from_str(s).unwrap());
        match t.build(&spec("kind = 'linfa-elasticnet'\nl1_ratio = 2.0"), &r, "learner.regressor") {
            Err(ConfigError::InvalidValue { key, value, allowed }) => {
                assert_eq!(key, "learner.regressor.l1_ratio");
                assert_eq!(value, "2");
                assert!(allowed.contains('0') && allowed.contains('1'), "{allowed}");
            }
            Err(e) => panic!("{e:?}"),
            Ok(_) => panic!("accepted l1_ratio = 2"),
        }
        match t.build(&spec("kind = 'forest'"), &r, "learner.regressor") {
            Err(ConfigError::UnknownKind { key, kind, known, .. }) => {
                assert_eq!((key.as_str(), kind.as_str()), ("learner.regressor", "forest"));
                assert!(known.contains("linfa-elasticnet"), "{known}");
            }
            Err(e) => panic!("{e:?}"),
            Ok(_) => panic!("accepted kind = forest"),
        }
        assert!(matches!(
            t.build(&spec("kind = 'linfa-elasticnet'\ndepth = 3"), &r, "learner.regressor"),
            Err(ConfigError::Schema { .. })
        ));
        assert!(matches!(register(&mut r), Err(RegistryError::Duplicate { .. })));
    }

    #[test]
    fn regressors_are_send_and_sync() {
        fn check<T: Send + Sync>() {}
        check::<ElasticNetRegressor>();
        check::<LinfaRegressor<linfa_elasticnet::ElasticNetParams<f64>>>();
    }
}
