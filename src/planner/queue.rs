//! Priority queues for the exact planners.
//!
//! [`RadixHeap`] is a monotone priority queue (Ahuja, Mehlhorn, Orlin, Tarjan 1990): every key
//! pushed must be ≥ the last key popped, which is exactly Dijkstra's situation (edge weights are
//! non-negative, so a relaxed label is never below the label being expanded). Keys are integers;
//! a non-negative `f64` is used through its IEEE-754 bit pattern, whose unsigned order is the
//! numeric order for all non-negative floats (including +0, subnormals and +inf).
//!
//! Why a radix heap rather than a binary heap: an item moves between buckets at most
//! `bits(key)` times and only ever towards bucket 0, so a push is O(1) (one `Vec::push`, no
//! sift-up) and a pop is amortised O(log C) with sequential, cache-friendly scans of one
//! bucket. On the 26-connected grids of the benchmark it is measured faster than
//! `std::collections::BinaryHeap` (see `src/planner/README.md`). Stale entries (a voxel pushed
//! again with a better label) are left in place and skipped by the caller ("lazy deletion").
//!
//! Bucket vectors keep their capacity across searches, so a reused
//! [`Workspace`](super::Workspace) does not reallocate.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// An unsigned integer key usable by [`RadixHeap`].
pub(crate) trait RadixKey: Copy + Ord + std::fmt::Debug {
    /// Number of buckets: bits + 1.
    const BUCKETS: usize;
    /// Low bits not distinguished by the buckets: keys within 2^SHIFT of the bucket floor share
    /// bucket 0, which is an exact binary heap. For f64 bit patterns this cuts the number of
    /// times an entry is moved between buckets (each mantissa bit is a level otherwise).
    const SHIFT: u32;
    /// The smallest key.
    const ZERO: Self;
    /// Bucket of `self` relative to the last popped key: 0 when equal, else the index of the
    /// highest differing bit plus one.
    fn bucket(self, last: Self) -> usize;
}

impl RadixKey for u64 {
    const BUCKETS: usize = 65;
    const SHIFT: u32 = 28;
    const ZERO: Self = 0;
    #[inline(always)]
    fn bucket(self, last: Self) -> usize {
        ((self ^ last) >> Self::SHIFT)
            .checked_ilog2()
            .map_or(0, |b| b as usize + 1)
    }
}

impl RadixKey for u128 {
    const BUCKETS: usize = 129;
    const SHIFT: u32 = 0;
    const ZERO: Self = 0;
    #[inline(always)]
    fn bucket(self, last: Self) -> usize {
        (128 - (self ^ last).leading_zeros()) as usize
    }
}

/// A monotone radix heap of `(key, voxel index)` entries.
#[derive(Debug)]
pub(crate) struct RadixHeap<K: RadixKey> {
    buckets: Vec<Vec<(K, u32)>>,
    /// Bucket 0: entries within 2^SHIFT of `last`, exactly ordered.
    bottom: BinaryHeap<Reverse<(K, u32)>>,
    last: K,
    len: usize,
    peak: usize,
}

impl<K: RadixKey> Default for RadixHeap<K> {
    fn default() -> Self {
        RadixHeap {
            buckets: (0..K::BUCKETS).map(|_| Vec::new()).collect(),
            bottom: BinaryHeap::new(),
            last: K::ZERO,
            len: 0,
            peak: 0,
        }
    }
}

impl<K: RadixKey> RadixHeap<K> {
    /// Empty the heap (keeping the bucket capacity) and reset the monotone floor to 0.
    pub(crate) fn clear(&mut self) {
        for b in &mut self.buckets {
            b.clear();
        }
        self.bottom.clear();
        self.last = K::ZERO;
        self.len = 0;
        self.peak = 0;
    }

    /// Push an entry. A key below the last popped one is raised to it: this only happens by an
    /// ulp or so, from rounding in an A* heuristic (see `search.rs`), never in Dijkstra.
    #[inline(always)]
    pub(crate) fn push(&mut self, key: K, item: u32) {
        let key = key.max(self.last);
        let b = key.bucket(self.last);
        if b == 0 {
            self.bottom.push(Reverse((key, item)));
        } else {
            self.buckets[b].push((key, item));
        }
        self.len += 1;
        if self.len > self.peak {
            self.peak = self.len;
        }
    }

