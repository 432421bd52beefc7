//! Criterion benches of the integrators (the detailed view behind `gnc bench`).

use criterion::{Criterion, criterion_group, criterion_main};
use gnc::dynamics::linearize;
use gnc::integrate::{Dp54, Dp54Settings, rk4_step};
use gnc::linear::rk4_discretize;
use gnc::prelude::*;
use std::hint::black_box;

fn kepler6(_t: f64, y: &SVector<f64, 6>) -> SVector<f64, 6> {
    let r2 = y[0] * y[0] + y[1] * y[1] + y[2] * y[2];
    let k = -1.0 / (r2 * r2.sqrt());
    SVector::<f64, 6>::new(y[3], y[4], y[5], k * y[0], k * y[1], k * y[2])
}

/// The Kepler problem as a model, for the AD figures (thrust acceleration as input).
struct Kepler;
impl Dynamics<6, 3> for Kepler {
    fn f<S: Scalar>(&self, _t: S, y: &SVector<S, 6>, u: &SVector<S, 3>) -> SVector<S, 6> {
        let r2 = y[0] * y[0] + y[1] * y[1] + y[2] * y[2];
        let k = -(r2 * r2.sqrt()).recip();
        SVector::<S, 6>::new(y[3], y[4], y[5], k * y[0] + u[0], k * y[1] + u[1], k * y[2] + u[2])
    }
}

fn benches(c: &mut Criterion) {
    let y0 = SVector::<f64, 6>::new(0.5, 0.0, 0.0, 0.0, 1.6, 0.3);
    c.bench_function("rk4_step_6", |b| b.iter(|| rk4_step(&kepler6, 0.0, black_box(&y0), 1e-3)));
    c.bench_function("dp54_orbit_6", |b| {
        b.iter(|| {
            let mut ode =
                Dp54::new(0.0, y0, Dp54Settings { rtol: 1e-9, atol: 1e-12, ..Default::default() }).unwrap();
            ode.integrate_to(&kepler6, 2.0, &mut []).unwrap();
            ode.stats().accepted
        })
    });
    let u = SVector::<f64, 3>::zeros();
    c.bench_function("linearize_6x3", |b| b.iter(|| linearize(&Kepler, 0.0, black_box(&y0), &u)));
    c.bench_function("rk4_discretize_6x3", |b| {
        b.iter(|| rk4_discretize(&Kepler, 0.0, black_box(&y0), &u, 1e-2))
    });
}

criterion_group!(integrate, benches);
criterion_main!(integrate);
