//! The [`Bandit`] meta-strategy and its learner-visible reward.

use super::params::{BanditRule, ChoiceParams};
use super::rules::{Exp3, Ucb1};
use alfd_framework::rng::{fnv1a, mix64};
use alfd_nav::prelude::*;
use alfd_skill::Skill;
use std::sync::Arc;

/// A reward in [0, 1] for the queries added to the training set since the
/// last call, measured on what the learner can see. Called once per
/// selection, before the choice; `None` on the first call or when nothing
/// was added.
pub trait RewardProxy<D: Domain>: Send {
    /// The reward of the examples added since the last call.
    fn reward(&mut self, ctx: &QueryContext<'_, D>) -> Result<Option<f64>, PluginError>;
}

/// The navigation reward: how much learning the new demonstrations lowered
/// their cost ratio under the learned cost.
///
/// For each demonstration added since the last call, its cost ratio under
/// a costmap C is C(demonstrated path) ÷ C(planned path) (≥ 1; 1 = the
/// learner would have planned it). The reward is the mean fall of that
/// ratio from the costmap before the demonstrations were asked for to the
/// one fitted with them, divided by `scale` and clamped to [0, 1]. It uses
/// the learner's own costmaps and the demonstrations only: nothing of the
/// hidden true cost.
#[derive(Debug, Clone)]
pub struct TrainingFit {
    scale: f64,
    /// The costmap and training-set size at the last call.
    before: Option<(Arc<CostGrid>, usize)>,
}

impl TrainingFit {
    /// A reward that reaches 1 at a fall of `scale` in the mean cost ratio.
    pub fn new(scale: f64) -> Self {
        Self { scale, before: None }
    }
}

/// Mean cost ratio of `demos` under `cost` (demonstrations the planner cannot
/// plan, or whose plan costs nothing, are left out); `None` when none is left.
fn mean_ratio(planner: &dyn Planner, cost: &CostGrid, demos: &[Demonstration]) -> Option<f64> {
    let queries: Vec<PathQuery> = demos.iter().map(|d| d.query).collect();
    let plans = planner.plan_many(cost, &queries);
    let ratios: Vec<f64> = demos
        .iter()
        .zip(plans)
        .filter_map(|(d, p)| {
            let p = p?;
            (p.cost > 0.0).then(|| cost.path_cost(&d.path) / p.cost)
        })
        .collect();
    (!ratios.is_empty()).then(|| ratios.iter().sum::<f64>() / ratios.len() as f64)
}

impl RewardProxy<Navigation> for TrainingFit {
    fn reward(&mut self, ctx: &QueryContext<'_, Navigation>) -> Result<Option<f64>, PluginError> {
        let now = (Arc::clone(&ctx.model.cost), ctx.data.len());
        let Some((old, since)) = self.before.replace(now) else { return Ok(None) };
        let new = ctx.data.demos.get(since..).unwrap_or_default();
        if new.is_empty() {
            return Ok(None);
        }
        let planner = ctx.view.planner.as_ref();
        let (Some(a), Some(b)) = (mean_ratio(planner, &old, new), mean_ratio(planner, &ctx.model.cost, new)) else {
            return Ok(None);
        };
        Ok(Some(((a - b) / self.scale).clamp(0.0, 1.0)))
    }
}

/// The skill reward: how much of the task the round's label queries
/// confirmed, per question. The *confirmed share* of the motion is the
/// fraction of instants (1 000 spread over the current motion's duration)
/// whose latest covering label is *yes*. It counts per instant, so *yes*
/// answers about parts count here, a looser measure than the segment loop's
/// confirmation ([`crate::segment_loop`], which needs a *yes* about a whole
/// segment); a reward only has to rank strategies. The reward is the
/// share's rise since the last call divided by the labels asked meanwhile,
/// clamped to [0, 1]. A strategy whose segments are the task's subtasks
/// confirms a subtask per *yes*; one that cuts the motion finely needs many
/// questions for the same share. It reads the teacher's answers and the
/// motion's clock only, nothing of the hidden ideal motion.
#[derive(Debug, Clone, Default)]
pub struct ConfirmedGain {
    /// Labels in the training set and the confirmed share at the last call.
    before: Option<(usize, f64)>,
}

/// Instants the confirmed share is measured at.
const SHARE_INSTANTS: usize = 1000;

/// The share of `[0, duration_s]` whose latest covering label is yes.
pub fn confirmed_share(labels: &[(alfd_skill::Segment, bool)], duration_s: f64) -> f64 {
    if duration_s <= 0.0 || labels.is_empty() {
        return 0.0;
    }
    let yes = (0..SHARE_INSTANTS)
        .filter(|&i| {
            let t = duration_s * (i as f64 + 0.5) / SHARE_INSTANTS as f64;
            labels.iter().rev().find(|(l, _)| l.start_s <= t && t <= l.end_s).is_some_and(|(_, y)| *y)
        })
        .count();
    yes as f64 / SHARE_INSTANTS as f64
}

impl RewardProxy<Skill> for ConfirmedGain {
    fn reward(&mut self, ctx: &QueryContext<'_, Skill>) -> Result<Option<f64>, PluginError> {
        let labels = &ctx.data.labels;
        let share = confirmed_share(labels, ctx.model.motion.duration());
        let Some((since, old)) = self.before.replace((labels.len(), share)) else { return Ok(None) };
        let asked = labels.len().saturating_sub(since);
        if asked == 0 {
            return Ok(None);
        }
        Ok(Some(((share - old) / asked as f64).clamp(0.0, 1.0)))
    }
}

enum Rule {
    Exp3(Exp3),
    Ucb1(Ucb1),
}

/// Picks, each round, the sub-strategy that proposes the queries.
pub struct Bandit<D: Domain> {
    subs: Vec<Box<dyn QueryStrategy<D>>>,
    rule: Rule,
    proxy: Box<dyn RewardProxy<D>>,
    /// The sub-strategy that chose the last queries.
    last: Option<usize>,
}

impl<D: Domain> Bandit<D> {
    /// A bandit over `subs` (at least 2, as the parameters validate) with the
    /// rule of `params`, rewarded by `proxy`.
    pub fn new(
        params: &impl ChoiceParams,
        subs: Vec<Box<dyn QueryStrategy<D>>>,
        proxy: Box<dyn RewardProxy<D>>,
    ) -> Self {
        let rule = match params.rule() {
            (BanditRule::Exp3, gamma, _) => Rule::Exp3(Exp3::new(subs.len(), gamma)),
            (BanditRule::Ucb1, _, exploration) => Rule::Ucb1(Ucb1::new(subs.len(), exploration)),
        };
        Self { subs, rule, proxy, last: None }
    }

