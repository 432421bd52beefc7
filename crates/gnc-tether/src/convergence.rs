//! Convergence of the multibody tether ([`crate::multibody`]) to the rigid model
//! ([`crate::rigid`]): one reel-rate manoeuvre run with the multibody model at several axial
//! stiffnesses EA and segment lengths ℓ, each compared against the rigid model.
//!
//! # What is compared
//!
//! At every sample time: the chord's in-plane and out-of-plane libration θ, φ (rad) and its
//! length Λ = |r_sub − r_mother| / L_ref against the rigid model's θ, φ, Λ (same parameters,
//! same reel rate, same initial libration); and the deployer tension. The multibody tension
//! carries the axial (spring–mass) oscillation of the elastic tether, which the rigid model
//! does not have, so tensions are compared **low-pass filtered**: both tension histories,
//! sampled at [`Manoeuvre::sample_dt_s`] (several samples per axial period, so nothing aliases),
//! go through the same triangular filter (a moving mean over [`Manoeuvre::tension_window_s`],
//! twice), which leaves at most (P_ax/(π W))² of an oscillation of period P_ax, and the
//! filtered values are compared sample by sample. The raw tension difference is reported too.
//!
//! # Expected rates (derived in `tests/multibody_convergence.rs`)
//!
//! - Elastic: the static strain T/EA stretches the chord, ΔΛ ≈ (T/EA)Λ, and with it the
//!   tension (T ∝ l) and the libration (through the stretch rate in Λ'/Λ): first order in 1/EA.
//! - Discretisation: each bead carries the material of the segment on its subsatellite side and
//!   segment 0's material is lumped into the mother (a left-endpoint rule), so the tether's first
//!   mass moment is short by ≈ ρ l ℓ/2: the tension is first order in ℓ (≈ ρℓ/(2 m2)). The
//!   librations see the mass distribution only through κ = l İ/(2 I l̇) (the gravity-gradient
//!   torque of a straight line of masses is ∝ I, so I cancels), where the first-order errors of
//!   the moment and of the mother's extra mass cancel: second order in ℓ.

use crate::multibody::{InitialState, Multibody, MultibodyError, MultibodySettings, ReelCommand};
use crate::params::TetherParams;
use crate::rigid::{LengthInput, RigidTether, RigidTetherReelRate};
use gnc::dynamics::Dynamics;
use gnc::integrate::{Dp54, Dp54Settings, IntegrateError};
use nalgebra::{SVector, Vector3};

/// A reel-rate manoeuvre run identically by the rigid and the multibody models.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Manoeuvre {
    /// System and orbit (must have ρ > 0: the beads carry the tether's mass).
    pub params: TetherParams,
    /// Initial libration and length (chord length, m).
    pub init: InitialState,
    /// Constant reel rate l̇ (m/s, negative reels in).
    pub reel_rate_m_s: f64,
    /// Duration (s).
    pub duration_s: f64,
    /// Sample spacing of the comparison (s).
    pub sample_dt_s: f64,
    /// Tension averaging window (s; rounded to a whole number of samples).
    pub tension_window_s: f64,
}

impl Manoeuvre {
    /// Retrieval from 10 km at Λ' = −0.02 (l̇ = −0.02 L_ref n) over `orbits` orbits of a
    /// circular orbit of radius `radius_scale` × the default (R_E + 400 km), with the tether's
    /// mass, starting at the quasi-equilibrium of constant Λ'/Λ in plane
    /// (sin 2θ = −(4/3)Λ'/Λ) and a 0.05 rad out-of-plane swing.
    ///
    /// The rigid model keeps only the second-order gravity gradient, so at the default orbit
    /// the multibody model differs from it by the third-order term, O(l/R) — independent of EA
    /// and ℓ. A larger `radius_scale` shrinks that floor while leaving the nondimensional
    /// problem unchanged (times scale with 1/n, sampling and [`settings`](Self::settings) too).
    pub fn retrieval(orbits: f64, radius_scale: f64) -> Self {
        let base = TetherParams::with_tether_mass();
        let a = radius_scale * base.semi_major_axis_m();
        let params = TetherParams { altitude_m: a - base.earth_radius_m, ..base };
        let n = params.mean_motion_rad_s();
        let lam_rate: f64 = -0.02;
        let lam0 = 0.5;
        let init = InitialState {
            nu: 0.0,
            theta: -0.5 * ((4.0 / 3.0) * lam_rate / lam0).asin(),
            theta_dot: 0.0,
            phi: 0.05,
            phi_dot: 0.0,
            length: lam0 * params.l_ref_m,
            length_dot: lam_rate * params.l_ref_m * n,
        };
        // 0.5 s and P/20 at the default orbit, scaled with the orbit's time unit 1/n.
        let sample_dt_s = 5.655e-4 / n;
        Self {
            params,
            init,
            reel_rate_m_s: init.length_dot,
            duration_s: orbits * params.period_s(),
            sample_dt_s,
            tension_window_s: params.period_s() / 20.0,
        }
    }

