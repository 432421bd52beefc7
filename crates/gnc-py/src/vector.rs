//! Many landing environments stepped together with the GIL released, and the Python class
//! `VecCore` behind `gnc.RocketLanderVec`.
//!
//! Threading: the copies are split into one contiguous chunk per thread. The calling thread
//! steps chunk 0; each further chunk has its own worker thread, which after a step spins for
//! `spin_us` µs waiting for the next one before it parks. A batch step of 8 copies takes a few
//! tens of µs, so waking a parked thread (≈ 10 µs, what a rayon pool's sleeping workers cost)
//! would be a large share of it; the short spin removes that while a learner keeps stepping,
//! and `spin_us = 0` leaves the cores to other work between steps.
//!
//! Autoreset is Gymnasium's next-step mode: a copy whose episode ended in step t is reset in
//! step t + 1 (its action ignored), which returns the new episode's first observation, reward 0
//! and neither flag.

use crate::errors::env_err;
use crate::lander::{EpisodeEnd, Lander, LanderSpec, Start, Transition, read_start};
use gnc_rocket::env::EnvError;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// One copy's result of a batch step.
#[derive(Clone, Copy, Debug, Default)]
struct Slot {
    t: Option<Transition>,
}

/// The copies one thread steps, with their actions and results.
struct Chunk {
    envs: Vec<Lander>,
    actions: Vec<[f64; 3]>,
    out: Vec<Slot>,
    error: Option<String>,
}

impl Chunk {
    fn step_all(&mut self) {
        let Self { envs, actions, out, error } = self;
        for ((e, a), o) in envs.iter_mut().zip(actions.iter()).zip(out.iter_mut()) {
            let r: Result<Option<Transition>, EnvError> =
                if e.done() { e.reset(None, &Start::Default).map(|()| None) } else { e.step(a).map(Some) };
            match r {
                Ok(t) => o.t = t,
                Err(err) => {
                    o.t = None;
                    error.get_or_insert_with(|| err.to_string());
                }
            }
        }
    }
}

fn lock(c: &Mutex<Chunk>) -> MutexGuard<'_, Chunk> {
    // A poisoned chunk only means a worker panicked mid-step; its error field says so.
    c.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

struct Shared {
    chunks: Vec<Mutex<Chunk>>,
    epoch: AtomicU64,
    pending: AtomicUsize,
    stop: AtomicBool,
    spin: Duration,
}

struct Worker {
    handle: Option<JoinHandle<()>>,
    sleeping: Arc<AtomicBool>,
}

fn worker_loop(shared: &Shared, index: usize, sleeping: &AtomicBool) {
    let mut seen = 0;
    loop {
        let t0 = Instant::now();
        loop {
            let e = shared.epoch.load(Ordering::SeqCst);
            if e != seen {
                seen = e;
                break;
            }
            if t0.elapsed() < shared.spin {
                std::hint::spin_loop();
                continue;
            }
            sleeping.store(true, Ordering::SeqCst);
            // Re-check after announcing: the stepping thread either sees `sleeping` and
            // unparks, or this load sees its new epoch.
            if shared.epoch.load(Ordering::SeqCst) == seen {
                std::thread::park();
            }
            sleeping.store(false, Ordering::SeqCst);
        }
        if shared.stop.load(Ordering::SeqCst) {
            return;
        }
        let r =
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| lock(&shared.chunks[index]).step_all()));
        if r.is_err() {
            lock(&shared.chunks[index]).error = Some("a stepping thread panicked".into());
        }
        shared.pending.fetch_sub(1, Ordering::SeqCst);
    }
}

/// Why a batch step did not happen.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum StepError {
    /// Bad actions (a `ValueError`); no copy was stepped.
    BadInput(String),
    /// A copy failed (a `RuntimeError`).
    Failed(String),
}

/// The copies and the threads that step them.
pub struct VecLanders {
    shared: Arc<Shared>,
    workers: Vec<Worker>,
    n: usize,
    obs_len: usize,
}

