//! Apprenticeship learning by max-margin (Abbeel & Ng 2004, §3), a second-order-cone program
//! per round solved by clarabel.
//!
//! Starting from π_0 (greedy for r = 0), round i solves
//!
//! ```text
//! max_{t, w} t   s.t.  wᵀ μ_E ≥ wᵀ μ_j + t  (j < i),   ‖w‖₂ ≤ 1
//! ```
//!
//! stops when t_i ≤ ε, else adds π_i = hard-optimal for r = F w_i. At the end the mixture
//! weights λ of the policies found are the QP min ‖μ_E − Σ_j λ_j μ_j‖² over the simplex.
//! The reward written is w of the round whose policy comes closest to μ_E (as in
//! [`super::projection`]).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SecondOrderConeT,
    SolverStatus, SupportedConeT, ZeroConeT,
};
use ndarray::Array1;

use super::optim::{Record, Stop};
use super::projection::{norm2, optimal_feature_counts};
use super::{FitLog, Fitted, InitDist, Learner, Target, reward_of};
use crate::demos::Trajectories;
use crate::error::{Error, Result};
use crate::mdp::Mdp;
use crate::progress::Progress;

/// Settings of the max-margin method.
#[derive(Clone, Debug, PartialEq)]
pub struct MaxMarginConfig {
    /// Most rounds (hard plannings, one SOCP each).
    pub max_rounds: usize,
    /// Stop when the margin t ≤ tol · ‖μ_E‖₂.
    pub tol: f64,
    /// Which initial distribution to plan from.
    pub init: InitDist,
}

impl Default for MaxMarginConfig {
    fn default() -> Self {
        MaxMarginConfig {
            max_rounds: 100,
            tol: 1e-3,
            init: InitDist::Mdp,
        }
    }
}

/// The max-margin method.
#[derive(Clone, Debug, Default)]
pub struct MaxMargin {
    /// Its settings.
    pub config: MaxMarginConfig,
}

fn settings() -> clarabel::solver::DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .build()
        .expect("static settings")
}

fn solved(status: SolverStatus) -> bool {
    matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved)
}

/// max t s.t. wᵀ(μ_E − μ_j) ≥ t, ‖w‖ ≤ 1. Variables x = (w, t).
pub fn max_margin_step(mu_e: &Array1<f64>, mus: &[Array1<f64>]) -> Result<(Array1<f64>, f64)> {
    let d = mu_e.len();
    let k = mus.len();
    let n = d + 1;
    let p = CscMatrix::<f64>::zeros((n, n));
    let mut q = vec![0.0; n];
    q[d] = -1.0;
    // rows 0..k: −(μ_E − μ_j)ᵀ w + t + s = 0, s ≥ 0; rows k..k+d+1: SOC (1, w).
    let (mut ii, mut jj, mut vv) = (Vec::new(), Vec::new(), Vec::new());
    for (j, mu) in mus.iter().enumerate() {
        for c in 0..d {
            let g = mu_e[c] - mu[c];
            if g != 0.0 {
                ii.push(j);
                jj.push(c);
                vv.push(-g);
            }
        }
        ii.push(j);
        jj.push(d);
        vv.push(1.0);
    }
    for c in 0..d {
        ii.push(k + 1 + c);
        jj.push(c);
        vv.push(-1.0);
    }
    let a = CscMatrix::new_from_triplets(k + d + 1, n, ii, jj, vv);
    let mut b = vec![0.0; k + d + 1];
    b[k] = 1.0;
    let cones: Vec<SupportedConeT<f64>> = vec![NonnegativeConeT(k), SecondOrderConeT(d + 1)];
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings())
        .map_err(|e| Error::Numeric(format!("max-margin SOCP: {e:?}")))?;
    solver.solve();
    if !solved(solver.solution.status) {
        return Err(Error::Numeric(format!(
            "max-margin SOCP: {:?}",
            solver.solution.status
        )));
    }
    let x = &solver.solution.x;
    Ok((Array1::from(x[..d].to_vec()), x[d]))
}

