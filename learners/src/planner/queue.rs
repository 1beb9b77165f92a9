//! Monotone priority queues for the grid searches.
//!
//! The radix and binary heaps return entries in exact non-decreasing key
//! order. The bucket ring orders them by `round(key / width)` only, which is
//! all Dijkstra needs when the width is at most the smallest edge cost (see
//! [`BucketQueue`]); the kernels in `search.rs` drive it directly. Ties are
//! broken by a fixed rule (insertion order or node index), never by threads
//! or timing, so searches are deterministic.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// One queue entry: a tentative key and the padded cell index it belongs to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Item {
    pub key: f64,
    pub node: u32,
}

/// What a search needs from its priority queue. Keys are finite and `>= 0`
/// and never smaller than the last popped key (monotone use).
pub(crate) trait MonotoneQueue {
    /// Empties the queue, keeping its allocations; no key below `origin`
    /// (up to rounding) will be pushed until the next `clear`.
    fn clear(&mut self, origin: f64);
    /// Adds an entry.
    fn push(&mut self, key: f64, node: u32);
    /// Removes an entry of smallest key (bucket: smallest bucket).
    fn pop(&mut self) -> Option<Item>;
}

/// `2^52`: adding it to `x` in `[0, 2^52)` leaves `round(x)` in the low mantissa bits.
const ROUND_MAGIC: f64 = 4_503_599_627_370_496.0;

/// Bucket index `round(key · inv_width)`, for `0 <= key · inv_width < 2^52`.
///
/// Monotone in `key` (both the product and the addition round monotonically),
/// which is all the bucket queue needs; cheaper than a saturating `as u64`.
#[inline(always)]
pub(crate) fn bucket_index(key: f64, inv_width: f64) -> u64 {
    (key * inv_width + ROUND_MAGIC).to_bits() - ROUND_MAGIC.to_bits()
}

/// Widens the ring so that bucket `need` fits ahead of `cur`; returns the new
/// mask. Ring buckets are `bucket_index(key) >> shift` (0 for a plain ring).
#[cold]
#[inline(never)]
pub(crate) fn grow_ring(buckets: &mut Vec<Vec<Item>>, mask: u64, inv: f64, cur: u64, need: u64, shift: u32) -> u64 {
    let n = ((need - cur + 1).next_power_of_two() as usize).max(2 * (mask as usize + 1));
    let mut items = Vec::new();
    for b in &mut buckets[..=mask as usize] {
        items.append(b);
    }
    if buckets.len() < n {
        buckets.resize_with(n, Vec::new);
    }
    let mask = n as u64 - 1;
    for it in items {
        // `max(cur)`: an A* key may undershoot the current bucket by rounding.
        buckets[((bucket_index(it.key, inv) >> shift).max(cur) & mask) as usize].push(it);
    }
    mask
}

/// Circular bucket queue (Dial's algorithm with bucket width `w`), used as
/// one ring ([`Dial`]) or as two nested rings ([`TwoLevel`]).
///
/// Bucket `b` holds the keys with `round(key / w) = b`. When `w` is at most
/// the smallest edge cost, relaxing a node of the current bucket cannot
/// strictly improve a key in that same bucket, so every entry of the lowest
/// non-empty bucket is already final and they may be settled in any (here
/// LIFO) order: the distances are exactly Dijkstra's. Keys pending at once
/// span at most the largest edge cost, so `⌈max_edge / w⌉ + 2` buckets
/// suffice; the ring grows if an entry ever lands beyond it.
///
/// The kernels in `search.rs` and `bidir.rs` drive it through [`Buckets`]
/// (Dijkstra) or directly (A*).
#[derive(Debug, Default)]
pub(crate) struct BucketQueue {
    /// The ring (the coarse ring of a two-level queue); only the first
    /// `mask + 1` buckets are in use.
    pub buckets: Vec<Vec<Item>>,
    /// Ring size − 1 (a power of two − 1).
    pub mask: u64,
    /// 1 / bucket width (the fine width of a two-level queue).
    pub inv_width: f64,
    /// Entries left in the rings (the kernels set it on exit).
    pub len: usize,
    /// The fine ring of a two-level queue: `2^shift` buckets.
    fine: Vec<Vec<Item>>,
    /// log2 of the fine buckets per coarse bucket; 0 for a single ring.
    shift: u32,
}

