//! `gnc replay FILE`: turn a saved rocket episode (`replay.json`) into one self-contained HTML
//! page that animates it (canvas, play/pause, time slider). The page is written atomically; a
//! malformed or invalid episode writes nothing.

use std::path::{Path, PathBuf};

/// Arguments of `gnc replay`.
#[derive(Clone, Debug, PartialEq, Eq, clap::Args)]
pub struct ReplayArgs {
    /// Episode file (JSON written by a rocket run, e.g. gnc-out/rocket-hover/replay.json).
    pub file: PathBuf,
    /// Output HTML file [default: FILE with the extension .html].
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Run `gnc replay`: returns the process exit code (0 on success, 1 on any error, reported on
/// stderr as one line naming the file).
pub fn run(args: &ReplayArgs) -> i32 {
    match replay(args) {
        Ok(out) => {
            println!("wrote {}", out.display());
            0
        }
        Err(e) => {
            eprintln!("error: {e}");
            1
        }
    }
}

fn output_path(args: &ReplayArgs) -> PathBuf {
    args.out.clone().unwrap_or_else(|| args.file.with_extension("html"))
}

fn replay(args: &ReplayArgs) -> Result<PathBuf, String> {
    let file: &Path = &args.file;
    let text = std::fs::read_to_string(file).map_err(|e| format!("{}: {e}", file.display()))?;
    let episode =
        gnc_rocket::replay::Episode::from_json(&text).map_err(|e| format!("{}: {e}", file.display()))?;
    let out = output_path(args);
    if out == args.file {
        return Err(format!("{}: the output would overwrite the episode file; pass --out", out.display()));
    }
    let html = gnc_rocket::replay::to_html(&episode);
    gnc::sim::output::write_atomic(&out, html.as_bytes()).map_err(|e| e.to_string())?;
    Ok(out)
}
