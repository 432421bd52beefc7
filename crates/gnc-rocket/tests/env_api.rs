//! The environment's Gymnasium semantics, input checking, determinism and batch stepping.

use gnc_rocket::BatchEnv;
use gnc_rocket::cases::{MAX_STEPS, benchmark_cases};
use gnc_rocket::env::{
    BargeMotion, Disturbances, EndReason, Env, EnvConfig, EnvError, ForcePulse, Gusts, InitialState,
    ObservationMode, ResetOptions, RocketEnv, TimeLimit, check_determinism,
};
use gnc_rocket::params::Preset;

fn noisy_config() -> EnvConfig {
    EnvConfig {
        thrust_noise: 0.5,
        disturbances: Disturbances {
            gusts: Some(Gusts { sigma_n: 8.0, time_constant_s: 0.5 }),
            barge: BargeMotion::Random { surge_m: 0.5, heave_m: 0.2, roll_m: 0.3, period_s: 6.0 },
            pulses: vec![ForcePulse { time_s: 0.5, force_n: [300.0, 0.0], steps: 2 }],
            ..Disturbances::default()
        },
        ..EnvConfig::default()
    }
}

fn policy(k: usize) -> [f64; 3] {
    [0.55 + 0.3 * ((k as f64) * 0.05).sin(), 0.8 * ((k as f64) * 0.11).cos(), 0.2 * ((k as f64) * 0.07).sin()]
}

fn trajectory(seed: u64) -> Vec<Vec<u64>> {
    let mut env = TimeLimit::new(RocketEnv::new(noisy_config()).unwrap(), 300);
    let (o, _) = env.reset(Some(seed), None).unwrap();
    let mut out = vec![o.as_slice().iter().map(|v| v.to_bits()).collect()];
    for k in 0..300 {
        let s = env.step(&policy(k)).unwrap();
        let mut row: Vec<u64> = s.obs.as_slice().iter().map(|v| v.to_bits()).collect();
        row.push(s.reward.to_bits());
        row.extend(s.info.state.iter().map(|v| v.to_bits()));
        out.push(row);
        if s.terminated || s.truncated {
            break;
        }
    }
    out
}

#[test]
fn same_seed_gives_bit_identical_trajectories() {
    let a = trajectory(11);
    assert!(a.len() > 50);
    assert_eq!(a, trajectory(11));
    assert_ne!(a, trajectory(12), "the seed must matter with noise, gusts and a random barge");
    let acts: Vec<[f64; 3]> = (0..200).map(policy).collect();
    let refs: Vec<&[f64; 3]> = acts.iter().collect();
    let first_diff = check_determinism(|| RocketEnv::new(noisy_config()).unwrap(), 5, None, &refs).unwrap();
    assert_eq!(first_diff, None);
}

#[test]
fn bad_actions_are_errors_and_never_reach_the_physics() {
    let mut env = RocketEnv::new(EnvConfig::default()).unwrap();
    env.reset(Some(1), None).unwrap();
    env.step(&[0.5, 0.0, 0.0]).unwrap();
    let before = env.world().vehicle_state();
    let t_before = env.world().time_s();
    for bad in [[f64::NAN, 0.0, 0.0], [0.5, f64::INFINITY, 0.0], [0.5, 0.0, f64::NEG_INFINITY]] {
        let e = env.step(&bad).unwrap_err();
        assert!(matches!(e, EnvError::NonFinite { .. }), "{e}");
    }
    assert_eq!(env.step_slice(&[0.5, 0.0]).unwrap_err(), EnvError::WrongLength(2));
    assert_eq!(env.step_slice(&[0.5, 0.0, 0.0, 1.0]).unwrap_err(), EnvError::WrongLength(4));
    assert_eq!(env.world().vehicle_state(), before);
    assert_eq!(env.world().time_s(), t_before);
    assert!(env.step_slice(&[0.5, 0.0, 0.0]).is_ok());
}

