//! The unbanded DTW kernel: an 8-row strip swept as a wavefront.
//!
//! The textbook recurrence `D[i][j] = c(i, j) + min(D[i-1][j-1], D[i-1][j], D[i][j-1])`
//! is a chain of dependent `min` + `add` along every row, so a row-by-row
//! sweep runs at the latency of that chain (~8 cycles per cell), not at the
//! machine's throughput. Here [`LANES`] consecutive rows form a *strip* that
//! is swept column by column with a one-column stagger: at step `t`, lane `l`
//! holds row `i0 + LANES - 1 - l` at column `t - LANES + 1 + l`. The cells of
//! one step are then independent — each lane's "up" and "diagonal" inputs are
//! its neighbour lane's values from the previous two steps — so one step is a
//! handful of 8-wide vector operations held in registers:
//!
//! * `up   = [v₁[1], …, v₁[7], top[t + 1]]`  (v₁ = the previous step's vector),
//! * `diag = up of the previous step`,
//! * `left = v₁`,
//! * `v = c + min(min(diag, up), left)`,
//!
//! where `top` is the last row of the strip above (row `i0 - 1`), kept in a
//! rolling buffer, and `c` the local costs of the eight cells. Lanes are
//! ordered bottom row first so the eight `b` samples a step needs are
//! *contiguous* in a structure-of-arrays copy of `b` (one padded array per
//! dimension): the cost is eight-wide loads, subtractions and products with
//! no gathers. Cells before the first or past the last column are fed `+∞`
//! or are never read, so no lane needs a branch.
//!
//! Local costs are summed dimension by dimension as `s += (a - b)²` from
//! `0.0`, without fused multiply-add, exactly as the textbook loop does: the
//! result is bit-identical to a direct implementation and identical on every
//! CPU, whichever instruction set the dispatcher picks.
//!
//! For the alignment path, every step also stores two bytes of direction
//! bits (bit `l` of the first: "up beat diagonal" in lane `l`; of the second:
//! "left beat both"), a quarter of a byte per cell, instead of the
//! `(n + 1) × (m + 1)` matrix of costs.

use super::INF;

/// Rows per strip (one 512-bit vector of `f64`).
pub(crate) const LANES: usize = 8;

/// Wavefront steps per block: each block reads fixed-size windows, so the
/// inner steps need no bounds checks.
const BLOCK: usize = 8;

/// Window of one dimension of `b` read by one block.
const WIN: usize = BLOCK + LANES - 1;

type Lanes = [f64; LANES];

/// Steps of one strip, rounded up to whole blocks (`m + LANES − 1` are needed).
pub(crate) fn padded_steps(m: usize) -> usize {
    (m + LANES - 1).next_multiple_of(BLOCK)
}

/// Length of one padded dimension of the structure-of-arrays copy of `b`.
pub(crate) fn soa_stride(m: usize) -> usize {
    padded_steps(m) + LANES - 1
}

/// Length of one rolling row buffer.
pub(crate) fn row_len(m: usize) -> usize {
    padded_steps(m) + LANES - 1
}

/// Bytes of direction codes for an `n × m` alignment (one per cell and step).
pub(crate) fn dir_bytes(n: usize, m: usize) -> usize {
    n.div_ceil(LANES) * padded_steps(m) * LANES
}

/// Writes `b` (`m × dims`, row-major) as one zero-padded array per dimension:
/// `bt[dim * stride + LANES - 1 + j] = b[j][dim]`.
pub(crate) fn fill_soa(b: &[f64], m: usize, dims: usize, bt: &mut Vec<f64>) {
    let stride = soa_stride(m);
    bt.clear();
    bt.resize(dims * stride, 0.0);
    for (j, row) in b.chunks_exact(dims).enumerate().take(m) {
        for (dim, &x) in row.iter().enumerate() {
            bt[dim * stride + LANES - 1 + j] = x;
        }
    }
}

