//! What a policy outputs: discrete actions or a box.

/// What the policy outputs.
#[derive(Clone, Debug, PartialEq)]
pub enum ActionSpace {
    /// `n` discrete actions; the network gives `n` logits.
    Discrete(usize),
    /// A box; the network gives the mean. Bounds are used to clip deterministic actions and
    /// actions sent to the environment (±inf for unbounded).
    Continuous {
        /// Lower bound per dimension.
        low: Vec<f64>,
        /// Upper bound per dimension.
        high: Vec<f64>,
    },
}

impl ActionSpace {
    /// Width of an action row: 1 for discrete, the box dimension for continuous.
    pub fn act_dim(&self) -> usize {
        match self {
            ActionSpace::Discrete(_) => 1,
            ActionSpace::Continuous { low, .. } => low.len(),
        }
    }
    /// Width of the network output: number of actions (logits) or box dimension (mean).
    pub fn n_outputs(&self) -> usize {
        match self {
            ActionSpace::Discrete(n) => *n,
            ActionSpace::Continuous { low, .. } => low.len(),
        }
    }
    /// Number of discrete actions, `None` for a box (as `irl_gym::Space::n`).
    pub fn n(&self) -> Option<usize> {
        match self {
            ActionSpace::Discrete(n) => Some(*n),
            ActionSpace::Continuous { .. } => None,
        }
    }
    /// Whether this is a discrete space.
    pub fn is_discrete(&self) -> bool {
        matches!(self, ActionSpace::Discrete(_))
    }
    /// Clip each row of `acts` to the box (no-op for discrete): what the environment executes.
    pub fn clip(&self, mut acts: ndarray::ArrayViewMut2<'_, f64>) {
        if let ActionSpace::Continuous { low, high } = self {
            for mut row in acts.rows_mut() {
                for j in 0..row.len() {
                    row[j] = row[j].max(low[j]).min(high[j]);
                }
            }
        }
    }
}
