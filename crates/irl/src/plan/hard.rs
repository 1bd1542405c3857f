//! Hard (max) planning and policy evaluation: the optimal policy the metrics compare
//! against (expected value difference) and the hard-optimal teachers.
//!
//! Conventions match the soft planner: a horizon H counts the rewards r(s_0) .. r(s_{H−1}),
//! V_H = 0, Q_t(s, a) = r(s) + γ Σ P(s' | s, a) V_{t+1}(s'). Without a horizon (γ < 1) the
//! value is Σ_{t ≥ 0} γ^t r(s_t). Greedy choices break ties to the lowest action index.

use ndarray::{Array2, Array3};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::mdp::{Transitions, check_distribution, check_reward};

/// Optimal values and the greedy policy: V (H, S) and policy (H, S) for a finite horizon,
/// (1, S) each when stationary.
#[derive(Clone, Debug)]
pub struct HardPlan {
    /// Optimal values V_t(s): (H, S), or (1, S) when stationary.
    pub v: Array2<f64>,
    /// Greedy action in each (t, s) (ties to the lowest index): same shape as `v`.
    pub policy: Array2<u32>,
    /// Sweeps done (H for a finite horizon).
    pub iterations: usize,
}

/// A policy to evaluate. The leading axis is time (H rows), or one row for a stationary
/// policy; step t uses row `min(t, len − 1)`.
#[derive(Clone, Debug)]
pub enum Policy {
    /// The action taken in each (t, s).
    Deterministic(Array2<u32>),
    /// π(a | s) per (t, s, a).
    Stochastic(Array3<f64>),
}

impl Policy {
    fn len(&self) -> usize {
        match self {
            Policy::Deterministic(p) => p.nrows(),
            Policy::Stochastic(p) => p.shape()[0],
        }
    }

    fn check(&self, n: usize, na: usize) -> Result<()> {
        match self {
            Policy::Deterministic(p) => {
                if p.ncols() != n || p.nrows() == 0 {
                    return Err(Error::invalid(format!(
                        "policy: shape {:?}, expected (H or 1, {n})",
                        p.shape()
                    )));
                }
                if let Some((i, a)) = p.iter().enumerate().find(|&(_, &a)| a as usize >= na) {
                    return Err(Error::invalid(format!(
                        "policy: entry {i} (flat index) is action {a}, expected one in 0..{na}"
                    )));
                }
            }
            Policy::Stochastic(p) => {
                if p.shape()[1..] != [n, na] || p.shape()[0] == 0 {
                    return Err(Error::invalid(format!(
                        "policy: shape {:?}, expected (H or 1, {n}, {na})",
                        p.shape()
                    )));
                }
                if let Some((i, v)) = p
                    .iter()
                    .enumerate()
                    .find(|&(_, &v)| !(v.is_finite() && (0.0..=1.0).contains(&v)))
                {
                    return Err(Error::invalid(format!(
                        "policy: entry {i} (flat index) is {v}, expected a probability in [0, 1]"
                    )));
                }
            }
        }
        Ok(())
    }
}

fn check_args(
    p: &Transitions,
    reward: &[f64],
    horizon: Option<usize>,
    discount: f64,
) -> Result<()> {
    check_reward("reward", Some(reward), p.n_states())?;
    if let Some(h) = horizon {
        // V and the greedy policy for every step.
        crate::mem::ensure_fits(
            crate::mem::f64_bytes(2 * h as u128 * p.n_states() as u128),
            &format!("a plan over horizon {h} with {} states", p.n_states()),
        )?;
    }
    if !(0.0..=1.0).contains(&discount) {
        return Err(Error::invalid(format!(
            "discount {discount}: expected a number in [0, 1]"
        )));
    }
    match horizon {
        Some(0) => Err(Error::invalid("horizon 0: expected at least one step")),
        None if discount >= 1.0 => Err(Error::invalid(
            "no horizon and discount 1: give a finite horizon or a discount below 1",
        )),
        _ => Ok(()),
    }
}

/// Σ_{s'} P(s' | s, a) v(s').
#[inline(always)]
fn expect(p: &Transitions, s: usize, a: usize, v: &[f64]) -> f64 {
    let (next, prob) = p.row(s, a);
    next.iter()
        .zip(prob)
        .map(|(&j, &q)| q * v[j as usize])
        .sum()
}

/// One greedy backup: v_out(s) = max_a r(s) + γ P V, policy_out(s) = the first argmax.
fn greedy_backup(
    p: &Transitions,
    reward: &[f64],
    v_next: &[f64],
    gamma: f64,
    v_out: &mut [f64],
    policy_out: &mut [u32],
) {
    let na = p.n_actions();
    let body = |(s, (v, pol)): (usize, (&mut f64, &mut u32))| {
        let (mut best, mut arg) = (f64::NEG_INFINITY, 0u32);
        for a in 0..na {
            let q = reward[s] + gamma * expect(p, s, a, v_next);
            if q > best {
                best = q;
                arg = a as u32;
            }
        }
        *v = best;
        *pol = arg;
    };
    if p.nnz() < 1 << 16 {
        v_out
            .iter_mut()
            .zip(policy_out.iter_mut())
            .enumerate()
            .for_each(body);
    } else {
        v_out
            .par_iter_mut()
            .zip(policy_out.par_iter_mut())
            .enumerate()
            .with_min_len(1024)
            .for_each(body);
    }
}

