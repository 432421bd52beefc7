//! Convergence of the multibody tether to the rigid model: one orbit of reel-rate retrieval
//! (10 km → 7.5 km at Λ' = −0.02, 0.05 rad out-of-plane swing) run with the multibody model on
//! a ladder of axial stiffnesses (×10) and segment lengths (×½), each compared against the
//! rigid model (θ, φ, Λ and the low-pass-filtered deployer tension; see `gnc_tether::convergence`).
//!
//! ```text
//! cargo run --release -p gnc-tether --example multibody_convergence -- [CSV] [--quick]
//! ```
//!
//! Prints the table, the observed orders (least-squares slopes on log–log) next to the
//! predicted ones, and the third-order-gravity floor at the default orbit; writes one CSV row
//! per case to `CSV` (default `multibody_convergence.csv`). `--quick` drops the stiffest and the
//! finest rung (about 2 s instead of about 20 s).
//!
//! Predicted orders (derivations in `tests/multibody_convergence.rs`):
//!
//! | quantity | in 1/EA | in ℓ |
//! |----------|---------|------|
//! | θ, φ     | 1 (stretch rate in Λ'/Λ) | 2 (κ = l İ/(2 I l̇): the lumping's O(ℓ) errors cancel) |
//! | Λ        | 1 (static strain)        | — (below 1e-7) |
//! | T̄        | 1 (T ∝ stretched l)      | 1 (first mass moment short by ρ l ℓ/2) |
//!
//! The sweep runs on an orbit of 1000× the default radius (same nondimensional problem) so
//! the O(l/R) third-order gravity, which the rigid model leaves out and which no EA or ℓ
//! removes, sits below the smallest difference; the last table shows that floor.

use gnc_tether::convergence::{
    Differences, Manoeuvre, RunInfo, Track, differences, multibody_track, observed_order, rigid_track,
};
use gnc_tether::params::TetherParams;
use std::io::Write;

/// The radius scale of the sweep's orbit (l/R ≈ 1.5e-7).
const RADIUS_SCALE: f64 = 10000.0;

struct Case {
    stiffness: f64,
    /// EA of the same nondimensional stiffness at 400 km (N).
    ea_n: f64,
    ell: f64,
    /// Static strain at the start, T₀/EA.
    strain0: f64,
    info: RunInfo,
    d: Differences,
    secs: f64,
    track: Track,
}

fn run(m: &Manoeuvre, rigid: &Track, stiffness: f64, ell: f64) -> Result<Case, Box<dyn std::error::Error>> {
    let s = m.settings(stiffness, ell);
    // The same nondimensional stiffness on the default 400 km orbit, for reading the table.
    let ea_n = stiffness * TetherParams::with_tether_mass().tension_scale_n();
    let t = std::time::Instant::now();
    let (track, info) = multibody_track(m, &s)?;
    let secs = t.elapsed().as_secs_f64();
    let d = differences(m, &track, rigid);
    Ok(Case { stiffness, ea_n, ell, strain0: rigid.tension[0] / s.ea_n, info, d, secs, track })
}

fn quantities(d: &Differences) -> [f64; 4] {
    [d.theta, d.phi, d.lambda, d.tension_rel]
}

const NAMES: [&str; 4] = ["θ", "φ", "Λ", "T̄"];

fn print_table(cases: &[Case]) {
    println!(
        "{:>8} {:>10} {:>9} {:>6} {:>7} {:>10} {:>10} {:>10} {:>10} {:>10} {:>8} {:>6}",
        "EA/Tsc",
        "EA400 (N)",
        "strain",
        "ℓ (m)",
        "beads",
        "max|Δθ|",
        "max|Δφ|",
        "max|ΔΛ|",
        "ΔT̄/T",
        "ΔT/T raw",
        "evals",
        "s"
    );
    for c in cases {
        println!(
            "{:>8.0e} {:>10.3e} {:>9.2e} {:>6.0} {:>3}→{:<3} {:>10.3e} {:>10.3e} {:>10.3e} {:>10.3e} {:>10.3e} {:>8} {:>6.2}",
            c.stiffness,
            c.ea_n,
            c.strain0,
            c.ell,
            c.info.beads.0,
            c.info.beads.1,
            c.d.theta,
            c.d.phi,
            c.d.lambda,
            c.d.tension_rel,
            c.d.tension_raw_rel,
            c.info.evaluations,
            c.secs
        );
    }
}

