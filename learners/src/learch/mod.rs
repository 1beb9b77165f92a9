//! `learch`: LEARCH costmap learning (Ratliff, Silver & Bagnell, "Learning to
//! search: Functional gradient techniques for imitation learning",
//! Autonomous Robots 27(1), 2009, §4–5: the exponentiated functional gradient
//! of the maximum margin planning objective; Silver, Bagnell & Stentz use it
//! to learn costmaps from overhead data).
//!
//! The costmap is log-linear, `cost(x) = exp(f(F(x)))` with `f = f₀ + Σ_t η_t h_t`
//! and `f₀ = ln(initial_cost)` (the constant initial hypothesis). The
//! features F are standardised over the map (mean and standard deviation per
//! band). The objective is the loss-augmented margin
//!
//! ```text
//! R(cost) = Σ_e [ cost(P_e) − min_P cost_aug,e(P) ],   cost(P) = Σ_x N_P(x) cost(x)
//! ```
//!
//! where `N_P(x)` are the visit weights of path P (each 8-connected step of
//! length s gives s/2 to both of its cells, so that `Σ_x N_P(x) cost(x)` is
//! exactly the planner's path cost). Each iteration:
//!
//! 1. for every demonstration P_e, plan P*_e under the loss-augmented cost
//!    with `view.planner` (demonstrations in parallel, reduced in order);
//! 2. form the functional gradient `∂R/∂cost(x) = Σ_e N_e(x) − (1 − λ m_e(x)) N*_e(x)`,
//!    per cell; the regression targets are −sign(gradient): +1 (raise the
//!    cost) at cells of P*, −1 (lower it) at cells of P_e, with weight
//!    |gradient| (visit counts; cells on both paths net out);
//! 3. balance: the raise and lower weights are scaled to sum to ½ each, so a
//!    hypothesis cannot lower the objective by shifting the whole (scale-free
//!    for planning) cost up or down;
//! 4. fit `h_t`: weighted ridge regression on the standardised features and a
//!    bias (normal equations, faer Cholesky), or a small weighted regression
//!    tree (`regressor = "tree"`), or a plugin of the registry's `regressor`
//!    table (`regressor = { kind = "linfa-elasticnet" }`, a user's linfa
//!    regressor through [`LinfaRegressor`]; see [`LearchRegressor`]);
//! 5. `f ← clamp(f + η_t h_t, f₀ ± max_log_cost)` with `η_t = step / t^step_decay`.
//!
//! ## The loss, and why it is a fraction of the cost
//! The loss grows with the distance d from the demonstrated path:
//! `m_e(x) = min(1, d(x, P_e) / loss_radius)`, exactly (Euclidean distance
//! to the nearest path cell). Instead of subtracting an absolute loss
//! `cost − l`, which can go negative and needs a floor, we subtract a
//! fraction of the cell's cost: `cost_aug(x) = cost(x) · (1 − λ m(x))` with
//! `λ = loss_scale ∈ [0, 0.99]`. Then
//! * every planning cost is positive (at least `(1 − λ) · cost`) without a
//!   clamp; a floor would flatten the clamped cells, making the planned path
//!   — and so the gradient — blind to their cost differences there;
//! * it is an additive loss in log space, `ln cost_aug = f + ln(1 − λ m)`,
//!   the natural margin for a log-linear costmap whose scale drifts during
//!   learning: an absolute loss would be swamped where costs grew and would
//!   dominate where they shrank;
//! * the objective stays exactly differentiable where the plan is unique, and
//!   the gradient above (with its `(1 − λ m)` factor on P*) is its exact
//!   derivative, checked against finite differences in the tests;
//! * it is cheap: dividing by the constant `1 − λ` changes no optimal path,
//!   so the search plans on the learned cost with only the cells nearer
//!   than `loss_radius` raised by `(1 − λ m)/(1 − λ)`. A worker patches and
//!   restores those few cells in place ([`CostGrid::set_costs`](alfd_nav::grid::CostGrid::set_costs))
//!   instead of building a new grid per demonstration.
//!
//! ## Landmark lower bounds for the augmented searches
//! Every augmented cost is at least the learned cost cell by cell, so
//! landmark distance fields computed once per iteration on the learned cost
//! give admissible A* bounds (ALT, Goldberg & Harrelson 2005) for all of
//! that iteration's searches ([`Planner::plan_bounded`](alfd_nav::planner::Planner::plan_bounded);
//! [`Landmarks`](alfd_nav::planner::Landmarks), border cells). They are
//! used when `landmarks > 0`, the iteration has at least
//! `landmark_threshold × landmarks` distinct demonstrations (each field
//! costs about two plain pair searches) and the cost is not constant (the
//! initial hypothesis: its equal-cost paths would be broken differently
//! from the plain search, and the path enters the gradient). The results
//! are the same optimal costs; measured gains are modest (1.1–1.2× per fit
//! with 60 demonstrations on 1024²; see `docs/perf/learch.md`).
//!
//! ## Other choices beyond the paper
//! * Distinct demonstrations are planned once per iteration and weighted by
//!   their multiplicity (bootstrap resamples repeat demonstrations).
//! * If after balancing only one side has weight (every gradient cell asks
//!   to lower, say), the iteration takes no step: a uniform shift changes no
//!   plan.
//! * `NavModel::encountered` lists, for every iteration and every training
//!   demonstration in order, the cells of P_e and then of P* (with repeats):
//!   every cell whose features the regressor was shown.
//! * Diagnostics: `training_cost_ratio_first` / `_last` (mean of cost(P_e) ÷
//!   optimal cost under the initial and the learned cost),
//!   `training_objective_first` / `_last` (the objective normalised by
//!   Σ cost(P_e), at the first and last iteration) and `iterations`.
//! * LEARCH draws no random numbers; results are bit-identical whatever the
//!   number of threads (fixed chunking, ordered reductions, stable sorts).
//!
//! ```
//! use alfd_nav::prelude::*;
//! use alfd_nav::test_utils::{PlanningOracle, two_terrain_cost, two_terrain_scene};
//! use alfd_learners::learch::{LearchCostmap, LearchParams};
//! let scene = two_terrain_scene(Shape::new(16, 16));
//! let oracle = PlanningOracle::new(two_terrain_cost(&scene));
//! let mut data = NavDataset::default();
//! let q = PathQuery::new(Cell::new(15, 0), Cell::new(15, 15));
//! data.push(q, oracle.answer(&q, &mut stream(0, "o", 0)).unwrap());
//! let learner = LearchCostmap::new(LearchParams { iterations: 10, ..Default::default() }).unwrap();
//! let model = learner.fit(&scene.view, &data, &mut stream(0, "fit", 0)).unwrap();
//! // the road (column 5) became cheaper than the grass next to it
//! assert!(model.cost.get(Cell::new(10, 5)) < model.cost.get(Cell::new(10, 12)));
//! ```

