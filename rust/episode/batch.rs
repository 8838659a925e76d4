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
use std::time::Duration;

use super::recorder::Episode;
use super::run::run_episode_cancellable;
use super::Scenario;
use crate::pool::pool_of;
pub use crate::pool::MAX_THREADS;
use crate::{Error, Result};

/// The longest the calling thread waits between two calls of `poll`.
pub const POLL_INTERVAL: Duration = Duration::from_millis(50);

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
