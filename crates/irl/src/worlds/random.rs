//! Random MDPs ("Garnets", Archibald et al. 1995; Bhatnagar et al. 2009): every (s, a) has
//! exactly b distinct successors drawn uniformly without replacement, with probabilities
//! drawn from a symmetric Dirichlet(α) — small α gives nearly deterministic rows, large α
//! nearly uniform ones. They have no geometry, so they test learners on structure that no
//! gridworld has.
//!
//! Features are one-hot or d i.i.d. random values per state (Gaussian or uniform); the reward
//! is linear in the features with standard normal weights (realisable by linear IRL) or an
//! independent N(0, 1) value per state.

use ndarray::Array1;
use rand::seq::index;

use super::gridworld::{check_feature_dim, linear_random_reward};
use super::{
    FeatureDist, Initial, check_discount, dirichlet_symmetric, gaussian_vector,
    initial_distribution, random_features, stream, stream_rng,
};
use crate::error::{Error, Result};
use crate::mdp::{Features, Mdp, Transitions};

/// The largest number of stored transitions (S·A·b) we build: 2³⁰ (about 12 GB in CSR).
pub const MAX_RANDOM_NNZ: usize = 1 << 30;

/// State features of a random MDP.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RandomFeatures {
    /// Tabular: f_s = e_s.
    OneHot,
    /// `dim` i.i.d. random values per state.
    Random {
        /// d, the number of features per state.
        dim: usize,
        /// The distribution of each value.
        dist: FeatureDist,
    },
}

/// The true reward of a random MDP.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RandomReward {
    /// r = F θ, θ ~ N(0, I) (per-state N(0, 1) with one-hot features).
    #[default]
    Linear,
    /// r(s) ~ N(0, 1) independently, whatever the features.
    State,
}

/// Settings of [`random_mdp`].
#[derive(Clone, Debug, PartialEq)]
pub struct RandomMdpConfig {
    /// Number of states S.
    pub n_states: usize,
    /// Number of actions A.
    pub n_actions: usize,
    /// Distinct successors per (s, a), 1 ≤ b ≤ S.
    pub branching: usize,
    /// Dirichlet concentration α > 0.
    pub alpha: f64,
    /// State features f_s.
    pub features: RandomFeatures,
    /// The true reward r.
    pub reward: RandomReward,
    /// Initial state distribution D_0.
    pub initial: Initial,
    /// Finite horizon H (number of actions), or `None` for an infinite horizon (γ < 1).
    pub horizon: Option<usize>,
    /// Discount γ in (0, 1].
    pub discount: f64,
    /// Seed of the world's random streams ([`super::stream_rng`]).
    pub seed: u64,
}

impl Default for RandomMdpConfig {
    fn default() -> Self {
        RandomMdpConfig {
            n_states: 100,
            n_actions: 4,
            branching: 5,
            alpha: 1.0,
            features: RandomFeatures::Random {
                dim: 8,
                dist: FeatureDist::Gaussian,
            },
            reward: RandomReward::Linear,
            initial: Initial::Uniform,
            horizon: None,
            discount: 1.0,
            seed: 0,
        }
    }
}

impl RandomMdpConfig {
    /// Every setting in range, or an [`Error::Invalid`] naming the first bad one.
    pub fn check(&self) -> Result<()> {
        let (s, a, b) = (self.n_states, self.n_actions, self.branching);
        if s == 0 {
            return Err(Error::invalid(
                "size = 0: a random MDP needs at least 1 state",
            ));
        }
        if s > u32::MAX as usize {
            return Err(Error::invalid(format!(
                "size = {s}: at most {} states are supported",
                u32::MAX
            )));
        }
        if a == 0 {
            return Err(Error::invalid("actions = 0: expected at least 1 action"));
        }
        if b == 0 || b > s {
            return Err(Error::invalid(format!(
                "branching = {b}: expected 1 ≤ b ≤ S = {s} (distinct successors per state-action pair)"
            )));
        }
        if s.checked_mul(a)
            .and_then(|v| v.checked_mul(b))
            .is_none_or(|v| v > MAX_RANDOM_NNZ)
        {
            return Err(Error::invalid(format!(
                "S × A × b = {s} × {a} × {b} transitions exceed the limit of {MAX_RANDOM_NNZ}"
            )));
        }
        if !(self.alpha.is_finite() && self.alpha > 0.0) {
            return Err(Error::invalid(format!(
                "alpha = {}: the Dirichlet concentration must be a positive number",
                self.alpha
            )));
        }
        check_discount(self.discount)?;
        if self.horizon == Some(0) {
            return Err(Error::invalid("horizon = 0: expected at least 1 step"));
        }
        if let RandomFeatures::Random { dim, .. } = self.features {
            check_feature_dim(s, dim)?;
        }
        Ok(())
    }
}

/// The random transitions: for each (s, a) in order, b distinct successors then their
/// Dirichlet(α) probabilities, all from stream `TRANSITIONS` of `seed`.
pub fn random_transitions(
    n_states: usize,
    n_actions: usize,
    branching: usize,
    alpha: f64,
    seed: u64,
) -> Result<Transitions> {
    let mut rng = stream_rng(seed, stream::TRANSITIONS);
    let mut probs = vec![0.0; branching];
    Transitions::from_rows(n_states, n_actions, |_, _, out| {
        let succ = index::sample(&mut rng, n_states, branching);
        dirichlet_symmetric(&mut rng, alpha, &mut probs);
        for (j, &p) in succ.iter().zip(&probs) {
            out.push((j as u32, p));
        }
    })
}

/// Build the random MDP of `cfg`.
pub fn random_mdp(cfg: &RandomMdpConfig) -> Result<Mdp> {
    cfg.check()?;
    let s = cfg.n_states;
    let transitions = random_transitions(s, cfg.n_actions, cfg.branching, cfg.alpha, cfg.seed)?;
    let features = match cfg.features {
        RandomFeatures::OneHot => Features::OneHot(s),
        RandomFeatures::Random { dim, dist } => {
            Features::Dense(random_features(s, dim, dist, cfg.seed))
        }
    };
    let reward: Array1<f64> = match cfg.reward {
        RandomReward::Linear => linear_random_reward(&features, cfg.seed),
        RandomReward::State => gaussian_vector(&mut stream_rng(cfg.seed, stream::REWARD), s),
    };
    Ok(Mdp {
        transitions,
        features,
        initial: initial_distribution(cfg.initial, s, cfg.seed),
        reward: Some(reward),
        horizon: cfg.horizon,
        discount: cfg.discount,
    })
}
