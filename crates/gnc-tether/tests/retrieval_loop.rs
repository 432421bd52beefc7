//! The `tether-retrieval` closed loop (seed Figs. 6–7): multibody truth, the three sensors, the
//! CKF and the NMPC on the harness — determinism under a fixed delay, the fallback and the soft
//! switch counted, control continuity with prediction, convergence to the target, bad input.
//!
//! The runs use a 10 s sample and N = 16 to stay short; the built-in scenario uses 1 s, N = 32.

use gnc_tether::retrieval_loop::{ControlInput, DelayModel, Horizon, Strategy, TetherRetrieval};

fn quick() -> TetherRetrieval {
    TetherRetrieval {
        sample_time_s: 10.0,
        nodes: 16,
        compute_delay: DelayModel::Fixed { delay_s: 0.0 },
        ..Default::default()
    }
}

#[test]
fn default_table_is_the_fig6_case_and_writes_the_four_panels() {
    let s: TetherRetrieval = toml::from_str("").unwrap();
    assert_eq!(s, TetherRetrieval::default());
    assert_eq!((s.sample_time_s, s.t_crit_rad, s.tau_end_rad, s.nodes), (1.0, 4.0, 10.0, 32));
    let short = TetherRetrieval { tau_end_rad: 0.5, ..quick() };
    let (sum, out) = short.run("r", 1).unwrap();
    assert_eq!(sum.kind, "tether-retrieval");
    for f in ["retrieval.csv", "updates.csv", "solve_times.csv", "theta.svg", "lambda.svg", "tension.svg"] {
        assert!(sum.files.iter().any(|x| x == f), "{f} missing: {:?}", sum.files);
    }
    assert_eq!(out.names(), sum.files);
    // The measured times are kept apart from the reproducible results.
    assert_eq!(sum.measured_files, ["solve_times.csv", "cpu_time.svg"]);
    assert!(sum.measured_files.iter().all(|f| sum.files.contains(f)));
    for k in ["final_lambda", "final_theta", "max_abs_theta"] {
        assert!(sum.metrics.contains_key(k), "{k}");
    }
    for k in ["update_ms_median", "update_ms_p99", "wall_s"] {
        assert!(sum.measured.contains_key(k) && !sum.metrics.contains_key(k), "{k}");
    }
    for k in ["failed_solves", "fallbacks", "updates"] {
        assert!(sum.counts.contains_key(k), "{k}");
    }
    // One update per sample, t = 0, 10, …, ≤ τ_end/n.
    let n = short.params.mean_motion_rad_s();
    let samples = (0.5 / n / 10.0).floor() as u64 + 1;
    assert_eq!(sum.counts["updates"], samples);
}

#[test]
fn a_fixed_delay_makes_the_loop_deterministic_for_a_seed() {
    let s =
        TetherRetrieval { tau_end_rad: 1.0, compute_delay: DelayModel::Fixed { delay_s: 0.5 }, ..quick() };
    // The harness log: truth, estimate, σ, commanded and applied tension at every sample, and
    // the estimate and control of every update (the wall times are the only other outputs).
    let trace = |seed| {
        let run = s.simulate(seed).unwrap();
        let plans: Vec<_> = run.updates.iter().map(|u| (u.estimate, u.u, u.iterations, u.jump)).collect();
        (run.sim.log, plans)
    };
    let a = trace(4);
    assert!(a == trace(4), "same seed, same numbers bit for bit");
    assert!(a.0 != trace(5).0, "another seed draws other sensor noise");
}

#[test]
fn failed_solves_keep_the_plan_are_counted_and_turn_the_terminal_soft() {
    // One SQP iteration cannot converge from the estimate's offset: every update fails, the
    // stored reference plan stays in force, and after n_crit = 2 failures the terminal
    // conditions are soft (before t_crit = 4).
    let s = TetherRetrieval { tau_end_rad: 1.0, sqp_max_iter: 1, n_crit: 2, ..quick() };
    let run = s.simulate(1).unwrap();
    let st = run.stats;
    assert!(st.updates > 10);
    assert_eq!(st.failed_solves, st.updates);
    assert_eq!(st.fallbacks, st.failed_solves);
    assert_eq!(st.soft_reason, Some(gnc::control::nmpc::SoftReason::ConsecutiveFailures));
    // The second update's plan start (prediction: τ₁ + Δτ = 2Δτ).
    let dtau = s.sample_time_s * s.params.mean_motion_rad_s();
    assert!((st.soft_since.unwrap() - 2.0 * dtau).abs() < 1e-12);
    assert!(run.updates.iter().all(|u| !u.ok && u.jump == 0.0));
    let (sum, _) = s.run("f", 1).unwrap();
    assert_eq!(sum.counts["failed_solves"], st.updates as u64);
    assert_eq!(sum.counts["fallbacks"], st.updates as u64);
    assert_eq!(sum.counts["soft_by_failures"], 1);
}

