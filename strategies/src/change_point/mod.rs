//! `change-point`: label queries at the change points of the learned motion,
//! corrective demonstrations where the answer is no — Lekha's thesis §3.7
//! (Baxter pick-and-place and writing).
//!
//! **Change points** (§3.7.2, [`change_points`] / [`detect`]): of the motion
//! M_LfD learned from the demonstrations (the smoothed DBA average),
//! 1. the second derivative of each joint (three-point finite differences);
//! 2. its standard deviation over consecutive windows of `window_s` = 0.5 s;
//! 3. the mean of those standard deviations over all windows;
//! 4. windows whose standard deviation is above the mean are change points;
//!    adjacent ones are merged into one change point.
//!
//! The thesis does not say how the joints' statistics are combined; the
//! default `combine = "norm"` scores a window by `sqrt(Σ_j std_j²)`, the
//! standard deviation of the joint-space acceleration vector, so one mean
//! threshold applies to the whole arm; `combine = "any"` thresholds each
//! joint against its own mean and takes the union. For minimum-jerk moves
//! the acceleration changes fastest where the arm stops at a waypoint, so
//! change points fall where subtasks end (grasp, place, pen down / up).
//!
//! **Queries** (§3.7.3, [`crate::segment_loop`]): execute the current motion;
//! at each change point in order ask a label query about the segment since
//! the previous one; on "no" ask a demonstration query for that segment;
//! the learner splices the correction in with blending at the seams
//! (`alfd_learners::dba::splice`); continue until every segment is
//! confirmed (the arm then stops) or the arm's `max_queries` / `rounds` run
//! out.
//!
//! Deviations and choices: a segment ends at the slowest instant inside a
//! change-point window (where M_LfD comes closest to a stop, so the stop the
//! change point marks belongs to the subtask it ends; see
//! [`crate::segment_loop::slowest_instant`]); one correction per round (the learner refits after each, so later
//! labels are asked about the corrected motion, as on the robot); segments
//! that were corrected are asked about again in the next pass instead of
//! being assumed right. Deterministic: the random stream is only used if
//! M_LfD has to be refitted.

mod detect;
mod params;

pub use detect::{Combine, Detection, Window, change_points, detect, second_derivative};
pub use params::ChangePointParams;

use crate::segment_loop::{FigureNames, PointFinder, QueryPoints, ScoreTrace, SegmentQueries};
use alfd_skill::prelude::*;

/// Where `change-point` asks: the change points of M_LfD (§3.7.2).
#[derive(Debug, Clone)]
pub struct ChangePoints {
    params: ChangePointParams,
}

impl PointFinder for ChangePoints {
    const KIND: &'static str = "change-point";
    fn find(
        &self,
        motion: &Trajectory,
        _ctx: &QueryContext<'_, Skill>,
        _rng: &mut StreamRng,
    ) -> Result<QueryPoints, PluginError> {
        Ok(query_points(&self.params, motion))
    }
}

/// The `change-point` strategy (see the [module docs](self)).
pub type ChangePointQueries = SegmentQueries<ChangePoints>;

impl ChangePointQueries {
    /// The strategy with validated `params`.
    ///
    /// # Errors
    /// The first parameter that fails [`ChangePointParams::validate`].
    pub fn new(params: ChangePointParams) -> Result<Self, ParamError> {
        params.check()?;
        let names = FigureNames {
            points: "change_points",
            points_title: "Change points of M_LfD: windows whose second-derivative std is above the mean",
        };
        Ok(Self::from_finder(ChangePoints { params: params.clone() }, params.min_segment_s, params.stream_score, names))
    }

    /// The query points of `motion` (the detector's change points), with the window scores.
    pub fn query_points(&self, motion: &Trajectory) -> QueryPoints {
        query_points(&self.finder().params, motion)
    }
}

