//! [`Scenario`]: everything an episode depends on, declared once.
//!
//! Each field is one entry of [`scenario_fields!`]: its doc, name, type,
//! default, unit and the rule its values obey. From that one entry come the
//! Rust struct and its [`Default`], the per-field validation, [`Scenario::FIELDS`]
//! (what the docs' field table and the Python stubs are generated from), and,
//! in the bindings, the Python constructor's keywords, getters, `to_dict` and
//! signature. Adding a field is one entry here, plus its use where it acts.
//!
//! [`Default`] is the paper's setting where it gives one (section V-A's
//! cart-pole, 500 particles, eqs (7)-(9), 22 pieces of 5 mm debris) and a
//! documented choice elsewhere (docs/interpretation.md).

use std::f64::consts::PI;
use std::hash::{Hash, Hasher};

use rand::RngCore;

use super::cost;
use super::field::{Check, Field, FieldInfo};
use super::kinds::{ControllerKind, EstimatorKind, PlantKind};
use crate::control::lqr::LqrConfig;
use crate::control::pf::PfConfig;
use crate::control::{
    AngleInput, Controller, EomController, Estimator, ForceSign, KalmanConfig, KalmanEstimator,
    LawOptions, LqrController, ParticleConfig, ParticleEstimator, PfController, PositionSignal,
    Zero,
};
use crate::filter::{Scheme, SharedConfig};
use crate::plant::{
    skid_keep_out, CartCcd, CartPole, CartPoleParams, DebrisConfig, DebrisLayout, Integrator,
    Plant, State, WorldBuilder, WorldPreset, INITIAL_ANGLE,
};
use crate::{rng, Error, Result};

/// The most integration substeps a control step may have.
pub const MAX_SUBSTEPS: usize = 1000;

/// The most rapier solver iterations a world step may have.
pub const MAX_SOLVER_ITERATIONS: usize = 1000;

/// The largest sensor noise standard deviation, rad.
pub const MAX_SENSOR_NOISE: f64 = PI;

/// The largest position sensor noise standard deviation, m.
pub const MAX_POSITION_NOISE: f64 = 1000.0;

/// The stream of a seed the estimator draws from (a particle filter's draws).
pub const ESTIMATOR_STREAM: u32 = 5;

/// The stream of a seed the start is drawn from (`initial_spread`).
pub const INITIAL_STREAM: u32 = 6;

/// The widest `initial_spread` of a component (m, m/s, rad, rad/s).
pub const MAX_INITIAL_SPREAD: f64 = 1000.0;

/// The most particles the bootstrap estimator may have.
pub const MAX_ESTIMATOR_PARTICLES: usize = 10_000_000;

