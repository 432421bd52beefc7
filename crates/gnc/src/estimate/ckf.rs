//! Cubature Kalman filter with the noise augmented into the state (seed §4.1, eqs 38–51).
//!
//! Cubature rule: for x_a ~ N(x̂_a, P_a) of dimension n_a, the 2n_a points
//! ξ_i = x̂_a ± √n_a · S_a e_i (S_a S_aᵀ = P_a), each of weight 1/(2n_a), integrate every
//! polynomial of degree ≤ 3 exactly (eq 41). With the noise augmented, P_a is block diagonal,
//! P_a = blkdiag(P, Q_v[, R]), and its Cholesky factor blkdiag(S, S_Q[, S_R]); so the points
//! split into groups that perturb only x (v = 0, w = 0), only v, or only w. The code works with
//! those groups directly (fixed sizes NX, NV, NY: no n_a-sized matrix is formed).

use super::process::ProcessModel;
use super::sigma::minus_mean;
use super::sqrt::chol_update;
use super::state::{Estimate, Moments};
use super::{
    EstimateError, Filter, UpdateReport, check_predict, check_r, covariance_form_accessors, finite, sym,
};
use crate::dynamics::{Dynamics, MeasurementModel};
use nalgebra::{SMatrix, SVector};

/// Cubature points propagated through the process model (eqs 41–42).
pub(crate) struct Propagated<const NX: usize, const NV: usize> {
    /// F(x̂ + c S e_i, 0), column i.
    pub xp: SMatrix<f64, NX, NX>,
    /// F(x̂ − c S e_i, 0).
    pub xm: SMatrix<f64, NX, NX>,
    /// F(x̂, +c S_Q e_j).
    pub vp: SMatrix<f64, NX, NV>,
    /// F(x̂, −c S_Q e_j).
    pub vm: SMatrix<f64, NX, NV>,
    /// F(x̂, 0): the image of the 2·`extra` points that perturb only the measurement noise.
    pub f0: SVector<f64, NX>,
    /// Number of augmented measurement-noise dimensions (0 for a predict alone).
    pub extra: usize,
    /// Equal weight 1/(2 n_a).
    pub w: f64,
    /// Predicted mean (eq 43).
    pub mean: SVector<f64, NX>,
}

impl<const NX: usize, const NV: usize> Propagated<NX, NV> {
    /// Propagate the augmented cubature set of (x̂, S, S_Q[, extra]) over [t, t + dt].
    pub fn new<M: Dynamics<NX, NU>, const NU: usize>(
        process: &ProcessModel<M, NX, NU, NV>,
        t: f64,
        dt: f64,
        x: &SVector<f64, NX>,
        s: &SMatrix<f64, NX, NX>,
        sq: &SMatrix<f64, NV, NV>,
        u: &SVector<f64, NU>,
        extra: usize,
    ) -> Self {
        let na = (NX + NV + extra) as f64;
        let c = na.sqrt();
        let w = 1.0 / (2.0 * na);
        let zero_v = SVector::<f64, NV>::zeros();
        let mut xp = SMatrix::<f64, NX, NX>::zeros();
        let mut xm = SMatrix::<f64, NX, NX>::zeros();
        let mut sum = SVector::<f64, NX>::zeros();
        for i in 0..NX {
            let d = s.column(i) * c;
            let a = process.propagate(t, dt, &(x + d), u, &zero_v);
            let b = process.propagate(t, dt, &(x - d), u, &zero_v);
            sum += a + b;
            xp.set_column(i, &a);
            xm.set_column(i, &b);
        }
        let mut vp = SMatrix::<f64, NX, NV>::zeros();
        let mut vm = SMatrix::<f64, NX, NV>::zeros();
        for j in 0..NV {
            let d: SVector<f64, NV> = sq.column(j) * c;
            let a = process.propagate(t, dt, x, u, &d);
            let b = process.propagate(t, dt, x, u, &(-d));
            sum += a + b;
            vp.set_column(j, &a);
            vm.set_column(j, &b);
        }
        let f0 = if extra > 0 { process.propagate(t, dt, x, u, &zero_v) } else { SVector::zeros() };
        sum += f0 * (2 * extra) as f64;
        let mean = sum * w;
        Self { xp, xm, vp, vm, f0, extra, w, mean }
    }