/// Buffers of one kernel call (all sized by the caller).
pub(crate) struct Full<'a> {
    /// Rows of the strip side, `n × dims` row-major.
    pub a: &'a [f64],
    /// Number of rows (`n ≥ 1`).
    pub n: usize,
    /// Dimensions (`≥ 1`).
    pub dims: usize,
    /// The column side as written by [`fill_soa`].
    pub bt: &'a [f64],
    /// Number of columns (`m ≥ 1`).
    pub m: usize,
    /// Two rolling rows of [`row_len`] values each.
    pub rows: &'a mut [f64],
    /// `dims` lane vectors of the current strip's rows.
    pub lanes: &'a mut [Lanes],
    /// [`dir_bytes`] bytes when `PATH`, else empty.
    pub dirs: &'a mut [u8],
}

/// The recurrence state carried from step to step.
struct Wave {
    /// The previous step's values.
    v1: Lanes,
    /// The previous step's "up" vector = this step's diagonal.
    diag: Lanes,
}

/// One wavefront step with local costs `c` and the top row's value `top`;
/// returns the new values and (for the path) each lane's direction code:
/// bit 0 = "up beat the diagonal", bit 1 = "left beat both".
#[inline(always)]
fn step(w: &mut Wave, c: &Lanes, top: f64) -> (Lanes, [u8; LANES]) {
    let mut up: Lanes = [0.0; LANES];
    up[..LANES - 1].copy_from_slice(&w.v1[1..]);
    up[LANES - 1] = top;
    let mut v: Lanes = [0.0; LANES];
    // Codes are built as 64-bit lanes (one vector like the values) and
    // narrowed at the end: the vectoriser handles that shape well, whereas
    // byte lanes made it fall back to scalar bit twiddling.
    let mut wide = [0u64; LANES];
    for l in 0..LANES {
        let from_up = up[l] < w.diag[l];
        let m1 = if from_up { up[l] } else { w.diag[l] };
        let from_left = w.v1[l] < m1;
        let mn = if from_left { w.v1[l] } else { m1 };
        v[l] = c[l] + mn;
        wide[l] = u64::from(from_up) | (u64::from(from_left) << 1);
    }
    w.diag = up;
    w.v1 = v;
    (v, wide.map(|x| x as u8))
}

/// Local costs of the eight cells of step `k` of a block, from the block's
/// per-dimension windows of `b`.
#[inline(always)]
fn cost<const D: usize>(lanes: &[Lanes; D], win: &[&[f64; WIN]; D], k: usize) -> Lanes {
    let mut c: Lanes = [0.0; LANES];
    for (al, w) in lanes.iter().zip(win) {
        let bs = &w[k..k + LANES];
        for l in 0..LANES {
            let x = al[l] - bs[l];
            c[l] += x * x;
        }
    }
    c
}

/// Same for a run-time dimension (> 8): slices checked per step.
#[inline(always)]
fn cost_dyn(lanes: &[Lanes], bt: &[f64], stride: usize, t: usize) -> Lanes {
    let mut c: Lanes = [0.0; LANES];
    for (dim, al) in lanes.iter().enumerate() {
        let bs = &bt[dim * stride + t..dim * stride + t + LANES];
        for l in 0..LANES {
            let x = al[l] - bs[l];
            c[l] += x * x;
        }
    }
    c
}

/// What one strip reads and writes.
struct Strip<'s> {
    lanes: &'s [Lanes],
    bt: &'s [f64],
    stride: usize,
    psteps: usize,
    /// Output row of the strip above (see [`body`]).
    top: &'s [f64],
    /// This strip's output row.
    next: &'s mut [f64],
    /// This strip's direction codes (empty unless `PATH`).
    dirs: &'s mut [u8],
}

