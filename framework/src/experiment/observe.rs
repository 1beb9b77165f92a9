//! Observers: what a run does besides learning (the progress bar, maps,
//! training-set files, the query and answer logs), called by the loop at
//! fixed moments.
//! Each observer reacts to the kinds of [`Moment`] it needs.

use super::arm::{ArmResult, QueryRecord, StopRecord};
use super::runner::BuiltWorld;
use crate::answers::{self, AnswerRecord};
use crate::config::{ArmConfig, ExperimentConfig, MapRounds, OutputConfig};
use crate::domain::Domain;
use crate::error::{DataError, Error};
use crate::evaluator::Placement;
use crate::figure::Figure;
use crate::output::RunDir;
use crate::query::QueryStrategy;
use std::sync::Mutex;

/// Where an arm is: one round of one arm of one repetition.
pub(crate) struct Round<'a, D: Domain> {
    pub rep: usize,
    pub arm: &'a ArmConfig,
    pub round: usize,
    /// The arm ends at this round: its last one, or its query budget is spent.
    pub last: bool,
    /// The design measures every round (not so in the subsets design).
    pub evaluated: bool,
    /// The training set the round's model is fitted to.
    pub data: &'a D::Dataset,
    /// The repetition's world.
    pub world: &'a BuiltWorld<D>,
}

/// One subset draw of an arm's final training set (the subsets design).
pub(crate) struct Subset<'a, D: Domain> {
    pub rep: usize,
    pub arm: &'a ArmConfig,
    /// The subset is the whole set.
    pub full: bool,
    /// The subset.
    pub data: &'a D::Dataset,
    /// The repetition's world.
    pub world: &'a BuiltWorld<D>,
}

