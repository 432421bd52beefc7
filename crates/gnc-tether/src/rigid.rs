//! The straight, inelastic tether (spec §1): the classic planar benchmark model
//! ([`ClassicTether`]), the general nondimensional model in true anomaly ([`RigidTether`],
//! 3D librations, eccentric orbit, tether mass, tension or reel-acceleration input), its
//! reel-rate form ([`RigidTetherReelRate`]) and the dimensional time-domain form
//! ([`RigidTetherTime`]), all built from one [`TetherParams`].

use crate::params::TetherParams;
use gnc::config::InvalidField;
use gnc::dynamics::Dynamics;
use gnc::scalar::{Scalar, cst};
use nalgebra::SVector;

/// The classic nondimensional planar model of the retrieval benchmark (spec §1, classic case:
/// circular orbit, no out-of-plane motion, massless tether), independent variable τ = n t.
///
/// State `[θ, θ', Λ, Λ']` (rad, rad per rad of orbit, nondimensional length and its rate),
/// input `[u]` = T / (m* n² L_ref) (nondimensional tension):
///
/// θ'' = −2 (θ'+1) Λ'/Λ − 3 sinθ cosθ,  Λ'' = Λ [ (θ'+1)² − 1 + 3 cos²θ ] − u.
///
/// ```
/// use gnc::dynamics::Dynamics;
/// use gnc_tether::rigid::ClassicTether;
/// use nalgebra::{Vector4, Vector1};
/// // Radial equilibrium at Λ = 1 needs u = 3 (gravity gradient balances tension).
/// let xd = ClassicTether.f(0.0, &Vector4::new(0.0, 0.0, 1.0, 0.0), &Vector1::new(3.0));
/// assert!(xd.norm() < 1e-15);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ClassicTether;

/// The classic model's equations, shared by the tension and the reel forms: θ'' and the
/// tension-free part of Λ'', Λ[(θ'+1)² − 1 + 3cos²θ] (so that Λ'' = that − u for a tension u).
pub fn classic_accelerations<S: Scalar>(x: &SVector<S, 4>) -> (S, S) {
    let (th, dth, l, dl) = (x[0], x[1], x[2], x[3]);
    let (s, c) = th.sin_cos();
    let w = dth + cst::<S>(1.0);
    let ddth = -cst::<S>(2.0) * w * dl / l - cst::<S>(3.0) * s * c;
    (ddth, l * (w * w - cst::<S>(1.0) + cst::<S>(3.0) * c * c))
}

impl Dynamics<4, 1> for ClassicTether {
    fn f<S: Scalar>(&self, _tau: S, x: &SVector<S, 4>, u: &SVector<S, 1>) -> SVector<S, 4> {
        let (ddth, free) = classic_accelerations(x);
        SVector::<S, 4>::new(x[1], ddth, x[3], free - u[0])
    }
}

/// The classic model with the reel acceleration as its input (spec §1, "reel speed or reel
/// acceleration" control): state `[θ, θ', Λ, Λ']` as [`ClassicTether`], input `[Λ'']` (per rad²
/// of orbit); the tension follows from the same length equation,
/// u_T = Λ[(θ'+1)² − 1 + 3cos²θ] − Λ'' ([`ClassicReelTether::tension`]). A reel-rate command is
/// this model's Λ' (the NMPC plans Λ'' and commands the rate it integrates to).
///
/// ```
/// use gnc::dynamics::Dynamics;
/// use gnc_tether::rigid::{ClassicReelTether, ClassicTether};
/// use nalgebra::{Vector1, Vector4};
/// let x = Vector4::new(0.1, -0.2, 0.8, -0.05);
/// let a = ClassicReelTether.f(0.0, &x, &Vector1::new(0.3));
/// let b = ClassicTether.f(0.0, &x, &Vector1::new(ClassicReelTether::tension(&x, 0.3)));
/// assert!((a - b).norm() < 1e-15);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ClassicReelTether;

impl ClassicReelTether {
    /// The nondimensional tension u_T = T/(m* n² L_ref) that the reel acceleration `ddl`
    /// implies at state `x`.
    pub fn tension<S: Scalar>(x: &SVector<S, 4>, ddl: S) -> S {
        classic_accelerations(x).1 - ddl
    }
}

