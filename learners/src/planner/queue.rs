//! Monotone priority queues for the grid searches.
//!
//! All three are *exact*: they return entries in non-decreasing key order
//! (the bucket queue in non-decreasing order of `⌊key / width⌋`, which is
//! all Dijkstra needs when the width is at most the smallest edge cost; see
//! [`BucketQueue`]). Ties are broken by a fixed rule (insertion order or
//! node index), never by threads or timing, so searches are deterministic.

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
    /// Empties the queue, keeping its allocations.
    fn clear(&mut self);
    /// Adds an entry.
    fn push(&mut self, key: f64, node: u32);
    /// Removes an entry of smallest key (bucket: smallest bucket).
    fn pop(&mut self) -> Option<Item>;
}

/// Circular bucket queue (Dial's algorithm with bucket width `w`) for keys
/// that start at 0 after [`MonotoneQueue::clear`].
///
/// Bucket `b` holds keys in `[b·w, (b+1)·w)`. When `w` is at most the
/// smallest edge cost, relaxing a node of the current bucket can only
/// produce keys in later buckets, so every entry of the lowest non-empty
/// bucket is already final and they may be settled in any (here LIFO)
/// order: the distances are exactly Dijkstra's. Keys pending at once span
/// at most the largest edge cost, so `⌈max_edge / w⌉ + 2` buckets suffice;
/// the ring grows if an entry ever lands beyond it.
#[derive(Debug, Default)]
pub(crate) struct BucketQueue {
    buckets: Vec<Vec<Item>>,
    mask: u64,
    inv_width: f64,
    cur: u64,
    len: usize,
}

/// Largest ring the bucket queue is used with; wider cost ranges use the radix heap.
pub(crate) const MAX_BUCKETS: usize = 1 << 16;

impl BucketQueue {
    /// Number of buckets needed for bucket width `width` and largest edge
    /// cost `max_edge`, or `None` if that exceeds [`MAX_BUCKETS`].
    pub fn buckets_needed(width: f64, max_edge: f64) -> Option<usize> {
        let span = max_edge / width * (1.0 + 1e-9);
        if !(span.is_finite() && span >= 0.0) || span > (MAX_BUCKETS - 3) as f64 {
            return None;
        }
        Some((span.ceil() as usize + 2).next_power_of_two())
    }

    /// Prepares an empty ring of `n` (a power of two) buckets of width `width`.
    pub fn configure(&mut self, width: f64, n: usize) {
        debug_assert!(n.is_power_of_two());
        self.clear();
        if self.buckets.len() < n {
            self.buckets.resize_with(n, Vec::new);
        }
        // Keep spare buckets' allocations, but only index the first `n`.
        self.mask = n as u64 - 1;
        self.inv_width = 1.0 / width;
    }

    #[inline]
    fn bucket_of(&self, key: f64) -> u64 {
        // Saturating float-to-int; `key * inv_width` is monotone in `key`,
        // so a pushed key never maps below the bucket of the key just popped.
        (key * self.inv_width) as u64
    }

    #[cold]
    fn grow(&mut self, need: u64) {
        let n = ((need + 1).next_power_of_two() as usize).max(2 * (self.mask as usize + 1));
        let old = (self.mask + 1) as usize;
        let mut items = Vec::with_capacity(self.len);
        for b in &mut self.buckets[..old] {
            items.append(b);
        }
        if self.buckets.len() < n {
            self.buckets.resize_with(n, Vec::new);
        }
        self.mask = n as u64 - 1;
        for it in items {
            let b = self.bucket_of(it.key);
            self.buckets[(b & self.mask) as usize].push(it);
        }
    }
}

impl MonotoneQueue for BucketQueue {
    fn clear(&mut self) {
        if self.len > 0 {
            for b in &mut self.buckets {
                b.clear();
            }
        }
        self.len = 0;
        self.cur = 0;
    }

    #[inline]
    fn push(&mut self, key: f64, node: u32) {
        let b = self.bucket_of(key);
        debug_assert!(b >= self.cur, "bucket queue used non-monotonically");
        let off = b.saturating_sub(self.cur);
        if off > self.mask {
            self.grow(off);
        }
        self.buckets[(b & self.mask) as usize].push(Item { key, node });
        self.len += 1;
    }

    #[inline]
    fn pop(&mut self) -> Option<Item> {
        if self.len == 0 {
            return None;
        }
        loop {
            if let Some(it) = self.buckets[(self.cur & self.mask) as usize].pop() {
                self.len -= 1;
                return Some(it);
            }
            self.cur += 1;
        }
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
    fn clear(&mut self) {
        for b in &mut self.buckets {
            b.clear();
        }
        self.nonempty = 0;
        self.last = 0;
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
    fn clear(&mut self) {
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
        q.clear();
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
    fn bucket_queue_pops_in_bucket_order_and_grows() {
        let mut q = BucketQueue::default();
        // Width 1 and a ring far too small for keys 50 apart: the ring must grow.
        q.configure(1.0, 2);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let mut last = 0u64;
        q.push(0.0, 0);
        let mut pending = 1;
        let mut pushed = 0;
        while let Some(it) = q.pop() {
            pending -= 1;
            let b = it.key as u64;
            assert!(b >= last, "bucket {b} after {last}");
            last = b;
            if pushed < 2000 {
                for _ in 0..3 {
                    q.push(it.key + rng.gen_range(1.0..50.0), 1);
                    pushed += 1;
                    pending += 1;
                }
            }
        }
        assert_eq!(pending, 0);
        assert!(BucketQueue::buckets_needed(1.0, 141.5).is_some_and(|n| n >= 143 && n.is_power_of_two()));
        assert!(BucketQueue::buckets_needed(1e-9, 1.0).is_none());
        assert!(BucketQueue::buckets_needed(1.0, f64::NAN).is_none());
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