    /// The current draw probabilities (EXP3), or `None` (UCB1 draws nothing).
    pub fn probabilities(&self) -> Option<Vec<f64>> {
        match &self.rule {
            Rule::Exp3(e) => Some(e.probabilities()),
            Rule::Ucb1(_) => None,
        }
    }
}

/// The bandit's own stream of round `rng`: same key, its own stream id
/// (`bandit/choose` mixed with the round stream's id), so the choice draws
/// nothing from `rng` and the chosen sub-strategy draws exactly what it
/// would draw as the arm's only strategy.
fn choice_stream(rng: &StreamRng) -> StreamRng {
    let mut c = rng.clone();
    c.set_stream(mix64(rng.get_stream() ^ fnv1a(b"bandit/choose")));
    c.set_word_pos(0);
    c
}

impl<D: Domain> QueryStrategy<D> for Bandit<D> {
    fn name(&self) -> &'static str {
        "bandit"
    }

    fn select(
        &mut self,
        ctx: &QueryContext<'_, D>,
        budget: usize,
        rng: &mut StreamRng,
    ) -> Result<Vec<D::Query>, PluginError> {
        // the proxy is called every round: it keeps the model the next reward is measured against
        let reward = self.proxy.reward(ctx)?;
        if let (Some(arm), Some(x)) = (self.last, reward) {
            match &mut self.rule {
                Rule::Exp3(e) => e.update(arm, x),
                Rule::Ucb1(u) => u.update(arm, x),
            }
        }
        let chosen = match &mut self.rule {
            Rule::Exp3(e) => e.choose(&mut choice_stream(rng)),
            Rule::Ucb1(u) => u.choose(),
        };
        // a sub-strategy with nothing left to ask hands over to the next one
        // (in list order), so the arm stops only when none has anything
        let k = self.subs.len();
        for i in (0..k).map(|j| (chosen + j) % k) {
            let queries = self.subs[i].select(ctx, budget, rng)?;
            if !queries.is_empty() {
                self.last = Some(i);
                return Ok(queries);
            }
        }
        self.last = None;
        Ok(Vec::new())
    }

    fn follow_up(&mut self, ctx: &QueryContext<'_, D>, query: &D::Query, answer: &D::Answer) -> Option<D::Query> {
        self.subs[self.last?].follow_up(ctx, query, answer)
    }

    fn figures(&self) -> Vec<Figure> {
        self.last.map(|i| self.subs[i].figures()).unwrap_or_default()
    }

    fn min_training_set(&self) -> usize {
        self.subs.iter().map(|s| s.min_training_set()).max().unwrap_or(0)
    }

