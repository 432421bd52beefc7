//! The `gnc` binary as a user meets it: runs, determinism, bad input, benchmarks.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn gnc(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gnc")).args(args).current_dir(cwd).output().expect("gnc runs")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gnc-cli-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn same_seed_gives_byte_identical_csv_and_another_seed_differs() {
    let d = scratch("det");
    let run = |out: &str, seed: &str| {
        let o = gnc(&["run", "cart-pendulum", "--out", out, "--seed", seed], &d);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read(d.join(out).join("cart-pendulum/log.csv")).unwrap()
    };
    let a = run("a", "5");
    let b = run("b", "5");
    let c = run("c", "6");
    assert_eq!(a, b);
    assert_ne!(a, c);
    let summary = std::fs::read_to_string(d.join("a/cart-pendulum/summary.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&summary).unwrap();
    assert_eq!(v["seed"], 5);
}

#[test]
fn bad_scenarios_exit_2_name_the_key_and_leave_nothing_behind() {
    let d = scratch("bad");
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "unknown.toml",
            "name = \"u\"\n[cart-pendulum]\nt_end = 3.0\n",
            &["unknown.toml:3:1", "t_end", "t_end_s"],
        ),
        (
            "type.toml",
            "name = \"w\"\n[cart-pendulum]\nt_end_s = \"ten\"\n",
            &["type.toml:3:", "t_end_s", "f64"],
        ),
        (
            "range.toml",
            "name = \"r\"\n[cart-pendulum]\nangle_rate_hz = 0.0\n",
            &["range.toml:3:1", "cart-pendulum.angle_rate_hz", "> 0"],
        ),
        ("syntax.toml", "name = \"s\"\n[cart-pendulum\n", &["syntax.toml:2:"]),
    ];
    for (file, text, needles) in cases {
        std::fs::write(d.join(file), text).unwrap();
        let o = gnc(&["run", file, "--out", "out"], &d);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{file}: {err}");
        for n in *needles {
            assert!(err.contains(n), "{file}: `{n}` not in: {err}");
        }
        assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
        assert!(!d.join("out").exists(), "{file}: output folder created");
    }
    let o = gnc(&["run", "missing.toml", "--out", "out"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing.toml"));
    assert!(!d.join("out").exists());
}

#[test]
fn bench_json_reports_the_integrator_figures() {
    let d = scratch("bench");
    let o = gnc(&["bench", "--json", "--filter", "integrate."], &d);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for k in ["integrate.rk4_step_6", "integrate.dp54_step_6"] {
        assert!(v[k]["median"].as_f64().unwrap() > 0.0, "{k}: {v}");
        assert_eq!(v[k]["unit"], "ns");
    }
    // The filter selects figures, not only sources.
    let o = gnc(&["bench", "--json", "--filter", "integrate.rk4"], &d);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v.as_object().unwrap().keys().collect::<Vec<_>>(), ["integrate.rk4_step_6"]);
}

#[test]
fn scenarios_lists_the_builtins() {
    let o = gnc(&["scenarios"], &scratch("list"));
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("cart-pendulum"));
}

#[test]
fn resume_skips_completed_runs_of_the_same_input_only() {
    let d = scratch("resume");
    let o = gnc(&["run", "cart-pendulum", "--out", "o"], &d);
    assert!(o.status.success());
    let o = gnc(&["run", "cart-pendulum", "--out", "o", "--resume"], &d);
    assert!(String::from_utf8_lossy(&o.stderr).contains("skipped"), "{}", String::from_utf8_lossy(&o.stderr));
    let o = gnc(&["run", "cart-pendulum", "--out", "o", "--resume", "--seed", "9"], &d);
    assert!(!String::from_utf8_lossy(&o.stderr).contains("skipped"));
    let input = std::fs::read_to_string(d.join("o/cart-pendulum/input.toml")).unwrap();
    assert!(input.starts_with("# seed used: 9\n"));
}

