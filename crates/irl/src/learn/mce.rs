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
use super::{Fitted, InitDist, Learner, Stop, Target, feature_counts, finish, reward_of};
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
    /// Choose `optim.l2` by cross-validated occupancy from [`L2_GRID`] (the default; see
    /// [`select_l2`]) instead of taking it as given.
    pub select_l2: bool,
    /// Which initial distribution to plan from (default: the demonstrations' first states,
    /// the likelihood of the trajectories given where they start).
    pub init: InitDist,
    /// Whether the final state's features count (default: yes, f_ξ over every state).
    pub final_state: FinalState,
}

impl Default for MceConfig {
    fn default() -> Self {
        MceConfig {
            optim: OptimConfig::default(),
            select_l2: true,
            init: InitDist::Demos,
            final_state: FinalState::Rewarded,
        }
    }
}

/// The L2 weights [`select_l2`] chooses from (per-demonstration log-likelihood units).
pub const L2_GRID: [f64; 6] = [10.0, 1.0, 0.1, 0.01, 1e-3, 0.0];

/// How many folds [`select_l2`] cross-validates over: demonstration i is held out of fold
/// i mod `L2_FOLDS`.
pub const L2_FOLDS: usize = 4;

/// One weight of [`L2_GRID`] as [`select_l2`] scored it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct L2Candidate {
    /// The weight λ.
    pub l2: f64,
    /// Cross-validated negative log-likelihood per action: every demonstration scored by the
    /// fit on the folds that did not hold it.
    pub heldout_nll: f64,
    /// Cross-validated occupancy error, the criterion: the mean over demonstrations of
    /// ‖ρ − v_i‖², v_i demonstration i's (discounted) state visits and ρ the expected visits
    /// of the soft policy fitted without it, from its fold's first states. In expectation
    /// this is the fit's squared distance to the demonstrator's own occupancy plus a constant
    /// (one trajectory's variance), so the weight that minimises it is the one that best
    /// recovers the demonstrator's occupancy.
    pub heldout_occ: f64,
    /// The penalty's bias in standard errors: max_j λ|θ_j| / se_j (at a stationary point
    /// μ_D − μ_π = λθ), se from [`super::feature_count_se`]; the largest over the folds.
    pub bias_se: f64,
    /// Whether every fold's fit stopped short of the θ bound (where there is no maximiser in
    /// reach, the likelihood is the bound's, not the model's).
    pub maximiser: bool,
}

impl L2Candidate {
    /// Whether [`select_l2`] may choose it: a maximiser whose fitted feature counts stay
    /// within one standard error of the demonstrations'.
    pub fn eligible(&self) -> bool {
        self.maximiser && self.bias_se <= 1.0
    }
}

