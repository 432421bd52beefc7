//! Reading a results folder of `gnc run`: the manifest `suite.json`, JSON and CSV files, each
//! error naming the file.

use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Why a results folder could not be read or the report not written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file is missing or malformed (exit code 2).
    #[error("{path}: {message}")]
    Input {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Writing the report failed (exit code 1).
    #[error("writing the report: {0}")]
    Write(String),
}

pub(crate) fn input(path: &Path, message: impl std::fmt::Display) -> ReportError {
    ReportError::Input { path: path.to_path_buf(), message: message.to_string() }
}

/// `suite.json`: what the suite ran and where (see [`crate::suite`]).
#[derive(Clone, Debug, Deserialize)]
pub struct Manifest {
    /// Format version ([`crate::suite::FORMAT`]).
    pub format: u32,
    /// The seed override, if any.
    pub seed: Option<u64>,
    /// Rocket world preset.
    pub preset: String,
    /// Scenario folders.
    pub scenarios: Vec<String>,
    /// The OCP benchmark's folder, if it ran.
    pub ocp: Option<String>,
    /// Landing controllers (folders `landing/<name>`).
    pub landing: Vec<String>,
    /// The replay pages' folder, if any.
    pub replays: Option<String>,
    /// Files holding measured times.
    pub measured_files: Vec<String>,
    /// Measured wall times.
    pub measured: ManifestMeasured,
}

/// The measured part of `suite.json`.
#[derive(Clone, Debug, Deserialize)]
pub struct ManifestMeasured {
    /// Wall time per job, s.
    pub wall_s: BTreeMap<String, f64>,
    /// Wall time of the whole suite, s.
    pub total_wall_s: f64,
}

/// Read and parse a JSON file.
pub fn json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, ReportError> {
    let text = std::fs::read_to_string(path).map_err(|e| input(path, e))?;
    serde_json::from_str(&text).map_err(|e| input(path, e))
}

/// The manifest of `dir`.
///
/// # Errors
/// Missing, malformed, or of another format version.
pub fn manifest(dir: &Path) -> Result<Manifest, ReportError> {
    let path = dir.join("suite.json");
    let m: Manifest = json(&path)?;
    if m.format != crate::suite::FORMAT {
        return Err(input(&path, format!("format {}, this build reads {}", m.format, crate::suite::FORMAT)));
    }
    Ok(m)
}

/// A CSV file of numbers with a header line (as [`gnc::sim::output::TimeSeries::to_csv`]
/// writes).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Csv {
    /// Column names.
    pub names: Vec<String>,
    /// Rows.
    pub rows: Vec<Vec<f64>>,
}

impl Csv {
    /// Read `path`.
    ///
    /// # Errors
    /// Missing file, no header, a row of another length or a field that is not a number
    /// (with its line).
    pub fn read(path: &Path) -> Result<Self, ReportError> {
        let text = std::fs::read_to_string(path).map_err(|e| input(path, e))?;
        let mut lines = text.lines();
        let names: Vec<String> =
            lines.next().ok_or_else(|| input(path, "empty file"))?.split(',').map(str::to_string).collect();
        let mut rows = Vec::new();
        for (i, line) in lines.enumerate() {
            let row: Result<Vec<f64>, _> = line.split(',').map(str::parse::<f64>).collect();
            let row = row.map_err(|e| input(path, format!("line {}: {e}", i + 2)))?;
            if row.len() != names.len() {
                return Err(input(
                    path,
                    format!("line {}: {} fields, the header has {}", i + 2, row.len(), names.len()),
                ));
            }
            rows.push(row);
        }
        Ok(Self { names, rows })
    }

    /// The named column.
    ///
    /// # Errors
    /// No such column (naming `path`).
    pub fn column(&self, name: &str, path: &Path) -> Result<Vec<f64>, ReportError> {
        let c = self
            .names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| input(path, format!("no column `{name}`")))?;
        Ok(self.rows.iter().map(|r| r[c]).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_reads_numbers_and_names_bad_lines() {
        let d = std::env::temp_dir().join(format!("gnc-report-csv-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join("a.csv");
        std::fs::write(&p, "t,x\n0,1\n0.5,NaN\n").unwrap();
        let c = Csv::read(&p).unwrap();
        assert_eq!(c.column("t", &p).unwrap(), vec![0.0, 0.5]);
        assert!(c.column("x", &p).unwrap()[1].is_nan());
        assert!(c.column("y", &p).unwrap_err().to_string().contains("no column `y`"));
        std::fs::write(&p, "t,x\n0,1\n2\n").unwrap();
        let e = Csv::read(&p).unwrap_err().to_string();
        assert!(e.contains("a.csv") && e.contains("line 3"), "{e}");
        std::fs::write(&p, "t\nabc\n").unwrap();
        assert!(Csv::read(&p).unwrap_err().to_string().contains("line 2"));
        std::fs::remove_dir_all(&d).unwrap();
    }
}
