//! Feature maps φ(s, a) for linear function approximation, and discretised action sets.
//!
//! A [`FeatureMap`] writes φ(s, a) for an observation s and the index of an action in an
//! [`ActionSet`]. Generic ones: [`StateActionOneHot`] (the observation and a bias, one copy per
//! action: a separate linear Q per action), [`QuadraticActionFeatures`], [`TileCoding`] (offset
//! tilings over chosen observation components, one weight per tile and action: sparse binary
//! features) and [`FnFeatures`] (any function, e.g. a vehicle's hand-made features, wired in by
//! the crate that knows the vehicle).
//!
//! A map with few nonzero features says so ([`FeatureMap::is_sparse`]) and lists them for every
//! action at once ([`FeatureMap::sparse_features`]); a learner then costs O(nonzeros) per action
//! instead of O(dim).

use gnc::config::{InvalidField, check};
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

/// The nonzero features of φ(s, a) for every action of a set: for action i, (index, value) pairs
/// with distinct indices in increasing order ([`FeatureMap::sparse_features`] fills it).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SparseFeatures {
    entries: Vec<(usize, f64)>,
    // ends[i]: one past action i's last entry.
    ends: Vec<usize>,
}

impl SparseFeatures {
    /// An empty list.
    pub fn new() -> Self {
        Self::default()
    }

    /// Forget every action's entries (the storage is kept).
    pub fn clear(&mut self) {
        self.entries.clear();
        self.ends.clear();
    }

    /// Add feature `index` with `value` to the action being written (the one after the last
    /// [`SparseFeatures::end_action`]).
    pub fn push(&mut self, index: usize, value: f64) {
        self.entries.push((index, value));
    }

    /// Close the action being written: the next push starts the next action.
    pub fn end_action(&mut self) {
        self.ends.push(self.entries.len());
    }

    /// Number of closed actions.
    pub fn n_actions(&self) -> usize {
        self.ends.len()
    }

    /// The (index, value) pairs of action `i` (panics if `i` is not closed).
    pub fn action(&self, i: usize) -> &[(usize, f64)] {
        let start = if i == 0 { 0 } else { self.ends[i - 1] };
        &self.entries[start..self.ends[i]]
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
    /// Whether a learner should evaluate this map through [`FeatureMap::sparse_features`]: true
    /// for maps with few nonzero features out of many (default false: the dense path).
    fn is_sparse(&self) -> bool {
        false
    }
    /// The nonzero features of φ(obs, a) for every action of `actions`, in order, into `out`
    /// (cleared first); each action's indices distinct and increasing. Every action at once, so
    /// a map can share the work that does not depend on the action (e.g. finding the tiles).
    ///
    /// The default evaluates [`FeatureMap::features`] densely and keeps the nonzeros (one
    /// allocation per call): correct for any map, fast for none.
    fn sparse_features(&self, obs: &[f64], actions: &ActionSet, out: &mut SparseFeatures) {
        out.clear();
        let mut phi = vec![0.0; self.dim()];
        for (i, a) in actions.iter().enumerate() {
            self.features(obs, i, a, &mut phi);
            for (j, &p) in phi.iter().enumerate() {
                if p != 0.0 {
                    out.push(j, p);
                }
            }
            out.end_action();
        }
    }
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

/// A group of offset tilings over some observation components (Sutton & Barto, *Reinforcement
/// Learning*, 2nd ed., §9.5.4): each tiling is a grid of `tiles[i]` tiles across
/// [`low[i]`, `high[i]`] on component `dims[i]`, and tiling k of n is shifted by k/n of a tile
/// times the i-th odd number (1, 3, 5 …) on the group's i-th component — their asymmetric
/// offsets, which avoid the diagonal artefacts of uniform ones. A value outside
/// [`low`, `high`] is taken at the nearer edge (the edge tiles reach to infinity), a NaN at `low`.
///
/// Each tiling has one more tile per component than `tiles` (the shift uncovers one), so a
/// group has `tilings · Π(tiles[i] + 1)` tiles, of which exactly `tilings` are active at any
/// observation. The resolution of the group is a tile over `tilings` (the tilings together
/// tell positions 1/n of a tile apart); its generalisation reaches about one tile.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TileGroup {
    /// The observation components tiled (indices into the observation).
    pub dims: Vec<usize>,
    /// Lower edge of the tiled range per component (the observation's units).
    pub low: Vec<f64>,
    /// Upper edge of the tiled range per component (> `low`).
    pub high: Vec<f64>,
    /// Tiles across [`low`, `high`] per component (≥ 1).
    pub tiles: Vec<usize>,
    /// Number of offset tilings (≥ 1; a power of two at least 4× the number of components is
    /// Sutton & Barto's advice).
    pub tilings: usize,
}

impl TileGroup {
    /// Tiles of one tiling: Π(tiles[i] + 1).
    fn cells(&self) -> usize {
        self.tiles.iter().map(|t| t + 1).product()
    }

