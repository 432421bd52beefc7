//! The multibody tether converges to the rigid model at the derived rates (spec §2: "with EA →
//! large and a few beads it must approach the rigid model"), on a stiffness ladder (×10) and a
//! segment-length ladder (×½) of one orbit of reel-rate retrieval (10 km → 7.5 km at
//! Λ' = −0.02, φ swinging 0.05 rad). The full sweep is the example `multibody_convergence`.
//!
//! # Derivation of the rates
//!
//! With the reel rate prescribed, the rigid model's librations are
//! θ'' = −2(θ'+1)κΛ'/Λ − 3 sinθ cosθ (+ the φ terms), φ'' likewise with κΛ'/Λ, and its
//! deployer tension is the force holding the first mass moment beyond the deployer against the
//! gravity gradient and the centrifugal load.
//!
//! - **Stiffness.** Each segment is stretched by the static strain ε = T/EA, so the chord is
//!   l = (1+ε) l_u, and the multibody model starts with the chord equal to the rigid Λ. Hence
//!   ΔΛ(t) ≈ ε(t)Λ(t) − ε(0)Λ(0), **first order in 1/EA**, with that coefficient
//!   ([`stretch_prediction`]). The chord rate carries ε' on top of the reel rate, so the
//!   Coriolis forcing of θ and φ changes by η ≈ 2(θ'+1)(ε' + |Λ'| ε₀Λ₀/Λ²): first order. The
//!   tension follows the stretched length, ΔT/T ≈ ΔΛ/Λ: first order.
//! - **Segment length.** Each bead carries the material of the segment on its subsatellite side
//!   and segment 0's material is lumped into the mother, so the first mass moment beyond the
//!   deployer is short by ρ(l₀² + Nℓ²)/2 = (ρℓ l/2)(1 + l₀(l₀−ℓ)/(ℓ l)), l₀ ∈ [0.4ℓ, 1.5ℓ]:
//!   ΔT/T ≈ ρℓ/(2 m2), **first order in ℓ** ([`lumping_tension_prediction`]), plus a sawtooth
//!   of relative size ≤ 0.75 ℓ/l. The librations see the masses only through
//!   κ = l İ/(2 I l̇) = m₀ s_c l / I (İ = 2 l̇ m₀ s_c: every body but the mother moves out with
//!   the reel; the gravity-gradient torque of a straight line of masses is ∝ I, so I itself
//!   cancels). The mother's extra ρl₀ and the moment deficit move m₀ s_c and I by the same
//!   first-order fraction (up to m2/m1 ≈ 2 %), so κ — and θ, φ — are **second order in ℓ**.
//!   The chord length Λ is fixed by the reel and the stretch; ℓ moves it by < 1e-7.
//!
//! The orbit is 10⁴× the default radius (same nondimensional problem; see
//! [`Manoeuvre::retrieval`]) so that the third-order gravity, O(l/R), which the rigid model
//! leaves out and which neither EA nor ℓ removes, sits far below the differences measured
//! (at 400 km it floors |Δφ| at 6.6e-4 rad; the example prints that floor against R).
//! The tension is compared low-pass filtered (triangular kernel of 2 × P/20): that removes the
//! axial oscillation (periods ≤ 0.036 P for the stiffnesses here, leakage ≤ (P_ax/(πW))² ≤ 5 %
//! of its ≈ 1 % amplitude) and keeps the orbital-rate variation.
//!
//! An order from three rungs is the least-squares slope on log–log, so it is checked against
//! the prediction with a tolerance that the neglected terms cannot reach (argued per test),
//! together with monotone decrease and, where it is known, the coefficient.

use gnc_tether::convergence::{
    Differences, Manoeuvre, Track, differences, lumping_tension_prediction, multibody_track, observed_order,
    rigid_track, stretch_prediction,
};

const RADIUS_SCALE: f64 = 1e4;

struct Rung {
    track: Track,
    d: Differences,
    ea_n: f64,
}

