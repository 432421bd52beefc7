//! Static parameters (decision variables constant over the horizon): problems with known
//! optimal parameters, and exact derivatives with respect to the parameters and a free final
//! time checked against central finite differences of the transcription.

use gnc::dynamics::Dynamics;
use gnc::ocp::{
    CondensedNlp, Form, LglSettings, LglSolver, LglTranscription, NoPath, Ocp, OcpCost, OcpError,
    ParametricDynamics, PathConstraints, SqpSettings, Status,
};
use gnc::scalar::{Scalar, cst};
use nalgebra::{DMatrix, SVector, Vector1, Vector2};

fn lgl(nodes: usize, form: Form) -> LglSettings {
    LglSettings { nodes, form }
}

/// ẋ = p x, no control.
struct Growth;
impl ParametricDynamics<1, 0, 1> for Growth {
    fn f_p<S: Scalar>(
        &self,
        _t: S,
        x: &SVector<S, 1>,
        _u: &SVector<S, 0>,
        p: &SVector<S, 1>,
    ) -> SVector<S, 1> {
        SVector::<S, 1>::new(p[0] * x[0])
    }
}

/// ∫ (x − e^{−2t})² dt.
struct Fit;
impl OcpCost<1, 0, 1> for Fit {
    fn lagrange<S: Scalar>(&self, t: S, x: &SVector<S, 1>, _u: &SVector<S, 0>) -> S {
        let e = x[0] - (t * cst::<S>(-2.0)).exp();
        e * e
    }
}

#[test]
fn growth_rate_fit_recovers_the_rate() {
    // x(0) = 1, ẋ = p x: x = e^{pt}, and the cost ∫₀¹(e^{pt} − e^{−2t})² is zero exactly at
    // p* = −2. The transcription differs from the ODE only by the polynomial approximation of
    // e^{pt} on [0, 1] (degree N: relative error below 1e-12 at N = 8), so the discrete
    // optimum is p* to about that; what limits p is the SQP's stopping test (the reduced
    // gradient ∝ p − p* below tol_dual, after a superlinear last step): measured |p + 2| of
    // 1e-11 to 3e-11, asserted below 1e-9.
    //
    // From the guess p = 0 (x ≡ 1, feasible) an ℓ1 merit penalty floor of 10 (the SQP's
    // default before) made it 52 (N = 8) and 87 (N = 16) iterations: full steps were rejected,
    // the penalty being large against the cost (0.38), and the growing proximal term then
    // dominated the small reduced curvature (≈ 0.06). With the default floor 0.1: ≤ 10.
    //
    // Integral form only: without a control, the differential form imposes N + 1 collocation
    // conditions D X = h F (rows 0..N) on the N free node values x_1..x_N of a degree-N
    // polynomial, so they pin p as well (p = 0, x ≡ 1, is an exact solution; p = −2 is not
    // feasible because e^{−2t} is not a polynomial): that transcription has no freedom left
    // for the cost, and its SQP reports `Infeasible` from p = −1. (With a control, as in the
    // test below, the extra row is absorbed by u_0.)
    for form in [Form::Integral] {
        for (n, guess) in [(8, -1.0), (16, -1.0), (16, -3.0), (16, 0.0)] {
            let ocp = Ocp::builder(Growth, Fit)
                .horizon(0.0, 1.0)
                .initial_state(Vector1::new(1.0))
                .parameters(Vector1::new(-10.0), Vector1::new(10.0), Vector1::new(guess))
                .build()
                .unwrap();
            let mut s = LglSolver::new(ocp, lgl(n, form), SqpSettings::default()).unwrap();
            let sol = s.solve_cold().unwrap();
            let tag = format!("{form:?} N = {n}, guess {guess}");
            assert_eq!(sol.status, Status::Converged, "{tag}");
            let err = (sol.p[0] + 2.0).abs();
            println!(
                "{tag}: p = {:.15}, |p + 2| = {err:.2e}, J = {:.2e}, {} it",
                sol.p[0], sol.cost, sol.iterations
            );
            assert!(err < 1e-9, "{tag}: p = {}", sol.p[0]);
            assert!(sol.cost < 1e-14, "{tag}: J = {}", sol.cost);
            assert!(sol.iterations <= 10, "{tag}: {} iterations", sol.iterations);
            // The warm start carries p over: already optimal.
            let again = s.solve_warm(&sol).unwrap();
            assert_eq!(again.status, Status::Converged);
            assert!(again.iterations <= 2 && (again.p[0] - sol.p[0]).abs() < 1e-10, "{tag}: {again:?}");
        }
    }
}

