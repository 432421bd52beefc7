//! The landing environment with Gymnasium semantics, its disturbances and a parallel batch.
//!
//! [`Env`] is the small generic interface (`reset(seed, options) -> (obs, info)`,
//! `step(action) -> Step { obs, reward, terminated, truncated, info }`); [`RocketEnv`] implements
//! it on a [`RocketWorld`]; [`TimeLimit`] is the step-cap wrapper (truncation is not env code);
//! [`BatchEnv`] steps many environments in parallel on its own rayon pool.
//!
//! # Actions
//! `[main, side, gimbal]`, normalised. Every component must be finite, else the step is an
//! error and nothing reaches the physics. Out-of-range values are clipped: main to [0, 1],
//! side to [−1, 1], gimbal to [−1, 1] (× the gimbal limit, 15°). A clipped step is flagged in
//! [`Info::clipped`]. With a minimum throttle `m > 0` ([`EnvConfig::min_throttle`]) a main
//! command c > 0 fires at m + (1 − m)·c of full thrust (c = 0 stays off), as the thesis engine that
//! could only fire between 50 % and 100 %.
//!
//! # Episode end (thesis rules)
//! Terminated when the body or nozzle touches anything, any part touches the sea, |x_n| ≥ 1,
//! z_n < 0 or z_n > 1.3, |θ| > 35°, or the vehicle comes to rest (a leg on the deck and
//! |v| < 0.01 m/s, |θ̇| < 2°/s for 0.5 s — Box2D's sleep criterion that the thesis used).

use crate::params::{VehicleParams, WorldParams};
use crate::verdict::{
    RewardEnd, StrictInput, StrictLimits, StrictVerdict, ThesisVerdict, final_state_cost, reward, shaping,
    strict_verdict, thesis_observation,
};
use crate::world::{Actuation, BargeState, Contacts, RocketWorld, ThrustReport, VehicleState};
use gnc::rng::Rng;
use rand::Rng as _;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// One step's outcome (Gymnasium's 5-tuple as a struct).
#[derive(Clone, Debug, PartialEq)]
pub struct Step<O, I> {
    /// Observation after the step.
    pub obs: O,
    /// Reward of the step.
    pub reward: f64,
    /// The task reached a terminal state.
    pub terminated: bool,
    /// The episode was cut off (time limit) without a terminal state.
    pub truncated: bool,
    /// Typed diagnostics.
    pub info: I,
}

/// An environment with Gymnasium semantics.
pub trait Env {
    /// Observation type.
    type Obs: Clone;
    /// Action type.
    type Act: ?Sized;
    /// Typed diagnostics returned with each observation.
    type Info: Clone;
    /// Options of `reset`.
    type Options;
    /// Error of bad input (actions, options).
    type Error: std::error::Error + Send + Sync + 'static;

    /// Start an episode. `seed` re-seeds every random stream; `None` continues the streams.
    ///
    /// # Errors
    /// Invalid options.
    fn reset(
        &mut self,
        seed: Option<u64>,
        options: Option<&Self::Options>,
    ) -> Result<(Self::Obs, Self::Info), Self::Error>;

    /// Advance one control step.
    ///
    /// # Errors
    /// An invalid action (it never reaches the simulation).
    fn step(&mut self, action: &Self::Act) -> Result<Step<Self::Obs, Self::Info>, Self::Error>;
}

/// Check determinism: two fresh environments reset with `seed` and fed `actions` give identical
/// observations, rewards and flags (bit for bit). Returns the index of the first differing step.
///
/// # Errors
/// Any error of the environment.
pub fn check_determinism<E: Env>(
    mut make: impl FnMut() -> E,
    seed: u64,
    options: Option<&E::Options>,
    actions: &[&E::Act],
) -> Result<Option<usize>, E::Error>
where
    E::Obs: PartialEq,
{
    let (mut a, mut b) = (make(), make());
    let (oa, _) = a.reset(Some(seed), options)?;
    let (ob, _) = b.reset(Some(seed), options)?;
    if oa != ob {
        return Ok(Some(0));
    }
    for (k, act) in actions.iter().enumerate() {
        let sa = a.step(act)?;
        let sb = b.step(act)?;
        if sa.obs != sb.obs
            || sa.reward.to_bits() != sb.reward.to_bits()
            || sa.terminated != sb.terminated
            || sa.truncated != sb.truncated
        {
            return Ok(Some(k + 1));
        }
        if sa.terminated || sa.truncated {
            break;
        }
    }
    Ok(None)
}

/// Wrapper that truncates episodes after `max_steps` steps.
#[derive(Clone, Debug)]
pub struct TimeLimit<E> {
    /// The wrapped environment.
    pub inner: E,
    max_steps: u64,
    steps: u64,
}

