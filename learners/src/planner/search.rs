//! The search kernels and their reusable workspaces.
//!
//! Searches run on the cost grid's padded half-cost layout
//! ([`CostGrid::padded_half`]): cell `(r, c)` sits at `(r + 1)·W + c + 1`
//! with `W = cols + 2`, so the 8 neighbours of any cell are at fixed
//! offsets and the NaN border needs no bounds test: an edge into the
//! border costs NaN and `NaN < d` is false, so it is never relaxed.
//! Edge cost is `(h[u] + h[v]) · step` with `h = cost / 2`, bit-identical
//! to [`CostGrid::edge_cost`] (halving is exact), so a path's
//! [`CostGrid::path_cost`] equals the distance the search reports.

use super::queue::{
    BinaryQueue, BucketQueue, Buckets, Dial, Item, MonotoneQueue, RadixHeap, Ring, TwoLevel, bucket_index,
    buckets_needed, grow_ring, ring_for,
};
use alfd_nav::grid::{Cell, CostGrid, PaddedHalfCost, Shape};
use alfd_nav::planner::{DistanceField, LandmarkTable, Landmarks, NEIGHBOURS, NO_PRED};
use serde::{Deserialize, Serialize};
use std::sync::Mutex;

/// Which priority queue a search uses. All are exact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum QueueKind {
    /// Circular bucket queue of width `min_cost` (Dial): one ring when the
    /// cost range needs at most 65 536 buckets (`√2 · max_cost / min_cost`
    /// below that), else two nested rings, else the radix heap. A* uses one
    /// ring with re-expansion and a bucket-exact stop rule (radix beyond it).
    #[default]
    Bucket,
    /// Monotone radix heap on the `f64` key bits.
    Radix,
    /// Binary heap (reference / comparison).
    Binary,
}

impl QueueKind {
    /// The TOML spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Bucket => "bucket",
            Self::Radix => "radix",
            Self::Binary => "binary",
        }
    }
}

pub(crate) const SQRT2: f64 = std::f64::consts::SQRT_2;
/// Step lengths in [`NEIGHBOURS`] order.
pub(crate) const STEP: [f64; 8] = [SQRT2, 1.0, SQRT2, 1.0, 1.0, SQRT2, 1.0, SQRT2];

/// Padded-index offsets of the 8 neighbours, in [`NEIGHBOURS`] order.
#[inline]
pub(crate) fn offsets(width: usize) -> [isize; 8] {
    let w = width as isize;
    NEIGHBOURS.map(|(dr, dc)| dr as isize * w + dc as isize)
}

/// When a search may stop.
pub(crate) trait Stop {
    /// Called when `u` is settled (its distance is final); true stops the search.
    fn settled(&mut self, u: usize) -> bool;
}

/// Search everything (one-to-all).
pub(crate) struct Never;
impl Stop for Never {
    #[inline]
    fn settled(&mut self, _: usize) -> bool {
        false
    }
}

/// Stop at one goal.
pub(crate) struct AtGoal(pub usize);
impl Stop for AtGoal {
    #[inline]
    fn settled(&mut self, u: usize) -> bool {
        u == self.0
    }
}

/// Stop once every marked goal is settled (marks are cleared as they settle).
pub(crate) struct AllGoals<'a> {
    marks: &'a mut [u64],
    remaining: usize,
}
impl Stop for AllGoals<'_> {
    #[inline]
    fn settled(&mut self, u: usize) -> bool {
        let (w, b) = (u / 64, 1u64 << (u % 64));
        if self.marks[w] & b != 0 {
            self.marks[w] &= !b;
            self.remaining -= 1;
            return self.remaining == 0;
        }
        false
    }
}

/// What the distance buffer holds between queries.
#[derive(Debug, Clone, PartialEq)]
enum Dirty {
    /// Every entry is `+inf`.
    Clean,
    /// `+inf` except the listed padded indices.
    Touched,
    /// Anything: reset all before use.
    All,
}

/// Reusable per-thread buffers for one grid shape: padded distances and
/// predecessor codes, the queues, and the list of touched cells that lets an
/// early-stopped query reset only what it wrote.
#[derive(Debug)]
pub(crate) struct Workspace {
    shape: Shape,
    /// Padded distances: `+inf` when unreached; A* stores `-g` once closed.
    pub dist: Vec<f64>,
    /// Padded predecessor codes (valid only where `dist` was written this query).
    pub pred: Vec<u8>,
    touched: Vec<u32>,
    dirty: Dirty,
    marks: Vec<u64>,
    /// Padded heuristic values of the cells an ALT search touched (written
    /// on first touch; sized on first ALT use, empty otherwise).
    hbuf: Vec<f64>,
    bucket: BucketQueue,
    radix: RadixHeap,
    binary: BinaryQueue,
}

