//! The learned landing policies, wired between `gnc-rl` (which knows no rocket) and
//! `gnc-rocket` (which knows no learner): the rocket's Q-learning features as a `gnc-rl` feature
//! map, and a saved policy as an external controller for `gnc eval`.

use gnc_rl::features::{ActionSet, FeatureMap, QuadraticActionFeatures};
use gnc_rl::qlearn::{QLearner, saved_feature_map};
use gnc_rocket::eval::ExternalController;
use gnc_rocket::learning::{FnController, THESIS_Q_FEATURES, ThesisQFeatures, thesis_action_levels};
use gnc_rocket::params::VehicleParams;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The rocket's Q-learning feature maps as `gnc-rl` feature maps: the thesis's
/// ([`ThesisQFeatures`]) or products of the thesis observation with a quadratic action basis
/// ([`QuadraticActionFeatures`]).
#[derive(Clone, Debug, PartialEq)]
pub enum RocketFeatures {
    /// The thesis's 20 hand-made features.
    Thesis(ThesisQFeatures),
    /// [1, s] ⊗ [1, a, a²] over the 8 observation values and the 3 action components.
    Quadratic(QuadraticActionFeatures),
}

impl FeatureMap for RocketFeatures {
    fn dim(&self) -> usize {
        match self {
            Self::Thesis(_) => THESIS_Q_FEATURES,
            Self::Quadratic(q) => q.dim(),
        }
    }
    fn features(&self, obs: &[f64], index: usize, a: &[f64], out: &mut [f64]) {
        match self {
            Self::Thesis(f) => f.write(obs, a, out),
            Self::Quadratic(q) => q.features(obs, index, a, out),
        }
    }
    fn name(&self) -> String {
        match self {
            Self::Thesis(_) => format!("rocket-thesis-q:{THESIS_Q_FEATURES}"),
            Self::Quadratic(q) => q.name(),
        }
    }
}

/// The feature map `name` (`thesis` or `quadratic`) for the vehicle `vp`.
///
/// # Errors
/// Any other name.
pub fn rocket_features(name: &str, vp: &VehicleParams) -> Result<RocketFeatures, String> {
    match name {
        "thesis" => Ok(RocketFeatures::Thesis(ThesisQFeatures::new(vp))),
        "quadratic" => Ok(RocketFeatures::Quadratic(QuadraticActionFeatures::new(8, 3))),
        _ => Err(format!("--features: {name:?} is not one of thesis, quadratic")),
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
    // The file names the feature map it was trained with.
    let stored = saved_feature_map(&file).map_err(|e| e.to_string())?;
    let features = ["thesis", "quadratic"]
        .into_iter()
        .map(|n| rocket_features(n, &vp))
        .collect::<Result<Vec<_>, _>>()?
        .into_iter()
        .find(|f| f.name() == stored)
        .ok_or_else(|| format!("{}: feature map {stored:?} is not one of the rocket's", file.display()))?;
    let q = QLearner::load(features, &file).map_err(|e| e.to_string())?;
    let q = Arc::new(q);
    Ok(ExternalController {
        name: "qlearn".into(),
        build: Arc::new(move |_cfg| {
            let mut q = (*q).clone();
            Ok(Box::new(FnController::new("qlearn", move |obs: &[f64; 8]| {
                let i = q.greedy(obs);
                let a = q.actions().get(i);
                [a[0], a[1], a[2]]
            })))
        }),
    })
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