/// ẋ = u + p (a constant drift chosen with the control).
struct Drift;
impl ParametricDynamics<1, 1, 1> for Drift {
    fn f_p<S: Scalar>(
        &self,
        _t: S,
        _x: &SVector<S, 1>,
        u: &SVector<S, 1>,
        p: &SVector<S, 1>,
    ) -> SVector<S, 1> {
        SVector::<S, 1>::new(u[0] + p[0])
    }
}

/// ½∫u² dt + ½c p² (the parameter's price is a Mayer term).
struct DriftCost(f64);
impl OcpCost<1, 1, 1> for DriftCost {
    fn lagrange<S: Scalar>(&self, _t: S, _x: &SVector<S, 1>, u: &SVector<S, 1>) -> S {
        u[0] * u[0] * cst::<S>(0.5)
    }
    fn mayer_p<S: Scalar>(&self, _tf: S, _xf: &SVector<S, 1>, p: &SVector<S, 1>) -> S {
        p[0] * p[0] * cst::<S>(0.5 * self.0)
    }
}

fn drift(t_final: f64, c: f64, p_hi: f64) -> Ocp<Drift, DriftCost, NoPath, 1, 1, 0, 1> {
    Ocp::builder(Drift, DriftCost(c))
        .horizon(0.0, t_final)
        .initial_state(Vector1::new(0.0))
        .terminal_state(Vector1::new(1.0))
        .parameters(Vector1::new(-5.0), Vector1::new(p_hi), Vector1::new(0.0))
        .build()
        .unwrap()
}

#[test]
fn drift_parameter_with_a_control() {
    // x(0) = 0 → x(T) = 1: for a given p the best control is the constant u = (1 − pT)/T, so
    // J(p) = (1 − pT)²/(2T) + c p²/2, minimised at p* = 1/(T + c), J* = c/(2T(T + c)).
    // Constant control, linear state: the transcription is exact, p to solver precision.
    let (t_final, c) = (2.0, 0.5);
    let p_star = 1.0 / (t_final + c);
    let j_star = c / (2.0 * t_final * (t_final + c));
    for form in [Form::Integral, Form::Differential] {
        let mut s = LglSolver::new(drift(t_final, c, 5.0), lgl(10, form), SqpSettings::default()).unwrap();
        let sol = s.solve_cold().unwrap();
        assert_eq!(sol.status, Status::Converged, "{form:?}");
        assert!((sol.p[0] - p_star).abs() < 1e-10, "{form:?}: p = {} vs {p_star}", sol.p[0]);
        assert!((sol.cost - j_star).abs() < 1e-12, "{form:?}: J = {} vs {j_star}", sol.cost);
        let u_star = (1.0 - p_star * t_final) / t_final;
        assert!(sol.u.iter().all(|u| (u[0] - u_star).abs() < 1e-9), "{form:?}");
        // Quadratic problem with linear constraints: Newton's method, a couple of iterations.
        assert!(sol.iterations <= 3, "{form:?}: {} iterations", sol.iterations);

        // An active upper bound p ≤ 0.3: J = (1 − 0.3T)²/(2T) + c·0.09/2, with a positive
        // multiplier on the parameter's bound (the last entry of ν).
        let mut s = LglSolver::new(drift(t_final, c, 0.3), lgl(10, form), SqpSettings::default()).unwrap();
        let sol = s.solve_cold().unwrap();
        assert_eq!(sol.status, Status::Converged, "{form:?}");
        let j_cap = (1.0 - 0.3 * t_final).powi(2) / (2.0 * t_final) + 0.5 * c * 0.09;
        assert!((sol.p[0] - 0.3).abs() < 1e-10 && (sol.cost - j_cap).abs() < 1e-12, "{form:?}: {sol:?}");
        // dJ/dp at the bound = −(1 − pT) + c p = −0.4 + 0.15 < 0: the bound holds p back.
        let nu_p = *sol.nu.last().unwrap();
        assert!((nu_p.abs() - 0.25).abs() < 1e-8, "{form:?}: ν_p = {nu_p}");
    }
}