/// Largest ring used; wider cost ranges use two levels or the radix heap.
pub(crate) const MAX_BUCKETS: usize = 1 << 16;

/// Number of buckets needed for bucket width `width` and a pending-key span
/// of `span` on a grid of `cells` cells, or `None` when that exceeds
/// [`MAX_BUCKETS`] or keys could leave the exact range of [`bucket_index`].
pub(crate) fn buckets_needed(width: f64, span: f64, cells: usize) -> Option<usize> {
    let n = span / width * (1.0 + 1e-9);
    if !(n.is_finite() && n >= 0.0) || n > (MAX_BUCKETS - 3) as f64 {
        return None;
    }
    // Every key is a path cost: at most `cells` edges, each below `span`,
    // so `key / width < cells · n`; keep that far below 2^52.
    if (cells as f64 + 1.0) * (n + 1.0) >= ROUND_MAGIC / 4.0 {
        return None;
    }
    Some((n.ceil() as usize + 2).next_power_of_two())
}

/// Layout of the bucket queue for one Dijkstra search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Ring {
    /// Bucket width (of the fine buckets, for two levels): at most the
    /// smallest edge cost.
    pub width: f64,
    /// Number of (coarse) ring buckets, a power of two.
    pub buckets: usize,
    /// 0 for one ring; else each coarse bucket spans `2^shift` fine ones.
    pub shift: u32,
}

/// Largest single ring before two levels are used.
pub(crate) const DIAL_MAX: usize = 1 << 16;

/// The queue for a Dijkstra search whose edges cost at least `min_edge` and
/// whose pending keys span at most `span`, on `cells` cells: one ring of
/// Dial buckets of width `min_edge` when at most [`DIAL_MAX`] are needed,
/// else two levels of about `√(span / min_edge)` buckets each. `None` when
/// even that exceeds [`MAX_BUCKETS`] per level, or keys would leave the
/// exact range of [`bucket_index`] (then the radix heap is used).
pub(crate) fn ring_for(min_edge: f64, span: f64, cells: usize) -> Option<Ring> {
    let n = span / min_edge * (1.0 + 1e-9);
    if !(n.is_finite() && n >= 0.0) || (cells as f64 + 1.0) * (n + 1.0) >= ROUND_MAGIC / 4.0 {
        return None;
    }
    if n <= (DIAL_MAX - 3) as f64 {
        return Some(Ring { width: min_edge, buckets: (n.ceil() as usize + 2).next_power_of_two(), shift: 0 });
    }
    let shift = (n.sqrt().log2().ceil() as u32).clamp(1, MAX_BUCKETS.trailing_zeros());
    let coarse = (n / f64::from(1u32 << shift)).ceil() as usize + 3;
    (coarse <= MAX_BUCKETS).then(|| Ring { width: min_edge, buckets: coarse.next_power_of_two(), shift })
}

impl BucketQueue {
    /// Empties every bucket (cheap when the last search left none behind).
    pub fn clear(&mut self) {
        if self.len > 0 {
            self.buckets.iter_mut().for_each(Vec::clear);
            self.fine.iter_mut().for_each(Vec::clear);
        }
        self.len = 0;
    }

    /// Prepares an empty single ring of `n` (a power of two) buckets of width `width`.
    pub fn configure(&mut self, width: f64, n: usize) {
        self.configure_ring(Ring { width, buckets: n, shift: 0 });
    }

    /// Prepares an empty queue laid out as `ring`.
    pub fn configure_ring(&mut self, ring: Ring) {
        debug_assert!(ring.buckets.is_power_of_two());
        self.clear();
        // Spare buckets keep their allocations; only the first `n` are indexed.
        if self.buckets.len() < ring.buckets {
            self.buckets.resize_with(ring.buckets, Vec::new);
        }
        if ring.shift > 0 && self.fine.len() < 1 << ring.shift {
            self.fine.resize_with(1 << ring.shift, Vec::new);
        }
        self.mask = ring.buckets as u64 - 1;
        self.inv_width = 1.0 / ring.width;
        self.shift = ring.shift;
    }
}

