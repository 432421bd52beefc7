//! Performance figures of the tether estimators for `gnc bench --json`.
//!
//! Each figure is one predict + update of a filter on the planar 4-state [`ClassicTether`]
//! with process noise on θ'' and Λ'' (n_v = 2) and the 3 measurements of
//! [`PlanarTensionReel`] (tension vector and reel rate), along a precomputed noisy truth
//! trajectory (the filter is reset when the trajectory wraps, one reset per 1000 steps).
//!
//! - `estimate.ckf_step_tether`: [`Ckf::step_seed`], the seed's single pass over
//!   x_a = [x; v; w], n_a = 4 + 2 + 3 = 9, 18 cubature points (target median ≤ 5 µs).
//! - `estimate.srckf_step_tether`: [`SrCkf`] predict + update (target ≤ 10 µs).
//! - `estimate.ukf_step_tether`, `estimate.ekf_step_tether`: [`Ukf`], [`Ekf`] predict + update.
//!
//! And the predictive controller's update (`gnc::control::nmpc`) in the loop of the seed's
//! Fig. 6 case, on the rigid model (the multibody truth, sensors and CKF are the harness's):
//! retrieval with N = 32, a 1 s sample time at 400 km (≈ 1.13e-3 rad of orbit), τ from 0 to
//! 10, soft terminal conditions after τ = 4 with the final time kept (no re-solve in the last
//! 0.02 rad, as the scenario), prediction and continuity on; the truth starts off the reference by [`WARM_PERTURBATION`] and follows the rigid model
//! under the applied control. One timed run is one update (plus one RK4 step of the truth, a
//! few µs); the loop restarts from τ = 0 when it reaches τ = 10.
//!
//! - `nmpc.retrieval_update`: full convergence per update (target ≤ 0.8 ms).
//! - `nmpc.retrieval_update_rti`: one real-time SQP iteration per update, its feedback phase
//!   and the preparation of the next update together — all the CPU time of a sample, as
//!   acados' 151 µs = 82 preparation + 69 feedback (target ≤ 0.15 ms). The feedback phase
//!   alone (the compute delay) is printed by `examples/nmpc_fig6.rs --rti`; instructions per
//!   update under callgrind come from `examples/nmpc_profile.rs` ([`Fig6Loop`]).
//!
//! And the whole loop: `sim.retrieval_fig6`, the wall time of one run of the built-in
//! `tether-retrieval` scenario (the seed's Fig. 6 case, ≈ 8 840 samples: multibody truth, three
//! sensors, CKF, NMPC with one real-time iteration per update, tension control), one run
//! (it lasts seconds; target ≤ 20 s on a 2-core machine).

use crate::bench_ocp::WARM_PERTURBATION;
use crate::estimation::{PlanarTensionReel, planar_process};
use crate::params::TetherParams;
use crate::retrieval::{LengthAccelerationCost, TransferProblem};
use crate::rigid::ClassicTether;
use gnc::bench::{Figure, Unit, time_per_call, time_runs};
use gnc::control::nmpc::{HorizonPolicy, IterationMode, Nmpc, NmpcSettings};
use gnc::dynamics::Dynamics;
use gnc::dynamics::MeasurementModel;
use gnc::estimate::{Ckf, Ekf, Filter, SrCkf, Ukf, UkfSettings};
use gnc::ocp::{LglSettings, NoPath, SqpSettings};
use gnc::rng::{normal, stream};
use nalgebra::{Matrix3, Matrix4, Vector1, Vector3, Vector4};

/// Time budget per figure (s).
const BUDGET_S: f64 = 1.0;
/// Filter step (rad of orbit; ≈ 7 s in LEO).
const DT: f64 = 0.00625;
const STEPS: usize = 1000;

/// The benchmark's truth: states, inputs and noisy measurements along a libration under the
/// radial-equilibrium tension u = 3 with a small tension ripple.
pub(crate) struct Track {
    pub y: Vec<Vector3<f64>>,
    pub u: Vec<Vector1<f64>>,
    pub x0: Vector4<f64>,
    pub p0: Matrix4<f64>,
    pub r: Matrix3<f64>,
}

pub(crate) fn track(seed: u64) -> Track {
    let mut rng = stream(seed, "bench.tether.measurements");
    let sig = Vector3::new(0.02, 0.02, 2e-3);
    let mut x = Vector4::new(0.15, 0.0, 1.0, 0.0);
    let (mut y, mut u) = (Vec::with_capacity(STEPS), Vec::with_capacity(STEPS));
    for k in 0..STEPS {
        let uk = Vector1::new(3.0 + 0.05 * (0.01 * k as f64).sin());
        x = gnc::linear::rk4_model_step(&ClassicTether, k as f64 * DT, &x, &uk, DT);
        let yk = PlanarTensionReel.h((k + 1) as f64 * DT, &x, &uk)
            + Vector3::new(sig[0] * normal(&mut rng), sig[1] * normal(&mut rng), sig[2] * normal(&mut rng));
        y.push(yk);
        u.push(uk);
    }
    Track {
        y,
        u,
        x0: Vector4::new(0.1, 0.02, 1.02, 0.0),
        p0: Matrix4::from_diagonal(&Vector4::new(4e-3, 1e-3, 1e-3, 1e-4)),
        r: Matrix3::from_diagonal(&sig.component_mul(&sig)),
    }
}