/// ẍ = u + p: a double integrator with a constant acceleration p chosen with the control.
struct DriftDi;
impl ParametricDynamics<2, 1, 1> for DriftDi {
    fn f_p<S: Scalar>(
        &self,
        _t: S,
        x: &SVector<S, 2>,
        u: &SVector<S, 1>,
        p: &SVector<S, 1>,
    ) -> SVector<S, 2> {
        SVector::<S, 2>::new(x[1], u[0] + p[0])
    }
}
/// J = t_f + ½∫u² dt + ½c p².
struct TimeEnergyDrift(f64);
impl OcpCost<2, 1, 1> for TimeEnergyDrift {
    fn lagrange<S: Scalar>(&self, _t: S, _x: &SVector<S, 2>, u: &SVector<S, 1>) -> S {
        u[0] * u[0] * cst::<S>(0.5)
    }
    fn mayer_p<S: Scalar>(&self, tf: S, _xf: &SVector<S, 2>, p: &SVector<S, 1>) -> S {
        tf + p[0] * p[0] * cst::<S>(0.5 * self.0)
    }
}

#[test]
fn free_final_time_and_a_parameter_together() {
    // From rest to (x, v) = (1, 1). With w = u + p the total acceleration, ½∫u² =
    // ½∫w² − p∫w + ½T p² and ∫w = v(T) = 1, so p and w decouple: p* = 1/(T + c), and
    // min ½∫w² = 6(1 − T/2)²/T³ + 1/(2T) (rest-to-(1, 1) minimum energy, linear w). Hence
    // J(T) = T + 6(1 − T/2)²/T³ + 1/(2T) − 1/(2(T + c)), minimised by bisection on J'(T)
    // (one sign change on [0.5, 5]); cubic state, linear control: the transcription is exact.
    let c = 0.5;
    let dj = |t: f64| {
        let a = 1.0 - t / 2.0;
        1.0 - 6.0 * a / t.powi(3) - 18.0 * a * a / t.powi(4) - 0.5 / (t * t) + 0.5 / (t + c).powi(2)
    };
    let (mut lo, mut hi) = (0.5, 5.0);
    for _ in 0..200 {
        let m = 0.5 * (lo + hi);
        if dj(m) > 0.0 { hi = m } else { lo = m }
    }
    let tf_star: f64 = lo;
    let p_star = 1.0 / (tf_star + c);
    let j_star =
        tf_star + 6.0 * (1.0 - tf_star / 2.0).powi(2) / tf_star.powi(3) + 0.5 / tf_star - 0.5 / (tf_star + c);
    for form in [Form::Integral, Form::Differential] {
        let ocp = Ocp::builder(DriftDi, TimeEnergyDrift(c))
            .horizon(0.0, 3.0)
            .free_final_time(0.5, 10.0)
            .initial_state(Vector2::new(0.0, 0.0))
            .terminal_state(Vector2::new(1.0, 1.0))
            .parameters(Vector1::new(-5.0), Vector1::new(5.0), Vector1::new(0.0))
            .build()
            .unwrap();
        let sqp = SqpSettings { tol_dual: 1e-10, ..Default::default() };
        let mut s = LglSolver::new(ocp, lgl(10, form), sqp).unwrap();
        let sol = s.solve_cold().unwrap();
        assert_eq!(sol.status, Status::Converged, "{form:?}: {} iterations", sol.iterations);
        println!(
            "{form:?}: t_f = {:.12} (exact {tf_star:.12}), p = {:.12} (exact {p_star:.12}), {} it",
            sol.tf, sol.p[0], sol.iterations
        );
        assert!((sol.tf - tf_star).abs() < 1e-8 * tf_star, "{form:?}: t_f = {}", sol.tf);
        assert!((sol.p[0] - p_star).abs() < 1e-8, "{form:?}: p = {}", sol.p[0]);
        assert!((sol.cost - j_star).abs() < 1e-10 * j_star, "{form:?}: J = {} vs {j_star}", sol.cost);
        // Warm start: both carried over, already optimal.
        let again = s.solve_warm(&sol).unwrap();
        assert_eq!(again.status, Status::Converged);
        assert!(again.iterations <= 2, "{form:?}: warm {} iterations", again.iterations);
        assert!((again.tf - sol.tf).abs() < 1e-10 && (again.p[0] - sol.p[0]).abs() < 1e-10);
    }
}

