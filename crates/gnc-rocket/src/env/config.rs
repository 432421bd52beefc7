//! Configuration of the environment and of its episodes: initial states, disturbances,
//! reset options.

use super::ObservationMode;
use crate::params::{Preset, VehicleParams, WorldParams};
use crate::verdict::StrictLimits;
use crate::world::{BargeState, VehicleBodies};
use gnc::rng::Rng;
use serde::{Deserialize, Serialize};

/// Initial state of an episode: the body origin (the base centre) at (x·W, z·H), velocity
/// (ẋ, ż), body angle θ and rate θ̇. The thesis preset gives the velocity, angle and rate to the
/// body alone, as the original's reset protocol does (see [`RocketEnv`](super::RocketEnv)); the
/// physical preset to the whole vehicle (its centre of mass moves at (ẋ, ż)). Missing fields take
/// the values of benchmark case 1.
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

/// A force applied for `steps` steps from `time_s` (thesis: at the body's own centre of mass, as
/// the original's `ApplyForceToCenter`; physical: at the vehicle's).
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

/// A recorded start: every vehicle body's state with the fuel and the body's mass (row 0 of a
/// reference trajectory). The episode starts from it as it is, with no reset protocol.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RecordedStart {
    /// The four bodies.
    pub bodies: VehicleBodies,
    /// Fuel left, kg.
    pub fuel_kg: f64,
    /// The body's mass (structure and fuel), kg.
    pub body_mass_kg: f64,
}

/// Options of [`RocketEnv::reset`](super::RocketEnv).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ResetOptions {
    /// Initial state (default: benchmark case 1).
    pub initial: Option<InitialState>,
    /// Start from a recorded state instead (then `initial` is ignored).
    pub recorded: Option<RecordedStart>,
    /// Disturbances of this episode (default: those of the configuration).
    pub disturbances: Option<Disturbances>,
}

/// Configuration of the environment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvConfig {
    /// Behaviour preset (default thesis).
    pub preset: Preset,
    /// World, barge and sea.
    pub world: WorldParams,
    /// Vehicle.
    pub vehicle: VehicleParams,
    /// Observation returned (default full).
    pub observation: ObservationMode,
    /// Zero the whole action from the step after the first leg contact on (default true, the
    /// original's behaviour; physical: the main and side engines only).
    pub engine_cut_on_contact: bool,
    /// Per-step uniform thrust noise on the main engine, ± fraction (default 0).
    pub thrust_noise: f64,
    /// Default disturbances (used when reset options give none).
    pub disturbances: Disturbances,
    /// Limits of the strict verdict.
    pub strict: StrictLimits,
}

impl Default for EnvConfig {
    fn default() -> Self {
        Self {
            preset: Preset::Thesis,
            world: WorldParams::default(),
            vehicle: VehicleParams::default(),
            observation: ObservationMode::Full,
            engine_cut_on_contact: true,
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
            self.thrust_noise.is_finite() && (0.0..=1.0).contains(&self.thrust_noise),
            "thrust_noise",
            self.thrust_noise,
            "a number in [0, 1]",
        )?;
        self.disturbances.validate().map_err(|e| e.within("disturbances"))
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