/// Sweeps one strip. With `LAST`, returns the value of lane `last_lane` at
/// step `capture` (the corner cell) instead of finishing the strip.
#[inline(always)]
fn strip<const D: usize, const PATH: bool, const LAST: bool>(st: Strip<'_>, last_lane: usize, capture: usize) -> f64 {
    let Strip { lanes, bt, stride, psteps, top, next, dirs } = st;
    let mut w = Wave { v1: [INF; LANES], diag: [INF; LANES] };
    w.diag[LANES - 1] = top[LANES - 2];
    for t0 in (0..psteps).step_by(BLOCK) {
        let tops: &[f64; BLOCK] = top[t0 + LANES - 1..][..BLOCK].try_into().expect("row_len covers the last block");
        let out: &mut [f64; BLOCK] = (&mut next[t0..t0 + BLOCK]).try_into().expect("row_len covers the last block");
        let codes: &mut [u8] = if PATH { &mut dirs[t0 * LANES..(t0 + BLOCK) * LANES] } else { &mut [] };
        let mut seen = [[0.0; LANES]; BLOCK];
        if D == 0 {
            for k in 0..BLOCK {
                let c = cost_dyn(lanes, bt, stride, t0 + k);
                let (v, code) = step(&mut w, &c, tops[k]);
                out[k] = v[0];
                if LAST {
                    seen[k] = v;
                }
                if PATH {
                    codes[k * LANES..(k + 1) * LANES].copy_from_slice(&code);
                }
            }
        } else {
            let lanes: &[Lanes; D] = lanes.try_into().expect("lanes has D entries");
            let win: [&[f64; WIN]; D] = std::array::from_fn(|dim| {
                bt[dim * stride + t0..][..WIN].try_into().expect("soa_stride covers the last block")
            });
            let codes: &mut [u8; BLOCK * LANES] =
                if PATH { codes.try_into().expect("a block of codes") } else { &mut [0; BLOCK * LANES] };
            for k in 0..BLOCK {
                let c = cost::<D>(lanes, &win, k);
                let (v, code) = step(&mut w, &c, tops[k]);
                out[k] = v[0];
                if LAST {
                    seen[k] = v;
                }
                if PATH {
                    codes[k * LANES..(k + 1) * LANES].copy_from_slice(&code);
                }
            }
        }
        if LAST && (t0..t0 + BLOCK).contains(&capture) {
            return seen[capture - t0][last_lane];
        }
    }
    // Not reached for LAST: the capture step is inside the padded steps.
    INF
}

/// Accumulated cost `D[n-1][m-1]`; with `PATH`, also the direction codes.
///
/// `D` is the dimension when it is a compile-time constant (1..=8) or 0 for
/// "read it from `dims`".
#[inline(always)]
fn body<const D: usize, const PATH: bool>(f: Full<'_>) -> f64 {
    let Full { a, n, dims, bt, m, rows, lanes, dirs } = f;
    let d = if D == 0 { dims } else { D };
    let stride = soa_stride(m);
    let psteps = padded_steps(m);
    let width = row_len(m);
    let (mut top, mut next) = rows.split_at_mut(width);
    // Each strip writes its bottom row as O[t] = D[i][t - LANES + 1] (lane 0
    // at step t). Row −1 in that form: O[LANES - 2] = D[-1][-1] = 0, the rest
    // +∞; later strips find +∞ there (column −1) by construction.
    top.fill(INF);
    next.fill(INF);
    top[LANES - 2] = 0.0;
    let lanes = &mut lanes[..d];
    let nstrips = n.div_ceil(LANES);
    for s in 0..nstrips {
        let i0 = s * LANES;
        for (dim, lane) in lanes.iter_mut().enumerate() {
            for (l, x) in lane.iter_mut().enumerate() {
                // Rows past the end repeat the last row: their values are
                // computed but never read.
                let i = (i0 + LANES - 1 - l).min(n - 1);
                *x = a[i * d + dim];
            }
        }
        let strip_dirs: &mut [u8] =
            if PATH { &mut dirs[s * psteps * LANES..(s + 1) * psteps * LANES] } else { &mut [] };
        let st = Strip { lanes, bt, stride, psteps, top, next, dirs: strip_dirs };
        if s + 1 == nstrips {
            // Lane of row n − 1, and the step at which it reaches column m − 1.
            let last_lane = LANES - 1 - (n - 1 - i0);
            return strip::<D, PATH, true>(st, last_lane, m - 1 + (LANES - 1 - last_lane));
        }
        strip::<D, PATH, false>(st, 0, 0);
        std::mem::swap(&mut top, &mut next);
    }
    INF // n ≥ 1: the last strip returns
}

