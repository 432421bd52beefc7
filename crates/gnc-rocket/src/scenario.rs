//! Built-in demo scenarios `rocket-freefall` and `rocket-hover` (CLI contract: serde defaults,
//! `validate`, `run` returning a summary and the files to write).
//!
//! * `rocket-freefall`: engines off from an initial state; the trajectory is compared with the
//!   parabola z₀ + v₀t − ½gt² until the first contact; the episode ends on the deck.
//! * `rocket-hover`: a real feedback law around the design model's equilibrium input. Every step
//!   the design model is re-read from the rapier bodies (mass falls as fuel burns) and
//!   F_E = m (g + k_p (z_ref − z) − k_d ż) / cos θ (a PD altitude hold, critically damped at
//!   `altitude_bandwidth_rad_s`), gimbal φ = J (−k_θ θ − k_ω θ̇) / (F_E l₁) (a PD attitude hold
//!   through the design model's gimbal authority, critically damped at
//!   `attitude_bandwidth_rad_s`), no side thrust.
//!
//! Each writes `trajectory.csv`, `replay.json` and `replay.html` (see [`crate::replay`]).

use crate::env::{Env, EnvConfig, InitialState, ResetOptions, RocketEnv, TimeLimit};
use crate::model::DesignModel;
use crate::params::{Preset, VehicleParams};
use crate::replay::{Episode, to_html};
use crate::world::actuators::main_command_for;
use gnc::config::{InvalidField, check};
use gnc::sim::output::{OutputSet, RunSummary, TimeSeries};
use serde::Deserialize;

type BoxError = Box<dyn std::error::Error + Send + Sync>;

const COLUMNS: [&str; 14] = [
    "t_s",
    "x_m",
    "z_m",
    "vx_m_s",
    "vz_m_s",
    "theta_rad",
    "omega_rad_s",
    "main_n",
    "side_n",
    "gimbal_rad",
    "fuel_kg",
    "mass_kg",
    "left_contact",
    "right_contact",
];

fn log_row(log: &mut TimeSeries, info: &crate::env::Info, gimbal: f64) {
    let s = info.state;
    log.push(&[
        info.time_s,
        s[0],
        s[1],
        s[2],
        s[3],
        s[4],
        s[5],
        info.thrust.main_n,
        info.thrust.side_n,
        gimbal,
        info.fuel_kg,
        info.mass_kg,
        f64::from(u8::from(info.contacts.left_leg)),
        f64::from(u8::from(info.contacts.right_leg)),
    ]);
}

fn check_initial(i: &InitialState) -> Result<(), InvalidField> {
    let f = i.to_fractions();
    check(f.iter().all(|v| v.is_finite()), "initial", format!("{f:?}"), "finite values")?;
    check(
        (0.0..=1.0).contains(&i.x_frac) && i.z_frac > 0.0 && i.z_frac <= 1.3,
        "initial",
        format!("{f:?}"),
        "x_frac in [0, 1], z_frac in (0, 1.3]",
    )
}

/// Free fall with the engines off.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FreefallScenario {
    /// Initial [x/W, z/H, ẋ, ż, θ, θ̇] (default [0.5, 0.9, 0, −2, 0, 0]).
    pub initial: InitialState,
    /// Step cap (default 1000).
    pub max_steps: u64,
    /// Environment configuration (defaults: the thesis world).
    pub env: EnvConfig,
}

impl Default for FreefallScenario {
    fn default() -> Self {
        Self {
            initial: InitialState::from_fractions([0.5, 0.9, 0.0, -2.0, 0.0, 0.0]),
            max_steps: 1000,
            env: EnvConfig::default(),
        }
    }
}

impl FreefallScenario {
    /// Check the fields.
    ///
    /// # Errors
    /// The first invalid field (key relative to the scenario table).
    pub fn validate(&self) -> Result<(), InvalidField> {
        check_initial(&self.initial)?;
        check(
            (1..=100_000).contains(&self.max_steps),
            "max_steps",
            self.max_steps,
            "an integer in [1, 100000]",
        )?;
        self.env.validate().map_err(|e| e.within("env"))
    }

