//! The landing controllers in closed loop: the MPC lands with each linearisation, a failing QP
//! keeps the last good plan (counted, no panic), the evaluator's results are deterministic.

use gnc_rocket::cases::benchmark_cases;
use gnc_rocket::controllers::mpc::{LandingMpc, Linearisation, MpcDesign, TerminalMode};
use gnc_rocket::controllers::{ControlInput, ControllerKind, LandingController};
use gnc_rocket::env::{Env, EnvConfig, Info, RocketEnv, TimeLimit};
use gnc_rocket::eval::{CaseSet, EvalOptions, evaluate};
use gnc_rocket::params::Preset;
use gnc_rocket::verdict::ThesisVerdict;

/// Fly case `id` until the first leg contact (or the end): the info then.
fn fly(ctl: &mut dyn LandingController, cfg: &EnvConfig, id: usize) -> Info {
    let case = &benchmark_cases()[id - 1];
    let mut env = TimeLimit::new(RocketEnv::new(cfg.clone()).unwrap(), 1000);
    let (_, mut info) = env.reset(Some(0), Some(&case.reset_options())).unwrap();
    ctl.reset(&ControlInput::new(env.inner.world(), &info));
    loop {
        let a = ctl.act(&ControlInput::new(env.inner.world(), &info));
        assert!(a.iter().all(|v| v.is_finite()), "case {id}: action {a:?}");
        let s = env.step(&a).unwrap();
        info = s.info;
        if s.terminated || s.truncated || info.touchdown.is_some() {
            return info;
        }
    }
}

/// A soft touchdown upright near the deck centre (the strict verdict's speed limits).
fn assert_soft_touchdown(info: &Info, what: &str) {
    let td = info.touchdown.unwrap_or_else(|| panic!("{what}: no touchdown, end {:?}", info.end));
    assert!(td.vz_m_s.abs() <= 2.0 && td.vx_m_s.abs() <= 1.0, "{what}: touchdown {td:?}");
    assert!(info.state[4].abs() < 0.15, "{what}: tilt {} at touchdown", info.state[4]);
    assert!(info.state[0].abs() < 1.5, "{what}: {} m off the centre", info.state[0]);
}

#[test]
fn mpc_lands_softly_with_each_linearisation() {
    let cfg = EnvConfig::default();
    for lin in [Linearisation::Ad, Linearisation::Analytic, Linearisation::PhysicsFd] {
        let mut mpc =
            LandingMpc::new(MpcDesign { linearisation: lin, ..MpcDesign::default() }, &cfg).unwrap();
        // Centred and tilted 5°; 6.6 m off the centre moving towards it at 3 m/s; and off the
        // centre moving away, tilted (the physics finite differences need their input secants
        // kept off the thrust floor and across the dead zone for these).
        for id in [2, 8, 9] {
            let info = fly(&mut mpc, &cfg, id);
            assert_soft_touchdown(&info, &format!("{lin:?} case {id}"));
            assert_eq!(mpc.fallbacks(), 0, "{lin:?} case {id}");
        }
    }
}

#[test]
fn mpc_lands_on_the_physical_preset() {
    let cfg = EnvConfig { preset: Preset::Physical, ..EnvConfig::default() };
    let mut mpc = LandingMpc::new(MpcDesign::default(), &cfg).unwrap();
    for id in [3, 22] {
        let info = fly(&mut mpc, &cfg, id);
        assert_soft_touchdown(&info, &format!("physical case {id}"));
    }
}

#[test]
fn an_infeasible_terminal_constraint_keeps_the_last_plan_and_is_counted() {
    // From 6.6 m off the centre the 1 s horizon cannot reach the reference's end state: the
    // QP with the hard terminal equality is infeasible at the start.
    let cfg = EnvConfig::default();
    let design = MpcDesign { terminal: TerminalMode::Equality, ..MpcDesign::default() };
    let mut mpc = LandingMpc::new(design, &cfg).unwrap();
    let info = fly(&mut mpc, &cfg, 3);
    assert!(mpc.fallbacks() > 0, "no fallback counted");
    assert!(info.time_s > 0.0);
}

#[test]
fn designed_pid_and_lqr_land_the_centred_case() {
    let cfg = EnvConfig::default();
    for kind in [ControllerKind::Pid, ControllerKind::Lqr, ControllerKind::ThesisPid] {
        let mut c = kind.build(&cfg).unwrap();
        let info = fly(c.as_mut(), &cfg, 1);
        let td = info.touchdown.unwrap_or_else(|| panic!("{kind:?}: no touchdown"));
        assert!(td.vz_m_s.abs() < 4.0 && info.state[0].abs() < 1.5, "{kind:?}: {td:?}, x {}", info.state[0]);
    }
}

#[test]
fn evaluation_is_deterministic_apart_from_the_times() {
    let opts = EvalOptions {
        controller: ControllerKind::Lqr,
        cases: CaseSet::Dispersed { n: 3, seed: 5 },
        max_steps: 400,
        ..EvalOptions::default()
    };
    let strip = |mut r: gnc_rocket::eval::EvalReport| {
        for c in &mut r.cases {
            c.control_us_median = 0.0;
        }
        r.summary.control_us_median = 0.0;
        r.summary.control_us_p99 = 0.0;
        r
    };
    let a = strip(evaluate(&opts).unwrap().0);
    let b = strip(evaluate(&opts).unwrap().0);
    assert_eq!(a, b);
    assert_eq!(a.cases.len(), 3);
    assert_eq!(
        a.summary.thesis_landed,
        a.cases.iter().filter(|c| c.thesis_verdict == ThesisVerdict::Landed).count()
    );
    assert_eq!(a.controller, "lqr");
}