impl Workspace {
    fn new(shape: Shape) -> Self {
        let n = (shape.rows + 2) * (shape.cols + 2);
        Self {
            shape,
            dist: vec![f64::INFINITY; n],
            pred: vec![NO_PRED; n],
            touched: Vec::new(),
            dirty: Dirty::Clean,
            marks: vec![0; n.div_ceil(64)],
            hbuf: Vec::new(),
            bucket: BucketQueue::default(),
            radix: RadixHeap::default(),
            binary: BinaryQueue::default(),
        }
    }

    fn reshape(&mut self, shape: Shape) {
        if self.shape != shape {
            let n = (shape.rows + 2) * (shape.cols + 2);
            self.shape = shape;
            self.dist.clear();
            self.dist.resize(n, f64::INFINITY);
            self.pred.clear();
            self.pred.resize(n, NO_PRED);
            self.marks.clear();
            self.marks.resize(n.div_ceil(64), 0);
            self.hbuf.clear();
            self.touched.clear();
            self.dirty = Dirty::Clean;
        }
    }

    /// Makes every distance `+inf` again, as cheaply as the last query allows.
    fn reset(&mut self) {
        match self.dirty {
            Dirty::Clean => {}
            Dirty::Touched => {
                for &i in &self.touched {
                    self.dist[i as usize] = f64::INFINITY;
                }
            }
            Dirty::All => self.dist.fill(f64::INFINITY),
        }
        self.touched.clear();
        self.dirty = Dirty::Clean;
    }
}

/// A reusable per-thread search workspace for one grid shape.
pub(crate) trait Reusable {
    /// A fresh workspace for `shape`.
    fn fresh(shape: Shape) -> Self;
    /// The shape it is sized for.
    fn shape(&self) -> Shape;
    /// Resizes it for `shape` (a no-op when it already has that shape).
    fn reshape(&mut self, shape: Shape);
}

impl Reusable for Workspace {
    fn fresh(shape: Shape) -> Self {
        Self::new(shape)
    }
    fn shape(&self) -> Shape {
        self.shape
    }
    fn reshape(&mut self, shape: Shape) {
        Workspace::reshape(self, shape);
    }
}

/// A pool of workspaces shared by the threads using one planner.
#[derive(Debug)]
pub(crate) struct Pool<W> {
    free: Mutex<Vec<W>>,
}

impl<W> Default for Pool<W> {
    fn default() -> Self {
        Self { free: Mutex::new(Vec::new()) }
    }
}

/// The pool of forward-search workspaces.
pub(crate) type WorkspacePool = Pool<Workspace>;

impl<W: Reusable> Pool<W> {
    /// Runs `f` with a workspace for `shape`, taken from the pool (one of the
    /// same shape when there is one) and returned afterwards.
    pub fn with<R>(&self, shape: Shape, f: impl FnOnce(&mut W) -> R) -> R {
        let taken = {
            // A poisoned lock only means another query panicked; the pool's
            // buffers are reset before every use, so they are still valid.
            let mut free = self.free.lock().unwrap_or_else(|e| e.into_inner());
            match free.iter().rposition(|w| w.shape() == shape) {
                Some(i) => Some(free.swap_remove(i)),
                None => free.pop(),
            }
        };
        let mut ws = match taken {
            Some(mut w) => {
                w.reshape(shape);
                w
            }
            None => W::fresh(shape),
        };
        let r = f(&mut ws);
        let mut free = self.free.lock().unwrap_or_else(|e| e.into_inner());
        // Keep about one workspace per thread that ever ran concurrently.
        if free.len() < rayon::current_num_threads() + 2 {
            free.push(ws);
        }
        r
    }
}

/// How A* is steered: the goal in padded coordinates and the cost scale.
#[derive(Clone, Copy)]
struct Heuristic {
    goal_row: usize,
    goal_col: usize,
    scale: f64,
}

impl Heuristic {
    /// `scale · octile((row, col), goal)`: admissible and consistent when
    /// `scale <= min_cost` (every step of length `s` costs at least `s · min_cost`).
    #[inline]
    fn at(self, row: usize, col: usize) -> f64 {
        let dr = row.abs_diff(self.goal_row) as f64;
        let dc = col.abs_diff(self.goal_col) as f64;
        let (lo, hi) = if dr < dc { (dr, dc) } else { (dc, dr) };
        self.scale * (hi + (SQRT2 - 1.0) * lo)
    }
}

/// What a kernel searches on and writes to.
struct Buffers<'a> {
    /// Padded half costs (NaN border).
    h: &'a [f64],
    /// Padded width.
    width: usize,
    dist: &'a mut [f64],
    pred: &'a mut [u8],
    /// Cells whose distance left `+inf` (only kept when tracking).
    touched: &'a mut Vec<u32>,
}

