//! # gnc-py — the `gnc` Python package's native module (`gnc._gnc`)
//!
//! PyO3 bindings, built by maturin into one abi3 wheel (CPython ≥ 3.9). The Python package
//! (`python/gnc`) builds its Gymnasium classes on these cores:
//! * [`lander::LanderCore`]: one rocket-landing environment (`gnc.RocketLander`);
//! * [`vector::VecCore`]: many copies stepped together with the GIL released
//!   (`gnc.RocketLanderVec`);
//! * [`api`]: `gnc solve`, `gnc run`, `gnc eval` and the campaigns' shards and merges, through
//!   the functions the `gnc` binary calls.
//!
//! Errors cross as Python exceptions (`ValueError` for bad input, `RuntimeError` for a failed run),
//! never as a crash of the interpreter.

pub mod api;
pub mod errors;
pub mod lander;
pub mod vector;

use pyo3::prelude::*;

/// The native module.
#[pymodule]
fn _gnc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<lander::LanderCore>()?;
    m.add_class::<vector::VecCore>()?;
    m.add_function(wrap_pyfunction!(api::solve, m)?)?;
    m.add_function(wrap_pyfunction!(api::run_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(api::eval_controller, m)?)?;
    m.add_function(wrap_pyfunction!(api::merge_eval, m)?)?;
    m.add_function(wrap_pyfunction!(api::monte_carlo_shard, m)?)?;
    m.add_function(wrap_pyfunction!(api::merge_monte_carlo, m)?)?;
    Ok(())
}