    fn validate(&self, g: usize) -> Result<(), InvalidField> {
        let n = self.dims.len();
        let key = |f: &str| format!("groups[{g}].{f}");
        check(n > 0, &key("dims"), "[]", "at least one component")?;
        for (f, len) in [("low", self.low.len()), ("high", self.high.len()), ("tiles", self.tiles.len())] {
            check(len == n, &key(f), len, &format!("{n} values (one per component of dims)"))?;
        }
        for i in 0..n {
            let (l, h) = (self.low[i], self.high[i]);
            let ok = l.is_finite() && h.is_finite() && l < h;
            check(ok, &key(&format!("high[{i}]")), h, &format!("a finite number > low[{i}] = {l}"))?;
            check(self.tiles[i] >= 1, &key(&format!("tiles[{i}]")), self.tiles[i], "at least 1")?;
        }
        check(self.tilings >= 1, &key("tilings"), self.tilings, "at least 1")?;
        // Sizes must not overflow (they index weights).
        let size = self.tiles.iter().try_fold(self.tilings, |p, t| p.checked_mul(t + 1));
        let tiles = format!("{:?}", self.tiles);
        check(size.is_some_and(|s| s <= 1 << 40), &key("tiles"), tiles, "a group of fewer than 2^40 tiles")
    }
}

/// Tile coding with one weight per tile and action: binary features, exactly one tile of every
/// tiling active, placed so that Q of action a reads only action a's weights (a separate
/// piecewise-constant Q per action, summed over the groups' tilings). dim = (number of tiles) ×
/// (number of actions).
///
/// The weight of tile t and action a is at index t · n_actions + a: the weights of one tile for
/// all actions are adjacent, so evaluating every action of a state reads a few cache lines per
/// active tile. The map is sparse ([`FeatureMap::is_sparse`]): with m active tiles, a learner's
/// Q of every action costs m · n_actions reads. Features are 1, so a TD step of α changes Q by
/// α·m·δ: choose α about 0.1/m to 0.5/m.
#[derive(Clone, Debug, PartialEq)]
pub struct TileCoding {
    groups: Vec<TileGroup>,
    n_actions: usize,
    // First tile of each group.
    starts: Vec<usize>,
    n_tiles: usize,
}

impl TileCoding {
    /// Tilings `groups` for `n_actions` actions.
    ///
    /// # Errors
    /// No group or no action, or a group with mismatched lengths, an empty or reversed range, no
    /// tile or no tiling.
    pub fn new(groups: Vec<TileGroup>, n_actions: usize) -> Result<Self, InvalidField> {
        check(!groups.is_empty(), "groups", "[]", "at least one tile group")?;
        check(n_actions >= 1, "n_actions", n_actions, "at least 1")?;
        let mut starts = Vec::with_capacity(groups.len());
        let mut n_tiles = 0usize;
        for (g, group) in groups.iter().enumerate() {
            group.validate(g)?;
            starts.push(n_tiles);
            n_tiles += group.tilings * group.cells();
        }
        check(
            n_tiles.checked_mul(n_actions).is_some(),
            "n_actions",
            n_actions,
            "fewer actions (dim overflows)",
        )?;
        Ok(Self { groups, n_actions, starts, n_tiles })
    }

    /// The groups.
    pub fn groups(&self) -> &[TileGroup] {
        &self.groups
    }

    /// Number of tiles (the weights per action).
    pub fn n_tiles(&self) -> usize {
        self.n_tiles
    }

    /// Number of active tiles at any observation (Σ tilings).
    pub fn n_active(&self) -> usize {
        self.groups.iter().map(|g| g.tilings).sum()
    }

    /// Call `f` with the active tile of every tiling of `obs`, group by group and tiling by
    /// tiling (so in increasing order, each in [0, n_tiles)).
    pub fn for_each_tile(&self, obs: &[f64], mut f: impl FnMut(usize)) {
        for (g, start) in self.groups.iter().zip(&self.starts) {
            let n = g.tilings as f64;
            let cells = g.cells();
            for k in 0..g.tilings {
                let (mut cell, mut stride) = (0, 1);
                for (i, &d) in g.dims.iter().enumerate() {
                    let (lo, hi, t) = (g.low[i], g.high[i], g.tiles[i]);
                    let v = obs[d];
                    let v = if v.is_nan() { lo } else { v.clamp(lo, hi) };
                    // Position in tiles, in [0, t]; the shift k·(2i + 1)/n modulo one tile.
                    let u = (v - lo) / (hi - lo) * t as f64;
                    let shift = ((k * (2 * i + 1)) as f64 / n).fract();
                    let c = ((u + shift).floor() as usize).min(t);
                    cell += c * stride;
                    stride *= t + 1;
                }
                f(start + k * cells + cell);
            }
        }
    }
}

impl FeatureMap for TileCoding {
    fn dim(&self) -> usize {
        self.n_tiles * self.n_actions
    }
    fn features(&self, obs: &[f64], index: usize, _a: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        self.for_each_tile(obs, |t| out[t * self.n_actions + index] = 1.0);
    }
    fn name(&self) -> String {
        let groups = serde_json::to_string(&self.groups).expect("tile groups serialise");
        format!("tiles:{}x{groups}", self.n_actions)
    }
    fn is_sparse(&self) -> bool {
        true
    }
    fn sparse_features(&self, obs: &[f64], actions: &ActionSet, out: &mut SparseFeatures) {
        assert_eq!(actions.len(), self.n_actions, "tile coding built for another number of actions");
        out.clear();
        // The tiles do not depend on the action: find them once (action 0's entries), then
        // shift them to each other action's weights.
        let na = self.n_actions;
        self.for_each_tile(obs, |t| out.push(t * na, 1.0));
        out.end_action();
        let m = out.entries.len();
        for i in 1..na {
            for e in 0..m {
                let j = out.entries[e].0 + i;
                out.push(j, 1.0);
            }
            out.end_action();
        }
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
