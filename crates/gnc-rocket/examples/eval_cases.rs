//! Evaluate one controller on the thesis cases and print one line per case:
//! `cargo run --release -p gnc-rocket --example eval_cases -- mpc [thesis|physical] [DESIGN-JSON]`
//! (DESIGN-JSON: e.g. `'{"mpc": {"horizon": 30}}'`).
use gnc_rocket::controllers::ControllerKind;
use gnc_rocket::eval::{EvalOptions, evaluate};
use gnc_rocket::params::Preset;

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let mut args = std::env::args().skip(1);
    let controller = ControllerKind::parse(&args.next().unwrap_or_else(|| "mpc".into()))?;
    let preset = Preset::parse(&args.next().unwrap_or_else(|| "thesis".into()))?;
    let designs = match args.next() {
        Some(j) => serde_json::from_str(&j)?,
        None => Default::default(),
    };
    let (r, _) = evaluate(&EvalOptions { controller, preset, designs, ..EvalOptions::default() })?;
    for c in &r.cases {
        println!(
            "case {:2}: {:?} strict {} {:?} td ({:?}, {:?}) fuel {:.2} cost {:.2} steps {} end {:?} fb {} x {:.2}",
            c.case,
            c.thesis_verdict,
            c.strict_landed,
            c.strict_failure,
            c.touchdown_vx.map(|v| (v * 100.0).round() / 100.0),
            c.touchdown_vz.map(|v| (v * 100.0).round() / 100.0),
            c.fuel,
            c.final_cost,
            c.steps,
            c.end,
            c.fallbacks,
            c.final_x_m
        );
    }
    println!("{:?}", r.summary);
    Ok(())
}
