//! `simulated-teacher`: a human demonstrator modelled on the ideal motion.
//!
//! **Demonstration** of instance `i`: M_Std of `i`, replayed through a
//! smooth random monotone time warp (the demonstration lasts
//! `slowdown · (1 ± speed_spread)` times as long, and its local speed
//! varies as `exp(g(t))` for a smooth Gaussian `g` of std `warp_sigma` and
//! correlation time `warp_knot_s`; the keyboard style adds stop-and-go
//! pauses), plus a per-demonstration constant joint offset (std
//! `offset_rad`) and smooth joint noise (std `noise_rad`, correlation time
//! `noise_knot_s`). Humans are careful where it matters: offset and noise
//! are scaled down to `precision` within `precision_window_s` of every key
//! state and dwell (and, writing, from the first stroke to the last), so each
//! demonstration still does the task while the demonstrations visibly
//! differ (as in Lekha's Figs. 10, 14 and 19). Joints are clamped into their
//! limits.
//!
//! **Which part of the task a segment is**, and the **label query**'s
//! answer (*yes* iff the segment reaches its key states in order within
//! `tolerance_m` and, writing, its ink stays within `stroke_tolerance_m`):
//! [`super::judge`], which the evaluation shares, so an unasked segment of
//! the `stream` design is priced by the teacher's own judgement. A learned
//! motion's timing is not proportional to the ideal one (DBA averages
//! time-warped demonstrations; here by up to ~1 s in 14 s), so phase alone
//! would judge and redo the wrong stretch of the task: each segment end is
//! moved to the nearest ideal instant within `±align_window_s`; the result
//! is the segment's ideal window `[a', b']`.
//!
//! **Correction query**: a fresh demonstration (warped, offset and noised as
//! above) of the ideal motion over the segment's ideal times `[a', b']`,
//! blended over its first `blend_s` from the executed motion's first sample,
//! on the executed clock (it starts at `segment.start_s`).

use super::judge::{Judge, JudgeParams};
use alfd_framework::error::{Error, ParamError, PluginError};
use alfd_framework::oracle::{Oracle, OracleFactory};
use alfd_framework::params::{Params, check};
use alfd_framework::rng::StreamRng;
use alfd_framework::world::Scene;
use alfd_skill::{Skill, SkillAnswer, SkillQuery, SkillTruth, Trajectory};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// A writer is already careful this long (s of ideal time) before the first
/// ink, while lowering the pen onto the page.
const DESCENT_S: f64 = 1.0;

/// Preset of human variability.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Style {
    /// Moving the arm by hand: smooth, natural speed, visible posture offsets.
    #[default]
    Kinesthetic,
    /// Keyboard teleoperation: slower, stop-and-go, smaller offsets.
    Keyboard,
}

/// The resolved numbers of a teacher (a style's preset with any overrides).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variability {
    /// Mean duration factor of a demonstration.
    pub slowdown: f64,
    /// Duration factor spread: `slowdown · U(1 − s, 1 + s)`.
    pub speed_spread: f64,
    /// Std of the log speed of the time warp.
    pub warp_sigma: f64,
    /// Correlation time of the time warp (s).
    pub warp_knot_s: f64,
    /// Stop-and-go pauses per second of demonstration.
    pub pauses_per_s: f64,
    /// Std of the smooth joint noise (rad).
    pub noise_rad: f64,
    /// Correlation time of the joint noise (s).
    pub noise_knot_s: f64,
    /// Std of the per-demonstration joint offset (rad).
    pub offset_rad: f64,
    /// Factor of noise and offset near key states, in (0, 1].
    pub precision: f64,
}

impl Style {
    /// The preset numbers.
    pub fn preset(self) -> Variability {
        match self {
            Style::Kinesthetic => Variability {
                slowdown: 1.0,
                speed_spread: 0.15,
                warp_sigma: 0.3,
                warp_knot_s: 1.5,
                pauses_per_s: 0.0,
                noise_rad: 0.02,
                noise_knot_s: 1.0,
                offset_rad: 0.03,
                precision: 0.05,
            },
            Style::Keyboard => Variability {
                slowdown: 1.4,
                speed_spread: 0.2,
                warp_sigma: 0.2,
                warp_knot_s: 1.0,
                pauses_per_s: 0.25,
                noise_rad: 0.015,
                noise_knot_s: 1.0,
                offset_rad: 0.02,
                precision: 0.08,
            },
        }
    }
}

