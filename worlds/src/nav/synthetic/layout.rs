//! The terrain layout: elevation and the class of every cell.
//!
//! Order of construction (later steps win where they overlap):
//! rolling hills → a meandering river (sine-generated curve) carving its
//! valley → ponds in low ground → grassland (short/tall by a moisture
//! field), dry sand patches, bush thickets, forest patches (deciduous or
//! conifer; conifers favour high ground) with bushy fringes → controlled
//! burns (large, straight-edged patches over vegetation) → cleared lawns
//! around building clusters → water → sandy river banks → mown road
//! verges → the road network (a minimum spanning tree over clusters,
//! junctions and map exits, plus a few loops; bridges cross the river) →
//! buildings (rotated rectangles near the cluster centres, clear of roads
//! and water).
//!
//! Object placement draws from named sequential streams (few draws); every
//! full-grid field is a counter-based noise, so the result does not depend
//! on the thread count.

use super::classes::*;
use super::params::SyntheticTerrainParams;
use crate::nav::noise::{self, fbm, quantile};
use crate::nav::ops::distance_to;
use alfd_framework::rng::{StreamRng, stream};
use alfd_nav::grid::Shape;
use rand::Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;

/// Classes, per-object attributes and bare-earth elevation of a world.
pub(crate) struct Layout {
    /// Grid shape.
    pub shape: Shape,
    /// Class code per cell (see [`super::classes`]).
    pub classes: Vec<u8>,
    /// Per-object attribute in [0, 1) (roof kind of a building, age of a
    /// burn, surface of a road, turbidity of water); 0 elsewhere.
    pub aux: Vec<f32>,
    /// Bare-earth elevation, metres.
    pub dtm: Vec<f32>,
}

pub(super) struct Ctx {
    pub(super) shape: Shape,
    pub(super) cell_m: f64,
    pub(super) seed: u64,
}

impl Ctx {
    /// Metres to cells.
    fn c(&self, m: f64) -> f64 {
        m / self.cell_m
    }
    fn rng(&self, name: &str) -> StreamRng {
        stream(self.seed, &format!("terrain/{name}"), 0)
    }
    fn key(&self, name: &str) -> u64 {
        noise::key(self.seed, name)
    }
    fn fbm_m(&self, name: &str, scale_m: f64, octaves: u32, gain: f32) -> Vec<f32> {
        fbm(self.shape, self.key(name), self.c(scale_m).max(2.0), octaves, gain)
    }
    fn area_km2(&self) -> f64 {
        self.shape.len() as f64 * self.cell_m * self.cell_m / 1e6
    }
    fn count(&self, per_km2: f64, min: usize) -> usize {
        ((self.area_km2() * per_km2).round() as usize).max(min)
    }
    fn idx(&self, r: i64, c: i64) -> Option<usize> {
        let s = self.shape;
        (r >= 0 && c >= 0 && (r as usize) < s.rows && (c as usize) < s.cols).then(|| r as usize * s.cols + c as usize)
    }
}

fn gaussian(rng: &mut StreamRng, sd: f64) -> f64 {
    // sd is a finite positive constant at every call site
    Normal::new(0.0, sd.max(1e-12)).map_or(0.0, |n| n.sample(rng))
}

