//! How good is a learned reward r̂? The four numbers of `irl eval`:
//!
//! - [`evd`]: expected value difference E_{s0}[V^{π*_r}_r] − E_{s0}[V^{π*_r̂}_r], with π*_x the
//!   hard-optimal greedy policy for x (ties to the lowest action index) and returns counted as
//!   the planner counts them (Σ_{t<H} γ^t r(s_t), or Σ_t γ^t). 0 for r̂ = r, ≥ 0 always.
//! - [`reward_pearson`]: the Pearson correlation of r̂ and r over states (`None` when either
//!   is constant, where it is undefined).
//! - [`feature_gap`]: ‖μ_D − Fᵀ Dcum(π_soft(r̂))‖₂ with μ_D the demonstrations' mean
//!   discounted feature counts over all their observations (s_0 .. s_T, as Dcum counts
//!   D_0 .. D_H) and π_soft the causal soft-optimal policy, planned with the learner's
//!   convention for the final state (`FinalState`; a reward file says which in its
//!   `final_state` key).
//! - [`demo_nll`]: the mean −log π_soft(r̂)_t(a_t | s_t) per demonstrated action.
//!
//! All use the MDP's initial distribution, horizon and discount.

use ndarray::Array1;

use crate::demos::Trajectories;
use crate::error::{Error, Result};
use crate::learn::feature_counts;
use crate::mdp::Mdp;
use crate::plan::{
    FinalState, Keys, Method, PlanConfig, Policy, evaluate_policy, hard_value_iteration,
    soft_plan_mdp,
};

/// The four scores (`feature_gap`, `demo_nll` need demonstrations).
#[derive(Clone, Debug, PartialEq)]
pub struct Scores {
    /// Expected value difference ([`evd`]): ≥ 0, 0 for r̂ = r.
    pub evd: f64,
    /// Pearson correlation of r̂ and r over states ([`reward_pearson`]); `None` when either
    /// is constant.
    pub reward_pearson: Option<f64>,
    /// ‖μ_D − Fᵀ Dcum(π_soft(r̂))‖₂ ([`feature_gap`]); `None` without demonstrations.
    pub feature_gap: Option<f64>,
    /// Mean −log π_soft(r̂)_t(a_t | s_t) per demonstrated action ([`demo_nll`]); `None`
    /// without demonstrations.
    pub demo_nll: Option<f64>,
}

fn check_len(what: &str, r: &Array1<f64>, n: usize) -> Result<()> {
    if r.len() != n {
        return Err(Error::invalid(format!(
            "{what}: length {}, expected S = {n}",
            r.len()
        )));
    }
    if let Some(i) = r.iter().position(|v| !v.is_finite()) {
        return Err(Error::invalid(format!(
            "{what}: entry {i} is {}, expected a finite number",
            r[i]
        )));
    }
    Ok(())
}

fn check_problem(mdp: &Mdp) -> Result<()> {
    if mdp.horizon.is_none() && (mdp.discount.is_nan() || mdp.discount >= 1.0) {
        return Err(Error::invalid(
            "the MDP has no horizon and discount 1: give a finite horizon (--horizon) or a discount below 1",
        ));
    }
    Ok(())
}

/// Expected value difference of `learned` under the true reward `truth`.
pub fn evd(mdp: &Mdp, truth: &Array1<f64>, learned: &Array1<f64>) -> Result<f64> {
    check_problem(mdp)?;
    let n = mdp.n_states();
    check_len("true reward", truth, n)?;
    check_len("learned reward", learned, n)?;
    let p = &mdp.transitions;
    let init = mdp.initial.as_slice().expect("contiguous");
    let tol = 1e-12;
    let value = |r: &Array1<f64>| -> Result<f64> {
        let hp = hard_value_iteration(
            p,
            r.as_slice().expect("contiguous"),
            mdp.horizon,
            mdp.discount,
            tol,
        )?;
        evaluate_policy(
            p,
            truth.as_slice().expect("contiguous"),
            &Policy::Deterministic(hp.policy),
            mdp.horizon,
            mdp.discount,
            init,
            tol,
        )
    };
    let best = value(truth)?;
    let got = value(learned)?;
    // π*_r is optimal: a negative difference is rounding only.
    Ok((best - got).max(0.0))
}

/// Pearson correlation over states; `None` if either vector is constant.
pub fn reward_pearson(a: &Array1<f64>, b: &Array1<f64>) -> Option<f64> {
    if a.len() != b.len() || a.is_empty() {
        return None;
    }
    let (ma, mb) = (a.mean()?, b.mean()?);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        let (dx, dy) = (x - ma, y - mb);
        sab += dx * dy;
        saa += dx * dx;
        sbb += dy * dy;
    }
    if saa <= 0.0 || sbb <= 0.0 {
        return None;
    }
    Some((sab / (saa.sqrt() * sbb.sqrt())).clamp(-1.0, 1.0))
}

