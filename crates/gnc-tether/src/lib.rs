//! # gnc-tether — tethered satellite systems
//!
//! Models of a two-body tethered satellite (mother m1, subsatellite m2) on a Keplerian orbit:
//! the straight inelastic tether ([`rigid`]) used for control and estimation, and the retrieval
//! benchmark of the seed's section 5.4.
#![deny(missing_docs)]

pub mod bench;
pub mod estimation;
pub mod multibody;
pub mod params;
pub mod plot;
pub mod rigid;
pub mod scenario;
pub mod sensors;
pub mod retrieval;
pub mod bench_ocp;
