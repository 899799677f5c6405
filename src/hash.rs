//! The hash map of the hot paths: a multiplicative (Fx-style) hasher for small integer
//! keys, several times faster than std's SipHash on them. Keys are never untrusted
//! input, and nothing iterates a map in a way that reaches the output, so results do
//! not depend on the hasher.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

#[derive(Default, Clone, Copy)]
pub struct FxHasher(u64);

const K: u64 = 0x51_7c_c1_b7_27_22_0a_95;

impl FxHasher {
    #[inline]
    fn add(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(K);
    }
}

impl Hasher for FxHasher {
    #[inline]
    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            let mut w = [0u8; 8];
            w.copy_from_slice(c);
            self.add(u64::from_le_bytes(w));
        }
        for &b in chunks.remainder() {
            self.add(b as u64);
        }
    }
    #[inline]
    fn write_u32(&mut self, i: u32) {
        self.add(i as u64);
    }
    #[inline]
    fn write_u64(&mut self, i: u64) {
        self.add(i);
    }
    #[inline]
    fn write_usize(&mut self, i: usize) {
        self.add(i as u64);
    }
    #[inline]
    fn finish(&self) -> u64 {
        // The multiplications carry low bits up only; hashbrown picks buckets by the low
        // bits, so bring the well-mixed high bits down.
        self.0.rotate_left(26)
    }
}

pub type FxMap<K, V> = HashMap<K, V, BuildHasherDefault<FxHasher>>;

/// A hash of a list of numbers by their values: two lists equal by `==` hash alike
/// (`0.0` and `-0.0` included), so it picks the bucket in which [`FirstEqual`] compares.
pub fn hash_f64s(xs: &[f64]) -> u64 {
    let mut h = FxHasher::default();
    h.write_usize(xs.len());
    for &x in xs {
        h.write_u64(if x == 0.0 { 0 } else { x.to_bits() });
    }
    h.finish()
}

/// Finds, for each item of a list in turn, the first earlier item equal to it, in time
/// linear in the list: items are grouped by a hash of their content and compared only
/// within their bucket (a quadratic search of all earlier items would take minutes on
/// 10^5 thresholds).
#[derive(Default)]
pub struct FirstEqual {
    buckets: FxMap<u64, Vec<usize>>,
}

impl FirstEqual {
    /// The first recorded item with content hash `hash` for which `same` holds.
    pub fn find(&self, hash: u64, same: impl Fn(usize) -> bool) -> Option<usize> {
        self.buckets.get(&hash)?.iter().copied().find(|&j| same(j))
    }

    /// Records item `index`, of content hash `hash`.
    pub fn insert(&mut self, hash: u64, index: usize) {
        self.buckets.entry(hash).or_default().push(index);
    }

    /// [`FirstEqual::find`], recording `index` when there is no such item.
    pub fn find_or_insert(&mut self, hash: u64, index: usize, same: impl Fn(usize) -> bool) -> Option<usize> {
        let found = self.find(hash, same);
        if found.is_none() {
            self.insert(hash, index);
        }
        found
    }
}

/// Asks the processor to bring the cache line holding `x` into the cache, so that a
/// read of it soon after does not wait for memory: a hint, with no effect on what any
/// code computes.
#[inline]
pub fn prefetch<T>(x: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch reads nothing and writes nothing (it cannot fault, whatever the
    // address); `x` is a valid reference besides. SSE is part of x86-64's baseline.
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        _mm_prefetch::<_MM_HINT_T0>((x as *const T).cast());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_equal_finds_the_first_equal_item_only() {
        let items: Vec<Vec<f64>> =
            vec![vec![1.0, 0.0], vec![2.0], vec![1.0, -0.0], vec![2.0], vec![f64::NAN], vec![f64::NAN]];
        let mut seen = FirstEqual::default();
        let first: Vec<Option<usize>> =
            items.iter().enumerate().map(|(i, x)| seen.find_or_insert(hash_f64s(x), i, |j| items[j] == *x)).collect();
        assert_eq!(first, vec![None, None, Some(0), Some(1), None, None]);
    }
}