fn query_points(params: &ChangePointParams, motion: &Trajectory) -> QueryPoints {
    let det = detect(motion, params.window_s, params.combine);
    let (title, y_label) = match params.combine {
        Combine::Norm => ("second-derivative std per window", "rad/s²"),
        Combine::Any => ("largest per-joint std / joint mean", "ratio"),
    };
    let score = ScoreTrace {
        threshold: Some(det.threshold),
        threshold_label: "threshold (mean)".into(),
        ..ScoreTrace::steps(title, y_label, det.windows.iter().map(|w| (w.start_s, w.end_s, w.score)))
    };
    QueryPoints { windows: det.change_points, score: Some(score) }
}

/// Registers `change-point`.
pub fn register(registry: &mut Registry) -> Result<(), alfd_framework::error::RegistryError> {
    registry.domain_mut::<alfd_skill::Skill>()?.strategies.add(
        "change-point",
        "label queries at change points of the learned motion, corrections where the answer is no (Lekha §3.7)",
        |p: ChangePointParams, ctx| {
            Ok(Box::new(ChangePointQueries::new(p).map_err(|e| ConfigError::from_param(ctx.key, e))?))
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skill_test_utils::{FixedMotion, sampled, view};
    use alfd_skill::Segment;

    /// Rest, a minimum-jerk move over [1, 2.5] s, rest, a move back over [4, 5.5] s, rest.
    fn two_moves() -> Trajectory {
        let mj = |u: f64| {
            let u = u.clamp(0.0, 1.0);
            u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
        };
        sampled(1, 7.0, 100.0, move |t, _| mj((t - 1.0) / 1.5) - mj((t - 4.0) / 1.5))
    }

    #[test]
    fn asks_about_segments_between_the_stops_at_change_points() {
        let v = view(1, 0, 100.0);
        let learner = FixedMotion(two_moves());
        let data = SkillDataset { demos: vec![learner.0.clone()], ..SkillDataset::default() };
        let model = learner.fit(&v, &data, &mut stream(0, "f", 0)).unwrap();
        let ctx = QueryContext { view: &v, data: &data, model: &model, learner: &learner, round: 1, pool: &[] };
        let mut s = ChangePointQueries::new(ChangePointParams::default()).unwrap();
        let q = s.select(&ctx, 1, &mut stream(0, "s", 0)).unwrap();
        assert_eq!(q.len(), 1);
        let SkillQuery::Label { segment, executed, motion_s, instance } = &q[0] else { panic!("{q:?}") };
        assert_eq!((*instance, *motion_s), (0, 7.0));
        assert_eq!(segment.start_s, 0.0);
        assert_eq!(executed.t.last().copied(), Some(segment.end_s));
        // Every boundary is a stop: the arm is at rest there (speed ~ 0).
        let segs: Vec<Segment> = s.segment_loop().segments().to_vec();
        assert!(segs.len() >= 3, "{segs:?}");
        let m = two_moves();
        for b in segs.iter().skip(1).map(|s| s.start_s) {
            let (x0, x1) = (m.interpolate(b - 0.01)[0], m.interpolate(b + 0.01)[0]);
            assert!((x1 - x0).abs() / 0.02 < 0.05, "boundary {b} s is not at rest");
        }
        // "no" → a correction of the same segment; "yes" → the next segment's label.
        match s.follow_up(&ctx, &q[0], &SkillAnswer::Label(false)) {
            Some(SkillQuery::Correction { segment: c, .. }) => assert_eq!(c, *segment),
            other => panic!("{other:?}"),
        }
        match s.follow_up(&ctx, &q[0], &SkillAnswer::Label(true)) {
            Some(SkillQuery::Label { segment: n, .. }) => assert_eq!(n, segs[1]),
            other => panic!("{other:?}"),
        }
        assert!(s.figures().iter().any(|f| f.name() == "change_points"));
    }

    #[test]
    fn rejects_bad_params_at_build() {
        let p = ChangePointParams { window_s: 0.0, ..ChangePointParams::default() };
        assert_eq!(ChangePointQueries::new(p).err().map(|e| e.field), Some("window_s".into()));
    }
}