    /// Run it; nothing is written to disk.
    ///
    /// # Errors
    /// Invalid fields, or an environment error.
    pub fn run(&self, name: &str, seed: u64) -> Result<(RunSummary, OutputSet), BoxError> {
        self.validate()?;
        let mut env = TimeLimit::new(RocketEnv::new(self.env.clone())?, self.max_steps);
        let opts = ResetOptions { initial: Some(self.initial), ..ResetOptions::default() };
        let (_, info0) = env.reset(Some(seed), Some(&opts))?;
        let mut log = TimeSeries::new(COLUMNS);
        log.reserve(self.max_steps as usize + 1);
        log_row(&mut log, &info0, 0.0);
        let mut ep = Episode::new(env.inner.world());
        let g = self.env.world.gravity_m_s2;
        let (z0, v0) = (info0.state[1], info0.state[3]);
        let mut max_dev: f64 = 0.0;
        let mut free_steps = 0u64;
        let mut contact = false;
        let mut last;
        loop {
            let s = env.step(&[0.0, 0.0, 0.0])?;
            ep.record(env.inner.world());
            log_row(&mut log, &s.info, 0.0);
            let c = s.info.contacts;
            contact |= c.left_leg || c.right_leg || c.body || c.sea;
            if !contact {
                // The centre of mass falls freely whatever the joints do; one semi-implicit Euler
                // step per 1/60 s (as Box2D and the original): z₀ + n dt v₀ − g dt² n(n+1)/2.
                let (n, dt) = (s.info.steps as f64, self.env.world.dt_s);
                let z = z0 + n * dt * v0 - g * dt * dt * n * (n + 1.0) / 2.0;
                max_dev = max_dev.max((s.info.state[1] - z).abs());
                free_steps += 1;
            }
            last = s.info;
            if s.terminated || s.truncated {
                break;
            }
        }
        ep.label = format!(
            "{name}: free fall, thesis verdict {:?}, strict {:?}",
            last.thesis_verdict, last.strict_verdict
        );
        let mut summary = RunSummary {
            scenario: name.into(),
            kind: "rocket-freefall".into(),
            seed,
            ..RunSummary::default()
        };
        summary.metrics.insert("max_parabola_deviation_before_contact_m".into(), max_dev);
        summary.metrics.insert("duration_s".into(), last.time_s);
        if let Some(td) = last.touchdown {
            summary.metrics.insert("touchdown_vz_m_s".into(), td.vz_m_s);
            summary.metrics.insert("touchdown_vx_m_s".into(), td.vx_m_s);
        }
        summary.metrics.insert("final_cost".into(), last.final_cost);
        summary.counts.insert("free_flight_steps".into(), free_steps);
        summary.counts.insert("steps".into(), last.steps);
        Ok(finish(summary, &log, &ep))
    }
}

fn finish(mut summary: RunSummary, log: &TimeSeries, ep: &Episode) -> (RunSummary, OutputSet) {
    let mut out = OutputSet::new();
    out.add("trajectory.csv", log.to_csv());
    out.add("replay.json", ep.to_json());
    out.add("replay.html", to_html(ep));
    summary.files = out.names();
    (summary, out)
}

/// Hover by feedback on the design model (see the module docs).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HoverScenario {
    /// Initial [x/W, z/H, ẋ, ż, θ, θ̇] (default [0.5, 0.5, 0, −1, 2°, 0]).
    pub initial: InitialState,
    /// Altitude set point of the centre of mass above the deck, m (default 8).
    pub altitude_m: f64,
    /// Duration, s (default 8; full tanks last about 9 s at hover).
    pub duration_s: f64,
    /// Closed-loop bandwidth of the altitude hold, rad/s (default 1.5).
    pub altitude_bandwidth_rad_s: f64,
    /// Closed-loop bandwidth of the attitude hold, rad/s (default 4).
    pub attitude_bandwidth_rad_s: f64,
    /// Environment configuration (default: the thesis world with the engine cut at contact
    /// disabled; a given `env` table starts from [`EnvConfig::default`], where it is enabled).
    pub env: EnvConfig,
}

