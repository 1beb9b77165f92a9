//! Exact bidirectional Dijkstra for single pairs.
//!
//! A forward search from the start and a backward search from the goal run
//! on the same grid (its edges are symmetric: `(h[u] + h[v]) · step` is the
//! same both ways, bit for bit). Each keeps its own label `d[v][side]` and
//! queue. Whenever a side scans an edge `u → v`, `d[u][side] + w(u, v) +
//! d[v][other]` is the cost of a start–goal path through that edge (`+inf`
//! while `v` has no label from the other side); `μ` is the smallest such
//! cost seen, with its meeting edge.
//!
//! **Stop rule.** The search stops once `lb_f + lb_b >= μ`, where `lb_s` is
//! a lower bound on every key pending on side `s` (`+inf` when its queue is
//! empty). Then `μ` is optimal: take an optimal path `P` of cost `L < μ`
//! and its last cell `x` with true forward distance `< lb_f`; `x` is settled
//! forward (every cell nearer than all pending keys is), and the next cell
//! `y` has a true backward distance `≤ L − lb_f < lb_b`, so it is settled
//! backward. Whichever of the two was scanned second saw the other's final
//! label across the edge `x → y`, so `μ ≤ L`, a contradiction. (If all of
//! `P` is nearer than `lb_f`, the goal itself was labelled forward through
//! its predecessor on `P` while carrying its backward label 0.) Bucket
//! queues give `lb` = half a bucket below the lower edge of the next bucket
//! that may hold an entry; heaps give the last popped key.
//!
//! **Balance.** The side with fewer pending queue entries advances (Pohl's
//! cardinality rule), one bucket (bucket queues) or one entry (heaps) at a
//! time: a search from a corner then grows further than one from the middle
//! of the map, which settles fewer cells than equal radii would.
//!
//! **Path.** Forward predecessors from the meeting edge's forward end back
//! to the start, the edge, then backward predecessors to the goal. A label
//! that improved after `μ` was recorded only makes the traced path cheaper,
//! and no start–goal path is cheaper than `μ`, so the path is optimal; its
//! reported cost is its [`CostGrid::path_cost`].

use super::QueueKind;
use super::queue::{BinaryQueue, BucketQueue, Buckets, Dial, MonotoneQueue, RadixHeap, TwoLevel};
use super::search::{Chosen, Pool, Reusable, SQRT2, STEP, chosen, offsets};
use alfd_nav::grid::{Cell, CostGrid, PaddedHalfCost, Shape};
use alfd_nav::planner::NO_PRED;

const INF: f64 = f64::INFINITY;
/// Side index of the forward search (from the start).
const FWD: usize = 0;
/// Side index of the backward search (from the goal).
const BWD: usize = 1;
/// Padded cells per block of [`BiWorkspace::reset`] (1 KiB of labels).
const RESET_BLOCK: usize = 64;

/// Reusable buffers of a bidirectional search: both sides' labels and
/// predecessor codes interleaved per padded cell (one cache line serves the
/// meeting test), the touched cells, and a queue pair of each kind.
#[derive(Debug)]
pub(crate) struct BiWorkspace {
    shape: Shape,
    /// `[forward, backward]` labels per padded cell; `+inf` when unlabelled.
    d: Vec<[f64; 2]>,
    /// `[forward, backward]` predecessor codes (valid where the label is finite).
    p: Vec<[u8; 2]>,
    /// Padded cells labelled by either side in this query.
    touched: Vec<u32>,
    /// Per block of [`RESET_BLOCK`] padded cells: holds a touched cell (set
    /// and cleared by [`BiWorkspace::reset`]).
    dirty: Vec<bool>,
    bucket: [BucketQueue; 2],
    radix: [RadixHeap; 2],
    binary: [BinaryQueue; 2],
}

impl Reusable for BiWorkspace {
    fn fresh(shape: Shape) -> Self {
        let n = (shape.rows + 2) * (shape.cols + 2);
        Self {
            shape,
            d: vec![[INF; 2]; n],
            p: vec![[NO_PRED; 2]; n],
            touched: Vec::new(),
            dirty: vec![false; n.div_ceil(RESET_BLOCK)],
            bucket: Default::default(),
            radix: Default::default(),
            binary: Default::default(),
        }
    }
    fn shape(&self) -> Shape {
        self.shape
    }
    fn reshape(&mut self, shape: Shape) {
        if self.shape != shape {
            let n = (shape.rows + 2) * (shape.cols + 2);
            self.shape = shape;
            self.d.clear();
            self.d.resize(n, [INF; 2]);
            self.p.clear();
            self.p.resize(n, [NO_PRED; 2]);
            self.touched.clear();
            self.dirty.clear();
            self.dirty.resize(n.div_ceil(RESET_BLOCK), false);
        }
    }
}

