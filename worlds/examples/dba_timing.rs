//! Measures the time axis of the skill average (issue 18): DBA with the
//! initial sequence's clock (`timing = "initial"`, the medoid's timing),
//! DBA with the aligned timing (`timing = "aligned"`), and the naive
//! time-normalised mean (every demonstration resampled to one length over
//! its own duration, averaged sample by sample, lasting the mean duration).
//! All three are smoothed alike (the `dba` default, σ = 0.1 s).
//!
//! * Recorded handwriting (`configs/data/recorded_handwriting`, five 2-D
//!   strokes of one shape): leave one out — average the other four, compare
//!   with the held-out stroke.
//! * Baxter tasks (fixed and varying pick-and-place, writing "412"): per
//!   seed, four simulated demonstrations (instances 0–3 as in the shipped
//!   configs), compared with M_Std of the target instance (joints, and the
//!   end effector through forward kinematics); for the fixed box and the
//!   writing, whose demonstrations all show one instance, also a fifth
//!   demonstration held out.
//!
//! Errors: RMSE after time normalisation (charges timing and shape) and over
//! the DTW alignment (shape only), as `skill-metrics` computes them.
//!
//! `cargo run --release -p alfd-worlds --features examples --example dba_timing -- [seeds]` (default 10)

#![expect(clippy::print_stdout, reason = "a measurement program: its tables are its output")]

use alfd_framework::rng::stream;
use alfd_learners::dba::{DbaParams, DbaSkill, DbaTiming, Edge, gaussian_smooth, resample};
use alfd_skill::{Kinematics, SkillDataset, Trajectory};
use alfd_worlds::skill::metrics::{rmse_dtw, rmse_ee_dtw, rmse_ee_time_normalised, rmse_time_normalised};
use alfd_worlds::skill::recorded::read_csv;
use alfd_worlds::skill::teacher::{SimulatedTeacher, TeacherParams};
use alfd_worlds::skill::{
    BaxterArm, BaxterTaskWorld, PickPlaceParams, PickPlaceVaryingParams, WriteParams, write_world,
};
use std::path::PathBuf;

const METHODS: [&str; 3] = ["DBA, initial clock", "DBA, aligned timing", "naive time-normalised mean"];

/// The naive time-normalised mean of `demos` (all at `rate_hz`), smoothed like the DBA average.
fn naive_mean(demos: &[Trajectory], rate_hz: f64, smoothing_s: f64) -> Result<Trajectory, String> {
    let n = demos.iter().map(Trajectory::len).max().ok_or("no demonstrations")?;
    let d = demos[0].dims();
    let mut data = vec![0.0; n * d];
    for demo in demos {
        for (acc, x) in data.iter_mut().zip(demo.resample(n).data) {
            *acc += x / demos.len() as f64;
        }
    }
    let dur = demos.iter().map(Trajectory::duration).sum::<f64>() / demos.len() as f64;
    let t = (0..n).map(|i| dur * i as f64 / (n - 1) as f64).collect();
    let mean = resample(&Trajectory { names: demos[0].names.clone(), t, data }, rate_hz);
    gaussian_smooth(&mean, smoothing_s, Edge::PointReflect).map_err(|e| e.to_string())
}

/// The three averages of `demos`, in [`METHODS`] order.
fn averages(demos: &[Trajectory], rate_hz: f64) -> Result<[Trajectory; 3], String> {
    let data = SkillDataset { demos: demos.to_vec(), ..SkillDataset::default() };
    let fit = |timing| {
        DbaSkill::new(DbaParams { timing, ..DbaParams::default() })
            .map_err(|e| e.to_string())?
            .fit_dataset(rate_hz, &data)
            .map(|m| m.motion)
            .map_err(|e| e.to_string())
    };
    Ok([
        fit(DbaTiming::Initial)?,
        fit(DbaTiming::Aligned)?,
        naive_mean(demos, rate_hz, DbaParams::default().smoothing_s)?,
    ])
}

/// Per method: (time-normalised, DTW) errors of every case.
#[derive(Default)]
struct Tally {
    errs: [Vec<(f64, f64)>; 3],
}

impl Tally {
    fn add(&mut self, method: usize, tn: Option<f64>, dtw: Option<f64>) -> Result<(), String> {
        self.errs[method].push((tn.ok_or("time-normalised RMSE undefined")?, dtw.ok_or("DTW RMSE undefined")?));
        Ok(())
    }

