//! The user-facing [`LglSolver`] (cold, guessed and warm-started solves, horizon and initial
//! state updates) and its [`LglSolution`] (nodal values and their interpolating polynomials).

use super::{LglSettings, LglTranscription};
use crate::ocp::OcpError;
use crate::ocp::problem::{Ocp, OcpCost, ParametricDynamics, PathConstraints};
use crate::ocp::sqp::{IterationStats, SqpReport, SqpSettings, SqpSolver, Status};
use nalgebra::SVector;
use std::time::Instant;

/// The solution of an LGL solve: nodal values, the final time and parameters, and the
/// solver's report.
#[derive(Clone, Debug)]
pub struct LglSolution<const NX: usize, const NU: usize, const NP: usize = 0> {
    /// How the SQP ended.
    pub status: Status,
    /// Objective J.
    pub cost: f64,
    /// SQP iterations.
    pub iterations: usize,
    /// Wall-clock solve time, in milliseconds.
    pub solve_ms: f64,
    /// The SQP's final residuals.
    pub report: SqpReport,
    /// Node times t_k (time units of the model).
    pub t: Vec<f64>,
    /// The final time (time units of the model): the optimal one when it is free, else the
    /// fixed one; equal to the last node time.
    pub tf: f64,
    /// The static parameters (optimal values; empty when `NP = 0`).
    pub p: SVector<f64, NP>,
    /// States at the nodes.
    pub x: Vec<SVector<f64, NX>>,
    /// Controls at the nodes.
    pub u: Vec<SVector<f64, NU>>,
    /// Per-iteration statistics.
    pub stats: Vec<IterationStats>,
    /// Multipliers of the dynamics equations (x_1..x_N node-major); empty after a real-time
    /// iteration with the Gauss–Newton Hessian, which estimates none (a warm start from such
    /// a solution estimates λ afresh).
    pub lambda: Vec<f64>,
    /// Multipliers of the general constraints (terminal, path, state bounds).
    pub mu: Vec<f64>,
    /// Multipliers of the bounds on w = (x_0, u_0..u_N, \[t_f\], p).
    pub nu: Vec<f64>,
    bary: Vec<f64>,
}

impl<const NX: usize, const NU: usize, const NP: usize> LglSolution<NX, NU, NP> {
    /// The largest KKT residual (primal, dual, complementarity).
    pub fn kkt(&self) -> f64 {
        self.report.kkt()
    }
    /// Largest |u| component over the nodes.
    pub fn max_abs_u(&self) -> f64 {
        self.u.iter().flat_map(|u| u.iter()).fold(0.0f64, |m, v| m.max(v.abs()))
    }
    /// The barycentric interpolation weights at time t into `v` (one per node; all zero when
    /// they cannot be formed): a node's unit vector at a node time.
    fn weights_into(&self, t: f64, v: &mut Vec<f64>) {
        let n = self.t.len();
        v.clear();
        if let Some(k) = self.t.iter().position(|&tk| tk == t) {
            v.resize(n, 0.0);
            v[k] = 1.0;
            return;
        }
        v.extend(self.t.iter().zip(&self.bary).map(|(tk, b)| b / (t - tk)));
        let s: f64 = v.iter().sum();
        if !s.is_finite() || s == 0.0 {
            v.iter_mut().for_each(|x| *x = 0.0);
            return;
        }
        // One division, then products (a warm start forms a set of weights per node).
        let inv = 1.0 / s;
        v.iter_mut().for_each(|x| *x *= inv);
    }
    /// The state and control polynomials at time t, with `buf` as the weights' workspace (one
    /// set of weights for both; the same arithmetic as [`state_at`](Self::state_at) and
    /// [`control_at`](Self::control_at)).
    fn interpolate_with(&self, t: f64, buf: &mut Vec<f64>) -> (SVector<f64, NX>, SVector<f64, NU>) {
        self.weights_into(t, buf);
        let x = self.x.iter().zip(buf.iter()).fold(SVector::zeros(), |acc, (x, w)| acc + x * *w);
        let u = self.u.iter().zip(buf.iter()).fold(SVector::zeros(), |acc, (u, w)| acc + u * *w);
        (x, u)
    }
    /// The state polynomial at time t (barycentric interpolation; t may be outside the
    /// horizon, where it extrapolates).
    pub fn state_at(&self, t: f64) -> SVector<f64, NX> {
        self.interpolate_with(t, &mut Vec::new()).0
    }
    /// The control polynomial at time t (barycentric interpolation).
    pub fn control_at(&self, t: f64) -> SVector<f64, NU> {
        self.interpolate_with(t, &mut Vec::new()).1
    }
}

