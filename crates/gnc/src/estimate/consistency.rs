//! Filter consistency: NEES, NIS and chi-square bounds (Bar-Shalom, Li & Kirubarajan 2001, §5.4).
//!
//! For a consistent filter the normalised estimation error squared ε = eᵀ P⁻¹ e (e = x − x̂) is
//! χ²(n_x) and the normalised innovation squared νᵀ P_yy⁻¹ ν is χ²(n_y). Averaged over N
//! independent Monte Carlo runs, N·ε̄ is χ²(N n), which gives the two-sided band [`Chi2Band`].
//!
//! The chi-square quantile is computed here: the regularised lower incomplete gamma function
//! P(a, x) by its series (x < a + 1) or Lentz's continued fraction, ln Γ by Lanczos (g = 7,
//! 9 terms, ≈ 1e-15 relative), an initial guess by Wilson–Hilferty, then safeguarded Newton
//! iterations on P(k/2, x/2) = p to full precision.

use nalgebra::{SMatrix, SVector};

/// NEES eᵀ P⁻¹ e (`None` if P is not positive definite).
pub fn nees<const N: usize>(err: &SVector<f64, N>, p: &SMatrix<f64, N, N>) -> Option<f64> {
    let ch = nalgebra::Cholesky::new((p + p.transpose()) * 0.5)?;
    Some(err.dot(&ch.solve(err)))
}

/// NIS νᵀ S⁻¹ ν (`None` if S is not positive definite).
pub fn nis<const N: usize>(innov: &SVector<f64, N>, s: &SMatrix<f64, N, N>) -> Option<f64> {
    nees(innov, s)
}

const LANCZOS: [f64; 9] = [
    0.999_999_999_999_809_93,
    676.520_368_121_885_1,
    -1_259.139_216_722_402_8,
    771.323_428_777_653_13,
    -176.615_029_162_140_59,
    12.507_343_278_686_905,
    -0.138_571_095_265_720_12,
    9.984_369_578_019_571_6e-6,
    1.505_632_735_149_311_6e-7,
];

