//! The label-and-correction query loop of Lekha's thesis §3.7.3, shared by
//! the skill label-query strategies (`change-point`, `variance-points`,
//! `random-points`). They differ only in where the query points are.
//!
//! **Segments.** Once, from the motion learned from the demonstrations
//! alone (M_LfD), the strategy finds its query points: windows
//! `(start_s, end_s)` in seconds from the motion's start. Each window gives
//! one *segment boundary*: the instant inside it where M_LfD is slowest
//! (least joint-space speed; a zero-width window is its own instant).
//! Segment `k` runs from boundary `k − 1` (or 0) to boundary `k`, and a
//! final segment from the last boundary to the end of the motion. So the
//! label asked at a change point covers the subtask done since the previous
//! change point: a change point window is where the arm stops and starts
//! again, and the stop is where a subtask's goal is reached. Splitting at
//! the stop (rather than at a window edge, where the arm is already moving)
//! also puts every seam of a spliced correction where the arm is nearly at
//! rest. Boundaries closer than `min_segment_s` to the previous one or to
//! the end of the motion are dropped (their segment joins the next).
//!
//! The segmentation stays fixed for the whole loop: corrections are spliced
//! in on the motion's own clock (`alfd_learners::dba::splice`), so a
//! segment means the same part of the task in every round.
//!
//! **The loop** (one *pass* executes the current motion from the start):
//! 1. `select` returns a label query for the first segment of the pass not
//!    yet confirmed ("was this subtask done right?"), on the current motion;
//! 2. a *yes* is followed (`follow_up`) by the label query of the next
//!    unconfirmed segment of the pass, on the same execution;
//! 3. a *no* is followed by a demonstration query ("show me this part
//!    again") for the same segment, i.e. from the previous change point to
//!    this one; the round then ends, the learner splices the correction in
//!    (blending at the seams), and the next round continues the pass after
//!    that segment on the corrected motion;
//! 4. after the last segment a new pass starts, asking again only about
//!    segments that are not confirmed (the corrected ones);
//! 5. when every segment's latest label is *yes* the task succeeded:
//!    `select` returns nothing and the arm stops. The arm's `max_queries`
//!    (labels and demonstrations together) and `rounds` bound the loop.
//!
//! A segment is *confirmed* when a *yes* was answered in the training set
//! about a segment holding all of it (its own, or a longer one), and no *no*
//! about any part of it since. Labels are about parts of the task on the
//! motion's fixed clock, so a `bandit` mixing segment strategies lets one
//! strategy's *yes* confirm the segments of another that lie inside it, and
//! a re-made plan keeps what was confirmed. Answers about parts do not add
//! up: the teacher judges a segment as a whole, and two *yes* about the
//! halves of a subtask cut where the arm moves are not a *yes* about the
//! subtask (measured: docs/results.md, "The bandit for skills"). With one
//! plan's segments this is the segment's own latest label. The loop also
//! resumes correctly from a saved training set. Each round holds at most one correction, so rounds must exceed the
//! number of corrections wanted; the arm's `batch` only needs to be ≥ 1.

use alfd_framework::figure::{ChartFigure, Figure, Panel, Series, SeriesStyle, project};
use alfd_skill::prelude::*;
use alfd_skill::{Kinematics, Segment};
use rand::Rng;
use std::sync::Arc;

/// Query points and, for figures, the score they were chosen by.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct QueryPoints {
    /// Windows `(start_s, end_s)`, seconds from the motion's start, in time order.
    pub windows: Vec<(f64, f64)>,
    /// The score over time the windows were chosen from, if any.
    pub score: Option<ScoreTrace>,
}

/// A score over time with its threshold, drawn under the query points.
#[derive(Debug, Clone, PartialEq)]
pub struct ScoreTrace {
    /// Panel title.
    pub title: String,
    /// y-axis label.
    pub y_label: String,
    /// Times (s).
    pub x: Vec<f64>,
    /// Scores.
    pub y: Vec<f64>,
    /// Threshold line, if the points are the windows above one.
    pub threshold: Option<f64>,
    /// Legend label of the threshold line.
    pub threshold_label: String,
}

impl ScoreTrace {
    /// A step trace of per-window scores over `(start_s, end_s, score)` windows.
    pub fn steps(title: &str, y_label: &str, windows: impl Iterator<Item = (f64, f64, f64)>) -> Self {
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for (a, b, s) in windows {
            x.extend([a, b]);
            y.extend([s, s]);
        }
        Self { title: title.into(), y_label: y_label.into(), x, y, threshold: None, threshold_label: String::new() }
    }
}

/// The instant (s from the motion's start) in `window` where `motion` is
/// slowest: the least joint-space speed `‖q(i+1) − q(i−1)‖ / (t(i+1) − t(i−1))`
/// (one-sided at the ends), the earliest on ties. A window holding no
/// sample (zero width, or between samples) gives its start.
pub fn slowest_instant(motion: &Trajectory, window: (f64, f64)) -> f64 {
    let n = motion.len();
    if n < 2 {
        return window.0;
    }
    let t0 = motion.t[0];
    let speed = |i: usize| -> f64 {
        let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
        let dt = motion.t[b] - motion.t[a];
        let d2: f64 = motion.sample(a).iter().zip(motion.sample(b)).map(|(x, y)| (x - y) * (x - y)).sum();
        if dt > 0.0 { d2.sqrt() / dt } else { f64::INFINITY }
    };
    let lo = motion.t.partition_point(|&t| t - t0 < window.0 - 1e-9);
    let hi = motion.t.partition_point(|&t| t - t0 <= window.1 + 1e-9);
    let mut best: Option<(usize, f64)> = None;
    for i in lo..hi {
        let v = speed(i);
        if best.is_none_or(|(_, b)| v < b) {
            best = Some((i, v));
        }
    }
    best.map_or(window.0, |(i, _)| motion.t[i] - t0)
}

