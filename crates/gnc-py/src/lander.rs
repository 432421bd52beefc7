//! One landing environment: the episode logic shared by `RocketLander` and every copy of
//! `RocketLanderVec` (so copy i of the vector env is exactly a single env seeded with seed + i),
//! and its Python class `LanderCore`.

use crate::errors::env_err;
use gnc_rocket::cases::{MAX_STEPS, benchmark_cases, training_case};
use gnc_rocket::env::{Env, EnvConfig, EnvError, InitialState, ObservationMode, ResetOptions, RocketEnv};
use gnc_rocket::eval::Deck;
use gnc_rocket::params::Preset;
use gnc_rocket::render::Renderer;
use gnc_rocket::replay::{Frame, Geometry};
use gnc_rocket::verdict::{StrictVerdict, ThesisVerdict};
use numpy::ndarray::Array3;
use numpy::{IntoPyArray, PyArray1, PyArray3, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// What a `RocketLander` is built from (the constructor's arguments, checked).
#[derive(Clone, Debug)]
pub struct LanderSpec {
    /// The world and vehicle.
    pub cfg: EnvConfig,
    /// A fixed benchmark case (1..=24) every reset starts from, unless the reset options say otherwise.
    pub case: Option<u32>,
    /// Step cap per episode (truncation).
    pub max_steps: u64,
}

impl LanderSpec {
    /// From the Python constructor's strings.
    ///
    /// # Errors
    /// An unknown preset, observation or deck, a case outside 1..=24, or a zero step cap, with the
    /// CLI's wording.
    pub fn parse(
        preset: &str,
        observation: &str,
        deck: &str,
        case: Option<u32>,
        max_steps: u64,
    ) -> Result<Self, String> {
        let e = |e: gnc::config::InvalidField| e.to_string();
        let mut cfg = EnvConfig { preset: Preset::parse(preset).map_err(e)?, ..EnvConfig::default() };
        cfg.observation = match observation {
            "thesis" => ObservationMode::Thesis,
            "full" => ObservationMode::Full,
            other => return Err(format!("observation = {other:?}: expected thesis or full")),
        };
        (cfg.world.deck_left_frac, cfg.world.deck_right_frac) = Deck::parse(deck).map_err(e)?.fractions();
        cfg.validate().map_err(e)?;
        if let Some(c) = case {
            check_case(c)?;
        }
        if max_steps == 0 {
            return Err("max_steps = 0: expected at least 1".into());
        }
        Ok(Self { cfg, case, max_steps })
    }
}

fn check_case(c: u32) -> Result<(), String> {
    if (1..=24).contains(&c) {
        Ok(())
    } else {
        Err(format!("case = {c}: expected a benchmark case in 1..=24"))
    }
}

/// How one reset starts, from `reset(options=…)`.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Start {
    /// The constructor's case, else the next training start of the seed's stream.
    #[default]
    Default,
    /// Benchmark case k (1..=24).
    Case(u32),
    /// [x/W, z/H, ẋ, ż, θ, θ̇] with no disturbance.
    Initial([f64; 6]),
}

/// The summary of a finished episode (the step info's fields when it ends).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeEnd {
    /// Why it ended (`None` when truncated by the step cap).
    pub reason: Option<&'static str>,
    /// Both legs down (the thesis verdict).
    pub thesis_landed: bool,
    /// The strict verdict.
    pub strict_landed: bool,
    /// The thesis's final-state cost.
    pub final_cost: f64,
    /// Fuel used, kg.
    pub fuel_used_kg: f64,
    /// Touchdown ẋ and ż, m/s (NaN without a touchdown).
    pub touchdown_v: [f64; 2],
    /// Steps of the episode.
    pub steps: u64,
    /// The final [x, z, ẋ, ż, θ, θ̇] relative to the deck centre.
    pub state: [f64; 6],
}

impl EpisodeEnd {
    /// Write the fields into a Python dict (the step info).
    pub fn fill(&self, d: &Bound<'_, PyDict>) -> PyResult<()> {
        d.set_item("end", self.reason)?;
        d.set_item("thesis_landed", self.thesis_landed)?;
        d.set_item("strict_landed", self.strict_landed)?;
        d.set_item("final_cost", self.final_cost)?;
        d.set_item("fuel_used_kg", self.fuel_used_kg)?;
        d.set_item("touchdown_vx", self.touchdown_v[0])?;
        d.set_item("touchdown_vz", self.touchdown_v[1])?;
        d.set_item("episode_steps", self.steps)?;
        d.set_item("final_state", self.state.to_vec())
    }
}

/// One step's result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    /// Reward of the step.
    pub reward: f64,
    /// The episode ended by the environment's rules.
    pub terminated: bool,
    /// The episode reached the step cap.
    pub truncated: bool,
    /// Set when the episode ended.
    pub end: Option<EpisodeEnd>,
}

