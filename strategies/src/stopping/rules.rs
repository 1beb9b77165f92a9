//! The stopping rules, generic over the domain.

use super::params::{MaxEffortParams, MaxQueriesParams, MaxScoreParams, PlateauParams, StablePredictionsParams};
use alfd_framework::domain::Domain;
use alfd_framework::error::PluginError;
use alfd_framework::stop::{StopContext, StopDecision, StopRule, relative_change};

/// `max-queries`: stops after the first round with at least `queries` queries.
#[derive(Debug, Clone)]
pub struct MaxQueries(MaxQueriesParams);

impl MaxQueries {
    /// The rule.
    pub fn new(params: MaxQueriesParams) -> Self {
        Self(params)
    }
}

impl<D: Domain> StopRule<D> for MaxQueries {
    fn name(&self) -> &'static str {
        "max-queries"
    }
    fn check(&mut self, ctx: &StopContext<'_, D>) -> Result<StopDecision, PluginError> {
        Ok(if ctx.queries >= self.0.queries {
            StopDecision::Stop(format!("{} queries asked (limit {})", ctx.queries, self.0.queries))
        } else {
            StopDecision::Continue
        })
    }
}

/// `max-effort`: stops after the first round whose effort of one kind reaches `max`.
#[derive(Debug, Clone)]
pub struct MaxEffort(MaxEffortParams);

impl MaxEffort {
    /// The rule.
    pub fn new(params: MaxEffortParams) -> Self {
        Self(params)
    }
}

impl<D: Domain> StopRule<D> for MaxEffort {
    fn name(&self) -> &'static str {
        "max-effort"
    }
    /// # Errors
    /// Once a query was answered and its effort has no amount of the kind
    /// named (a misspelt kind would otherwise never fire): a precondition
    /// error listing the recorded kinds.
    fn check(&mut self, ctx: &StopContext<'_, D>) -> Result<StopDecision, PluginError> {
        let kind = self.0.effort.as_str();
        let spent = match ctx.effort.0.iter().find(|(k, _)| *k == kind) {
            Some(&(_, v)) => v,
            None if ctx.queries == 0 => 0.0,
            None => {
                let known: Vec<&str> = ctx.effort.0.iter().map(|(k, _)| *k).collect();
                let message = format!(
                    "effort = \"{kind}\" is not a kind of effort these answers record; they record: {}",
                    known.join(", ")
                );
                return Err(PluginError::precondition("max-effort", message));
            }
        };
        Ok(if spent >= self.0.max {
            StopDecision::Stop(format!("{kind} = {} reached {}", num(spent), num(self.0.max)))
        } else {
            StopDecision::Continue
        })
    }
}

/// `x` for a reason: plain, or in exponent form when very large or small.
fn num(x: f64) -> String {
    if x != 0.0 && (x.abs() >= 1e6 || x.abs() < 1e-3) { format!("{x:e}") } else { format!("{x}") }
}

/// Whether the last `window` steps of `values` all changed by less than
/// `tol` (relatively); with the largest of those changes.
fn flat_for(changes: &[f64], window: usize, tol: f64) -> Option<f64> {
    let last = changes.get(changes.len().checked_sub(window)?..)?;
    let worst = last.iter().copied().fold(0.0, f64::max);
    // NaN compares false: a NaN change never counts as flat
    last.iter().all(|c| *c < tol).then_some(worst)
}

/// `plateau`: stops when a learner-visible proxy ([`Domain::proxy`]) has
/// changed by less than `tol` (relatively) in each of the last `window`
/// rounds.
#[derive(Debug, Clone)]
pub struct Plateau {
    params: PlateauParams,
    last: Option<f64>,
    changes: Vec<f64>,
}

impl Plateau {
    /// The rule.
    pub fn new(params: PlateauParams) -> Self {
        Self { params, last: None, changes: Vec::new() }
    }
}

