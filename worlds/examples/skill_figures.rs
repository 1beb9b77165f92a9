//! Renders the skill worlds' figures (demonstrations per joint, end-effector
//! paths, the written page) to a folder, default `/tmp/skill_figures`, with
//! M_Std standing in for the model motion. Usage:
//! `cargo run -p alfd-worlds --features examples --example skill_figures -- [out_dir] [seed]`.

use alfd_framework::figure::Figure;
use alfd_framework::report::render::render;
use alfd_framework::rng::stream;
use alfd_skill::{SkillDataset, SkillModel};
use alfd_worlds::skill::metrics::figures;
use alfd_worlds::skill::teacher::{SimulatedTeacher, TeacherParams};
use alfd_worlds::skill::{BaxterArm, BaxterTaskWorld, PickPlaceVaryingParams, WriteParams, write_world};

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let out = std::path::PathBuf::from(args.get(1).map_or("/tmp/skill_figures", String::as_str));
    let seed: u64 = args.get(2).map_or(Ok(1), |s| s.parse())?;
    std::fs::create_dir_all(&out)?;
    let p = PickPlaceVaryingParams::default();
    let plans = (0..p.instances).map(|i| p.plan(i)).collect();
    let pp =
        BaxterTaskWorld::build("w", "pick-place-varying", BaxterArm::default(), plans, 4, 0, 100.0, &p.arm.ik, None)
            .map_err(|e| format!("{e:?}"))?;
    let wr = write_world(&WriteParams::default()).map_err(|e| format!("{e:?}"))?;
    for (name, world, same_instance) in [("pick_place_varying", pp, false), ("write", wr, true)] {
        let scene = world.scene();
        let teacher = SimulatedTeacher::new(TeacherParams::default(), &scene)?;
        let mut rng = stream(seed, "demos", 0);
        let demos = (0..4)
            .map(|i| teacher.demonstrate(if same_instance { 0 } else { i }, &mut rng))
            .collect::<Result<Vec<_>, _>>()?;
        let data = SkillDataset { demos, ..SkillDataset::default() };
        let model = SkillModel { motion: scene.truth.ideal[0].clone(), raw_average: None };
        let figs: Vec<Figure> = figures(
            scene.view.kinematics.as_deref(),
            scene.view.units.as_deref(),
            &scene.truth,
            0,
            &data.demos,
            Some(&model.motion),
            None,
        );
        for f in figs {
            for (ext, bytes) in render(&f)? {
                let path = out.join(format!("{name}_{}.{ext}", f.name()));
                std::fs::write(&path, bytes)?;
            }
        }
    }
    Ok(())
}

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
