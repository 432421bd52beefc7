//! The thesis's own PID on the 24 thesis cases (thesis preset, the thesis evaluation loop), case
//! by case beside the original's run of the same controller on the original simulator
//! (`original_controllers.json`, zero-dispersion mode):
//! `cargo run --release -p gnc-rocket --example thesis_pid [PATH/original_controllers.json]`.
use gnc_rocket::cases::benchmark_cases;
use gnc_rocket::controllers::thesis_pid::ThesisPid;
use gnc_rocket::env::{Env, EnvConfig, ObservationMode, RocketEnv};

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "../shared/data/rocket-reference/original_controllers.json".into());
    let orig: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path)?)?;
    let per = &orig["results"]["pid"]["zero"]["per_test"];
    let cfg = EnvConfig { observation: ObservationMode::Thesis, ..EnvConfig::default() };
    let mut env = RocketEnv::new(cfg)?;
    let (mut same, mut landed, mut landed_orig) = (0, 0, 0);
    for case in benchmark_cases() {
        let (obs, _) = env.reset(Some(0), Some(&case.reset_options()))?;
        let mut pid = ThesisPid::default();
        let mut s: [f64; 8] = obs.as_slice().try_into()?;
        let mut info = None;
        for _ in 0..=1000 {
            let st = env.step(&pid.act(&s))?;
            s = st.obs.as_slice().try_into()?;
            let done = st.terminated;
            info = Some(st.info);
            if done {
                break;
            }
        }
        let i = info.expect("stepped");
        let verdict = match (s[6] > 0.5, s[7] > 0.5) {
            (true, true) => 1,
            (false, false) => -1,
            _ => 0,
        };
        let o = &per[case.id as usize - 1];
        let ov = o["landed"].as_i64().unwrap_or(9);
        same += usize::from(i64::from(verdict) == ov);
        landed += usize::from(verdict == 1);
        landed_orig += usize::from(ov == 1);
        println!(
            "test {:2}: ours {:+} {:>5} steps {:?} x {:6.2} fuel {:.3} cost {:.3} | original {:+} {:>5} steps {} x {:6.2} fuel {:.3} cost {:.3}",
            case.id,
            verdict,
            i.steps,
            i.end,
            env.world().bodies_state().body.x,
            i.fuel_used_kg,
            -i.final_cost,
            ov,
            o["env_steps"],
            o["end_reason"],
            o["final_state_world"]["x"].as_f64().unwrap_or(f64::NAN),
            o["fuel_used"].as_f64().unwrap_or(f64::NAN),
            o["final_cost"].as_f64().unwrap_or(f64::NAN),
        );
    }
    println!(
        "same verdict in {same}/24; landed (thesis verdict) ours {landed}/24, original {landed_orig}/24"
    );
    Ok(())
}
