//! Apprenticeship learning by the projection method (Abbeel & Ng 2004, §3.1).
//!
//! Feature expectations μ(π) = E_π[Σ_{t<H} γ^t f(s_t)] (the same acting-state counts as the
//! likelihood learners). Starting from the policy π_0 greedy for r = 0 (action 0 everywhere),
//! each round:
//!
//! ```text
//! w_i = μ_E − μ̄_{i−1},   t_i = ‖w_i‖₂            (stop when t_i ≤ ε)
//! π_i = hard-optimal policy for r = F w_i,  μ_i = μ(π_i)
//! μ̄_i = μ̄_{i−1} + α (μ_i − μ̄_{i−1}),   α = (μ_i − μ̄_{i−1})ᵀ(μ_E − μ̄_{i−1}) / ‖μ_i − μ̄_{i−1}‖²
//! ```
//!
//! μ̄_i is a mixture of μ_0 .. μ_i; its weights are tracked and reported. The reward written is
//! θ = w_k of the round k whose policy π_k comes closest to the demonstrations,
//! min_k ‖μ_E − μ_k‖₂ (the hard-optimal policy of that reward is π_k).

use ndarray::Array1;

use super::optim::{Record, Stop};
use super::{FitLog, Fitted, InitDist, Learner, Target, feature_counts, reward_of};
use crate::demos::Trajectories;
use crate::error::Result;
use crate::mdp::Mdp;
use crate::plan::hard_value_iteration;
use crate::progress::Progress;

/// Settings of the projection method.
#[derive(Clone, Debug, PartialEq)]
pub struct ProjectionConfig {
    /// Most rounds (hard plannings).
    pub max_rounds: usize,
    /// Stop when ‖μ_E − μ̄‖₂ ≤ tol · ‖μ_E‖₂.
    pub tol: f64,
    /// Which initial distribution to plan from.
    pub init: InitDist,
}

impl Default for ProjectionConfig {
    fn default() -> Self {
        ProjectionConfig {
            max_rounds: 100,
            tol: 1e-3,
            init: InitDist::Mdp,
        }
    }
}

/// The projection method.
#[derive(Clone, Debug, Default)]
pub struct Projection {
    /// Its settings.
    pub config: ProjectionConfig,
}

pub(crate) fn norm2(x: &Array1<f64>) -> f64 {
    x.dot(x).sqrt()
}

/// The hard-optimal (greedy, ties to the lowest action) policy for `reward` and its feature
/// expectations over the acting steps.
pub(crate) fn optimal_feature_counts(
    mdp: &Mdp,
    target: &Target,
    reward: &Array1<f64>,
) -> Result<Array1<f64>> {
    let hp = hard_value_iteration(
        &mdp.transitions,
        reward.as_slice().expect("contiguous"),
        target.horizon,
        target.discount,
        1e-10,
    )?;
    let occ = deterministic_occupancy(mdp, target, &hp.policy);
    Ok(feature_counts(&mdp.features, occ.view()))
}

/// Σ_{t<H} γ^t D_t of a deterministic policy (rows of `policy` per step, one row = stationary);
/// infinite horizon: until γ^t < 1e-12.
pub(crate) fn deterministic_occupancy(
    mdp: &Mdp,
    target: &Target,
    policy: &ndarray::Array2<u32>,
) -> Array1<f64> {
    let ns = mdp.n_states();
    let steps = match target.horizon {
        Some(h) => h,
        None => ((1e-12f64).ln() / target.discount.max(1e-300).ln())
            .ceil()
            .max(1.0) as usize,
    };
    let mut d = target.initial.clone();
    let mut occ = d.clone();
    let mut next = Array1::zeros(ns);
    let mut c = 1.0;
    for t in 0..steps.saturating_sub(1) {
        let row = policy.row(t.min(policy.nrows() - 1));
        next.fill(0.0);
        for s in 0..ns {
            if d[s] == 0.0 {
                continue;
            }
            let (succ, prob) = mdp.transitions.row(s, row[s] as usize);
            for (&j, &p) in succ.iter().zip(prob) {
                next[j as usize] += d[s] * p;
            }
        }
        std::mem::swap(&mut d, &mut next);
        c *= target.discount;
        occ.scaled_add(c, &d);
    }
    occ
}

impl Learner for Projection {
    fn name(&self) -> &'static str {
        "projection"
    }

    fn fit(&self, mdp: &Mdp, demos: &Trajectories, progress: &dyn Progress) -> Result<Fitted> {
        let cfg = &self.config;
        let target = Target::new(mdp, demos, cfg.init)?;
        let d = mdp.features.dim();
        let mu_e = target.mu.clone();
        let eps = cfg.tol * norm2(&mu_e);
        progress.set_len(cfg.max_rounds as u64);
        let mut w = Array1::<f64>::zeros(d);
        let mu0 = optimal_feature_counts(mdp, &target, &reward_of(&mdp.features, w.view()))?;
        let mut best = (norm2(&(&mu_e - &mu0)), w.clone());
        let mut bar = mu0;
        let mut weights = vec![1.0];
        let mut curve = Vec::new();
        let mut stop = Stop::Rounds(format!("{} rounds", cfg.max_rounds));
        for _ in 0..cfg.max_rounds {
            w = &mu_e - &bar;
            let t = norm2(&w);
            curve.push(Record {
                objective: -t,
                residual: t / norm2(&mu_e).max(f64::MIN_POSITIVE),
                theta_norm: w.iter().fold(0.0, |m, v| m.max(v.abs())),
            });
            progress.message(&format!("margin {t:.3e}"));
            if t <= eps {
                stop = Stop::Rounds(format!("‖μ_E − μ̄‖ ≤ {:.1e} · ‖μ_E‖", cfg.tol));
                break;
            }
            let mu_i = optimal_feature_counts(mdp, &target, &reward_of(&mdp.features, w.view()))?;
            progress.inc(1);
            progress.check()?;
            let gap = norm2(&(&mu_e - &mu_i));
            if gap < best.0 {
                best = (gap, w.clone());
            }
            let step = &mu_i - &bar;
            let denom = step.dot(&step);
            let alpha = if denom > 0.0 {
                (step.dot(&w) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            bar.scaled_add(alpha, &step);
            weights.iter_mut().for_each(|x| *x *= 1.0 - alpha);
            weights.push(alpha);
            if denom == 0.0 {
                stop = Stop::Rounds("the new policy repeats the mixture (no progress)".into());
                break;
            }
        }
        let theta = best.1;
        let residual = norm2(&(&mu_e - &bar)) / norm2(&mu_e).max(f64::MIN_POSITIVE);
        Ok(Fitted {
            reward: reward_of(&mdp.features, theta.view()),
            theta,
            log: FitLog {
                algo: "projection",
                stop,
                matched: residual <= cfg.tol,
                residual,
                evaluations: weights.len(),
                curve,
                mixture: Some(weights),
                warnings: Vec::new(),
                final_state: crate::plan::FinalState::Unrewarded,
                l2: None,
                l2_selection: None,
            },
        })
    }
}
