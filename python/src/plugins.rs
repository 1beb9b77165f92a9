//! Python plugins in alfd's registry: navigation query strategies and
//! oracles (this module), and those of the skill domain ([`crate::skill`]).
//!
//! **The seams.** A Python strategy rates candidates and nothing else: it is
//! the `score` of a [`PoolScore`], and [`Pool`] draws the candidates (keys
//! `candidates`, `starts`, `min_separation`, `selection`), applies the
//! selection rule and returns the chosen queries, exactly as for `novelty`,
//! `qbb` and `examples/custom_strategy.rs`. So the Rust loop keeps the
//! candidate draws, the choice, the query counting and the logging, and a
//! Python strategy can only change *which* candidates win. A Python oracle
//! is an [`OracleFactory`]: called once per world with its terrain, it
//! returns an object whose answer to each start/goal pair is a path,
//! checked like a file-exchange answer (in the grid, from the start to the
//! goal, 8-connected steps) before the loop takes it.
//!
//! **Randomness.** Each call hands Python a seed (a `u64`) drawn from the
//! named ChaCha stream alfd passes that call: the arm's selection stream
//! for `score` (drawn after the candidates, before the choice), the
//! answer's own stream for an oracle. A plugin that draws only from
//! `numpy.random.default_rng(seed)` is as reproducible as a Rust one: the
//! same config and seed give the same files.
//!
//! **Names.** A registry kind is a `&'static str`, and a name chosen in
//! Python is known only at run time: each distinct name (and summary) is
//! leaked once, a few bytes per registration for the life of the process.
//!
//! **Threads.** Arms run in parallel on Rust threads with the interpreter
//! released; each call into Python attaches to it, so Python code runs one
//! call at a time. The factory is called once per arm and repetition, so a
//! strategy object never sees another arm's rounds.

use alfd_framework::config::PluginSpec;
use alfd_framework::domain::Domain;
use alfd_framework::error::{ConfigError, Error, PluginError, RegistryError};
use alfd_framework::oracle::{Oracle, OracleFactory};
use alfd_framework::params::{ParamDocs, Params};
use alfd_framework::registry::Registry;
use alfd_framework::world::Scene;
use alfd_nav::grid::Shape;
use alfd_nav::prelude::*;
use alfd_strategies::candidates::Candidates;
use alfd_strategies::pool::{Pool, PoolScore};
use pyo3::IntoPyObjectExt;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyCFunction, PyDict, PyTuple};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::sync::{Arc, Mutex, MutexGuard};

/// Which table a Python plugin goes into.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Strategy,
    Oracle,
}

impl Role {
    fn word(self) -> &'static str {
        match self {
            Role::Strategy => "strategy",
            Role::Oracle => "oracle",
        }
    }
}

/// Which domain a Python plugin belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum PyDomain {
    Navigation,
    Skill,
}

impl PyDomain {
    fn word(self) -> &'static str {
        match self {
            PyDomain::Navigation => "navigation",
            PyDomain::Skill => "skill",
        }
    }

    fn parse(word: &str) -> PyResult<Self> {
        match word {
            "navigation" => Ok(PyDomain::Navigation),
            "skill" => Ok(PyDomain::Skill),
            other => Err(PyValueError::new_err(format!("domain must be \"navigation\" or \"skill\", got {other:?}"))),
        }
    }
}

/// A plugin registered from Python.
struct Registered {
    role: Role,
    domain: PyDomain,
    kind: &'static str,
    summary: &'static str,
    /// The wrapper's factory: called with no arguments (strategy) or with
    /// the world's terrain dict (oracle), it returns the plugin object.
    factory: Arc<Py<PyAny>>,
}

static REGISTERED: Mutex<Vec<Registered>> = Mutex::new(Vec::new());
static NAMES: Mutex<BTreeSet<&'static str>> = Mutex::new(BTreeSet::new());
/// The Python exception behind the last plugin failure (the cause of the
/// exception `run` raises).
static LAST_ERROR: Mutex<Option<PyErr>> = Mutex::new(None);