/// Segments between boundary instants (see the module docs).
///
/// ```
/// use alfd_strategies::segment_loop::segments_between;
/// let s = segments_between(&[1.5, 1.6, 4.95], 5.0, 0.2);
/// let ends: Vec<(f64, f64)> = s.iter().map(|s| (s.start_s, s.end_s)).collect();
/// // 1.6 is within 0.2 s of 1.5 and 4.95 of the end: both dropped
/// assert_eq!(ends, vec![(0.0, 1.5), (1.5, 5.0)]);
/// ```
pub fn segments_between(boundaries: &[f64], motion_s: f64, min_segment_s: f64) -> Vec<Segment> {
    let mut ends: Vec<f64> = boundaries.iter().copied().filter(|e| e.is_finite()).collect();
    ends.sort_by(f64::total_cmp);
    let mut out = Vec::new();
    let mut from = 0.0;
    for e in ends {
        if e - from >= min_segment_s && motion_s - e >= min_segment_s {
            out.push(Segment { start_s: from, end_s: e });
            from = e;
        }
    }
    if motion_s > from {
        out.push(Segment { start_s: from, end_s: motion_s });
    }
    out
}

fn same(a: &Segment, b: &Segment) -> bool {
    (a.start_s - b.start_s).abs() < 1e-9 && (a.end_s - b.end_s).abs() < 1e-9
}

/// The segmentation of one M_LfD.
#[derive(Debug, Clone)]
struct Plan {
    /// `(demonstrations, motion samples)` it was made for.
    key: (usize, usize),
    initial: Trajectory,
    points: QueryPoints,
    segments: Vec<Segment>,
    /// Per sample of `initial`: the demonstrations' aligned variance
    /// (computed when the stream design first scores a segment).
    spread: Option<Vec<f64>>,
}

/// What the last `select` saw, for figures.
#[derive(Clone)]
struct Snapshot {
    current: Trajectory,
    labels: Vec<(Segment, bool)>,
    kinematics: Option<Arc<dyn Kinematics>>,
}

/// Names of a strategy's figures.
#[derive(Debug, Clone, Copy)]
pub struct FigureNames {
    /// File stem of the query-points figure (`change_points`).
    pub points: &'static str,
    /// Its title.
    pub points_title: &'static str,
}

/// Where a segment-loop strategy asks: the one thing `change-point`,
/// `variance-points` and `random-points` do differently. A new label-query
/// strategy implements this and is registered as a [`SegmentQueries`].
pub trait PointFinder: Send {
    /// Registry name of the strategy (the TOML `kind`), named in errors.
    const KIND: &'static str;
    /// The query points of `motion` (M_LfD) in the context of the round.
    ///
    /// # Errors
    /// Whatever makes the points impossible to find (e.g. demonstrations of
    /// another dimension).
    fn find(
        &self,
        motion: &Trajectory,
        ctx: &QueryContext<'_, Skill>,
        rng: &mut StreamRng,
    ) -> Result<QueryPoints, PluginError>;
}

/// How the `stream` design scores a segment's label query: the uncertainty
/// a filter thresholds (larger: more worth asking about). A confirmed
/// segment scores 0 either way. The segment strategies' `stream_score`
/// parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SegmentScore {
    /// The demonstrations' disagreement over the segment: the variance
    /// across demonstrations of their DTW-aligned states, summed over
    /// dimensions ([`crate::variance_points::aligned_variance`] on M_LfD),
    /// averaged over the segment's samples (squared units of the data).
    #[default]
    Spread,
    /// A uniform draw in [0, 1) from the scoring stream: the baseline a
    /// filter must beat.
    Random,
}

/// A label-and-correction query strategy: a [`PointFinder`] driving the
/// [`SegmentLoop`].
pub struct SegmentQueries<F> {
    finder: F,
    lp: SegmentLoop,
    score: SegmentScore,
}

impl<F: PointFinder> SegmentQueries<F> {
    /// The strategy asking where `finder` says, dropping boundaries closer
    /// than `min_segment_s` (s); the stream design scores its segments by `score`.
    pub fn from_finder(finder: F, min_segment_s: f64, score: SegmentScore, names: FigureNames) -> Self {
        Self { lp: SegmentLoop::new(F::KIND, min_segment_s, names), finder, score }
    }

    /// The point finder.
    pub fn finder(&self) -> &F {
        &self.finder
    }

    /// The loop's state (segments and points of the current plan).
    pub fn segment_loop(&self) -> &SegmentLoop {
        &self.lp
    }
}

impl<F: PointFinder> QueryStrategy<Skill> for SegmentQueries<F> {
    fn name(&self) -> &'static str {
        F::KIND
    }
    fn select(
        &mut self,
        ctx: &QueryContext<'_, Skill>,
        budget: usize,
        rng: &mut StreamRng,
    ) -> Result<Vec<SkillQuery>, PluginError> {
        let finder = &self.finder;
        self.lp.select(ctx, budget, rng, |m, ctx, rng| finder.find(m, ctx, rng))
    }
    fn follow_up(
        &mut self,
        ctx: &QueryContext<'_, Skill>,
        query: &SkillQuery,
        answer: &SkillAnswer,
    ) -> Option<SkillQuery> {
        self.lp.follow_up(ctx, query, answer)
    }
    fn figures(&self) -> Vec<Figure> {
        self.lp.figures()
    }
    fn min_training_set(&self) -> usize {
        1
    }
    fn mission_step(
        &mut self,
        ctx: &QueryContext<'_, Skill>,
        _mission: &SkillQuery,
        step: usize,
        rng: &mut StreamRng,
    ) -> Result<Option<SkillQuery>, PluginError> {
        let finder = &self.finder;
        self.lp.mission_step(ctx, step, rng, |m, ctx, rng| finder.find(m, ctx, rng))
    }
    fn mission_follow_up(
        &mut self,
        ctx: &QueryContext<'_, Skill>,
        step: &SkillQuery,
        answer: &SkillAnswer,
    ) -> Option<SkillQuery> {
        self.lp.correction_after(ctx, step, answer)
    }
    /// Scores label queries and phase-window probes
    /// ([`SegmentLoop::score_labels`]), making the plan for this round's
    /// M_LfD first if no `select` or `mission_step` has (a stopping rule
    /// scores before the round's `select`). `random-points` then draws its
    /// points from the scoring stream.
    fn score_queries(
        &mut self,
        ctx: &QueryContext<'_, Skill>,
        queries: &[SkillQuery],
        rng: &mut StreamRng,
    ) -> Option<Result<Vec<f64>, PluginError>> {
        let finder = &self.finder;
        if let Err(e) = self.lp.prepare(ctx, rng, |m, ctx, rng| finder.find(m, ctx, rng)) {
            return Some(Err(e));
        }
        Some(self.lp.score_labels(ctx, queries, self.score, rng))
    }
    fn scores_queries(&self) -> bool {
        true
    }
}