    /// Multibody settings for nondimensional axial stiffness `stiffness` = EA / (m*_ref n² L_ref)
    /// (EA in units of the tension scale, so the static strain is ≈ u/stiffness with u ≈ 3Λ the
    /// nondimensional tension) and segment length `segment_length_m` (m). The damping, the
    /// largest step and the absolute tolerance are the defaults' (2e3 N·s, 10 s, 1e-6) at the
    /// 400 km orbit carried to this orbit's time unit (velocities scale with n).
    pub fn settings(&self, stiffness: f64, segment_length_m: f64) -> MultibodySettings {
        let p = &self.params;
        let d = MultibodySettings::default();
        let sc = p.mean_motion_rad_s() / TetherParams::with_tether_mass().mean_motion_rad_s();
        MultibodySettings {
            ea_n: stiffness * p.tension_scale_n(),
            damping_ns: d.damping_ns * sc,
            segment_length_m,
            h_max_s: d.h_max_s / sc,
            atol: d.atol * sc,
            ..d
        }
    }

    /// Number of comparison samples after t = 0.
    pub fn samples(&self) -> usize {
        (self.duration_s / self.sample_dt_s).round().max(1.0) as usize
    }

    /// Sample time k (s).
    fn time(&self, k: usize) -> f64 {
        self.duration_s * k as f64 / self.samples() as f64
    }

    /// Samples per tension window (≥ 1).
    fn window(&self) -> usize {
        ((self.tension_window_s / (self.duration_s / self.samples() as f64)).round() as usize).max(1)
    }
}

/// The sampled trajectory of one model: index 0 is t = 0, then one entry per sample.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Track {
    /// In-plane libration θ (rad).
    pub theta: Vec<f64>,
    /// Out-of-plane libration φ (rad).
    pub phi: Vec<f64>,
    /// Chord length Λ = l / L_ref.
    pub lambda: Vec<f64>,
    /// Deployer tension (N).
    pub tension: Vec<f64>,
}

impl Track {
    fn push(&mut self, theta: f64, phi: f64, lambda: f64, tension: f64) {
        self.theta.push(theta);
        self.phi.push(phi);
        self.lambda.push(lambda);
        self.tension.push(tension);
    }

    /// The tension through a triangular low-pass filter (N): a centred moving mean over `w`
    /// samples applied twice, so a kernel 2w samples wide; the first and last w − 1 samples,
    /// where the kernel would leave the track, are dropped. An oscillation of period P_ax
    /// passes with at most (P_ax/(π W))² of its amplitude (W = w samples), against P_ax/(π W)
    /// for one moving mean.
    pub fn tension_filtered(&self, w: usize) -> Vec<f64> {
        moving_mean(&moving_mean(&self.tension, w), w)
    }
}

/// Means of each run of `w` consecutive values (length n − w + 1; empty when n < w).
fn moving_mean(x: &[f64], w: usize) -> Vec<f64> {
    let w = w.max(1);
    if x.len() < w {
        return Vec::new();
    }
    let mut sum: f64 = x[..w].iter().sum();
    let mut out = Vec::with_capacity(x.len() - w + 1);
    out.push(sum / w as f64);
    for i in w..x.len() {
        // Running sum: adding and dropping one sample keeps the cost O(n).
        sum += x[i] - x[i - w];
        out.push(sum / w as f64);
    }
    out
}

