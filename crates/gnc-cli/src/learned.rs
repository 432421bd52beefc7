//! The learned landing policies, wired between `gnc-rl` (which knows no rocket) and
//! `gnc-rocket` (which knows no learner): the rocket's Q-learning features as a `gnc-rl` feature
//! map, and a saved policy as an external controller for `gnc eval`.
//!
//! # Tile coding of the thesis observation (`--features tiles`)
//!
//! [`RocketTiles`] lays [`TileCoding`] groups over named components of the thesis observation
//! s = [x_n, z_n, ẋ_n, ż_n, θ, θ̇_n, c₊, c₋] (`gnc_rocket::verdict`) and carries its own action
//! grid (main level, side level, nozzle °). `--features tiles` is [`RocketTileSpec::default`];
//! `--features tiles:FILE.toml` reads another layout. The saved policy names the whole layout
//! (`rocket-tiles:` and its JSON), so `gnc eval` rebuilds the map from the file alone.

use gnc_rl::features::{
    ActionSet, FeatureMap, QuadraticActionFeatures, SparseFeatures, TileCoding, TileGroup,
};
use gnc_rl::qlearn::{QLearner, saved_feature_map};
use gnc_rocket::eval::ExternalController;
use gnc_rocket::learning::{FnController, THESIS_Q_FEATURES, ThesisQFeatures, thesis_action_levels};
use gnc_rocket::params::VehicleParams;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The names of the thesis observation's components, in order (the `dims` of a
/// [`RocketTileGroup`]).
pub const THESIS_OBS_NAMES: [&str; 8] = ["x", "z", "vx", "vz", "theta", "omega", "c_plus", "c_minus"];

/// One group of offset tilings over named thesis-observation components ([`TileGroup`] with
/// names): ranges in the observation's normalised units — x_n = x/(W/2), z_n ≈ height above the
/// deck/(W/2), ẋ_n = ẋ·(W/2)/60, ż_n = ż·(H/2)/60 (W = 33 m, H = 26 m: 1 is 16.5 m, 3.64 m/s,
/// 4.62 m/s), θ in rad, θ̇_n = θ̇/3 (rad/s), contacts 0/1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RocketTileGroup {
    /// Components tiled, from [`THESIS_OBS_NAMES`].
    pub dims: Vec<String>,
    /// Lower edge per component (normalised units).
    pub low: Vec<f64>,
    /// Upper edge per component (normalised units).
    pub high: Vec<f64>,
    /// Tiles across the range per component.
    pub tiles: Vec<usize>,
    /// Offset tilings.
    pub tilings: usize,
}

/// A tile-coding layout for the rocket: its action grid and its tile groups (module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RocketTileSpec {
    /// Main-engine commands (in [0, 1]; thesis preset: 0 is off, a > 0 gives
    /// 0.3·(1 + a) of the engine's 864.8 N, so 0⁺ already gives 259 N).
    pub main: Vec<f64>,
    /// Side-thruster commands (in [−1, 1]; |a| < 0.5 is off).
    pub side: Vec<f64>,
    /// Nozzle angles, degrees (counter-clockwise; the gimbal stops at ±15°).
    pub nozzle_deg: Vec<f64>,
    /// The tile groups.
    pub groups: Vec<RocketTileGroup>,
}

