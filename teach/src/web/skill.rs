//! Skills at the teaching page: yes / no labels and uploaded demonstrations.
//!
//! A label query's answer is `{"label": true}` or `{"label": false}`. A
//! demonstration or correction query's answer is `{"csv": "<text>"}`: a
//! file in the recorded format (header `t,<name>,…`, one row per sample,
//! [`alfd_worlds::skill::recorded::parse_csv`]) whose names are the
//! world's. A correction's clock is moved to start at the segment's
//! `start_s` (its samples keep their spacing), as the skill answer requires;
//! a whole demonstration keeps its clock.

use super::WebDomain;
use alfd_skill::{Skill, SkillAnswer, SkillQuery, SkillView, Trajectory};
use serde_json::{Value, json};
use std::path::Path;

/// The trajectory of an uploaded CSV, checked against the world's names.
fn upload(view: &SkillView, answer: &Value) -> Result<Trajectory, String> {
    let text = answer
        .get("csv")
        .and_then(Value::as_str)
        .ok_or("field `csv`: missing or not text; upload a CSV file `t,<name>,…`")?;
    let tr = alfd_worlds::skill::recorded::parse_csv(text, Path::new("uploaded CSV")).map_err(|e| e.to_string())?;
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

    fn parse(view: &SkillView, query: &SkillQuery, answer: &Value) -> Result<SkillAnswer, String> {
        match query {
            SkillQuery::Label { .. } => match answer.get("label") {
                Some(Value::Bool(y)) => Ok(SkillAnswer::Label(*y)),
                _ => Err("field `label`: this question asks yes (true) or no (false)".into()),
            },
            SkillQuery::Demonstration { .. } => Ok(SkillAnswer::Demonstration(upload(view, answer)?)),
            SkillQuery::Correction { segment, .. } => {
                let mut tr = upload(view, answer)?;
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
}