/// The layout of a world of `shape` from `seed`.
pub(crate) fn generate(shape: Shape, p: &SyntheticTerrainParams, seed: u64) -> Layout {
    let ctx = Ctx { shape, cell_m: p.cell_size_m, seed };
    let n = shape.len();
    let cols = shape.cols;

    // --- Hills and the river ------------------------------------------------
    let hills = ctx.fbm_m("elevation", 900.0, 7, 0.45);
    let centre = river_centreline(&ctx);
    let d_river = distance_to(&centre, shape);
    let half_width = ctx.c(7.0).max(0.8);
    let width_noise = ctx.fbm_m("river-width", 90.0, 2, 0.5);
    let relief = p.relief_m as f32;
    let valley_w = ctx.c(170.0) as f32;
    let mut dtm: Vec<f32> = hills
        .par_iter()
        .zip(d_river.par_iter())
        .map(|(&h, &d)| {
            let valley = (-(d / valley_w).powi(2)).exp();
            100.0 + relief * (1.7 * h - 0.45 * valley)
        })
        .collect();
    let water_river: Vec<bool> = d_river
        .par_iter()
        .zip(width_noise.par_iter())
        .map(|(&d, &w)| f64::from(d) < half_width * (1.0 + 0.9 * f64::from(w)))
        .collect();

    // --- Ponds ----------------------------------------------------------------
    let mut water_pond = vec![false; n];
    let mut pond_turbidity = vec![0.0f32; n];
    {
        let mut rng = ctx.rng("ponds");
        let edge_noise = ctx.fbm_m("pond-edge", 25.0, 3, 0.5);
        for _ in 0..ctx.count(0.6, 1) {
            let margin_r = (shape.rows as f64 * 0.1).max(3.0);
            let margin_c = (cols as f64 * 0.1).max(3.0);
            let mut best: Option<(f32, f64, f64)> = None;
            for _ in 0..12 {
                let r = rng.gen_range(margin_r..(shape.rows as f64 - margin_r));
                let c = rng.gen_range(margin_c..(cols as f64 - margin_c));
                let i = r as usize * cols + c as usize;
                if f64::from(d_river[i]) < ctx.c(70.0) {
                    continue;
                }
                if best.is_none_or(|(e, _, _)| dtm[i] < e) {
                    best = Some((dtm[i], r, c));
                }
            }
            let Some((_, pr, pc)) = best else { continue };
            let radius = ctx.c(rng.gen_range(14.0..38.0)).max(1.5);
            let aspect = rng.gen_range(0.55..1.0);
            let angle: f64 = rng.gen_range(0.0..std::f64::consts::PI);
            let turbidity = rng.gen_range(0.0..0.5f32);
            let (sa, ca) = angle.sin_cos();
            let reach = (radius * 1.5).ceil() as i64;
            for r in (pr as i64 - reach)..=(pr as i64 + reach) {
                for c in (pc as i64 - reach)..=(pc as i64 + reach) {
                    let Some(i) = ctx.idx(r, c) else { continue };
                    let (dy, dx) = (r as f64 - pr, c as f64 - pc);
                    let (u, v) = (dx * ca + dy * sa, (-dx * sa + dy * ca) / aspect);
                    let rho = (u * u + v * v).sqrt() / radius;
                    if rho < 1.0 + 0.6 * f64::from(edge_noise[i]) {
                        water_pond[i] = true;
                        pond_turbidity[i] = turbidity;
                        dtm[i] -= (0.8 * (1.0 - rho.min(1.0))) as f32;
                    }
                }
            }
        }
    }

    // --- Road network (nodes and polylines; rasterised later) ----------------
    let clusters = place_points(&ctx, "clusters", ctx.count(0.7, 2), &d_river, half_width + ctx.c(45.0), 0.4);
    let junctions = place_points(&ctx, "junctions", ctx.count(1.6, 3), &d_river, half_width + 3.0, 0.25);
    let exits = border_points(&ctx, (ctx.area_km2().sqrt() * 1.5).round().max(3.0) as usize);
    let mut nodes: Vec<(f64, f64)> = clusters.clone();
    nodes.extend(&junctions);
    nodes.extend(&exits);
    let (road_mask, road_aux) = road_network(&ctx, &nodes, &d_river, half_width);

    // --- Vegetation, sand -----------------------------------------------------
    let moist = ctx.fbm_m("moisture", 350.0, 4, 0.5);
    let forest = ctx.fbm_m("forest", 320.0, 6, 0.55);
    let ttype = ctx.fbm_m("tree-type", 550.0, 3, 0.5);
    let sand = ctx.fbm_m("sand", 140.0, 4, 0.5);
    let thicket = ctx.fbm_m("bushes", 55.0, 4, 0.5);
    let fringe_noise = ctx.fbm_m("fringe", 30.0, 2, 0.5);
    let near_river = |d: f32| (-(f64::from(d) * ctx.cell_m / 60.0) as f32).exp();
    let forest_score: Vec<f32> =
        forest.par_iter().zip(d_river.par_iter()).map(|(&f, &d)| f + 0.22 * near_river(d)).collect();
    let moist_score: Vec<f32> =
        moist.par_iter().zip(d_river.par_iter()).map(|(&m, &d)| m + 0.3 * near_river(d)).collect();
    let mean_dtm = quantile(&dtm, 0.5);
    let type_score: Vec<f32> =
        ttype.par_iter().zip(dtm.par_iter()).map(|(&t, &z)| t + 0.35 * (z - mean_dtm) / relief.max(1.0)).collect();
    let thr_forest = quantile(&forest_score, 1.0 - p.forest_cover);
    let thr_moist = quantile(&moist_score, 0.55);
    let thr_type = quantile(&type_score, 0.5);
    let thr_sand = quantile(&sand, 0.986);
    let thr_thicket = quantile(&thicket, 0.93);
    let no_forest = p.forest_cover <= 0.0;

    let mut classes = vec![SHORT_GRASS; n];
    let mut aux = vec![0.0f32; n];
    classes.par_chunks_mut(cols).enumerate().for_each(|(r, row)| {
        for (c, k) in row.iter_mut().enumerate() {
            let i = r * cols + c;
            let f = forest_score[i];
            *k = if !no_forest && f >= thr_forest {
                if type_score[i] > thr_type { CONIFER } else { DECIDUOUS }
            } else if !no_forest && f >= thr_forest - 0.035 * (1.0 + 1.5 * fringe_noise[i]) {
                BUSHES
            } else if sand[i] > thr_sand {
                SAND
            } else if thicket[i] > thr_thicket {
                BUSHES
            } else if moist_score[i] > thr_moist {
                TALL_GRASS
            } else {
                SHORT_GRASS
            };
        }
    });

    // --- Controlled burns -----------------------------------------------------
    {
        let mut rng = ctx.rng("burns");
        let edge = ctx.fbm_m("burn-edge", 40.0, 3, 0.5);
        let lawn_clear = ctx.c(110.0);
        for _ in 0..ctx.count(0.45, 2) {
            let a = ctx.c(rng.gen_range(150.0..380.0)).max(6.0);
            let b = ctx.c(rng.gen_range(130.0..320.0)).max(6.0);
            let pr = rng.gen_range(0.0..shape.rows as f64);
            let pc = rng.gen_range(0.0..cols as f64);
            let angle: f64 = rng.gen_range(0.0..std::f64::consts::PI);
            let age = rng.gen_range(0.02..0.98f32);
            let (sa, ca) = angle.sin_cos();
            let reach = (0.5 * (a * a + b * b).sqrt() + 4.0).ceil() as i64;
            let wobble = ctx.c(6.0);
            for r in (pr as i64 - reach)..=(pr as i64 + reach) {
                for c in (pc as i64 - reach)..=(pc as i64 + reach) {
                    let Some(i) = ctx.idx(r, c) else { continue };
                    if !is_vegetation(classes[i]) {
                        continue;
                    }
                    let (dy, dx) = (r as f64 - pr, c as f64 - pc);
                    let (u, v) = (dx * ca + dy * sa, -dx * sa + dy * ca);
                    let w = wobble * f64::from(edge[i]) * 2.0;
                    if u.abs() < 0.5 * a + w && v.abs() < 0.5 * b + w {
                        let near_cluster =
                            clusters.iter().any(|&(cr, cc)| (cr - r as f64).hypot(cc - c as f64) < lawn_clear);
                        if !near_cluster {
                            classes[i] = BURNED;
                            aux[i] = age;
                        }
                    }
                }
            }
        }
    }

    // --- Lawns around building clusters ----------------------------------------
    let mut rng = ctx.rng("clusters/shape");
    let lawn_noise = ctx.fbm_m("lawn-edge", 30.0, 3, 0.5);
    let cluster_radius: Vec<f64> = clusters.iter().map(|_| ctx.c(rng.gen_range(60.0..100.0)).max(4.0)).collect();
    for (&(pr, pc), &radius) in clusters.iter().zip(&cluster_radius) {
        let reach = (radius * 1.6).ceil() as i64;
        for r in (pr as i64 - reach)..=(pr as i64 + reach) {
            for c in (pc as i64 - reach)..=(pc as i64 + reach) {
                let Some(i) = ctx.idx(r, c) else { continue };
                let rho = (r as f64 - pr).hypot(c as f64 - pc) / radius;
                if rho < 1.0 + 0.8 * f64::from(lawn_noise[i]) && classes[i] != WATER {
                    classes[i] = SHORT_GRASS;
                    aux[i] = 0.0;
                }
            }
        }
    }

    // --- Water and sandy banks --------------------------------------------------
    let bank = ctx.fbm_m("banks", 45.0, 3, 0.5);
    let bank_w = ctx.c(9.0).max(1.0);
    let river_turbidity = ctx.fbm_m("turbidity", 200.0, 2, 0.5);
    classes.par_iter_mut().zip(aux.par_iter_mut()).enumerate().for_each(|(i, (k, a))| {
        if water_river[i] {
            *k = WATER;
            *a = 0.55 + 0.4 * river_turbidity[i];
        } else if water_pond[i] {
            *k = WATER;
            *a = pond_turbidity[i];
        } else if f64::from(d_river[i]) < half_width * 1.9 + bank_w && bank[i] > 0.12 && *k != BUILDING {
            *k = SAND;
            *a = 0.0;
        }
    });

    // --- Road verges, roads ------------------------------------------------------
    let d_road = distance_to(&road_mask, shape);
    let verge = ctx.c(4.5).max(1.0) as f32;
    classes.par_iter_mut().zip(aux.par_iter_mut()).enumerate().for_each(|(i, (k, a))| {
        if road_mask[i] {
            *k = ROAD;
            *a = road_aux[i];
        } else if d_road[i] <= verge && matches!(*k, TALL_GRASS | BUSHES | DECIDUOUS | CONIFER | BURNED) {
            *k = SHORT_GRASS;
            *a = 0.0;
        }
    });

    // --- Buildings ----------------------------------------------------------------
    place_buildings(&ctx, &clusters, &cluster_radius, &mut classes, &mut aux);

    Layout { shape, classes, aux, dtm }
}