macro_rules! isa_variants {
    ($($name:ident => $feat:literal),* $(,)?) => {
        $(
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = $feat)]
            fn $name<const D: usize, const PATH: bool>(f: Full<'_>) -> f64 {
                body::<D, PATH>(f)
            }
        )*
    };
}

isa_variants!(body_avx512 => "avx512f", body_avx2 => "avx2");

/// Which instruction set the kernel runs with (for benchmarks and tests).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// Whatever the compilation target allows (SSE2 on plain x86-64).
    Baseline,
    /// 256-bit vectors.
    Avx2,
    /// 512-bit vectors.
    Avx512,
}

impl Isa {
    /// The widest instruction set this CPU supports.
    pub fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return Isa::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return Isa::Avx2;
            }
        }
        Isa::Baseline
    }

    /// True if this CPU can run `self`.
    pub fn supported(self) -> bool {
        match self {
            Isa::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }
}

#[cfg_attr(
    target_arch = "x86_64",
    expect(
        unsafe_code,
        reason = "calling a #[target_feature] kernel needs `unsafe`; the feature is checked at run time just before"
    )
)]
fn run_dims<const D: usize, const PATH: bool>(isa: Isa, f: Full<'_>) -> f64 {
    match isa {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 if std::arch::is_x86_feature_detected!("avx512f") => {
            // SAFETY: the CPU supports AVX-512F (checked on the line above),
            // the only requirement of a `#[target_feature(enable = "avx512f")]` fn.
            unsafe { body_avx512::<D, PATH>(f) }
        }
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 | Isa::Avx512 if std::arch::is_x86_feature_detected!("avx2") => {
            // SAFETY: the CPU supports AVX2 (checked on the line above).
            unsafe { body_avx2::<D, PATH>(f) }
        }
        _ => body::<D, PATH>(f),
    }
}

/// Runs the kernel with `isa` (falls back to a narrower one the CPU has).
pub(crate) fn run<const PATH: bool>(isa: Isa, f: Full<'_>) -> f64 {
    match f.dims {
        1 => run_dims::<1, PATH>(isa, f),
        2 => run_dims::<2, PATH>(isa, f),
        3 => run_dims::<3, PATH>(isa, f),
        4 => run_dims::<4, PATH>(isa, f),
        5 => run_dims::<5, PATH>(isa, f),
        6 => run_dims::<6, PATH>(isa, f),
        7 => run_dims::<7, PATH>(isa, f),
        8 => run_dims::<8, PATH>(isa, f),
        _ => run_dims::<0, PATH>(isa, f),
    }
}

/// Walks the direction codes of [`run`] back from `(n-1, m-1)` to `(0, 0)`
/// and appends the path to `path` in forward order (`swap` exchanges the pair).
pub(crate) fn backtrack(dirs: &[u8], n: usize, m: usize, swap: bool, path: &mut Vec<(usize, usize)>) {
    let psteps = padded_steps(m);
    let start = path.len();
    let (mut i, mut j) = (n - 1, m - 1);
    loop {
        path.push(if swap { (j, i) } else { (i, j) });
        if i == 0 && j == 0 {
            break;
        }
        let (s, k) = (i / LANES, i % LANES);
        let code = dirs[(s * psteps + j + k) * LANES + LANES - 1 - k];
        // On the first row or column only one move exists; the guards also
        // keep an all-infinite matrix (overflowing costs) from leaving it.
        if i == 0 || (j > 0 && code & 2 != 0) {
            j -= 1;
        } else if j == 0 || code & 1 != 0 {
            i -= 1;
        } else {
            i -= 1;
            j -= 1;
        }
    }
    path[start..].reverse();
}
