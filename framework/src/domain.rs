//! Domains: the types one family of experiments shares.
//!
//! A [`Domain`] names what a learner sees ([`Domain::View`]), what only the
//! teacher and the evaluation see ([`Domain::Truth`]), the questions asked
//! ([`Domain::Query`]) and their answers, the training set and the fitted
//! model. The experiment loop, the registry and every core trait are generic
//! over it, so navigation (`alfd_nav::Navigation`), manipulation skills
//! (`alfd_skill::Skill`) and a user's own domain run through the same code.
//! A domain registers itself with [`Registry::add_domain`].
//!
//! Keeping the truth in its own associated type is what keeps strategies
//! honest: a [`crate::query::QueryContext`] carries the view, the training set
//! and the learner's own model, and no field of it can reach the truth.

use crate::config::ExperimentConfig;
use crate::error::ConfigError;
use crate::registry::{DomainPlugins, Registry};
use crate::rng::StreamRng;
use rand::Rng;
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::fmt::Debug;

/// One family of experiments (navigation, skills).
pub trait Domain: Sized + Send + Sync + 'static {
    /// Name used in configs and reports (`navigation`, `skill`).
    const NAME: &'static str;
    /// Shared tools built once per run from the config (navigation: the planner).
    type Tools: Clone + Send + Sync + 'static;
    /// What learners and strategies may see of a world.
    type View: Send + Sync + 'static;
    /// The hidden truth of a world: only oracles and evaluators receive it.
    type Truth: Send + Sync + 'static;
    /// What a simulated oracle can hand to the evaluation (navigation: the
    /// true cost grid), so that metrics like regret need no back door.
    type Reference: Send + Sync + 'static;
    /// A question to the teacher (serialisable: runs save their training sets).
    type Query: Clone + Debug + Send + Sync + Serialize + DeserializeOwned + 'static;
    /// The teacher's answer.
    type Answer: Answer + Clone + Debug + Send + Sync + Serialize + DeserializeOwned + 'static;
    /// The training set.
    type Dataset: Dataset<Self>;
    /// A fitted model.
    type Model: Send + Sync + 'static;

    /// Builds the shared tools from a resolved config: its tool tables
    /// (declared with [`DomainPlugins::with_tool`]) are in `config.tools`,
    /// defaults filled in.
    fn tools(config: &ExperimentConfig, registry: &Registry) -> Result<Self::Tools, ConfigError>;

    /// This domain's part of a registry, for the generic loop, which runs
    /// only domains found in the registry.
    ///
    /// # Panics
    /// If the domain is not registered (the experiment entry points find
    /// the domain in the registry before they call this).
    fn plugins(registry: &Registry) -> &DomainPlugins<Self> {
        registry.domain::<Self>().unwrap_or_else(|| panic!("domain {} is not registered", Self::NAME))
    }

    /// Effort of the whole training set `data` that needs what the learner
    /// sees besides the answers (navigation: the demonstrated metres, from
    /// the cell size). The loop records an amount only when an
    /// `output.x_axis` axis reads it
    /// ([`crate::config::OutputConfig::wants_counter`]), so runs without
    /// such an axis write what they always wrote. Default: none.
    fn view_effort(_view: &Self::View, _data: &Self::Dataset) -> Effort {
        Effort::default()
    }

    /// A learner-visible number named `name` about `model` fitted to `data`
    /// (navigation: `training_cost_ratio`, or any of the learner's own
    /// diagnostics): what the `plateau` stopping rule watches
    /// ([`crate::stop`]). `Err`: the domain or model has no such number; the
    /// message lists the names it has. Default: no proxies.
    fn proxy(_view: &Self::View, _data: &Self::Dataset, _model: &Self::Model, name: &str) -> Result<f64, String> {
        Err(format!("the {} domain has no learner-visible proxy (asked for {name})", Self::NAME))
    }

    /// A vector summarising `model`'s predictions (navigation: the learned
    /// costmap; skills: the learned motion resampled), whose relative change
    /// between consecutive rounds the `stable-predictions` stopping rule
    /// watches ([`crate::stop::relative_change`]). Default: `None`, none.
    fn model_signature(_view: &Self::View, _model: &Self::Model) -> Option<Vec<f64>> {
        None
    }

    /// `n` queries drawn from what the learner sees, as a probe set whose
    /// scores the `max-score` stopping rule reads (navigation: random
    /// start–goal pairs). Default: none.
    fn probe_queries(_view: &Self::View, _n: usize, _rng: &mut StreamRng) -> Vec<Self::Query> {
        Vec::new()
    }
}

/// What answering a query cost the teacher, as named amounts that the loop
/// sums (`demonstrations`, `labels`, `demo_cells`, `demo_seconds`, ...).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Effort(pub Vec<(&'static str, f64)>);

impl Effort {
    /// Adds `other` to `self`, name by name, keeping first-seen order.
    pub fn add(&mut self, other: &Effort) {
        for &(k, v) in &other.0 {
            match self.0.iter_mut().find(|(n, _)| *n == k) {
                Some((_, acc)) => *acc += v,
                None => self.0.push((k, v)),
            }
        }
    }
}

/// An answer knows what it cost the teacher.
pub trait Answer {
    /// The teacher effort of this answer.
    fn effort(&self) -> Effort;
}

/// A training set: examples in the order they were added.
pub trait Dataset<D: Domain>: Clone + Default + Debug + Send + Sync + 'static {
    /// Adds one answered query.
    fn push(&mut self, query: D::Query, answer: D::Answer);
    /// Number of examples (what the learning curves put on the x axis).
    fn len(&self) -> usize;
    /// True when there is no example.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The examples at `indices`, in that order (repeats allowed).
    fn select(&self, indices: &[usize]) -> Self;
}

/// A bootstrap resample (with replacement) of `data`, of the same size.
pub fn bootstrap<D: Domain>(data: &D::Dataset, rng: &mut StreamRng) -> D::Dataset {
    let n = data.len();
    let idx: Vec<usize> = (0..n).map(|_| rng.gen_range(0..n)).collect();
    data.select(&idx)
}
