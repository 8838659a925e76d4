//! The names an episode is configured and reported with: which plant, which
//! law, and why the episode ended.

use crate::named::named_enum;

named_enum! {
    /// Which plant an episode runs on.
    pub enum PlantKind ("plant") {
        /// Eqs (3)-(4) integrated by [`Scenario::integrator`](super::Scenario::integrator).
        Analytic = "analytic",
        /// The rapier2d world with debris.
        World = "world",
    }
}

named_enum! {
    /// Which law controls the cart.
    pub enum ControllerKind ("controller") {
        /// Eqs (5)-(6): [`EomController`](crate::control::EomController).
        Eom = "eom",
        /// Eqs (7)-(9), control by the likelihood-sharing filter:
        /// [`PfController`](crate::control::PfController).
        Pf = "pf",
        /// The full-state LQR: [`LqrController`](crate::control::LqrController).
        Lqr = "lqr",
        /// No force.
        None = "none",
    }
}

named_enum! {
    /// Why an episode ended.
    pub enum EndReason ("end reason") {
        /// The duration was reached with the pole up and the cart on the track.
        Duration = "duration",
        /// |φ| exceeded π/2.
        Fallen = "fallen",
        /// |p| exceeded the track's half-length.
        OffTrack = "off_track",
        /// The controller's force was non-finite, or the plant diverged under
        /// a finite one (the episode then ends on the last finite state).
        NonFinite = "non_finite",
        /// The physics engine panicked; the episode stopped where it was.
        EnginePanic = "engine_panic",
    }
}

named_enum! {
    /// What the controller reads: the true state, or an estimate of it from
    /// the measurements `y = [p̃, φ̃]`.
    pub enum EstimatorKind ("estimator") {
        /// The true state `[p, ṗ, φ, φ̇]` (the LQR as a full-state baseline).
        None = "none",
        /// A Kalman filter on the linearised plant:
        /// [`KalmanEstimator`](crate::control::KalmanEstimator).
        Kalman = "kalman",
        /// A bootstrap particle filter on the nonlinear eqs (3)-(4):
        /// [`ParticleEstimator`](crate::control::ParticleEstimator).
        Bootstrap = "bootstrap",
    }
}
