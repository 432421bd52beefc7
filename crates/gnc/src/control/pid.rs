//! Discrete PID with a filtered derivative, anti-windup and output limits (Åström & Hägglund,
//! *Advanced PID Control*, §3.5 and §13).
//!
//! The continuous law is u = kp·e + ki∫e dt + kd·s/(T_f s + 1)·d, e = r − y, with d = −y
//! (derivative on measurement: no set-point kick) or d = e. At sample time h it is discretised as:
//!
//! - integral: forward Euler, I⁺ = I + ki·h·e (plus the anti-windup correction below), so the
//!   output at step k uses the errors up to k − 1 and the proportional term alone reacts at once;
//! - derivative filter: backward Euler ([`Discretisation::BackwardEuler`], default),
//!   D = T_f/(T_f + h)·D⁻ + kd/(T_f + h)·(d − d⁻), stable for every T_f ≥ 0; or Tustin
//!   ([`Discretisation::Tustin`]), D = (2T_f − h)/(2T_f + h)·D⁻ + 2kd/(2T_f + h)·(d − d⁻),
//!   which keeps the phase better but needs T_f > 0 (at T_f = 0 its pole sits at z = −1).
//!
//! The output v = kp·e + I + D is clamped to [u_min, u_max]. Anti-windup ([`AntiWindup`]):
//! back-calculation I⁺ += (h/T_t)(u − v) (T_t the tracking time constant), or clamping
//! (conditional integration: the integral is frozen while the output is saturated and the error
//! would drive it further into saturation), or none.
//!
//! ```
//! use gnc::control::pid::{Pid, PidSettings};
//! // First-order plant ẏ = −y + u under PI control reaches the set point.
//! let mut pid = Pid::new(PidSettings { kp: 2.0, ki: 1.0, sample_time_s: 0.01, ..Default::default() }).unwrap();
//! let mut y = 0.0;
//! for _ in 0..2000 { let u = pid.update(1.0, y); y += 0.01 * (-y + u); }
//! assert!((y - 1.0).abs() < 1e-3);
//! ```

use crate::config::{InvalidField, check};

/// Where the derivative acts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DerivativeOn {
    /// On −y: no derivative kick on set-point steps (default).
    Measurement,
    /// On e = r − y.
    Error,
}

/// How the integral is kept from winding up while the output saturates.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AntiWindup {
    /// No protection: the integral keeps integrating the error (for comparison).
    None,
    /// Back-calculation with tracking time constant T_t (s); `None` means √(T_i·T_d) or, without
    /// a derivative, T_i = kp/ki (the default choice of Åström & Hägglund). Inactive when
    /// ki = 0 (no integral to protect).
    BackCalculation {
        /// T_t in seconds, > 0, or `None` for the default.
        tt_s: Option<f64>,
    },
    /// Conditional integration: no integration while saturated in the direction of the error.
    Clamping,
}

/// How the derivative filter kd·s/(T_f s + 1) is discretised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Discretisation {
    /// s ≈ (1 − z⁻¹)/h (default; stable for every T_f ≥ 0).
    BackwardEuler,
    /// s ≈ (2/h)(1 − z⁻¹)/(1 + z⁻¹) (bilinear; needs T_f > 0).
    Tustin,
}

/// Settings of [`Pid`]; plain data with documented defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct PidSettings {
    /// Proportional gain (output units per error unit; default 1).
    pub kp: f64,
    /// Integral gain (output units per error unit and second; default 0).
    pub ki: f64,
    /// Derivative gain (output units per error unit per second, i.e. × s; default 0).
    pub kd: f64,
    /// Derivative filter time constant T_f (s, ≥ 0; default 0.01). The derivative's
    /// high-frequency gain is kd/T_f.
    pub tf_s: f64,
    /// Sample time h (s, > 0; default 0.01).
    pub sample_time_s: f64,
    /// Output lower limit (output units; default −∞).
    pub u_min: f64,
    /// Output upper limit (output units; default +∞).
    pub u_max: f64,
    /// Anti-windup scheme (default back-calculation with the default T_t).
    pub anti_windup: AntiWindup,
    /// Where the derivative acts (default on the measurement).
    pub derivative_on: DerivativeOn,
    /// Discretisation of the derivative filter (default backward Euler).
    pub discretisation: Discretisation,
}

