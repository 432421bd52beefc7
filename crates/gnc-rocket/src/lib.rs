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
#![deny(missing_docs)]

pub mod bench;
pub mod cases;
pub mod env;
pub mod model;
pub mod params;
pub mod replay;
pub mod scenario;
pub mod verdict;
pub mod world;

pub use env::{
    BatchEnv, Env, EnvConfig, EnvError, Info, Obs, ObservationMode, ResetOptions, RocketEnv, Step,
};
pub use world::RocketWorld;
