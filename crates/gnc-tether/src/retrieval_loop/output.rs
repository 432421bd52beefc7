//! The scenario's outputs ([`TetherRetrieval::run`]): time series, solve times, the four
//! panels of the seed's Fig. 6 and the summary metrics.

use super::{ControlInput, TetherRetrieval};
use crate::harness::signal;
use gnc::control::nmpc;
use gnc::plot::{LinePlot, Series};
use gnc::sim::output::{OutputSet, RunSummary, TimeSeries};
use nalgebra::Vector3;

/// Median and nearest-rank quantile q of `v` (NaN when empty).
pub(crate) fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[((s.len() - 1) as f64 * q).round() as usize]
}

impl TetherRetrieval {
    /// Run the scenario (writes nothing to disk; the CLI commits the returned files):
    /// `retrieval.csv` (truth, estimate and tension per sample), `updates.csv` (per update:
    /// SQP iterations, success, soft phase, control jump), `solve_times.csv` (per update, the
    /// measured wall, solve and preparation times in ms), and the four panels of the seed's
    /// Fig. 6 as SVG — `theta.svg`, `lambda.svg`, `tension.svg` against ωt, `cpu_time.svg`
    /// against the sample number. The measured times (those two files and the summary's
    /// `measured` figures) are the only outputs that differ between runs with a fixed compute
    /// delay.
    ///
    /// # Errors
    /// As [`simulate`](Self::simulate).
    pub fn run(
        &self,
        name: &str,
        seed: u64,
    ) -> Result<(RunSummary, OutputSet), Box<dyn std::error::Error + Send + Sync>> {
        let run = self.simulate(seed)?;
        let p = &self.params;
        let (n, lr) = (p.mean_motion_rad_s(), p.l_ref_m);
        let mut series = TimeSeries::new([
            "t_s",
            "tau_rad",
            "theta_true_rad",
            "theta_est_rad",
            "theta_rate_true",
            "lambda_true",
            "lambda_est",
            "lambda_rate_true",
            "phi_true_rad",
            "u_nd",
            "u_cmd",
            "tension_true_n",
            "tension_true_nd",
            "beads",
        ]);
        let log = &run.sim.log;
        let names = log.names();
        let col = |s: &str| names.iter().position(|c| c == s).ok_or_else(|| format!("log has no column {s}"));
        let (i_est, i_ucmd) = (col("est_theta_rad")?, col("u_cmd_0")?);
        let scale = p.tension_scale_n();
        // The command's nondimensional unit: tension, Λ′ or Λ″.
        let unit = match self.control {
            ControlInput::Tension => scale,
            ControlInput::ReelRate => lr * n,
            ControlInput::ReelAccel => lr * n * n,
        };
        for i in 0..log.len() {
            let r = log.row(i);
            let s = &r[1..];
            let tv = Vector3::from_column_slice(&s[signal::TENSION_X..signal::TENSION_X + 3]);
            series.push(&[
                r[0],
                n * r[0],
                s[signal::THETA],
                r[i_est],
                s[signal::THETA + 1] / n,
                s[signal::THETA + 4] / lr,
                r[i_est + 4] / lr,
                s[signal::THETA + 5] / (lr * n),
                s[signal::THETA + 2],
                r[i_ucmd] / unit,
                r[i_ucmd],
                tv.norm(),
                tv.norm() / scale,
                s[signal::BEADS],
            ]);
        }
        let mut times = TimeSeries::new(["sample", "tau_rad", "update_ms", "solve_ms", "prepare_ms"]);
        let mut updates = TimeSeries::new(["sample", "tau_rad", "iterations", "ok", "soft", "jump_u"]);
        for (k, u) in run.updates.iter().enumerate() {
            let wall = run.sim.compute_times_s.get(k).map_or(f64::NAN, |s| s * 1e3);
            times.push(&[k as f64, u.tau, wall, u.solve_ms, u.prepare_ms]);
            updates.push(&[
                k as f64,
                u.tau,
                u.iterations as f64,
                f64::from(u8::from(u.ok)),
                f64::from(u8::from(u.soft)),
                u.jump,
            ]);
        }
        let ms: Vec<f64> = run.sim.compute_times_s.iter().map(|s| s * 1e3).collect();
        let solve: Vec<f64> = run.updates.iter().map(|u| u.solve_ms).collect();
        let mut summary =
            RunSummary { scenario: name.into(), kind: Self::KIND.into(), seed, ..Default::default() };
        let m = &mut summary.metrics;
        m.insert("final_lambda".into(), run.final_lambda);
        m.insert("final_theta".into(), run.final_theta);
        m.insert("max_abs_theta".into(), run.max_abs_theta);
        m.insert("final_lambda_error_frac".into(), (run.final_lambda - 0.1).abs() / 0.1);
        m.insert("max_control_jump".into(), run.updates.iter().map(|u| u.jump.abs()).fold(0.0, f64::max));
        m.insert("soft_since_rad".into(), run.stats.soft_since.unwrap_or(f64::NAN));
        m.insert("tau_end_rad".into(), self.tau_end_rad);
        let t = &mut summary.measured;
        t.insert("update_ms_median".into(), quantile(&ms, 0.5));
        t.insert("update_ms_p99".into(), quantile(&ms, 0.99));
        t.insert("update_ms_max".into(), quantile(&ms, 1.0));
        t.insert("solve_ms_median".into(), quantile(&solve, 0.5));
        t.insert("wall_s".into(), run.wall_s);
        let c = &mut summary.counts;
        c.extend(run.sim.counts.iter().map(|(k, v)| (k.clone(), *v)));
        c.insert("updates".into(), run.stats.updates as u64);
        c.insert("failed_solves".into(), run.stats.failed_solves as u64);
        c.insert("fallbacks".into(), run.stats.fallbacks as u64);
        c.insert("overruns".into(), run.stats.overruns as u64);
        c.insert("update_errors".into(), run.update_errors);
        c.insert("sqp_iterations".into(), run.stats.sqp_iterations as u64);
        c.insert("soft_switch".into(), u64::from(run.stats.soft_since.is_some()));
        c.insert(
            "soft_by_failures".into(),
            u64::from(run.stats.soft_reason == Some(nmpc::SoftReason::ConsecutiveFailures)),
        );
        let mut out = OutputSet::new();
        out.add("retrieval.csv", series.to_csv());
        out.add("updates.csv", updates.to_csv());
        out.add("solve_times.csv", times.to_csv());
        let tau = series.column("tau_rad").unwrap_or_default();
        let get = |s: &str| series.column(s).unwrap_or_default();
        let panel = |title: &str, unit: &str, truth: &str, est: &str| {
            LinePlot::new(title, "ωt (rad)", unit)
                .series(Series::new("truth", tau.clone(), get(truth)))
                .series(Series::new("estimate", tau.clone(), get(est)).dashed())
                .to_svg(720, 360)
        };
        out.add("theta.svg", panel("In-plane libration θ", "rad", "theta_true_rad", "theta_est_rad")?);
        out.add("lambda.svg", panel("Tether length Λ = l/L_ref", "Λ", "lambda_true", "lambda_est")?);
        out.add(
            "tension.svg",
            {
                let plot = LinePlot::new("Control tension u", "ωt (rad)", "u (nondimensional)")
                    .series(Series::new("truth", tau.clone(), get("tension_true_nd")));
                if self.control == ControlInput::Tension {
                    plot.series(Series::new("commanded", tau.clone(), get("u_nd")).dashed())
                } else {
                    plot
                }
            }
            .to_svg(720, 360)?,
        );
        out.add(
            "cpu_time.svg",
            LinePlot::new("CPU time per sample", "sample number", "ms")
                .series(Series::new("update", times.column("sample").unwrap_or_default(), ms))
                .to_svg(720, 360)?,
        );
        summary.files = out.names();
        summary.measured_files = vec!["solve_times.csv".into(), "cpu_time.svg".into()];
        Ok((summary, out))
    }
}
