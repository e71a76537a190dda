//! Shared input buffers for the benches: seeded, cache-resident, like the C peer's
//! `*_seq_cache` kernels (4096 samples cycled).

#![allow(dead_code)]

/// Samples per bench iteration.
pub const BUF: usize = 4096;

/// xorshift64* uniform in [lo, hi): the same generator as the C peer, so inputs are alike.
pub fn uniform(n: usize, lo: f64, hi: f64, seed: u64) -> Vec<f64> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s ^= s >> 12;
            s ^= s << 25;
            s ^= s >> 27;
            let u = (s.wrapping_mul(2685821657736338717) >> 11) as f64 * (1.0 / 9007199254740992.0);
            lo + (hi - lo) * u
        })
        .collect()
}
