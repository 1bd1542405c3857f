//! Ascent on a learner's objective: L-BFGS (argmin's, driven one iteration at a time so our own
//! stopping rules apply), Adam, or plain gradient ascent; optional L1/L2 penalties.
//!
//! Stopping rules, checked after every iteration, first match wins:
//! - `Stationary`: the (penalised) ascent direction is small, max|g| ≤ tol · max|μ_D| —
//!   without penalties this is feature matching to relative tolerance `tol`;
//! - `ThetaBound`: an iterate left the box ‖θ‖∞ ≤ `theta_bound` — the objective has no
//!   maximiser in reach (deterministic demonstrations, or the MaxEnt approximation's missing
//!   fixed point); the reward stays finite (see below for which iterate is kept);
//! - `Stalled`: the objective improved by less than 1e-13 (relative) over 20 iterations, or
//!   (with `patience` k) the best residual did not fall by 1% over k iterations whose line
//!   searches failed (at least [`STALL_TRIALS`] evaluations each on average): a direction
//!   that is no gradient stalls that way, while a slow ascent along a gradient, whose residual
//!   may rise and fall, goes on;
//! - `LineSearch`: L-BFGS's line search failed (the direction is not an ascent direction of
//!   the objective, as happens with MaxEnt's approximate gradient on stochastic MDPs);
//! - `MaxIters`.
//!
//! The last iterate is returned, except that without penalties a run that stopped short of
//! stationarity returns the iterate with the smallest residual (`best_instead`).

use std::sync::Mutex;

use argmin::core::{CostFunction, Gradient, IterState, Problem, Solver, State};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;

use crate::error::{Error, Result};
use crate::progress::Progress;

/// Which ascent method.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Optimizer {
    /// L-BFGS with a Moré–Thuente line search; `memory` correction pairs.
    Lbfgs {
        /// Number of correction pairs kept (≥ 1).
        memory: usize,
    },
    /// Adam (Kingma & Ba 2015) with step size `lr`, β1 = 0.9, β2 = 0.999.
    Adam {
        /// Step size (> 0).
        lr: f64,
    },
    /// θ ← θ + lr · ∇.
    Gradient {
        /// Step size lr (> 0).
        lr: f64,
    },
}

impl Default for Optimizer {
    fn default() -> Self {
        Optimizer::Lbfgs { memory: 10 }
    }
}

/// Settings shared by the likelihood learners (MaxEnt, MCE).
#[derive(Clone, Debug, PartialEq)]
pub struct OptimConfig {
    /// The ascent method (L-BFGS by default).
    pub optimizer: Optimizer,
    /// Most iterations (L-BFGS: each with a line search).
    pub max_iters: usize,
    /// Relative tolerance on the ascent direction (feature matching without penalties).
    pub tol: f64,
    /// L2 penalty λ: the objective loses λ/2 ‖θ‖².
    pub l2: f64,
    /// L1 penalty λ: the objective loses λ ‖θ‖₁ (a subgradient; with L-BFGS it may end on a
    /// line-search failure near kinks).
    pub l1: f64,
    /// Iterates must stay in ‖θ‖∞ ≤ theta_bound (see the module doc).
    pub theta_bound: f64,
    /// Stop (`Stalled`) when the best relative residual has not fallen by 1% over this many
    /// iterations while their line searches failed (L-BFGS; see [`STALL_TRIALS`]; None: no
    /// such test). MaxEnt's default, for a direction that is not a gradient: its line
    /// searches fail trial after trial once the residual plateaus.
    pub patience: Option<usize>,
    /// The curvature constant c2 of L-BFGS's Moré–Thuente line search (0 < c2 < 1; default
    /// 0.9, MaxEnt's too): a step is accepted once |∇·d| ≤ c2 |∇₀·d|. A looser c2 accepts
    /// poor curvature pairs (docs/design/tabular.md).
    pub curvature: f64,
}

impl Default for OptimConfig {
    fn default() -> Self {
        OptimConfig {
            optimizer: Optimizer::default(),
            max_iters: 500,
            tol: 1e-4,
            l2: 0.0,
            l1: 0.0,
            theta_bound: 100.0,
            patience: None,
            curvature: 0.9,
        }
    }
}