/// The lock of `m`; a panic elsewhere while holding it leaves plain data
/// (a list, a set, an optional error) that is still whole.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// `text` for the life of the process, leaked once per distinct text.
fn leak(text: &str) -> &'static str {
    let mut names = lock(&NAMES);
    if let Some(&s) = names.get(text) {
        return s;
    }
    let s: &'static str = Box::leak(text.to_owned().into_boxed_str());
    names.insert(s);
    s
}

/// The Python exception behind the last plugin failure, taken.
pub fn take_python_error() -> Option<PyErr> {
    lock(&LAST_ERROR).take()
}

/// A plugin error for a Python exception raised by `kind`'s `what`; the
/// exception is kept as the cause of the error `run` raises.
pub(crate) fn python_failure(kind: &str, what: &str, err: PyErr) -> PluginError {
    let message = format!("Python {what} raised {err}");
    *lock(&LAST_ERROR) = Some(err);
    PluginError::failed(kind, message)
}

/// The built-in registry plus every plugin registered from Python.
pub fn registry() -> Result<Registry, Error> {
    let usage = |e: RegistryError| Error::from(ConfigError::Usage(e.to_string()));
    let mut registry = alfd::builtin_registry().map_err(usage)?;
    for p in lock(&REGISTERED).iter() {
        add(&mut registry, p).map_err(usage)?;
    }
    Ok(registry)
}

/// Adds `p` to its domain's table of `registry`.
fn add(registry: &mut Registry, p: &Registered) -> Result<(), RegistryError> {
    let (kind, factory) = (p.kind, Arc::clone(&p.factory));
    if p.domain == PyDomain::Skill {
        let skill = registry.domain_mut::<alfd_skill::Skill>()?;
        return match p.role {
            Role::Strategy => crate::skill::add_strategy(skill, kind, p.summary, factory),
            Role::Oracle => crate::skill::add_oracle(skill, kind, p.summary, factory),
        };
    }
    let nav = registry.domain_mut::<Navigation>()?;
    match p.role {
        Role::Strategy => nav.strategies.add(kind, p.summary, move |c: Candidates, ctx| {
            let obj = Python::attach(|py| factory.call0(py)).map_err(|e| ConfigError::Schema {
                key: ctx.key.into(),
                message: format!("the Python factory of strategy kind \"{kind}\" raised {e}"),
            })?;
            let pool = Pool::new(c, PyScore { kind, obj }).map_err(|e| ConfigError::from_param(ctx.key, e))?;
            Ok(Box::new(pool))
        }),
        Role::Oracle => nav.oracles.add(kind, p.summary, move |params: PyOracleParams, ctx| {
            let reference = match &params.reference {
                Some(spec) => Some(Navigation::plugins(ctx.registry).oracles.build(
                    spec,
                    ctx.registry,
                    &ctx.key_of("reference"),
                )?),
                None => None,
            };
            Ok(Box::new(PyOracleFactory { kind, factory: Arc::clone(&factory), reference }))
        }),
    }
}

/// Registers (or replaces) `kind` in `role`'s table of `domain`; refused,
/// naming the reason, when the registry does not take it (a built-in kind,
/// a name that is not kebab-case).
fn register(role: Role, domain: PyDomain, kind: &str, summary: &str, factory: Py<PyAny>) -> PyResult<()> {
    let entry = Registered { role, domain, kind: leak(kind), summary: leak(summary), factory: Arc::new(factory) };
    let mut all = lock(&REGISTERED);
    let before = all.iter().position(|p| p.role == role && p.domain == domain && p.kind == kind).map(|i| all.remove(i));
    all.push(entry);
    drop(all);
    if let Err(e) = registry() {
        let mut all = lock(&REGISTERED);
        all.pop();
        all.extend(before);
        return Err(crate::ConfigError::new_err(format!(
            "cannot register the Python {} {} \"{kind}\": {e}",
            domain.word(),
            role.word()
        )));
    }
    Ok(())
}