impl BiWorkspace {
    /// Makes every label `+inf` again (only the touched cells were written).
    ///
    /// A long search touches compact regions of hundreds of thousands of
    /// cells, and writing them back one by one in the order they were
    /// labelled is a cache miss per cell (perf samples: 9.6 % of a
    /// paper-scale LEARCH run, 4.2 % of `planner_timing pairs-bidir`; 3.2 %
    /// there with blocks). So beyond one touched cell per block, every block of
    /// [`RESET_BLOCK`] cells holding a touched one is rewritten whole, in
    /// address order; its untouched cells are `+inf` already.
    fn reset(&mut self) {
        if self.touched.len() < self.dirty.len() {
            for &i in &self.touched {
                self.d[i as usize] = [INF; 2];
            }
        } else {
            for &i in &self.touched {
                self.dirty[i as usize / RESET_BLOCK] = true;
            }
            for (block, labels) in self.dirty.iter_mut().zip(self.d.chunks_mut(RESET_BLOCK)) {
                if std::mem::take(block) {
                    labels.fill([INF; 2]);
                }
            }
        }
        self.touched.clear();
    }
}

/// The pool of bidirectional workspaces.
pub(crate) type BiPool = Pool<BiWorkspace>;

/// The best start–goal path seen: its cost `mu` through the edge `a → b`,
/// `a` labelled forward and `b` backward.
#[derive(Debug, Clone, Copy)]
struct Meet {
    mu: f64,
    a: usize,
    b: usize,
}

/// What both sides search on.
struct Shared<'a> {
    h: &'a [f64],
    w: usize,
    d: &'a mut [[f64; 2]],
    p: &'a mut [[u8; 2]],
    touched: &'a mut Vec<u32>,
    meet: Meet,
}

