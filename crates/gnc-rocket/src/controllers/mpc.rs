//! The landing MPC (spec §4): at each control step linearise the design model at the current
//! state and the last applied input, discretise (zero-order hold, the affine term included),
//! and solve the condensed QP of [`gnc::control::mpc_linear`] over the horizon:
//!
//! minimise Σ ‖x_k − r_k‖²_Q + ‖x_N − r_N‖²_P + Σ ‖u_k − u_hover‖²_R + Σ ‖Δu_k‖²_S + slack cost
//! subject to the preset's input bounds ([`Actuators::bounds`]), a soft tilt bound and the
//! terminal constraint x_N = r_N (or the penalty only, [`TerminalMode::Penalty`]),
//!
//! with r_k the descent reference ([`DescentProfile`]) re-anchored at the current state. The
//! inputs are scaled by their full ranges inside the QP (F₁, F_S1, the gimbal limit), so the
//! Hessian is well conditioned.
//!
//! The Jacobians change slowly (mass, thrust level, tilt): the QP's matrices are rebuilt only
//! when the new discrete (A, B) departs from the one in use by more than
//! [`MpcDesign::relinearise_tol`] (relative, max-norm); otherwise only the affine term is
//! updated, so the one-step prediction from (x₀, u_prev) is the fresh linearisation's. A tolerance
//! of 0 rebuilds at every step (the thesis's way).
//!
//! A QP that fails (infeasible terminal constraint, iteration limit) keeps the previous plan
//! shifted by one step ([`LandingController::fallbacks`] counts them). With a leg down the
//! engines are off (the thesis preset cuts them anyway).
//!
//! # Measured (thesis preset, the 24 thesis cases, `examples/eval_cases.rs`)
//!
//! With AD or the analytic Jacobian at N = 10: 24/24 by the strict verdict (on the pad, at
//! rest, upright, every touchdown within |ż| ≤ 2 and |ẋ| ≤ 1 m/s), no fallback. What makes it land where the thesis's MPC landed none: a reference that is reachable
//! (re-anchored at the state, holding height while the lateral error or speed is large), bounds
//! that are the actuators' real ones (the 259 N floor of the thesis engine, the nozzle's world
//! clip moved with θ), a tilt kept within 0.1 rad so the gimbal can always out-torque the side
//! thrusters, and a terminal penalty instead of the thesis's unreachable terminal equality. With
//! the physics finite differences (the thesis's large steps) it lands 24/24 strict as well,
//! once the input secants stay where the engines respond smoothly (inside [F₁/2, F₁] and
//! across the side thrusters' dead zone: a ±50 N step through the thrust floor or a ±5 N step
//! inside the dead zone measures the jump, not the gain, and with those slopes it landed
//! 15/24). It costs ≈ 0.23 ms per step (nine perturbed physics steps, and the f32 physics'
//! noise rebuilds the QP at almost every step); near the deck the perturbed copies touch it,
//! so there the last flight linearisation is kept.

use super::actuation::Actuators;
use super::design::DesignConstants;
use super::guidance::{DescentProfile, touchdown_height_m};
use super::{ControlInput, ControllerError, LandingController};
use crate::env::EnvConfig;
use crate::model::{DesignModel, FdSteps, linearize_ad, linearize_physics_fd, linearize_small_angle};
use gnc::control::mpc_linear::{LinearMpc, LinearMpcSettings, MpcModel, MpcStatus, Terminal};
use gnc::dynamics::Linearization;
use nalgebra::{DMatrix, DVector, SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// How the design model is linearised at each step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Linearisation {
    /// Forward-mode AD of the nonlinear design model (default).
    #[default]
    Ad,
    /// The hand-derived Jacobian of the small-angle model.
    Analytic,
    /// Central differences through the physics (the thesis's method, its large steps).
    PhysicsFd,
}

impl Linearisation {
    /// From `ad`, `analytic` or `fd`.
    ///
    /// # Errors
    /// Any other name.
    pub fn parse(s: &str) -> Result<Self, gnc::config::InvalidField> {
        match s {
            "ad" => Ok(Self::Ad),
            "analytic" => Ok(Self::Analytic),
            "fd" => Ok(Self::PhysicsFd),
            _ => Err(gnc::config::InvalidField::new("linearisation", s, "ad, analytic or fd")),
        }
    }
}

/// The terminal condition of the landing MPC.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TerminalMode {
    /// x_N = r_N, hard: with a 1 s horizon it is unreachable from the off-centre cases (the
    /// QP is infeasible and the step falls back to the shifted plan), so it is not the default.
    Equality,
    /// Only the terminal weight P (default).
    #[default]
    Penalty,
}

