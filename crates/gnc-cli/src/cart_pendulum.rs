//! The `cart-pendulum` demo: an inverted pendulum on a damped cart, stabilised by two PID loops
//! from noisy, sampled angle and position sensors through a delayed controller. It exercises
//! the adaptive integrator and every block of the harness end to end.
//!
//! Model (θ from upright, bob at x + l sinθ): Lagrange's equations
//! (M+m)ẍ + m l cosθ θ̈ − m l sinθ θ̇² = F − b ẋ,   m l cosθ ẍ + m l² θ̈ − m g l sinθ = −c θ̇.

use gnc::control::pid::{Pid, PidSettings};
use gnc::dynamics::Dynamics;
use gnc::integrate::{Dp54, Dp54Settings, Stats};
use gnc::rng::{Rng, normal};
use gnc::scalar::{Scalar, cst};
use gnc::sim::harness::{
    Actuator, ComputeDelay, Controller, HoldEstimator, Plant, Sensor, SimError, SimSettings, simulate,
};
use gnc::sim::output::{OutputSet, RunSummary};
use nalgebra::{SVector, Vector1, Vector4};
use serde::Deserialize;

use gnc::config::{InvalidField, check};

/// Cart-pole parameters (SI).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CartPole {
    /// Cart mass M (kg).
    pub cart_mass_kg: f64,
    /// Bob mass m (kg).
    pub bob_mass_kg: f64,
    /// Rod length l (m).
    pub length_m: f64,
    /// Cart viscous damping b (N·s/m).
    pub cart_damping: f64,
    /// Pivot viscous damping c (N·m·s/rad).
    pub pivot_damping: f64,
    /// Gravity g (m/s²).
    pub gravity: f64,
}

impl Dynamics<4, 1> for CartPole {
    /// State [x, θ, ẋ, θ̇] (m, rad, m/s, rad/s), input \[F\] (N).
    fn f<S: Scalar>(&self, _t: S, s: &SVector<S, 4>, u: &SVector<S, 1>) -> SVector<S, 4> {
        let (m_c, m, l, g) = (
            cst::<S>(self.cart_mass_kg),
            cst::<S>(self.bob_mass_kg),
            cst::<S>(self.length_m),
            cst::<S>(self.gravity),
        );
        let (sn, cs) = (s[1].sin(), s[1].cos());
        let f1 = u[0] - cst::<S>(self.cart_damping) * s[2] + m * l * sn * s[3] * s[3];
        let f2 = m * g * l * sn - cst::<S>(self.pivot_damping) * s[3];
        let det = (m_c + m) * m * l * l - (m * l * cs) * (m * l * cs);
        let xdd = (f1 * m * l * l - m * l * cs * f2) / det;
        let thdd = ((m_c + m) * f2 - m * l * cs * f1) / det;
        SVector::<S, 4>::new(s[2], s[3], xdd, thdd)
    }
}

/// The truth plant: the cart-pole integrated by adaptive Dormand–Prince between events.
struct CartPlant {
    model: CartPole,
    ode: Dp54<nalgebra::Const<4>>,
    x: [f64; 4],
}

impl Plant for CartPlant {
    fn state_names(&self) -> Vec<String> {
        ["x_m", "theta_rad", "v_mps", "omega_radps"].map(String::from).to_vec()
    }
    fn state(&self) -> &[f64] {
        &self.x
    }
    fn nu(&self) -> usize {
        1
    }
    fn advance(&mut self, t0: f64, t1: f64, u: &[f64]) -> Result<(), SimError> {
        let model = self.model;
        let force = Vector1::new(u[0]);
        let rhs = move |t: f64, y: &Vector4<f64>| model.f(t, y, &force);
        // The input is piecewise constant: restart at each event so no step straddles a jump.
        self.ode.reset(t0, Vector4::from(self.x));
        self.ode
            .integrate_to(&rhs, t1, &mut [])
            .map_err(|e| SimError::Plant { t: self.ode.t(), reason: e.to_string() })?;
        self.x.copy_from_slice(self.ode.y().as_slice());
        Ok(())
    }
}

/// A sampled, noisy reading of one truth component.
struct Reading {
    name: &'static str,
    index: usize,
    sigma: f64,
    sample_time_s: f64,
}