/// The loop's state (see the module docs). A strategy owns one and passes
/// its point finder to [`SegmentLoop::select`].
pub struct SegmentLoop {
    plugin: &'static str,
    min_segment_s: f64,
    names: FigureNames,
    plan: Option<Plan>,
    /// Next segment of the current pass.
    cursor: usize,
    /// Next segment of the current stream mission.
    mission_cursor: usize,
    snapshot: Option<Snapshot>,
}

impl SegmentLoop {
    /// A loop for strategy `plugin` (named in errors).
    pub fn new(plugin: &'static str, min_segment_s: f64, names: FigureNames) -> Self {
        Self { plugin, min_segment_s, names, plan: None, cursor: 0, mission_cursor: 0, snapshot: None }
    }

    /// The segments of the current plan (empty before the first `select`).
    pub fn segments(&self) -> &[Segment] {
        self.plan.as_ref().map_or(&[], |p| &p.segments)
    }

    /// The query points of the current plan.
    pub fn points(&self) -> Option<&QueryPoints> {
        self.plan.as_ref().map(|p| &p.points)
    }

    /// M_LfD: the motion the segmentation was made on.
    fn initial_motion(&self, ctx: &QueryContext<'_, Skill>, rng: &mut StreamRng) -> Result<Trajectory, PluginError> {
        if ctx.data.corrections.is_empty() {
            return Ok(ctx.model.motion.clone());
        }
        // Resumed from a training set with corrections: refit on the demonstrations alone.
        let demos = SkillDataset { demos: ctx.data.demos.clone(), ..SkillDataset::default() };
        Ok(ctx.learner.fit(ctx.view, &demos, rng)?.motion)
    }

