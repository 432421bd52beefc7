//! Feature maps φ(s, a) for linear function approximation, and discretised action sets.
//!
//! A [`FeatureMap`] writes φ(s, a) for an observation s and the index of an action in an
//! [`ActionSet`]. Two are generic: [`StateActionOneHot`] (the observation and a bias, one copy
//! per action: a separate linear Q per action) and [`FnFeatures`] (any function, e.g. a
//! vehicle's hand-made features, wired in by the crate that knows the vehicle).

use gnc::config::InvalidField;
use serde::{Deserialize, Serialize};

/// A finite set of actions, each a vector of the environment's action components.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActionSet {
    actions: Vec<Vec<f64>>,
}

impl ActionSet {
    /// The set of the given actions.
    ///
    /// # Errors
    /// No action, actions of different lengths, or a non-finite component.
    pub fn new(actions: Vec<Vec<f64>>) -> Result<Self, InvalidField> {
        let n = actions
            .first()
            .map(Vec::len)
            .ok_or_else(|| InvalidField::new("actions", "[]", "at least one action"))?;
        for (i, a) in actions.iter().enumerate() {
            if a.len() != n || a.iter().any(|v| !v.is_finite()) {
                return Err(InvalidField::new(
                    format!("actions[{i}]"),
                    format!("{a:?}"),
                    format!("{n} finite numbers"),
                ));
            }
        }
        Ok(Self { actions })
    }

    /// The Cartesian product of per-component levels, the first component varying slowest.
    ///
    /// # Errors
    /// An empty level list or a non-finite level.
    pub fn grid(levels: &[Vec<f64>]) -> Result<Self, InvalidField> {
        let mut out: Vec<Vec<f64>> = vec![vec![]];
        for (c, l) in levels.iter().enumerate() {
            if l.is_empty() {
                return Err(InvalidField::new(format!("levels[{c}]"), "[]", "at least one level"));
            }
            out = out.iter().flat_map(|p| l.iter().map(move |v| [p.as_slice(), &[*v]].concat())).collect();
        }
        Self::new(out)
    }

    /// Number of actions.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// Never true (a set has at least one action).
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// Action `i`.
    pub fn get(&self, i: usize) -> &[f64] {
        &self.actions[i]
    }

    /// All actions.
    pub fn iter(&self) -> impl Iterator<Item = &[f64]> {
        self.actions.iter().map(Vec::as_slice)
    }
}

/// φ(s, a): the features of observation `obs` and action `a` (index `index` in the action set).
pub trait FeatureMap {
    /// Number of features.
    fn dim(&self) -> usize;
    /// Write φ(obs, a) into `out` (`dim()` values).
    fn features(&self, obs: &[f64], index: usize, a: &[f64], out: &mut [f64]);
    /// A name stored with saved weights, so a file is not loaded with the wrong map.
    fn name(&self) -> String;
}

/// The observation and a bias, placed in the block of the chosen action (zeros elsewhere): one
/// independent linear Q per action, dim = (n_obs + 1) · n_actions.
#[derive(Clone, Debug, PartialEq)]
pub struct StateActionOneHot {
    n_obs: usize,
    n_actions: usize,
}

impl StateActionOneHot {
    /// For observations of `n_obs` values and `n_actions` actions.
    pub fn new(n_obs: usize, n_actions: usize) -> Self {
        Self { n_obs, n_actions }
    }
}

impl FeatureMap for StateActionOneHot {
    fn dim(&self) -> usize {
        (self.n_obs + 1) * self.n_actions
    }
    fn features(&self, obs: &[f64], index: usize, _a: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        let b = index * (self.n_obs + 1);
        out[b..b + self.n_obs].copy_from_slice(&obs[..self.n_obs]);
        out[b + self.n_obs] = 1.0;
    }
    fn name(&self) -> String {
        format!("state-action-one-hot:{}x{}", self.n_obs, self.n_actions)
    }
}