impl OptimConfig {
    /// Check the numbers.
    pub fn validate(&self) -> Result<()> {
        if self.patience == Some(0) {
            return Err(Error::invalid("patience 0: expected at least 1 iteration"));
        }
        let bad = |what: &str, v: f64| {
            Err(Error::invalid(format!(
                "{what} = {v}: expected a finite non-negative number"
            )))
        };
        for (w, v) in [("l2", self.l2), ("l1", self.l1), ("tol", self.tol)] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(w, v);
            }
        }
        if !(self.curvature > 1e-4 && self.curvature < 1.0) {
            return Err(Error::invalid(format!(
                "curvature = {}: expected a number in (1e-4, 1) (the line search's c2 > c1 = 1e-4)",
                self.curvature
            )));
        }
        if self.theta_bound.is_nan() || self.theta_bound <= 0.0 {
            return bad("theta_bound", self.theta_bound);
        }
        match self.optimizer {
            Optimizer::Lbfgs { memory: 0 } => {
                Err(Error::invalid("L-BFGS memory must be at least 1"))
            }
            Optimizer::Adam { lr } | Optimizer::Gradient { lr }
                if !(lr.is_finite() && lr > 0.0) =>
            {
                Err(Error::invalid(format!(
                    "learning rate {lr}: expected a positive number"
                )))
            }
            _ => Ok(()),
        }
    }
}

/// Why an optimisation stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum Stop {
    /// The ascent direction vanished (to `tol`).
    Stationary,
    /// An iterate left ‖θ‖∞ ≤ theta_bound.
    ThetaBound,
    /// No progress: the objective over 20 iterations, or the residual over the patience
    /// window while the line searches failed.
    Stalled,
    /// L-BFGS's line search failed (message).
    LineSearch(String),
    /// `max_iters` reached.
    MaxIters,
    /// Not an optimisation (a fixed number of rounds: projection, max-margin).
    Rounds(String),
}

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Stop::Stationary => write!(f, "stationary (ascent direction below tolerance)"),
            Stop::ThetaBound => write!(f, "theta bound reached (no maximiser in reach)"),
            Stop::Stalled => write!(
                f,
                "stalled (no progress: the objective over 20 iterations, or the residual over the patience window while the line searches failed)"
            ),
            Stop::LineSearch(m) => write!(f, "line search failed ({m})"),
            Stop::MaxIters => write!(f, "maximum number of iterations"),
            Stop::Rounds(m) => write!(f, "{m}"),
        }
    }
}

/// One evaluation of a learner's objective at θ.
#[derive(Clone, Debug)]
pub struct Eval {
    /// The objective (to be maximised), before penalties.
    pub objective: f64,
    /// The ascent direction before penalties: μ_D − E_π\[f\] (the exact gradient for MCE).
    pub direction: Vec<f64>,
}

/// One iteration of the training curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Record {
    /// Penalised objective.
    pub objective: f64,
    /// Relative feature-matching residual max|μ_D − E_π\[f\]| / max|μ_D| (before penalties).
    pub residual: f64,
    /// ‖θ‖∞.
    pub theta_norm: f64,
}

/// The result of [`maximise`].
#[derive(Clone, Debug)]
pub struct Optimum {
    /// The returned θ (inside the box ‖θ‖∞ ≤ theta_bound): the last iterate, or without
    /// penalties and short of stationarity the one with the smallest residual.
    pub theta: Vec<f64>,
    /// Which stopping rule ended the ascent.
    pub stop: Stop,
    /// The training curve: θ0 first, then one record per iteration.
    pub curve: Vec<Record>,
    /// Objective evaluations done (with L-BFGS, its line-search trials included).
    pub evaluations: usize,
    /// Residual at the returned θ.
    pub residual: f64,
}

fn inf_norm(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// Penalised value and direction.
fn penalised(cfg: &OptimConfig, theta: &[f64], e: &Eval) -> (f64, Vec<f64>) {
    let mut obj = e.objective;
    let mut g = e.direction.clone();
    if cfg.l2 > 0.0 {
        obj -= 0.5 * cfg.l2 * theta.iter().map(|t| t * t).sum::<f64>();
        g.iter_mut().zip(theta).for_each(|(g, t)| *g -= cfg.l2 * t);
    }
    if cfg.l1 > 0.0 {
        obj -= cfg.l1 * theta.iter().map(|t| t.abs()).sum::<f64>();
        g.iter_mut()
            .zip(theta)
            .for_each(|(g, t)| *g -= cfg.l1 * t.signum() * (*t != 0.0) as u8 as f64);
    }
    (obj, g)
}

struct Cached {
    theta: Vec<f64>,
    eval: Eval,
}

/// argmin's view of the objective: minimise the negated penalised objective. Cost and
/// gradient come from one evaluation (cached), errors are kept aside.
struct Neg<'a, F> {
    f: &'a F,
    cfg: &'a OptimConfig,
    cache: &'a Mutex<Vec<Cached>>,
    flags: &'a Flags,
}