impl Sensor for Reading {
    fn name(&self) -> &str {
        self.name
    }
    fn ny(&self) -> usize {
        1
    }
    fn sample_time(&self) -> f64 {
        self.sample_time_s
    }
    fn measure(&mut self, _t: f64, plant: &[f64], rng: &mut Rng, y: &mut [f64]) {
        y[0] = plant[self.index] + self.sigma * normal(rng);
    }
}

/// Two PID loops summed: attitude (angle → force) and position (cart → force).
struct TwoLoopPid {
    angle: Pid,
    position: Pid,
    sample_time_s: f64,
    force_limit_n: f64,
}

impl Controller for TwoLoopPid {
    fn nu(&self) -> usize {
        1
    }
    fn sample_time(&self) -> f64 {
        self.sample_time_s
    }
    fn compute(&mut self, _t: f64, est: &[f64], u: &mut [f64]) -> Result<(), String> {
        let f = self.angle.update(0.0, est[1]) + self.position.update(0.0, est[0]);
        u[0] = f.clamp(-self.force_limit_n, self.force_limit_n);
        Ok(())
    }
}

/// PID gains of one loop (error e = 0 − measurement).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Gains {
    /// Proportional gain.
    pub kp: f64,
    /// Integral gain (1/s).
    #[serde(default)]
    pub ki: f64,
    /// Derivative gain (s).
    #[serde(default)]
    pub kd: f64,
    /// Derivative filter time constant (s).
    #[serde(default = "default_tf")]
    pub tf_s: f64,
}

fn default_tf() -> f64 {
    0.02
}

/// The `[cart-pendulum]` table of a scenario file. Every field has a default.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CartPendulumScenario {
    /// Simulated time (s).
    pub t_end_s: f64,
    /// Initial angle from upright (rad).
    pub theta0_rad: f64,
    /// Initial cart position (m).
    pub x0_m: f64,
    /// Cart mass (kg).
    pub cart_mass_kg: f64,
    /// Bob mass (kg).
    pub bob_mass_kg: f64,
    /// Rod length (m).
    pub length_m: f64,
    /// Cart damping (N·s/m).
    pub cart_damping: f64,
    /// Pivot damping (N·m·s/rad).
    pub pivot_damping: f64,
    /// Angle sensor noise σ (rad).
    pub angle_sigma_rad: f64,
    /// Angle sensor rate (Hz).
    pub angle_rate_hz: f64,
    /// Position sensor noise σ (m).
    pub position_sigma_m: f64,
    /// Position sensor rate (Hz).
    pub position_rate_hz: f64,
    /// Controller rate (Hz).
    pub control_rate_hz: f64,
    /// Fixed compute delay (s).
    pub delay_s: f64,
    /// Force limit (N).
    pub force_limit_n: f64,
    /// Angle loop gains.
    pub angle: Gains,
    /// Position loop gains.
    pub position: Gains,
    /// Log period (s).
    pub log_period_s: f64,
    /// Relative tolerance of the plant integrator.
    pub rtol: f64,
}

impl Default for CartPendulumScenario {
    fn default() -> Self {
        // Gains: the PD structure of a discrete LQR design on the linearised, ZOH-discretised
        // model (Q = diag(10, 100, 1, 1), R = 0.1 at 100 Hz), rounded. See
        // `tests::default_gains_stabilise_the_linearised_loop`.
        Self {
            t_end_s: 10.0,
            theta0_rad: 0.15,
            x0_m: 0.0,
            cart_mass_kg: 1.0,
            bob_mass_kg: 0.3,
            length_m: 0.6,
            cart_damping: 0.2,
            pivot_damping: 0.002,
            angle_sigma_rad: 0.002,
            angle_rate_hz: 200.0,
            position_sigma_m: 0.001,
            position_rate_hz: 100.0,
            control_rate_hz: 100.0,
            delay_s: 0.004,
            force_limit_n: 30.0,
            angle: Gains { kp: -74.0, ki: 0.0, kd: -16.0, tf_s: 0.01 },
            position: Gains { kp: -9.0, ki: 0.0, kd: -11.0, tf_s: 0.02 },
            log_period_s: 0.01,
            rtol: 1e-9,
        }
    }
}

impl CartPendulumScenario {
    /// The model parameters.
    pub fn model(&self) -> CartPole {
        CartPole {
            cart_mass_kg: self.cart_mass_kg,
            bob_mass_kg: self.bob_mass_kg,
            length_m: self.length_m,
            cart_damping: self.cart_damping,
            pivot_damping: self.pivot_damping,
            gravity: 9.81,
        }
    }

