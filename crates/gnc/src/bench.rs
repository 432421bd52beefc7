//! Performance figures for `gnc bench --json`: a small, dependency-free timer.
//!
//! Each figure runs its closure in batches until a time budget is spent and reports the median
//! and 99th percentile of the per-call time over the batches. Criterion benches under
//! `benches/` give the detailed statistics; this is what the CLI prints.
//!
//! ```
//! use gnc::bench::{time_per_call, Unit};
//! let fig = time_per_call("demo.add", Unit::Ns, 0.01, || std::hint::black_box(1.0f64) + 1.0);
//! assert!(fig.median > 0.0);
//! ```

use serde::Serialize;
use std::time::{Duration, Instant};

/// The unit a figure is reported in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Unit {
    /// Nanoseconds per call.
    Ns,
    /// Microseconds per call.
    Us,
    /// Milliseconds per call.
    Ms,
    /// Seconds per call.
    S,
    /// Throughput, steps per second.
    StepsPerS,
}

impl Unit {
    /// The unit's name as printed in JSON (`ns`, `us`, `ms`, `s`, `steps_per_s`).
    pub fn as_str(self) -> &'static str {
        match self {
            Unit::Ns => "ns",
            Unit::Us => "us",
            Unit::Ms => "ms",
            Unit::S => "s",
            Unit::StepsPerS => "steps_per_s",
        }
    }

    fn scale_from_s(self) -> f64 {
        match self {
            Unit::Ns => 1e9,
            Unit::Us => 1e6,
            Unit::Ms => 1e3,
            Unit::S | Unit::StepsPerS => 1.0,
        }
    }
}

/// One measured figure.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Figure {
    /// Dotted name, e.g. `integrate.rk4_step_6`.
    #[serde(skip)]
    pub name: String,
    /// Median over batches, in `unit`.
    pub median: f64,
    /// Unit of `median` and `p99`.
    pub unit: Unit,
    /// 99th percentile over batches (the slow tail for times, the low tail for throughput).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p99: Option<f64>,
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i]
}

/// Time `f` per call: batches sized to ~1 ms (at least one call), run for `budget_s` seconds
/// after a short warm-up; reports median and p99 of the per-call time in `unit`.
pub fn time_per_call<R>(name: &str, unit: Unit, budget_s: f64, mut f: impl FnMut() -> R) -> Figure {
    // Warm-up and batch sizing.
    let t0 = Instant::now();
    let mut calls = 0u64;
    while t0.elapsed() < Duration::from_secs_f64((budget_s * 0.1).min(0.2)) || calls == 0 {
        std::hint::black_box(f());
        calls += 1;
    }
    let per_call = t0.elapsed().as_secs_f64() / calls as f64;
    let batch = ((1e-3 / per_call).ceil() as u64).max(1);
    let mut samples = Vec::new();
    let start = Instant::now();
    while start.elapsed().as_secs_f64() < budget_s || samples.len() < 5 {
        let t = Instant::now();
        for _ in 0..batch {
            std::hint::black_box(f());
        }
        samples.push(t.elapsed().as_secs_f64() / batch as f64);
    }
    samples.sort_by(f64::total_cmp);
    let s = unit.scale_from_s();
    if unit == Unit::StepsPerS {
        return Figure {
            name: name.into(),
            median: 1.0 / percentile(&samples, 0.5),
            unit,
            p99: Some(1.0 / percentile(&samples, 0.99)),
        };
    }
    Figure {
        name: name.into(),
        median: percentile(&samples, 0.5) * s,
        unit,
        p99: Some(percentile(&samples, 0.99) * s),
    }
}

/// Time whole runs of `f` (each call is one sample): for millisecond-scale work such as an NLP
/// solve. Runs at least `min_runs` times and until `budget_s` is spent.
pub fn time_runs<R>(
    name: &str,
    unit: Unit,
    budget_s: f64,
    min_runs: usize,
    mut f: impl FnMut() -> R,
) -> Figure {
    std::hint::black_box(f());
    let mut samples = Vec::new();
    let start = Instant::now();
    while samples.len() < min_runs.max(1) || start.elapsed().as_secs_f64() < budget_s {
        let t = Instant::now();
        std::hint::black_box(f());
        samples.push(t.elapsed().as_secs_f64());
    }
    from_samples(name, unit, samples)
}

/// A figure from per-call times measured elsewhere (seconds each; e.g. the control steps of a
/// closed loop, timed one by one): median and p99 in `unit`. An empty set gives zeros.
pub fn from_samples(name: &str, unit: Unit, mut samples_s: Vec<f64>) -> Figure {
    if samples_s.is_empty() {
        return Figure { name: name.into(), median: 0.0, unit, p99: Some(0.0) };
    }
    samples_s.sort_by(f64::total_cmp);
    let s = unit.scale_from_s();
    Figure {
        name: name.into(),
        median: percentile(&samples_s, 0.5) * s,
        unit,
        p99: Some(percentile(&samples_s, 0.99) * s),
    }
}

/// A throughput figure from a count of steps done in a measured time.
pub fn throughput(name: &str, steps: u64, elapsed: Duration) -> Figure {
    Figure {
        name: name.into(),
        median: steps as f64 / elapsed.as_secs_f64(),
        unit: Unit::StepsPerS,
        p99: None,
    }
}