#[test]
fn parameter_input_errors_name_the_field() {
    let field = |r: Result<_, OcpError>| match r {
        Err(OcpError::InvalidSettings { field, .. }) => field,
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("accepted"),
    };
    let b = || Ocp::builder(Drift, DriftCost(1.0)).initial_state(Vector1::new(0.0));
    let v = Vector1::new;
    assert_eq!(field(b().parameters(v(0.0), v(1.0), v(2.0)).build()), "p_guess", "guess above");
    assert_eq!(field(b().parameters(v(0.0), v(1.0), v(-1.0)).build()), "p_guess", "guess below");
    assert_eq!(field(b().parameters(v(0.0), v(1.0), v(f64::NAN)).build()), "p_guess");
    assert_eq!(field(b().parameters(v(f64::INFINITY), v(f64::INFINITY), v(0.0)).build()), "p");
    // Default bounds are infinite with the guess 0; a bounded parameter needs a guess inside.
    assert_eq!(field(b().parameters(v(2.0), v(3.0), v(0.0)).build()), "p_guess");
    assert_eq!(field(b().parameters(v(1.0), v(0.0), v(0.5)).build()), "p", "lo > hi");
    assert_eq!(field(b().parameters(v(f64::NAN), v(1.0), v(0.5)).build()), "p");
    assert!(b().build().is_ok());
}

// ---------------------------------------------------------------------------------------
// Exact derivatives with respect to t_f and p against central finite differences.

/// A model, cost and path constraint that depend nonlinearly on t, x, u and both parameters.
struct Wobble;
impl ParametricDynamics<2, 1, 2> for Wobble {
    fn f_p<S: Scalar>(&self, t: S, x: &SVector<S, 2>, u: &SVector<S, 1>, p: &SVector<S, 2>) -> SVector<S, 2> {
        SVector::<S, 2>::new(
            x[1] + p[0] * t.sin() * x[0],
            -p[1] * x[0] * x[0] * x[0] + u[0] * t.cos() + p[0] * p[1] * x[1],
        )
    }
}
struct WobbleCost;
impl OcpCost<2, 1, 2> for WobbleCost {
    fn lagrange_p<S: Scalar>(&self, t: S, x: &SVector<S, 2>, u: &SVector<S, 1>, p: &SVector<S, 2>) -> S {
        x[0] * x[0] * u[0] * u[0] + t * x[1] * x[1] + p[0] * u[0] + t.sin() * p[1] * p[1]
    }
    fn mayer_p<S: Scalar>(&self, tf: S, xf: &SVector<S, 2>, p: &SVector<S, 2>) -> S {
        tf * tf * xf[0] + p[1] * xf[1] * xf[1] + (p[0] * tf).sin()
    }
}
struct WobblePath;
impl PathConstraints<2, 1, 1, 2> for WobblePath {
    fn g<S: Scalar>(&self, t: S, x: &SVector<S, 2>, u: &SVector<S, 1>, p: &SVector<S, 2>) -> SVector<S, 1> {
        SVector::<S, 1>::new(x[0] * u[0] + t * p[1] + p[0] * p[0] * x[1] + (t * x[1]).sin())
    }
}

/// The same without parameters (NP = 0 through the `Dynamics` blanket implementation).
struct Plain;
impl Dynamics<2, 1> for Plain {
    fn f<S: Scalar>(&self, t: S, x: &SVector<S, 2>, u: &SVector<S, 1>) -> SVector<S, 2> {
        SVector::<S, 2>::new(x[1] + t.sin() * x[0], -x[0] * x[0] * x[0] + u[0] * t.cos())
    }
}
struct PlainCost;
impl OcpCost<2, 1> for PlainCost {
    fn lagrange<S: Scalar>(&self, t: S, x: &SVector<S, 2>, u: &SVector<S, 1>) -> S {
        x[0] * x[0] * u[0] * u[0] + t * x[1] * x[1]
    }
    fn mayer<S: Scalar>(&self, tf: S, xf: &SVector<S, 2>) -> S {
        tf * tf * xf[0] + tf.sin() * xf[1]
    }
}
struct PlainPath;
impl PathConstraints<2, 1, 1> for PlainPath {
    fn g<S: Scalar>(&self, t: S, x: &SVector<S, 2>, u: &SVector<S, 1>, _p: &SVector<S, 0>) -> SVector<S, 1> {
        SVector::<S, 1>::new(x[0] * u[0] + (t * x[1]).sin())
    }
}

