//! Time-series logs and atomic result files.
//!
//! Every result file is written to a temporary sibling and renamed into place, so a crash or an
//! error never leaves a half-written file; a results folder is created only once its first file
//! is ready ([`write_atomic`]).
//!
//! ```
//! use gnc::sim::output::TimeSeries;
//! let mut log = TimeSeries::new(["t", "x"]);
//! log.push(&[0.0, 1.0]);
//! log.push(&[0.1, 0.5]);
//! assert_eq!(log.column("x").unwrap(), vec![1.0, 0.5]);
//! assert!(log.to_csv().starts_with("t,x\n0,1\n"));
//! ```

use serde::Serialize;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A table of named columns sampled at rows (typically time first).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct TimeSeries {
    names: Vec<String>,
    data: Vec<f64>,
}

impl TimeSeries {
    /// An empty log with these column names.
    pub fn new<I: IntoIterator<Item = S>, S: Into<String>>(names: I) -> Self {
        Self { names: names.into_iter().map(Into::into).collect(), data: Vec::new() }
    }
    /// Reserve room for `rows` rows (avoid reallocation in a simulation loop).
    pub fn reserve(&mut self, rows: usize) {
        self.data.reserve(rows * self.names.len());
    }
    /// Column names.
    pub fn names(&self) -> &[String] {
        &self.names
    }
    /// Number of rows.
    pub fn len(&self) -> usize {
        if self.names.is_empty() { 0 } else { self.data.len() / self.names.len() }
    }
    /// True when no row has been logged.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Append one row.
    ///
    /// # Panics
    /// If `row` does not have one value per column (a programming error, not user input).
    pub fn push(&mut self, row: &[f64]) {
        assert_eq!(row.len(), self.names.len(), "row length must equal the number of columns");
        self.data.extend_from_slice(row);
    }
    /// Row `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        let n = self.names.len();
        &self.data[i * n..(i + 1) * n]
    }
    /// A copy of the named column.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let c = self.names.iter().position(|n| n == name)?;
        Some((0..self.len()).map(|i| self.row(i)[c]).collect())
    }
    /// CSV text: a header line, then one line per row; numbers in Rust's shortest round-trip
    /// form (so a CSV reproduces the `f64` values exactly).
    pub fn to_csv(&self) -> String {
        let mut s = self.names.join(",");
        s.push('\n');
        for i in 0..self.len() {
            for (j, v) in self.row(i).iter().enumerate() {
                if j > 0 {
                    s.push(',');
                }
                s.push_str(&format!("{v}"));
            }
            s.push('\n');
        }
        s
    }
}

/// The headline numbers of one scenario run, printed by `gnc run` and written as `summary.json`.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RunSummary {
    /// Scenario name.
    pub scenario: String,
    /// Scenario kind (which runner).
    pub kind: String,
    /// Seed used.
    pub seed: u64,
    /// Named figures (units in the name, e.g. `rms_error_rad`).
    pub metrics: BTreeMap<String, f64>,
    /// Counters (fallbacks, rejected measurements, …).
    pub counts: BTreeMap<String, u64>,
    /// Measured figures (wall and compute times, units in the name): they vary from run to
    /// run, unlike every other field, so they are kept apart.
    pub measured: BTreeMap<String, f64>,
    /// Files written, relative to the output folder.
    pub files: Vec<String>,
    /// Those of `files` that hold measured times (they differ between two runs of the same
    /// scenario and seed; every other file is the same byte for byte).
    pub measured_files: Vec<String>,
}

/// Write `contents` to `path` atomically: temporary sibling file, fsync, rename. Creates the
/// parent folder if needed.
///
/// # Errors
/// Any I/O error, with the path in its message.
pub fn write_atomic(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    let ctx = |e: std::io::Error| std::io::Error::new(e.kind(), format!("{}: {e}", path.display()));
    if let Some(dir) = path.parent()
        && !dir.as_os_str().is_empty()
    {
        std::fs::create_dir_all(dir).map_err(ctx)?;
    }
    let mut tmp = PathBuf::from(path);
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    tmp.set_file_name(format!(".{name}.tmp{}", std::process::id()));
    {
        let mut f = std::fs::File::create(&tmp).map_err(ctx)?;
        f.write_all(contents).map_err(ctx)?;
        f.sync_all().map_err(ctx)?;
    }
    std::fs::rename(&tmp, path).map_err(ctx)
}

/// A set of result files built in memory and committed together: nothing reaches the output
/// folder unless the whole run succeeded. The folder is written as a temporary sibling and
/// renamed into place (an existing folder of that name is replaced).
#[derive(Debug, Default)]
pub struct OutputSet {
    files: Vec<(String, Vec<u8>)>,
}

impl OutputSet {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }
    /// Add a file (relative name) with its contents.
    pub fn add(&mut self, name: impl Into<String>, contents: impl Into<Vec<u8>>) {
        self.files.push((name.into(), contents.into()));
    }
    /// Relative names added so far.
    pub fn names(&self) -> Vec<String> {
        self.files.iter().map(|(n, _)| n.clone()).collect()
    }
    /// Write every file under `dir` (created as a whole, atomically replacing any old folder).
    ///
    /// # Errors
    /// Any I/O error, with the path in its message.
    pub fn commit(&self, dir: &Path) -> std::io::Result<()> {
        let ctx =
            |p: &Path, e: std::io::Error| std::io::Error::new(e.kind(), format!("{}: {e}", p.display()));
        let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
        let tmp = dir.with_file_name(format!(".{name}.tmp{}", std::process::id()));
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(|e| ctx(&tmp, e))?;
        }
        for (rel, data) in &self.files {
            write_atomic(&tmp.join(rel), data)?;
        }
        std::fs::create_dir_all(&tmp).map_err(|e| ctx(&tmp, e))?;
        if dir.exists() {
            std::fs::remove_dir_all(dir).map_err(|e| ctx(dir, e))?;
        }
        std::fs::rename(&tmp, dir).map_err(|e| ctx(dir, e))
    }
}