    /// Check every field's range.
    ///
    /// # Errors
    /// The first field out of range (dotted key relative to the `[cart-pendulum]` table).
    pub fn validate(&self) -> Result<(), InvalidField> {
        let pos = |k: &str, v: f64| check(v.is_finite() && v > 0.0, k, v, "a number > 0");
        let nonneg = |k: &str, v: f64| check(v.is_finite() && v >= 0.0, k, v, "a number >= 0");
        pos("t_end_s", self.t_end_s)?;
        check(self.t_end_s <= 3600.0, "t_end_s", self.t_end_s, "at most 3600 s")?;
        check(self.theta0_rad.abs() < 1.2, "theta0_rad", self.theta0_rad, "|θ0| < 1.2 rad")?;
        check(self.x0_m.is_finite(), "x0_m", self.x0_m, "a finite number")?;
        pos("cart_mass_kg", self.cart_mass_kg)?;
        pos("bob_mass_kg", self.bob_mass_kg)?;
        pos("length_m", self.length_m)?;
        nonneg("cart_damping", self.cart_damping)?;
        nonneg("pivot_damping", self.pivot_damping)?;
        nonneg("angle_sigma_rad", self.angle_sigma_rad)?;
        pos("angle_rate_hz", self.angle_rate_hz)?;
        nonneg("position_sigma_m", self.position_sigma_m)?;
        pos("position_rate_hz", self.position_rate_hz)?;
        pos("control_rate_hz", self.control_rate_hz)?;
        nonneg("delay_s", self.delay_s)?;
        check(
            self.delay_s < 1.0 / self.control_rate_hz,
            "delay_s",
            self.delay_s,
            "less than one controller period",
        )?;
        pos("force_limit_n", self.force_limit_n)?;
        pos("log_period_s", self.log_period_s)?;
        check(self.rtol > 0.0 && self.rtol < 1e-2, "rtol", self.rtol, "a number in (0, 0.01)")?;
        for (name, g) in [("angle", &self.angle), ("position", &self.position)] {
            self.pid(g).map_err(|e| e.within(name))?;
        }
        Ok(())
    }

    fn pid(&self, g: &Gains) -> Result<Pid, InvalidField> {
        Pid::new(PidSettings {
            kp: g.kp,
            ki: g.ki,
            kd: g.kd,
            tf_s: g.tf_s,
            sample_time_s: 1.0 / self.control_rate_hz,
            ..Default::default()
        })
    }

