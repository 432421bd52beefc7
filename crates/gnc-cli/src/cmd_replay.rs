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

/// Run `gnc replay`: returns the process exit code (0 on success; 2 when the episode file is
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
    args.out.clone().unwrap_or_else(|| args.file.with_extension("html"))
}

fn replay(args: &ReplayArgs) -> Result<PathBuf, (i32, String)> {
    let file: &Path = &args.file;
    let text = std::fs::read_to_string(file).map_err(|e| (2, format!("{}: {e}", file.display())))?;
    let episode =
        gnc_rocket::replay::Episode::from_json(&text).map_err(|e| (2, format!("{}: {e}", file.display())))?;
    let out = output_path(args);
    if out == args.file {
        return Err((
            2,
            format!("{}: the output would overwrite the episode file; pass --out", out.display()),
        ));
    }
    let html = gnc_rocket::replay::to_html(&episode);
    gnc::sim::output::write_atomic(&out, html.as_bytes()).map_err(|e| (1, e.to_string()))?;
    Ok(out)
}
