//! `alfd._alfd`: the native half of the `alfd` Python package.
//!
//! The Python wrapper (`python/alfd/__init__.py`) is the documented API; this
//! module gives it four things:
//!
//! * [`run`]: one experiment through the very code `alfd run` runs
//!   (`ExperimentConfig::load` / `parse`, then `experiment::run` with the
//!   built-in registry plus the plugins registered from Python), with the
//!   interpreter released while Rust works. An alfd error becomes
//!   `alfd.ConfigError` (what `alfd` exits with code 2 for) or
//!   `alfd.AlfdError` (code 1), with alfd's message unchanged.
//! * [`register_strategy`](plugins::register_strategy) / [`register_oracle`](plugins::register_oracle): a Python factory added to
//!   the navigation domain's strategy or oracle table under a name chosen in
//!   Python (see [`plugins`]), or to the skill domain's (see [`skill`]).
//! * what a Python plugin may look at (the terrain, the model), handed over
//!   as dicts of raw bytes and small functions that the wrapper turns into
//!   numpy arrays.
//! * `plugins_text`: `alfd plugins` for the registry Python runs with.
//!
//! **No PyO3 macros.** `#[pymodule]`, `#[pyfunction]` and `#[pyclass]` come
//! from PyO3's proc macros, which need `syn`'s `extra-traits` and
//! `visit-mut` features; the workspace's `syn` has neither, so with the
//! macros this crate would rebuild every proc macro and everything above
//! them (the whole dependency tree, not only PyO3). The functions here are
//! closures made with `PyCFunction::new_closure`, and the module's entry
//! point is written out (`entry`), so the build reuses the workspace's
//! release artifacts.

// The crate has no public Rust API (Python is its user): its docs are those
// of its private items, built with `cargo doc --document-private-items`.
#![allow(
    rustdoc::private_intra_doc_links,
    reason = "the crate docs link the private functions they describe; see above"
)]

mod plugins;
mod skill;

use alfd_framework::config::ExperimentConfig;
use alfd_framework::error::{ConfigError as AlfdConfigError, Error};
use alfd_framework::experiment::{self, RunOptions};
use alfd_framework::suite::Suite;
use pyo3::IntoPyObjectExt;
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyCFunction, PyDict, PyTuple};
use std::ffi::CStr;
use std::path::PathBuf;

create_exception!(alfd, AlfdError, PyException, "An alfd error (what `alfd` exits with code 1 for).");
create_exception!(alfd, ConfigError, AlfdError, "A config or usage error (what `alfd` exits with code 2 for).");

/// `error` as the Python exception of its exit code, with alfd's message;
/// the Python exception a plugin raised on the way, if any, as its cause.
fn to_py(py: Python<'_>, error: &Error) -> PyErr {
    let message = error.to_string();
    let err = if error.exit_code() == 2 { ConfigError::new_err(message) } else { AlfdError::new_err(message) };
    if let Some(cause) = plugins::take_python_error() {
        err.set_cause(py, Some(cause));
    }
    err
}

/// Where a config comes from.
enum Source {
    /// A file, as `alfd run PATH` reads it.
    Path(PathBuf),
    /// TOML text.
    Text(String),
}

/// The experiment config, with `overrides` applied as `alfd run --set`
/// applies them. A config string must name itself (`name = "..."`): there
/// is no file name to take it from.
fn load(source: &Source, overrides: &[String]) -> Result<ExperimentConfig, Error> {
    let suite = match source {
        Source::Path(p) => Suite::load(p, overrides)?.map(|s| s.name),
        Source::Text(t) => Suite::parse(t, "<config string>", "experiment", overrides)?.map(|s| s.name),
    };
    if let Some(name) = suite {
        return Err(AlfdConfigError::Usage(format!(
            "the config is the suite {name} ([[suite]] tables): alfd.run runs one experiment; run the suite \
             with `alfd run`, or each member's config with alfd.run"
        ))
        .into());
    }
    match source {
        Source::Path(p) => Ok(ExperimentConfig::load(p, overrides)?),
        Source::Text(t) => {
            let cfg = ExperimentConfig::parse(t, "<config string>", overrides)?;
            if cfg.name.is_empty() {
                return Err(AlfdConfigError::InvalidValue {
                    key: "name".into(),
                    value: "nothing".into(),
                    allowed: "a run name (letters, digits, `-`, `_`), given in a config string: it has no file \
                              name to take one from"
                        .into(),
                }
                .into());
            }
            Ok(cfg)
        }
    }
}

