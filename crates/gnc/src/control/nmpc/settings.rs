//! Settings of the NMPC driver ([`NmpcSettings`]) and its choices as enums.

use super::NmpcError;
use nalgebra::SMatrix;

/// When a new plan is computed for, and from which state (seed section 5.3).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum UpdateStrategy {
    /// Latest information only (seed Fig. 3): at t_i the OCP is solved from the estimate
    /// x̂(t_i) with t₀ = t_i; the old plan stays applied during the compute delay Δt_i and the
    /// new one takes over at t_i + Δt_i, where the control may jump.
    LatestInformation,
    /// Prediction (seed Fig. 4, eqs 65–66; the default): at t_i the state at the next sample,
    /// x̂(t_{i+1}), is predicted by integrating the model under the plan being applied, the OCP
    /// is solved for t₀ = t_{i+1} with its first control fixed to the control applied at
    /// t_{i+1}, and the new plan takes over at t_{i+1}: the control stays continuous. The solve
    /// must finish within one sample time (else the result is discarded, an overrun).
    #[default]
    Prediction,
}

/// How far each update iterates the SQP.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum IterationMode {
    /// Iterate to convergence (the SQP's tolerances); a solve that does not converge is a
    /// failure and the last converged plan is kept (the default).
    #[default]
    FullConvergence,
    /// Real-time iteration (Diehl's RTI, acados' `SQP_RTI`): one SQP iteration per update from
    /// the previous plan shifted to the new horizon, in two phases
    /// ([`crate::ocp::LglSolver::rti_prepare`], [`crate::ocp::LglSolver::rti_feedback`]): the
    /// preparation (linearise, condense, reduced Hessian) runs right after an update, for the
    /// next one, at the initial state and first control the new plan expects there; the
    /// feedback, at the next update, takes in the measured or predicted state and the fixed
    /// first control, solves the QP and takes the full step. Only the feedback counts in the
    /// compute delay. Its result is used unless the iteration fails (a QP failure or
    /// non-finite values). The Hessian is [`crate::ocp::SqpSettings::rti_hessian`]'s:
    /// Gauss–Newton for a least-squares running cost by default.
    RealTimeIteration,
}

/// Where the horizon ends once the plan start has reached t_crit (seed §5.3.3).
///
/// Before t_crit every plan ends at the problem's fixed final time t_f. The seed then offers two
/// readings of "switch at t_crit": keep the mission's final time, with the terminal conditions
/// soft so that the shrinking problem stays well posed as t_f − t₀ → 0 (the seed's reason for
/// the soft switch: "the final time may be fixed by mission requirements, and hence as
/// t_f − t₀ → 0 the optimal control problem becomes more and more ill-posed"), or carry a
/// horizon of fixed length T = t_f − t_crit forward ("where stability is the main issue").
/// With T = t_f − t_crit the clamped horizon [start, min(start + T, t_f)] *is* the fixed final
/// time, so the default keeps t_f: a mission with a final time (the retrieval benchmark's
/// eqs 68–69 impose x(t_f) = x_f) reaches its target at t_f. The literal receding horizon
/// keeps the target T ahead of every plan, so the loop approaches it only asymptotically
/// (≈ 3T later for the retrieval benchmark): selectable for regulation tasks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum HorizonPolicy {
    /// The horizon end stays at t_f after t_crit (a shrinking horizon with the soft terminal
    /// penalty of eq 67); updates stop once the horizon is shorter than
    /// [`NmpcSettings::min_horizon`] and the last plan is played out to t_f (the default).
    #[default]
    FixedFinalTime,
    /// A receding horizon of fixed length T = t_f − t_crit: every plan from t_crit on ends at
    /// start + T, past t_f.
    Receding,
}

/// How the control between nodes is read from a plan.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Interpolation {
    /// Piecewise linear in time between the node values, held constant outside the plan's
    /// horizon: a time-indexed lookup table, as the seed's Simulink loop (the default).
    #[default]
    Linear,
    /// The plan's interpolating polynomial through the node values (barycentric form), held
    /// at the end values outside the horizon.
    Polynomial,
}

/// The compute delay Δt_i between starting an update and its plan being available.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ComputeDelay {
    /// A fixed delay in model time units (≥ 0).
    Fixed(f64),
    /// The measured wall-clock time of the solve, times `model_time_per_second` (the model's
    /// time units per second: 1 for an SI model, the orbital rate n in rad/s for a tether
    /// model in orbit-angle time).
    Measured {
        /// Model time units per wall-clock second (> 0).
        model_time_per_second: f64,
    },
}

impl Default for ComputeDelay {
    fn default() -> Self {
        ComputeDelay::Fixed(0.0)
    }
}