/// Calls `$callback!` with every field of [`Scenario`], one entry a field:
///
/// ```text
/// /// doc (first line: the summary)
/// name: Type = default, unit "unit", check Check::Rule;
/// ```
///
/// The default is a literal of `<Type as Field>::Literal` (a name for the
/// named enums). The order is the order of `to_dict`, `repr` and the docs.
macro_rules! scenario_fields {
    ($callback:ident) => {
        $callback! {
            /// The plant: "analytic" (eqs (3)-(4), integrated) or "world" (the rapier2d
            /// world with debris; the paper ran PhysX).
            plant: PlantKind = "world", unit "", check Check::Any;
            /// Whose engine defaults the world takes: "rapier" (this package's tuning),
            /// "physx2" or "physx3" (the PhysX SDK's; docs/interpretation.md).
            world_preset: WorldPreset = "rapier", unit "", check Check::Any;
            /// The law: "eom" (eqs 5-6), "pf" (eqs 7-9, the paper's method), "lqr"
            /// (full-state baseline) or "none".
            controller: ControllerKind = "pf", unit "", check Check::Any;
            /// K, particles per set of the pf law's filter (section V-D).
            n_particles: usize = 500, unit "", check SharedConfig::N_PARTICLES;
            /// Where the debris lies (world only): "patch" (debris_count pieces over
            /// debris_spread) or "endless" (debris_per_metre along the whole track).
            debris_layout: DebrisLayout = "patch", unit "", check Check::Any;
            /// Pieces of debris in the patch (the analytic plant has none).
            debris_count: usize = 22, unit "", check DebrisConfig::COUNT;
            /// Pieces per metre of the endless field (11: the patch's 22 over 2 m); at
            /// most 1 / (3 debris_size).
            debris_per_metre: f64 = 11.0, unit "1/m", check DebrisConfig::PER_METRE;
            /// Side of each square debris piece (the paper's 5 mm and 10 mm).
            debris_size: f64 = 0.005, unit "m", check DebrisConfig::SIDE;
            /// Control period: one sensor reading and one force per dt.
            dt: f64 = 0.02, unit "s", check Check::Positive;
            /// Episode length; it may end earlier (fallen, off the track, non-finite).
            duration: f64 = 20.0, unit "s", check Check::Positive;
            /// φ at t = 0, from upright.
            initial_angle: f64 = 0.1, unit "rad", check INITIAL_ANGLE;
            /// φ̇ at t = 0.
            initial_angular_velocity: f64 = 0.0, unit "rad/s", check Check::Finite;
            /// The cart's p at t = 0 (inside the track).
            initial_position: f64 = 0.0, unit "m", check Check::Finite;
            /// The cart's ṗ at t = 0.
            initial_velocity: f64 = 0.0, unit "m/s", check Check::Finite;
            /// Half-widths of a uniform draw added to each component of the start
            /// [initial_position, initial_velocity, initial_angle,
            /// initial_angular_velocity] (m, m/s, rad, rad/s),
            /// per episode from the seed's own stream: gymnasium's CartPole draws
            /// each in ±0.05. All 0 (the default): the fixed start, nothing drawn.
            initial_spread: (f64, f64, f64, f64) = (0.0, 0.0, 0.0, 0.0), unit "m, m/s, rad, rad/s", check Check::Within(0.0, MAX_INITIAL_SPREAD);
            /// Standard deviation of the sensor's Gaussian noise on φ (0: PhysX reads
            /// φ exactly).
            sensor_noise: f64 = 0.0, unit "rad", check Check::Within(0.0, MAX_SENSOR_NOISE);
            /// Standard deviation of the position sensor's Gaussian noise on the cart's
            /// p (0: read exactly); its own seeded stream, so 0 changes nothing.
            position_noise: f64 = 0.0, unit "m", check Check::Within(0.0, MAX_POSITION_NOISE);
            /// The seed of every random stream (debris layout, sensor, filter); None
            /// in Python draws one from the OS.
            seed: u64 = 0, unit "", check Check::Any;
            /// What p means in eqs (6) and (9): "cart" (the cart's position) or
            /// "pole_offset" (l·sin φ, what Figs 7, 9, 11 plot).
            position_signal: PositionSignal = "pole_offset", unit "", check Check::Any;
            /// The angle fed to f1 in eq (6) and to the filter in eq (7): "signed" φ or
            /// "abs" |φ|.
            angle_input: AngleInput = "abs", unit "", check Check::Any;
            /// The paper's f against our force: "as_written" (literal) or "flipped".
            force_sign: ForceSign = "as_written", unit "", check Check::Any;
            /// A factor on eq (6)'s output: the unit of f1 in newtons.
            force_scale: f64 = 1.0, unit "N", check LawOptions::FORCE_SCALE;
            /// The largest |force| the actuator gives; larger forces are clipped.
            /// None: no limit (the paper states none).
            force_limit: Option<f64> = None, unit "N", check LawOptions::FORCE_LIMIT;
            /// r of eq (9), newtons per unit of f̂.
            pf_gain: f64 = 5.0, unit "N", check Check::Positive;
            /// The initial range of φ̂, eq (7).
            pf_angle_range: (f64, f64) = (0.0, 0.5), unit "rad", check SharedConfig::RANGE;
            /// The initial range of f̂, eq (8), in the paper's force units.
            pf_force_range: (f64, f64) = (0.0, 10.0), unit "", check SharedConfig::RANGE;
            /// The random-walk standard deviations of φ̂ and f̂ per step (step 2); the
            /// paper gives none.
            pf_process_std: (f64, f64) = (0.01, 0.2), unit "rad, f̂ units", check SharedConfig::PROCESS_STD;
            /// The standard deviation of the Gaussian likelihood of step 5; the paper
            /// gives none.
            pf_observation_std: f64 = 0.02, unit "rad", check SharedConfig::OBSERVATION_STD;
            /// The resampling scheme of step 7.
            pf_resampling: Scheme = "systematic", unit "", check Check::Any;
            /// The diagonal of the LQR's state weight Q for [p, ṗ, φ, φ̇].
            lqr_q: (f64, f64, f64, f64) = (1.0, 1.0, 10.0, 1.0), unit "1/m², s²/m², 1/rad², s²/rad²", check Check::NonNegative;
            /// The LQR's force weight R.
            lqr_r: f64 = 0.1, unit "1/N²", check Check::Positive;
            /// What the LQR reads: "none" (the true state), "kalman" (the Kalman
            /// filter's estimate from the measurements [p̃, φ̃]: LQG) or "bootstrap" (a
            /// bootstrap particle filter's, on the nonlinear eqs (3)-(4)). The eom and
            /// pf laws read their own inputs and refuse an estimator.
            estimator: EstimatorKind = "none", unit "", check Check::Any;
            /// The estimator's process-noise standard deviations on [p, ṗ, φ, φ̇] over
            /// one control period, one for both filters: the smallest 10^k times the
            /// undisturbed world's one-step model error at which the LQR on either
            /// keeps the pole up undisturbed (`python docs/estimator_noise.py`).
            estimator_process_std: (f64, f64, f64, f64) = (2e-3, 2e-3, 1e-3, 3e-2), unit "m, m/s, rad, rad/s", check Check::NonNegative;
            /// The estimator's measurement-noise standard deviation on p̃; None: the
            /// position sensor's (position_noise), which must then be > 0.
            estimator_position_std: Option<f64> = None, unit "m", check Check::Positive;
            /// The estimator's measurement-noise standard deviation on φ̃; None: the
            /// angle sensor's (sensor_noise), which must then be > 0.
            estimator_angle_std: Option<f64> = None, unit "rad", check Check::Positive;
            /// The standard deviations of the estimator's initial error on [p, ṗ, φ,
            /// φ̇]; it starts from the initial state (the centre of `initial_spread`:
            /// the drawn start is unknown to it).
            estimator_initial_std: (f64, f64, f64, f64) = (0.01, 0.01, 0.01, 0.01), unit "m, m/s, rad, rad/s", check Check::NonNegative;
            /// K, the bootstrap estimator's particles.
            estimator_particles: usize = 1000, unit "", check Check::Count(1, MAX_ESTIMATOR_PARTICLES);
            /// The bootstrap estimator's integrator of eqs (3)-(4): "euler",
            /// "semi-implicit" or "rk4" (it does not know the plant's).
            estimator_integrator: Integrator = "rk4", unit "", check Check::Any;
            /// The bootstrap estimator's integration steps a control period.
            estimator_substeps: usize = 1, unit "", check Check::Count(1, MAX_SUBSTEPS);
            /// The bootstrap estimator's per-step probability of a jump in ṗ and φ̇
            /// (a debris hit); 0: a Gaussian filter.
            estimator_jump_probability: f64 = 0.0, unit "", check Check::Within(0.0, 1.0);
            /// The standard deviations of the jump on [ṗ, φ̇].
            estimator_jump_std: (f64, f64) = (0.1, 1.0), unit "m/s, rad/s", check Check::NonNegative;
            /// The bootstrap estimator's resampling scheme.
            estimator_resampling: Scheme = "systematic", unit "", check Check::Any;
            /// The bootstrap estimator resamples when its ESS falls below this
            /// fraction of K (1: every step, 0: never).
            estimator_ess_threshold: f64 = 0.5, unit "", check Check::Within(0.0, 1.0);
            /// l, the pivot to the pole's centre of mass (half the rod).
            pole_half_length: f64 = 0.5, unit "m", check CartPoleParams::POLE_HALF_LENGTH;
            /// m, the pole's mass.
            pole_mass: f64 = 0.3, unit "kg", check CartPoleParams::POLE_MASS;
            /// m_c, the cart's mass.
            cart_mass: f64 = 3.0, unit "kg", check CartPoleParams::CART_MASS;
            /// g, the acceleration of gravity.
            gravity: f64 = 9.8, unit "m/s²", check CartPoleParams::GRAVITY;
            /// Viscous damping torque of the hinge (torque -b_h φ̇ on the pole); eqs
            /// (3)-(4) have none.
            hinge_damping: f64 = 0.0, unit "N·m·s/rad", check CartPoleParams::HINGE_DAMPING;
            /// Viscous damping force on the cart (force -b_c ṗ).
            cart_damping: f64 = 0.0, unit "N·s/m", check CartPoleParams::CART_DAMPING;
            /// The analytic plant's integrator: "euler", "semi-implicit" or "rk4" (the
            /// world ignores it).
            integrator: Integrator = "rk4", unit "", check Check::Any;
            /// Integrator or rapier steps per control step; None: the plant's (4
            /// for the analytic plant; for the world the preset's, the cheapest
            /// step docs/convergence.md calls converged: 4 under "rapier", 8 under
            /// the PhysX presets).
            substeps: Option<usize> = None, unit "", check Check::Count(1, MAX_SUBSTEPS);
            /// Rapier solver iterations per step (world only); None: the preset's (8
            /// under "rapier", 4 under "physx2" and "physx3").
            solver_iterations: Option<usize> = None, unit "", check Check::Count(1, MAX_SOLVER_ITERATIONS);
            /// Rapier's continuous collision detection on the cart (world only): "off",
            /// "soft" (contacts predicted as far as the cart moves in a rapier step)
            /// or "full" (swept). Off: at the default steps no piece passes through a
            /// skid more often than at 16 substeps, and either CCD changes the
            /// verdicts (docs/convergence.md).
            cart_ccd: CartCcd = "off", unit "", check Check::Any;
            /// Friction coefficient of the cart's skids (world only).
            cart_friction: f64 = 0.0, unit "", check WorldBuilder::CART_FRICTION;
            /// Friction coefficient of the ground (world only); None: the preset's
            /// (0.8 under "rapier", 0.5 under the PhysX presets).
            ground_friction: Option<f64> = None, unit "", check WorldBuilder::GROUND_FRICTION;
            /// The interval of x the patch of debris lies in (world only).
            debris_spread: (f64, f64) = (-1.0, 1.0), unit "m", check DebrisConfig::SPREAD;
            /// Areal density of the debris (rapier2d's bodies are 2-D): a 5 mm piece
            /// weighs 25 g at the default.
            debris_density: f64 = 1000.0, unit "kg/m²", check DebrisConfig::DENSITY;
            /// Friction coefficient of the debris with the ground and the cart; None:
            /// the preset's (0.8 under "rapier", 0.5 under the PhysX presets).
            debris_friction: Option<f64> = None, unit "", check DebrisConfig::FRICTION;
            /// The track's half-length: |p| beyond it ends the episode.
            track_half_length: f64 = 5.0, unit "m", check Check::Positive;
            /// Record every body's pose every this many control steps (and at the last
            /// row), for drawing frames; 0 records none.
            pose_every: usize = 0, unit "", check Check::Count(0, usize::MAX);
        }
    };
}
#[cfg(feature = "python")]
pub(crate) use scenario_fields;

