//! Time integration of ẏ = f(t, y): fixed-step RK4 and adaptive Dormand–Prince 5(4).
//!
//! Both work on any nalgebra column vector, fixed-size (`SVector`, stack, no allocation) or
//! dynamic (`DVector`, for models whose dimension changes, such as a multibody tether that
//! inserts beads). The Dormand–Prince integrator follows Hairer, Nørsett & Wanner,
//! *Solving ODEs I*, §II.4–5 (`DOPRI5`): FSAL, PI step-size control, the 4th-order continuous
//! extension for dense output, and event location on that dense output.
//!
//! ```
//! use gnc::integrate::{Dp54, Dp54Settings, Outcome};
//! use nalgebra::Vector2;
//! // Harmonic oscillator y'' = −y over one period.
//! let f = |_t: f64, y: &Vector2<f64>| Vector2::new(y[1], -y[0]);
//! let mut ode = Dp54::new(0.0, Vector2::new(1.0, 0.0), Dp54Settings { rtol: 1e-10, atol: 1e-12, ..Default::default() }).unwrap();
//! let out = ode.integrate_to(&f, 2.0 * std::f64::consts::PI, &mut []).unwrap();
//! assert_eq!(out, Outcome::Reached);
//! assert!((ode.y()[0] - 1.0).abs() < 1e-8);
//! ```

use nalgebra::{DefaultAllocator, Dim, OVector, allocator::Allocator};
use thiserror::Error;

/// Why an integration stopped without reaching its end.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum IntegrateError {
    /// The right-hand side returned a non-finite value.
    #[error("non-finite state derivative at t = {t}")]
    NonFinite {
        /// Time of the failing evaluation.
        t: f64,
    },
    /// The step size fell below `h_min`.
    #[error("step size {h:e} below minimum at t = {t} (stiff or singular problem)")]
    StepTooSmall {
        /// Time reached.
        t: f64,
        /// Step size that was rejected.
        h: f64,
    },
    /// More than `max_steps` steps were needed.
    #[error("more than {max_steps} steps needed (reached t = {t})")]
    TooManySteps {
        /// Time reached.
        t: f64,
        /// The limit.
        max_steps: usize,
    },
    /// Settings out of range.
    #[error("invalid integrator setting `{field}`: {reason}")]
    InvalidSettings {
        /// Field name.
        field: &'static str,
        /// What is accepted.
        reason: &'static str,
    },
}

/// One classic 4th-order Runge–Kutta step of size `h` from (t, y).
#[inline]
pub fn rk4_step<D: Dim>(
    f: &impl Fn(f64, &OVector<f64, D>) -> OVector<f64, D>,
    t: f64,
    y: &OVector<f64, D>,
    h: f64,
) -> OVector<f64, D>
where
    DefaultAllocator: Allocator<D>,
{
    let k1 = f(t, y);
    let k2 = f(t + 0.5 * h, &(y + &k1 * (0.5 * h)));
    let k3 = f(t + 0.5 * h, &(y + &k2 * (0.5 * h)));
    let k4 = f(t + h, &(y + &k3 * h));
    y + (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0)
}

/// Integrate with fixed RK4 steps from `t0` to `t1` using `n` equal steps.
pub fn rk4<D: Dim>(
    f: &impl Fn(f64, &OVector<f64, D>) -> OVector<f64, D>,
    t0: f64,
    y0: &OVector<f64, D>,
    t1: f64,
    n: usize,
) -> OVector<f64, D>
where
    DefaultAllocator: Allocator<D>,
{
    let n = n.max(1);
    let h = (t1 - t0) / n as f64;
    let mut y = y0.clone();
    for i in 0..n {
        y = rk4_step(f, t0 + i as f64 * h, &y, h);
    }
    y
}

/// Settings of [`Dp54`]. Defaults follow Hairer's `DOPRI5`.
#[derive(Clone, Debug, PartialEq)]
pub struct Dp54Settings {
    /// Relative tolerance (default 1e-8).
    pub rtol: f64,
    /// Absolute tolerance, in the state's units (default 1e-10).
    pub atol: f64,
    /// Initial step; `None` picks one by Hairer's heuristic (default `None`).
    pub h0: Option<f64>,
    /// Largest step allowed, in time units (default ∞).
    pub h_max: f64,
    /// Smallest step before giving up, in time units (default 1e-14·|t|, at least 1e-300).
    pub h_min: f64,
    /// Maximum number of steps per [`Dp54::integrate_to`] call (default 1 000 000).
    pub max_steps: usize,
    /// Safety factor of the step controller (default 0.9).
    pub safety: f64,
    /// PI controller exponent β (default 0.04; 0 gives the classic I controller).
    pub beta: f64,
    /// Event location tolerance on time (default 1e-12, relative to the step).
    pub event_tol: f64,
}

