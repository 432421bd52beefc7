//! The `gnc` command's jobs as a library, so the binary and the Python package (`gnc-py`) run
//! the same code: scenarios ([`scenario`]), `gnc solve` ([`cmd_solve`]), `gnc eval`
//! ([`cmd_eval`]), Monte Carlo campaigns and their shards ([`cmd_montecarlo`], [`cmd_merge`]),
//! and the learned policies ([`learned`]). The binary (`src/main.rs`) parses the command line
//! and prints.
//!
//! # Example
//!
//! Run a built-in scenario as `gnc run cart-pendulum` does, without writing anything:
//!
//! ```
//! let s = gnc_cli::scenario::load("cart-pendulum").expect("a built-in scenario");
//! let (summary, files) = s.run_files(s.seed).expect("the run completes");
//! assert_eq!(summary.scenario, "cart-pendulum");
//! assert!(files.names().iter().any(|f| f == "summary.json"));
//! ```

pub mod cart_pendulum;
pub mod cmd_eval;
pub mod cmd_merge;
pub mod cmd_montecarlo;
pub mod cmd_solve;
pub mod learned;
pub mod scenario;
