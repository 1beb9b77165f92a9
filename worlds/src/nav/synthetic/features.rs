//! What the sensors see of a layout: the feature bands.
//!
//! Two imagery sources with their own physics, then derived bands:
//! * `ms_*`: a summer multispectral image (reflectance): class signature ×
//!   vegetation vigour (NIR, green up; red down) × crown texture × slow
//!   brightness drift × hillshade (sun from the south-east), plus sensor
//!   noise, then a mild point-spread blur (mixed pixels at edges);
//! * `rgb2_*`: an autumn colour photo from another sensor: leaf-colour
//!   signatures (deciduous trees turn orange-brown, grass dries), sun from
//!   the south-west, lower resolution (3×3 blur), misregistered by up to one
//!   cell, gamma-encoded 8-bit digital numbers;
//! * `ndvi`, `elevation` (bare earth + LiDAR noise), `slope` (of that noisy
//!   elevation), `roughness` (3×3 std of the surface model including
//!   vegetation and roofs), `tpi_31` (elevation minus its 31×31 mean);
//! * local texture (windowed std) and smoothed bands at several scales.
//!
//! Every per-cell draw is counter-based ([`crate::nav::noise`]).

use super::classes::*;
use super::layout::Layout;
use super::params::SyntheticTerrainParams;
use crate::nav::noise::{self, fbm, gauss};
use crate::nav::ops::{Sat, box_mean, gradient, hillshade_from, roughness, slope_deg, slope_from, window_std};
use alfd_framework::rng::stream;
use alfd_nav::grid::Shape;
use rand::Rng;
use rayon::prelude::*;

/// Windows (cells) of the texture bands.
pub const TEXTURE_WINDOWS: [usize; 2] = [5, 11];
/// Bands whose texture is computed.
pub const TEXTURE_BANDS: [&str; 3] = ["ms_red", "ms_nir", "rgb2_green"];
/// Windows (cells) of the smoothed bands.
pub const SMOOTH_WINDOWS: [usize; 3] = [5, 15, 45];
/// Bands that are smoothed.
pub const SMOOTH_BANDS: [&str; 4] = ["ms_red", "ms_green", "ms_nir", "ndvi"];

/// The names of the feature bands, in raster order.
pub fn band_names() -> Vec<String> {
    let mut v: Vec<String> = [
        "ms_red",
        "ms_green",
        "ms_blue",
        "ms_nir",
        "rgb2_red",
        "rgb2_green",
        "rgb2_blue",
        "ndvi",
        "elevation",
        "slope",
        "roughness",
        "tpi_31",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for b in TEXTURE_BANDS {
        for w in TEXTURE_WINDOWS {
            v.push(format!("texture_{b}_{w}"));
        }
    }
    for b in SMOOTH_BANDS {
        for w in SMOOTH_WINDOWS {
            v.push(format!("smooth_{b}_{w}"));
        }
    }
    v
}

fn lerp4(a: [f32; 4], b: [f32; 4], t: f32) -> [f32; 4] {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t, a[3] + (b[3] - a[3]) * t]
}

fn frac(x: f32) -> f32 {
    x - x.floor()
}

/// Per-cell raw signatures before blur: (ms 4, rgb2 3, surface height).
struct Raw {
    ms: [Vec<f32>; 4],
    rgb2: [Vec<f32>; 3],
    dsm: Vec<f32>,
}