/// Design parameters of [`LandingMpc`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MpcDesign {
    /// Prediction horizon N, steps of [`Self::sample_s`] (default 10, the thesis's).
    pub horizon: usize,
    /// Control horizon M ≤ N (default 10).
    pub control_horizon: usize,
    /// MPC sample time, s (default 0.1 = 6 world steps, so N = 10 sees 1 s ahead); the QP is
    /// solved at every world step.
    pub sample_s: f64,
    /// State weights Q (diagonal) on [x, z, ẋ, ż, θ, θ̇] errors, per unit².
    pub q: [f64; 6],
    /// Input weights R (diagonal) on (u − u_hover) in units of each input's full range.
    pub r: [f64; 3],
    /// Input-change weights S (diagonal) on Δu in units of each input's full range.
    pub du: [f64; 3],
    /// Terminal weight P = this × the DARE solution of the first linearisation (the LQR's cost
    /// to go, so the unconstrained MPC is the LQR; × Q if the DARE fails; default 1).
    pub terminal_factor: f64,
    /// Terminal constraint or penalty (default the penalty; see [`TerminalMode`]).
    pub terminal: TerminalMode,
    /// Soft bound on |θ|, rad (default 0.1: in the thesis preset the nozzle's world clip leaves
    /// the gimbal 15° − |θ| of counter-torque, which must beat the side thrusters' F_S l₂).
    pub max_tilt_rad: f64,
    /// Relative change of the discrete (A, B) that triggers a rebuild of the QP (≥ 0; default
    /// 0.05; 0 = every step).
    pub relinearise_tol: f64,
    /// Linearisation method (default AD).
    pub linearisation: Linearisation,
    /// Design constants (default measured).
    pub constants: DesignConstants,
    /// The descent reference.
    pub profile: DescentProfile,
}

impl Default for MpcDesign {
    fn default() -> Self {
        Self {
            horizon: 10,
            control_horizon: 10,
            sample_s: 0.1,
            q: [1.0, 4.0, 2.0, 4.0, 20.0, 4.0],
            r: [0.1, 0.1, 0.5],
            du: [0.5, 0.5, 2.0],
            terminal_factor: 1.0,
            terminal: TerminalMode::Penalty,
            max_tilt_rad: 0.1,
            relinearise_tol: 0.05,
            linearisation: Linearisation::Ad,
            constants: DesignConstants::Measured,
            profile: DescentProfile::default(),
        }
    }
}

impl MpcDesign {
    /// Check the fields.
    ///
    /// # Errors
    /// The first field out of range.
    pub fn validate(&self) -> Result<(), gnc::config::InvalidField> {
        use gnc::config::check;
        check(self.horizon >= 1 && self.horizon <= 200, "horizon", self.horizon, "an integer in 1..=200")?;
        check(
            self.control_horizon >= 1 && self.control_horizon <= self.horizon,
            "control_horizon",
            self.control_horizon,
            "an integer in 1..=horizon",
        )?;
        check(self.sample_s.is_finite() && self.sample_s > 0.0, "sample_s", self.sample_s, "a number > 0")?;
        let nonneg = |v: &f64| v.is_finite() && *v >= 0.0;
        check(self.q.iter().all(nonneg), "q", format!("{:?}", self.q), "numbers >= 0")?;
        check(self.r.iter().all(|v| v.is_finite() && *v > 0.0), "r", format!("{:?}", self.r), "numbers > 0")?;
        check(self.du.iter().all(nonneg), "du", format!("{:?}", self.du), "numbers >= 0")?;
        check(nonneg(&self.terminal_factor), "terminal_factor", self.terminal_factor, "a number >= 0")?;
        check(
            self.max_tilt_rad.is_finite() && self.max_tilt_rad > 0.0,
            "max_tilt_rad",
            self.max_tilt_rad,
            "a number > 0",
        )?;
        check(nonneg(&self.relinearise_tol), "relinearise_tol", self.relinearise_tol, "a number >= 0")?;
        self.profile.validate().map_err(|e| e.within("profile"))
    }
}

/// The discrete affine model x⁺ = A x + B ũ + c in scaled inputs ũ = u / scale.
#[derive(Clone, Debug, PartialEq)]
struct Discrete {
    a: SMatrix<f64, 6, 6>,
    b: SMatrix<f64, 6, 3>,
    c: SVector<f64, 6>,
}

/// The landing MPC (module docs).
pub struct LandingMpc {
    design: MpcDesign,
    act: Actuators,
    scale: [f64; 3],
    mpc: Option<LinearMpc>,
    in_use: Option<Discrete>,
    u_prev: [f64; 3],
    h_td_m: f64,
    fallbacks: u64,
    rebuilds: u64,
    reference: Vec<f64>,
}