/// A bucket queue as the Dijkstra kernels drive it: entries are pushed at
/// or after the current bucket, popped from the current bucket only, and
/// the current bucket moves forward when it is exhausted.
///
/// Kernels open the queue themselves ([`Buckets::open`]) so that its state
/// is a local they can keep in registers.
pub(crate) trait Buckets<'a>: Sized {
    /// An empty queue on `q` (configured for this kind), at key 0.
    fn open(q: &'a mut BucketQueue) -> Self;
    /// Adds an entry (its bucket is at or after the current one).
    fn push(&mut self, key: f64, node: u32);
    /// Removes an entry of the current bucket, if any is left.
    fn pop_current(&mut self) -> Option<Item>;
    /// Moves to a later bucket that may hold entries (every bucket skipped
    /// is empty); false when no entry is pending at all.
    fn advance(&mut self) -> bool;
    /// Entries pending (stale ones included).
    fn pending(&self) -> usize;
    /// A lower bound on every pending key once the current bucket is the
    /// lowest that may hold one: half a bucket below its lower edge.
    fn floor(&self) -> f64;
    /// Writes the state back into the [`BucketQueue`] it came from.
    fn finish(self);
}

/// [`BucketQueue`] as one ring of Dial buckets.
pub(crate) struct Dial<'a> {
    buckets: &'a mut Vec<Vec<Item>>,
    mask: u64,
    inv: f64,
    cur: u64,
    pending: usize,
    mask_out: &'a mut u64,
    len_out: &'a mut usize,
}

impl<'a> Buckets<'a> for Dial<'a> {
    #[inline(always)]
    fn open(q: &'a mut BucketQueue) -> Self {
        q.clear();
        debug_assert_eq!(q.shift, 0);
        let BucketQueue { buckets, mask, inv_width, len, .. } = q;
        Self {
            buckets,
            mask: *mask,
            inv: *inv_width,
            cur: bucket_index(0.0, *inv_width),
            pending: 0,
            mask_out: mask,
            len_out: len,
        }
    }
    #[inline(always)]
    fn push(&mut self, key: f64, node: u32) {
        let b = bucket_index(key, self.inv);
        if b - self.cur > self.mask {
            self.mask = grow_ring(self.buckets, self.mask, self.inv, self.cur, b, 0);
        }
        self.buckets[(b & self.mask) as usize].push(Item { key, node });
        self.pending += 1;
    }
    #[inline(always)]
    fn pop_current(&mut self) -> Option<Item> {
        let it = self.buckets[(self.cur & self.mask) as usize].pop()?;
        self.pending -= 1;
        Some(it)
    }
    #[inline(always)]
    fn advance(&mut self) -> bool {
        if self.pending == 0 {
            return false;
        }
        self.cur += 1;
        true
    }
    #[inline(always)]
    fn pending(&self) -> usize {
        self.pending
    }
    #[inline(always)]
    fn floor(&self) -> f64 {
        (self.cur as f64 - 1.0) / self.inv
    }
    #[inline(always)]
    fn finish(self) {
        *self.mask_out = self.mask;
        *self.len_out = self.pending;
    }
}

/// [`BucketQueue`] as two nested rings, for cost ranges too wide for one:
/// fine Dial buckets (the same exact rule as [`Dial`]) for the current
/// coarse bucket only, and a coarse ring of `2^shift`-fine-bucket-wide
/// buckets for the rest. An entry is filed by its fine index `b`: into the
/// fine ring when `b >> shift` is the current coarse bucket, else into the
/// coarse ring; a coarse bucket is spread over the fine ring when it becomes
/// current. Every entry moves at most once, and runs of empty fine buckets
/// are skipped whole once the fine ring is empty.
pub(crate) struct TwoLevel<'a> {
    coarse: &'a mut Vec<Vec<Item>>,
    fine: &'a mut [Vec<Item>],
    cmask: u64,
    fmask: u64,
    shift: u32,
    inv: f64,
    /// Current fine bucket (absolute index).
    cur: u64,
    pending: usize,
    /// Entries in the fine ring.
    fine_pending: usize,
    mask_out: &'a mut u64,
    len_out: &'a mut usize,
}