fn step<F: Filter<4, 1>>(f: &mut F, tr: &Track, k: &mut usize) {
    if *k == STEPS {
        *k = 0;
        f.reset(0.0, tr.x0, tr.p0).expect("valid initial estimate");
    }
    let t = (*k + 1) as f64 * DT;
    // A failed step is impossible on this well-conditioned track; ignore the status in timing.
    let _ = f.predict(t, &tr.u[*k]);
    let _ = f.update(&PlanarTensionReel, &tr.u[*k], &tr.y[*k], &tr.r);
    *k += 1;
}

/// The estimator figures (≈ 1 s each) and the NMPC update figures (≈ 1.5 s each).
///
/// # Panics
/// Never on the built-in, validated setup (the constructors' `expect`s cannot fail).
pub fn figures() -> Vec<Figure> {
    figures_where(&|_| true)
}

/// The figures whose name `keep` accepts (the others are not timed).
///
/// # Panics
/// As [`figures`].
pub fn figures_where(keep: &dyn Fn(&str) -> bool) -> Vec<Figure> {
    let tr = track(1);
    let process = planar_process(1e-6, 1e-6).expect("valid noise");
    let mut out = Vec::new();

    if keep("estimate.ckf_step_tether") {
        let mut ckf = Ckf::new(process.clone(), 0.0, tr.x0, tr.p0).expect("valid");
        let mut k = 0usize;
        out.push(time_per_call("estimate.ckf_step_tether", Unit::Us, BUDGET_S, || {
            if k == STEPS {
                k = 0;
                ckf.reset(0.0, tr.x0, tr.p0).expect("valid initial estimate");
            }
            let t = (k + 1) as f64 * DT;
            let _ = ckf.step_seed(t, &tr.u[k], &PlanarTensionReel, &tr.y[k], &tr.r);
            k += 1;
        }));
    }
    if keep("estimate.srckf_step_tether") {
        let mut sr = SrCkf::new(process.clone(), 0.0, tr.x0, tr.p0).expect("valid");
        let mut k = 0usize;
        out.push(time_per_call("estimate.srckf_step_tether", Unit::Us, BUDGET_S, || {
            step(&mut sr, &tr, &mut k)
        }));
    }
    if keep("estimate.ukf_step_tether") {
        let mut ukf = Ukf::new(process.clone(), UkfSettings::default(), 0.0, tr.x0, tr.p0).expect("valid");
        let mut k = 0usize;
        out.push(time_per_call("estimate.ukf_step_tether", Unit::Us, BUDGET_S, || {
            step(&mut ukf, &tr, &mut k)
        }));
    }
    if keep("estimate.ekf_step_tether") {
        let mut ekf = Ekf::new(process, 0.0, tr.x0, tr.p0).expect("valid");
        let mut k = 0usize;
        out.push(time_per_call("estimate.ekf_step_tether", Unit::Us, BUDGET_S, || {
            step(&mut ekf, &tr, &mut k)
        }));
    }
    for (name, mode) in [
        ("nmpc.retrieval_update", IterationMode::FullConvergence),
        ("nmpc.retrieval_update_rti", IterationMode::RealTimeIteration),
    ] {
        if keep(name) {
            out.extend(nmpc_update(name, mode));
        }
    }
    if keep("sim.retrieval_fig6") {
        out.extend(fig6_loop());
    }
    out
}

/// `sim.retrieval_fig6`: one run of the built-in scenario's loop (`None` when it fails).
fn fig6_loop() -> Option<Figure> {
    use crate::retrieval_loop::{Iteration, TetherRetrieval};
    // scenarios/tether-retrieval.toml: the defaults with one real-time iteration per update.
    let s = TetherRetrieval { iteration: Iteration::Rti, ..Default::default() };
    let clock = std::time::Instant::now();
    let run = s.simulate(1).ok()?;
    std::hint::black_box(run.final_lambda);
    Some(Figure {
        name: "sim.retrieval_fig6".into(),
        median: clock.elapsed().as_secs_f64(),
        unit: Unit::S,
        p99: None,
    })
}

/// Time budget of an NMPC figure (s).
const BUDGET_NMPC_S: f64 = 1.5;

type RetrievalNmpc = Nmpc<ClassicTether, LengthAccelerationCost, NoPath, 4, 1, 0>;