impl VecLanders {
    /// `n` copies of `spec`, copy i seeded `seed + i`, stepped on `threads` threads.
    ///
    /// # Errors
    /// An invalid configuration, or zero copies or threads.
    pub fn new(
        spec: &LanderSpec,
        n: usize,
        seed: u64,
        threads: usize,
        spin: Duration,
    ) -> Result<Self, String> {
        if n == 0 {
            return Err("num_envs = 0: expected at least 1".into());
        }
        if threads == 0 {
            return Err("threads = 0: expected at least 1".into());
        }
        let threads = threads.min(n);
        let mut chunks = Vec::with_capacity(threads);
        let mut next = 0;
        for t in 0..threads {
            // Even split; the first `n % threads` chunks take one more copy.
            let len = n / threads + usize::from(t < n % threads);
            let envs = (next..next + len)
                .map(|i| Lander::new(spec.clone(), seed.wrapping_add(i as u64)))
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| e.to_string())?;
            next += len;
            chunks.push(Mutex::new(Chunk {
                envs,
                actions: vec![[0.0; 3]; len],
                out: vec![Slot::default(); len],
                error: None,
            }));
        }
        let obs_len = lock(&chunks[0]).envs[0].obs_len();
        let shared = Arc::new(Shared {
            chunks,
            epoch: AtomicU64::new(0),
            pending: AtomicUsize::new(0),
            stop: AtomicBool::new(false),
            spin,
        });
        let mut workers = Vec::with_capacity(threads - 1);
        for index in 1..threads {
            let (s, sleeping) = (Arc::clone(&shared), Arc::new(AtomicBool::new(false)));
            let sl = Arc::clone(&sleeping);
            let handle = std::thread::Builder::new()
                .name(format!("gnc-vec-{index}"))
                .spawn(move || worker_loop(&s, index, &sl))
                .map_err(|e| format!("threads = {threads}: cannot start a thread ({e})"))?;
            workers.push(Worker { handle: Some(handle), sleeping });
        }
        Ok(Self { shared, workers, n, obs_len })
    }

    /// Number of copies.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Always false (there is at least one copy).
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Reset every copy; `seeds[i]` (if given) restarts copy i's stream.
    ///
    /// # Errors
    /// An invalid start.
    pub fn reset(&mut self, seeds: Option<&[u64]>, start: &Start) -> Result<(), EnvError> {
        let mut i = 0;
        for c in &self.shared.chunks {
            for e in &mut lock(c).envs {
                e.reset(seeds.map(|s| s[i]), start)?;
                i += 1;
            }
        }
        Ok(())
    }

    /// Step every copy (copies whose episode ended in the previous step are reset instead).
    ///
    /// # Errors
    /// Bad actions (then no copy is stepped) or a copy that failed.
    pub fn step(&mut self, actions: &[[f64; 3]]) -> Result<(), StepError> {
        if actions.len() != self.n {
            return Err(StepError::BadInput(format!(
                "actions has {} rows, expected num_envs = {}",
                actions.len(),
                self.n
            )));
        }
        for (i, a) in actions.iter().enumerate() {
            if let Some(j) = a.iter().position(|v| !v.is_finite()) {
                return Err(StepError::BadInput(format!("actions[{i}][{j}] is not finite ({})", a[j])));
            }
        }
        let mut next = 0;
        for c in &self.shared.chunks {
            let mut g = lock(c);
            let len = g.envs.len();
            g.actions.copy_from_slice(&actions[next..next + len]);
            next += len;
        }
        let s = &self.shared;
        s.pending.store(self.workers.len(), Ordering::SeqCst);
        s.epoch.fetch_add(1, Ordering::SeqCst);
        for w in &self.workers {
            if w.sleeping.load(Ordering::SeqCst)
                && let Some(h) = &w.handle
            {
                h.thread().unpark();
            }
        }
        lock(&s.chunks[0]).step_all();
        let mut waited = 0u32;
        while s.pending.load(Ordering::SeqCst) != 0 {
            waited += 1;
            if waited < 4096 {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
        for c in &s.chunks {
            if let Some(e) = lock(c).error.take() {
                return Err(StepError::Failed(e));
            }
        }
        Ok(())
    }

    /// Visit every copy in order with its last result.
    fn for_each(&self, mut f: impl FnMut(usize, &Lander, Option<&Transition>)) {
        let mut i = 0;
        for c in &self.shared.chunks {
            let g = lock(c);
            for (e, o) in g.envs.iter().zip(&g.out) {
                f(i, e, o.t.as_ref());
                i += 1;
            }
        }
    }

    /// The observations, `(n, obs_len)` row-major float32.
    fn observations(&self) -> Vec<f32> {
        let mut v = Vec::with_capacity(self.n * self.obs_len);
        self.for_each(|_, e, _| v.extend_from_slice(e.obs()));
        v
    }
}

impl Drop for VecLanders {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        self.shared.epoch.fetch_add(1, Ordering::SeqCst);
        for w in &mut self.workers {
            if let Some(h) = w.handle.take() {
                h.thread().unpark();
                // A worker that panicked has nothing more to report here.
                let _ = h.join();
            }
        }
    }
}

fn read_actions(a: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 3]>> {
    let shape_err =
        |s: &[usize]| PyValueError::new_err(format!("actions has shape {s:?}, expected (num_envs, 3)"));
    macro_rules! rows {
        ($t:ty) => {
            if let Ok(v) = a.extract::<PyReadonlyArray2<'_, $t>>() {
                let m = v.as_array();
                if m.ncols() != 3 {
                    return Err(shape_err(m.shape()));
                }
                return Ok(m
                    .rows()
                    .into_iter()
                    .map(|r| [f64::from(r[0]), f64::from(r[1]), f64::from(r[2])])
                    .collect());
            }
        };
    }
    rows!(f32);
    rows!(f64);
    Err(PyValueError::new_err("actions: expected a float32 or float64 array of shape (num_envs, 3)"))
}

