//! Many episodes at once, in parallel across episodes on one thread pool.
//!
//! Each episode is exactly what [`run_episode`](super::run_episode) returns:
//! an episode's result does not depend on the thread that ran it, nor on the
//! number of threads. The batch is not chunked: every episode is one task of
//! the pool, and the calling thread waits for them, calling a `poll` function
//! between results (and at least every [`POLL_INTERVAL`]) so that a caller can
//! report progress or cancel the batch (Ctrl-C in Python).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use rayon::{ThreadPool, ThreadPoolBuilder};

use super::recorder::Episode;
use super::run::run_episode_cancellable;
use super::Scenario;
use crate::{Error, Result};

/// The most worker threads a batch may ask for.
pub const MAX_THREADS: usize = 1024;

/// The longest the calling thread waits between two calls of `poll`.
pub const POLL_INTERVAL: Duration = Duration::from_millis(50);

/// How many pools of explicit sizes are kept at once: two vector envs with
/// different `threads` each keep theirs (one pool alternately rebuilt made
/// their steps 15× slower), and a pool not used for the longest is dropped
/// past this many.
const MAX_POOLS: usize = 4;

/// The pools of explicit sizes, least recently used first, with the process
/// that built them: a child forked after a pool was built inherits the slot
/// but not the pools' threads, and would wait for them forever, so it builds
/// its own. `threads = None` uses rayon's global pool.
static POOLS: Mutex<Option<(u32, Vec<SizedPool>)>> = Mutex::new(None);

/// A pool and its number of threads.
type SizedPool = (usize, Arc<ThreadPool>);

pub(super) fn pool_of(threads: usize) -> Result<Arc<ThreadPool>> {
    if !(1..=MAX_THREADS).contains(&threads) {
        return Err(Error::invalid(
            "threads",
            format!("must lie in [1, {MAX_THREADS}], got {threads}"),
        ));
    }
    // A poisoned lock only means another batch panicked while swapping pools;
    // the slot itself is always a valid Option.
    let mut slot = POOLS.lock().unwrap_or_else(|e| e.into_inner());
    let pid = std::process::id();
    if slot.as_ref().is_some_and(|(owner, _)| *owner != pid) {
        // The parent's pools: their threads do not exist here, and dropping
        // them would wait to join them. Leak them instead (once per fork).
        if let Some(inherited) = slot.take() {
            std::mem::forget(inherited);
        }
    }
    let (_, pools) = slot.get_or_insert_with(|| (pid, Vec::new()));
    if let Some(i) = pools.iter().position(|(n, _)| *n == threads) {
        let entry = pools.remove(i);
        let pool = Arc::clone(&entry.1);
        pools.push(entry);
        return Ok(pool);
    }
    let pool = Arc::new(
        ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("pfpendulum-{i}"))
            .build()
            .map_err(|e| Error::invalid("threads", e.to_string()))?,
    );
    if pools.len() == MAX_POOLS {
        pools.remove(0);
    }
    pools.push((threads, Arc::clone(&pool)));
    Ok(pool)
}

/// Runs every scenario and returns the episodes in order. `threads` is the
/// number of worker threads (None: rayon's default, one per core).
///
/// # Errors
/// If `threads` is outside `[1, MAX_THREADS]` or the pool cannot be started.
/// A scenario's own error is its entry of the result.
pub fn run_episodes(
    scenarios: &[Scenario],
    threads: Option<usize>,
) -> Result<Vec<Result<Episode>>> {
    run_episodes_polling(scenarios, threads, |_| true)
}

/// [`run_episodes`], calling `poll(done)` on the calling thread after each
/// finished episode and at least every [`POLL_INTERVAL`]; `done` counts the
/// finished episodes. When `poll` returns false the batch is cancelled: the
/// running episodes stop at their next control step, and the call
/// returns [`Error::Interrupted`].
pub fn run_episodes_polling(
    scenarios: &[Scenario],
    threads: Option<usize>,
    mut poll: impl FnMut(usize) -> bool,
) -> Result<Vec<Result<Episode>>> {
    let pool = threads.map(pool_of).transpose()?;
    let cancel = AtomicBool::new(false);
    let mut results: Vec<Option<Result<Episode>>> = (0..scenarios.len()).map(|_| None).collect();
    match &pool {
        Some(pool) => {
            pool.in_place_scope(|s| spawn_and_wait(s, scenarios, &cancel, &mut results, &mut poll))
        }
        None => rayon::in_place_scope(|s| {
            spawn_and_wait(s, scenarios, &cancel, &mut results, &mut poll)
        }),
    }
    if cancel.load(Ordering::Relaxed) {
        return Err(Error::Interrupted);
    }
    Ok(results
        .into_iter()
        .map(|r| r.unwrap_or(Err(Error::Interrupted)))
        .collect())
}