/// One environment with Gymnasium's episode rules: seeded streams of starts, the step cap, and
/// stepping a finished episode refused.
#[derive(Clone)]
pub struct Lander {
    env: RocketEnv,
    spec: LanderSpec,
    seed: u64,
    episode: u64,
    steps: u64,
    done: bool,
    obs: [f32; 10],
}

impl Lander {
    /// A new environment whose first unseeded reset uses `seed`.
    ///
    /// # Errors
    /// An invalid configuration.
    pub fn new(spec: LanderSpec, seed: u64) -> Result<Self, EnvError> {
        Ok(Self {
            env: RocketEnv::new(spec.cfg.clone())?,
            spec,
            seed,
            episode: 0,
            steps: 0,
            done: true,
            obs: [0.0; 10],
        })
    }

    /// The wrapped environment.
    pub fn env(&self) -> &RocketEnv {
        &self.env
    }

    /// The spec it was built from.
    pub fn spec(&self) -> &LanderSpec {
        &self.spec
    }

    /// Length of the observation (8 thesis, 10 full).
    pub fn obs_len(&self) -> usize {
        match self.spec.cfg.observation {
            ObservationMode::Thesis => 8,
            ObservationMode::Full => 10,
        }
    }

    /// The current observation as float32.
    pub fn obs(&self) -> &[f32] {
        &self.obs[..self.obs_len()]
    }

    /// True when the episode has ended (or never started).
    pub fn done(&self) -> bool {
        self.done
    }

    fn set_obs(&mut self, o: &[f64]) {
        for (d, s) in self.obs.iter_mut().zip(o) {
            *d = *s as f32;
        }
    }

    /// Start an episode. A seed restarts the stream of starts at that seed; without one the
    /// stream goes on (the first unseeded reset uses the construction seed).
    ///
    /// # Errors
    /// An invalid start.
    pub fn reset(&mut self, seed: Option<u64>, start: &Start) -> Result<(), EnvError> {
        if let Some(s) = seed {
            self.seed = s;
            self.episode = 0;
        }
        let k = self.episode;
        let case = match start {
            Start::Case(c) => Some(*c),
            Start::Default => self.spec.case,
            Start::Initial(_) => None,
        };
        let opts = match (start, case) {
            (Start::Initial(a), _) => {
                ResetOptions { initial: Some(InitialState::from_fractions(*a)), ..ResetOptions::default() }
            }
            (_, Some(c)) => benchmark_cases()[c as usize - 1].reset_options(),
            (_, None) => training_case(self.seed, k).reset_options(),
        };
        // The world's own streams (thrust noise, gusts, sea) per episode, from (seed, episode).
        let world_seed = self.seed ^ (k.wrapping_add(1)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        let (obs, _) = self.env.reset(Some(world_seed), Some(&opts))?;
        self.episode += 1;
        self.steps = 0;
        self.done = false;
        self.set_obs(obs.as_slice());
        Ok(())
    }

    /// One step with `[main, side, nozzle]`.
    ///
    /// # Errors
    /// A bad action, or a finished episode.
    pub fn step(&mut self, action: &[f64; 3]) -> Result<Transition, EnvError> {
        if self.done {
            return Err(EnvError::EpisodeOver);
        }
        let s = self.env.step(action)?;
        self.steps += 1;
        let truncated = !s.terminated && self.steps >= self.spec.max_steps;
        self.set_obs(s.obs.as_slice());
        let end = (s.terminated || truncated).then(|| {
            let i = &s.info;
            EpisodeEnd {
                reason: i.end.map(|e| e.name()),
                thesis_landed: i.thesis_verdict == ThesisVerdict::Landed,
                strict_landed: i.strict_verdict == StrictVerdict::Landed,
                final_cost: i.final_cost,
                fuel_used_kg: i.fuel_used_kg,
                touchdown_v: i.touchdown.map_or([f64::NAN; 2], |t| [t.vx_m_s, t.vz_m_s]),
                steps: self.steps,
                state: i.state,
            }
        });
        self.done = end.is_some();
        Ok(Transition { reward: s.reward, terminated: s.terminated, truncated, end })
    }
}

/// The default step cap of an episode (the benchmark's).
pub const DEFAULT_MAX_STEPS: u64 = MAX_STEPS;

/// Read an action (any array or sequence of 3 numbers).
pub fn read_action(a: &Bound<'_, PyAny>) -> PyResult<[f64; 3]> {
    let bad = |n: usize| {
        PyValueError::new_err(format!("action has {n} components, expected 3 ([main, side, nozzle])"))
    };
    if let Ok(v) = a.extract::<PyReadonlyArray1<'_, f32>>() {
        let s = v.as_array();
        return if s.len() == 3 { Ok([s[0].into(), s[1].into(), s[2].into()]) } else { Err(bad(s.len())) };
    }
    if let Ok(v) = a.extract::<PyReadonlyArray1<'_, f64>>() {
        let s = v.as_array();
        return if s.len() == 3 { Ok([s[0], s[1], s[2]]) } else { Err(bad(s.len())) };
    }
    let v: Vec<f64> = a
        .extract()
        .map_err(|_| PyValueError::new_err("action: expected 3 numbers ([main, side, nozzle])"))?;
    v.as_slice().try_into().map_err(|_| bad(v.len()))
}