/// Deterministic pseudo-random numbers in (−1, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// ∂ℒ/∂w_i for every i, from `linearize`: ∇f + J_wᵀλ + G_wᵀμ.
fn lagrangian_grad_w<N: CondensedNlp>(
    nlp: &mut N,
    y: &[f64],
    w: &[f64],
    lam: &[f64],
    mu: &[f64],
) -> Vec<f64> {
    let (ny, nw, ng) = (nlp.ny(), nlp.nw(), nlp.ng());
    let mut grad = vec![0.0; ny + nw];
    let mut jw = DMatrix::zeros(ny, nw);
    let mut gj = DMatrix::zeros(ng, ny + nw);
    nlp.linearize(y, w, &mut grad, &mut jw, &mut gj).unwrap();
    (0..nw)
        .map(|i| {
            grad[ny + i]
                + (0..ny).map(|r| lam[r] * jw[(r, i)]).sum::<f64>()
                + (0..ng).map(|r| mu[r] * gj[(r, ny + i)]).sum::<f64>()
        })
        .collect()
}

/// Largest entrywise difference relative to the largest magnitude of `exact`.
fn rel_err(ad: &[f64], fd: &[f64]) -> f64 {
    let scale = fd.iter().fold(1e-12f64, |m, v| m.max(v.abs()));
    ad.iter().zip(fd).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / scale
}

/// Check the gradient, J_w, ∂g/∂w and the Hessian rows of every w (x_0, u, t_f, p) against
/// central differences of `eval` (first derivatives) and of ∂ℒ/∂w (Hessian rows).
fn check_derivatives<N: CondensedNlp>(nlp: &mut N, y: &[f64], w: &[f64], lam: &[f64], mu: &[f64], tag: &str) {
    let (ny, nw, ng) = (nlp.ny(), nlp.nw(), nlp.ng());
    let nz = ny + nw;
    let mut grad = vec![0.0; nz];
    let mut jw = DMatrix::zeros(ny, nw);
    let mut gj = DMatrix::zeros(ng, nz);
    nlp.linearize(y, w, &mut grad, &mut jw, &mut gj).unwrap();
    let (mut c, mut g) = (vec![0.0; ny], vec![0.0; ng]);
    let mut worst = 0.0f64;
    // First derivatives with respect to each w_i.
    for i in 0..nw {
        let d = 1e-6 * w[i].abs().max(1.0);
        let (mut wp, mut wm) = (w.to_vec(), w.to_vec());
        wp[i] += d;
        wm[i] -= d;
        let fp = nlp.eval(y, &wp, &mut c, &mut g).unwrap();
        let (cp, gp) = (c.clone(), g.clone());
        let fm = nlp.eval(y, &wm, &mut c, &mut g).unwrap();
        let dc: Vec<f64> = (0..ny).map(|r| (cp[r] - c[r]) / (2.0 * d)).collect();
        let dg: Vec<f64> = (0..ng).map(|r| (gp[r] - g[r]) / (2.0 * d)).collect();
        let df = (fp - fm) / (2.0 * d);
        let e_f = (grad[ny + i] - df).abs() / df.abs().max(1.0);
        let e_c = rel_err(&(0..ny).map(|r| jw[(r, i)]).collect::<Vec<_>>(), &dc);
        let e_g = rel_err(&(0..ng).map(|r| gj[(r, ny + i)]).collect::<Vec<_>>(), &dg);
        assert!(
            e_f < 1e-6 && e_c < 1e-6 && e_g < 1e-6,
            "{tag}: w[{i}]: grad {e_f:e}, J_w {e_c:e}, G {e_g:e}"
        );
        worst = worst.max(e_f).max(e_c).max(e_g);
    }
    // The assembled Lagrangian Hessian from the element blocks.
    let idx = nlp.hess_blocks();
    let mut blocks: Vec<DMatrix<f64>> = idx.iter().map(|b| DMatrix::zeros(b.len(), b.len())).collect();
    nlp.hess_values(y, w, lam, mu, &mut blocks).unwrap();
    let mut hess = DMatrix::zeros(nz, nz);
    for (b, h) in idx.iter().zip(&blocks) {
        for (p, &ip) in b.iter().enumerate() {
            for (q, &iq) in b.iter().enumerate() {
                hess[(ip, iq)] += h[(p, q)];
            }
        }
    }
    // Row ny + i of H is ∂(∂ℒ/∂w_i)/∂z: central differences over every z.
    let mut rows_fd = DMatrix::zeros(nw, nz);
    for j in 0..nz {
        let (mut yp, mut ym, mut wp, mut wm) = (y.to_vec(), y.to_vec(), w.to_vec(), w.to_vec());
        let d = 1e-5 * if j < ny { y[j] } else { w[j - ny] }.abs().max(1.0);
        if j < ny {
            yp[j] += d;
            ym[j] -= d;
        } else {
            wp[j - ny] += d;
            wm[j - ny] -= d;
        }
        let gp = lagrangian_grad_w(nlp, &yp, &wp, lam, mu);
        let gm = lagrangian_grad_w(nlp, &ym, &wm, lam, mu);
        for i in 0..nw {
            rows_fd[(i, j)] = (gp[i] - gm[i]) / (2.0 * d);
        }
    }
    for i in 0..nw {
        let ad: Vec<f64> = (0..nz).map(|j| hess[(ny + i, j)]).collect();
        let fd: Vec<f64> = (0..nz).map(|j| rows_fd[(i, j)]).collect();
        let e = rel_err(&ad, &fd);
        assert!(e < 1e-6, "{tag}: Hessian row of w[{i}]: rel err {e:e}\nAD {ad:?}\nFD {fd:?}");
        worst = worst.max(e);
    }
    println!("{tag}: largest relative error {worst:.1e}");
}