    /// Pop an entry of minimum key.
    #[inline]
    pub(crate) fn pop(&mut self) -> Option<(K, u32)> {
        if self.len == 0 {
            return None;
        }
        if self.bottom.is_empty() {
            let i = self
                .buckets
                .iter()
                .position(|b| !b.is_empty())
                .expect("len > 0");
            let mut moved = std::mem::take(&mut self.buckets[i]);
            let min = moved.iter().map(|e| e.0).min().expect("non-empty");
            self.last = min;
            for &(k, v) in &moved {
                let b = k.bucket(min);
                debug_assert!(b < i);
                if b == 0 {
                    self.bottom.push(Reverse((k, v)));
                } else {
                    self.buckets[b].push((k, v));
                }
            }
            moved.clear();
            // Give the (now empty) allocation back so its capacity is reused.
            self.buckets[i] = moved;
        }
        self.len -= 1;
        self.bottom.pop().map(|Reverse(e)| e)
    }

    /// The item that the next `pop` will return, when it is already known without a bucket
    /// redistribution (used to prefetch its neighbourhood).
    #[inline(always)]
    pub(crate) fn peek_item(&self) -> Option<u32> {
        self.bottom.peek().map(|Reverse(e)| e.1)
    }

    /// Largest number of entries held at once since the last `clear`.
    pub(crate) fn peak(&self) -> usize {
        self.peak
    }

    /// Bytes currently reserved by the buckets.
    pub(crate) fn capacity_bytes(&self) -> usize {
        self.buckets
            .iter()
            .map(|b| b.capacity() * std::mem::size_of::<(K, u32)>())
            .sum()
    }
}

/// The frontier of a search core: a priority queue of voxel indices.
pub(crate) trait Frontier {
    /// Push voxel `item` with key `key` (an `f64` label or A* key, as bits).
    fn push(&mut self, key: u64, item: u32);
    /// Pop a voxel of minimum key (for [`BucketQueue`]: of the lowest non-empty bucket).
    fn pop(&mut self) -> Option<u32>;
    /// The item the next `pop` returns, when known cheaply (for prefetching).
    fn peek_item(&self) -> Option<u32>;
    /// An item popped a few pops from now, when known cheaply (for prefetching further ahead).
    fn peek_ahead(&self) -> Option<u32> {
        self.peek_item()
    }
    /// Whether a queued item whose key drops from `old` to `new` keeps its entry (no second
    /// push, so no stale pop later): true only where both keys would be popped in the same
    /// pass, in which the pop order does not change any label. False for the heap, whose entry
    /// must move up.
    #[inline(always)]
    fn keeps(&self, _old: u64, _new: u64) -> bool {
        false
    }
}

impl Frontier for RadixHeap<u64> {
    #[inline(always)]
    fn push(&mut self, key: u64, item: u32) {
        RadixHeap::push(self, key, item)
    }
    #[inline(always)]
    fn pop(&mut self) -> Option<u32> {
        RadixHeap::pop(self).map(|e| e.1)
    }
    #[inline(always)]
    fn peek_item(&self) -> Option<u32> {
        RadixHeap::peek_item(self)
    }
}

/// Dial's bucket queue for Dijkstra with real edge weights bounded below by `w_min > 0`.
///
/// Bucket `b` holds the labels in `[b·δ, (b+1)·δ)` with `δ = w_min / 4`. When bucket `b` is the
/// lowest non-empty one, every label in it is final: relaxing any voxel of it adds at least
/// `w_min = 4δ`, so it can only fill buckets ≥ `b + 3` (the margin of 4 absorbs the rounding of
/// `label / δ`, see [`BucketQueue::layout`]). The voxels of one bucket can therefore be settled
/// in any order, so a bucket is a plain `Vec<u32>` (push and pop O(1), no sift, no key stored):
/// the labels the search computes are bit-identical to a heap Dijkstra's (each final label is
/// the minimum of `label(u) + w(u, v)` over the same settled neighbours `u`). Live labels span at
/// most `w_max`, so `C > w_max/δ + 2` buckets used circularly suffice.
#[derive(Debug, Default)]
pub(crate) struct BucketQueue {
    buckets: Vec<Vec<u32>>,
    mask: usize,
    inv_width: f64,
    /// Absolute index of the current (lowest possibly non-empty) bucket.
    cur: usize,
    len: usize,
    peak: usize,
    /// No push since the last `reset`.
    fresh: bool,
    /// Debug builds: the bucket of the last pop (pushes must land above it).
    #[cfg(debug_assertions)]
    popped: Option<usize>,
}