/// The rigid model's track: [`RigidTetherReelRate`] at the manoeuvre's Λ' (rtol 1e-11), its
/// deployer tension from the length equation with Λ'' = 0 (constant reel rate, circular orbit).
///
/// # Errors
/// An integrator failure, or a non-circular orbit (the reel rate in ν would not be constant).
pub fn rigid_track(m: &Manoeuvre) -> Result<Track, IntegrateError> {
    let p = &m.params;
    if p.eccentricity != 0.0 {
        return Err(IntegrateError::InvalidSettings { field: "eccentricity", reason: "0 for this study" });
    }
    let n = p.mean_motion_rad_s();
    let lam_rate = m.reel_rate_m_s / (p.l_ref_m * n);
    let model = RigidTetherReelRate::new(p).expect("validated by the manoeuvre's constructor");
    let tension = RigidTether::new(p, LengthInput::ReelAcceleration).expect("valid parameters");
    let u = Vector3::new(lam_rate, 0.0, 0.0);
    let i = &m.init;
    let x0 = SVector::<f64, 5>::new(i.theta, i.theta_dot / n, i.phi, i.phi_dot / n, i.length / p.l_ref_m);
    let f = |nu: f64, x: &SVector<f64, 5>| model.f(nu, x, &u);
    let mut ode = Dp54::new(0.0, x0, Dp54Settings { rtol: 1e-11, atol: 1e-12, ..Default::default() })?;
    let mut track = Track::default();
    for k in 0..=m.samples() {
        let nu = n * m.time(k);
        ode.integrate_to(&f, nu, &mut [])?;
        let x = ode.y();
        let x6 = SVector::<f64, 6>::new(x[0], x[1], x[2], x[3], x[4], lam_rate);
        track.push(x[0], x[2], x[4], tension.tension_for(nu, &x6, 0.0) * p.tension_scale_n());
    }
    Ok(track)
}

/// What one multibody run did besides its track.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RunInfo {
    /// Beads at the start and at the end.
    pub beads: (usize, usize),
    /// Right-hand-side evaluations.
    pub evaluations: usize,
}

/// The multibody model's track for the manoeuvre with `settings` (its mode must be reel rate).
///
/// # Errors
/// Invalid settings (as [`MultibodyError::InvalidInput`]) or a failed advance.
pub fn multibody_track(
    m: &Manoeuvre,
    settings: &MultibodySettings,
) -> Result<(Track, RunInfo), MultibodyError> {
    let cmd = ReelCommand::ReelRate(m.reel_rate_m_s);
    let mut mb = Multibody::new(&m.params, settings, &m.init, cmd)
        .map_err(|_| MultibodyError::InvalidInput("invalid parameters, settings or initial state"))?;
    let beads0 = mb.beads();
    let mut track = Track::default();
    let lr = m.params.l_ref_m;
    for k in 0..=m.samples() {
        mb.advance(m.time(k), cmd)?;
        let (th, ph, l) = mb.libration();
        track.push(th, ph, l / lr, mb.segment_tensions()[0]);
    }
    Ok((track, RunInfo { beads: (beads0, mb.beads()), evaluations: mb.stats().evaluations }))
}

/// Largest differences between two tracks of the same manoeuvre.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Differences {
    /// max |Δθ| (rad).
    pub theta: f64,
    /// max |Δφ| (rad).
    pub phi: f64,
    /// max |ΔΛ|.
    pub lambda: f64,
    /// max over samples of |ΔT̄| / T̄_ref, T̄ the filtered tension ([`Track::tension_filtered`]
    /// over [`Manoeuvre::tension_window_s`]; `b` the reference).
    pub tension_rel: f64,
    /// max over samples of |ΔT| / T_ref, unfiltered (includes the axial oscillation).
    pub tension_raw_rel: f64,
}

