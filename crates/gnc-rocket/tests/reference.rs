//! The thesis preset against the original simulator's own trajectories
//! (`shared/data/rocket-reference/given/*.csv`, 6 start states × 4 action schedules, recorded from
//! arex18/rocket-lander at its thesis commit on Box2D 2.3.10).
//!
//! The data sit beside the repository (`../shared/` of the checkout, as CI lays it out); set
//! `GNC_ROCKET_REFERENCE` to another folder. Without the data the tests say so and pass, except
//! under CI (`CI` set), where missing data is a failure.

use gnc_rocket::cases::benchmark_cases;
use gnc_rocket::env::{Env, EnvConfig, InitialState, ResetOptions, RocketEnv};
use gnc_rocket::params::Preset;
use gnc_rocket::validate::{Reference, validate};
use std::path::PathBuf;

fn reference_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("GNC_ROCKET_REFERENCE").map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/rocket-reference/given")
    });
    if dir.is_dir() {
        return Some(dir);
    }
    assert!(std::env::var_os("CI").is_none(), "reference data not found at {}", dir.display());
    eprintln!("reference data not found at {}: skipped", dir.display());
    None
}

fn load(dir: &std::path::Path, name: &str) -> Reference {
    let p = dir.join(name);
    Reference::parse(name, &std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display())))
        .unwrap()
}

const FILES: [&str; 6] = ["hover", "t01", "t05", "t12", "t17", "t24"];

#[test]
fn thesis_preset_reproduces_the_original_before_touchdown() {
    let Some(dir) = reference_dir() else { return };
    let (mut within, mut same_end, mut n) = (0, 0, 0);
    for case in FILES {
        for sched in ["a", "b", "c", "e"] {
            let name = format!("{case}_{sched}.csv");
            let r = validate(&load(&dir, &name), Preset::Thesis).unwrap();
            eprintln!(
                "{name}: rows {} pos {:.4} m angle {:.4} rad vel {:.4} m/s fuel {:.1e} kg obs {:.4}; contact {:?}/{:?}; end {}/{}",
                r.rows_compared,
                r.max_pos_err_m,
                r.max_angle_err_rad,
                r.max_vel_err_m_s,
                r.max_fuel_err_kg,
                r.max_obs_err,
                r.first_contact_step,
                r.ref_first_contact_step,
                r.end,
                r.ref_end
            );
            n += 1;
            assert!(r.rows_compared > 50, "{name}");
            within += usize::from(r.within_tolerance());
            same_end += usize::from(r.end == r.ref_end);
            // The first leg contact is found in the same step (±1) wherever the original had one.
            if let Some(k) = r.ref_first_contact_step {
                let ours = r.first_contact_step.expect("a contact");
                assert!(ours.abs_diff(k) <= 1, "{name}: contact at {ours}, original {k}");
            }
        }
    }
    assert_eq!(n, 24);
    assert!(within >= 22, "only {within}/24 files within 0.1 m, 0.02 rad, 0.1 m/s, 1e-3 kg");
    assert!(same_end >= 20, "only {same_end}/24 files end as the original's");
}

#[test]
fn reset_protocol_gives_the_originals_row_zero() {
    let Some(dir) = reference_dir() else { return };
    let cases = benchmark_cases();
    let hover = InitialState::from_fractions([0.5, 0.8, 0.0, 0.0, 0.0, 0.0]);
    for (name, init) in [
        ("t01", cases[0].initial),
        ("t05", cases[4].initial),
        ("t12", cases[11].initial),
        ("t17", cases[16].initial),
        ("t24", cases[23].initial),
        ("hover", hover),
    ] {
        let start = load(&dir, &format!("{name}_a.csv")).start(0).bodies.body;
        let mut env = RocketEnv::new(EnvConfig::default()).unwrap();
        env.reset(Some(0), Some(&ResetOptions { initial: Some(init), ..ResetOptions::default() })).unwrap();
        let b = env.world().bodies_state().body;
        let dp = (b.x - start.x).hypot(b.z - start.z);
        let dv = (b.vx - start.vx).hypot(b.vz - start.vz);
        eprintln!(
            "{name}: Δpos {dp:.4} m, Δangle {:.4} rad, Δvel {dv:.4} m/s, vz {:.3} (original {:.3})",
            (b.angle - start.angle).abs(),
            b.vz,
            start.vz
        );
        assert!(dp < 0.02 && (b.angle - start.angle).abs() < 0.005 && dv < 0.1, "{name}: {b:?} vs {start:?}");
    }
    // t01: the body's −15 m/s becomes −13.3 m/s once shared with legs and nozzle; t05: the body
    // turned alone by −5° sets the vehicle spinning at about −0.117 rad/s.
    let mut env = RocketEnv::new(EnvConfig::default()).unwrap();
    env.reset(Some(0), Some(&cases[0].reset_options())).unwrap();
    assert!((env.world().bodies_state().body.vz + 13.297).abs() < 0.1);
    env.reset(Some(0), Some(&cases[4].reset_options())).unwrap();
    let mut omega = 0.0;
    for _ in 0..30 {
        omega = env.step(&[0.0, 0.0, 0.0]).unwrap().info.state[5];
    }
    assert!((omega + 0.117).abs() < 0.01, "t05 spin {omega}");
}