impl<F> Clone for Neg<'_, F> {
    fn clone(&self) -> Self {
        Neg {
            f: self.f,
            cfg: self.cfg,
            cache: self.cache,
            flags: self.flags,
        }
    }
}

/// What the objective saw, kept outside argmin's `Problem` (which a failed line search drops).
#[derive(Default)]
struct Flags {
    error: Mutex<Option<Error>>,
    evaluations: Mutex<usize>,
    /// A line-search trial left ‖θ‖∞ ≤ theta_bound (not evaluated).
    out_of_bounds: Mutex<bool>,
}

impl<F: Fn(&[f64]) -> Result<Eval>> Neg<'_, F> {
    fn eval(&self, theta: &[f64]) -> std::result::Result<Eval, argmin::core::Error> {
        {
            let c = self.cache.lock().expect("cache lock");
            if let Some(hit) = c.iter().find(|c| c.theta == theta) {
                return Ok(hit.eval.clone());
            }
        }
        if inf_norm(theta) > self.cfg.theta_bound {
            *self.flags.out_of_bounds.lock().expect("lock") = true;
            return Err(argmin::core::Error::msg("theta bound"));
        }
        *self.flags.evaluations.lock().expect("lock") += 1;
        match (self.f)(theta) {
            Ok(e) => {
                let mut c = self.cache.lock().expect("cache lock");
                if c.len() >= 4 {
                    c.remove(0);
                }
                c.push(Cached {
                    theta: theta.to_vec(),
                    eval: e.clone(),
                });
                Ok(e)
            }
            Err(e) => {
                let msg = e.to_string();
                *self.flags.error.lock().expect("lock") = Some(e);
                Err(argmin::core::Error::msg(msg))
            }
        }
    }
}

impl<F: Fn(&[f64]) -> Result<Eval>> CostFunction for Neg<'_, F> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, theta: &Vec<f64>) -> std::result::Result<f64, argmin::core::Error> {
        let e = self.eval(theta)?;
        Ok(-penalised(self.cfg, theta, &e).0)
    }
}

impl<F: Fn(&[f64]) -> Result<Eval>> Gradient for Neg<'_, F> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, theta: &Vec<f64>) -> std::result::Result<Vec<f64>, argmin::core::Error> {
        let e = self.eval(theta)?;
        Ok(penalised(self.cfg, theta, &e)
            .1
            .into_iter()
            .map(|g| -g)
            .collect())
    }
}

/// Line-search trials per iteration, on average over the patience window, from which a
/// plateau of the residual counts as a stall. An ascent along a gradient accepts its first or
/// second trial; a direction that is no gradient (MaxEnt on stochastic dynamics) exhausts the
/// line search at every iteration of its plateau (docs/design/tabular.md).
pub const STALL_TRIALS: usize = 10;

/// Whether the last `k` iterations stalled: their best residual stayed above 99% of the best
/// before them while their line searches took at least [`STALL_TRIALS`] evaluations each on
/// average (`evaluations[i]`: evaluations done by record i). A plateau of cheap iterations
/// is slow progress (L-BFGS's residual is not monotone), not a stall.
fn plateaued(curve: &[Record], evaluations: &[usize], k: usize) -> bool {
    let n = curve.len();
    n > k && {
        let best = |r: &[Record]| r.iter().map(|r| r.residual).fold(f64::INFINITY, f64::min);
        best(&curve[n - k..]) > 0.99 * best(&curve[..n - k])
            && evaluations[n - 1] - evaluations[n - 1 - k] >= STALL_TRIALS * k
    }
}

/// The iterate to return instead of the last: without penalties the residual is what the
/// learner is after, so an ascent that stopped short of stationarity (no maximiser in reach,
/// a stall, a failed line search) returns its best-matching iterate, which on an objective
/// with no maximiser comes before θ runs off towards the bound. With a penalty the residual
/// is not the criterion, and the last iterate stands.
fn best_instead(
    cfg: &OptimConfig,
    stop: &Stop,
    residual: f64,
    best: (f64, Vec<f64>),
) -> Option<(f64, Vec<f64>)> {
    (*stop != Stop::Stationary && cfg.l2 == 0.0 && cfg.l1 == 0.0 && best.0 < residual)
        .then_some(best)
}