impl Default for Dp54Settings {
    fn default() -> Self {
        Self {
            rtol: 1e-8,
            atol: 1e-10,
            h0: None,
            h_max: f64::INFINITY,
            h_min: 0.0,
            max_steps: 1_000_000,
            safety: 0.9,
            beta: 0.04,
            event_tol: 1e-12,
        }
    }
}

impl Dp54Settings {
    /// Check every field's range.
    ///
    /// # Errors
    /// [`IntegrateError::InvalidSettings`] naming the first bad field.
    pub fn validate(&self) -> Result<(), IntegrateError> {
        let bad = |field, reason| Err(IntegrateError::InvalidSettings { field, reason });
        if !(self.rtol > 0.0 && self.rtol < 1.0) {
            return bad("rtol", "a number in (0, 1)");
        }
        if !(self.atol >= 0.0 && self.atol.is_finite()) {
            return bad("atol", "a finite number >= 0");
        }
        if !(self.h_max > 0.0) {
            return bad("h_max", "a number > 0");
        }
        if !(self.h_min >= 0.0 && self.h_min.is_finite()) {
            return bad("h_min", "a finite number >= 0");
        }
        if let Some(h) = self.h0
            && !(h.is_finite() && h != 0.0)
        {
            return bad("h0", "a finite non-zero number");
        }
        if !(self.safety > 0.0 && self.safety < 1.0) {
            return bad("safety", "a number in (0, 1)");
        }
        if !(0.0..0.2).contains(&self.beta) {
            return bad("beta", "a number in [0, 0.2)");
        }
        if !(self.event_tol > 0.0) {
            return bad("event_tol", "a number > 0");
        }
        Ok(())
    }
}

/// Counters of one integrator's work.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Stats {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub evaluations: usize,
    /// Events located.
    pub events: usize,
}

/// Which sign changes of an event function count.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// Negative to positive only.
    Rising,
    /// Positive to negative only.
    Falling,
    /// Either.
    Both,
}

/// A zero crossing g(t, y) = 0 to locate during integration; it stops the integration there.
pub struct Event<'a, D: Dim>
where
    DefaultAllocator: Allocator<D>,
{
    /// The event function.
    pub g: Box<dyn Fn(f64, &OVector<f64, D>) -> f64 + 'a>,
    /// Which crossings count.
    pub direction: Direction,
}

impl<'a, D: Dim> Event<'a, D>
where
    DefaultAllocator: Allocator<D>,
{
    /// An event on any sign change of `g`.
    pub fn new(g: impl Fn(f64, &OVector<f64, D>) -> f64 + 'a) -> Self {
        Self { g: Box::new(g), direction: Direction::Both }
    }
    /// Restrict to one crossing direction.
    #[must_use]
    pub fn direction(mut self, d: Direction) -> Self {
        self.direction = d;
        self
    }
}

/// How [`Dp54::integrate_to`] ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// The end time was reached.
    Reached,
    /// Event `index` fired at `t`; the integrator state is at the event.
    Event {
        /// Index into the events slice.
        index: usize,
        /// Located time.
        t: f64,
    },
}

// Dormand–Prince 5(4) tableau.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output (Hairer's CONTD5).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Adaptive Dormand–Prince 5(4) integrator with dense output and event location.
///
/// A stepping object: the user owns it, calls [`step`](Self::step) or
/// [`integrate_to`](Self::integrate_to), may read the dense output of the last step with
/// [`dense`](Self::dense), and may change the state between calls with [`reset`](Self::reset)
/// (for example after a discrete event such as inserting a tether bead).
pub struct Dp54<D: Dim>
where
    DefaultAllocator: Allocator<D>,
{
    settings: Dp54Settings,
    t: f64,
    y: OVector<f64, D>,
    /// f(t, y), FSAL; `None` until first use.
    k1: Option<OVector<f64, D>>,
    h: f64,
    facold: f64,
    stats: Stats,
    // Last accepted step [t_old, t] and its dense-output coefficients.
    t_old: f64,
    h_last: f64,
    rcont: Option<[OVector<f64, D>; 5]>,
}

