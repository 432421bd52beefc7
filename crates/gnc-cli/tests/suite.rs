//! `gnc run` with no argument (the suite) and `gnc report`: the results layout, identical
//! reruns apart from the measured times, the report rebuilt from the results, bad input.

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn gnc(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gnc")).args(args).current_dir(cwd).output().expect("gnc runs")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gnc-suite-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Every file under `root`, by relative path.
fn files(root: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(root).unwrap().to_string_lossy().replace('\\', "/");
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// A JSON document without its `measured` objects (at any depth).
fn strip_measured(v: &mut Value) {
    match v {
        Value::Object(o) => {
            o.remove("measured");
            o.values_mut().for_each(strip_measured);
        }
        Value::Array(a) => a.iter_mut().for_each(strip_measured),
        _ => {}
    }
}

#[test]
fn the_suite_reruns_identically_apart_from_measured_times_and_the_report_rebuilds() {
    let d = scratch("rerun");
    ok(&gnc(&["run", "--quiet", "--out", "a"], &d));
    let o = gnc(&["run", "--json", "--out", "b"], &d);
    ok(&o);
    let summary: Value = serde_json::from_slice(&o.stdout).expect("--json prints one JSON object");
    assert_eq!(summary["ok"], true);
    assert_eq!(summary["landing"].as_object().unwrap().len(), 6, "pid, thesis-pid, lqr, mpc, qlearn, td3");
    assert!(summary["landing"]["mpc"]["thesis_landed"].as_u64().unwrap() >= 22, "{}", summary["landing"]);
    assert!(summary["measured"]["total_wall_s"].as_f64().unwrap() > 0.0);

    let (a, b) = (files(&d.join("a")), files(&d.join("b")));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>(), "the same files");
    let manifest: Value = serde_json::from_slice(&a["suite.json"]).unwrap();
    let measured: Vec<&str> =
        manifest["measured_files"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    for f in ["tether-retrieval/solve_times.csv", "ocp/solve_ms.csv", "landing/mpc/control_us.csv"] {
        assert!(measured.contains(&f), "{f} is listed as measured: {measured:?}");
    }
    let mut compared = 0;
    for (name, bytes) in &a {
        let page = name == "index.html" || name.starts_with("report/");
        if page || measured.contains(&name.as_str()) {
            continue;
        }
        if name.ends_with(".json") {
            let (mut x, mut y): (Value, Value) =
                (serde_json::from_slice(bytes).unwrap(), serde_json::from_slice(&b[name]).unwrap());
            strip_measured(&mut x);
            strip_measured(&mut y);
            assert!(x == y, "{name} differs apart from its measured fields");
        } else {
            assert!(*bytes == b[name], "{name} differs");
        }
        compared += 1;
    }
    assert!(compared > 80, "only {compared} files compared");
    // The measured files really hold times that vary: at least one differs (a guard that the
    // exclusions are not hiding everything).
    assert!(measured.iter().any(|f| a[*f] != b[*f]));

    // The report: every figure the page shows exists; `gnc report` rebuilds the same page.
    // minijinja's HTML escaping writes `/` as `&#x2f;` (browsers read it back as `/`).
    let index = String::from_utf8(a["index.html"].clone()).unwrap().replace("&#x2f;", "/");
    for part in index.split("<img src=\"").skip(1) {
        let src = &part[..part.find('"').unwrap()];
        assert!(a.contains_key(src), "index.html shows {src}, which does not exist");
    }
    assert!(index.matches("<img src=").count() >= 20);
    assert!(!index.contains("http://") && !index.contains("https://"), "works offline");
    for c in ["pid", "thesis-pid", "lqr", "mpc", "qlearn", "td3"] {
        assert!(index.contains(&format!("replays/case-01.html#{c}")), "replay link of {c}");
    }
    std::fs::remove_file(d.join("a/index.html")).unwrap();
    std::fs::remove_dir_all(d.join("a/report")).unwrap();
    ok(&gnc(&["report", "a"], &d));
    let rebuilt = files(&d.join("a"));
    assert!(rebuilt["index.html"] == a["index.html"], "gnc report rebuilds the same page");
    for (name, bytes) in a.iter().filter(|(n, _)| n.starts_with("report/")) {
        assert!(rebuilt[name] == *bytes, "{name} rebuilt differently");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn report_refuses_a_folder_that_is_not_a_results_folder() {
    let d = scratch("bad");
    let o = gnc(&["report", "nowhere"], &d);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("nowhere/suite.json") || err.contains("nowhere\\suite.json"), "{err}");
    std::fs::create_dir_all(d.join("x")).unwrap();
    std::fs::write(d.join("x/suite.json"), "{\"format\": 1}").unwrap();
    let o = gnc(&["report", "x"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("suite.json"));
    assert!(!d.join("x/index.html").exists(), "nothing written");
    std::fs::remove_dir_all(&d).unwrap();
}