impl<E> TimeLimit<E> {
    /// Wrap `inner` with a cap of `max_steps` steps per episode.
    pub fn new(inner: E, max_steps: u64) -> Self {
        Self { inner, max_steps, steps: 0 }
    }
}

impl<E: Env> Env for TimeLimit<E> {
    type Obs = E::Obs;
    type Act = E::Act;
    type Info = E::Info;
    type Options = E::Options;
    type Error = E::Error;
    fn reset(
        &mut self,
        seed: Option<u64>,
        options: Option<&Self::Options>,
    ) -> Result<(Self::Obs, Self::Info), Self::Error> {
        self.steps = 0;
        self.inner.reset(seed, options)
    }
    fn step(&mut self, action: &Self::Act) -> Result<Step<Self::Obs, Self::Info>, Self::Error> {
        let mut s = self.inner.step(action)?;
        self.steps += 1;
        if self.steps >= self.max_steps && !s.terminated {
            s.truncated = true;
        }
        Ok(s)
    }
}

/// Errors of the rocket environment.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EnvError {
    /// The action does not have 3 components.
    #[error("action has {0} components, expected 3 ([main, side, gimbal])")]
    WrongLength(usize),
    /// An action component is NaN or infinite.
    #[error("action component {index} is not finite ({value})")]
    NonFinite {
        /// Which component.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// Invalid configuration or options.
    #[error(transparent)]
    Invalid(#[from] gnc::config::InvalidField),
    /// `step` after the episode ended, before `reset`.
    #[error("step called on a finished episode; call reset first")]
    EpisodeOver,
}

/// Which observation the environment returns.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObservationMode {
    /// [x, z, ẋ, ż, θ, θ̇] relative to the target (m, m/s, rad, rad/s), left and right contact
    /// (0/1), fuel (kg), mass (kg): 10 values.
    #[default]
    Full,
    /// The thesis's normalised 8-vector (see [`crate::verdict`]).
    Thesis,
}

/// An observation: up to 10 values, stored inline (no allocation per step).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obs {
    data: [f64; 10],
    len: usize,
}

impl Obs {
    /// The values.
    pub fn as_slice(&self) -> &[f64] {
        &self.data[..self.len]
    }
    /// Number of values (10 full, 8 thesis).
    pub fn len(&self) -> usize {
        self.len
    }
    /// Always false (an observation has at least 8 values).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// Initial state of an episode: [x/W, z/H, ẋ, ż, θ, θ̇] of the vehicle's centre of mass.
/// Missing fields take the values of benchmark case 1.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialState {
    /// x as a fraction of the world width.
    pub x_frac: f64,
    /// z as a fraction of the world height.
    pub z_frac: f64,
    /// ẋ, m/s.
    pub vx_m_s: f64,
    /// ż, m/s.
    pub vz_m_s: f64,
    /// θ, rad.
    pub theta_rad: f64,
    /// θ̇, rad/s.
    pub omega_rad_s: f64,
}

impl InitialState {
    /// From [x/W, z/H, ẋ, ż, θ, θ̇].
    pub fn from_fractions(a: [f64; 6]) -> Self {
        Self { x_frac: a[0], z_frac: a[1], vx_m_s: a[2], vz_m_s: a[3], theta_rad: a[4], omega_rad_s: a[5] }
    }
    /// As [x/W, z/H, ẋ, ż, θ, θ̇].
    pub fn to_fractions(&self) -> [f64; 6] {
        [self.x_frac, self.z_frac, self.vx_m_s, self.vz_m_s, self.theta_rad, self.omega_rad_s]
    }
}

impl Default for InitialState {
    /// Benchmark case 1: [0.5, 1, 0, −15, 0, 0].
    fn default() -> Self {
        Self::from_fractions([0.5, 1.0, 0.0, -15.0, 0.0, 0.0])
    }
}

/// A force applied at the vehicle's centre of mass for `steps` steps from `time_s`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForcePulse {
    /// Start time, s (the pulse starts at the first step whose start time is ≥ this).
    pub time_s: f64,
    /// Force (x, z), N.
    pub force_n: [f64; 2],
    /// Duration in steps (default 1).
    #[serde(default = "one")]
    pub steps: u64,
}

fn one() -> u64 {
    1
}

/// Random gusts: a sideways force that is a seeded Ornstein–Uhlenbeck process
/// dF = −F/τ dt + σ √(2/τ) dW (stationary standard deviation σ, correlation time τ).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gusts {
    /// Stationary standard deviation of the force, N.
    pub sigma_n: f64,
    /// Correlation time, s.
    pub time_constant_s: f64,
}

