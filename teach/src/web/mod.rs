//! `web-teacher`: a person answers the run's questions at a page in their browser.
//!
//! With `[oracle] kind = "web-teacher"`, the first world of `alfd run`
//! starts a small HTTP server (one per process, on its own thread) and
//! prints the page's URL, with the run's token, to stderr:
//!
//! ```text
//! alfd web-teacher: open http://127.0.0.1:40123/?token=5f0c…
//! ```
//!
//! Each question then waits on the page until the teacher answers it; the
//! experiment loop is the one every oracle has.
//!
//! * **Navigation** ([`nav`]): the world's imagery (the RGB composite of its
//!   feature bands, [`alfd_nav::NavView::rgb_composite`]; never the hidden
//!   cost), with zoom and pan, the start and goal marked. The teacher clicks
//!   waypoints; the server rasterises start → waypoints → goal into an
//!   8-connected grid path (Bresenham, diagonal steps) and the page shows it
//!   before it is sent; undo, clear, submit. In draw mode the teacher drags
//!   freehand instead, and the server snaps the trace to start and goal,
//!   joins it with the same lines and cuts its loops ([`nav::trace_path`]).
//! * **Skill** ([`skill`]): a label query shows the executed segment's joint
//!   curves on a canvas with the segment's bounds and a playback slider, and
//!   asks yes / no; a demonstration or correction query takes a CSV in the
//!   recorded format (`t,<name>,…`, [`alfd_worlds::skill::recorded`]); for
//!   2-D writing tasks a correction can also be drawn on a pad over the
//!   executed segment, and the server resamples the pen's samples at the
//!   skill's rate into that same CSV ([`skill::stroke_csv`]).
//!
//! The teacher's time for each answer (from the page first showing the
//! question to the accepted answer, in milliseconds) is the answer's
//! `teacher_seconds`: it goes into the training set's effort (metrics.csv)
//! and into `answers.jsonl`, which the loop writes for this oracle as for
//! every external one. `[oracle] kind = "replay"` with that file (and the
//! same `reference`) reproduces the run byte for byte.
//!
//! **Safe by default.** The server binds `127.0.0.1`; another `bind` needs
//! `allow_remote = true` and prints a warning. Every request needs the
//! per-run token (128 bits from the operating system, not from the
//! experiment's seed, so outputs stay reproducible) as `?token=` or header
//! `X-Alfd-Token`, else 403; bodies over `max_body_kb` are 413; only the
//! page and its API exist, anything else (e.g. `/../Cargo.toml`) is 404; a
//! malformed answer is 400 with a JSON `error` the page shows, and the
//! question keeps waiting. `timeout_s` (0 = none) bounds the wait for each
//! answer.

pub mod nav;
mod server;
pub mod skill;

use alfd_framework::config::PluginSpec;
use alfd_framework::domain::Domain;
use alfd_framework::error::{ConfigError, Error, ParamError, PluginError};
use alfd_framework::oracle::{Asked, Given, Oracle, OracleFactory, Part};
use alfd_framework::params::{ParamDocs, Params};
use alfd_framework::registry::BuildContext;
use alfd_framework::rng::StreamRng;
use alfd_framework::world::Scene;
use serde::{Deserialize, Serialize};
use server::{Listen, Question, Server, WorldData};
use std::net::IpAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

const NAME: &str = "web-teacher";

/// Parameters of `web-teacher`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WebTeacherParams {
    /// The address to listen on.
    pub bind: String,
    /// The port (0 = a free one).
    pub port: u16,
    /// Allows a `bind` other than a loopback address.
    pub allow_remote: bool,
    /// Seconds to wait for each answer (0 = no limit).
    pub timeout_s: f64,
    /// The largest request body accepted, in KiB.
    pub max_body_kb: usize,
    /// A simulated oracle whose reference (hidden truth) the evaluation uses.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference: Option<PluginSpec>,
}

impl Default for WebTeacherParams {
    fn default() -> Self {
        Self {
            bind: "127.0.0.1".into(),
            port: 0,
            allow_remote: false,
            timeout_s: 0.0,
            max_body_kb: 2048,
            reference: None,
        }
    }
}