/// `register_strategy(kind, summary, factory, domain)`: a query strategy
/// of `domain` ("navigation" or "skill"); `factory()` returns an object
/// with `_alfd_score(candidates: bytes, terrain: dict, model: dict) ->
/// list[float]` (navigation) or `_alfd_score_skill(candidates: list[dict],
/// view: dict) -> list[float]` (skill), the wrapper's adapters around the
/// user's `score`.
pub fn register_strategy(_py: Python<'_>, args: &Bound<'_, PyTuple>) -> PyResult<Py<PyAny>> {
    let (kind, summary): (String, String) = (args.get_item(0)?.extract()?, args.get_item(1)?.extract()?);
    let domain = PyDomain::parse(&args.get_item(3)?.extract::<String>()?)?;
    register(Role::Strategy, domain, &kind, &summary, args.get_item(2)?.unbind())?;
    Ok(args.py().None())
}

/// `register_oracle(kind, summary, factory, domain)`: an oracle of
/// `domain`; `factory(world: dict)` returns an object with
/// `_alfd_answer(start: tuple, goal: tuple, seed: int) -> list[tuple]`
/// (navigation) or `_alfd_answer_skill(query: dict, seed: int) ->
/// ("label", bool) | ("trajectory", times, samples)` (skill).
pub fn register_oracle(_py: Python<'_>, args: &Bound<'_, PyTuple>) -> PyResult<Py<PyAny>> {
    let (kind, summary): (String, String) = (args.get_item(0)?.extract()?, args.get_item(1)?.extract()?);
    let domain = PyDomain::parse(&args.get_item(3)?.extract::<String>()?)?;
    register(Role::Oracle, domain, &kind, &summary, args.get_item(2)?.unbind())?;
    Ok(args.py().None())
}

/// `unregister(role, kind, domain)`: removes a plugin registered from
/// Python (of any domain when `domain` is None); true if there was one.
pub fn unregister(py: Python<'_>, args: &Bound<'_, PyTuple>) -> PyResult<Py<PyAny>> {
    let role: String = args.get_item(0)?.extract()?;
    let kind: String = args.get_item(1)?.extract()?;
    let domain = args.get_item(2)?.extract::<Option<String>>()?.map(|d| PyDomain::parse(&d)).transpose()?;
    let role = match role.as_str() {
        "strategy" => Role::Strategy,
        "oracle" => Role::Oracle,
        other => return Err(PyValueError::new_err(format!("role must be \"strategy\" or \"oracle\", got {other:?}"))),
    };
    let mut all = lock(&REGISTERED);
    let n = all.len();
    all.retain(|p| !(p.role == role && p.kind == kind && domain.is_none_or(|d| d == p.domain)));
    (all.len() < n).into_py_any(py)
}

/// `registered()`: the plugins registered from Python, `(role, kind,
/// domain)` triples in registration order.
pub fn registered(py: Python<'_>, _args: &Bound<'_, PyTuple>) -> PyResult<Py<PyAny>> {
    lock(&REGISTERED).iter().map(|p| (p.role.word(), p.kind, p.domain.word())).collect::<Vec<_>>().into_py_any(py)
}

/// `values` as native-endian bytes.
pub(crate) fn ne_bytes<T: Copy, const N: usize>(values: &[T], to: impl Fn(T) -> [u8; N]) -> Vec<u8> {
    values.iter().flat_map(|&v| to(v)).collect()
}

/// float64 native-endian bytes of `cost`.
fn cost_bytes<'py>(py: Python<'py>, cost: &CostGrid) -> Bound<'py, PyBytes> {
    PyBytes::new(py, &ne_bytes(cost.as_slice(), f64::to_ne_bytes))
}

/// What a strategy reads about the model this round, for the wrapper's
/// `View`: `round`, `seed` (drawn from the arm's selection stream for this
/// call), `cost` and `initial_cost` (float64 row-major bytes) and
/// `demonstrations` (the training set's paths, `(row, col)` cells each).
fn model_dict<'py>(py: Python<'py>, ctx: &QueryContext<'_, Navigation>, seed: u64) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("round", ctx.round)?;
    d.set_item("seed", seed)?;
    d.set_item("cost", cost_bytes(py, &ctx.model.cost))?;
    d.set_item("initial_cost", cost_bytes(py, &ctx.model.initial))?;
    let demos: Vec<Vec<(u32, u32)>> =
        ctx.data.demos.iter().map(|d| d.path.iter().map(|c| (c.row, c.col)).collect()).collect();
    d.set_item("demonstrations", demos)?;
    Ok(d)
}

