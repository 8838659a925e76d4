//! A core value behind a mutex, for the pyo3 classes that own one.

use std::sync::{Mutex, MutexGuard};

/// A core value behind a mutex: pyo3 classes must be `Sync`, and the
/// plant and law trait objects are only `Send`. Methods that take `&mut self`
/// reach it without locking (`get_mut`); the others lock it, which cannot
/// contend (pyo3's borrow flag already excludes a concurrent `&mut self`).
pub(super) struct Cell<T>(Mutex<T>);

impl<T> Cell<T> {
    pub(super) fn new(value: T) -> Self {
        Self(Mutex::new(value))
    }

    pub(super) fn get(&self) -> MutexGuard<'_, T> {
        // A poisoned lock only means a panic while it was held; the value is
        // the core's, which keeps its invariants through a caught panic.
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    pub(super) fn get_mut(&mut self) -> &mut T {
        self.0.get_mut().unwrap_or_else(|e| e.into_inner())
    }
}
