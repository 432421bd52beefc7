//! # gnc-rocket — vertical rocket barge landing on rapier2d
//!
//! The thesis's simulator (a 1:30 Falcon 9 first stage landing on a barge, spec §1) rebuilt on
//! rapier2d at 60 Hz, with Gymnasium-style environment semantics, the 24 benchmark cases, the
//! thesis and strict verdicts, the design model used by the controllers and episode replay.
//!
//! The vehicle state is x = [x, z, ẋ, ż, θ, θ̇] of the vehicle's centre of mass (body, legs and
//! nozzle) relative to the landing target, θ counter-clockwise from upright; the input of the
//! design model is u = [F_E, F_S, φ] (main thrust N, side thrust N, gimbal rad). Its Newton–Euler
//! equations ([`model`]) are
//!
//! m ẍ = F_E sin(φ − θ) + F_S cos θ,  m z̈ = F_E cos(φ − θ) + F_S sin θ − m g,
//! J θ̈ = F_E l₁ sin φ − F_S l₂,
//!
//! with m, J, l₁ (centre of mass to gimbal pivot) and l₂ (centre of mass to side thrusters)
//! read from the rapier bodies.
//!
//! ```
//! use gnc_rocket::prelude::*;
//! let mut env = RocketEnv::new(EnvConfig::default()).unwrap();
//! let case = &benchmark_cases()[0];
//! let (obs, info) = env.reset(Some(7), Some(&case.reset_options())).unwrap();
//! assert_eq!(obs.len(), 10);
//! assert_eq!(info.end, None);
//! let step = env.step(&[0.6, 0.0, 0.0]).unwrap();
//! assert!(!step.terminated && step.info.thrust.main_n > 0.0);
//! // Bad input is an error, never a panic or a NaN in the physics.
//! assert!(env.step(&[f64::NAN, 0.0, 0.0]).is_err());
//! // The design model, read from the rapier bodies.
//! let m = DesignModel::from_world(env.world());
//! assert!((m.mass_kg - 30.5).abs() < 0.2);
//! ```
//!
//! Modules: [`params`] (defaults = the thesis), [`world`] (rapier), [`env`](mod@env) (Gymnasium-style
//! API, disturbances, batch), [`cases`] (24 benchmark cases, dispersion), [`verdict`] (verdicts,
//! cost, reward), [`model`] (design model, linearisations), [`replay`] (JSON + HTML),
//! [`scenario`] (built-in demos), [`bench`](mod@bench) (`gnc bench` figures).
#![deny(missing_docs)]

pub mod bench;
pub mod cases;
pub mod env;
pub mod model;
pub mod params;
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
    pub use crate::verdict::{StrictVerdict, ThesisVerdict};
    pub use crate::world::{Actuation, RocketWorld, VehicleState};
}