/// How a side's current bucket is settled: [`Unchecked`] in the planner,
/// the plain indexed original in the tests (`reference`), which the tests
/// compare it with bit for bit.
trait ScanBucket {
    /// Settles the current bucket of side `S` (see `dijkstra_bucket_kernel`
    /// in `search.rs` for the bucket invariants), moves to the next one and
    /// returns the side's new lower bound on pending keys (`+inf` when none
    /// is left).
    fn scan<'q, const S: usize, B: Buckets<'q>>(sh: &mut Shared<'_>, q: &mut B) -> f64;
}

/// [`ScanBucket`] with one bounds check per settled cell instead of four
/// per neighbour, and the labels, meeting edge and buffers in locals.
///
/// Callgrind on the LEARCH pair searches (docs/perf/learch.md) put 60 % of
/// the kernel's instructions in the neighbour loads, their bounds checks and
/// the reloads of slice pointers and lengths through `&mut Shared` after
/// every store; the searches do the very same operations in the same order
/// as before, so their results are identical bit for bit.
struct Unchecked;

impl ScanBucket for Unchecked {
    #[inline(always)]
    #[expect(
        unsafe_code,
        reason = "the hot loop of every LEARCH pair search: 8 unchecked neighbour accesses per settled cell, after one range check of the cell"
    )]
    fn scan<'q, const S: usize, B: Buckets<'q>>(sh: &mut Shared<'_>, q: &mut B) -> f64 {
        let (h, w) = (sh.h, sh.w);
        let d: &mut [[f64; 2]] = sh.d;
        let p: &mut [[u8; 2]] = sh.p;
        let touched: &mut Vec<u32> = sh.touched;
        let n = d.len();
        assert!(h.len() == n && p.len() == n, "labels, predecessors and costs cover the same padded grid");
        // Interior cells u are those with w < u < n − w − 1, i.e.
        // u − (w + 1) < n − 2w − 2 (one comparison; the grid has ≥ 3 rows).
        let interior = n.checked_sub(2 * w + 2).expect("a padded grid has at least 3 rows");
        // `mu` in a register; the meeting edge, rarely updated, in memory
        // (as locals they turn every neighbour's test into two `cmov`s).
        let meet = &mut sh.meet;
        let mut mu = meet.mu;
        while let Some(it) = q.pop_current() {
            let u = it.node as usize;
            // Only interior cells are ever queued (the border's NaN costs
            // make every edge into it fail `nd < dv`), so this never fires;
            // it is what makes the unchecked accesses below sound.
            assert!(u.wrapping_sub(w + 1) < interior, "queued cell {u} is interior (padded width {w}, {n} cells)");
            // SAFETY: u < n (just checked).
            let du = unsafe { d.get_unchecked(u)[S] };
            if it.key > du {
                continue;
            }
            // SAFETY: u < n = h.len().
            let hu = unsafe { *h.get_unchecked(u) };
            macro_rules! relax {
                ($k:expr, $v:expr, $step:expr) => {{
                    let v = $v;
                    // SAFETY: v is u's neighbour u ± {0, 1, w − 1, w, w + 1}
                    // with w < u and u + w + 1 < n (checked), so v < n = h.len() =
                    // d.len() = p.len() (asserted above).
                    let nd = du + (hu + unsafe { *h.get_unchecked(v) }) * $step;
                    // SAFETY: as above.
                    let dv = unsafe { *d.get_unchecked(v) };
                    // The border's NaN edge cost fails both comparisons.
                    let through = nd + dv[1 - S];
                    if through < mu {
                        mu = through;
                        if S == FWD {
                            (meet.a, meet.b) = (u, v);
                        } else {
                            (meet.a, meet.b) = (v, u);
                        }
                    }
                    if nd < dv[S] {
                        if dv[S] == INF && dv[1 - S] == INF {
                            touched.push(v as u32);
                        }
                        // SAFETY: as above.
                        unsafe {
                            d.get_unchecked_mut(v)[S] = nd;
                            p.get_unchecked_mut(v)[S] = $k;
                        }
                        q.push(nd, v as u32);
                    }
                }};
            }
            relax!(0, u - w - 1, SQRT2);
            relax!(1, u - w, 1.0);
            relax!(2, u - w + 1, SQRT2);
            relax!(3, u - 1, 1.0);
            relax!(4, u + 1, 1.0);
            relax!(5, u + w - 1, SQRT2);
            relax!(6, u + w, 1.0);
            relax!(7, u + w + 1, SQRT2);
        }
        meet.mu = mu;
        if q.advance() { q.floor() } else { INF }
    }
}

/// Bidirectional Dijkstra with a bucket queue per side, settling buckets with `K`.
#[inline(never)]
fn bucket_kernel<'q, B: Buckets<'q>, K: ScanBucket>(
    mut sh: Shared<'_>,
    qs: &'q mut [BucketQueue; 2],
    s: usize,
    t: usize,
) -> Meet {
    let [qf, qb] = qs;
    let (mut f, mut b) = (B::open(qf), B::open(qb));
    f.push(0.0, s as u32);
    b.push(0.0, t as u32);
    let (mut lbf, mut lbb) = (0.0f64, 0.0f64);
    while lbf + lbb < sh.meet.mu {
        let (nf, nb) = (f.pending(), b.pending());
        if nf > 0 && (nb == 0 || nf <= nb) {
            lbf = K::scan::<FWD, _>(&mut sh, &mut f);
        } else if nb > 0 {
            lbb = K::scan::<BWD, _>(&mut sh, &mut b);
        } else {
            break;
        }
    }
    f.finish();
    b.finish();
    sh.meet
}

/// Pops one entry of side `S` from `q` and scans it; returns the popped key
/// (a lower bound on every key still pending, the queue being monotone) and
/// the number of entries pushed.
#[inline(always)]
fn scan_one<const S: usize, Q: MonotoneQueue>(
    sh: &mut Shared<'_>,
    q: &mut Q,
    off: &[isize; 8],
) -> Option<(f64, usize)> {
    let it = q.pop()?;
    let u = it.node as usize;
    let du = sh.d[u][S];
    if it.key > du {
        return Some((it.key, 0));
    }
    let hu = sh.h[u];
    let mut pushed = 0;
    for k in 0..8 {
        let v = u.wrapping_add_signed(off[k]);
        let nd = du + (hu + sh.h[v]) * STEP[k];
        let dv = sh.d[v];
        let through = nd + dv[1 - S];
        if through < sh.meet.mu {
            sh.meet = if S == FWD { Meet { mu: through, a: u, b: v } } else { Meet { mu: through, a: v, b: u } };
        }
        if nd < dv[S] {
            if dv[S] == INF && dv[1 - S] == INF {
                sh.touched.push(v as u32);
            }
            sh.d[v][S] = nd;
            sh.p[v][S] = k as u8;
            q.push(nd, v as u32);
            pushed += 1;
        }
    }
    Some((it.key, pushed))
}

