//! The lecture's "IL as RL∘IRL" family (Ho & Ermon 2016, §3), solved exactly on a tabular
//! MDP: IRL and GAIL are one objective, told apart by the regulariser ψ of the reward.
//!
//! ```text
//! max_r  L(r) = E_{ρ_T}[r] − max_π (E_{ρ_π}[r] + H(π)) − ψ(r)
//!             = ρ_T·r − V(r) − ψ(r),      ∇L(r) = ρ_T − ρ_π(r) − ∇ψ(r)
//! ```
//!
//! ρ(s) are expected visits of s where the reward is collected (the `final_state`
//! convention: s_0 .. s_H when rewarded), H the causal entropy summed over steps, so the inner
//! maximum is the causal soft value V(r) = Σ_s D_0(s) V_0(s), attained by the soft-optimal
//! policy of r, and its gradient is that policy's occupancy ρ_π(r) (as in [`super::mce`]). V is
//! convex in r and ψ is convex, so L is concave and its stationary point is the saddle point
//! of max_r min_π; L-BFGS climbs it with the exact gradient.
//!
//! - `none` (ψ = 0): ρ_π = ρ_T, exact occupancy matching by a per-state reward — MCE IRL with
//!   one-hot features (`irl learn mce` on an MDP whose features are one-hot). Where the
//!   teacher never goes, r → −∞: no maximiser, and the θ bound stops the ascent.
//! - `linear` (ψ = 0 on {r = Fθ}, +∞ elsewhere): the ascent in θ on θᵀFᵀρ_T − V(Fθ), MCE
//!   IRL itself, with MCE's penalty (λ/2)‖θ‖² (`--weight`, default 0).
//! - `l2` (ψ = (λ/2)‖r‖²): ∇L = 0 gives r = (ρ_T − ρ_π)/λ — the reward says where the policy
//!   visits too little.
//! - `ga` (GAIL's ψ_GA(r) = Σ_s ρ_T(s)[r(s) − log(1 − e^{−r(s)})] for r > 0, +∞ otherwise):
//!   with D(s) := e^{−r(s)} ∈ (0, 1), ρ_T·r − ψ_GA(r) = Σ_s ρ_T(s) log(1 − D(s)), so
//!   L = E_{ρ_T}[log(1 − D)] + min_π (E_{ρ_π}[log D] − H(π)): GAIL's saddle with a state-only
//!   discriminator D = p(learner | s) and reward −log D. ψ_GA's convex conjugate at ρ_π − ρ_T
//!   is max_D E_{ρ_π}[log D] + E_{ρ_T}[log(1 − D)], the discriminator's objective, and at the
//!   optimum D = ρ_π/(ρ_π + ρ_T), r = log(1 + ρ_T/ρ_π). The ascent runs in the logit z of D
//!   (D = σ(z), r = softplus(−z)), where L stays concave (V is convex and non-decreasing,
//!   softplus(−z) convex) and unconstrained: ∂L/∂z = ρ_π(1 − D) − ρ_T·D. Where ρ_T = 0 the
//!   optimum is the limit D → 1, r → 0, approached until the gradient is below tolerance.
//!
//! The output is a per-state reward (`theta` = r, one-hot) except for `linear`, whose θ is
//! over the MDP's features.

use std::sync::Mutex;

use ndarray::Array1;

use super::mce::soft_objective;
use super::optim::{self, Eval, OptimConfig, Stop};
use super::{FitLog, Fitted, InitDist, Learner, Target, reward_of};
use crate::demos::Trajectories;
use crate::error::{Error, Result};
use crate::mdp::{Features, Mdp};
use crate::plan::{FinalState, Method};
use crate::progress::Progress;

/// The reward's regulariser ψ.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Psi {
    /// ψ = 0: occupancy matching.
    None,
    /// r = Fθ: MCE IRL.
    Linear,
    /// GAIL's ψ_GA: r = −log D, D = ρ_π/(ρ_π + ρ_T).
    Ga,
    /// ψ = (λ/2)‖r‖²: r = (ρ_T − ρ_π)/λ.
    L2,
}

impl Psi {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Psi::None => "none",
            Psi::Linear => "linear",
            Psi::Ga => "ga",
            Psi::L2 => "l2",
        }
    }
}

impl std::fmt::Display for Psi {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Psi {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "none" => Ok(Psi::None),
            "linear" => Ok(Psi::Linear),
            "ga" => Ok(Psi::Ga),
            "l2" => Ok(Psi::L2),
            _ => Err(format!("unknown ψ `{s}`: expected none, linear, ga or l2")),
        }
    }
}