impl LandingMpc {
    /// A landing MPC for environments of `cfg`.
    ///
    /// # Errors
    /// An invalid design.
    pub fn new(design: MpcDesign, cfg: &EnvConfig) -> Result<Self, ControllerError> {
        design.validate()?;
        let act = Actuators::new(cfg.preset, &cfg.vehicle);
        let scale = [act.main_full_n(), act.side_full_n(), cfg.vehicle.gimbal_limit_rad];
        let n = design.horizon;
        Ok(Self {
            design,
            act,
            scale,
            mpc: None,
            in_use: None,
            u_prev: [0.0; 3],
            h_td_m: 0.0,
            fallbacks: 0,
            rebuilds: 0,
            reference: vec![0.0; 6 * n],
        })
    }

    /// The design.
    pub fn design(&self) -> &MpcDesign {
        &self.design
    }

    /// QP rebuilds (re-linearisations that changed the matrices) since the last reset.
    pub fn rebuilds(&self) -> u64 {
        self.rebuilds
    }

    /// The continuous linearisation at (x, u) by the chosen method.
    fn linearise(
        &self,
        input: &ControlInput,
        d: &DesignModel,
        x: &SVector<f64, 6>,
        u: &SVector<f64, 3>,
    ) -> Linearization<6, 3> {
        match self.design.linearisation {
            Linearisation::Ad => linearize_ad(d, x, u),
            Linearisation::Analytic => linearize_small_angle(d, x, u),
            Linearisation::PhysicsFd => {
                let b = input.world.barge();
                let mut xa = *x;
                xa[0] += b.centre_x_m;
                xa[1] += b.centre_height_m();
                // The slopes through the physics, the value from the design model: near the
                // deck a copy of the world placed at the state may already feel the contact, so
                // the measured ẋ = f(x, u) is not the free-flight one the prediction needs.
                let fd = linearize_physics_fd(input.world, &xa, u, &FdSteps::default());
                Linearization { f0: linearize_ad(d, x, u).f0, ..fd }
            }
        }
    }

    /// Zero-order hold of the affine linearisation over the sample, in scaled inputs.
    fn discretise(&self, lin: &Linearization<6, 3>, x: &SVector<f64, 6>, u: &SVector<f64, 3>) -> Discrete {
        let c = lin.f0 - lin.a * x - lin.b * u;
        let mut bc = SMatrix::<f64, 6, 4>::zeros();
        for j in 0..3 {
            bc.set_column(j, &(lin.b.column(j) * self.scale[j]));
        }
        bc.set_column(3, &c);
        let (ad, g) = gnc::linear::zoh(&lin.a, &bc, self.design.sample_s);
        Discrete { a: ad, b: g.fixed_columns::<3>(0).into_owned(), c: g.column(3).into_owned() }
    }

    fn build(&mut self, m: &Discrete, d: &DesignModel) -> Result<LinearMpc, ControllerError> {
        let dz = &self.design;
        let mut model = MpcModel::zeros(6, 3);
        model.a = DMatrix::from_column_slice(6, 6, m.a.as_slice());
        model.b = DMatrix::from_column_slice(6, 3, m.b.as_slice());
        model.c = DVector::from_column_slice(m.c.as_slice());
        model.q = DMatrix::from_diagonal(&DVector::from_column_slice(&dz.q));
        model.r = DMatrix::from_diagonal(&DVector::from_column_slice(&dz.r));
        model.s = DMatrix::from_diagonal(&DVector::from_column_slice(&dz.du));
        let rd = DMatrix::from_diagonal(&DVector::from_column_slice(&dz.r));
        model.p = Some(match gnc::control::riccati::dare(&model.a, &model.b, &model.q, &rd) {
            Ok(p) => p * dz.terminal_factor,
            Err(_) => &model.q * dz.terminal_factor.max(1.0),
        });
        let (lo, hi) = self.act.bounds(0.0);
        model.u_min = DVector::from_fn(3, |i, _| lo[i] / self.scale[i]);
        model.u_max = DVector::from_fn(3, |i, _| hi[i] / self.scale[i]);
        model.x_min[4] = -dz.max_tilt_rad;
        model.x_max[4] = dz.max_tilt_rad;
        let settings = LinearMpcSettings {
            horizon: dz.horizon,
            control_horizon: dz.control_horizon,
            terminal: match dz.terminal {
                TerminalMode::Equality => Terminal::Equality,
                TerminalMode::Penalty => Terminal::Penalty,
            },
            ..LinearMpcSettings::default()
        };
        let mut mpc = LinearMpc::new(model, settings).map_err(|e| ControllerError::Design(e.to_string()))?;
        let hover = d.hover_input();
        let u_ref: Vec<f64> = (0..3).map(|i| hover[i] / self.scale[i]).collect();
        mpc.set_input_reference(&u_ref).map_err(|e| ControllerError::Design(e.to_string()))?;
        Ok(mpc)
    }