/// Bidirectional Dijkstra with a monotone heap per side (radix or binary).
#[inline(never)]
fn heap_kernel<Q: MonotoneQueue>(mut sh: Shared<'_>, qf: &mut Q, qb: &mut Q, s: usize, t: usize) -> Meet {
    let off = offsets(sh.w);
    qf.clear(0.0);
    qb.clear(0.0);
    qf.push(0.0, s as u32);
    qb.push(0.0, t as u32);
    // Pending entries per side (stale ones included) and key lower bounds.
    let (mut nf, mut nb) = (1usize, 1usize);
    let (mut lbf, mut lbb) = (0.0f64, 0.0f64);
    while lbf + lbb < sh.meet.mu {
        if nf > 0 && (nb == 0 || nf <= nb) {
            let Some((key, pushed)) = scan_one::<FWD, _>(&mut sh, qf, &off) else { break };
            nf = nf - 1 + pushed;
            lbf = if nf == 0 { INF } else { key };
        } else if nb > 0 {
            let Some((key, pushed)) = scan_one::<BWD, _>(&mut sh, qb, &off) else { break };
            nb = nb - 1 + pushed;
            lbb = if nb == 0 { INF } else { key };
        } else {
            break;
        }
    }
    sh.meet
}

/// Optimal single-pair plan by bidirectional Dijkstra; cells must be inside.
/// `None` only if the goal is unreachable (never on a cost grid).
pub(crate) fn bidirectional_pair(
    pool: &BiPool,
    cost: &CostGrid,
    kind: QueueKind,
    start: Cell,
    goal: Cell,
) -> Option<(Vec<Cell>, f64)> {
    pair_with::<Unchecked>(pool, cost, kind, start, goal)
}

/// [`bidirectional_pair`] with bucket queues settled by `K`.
fn pair_with<K: ScanBucket>(
    pool: &BiPool,
    cost: &CostGrid,
    kind: QueueKind,
    start: Cell,
    goal: Cell,
) -> Option<(Vec<Cell>, f64)> {
    if start == goal {
        return Some((vec![start], 0.0));
    }
    let pad = cost.padded_half();
    let (s, t) = (pad.index(start), pad.index(goal));
    pool.with(cost.shape(), |ws| {
        ws.reset();
        let (which, ring) = chosen(cost, kind);
        if let Some(ring) = ring {
            ws.bucket.iter_mut().for_each(|q| q.configure_ring(ring));
        }
        for (x, side) in [(s, FWD), (t, BWD)] {
            ws.d[x][side] = 0.0;
            ws.p[x][side] = NO_PRED;
            ws.touched.push(x as u32);
        }
        let BiWorkspace { d, p, touched, bucket, radix, binary, .. } = ws;
        let sh = Shared { h: &pad.half, w: pad.width, d, p, touched, meet: Meet { mu: INF, a: s, b: t } };
        let meet = match which {
            Chosen::Bucket => bucket_kernel::<Dial<'_>, K>(sh, bucket, s, t),
            Chosen::TwoLevel => bucket_kernel::<TwoLevel<'_>, K>(sh, bucket, s, t),
            Chosen::Radix => {
                let [qf, qb] = radix;
                heap_kernel(sh, qf, qb, s, t)
            }
            Chosen::Binary => {
                let [qf, qb] = binary;
                heap_kernel(sh, qf, qb, s, t)
            }
        };
        if !meet.mu.is_finite() {
            return None;
        }
        let path = trace(ws, pad, s, t, meet);
        let c = cost.path_cost(&path);
        Some((path, c))
    })
}