impl Default for PidSettings {
    fn default() -> Self {
        Self {
            kp: 1.0,
            ki: 0.0,
            kd: 0.0,
            tf_s: 0.01,
            sample_time_s: 0.01,
            u_min: f64::NEG_INFINITY,
            u_max: f64::INFINITY,
            anti_windup: AntiWindup::BackCalculation { tt_s: None },
            derivative_on: DerivativeOn::Measurement,
            discretisation: Discretisation::BackwardEuler,
        }
    }
}

impl PidSettings {
    /// Check ranges.
    ///
    /// # Errors
    /// The first field out of range.
    pub fn validate(&self) -> Result<(), InvalidField> {
        check(self.kp.is_finite(), "kp", self.kp, "a finite number")?;
        check(self.ki.is_finite(), "ki", self.ki, "a finite number")?;
        check(self.kd.is_finite(), "kd", self.kd, "a finite number")?;
        check(self.tf_s.is_finite() && self.tf_s >= 0.0, "tf_s", self.tf_s, "a number >= 0")?;
        check(
            self.sample_time_s.is_finite() && self.sample_time_s > 0.0,
            "sample_time_s",
            self.sample_time_s,
            "a number > 0",
        )?;
        check(
            !(self.u_min > self.u_max) && !self.u_min.is_nan() && !self.u_max.is_nan(),
            "u_min",
            self.u_min,
            "u_min <= u_max",
        )?;
        if let AntiWindup::BackCalculation { tt_s: Some(tt) } = self.anti_windup {
            check(tt.is_finite() && tt > 0.0, "anti_windup.tt_s", tt, "a number > 0")?;
        }
        if self.discretisation == Discretisation::Tustin && self.kd != 0.0 {
            check(self.tf_s > 0.0, "tf_s", self.tf_s, "a number > 0 with the Tustin derivative")?;
        }
        Ok(())
    }
}

/// A discrete PID controller. Allocation-free; [`Pid::update`] once per sample.
#[derive(Clone, Debug)]
pub struct Pid {
    s: PidSettings,
    integral: f64,
    deriv: f64,
    prev: Option<f64>,
    /// 1/T_t for back-calculation, 0 otherwise.
    inv_tt: f64,
    /// D = alpha·D⁻ + beta·(d − d⁻).
    alpha: f64,
    beta: f64,
}

impl Pid {
    /// A controller at rest.
    ///
    /// # Errors
    /// Invalid settings.
    pub fn new(settings: PidSettings) -> Result<Self, InvalidField> {
        settings.validate()?;
        let inv_tt = match settings.anti_windup {
            // Without an integral term there is nothing to wind up: back-calculation would
            // otherwise build an integral out of the saturation error alone.
            _ if settings.ki == 0.0 => 0.0,
            AntiWindup::BackCalculation { tt_s: Some(tt) } => 1.0 / tt,
            AntiWindup::BackCalculation { tt_s: None } => {
                let ti = (settings.kp / settings.ki).abs().max(settings.sample_time_s);
                let td = (settings.kd / settings.kp.abs().max(1e-300)).abs();
                1.0 / if td > 0.0 { (ti * td).sqrt() } else { ti }
            }
            AntiWindup::None | AntiWindup::Clamping => 0.0,
        };
        let (h, tf, kd) = (settings.sample_time_s, settings.tf_s, settings.kd);
        let (alpha, beta) = match settings.discretisation {
            Discretisation::BackwardEuler => (tf / (tf + h), kd / (tf + h)),
            Discretisation::Tustin => ((2.0 * tf - h) / (2.0 * tf + h), 2.0 * kd / (2.0 * tf + h)),
        };
        Ok(Self { s: settings, integral: 0.0, deriv: 0.0, prev: None, inv_tt, alpha, beta })
    }
    /// The settings.
    pub fn settings(&self) -> &PidSettings {
        &self.s
    }
    /// Clear the integral and derivative memories.
    pub fn reset(&mut self) {
        self.integral = 0.0;
        self.deriv = 0.0;
        self.prev = None;
    }
    /// The integral term's current value (output units).
    pub fn integral(&self) -> f64 {
        self.integral
    }
    /// Set the integral term (output units), e.g. to start at a trim output without a bump.
    pub fn set_integral(&mut self, value: f64) {
        if value.is_finite() {
            self.integral = value;
        }
    }