impl<D: Domain> StopRule<D> for Plateau {
    fn name(&self) -> &'static str {
        "plateau"
    }
    /// # Errors
    /// When the domain or the model has no proxy of that name (the message lists those it has).
    fn check(&mut self, ctx: &StopContext<'_, D>) -> Result<StopDecision, PluginError> {
        let p = &self.params;
        let now = D::proxy(ctx.view, ctx.data, ctx.model, &p.proxy)
            .map_err(|m| PluginError::precondition("plateau", format!("proxy = \"{}\": {m}", p.proxy)))?;
        if let Some(before) = self.last.replace(now) {
            let change = if now == before { 0.0 } else { ((now - before) / before).abs() };
            self.changes.push(if change.is_nan() { f64::INFINITY } else { change });
        }
        Ok(match flat_for(&self.changes, p.window, p.tol) {
            Some(worst) => StopDecision::Stop(format!(
                "{} = {now:.6} changed at most {:.3} % per round over {} round(s) (< {} %)",
                p.proxy,
                100.0 * worst,
                p.window,
                num(100.0 * p.tol)
            )),
            None => StopDecision::Continue,
        })
    }
}

/// `max-score`: stops when no probe query scores `threshold` or more
/// (with `relative`, `threshold` times the largest score of the first check).
#[derive(Debug, Clone)]
pub struct MaxScore {
    params: MaxScoreParams,
    /// The largest probe score at the first check (`relative` only).
    first: Option<f64>,
}

impl MaxScore {
    /// The rule.
    pub fn new(params: MaxScoreParams) -> Self {
        Self { params, first: None }
    }
}

impl<D: Domain> StopRule<D> for MaxScore {
    fn name(&self) -> &'static str {
        "max-score"
    }
    fn probes(&self) -> usize {
        self.params.probes
    }
    /// # Errors
    /// Without scores (the loop gives them to every rule with probes).
    fn check(&mut self, ctx: &StopContext<'_, D>) -> Result<StopDecision, PluginError> {
        let scores = ctx.scores.ok_or_else(|| PluginError::failed("max-score", "no probe scores were given"))?;
        // NaN scores are left out; no finite score at all counts as nothing worth asking
        let max = scores.iter().copied().filter(|s| !s.is_nan()).fold(f64::NEG_INFINITY, f64::max);
        let p = &self.params;
        let (threshold, of) = if p.relative {
            let first = *self.first.get_or_insert(max);
            (p.threshold * first, format!(" ({} × the first check's {first:.6})", num(p.threshold)))
        } else {
            (p.threshold, String::new())
        };
        Ok(if max < threshold {
            StopDecision::Stop(format!(
                "largest score over {} probes {max:.6} < threshold {}{of}",
                scores.len(),
                num(threshold)
            ))
        } else {
            StopDecision::Continue
        })
    }
}

/// `stable-predictions`: stops when each of the last `window` models
/// differs from the one before by less than `tol` (the relative change of
/// [`Domain::model_signature`]).
#[derive(Debug, Clone)]
pub struct StablePredictions {
    params: StablePredictionsParams,
    last: Option<Vec<f64>>,
    changes: Vec<f64>,
}

impl StablePredictions {
    /// The rule.
    pub fn new(params: StablePredictionsParams) -> Self {
        Self { params, last: None, changes: Vec::new() }
    }
}

