//! Soft planning: control as inference (the lecture's backward recursion for Z, and its
//! causal counterpart), and the forward pass for the state occupancy.
//!
//! Time indexing. A finite horizon H means H actions, at steps t = 0 .. H−1, and H + 1 states
//! s_0 .. s_H. With a weight w(s, a) (1, or a reference policy π0(a | s)):
//!
//! ```text
//! Q_{H-1}(s, a) = r(s)                       (FinalState::Unrewarded, the default; with
//!                                             FinalState::Rewarded V_H = r and the rule below)
//! causal:  Q_t(s, a) = r(s) + γ Σ_{s'} P(s' | s, a) V_{t+1}(s')
//! maxent:  Q_t(s, a) = r(s) + log Σ_{s'} P(s' | s, a) exp V_{t+1}(s')        (γ = 1)
//! V_t(s) = log Σ_a w(s, a) exp Q_t(s, a),   π_t(a | s) = w(s, a) exp(Q_t(s, a) − V_t(s))
//! D_0 = initial,   D_{t+1}(s') = Σ_{s, a} D_t(s) π_t(a | s) P(s' | s, a),   Dcum = Σ_{t=0}^{H} γ^t D_t
//! ```
//!
//! Without a horizon (γ < 1) the recursion runs to its fixed point: stationary V, Q, π, and
//! Dcum = Σ_t γ^t D_t. Stationary results keep a leading time axis of length 1, so row
//! `min(t, len − 1)` is always the one for step t.
//!
//! Why it is fast: one fused pass per step over the CSR rows computes the backup, the
//! log-sum-exp over actions and π (`kernel`: blocks in L1, vectorised exp and ln, no
//! S×A×S array, nothing allocated per step), rayon splits the states into chunks (one thread
//! for small problems), and when H·S·A is too large to keep π_t the forward pass recomputes
//! it from the kept V_{t+1}: memory is O(nnz + H·S).

mod fast_math;
mod hard;
pub(crate) mod kernel;
pub(crate) mod team;

pub use fast_math::{exp_fast, ln_fast};
pub use hard::{HardPlan, Policy, evaluate_policy, hard_value_iteration};

use kernel::{
    Backup, Next, StepOut, backward_step, forward_step as gather_step, forward_weights,
    occupancy_weights, softmax_rows,
};

use ndarray::{Array1, Array2, Array3, ArrayView2, ArrayView3};

use crate::error::{Error, Result};
use crate::mdp::{Mdp, ROW_SUM_TOL, Transitions, check_distribution, check_reward};
use crate::progress::{NoProgress, Progress};

/// Which soft recursion to run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Method {
    /// Maximum causal entropy (Ziebart 2010): Q_t = r + γ P V_{t+1}.
    #[default]
    Causal,
    /// Maximum entropy over trajectories (Ziebart 2008): Q_t = r + log P exp V_{t+1}; γ = 1.
    MaxEnt,
}

impl std::str::FromStr for Method {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "causal" => Ok(Method::Causal),
            "maxent" => Ok(Method::MaxEnt),
            _ => Err(Error::invalid(format!(
                "unknown planning method `{s}`, expected `causal` or `maxent`"
            ))),
        }
    }
}

/// Whether the final state s_H of a finite horizon carries its reward.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FinalState {
    /// Q_{H−1}(s, a) = r(s): the reward is collected at s_0 .. s_{H−1}, where actions are
    /// taken, and the last action is uniform (imitation's `mce_partition_fh`; `irl plan`'s
    /// default, interfaces §2).
    #[default]
    Unrewarded,
    /// V_H(s) = r(s): every state of the trajectory counts, f_ξ = Σ_{t=0}^{H} f(s_t), as in
    /// the lecture's Z recursion; so Q_{H−1}(s, a) = r(s) + γ Σ P r (causal) or
    /// r(s) + log Σ P exp r (maxent). The likelihood learners' default: only then is the
    /// final state's count D_H fitted.
    Rewarded,
}

