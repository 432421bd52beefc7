//! `gnc train qlearn --features tiles` and the shipped tile-coded policy
//! (`policies/qlearn.json`): exact resume with sparse policy files, `gnc eval` rebuilding the
//! layout from the file, and the shipped policy's score on the thesis cases.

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

fn policies() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("policies")
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn train_tiles_resumes_exactly_and_eval_rebuilds_the_layout() {
    let d = scratch("tiles");
    let cfg = policies().join("qlearn.toml");
    let cfg = cfg.to_str().unwrap();
    let train = |out: &str, episodes: &str, resume: bool| {
        let mut args = vec!["train", "qlearn", "--features", "tiles", "--config", cfg, "--seed", "3"];
        args.extend(["--episodes", episodes, "--out", out]);
        if resume {
            args.push("--resume");
        }
        ok(&gnc(&args, &d));
    };
    train("a", "30", false);
    train("b", "15", false);
    train("b", "30", true);
    let (a, b) =
        (std::fs::read(d.join("a/qlearn.json")).unwrap(), std::fs::read(d.join("b/qlearn.json")).unwrap());
    assert!(a == b, "resumed policy differs from the straight run");
    let text = String::from_utf8(a).unwrap();
    assert!(text.contains("\"rocket-tiles:") && text.contains("\"nonzero_weights\""), "a sparse tile file");
    // A layout from a TOML file: a single coarse group over (z, ż) and two actions.
    std::fs::write(
        d.join("small.toml"),
        "main = [0.0, 1.0]\nside = [0.0]\nnozzle_deg = [0.0]\n\
         [[groups]]\ndims = [\"z\", \"vz\"]\nlow = [0.0, -4.5]\nhigh = [1.3, 0.5]\ntiles = [4, 4]\ntilings = 2\n",
    )
    .unwrap();
    ok(&gnc(&["train", "qlearn", "--features", "tiles:small.toml", "--episodes", "5", "--out", "s"], &d));
    for dir in ["a", "s"] {
        let o = gnc(
            &[
                "eval",
                "--controller",
                "qlearn",
                "--policy",
                dir,
                "--cases",
                "dispersed:2:1",
                "--json",
                "--no-replays",
            ],
            &d,
        );
        ok(&o);
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
        assert_eq!(v["cases"].as_array().unwrap().len(), 2);
    }
    // Bad layouts are refused with the reason.
    std::fs::write(d.join("bad.toml"), "main = [0.0]\nside = [0.0]\nnozzle_deg = [0.0]\n[[groups]]\ndims = [\"height\"]\nlow = [0.0]\nhigh = [1.0]\ntiles = [4]\ntilings = 1\n").unwrap();
    for (features, needle) in
        [("tiles:bad.toml", "height"), ("tiles:none.toml", "none.toml"), ("tile", "tiles")]
    {
        let o = gnc(&["train", "qlearn", "--features", features, "--episodes", "1", "--out", "x"], &d);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{features}: {err}");
        assert!(err.contains(needle), "{features}: {err}");
    }
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn the_shipped_policy_is_small_and_lands_at_least_8_thesis_cases() {
    let file = policies().join("qlearn.json");
    let size = std::fs::metadata(&file).expect("policies/qlearn.json is shipped").len();
    assert!(size < 2_000_000, "{size} bytes");
    let d = scratch("shipped");
    let o = gnc(
        &["eval", "--controller", "qlearn", "--policy", file.to_str().unwrap(), "--json", "--no-replays"],
        &d,
    );
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    let landed = v["summary"]["thesis_landed"].as_u64().unwrap();
    // policies/README.md gives 21/24 (strict 14/24) as measured; the issue asks for ≥ 8. Only
    // the requirement is pinned: the physics may move a case or two across a verdict.
    assert!(landed >= 8, "thesis verdict {landed}/24");
    std::fs::remove_dir_all(&d).ok();
}
