//! Whole experiments at tiny size: shipped configs, outputs, reproducibility.

use crate::util::{TINY_NAV, alfd, files, outcome, root, write_config};
use alfd::nav::grid::{Cell, CostGrid, Shape};
use std::path::Path;

/// Overrides that shrink a shipped config to a few seconds.
fn tiny_overrides(config: &str) -> Vec<&'static str> {
    let text = std::fs::read_to_string(root().join(config)).unwrap();
    if text.contains("synthetic-terrain") {
        let mut v = vec!["world.size=64", "evaluation.validation_pairs=6", "repetitions=1", "learner.iterations=4"];
        if text.contains("validation_starts") {
            v.push("evaluation.validation_starts=2");
        }
        if text.contains("[output]") || text.contains("output.") {
            v.push("output.map_repetitions=1");
        }
        v
    } else {
        vec!["repetitions=1"]
    }
}

fn shipped_configs() -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![root().join("configs")];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "toml") {
                out.push(p.strip_prefix(root()).unwrap().to_string_lossy().into_owned());
            }
        }
    }
    out.sort();
    out
}

#[test]
fn every_shipped_config_validates() {
    let configs = shipped_configs();
    assert!(configs.iter().any(|c| c.ends_with("quickstart.toml")), "{configs:?}");
    for c in configs {
        let (code, _, err) = outcome(&alfd(&["validate", &c]));
        assert_eq!(code, 0, "{c}: {err}");
        // and at every scale it defines
        let table: toml::Table = toml::from_str(&std::fs::read_to_string(root().join(&c)).unwrap()).unwrap();
        for scale in table
            .get("scales")
            .and_then(|s| s.as_table())
            .map(|t| t.keys().cloned().collect::<Vec<_>>())
            .unwrap_or_default()
        {
            let (code, _, err) = outcome(&alfd(&["validate", &c, "--scale", &scale]));
            assert_eq!(code, 0, "{c} --scale {scale}: {err}");
        }
    }
}

/// Rows of `metrics.csv` as (arm, repetition, round, examples, metric, value).
fn metric_rows(dir: &Path) -> Vec<(String, usize, usize, usize, String, f64)> {
    let csv = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    csv.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[0].into(),
                f[1].parse().unwrap(),
                f[2].parse().unwrap(),
                f[3].parse().unwrap(),
                f[4].into(),
                f[5].parse().unwrap(),
            )
        })
        .collect()
}

#[test]
fn small_fig6_runs_end_to_end_with_paired_subsets() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("fig6");
    let cfg = "configs/paper/fig6_training_sets.toml";
    let (code, _, err) = outcome(&alfd(&["run", cfg, "--scale", "small", "-q", "--out", out.to_str().unwrap()]));
    assert_eq!(code, 0, "{err}");
    let rows = metric_rows(&out);
    // sizes 2 and 4: 4 subset draws per arm; size 6 (each arm's whole set): trained once
    for arm in ["expert", "novelty", "qbb"] {
        for (n, draws) in [(2, 4), (4, 4), (6, 1)] {
            let k = rows.iter().filter(|r| r.0 == arm && r.3 == n && r.4 == "cost_ratio_mean").count();
            assert_eq!(k, draws, "{arm} at {n}");
        }
        assert!(out.join(format!("training_sets/{arm}/rep0.json")).is_file());
        // each whole set drawn on its learned cost (the paper's Fig. 6a)
        assert!(out.join(format!("maps/rep0/{arm}/full_set_learned_cost.png")).is_file(), "{arm}");
    }
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    for pair in ["expert vs novelty", "expert vs qbb", "novelty vs qbb"] {
        assert!(summary.contains(&format!("### {pair}")), "{summary}");
        assert!(summary.contains(&format!("**{pair}** on cost_ratio_mean (paired t-test")), "{summary}");
    }
}