impl std::str::FromStr for FinalState {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "rewarded" => Ok(FinalState::Rewarded),
            "unrewarded" => Ok(FinalState::Unrewarded),
            _ => Err(Error::invalid(format!(
                "unknown final-state convention `{s}`, expected `rewarded` or `unrewarded`"
            ))),
        }
    }
}

impl std::fmt::Display for FinalState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            FinalState::Rewarded => "rewarded",
            FinalState::Unrewarded => "unrewarded",
        })
    }
}

/// Which outputs to keep. Q and π over all steps are H·S·A numbers: ask only for what you use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Keys {
    /// V_t(s) (`V`).
    pub v: bool,
    /// Q_t(s, a) (`Q`).
    pub q: bool,
    /// π_t(a | s) (`pi`).
    pub pi: bool,
    /// The per-step occupancy D_t(s) (`D`; finite horizon only).
    pub d: bool,
    /// The discounted occupancy Dcum = Σ_t γ^t D_t (`Dcum`).
    pub dcum: bool,
}

impl Keys {
    /// Everything.
    pub const ALL: Keys = Keys {
        v: true,
        q: true,
        pi: true,
        d: true,
        dcum: true,
    };
    /// Nothing (set the fields you need).
    pub const NONE: Keys = Keys {
        v: false,
        q: false,
        pi: false,
        d: false,
        dcum: false,
    };

    /// Parse a comma-separated list of the output keys `V`, `Q`, `pi`, `D`, `Dcum`.
    pub fn parse(list: &str) -> Result<Keys> {
        let mut k = Keys::NONE;
        for name in list.split(',').map(str::trim).filter(|n| !n.is_empty()) {
            match name {
                "V" => k.v = true,
                "Q" => k.q = true,
                "pi" => k.pi = true,
                "D" => k.d = true,
                "Dcum" => k.dcum = true,
                _ => {
                    return Err(Error::invalid(format!(
                        "unknown output key `{name}`, expected some of V, Q, pi, D, Dcum"
                    )));
                }
            }
        }
        if k == Keys::NONE {
            return Err(Error::invalid(
                "no output keys given, expected some of V, Q, pi, D, Dcum",
            ));
        }
        Ok(k)
    }
}

/// Settings of [`soft_plan`].
#[derive(Clone, Debug)]
pub struct PlanConfig<'a> {
    /// Causal (default) or MaxEnt.
    pub method: Method,
    /// Finite horizon H (number of actions); `None` with γ < 1: infinite horizon.
    pub horizon: Option<usize>,
    /// Discount γ in [0, 1].
    pub discount: f64,
    /// Reference policy π0 (S, A) weighting the actions; `None`: counting measure (w = 1).
    pub reference: Option<ArrayView2<'a, f64>>,
    /// Outputs to keep.
    pub keys: Keys,
    /// Infinite horizon: stop when the bound on ‖V − V*‖∞ (and the relative tail of Dcum)
    /// falls below this.
    pub tol: f64,
    /// Infinite horizon: at most this many iterations.
    pub max_iter: usize,
    /// Finite horizon, π not asked for but D or Dcum: keep π_t for the forward pass when
    /// H·S·A is at most this (saves one backup and the exponentials per step); above it, π_t
    /// is recomputed from V_{t+1} and memory stays O(nnz + H·S). 0: always recompute.
    pub pi_cache_max: usize,
    /// Finite horizon: whether s_H carries its reward (default: no, as interfaces §2).
    pub final_state: FinalState,
}

impl Default for PlanConfig<'_> {
    fn default() -> Self {
        PlanConfig {
            method: Method::Causal,
            horizon: None,
            discount: 1.0,
            reference: None,
            keys: Keys::ALL,
            tol: 1e-10,
            max_iter: 1_000_000,
            pi_cache_max: 1 << 23,
            final_state: FinalState::Unrewarded,
        }
    }
}