/// How many pops ahead the search prefetches from a bucket.
const AHEAD: usize = 1;

/// Largest number of buckets [`BucketQueue::layout`] accepts.
const MAX_BUCKETS: usize = 1 << 16;

impl BucketQueue {
    /// `(1/δ, bucket count)` for edge weights in `[w_min, w_max]` and at most `free` voxels on a
    /// path, or `None` when the bucket queue does not apply (`w_min = 0`, a weight ratio above
    /// ~16 000, or labels so large that `label/δ` would lose integer precision: the largest
    /// label is below `free · w_max`, and `free · w_max / δ < 2^47` keeps the rounding of the
    /// bucket index far below the margin of 4 buckets).
    pub(crate) fn layout(w_min: f64, w_max: f64, free: usize) -> Option<(f64, usize)> {
        if !(w_min > 0.0 && w_max.is_finite() && w_max >= w_min) {
            return None;
        }
        let inv = 4.0 / w_min;
        let span = (w_max * inv).ceil() + 3.0;
        if !(span < MAX_BUCKETS as f64) || (free as f64 + 1.0) * w_max * inv >= 2f64.powi(47) {
            return None;
        }
        Some((inv, (span as usize).next_power_of_two()))
    }

    /// Empty the queue for a search with the given [`layout`](Self::layout), keeping capacity.
    pub(crate) fn reset(&mut self, inv_width: f64, buckets: usize) {
        debug_assert!(buckets.is_power_of_two());
        for b in &mut self.buckets {
            b.clear();
        }
        if self.buckets.len() < buckets {
            self.buckets.resize_with(buckets, Vec::new);
        }
        self.mask = buckets - 1;
        self.inv_width = inv_width;
        self.cur = 0;
        self.len = 0;
        self.peak = 0;
        self.fresh = true;
        #[cfg(debug_assertions)]
        {
            self.popped = None;
        }
    }

    /// Absolute bucket of `key`.
    #[inline(always)]
    fn bucket(&self, key: u64) -> usize {
        (f64::from_bits(key) * self.inv_width) as usize
    }

    /// The lowest non-empty bucket (absolute index), moving the current bucket up to it; `None`
    /// when the queue is empty. Every label below `lowest · δ` (up to the rounding of
    /// `label / δ`) has been popped.
    #[inline]
    pub(crate) fn lowest(&mut self) -> Option<usize> {
        if self.len == 0 {
            return None;
        }
        while self.buckets[self.cur & self.mask].is_empty() {
            self.cur += 1;
        }
        Some(self.cur)
    }

    /// Pop from the current bucket only (see [`lowest`](Self::lowest)); `None` once it is empty.
    /// Relaxations from its voxels land in later buckets, so a loop of these settles exactly
    /// one bucket.
    #[inline(always)]
    pub(crate) fn pop_current(&mut self) -> Option<u32> {
        let v = self.buckets[self.cur & self.mask].pop()?;
        self.len -= 1;
        #[cfg(debug_assertions)]
        {
            self.popped = Some(self.cur);
        }
        Some(v)
    }

    /// `1/δ`, the inverse bucket width.
    pub(crate) fn inv_width(&self) -> f64 {
        self.inv_width
    }

    /// Largest number of entries held at once since the last `reset`.
    pub(crate) fn peak(&self) -> usize {
        self.peak
    }

    /// Bytes currently reserved by the buckets.
    pub(crate) fn capacity_bytes(&self) -> usize {
        self.buckets.iter().map(|b| b.capacity() * 4).sum::<usize>()
            + self.buckets.capacity() * std::mem::size_of::<Vec<u32>>()
    }
}

