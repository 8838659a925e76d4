//! The crate's thread pools: one per thread count asked for, kept across
//! calls (a batch of episodes, a vector env's step, a compiled filter's run),
//! and rebuilt in a forked child. `threads = None` is each caller's own
//! default.

use std::sync::{Arc, Mutex};

use rayon::{ThreadPool, ThreadPoolBuilder};

use crate::{Error, Result};

/// The most worker threads a batch may ask for.
pub const MAX_THREADS: usize = 1024;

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

/// The pool of `threads` threads, built once and kept (the last
/// [`MAX_POOLS`] sizes asked for).
///
/// # Errors
/// If `threads` is outside `[1, MAX_THREADS]` or the pool cannot start.
pub fn pool_of(threads: usize) -> Result<Arc<ThreadPool>> {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
