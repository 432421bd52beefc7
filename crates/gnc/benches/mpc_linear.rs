//! Criterion benches of one linear-MPC step (numbers updated + QP solved) on a 6-state,
//! 3-input system at horizons 10 and 30, for each QP backend.
//!
//! The states cycle through a recorded closed-loop run from far off (input bounds and soft
//! velocity bounds active early, inactive near the target), so the figure is an average over
//! realistic active sets rather than one lucky state.

use criterion::{Criterion, criterion_group, criterion_main};
use gnc::control::mpc_linear::{LinearMpc, LinearMpcSettings, MpcModel, MpcSolver};
use nalgebra::{DMatrix, DVector};
use std::hint::black_box;

/// Three lightly coupled, damped double integrators at 60 Hz under gravity (as in the tests).
fn model() -> MpcModel {
    let h = 1.0 / 60.0;
    let mut a = DMatrix::identity(6, 6);
    let mut b = DMatrix::zeros(6, 3);
    for i in 0..3 {
        a[(i, 3 + i)] = h;
        a[(3 + i, 3 + i)] = 1.0 - 0.1 * h;
        b[(i, i)] = 0.5 * h * h;
        b[(3 + i, i)] = h;
    }
    a[(3, 2)] = 0.2 * h;
    a[(4, 0)] = -0.1 * h;
    b[(5, 0)] = 0.05 * h;
    MpcModel {
        a,
        b,
        c: DVector::from_vec(vec![0.0, 0.0, 0.0, 0.0, 0.0, -9.81 * h]),
        q: DMatrix::from_diagonal(&DVector::from_vec(vec![10.0, 10.0, 10.0, 1.0, 1.0, 1.0])),
        r: DMatrix::identity(3, 3) * 0.01,
        s: DMatrix::identity(3, 3) * 0.01,
        u_min: DVector::from_vec(vec![-15.0, -15.0, 0.0]),
        u_max: DVector::from_vec(vec![15.0, 15.0, 25.0]),
        x_min: DVector::from_vec(vec![
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
            -2.0,
            -2.0,
            -3.0,
        ]),
        x_max: DVector::from_vec(vec![f64::INFINITY, f64::INFINITY, f64::INFINITY, 2.0, 2.0, 3.0]),
        ..MpcModel::zeros(6, 3)
    }
}

fn controller(n: usize, solver: MpcSolver) -> LinearMpc {
    let settings = LinearMpcSettings { horizon: n, control_horizon: n, solver, ..Default::default() };
    let mut mpc = LinearMpc::new(model(), settings).expect("valid MPC");
    mpc.set_reference_constant(&[1.0, 1.0, 1.0, 0.0, 0.0, 0.0]).expect("reference");
    mpc.set_input_reference(&[0.0, 0.0, 9.81]).expect("input reference");
    mpc
}

/// 300 states of a closed-loop run (5 s) from far off.
fn trajectory(n: usize) -> Vec<[f64; 6]> {
    let m = model();
    let mut mpc = controller(n, MpcSolver::CondensedActiveSet);
    let mut x = DVector::from_vec(vec![-4.0, 3.0, 6.0, 0.0, 1.5, -2.0]);
    let mut out = Vec::new();
    for _ in 0..300 {
        out.push([x[0], x[1], x[2], x[3], x[4], x[5]]);
        mpc.step(x.as_slice()).expect("step");
        let u = DVector::from_column_slice(mpc.input());
        x = &m.a * &x + &m.b * &u + &m.c;
    }
    out
}

fn benches(c: &mut Criterion) {
    for n in [10, 30] {
        let states = trajectory(n);
        for (name, solver) in [
            ("condensed_active_set", MpcSolver::CondensedActiveSet),
            ("dense_active_set", MpcSolver::DenseActiveSet),
            ("clarabel", MpcSolver::Clarabel),
        ] {
            let mut mpc = controller(n, solver);
            let mut i = 0;
            c.bench_function(&format!("mpc_step_6x3_h{n}_{name}"), |b| {
                b.iter(|| {
                    i = (i + 1) % states.len();
                    mpc.step(black_box(&states[i])).expect("step")
                })
            });
            // Per-step distribution over the run (criterion's figure is a mean over states).
            let mut per_step = Vec::with_capacity(10 * states.len());
            let mut its = Vec::with_capacity(10 * states.len());
            for _ in 0..10 {
                for x in &states {
                    let t0 = std::time::Instant::now();
                    black_box(mpc.step(black_box(x)).expect("step"));
                    per_step.push(t0.elapsed().as_secs_f64() * 1e6);
                    its.push(mpc.qp_iterations());
                }
            }
            per_step.sort_by(f64::total_cmp);
            its.sort_unstable();
            let q = |p: f64| per_step[((per_step.len() - 1) as f64 * p) as usize];
            eprintln!(
                "{name} h{n}: per step median {:.1} µs, p90 {:.1}, p99 {:.1}, max {:.1}; QP iterations median {}, max {}; {} fallbacks; QP size {:?}",
                q(0.5),
                q(0.9),
                q(0.99),
                q(1.0),
                its[its.len() / 2],
                its[its.len() - 1],
                mpc.fallbacks(),
                mpc.qp_size()
            );
        }
    }
}

/// LTV use: a new (A, B, c) every step (here A perturbed with the state), then the step.
fn benches_ltv(c: &mut Criterion) {
    for n in [10, 30] {
        let states = trajectory(n);
        let base = model();
        for (name, solver) in [
            ("condensed_active_set", MpcSolver::CondensedActiveSet),
            ("dense_active_set", MpcSolver::DenseActiveSet),
        ] {
            let mut mpc = controller(n, solver);
            let mut a = base.a.clone();
            let mut i = 0;
            c.bench_function(&format!("mpc_ltv_step_6x3_h{n}_{name}"), |b| {
                b.iter(|| {
                    i = (i + 1) % states.len();
                    let x = &states[i];
                    a[(3, 2)] = 0.2 / 60.0 * (1.0 + 0.01 * x[2]);
                    mpc.set_model(&a, &base.b, &base.c).expect("model");
                    mpc.step(black_box(x)).expect("step")
                })
            });
        }
    }
}

criterion_group!(mpc_linear, benches, benches_ltv);
criterion_main!(mpc_linear);