impl Frontier for BucketQueue {
    #[inline(always)]
    fn push(&mut self, key: u64, item: u32) {
        let b = self.bucket(key);
        if self.fresh {
            // The first push after `reset` places the ring (A*'s first key is h(start), not 0).
            // Only then: later, an empty queue still has relaxations of the voxel being
            // expanded to come, which may land below this one.
            self.cur = b;
            self.fresh = false;
        }
        #[cfg(debug_assertions)]
        {
            assert!(
                self.popped.is_none_or(|p| b > p),
                "bucket {b} not above that of the voxel being expanded ({:?})",
                self.popped
            );
        }
        debug_assert!(b <= self.cur + self.mask, "bucket {b} beyond the ring");
        // The mask keeps the slot in range.
        self.buckets[b & self.mask].push(item);
        self.len += 1;
        self.peak = self.peak.max(self.len);
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<u32> {
        if self.len == 0 {
            return None;
        }
        loop {
            if let Some(v) = self.buckets[self.cur & self.mask].pop() {
                self.len -= 1;
                #[cfg(debug_assertions)]
                {
                    self.popped = Some(self.cur);
                }
                return Some(v);
            }
            self.cur += 1;
        }
    }

    #[inline(always)]
    fn peek_item(&self) -> Option<u32> {
        self.buckets[self.cur & self.mask].last().copied()
    }

    /// The current bucket is a stack that only shrinks while it is processed (relaxations push
    /// into later buckets), so the item `AHEAD` places below the top is popped `AHEAD` pops
    /// from now (or skipped as stale).
    #[inline(always)]
    fn peek_ahead(&self) -> Option<u32> {
        let b = &self.buckets[self.cur & self.mask];
        b.len().checked_sub(1 + AHEAD).map(|i| b[i])
    }

    /// A bucket's voxels are settled in any order (type docs), so a voxel whose key drops
    /// within its bucket keeps its entry there. On the 48 M-voxel city's corner-to-corner
    /// Dijkstra 80 % of the 29.7 M decreases of a queued label stay in their bucket: 23.9 M
    /// fewer pushes and stale pops (of 75.7 M).
    #[inline(always)]
    fn keeps(&self, old: u64, new: u64) -> bool {
        self.bucket(old) == self.bucket(new)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn radix_heap_pops_in_order(incs in proptest::collection::vec((0u64..1000, 0u8..4), 1..200)) {
            // Simulate Dijkstra: pushes are always >= the last pop.
            let mut h = RadixHeap::<u64>::default();
            let mut reference = std::collections::BinaryHeap::new();
            let mut last = 0u64;
            for (n, &(inc, pops)) in incs.iter().enumerate() {
                h.push(last + inc, n as u32);
                reference.push(std::cmp::Reverse(last + inc));
                for _ in 0..pops {
                    match (h.pop(), reference.pop()) {
                        (Some((k, _)), Some(std::cmp::Reverse(r))) => { prop_assert_eq!(k, r); prop_assert!(k >= last); last = k; }
                        (None, None) => {}
                        (a, b) => prop_assert!(false, "{:?} vs {:?}", a, b),
                    }
                }
            }
        }
    }

    /// A voxel whose key drops keeps its bucket entry only when the new key is in the same
    /// bucket (bucket_queue_equals_radix_heap in planner/tests.rs holds the search to the heap);
    /// the heap never keeps one.
    #[test]
    fn a_lowered_key_keeps_its_entry_only_within_its_bucket() {
        let mut q = BucketQueue::default();
        q.reset(4.0, 16); // δ = 0.25
        let k = |x: f64| x.to_bits();
        assert!(q.keeps(k(1.2), k(1.0))); // bucket 4 both
        assert!(!q.keeps(k(1.2), k(0.99))); // 4 → 3
        assert!(!RadixHeap::<u64>::default().keeps(k(1.2), k(1.2)));
    }

    #[test]
    fn f64_bits_are_ordered() {
        let xs = [0.0f64, 1e-300, 0.5, 1.0, 1.5, 1e10, f64::INFINITY];
        for w in xs.windows(2) {
            assert!(w[0].to_bits() < w[1].to_bits());
        }
        let mut h = RadixHeap::<u128>::default();
        for (n, k) in [5u128 << 64, 3, (3u128 << 64) | 7, 1 << 100]
            .into_iter()
            .enumerate()
        {
            h.push(k, n as u32);
        }
        let order: Vec<u32> = std::iter::from_fn(|| h.pop().map(|e| e.1)).collect();
        assert_eq!(order, vec![1, 2, 0, 3]);
    }
}
