//! The slippery N×N gridworld, the first benchmark of most IRL papers (Ng & Russell 2000,
//! Ziebart et al. 2008, imitation's and irl-maxent's test worlds).
//!
//! Actions: the four compass moves (right, down, left, up), plus "stay" when `n_actions` is 5.
//! Slip: with probability 1 − slip the intended move happens; with probability slip a move
//! drawn uniformly from all the actions (the four moves, and stay with 5 actions — the
//! intended one included) happens instead. A move off the grid leaves the agent in place, so
//! P(s | s, a) collects every blocked move. Rows are built one state at a time with no S×S
//! anything: O(S·A) time and memory.
//!
//! Rewards: [`GridReward::Goal`] is 1 in the bottom-right corner and 0 elsewhere;
//! [`GridReward::Corners`] adds goals worth 0.5 in the top-right and bottom-left corners
//! (several goals, far from the start corner (0, 0)); [`GridReward::Random`] is linear in the
//! features, r = F θ with θ ~ N(0, I) (with one-hot features: r(s) ~ N(0, 1) independently),
//! so a linear learner can represent it exactly.
//!
//! Features: one-hot (tabular; never materialised), coordinates (x, y) / (N − 1) in [0, 1],
//! or d random values per state (Gaussian or uniform).

use ndarray::{Array1, Array2};

use super::{
    FeatureDist, Initial, MAX_FEATURE_VALUES, check_discount, check_range, gaussian_vector,
    grid_step, initial_distribution, random_features, stream, stream_rng,
};
use crate::error::{Error, Result};
use crate::mdp::{Features, Mdp, Transitions};

/// The largest grid state count we build (N ≤ 16384): beyond it the arrays alone exceed tens
/// of GB.
pub const MAX_GRID_STATES: usize = 1 << 28;

/// Reward layout of a gridworld.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum GridReward {
    /// 1 in the bottom-right corner (x = y = N − 1), 0 elsewhere.
    #[default]
    Goal,
    /// 1 in the bottom-right corner, 0.5 in the top-right and bottom-left corners.
    Corners,
    /// Linear in the features with standard normal weights.
    Random,
}

/// State features of a gridworld.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum GridFeatures {
    /// Tabular: f_s = e_s.
    #[default]
    OneHot,
    /// f_s = (x, y) / (N − 1).
    Coords,
    /// `dim` i.i.d. random values per state.
    Random {
        /// d, the number of features per state.
        dim: usize,
        /// The distribution of each value.
        dist: FeatureDist,
    },
}

/// Settings of [`gridworld`].
#[derive(Clone, Debug, PartialEq)]
pub struct GridworldConfig {
    /// Grid side N (S = N² states).
    pub size: usize,
    /// 4 (compass moves) or 5 (plus stay).
    pub n_actions: usize,
    /// Probability that a uniformly random action replaces the intended one.
    pub slip: f64,
    /// The true reward r.
    pub reward: GridReward,
    /// State features f_s.
    pub features: GridFeatures,
    /// Initial state distribution D_0.
    pub initial: Initial,
    /// Finite horizon H (number of actions), or `None` for an infinite horizon (γ < 1).
    pub horizon: Option<usize>,
    /// Discount γ in (0, 1].
    pub discount: f64,
    /// Seed of the world's random streams ([`super::stream_rng`]).
    pub seed: u64,
}

impl Default for GridworldConfig {
    fn default() -> Self {
        GridworldConfig {
            size: 8,
            n_actions: 4,
            slip: 0.0,
            reward: GridReward::Goal,
            features: GridFeatures::OneHot,
            initial: Initial::Uniform,
            horizon: None,
            discount: 1.0,
            seed: 0,
        }
    }
}

impl GridworldConfig {
    /// Every setting in range, or an [`Error::Invalid`] naming the first bad one.
    pub fn check(&self) -> Result<()> {
        let n = self.size;
        if n == 0 {
            return Err(Error::invalid(
                "size = 0: a grid needs at least 1 cell per side",
            ));
        }
        if n.checked_mul(n).is_none_or(|s| s > MAX_GRID_STATES) {
            return Err(Error::invalid(format!(
                "size = {n}: at most {MAX_GRID_STATES} states (N ≤ 16384) are supported"
            )));
        }
        if !(self.n_actions == 4 || self.n_actions == 5) {
            return Err(Error::invalid(format!(
                "actions = {}: expected 4 (compass moves) or 5 (plus stay)",
                self.n_actions
            )));
        }
        check_range("slip", self.slip, 0.0, 1.0)?;
        check_discount(self.discount)?;
        if self.horizon == Some(0) {
            return Err(Error::invalid("horizon = 0: expected at least 1 step"));
        }
        if let GridFeatures::Random { dim, .. } = self.features {
            check_feature_dim(n * n, dim)?;
        }
        Ok(())
    }
}

