//! Validation against recorded trajectories of the original simulator (`gnc validate rocket`).
//!
//! A reference file is a CSV with one header line and one row per step (the format of
//! `shared/data/rocket-reference/given/*.csv`; columns in [`REQUIRED_COLUMNS`]): row 0 is the
//! full state of the four bodies, row k the state after the k-th step under that row's action
//! and external force. [`validate`] starts from row 0, applies the file's actions and forces step
//! by step, compares every row before the file's first leg contact (after it, contact solvers
//! differ) and runs on to the episode's end (after the file's last row with its last action, at
//! most [`MAX_STEPS`] steps).
//!
//! ```
//! use gnc_rocket::validate::{Reference, validate};
//! use gnc_rocket::params::Preset;
//! let header = gnc_rocket::validate::REQUIRED_COLUMNS.join(",");
//! assert!(Reference::parse("x.csv", &header).unwrap_err().to_string().contains("no data rows"));
//! assert!(Reference::parse("x.csv", "step,t\n0,0\n").unwrap_err().to_string().contains("missing column"));
//! # let _ = (validate, Preset::Thesis);
//! ```

use crate::cases::MAX_STEPS;
use crate::env::{Env, EnvConfig, EnvError, ObservationMode, RecordedStart, ResetOptions, RocketEnv};
use crate::params::Preset;
use crate::world::{BodyState, VehicleBodies};
use serde::Serialize;

/// The columns a reference file must have (any order; others are ignored).
pub const REQUIRED_COLUMNS: [&str; 45] = [
    "step",
    "a_main",
    "a_side",
    "a_nozzle",
    "ext_fx",
    "ext_fy",
    "pos_x",
    "pos_y",
    "vx",
    "vy",
    "angle",
    "omega",
    "mass",
    "fuel",
    "contact_leg0",
    "contact_leg1",
    "s0",
    "s1",
    "s2",
    "s3",
    "s4",
    "s5",
    "done",
    "game_over",
    "awake",
    "leg0_x",
    "leg0_y",
    "leg0_angle",
    "leg1_x",
    "leg1_y",
    "leg1_angle",
    "nozzle_x",
    "nozzle_y",
    "nozzle_angle",
    "leg0_vx",
    "leg0_vy",
    "leg0_omega",
    "leg1_vx",
    "leg1_vy",
    "leg1_omega",
    "nozzle_vx",
    "nozzle_vy",
    "nozzle_omega",
    "engines_cut",
    "t",
];

/// A reference file that cannot be used.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ValidateError {
    /// A required column is absent.
    #[error("{file}: missing column `{column}` (required: {})", REQUIRED_COLUMNS.join(", "))]
    MissingColumn {
        /// The file.
        file: String,
        /// The column.
        column: String,
    },
    /// A cell is not a number (or a required value is not finite).
    #[error("{file}:{line}: column `{column}` = {value:?} is not a finite number")]
    BadNumber {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// The column.
        column: String,
        /// The text found.
        value: String,
    },
    /// A row has the wrong number of cells.
    #[error("{file}:{line}: {found} cells, the header has {expected}")]
    RowLength {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// Cells found.
        found: usize,
        /// Cells in the header.
        expected: usize,
    },
    /// The file has a header but no rows.
    #[error("{0}: no data rows")]
    Empty(String),
    /// The environment refused the recorded start.
    #[error("{file}: {source}")]
    Env {
        /// The file.
        file: String,
        /// The environment's error.
        source: EnvError,
    },
}

/// A parsed reference trajectory: the required columns, row by row.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    /// File name (for messages and the report).
    pub file: String,
    rows: Vec<[f64; REQUIRED_COLUMNS.len()]>,
}

/// Columns that may be `nan` (not applicable) and read as 0 where used.
const MAY_BE_NAN: [&str; 4] = ["ext_fx", "ext_fy", "a_nozzle", "t"];

fn col(name: &str) -> usize {
    REQUIRED_COLUMNS.iter().position(|c| *c == name).expect("a required column")
}

