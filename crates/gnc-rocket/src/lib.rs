//! # gnc-rocket — vertical rocket barge landing on rapier2d
//!
//! The thesis's simulator (a 1:30 Falcon 9 first stage landing on a barge, spec §1) rebuilt on
//! rapier2d at 60 Hz with the original's geometry and masses, two behaviour presets
//! ([`params::Preset`]: `thesis` reproduces the original 2017 Box2D simulator, quirks included;
//! `physical` gives the same vehicle a real vehicle's actuators), Gymnasium-style environment
//! semantics, the 24 benchmark cases, the thesis and strict verdicts, the design model used by
//! the controllers, episode replay, and validation against recorded trajectories of the original
//! ([`validate`]: on its 24 reference files the body origin stays within 0.031 m, the angle within
//! 0.0055 rad and the velocity within 0.032 m/s of the original's before touchdown).
//!
//! The design model's state is x = [x, z, ẋ, ż, θ, θ̇] of the vehicle's centre of mass (body, legs
//! and nozzle) relative to the landing target, θ counter-clockwise from upright; its input is
//! u = [F_E, F_S, φ] (main thrust N, side thrust N, gimbal rad, φ = −(ψ − θ) with ψ the nozzle's
//! world angle). Its Newton–Euler equations ([`model`]) are
//!
//! m ẍ = F_E sin(φ − θ) + F_S cos θ,  m z̈ = F_E cos(φ − θ) + F_S sin θ − m g,
//! J θ̈ = F_E l₁ sin φ − F_S l₂,
//!
//! with m, J, l₁ (centre of mass to gimbal pivot) and l₂ (centre of mass to side thrusters)
//! read from the rapier bodies. The environment's action is the original's
//! [main ∈ [0, 1], side ∈ [−1, 1], nozzle rad]; [`world::actuators`] maps forces to commands.
//!
//! ```
//! use gnc_rocket::prelude::*;
//! let mut env = RocketEnv::new(EnvConfig::default()).unwrap();
//! let case = &benchmark_cases()[0];
//! let (obs, info) = env.reset(Some(7), Some(&case.reset_options())).unwrap();
//! assert_eq!(obs.len(), 10);
//! assert_eq!(info.end, None);
//! // The thesis reset protocol shares the body's −15 m/s with the legs and the nozzle.
//! assert!((env.world().bodies_state().body.vz + 13.3).abs() < 0.05);
//! let step = env.step(&[0.6, 0.0, 0.0]).unwrap();
//! assert!(!step.terminated && step.info.thrust.main_n > 0.0);
//! // Bad input is an error, never a panic or a NaN in the physics.
//! assert!(env.step(&[f64::NAN, 0.0, 0.0]).is_err());
//! // The design model, read from the rapier bodies: the original's 30.58 kg.
//! let m = DesignModel::from_world(env.world());
//! assert!((m.mass_kg - 30.58).abs() < 0.05);
//! ```
//!
//! Modules: [`params`] (defaults = the original's, presets), [`world`] (rapier; actuator laws),
//! [`env`](mod@env) (Gymnasium-style API, reset protocols, disturbances, batch), [`cases`] (24
//! benchmark cases, dispersion), [`verdict`] (verdicts, cost, reward), [`model`] (design model,
//! linearisations), [`validate`] (against recorded trajectories), [`replay`] (JSON + HTML),
//! [`render`] (RGB frames of the scene),
//! [`scenario`] (built-in demos), [`bench`](mod@bench) (`gnc bench` figures).
#![deny(missing_docs)]

pub mod bench;
pub mod cases;
pub mod controllers;
pub mod env;
pub mod eval;
pub mod learning;
pub mod model;
pub mod params;
pub mod render;
pub mod replay;
pub mod scenario;
pub mod validate;
pub mod verdict;
pub mod world;

pub use env::{
    BatchEnv, Env, EnvConfig, EnvError, Info, Obs, ObservationMode, ResetOptions, RocketEnv, Step,
};
pub use world::RocketWorld;

/// The common imports.
pub mod prelude {
    pub use crate::cases::{BenchmarkCase, MAX_STEPS, benchmark_cases, dispersed_cases};
    pub use crate::env::{
        BatchEnv, Env, EnvConfig, EnvError, Info, Obs, ResetOptions, RocketEnv, Step, TimeLimit,
    };
    pub use crate::model::{DesignModel, SmallAngleModel};
    pub use crate::params::Preset;
    pub use crate::verdict::{StrictVerdict, ThesisVerdict};
    pub use crate::world::{Actuation, RocketWorld, VehicleState};
}