/// Settings of the ψ family.
#[derive(Clone, Debug, PartialEq)]
pub struct PsiConfig {
    /// The regulariser ψ: which member of the family.
    pub psi: Psi,
    /// λ: `l2`'s weight (default 1), `linear`'s L2 penalty on θ (default 0); `none` and
    /// `ga` have none.
    pub weight: Option<f64>,
    /// The ascent (L-BFGS); its `l2` / `l1` are set from `psi` and `weight`. The default
    /// tolerance (1e-6 of max ρ_T on the gradient) is tighter than MCE's: the saddle-point
    /// conditions are checked to 1e-4.
    pub optim: OptimConfig,
    /// Which initial distribution to plan from.
    pub init: InitDist,
    /// Whether the final state collects its reward (default: yes).
    pub final_state: FinalState,
}

impl Default for PsiConfig {
    fn default() -> Self {
        PsiConfig {
            psi: Psi::Ga,
            weight: None,
            optim: OptimConfig {
                tol: 1e-6,
                max_iters: 2000,
                ..OptimConfig::default()
            },
            init: InitDist::default(),
            final_state: FinalState::Rewarded,
        }
    }
}

impl PsiConfig {
    /// λ in force (see [`PsiConfig::weight`]).
    pub fn lambda(&self) -> f64 {
        match self.psi {
            Psi::L2 => self.weight.unwrap_or(1.0),
            Psi::Linear => self.weight.unwrap_or(0.0),
            Psi::None | Psi::Ga => 0.0,
        }
    }

    /// Check the settings; the error names the bad one.
    pub fn validate(&self) -> Result<()> {
        match (self.psi, self.weight) {
            (Psi::None | Psi::Ga, Some(_)) => Err(Error::invalid(format!(
                "--weight: ψ = {} has no weight (it applies to l2 and linear)",
                self.psi.name()
            ))),
            (Psi::L2, Some(w)) if !(w > 0.0 && w.is_finite()) => Err(Error::invalid(format!(
                "--weight = {w}: ψ = l2 needs a positive finite λ"
            ))),
            (Psi::Linear, Some(w)) if !(w >= 0.0 && w.is_finite()) => Err(Error::invalid(format!(
                "--weight = {w}: expected a finite non-negative λ"
            ))),
            _ => self.optim.validate(),
        }
    }
}

/// softplus(x) = log(1 + eˣ), without overflow.
pub fn softplus(x: f64) -> f64 {
    x.max(0.0) + (-x.abs()).exp().ln_1p()
}

/// σ(x) = 1 / (1 + e^{−x}).
pub fn sigmoid(x: f64) -> f64 {
    if x >= 0.0 {
        1.0 / (1.0 + (-x).exp())
    } else {
        let e = x.exp();
        e / (1.0 + e)
    }
}

/// GAIL's reward of a discriminator logit: r = −log D = −log σ(z) = softplus(−z).
pub fn ga_reward(z: f64) -> f64 {
    softplus(-z)
}

/// ψ_GA(r) = Σ_s ρ_T(s)[r(s) − log(1 − e^{−r(s)})] (+∞ where r ≤ 0 and ρ_T > 0).
pub fn psi_ga(rho_t: &[f64], r: &[f64]) -> f64 {
    rho_t
        .iter()
        .zip(r)
        .map(|(&p, &r)| {
            if p == 0.0 {
                0.0
            } else if r <= 0.0 {
                f64::INFINITY
            } else {
                p * (r - (-(-r).exp_m1()).ln())
            }
        })
        .sum()
}

/// L in the logit z from the soft objective at r = softplus(−z): its value
/// ρ_T·r − V(r) and direction ρ_T − ρ_π become Σ ρ_T log σ(−z) − V and ρ_π(1 − D) − ρ_T·D.
pub fn ga_eval(rho_t: &[f64], z: &[f64], at_r: &Eval) -> Eval {
    let mut objective = at_r.objective;
    let direction = rho_t
        .iter()
        .zip(z)
        .zip(&at_r.direction)
        .map(|((&p, &z), &gap)| {
            // ρ_T·r + ρ_T·log σ(−z) = ρ_T·(softplus(−z) − softplus(z))
            objective += p * (-softplus(z) - ga_reward(z));
            let rho_pi = p - gap;
            let d = sigmoid(z);
            rho_pi * (1.0 - d) - p * d
        })
        .collect();
    Eval {
        objective,
        direction,
    }
}

/// The ψ family.
#[derive(Clone, Debug, Default)]
pub struct PsiLearner {
    /// Its settings.
    pub config: PsiConfig,
}

