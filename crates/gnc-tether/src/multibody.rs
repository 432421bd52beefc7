//! The multibody (lumped-mass) elastic tether of spec §2: the truth plant of the closed loop.
//!
//! # Model
//!
//! Bodies 0 (mother, point mass m1), 1..=N (beads, ρ ℓ_nom each) and N+1 (subsatellite m2),
//! in the orbital frame of a Keplerian reference orbit (x radial, y along-track, z orbit normal;
//! origin on the reference orbit at radius R(ν), frame rate ω = ν̇ ẑ). Each body obeys
//!
//! r̈ = −μ ρ/|ρ|³ − R̈ x̂ − 2ω × (ṙ + Ṙ x̂) − ω̇ × ρ − ω × (ω × ρ) + F/m,  ρ = R x̂ + r,
//!
//! (full nonlinear two-body gravity; R̈ = R ν̇² − μ/R², ν̇ = n_p ε², ν̈ = −2 n_p e sinν ε ν̇),
//! and F the tensions of its segments. Segment k joins bodies k and k+1 with unstretched length
//! ℓ_k: tension-only Kelvin–Voigt, T = max(0, EA ε + c ε̇) when the strain ε = d/ℓ − 1 > 0, else
//! 0 (slack), ε̇ = (ḋ − ℓ̇)/ℓ. Segment 0 is the deployer's: its unstretched length l₀ is
//! reeled (state l₀ with l̇₀ = reel rate, or l₀, l̇₀ with l̈₀ = reel acceleration, or — tension
//! control — the deployer holds segment 0's tension at the commanded T, l₀ = d₀/(1 + T/EA)).
//!
//! The material of segment 0 is lumped into the mother; when l₀ exceeds `insert_ratio`·ℓ_nom a
//! bead of mass ρ ℓ_nom is split off segment 0 at ℓ_nom from body 1 (on the chord, with the
//! chord's interpolated velocity; the mass comes from the mother), and when l₀ falls below
//! `remove_ratio`·ℓ_nom bead 1 is absorbed by the mother. Both conserve the total mass exactly
//! and the inertial linear momentum (the mother's velocity takes up the difference); the centre
//! of mass moves by at most ρ ℓ_nom · l₀ / m1 (the lumped mass is relocated), a fraction of a
//! metre for the defaults.
//!
//! Integration: adaptive Dormand–Prince 5(4) on a `DVector` state, stopped at every slack/taut
//! transition (d_k = ℓ_k) and bead change (events on the dense output) and restarted there.

use crate::params::TetherParams;
use crate::rigid::{LengthInput, RigidTether};
use gnc::config::{InvalidField, check};
use gnc::integrate::{Direction, Dp54, Dp54Settings, Event, IntegrateError, Outcome};
use nalgebra::{DVector, SVector, Vector3};
use serde::Deserialize;

/// Which quantity the deployer controls (fixes the state layout).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReelMode {
    /// Deployer tension T (N).
    Tension,
    /// Reel rate l̇₀ (m/s) (default; the seed recommends it for the high-fidelity loop).
    #[default]
    ReelRate,
    /// Reel acceleration l̈₀ (m/s²).
    ReelAcceleration,
}

/// Settings of the multibody model.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MultibodySettings {
    /// Nominal segment length ℓ_nom (m, default 4000).
    pub segment_length_m: f64,
    /// Axial stiffness EA (N, default 1e5).
    pub ea_n: f64,
    /// Axial damping c in T = EA ε + c ε̇ (N·s, default 2e3).
    pub damping_ns: f64,
    /// Insert a bead when l₀ > insert_ratio · ℓ_nom (default 1.5).
    pub insert_ratio: f64,
    /// Remove a bead when l₀ < remove_ratio · ℓ_nom (default 0.4; must be < insert_ratio − 1).
    pub remove_ratio: f64,
    /// Relative tolerance of the integrator (default 1e-9).
    pub rtol: f64,
    /// Absolute tolerance (m, m/s; default 1e-6).
    pub atol: f64,
    /// Largest step (s, default 10).
    pub h_max_s: f64,
    /// Control mode (default reel rate).
    pub mode: ReelMode,
}

impl Default for MultibodySettings {
    fn default() -> Self {
        Self {
            segment_length_m: 4000.0,
            ea_n: 1e5,
            damping_ns: 2e3,
            insert_ratio: 1.5,
            remove_ratio: 0.4,
            rtol: 1e-9,
            atol: 1e-6,
            h_max_s: 10.0,
            mode: ReelMode::ReelRate,
        }
    }
}