#[test]
fn replay_turns_a_saved_episode_into_one_page_and_refuses_bad_files() {
    let d = scratch("replay");
    assert!(gnc(&["run", "rocket-hover", "--out", "o"], &d).status.success());
    let o = gnc(&["replay", "o/rocket-hover/replay.json", "--out", "page.html"], &d);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(d.join("page.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>") || html.starts_with("<!doctype html>"), "{}", &html[..40]);
    assert!(html.contains("<canvas") && !html.contains("src=\"http"), "self-contained canvas page");
    assert!(!html.contains("<select"), "one run, no selector");
    // Two episodes: one page with a selector naming them by their files.
    assert!(gnc(&["run", "rocket-freefall", "--out", "o"], &d).status.success());
    std::fs::copy(d.join("o/rocket-freefall/replay.json"), d.join("fall.json")).unwrap();
    std::fs::copy(d.join("o/rocket-hover/replay.json"), d.join("hover.json")).unwrap();
    let o = gnc(&["replay", "fall.json", "hover.json"], &d);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(d.join("fall.html")).unwrap();
    assert!(
        html.contains("<select id=\"run\">")
            && html.contains(">fall</option>")
            && html.contains(">hover</option>")
    );
    std::fs::write(d.join("bad.json"), "{\"frames\": 3").unwrap();
    let o = gnc(&["replay", "hover.json", "bad.json", "--out", "bad.html"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("bad.json"));
    assert!(!d.join("bad.html").exists());
    let o = gnc(&["replay", "bad.json", "--out", "bad.html"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("bad.json"));
    assert!(!d.join("bad.html").exists());
}

#[test]
fn solve_reports_status_cost_and_exit_codes() {
    let d = scratch("solve");
    let o = gnc(&["solve", "retrieval", "--json", "--out", "s"], &d);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["status"], "converged");
    for k in ["cost", "iterations", "solve_ms", "kkt", "max_u"] {
        assert!(v[k].is_number(), "{k}: {v}");
    }
    assert!(d.join("s/nodes.csv").exists() && d.join("s/dense.csv").exists());
    // τf = 10 with u ≤ 3 has no feasible solution: exit 3.
    assert_eq!(gnc(&["solve", "retrieval", "--umax", "3", "--out", "s3"], &d).status.code(), Some(3));
    assert_eq!(gnc(&["solve", "retrieval", "--nodes", "1", "--out", "s1"], &d).status.code(), Some(2));
}

#[test]
fn validate_rocket_reports_json_and_refuses_bad_files() {
    let d = scratch("validate");
    // A reference file of the original simulator, when the shared data are beside the checkout.
    let given = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/rocket-reference/given");
    if given.is_dir() {
        let f = given.join("t01_b.csv");
        let o = gnc(&["validate", "rocket", f.to_str().unwrap(), "--json"], &d);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        for k in [
            "file",
            "rows_compared",
            "max_pos_err_m",
            "max_angle_err_rad",
            "max_vel_err_m_s",
            "max_omega_err_rad_s",
            "max_fuel_err_kg",
            "max_obs_err",
            "ref_first_contact_step",
            "first_contact_step",
            "ref_end",
            "end",
        ] {
            assert!(v.get(k).is_some(), "missing {k} in {v}");
        }
        assert!(v["max_pos_err_m"].as_f64().unwrap() < 0.1 && v["ref_end"] == "asleep");
        let o = gnc(&["validate", "rocket", f.to_str().unwrap(), "--preset", "box2d"], &d);
        assert_eq!(o.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&o.stderr).contains("thesis"));
    }
    std::fs::write(d.join("short.csv"), "step,t\n0,0\n").unwrap();
    let o = gnc(&["validate", "rocket", "short.csv"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("short.csv: missing column `a_main`"));
    let o = gnc(&["validate", "rocket", "absent.csv"], &d);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn run_preset_overrides_the_rocket_world() {
    let d = scratch("preset");
    let o = gnc(&["run", "rocket-freefall", "--preset", "physical", "--out", "o"], &d);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let input = std::fs::read_to_string(d.join("o/rocket-freefall/input.toml")).unwrap();
    assert!(input.contains("# preset override: physical"), "{input}");
    let o = gnc(&["run", "rocket-freefall", "--preset", "real"], &d);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn eval_prints_the_documented_json_writes_replays_and_refuses_bad_arguments() {
    let d = scratch("eval");
    let o = gnc(&["eval", "--controller", "lqr", "--cases", "dispersed:2:9", "--json", "--out", "out"], &d);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert_eq!(v["controller"], "lqr");
    assert_eq!(v["preset"], "thesis");
    let cases = v["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 2);
    for k in [
        "case",
        "thesis_verdict",
        "strict_landed",
        "touchdown_vz",
        "touchdown_vx",
        "fuel",
        "final_cost",
        "steps",
    ] {
        assert!(cases[0].get(k).is_some(), "missing cases[].{k}");
    }
    for k in ["thesis_landed", "strict_landed", "control_us_median", "control_us_p99"] {
        assert!(v["summary"].get(k).is_some(), "missing summary.{k}");
    }
    std::fs::write(d.join("bad.toml"), "[mpc]\nhorizn = 30\n").unwrap();
    let dir = d.join("out/eval-lqr-thesis");
    for f in ["case-01.json", "case-01.html", "case-02.json", "eval.json"] {
        assert!(dir.join(f).is_file(), "{f} not written");
    }
    for (args, needle) in [
        (&["eval", "--controller", "fuzzy"][..], "controller"),
        (&["eval", "--cases", "dispersed:0"][..], "cases"),
        (&["eval", "--preset", "real"][..], "preset"),
        (&["eval", "--deck", "long"][..], "deck"),
        (&["eval", "--design", "bad.toml"][..], "horizn"),
    ] {
        let o = gnc(args, &d);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(String::from_utf8_lossy(&o.stderr).contains(needle), "{args:?}");
    }
}

#[test]
fn train_qlearn_resumes_exactly_and_eval_reads_the_policy() {
    let d = scratch("train");
    let ok = |o: &Output| assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // 40 episodes straight, and 20 + a resumed 20: the same file, byte for byte.
    ok(&gnc(&["train", "qlearn", "--episodes", "40", "--seed", "5", "--out", "a"], &d));
    ok(&gnc(&["train", "qlearn", "--episodes", "20", "--seed", "5", "--out", "b"], &d));
    ok(&gnc(&["train", "qlearn", "--episodes", "40", "--seed", "5", "--out", "b", "--resume"], &d));
    let (a, b) =
        (std::fs::read(d.join("a/qlearn.json")).unwrap(), std::fs::read(d.join("b/qlearn.json")).unwrap());
    assert!(a == b, "resumed policy differs from the straight run");
    let o = gnc(
        &[
            "eval",
            "--controller",
            "qlearn",
            "--policy",
            "a",
            "--cases",
            "dispersed:2:1",
            "--json",
            "--no-replays",
        ],
        &d,
    );
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert_eq!(v["controller"], "qlearn");
    assert_eq!(v["cases"].as_array().unwrap().len(), 2);
    for (args, needle) in [
        (&["eval", "--controller", "ddpg"][..], "--policy"),
        (&["eval", "--controller", "qlearn", "--policy", "missing"][..], "missing"),
        (&["train", "ddpg", "--episodes", "1"][..], "--steps"),
        (&["train", "sarsa", "--steps", "1"][..], "sarsa"),
        (&["train", "qlearn"][..], "--episodes"),
    ] {
        let o = gnc(args, &d);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

/// Small networks so that the test trains thousands of steps in seconds.
const SMALL_TD3: &str = "algo = \"td3\"\nhidden = [16, 16]\nactivations = [\"relu\", \"relu\"]\nbatch = 32\nbuffer = 50000\nrandom_steps = 1000\nlearning_starts = 500\n";

#[test]
fn train_td3_killed_between_checkpoints_resumes_to_the_same_state() {
    let d = scratch("td3-kill");
    std::fs::write(d.join("small.toml"), SMALL_TD3).unwrap();
    let args = |out: &'static str| -> Vec<&'static str> {
        vec![
            "train",
            "td3",
            "--config",
            "small.toml",
            "--steps",
            "12000",
            "--seed",
            "3",
            "--checkpoint-steps",
            "1500",
            "--eval-every",
            "4000",
            "--out",
            out,
        ]
    };
    let ok = |o: &Output| assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    ok(&gnc(&args("a"), &d));
    // The same run, killed once its first checkpoint is on disk (so between checkpoints), then
    // resumed to the same step count.
    let mut child = Command::new(env!("CARGO_BIN_EXE_gnc"))
        .args(args("b"))
        .current_dir(&d)
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("gnc runs");
    let ckpt = d.join("b/td3.ckpt");
    let t0 = std::time::Instant::now();
    while !ckpt.exists() {
        assert!(child.try_wait().unwrap().is_none(), "the run ended before its first checkpoint");
        assert!(t0.elapsed().as_secs() < 300, "no checkpoint after 5 minutes");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let killed = child.try_wait().unwrap().is_none();
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(killed, "the run finished before it could be killed: give it more steps");
    let mut resume = args("b");
    resume.push("--resume");
    ok(&gnc(&resume, &d));
    let (a, b) = (std::fs::read(d.join("a/td3.ckpt")).unwrap(), std::fs::read(d.join("b/td3.ckpt")).unwrap());
    assert!(a == b, "the resumed run's final state (parameters, optimiser, replay, RNG) differs");
    for f in ["td3.json", "td3-last.json"] {
        assert_eq!(
            std::fs::read(d.join("a").join(f)).unwrap(),
            std::fs::read(d.join("b").join(f)).unwrap(),
            "{f}"
        );
    }
    let o = gnc(
        &[
            "eval",
            "--controller",
            "td3",
            "--policy",
            "a",
            "--cases",
            "dispersed:2:1",
            "--json",
            "--no-replays",
        ],
        &d,
    );
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert_eq!(v["controller"], "td3");
    // A checkpoint that is not one is refused with a message naming it.
    std::fs::write(d.join("b/td3.ckpt"), b"not a checkpoint").unwrap();
    let o = gnc(&resume, &d);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("td3.ckpt"));
}

#[test]
fn the_shipped_td3_policy_is_small_and_lands_at_least_22_thesis_cases() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("policies/td3.json");
    let size = std::fs::metadata(&file).expect("policies/td3.json is shipped").len();
    assert!(size < 2_000_000, "{size} bytes");
    let d = scratch("shipped-td3");
    // Without --policy: the policy built into the binary, which is this file.
    let o = gnc(&["eval", "--controller", "td3", "--json", "--no-replays"], &d);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    let landed = v["summary"]["thesis_landed"].as_u64().unwrap();
    // policies/README.md gives the measured verdicts; the issue asks for ≥ 22/24. Only the
    // requirement is pinned: the physics may move a case across a verdict.
    assert!(landed >= 22, "thesis verdict {landed}/24");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn run_one_scenario_json_prints_its_summary_and_nothing_else() {
    let d = scratch("json1");
    let o = gnc(&["run", "cart-pendulum", "--json", "--out", "o"], &d);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let printed: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("o/cart-pendulum/summary.json")).unwrap())
            .unwrap();
    assert_eq!(printed, written);
    assert!(printed["metrics"]["final_x_m"].is_number());
}