/// The world as a Python plugin sees it, for the wrapper's `World`:
/// `shape`, `cell_size_m`, `band_names`, `features()` (float32 bytes, rows
/// × cols × bands in C order, made when called), `true_cost` (float64
/// bytes of the reference oracle's true cost, or None) and `plan(queries,
/// cost)` (see [`plan`]).
fn terrain_dict<'py>(py: Python<'py>, view: &NavView, true_cost: Option<&CostGrid>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let shape = view.shape();
    d.set_item("shape", (shape.rows, shape.cols))?;
    d.set_item("cell_size_m", view.cell_size_m)?;
    d.set_item("band_names", view.features.names().to_vec())?;
    d.set_item("true_cost", true_cost.map(|c| cost_bytes(py, c)))?;
    let features = Arc::clone(&view.features);
    let get = PyCFunction::new_closure(py, Some(c"features"), None, move |args, _kw| -> PyResult<Py<PyAny>> {
        PyBytes::new(args.py(), &ne_bytes(features.as_slice(), f32::to_ne_bytes)).into_py_any(args.py())
    })?;
    d.set_item("features", get)?;
    let planner = Arc::clone(&view.planner);
    let plan = PyCFunction::new_closure(py, Some(c"plan"), None, move |args, _kw| -> PyResult<Py<PyAny>> {
        plan(args, shape, &planner)
    })?;
    d.set_item("plan", plan)?;
    Ok(d)
}

/// A planned path for Python: its `(row, col)` cells and its cost; None where no path exists.
type PlannedPath = Option<(Vec<(u32, u32)>, f64)>;

/// `plan(queries, cost)`: optimal paths of `queries` (`(start_row,
/// start_col, goal_row, goal_col)` each) under `cost` (float64 row-major
/// bytes, every value finite and > 0) with the world's planner: a list of
/// `(cells, path cost)`, None where no path exists. Planned with the
/// interpreter released.
fn plan(args: &Bound<'_, PyTuple>, shape: Shape, planner: &Arc<dyn Planner>) -> PyResult<Py<PyAny>> {
    let py = args.py();
    let queries: Vec<(u32, u32, u32, u32)> = args.get_item(0)?.extract()?;
    let cost = args.get_item(1)?;
    let cost = cost.cast::<PyBytes>().map_err(PyErr::from)?.as_bytes();
    if cost.len() != 8 * shape.len() {
        return Err(PyValueError::new_err(format!(
            "cost must hold {} x {} float64 values, got {} bytes",
            shape.rows,
            shape.cols,
            cost.len()
        )));
    }
    let values: Vec<f64> =
        cost.chunks_exact(8).map(|b| f64::from_ne_bytes(b.try_into().expect("chunks of 8 bytes"))).collect();
    let grid = CostGrid::new(shape, values).map_err(|e| PyValueError::new_err(format!("cost: {e}")))?;
    let mut pairs = Vec::with_capacity(queries.len());
    for (i, &(sr, sc, gr, gc)) in queries.iter().enumerate() {
        let q = PathQuery::new(Cell::new(sr, sc), Cell::new(gr, gc));
        if !shape.contains(q.start) || !shape.contains(q.goal) {
            return Err(PyValueError::new_err(format!(
                "query {i} ({sr}, {sc}) -> ({gr}, {gc}) leaves the {} x {} grid",
                shape.rows, shape.cols
            )));
        }
        pairs.push(q);
    }
    let plans = py.detach(|| planner.plan_many(&grid, &pairs));
    let plans: Vec<PlannedPath> =
        plans.into_iter().map(|p| p.map(|p| (p.path.iter().map(|c| (c.row, c.col)).collect(), p.cost))).collect();
    plans.into_py_any(py)
}

/// The [`PoolScore`] of a Python strategy object.
struct PyScore {
    kind: &'static str,
    obj: Py<PyAny>,
}