// Written out by hand: `params!` takes no serde field attributes, and
// `reference` must stay out of the recorded config while unset.
impl ParamDocs for WebTeacherParams {
    const DOCS: &'static [(&'static str, &'static str)] = &[
        ("bind", "address the page is served on; anything but loopback needs allow_remote = true"),
        ("port", "TCP port of the page (0 = any free port; the URL is printed)"),
        (
            "allow_remote",
            "allow a non-loopback bind (the token is then all that guards the page; a warning is printed)",
        ),
        ("timeout_s", "seconds to wait for each answer before the run fails (0 = wait for ever)"),
        (
            "max_body_kb",
            "largest request body in KiB (an uploaded demonstration CSV must fit); larger is refused with 413",
        ),
        (
            "reference",
            "optional simulated oracle table (e.g. { kind = \"optimal-expert\" }) whose truth the metrics use; its answers are never asked for",
        ),
    ];
}

impl Params for WebTeacherParams {
    fn validate(&self) -> Result<(), ParamError> {
        let ip: IpAddr =
            self.bind.parse().map_err(|_| ParamError::new("bind", &self.bind, "an IP address such as 127.0.0.1"))?;
        if !ip.is_loopback() && !self.allow_remote {
            return Err(ParamError::new(
                "bind",
                &self.bind,
                "a loopback address (127.0.0.1, ::1), or set allow_remote = true to serve other machines",
            ));
        }
        if !(self.timeout_s >= 0.0 && self.timeout_s.is_finite()) {
            return Err(ParamError::new("timeout_s", self.timeout_s, "seconds >= 0 (0 = no limit)"));
        }
        if !(1..=65_536).contains(&self.max_body_kb) {
            return Err(ParamError::new("max_body_kb", self.max_body_kb, "1 to 65536 KiB"));
        }
        Ok(())
    }
}

/// What a domain needs to be taught at the page.
pub trait WebDomain: Domain {
    /// The page's domain script (drawn on the common page).
    const SCRIPT: &'static str;
    /// The world as the page shows it (JSON, without the hidden truth).
    fn world_json(view: &Self::View) -> serde_json::Value;
    /// What `answer` (the page's JSON) would give for `query`, for display
    /// before it is sent. Default: nothing to show.
    fn preview(
        view: &Self::View,
        query: &Self::Query,
        answer: &serde_json::Value,
    ) -> Result<serde_json::Value, String> {
        Self::parse(view, query, answer).map(|_| serde_json::Value::Null)
    }
    /// The domain answer of the page's JSON, or what is wrong with it.
    fn parse(view: &Self::View, query: &Self::Query, answer: &serde_json::Value) -> Result<Self::Answer, String>;
}

/// The page: HTML, style, the common script and the domain's.
fn page<D: WebDomain>() -> String {
    include_str!("assets/page.html")
        .replace("/*STYLE*/", include_str!("assets/page.css"))
        .replace("/*COMMON*/", include_str!("assets/common.js"))
        .replace("/*DOMAIN*/", D::SCRIPT)
}

/// Builds a [`WebTeacher`] per world, starting the server on the first.
pub struct WebTeacherFactory<D: Domain> {
    params: WebTeacherParams,
    reference: Option<Box<dyn OracleFactory<D>>>,
}

impl<D: WebDomain> WebTeacherFactory<D> {
    /// The factory of `params`, building the reference oracle with `ctx`.
    pub fn build(params: WebTeacherParams, ctx: &BuildContext<'_>) -> Result<Self, ConfigError> {
        let reference = match &params.reference {
            Some(spec) => Some(D::plugins(ctx.registry).oracles.build(spec, ctx.registry, &ctx.key_of("reference"))?),
            None => None,
        };
        Ok(Self { params, reference })
    }
}

static WORLDS: AtomicU64 = AtomicU64::new(0);

impl<D: WebDomain> OracleFactory<D> for WebTeacherFactory<D> {
    fn make(&self, scene: &Scene<D>) -> Result<Box<dyn Oracle<D>>, Error> {
        let p = &self.params;
        let ip: IpAddr = p.bind.parse().map_err(|_| PluginError::failed(NAME, format!("bind = {:?}", p.bind)))?;
        let listen = Listen { ip, port: p.port, max_body: p.max_body_kb * 1024 };
        let (server, fresh) = server::serve(&listen, D::NAME, page::<D>()).map_err(|m| PluginError::failed(NAME, m))?;
        if fresh {
            if !ip.is_loopback() {
                eprintln!(
                    "alfd web-teacher: WARNING: serving on {ip}, reachable from other machines; \
                     anyone with the URL's token can answer"
                );
            }
            eprintln!("alfd web-teacher: open {}", server.url);
        }
        let id = WORLDS.fetch_add(1, Ordering::SeqCst);
        let mut json = D::world_json(&scene.view);
        if let Some(o) = json.as_object_mut() {
            o.insert("id".into(), id.into());
        }
        let world = Arc::new(WorldData { id, json: json.to_string() });
        let reference = self.reference.as_ref().map(|f| f.make(scene)).transpose()?;
        let timeout = (p.timeout_s > 0.0).then(|| Duration::from_secs_f64(p.timeout_s));
        Ok(Box::new(WebTeacher::<D> { server, view: Arc::clone(&scene.view), world, reference, timeout }))
    }
}

