//! The 24 benchmark cases under a simple hand-written law built on the design model (sink-rate
//! profile on the main engine, attitude hold on the gimbal, lateral PD on the side thrusters);
//! prints both verdicts per case. A demonstration of the environment API, not a tuned controller:
//! `cargo run --release -p gnc-rocket --example landing_cases`.
use gnc_rocket::cases::{MAX_STEPS, benchmark_cases};
use gnc_rocket::env::{Env, EnvConfig, RocketEnv, TimeLimit};
use gnc_rocket::model::DesignModel;
use gnc_rocket::verdict::{StrictVerdict, ThesisVerdict};
use gnc_rocket::world::actuators::main_command_for;

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let cfg = EnvConfig::default();
    let (preset, vp) = (cfg.preset, cfg.vehicle.clone());
    let mut env = TimeLimit::new(RocketEnv::new(cfg)?, MAX_STEPS);
    let (mut thesis, mut strict) = (0, 0);
    for case in benchmark_cases() {
        let (_, mut info) = env.reset(Some(u64::from(case.id)), Some(&case.reset_options()))?;
        loop {
            let d = DesignModel::from_world(env.inner.world());
            let s = info.state;
            let h = s[1] - 3.8; // centre of mass height above its resting height on the legs
            let vz_ref = -(0.6 * h).clamp(0.8, 15.0);
            let fe = d.mass_kg * (d.gravity_m_s2 + 3.0 * (vz_ref - s[3])) / s[4].cos().max(0.7);
            let theta_ref = (0.02 * s[0] + 0.08 * s[2]).clamp(-0.15, 0.15);
            let alpha = -9.0 * (s[4] - theta_ref) - 6.0 * s[5];
            let phi = d.inertia_kgm2 * alpha / (fe.max(50.0) * d.l1_m);
            let side = (-0.3 * s[0] - 0.8 * s[2]).clamp(-1.0, 1.0);
            // φ deflects the thrust towards body +x: the nozzle turns by −φ.
            let st = env.step(&[main_command_for(preset, &vp, fe), side, -phi])?;
            info = st.info;
            if st.terminated || st.truncated {
                break;
            }
        }
        if info.end.is_none() {
            println!(
                "  not at rest after {} steps: ẋ {:.4} ż {:.4} θ̇ {:.4}",
                info.steps, info.state[2], info.state[3], info.state[5]
            );
        }
        thesis += u32::from(info.thesis_verdict == ThesisVerdict::Landed);
        strict += u32::from(info.strict_verdict == StrictVerdict::Landed);
        println!(
            "case {:2}: {:?}, thesis {:?}, strict {:?}, touchdown {:?}, cost {:.2}",
            case.id,
            info.end,
            info.thesis_verdict,
            info.strict_verdict,
            info.touchdown.map(|t| (t.vx_m_s, t.vz_m_s)),
            info.final_cost
        );
    }
    println!("landed: thesis {thesis}/24, strict {strict}/24");
    Ok(())
}
