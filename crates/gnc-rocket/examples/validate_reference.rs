//! Validate the world against every reference trajectory in a folder (default: the shared
//! reference data) and print one line per file:
//! `cargo run --release -p gnc-rocket --example validate_reference [DIR [CONTACT_PGS_ITERATIONS]]`.
use gnc_rocket::env::EnvConfig;
use gnc_rocket::validate::{Reference, validate_with};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args().nth(1).unwrap_or_else(|| "../shared/data/rocket-reference/given".into());
    let mut cfg = EnvConfig::default();
    if let Some(n) = std::env::args().nth(2) {
        cfg.world.contact_pgs_iterations = n.parse()?;
    }
    let mut files: Vec<_> = std::fs::read_dir(&dir)?.filter_map(|e| e.ok()).map(|e| e.path()).collect();
    files.sort();
    let (mut ok, mut same_end) = (0, 0);
    for p in files.iter().filter(|p| p.extension().is_some_and(|e| e == "csv")) {
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        let r = validate_with(&Reference::parse(&name, &std::fs::read_to_string(p)?)?, &cfg)?;
        ok += usize::from(r.within_tolerance());
        same_end += usize::from(r.end == r.ref_end);
        println!(
            "{name:12} rows {:4} pos {:.4} ang {:.4} vel {:.4} om {:.4} fuel {:.1e} obs {:.4} contact {:?}/{:?} end {}/{} steps {}/{}",
            r.rows_compared,
            r.max_pos_err_m,
            r.max_angle_err_rad,
            r.max_vel_err_m_s,
            r.max_omega_err_rad_s,
            r.max_fuel_err_kg,
            r.max_obs_err,
            r.first_contact_step,
            r.ref_first_contact_step,
            r.end,
            r.ref_end,
            r.steps,
            r.ref_steps
        );
    }
    println!("within tolerance: {ok}, same end: {same_end}");
    Ok(())
}