impl PlanConfig<'_> {
    /// Horizon and discount from the MDP; everything else default.
    pub fn for_mdp(mdp: &Mdp) -> Self {
        PlanConfig {
            horizon: mdp.horizon,
            discount: mdp.discount,
            ..PlanConfig::default()
        }
    }
}

/// The result of [`soft_plan`]: the kept outputs. Finite horizon: V (H, S), Q and π
/// (H, S, A), D (H + 1, S); stationary: V (1, S), Q and π (1, S, A), no D.
#[derive(Clone, Debug, Default)]
pub struct SoftPlan {
    /// V_t(s): (H, S), or (1, S) when stationary.
    pub v: Option<Array2<f64>>,
    /// Q_t(s, a): (H, S, A), or (1, S, A) when stationary.
    pub q: Option<Array3<f64>>,
    /// π_t(a | s): (H, S, A), or (1, S, A) when stationary.
    pub pi: Option<Array3<f64>>,
    /// D_t(s) for t = 0 .. H: (H + 1, S); finite horizon only.
    pub d: Option<Array2<f64>>,
    /// Dcum(s) = Σ_t γ^t D_t(s): (S,).
    pub dcum: Option<Array1<f64>>,
    /// The horizon planned for; `None`: stationary (infinite horizon).
    pub horizon: Option<usize>,
    /// Backward steps (finite) or value-iteration sweeps (infinite) done.
    pub iterations: usize,
}

/// log Σ exp x, stable; −∞ for an empty or all −∞ input.
#[inline]
pub fn log_sum_exp(xs: &[f64]) -> f64 {
    let m = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !m.is_finite() {
        return m;
    }
    m + xs.iter().map(|&x| (x - m).exp()).sum::<f64>().ln()
}

/// log Σ_a w_a exp q_a with log-weights (−∞ for weight 0: that action drops out).
#[inline]
pub fn log_sum_exp_weighted(q: &[f64], log_w: Option<&[f64]>) -> f64 {
    let Some(lw) = log_w else {
        return log_sum_exp(q);
    };
    let m = q
        .iter()
        .zip(lw)
        .map(|(&x, &l)| x + l)
        .fold(f64::NEG_INFINITY, f64::max);
    if !m.is_finite() {
        return m;
    }
    m + q
        .iter()
        .zip(lw)
        .map(|(&x, &l)| (x + l - m).exp())
        .sum::<f64>()
        .ln()
}

/// Log-weights of a reference policy π0 (S, A): rows must be distributions (zeros allowed,
/// giving −∞: the action is never taken).
pub fn log_weights(
    reference: ArrayView2<f64>,
    n_states: usize,
    n_actions: usize,
) -> Result<Vec<f64>> {
    if reference.dim() != (n_states, n_actions) {
        return Err(Error::invalid(format!(
            "reference policy: shape {:?}, expected (S, A) = ({n_states}, {n_actions})",
            reference.shape()
        )));
    }
    let mut lw = Vec::with_capacity(n_states * n_actions);
    for (s, row) in reference.outer_iter().enumerate() {
        let mut sum = 0.0;
        for (a, &p) in row.iter().enumerate() {
            if !(p.is_finite() && (0.0..=1.0).contains(&p)) {
                return Err(Error::invalid(format!(
                    "reference policy: entry [{s}, {a}] is {p}, expected a probability in [0, 1]"
                )));
            }
            sum += p;
            lw.push(if p > 0.0 { p.ln() } else { f64::NEG_INFINITY });
        }
        if (sum - 1.0).abs() > ROW_SUM_TOL {
            return Err(Error::invalid(format!(
                "reference policy: row {s} sums to {sum}, expected 1 (within {ROW_SUM_TOL:e})"
            )));
        }
    }
    Ok(lw)
}

