//! The dense Goldfarb–Idnani QP solver against clarabel (slack formulation of the elastic
//! rows): random strictly convex QPs with bounds, equalities and general inequalities,
//! random elastic rows with penalties small enough to be binding, an infeasible-elastic case,
//! hard infeasibility, and degenerate active sets; then the SQP with either backend.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use gnc::dynamics::Dynamics;
use gnc::ocp::{
    DenseQp, DenseQpSettings, LglSettings, LglSolver, Ocp, OcpCost, QpBackend, QpStatus, RowKind,
    SqpSettings, Status,
};
use gnc::rng::{normal, stream};
use gnc::scalar::Scalar;
use nalgebra::{DMatrix, DVector, SVector, Vector1, Vector2};
use rand::Rng;

/// The QP by clarabel: variables (x, s) with one slack per elastic row, a x − s ≤ b, s ≥ 0,
/// cost ρ s. Returns x and the objective.
fn clarabel_qp(h: &DMatrix<f64>, g: &[f64], a: &DMatrix<f64>, b: &[f64], kinds: &[RowKind]) -> Vec<f64> {
    let n = g.len();
    let elastic: Vec<usize> = (0..b.len()).filter(|&i| matches!(kinds[i], RowKind::Elastic(_))).collect();
    let nv = n + elastic.len();
    let mut p = DMatrix::zeros(nv, nv);
    p.view_mut((0, 0), (n, n)).copy_from(h);
    let mut q = vec![0.0; nv];
    q[..n].copy_from_slice(g);
    for (e, &i) in elastic.iter().enumerate() {
        if let RowKind::Elastic(rho) = kinds[i] {
            q[n + e] = rho;
        }
    }
    // Zero cone rows first, then the nonnegative cone.
    let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
    let mut n_eq = 0;
    for i in 0..b.len() {
        if kinds[i] == RowKind::Eq {
            let mut r = vec![0.0; nv];
            for k in 0..n {
                r[k] = a[(i, k)];
            }
            rows.push((r, b[i]));
            n_eq += 1;
        }
    }
    for i in 0..b.len() {
        let mut r = vec![0.0; nv];
        match kinds[i] {
            RowKind::Eq => continue,
            RowKind::Le => {}
            RowKind::Elastic(_) => {
                let e = elastic.iter().position(|&v| v == i).unwrap();
                r[n + e] = -1.0;
            }
        }
        for k in 0..n {
            r[k] = a[(i, k)];
        }
        rows.push((r, b[i]));
    }
    for e in 0..elastic.len() {
        let mut r = vec![0.0; nv];
        r[n + e] = -1.0;
        rows.push((r, 0.0));
    }
    let am = DMatrix::from_fn(rows.len(), nv, |i, j| rows[i].0[j]);
    let bv: Vec<f64> = rows.iter().map(|r| r.1).collect();
    let pu = DMatrix::from_fn(nv, nv, |i, j| if i <= j { p[(i, j)] } else { 0.0 });
    let to_csc = |m: &DMatrix<f64>| {
        let mut colptr = vec![0usize];
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        for j in 0..m.ncols() {
            for i in 0..m.nrows() {
                if m[(i, j)] != 0.0 {
                    rowval.push(i);
                    nzval.push(m[(i, j)]);
                }
            }
            colptr.push(rowval.len());
        }
        CscMatrix::new(m.nrows(), m.ncols(), colptr, rowval, nzval)
    };
    let cones = [SupportedConeT::ZeroConeT(n_eq), SupportedConeT::NonnegativeConeT(rows.len() - n_eq)];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-13)
        .tol_gap_rel(1e-13)
        .tol_feas(1e-13)
        .tol_ktratio(1e-10)
        .max_iter(200)
        .build()
        .unwrap();
    let mut s = DefaultSolver::new(&to_csc(&pu), &q, &to_csc(&am), &bv, &cones, settings).unwrap();
    s.solve();
    assert!(
        matches!(s.solution.status, SolverStatus::Solved | SolverStatus::AlmostSolved),
        "clarabel: {:?}",
        s.solution.status
    );
    s.solution.x[..n].to_vec()
}