impl Dynamics<4, 1> for ClassicReelTether {
    fn f<S: Scalar>(&self, _tau: S, x: &SVector<S, 4>, u: &SVector<S, 1>) -> SVector<S, 4> {
        let (ddth, _) = classic_accelerations(x);
        SVector::<S, 4>::new(x[1], ddth, x[3], u[0])
    }
}

// ---------------------------------------------------------------------------------------------
// The general model: 3D librations, eccentric orbit, tether mass, selectable length input.
// ---------------------------------------------------------------------------------------------

/// What drives the tether length in the 6-state [`RigidTether`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LengthInput {
    /// u₀ = T / (m*_ref L_ref n_p²), the nondimensional tension at the deployer; Λ'' follows
    /// from the Lagrangian (default).
    #[default]
    Tension,
    /// u₀ = Λ'' (reel acceleration, per rad² of true anomaly): the length equation is replaced.
    ReelAcceleration,
}

/// Mass properties of the deployed system as functions of Λ (kg), generic over the scalar.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassModel {
    /// m1₀ (kg).
    pub m1_0: f64,
    /// m2 (kg).
    pub m2: f64,
    /// ρ L_ref: tether mass per unit of Λ (kg).
    pub rho_l: f64,
    /// m*_ref = m1₀ m2 / m (kg).
    pub m_star_ref: f64,
}

/// Mass quantities at one length.
#[derive(Clone, Copy, Debug)]
pub struct Masses<S> {
    /// Reduced mass m* = (m1 + m_t/2)(m2 + m_t/2)/m − m_t/6 (kg).
    pub m_star: S,
    /// κ = m1 (m2 + m_t/2) / (m m*) = 1 + (l/2m*) dm*/dl.
    pub kappa: S,
    /// Deployment inertia M_e = m1 (m2 + m_t) / m (kg).
    pub m_e: S,
    /// L_ref · dM_e/dl = ρ L_ref (m1 − m2 − m_t) / m (kg).
    pub dm_e: S,
}

impl MassModel {
    /// From a parameter set.
    pub fn new(p: &TetherParams) -> Self {
        Self {
            m1_0: p.mother_mass_kg,
            m2: p.sub_mass_kg,
            rho_l: p.tether_density_kg_per_m * p.l_ref_m,
            m_star_ref: p.reduced_mass_ref_kg(),
        }
    }
    /// The mass quantities at nondimensional length Λ: tether mass m_t = ρ L_ref Λ,
    /// mother m1 = m1₀ − m_t, total m = m1₀ + m2.
    #[inline]
    pub fn at<S: Scalar>(&self, lam: S) -> Masses<S> {
        let m = self.m1_0 + self.m2;
        let mt = lam * self.rho_l;
        let m1 = cst::<S>(self.m1_0) - mt;
        let half = mt * cst::<S>(0.5);
        let m_star = (m1 + half) * (half + self.m2) / m - mt / cst::<S>(6.0);
        let kappa = m1 * (half + self.m2) / (m_star * m);
        let m_e = m1 * (mt + self.m2) / m;
        let dm_e = (m1 - mt - self.m2) * (self.rho_l / m);
        Masses { m_star, kappa, m_e, dm_e }
    }
}