alfd_framework::params! {
    /// Parameters of [`SimulatedTeacher`]. Unset variability fields take the
    /// `style` preset.
    #[derive(Debug, Clone, PartialEq)]
    pub struct TeacherParams {
        /// kinesthetic (by hand: smooth, posture offsets) or keyboard (teleoperation: slower, stop-and-go)
        pub style: Style = Style::Kinesthetic,
        /// mean duration factor of a demonstration, > 0 (default from style: 1.0 / 1.4)
        pub slowdown: Option<f64> = None,
        /// duration factor spread s: slowdown * U(1-s, 1+s), in [0, 0.9] (style: 0.15 / 0.2)
        pub speed_spread: Option<f64> = None,
        /// std of the log speed of the smooth time warp, >= 0 (style: 0.3 / 0.2)
        pub warp_sigma: Option<f64> = None,
        /// correlation time of the time warp (s), > 0 (style: 1.5 / 1.0)
        pub warp_knot_s: Option<f64> = None,
        /// stop-and-go pauses per second of demonstration, >= 0 (style: 0 / 0.25)
        pub pauses_per_s: Option<f64> = None,
        /// std of the smooth joint noise (rad), >= 0 (style: 0.02 / 0.015)
        pub noise_rad: Option<f64> = None,
        /// correlation time of the joint noise (s), > 0 (style: 1.0 / 1.0)
        pub noise_knot_s: Option<f64> = None,
        /// std of the per-demonstration joint offset (rad), >= 0 (style: 0.03 / 0.02)
        pub offset_rad: Option<f64> = None,
        /// factor of offset and noise near key states and on strokes, in (0, 1] (style: 0.05 / 0.08)
        pub precision: Option<f64> = None,
        /// half-width of the careful window around each key state (s of ideal time), >= 0
        pub precision_window_s: f64 = 0.4,
        /// label answers: a key state is reached within this distance (m), > 0
        pub tolerance_m: f64 = 0.015,
        /// label answers of writing: ink and stroke key states within this distance (m), > 0
        pub stroke_tolerance_m: f64 = 0.01,
        /// a correction blends from the executed state over this long (s), >= 0
        pub blend_s: f64 = 0.5,
        /// segment ends map to ideal time by phase, then to the nearest ideal end-effector state within +- this
        /// (s); 0 = phase only
        pub align_window_s: f64 = 1.5,
    }
}

impl Params for TeacherParams {
    fn validate(&self) -> Result<(), ParamError> {
        let v = self.variability();
        check::positive("slowdown", v.slowdown)?;
        check::in_range("speed_spread", v.speed_spread, 0.0, 0.9)?;
        check::non_negative("warp_sigma", v.warp_sigma)?;
        check::positive("warp_knot_s", v.warp_knot_s)?;
        check::non_negative("pauses_per_s", v.pauses_per_s)?;
        check::non_negative("noise_rad", v.noise_rad)?;
        check::positive("noise_knot_s", v.noise_knot_s)?;
        check::non_negative("offset_rad", v.offset_rad)?;
        check::in_half_open("precision", v.precision, 0.0, 1.0)?;
        check::non_negative("precision_window_s", self.precision_window_s)?;
        check::positive("tolerance_m", self.tolerance_m)?;
        check::positive("stroke_tolerance_m", self.stroke_tolerance_m)?;
        check::non_negative("blend_s", self.blend_s)?;
        check::non_negative("align_window_s", self.align_window_s)
    }
}