/// One causal soft backup over all states (one step of the backward pass):
/// Q(s, a) = r(s) + γ Σ_{s'} P(s' | s, a) v_next(s') (just r(s) when `v_next` is `None`, the
/// last step), V(s) = log Σ_a w(s, a) exp Q(s, a). `q` is S·A (row-major [s, a]), `v` is S.
pub fn soft_backup_causal(
    p: &Transitions,
    reward: &[f64],
    v_next: Option<&[f64]>,
    gamma: f64,
    log_w: Option<&[f64]>,
    q: &mut [f64],
    v: &mut [f64],
) {
    soft_backup(p, Method::Causal, reward, v_next, gamma, log_w, q, v);
}

/// One MaxEnt soft backup (the lecture's Z recursion in log space):
/// Q(s, a) = r(s) + log Σ_{s'} P(s' | s, a) exp v_next(s'), V(s) = log Σ_a w exp Q.
pub fn soft_backup_maxent(
    p: &Transitions,
    reward: &[f64],
    v_next: Option<&[f64]>,
    log_w: Option<&[f64]>,
    q: &mut [f64],
    v: &mut [f64],
) {
    soft_backup(p, Method::MaxEnt, reward, v_next, 1.0, log_w, q, v);
}

#[allow(clippy::too_many_arguments)]
fn soft_backup(
    p: &Transitions,
    method: Method,
    reward: &[f64],
    v_next: Option<&[f64]>,
    gamma: f64,
    log_w: Option<&[f64]>,
    q: &mut [f64],
    v: &mut [f64],
) {
    let b = Backup {
        p,
        method,
        reward,
        gamma,
        log_w,
        final_state: FinalState::Unrewarded,
        fanout: None,
    };
    let mut z = Vec::new();
    let next = v_next.map(|vn| Next::new(method, vn, &mut z));
    let out = StepOut {
        q: Some(q),
        ..StepOut::default()
    };
    backward_step(&b, next, v, out);
}

/// π(a | s) = w(s, a) exp(Q(s, a) − V(s)) for all states; `q`, `pi` S·A, `v` S (only its
/// length is used: each row is normalised directly, so that it sums to 1 to rounding).
pub fn soft_policy(q: &[f64], v: &[f64], log_w: Option<&[f64]>, pi: &mut [f64]) {
    let na = q.len() / v.len().max(1);
    pi.copy_from_slice(q);
    softmax_rows(pi, log_w, na);
}

/// D_{t+1}(s') = Σ_{s, a} D_t(s) π_t(a | s) P(s' | s, a); the product D_t π_t goes to `w_buf`.
pub fn forward_step(
    p: &Transitions,
    d_t: &[f64],
    pi_t: &[f64],
    w_buf: &mut [f64],
    d_next: &mut [f64],
) {
    forward_weights(p.n_actions(), None, d_t, pi_t, w_buf);
    gather_step(p, None, w_buf, d_next, None, 0.0, None);
}

/// State occupancy of a given policy: D (H + 1, S) and Dcum = Σ_{t=0}^{H} γ^t D_t.
/// `pi` is (H, S, A), or (1, S, A) for a stationary policy (row `min(t, len − 1)` at step t).
pub fn forward_occupancy(
    p: &Transitions,
    initial: &[f64],
    pi: ArrayView3<f64>,
    horizon: usize,
    discount: f64,
) -> Result<(Array2<f64>, Array1<f64>)> {
    let (n, na) = (p.n_states(), p.n_actions());
    check_distribution("initial_state_dist", Some(initial), n)?;
    if pi.shape()[1..] != [n, na] || pi.shape()[0] == 0 {
        return Err(Error::invalid(format!(
            "policy: shape {:?}, expected (H or 1, {n}, {na})",
            pi.shape()
        )));
    }
    let pi = pi.as_standard_layout();
    let flat = pi.as_slice().unwrap_or_default();
    let mut d = Array2::zeros((horizon + 1, n));
    d.row_mut(0).assign(&ndarray::ArrayView1::from(initial));
    let mut dcum = Array1::from(initial.to_vec());
    let mut w = vec![0.0; n * na];
    let d_flat = d.as_slice_mut().unwrap_or_default();
    let mut coef = 1.0;
    for t in 0..horizon {
        let k = t.min(pi.shape()[0] - 1);
        let pi_t = &flat[k * n * na..(k + 1) * n * na];
        let (lo, hi) = d_flat.split_at_mut((t + 1) * n);
        forward_step(p, &lo[t * n..], pi_t, &mut w, &mut hi[..n]);
        coef *= discount;
        dcum.iter_mut()
            .zip(&hi[..n])
            .for_each(|(c, &x)| *c += coef * x);
    }
    Ok((d, dcum))
}