/// The straight, inelastic tether of spec §1 in nondimensional form, true anomaly ν as the
/// independent variable ( )' = d/dν.
///
/// State `[θ, θ', φ, φ', Λ, Λ']` (in-plane and out-of-plane libration, rad; Λ = l/L_ref),
/// input `[u₀, Q̃_θ, Q̃_φ]` with u₀ per [`LengthInput`] and the distributed generalised forces
/// Q̃ = Q / (m*_ref L_ref² n_p²) (Q in N·m), n_p = √(μ/p³) so that ν̇ = n_p ε², ε = 1 + e cos ν.
///
/// # Equations (derived from the seed's Lagrangian, eqs 25–31)
///
/// With the centre of mass on a Keplerian orbit, ν(t) is given and only θ, φ, l are free:
///
/// L = ½ m* l² [φ̇² + (ν̇+θ̇)² cos²φ] + ½ M_e l̇² + ½ (μ/R³) m* l² (3 cos²θ cos²φ − 1),
///
/// m* = (m1 + m_t/2)(m2 + m_t/2)/m − m_t/6, M_e = m1 (m2 + m_t)/m, m1 = m1₀ − ρl, m_t = ρl.
/// Two identities carry the tether mass: ∂(m* l²)/∂l = 2κ m* l with κ = m1(m2 + m_t/2)/(m m*)
/// (expand dm*/dl = ρ(m1₀ − m2 − ρl)/(2m) − ρ/6), and dM_e/dl = ρ(m1 − m2 − m_t)/m.
/// Lagrange's equation in l with generalised force −T:
///
/// M_e l̈ + M_e' l̇² − ½ M_e' l̇² − κ m* l [φ̇² + (ν̇+θ̇)² cos²φ + (μ/R³)(3cos²θcos²φ − 1)] = −T.
///
/// Changing to ν (θ̇ = ν̇θ', θ̈ = ν̇²θ'' + ν̈θ', ν̈/ν̇² = −2e sinν/ε, μ/R³ = ν̇²/ε):
///
/// θ'' = 2(θ'+1)[e sinν/ε + φ' tanφ − κΛ'/Λ] − 3 sinθ cosθ/ε + Q̃_θ m*_ref/(m* Λ² ε⁴ cos²φ)
///
/// φ'' = 2[e sinν/ε − κΛ'/Λ] φ' − [(θ'+1)² + 3cos²θ/ε] sinφ cosφ + Q̃_φ m*_ref/(m* Λ² ε⁴)
///
/// Λ'' = 2e sinν/ε Λ' + (κ m*/M_e) Λ [φ'² + (θ'+1)² cos²φ + (3cos²θcos²φ − 1)/ε]
///       − (L_ref M_e'/2M_e) Λ'² − u₀ m*_ref/(M_e ε⁴).
///
/// The tether mass enters through κ m*/M_e = (m2 + m_t/2)/(m2 + m_t) and the thrust-like
/// Λ'² term (the tether at rest inside the deployer is accelerated to l̇ as it leaves). As
/// ρ → 0: κ → 1, M_e → m* = m*_ref, M_e' → 0, giving the massless line of spec §1; with also
/// e = 0, φ = 0 it is [`ClassicTether`] (tests in `tests/rigid.rs`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidTether {
    /// Orbit eccentricity e.
    pub eccentricity: f64,
    /// Mass properties.
    pub masses: MassModel,
    /// What u₀ is.
    pub input: LengthInput,
}

impl RigidTether {
    /// The nondimensional model of a validated parameter set.
    ///
    /// # Errors
    /// The parameter set's [`TetherParams::validate`] error.
    pub fn new(p: &TetherParams, input: LengthInput) -> Result<Self, InvalidField> {
        p.validate()?;
        Ok(Self { eccentricity: p.eccentricity, masses: MassModel::new(p), input })
    }

    #[inline]
    fn orbit<S: Scalar>(&self, nu: S) -> (S, S) {
        let eps = nu.cos() * self.eccentricity + cst::<S>(1.0);
        (eps, nu.sin() * self.eccentricity / eps)
    }

    /// θ'' and φ'' given Λ, Λ' (shared with [`RigidTetherReelRate`]).
    #[inline]
    fn librations<S: Scalar>(
        &self,
        nu: S,
        th: S,
        dth: S,
        ph: S,
        dph: S,
        lam: S,
        dlam: S,
        q: (S, S),
    ) -> (S, S) {
        let (eps, es) = self.orbit(nu);
        let ms = self.masses.at(lam);
        let (st, ct) = (th.sin(), th.cos());
        let (sp, cp) = (ph.sin(), ph.cos());
        let w = dth + cst::<S>(1.0);
        let kl = ms.kappa * dlam / lam;
        let eps2 = eps * eps;
        let qs = cst::<S>(self.masses.m_star_ref) / (ms.m_star * lam * lam * eps2 * eps2);
        let two = cst::<S>(2.0);
        let three = cst::<S>(3.0);
        let ddth = two * w * (es + dph * sp / cp - kl) - three * st * ct / eps + q.0 * qs / (cp * cp);
        let ddph = two * (es - kl) * dph - (w * w + three * ct * ct / eps) * sp * cp + q.1 * qs;
        (ddth, ddph)
    }