#[test]
fn subset_draws_are_shared_by_arms() {
    // Arm b starts from arm a's set and asks nothing more: with the same draws
    // of positions, every subset it trains on is a's, so every value matches.
    let d = tempfile::tempdir().unwrap();
    let text = format!(
        "{}\n[design]\nkind = \"subsets\"\nsizes = [2, 3]\nsubsets = 3\n",
        TINY_NAV.replace(
            "rounds = 2\nbatch = 2\n[arms.strategy]\nkind = \"expert-choice\"",
            "rounds = 0\nbatch = 2\nseed_from = { arm = \"random\" }\n[arms.strategy]\nkind = \"expert-choice\""
        )
    );
    assert!(text.contains("seed_from"), "{text}");
    let cfg = write_config(d.path(), "pairs.toml", &text);
    let out = d.path().join("pairs");
    let (code, _, err) = outcome(&alfd(&["run", &cfg, "-q", "--out", out.to_str().unwrap()]));
    assert_eq!(code, 0, "{err}");
    let rows = metric_rows(&out);
    let of = |arm: &str| -> Vec<(usize, usize, String, f64)> {
        rows.iter().filter(|r| r.0 == arm).map(|r| (r.1, r.3, r.4.clone(), r.5)).collect()
    };
    let (a, b) = (of("random"), of("expert"));
    assert_eq!(a.iter().filter(|r| r.2 == "cost_ratio_mean").count(), 2 * (3 + 3), "{a:?}");
    assert_eq!(a, b);
}

#[test]
fn quickstart_runs_end_to_end_and_writes_every_output() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("qs");
    let mut args = vec!["run", "configs/quickstart.toml", "-q", "--out", out.to_str().unwrap()];
    let over: Vec<String> =
        tiny_overrides("configs/quickstart.toml").iter().flat_map(|o| ["--set".to_string(), o.to_string()]).collect();
    args.extend(over.iter().map(String::as_str));
    let (code, _, err) = outcome(&alfd(&args));
    assert_eq!(code, 0, "{err}");
    for f in [
        "manifest.json",
        "metrics.csv",
        "summary.md",
        "queries.json",
        "plots/learning_curve.png",
        "plots/learning_curve.svg",
    ] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    assert!(csv.starts_with("arm,repetition,round,examples,metric,value\n"), "{}", &csv[..80.min(csv.len())]);
    assert!(csv.contains("cost_ratio_mean"));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    for key in ["alfd_version", "seed", "config", "plugins"] {
        assert!(manifest.get(key).is_some(), "manifest lacks {key}");
    }
    // resolved config: defaults filled in
    assert!(manifest.pointer("/config/oracle/kind").is_some());
    let maps: Vec<String> = files(&out.join("maps")).into_iter().map(|(p, _)| p).collect();
    for stem in ["true_cost", "learned_cost", "imagery"] {
        assert!(maps.iter().any(|p| p.contains(stem) && p.ends_with(".png")), "no {stem} map in {maps:?}");
    }
}

fn run_tiny(dir: &Path, name: &str, extra: &[&str]) -> std::path::PathBuf {
    let cfg = write_config(dir, &format!("{name}.toml"), TINY_NAV);
    let out = dir.join(name);
    let mut args = vec!["run", cfg.as_str(), "-q", "--out", out.to_str().unwrap()];
    for e in extra {
        args.push("--set");
        args.push(e);
    }
    let (code, _, err) = outcome(&alfd(&args));
    assert_eq!(code, 0, "{err}");
    out
}

#[test]
fn same_seed_gives_identical_files() {
    let d = tempfile::tempdir().unwrap();
    let a = run_tiny(d.path(), "a", &[]);
    let b = run_tiny(d.path(), "b", &[]);
    let (fa, fb) = (files(&a), files(&b));
    assert_eq!(fa.iter().map(|f| &f.0).collect::<Vec<_>>(), fb.iter().map(|f| &f.0).collect::<Vec<_>>());
    for ((name, x), (_, y)) in fa.iter().zip(&fb) {
        assert!(x == y, "{name} differs between identical runs");
    }
    let c = run_tiny(d.path(), "c", &["seed=6"]);
    assert_ne!(std::fs::read(a.join("metrics.csv")).unwrap(), std::fs::read(c.join("metrics.csv")).unwrap());
}

#[test]
fn thread_count_does_not_change_results() {
    let d = tempfile::tempdir().unwrap();
    let one = run_tiny(d.path(), "one", &["threads=1"]);
    let two = run_tiny(d.path(), "two", &["threads=2"]);
    assert_eq!(std::fs::read(one.join("metrics.csv")).unwrap(), std::fs::read(two.join("metrics.csv")).unwrap());
}