/// Orders along one ladder: the slope of the differences from the rigid model, and of the
/// differences between consecutive rungs (which cancel any error common to all rungs).
fn print_orders(m: &Manoeuvre, label: &str, ladder: &[&Case], h: &[f64], predicted: [&str; 4]) {
    println!("\n{label}: observed order (fit on log–log) vs predicted");
    for (q, name) in NAMES.iter().enumerate() {
        let e: Vec<f64> = ladder.iter().map(|c| quantities(&c.d)[q]).collect();
        let selfd: Vec<f64> =
            ladder.windows(2).map(|w| quantities(&differences(m, &w[0].track, &w[1].track))[q]).collect();
        println!(
            "  {name}: vs rigid {:>5.2}, consecutive rungs {:>5.2}; predicted {}",
            observed_order(h, &e),
            observed_order(&h[..h.len() - 1], &selfd),
            predicted[q]
        );
    }
}

fn write_csv(path: &str, cases: &[Case]) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        f,
        "stiffness_nd,ea_n_at_400km,strain0,segment_length_m,beads_start,beads_end,dtheta_rad,dphi_rad,dlambda,dtension_rel_filtered,dtension_rel_raw,evaluations,seconds"
    )?;
    for c in cases {
        writeln!(
            f,
            "{},{},{},{},{},{},{},{},{},{},{},{},{}",
            c.stiffness,
            c.ea_n,
            c.strain0,
            c.ell,
            c.info.beads.0,
            c.info.beads.1,
            c.d.theta,
            c.d.phi,
            c.d.lambda,
            c.d.tension_rel,
            c.d.tension_raw_rel,
            c.info.evaluations,
            c.secs
        )?;
    }
    Ok(())
}

/// The third-order-gravity floor: the same middle case on orbits of 1, 10, 100, 1000× the
/// default radius; the rigid model's O(l/R) error falls with the radius, the rest does not.
fn print_floor() -> Result<(), Box<dyn std::error::Error>> {
    println!("\nthird-order gravity floor (EA/Tsc = 4e4, ℓ = 2000 m): differences vs R/R_400km");
    for q in [1.0, 10.0, 100.0, 1000.0, 10000.0] {
        let m = Manoeuvre::retrieval(1.0, q);
        let c = run(&m, &rigid_track(&m)?, 4e4, 2000.0)?;
        let l_over_r = m.init.length / m.params.semi_major_axis_m();
        println!(
            "  R×{q:<5} l/R {l_over_r:.1e}: |Δθ| {:.3e}  |Δφ| {:.3e}  |ΔΛ| {:.3e}  ΔT̄/T {:.3e}",
            c.d.theta, c.d.phi, c.d.lambda, c.d.tension_rel
        );
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    let path = args.iter().find(|a| !a.starts_with("--")).map_or("multibody_convergence.csv", |s| s.as_str());
    let (stiff, ells): (&[f64], &[f64]) = if quick {
        (&[4e2, 4e3, 4e4], &[4000.0, 2000.0, 1000.0])
    } else {
        (&[4e2, 4e3, 4e4, 4e5], &[4000.0, 2000.0, 1000.0, 500.0])
    };
    let m = Manoeuvre::retrieval(1.0, RADIUS_SCALE);
    let rigid = rigid_track(&m)?;
    let mut cases = Vec::new();
    for &k in stiff {
        for &ell in ells {
            cases.push(run(&m, &rigid, k, ell)?);
        }
    }
    println!(
        "one orbit of retrieval, Λ 0.5 → {:.3}, R = {RADIUS_SCALE}× default",
        rigid.lambda.last().unwrap()
    );
    print_table(&cases);
    let finest = *ells.last().unwrap();
    let stiffest = *stiff.last().unwrap();
    let by_ea: Vec<&Case> = cases.iter().filter(|c| c.ell == finest).collect();
    let inv_k: Vec<f64> = by_ea.iter().map(|c| 1.0 / c.stiffness).collect();
    print_orders(&m, &format!("in 1/EA at ℓ = {finest} m"), &by_ea, &inv_k, ["1", "1", "1", "1"]);
    let by_ell: Vec<&Case> = cases.iter().filter(|c| c.stiffness == stiffest).collect();
    let h: Vec<f64> = by_ell.iter().map(|c| c.ell).collect();
    print_orders(&m, &format!("in ℓ at EA/Tsc = {stiffest:.0e}"), &by_ell, &h, ["2", "2", "— (≲1e-7)", "1"]);
    println!(
        "\n(\"vs rigid\" includes the other parameter's error, which no rung of this ladder removes —\n \
         e.g. T̄ in 1/EA is lumping-bound at ℓ = {finest} m; \"consecutive rungs\" cancels it.)"
    );
    print_floor()?;
    write_csv(path, &cases)?;
    println!("\nwrote {path}");
    Ok(())
}
