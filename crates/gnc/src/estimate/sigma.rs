//! Weighted moments of a function over the symmetric point set x̂ ± γ S e_i (i = 1…n, S Sᵀ = P),
//! with an optional centre point x̂: the common core of [`Ukf`](super::Ukf) (centre weighted
//! W₀ᵐ, W₀ᶜ) and [`CkfAdditive`](super::CkfAdditive) (no centre, γ = √n, Wᵢ = 1/(2n)).

use nalgebra::{SMatrix, SVector};

/// Spread and weights of a symmetric point set.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Spread {
    /// Scale γ of the offsets ±γ S e_i.
    pub gamma: f64,
    /// Weight Wᵢ of each of the 2n offset points (mean and covariance).
    pub wi: f64,
    /// Mean and covariance weights (W₀ᵐ, W₀ᶜ) of the centre point, if it is used.
    pub centre: Option<(f64, f64)>,
}

impl Spread {
    /// The third-degree spherical-radial cubature rule for dimension `n`: γ = √n, Wᵢ = 1/(2n).
    pub fn cubature(n: usize) -> Self {
        Self { gamma: (n as f64).sqrt(), wi: 1.0 / (2.0 * n as f64), centre: None }
    }
}

/// The images g(χ) of a symmetric point set and their weighted moments.
pub(crate) struct Images<const NX: usize, const NY: usize> {
    /// Weighted mean ȳ = W₀ᵐ g(x̂) + Wᵢ Σ g(x̂ ± γ S e_i).
    pub mean: SVector<f64, NY>,
    /// Weighted covariance W₀ᶜ d₀d₀ᵀ + Wᵢ Σ (g − ȳ)(g − ȳ)ᵀ (no noise term).
    pub cov: SMatrix<f64, NY, NY>,
    /// Deviations g(x̂ + γ S e_i) − ȳ, column i.
    dp: SMatrix<f64, NY, NX>,
    /// Deviations g(x̂ − γ S e_i) − ȳ.
    dm: SMatrix<f64, NY, NX>,
    /// γ Wᵢ.
    cross_scale: f64,
}

impl<const NX: usize, const NY: usize> Images<NX, NY> {
    /// Map the point set of (x̂, S) through `g`.
    pub fn new(
        x: &SVector<f64, NX>,
        s: &SMatrix<f64, NX, NX>,
        spread: Spread,
        mut g: impl FnMut(&SVector<f64, NX>) -> SVector<f64, NY>,
    ) -> Self {
        let centre = spread.centre.map(|w| (g(x), w));
        let mut yp = SMatrix::<f64, NY, NX>::zeros();
        let mut ym = SMatrix::<f64, NY, NX>::zeros();
        for i in 0..NX {
            let d = s.column(i) * spread.gamma;
            yp.set_column(i, &g(&(x + d)));
            ym.set_column(i, &g(&(x - d)));
        }
        let sides = (yp.column_sum() + ym.column_sum()) * spread.wi;
        let mean = match centre {
            Some((g0, (wm0, _))) => g0 * wm0 + sides,
            None => sides,
        };
        let dp = minus_mean(&yp, &mean);
        let dm = minus_mean(&ym, &mean);
        let sides = (dp * dp.transpose() + dm * dm.transpose()) * spread.wi;
        let cov = match centre {
            Some((g0, (_, wc0))) => {
                let d0 = g0 - mean;
                d0 * d0.transpose() * wc0 + sides
            }
            None => sides,
        };
        Self { mean, cov, dp, dm, cross_scale: spread.gamma * spread.wi }
    }

    /// The cross covariance P_xy = Σ W (χ − x̂)(g − ȳ)ᵀ = γ Wᵢ S (D₊ − D₋)ᵀ (the centre point's
    /// x-deviation is zero), for the factor `s` the points were built from.
    pub fn cross(&self, s: &SMatrix<f64, NX, NX>) -> SMatrix<f64, NX, NY> {
        s * (self.dp - self.dm).transpose() * self.cross_scale
    }
}

/// `pts` with `mean` subtracted from every column.
#[inline]
pub(crate) fn minus_mean<const R: usize, const C: usize>(
    pts: &SMatrix<f64, R, C>,
    mean: &SVector<f64, R>,
) -> SMatrix<f64, R, C> {
    let mut d = *pts;
    for mut col in d.column_iter_mut() {
        col -= mean;
    }
    d
}
