//! Throughput of the particle-filter core: `cargo bench --bench filters`.
//!
//! Every group reports elements per second (particles, or particle-steps), so
//! that a step can be read against its floor: drawing the 2K normal variates and
//! sorting the K values once.

use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion, Throughput};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use std::hint::black_box;

use pfpendulum::filter::{
    resample,
    sort::{sort_ascending, SortScratch},
    BootstrapConfig, BootstrapFilter, Scheme, SharedConfig, SharedLikelihoodFilter,
};
use pfpendulum::rng;

#[path = "support/lg_model.rs"]
mod lg_model;

const SIZES: [usize; 5] = [50, 100, 500, 10_000, 1_000_000];

/// The observation sequence every shared-filter bench feeds: a slow swing inside
/// the default range of set 0.
fn observations(steps: usize) -> Vec<f64> {
    (0..steps)
        .map(|t| 0.25 + 0.2 * (t as f64 * 0.05).sin())
        .collect()
}

fn shared_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("shared_step");
    for &k in &SIZES {
        group.throughput(Throughput::Elements(k as u64));
        if k >= 1_000_000 {
            group.sample_size(20);
        }
        group.bench_with_input(BenchmarkId::from_parameter(k), &k, |b, &k| {
            let config = SharedConfig {
                n_particles: k,
                ..SharedConfig::default()
            };
            let mut filter = SharedLikelihoodFilter::new(config, 1).unwrap();
            let ys = observations(1000);
            let mut t = 0;
            b.iter(|| {
                t = (t + 1) % ys.len();
                black_box(filter.step(ys[t]).unwrap()[1])
            });
        });
    }
    group.finish();
}

/// The floor of a step: 2K standard normals and one sort of K values.
fn floor(c: &mut Criterion) {
    let mut group = c.benchmark_group("floor_normals_and_sort");
    for &k in &SIZES {
        group.throughput(Throughput::Elements(k as u64));
        if k >= 1_000_000 {
            group.sample_size(20);
        }
        group.bench_with_input(BenchmarkId::from_parameter(k), &k, |b, &k| {
            let mut r = rng::from_seed(2);
            let mut a: Vec<f64> = (0..k).map(|i| i as f64 / k as f64).collect();
            let mut z = vec![0.0; k];
            let mut buffer = SortScratch::default();
            let mut spare = Vec::new();
            b.iter(|| {
                for (x, y) in a.iter_mut().zip(z.iter_mut()) {
                    let e1: f64 = StandardNormal.sample(&mut r);
                    let e2: f64 = StandardNormal.sample(&mut r);
                    *x += 0.01 * e1;
                    *y = e2;
                }
                sort_ascending(&mut a, &mut buffer, &mut spare);
                black_box((a[0], z[k - 1]))
            });
        });
    }
    group.finish();
}

fn normals_only(c: &mut Criterion) {
    let mut group = c.benchmark_group("normals");
    let k = 1_000_000;
    group.throughput(Throughput::Elements(k as u64));
    group.sample_size(20);
    group.bench_function("ziggurat_1e6", |b| {
        let mut r = rng::from_seed(2);
        let mut z = vec![0.0; k];
        b.iter(|| {
            for y in z.iter_mut() {
                *y = StandardNormal.sample(&mut r);
            }
            black_box(z[k - 1])
        });
    });
    group.finish();
}

