//! An independent check of the LGL retrieval optimum: multiple shooting on a fine RK4 grid
//! with piecewise-linear control, solved by the same SQP through its [`CondensedNlp`]
//! interface, Richardson-extrapolated in the grid size.

use gnc::dynamics::{Dynamics, hessian, jacobian};
use gnc::ocp::sqp::SqpReport;
use gnc::ocp::{CondensedNlp, LglSettings, OcpError, SqpSettings, SqpSolver, Status};
use gnc::scalar::{Scalar, cst};
use gnc_tether::retrieval::{TransferProblem, solve};
use gnc_tether::rigid::ClassicTether;
use nalgebra::{DMatrix, DVector, SMatrix, SVector};

/// RK4 over one control interval of length `h` with `m` substeps, on the state augmented by
/// the running cost q' = (Λ'')², control linear from `ua` to `ub`. v = (x (4), ua, ub).
fn interval<S: Scalar>(v: &SVector<S, 6>, h: f64, m: usize) -> SVector<S, 5> {
    let rhs = |s: f64, z: &SVector<S, 5>| -> SVector<S, 5> {
        let x = SVector::<S, 4>::new(z[0], z[1], z[2], z[3]);
        let u = SVector::<S, 1>::new(v[4] * cst::<S>(1.0 - s) + v[5] * cst::<S>(s));
        let d = ClassicTether.f(cst::<S>(0.0), &x, &u);
        SVector::<S, 5>::new(d[0], d[1], d[2], d[3], d[3] * d[3])
    };
    let mut z = SVector::<S, 5>::new(v[0], v[1], v[2], v[3], S::zero());
    let dt = h / m as f64;
    let dts: S = cst(dt);
    for i in 0..m {
        let s0 = i as f64 / m as f64;
        let sh = (i as f64 + 0.5) / m as f64;
        let s1 = (i as f64 + 1.0) / m as f64;
        let k1 = rhs(s0, &z);
        let k2 = rhs(sh, &(z + k1 * (dts * cst::<S>(0.5))));
        let k3 = rhs(sh, &(z + k2 * (dts * cst::<S>(0.5))));
        let k4 = rhs(s1, &(z + k3 * dts));
        z += (k1 + k2 * cst::<S>(2.0) + k3 * cst::<S>(2.0) + k4) * (dts / cst::<S>(6.0));
    }
    z
}

/// Multiple shooting: y = (s_1..s_K), w = (s_0, u_0..u_K); c_k = s_k − Φ(s_{k−1}, u_{k−1}, u_k);
/// f = Σ q-increments; g = s_K (terminal equality).
struct Shooting {
    k: usize,
    m: usize,
    h: f64,
    p: TransferProblem,
    a: Vec<SMatrix<f64, 4, 4>>,
}

impl Shooting {
    fn new(p: TransferProblem, k: usize, m: usize) -> Self {
        let h = (p.tauf - p.tau0) / k as f64;
        Self { k, m, h, p, a: vec![SMatrix::zeros(); k + 1] }
    }
    fn s(&self, y: &[f64], w: &[f64], k: usize) -> SVector<f64, 4> {
        if k == 0 {
            SVector::<f64, 4>::from_column_slice(&w[..4])
        } else {
            SVector::<f64, 4>::from_column_slice(&y[4 * (k - 1)..4 * k])
        }
    }
    fn v(&self, y: &[f64], w: &[f64], k: usize) -> SVector<f64, 6> {
        let s = self.s(y, w, k - 1);
        SVector::<f64, 6>::new(s[0], s[1], s[2], s[3], w[4 + k - 1], w[4 + k])
    }
    /// z-index of s_k component i.
    fn si(&self, k: usize, i: usize) -> usize {
        if k == 0 { 4 * self.k + i } else { 4 * (k - 1) + i }
    }
    fn ui(&self, k: usize) -> usize {
        4 * self.k + 4 + k
    }
}