fn raw_signatures(l: &Layout, p: &SyntheticTerrainParams, seed: u64, grad: &(Vec<f32>, Vec<f32>)) -> Raw {
    let s = l.shape;
    let n = s.len();
    let cell_m = p.cell_size_m;
    let nz = p.noise as f32;
    let c = |m: f64| (m / cell_m).max(2.0);
    let bright = fbm(s, noise::key(seed, "bright"), c(70.0), 3, 0.5);
    let bright2 = fbm(s, noise::key(seed, "bright2"), c(90.0), 3, 0.5);
    let vigour = fbm(s, noise::key(seed, "vigour"), c(45.0), 3, 0.5);
    let crown = fbm(s, noise::key(seed, "crown"), c(7.0), 2, 0.5);
    let sun1 = hillshade_from(&grad.0, &grad.1, 135.0, 40.0);
    let sun2 = hillshade_from(&grad.0, &grad.1, 225.0, 30.0);
    let flat1 = 40f32.to_radians().sin();
    let flat2 = 30f32.to_radians().sin();
    let k_tex = noise::key(seed, "texture");
    let k_ms = noise::key(seed, "sensor-ms");
    let k_dsm = noise::key(seed, "dsm");

    // Computed as one interleaved buffer of 8 values per cell (row-parallel),
    // then split into bands.
    let mut buf = vec![0.0f32; n * 8];
    buf.par_chunks_mut(s.cols * 8).enumerate().for_each(|(r, row)| {
        for (cc, px) in row.chunks_exact_mut(8).enumerate() {
            let i = r * s.cols + cc;
            let k = l.classes[i];
            let u = l.aux[i];
            let class = &CLASSES[k as usize];
            let mut ms = class.ms;
            let mut v2 = [class.rgb2[0], class.rgb2[1], class.rgb2[2], 0.0];
            let mut height = class.height_m;
            match k {
                BUILDING => {
                    let roof = ROOFS[((u * ROOFS.len() as f32) as usize).min(ROOFS.len() - 1)];
                    let b = 0.85 + 0.3 * frac(u * 7.0);
                    ms = roof.map(|x| x * b);
                    v2 = [roof[0] * b, roof[1] * b, roof[2] * b, 0.0];
                    height = 3.5 + 8.0 * frac(u * 13.0);
                }
                BURNED => {
                    let mix = 0.05 + 0.6 * u;
                    let regrow = CLASSES[SHORT_GRASS as usize].ms.map(|x| x * 0.85);
                    ms = lerp4(class.ms, regrow, mix);
                    let dry = CLASSES[TALL_GRASS as usize].rgb2;
                    let m2 = (mix + 0.15).min(1.0);
                    let c2 = class.rgb2;
                    v2 = [
                        c2[0] + (dry[0] - c2[0]) * m2,
                        c2[1] + (dry[1] - c2[1]) * m2,
                        c2[2] + (dry[2] - c2[2]) * m2,
                        0.0,
                    ];
                }
                ROAD => {
                    if u < 0.6 {
                        let b = 0.75 + 0.5 * u / 0.6;
                        ms = ms.map(|x| x * b);
                        v2 = v2.map(|x| x * b);
                    } else {
                        let sand = CLASSES[SAND as usize];
                        let b = 0.85 + 0.5 * (u - 0.6);
                        ms = lerp4(ms, sand.ms, 0.55).map(|x| x * b);
                        let s2 = [sand.rgb2[0], sand.rgb2[1], sand.rgb2[2], 0.0];
                        v2 = lerp4(v2, s2, 0.55).map(|x| x * b);
                    }
                }
                WATER => {
                    let t = u;
                    ms = [ms[0] + 0.05 * t, ms[1] + 0.055 * t, ms[2] + 0.04 * t, ms[3] + 0.015 * t];
                    v2 = [v2[0] + 0.05 * t, v2[1] + 0.055 * t, v2[2] + 0.04 * t, 0.0];
                }
                _ => {}
            }
            if is_vegetation(k) {
                let v = (2.0 * vigour[i] * nz).clamp(-0.9, 0.9);
                ms[0] *= 1.0 - 0.18 * v;
                ms[1] *= 1.0 + 0.12 * v;
                ms[3] *= 1.0 + 0.25 * v;
                v2[0] *= 1.0 - 0.1 * v;
                v2[1] *= 1.0 + 0.1 * v;
            }
            let tex = class.texture * nz * (2.4 * crown[i] + 0.6 * gauss(k_tex, i as u64));
            let t1 = (1.0 + tex).max(0.2);
            let t2 = (1.0 + 0.8 * tex).max(0.2);
            let b1 = 1.0 + 0.16 * nz * bright[i];
            let b2 = 1.0 + 0.2 * nz * bright2[i];
            let mut i1 = (sun1[i] / flat1).clamp(0.35, 1.5);
            let mut i2 = (sun2[i] / flat2).clamp(0.35, 1.5);
            if k == WATER {
                // a flat surface: terrain shading barely reaches it (x^0.25)
                i1 = i1.sqrt().sqrt();
                i2 = i2.sqrt().sqrt();
            }
            for b in 0..4 {
                let e = 0.005 * nz * gauss(k_ms, (i * 4 + b) as u64);
                px[b] = (ms[b] * t1 * b1 * i1 + e).max(0.002);
            }
            for b in 0..3 {
                px[4 + b] = (v2[b] * t2 * b2 * i2).max(0.002);
            }
            let veg_tex = if height > 0.3 && k != BUILDING { 1.0 + 0.35 * nz * 2.0 * crown[i] } else { 1.0 };
            px[7] = l.dtm[i] + height * veg_tex.max(0.1) + 0.04 * nz * gauss(k_dsm, i as u64);
        }
    });
    let band = |b: usize| -> Vec<f32> { buf.par_chunks_exact(8).map(|px| px[b]).collect() };
    Raw { ms: [band(0), band(1), band(2), band(3)], rgb2: [band(4), band(5), band(6)], dsm: band(7) }
}

