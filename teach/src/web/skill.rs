//! Skills at the teaching page: yes / no labels and uploaded demonstrations.
//!
//! A label query's answer is `{"label": true}` or `{"label": false}`. A
//! demonstration or correction query's answer is `{"csv": "<text>"}`: a
//! file in the recorded format (header `t,<name>,…`, one row per sample,
//! [`alfd_worlds::skill::recorded::parse_csv`]) whose names are the
//! world's. A correction's clock is moved to start at the segment's
//! `start_s` (its samples keep their spacing), as the skill answer requires;
//! a whole demonstration keeps its clock.
//!
//! For 2-D writing tasks (the world's names are `x`, `y`) a correction can
//! also be drawn on the page: `{"stroke": [[t, x, y], …]}`, the pen's
//! samples (seconds since the pen went down, and task units: the page maps
//! its canvas onto the executed motion's frame). [`stroke_csv`] resamples
//! the stroke at the world's `rate_hz` (linear interpolation) into the
//! recorded CSV format, which then takes the CSV path above, clock shift
//! included.

use super::WebDomain;
use alfd_skill::{Skill, SkillAnswer, SkillQuery, SkillView, Trajectory};
use serde_json::{Value, json};
use std::path::Path;

/// The most samples one drawn stroke may have.
pub const MAX_STROKE_POINTS: usize = 100_000;
/// The longest drawn stroke, in seconds.
pub const MAX_STROKE_S: f64 = 600.0;

/// The box `[x0, x1, y0, y1]` a drawn stroke must stay in: the executed
/// motion's `x`, `y` extent, widened by twice its larger span on every side
/// (by 1 task unit when the motion stands still). The page's canvas shows
/// less than that (the guide's centre ± 1.25 spans).
pub fn stroke_frame(executed: &Trajectory) -> Option<[f64; 4]> {
    let d = executed.names.len();
    if d != 2 || executed.t.is_empty() {
        return None;
    }
    let (mut b, mut seen) = ([f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY], false);
    for p in executed.data.chunks(2).filter(|p| p[0].is_finite() && p[1].is_finite()) {
        b = [b[0].min(p[0]), b[1].max(p[0]), b[2].min(p[1]), b[3].max(p[1])];
        seen = true;
    }
    if !seen {
        return None;
    }
    let span = (b[1] - b[0]).max(b[3] - b[2]);
    let m = if span > 0.0 { 2.0 * span } else { 1.0 };
    Some([b[0] - m, b[1] + m, b[2] - m, b[3] + m])
}

/// A drawn stroke `{"stroke": [[t, x, y], …]}` as CSV text in the recorded
/// format (`t,x,y`), resampled at `rate_hz` from its first sample (t = 0).
///
/// Samples must be finite, their times non-decreasing (a sample at the
/// time of the one before is dropped), inside `frame` when given, and span
/// at least one sample period.
pub fn stroke_csv(view: &SkillView, frame: Option<[f64; 4]>, answer: &Value) -> Result<String, String> {
    if view.names != ["x", "y"] {
        return Err(format!(
            "field `stroke`: a drawn stroke needs a 2-D world with dimensions x,y; this world's are {}",
            view.names.join(",")
        ));
    }
    let list = answer
        .get("stroke")
        .and_then(Value::as_array)
        .ok_or("field `stroke`: missing or not a list of [t, x, y] samples")?;
    if list.len() > MAX_STROKE_POINTS {
        return Err(format!("field `stroke`: {} samples, at most {MAX_STROKE_POINTS}", list.len()));
    }
    let mut pts: Vec<[f64; 3]> = Vec::with_capacity(list.len());
    for (i, p) in list.iter().enumerate() {
        let v = p
            .as_array()
            .filter(|p| p.len() == 3)
            .and_then(|p| Some([p[0].as_f64()?, p[1].as_f64()?, p[2].as_f64()?]))
            .filter(|v| v.iter().all(|x| x.is_finite()))
            .ok_or_else(|| format!("field `stroke`, sample {}: {p} is not [t, x, y] (finite numbers)", i + 1))?;
        if let Some([x0, x1, y0, y1]) = frame
            && !((x0..=x1).contains(&v[1]) && (y0..=y1).contains(&v[2]))
        {
            return Err(format!(
                "field `stroke`, sample {}: x {}, y {} is far outside the motion (x {x0:.4} to {x1:.4}, y {y0:.4} to {y1:.4}); draw near the guide",
                i + 1,
                v[1],
                v[2]
            ));
        }
        match pts.last() {
            Some(last) if v[0] < last[0] => {
                return Err(format!(
                    "field `stroke`, sample {}: time {} s is before the sample before it ({} s)",
                    i + 1,
                    v[0],
                    last[0]
                ));
            }
            Some(last) if v[0] == last[0] => {}
            _ => pts.push(v),
        }
    }
    if pts.len() < 2 {
        return Err(format!(
            "field `stroke`: {} sample(s) at distinct times; draw a stroke (press, move, release)",
            pts.len()
        ));
    }
    let (t0, duration) = (pts[0][0], pts[pts.len() - 1][0] - pts[0][0]);
    if duration > MAX_STROKE_S {
        return Err(format!("field `stroke`: it lasts {duration:.1} s, at most {MAX_STROKE_S} s"));
    }
    let rate = view.rate_hz;
    let n = (duration * rate + 1e-9).floor() as usize + 1;
    if n < 2 {
        return Err(format!(
            "field `stroke`: it lasts {:.0} ms, less than one sample at {rate} Hz ({:.0} ms); draw more slowly",
            duration * 1000.0,
            1000.0 / rate
        ));
    }
    let mut csv = String::from("t,x,y\n");
    let mut j = 0;
    for k in 0..n {
        let t = k as f64 / rate;
        while j + 2 < pts.len() && pts[j + 1][0] - t0 <= t {
            j += 1;
        }
        let (a, b) = (pts[j], pts[j + 1]);
        let u = ((t + t0 - a[0]) / (b[0] - a[0])).clamp(0.0, 1.0);
        let (x, y) = (a[1] + u * (b[1] - a[1]), a[2] + u * (b[2] - a[2]));
        csv.push_str(&format!("{t},{x},{y}\n"));
    }
    Ok(csv)
}

