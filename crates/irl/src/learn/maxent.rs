//! MaxEnt IRL (Ziebart et al. 2008) as the lecture gives it.
//!
//! The bounded teacher's trajectory distribution is p_θ(ξ) ∝ p_0(ξ) exp(θᵀ f_ξ). Per
//! iteration:
//! 1. backward recursion for Z (in log space: `plan`'s maxent method),
//!    log Z_{s,a} = r(s) + log E_{s'}[Z_{s'}], log Z_s = log Σ_a π0 Z_{s,a}, from
//!    log Z_{s_H} = r(s_H) (the final state rewarded; `FinalState::Unrewarded`: Z_{s_H} = 1);
//! 2. the local policy π_θ(a | s) = π0(a | s) Z_{s,a} / Z_s;
//! 3. forward expected features E_{p_{π_θ}}\[f\] under the true dynamics;
//! 4. ascent along μ_D − E_{p_{π_θ}}\[f\].
//!
//! The objective is the demonstrations' log-likelihood given their start states,
//! L(θ) = θᵀ μ_D − Σ_s D_0(s) log Z_s. Its exact gradient is μ_D − E_{p_θ}\[f\], where p_θ
//! moves along the *tilted* dynamics P(s' | s, a) Z_{s'} / E\[Z\] ([`MaxEnt::exact_gradient`]).
//! The lecture's step 3 uses the true dynamics instead ("ignores dynamical constraints"): on
//! deterministic MDPs the two agree (and MaxEnt coincides with MCE), on stochastic MDPs the
//! direction is not L's gradient and has in general no zero — the learner then stops by its
//! criteria (θ bound, failed line search, stall) with a finite reward, and warns that feature
//! matching was not reached.

use ndarray::Array1;

use super::mce::soft_objective;
use super::optim::{self, Eval, OptimConfig};
use super::{Fitted, InitDist, Learner, Target, feature_counts, finish, reward_of};
use crate::demos::Trajectories;
use crate::error::{Error, Result};
use crate::mdp::Mdp;
use crate::plan::{FinalState, Keys, Method, PlanConfig, soft_plan};
use crate::progress::{NoProgress, Progress};

/// Settings of MaxEnt IRL.
#[derive(Clone, Debug, PartialEq)]
pub struct MaxEntConfig {
    /// The ascent (L-BFGS by default), tolerance, penalties, θ bound.
    pub optim: OptimConfig,
    /// Which initial distribution to plan from.
    pub init: InitDist,
    /// Whether the final state's features count (default: yes, log Z_{s_H} = r(s_H) as in
    /// the lecture's recursion).
    pub final_state: FinalState,
}

impl Default for MaxEntConfig {
    fn default() -> Self {
        MaxEntConfig {
            // Its direction is no gradient on stochastic MDPs: once the residual plateaus the
            // line searches fail trial after trial; the patience stop ends that plateau
            // (docs/design/tabular.md has the measurements).
            optim: OptimConfig {
                patience: Some(5),
                ..OptimConfig::default()
            },
            init: InitDist::default(),
            final_state: FinalState::Rewarded,
        }
    }
}

/// MaxEnt IRL.
#[derive(Clone, Debug, Default)]
pub struct MaxEnt {
    /// Its settings.
    pub config: MaxEntConfig,
}

impl MaxEnt {
    fn target(&self, mdp: &Mdp, demos: &Trajectories) -> Result<Target> {
        let t = Target::with_final_state(mdp, demos, self.config.init, self.config.final_state)?;
        if t.horizon.is_none() || t.discount != 1.0 {
            return Err(Error::invalid(format!(
                "maxent needs a finite horizon and discount 1 (the trajectory partition function has no discount; got horizon {:?}, discount {}); use mce for discounted problems",
                t.horizon, t.discount
            )));
        }
        Ok(t)
    }

    /// L(θ) and the lecture's ascent direction μ_D − E_{p_{π_θ}}\[f\].
    pub fn objective(&self, mdp: &Mdp, demos: &Trajectories, theta: &[f64]) -> Result<Eval> {
        let target = self.target(mdp, demos)?;
        Ok(soft_objective(
            mdp,
            &mdp.features,
            &target,
            Method::MaxEnt,
            theta,
            &std::sync::Mutex::default(),
        )?
        .0)
    }

    /// The exact gradient of L(θ): μ_D − E_{p_θ}\[f\], the forward pass along the tilted
    /// dynamics P̃_t(s' | s, a) = P(s' | s, a) exp(V_{t+1}(s') − (Q_t(s, a) − r(s))).
    pub fn exact_gradient(
        &self,
        mdp: &Mdp,
        demos: &Trajectories,
        theta: &[f64],
    ) -> Result<Vec<f64>> {
        let target = self.target(mdp, demos)?;
        let h = target.horizon.expect("checked");
        let (ns, na) = (mdp.n_states(), mdp.n_actions());
        let reward = reward_of(&mdp.features, ndarray::ArrayView1::from(theta));
        let cfg = PlanConfig {
            method: Method::MaxEnt,
            horizon: Some(h),
            discount: 1.0,
            final_state: target.final_state,
            keys: Keys {
                v: true,
                q: true,
                pi: true,
                ..Keys::NONE
            },
            ..PlanConfig::default()
        };
        let plan = soft_plan(
            &mdp.transitions,
            reward.as_slice().expect("contiguous"),
            target.initial.as_slice().expect("contiguous"),
            &cfg,
            &NoProgress,
        )?;
        let (v, q, pi) = (
            plan.v.expect("asked"),
            plan.q.expect("asked"),
            plan.pi.expect("asked"),
        );
        let mut d = target.initial.clone();
        let mut occ = d.clone();
        // log Z_{t+1}: V_{t+1}, or the final state's r when it is rewarded
        let steps = match target.final_state {
            FinalState::Rewarded => h,
            FinalState::Unrewarded => h - 1,
        };
        for t in 0..steps {
            let v_next = |j: usize| if t + 1 < h { v[[t + 1, j]] } else { reward[j] };
            let mut next = Array1::zeros(ns);
            for s in 0..ns {
                if d[s] == 0.0 {
                    continue;
                }
                for a in 0..na {
                    let w = d[s] * pi[[t, s, a]];
                    let log_e = q[[t, s, a]] - reward[s];
                    let (succ, prob) = mdp.transitions.row(s, a);
                    for (&j, &p) in succ.iter().zip(prob) {
                        next[j as usize] += w * p * (v_next(j as usize) - log_e).exp();
                    }
                }
            }
            occ += &next;
            d = next;
        }
        let mu = feature_counts(&mdp.features, occ.view());
        Ok((&target.mu - &mu).to_vec())
    }
}

impl Learner for MaxEnt {
    fn name(&self) -> &'static str {
        "maxent"
    }

    fn fit(&self, mdp: &Mdp, demos: &Trajectories, progress: &dyn Progress) -> Result<Fitted> {
        let target = self.target(mdp, demos)?;
        let ws = std::sync::Mutex::default();
        let f = |theta: &[f64]| {
            soft_objective(mdp, &mdp.features, &target, Method::MaxEnt, theta, &ws).map(|x| x.0)
        };
        let theta0 = vec![0.0; mdp.features.dim()];
        let o = optim::maximise(&f, theta0, target.scale(), &self.config.optim, progress)?;
        Ok(finish(
            "maxent",
            mdp,
            &target,
            o,
            &self.config.optim,
            progress,
        ))
    }
}