/// The doc comment's first line.
macro_rules! first_line {
    ($first:literal $($rest:literal)*) => {
        $first
    };
}

macro_rules! define_scenario {
    ($(
        $(#[doc = $doc:literal])+
        $name:ident : $ty:ty = $default:expr, unit $unit:literal, check $check:expr;
    )+) => {
        /// Everything an episode depends on: a plain value. [`Default`] is the
        /// paper's setting where it gives one. [`Scenario::validate`] checks every
        /// field, whichever plant and controller are chosen.
        #[derive(Debug, Clone, PartialEq)]
        pub struct Scenario {
            $( $(#[doc = $doc])+ pub $name: $ty, )+
        }

        impl Default for Scenario {
            fn default() -> Self {
                Self { $( $name: <$ty as Field>::from_literal($default), )+ }
            }
        }

        impl Scenario {
            /// Every field's description, in declaration order.
            pub const FIELDS: &'static [FieldInfo] = &[$(
                FieldInfo {
                    name: stringify!($name),
                    rust_type: stringify!($ty),
                    default: stringify!($default),
                    unit: $unit,
                    check: $check,
                    summary: first_line!($($doc)+),
                    doc: concat!($($doc, "\n"),+),
                },
            )+];

            /// Each field against its own rule.
            fn check_fields(&self) -> Result<()> {
                $( Field::check(&self.$name, stringify!($name), $check)?; )+
                Ok(())
            }
        }

        /// Hashes agree with `==`: `-0.0` hashes as `0.0`.
        impl Hash for Scenario {
            fn hash<H: Hasher>(&self, state: &mut H) {
                $( Field::hash_into(&self.$name, state); )+
            }
        }
    };
}

scenario_fields!(define_scenario);

impl Scenario {
    /// Validates every field (all of them, whichever plant and controller are
    /// chosen), naming the one at fault: each field's own rule, then the rules
    /// between fields, then whether the run's cost is bounded
    /// ([`cost::check`]). A scenario that passes runs to its end.
    pub fn validate(&self) -> Result<()> {
        self.check_fields()?;
        self.check_spread()?;
        self.params().validate()?;
        self.debris().validate()?;
        self.law().validate()?;
        self.pf_config()
            .filter
            .validate()
            .map_err(rename_pf_error)?;
        self.check_estimator()?;
        cost::check(self)?;
        if self.controller == ControllerKind::Lqr {
            // The Riccati solution exists or not for the whole run: find out now.
            LqrController::new(
                &self.params(),
                self.dt,
                &self.lqr_config(),
                self.law().force_limit,
            )?;
        }
        Ok(())
    }

    /// The number of control steps, `duration / dt`, rounded to the nearest.
    pub fn steps(&self) -> f64 {
        (self.duration / self.dt).round()
    }

    /// The centre of the start, `[initial_position, initial_velocity,
    /// initial_angle, initial_angular_velocity]`.
    pub fn start_centre(&self) -> State {
        [
            self.initial_position,
            self.initial_velocity,
            self.initial_angle,
            self.initial_angular_velocity,
        ]
    }

    /// This scenario started at `x` exactly: the four start fields set to it
    /// and no spread.
    pub fn started_at(&self, x: State) -> Self {
        Self {
            initial_position: x[0],
            initial_velocity: x[1],
            initial_angle: x[2],
            initial_angular_velocity: x[3],
            initial_spread: (0.0, 0.0, 0.0, 0.0),
            ..self.clone()
        }
    }

    /// The episode's initial state: [`Self::start_centre`], plus a uniform draw
    /// in ±`initial_spread` on each component from the seed's stream
    /// [`INITIAL_STREAM`] (nothing drawn when the spread is all 0).
    pub fn initial_state(&self) -> State {
        let mut x = self.start_centre();
        let (a, b, c, d) = self.initial_spread;
        let s = [a, b, c, d];
        if s.iter().all(|&w| w == 0.0) {
            return x;
        }
        let mut rng = rng::stream(self.seed, INITIAL_STREAM);
        for (xi, w) in x.iter_mut().zip(s) {
            // One draw a component, the zero ones too, so that a component's
            // draw does not depend on which others are spread.
            let u: f64 = rand::Rng::random_range(&mut rng, -1.0..=1.0);
            *xi += w * u;
        }
        x
    }

    /// The drawn start's angle stays inside the fall check, whatever the draw.
    fn check_spread(&self) -> Result<()> {
        let reach = self.initial_angle.abs() + self.initial_spread.2;
        if reach >= std::f64::consts::FRAC_PI_2 {
            return Err(Error::invalid(
                "initial_spread",
                format!(
                    "|initial_angle| + the angle's spread must be below π/2 (a start \
                     can be drawn past the fall), got {reach}"
                ),
            ));
        }
        Ok(())
    }

    /// The cart-pole's physical parameters.
    pub fn params(&self) -> CartPoleParams {
        CartPoleParams {
            pole_half_length: self.pole_half_length,
            pole_mass: self.pole_mass,
            cart_mass: self.cart_mass,
            gravity: self.gravity,
            hinge_damping: self.hinge_damping,
            cart_damping: self.cart_damping,
        }
    }

    /// The debris of the world plant.
    pub fn debris(&self) -> DebrisConfig {
        DebrisConfig {
            layout: self.debris_layout,
            count: self.debris_count,
            side: self.debris_size,
            spread: self.debris_spread,
            per_metre: self.debris_per_metre,
            density: self.debris_density,
            friction: self.debris_friction,
        }
    }

    /// The readings of eqs (6) and (9) and the force limit.
    pub fn law(&self) -> LawOptions {
        LawOptions {
            position: self.position_signal,
            angle_input: self.angle_input,
            force_sign: self.force_sign,
            force_scale: self.force_scale,
            force_limit: self.force_limit.unwrap_or(f64::INFINITY),
        }
    }

    /// The pf law's filter and gain r.
    pub fn pf_config(&self) -> PfConfig {
        PfConfig {
            filter: SharedConfig {
                n_particles: self.n_particles,
                ranges: vec![self.pf_angle_range, self.pf_force_range],
                process_std: vec![self.pf_process_std.0, self.pf_process_std.1],
                observation_std: self.pf_observation_std,
                scheme: self.pf_resampling,
            },
            gain: self.pf_gain,
        }
    }

    /// The LQR's weights.
    pub fn lqr_config(&self) -> LqrConfig {
        let (a, b, c, d) = self.lqr_q;
        LqrConfig {
            q: [a, b, c, d],
            r: self.lqr_r,
        }
    }

    /// The plant this scenario runs on, built afresh.
    pub fn build_plant(&self) -> Result<Box<dyn Plant + Send>> {
        Ok(match self.plant {
            PlantKind::Analytic => Box::new(CartPole::new(
                self.params(),
                self.integrator,
                self.resolved_substeps(),
                self.initial_state(),
            )?),
            PlantKind::World => {
                let world = WorldBuilder::new()
                    .params(self.params())
                    .debris_config(self.debris())
                    .preset(self.world_preset)
                    .cart_friction(self.cart_friction)
                    .substeps(self.resolved_substeps())
                    .ccd(self.cart_ccd)
                    .initial_state(self.initial_state())
                    .seed(self.seed);
                let world = match self.ground_friction {
                    Some(mu) => world.ground_friction(mu),
                    None => world,
                };
                let world = match self.solver_iterations {
                    Some(n) => world.solver_iterations(n),
                    None => world,
                };
                Box::new(world.build()?)
            }
        })
    }

    /// The integrator or rapier steps a control step takes: the field's, or
    /// the plant's default (the analytic plant's 4, the world preset's).
    pub fn resolved_substeps(&self) -> usize {
        self.substeps.unwrap_or(match self.plant {
            PlantKind::Analytic => CartPole::DEFAULT_SUBSTEPS,
            PlantKind::World => self.world_preset.settings().substeps,
        })
    }

    /// The solver iterations the world runs: the field's, or the preset's.
    pub fn resolved_solver_iterations(&self) -> usize {
        self.solver_iterations
            .unwrap_or(self.world_preset.settings().solver_iterations)
    }

    /// The world's debris at the start whose centre lies in `[x_min, x_max)`:
    /// each piece's centre `[x, y]` (m), in increasing x, for either layout
    /// (an empty list for the analytic plant, which has none). The same pieces
    /// as the episode's world starts with.
    ///
    /// # Errors
    /// For a bad scenario or interval (`x_min > x_max`, NaN ends, an endless
    /// field's infinite or too long interval).
    pub fn debris_layout(&self, x_min: f64, x_max: f64) -> Result<Vec<[f64; 2]>> {
        self.check_fields()?;
        let d = self.debris();
        d.validate()?;
        crate::plant::debris::check_interval(x_min, x_max, None)?;
        if self.plant == PlantKind::Analytic {
            return Ok(Vec::new());
        }
        let keep_out = skid_keep_out(d.side, self.initial_state()[0]);
        let xs = d.pieces_in(self.seed, &keep_out, x_min, x_max)?;
        Ok(xs.into_iter().map(|x| [x, 0.5 * d.side]).collect())
    }

    /// The estimator's measurement-noise standard deviations `[p̃, φ̃]`: the
    /// named fields where given, else the sensors'.
    ///
    /// # Errors
    /// Naming the field, when neither gives a positive value: an estimator
    /// with a noiseless sensor has a degenerate likelihood.
    pub fn estimator_measurement_std(&self) -> Result<[f64; 2]> {
        let pick = |field: Option<f64>, sensor: f64, name: &str, sensor_name: &str| match field {
            Some(v) => Ok(v),
            None if sensor > 0.0 => Ok(sensor),
            None => Err(Error::invalid(
                name,
                format!(
                    "the estimator needs a positive measurement noise: {sensor_name} is 0 \
                         (the sensor reads exactly), so give {name}"
                ),
            )),
        };
        Ok([
            pick(
                self.estimator_position_std,
                self.position_noise,
                "estimator_position_std",
                "position_noise",
            )?,
            pick(
                self.estimator_angle_std,
                self.sensor_noise,
                "estimator_angle_std",
                "sensor_noise",
            )?,
        ])
    }

    /// The Kalman estimator's noise model.
    ///
    /// # Errors
    /// As [`Self::estimator_measurement_std`].
    pub fn kalman_config(&self) -> Result<KalmanConfig> {
        let four = |(a, b, c, d): (f64, f64, f64, f64)| [a, b, c, d];
        Ok(KalmanConfig {
            process_std: four(self.estimator_process_std),
            measurement_std: self.estimator_measurement_std()?,
            initial_std: four(self.estimator_initial_std),
        })
    }

    /// The rules of an estimator: only the LQR reads one, and it needs a
    /// positive measurement noise.
    fn check_estimator(&self) -> Result<()> {
        if self.estimator == EstimatorKind::None {
            return Ok(());
        }
        if matches!(self.controller, ControllerKind::Eom | ControllerKind::Pf) {
            return Err(Error::invalid(
                "estimator",
                format!(
                    "the {} law reads the paper's inputs (the sensed angle, and p and φ̇ from the \
                     plant), not a state estimate: estimator {:?} is for controller \"lqr\" (or \
                     a controller of your own)",
                    self.controller.name(),
                    self.estimator.name()
                ),
            ));
        }
        match self.estimator {
            EstimatorKind::Kalman => self.kalman_config()?.validate(),
            _ => self.particle_config()?.validate(),
        }
    }

    /// The bootstrap estimator's settings.
    ///
    /// # Errors
    /// As [`Self::estimator_measurement_std`].
    pub fn particle_config(&self) -> Result<ParticleConfig> {
        let four = |(a, b, c, d): (f64, f64, f64, f64)| [a, b, c, d];
        Ok(ParticleConfig {
            n_particles: self.estimator_particles,
            integrator: self.estimator_integrator,
            substeps: self.estimator_substeps,
            process_std: four(self.estimator_process_std),
            measurement_std: self.estimator_measurement_std()?,
            initial_std: four(self.estimator_initial_std),
            jump_probability: self.estimator_jump_probability,
            jump_std: [self.estimator_jump_std.0, self.estimator_jump_std.1],
            scheme: self.estimator_resampling,
            ess_threshold: self.estimator_ess_threshold,
        })
    }

    /// The estimator this scenario's controller reads, built afresh (None for
    /// `estimator = "none"`: the true state).
    ///
    /// # Errors
    /// As [`Self::validate`] for the estimator's fields.
    pub fn build_estimator(&self) -> Result<Option<Box<dyn Estimator + Send>>> {
        Ok(match self.estimator {
            EstimatorKind::None => None,
            EstimatorKind::Kalman => Some(Box::new(KalmanEstimator::new(
                &self.params(),
                self.dt,
                self.start_centre(),
                &self.kalman_config()?,
            )?)),
            EstimatorKind::Bootstrap => Some(Box::new(ParticleEstimator::new(
                &self.params(),
                self.dt,
                self.start_centre(),
                &self.particle_config()?,
                rng::stream(self.seed, ESTIMATOR_STREAM).next_u64(),
            )?)),
        })
    }

    /// The controller this scenario runs, built afresh.
    pub fn build_controller(&self) -> Result<Box<dyn Controller + Send>> {
        Ok(match self.controller {
            ControllerKind::Eom => Box::new(EomController::new(self.params(), self.law())?),
            ControllerKind::Pf => {
                let seed = rng::stream(self.seed, 2).next_u64();
                Box::new(PfController::new(
                    self.params(),
                    self.law(),
                    self.pf_config(),
                    seed,
                )?)
            }
            ControllerKind::Lqr => Box::new(LqrController::new(
                &self.params(),
                self.dt,
                &self.lqr_config(),
                self.law().force_limit,
            )?),
            ControllerKind::None => Box::new(Zero),
        })
    }
}

/// The filter's own field names are reported under the scenario's `pf_` names.
fn rename_pf_error(e: Error) -> Error {
    let Some(name) = e.argument().map(str::to_owned) else {
        return e;
    };
    let renamed = match name.as_str() {
        n if n.starts_with("ranges[0]") => n.replacen("ranges[0]", "pf_angle_range", 1),
        n if n.starts_with("ranges[1]") => n.replacen("ranges[1]", "pf_force_range", 1),
        n if n.starts_with("process_std") => format!("pf_{n}"),
        "observation_std" => "pf_observation_std".into(),
        n => n.into(),
    };
    e.renamed(&renamed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::MAX_DEBRIS;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn every_default_is_valid() {
        Scenario::default().validate().unwrap();
    }

    /// The sub-configurations' own defaults (for users of the plant and
    /// controller constructors) are the scenario's: one setting, not two.
    #[test]
    fn the_parts_defaults_agree_with_the_scenario() {
        let s = Scenario::default();
        assert_eq!(s.params(), CartPoleParams::default());
        assert_eq!(s.law(), LawOptions::default());
        assert_eq!(s.lqr_config(), LqrConfig::default());
        assert_eq!(s.pf_config().filter, SharedConfig::default());
        assert_eq!(s.pf_config(), PfConfig::default());
        // The world's default has no debris; the scenario's is experiment 1's 22.
        assert_eq!(
            s.debris(),
            DebrisConfig {
                count: 22,
                ..DebrisConfig::default()
            }
        );
        assert_eq!(s.world_preset, WorldPreset::default());
        assert_eq!(s.resolved_solver_iterations(), 8);
    }

    #[test]
    fn every_field_is_described_once() {
        let mut names: Vec<_> = Scenario::FIELDS.iter().map(|f| f.name).collect();
        let n = names.len();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), n);
        for f in Scenario::FIELDS {
            assert!(!f.summary.trim().is_empty(), "{} has no doc", f.name);
        }
    }

    /// The field table declares each field's rule, and the parts (the
    /// cart-pole's parameters, the debris, the law, the filter) enforce their
    /// own for callers of their constructors. Where both speak of one value
    /// they must agree: the table is what docs/scenario.md tells users.
    #[test]
    fn the_field_rules_agree_with_the_parts_own_validation() {
        let values = [
            0.0,
            -0.0,
            5e-324,
            1e-101,
            1e-100,
            0.3,
            -0.3,
            1.0,
            1e100,
            1e101,
            f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        type Set = fn(&mut Scenario, f64);
        type Part = fn(&Scenario) -> Result<()>;
        let params: Part = |s| s.params().validate();
        let debris: Part = |s| s.debris().validate();
        let law: Part = |s| s.law().validate();
        let filter: Part = |s| s.pf_config().filter.validate();
        let cases: [(&str, Set, Part); 18] = [
            ("pole_half_length", |s, v| s.pole_half_length = v, params),
            ("pole_mass", |s, v| s.pole_mass = v, params),
            ("cart_mass", |s, v| s.cart_mass = v, params),
            ("gravity", |s, v| s.gravity = v, params),
            ("hinge_damping", |s, v| s.hinge_damping = v, params),
            ("cart_damping", |s, v| s.cart_damping = v, params),
            ("debris_size", |s, v| s.debris_size = v, debris),
            ("debris_density", |s, v| s.debris_density = v, debris),
            (
                "debris_friction",
                |s, v| s.debris_friction = Some(v),
                debris,
            ),
            ("debris_per_metre", |s, v| s.debris_per_metre = v, debris),
            ("force_scale", |s, v| s.force_scale = v, law),
            ("force_limit", |s, v| s.force_limit = Some(v), law),
            (
                "pf_observation_std",
                |s, v| s.pf_observation_std = v,
                filter,
            ),
            ("pf_process_std[0]", |s, v| s.pf_process_std.0 = v, filter),
            (
                "pf_angle_range[0]",
                |s, v| s.pf_angle_range.0 = v.min(0.5),
                filter,
            ),
            (
                "pf_angle_range[1]",
                |s, v| s.pf_angle_range.1 = v.max(0.0),
                filter,
            ),
            (
                "pf_force_range[0]",
                |s, v| s.pf_force_range.0 = v.min(10.0),
                filter,
            ),
            (
                "pf_force_range[1]",
                |s, v| s.pf_force_range.1 = v.max(0.0),
                filter,
            ),
        ];
        for (name, set, part) in cases {
            for v in values {
                if name == "force_limit" && v == f64::INFINITY {
                    // The law takes an infinite limit for none; the scenario
                    // says none with None, and refuses inf as a value.
                    continue;
                }
                let mut s = Scenario {
                    // One piece and the widest finite spread, so that the
                    // rules between fields (size and count against the
                    // spread) stay out of the way of each field's own.
                    debris_count: 1,
                    debris_spread: (-f64::MAX / 2.0, f64::MAX / 2.0),
                    ..Scenario::default()
                };
                set(&mut s, v);
                assert_eq!(
                    s.check_fields().is_ok(),
                    part(&s).is_ok(),
                    "{name} = {v:e}: table {:?}, part {:?}",
                    s.check_fields(),
                    part(&s)
                );
            }
        }
    }

    fn hash(s: &Scenario) -> u64 {
        let mut h = std::collections::hash_map::DefaultHasher::new();
        s.hash(&mut h);
        h.finish()
    }

    /// The start: fixed without a spread (nothing drawn), and with one a draw
    /// within it from the seed alone; a spread that could start past π/2 is
    /// refused by name.
    #[test]
    fn the_start_is_drawn_within_its_spread_from_the_seed() {
        let fixed = Scenario::default();
        assert_eq!(fixed.initial_state(), [0.0, 0.0, 0.1, 0.0]);
        let spread = Scenario {
            initial_spread: (0.5, 0.0, 0.05, 1.0),
            seed: 3,
            ..Scenario::default()
        };
        let x = spread.initial_state();
        assert_eq!(x, spread.clone().initial_state());
        assert!(
            x[0].abs() <= 0.5 && x[1] == 0.0 && (x[2] - 0.1).abs() <= 0.05 && x[3].abs() <= 1.0
        );
        let other = Scenario {
            seed: 4,
            ..spread.clone()
        };
        assert_ne!(other.initial_state(), x);
        assert_eq!(spread.start_centre(), fixed.initial_state());
        let at = spread.started_at([1.0, 2.0, 0.3, 4.0]);
        assert_eq!(at.initial_state(), [1.0, 2.0, 0.3, 4.0]);
        let e = Scenario {
            initial_spread: (0.0, 0.0, 1.5, 0.0),
            ..Scenario::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().starts_with("initial_spread:"), "{e}");
    }

    /// Regression: the Python hash was taken over `repr`, so that two equal
    /// scenarios (0.0 == -0.0) hashed differently.
    #[test]
    fn equal_scenarios_hash_alike_signed_zero_included() {
        let a = Scenario {
            initial_angular_velocity: 0.0,
            ..Scenario::default()
        };
        let b = Scenario {
            initial_angular_velocity: -0.0,
            ..Scenario::default()
        };
        assert_eq!(a, b);
        assert_eq!(hash(&a), hash(&b));
        let c = Scenario {
            initial_angular_velocity: 1e-300,
            ..Scenario::default()
        };
        assert_ne!(hash(&a), hash(&c));
    }

    #[test]
    fn each_rule_rejects_what_it_documents_naming_the_field() {
        let cases: Vec<(Scenario, &str)> = vec![
            (
                Scenario {
                    dt: 0.0,
                    ..Default::default()
                },
                "dt",
            ),
            (
                Scenario {
                    dt: f64::NAN,
                    ..Default::default()
                },
                "dt",
            ),
            (
                Scenario {
                    n_particles: 0,
                    ..Default::default()
                },
                "n_particles",
            ),
            (
                Scenario {
                    substeps: Some(1001),
                    ..Default::default()
                },
                "substeps",
            ),
            (
                Scenario {
                    initial_angle: FRAC_PI_2,
                    ..Default::default()
                },
                "initial_angle",
            ),
            (
                Scenario {
                    sensor_noise: 4.0,
                    ..Default::default()
                },
                "sensor_noise",
            ),
            (
                Scenario {
                    force_limit: Some(0.0),
                    ..Default::default()
                },
                "force_limit",
            ),
            (
                Scenario {
                    pf_angle_range: (1.0, 0.0),
                    ..Default::default()
                },
                "pf_angle_range",
            ),
            (
                Scenario {
                    pf_process_std: (-1.0, 0.2),
                    ..Default::default()
                },
                "pf_process_std[0]",
            ),
            (
                Scenario {
                    lqr_q: (1.0, 1.0, f64::INFINITY, 1.0),
                    ..Default::default()
                },
                "lqr_q[2]",
            ),
            (
                Scenario {
                    debris_count: MAX_DEBRIS + 1,
                    ..Default::default()
                },
                "debris_count",
            ),
            (
                Scenario {
                    debris_spread: (0.0, f64::NAN),
                    ..Default::default()
                },
                "debris_spread[1]",
            ),
            (
                Scenario {
                    debris_spread: (-1e308, 1e308),
                    ..Default::default()
                },
                "debris_spread",
            ),
            (
                Scenario {
                    dt: 1e308,
                    ..Default::default()
                },
                "dt",
            ),
        ];
        for (s, name) in cases {
            let e = s.validate().unwrap_err();
            assert!(
                e.to_string().starts_with(&format!("{name}:")),
                "{name}: {e}"
            );
        }
    }
}