impl<D: Dim> Dp54<D>
where
    DefaultAllocator: Allocator<D>,
{
    /// A new integrator at (t0, y0).
    ///
    /// # Errors
    /// Invalid settings.
    pub fn new(t0: f64, y0: OVector<f64, D>, settings: Dp54Settings) -> Result<Self, IntegrateError> {
        settings.validate()?;
        Ok(Self {
            h: settings.h0.unwrap_or(0.0),
            settings,
            t: t0,
            y: y0,
            k1: None,
            facold: 1e-4,
            stats: Stats::default(),
            t_old: t0,
            h_last: 0.0,
            rcont: None,
        })
    }

    /// Current time.
    pub fn t(&self) -> f64 {
        self.t
    }
    /// Current state.
    pub fn y(&self) -> &OVector<f64, D> {
        &self.y
    }
    /// Work counters so far.
    pub fn stats(&self) -> Stats {
        self.stats
    }
    /// The step size the controller proposes next.
    pub fn step_size(&self) -> f64 {
        self.h
    }
    /// The settings.
    pub fn settings(&self) -> &Dp54Settings {
        &self.settings
    }

    /// Restart from a new (t, y), e.g. after a discontinuity; keeps the step-size guess.
    pub fn reset(&mut self, t: f64, y: OVector<f64, D>) {
        self.t = t;
        self.y = y;
        self.k1 = None;
        self.rcont = None;
        self.facold = 1e-4;
    }

    /// The time interval covered by the last accepted step, if any.
    pub fn last_step(&self) -> Option<(f64, f64)> {
        self.rcont.as_ref().map(|_| (self.t_old, self.t_old + self.h_last))
    }

    /// Dense output inside the last accepted step (4th order, continuous); `None` outside it.
    pub fn dense(&self, t: f64) -> Option<OVector<f64, D>> {
        let rc = self.rcont.as_ref()?;
        let s = (t - self.t_old) / self.h_last;
        let tol = 1e-12;
        if !(-tol..=1.0 + tol).contains(&s) {
            return None;
        }
        Some(Self::contd5(rc, s))
    }

    fn contd5(rc: &[OVector<f64, D>; 5], s: f64) -> OVector<f64, D> {
        let s1 = 1.0 - s;
        &rc[0] + (&rc[1] + (&rc[2] + (&rc[3] + &rc[4] * s1) * s) * s1) * s
    }

    fn eval(
        &mut self,
        f: &impl Fn(f64, &OVector<f64, D>) -> OVector<f64, D>,
        t: f64,
        y: &OVector<f64, D>,
    ) -> Result<OVector<f64, D>, IntegrateError> {
        self.stats.evaluations += 1;
        let k = f(t, y);
        if k.iter().all(|v| v.is_finite()) { Ok(k) } else { Err(IntegrateError::NonFinite { t }) }
    }

    fn initial_step(
        &mut self,
        f: &impl Fn(f64, &OVector<f64, D>) -> OVector<f64, D>,
        dir: f64,
        k1: &OVector<f64, D>,
    ) -> Result<f64, IntegrateError> {
        // Hairer's HINIT.
        let (rtol, atol) = (self.settings.rtol, self.settings.atol);
        let n = self.y.len().max(1) as f64;
        let sc = self.y.map(|v| atol + rtol * v.abs());
        let d0 = (self.y.component_div(&sc).norm_squared() / n).sqrt();
        let d1 = (k1.component_div(&sc).norm_squared() / n).sqrt();
        let mut h0 = if d0 < 1e-10 || d1 < 1e-10 { 1e-6 } else { 0.01 * d0 / d1 };
        h0 = h0.min(self.settings.h_max);
        let y1 = &self.y + k1 * (dir * h0);
        let k2 = self.eval(f, self.t + dir * h0, &y1)?;
        let d2 = ((k2 - k1).component_div(&sc).norm_squared() / n).sqrt() / h0;
        let dm = d1.max(d2);
        let h1 = if dm <= 1e-15 { (h0 * 1e-3).max(1e-6) } else { (0.01 / dm).powf(0.2) };
        Ok((100.0 * h0).min(h1).min(self.settings.h_max))
    }

    /// Take one accepted step towards `t_end` (never past it). Returns the new time.
    ///
    /// # Errors
    /// A non-finite derivative, or a step size below the minimum.
    pub fn step(
        &mut self,
        f: &impl Fn(f64, &OVector<f64, D>) -> OVector<f64, D>,
        t_end: f64,
    ) -> Result<f64, IntegrateError> {
        let dir = if t_end >= self.t { 1.0 } else { -1.0 };
        let k1 = match self.k1.take() {
            Some(k) => k,
            None => {
                let t = self.t;
                let y = self.y.clone();
                self.eval(f, t, &y)?
            }
        };
        if self.h == 0.0 || self.h.signum() != dir {
            self.h = dir * self.initial_step(f, dir, &k1)?;
        }
        let (rtol, atol, safe, beta) =
            (self.settings.rtol, self.settings.atol, self.settings.safety, self.settings.beta);
        let expo1 = 0.2 - beta * 0.75;
        let (facc1, facc2) = (1.0 / 0.2, 1.0 / 10.0);
        let mut reject = false;
        loop {
            let mut h = self.h.abs().min(self.settings.h_max) * dir;
            let remaining = t_end - self.t;
            let last = h.abs() >= remaining.abs() * (1.0 - 1e-14);
            if last {
                h = remaining;
            }
            let h_min = self.settings.h_min.max(1e-14 * self.t.abs()).max(1e-300);
            if h.abs() < h_min {
                self.k1 = Some(k1);
                return Err(IntegrateError::StepTooSmall { t: self.t, h });
            }
            let t = self.t;
            let y = self.y.clone();
            let k2 = self.eval(f, t + C2 * h, &(&y + &k1 * (h * A21)))?;
            let k3 = self.eval(f, t + C3 * h, &(&y + (&k1 * A31 + &k2 * A32) * h))?;
            let k4 = self.eval(f, t + C4 * h, &(&y + (&k1 * A41 + &k2 * A42 + &k3 * A43) * h))?;
            let k5 = self.eval(f, t + C5 * h, &(&y + (&k1 * A51 + &k2 * A52 + &k3 * A53 + &k4 * A54) * h))?;
            let k6 =
                self.eval(f, t + h, &(&y + (&k1 * A61 + &k2 * A62 + &k3 * A63 + &k4 * A64 + &k5 * A65) * h))?;
            let y_new = &y + (&k1 * A71 + &k3 * A73 + &k4 * A74 + &k5 * A75 + &k6 * A76) * h;
            let k7 = self.eval(f, t + h, &y_new)?;
            let err_vec = (&k1 * E1 + &k3 * E3 + &k4 * E4 + &k5 * E5 + &k6 * E6 + &k7 * E7) * h;
            let n = y.len().max(1) as f64;
            let mut s = 0.0;
            for i in 0..y.len() {
                let sc = atol + rtol * y[i].abs().max(y_new[i].abs());
                s += (err_vec[i] / sc).powi(2);
            }
            let err = (s / n).sqrt();
            let fac11 = err.powf(expo1);
            if err <= 1.0 {
                let fac = (fac11 / self.facold.powf(beta) / safe).clamp(facc2, facc1);
                let mut h_next = h / fac;
                if reject {
                    h_next = if dir > 0.0 { h_next.min(h) } else { h_next.max(h) };
                }
                self.facold = err.max(1e-4);
                // Dense output coefficients.
                let r1 = &y_new - &y;
                let r2 = &k1 * h - &r1;
                let r3 = &r1 - &k7 * h - &r2;
                let r4 = (&k1 * D1 + &k3 * D3 + &k4 * D4 + &k5 * D5 + &k6 * D6 + &k7 * D7) * h;
                self.rcont = Some([y, r1, r2, r3, r4]);
                self.t_old = t;
                self.h_last = h;
                self.t = if last { t_end } else { t + h };
                self.y = y_new;
                self.k1 = Some(k7);
                self.stats.accepted += 1;
                // A step cut short to land on t_end says little about the natural step size.
                self.h = if last { dir * h_next.abs().max(self.h.abs()) } else { h_next };
                return Ok(self.t);
            }
            reject = true;
            self.stats.rejected += 1;
            self.h = h / facc1.min(fac11 / safe);
        }
    }

    /// Integrate to `t_end`, stopping early at the first event that fires.
    ///
    /// Events are checked on each accepted step by the sign of g at the step's ends and located
    /// on the dense output by the Illinois (modified regula falsi) method to
    /// `event_tol · |h|`; on an event the integrator's state is set to the located point, on the far
    /// side of the crossing, so calling again continues without reporting the same event twice.
    ///
    /// # Errors
    /// As [`step`](Self::step), plus [`IntegrateError::TooManySteps`].
    pub fn integrate_to(
        &mut self,
        f: &impl Fn(f64, &OVector<f64, D>) -> OVector<f64, D>,
        t_end: f64,
        events: &mut [Event<'_, D>],
    ) -> Result<Outcome, IntegrateError> {
        let mut g_prev: Vec<f64> = events.iter().map(|e| (e.g)(self.t, &self.y)).collect();
        let mut steps = 0usize;
        while self.t != t_end {
            if steps >= self.settings.max_steps {
                return Err(IntegrateError::TooManySteps { t: self.t, max_steps: self.settings.max_steps });
            }
            self.step(f, t_end)?;
            steps += 1;
            if events.is_empty() {
                continue;
            }
            // Earliest firing event in this step.
            let mut best: Option<(usize, f64)> = None;
            for (i, ev) in events.iter().enumerate() {
                let g1 = (ev.g)(self.t, &self.y);
                let g0 = g_prev[i];
                let fires = match ev.direction {
                    Direction::Rising => g0 < 0.0 && g1 >= 0.0,
                    Direction::Falling => g0 > 0.0 && g1 <= 0.0,
                    Direction::Both => (g0 < 0.0 && g1 >= 0.0) || (g0 > 0.0 && g1 <= 0.0),
                };
                if fires {
                    let te = self.locate(&*ev.g, g0, g1);
                    if best.is_none_or(|(_, tb)| (te - tb) * self.h_last < 0.0) {
                        best = Some((i, te));
                    }
                }
                g_prev[i] = g1;
            }
            if let Some((index, te)) = best {
                let ye = self.dense(te).expect("event time lies inside the last step");
                self.stats.events += 1;
                self.t = te;
                self.y = ye;
                self.k1 = None;
                return Ok(Outcome::Event { index, t: te });
            }
        }
        Ok(Outcome::Reached)
    }

    fn locate(&self, g: &dyn Fn(f64, &OVector<f64, D>) -> f64, g0: f64, g1: f64) -> f64 {
        let (mut a, mut b) = (self.t_old, self.t_old + self.h_last);
        let (mut fa, mut fb) = (g0, g1);
        if fb == 0.0 {
            return b;
        }
        let tol = self.settings.event_tol * self.h_last.abs().max(1e-300);
        let mut side = 0i8;
        for _ in 0..200 {
            let c = (a * fb - b * fa) / (fb - fa);
            let c = if c.is_finite() { c } else { 0.5 * (a + b) };
            let yc = self.dense(c).expect("inside step");
            let fc = g(c, &yc);
            if fc == 0.0 {
                return c;
            }
            if (fc > 0.0) == (fb > 0.0) {
                b = c;
                fb = fc;
                if side == 1 {
                    fa *= 0.5;
                }
                side = 1;
            } else {
                a = c;
                fa = fc;
                if side == -1 {
                    fb *= 0.5;
                }
                side = -1;
            }
            if (b - a).abs() <= tol {
                break;
            }
        }
        // The crossing lies in [a, b]; b is on the far side of the sign change.
        b
    }
}

/// Integrate to `t_end` with default-style settings, returning the final state and statistics.
///
/// # Errors
/// As [`Dp54::integrate_to`].
pub fn dp54<D: Dim>(
    f: &impl Fn(f64, &OVector<f64, D>) -> OVector<f64, D>,
    t0: f64,
    y0: OVector<f64, D>,
    t_end: f64,
    settings: Dp54Settings,
) -> Result<(OVector<f64, D>, Stats), IntegrateError>
where
    DefaultAllocator: Allocator<D>,
{
    let mut ode = Dp54::new(t0, y0, settings)?;
    ode.integrate_to(f, t_end, &mut [])?;
    Ok((ode.y, ode.stats))
}