impl MultibodySettings {
    /// Check the ranges.
    ///
    /// # Errors
    /// [`InvalidField`] naming the first bad field.
    pub fn validate(&self) -> Result<(), InvalidField> {
        let pos = |v: f64| v > 0.0 && v.is_finite();
        check(pos(self.segment_length_m), "segment_length_m", self.segment_length_m, "a length > 0")?;
        check(pos(self.ea_n), "ea_n", self.ea_n, "a stiffness > 0")?;
        check(
            self.damping_ns >= 0.0 && self.damping_ns.is_finite(),
            "damping_ns",
            self.damping_ns,
            "a number >= 0",
        )?;
        check(
            self.insert_ratio > 1.0 && self.insert_ratio.is_finite(),
            "insert_ratio",
            self.insert_ratio,
            "a number > 1",
        )?;
        check(
            self.remove_ratio > 0.0 && self.remove_ratio < self.insert_ratio - 1.0,
            "remove_ratio",
            self.remove_ratio,
            "a number in (0, insert_ratio - 1)",
        )?;
        check(self.rtol > 0.0 && self.rtol < 1.0, "rtol", self.rtol, "a number in (0, 1)")?;
        check(pos(self.atol), "atol", self.atol, "a number > 0")?;
        check(pos(self.h_max_s), "h_max_s", self.h_max_s, "a time > 0")
    }
}

/// The deployer command for [`Multibody::advance`]; must match the [`ReelMode`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ReelCommand {
    /// Tension (N, ≥ 0).
    Tension(f64),
    /// Reel rate l̇₀ (m/s, positive pays out).
    ReelRate(f64),
    /// Reel acceleration l̈₀ (m/s²).
    ReelAcceleration(f64),
}

/// The initial libration state, dimensional.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InitialState {
    /// True anomaly ν₀ (rad).
    pub nu: f64,
    /// In-plane libration θ (rad).
    pub theta: f64,
    /// θ̇ (rad/s).
    pub theta_dot: f64,
    /// Out-of-plane libration φ (rad).
    pub phi: f64,
    /// φ̇ (rad/s).
    pub phi_dot: f64,
    /// Length mother–subsatellite l (m).
    pub length: f64,
    /// l̇ (m/s).
    pub length_dot: f64,
}

/// Why the multibody model stopped.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum MultibodyError {
    /// The command variant does not match the model's [`ReelMode`].
    #[error("command {command:?} does not match the reel mode {mode:?}")]
    ModeMismatch {
        /// The mode.
        mode: ReelMode,
        /// The command.
        command: ReelCommand,
    },
    /// A non-finite or negative-tension command, or an advance to an earlier time.
    #[error("invalid command or time: {0}")]
    InvalidInput(&'static str),
    /// The tether was reeled in completely (l₀ → 0 with no bead left).
    #[error("tether fully retrieved at t = {t} s")]
    FullyRetrieved {
        /// Time (s).
        t: f64,
    },
    /// The integrator failed.
    #[error(transparent)]
    Integrate(#[from] IntegrateError),
}

/// Event and work counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MultibodyCounts {
    /// Beads inserted.
    pub insertions: u64,
    /// Beads removed.
    pub removals: u64,
    /// Slack/taut transitions located.
    pub slack_events: u64,
}

/// Constants the right-hand side needs (a snapshot; rebuilt after every bead change).
struct Rhs<'a> {
    mu: f64,
    p: f64,
    e: f64,
    np: f64,
    ea: f64,
    c: f64,
    mode: ReelMode,
    command: f64,
    masses: &'a [f64],
    seg: &'a [f64],
}