impl<D: Domain> StopRule<D> for StablePredictions {
    fn name(&self) -> &'static str {
        "stable-predictions"
    }
    /// # Errors
    /// When the domain gives no model signature.
    fn check(&mut self, ctx: &StopContext<'_, D>) -> Result<StopDecision, PluginError> {
        let now = D::model_signature(ctx.view, ctx.model).ok_or_else(|| {
            PluginError::precondition("stable-predictions", format!("the {} domain gives no model signature", D::NAME))
        })?;
        if let Some(before) = self.last.replace(now) {
            let now = self.last.as_deref().unwrap_or_default();
            self.changes.push(relative_change(&before, now));
        }
        let p = &self.params;
        Ok(match flat_for(&self.changes, p.window, p.tol) {
            Some(worst) => StopDecision::Stop(format!(
                "the model changed at most {:.3} % per round over {} round(s) (< {} %)",
                100.0 * worst,
                p.window,
                num(100.0 * p.tol)
            )),
            None => StopDecision::Continue,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_framework::domain::Effort;
    use alfd_nav::prelude::*;
    use alfd_nav::test_utils::two_terrain_scene;
    use std::sync::Arc;

    /// A model whose costmap is `cost` everywhere and whose diagnostic `x` is `x`.
    fn model(cost: f64, x: f64) -> NavModel {
        let shape = Shape::new(4, 4);
        let grid = Arc::new(CostGrid::constant(shape, cost).unwrap());
        NavModel {
            cost: Arc::clone(&grid),
            initial: grid,
            encountered: Arc::new(Vec::new()),
            diagnostics: vec![("x".into(), x)],
        }
    }

    /// The decisions of `rule` over rounds 0.. with these models, queries, effort and scores.
    fn run(
        rule: &mut dyn StopRule<Navigation>,
        rounds: &[(NavModel, usize, Effort, Option<Vec<f64>>)],
    ) -> Vec<Result<StopDecision, PluginError>> {
        let scene = two_terrain_scene(Shape::new(4, 4));
        let data = NavDataset::default();
        rounds
            .iter()
            .enumerate()
            .map(|(round, (m, queries, effort, scores))| {
                let ctx = StopContext::<'_, Navigation> {
                    view: &*scene.view,
                    data: &data,
                    model: m,
                    round,
                    queries: *queries,
                    effort,
                    scores: scores.as_deref(),
                };
                rule.check(&ctx)
            })
            .collect()
    }

    /// The first round at which the rule says stop.
    fn fires_at(decisions: &[Result<StopDecision, PluginError>]) -> Option<usize> {
        decisions.iter().position(|d| matches!(d, Ok(StopDecision::Stop(_))))
    }

    fn plain(rounds: usize) -> Vec<(NavModel, usize, Effort, Option<Vec<f64>>)> {
        (0..rounds).map(|r| (model(1.0, 1.0), 5 * r, Effort::default(), None)).collect()
    }

    #[test]
    fn max_queries_fires_at_the_first_round_with_enough() {
        let mut rule = MaxQueries::new(MaxQueriesParams { queries: 12 });
        // queries 0, 5, 10, 15, 20
        assert_eq!(fires_at(&run(&mut rule, &plain(5))), Some(3));
        let mut rule = MaxQueries::new(MaxQueriesParams { queries: 10 });
        assert_eq!(fires_at(&run(&mut rule, &plain(5))), Some(2), "at equality");
    }

    #[test]
    fn max_effort_reads_the_named_kind_and_refuses_an_unknown_one() {
        let rounds: Vec<_> = (0..5)
            .map(|r| {
                let e = Effort(vec![("demonstrations", r as f64), ("demo_cells", 30.0 * r as f64)]);
                (model(1.0, 1.0), r, e, None)
            })
            .collect();
        let p = MaxEffortParams { effort: "demo_cells".into(), max: 80.0 };
        assert_eq!(fires_at(&run(&mut MaxEffort::new(p), &rounds)), Some(3));
        let p = MaxEffortParams { effort: "demo_cels".into(), max: 80.0 };
        let d = run(&mut MaxEffort::new(p), &rounds);
        assert!(matches!(d[0], Ok(StopDecision::Continue)), "no answer yet: nothing to check");
        match &d[1] {
            Err(PluginError::Precondition { message, .. }) => assert!(message.contains("demo_cells"), "{message}"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn plateau_fires_after_window_flat_rounds() {
        // proxy 2.0, 1.5, 1.2, 1.195, 1.19, 1.1895: changes 25 %, 20 %, 0.42 %, 0.42 %, 0.04 %
        let xs = [2.0, 1.5, 1.2, 1.195, 1.19, 1.1895];
        let rounds: Vec<_> = xs.iter().map(|&x| (model(1.0, x), 0, Effort::default(), None)).collect();
        let mk = |window, tol| Plateau::new(PlateauParams { proxy: "x".into(), window, tol });
        assert_eq!(fires_at(&run(&mut mk(2, 0.01), &rounds)), Some(4));
        assert_eq!(fires_at(&run(&mut mk(1, 0.01), &rounds)), Some(3));
        assert_eq!(fires_at(&run(&mut mk(3, 0.01), &rounds)), Some(5));
        assert_eq!(fires_at(&run(&mut mk(2, 0.001), &rounds)), None);
        // a dip and a rise back is not flat
        let bumpy: Vec<_> =
            [1.0, 1.0, 1.5, 1.0, 1.0].iter().map(|&x| (model(1.0, x), 0, Effort::default(), None)).collect();
        assert_eq!(fires_at(&run(&mut mk(2, 0.01), &bumpy)), None);
    }

    #[test]
    fn plateau_names_the_known_proxies_when_asked_for_another() {
        let mut rule = Plateau::new(PlateauParams { proxy: "nope".into(), ..Default::default() });
        match &run(&mut rule, &plain(1))[0] {
            Err(PluginError::Precondition { message, .. }) => {
                assert!(message.contains("training_cost_ratio") && message.contains('x'), "{message}")
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn max_score_fires_when_every_probe_is_below_the_threshold() {
        let scores = [vec![0.9, 0.2], vec![0.5, f64::NAN], vec![0.29, 0.1], vec![0.0, 0.0]];
        let rounds: Vec<_> = scores.iter().map(|s| (model(1.0, 1.0), 0, Effort::default(), Some(s.clone()))).collect();
        let mut rule = MaxScore::new(MaxScoreParams { threshold: 0.3, probes: 2, relative: false });
        assert_eq!(StopRule::<Navigation>::probes(&rule), 2);
        assert_eq!(fires_at(&run(&mut rule, &rounds)), Some(2));
        let mut rule = MaxScore::new(MaxScoreParams { threshold: 0.0, probes: 2, relative: false });
        assert_eq!(fires_at(&run(&mut rule, &rounds)), None, "0 is not below 0");
        // relative: a fraction of round 0's largest score (0.9): 0.5 × 0.9 = 0.45 first undercut at round 2
        let mut rule = MaxScore::new(MaxScoreParams { threshold: 0.5, probes: 2, relative: true });
        let decisions = run(&mut rule, &rounds);
        assert_eq!(fires_at(&decisions), Some(2));
        match &decisions[2] {
            Ok(StopDecision::Stop(reason)) => assert!(reason.contains("0.45") && reason.contains("0.9"), "{reason}"),
            other => panic!("{other:?}"),
        }
        // the same scores 10 times larger stop at the same round
        let scaled: Vec<_> = scores
            .iter()
            .map(|s| (model(1.0, 1.0), 0, Effort::default(), Some(s.iter().map(|x| 10.0 * x).collect())))
            .collect();
        let mut rule = MaxScore::new(MaxScoreParams { threshold: 0.5, probes: 2, relative: true });
        assert_eq!(fires_at(&run(&mut rule, &scaled)), Some(2));
        let mut rule = MaxScore::new(MaxScoreParams::default());
        assert!(run(&mut rule, &plain(1))[0].is_err(), "no scores");
    }

    #[test]
    fn stable_predictions_fires_when_consecutive_costmaps_agree() {
        // costs 1, 2, 2.02, 2.03, 2.031: changes 100 %, 1 %, 0.5 %, 0.05 %
        let costs = [1.0, 2.0, 2.02, 2.03, 2.031];
        let rounds: Vec<_> = costs.iter().map(|&c| (model(c, 1.0), 0, Effort::default(), None)).collect();
        let mk = |window, tol| StablePredictions::new(StablePredictionsParams { window, tol });
        assert_eq!(fires_at(&run(&mut mk(2, 0.02), &rounds)), Some(3));
        assert_eq!(fires_at(&run(&mut mk(1, 0.02), &rounds)), Some(2));
        assert_eq!(fires_at(&run(&mut mk(1, 0.001), &rounds)), Some(4));
        assert_eq!(fires_at(&run(&mut mk(1, 0.0001), &rounds)), None);
    }

    #[test]
    fn rules_are_send() {
        fn send<T: Send>() {}
        send::<MaxQueries>();
        send::<MaxEffort>();
        send::<Plateau>();
        send::<MaxScore>();
        send::<StablePredictions>();
    }
}
