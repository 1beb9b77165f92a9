//! `random-points`: label queries at random instants of the learned motion —
//! the uninformed baseline for `change-point` and `variance-points`.
//!
//! `n_points` instants are drawn uniformly over M_LfD's duration (default:
//! as many as the change-point detector finds with `window_s`, so the
//! strategies ask about as many segments), sorted, and used as segment
//! boundaries; the query loop is the same as `change-point`'s
//! ([`crate::segment_loop`]). The draw comes from the arm's selection
//! stream of the round the segmentation is made in.

use crate::change_point::change_points;
use crate::segment_loop::{FigureNames, PointFinder, QueryPoints, SegmentQueries};
use alfd_skill::prelude::*;
use rand::Rng;

alfd_framework::params! {
    /// Parameters of [`RandomPoints`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct RandomPointsParams {
        /// instants to draw uniformly over the motion; 0 = as many as change-point finds with window_s
        #[max = 10_000]
        pub n_points: usize = 0,
        /// window of the change-point detector, used for the default n_points (s), > 0
        pub window_s: f64 = 0.5,
        /// boundaries closer than this to the previous one or to the motion's end are dropped (s)
        pub min_segment_s: f64 = 0.2,
        /// stream design: a segment's label query scores its demonstrations' aligned variance (spread) or a
        /// uniform random draw (random); a confirmed segment scores 0
        pub stream_score: crate::segment_loop::SegmentScore = Default::default(),
    }
}

impl Params for RandomPointsParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::positive("window_s", self.window_s)?;
        check::non_negative("min_segment_s", self.min_segment_s)
    }
}

/// Where `random-points` asks: uniform random instants.
#[derive(Debug, Clone)]
pub struct RandomInstants {
    params: RandomPointsParams,
}

impl PointFinder for RandomInstants {
    const KIND: &'static str = "random-points";
    fn find(
        &self,
        motion: &Trajectory,
        _ctx: &QueryContext<'_, Skill>,
        rng: &mut StreamRng,
    ) -> Result<QueryPoints, PluginError> {
        Ok(random_instants(&self.params, motion, rng))
    }
}

/// The `random-points` strategy (see the [module docs](self)).
pub type RandomPoints = SegmentQueries<RandomInstants>;

impl RandomPoints {
    /// The strategy with validated `params`.
    ///
    /// # Errors
    /// The first parameter that fails [`RandomPointsParams::validate`].
    pub fn new(params: RandomPointsParams) -> Result<Self, ParamError> {
        params.check()?;
        let names = FigureNames { points: "random_points", points_title: "Query points of M_LfD: random instants" };
        Ok(Self::from_finder(
            RandomInstants { params: params.clone() },
            params.min_segment_s,
            params.stream_score,
            names,
        ))
    }
}

fn random_instants(params: &RandomPointsParams, motion: &Trajectory, rng: &mut StreamRng) -> QueryPoints {
    let n = if params.n_points > 0 { params.n_points } else { change_points(motion, params.window_s).len().max(1) };
    let dur = motion.duration();
    let mut t: Vec<f64> = (0..n).map(|_| rng.gen_range(0.0..=dur.max(f64::MIN_POSITIVE))).collect();
    t.sort_by(f64::total_cmp);
    QueryPoints { windows: t.into_iter().map(|x| (x, x)).collect(), score: None }
}

/// Registers `random-points`.
pub fn register(registry: &mut Registry) -> Result<(), alfd_framework::error::RegistryError> {
    registry.domain_mut::<alfd_skill::Skill>()?.strategies.add(
        "random-points",
        "label queries at random instants of the learned motion, corrections where the answer is no (baseline)",
        |p: RandomPointsParams, ctx| {
            Ok(Box::new(RandomPoints::new(p).map_err(|e| ConfigError::from_param(ctx.key, e))?))
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skill_test_utils::sampled;
    use alfd_framework::params::ParamDocs;

    #[test]
    fn draws_sorted_instants_inside_the_motion_reproducibly() {
        let m = sampled(1, 6.0, 100.0, |t, _| t.sin());
        let p = RandomPointsParams { n_points: 7, ..RandomPointsParams::default() };
        let a = random_instants(&p, &m, &mut stream(1, "s", 0));
        assert_eq!(a.windows.len(), 7);
        assert!(a.windows.windows(2).all(|w| w[0].0 <= w[1].0));
        assert!(a.windows.iter().all(|&(x, y)| x == y && (0.0..=6.0).contains(&x)));
        assert_eq!(a, random_instants(&p, &m, &mut stream(1, "s", 0)));
        assert_ne!(a, random_instants(&p, &m, &mut stream(2, "s", 0)));
    }

    #[test]
    fn default_count_follows_the_change_point_detector() {
        // Acceleration switches at 1.2 and 3.3 s: two change points.
        let m = sampled(1, 5.0, 100.0, |t, _| {
            if t < 1.2 {
                t * t
            } else if t < 3.3 {
                1.44 + 2.4 * (t - 1.2)
            } else {
                6.48 + 2.4 * (t - 3.3) - (t - 3.3).powi(2)
            }
        });
        let pts = random_instants(&RandomPointsParams::default(), &m, &mut stream(0, "s", 0));
        assert_eq!(pts.windows.len(), change_points(&m, 0.5).len());
        assert_eq!(pts.windows.len(), 2);
    }

    #[test]
    fn each_rule_rejects() {
        let d = RandomPointsParams::default;
        let field = |p: RandomPointsParams| p.check().unwrap_err().field;
        assert_eq!(field(RandomPointsParams { n_points: 20_000, ..d() }), "n_points");
        assert_eq!(field(RandomPointsParams { window_s: f64::NAN, ..d() }), "window_s");
        assert_eq!(field(RandomPointsParams { min_segment_s: -1.0, ..d() }), "min_segment_s");
        RandomPointsParams::default().validate().unwrap();
        assert_eq!(toml::Table::try_from(d()).unwrap().len(), RandomPointsParams::DOCS.len());
    }
}