impl TeacherParams {
    /// The style preset with this table's overrides.
    pub fn variability(&self) -> Variability {
        let p = self.style.preset();
        Variability {
            slowdown: self.slowdown.unwrap_or(p.slowdown),
            speed_spread: self.speed_spread.unwrap_or(p.speed_spread),
            warp_sigma: self.warp_sigma.unwrap_or(p.warp_sigma),
            warp_knot_s: self.warp_knot_s.unwrap_or(p.warp_knot_s),
            pauses_per_s: self.pauses_per_s.unwrap_or(p.pauses_per_s),
            noise_rad: self.noise_rad.unwrap_or(p.noise_rad),
            noise_knot_s: self.noise_knot_s.unwrap_or(p.noise_knot_s),
            offset_rad: self.offset_rad.unwrap_or(p.offset_rad),
            precision: self.precision.unwrap_or(p.precision),
        }
    }
}

/// A smooth random function: Gaussian values at knots `knot_s` apart,
/// joined by smoothstep (C¹, flat at the knots).
struct SmoothNoise {
    knots: Vec<f64>,
    knot_s: f64,
}

impl SmoothNoise {
    fn new(duration_s: f64, knot_s: f64, sigma: f64, rng: &mut StreamRng) -> Self {
        let n = (duration_s / knot_s).ceil().max(1.0) as usize + 1;
        let knots = (0..n)
            .map(|_| {
                let z: f64 = StandardNormal.sample(rng);
                sigma * z
            })
            .collect();
        Self { knots, knot_s }
    }
    fn at(&self, t: f64) -> f64 {
        let x = (t / self.knot_s).max(0.0);
        let i = (x.floor() as usize).min(self.knots.len() - 1);
        let j = (i + 1).min(self.knots.len() - 1);
        let f = (x - i as f64).clamp(0.0, 1.0);
        let s = f * f * (3.0 - 2.0 * f);
        self.knots[i] + s * (self.knots[j] - self.knots[i])
    }
}

fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// The teacher of one world.
pub struct SimulatedTeacher {
    params: TeacherParams,
    var: Variability,
    truth: Arc<SkillTruth>,
    limits: Option<Vec<(f64, f64)>>,
    rate_hz: f64,
    /// Per instance: ideal-time intervals performed carefully.
    careful: Vec<Vec<(f64, f64)>>,
    /// Which part of the task a segment is, and whether it was done right.
    judge: Judge,
}

impl SimulatedTeacher {
    /// The teacher of `scene`; needs ideal motions and kinematics.
    pub fn new(params: TeacherParams, scene: &Scene<Skill>) -> Result<Self, PluginError> {
        let truth = Arc::clone(&scene.truth);
        let kin = scene.view.kinematics.clone().ok_or_else(|| {
            PluginError::precondition(
                "simulated-teacher",
                "the world has no kinematics (a recorded world?); use the `recorded` oracle",
            )
        })?;
        if truth.ideal.is_empty() || truth.ideal.len() != truth.key_states.len() {
            return Err(PluginError::precondition(
                "simulated-teacher",
                "the world has no ideal motions to demonstrate (a recorded world?); use the `recorded` oracle",
            ));
        }
        let mut careful = Vec::new();
        for (ideal, keys) in truth.ideal.iter().zip(&truth.key_states) {
            let mut iv: Vec<(f64, f64)> = keys.iter().map(|k| (k.t_s - k.hold_s, k.t_s)).collect();
            // A dwell (consecutive key states at one position) is careful throughout.
            for w in keys.windows(2) {
                if super::baxter::dist(w[0].position, w[1].position) < 1e-9 {
                    iv.push((w[0].t_s, w[1].t_s));
                }
            }
            if let Some(s) = &truth.surface {
                let ee: Vec<[f64; 3]> = (0..ideal.len()).map(|i| kin.forward(ideal.sample(i))).collect();
                let mut start: Option<f64> = None;
                for (i, p) in ee.iter().enumerate() {
                    let down = s.inks(s.to_page(*p)[2]);
                    match (down, start) {
                        (true, None) => start = Some(ideal.t[i]),
                        (false, Some(a)) => {
                            iv.push((a, ideal.t[i]));
                            start = None;
                        }
                        _ => {}
                    }
                }
                if let Some(a) = start {
                    iv.push((a, ideal.duration()));
                }
                // The pen stays close to the page between strokes too: a
                // writer is careful from the first stroke to the last.
                let first = iv.iter().filter(|x| x.1 > x.0).map(|x| x.0).fold(f64::INFINITY, f64::min);
                let last = iv.iter().map(|x| x.1).fold(f64::NEG_INFINITY, f64::max);
                if first < last {
                    // ... and while lowering the pen for the first stroke.
                    iv.push(((first - DESCENT_S).max(0.0), last));
                }
            }
            careful.push(iv);
        }
        let limits = kin.joint_limits();
        let judge = Judge::new(
            JudgeParams {
                tolerance_m: params.tolerance_m,
                stroke_tolerance_m: params.stroke_tolerance_m,
                align_window_s: params.align_window_s,
            },
            Arc::clone(&truth),
            Arc::clone(&kin),
            scene.view.rate_hz,
        );
        Ok(Self { var: params.variability(), params, truth, limits, rate_hz: scene.view.rate_hz, careful, judge })
    }