/// KKT conditions of the dense solution: stationarity, primal feasibility of the hard rows,
/// multiplier signs and bounds, complementarity.
fn check_kkt(qp: &DenseQp, h: &DMatrix<f64>, g: &[f64], a: &DMatrix<f64>, b: &[f64], kinds: &[RowKind]) {
    let x = DVector::from_column_slice(qp.x());
    let mu = DVector::from_column_slice(qp.multipliers());
    let scale = 1.0 + h.amax() * x.amax() + g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let stat = h * &x + DVector::from_column_slice(g) + a.transpose() * &mu;
    assert!(stat.amax() < 1e-9 * scale * (1.0 + mu.amax()), "stationarity {}", stat.amax());
    let ax = a * &x;
    for i in 0..b.len() {
        let r = ax[i] - b[i];
        let tol = 1e-9 * (1.0 + b[i].abs() + x.amax());
        match kinds[i] {
            RowKind::Eq => assert!(r.abs() < tol, "equality {i}: {r}"),
            RowKind::Le => {
                assert!(r < tol, "row {i}: {r}");
                assert!(mu[i] >= -1e-12, "multiplier {i}: {}", mu[i]);
                assert!((mu[i] * r).abs() < tol * (1.0 + mu[i].abs()), "complementarity {i}");
            }
            RowKind::Elastic(rho) => {
                assert!(mu[i] >= -1e-12 && mu[i] <= rho * (1.0 + 1e-12), "multiplier {i}: {}", mu[i]);
                if r < -tol {
                    assert!(mu[i].abs() < 1e-9 * rho, "inactive elastic {i}: {}", mu[i]);
                }
                if r > tol {
                    assert!((mu[i] - rho).abs() < 1e-9 * rho, "violated elastic {i}: {}", mu[i]);
                }
            }
        }
    }
}

fn assert_close(x: &[f64], y: &[f64], tol: f64, what: &str) {
    let scale = 1.0f64.max(y.iter().fold(0.0f64, |m, v| m.max(v.abs())));
    for (i, (p, q)) in x.iter().zip(y).enumerate() {
        assert!((p - q).abs() <= tol * scale, "{what}: x[{i}] = {p} vs clarabel {q}");
    }
}

fn random_spd(rng: &mut gnc::rng::Rng, n: usize) -> DMatrix<f64> {
    let m = DMatrix::from_fn(n, n, |_, _| normal(rng));
    m.transpose() * &m + DMatrix::identity(n, n) * 0.1
}

#[test]
fn random_bounded_qps_with_equalities_match_clarabel() {
    let mut rng = stream(11, "qp_dense.random");
    let mut qp = DenseQp::new(1, DenseQpSettings::default()).unwrap();
    for case in 0..60 {
        let n = rng.random_range(3..=25);
        let n_eq = rng.random_range(0..=n / 3);
        let n_in = rng.random_range(0..=n);
        let h = random_spd(&mut rng, n);
        let g: Vec<f64> = (0..n).map(|_| 10.0 * normal(&mut rng)).collect();
        // A feasible point inside the box [-1, 1]ⁿ fixes the equalities' right-hand sides.
        let xf: Vec<f64> = (0..n).map(|_| rng.random_range(-0.8..0.8)).collect();
        let m = 2 * n + n_eq + n_in;
        let mut a = DMatrix::zeros(m, n);
        let mut b = vec![0.0; m];
        let mut kinds = vec![RowKind::Le; m];
        for i in 0..n {
            a[(2 * i, i)] = 1.0;
            b[2 * i] = 1.0;
            a[(2 * i + 1, i)] = -1.0;
            b[2 * i + 1] = 1.0;
        }
        for r in 2 * n..m {
            let mut v = 0.0;
            for k in 0..n {
                a[(r, k)] = normal(&mut rng);
                v += a[(r, k)] * xf[k];
            }
            if r < 2 * n + n_eq {
                kinds[r] = RowKind::Eq;
                b[r] = v;
            } else {
                b[r] = v + rng.random_range(0.0..0.5);
            }
        }
        let st = qp.solve(&h, &g, &a, &b, &kinds).unwrap();
        assert_eq!(st, QpStatus::Solved, "case {case}");
        check_kkt(&qp, &h, &g, &a, &b, &kinds);
        let xc = clarabel_qp(&h, &g, &a, &b, &kinds);
        assert_close(qp.x(), &xc, 1e-8, &format!("case {case} (n = {n})"));
    }
}