/// min ‖μ_E − Σ_j λ_j μ_j‖² over the simplex (the mixture closest to the demonstrations).
pub fn closest_mixture(mu_e: &Array1<f64>, mus: &[Array1<f64>]) -> Result<Vec<f64>> {
    let k = mus.len();
    // P = MᵀM (upper triangle), q = −Mᵀ μ_E.
    let (mut ii, mut jj, mut vv) = (Vec::new(), Vec::new(), Vec::new());
    for c in 0..k {
        for r in 0..=c {
            ii.push(r);
            jj.push(c);
            vv.push(mus[r].dot(&mus[c]));
        }
    }
    let p = CscMatrix::new_from_triplets(k, k, ii, jj, vv);
    let q: Vec<f64> = mus.iter().map(|m| -m.dot(mu_e)).collect();
    // row 0: Σλ = 1 (zero cone); rows 1..=k: −λ + s = 0, s ≥ 0.
    let (mut ii, mut jj, mut vv) = (Vec::new(), Vec::new(), Vec::new());
    for c in 0..k {
        ii.push(0);
        jj.push(c);
        vv.push(1.0);
        ii.push(1 + c);
        jj.push(c);
        vv.push(-1.0);
    }
    let a = CscMatrix::new_from_triplets(k + 1, k, ii, jj, vv);
    let mut b = vec![0.0; k + 1];
    b[0] = 1.0;
    let cones: Vec<SupportedConeT<f64>> = vec![ZeroConeT(1), NonnegativeConeT(k)];
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings())
        .map_err(|e| Error::Numeric(format!("mixture QP: {e:?}")))?;
    solver.solve();
    if !solved(solver.solution.status) {
        return Err(Error::Numeric(format!(
            "mixture QP: {:?}",
            solver.solution.status
        )));
    }
    let mut l: Vec<f64> = solver.solution.x.iter().map(|v| v.max(0.0)).collect();
    let s: f64 = l.iter().sum();
    l.iter_mut().for_each(|v| *v /= s);
    Ok(l)
}

impl Learner for MaxMargin {
    fn name(&self) -> &'static str {
        "max-margin"
    }

    fn fit(&self, mdp: &Mdp, demos: &Trajectories, progress: &dyn Progress) -> Result<Fitted> {
        let cfg = &self.config;
        let target = Target::new(mdp, demos, cfg.init)?;
        let d = mdp.features.dim();
        let mu_e = target.mu.clone();
        let scale = norm2(&mu_e).max(f64::MIN_POSITIVE);
        let eps = cfg.tol * scale;
        progress.set_len(cfg.max_rounds as u64);
        let w0 = Array1::<f64>::zeros(d);
        let mut mus = vec![optimal_feature_counts(
            mdp,
            &target,
            &reward_of(&mdp.features, w0.view()),
        )?];
        let mut best = (norm2(&(&mu_e - &mus[0])), w0);
        let mut curve = Vec::new();
        let mut stop = Stop::Rounds(format!("{} rounds", cfg.max_rounds));
        for _ in 0..cfg.max_rounds {
            let (w, t) = max_margin_step(&mu_e, &mus)?;
            curve.push(Record {
                objective: t,
                residual: t / scale,
                theta_norm: w.iter().fold(0.0, |m, v| m.max(v.abs())),
            });
            progress.message(&format!("margin {t:.3e}"));
            if t <= eps {
                stop = Stop::Rounds(format!("margin ≤ {:.1e} · ‖μ_E‖", cfg.tol));
                break;
            }
            let mu = optimal_feature_counts(mdp, &target, &reward_of(&mdp.features, w.view()))?;
            progress.inc(1);
            progress.check()?;
            let gap = norm2(&(&mu_e - &mu));
            if gap < best.0 {
                best = (gap, w.clone());
            }
            mus.push(mu);
        }
        let weights = closest_mixture(&mu_e, &mus)?;
        let mut bar = Array1::<f64>::zeros(d);
        for (l, m) in weights.iter().zip(&mus) {
            bar.scaled_add(*l, m);
        }
        let residual = norm2(&(&mu_e - &bar)) / scale;
        let theta = best.1;
        Ok(Fitted {
            reward: reward_of(&mdp.features, theta.view()),
            theta,
            log: FitLog {
                algo: "max-margin",
                stop,
                matched: residual <= cfg.tol,
                residual,
                evaluations: mus.len(),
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
