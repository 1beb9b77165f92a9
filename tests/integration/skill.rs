//! The skill domain end to end: change-point active learning on Baxter's
//! varying pick-and-place task, through the experiment loop and the reports.

use crate::util::root;
use alfd::framework::config::ExperimentConfig;
use alfd::framework::experiment::{RunOptions, run};
use alfd::framework::metrics::Measurement;

/// The shipped varying-box config with only the LfD and change-point arms, one repetition.
fn config() -> ExperimentConfig {
    let path = root().join("configs/skill_pick_place_varying.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut cfg = ExperimentConfig::parse(&text, "skill_pick_place_varying.toml", &["repetitions=1".into()]).unwrap();
    cfg.arms.retain(|a| a.name == "lfd" || a.name == "al-change-point");
    assert_eq!(cfg.arms.len(), 2, "the shipped config has the lfd and al-change-point arms");
    cfg
}

fn value(rows: &[Measurement], arm: &str, round: usize, metric: &str) -> f64 {
    rows.iter()
        .find(|m| m.arm == arm && m.round == round && m.metric == metric)
        .unwrap_or_else(|| panic!("no {metric} for {arm} at round {round}"))
        .value
}

#[test]
fn change_point_queries_make_the_varying_pick_place_succeed_and_lower_the_error() {
    let registry = alfd::builtin_registry().unwrap();
    let cfg = config();
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("skill");
    let opts = RunOptions { out: out.clone(), force: false, resume: false, progress: false };
    let r = run(&cfg, &registry, &opts).unwrap();
    let rows = &r.measurements;
    let arm = "al-change-point";
    let last = rows.iter().filter(|m| m.arm == arm).map(|m| m.round).max().unwrap();

    // M_LfD (the average over box positions +0 ... +15 cm) misses instance 0's box.
    assert_eq!(value(rows, "lfd", 0, "success"), 0.0);
    assert_eq!(value(rows, arm, 0, "success"), 0.0);
    // The active arm reaches success, and stops asking once every segment is right.
    assert_eq!(value(rows, arm, last, "success"), 1.0);
    assert!(last < cfg.arms[1].rounds, "stopped early at round {last}");
    // ... with a lower end-effector error, time-normalised and DTW-aligned.
    for metric in ["rmse_ee_m", "rmse_ee_dtw_m"] {
        let (before, after) = (value(rows, arm, 0, metric), value(rows, arm, last, metric));
        assert!(after < before, "{metric}: {after} is not below M_LfD's {before}");
    }
    assert!(value(rows, arm, last, "rmse_ee_dtw_m") < 0.75 * value(rows, arm, 0, "rmse_ee_dtw_m"));
    // ... having asked labels and at least one correction, and no whole demonstration.
    let labels = value(rows, arm, last, "label_queries");
    let demos = value(rows, arm, last, "demo_queries");
    assert!(labels >= 3.0 && demos >= 1.0, "{labels} labels, {demos} corrections");
    assert_eq!(value(rows, arm, last, "demonstrations"), 4.0);
    assert!(value(rows, arm, last, "demo_seconds") > value(rows, arm, 0, "demo_seconds"));

    // The summary has the M_LfD / final table; the final figures are drawn at the round the arm stopped.
    assert!(r.summary.contains("| M_LfD | all arms | 0 | 0/1 |"), "{}", r.summary);
    assert!(r.summary.contains(&format!("| final | {arm} | {last} | 1/1 |")), "{}", r.summary);
    for fig in ["change_points", "corrections", "joints", "average", "ee_path"] {
        let p = out.join(format!("maps/rep0/{arm}/round{last}_{fig}.png"));
        assert!(p.is_file(), "missing {}", p.display());
    }
    // `alfd report` rebuilds the summary, table included, byte for byte.
    std::fs::remove_file(out.join("summary.md")).unwrap();
    assert_eq!(alfd::framework::report::rebuild(&out).unwrap(), r.summary);
}