/// Dijkstra from padded index `start` until `stop` says so or the queue is
/// empty. Returns the settled node that stopped the search, if any.
///
/// Stale entries are recognised by `key > dist[u]`: a node is pushed only
/// when its distance strictly improves, so exactly one of its entries
/// carries its final distance. Settled and border nodes are never relaxed
/// again: `du + w >= du >= dist[v]` for settled `v` (edge costs are
/// positive) and border edges cost NaN.
#[inline(never)]
fn dijkstra_kernel<Q: MonotoneQueue, S: Stop, const TRACK: bool>(
    b: Buffers<'_>,
    q: &mut Q,
    start: usize,
    stop: &mut S,
) -> Option<usize> {
    let Buffers { h, width, dist, pred, touched } = b;
    let off = offsets(width);
    q.clear(0.0);
    dist[start] = 0.0;
    pred[start] = NO_PRED;
    if TRACK {
        touched.push(start as u32);
    }
    q.push(0.0, start as u32);
    while let Some(it) = q.pop() {
        let u = it.node as usize;
        let du = dist[u];
        if it.key > du {
            continue;
        }
        if stop.settled(u) {
            return Some(u);
        }
        let hu = h[u];
        for k in 0..8 {
            let v = u.wrapping_add_signed(off[k]);
            let nd = du + (hu + h[v]) * STEP[k];
            let dv = dist[v];
            if nd < dv {
                if TRACK && dv == f64::INFINITY {
                    touched.push(v as u32);
                }
                dist[v] = nd;
                pred[v] = k as u8;
                q.push(nd, v as u32);
            }
        }
    }
    None
}

