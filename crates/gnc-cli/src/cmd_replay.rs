//! `gnc replay FILE...`: turn saved rocket episodes (`replay.json`) into one self-contained
//! HTML page that animates them (canvas, play/pause, time slider, telemetry strip; with
//! several files, a selector switches between the runs, named by their file stems). The page
//! is written atomically; a malformed or invalid episode writes nothing.

use std::path::{Path, PathBuf};

/// Arguments of `gnc replay`.
#[derive(Clone, Debug, PartialEq, Eq, clap::Args)]
pub struct ReplayArgs {
    /// Episode files (JSON written by a rocket run, e.g. gnc-out/rocket-hover/replay.json);
    /// several give one page with a run selector.
    #[arg(required = true, num_args = 1..)]
    pub files: Vec<PathBuf>,
    /// Output HTML file [default: the first FILE with the extension .html].
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Run `gnc replay`: returns the process exit code (0 on success; 2 when an episode file is
/// missing, malformed or would be overwritten; 1 when the page cannot be written), errors
/// reported on stderr as one line naming the file.
pub fn run(args: &ReplayArgs) -> i32 {
    match replay(args) {
        Ok(out) => {
            println!("wrote {}", out.display());
            0
        }
        Err((code, e)) => {
            eprintln!("error: {e}");
            code
        }
    }
}

fn output_path(args: &ReplayArgs) -> PathBuf {
    args.out.clone().unwrap_or_else(|| args.files[0].with_extension("html"))
}

/// The selector's name of each file: its stem, or its whole path when stems repeat.
fn run_names(files: &[PathBuf]) -> Vec<String> {
    let stem = |f: &Path| {
        f.file_stem().map_or_else(|| f.display().to_string(), |s| s.to_string_lossy().into_owned())
    };
    let stems: Vec<String> = files.iter().map(|f| stem(f)).collect();
    let unique = stems.iter().all(|s| stems.iter().filter(|t| *t == s).count() == 1);
    if unique { stems } else { files.iter().map(|f| f.display().to_string()).collect() }
}

fn replay(args: &ReplayArgs) -> Result<PathBuf, (i32, String)> {
    let mut episodes = Vec::with_capacity(args.files.len());
    for file in &args.files {
        let text = std::fs::read_to_string(file).map_err(|e| (2, format!("{}: {e}", file.display())))?;
        let episode = gnc_rocket::replay::Episode::from_json(&text)
            .map_err(|e| (2, format!("{}: {e}", file.display())))?;
        episodes.push(episode);
    }
    let out = output_path(args);
    if let Some(f) = args.files.iter().find(|f| **f == out) {
        return Err((2, format!("{}: the output would overwrite the episode file; pass --out", f.display())));
    }
    let names = run_names(&args.files);
    let runs: Vec<(&str, &gnc_rocket::replay::Episode)> =
        names.iter().map(String::as_str).zip(&episodes).collect();
    let html = gnc_rocket::replay::to_html_runs(&runs);
    gnc::sim::output::write_atomic(&out, html.as_bytes()).map_err(|e| (1, e.to_string()))?;
    Ok(out)
}