    /// Makes the plan for M_LfD (again when the demonstrations or the
    /// motion's length changed) and remembers the round for figures.
    fn prepare(
        &mut self,
        ctx: &QueryContext<'_, Skill>,
        rng: &mut StreamRng,
        find: impl FnOnce(&Trajectory, &QueryContext<'_, Skill>, &mut StreamRng) -> Result<QueryPoints, PluginError>,
    ) -> Result<(), PluginError> {
        let motion = &ctx.model.motion;
        if motion.len() < 2 {
            return Err(PluginError::precondition(
                self.plugin,
                format!("the model motion has {} samples; at least 2 are needed", motion.len()),
            ));
        }
        let key = (ctx.data.demos.len(), motion.len());
        if self.plan.as_ref().is_none_or(|p| p.key != key) {
            let initial = self.initial_motion(ctx, rng)?;
            let points = find(&initial, ctx, rng)?;
            let boundaries: Vec<f64> = points.windows.iter().map(|&w| slowest_instant(&initial, w)).collect();
            let segments = segments_between(&boundaries, initial.duration(), self.min_segment_s);
            self.plan = Some(Plan { key, initial, points, segments, spread: None });
            self.cursor = 0;
            self.mission_cursor = 0;
        }
        self.snapshot = Some(Snapshot {
            current: motion.clone(),
            labels: ctx.data.labels.clone(),
            kinematics: ctx.view.kinematics.clone(),
        });
        Ok(())
    }

    /// The `stream` design's step `step` of a mission
    /// ([`QueryStrategy::mission_step`]): the label query, on the current
    /// motion, of the next segment not yet confirmed; step 0 starts from the
    /// motion's beginning. `None`: the mission has no unconfirmed segment left.
    ///
    /// # Errors
    /// As [`SegmentLoop::select`].
    pub fn mission_step(
        &mut self,
        ctx: &QueryContext<'_, Skill>,
        step: usize,
        rng: &mut StreamRng,
        find: impl FnOnce(&Trajectory, &QueryContext<'_, Skill>, &mut StreamRng) -> Result<QueryPoints, PluginError>,
    ) -> Result<Option<SkillQuery>, PluginError> {
        self.prepare(ctx, rng, find)?;
        if step == 0 {
            self.mission_cursor = 0;
        }
        let confirmed = self.confirmed(ctx.data);
        let next = (self.mission_cursor..confirmed.len()).find(|&k| !confirmed[k]);
        Ok(next.map(|k| {
            self.mission_cursor = k + 1;
            self.label(ctx, k)
        }))
    }

    /// The correction that completes a *no* to the label query `step` (the
    /// stream design's [`QueryStrategy::mission_follow_up`]); nothing after a
    /// *yes*.
    pub fn correction_after(
        &self,
        ctx: &QueryContext<'_, Skill>,
        step: &SkillQuery,
        answer: &SkillAnswer,
    ) -> Option<SkillQuery> {
        let (SkillQuery::Label { segment, .. }, SkillAnswer::Label(false)) = (step, answer) else { return None };
        let (executed, motion_s) = Self::executed(ctx, segment);
        Some(SkillQuery::Correction { instance: ctx.view.target_instance, segment: *segment, motion_s, executed })
    }

    /// One score per label query of `queries` ([`SegmentScore`]), for the
    /// stream design's filter and the `max-score` stopping rule:
    /// * a label query of one of the current plan's segments scores 0 when
    ///   the segment is confirmed, else the segment's spread or a random draw;
    /// * a *probe* (a label query without executed samples, its segment in
    ///   fractions of the motion: `Domain::probe_queries` of the skill domain)
    ///   covers that phase window of M_LfD and scores 0 when every sample in
    ///   it lies in a confirmed segment, else the spread averaged over the
    ///   window's samples not yet confirmed, or a random draw;
    /// * any other query scores NaN (never asked).
    ///
    /// # Errors
    /// The demonstrations cannot be aligned to M_LfD (another dimension,
    /// non-finite values).
    pub fn score_labels(
        &mut self,
        ctx: &QueryContext<'_, Skill>,
        queries: &[SkillQuery],
        how: SegmentScore,
        rng: &mut StreamRng,
    ) -> Result<Vec<f64>, PluginError> {
        let confirmed = self.confirmed(ctx.data);
        let plugin = self.plugin;
        let Some(plan) = self.plan.as_mut() else { return Ok(vec![f64::NAN; queries.len()]) };
        if how == SegmentScore::Spread && plan.spread.is_none() {
            let spread =
                crate::variance_points::aligned_variance(&plan.initial, &ctx.data.demos, Default::default())
                    .map_err(|e| PluginError::failed(plugin, format!("aligning the demonstrations to M_LfD: {e}")))?;
            plan.spread = Some(spread);
        }
        let plan = &*plan;
        let t0 = plan.initial.t.first().copied().unwrap_or(0.0);
        // seconds from M_LfD's start of each sample, and whether a confirmed segment holds it
        let at: Vec<f64> = plan.initial.t.iter().map(|t| t - t0).collect();
        let settled: Vec<bool> = at
            .iter()
            .map(|&t| plan.segments.iter().zip(&confirmed).any(|(s, &c)| c && t >= s.start_s && t <= s.end_s))
            .collect();
        // the mean spread over the samples in [from, to] (only the unsettled ones if `open`); 0 without any
        let mean_spread = |from: f64, to: f64, open: bool| -> f64 {
            let Some(spread) = &plan.spread else { return f64::NAN };
            let inside: Vec<f64> = (0..at.len())
                .filter(|&i| at[i] >= from && at[i] <= to && !(open && settled[i]))
                .map(|i| spread[i])
                .collect();
            if inside.is_empty() { 0.0 } else { inside.iter().sum::<f64>() / inside.len() as f64 }
        };
        let mut out = Vec::with_capacity(queries.len());
        for q in queries {
            let SkillQuery::Label { segment, motion_s, executed, .. } = q else {
                out.push(f64::NAN);
                continue;
            };
            if executed.is_empty() {
                // a probe: a phase window of the task
                if motion_s.is_nan() || *motion_s <= 0.0 {
                    out.push(f64::NAN);
                    continue;
                }
                let duration = plan.initial.duration();
                let (from, to) = (segment.start_s / motion_s * duration, segment.end_s / motion_s * duration);
                let draw: f64 = if how == SegmentScore::Random { rng.r#gen() } else { 0.0 };
                let open = (0..at.len()).any(|i| at[i] >= from && at[i] <= to && !settled[i]);
                out.push(match (open, how) {
                    (false, _) => 0.0,
                    (true, SegmentScore::Random) => draw,
                    (true, SegmentScore::Spread) => mean_spread(from, to, true),
                });
                continue;
            }
            let Some(k) = plan.segments.iter().position(|s| same(s, segment)) else {
                out.push(f64::NAN);
                continue;
            };
            // the draw is made for every scored segment, so the stream does not depend on which are confirmed
            let draw: f64 = if how == SegmentScore::Random { rng.r#gen() } else { 0.0 };
            if confirmed[k] {
                out.push(0.0);
                continue;
            }
            out.push(match how {
                SegmentScore::Random => draw,
                SegmentScore::Spread => mean_spread(segment.start_s, segment.end_s, false),
            });
        }
        Ok(out)
    }

    /// The label query of `select` (see the module docs). `find` returns the
    /// query points of M_LfD.
    ///
    /// # Errors
    /// A motion with fewer than 2 samples, or an error of `find` or of
    /// refitting M_LfD.
    pub fn select(
        &mut self,
        ctx: &QueryContext<'_, Skill>,
        budget: usize,
        rng: &mut StreamRng,
        find: impl FnOnce(&Trajectory, &QueryContext<'_, Skill>, &mut StreamRng) -> Result<QueryPoints, PluginError>,
    ) -> Result<Vec<SkillQuery>, PluginError> {
        self.prepare(ctx, rng, find)?;
        if budget == 0 {
            return Ok(Vec::new());
        }
        let confirmed = self.confirmed(ctx.data);
        let n = confirmed.len();
        let next = (self.cursor..n).find(|&k| !confirmed[k]).or_else(|| (0..n).find(|&k| !confirmed[k]));
        Ok(match next {
            Some(k) => {
                self.cursor = k;
                vec![self.label(ctx, k)]
            }
            None => Vec::new(),
        })
    }

    /// Per segment: a *yes* was answered about a segment holding all of it
    /// (every instant inside it: M_LfD's samples strictly between its ends,
    /// or its midpoint when it holds none), and no *no* about any part of it
    /// since (see the module docs).
    fn confirmed(&self, data: &SkillDataset) -> Vec<bool> {
        let Some(plan) = &self.plan else { return Vec::new() };
        let t0 = plan.initial.t.first().copied().unwrap_or(0.0);
        plan.segments
            .iter()
            .map(|s| {
                let mut inside =
                    plan.initial.t.iter().map(|t| t - t0).filter(|&t| t > s.start_s + 1e-9 && t < s.end_s - 1e-9);
                let first = inside.next();
                let (first, last) = match (first, inside.next_back().or(first)) {
                    (Some(a), Some(b)) => (a, b),
                    _ => (0.5 * (s.start_s + s.end_s), 0.5 * (s.start_s + s.end_s)),
                };
                // from the latest label back: the first no about a part of it, or yes about all of it, decides
                for (l, yes) in data.labels.iter().rev() {
                    if l.start_s > last || l.end_s < first {
                        continue;
                    }
                    if !*yes {
                        return false;
                    }
                    if l.start_s <= first && l.end_s >= last {
                        return true;
                    }
                }
                false
            })
            .collect()
    }

    fn executed(ctx: &QueryContext<'_, Skill>, s: &Segment) -> (Trajectory, f64) {
        let m = &ctx.model.motion;
        let t0 = m.t[0];
        (m.slice(t0 + s.start_s, t0 + s.end_s), m.duration())
    }

    fn label(&self, ctx: &QueryContext<'_, Skill>, k: usize) -> SkillQuery {
        let segment = self.segments()[k];
        let (executed, motion_s) = Self::executed(ctx, &segment);
        SkillQuery::Label { instance: ctx.view.target_instance, segment, motion_s, executed }
    }

    /// The query that follows an answer (see the module docs).
    pub fn follow_up(
        &mut self,
        ctx: &QueryContext<'_, Skill>,
        query: &SkillQuery,
        answer: &SkillAnswer,
    ) -> Option<SkillQuery> {
        let SkillQuery::Label { segment, .. } = query else { return None };
        let k = self.segments().iter().position(|s| same(s, segment))?;
        match answer {
            SkillAnswer::Label(true) => {
                let confirmed = self.confirmed(ctx.data);
                match (k + 1..confirmed.len()).find(|&j| !confirmed[j]) {
                    Some(j) => {
                        self.cursor = j;
                        Some(self.label(ctx, j))
                    }
                    None => {
                        self.cursor = confirmed.len();
                        None
                    }
                }
            }
            SkillAnswer::Label(false) => {
                self.cursor = k + 1;
                self.correction_after(ctx, query, answer)
            }
            _ => None,
        }
    }

    /// The figures of the last selection: the query points on M_LfD, and
    /// M_LfD against the current (corrected) motion.
    pub fn figures(&self) -> Vec<Figure> {
        let (Some(plan), Some(snap)) = (&self.plan, &self.snapshot) else { return Vec::new() };
        let boundaries: Vec<f64> = plan.segments.iter().skip(1).map(|s| s.start_s).collect();
        let rel = |tr: &Trajectory| -> Vec<f64> { tr.t.iter().map(|t| t - tr.t[0]).collect() };
        let mut figs = Vec::new();
        // 1. Query points on M_LfD, per joint, with the score underneath.
        let mut panels = Vec::new();
        for (j, name) in plan.initial.names.iter().enumerate() {
            let mut p = joint_panel(name, plan.points.windows.clone(), boundaries.clone());
            p.series.push(
                Series::line(if j == 0 { "M_LfD" } else { "" }, rel(&plan.initial), plan.initial.column(j))
                    .with_color(INITIAL),
            );
            panels.push(p);
        }
        if let Some(sc) = &plan.points.score {
            let mut p = Panel {
                title: sc.title.clone(),
                x_label: "time (s)".into(),
                y_label: sc.y_label.clone(),
                spans: plan.points.windows.clone(),
                ..Panel::default()
            };
            p.series.push(Series::line("score", sc.x.clone(), sc.y.clone()).with_color(SCORE));
            if let (Some(th), Some(first), Some(last)) = (sc.threshold, sc.x.first(), sc.x.last()) {
                p.series.push(
                    Series::line(sc.threshold_label.clone(), vec![*first, *last], vec![th, th])
                        .with_color(BLACK)
                        .with_style(SeriesStyle::Dashed),
                );
            }
            panels.push(p);
        }
        figs.push(Figure::Chart(ChartFigure {
            name: self.names.points.into(),
            title: format!(
                "{} ({} windows, {} segments; dashed lines: segment boundaries)",
                self.names.points_title,
                plan.points.windows.len(),
                plan.segments.len()
            ),
            panels,
            columns: 4,
        }));
        // 2. The corrected motion.
        let corrected: Vec<(f64, f64)> = plan
            .segments
            .iter()
            .filter(|s| snap.labels.iter().any(|(l, y)| !*y && same(l, s)))
            .map(|s| (s.start_s, s.end_s))
            .collect();
        let asked = snap.labels.len();
        let no = snap.labels.iter().filter(|(_, y)| !*y).count();
        let mut panels = Vec::new();
        for (j, name) in plan.initial.names.iter().enumerate() {
            let mut p = joint_panel(name, corrected.clone(), boundaries.clone());
            p.series.push(
                Series::line(if j == 0 { "M_LfD" } else { "" }, rel(&plan.initial), plan.initial.column(j))
                    .with_color(INITIAL)
                    .with_style(SeriesStyle::Dashed),
            );
            p.series.push(
                Series::line(if j == 0 { "corrected" } else { "" }, rel(&snap.current), snap.current.column(j))
                    .with_color(CURRENT),
            );
            panels.push(p);
        }
        if let Some(kin) = snap.kinematics.as_deref() {
            panels.extend(ee_panels(kin, &plan.initial, &snap.current, &plan.segments));
        }
        figs.push(Figure::Chart(ChartFigure {
            name: "corrections".into(),
            title: format!(
                "Corrected motion: {asked} label queries ({no} no), {} segments corrected (shaded)",
                corrected.len()
            ),
            panels,
            columns: 4,
        }));
        figs
    }
}

/// A per-joint panel over time (rad) with shaded `spans` and dashed `vlines`.
fn joint_panel(name: &str, spans: Vec<(f64, f64)>, vlines: Vec<f64>) -> Panel {
    Panel { title: name.into(), x_label: "time (s)".into(), y_label: "rad".into(), spans, vlines, ..Panel::default() }
}

const INITIAL: [u8; 3] = [90, 90, 90];
const CURRENT: [u8; 3] = [214, 39, 40];
const SCORE: [u8; 3] = [31, 119, 180];
const BLACK: [u8; 3] = [0, 0, 0];

/// End-effector top (x–y) and side (x–z) views of M_LfD and the corrected
/// motion, with the segment boundaries of the corrected motion marked.
fn ee_panels(kin: &dyn Kinematics, initial: &Trajectory, current: &Trajectory, segments: &[Segment]) -> Vec<Panel> {
    let path = |tr: &Trajectory| -> Vec<[f64; 3]> { (0..tr.len()).map(|i| kin.forward(tr.sample(i))).collect() };
    let (pi, pc) = (path(initial), path(current));
    let t0 = current.t[0];
    let marks: Vec<[f64; 3]> =
        segments.iter().skip(1).map(|s| kin.forward(&current.interpolate(t0 + s.start_s))).collect();
    [(0, 1, "end effector, top view"), (0, 2, "end effector, side view")]
        .into_iter()
        .map(|(a, b, title)| {
            let proj = |pts: &[[f64; 3]]| project(pts, a, b);
            let mut p = Panel::projection(title, a, b);
            let (x, y) = proj(&pi);
            p.series.push(Series::line("", x, y).with_color(INITIAL).with_style(SeriesStyle::Dashed));
            let (x, y) = proj(&pc);
            p.series.push(Series::line("", x, y).with_color(CURRENT));
            let (x, y) = proj(&marks);
            p.series.push(Series::points(if b == 1 { "boundaries" } else { "" }, x, y).with_color(BLACK));
            p
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skill_test_utils::{FixedMotion, view};

    #[test]
    fn segments_run_between_boundaries_and_to_the_end() {
        let s = segments_between(&[1.0, 2.5], 4.0, 0.2);
        let v: Vec<(f64, f64)> = s.iter().map(|s| (s.start_s, s.end_s)).collect();
        assert_eq!(v, vec![(0.0, 1.0), (1.0, 2.5), (2.5, 4.0)]);
        // A boundary at the very end adds no empty segment; none: one segment.
        assert_eq!(segments_between(&[3.9], 4.0, 0.2).len(), 1);
        assert_eq!(segments_between(&[], 4.0, 0.2), vec![Segment { start_s: 0.0, end_s: 4.0 }]);
        // Unsorted boundaries work too.
        let s = segments_between(&[3.0, 1.0], 4.0, 0.2);
        assert_eq!(s.iter().map(|s| s.end_s).collect::<Vec<_>>(), vec![1.0, 3.0, 4.0]);
    }

    #[test]
    fn boundaries_are_where_the_motion_is_slowest() {
        // x = cos(πt): at rest at t = 0, 1, 2, 3 (s), fastest in between.
        let m =
            crate::skill_test_utils::sampled(2, 3.0, 100.0, |t, j| (j + 1) as f64 * (std::f64::consts::PI * t).cos());
        assert!((slowest_instant(&m, (0.6, 1.3)) - 1.0).abs() < 1e-9);
        assert!((slowest_instant(&m, (1.2, 1.4)) - 1.2).abs() < 1e-9, "the edge nearest the stop");
        assert!((slowest_instant(&m, (2.5, 3.0)) - 3.0).abs() < 1e-9);
        assert_eq!(slowest_instant(&m, (1.234, 1.234)), 1.234, "a window without samples is its start");
    }

    /// Runs the loop against a scripted teacher: `wrong[k]` segments answer
    /// no until corrected `fixes[k]` times. Returns the queries asked, per round.
    fn run_loop(wrong: &[usize], rounds: usize) -> Vec<Vec<String>> {
        let v = view(1, 0, 100.0);
        let learner = FixedMotion::ramp(4.0);
        let mut data = SkillDataset::default();
        data.demos.push(learner.0.clone());
        let mut lp = SegmentLoop::new("test", 0.2, FigureNames { points: "p", points_title: "t" });
        let mut corrections = [0usize; 3];
        let mut log = Vec::new();
        let find = |_: &Trajectory, _: &QueryContext<'_, Skill>, _: &mut StreamRng| {
            Ok(QueryPoints { windows: vec![(0.5, 1.0), (2.0, 2.5)], score: None })
        };
        for round in 0..rounds {
            let model = learner.fit(&v, &data, &mut stream(0, "f", 0)).unwrap();
            let ctx = QueryContext { view: &v, data: &data, model: &model, learner: &learner, round, pool: &[] };
            let mut rng = stream(0, "s", round as u64);
            let qs = lp.select(&ctx, 1, &mut rng, find).unwrap();
            if qs.is_empty() {
                break;
            }
            let mut asked = Vec::new();
            let mut answered = Vec::new();
            let mut next = qs.into_iter().next();
            while let Some(q) = next.take() {
                let (k, a) = match &q {
                    SkillQuery::Label { segment, executed, .. } => {
                        assert!((executed.t[0] - segment.start_s).abs() < 1e-9);
                        let k = lp.segments().iter().position(|s| s == segment).unwrap();
                        asked.push(format!("L{k}"));
                        (k, SkillAnswer::Label(corrections[k] >= wrong[k]))
                    }
                    SkillQuery::Correction { segment, .. } => {
                        let k = lp.segments().iter().position(|s| s == segment).unwrap();
                        asked.push(format!("C{k}"));
                        corrections[k] += 1;
                        (k, SkillAnswer::Correction(learner.0.slice(segment.start_s, segment.end_s)))
                    }
                    other => panic!("{other:?}"),
                };
                let _ = k;
                next = lp.follow_up(&ctx, &q, &a);
                answered.push((q, a));
            }
            for (q, a) in answered {
                data.push(q, a);
            }
            log.push(asked);
        }
        log
    }

    #[test]
    fn a_pass_asks_every_segment_in_order_when_all_are_right() {
        assert_eq!(run_loop(&[0, 0, 0], 5), vec![vec!["L0", "L1", "L2"]]);
    }

    #[test]
    fn no_is_corrected_then_the_pass_continues_and_a_new_pass_rechecks() {
        // Segment 1 needs one correction, segment 2 two.
        let log = run_loop(&[0, 1, 2], 10);
        assert_eq!(
            log,
            vec![
                vec!["L0", "L1", "C1"],
                vec!["L2", "C2"],
                // new pass: only the corrected segments are asked again
                vec!["L1", "L2", "C2"],
                vec!["L2"],
            ]
        );
    }

    #[test]
    fn figures_show_points_and_corrections() {
        let log = run_loop(&[1, 0, 0], 1);
        assert_eq!(log, vec![vec!["L0", "C0"]]);
        let v = view(1, 0, 100.0);
        let learner = FixedMotion::ramp(4.0);
        let data = SkillDataset { demos: vec![learner.0.clone()], ..SkillDataset::default() };
        let model = learner.fit(&v, &data, &mut stream(0, "f", 0)).unwrap();
        let ctx = QueryContext { view: &v, data: &data, model: &model, learner: &learner, round: 1, pool: &[] };
        let mut lp = SegmentLoop::new("test", 0.2, FigureNames { points: "pts", points_title: "t" });
        assert!(lp.figures().is_empty());
        lp.select(&ctx, 1, &mut stream(0, "s", 0), |_, _, _| {
            Ok(QueryPoints {
                windows: vec![(1.0, 1.5)],
                score: Some(ScoreTrace {
                    threshold: Some(0.5),
                    ..ScoreTrace::steps("s", "y", [(0.0, 4.0, 1.0)].into_iter())
                }),
            })
        })
        .unwrap();
        let figs = lp.figures();
        let names: Vec<&str> = figs.iter().map(Figure::name).collect();
        assert_eq!(names, vec!["pts", "corrections"]);
        let Figure::Chart(c) = &figs[0] else { panic!() };
        assert_eq!(c.panels.len(), 2, "one joint and the score panel");
        assert_eq!(c.panels[0].spans, vec![(1.0, 1.5)]);
        // One boundary, inside the window (the ramp is equally fast everywhere).
        assert_eq!(c.panels[0].vlines.len(), 1);
        assert!((1.0..=1.5).contains(&c.panels[0].vlines[0]), "{:?}", c.panels[0].vlines);
    }

    #[test]
    fn budget_zero_asks_nothing_and_a_short_motion_is_an_error() {
        let v = view(1, 0, 100.0);
        let learner = FixedMotion::ramp(4.0);
        let data = SkillDataset { demos: vec![learner.0.clone()], ..SkillDataset::default() };
        let model = learner.fit(&v, &data, &mut stream(0, "f", 0)).unwrap();
        let ctx = QueryContext { view: &v, data: &data, model: &model, learner: &learner, round: 1, pool: &[] };
        let mut lp = SegmentLoop::new("test", 0.2, FigureNames { points: "p", points_title: "t" });
        let none = |_: &Trajectory, _: &QueryContext<'_, Skill>, _: &mut StreamRng| Ok(QueryPoints::default());
        assert!(lp.select(&ctx, 0, &mut stream(0, "s", 0), none).unwrap().is_empty());
        let short = FixedMotion(Trajectory { names: vec!["x".into()], t: vec![0.0], data: vec![0.0] });
        let model = short.fit(&v, &data, &mut stream(0, "f", 0)).unwrap();
        let ctx = QueryContext { view: &v, data: &data, model: &model, learner: &short, round: 1, pool: &[] };
        assert!(matches!(lp.select(&ctx, 1, &mut stream(0, "s", 0), none), Err(PluginError::Precondition { .. })));
    }

    /// Asks at 0.5 s and 2.0 s of whatever motion it is given.
    struct TwoWindows;
    impl PointFinder for TwoWindows {
        const KIND: &'static str = "two-windows";
        fn find(
            &self,
            _: &Trajectory,
            _: &QueryContext<'_, Skill>,
            _: &mut StreamRng,
        ) -> Result<QueryPoints, PluginError> {
            Ok(QueryPoints { windows: vec![(0.5, 0.5), (2.0, 2.0)], score: None })
        }
    }

    #[test]
    fn probes_score_the_unconfirmed_part_of_each_phase_window_as_a_direct_mean() {
        use alfd_framework::domain::Domain;
        let v = view(1, 0, 100.0);
        let learner = FixedMotion::ramp(4.0);
        // two demonstrations that disagree more and more over time (x = t and x = t + t²/4)
        let other = crate::skill_test_utils::sampled(1, 4.0, 100.0, |t, _| t + t * t / 4.0);
        let mut data = SkillDataset { demos: vec![learner.0.clone(), other], ..SkillDataset::default() };
        // the middle segment [0.5, 2.0] is confirmed
        data.labels.push((Segment { start_s: 0.5, end_s: 2.0 }, true));
        let model = learner.fit(&v, &data, &mut stream(0, "f", 0)).unwrap();
        let ctx = QueryContext { view: &v, data: &data, model: &model, learner: &learner, round: 1, pool: &[] };
        let names = FigureNames { points: "p", points_title: "t" };
        let probes = Skill::probe_queries(&v, 4, &mut stream(0, "p", 0));
        assert_eq!(probes.len(), 4);
        // no select before: scoring makes the plan itself
        let mut spread = SegmentQueries::from_finder(TwoWindows, 0.2, SegmentScore::Spread, names);
        let got = spread.score_queries(&ctx, &probes, &mut stream(0, "s", 0)).unwrap().unwrap();
        let segments = spread.segment_loop().segments().to_vec();
        assert_eq!(segments.len(), 3, "{segments:?}");
        // direct: the aligned variance per sample, averaged over the window's samples outside [0.5, 2.0]
        let var = crate::variance_points::aligned_variance(&learner.0, &data.demos, Default::default()).unwrap();
        let direct = |from: f64, to: f64| -> f64 {
            let inside: Vec<f64> = (0..learner.0.len())
                .filter(|&i| {
                    let t = learner.0.t[i];
                    t >= from && t <= to && !(0.5..=2.0).contains(&t)
                })
                .map(|i| var[i])
                .collect();
            if inside.is_empty() { 0.0 } else { inside.iter().sum::<f64>() / inside.len() as f64 }
        };
        // phase windows of 1 s each on the 4 s motion: [1, 2] lies inside the confirmed segment
        let want = [direct(0.0, 1.0), 0.0, direct(2.0, 3.0), direct(3.0, 4.0)];
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < 1e-12, "{got:?} vs {want:?}");
        }
        assert!(want[3] > want[0] && want[3] > want[2], "the demonstrations part most at the end: {want:?}");
        // a plan segment's label query scores as before: 0 confirmed, else its whole mean
        let labels: Vec<SkillQuery> = (0..3).map(|k| spread.lp.label(&ctx, k)).collect();
        let scored = spread.score_queries(&ctx, &labels, &mut stream(0, "s", 1)).unwrap().unwrap();
        assert_eq!(scored[1], 0.0);
        let whole = |a: f64, b: f64| {
            let inside: Vec<f64> =
                (0..var.len()).filter(|&i| learner.0.t[i] >= a && learner.0.t[i] <= b).map(|i| var[i]).collect();
            inside.iter().sum::<f64>() / inside.len() as f64
        };
        assert!((scored[2] - whole(2.0, 4.0)).abs() < 1e-12, "{scored:?}");
        // random scores: 0 where the window is confirmed, draws elsewhere
        let mut random = SegmentQueries::from_finder(TwoWindows, 0.2, SegmentScore::Random, names);
        let r = random.score_queries(&ctx, &probes, &mut stream(0, "s", 0)).unwrap().unwrap();
        assert_eq!(r[1], 0.0);
        assert!(r.iter().enumerate().all(|(i, x)| i == 1 || (0.0..1.0).contains(x)), "{r:?}");
        // everything confirmed: every probe scores 0, so max-score fires
        data.labels.extend(segments.iter().map(|&s| (s, true)));
        let ctx = QueryContext { view: &v, data: &data, model: &model, learner: &learner, round: 2, pool: &[] };
        let all = spread.score_queries(&ctx, &probes, &mut stream(0, "s", 2)).unwrap().unwrap();
        assert_eq!(all, vec![0.0; 4]);
    }

    #[test]
    fn a_yes_about_a_longer_segment_confirms_what_lies_inside_it_and_halves_do_not_add_up() {
        let v = view(1, 0, 100.0);
        let learner = FixedMotion::ramp(4.0);
        let mut data = SkillDataset { demos: vec![learner.0.clone()], ..SkillDataset::default() };
        let model = learner.fit(&v, &data, &mut stream(0, "f", 0)).unwrap();
        let names = FigureNames { points: "p", points_title: "t" };
        // this plan's segments: [0, 0.5], [0.5, 2], [2, 4]
        let mut s = SegmentQueries::from_finder(TwoWindows, 0.2, SegmentScore::Spread, names);
        let ctx = QueryContext { view: &v, data: &data, model: &model, learner: &learner, round: 1, pool: &[] };
        let first = s.select(&ctx, 1, &mut stream(0, "s", 0)).unwrap();
        assert_eq!(first.len(), 1);
        assert_eq!(s.segment_loop().segments().len(), 3);
        let mut push = |segment: (f64, f64), yes: bool| {
            data.labels.push((Segment { start_s: segment.0, end_s: segment.1 }, yes));
            s.lp.confirmed(&data)
        };
        // another strategy's yes over [0, 2.2] holds the first two; the third is only partly inside it
        assert_eq!(push((0.0, 2.2), true), [true, true, false]);
        // a yes over [1.2, 4] holds the third; the second is still held by the earlier yes
        assert_eq!(push((1.2, 4.0), true), [true, true, true]);
        // a later no over [1.5, 3] un-confirms the two segments it reaches into
        assert_eq!(push((1.5, 3.0), false), [true, false, false]);
        // two yes about the halves of [0.5, 2] do not confirm it; a yes about the whole does
        push((0.5, 1.2), true);
        assert_eq!(push((1.2, 2.0), true), [true, false, false], "halves are not the whole");
        assert_eq!(push((0.5, 2.0), true), [true, true, false]);
        // select asks about what is not confirmed, and nothing once everything is
        let ctx = QueryContext { view: &v, data: &data, model: &model, learner: &learner, round: 2, pool: &[] };
        let next = s.select(&ctx, 1, &mut stream(0, "s", 1)).unwrap();
        assert!(matches!(&next[..], [SkillQuery::Label { segment, .. }] if segment.start_s == 2.0), "{next:?}");
        data.labels.push((Segment { start_s: 2.0, end_s: 4.0 }, true));
        let ctx = QueryContext { view: &v, data: &data, model: &model, learner: &learner, round: 3, pool: &[] };
        assert!(s.select(&ctx, 1, &mut stream(0, "s", 2)).unwrap().is_empty());
    }
}
