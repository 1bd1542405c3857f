//! Tabular IRL learners, one file each, one shape for all: a [`Learner`] takes the problem
//! (an [`Mdp`] with features f_s) and demonstrations and returns a [`Fitted`] linear reward
//! r_θ(s) = θᵀ f_s with a [`FitLog`] saying how it went and why it stopped.
//!
//! - [`maxent`]: MaxEnt IRL (Ziebart 2008) as the lecture gives it — backward recursion for Z,
//!   local policy π0 · Z_sa / Z_s, forward expected features under the true dynamics.
//! - [`mce`]: maximum causal entropy IRL (Ziebart 2010), the consistent version.
//! - [`projection`], [`max_margin`]: apprenticeship learning (Abbeel & Ng 2004).
//!
//! Feature counts. The likelihood learners (maxent, mce) model a trajectory's features as the
//! lecture does, f_ξ = Σ_{t=0}^{H} γ^t f(s_t), final state included ([`FinalState::Rewarded`]:
//! the planner's V_H = r). So μ_D counts every observed state, as `Dcum` does, and at the
//! optimum the policy's whole Dcum matches the demonstrations', D_H included. With
//! [`FinalState::Unrewarded`] (imitation's planner, Q_{H−1} = r) they count s_0 .. s_{H−1}
//! only: the final state is then not influenced by any state reward (the last action is
//! uniform), and D_H is predicted, not fitted. Either way the gradient is exact. The
//! apprenticeship learners count the acting states, as their hard planner collects reward.
//! Infinite horizon: Σ_t γ^t over all steps.
//!
//! One-hot features mean a tabular reward θ ∈ R^S; no S×S matrix is ever built.

pub mod kernel;
pub mod max_margin;
pub mod maxent;
pub mod mce;
pub mod optim;
pub mod projection;
pub mod psi;

use ndarray::{Array1, ArrayView1};

use crate::demos::Trajectories;
use crate::error::{Error, Result};
use crate::mdp::{Features, Mdp};
use crate::plan::FinalState;
use crate::progress::Progress;

pub use optim::{Eval, OptimConfig, Optimizer, Record, Stop};

/// Which initial state distribution the learners plan from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum InitDist {
    /// The MDP's `initial_state_dist` (default).
    #[default]
    Mdp,
    /// The demonstrations' empirical first-state distribution.
    Demos,
}

/// A learned linear reward.
#[derive(Clone, Debug)]
pub struct Fitted {
    /// r(s) = θᵀ f_s, (S,).
    pub reward: Array1<f64>,
    /// θ, (d,).
    pub theta: Array1<f64>,
    /// How the fit went.
    pub log: FitLog,
}

/// The training log.
#[derive(Clone, Debug)]
pub struct FitLog {
    /// Which learner.
    pub algo: &'static str,
    /// Why it stopped.
    pub stop: Stop,
    /// Whether feature matching was reached: relative residual ≤ the tolerance.
    pub matched: bool,
    /// Final relative residual max|μ_D − μ_π| / max|μ_D|.
    pub residual: f64,
    /// One record per iteration (round).
    pub curve: Vec<Record>,
    /// Objective evaluations (planner calls).
    pub evaluations: usize,
    /// Mixture weights of the policies found (projection, max-margin).
    pub mixture: Option<Vec<f64>>,
    /// Warnings already sent to `Progress::warn`.
    pub warnings: Vec<String>,
    /// The model's convention for the final state (plan with it to reproduce the fit).
    pub final_state: FinalState,
    /// The L2 weight in force (the likelihood learners).
    pub l2: Option<f64>,
    /// When the weight was chosen by cross-validation: each candidate as
    /// [`mce::select_l2`] scored it.
    pub l2_selection: Option<Vec<mce::L2Candidate>>,
}

/// One shape for every tabular learner.
pub trait Learner {
    /// The algorithm's name (as on the command line).
    fn name(&self) -> &'static str;
    /// Learn a reward from demonstrations on `mdp` (whose `horizon` / `discount` apply).
    fn fit(&self, mdp: &Mdp, demos: &Trajectories, progress: &dyn Progress) -> Result<Fitted>;
}

/// The feature expectations the learners aim at, and the planning setup.
#[derive(Clone, Debug)]
pub struct Target {
    /// μ_D, (d,): mean Σ_t γ^t f(s_t) over the demonstrations' rewarded states.
    pub mu: Array1<f64>,
    /// The initial distribution planned from.
    pub initial: Array1<f64>,
    /// H, or None for an infinite horizon (γ < 1).
    pub horizon: Option<usize>,
    /// γ.
    pub discount: f64,
    /// Whether s_H's features count (finite horizon).
    pub final_state: FinalState,
}

impl Target {
    /// Validate the demonstrations against `mdp` and compute μ_D over the acting states.
    pub fn new(mdp: &Mdp, demos: &Trajectories, init: InitDist) -> Result<Self> {
        Target::with_final_state(mdp, demos, init, FinalState::Unrewarded)
    }

