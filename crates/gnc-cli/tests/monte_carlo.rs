//! `gnc run tether-retrieval --monte-carlo N [--shard i/n]` and `gnc merge`: the shards of a
//! campaign merged are the unsharded campaign's files, byte for byte; bad shard sets are refused.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn gnc(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gnc")).args(args).current_dir(cwd).output().expect("gnc runs")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gnc-mc-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A short retrieval (10 s sample, N = 16, to τ = 0.3) so that a campaign takes seconds.
const SHORT: &str = "name = \"short-retrieval\"\nseed = 3\n[tether-retrieval]\nsample_time_s = 10.0\n\
nodes = 16\ntau_end_rad = 0.3\n";

#[test]
fn shards_merged_are_the_unsharded_campaign_byte_for_byte() {
    let d = scratch("merge");
    std::fs::write(d.join("short.toml"), SHORT).unwrap();
    let ok = |o: Output| assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    ok(gnc(&["run", "short.toml", "--monte-carlo", "5", "--out", "whole"], &d));
    for i in 0..3 {
        let shard = format!("{i}/3");
        ok(gnc(&["run", "short.toml", "--monte-carlo", "5", "--shard", &shard, "--out", "parts"], &d));
    }
    let shard = |i: usize| format!("parts/short-retrieval/monte-carlo-shard-{i}-of-3");
    ok(gnc(&["merge", &shard(2), &shard(0), &shard(1)], &d));
    for f in ["campaign.json", "input.toml", "runs.csv", "summary.json"] {
        let a = std::fs::read(d.join("whole/short-retrieval/monte-carlo").join(f)).unwrap();
        let b = std::fs::read(d.join("parts/short-retrieval/monte-carlo").join(f)).unwrap();
        assert_eq!(a, b, "{f} differs");
    }
    let runs = std::fs::read_to_string(d.join("whole/short-retrieval/monte-carlo/runs.csv")).unwrap();
    assert_eq!(runs.lines().count(), 6, "header + 5 runs");
    // A missing shard, or one given twice, is refused and writes nothing.
    let o = gnc(&["merge", &shard(0), &shard(1), "--out", "bad"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("shards missing: 2/3"));
    let o = gnc(&["merge", &shard(0), &shard(0), &shard(1), "--out", "bad"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(!d.join("bad").exists());
    // A bad shard argument names the flag.
    let o = gnc(&["run", "short.toml", "--monte-carlo", "5", "--shard", "3/3"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--shard"));
}

#[test]
fn json_prints_the_campaign_summary_file_and_quiet_prints_nothing() {
    let d = scratch("json");
    std::fs::write(d.join("short.toml"), SHORT).unwrap();
    let o = gnc(&["run", "short.toml", "--monte-carlo", "2", "--json", "--out", "a"], &d);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let printed: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object on stdout");
    let file = std::fs::read_to_string(d.join("a/short-retrieval/monte-carlo/summary.json")).unwrap();
    let file: serde_json::Value = serde_json::from_str(&file).unwrap();
    assert_eq!(printed, file);
    assert_eq!(printed["runs"], 2);
    let o = gnc(&["run", "short.toml", "--monte-carlo", "2", "--quiet", "--out", "b"], &d);
    assert!(o.status.success());
    assert!(o.stdout.is_empty(), "{}", String::from_utf8_lossy(&o.stdout));
}