/// The `i`-th positional argument.
fn arg<'py>(args: &Bound<'py, PyTuple>, i: usize) -> PyResult<Bound<'py, PyAny>> {
    args.get_item(i)
}

/// `--scale NAME` as the first override, as `alfd run` puts it.
fn with_scale(scale: Option<String>, mut set: Vec<String>) -> Vec<String> {
    if let Some(s) = scale {
        set.insert(0, format!("scale=\"{s}\""));
    }
    set
}

/// `run(config, is_text, seed, scale, set, out, force, resume)`: one
/// experiment; returns a dict of its run folder, summary and measurements
/// (`arm`, `repetition`, `round`, `examples`, `metric`, `value`: one list
/// each, in the order of `metrics.csv`).
///
/// `config` is a path, or TOML text when `is_text`. `seed`, `scale`, `set`,
/// `out`, `force` and `resume` are `alfd run`'s options; `out` (None)
/// defaults to `runs/<name>` like the command line's.
fn run(py: Python<'_>, args: &Bound<'_, PyTuple>) -> PyResult<Py<PyAny>> {
    let config: String = arg(args, 0)?.extract()?;
    let is_text: bool = arg(args, 1)?.extract()?;
    let seed: Option<u64> = arg(args, 2)?.extract()?;
    let scale: Option<String> = arg(args, 3)?.extract()?;
    let mut set = with_scale(scale, arg(args, 4)?.extract()?);
    let out: Option<PathBuf> = arg(args, 5)?.extract()?;
    let force: bool = arg(args, 6)?.extract()?;
    let resume: bool = arg(args, 7)?.extract()?;
    // the same order as `alfd run`: the scale first, the seed last
    if let Some(s) = seed {
        set.push(format!("seed={s}"));
    }
    let source = if is_text { Source::Text(config) } else { Source::Path(PathBuf::from(config)) };
    let registry = plugins::registry().map_err(|e| to_py(py, &e))?;
    plugins::take_python_error();
    let outcome = py
        .detach(|| {
            let cfg = load(&source, &set)?;
            let out = out.unwrap_or_else(|| PathBuf::from("runs").join(&cfg.name));
            experiment::run(&cfg, &registry, &RunOptions { out, force, resume, progress: false })
        })
        .map_err(|e| to_py(py, &e))?;
    let m = &outcome.measurements;
    let d = PyDict::new(py);
    d.set_item("dir", outcome.dir.display().to_string())?;
    d.set_item("summary", &outcome.summary)?;
    d.set_item("resumed", outcome.resumed)?;
    d.set_item("arm", m.iter().map(|r| r.arm.as_str()).collect::<Vec<_>>())?;
    d.set_item("repetition", m.iter().map(|r| r.repetition).collect::<Vec<_>>())?;
    d.set_item("round", m.iter().map(|r| r.round).collect::<Vec<_>>())?;
    d.set_item("examples", m.iter().map(|r| r.examples).collect::<Vec<_>>())?;
    d.set_item("metric", m.iter().map(|r| r.metric.as_str()).collect::<Vec<_>>())?;
    d.set_item("value", m.iter().map(|r| r.value).collect::<Vec<_>>())?;
    d.into_py_any(py)
}

