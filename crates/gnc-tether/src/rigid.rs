//! The straight, inelastic tether (spec §1).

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

impl Dynamics<4, 1> for ClassicTether {
    fn f<S: Scalar>(&self, _tau: S, x: &SVector<S, 4>, u: &SVector<S, 1>) -> SVector<S, 4> {
        let (th, dth, l, dl) = (x[0], x[1], x[2], x[3]);
        let (s, c) = (th.sin(), th.cos());
        let w = dth + cst::<S>(1.0);
        let ddth = -cst::<S>(2.0) * w * dl / l - cst::<S>(3.0) * s * c;
        let ddl = l * (w * w - cst::<S>(1.0) + cst::<S>(3.0) * c * c) - u[0];
        SVector::<S, 4>::new(dth, ddth, dl, ddl)
    }
}