#[test]
fn random_elastic_rows_match_the_slack_formulation() {
    let mut rng = stream(12, "qp_dense.elastic");
    let mut qp = DenseQp::new(4, DenseQpSettings::default()).unwrap();
    let mut binding = 0;
    for case in 0..60 {
        let n = rng.random_range(2..=20);
        let m = rng.random_range(1..=2 * n);
        let h = random_spd(&mut rng, n);
        let g: Vec<f64> = (0..n).map(|_| 5.0 * normal(&mut rng)).collect();
        let mut a = DMatrix::from_fn(m + 2 * n, n, |_, _| normal(&mut rng));
        let mut b: Vec<f64> = (0..m + 2 * n).map(|_| normal(&mut rng)).collect();
        let mut kinds: Vec<RowKind> =
            (0..m).map(|_| RowKind::Elastic(rng.random_range(0.1..5.0))).collect::<Vec<_>>();
        // Random elastic equalities (row pairs) in the first rows, hard bounds |x_i| ≤ 2.
        let n_eq = rng.random_range(0..=m / 2);
        for e in 0..n_eq {
            if 2 * e + 1 < m {
                for k in 0..n {
                    a[(2 * e + 1, k)] = -a[(2 * e, k)];
                }
                b[2 * e + 1] = -b[2 * e];
                kinds[2 * e + 1] = kinds[2 * e];
            }
        }
        for i in 0..n {
            for k in 0..n {
                a[(m + 2 * i, k)] = if k == i { 1.0 } else { 0.0 };
                a[(m + 2 * i + 1, k)] = if k == i { -1.0 } else { 0.0 };
            }
            b[m + 2 * i] = 2.0;
            b[m + 2 * i + 1] = 2.0;
            kinds.push(RowKind::Le);
            kinds.push(RowKind::Le);
        }
        let st = qp.solve(&h, &g, &a, &b, &kinds).unwrap();
        assert_eq!(st, QpStatus::Solved, "case {case}");
        check_kkt(&qp, &h, &g, &a, &b, &kinds);
        let xc = clarabel_qp(&h, &g, &a, &b, &kinds);
        assert_close(qp.x(), &xc, 1e-8, &format!("elastic case {case} (n = {n}, m = {m})"));
        let mu = qp.multipliers();
        binding += (0..m)
            .filter(|&i| matches!(kinds[i], RowKind::Elastic(rho) if (mu[i] - rho).abs() < 1e-9 * rho))
            .count();
    }
    // The penalties are small enough that some rows stay violated at the optimum.
    assert!(binding > 10, "only {binding} binding elastic rows");
}

#[test]
fn infeasible_elastic_rows_trade_off_their_penalties() {
    // min ½‖x‖² s.t. x₀ ≥ 1 (penalty 3), x₀ ≤ −1 (penalty 1), x₀ + x₁ = 4 (elastic, penalty 10):
    // the first wins, the second is violated at its bound.
    let h = DMatrix::identity(2, 2);
    let g = [0.0, 0.0];
    let a = DMatrix::from_row_slice(4, 2, &[-1.0, 0.0, 1.0, 0.0, 1.0, 1.0, -1.0, -1.0]);
    let b = [-1.0, -1.0, 4.0, -4.0];
    let kinds =
        [RowKind::Elastic(3.0), RowKind::Elastic(1.0), RowKind::Elastic(10.0), RowKind::Elastic(10.0)];
    let mut qp = DenseQp::new(2, DenseQpSettings::default()).unwrap();
    assert_eq!(qp.solve(&h, &g, &a, &b, &kinds).unwrap(), QpStatus::Solved);
    check_kkt(&qp, &h, &g, &a, &b, &kinds);
    let xc = clarabel_qp(&h, &g, &a, &b, &kinds);
    assert_close(qp.x(), &xc, 1e-8, "infeasible elastic");
    // Stationarity by hand: the equality is met (x₀ + x₁ = 4, multiplier 10 > its need), x₀ = x₁
    // minus the bound pulls: x₀ − μ₀ + 1 + ν = 0, x₁ + ν = 0 with ν = μ₃ − μ₂, x₀ ≥ 1.
    let x = qp.x();
    assert!((x[0] + x[1] - 4.0).abs() < 1e-12);
    assert!((qp.multipliers()[1] - 1.0).abs() < 1e-12, "the violated row sits at its penalty");
    // A case where the elastic equality must give: hard x₀ ≤ 0, x₁ ≤ 0, elastic x₀ + x₁ = 4.
    let a = DMatrix::from_row_slice(4, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0, -1.0, -1.0]);
    let b = [0.0, 0.0, 4.0, -4.0];
    let kinds = [RowKind::Le, RowKind::Le, RowKind::Elastic(2.0), RowKind::Elastic(2.0)];
    assert_eq!(qp.solve(&h, &g, &a, &b, &kinds).unwrap(), QpStatus::Solved);
    check_kkt(&qp, &h, &g, &a, &b, &kinds);
    assert_close(qp.x(), &[0.0, 0.0], 1e-12, "elastic equality relaxed");
    assert!((qp.multipliers()[3] - 2.0).abs() < 1e-12);
    let xc = clarabel_qp(&h, &g, &a, &b, &kinds);
    assert_close(qp.x(), &xc, 1e-8, "elastic equality vs clarabel");
    // The same rows hard: infeasible.
    let kinds = [RowKind::Le, RowKind::Le, RowKind::Eq, RowKind::Le];
    assert_eq!(qp.solve(&h, &g, &a, &b, &kinds).unwrap(), QpStatus::Infeasible);
}

