//! Discrete PID with a filtered derivative and anti-windup (Åström & Hägglund, *Advanced PID
//! Control*, §3.5 and §13).
//!
//! u = kp·e + I + D with e = r − y;
//! I⁺ = I + ki·h·e + (h/T_t)(u_sat − u)  (back-calculation; T_t the tracking time constant),
//! D = kd·s/(T_f s + 1) applied to −y (derivative on measurement, no set-point kick) or to e,
//! discretised by backward Euler: D⁺ = T_f/(T_f + h)·D − kd/(T_f + h)·(y⁺ − y).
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

/// Settings of [`Pid`]; plain data with documented defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct PidSettings {
    /// Proportional gain (output units per error unit; default 1).
    pub kp: f64,
    /// Integral gain (per second; default 0).
    pub ki: f64,
    /// Derivative gain (seconds; default 0).
    pub kd: f64,
    /// Derivative filter time constant T_f (s; default 0.1·h⁻¹-safe value 0.01).
    pub tf_s: f64,
    /// Sample time h (s; default 0.01).
    pub sample_time_s: f64,
    /// Output lower limit (default −∞).
    pub u_min: f64,
    /// Output upper limit (default +∞).
    pub u_max: f64,
    /// Back-calculation tracking time constant T_t (s); `None` means √(T_i·T_d) or, without a
    /// derivative, T_i (default `None`).
    pub tt_s: Option<f64>,
    /// Where the derivative acts (default on the measurement).
    pub derivative_on: DerivativeOn,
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
            tt_s: None,
            derivative_on: DerivativeOn::Measurement,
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
        if let Some(tt) = self.tt_s {
            check(tt.is_finite() && tt > 0.0, "tt_s", tt, "a number > 0")?;
        }
        Ok(())
    }
}

/// A discrete PID controller. Allocation-free; `update` once per sample.
#[derive(Clone, Debug)]
pub struct Pid {
    s: PidSettings,
    integral: f64,
    deriv: f64,
    prev: Option<f64>,
    tt: f64,
}

impl Pid {
    /// A controller at rest.
    ///
    /// # Errors
    /// Invalid settings.
    pub fn new(settings: PidSettings) -> Result<Self, InvalidField> {
        settings.validate()?;
        let tt = settings.tt_s.unwrap_or_else(|| {
            if settings.ki != 0.0 {
                let ti = (settings.kp / settings.ki).abs().max(settings.sample_time_s);
                let td = (settings.kd / settings.kp.abs().max(1e-300)).abs();
                if td > 0.0 { (ti * td).sqrt() } else { ti }
            } else {
                1.0
            }
        });
        Ok(Self { s: settings, integral: 0.0, deriv: 0.0, prev: None, tt })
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

    /// One sample: set point `r`, measurement `y`; returns the saturated output.
    pub fn update(&mut self, r: f64, y: f64) -> f64 {
        let h = self.s.sample_time_s;
        let e = r - y;
        let signal = match self.s.derivative_on {
            DerivativeOn::Measurement => -y,
            DerivativeOn::Error => e,
        };
        if let Some(prev) = self.prev {
            let tf = self.s.tf_s;
            self.deriv = tf / (tf + h) * self.deriv + self.s.kd / (tf + h) * (signal - prev);
        }
        self.prev = Some(signal);
        let v = self.s.kp * e + self.integral + self.deriv;
        let u = v.clamp(self.s.u_min, self.s.u_max);
        self.integral += self.s.ki * h * e + h / self.tt * (u - v);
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
    }
}