    /// [`Target::new`], with s_H's features counted when `final_state` is rewarded (and the
    /// horizon finite).
    pub fn with_final_state(
        mdp: &Mdp,
        demos: &Trajectories,
        init: InitDist,
        final_state: FinalState,
    ) -> Result<Self> {
        Target::with_features(mdp, &mdp.features, demos, init, final_state)
    }

    /// [`Target::with_final_state`] with μ_D over `features` instead of the MDP's (the ψ
    /// family's per-state rewards: one-hot, μ_D = ρ_T).
    pub fn with_features(
        mdp: &Mdp,
        features: &Features,
        demos: &Trajectories,
        init: InitDist,
        final_state: FinalState,
    ) -> Result<Self> {
        let gamma = mdp.discount;
        if mdp.horizon.is_none() && (gamma.is_nan() || gamma >= 1.0) {
            return Err(Error::invalid(
                "the MDP has no horizon and discount 1: give a finite horizon (--horizon) or a discount below 1 (--discount)",
            ));
        }
        if let Some(h) = mdp.horizon {
            // The fused kernel keeps π_t (S·A, or one per transition entry) for every step.
            let per_step = (mdp.n_states() as u128 * mdp.n_actions() as u128)
                .max(mdp.transitions.nnz() as u128);
            crate::mem::ensure_fits(
                crate::mem::f64_bytes(h as u128 * per_step),
                &format!(
                    "horizon {h} with {} states and {} actions",
                    mdp.n_states(),
                    mdp.n_actions()
                ),
            )?;
        }
        demos.validate_tabular(mdp, mdp.horizon)?;
        let final_state = match mdp.horizon {
            Some(_) => final_state,
            None => FinalState::Unrewarded,
        };
        let acting_only = final_state == FinalState::Unrewarded;
        let occ = demos
            .occupancy(mdp.n_states(), gamma, acting_only)
            .ok_or_else(|| {
                Error::invalid(format!("{}: expected tabular states", demos.source()))
            })?;
        let initial = match init {
            InitDist::Mdp => mdp.initial.clone(),
            InitDist::Demos => demos.initial_distribution(mdp.n_states()).ok_or_else(|| {
                Error::invalid(format!("{}: expected tabular states", demos.source()))
            })?,
        };
        Ok(Target {
            mu: feature_counts(features, occ.view()),
            initial,
            horizon: mdp.horizon,
            discount: gamma,
            final_state,
        })
    }

    /// max|μ_D|, the unit of the stopping tolerance.
    pub fn scale(&self) -> f64 {
        self.mu.iter().fold(0.0, |m, v| m.max(v.abs()))
    }
}

/// The standard error of μ_D, feature by feature: the spread of the per-trajectory counts
/// f_ξ = Σ_t γ^t f(s_t) (over the rewarded states, as [`Target`] counts them) over √N, and at
/// least what one trajectory can move μ_D by (the feature's range over the states times the
/// longest trajectory's Σ_t γ^t, over N): a feature the demonstrations barely vary (nearly
/// always on, or never seen) is known no better than one trajectory's influence.
pub fn feature_count_se(
    features: &Features,
    demos: &Trajectories,
    gamma: f64,
    acting_only: bool,
) -> Result<Array1<f64>> {
    let d = features.dim();
    let n = demos.n_traj().max(1) as f64;
    let (mut sum, mut sq) = (Array1::<f64>::zeros(d), Array1::<f64>::zeros(d));
    let mut c = Array1::<f64>::zeros(d);
    let mut touched: Vec<usize> = Vec::new();
    let mut longest = 0.0f64;
    for i in 0..demos.n_traj() {
        let visits = demos.visits(i, gamma, acting_only).ok_or_else(|| {
            Error::invalid(format!("{}: expected tabular states", demos.source()))
        })?;
        let mut reach = 0.0;
        match features {
            Features::OneHot(_) => {
                for (x, w) in visits {
                    if c[x] == 0.0 {
                        touched.push(x);
                    }
                    c[x] += w;
                    reach += w;
                }
                for &x in &touched {
                    sum[x] += c[x];
                    sq[x] += c[x] * c[x];
                    c[x] = 0.0;
                }
                touched.clear();
            }
            Features::Dense(f) => {
                c.fill(0.0);
                for (x, w) in visits {
                    c.scaled_add(w, &f.row(x));
                    reach += w;
                }
                sum += &c;
                sq += &c.mapv(|v| v * v);
            }
        }
        longest = longest.max(reach);
    }
    let range = |j: usize| match features {
        Features::OneHot(_) => 1.0,
        Features::Dense(f) => {
            let (lo, hi) = f
                .column(j)
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                    (lo.min(v), hi.max(v))
                });
            (hi - lo).max(0.0)
        }
    };
    Ok(Array1::from_shape_fn(d, |j| {
        let mean = sum[j] / n;
        let var = ((sq[j] / n - mean * mean) * n / (n - 1.0).max(1.0)).max(0.0);
        (var / n).sqrt().max(range(j) * longest / n)
    }))
}

