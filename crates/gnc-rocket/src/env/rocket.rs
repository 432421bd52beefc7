//! The rocket landing environment: reset protocols, actions, end rules, reward and diagnostics.

use super::config::{BargeMotion, Disturbances, EnvConfig, InitialState, ResetOptions};
use super::{BoxSpace, Env, EnvError, Obs, ObservationMode, Step};
use crate::params::Preset;
use crate::verdict::{
    RewardEnd, StrictInput, StrictVerdict, ThesisVerdict, final_state_cost, reward, shaping, strict_verdict,
    thesis_observation,
};
use crate::world::{Actuation, BargeState, Contacts, RocketWorld, ThrustReport};
use gnc::rng::Rng;
use rand::Rng as _;
use serde::{Deserialize, Serialize};

/// Why an episode ended (the names `gnc validate rocket` prints).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// The body touched the barge or the sea floor (physical: the body or nozzle).
    BodyContact,
    /// A part touched the sea floor (physical preset only; the thesis ends on s1 < 0 first).
    Sea,
    /// |s0| ≥ 1: out of the world sideways.
    OutX,
    /// s1 < 0: the body origin below the deck's level (legs folded, or past the barge).
    Below,
    /// s1 > 1.3: out of the top.
    Above,
    /// |θ| > 35°.
    Tilt,
    /// Every vehicle body still for 0.5 s (Box2D's sleep): the thesis's landing end.
    Asleep,
}