fn ladder(m: &Manoeuvre, rigid: &Track, cases: &[(f64, f64)]) -> Vec<Rung> {
    cases
        .iter()
        .map(|&(stiffness, ell)| {
            let s = m.settings(stiffness, ell);
            let (track, _) = multibody_track(m, &s).unwrap();
            let d = differences(m, &track, rigid);
            Rung { track, d, ea_n: s.ea_n }
        })
        .collect()
}

/// Differences between consecutive rungs: what is common to all rungs (the O(l/R) floor, the
/// other parameter's error) cancels, leaving the error that the ladder refines.
fn consecutive(m: &Manoeuvre, rungs: &[Rung]) -> Vec<Differences> {
    rungs.windows(2).map(|w| differences(m, &w[0].track, &w[1].track)).collect()
}

fn decreasing(e: &[f64]) -> bool {
    e.windows(2).all(|w| w[1] < w[0])
}

fn assert_order(what: &str, h: &[f64], e: &[f64], predicted: f64, tol: f64) {
    let p = observed_order(h, e);
    eprintln!("{what}: {e:?} → order {p:.2} (predicted {predicted} ± {tol})");
    assert!(decreasing(e), "{what} does not decrease: {e:?}");
    assert!((p - predicted).abs() <= tol, "{what}: order {p:.3}, predicted {predicted} ± {tol}");
}

/// EA/T_scale ∈ {4e2, 4e3, 4e4} (static strain 3.8e-3 → 3.8e-5) at ℓ = 2000 m.
///
/// Tolerances. Λ: the order within ±0.1 and the coefficient within 5 % — the neglected terms
/// are O(ε) ≤ 0.4 % relative, the strain's fall along the tether (the beads' share of the load,
/// ≤ m_t/(2 m2) ≈ 2 %), the damping's c ε̇/EA (< 0.1 %) and ℓ's effect on Λ (< 1e-7, 1 % of the
/// stiffest rung's 8e-6). θ, φ, T̄ between rungs: order within ±0.2, a factor 10^0.2 = 1.6 on a
/// ×10 step, far beyond the O(ε) and filter-leakage (≤ 5 % at the softest rung) corrections.
/// θ is also held to the linear-response bound of its forcing η (below).
#[test]
fn elastic_error_is_first_order_in_one_over_ea() {
    let m = Manoeuvre::retrieval(1.0, RADIUS_SCALE);
    let rigid = rigid_track(&m).unwrap();
    let stiff = [4e2, 4e3, 4e4];
    let rungs = ladder(&m, &rigid, &stiff.map(|k| (k, 2000.0)));
    let inv: Vec<f64> = stiff.iter().map(|k| 1.0 / k).collect();
    let e_lam: Vec<f64> = rungs.iter().map(|r| r.d.lambda).collect();
    assert_order("ΔΛ vs rigid in 1/EA", &inv, &e_lam, 1.0, 0.1);
    for r in &rungs {
        let pred = stretch_prediction(&rigid, r.ea_n);
        eprintln!("ΔΛ {:.4e}, stretch prediction {pred:.4e}", r.d.lambda);
        assert!((r.d.lambda / pred - 1.0).abs() < 0.05, "ΔΛ {} vs the static stretch {pred}", r.d.lambda);
    }
    let c = consecutive(&m, &rungs);
    let h = &inv[..2];
    assert_order("Δθ between rungs in 1/EA", h, &c.iter().map(|d| d.theta).collect::<Vec<_>>(), 1.0, 0.2);
    assert_order("Δφ between rungs in 1/EA", h, &c.iter().map(|d| d.phi).collect::<Vec<_>>(), 1.0, 0.2);
    let dt: Vec<f64> = c.iter().map(|d| d.tension_rel).collect();
    assert_order("ΔT̄/T between rungs in 1/EA", h, &dt, 1.0, 0.2);
    // θ's elastic error against the bound of the linearised libration δθ'' + 3cos2θ δθ = η:
    // |δθ| ≤ (ν/√3) η_max, times Λ₀/Λ_end for the anti-damping 2|Λ'|/Λ of retrieval (angular
    // momentum kept while the inertia shrinks), η = 2(1+|θ'|)(ε' + |Λ'| ε₀Λ₀/Λ²), ε ∝ Λ.
    let (lam0, lam_end) = (rigid.lambda[0], *rigid.lambda.last().unwrap());
    let lam_rate = (lam0 - lam_end) / (2.0 * std::f64::consts::PI);
    let eps0 = rigid.tension[0] / rungs[0].ea_n;
    let eta = 2.0 * 1.1 * eps0 * lam_rate * (1.0 / lam0 + lam0 / (lam_end * lam_end));
    let bound = (lam0 / lam_end) * 2.0 * std::f64::consts::PI / 3f64.sqrt() * eta;
    eprintln!("elastic |Δθ| {:.3e} ≤ bound {bound:.3e}", c[0].theta);
    assert!(c[0].theta < bound, "elastic θ error {} above the bound {bound}", c[0].theta);
}