    /// One MPC solve from `input`: the physical input u = [F_E, F_S, φ] to apply.
    fn solve(&mut self, input: &ControlInput) -> [f64; 3] {
        let d = self.design.constants.model(input);
        let x = SVector::<f64, 6>::from(input.state);
        let u = SVector::<f64, 3>::from(self.u_prev);
        // Perturbed copies of the world within a metre of the deck touch it (the thesis's
        // large steps): there the physics slopes are contact forces, not flight dynamics, so
        // the last flight linearisation is kept and only its affine term follows the state.
        let near_deck = input.state[1] - self.h_td_m < 1.0;
        let fd_near_deck = self.design.linearisation == Linearisation::PhysicsFd && near_deck;
        let lin = if fd_near_deck { linearize_ad(&d, &x, &u) } else { self.linearise(input, &d, &x, &u) };
        let fresh = self.discretise(&lin, &x, &u);
        let rebuild = match &self.in_use {
            None => true,
            Some(_) if fd_near_deck => false,
            Some(old) => {
                let rel = |a: &[f64], b: &[f64]| {
                    let scale = b.iter().fold(1e-9f64, |m, v| m.max(v.abs()));
                    a.iter().zip(b).fold(0.0f64, |m, (p, q)| m.max((p - q).abs())) / scale
                };
                rel(fresh.a.as_slice(), old.a.as_slice()).max(rel(fresh.b.as_slice(), old.b.as_slice()))
                    > self.design.relinearise_tol
            }
        };
        if rebuild || self.mpc.is_none() {
            let ok = match self.mpc.as_mut() {
                Some(mpc) => mpc
                    .set_model(
                        &DMatrix::from_column_slice(6, 6, fresh.a.as_slice()),
                        &DMatrix::from_column_slice(6, 3, fresh.b.as_slice()),
                        &DVector::from_column_slice(fresh.c.as_slice()),
                    )
                    .is_ok(),
                None => match self.build(&fresh, &d) {
                    Ok(m) => {
                        self.mpc = Some(m);
                        true
                    }
                    Err(_) => false,
                },
            };
            if ok {
                self.rebuilds += 1;
                self.in_use = Some(fresh);
            }
        } else if let (Some(old), Some(mpc)) = (&self.in_use, self.mpc.as_mut()) {
            // Same one-step prediction from (x₀, u_prev) as the fresh model, stale slopes.
            let us = SVector::<f64, 3>::from_fn(|i, _| self.u_prev[i] / self.scale[i]);
            let c = fresh.a * x + fresh.b * us + fresh.c - old.a * x - old.b * us;
            let _ = mpc.set_affine(c.as_slice());
        }
        let Some(mpc) = self.mpc.as_mut() else {
            self.fallbacks += 1;
            return self.u_prev;
        };
        let (lo, hi) = self.act.bounds(input.state[4]);
        // Per step, so on the stack: the QP takes the inputs scaled by their ranges.
        let sc = self.scale;
        let scaled = |v: [f64; 3]| [v[0] / sc[0], v[1] / sc[1], v[2] / sc[2]];
        let (lo, hi) = (scaled(lo), scaled(hi));
        let hover = d.hover_input();
        let u_ref = scaled([hover[0], hover[1], hover[2]]);
        let prev = scaled(self.u_prev);
        for (k, r) in self.reference.chunks_exact_mut(6).enumerate() {
            let t = (k + 1) as f64 * self.design.sample_s;
            r.copy_from_slice(&self.design.profile.reference(&input.state, self.h_td_m, t));
        }
        let ok = mpc.set_input_bounds(&lo, &hi).is_ok()
            && mpc.set_input_reference(&u_ref).is_ok()
            && mpc.set_previous_input(&prev).is_ok()
            && mpc.set_reference(&self.reference).is_ok();
        match (ok, mpc.step(&input.state)) {
            (true, Ok(MpcStatus::Solved)) => {}
            _ => self.fallbacks += 1,
        }
        let v = mpc.input();
        [v[0] * self.scale[0], v[1] * self.scale[1], v[2] * self.scale[2]]
    }
}

impl LandingController for LandingMpc {
    fn name(&self) -> &'static str {
        "mpc"
    }

    fn reset(&mut self, input: &ControlInput) {
        let d = self.design.constants.model(input);
        self.u_prev = [d.mass_kg * d.gravity_m_s2, 0.0, 0.0];
        self.h_td_m = touchdown_height_m(input.world);
        self.fallbacks = 0;
        self.rebuilds = 0;
        self.in_use = None;
        self.mpc = None;
    }

    fn act(&mut self, input: &ControlInput) -> [f64; 3] {
        if input.legs[0] || input.legs[1] {
            return [0.0; 3];
        }
        let u = self.solve(input);
        self.u_prev = self.act.applied(&u, input.state[4]);
        self.act.action(&u)
    }

    fn fallbacks(&self) -> u64 {
        self.fallbacks
    }
}