/// Step 3's sort on its real input (a sorted set plus Gaussian noise) and on iid
/// uniforms, against the standard library's unstable sort and `radsort`.
fn sort_only(c: &mut Criterion) {
    let mut group = c.benchmark_group("sort");
    for &k in &[500usize, 1_000_000] {
        group.throughput(Throughput::Elements(k as u64));
        group.sample_size(20);
        let mut r = rng::from_seed(5);
        let noisy: Vec<f64> = (0..k)
            .map(|i| {
                let e: f64 = StandardNormal.sample(&mut r);
                0.2 + 0.04 * i as f64 / k as f64 + 0.01 * e
            })
            .collect();
        let uniform: Vec<f64> = (0..k).map(|_| r.random::<f64>() * 0.5).collect();
        for (input, base) in [("sorted_plus_noise", &noisy), ("uniform", &uniform)] {
            group.bench_with_input(
                BenchmarkId::new(format!("bucket/{input}"), k),
                &k,
                |b, _| {
                    let mut buffer = SortScratch::default();
                    let mut spare = Vec::new();
                    b.iter_batched_ref(
                        || base.clone(),
                        |v| sort_ascending(v, &mut buffer, &mut spare),
                        BatchSize::LargeInput,
                    );
                },
            );
            group.bench_with_input(
                BenchmarkId::new(format!("std_unstable/{input}"), k),
                &k,
                |b, _| {
                    b.iter_batched_ref(
                        || base.clone(),
                        |v| v.sort_unstable_by(f64::total_cmp),
                        BatchSize::LargeInput,
                    );
                },
            );
            group.bench_with_input(
                BenchmarkId::new(format!("radsort/{input}"), k),
                &k,
                |b, _| {
                    b.iter_batched_ref(
                        || base.clone(),
                        |v| radsort::sort(v),
                        BatchSize::LargeInput,
                    );
                },
            );
        }
    }
    group.finish();
}

fn resampling(c: &mut Criterion) {
    let mut group = c.benchmark_group("resample");
    for &k in &[500usize, 1_000_000] {
        group.throughput(Throughput::Elements(k as u64));
        if k >= 1_000_000 {
            group.sample_size(20);
        }
        let mut r = rng::from_seed(4);
        let w: Vec<f64> = (0..k).map(|_| r.random::<f64>()).collect();
        for scheme in [
            Scheme::Multinomial,
            Scheme::Residual,
            Scheme::Stratified,
            Scheme::Systematic,
        ] {
            group.bench_with_input(BenchmarkId::new(scheme.name(), k), &k, |b, _| {
                let mut out = vec![0usize; k];
                b.iter(|| {
                    resample(scheme, &w, &mut r, &mut out).unwrap();
                    black_box(out[k / 2])
                });
            });
        }
    }
    group.finish();
}

fn bootstrap(c: &mut Criterion) {
    let mut group = c.benchmark_group("bootstrap_2d_lg");
    let steps = 100;
    let (model, ys) = lg_model::model_and_observations(steps);
    for &k in &[1_000usize, 100_000] {
        group.throughput(Throughput::Elements((k * steps) as u64));
        group.sample_size(20);
        let filter = BootstrapFilter::new(
            model.clone(),
            BootstrapConfig {
                n_particles: k,
                ..BootstrapConfig::default()
            },
        )
        .unwrap();
        group.bench_with_input(BenchmarkId::from_parameter(k), &k, |b, _| {
            b.iter(|| {
                let mut r = rng::from_seed(1);
                black_box(filter.run(&ys, &mut r).unwrap().moments.loglik)
            });
        });
    }
    group.finish();
}

#[path = "support/stochvol.rs"]
mod stochvol;

/// The bootstrap filter over a compiled model (StochVol, callbacks in Rust),
/// 100 steps, systematic resampling every step, on 1 and 2 threads.
fn compiled(c: &mut Criterion) {
    use pfpendulum::filter::compiled::{run_compiled, Threads};
    let mut group = c.benchmark_group("compiled_stochvol");
    let steps = 100;
    let mut r = rng::from_seed(3);
    let ys: Vec<f64> = (0..steps)
        .map(|_| 0.6 * r.sample::<f64, _>(StandardNormal))
        .collect();
    let model = stochvol::model();
    for &(k, threads) in &[(1_000usize, 1usize), (100_000, 1), (100_000, 2)] {
        group.throughput(Throughput::Elements((k * steps) as u64));
        group.sample_size(20);
        let config = BootstrapConfig {
            n_particles: k,
            ..BootstrapConfig::default()
        };
        let id = BenchmarkId::new(format!("{threads}_threads"), k);
        group.bench_with_input(id, &k, |b, _| {
            b.iter(|| {
                let t = Threads::new(Some(threads)).unwrap();
                let out = run_compiled(config, &model, &ys, 1, 1, t).unwrap();
                black_box(out.moments.loglik)
            });
        });
    }
    group.finish();
}

criterion_group!(
    benches,
    shared_step,
    floor,
    normals_only,
    sort_only,
    resampling,
    bootstrap,
    compiled
);
criterion_main!(benches);