    fn print(&self, what: &str) {
        let mean_std = |v: &[f64]| {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            let s = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len().max(2) - 1) as f64).sqrt();
            (m, s)
        };
        println!("\n{what} ({} cases)", self.errs[0].len());
        println!("| method | time-normalised RMSE | DTW RMSE | best on time-norm. | best on DTW |");
        println!("|---|---|---|---|---|");
        for (k, name) in METHODS.iter().enumerate() {
            let tn: Vec<f64> = self.errs[k].iter().map(|e| e.0).collect();
            let dtw: Vec<f64> = self.errs[k].iter().map(|e| e.1).collect();
            let best = |f: fn(&(f64, f64)) -> f64| {
                (0..tn.len()).filter(|&i| (0..3).all(|o| f(&self.errs[k][i]) <= f(&self.errs[o][i]))).count()
            };
            let ((a, sa), (b, sb)) = (mean_std(&tn), mean_std(&dtw));
            println!("| {name} | {a:.5} ± {sa:.5} | {b:.5} ± {sb:.5} | {} | {} |", best(|e| e.0), best(|e| e.1));
        }
        // Paired: aligned vs initial, aligned vs naive (sign counts and mean differences).
        for (x, y) in [(1, 0), (1, 2)] {
            let d: Vec<f64> = (0..self.errs[x].len()).map(|i| self.errs[x][i].0 - self.errs[y][i].0).collect();
            let wins = d.iter().filter(|v| **v < 0.0).count();
            let (m, s) = mean_std(&d);
            println!(
                "time-norm.: {} − {}: mean difference {m:+.5} ± {s:.5}, lower in {wins}/{}",
                METHODS[x],
                METHODS[y],
                d.len()
            );
        }
    }
}

fn handwriting() -> Result<(), String> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs/data/recorded_handwriting");
    let strokes: Vec<Trajectory> = ["demo1", "demo2", "demo3", "demo4", "reference"]
        .iter()
        .map(|f| read_csv(&dir.join(format!("{f}.csv"))).map_err(|e| e.to_string()))
        .collect::<Result<_, _>>()?;
    let rate_hz = 100.0;
    let mut tally = Tally::default();
    for held in 0..strokes.len() {
        let demos: Vec<Trajectory> =
            strokes.iter().enumerate().filter(|(i, _)| *i != held).map(|(_, s)| s.clone()).collect();
        let target = &strokes[held];
        for (k, avg) in averages(&demos, rate_hz)?.iter().enumerate() {
            tally.add(k, rmse_time_normalised(avg, target), rmse_dtw(avg, target))?;
            if held == strokes.len() - 1 {
                println!(
                    "reference held out, {}: duration {:.2} s (reference {:.2} s)",
                    METHODS[k],
                    avg.duration(),
                    target.duration()
                );
            }
        }
    }
    tally.print("Recorded handwriting, leave one stroke out, RMSE in m");
    Ok(())
}

fn baxter(seeds: u64) -> Result<(), String> {
    let fixed = PickPlaceParams::default();
    let varying = PickPlaceVaryingParams::default();
    let build = |task: &'static str, plans| {
        BaxterTaskWorld::build("w", task, BaxterArm::default(), plans, 4, 0, 100.0, &fixed.arm.ik, None)
            .map_err(|e| format!("{e:?}"))
    };
    let worlds = [
        ("pick-place fixed", build("pick-place", (0..4).map(|i| fixed.plan(i)).collect())?, false),
        ("pick-place varying", build("pick-place-varying", (0..4).map(|i| varying.plan(i)).collect())?, true),
        (
            "write 412",
            write_world(&WriteParams { text: "412".into(), ..WriteParams::default() }).map_err(|e| format!("{e:?}"))?,
            false,
        ),
    ];
    for (name, world, varies) in &worlds {
        let scene = world.scene();
        let kin: &dyn Kinematics = scene.view.kinematics.as_deref().ok_or("no kinematics")?;
        let teacher = SimulatedTeacher::new(TeacherParams::default(), &scene).map_err(|e| e.to_string())?;
        let ideal = &scene.truth.ideal[0];
        let (mut joint, mut ee, mut held_out) = (Tally::default(), Tally::default(), Tally::default());
        for seed in 0..seeds {
            let mut rng = stream(seed, "dba-timing/demos", 0);
            let demos = (0..5)
                .map(|i| teacher.demonstrate(if *varies { i % 4 } else { 0 }, &mut rng))
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| e.to_string())?;
            for (k, avg) in averages(&demos[..4], scene.view.rate_hz)?.iter().enumerate() {
                joint.add(k, rmse_time_normalised(avg, ideal), rmse_dtw(avg, ideal))?;
                ee.add(k, rmse_ee_time_normalised(kin, avg, ideal), rmse_ee_dtw(kin, avg, ideal))?;
                if !varies {
                    held_out.add(k, rmse_ee_time_normalised(kin, avg, &demos[4]), rmse_ee_dtw(kin, avg, &demos[4]))?;
                }
            }
        }
        joint.print(&format!("{name}: joint RMSE to M_Std (rad), one case per seed"));
        ee.print(&format!("{name}: end-effector RMSE to M_Std (m)"));
        if !varies {
            held_out.print(&format!("{name}: end-effector RMSE to a fifth, held-out demonstration (m)"));
        }
    }
    Ok(())
}

fn run() -> Result<(), String> {
    let seeds: u64 = std::env::args().nth(1).map_or(Ok(10), |s| s.parse()).map_err(|e| format!("seeds: {e}"))?;
    handwriting()?;
    baxter(seeds)
}

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
