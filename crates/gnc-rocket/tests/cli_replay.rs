//! Compiles and exercises `gnc-cli/src/cmd_replay.rs` (the `gnc replay` command) against this
//! crate, so it is tested before the CLI wires it in.

#[path = "../../gnc-cli/src/cmd_replay.rs"]
mod cmd_replay;

use clap::Parser;
use cmd_replay::{ReplayArgs, run};
use gnc_rocket::params::{VehicleParams, WorldParams};
use gnc_rocket::replay::Episode;
use gnc_rocket::world::{Actuation, RocketWorld};

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    args: ReplayArgs,
}

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("gnc-rocket-cli-replay-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn replay_writes_one_html_page_from_an_episode() {
    let dir = temp_dir("ok");
    let mut w = RocketWorld::new(&WorldParams::default(), &VehicleParams::default(), 16.5, 20.0).unwrap();
    let mut ep = Episode::new(&w);
    for _ in 0..20 {
        w.step(&Actuation { main_throttle: 0.6, ..Actuation::off() });
        ep.record(&w);
    }
    let json = dir.join("replay.json");
    std::fs::write(&json, ep.to_json()).unwrap();
    let cli = Cli::parse_from(["gnc-replay", json.to_str().unwrap()]);
    assert_eq!(cli.args.out, None);
    assert_eq!(run(&cli.args), 0);
    let html = std::fs::read_to_string(dir.join("replay.html")).unwrap();
    assert!(html.contains("<canvas") && html.contains("\"frames\""));
    let out = dir.join("page.html");
    let cli = Cli::parse_from(["gnc-replay", json.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(run(&cli.args), 0);
    assert!(out.exists());
    // Refuses to overwrite its input.
    let same = ReplayArgs { file: json.clone(), out: Some(json.clone()) };
    assert_eq!(run(&same), 1);
    assert_eq!(std::fs::read_to_string(&json).unwrap(), ep.to_json());
}

#[test]
fn replay_of_a_bad_file_fails_and_writes_nothing() {
    let dir = temp_dir("bad");
    let missing = ReplayArgs { file: dir.join("missing.json"), out: None };
    assert_eq!(run(&missing), 1);
    let bad = dir.join("bad.json");
    std::fs::write(&bad, "{\"version\": 1, \"frames\": []}").unwrap();
    assert_eq!(run(&ReplayArgs { file: bad.clone(), out: None }), 1);
    assert!(!dir.join("bad.html").exists());
}