/// The trajectory of an answer's CSV (uploaded, or a drawn stroke's),
/// checked against the world's names.
fn upload(view: &SkillView, query: &SkillQuery, answer: &Value) -> Result<Trajectory, String> {
    let (text, what) = match (answer.get("stroke"), query) {
        (Some(_), SkillQuery::Correction { executed, .. }) => {
            (stroke_csv(view, stroke_frame(executed), answer)?, "drawn stroke")
        }
        (Some(_), _) => {
            return Err(
                "field `stroke`: a drawn stroke answers a correction; upload a CSV for a whole demonstration".into()
            );
        }
        (None, _) => (
            answer
                .get("csv")
                .and_then(Value::as_str)
                .ok_or("field `csv`: missing or not text; upload a CSV file `t,<name>,…`")?
                .to_string(),
            "uploaded CSV",
        ),
    };
    let tr = alfd_worlds::skill::recorded::parse_csv(&text, Path::new(what)).map_err(|e| e.to_string())?;
    if !view.names.is_empty() && tr.names != view.names {
        return Err(format!(
            "uploaded CSV: its columns are t,{} but this world's are t,{}",
            tr.names.join(","),
            view.names.join(",")
        ));
    }
    Ok(tr)
}

impl WebDomain for Skill {
    const SCRIPT: &'static str = include_str!("assets/skill.js");

    fn world_json(view: &SkillView) -> Value {
        json!({
            "domain": "skill",
            "task": view.task,
            "names": view.names,
            "rate_hz": view.rate_hz,
            "instances": view.instances,
            "target_instance": view.target_instance,
        })
    }

    /// A demonstration or correction as the run will take it (a drawn
    /// stroke resampled, a correction's clock moved): `samples`, `t`, `data`.
    fn preview(view: &SkillView, query: &SkillQuery, answer: &Value) -> Result<Value, String> {
        Ok(match Self::parse(view, query, answer)? {
            SkillAnswer::Demonstration(tr) | SkillAnswer::Correction(tr) => {
                json!({ "samples": tr.t.len(), "names": tr.names, "t": tr.t, "data": tr.data })
            }
            _ => Value::Null,
        })
    }

