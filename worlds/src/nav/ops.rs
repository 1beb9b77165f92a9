//! Raster operations shared by the worlds: transposes, box filters,
//! windowed standard deviation, Euclidean distance transforms and DEM
//! derivatives (slope, hillshade, roughness).
//!
//! All work on row-major `f32` bands of a [`Shape`] and run row-parallel;
//! every output value is computed by the same sequence of operations whatever
//! the thread count (no cross-row reductions), so results are bit-identical.

use alfd_nav::grid::Shape;
use rayon::prelude::*;

/// A summed-area table (integral image) of one band, in `f64`: any
/// window's sum in four lookups, so one table serves every window size.
pub struct Sat {
    shape: Shape,
    /// `(rows + 1) × (cols + 1)`; entry `(r, c)` is the sum of all cells
    /// above and left of `(r, c)` (exclusive).
    sum: Vec<f64>,
}

impl Sat {
    /// The table of `src` (row-major, `shape.len()` values).
    pub fn new(src: &[f32], shape: Shape) -> Self {
        Self::of(src, shape, f64::from)
    }

    /// The table of `src²`.
    pub fn squares(src: &[f32], shape: Shape) -> Self {
        Self::of(src, shape, |v| f64::from(v) * f64::from(v))
    }

    fn of(src: &[f32], shape: Shape, f: impl Fn(f32) -> f64 + Sync) -> Self {
        let (rows, cols) = (shape.rows, shape.cols);
        let w = cols + 1;
        let mut sum = vec![0.0f64; (rows + 1) * w];
        // Row prefix sums in parallel, then a sequential (vectorised)
        // accumulation down the rows: a fixed order of additions.
        sum[w..].par_chunks_mut(w).zip(src.par_chunks(cols)).for_each(|(dst, row)| {
            let mut acc = 0.0f64;
            for (d, &v) in dst[1..].iter_mut().zip(row) {
                acc += f(v);
                *d = acc;
            }
        });
        for r in 1..=rows {
            let (above, here) = sum.split_at_mut(r * w);
            let above = &above[(r - 1) * w..];
            for (h, a) in here[..w].iter_mut().zip(above) {
                *h += a;
            }
        }
        Self { shape, sum }
    }

    /// Mean over the `w × w` window (w rounded up to odd) around each cell,
    /// clipped at the edges and averaged over the cells inside.
    pub fn mean(&self, w: usize) -> Vec<f32> {
        let (rows, cols) = (self.shape.rows, self.shape.cols);
        let h = w / 2;
        let sw = cols + 1;
        let mut out = vec![0.0f32; rows * cols];
        out.par_chunks_mut(cols.max(1)).enumerate().for_each(|(r, o)| {
            let r0 = r.saturating_sub(h);
            let r1 = (r + h + 1).min(rows);
            let (top, bot) = (&self.sum[r0 * sw..(r0 + 1) * sw], &self.sum[r1 * sw..(r1 + 1) * sw]);
            let nr = (r1 - r0) as f64;
            let edge = |c: usize| {
                let c0 = c.saturating_sub(h);
                let c1 = (c + h + 1).min(cols);
                let s = bot[c1] - bot[c0] - top[c1] + top[c0];
                (s / (nr * (c1 - c0) as f64)) as f32
            };
            if cols > 2 * h {
                // interior: full-width windows, one reciprocal, no branches
                let inv = 1.0 / (nr * (2 * h + 1) as f64);
                let n_in = cols - 2 * h;
                let (bl, br) = (&bot[..n_in], &bot[2 * h + 1..2 * h + 1 + n_in]);
                let (tl, tr) = (&top[..n_in], &top[2 * h + 1..2 * h + 1 + n_in]);
                for ((((dst, &a), &b), &c), &d) in o[h..h + n_in].iter_mut().zip(br).zip(bl).zip(tr).zip(tl) {
                    *dst = ((a - b - c + d) * inv) as f32;
                }
                for c in (0..h).chain(h + n_in..cols) {
                    o[c] = edge(c);
                }
            } else {
                for (c, dst) in o.iter_mut().enumerate() {
                    *dst = edge(c);
                }
            }
        });
        out
    }
}

/// Mean of `src` over a `w × w` window around each cell (clipped at the edges).
pub fn box_mean(src: &[f32], shape: Shape, w: usize) -> Vec<f32> {
    if w <= 1 {
        return src.to_vec();
    }
    Sat::new(src, shape).mean(w)
}