    /// Deviations from the mean.
    fn devs(
        &self,
    ) -> (SMatrix<f64, NX, NX>, SMatrix<f64, NX, NX>, SMatrix<f64, NX, NV>, SMatrix<f64, NX, NV>) {
        let m = &self.mean;
        (minus_mean(&self.xp, m), minus_mean(&self.xm, m), minus_mean(&self.vp, m), minus_mean(&self.vm, m))
    }

    /// Predicted covariance (eq 44, in the equivalent deviation form Σ w (χ − x̂)(χ − x̂)ᵀ).
    pub fn cov(&self) -> SMatrix<f64, NX, NX> {
        let (dp, dm, ep, em) = self.devs();
        let d0 = self.f0 - self.mean;
        let mut p = dp * dp.transpose() + dm * dm.transpose() + ep * ep.transpose() + em * em.transpose();
        if self.extra > 0 {
            p += d0 * d0.transpose() * (2 * self.extra) as f64;
        }
        sym(&(p * self.w))
    }

    /// Lower square root of [`cov`](Self::cov) by QR (Givens) of the weighted deviations.
    pub fn sqrt_cov(&self) -> SMatrix<f64, NX, NX> {
        let (dp, dm, ep, em) = self.devs();
        let sw = self.w.sqrt();
        let mut s = SMatrix::<f64, NX, NX>::zeros();
        for i in 0..NX {
            chol_update(&mut s, &mut (dp.column(i) * sw));
            chol_update(&mut s, &mut (dm.column(i) * sw));
        }
        for j in 0..NV {
            chol_update(&mut s, &mut (ep.column(j) * sw));
            chol_update(&mut s, &mut (em.column(j) * sw));
        }
        if self.extra > 0 {
            chol_update(&mut s, &mut ((self.f0 - self.mean) * (sw * ((2 * self.extra) as f64).sqrt())));
        }
        s
    }
}

/// Measurement images of a cubature set over [x; w] (update with regenerated points).
pub(crate) struct Measured<const NX: usize, const NY: usize> {
    /// x̂ ± c S e_i through h (images of the x-points).
    pub yp: SMatrix<f64, NY, NX>,
    /// Minus points.
    pub ym: SMatrix<f64, NY, NX>,
    /// h(x̂): the 2·NY w-points map to h(x̂) ± c S_R e_j.
    pub y0: SVector<f64, NY>,
    /// Predicted measurement (eq 46).
    pub yhat: SVector<f64, NY>,
    /// c = √n_a.
    pub c: f64,
    /// 1/(2 n_a).
    pub w: f64,
}

impl<const NX: usize, const NY: usize> Measured<NX, NY> {
    /// Images under h of the cubature set of (x̂, S) augmented by w (n_a = NX + NY).
    pub fn new<H: MeasurementModel<NX, NU, NY>, const NU: usize>(
        h: &H,
        t: f64,
        x: &SVector<f64, NX>,
        s: &SMatrix<f64, NX, NX>,
        u: &SVector<f64, NU>,
    ) -> Self {
        let na = (NX + NY) as f64;
        let c = na.sqrt();
        let w = 1.0 / (2.0 * na);
        let mut yp = SMatrix::<f64, NY, NX>::zeros();
        let mut ym = SMatrix::<f64, NY, NX>::zeros();
        let mut sum = SVector::<f64, NY>::zeros();
        for i in 0..NX {
            let d = s.column(i) * c;
            let a = h.h(t, &(x + d), u);
            let b = h.h(t, &(x - d), u);
            sum += a + b;
            yp.set_column(i, &a);
            ym.set_column(i, &b);
        }
        let y0 = h.h(t, x, u);
        sum += y0 * (2 * NY) as f64;
        Self { yp, ym, y0, yhat: sum * w, c, w }
    }