impl Default for HoverScenario {
    fn default() -> Self {
        Self {
            initial: InitialState::from_fractions([0.5, 0.5, 0.0, -1.0, 2f64.to_radians(), 0.0]),
            altitude_m: 8.0,
            duration_s: 8.0,
            altitude_bandwidth_rad_s: 1.5,
            attitude_bandwidth_rad_s: 4.0,
            env: EnvConfig { engine_cut_on_contact: false, ..EnvConfig::default() },
        }
    }
}

impl HoverScenario {
    /// Check the fields.
    ///
    /// # Errors
    /// The first invalid field (key relative to the scenario table).
    pub fn validate(&self) -> Result<(), InvalidField> {
        check_initial(&self.initial)?;
        let pos = |v: f64| v.is_finite() && v > 0.0;
        check(pos(self.altitude_m), "altitude_m", self.altitude_m, "a number > 0")?;
        check(
            pos(self.duration_s) && self.duration_s <= 600.0,
            "duration_s",
            self.duration_s,
            "a number in (0, 600]",
        )?;
        check(
            pos(self.altitude_bandwidth_rad_s),
            "altitude_bandwidth_rad_s",
            self.altitude_bandwidth_rad_s,
            "a number > 0",
        )?;
        check(
            pos(self.attitude_bandwidth_rad_s),
            "attitude_bandwidth_rad_s",
            self.attitude_bandwidth_rad_s,
            "a number > 0",
        )?;
        self.env.validate().map_err(|e| e.within("env"))
    }

    /// The feedback law: action [main, side, nozzle rad] for a state relative to the target and
    /// the design model of the moment, through the preset's actuator laws.
    pub fn control(&self, rel: &[f64; 6], d: &DesignModel, vp: &VehicleParams, preset: Preset) -> [f64; 3] {
        let (main_full_n, gimbal_limit_rad) = (vp.main_thrust_n, vp.gimbal_limit_rad);
        let (wz, wt) = (self.altitude_bandwidth_rad_s, self.attitude_bandwidth_rad_s);
        let az = wz * wz * (self.altitude_m - rel[1]) - 2.0 * wz * rel[3];
        let fe = (d.mass_kg * (d.gravity_m_s2 + az) / rel[4].cos().max(0.5)).clamp(0.0, main_full_n);
        let alpha = -wt * wt * rel[4] - 2.0 * wt * rel[5];
        let phi = if fe > 1.0 { d.inertia_kgm2 * alpha / (fe * d.l1_m) } else { 0.0 };
        // φ deflects the thrust towards body +x: the nozzle turns by −φ.
        [main_command_for(preset, vp, fe), 0.0, (-phi).clamp(-gimbal_limit_rad, gimbal_limit_rad)]
    }