    /// Λ'' under nondimensional tension `u_t` (the length equation).
    #[inline]
    pub fn length_accel<S: Scalar>(&self, nu: S, x: &SVector<S, 6>, u_t: S) -> S {
        let (eps, es) = self.orbit(nu);
        let (th, dth, ph, dph, lam, dlam) = (x[0], x[1], x[2], x[3], x[4], x[5]);
        let ms = self.masses.at(lam);
        let (ct, cp) = (th.cos(), ph.cos());
        let w = dth + cst::<S>(1.0);
        let bracket = dph * dph + w * w * cp * cp + (cst::<S>(3.0) * ct * ct * cp * cp - cst::<S>(1.0)) / eps;
        let eps2 = eps * eps;
        cst::<S>(2.0) * es * dlam + ms.kappa * ms.m_star / ms.m_e * lam * bracket
            - ms.dm_e / (ms.m_e * cst::<S>(2.0)) * dlam * dlam
            - u_t * self.masses.m_star_ref / (ms.m_e * eps2 * eps2)
    }

    /// The nondimensional tension that produces the reel acceleration `lam_dd` at (ν, x): the
    /// length equation solved for u₀ (the deployer tension output in reel-acceleration mode).
    pub fn tension_for<S: Scalar>(&self, nu: S, x: &SVector<S, 6>, lam_dd: S) -> S {
        // Λ'' is affine in u₀: Λ''(u) = Λ''(0) − u·m*_ref/(M_e ε⁴).
        let (eps, _) = self.orbit(nu);
        let ms = self.masses.at(x[4]);
        let eps2 = eps * eps;
        (self.length_accel(nu, x, cst(0.0)) - lam_dd) * ms.m_e * eps2 * eps2 / self.masses.m_star_ref
    }

    /// The Jacobi integral on a circular orbit (e = 0; conserved when u₀ = 0 in tension mode
    /// and Q = 0), nondimensional (units m*_ref L_ref² n²):
    ///
    /// J = ½ (m*/m*_ref) Λ² [φ'² + cos²φ (θ'² − 1) − (3cos²θcos²φ − 1)] + ½ (M_e/m*_ref) Λ'²,
    ///
    /// the energy function Σ q̇ ∂L/∂q̇ − L of the autonomous Lagrangian above: rotating-frame
    /// kinetic energy minus the centrifugal-plus-gravity-gradient potential. Its rate is the
    /// power of the generalised forces, dJ/dν = −u₀ Λ' + Q̃_θ θ' + Q̃_φ φ', so it is constant
    /// for free length motion.
    pub fn jacobi_integral(&self, x: &SVector<f64, 6>) -> f64 {
        let (th, dth, ph, dph, lam, dlam) = (x[0], x[1], x[2], x[3], x[4], x[5]);
        let ms = self.masses.at(lam);
        let r = 1.0 / self.masses.m_star_ref;
        let (ct, cp) = (th.cos(), ph.cos());
        0.5 * ms.m_star
            * r
            * lam
            * lam
            * (dph * dph + cp * cp * (dth * dth - 1.0) - (3.0 * ct * ct * cp * cp - 1.0))
            + 0.5 * ms.m_e * r * dlam * dlam
    }
}

impl Dynamics<6, 3> for RigidTether {
    fn f<S: Scalar>(&self, nu: S, x: &SVector<S, 6>, u: &SVector<S, 3>) -> SVector<S, 6> {
        let (ddth, ddph) = self.librations(nu, x[0], x[1], x[2], x[3], x[4], x[5], (u[1], u[2]));
        let ddl = match self.input {
            LengthInput::Tension => self.length_accel(nu, x, u[0]),
            LengthInput::ReelAcceleration => u[0],
        };
        SVector::<S, 6>::new(x[1], ddth, x[3], ddph, x[5], ddl)
    }
}

/// The rigid tether with the reel rate prescribed: state `[θ, θ', φ, φ', Λ]`, input
/// `[Λ', Q̃_θ, Q̃_φ]` (Λ' per rad of true anomaly); the length equation is dropped and the
/// libration equations are those of [`RigidTether`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidTetherReelRate {
    /// The underlying model (its `input` is ignored).
    pub model: RigidTether,
}

impl RigidTetherReelRate {
    /// The nondimensional model of a validated parameter set.
    ///
    /// # Errors
    /// The parameter set's [`TetherParams::validate`] error.
    pub fn new(p: &TetherParams) -> Result<Self, InvalidField> {
        Ok(Self { model: RigidTether::new(p, LengthInput::Tension)? })
    }
}