    /// Change the output limits (output units; e.g. a thrust range that moves with the mass).
    /// A NaN or crossed pair is ignored.
    pub fn set_limits(&mut self, u_min: f64, u_max: f64) {
        if u_min <= u_max {
            self.s.u_min = u_min;
            self.s.u_max = u_max;
        }
    }

    /// One sample: set point `r`, measurement `y` (same units); returns the saturated output.
    /// The first call after [`Pid::new`] or [`Pid::reset`] has no derivative term (no previous
    /// sample to difference).
    pub fn update(&mut self, r: f64, y: f64) -> f64 {
        let h = self.s.sample_time_s;
        let e = r - y;
        let signal = match self.s.derivative_on {
            DerivativeOn::Measurement => -y,
            DerivativeOn::Error => e,
        };
        if let Some(prev) = self.prev {
            self.deriv = self.alpha * self.deriv + self.beta * (signal - prev);
        }
        self.prev = Some(signal);
        let v = self.s.kp * e + self.integral + self.deriv;
        let u = v.clamp(self.s.u_min, self.s.u_max);
        let di = self.s.ki * h * e;
        self.integral += match self.s.anti_windup {
            AntiWindup::None => di,
            AntiWindup::BackCalculation { .. } => di + h * self.inv_tt * (u - v),
            // Freeze only when integrating would push further into the active limit.
            AntiWindup::Clamping => {
                if (v > self.s.u_max && di > 0.0) || (v < self.s.u_min && di < 0.0) {
                    0.0
                } else {
                    di
                }
            }
        };
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anti_windup_bounds_the_integral_under_saturation() {
        let settings = PidSettings { kp: 1.0, ki: 5.0, u_min: -1.0, u_max: 1.0, ..Default::default() };
        let mut pid = Pid::new(settings).unwrap();
        // A huge, unreachable set point for 10 s: without back-calculation the integral would
        // grow to ki·e·t = 5·100·10 = 5000. With it, the fixed point of
        // I⁺ = I + h(ki·e + (u_sat − v)/T_t), v = kp·e + I, is I = u_sat − kp·e + T_t·ki·e,
        // with T_t = T_i = kp/ki = 0.2 s: I = 1 − 100 + 100 = 1.
        for _ in 0..1000 {
            assert_eq!(pid.update(100.0, 0.0), 1.0);
        }
        assert!((pid.integral() - 1.0).abs() < 1e-9, "integral {}", pid.integral());
    }

    /// Regression: a PD controller (ki = 0) in saturation used to grow an integral through the
    /// back-calculation term alone, and then never settled.
    #[test]
    fn saturated_pd_builds_no_integral() {
        let s = PidSettings {
            kp: 0.6,
            kd: 1.2,
            tf_s: 0.05,
            sample_time_s: 0.1,
            u_min: -1.0,
            u_max: 1.0,
            ..Default::default()
        };
        let mut pid = Pid::new(s).unwrap();
        let (mut x, mut v) = (10.0, 0.0);
        for _ in 0..400 {
            let u = pid.update(0.0, x);
            assert_eq!(pid.integral(), 0.0);
            (x, v) = (x + 0.1 * v + 0.005 * u, v + 0.1 * u);
        }
        assert!(x.abs() < 1e-9 && v.abs() < 1e-9, "x {x}, v {v}");
    }

    #[test]
    fn derivative_on_measurement_has_no_setpoint_kick() {
        let mut pid = Pid::new(PidSettings { kp: 0.0, kd: 1.0, ..Default::default() }).unwrap();
        pid.update(0.0, 0.0);
        assert_eq!(pid.update(10.0, 0.0), 0.0);
        // Ramp y = t: filtered derivative converges to −kd·ẏ = −1.
        let mut pid = Pid::new(PidSettings { kp: 0.0, kd: 1.0, ..Default::default() }).unwrap();
        let mut u = 0.0;
        for k in 0..500 {
            u = pid.update(0.0, k as f64 * 0.01);
        }
        assert!((u + 1.0).abs() < 1e-9, "{u}");
    }

    /// PI on the integrator ẏ = u, whose zero-order-hold discretisation y⁺ = y + h·u is exact.
    /// The sampled closed loop, state (y, I), is linear:
    /// y⁺ = (1 − h kp) y − … ; compared entry by entry with its matrix powers (exact), and with
    /// the continuous closed loop (kp s + ki)/(s² + kp s + ki), whose step response is
    /// y(t) = 1 − e^(−σt)(cos ω_d t − (σ/ω_d) sin ω_d t), σ = kp/2, within O(h).
    #[test]
    fn step_response_matches_the_analytic_closed_loop() {
        let (zeta, wn, h) = (0.5, 2.0, 1e-3);
        let (kp, ki) = (2.0 * zeta * wn, wn * wn);
        let mut pid = Pid::new(PidSettings {
            kp,
            ki,
            sample_time_s: h,
            anti_windup: AntiWindup::None,
            ..Default::default()
        })
        .unwrap();
        // Discrete closed loop: u = kp(1 − y) + I; y⁺ = y + h u; I⁺ = I + ki h (1 − y).
        let acl = nalgebra::Matrix2::new(1.0 - h * kp, h, -ki * h, 1.0);
        let bcl = nalgebra::Vector2::new(h * kp, ki * h);
        let mut xd = nalgebra::Vector2::<f64>::zeros();
        let (sigma, wd) = (kp / 2.0, wn * (1.0 - zeta * zeta).sqrt());
        let mut y = 0.0;
        let mut worst_cont: f64 = 0.0;
        for k in 0..5000 {
            let t = k as f64 * h;
            assert!((y - xd[0]).abs() < 1e-12, "step {k}: {y} vs {}", xd[0]);
            let yc = 1.0 - (-sigma * t).exp() * ((wd * t).cos() - sigma / wd * (wd * t).sin());
            worst_cont = worst_cont.max((y - yc).abs());
            let u = pid.update(1.0, y);
            y += h * u;
            xd = acl * xd + bcl;
        }
        // The sampled loop departs from the continuous one by O(h·(kp + ki·t)) ≈ a few h.
        assert!(worst_cont < 5.0 * h * (kp + 1.0), "continuous mismatch {worst_cont}");
    }

    /// Overshoot of a saturated PI loop on ẏ = u: without anti-windup the integral winds up
    /// during saturation and the output overshoots far; both schemes keep it small.
    #[test]
    fn anti_windup_limits_the_overshoot_after_saturation() {
        let overshoot = |aw: AntiWindup| {
            let s = PidSettings {
                kp: 2.0,
                ki: 4.0,
                u_min: -1.0,
                u_max: 1.0,
                sample_time_s: 1e-3,
                anti_windup: aw,
                ..Default::default()
            };
            let mut pid = Pid::new(s).unwrap();
            let (mut y, mut ymax) = (0.0f64, 0.0f64);
            // Step of 10: saturated for ≈ 10 s at u = 1.
            for _ in 0..40_000 {
                let u = pid.update(10.0, y);
                y += 1e-3 * u;
                ymax = ymax.max(y);
            }
            if aw != AntiWindup::None {
                assert!((y - 10.0).abs() < 1e-3, "{aw:?} does not settle: {y}");
            }
            ymax - 10.0
        };
        let none = overshoot(AntiWindup::None);
        let back = overshoot(AntiWindup::BackCalculation { tt_s: None });
        let clamp = overshoot(AntiWindup::Clamping);
        // Unsaturated, this loop (ζ = 0.5) overshoots 16 % of the step = 1.6; wound up, far more.
        assert!(none > 3.0, "no anti-windup overshoot {none}");
        assert!(back < 1.7 && clamp < 1.7, "back {back}, clamp {clamp}");
    }

    /// The derivative filter's gain and phase at two frequencies equal its discrete transfer
    /// function at z = e^(jωh) (to rounding), and approach the continuous kd·jω/(T_f jω + 1).
    #[test]
    fn derivative_filter_frequency_response() {
        use std::f64::consts::PI;
        let (kd, tf, h) = (0.5, 0.05, 0.01);
        for disc in [Discretisation::BackwardEuler, Discretisation::Tustin] {
            for period_samples in [200usize, 20] {
                let w = 2.0 * PI / (period_samples as f64 * h);
                let s = PidSettings {
                    kp: 0.0,
                    kd,
                    tf_s: tf,
                    sample_time_s: h,
                    derivative_on: DerivativeOn::Error,
                    discretisation: disc,
                    ..Default::default()
                };
                let mut pid = Pid::new(s).unwrap();
                // Settle (filter pole ≤ 0.84 per step), then project on sin/cos over whole periods.
                let settle = 2000;
                let mut ys = 0.0;
                let mut yc = 0.0;
                let count = 10 * period_samples;
                for k in 0..settle + count {
                    let th = w * k as f64 * h;
                    let u = pid.update(th.sin(), 0.0);
                    if k >= settle {
                        ys += u * th.sin();
                        yc += u * th.cos();
                    }
                }
                let (gs, gc) = (2.0 * ys / count as f64, 2.0 * yc / count as f64);
                let (gain, phase) = (gs.hypot(gc), gc.atan2(gs));
                // D(z) = beta (1 − z⁻¹)/(1 − alpha z⁻¹).
                let (alpha, beta) = match disc {
                    Discretisation::BackwardEuler => (tf / (tf + h), kd / (tf + h)),
                    Discretisation::Tustin => ((2.0 * tf - h) / (2.0 * tf + h), 2.0 * kd / (2.0 * tf + h)),
                };
                let zi = nalgebra::Complex::new((w * h).cos(), -(w * h).sin());
                let one = nalgebra::Complex::new(1.0, 0.0);
                let dz = (one - zi) * beta / (one - zi * alpha);
                assert!((gain - dz.norm()).abs() < 1e-9 * dz.norm(), "{disc:?} gain {gain} vs {}", dz.norm());
                assert!((phase - dz.arg()).abs() < 1e-9, "{disc:?} phase {phase} vs {}", dz.arg());
                let dc = nalgebra::Complex::new(0.0, kd * w) / nalgebra::Complex::new(1.0, tf * w);
                // Departure from the continuous filter: O(ωh) for backward Euler, O((ωh)²) Tustin.
                let wh = w * h;
                let tol = match disc {
                    Discretisation::BackwardEuler => wh,
                    Discretisation::Tustin => wh * wh,
                };
                assert!((dz - dc).norm() < tol * dc.norm(), "{disc:?} ω = {w}: {dz} vs {dc}");
            }
        }
    }

    #[test]
    fn bad_settings_are_refused() {
        assert_eq!(
            Pid::new(PidSettings { sample_time_s: 0.0, ..Default::default() }).unwrap_err().key,
            "sample_time_s"
        );
        assert_eq!(
            Pid::new(PidSettings { u_min: 1.0, u_max: 0.0, ..Default::default() }).unwrap_err().key,
            "u_min"
        );
        let tustin0 =
            PidSettings { kd: 1.0, tf_s: 0.0, discretisation: Discretisation::Tustin, ..Default::default() };
        assert_eq!(Pid::new(tustin0).unwrap_err().key, "tf_s");
        let tt = PidSettings {
            anti_windup: AntiWindup::BackCalculation { tt_s: Some(-1.0) },
            ..Default::default()
        };
        assert_eq!(Pid::new(tt).unwrap_err().key, "anti_windup.tt_s");
    }
}