/// Soft planning (control as inference), finite or infinite horizon; see the module docs.
/// Errors: [`Error::Invalid`] for inconsistent inputs (lengths, a reference policy whose rows
/// are not distributions, MaxEnt with γ ≠ 1, no horizon with γ = 1).
pub fn soft_plan(
    p: &Transitions,
    reward: &[f64],
    initial: &[f64],
    cfg: &PlanConfig,
    progress: &dyn Progress,
) -> Result<SoftPlan> {
    let (n, na) = (p.n_states(), p.n_actions());
    check_reward("reward", Some(reward), n)?;
    let gamma = cfg.discount;
    if !(0.0..=1.0).contains(&gamma) {
        return Err(Error::invalid(format!(
            "discount {gamma}: expected a number in [0, 1]"
        )));
    }
    if cfg.method == Method::MaxEnt && gamma != 1.0 {
        return Err(Error::invalid(format!(
            "the maxent recursion has no discount: it needs discount 1 (got {gamma}); use the causal method for discounting"
        )));
    }
    let keys = cfg.keys;
    let forward = keys.d || keys.dcum;
    if forward {
        check_distribution("initial_state_dist", Some(initial), n)?;
    }
    let lw = match &cfg.reference {
        Some(r) => Some(log_weights(r.view(), n, na)?),
        None => None,
    };
    let lw = lw.as_deref();
    match cfg.horizon {
        Some(0) => return Err(Error::invalid("horizon 0: expected at least one step")),
        None if gamma >= 1.0 => {
            return Err(Error::invalid(
                "no horizon and discount 1: give a finite horizon, or a discount below 1 for the infinite-horizon problem",
            ));
        }
        None if keys.d => {
            return Err(Error::invalid(
                "the per-step occupancy D needs a finite horizon (ask for Dcum instead)",
            ));
        }
        _ => {}
    }
    if let Some(h) = cfg.horizon {
        finite_plan_fits(h, n, na, cfg)?;
    }
    // The whole plan runs on rayon's workers, so that each step's parallel chunks need no
    // hand-over from this thread; the other worker meanwhile builds the transpose of P that
    // the forward pass gathers over.
    let (plan, ()) = rayon::join(
        || match cfg.horizon {
            Some(h) => Ok(finite(p, reward, initial, cfg, h, lw, progress)),
            None => stationary(p, reward, initial, cfg, lw, progress),
        },
        || {
            if forward {
                p.incoming();
            }
        },
    );
    plan
}

/// [`soft_plan`] on an MDP without progress reporting.
pub fn soft_plan_mdp(mdp: &Mdp, reward: &[f64], cfg: &PlanConfig) -> Result<SoftPlan> {
    let init = mdp.initial.as_slice().unwrap_or_default();
    soft_plan(&mdp.transitions, reward, init, cfg, &NoProgress)
}

/// Whether a finite-horizon plan's per-step arrays fit in memory (mirrors [`finite`]'s
/// choice of what it keeps).
fn finite_plan_fits(h: usize, n: usize, na: usize, cfg: &PlanConfig) -> Result<()> {
    let keys = cfg.keys;
    let (h, n, na) = (h as u128, n as u128, na as u128);
    let forward = keys.d || keys.dcum;
    let keep_pi = keys.pi || (forward && h * n * na <= cfg.pi_cache_max as u128);
    let keep_v = keys.v || (forward && !keep_pi);
    let values = u128::from(keys.q) * h * n * na
        + u128::from(keep_pi) * h * n * na
        + if keep_v { h * n } else { 2 * n }
        + u128::from(keys.d) * (h + 1) * n;
    crate::mem::ensure_fits(
        crate::mem::f64_bytes(values),
        &format!("a plan over horizon {h} with {n} states and {na} actions"),
    )
}