impl Gusts {
    /// One exact step of the Ornstein–Uhlenbeck force over `dt_s` from `force_n`.
    pub fn next(&self, force_n: f64, dt_s: f64, rng: &mut Rng) -> f64 {
        let a = (-dt_s / self.time_constant_s).exp();
        a * force_n + self.sigma_n * (1.0 - a * a).sqrt() * gnc::rng::normal(rng)
    }
}

/// A barge keyframe: where the barge is at a time (linear interpolation between keyframes,
/// held after the last).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BargeKeyframe {
    /// Time, s.
    pub time_s: f64,
    /// Barge configuration at that time.
    pub state: BargeState,
}

/// Motion of the barge during an episode.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum BargeMotion {
    /// Level and still at its nominal place.
    #[default]
    Still,
    /// Keyframes (times increasing).
    Scheduled(Vec<BargeKeyframe>),
    /// Seeded sea-state motion: surge, heave and roll as sinusoids of period `period_s` with
    /// amplitudes drawn uniformly in [0.5, 1] × the given maxima and random phases (stream
    /// "rocket.barge").
    Random {
        /// Maximum surge amplitude, m.
        surge_m: f64,
        /// Maximum heave amplitude, m.
        heave_m: f64,
        /// Maximum difference of the deck-edge heights (roll), m.
        roll_m: f64,
        /// Period, s.
        period_s: f64,
    },
}

/// Disturbances of an episode (all seeded by the episode's seed).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Disturbances {
    /// Constant force at the centre of mass, N (x, z) (default 0).
    pub constant_force_n: [f64; 2],
    /// When the constant force starts, s (default 0).
    pub constant_force_from_s: f64,
    /// Force pulses (e.g. 2000 N for one step at t = 1 s).
    pub pulses: Vec<ForcePulse>,
    /// Random gusts (default none).
    pub gusts: Option<Gusts>,
    /// Barge motion (default still).
    pub barge: BargeMotion,
}

impl Disturbances {
    /// Check the fields.
    ///
    /// # Errors
    /// The first invalid field.
    pub fn validate(&self) -> Result<(), gnc::config::InvalidField> {
        use gnc::config::check;
        let f2 = |v: [f64; 2]| v[0].is_finite() && v[1].is_finite();
        check(
            f2(self.constant_force_n),
            "constant_force_n",
            format!("{:?}", self.constant_force_n),
            "finite",
        )?;
        check(
            self.constant_force_from_s.is_finite(),
            "constant_force_from_s",
            self.constant_force_from_s,
            "finite",
        )?;
        for (i, p) in self.pulses.iter().enumerate() {
            check(
                p.time_s.is_finite() && p.time_s >= 0.0 && f2(p.force_n),
                &format!("pulses[{i}]"),
                format!("{p:?}"),
                "time_s >= 0 and a finite force",
            )?;
        }
        if let Some(g) = &self.gusts {
            check(g.sigma_n.is_finite() && g.sigma_n >= 0.0, "gusts.sigma_n", g.sigma_n, "a number >= 0")?;
            check(
                g.time_constant_s.is_finite() && g.time_constant_s > 0.0,
                "gusts.time_constant_s",
                g.time_constant_s,
                "a number > 0",
            )?;
        }
        match &self.barge {
            BargeMotion::Still => {}
            BargeMotion::Scheduled(k) => {
                check(!k.is_empty(), "barge.scheduled", "[]", "at least one keyframe")?;
                for (i, f) in k.iter().enumerate() {
                    check(
                        f.time_s.is_finite() && f.state.is_finite() && (i == 0 || f.time_s > k[i - 1].time_s),
                        &format!("barge.scheduled[{i}]"),
                        format!("{f:?}"),
                        "finite values, times increasing",
                    )?;
                }
            }
            BargeMotion::Random { surge_m, heave_m, roll_m, period_s } => {
                for (k, v) in [("surge_m", surge_m), ("heave_m", heave_m), ("roll_m", roll_m)] {
                    check(v.is_finite() && *v >= 0.0, &format!("barge.random.{k}"), v, "a number >= 0")?;
                }
                check(
                    period_s.is_finite() && *period_s > 0.0,
                    "barge.random.period_s",
                    period_s,
                    "a number > 0",
                )?;
            }
        }
        Ok(())
    }
}

/// Options of [`RocketEnv::reset`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ResetOptions {
    /// Initial state (default: benchmark case 1).
    pub initial: Option<InitialState>,
    /// Disturbances of this episode (default: those of the configuration).
    pub disturbances: Option<Disturbances>,
}

