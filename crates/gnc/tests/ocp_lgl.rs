//! LGL machinery: exactness of quadrature, differentiation and integration; nodes and weights
//! against an independent computation (Golub–Welsch on the Jacobi(1,1) recurrence).

use gnc::ocp::lgl::{Lgl, legendre};
use nalgebra::DMatrix;

/// Monomial τ^p and its exact antiderivative from −1.
fn mono(p: i32, t: f64) -> f64 {
    t.powi(p)
}
fn mono_int(p: i32, t: f64) -> f64 {
    (t.powi(p + 1) - (-1.0f64).powi(p + 1)) / (p as f64 + 1.0)
}

const DEGREES: [usize; 9] = [2, 3, 4, 7, 10, 16, 32, 50, 64];

#[test]
fn quadrature_exact_up_to_degree_2n_minus_1() {
    for &n in &DEGREES {
        let lgl = Lgl::new(n).unwrap();
        for p in 0..=(2 * n - 1) as i32 {
            let q: f64 = lgl.nodes().iter().zip(lgl.weights()).map(|(t, w)| w * mono(p, *t)).sum();
            let exact = mono_int(p, 1.0);
            assert!((q - exact).abs() < 1e-13, "N={n} p={p}: {q} vs {exact}");
        }
        // Degree 2N is not integrated exactly (the rule's known limit): Σ w P_N² = 2/N while
        // ∫ P_N² = 2/(2N+1).
        let q: f64 = lgl.nodes().iter().zip(lgl.weights()).map(|(t, w)| w * legendre(n, *t).0.powi(2)).sum();
        assert!((q - 2.0 / n as f64).abs() < 1e-13);
        assert!((q - 2.0 / (2.0 * n as f64 + 1.0)).abs() > 0.5 / n as f64);
    }
}

#[test]
fn differentiation_exact_up_to_degree_n() {
    for &n in &DEGREES {
        let lgl = Lgl::new(n).unwrap();
        let d = lgl.diff_matrix();
        for p in 0..=n as i32 {
            let v: Vec<f64> = lgl.nodes().iter().map(|t| mono(p, *t)).collect();
            for (k, tk) in lgl.nodes().iter().enumerate() {
                let dv: f64 = (0..=n).map(|j| d[(k, j)] * v[j]).sum();
                let exact = if p == 0 { 0.0 } else { p as f64 * tk.powi(p - 1) };
                // D's entries grow like N²; the rounding error follows.
                let tol = 1e-14 * (n * n) as f64 * (1.0 + exact.abs());
                assert!((dv - exact).abs() < tol, "N={n} p={p} k={k}: {dv} vs {exact}");
            }
        }
    }
}

#[test]
fn integration_matrix_exact_up_to_degree_n() {
    for &n in &DEGREES {
        let lgl = Lgl::new(n).unwrap();
        let im = lgl.int_matrix();
        assert_eq!((im.nrows(), im.ncols()), (n, n + 1));
        for p in 0..=n as i32 {
            let v: Vec<f64> = lgl.nodes().iter().map(|t| mono(p, *t)).collect();
            for k in 1..=n {
                let s: f64 = (0..=n).map(|j| im[(k - 1, j)] * v[j]).sum();
                let exact = mono_int(p, lgl.nodes()[k]);
                assert!((s - exact).abs() < 1e-13, "N={n} p={p} k={k}: {s} vs {exact}");
            }
        }
        // The last row is the quadrature rule.
        for j in 0..=n {
            assert!((im[(n - 1, j)] - lgl.weights()[j]).abs() < 1e-14);
        }
    }
}

#[test]
fn integration_matrix_is_not_the_inverse_of_d() {
    // Inverting D's rows 1..N (with x_0 given) is a different scheme: for N = 8 it differs
    // from the exact I in exactness on degree N+1 polynomials (I is exact only to degree N
    // too, but the two matrices must differ somewhere).
    let n = 8;
    let lgl = Lgl::new(n).unwrap();
    let d = lgl.diff_matrix();
    let dsub = DMatrix::from_fn(n, n, |r, c| d[(r + 1, c + 1)]);
    let inv = dsub.try_inverse().unwrap();
    let im = lgl.int_matrix();
    let diff = (0..n)
        .flat_map(|r| (0..n).map(move |c| (r, c)))
        .map(|(r, c)| (inv[(r, c)] - im[(r, c + 1)]).abs())
        .fold(0.0, f64::max);
    assert!(diff > 1e-6, "expected distinct schemes, max diff {diff}");
}

