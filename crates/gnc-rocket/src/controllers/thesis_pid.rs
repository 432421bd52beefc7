//! The thesis's hand-tuned PID benchmark, as its code ran it (facts read from the original's
//! `control_and_ai/pid.py`, `PID_Benchmark`, and the evaluation loop).
//!
//! On the thesis observation s = (dx, dy, ẋ_n, ż_n, θ, θ̇_n, c₊, c₋) three loops give the action
//! [main, side, nozzle rad] directly (no clipping: the environment clips):
//!
//! * main: e = −0.1 − dy + 0.1 dx, ė = −ż_n + 0.1 ẋ_n, F_E = PID(10, 0, 10)·(50|dx| + 1);
//! * side: e = −θ + 0.2 dx, ė = −θ̇_n + 0.2 ẋ_n, F_S = −PID(5, 0, 6);
//! * nozzle: e = θ, ė = θ̇_n, less 0.06·(dx, ẋ_n) when |dx| > 0.01 and dy < 0.5,
//!   ψ = PID(0.085, 0.001, 10.55);
//! * with both legs down, F_E = F_S = 0; the evaluation loop sends [0, 0, 0] once any leg touches.
//!
//! Each PID is k_p e + k_i a + k_d ė where the original's accumulator a is clamped by
//! `a = 3 if a + e > 3 else −3` (its lower branch tests `< 3` instead of `< −3`): a sits at ±3.
//! That quirk is kept, since it is what the thesis evaluated (k_i is 0 or 0.001).
//!
//! ```
//! use gnc_rocket::controllers::thesis_pid::ThesisPid;
//! let mut pid = ThesisPid::default();
//! // Falling fast above the deck centre, upright: full main engine, no side thrust.
//! let a = pid.act(&[0.0, 1.2, 0.0, -3.0, 0.0, 0.0, 0.0, 0.0]);
//! assert!(a[0] > 1.0 && a[1] == 0.0);
//! // A leg down: everything off.
//! assert_eq!(pid.act(&[0.0, 0.0, 0.0, -0.1, 0.0, 0.0, 1.0, 0.0]), [0.0; 3]);
//! ```

/// One loop of the original: gains and its ±3 accumulator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThesisLoop {
    /// Proportional gain.
    pub kp: f64,
    /// Integral gain (on the quirky accumulator).
    pub ki: f64,
    /// Derivative gain (on the given error rate).
    pub kd: f64,
    acc: f64,
}

impl ThesisLoop {
    /// A loop with these gains, accumulator at 0.
    pub fn new(kp: f64, ki: f64, kd: f64) -> Self {
        Self { kp, ki, kd, acc: 0.0 }
    }
    /// k_p e + k_i a + k_d ė after the original's accumulator update.
    pub fn output(&mut self, e: f64, de: f64) -> f64 {
        self.acc = if self.acc + e > 3.0 { 3.0 } else { -3.0 };
        self.kp * e + self.ki * self.acc + self.kd * de
    }
}

/// The thesis's PID benchmark (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThesisPid {
    /// Main engine loop (10, 0, 10).
    pub main: ThesisLoop,
    /// Side thruster loop (5, 0, 6).
    pub side: ThesisLoop,
    /// Nozzle loop (0.085, 0.001, 10.55).
    pub nozzle: ThesisLoop,
}

impl Default for ThesisPid {
    fn default() -> Self {
        Self {
            main: ThesisLoop::new(10.0, 0.0, 10.0),
            side: ThesisLoop::new(5.0, 0.0, 6.0),
            nozzle: ThesisLoop::new(0.085, 0.001, 10.55),
        }
    }
}

impl ThesisPid {
    /// The action for the thesis observation `s`, as the original's evaluation loop computes it
    /// ([0, 0, 0] once a leg touches).
    pub fn act(&mut self, s: &[f64; 8]) -> [f64; 3] {
        if s[6] != 0.0 || s[7] != 0.0 {
            return [0.0; 3];
        }
        let [dx, dy, vx, vy, th, om, ..] = *s;
        let fe = self.main.output(-0.1 - dy + 0.1 * dx, -vy + 0.1 * vx) * (dx.abs() * 50.0 + 1.0);
        let fs = -self.side.output(-th + 0.2 * dx, -om + 0.2 * vx);
        let (mut e, mut de) = (th, om);
        if dx.abs() > 0.01 && dy < 0.5 {
            e -= 0.06 * dx;
            de -= 0.06 * vx;
        }
        let psi = self.nozzle.output(e, de);
        [fe, fs, psi]
    }
}

impl super::LandingController for ThesisPid {
    fn name(&self) -> &'static str {
        "thesis-pid"
    }

    fn reset(&mut self, _input: &super::ControlInput) {
        *self = Self::default();
    }

    /// On the thesis observation, whatever the environment's observation mode.
    fn act(&mut self, input: &super::ControlInput) -> [f64; 3] {
        ThesisPid::act(self, &input.state_n)
    }
}