/// `validate(config, is_text, scale, set)`: checks a config against the
/// registry (with the Python plugins) and returns it as TOML with every
/// default filled in, as `alfd validate` prints it.
fn validate(py: Python<'_>, args: &Bound<'_, PyTuple>) -> PyResult<Py<PyAny>> {
    let config: String = arg(args, 0)?.extract()?;
    let is_text: bool = arg(args, 1)?.extract()?;
    let set = with_scale(arg(args, 2)?.extract()?, arg(args, 3)?.extract()?);
    let source = if is_text { Source::Text(config) } else { Source::Path(PathBuf::from(config)) };
    let registry = plugins::registry().map_err(|e| to_py(py, &e))?;
    plugins::take_python_error();
    let text = py
        .detach(|| {
            let cfg = load(&source, &set)?;
            let resolved = experiment::validate(&cfg, &registry)?;
            toml::to_string(&resolved.config)
                .map_err(|e| Error::from(AlfdConfigError::Usage(format!("cannot print config: {e}"))))
        })
        .map_err(|e| to_py(py, &e))?;
    text.into_py_any(py)
}

/// `plugins_text()`: `alfd plugins` for the registry `run` uses: the
/// built-in plugins and those registered from Python.
fn plugins_text(py: Python<'_>, _args: &Bound<'_, PyTuple>) -> PyResult<Py<PyAny>> {
    let registry = plugins::registry().map_err(|e| to_py(py, &e))?;
    alfd::cli::plugins_text(&registry).into_py_any(py)
}

/// A module function of positional arguments.
pub(crate) type Function = fn(Python<'_>, &Bound<'_, PyTuple>) -> PyResult<Py<PyAny>>;

/// `f` as a Python function named `name`.
pub(crate) fn function<'py>(py: Python<'py>, name: &'static CStr, f: Function) -> PyResult<Bound<'py, PyCFunction>> {
    PyCFunction::new_closure(py, Some(name), None, move |args, _kwargs| f(args.py(), args))
}

/// Fills the module: its exceptions and functions.
fn fill(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("AlfdError", py.get_type::<AlfdError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    let functions: [(&'static CStr, Function); 7] = [
        (c"run", run),
        (c"validate", validate),
        (c"plugins_text", plugins_text),
        (c"register_strategy", plugins::register_strategy),
        (c"register_oracle", plugins::register_oracle),
        (c"unregister", plugins::unregister),
        (c"registered", plugins::registered),
    ];
    for (name, f) in functions {
        m.add(name.to_str().expect("the names above are ASCII"), function(py, name, f)?)?;
    }
    Ok(())
}

/// The entry point Python calls when it imports `alfd._alfd`.
#[expect(unsafe_code, reason = "a C entry point found by name, and the module definition Python keeps a pointer to")]
mod entry {
    use pyo3::ffi;
    use pyo3::prelude::*;
    use pyo3::types::PyModule;

    static mut DEF: ffi::PyModuleDef = ffi::PyModuleDef {
        m_base: ffi::PyModuleDef_HEAD_INIT,
        m_name: c"alfd._alfd".as_ptr(),
        m_doc: c"The native half of the alfd package (see alfd/__init__.py).".as_ptr(),
        // no per-module state; one instance per process
        m_size: -1,
        m_methods: std::ptr::null_mut(),
        m_slots: std::ptr::null_mut(),
        m_traverse: None,
        m_clear: None,
        m_free: None,
    };

    /// Creates and fills the module (single-phase initialisation).
    #[unsafe(no_mangle)]
    pub extern "C" fn PyInit__alfd() -> *mut ffi::PyObject {
        // SAFETY: Python calls this with the interpreter attached; DEF lives
        // for the whole process and only Python touches it after this call.
        let raw = unsafe { ffi::PyModule_Create(&raw mut DEF) };
        if raw.is_null() {
            return raw;
        }
        Python::attach(|py| {
            // SAFETY: `raw` is a new, non-null, owned reference to a module.
            let module = unsafe { Bound::from_owned_ptr(py, raw) };
            let filled = module.cast::<PyModule>().map_err(PyErr::from).and_then(super::fill);
            match filled {
                Ok(()) => module.into_ptr(),
                Err(e) => {
                    e.restore(py);
                    std::ptr::null_mut()
                }
            }
        })
    }
}