/// Shifts a band by `(dr, dc)` cells (edge values repeat).
fn shifted(src: &[f32], s: Shape, dr: i64, dc: i64) -> Vec<f32> {
    let mut out = vec![0.0f32; s.len()];
    out.par_chunks_mut(s.cols).enumerate().for_each(|(r, row)| {
        let rr = (r as i64 + dr).clamp(0, s.rows as i64 - 1) as usize;
        for (c, o) in row.iter_mut().enumerate() {
            let cc = (c as i64 + dc).clamp(0, s.cols as i64 - 1) as usize;
            *o = src[rr * s.cols + cc];
        }
    });
    out
}

/// All feature bands of a layout, named as [`band_names`], and the true
/// slope (degrees) of the bare earth.
pub(crate) fn synthesize(l: &Layout, p: &SyntheticTerrainParams, seed: u64) -> (Vec<Vec<f32>>, Vec<f32>) {
    let s = l.shape;
    let nz = p.noise as f32;
    let grad = gradient(&l.dtm, s, p.cell_size_m);
    let raw = raw_signatures(l, p, seed, &grad);
    let Raw { ms, rgb2, dsm } = raw;

    // Summer image: mild point-spread function.
    let ms: Vec<Vec<f32>> = ms
        .into_iter()
        .map(|b| {
            let m = box_mean(&b, s, 3);
            b.par_iter().zip(m.par_iter()).map(|(x, y)| 0.6 * x + 0.4 * y).collect()
        })
        .collect();

    // Autumn photo: lower resolution, misregistered, gamma-encoded 8-bit.
    let mut rng = stream(seed, "terrain/rgb2-registration", 0);
    let (dr, dc) = (rng.gen_range(-1..=1i64), rng.gen_range(-1..=1i64));
    let k_dn = noise::key(seed, "sensor-rgb2-dn");
    let gains = [1.0f32, 0.96, 1.06];
    let rgb2: Vec<Vec<f32>> = rgb2
        .into_iter()
        .enumerate()
        .map(|(b, band)| {
            let blurred = shifted(&box_mean(&band, s, 3), s, dr, dc);
            blurred
                .par_iter()
                .enumerate()
                .map(|(i, &x)| {
                    // gamma 2 encoding
                    let dn = 255.0 * (x * gains[b] / 0.45).max(0.0).sqrt();
                    let e = 1.5 * nz * gauss(k_dn, (i * 3 + b) as u64);
                    (dn + e).round().clamp(0.0, 255.0)
                })
                .collect()
        })
        .collect();

    let ndvi: Vec<f32> = ms[3].par_iter().zip(ms[0].par_iter()).map(|(&n, &r)| (n - r) / (n + r).max(1e-4)).collect();
    let k_lidar = noise::key(seed, "lidar");
    let elevation: Vec<f32> =
        l.dtm.par_iter().enumerate().map(|(i, &z)| z + 0.12 * nz * gauss(k_lidar, i as u64)).collect();
    let slope = slope_deg(&elevation, s, p.cell_size_m);
    let rough = roughness(&dsm, s);
    let mean31 = Sat::new(&elevation, s).mean(31);
    let tpi: Vec<f32> = elevation.par_iter().zip(mean31.par_iter()).map(|(a, b)| a - b).collect();

    let by_name = |name: &str| -> &Vec<f32> {
        match name {
            "ms_red" => &ms[0],
            "ms_green" => &ms[1],
            "ms_nir" => &ms[3],
            "rgb2_green" => &rgb2[1],
            _ => &ndvi,
        }
    };
    // One summed-area table per band serves every window.
    let mut sats: Vec<(&str, Sat)> = Vec::new();
    for b in TEXTURE_BANDS.iter().chain(SMOOTH_BANDS.iter()) {
        if !sats.iter().any(|(n, _)| n == b) {
            sats.push((b, Sat::new(by_name(b), s)));
        }
    }
    let sat_of = |name: &str| &sats.iter().find(|(n, _)| *n == name).expect("a table was built for every band").1;
    let mut textures = Vec::new();
    for b in TEXTURE_BANDS {
        let sq = Sat::squares(by_name(b), s);
        for w in TEXTURE_WINDOWS {
            textures.push(window_std(sat_of(b), &sq, w));
        }
    }
    let mut smooth = Vec::new();
    for b in SMOOTH_BANDS {
        for w in SMOOTH_WINDOWS {
            smooth.push(sat_of(b).mean(w));
        }
    }
    drop(sats);
    let true_slope = slope_from(&grad.0, &grad.1);

    let mut bands: Vec<Vec<f32>> = Vec::with_capacity(30);
    bands.extend(ms);
    bands.extend(rgb2);
    bands.push(ndvi);
    bands.push(elevation);
    bands.push(slope);
    bands.push(rough);
    bands.push(tpi);
    bands.extend(textures);
    bands.extend(smooth);
    (bands, true_slope)
}