impl Rhs<'_> {
    fn off(&self) -> usize {
        if self.mode == ReelMode::ReelAcceleration { 3 } else { 2 }
    }

    /// Tension of segment k given the bodies' states; `l0d` the deployer's reel rate.
    fn tension(&self, k: usize, y: &DVector<f64>, l0: f64, l0d: f64) -> (f64, Vector3<f64>) {
        let off = self.off();
        let (a, b) = (off + 6 * k, off + 6 * (k + 1));
        let dr = Vector3::new(y[b] - y[a], y[b + 1] - y[a + 1], y[b + 2] - y[a + 2]);
        let dv = Vector3::new(y[b + 3] - y[a + 3], y[b + 4] - y[a + 4], y[b + 5] - y[a + 5]);
        let d = dr.norm();
        if !(d > 0.0) {
            return (0.0, Vector3::zeros());
        }
        let e = dr / d;
        if k == 0 && self.mode == ReelMode::Tension {
            return (self.command.max(0.0), e);
        }
        let (l, ld) = if k == 0 { (l0, l0d) } else { (self.seg[k - 1], 0.0) };
        let strain = d / l - 1.0;
        if strain <= 0.0 {
            return (0.0, e);
        }
        let rate = (e.dot(&dv) - ld) / l;
        ((self.ea * strain + self.c * rate).max(0.0), e)
    }

    fn reel(&self, y: &DVector<f64>) -> (f64, f64) {
        let l0 = y[1];
        let l0d = match self.mode {
            ReelMode::ReelRate => self.command,
            ReelMode::ReelAcceleration => y[2],
            ReelMode::Tension => {
                // l₀ = d₀/(1 + T/EA) with T held: l̇₀ = ḋ₀/(1 + T/EA).
                let off = self.off();
                let dr = Vector3::new(y[off + 6] - y[off], y[off + 7] - y[off + 1], y[off + 8] - y[off + 2]);
                let dv =
                    Vector3::new(y[off + 9] - y[off + 3], y[off + 10] - y[off + 4], y[off + 11] - y[off + 5]);
                let d = dr.norm().max(f64::MIN_POSITIVE);
                dr.dot(&dv) / d / (1.0 + self.command.max(0.0) / self.ea)
            }
        };
        (l0, l0d)
    }

    fn orbit(&self, nu: f64) -> (f64, f64, f64, f64, f64) {
        let eps = 1.0 + self.e * nu.cos();
        let r = self.p / eps;
        let rd = (self.mu / self.p).sqrt() * self.e * nu.sin();
        let nud = self.np * eps * eps;
        let nudd = -2.0 * self.np * self.e * nu.sin() * eps * nud;
        let rdd = r * nud * nud - self.mu / (r * r);
        (r, rd, rdd, nud, nudd)
    }

    fn f(&self, _t: f64, y: &DVector<f64>) -> DVector<f64> {
        let off = self.off();
        let nb = self.masses.len();
        let mut out = DVector::<f64>::zeros(y.len());
        let (r, rd, rdd, nud, nudd) = self.orbit(y[0]);
        out[0] = nud;
        let (l0, l0d) = self.reel(y);
        out[1] = l0d;
        if self.mode == ReelMode::ReelAcceleration {
            out[2] = self.command;
        }
        for i in 0..nb {
            let a = off + 6 * i;
            let rho = Vector3::new(r + y[a], y[a + 1], y[a + 2]);
            let v = Vector3::new(y[a + 3], y[a + 4], y[a + 5]);
            let rn = rho.norm();
            let g = -rho * (self.mu / (rn * rn * rn));
            let vt = v + Vector3::new(rd, 0.0, 0.0);
            let acc = g
                - Vector3::new(rdd, 0.0, 0.0)
                - 2.0 * Vector3::new(-nud * vt.y, nud * vt.x, 0.0)
                - Vector3::new(-nudd * rho.y, nudd * rho.x, 0.0)
                + Vector3::new(nud * nud * rho.x, nud * nud * rho.y, 0.0);
            out[a] = v.x;
            out[a + 1] = v.y;
            out[a + 2] = v.z;
            out[a + 3] = acc.x;
            out[a + 4] = acc.y;
            out[a + 5] = acc.z;
        }
        for k in 0..nb - 1 {
            let (t, e) = self.tension(k, y, l0, l0d);
            if t == 0.0 {
                continue;
            }
            let (a, b) = (off + 6 * k, off + 6 * (k + 1));
            let (ma, mb) = (self.masses[k], self.masses[k + 1]);
            for j in 0..3 {
                out[a + 3 + j] += t * e[j] / ma;
                out[b + 3 + j] -= t * e[j] / mb;
            }
        }
        out
    }
}

fn rhs_of<'a>(
    params: &TetherParams,
    settings: &MultibodySettings,
    command: f64,
    masses: &'a [f64],
    seg: &'a [f64],
) -> Rhs<'a> {
    Rhs {
        mu: params.mu_m3_s2,
        p: params.semi_latus_rectum_m(),
        e: params.eccentricity,
        np: params.rate_scale_rad_s(),
        ea: settings.ea_n,
        c: settings.damping_ns,
        mode: settings.mode,
        command,
        masses,
        seg,
    }
}