#[test]
fn out_of_range_actions_are_clipped_as_documented() {
    let lim = 15f64.to_radians();
    let run = |a: [f64; 3]| {
        let mut env = RocketEnv::new(EnvConfig::default()).unwrap();
        env.reset(Some(3), None).unwrap();
        let mut last = None;
        for _ in 0..20 {
            last = Some(env.step(&a).unwrap());
        }
        last.unwrap()
    };
    let clipped = run([2.5, -3.0, 7.0]);
    let edge = run([1.0, -1.0, lim]);
    assert!(clipped.info.clipped && !edge.info.clipped);
    assert_eq!(clipped.obs, edge.obs);
    let neg = run([-1.0, 0.0, 0.0]);
    assert_eq!(neg.info.thrust.main_n, 0.0);
    // The original's full thrust and side force: 0.6·864.762 N and 43.238 N.
    assert!((edge.info.thrust.main_n - 518.857).abs() < 1e-3);
    assert!((edge.info.thrust.side_n + 43.238).abs() < 1e-3);
}

#[test]
fn thesis_engine_levels_and_physical_throttle_through_the_env() {
    let first = |preset, a: [f64; 3]| {
        let mut env = RocketEnv::new(EnvConfig { preset, ..EnvConfig::default() }).unwrap();
        env.reset(Some(3), None).unwrap();
        env.step(&a).unwrap().info.thrust
    };
    // Thesis: the level jumps to 0.3 just above 0 and the side thrusters are dead below 0.5.
    let t = first(Preset::Thesis, [0.01, 0.4, 0.0]);
    assert!((t.main_level - 0.303).abs() < 1e-12 && (t.main_n - 864.762 * 0.303).abs() < 1e-2);
    assert_eq!(t.side_n, 0.0);
    assert!((t.fuel_burnt_kg - 0.009 * 0.303 / 0.6).abs() < 1e-12);
    let p = first(Preset::Physical, [0.01, 0.4, 0.0]);
    assert!((p.main_n - 0.01 * 518.857).abs() < 1e-2 && (p.side_n - 0.4 * 43.238).abs() < 1e-2);
}

#[test]
fn thesis_observation_and_free_fall_crash() {
    let cfg = EnvConfig { observation: ObservationMode::Thesis, ..EnvConfig::default() };
    let mut env = RocketEnv::new(cfg).unwrap();
    let (o, info) = env.reset(Some(0), None).unwrap();
    let o = o.as_slice().to_vec();
    assert_eq!(o.len(), 8);
    // Case 1: body origin created at (W/2, H); two steps of the reset protocol later it is a
    // fraction of a metre lower, and the body's −15 m/s is shared with legs and nozzle.
    let b = env.world().bodies_state().body;
    assert!(o[0].abs() < 1e-4);
    assert!((o[1] - ((b.z - 5.2 - 0.01) / 16.5 - 0.03)).abs() < 1e-12);
    assert!(b.z < 26.0 && b.z > 25.7, "{}", b.z);
    assert!((o[3] - b.vz * 13.0 / 60.0).abs() < 1e-12);
    assert!((b.vz + 13.3).abs() < 0.1, "{}", b.vz);
    assert_eq!(info.end, None);
    // Engines off: the vehicle falls onto the deck at over 15 m/s, the legs fold and the body
    // origin goes below the deck level (the original's t01_a).
    let mut last = None;
    for _ in 0..MAX_STEPS {
        let s = env.step(&[0.0, 0.0, 0.0]).unwrap();
        let done = s.terminated;
        last = Some(s);
        if done {
            break;
        }
    }
    let s = last.unwrap();
    assert!(s.terminated);
    let td = s.info.touchdown.expect("legs touched first");
    assert!(td.vz_m_s < -15.0, "{td:?}");
    assert_eq!(s.reward, -10.0);
    assert_eq!(s.info.end, Some(EndReason::Below));
    assert!(matches!(s.info.strict_verdict, gnc_rocket::verdict::StrictVerdict::NotLanded(_)));
    assert_eq!(env.step(&[0.0, 0.0, 0.0]).unwrap_err(), EnvError::EpisodeOver);
}