/// Settings of the [`Nmpc`](super::Nmpc) driver. Times are in the model's time units (seconds
/// for an SI model; the tether benchmark's are radians of orbit).
#[derive(Clone, Debug, PartialEq)]
pub struct NmpcSettings<const NX: usize> {
    /// Sample time between updates (default 1; > 0).
    pub sample_time: f64,
    /// Update strategy (default [`UpdateStrategy::Prediction`]).
    pub strategy: UpdateStrategy,
    /// Iteration mode (default [`IterationMode::FullConvergence`]).
    pub mode: IterationMode,
    /// t_crit: from this plan start time on, the terminal conditions are soft (eq 67) and the
    /// horizon follows [`horizon`](Self::horizon) (default +∞: never; must be below the
    /// problem's t_f when finite).
    pub t_crit: f64,
    /// n_crit: after this many consecutive failed solves the terminal conditions turn soft
    /// (default 3; ≥ 1).
    pub n_crit: usize,
    /// S of the soft terminal penalty (x(t_f) − x_f)ᵀ S (x(t_f) − x_f) on the components with
    /// an equality terminal condition (default 1e3·I; symmetric positive semidefinite, finite).
    pub terminal_weight: SMatrix<f64, NX, NX>,
    /// Control interpolation between nodes (default [`Interpolation::Linear`]).
    pub interpolation: Interpolation,
    /// Compute delay model (default [`ComputeDelay::Fixed`]`(0.0)`).
    pub compute_delay: ComputeDelay,
    /// RK4 steps per sample time of the state prediction (default 8; ≥ 1).
    pub prediction_steps: usize,
    /// Where the horizon ends after t_crit (default [`HorizonPolicy::FixedFinalTime`]).
    pub horizon: HorizonPolicy,
    /// Shortest horizon that is still solved (model time units, default 0; ≥ 0): with a
    /// shrinking horizon, an update whose horizon would be shorter keeps the plan in force
    /// (it runs to t_f) instead of re-solving a nearly degenerate problem.
    pub min_horizon: f64,
}

impl<const NX: usize> Default for NmpcSettings<NX> {
    fn default() -> Self {
        Self {
            sample_time: 1.0,
            strategy: UpdateStrategy::default(),
            mode: IterationMode::default(),
            t_crit: f64::INFINITY,
            n_crit: 3,
            terminal_weight: SMatrix::<f64, NX, NX>::identity() * 1e3,
            interpolation: Interpolation::default(),
            compute_delay: ComputeDelay::default(),
            prediction_steps: 8,
            horizon: HorizonPolicy::default(),
            min_horizon: 0.0,
        }
    }
}

impl<const NX: usize> NmpcSettings<NX> {
    /// Check every field's range.
    ///
    /// # Errors
    /// [`NmpcError::InvalidSettings`] naming the first bad field.
    pub fn validate(&self) -> Result<(), NmpcError> {
        let bad = |field: &'static str, reason: String| Err(NmpcError::InvalidSettings { field, reason });
        if !(self.sample_time.is_finite() && self.sample_time > 0.0) {
            return bad("sample_time", format!("must be finite and > 0, got {}", self.sample_time));
        }
        if self.t_crit.is_nan() {
            return bad("t_crit", "must be a number (+∞ for never)".into());
        }
        if self.n_crit == 0 {
            return bad("n_crit", "must be ≥ 1".into());
        }
        let s = &self.terminal_weight;
        if s.iter().any(|v| !v.is_finite()) || (s - s.transpose()).amax() > 1e-12 * s.amax().max(1.0) {
            return bad("terminal_weight", "must be finite and symmetric".into());
        }
        let sd = nalgebra::DMatrix::from_iterator(NX, NX, s.iter().copied());
        if sd.symmetric_eigenvalues().iter().any(|&e| e < -1e-12 * s.amax().max(1.0)) {
            return bad("terminal_weight", "must be positive semidefinite".into());
        }
        match self.compute_delay {
            ComputeDelay::Fixed(d) if !(d.is_finite() && d >= 0.0) => {
                return bad("compute_delay", format!("a fixed delay must be finite and ≥ 0, got {d}"));
            }
            ComputeDelay::Measured { model_time_per_second: r } if !(r.is_finite() && r > 0.0) => {
                return bad(
                    "compute_delay",
                    format!("model_time_per_second must be finite and > 0, got {r}"),
                );
            }
            _ => {}
        }
        if !(self.min_horizon.is_finite() && self.min_horizon >= 0.0) {
            return bad("min_horizon", format!("must be finite and ≥ 0, got {}", self.min_horizon));
        }
        if self.prediction_steps == 0 {
            return bad("prediction_steps", "must be ≥ 1".into());
        }
        Ok(())
    }
}