/// Standard deviation over `w × w` windows from the tables of a band and of its squares.
pub fn window_std(sum: &Sat, squares: &Sat, w: usize) -> Vec<f32> {
    let m = sum.mean(w);
    let m2 = squares.mean(w);
    m.par_iter().zip(m2.par_iter()).map(|(&a, &b)| (b - a * a).max(0.0).sqrt()).collect()
}

/// Standard deviation of `src` over a `w × w` window around each cell.
pub fn box_std(src: &[f32], shape: Shape, w: usize) -> Vec<f32> {
    window_std(&Sat::new(src, shape), &Sat::squares(src, shape), w)
}

const FAR: f64 = 1e20;

/// Squared Euclidean distance transform of one line (Felzenszwalb &
/// Huttenlocher 2012): `d[q] = min_p (q - p)² + f[p]`.
fn edt_line(f: &[f64], d: &mut [f64], v: &mut Vec<usize>, z: &mut Vec<f64>) {
    let n = f.len();
    if n == 0 {
        return;
    }
    v.clear();
    v.resize(n, 0);
    z.clear();
    z.resize(n + 1, f64::INFINITY);
    z[0] = f64::NEG_INFINITY;
    let sq = |q: usize| (q * q) as f64;
    let cross = |q: usize, p: usize| ((f[q] + sq(q)) - (f[p] + sq(p))) / (2.0 * (q - p) as f64);
    let mut k = 0usize;
    for q in 1..n {
        let mut s = cross(q, v[k]);
        // z[0] = -inf, and s is finite (all f are finite), so k stays >= 0
        while s <= z[k] {
            k -= 1;
            s = cross(q, v[k]);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    let mut k = 0usize;
    for (q, dq) in d.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        let dx = q as f64 - p as f64;
        *dq = dx * dx + f[p];
    }
}

/// Euclidean distance (in cells) from every cell to the nearest cell where
/// `site` is true; `f32::INFINITY` everywhere when there is no site.
///
/// Column pass: distance to the nearest site in the same column, by a
/// downward and an upward sweep over whole rows (sequential, vectorised);
/// row pass: the exact 1-D transform of the squared column distances
/// (parallel over rows).
pub fn distance_to(site: &[bool], shape: Shape) -> Vec<f32> {
    let (rows, cols) = (shape.rows, shape.cols);
    if !site.iter().any(|&s| s) {
        return vec![f32::INFINITY; shape.len()];
    }
    const NONE: u32 = u32::MAX;
    // rows since the last site above (NONE if none), then min with below
    let mut g = vec![NONE; rows * cols];
    for r in 0..rows {
        let (done, rest) = g.split_at_mut(r * cols);
        let here = &mut rest[..cols];
        let srow = &site[r * cols..(r + 1) * cols];
        if r == 0 {
            for (h, &s) in here.iter_mut().zip(srow) {
                *h = if s { 0 } else { NONE };
            }
        } else {
            let above = &done[(r - 1) * cols..];
            for ((h, &s), &a) in here.iter_mut().zip(srow).zip(above) {
                *h = if s { 0 } else { a.saturating_add(1) };
            }
        }
    }
    for r in (0..rows.saturating_sub(1)).rev() {
        let (head, tail) = g.split_at_mut((r + 1) * cols);
        let here = &mut head[r * cols..];
        for (h, &b) in here.iter_mut().zip(&tail[..cols]) {
            *h = (*h).min(b.saturating_add(1));
        }
    }
    let mut out = vec![0.0f32; rows * cols];
    out.par_chunks_mut(cols).zip(g.par_chunks(cols)).for_each_init(
        || (Vec::new(), Vec::new(), Vec::new(), Vec::new()),
        |(f, d, v, z), (o, gr)| {
            f.clear();
            f.extend(gr.iter().map(|&x| if x == NONE { FAR } else { f64::from(x) * f64::from(x) }));
            d.clear();
            d.resize(cols, 0.0);
            edt_line(f, d, v, z);
            for (dst, &x) in o.iter_mut().zip(d.iter()) {
                *dst = if x >= FAR * 0.5 { f32::INFINITY } else { x.sqrt() as f32 };
            }
        },
    );
    out
}

/// Surface gradient `(dz/dx, dz/dy)` of every cell by Horn's 3×3 method
/// (x grows with columns, y with rows), edges using clamped neighbours.
pub fn gradient(elev: &[f32], shape: Shape, cell_m: f64) -> (Vec<f32>, Vec<f32>) {
    gradient_xy(elev, shape, [cell_m, cell_m])
}

/// [`gradient`] on cells `[dy, dx]` metres (rows × columns), which need
/// not be square: `dz/dx` is divided by `8 dx`, `dz/dy` by `8 dy`.
pub fn gradient_xy(elev: &[f32], shape: Shape, [dy, dx]: [f64; 2]) -> (Vec<f32>, Vec<f32>) {
    let (rows, cols) = (shape.rows, shape.cols);
    let mut gx = vec![0.0f32; shape.len()];
    let mut gy = vec![0.0f32; shape.len()];
    let (kx, ky) = ((1.0 / (8.0 * dx)) as f32, (1.0 / (8.0 * dy)) as f32);
    gx.par_chunks_mut(cols).zip(gy.par_chunks_mut(cols)).enumerate().for_each(|(r, (ox, oy))| {
        let up = &elev[r.saturating_sub(1) * cols..][..cols];
        let mid = &elev[r * cols..][..cols];
        let dn = &elev[(r + 1).min(rows - 1) * cols..][..cols];
        for c in 0..cols {
            let (l, rr) = (c.saturating_sub(1), (c + 1).min(cols - 1));
            let dzdx = (up[rr] + 2.0 * mid[rr] + dn[rr]) - (up[l] + 2.0 * mid[l] + dn[l]);
            let dzdy = (dn[l] + 2.0 * dn[c] + dn[rr]) - (up[l] + 2.0 * up[c] + up[rr]);
            ox[c] = dzdx * kx;
            oy[c] = dzdy * ky;
        }
    });
    (gx, gy)
}

/// Slope in degrees from a [`gradient`].
pub fn slope_from(gx: &[f32], gy: &[f32]) -> Vec<f32> {
    gx.par_iter().zip(gy.par_iter()).map(|(&x, &y)| (x * x + y * y).sqrt().atan().to_degrees()).collect()
}

/// Slope in degrees of an elevation band (metres) with square cells of
/// `cell_m` metres (Horn's method; edges use clamped neighbours).
pub fn slope_deg(elev: &[f32], shape: Shape, cell_m: f64) -> Vec<f32> {
    let (gx, gy) = gradient(elev, shape, cell_m);
    slope_from(&gx, &gy)
}

/// Curvature (1/m) of a surface on cells `[dy, dx]` metres at a step of
/// `k` cells: `−(∂²z/∂x² + ∂²z/∂y²)` by central differences `k` cells
/// apart (edges clamped), so ridges and hilltops are positive, valleys and
/// hollows negative (ArcGIS's sign, without its factor 100).
pub fn curvature(z: &[f32], shape: Shape, [dy, dx]: [f64; 2], k: usize) -> Vec<f32> {
    let (rows, cols) = (shape.rows, shape.cols);
    let k = k.max(1);
    let (hx, hy) = ((k as f64 * dx).powi(2), (k as f64 * dy).powi(2));
    let mut out = vec![0.0f32; shape.len()];
    out.par_chunks_mut(cols).enumerate().for_each(|(r, o)| {
        let up = &z[r.saturating_sub(k) * cols..][..cols];
        let mid = &z[r * cols..][..cols];
        let dn = &z[(r + k).min(rows - 1) * cols..][..cols];
        for c in 0..cols {
            let (l, rr) = (c.saturating_sub(k), (c + k).min(cols - 1));
            let centre = f64::from(mid[c]);
            let zxx = (f64::from(mid[l]) + f64::from(mid[rr]) - 2.0 * centre) / hx;
            let zyy = (f64::from(up[c]) + f64::from(dn[c]) - 2.0 * centre) / hy;
            o[c] = (-(zxx + zyy)) as f32;
        }
    });
    out
}

/// Roughness at a window of `w` cells: the standard deviation over `w × w`
/// of the surface's departure from its `w × w` mean ([`roughness`] is `w = 3`).
pub fn roughness_at(surface: &[f32], shape: Shape, w: usize) -> Vec<f32> {
    let m = box_mean(surface, shape, w);
    let resid: Vec<f32> = surface.par_iter().zip(m.par_iter()).map(|(a, b)| a - b).collect();
    box_std(&resid, shape, w)
}

/// Fills every masked cell with the value of its nearest unmasked cell
/// (breadth-first over 4-neighbours from all unmasked cells at once, in a
/// fixed order), so placeholders never carry a nodata sentinel into
/// filters. Returns false when every cell is masked.
pub fn fill_masked(values: &mut [f32], mask: &[bool], shape: Shape) -> bool {
    let mut queue: std::collections::VecDeque<usize> = (0..shape.len()).filter(|&i| !mask[i]).collect();
    if queue.is_empty() {
        return false;
    }
    let mut done: Vec<bool> = mask.iter().map(|m| !m).collect();
    while let Some(i) = queue.pop_front() {
        let (r, c) = (i / shape.cols, i % shape.cols);
        let mut visit = |j: usize| {
            if !done[j] {
                done[j] = true;
                values[j] = values[i];
                queue.push_back(j);
            }
        };
        if r > 0 {
            visit(i - shape.cols);
        }
        if c > 0 {
            visit(i - 1);
        }
        if c + 1 < shape.cols {
            visit(i + 1);
        }
        if r + 1 < shape.rows {
            visit(i + shape.cols);
        }
    }
    true
}

/// Hillshade in `[0, 1]` from a [`gradient`]: cosine of the angle between
/// the surface normal and a sun at `azimuth_deg` (clockwise from north =
/// up) and `altitude_deg`.
pub fn hillshade_from(gx: &[f32], gy: &[f32], azimuth_deg: f64, altitude_deg: f64) -> Vec<f32> {
    let az = azimuth_deg.to_radians();
    let alt = altitude_deg.to_radians();
    // Sun direction in (x = east, y = south, z = up) coordinates.
    let sun = ((alt.cos() * az.sin()) as f32, (-alt.cos() * az.cos()) as f32, alt.sin() as f32);
    gx.par_iter()
        .zip(gy.par_iter())
        .map(|(&x, &y)| {
            // normal of z = f(x, y) is (-gx, -gy, 1) / norm
            let n = (x * x + y * y + 1.0).sqrt();
            ((-x * sun.0 - y * sun.1 + sun.2) / n).clamp(0.0, 1.0)
        })
        .collect()
}

/// Hillshade of an elevation band; see [`hillshade_from`].
pub fn hillshade(elev: &[f32], shape: Shape, cell_m: f64, azimuth_deg: f64, altitude_deg: f64) -> Vec<f32> {
    let (gx, gy) = gradient(elev, shape, cell_m);
    hillshade_from(&gx, &gy, azimuth_deg, altitude_deg)
}

/// Surface roughness (metres): standard deviation, over the 3×3 window
/// around each cell, of the surface's departure from its local 3×3 mean (so
/// a smooth incline is not rough; trees, roofs and rubble are).
pub fn roughness(surface: &[f32], shape: Shape) -> Vec<f32> {
    // Centre on the local mean first so large absolute elevations do not
    // cost precision in E[x²] − E[x]².
    let m = box_mean(surface, shape, 3);
    let resid: Vec<f32> = surface.par_iter().zip(m.par_iter()).map(|(a, b)| a - b).collect();
    box_std(&resid, shape, 3)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute_box(src: &[f32], s: Shape, w: usize) -> Vec<f32> {
        let h = (w / 2) as i64;
        let mut out = vec![0.0; s.len()];
        for r in 0..s.rows as i64 {
            for c in 0..s.cols as i64 {
                let (mut sum, mut n) = (0.0f64, 0.0f64);
                for rr in (r - h).max(0)..=(r + h).min(s.rows as i64 - 1) {
                    for cc in (c - h).max(0)..=(c + h).min(s.cols as i64 - 1) {
                        sum += f64::from(src[rr as usize * s.cols + cc as usize]);
                        n += 1.0;
                    }
                }
                out[r as usize * s.cols + c as usize] = (sum / n) as f32;
            }
        }
        out
    }

    fn ramp(s: Shape) -> Vec<f32> {
        (0..s.len()).map(|i| ((i * 7919) % 101) as f32 * 0.1).collect()
    }

    #[test]
    fn box_mean_matches_brute_force() {
        let s = Shape::new(23, 37);
        let x = ramp(s);
        for w in [3, 5, 11, 45] {
            let a = box_mean(&x, s, w);
            let b = brute_box(&x, s, w);
            for (p, q) in a.iter().zip(&b) {
                assert!((p - q).abs() < 1e-4, "w {w}: {p} vs {q}");
            }
        }
    }

    #[test]
    fn box_std_matches_definition() {
        let s = Shape::new(9, 8);
        let x = ramp(s);
        let sd = box_std(&x, s, 3);
        // interior cell (4, 4)
        let vals: Vec<f64> =
            (3..6).flat_map(|r| (3..6).map(move |c| (r, c))).map(|(r, c)| f64::from(x[r * 8 + c])).collect();
        let m = vals.iter().sum::<f64>() / 9.0;
        let v = vals.iter().map(|x| (x - m).powi(2)).sum::<f64>() / 9.0;
        assert!((f64::from(sd[4 * 8 + 4]) - v.sqrt()).abs() < 1e-3);
    }

    #[test]
    fn distance_transform_matches_brute_force() {
        let s = Shape::new(31, 27);
        let site: Vec<bool> = (0..s.len()).map(|i| (i * 2654435761usize) % 97 < 2).collect();
        let d = distance_to(&site, s);
        for (i, &di) in d.iter().enumerate() {
            let (r, c) = ((i / s.cols) as f64, (i % s.cols) as f64);
            let best = (0..s.len())
                .filter(|&j| site[j])
                .map(|j| ((j / s.cols) as f64 - r).hypot((j % s.cols) as f64 - c))
                .fold(f64::INFINITY, f64::min);
            assert!((f64::from(di) - best).abs() < 1e-4, "cell {i}: {di} vs {best}");
        }
        assert!(distance_to(&vec![false; s.len()], s).iter().all(|v| v.is_infinite()));
    }

    #[test]
    fn anisotropic_gradient_and_curvature_of_known_surfaces() {
        // z = 0.5 x + 0.25 y on 20 m (rows) x 10 m (columns) cells
        let s = Shape::new(7, 8);
        let (dy, dx) = (20.0, 10.0);
        let z: Vec<f32> =
            (0..s.len()).map(|i| (0.5 * (i % 8) as f64 * dx + 0.25 * (i / 8) as f64 * dy) as f32).collect();
        let (gx, gy) = gradient_xy(&z, s, [dy, dx]);
        assert!((gx[3 * 8 + 4] - 0.5).abs() < 1e-5 && (gy[3 * 8 + 4] - 0.25).abs() < 1e-5);
        assert!(curvature(&z, s, [dy, dx], 1)[3 * 8 + 4].abs() < 1e-6, "a plane has no curvature");
        // a dome z = -(x^2 + 2 y^2) / 2: -(z_xx + z_yy) = 3 everywhere inside
        let dome: Vec<f32> = (0..s.len())
            .map(|i| {
                let (x, y) = ((i % 8) as f64 * dx, (i / 8) as f64 * dy);
                (-(x * x + 2.0 * y * y) / 2.0) as f32
            })
            .collect();
        for k in [1, 2] {
            let cv = curvature(&dome, s, [dy, dx], k);
            assert!((cv[3 * 8 + 4] - 3.0).abs() < 1e-3, "k {k}: {}", cv[3 * 8 + 4]);
        }
        // an incline is not rough at any window (away from the clipped edges)
        let big = Shape::new(15, 15);
        let plane: Vec<f32> =
            (0..big.len()).map(|i| (0.5 * (i % 15) as f64 * dx + 0.25 * (i / 15) as f64 * dy) as f32).collect();
        assert!(roughness_at(&plane, big, 5)[7 * 15 + 7] < 1e-3);
        let bumpy: Vec<f32> = plane.iter().enumerate().map(|(i, v)| v + if i % 2 == 0 { 3.0 } else { 0.0 }).collect();
        assert!(roughness_at(&bumpy, big, 5)[7 * 15 + 7] > 1.0);
    }

    #[test]
    fn fill_takes_the_nearest_unmasked_value() {
        let s = Shape::new(3, 4);
        let mut v: Vec<f32> = (0..12).map(|i| i as f32).collect();
        let mut mask = vec![false; 12];
        for i in [0, 1, 5, 11] {
            mask[i] = true;
            v[i] = -32768.0;
        }
        assert!(fill_masked(&mut v, &mask, s));
        assert_eq!(v, vec![4.0, 2.0, 2.0, 3.0, 4.0, 4.0, 6.0, 7.0, 8.0, 9.0, 10.0, 7.0]);
        assert!(!fill_masked(&mut v, &[true; 12], s));
    }

    #[test]
    fn slope_of_a_plane() {
        // z rises 1 m per 2 m cell eastwards: slope atan(0.5)
        let s = Shape::new(6, 7);
        let z: Vec<f32> = (0..s.len()).map(|i| (i % 7) as f32).collect();
        let sl = slope_deg(&z, s, 2.0);
        assert!((sl[2 * 7 + 3] - 0.5f32.atan().to_degrees()).abs() < 1e-4);
        let flat = hillshade(&vec![5.0; s.len()], s, 2.0, 315.0, 45.0);
        assert!((flat[10] - 45f32.to_radians().sin()).abs() < 1e-5);
        // an incline is not rough; alternating heights are
        assert!(roughness(&z, s)[2 * 7 + 3] < 1e-5);
        let bumpy: Vec<f32> = (0..s.len()).map(|i| if (i / 7 + i % 7) % 2 == 0 { 1.0 } else { 0.0 }).collect();
        assert!(roughness(&bumpy, s)[2 * 7 + 3] > 0.3);
        assert!(roughness(&vec![3.0; s.len()], s).iter().all(|&v| v < 1e-6));
    }
}