/// Maximise `f` from `theta0`. `scale` = max|μ_D| sets the tolerance's unit.
pub fn maximise<F>(
    f: &F,
    theta0: Vec<f64>,
    scale: f64,
    cfg: &OptimConfig,
    progress: &dyn Progress,
) -> Result<Optimum>
where
    F: Fn(&[f64]) -> Result<Eval>,
{
    cfg.validate()?;
    let unit = scale.max(f64::MIN_POSITIVE);
    progress.set_len(cfg.max_iters as u64);
    let record = |theta: &[f64], e: &Eval| -> (Record, f64) {
        let (obj, g) = penalised(cfg, theta, e);
        (
            Record {
                objective: obj,
                residual: inf_norm(&e.direction) / scale.max(f64::MIN_POSITIVE),
                theta_norm: inf_norm(theta),
            },
            inf_norm(&g) / unit,
        )
    };
    let stalled = |curve: &[Record]| {
        curve.len() > 20 && {
            let (a, b) = (
                curve[curve.len() - 21].objective,
                curve[curve.len() - 1].objective,
            );
            (b - a) <= 1e-13 * a.abs().max(1.0)
        }
    };
    match cfg.optimizer {
        Optimizer::Lbfgs { memory } => {
            let flags = Flags::default();
            let cache = Mutex::new(Vec::new());
            let ev = Neg {
                f,
                cfg,
                cache: &cache,
                flags: &flags,
            };
            let take_err = || {
                flags
                    .error
                    .lock()
                    .ok()
                    .and_then(|mut e| e.take())
                    .unwrap_or_else(|| Error::Numeric("objective evaluation failed".into()))
            };
            let mut problem = Problem::new(ev.clone());
            let ls = MoreThuenteLineSearch::new()
                .with_c(1e-4, cfg.curvature)
                .map_err(|e| Error::Numeric(e.to_string()))?;
            let mut solver: LBFGS<_, Vec<f64>, Vec<f64>, f64> = LBFGS::new(ls, memory)
                .with_tolerance_grad(0.0)
                .and_then(|s| s.with_tolerance_cost(0.0))
                .map_err(|e| Error::Numeric(e.to_string()))?;
            let mut theta = theta0.clone();
            let e0 = ev.eval(&theta).map_err(|_| take_err())?;
            let (r0, g0) = record(&theta, &e0);
            let mut curve = vec![r0];
            let mut evaluations_at = vec![1];
            let mut residual = r0.residual;
            let mut best = (r0.residual, theta.clone());
            if g0 <= cfg.tol {
                return Ok(Optimum {
                    theta,
                    stop: Stop::Stationary,
                    curve,
                    evaluations: 1,
                    residual,
                });
            }
            let state = IterState::new()
                .param(theta0)
                .max_iters(cfg.max_iters as u64);
            let (mut state, _) = match solver.init(&mut problem, state) {
                Ok(s) => s,
                Err(e) => {
                    return Err(flags
                        .error
                        .lock()
                        .ok()
                        .and_then(|mut x| x.take())
                        .unwrap_or_else(|| Error::Numeric(e.to_string())));
                }
            };
            let mut stop = Stop::MaxIters;
            for _ in 0..cfg.max_iters {
                let next = solver.next_iter(&mut problem, state);
                let (mut s, _) = match next {
                    Ok(s) => s,
                    Err(e) => {
                        if let Some(e) = flags.error.lock().ok().and_then(|mut x| x.take()) {
                            return Err(e);
                        }
                        stop = if *flags.out_of_bounds.lock().expect("lock") {
                            Stop::ThetaBound
                        } else {
                            Stop::LineSearch(e.to_string())
                        };
                        break;
                    }
                };
                if s.terminated() {
                    // argmin ends the run this way when the line search fails
                    if let Some(e) = flags.error.lock().ok().and_then(|mut x| x.take()) {
                        return Err(e);
                    }
                    stop = if *flags.out_of_bounds.lock().expect("lock") {
                        Stop::ThetaBound
                    } else {
                        Stop::LineSearch(
                            s.get_termination_reason()
                                .map_or_else(String::new, |r| r.text().to_string()),
                        )
                    };
                    break;
                }
                s.update();
                s.increment_iter();
                progress.inc(1);
                progress.check()?;
                let p = s.get_param().cloned().unwrap_or_default();
                if inf_norm(&p) > cfg.theta_bound {
                    stop = Stop::ThetaBound;
                    break;
                }
                let e = ev.eval(&p).map_err(|_| take_err())?;
                let (r, g) = record(&p, &e);
                if r.residual < best.0 {
                    best = (r.residual, p.clone());
                }
                theta = p;
                residual = r.residual;
                curve.push(r);
                evaluations_at.push(*flags.evaluations.lock().expect("lock"));
                progress.message(&format!(
                    "objective {:.6e}, gap {:.2e}",
                    r.objective, r.residual
                ));
                if g <= cfg.tol {
                    stop = Stop::Stationary;
                    break;
                }
                if stalled(&curve)
                    || cfg
                        .patience
                        .is_some_and(|k| plateaued(&curve, &evaluations_at, k))
                {
                    stop = Stop::Stalled;
                    break;
                }
                state = s;
            }
            let evaluations = *flags.evaluations.lock().expect("lock");
            if let Some(b) = best_instead(cfg, &stop, residual, best) {
                (residual, theta) = b;
            }
            Ok(Optimum {
                theta,
                stop,
                curve,
                evaluations,
                residual,
            })
        }
        Optimizer::Adam { lr } | Optimizer::Gradient { lr } => {
            let adam = matches!(cfg.optimizer, Optimizer::Adam { .. });
            let (b1, b2, eps) = (0.9f64, 0.999f64, 1e-8);
            let (mut m, mut v) = (vec![0.0; theta0.len()], vec![0.0; theta0.len()]);
            let mut theta = theta0;
            let mut e = f(&theta)?;
            let mut evaluations = 1;
            let (r, mut g) = record(&theta, &e);
            let mut curve = vec![r];
            let mut residual = r.residual;
            let mut best = (r.residual, theta.clone());
            let mut stop = Stop::MaxIters;
            for k in 1..=cfg.max_iters {
                if g <= cfg.tol {
                    stop = Stop::Stationary;
                    break;
                }
                let (_, dir) = penalised(cfg, &theta, &e);
                let mut next = theta.clone();
                if adam {
                    let moments = (&mut m[..], &mut v[..]);
                    adam_update(&mut next, &dir, moments, k as u64, lr, (b1, b2, eps), false);
                } else {
                    next.iter_mut().zip(&dir).for_each(|(t, g)| *t += lr * g);
                }
                progress.inc(1);
                progress.check()?;
                if inf_norm(&next) > cfg.theta_bound {
                    stop = Stop::ThetaBound;
                    break;
                }
                theta = next;
                e = f(&theta)?;
                evaluations += 1;
                let (r, gn) = record(&theta, &e);
                g = gn;
                residual = r.residual;
                if r.residual < best.0 {
                    best = (r.residual, theta.clone());
                }
                curve.push(r);
                progress.message(&format!(
                    "objective {:.6e}, gap {:.2e}",
                    r.objective, r.residual
                ));
                if stalled(&curve) && g > cfg.tol {
                    stop = Stop::Stalled;
                    break;
                }
            }
            if g <= cfg.tol {
                stop = Stop::Stationary;
            }
            if let Some(b) = best_instead(cfg, &stop, residual, best) {
                (residual, theta) = b;
            }
            Ok(Optimum {
                theta,
                stop,
                curve,
                evaluations,
                residual,
            })
        }
    }
}

