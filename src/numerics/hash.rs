//! A fast hash for the maps keyed by names and indices that every stage builds once per
//! element. The standard `RandomState` (SipHash-1-3) is made to resist collision attacks on
//! servers; hashing 100,000 element names several times over with it was a tenth of the
//! front stages' time. This is the multiply-rotate word hash of rustc's `FxHasher`, with
//! murmur3's 64-bit finalizer so the low bits (which pick the bucket) depend on every input
//! byte: names such as `m1` ... `m100000` differ only in their higher bytes.
//!
//! No iteration order is promised by either hasher, so no output may depend on one.

use std::collections::{HashMap, HashSet};
use std::hash::{BuildHasher, Hasher};

/// A `HashMap` with the fast hash: `FastMap::default()`.
pub type FastMap<K, V> = HashMap<K, V, FastHash>;
/// A `HashSet` with the fast hash: `FastSet::default()`.
pub type FastSet<K> = HashSet<K, FastHash>;

#[derive(Clone, Copy, Default, Debug)]
pub struct FastHash;

impl BuildHasher for FastHash {
    type Hasher = WordHasher;
    fn build_hasher(&self) -> WordHasher {
        WordHasher(0)
    }
}

pub struct WordHasher(u64);

const K: u64 = 0xf135_7aea_2e62_a9c5;

impl WordHasher {
    fn add(&mut self, w: u64) {
        self.0 = (self.0.rotate_left(5) ^ w).wrapping_mul(K);
    }
}

impl Hasher for WordHasher {
    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            let mut w = [0u8; 8];
            w.copy_from_slice(c);
            self.add(u64::from_le_bytes(w));
        }
        let rest = chunks.remainder();
        if !rest.is_empty() {
            let mut w = [0u8; 8];
            w[..rest.len()].copy_from_slice(rest);
            self.add(u64::from_le_bytes(w));
        }
    }
    fn write_u8(&mut self, i: u8) {
        self.add(u64::from(i));
    }
    fn write_u32(&mut self, i: u32) {
        self.add(u64::from(i));
    }
    fn write_u64(&mut self, i: u64) {
        self.add(i);
    }
    fn write_usize(&mut self, i: usize) {
        self.add(i as u64);
    }
    fn finish(&self) -> u64 {
        let mut h = self.0;
        h ^= h >> 33;
        h = h.wrapping_mul(0xff51_afd7_ed55_8ccd);
        h ^= h >> 33;
        h = h.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
        h ^ (h >> 33)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_that_differ_late_spread_over_buckets() {
        let mut low = FastSet::default();
        for i in 0..10_000 {
            low.insert(FastHash.hash_one(format!("m{i}")) & 0xfff);
        }
        // 4096 buckets, 10,000 names: a uniform hash hits 4096 (1 - e^(-10000/4096)),
        // about 3,740 of them; a hash blind to the later bytes would hit a handful.
        assert!(low.len() > 3_600, "{}", low.len());
    }
}