    fn ideal(&self, instance: usize) -> Result<&Trajectory, PluginError> {
        self.judge.ideal(instance)
    }

    /// Envelope of offset and noise at ideal time `t` of `instance`.
    fn envelope(&self, instance: usize, t: f64) -> f64 {
        let w = self.params.precision_window_s;
        let mut near: f64 = 0.0;
        for &(a, b) in &self.careful[instance] {
            let d = if t < a {
                a - t
            } else if t > b {
                t - b
            } else {
                0.0
            };
            let c = if w > 0.0 {
                1.0 - smoothstep(d / w)
            } else if d == 0.0 {
                1.0
            } else {
                0.0
            };
            near = near.max(c);
        }
        1.0 - (1.0 - self.var.precision) * near
    }

    /// A demonstration of the ideal motion of `instance` over ideal times
    /// `[from_s, to_s]`, on a clock starting at `t0`.
    fn perform(
        &self,
        instance: usize,
        from_s: f64,
        to_s: f64,
        t0: f64,
        rng: &mut StreamRng,
    ) -> Result<Trajectory, PluginError> {
        let ideal = self.ideal(instance)?;
        let v = &self.var;
        let span = (to_s - from_s).max(0.0);
        let factor = v.slowdown * (1.0 + v.speed_spread * rng.gen_range(-1.0..=1.0));
        let dur = span * factor;
        let n = ((dur * self.rate_hz).round() as usize).max(1) + 1;
        let dt = 1.0 / self.rate_hz;
        // Time warp: cumulative speed exp(g) with pauses, normalised to the span.
        let g = SmoothNoise::new(dur, v.warp_knot_s, v.warp_sigma, rng);
        let pauses: Vec<(f64, f64)> = {
            let expected = v.pauses_per_s * dur;
            let count = expected.floor() as usize + usize::from(rng.gen_bool((expected.fract()).clamp(0.0, 1.0)));
            (0..count).map(|_| (rng.gen_range(0.0..=dur.max(1e-9)), rng.gen_range(0.15..=0.3))).collect()
        };
        let speed = |t: f64| {
            let mut s = g.at(t).exp();
            for &(c, half) in &pauses {
                let d = ((t - c).abs() / half).min(1.0);
                s *= 1.0 - 0.97 * (1.0 - smoothstep(d));
            }
            s
        };
        let mut cum = Vec::with_capacity(n);
        let mut acc = 0.0;
        cum.push(0.0);
        for k in 1..n {
            acc += 0.5 * (speed((k - 1) as f64 * dt) + speed(k as f64 * dt)) * dt;
            cum.push(acc);
        }
        let total = acc.max(f64::MIN_POSITIVE);
        let d = ideal.dims();
        let offset: Vec<f64> = (0..d)
            .map(|_| {
                let z: f64 = StandardNormal.sample(rng);
                v.offset_rad * z
            })
            .collect();
        let noise: Vec<SmoothNoise> = (0..d).map(|_| SmoothNoise::new(dur, v.noise_knot_s, v.noise_rad, rng)).collect();
        let mut t = Vec::with_capacity(n);
        let mut data = Vec::with_capacity(n * d);
        for (k, c) in cum.iter().enumerate() {
            let tk = k as f64 * dt;
            let ti = from_s + span * c / total;
            let e = self.envelope(instance, ti);
            let q = ideal.interpolate(ti);
            for j in 0..d {
                let mut x = q[j] + e * (offset[j] + noise[j].at(tk));
                if let Some(l) = self.limits.as_ref().and_then(|l| l.get(j)) {
                    x = x.clamp(l.0, l.1);
                }
                data.push(x);
            }
            t.push(t0 + tk);
        }
        Ok(Trajectory { names: ideal.names.clone(), t, data })
    }