impl PoolScore for PyScore {
    fn name(&self) -> &'static str {
        self.kind
    }

    fn score(
        &mut self,
        ctx: &QueryContext<'_, Navigation>,
        pool: &[PathQuery],
        rng: &mut StreamRng,
    ) -> Result<Vec<f64>, PluginError> {
        let seed: u64 = rng.r#gen();
        let flat: Vec<i64> =
            pool.iter().flat_map(|q| [q.start.row, q.start.col, q.goal.row, q.goal.col]).map(i64::from).collect();
        let candidates = ne_bytes(&flat, i64::to_ne_bytes);
        Python::attach(|py| -> PyResult<Vec<f64>> {
            let args = (PyBytes::new(py, &candidates), terrain_dict(py, ctx.view, None)?, model_dict(py, ctx, seed)?);
            self.obj.bind(py).call_method1("_alfd_score", args)?.extract()
        })
        .map_err(|e| python_failure(self.kind, "score", e))
    }
}

/// Parameters of a Python oracle.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PyOracleParams {
    /// A simulated oracle whose truth the Python oracle sees and the metrics use.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference: Option<PluginSpec>,
}

// Written out by hand: `params!` takes no serde field attributes, and
// `reference` must stay out of the recorded config while unset.
impl ParamDocs for PyOracleParams {
    const DOCS: &'static [(&'static str, &'static str)] = &[(
        "reference",
        "optional simulated oracle table (e.g. { kind = \"optimal-expert\" }): its true cost is handed to the \
         Python oracle (World.true_cost) and used by the metrics; its answers are never asked for",
    )];
}

impl Params for PyOracleParams {}

/// Builds a Python oracle per world.
struct PyOracleFactory {
    kind: &'static str,
    factory: Arc<Py<PyAny>>,
    reference: Option<Box<dyn OracleFactory<Navigation>>>,
}

impl OracleFactory<Navigation> for PyOracleFactory {
    fn make(&self, scene: &Scene<Navigation>) -> Result<Box<dyn Oracle<Navigation>>, Error> {
        let reference = self.reference.as_ref().map(|f| f.make(scene)).transpose()?;
        let true_cost = reference.as_ref().and_then(|o| o.reference());
        let obj = Python::attach(|py| self.factory.call1(py, (terrain_dict(py, &scene.view, true_cost)?,)))
            .map_err(|e| python_failure(self.kind, "oracle factory", e))?;
        Ok(Box::new(PyOracle { kind: self.kind, obj, shape: scene.view.shape(), reference }))
    }
}

/// A Python oracle object of one world.
struct PyOracle {
    kind: &'static str,
    obj: Py<PyAny>,
    shape: Shape,
    reference: Option<Box<dyn Oracle<Navigation>>>,
}

impl Oracle<Navigation> for PyOracle {
    fn name(&self) -> &'static str {
        self.kind
    }

    fn answer(&self, query: &PathQuery, rng: &mut StreamRng) -> Result<Demonstration, PluginError> {
        let seed: u64 = rng.r#gen();
        let (s, g) = (query.start, query.goal);
        let cells: Vec<(u32, u32)> = Python::attach(|py| {
            self.obj.bind(py).call_method1("_alfd_answer", ((s.row, s.col), (g.row, g.col), seed))?.extract()
        })
        .map_err(|e| python_failure(self.kind, "answer", e))?;
        let path: Vec<Cell> = cells.into_iter().map(|(r, c)| Cell::new(r, c)).collect();
        alfd_teach::file_exchange::check_path(query, self.shape, &path).map_err(|m| {
            PluginError::failed(
                self.kind,
                format!("the path answering ({}, {}) -> ({}, {}) {m}", s.row, s.col, g.row, g.col),
            )
        })?;
        Ok(Demonstration { query: *query, path })
    }

    fn reference(&self) -> Option<&CostGrid> {
        self.reference.as_ref().and_then(|o| o.reference())
    }

    /// Answers come from Python code, outside the config and the seed's
    /// reach: the loop records them in `answers.jsonl`, so `replay`
    /// reproduces the run without Python.
    fn external(&self) -> bool {
        true
    }
}
