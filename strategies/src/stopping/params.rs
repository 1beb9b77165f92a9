//! Parameters of the stopping rules.

use alfd_framework::error::ParamError;
use alfd_framework::params::{Params, check};

alfd_framework::params! {
    /// Parameters of [`super::MaxQueries`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct MaxQueriesParams {
        /// stop after the first round whose training set holds at least this many queries (seed set and follow-ups included), ≥ 1; unlike `max_queries` the round's batch is never cut short
        #[max = 1_000_000]
        pub queries: usize = 20,
    }
}

impl Params for MaxQueriesParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::at_least("queries", self.queries, 1)
    }
}

alfd_framework::params! {
    /// Parameters of [`super::MaxEffort`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct MaxEffortParams {
        /// the kind of teacher effort summed over the answers (navigation: `demonstrations`, `demo_cells`, `demo_m`; skills: `labels`, `demo_seconds`; a person's `teacher_seconds`)
        pub effort: String = "demo_cells".to_string(),
        /// stop after the first round whose effort of that kind is at least this (> 0)
        pub max: f64 = 1000.0,
    }
}

impl Params for MaxEffortParams {
    fn validate(&self) -> Result<(), ParamError> {
        if self.effort.is_empty() {
            return Err(ParamError::new("effort", "\"\"", "the name of an effort kind, e.g. demo_cells"));
        }
        check::positive("max", self.max)
    }
}

alfd_framework::params! {
    /// Parameters of [`super::Plateau`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct PlateauParams {
        /// the learner-visible number watched: `training_cost_ratio` (navigation: the demonstrations' mean cost ratio under the learned cost) or a learner diagnostic (LEARCH: `training_objective_last`, ...)
        pub proxy: String = "training_cost_ratio".to_string(),
        /// rounds in a row whose relative change |p(t) − p(t−1)| ÷ |p(t−1)| must stay below `tol`, ≥ 1
        #[max = 1_000]
        pub window: usize = 2,
        /// the relative change below which a round counts as flat (> 0)
        pub tol: f64 = 0.01,
    }
}

impl Params for PlateauParams {
    fn validate(&self) -> Result<(), ParamError> {
        if self.proxy.is_empty() {
            return Err(ParamError::new("proxy", "\"\"", "the name of a proxy, e.g. training_cost_ratio"));
        }
        check::at_least("window", self.window, 1)?;
        check::positive("tol", self.tol)
    }
}

alfd_framework::params! {
    /// Parameters of [`super::MaxScore`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct MaxScoreParams {
        /// stop when the largest of the strategy's scores over the probe set is below this (finite; in the strategy's own units: novelty's density scores, qbb's committee spread, the skill segment strategies' aligned variance, ...; with `relative`, a fraction of round 0's largest score)
        pub threshold: f64 = 0.1,
        /// probe queries drawn once per arm and repetition from the learner's view (navigation: random start–goal pairs; skills: equal phase windows of the task), scored every round, ≥ 1
        #[max = 100_000]
        pub probes: usize = 64,
        /// read `threshold` as a fraction (0 < threshold ≤ 1) of the largest probe score at the arm's first check (round 0), so one value serves strategies and worlds whose scores differ in scale
        pub relative: bool = false,
    }
}

impl Params for MaxScoreParams {
    fn validate(&self) -> Result<(), ParamError> {
        if !self.threshold.is_finite() {
            return Err(ParamError::new("threshold", self.threshold, "a finite number"));
        }
        if self.relative && !(self.threshold > 0.0 && self.threshold <= 1.0) {
            return Err(ParamError::new(
                "threshold",
                self.threshold,
                "with relative = true, a fraction of round 0's largest score in (0, 1]",
            ));
        }
        check::at_least("probes", self.probes, 1)
    }
}

alfd_framework::params! {
    /// Parameters of [`super::StablePredictions`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct StablePredictionsParams {
        /// rounds in a row whose model must differ from the one before by less than `tol`, ≥ 1
        #[max = 1_000]
        pub window: usize = 2,
        /// the mean relative change Σ|new − old| ÷ Σ|old| of the model's predictions (navigation: the learned costmap; skills: the learned motion, time-normalised) below which a round counts as stable (> 0)
        pub tol: f64 = 0.02,
    }
}

impl Params for StablePredictionsParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::at_least("window", self.window, 1)?;
        check::positive("tol", self.tol)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(e: ParamError) -> (String, String) {
        (e.field, e.value)
    }

    #[test]
    fn defaults_are_valid() {
        MaxQueriesParams::default().validate().unwrap();
        MaxEffortParams::default().validate().unwrap();
        PlateauParams::default().validate().unwrap();
        MaxScoreParams::default().validate().unwrap();
        StablePredictionsParams::default().validate().unwrap();
    }

    #[test]
    fn rejects_zero_queries() {
        let e = MaxQueriesParams { queries: 0 }.validate().unwrap_err();
        assert_eq!(field_of(e), ("queries".into(), "0".into()));
    }

    #[test]
    fn rejects_empty_effort_and_non_positive_max() {
        let e = MaxEffortParams { effort: String::new(), ..Default::default() }.validate().unwrap_err();
        assert_eq!(e.field, "effort");
        for m in [0.0, -1.0, f64::NAN] {
            let e = MaxEffortParams { max: m, ..Default::default() }.validate().unwrap_err();
            assert_eq!(e.field, "max", "{m}");
        }
    }

    #[test]
    fn rejects_bad_plateau_window_tol_and_proxy() {
        assert_eq!(PlateauParams { window: 0, ..Default::default() }.validate().unwrap_err().field, "window");
        for t in [0.0, -0.1, f64::NAN] {
            assert_eq!(PlateauParams { tol: t, ..Default::default() }.validate().unwrap_err().field, "tol", "{t}");
        }
        assert_eq!(PlateauParams { proxy: String::new(), ..Default::default() }.validate().unwrap_err().field, "proxy");
    }

    #[test]
    fn rejects_infinite_threshold_and_zero_probes() {
        for t in [f64::INFINITY, f64::NAN] {
            let e = MaxScoreParams { threshold: t, ..Default::default() }.validate().unwrap_err();
            assert_eq!(e.field, "threshold", "{t}");
        }
        MaxScoreParams { threshold: -1.0, ..Default::default() }.validate().unwrap();
        assert_eq!(MaxScoreParams { probes: 0, ..Default::default() }.validate().unwrap_err().field, "probes");
        for t in [0.0, -0.5, 1.5] {
            let e = MaxScoreParams { threshold: t, relative: true, ..Default::default() }.validate().unwrap_err();
            assert_eq!(e.field, "threshold", "{t}");
            assert!(e.allowed.contains("fraction"), "{}", e.allowed);
        }
        MaxScoreParams { threshold: 1.0, relative: true, ..Default::default() }.validate().unwrap();
    }

    #[test]
    fn rejects_bad_stability_window_and_tol() {
        let p = StablePredictionsParams { window: 0, ..Default::default() };
        assert_eq!(p.validate().unwrap_err().field, "window");
        let p = StablePredictionsParams { tol: 0.0, ..Default::default() };
        assert_eq!(p.validate().unwrap_err().field, "tol");
    }
}
