//! The 24 benchmark cases of the thesis (spec §3) and a seeded generator of dispersed cases.
//!
//! Each case gives the initial [x/W, z/H, ẋ, ż, θ, θ̇] of the vehicle's centre of mass (positions
//! as fractions of the world, velocities in m/s, angles in rad) and an optional disturbance.
//! A run is capped at [`MAX_STEPS`] control steps.

use crate::env::{Disturbances, ForcePulse, InitialState, ResetOptions};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// The step cap of a benchmark run.
pub const MAX_STEPS: u64 = 1000;

/// One benchmark case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BenchmarkCase {
    /// Case number, 1-based as in the thesis (dispersed cases keep their base case's number).
    pub id: u32,
    /// Initial [x/W, z/H, ẋ, ż, θ, θ̇].
    pub initial: InitialState,
    /// Disturbances of the case.
    pub disturbances: Disturbances,
}

impl BenchmarkCase {
    /// The reset options that start this case.
    pub fn reset_options(&self) -> ResetOptions {
        ResetOptions {
            initial: Some(self.initial),
            disturbances: Some(self.disturbances.clone()),
            recorded: None,
        }
    }
}

/// The 24 cases of spec §3.
pub fn benchmark_cases() -> Vec<BenchmarkCase> {
    let d5 = 5f64.to_radians();
    let d10 = 10f64.to_radians();
    let base: [[f64; 6]; 18] = [
        [0.5, 1.0, 0.0, -15.0, 0.0, 0.0],
        [0.5, 1.0, 0.0, -15.0, d5, 0.0],
        [0.3, 1.0, 0.0, -15.0, 0.0, 0.0],
        [0.3, 1.0, 0.0, -15.0, d5, 0.0],
        [0.3, 1.0, 0.0, -15.0, -d5, 0.0],
        [0.5, 1.0, 3.0, -15.0, 0.0, 0.0],
        [0.5, 1.0, -3.0, -15.0, d5, 0.0],
        [0.3, 1.0, 3.0, -15.0, 0.0, 0.0],
        [0.3, 1.0, -3.0, -15.0, d5, 0.0],
        [0.3, 1.0, -3.0, -15.0, -d5, 0.0],
        [0.5, 1.0, 3.0, -19.0, 0.0, 0.0],
        [0.5, 1.0, -3.0, -19.0, d5, 0.0],
        [0.3, 1.0, 3.0, -19.0, 0.0, 0.0],
        [0.3, 1.0, -3.0, -19.0, d5, 0.0],
        [0.3, 1.0, -3.0, -19.0, -d5, 0.0],
        [0.5, 1.0, 0.0, -15.0, d10, 0.0],
        [0.3, 1.0, 0.0, -15.0, d10, 0.0],
        [0.3, 1.0, 0.0, -15.0, -d10, 0.0],
    ];
    let extra = [base[0], base[1], [0.5, 1.0, 0.0, -15.0, -d5, 0.0]];
    let mut out: Vec<BenchmarkCase> = base
        .iter()
        .enumerate()
        .map(|(i, s)| BenchmarkCase {
            id: i as u32 + 1,
            initial: InitialState::from_fractions(*s),
            disturbances: Disturbances::default(),
        })
        .collect();
    for (k, s) in extra.iter().enumerate() {
        out.push(BenchmarkCase {
            id: 19 + k as u32,
            initial: InitialState::from_fractions(*s),
            // The thesis's evaluation applies the force after each step from the first on, so it
            // acts from the second world step.
            disturbances: Disturbances {
                constant_force_n: [12.0, 0.0],
                constant_force_from_s: 1.0 / 60.0,
                ..Disturbances::default()
            },
        });
    }
    for (k, s) in extra.iter().enumerate() {
        out.push(BenchmarkCase {
            id: 22 + k as u32,
            initial: InitialState::from_fractions(*s),
            // "At t = 1 s": the thesis's evaluation applies it after step 59, so it acts during
            // the 60th world step, the one that ends at t = 1 s.
            disturbances: Disturbances {
                pulses: vec![ForcePulse { time_s: 59.0 / 60.0, force_n: [2000.0, 0.0], steps: 1 }],
                ..Disturbances::default()
            },
        });
    }
    out
}

