//! Maximum causal entropy IRL (Ziebart 2010), finite horizon or discounted.
//!
//! The teacher is modelled as the soft-optimal (causal) policy of r_θ = Fθ; the learner
//! maximises the dual of "maximum causal entropy subject to feature matching",
//!
//! ```text
//! g(θ) = θᵀ μ_D − Σ_s D_0(s) V_0(s)        (V the causal soft value of r_θ)
//! ∇g(θ) = μ_D − Fᵀ Σ_{t≤H} γ^t D_t          (D_t the soft policy's state distribution)
//! ```
//!
//! g is concave and its gradient is exact, so at the maximiser the policy's feature counts
//! equal the demonstrations' (feature matching). The final state s_H is rewarded by default
//! (V_H = r, see [`super`]); with `FinalState::Unrewarded` the sums stop at t = H − 1. Every demonstration is consistent with
//! the dynamics, which is why, unlike [`super::maxent`], this always has the fixed point when
//! the demonstrations are stochastic enough (a bounded teacher). With deterministic
//! demonstrations g has no maximiser (‖θ‖ → ∞): the θ bound or `l2` stops it.

use std::sync::Mutex;

use ndarray::Array1;

use super::kernel::{self, Workspace};
use super::optim::{self, Eval, OptimConfig};
use super::{Fitted, InitDist, Learner, Target, feature_counts, finish, reward_of};
use crate::demos::Trajectories;
use crate::error::{Error, Result};
use crate::mdp::{Features, Mdp};
use crate::plan::{FinalState, Keys, Method, PlanConfig, soft_plan};
use crate::progress::{NoProgress, Progress};

/// Settings of MCE IRL.
#[derive(Clone, Debug, PartialEq)]
pub struct MceConfig {
    /// The ascent (L-BFGS by default), tolerance, penalties, θ bound.
    pub optim: OptimConfig,
    /// Which initial distribution to plan from.
    pub init: InitDist,
    /// Whether the final state's features count (default: yes, f_ξ over every state).
    pub final_state: FinalState,
}

impl Default for MceConfig {
    fn default() -> Self {
        MceConfig {
            optim: OptimConfig::default(),
            init: InitDist::default(),
            final_state: FinalState::Rewarded,
        }
    }
}

/// MCE IRL.
#[derive(Clone, Debug, Default)]
pub struct Mce {
    pub config: MceConfig,
}

/// The dual objective θᵀμ_D − Σ_s D_0(s) V_0(s) of the reward r = Fθ (`features` F) with its
/// ascent direction μ_D − Fᵀρ_π, and the soft-optimal policy's occupancy ρ_π: shared by MCE,
/// MaxEnt (which differ in `method`) and the ψ family.
pub(crate) fn soft_objective(
    mdp: &Mdp,
    features: &Features,
    target: &Target,
    method: Method,
    theta: &[f64],
    ws: &Mutex<Workspace>,
) -> Result<(Eval, Array1<f64>)> {
    let reward = reward_of(features, ndarray::ArrayView1::from(theta));
    let r = reward.as_slice().expect("contiguous");
    let init = target.initial.as_slice().expect("contiguous");
    let (value, occ) = match target.horizon {
        Some(h) => {
            // the fused kernel (same numbers as `plan::soft_plan`, tested there)
            let mut occ = Array1::zeros(mdp.n_states());
            let mut ws = ws
                .lock()
                .map_err(|_| Error::Numeric("workspace lock".into()))?;
            let v = kernel::soft_gradient(
                &mdp.transitions,
                method,
                r,
                init,
                h,
                target.discount,
                target.final_state,
                &mut ws,
                occ.as_slice_mut().expect("fresh array"),
            );
            (v, occ)
        }
        None => {
            let cfg = PlanConfig {
                method,
                horizon: None,
                discount: target.discount,
                keys: Keys {
                    v: true,
                    dcum: true,
                    ..Keys::NONE
                },
                ..PlanConfig::default()
            };
            let plan = soft_plan(&mdp.transitions, r, init, &cfg, &NoProgress)?;
            let v0 = plan
                .v
                .as_ref()
                .ok_or_else(|| Error::Numeric("planner returned no V".into()))?;
            let value = v0.row(0).iter().zip(init).map(|(v, d)| v * d).sum::<f64>();
            (
                value,
                plan.dcum
                    .ok_or_else(|| Error::Numeric("planner returned no Dcum".into()))?,
            )
        }
    };
    let objective = target.mu.iter().zip(theta).map(|(m, t)| m * t).sum::<f64>() - value;
    let mu_pi = feature_counts(features, occ.view());
    let direction = (&target.mu - &mu_pi).to_vec();
    if !objective.is_finite() || direction.iter().any(|g| !g.is_finite()) {
        return Err(Error::Numeric(format!(
            "objective or gradient not finite at ‖θ‖∞ = {}",
            theta.iter().fold(0.0f64, |m, t| m.max(t.abs()))
        )));
    }
    Ok((
        Eval {
            objective,
            direction,
        },
        occ,
    ))
}

impl Mce {
    /// The dual objective g(θ) and its gradient (for tests and diagnostics).
    pub fn objective(&self, mdp: &Mdp, demos: &Trajectories, theta: &[f64]) -> Result<Eval> {
        let target =
            Target::with_final_state(mdp, demos, self.config.init, self.config.final_state)?;
        Ok(soft_objective(
            mdp,
            &mdp.features,
            &target,
            Method::Causal,
            theta,
            &Mutex::default(),
        )?
        .0)
    }
}

impl Learner for Mce {
    fn name(&self) -> &'static str {
        "mce"
    }

    fn fit(&self, mdp: &Mdp, demos: &Trajectories, progress: &dyn Progress) -> Result<Fitted> {
        let target =
            Target::with_final_state(mdp, demos, self.config.init, self.config.final_state)?;
        let ws = Mutex::default();
        let f = |theta: &[f64]| {
            soft_objective(mdp, &mdp.features, &target, Method::Causal, theta, &ws).map(|x| x.0)
        };
        let theta0 = vec![0.0; mdp.features.dim()];
        let o = optim::maximise(&f, theta0, target.scale(), &self.config.optim, progress)?;
        Ok(finish("mce", mdp, &target, o, &self.config.optim, progress))
    }
}