/// The differences of track `a` from the reference track `b` (same manoeuvre, same samples).
pub fn differences(m: &Manoeuvre, a: &Track, b: &Track) -> Differences {
    let maxdiff = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
    let rel = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(p, q)| ((p - q) / q).abs()).fold(0.0, f64::max);
    let w = m.window();
    Differences {
        theta: maxdiff(&a.theta, &b.theta),
        phi: maxdiff(&a.phi, &b.phi),
        lambda: maxdiff(&a.lambda, &b.lambda),
        tension_rel: rel(&a.tension_filtered(w), &b.tension_filtered(w)),
        tension_raw_rel: rel(&a.tension, &b.tension),
    }
}

/// Least-squares slope of log e against log h: the observed order p of e ≈ C hᵖ.
/// Returns NaN for fewer than two points or a non-positive value.
pub fn observed_order(h: &[f64], e: &[f64]) -> f64 {
    if h.len() < 2 || h.len() != e.len() || h.iter().chain(e).any(|v| !(*v > 0.0)) {
        return f64::NAN;
    }
    let (x, y): (Vec<f64>, Vec<f64>) = h.iter().zip(e).map(|(a, b)| (a.ln(), b.ln())).unzip();
    let k = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / k, y.iter().sum::<f64>() / k);
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// The elastic prediction of max |ΔΛ| from a rigid track: the chord is the unstretched length
/// stretched by the static strain ε = T/EA, and starts equal to the rigid Λ, so
/// ΔΛ(t) ≈ ε(t) Λ(t) − ε(0) Λ(0) (first order in 1/EA).
pub fn stretch_prediction(rigid: &Track, ea_n: f64) -> f64 {
    let s0 = rigid.tension[0] * rigid.lambda[0];
    rigid.tension.iter().zip(&rigid.lambda).map(|(t, l)| (t * l - s0).abs()).fold(0.0, f64::max) / ea_n
}

/// The lumping prediction of the relative deployer-tension difference for segment length
/// `segment_length_m` (m): each bead sits at the mother-side end of its segment's material, so
/// the first mass moment beyond the deployer, which the tension holds against the gravity
/// gradient, is short by ≈ ρ l ℓ/2 out of ≈ m2 l: ΔT/T ≈ ρ ℓ / (2 m2) (first order in ℓ).
pub fn lumping_tension_prediction(params: &TetherParams, segment_length_m: f64) -> f64 {
    params.tether_density_kg_per_m * segment_length_m / (2.0 * params.sub_mass_kg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn observed_order_of_a_power_law_is_its_exponent() {
        let h = [4.0, 2.0, 1.0, 0.5];
        let e: Vec<f64> = h.iter().map(|x: &f64| 3.0 * x.powf(1.7)).collect();
        assert!((observed_order(&h, &e) - 1.7).abs() < 1e-12);
        assert!(observed_order(&h[..1], &e[..1]).is_nan());
        assert!(observed_order(&h, &[1.0, 0.0, 1.0, 1.0]).is_nan());
    }

    /// The filter keeps a linear trend (shifted by its half-width) and passes at most
    /// (P/(πW))² of an oscillation of period P: the bound the tension comparison relies on.
    #[test]
    fn triangular_filter_keeps_trends_and_suppresses_oscillations_as_claimed() {
        let (dt, w) = (0.5, 200usize);
        for period in [10.0, 37.0, 60.0] {
            let x: Vec<f64> = (0..5000)
                .map(|k| {
                    let t = k as f64 * dt;
                    2.0 + 1e-3 * t + (2.0 * std::f64::consts::PI * t / period).sin()
                })
                .collect();
            let track = Track { tension: x.clone(), ..Default::default() };
            let y = track.tension_filtered(w);
            assert_eq!(y.len(), x.len() - 2 * (w - 1));
            let bound = (period / (std::f64::consts::PI * w as f64 * dt)).powi(2);
            let worst = y
                .iter()
                .enumerate()
                .map(|(j, v)| (v - (2.0 + 1e-3 * (j + w - 1) as f64 * dt)).abs())
                .fold(0.0, f64::max);
            assert!(worst <= bound, "period {period}: residual {worst:.3e} above {bound:.3e}");
        }
    }
}