#[test]
fn pulse_disturbance_hits_at_its_time() {
    let opts = |f: f64| ResetOptions {
        initial: Some(InitialState::from_fractions([0.5, 0.8, 0.0, 0.0, 0.0, 0.0])),
        disturbances: Some(Disturbances {
            pulses: vec![ForcePulse { time_s: 1.0, force_n: [f, 0.0], steps: 1 }],
            ..Disturbances::default()
        }),
        ..ResetOptions::default()
    };
    // Physical preset: the pulse acts at the vehicle's centre of mass (no spin).
    let mut env = RocketEnv::new(EnvConfig { preset: Preset::Physical, ..EnvConfig::default() }).unwrap();
    let (_, i0) = env.reset(Some(0), Some(&opts(2000.0))).unwrap();
    let mut vx = vec![];
    let mut mass = vec![];
    for _ in 0..70 {
        let s = env.step(&[0.6, 0.0, 0.0]).unwrap();
        vx.push(s.info.state[2]);
        mass.push(s.info.mass_kg);
    }
    assert_eq!(i0.state[2], 0.0);
    // Steps 0..59 run before t = 1 s; step 60 carries the pulse: Δv = F dt / m.
    // The mass during step 60 (fuel has been burning since t = 0).
    let dv = 2000.0 / 60.0 / mass[59];
    assert!(vx[59].abs() < 1e-3 * dv, "{}", vx[59]);
    assert!((vx[60] - vx[59] - dv).abs() / dv < 0.01, "{} vs {dv}", vx[60]);
    // One step only: afterwards ẋ drifts only through the small attitude change the jolt
    // gave the hinged legs (no second pulse).
    assert!((vx[69] - vx[60]).abs() < 0.05 * dv, "{:?}", &vx[58..]);
    // Thesis preset: the original's pulse acts at the body's own centre of mass, 0.64 m above
    // the vehicle's, and also spins it: Δω ≈ F·0.64 m·dt / J.
    let mut env = RocketEnv::new(EnvConfig::default()).unwrap();
    env.reset(Some(0), Some(&opts(2000.0))).unwrap();
    let mut om = vec![];
    for _ in 0..62 {
        om.push(env.step(&[0.6, 0.0, 0.0]).unwrap().info.state[5]);
    }
    assert!(om[59].abs() < 0.01 && om[60] < -0.05 && om[61] < -0.05, "{:?}", &om[58..]);
}

#[test]
fn time_limit_truncates_and_batch_matches_serial() {
    let cases = benchmark_cases();
    let opts: Vec<ResetOptions> = cases.iter().take(4).map(|c| c.reset_options()).collect();
    let cfg = noisy_config();
    let mut batch = BatchEnv::new(&cfg, opts.clone(), 40, 100, 2).unwrap();
    let mut serial: Vec<TimeLimit<RocketEnv>> = opts
        .iter()
        .enumerate()
        .map(|(i, o)| {
            let mut e = TimeLimit::new(RocketEnv::new(cfg.clone()).unwrap(), 40);
            e.reset(Some(100 + i as u64), Some(o)).unwrap();
            e
        })
        .collect();
    for k in 0..40 {
        let acts: Vec<[f64; 3]> = (0..4).map(|i| policy(k + 7 * i)).collect();
        let b = batch.step(&acts).unwrap();
        for i in 0..4 {
            let s = serial[i].step(&acts[i]).unwrap();
            assert_eq!(b[i].obs, s.obs);
            assert_eq!(b[i].reward.to_bits(), s.reward.to_bits());
            assert_eq!(b[i].truncated, k == 39 && !s.terminated);
            if s.terminated {
                serial[i].reset(Some(100 + i as u64 + 4), Some(&opts[i])).unwrap();
            }
        }
    }
    assert!(batch.step(&[[0.0; 3]; 3]).is_err());
    assert!(batch.step(&[[0.0, f64::NAN, 0.0]; 4]).is_err());
}

