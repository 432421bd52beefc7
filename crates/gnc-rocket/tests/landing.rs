//! End-to-end: contacts, friction, rest detection and both verdicts on real episodes.

use gnc_rocket::env::{
    BargeKeyframe, BargeMotion, Disturbances, EndReason, Env, EnvConfig, InitialState, ResetOptions,
    RocketEnv,
};
use gnc_rocket::model::DesignModel;
use gnc_rocket::verdict::{StrictFailure, StrictVerdict, ThesisVerdict};
use gnc_rocket::world::BargeState;
use gnc_rocket::world::actuators::main_command_for;

/// Descend at `sink` m/s (PD on the sink rate around the design model's equilibrium thrust,
/// attitude hold through the gimbal, lateral position through the side thrusters).
fn descend(env: &mut RocketEnv, x0: f64, sink: f64) -> gnc_rocket::Step<gnc_rocket::Obs, gnc_rocket::Info> {
    let opts = ResetOptions {
        initial: Some(InitialState::from_fractions([x0, 0.45, 0.0, -sink, 0.0, 0.0])),
        ..ResetOptions::default()
    };
    let (_, mut info) = env.reset(Some(0), Some(&opts)).unwrap();
    for _ in 0..2000 {
        let d = DesignModel::from_world(env.world());
        let s = info.state;
        let fe = d.mass_kg * (d.gravity_m_s2 + 4.0 * (-sink - s[3])) / s[4].cos();
        let alpha = -16.0 * s[4] - 8.0 * s[5];
        let phi = d.inertia_kgm2 * alpha / (fe.max(1.0) * d.l1_m);
        let side = (-0.5 * s[0] - 1.0 * s[2]).clamp(-1.0, 1.0);
        let st = env
            .step(&[main_command_for(env.config().preset, &env.config().vehicle, fe), side, -phi])
            .unwrap();
        info = st.info;
        if st.terminated {
            return st;
        }
    }
    panic!("no terminal state: {info:?}");
}

#[test]
fn slow_descent_lands_on_both_legs_and_comes_to_rest() {
    let mut env = RocketEnv::new(EnvConfig::default()).unwrap();
    let s = descend(&mut env, 0.5, 1.0);
    let i = s.info;
    assert_eq!(i.end, Some(EndReason::Asleep), "{i:?}");
    assert_eq!(s.reward, 10.0);
    assert!(i.contacts.left_leg && i.contacts.right_leg && !i.contacts.body);
    assert_eq!(i.thesis_verdict, ThesisVerdict::Landed);
    assert_eq!(i.strict_verdict, StrictVerdict::Landed, "{i:?}");
    let td = i.touchdown.unwrap();
    assert!((td.vz_m_s + 1.0).abs() < 0.2, "{td:?}");
    // Resting on the legs: centre of mass ~1.2 m (feet) + 3.0 m above the deck, upright.
    assert!(i.state[1] > 3.5 && i.state[1] < 4.8, "{:?}", i.state);
    assert!(i.state[4].abs() < 2f64.to_radians());
}

#[test]
fn fast_descent_is_a_thesis_landing_but_strictly_a_hard_touchdown() {
    let mut env = RocketEnv::new(EnvConfig::default()).unwrap();
    let s = descend(&mut env, 0.5, 3.0);
    let i = s.info;
    assert!(i.touchdown.unwrap().vz_m_s < -2.0);
    // The legs take the 3 m/s touchdown and the vehicle settles on them.
    assert_eq!(i.end, Some(EndReason::Asleep), "{i:?}");
    assert_eq!(i.thesis_verdict, ThesisVerdict::Landed);
    assert_eq!(i.strict_verdict, StrictVerdict::NotLanded(StrictFailure::HardTouchdown));
}

#[test]
fn landing_beside_the_pad_is_strictly_off_pad() {
    // Deck 11.55–21.45 m, pad (middle 60 %) 13.53–19.47 m, feet ±1.59 m from the axis: landing at
    // x = 14 m puts the left foot on the deck but off the pad.
    let mut env = RocketEnv::new(EnvConfig::default()).unwrap();
    let opts_x = 14.0 / 33.0;
    let s = {
        // Hold x at the start position instead of the deck centre.
        let opts = ResetOptions {
            initial: Some(InitialState::from_fractions([opts_x, 0.45, 0.0, -1.0, 0.0, 0.0])),
            ..ResetOptions::default()
        };
        let (_, mut info) = env.reset(Some(0), Some(&opts)).unwrap();
        let x_hold = info.state[0];
        loop {
            let d = DesignModel::from_world(env.world());
            let st = info.state;
            let fe = d.mass_kg * (d.gravity_m_s2 + 4.0 * (-1.0 - st[3])) / st[4].cos();
            let phi = d.inertia_kgm2 * (-16.0 * st[4] - 8.0 * st[5]) / (fe.max(1.0) * d.l1_m);
            let side = (-0.5 * (st[0] - x_hold) - st[2]).clamp(-1.0, 1.0);
            let r = env
                .step(&[main_command_for(env.config().preset, &env.config().vehicle, fe), side, -phi])
                .unwrap();
            info = r.info;
            if r.terminated {
                break r;
            }
        }
    };
    assert_eq!(s.info.thesis_verdict, ThesisVerdict::Landed, "{:?}", s.info);
    assert_eq!(s.info.strict_verdict, StrictVerdict::NotLanded(StrictFailure::OffPad));
}