/// The native core of `gnc.RocketLanderVec`.
#[pyclass(module = "gnc._gnc")]
pub struct VecCore {
    envs: VecLanders,
}

type StepOut<'py> = (
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Vec<(usize, Bound<'py, PyDict>)>,
);

#[pymethods]
impl VecCore {
    /// `VecCore(num_envs, preset, observation, deck, case, max_steps, seed, threads, spin_us)`.
    #[new]
    #[pyo3(signature = (num_envs, preset="thesis", observation="thesis", deck="committed", case=None, max_steps=crate::lander::DEFAULT_MAX_STEPS, seed=0, threads=None, spin_us=20.0))]
    fn new(
        num_envs: usize,
        preset: &str,
        observation: &str,
        deck: &str,
        case: Option<u32>,
        max_steps: u64,
        seed: u64,
        threads: Option<usize>,
        spin_us: f64,
    ) -> PyResult<Self> {
        let spec =
            LanderSpec::parse(preset, observation, deck, case, max_steps).map_err(PyValueError::new_err)?;
        if !(spin_us.is_finite() && spin_us >= 0.0) {
            return Err(PyValueError::new_err(format!("spin_us = {spin_us}: expected a finite number ≥ 0")));
        }
        let threads = threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, usize::from));
        let envs = VecLanders::new(&spec, num_envs, seed, threads, Duration::from_secs_f64(spin_us * 1e-6))
            .map_err(PyValueError::new_err)?;
        Ok(Self { envs })
    }

    /// Number of threads stepping the copies.
    #[getter]
    fn threads(&self) -> usize {
        self.envs.workers.len() + 1
    }

    /// Reset every copy: the observations `(num_envs, obs_len)` float32. `seed` is None (the
    /// streams go on), an int s (copy i gets s + i) or one int per copy.
    #[pyo3(signature = (seed=None, options=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<&Bound<'py, PyAny>>,
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let n = self.envs.len();
        let seeds: Option<Vec<u64>> = match seed {
            None => None,
            Some(s) if s.is_none() => None,
            Some(s) => Some(match s.extract::<u64>() {
                Ok(v) => (0..n as u64).map(|i| v.wrapping_add(i)).collect(),
                Err(_) => {
                    let v: Vec<u64> = s.extract().map_err(|_| {
                        PyValueError::new_err("seed: expected None, an int ≥ 0 or a list of num_envs ints")
                    })?;
                    if v.len() != n {
                        return Err(PyValueError::new_err(format!(
                            "seed: {} seeds for num_envs = {n}",
                            v.len()
                        )));
                    }
                    v
                }
            }),
        };
        let start = read_start(options)?;
        py.detach(|| self.envs.reset(seeds.as_deref(), &start)).map_err(env_err)?;
        self.obs_array(py)
    }

    /// Step every copy: `(obs, rewards, terminated, truncated, ended)` with `ended` the list of
    /// `(index, info)` of the copies whose episode ended in this step.
    fn step<'py>(&mut self, py: Python<'py>, actions: &Bound<'py, PyAny>) -> PyResult<StepOut<'py>> {
        let acts = read_actions(actions)?;
        let envs = &mut self.envs;
        py.detach(|| envs.step(&acts)).map_err(|e| match e {
            StepError::BadInput(m) => PyValueError::new_err(m),
            StepError::Failed(m) => PyRuntimeError::new_err(m),
        })?;
        let n = self.envs.len();
        let (mut rew, mut term, mut trunc) = (vec![0.0; n], vec![false; n], vec![false; n]);
        let mut ends: Vec<(usize, EpisodeEnd)> = Vec::new();
        self.envs.for_each(|i, _, t| {
            if let Some(t) = t {
                (rew[i], term[i], trunc[i]) = (t.reward, t.terminated, t.truncated);
                if let Some(e) = t.end {
                    ends.push((i, e));
                }
            }
        });
        let ended = ends
            .iter()
            .map(|(i, e)| {
                let d = PyDict::new(py);
                e.fill(&d).map(|()| (*i, d))
            })
            .collect::<PyResult<Vec<_>>>()?;
        Ok((self.obs_array(py)?, rew.into_pyarray(py), term.into_pyarray(py), trunc.into_pyarray(py), ended))
    }
}

impl VecCore {
    fn obs_array<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let v = self.envs.observations();
        let a = Array2::from_shape_vec((self.envs.len(), self.envs.obs_len), v)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok(a.into_pyarray(py))
    }
}