/// Cells of a meandering river centreline across the map: a sine-generated
/// curve (Langbein & Leopold 1966) whose heading swings around a slowly
/// drifting mean direction, with wavelength and amplitude that vary along it.
pub(super) fn river_centreline(ctx: &Ctx) -> Vec<bool> {
    let s = ctx.shape;
    let mut rng = ctx.rng("river");
    let along_rows = rng.gen_bool(0.5); // flows top → bottom, else left → right
    let (len_u, len_v) = if along_rows { (s.rows as f64, s.cols as f64) } else { (s.cols as f64, s.rows as f64) };
    let mut u = -3.0;
    let mut v = len_v * rng.gen_range(0.3..0.7);
    let wavelength = ctx.c(260.0).max(12.0);
    let (k_wave, k_amp, k_drift): (u64, u64, u64) = (rng.r#gen(), rng.r#gen(), rng.r#gen());
    let mut phase: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
    let mut mask = vec![false; s.len()];
    let step = 0.5;
    let max_steps = (40.0 * (len_u + len_v) / step) as usize;
    for t in 0..max_steps {
        let sdist = t as f64 * step;
        let w = wavelength * (1.0 + 0.3 * f64::from(noise::noise1(k_wave, sdist / (3.0 * wavelength))));
        phase += std::f64::consts::TAU * step / w;
        let amp = 1.05 * (1.0 + 0.35 * f64::from(noise::noise1(k_amp, sdist / (4.0 * wavelength))));
        // drift towards the far edge, pulled back towards the middle of the map
        let centre_pull = -0.6 * (v / len_v - 0.5);
        let drift = 0.45 * f64::from(noise::noise1(k_drift, sdist / (6.0 * wavelength))) + centre_pull;
        let heading = (drift + amp * phase.sin()).clamp(-1.45, 1.45);
        u += step * heading.cos();
        v += step * heading.sin();
        if u > len_u + 3.0 || v < -3.0 || v > len_v + 3.0 {
            break;
        }
        let (r, c) = if along_rows { (u, v) } else { (v, u) };
        if let Some(i) = ctx.idx(r.round() as i64, c.round() as i64) {
            mask[i] = true;
        }
    }
    mask
}

/// `count` points spread over the interior, away from the river and from each other.
fn place_points(ctx: &Ctx, name: &str, count: usize, d_river: &[f32], river_gap: f64, spread: f64) -> Vec<(f64, f64)> {
    let s = ctx.shape;
    let mut rng = ctx.rng(name);
    let (mr, mc) = ((s.rows as f64 * 0.08).max(2.0), (s.cols as f64 * 0.08).max(2.0));
    let mut gap = spread * (s.len() as f64 / count as f64).sqrt();
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(count);
    let mut tries = 0;
    while out.len() < count && tries < 400 * count {
        tries += 1;
        if tries % (40 * count.max(1)) == 0 {
            gap *= 0.8; // crowded map: relax the spacing
        }
        let r = rng.gen_range(mr..(s.rows as f64 - mr).max(mr + 1.0));
        let c = rng.gen_range(mc..(s.cols as f64 - mc).max(mc + 1.0));
        let Some(i) = ctx.idx(r as i64, c as i64) else { continue };
        if f64::from(d_river[i]) < river_gap {
            continue;
        }
        if out.iter().any(|&(pr, pc)| (pr - r).hypot(pc - c) < gap) {
            continue;
        }
        out.push((r, c));
    }
    out
}

/// `count` points on the map border, where roads leave the map.
fn border_points(ctx: &Ctx, count: usize) -> Vec<(f64, f64)> {
    let s = ctx.shape;
    let mut rng = ctx.rng("exits");
    let (h, w) = ((s.rows - 1) as f64, (s.cols - 1) as f64);
    (0..count)
        .map(|k| {
            let t = rng.gen_range(0.1..0.9);
            match (k + rng.gen_range(0..4usize)) % 4 {
                0 => (0.0, t * w),
                1 => (h, t * w),
                2 => (t * h, 0.0),
                _ => (t * h, w),
            }
        })
        .collect()
}

/// Number of river crossings of the straight segment a → b.
fn crossings(ctx: &Ctx, a: (f64, f64), b: (f64, f64), d_river: &[f32], hw: f64) -> u32 {
    let len = (a.0 - b.0).hypot(a.1 - b.1);
    let steps = (len / 2.0).ceil().max(1.0) as usize;
    let mut inside = false;
    let mut n = 0;
    for k in 0..=steps {
        let t = k as f64 / steps as f64;
        let (r, c) = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
        let Some(i) = ctx.idx(r as i64, c as i64) else { continue };
        let now = f64::from(d_river[i]) < hw;
        if now && !inside {
            n += 1;
        }
        inside = now;
    }
    n
}

/// Rasterised road network connecting every node: a minimum spanning tree
/// (Prim, weights = length, ×3 per river crossing so bridges stay few) plus
/// loops to some second-nearest neighbours. Returns the road mask and a
/// per-cell surface attribute (one value per road segment).
fn road_network(ctx: &Ctx, nodes: &[(f64, f64)], d_river: &[f32], hw: f64) -> (Vec<bool>, Vec<f32>) {
    let s = ctx.shape;
    let m = nodes.len();
    let mut mask = vec![false; s.len()];
    let mut aux = vec![0.0f32; s.len()];
    if m < 2 {
        return (mask, aux);
    }
    let mut w = vec![0.0f64; m * m];
    for i in 0..m {
        for j in (i + 1)..m {
            let (a, b) = (nodes[i], nodes[j]);
            let len = (a.0 - b.0).hypot(a.1 - b.1);
            let x = crossings(ctx, a, b, d_river, hw * 1.5);
            let v = len * (1.0 + 2.0 * f64::from(x));
            w[i * m + j] = v;
            w[j * m + i] = v;
        }
    }
    // Prim's algorithm, O(m²).
    let mut in_tree = vec![false; m];
    let mut best = vec![(f64::INFINITY, usize::MAX); m];
    let mut edges: Vec<(usize, usize, bool)> = Vec::new();
    in_tree[0] = true;
    for j in 1..m {
        best[j] = (w[j], 0);
    }
    for _ in 1..m {
        let Some(j) = (0..m).filter(|&j| !in_tree[j]).min_by(|&a, &b| best[a].0.total_cmp(&best[b].0)) else {
            break;
        };
        in_tree[j] = true;
        edges.push((best[j].1, j, true));
        for k in 0..m {
            if !in_tree[k] && w[j * m + k] < best[k].0 {
                best[k] = (w[j * m + k], j);
            }
        }
    }
    let mut rng = ctx.rng("roads");
    for i in 0..m {
        let mut order: Vec<usize> = (0..m).filter(|&j| j != i).collect();
        order.sort_by(|&a, &b| w[i * m + a].total_cmp(&w[i * m + b]));
        if let Some(&j) = order.get(1) {
            let have = edges.iter().any(|&(a, b, _)| (a == i && b == j) || (a == j && b == i));
            // a loop road must leave both ends at an angle to the roads already
            // there, or it would run alongside one of them
            let clear = |from: usize, to: usize| {
                let dir = |a: usize, b: usize| (nodes[b].0 - nodes[a].0).atan2(nodes[b].1 - nodes[a].1);
                let d = dir(from, to);
                edges
                    .iter()
                    .filter_map(|&(a, b, _)| match (a == from, b == from) {
                        (true, _) => Some(dir(from, b)),
                        (_, true) => Some(dir(from, a)),
                        _ => None,
                    })
                    .all(|e| {
                        let diff = (d - e).rem_euclid(std::f64::consts::TAU);
                        diff.min(std::f64::consts::TAU - diff) > 0.75
                    })
            };
            if !have && clear(i, j) && clear(j, i) && rng.gen_bool(0.35) {
                edges.push((i, j, false));
            }
        }
    }
    let main_w = ctx.c(6.0).round().max(1.0) as i64;
    let track_w = ctx.c(3.5).round().max(1.0) as i64;
    for (a, b, main) in edges {
        let surface: f32 = rng.r#gen();
        let mut pts = vec![nodes[a], nodes[b]];
        // midpoint displacement: gentle curves
        loop {
            let longest = pts.windows(2).map(|p| (p[0].0 - p[1].0).hypot(p[0].1 - p[1].1)).fold(0.0, f64::max);
            if longest < 10.0 || pts.len() > 512 {
                break;
            }
            let mut next = Vec::with_capacity(pts.len() * 2);
            for p in pts.windows(2) {
                let (p0, p1) = (p[0], p[1]);
                let len = (p0.0 - p1.0).hypot(p0.1 - p1.1);
                let off = gaussian(&mut rng, 0.09 * len);
                let (nr, nc) = (-(p1.1 - p0.1) / len.max(1e-9), (p1.0 - p0.0) / len.max(1e-9));
                next.push(p0);
                next.push((0.5 * (p0.0 + p1.0) + off * nr, 0.5 * (p0.1 + p1.1) + off * nc));
            }
            next.push(pts[pts.len() - 1]);
            pts = next;
        }
        let width = if main { main_w } else { track_w };
        for p in pts.windows(2) {
            draw_line(ctx, p[0], p[1], width, &mut |i| {
                mask[i] = true;
                aux[i] = surface;
            });
        }
    }
    (mask, aux)
}

/// Calls `f` for the cells of an 8-connected line from `a` to `b` (clamped
/// to the grid), stamped `width × width`.
fn draw_line(ctx: &Ctx, a: (f64, f64), b: (f64, f64), width: i64, f: &mut impl FnMut(usize)) {
    let s = ctx.shape;
    let clamp = |p: (f64, f64)| {
        (p.0.round().clamp(0.0, (s.rows - 1) as f64) as i64, p.1.round().clamp(0.0, (s.cols - 1) as f64) as i64)
    };
    let (mut r0, mut c0) = clamp(a);
    let (r1, c1) = clamp(b);
    let (dr, dc) = ((r1 - r0).abs(), -(c1 - c0).abs());
    let (sr, sc) = (if r0 < r1 { 1 } else { -1 }, if c0 < c1 { 1 } else { -1 });
    let mut err = dr + dc;
    let lo = -(width - 1) / 2;
    let hi = width / 2;
    loop {
        for er in lo..=hi {
            for ec in lo..=hi {
                if let Some(i) = ctx.idx(r0 + er, c0 + ec) {
                    f(i);
                }
            }
        }
        if r0 == r1 && c0 == c1 {
            break;
        }
        let e2 = 2 * err;
        if e2 >= dc {
            err += dc;
            r0 += sr;
        }
        if e2 <= dr {
            err += dr;
            c0 += sc;
        }
    }
}

/// Buildings: rotated rectangles scattered around each cluster centre,
/// rejected when they would touch a road, water or another building.
fn place_buildings(ctx: &Ctx, clusters: &[(f64, f64)], radius: &[f64], classes: &mut [u8], aux: &mut [f32]) {
    let mut rng = ctx.rng("buildings");
    for (&(pr, pc), &rad) in clusters.iter().zip(radius) {
        let want = rng.gen_range(10..26usize);
        let street_angle: f64 = rng.gen_range(0.0..std::f64::consts::FRAC_PI_2);
        let mut placed = 0;
        for _ in 0..want * 6 {
            if placed == want {
                break;
            }
            let br = pr + gaussian(&mut rng, 0.45 * rad);
            let bc = pc + gaussian(&mut rng, 0.45 * rad);
            let a = ctx.c(rng.gen_range(8.0..22.0)).max(1.5);
            let b = ctx.c(rng.gen_range(8.0..18.0)).max(1.5);
            let angle = street_angle + gaussian(&mut rng, 0.06);
            let roof: f32 = rng.r#gen();
            let (sa, ca) = angle.sin_cos();
            let reach = (0.5 * (a * a + b * b).sqrt() + 2.0).ceil() as i64;
            let mut cells = Vec::new();
            let mut ok = true;
            'scan: for r in (br as i64 - reach)..=(br as i64 + reach) {
                for c in (bc as i64 - reach)..=(bc as i64 + reach) {
                    let (dy, dx) = (r as f64 - br, c as f64 - bc);
                    let (u, v) = (dx * ca + dy * sa, -dx * sa + dy * ca);
                    let inside = u.abs() <= 0.5 * a && v.abs() <= 0.5 * b;
                    let margin = u.abs() <= 0.5 * a + 1.5 && v.abs() <= 0.5 * b + 1.5;
                    if !margin {
                        continue;
                    }
                    match ctx.idx(r, c) {
                        None => {
                            ok = false;
                            break 'scan;
                        }
                        Some(i) => {
                            if matches!(classes[i], ROAD | WATER | BUILDING) {
                                ok = false;
                                break 'scan;
                            }
                            if inside {
                                cells.push(i);
                            }
                        }
                    }
                }
            }
            if ok && !cells.is_empty() {
                for i in cells {
                    classes[i] = BUILDING;
                    aux[i] = roof;
                }
                placed += 1;
            }
        }
    }
}
