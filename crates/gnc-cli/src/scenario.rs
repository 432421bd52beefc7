//! Scenario files: TOML with `name`, `seed`, an optional `description`, and exactly one table
//! named after the scenario's kind (e.g. `[cart-pendulum]`). Unknown keys are refused. Errors
//! name the file, line and column, the key and what is accepted.

use crate::cart_pendulum::CartPendulumScenario;
use gnc::config::InvalidField;
use gnc::sim::output::{OutputSet, RunSummary};
use gnc_rocket::scenario::{FreefallScenario, HoverScenario};
use gnc_tether::retrieval_loop::TetherRetrieval;
use gnc_tether::scenario::TetherEstimation;
use serde::Deserialize;
use std::path::Path;

/// The built-in scenarios, embedded in the binary: (file name, contents).
pub const BUILTIN: &[(&str, &str)] = &[
    ("cart-pendulum.toml", include_str!("../../../scenarios/cart-pendulum.toml")),
    ("rocket-freefall.toml", include_str!("../../../scenarios/rocket-freefall.toml")),
    ("rocket-hover.toml", include_str!("../../../scenarios/rocket-hover.toml")),
    ("tether-estimation.toml", include_str!("../../../scenarios/tether-estimation.toml")),
    ("tether-retrieval.toml", include_str!("../../../scenarios/tether-retrieval.toml")),
];

fn default_seed() -> u64 {
    1
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    name: String,
    #[serde(default)]
    description: String,
    #[serde(default = "default_seed")]
    seed: u64,
    #[serde(rename = "cart-pendulum")]
    cart_pendulum: Option<CartPendulumScenario>,
    #[serde(rename = "rocket-freefall")]
    rocket_freefall: Option<FreefallScenario>,
    #[serde(rename = "rocket-hover")]
    rocket_hover: Option<HoverScenario>,
    #[serde(rename = "tether-estimation")]
    tether_estimation: Option<TetherEstimation>,
    #[serde(rename = "tether-retrieval")]
    tether_retrieval: Option<TetherRetrieval>,
}

/// A scenario's kind and its parameters.
pub enum Kind {
    /// The harness demo.
    CartPendulum(Box<CartPendulumScenario>),
    /// Rocket free fall (engines off).
    RocketFreefall(Box<FreefallScenario>),
    /// Rocket hover under design-model feedback.
    RocketHover(Box<HoverScenario>),
    /// Tether state estimation: multibody truth, three sensors, a Kalman filter.
    TetherEstimation(Box<TetherEstimation>),
    /// Tether retrieval under the real-time NMPC: multibody truth, three sensors, CKF.
    TetherRetrieval(Box<TetherRetrieval>),
}

/// All kind table names, for error messages.
pub const KINDS: &[&str] =
    &["cart-pendulum", "rocket-freefall", "rocket-hover", "tether-estimation", "tether-retrieval"];

impl Kind {
    /// The kind's table name.
    pub fn name(&self) -> &'static str {
        match self {
            Kind::CartPendulum(_) => "cart-pendulum",
            Kind::RocketFreefall(_) => "rocket-freefall",
            Kind::RocketHover(_) => "rocket-hover",
            Kind::TetherEstimation(_) => "tether-estimation",
            Kind::TetherRetrieval(_) => "tether-retrieval",
        }
    }
    fn validate(&self) -> Result<(), InvalidField> {
        match self {
            Kind::CartPendulum(s) => s.validate(),
            Kind::RocketFreefall(s) => s.validate(),
            Kind::RocketHover(s) => s.validate(),
            Kind::TetherEstimation(s) => s.validate(),
            Kind::TetherRetrieval(s) => s.validate(),
        }
    }
    /// Set the rocket world's behaviour preset; false (and nothing changed) for other kinds.
    pub fn set_preset(&mut self, p: gnc_rocket::params::Preset) -> bool {
        match self {
            Kind::RocketFreefall(s) => s.env.preset = p,
            Kind::RocketHover(s) => s.env.preset = p,
            Kind::CartPendulum(_) | Kind::TetherEstimation(_) | Kind::TetherRetrieval(_) => return false,
        }
        true
    }
    /// Run it.
    pub fn run(
        &self,
        name: &str,
        seed: u64,
    ) -> Result<(RunSummary, OutputSet), Box<dyn std::error::Error + Send + Sync>> {
        match self {
            Kind::CartPendulum(s) => s.run(name, seed),
            Kind::RocketFreefall(s) => s.run(name, seed),
            Kind::RocketHover(s) => s.run(name, seed),
            Kind::TetherEstimation(s) => s.run(name, seed),
            Kind::TetherRetrieval(s) => s.run(name, seed),
        }
    }
}

