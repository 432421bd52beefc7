//! The built-in `tether-retrieval` scenario (the seed's Fig. 6 case: 1 s sample, N = 32, τ from
//! 0 to 10, soft terminal conditions after ωt = 4 rad, prediction and continuity, one real-time
//! iteration per update) on the multibody truth meets the acceptance at the end of the
//! run, for each controlled input: final Λ within 2 % of 0.1 and |θ| ≤ 0.05 rad.
//!
//! The compute delay is fixed (0.3 ms, about what the updates measure) so the runs are
//! deterministic; with prediction a delay below the sample time does not change the loop.

use gnc_tether::retrieval_loop::{ControlInput, DelayModel, Horizon, TetherRetrieval};

/// The `[tether-retrieval]` table of scenarios/tether-retrieval.toml (the built-in scenario).
fn builtin() -> TetherRetrieval {
    let text = include_str!("../../../scenarios/tether-retrieval.toml");
    let v: toml::Table = toml::from_str(text).unwrap();
    let table = v["tether-retrieval"].clone();
    let s: TetherRetrieval = table.try_into().unwrap();
    TetherRetrieval { compute_delay: DelayModel::Fixed { delay_s: 3e-4 }, ..s }
}

/// The acceptance band, printed for the report.
fn accept(control: ControlInput) {
    let s = TetherRetrieval { control, ..builtin() };
    let run = s.simulate(1).unwrap();
    let st = run.stats;
    println!(
        "{control:?}: Λ = {:.5}, θ = {:.5}, max|θ| = {:.4}, updates {}, failed {}, fallbacks {}, {:.1} s",
        run.final_lambda,
        run.final_theta,
        run.max_abs_theta,
        st.updates,
        st.failed_solves,
        st.fallbacks,
        run.wall_s
    );
    assert!((run.final_lambda - 0.1).abs() <= 0.002, "{control:?}: Λ = {}", run.final_lambda);
    assert!(run.final_theta.abs() <= 0.05, "{control:?}: θ = {}", run.final_theta);
    assert_eq!(run.update_errors, 0);
    assert!(st.soft_since.is_some_and(|t| (4.0..4.01).contains(&t)), "{:?}", st.soft_since);
}

#[test]
fn fig6_case_converges_with_tension_control() {
    accept(ControlInput::Tension);
}

#[test]
fn fig6_case_converges_with_reel_rate_control() {
    accept(ControlInput::ReelRate);
}

#[test]
fn fig6_case_converges_with_reel_acceleration_control() {
    accept(ControlInput::ReelAccel);
}

#[test]
fn the_literal_receding_horizon_is_still_short_of_the_target_at_tau_f() {
    // The selectable alternative: the target stays T = 6 rad ahead of every plan after t_crit,
    // so at τ = 10 the tether is only partly retrieved (it gets there near τ = 30).
    let run = TetherRetrieval { horizon: Horizon::Receding, ..builtin() }.simulate(1).unwrap();
    println!("receding: Λ = {:.4}, θ = {:.4}", run.final_lambda, run.final_theta);
    assert!(run.final_lambda > 0.2, "Λ = {}", run.final_lambda);
}
