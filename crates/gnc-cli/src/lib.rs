//! The `gnc` command's jobs as a library, so the binary and the Python package (`gnc-py`) run
//! the same code: scenarios ([`scenario`]), `gnc solve` ([`cmd_solve`]), `gnc eval`
//! ([`cmd_eval`]), Monte Carlo campaigns and their shards ([`cmd_montecarlo`], [`cmd_merge`]),
//! and the learned policies ([`learned`]). The binary (`src/main.rs`) parses the command line
//! and prints.

pub mod cart_pendulum;
pub mod cmd_eval;
pub mod cmd_merge;
pub mod cmd_montecarlo;
pub mod cmd_solve;
pub mod learned;
pub mod scenario;