impl Default for RocketTileSpec {
    /// The tuned layout (`policies/README.md`): 36 actions, 5 groups, 2184 tiles, 24 active.
    ///
    /// * Actions: main off, near hover (0.15: 298 N against a weight of about 300 N, 30.6 kg),
    ///   0.55 (402 N) and full (519 N, +7 m/s² net: the 19 m/s cases need it), so the vehicle can
    ///   fall, hover and brake (the thesis's levels 0.6–0.9 all climb, at +3.5 m/s² or more);
    ///   side off or full each way; nozzle 0 or ±6° (about 0.4 rad/s² of pitch at full thrust,
    ///   as much as a side thruster: three angles suffice).
    /// * Groups, from the physics: (z, ż) decides the main level, finest (8 tilings) because a
    ///   touchdown within ±2 m/s needs ż to about 0.3 m/s; (x, ẋ) the sideways guidance;
    ///   (θ, θ̇) the attitude loop; (ẋ, θ, θ̇) couples them (tilting is how the vehicle
    ///   accelerates sideways); (x, z, ż) lets the descent depend on being over the deck.
    ///   Ranges cover the thesis envelope: x_n ±0.5 (±8.3 m), z_n 0–1.3 (the top end rule), ẋ_n
    ///   ±1.2 (±4.4 m/s), ż_n −4.5–0.5 (−21–2 m/s), θ ±0.35 rad (±20°), θ̇_n ±0.5 (±1.5 rad/s).
    ///   The 3-D groups and the pairs other than (z, ż) are coarse (4 tilings) to keep the
    ///   policy file small (the weights of every visited tile and action are stored).
    fn default() -> Self {
        let g = |dims: &[&str], low: &[f64], high: &[f64], tiles: &[usize], tilings: usize| RocketTileGroup {
            dims: dims.iter().map(|d| d.to_string()).collect(),
            low: low.to_vec(),
            high: high.to_vec(),
            tiles: tiles.to_vec(),
            tilings,
        };
        Self {
            main: vec![0.0, 0.15, 0.55, 1.0],
            side: vec![-1.0, 0.0, 1.0],
            nozzle_deg: vec![-6.0, 0.0, 6.0],
            groups: vec![
                g(&["z", "vz"], &[0.0, -4.5], &[1.3, 0.5], &[8, 10], 8),
                g(&["x", "vx"], &[-0.5, -1.2], &[0.5, 1.2], &[6, 6], 4),
                g(&["theta", "omega"], &[-0.35, -0.5], &[0.35, 0.5], &[6, 6], 4),
                g(&["vx", "theta", "omega"], &[-1.2, -0.35, -0.5], &[1.2, 0.35, 0.5], &[4, 4, 4], 4),
                g(&["x", "z", "vz"], &[-0.5, 0.0, -4.5], &[0.5, 1.3, 0.5], &[4, 4, 4], 4),
            ],
        }
    }
}

/// Tile coding of the thesis observation with its own action grid ([`RocketTileSpec`]).
#[derive(Clone, Debug, PartialEq)]
pub struct RocketTiles {
    spec: RocketTileSpec,
    coding: TileCoding,
    actions: ActionSet,
}