/// Half-widths of the uniform dispersion around a base case.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Dispersion {
    /// ± on x/W (default 0.05).
    pub x_frac: f64,
    /// ± on z/H (default 0.02).
    pub z_frac: f64,
    /// ± on ẋ, m/s (default 1).
    pub vx_m_s: f64,
    /// ± on ż, m/s (default 1).
    pub vz_m_s: f64,
    /// ± on θ, rad (default 2°).
    pub theta_rad: f64,
    /// ± on θ̇, rad/s (default 0.05).
    pub omega_rad_s: f64,
}

impl Default for Dispersion {
    fn default() -> Self {
        Self {
            x_frac: 0.05,
            z_frac: 0.02,
            vx_m_s: 1.0,
            vz_m_s: 1.0,
            theta_rad: 2f64.to_radians(),
            omega_rad_s: 0.05,
        }
    }
}

impl Dispersion {
    /// Check the half-widths (finite, ≥ 0).
    ///
    /// # Errors
    /// The first negative or non-finite field.
    pub fn validate(&self) -> Result<(), gnc::config::InvalidField> {
        for (k, v) in [
            ("x_frac", self.x_frac),
            ("z_frac", self.z_frac),
            ("vx_m_s", self.vx_m_s),
            ("vz_m_s", self.vz_m_s),
            ("theta_rad", self.theta_rad),
            ("omega_rad_s", self.omega_rad_s),
        ] {
            gnc::config::check(v.is_finite() && v >= 0.0, k, v, "a number >= 0")?;
        }
        Ok(())
    }
}

/// `n` dispersed cases: base cases taken in turn from [`benchmark_cases`], each initial state
/// perturbed uniformly within `d`, drawn from the stream "rocket.dispersion" of `seed`.
pub fn dispersed_cases(seed: u64, n: usize, d: &Dispersion) -> Vec<BenchmarkCase> {
    let base = benchmark_cases();
    let mut rng = gnc::rng::stream(seed, "rocket.dispersion");
    let mut u = |h: f64| if h > 0.0 { rng.random_range(-h..=h) } else { 0.0 };
    (0..n)
        .map(|k| {
            let mut c = base[k % base.len()].clone();
            let s = &mut c.initial;
            s.x_frac += u(d.x_frac);
            s.z_frac += u(d.z_frac);
            s.vx_m_s += u(d.vx_m_s);
            s.vz_m_s += u(d.vz_m_s);
            s.theta_rad += u(d.theta_rad);
            s.omega_rad_s += u(d.omega_rad_s);
            c
        })
        .collect()
}

/// `n` cases drawn over the thesis envelope (`gnc eval --cases dispersed:N:SEED`), from the
/// stream "rocket.envelope" of `seed`: x/W ∈ [0.25, 0.75], z/H ∈ [0.8, 1], ẋ ∈ [−4, 4] m/s,
/// ż ∈ [−20, −12] m/s, θ ∈ ±12°, θ̇ ∈ ±0.2 rad/s, a constant sideways force of up to ±20 N from
/// the second step and one sideways pulse of up to ±2000 N for one step at a time in
/// [0.5, 3] s. Case k is numbered k + 1 and depends only on (seed, k).
pub fn envelope_cases(seed: u64, n: usize) -> Vec<BenchmarkCase> {
    (0..n).map(|k| envelope_case("rocket.envelope", seed, k)).collect()
}

/// Training start `k` of a learning run with `seed`: drawn over the same envelope as
/// [`envelope_cases`] but from the stream "rocket.training.k", so no training start is an
/// evaluation case of any seed.
pub fn training_case(seed: u64, k: u64) -> BenchmarkCase {
    envelope_case("rocket.training", seed, k as usize)
}

