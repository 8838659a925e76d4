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