#[test]
fn report_rebuilds_summary_byte_for_byte() {
    let d = tempfile::tempdir().unwrap();
    let out = run_tiny(d.path(), "r", &[]);
    let before = std::fs::read(out.join("summary.md")).unwrap();
    let png_before = std::fs::read(out.join("plots/learning_curve.png")).unwrap();
    std::fs::remove_file(out.join("summary.md")).unwrap();
    std::fs::remove_dir_all(out.join("plots")).unwrap();
    let (code, _, err) = outcome(&alfd(&["report", out.to_str().unwrap()]));
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read(out.join("summary.md")).unwrap(), before);
    assert_eq!(std::fs::read(out.join("plots/learning_curve.png")).unwrap(), png_before);
}

#[test]
fn a_suite_runs_its_members_as_separate_experiments_and_report_rebuilds_it() {
    let d = tempfile::tempdir().unwrap();
    let suite = format!(
        "{TINY_NAV}\n[[suite]]\nname = \"smaller\"\n\"world.size\" = 48\ndescription = \"on 48 x 48\"\n\n\
         [[suite]]\nname = \"plain\"\n"
    );
    let cfg = write_config(d.path(), "suite.toml", &suite);
    let out = d.path().join("suite");
    let (code, _, err) = outcome(&alfd(&["run", &cfg, "-q", "--out", out.to_str().unwrap()]));
    assert_eq!(code, 0, "{err}");
    for f in ["suite.json", "summary.md", "smaller/metrics.csv", "plain/metrics.csv", "plain/summary.md"] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    // each member is exactly the base experiment with its overrides
    let alone = run_tiny(d.path(), "alone", &["world.size=48"]);
    assert_eq!(
        std::fs::read(out.join("smaller/metrics.csv")).unwrap(),
        std::fs::read(alone.join("metrics.csv")).unwrap()
    );
    let plain = run_tiny(d.path(), "plain_alone", &[]);
    assert_eq!(
        std::fs::read(out.join("plain/metrics.csv")).unwrap(),
        std::fs::read(plain.join("metrics.csv")).unwrap()
    );
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(summary.starts_with("# tiny\n"), "{summary}");
    assert!(summary.contains("- [`smaller/`](smaller/summary.md): on 48 x 48\n"), "{summary}");
    assert!(summary.contains("\n## smaller\n") && summary.contains("\n## plain\n"), "{summary}");
    assert!(summary.contains("\n### Final round\n"), "{summary}");
    // report rebuilds the members and the suite summary byte for byte
    let before = files(&out);
    std::fs::remove_file(out.join("summary.md")).unwrap();
    std::fs::remove_file(out.join("plain/summary.md")).unwrap();
    std::fs::remove_dir_all(out.join("smaller/plots")).unwrap();
    let (code, _, err) = outcome(&alfd(&["report", out.to_str().unwrap()]));
    assert_eq!(code, 0, "{err}");
    assert!(files(&out) == before, "report did not rebuild the suite folder byte for byte");
}

#[test]
fn a_bad_suite_member_is_named_and_nothing_is_written() {
    let d = tempfile::tempdir().unwrap();
    let suite = format!(
        "{TINY_NAV}\n[[suite]]\nname = \"ok\"\n\n[[suite]]\nname = \"bad\"\n\"arms[0].strategy.kind\" = \"nope\"\n"
    );
    let cfg = write_config(d.path(), "suite.toml", &suite);
    let out = d.path().join("suite");
    let (code, _, err) = outcome(&alfd(&["run", &cfg, "-q", "--out", out.to_str().unwrap()]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("suite[1] (bad): arms[0].strategy: unknown strategy kind \"nope\""), "{err}");
    assert!(err.contains("expert-choice"), "the registered kinds are listed: {err}");
    assert!(!out.exists());
    assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1, "only the config file is left");
}

/// Shortest-path cost from `start` to `goal` over the 8-connected edges of
/// `cost` (a plain binary-heap Dijkstra: the direct reference the saved
/// true-cost raster is checked against).
fn dijkstra_reference(cost: &CostGrid, start: Cell, goal: Cell) -> f64 {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let shape = cost.shape();
    let mut dist = vec![f64::INFINITY; shape.len()];
    let mut heap = BinaryHeap::new();
    dist[shape.index(start)] = 0.0;
    // keys as ordered bit patterns: non-negative finite f64s sort like their bits
    heap.push(Reverse((0f64.to_bits(), shape.index(start))));
    while let Some(Reverse((bits, u))) = heap.pop() {
        let du = f64::from_bits(bits);
        if du > dist[u] {
            continue;
        }
        let a = shape.cell(u);
        for (dr, dc) in (-1i64..=1).flat_map(|dr| (-1i64..=1).map(move |dc| (dr, dc))) {
            let (r, c) = (i64::from(a.row) + dr, i64::from(a.col) + dc);
            if (dr, dc) == (0, 0) || r < 0 || c < 0 || r >= shape.rows as i64 || c >= shape.cols as i64 {
                continue;
            }
            let b = Cell::new(r as u32, c as u32);
            let nd = du + cost.edge_cost(a, b);
            if nd < dist[shape.index(b)] {
                dist[shape.index(b)] = nd;
                heap.push(Reverse((nd.to_bits(), shape.index(b))));
            }
        }
    }
    dist[shape.index(goal)]
}