/// Optimal values and the greedy policy (ties to the lowest action index). Finite horizon:
/// backward induction; infinite (`horizon` None, γ < 1): value iteration until the bound
/// γ/(1 − γ)‖ΔV‖∞ on the error is below `tol`.
pub fn hard_value_iteration(
    p: &Transitions,
    reward: &[f64],
    horizon: Option<usize>,
    discount: f64,
    tol: f64,
) -> Result<HardPlan> {
    check_args(p, reward, horizon, discount)?;
    let n = p.n_states();
    if let Some(h) = horizon {
        let mut v = Array2::zeros((h, n));
        let mut policy = Array2::zeros((h, n));
        let zeros = vec![0.0; n];
        let vf = v.as_slice_mut().expect("fresh array");
        let pf = policy.as_slice_mut().expect("fresh array");
        for t in (0..h).rev() {
            let (lo, hi) = vf.split_at_mut((t + 1) * n);
            let v_next = if t + 1 < h { &hi[..n] } else { &zeros[..] };
            greedy_backup(
                p,
                reward,
                v_next,
                discount,
                &mut lo[t * n..],
                &mut pf[t * n..(t + 1) * n],
            );
        }
        return Ok(HardPlan {
            v,
            policy,
            iterations: h,
        });
    }
    let bound = if discount > 0.0 {
        discount / (1.0 - discount)
    } else {
        0.0
    };
    let mut v = vec![0.0; n];
    let mut v_new = vec![0.0; n];
    let mut pol = vec![0u32; n];
    let mut iterations = 0;
    loop {
        iterations += 1;
        greedy_backup(p, reward, &v, discount, &mut v_new, &mut pol);
        let diff = v
            .iter()
            .zip(&v_new)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        std::mem::swap(&mut v, &mut v_new);
        if bound * diff <= tol {
            break;
        }
        if iterations >= 10_000_000 {
            return Err(Error::Numeric(format!(
                "value iteration did not converge (last change {diff:e})"
            )));
        }
    }
    // The greedy policy of the final values.
    greedy_backup(p, reward, &v, discount, &mut v_new, &mut pol);
    Ok(HardPlan {
        v: Array2::from_shape_vec((1, n), v).expect("S numbers"),
        policy: Array2::from_shape_vec((1, n), pol).expect("S numbers"),
        iterations,
    })
}

/// Expected return E_{s_0 ~ initial}[Σ_t γ^t r(s_t)] of `policy`: over t = 0 .. H−1 with a
/// horizon, over all t ≥ 0 without (γ < 1; iterative evaluation to `tol`).
pub fn evaluate_policy(
    p: &Transitions,
    reward: &[f64],
    policy: &Policy,
    horizon: Option<usize>,
    discount: f64,
    initial: &[f64],
    tol: f64,
) -> Result<f64> {
    check_args(p, reward, horizon, discount)?;
    let (n, na) = (p.n_states(), p.n_actions());
    check_distribution("initial_state_dist", Some(initial), n)?;
    policy.check(n, na)?;
    // v_out(s) = r(s) + γ Σ_a π_t(a | s) P V_next
    let backup = |t: usize, v_next: &[f64], v_out: &mut [f64]| {
        let k = t.min(policy.len() - 1);
        let body = |(s, v): (usize, &mut f64)| {
            let e = match policy {
                Policy::Deterministic(pol) => expect(p, s, pol[[k, s]] as usize, v_next),
                Policy::Stochastic(pi) => (0..na)
                    .filter(|&a| pi[[k, s, a]] != 0.0)
                    .map(|a| pi[[k, s, a]] * expect(p, s, a, v_next))
                    .sum(),
            };
            *v = reward[s] + discount * e;
        };
        if p.nnz() < 1 << 16 {
            v_out.iter_mut().enumerate().for_each(body);
        } else {
            v_out
                .par_iter_mut()
                .enumerate()
                .with_min_len(1024)
                .for_each(body);
        }
    };
    let mut v = vec![0.0; n];
    let mut v_new = vec![0.0; n];
    match horizon {
        Some(h) => {
            for t in (0..h).rev() {
                backup(t, &v, &mut v_new);
                std::mem::swap(&mut v, &mut v_new);
            }
        }
        None => {
            let bound = if discount > 0.0 {
                discount / (1.0 - discount)
            } else {
                0.0
            };
            let mut iterations = 0usize;
            loop {
                iterations += 1;
                backup(0, &v, &mut v_new);
                let diff = v
                    .iter()
                    .zip(&v_new)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                std::mem::swap(&mut v, &mut v_new);
                if bound * diff <= tol {
                    break;
                }
                if iterations >= 10_000_000 {
                    return Err(Error::Numeric(format!(
                        "policy evaluation did not converge (last change {diff:e})"
                    )));
                }
            }
        }
    }
    Ok(initial.iter().zip(&v).map(|(a, b)| a * b).sum())
}
