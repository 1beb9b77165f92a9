//! The unbanded DTW kernel: strips of `L` rows swept as a wavefront.
//!
//! The textbook recurrence `D[i][j] = c(i, j) + min(D[i-1][j-1], D[i-1][j], D[i][j-1])`
//! is a chain of dependent `min` + `add` along every row, so a row-by-row
//! sweep runs at the latency of that chain (~8 cycles per cell), not at the
//! machine's throughput. Here `L` consecutive rows form a *strip* that is
//! swept column by column with a one-column stagger: at step `t`, lane `l`
//! holds row `i0 + L − 1 − l` at column `t − L + 1 + l`. The cells of one
//! step are then independent — each lane's "up" and "diagonal" inputs are its
//! neighbour lane's values from the previous two steps — so one step is a
//! handful of `L`-wide vector operations held in registers:
//!
//! * `up   = [v₁[1], …, v₁[L−1], top]`  (v₁ = the previous step's vector,
//!   `top` = the strip above's last row at this step's column),
//! * `diag = up of the previous step`,
//! * `left = v₁`,
//! * `v = c + min(min(diag, up), left)`, `c` = the `L` local costs.
//!
//! Lanes are ordered bottom row first so that the `L` samples of `b` a step
//! needs are *contiguous* in a structure-of-arrays copy of `b` (one padded
//! array per dimension): the local costs are `L`-wide loads, subtractions
//! and products, no gathers. Cells before the first column hold `+∞` by
//! construction and cells past the last are never read, so no lane needs a
//! branch. Steps run in blocks of [`BLOCK`] that read fixed-size windows, so
//! the inner steps carry no bounds checks.
//!
//! The cost-only kernel uses `L = 8` (one 512-bit vector); the path kernel
//! `L = 16`: its extra compare-and-store work per step hides the latency of
//! two independent vector chains better (measured in `docs/perf/dtw.md`).
//!
//! Local costs are summed dimension by dimension as `s += (a − b)²` from
//! `0.0`, without fused multiply-add, exactly as the textbook loop does: the
//! result is bit-identical to a direct implementation and identical on every
//! CPU, whichever instruction set the dispatcher picks.
//!
//! For the alignment path every cell gets one direction byte (bit 0: "up beat
//! the diagonal", bit 1: "left beat both"), an eighth of the `(n + 1) × (m + 1)`
//! matrix of costs a textbook backtrack keeps.

use super::INF;

/// Lanes of the cost-only kernel.
pub(crate) const COST_LANES: usize = 8;
/// Lanes of the path kernel.
pub(crate) const PATH_LANES: usize = 16;
/// The most lanes any kernel uses (buffer sizes).
pub(crate) const MAX_LANES: usize = 16;

/// Wavefront steps per block.
const BLOCK: usize = 8;

/// Window of one dimension of `b` read by one block (enough for any `L ≤ MAX_LANES`).
const WIN: usize = BLOCK + MAX_LANES - 1;

/// Steps of one strip, rounded up to whole blocks (`m + L − 1` are needed).
pub(crate) fn padded_steps<const L: usize>(m: usize) -> usize {
    (m + L - 1).next_multiple_of(BLOCK)
}

/// Length of one padded dimension of the structure-of-arrays copy of `b`:
/// `L − 1` leading zeros, `b`, then zeros up to the last block's window.
pub(crate) fn soa_stride<const L: usize>(m: usize) -> usize {
    padded_steps::<L>(m) - BLOCK + WIN
}

/// Length of one rolling row buffer.
pub(crate) fn row_len<const L: usize>(m: usize) -> usize {
    padded_steps::<L>(m) + L - 1
}

/// Bytes of direction codes for an `n × m` alignment with `L` lanes.
pub(crate) fn dir_bytes<const L: usize>(n: usize, m: usize) -> usize {
    n.div_ceil(L) * padded_steps::<L>(m) * L
}

/// Writes `b` (`m × dims`, row-major) as one zero-padded array per dimension:
/// `bt[dim * stride + L − 1 + j] = b[j][dim]`.
pub(crate) fn fill_soa<const L: usize>(b: &[f64], m: usize, dims: usize, bt: &mut Vec<f64>) {
    let stride = soa_stride::<L>(m);
    bt.clear();
    bt.resize(dims * stride, 0.0);
    for (j, row) in b.chunks_exact(dims).enumerate().take(m) {
        for (dim, &x) in row.iter().enumerate() {
            bt[dim * stride + L - 1 + j] = x;
        }
    }
}

/// Buffers of one kernel call (all sized by the caller for the kernel's `L`).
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
    /// `dims × L` values: the current strip's rows, one lane vector per
    /// dimension (`lanes[dim * L + l]`).
    pub lanes: &'a mut [f64],
    /// [`dir_bytes`] bytes when `PATH`, else empty.
    pub dirs: &'a mut [u8],
}

