//! Resampling schemes: unbiasedness, the selection rule, and index ranges.

use pfpendulum::filter::{resample, resample_from_uniforms, Scheme};
use pfpendulum::rng;
use rand::Rng;

const SCHEMES: [Scheme; 4] = [
    Scheme::Multinomial,
    Scheme::Residual,
    Scheme::Stratified,
    Scheme::Systematic,
];

/// Every scheme is unbiased: over R seeded draws, the mean number of offspring
/// of particle j is K·w_j. Each scheme's count variance is at most the
/// multinomial one, K·w·(1 - w), so the mean of R counts has a standard error of
/// at most sqrt(K·w·(1 - w) / R); five of those (plus 1/R for counts that can
/// only be floor or ceil of K·w) is the tolerance. A biased scheme (filterpy's
/// residual resampling, its issue #290, draws the remainder from the wrong
/// weights) misses by far more on these weights, whose residuals are uneven.
#[test]
fn every_scheme_is_unbiased() {
    let k = 50;
    let mut r = rng::from_seed(11);
    let mut w: Vec<f64> = (0..k).map(|_| r.random::<f64>().powi(3)).collect();
    w[7] = 0.0;
    let total: f64 = w.iter().sum();
    w.iter_mut().for_each(|v| *v /= total);
    let draws = 20_000;
    for scheme in SCHEMES {
        let mut counts = vec![0u64; k];
        let mut out = vec![0usize; k];
        let mut r = rng::from_seed(5);
        for _ in 0..draws {
            resample(scheme, &w, &mut r, &mut out).unwrap();
            for &a in &out {
                counts[a] += 1;
            }
        }
        for j in 0..k {
            let mean = counts[j] as f64 / draws as f64;
            let expected = k as f64 * w[j];
            let se = (k as f64 * w[j] * (1.0 - w[j]) / draws as f64).sqrt();
            let tol = 5.0 * se + 1.0 / draws as f64;
            assert!(
                (mean - expected).abs() <= tol,
                "{scheme}: particle {j} has {mean} offspring on average, expected {expected} ± {tol}"
            );
        }
        assert_eq!(counts[7], 0, "{scheme} chose a zero-weight particle");
    }
}

/// Systematic and stratified resampling with given uniforms follow the rule
/// "first j whose cumulative weight exceeds the position", index for index.
#[test]
fn given_uniforms_follow_the_rule() {
    let mut r = rng::from_seed(2);
    for trial in 0..50 {
        let k = 1 + trial * 7;
        let mut w: Vec<f64> = (0..k).map(|_| r.random::<f64>()).collect();
        if k > 3 {
            w[k / 2] = 0.0;
        }
        let total: f64 = w.iter().sum();
        w.iter_mut().for_each(|v| *v /= total);
        let cdf: Vec<f64> = w
            .iter()
            .scan(0.0, |acc, v| {
                *acc += v;
                Some(*acc)
            })
            .collect();
        let rule = |s: f64| cdf.iter().position(|&c| c > s).unwrap_or(k - 1);
        let u: f64 = r.random();
        let mut out = vec![0usize; k];
        resample_from_uniforms(Scheme::Systematic, &w, &[u], &mut out).unwrap();
        for (i, &a) in out.iter().enumerate() {
            assert_eq!(
                a,
                rule((u + i as f64) / k as f64),
                "systematic, K={k}, i={i}"
            );
        }
        let us: Vec<f64> = (0..k).map(|_| r.random()).collect();
        resample_from_uniforms(Scheme::Stratified, &w, &us, &mut out).unwrap();
        for (i, &a) in out.iter().enumerate() {
            assert_eq!(
                a,
                rule((us[i] + i as f64) / k as f64),
                "stratified, K={k}, i={i}"
            );
        }
    }
}

/// No scheme returns an index out of range, or decreasing indices, when the
/// weights sum to 1 ± 1e-6, with uniforms at the extremes of [0, 1).
#[test]
fn indices_stay_in_range_when_weights_do_not_sum_to_one() {
    let mut r = rng::from_seed(8);
    for &k in &[1usize, 2, 10, 1000] {
        for &total in &[1.0 - 1e-6, 1.0 + 1e-6] {
            let mut w: Vec<f64> = (0..k).map(|_| r.random::<f64>()).collect();
            let s: f64 = w.iter().sum();
            w.iter_mut().for_each(|v| *v *= total / s);
            for scheme in SCHEMES {
                let mut out = vec![usize::MAX; k];
                for u in [0.0, 0.5, 1.0 - f64::EPSILON] {
                    let n = if scheme == Scheme::Systematic { 1 } else { k };
                    resample_from_uniforms(scheme, &w, &vec![u; n], &mut out).unwrap();
                    assert!(out.iter().all(|&a| a < k), "{scheme}: {out:?}");
                    assert!(out.windows(2).all(|p| p[0] <= p[1]), "{scheme} not sorted");
                }
                resample(scheme, &w, &mut r, &mut out).unwrap();
                assert!(out.iter().all(|&a| a < k));
                assert!(out.windows(2).all(|p| p[0] <= p[1]));
            }
        }
    }
}

