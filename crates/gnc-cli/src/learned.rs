//! The learned landing policies, wired between `gnc-rl` (which knows no rocket) and
//! `gnc-rocket` (which knows no learner): the rocket's Q-learning features as a `gnc-rl` feature
//! map, and a saved policy as an external controller for `gnc eval`.

use gnc_rl::features::{ActionSet, FeatureMap};
use gnc_rl::qlearn::QLearner;
use gnc_rocket::eval::ExternalController;
use gnc_rocket::learning::{FnController, THESIS_Q_FEATURES, ThesisQFeatures, thesis_action_levels};
use gnc_rocket::params::VehicleParams;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The rocket's Q-learning features (the thesis's, [`ThesisQFeatures`]) as a `gnc-rl` feature
/// map.
#[derive(Clone, Debug, PartialEq)]
pub struct RocketFeatures(ThesisQFeatures);

impl FeatureMap for RocketFeatures {
    fn dim(&self) -> usize {
        THESIS_Q_FEATURES
    }
    fn features(&self, obs: &[f64], _index: usize, a: &[f64], out: &mut [f64]) {
        self.0.write(obs, a, out);
    }
    fn name(&self) -> String {
        format!("rocket-thesis-q:{THESIS_Q_FEATURES}")
    }
}

/// The thesis's Q-learning features of the vehicle `vp`.
pub fn rocket_features(vp: &VehicleParams) -> RocketFeatures {
    RocketFeatures(ThesisQFeatures::new(vp))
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
    let q = QLearner::load(rocket_features(&VehicleParams::default()), &file).map_err(|e| e.to_string())?;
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