#[test]
fn rasters_saves_every_scalar_map_as_npy_and_changes_nothing_else() {
    use alfd_framework::npy;
    let d = tempfile::tempdir().unwrap();
    let plain = run_tiny(d.path(), "plain", &[]);
    let with = run_tiny(d.path(), "with", &["output.rasters=true"]);
    let (fp, fw) = (files(&plain), files(&with));
    // every file of the plain run is there, byte for byte (the manifest records the key)
    for (name, bytes) in &fp {
        let other = fw.iter().find(|f| &f.0 == name).unwrap_or_else(|| panic!("{name} missing with rasters"));
        if name != "manifest.json" {
            assert!(&other.1 == bytes, "{name} differs with rasters on");
        }
    }
    assert!(fp.iter().all(|f| !f.0.ends_with(".npy")), "npy written without output.rasters");
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(with.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest.pointer("/config/output/rasters"), Some(&serde_json::Value::Bool(true)));
    // the extra files are exactly one .npy beside each scalar map's PNG
    let extra: Vec<&String> = fw.iter().map(|f| &f.0).filter(|n| !fp.iter().any(|f| &f.0 == *n)).collect();
    assert!(!extra.is_empty());
    for n in &extra {
        assert!(n.ends_with(".npy"), "{n}");
        assert!(fw.iter().any(|f| f.0 == n.replace(".npy", ".png")), "{n} has no PNG beside it");
    }
    for stem in ["maps/rep0/true_cost.npy", "maps/rep0/random/round2_learned_cost.npy"] {
        assert!(extra.iter().any(|n| n.as_str() == stem), "no {stem} in {extra:?}");
    }
    assert!(!extra.iter().any(|n| n.contains("imagery")), "a colour image has no raster: {extra:?}");
    for n in &extra {
        let a = npy::read::<f64>(&with.join(n)).unwrap();
        assert_eq!(a.shape, vec![64, 64], "{n}");
        assert!(a.data.iter().all(|v| v.is_finite()), "{n}");
    }
    // The saved true cost is the one the noise-free expert planned on: each of
    // its demonstrations costs, on the raster, exactly the optimum found there.
    let truth = npy::read::<f64>(&with.join("maps/rep0/true_cost.npy")).unwrap();
    let truth = CostGrid::new(Shape::new(64, 64), truth.data).expect("finite positive costs");
    let sets: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(with.join("training_sets/expert/rep0.json")).unwrap()).unwrap();
    let cell = |v: &serde_json::Value| Cell::new(v["row"].as_u64().unwrap() as u32, v["col"].as_u64().unwrap() as u32);
    let demos = sets.as_array().unwrap();
    assert!(demos.len() >= 4);
    for demo in demos {
        let path: Vec<Cell> = demo["answer"]["path"].as_array().unwrap().iter().map(cell).collect();
        let cost = truth.path_cost(&path);
        let best = dijkstra_reference(&truth, path[0], *path.last().unwrap());
        assert!((cost - best).abs() <= 1e-9 * best, "demonstration costs {cost} on the saved raster, optimum {best}");
    }
}