/// One Adam step (Kingma & Ba 2015) in torch's arithmetic, the one copy every learner uses:
/// the moments m ← β₁m + (1 − β₁)g and v ← β₂v + (1 − β₂)g², then each parameter moves by
/// (lr / (1 − β₁ᵗ)) · m / (√v / √(1 − β₂ᵗ) + ε), down the gradient `g` with `descend`, else up
/// the ascent direction `g`. `t` ≥ 1 is the step's number.
pub fn adam_update(
    params: &mut [f64],
    g: &[f64],
    (m, v): (&mut [f64], &mut [f64]),
    t: u64,
    lr: f64,
    (beta1, beta2, eps): (f64, f64, f64),
    descend: bool,
) {
    let t = t.min(i32::MAX as u64) as i32;
    let step = lr / (1.0 - beta1.powi(t));
    let bc2_sqrt = (1.0 - beta2.powi(t)).sqrt();
    let sign = if descend { -1.0 } else { 1.0 };
    adam_moves(params, g, m, v, [beta1, beta2, eps, step, bc2_sqrt, sign]);
}

multiversion! {
    /// [`adam_update`]'s loop (vectorised: it runs over every parameter every step).
    fn adam_moves(p: &mut [f64], g: &[f64], m: &mut [f64], v: &mut [f64], c: [f64; 6])
        => adam_moves_any
}

