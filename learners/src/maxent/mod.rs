//! `maxent`: maximum-entropy inverse reinforcement learning of a costmap
//! (Ziebart, Maas, Bagnell & Dey, "Maximum Entropy Inverse Reinforcement
//! Learning", AAAI 2008, §3–4, Algorithm 1 "expected edge frequency
//! calculation"), on the same standardised features, edge costs and
//! planner as [`crate::learch`]: a second navigation learner behind the
//! same [`Learner`](alfd_framework::learner::Learner) seam.
//!
//! The model: paths ξ from a demonstration's start to its goal are
//! distributed as `P(ξ | θ) ∝ exp(−cost(ξ))` (eq. 4, a deterministic MDP),
//! with the planner's path cost `cost(ξ) = Σ_x N_ξ(x) c(x)` (each
//! 8-connected step of length s gives s/2 to both its cells) and the
//! log-linear costmap `c(x) = exp(θ · [z(x), 1])`, z the features
//! standardised over the map (as LEARCH's). The bias is learned: the cost
//! scale is the distribution's inverse temperature. We maximise the
//! likelihood of the demonstrations, i.e. minimise the mean
//!
//! ```text
//! NLL(θ) = (1/E) Σ_e [cost(ξ_e) + ln Z_e(θ)] + (l2/2) |θ_features|²
//! ∂NLL/∂θ = (1/E) Σ_e Σ_x (N_e(x) − E_θ[N(x)]) · c(x) · [z(x), 1] + l2 θ_features
//! ```
//!
//! empirical minus expected (cost-weighted) feature counts, eq. 6 with the
//! chain rule of the exponential. Each iteration:
//!
//! 1. for every distinct demonstration, in parallel, [`soft_visits`]: soft
//!    value iteration toward its goal (the backward pass, log-sum-exp about
//!    the smallest term so nothing underflows) and the forward pass from its
//!    start give `ln Z_e` and the expected visit weights `E[N(x)]`;
//! 2. the gradient above, summed cell by cell in demonstration order;
//! 3. one Adam step (Kingma & Ba 2015; β = 0.9, 0.999, ε = 1e-8) on θ, then
//!    `c = exp(clamp(θ · [z, 1], ln(initial_cost) ± max_log_cost))`.
//!
//! ## Choices beyond the paper
//! * The path distribution is over *walks* of at most K steps that end at
//!   the goal on first arrival, K = max(demonstration steps,
//!   ⌈horizon × Chebyshev distance⌉). Ziebart's Algorithm 1 runs the
//!   backward pass for a fixed number of iterations and then forwards with
//!   the stationary local action probabilities, which is exact only once the
//!   values converge; we keep every `V_k` and forward with the
//!   time-indexed probabilities, so the result is the exact distribution of
//!   the bounded-horizon model for any K. That is what the tests check
//!   against brute-force enumeration of every walk on 3×3 and 3×4 grids
//!   (to 1e-9). Walks cannot leave the window of cells with
//!   `cheb(s, x) + cheb(x, g) ≤ K`, so each pass runs over that window only;
//!   O(K × window) time and memory per demonstration (refused above
//!   [`MAX_TABLE`] entries: MaxEnt is for small and medium worlds).
//! * The planner (`view.planner`) plans on the learned costmap everywhere
//!   else (strategies, evaluation, the `training_cost_ratio_last`
//!   diagnostic): it is the hard-min limit of the soft DP, which has to be
//!   its own code because the [`Planner`](alfd_nav::planner::Planner) trait
//!   returns optimal paths, not sums over all of them.
//! * Cells whose log-cost is clamped, and nodata cells (walled as
//!   everywhere), take no gradient.
//! * `NavModel::encountered` lists, for every iteration and every training
//!   demonstration in order, the cells of its path and then the cells the
//!   distribution visits with expected weight at least ½ (index order).
//! * Distinct demonstrations are computed once and weighted by their
//!   multiplicity (bootstrap resamples repeat demonstrations).
//! * Diagnostics: `training_cost_ratio_first` / `_last` (as LEARCH's),
//!   `training_nll_first` / `_last` (penalised mean NLL in nats before the
//!   first and last step) and `iterations`.
//! * Deterministic: no random draws; parallel work is reduced in a fixed
//!   order, so results do not depend on the thread count.
//!
//! ```
//! use alfd_nav::prelude::*;
//! use alfd_nav::test_utils::{PlanningOracle, two_terrain_cost, two_terrain_scene};
//! use alfd_learners::maxent::{MaxEntCostmap, MaxEntParams};
//! let scene = two_terrain_scene(Shape::new(16, 16));
//! let oracle = PlanningOracle::new(two_terrain_cost(&scene));
//! let mut data = NavDataset::default();
//! let q = PathQuery::new(Cell::new(15, 0), Cell::new(15, 15));
//! data.push(q, oracle.answer(&q, &mut stream(0, "o", 0)).unwrap());
//! let learner = MaxEntCostmap::new(MaxEntParams { iterations: 20, ..Default::default() }).unwrap();
//! let model = learner.fit(&scene.view, &data, &mut stream(0, "fit", 0)).unwrap();
//! // the demonstration became more likely under the learned cost
//! let diag = |k: &str| model.diagnostics.iter().find(|(n, _)| n == k).map(|(_, v)| *v).unwrap();
//! assert!(diag("training_nll_last") < diag("training_nll_first"));
//! ```

#[expect(clippy::module_inception, reason = "the plugin's implementation file is named after the plugin")]
mod maxent;
mod params;

pub use maxent::{
    KIND, MAX_TABLE, MaxEntCostmap, MaxEntError, MaxEntReport, MaxEntState, SoftVisits, soft_visits, visit_weights,
};
pub use params::{MAX_LOG_COST, MaxEntParams};

use alfd_framework::error::{ConfigError, RegistryError};
use alfd_framework::registry::Registry;

/// Registers the `maxent` learner.
pub fn register(registry: &mut Registry) -> Result<(), RegistryError> {
    registry.domain_mut::<alfd_nav::Navigation>()?.learners.add(
        KIND,
        "Maximum-entropy IRL: log-linear costmap by soft value iteration and expected visitation (Adam)",
        |p: MaxEntParams, ctx| {
            let learner = MaxEntCostmap::new(p).map_err(|e| ConfigError::from_param(ctx.key, e))?;
            Ok(Box::new(learner))
        },
    )
}

#[cfg(test)]
mod tests;