/// A person answering at the teaching page.
pub struct WebTeacher<D: Domain> {
    server: Arc<Server>,
    view: Arc<D::View>,
    world: Arc<WorldData>,
    reference: Option<Box<dyn Oracle<D>>>,
    timeout: Option<Duration>,
}

/// One question of domain `D` on the page.
struct OnPage<D: Domain> {
    view: Arc<D::View>,
    world: Arc<WorldData>,
    query: D::Query,
}

impl<D: WebDomain> Question for OnPage<D> {
    fn world(&self) -> &Arc<WorldData> {
        &self.world
    }
    fn preview(&self, answer: &serde_json::Value) -> Result<serde_json::Value, String> {
        D::preview(&self.view, &self.query, answer)
    }
    fn check(&self, answer: &serde_json::Value) -> Result<Box<dyn std::any::Any + Send>, String> {
        Ok(Box::new(D::parse(&self.view, &self.query, answer)?))
    }
}

/// Where `at` is, for the teacher: `repetition 1, arm novelty, round 2, query 1`.
fn place(at: &Asked) -> String {
    let what = match at.part {
        Part::Validation => "validation set".to_string(),
        Part::Pool => "augment pool".to_string(),
        Part::SeedSet => match &at.arm {
            Some(a) => format!("arm {a}, seed set"),
            None => "seed set".to_string(),
        },
        Part::Round => format!("arm {}, round {}", at.arm.as_deref().unwrap_or(""), at.round + 1),
    };
    format!("repetition {}, {what}, question {}", at.repetition + 1, at.index + 1)
}

impl<D: WebDomain> WebTeacher<D> {
    fn ask(&self, at: &Asked, query: &D::Query) -> Result<Given<D::Answer>, PluginError> {
        let json = serde_json::to_value(query).map_err(|e| PluginError::failed(NAME, e.to_string()))?;
        let question = Arc::new(OnPage::<D> {
            view: Arc::clone(&self.view),
            world: Arc::clone(&self.world),
            query: query.clone(),
        });
        let (answer, seconds) = self
            .server
            .ask(question, json, place(at), self.timeout)
            .map_err(|m| PluginError::failed(NAME, format!("{m} ({})", place(at))))?;
        let answer = answer
            .downcast::<D::Answer>()
            .map_err(|_| PluginError::failed(NAME, "the page's answer is of another domain"))?;
        Ok(Given { answer: *answer, teacher_seconds: Some(seconds) })
    }
}

impl<D: WebDomain> Oracle<D> for WebTeacher<D> {
    fn name(&self) -> &'static str {
        NAME
    }
    fn answer(&self, query: &D::Query, _rng: &mut StreamRng) -> Result<D::Answer, PluginError> {
        let at = Asked { repetition: 0, part: Part::Round, arm: None, round: 0, index: 0 };
        Ok(self.ask(&at, query)?.answer)
    }
    fn answer_at(&self, at: &Asked, query: &D::Query, _rng: &mut StreamRng) -> Result<Given<D::Answer>, PluginError> {
        self.ask(at, query)
    }
    fn answer_many_at(
        &self,
        at: &Asked,
        queries: &[D::Query],
        _rngs: &mut [StreamRng],
    ) -> Result<Vec<Given<D::Answer>>, PluginError>
    where
        D::Query: Sync,
        D::Answer: Send,
    {
        // one at a time, in order: a person answers a batch question by question
        queries.iter().enumerate().map(|(i, q)| self.ask(&Asked { index: at.index + i, ..at.clone() }, q)).collect()
    }
    fn reference(&self) -> Option<&D::Reference> {
        self.reference.as_ref().and_then(|o| o.reference())
    }
    fn external(&self) -> bool {
        true
    }
}
