//! The LGL transcription's one-pass `eval_linearize` (values from the forward-mode derivative
//! pass) equals `eval` followed by `linearize` at the same point: both forms, a free final
//! time, state bounds, path constraints and a Mayer term.

use gnc::dynamics::Dynamics;
use gnc::ocp::{CondensedNlp, Form, LglSettings, LglTranscription, Ocp, OcpCost, PathConstraints};
use gnc::scalar::Scalar;
use nalgebra::{DMatrix, SVector, Vector1, Vector2, Vector3};

/// A damped pendulum with a coupled third state: nonlinear in x and u.
#[derive(Clone, Copy)]
struct Pendulum;
impl Dynamics<3, 1> for Pendulum {
    fn f<S: Scalar>(&self, _t: S, x: &SVector<S, 3>, u: &SVector<S, 1>) -> SVector<S, 3> {
        let (th, om, s) = (x[0], x[1], x[2]);
        SVector::<S, 3>::new(om, -th.sin() - om * 0.1 + u[0] * th.cos(), om * th.cos() + s * u[0] * u[0])
    }
}

/// ∫ (u² + θ⁴) dt + cosh(s(tf)).
#[derive(Clone, Copy)]
struct Cost;
impl OcpCost<3, 1> for Cost {
    fn lagrange<S: Scalar>(&self, _t: S, x: &SVector<S, 3>, u: &SVector<S, 1>) -> S {
        u[0] * u[0] + x[0].powi(4)
    }
    fn mayer<S: Scalar>(&self, _tf: S, xf: &SVector<S, 3>) -> S {
        xf[2].cosh()
    }
}

/// g = (θ ω, u + s²).
#[derive(Clone, Copy)]
struct Path;
impl PathConstraints<3, 1, 2> for Path {
    fn g<S: Scalar>(&self, _t: S, x: &SVector<S, 3>, u: &SVector<S, 1>, _p: &SVector<S, 0>) -> SVector<S, 2> {
        SVector::<S, 2>::new(x[0] * x[1], u[0] + x[2] * x[2])
    }
}

fn compare(form: Form, free_time: bool) {
    let what = format!("{form:?}, free final time {free_time}");
    let mut b = Ocp::builder(Pendulum, Cost)
        .horizon(0.0, 2.0)
        .initial_state(Vector3::new(0.3, 0.0, 0.1))
        .terminal_bounds(Vector3::new(-0.1, -0.1, f64::NEG_INFINITY), Vector3::new(0.1, 0.1, f64::INFINITY))
        .state_bounds(Vector3::from_element(-5.0), Vector3::from_element(5.0));
    if free_time {
        b = b.free_final_time(1.0, 3.0);
    }
    let ocp = b.path(Path, Vector2::new(-1.0, -2.0), Vector2::new(1.0, 2.0)).build().unwrap();
    let n = 11;
    let mut tr = LglTranscription::new(ocp, &LglSettings { nodes: n, form }).unwrap();
    let x: Vec<_> = (0..=n)
        .map(|k| Vector3::new(0.3 - 0.02 * k as f64, 0.2 * (k as f64).cos(), 0.1 + 0.01 * k as f64))
        .collect();
    let u: Vec<_> = (0..=n).map(|k| Vector1::new((k as f64).sin())).collect();
    let (ny, nw, ng) = (tr.ny(), tr.nw(), tr.ng());
    let (mut y, mut w) = (vec![0.0; ny], vec![0.0; nw]);
    tr.pack(&x, &u, &mut y, &mut w);
    let (mut c1, mut g1) = (vec![0.0; ny], vec![0.0; ng]);
    let (mut c2, mut g2) = (vec![0.0; ny], vec![0.0; ng]);
    let mut grad1 = vec![0.0; ny + nw];
    let mut grad2 = vec![0.0; ny + nw];
    let (mut jw1, mut jw2) = (DMatrix::zeros(ny, nw), DMatrix::zeros(ny, nw));
    let (mut gj1, mut gj2) = (DMatrix::zeros(ng, ny + nw), DMatrix::zeros(ng, ny + nw));
    let f1 = tr.eval(&y, &w, &mut c1, &mut g1).unwrap();
    assert!(tr.linearize(&y, &w, &mut grad1, &mut jw1, &mut gj1).unwrap(), "{what}");
    // Spoil the cached node values first: the one-pass call must recompute them all.
    let junk: Vec<f64> = y.iter().map(|v| v + 0.3).collect();
    tr.eval(&junk, &w, &mut vec![0.0; ny], &mut vec![0.0; ng]).unwrap();
    let f2 = tr.eval_linearize(&y, &w, &mut c2, &mut g2, &mut grad2, &mut jw2, &mut gj2).unwrap();
    // The derivative pass's real parts are the same floating-point operations as the plain
    // evaluation: equal to rounding (a few ulps where the AD types order an operation
    // differently).
    let close = |a: f64, b: f64| (a - b).abs() <= 4.0 * f64::EPSILON * a.abs().max(b.abs()).max(1.0);
    assert!(close(f1, f2.expect("linearised")), "{what}: cost {f1} vs {f2:?}");
    for (i, (a, b)) in c1.iter().zip(&c2).enumerate() {
        assert!(close(*a, *b), "{what}: c[{i}] {a} vs {b}");
    }
    for (i, (a, b)) in g1.iter().zip(&g2).enumerate() {
        assert!(close(*a, *b), "{what}: g[{i}] {a} vs {b}");
    }
    assert_eq!(grad1, grad2, "{what}");
    assert_eq!(jw1, jw2, "{what}");
    assert_eq!(gj1, gj2, "{what}");
}

#[test]
fn one_pass_values_equal_the_separate_evaluation() {
    for form in [Form::Integral, Form::Differential] {
        for free_time in [false, true] {
            compare(form, free_time);
        }
    }
}