impl Learner for PsiLearner {
    fn name(&self) -> &'static str {
        "psi"
    }

    fn fit(&self, mdp: &Mdp, demos: &Trajectories, progress: &dyn Progress) -> Result<Fitted> {
        let cfg = &self.config;
        cfg.validate()?;
        let one_hot = Features::OneHot(mdp.n_states());
        let features = match cfg.psi {
            Psi::Linear => &mdp.features,
            _ => &one_hot,
        };
        let target = Target::with_features(mdp, features, demos, cfg.init, cfg.final_state)?;
        let optim_cfg = OptimConfig {
            l2: cfg.lambda(),
            l1: 0.0,
            ..cfg.optim.clone()
        };
        let ws = Mutex::default();
        let rho_t = target.mu.to_vec();
        let o = match cfg.psi {
            Psi::Ga => {
                let f = |z: &[f64]| {
                    let r: Vec<f64> = z.iter().map(|&z| ga_reward(z)).collect();
                    let at_r = soft_objective(mdp, features, &target, Method::Causal, &r, &ws)?.0;
                    Ok(ga_eval(&rho_t, z, &at_r))
                };
                // z = 0: D = 1/2, r = log 2 everywhere.
                let z0 = vec![0.0; mdp.n_states()];
                optim::maximise(&f, z0, target.scale(), &optim_cfg, progress)?
            }
            _ => {
                let f = |theta: &[f64]| {
                    soft_objective(mdp, features, &target, Method::Causal, theta, &ws).map(|x| x.0)
                };
                optim::maximise(
                    &f,
                    vec![0.0; features.dim()],
                    target.scale(),
                    &optim_cfg,
                    progress,
                )?
            }
        };
        let theta = match cfg.psi {
            Psi::Ga => o.theta.iter().map(|&z| ga_reward(z)).collect(),
            _ => Array1::from(o.theta),
        };
        let reward = reward_of(features, theta.view());
        let mut warnings = Vec::new();
        if o.stop != Stop::Stationary {
            let w = format!(
                "psi ({}): saddle point not reached (relative gradient {:.3e} > tol {:.1e}); stopped: {}",
                cfg.psi.name(),
                o.residual,
                optim_cfg.tol,
                o.stop
            );
            progress.warn(&w);
            warnings.push(w);
        }
        Ok(Fitted {
            reward,
            theta,
            log: FitLog {
                algo: "psi",
                matched: o.stop == Stop::Stationary,
                stop: o.stop,
                residual: o.residual,
                curve: o.curve,
                evaluations: o.evaluations,
                mixture: None,
                warnings,
                final_state: target.final_state,
                l2: None,
                l2_selection: None,
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ga_eval is the derivative of Σ ρ_T log σ(−z) − V(softplus(−z)) by the chain rule: with
    /// V linear (V = c·r, ρ_π = c), compare against central differences.
    #[test]
    fn ga_gradient_matches_finite_differences() {
        let rho_t = [0.7, 0.0, 2.5];
        let c = [1.1, 0.4, 1.7];
        let l = |z: &[f64]| -> Eval {
            let r: Vec<f64> = z.iter().map(|&z| ga_reward(z)).collect();
            let v: f64 = c.iter().zip(&r).map(|(c, r)| c * r).sum();
            let at_r = Eval {
                objective: rho_t.iter().zip(&r).map(|(p, r)| p * r).sum::<f64>() - v,
                direction: rho_t.iter().zip(&c).map(|(p, c)| p - c).collect(),
            };
            ga_eval(&rho_t, z, &at_r)
        };
        let z = [0.3, -1.2, 2.0];
        let e = l(&z);
        for k in 0..3 {
            let h = 1e-6;
            let (mut zp, mut zm) = (z, z);
            zp[k] += h;
            zm[k] -= h;
            let fd = (l(&zp).objective - l(&zm).objective) / (2.0 * h);
            assert!(
                (fd - e.direction[k]).abs() < 1e-8,
                "{k}: {fd} vs {}",
                e.direction[k]
            );
        }
        // ρ_T·r − ψ_GA(r) = Σ ρ_T log(1 − e^{−r}): the objective's own form
        let r: Vec<f64> = z.iter().map(|&z| ga_reward(z)).collect();
        let lhs = rho_t.iter().zip(&r).map(|(p, r)| p * r).sum::<f64>() - psi_ga(&rho_t, &r);
        let rhs: f64 = rho_t
            .iter()
            .zip(&r)
            .map(|(p, r)| p * (-(-r).exp_m1()).ln())
            .sum();
        assert!((lhs - rhs).abs() < 1e-12);
    }

    #[test]
    fn softplus_and_sigmoid_are_stable() {
        assert_eq!(softplus(800.0), 800.0);
        assert!(softplus(-800.0) == 0.0);
        assert!((softplus(0.0) - 2f64.ln()).abs() < 1e-15);
        assert_eq!(sigmoid(-800.0), 0.0);
        assert_eq!(sigmoid(800.0), 1.0);
        assert!((ga_reward(0.0) - 2f64.ln()).abs() < 1e-15);
    }
}
