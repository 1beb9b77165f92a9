//! Small skill-domain pieces for the unit tests of this crate's skill strategies.

use alfd_skill::prelude::*;

/// A view of a 1-D (`x`) or n-D skill world without kinematics.
pub fn view_dims(dims: usize, instances: usize, target: usize, rate_hz: f64) -> SkillView {
    SkillView {
        task: "test".into(),
        names: (0..dims).map(|j| format!("q{j}")).collect(),
        rate_hz,
        instances,
        target_instance: target,
        kinematics: None,
        units: None,
    }
}

/// A 1-D view.
pub fn view(instances: usize, target: usize, rate_hz: f64) -> SkillView {
    view_dims(1, instances, target, rate_hz)
}

/// A trajectory sampled at `rate_hz` for `duration_s`, value `f(t)` per dimension.
pub fn sampled(dims: usize, duration_s: f64, rate_hz: f64, f: impl Fn(f64, usize) -> f64) -> Trajectory {
    let n = (duration_s * rate_hz).round() as usize + 1;
    let t: Vec<f64> = (0..n).map(|i| i as f64 / rate_hz).collect();
    let data = t.iter().flat_map(|&ti| (0..dims).map(move |j| (ti, j))).map(|(ti, j)| f(ti, j)).collect();
    Trajectory { names: (0..dims).map(|j| format!("q{j}")).collect(), t, data }
}

/// A learner whose model is always the same motion.
pub struct FixedMotion(pub Trajectory);

impl FixedMotion {
    /// The 1-D ramp `x = t` over `duration_s` at 100 Hz.
    pub fn ramp(duration_s: f64) -> Self {
        Self(sampled(1, duration_s, 100.0, |t, _| t))
    }
}

impl Learner<Skill> for FixedMotion {
    fn name(&self) -> &'static str {
        "fixed-motion"
    }
    fn fit(&self, _view: &SkillView, _data: &SkillDataset, _rng: &mut StreamRng) -> Result<SkillModel, PluginError> {
        Ok(SkillModel { motion: self.0.clone(), raw_average: None })
    }
}
