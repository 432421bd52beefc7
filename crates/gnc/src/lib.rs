//! # gnc — guidance, navigation and control numerics
//!
//! Domain-agnostic building blocks: model traits generic over the scalar ([`dynamics`]),
//! integrators ([`integrate`]), linearisation and discretisation ([`linear`]), state estimation
//! ([`estimate`]), optimal control ([`ocp`]), control laws ([`control`]), the closed-loop
//! harness ([`sim`]), SVG figures ([`plot`]) and environments with Gymnasium semantics for learning ([`mod@env`]). This
//! crate knows no vehicle.
//!
//! The models are continuous-time systems ẋ = f(t, x, u; p), y = h(t, x, u; p); one definition
//! written against [`Scalar`] serves simulation (f64), estimation and optimisation (its exact
//! derivatives by forward-mode automatic differentiation).
#![deny(missing_docs)]

pub mod bench;
pub mod config;
pub mod control;
pub mod dynamics;
pub mod env;
pub mod estimate;
pub mod integrate;
pub mod linear;
pub mod ocp;
pub mod plot;
pub mod rng;
pub mod scalar;
pub mod sim;

pub use scalar::{Scalar, cst};

/// The common imports.
pub mod prelude {
    pub use crate::dynamics::{Dynamics, Linearization, MeasurementModel, linearize};
    pub use crate::scalar::{Scalar, cst};
    pub use nalgebra::{SMatrix, SVector};
}