impl<'a> Buckets<'a> for TwoLevel<'a> {
    #[inline(always)]
    fn open(q: &'a mut BucketQueue) -> Self {
        q.clear();
        debug_assert!(q.shift > 0);
        let BucketQueue { buckets, mask, inv_width, len, fine, shift } = q;
        let fmask = (1u64 << *shift) - 1;
        Self {
            coarse: buckets,
            fine: &mut fine[..=fmask as usize],
            cmask: *mask,
            fmask,
            shift: *shift,
            inv: *inv_width,
            cur: bucket_index(0.0, *inv_width),
            pending: 0,
            fine_pending: 0,
            mask_out: mask,
            len_out: len,
        }
    }
    #[inline(always)]
    fn push(&mut self, key: f64, node: u32) {
        let b = bucket_index(key, self.inv);
        let (bc, cc) = (b >> self.shift, self.cur >> self.shift);
        if bc == cc {
            self.fine[(b & self.fmask) as usize].push(Item { key, node });
            self.fine_pending += 1;
        } else {
            if bc - cc > self.cmask {
                self.cmask = grow_ring(self.coarse, self.cmask, self.inv, cc, bc, self.shift);
            }
            self.coarse[(bc & self.cmask) as usize].push(Item { key, node });
        }
        self.pending += 1;
    }
    #[inline(always)]
    fn pop_current(&mut self) -> Option<Item> {
        let it = self.fine[(self.cur & self.fmask) as usize].pop()?;
        self.pending -= 1;
        self.fine_pending -= 1;
        Some(it)
    }
    #[inline(always)]
    fn advance(&mut self) -> bool {
        if self.pending == 0 {
            return false;
        }
        if self.fine_pending > 0 {
            // The fine entries left are in later buckets of this coarse bucket.
            self.cur += 1;
            return true;
        }
        self.next_coarse();
        true
    }
    #[inline(always)]
    fn pending(&self) -> usize {
        self.pending
    }
    #[inline(always)]
    fn floor(&self) -> f64 {
        (self.cur as f64 - 1.0) / self.inv
    }
    #[inline(always)]
    fn finish(self) {
        *self.mask_out = self.cmask;
        *self.len_out = self.pending;
    }
}

impl TwoLevel<'_> {
    /// Makes the next non-empty coarse bucket current and spreads it over
    /// the (empty) fine ring. Needs an entry pending in the coarse ring.
    #[inline(never)]
    fn next_coarse(&mut self) {
        let mut bc = (self.cur >> self.shift) + 1;
        while self.coarse[(bc & self.cmask) as usize].is_empty() {
            bc += 1;
        }
        self.cur = bc << self.shift;
        let slot = (bc & self.cmask) as usize;
        let mut items = std::mem::take(&mut self.coarse[slot]);
        self.fine_pending = items.len();
        for it in items.drain(..) {
            self.fine[(bucket_index(it.key, self.inv) & self.fmask) as usize].push(it);
        }
        self.coarse[slot] = items;
    }
}

/// Monotone radix heap on the bit patterns of non-negative `f64` keys.
///
/// For finite `x, y >= 0`, `x <= y` exactly when `x.to_bits() <= y.to_bits()`,
/// so the integer radix heap (Ahuja, Mehlhorn, Orlin & Tarjan 1990) orders
/// `f64` keys exactly. Bucket `i > 0` holds keys whose highest bit differing
/// from the last popped key is bit `i - 1`; bucket 0 holds keys equal to it.
/// A key below the last popped one (A* keys can undershoot by a rounding
/// error) is raised to it, which keeps the heap valid.
#[derive(Debug)]
pub(crate) struct RadixHeap {
    buckets: [Vec<(u64, u32)>; 65],
    nonempty: u128,
    last: u64,
    len: usize,
}

impl Default for RadixHeap {
    fn default() -> Self {
        Self { buckets: std::array::from_fn(|_| Vec::new()), nonempty: 0, last: 0, len: 0 }
    }
}

impl RadixHeap {
    #[inline]
    fn bucket(x: u64) -> usize {
        (u64::BITS - x.leading_zeros()) as usize
    }

    #[inline]
    fn put(&mut self, key: u64, node: u32) {
        let b = Self::bucket(key ^ self.last);
        self.buckets[b].push((key, node));
        self.nonempty |= 1u128 << b;
    }
}

impl MonotoneQueue for RadixHeap {
    fn clear(&mut self, origin: f64) {
        for b in &mut self.buckets {
            b.clear();
        }
        self.nonempty = 0;
        self.last = origin.to_bits();
        self.len = 0;
    }

    #[inline]
    fn push(&mut self, key: f64, node: u32) {
        debug_assert!(key >= 0.0);
        let k = key.to_bits().max(self.last);
        self.put(k, node);
        self.len += 1;
    }

