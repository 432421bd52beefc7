//! # gnc-tether — tethered satellite systems
//!
//! Models of a two-body tethered satellite (mother m1, subsatellite m2) on a Keplerian orbit
//! (seed sections 2–5):
//!
//! - [`params`]: the one dimensional parameter set ([`params::TetherParams`]), validated.
//! - [`rigid`]: the straight inelastic tether used for control and estimation — the classic
//!   planar benchmark model, the general 3D / eccentric / massive-tether model in true anomaly
//!   (tension, reel-rate or reel-acceleration input) and its time-domain form.
//! - [`multibody`]: the lumped-mass elastic tether, the truth plant (adaptive Dormand–Prince,
//!   slack events, bead insertion and removal).
//! - [`convergence`]: the sweep over axial stiffness and segment length showing the multibody
//!   tether converge to the rigid model.
//! - [`sensors`]: deployer tension vector, reel rate, GPS with Gauss–Markov errors, as sensor
//!   blocks of `gnc::sim::harness`.
//! - [`estimation`]: measurement and process models for the filters of `gnc::estimate`.
//! - [`harness`]: the plant and the estimator as blocks of `gnc::sim::harness` (the seed's
//!   Fig. 7 closed loop).
//! - [`scenario`]: the `tether-estimation` scenario (run on the harness).
//! - [`retrieval_loop`]: the `tether-retrieval` scenario, the seed's Fig. 6/7 closed loop —
//!   multibody truth, sensors, CKF and the pseudospectral NMPC on the harness (tension, reel
//!   rate or reel acceleration control); [`retrieval_mc`]: its Monte Carlo campaigns, sharded
//!   and merged.
//! - [`bench`](mod@bench): the estimator figures of `gnc bench`; the retrieval benchmark of the seed's
//!   section 5.4 lives in `retrieval` and `bench_ocp`.
#![deny(missing_docs)]

pub mod bench;
pub mod bench_ocp;
pub mod convergence;
pub mod estimation;
pub mod harness;
pub mod multibody;
pub mod params;
pub mod retrieval;
pub mod retrieval_loop;
pub mod retrieval_mc;
pub mod rigid;
pub mod scenario;
pub mod sensors;