#[test]
fn prediction_keeps_the_control_continuous_and_latest_information_jumps() {
    let base =
        TetherRetrieval { tau_end_rad: 2.0, compute_delay: DelayModel::Fixed { delay_s: 2.0 }, ..quick() };
    let jump = |strategy| {
        let run = TetherRetrieval { strategy, ..base.clone() }.simulate(1).unwrap();
        assert_eq!(run.stats.failed_solves, 0);
        run.updates.iter().map(|u| u.jump.abs()).fold(0.0, f64::max)
    };
    // Continuity is a constraint of the NLP (u(τ_{i+1}) fixed), so the jump is zero exactly.
    assert_eq!(jump(Strategy::Prediction), 0.0);
    // Without it the new plan, solved from a noisy estimate, starts elsewhere (Fig. 3).
    assert!(jump(Strategy::LatestInformation) > 1e-4);
}

#[test]
fn the_closed_loop_on_the_multibody_truth_converges_to_the_target() {
    // Default (fixed final time, soft after t_crit): on the target at τ_f = 10. Band: the
    // issue's 2 % on Λ and 0.05 rad on θ.
    let fig6 = TetherRetrieval { tau_end_rad: 10.0, ..quick() }.simulate(2).unwrap();
    assert!((fig6.final_lambda - 0.1).abs() < 0.002, "Λ = {}", fig6.final_lambda);
    assert!(fig6.final_theta.abs() < 0.05, "θ = {}", fig6.final_theta);
    // The literal receding horizon (T = 6 after t_crit = 4) keeps the terminal target ahead of
    // the loop, so by τ = 10 the tether is partly retrieved, and it settles on the target later.
    let receding = TetherRetrieval { horizon: Horizon::Receding, ..quick() };
    let fig6 = TetherRetrieval { tau_end_rad: 10.0, ..receding.clone() }.simulate(2).unwrap();
    assert!(fig6.final_lambda < 0.35 && fig6.final_lambda > 0.1, "{}", fig6.final_lambda);
    let long = TetherRetrieval { tau_end_rad: 30.0, ..receding }.simulate(2).unwrap();
    assert_eq!(long.stats.failed_solves, 0);
    assert!((long.final_lambda - 0.1).abs() < 0.002, "Λ = {}", long.final_lambda);
    assert!(long.final_theta.abs() < 0.05, "θ = {}", long.final_theta);
}

#[test]
fn bad_input_names_the_field() {
    let e = TetherRetrieval { t_crit_rad: 10.0, ..quick() }.validate().unwrap_err();
    assert_eq!(e.key, "t_crit_rad");
    let e = TetherRetrieval { nodes: 3, ..quick() }.validate().unwrap_err();
    assert_eq!(e.key, "nodes");
    let e = TetherRetrieval { compute_delay: DelayModel::Fixed { delay_s: -1.0 }, ..quick() }
        .validate()
        .unwrap_err();
    assert_eq!(e.key, "compute_delay.delay_s");
    let mut p = quick();
    p.params.eccentricity = 0.1;
    assert_eq!(p.validate().unwrap_err().key, "params.eccentricity");
    let e = TetherRetrieval { min_horizon_rad: -1.0, ..quick() }.validate().unwrap_err();
    assert_eq!(e.key, "min_horizon_rad");
    let s: TetherRetrieval = toml::from_str("control = \"reel_accel\"").unwrap();
    assert_eq!(s.control, ControlInput::ReelAccel);
    let s: TetherRetrieval = toml::from_str("input = \"reel_rate\"").unwrap();
    assert_eq!(s.control, ControlInput::ReelRate);
    assert!(toml::from_str::<TetherRetrieval>("control = \"reel\"").is_err());
    assert!(toml::from_str::<TetherRetrieval>("horizon = \"moving\"").is_err());
    assert!(toml::from_str::<TetherRetrieval>("bogus = 1").is_err());
}

#[test]
fn monte_carlo_shards_merged_equal_the_whole_campaign_bit_for_bit() {
    use gnc_tether::retrieval_mc::{McSettings, Shard, files, merge, parse_rows_csv, rows_csv};
    let s = TetherRetrieval { tau_end_rad: 0.3, ..quick() };
    let whole = McSettings::new(5, 9);
    let all = s.monte_carlo(&whole, &|| ()).unwrap();
    assert_eq!(all.iter().map(|r| r.run).collect::<Vec<_>>(), vec![0, 1, 2, 3, 4]);
    // Different runs draw different initial states and noise.
    assert_ne!(all[0].offset, all[1].offset);
    assert_ne!(all[0].final_lambda.to_bits(), all[1].final_lambda.to_bits());
    let shards: Vec<_> = (0..2)
        .map(|i| {
            let rows =
                s.monte_carlo(&McSettings { shard: Shard { index: i, count: 2 }, ..whole }, &|| ()).unwrap();
            parse_rows_csv(&rows_csv(&rows)).unwrap()
        })
        .collect();
    let merged = merge(shards, 5).unwrap();
    assert_eq!(files(&merged), files(&all));
}
