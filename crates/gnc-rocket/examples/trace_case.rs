//! Trace one thesis case under one controller: the state and the action every `EVERY` steps.
//! `cargo run --release -p gnc-rocket --example trace_case -- pid 14 [thesis|physical] [EVERY]
//! [DESIGN-JSON]` (DESIGN-JSON: e.g. `'{"pid": {"attitude_rise_s": 0.8}}'`).
use gnc_rocket::cases::benchmark_cases;
use gnc_rocket::controllers::{ControlInput, ControllerKind};
use gnc_rocket::env::{Env, RocketEnv};
use gnc_rocket::eval::EvalOptions;
use gnc_rocket::params::Preset;

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let mut args = std::env::args().skip(1);
    let kind = ControllerKind::parse(&args.next().unwrap_or_else(|| "pid".into()))?;
    let id: u32 = args.next().unwrap_or_else(|| "1".into()).parse()?;
    let preset = Preset::parse(&args.next().unwrap_or_else(|| "thesis".into()))?;
    let every: u64 = args.next().unwrap_or_else(|| "5".into()).parse()?;
    let designs = match args.next() {
        Some(j) => serde_json::from_str(&j)?,
        None => Default::default(),
    };
    let cfg = EvalOptions { preset, ..EvalOptions::default() }.env_config();
    let case = benchmark_cases().into_iter().find(|c| c.id == id).ok_or("no such case (1–24)")?;
    let mut ctl = kind.build_with(&cfg, &designs)?;
    let mut env = RocketEnv::new(cfg)?;
    let (_, mut info) = env.reset(Some(u64::from(id)), Some(&case.reset_options()))?;
    ctl.reset(&ControlInput::new(env.world(), &info));
    println!("step      x      z     ẋ      ż    θ°   θ̇°/s | main  side nozzle | F_E N  F_S N  ψ°");
    loop {
        let a = ctl.act(&ControlInput::new(env.world(), &info));
        let st = env.step(&a)?;
        let (s, t) = (info.state, st.info.thrust);
        if info.steps % every.max(1) == 0 {
            println!(
                "{:4} {:6.2} {:6.2} {:5.2} {:6.2} {:5.1} {:6.1} | {:4.2} {:5.2} {:6.2} | {:5.0} {:6.1} {:5.1}",
                info.steps,
                s[0],
                s[1],
                s[2],
                s[3],
                s[4].to_degrees(),
                s[5].to_degrees(),
                a[0],
                a[1],
                a[2],
                t.main_n,
                t.side_n,
                t.nozzle_angle_rad.to_degrees()
            );
        }
        info = st.info;
        if st.terminated || st.truncated {
            println!(
                "end {:?}: thesis {:?}, strict {:?}",
                info.end, info.thesis_verdict, info.strict_verdict
            );
            return Ok(());
        }
    }
}