impl Reference {
    /// Parse CSV text (`file` names it in errors).
    ///
    /// # Errors
    /// A missing column, a row of the wrong length, a cell that is not a number, no rows.
    pub fn parse(file: &str, text: &str) -> Result<Self, ValidateError> {
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap_or("").split(',').map(str::trim).collect();
        let mut idx = [0usize; REQUIRED_COLUMNS.len()];
        for (k, c) in REQUIRED_COLUMNS.iter().enumerate() {
            idx[k] = header
                .iter()
                .position(|h| h == c)
                .ok_or_else(|| ValidateError::MissingColumn { file: file.into(), column: (*c).into() })?;
        }
        let mut rows = Vec::new();
        for (n, line) in lines.enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let cells: Vec<&str> = line.split(',').map(str::trim).collect();
            if cells.len() != header.len() {
                return Err(ValidateError::RowLength {
                    file: file.into(),
                    line: n + 2,
                    found: cells.len(),
                    expected: header.len(),
                });
            }
            let mut row = [0.0; REQUIRED_COLUMNS.len()];
            for (k, c) in REQUIRED_COLUMNS.iter().enumerate() {
                let text = cells[idx[k]];
                let v: f64 = text.parse().map_err(|_| ValidateError::BadNumber {
                    file: file.into(),
                    line: n + 2,
                    column: (*c).into(),
                    value: text.into(),
                })?;
                let allowed_nan = v.is_nan() && MAY_BE_NAN.contains(c);
                if !(v.is_finite() || allowed_nan) {
                    return Err(ValidateError::BadNumber {
                        file: file.into(),
                        line: n + 2,
                        column: (*c).into(),
                        value: text.into(),
                    });
                }
                row[k] = if v.is_nan() { 0.0 } else { v };
            }
            rows.push(row);
        }
        if rows.is_empty() {
            return Err(ValidateError::Empty(file.into()));
        }
        Ok(Self { file: file.into(), rows })
    }

    /// Number of rows (row 0 is the start).
    pub fn len(&self) -> usize {
        self.rows.len()
    }
    /// True when there are no rows (never, once parsed).
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    fn get(&self, row: usize, name: &str) -> f64 {
        self.rows[row][col(name)]
    }

    fn body(&self, row: usize, p: &str) -> BodyState {
        let g = |s: &str| self.get(row, &format!("{p}{s}"));
        BodyState { x: g("x"), z: g("y"), angle: g("angle"), vx: g("vx"), vz: g("vy"), omega: g("omega") }
    }

    /// Row `row` as a recorded start (the file's leg0 is the +x leg, ours [−x, +x]).
    pub fn start(&self, row: usize) -> RecordedStart {
        let lander = BodyState {
            x: self.get(row, "pos_x"),
            z: self.get(row, "pos_y"),
            angle: self.get(row, "angle"),
            vx: self.get(row, "vx"),
            vz: self.get(row, "vy"),
            omega: self.get(row, "omega"),
        };
        RecordedStart {
            bodies: VehicleBodies {
                body: lander,
                legs: [self.body(row, "leg1_"), self.body(row, "leg0_")],
                nozzle: self.body(row, "nozzle_"),
            },
            fuel_kg: self.get(row, "fuel"),
            body_mass_kg: self.get(row, "mass"),
        }
    }

    /// The first row with a leg contact, if any.
    pub fn first_contact(&self) -> Option<usize> {
        (0..self.len()).find(|&k| self.get(k, "contact_leg0") > 0.5 || self.get(k, "contact_leg1") > 0.5)
    }

    /// How the recorded episode ended (the env's end names, or `time_limit`).
    pub fn end(&self) -> &'static str {
        let k = self.len() - 1;
        if self.get(k, "done") < 0.5 {
            return "time_limit";
        }
        let s = |i: usize| self.get(k, &format!("s{i}"));
        if self.get(k, "game_over") > 0.5 {
            "body_contact"
        } else if s(0).abs() >= 1.0 {
            "out_x"
        } else if s(1) < 0.0 {
            "below"
        } else if s(1) > 1.3 {
            "above"
        } else if s(4).abs() > 35f64.to_radians() {
            "tilt"
        } else if self.get(k, "awake") < 0.5 {
            "asleep"
        } else {
            "time_limit"
        }
    }
}

/// The outcome of a validation (the JSON `gnc validate rocket --json` prints).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// The reference file.
    pub file: String,
    /// Rows compared (row 0 up to the file's first leg contact, exclusive).
    pub rows_compared: usize,
    /// Largest distance between the body origins, m.
    pub max_pos_err_m: f64,
    /// Largest body angle difference, rad.
    pub max_angle_err_rad: f64,
    /// Largest difference of the body's centre-of-mass velocity, m/s.
    pub max_vel_err_m_s: f64,
    /// Largest body angular velocity difference, rad/s.
    pub max_omega_err_rad_s: f64,
    /// Largest fuel difference, kg.
    pub max_fuel_err_kg: f64,
    /// Largest difference of the observation's s0–s5.
    pub max_obs_err: f64,
    /// The file's first step with a leg contact.
    pub ref_first_contact_step: Option<usize>,
    /// Ours.
    pub first_contact_step: Option<usize>,
    /// How the file's episode ended.
    pub ref_end: String,
    /// How ours ended.
    pub end: String,
    /// Steps the file ran.
    pub ref_steps: usize,
    /// Steps we ran.
    pub steps: usize,
}