/// Configuration of the environment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvConfig {
    /// World, barge and sea.
    pub world: WorldParams,
    /// Vehicle.
    pub vehicle: VehicleParams,
    /// Observation returned (default full).
    pub observation: ObservationMode,
    /// Cut both engines at the first leg contact (default true, thesis behaviour).
    pub engine_cut_on_contact: bool,
    /// Minimum main throttle when firing, fraction of full thrust (default 0; thesis 0.5).
    pub min_throttle: f64,
    /// Per-step uniform thrust noise on the main engine, ± fraction (default 0; thesis 0.5).
    pub thrust_noise: f64,
    /// Default disturbances (used when reset options give none).
    pub disturbances: Disturbances,
    /// Limits of the strict verdict.
    pub strict: StrictLimits,
}

impl Default for EnvConfig {
    fn default() -> Self {
        Self {
            world: WorldParams::default(),
            vehicle: VehicleParams::default(),
            observation: ObservationMode::Full,
            engine_cut_on_contact: true,
            min_throttle: 0.0,
            thrust_noise: 0.0,
            disturbances: Disturbances::default(),
            strict: StrictLimits::default(),
        }
    }
}

impl EnvConfig {
    /// Check every field.
    ///
    /// # Errors
    /// The first invalid field (dotted key).
    pub fn validate(&self) -> Result<(), gnc::config::InvalidField> {
        use gnc::config::check;
        self.world.validate().map_err(|e| e.within("world"))?;
        self.vehicle.validate().map_err(|e| e.within("vehicle"))?;
        check(
            self.min_throttle.is_finite() && (0.0..=1.0).contains(&self.min_throttle),
            "min_throttle",
            self.min_throttle,
            "a number in [0, 1]",
        )?;
        check(
            self.thrust_noise.is_finite() && (0.0..=1.0).contains(&self.thrust_noise),
            "thrust_noise",
            self.thrust_noise,
            "a number in [0, 1]",
        )?;
        self.disturbances.validate().map_err(|e| e.within("disturbances"))
    }
}

/// Why an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// The body or nozzle touched the barge or the sea.
    BodyContact,
    /// A part touched the sea.
    Sea,
    /// |x_n| ≥ 1, z_n < 0 or z_n > 1.3.
    OutOfBounds,
    /// |θ| > 35°.
    Tilt,
    /// The vehicle came to rest.
    Rest,
}

/// Velocities at the first leg contact (taken at the start of that step, before the impact).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Touchdown {
    /// Time of the step with the first contact, s.
    pub time_s: f64,
    /// ẋ, m/s.
    pub vx_m_s: f64,
    /// ż, m/s.
    pub vz_m_s: f64,
}

/// Typed diagnostics of a step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Info {
    /// Time since reset, s.
    pub time_s: f64,
    /// Steps since reset.
    pub steps: u64,
    /// [x, z, ẋ, ż, θ, θ̇] of the centre of mass relative to the target (deck centre).
    pub state: [f64; 6],
    /// The thesis's normalised state.
    pub state_n: [f64; 8],
    /// Contacts.
    pub contacts: Contacts,
    /// Fuel left, kg.
    pub fuel_kg: f64,
    /// Fuel used since reset, kg.
    pub fuel_used_kg: f64,
    /// Vehicle mass, kg.
    pub mass_kg: f64,
    /// Forces produced in the step.
    pub thrust: ThrustReport,
    /// External disturbance force applied at the centre of mass during the step, N (x, z).
    pub disturbance_n: [f64; 2],
    /// The action was clipped.
    pub clipped: bool,
    /// First leg contact, if any yet.
    pub touchdown: Option<Touchdown>,
    /// Why the episode ended (None while running).
    pub end: Option<EndReason>,
    /// Thesis verdict of the current state (final when `end` is set).
    pub thesis_verdict: ThesisVerdict,
    /// Strict verdict of the current state (final when `end` is set).
    pub strict_verdict: StrictVerdict,
    /// Thesis final-state cost of the current state.
    pub final_cost: f64,
}

#[derive(Clone, Debug)]
struct Streams {
    noise: Rng,
    gusts: Rng,
    barge: Rng,
}

impl Streams {
    fn new(seed: u64) -> Self {
        Self {
            noise: gnc::rng::stream(seed, "rocket.thrust_noise"),
            gusts: gnc::rng::stream(seed, "rocket.gusts"),
            barge: gnc::rng::stream(seed, "rocket.barge"),
        }
    }
}

/// Random barge motion drawn at reset.
#[derive(Clone, Copy, Debug, Default)]
struct SeaState {
    amp: [f64; 3],
    phase: [f64; 3],
    omega: f64,
}