#[test]
fn degenerate_active_sets() {
    let mut qp = DenseQp::new(2, DenseQpSettings::default()).unwrap();
    // min ½‖x − (1, 1)‖²: x₀ ≤ 0, x₁ ≤ 0, x₀ + x₁ ≤ 0, x₀ ≤ 0 again, 2x₀ + x₁ ≤ 0: five
    // constraints active at the origin in ℝ² (multipliers not unique).
    let h = DMatrix::identity(2, 2);
    let g = [-1.0, -1.0];
    let a = DMatrix::from_row_slice(5, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 0.0, 2.0, 1.0]);
    let b = [0.0; 5];
    let kinds = [RowKind::Le; 5];
    assert_eq!(qp.solve(&h, &g, &a, &b, &kinds).unwrap(), QpStatus::Solved);
    check_kkt(&qp, &h, &g, &a, &b, &kinds);
    assert_close(qp.x(), &[0.0, 0.0], 1e-14, "degenerate vertex");
    // Dependent, consistent equalities (a row repeated and a row sum) plus a bound active at
    // the solution.
    let h = DMatrix::from_row_slice(3, 3, &[2.0, 0.5, 0.0, 0.5, 1.0, 0.2, 0.0, 0.2, 3.0]);
    let g = [1.0, -2.0, 0.5];
    let a = DMatrix::from_row_slice(4, 3, &[1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 2.0, 1.0, 0.0, 0.0, -1.0]);
    let b = [1.0, 0.5, 1.5, 0.0];
    let kinds = [RowKind::Eq, RowKind::Eq, RowKind::Eq, RowKind::Le];
    assert_eq!(qp.solve(&h, &g, &a, &b, &kinds).unwrap(), QpStatus::Solved);
    check_kkt(&qp, &h, &g, &a, &b, &kinds);
    let kinds_indep = [RowKind::Eq, RowKind::Eq, RowKind::Le, RowKind::Le];
    let b_indep = [1.0, 0.5, 1.5, 0.0];
    let xc = clarabel_qp(&h, &g, &a, &b_indep, &kinds_indep);
    assert_close(qp.x(), &xc, 1e-8, "dependent equalities");
    // A not positive definite Hessian is reported, not solved.
    let h = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 0.0]);
    let a = DMatrix::zeros(0, 2);
    assert_eq!(qp.solve(&h, &[1.0, 1.0], &a, &[], &[]).unwrap(), QpStatus::NotConvex);
}

/// ẍ = u.
struct Di;
impl Dynamics<2, 1> for Di {
    fn f<S: Scalar>(&self, _t: S, x: &SVector<S, 2>, u: &SVector<S, 1>) -> SVector<S, 2> {
        SVector::<S, 2>::new(x[1], u[0])
    }
}
/// ∫ u² dt.
struct Energy;
impl OcpCost<2, 1> for Energy {
    fn lagrange<S: Scalar>(&self, _t: S, _x: &SVector<S, 2>, u: &SVector<S, 1>) -> S {
        u[0] * u[0]
    }
}