impl Report {
    /// Whether the compared rows are within the tolerances of the fidelity issue (body origin
    /// 0.1 m, angle 0.02 rad, velocity 0.1 m/s, fuel 1e-3 kg).
    pub fn within_tolerance(&self) -> bool {
        self.max_pos_err_m <= 0.1
            && self.max_angle_err_rad <= 0.02
            && self.max_vel_err_m_s <= 0.1
            && self.max_fuel_err_kg <= 1e-3
    }
}

/// Re-simulate `reference` under `preset` with the default world and compare (module docs).
///
/// # Errors
/// The environment refuses the recorded start (non-finite or non-positive values).
pub fn validate(reference: &Reference, preset: Preset) -> Result<Report, ValidateError> {
    validate_with(reference, &EnvConfig { preset, ..EnvConfig::default() })
}

/// Re-simulate `reference` in an environment of `cfg` (its observation is set to the thesis's,
/// its disturbances are ignored) and compare.
///
/// # Errors
/// An invalid configuration, or the environment refuses the recorded start.
pub fn validate_with(reference: &Reference, cfg: &EnvConfig) -> Result<Report, ValidateError> {
    let wrap = |source| ValidateError::Env { file: reference.file.clone(), source };
    let cfg =
        EnvConfig { observation: ObservationMode::Thesis, disturbances: Default::default(), ..cfg.clone() };
    let mut env = RocketEnv::new(cfg).map_err(wrap)?;
    let opts = ResetOptions { recorded: Some(reference.start(0)), ..ResetOptions::default() };
    let (obs, _) = env.reset(Some(0), Some(&opts)).map_err(wrap)?;
    let ref_contact = reference.first_contact();
    let compare_until = ref_contact.unwrap_or(reference.len()).min(reference.len());
    let mut r = Report {
        file: reference.file.clone(),
        rows_compared: 0,
        max_pos_err_m: 0.0,
        max_angle_err_rad: 0.0,
        max_vel_err_m_s: 0.0,
        max_omega_err_rad_s: 0.0,
        max_fuel_err_kg: 0.0,
        max_obs_err: 0.0,
        ref_first_contact_step: ref_contact,
        first_contact_step: None,
        ref_end: reference.end().into(),
        end: "time_limit".into(),
        ref_steps: reference.len() - 1,
        steps: 0,
    };
    let compare = |r: &mut Report, env: &RocketEnv, obs: &[f64], k: usize| {
        let b = env.world().bodies_state().body;
        let g = |n: &str| reference.get(k, n);
        r.rows_compared += 1;
        r.max_pos_err_m = r.max_pos_err_m.max((b.x - g("pos_x")).hypot(b.z - g("pos_y")));
        r.max_angle_err_rad = r.max_angle_err_rad.max((b.angle - g("angle")).abs());
        r.max_vel_err_m_s = r.max_vel_err_m_s.max((b.vx - g("vx")).hypot(b.vz - g("vy")));
        r.max_omega_err_rad_s = r.max_omega_err_rad_s.max((b.omega - g("omega")).abs());
        r.max_fuel_err_kg = r.max_fuel_err_kg.max((env.world().fuel_kg() - g("fuel")).abs());
        for i in 0..6 {
            r.max_obs_err = r.max_obs_err.max((obs[i] - g(&format!("s{i}"))).abs());
        }
    };
    if compare_until > 0 {
        compare(&mut r, &env, obs.as_slice(), 0);
    }
    let last = reference.len() - 1;
    for k in 1..=MAX_STEPS as usize {
        let row = k.min(last);
        let a = [reference.get(row, "a_main"), reference.get(row, "a_side"), reference.get(row, "a_nozzle")];
        let f =
            if k <= last { [reference.get(row, "ext_fx"), reference.get(row, "ext_fy")] } else { [0.0, 0.0] };
        let s = env.step_with_force(&a, f).map_err(wrap)?;
        r.steps = k;
        let c = s.info.contacts;
        if r.first_contact_step.is_none() && (c.left_leg || c.right_leg) {
            r.first_contact_step = Some(k);
        }
        if k < compare_until {
            compare(&mut r, &env, s.obs.as_slice(), k);
        }
        if let Some(e) = s.info.end {
            r.end = e.name().into();
            break;
        }
    }
    Ok(r)
}
