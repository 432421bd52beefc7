//! Integrator correctness: convergence order, long-term accuracy, dense output, events.

use gnc::integrate::{Direction, Dp54, Dp54Settings, Event, Outcome, rk4};
use nalgebra::{SVector, Vector2};
use std::f64::consts::PI;

/// Least-squares slope of log(err) against log(h).
fn fitted_slope(h: &[f64], e: &[f64]) -> f64 {
    let n = h.len() as f64;
    let (lx, ly): (Vec<f64>, Vec<f64>) = h.iter().zip(e).map(|(h, e)| (h.ln(), e.ln())).unzip();
    let mx = lx.iter().sum::<f64>() / n;
    let my = ly.iter().sum::<f64>() / n;
    let sxy: f64 = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = lx.iter().map(|x| (x - mx).powi(2)).sum();
    sxy / sxx
}

#[test]
fn rk4_global_error_converges_at_order_four() {
    // y' = y cos t, y(0) = 1: y = exp(sin t). Non-autonomous, so the time arguments matter.
    let f = |t: f64, y: &SVector<f64, 1>| SVector::<f64, 1>::new(y[0] * t.cos());
    let t1: f64 = 3.0;
    let exact = t1.sin().exp();
    let ns = [20usize, 40, 80, 160, 320];
    let hs: Vec<f64> = ns.iter().map(|&n| t1 / n as f64).collect();
    let errs: Vec<f64> =
        ns.iter().map(|&n| (rk4(&f, 0.0, &SVector::<f64, 1>::new(1.0), t1, n)[0] - exact).abs()).collect();
    let slope = fitted_slope(&hs, &errs);
    assert!((slope - 4.0).abs() < 0.2, "fitted order {slope}, errors {errs:?}");
}

/// Two-body problem in the plane, μ = 1: state [r; v].
fn kepler(_t: f64, y: &SVector<f64, 4>) -> SVector<f64, 4> {
    let r3 = (y[0] * y[0] + y[1] * y[1]).powf(1.5);
    SVector::<f64, 4>::new(y[2], y[3], -y[0] / r3, -y[1] / r3)
}

fn energy(y: &SVector<f64, 4>) -> f64 {
    0.5 * (y[2] * y[2] + y[3] * y[3]) - 1.0 / (y[0] * y[0] + y[1] * y[1]).sqrt()
}

#[test]
fn dp54_kepler_e05_hundred_orbits() {
    let (a, e): (f64, f64) = (1.0, 0.5);
    let rp = a * (1.0 - e);
    let vp = ((1.0 + e) / (a * (1.0 - e))).sqrt();
    let y0 = SVector::<f64, 4>::new(rp, 0.0, 0.0, vp);
    let period = 2.0 * PI * a.powf(1.5);
    let e0 = energy(&y0);
    let settings = Dp54Settings { rtol: 1e-12, atol: 1e-14, ..Default::default() };
    let mut ode = Dp54::new(0.0, y0, settings).unwrap();
    for k in 1..=100 {
        let out = ode.integrate_to(&kepler, k as f64 * period, &mut []).unwrap();
        assert_eq!(out, Outcome::Reached);
        let y = ode.y();
        let rel_e = ((energy(y) - e0) / e0).abs();
        assert!(rel_e < 1e-9, "orbit {k}: relative energy error {rel_e:e}");
        let dpos = ((y[0] - rp).powi(2) + y[1].powi(2)).sqrt() / rp;
        assert!(dpos < 1e-6, "orbit {k}: periapsis position error {dpos:e}");
    }
    let s = ode.stats();
    assert_eq!(
        s.evaluations,
        6 * (s.accepted + s.rejected) + 1 + 1,
        "FSAL: 6 evaluations per step (+ start, + initial-step probe)"
    );
}

