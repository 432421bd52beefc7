//! The descent reference shared by the designed controllers: an exponential descent in height
//! with x converging to the target (spec §4, "a reference trajectory from an altitude profile so
//! the target is reachable within the horizon").
//!
//! With h_td the centre of mass's height above the deck when the feet touch (upright) and
//! δ = v_td·τ, the profile re-anchored at the current state (z₀, x₀) is, t seconds ahead,
//!
//! x_ref = x₀·e^{−t/τ_x},  ẋ_ref = −x_ref/τ_x,  H(t) = (k|x₀| + k_v|ẋ₀|)·e^{−t/τ_x},
//! h(t) = (z₀ − h_td + δ − H(0))·e^{−t/τ},  z_ref = h_td − δ + h(t) + H(t),
//! ż_ref = −h(t)/τ − H(t)/τ_x,  θ_ref = θ̇_ref = 0,
//!
//! so the reference reaches the touchdown height at the sink rate v_td and keeps the lateral
//! error shrinking with time constant τ_x; the hold H (k metres of height per metre of lateral
//! error, k_v per m/s of lateral speed) keeps the vehicle above the deck while it is far from
//! the target or still moving sideways, so the descent waits for the lateral move instead of
//! touching down beside the pad or sliding. The thesis's MPC used y_ref = 32·e^{−0.05 t} + 6
//! indexed by the current height; this one is anchored the same way (at the current state) but
//! ends at a chosen touchdown speed instead of hovering at 6 m.

use crate::world::RocketWorld;
use serde::{Deserialize, Serialize};

/// Parameters of the descent reference (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DescentProfile {
    /// Height time constant τ, s (> 0; default 1.8).
    pub time_constant_s: f64,
    /// Sink rate when the feet reach the deck, v_td, m/s (> 0; default 1).
    pub touchdown_sink_m_s: f64,
    /// Lateral time constant τ_x, s (> 0; default 1.5).
    pub lateral_time_constant_s: f64,
    /// Height held per metre of lateral error, k (≥ 0; default 2).
    pub lateral_hold: f64,
    /// Height held per m/s of lateral speed, k_v, s (≥ 0; default 2).
    pub lateral_speed_hold_s: f64,
}

impl Default for DescentProfile {
    fn default() -> Self {
        Self {
            time_constant_s: 1.8,
            touchdown_sink_m_s: 1.0,
            lateral_time_constant_s: 1.5,
            lateral_hold: 2.0,
            lateral_speed_hold_s: 2.0,
        }
    }
}

impl DescentProfile {
    /// Check the fields.
    ///
    /// # Errors
    /// The first field that is not a finite number > 0.
    pub fn validate(&self) -> Result<(), gnc::config::InvalidField> {
        for (k, v) in [
            ("time_constant_s", self.time_constant_s),
            ("touchdown_sink_m_s", self.touchdown_sink_m_s),
            ("lateral_time_constant_s", self.lateral_time_constant_s),
        ] {
            gnc::config::check(v.is_finite() && v > 0.0, k, v, "a number > 0")?;
        }
        let k = self.lateral_hold;
        gnc::config::check(k.is_finite() && k >= 0.0, "lateral_hold", k, "a number >= 0")?;
        let kv = self.lateral_speed_hold_s;
        gnc::config::check(kv.is_finite() && kv >= 0.0, "lateral_speed_hold_s", kv, "a number >= 0")
    }

    /// The reference [x, z, ẋ, ż, θ, θ̇] `t_s` seconds ahead of the state `s` (relative to the
    /// target), for a touchdown height `h_td_m` of the centre of mass above the deck.
    pub fn reference(&self, s: &[f64; 6], h_td_m: f64, t_s: f64) -> [f64; 6] {
        let (tau, tx) = (self.time_constant_s, self.lateral_time_constant_s);
        let delta = self.touchdown_sink_m_s * tau;
        let (h, hold, x) = self.parts(s, h_td_m, t_s);
        [x, h_td_m - delta + h + hold, -x / tx, -h / tau - hold / tx, 0.0, 0.0]
    }

    /// (h(t), H(t), x_ref(t)) of the module docs.
    fn parts(&self, s: &[f64; 6], h_td_m: f64, t_s: f64) -> (f64, f64, f64) {
        let (tau, tx) = (self.time_constant_s, self.lateral_time_constant_s);
        let delta = self.touchdown_sink_m_s * tau;
        let decay = (-t_s / tx).exp();
        let hold0 = self.lateral_hold * s[0].abs() + self.lateral_speed_hold_s * s[2].abs();
        let h = (s[1] - h_td_m + delta - hold0).max(0.0) * (-t_s / tau).exp();
        (h, hold0 * decay, s[0] * decay)
    }

    /// The reference's acceleration (ẍ_ref, z̈_ref) `t_s` seconds ahead of `s`, m/s².
    pub fn acceleration(&self, s: &[f64; 6], h_td_m: f64, t_s: f64) -> [f64; 2] {
        let (tau, tx) = (self.time_constant_s, self.lateral_time_constant_s);
        let (h, hold, x) = self.parts(s, h_td_m, t_s);
        [x / (tx * tx), h / (tau * tau) + hold / (tx * tx)]
    }
}