fn finite(
    p: &Transitions,
    reward: &[f64],
    initial: &[f64],
    cfg: &PlanConfig,
    h: usize,
    log_w: Option<&[f64]>,
    progress: &dyn Progress,
) -> SoftPlan {
    let (n, na) = (p.n_states(), p.n_actions());
    let (keys, method) = (cfg.keys, cfg.method);
    let b = Backup {
        p,
        method,
        reward,
        gamma: cfg.discount,
        log_w,
        final_state: cfg.final_state,
        fanout: None,
    };
    let forward = keys.d || keys.dcum;
    progress.set_len((h * if forward { 2 } else { 1 }) as u64);
    let mut q_all = keys.q.then(|| Array3::<f64>::zeros((h, n, na)));
    // π for every step when asked, or when small enough to keep for the forward pass (which
    // then needs no exponentials); otherwise the forward pass recomputes π_t from V_{t+1}.
    let keep_pi = keys.pi || (forward && h * n * na <= cfg.pi_cache_max);
    let mut pi_all = keep_pi.then(|| Array3::<f64>::zeros((h, n, na)));
    // V for every step when asked or when the forward pass recomputes π_t (O(H·S), never
    // H·S·A); otherwise two rows suffice.
    let keep_v = keys.v || (forward && !keep_pi);
    let mut v_all = Array2::<f64>::zeros((if keep_v { h } else { 2 }, n));
    let mut z = Vec::new();
    {
        fn step(x: &mut Option<Array3<f64>>, t: usize) -> Option<&mut [f64]> {
            x.as_mut().map(|x| {
                let m = x.shape()[1] * x.shape()[2];
                &mut x.as_slice_mut().expect("fresh array")[t * m..(t + 1) * m]
            })
        }
        let v_flat = v_all.as_slice_mut().expect("fresh array");
        for t in (0..h).rev() {
            // V_t goes to row t (or t mod 2), V_{t+1} is read from the row after it.
            let row = if keep_v { t } else { t % 2 };
            let (v_t, v_next) = if keep_v || row == 0 {
                let (lo, hi) = v_flat.split_at_mut((row + 1) * n);
                (&mut lo[row * n..], &hi[..hi.len().min(n)])
            } else {
                let (lo, hi) = v_flat.split_at_mut(n);
                (&mut hi[..n], &lo[..])
            };
            let next = b.next(t, h, v_next, &mut z);
            let (q_t, pi_t) = (step(&mut q_all, t), step(&mut pi_all, t));
            backward_step(
                &b,
                next,
                v_t,
                StepOut {
                    q: q_t,
                    pi: pi_t,
                    ..StepOut::default()
                },
            );
            progress.inc(1);
        }
    }
    let mut out = SoftPlan {
        horizon: Some(h),
        iterations: h,
        ..SoftPlan::default()
    };
    if forward {
        let mut d_all = keys.d.then(|| Array2::<f64>::zeros((h + 1, n)));
        let (mut d_cur, mut d_nxt) = (initial.to_vec(), vec![0.0; n]);
        let mut dcum = initial.to_vec();
        if let Some(d) = d_all.as_mut() {
            d.row_mut(0).assign(&ndarray::ArrayView1::from(initial));
        }
        let mut w = vec![0.0; n * na];
        let v_flat = v_all.as_slice().expect("fresh array");
        let mut coef = 1.0;
        for t in 0..h {
            match pi_all.as_ref() {
                Some(pi) => {
                    let pi_t = &pi.as_slice().expect("fresh array")[t * n * na..(t + 1) * n * na];
                    forward_weights(na, None, &d_cur, pi_t, &mut w);
                }
                None => {
                    let v_next = &v_flat[(t + 1).min(h - 1) * n..][..n];
                    let next = b.next(t, h, v_next, &mut z);
                    occupancy_weights(&b, next, &d_cur, &mut w);
                }
            }
            coef *= cfg.discount;
            gather_step(p, None, &w, &mut d_nxt, Some(&mut dcum), coef, None);
            if let Some(d) = d_all.as_mut() {
                d.row_mut(t + 1)
                    .assign(&ndarray::ArrayView1::from(&d_nxt[..]));
            }
            std::mem::swap(&mut d_cur, &mut d_nxt);
            progress.inc(1);
        }
        out.d = d_all;
        out.dcum = keys.dcum.then(|| Array1::from(dcum));
    }
    out.v = keys.v.then_some(v_all);
    debug_assert!(!keys.v || keep_v);
    out.q = q_all;
    out.pi = if keys.pi { pi_all } else { None };
    out
}