/// A random point, multipliers and the derivative check for one transcription.
fn random_check<N: CondensedNlp>(nlp: &mut N, tf: Option<(usize, f64)>, seed: u64, tag: &str) {
    let mut r = Lcg(seed);
    let (ny, nw, ng) = (nlp.ny(), nlp.nw(), nlp.ng());
    let y: Vec<f64> = (0..ny).map(|_| r.next()).collect();
    let mut w: Vec<f64> = (0..nw).map(|_| r.next()).collect();
    if let Some((i, v)) = tf {
        w[i] = v;
    }
    let lam: Vec<f64> = (0..ny).map(|_| r.next()).collect();
    let mu: Vec<f64> = (0..ng).map(|_| r.next()).collect();
    check_derivatives(nlp, &y, &w, &lam, &mu, tag);
}

#[test]
fn derivatives_wrt_final_time_and_parameters_match_finite_differences() {
    let big = Vector2::repeat(10.0);
    for form in [Form::Integral, Form::Differential] {
        for free in [true, false] {
            // Finite bounds everywhere so every kind of constraint row exists.
            let b = Ocp::builder(Wobble, WobbleCost)
                .horizon(0.3, 1.7)
                .initial_bounds(-big, big)
                .terminal_bounds(-big, big)
                .state_bounds(-big * 2.0, big * 2.0)
                .parameters(-big, big, Vector2::new(0.4, -0.7))
                .path(WobblePath, Vector1::new(-5.0), Vector1::new(5.0));
            let ocp = if free { b.free_final_time(0.5, 4.0) } else { b }.build().unwrap();
            let mut tr = LglTranscription::new(ocp, &lgl(6, form)).unwrap();
            assert_eq!(tr.final_time_index().is_some(), free);
            let tf = tr.final_time_index().map(|i| (i, 2.1));
            random_check(&mut tr, tf, 7, &format!("Wobble {form:?} free tf {free}"));
        }
        // NP = 0, free final time.
        let big2 = Vector2::repeat(10.0);
        let ocp = Ocp::builder(Plain, PlainCost)
            .horizon(0.3, 1.7)
            .free_final_time(0.5, 4.0)
            .initial_bounds(-big2, big2)
            .terminal_bounds(-big2, big2)
            .path(PlainPath, Vector1::new(-5.0), Vector1::new(5.0))
            .build()
            .unwrap();
        let mut tr = LglTranscription::new(ocp, &lgl(7, form)).unwrap();
        let tf = tr.final_time_index().map(|i| (i, 1.3));
        assert_eq!(tr.parameter_index(), tr.nw());
        random_check(&mut tr, tf, 11, &format!("Plain {form:?} free tf"));
    }
}