    /// Run it; nothing is written to disk.
    ///
    /// # Errors
    /// Invalid fields, or an environment error.
    pub fn run(&self, name: &str, seed: u64) -> Result<(RunSummary, OutputSet), BoxError> {
        self.validate()?;
        let steps = (self.duration_s / self.env.world.dt_s).round() as u64;
        let mut env = TimeLimit::new(RocketEnv::new(self.env.clone())?, steps);
        let opts = ResetOptions { initial: Some(self.initial), ..ResetOptions::default() };
        let (_, info0) = env.reset(Some(seed), Some(&opts))?;
        let mut log = TimeSeries::new(COLUMNS);
        log.reserve(steps as usize + 1);
        log_row(&mut log, &info0, 0.0);
        let mut ep = Episode::new(env.inner.world());
        let mut rel = info0.state;
        let mut last;
        let (mut sq, mut n_sq, mut thrust_ratio_sum) = (0.0, 0u64, 0.0);
        loop {
            let d = DesignModel::from_world(env.inner.world());
            let a = self.control(&rel, &d, &self.env.vehicle, self.env.preset);
            let s = env.step(&a)?;
            ep.record(env.inner.world());
            log_row(&mut log, &s.info, a[2]);
            rel = s.info.state;
            // Settled part: the second half of the run.
            if s.info.time_s >= 0.5 * self.duration_s {
                sq += (rel[1] - self.altitude_m).powi(2);
                n_sq += 1;
                thrust_ratio_sum += s.info.thrust.main_n / (d.mass_kg * d.gravity_m_s2);
            }
            last = s.info;
            if s.terminated || s.truncated {
                break;
            }
        }
        ep.label = format!("{name}: PD hover at {} m above the deck", self.altitude_m);
        let mut summary =
            RunSummary { scenario: name.into(), kind: "rocket-hover".into(), seed, ..RunSummary::default() };
        let n = n_sq.max(1) as f64;
        summary.metrics.insert("rms_altitude_error_settled_m".into(), (sq / n).sqrt());
        summary.metrics.insert("final_altitude_error_m".into(), rel[1] - self.altitude_m);
        summary.metrics.insert("final_tilt_rad".into(), rel[4]);
        summary.metrics.insert("mean_thrust_over_weight_settled".into(), thrust_ratio_sum / n);
        summary.metrics.insert("fuel_used_kg".into(), last.fuel_used_kg);
        summary.metrics.insert("duration_s".into(), last.time_s);
        summary.counts.insert("steps".into(), last.steps);
        summary.counts.insert("terminated_early".into(), u64::from(last.end.is_some()));
        Ok(finish(summary, &log, &ep))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_tables_give_the_defaults() {
        let f: FreefallScenario = serde_json::from_str("{}").unwrap();
        assert_eq!(f, FreefallScenario::default());
        let h: HoverScenario = serde_json::from_str("{}").unwrap();
        assert_eq!(h, HoverScenario::default());
        assert!(serde_json::from_str::<HoverScenario>("{\"altitude\": 3}").is_err());
        let bad = HoverScenario { duration_s: -1.0, ..HoverScenario::default() };
        assert_eq!(bad.validate().unwrap_err().key, "duration_s");
        let mut bad = FreefallScenario::default();
        bad.env.thrust_noise = 5.0;
        assert_eq!(bad.validate().unwrap_err().key, "env.thrust_noise");
    }

    #[test]
    fn scenario_tables_parse_from_toml() {
        #[derive(Deserialize)]
        struct File {
            #[serde(rename = "rocket-hover")]
            hover: HoverScenario,
        }
        let f: File = toml::from_str(
            "[rocket-hover]\naltitude_m = 6.0\ninitial = { z_frac = 0.4 }\n[rocket-hover.env]\nthrust_noise = 0.1\n",
        )
        .unwrap();
        assert_eq!(f.hover.altitude_m, 6.0);
        assert_eq!(f.hover.initial.z_frac, 0.4);
        assert_eq!(f.hover.initial.vz_m_s, -15.0, "missing initial fields take case 1's values");
        assert_eq!(f.hover.env.thrust_noise, 0.1);
        assert!(f.hover.env.engine_cut_on_contact, "a given env table starts from EnvConfig::default()");
        assert!(toml::from_str::<File>("[rocket-hover]\naltitude = 6.0\n").is_err());
    }

    #[test]
    fn freefall_follows_the_parabola_and_lands_hard() {
        let (s, out) = FreefallScenario::default().run("rocket-freefall", 1).unwrap();
        assert!(s.metrics["max_parabola_deviation_before_contact_m"] < 1e-3, "{:?}", s.metrics);
        assert!(s.counts["free_flight_steps"] > 60);
        assert!(s.metrics["touchdown_vz_m_s"] < -10.0);
        assert_eq!(out.names(), vec!["trajectory.csv", "replay.json", "replay.html"]);
        assert_eq!(s.files, out.names());
    }

    #[test]
    fn hover_holds_altitude_with_thrust_equal_to_weight() {
        let (s, _) = HoverScenario::default().run("rocket-hover", 1).unwrap();
        let m = &s.metrics;
        assert_eq!(s.counts["terminated_early"], 0, "{m:?}");
        assert!(m["rms_altitude_error_settled_m"] < 0.05, "{m:?}");
        assert!(m["final_tilt_rad"].abs() < 0.01, "{m:?}");
        // Settled hover: thrust = weight / cos θ ≈ weight.
        assert!((m["mean_thrust_over_weight_settled"] - 1.0).abs() < 0.01, "{m:?}");
        // The original's burn: 0.015 kg per step per engine level, hover at level ≈ 300/864.8,
        // 480 steps: about 2.5 kg.
        assert!(m["fuel_used_kg"] > 2.2 && m["fuel_used_kg"] < 3.0, "{m:?}");
    }
}
