//! The random streams and the samplers built on them.

use pfpendulum::filter::{resample, Scheme, SharedConfig, SharedLikelihoodFilter};
use pfpendulum::rng;
use rand::{Rng, RngCore};

/// Reference xoshiro256++ seeded by SplitMix64 (Blackman & Vigna), written out
/// here so that the crate's stream is checked against the published algorithm,
/// not against itself: runs stay reproducible across versions of the crates.
fn reference(seed: u64, n: usize) -> Vec<u64> {
    let mut sm = seed;
    let mut splitmix = || {
        sm = sm.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = sm;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let mut s = [splitmix(), splitmix(), splitmix(), splitmix()];
    (0..n)
        .map(|_| {
            let out = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
            let t = s[1] << 17;
            s[2] ^= s[0];
            s[3] ^= s[1];
            s[1] ^= s[2];
            s[0] ^= s[3];
            s[2] ^= t;
            s[3] = s[3].rotate_left(45);
            out
        })
        .collect()
}

#[test]
fn the_stream_is_xoshiro256plusplus_seeded_by_splitmix64() {
    for seed in [0u64, 1, 42, u64::MAX] {
        let mut r = rng::from_seed(seed);
        let ours: Vec<u64> = (0..16).map(|_| r.next_u64()).collect();
        assert_eq!(ours, reference(seed, 16), "seed {seed}");
    }
}

#[test]
fn streams_of_one_seed_differ() {
    let a: Vec<u64> = (0..4).map(|_| rng::stream(7, 0).next_u64()).collect();
    let mut s1 = rng::stream(7, 1);
    let b: Vec<u64> = (0..4).map(|_| s1.next_u64()).collect();
    assert_ne!(a, b);
    let mut s0 = rng::stream(7, 0);
    assert_eq!(s0.next_u64(), rng::from_seed(7).next_u64());
}

/// Multinomial resampling draws K iid indices: each count is Binomial(K, w_j),
/// with variance K w_j (1 - w_j). Over R draws the sample variance of a count
/// has a relative standard error of about sqrt(2 / R) (normal approximation);
/// we allow 5 of those.
#[test]
fn multinomial_counts_have_binomial_variance() {
    let k = 40;
    let w: Vec<f64> = (1..=k).map(|i| i as f64).collect();
    let total: f64 = w.iter().sum();
    let draws = 4000;
    let mut r = rng::from_seed(12);
    let mut counts: Vec<Vec<f64>> = (0..k).map(|_| Vec::with_capacity(draws)).collect();
    let mut out = vec![0; k];
    for _ in 0..draws {
        resample(Scheme::Multinomial, &w, &mut r, &mut out).unwrap();
        let mut this = vec![0f64; k];
        out.iter().for_each(|&a| this[a] += 1.0);
        for (c, x) in counts.iter_mut().zip(this) {
            c.push(x);
        }
    }
    let tol = 5.0 * (2.0 / draws as f64).sqrt();
    for (j, c) in counts.iter().enumerate() {
        let p = w[j] / total;
        let mean = c.iter().sum::<f64>() / draws as f64;
        let var = c.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (draws as f64 - 1.0);
        let expected = k as f64 * p * (1.0 - p);
        assert!(
            (var / expected - 1.0).abs() < tol,
            "j={j}: var {var} vs {expected}"
        );
    }
}

/// Systematic resampling gives particle j either floor(K w_j) or ceil(K w_j)
/// copies (its positions are 1/K apart).
#[test]
fn systematic_counts_are_floor_or_ceil() {
    let mut r = rng::from_seed(13);
    for _ in 0..200 {
        let k = 1 + (r.random::<u32>() % 300) as usize;
        let w: Vec<f64> = (0..k).map(|_| r.random::<f64>()).collect();
        let total: f64 = w.iter().sum();
        let mut out = vec![0; k];
        resample(Scheme::Systematic, &w, &mut r, &mut out).unwrap();
        let mut counts = vec![0usize; k];
        out.iter().for_each(|&a| counts[a] += 1);
        for j in 0..k {
            let expected = k as f64 * w[j] / total;
            let c = counts[j] as f64;
            assert!(
                c >= expected.floor() - 1e-9 && c <= expected.ceil() + 1e-9,
                "{c} vs {expected}"
            );
        }
    }
}

/// Value stability: the shared filter's output for a fixed configuration and
/// seed, pinned. It changes only if the algorithm or a random stream changes;
/// such a change must be deliberate, and its commit must say so and update this
/// value. (Correctness is tested elsewhere; this pins reproducibility.) The
/// weights use the crate's own `exp`, but the ziggurat's rare slow path calls
/// the platform's, so the pin holds for one libm: x86-64 Linux with glibc, the
/// kind CI runs on.
#[cfg(all(target_os = "linux", target_arch = "x86_64", target_env = "gnu"))]
#[test]
fn shared_filter_output_is_value_stable() {
    let mut f = SharedLikelihoodFilter::new(SharedConfig::default(), 2026).unwrap();
    let ys: Vec<f64> = (0..50).map(|t| 0.2 + 0.002 * t as f64).collect();
    let out = f.run(&ys).unwrap();
    let fingerprint = fingerprint(&out);
    assert_eq!(
        fingerprint, PINNED,
        "output of seed 2026 changed: {fingerprint:#x}"
    );
}

/// FNV-1a over the bits of `values`.
#[cfg(all(target_os = "linux", target_arch = "x86_64", target_env = "gnu"))]
fn fingerprint<'a>(values: impl IntoIterator<Item = &'a f64>) -> u64 {
    values.into_iter().fold(0xcbf2_9ce4_8422_2325u64, |h, v| {
        (h ^ v.to_bits()).wrapping_mul(0x100_0000_01b3)
    })
}

#[cfg(all(target_os = "linux", target_arch = "x86_64", target_env = "gnu"))]
const PINNED: u64 = 0xf598_4ee0_3a36_95a9;

/// The same pin for a set large enough for the sort's two-level path, whose
/// first pass runs inside the noise loop (K above `sort::LEVEL2`): estimates
/// and both sets' particles after 10 steps.
#[cfg(all(target_os = "linux", target_arch = "x86_64", target_env = "gnu"))]
#[test]
fn large_shared_filter_output_is_value_stable() {
    let config = SharedConfig {
        n_particles: 20_000,
        ..SharedConfig::default()
    };
    let mut f = SharedLikelihoodFilter::new(config, 2026).unwrap();
    let ys: Vec<f64> = (0..10).map(|t| 0.2 + 0.01 * t as f64).collect();
    let out = f.run(&ys).unwrap();
    let fingerprint = fingerprint(out.iter().chain(f.particles().iter().flatten()));
    assert_eq!(
        fingerprint, PINNED_LARGE,
        "output of seed 2026 at K = 20 000 changed: {fingerprint:#x}"
    );
}

#[cfg(all(target_os = "linux", target_arch = "x86_64", target_env = "gnu"))]
const PINNED_LARGE: u64 = 0xcd4a_b438_e49a_55d1;
