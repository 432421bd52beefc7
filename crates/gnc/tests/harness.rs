//! The closed-loop harness: determinism, exact compute delays, faults and fallbacks.

use gnc::rng::{Rng, normal};
use gnc::sim::harness::{
    Actuator, ComputeDelay, Controller, Fault, HoldEstimator, Plant, Sensor, SimError, SimSettings, simulate,
};
use std::cell::RefCell;
use std::rc::Rc;

/// ẋ = u (exact under a held input); records every held segment (t0, t1, u).
struct Integrator {
    x: [f64; 1],
    segments: Rc<RefCell<Vec<(f64, f64, f64)>>>,
}
impl Plant for Integrator {
    fn state_names(&self) -> Vec<String> {
        vec!["x".into()]
    }
    fn state(&self) -> &[f64] {
        &self.x
    }
    fn nu(&self) -> usize {
        1
    }
    fn advance(&mut self, t0: f64, t1: f64, u: &[f64]) -> Result<(), SimError> {
        self.x[0] += (t1 - t0) * u[0];
        self.segments.borrow_mut().push((t0, t1, u[0]));
        Ok(())
    }
}

struct Noisy {
    sigma: f64,
    ts: f64,
}
impl Sensor for Noisy {
    fn name(&self) -> &str {
        "pos"
    }
    fn ny(&self) -> usize {
        1
    }
    fn sample_time(&self) -> f64 {
        self.ts
    }
    fn measure(&mut self, _t: f64, plant: &[f64], rng: &mut Rng, y: &mut [f64]) {
        y[0] = plant[0] + self.sigma * normal(rng);
    }
}

/// u = k·(1 − x̂): a regulator towards 1.
struct Prop {
    k: f64,
    ts: f64,
}
impl Controller for Prop {
    fn nu(&self) -> usize {
        1
    }
    fn sample_time(&self) -> f64 {
        self.ts
    }
    fn compute(&mut self, _t: f64, x: &[f64], u: &mut [f64]) -> Result<(), String> {
        u[0] = self.k * (1.0 - x[0]);
        Ok(())
    }
}

/// Outputs its own call time, so the applied input reveals when it was computed.
struct Clock {
    ts: f64,
    fail_after: f64,
}
impl Controller for Clock {
    fn nu(&self) -> usize {
        1
    }
    fn sample_time(&self) -> f64 {
        self.ts
    }
    fn compute(&mut self, t: f64, _x: &[f64], u: &mut [f64]) -> Result<(), String> {
        if t > self.fail_after {
            return Err("solver did not converge".into());
        }
        u[0] = t;
        Ok(())
    }
}

fn settings(seed: u64) -> SimSettings {
    SimSettings {
        t_end: 2.0,
        log_period: 0.01,
        delay: ComputeDelay::Fixed(0.003),
        seed,
        u0: vec![0.0],
        actuator: Actuator { lower: vec![-5.0], upper: vec![5.0] },
        faults: vec![],
    }
}

fn run(seed: u64) -> (String, String) {
    let mut plant = Integrator { x: [0.0], segments: Rc::default() };
    let mut sensors: Vec<Box<dyn Sensor>> = vec![Box::new(Noisy { sigma: 0.05, ts: 0.004 })];
    let mut est = HoldEstimator::new(vec!["x".into()], vec![0.0], vec![0]);
    let mut ctrl = Prop { k: 3.0, ts: 0.02 };
    let r = simulate(&mut plant, &mut sensors, &mut est, &mut ctrl, &settings(seed)).unwrap();
    (r.log.to_csv(), r.measurements[0].to_csv())
}

#[test]
fn same_seed_same_bytes_other_seed_different() {
    let (a, ma) = run(7);
    let (b, mb) = run(7);
    let (c, mc) = run(8);
    assert_eq!(a, b);
    assert_eq!(ma, mb);
    assert_ne!(a, c);
    assert_ne!(ma, mc);
    // The loop actually regulates: the last logged truth is near 1.
    let last = a.lines().last().unwrap();
    let x: f64 = last.split(',').nth(1).unwrap().parse().unwrap();
    assert!((x - 1.0).abs() < 0.1, "x(t_end) = {x}");
}