#[test]
fn sqp_backends_agree_with_active_control_bounds() {
    // Rest-to-rest transfer with |u| ≤ 4.5 (the unconstrained optimum u = 6 − 12t exceeds it).
    let solve = |backend: QpBackend| {
        let ocp = Ocp::builder(Di, Energy)
            .horizon(0.0, 1.0)
            .initial_state(Vector2::new(0.0, 0.0))
            .terminal_state(Vector2::new(1.0, 0.0))
            .control_bounds(Vector1::new(-4.5), Vector1::new(4.5))
            .build()
            .unwrap();
        let sqp = SqpSettings { qp_backend: backend, ..Default::default() };
        let mut s = LglSolver::new(ocp, LglSettings { nodes: 20, ..Default::default() }, sqp).unwrap();
        s.solve_cold().unwrap()
    };
    let c = solve(QpBackend::Clarabel);
    let d = solve(QpBackend::DenseActiveSet);
    assert_eq!(c.status, Status::Converged);
    assert_eq!(d.status, Status::Converged);
    assert!((c.cost - d.cost).abs() < 1e-9 * c.cost.abs(), "{} vs {}", c.cost, d.cost);
    let umax = d.u.iter().fold(0.0f64, |m, u| m.max(u[0].abs()));
    assert!((umax - 4.5).abs() < 1e-9, "the bound is active: {umax}");
    for (uc, ud) in c.u.iter().zip(&d.u) {
        assert!((uc[0] - ud[0]).abs() < 1e-7, "{} vs {}", uc[0], ud[0]);
    }
}

#[test]
fn a_supplied_cholesky_factor_gives_the_same_solution() {
    // solve_factored with L of H (nalgebra's Cholesky, an independent factorisation) against
    // solve with H: the same active set, iterations and multipliers, x to rounding (the two
    // factors differ at rounding level, and the unconstrained minimiser comes from triangular
    // solves instead of J Jᵀ). Cases with no violated row (J never formed), equalities, and
    // elastic rows; a factor with a zero pivot is NotConvex.
    let mut rng = stream(13, "qp_dense.factored");
    let (mut qp, mut qf) = (
        DenseQp::new(1, DenseQpSettings::default()).unwrap(),
        DenseQp::new(1, DenseQpSettings::default()).unwrap(),
    );
    let mut unconstrained = 0;
    for case in 0..60 {
        let n = rng.random_range(2..=25);
        let h = random_spd(&mut rng, n);
        let g: Vec<f64> = (0..n).map(|_| 3.0 * normal(&mut rng)).collect();
        let m = rng.random_range(0..=2 * n);
        let a = DMatrix::from_fn(m, n, |_, _| normal(&mut rng));
        // Wide right-hand sides in every third case: nothing violated at −H⁻¹g.
        let wide = if case % 3 == 0 { 1e3 } else { 1.0 };
        let b: Vec<f64> = (0..m).map(|_| wide * (0.5 + normal(&mut rng).abs())).collect();
        let kinds: Vec<RowKind> = (0..m)
            .map(|i| match i % 4 {
                0 if case % 2 == 1 && i < n / 2 => RowKind::Eq,
                1 => RowKind::Elastic(rng.random_range(0.5..5.0)),
                _ => RowKind::Le,
            })
            .collect();
        let l = h.clone().cholesky().unwrap().unpack();
        let s1 = qp.solve(&h, &g, &a, &b, &kinds).unwrap();
        let s2 = qf.solve_factored(&l, &g, &a, &b, &kinds).unwrap();
        assert_eq!(s1, s2, "case {case}");
        if s1 != QpStatus::Solved {
            continue;
        }
        check_kkt(&qf, &h, &g, &a, &b, &kinds);
        assert_eq!(qp.iterations(), qf.iterations(), "case {case}");
        unconstrained += usize::from(qf.iterations() == 0 && !kinds.contains(&RowKind::Eq));
        assert_close(qf.x(), qp.x(), 1e-11, &format!("factored case {case} (n = {n}, m = {m})"));
        assert_close(qf.multipliers(), qp.multipliers(), 1e-10, &format!("factored multipliers {case}"));
    }
    assert!(unconstrained >= 5, "only {unconstrained} unconstrained cases");
    let mut l = DMatrix::identity(3, 3);
    l[(1, 1)] = 0.0;
    let a = DMatrix::zeros(0, 3);
    assert_eq!(qf.solve_factored(&l, &[1.0, 2.0, 3.0], &a, &[], &[]).unwrap(), QpStatus::NotConvex);
}