    fn parse(view: &SkillView, query: &SkillQuery, answer: &Value) -> Result<SkillAnswer, String> {
        match query {
            SkillQuery::Label { .. } => match answer.get("label") {
                Some(Value::Bool(y)) => Ok(SkillAnswer::Label(*y)),
                _ => Err("field `label`: this question asks yes (true) or no (false)".into()),
            },
            SkillQuery::Demonstration { .. } => Ok(SkillAnswer::Demonstration(upload(view, query, answer)?)),
            SkillQuery::Correction { segment, .. } => {
                let mut tr = upload(view, query, answer)?;
                let shift = segment.start_s - tr.t[0];
                tr.t.iter_mut().for_each(|t| *t += shift);
                Ok(SkillAnswer::Correction(tr))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_skill::Segment;

    fn view() -> SkillView {
        SkillView {
            task: "recorded".into(),
            names: vec!["x".into(), "y".into()],
            rate_hz: 100.0,
            instances: 1,
            target_instance: 0,
            kinematics: None,
            units: None,
        }
    }

    #[test]
    fn labels_and_uploads_parse_and_bad_ones_are_named() {
        let v = view();
        let seg = Segment { start_s: 1.0, end_s: 2.0 };
        let executed = Trajectory { names: v.names.clone(), t: vec![1.0], data: vec![0.0, 0.0] };
        let label = SkillQuery::Label { instance: 0, segment: seg, motion_s: 3.0, executed: executed.clone() };
        assert_eq!(Skill::parse(&v, &label, &json!({"label": false})).unwrap(), SkillAnswer::Label(false));
        assert!(Skill::parse(&v, &label, &json!({"label": "no"})).unwrap_err().contains("field `label`"));
        let fix = SkillQuery::Correction { instance: 0, segment: seg, motion_s: 3.0, executed };
        let csv = "t,x,y\n0,1,2\n0.5,1,3\n";
        let SkillAnswer::Correction(tr) = Skill::parse(&v, &fix, &json!({ "csv": csv })).unwrap() else { panic!() };
        assert_eq!(tr.t, vec![1.0, 1.5]);
        let e = Skill::parse(&v, &fix, &json!({"csv": "t,a,b\n0,1,2\n1,1,2\n"})).unwrap_err();
        assert!(e.contains("t,a,b") && e.contains("t,x,y"), "{e}");
        let e = Skill::parse(&v, &fix, &json!({"csv": "t,x,y\n0,1,2\n0,1,nan\n"})).unwrap_err();
        assert!(e.contains("uploaded CSV") && e.contains("row 3"), "{e}");
    }

    #[test]
    fn a_drawn_stroke_is_resampled_at_the_rate_and_bad_ones_are_named() {
        let v = view();
        let seg = Segment { start_s: 1.0, end_s: 2.0 };
        let executed = Trajectory { names: v.names.clone(), t: vec![0.0, 1.0], data: vec![0.0, 0.0, 1.0, 1.0] };
        let fix = SkillQuery::Correction { instance: 0, segment: seg, motion_s: 3.0, executed };
        // 0.105 s at 100 Hz: samples at 0, 0.01, …, 0.10; pen at x = 10 t
        let pen = json!({"stroke": [[5.0, 0.0, 0.5], [5.0, 0.3, 0.5], [5.05, 0.5, 0.5], [5.105, 1.05, 0.5]]});
        let SkillAnswer::Correction(tr) = Skill::parse(&v, &fix, &pen).unwrap() else { panic!() };
        assert_eq!(tr.t.len(), 11);
        assert!((tr.t[0] - 1.0).abs() < 1e-12 && (tr.t[10] - 1.1).abs() < 1e-9, "{:?}", tr.t);
        assert!(tr.data.chunks(2).zip(&tr.t).all(|(p, t)| (p[0] - 10.0 * (t - 1.0)).abs() < 1e-9 && p[1] == 0.5));
        for (stroke, needle) in [
            (json!([[0.0, 0.0, 0.0]]), "1 sample(s)"),
            (json!([[0.0, 0.0, 0.0], [0.005, 0.0, 0.0]]), "less than one sample"),
            (json!([[0.0, 0.0, 0.0], [1.0, 9.0, 0.0]]), "sample 2: x 9, y 0 is far outside"),
            (json!([[1.0, 0.0, 0.0], [0.5, 0.0, 0.0]]), "sample 2: time 0.5 s is before"),
            (json!([[0.0, 0.0, 0.0], [1.0, "a", 0.0]]), "sample 2"),
            (json!("scribble"), "field `stroke`"),
        ] {
            let e = Skill::parse(&v, &fix, &json!({ "stroke": stroke })).unwrap_err();
            assert!(e.contains(needle), "{needle}: {e}");
        }
        let demo = SkillQuery::Demonstration { instance: 0 };
        let e = Skill::parse(&v, &demo, &json!({"stroke": [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]})).unwrap_err();
        assert!(e.contains("answers a correction"), "{e}");
    }
}
