//! The 2-D linear-Gaussian model (constant velocity, position observed) that
//! the bootstrap bench and `examples/profile_bootstrap.rs` both run, with its
//! observations. Shared by `#[path]`: benches and examples are separate crates.
use nalgebra::{DMatrix, DVector};
use pfpendulum::model::LinearGaussianModel;

/// The model and `steps` observations simulated from seed 9.
pub fn model_and_observations(steps: usize) -> (LinearGaussianModel, Vec<f64>) {
    let model = LinearGaussianModel::new(
        DMatrix::from_row_slice(2, 2, &[1.0, 0.1, 0.0, 1.0]),
        DMatrix::identity(2, 2),
        DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
        DMatrix::from_row_slice(2, 2, &[0.01, 0.0, 0.0, 0.01]),
        DMatrix::from_row_slice(1, 1, &[0.25]),
        DVector::zeros(2),
        DMatrix::identity(2, 2),
    )
    .expect("a valid model");
    let (_, ys) = model
        .simulate(steps, &mut pfpendulum::rng::from_seed(9))
        .expect("a valid simulation");
    (model, ys)
}