#[test]
fn dense_output_stays_within_step_tolerance() {
    // Harmonic oscillator: exact solution known everywhere.
    let f = |_t: f64, y: &Vector2<f64>| Vector2::new(y[1], -y[0]);
    let (rtol, atol) = (1e-8, 1e-10);
    let mut ode =
        Dp54::new(0.0, Vector2::new(1.0, 0.0), Dp54Settings { rtol, atol, ..Default::default() }).unwrap();
    let mut worst: f64 = 0.0;
    let mut steps = 0;
    while ode.t() < 20.0 {
        // Global error so far, at the step's start, is subtracted out: compare the dense output
        // with the exact flow from the step's own initial point.
        let (t0, y0) = (ode.t(), *ode.y());
        ode.step(&f, 20.0).unwrap();
        let (_, t1) = ode.last_step().unwrap();
        steps += 1;
        for i in 1..10 {
            let t = t0 + (t1 - t0) * i as f64 / 10.0;
            let dt = t - t0;
            let exact =
                Vector2::new(y0[0] * dt.cos() + y0[1] * dt.sin(), -y0[0] * dt.sin() + y0[1] * dt.cos());
            let yd = ode.dense(t).unwrap();
            let err = (yd - exact).abs().max() / (atol + rtol * exact.abs().max());
            worst = worst.max(err);
        }
    }
    assert!(steps > 10);
    // The scaled local error of the accepted step is ≤ 1; the 4th-order interpolant is of the
    // same size (Hairer II.6): demand it stays within the tolerance.
    assert!(worst <= 1.0, "dense output error {worst} tolerances");
}

#[test]
fn event_located_to_1e10_in_time() {
    // Ballistic fall from 10 m with upward 3 m/s; ground contact at the positive root.
    let g = 9.81;
    let f = |_t: f64, y: &Vector2<f64>| Vector2::new(y[1], -g);
    let (z0, v0) = (10.0, 3.0);
    let t_hit = (v0 + (v0 * v0 + 2.0 * g * z0).sqrt()) / g;
    let mut ode = Dp54::new(0.0, Vector2::new(z0, v0), Dp54Settings::default()).unwrap();
    let mut events = [Event::new(|_t, y: &Vector2<f64>| y[0]).direction(Direction::Falling)];
    let out = ode.integrate_to(&f, 10.0, &mut events).unwrap();
    match out {
        Outcome::Event { index, t } => {
            assert_eq!(index, 0);
            assert!((t - t_hit).abs() < 1e-10, "event at {t}, exact {t_hit}");
            assert!(ode.y()[0].abs() < 1e-9);
        }
        Outcome::Reached => panic!("event missed"),
    }
    // The apex (velocity zero, falling) is an earlier event when asked for.
    let mut ode = Dp54::new(0.0, Vector2::new(z0, v0), Dp54Settings::default()).unwrap();
    let mut events = [
        Event::new(|_t, y: &Vector2<f64>| y[0]),
        Event::new(|_t, y: &Vector2<f64>| y[1]).direction(Direction::Falling),
    ];
    let out = ode.integrate_to(&f, 10.0, &mut events).unwrap();
    assert!(matches!(out, Outcome::Event { index: 1, t } if (t - v0 / g).abs() < 1e-10), "{out:?}");
}

#[test]
fn nonfinite_derivative_and_bad_settings_are_errors() {
    let f = |t: f64, y: &Vector2<f64>| if t > 1.0 { Vector2::new(f64::NAN, 0.0) } else { -y };
    let mut ode = Dp54::new(0.0, Vector2::new(1.0, 0.0), Dp54Settings::default()).unwrap();
    let e = ode.integrate_to(&f, 2.0, &mut []).unwrap_err();
    assert!(matches!(e, gnc::integrate::IntegrateError::NonFinite { .. }));
    let bad = Dp54Settings { rtol: -1.0, ..Default::default() };
    assert!(Dp54::new(0.0, Vector2::new(1.0, 0.0), bad).is_err());
}

#[test]
fn dynamic_vectors_integrate_like_static_ones() {
    let fs = |_t: f64, y: &Vector2<f64>| Vector2::new(y[1], -y[0]);
    let fd = |_t: f64, y: &nalgebra::DVector<f64>| nalgebra::DVector::from_vec(vec![y[1], -y[0]]);
    let s = Dp54Settings::default();
    let (ys, ss) = gnc::integrate::dp54(&fs, 0.0, Vector2::new(1.0, 0.5), 7.0, s.clone()).unwrap();
    let (yd, sd) =
        gnc::integrate::dp54(&fd, 0.0, nalgebra::DVector::from_vec(vec![1.0, 0.5]), 7.0, s).unwrap();
    assert_eq!(ss, sd);
    assert_eq!(ys[0], yd[0]);
    assert_eq!(ys[1], yd[1]);
}