/// The multibody tether plant. See the [module docs](self).
pub struct Multibody {
    params: TetherParams,
    settings: MultibodySettings,
    /// Body masses: mother, beads, subsatellite (kg).
    masses: Vec<f64>,
    /// Unstretched lengths of segments 1..=N (m).
    seg: Vec<f64>,
    ode: Dp54<nalgebra::Dyn>,
    command: f64,
    counts: MultibodyCounts,
}

impl Multibody {
    /// A tether initially straight along (θ, φ) with length l, moving as the rigid model
    /// would (rigid rotation plus uniform stretching), its centre of mass at the origin of the
    /// orbital frame at rest, each segment pre-stretched to the rigid model's tension.
    ///
    /// # Errors
    /// [`InvalidField`] for invalid parameters or settings, a massless tether (ρ = 0: the beads
    /// need mass), or a non-positive or non-finite initial length.
    pub fn new(
        params: &TetherParams,
        settings: &MultibodySettings,
        init: &InitialState,
        command: ReelCommand,
    ) -> Result<Self, InvalidField> {
        params.validate()?;
        settings.validate().map_err(|e| e.within("multibody"))?;
        check(
            params.tether_density_kg_per_m > 0.0,
            "tether_density_kg_per_m",
            params.tether_density_kg_per_m,
            "a density > 0 for the multibody model (the beads carry the tether's mass)",
        )?;
        check(init.length > 0.0 && init.length.is_finite(), "initial.length", init.length, "a length > 0")?;
        let vals = [init.nu, init.theta, init.theta_dot, init.phi, init.phi_dot, init.length_dot];
        check(vals.iter().all(|v| v.is_finite()), "initial", "non-finite", "finite numbers")?;
        let ln = settings.segment_length_m;
        let rho = params.tether_density_kg_per_m;
        let l = init.length;
        let mut nbeads = (l / ln).floor() as usize;
        let mut l0 = l - nbeads as f64 * ln;
        if l0 < settings.remove_ratio * ln && nbeads > 0 {
            nbeads -= 1;
            l0 += ln;
        }
        check(
            (nbeads as f64 + 1.0) * ln * rho < params.mother_mass_kg,
            "initial.length",
            l,
            "a length whose tether mass is below the mother's mass",
        )?;
        // Rigid-model tension at the initial state (quasi-static, l̈ = 0) for the pre-stretch.
        let rigid = RigidTether::new(params, LengthInput::ReelAcceleration)?;
        let np = params.rate_scale_rad_s();
        let eps = 1.0 + params.eccentricity * init.nu.cos();
        let nud = np * eps * eps;
        let lr = params.l_ref_m;
        let xn = SVector::<f64, 6>::new(
            init.theta,
            init.theta_dot / nud,
            init.phi,
            init.phi_dot / nud,
            l / lr,
            init.length_dot / (lr * nud),
        );
        let t_nd: f64 = rigid.tension_for(init.nu, &xn, 0.0);
        let t0 = match command {
            ReelCommand::Tension(t) => t,
            _ => (t_nd * params.tension_scale_n()).max(0.0),
        };
        let stretch = 1.0 + t0 / settings.ea_n;
        // Masses and unstretched lengths along the tether from the mother.
        let mut masses = vec![params.mother_mass_kg - rho * nbeads as f64 * ln];
        masses.extend(std::iter::repeat_n(rho * ln, nbeads));
        masses.push(params.sub_mass_kg);
        // Chord pieces (stretched) from the mother: l₀ then ℓ_nom each, summing to l; the
        // unstretched lengths are those divided by the stretch factor.
        let mut s = vec![0.0; nbeads + 2];
        s[1] = l0;
        for k in 2..nbeads + 2 {
            s[k] = s[k - 1] + ln;
        }
        let seg = vec![ln / stretch; nbeads];
        let (ct, st, cp, sp) = (init.theta.cos(), init.theta.sin(), init.phi.cos(), init.phi.sin());
        let e = Vector3::new(ct * cp, st * cp, sp);
        let de = Vector3::new(-st * cp, ct * cp, 0.0) * init.theta_dot
            + Vector3::new(-ct * sp, -st * sp, cp) * init.phi_dot;
        let m_tot: f64 = masses.iter().sum();
        let s_com: f64 = masses.iter().zip(&s).map(|(m, sk)| m * sk).sum::<f64>() / m_tot;
        let r0 = -e * s_com;
        // Rigid rotation, and every body beyond the deployer moving out with the reel rate:
        // v_k = v₀ + s_k ė + l̇ e (k ≥ 1); COM at rest.
        let rel = |k: usize| de * s[k] + if k >= 1 { e * init.length_dot } else { Vector3::zeros() };
        let v0 = -masses.iter().enumerate().map(|(k, m)| rel(k) * *m).sum::<Vector3<f64>>() / m_tot;
        let off = if settings.mode == ReelMode::ReelAcceleration { 3 } else { 2 };
        let nb = masses.len();
        let mut y = DVector::<f64>::zeros(off + 6 * nb);
        y[0] = init.nu;
        y[1] = l0 / stretch;
        if settings.mode == ReelMode::ReelAcceleration {
            y[2] = init.length_dot / stretch;
        }
        for k in 0..nb {
            let rk = r0 + e * s[k];
            let vk = v0 + rel(k);
            for j in 0..3 {
                y[off + 6 * k + j] = rk[j];
                y[off + 6 * k + 3 + j] = vk[j];
            }
        }
        let ode_settings = Dp54Settings {
            rtol: settings.rtol,
            atol: settings.atol,
            h_max: settings.h_max_s,
            ..Default::default()
        };
        let ode = Dp54::new(0.0, y, ode_settings)
            .map_err(|e| InvalidField::new("multibody", e, "valid integrator settings"))?;
        let mut mb = Self {
            params: *params,
            settings: *settings,
            masses,
            seg,
            ode,
            command: 0.0,
            counts: MultibodyCounts::default(),
        };
        mb.set_command(command)
            .map_err(|e| InvalidField::new("command", e, "a command matching the reel mode"))?;
        Ok(mb)
    }