/// The recurrence state carried from step to step.
struct Wave<const L: usize> {
    /// The previous step's values.
    v1: [f64; L],
    /// The previous step's "up" vector = this step's diagonal.
    diag: [f64; L],
}

/// One wavefront step with local costs `c` and the top row's value `top`;
/// returns the new values and each lane's direction code.
#[inline(always)]
fn step<const L: usize>(w: &mut Wave<L>, c: &[f64; L], top: f64) -> ([f64; L], [u8; L]) {
    let mut up = [0.0; L];
    up[..L - 1].copy_from_slice(&w.v1[1..]);
    up[L - 1] = top;
    let mut v = [0.0; L];
    // Codes are built in 64-bit lanes (the shape of the values) and narrowed
    // at the end: the vectoriser handles that well, whereas byte lanes made
    // it fall back to scalar bit twiddling.
    let mut wide = [0u64; L];
    for l in 0..L {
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

/// Local costs of the `L` cells of step `k` of a block, from the block's
/// per-dimension windows of `b`.
#[inline(always)]
fn cost<const D: usize, const L: usize>(lanes: &[[f64; L]; D], win: &[&[f64; WIN]; D], k: usize) -> [f64; L] {
    let mut c = [0.0; L];
    for (al, w) in lanes.iter().zip(win) {
        let bs = &w[k..k + L];
        for l in 0..L {
            let x = al[l] - bs[l];
            c[l] += x * x;
        }
    }
    c
}

/// Same for a run-time dimension (> 8): slices checked per step.
#[inline(always)]
fn cost_dyn<const L: usize>(lanes: &[f64], bt: &[f64], stride: usize, t: usize) -> [f64; L] {
    let mut c = [0.0; L];
    for (dim, al) in lanes.chunks_exact(L).enumerate() {
        let bs = &bt[dim * stride + t..dim * stride + t + L];
        for l in 0..L {
            let x = al[l] - bs[l];
            c[l] += x * x;
        }
    }
    c
}

/// What one strip reads and writes.
struct Strip<'s> {
    /// `dims × L` lane values of the strip's rows.
    lanes: &'s [f64],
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
fn strip<const D: usize, const L: usize, const PATH: bool, const LAST: bool>(
    st: Strip<'_>,
    last_lane: usize,
    capture: usize,
) -> f64 {
    let Strip { lanes, bt, stride, psteps, top, next, dirs } = st;
    // The strip's rows as fixed arrays (registers) for a compile-time dimension.
    let lane_arrays: [[f64; L]; D] =
        std::array::from_fn(|dim| lanes[dim * L..(dim + 1) * L].try_into().expect("lanes holds dims × L values"));
    let mut w = Wave { v1: [INF; L], diag: [INF; L] };
    w.diag[L - 1] = top[L - 2];
    for t0 in (0..psteps).step_by(BLOCK) {
        let tops: &[f64; BLOCK] = top[t0 + L - 1..][..BLOCK].try_into().expect("row_len covers the last block");
        let out: &mut [f64; BLOCK] = (&mut next[t0..t0 + BLOCK]).try_into().expect("row_len covers the last block");
        let mut codes = [[0u8; L]; BLOCK];
        let mut seen = [[0.0; L]; BLOCK];
        if D == 0 {
            for k in 0..BLOCK {
                let c = cost_dyn::<L>(lanes, bt, stride, t0 + k);
                let (v, code) = step(&mut w, &c, tops[k]);
                out[k] = v[0];
                if LAST {
                    seen[k] = v;
                }
                if PATH {
                    codes[k] = code;
                }
            }
        } else {
            let win: [&[f64; WIN]; D] = std::array::from_fn(|dim| {
                bt[dim * stride + t0..][..WIN].try_into().expect("soa_stride covers the last block")
            });
            for k in 0..BLOCK {
                let c = cost::<D, L>(&lane_arrays, &win, k);
                let (v, code) = step(&mut w, &c, tops[k]);
                out[k] = v[0];
                if LAST {
                    seen[k] = v;
                }
                if PATH {
                    codes[k] = code;
                }
            }
        }
        if PATH {
            dirs[t0 * L..(t0 + BLOCK) * L].copy_from_slice(codes.as_flattened());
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
fn body<const D: usize, const L: usize, const PATH: bool>(f: Full<'_>) -> f64 {
    let Full { a, n, dims, bt, m, rows, lanes, dirs } = f;
    let d = if D == 0 { dims } else { D };
    let stride = soa_stride::<L>(m);
    let psteps = padded_steps::<L>(m);
    let width = row_len::<L>(m);
    let (top, next) = rows.split_at_mut(width);
    let (mut top, mut next) = (top, &mut next[..width]);
    // Each strip writes its bottom row as O[t] = D[i][t − L + 1] (lane 0 at
    // step t). Row −1 in that form: O[L − 2] = D[−1][−1] = 0, the rest +∞;
    // later strips find +∞ there (column −1) by construction.
    top.fill(INF);
    next.fill(INF);
    top[L - 2] = 0.0;
    let lanes = &mut lanes[..d * L];
    let nstrips = n.div_ceil(L);
    for s in 0..nstrips {
        let i0 = s * L;
        for (dim, lane) in lanes.chunks_exact_mut(L).enumerate() {
            for (l, x) in lane.iter_mut().enumerate() {
                // Rows past the end repeat the last row: their values are
                // computed but never read.
                let i = (i0 + L - 1 - l).min(n - 1);
                *x = a[i * d + dim];
            }
        }
        let strip_dirs: &mut [u8] = if PATH { &mut dirs[s * psteps * L..(s + 1) * psteps * L] } else { &mut [] };
        let st = Strip { lanes: &*lanes, bt, stride, psteps, top, next, dirs: strip_dirs };
        if s + 1 == nstrips {
            // Lane of row n − 1, and the step at which it reaches column m − 1.
            let last_lane = L - 1 - (n - 1 - i0);
            return strip::<D, L, PATH, true>(st, last_lane, m - 1 + (L - 1 - last_lane));
        }
        strip::<D, L, PATH, false>(st, 0, 0);
        std::mem::swap(&mut top, &mut next);
    }
    INF // n ≥ 1: the last strip returns
}

macro_rules! isa_variant {
    ($(#[$cfg:meta])* $name:ident => $feat:literal) => {
        /// The kernel compiled for the instruction set `
        #[doc = $feat]
        /// `.
        ///
        /// # Safety
        /// The CPU must support that instruction set.
        $(#[$cfg])*
        #[target_feature(enable = $feat)]
        #[expect(unsafe_code, reason = "a #[target_feature] kernel for run-time dispatch")]
        unsafe fn $name<const D: usize, const L: usize, const PATH: bool>(f: Full<'_>) -> f64 {
            body::<D, L, PATH>(f)
        }
    };
}

// `avx512f` is a stable target feature from Rust 1.89 (the workspace's rust-version).
isa_variant!(#[cfg(target_arch = "x86_64")] body_avx512 => "avx512f");
isa_variant!(#[cfg(target_arch = "x86_64")] body_avx2 => "avx2");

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
    /// The widest instruction set this CPU supports (and this build has a
    /// kernel for).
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

    /// True if this CPU can run `self` (and this build has a kernel for it).
    pub fn supported(self) -> bool {
        match self {
            Isa::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[allow(unreachable_patterns, reason = "reachable only on builds without some kernels")]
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
fn run_dims<const D: usize, const L: usize, const PATH: bool>(isa: Isa, f: Full<'_>) -> f64 {
    match isa {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 if std::arch::is_x86_feature_detected!("avx512f") => {
            // SAFETY: the CPU supports AVX-512F (checked on the line above),
            // the only requirement of a `#[target_feature(enable = "avx512f")]` fn.
            unsafe { body_avx512::<D, L, PATH>(f) }
        }
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 | Isa::Avx512 if std::arch::is_x86_feature_detected!("avx2") => {
            // SAFETY: the CPU supports AVX2 (checked on the line above).
            unsafe { body_avx2::<D, L, PATH>(f) }
        }
        _ => body::<D, L, PATH>(f),
    }
}

/// Runs the kernel with `L` lanes on `isa` (or the widest narrower one the CPU has).
pub(crate) fn run<const L: usize, const PATH: bool>(isa: Isa, f: Full<'_>) -> f64 {
    match f.dims {
        1 => run_dims::<1, L, PATH>(isa, f),
        2 => run_dims::<2, L, PATH>(isa, f),
        3 => run_dims::<3, L, PATH>(isa, f),
        4 => run_dims::<4, L, PATH>(isa, f),
        5 => run_dims::<5, L, PATH>(isa, f),
        6 => run_dims::<6, L, PATH>(isa, f),
        7 => run_dims::<7, L, PATH>(isa, f),
        8 => run_dims::<8, L, PATH>(isa, f),
        _ => run_dims::<0, L, PATH>(isa, f),
    }
}

/// Walks the direction codes of [`run`] back from `(n-1, m-1)` to `(0, 0)`
/// and appends the path to `path` in forward order (`swap` exchanges the pair).
pub(crate) fn backtrack<const L: usize>(dirs: &[u8], n: usize, m: usize, swap: bool, path: &mut Vec<(usize, usize)>) {
    let psteps = padded_steps::<L>(m);
    let start = path.len();
    let (mut i, mut j) = (n - 1, m - 1);
    loop {
        path.push(if swap { (j, i) } else { (i, j) });
        if i == 0 && j == 0 {
            break;
        }
        let (s, k) = (i / L, i % L);
        let code = dirs[(s * psteps + j + k) * L + L - 1 - k];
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