impl Dynamics<5, 3> for RigidTetherReelRate {
    fn f<S: Scalar>(&self, nu: S, x: &SVector<S, 5>, u: &SVector<S, 3>) -> SVector<S, 5> {
        let (ddth, ddph) = self.model.librations(nu, x[0], x[1], x[2], x[3], x[4], u[0], (u[1], u[2]));
        SVector::<S, 5>::new(x[1], ddth, x[3], ddph, u[0])
    }
}

/// The rigid tether in dimensional form with time t (s) as the independent variable.
///
/// State `[ν, θ, θ̇, φ, φ̇, l, l̇]` (rad, rad, rad/s, rad, rad/s, m, m/s), input
/// `[T or l̈, Q_θ, Q_φ]` (N or m/s² per [`LengthInput`], N·m, N·m); ν̇ = n_p ε²,
/// ν̈ = −2 n_p e sinν ε ν̇, μ/R³ = n_p² ε³:
///
/// θ̈ = −ν̈ + 2(ν̇+θ̇)(φ̇ tanφ − κ l̇/l) − 3(μ/R³) sinθ cosθ + Q_θ/(m* l² cos²φ)
///
/// φ̈ = −2κ (l̇/l) φ̇ − [(ν̇+θ̇)² + 3(μ/R³) cos²θ] sinφ cosφ + Q_φ/(m* l²)
///
/// l̈ = [κ m* l (φ̇² + (ν̇+θ̇)² cos²φ + (μ/R³)(3cos²θcos²φ − 1)) − ½ M_e' l̇² − T] / M_e.
///
/// The same Lagrangian as [`RigidTether`], written independently (a cross-check in tests).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidTetherTime {
    /// Orbit eccentricity e.
    pub eccentricity: f64,
    /// n_p = √(μ/p³) (rad/s).
    pub rate_scale: f64,
    /// L_ref (m).
    pub l_ref: f64,
    /// Mass properties (Λ = l / L_ref).
    pub masses: MassModel,
    /// What u₀ is.
    pub input: LengthInput,
}

impl RigidTetherTime {
    /// The dimensional model of a validated parameter set.
    ///
    /// # Errors
    /// The parameter set's [`TetherParams::validate`] error.
    pub fn new(p: &TetherParams, input: LengthInput) -> Result<Self, InvalidField> {
        p.validate()?;
        Ok(Self {
            eccentricity: p.eccentricity,
            rate_scale: p.rate_scale_rad_s(),
            l_ref: p.l_ref_m,
            masses: MassModel::new(p),
            input,
        })
    }
}

impl Dynamics<7, 3> for RigidTetherTime {
    fn f<S: Scalar>(&self, _t: S, x: &SVector<S, 7>, u: &SVector<S, 3>) -> SVector<S, 7> {
        let (nu, th, dth, ph, dph, l, dl) = (x[0], x[1], x[2], x[3], x[4], x[5], x[6]);
        let np = self.rate_scale;
        let e = self.eccentricity;
        let eps = nu.cos() * e + cst::<S>(1.0);
        let nud = eps * eps * np;
        let nudd = -nu.sin() * eps * nud * (2.0 * np * e);
        let g = eps * eps * eps * (np * np);
        let ms = self.masses.at(l / self.l_ref);
        let (st, ct) = (th.sin(), th.cos());
        let (sp, cp) = (ph.sin(), ph.cos());
        let w = nud + dth;
        let kl = ms.kappa * dl / l;
        let two = cst::<S>(2.0);
        let three = cst::<S>(3.0);
        let ddth = -nudd + two * w * (dph * sp / cp - kl) - three * g * st * ct
            + u[1] / (ms.m_star * l * l * cp * cp);
        let ddph = -two * kl * dph - (w * w + three * g * ct * ct) * sp * cp + u[2] / (ms.m_star * l * l);
        let ddl = match self.input {
            LengthInput::Tension => {
                let bracket = dph * dph + w * w * cp * cp + g * (three * ct * ct * cp * cp - cst::<S>(1.0));
                (ms.kappa * ms.m_star * l * bracket - ms.dm_e / (two * self.l_ref) * dl * dl - u[0]) / ms.m_e
            }
            LengthInput::ReelAcceleration => u[0],
        };
        SVector::<S, 7>::from_column_slice(&[nud, dth, ddth, dph, ddph, dl, ddl])
    }
}