    /// Deviations of the x-point images and of h(x̂).
    pub fn devs(&self) -> (SMatrix<f64, NY, NX>, SMatrix<f64, NY, NX>, SVector<f64, NY>) {
        (minus_mean(&self.yp, &self.yhat), minus_mean(&self.ym, &self.yhat), self.y0 - self.yhat)
    }

    /// ŷ⁻, P_yy (eq 47; the w-points contribute 2NY·w·d₀d₀ᵀ + R) and P_xy (eq 48; the x-point
    /// deviations are ±c S e_i, the others zero).
    pub fn moments(&self, s: &SMatrix<f64, NX, NX>, r: &SMatrix<f64, NY, NY>) -> Moments<NX, NY> {
        let (dp, dm, d0) = self.devs();
        let pyy =
            (dp * dp.transpose() + dm * dm.transpose() + d0 * d0.transpose() * (2 * NY) as f64) * self.w + r;
        let pxy = s * (dp - dm).transpose() * (self.c * self.w);
        Moments { yhat: self.yhat, pyy: sym(&pyy), pxy }
    }
}

/// h at the columns of `plus` and `minus` (the two halves of a cubature group), each pair's sum
/// added to `sum`.
fn measure_pairs<
    H: MeasurementModel<NX, NU, NY>,
    const NX: usize,
    const NU: usize,
    const NY: usize,
    const C: usize,
>(
    h: &H,
    t: f64,
    plus: &SMatrix<f64, NX, C>,
    minus: &SMatrix<f64, NX, C>,
    u: &SVector<f64, NU>,
    sum: &mut SVector<f64, NY>,
) -> (SMatrix<f64, NY, C>, SMatrix<f64, NY, C>) {
    let mut yp = SMatrix::<f64, NY, C>::zeros();
    let mut ym = SMatrix::<f64, NY, C>::zeros();
    for i in 0..C {
        let a = h.h(t, &plus.column(i).into_owned(), u);
        let b = h.h(t, &minus.column(i).into_owned(), u);
        *sum += a + b;
        yp.set_column(i, &a);
        ym.set_column(i, &b);
    }
    (yp, ym)
}

/// The cubature Kalman filter with the noise augmented into the state (seed eqs 38–51).
///
/// [`Filter::predict`] uses the cubature set of x_a = [x; v] (n_a = NX + NV, v ~ N(0, Q_c/Δt))
/// through the RK4 process model; [`Filter::update`] regenerates the set of [x; w]
/// (n_a = NX + NY) from the predicted moments, so several sensors can be fused one after another
/// at one time. [`Ckf::step_seed`] is the seed's single-pass form over [x; v; w].
#[derive(Clone, Debug)]
pub struct Ckf<M, const NX: usize, const NU: usize, const NV: usize> {
    process: ProcessModel<M, NX, NU, NV>,
    est: Estimate<NX>,
}

impl<M: Dynamics<NX, NU>, const NX: usize, const NU: usize, const NV: usize> Ckf<M, NX, NU, NV> {
    /// A filter at (t0, x̂0, P0).
    ///
    /// # Errors
    /// Non-finite values or P0 not positive definite.
    pub fn new(
        process: ProcessModel<M, NX, NU, NV>,
        t0: f64,
        x0: SVector<f64, NX>,
        p0: SMatrix<f64, NX, NX>,
    ) -> Result<Self, EstimateError> {
        Ok(Self { process, est: Estimate::covariance_form(t0, x0, p0)? })
    }

    /// The process model.
    pub fn process(&self) -> &ProcessModel<M, NX, NU, NV> {
        &self.process
    }

