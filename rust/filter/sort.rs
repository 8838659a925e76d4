//! Step 3's sort of one particle set, ascending, in expected O(K).
//!
//! The sets the likelihood-sharing filter sorts have a known shape: a sorted
//! set (resampling keeps sets sorted) plus independent Gaussian noise (step 2).
//! Their values are finite and spread smoothly over a range the filter can
//! bound before it draws them. A comparison sort spends O(K log K) on that; a
//! distribution sort spends O(K) (figures in `benches/README.md`):
//!
//! 1. while the values are produced, each one's bucket
//!    `b(x) = floor((x - lo) · B / (hi - lo))` is recorded and counted
//!    ([`SortScratch::begin`], [`SortScratch::tallies`], [`Presort::tally`]):
//!    no extra pass;
//! 2. each value moves to its bucket's slot in a second buffer (B = 2K buckets
//!    for K up to [`LEVEL2`]);
//! 3. for K above [`LEVEL2`], the B = K/2048 buckets are cache-sized, and each is
//!    sorted in cache by steps 1-2 again with one bucket per value;
//! 4. one insertion sort finishes each run of fine buckets.
//!
//! `b` is monotone in `x` (rounding is monotone, and values outside `[lo, hi]`
//! are clamped into the end buckets), so every value of an earlier bucket is
//! at most every value of a later one, and the insertion sort only moves values
//! within their bucket: its cost is the number of inversions inside buckets, a
//! fraction of one per value for smooth densities. Bounds that are too wide or
//! too narrow therefore never give a wrong order, only a slower sort. If a
//! bucket holds many values (a far outlier stretching the range), it is sorted
//! with the standard library's pattern-defeating quicksort instead, so the
//! worst case stays O(K log K). Small sets (below [`SMALL`]), degenerate
//! ranges and sets holding a NaN or an infinity use that quicksort directly.

/// Below this many values a comparison sort is as fast.
pub const SMALL: usize = 48;

/// A bucket larger than this is sorted by comparison rather than by insertion.
const LARGE_BUCKET: usize = 24;

/// Above this many values the sort is two-level (step 3 of the module docs).
pub const LEVEL2: usize = 1 << 14;

/// Values per coarse bucket on average (16 KiB of f64): small enough that a
/// coarse bucket, even three times fuller than average, stays in L1.
const COARSE: usize = 2048;

/// Scratch space reused across calls, so that a filter's steps allocate nothing.
/// The second buffer of `n` values that a sort moves them through is the
/// caller's ([`SortScratch::finish`]): a filter has a dead one at hand, and at
/// K = 10^6 every 8 MB kept out of the working set counts (see
/// `benches/README.md`).
#[derive(Debug, Clone, Default)]
pub struct SortScratch {
    counts: Vec<u32>,
    ids: Vec<u32>,
    fine_counts: Vec<u32>,
    fine_ids: Vec<u32>,
}

/// How the values being recorded are bucketed: the plan of one sort, made by
/// [`SortScratch::begin`].
#[derive(Debug, Clone, Copy)]
pub struct Presort {
    n: usize,
    lo: f64,
    scale: f64,
    last: f64,
    buckets: usize,
    /// False when a comparison sort will do the work (small n, degenerate range).
    bucketed: bool,
}

impl Presort {
    /// Records `v`: its bucket into `id`, counted in `counts` (see
    /// [`SortScratch::tallies`]).
    #[inline(always)]
    pub fn tally(&self, id: &mut u32, counts: &mut [u32], v: f64) {
        let b = self.bucket(v);
        *id = b as u32;
        counts[b + 1] += 1;
    }

    /// The bucket of `v`, clamped into `[0, buckets)`.
    #[inline(always)]
    fn bucket(&self, v: f64) -> usize {
        // max/min of NaN return the other operand, so b is in [0, last] for
        // every input, finite or not.
        let b = ((v - self.lo) * self.scale).max(0.0).min(self.last);
        // SAFETY: b is finite and in [0, last], and `plan` clamps last to at
        // most u32::MAX for every plan, bucketed or not, so the cast is exact.
        // The unchecked cast avoids saturation logic in the callers' hot loops.
        unsafe { b.to_int_unchecked::<u32>() as usize }
    }
}