/// Spawns one task an episode on `scope` and collects the results on the
/// calling thread, polling between them.
fn spawn_and_wait<'s>(
    scope: &rayon::Scope<'s>,
    scenarios: &'s [Scenario],
    cancel: &'s AtomicBool,
    results: &mut [Option<Result<Episode>>],
    poll: &mut impl FnMut(usize) -> bool,
) {
    let (tx, rx) = channel();
    for (i, scenario) in scenarios.iter().enumerate() {
        let tx = tx.clone();
        scope.spawn(move |_| {
            // The receiver outlives every task of the scope, so the send cannot fail.
            let _ = tx.send((i, run_episode_cancellable(scenario, cancel)));
        });
    }
    drop(tx);
    let mut done = 0;
    loop {
        match rx.recv_timeout(POLL_INTERVAL) {
            Ok((i, r)) => {
                results[i] = Some(r);
                done += 1;
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
        if !cancel.load(Ordering::Relaxed) && !poll(done) {
            cancel.store(true, Ordering::Relaxed);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode::{run_episode, ControllerKind, PlantKind};

    /// Two sizes used in turn keep their pools; past MAX_POOLS sizes, the
    /// one used longest ago is rebuilt.
    #[test]
    fn pools_of_a_few_sizes_are_kept() {
        let (a, b) = (pool_of(3).unwrap(), pool_of(5).unwrap());
        for _ in 0..3 {
            assert!(Arc::ptr_eq(&a, &pool_of(3).unwrap()));
            assert!(Arc::ptr_eq(&b, &pool_of(5).unwrap()));
        }
        assert_eq!(a.current_num_threads(), 3);
        // Other tests may use other sizes meanwhile: fill the cache with ours.
        let kept: Vec<_> = (6..6 + MAX_POOLS).map(|n| pool_of(n).unwrap()).collect();
        assert!(!Arc::ptr_eq(&a, &pool_of(3).unwrap()));
        assert_eq!(kept.len(), MAX_POOLS);
    }

    fn quick(seed: u64) -> Scenario {
        Scenario {
            plant: PlantKind::Analytic,
            controller: ControllerKind::Pf,
            duration: 0.5,
            n_particles: 50,
            seed,
            ..Scenario::default()
        }
    }

    #[test]
    fn a_batch_equals_its_episodes_run_one_by_one_whatever_the_threads() {
        let scenarios: Vec<_> = (0..6).map(quick).collect();
        let alone: Vec<_> = scenarios.iter().map(|s| run_episode(s).unwrap()).collect();
        for threads in [None, Some(1), Some(2), Some(3)] {
            let batch = run_episodes(&scenarios, threads).unwrap();
            for (a, b) in alone.iter().zip(batch) {
                // NaN rows (the last control) make `==` false; Debug prints
                // every value in full.
                assert_eq!(format!("{a:?}"), format!("{:?}", b.unwrap()));
            }
        }
    }

    /// Regression: `threads = 2**62` panicked in the bindings ("chunk size must
    /// be non-zero", from `4 * workers` wrapping round).
    #[test]
    fn absurd_thread_counts_are_an_error_not_a_panic() {
        for t in [0, MAX_THREADS + 1, 1 << 62, usize::MAX] {
            let e = run_episodes(&[quick(0)], Some(t)).unwrap_err();
            assert!(e.to_string().starts_with("threads:"), "{e}");
        }
    }

    #[test]
    fn a_poll_that_says_stop_interrupts_the_batch() {
        let long = Scenario {
            duration: 2000.0,
            ..quick(0)
        };
        let mut calls = 0;
        let r = run_episodes_polling(&[long.clone(), long], Some(2), |_| {
            calls += 1;
            calls < 2
        });
        assert_eq!(r.unwrap_err(), Error::Interrupted);
    }
}
