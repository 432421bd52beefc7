//! Run the built-in demo scenarios and write their files under a folder:
//! `cargo run --release -p gnc-rocket --example rocket_scenarios -- OUT_DIR`.
use gnc_rocket::scenario::{FreefallScenario, HoverScenario};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "gnc-out".into()));
    let runs = [
        ("rocket-freefall", FreefallScenario::default().run("rocket-freefall", 1)?),
        ("rocket-hover", HoverScenario::default().run("rocket-hover", 1)?),
    ];
    for (name, (summary, out)) in runs {
        out.commit(&dir.join(name))?;
        println!("{name}: {:?} {:?} -> {:?}", summary.metrics, summary.counts, summary.files);
    }
    Ok(())
}
