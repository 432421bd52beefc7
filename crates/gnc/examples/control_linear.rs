//! The linear control laws on a double integrator (position, velocity; force input, 10 Hz):
//! PID, discrete LQR from the DARE, and a linear MPC with input bounds and a soft velocity
//! bound, each bringing the state from x = 10 m at rest to the origin. Prints the settling time
//! and the largest |u| and |v| of each.
//!
//! `cargo run --release -p gnc --example control_linear`

use gnc::control::lqr::dlqr;
use gnc::control::mpc_linear::{LinearMpc, LinearMpcSettings, MpcModel, MpcStatus};
use gnc::control::pid::{Pid, PidSettings};
use nalgebra::{DMatrix, DVector, Matrix1, Matrix2, Vector2};

const H: f64 = 0.1;
const U_MAX: f64 = 1.0;
const V_MAX: f64 = 1.5;

fn plant(x: Vector2<f64>, u: f64) -> Vector2<f64> {
    Vector2::new(x[0] + H * x[1] + 0.5 * H * H * u, x[1] + H * u)
}

/// Runs a controller for 40 s; returns (settling time to |x| < 1 cm, max |u|, max |v|).
fn run(mut control: impl FnMut(Vector2<f64>) -> f64) -> (f64, f64, f64) {
    let mut x = Vector2::new(10.0, 0.0);
    let (mut settle, mut umax, mut vmax) = (f64::NAN, 0.0f64, 0.0f64);
    for k in 0..400 {
        let u = control(x);
        umax = umax.max(u.abs());
        vmax = vmax.max(x[1].abs());
        x = plant(x, u);
        if x.norm() < 1e-2 && settle.is_nan() {
            settle = (k + 1) as f64 * H;
        } else if x.norm() >= 1e-2 {
            settle = f64::NAN;
        }
    }
    (settle, umax, vmax)
}

fn main() {
    let a = Matrix2::new(1.0, H, 0.0, 1.0);
    let b = Vector2::new(0.5 * H * H, H);
    let q = Matrix2::new(1.0, 0.0, 0.0, 0.5);
    let r = Matrix1::new(0.1);

    let mut pid = Pid::new(PidSettings {
        kp: 0.6,
        kd: 1.2,
        tf_s: 0.05,
        sample_time_s: H,
        u_min: -U_MAX,
        u_max: U_MAX,
        ..Default::default()
    })
    .expect("valid PID");
    let pid_result = run(|x| pid.update(0.0, x[0]));

    let (k, p) = dlqr(&a, &b, &q, &r).expect("stabilisable");
    let lqr_result = run(|x| (-(k * x)[0]).clamp(-U_MAX, U_MAX));

    let model = MpcModel {
        a: DMatrix::from_column_slice(2, 2, a.as_slice()),
        b: DMatrix::from_column_slice(2, 1, b.as_slice()),
        q: DMatrix::from_column_slice(2, 2, q.as_slice()),
        r: DMatrix::from_element(1, 1, r[0]),
        p: Some(DMatrix::from_column_slice(2, 2, p.as_slice())),
        u_min: DVector::from_element(1, -U_MAX),
        u_max: DVector::from_element(1, U_MAX),
        x_min: DVector::from_vec(vec![f64::NEG_INFINITY, -V_MAX]),
        x_max: DVector::from_vec(vec![f64::INFINITY, V_MAX]),
        ..MpcModel::zeros(2, 1)
    };
    let settings = LinearMpcSettings { horizon: 30, control_horizon: 10, ..Default::default() };
    let mut mpc = LinearMpc::new(model, settings).expect("valid MPC");
    let mpc_result = run(|x| match mpc.step(x.as_slice()).expect("finite state") {
        MpcStatus::Solved | MpcStatus::Fallback(_) => mpc.input()[0],
    });

    println!("controller  settle_s  max|u|  max|v| (bounds |u| ≤ {U_MAX}, soft |v| ≤ {V_MAX})");
    for (name, (t, u, v)) in [("PID", pid_result), ("LQR (clamped)", lqr_result), ("MPC", mpc_result)] {
        println!("{name:<13} {t:>6.1}  {u:>6.3}  {v:>6.3}");
    }
    println!("MPC fallbacks: {}", mpc.fallbacks());
}