impl RocketTiles {
    /// The map of layout `spec`.
    ///
    /// # Errors
    /// An unknown component name, an empty or non-finite action level, or an invalid group
    /// (see [`TileCoding::new`]).
    pub fn new(spec: RocketTileSpec) -> Result<Self, String> {
        let levels =
            [spec.main.clone(), spec.side.clone(), spec.nozzle_deg.iter().map(|d| d.to_radians()).collect()];
        let actions = ActionSet::grid(&levels).map_err(|e| format!("tiles: {e}"))?;
        let groups = spec
            .groups
            .iter()
            .map(|g| {
                let dims = g
                    .dims
                    .iter()
                    .map(|d| {
                        THESIS_OBS_NAMES.iter().position(|n| n == d).ok_or_else(|| {
                            format!("tiles: component {d:?} is not one of {}", THESIS_OBS_NAMES.join(", "))
                        })
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                Ok(TileGroup {
                    dims,
                    low: g.low.clone(),
                    high: g.high.clone(),
                    tiles: g.tiles.clone(),
                    tilings: g.tilings,
                })
            })
            .collect::<Result<Vec<_>, String>>()?;
        let coding = TileCoding::new(groups, actions.len()).map_err(|e| format!("tiles: {e}"))?;
        Ok(Self { spec, coding, actions })
    }

    /// The map a saved name (`rocket-tiles:` and the layout's JSON) stands for, if it is one.
    fn from_name(name: &str) -> Option<Result<Self, String>> {
        let json = name.strip_prefix(TILES_PREFIX)?;
        Some(serde_json::from_str(json).map_err(|e| format!("tile layout: {e}")).and_then(Self::new))
    }
}

const TILES_PREFIX: &str = "rocket-tiles:";

/// The rocket's Q-learning feature maps as `gnc-rl` feature maps: the thesis's
/// ([`ThesisQFeatures`]), products of the thesis observation with a quadratic action basis
/// ([`QuadraticActionFeatures`]), or tile coding ([`RocketTiles`]).
#[derive(Clone, Debug, PartialEq)]
pub enum RocketFeatures {
    /// The thesis's 20 hand-made features.
    Thesis(ThesisQFeatures),
    /// [1, s] ⊗ [1, a, a²] over the 8 observation values and the 3 action components.
    Quadratic(QuadraticActionFeatures),
    /// Tile coding with one weight per tile and action, over its own action grid.
    Tiles(RocketTiles),
}

impl RocketFeatures {
    /// The action set to learn over: the tile layout's grid, else the thesis's fine or coarse set.
    pub fn actions(&self, fine: bool) -> ActionSet {
        match self {
            Self::Tiles(t) => t.actions.clone(),
            _ => rocket_actions(fine),
        }
    }
}

impl FeatureMap for RocketFeatures {
    fn dim(&self) -> usize {
        match self {
            Self::Thesis(_) => THESIS_Q_FEATURES,
            Self::Quadratic(q) => q.dim(),
            Self::Tiles(t) => t.coding.dim(),
        }
    }
    fn features(&self, obs: &[f64], index: usize, a: &[f64], out: &mut [f64]) {
        match self {
            Self::Thesis(f) => f.write(obs, a, out),
            Self::Quadratic(q) => q.features(obs, index, a, out),
            Self::Tiles(t) => t.coding.features(obs, index, a, out),
        }
    }
    fn is_sparse(&self) -> bool {
        matches!(self, Self::Tiles(_))
    }
    fn sparse_features(&self, obs: &[f64], actions: &ActionSet, out: &mut SparseFeatures) {
        match self {
            Self::Tiles(t) => t.coding.sparse_features(obs, actions, out),
            // The trait's dense fallback (the learner does not ask: these maps are dense).
            Self::Thesis(_) | Self::Quadratic(_) => {
                Dense(self).sparse_features(obs, actions, out);
            }
        }
    }
    fn name(&self) -> String {
        match self {
            Self::Thesis(_) => format!("rocket-thesis-q:{THESIS_Q_FEATURES}"),
            Self::Quadratic(q) => q.name(),
            Self::Tiles(t) => {
                format!("{TILES_PREFIX}{}", serde_json::to_string(&t.spec).expect("a tile layout serialises"))
            }
        }
    }
}

/// A feature map seen through its dense methods only (for the trait's default sparse list).
struct Dense<'a>(&'a RocketFeatures);

impl FeatureMap for Dense<'_> {
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn features(&self, obs: &[f64], index: usize, a: &[f64], out: &mut [f64]) {
        self.0.features(obs, index, a, out);
    }
    fn name(&self) -> String {
        self.0.name()
    }
}

/// The feature map `name` for the vehicle `vp`: `thesis`, `quadratic`, `tiles` (the default
/// [`RocketTileSpec`]) or `tiles:FILE.toml` (a layout read from a TOML file).
///
/// # Errors
/// Any other name, or an unreadable or invalid layout file.
pub fn rocket_features(name: &str, vp: &VehicleParams) -> Result<RocketFeatures, String> {
    match name {
        "thesis" => Ok(RocketFeatures::Thesis(ThesisQFeatures::new(vp))),
        "quadratic" => Ok(RocketFeatures::Quadratic(QuadraticActionFeatures::new(8, 3))),
        "tiles" => RocketTiles::new(RocketTileSpec::default()).map(RocketFeatures::Tiles),
        _ => match name.strip_prefix("tiles:") {
            Some(file) => {
                let text = std::fs::read_to_string(file).map_err(|e| format!("--features: {file}: {e}"))?;
                let spec = toml::from_str(&text).map_err(|e| format!("--features: {file}: {e}"))?;
                RocketTiles::new(spec).map(RocketFeatures::Tiles)
            }
            None => {
                Err(format!("--features: {name:?} is not one of thesis, quadratic, tiles, tiles:FILE.toml"))
            }
        },
    }
}

/// The thesis's coarse or fine action set.
pub fn rocket_actions(fine: bool) -> ActionSet {
    ActionSet::grid(&thesis_action_levels(fine)).expect("the thesis's levels are a valid grid")
}

/// The policy file in `path`: the file itself, or `qlearn.json` in the folder.
pub fn policy_file(path: &Path, algo: &str) -> PathBuf {
    if path.is_dir() { path.join(format!("{algo}.json")) } else { path.to_path_buf() }
}