/// The NMPC driver of the Fig. 6 loop (see the module documentation).
fn fig6_driver(mode: IterationMode) -> Option<RetrievalNmpc> {
    let p = TransferProblem::retrieval();
    let lgl = LglSettings { nodes: 32, ..Default::default() };
    let reference = crate::retrieval::solve(&p, lgl.clone(), SqpSettings::default()).ok()?;
    let settings = NmpcSettings {
        sample_time: TetherParams::default().mean_motion_rad_s(),
        t_crit: 4.0,
        mode,
        horizon: HorizonPolicy::FixedFinalTime,
        min_horizon: 0.02,
        ..Default::default()
    };
    Nmpc::new(p.ocp().ok()?, reference, lgl, SqpSettings::default(), settings).ok()
}

/// One sample of the rigid truth under the driver's control (RK4, the control read at the
/// stage times as the plant would see it).
fn truth_step(nmpc: &RetrievalNmpc, t: f64, x: &Vector4<f64>, dt: f64) -> Vector4<f64> {
    let f = |s: f64, x: &Vector4<f64>| ClassicTether.f(s, x, &nmpc.control(s));
    let k1 = f(t, x);
    let k2 = f(t + 0.5 * dt, &(x + k1 * (0.5 * dt)));
    let k3 = f(t + 0.5 * dt, &(x + k2 * (0.5 * dt)));
    let k4 = f(t + dt, &(x + k3 * dt));
    x + (k1 + (k2 + k3) * 2.0 + k4) * (dt / 6.0)
}

/// The Fig. 6 loop of the `nmpc.retrieval_update[_rti]` figures (see the module
/// documentation), one update per [`step`](Self::step): also run by
/// `examples/nmpc_profile.rs` to count instructions per update under callgrind.
pub struct Fig6Loop {
    mode: IterationMode,
    nmpc: RetrievalNmpc,
    x0: Vector4<f64>,
    tauf: f64,
    dt: f64,
    t: f64,
    x: Vector4<f64>,
}

impl std::fmt::Debug for Fig6Loop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Fig6Loop").field("mode", &self.mode).field("t", &self.t).finish()
    }
}

impl Fig6Loop {
    /// The loop at τ = 0 with the driver in `mode` (`None` when the setup fails).
    pub fn new(mode: IterationMode) -> Option<Self> {
        let p = TransferProblem::retrieval();
        let x0 = p.x0 + Vector4::from(WARM_PERTURBATION);
        let dt = TetherParams::default().mean_motion_rad_s();
        Some(Self { mode, nmpc: fig6_driver(mode)?, x0, tauf: p.tauf, dt, t: 0.0, x: x0 })
    }

    /// One update and one sample of the truth (from τ = 0 again once τ reached τ_f); the SQP
    /// iterations of the update (0 when it failed: a failed update keeps the plan in force,
    /// and the figure times it all the same).
    pub fn step(&mut self) -> usize {
        if self.t >= self.tauf
            && let Some(n) = fig6_driver(self.mode)
        {
            (self.nmpc, self.t, self.x) = (n, 0.0, self.x0);
        }
        let r = self.nmpc.update(self.t, &self.x).map(|r| r.iterations).unwrap_or(0);
        self.x = truth_step(&self.nmpc, self.t, &self.x, self.dt);
        self.t += self.dt;
        r
    }

    /// The current time τ and rigid-truth state.
    pub fn state(&self) -> (f64, Vector4<f64>) {
        (self.t, self.x)
    }

    /// The driver's counters.
    pub fn stats(&self) -> gnc::control::nmpc::NmpcStats {
        *self.nmpc.stats()
    }
}

/// An NMPC update figure (`None` when the setup fails).
fn nmpc_update(name: &str, mode: IterationMode) -> Option<Figure> {
    let mut lp = Fig6Loop::new(mode)?;
    Some(time_runs(name, Unit::Ms, BUDGET_NMPC_S, 5, || lp.step()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One pass of each filter over the track (for tests: the bench setup is a working filter).
    fn final_errors() -> [nalgebra::SVector<f64, 4>; 2] {
        let tr = track(1);
        let process = planar_process(1e-6, 1e-6).expect("valid noise");
        let mut ckf = Ckf::new(process.clone(), 0.0, tr.x0, tr.p0).expect("valid");
        let mut sr = SrCkf::new(process, 0.0, tr.x0, tr.p0).expect("valid");
        let mut k = 0;
        for i in 0..STEPS {
            let t = (i + 1) as f64 * DT;
            ckf.step_seed(t, &tr.u[i], &PlanarTensionReel, &tr.y[i], &tr.r).expect("step");
            step(&mut sr, &tr, &mut k);
        }
        [ckf.mean(), sr.mean()]
    }

    #[test]
    fn bench_filters_track_the_truth() {
        // Re-simulate the truth's final state and compare.
        let mut x = Vector4::new(0.15, 0.0, 1.0, 0.0);
        for k in 0..STEPS {
            let uk = Vector1::new(3.0 + 0.05 * (0.01 * k as f64).sin());
            x = gnc::linear::rk4_model_step(&ClassicTether, k as f64 * DT, &x, &uk, DT);
        }
        for m in final_errors() {
            let e = m - x;
            assert!(e[0].abs() < 0.01 && e[2].abs() < 0.01 && e[3].abs() < 0.005, "{e}");
        }
    }
}
