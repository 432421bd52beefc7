//! Diagnostic: after touchdown, how the landed vehicle moves (per body speeds, leg angles,
//! contacts, solver effort): `cargo run --release -p gnc-rocket --example landing_rest [TEST] [STEPS]`.
use gnc_rocket::cases::benchmark_cases;
use gnc_rocket::controllers::thesis_pid::ThesisPid;
use gnc_rocket::env::{Env, EnvConfig, ObservationMode, RocketEnv};

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let test: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(2);
    let print_every: u64 = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let cfg = EnvConfig { observation: ObservationMode::Thesis, ..EnvConfig::default() };
    let mut env = RocketEnv::new(cfg)?;
    let case = &benchmark_cases()[test - 1];
    let (obs, _) = env.reset(Some(0), Some(&case.reset_options()))?;
    let mut pid = ThesisPid::default();
    let mut s: [f64; 8] = obs.as_slice().try_into()?;
    let mut td = None;
    for k in 1..=1001u64 {
        let st = env.step(&pid.act(&s))?;
        s = st.obs.as_slice().try_into()?;
        let w = env.world();
        let c = w.contacts();
        if td.is_none() && (c.left_leg || c.right_leg) {
            td = Some(k);
        }
        if td.is_some_and(|k0| (k - k0) % print_every == 0 || st.terminated) {
            {
                let b = w.bodies_state();
                let sp = |x: &gnc_rocket::world::BodyState| x.vx.hypot(x.vz);
                let la = w.leg_angles_rad();
                let f = w.feet();
                println!(
                    "{k:4} v[b,l-,l+,n] {:.4} {:.4} {:.4} {:.4} w {:+.4} {:+.4} {:+.4} {:+.4} | legs {:.3} {:.3} deg | feet x {:.4} {:.4} z {:.4} {:.4} | c {}{} | pgs {} | noz {:+.4} th {:+.5} x {:.5} z {:.5}",
                    sp(&b.body),
                    sp(&b.legs[0]),
                    sp(&b.legs[1]),
                    sp(&b.nozzle),
                    b.body.omega,
                    b.legs[0].omega,
                    b.legs[1].omega,
                    b.nozzle.omega,
                    la[0].to_degrees(),
                    la[1].to_degrees(),
                    f[0][0],
                    f[1][0],
                    f[0][1],
                    f[1][1],
                    u8::from(c.left_leg),
                    u8::from(c.right_leg),
                    w.last_solver_iterations().0,
                    (b.nozzle.angle - b.body.angle).to_degrees(),
                    b.body.angle.to_degrees(),
                    b.body.x,
                    b.body.z,
                );
            }
        }
        if st.terminated {
            println!("end {:?} at {k}", st.info.end);
            break;
        }
    }
    Ok(())
}