#[test]
fn invalid_configuration_and_options_are_errors() {
    let e = RocketEnv::new(EnvConfig { thrust_noise: 2.0, ..EnvConfig::default() }).err().unwrap();
    assert!(e.to_string().contains("thrust_noise"), "{e}");
    let mut cfg = EnvConfig::default();
    cfg.world.dt_s = -1.0;
    assert!(RocketEnv::new(cfg).err().unwrap().to_string().contains("world.dt_s"));
    let mut env = RocketEnv::new(EnvConfig::default()).unwrap();
    let bad = ResetOptions {
        initial: Some(InitialState::from_fractions([0.5, f64::NAN, 0.0, 0.0, 0.0, 0.0])),
        ..ResetOptions::default()
    };
    assert!(env.reset(None, Some(&bad)).is_err());
    let bad = ResetOptions {
        disturbances: Some(Disturbances {
            gusts: Some(Gusts { sigma_n: 1.0, time_constant_s: 0.0 }),
            ..Disturbances::default()
        }),
        ..ResetOptions::default()
    };
    assert!(env.reset(None, Some(&bad)).unwrap_err().to_string().contains("gusts.time_constant_s"));
}

#[test]
fn every_benchmark_case_starts_where_the_spec_says() {
    // Physical preset: the whole vehicle starts at the requested state, body origin at (x·W, z·H).
    let cfg = EnvConfig { preset: Preset::Physical, ..EnvConfig::default() };
    let mut env = RocketEnv::new(cfg.clone()).unwrap();
    let w = cfg.world;
    for c in benchmark_cases() {
        let (_, i) = env.reset(Some(0), Some(&c.reset_options())).unwrap();
        let f = c.initial.to_fractions();
        let b = env.world().bodies_state().body;
        // rapier stores poses in f32: a few ulps at 26 m are ~1e-5 m.
        assert!((b.x - f[0] * w.width_m).abs() < 1e-4, "case {}", c.id);
        assert!((b.z - f[1] * w.height_m).abs() < 1e-4, "case {}", c.id);
        for k in 2..6 {
            assert!((i.state[k] - f[k]).abs() < 1e-5, "case {} component {k}: {}", c.id, i.state[k]);
        }
        // As the thesis's evaluation: the constant force acts from the second step, the pulse
        // only in the 60th.
        let mut f = vec![];
        for _ in 0..61 {
            f.push(env.step(&[0.6, 0.0, 0.0]).unwrap().info.disturbance_n[0]);
        }
        let constant = (19..=21).contains(&c.id);
        assert_eq!((f[0], f[1]), if constant { (0.0, 12.0) } else { (0.0, 0.0) }, "case {}", c.id);
        let pulse = if (22..=24).contains(&c.id) { 2000.0 } else { f[1] };
        assert_eq!((f[58], f[59], f[60]), (f[1], pulse, f[1]), "case {}", c.id);
    }
    // Thesis preset: the original's protocol shares the body's momentum with the legs and the
    // nozzle (30.58 kg in all, 25.22 kg moving): ż = −15 reads about −13.3 m/s at step 0, and a
    // little less when the body was turned alone (the joints' snap takes some: −12.9 at 10°).
    let mut env = RocketEnv::new(EnvConfig::default()).unwrap();
    for c in benchmark_cases() {
        env.reset(Some(0), Some(&c.reset_options())).unwrap();
        let b = env.world().bodies_state().body;
        let want = if c.initial.vz_m_s == -15.0 { -13.3 } else { -16.85 };
        assert!(b.vz > want - 0.1 && b.vz < want + 0.45, "case {}: {}", c.id, b.vz);
    }
}