/// Dijkstra with a bucket queue ([`Dial`] or [`TwoLevel`]), specialised:
/// queue state in locals and the 8 neighbours unrolled. Same contract and
/// invariants as [`dijkstra_kernel`]; see [`BucketQueue`] for why bucket
/// order is exact.
///
/// Bucket `b` holds keys `x = key / min_cost` with `round(x) = b`, a closed
/// interval of width 1 at most, so an edge (cost `>= min_cost`) out of the
/// current bucket cannot strictly improve a key in that same bucket.
#[inline(never)]
fn dijkstra_bucket_kernel<'q, B: Buckets<'q>, S: Stop, const TRACK: bool>(
    b: Buffers<'_>,
    q: &'q mut BucketQueue,
    start: usize,
    stop: &mut S,
) -> Option<usize> {
    let Buffers { h, width: w, dist, pred, touched } = b;
    let mut q = B::open(q);
    dist[start] = 0.0;
    pred[start] = NO_PRED;
    if TRACK {
        touched.push(start as u32);
    }
    q.push(0.0, start as u32);
    let hit = 'search: loop {
        while let Some(it) = q.pop_current() {
            let u = it.node as usize;
            let du = dist[u];
            if it.key > du {
                continue;
            }
            if stop.settled(u) {
                break 'search Some(u);
            }
            let hu = h[u];
            macro_rules! relax {
                ($k:expr, $v:expr, $step:expr) => {{
                    let v = $v;
                    let nd = du + (hu + h[v]) * $step;
                    let dv = dist[v];
                    if nd < dv {
                        if TRACK && dv == f64::INFINITY {
                            touched.push(v as u32);
                        }
                        dist[v] = nd;
                        pred[v] = $k;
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
        if !q.advance() {
            break None;
        }
    };
    q.finish();
    hit
}

/// A* with the bucket queue (keys `f = g + h`), specialised like
/// [`dijkstra_bucket_kernel`]; returns the goal's cost.
///
/// A* keys can rise by less than a bucket width (an edge's reduced cost
/// `w - h(u) + h(v)` may be 0), so a node settled early in a bucket can still
/// be improved from the same bucket. Nodes are therefore never closed: an
/// entry is live iff its key equals the node's current `dist + h` (computed
/// the same way at push and pop), and an improved node is pushed and expanded
/// again (label-correcting). Exactness comes from the stop rule: once the
/// bucket holding `dist[goal]` is exhausted, every pending key is larger
/// than `dist[goal]`, and with an admissible `h` no pending entry can lead to
/// a cheaper path. Keys that undershoot the current bucket by rounding join it.
#[inline(never)]
fn astar_bucket_kernel<const CACHE: bool>(
    b: Buffers<'_>,
    q: &mut BucketQueue,
    start: usize,
    goal: usize,
    heur: impl Fn(usize, usize, usize) -> f64,
    hbuf: &mut [f64],
) -> Option<f64> {
    let Buffers { h, width: w, dist, pred, touched } = b;
    q.clear();
    let inv = q.inv_width;
    let mut mask = q.mask;
    let buckets = &mut q.buckets;
    dist[start] = 0.0;
    pred[start] = NO_PRED;
    touched.push(start as u32);
    let h_start = heur(start, start / w, start % w);
    if CACHE {
        hbuf[start] = h_start;
    }
    let mut cur = bucket_index(h_start, inv);
    buckets[(cur & mask) as usize].push(Item { key: h_start, node: start as u32 });
    let mut pending = 1usize;
    loop {
        let slot = (cur & mask) as usize;
        while let Some(it) = buckets[slot].pop() {
            pending -= 1;
            let u = it.node as usize;
            let g = dist[u];
            let (ur, uc) = (u / w, u % w);
            let h_u = if CACHE { hbuf[u] } else { heur(u, ur, uc) };
            if it.key > g + h_u || u == goal {
                continue;
            }
            let hu = h[u];
            macro_rules! relax {
                ($k:expr, $v:expr, $step:expr, $r:expr, $c:expr) => {{
                    let v = $v;
                    let nd = g + (hu + h[v]) * $step;
                    let dv = dist[v];
                    if nd < dv {
                        let h_v = if dv == f64::INFINITY {
                            touched.push(v as u32);
                            let x = heur(v, $r, $c);
                            if CACHE {
                                hbuf[v] = x;
                            }
                            x
                        } else if CACHE {
                            hbuf[v]
                        } else {
                            heur(v, $r, $c)
                        };
                        dist[v] = nd;
                        pred[v] = $k;
                        let key = nd + h_v;
                        let bk = bucket_index(key, inv).max(cur);
                        if bk - cur > mask {
                            mask = grow_ring(buckets, mask, inv, cur, bk, 0);
                        }
                        buckets[(bk & mask) as usize].push(Item { key, node: v as u32 });
                        pending += 1;
                    }
                }};
            }
            relax!(0, u - w - 1, SQRT2, ur - 1, uc - 1);
            relax!(1, u - w, 1.0, ur - 1, uc);
            relax!(2, u - w + 1, SQRT2, ur - 1, uc + 1);
            relax!(3, u - 1, 1.0, ur, uc - 1);
            relax!(4, u + 1, 1.0, ur, uc + 1);
            relax!(5, u + w - 1, SQRT2, ur + 1, uc - 1);
            relax!(6, u + w, 1.0, ur + 1, uc);
            relax!(7, u + w + 1, SQRT2, ur + 1, uc + 1);
        }
        // Bucket `cur` is exhausted: everything pending has a larger key.
        if pending == 0 || bucket_index(dist[goal], inv) <= cur {
            q.mask = mask;
            q.len = pending;
            let d = dist[goal];
            return d.is_finite().then_some(d);
        }
        cur += 1;
    }
}

/// A* from `start` to `goal` (padded indices); returns the goal's cost.
///
/// Keys are `g + h`. A node is closed when first popped by storing `-g`
/// (sign bit set; the start's `-0.0` included), which also stops any later
/// relaxation into it since every `g + w > 0 >= -g`. With a consistent
/// heuristic a closed node's `g` is optimal, so closing never loses a path;
/// rounding can make a key undershoot the last popped one by an ulp, which
/// the queue absorbs (the radix heap raises it, the binary heap does not care).
#[inline(never)]
fn astar_kernel<Q: MonotoneQueue>(
    b: Buffers<'_>,
    q: &mut Q,
    start: usize,
    goal: usize,
    heur: Heuristic,
) -> Option<f64> {
    let Buffers { h, width, dist, pred, touched } = b;
    let off = offsets(width);
    let h_start = heur.at(start / width, start % width);
    q.clear(h_start);
    dist[start] = 0.0;
    pred[start] = NO_PRED;
    touched.push(start as u32);
    q.push(h_start, start as u32);
    while let Some(it) = q.pop() {
        let u = it.node as usize;
        let g = dist[u];
        if g.is_sign_negative() {
            continue;
        }
        dist[u] = -g;
        if u == goal {
            return Some(g);
        }
        let (ur, uc) = (u / width, u % width);
        let hu = h[u];
        for k in 0..8 {
            let v = u.wrapping_add_signed(off[k]);
            let nd = g + (hu + h[v]) * STEP[k];
            let dv = dist[v];
            if nd < dv {
                if dv == f64::INFINITY {
                    touched.push(v as u32);
                }
                dist[v] = nd;
                pred[v] = k as u8;
                let (dr, dc) = NEIGHBOURS[k];
                let hv = heur.at(ur.wrapping_add_signed(dr as isize), uc.wrapping_add_signed(dc as isize));
                q.push(nd + hv, v as u32);
            }
        }
    }
    None
}

/// A* from `start` to `goal` (padded indices) with any admissible
/// heuristic `heur` (padded index to lower bound); returns the goal's cost.
///
/// Label-correcting, so it stays exact when rounding makes the heuristic a
/// few ulps inconsistent (landmark bounds): a node is marked expanded by
/// storing `-g` (sign bit; the start's `-0.0` included) and is reopened when
/// its distance later improves (`nd < |dist|` writes a positive distance and
/// pushes it again). The search stops once the popped key reaches the goal's
/// current distance: every pending key is at least that (the queues are
/// monotone; the radix heap raises a key that undershoots by rounding), and
/// an admissible heuristic makes a pending key a lower bound on any path
/// through it.
#[inline(never)]
fn alt_kernel<Q: MonotoneQueue>(
    b: Buffers<'_>,
    q: &mut Q,
    start: usize,
    goal: usize,
    heur: impl Fn(usize) -> f64,
) -> Option<f64> {
    let Buffers { h, width, dist, pred, touched } = b;
    let off = offsets(width);
    let h_start = heur(start);
    q.clear(h_start);
    dist[start] = 0.0;
    pred[start] = NO_PRED;
    touched.push(start as u32);
    q.push(h_start, start as u32);
    while let Some(it) = q.pop() {
        if it.key >= dist[goal].abs() {
            break;
        }
        let u = it.node as usize;
        let g = dist[u];
        if g.is_sign_negative() {
            continue; // already expanded with its current distance
        }
        dist[u] = -g;
        let hu = h[u];
        for k in 0..8 {
            let v = u.wrapping_add_signed(off[k]);
            let nd = g + (hu + h[v]) * STEP[k];
            let dv = dist[v].abs();
            if nd < dv {
                if dv == f64::INFINITY {
                    touched.push(v as u32);
                }
                dist[v] = nd;
                pred[v] = k as u8;
                q.push(nd + heur(v), v as u32);
            }
        }
    }
    let d = dist[goal].abs();
    d.is_finite().then_some(d)
}

/// The landmark lower bound on the cost from every cell to `goal`, as the
/// ALT kernel uses it: `max_l |D_l(goal) − D_l(v)|`, shrunk by a relative
/// `1e-12` and by [`Landmarks::margin`] (so rounding in the fields cannot
/// make it exceed the true distance), never below 0.
const ALT_SHRINK: f64 = 1.0 - 1e-12;

/// The queue an A* search uses: with `Bucket`, Dial buckets of `width` when
/// a ring covering pending keys spanning `span` fits (configured in `ws`),
/// else the radix heap; other kinds as asked.
fn astar_queue(ws: &mut Workspace, kind: QueueKind, width: f64, span: f64, cells: usize) -> QueueKind {
    match (kind, buckets_needed(width, span, cells)) {
        (QueueKind::Bucket, Some(n)) => {
            ws.bucket.configure(width, n);
            QueueKind::Bucket
        }
        (QueueKind::Bucket, None) => QueueKind::Radix,
        (k, _) => k,
    }
}

/// Optimal single-pair plan by A* with landmark lower bounds (ALT); cells
/// must be inside and `lm` must have the grid's shape and lower-bound its
/// costs. With the bucket queue it runs [`astar_bucket_kernel`] (buckets of
/// width `min_cost`, the bound cached per touched cell) when one ring
/// suffices, else the radix heap; the radix and binary heaps run
/// [`alt_kernel`]. (Coarser buckets would stay exact — the kernel is
/// label-correcting — but measured: on the bench's hidden cost, range 1e7,
/// buckets of `span / 16384` made a search re-expand cells so often that it
/// took 1.3 s instead of 11 ms.)
pub(crate) fn alt_pair(
    pool: &WorkspacePool,
    cost: &CostGrid,
    kind: QueueKind,
    lm: &Landmarks,
    s: Cell,
    g: Cell,
) -> (Vec<Cell>, f64) {
    debug_assert_eq!(lm.shape(), cost.shape());
    let p = cost.padded_half();
    let (start, goal) = (p.index(s), p.index(g));
    let margin = lm.margin();
    pool.with(cost.shape(), |ws| {
        ws.reset();
        ws.dirty = Dirty::Touched;
        // Pending keys span at most the largest edge plus the bound's largest
        // change over an edge (at most a base edge, so at most the largest edge).
        let (width, span) = (cost.min_cost(), 2.0 * SQRT2 * cost.max_cost());
        let kind = astar_queue(ws, kind, width, span, cost.shape().len());
        if ws.hbuf.len() != ws.dist.len() {
            ws.hbuf.clear();
            ws.hbuf.resize(ws.dist.len(), 0.0);
        }
        let Workspace { dist, pred, touched, bucket, radix, binary, hbuf, .. } = &mut *ws;
        let b = Buffers { h: &p.half, width: p.width, dist, pred, touched };
        macro_rules! run {
            ($t:expr) => {{
                let t = $t;
                let at_goal = t[goal];
                let heur = |v: usize| (t[v].gap(&at_goal) * ALT_SHRINK - margin).max(0.0);
                match kind {
                    QueueKind::Bucket => astar_bucket_kernel::<true>(b, bucket, start, goal, |v, _, _| heur(v), hbuf),
                    QueueKind::Binary => alt_kernel(b, binary, start, goal, heur),
                    QueueKind::Radix => alt_kernel(b, radix, start, goal, heur),
                }
            }};
        }
        let found = match lm.table() {
            LandmarkTable::Four(t) => run!(t),
            LandmarkTable::Eight(t) => run!(t),
        };
        let c = found.expect("every cell of a cost grid is reachable");
        (trace(ws, p, start, goal), c)
    })
}

/// The queue to use on `cost` for `kind`, with the bucket queue configured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Chosen {
    /// Dial buckets of width `min_cost`.
    Bucket,
    /// Two nested rings of Dial buckets.
    TwoLevel,
    /// The radix heap.
    Radix,
    /// The binary heap.
    Binary,
}

/// The bucket ring a Dijkstra search on `cost` uses (`None`: radix heap).
pub(crate) fn dijkstra_ring(cost: &CostGrid) -> Option<Ring> {
    ring_for(cost.min_cost(), SQRT2 * cost.max_cost(), cost.shape().len())
}

/// Which kernel a Dijkstra search on `cost` with `kind` runs, and the ring
/// to configure for the bucket kernels.
pub(crate) fn chosen(cost: &CostGrid, kind: QueueKind) -> (Chosen, Option<Ring>) {
    match kind {
        QueueKind::Bucket => match dijkstra_ring(cost) {
            Some(ring) if ring.shift > 0 => (Chosen::TwoLevel, Some(ring)),
            Some(ring) => (Chosen::Bucket, Some(ring)),
            None => (Chosen::Radix, None),
        },
        QueueKind::Radix => (Chosen::Radix, None),
        QueueKind::Binary => (Chosen::Binary, None),
    }
}

/// Configures the workspace's bucket queue for a Dijkstra search on `cost`
/// and says which kernel to run.
fn choose(ws: &mut Workspace, cost: &CostGrid, kind: QueueKind) -> Chosen {
    let (which, ring) = chosen(cost, kind);
    if let Some(ring) = ring {
        ws.bucket.configure_ring(ring);
    }
    which
}

/// Runs a Dijkstra search in `ws` with the chosen queue.
fn run_dijkstra<S: Stop, const TRACK: bool>(
    ws: &mut Workspace,
    p: &PaddedHalfCost,
    which: Chosen,
    start: usize,
    stop: &mut S,
) -> Option<usize> {
    let Workspace { dist, pred, touched, bucket, radix, binary, .. } = ws;
    let b = Buffers { h: &p.half, width: p.width, dist, pred, touched };
    match which {
        Chosen::Bucket => dijkstra_bucket_kernel::<Dial<'_>, S, TRACK>(b, bucket, start, stop),
        Chosen::TwoLevel => dijkstra_bucket_kernel::<TwoLevel<'_>, S, TRACK>(b, bucket, start, stop),
        Chosen::Radix => dijkstra_kernel::<_, S, TRACK>(b, radix, start, stop),
        Chosen::Binary => dijkstra_kernel::<_, S, TRACK>(b, binary, start, stop),
    }
}

/// The path from `start` to `goal` (padded indices) along predecessor codes.
fn trace(ws: &Workspace, p: &PaddedHalfCost, start: usize, goal: usize) -> Vec<Cell> {
    let off = offsets(p.width);
    let mut path = vec![p.cell(goal)];
    let mut v = goal;
    while v != start {
        let k = ws.pred[v] as usize;
        v = v.wrapping_add_signed(-off[k]);
        path.push(p.cell(v));
    }
    path.reverse();
    path
}

/// Optimal single-pair plan by Dijkstra with early stop; cells must be inside.
pub(crate) fn dijkstra_pair(
    pool: &WorkspacePool,
    cost: &CostGrid,
    kind: QueueKind,
    s: Cell,
    g: Cell,
) -> (Vec<Cell>, f64) {
    let p = cost.padded_half();
    let (start, goal) = (p.index(s), p.index(g));
    pool.with(cost.shape(), |ws| {
        ws.reset();
        ws.dirty = Dirty::Touched;
        let which = choose(ws, cost, kind);
        let hit = run_dijkstra::<_, true>(ws, p, which, start, &mut AtGoal(goal));
        debug_assert_eq!(hit, Some(goal), "every cell of a cost grid is reachable");
        (trace(ws, p, start, goal), ws.dist[goal])
    })
}

/// Optimal single-pair plan by A*; cells must be inside.
pub(crate) fn astar_pair(pool: &WorkspacePool, cost: &CostGrid, kind: QueueKind, s: Cell, g: Cell) -> (Vec<Cell>, f64) {
    let p = cost.padded_half();
    let (start, goal) = (p.index(s), p.index(g));
    let heur = Heuristic { goal_row: goal / p.width, goal_col: goal % p.width, scale: cost.min_cost() };
    pool.with(cost.shape(), |ws| {
        ws.reset();
        ws.dirty = Dirty::Touched;
        // Pending A* keys span at most max_edge + the heuristic's largest step.
        let (width, span) = (cost.min_cost(), SQRT2 * (cost.max_cost() + cost.min_cost()));
        let kind = astar_queue(ws, kind, width, span, cost.shape().len());
        let Workspace { dist, pred, touched, bucket, radix, binary, .. } = &mut *ws;
        let b = Buffers { h: &p.half, width: p.width, dist, pred, touched };
        let found = match kind {
            QueueKind::Bucket => astar_bucket_kernel::<false>(b, bucket, start, goal, |_, r, c| heur.at(r, c), &mut []),
            QueueKind::Radix => astar_kernel(b, radix, start, goal, heur),
            QueueKind::Binary => astar_kernel(b, binary, start, goal, heur),
        };
        let c = found.expect("every cell of a cost grid is reachable");
        (trace(ws, p, start, goal), c)
    })
}

/// Optimal plans from `s` to each of `goals` (all inside) by one Dijkstra
/// search that stops once every goal is settled. Result `i` is for `goals[i]`.
pub(crate) fn dijkstra_multi(
    pool: &WorkspacePool,
    cost: &CostGrid,
    kind: QueueKind,
    s: Cell,
    goals: &[Cell],
) -> Vec<(Vec<Cell>, f64)> {
    let p = cost.padded_half();
    let start = p.index(s);
    pool.with(cost.shape(), |ws| {
        ws.reset();
        ws.dirty = Dirty::Touched;
        let mut remaining = 0;
        for g in goals {
            let i = p.index(*g);
            let b = 1u64 << (i % 64);
            if ws.marks[i / 64] & b == 0 {
                ws.marks[i / 64] |= b;
                remaining += 1;
            }
        }
        let which = choose(ws, cost, kind);
        let mut marks = std::mem::take(&mut ws.marks);
        let mut stop = AllGoals { marks: &mut marks, remaining };
        run_dijkstra::<_, true>(ws, p, which, start, &mut stop);
        // Leave the marks all-zero for the next query (they are if every goal settled).
        if stop.remaining > 0 {
            marks.fill(0);
        }
        ws.marks = marks;
        goals
            .iter()
            .map(|g| {
                let i = p.index(*g);
                (trace(ws, p, start, i), ws.dist[i])
            })
            .collect()
    })
}

/// One-to-all Dijkstra from `s` into `field` (its shape must be `cost`'s).
pub(crate) fn dijkstra_all_into(
    pool: &WorkspacePool,
    cost: &CostGrid,
    kind: QueueKind,
    s: Cell,
    field: &mut DistanceField,
) {
    let shape = cost.shape();
    let (dist_out, pred_out, start_out) = field.parts_mut();
    *start_out = s;
    dist_out.resize(shape.len(), f64::INFINITY);
    pred_out.resize(shape.len(), NO_PRED);
    if !shape.contains(s) {
        dist_out.fill(f64::INFINITY);
        pred_out.fill(NO_PRED);
        return;
    }
    let p = cost.padded_half();
    let start = p.index(s);
    pool.with(shape, |ws| {
        ws.reset();
        ws.dirty = Dirty::All;
        let which = choose(ws, cost, kind);
        run_dijkstra::<_, false>(ws, p, which, start, &mut Never);
        // Every cell of a cost grid is reachable, so every non-start cell's
        // predecessor was written by this search.
        for r in 0..shape.rows {
            let base = (r + 1) * p.width + 1;
            let row = r * shape.cols..(r + 1) * shape.cols;
            dist_out[row.clone()].copy_from_slice(&ws.dist[base..base + shape.cols]);
            pred_out[row].copy_from_slice(&ws.pred[base..base + shape.cols]);
        }
        pred_out[shape.index(s)] = NO_PRED;
    });
}

/// A field of `shape` with nothing reached (all `+inf`, no predecessors).
pub fn unreached_field(shape: Shape, start: Cell) -> DistanceField {
    DistanceField::from_parts(shape, start, vec![f64::INFINITY; shape.len()], vec![NO_PRED; shape.len()])
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_nav::planner::Planner;
    use alfd_nav::test_utils::SimpleDijkstra;
    use rand::{Rng, SeedableRng};

    fn grid(rows: usize, cols: usize, seed: u64, costs: &[f64]) -> CostGrid {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let v = (0..rows * cols).map(|_| costs[rng.gen_range(0..costs.len())]).collect();
        CostGrid::new(Shape::new(rows, cols), v).unwrap()
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
    }

    #[test]
    fn too_small_rings_grow_and_stay_exact() {
        let g = grid(20, 25, 1, &[0.5, 3.0, 40.0, 90.0]);
        let p = g.padded_half();
        let s = Cell::new(3, 4);
        let reference = SimpleDijkstra.distances(&g, s);
        let mut ws = Workspace::new(g.shape());
        // A ring of 2 buckets where ~2 * 90 / 0.5 are needed: both kernels must grow it.
        ws.bucket.configure(g.min_cost(), 2);
        run_dijkstra::<_, false>(&mut ws, p, Chosen::Bucket, p.index(s), &mut Never);
        assert!(ws.bucket.mask > 1);
        for i in 0..g.shape().len() {
            let c = g.shape().cell(i);
            assert!(close(ws.dist[p.index(c)], reference.cost_to(c)));
        }
        ws.dirty = Dirty::All;
        ws.reset();
        ws.bucket.configure(g.min_cost(), 2);
        let goal = Cell::new(19, 0);
        let heur =
            Heuristic { goal_row: p.index(goal) / p.width, goal_col: p.index(goal) % p.width, scale: g.min_cost() };
        let Workspace { dist, pred, touched, bucket, .. } = &mut ws;
        let b = Buffers { h: &p.half, width: p.width, dist, pred, touched };
        let c = astar_bucket_kernel::<false>(b, bucket, p.index(s), p.index(goal), |_, r, c| heur.at(r, c), &mut [])
            .unwrap();
        assert!(ws.bucket.mask > 1);
        assert!(close(c, reference.cost_to(goal)));
    }

    #[test]
    fn two_level_queue_is_exact_and_its_coarse_ring_grows() {
        let g = grid(30, 41, 9, &[3e-4, 0.01, 1.0, 50.0, 2900.0]);
        let p = g.padded_half();
        assert!(dijkstra_ring(&g).is_some_and(|r| r.shift > 0), "a 1e7 cost range needs two levels");
        let s = Cell::new(17, 5);
        let reference = SimpleDijkstra.distances(&g, s);
        let mut ws = Workspace::new(g.shape());
        for ring in [dijkstra_ring(&g).unwrap(), Ring { width: g.min_cost(), buckets: 2, shift: 3 }] {
            ws.dirty = Dirty::All;
            ws.reset();
            ws.bucket.configure_ring(ring);
            run_dijkstra::<_, false>(&mut ws, p, Chosen::TwoLevel, p.index(s), &mut Never);
            for i in 0..g.shape().len() {
                let c = g.shape().cell(i);
                assert!(close(ws.dist[p.index(c)], reference.cost_to(c)), "{ring:?} at {c:?}");
            }
        }
        assert!(ws.bucket.mask > 1, "the 2-bucket coarse ring must have grown");
    }

    #[test]
    fn heuristic_is_octile_times_scale() {
        let h = Heuristic { goal_row: 5, goal_col: 5, scale: 2.0 };
        assert!((h.at(2, 1) - 2.0 * Cell::new(2, 1).octile(Cell::new(5, 5))).abs() < 1e-12);
        assert_eq!(h.at(5, 5), 0.0);
    }

    #[test]
    fn astar_is_exact_with_many_zero_reduced_costs() {
        // Mostly minimum-cost cells: many edges with reduced cost 0 and many
        // equal keys, the hard case for the bucket A* (re-expansions).
        for (seed, costs) in [(2, &[1.0, 1.0, 1.0, 2.0][..]), (3, &[0.1, 0.1, 5.0][..]), (4, &[1.0][..])] {
            let g = grid(40, 40, seed, costs);
            let pool = WorkspacePool::default();
            let s = Cell::new(39, 3);
            let reference = SimpleDijkstra.distances(&g, s);
            for i in (0..1600).step_by(7) {
                let goal = g.shape().cell(i);
                for kind in [QueueKind::Bucket, QueueKind::Radix, QueueKind::Binary] {
                    let (path, c) = astar_pair(&pool, &g, kind, s, goal);
                    assert!(
                        close(c, reference.cost_to(goal)),
                        "{kind:?} to {goal:?}: {c} vs {}",
                        reference.cost_to(goal)
                    );
                    assert!(close(g.path_cost(&path), c));
                }
            }
        }
    }
}