#[test]
fn compute_delay_shifts_the_applied_control_by_exactly_that_time() {
    let delay = 0.0137;
    let segments = Rc::new(RefCell::new(Vec::new()));
    let mut plant = Integrator { x: [0.0], segments: segments.clone() };
    let mut est = HoldEstimator::new(vec!["x".into()], vec![0.0], vec![0]);
    let mut ctrl = Clock { ts: 0.05, fail_after: f64::INFINITY };
    let s = SimSettings {
        t_end: 1.0,
        delay: ComputeDelay::Fixed(delay),
        actuator: Actuator::default(),
        u0: vec![-1.0],
        ..settings(1)
    };
    simulate(&mut plant, &mut [], &mut est, &mut ctrl, &s).unwrap();
    // The input held over each segment is the control computed `delay` before the segment
    // began (or u0 before the first arrival): u(t) = t_k for t in [t_k + d, t_{k+1} + d).
    let segs = segments.borrow();
    let mut switches = 0;
    for w in segs.windows(2) {
        let (_, _, u0) = w[0];
        let (t0, _, u1) = w[1];
        if u1 != u0 {
            switches += 1;
            assert_eq!(t0, u1 + delay, "control computed at {u1} applied at {t0}");
        }
    }
    assert_eq!(switches, 20, "one switch per controller sample within [0, 1)");
    assert_eq!(segs[0].2, -1.0);
}

#[test]
fn faults_are_injected_and_counted_and_fallback_keeps_last_good_control() {
    let segments = Rc::new(RefCell::new(Vec::new()));
    let mut plant = Integrator { x: [0.0], segments: segments.clone() };
    let mut sensors: Vec<Box<dyn Sensor>> = vec![Box::new(Noisy { sigma: 0.0, ts: 0.1 })];
    let mut est = HoldEstimator::new(vec!["x".into()], vec![0.0], vec![0]);
    let mut ctrl = Clock { ts: 0.1, fail_after: 0.55 };
    let s = SimSettings {
        t_end: 1.0,
        delay: ComputeDelay::None,
        actuator: Actuator { lower: vec![-10.0], upper: vec![0.45] },
        faults: vec![
            Fault::SensorNonFinite { sensor: 0, from: 0.15, to: 0.35 },
            Fault::SensorDropout { sensor: 0, from: 0.55, to: 0.75 },
        ],
        ..settings(1)
    };
    let r = simulate(&mut plant, &mut sensors, &mut est, &mut ctrl, &s).unwrap();
    assert_eq!(r.counts["measurements_rejected"], 2, "samples at 0.2 and 0.3 are NaN");
    assert_eq!(r.counts["measurements_dropped"], 2, "samples at 0.6 and 0.7 dropped");
    assert_eq!(r.counts["controller_fallbacks"], 5, "calls at 0.6..=1.0 fail");
    // Applied input: saturated at 0.45 from t = 0.5 on; the last good command (0.5) is kept.
    let segs = segments.borrow();
    assert!(segs.iter().filter(|(t0, _, _)| *t0 >= 0.5 - 1e-12).all(|(_, _, u)| *u == 0.45));
    let col = r.log.column("u_cmd_0").unwrap();
    assert_eq!(*col.last().unwrap(), 0.5);
}

#[test]
fn stuck_actuator_holds_its_value() {
    let segments = Rc::new(RefCell::new(Vec::new()));
    let mut plant = Integrator { x: [0.0], segments: segments.clone() };
    let mut est = HoldEstimator::new(vec!["x".into()], vec![0.0], vec![0]);
    let mut ctrl = Clock { ts: 0.1, fail_after: f64::INFINITY };
    let s = SimSettings {
        t_end: 1.0,
        delay: ComputeDelay::None,
        actuator: Actuator::default(),
        faults: vec![Fault::ActuatorStuck { channel: 0, from: 0.3, to: 0.6 }],
        ..settings(1)
    };
    simulate(&mut plant, &mut [], &mut est, &mut ctrl, &s).unwrap();
    for (t0, _, u) in segments.borrow().iter() {
        let expect =
            if (0.3 - 1e-12..0.6 - 1e-12).contains(t0) { 0.2 } else { (t0 * 10.0 + 1e-9).floor() / 10.0 };
        assert!((u - expect).abs() < 1e-12, "t0 {t0}: u {u}, expected {expect}");
    }
}

#[test]
fn inconsistent_setup_is_an_error() {
    let mut plant = Integrator { x: [0.0], segments: Rc::default() };
    let mut est = HoldEstimator::new(vec!["x".into()], vec![0.0], vec![0]);
    let mut ctrl = Prop { k: 1.0, ts: 0.0 };
    let e = simulate(&mut plant, &mut [], &mut est, &mut ctrl, &settings(1)).unwrap_err();
    assert!(matches!(e, SimError::Config(_)), "{e}");
}