/// ln Γ(x) for x > 0 (Lanczos approximation, ≈ 1e-15 relative).
pub fn ln_gamma(x: f64) -> f64 {
    if x < 0.5 {
        // Reflection: Γ(x) Γ(1−x) = π / sin(πx).
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let t = x + 7.5;
    let mut a = LANCZOS[0];
    for (i, c) in LANCZOS.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The regularised lower incomplete gamma function P(a, x) = γ(a, x)/Γ(a), a > 0, x ≥ 0.
pub fn regularized_gamma_p(a: f64, x: f64) -> f64 {
    if !(x > 0.0) {
        return 0.0;
    }
    if x.is_infinite() {
        return 1.0;
    }
    let front = (-x + a * x.ln() - ln_gamma(a)).exp();
    if x < a + 1.0 {
        let (mut ap, mut del) = (a, 1.0 / a);
        let mut sum = del;
        for _ in 0..10_000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-17 {
                break;
            }
        }
        (sum * front).min(1.0)
    } else {
        const TINY: f64 = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / TINY;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < TINY {
                d = TINY;
            }
            c = b + an / c;
            if c.abs() < TINY {
                c = TINY;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (1.0 - front * h).max(0.0)
    }
}

/// The chi-square CDF with `k` > 0 degrees of freedom.
pub fn chi2_cdf(x: f64, k: f64) -> f64 {
    regularized_gamma_p(0.5 * k, 0.5 * x)
}

fn chi2_pdf(x: f64, k: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let a = 0.5 * k;
    ((a - 1.0) * x.ln() - 0.5 * x - a * std::f64::consts::LN_2 - ln_gamma(a)).exp()
}

/// Standard normal CDF Φ(z), through P(½, z²/2).
fn normal_cdf(z: f64) -> f64 {
    let half = 0.5 * regularized_gamma_p(0.5, 0.5 * z * z);
    if z >= 0.0 { 0.5 + half } else { 0.5 - half }
}

/// The standard normal quantile Φ⁻¹(p), p ∈ (0, 1) (NaN outside): Abramowitz & Stegun 26.2.23
/// as the start, then Newton steps on Φ to full precision.
pub fn normal_quantile(p: f64) -> f64 {
    if !(p > 0.0 && p < 1.0) {
        return f64::NAN;
    }
    let q = if p < 0.5 { p } else { 1.0 - p };
    let t = (-2.0 * q.ln()).sqrt();
    let mut z = t
        - (2.515_517 + 0.802_853 * t + 0.010_328 * t * t)
            / (1.0 + 1.432_788 * t + 0.189_269 * t * t + 0.001_308 * t * t * t);
    if p < 0.5 {
        z = -z;
    }
    for _ in 0..50 {
        let pdf = (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt();
        if pdf == 0.0 {
            break;
        }
        let step = (normal_cdf(z) - p) / pdf;
        z -= step;
        if step.abs() < 1e-15 * z.abs().max(1.0) {
            break;
        }
    }
    z
}

/// The chi-square quantile: x with P(χ²(k) ≤ x) = p, for p ∈ (0, 1), k > 0 (NaN otherwise).
///
/// ```
/// use gnc::estimate::chi2_quantile;
/// assert!((chi2_quantile(0.95, 1.0) - 3.841_458_820_694_124).abs() < 1e-9);
/// // k = 2 is exponential: x = −2 ln(1 − p).
/// assert!((chi2_quantile(0.3, 2.0) + 2.0 * (0.7f64).ln()).abs() < 1e-12);
/// ```
pub fn chi2_quantile(p: f64, k: f64) -> f64 {
    if !(p > 0.0 && p < 1.0 && k > 0.0 && k.is_finite()) {
        return f64::NAN;
    }
    // Wilson–Hilferty start; a small-x series start when it is non-positive.
    let z = normal_quantile(p);
    let v = 2.0 / (9.0 * k);
    let wh = k * (1.0 - v + z * v.sqrt()).powi(3);
    let mut x = if wh > 0.0 { wh } else { 2.0 * (p * (ln_gamma(0.5 * k + 1.0)).exp()).powf(2.0 / k) };
    let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
    for _ in 0..200 {
        let f = chi2_cdf(x, k) - p;
        if f < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let pdf = chi2_pdf(x, k);
        let mut xn = if pdf > 0.0 { x - f / pdf } else { f64::NAN };
        if !(xn > lo && xn < hi) {
            xn = if hi.is_finite() { 0.5 * (lo + hi) } else { 2.0 * x.max(lo) + 1.0 };
        }
        let done = (xn - x).abs() <= 1e-15 * x.abs();
        x = xn;
        if done || hi - lo <= 1e-15 * x {
            break;
        }
    }
    x
}

/// A two-sided chi-square acceptance band for the average of `runs` independent χ²(`dof`)
/// statistics (average NEES or NIS over a Monte Carlo campaign).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chi2Band {
    /// Lower bound of the average.
    pub lower: f64,
    /// Upper bound of the average.
    pub upper: f64,
}

impl Chi2Band {
    /// The band that holds the average with probability `confidence` (e.g. 0.95):
    /// [χ²⁻¹((1−c)/2, N·dof)/N, χ²⁻¹((1+c)/2, N·dof)/N].
    pub fn average(dof: f64, runs: usize, confidence: f64) -> Self {
        let n = runs.max(1) as f64;
        let k = n * dof;
        Self {
            lower: chi2_quantile(0.5 * (1.0 - confidence), k) / n,
            upper: chi2_quantile(0.5 * (1.0 + confidence), k) / n,
        }
    }

    /// True when `x` lies in the band.
    pub fn contains(&self, x: f64) -> bool {
        x >= self.lower && x <= self.upper
    }
}