/// Start → `meet.a` along forward predecessors, then `meet.b` → goal along
/// backward ones.
fn trace(ws: &BiWorkspace, pad: &PaddedHalfCost, s: usize, t: usize, meet: Meet) -> Vec<Cell> {
    let off = offsets(pad.width);
    let mut path = Vec::new();
    let mut v = meet.a;
    path.push(pad.cell(v));
    while v != s {
        v = v.wrapping_add_signed(-off[ws.p[v][FWD] as usize]);
        path.push(pad.cell(v));
    }
    path.reverse();
    let mut v = meet.b;
    path.push(pad.cell(v));
    while v != t {
        v = v.wrapping_add_signed(-off[ws.p[v][BWD] as usize]);
        path.push(pad.cell(v));
    }
    path
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::search::{WorkspacePool, dijkstra_pair, dijkstra_ring};
    use alfd_nav::planner::Planner;
    use alfd_nav::test_utils::SimpleDijkstra;
    use rand::{Rng, SeedableRng};

    const KINDS: [QueueKind; 3] = [QueueKind::Bucket, QueueKind::Radix, QueueKind::Binary];

    /// The kernel before `Unchecked` (main until 2026-12-24), kept as the
    /// reference the tests compare it with bit for bit.
    struct Reference;

    impl ScanBucket for Reference {
        #[inline(always)]
        fn scan<'q, const S: usize, B: Buckets<'q>>(sh: &mut Shared<'_>, q: &mut B) -> f64 {
            let (h, w) = (sh.h, sh.w);
            let Shared { d, p, touched, meet, .. } = sh;
            let mut mu = meet.mu;
            while let Some(it) = q.pop_current() {
                let u = it.node as usize;
                let du = d[u][S];
                if it.key > du {
                    continue;
                }
                let hu = h[u];
                macro_rules! relax {
                    ($k:expr, $v:expr, $step:expr) => {{
                        let v = $v;
                        let nd = du + (hu + h[v]) * $step;
                        let dv = d[v];
                        // The border's NaN edge cost fails both comparisons.
                        let through = nd + dv[1 - S];
                        if through < mu {
                            mu = through;
                            if S == FWD {
                                (meet.a, meet.b) = (u, v);
                            } else {
                                (meet.a, meet.b) = (v, u);
                            }
                        }
                        if nd < dv[S] {
                            if dv[S] == INF && dv[1 - S] == INF {
                                touched.push(v as u32);
                            }
                            d[v][S] = nd;
                            p[v][S] = $k;
                            q.push(nd, v as u32);
                        }
                    }};
                }
                // Interior cells have index >= w + 1, so none of these underflow.
                relax!(0, u - w - 1, SQRT2);
                relax!(1, u - w, 1.0);
                relax!(2, u - w + 1, SQRT2);
                relax!(3, u - 1, 1.0);
                relax!(4, u + 1, 1.0);
                relax!(5, u + w - 1, SQRT2);
                relax!(6, u + w, 1.0);
                relax!(7, u + w + 1, SQRT2);
            }
            meet.mu = mu;
            if q.advance() { q.floor() } else { INF }
        }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-300)
    }

    /// Costs `exp(x)` for smooth-ish random `x` in about `[-spread, spread]`.
    fn log_grid(rows: usize, cols: usize, seed: u64, spread: f64) -> CostGrid {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let coarse: Vec<f64> = (0..(rows / 4 + 2) * (cols / 4 + 2)).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let v = (0..rows * cols)
            .map(|i| {
                let (r, c) = (i / cols, i % cols);
                let x = 0.7 * coarse[(r / 4) * (cols / 4 + 2) + c / 4] + 0.3 * rng.gen_range(-1.0..1.0);
                (spread * x).exp()
            })
            .collect();
        CostGrid::new(Shape::new(rows, cols), v).unwrap()
    }

    /// Cells labelled by the last query run in `pool` (either side).
    fn labelled(pool: &BiPool, shape: Shape) -> usize {
        pool.with(shape, |ws| ws.d.iter().filter(|l| l[0] < INF || l[1] < INF).count())
    }

    #[test]
    fn exact_on_wide_and_narrow_cost_ranges_with_every_queue() {
        for (seed, spread) in [(1, 8.0), (2, 0.5), (3, 3.0)] {
            let g = log_grid(48, 61, seed, spread);
            let wide = spread == 8.0;
            assert_eq!(dijkstra_ring(&g).is_some_and(|r| r.shift > 0), wide, "the e^±8 grid needs two levels");
            let pool = BiPool::default();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            for _ in 0..6 {
                let s = Cell::new(rng.gen_range(0..48), rng.gen_range(0..61));
                let reference = SimpleDijkstra.distances(&g, s);
                for _ in 0..5 {
                    let t = Cell::new(rng.gen_range(0..48), rng.gen_range(0..61));
                    for kind in KINDS {
                        let (path, c) = bidirectional_pair(&pool, &g, kind, s, t).unwrap();
                        assert!(
                            close(c, reference.cost_to(t)),
                            "{kind:?} {s:?}->{t:?}: {c} vs {}",
                            reference.cost_to(t)
                        );
                        assert_eq!(path.first(), Some(&s));
                        assert_eq!(path.last(), Some(&t));
                        assert!(path.windows(2).all(|w| w[0].chebyshev(w[1]) == 1));
                        assert_eq!(g.path_cost(&path), c);
                    }
                }
            }
        }
    }

    #[test]
    fn the_unchecked_kernel_matches_the_reference_bit_for_bit() {
        // Smooth log-normal grids (one ring, and two levels for e^±8), random
        // two-valued and constant grids (many ties: equal keys and
        // equal-cost paths, where any change of order would change the
        // path), thin corridors; pairs anywhere, including the border and
        // neighbours. Same path, same cost bits, same labelled cells.
        let mut grids: Vec<CostGrid> = Vec::new();
        for (seed, spread) in [(11, 8.0), (12, 0.5), (13, 3.0), (14, 12.0)] {
            grids.push(log_grid(37, 45, seed, spread));
        }
        for (seed, costs) in [(15, &[1.0][..]), (16, &[1.0, 2.0][..]), (17, &[0.25, 1.0, 1.0, 64.0][..])] {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let v = (0..33 * 29).map(|_| costs[rng.gen_range(0..costs.len())]).collect();
            grids.push(CostGrid::new(Shape::new(33, 29), v).unwrap());
        }
        grids.push(CostGrid::new(Shape::new(1, 40), (1..=40).map(f64::from).collect()).unwrap());
        grids.push(CostGrid::new(Shape::new(23, 2), vec![3.0; 46]).unwrap());
        let (fast, reference) = (BiPool::default(), BiPool::default());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(18);
        let mut two_level = false;
        for g in &grids {
            let sh = g.shape();
            two_level |= dijkstra_ring(g).is_some_and(|r| r.shift > 0);
            for _ in 0..60 {
                let s = sh.cell(rng.gen_range(0..sh.len()));
                let t = sh.cell(rng.gen_range(0..sh.len()));
                let a = pair_with::<Unchecked>(&fast, g, QueueKind::Bucket, s, t).unwrap();
                let b = pair_with::<Reference>(&reference, g, QueueKind::Bucket, s, t).unwrap();
                assert_eq!(a.0, b.0, "{sh:?} {s:?}->{t:?}: paths differ");
                assert_eq!(a.1.to_bits(), b.1.to_bits(), "{sh:?} {s:?}->{t:?}: costs differ");
                let labels = |pool: &BiPool| pool.with(sh, |ws| (ws.d.clone(), ws.touched.clone()));
                assert!(labels(&fast) == labels(&reference), "{sh:?} {s:?}->{t:?}: labels differ");
            }
        }
        assert!(two_level, "the e^±8 and e^±12 grids use the two-level queue");
    }

    #[test]
    fn exact_with_many_ties() {
        // Constant and two-valued costs: many equal keys and equal-cost paths.
        for (seed, costs) in [(4, &[1.0][..]), (5, &[1.0, 1.0, 3.0][..]), (6, &[0.5, 8.0][..])] {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let v = (0..30 * 30).map(|_| costs[rng.gen_range(0..costs.len())]).collect();
            let g = CostGrid::new(Shape::new(30, 30), v).unwrap();
            let pool = BiPool::default();
            let s = Cell::new(7, 3);
            let reference = SimpleDijkstra.distances(&g, s);
            for i in 0..900 {
                let t = g.shape().cell(i);
                for kind in KINDS {
                    let (path, c) = bidirectional_pair(&pool, &g, kind, s, t).unwrap();
                    assert!(close(c, reference.cost_to(t)), "{kind:?} to {t:?}");
                    assert!(close(g.path_cost(&path), c));
                }
            }
        }
    }

    #[test]
    fn corridors_neighbours_and_equal_ends() {
        let pool = BiPool::default();
        let row = CostGrid::new(Shape::new(1, 9), (1..=9).map(f64::from).collect()).unwrap();
        let col = CostGrid::new(Shape::new(7, 1), vec![2.0; 7]).unwrap();
        for kind in KINDS {
            let (path, c) = bidirectional_pair(&pool, &row, kind, Cell::new(0, 8), Cell::new(0, 0)).unwrap();
            assert_eq!(path.len(), 9);
            assert_eq!(c, row.path_cost(&path));
            assert!(close(c, 40.0), "sum of (i + i+1)/2 for i in 1..9");
            let (path, c) = bidirectional_pair(&pool, &col, kind, Cell::new(0, 0), Cell::new(6, 0)).unwrap();
            assert_eq!((path.len(), c), (7, 12.0));
            let (path, c) = bidirectional_pair(&pool, &row, kind, Cell::new(0, 3), Cell::new(0, 4)).unwrap();
            assert_eq!((path, c), (vec![Cell::new(0, 3), Cell::new(0, 4)], 4.5));
            let (path, c) = bidirectional_pair(&pool, &col, kind, Cell::new(2, 0), Cell::new(2, 0)).unwrap();
            assert_eq!((path, c), (vec![Cell::new(2, 0)], 0.0));
        }
    }

    #[test]
    fn settles_less_than_the_forward_search() {
        // Uniform 201 x 201 grid, pair across the middle: the forward search
        // labels an octagon of radius ~80, the bidirectional one two of ~40
        // (half the area), none of them clipped by the border.
        let g = CostGrid::constant(Shape::new(201, 201), 1.0).unwrap();
        let (s, t) = (Cell::new(100, 60), Cell::new(100, 140));
        for kind in KINDS {
            let bi = BiPool::default();
            let (_, c) = bidirectional_pair(&bi, &g, kind, s, t).unwrap();
            assert_eq!(c, 80.0);
            let fwd = WorkspacePool::default();
            let (_, cf) = dijkstra_pair(&fwd, &g, kind, s, t);
            assert_eq!(cf, 80.0);
            let forward = fwd.with(g.shape(), |ws| ws.dist.iter().filter(|d| d.is_finite()).count());
            let both = labelled(&bi, g.shape());
            assert!((both as f64) < 0.6 * forward as f64, "{kind:?}: {both} labelled vs {forward} forward");
        }
    }

    #[test]
    fn workspace_reuse_across_shapes_is_clean() {
        let pool = BiPool::default();
        let a = log_grid(40, 40, 7, 8.0);
        let b = log_grid(25, 33, 8, 1.0);
        let (s, t) = (Cell::new(0, 0), Cell::new(39, 21));
        for kind in KINDS {
            let first = bidirectional_pair(&pool, &a, kind, s, t).unwrap();
            bidirectional_pair(&pool, &b, kind, Cell::new(3, 3), Cell::new(20, 30)).unwrap();
            bidirectional_pair(&pool, &a, kind, Cell::new(20, 20), Cell::new(21, 19)).unwrap();
            assert_eq!(bidirectional_pair(&pool, &a, kind, s, t).unwrap(), first, "{kind:?}");
        }
        assert!(pool.with(a.shape(), |ws| {
            ws.reset();
            ws.d.iter().all(|l| l[0] == INF && l[1] == INF)
        }));
    }

    #[test]
    fn reset_is_clean_after_large_and_small_searches() {
        // 150 x 150: a corner-to-corner search touches far more cells than
        // there are reset blocks (block reset), a neighbour query far fewer
        // (per-cell reset); both must leave every label +inf.
        let g = log_grid(150, 150, 9, 2.0);
        let pool = BiPool::default();
        for (s, t) in [(Cell::new(0, 0), Cell::new(149, 149)), (Cell::new(70, 70), Cell::new(71, 71))] {
            bidirectional_pair(&pool, &g, QueueKind::Bucket, s, t).unwrap();
            let (touched, blocks) = pool.with(g.shape(), |ws| (ws.touched.len(), ws.dirty.len()));
            assert!(labelled(&pool, g.shape()) > 0);
            assert!(pool.with(g.shape(), |ws| {
                ws.reset();
                ws.d.iter().all(|l| l[0] == INF && l[1] == INF) && !ws.dirty.iter().any(|&b| b)
            }));
            assert_eq!(touched >= blocks, s == Cell::new(0, 0), "{touched} touched, {blocks} blocks");
        }
    }
}