/// The products of a state basis [1, s₁ … sₙ] and an action basis [1, a₁ … a_m, a₁² … a_m²],
/// followed by the action-independent |s_i| and s_i²: dim = (n + 1)(2m + 1) + 2n. Q(s, a) =
/// Σ_j (c_j + w_jᵀ s) b_j(a) + v(s) is then quadratic in each action component with
/// coefficients affine in the state, so its maximiser over a fine enough grid is an affine state
/// feedback clipped to the bounds — the structure of an LQR law, learned; the |s|, s² terms let
/// the state-value part (costs in norms and absolute values) be fitted without bending the
/// action terms.
#[derive(Clone, Debug, PartialEq)]
pub struct QuadraticActionFeatures {
    n_obs: usize,
    n_act: usize,
}

impl QuadraticActionFeatures {
    /// For `n_obs` observation values and `n_act` action components.
    pub fn new(n_obs: usize, n_act: usize) -> Self {
        Self { n_obs, n_act }
    }
}

impl FeatureMap for QuadraticActionFeatures {
    fn dim(&self) -> usize {
        (self.n_obs + 1) * (2 * self.n_act + 1) + 2 * self.n_obs
    }
    fn features(&self, obs: &[f64], _index: usize, a: &[f64], out: &mut [f64]) {
        let nb = 2 * self.n_act + 1;
        let basis = |j: usize| match j {
            0 => 1.0,
            j if j <= self.n_act => a[j - 1],
            j => a[j - 1 - self.n_act] * a[j - 1 - self.n_act],
        };
        for j in 0..nb {
            let b = basis(j);
            out[j] = b;
            for (i, s) in obs[..self.n_obs].iter().enumerate() {
                out[(i + 1) * nb + j] = s * b;
            }
        }
        let v = (self.n_obs + 1) * nb;
        for (i, s) in obs[..self.n_obs].iter().enumerate() {
            out[v + i] = s.abs();
            out[v + self.n_obs + i] = s * s;
        }
    }
    fn name(&self) -> String {
        format!("quadratic-action-v:{}x{}", self.n_obs, self.n_act)
    }
}

/// Features from a function `f(obs, action, out)` of a fixed dimension.
#[derive(Clone)]
pub struct FnFeatures<F> {
    dim: usize,
    name: String,
    f: F,
}

impl<F: Fn(&[f64], &[f64], &mut [f64])> FnFeatures<F> {
    /// `dim` features computed by `f`, stored under `name`.
    pub fn new(name: impl Into<String>, dim: usize, f: F) -> Self {
        Self { dim, name: name.into(), f }
    }
}

impl<F: Fn(&[f64], &[f64], &mut [f64])> FeatureMap for FnFeatures<F> {
    fn dim(&self) -> usize {
        self.dim
    }
    fn features(&self, obs: &[f64], _index: usize, a: &[f64], out: &mut [f64]) {
        (self.f)(obs, a, out);
    }
    fn name(&self) -> String {
        self.name.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_is_the_cartesian_product() {
        let s = ActionSet::grid(&[vec![0.6, 0.8], vec![-1.0, 0.0, 1.0]]).unwrap();
        assert_eq!(s.len(), 6);
        assert_eq!(s.get(0), &[0.6, -1.0]);
        assert_eq!(s.get(5), &[0.8, 1.0]);
        assert!(ActionSet::grid(&[vec![]]).is_err());
        assert!(ActionSet::new(vec![vec![0.0], vec![0.0, 1.0]]).is_err());
        assert!(ActionSet::new(vec![vec![f64::NAN]]).is_err());
    }

    #[test]
    fn quadratic_action_products() {
        let m = QuadraticActionFeatures::new(1, 2);
        let mut out = vec![0.0; m.dim()];
        m.features(&[3.0], 0, &[0.5, -2.0], &mut out);
        assert_eq!(out, vec![1.0, 0.5, -2.0, 0.25, 4.0, 3.0, 1.5, -6.0, 0.75, 12.0, 3.0, 9.0]);
    }

    #[test]
    fn one_hot_blocks() {
        let m = StateActionOneHot::new(2, 3);
        let mut out = vec![9.0; m.dim()];
        m.features(&[0.5, -2.0], 1, &[], &mut out);
        assert_eq!(out, vec![0.0, 0.0, 0.0, 0.5, -2.0, 1.0, 0.0, 0.0, 0.0]);
    }
}
