//! Landing controllers on the rocket environment, all behind one trait
//! ([`LandingController`]) so `gnc eval` runs them on the same cases:
//!
//! * [`thesis_pid::ThesisPid`] — the thesis's hand-tuned PID, with its quirks, as it ran;
//! * [`pid::DesignedPid`] — the thesis's three loops, designed by root locus (2 s rise to 90 %,
//!   4.5 % overshoot) on the decoupled plants of the design model;
//! * [`lqr::LandingLqr`] — discrete LQR on the design model linearised about hover;
//! * [`mpc::LandingMpc`] — linear MPC on a model linearised at each step (AD, analytic or finite
//!   differences through the physics), the altitude-profile reference and a terminal constraint.
//!
//! Shared parts: what a controller sees ([`ControlInput`]), the design constants
//! ([`design::DesignConstants`]), the map from physical inputs [F_E N, F_S N, φ rad] to the
//! environment's action under each preset ([`actuation::Actuators`]), and the descent reference
//! ([`guidance::DescentProfile`]).
//!
//! ```
//! use gnc_rocket::controllers::{ControllerKind, LandingController};
//! use gnc_rocket::env::{Env, EnvConfig, RocketEnv};
//! let mut env = RocketEnv::new(EnvConfig::default()).unwrap();
//! let (_, info) = env.reset(Some(0), None).unwrap();
//! let mut c = ControllerKind::Lqr.build(env.config()).unwrap();
//! c.reset(&gnc_rocket::controllers::ControlInput::new(env.world(), &info));
//! let a = c.act(&gnc_rocket::controllers::ControlInput::new(env.world(), &info));
//! assert!(a.iter().all(|v| v.is_finite()));
//! ```

pub mod actuation;
pub mod design;
pub mod guidance;
pub mod lqr;
pub mod mpc;
pub mod pid;
pub mod thesis_pid;

use crate::env::{EnvConfig, Info};
use crate::model::DesignModel;
use crate::world::RocketWorld;

/// What a controller sees at a control step: full state feedback, as in the thesis.
#[derive(Clone, Copy)]
pub struct ControlInput<'a> {
    /// Time since reset, s.
    pub time_s: f64,
    /// [x, z, ẋ, ż, θ, θ̇] of the vehicle's centre of mass relative to the target (deck centre
    /// on the deck surface), m, m/s, rad, rad/s.
    pub state: [f64; 6],
    /// The thesis's normalised observation (body origin; see [`crate::verdict`]).
    pub state_n: [f64; 8],
    /// Leg contacts (−x leg, +x leg).
    pub legs: [bool; 2],
    /// The world (for mass properties and the finite-difference linearisation).
    pub world: &'a RocketWorld,
}

impl<'a> ControlInput<'a> {
    /// From the world and the step's (or reset's) diagnostics.
    pub fn new(world: &'a RocketWorld, info: &Info) -> Self {
        Self {
            time_s: info.time_s,
            state: info.state,
            state_n: info.state_n,
            legs: [info.contacts.left_leg, info.contacts.right_leg],
            world,
        }
    }

    /// The design model measured from the world as it is now (fuel, legs, nozzle).
    pub fn measured_model(&self) -> DesignModel {
        DesignModel::from_world(self.world)
    }
}

/// A landing controller: an action [main, side, nozzle rad] per control step.
pub trait LandingController: Send {
    /// Short name (`pid`, `thesis-pid`, `lqr`, `mpc`).
    fn name(&self) -> &'static str;
    /// Start of an episode: clear the memory, take the first state (for references anchored
    /// at the start and the mass properties).
    fn reset(&mut self, input: &ControlInput);
    /// The environment action for this step.
    fn act(&mut self, input: &ControlInput) -> [f64; 3];
    /// Steps on which the controller could not compute a new control and kept the last good
    /// one (a failed QP, say).
    fn fallbacks(&self) -> u64 {
        0
    }
}

/// Why a controller could not be built.
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    /// A design parameter is out of range.
    #[error("invalid controller design: {0}")]
    Invalid(#[from] gnc::config::InvalidField),
    /// The design computation failed (no stabilising Riccati solution, a QP that cannot be set
    /// up).
    #[error("controller design failed: {0}")]
    Design(String),
}

/// The designs of the designed controllers (`gnc eval --design FILE.toml` reads one: tables
/// `[pid]`, `[lqr]`, `[mpc]`, each field optional with the documented defaults).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Designs {
    /// The designed PID.
    pub pid: pid::PidDesign,
    /// The LQR.
    pub lqr: lqr::LqrDesign,
    /// The MPC.
    pub mpc: mpc::MpcDesign,
}

/// The controllers `gnc eval` knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// [`pid::DesignedPid`].
    Pid,
    /// [`thesis_pid::ThesisPid`].
    ThesisPid,
    /// [`lqr::LandingLqr`].
    Lqr,
    /// [`mpc::LandingMpc`].
    Mpc,
}

impl ControllerKind {
    /// Every kind, in the order of the comparison tables.
    pub const ALL: [ControllerKind; 4] = [Self::Pid, Self::ThesisPid, Self::Lqr, Self::Mpc];

    /// From `pid`, `thesis-pid`, `lqr` or `mpc`.
    ///
    /// # Errors
    /// Any other name, with the accepted ones.
    pub fn parse(s: &str) -> Result<Self, gnc::config::InvalidField> {
        Self::ALL.into_iter().find(|k| k.name() == s).ok_or_else(|| {
            gnc::config::InvalidField::new("controller", s, "one of pid, thesis-pid, lqr, mpc")
        })
    }

    /// The name [`Self::parse`] accepts.
    pub fn name(self) -> &'static str {
        match self {
            Self::Pid => "pid",
            Self::ThesisPid => "thesis-pid",
            Self::Lqr => "lqr",
            Self::Mpc => "mpc",
        }
    }

    /// A controller of this kind with its default design for environments of `cfg`.
    ///
    /// # Errors
    /// A design that cannot be built (e.g. a Riccati equation without a stabilising solution).
    pub fn build(self, cfg: &EnvConfig) -> Result<Box<dyn LandingController>, ControllerError> {
        self.build_with(cfg, &Designs::default())
    }

    /// A controller of this kind with the design of `designs` for environments of `cfg`.
    ///
    /// # Errors
    /// As [`Self::build`].
    pub fn build_with(
        self,
        cfg: &EnvConfig,
        designs: &Designs,
    ) -> Result<Box<dyn LandingController>, ControllerError> {
        Ok(match self {
            Self::Pid => Box::new(pid::DesignedPid::new(designs.pid.clone(), cfg)?),
            Self::ThesisPid => Box::new(thesis_pid::ThesisPid::default()),
            Self::Lqr => Box::new(lqr::LandingLqr::new(designs.lqr.clone(), cfg)?),
            Self::Mpc => Box::new(mpc::LandingMpc::new(designs.mpc.clone(), cfg)?),
        })
    }
}