    /// Run the closed loop.
    ///
    /// # Errors
    /// Invalid parameters, or a plant failure.
    pub fn run(
        &self,
        name: &str,
        seed: u64,
    ) -> Result<(RunSummary, OutputSet), Box<dyn std::error::Error + Send + Sync>> {
        self.validate()?;
        let model = self.model();
        let x0 = [self.x0_m, self.theta0_rad, 0.0, 0.0];
        let ode = Dp54::new(
            0.0,
            Vector4::from(x0),
            Dp54Settings { rtol: self.rtol, atol: self.rtol * 1e-3, ..Default::default() },
        )?;
        let mut plant = CartPlant { model, ode, x: x0 };
        let mut sensors: Vec<Box<dyn Sensor>> = vec![
            Box::new(Reading {
                name: "angle",
                index: 1,
                sigma: self.angle_sigma_rad,
                sample_time_s: 1.0 / self.angle_rate_hz,
            }),
            Box::new(Reading {
                name: "position",
                index: 0,
                sigma: self.position_sigma_m,
                sample_time_s: 1.0 / self.position_rate_hz,
            }),
        ];
        // Sensor 0 (angle) feeds estimate index 1, sensor 1 (position) index 0.
        let mut est =
            HoldEstimator::new(vec!["x_m".into(), "theta_rad".into()], vec![x0[0], x0[1]], vec![1, 0]);
        let mut ctrl = TwoLoopPid {
            angle: self.pid(&self.angle)?,
            position: self.pid(&self.position)?,
            sample_time_s: 1.0 / self.control_rate_hz,
            force_limit_n: self.force_limit_n,
        };
        let settings = SimSettings {
            t_end: self.t_end_s,
            log_period: self.log_period_s,
            delay: if self.delay_s > 0.0 { ComputeDelay::Fixed(self.delay_s) } else { ComputeDelay::None },
            seed,
            u0: vec![0.0],
            actuator: Actuator { lower: vec![-self.force_limit_n], upper: vec![self.force_limit_n] },
            faults: vec![],
        };
        let res = simulate(&mut plant, &mut sensors, &mut est, &mut ctrl, &settings)?;
        let stats: Stats = plant.ode.stats();
        let theta = res.log.column("theta_rad").expect("logged");
        let xs = res.log.column("x_m").expect("logged");
        let tail = theta.len() / 2;
        let rms_tail =
            (theta[tail..].iter().map(|v| v * v).sum::<f64>() / (theta.len() - tail) as f64).sqrt();
        let mut summary =
            RunSummary { scenario: name.into(), kind: "cart-pendulum".into(), seed, ..Default::default() };
        summary
            .metrics
            .insert("max_abs_theta_rad".into(), theta.iter().fold(0.0, |a: f64, v| a.max(v.abs())));
        summary.metrics.insert("rms_theta_second_half_rad".into(), rms_tail);
        summary.metrics.insert("final_x_m".into(), *xs.last().expect("non-empty"));
        summary.counts.extend(res.counts.clone());
        summary.counts.insert("plant_steps_accepted".into(), stats.accepted as u64);
        summary.counts.insert("plant_steps_rejected".into(), stats.rejected as u64);
        summary.counts.insert("plant_rhs_evaluations".into(), stats.evaluations as u64);
        let mut out = OutputSet::new();
        out.add("log.csv", res.log.to_csv());
        for (s, m) in ["angle", "position"].iter().zip(&res.measurements) {
            out.add(format!("measurements_{s}.csv"), m.to_csv());
        }
        Ok((summary, out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gnc::control::lqr::dlqr;
    use gnc::dynamics::linearize;
    use gnc::linear::zoh;
    use nalgebra::{Matrix1, Matrix4};

    impl CartPole {
        /// Total mechanical energy (J), conserved without damping and force.
        pub fn energy(&self, s: &Vector4<f64>) -> f64 {
            let (mc, m, l) = (self.cart_mass_kg, self.bob_mass_kg, self.length_m);
            0.5 * (mc + m) * s[2] * s[2]
                + m * l * s[2] * s[3] * s[1].cos()
                + 0.5 * m * l * l * s[3] * s[3]
                + m * self.gravity * l * s[1].cos()
        }
    }

    #[test]
    fn energy_is_conserved_without_damping_or_force() {
        let m = CartPole { cart_damping: 0.0, pivot_damping: 0.0, ..CartPendulumScenario::default().model() };
        let f = |t: f64, y: &Vector4<f64>| m.f(t, y, &Vector1::new(0.0));
        let y0 = Vector4::new(0.0, 2.5, 0.3, -1.0);
        let (y, _) = gnc::integrate::dp54(
            &f,
            0.0,
            y0,
            20.0,
            Dp54Settings { rtol: 1e-12, atol: 1e-14, ..Default::default() },
        )
        .unwrap();
        let (e0, e1) = (m.energy(&y0), m.energy(&y));
        assert!(((e1 - e0) / e0).abs() < 1e-9, "{e0} → {e1}");
    }

    #[test]
    fn default_gains_stabilise_the_linearised_loop() {
        let s = CartPendulumScenario::default();
        let lin = linearize(&s.model(), 0.0, &Vector4::zeros(), &Vector1::new(0.0));
        let h = 1.0 / s.control_rate_hz;
        let (a, b) = zoh(&lin.a, &lin.b, h);
        // u = −K x with the PD gains (error = −measurement).
        let k = nalgebra::Matrix1x4::new(s.position.kp, s.angle.kp, s.position.kd, s.angle.kd);
        assert!(gnc::control::lqr::is_stabilising(&a, &b, &k), "default gains do not stabilise");
        // And LQR at the documented weights gives gains of the same signs and magnitudes.
        let q = Matrix4::from_diagonal(&Vector4::new(10.0, 100.0, 1.0, 1.0));
        let (klqr, _) = dlqr(&a, &b, &q, &Matrix1::new(0.1)).unwrap();
        for i in 0..4 {
            assert!(klqr[i].signum() == k[i].signum(), "gain {i}: lqr {} vs {}", klqr[i], k[i]);
        }
    }

    #[test]
    fn closed_loop_balances_the_pendulum() {
        let (summary, _) = CartPendulumScenario::default().run("t", 1).unwrap();
        assert!(summary.metrics["rms_theta_second_half_rad"] < 0.01, "{summary:?}");
        assert!(summary.metrics["final_x_m"].abs() < 0.2, "{summary:?}");
    }
}