/// Fᵀ d: the feature counts of a state occupancy d (S,) → (d,).
pub fn feature_counts(features: &Features, occupancy: ArrayView1<f64>) -> Array1<f64> {
    match features {
        Features::OneHot(_) => occupancy.to_owned(),
        Features::Dense(f) => f.t().dot(&occupancy),
    }
}

/// F θ: the reward of θ (d,) → (S,).
pub fn reward_of(features: &Features, theta: ArrayView1<f64>) -> Array1<f64> {
    match features {
        Features::OneHot(_) => theta.to_owned(),
        Features::Dense(f) => f.dot(&theta),
    }
}

/// Finish a likelihood fit: turn an optimum into a [`Fitted`], warn when feature matching was
/// not reached (and say why when we can tell).
pub(crate) fn finish(
    algo: &'static str,
    mdp: &Mdp,
    target: &Target,
    o: optim::Optimum,
    cfg: &OptimConfig,
    progress: &dyn Progress,
) -> Fitted {
    let theta = Array1::from(o.theta);
    let reward = reward_of(&mdp.features, theta.view());
    let penalised = cfg.l1 > 0.0 || cfg.l2 > 0.0;
    let matched = o.residual <= cfg.tol;
    let mut warnings = Vec::new();
    if !matched && !penalised {
        let why = match &o.stop {
            Stop::ThetaBound => format!(
                "‖θ‖∞ reached the bound {} — the likelihood has no maximiser in reach (near-deterministic demonstrations, or no fixed point of the approximate gradient); θ is the iterate that matched the features best",
                cfg.theta_bound
            ),
            s => format!("stopped: {s}"),
        };
        let w = format!(
            "{algo}: feature matching not reached (relative residual {:.3e} > tol {:.1e}); {why}",
            o.residual, cfg.tol
        );
        progress.warn(&w);
        warnings.push(w);
    }
    Fitted {
        reward,
        theta,
        log: FitLog {
            algo,
            stop: o.stop,
            matched,
            residual: o.residual,
            curve: o.curve,
            evaluations: o.evaluations,
            mixture: None,
            warnings,
            final_state: target.final_state,
            l2: Some(cfg.l2),
            l2_selection: None,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demos::{Actions, Observations};
    use ndarray::array;

    /// `copies` copies of each trajectory (three states each) over three states.
    fn demos(trajs: &[[usize; 3]], copies: usize) -> Trajectories {
        let all: Vec<[usize; 3]> = (0..copies).flat_map(|_| trajs.iter().copied()).collect();
        Trajectories::new(
            Observations::States(all.iter().flatten().copied().collect()),
            Actions::Discrete(vec![0; 2 * all.len()]),
            &vec![2; all.len()],
            vec![false; all.len()],
            None,
        )
        .unwrap()
    }

    /// The sample standard error of per-trajectory counts.
    fn se_of(c: &[f64]) -> f64 {
        let n = c.len() as f64;
        let mean = c.iter().sum::<f64>() / n;
        (c.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt()
    }

    #[test]
    fn feature_count_se_by_hand() {
        // γ = 0.5, every state rewarded: a trajectory's count of s is Σ_t 0.5^t [s_t = s].
        let d = demos(&[[0, 0, 0], [1, 1, 1], [2, 2, 2], [0, 1, 2]], 3);
        let se = feature_count_se(&Features::OneHot(3), &d, 0.5, false).unwrap();
        let c0: Vec<f64> = [1.75, 0.0, 0.0, 1.0].repeat(3);
        assert!((se[0] - se_of(&c0)).abs() < 1e-12, "{se}");
        assert!(se[0] > 1.75 / 12.0);
        // Dense features: the same counts through F; a constant column has se 0.
        let f = array![[1.0, 2.0], [0.0, 2.0], [0.0, 2.0]];
        let se_d = feature_count_se(&Features::Dense(f.clone()), &d, 0.5, false).unwrap();
        assert!((se_d[0] - se[0]).abs() < 1e-12 && se_d[1] == 0.0, "{se_d}");
        // Acting states only (s_0, s_1): state 0's counts 1.5, 0, 0, 1.
        let se_a = feature_count_se(&Features::OneHot(3), &d, 0.5, true).unwrap();
        assert!((se_a[0] - se_of(&[1.5, 0.0, 0.0, 1.0].repeat(3))).abs() < 1e-12);
        // A feature the demonstrations never vary: its floor is one trajectory's reach,
        // range 1 × (1 + 0.5 + 0.25) over N = 4 (state 0 is never visited).
        let d = demos(&[[1, 1, 1], [2, 2, 2]], 2);
        let se = feature_count_se(&Features::Dense(f), &d, 0.5, false).unwrap();
        assert!((se[0] - 1.75 / 4.0).abs() < 1e-12 && se[1] == 0.0, "{se}");
    }
}