pub(crate) fn check_feature_dim(n_states: usize, dim: usize) -> Result<()> {
    if dim == 0 {
        return Err(Error::invalid(
            "n-features = 0: random features need a dimension d ≥ 1",
        ));
    }
    if n_states
        .checked_mul(dim)
        .is_none_or(|v| v > MAX_FEATURE_VALUES)
    {
        return Err(Error::invalid(format!(
            "n-features = {dim}: S × d = {n_states} × {dim} feature values exceed the limit of {MAX_FEATURE_VALUES}"
        )));
    }
    Ok(())
}

/// One transition row of the slippery grid: the (s', P(s' | s, a)) pairs (duplicates allowed,
/// they add up).
#[inline]
pub fn gridworld_row(
    n: usize,
    n_actions: usize,
    slip: f64,
    s: usize,
    a: usize,
    out: &mut Vec<(u32, f64)>,
) {
    out.push((grid_step(n, s, a) as u32, 1.0 - slip));
    if slip > 0.0 {
        let q = slip / n_actions as f64;
        for m in 0..n_actions {
            out.push((grid_step(n, s, m) as u32, q));
        }
    }
}

/// The transitions of the slippery N×N grid.
pub fn gridworld_transitions(n: usize, n_actions: usize, slip: f64) -> Result<Transitions> {
    Transitions::from_rows(n * n, n_actions, |s, a, out| {
        gridworld_row(n, n_actions, slip, s, a, out)
    })
}

/// Coordinate features (x, y) / (N − 1) (0 for a 1×1 grid).
pub fn coordinate_features(n: usize) -> Array2<f64> {
    let scale = if n > 1 { 1.0 / (n - 1) as f64 } else { 0.0 };
    Array2::from_shape_fn((n * n, 2), |(s, j)| {
        let c = if j == 0 { s % n } else { s / n };
        c as f64 * scale
    })
}

/// Build the gridworld of `cfg`.
pub fn gridworld(cfg: &GridworldConfig) -> Result<Mdp> {
    cfg.check()?;
    let n = cfg.size;
    let s_count = n * n;
    let transitions = gridworld_transitions(n, cfg.n_actions, cfg.slip)?;
    let features = match cfg.features {
        GridFeatures::OneHot => Features::OneHot(s_count),
        GridFeatures::Coords => Features::Dense(coordinate_features(n)),
        GridFeatures::Random { dim, dist } => {
            Features::Dense(random_features(s_count, dim, dist, cfg.seed))
        }
    };
    let reward = match cfg.reward {
        GridReward::Goal => {
            let mut r = Array1::zeros(s_count);
            r[s_count - 1] = 1.0;
            r
        }
        GridReward::Corners => {
            let mut r = Array1::zeros(s_count);
            r[n - 1] = 0.5;
            r[(n - 1) * n] = 0.5;
            r[s_count - 1] = 1.0;
            r
        }
        GridReward::Random => linear_random_reward(&features, cfg.seed),
    };
    Ok(Mdp {
        transitions,
        features,
        initial: initial_distribution(cfg.initial, s_count, cfg.seed),
        reward: Some(reward),
        horizon: cfg.horizon,
        discount: cfg.discount,
    })
}

/// r = F θ with θ ~ N(0, I); with one-hot features that is r(s) ~ N(0, 1) independently.
pub(crate) fn linear_random_reward(features: &Features, seed: u64) -> Array1<f64> {
    let mut rng = stream_rng(seed, stream::REWARD);
    match features {
        Features::OneHot(n) => gaussian_vector(&mut rng, *n),
        Features::Dense(f) => {
            let theta = gaussian_vector(&mut rng, f.ncols());
            f.dot(&theta)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row_of(t: &Transitions, s: usize, a: usize) -> Vec<(u32, f64)> {
        let (next, prob) = t.row(s, a);
        next.iter().copied().zip(prob.iter().copied()).collect()
    }

    fn p(t: &Transitions, s: usize, a: usize, to: u32) -> f64 {
        row_of(t, s, a)
            .into_iter()
            .find(|&(j, _)| j == to)
            .map_or(0.0, |(_, p)| p)
    }

    #[test]
    fn deterministic_grid_is_a_permutation_of_moves() {
        let t = gridworld_transitions(3, 4, 0.0).unwrap();
        assert_eq!(row_of(&t, 4, 0), vec![(5, 1.0)]);
        assert_eq!(row_of(&t, 0, 3), vec![(0, 1.0)]);
        assert_eq!(t.nnz(), 9 * 4);
    }

    #[test]
    fn coords_features_span_unit_square() {
        let f = coordinate_features(3);
        assert_eq!(f.row(0).to_vec(), vec![0.0, 0.0]);
        assert_eq!(f.row(5).to_vec(), vec![1.0, 0.5]); // x = 2, y = 1
        assert_eq!(f.row(8).to_vec(), vec![1.0, 1.0]);
        assert_eq!(coordinate_features(1).row(0).to_vec(), vec![0.0, 0.0]);
    }

    #[test]
    fn slip_one_is_uniform_over_moves() {
        let t = gridworld_transitions(3, 5, 1.0).unwrap();
        // centre: each of the 5 actions lands on a distinct cell with 1/5
        for to in [1u32, 3, 4, 5, 7] {
            assert!((p(&t, 4, 0, to) - 0.2).abs() < 1e-15);
        }
    }
}