/// Bad uniforms are errors naming the argument, never panics.
#[test]
fn bad_uniforms_are_errors() {
    let w = [0.5, 0.5];
    let mut out = [0usize; 2];
    for (scheme, u) in [
        (Scheme::Systematic, vec![1.0]),
        (Scheme::Systematic, vec![-0.1]),
        (Scheme::Systematic, vec![f64::NAN]),
        (Scheme::Systematic, vec![0.1, 0.2]),
        (Scheme::Stratified, vec![0.1]),
        (Scheme::Multinomial, vec![0.1, 2.0]),
    ] {
        let err = resample_from_uniforms(scheme, &w, &u, &mut out).unwrap_err();
        assert!(err.to_string().starts_with("uniforms"), "{err}");
    }
}

/// Seeded resampling is a pure function of (weights, seed).
#[test]
fn seeded_resampling_is_reproducible() {
    let w: Vec<f64> = (1..=100).map(|i| i as f64).collect();
    for scheme in SCHEMES {
        let (mut a, mut b) = (vec![0usize; 100], vec![0usize; 100]);
        resample(scheme, &w, &mut rng::from_seed(3), &mut a).unwrap();
        resample(scheme, &w, &mut rng::from_seed(3), &mut b).unwrap();
        assert_eq!(a, b, "{scheme}");
    }
}

/// Large K: systematic and stratified resampling follow the rule index for
/// index on weights that stress the walk: long runs of zeros, one huge spike,
/// sums off 1, and uniforms at the ends of [0, 1).
#[test]
fn large_k_follows_the_rule() {
    let mut r = rng::from_seed(31);
    for &k in &[4096usize, 5000, 20_011] {
        let shapes: Vec<Vec<f64>> = vec![
            (0..k).map(|_| r.random::<f64>()).collect(),
            (0..k)
                .map(|i| if i % 97 < 90 { 0.0 } else { r.random::<f64>() })
                .collect(),
            (0..k)
                .map(|i| {
                    if i == k / 3 {
                        1e6
                    } else {
                        r.random::<f64>() * 1e-3
                    }
                })
                .collect(),
            (0..k)
                .map(|i| ((i as f64) * 0.01).sin().abs() * (1.0 + 1e-6))
                .collect(),
        ];
        for w in shapes {
            let total: f64 = w.iter().sum();
            let cdf: Vec<f64> = w
                .iter()
                .scan(0.0, |acc, v| {
                    *acc += v;
                    Some(*acc)
                })
                .collect();
            let last = w.iter().rposition(|&v| v > 0.0).unwrap();
            // The rule on the weights as given: first j with C_j > s · total.
            let rule = |s: f64| cdf.partition_point(|&c| c <= s * total).min(last);
            for u in [0.0, 0.37, 1.0 - f64::EPSILON] {
                let mut out = vec![0usize; k];
                resample_from_uniforms(Scheme::Systematic, &w, &[u], &mut out).unwrap();
                for (i, &a) in out.iter().enumerate() {
                    assert_eq!(
                        a,
                        rule((u + i as f64) / k as f64),
                        "systematic K={k} u={u} i={i}"
                    );
                }
            }
            let us: Vec<f64> = (0..k).map(|_| r.random()).collect();
            let mut out = vec![0usize; k];
            resample_from_uniforms(Scheme::Stratified, &w, &us, &mut out).unwrap();
            for (i, &a) in out.iter().enumerate() {
                assert_eq!(
                    a,
                    rule((us[i] + i as f64) / k as f64),
                    "stratified K={k} i={i}"
                );
            }
        }
    }
}