#[inline(always)]
fn adam_moves_any(p: &mut [f64], g: &[f64], m: &mut [f64], v: &mut [f64], c: [f64; 6]) {
    let [beta1, beta2, eps, step, bc2_sqrt, sign] = c;
    let n = p.len();
    let (g, m, v) = (&g[..n], &mut m[..n], &mut v[..n]);
    for i in 0..n {
        m[i] = beta1 * m[i] + (1.0 - beta1) * g[i];
        v[i] = beta2 * v[i] + (1.0 - beta2) * g[i] * g[i];
        // ±u exactly: multiplying by ±1 only sets the sign.
        p[i] += sign * (step * m[i] / (v[i].sqrt() / bc2_sqrt + eps));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::progress::NoProgress;

    /// A concave quadratic with maximiser (1, −2, 3): every method must find it.
    fn quad(theta: &[f64]) -> Result<Eval> {
        let c = [1.0, -2.0, 3.0];
        let w = [1.0, 10.0, 0.1];
        Ok(Eval {
            objective: -(0..3)
                .map(|i| 0.5 * w[i] * (theta[i] - c[i]).powi(2))
                .sum::<f64>(),
            direction: (0..3).map(|i| -w[i] * (theta[i] - c[i])).collect(),
        })
    }

    #[test]
    fn every_optimizer_finds_a_quadratic_maximum() {
        // Adam with a constant step hovers around the maximiser at about the step size
        for (opt, tol, acc) in [
            (Optimizer::Lbfgs { memory: 5 }, 1e-9, 1e-8),
            (Optimizer::Adam { lr: 0.001 }, 2e-2, 0.2),
            (Optimizer::Gradient { lr: 0.09 }, 1e-6, 1e-5),
        ] {
            let cfg = OptimConfig {
                optimizer: opt,
                max_iters: 50_000,
                tol,
                ..Default::default()
            };
            let o = maximise(&quad, vec![0.0; 3], 1.0, &cfg, &NoProgress).unwrap();
            assert_eq!(o.stop, Stop::Stationary, "{opt:?}");
            for (t, c) in o.theta.iter().zip([1.0, -2.0, 3.0]) {
                assert!((t - c).abs() < acc, "{opt:?}: {:?}", o.theta);
            }
        }
    }

    #[test]
    fn l2_penalty_moves_the_maximum_and_bound_stops_divergence() {
        // maximiser of −½(θ − 1)² − ½ λ θ² is 1 / (1 + λ)
        let f = |t: &[f64]| {
            Ok(Eval {
                objective: -0.5 * (t[0] - 1.0).powi(2),
                direction: vec![1.0 - t[0]],
            })
        };
        let cfg = OptimConfig {
            l2: 1.0,
            tol: 1e-12,
            ..Default::default()
        };
        let o = maximise(&f, vec![0.0], 1.0, &cfg, &NoProgress).unwrap();
        assert!((o.theta[0] - 0.5).abs() < 1e-9, "{:?}", o.theta);
        // a linear objective has no maximiser: the bound must stop it with θ inside the box
        let lin = |t: &[f64]| {
            Ok(Eval {
                objective: t[0],
                direction: vec![1.0],
            })
        };
        for opt in [
            Optimizer::Lbfgs { memory: 5 },
            Optimizer::Gradient { lr: 1.0 },
        ] {
            let cfg = OptimConfig {
                optimizer: opt,
                theta_bound: 50.0,
                ..Default::default()
            };
            let o = maximise(&lin, vec![0.0], 1.0, &cfg, &NoProgress).unwrap();
            assert!(
                matches!(o.stop, Stop::ThetaBound | Stop::LineSearch(_)),
                "{:?}",
                o.stop
            );
            assert!(
                o.theta[0].is_finite() && o.theta[0] <= 50.0,
                "{:?}",
                o.theta
            );
        }
    }
}