    fn notes(&self) -> Vec<MetricValue> {
        self.subs
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let chosen = if self.last == Some(i) { 1.0 } else { 0.0 };
                MetricValue::new(format!("{}{i}_{}", alfd_framework::report::choices::PREFIX, s.name()), chosen)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bandit::BanditParams;
    use alfd_nav::test_utils::{ConstantLearner, SimpleDijkstra, two_terrain_cost, two_terrain_scene};

    /// Always the same query, from row `row` of column 0 to the far corner.
    struct Scripted {
        row: u32,
    }
    impl QueryStrategy<Navigation> for Scripted {
        fn name(&self) -> &'static str {
            "scripted"
        }
        fn select(
            &mut self,
            _ctx: &QueryContext<'_, Navigation>,
            budget: usize,
            _rng: &mut StreamRng,
        ) -> Result<Vec<PathQuery>, PluginError> {
            Ok(vec![PathQuery::new(Cell::new(self.row, 0), Cell::new(9, 9)); budget])
        }
    }

    /// Known rewards: 0.9 for demonstrations starting on row 0, else 0.3.
    struct Known {
        since: Option<usize>,
    }
    impl RewardProxy<Navigation> for Known {
        fn reward(&mut self, ctx: &QueryContext<'_, Navigation>) -> Result<Option<f64>, PluginError> {
            let Some(since) = self.since.replace(ctx.data.len()) else { return Ok(None) };
            let new = &ctx.data.demos[since..];
            Ok(new.first().map(|d| if d.query.start.row == 0 { 0.9 } else { 0.3 }))
        }
    }

    /// Runs a bandit over scripted strategies on rows 1, 2, 0 (the best
    /// last) for `rounds` rounds; returns the chosen index per round.
    fn run(rule: BanditRule, rounds: usize, seed: u64) -> Vec<usize> {
        let scene = two_terrain_scene(Shape::new(10, 10));
        let learner = ConstantLearner(1.0);
        let params = BanditParams { rule, gamma: 0.1, ..Default::default() };
        let subs: Vec<Box<dyn QueryStrategy<Navigation>>> =
            [1, 2, 0].into_iter().map(|row| Box::new(Scripted { row }) as Box<dyn QueryStrategy<Navigation>>).collect();
        let mut b = Bandit::new(&params, subs, Box::new(Known { since: None }));
        let mut data = NavDataset::default();
        let mut chosen = Vec::new();
        for round in 0..rounds {
            let model = learner.fit(&scene.view, &data, &mut stream(0, "fit", 0)).unwrap();
            let ctx =
                QueryContext { view: &*scene.view, data: &data, model: &model, learner: &learner, round, pool: &[] };
            let q = b.select(&ctx, 1, &mut stream(seed, "arm/b/select", round as u64)).unwrap();
            let notes = b.notes();
            let i = b.last.unwrap();
            assert_eq!(notes.iter().map(|n| n.value).sum::<f64>(), 1.0);
            assert_eq!(notes[i].name, format!("chose_{i}_scripted"));
            chosen.push(i);
            data.demos.push(Demonstration { query: q[0], path: vec![q[0].start, q[0].goal] });
        }
        chosen
    }

    #[test]
    fn choice_frequency_converges_to_the_best_strategy() {
        for rule in [BanditRule::Exp3, BanditRule::Ucb1] {
            for seed in 0..3 {
                let c = run(rule, 300, seed);
                let late = c[150..].iter().filter(|&&i| i == 2).count() as f64 / 150.0;
                assert!(late > 0.75, "{rule:?} seed {seed}: best chosen in {late} of the last 150 rounds");
            }
        }
    }

    #[test]
    fn same_seed_same_choices() {
        assert_eq!(run(BanditRule::Exp3, 40, 7), run(BanditRule::Exp3, 40, 7));
        assert_ne!(run(BanditRule::Exp3, 40, 7), run(BanditRule::Exp3, 40, 8));
    }

    #[test]
    fn chosen_strategy_draws_what_it_would_alone() {
        use crate::random::{RandomPairs, RandomParams};
        let scene = two_terrain_scene(Shape::new(20, 20));
        let learner = ConstantLearner(1.0);
        let data = NavDataset::default();
        let model = learner.fit(&scene.view, &data, &mut stream(0, "fit", 0)).unwrap();
        let ctx =
            QueryContext { view: &*scene.view, data: &data, model: &model, learner: &learner, round: 1, pool: &[] };
        let seps = [3, 9];
        let subs: Vec<Box<dyn QueryStrategy<Navigation>>> = seps
            .iter()
            .map(|&s| {
                Box::new(RandomPairs::new(RandomParams { min_separation: s })) as Box<dyn QueryStrategy<Navigation>>
            })
            .collect();
        let mut b = Bandit::new(&BanditParams::default(), subs, Box::new(TrainingFit::new(0.5)));
        let got = b.select(&ctx, 4, &mut stream(3, "arm/a/select", 0)).unwrap();
        let alone = RandomPairs::new(RandomParams { min_separation: seps[b.last.unwrap()] })
            .select(&ctx, 4, &mut stream(3, "arm/a/select", 0))
            .unwrap();
        assert_eq!(got, alone);
    }