/// Held-out start `k` of a learning run with `seed`, for choosing among its checkpoints: the
/// same envelope, the stream "rocket.validation.k" (disjoint from the training starts and from
/// every evaluation case).
pub fn validation_case(seed: u64, k: u64) -> BenchmarkCase {
    envelope_case("rocket.validation", seed, k as usize)
}

/// Case `k` of the envelope drawn from the stream "`stream`.k" of `seed`.
fn envelope_case(stream: &str, seed: u64, k: usize) -> BenchmarkCase {
    let mut rng = gnc::rng::stream(seed, &format!("{stream}.{k}"));
    let mut u = |a: f64, b: f64| rng.random_range(a..=b);
    let d12 = 12f64.to_radians();
    let s = [u(0.25, 0.75), u(0.8, 1.0), u(-4.0, 4.0), u(-20.0, -12.0), u(-d12, d12), u(-0.2, 0.2)];
    let side = u(-20.0, 20.0);
    let (pulse_t, pulse_f) = (u(0.5, 3.0), u(-2000.0, 2000.0));
    BenchmarkCase {
        id: k as u32 + 1,
        initial: InitialState::from_fractions(s),
        disturbances: Disturbances {
            constant_force_n: [side, 0.0],
            constant_force_from_s: 1.0 / 60.0,
            // On the 60 Hz step grid, as the thesis's pulse.
            pulses: vec![ForcePulse {
                time_s: (pulse_t * 60.0).round() / 60.0,
                force_n: [pulse_f, 0.0],
                steps: 1,
            }],
            ..Disturbances::default()
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn twenty_four_cases_as_in_the_spec() {
        let c = benchmark_cases();
        assert_eq!(c.len(), 24);
        assert_eq!(c.iter().map(|c| c.id).collect::<Vec<_>>(), (1..=24).collect::<Vec<_>>());
        assert_eq!(c[13].initial.to_fractions(), [0.3, 1.0, -3.0, -19.0, 5f64.to_radians(), 0.0]);
        assert_eq!(c[20].initial.theta_rad, -5f64.to_radians());
        assert_eq!(c[18].disturbances.constant_force_n, [12.0, 0.0]);
        assert_eq!(c[23].disturbances.pulses[0].force_n, [2000.0, 0.0]);
        assert_eq!(c[23].initial, c[20].initial);
        assert!(c[..18].iter().all(|c| c.disturbances == Disturbances::default()));
    }

    #[test]
    fn envelope_cases_are_seeded_bounded_and_prefix_stable() {
        let a = envelope_cases(3, 50);
        assert_eq!(a, envelope_cases(3, 50));
        assert_eq!(a[..10], envelope_cases(3, 10)[..]);
        assert_ne!(a, envelope_cases(4, 50));
        for c in &a {
            let f = c.initial.to_fractions();
            assert!((0.25..=0.75).contains(&f[0]) && (0.8..=1.0).contains(&f[1]));
            assert!(f[2].abs() <= 4.0 && (-20.0..=-12.0).contains(&f[3]));
            assert!(f[4].abs() <= 12f64.to_radians() + 1e-12 && f[5].abs() <= 0.2);
            assert!(c.disturbances.constant_force_n[0].abs() <= 20.0);
            assert!(c.disturbances.pulses[0].force_n[0].abs() <= 2000.0);
        }
    }

    #[test]
    fn dispersed_cases_are_seeded_and_bounded() {
        let d = Dispersion::default();
        let a = dispersed_cases(7, 48, &d);
        assert_eq!(a, dispersed_cases(7, 48, &d));
        assert_ne!(a, dispersed_cases(8, 48, &d));
        let base = benchmark_cases();
        for (k, c) in a.iter().enumerate() {
            let b = &base[k % 24];
            assert_eq!(c.id, b.id);
            assert!((c.initial.vx_m_s - b.initial.vx_m_s).abs() <= d.vx_m_s);
            assert!((c.initial.theta_rad - b.initial.theta_rad).abs() <= d.theta_rad);
        }
    }
}