#[test]
fn scheduled_barge_motion_moves_and_tilts_the_deck() {
    let base = BargeState::level(&EnvConfig::default().world);
    let moved = BargeState { centre_x_m: base.centre_x_m + 2.0, left_height_m: 5.0, right_height_m: 5.6 };
    let dist = Disturbances {
        barge: BargeMotion::Scheduled(vec![
            BargeKeyframe { time_s: 0.0, state: base },
            BargeKeyframe { time_s: 1.0, state: moved },
        ]),
        ..Disturbances::default()
    };
    let mut env = RocketEnv::new(EnvConfig::default()).unwrap();
    let opts = ResetOptions {
        initial: Some(InitialState::from_fractions([0.5, 0.9, 0.0, 0.0, 0.0, 0.0])),
        disturbances: Some(dist),
        ..ResetOptions::default()
    };
    let (_, i0) = env.reset(Some(0), Some(&opts)).unwrap();
    for _ in 0..90 {
        env.step(&[0.16, 0.0, 0.0]).unwrap();
    }
    let b = env.world().barge_pose();
    assert!((b.x - moved.centre_x_m).abs() < 1e-4 && (b.z - 5.3).abs() < 1e-4, "{b:?}");
    let tilt = (0.6f64).atan2(EnvConfig::default().world.deck_width_m());
    assert!((b.angle - tilt).abs() < 1e-5);
    // The state is relative to the (moved) deck centre.
    let i = env.last_info().unwrap();
    let s = env.world().vehicle_state();
    assert!((i.state[0] - (s.x - moved.centre_x_m)).abs() < 1e-9 && i0.state[0].abs() < 1e-6);
}

#[test]
fn thrust_noise_is_bounded_and_seeded() {
    let cfg = EnvConfig { thrust_noise: 0.5, ..EnvConfig::default() };
    let run = |seed: u64| {
        let mut env = RocketEnv::new(cfg.clone()).unwrap();
        let opts = ResetOptions {
            initial: Some(InitialState::from_fractions([0.5, 0.9, 0.0, 0.0, 0.0, 0.0])),
            ..ResetOptions::default()
        };
        env.reset(Some(seed), Some(&opts)).unwrap();
        (0..100).map(|_| env.step(&[0.16, 0.0, 0.0]).unwrap().info.thrust.main_n).collect::<Vec<_>>()
    };
    let a = run(1);
    // Thesis level 0.3·(1 + 0.16) of 864.762 N per level (about the hover thrust).
    let nominal = 0.348 * 864.761904;
    assert!(a.iter().all(|f| *f >= 0.5 * nominal - 1e-9 && *f <= 1.5 * nominal + 1e-9));
    let mean = a.iter().sum::<f64>() / a.len() as f64;
    // Uniform ±50 %: mean within 4 σ/√n of nominal (σ = 0.5/√3 of nominal).
    assert!((mean - nominal).abs() < 4.0 * 0.5 / 3f64.sqrt() / 10.0 * nominal, "{mean}");
    assert!(a.iter().any(|f| *f < 0.8 * nominal) && a.iter().any(|f| *f > 1.2 * nominal));
    assert_eq!(a, run(1));
    assert_ne!(a, run(2));
}

#[test]
fn random_barge_motion_stays_within_its_amplitudes_and_follows_the_seed() {
    let w = EnvConfig::default().world;
    let dist = Disturbances {
        barge: BargeMotion::Random { surge_m: 1.0, heave_m: 0.3, roll_m: 0.4, period_s: 3.0 },
        ..Disturbances::default()
    };
    let run = |seed: u64| {
        let mut env = RocketEnv::new(EnvConfig::default()).unwrap();
        let opts = ResetOptions {
            initial: Some(InitialState::from_fractions([0.5, 0.9, 0.0, 0.0, 0.0, 0.0])),
            disturbances: Some(dist.clone()),
            ..ResetOptions::default()
        };
        env.reset(Some(seed), Some(&opts)).unwrap();
        (0..120)
            .map(|_| {
                env.step(&[0.16, 0.0, 0.0]).unwrap();
                env.world().barge_pose()
            })
            .collect::<Vec<_>>()
    };
    let a = run(4);
    let (mut xmin, mut xmax) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in &a {
        assert!((p.x - w.deck_centre_x_m()).abs() <= 1.0 + 1e-4);
        assert!((p.z - w.deck_height_m).abs() <= 0.3 + 1e-4);
        assert!(p.angle.abs() <= (0.4f64).atan2(w.deck_width_m()) + 1e-5);
        xmin = xmin.min(p.x);
        xmax = xmax.max(p.x);
    }
    // Two full periods: the surge swings through at least its minimum amplitude (0.5 × 1 m) each way.
    assert!(xmax - xmin > 0.9, "{xmin} {xmax}");
    assert_eq!(a, run(4));
    assert_ne!(a, run(5));
}