    fn rhs(&self) -> Rhs<'_> {
        rhs_of(&self.params, &self.settings, self.command, &self.masses, &self.seg)
    }

    fn off(&self) -> usize {
        if self.settings.mode == ReelMode::ReelAcceleration { 3 } else { 2 }
    }

    fn set_command(&mut self, command: ReelCommand) -> Result<(), MultibodyError> {
        let mode = self.settings.mode;
        let v = match (mode, command) {
            (ReelMode::Tension, ReelCommand::Tension(t)) => {
                if !(t >= 0.0 && t.is_finite()) {
                    return Err(MultibodyError::InvalidInput("tension must be finite and >= 0"));
                }
                t
            }
            (ReelMode::ReelRate, ReelCommand::ReelRate(v))
            | (ReelMode::ReelAcceleration, ReelCommand::ReelAcceleration(v)) => {
                if !v.is_finite() {
                    return Err(MultibodyError::InvalidInput("non-finite command"));
                }
                v
            }
            _ => return Err(MultibodyError::ModeMismatch { mode, command }),
        };
        if v != self.command {
            // The command is part of the right-hand side: drop the integrator's FSAL stage.
            let (t, y) = (self.ode.t(), self.ode.y().clone());
            self.ode.reset(t, y);
        }
        if mode == ReelMode::Tension && v != self.command {
            // The deployer re-establishes l₀ = d₀/(1 + T/EA) for the new tension.
            let mut y = self.ode.y().clone();
            let off = self.off();
            let d0 =
                Vector3::new(y[off + 6] - y[off], y[off + 7] - y[off + 1], y[off + 8] - y[off + 2]).norm();
            y[1] = d0 / (1.0 + v / self.settings.ea_n);
            let t = self.ode.t();
            self.ode.reset(t, y);
        }
        self.command = v;
        Ok(())
    }

    /// Advance the plant to `t_to` (s) with the deployer command held.
    ///
    /// # Errors
    /// A command not matching the mode or non-finite, `t_to` earlier than [`time`](Self::time),
    /// the tether fully retrieved, or an integrator failure.
    pub fn advance(&mut self, t_to: f64, command: ReelCommand) -> Result<(), MultibodyError> {
        if !(t_to >= self.ode.t()) || !t_to.is_finite() {
            return Err(MultibodyError::InvalidInput("advance time must be finite and not earlier than now"));
        }
        self.set_command(command)?;
        let ins = self.settings.insert_ratio * self.settings.segment_length_m;
        let rem = self.settings.remove_ratio * self.settings.segment_length_m;
        let min_l0 = 1e-3 * self.settings.segment_length_m;
        loop {
            let nseg = self.masses.len() - 1;
            let nbeads = self.masses.len() - 2;
            let off = self.off();
            let outcome = {
                let rhs = rhs_of(&self.params, &self.settings, self.command, &self.masses, &self.seg);
                let f = |t: f64, y: &DVector<f64>| rhs.f(t, y);
                let mut events: Vec<Event<'_, nalgebra::Dyn>> = Vec::with_capacity(nseg + 2);
                let tension_mode = self.settings.mode == ReelMode::Tension;
                for k in 0..nseg {
                    let seg = &self.seg;
                    events.push(Event::new(move |_t, y: &DVector<f64>| {
                        let (a, b) = (off + 6 * k, off + 6 * (k + 1));
                        let d = Vector3::new(y[b] - y[a], y[b + 1] - y[a + 1], y[b + 2] - y[a + 2]).norm();
                        let l = if k == 0 { y[1] } else { seg[k - 1] };
                        if k == 0 && tension_mode { 1.0 } else { d - l }
                    }));
                }
                events.push(Event::new(move |_t, y: &DVector<f64>| y[1] - ins).direction(Direction::Rising));
                if nbeads > 0 {
                    events.push(
                        Event::new(move |_t, y: &DVector<f64>| y[1] - rem).direction(Direction::Falling),
                    );
                } else {
                    events.push(
                        Event::new(move |_t, y: &DVector<f64>| y[1] - min_l0).direction(Direction::Falling),
                    );
                }
                self.ode.integrate_to(&f, t_to, &mut events)?
            };
            match outcome {
                Outcome::Reached => return Ok(()),
                Outcome::Event { index, t } => {
                    if index < nseg {
                        self.counts.slack_events += 1;
                    } else if index == nseg {
                        self.insert_bead();
                    } else if nbeads > 0 {
                        self.remove_bead();
                    } else {
                        return Err(MultibodyError::FullyRetrieved { t });
                    }
                }
            }
        }
    }

    /// Inertial velocity of body `i` of state `y`: ṙ + Ṙ x̂ + ω × ρ.
    fn inertial_velocity(&self, y: &DVector<f64>, i: usize) -> Vector3<f64> {
        let rhs = self.rhs();
        let (r, rd, _, nud, _) = rhs.orbit(y[0]);
        let a = self.off() + 6 * i;
        let rho = Vector3::new(r + y[a], y[a + 1], y[a + 2]);
        Vector3::new(y[a + 3] + rd - nud * rho.y, y[a + 4] + nud * rho.x, y[a + 5])
    }

    fn set_velocity_from_inertial(&self, y: &mut DVector<f64>, i: usize, vin: Vector3<f64>) {
        let rhs = self.rhs();
        let (r, rd, _, nud, _) = rhs.orbit(y[0]);
        let a = self.off() + 6 * i;
        let rho = Vector3::new(r + y[a], y[a + 1], y[a + 2]);
        y[a + 3] = vin.x - rd + nud * rho.y;
        y[a + 4] = vin.y - nud * rho.x;
        y[a + 5] = vin.z;
    }

    fn insert_bead(&mut self) {
        let off = self.off();
        let ln = self.settings.segment_length_m;
        let y = self.ode.y().clone();
        let l0 = y[1];
        let f = ln / l0;
        let (a0, a1) = (off, off + 6);
        let mut body = [0.0; 6];
        for j in 0..6 {
            body[j] = y[a1 + j] + f * (y[a0 + j] - y[a1 + j]);
        }
        let mb = self.params.tether_density_kg_per_m * ln;
        let v0_in = self.inertial_velocity(&y, 0);
        // New state with the bead inserted as body 1.
        let mut yn = DVector::<f64>::zeros(y.len() + 6);
        yn.rows_mut(0, off + 6).copy_from(&y.rows(0, off + 6));
        yn.rows_mut(off + 6, 6).copy_from_slice(&body);
        yn.rows_mut(off + 12, y.len() - off - 6).copy_from(&y.rows(off + 6, y.len() - off - 6));
        yn[1] = l0 - ln;
        let vb_in = self.inertial_velocity(&yn, 1);
        let m0 = self.masses[0];
        self.masses[0] = m0 - mb;
        self.masses.insert(1, mb);
        self.seg.insert(0, ln);
        let v0_new = (v0_in * m0 - vb_in * mb) / (m0 - mb);
        self.set_velocity_from_inertial(&mut yn, 0, v0_new);
        let t = self.ode.t();
        self.ode.reset(t, yn);
        self.counts.insertions += 1;
    }

    fn remove_bead(&mut self) {
        let off = self.off();
        let y = self.ode.y().clone();
        let v0_in = self.inertial_velocity(&y, 0);
        let vb_in = self.inertial_velocity(&y, 1);
        let (m0, mb) = (self.masses[0], self.masses[1]);
        let mut yn = DVector::<f64>::zeros(y.len() - 6);
        yn.rows_mut(0, off + 6).copy_from(&y.rows(0, off + 6));
        yn.rows_mut(off + 6, y.len() - off - 12).copy_from(&y.rows(off + 12, y.len() - off - 12));
        yn[1] = y[1] + self.seg[0];
        self.masses[0] = m0 + mb;
        self.masses.remove(1);
        self.seg.remove(0);
        self.set_velocity_from_inertial(&mut yn, 0, (v0_in * m0 + vb_in * mb) / (m0 + mb));
        let t = self.ode.t();
        self.ode.reset(t, yn);
        self.counts.removals += 1;
    }

    /// Time (s).
    pub fn time(&self) -> f64 {
        self.ode.t()
    }
    /// The raw state `[ν, l₀, (l̇₀), r₀, ṙ₀, …, r_{N+1}, ṙ_{N+1}]` (rad, m, m/s).
    pub fn state(&self) -> &DVector<f64> {
        self.ode.y()
    }
    /// Body masses: mother, beads, subsatellite (kg).
    pub fn masses(&self) -> &[f64] {
        &self.masses
    }
    /// Total mass (kg; constant).
    pub fn total_mass(&self) -> f64 {
        self.masses.iter().sum()
    }
    /// Event counters.
    pub fn counts(&self) -> MultibodyCounts {
        self.counts
    }
    /// Integrator work counters.
    pub fn stats(&self) -> gnc::integrate::Stats {
        self.ode.stats()
    }
    /// Number of beads.
    pub fn beads(&self) -> usize {
        self.masses.len() - 2
    }
    /// Positions of the bodies in the orbital frame (m): mother, beads, subsatellite.
    pub fn positions(&self) -> Vec<Vector3<f64>> {
        let y = self.ode.y();
        let off = self.off();
        (0..self.masses.len())
            .map(|i| Vector3::new(y[off + 6 * i], y[off + 6 * i + 1], y[off + 6 * i + 2]))
            .collect()
    }
    /// Velocities of the bodies relative to the orbital frame (m/s).
    pub fn velocities(&self) -> Vec<Vector3<f64>> {
        let y = self.ode.y();
        let off = self.off();
        (0..self.masses.len())
            .map(|i| Vector3::new(y[off + 6 * i + 3], y[off + 6 * i + 4], y[off + 6 * i + 5]))
            .collect()
    }
    /// Total inertial linear momentum (kg·m/s, orbital-frame components).
    pub fn momentum(&self) -> Vector3<f64> {
        let y = self.ode.y();
        (0..self.masses.len()).map(|i| self.inertial_velocity(y, i) * self.masses[i]).sum()
    }
    /// Tensions of all segments (N, ≥ 0), segment 0 at the deployer.
    pub fn segment_tensions(&self) -> Vec<f64> {
        let rhs = self.rhs();
        let y = self.ode.y();
        let (l0, l0d) = rhs.reel(y);
        (0..self.masses.len() - 1).map(|k| rhs.tension(k, y, l0, l0d).0).collect()
    }
    /// The tension vector at the deployer (N): the force segment 0 exerts on the mother.
    pub fn tension_vector(&self) -> Vector3<f64> {
        let rhs = self.rhs();
        let y = self.ode.y();
        let (l0, l0d) = rhs.reel(y);
        let (t, e) = rhs.tension(0, y, l0, l0d);
        e * t
    }
    /// Deployed unstretched length l₀ + Σ ℓ_k (m).
    pub fn deployed_length(&self) -> f64 {
        self.ode.y()[1] + self.seg.iter().sum::<f64>()
    }
    /// True anomaly of the reference orbit ν (rad).
    pub fn true_anomaly(&self) -> f64 {
        self.ode.y()[0]
    }
    /// Libration of the mother→subsatellite chord: (θ, φ, l) = (atan2(y, x), asin(z/l), |r|)
    /// (rad, rad, m).
    pub fn libration(&self) -> (f64, f64, f64) {
        let p = self.positions();
        let d = p[p.len() - 1] - p[0];
        let l = d.norm();
        (d.y.atan2(d.x), (d.z / l).asin(), l)
    }
    /// Rates of the chord's libration: (θ̇, φ̇, l̇) (rad/s, rad/s, m/s).
    pub fn libration_rates(&self) -> (f64, f64, f64) {
        let p = self.positions();
        let v = self.velocities();
        let n = p.len() - 1;
        let (d, dd) = (p[n] - p[0], v[n] - v[0]);
        let l = d.norm();
        let ld = d.dot(&dd) / l;
        let rxy2 = d.x * d.x + d.y * d.y;
        let thd = (d.x * dd.y - d.y * dd.x) / rxy2;
        let phd = (dd.z - d.z / l * ld) / rxy2.sqrt();
        (thd, phd, ld)
    }
    /// The current reel rate l̇₀ of the deployer's unstretched length (m/s).
    pub fn reel_rate(&self) -> f64 {
        self.rhs().reel(self.ode.y()).1
    }
    /// The parameter set.
    pub fn params(&self) -> &TetherParams {
        &self.params
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plant() -> Multibody {
        let p = TetherParams { eccentricity: 0.02, ..TetherParams::with_tether_mass() };
        let s = MultibodySettings { segment_length_m: 1000.0, ..Default::default() };
        let init = InitialState {
            nu: 0.3,
            theta: 0.2,
            theta_dot: 2e-4,
            phi: 0.05,
            phi_dot: -1e-4,
            length: 4500.0,
            length_dot: 1.0,
        };
        Multibody::new(&p, &s, &init, ReelCommand::ReelRate(1.0)).unwrap()
    }

    #[test]
    fn bead_insertion_and_removal_conserve_mass_and_inertial_momentum() {
        let mut mb = plant();
        mb.advance(50.0, ReelCommand::ReelRate(1.0)).unwrap();
        for insert in [true, false, true, true, false] {
            let (m, p, n) = (mb.total_mass(), mb.momentum(), mb.beads());
            let len = mb.deployed_length();
            if insert {
                mb.insert_bead()
            } else {
                mb.remove_bead()
            }
            assert_eq!(mb.beads(), if insert { n + 1 } else { n - 1 });
            assert!((mb.total_mass() - m).abs() < 1e-10 * m);
            assert!((mb.momentum() - p).norm() < 1e-12 * p.norm(), "{} vs {}", mb.momentum(), p);
            assert!((mb.deployed_length() - len).abs() < 1e-9);
            assert_eq!(mb.state().len(), 2 + 6 * mb.masses().len());
        }
    }

    #[test]
    fn centre_of_mass_starts_at_rest_at_the_origin() {
        let mb = plant();
        let m = mb.total_mass();
        let com: Vector3<f64> =
            mb.positions().iter().zip(mb.masses()).map(|(r, mi)| r * *mi).sum::<Vector3<f64>>() / m;
        let vcom: Vector3<f64> =
            mb.velocities().iter().zip(mb.masses()).map(|(v, mi)| v * *mi).sum::<Vector3<f64>>() / m;
        assert!(com.norm() < 1e-9 && vcom.norm() < 1e-12, "{com} {vcom}");
        let (th, ph, l) = mb.libration();
        assert!((th - 0.2).abs() < 1e-12 && (ph - 0.05).abs() < 1e-12 && (l - 4500.0).abs() < 1e-9);
    }

    /// Regression: the integrator's first-same-as-last stage was reused after a change of the
    /// reel command, so the first step after the change ran with the old rate (≈ 1 mm error in
    /// the reeled length per change).
    #[test]
    fn issue_stale_fsal_after_reel_command_change() {
        let mut mb = plant();
        let l0 = mb.deployed_length();
        let mut expected = l0;
        let mut t = 0.0;
        for (k, rate) in [1.0, -2.0, 0.5, 3.0, -1.0].iter().enumerate() {
            t += 40.0 + 7.0 * k as f64;
            let t_prev = mb.time();
            mb.advance(t, ReelCommand::ReelRate(*rate)).unwrap();
            expected += rate * (t - t_prev);
            assert!((mb.deployed_length() - expected).abs() < 1e-9, "{} vs {expected}", mb.deployed_length());
        }
    }
}