/// A lateral reference that starts at the state's position and speed (x₀, ẋ₀) and converges
/// critically damped with time constant τ_x: x_ref = (x₀ + (ẋ₀ + x₀/τ_x) t) e^{−t/τ_x}; returns
/// (x_ref, ẋ_ref, ẍ_ref) `t_s` seconds on (for a loop tracking a reference fixed at the start,
/// which the exponential's initial speed jump would kick).
pub fn lateral_from_rest_of_error(x0: f64, v0: f64, tau_x: f64, t_s: f64) -> (f64, f64, f64) {
    let (a, b) = (x0, v0 + x0 / tau_x);
    let e = (-t_s / tau_x).exp();
    let x = (a + b * t_s) * e;
    let v = (b - (a + b * t_s) / tau_x) * e;
    let acc = (-2.0 * b / tau_x + (a + b * t_s) / (tau_x * tau_x)) * e;
    (x, v, acc)
}

/// The centre of mass's height above the feet with the vehicle upright and the legs as they
/// are now (in flight: folded in on their stops), m — the height above the deck at touchdown.
pub fn touchdown_height_m(w: &RocketWorld) -> f64 {
    let s = w.vehicle_state();
    let (c, sn) = (s.theta.cos(), s.theta.sin());
    w.feet()
        .iter()
        .map(|f| {
            let (dx, dz) = (f[0] - s.x, f[1] - s.z);
            // The foot's offset in the body frame (rotated by −θ): its height below the CoM.
            -(-sn * dx + c * dz)
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smooth_lateral_reference_starts_at_the_state_and_is_consistent() {
        let (x, v, _) = lateral_from_rest_of_error(-6.6, -3.0, 1.5, 0.0);
        assert!((x + 6.6).abs() < 1e-12 && (v + 3.0).abs() < 1e-12);
        let e = 1e-6;
        for t in [0.3, 1.0, 4.0] {
            let (_, v, a) = lateral_from_rest_of_error(-6.6, -3.0, 1.5, t);
            let xp = lateral_from_rest_of_error(-6.6, -3.0, 1.5, t + e);
            let xm = lateral_from_rest_of_error(-6.6, -3.0, 1.5, t - e);
            assert!(((xp.0 - xm.0) / (2.0 * e) - v).abs() < 1e-6);
            assert!(((xp.1 - xm.1) / (2.0 * e) - a).abs() < 1e-6);
        }
        assert!(lateral_from_rest_of_error(-6.6, -3.0, 1.5, 30.0).0.abs() < 1e-6);
    }

    #[test]
    fn profile_reaches_the_touchdown_height_at_the_touchdown_sink_rate() {
        let p = DescentProfile { lateral_hold: 0.0, lateral_speed_hold_s: 0.0, ..DescentProfile::default() };
        let h_td = 3.0;
        let s = [4.0, 20.0, 0.0, -13.0, 0.0, 0.0];
        let r0 = p.reference(&s, h_td, 0.0);
        assert!((r0[1] - 20.0).abs() < 1e-12 && (r0[0] - 4.0).abs() < 1e-12);
        // Time to touchdown: τ ln((z₀ − h_td + δ)/δ).
        let delta = p.touchdown_sink_m_s * p.time_constant_s;
        let t_td = p.time_constant_s * ((20.0 - h_td + delta) / delta).ln();
        let r = p.reference(&s, h_td, t_td);
        assert!((r[1] - h_td).abs() < 1e-9 && (r[3] + p.touchdown_sink_m_s).abs() < 1e-9);
        // The reference is consistent: ż_ref is the derivative of z_ref.
        let e = 1e-6;
        let d = (p.reference(&s, h_td, 1.0 + e)[1] - p.reference(&s, h_td, 1.0 - e)[1]) / (2.0 * e);
        assert!((d - p.reference(&s, h_td, 1.0)[3]).abs() < 1e-6);
        let a = p.acceleration(&s, h_td, 1.0)[1];
        let dv = (p.reference(&s, h_td, 1.0 + e)[3] - p.reference(&s, h_td, 1.0 - e)[3]) / (2.0 * e);
        assert!((a - dv).abs() < 1e-6);
        // With the lateral holds: still consistent.
        let q = DescentProfile::default();
        let s = [4.0, 20.0, -2.5, -13.0, 0.0, 0.0];
        for t in [0.0, 0.7, 2.5] {
            let r = q.reference(&s, h_td, t);
            let d = (q.reference(&s, h_td, t + e)[1] - q.reference(&s, h_td, t - e)[1]) / (2.0 * e);
            assert!((d - r[3]).abs() < 1e-6, "ż_ref at {t}");
            let dv = (q.reference(&s, h_td, t + e)[3] - q.reference(&s, h_td, t - e)[3]) / (2.0 * e);
            assert!((q.acceleration(&s, h_td, t)[1] - dv).abs() < 1e-5, "z̈_ref at {t}");
            let dvx = (q.reference(&s, h_td, t + e)[2] - q.reference(&s, h_td, t - e)[2]) / (2.0 * e);
            assert!((q.acceleration(&s, h_td, t)[0] - dvx).abs() < 1e-6, "ẍ_ref at {t}");
        }
        assert!((q.reference(&s, h_td, 0.0)[1] - 20.0).abs() < 1e-12);
    }
}