#[expect(clippy::module_inception, reason = "the plugin's implementation file is named after the plugin")]
mod learch;
mod params;
pub mod regress;
mod regressors;
pub mod synth;

pub use learch::{IterationReport, KIND, LearchCostmap, LearchError, LearchState, mean_cost_ratio};
pub use params::{LearchParams, MAX_LOG_COST, MAX_LOSS_RADIUS, MAX_LOSS_SCALE, Regressor};
pub use regress::Hypothesis;
pub use regressors::{
    ELASTICNET_KIND, ElasticNetParams, ElasticNetRegressor, LearchRegressor, LinearRegressor, LinfaRegressor,
    TABLE as REGRESSOR_TABLE, TreeRegressor, dataset as regression_dataset,
};

use alfd_framework::error::{ConfigError, RegistryError};
use alfd_framework::registry::Registry;

/// Registers the `learch` learner and the `regressor` table it draws a
/// table-form regressor from (`linfa-elasticnet`).
pub fn register(registry: &mut Registry) -> Result<(), RegistryError> {
    regressors::register(registry)?;
    registry.domain_mut::<alfd_nav::Navigation>()?.learners.add_staged(
        KIND,
        "LEARCH: log-linear costmap by loss-augmented functional gradient descent (ridge, tree or a regressor table)",
        |p: LearchParams, ctx| {
            // a regressor table is prepared once with the learner's table
            let prepared = match &p.regressor {
                Regressor::Plugin(spec) => {
                    let key = ctx.key_of("regressor");
                    let table = ctx.registry.table::<dyn LearchRegressor>(REGRESSOR_TABLE).ok_or_else(|| {
                        ConfigError::InvalidValue {
                            key: key.clone(),
                            value: toml::Value::Table(spec.table().clone()).to_string(),
                            allowed: "`linear` or `tree` (this registry has no regressor table)".into(),
                        }
                    })?;
                    Some(table.prepare(spec, ctx.registry, &key)?)
                }
                Regressor::Linear | Regressor::Tree => None,
            };
            LearchCostmap::new(LearchParams { regressor: Regressor::Linear, ..p.clone() })
                .map_err(|e| ConfigError::from_param(ctx.key, e))?;
            Ok(Box::new(move |ctx: &alfd_framework::registry::BuildContext<'_>| {
                let learner = match &prepared {
                    Some(r) => LearchCostmap::with_regressor(p.clone(), std::sync::Arc::from(r.build(ctx.registry)?)),
                    None => LearchCostmap::new(p.clone()),
                };
                Ok(Box::new(learner.map_err(|e| ConfigError::from_param(ctx.key, e))?) as _)
            }))
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_framework::config::PluginSpec;

    #[test]
    fn registers_learch_with_defaults() {
        let mut r = Registry::new();
        r.add_domain(alfd_nav::Navigation::domain_plugins(Default::default(), "dijkstra")).unwrap();
        r.add_domain(alfd_skill::Skill::domain_plugins(Default::default())).unwrap();
        register(&mut r).unwrap();
        let entry = r.domain::<alfd_nav::Navigation>().unwrap().learners.get("learch").unwrap();
        assert_eq!(entry.defaults().get("iterations").and_then(|v| v.as_integer()), Some(30));
        let spec = PluginSpec::from_table(toml::from_str("kind = 'learch'\nregressor = 'tree'").unwrap());
        let l = r.domain::<alfd_nav::Navigation>().unwrap().learners.build(&spec, &r, "learner").unwrap();
        assert_eq!(l.name(), "learch");
        let bad = PluginSpec::from_table(toml::from_str("kind = 'learch'\nridge = -1.0").unwrap());
        assert!(matches!(
            r.domain::<alfd_nav::Navigation>().unwrap().learners.build(&bad, &r, "learner"),
            Err(ConfigError::InvalidValue { .. })
        ));
        assert!(matches!(register(&mut r), Err(RegistryError::Duplicate { .. })));
    }

    #[test]
    fn builds_learch_with_a_regressor_table() {
        let mut r = Registry::new();
        r.add_domain(alfd_nav::Navigation::domain_plugins(Default::default(), "dijkstra")).unwrap();
        register(&mut r).unwrap();
        let learners = &r.domain::<alfd_nav::Navigation>().unwrap().learners;
        let spec = |s: &str| PluginSpec::from_table(toml::from_str(s).unwrap());
        for text in [
            "kind = 'learch'\nregressor = { kind = 'linfa-elasticnet', l1_ratio = 0.2 }",
            "kind = 'learch'\nregressor = { kind = 'tree' }",
            "kind = 'learch'\nregressor = 'tree'",
            "kind = 'learch'",
        ] {
            let prepared = learners.prepare(&spec(text), &r, "learner").unwrap();
            assert_eq!(prepared.build(&r).unwrap().name(), "learch", "{text}");
            let table = prepared.spec().table();
            let regressor = table.get("regressor");
            if text.contains("linfa") {
                assert!(regressor.is_some_and(toml::Value::is_table), "{text}");
            } else if text.contains("tree") {
                // a built-in kind alone, as a table or a string, resolves to the same regressor
                let kind = regressor.and_then(|v| v.as_str().or_else(|| v.get("kind").and_then(toml::Value::as_str)));
                assert_eq!(kind, Some("tree"), "{text}: {regressor:?}");
            }
        }
        match learners.build(
            &spec("kind = 'learch'\nregressor = { kind = 'linfa-elasticnet', penalty = -1.0 }"),
            &r,
            "learner",
        ) {
            Err(ConfigError::InvalidValue { key, value, .. }) => {
                assert_eq!(key, "learner.regressor.penalty");
                assert_eq!(value, "-1");
            }
            Err(e) => panic!("{e:?}"),
            Ok(_) => panic!("accepted penalty = -1"),
        }
        assert!(matches!(
            learners.build(&spec("kind = 'learch'\nregressor = { kind = 'forest' }"), &r, "learner"),
            Err(ConfigError::UnknownKind { .. })
        ));
    }

    #[test]
    fn learner_is_send_sync() {
        fn check<T: Send + Sync>() {}
        check::<LearchCostmap>();
        check::<LearchParams>();
    }
}