/// The L2 weight of [`L2_GRID`] chosen by [`L2_FOLDS`]-fold cross-validation of the
/// occupancy: each fold's fit on the other demonstrations predicts the state visits of the
/// ones it holds ([`L2Candidate::heldout_occ`]), and among the
/// [eligible](L2Candidate::eligible) weights the weakest within one standard error of the
/// best (paired over all demonstrations) is chosen. With none eligible, the same rule over
/// all.
///
/// Why: without a penalty the likelihood of near-deterministic or sparse demonstrations has
/// no maximiser (θ runs to its bound and the EVD suffers: docs/design/defaults.md), while a
/// fixed weight suits one dataset size and one feature scale. The criterion is MCE's own promise,
/// the demonstrator's occupancy: held-out likelihood asks for more shrinkage than that, and a
/// single held-out quarter chose by chance on few demonstrations (docs/design/tabular.md
/// has the measurements). The bias test keeps a penalty from moving the fitted feature
/// counts further from the demonstrations' than their sampling error.
pub fn select_l2(
    cfg: &MceConfig,
    mdp: &Mdp,
    demos: &Trajectories,
) -> Result<(f64, Vec<L2Candidate>)> {
    let n = demos.n_traj();
    if n < L2_FOLDS {
        return Err(Error::invalid(format!(
            "{}: {n} demonstrations; choosing the L2 weight by cross-validation needs at least {L2_FOLDS} (give --l2)",
            demos.source()
        )));
    }
    let mut cands: Vec<L2Candidate> = L2_GRID
        .iter()
        .map(|&l2| L2Candidate {
            l2,
            heldout_nll: 0.0,
            heldout_occ: 0.0,
            bias_se: 0.0,
            maximiser: true,
        })
        .collect();
    // per_traj[k][i]: demonstration i's held-out occupancy error under weight k; nll: its NLL
    let mut per_traj = vec![vec![0.0; n]; L2_GRID.len()];
    let mut nll = vec![vec![0.0; n]; L2_GRID.len()];
    for fold in 0..L2_FOLDS {
        let held: Vec<usize> = (0..n).filter(|i| i % L2_FOLDS == fold).collect();
        let kept: Vec<usize> = (0..n).filter(|i| i % L2_FOLDS != fold).collect();
        let (train, valid) = (demos.subset(&kept)?, demos.subset(&held)?);
        let target = Target::with_final_state(mdp, &train, cfg.init, cfg.final_state)?;
        let held_target = Target::with_final_state(mdp, &valid, cfg.init, cfg.final_state)?;
        let acting_only = target.final_state == FinalState::Unrewarded;
        let ws = Mutex::default();
        let se = super::feature_count_se(&mdp.features, &train, target.discount, acting_only)?;
        let mut theta = vec![0.0; mdp.features.dim()];
        // From the strongest penalty down, each fit warm-started from the previous one.
        for (k, c) in cands.iter_mut().enumerate() {
            let optim = OptimConfig {
                l2: c.l2,
                ..cfg.optim.clone()
            };
            let o = fit_theta(mdp, &target, &optim, theta.clone(), &NoProgress)?;
            // A feature constant over the states (se 0) adds a constant reward: it moves no
            // policy.
            let bias_se = (0..se.len())
                .filter(|&j| se[j] > 0.0)
                .fold(0.0f64, |m, j| m.max(c.l2 * o.theta[j].abs() / se[j]));
            c.bias_se = c.bias_se.max(bias_se);
            c.maximiser &= o.stop != Stop::ThetaBound;
            theta = o.theta;
            let reward = reward_of(&mdp.features, ndarray::ArrayView1::from(&theta[..]));
            let per =
                crate::metrics::demo_nll_per_trajectory(mdp, &reward, &valid, target.final_state)?;
            let (_, rho) = soft_objective(
                mdp,
                &mdp.features,
                &held_target,
                Method::Causal,
                &theta,
                &ws,
            )?;
            let rho_sq = rho.dot(&rho);
            for (j, (&i, v)) in held.iter().zip(per).enumerate() {
                nll[k][i] = v;
                per_traj[k][i] =
                    rho_sq + occupancy_error(&valid, j, target.discount, acting_only, &rho)?;
            }
        }
    }
    let actions = demos.n_actions_total().max(1) as f64;
    for ((c, per), nll) in cands.iter_mut().zip(&per_traj).zip(&nll) {
        c.heldout_nll = nll.iter().sum::<f64>() / actions;
        c.heldout_occ = per.iter().sum::<f64>() / n as f64;
    }
    let mut pool: Vec<usize> = (0..cands.len()).filter(|&k| cands[k].eligible()).collect();
    if pool.is_empty() {
        pool = (0..cands.len()).collect();
    }
    let best = *pool
        .iter()
        .min_by(|&&a, &&b| cands[a].heldout_occ.total_cmp(&cands[b].heldout_occ))
        .expect("a non-empty grid");
    // The weakest penalty whose held-out error is within one standard error of the best's
    // (paired over the demonstrations): a penalty has to earn its bias.
    let within = |k: usize| {
        let d: Vec<f64> = per_traj[k]
            .iter()
            .zip(&per_traj[best])
            .map(|(a, b)| a - b)
            .collect();
        let m = d.len() as f64;
        let mean = d.iter().sum::<f64>() / m;
        let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (m - 1.0).max(1.0);
        mean <= (var / m).sqrt()
    };
    let chosen = pool
        .iter()
        .rev()
        .copied()
        .find(|&k| k >= best && within(k))
        .unwrap_or(best);
    Ok((cands[chosen].l2, cands))
}

/// ‖v‖² − 2 v·ρ for demonstration `i`'s visits v (so that ‖ρ − v‖² is this plus ‖ρ‖²).
fn occupancy_error(
    demos: &Trajectories,
    i: usize,
    gamma: f64,
    acting_only: bool,
    rho: &Array1<f64>,
) -> Result<f64> {
    let mut v: Vec<(usize, f64)> = demos
        .visits(i, gamma, acting_only)
        .ok_or_else(|| Error::invalid(format!("{}: expected tabular states", demos.source())))?
        .collect();
    v.sort_unstable_by_key(|&(x, _)| x);
    let (mut sq, mut dot) = (0.0, 0.0);
    for run in v.chunk_by(|a, b| a.0 == b.0) {
        let w: f64 = run.iter().map(|&(_, w)| w).sum();
        sq += w * w;
        dot += w * rho[run[0].0];
    }
    Ok(sq - 2.0 * dot)
}

fn fit_theta(
    mdp: &Mdp,
    target: &Target,
    optim: &OptimConfig,
    theta0: Vec<f64>,
    progress: &dyn Progress,
) -> Result<optim::Optimum> {
    let ws = Mutex::default();
    let f = |theta: &[f64]| {
        soft_objective(mdp, &mdp.features, target, Method::Causal, theta, &ws).map(|x| x.0)
    };
    optim::maximise(&f, theta0, target.scale(), optim, progress)
}

/// MCE IRL.
#[derive(Clone, Debug, Default)]
pub struct Mce {
    /// Its settings.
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
        let cfg = &self.config;
        let target = Target::with_final_state(mdp, demos, cfg.init, cfg.final_state)?;
        let mut optim = cfg.optim.clone();
        let mut selection = None;
        if cfg.select_l2 {
            let (l2, scores) = select_l2(cfg, mdp, demos)?;
            optim.l2 = l2;
            selection = Some(scores);
        }
        let o = fit_theta(
            mdp,
            &target,
            &optim,
            vec![0.0; mdp.features.dim()],
            progress,
        )?;
        let mut fitted = finish("mce", mdp, &target, o, &optim, progress);
        fitted.log.l2 = Some(optim.l2);
        fitted.log.l2_selection = selection;
        Ok(fitted)
    }
}
