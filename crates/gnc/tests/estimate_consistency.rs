//! Chi-square quantiles against table values and closed forms; NEES/NIS basics.

use gnc::estimate::{
    Chi2Band, chi2_cdf, chi2_quantile, ln_gamma, nees, normal_quantile, regularized_gamma_p,
};
use nalgebra::{Matrix2, Vector2};

#[test]
fn chi2_quantile_matches_tables() {
    // (p, dof, value) from standard tables (Abramowitz & Stegun table 26.8, NIST handbook),
    // checked to 1e-6 relative (the tables' precision); the CDF round trip checks the rest.
    let table = [
        (0.95, 1.0, 3.841_458_820_694_124),
        (0.99, 1.0, 6.634_896_601_021_214),
        (0.05, 1.0, 0.003_932_140_000_019_52),
        (0.95, 2.0, 5.991_464_547_107_979),
        (0.975, 10.0, 20.483_177_350_807_39),
        (0.025, 10.0, 3.246_972_780_236_841),
        (0.95, 30.0, 43.772_971_825_742_19),
        (0.05, 30.0, 18.492_660_981_953_46),
        (0.95, 100.0, 124.342_113_404_070_5),
        (0.05, 100.0, 77.929_464_675_709_29),
    ];
    for (p, k, v) in table {
        let q = chi2_quantile(p, k);
        assert!((q - v).abs() < 1e-6 * v, "p={p} k={k}: {q} vs {v}");
        assert!((chi2_cdf(q, k) - p).abs() < 1e-12);
    }
}

#[test]
fn chi2_quantile_closed_forms_and_large_dof() {
    // dof 2 is exponential with mean 2.
    for p in [1e-6f64, 0.01, 0.3, 0.5, 0.9, 0.999_999] {
        let exact = -2.0 * (1.0 - p).ln();
        assert!((chi2_quantile(p, 2.0) - exact).abs() < 1e-10 * exact.max(1e-3), "{p}");
    }
    // dof 1: square of a normal quantile.
    let z = normal_quantile(0.975);
    assert!((z - 1.959_963_984_540_054).abs() < 1e-12);
    assert!((chi2_quantile(0.95, 1.0) - z * z).abs() < 1e-10);
    // Large dof (a Monte Carlo band of 100 runs × 4 states): round trip and Wilson–Hilferty
    // accuracy (its error is O(1/k) relative).
    for k in [400.0, 4000.0] {
        for p in [0.025, 0.975] {
            let q = chi2_quantile(p, k);
            assert!((chi2_cdf(q, k) - p).abs() < 1e-11, "k={k} p={p}");
            let v: f64 = 2.0 / (9.0 * k);
            let wh = k * (1.0 - v + normal_quantile(p) * v.sqrt()).powi(3);
            assert!((q - wh).abs() < 0.5, "k={k}: {q} vs WH {wh}");
        }
    }
    assert!(chi2_quantile(1.0, 3.0).is_nan() && chi2_quantile(0.5, 0.0).is_nan());
}

#[test]
fn gamma_functions() {
    // Γ(n) = (n−1)!, Γ(½) = √π.
    assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-13);
    assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-13);
    assert!((ln_gamma(0.1) - 2.252_712_651_734_206).abs() < 1e-12);
    // P(1, x) = 1 − e^{−x} on both branches.
    for x in [0.1, 1.5, 2.5, 30.0] {
        assert!((regularized_gamma_p(1.0, x) - (1.0 - (-x).exp())).abs() < 1e-14);
    }
}

#[test]
fn band_and_nees() {
    let band = Chi2Band::average(4.0, 100, 0.95);
    // N·mean ~ χ²(400): the band is ≈ 4 ± 1.96·√(2·4/100).
    let half = 1.96 * (8.0f64 / 100.0).sqrt();
    assert!((band.lower - (4.0 - half)).abs() < 0.03 && (band.upper - (4.0 + half)).abs() < 0.03, "{band:?}");
    assert!(band.contains(4.0) && !band.contains(3.0) && !band.contains(5.0));
    let p = Matrix2::new(4.0, 0.0, 0.0, 0.25);
    assert!((nees(&Vector2::new(2.0, 0.5), &p).unwrap() - 2.0).abs() < 1e-14);
    assert!(nees(&Vector2::new(1.0, 0.0), &-p).is_none());
}
