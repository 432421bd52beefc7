//! `gnc bench`: the performance figures of every crate, by dotted name.

use gnc::bench::{Figure, Unit, time_per_call};
use gnc::integrate::{Dp54, Dp54Settings, rk4_step};
use nalgebra::SVector;

/// Three-dimensional two-body problem, μ = 1: the 6-state model of the integrator figures.
fn kepler6(_t: f64, y: &SVector<f64, 6>) -> SVector<f64, 6> {
    let r2 = y[0] * y[0] + y[1] * y[1] + y[2] * y[2];
    let k = -1.0 / (r2 * r2.sqrt());
    SVector::<f64, 6>::new(y[3], y[4], y[5], k * y[0], k * y[1], k * y[2])
}

fn kepler_start() -> SVector<f64, 6> {
    SVector::<f64, 6>::new(0.5, 0.0, 0.0, 0.0, 1.6, 0.3)
}

/// The core crate's figures whose name `keep` accepts.
pub fn core_figures(keep: &dyn Fn(&str) -> bool) -> Vec<Figure> {
    let mut out = Vec::new();
    if keep("integrate.rk4_step_6") {
        let mut y = kepler_start();
        let mut t = 0.0;
        out.push(time_per_call("integrate.rk4_step_6", Unit::Ns, 1.0, || {
            y = rk4_step(&kepler6, t, &y, 1e-3);
            t += 1e-3;
            if t > 100.0 {
                (t, y) = (0.0, kepler_start());
            }
            y[0]
        }));
    }
    if keep("integrate.dp54_step_6") {
        let settings = Dp54Settings { rtol: 1e-9, atol: 1e-12, ..Default::default() };
        let mut ode = Dp54::new(0.0, kepler_start(), settings.clone()).expect("valid settings");
        out.push(time_per_call("integrate.dp54_step_6", Unit::Ns, 1.0, || {
            if ode.step(&kepler6, f64::INFINITY).is_err() || ode.t() > 1e4 {
                ode = Dp54::new(0.0, kepler_start(), settings.clone()).expect("valid settings");
            }
            ode.t()
        }));
    }
    out
}

/// Every figure, optionally only those whose name starts with `filter` (the others are not
/// timed).
pub fn all(filter: Option<&str>) -> Vec<Figure> {
    type Source = fn(&dyn Fn(&str) -> bool) -> Vec<Figure>;
    let sources: &[Source] = &[
        core_figures,
        gnc_tether::bench::figures_where,
        gnc_tether::bench_ocp::figures_where,
        gnc_rocket::bench::figures_where,
    ];
    let keep = |name: &str| filter.is_none_or(|p| name.starts_with(p));
    sources.iter().flat_map(|f| f(&keep)).collect()
}