    /// One predict + update exactly as the seed (eqs 40–51): the cubature set of
    /// x_a = [x; v; w] (n_a = NX + NV + NY, P_a = blkdiag(P, Q_v, R)) is propagated through the
    /// RK4 process model (eqs 42–44), the propagated points through h (eqs 45–48), then the gain
    /// and the update (eqs 49–51). A non-finite `y` leaves the prediction in place, counts a
    /// rejection and reports [`UpdateStatus::Rejected`](super::UpdateStatus::Rejected).
    ///
    /// # Errors
    /// As [`Filter::predict`] and [`Filter::update`]; the filter is unchanged on error.
    pub fn step_seed<H: MeasurementModel<NX, NU, NY>, const NY: usize>(
        &mut self,
        t_to: f64,
        u: &SVector<f64, NU>,
        h: &H,
        y: &SVector<f64, NY>,
        r: &SMatrix<f64, NY, NY>,
    ) -> Result<UpdateReport<NY>, EstimateError> {
        let dt = check_predict(self.est.t, t_to, u)?;
        check_r(r)?;
        let s = self.est.factor()?;
        let sq = if dt > 0.0 { self.process.noise_cov_root(dt) } else { SMatrix::zeros() };
        let pr = Propagated::new(&self.process, self.est.t, dt, &self.est.x, &s, &sq, u, NY);
        // The step works on a copy, committed only when it succeeds.
        let mut next = self.est;
        next.predicted(t_to, pr.mean, pr.cov())?;
        if !finite(y) {
            next.rejected += 1;
            self.est = next;
            return Ok(UpdateReport::rejected());
        }
        // Eq 45: the propagated points through h; the w-points add ±c S_R e_j to h(F(x̂, 0)).
        let mut sum = SVector::<f64, NY>::zeros();
        let (hp, hm) = measure_pairs(h, t_to, &pr.xp, &pr.xm, u, &mut sum);
        let (gp, gm) = measure_pairs(h, t_to, &pr.vp, &pr.vm, u, &mut sum);
        let h0 = h.h(t_to, &pr.f0, u);
        sum += h0 * (2 * NY) as f64;
        let yhat = sum * pr.w; // eq 46
        let (xdp, xdm, xep, xem) = pr.devs();
        let (ydp, ydm) = (minus_mean(&hp, &yhat), minus_mean(&hm, &yhat));
        let (yep, yem) = (minus_mean(&gp, &yhat), minus_mean(&gm, &yhat));
        let d0x = pr.f0 - pr.mean;
        let d0y = h0 - yhat;
        let m0 = (2 * NY) as f64;
        // Eq 47: the 2NY w-points contribute m0·d0y d0yᵀ + 2c²·Σ S_R e_j e_jᵀ S_Rᵀ = … + R/w.
        let pyy = sym(&((ydp * ydp.transpose()
            + ydm * ydm.transpose()
            + yep * yep.transpose()
            + yem * yem.transpose()
            + d0y * d0y.transpose() * m0)
            * pr.w
            + r));
        // Eq 48.
        let pxy = (xdp * ydp.transpose()
            + xdm * ydm.transpose()
            + xep * yep.transpose()
            + xem * yem.transpose()
            + d0x * d0y.transpose() * m0)
            * pr.w;
        let report = next.correct(y, &Moments { yhat, pyy, pxy })?; // eqs 49–51
        self.est = next;
        Ok(report)
    }
}

impl<M: Dynamics<NX, NU>, const NX: usize, const NU: usize, const NV: usize> Filter<NX, NU>
    for Ckf<M, NX, NU, NV>
{
    covariance_form_accessors!();

    fn predict(&mut self, t_to: f64, u: &SVector<f64, NU>) -> Result<(), EstimateError> {
        let Some(dt) = self.est.interval(t_to, u)? else { return Ok(()) };
        let s = self.est.factor()?;
        let sq = self.process.noise_cov_root(dt);
        let pr = Propagated::new(&self.process, self.est.t, dt, &self.est.x, &s, &sq, u, 0);
        self.est.predicted(t_to, pr.mean, pr.cov())
    }

    fn update<H: MeasurementModel<NX, NU, NY>, const NY: usize>(
        &mut self,
        h: &H,
        u: &SVector<f64, NU>,
        y: &SVector<f64, NY>,
        r: &SMatrix<f64, NY, NY>,
    ) -> Result<UpdateReport<NY>, EstimateError> {
        if self.est.screen(r, y)?.is_none() {
            return Ok(UpdateReport::rejected());
        }
        let s = self.est.factor()?;
        let m = Measured::new(h, self.est.t, &self.est.x, &s, u);
        self.est.correct(y, &m.moments(&s, r))
    }
}