/// Read `reset(options=…)`: `{"case": k}` or `{"initial": [x/W, z/H, ẋ, ż, θ, θ̇]}`.
pub fn read_start(options: Option<&Bound<'_, PyDict>>) -> PyResult<Start> {
    let Some(d) = options else { return Ok(Start::Default) };
    let mut start = Start::Default;
    for (k, v) in d.iter() {
        let key: String =
            k.extract().map_err(|_| PyValueError::new_err("reset options: keys must be strings"))?;
        start = match key.as_str() {
            "case" => {
                let c: u32 = v
                    .extract()
                    .map_err(|_| PyValueError::new_err("reset options: case must be an integer in 1..=24"))?;
                check_case(c).map_err(PyValueError::new_err)?;
                Start::Case(c)
            }
            "initial" => {
                let a: Vec<f64> = v
                    .extract()
                    .map_err(|_| PyValueError::new_err("reset options: initial must be 6 numbers"))?;
                let a: [f64; 6] = a.as_slice().try_into().map_err(|_| {
                    PyValueError::new_err(format!(
                        "reset options: initial has {} values, expected 6 [x/W, z/H, vx, vz, theta, omega]",
                        a.len()
                    ))
                })?;
                Start::Initial(a)
            }
            // Gymnasium's vector API passes this; a single env has nothing to mask.
            "reset_mask" => start,
            other => {
                return Err(PyValueError::new_err(format!(
                    "reset options: unknown key {other:?} (expected case or initial)"
                )));
            }
        };
    }
    Ok(start)
}

/// The native core of `gnc.RocketLander`: one environment; the Python class adds Gymnasium's
/// spaces and checks.
#[pyclass(module = "gnc._gnc")]
pub struct LanderCore {
    lander: Lander,
    renderer: Option<Renderer>,
}

#[pymethods]
impl LanderCore {
    /// `LanderCore(preset, observation, deck, case, max_steps, seed)`.
    #[new]
    #[pyo3(signature = (preset="thesis", observation="thesis", deck="committed", case=None, max_steps=DEFAULT_MAX_STEPS, seed=0))]
    fn new(
        preset: &str,
        observation: &str,
        deck: &str,
        case: Option<u32>,
        max_steps: u64,
        seed: u64,
    ) -> PyResult<Self> {
        let spec =
            LanderSpec::parse(preset, observation, deck, case, max_steps).map_err(PyValueError::new_err)?;
        Ok(Self { lander: Lander::new(spec, seed).map_err(env_err)?, renderer: None })
    }

    /// `(low, high)` of the action space.
    fn action_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let b = self.lander.env().action_space();
        (b.low, b.high)
    }

    /// `(low, high)` of the observation space.
    fn observation_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let b = self.lander.env().observation_space();
        (b.low, b.high)
    }

    /// Start an episode: the observation (float32).
    #[pyo3(signature = (seed=None, options=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let start = read_start(options)?;
        self.lander.reset(seed, &start).map_err(env_err)?;
        Ok(PyArray1::from_slice(py, self.lander.obs()))
    }

    /// One step: `(obs, reward, terminated, truncated, info)`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, f64, bool, bool, Bound<'py, PyDict>)> {
        let a = read_action(action)?;
        let t = self.lander.step(&a).map_err(env_err)?;
        let info = PyDict::new(py);
        if let Some(end) = &t.end {
            end.fill(&info)?;
        }
        Ok((PyArray1::from_slice(py, self.lander.obs()), t.reward, t.terminated, t.truncated, info))
    }

    /// The current scene as an RGB frame, `(height, width, 3)` uint8.
    fn render<'py>(
        &mut self,
        py: Python<'py>,
        width: u32,
        height: u32,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let w = self.lander.env().world();
        let r = match &mut self.renderer {
            Some(r) if r.size() == (width, height) => r,
            slot => {
                slot.insert(Renderer::new(width, height, &Geometry::of(w)).map_err(PyValueError::new_err)?)
            }
        };
        let t = w.last_thrust();
        let rgb = r.draw_rgb(&Frame::of(w, t.main_n, t.side_n));
        let a = Array3::from_shape_vec((height as usize, width as usize, 3), rgb)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        Ok(a.into_pyarray(py))
    }
}