/// Weights whose sum is subnormal (here K copies of the smallest positive
/// float): every scheme still returns K valid, non-decreasing indices, and
/// residual resampling, whose K / sum overflows, gives each particle its one
/// deterministic copy. (It used to overflow into a count of usize::MAX and
/// then trim it one at a time, without end.)
#[test]
fn weights_with_a_subnormal_sum() {
    let k = 10;
    let w = vec![f64::from_bits(1); k];
    let mut r = rng::from_seed(3);
    for scheme in SCHEMES {
        let mut out = vec![0usize; k];
        resample(scheme, &w, &mut r, &mut out).unwrap();
        assert!(out.iter().all(|&a| a < k), "{scheme}: {out:?}");
        assert!(out.windows(2).all(|p| p[0] <= p[1]), "{scheme}: {out:?}");
        if scheme == Scheme::Residual {
            assert_eq!(out, (0..k).collect::<Vec<_>>());
        }
    }
}

/// Regression: residual and multinomial resampling allocated their O(K)
/// buffers infallibly, so at large K under a memory limit the process aborted
/// (SIGABRT, uncatchable from Python) instead of returning an error. The
/// check runs in a child process (this test binary again, running only
/// `oom_child`), which caps its own address space with `prlimit` just above
/// what it holds, then resamples: an abort shows here as a failed child.
#[cfg(target_os = "linux")]
#[test]
fn resampling_under_a_memory_limit_is_an_error_not_an_abort() {
    if std::process::Command::new("prlimit")
        .arg("--version")
        .output()
        .is_err()
    {
        eprintln!("prlimit (util-linux) is missing: cannot cap the child's memory");
        return;
    }
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "oom_child",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("PFPENDULUM_OOM_CHILD", "1")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && stdout.contains("oom_child: ok"),
        "child failed ({:?}):\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The child of the test above; does nothing unless that test started it.
#[cfg(target_os = "linux")]
#[test]
#[ignore = "run by resampling_under_a_memory_limit_is_an_error_not_an_abort"]
fn oom_child() {
    if std::env::var_os("PFPENDULUM_OOM_CHILD").is_none() {
        return;
    }
    // 2^24 weights (128 MB), zeroed by the allocator and never written but
    // for one, so they cost address space and almost no memory. Each scheme
    // that allocates needs another K values (positions, a copy of the
    // uniforms, or counts and residuals): more than the slack below, and more
    // than the 64 MB a malloc arena may hold in reserve.
    let k = 1usize << 24;
    let mut w = vec![0.0; k];
    w[0] = 1.0;
    let u = vec![0.0; k];
    let mut out = vec![0u32; k];
    let statm = std::fs::read_to_string("/proc/self/statm").unwrap();
    let pages: u64 = statm.split_whitespace().next().unwrap().parse().unwrap();
    // The address space in use, plus 16 MB of slack for small allocations.
    let limit = pages * 4096 + (16 << 20);
    let status = std::process::Command::new("prlimit")
        .args([
            "--pid",
            &std::process::id().to_string(),
            &format!("--as={limit}:{limit}"),
        ])
        .status()
        .unwrap();
    assert!(status.success(), "prlimit failed");
    // Nothing of size K can be had now.
    assert!(Vec::<f64>::new().try_reserve_exact(k).is_err());
    for scheme in [Scheme::Multinomial, Scheme::Residual] {
        let err = resample(scheme, &w, &mut rng::from_seed(1), &mut out).unwrap_err();
        assert!(err.to_string().starts_with("weights"), "{scheme}: {err}");
        let err = resample_from_uniforms(scheme, &w, &u, &mut out).unwrap_err();
        assert!(
            err.to_string().starts_with("weights") || err.to_string().starts_with("uniforms"),
            "{scheme}: {err}"
        );
    }
    // The schemes that allocate nothing still work under the limit (on a
    // prefix of `out`, to leave its pages untouched).
    for scheme in [Scheme::Systematic, Scheme::Stratified] {
        resample(scheme, &w, &mut rng::from_seed(1), &mut out[..1000]).unwrap();
        assert!(out[..1000].iter().all(|&a| a == 0));
    }
    println!("oom_child: ok");
}

/// Weights `m_i · 2^-60` with whole `m_i < 2^52`: every one, and their sum, is
/// exact in f64 and in integers, so `floor(K w_i / sum w)` is known exactly:
/// `K m_i div sum m`, in u128. Shapes: random mantissas, zeros and a spike,
/// and counts proportional to whole numbers `d_i` (sum K) times 1, 3, 49 or
/// 1000003, whose `K w_i / sum w` is exactly `d_i`.
fn exact_weight_cases(k: usize, r: &mut impl Rng) -> Vec<Vec<u64>> {
    let mut cases: Vec<Vec<u64>> = vec![
        (0..k).map(|_| r.random_range(0..1u64 << 40)).collect(),
        (0..k)
            .map(|i| match i % 7 {
                0 | 3 => 0,
                5 => r.random_range(0..1u64 << 20),
                _ => r.random_range(0..1000),
            })
            .collect(),
        (0..k)
            .map(|i| {
                if i == k / 2 {
                    1 << 45
                } else {
                    r.random_range(1..100)
                }
            })
            .collect(),
    ];
    // Whole counts d_i summing to K: K balls thrown into the K particles.
    let mut d = vec![0u64; k];
    for _ in 0..k {
        d[r.random_range(0..k)] += 1;
    }
    for m in [1u64, 3, 49, 1_000_003] {
        cases.push(d.iter().map(|&di| di * m).collect());
        cases.push(vec![m; k]);
    }
    cases
}

/// Residual resampling's deterministic part, exactly: particle i gets at least
/// `floor(K w_i / sum w)` copies, the floor taken in exact arithmetic, and
/// exactly that many when `K w_i / sum w` is whole (its residual is zero, so
/// no draw of the remainder can choose it); no particle gets more than its
/// floor plus the remainder `K - sum floor`. So weights proportional to whole
/// counts give those counts and nothing random. This held only up to
/// rounding: 49 equal weights of 49.0 (49 · fl(1/49) = 1 - 2^-53) got no
/// deterministic copy, and all 49 went to the multinomial draw of the remainder.
#[test]
fn residual_gives_each_particle_the_exact_floor_of_k_w_copies() {
    let mut r = rng::from_seed(17);
    let scale = 2f64.powi(-60);
    for &k in &[1usize, 2, 3, 10, 49, 100, 1000, 4099] {
        for m in exact_weight_cases(k, &mut r) {
            let sum: u128 = m.iter().map(|&v| v as u128).sum();
            if sum == 0 {
                continue;
            }
            let floors: Vec<u128> = m.iter().map(|&v| k as u128 * v as u128 / sum).collect();
            let whole: Vec<bool> = m
                .iter()
                .map(|&v| (k as u128 * v as u128) % sum == 0)
                .collect();
            let remainder = k as u128 - floors.iter().sum::<u128>();
            let w: Vec<f64> = m.iter().map(|&v| v as f64 * scale).collect();
            for seed in 0..4 {
                let mut out = vec![0usize; k];
                if seed % 2 == 0 {
                    resample(Scheme::Residual, &w, &mut rng::from_seed(seed), &mut out).unwrap();
                } else {
                    let us: Vec<f64> = (0..k).map(|_| r.random()).collect();
                    resample_from_uniforms(Scheme::Residual, &w, &us, &mut out).unwrap();
                }
                let mut counts = vec![0u128; k];
                out.iter().for_each(|&a| counts[a] += 1);
                for i in 0..k {
                    assert!(
                        counts[i] >= floors[i] && counts[i] <= floors[i] + remainder,
                        "K={k} seed={seed}: particle {i} got {} copies, floor {}",
                        counts[i],
                        floors[i]
                    );
                    if whole[i] {
                        assert_eq!(counts[i], floors[i], "K={k}: whole count of particle {i}");
                    }
                }
            }
        }
    }
}

/// Stratified resampling draws one uniform in each stratum `[j/K, (j+1)/K)`, and
/// systematic one for all, on both paths (`resample` and the filters'
/// `resample_with_total`). Seen directly: with M = 256 K equal weights,
/// position s picks index floor(M s), so output j is `256 j + floor(256 u_j)`
/// and gives its uniform back to 1/256. Each must lie in `[0, 1)` (output j in
/// stratum j); stratified's must be iid uniform (their 16-bin χ² has 15 degrees
/// of freedom: P(χ² > 45) ≈ 1e-4; a lag-one correlation has sd 1/sqrt(K),
/// allowed 5), and systematic's all equal. (K a power of two, so (j + u)/K
/// and the products by M are exact.)
#[test]
fn stratified_draws_one_uniform_per_stratum_and_systematic_one_for_all() {
    let (k, sub) = (4096usize, 256usize);
    let w = vec![1.0; k * sub];
    let (total, last) = (w.len() as f64, w.len() - 1);
    for scheme in [Scheme::Stratified, Scheme::Systematic] {
        for (path, seed) in [("resample", 3u64), ("resample_with_total", 4)] {
            let mut out = vec![0usize; k];
            let mut r = rng::from_seed(seed);
            if path == "resample" {
                resample(scheme, &w, &mut r, &mut out).unwrap();
            } else {
                pfpendulum::filter::resample::resample_with_total(
                    scheme, &w, total, last, &mut r, &mut out,
                )
                .unwrap();
            }
            let u: Vec<f64> = out
                .iter()
                .enumerate()
                .map(|(j, &a)| {
                    assert!(
                        a >= j * sub && a < (j + 1) * sub,
                        "{scheme} ({path}): output {j} = {a} is outside its stratum"
                    );
                    (a - j * sub) as f64 / sub as f64
                })
                .collect();
            if scheme == Scheme::Systematic {
                assert!(
                    u.iter().all(|&v| v == u[0]),
                    "{path}: systematic's u varies"
                );
                continue;
            }
            let mut bins = [0usize; 16];
            u.iter().for_each(|&v| bins[(v * 16.0) as usize] += 1);
            let e = k as f64 / 16.0;
            let chi2: f64 = bins.iter().map(|&b| (b as f64 - e).powi(2) / e).sum();
            assert!(chi2 < 45.0, "{path}: χ² {chi2} of stratified's uniforms");
            let mean = u.iter().sum::<f64>() / k as f64;
            let var = u.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / k as f64;
            let lag1 = u
                .windows(2)
                .map(|p| (p[0] - mean) * (p[1] - mean))
                .sum::<f64>()
                / ((k - 1) as f64 * var);
            assert!(
                lag1.abs() < 5.0 / (k as f64).sqrt(),
                "{path}: lag-one correlation {lag1}"
            );
        }
    }
}

/// The same per-stratum property on any weights, and the count bounds that
/// follow from it: output j is an index whose share of the cumulative weight
/// `[C_{i-1}, C_i)` meets stratum j, so (positions scaled by the sum as the
/// walk does, in its order of summation) `C_{a_j} > (j/K)·T` and
/// `C_{a_j - 1} <= ((j+1)/K)·T`. A particle then has more copies than the
/// strata inside its share (at least K w_i - 1, less one) and fewer than the
/// strata its share meets (at most K w_i + 1, plus one): |N_i - K w_i| < 2.
/// Systematic, whose positions are 1/K apart, gives floor or ceil of K w_i.
#[test]
fn stratified_picks_in_each_stratum_for_any_weights() {
    let mut r = rng::from_seed(23);
    for &k in &[1usize, 2, 7, 100, 1001, 5000] {
        let shapes: Vec<Vec<f64>> = vec![
            (0..k).map(|_| r.random::<f64>()).collect(),
            (0..k).map(|_| r.random::<f64>().powi(8) * 1e-200).collect(),
            (0..k)
                .map(|i| {
                    if i % 5 == 0 {
                        r.random::<f64>() * 30.0
                    } else {
                        0.0
                    }
                })
                .collect(),
        ];
        for w in shapes {
            if w.iter().all(|&v| v == 0.0) {
                continue;
            }
            let cdf: Vec<f64> = w
                .iter()
                .scan(0.0, |acc, v| {
                    *acc += v;
                    Some(*acc)
                })
                .collect();
            let total = cdf[k - 1];
            for seed in 0..5 {
                for scheme in [Scheme::Stratified, Scheme::Systematic] {
                    let mut out = vec![0usize; k];
                    resample(scheme, &w, &mut rng::from_seed(seed), &mut out).unwrap();
                    for (j, &a) in out.iter().enumerate() {
                        let low = j as f64 / k as f64 * total;
                        let high = (j + 1) as f64 / k as f64 * total;
                        assert!(
                            cdf[a] > low && (a == 0 || cdf[a - 1] <= high),
                            "{scheme} K={k}: output {j} = {a} outside its stratum"
                        );
                    }
                    let mut counts = vec![0usize; k];
                    out.iter().for_each(|&a| counts[a] += 1);
                    let bound = if scheme == Scheme::Stratified {
                        2.0
                    } else {
                        1.0
                    };
                    for i in 0..k {
                        let expected = k as f64 * w[i] / total;
                        assert!(
                            (counts[i] as f64 - expected).abs() < bound + 1e-9,
                            "{scheme} K={k}: particle {i} has {} copies for K w = {expected}",
                            counts[i]
                        );
                    }
                }
            }
        }
    }
}