/// The bucketing of `n` values expected in `[lo, hi]` into `buckets` buckets.
fn plan(n: usize, lo: f64, hi: f64, buckets: usize) -> Presort {
    let range = hi - lo;
    // (hi - lo) * scale < buckets, with margin for the rounding of (v - lo).
    let scale = buckets as f64 / range * (1.0 - 4.0 * f64::EPSILON);
    let bucketed = n >= SMALL
        && buckets <= u32::MAX as usize
        && n <= u32::MAX as usize
        && hi > lo
        && range.is_finite()
        && scale.is_finite()
        && scale > 0.0;
    Presort {
        n,
        lo,
        scale,
        // Clamped so that `bucket`'s cast is in range whatever `buckets` is: a
        // plan that does not bucket (more than u32::MAX buckets) may still be
        // handed to `tally`, which then panics on its index, never casts out
        // of range. u32::MAX is exact in f64.
        last: buckets.saturating_sub(1).min(u32::MAX as usize) as f64,
        buckets,
        bucketed,
    }
}

impl SortScratch {
    /// Reserves the buffers for sorting `n` values (all but the caller's spare),
    /// so that the sorts of a filter's steps never allocate; an error if the
    /// memory cannot be had.
    pub fn reserve(&mut self, n: usize) -> crate::Result<()> {
        let fail =
            || crate::Error::invalid("n", format!("cannot reserve sort buffers for {n} values"));
        let buckets = if n > LEVEL2 {
            n.div_ceil(COARSE)
        } else {
            2 * n
        };
        self.counts
            .try_reserve_exact(buckets + 1)
            .map_err(|_| fail())?;
        self.ids.try_reserve_exact(n).map_err(|_| fail())?;
        Ok(())
    }

    /// Plans the sort of `n` values expected to lie in `[lo, hi]`, and resets
    /// the counters. Then record every value with [`tallies`](Self::tallies),
    /// and [`finish`](Self::finish).
    ///
    /// The values recorded must not be NaN (infinities are fine: they are
    /// clamped into the end buckets). A NaN recorded lands in bucket 0 and
    /// leaves the order unspecified, though `finish` still returns the same
    /// multiset. [`sort_ascending`], which bounds the values itself, accepts NaN.
    pub fn begin(&mut self, n: usize, lo: f64, hi: f64) -> Presort {
        // Two buckets a value: half the collisions of one, so fewer inversions
        // for the insertion finish (3 % per filter step at K = 500; four a value
        // gained nothing more).
        let buckets = if n > LEVEL2 {
            n.div_ceil(COARSE)
        } else {
            2 * n
        };
        let plan = plan(n, lo, hi, buckets);
        if plan.bucketed {
            self.counts.clear();
            self.counts.resize(buckets + 1, 0);
            // Every slot of `ids` is written before it is read.
            if self.ids.len() != n {
                self.ids.resize(n, 0);
            }
        }
        plan
    }

    /// For the loop that records the `n` values in order: when `plan` buckets,
    /// the bucket ids (one slot a value, in order) and the counters, to pass
    /// with each value to [`Presort::tally`]; `None` when a comparison sort
    /// will do the work and nothing needs recording. Borrowed as slices, so
    /// that the loop keeps everything it needs in registers.
    pub fn tallies(&mut self, plan: &Presort) -> Option<(&mut [u32], &mut [u32])> {
        if plan.bucketed {
            Some((&mut self.ids[..plan.n], &mut self.counts[..]))
        } else {
            None
        }
    }

    /// Sorts `values`, the `n` values recorded, in the order recorded, moving
    /// them through `spare`, whose contents are dead (it is resized to `n` if
    /// its length differs). On return `values` holds them ascending and `spare`
    /// holds junk; the two allocations may have been swapped.
    pub fn finish(&mut self, plan: &Presort, values: &mut Vec<f64>, spare: &mut Vec<f64>) {
        debug_assert_eq!(values.len(), plan.n);
        if !plan.bucketed {
            values.sort_unstable_by(f64::total_cmp);
            return;
        }
        let n = plan.n;
        let SortScratch {
            counts,
            ids,
            fine_counts,
            fine_ids,
        } = self;
        let buffer = spare;
        if buffer.len() != n {
            buffer.resize(n, 0.0);
        }
        let largest = scatter(values, &ids[..n], counts, buffer);
        if n <= LEVEL2 {
            finish_fine(buffer, counts, plan.buckets, largest);
            std::mem::swap(values, buffer);
            return;
        }
        // Level 2: each coarse bucket, from buffer back into its place in
        // values, bucketed by value again and finished in cache. A coarse
        // bucket's nominal value range serves as its bounds.
        let width = 1.0 / plan.scale;
        let mut begin = 0;
        for (b, &end) in counts[..plan.buckets].iter().enumerate() {
            let end = end as usize;
            let (src, dst) = (&buffer[begin..end], &mut values[begin..end]);
            let m = src.len();
            let lo = plan.lo + b as f64 * width;
            let fine = plan_fine(m, lo, lo + width);
            if fine.bucketed {
                fine_counts.clear();
                fine_counts.resize(fine.buckets + 1, 0);
                if fine_ids.len() < m {
                    fine_ids.resize(m, 0);
                }
                for (id, &v) in fine_ids.iter_mut().zip(src) {
                    let f = fine.bucket(v);
                    *id = f as u32;
                    fine_counts[f + 1] += 1;
                }
                let largest = scatter(src, &fine_ids[..m], fine_counts, dst);
                finish_fine(dst, fine_counts, fine.buckets, largest);
            } else {
                dst.copy_from_slice(src);
                dst.sort_unstable_by(f64::total_cmp);
            }
            begin = end;
        }
    }
}