fn stationary(
    p: &Transitions,
    reward: &[f64],
    initial: &[f64],
    cfg: &PlanConfig,
    log_w: Option<&[f64]>,
    progress: &dyn Progress,
) -> Result<SoftPlan> {
    let (n, na) = (p.n_states(), p.n_actions());
    let gamma = cfg.discount;
    let keys = cfg.keys;
    let b = Backup {
        p,
        method: Method::Causal,
        reward,
        gamma,
        log_w,
        final_state: FinalState::Unrewarded,
        fanout: None,
    };
    let mut v = vec![0.0; n];
    let mut v_new = vec![0.0; n];
    let mut z = Vec::new();
    // ‖V_k − V*‖∞ ≤ γ/(1 − γ) ‖V_k − V_{k−1}‖∞ (a γ-contraction).
    let bound = if gamma > 0.0 {
        gamma / (1.0 - gamma)
    } else {
        0.0
    };
    let mut iterations = 0;
    backward_step(&b, None, &mut v, StepOut::default());
    loop {
        iterations += 1;
        let next = Next::new(Method::Causal, &v, &mut z);
        backward_step(&b, Some(next), &mut v_new, StepOut::default());
        let diff = v
            .iter()
            .zip(&v_new)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        std::mem::swap(&mut v, &mut v_new);
        progress.inc(1);
        if iterations % 64 == 0 {
            progress.message(&format!("sweep {iterations}, change {diff:.2e}"));
        }
        if bound * diff <= cfg.tol {
            break;
        }
        if iterations >= cfg.max_iter {
            return Err(Error::Numeric(format!(
                "soft value iteration did not converge in {iterations} sweeps (last change {diff:e}, tolerance {:e})",
                cfg.tol
            )));
        }
    }
    // One more backup so that Q, V and π are exactly consistent (V = log Σ w exp Q).
    let mut pi = vec![0.0; n * na];
    let mut q = keys.q.then(|| vec![0.0; n * na]);
    let next = Next::new(Method::Causal, &v, &mut z);
    backward_step(
        &b,
        Some(next),
        &mut v_new,
        StepOut {
            q: q.as_deref_mut(),
            pi: Some(&mut pi),
            ..StepOut::default()
        },
    );
    let v = v_new;
    let mut out = SoftPlan {
        horizon: None,
        iterations,
        ..SoftPlan::default()
    };
    if keys.dcum {
        // Neumann series Σ_t γ^t D_t; the tail after step t has mass γ^{t+1}/(1 − γ), i.e.
        // a relative error γ^{t+1} of the total 1/(1 − γ).
        let mut d_cur = initial.to_vec();
        let mut d_nxt = vec![0.0; n];
        let mut dcum = initial.to_vec();
        let mut w = vec![0.0; n * na];
        let mut coef = 1.0;
        while coef > cfg.tol {
            forward_weights(na, None, &d_cur, &pi, &mut w);
            coef *= gamma;
            gather_step(p, None, &w, &mut d_nxt, Some(&mut dcum), coef, None);
            std::mem::swap(&mut d_cur, &mut d_nxt);
        }
        out.dcum = Some(Array1::from(dcum));
    }
    let to3 = |x: Vec<f64>| Array3::from_shape_vec((1, n, na), x).expect("S·A numbers");
    out.v = keys
        .v
        .then(|| Array2::from_shape_vec((1, n), v).expect("S numbers"));
    out.q = q.map(to3);
    out.pi = keys.pi.then(|| to3(pi));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rewarded final state over H steps is the unrewarded problem over H + 1 steps, whose
    /// last value V_H = r + log Σ_a w only shifts every Q_{H−1}(s, ·) by the same constant:
    /// the same π_0 .. π_{H−1} and D_0 .. D_H.
    #[test]
    fn a_rewarded_final_state_is_one_more_unrewarded_step() {
        use crate::mdp::Transitions;
        let (n, na, h) = (7, 3, 5);
        let p = Transitions::from_rows(n, na, |s, a, out| {
            out.push((((s + a) % n) as u32, 0.6));
            out.push((((3 * s + 2 * a + 1) % n) as u32, 0.4));
        })
        .unwrap();
        let r: Vec<f64> = (0..n).map(|s| (s as f64 * 1.7).sin()).collect();
        let init = vec![1.0 / n as f64; n];
        for method in [Method::Causal, Method::MaxEnt] {
            let cfg = |horizon, final_state| PlanConfig {
                method,
                horizon: Some(horizon),
                final_state,
                keys: Keys::ALL,
                ..PlanConfig::default()
            };
            let a = soft_plan(&p, &r, &init, &cfg(h, FinalState::Rewarded), &NoProgress).unwrap();
            let b = soft_plan(
                &p,
                &r,
                &init,
                &cfg(h + 1, FinalState::Unrewarded),
                &NoProgress,
            )
            .unwrap();
            let (pa, pb) = (a.pi.unwrap(), b.pi.unwrap());
            let (da, db) = (a.d.unwrap(), b.d.unwrap());
            for t in 0..h {
                for i in 0..n * na {
                    let (x, y) = (pa[[t, i / na, i % na]], pb[[t, i / na, i % na]]);
                    assert!((x - y).abs() < 1e-12, "{method:?} π_{t}: {x} vs {y}");
                }
            }
            for t in 0..=h {
                for s in 0..n {
                    assert!((da[[t, s]] - db[[t, s]]).abs() < 1e-12, "{method:?} D_{t}");
                }
            }
            // V_{H−1} with a rewarded s_H: r + log Σ_a exp(γ P r) (causal) by hand
            let v = a.v.unwrap();
            for s in 0..n {
                let qs: Vec<f64> = (0..na)
                    .map(|act| {
                        let (succ, prob) = p.row(s, act);
                        let back: Vec<f64> = succ.iter().map(|&j| r[j as usize]).collect();
                        r[s] + match method {
                            Method::Causal => {
                                back.iter().zip(prob).map(|(x, q)| q * x).sum::<f64>()
                            }
                            Method::MaxEnt => log_sum_exp(
                                &back
                                    .iter()
                                    .zip(prob)
                                    .map(|(x, q)| x + q.ln())
                                    .collect::<Vec<_>>(),
                            ),
                        }
                    })
                    .collect();
                assert!((v[[h - 1, s]] - log_sum_exp(&qs)).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn log_sum_exp_edge_cases() {
        assert_eq!(log_sum_exp(&[]), f64::NEG_INFINITY);
        assert_eq!(log_sum_exp(&[f64::NEG_INFINITY; 2]), f64::NEG_INFINITY);
        assert!((log_sum_exp(&[1000.0, 1000.0]) - (1000.0 + 2f64.ln())).abs() < 1e-12);
        let w = [0.0, f64::NEG_INFINITY];
        assert_eq!(log_sum_exp_weighted(&[3.0, 1e300], Some(&w)), 3.0);
    }
}
