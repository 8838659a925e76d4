//! StochVol (particles' defaults) as the C callbacks of a compiled model,
//! written in Rust: the compiled path's own cost (noise, passes, resampling,
//! moments) with callbacks about as cheap as numba's. For the benches and
//! examples/profile_compiled.rs.

use pfpendulum::model::compiled::{Callbacks, CompiledModel, Noise};

/// The model, at mu = -1.02, rho = 0.9702, sigma = 0.178.
pub fn model() -> CompiledModel {
    let noise = Noise {
        normals: 1,
        uniforms: 0,
    };
    // SAFETY: the callbacks below keep to the ABI and are pure.
    let callbacks =
        unsafe { Callbacks::new(initial, transition, log_likelihood, 1, noise, noise) }.unwrap();
    CompiledModel::new(callbacks, vec![-1.02, 0.9702, 0.178]).unwrap()
}

pub unsafe extern "C" fn initial(
    n: i64,
    x: *mut f64,
    _d: i64,
    p: *const f64,
    _np: i64,
    z: *const f64,
    _nz: i64,
    _u: *const f64,
    _nu: i64,
) -> i64 {
    let (mu, rho, sigma) = (*p, *p.add(1), *p.add(2));
    for i in 0..n as usize {
        *x.add(i) = mu + sigma / (1.0 - rho * rho).sqrt() * *z.add(i);
    }
    0
}

pub unsafe extern "C" fn transition(
    _t: i64,
    n: i64,
    xp: *const f64,
    x: *mut f64,
    _d: i64,
    p: *const f64,
    _np: i64,
    z: *const f64,
    _nz: i64,
    _u: *const f64,
    _nu: i64,
) -> i64 {
    let (mu, rho, sigma) = (*p, *p.add(1), *p.add(2));
    for i in 0..n as usize {
        *x.add(i) = mu + rho * (*xp.add(i) - mu) + sigma * *z.add(i);
    }
    0
}

pub unsafe extern "C" fn log_likelihood(
    _t: i64,
    n: i64,
    x: *const f64,
    _d: i64,
    y: *const f64,
    _dy: i64,
    _p: *const f64,
    _np: i64,
    out: *mut f64,
) -> i64 {
    let y = *y;
    for i in 0..n as usize {
        let x = *x.add(i);
        *out.add(i) = -0.5 * (1.837_877_066_409_345_3 + x + y * y * (-x).exp());
    }
    0
}