/// Golub–Welsch: interior LGL nodes are the Gauss–Jacobi(1,1) nodes (zeros of P_N'), the
/// eigenvalues of the symmetric tridiagonal Jacobi matrix with off-diagonal
/// √(k(k+2)/((2k+1)(2k+3))); interior weights are ω_k/(1−x_k²) with ω_k = (4/3)·v_{0k}².
fn golub_welsch_lobatto(n: usize) -> (Vec<f64>, Vec<f64>) {
    let m = n - 1;
    let mut j = DMatrix::<f64>::zeros(m, m);
    for k in 1..m {
        let kf = k as f64;
        let b = (kf * (kf + 2.0) / ((2.0 * kf + 1.0) * (2.0 * kf + 3.0))).sqrt();
        j[(k - 1, k)] = b;
        j[(k, k - 1)] = b;
    }
    let eig = j.symmetric_eigen();
    let mut pairs: Vec<(f64, f64)> = (0..m)
        .map(|i| {
            let x = eig.eigenvalues[i];
            let v0 = eig.eigenvectors[(0, i)];
            (x, 4.0 / 3.0 * v0 * v0 / (1.0 - x * x))
        })
        .collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let end = 2.0 / (n as f64 * (n as f64 + 1.0));
    let mut x = vec![-1.0];
    let mut w = vec![end];
    for (a, b) in pairs {
        x.push(a);
        w.push(b);
    }
    x.push(1.0);
    w.push(end);
    (x, w)
}

#[test]
fn nodes_and_weights_match_golub_welsch_to_1e14() {
    for n in 2..=64 {
        let lgl = Lgl::new(n).unwrap();
        let (x, w) = golub_welsch_lobatto(n);
        for k in 0..=n {
            assert!((lgl.nodes()[k] - x[k]).abs() < 1e-14, "N={n} node {k}: {} vs {}", lgl.nodes()[k], x[k]);
            assert!(
                (lgl.weights()[k] - w[k]).abs() < 1e-14,
                "N={n} weight {k}: {} vs {}",
                lgl.weights()[k],
                w[k]
            );
        }
        // Interior nodes are zeros of P_N'.
        for &t in &lgl.nodes()[1..n] {
            assert!(legendre(n, t).1.abs() < 1e-11 * (n * n) as f64);
        }
    }
}

#[test]
fn tabulated_small_n() {
    // N = 4: nodes 0, ±√(3/7), ±1; weights 32/45, 49/90, 1/10.
    let lgl = Lgl::new(4).unwrap();
    let r = (3.0f64 / 7.0).sqrt();
    let xs = [-1.0, -r, 0.0, r, 1.0];
    let ws = [0.1, 49.0 / 90.0, 32.0 / 45.0, 49.0 / 90.0, 0.1];
    for k in 0..5 {
        assert!((lgl.nodes()[k] - xs[k]).abs() < 1e-15);
        assert!((lgl.weights()[k] - ws[k]).abs() < 1e-15);
    }
}

#[test]
fn barycentric_interpolation_reproduces_degree_n() {
    let n = 12;
    let lgl = Lgl::new(n).unwrap();
    let p = |t: f64| 1.0 - 2.0 * t + 0.5 * t.powi(7) - 0.25 * t.powi(12);
    let v: Vec<f64> = lgl.nodes().iter().map(|t| p(*t)).collect();
    for i in 0..=100 {
        let t = -1.0 + 2.0 * i as f64 / 100.0;
        assert!((lgl.interpolate(t, &v) - p(t)).abs() < 1e-13, "t={t}");
    }
    let mut l = vec![0.0; n + 1];
    lgl.basis(0.123, &mut l);
    assert!((l.iter().sum::<f64>() - 1.0).abs() < 1e-14);
}