/// The rocket landing environment.
#[derive(Clone)]
pub struct RocketEnv {
    cfg: EnvConfig,
    world: RocketWorld,
    template: RocketWorld,
    streams: Streams,
    dist: Disturbances,
    sea: SeaState,
    gust_n: f64,
    steps: u64,
    prev_shaping: f64,
    prev_state: [f64; 6],
    touchdown: Option<Touchdown>,
    bad_contact: bool,
    rest_steps: u32,
    legs_touched: bool,
    end: Option<EndReason>,
    last_info: Option<Info>,
}

impl RocketEnv {
    /// A new environment (call [`Env::reset`] before stepping; until a seed is given its random
    /// streams are those of seed 0).
    ///
    /// # Errors
    /// An invalid configuration.
    pub fn new(cfg: EnvConfig) -> Result<Self, EnvError> {
        cfg.validate()?;
        let w = &cfg.world;
        let template = RocketWorld::new(&cfg.world, &cfg.vehicle, 0.5 * w.width_m, w.height_m)?;
        Ok(Self {
            world: template.clone(),
            template,
            streams: Streams::new(0),
            dist: cfg.disturbances.clone(),
            cfg,
            sea: SeaState::default(),
            gust_n: 0.0,
            steps: 0,
            prev_shaping: 0.0,
            prev_state: [0.0; 6],
            touchdown: None,
            bad_contact: false,
            rest_steps: 0,
            legs_touched: false,
            end: None,
            last_info: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &EnvConfig {
        &self.cfg
    }
    /// The physics world (read-only: poses, contacts, mass properties).
    pub fn world(&self) -> &RocketWorld {
        &self.world
    }
    /// Info of the last reset or step.
    pub fn last_info(&self) -> Option<&Info> {
        self.last_info.as_ref()
    }

    /// Step with an action given as a slice (checked for length, then as [`Env::step`]).
    ///
    /// # Errors
    /// Wrong length, a non-finite component, or a finished episode.
    pub fn step_slice(&mut self, action: &[f64]) -> Result<Step<Obs, Info>, EnvError> {
        let a: [f64; 3] = action.try_into().map_err(|_| EnvError::WrongLength(action.len()))?;
        self.step(&a)
    }

    fn barge_at(&self, t: f64) -> BargeState {
        let wp = &self.cfg.world;
        let level = BargeState::level(wp);
        match &self.dist.barge {
            BargeMotion::Still => level,
            BargeMotion::Scheduled(k) => {
                if t <= k[0].time_s {
                    return k[0].state;
                }
                for w in k.windows(2) {
                    if t <= w[1].time_s {
                        let s = (t - w[0].time_s) / (w[1].time_s - w[0].time_s);
                        let (a, b) = (w[0].state, w[1].state);
                        let l = |p: f64, q: f64| p + s * (q - p);
                        return BargeState {
                            centre_x_m: l(a.centre_x_m, b.centre_x_m),
                            left_height_m: l(a.left_height_m, b.left_height_m),
                            right_height_m: l(a.right_height_m, b.right_height_m),
                        };
                    }
                }
                k[k.len() - 1].state
            }
            BargeMotion::Random { .. } => {
                let s = &self.sea;
                let w = |i: usize| s.amp[i] * (s.omega * t + s.phase[i]).sin();
                let (surge, heave, roll) = (w(0), w(1), w(2));
                BargeState {
                    centre_x_m: level.centre_x_m + surge,
                    left_height_m: level.left_height_m + heave - 0.5 * roll,
                    right_height_m: level.right_height_m + heave + 0.5 * roll,
                }
            }
        }
    }

    fn relative_state(&self) -> [f64; 6] {
        let s = self.world.vehicle_state();
        let b = self.world.barge();
        [s.x - b.centre_x_m, s.z - b.centre_height_m(), s.vx, s.vz, s.theta, s.omega]
    }

    fn feet_on_pad(&self) -> [bool; 2] {
        let wp = &self.cfg.world;
        let b = self.world.barge();
        let half = 0.5 * wp.pad_fraction * wp.deck_width_m();
        let a = b.angle_rad(wp.deck_width_m());
        self.world.feet().map(|f| {
            // Foot position along the deck.
            let d = (f[0] - b.centre_x_m) * a.cos() + (f[1] - b.centre_height_m()) * a.sin();
            d.abs() <= half
        })
    }

    fn observe(&self, rel: &[f64; 6], c: &Contacts) -> Obs {
        let mut data = [0.0; 10];
        match self.cfg.observation {
            ObservationMode::Full => {
                data[..6].copy_from_slice(rel);
                data[6] = f64::from(u8::from(c.left_leg));
                data[7] = f64::from(u8::from(c.right_leg));
                data[8] = self.world.fuel_kg();
                data[9] = self.world.vehicle_mass().mass_kg;
                Obs { data, len: 10 }
            }
            ObservationMode::Thesis => {
                let n = thesis_observation(
                    rel,
                    c.left_leg,
                    c.right_leg,
                    self.cfg.world.width_m,
                    self.cfg.world.height_m,
                );
                data[..8].copy_from_slice(&n);
                Obs { data, len: 8 }
            }
        }
    }

    fn info(&self, rel: [f64; 6], c: Contacts, thrust: ThrustReport, clipped: bool, dist: [f64; 2]) -> Info {
        let wp = &self.cfg.world;
        let n = thesis_observation(&rel, c.left_leg, c.right_leg, wp.width_m, wp.height_m);
        let used = self.world.initial_fuel_kg() - self.world.fuel_kg();
        let frac = if self.world.initial_fuel_kg() > 0.0 { used / self.world.initial_fuel_kg() } else { 0.0 };
        let strict = strict_verdict(
            &StrictInput {
                at_rest: self.end == Some(EndReason::Rest),
                bad_contact: self.bad_contact,
                legs: [c.left_leg, c.right_leg],
                feet_on_pad: self.feet_on_pad(),
                theta_rad: rel[4],
                touchdown_velocity: self.touchdown.map(|t| [t.vx_m_s, t.vz_m_s]),
            },
            &self.cfg.strict,
        );
        Info {
            time_s: self.steps as f64 * wp.dt_s,
            steps: self.steps,
            state: rel,
            state_n: n,
            contacts: c,
            fuel_kg: self.world.fuel_kg(),
            fuel_used_kg: used,
            mass_kg: self.world.vehicle_mass().mass_kg,
            thrust,
            disturbance_n: dist,
            clipped,
            touchdown: self.touchdown,
            end: self.end,
            thesis_verdict: ThesisVerdict::from_contacts(c.left_leg, c.right_leg),
            strict_verdict: strict,
            final_cost: final_state_cost(&n, frac),
        }
    }
}

impl Env for RocketEnv {
    type Obs = Obs;
    type Act = [f64; 3];
    type Info = Info;
    type Options = ResetOptions;
    type Error = EnvError;

    fn reset(&mut self, seed: Option<u64>, options: Option<&ResetOptions>) -> Result<(Obs, Info), EnvError> {
        let opts = options.cloned().unwrap_or_default();
        let init = opts.initial.unwrap_or_default();
        let dist = opts.disturbances.unwrap_or_else(|| self.cfg.disturbances.clone());
        dist.validate().map_err(|e| e.within("disturbances"))?;
        let fr = init.to_fractions();
        if let Some(i) = fr.iter().position(|v| !v.is_finite()) {
            return Err(
                gnc::config::InvalidField::new(format!("initial[{i}]"), fr[i], "a finite number").into()
            );
        }
        if let Some(s) = seed {
            self.streams = Streams::new(s);
        }
        self.dist = dist;
        if let BargeMotion::Random { surge_m, heave_m, roll_m, period_s } = self.dist.barge {
            let r = &mut self.streams.barge;
            let tau = std::f64::consts::TAU;
            self.sea = SeaState {
                amp: [surge_m, heave_m, roll_m].map(|a| a * r.random_range(0.5..=1.0)),
                phase: [0; 3].map(|_| r.random_range(0.0..tau)),
                omega: tau / period_s,
            };
        }
        self.world = self.template.clone();
        let wp = &self.cfg.world;
        let b0 = self.barge_at(0.0);
        self.world.set_barge(b0, false);
        self.world.set_vehicle_state(
            &VehicleState {
                x: init.x_frac * wp.width_m,
                z: init.z_frac * wp.height_m,
                vx: init.vx_m_s,
                vz: init.vz_m_s,
                theta: init.theta_rad,
                omega: init.omega_rad_s,
            },
            0.0,
        );
        self.gust_n = 0.0;
        if let Some(g) = self.dist.gusts {
            self.gust_n = g.sigma_n * gnc::rng::normal(&mut self.streams.gusts);
        }
        self.steps = 0;
        self.touchdown = None;
        self.bad_contact = false;
        self.rest_steps = 0;
        self.legs_touched = false;
        self.end = None;
        let rel = self.relative_state();
        let c = Contacts::default();
        let info = self.info(rel, c, ThrustReport::default(), false, [0.0, 0.0]);
        self.prev_shaping = shaping(&info.state_n, rel[3] > 0.0);
        self.prev_state = rel;
        let obs = self.observe(&rel, &c);
        self.last_info = Some(info);
        Ok((obs, info))
    }

    fn step(&mut self, action: &[f64; 3]) -> Result<Step<Obs, Info>, EnvError> {
        if let Some(i) = action.iter().position(|v| !v.is_finite()) {
            return Err(EnvError::NonFinite { index: i, value: action[i] });
        }
        if self.end.is_some() {
            return Err(EnvError::EpisodeOver);
        }
        let main = action[0].clamp(0.0, 1.0);
        let side = action[1].clamp(-1.0, 1.0);
        let gimbal = action[2].clamp(-1.0, 1.0);
        let clipped = main != action[0] || side != action[1] || gimbal != action[2];
        let cfg = &self.cfg;
        let dt = cfg.world.dt_s;
        let t = self.steps as f64 * dt;
        let cut = cfg.engine_cut_on_contact && self.legs_touched;
        let mut main_eff = if main > 0.0 { cfg.min_throttle + (1.0 - cfg.min_throttle) * main } else { 0.0 };
        let mut side_eff = side;
        if cut {
            main_eff = 0.0;
            side_eff = 0.0;
        }
        let factor = if cfg.thrust_noise > 0.0 {
            1.0 + cfg.thrust_noise * self.streams.noise.random_range(-1.0..=1.0)
        } else {
            1.0
        };
        // Disturbance forces.
        let mut f = [0.0, 0.0];
        if t + 1e-9 >= self.dist.constant_force_from_s {
            f[0] += self.dist.constant_force_n[0];
            f[1] += self.dist.constant_force_n[1];
        }
        for p in &self.dist.pulses {
            let k0 = (p.time_s / dt - 1e-9).ceil().max(0.0) as u64;
            if self.steps >= k0 && self.steps < k0 + p.steps {
                f[0] += p.force_n[0];
                f[1] += p.force_n[1];
            }
        }
        if let Some(g) = self.dist.gusts {
            f[0] += self.gust_n;
            self.gust_n = g.next(self.gust_n, dt, &mut self.streams.gusts);
        }
        if self.dist.barge != BargeMotion::Still {
            let b = self.barge_at(t + dt);
            self.world.set_barge(b, true);
        }
        let thrust = self.world.step(&Actuation {
            main_throttle: main_eff,
            side_throttle: side_eff,
            gimbal_target_rad: gimbal * self.cfg.vehicle.gimbal_limit_rad,
            main_thrust_factor: factor,
            external_force_n: f,
        });
        self.steps += 1;
        let c = self.world.contacts();
        let rel = self.relative_state();
        if (c.left_leg || c.right_leg) && self.touchdown.is_none() {
            self.touchdown =
                Some(Touchdown { time_s: t, vx_m_s: self.prev_state[2], vz_m_s: self.prev_state[3] });
        }
        self.legs_touched |= c.left_leg || c.right_leg;
        self.bad_contact |= c.body || c.sea;
        let wp = &self.cfg.world;
        let n = thesis_observation(&rel, c.left_leg, c.right_leg, wp.width_m, wp.height_m);
        let still = rel[2].hypot(rel[3]) < 0.01 && rel[5].abs() < 2f64.to_radians();
        self.rest_steps = if still && (c.left_leg || c.right_leg) { self.rest_steps + 1 } else { 0 };
        let rest_needed = (0.5 / dt).round() as u32;
        self.end = if c.body {
            Some(EndReason::BodyContact)
        } else if c.sea {
            Some(EndReason::Sea)
        } else if n[0].abs() >= 1.0 || n[1] < 0.0 || n[1] > 1.3 {
            Some(EndReason::OutOfBounds)
        } else if rel[4].abs() > 35f64.to_radians() {
            Some(EndReason::Tilt)
        } else if self.rest_steps >= rest_needed {
            Some(EndReason::Rest)
        } else {
            None
        };
        let info = self.info(rel, c, thrust, clipped, f);
        let sh = shaping(&n, rel[3] > 0.0);
        let end = match self.end {
            None => RewardEnd::Running,
            Some(EndReason::Rest) => RewardEnd::Rest,
            Some(_) => RewardEnd::Failure,
        };
        let r = reward(sh, self.prev_shaping, main_eff, side_eff, end);
        self.prev_shaping = sh;
        self.prev_state = rel;
        self.last_info = Some(info);
        Ok(Step {
            obs: self.observe(&rel, &c),
            reward: r,
            terminated: self.end.is_some(),
            truncated: false,
            info,
        })
    }
}

/// Many environments stepped in parallel on a dedicated rayon pool. An environment whose
/// episode ends is reset at once (auto-reset) with the next seed of its sequence
/// (`base_seed + index + k·n` for its k-th episode) and the same reset options; the returned
/// [`Step`] holds the terminal observation, [`BatchEnv::observations`] the fresh one.
pub struct BatchEnv {
    envs: Vec<TimeLimit<RocketEnv>>,
    episodes: Vec<u64>,
    obs: Vec<Obs>,
    steps: Vec<Option<Result<Step<Obs, Info>, EnvError>>>,
    options: Vec<ResetOptions>,
    base_seed: u64,
    pool: rayon::ThreadPool,
}

impl BatchEnv {
    /// `options.len()` environments of `cfg`, capped at `max_steps` steps per episode, reset
    /// with seeds `base_seed + i`, stepped on `threads` threads.
    ///
    /// # Errors
    /// Invalid configuration or options, or a thread pool that cannot be built.
    pub fn new(
        cfg: &EnvConfig,
        options: Vec<ResetOptions>,
        max_steps: u64,
        base_seed: u64,
        threads: usize,
    ) -> Result<Self, EnvError> {
        let proto = RocketEnv::new(cfg.clone())?;
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.max(1)).build().map_err(|e| {
            EnvError::Invalid(gnc::config::InvalidField::new(
                "threads",
                threads,
                format!("a usable count ({e})"),
            ))
        })?;
        let mut envs = Vec::with_capacity(options.len());
        let mut obs = Vec::with_capacity(options.len());
        for (i, o) in options.iter().enumerate() {
            let mut e = TimeLimit::new(proto.clone(), max_steps);
            obs.push(e.reset(Some(base_seed.wrapping_add(i as u64)), Some(o))?.0);
            envs.push(e);
        }
        let n = envs.len();
        Ok(Self {
            envs,
            episodes: vec![0; n],
            obs,
            steps: (0..n).map(|_| None).collect(),
            options,
            base_seed,
            pool,
        })
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }
    /// True when the batch is empty.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }
    /// Current observations (after any auto-reset).
    pub fn observations(&self) -> &[Obs] {
        &self.obs
    }

    /// Step every environment with its action (`actions.len()` must equal [`Self::len`]).
    ///
    /// # Errors
    /// A wrong number of actions, or the first invalid action (by index order); on error no
    /// environment has been stepped.
    pub fn step(&mut self, actions: &[[f64; 3]]) -> Result<Vec<Step<Obs, Info>>, EnvError> {
        if actions.len() != self.envs.len() {
            return Err(EnvError::WrongLength(actions.len()));
        }
        for a in actions {
            if let Some(i) = a.iter().position(|v| !v.is_finite()) {
                return Err(EnvError::NonFinite { index: i, value: a[i] });
            }
        }
        let n = self.envs.len() as u64;
        let base = self.base_seed;
        let Self { envs, episodes, obs, steps, options, pool, .. } = self;
        pool.install(|| {
            envs.par_iter_mut()
                .zip(episodes.par_iter_mut())
                .zip(obs.par_iter_mut())
                .zip(steps.par_iter_mut())
                .zip(options.par_iter())
                .zip(actions.par_iter())
                .enumerate()
                .for_each(|(i, (((((e, ep), o), st), opt), a))| {
                    let r = e.step(a).and_then(|s| {
                        *o = s.obs;
                        if s.terminated || s.truncated {
                            *ep += 1;
                            let seed = base.wrapping_add(i as u64).wrapping_add(*ep * n);
                            *o = e.reset(Some(seed), Some(opt))?.0;
                        }
                        Ok(s)
                    });
                    *st = Some(r);
                });
        });
        steps.iter_mut().map(|s| s.take().unwrap_or(Err(EnvError::EpisodeOver))).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gusts_have_the_stated_variance_and_correlation_time() {
        let g = Gusts { sigma_n: 10.0, time_constant_s: 0.5 };
        let dt = 1.0 / 60.0;
        let mut rng = gnc::rng::stream(3, "test.gusts");
        let n = 400_000;
        let mut f = g.sigma_n * gnc::rng::normal(&mut rng);
        let lag = 30; // = τ / dt
        let mut xs = Vec::with_capacity(n);
        for _ in 0..n {
            xs.push(f);
            f = g.next(f, dt, &mut rng);
        }
        let var = xs.iter().map(|x| x * x).sum::<f64>() / n as f64;
        let cov = xs.windows(lag + 1).map(|w| w[0] * w[lag]).sum::<f64>() / (n - lag) as f64;
        // ~400k/30 ≈ 13k correlation times: a few per cent of sampling error.
        assert!((var.sqrt() - 10.0).abs() < 0.3, "std {}", var.sqrt());
        assert!((cov / var - (-1.0f64).exp()).abs() < 0.03, "rho(τ) {}", cov / var);
    }
}