/// The fine plan for one coarse bucket of `m` values.
fn plan_fine(m: usize, lo: f64, hi: f64) -> Presort {
    plan(m, lo, hi, m)
}

/// Turns `counts[b + 1]` (bucket sizes) into bucket starts, moves each value of
/// `src` to its bucket's next slot in `dst`, and leaves `counts[b]` at the end
/// of bucket b. Returns the size of the fullest bucket.
fn scatter(src: &[f64], ids: &[u32], counts: &mut [u32], dst: &mut [f64]) -> usize {
    let mut start = 0u32;
    let mut largest = 0u32;
    for c in counts.iter_mut() {
        largest = largest.max(*c);
        start += *c;
        *c = start;
    }
    for (&v, &b) in src.iter().zip(ids) {
        let slot = &mut counts[b as usize];
        dst[*slot as usize] = v;
        *slot += 1;
    }
    largest as usize
}

/// Sorts `values`, grouped by bucket with `counts[b]` the end of bucket b:
/// crowded buckets by comparison, then one insertion sort over everything.
fn finish_fine(values: &mut [f64], counts: &[u32], buckets: usize, largest: usize) {
    if largest > LARGE_BUCKET {
        let mut begin = 0;
        for &end in counts[..buckets].iter() {
            let end = end as usize;
            if end - begin > LARGE_BUCKET {
                values[begin..end].sort_unstable_by(f64::total_cmp);
            }
            begin = end;
        }
    }
    insertion_sort(values);
}

/// Sorts the values of `set` ascending, through `spare` (see
/// [`SortScratch::finish`]). On return `set` holds the same multiset of values,
/// sorted; its allocation may be swapped with `spare`'s. Any f64 values are
/// accepted: non-finite ones make it fall back to a comparison sort with the
/// total order of `f64` ([`f64::total_cmp`]), so NaN goes to the end (or, with
/// its sign bit set, to the start) and the other values are sorted between.
pub fn sort_ascending(set: &mut Vec<f64>, scratch: &mut SortScratch, spare: &mut Vec<f64>) {
    let (lo, hi) = bounds(set);
    let plan = scratch.begin(set.len(), lo, hi);
    if let Some((ids, counts)) = scratch.tallies(&plan) {
        for (id, &v) in ids.iter_mut().zip(set.iter()) {
            plan.tally(id, counts, v);
        }
    }
    scratch.finish(&plan, set, spare);
}

/// The smallest and largest of `values` (`(inf, -inf)` when empty), or
/// `(NaN, NaN)` if any value is NaN: NaN has no place in the order the buckets
/// follow, so bounds that ignored it would bucket it (into bucket 0, where the
/// insertion finish cannot move values past it) and leave the set unsorted.
/// With NaN bounds [`sort_ascending`] falls back to the comparison sort.
#[inline]
pub fn bounds(values: &[f64]) -> (f64, f64) {
    // Eight independent lanes break the dependency chain so the loop vectorises.
    // `poison` sums `v - v`: exactly 0 for finite v, NaN once a NaN or an
    // infinity has passed, at the cost of one add a value in the same lanes.
    let mut lo = [f64::INFINITY; 8];
    let mut hi = [f64::NEG_INFINITY; 8];
    let mut poison = [0.0; 8];
    let chunks = values.chunks_exact(8);
    let rest = chunks.remainder();
    for chunk in chunks {
        for i in 0..8 {
            lo[i] = if chunk[i] < lo[i] { chunk[i] } else { lo[i] };
            hi[i] = if chunk[i] > hi[i] { chunk[i] } else { hi[i] };
            // `v - v` on purpose: it is the non-finite test (see above).
            #[allow(clippy::eq_op)]
            {
                poison[i] += chunk[i] - chunk[i];
            }
        }
    }
    let mut min = f64::INFINITY;
    let mut max = f64::NEG_INFINITY;
    for &v in lo.iter().chain(rest) {
        min = if v < min { v } else { min };
    }
    for &v in hi.iter().chain(rest) {
        max = if v > max { v } else { max };
    }
    let poisoned = poison.iter().chain(rest).any(|p| p.is_nan());
    // An infinity poisons too; only a NaN is reported (rarely taken: a second
    // pass only for sets holding a non-finite value).
    if poisoned && values.iter().any(|v| v.is_nan()) {
        return (f64::NAN, f64::NAN);
    }
    (min, max)
}

