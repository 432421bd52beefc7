//! `gnc validate rocket FILE.csv [--preset thesis|physical] [--json]`: re-simulate a recorded
//! trajectory of the original simulator (or any file in its format) and report how closely the
//! world follows it (see `gnc_rocket::validate`).

use gnc_rocket::params::Preset;
use gnc_rocket::validate::{Reference, validate};
use std::path::PathBuf;

/// What to validate.
#[derive(Clone, Debug, PartialEq, Eq, clap::Subcommand)]
pub enum ValidateWhat {
    /// A rocket trajectory CSV (columns as in shared/data/rocket-reference/README.md).
    Rocket(RocketArgs),
}

/// Arguments of `gnc validate rocket`.
#[derive(Clone, Debug, PartialEq, Eq, clap::Args)]
pub struct RocketArgs {
    /// The trajectory file.
    pub file: PathBuf,
    /// Behaviour preset of the world: thesis (the original's) or physical.
    #[arg(long, default_value = "thesis")]
    pub preset: String,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    pub json: bool,
}

/// Run `gnc validate`: the exit code (0 compared; 2 bad input: missing or malformed file, unknown
/// preset), errors on stderr as one line naming the file.
pub fn run(what: &ValidateWhat) -> i32 {
    let ValidateWhat::Rocket(a) = what;
    let preset = match Preset::parse(&a.preset) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: --{e}");
            return 2;
        }
    };
    let name = a.file.display().to_string();
    let text = match std::fs::read_to_string(&a.file) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {name}: {e}");
            return 2;
        }
    };
    let report = match Reference::parse(&name, &text).and_then(|r| validate(&r, preset)) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    };
    if a.json {
        println!("{}", serde_json::to_string(&report).expect("serialisable"));
    } else {
        let within = if report.within_tolerance() { "within" } else { "outside" };
        println!(
            "{name}: {} rows before the first leg contact compared ({within} 0.1 m, 0.02 rad, 0.1 m/s, 1e-3 kg)",
            report.rows_compared
        );
        println!(
            "  max error: body origin {:.4} m, angle {:.4} rad, velocity {:.4} m/s, rate {:.4} rad/s, fuel {:.2e} kg, observation {:.4}",
            report.max_pos_err_m,
            report.max_angle_err_rad,
            report.max_vel_err_m_s,
            report.max_omega_err_rad_s,
            report.max_fuel_err_kg,
            report.max_obs_err
        );
        let step = |s: Option<usize>| s.map_or("none".to_string(), |k| k.to_string());
        println!(
            "  first leg contact: step {} (file: {}); end: {} after {} steps (file: {} after {})",
            step(report.first_contact_step),
            step(report.ref_first_contact_step),
            report.end,
            report.steps,
            report.ref_end,
            report.ref_steps
        );
    }
    0
}