    #[test]
    fn training_fit_rewards_the_fall_of_the_new_demonstrations_cost_ratio() {
        let scene = two_terrain_scene(Shape::new(16, 16));
        let truth = Arc::new(two_terrain_cost(&scene));
        let flat = Arc::new(CostGrid::constant(Shape::new(16, 16), 1.0).unwrap());
        let model = |c: &Arc<CostGrid>| NavModel {
            cost: Arc::clone(c),
            initial: Arc::clone(c),
            encountered: Arc::new(Vec::new()),
            diagnostics: Vec::new(),
        };
        // a demonstration along the road: optimal under the true cost, a detour under the flat one
        let q = PathQuery::new(Cell::new(15, 6), Cell::new(0, 15));
        let demo = Demonstration { query: q, path: SimpleDijkstra.plan(&truth, q.start, q.goal).unwrap().path };
        let ratio_flat = flat.path_cost(&demo.path) / SimpleDijkstra.plan(&flat, q.start, q.goal).unwrap().cost;
        assert!(ratio_flat > 1.05, "{ratio_flat}");
        let learner = ConstantLearner(1.0);
        let empty = NavDataset::default();
        let one = NavDataset { demos: vec![demo] };
        let reward = |before: &Arc<CostGrid>, after: &Arc<CostGrid>, scale: f64| {
            let mut p = TrainingFit::new(scale);
            let (m0, m1) = (model(before), model(after));
            let ctx0 =
                QueryContext { view: &*scene.view, data: &empty, model: &m0, learner: &learner, round: 1, pool: &[] };
            assert_eq!(p.reward(&ctx0).unwrap(), None, "no reward on the first call");
            let ctx1 =
                QueryContext { view: &*scene.view, data: &one, model: &m1, learner: &learner, round: 2, pool: &[] };
            let r = p.reward(&ctx1).unwrap().unwrap();
            // nothing new since: no reward
            assert_eq!(p.reward(&ctx1).unwrap(), None);
            r
        };
        let r = reward(&flat, &truth, 10.0);
        assert!((r - (ratio_flat - 1.0) / 10.0).abs() < 1e-12, "{r} vs {ratio_flat}");
        assert_eq!(reward(&flat, &truth, 1e-6), 1.0, "clamped to 1");
        assert_eq!(reward(&truth, &flat, 1.0), 0.0, "a rise of the ratio gives 0");
    }

    #[test]
    fn the_skill_reward_is_the_share_confirmed_per_label() {
        use alfd_skill::{Segment, SkillDataset, SkillModel, Trajectory};
        let motion = Trajectory { names: vec!["x".into()], t: vec![0.0, 10.0], data: vec![0.0, 1.0] };
        let model = SkillModel { motion, raw_average: None };
        let view = alfd_skill::SkillView {
            task: "t".into(),
            names: vec!["x".into()],
            rate_hz: 100.0,
            instances: 1,
            target_instance: 0,
            kinematics: None,
            units: None,
        };
        struct Fixed;
        impl alfd_framework::learner::Learner<Skill> for Fixed {
            fn name(&self) -> &'static str {
                "fixed"
            }
            fn fit(
                &self,
                _: &alfd_skill::SkillView,
                _: &SkillDataset,
                _: &mut StreamRng,
            ) -> Result<SkillModel, PluginError> {
                Err(PluginError::failed("fixed", "not called"))
            }
        }
        let mut data = SkillDataset::default();
        let mut r = ConfirmedGain::default();
        let mut reward = |data: &SkillDataset| {
            let ctx = QueryContext { view: &view, data, model: &model, learner: &Fixed, round: 1, pool: &[] };
            r.reward(&ctx).unwrap()
        };
        assert_eq!(reward(&data), None, "the first call only remembers");
        assert_eq!(reward(&data), None, "nothing asked");
        // two labels, a yes over [0, 5] and a no over [5, 7]: half the motion confirmed by 2 labels
        data.labels.push((Segment { start_s: 0.0, end_s: 5.0 }, true));
        data.labels.push((Segment { start_s: 5.0, end_s: 7.0 }, false));
        assert_eq!(reward(&data), Some(0.25));
        // a no over confirmed time takes share away: no reward below 0
        data.labels.push((Segment { start_s: 0.0, end_s: 2.0 }, false));
        assert_eq!(reward(&data), Some(0.0));
        assert!((confirmed_share(&data.labels, 10.0) - 0.3).abs() < 1e-12);
        assert_eq!(confirmed_share(&[], 10.0), 0.0);
    }
}