fn soft_cfg(mdp: &Mdp, keys: Keys, final_state: FinalState) -> PlanConfig<'static> {
    PlanConfig {
        method: Method::Causal,
        horizon: mdp.horizon,
        discount: mdp.discount,
        final_state,
        keys,
        ..PlanConfig::default()
    }
}

/// ‖μ_D − Fᵀ Dcum(π_soft(r̂))‖₂, π_soft planned with the learner's `final_state` convention.
pub fn feature_gap(
    mdp: &Mdp,
    learned: &Array1<f64>,
    demos: &Trajectories,
    final_state: FinalState,
) -> Result<f64> {
    check_problem(mdp)?;
    check_len("learned reward", learned, mdp.n_states())?;
    demos.validate_tabular(mdp, mdp.horizon)?;
    let plan = soft_plan_mdp(
        mdp,
        learned.as_slice().expect("contiguous"),
        &soft_cfg(
            mdp,
            Keys {
                dcum: true,
                ..Keys::NONE
            },
            final_state,
        ),
    )?;
    let dcum = plan
        .dcum
        .ok_or_else(|| Error::Numeric("planner returned no Dcum".into()))?;
    let occ = demos
        .occupancy(mdp.n_states(), mdp.discount, false)
        .ok_or_else(|| Error::invalid(format!("{}: expected tabular states", demos.source())))?;
    let diff =
        feature_counts(&mdp.features, occ.view()) - feature_counts(&mdp.features, dcum.view());
    Ok(diff.dot(&diff).sqrt())
}

/// Mean −log π_soft(r̂)_t(a_t | s_t) per demonstrated action.
pub fn demo_nll(
    mdp: &Mdp,
    learned: &Array1<f64>,
    demos: &Trajectories,
    final_state: FinalState,
) -> Result<f64> {
    let per = demo_nll_per_trajectory(mdp, learned, demos, final_state)?;
    let count = demos.n_actions_total();
    if count == 0 {
        return Err(Error::invalid(format!(
            "{}: no actions to score",
            demos.source()
        )));
    }
    Ok(per.iter().sum::<f64>() / count as f64)
}

/// Σ_t −log π_soft(r̂)_t(a_t | s_t) of each demonstration.
pub fn demo_nll_per_trajectory(
    mdp: &Mdp,
    learned: &Array1<f64>,
    demos: &Trajectories,
    final_state: FinalState,
) -> Result<Vec<f64>> {
    check_problem(mdp)?;
    check_len("learned reward", learned, mdp.n_states())?;
    demos.validate_tabular(mdp, mdp.horizon)?;
    let plan = soft_plan_mdp(
        mdp,
        learned.as_slice().expect("contiguous"),
        &soft_cfg(
            mdp,
            Keys {
                q: true,
                v: true,
                ..Keys::NONE
            },
            final_state,
        ),
    )?;
    let (q, v) = (
        plan.q
            .ok_or_else(|| Error::Numeric("planner returned no Q".into()))?,
        plan.v
            .ok_or_else(|| Error::Numeric("planner returned no V".into()))?,
    );
    let steps = q.dim().0;
    Ok((0..demos.n_traj())
        .map(|i| {
            let s = demos.states(i).expect("validated");
            let a = demos.discrete_actions(i).expect("validated");
            // log π = Q − V (counting-measure weights), computed without exponentiating.
            s.iter()
                .zip(a)
                .enumerate()
                .map(|(t, (&st, &at))| {
                    let k = t.min(steps - 1);
                    v[[k, st]] - q[[k, st, at]]
                })
                .sum()
        })
        .collect())
}

/// All four scores; the demonstration-based ones when `demos` is given.
/// `final_state`: the learner's convention for s_H (the reward file's `final_state`), used
/// by the soft policy of `feature_gap` and `demo_nll`.
pub fn score(
    mdp: &Mdp,
    learned: &Array1<f64>,
    demos: Option<&Trajectories>,
    final_state: FinalState,
) -> Result<Scores> {
    let truth = mdp.reward.as_ref().ok_or_else(|| {
        Error::invalid(
            "the MDP file has no `reward_matrix`: EVD and correlation need the true reward",
        )
    })?;
    Ok(Scores {
        evd: evd(mdp, truth, learned)?,
        reward_pearson: reward_pearson(truth, learned),
        feature_gap: demos
            .map(|d| feature_gap(mdp, learned, d, final_state))
            .transpose()?,
        demo_nll: demos
            .map(|d| demo_nll(mdp, learned, d, final_state))
            .transpose()?,
    })
}