    /// A whole demonstration of `instance`, starting at t = 0.
    pub fn demonstrate(&self, instance: usize, rng: &mut StreamRng) -> Result<Trajectory, PluginError> {
        let dur = self.ideal(instance)?.duration();
        self.perform(instance, 0.0, dur, 0.0, rng)
    }

    /// The yes/no answer for an executed segment (see the module docs).
    ///
    /// # Errors
    /// No such instance, or not a valid time range.
    pub fn label(
        &self,
        instance: usize,
        start_s: f64,
        end_s: f64,
        motion_s: f64,
        executed: &Trajectory,
    ) -> Result<bool, PluginError> {
        Ok(self.judge.verdict(instance, (start_s, end_s), motion_s, executed)?.right())
    }

    /// A corrective demonstration of a segment (see the module docs).
    pub fn correct(
        &self,
        instance: usize,
        start_s: f64,
        end_s: f64,
        motion_s: f64,
        executed: &Trajectory,
        rng: &mut StreamRng,
    ) -> Result<Trajectory, PluginError> {
        let (a, b) = self.judge.window(instance, start_s, end_s, motion_s, executed)?;
        let mut c = self.perform(instance, a, b, start_s, rng)?;
        if executed.is_empty() || executed.dims() != c.dims() {
            return Err(PluginError::precondition(
                "simulated-teacher",
                format!(
                    "a correction needs the executed segment's first state ({} dims), got {} samples of {} dims",
                    c.dims(),
                    executed.len(),
                    executed.dims()
                ),
            ));
        }
        let from = executed.sample(0).to_vec();
        let first = c.sample(0).to_vec();
        let blend = self.params.blend_s.min(0.5 * c.duration());
        let d = c.dims();
        for i in 0..c.len() {
            let s = c.t[i] - start_s;
            let w = if blend > 0.0 {
                1.0 - smoothstep(s / blend)
            } else if i == 0 {
                1.0
            } else {
                0.0
            };
            for j in 0..d {
                c.data[i * d + j] += w * (from[j] - first[j]);
            }
        }
        Ok(c)
    }
}

impl Oracle<Skill> for SimulatedTeacher {
    fn name(&self) -> &'static str {
        "simulated-teacher"
    }
    fn answer(&self, query: &SkillQuery, rng: &mut StreamRng) -> Result<SkillAnswer, PluginError> {
        match query {
            SkillQuery::Demonstration { instance } => Ok(SkillAnswer::Demonstration(self.demonstrate(*instance, rng)?)),
            SkillQuery::Label { instance, segment, motion_s, executed } => {
                Ok(SkillAnswer::Label(self.label(*instance, segment.start_s, segment.end_s, *motion_s, executed)?))
            }
            SkillQuery::Correction { instance, segment, motion_s, executed } => Ok(SkillAnswer::Correction(
                self.correct(*instance, segment.start_s, segment.end_s, *motion_s, executed, rng)?,
            )),
        }
    }
    fn reference(&self) -> Option<&SkillTruth> {
        Some(&self.truth)
    }
}

/// Builds a [`SimulatedTeacher`] per scene.
pub struct TeacherFactory(pub TeacherParams);

impl OracleFactory<Skill> for TeacherFactory {
    fn make(&self, scene: &Scene<Skill>) -> Result<Box<dyn Oracle<Skill>>, Error> {
        Ok(Box::new(SimulatedTeacher::new(self.0.clone(), scene)?))
    }
}