#[test]
fn raster_dem_learns_on_the_bundled_dem_and_writes_placed_geotiffs() {
    use alfd_framework::geotiff;
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("dem");
    let (code, _, err) = outcome(&alfd(&[
        "run",
        "configs/raster_dem.toml",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--set",
        "repetitions=1",
        "--set",
        "arms[0].rounds=1",
        "--set",
        "arms[1].rounds=1",
        "--set",
        "output.rasters=\"both\"",
    ]));
    assert_eq!(code, 0, "{err}");
    let dem = geotiff::read(&root().join("configs/data/dem/jacksboro_dem.tif")).unwrap();
    assert_eq!(dem.shape, Shape::new(160, 200));
    assert_eq!(dem.nodata, Some(-32768.0));
    let place = dem.georef.clone().expect("the bundled DEM is georeferenced");
    let [dy, dx] = place.cell_size_m(dem.shape).unwrap();
    assert!((dy - 92.5).abs() < 0.2 && (dx - 74.5).abs() < 0.3, "{dy} x {dx}");
    // every scalar map comes as a GeoTIFF placed like the DEM, with the .npy's values
    let tifs: Vec<String> = files(&out).into_iter().map(|f| f.0).filter(|n| n.ends_with(".tif")).collect();
    for stem in ["maps/rep0/true_cost", "maps/rep0/random/round1_learned_cost", "maps/rep0/novelty/round0_novelty_map"]
    {
        assert!(tifs.iter().any(|n| *n == format!("{stem}.tif")), "no {stem}.tif in {tifs:?}");
    }
    for n in &tifs {
        let t = geotiff::read(&out.join(n)).unwrap();
        assert_eq!(t.georef.as_ref(), Some(&place), "{n}");
        assert_eq!(t.shape, dem.shape, "{n}");
        let npy = alfd_framework::npy::read::<f64>(&out.join(n.replace(".tif", ".npy"))).unwrap();
        let want: Vec<f32> = npy.data.iter().map(|&v| v as f32).collect();
        assert_eq!(t.bands[0], want, "{n}");
    }
    // the true cost is the slope threshold: 10 on slopes of 15 degrees or more, else 1
    let truth = geotiff::read(&out.join("maps/rep0/true_cost.tif")).unwrap();
    let steep = truth.bands[0].iter().filter(|&&v| v == 10.0).count();
    assert_eq!(steep + truth.bands[0].iter().filter(|&&v| v == 1.0).count(), dem.shape.len());
    assert!(steep > dem.shape.len() / 5 && steep < dem.shape.len() * 4 / 5, "{steep} steep cells");
    let dem_path = root().join("configs/data/dem/jacksboro_dem.tif");
    let params = format!(
        "bands = [{:?}]\nband_names = [\"elevation\"]\nelevation_band = \"elevation\"",
        dem_path.to_string_lossy()
    );
    let world = alfd_worlds::nav::raster::RasterWorld::new(toml::from_str(&params).unwrap());
    let scene = world.scene(std::sync::Arc::new(alfd::nav::test_utils::SimpleDijkstra));
    let f = &scene.unwrap().view.features;
    let slope = f.band_index("slope").unwrap();
    for (i, &c) in truth.bands[0].iter().enumerate() {
        assert_eq!(c == 10.0, f.at(i)[slope] >= 15.0, "cell {i}");
    }
    let rows = metric_rows(&out);
    assert!(rows.iter().any(|r| r.4 == "regret_mean" && r.5 >= 1.0), "{rows:?}");
}

/// Issue 18: on real terrain (the bundled USGS DEM crop, slope-threshold true
/// cost), LEARCH's default learns: the excess over 1 of both the cost ratio
/// and the true-cost regret (`T(P) / T(P*)`) more than halves from 2 to 10
/// demonstrations, in every arm. With the linear regressor (the default
/// before 2026-12-24) the regret's excess fell by less than half (1.85 →
/// 1.50 and 1.57 over 3 repetitions; the tree: 1.86 → 1.10 and 1.12).
#[test]
fn default_learch_lowers_cost_ratio_and_regret_with_data_on_the_bundled_dem() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("dem");
    let (code, _, err) = outcome(&alfd(&[
        "run",
        "configs/raster_dem.toml",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--set",
        "repetitions=2",
        "--set",
        "output.rasters=false",
    ]));
    assert_eq!(code, 0, "{err}");
    let rows = metric_rows(&out);
    let mean = |arm: &str, examples: usize, metric: &str| {
        let v: Vec<f64> = rows.iter().filter(|r| r.0 == arm && r.3 == examples && r.4 == metric).map(|r| r.5).collect();
        assert_eq!(v.len(), 2, "{arm} {examples} {metric}");
        v.iter().sum::<f64>() / 2.0
    };
    for arm in ["random", "novelty"] {
        for metric in ["cost_ratio_mean", "regret_mean"] {
            let (first, last) = (mean(arm, 2, metric), mean(arm, 10, metric));
            assert!(last - 1.0 < 0.5 * (first - 1.0), "{arm}: {metric} {first} with 2 paths, {last} with 10");
        }
    }
}