impl EndReason {
    /// The snake-case name (`body_contact`, `sea`, `out_x`, `below`, `above`, `tilt`, `asleep`).
    pub fn name(self) -> &'static str {
        match self {
            Self::BodyContact => "body_contact",
            Self::Sea => "sea",
            Self::OutX => "out_x",
            Self::Below => "below",
            Self::Above => "above",
            Self::Tilt => "tilt",
            Self::Asleep => "asleep",
        }
    }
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
    /// [x, z, ẋ, ż, θ, θ̇] of the vehicle's centre of mass relative to the target (deck centre).
    pub state: [f64; 6],
    /// The thesis's normalised state (of the body origin, see [`thesis_observation`]).
    pub state_n: [f64; 8],
    /// Contacts.
    pub contacts: Contacts,
    /// Fuel left, kg.
    pub fuel_kg: f64,
    /// Fuel used since reset, kg (thesis: the body's mass lost, which goes on at zero fuel).
    pub fuel_used_kg: f64,
    /// Vehicle mass, kg.
    pub mass_kg: f64,
    /// What the engines did in the step.
    pub thrust: ThrustReport,
    /// External disturbance force applied during the step, N (x, z).
    pub disturbance_n: [f64; 2],
    /// The action was clipped.
    pub clipped: bool,
    /// The engines were cut (a leg had touched before the step).
    pub engines_cut: bool,
    /// First leg contact, if any yet.
    pub touchdown: Option<Touchdown>,
    /// Why the episode ended (None while running).
    pub end: Option<EndReason>,
    /// Thesis verdict of the current state (final when `end` is set).
    pub thesis_verdict: ThesisVerdict,
    /// Strict verdict of the current state (final when `end` is set).
    pub strict_verdict: StrictVerdict,
    /// Thesis final-state cost of the current state (Σ wᵢ|sᵢ| + fuel used in kg).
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
///
/// # Reset protocols
/// * thesis (the original's evaluation): the vehicle is built at rest with its body origin at
///   (x·W, z·H), one world step is taken with the engines off (the original's reset step), then
///   the body alone gets the case's velocity, angle and rate (each only if non-zero) and one more
///   world step shares that momentum with the legs and nozzle: a case's ż = −15 m/s reads
///   ≈ −13.3 m/s at step 0, and a set angle becomes a slow spin.
/// * physical: the whole vehicle starts rigidly at the requested state.
/// * a [`RecordedStart`](super::RecordedStart): every body as recorded, no protocol.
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
    body_mass0_kg: f64,
    prev_shaping: f64,
    prev_state: [f64; 6],
    touchdown: Option<Touchdown>,
    bad_contact: bool,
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
        let template = RocketWorld::new(&cfg.world, &cfg.vehicle, cfg.preset, 0.5 * w.width_m, w.height_m)?;
        Ok(Self {
            world: template.clone(),
            body_mass0_kg: template.body_mass_kg(),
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

    /// State of the vehicle's centre of mass relative to the deck centre.
    fn relative_state(&self) -> [f64; 6] {
        let s = self.world.vehicle_state();
        let b = self.world.barge();
        [s.x - b.centre_x_m, s.z - b.centre_height_m(), s.vx, s.vz, s.theta, s.omega]
    }

    /// The thesis observation: body origin relative to the deck centre, the body's own
    /// centre-of-mass velocity, angle and rate; s6 the +x leg (the original's `legs[0]`).
    fn thesis_state(&self, c: &Contacts) -> [f64; 8] {
        let wp = &self.cfg.world;
        let b = self.world.body_state();
        let deck = self.world.barge();
        let rel = [b.x - deck.centre_x_m, b.z - deck.centre_height_m(), b.vx, b.vz, b.angle, b.omega];
        thesis_observation(&rel, c.right_leg, c.left_leg, wp.width_m, wp.height_m)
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

    fn observe(&self, rel: &[f64; 6], n: &[f64; 8], c: &Contacts) -> Obs {
        let mut data = [0.0; 10];
        match self.cfg.observation {
            ObservationMode::Full => {
                data[..6].copy_from_slice(rel);
                data[6] = f64::from(u8::from(c.left_leg));
                data[7] = f64::from(u8::from(c.right_leg));
                data[8] = self.world.fuel_kg();
                data[9] = self.world.vehicle_mass_kg();
                Obs { data, len: 10 }
            }
            ObservationMode::Thesis => {
                data[..8].copy_from_slice(n);
                Obs { data, len: 8 }
            }
        }
    }

    fn info(
        &self,
        rel: [f64; 6],
        n: [f64; 8],
        c: Contacts,
        thrust: ThrustReport,
        flags: [bool; 2],
        f: [f64; 2],
    ) -> Info {
        let wp = &self.cfg.world;
        let used = self.body_mass0_kg - self.world.body_mass_kg();
        let strict = strict_verdict(
            &StrictInput {
                at_rest: self.end == Some(EndReason::Asleep),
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
            mass_kg: self.world.vehicle_mass_kg(),
            thrust,
            disturbance_n: f,
            clipped: flags[0],
            engines_cut: flags[1],
            touchdown: self.touchdown,
            end: self.end,
            thesis_verdict: ThesisVerdict::from_contacts(c.left_leg, c.right_leg),
            strict_verdict: strict,
            final_cost: final_state_cost(&n, used),
        }
    }

    /// Start the world for an episode (see the type's docs); returns the shaping that the first
    /// step's reward is taken against.
    fn start(&mut self, opts: &ResetOptions, init: &InitialState) -> f64 {
        self.world = self.template.clone();
        let b0 = self.barge_at(0.0);
        self.world.set_barge(b0, false);
        if let Some(r) = &opts.recorded {
            self.world.set_bodies_state(&r.bodies);
            self.world.set_fuel_and_body_mass(r.fuel_kg, r.body_mass_kg);
            return shaping(&self.thesis_state(&Contacts::default()), false);
        }
        let wp = &self.cfg.world;
        let origin = [init.x_frac * wp.width_m, init.z_frac * wp.height_m];
        match self.cfg.preset {
            Preset::Thesis => {
                self.world.place_rigid(origin, 0.0, [0.0, 0.0], 0.0, 0.0);
                self.world.step(&Actuation::off());
                // The original's prev_shaping is that of its reset step, before the adjustment.
                let n = self.thesis_state(&self.world.contacts());
                let sh = shaping(&n, n[3] > 0.0);
                self.world.adjust_body_only(init.vx_m_s, init.vz_m_s, init.theta_rad, init.omega_rad_s);
                self.world.step_passive();
                sh
            }
            Preset::Physical => {
                let v = [init.vx_m_s, init.vz_m_s];
                self.world.place_rigid(origin, init.theta_rad, v, init.omega_rad_s, 0.0);
                let n = self.thesis_state(&Contacts::default());
                shaping(&n, n[3] > 0.0)
            }
        }
    }

    /// The disturbance force of the step starting at time `t` (advances the gust process).
    fn disturbance(&mut self, t: f64) -> [f64; 2] {
        let dt = self.cfg.world.dt_s;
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
        f
    }

    /// The end rule after a step (module docs), in the order the reasons are reported.
    fn end_reason(&self, n: &[f64; 8], c: &Contacts) -> Option<EndReason> {
        let physical = self.cfg.preset == Preset::Physical;
        if c.body || (physical && c.nozzle) {
            Some(EndReason::BodyContact)
        } else if physical && c.sea {
            Some(EndReason::Sea)
        } else if n[0].abs() >= 1.0 {
            Some(EndReason::OutX)
        } else if n[1] < 0.0 {
            Some(EndReason::Below)
        } else if n[1] > 1.3 {
            Some(EndReason::Above)
        } else if n[4].abs() > 35f64.to_radians() {
            Some(EndReason::Tilt)
        } else if self.world.asleep() {
            Some(EndReason::Asleep)
        } else {
            None
        }
    }

    /// Step with an extra external force on top of the configured disturbances (a recorded
    /// trajectory's forces, e.g. `gnc validate rocket`).
    ///
    /// # Errors
    /// As [`Env::step`]; a non-finite force is an error too.
    pub fn step_with_force(
        &mut self,
        action: &[f64; 3],
        force_n: [f64; 2],
    ) -> Result<Step<Obs, Info>, EnvError> {
        if let Some(i) = action.iter().position(|v| !v.is_finite()) {
            return Err(EnvError::NonFinite { index: i, value: action[i] });
        }
        if let Some(i) = force_n.iter().position(|v| !v.is_finite()) {
            return Err(EnvError::NonFinite { index: 3 + i, value: force_n[i] });
        }
        if self.end.is_some() {
            return Err(EnvError::EpisodeOver);
        }
        let lim = self.cfg.vehicle.gimbal_limit_rad;
        let (main, side, nozzle) =
            (action[0].clamp(0.0, 1.0), action[1].clamp(-1.0, 1.0), action[2].clamp(-lim, lim));
        let clipped = main != action[0] || side != action[1] || nozzle != action[2];
        let dt = self.cfg.world.dt_s;
        let t = self.steps as f64 * dt;
        let cut = self.cfg.engine_cut_on_contact && self.legs_touched;
        let mut act = Actuation { main, side, nozzle_rad: nozzle, ..Actuation::off() };
        if cut {
            act.main = 0.0;
            act.side = 0.0;
            if self.cfg.preset == Preset::Thesis {
                act.nozzle_rad = 0.0;
            }
        }
        if self.cfg.thrust_noise > 0.0 {
            act.main_thrust_factor =
                1.0 + self.cfg.thrust_noise * self.streams.noise.random_range(-1.0..=1.0);
        }
        let mut f = self.disturbance(t);
        f[0] += force_n[0];
        f[1] += force_n[1];
        act.external_force_n = f;
        if self.dist.barge != BargeMotion::Still {
            let b = self.barge_at(t + dt);
            self.world.set_barge(b, true);
        }
        let thrust = self.world.step(&act);
        self.steps += 1;
        let c = self.world.contacts();
        let rel = self.relative_state();
        if (c.left_leg || c.right_leg) && self.touchdown.is_none() {
            self.touchdown =
                Some(Touchdown { time_s: t, vx_m_s: self.prev_state[2], vz_m_s: self.prev_state[3] });
        }
        self.legs_touched |= c.left_leg || c.right_leg;
        self.bad_contact |= c.body || c.nozzle || c.sea;
        let n = self.thesis_state(&c);
        self.end = self.end_reason(&n, &c);
        let info = self.info(rel, n, c, thrust, [clipped, cut], f);
        let sh = shaping(&n, n[3] > 0.0);
        let end = match self.end {
            None => RewardEnd::Running,
            Some(EndReason::Asleep) => RewardEnd::Rest,
            Some(_) => RewardEnd::Failure,
        };
        let r = reward(sh, self.prev_shaping, thrust.main_level, thrust.side_level, end);
        self.prev_shaping = sh;
        self.prev_state = rel;
        self.last_info = Some(info);
        Ok(Step {
            obs: self.observe(&rel, &n, &c),
            reward: r,
            terminated: self.end.is_some(),
            truncated: false,
            info,
        })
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
        let dist = opts.disturbances.clone().unwrap_or_else(|| self.cfg.disturbances.clone());
        dist.validate().map_err(|e| e.within("disturbances"))?;
        let fr = init.to_fractions();
        if let Some(i) = fr.iter().position(|v| !v.is_finite()) {
            return Err(
                gnc::config::InvalidField::new(format!("initial[{i}]"), fr[i], "a finite number").into()
            );
        }
        if let Some(r) = &opts.recorded {
            let b = &r.bodies;
            let ok = [b.body, b.legs[0], b.legs[1], b.nozzle].iter().all(|s| s.is_finite())
                && r.fuel_kg.is_finite()
                && r.fuel_kg >= 0.0
                && r.body_mass_kg.is_finite()
                && r.body_mass_kg > 0.0;
            if !ok {
                return Err(gnc::config::InvalidField::new(
                    "recorded",
                    "a non-finite state",
                    "finite body states, fuel >= 0, mass > 0",
                )
                .into());
            }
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
        self.prev_shaping = self.start(&opts, &init);
        self.body_mass0_kg = self.template.body_mass_kg();
        self.gust_n = 0.0;
        if let Some(g) = self.dist.gusts {
            self.gust_n = g.sigma_n * gnc::rng::normal(&mut self.streams.gusts);
        }
        self.steps = 0;
        self.touchdown = None;
        self.bad_contact = false;
        self.legs_touched = false;
        self.end = None;
        let rel = self.relative_state();
        let c = Contacts::default();
        let n = self.thesis_state(&c);
        let info = self.info(rel, n, c, ThrustReport::default(), [false, false], [0.0, 0.0]);
        self.prev_state = rel;
        let obs = self.observe(&rel, &n, &c);
        self.last_info = Some(info);
        Ok((obs, info))
    }

    fn step(&mut self, action: &[f64; 3]) -> Result<Step<Obs, Info>, EnvError> {
        self.step_with_force(action, [0.0, 0.0])
    }

    /// [main ∈ [0, 1], side ∈ [−1, 1], nozzle ∈ ±gimbal limit rad]: what `step` takes unclipped.
    fn action_space(&self) -> BoxSpace {
        let lim = self.cfg.vehicle.gimbal_limit_rad;
        BoxSpace { low: vec![0.0, -1.0, -lim], high: vec![1.0, 1.0, lim] }
    }

    /// Full: [x, z, ẋ, ż, θ, θ̇] unbounded, the two contacts in [0, 1], fuel in [0, the tank],
    /// mass ≥ 0; thesis: the normalised 8-vector, its two contacts in [0, 1].
    fn observation_space(&self) -> BoxSpace {
        let inf = f64::INFINITY;
        match self.cfg.observation {
            ObservationMode::Full => {
                let mut b = BoxSpace::unbounded(10);
                b.low[6..].copy_from_slice(&[0.0, 0.0, 0.0, 0.0]);
                b.high[6..].copy_from_slice(&[1.0, 1.0, self.template.initial_fuel_kg(), inf]);
                b
            }
            ObservationMode::Thesis => {
                let mut b = BoxSpace::unbounded(8);
                b.low[6..].copy_from_slice(&[0.0, 0.0]);
                b.high[6..].copy_from_slice(&[1.0, 1.0]);
                b
            }
        }
    }
}

impl AsRef<[f64]> for Obs {
    fn as_ref(&self) -> &[f64] {
        self.as_slice()
    }
}