/// ℓ ∈ {4000, 2000, 1000} m (2 → 9 beads at the start) at EA/T_scale = 4e4 (strain 3.8e-5,
/// whose own errors are ≤ 2 % of the finest rung's).
///
/// Tolerances. T̄: order within ±0.3 and the coefficient ρℓ/(2m2) within [0.85, 1.05 + 0.75ℓ/l]
/// — the sawtooth term of the derivation (≤ 0.75 ℓ/l, 0.4 at the coarsest rung, which alone
/// lifts a three-rung slope by ≈ 0.15), the moment's m_t/2 in the denominator (−1 %), filter
/// leakage (< 1 %). θ: order 2 ± 0.3 — the O(ℓ²) coefficient depends on where each rung is in
/// its bead-removal cycle (l₀/ℓ at a given time differs between rungs), a ±20 % swing that
/// moves a ×2 slope by log₂1.2 ≈ 0.26, and the first-order residue is ≈ 2 % of it. φ is forced
/// by the same κ error times φ' (oscillating at 2n), which can cancel part of the leading term:
/// at least second order, order ≥ 2 − 0.3.
#[test]
fn lumping_error_is_first_order_in_tension_and_second_order_in_libration() {
    let m = Manoeuvre::retrieval(1.0, RADIUS_SCALE);
    let rigid = rigid_track(&m).unwrap();
    let ells = [4000.0, 2000.0, 1000.0];
    let rungs = ladder(&m, &rigid, &ells.map(|l| (4e4, l)));
    let e_t: Vec<f64> = rungs.iter().map(|r| r.d.tension_rel).collect();
    assert_order("ΔT̄/T vs rigid in ℓ", &ells, &e_t, 1.0, 0.3);
    let l_min = rigid.lambda.last().unwrap() * m.params.l_ref_m;
    for (ell, e) in ells.iter().zip(&e_t) {
        let ratio = e / lumping_tension_prediction(&m.params, *ell);
        eprintln!("ℓ {ell}: ΔT̄/T over ρℓ/(2 m2) = {ratio:.3}");
        assert!(ratio > 0.85 && ratio < 1.05 + 0.75 * ell / l_min, "ℓ {ell}: ratio {ratio}");
    }
    let e_th: Vec<f64> = rungs.iter().map(|r| r.d.theta).collect();
    assert_order("Δθ vs rigid in ℓ", &ells, &e_th, 2.0, 0.3);
    let c = consecutive(&m, &rungs);
    let h = &ells[..2];
    assert_order("Δθ between rungs in ℓ", h, &c.iter().map(|d| d.theta).collect::<Vec<_>>(), 2.0, 0.3);
    let c_phi: Vec<f64> = c.iter().map(|d| d.phi).collect();
    let p_phi = observed_order(h, &c_phi);
    eprintln!("Δφ between rungs in ℓ: {c_phi:?} → order {p_phi:.2} (predicted ≥ 2 − 0.3)");
    assert!(decreasing(&c_phi) && p_phi >= 1.7, "φ: order {p_phi}");
    // ℓ leaves Λ to the reel and the stretch: its effect is a few % of the stretch error here.
    for d in &c {
        assert!(
            d.lambda < 0.05 * rungs[2].d.lambda,
            "ℓ moved Λ by {} (stretch {})",
            d.lambda,
            rungs[2].d.lambda
        );
    }
}
