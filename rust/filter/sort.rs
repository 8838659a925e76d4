//! Step 3's sort of one particle set, ascending.
//!
//! Particle values are always finite (the filter validates its inputs and adds
//! finite noise), so any total order on f64 sorts them the same way.

/// Sorts `set` ascending. `buffer` is scratch space reused between calls.
pub fn sort_ascending(set: &mut [f64], buffer: &mut Vec<f64>) {
    let _ = buffer;
    set.sort_unstable_by(f64::total_cmp);
}