    #[inline]
    fn pop(&mut self) -> Option<Item> {
        if self.len == 0 {
            return None;
        }
        if self.buckets[0].is_empty() {
            // Lowest non-empty bucket; its minimum becomes the new `last`,
            // and its entries all move to lower buckets.
            let i = (self.nonempty & !1).trailing_zeros() as usize;
            let mut moved = std::mem::take(&mut self.buckets[i]);
            self.nonempty &= !(1u128 << i);
            self.last = moved.iter().map(|&(k, _)| k).min().expect("bucket marked non-empty has an entry");
            for (k, n) in moved.drain(..) {
                self.put(k, n);
            }
            self.buckets[i] = moved;
        }
        let (k, node) = self.buckets[0].pop().expect("bucket 0 holds the minimum");
        if self.buckets[0].is_empty() {
            self.nonempty &= !1;
        }
        self.len -= 1;
        Some(Item { key: f64::from_bits(k), node })
    }
}

/// A plain binary heap (for comparison); ties by smaller node index.
#[derive(Debug, Default)]
pub(crate) struct BinaryQueue {
    heap: BinaryHeap<Reverse<(u64, u32)>>,
}

impl MonotoneQueue for BinaryQueue {
    fn clear(&mut self, _origin: f64) {
        self.heap.clear();
    }
    #[inline]
    fn push(&mut self, key: f64, node: u32) {
        self.heap.push(Reverse((key.to_bits(), node)));
    }
    #[inline]
    fn pop(&mut self) -> Option<Item> {
        self.heap.pop().map(|Reverse((k, node))| Item { key: f64::from_bits(k), node })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Pushes random keys in monotone fashion (each push >= last pop) and
    /// checks the pop order against a sorted reference.
    fn drain_sorted(q: &mut impl MonotoneQueue, seed: u64) -> Vec<f64> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut last = 0.0f64;
        let mut out = Vec::new();
        q.clear(0.0);
        q.push(0.0, 0);
        let mut pending = 1usize;
        let mut node = 1u32;
        while pending > 0 {
            let it = q.pop().expect("pending entries");
            pending -= 1;
            assert!(it.key >= last, "popped {} after {}", it.key, last);
            last = it.key;
            out.push(it.key);
            if node < 2000 {
                for _ in 0..rng.gen_range(0..4) {
                    q.push(last + rng.gen_range(1.0..50.0), node);
                    node += 1;
                    pending += 1;
                }
            }
        }
        assert!(q.pop().is_none());
        out
    }

    #[test]
    fn radix_and_binary_pop_in_key_order() {
        let a = drain_sorted(&mut RadixHeap::default(), 1);
        let b = drain_sorted(&mut BinaryQueue::default(), 1);
        assert_eq!(a, b);
        assert!(a.len() > 100);
    }

    #[test]
    fn ring_sizes_and_bucket_index() {
        assert!(buckets_needed(1.0, 141.5, 1 << 20).is_some_and(|n| n >= 143 && n.is_power_of_two()));
        assert!(buckets_needed(1e-9, 1.0, 100).is_none());
        assert!(buckets_needed(1.0, f64::NAN, 100).is_none());
        assert!(buckets_needed(1.0, 1000.0, 1 << 50).is_none(), "keys would leave the exact range");
        assert_eq!(bucket_index(0.0, 1.0), 0);
        assert_eq!(bucket_index(2.4, 1.0), 2);
        assert_eq!(bucket_index(2.6, 1.0), 3);
        assert_eq!(bucket_index(1e12, 2.0), 2_000_000_000_000);
        let keys = [0.0, 0.3, 0.5, 0.7, 1.49, 1.5, 1.51, 7.0, 1e6, 1e6 + 0.2];
        assert!(keys.windows(2).all(|w| bucket_index(w[0], 3.0) <= bucket_index(w[1], 3.0)), "monotone");
    }

    #[test]
    fn radix_heap_raises_undershooting_keys() {
        let mut q = RadixHeap::default();
        q.push(10.0, 1);
        assert_eq!(q.pop().map(|i| i.key), Some(10.0));
        q.push(9.999_999_999, 2);
        q.push(12.0, 3);
        assert_eq!(q.pop(), Some(Item { key: 10.0, node: 2 }));
        assert_eq!(q.pop(), Some(Item { key: 12.0, node: 3 }));
    }
}