/// A moment of the loop, as observers see it.
pub(crate) enum Moment<'a, D: Domain> {
    /// Repetition `rep` enters a phase (`world`, `seed set`, `arms`, `subsets`).
    Phase(usize, &'a str),
    /// More progress steps are done (of the design's steps per repetition).
    Steps(u64),
    /// A new world was built for repetition `rep`.
    World(usize, &'a BuiltWorld<D>),
    /// The answers of what a repetition's arms share were recorded (the
    /// shared seed set or the augment pool; the validation set's come with
    /// its [`Moment::World`]).
    Asked(&'a [AnswerRecord]),
    /// A round's model is fitted (and measured, if the design measures rounds).
    Fitted(&'a Round<'a, D>, &'a D::Model),
    /// The strategy chose the round's queries.
    Selected(&'a Round<'a, D>, &'a dyn QueryStrategy<D>),
    /// The arm ends at this round: its `last`, or (not `last`) its strategy
    /// had nothing left to ask; with the round's model if it was fitted.
    Ended(&'a Round<'a, D>, Option<&'a D::Model>, &'a dyn QueryStrategy<D>),
    /// A subset draw of an arm's final set was fitted (the subsets design).
    Subset(&'a Subset<'a, D>, &'a D::Model),
    /// Every arm of repetition `rep` has finished (results in config order).
    Repetition(usize, &'a [ArmResult<D>]),
}

/// Called by the loop at every [`Moment`]; arms run in parallel, hence `&self`.
pub(crate) trait Observer<D: Domain>: Sync {
    /// Reacts to `moment` (most observers to a few kinds, ignoring the rest).
    fn observe(&self, moment: &Moment<'_, D>) -> Result<(), Error>;
}

/// Several observers, called in order.
pub(crate) struct Observers<'a, D: Domain>(pub Vec<&'a dyn Observer<D>>);

impl<D: Domain> Observer<D> for Observers<'_, D> {
    fn observe(&self, moment: &Moment<'_, D>) -> Result<(), Error> {
        self.0.iter().try_for_each(|o| o.observe(moment))
    }
}

/// The progress bar on stderr (hidden unless asked for).
pub(crate) struct Progress {
    bar: indicatif::ProgressBar,
    repetitions: usize,
}

impl Progress {
    pub fn new(show: bool, steps: u64, cfg: &ExperimentConfig) -> Self {
        let bar = if show { indicatif::ProgressBar::new(steps) } else { indicatif::ProgressBar::hidden() };
        if let Ok(style) =
            indicatif::ProgressStyle::with_template("{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} steps  {msg}")
        {
            bar.set_style(style);
        }
        bar.set_prefix(cfg.name.clone());
        Self { bar, repetitions: cfg.repetitions }
    }
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl<D: Domain> Observer<D> for Progress {
    fn observe(&self, moment: &Moment<'_, D>) -> Result<(), Error> {
        match *moment {
            Moment::Phase(rep, what) => {
                self.bar.set_message(format!("repetition {}/{}: {what}", rep + 1, self.repetitions))
            }
            Moment::Steps(n) => self.bar.inc(n),
            _ => {}
        }
        Ok(())
    }
}

/// The figures in `maps/`: each world's, and the models' and strategies'
/// at the rounds `output.maps` names, for the first `output.map_repetitions`.
pub(crate) struct Maps<'a> {
    pub dir: &'a RunDir,
    pub cfg: &'a ExperimentConfig,
}

impl Maps<'_> {
    /// Writes `figures` of `world` into `sub/`, their names prefixed `stem_`.
    fn write<D: Domain>(
        &self,
        world: &BuiltWorld<D>,
        sub: &str,
        stem: Option<&str>,
        figures: Vec<Figure>,
    ) -> Result<(), Error> {
        figures.into_iter().try_for_each(|f| {
            let f = match stem {
                Some(stem) => {
                    let name = format!("{stem}_{}", f.name());
                    f.renamed(name)
                }
                None => f,
            };
            write_figure(self.dir, &self.cfg.output, world.evaluator.placement(), sub, &f)
        })
    }
    fn arm<D: Domain>(&self, at: &Round<'_, D>, round: usize, figures: Vec<Figure>) -> Result<(), Error> {
        let sub = format!("maps/rep{}/{}", at.rep, at.arm.name);
        self.write(at.world, &sub, Some(&format!("round{round}")), figures)
    }
    /// Repetition `rep` gets maps.
    fn rep_on(&self, rep: usize) -> bool {
        rep < self.cfg.output.map_repetitions && !self.cfg.output.maps.is_none()
    }
    /// Figures of this arm's rounds are drawn at all.
    fn on<D: Domain>(&self, at: &Round<'_, D>) -> bool {
        at.evaluated && self.rep_on(at.rep)
    }
    /// `maps = "final"`: the round an arm ends at, whatever ends it.
    fn final_only(&self) -> bool {
        matches!(&self.cfg.output.maps, MapRounds::Named(s) if s == "final")
    }
    /// This round's model and selection are drawn.
    fn draw<D: Domain>(&self, at: &Round<'_, D>) -> bool {
        self.on(at) && (self.cfg.output.maps.includes(at.round, at.arm.rounds) || (self.final_only() && at.last))
    }
}

impl<D: Domain> Observer<D> for Maps<'_> {
    fn observe(&self, moment: &Moment<'_, D>) -> Result<(), Error> {
        let output = &self.cfg.output;
        match *moment {
            Moment::World(rep, world) if self.rep_on(rep) => {
                self.write(world, &format!("maps/rep{rep}"), None, world.evaluator.scene_figures())
            }
            Moment::Fitted(at, model) if self.draw(at) => {
                self.arm(at, at.round, at.world.evaluator.model_figures(model, at.data))
            }
            Moment::Selected(at, strategy) if self.draw(at) => self.arm(at, at.round, strategy.figures()),
            // the strategy's pictures of its last selection (the round before)
            Moment::Ended(at, _, strategy) if self.on(at) && self.final_only() && at.last && at.round > 0 => {
                self.arm(at, at.round - 1, strategy.figures())
            }
            // stopped early by its strategy, at a round `output.maps` does not name
            Moment::Ended(at, Some(model), strategy)
                if self.on(at) && self.final_only() && !at.last && !self.draw(at) =>
            {
                self.arm(at, at.round, at.world.evaluator.model_figures(model, at.data))?;
                self.arm(at, at.round, strategy.figures())
            }
            // the whole set (like the paper's Figs. 1a and 6a), when the arm's final round gets maps
            Moment::Subset(at, model)
                if at.full && self.rep_on(at.rep) && output.maps.includes(at.arm.rounds, at.arm.rounds) =>
            {
                let figures = at.world.evaluator.model_figures(model, at.data);
                self.write(at.world, &format!("maps/rep{}/{}", at.rep, at.arm.name), Some("full_set"), figures)
            }
            _ => Ok(()),
        }
    }
}

/// Draws `fig` into `sub/` and, with `output.rasters`, saves a scalar map's
/// values as `sub/NAME.npy` (float64, rows × cols, C order) and/or
/// `sub/NAME.tif` (float64 GeoTIFF placed by `place`).
fn write_figure(
    dir: &RunDir,
    output: &OutputConfig,
    place: Placement<'_>,
    sub: &str,
    fig: &Figure,
) -> Result<(), Error> {
    for (ext, bytes) in crate::report::render::render(fig)? {
        dir.write(&format!("{sub}/{}.{ext}", fig.name()), &bytes)?;
    }
    let Some(values) = fig.raster() else { return Ok(()) };
    if output.rasters.npy() {
        let shape = values.shape();
        dir.write(
            &format!("{sub}/{}.npy", fig.name()),
            &crate::npy::encode(&[shape.rows, shape.cols], values.as_slice()),
        )?;
    }
    if output.rasters.geotiff() {
        let name = format!("{sub}/{}.tif", fig.name());
        let bytes = place.encode(values).map_err(|e| DataError::Read {
            file: name.clone().into(),
            message: format!("cannot encode the GeoTIFF: {e}"),
        })?;
        dir.write(&name, &bytes)?;
    }
    Ok(())
}

/// `training_sets/<arm>/rep<r>.json`: every arm's final training set.
pub(crate) struct TrainingSets<'a> {
    pub dir: &'a RunDir,
    pub cfg: &'a ExperimentConfig,
}

impl<D: Domain> Observer<D> for TrainingSets<'_> {
    fn observe(&self, moment: &Moment<'_, D>) -> Result<(), Error> {
        let Moment::Repetition(rep, arms) = *moment else { return Ok(()) };
        for (arm, r) in self.cfg.arms.iter().zip(arms) {
            let json = serde_json::to_string(&r.training.saved())
                .map_err(|e| Error::Render { name: "training set".into(), message: e.to_string() })?;
            self.dir.write(&format!("training_sets/{}/rep{rep}.json", arm.name), json.as_bytes())?;
        }
        Ok(())
    }
}

/// `queries.json`: every asked query, repetition by repetition, arm by arm.
/// Also collects where stopping rules ended arms, for `stops.csv`.
#[derive(Default)]
pub(crate) struct QueryLog(Mutex<(Vec<QueryRecord>, Vec<StopRecord>)>);

impl QueryLog {
    /// `queries.json`, and the stops in repetition and arm order.
    pub fn json(self) -> Result<(String, Vec<StopRecord>), Error> {
        let (log, stops) = self.0.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner);
        let json = serde_json::to_string(&log)
            .map_err(|e| Error::Render { name: "queries.json".into(), message: e.to_string() })?;
        Ok((json, stops))
    }
}