#[test]
fn bad_reference_files_are_clear_errors() {
    let header = gnc_rocket::validate::REQUIRED_COLUMNS.join(",");
    let row = vec!["0"; gnc_rocket::validate::REQUIRED_COLUMNS.len()].join(",");
    let e = Reference::parse("x.csv", &format!("{header}\n{row}\n{}\n", row.replacen('0', "abc", 1)))
        .unwrap_err();
    assert_eq!(e.to_string(), "x.csv:3: column `step` = \"abc\" is not a finite number");
    let e = Reference::parse("x.csv", &format!("{header}\n0,1\n")).unwrap_err();
    assert!(e.to_string().contains("x.csv:2: 2 cells"), "{e}");
    let short = header.replace(",fuel,", ",");
    assert!(Reference::parse("x.csv", &short).unwrap_err().to_string().contains("missing column `fuel`"));
    // A start whose mass is zero is refused by the environment, not simulated.
    let r = Reference::parse("x.csv", &format!("{header}\n{row}\n")).unwrap();
    assert!(validate(&r, Preset::Thesis).unwrap_err().to_string().contains("recorded"));
}

#[test]
fn the_thesis_pid_lands_as_it_did_on_the_original() {
    let Some(dir) = reference_dir() else { return };
    let path = dir.join("../original_controllers.json");
    let orig: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let per = &orig["results"]["pid"]["zero"]["per_test"];
    let cfg = EnvConfig { observation: gnc_rocket::env::ObservationMode::Thesis, ..EnvConfig::default() };
    let mut env = RocketEnv::new(cfg).unwrap();
    let mut same = 0;
    for case in benchmark_cases() {
        let (obs, _) = env.reset(Some(0), Some(&case.reset_options())).unwrap();
        let mut pid = gnc_rocket::controllers::thesis_pid::ThesisPid::default();
        let mut s: [f64; 8] = obs.as_slice().try_into().unwrap();
        let mut info = None;
        // The thesis evaluation stops at done or after 1001 steps.
        for _ in 0..=1000 {
            let st = env.step(&pid.act(&s)).unwrap();
            s = st.obs.as_slice().try_into().unwrap();
            let done = st.terminated;
            info = Some(st.info);
            if done {
                break;
            }
        }
        let i = info.unwrap();
        let verdict = i64::from(s[6] > 0.5) + i64::from(s[7] > 0.5) - 1;
        let o = &per[case.id as usize - 1];
        let (x0, f0) = (o["final_state_world"]["x"].as_f64().unwrap(), o["fuel_used"].as_f64().unwrap());
        let x = env.world().bodies_state().body.x;
        eprintln!(
            "test {}: verdict {verdict}/{}, x {x:.2}/{x0:.2}, fuel {:.3}/{f0:.3}",
            case.id, o["landed"], i.fuel_used_kg
        );
        same += usize::from(Some(verdict) == o["landed"].as_i64());
        // The closed loop follows the original's: where the vehicle ends up and the fuel it took.
        assert!((x - x0).abs() < 1.0, "test {}: final x {x} vs {x0}", case.id);
        assert!((i.fuel_used_kg - f0).abs() < 0.05 * f0, "test {}: fuel {} vs {f0}", case.id, i.fuel_used_kg);
    }
    assert!(same >= 20, "same thesis verdict in only {same}/24 tests");
}