/// The LGL pseudospectral solver: a transcription plus an SQP workspace, reusable for
/// repeated (warm-started) solves.
pub struct LglSolver<M, C, P, const NX: usize, const NU: usize, const NG: usize, const NP: usize = 0> {
    tr: LglTranscription<M, C, P, NX, NU, NG, NP>,
    sqp: SqpSolver,
    // Warm-start workspaces (interpolation weights, nodal states and controls): no
    // allocation per warm start.
    wbuf: Vec<f64>,
    xbuf: Vec<SVector<f64, NX>>,
    ubuf: Vec<SVector<f64, NU>>,
}

impl<M, C, P, const NX: usize, const NU: usize, const NG: usize, const NP: usize> std::fmt::Debug
    for LglSolver<M, C, P, NX, NU, NG, NP>
{
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LglSolver").field("tr", &self.tr).field("sqp", &self.sqp).finish()
    }
}

impl<M, C, P, const NX: usize, const NU: usize, const NG: usize, const NP: usize>
    LglSolver<M, C, P, NX, NU, NG, NP>
where
    M: ParametricDynamics<NX, NU, NP>,
    C: OcpCost<NX, NU, NP>,
    P: PathConstraints<NX, NU, NG, NP>,
{
    /// Transcribe `ocp` and allocate the solver.
    ///
    /// # Errors
    /// Invalid settings or problem data.
    pub fn new(
        ocp: Ocp<M, C, P, NX, NU, NG, NP>,
        lgl: LglSettings,
        sqp: SqpSettings,
    ) -> Result<Self, OcpError> {
        let tr = LglTranscription::new(ocp, &lgl)?;
        let sqp = SqpSolver::new(&tr, sqp)?;
        Ok(Self { tr, sqp, wbuf: Vec::new(), xbuf: Vec::new(), ubuf: Vec::new() })
    }

    /// The transcription.
    pub fn transcription(&self) -> &LglTranscription<M, C, P, NX, NU, NG, NP> {
        &self.tr
    }

    /// Change the horizon (keeps the current primal values per node; multipliers are
    /// re-estimated on the next solve unless the horizon is changed back). With a free final
    /// time, `tf` is the guess for [`solve_cold`](Self::solve_cold) and
    /// [`solve_from`](Self::solve_from) (it must lie within the final-time bounds, and t0 below
    /// them); [`solve_warm`](Self::solve_warm) starts from the previous solution's tf instead.
    ///
    /// # Errors
    /// As [`LglTranscription::set_horizon`].
    pub fn set_horizon(&mut self, t0: f64, tf: f64) -> Result<(), OcpError> {
        self.tr.set_horizon(t0, tf)
    }

    /// Change the bounds of a free final time (both finite, t0 < lo < hi; the guess is clamped
    /// into them).
    ///
    /// # Errors
    /// As [`LglTranscription::set_final_time_bounds`]; [`OcpError::Dimension`] when lo = hi
    /// would fix a final time that was free (build a new solver for that).
    pub fn set_final_time_bounds(&mut self, lo: f64, hi: f64) -> Result<(), OcpError> {
        let (old, old_tf) = (self.tr.ocp.tf_bounds, self.tr.ocp.tf);
        self.tr.set_final_time_bounds(lo, hi)?;
        let r = self.sqp.refresh_bounds(&self.tr);
        if r.is_err() {
            self.tr.ocp.tf_bounds = old;
            self.tr.ocp.tf = old_tf;
        }
        r
    }

    /// Fix a new initial state.
    ///
    /// # Errors
    /// Non-finite values or a state outside the bounds.
    pub fn set_initial_state(&mut self, x0: &SVector<f64, NX>) -> Result<(), OcpError> {
        self.tr.set_initial_state(x0)?;
        self.sqp.refresh_bounds(&self.tr)
    }

    /// Fix the control at the first node to `u0` (clamped to the control bounds), or free it
    /// with `None` ([`LglTranscription::set_initial_control`]). Fixing a free control, or
    /// freeing a fixed one, changes the NLP's structure and rebuilds the SQP workspace (an
    /// allocation; its multipliers are reset); a new value for an already fixed control does
    /// not.
    ///
    /// # Errors
    /// A non-finite u0, or the SQP setup failing.
    pub fn set_initial_control(&mut self, u0: Option<&SVector<f64, NU>>) -> Result<(), OcpError> {
        let was_fixed = self.tr.initial_control().is_some();
        self.tr.set_initial_control(u0)?;
        if was_fixed == u0.is_some() {
            self.sqp.refresh_bounds(&self.tr)
        } else {
            self.sqp = SqpSolver::new(&self.tr, self.sqp.settings().clone())?;
            Ok(())
        }
    }

    /// Solve from the default guess: states linearly interpolated between the initial and the
    /// terminal conditions (midpoints of finite bounds, else the initial value), controls at
    /// the midpoint of their bounds or, with an infinite side, 0 clamped to the bounds; a free
    /// final time at the problem's guess `tf`, the parameters at their guess.
    ///
    /// # Errors
    /// As [`SqpSolver::solve`].
    pub fn solve_cold(&mut self) -> Result<LglSolution<NX, NU, NP>, OcpError> {
        let o = self.tr.ocp();
        let mid = |lo: f64, hi: f64, other: f64| {
            if lo.is_finite() && hi.is_finite() {
                0.5 * (lo + hi)
            } else if lo.is_finite() {
                lo.max(other)
            } else if hi.is_finite() {
                hi.min(other)
            } else {
                other
            }
        };
        let x0 = SVector::<f64, NX>::from_fn(|i, _| mid(o.x0_lo[i], o.x0_hi[i], 0.0));
        let xf = SVector::<f64, NX>::from_fn(|i, _| mid(o.xf_lo[i], o.xf_hi[i], x0[i]));
        let u = SVector::<f64, NU>::from_fn(|j, _| mid(o.u_lo[j], o.u_hi[j], 0.0));
        let (t0, tf) = (o.t0, o.tf);
        self.solve_from(|t| x0 + (xf - x0) * ((t - t0) / (tf - t0)), |_| u)
    }

    /// Solve from a guess given as functions of time on the guessed horizon (multipliers
    /// reset; a free final time at the problem's guess `tf`, the parameters at their guess).
    ///
    /// # Errors
    /// As [`SqpSolver::solve`].
    pub fn solve_from(
        &mut self,
        x: impl Fn(f64) -> SVector<f64, NX>,
        u: impl Fn(f64) -> SVector<f64, NU>,
    ) -> Result<LglSolution<NX, NU, NP>, OcpError> {
        self.tr.reset_guess();
        let xs: Vec<_> = self.tr.times().iter().map(|&t| x(t)).collect();
        let us: Vec<_> = self.tr.times().iter().map(|&t| u(t)).collect();
        self.tr.pack(&xs, &us, &mut self.sqp.y, &mut self.sqp.w);
        self.sqp.reset_duals();
        self.run()
    }

    /// Warm start from a previous solution: its final time (when free) and parameters
    /// (clamped to their bounds), primal values resampled at the resulting nodes by its
    /// interpolating polynomials, its multipliers μ, ν (and λ when the nodes are the same;
    /// else λ is re-estimated). Then solve.
    ///
    /// # Errors
    /// As [`SqpSolver::solve`].
    pub fn solve_warm(
        &mut self,
        prev: &LglSolution<NX, NU, NP>,
    ) -> Result<LglSolution<NX, NU, NP>, OcpError> {
        self.warm_start(prev, false);
        self.run()
    }

    /// As [`solve_warm`](Self::solve_warm), but nodes outside the previous solution's horizon
    /// take its first or last node values instead of its polynomials' extrapolation: the
    /// warm start of a receding horizon moved past the previous end (a degree-N polynomial
    /// extrapolated by a fraction δ of its half-interval grows like T_N(1 + δ) — about 240 for
    /// N = 24, δ = 0.033 — which a single real-time iteration would not undo).
    ///
    /// # Errors
    /// As [`SqpSolver::solve`].
    pub fn solve_warm_held(
        &mut self,
        prev: &LglSolution<NX, NU, NP>,
    ) -> Result<LglSolution<NX, NU, NP>, OcpError> {
        self.warm_start(prev, true);
        self.run()
    }

    /// Load the warm start from `prev` (see [`solve_warm`](Self::solve_warm)); with `hold`,
    /// times outside its horizon are clamped into it.
    fn warm_start(&mut self, prev: &LglSolution<NX, NU, NP>, hold: bool) {
        self.tr.set_guess(prev.tf, &prev.p);
        let same = prev.t.len() == self.tr.times().len()
            && prev.t.first() == self.tr.times().first()
            && prev.t.last() == self.tr.times().last();
        let (a, b) = (prev.t.first().copied().unwrap_or(0.0), prev.t.last().copied().unwrap_or(0.0));
        let at = |t: f64| if hold && a <= b { t.clamp(a, b) } else { t };
        self.xbuf.clear();
        self.ubuf.clear();
        for &t in self.tr.times() {
            let (x, u) = prev.interpolate_with(at(t), &mut self.wbuf);
            self.xbuf.push(x);
            self.ubuf.push(u);
        }
        self.tr.pack(&self.xbuf, &self.ubuf, &mut self.sqp.y, &mut self.sqp.w);
        // Multipliers from the previous solution: μ and ν always (same structure); λ as well
        // when the nodes did not move, else re-estimated on the first iteration.
        if prev.mu.len() == self.sqp.mu.len() && prev.nu.len() == self.sqp.nu.len() {
            self.sqp.mu.copy_from_slice(&prev.mu);
            self.sqp.nu.copy_from_slice(&prev.nu);
        }
        if same && prev.lambda.len() == self.sqp.lambda.len() {
            self.sqp.lambda.copy_from_slice(&prev.lambda);
            self.sqp.keep_duals();
        } else {
            self.sqp.reset_lambda();
        }
    }

    /// Real-time iteration, preparation phase: warm start from `prev` as
    /// [`solve_warm_held`](Self::solve_warm_held) on the current horizon, with the initial
    /// state set to its expected value, then linearise, condense and build the reduced Hessian
    /// ([`SqpSolver::rti_prepare`]). `false`: the linearisation is unusable (no feedback
    /// pending).
    ///
    /// # Errors
    /// As [`SqpSolver::rti_prepare`].
    pub fn rti_prepare(&mut self, prev: &LglSolution<NX, NU, NP>) -> Result<bool, OcpError> {
        self.warm_start(prev, true);
        self.sqp.rti_prepare(&mut self.tr)
    }

    /// Real-time iteration, feedback phase: fix the measured initial state `x0` and take the
    /// prepared iteration's full step ([`SqpSolver::rti_feedback`]); the solution's `solve_ms`
    /// is the feedback time alone.
    ///
    /// # Errors
    /// No prepared iteration, a bad `x0` (as [`set_initial_state`](Self::set_initial_state)),
    /// or non-finite values at the new point.
    pub fn rti_feedback(&mut self, x0: &SVector<f64, NX>) -> Result<LglSolution<NX, NU, NP>, OcpError> {
        let start = Instant::now();
        self.set_initial_state(x0)?;
        let report = self.sqp.rti_feedback(&mut self.tr)?;
        let solve_ms = start.elapsed().as_secs_f64() * 1e3;
        Ok(self.finish(report, solve_ms))
    }

    fn run(&mut self) -> Result<LglSolution<NX, NU, NP>, OcpError> {
        let start = Instant::now();
        let report = self.sqp.solve(&mut self.tr)?;
        let solve_ms = start.elapsed().as_secs_f64() * 1e3;
        Ok(self.finish(report, solve_ms))
    }

    /// The solution at the SQP's current point.
    fn finish(&mut self, report: SqpReport, solve_ms: f64) -> LglSolution<NX, NU, NP> {
        // Node times at the solution's final time; the parameters it found.
        self.tr.sync(&self.sqp.w);
        let p = self.tr.node_p(&self.sqp.w);
        self.tr.p_now = p;
        let (x, u) = self.tr.unpack(&self.sqp.y, &self.sqp.w);
        LglSolution {
            status: report.status,
            cost: report.cost,
            iterations: report.iterations,
            solve_ms,
            report,
            t: self.tr.times().to_vec(),
            tf: self.tr.final_time(),
            p,
            x,
            u,
            stats: self.sqp.stats.clone(),
            lambda: if self.sqp.lambda_estimated() { self.sqp.lambda.clone() } else { Vec::new() },
            mu: self.sqp.mu.clone(),
            nu: self.sqp.nu.clone(),
            bary: self.tr.lgl().bary_weights().to_vec(),
        }
    }
}