impl<D: Domain> Observer<D> for QueryLog {
    fn observe(&self, moment: &Moment<'_, D>) -> Result<(), Error> {
        let Moment::Repetition(_, arms) = *moment else { return Ok(()) };
        let mut log = self.0.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        arms.iter().for_each(|a| log.0.extend(a.queries.iter().cloned()));
        log.1.extend(arms.iter().filter_map(|a| a.stop.clone()));
        Ok(())
    }
}

/// `stops.csv`: one line per arm and repetition that a stopping rule ended
/// (`arm,repetition,round,queries,rule,kind,reason`).
pub(crate) fn stops_csv(stops: &[StopRecord]) -> Result<Vec<u8>, Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let render = |e: csv::Error| Error::Render { name: "stops.csv".into(), message: e.to_string() };
    w.write_record(["arm", "repetition", "round", "queries", "rule", "kind", "reason"]).map_err(render)?;
    for s in stops {
        let (rep, round, queries, rule) =
            (s.repetition.to_string(), s.round.to_string(), s.queries.to_string(), s.rule.to_string());
        w.write_record([s.arm.as_str(), &rep, &round, &queries, &rule, &s.kind, &s.reason]).map_err(render)?;
    }
    w.into_inner().map_err(|e| Error::Render { name: "stops.csv".into(), message: e.to_string() })
}

/// `answers.jsonl`: every recorded answer, repetition by repetition: the
/// validation set, the shared seed set (or pool), then the arms in config
/// order; written when `output.answers` is on or an oracle is external.
pub(crate) struct AnswerLog(Mutex<(bool, Vec<AnswerRecord>)>);

impl AnswerLog {
    pub fn new(cfg: &ExperimentConfig) -> Self {
        Self(Mutex::new((cfg.output.answers, Vec::new())))
    }
    /// The file's bytes, if it is written.
    pub fn jsonl(self) -> Option<Vec<u8>> {
        let (on, log) = self.0.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner);
        on.then(|| answers::to_jsonl(&log))
    }
}

impl<D: Domain> Observer<D> for AnswerLog {
    fn observe(&self, moment: &Moment<'_, D>) -> Result<(), Error> {
        let mut log = self.0.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        match *moment {
            Moment::World(_, world) => {
                log.0 |= world.oracle.external();
                log.1.extend(world.validation.iter().cloned());
            }
            Moment::Asked(records) => log.1.extend(records.iter().cloned()),
            Moment::Repetition(_, arms) => arms.iter().for_each(|a| log.1.extend(a.answers.iter().cloned())),
            _ => {}
        }
        Ok(())
    }
}
