//! `gnc eval --shard i/n` and `gnc merge` of landing shards: the shards partition the cases, and
//! merged (from folders or from `--json` files) they are the unsharded evaluation, case by case.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn gnc(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gnc")).args(args).current_dir(cwd).output().expect("gnc runs")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gnc-eval-shard-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout.clone()).unwrap()
}

/// The report without its measured compute times (and without the shard marker).
fn strip(mut v: Value) -> Value {
    for c in v["cases"].as_array_mut().unwrap() {
        c.as_object_mut().unwrap().remove("control_us_median");
    }
    let s = v["summary"].as_object_mut().unwrap();
    s.remove("control_us_median");
    s.remove("control_us_p99");
    v
}

const CASES: &str = "dispersed:7:4";

#[test]
fn shards_partition_the_cases_and_merge_into_the_unsharded_report() {
    let d = scratch("merge");
    let whole: Value = serde_json::from_str(&ok(&gnc(
        &["eval", "--controller", "pid", "--cases", CASES, "--json", "--no-replays"],
        &d,
    )))
    .unwrap();
    let mut ids = Vec::new();
    for i in 0..3 {
        let shard = format!("{i}/3");
        let text = ok(&gnc(
            &["eval", "--controller", "pid", "--cases", CASES, "--shard", &shard, "--json", "--out", "out"],
            &d,
        ));
        std::fs::write(d.join(format!("shard-{i}.json")), &text).unwrap();
        let v: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["shard"]["index"], i);
        assert_eq!(v["summary"]["cases"], v["cases"].as_array().unwrap().len());
        ids.extend(v["cases"].as_array().unwrap().iter().map(|c| c["case"].as_u64().unwrap()));
        let dir = d.join(format!("out/eval-pid-thesis-shard-{i}-of-3"));
        assert!(dir.join("eval.json").is_file());
    }
    // Positions k with k mod 3 = i: cases 1 4 7, 2 5, 3 6.
    assert_eq!(ids, [1, 4, 7, 2, 5, 3, 6]);
    // From the folders (replays carried over), given in any order.
    let folders: Vec<String> =
        [2, 0, 1].iter().map(|i| format!("out/eval-pid-thesis-shard-{i}-of-3")).collect();
    let mut args = vec!["merge"];
    args.extend(folders.iter().map(String::as_str));
    ok(&gnc(&args, &d));
    let merged_dir = d.join("out/eval-pid-thesis");
    let merged: Value =
        serde_json::from_str(&std::fs::read_to_string(merged_dir.join("eval.json")).unwrap()).unwrap();
    assert!(merged.get("shard").is_none());
    assert_eq!(strip(merged), strip(whole.clone()));
    for c in 1..=7 {
        assert!(merged_dir.join(format!("case-{c:02}.html")).is_file(), "replay of case {c}");
    }
    // From the --json files.
    ok(&gnc(&["merge", "shard-0.json", "shard-1.json", "shard-2.json", "--out", "from-json"], &d));
    let merged: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("from-json/eval.json")).unwrap()).unwrap();
    assert_eq!(strip(merged), strip(whole));
}

#[test]
fn bad_shards_and_bad_merges_exit_2_and_write_nothing() {
    let d = scratch("bad");
    for (i, args) in [["--controller", "lqr"], ["--controller", "pid"]].iter().enumerate() {
        let mut a = vec!["eval", "--cases", "dispersed:4:1", "--shard"];
        a.push(if i == 0 { "0/2" } else { "1/2" });
        a.extend_from_slice(args);
        a.extend_from_slice(&["--json", "--no-replays"]);
        std::fs::write(d.join(format!("s{i}.json")), ok(&gnc(&a, &d))).unwrap();
    }
    let a0 = ok(&gnc(
        &[
            "eval",
            "--cases",
            "dispersed:4:1",
            "--shard",
            "0/2",
            "--controller",
            "pid",
            "--json",
            "--no-replays",
        ],
        &d,
    ));
    std::fs::write(d.join("p0.json"), a0).unwrap();
    let whole =
        ok(&gnc(&["eval", "--cases", "dispersed:4:1", "--controller", "pid", "--json", "--no-replays"], &d));
    std::fs::write(d.join("whole.json"), whole).unwrap();
    std::fs::create_dir_all(d.join("mc")).unwrap();
    for (args, needle) in [
        (&["eval", "--shard", "2/2", "--no-replays"][..], "--shard"),
        (&["eval", "--shard", "1", "--no-replays"][..], "--shard"),
        (&["merge", "s0.json", "s1.json", "--out", "o"][..], "another evaluation"),
        (&["merge", "p0.json", "--out", "o"][..], "shards missing: 1/2"),
        (&["merge", "p0.json", "p0.json", "--out", "o"][..], "given twice"),
        (&["merge", "whole.json", "--out", "o"][..], "not of a shard"),
        (&["merge", "p0.json", "mc", "--out", "o"][..], "mixed"),
    ] {
        let o = gnc(args, &d);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!d.join("o").exists(), "{args:?} wrote output");
    }
}
