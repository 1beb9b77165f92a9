//! `alfd report --interim`: the report of the units an unfinished run has
//! finished, read through the same [`UnitStore`] the run writes them with;
//! each design says which of its units make comparable rows.

use super::arm::ArmResult;
use super::design::{Tally, design_of};
use super::store::{UnitStore, arm_key};
use super::{InterimOptions, InterimOutcome, Parts, Plugins, fingerprint, prepare, run_meta, write_manifest};
use crate::config::ExperimentConfig;
use crate::domain::Domain;
use crate::error::{DataError, Error};
use crate::output::{DirOptions, PartialRun, RunDir};
use crate::registry::Registry;
use std::path::Path;

pub(crate) fn interim_domain<D: Domain>(
    config: &ExperimentConfig,
    registry: &Registry,
    partial: &PartialRun,
    fingerprint_text: &str,
    target: &Path,
    options: &InterimOptions,
) -> Result<InterimOutcome, Error> {
    let (resolved, prepared) = prepare::<D>(config, registry)?;
    let cfg = &resolved.config;
    let fp = fingerprint(&resolved)?;
    if fp != fingerprint_text {
        let diff = crate::output::first_difference(fingerprint_text, &fp).unwrap_or_default();
        return Err(Error::Data(DataError::Read {
            file: partial.path().join(".checkpoint/fingerprint"),
            message: format!("the recorded configuration does not resolve to itself ({diff})"),
        }));
    }
    let design = design_of::<D>(&cfg.design);
    // the metrics and tables the evaluator reports (the world of repetition 0)
    let parts = Plugins::<D> { registry, cfg, prepared, sharded: false };
    let world = parts.world(design.world_seed(cfg, 0), 0)?;

    let store: &dyn UnitStore = partial;
    let mut rows = Vec::new();
    let mut tally = Tally { total: Some(0), ..Tally::default() };
    for rep in 0..cfg.repetitions {
        let arms: Vec<Option<ArmResult<D>>> = cfg.arms.iter().map(|a| store.get(&arm_key(rep, &a.name))).collect();
        tally.finished += arms.iter().flatten().count();
        tally.total = tally.total.map(|t| t + arms.len());
        let missing: Vec<&str> =
            cfg.arms.iter().zip(&arms).filter(|(_, a)| a.is_none()).map(|(c, _)| c.name.as_str()).collect();
        if !missing.is_empty() {
            tally.notes.push(format!("repetition {rep}: arms not finished: {}", missing.join(", ")));
        }
        rows.extend(design.interim(cfg, rep, store, arms, &mut tally));
    }
    let writer = partial.writer();
    let state = match writer {
        Some(pid) => format!("still running as process {pid}"),
        None => "interrupted".to_string(),
    };
    let description = format!(
        "**Interim report** of the unfinished run {} ({state}; {}{} units finished): {}. {}",
        target.display(),
        tally.finished,
        tally.total.map(|t| format!(" of {t}")).unwrap_or_default(),
        tally.notes.join("; "),
        cfg.description
    );
    let mut meta = run_meta::<D>(cfg, description, world.evaluator.metrics(), world.evaluator.result_tables())?;
    if let Some(spec) = &options.compare {
        meta.set_compare(spec)?;
    }
    meta.name = format!("{} (interim)", cfg.name); // in the summary's and every plot's title
    meta.counters = Some(super::report::check::counter_names(&meta, &rows));
    let dir = RunDir::create(&options.out, &DirOptions { force: options.force, resume: false, fingerprint: &fp })?;
    write_manifest::<D>(&dir, cfg, registry, &meta)?;
    dir.write("metrics.csv", &crate::metrics::write_csv(&rows)?)?;
    let summary = super::report::write_report(&dir, &meta, &rows, cfg.output.plots)?;
    let dir = dir.commit()?;
    Ok(InterimOutcome { dir, summary, finished: tally.finished, writer })
}