/// Insertion sort; linear in the number of inversions, which after bucketing
/// are few (about 0.3 a value) and local.
///
/// The plain form mispredicts its first comparison on most of those
/// inversions, with fresh data every step (a benchmark that sorts the same
/// input again and again hides this: the predictor learns it). So the first
/// step of each insertion is a branch-free compare-exchange of the new value
/// with the running maximum, kept in a register; only a value that must move
/// two or more places takes the loop. 10 % faster per filter step at K = 500,
/// measured in the filter (`examples/profile_step.rs`).
#[inline]
fn insertion_sort(a: &mut [f64]) {
    let Some(&first) = a.first() else {
        return;
    };
    // Invariant at iteration i: a[..i - 1] is sorted and `top` is the largest
    // of a[..i] (its slot, a[i - 1], is stale until written back).
    let mut top = first;
    for i in 1..a.len() {
        let v = a[i];
        let (lo, hi) = if v < top { (v, top) } else { (top, v) };
        a[i - 1] = lo;
        if i >= 2 && a[i - 2] > lo {
            let mut j = i - 1;
            while j > 0 && a[j - 1] > lo {
                a[j] = a[j - 1];
                j -= 1;
            }
            a[j] = lo;
        }
        top = hi;
    }
    let n = a.len();
    a[n - 1] = top;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;
    use rand::Rng;
    use rand_distr::{Distribution, StandardNormal};

    fn check(mut v: Vec<f64>) {
        let mut expected = v.clone();
        expected.sort_unstable_by(f64::total_cmp);
        let mut scratch = SortScratch::default();
        sort_ascending(&mut v, &mut scratch, &mut Vec::new());
        assert_eq!(v, expected);
    }

    #[test]
    fn sorts_sorted_plus_noise() {
        let mut r = rng::from_seed(1);
        // Sizes below SMALL, around it, and on both sides of LEVEL2.
        for &n in &[
            0usize,
            1,
            2,
            47,
            48,
            49,
            500,
            10_000,
            LEVEL2,
            LEVEL2 + 1,
            100_000,
        ] {
            let v: Vec<f64> = (0..n)
                .map(|i| {
                    let e: f64 = StandardNormal.sample(&mut r);
                    i as f64 / n as f64 + 0.05 * e
                })
                .collect();
            check(v);
        }
    }

    /// Bounds given to `begin` that are wrong (too wide, too narrow, inverted)
    /// must not change the result.
    #[test]
    fn wrong_bounds_only_cost_speed() {
        let mut r = rng::from_seed(4);
        for n in [500usize, 3 * LEVEL2] {
            let v: Vec<f64> = (0..n).map(|_| r.random::<f64>()).collect();
            let mut expected = v.clone();
            expected.sort_unstable_by(f64::total_cmp);
            for (lo, hi) in [
                (0.0, 1.0),
                (-100.0, 100.0),
                (0.4, 0.6),
                (0.9, 0.1),
                (0.5, 0.5),
            ] {
                let mut w = v.clone();
                let mut scratch = SortScratch::default();
                let plan = scratch.begin(n, lo, hi);
                if let Some((ids, counts)) = scratch.tallies(&plan) {
                    for (id, &x) in ids.iter_mut().zip(&w) {
                        plan.tally(id, counts, x);
                    }
                }
                scratch.finish(&plan, &mut w, &mut Vec::new());
                assert_eq!(w, expected, "bounds ({lo}, {hi})");
            }
        }
    }

    /// Regression: `bounds` ignored NaN, so for n >= SMALL a NaN was bucketed
    /// (into bucket 0) and the insertion finish, whose comparisons with NaN are
    /// all false, could not move values past it: even the finite values came
    /// out unsorted. Now NaN sends the set to the comparison sort, as the docs
    /// say: `total_cmp` puts NaN after +inf and a NaN with its sign bit set
    /// before -inf, the finite values sorted between.
    #[test]
    fn nan_falls_back_to_the_total_order() {
        let mut r = rng::from_seed(6);
        for n in [SMALL, 500, 3 * LEVEL2] {
            for at in [0, n / 2, n - 1] {
                let mut v: Vec<f64> = (0..n).map(|_| r.random::<f64>()).collect();
                v[at] = f64::NAN;
                let mut scratch = SortScratch::default();
                sort_ascending(&mut v, &mut scratch, &mut Vec::new());
                assert!(v[n - 1].is_nan(), "n = {n}, NaN at {at}: not last");
                assert!(
                    v[..n - 1].windows(2).all(|p| p[0] <= p[1]),
                    "n = {n}, NaN at {at}: finite values unsorted"
                );
                // -NaN (sign bit set) goes first. (Compared by bits: NaN != NaN.)
                v[n / 3] = -f64::NAN;
                let mut expected = v.clone();
                expected.sort_unstable_by(f64::total_cmp);
                sort_ascending(&mut v, &mut scratch, &mut Vec::new());
                assert!(v[0].is_nan() && v[0].is_sign_negative());
                let bits = |a: &[f64]| a.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&v), bits(&expected), "n = {n}, NaN at {at}");
            }
        }
        // bounds reports NaN wherever it is, also in the remainder of 8.
        for at in [0, 7, 8, 48, 52] {
            let mut v: Vec<f64> = (0..53).map(f64::from).collect();
            v[at] = f64::NAN;
            let (lo, hi) = bounds(&v);
            assert!(lo.is_nan() && hi.is_nan(), "NaN at {at}: ({lo}, {hi})");
        }
        // An infinity alone is still a bound (and makes the range infinite).
        let mut v: Vec<f64> = (0..53).map(f64::from).collect();
        v[9] = f64::INFINITY;
        assert_eq!(bounds(&v), (0.0, f64::INFINITY));
    }

    /// A plan that does not bucket (here: more buckets than u32 can count)
    /// keeps `bucket` within u32, so the unchecked cast stays in range.
    #[test]
    fn plan_clamps_the_last_bucket_into_u32() {
        let plan = plan(u32::MAX as usize + 10, 0.0, 1.0, u32::MAX as usize + 10);
        assert!(!plan.bucketed);
        assert_eq!(plan.last, u32::MAX as f64);
        assert_eq!(plan.bucket(f64::INFINITY), u32::MAX as usize);
        assert_eq!(plan.bucket(2.0), u32::MAX as usize);
        assert_eq!(plan.bucket(f64::NAN), 0);
    }

    #[test]
    fn sorts_adversarial_inputs() {
        let mut r = rng::from_seed(2);
        // Far outlier: nearly everything lands in bucket 0.
        for n in [5000, 3 * LEVEL2] {
            let mut v: Vec<f64> = (0..n).map(|_| r.random::<f64>()).collect();
            v.push(1e12);
            check(v);
        }
        // Two distant clusters, on both levels.
        for n in [5000, 3 * LEVEL2] {
            check(
                (0..n)
                    .map(|i| {
                        if i % 2 == 0 {
                            r.random::<f64>()
                        } else {
                            1e6 + r.random::<f64>()
                        }
                    })
                    .collect(),
            );
        }
        // Duplicates, constant runs, negative zero, reversed input.
        check(vec![3.0; 1000]);
        check((0..1000).map(|i| (i % 7) as f64).collect());
        check((0..1000).map(|i| -(i as f64)).collect());
        let mut z: Vec<f64> = (0..100)
            .map(|i| if i % 2 == 0 { 0.0 } else { -0.0 })
            .collect();
        z.push(1.0);
        let mut scratch = SortScratch::default();
        sort_ascending(&mut z, &mut scratch, &mut Vec::new());
        assert!(z.windows(2).all(|p| p[0] <= p[1]));
        // Extreme magnitudes whose range overflows.
        check(
            (0..100)
                .map(|i| if i % 2 == 0 { f64::MAX } else { -f64::MAX })
                .collect(),
        );
        check((0..100).map(|i| i as f64 * 1e-320).collect());
    }
}