/// A saved Q-learning policy as an external controller of `gnc eval` (greedy actions).
///
/// # Errors
/// The file cannot be read or was not written for the rocket's features.
pub fn qlearn_controller(path: &Path) -> Result<ExternalController, String> {
    let file = policy_file(path, "qlearn");
    let vp = VehicleParams::default();
    // The file names the feature map it was trained with (a tile layout in full).
    let stored = saved_feature_map(&file).map_err(|e| e.to_string())?;
    let features = match RocketTiles::from_name(&stored) {
        Some(t) => RocketFeatures::Tiles(t.map_err(|e| format!("{}: {e}", file.display()))?),
        None => ["thesis", "quadratic"]
            .into_iter()
            .map(|n| rocket_features(n, &vp))
            .collect::<Result<Vec<_>, _>>()?
            .into_iter()
            .find(|f| f.name() == stored)
            .ok_or_else(|| {
                format!("{}: feature map {stored:?} is not one of the rocket's", file.display())
            })?,
    };
    let q = QLearner::load(features, &file).map_err(|e| e.to_string())?;
    let q = Arc::new(q);
    Ok(ExternalController {
        name: "qlearn".into(),
        build: Arc::new(move |_cfg| {
            let mut q = (*q).clone();
            // A decision holds its action for action_repeat steps, as in training (one controller
            // per case, so the count starts with the episode).
            let (repeat, mut held, mut i) = (q.action_repeat(), 0, 0);
            Ok(Box::new(FnController::new("qlearn", move |obs: &[f64; 8]| {
                if held == 0 {
                    i = q.greedy(obs);
                }
                held = (held + 1) % repeat;
                let a = q.actions().get(i);
                [a[0], a[1], a[2]]
            })))
        }),
    })
}

/// The shipped Q-learning policy: `crates/gnc-cli/policies/qlearn.json` of the source tree the
/// binary was built from (1.7 MB, read at run time; how it was trained is in
/// `policies/README.md`).
pub fn shipped_qlearn() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("policies/qlearn.json")
}

/// The TD3 policy shipped in the binary (`crates/gnc-cli/policies/td3.json`; how it was
/// trained is in `policies/README.md`).
pub const SHIPPED_TD3: &str = include_str!("../policies/td3.json");

/// A saved DDPG or TD3 policy (`DIR/<algo>.json` or the file itself; without a path, the
/// shipped one) as an external controller of `gnc eval`.
///
/// # Errors
/// The file cannot be read, is not a policy file, or does not fit the rocket (8 observations,
/// 3 actions); no path for a kind that ships no policy.
pub fn actor_controller(path: Option<&Path>, algo: &'static str) -> Result<ExternalController, String> {
    match (path, algo) {
        (Some(path), _) => {
            let file = policy_file(path, algo);
            let pol = gnc_rl::td3::BoxPolicy::load(&file).map_err(|e| e.to_string())?;
            actor_from(pol, algo, &file.display().to_string())
        }
        (None, "td3") => {
            let pol = gnc_rl::td3::BoxPolicy::from_json(SHIPPED_TD3)
                .map_err(|e| format!("shipped td3 policy: {e}"))?;
            actor_from(pol, algo, "the shipped td3 policy")
        }
        (None, _) => Err(format!(
            "--controller {algo} needs --policy PATH (no {algo} policy is shipped; see gnc train)"
        )),
    }
}

/// The external controller of a policy read from `source`.
fn actor_from(
    pol: gnc_rl::td3::BoxPolicy,
    algo: &'static str,
    source: &str,
) -> Result<ExternalController, String> {
    if pol.policy.actor.input() != 8 || pol.policy.actor.output() != 3 {
        return Err(format!(
            "{source}: the actor maps {} inputs to {} outputs; the rocket's thesis observation has 8 and its action 3",
            pol.policy.actor.input(),
            pol.policy.actor.output()
        ));
    }
    let pol = Arc::new(pol);
    Ok(ExternalController {
        name: algo.into(),
        build: Arc::new(move |_cfg| {
            let mut p = (*pol).clone();
            // Held for `action_repeat` steps as in training (a fresh controller per case).
            let (mut u, mut k) = ([0.0; 3], 0u64);
            Ok(Box::new(FnController::new(algo, move |obs: &[f64; 8]| {
                if k % u64::from(p.action_repeat) == 0 {
                    p.act(obs, &mut u);
                }
                k += 1;
                u
            })))
        }),
    })
}
