//! The project's one pseudo-random generator, shared by the simulation and by the random
//! formula and scenario generators of the tests (a stage below `sim`, so that `ltlf` can
//! use it without importing from a layer above it).

/// A small, portable pseudo-random generator: xoshiro256** (Blackman and Vigna), its
/// state filled from the seed by SplitMix64.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rng {
    s: [u64; 4],
}

/// One step of SplitMix64: advances `x` and returns the mixed value.
pub(crate) fn splitmix64(x: &mut u64) -> u64 {
    *x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *x;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl Rng {
    pub fn new(seed: u64) -> Rng {
        let mut x = seed;
        let s = [splitmix64(&mut x), splitmix64(&mut x), splitmix64(&mut x), splitmix64(&mut x)];
        // SplitMix64 never yields four zero words in a row, but be safe: an all-zero
        // state would be a fixed point.
        if s == [0; 4] { Rng { s: [1, 0, 0, 0] } } else { Rng { s } }
    }

    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// A number in `0..n` (`n > 0`), by the remainder: the bias is below `n / 2^64`,
    /// enough for generating test cases.
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    /// A uniform number in `[0, 1)` with 53 random bits (the conversion is exact).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Samples an index from the cumulative weights `cum` (non-decreasing, last > 0).
    /// Entries of zero weight are never drawn. A single entry draws no random number.
    pub fn pick(&mut self, cum: &[f64]) -> usize {
        self.pick_by(cum, |&c| c)
    }

    /// [`Rng::pick`] over items that carry their cumulative weight.
    #[inline]
    pub fn pick_by<T>(&mut self, items: &[T], cum: impl Fn(&T) -> f64) -> usize {
        let n = items.len();
        if n == 1 {
            return 0;
        }
        let x = self.next_f64() * cum(&items[n - 1]);
        match items.iter().position(|t| x < cum(t)) {
            Some(i) => i,
            // `x` rounded up to the total: the last entry of positive weight.
            None => (0..n).rev().find(|&i| cum(&items[i]) > if i == 0 { 0.0 } else { cum(&items[i - 1]) }).unwrap_or(0),
        }
    }
}
