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

/// Widens the ring so that bucket `need` fits ahead of `cur`; returns the new mask.
#[cold]
#[inline(never)]
pub(crate) fn grow_ring(buckets: &mut Vec<Vec<Item>>, mask: u64, inv: f64, cur: u64, need: u64) -> u64 {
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
        buckets[(bucket_index(it.key, inv).max(cur) & mask) as usize].push(it);
    }
    mask
}

/// Circular bucket queue (Dial's algorithm with bucket width `w`).
///
/// Bucket `b` holds the keys with `round(key / w) = b`. When `w` is at most
/// the smallest edge cost, relaxing a node of the current bucket cannot
/// strictly improve a key in that same bucket, so every entry of the lowest
/// non-empty bucket is already final and they may be settled in any (here
/// LIFO) order: the distances are exactly Dijkstra's. Keys pending at once
/// span at most the largest edge cost, so `⌈max_edge / w⌉ + 2` buckets
/// suffice; the ring grows if an entry ever lands beyond it.
///
/// The Dijkstra and A* kernels in `search.rs` drive the ring directly.
#[derive(Debug, Default)]
pub(crate) struct BucketQueue {
    /// The ring; only the first `mask + 1` buckets are in use.
    pub buckets: Vec<Vec<Item>>,
    /// Ring size − 1 (a power of two − 1).
    pub mask: u64,
    /// 1 / bucket width.
    pub inv_width: f64,
    /// Entries left in the ring and the heap (the kernels set it on exit).
    pub len: usize,
    /// Exact-order heap for the current bucket when the ring is *coarse*
    /// (width above the smallest edge cost); ties by node index.
    pub heap: BinaryHeap<Reverse<(u64, u32)>>,
}

/// Largest ring the bucket queues are used with; wider cost ranges use a
/// coarse ring (see [`ring_for`]) or the radix heap.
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

/// Layout of a bucket ring for one Dijkstra search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Ring {
    /// Bucket width.
    pub width: f64,
    /// Number of buckets (a power of two).
    pub buckets: usize,
    /// True when `width` exceeds the smallest edge cost: the current bucket
    /// is then drained through an exact heap.
    pub coarse: bool,
}

/// Pending keys of a coarse ring span at most this many buckets.
pub(crate) const COARSE_BUCKETS: usize = 1 << 12;

/// The ring for a Dijkstra search whose edges cost at least `min_edge` and
/// whose pending keys span at most `span`, on `cells` cells: Dial buckets of
/// width `min_edge` when at most [`MAX_BUCKETS`] are needed, otherwise
/// [`COARSE_BUCKETS`] buckets of width `span / (COARSE_BUCKETS - 4)` with
/// an exact heap for the current bucket. `None` when neither fits (a span
/// that is not finite, or keys beyond the exact range of [`bucket_index`]).
pub(crate) fn ring_for(min_edge: f64, span: f64, cells: usize) -> Option<Ring> {
    if let Some(n) = buckets_needed(min_edge, span, cells) {
        return Some(Ring { width: min_edge, buckets: n, coarse: false });
    }
    let width = span / (COARSE_BUCKETS - 4) as f64;
    let n = buckets_needed(width, span, cells)?;
    Some(Ring { width, buckets: n, coarse: true })
}

/// Prepares an empty ring of `n` (a power of two) buckets of width `width`.
fn configure_ring(buckets: &mut Vec<Vec<Item>>, mask: &mut u64, inv_width: &mut f64, width: f64, n: usize) {
    debug_assert!(n.is_power_of_two());
    if buckets.len() < n {
        buckets.resize_with(n, Vec::new);
    }
    // Spare buckets keep their allocations; only the first `n` are indexed.
    *mask = n as u64 - 1;
    *inv_width = 1.0 / width;
}

impl BucketQueue {
    /// Empties every bucket (cheap when the last search left none behind).
    pub fn clear(&mut self) {
        if self.len > 0 {
            self.buckets.iter_mut().for_each(Vec::clear);
            self.heap.clear();
        }
        self.len = 0;
    }

    /// Prepares an empty ring of `n` (a power of two) buckets of width `width`.
    pub fn configure(&mut self, width: f64, n: usize) {
        self.clear();
        configure_ring(&mut self.buckets, &mut self.mask, &mut self.inv_width, width, n);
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