/// A loaded, validated scenario.
pub struct Scenario {
    /// Output folder name.
    pub name: String,
    /// One line for listings.
    pub description: String,
    /// Seed of every random stream.
    pub seed: u64,
    /// What to run.
    pub kind: Kind,
    /// The scenario's source text (copied into the results for provenance and `--resume`).
    pub text: String,
}

/// A scenario that could not be loaded: one line, `file:line:column: message`.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct LoadError(pub String);

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// The span of a dotted key's value, by walking the spanned document.
fn key_span(text: &str, dotted: &str) -> Option<std::ops::Range<usize>> {
    use toml::de::{DeTable, DeValue};
    let doc = DeTable::parse(text).ok()?;
    let mut table = doc.get_ref();
    let parts: Vec<&str> = dotted.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        let (k, v) = table.iter().find(|(k, _)| k.get_ref().as_ref() == *part)?;
        if i + 1 == parts.len() {
            return Some(k.span().start..v.span().end);
        }
        match v.get_ref() {
            DeValue::Table(t) => table = t,
            _ => return None,
        }
    }
    None
}

/// The key on the line holding `offset` (text before `=`), for type errors whose message does
/// not name it.
fn key_on_line(text: &str, offset: usize) -> Option<String> {
    let start = text[..offset.min(text.len())].rfind('\n').map_or(0, |i| i + 1);
    let line = text[start..].lines().next()?;
    let (k, _) = line.split_once('=')?;
    let k = k.trim();
    (!k.is_empty()).then(|| k.to_string())
}

fn is_safe_name(n: &str) -> bool {
    !n.is_empty() && n.len() <= 64 && n.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}

/// Parse and validate scenario text; `origin` names the file in messages.
///
/// # Errors
/// [`LoadError`] with file, line, column, key and what is accepted.
pub fn parse(origin: &str, text: &str) -> Result<Scenario, LoadError> {
    let file: ScenarioFile = toml::from_str(text).map_err(|e| {
        let msg = e.message().trim().replace('\n', " ");
        match e.span() {
            Some(sp) => {
                let (l, c) = line_col(text, sp.start);
                let key = if msg.contains("unknown field") || msg.contains("missing field") {
                    String::new()
                } else {
                    key_on_line(text, sp.start).map(|k| format!("key `{k}`: ")).unwrap_or_default()
                };
                LoadError(format!("{origin}:{l}:{c}: {key}{msg}"))
            }
            None => LoadError(format!("{origin}: {msg}")),
        }
    })?;
    if !is_safe_name(&file.name) {
        let (l, c) = key_span(text, "name").map_or((1, 1), |s| line_col(text, s.start));
        return Err(LoadError(format!(
            "{origin}:{l}:{c}: key `name` = {:?}: expected 1–64 characters of letters, digits, `-` or `_` (it names the output folder)",
            file.name
        )));
    }
    let mut kinds = Vec::new();
    if let Some(s) = file.cart_pendulum {
        kinds.push(Kind::CartPendulum(Box::new(s)));
    }
    if let Some(s) = file.rocket_freefall {
        kinds.push(Kind::RocketFreefall(Box::new(s)));
    }
    if let Some(s) = file.rocket_hover {
        kinds.push(Kind::RocketHover(Box::new(s)));
    }
    if let Some(s) = file.tether_estimation {
        kinds.push(Kind::TetherEstimation(Box::new(s)));
    }
    if let Some(s) = file.tether_retrieval {
        kinds.push(Kind::TetherRetrieval(Box::new(s)));
    }
    if kinds.len() != 1 {
        return Err(LoadError(format!(
            "{origin}: expected exactly one scenario table, found {}; accepted tables: {}",
            kinds.len(),
            KINDS.iter().map(|k| format!("[{k}]")).collect::<Vec<_>>().join(", ")
        )));
    }
    let kind = kinds.pop().expect("one");
    if let Err(e) = kind.validate() {
        let full = format!("{}.{}", kind.name(), e.key);
        let (l, c) = key_span(text, &full).map_or_else(
            // A defaulted field is absent from the file: point at its table.
            || key_span(text, kind.name()).map_or((1, 1), |s| line_col(text, s.start)),
            |s| line_col(text, s.start),
        );
        return Err(LoadError(format!(
            "{origin}:{l}:{c}: key `{full}` = {}: expected {}",
            e.value, e.accepted
        )));
    }
    Ok(Scenario {
        name: file.name,
        description: file.description,
        seed: file.seed,
        kind,
        text: text.to_string(),
    })
}