impl CondensedNlp for Shooting {
    fn ny(&self) -> usize {
        4 * self.k
    }
    fn nw(&self) -> usize {
        4 + self.k + 1
    }
    fn ng(&self) -> usize {
        4
    }
    fn w_bounds(&self, lo: &mut [f64], hi: &mut [f64]) {
        for i in 0..4 {
            lo[i] = self.p.x0[i];
            hi[i] = self.p.x0[i];
        }
        for j in 0..=self.k {
            lo[4 + j] = self.p.u_min;
            hi[4 + j] = f64::INFINITY;
        }
    }
    fn g_bounds(&self, lo: &mut [f64], hi: &mut [f64]) {
        for i in 0..4 {
            lo[i] = self.p.xf[i];
            hi[i] = self.p.xf[i];
        }
    }
    fn eval(&mut self, y: &[f64], w: &[f64], c: &mut [f64], g: &mut [f64]) -> Result<f64, OcpError> {
        let mut f = 0.0;
        for k in 1..=self.k {
            let z = interval(&self.v(y, w, k), self.h, self.m);
            let sk = self.s(y, w, k);
            for i in 0..4 {
                c[4 * (k - 1) + i] = sk[i] - z[i];
            }
            f += z[4];
        }
        let sk = self.s(y, w, self.k);
        g[..4].copy_from_slice(sk.as_slice());
        if f.is_finite() && c.iter().all(|v| v.is_finite()) {
            Ok(f)
        } else {
            Err(OcpError::NonFinite { what: "shooting" })
        }
    }
    fn linearize(
        &mut self,
        y: &[f64],
        w: &[f64],
        grad: &mut [f64],
        jw: &mut DMatrix<f64>,
        gjac: &mut DMatrix<f64>,
    ) -> Result<bool, OcpError> {
        grad.iter_mut().for_each(|v| *v = 0.0);
        jw.fill(0.0);
        gjac.fill(0.0);
        for k in 1..=self.k {
            let (h, m) = (self.h, self.m);
            let (_, jac) = jacobian(|v| interval(v, h, m), &self.v(y, w, k));
            let r0 = 4 * (k - 1);
            for i in 0..4 {
                for l in 0..4 {
                    self.a[k][(i, l)] = jac[(i, l)];
                    if k == 1 {
                        jw[(r0 + i, l)] = -jac[(i, l)];
                    }
                }
                jw[(r0 + i, 4 + k - 1)] = -jac[(i, 4)];
                jw[(r0 + i, 4 + k)] = -jac[(i, 5)];
            }
            for l in 0..4 {
                grad[self.si(k - 1, l)] += jac[(4, l)];
            }
            grad[self.ui(k - 1)] += jac[(4, 4)];
            grad[self.ui(k)] += jac[(4, 5)];
        }
        for i in 0..4 {
            gjac[(i, self.si(self.k, i))] = 1.0;
        }
        Ok(true)
    }
    fn solve_jy(&mut self, b: &mut DMatrix<f64>) {
        // Block lower bidiagonal with identity diagonal: X_k = B_k + A_k X_{k−1}.
        for col in 0..b.ncols() {
            for k in 2..=self.k {
                let prev = SVector::<f64, 4>::from_fn(|i, _| b[(4 * (k - 2) + i, col)]);
                let add = self.a[k] * prev;
                for i in 0..4 {
                    b[(4 * (k - 1) + i, col)] += add[i];
                }
            }
        }
    }
    fn solve_jy_t(&mut self, b: &mut DVector<f64>) {
        for k in (2..=self.k).rev() {
            let next = SVector::<f64, 4>::from_fn(|i, _| b[4 * (k - 1) + i]);
            let add = self.a[k].transpose() * next;
            for i in 0..4 {
                b[4 * (k - 2) + i] += add[i];
            }
        }
    }
    fn hess_blocks(&self) -> Vec<Vec<usize>> {
        (1..=self.k)
            .map(|k| {
                let mut v: Vec<usize> = (0..4).map(|i| self.si(k - 1, i)).collect();
                v.push(self.ui(k - 1));
                v.push(self.ui(k));
                v
            })
            .collect()
    }
    fn hess_values(
        &mut self,
        y: &[f64],
        w: &[f64],
        lambda: &[f64],
        _mu: &[f64],
        blocks: &mut [DMatrix<f64>],
    ) -> Result<(), OcpError> {
        for k in 1..=self.k {
            let lam = SVector::<f64, 4>::from_column_slice(&lambda[4 * (k - 1)..4 * k]);
            let (h, m) = (self.h, self.m);
            let (_, _, hs) = hessian(
                |v| {
                    let z = interval(v, h, m);
                    let mut s = z[4];
                    for i in 0..4 {
                        s -= z[i] * lam[i];
                    }
                    s
                },
                &self.v(y, w, k),
            );
            for a in 0..6 {
                for b in 0..6 {
                    blocks[k - 1][(a, b)] = hs[(a, b)];
                }
            }
        }
        Ok(())
    }
}

fn shooting_cost(k: usize, m: usize) -> (f64, SqpReport) {
    let p = TransferProblem::retrieval();
    let mut nlp = Shooting::new(p.clone(), k, m);
    let mut sqp = SqpSolver::new(&nlp, SqpSettings { max_iter: 200, ..Default::default() }).unwrap();
    // Initial guess: the linear-interpolation guess of the benchmark (states) and its tension.
    let (xg, ug) = p.guess();
    for j in 0..=k {
        let t = p.tau0 + j as f64 * nlp.h;
        if j > 0 {
            sqp.y[4 * (j - 1)..4 * j].copy_from_slice(xg(t).as_slice());
        } else {
            sqp.w[..4].copy_from_slice(xg(t).as_slice());
        }
        sqp.w[4 + j] = ug(t)[0];
    }
    let r = sqp.solve(&mut nlp).unwrap();
    assert_eq!(
        r.status,
        Status::Converged,
        "shooting K = {k}: {:?} after {} iterations",
        r.status,
        r.iterations
    );
    (r.cost, r)
}

#[test]
fn lgl_optimum_matches_richardson_extrapolated_multiple_shooting() {
    let lgl = solve(
        &TransferProblem::retrieval(),
        LglSettings { nodes: 64, ..Default::default() },
        SqpSettings::default(),
    )
    .unwrap();
    assert_eq!(lgl.status, Status::Converged);
    let ks = [40usize, 80, 160];
    let js: Vec<f64> = ks.iter().map(|&k| shooting_cost(k, 4).0).collect();
    // Observed order and extrapolation J* ≈ J(2K) + (J(2K) − J(K)) / (2^p − 1).
    let ratio = (js[0] - js[1]) / (js[1] - js[2]);
    let p = ratio.log2();
    let jr = js[2] + (js[2] - js[1]) / (2f64.powf(p) - 1.0);
    println!("shooting J = {js:?}, observed order {p:.3}, extrapolated {jr:.12}, LGL {:.12}", lgl.cost);
    assert!(p > 1.5, "observed order {p}");
    let rel = (jr - lgl.cost).abs() / lgl.cost;
    assert!(rel < 1e-6, "extrapolated {jr} vs LGL {} (rel {rel:e})", lgl.cost);
}