/// Load a scenario from a file path or a built-in name (with or without `.toml`).
///
/// # Errors
/// A missing/unreadable file, or any [`parse`] error.
pub fn load(arg: &str) -> Result<Scenario, LoadError> {
    let path = Path::new(arg);
    if path.exists() {
        let text =
            std::fs::read_to_string(path).map_err(|e| LoadError(format!("{arg}: cannot read: {e}")))?;
        return parse(arg, &text);
    }
    let stem = arg.trim_end_matches(".toml");
    if let Some((f, text)) = BUILTIN.iter().find(|(f, _)| f.trim_end_matches(".toml") == stem) {
        return parse(&format!("<built-in {f}>"), text);
    }
    Err(LoadError(format!(
        "{arg}: no such file, and not a built-in scenario (built-ins: {})",
        BUILTIN.iter().map(|(f, _)| f.trim_end_matches(".toml")).collect::<Vec<_>>().join(", ")
    )))
}

/// Why [`Scenario::execute`] did not complete.
#[derive(Debug, thiserror::Error)]
pub enum ExecError {
    /// The scenario itself failed (its message).
    #[error("scenario `{name}` failed: {message}")]
    Failed {
        /// Scenario name.
        name: String,
        /// What failed.
        message: String,
    },
    /// The results could not be written.
    #[error("writing results: {0}")]
    Write(#[from] std::io::Error),
}

impl Scenario {
    /// The exact input of a run with `seed`: the seed line, then the scenario text (written
    /// as `input.toml`; `--resume` compares it).
    pub fn input_text(&self, seed: u64) -> String {
        format!("# seed used: {seed}\n{}", self.text)
    }

    /// The summary of an earlier complete run of the same input in `dir`, if there is one.
    pub fn previous_run(&self, dir: &Path, seed: u64) -> Option<serde_json::Value> {
        let old = std::fs::read_to_string(dir.join("input.toml")).ok()?;
        if old != self.input_text(seed) {
            return None;
        }
        let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
        serde_json::from_str(&text).ok()
    }

    /// Run with `seed` and commit the results to `dir` (replacing it as a whole): the
    /// scenario's files, `input.toml` and `summary.json`.
    ///
    /// # Errors
    /// [`ExecError::Failed`] (nothing written) or [`ExecError::Write`].
    pub fn execute(&self, seed: u64, dir: &Path) -> Result<RunSummary, ExecError> {
        let (summary, files) = self.run_files(seed)?;
        files.commit(dir)?;
        Ok(summary)
    }

    /// Run with `seed` as `gnc run` does (the one code path of the CLI and the Python
    /// package), writing nothing: the summary, and every file of the results folder — the
    /// kind's own, `input.toml` ([`Scenario::input_text`]) and `summary.json` (the summary,
    /// whose `files` lists them all).
    ///
    /// # Errors
    /// [`ExecError::Failed`].
    pub fn run_files(&self, seed: u64) -> Result<(RunSummary, OutputSet), ExecError> {
        let (mut summary, mut files) = self
            .kind
            .run(&self.name, seed)
            .map_err(|e| ExecError::Failed { name: self.name.clone(), message: e.to_string() })?;
        files.add("input.toml", self.input_text(seed));
        summary.files = files.names();
        summary.files.push("summary.json".into());
        files.add("summary.json", serde_json::to_string_pretty(&summary).expect("serialisable") + "\n");
        Ok((summary, files))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_parse_and_validate() {
        for (f, text) in BUILTIN {
            parse(f, text).unwrap_or_else(|e| panic!("{f}: {e}"));
        }
    }

    #[test]
    fn errors_name_line_column_and_key() {
        let base = "name = \"x\"\nseed = 3\n[cart-pendulum]\nt_end_s = 5.0\n";
        let e = parse("f.toml", &format!("{base}bogus = 1\n")).err().unwrap().0;
        assert!(e.starts_with("f.toml:5:1:") && e.contains("bogus") && e.contains("t_end_s"), "{e}");
        let e = parse("f.toml", "name = \"x\"\n[cart-pendulum]\nt_end_s = \"long\"\n").err().unwrap().0;
        assert!(e.starts_with("f.toml:3:") && e.contains("t_end_s"), "{e}");
        let e = parse("f.toml", "name = \"x\"\n[cart-pendulum]\nt_end_s = -1.0\n").err().unwrap().0;
        assert!(
            e.starts_with("f.toml:3:1:") && e.contains("cart-pendulum.t_end_s") && e.contains("> 0"),
            "{e}"
        );
        let e = parse("f.toml", "name = \"x\"\n[cart-pendulum.angle]\nkp = nan\n").err().unwrap().0;
        assert!(e.starts_with("f.toml:3:1:") && e.contains("cart-pendulum.angle.kp"), "{e}");
        let e = parse("f.toml", "name = \"x\"\n").err().unwrap().0;
        assert!(e.contains("[cart-pendulum]"), "{e}");
        let e = parse("f.toml", "name = \"../etc\"\n[cart-pendulum]\n").err().unwrap().0;
        assert!(e.starts_with("f.toml:1:1:") && e.contains("name"), "{e}");
    }
}
