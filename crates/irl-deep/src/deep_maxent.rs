//! Deep MaxEnt IRL (Wulfmeier, Ondrúška & Posner 2015): the MaxEnt likelihood of the
//! demonstrations with a neural reward r_φ(s) = g_φ(f_s) over the state features.
//!
//! The lecture's gradient does not care how r is parametrised: with respect to the reward
//! of each state it is the gap between the demonstrations' state visitation and the soft
//! planner's, ∂L/∂r(s) = μ_D(s) − E_{π_r}[μ(s)]. The network's gradient is that gap pulled
//! back through the network, ∂L/∂φ = J_φᵀ (μ_D − E\[μ\]): one soft plan (the causal recursion
//! by default, as Wulfmeier's value iteration) and one VJP per step, Adam ascending.
//! A linear reward can only draw what the features draw; objectworld's reward (an AND of
//! two distance tests) is the standard case where the network's non-linearity pays.
//! One-hot (tabular) states are the identity batch, [`Mlp::forward_identity`]: the S×S input
//! is never built, so a network over 10⁶ one-hot states costs its parameters only.

use irl::demos::Trajectories;
use irl::learn::{FitLog, Fitted, InitDist, Learner, Record, Stop};
use irl::plan::{FinalState, Keys, Method, PlanConfig, soft_plan};
use irl::{Error, Features, Mdp, NoProgress, Progress, Result};
use ndarray::{Array1, Array2, ArrayView2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::checkpoint::{Checkpoint, State, Stateful};
use crate::nn::{Adam, AdamConfig, Init, Mlp};

/// Settings of deep MaxEnt IRL (Wulfmeier et al. 2015 used two hidden layers and Adam).
#[derive(Clone, Debug, PartialEq)]
pub struct DeepMaxEntConfig {
    /// Hidden layer widths of the reward network (tanh between layers). Default three of 16:
    /// on the tour's world it beat two of 32 at every number of demonstrations, most on new
    /// worlds (docs/design/defaults.md).
    pub hidden: Vec<usize>,
    /// Adam step size.
    pub lr: f64,
    /// L2 weight decay λ on the network parameters (the objective loses λ/2 ‖φ‖²).
    /// Default 1e-2: the best EVD on the tour's world of 1e-4, 1e-2 and 3e-2
    /// (docs/design/defaults.md).
    pub weight_decay: f64,
    /// Gradient steps (one soft plan each).
    pub iterations: usize,
    /// Stop early when max|μ_D − E\[μ\]| / max|μ_D| ≤ tol.
    pub tol: f64,
    /// The planner's recursion: causal (default) or the lecture's MaxEnt Z recursion.
    pub method: Method,
    /// Initial distribution to plan from (default: the demonstrations' first states, which did
    /// better than the MDP's on the tour's world; docs/design/defaults.md).
    pub init: InitDist,
    /// Seed of the network's initialisation.
    pub seed: u64,
    /// Whether the final state's features count (default: yes, as the tabular learners).
    pub final_state: FinalState,
}

impl Default for DeepMaxEntConfig {
    fn default() -> Self {
        DeepMaxEntConfig {
            hidden: vec![16, 16, 16],
            lr: 1e-2,
            weight_decay: 1e-2,
            iterations: 500,
            tol: 1e-3,
            method: Method::Causal,
            init: InitDist::Demos,
            seed: 0,
            final_state: FinalState::Rewarded,
        }
    }
}

impl DeepMaxEntConfig {
    /// Check the settings; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::invalid(format!("deep-maxent: {m}")));
        if self.hidden.contains(&0) {
            return bad(format!(
                "hidden widths {:?}: expected every width ≥ 1",
                self.hidden
            ));
        }
        if !(self.lr > 0.0 && self.lr.is_finite()) {
            return bad(format!("lr = {}: expected a finite number > 0", self.lr));
        }
        if !(self.weight_decay >= 0.0 && self.weight_decay.is_finite()) {
            return bad(format!(
                "weight_decay = {}: expected a finite number ≥ 0",
                self.weight_decay
            ));
        }
        if self.iterations == 0 {
            return bad("iterations = 0: expected at least 1".into());
        }
        if !(self.tol >= 0.0 && self.tol.is_finite()) {
            return bad(format!("tol = {}: expected a finite number ≥ 0", self.tol));
        }
        Ok(())
    }
}

/// Deep MaxEnt IRL.
#[derive(Clone, Debug, Default)]
pub struct DeepMaxEnt {
    /// The settings.
    pub config: DeepMaxEntConfig,
    /// Save the fit every few steps (or go on from the last save).
    pub checkpoint: Option<Checkpoint>,
}

/// A fitted reward network with the reward it gives every state.
pub struct FittedNet {
    /// The reward r(s) of every state and the fit's log (`theta` is empty).
    pub fitted: Fitted,
    /// The reward network r_φ over the state features (one-hot states: S inputs).
    pub net: Mlp,
}

/// The network's reward for every state: over the dense features, or over one-hot states
/// (the identity batch, never built: the first layer gathers its column s).
fn forward<'w>(
    net: &Mlp,
    features: &Features,
    ws: &'w mut crate::nn::Workspace,
) -> ArrayView2<'w, f64> {
    match features {
        Features::Dense(f) => net.forward(f.view(), ws),
        Features::OneHot(_) => net.forward_identity(ws),
    }
}

/// The soft planner's discounted state visitation over the acting steps t < H (or all t for
/// an infinite horizon), and log Z = E_{s0}[V_0(s0)], for reward `r`.
pub fn soft_visitation(
    mdp: &Mdp,
    r: &[f64],
    initial: &[f64],
    method: Method,
    final_state: FinalState,
) -> Result<(f64, Array1<f64>)> {
    let cfg = PlanConfig {
        method,
        final_state,
        keys: Keys {
            v: true,
            d: mdp.horizon.is_some() && final_state == FinalState::Unrewarded,
            dcum: true,
            ..Keys::NONE
        },
        ..PlanConfig::for_mdp(mdp)
    };
    let plan = soft_plan(&mdp.transitions, r, initial, &cfg, &NoProgress)?;
    let missing = || Error::Numeric("the planner returned fewer outputs than asked".into());
    let v = plan.v.as_ref().ok_or_else(missing)?;
    let log_z = v.row(0).iter().zip(initial).map(|(v, d)| v * d).sum();
    let mut occ = plan.dcum.ok_or_else(missing)?;
    if let (Some(h), Some(d), FinalState::Unrewarded) = (mdp.horizon, plan.d.as_ref(), final_state)
    {
        // Dcum counts s_0 .. s_H; this likelihood counts the states acted in, s_0 .. s_{H-1}.
        let w = mdp.discount.powi(h as i32);
        occ.zip_mut_with(&d.row(h), |o, &x| *o -= w * x);
    }
    Ok((log_z, occ))
}

impl DeepMaxEnt {
    /// Fit, returning the network too.
    pub fn fit_net(
        &self,
        mdp: &Mdp,
        demos: &Trajectories,
        progress: &dyn Progress,
    ) -> Result<FittedNet> {
        let c = &self.config;
        c.validate()?;
        let n = mdp.n_states();
        if mdp.horizon.is_none() && mdp.discount.partial_cmp(&1.0) != Some(std::cmp::Ordering::Less)
        {
            return Err(Error::invalid(
                "the MDP has no horizon and discount 1: give a finite horizon (--horizon) or a discount below 1 (--discount)",
            ));
        }
        demos.validate_tabular(mdp, mdp.horizon)?;
        let not_tabular = || Error::invalid(format!("{}: expected tabular states", demos.source()));
        let final_state = if mdp.horizon.is_some() {
            c.final_state
        } else {
            FinalState::Unrewarded
        };
        let mu_d = demos
            .occupancy(n, mdp.discount, final_state == FinalState::Unrewarded)
            .ok_or_else(not_tabular)?;
        let initial = match c.init {
            InitDist::Mdp => mdp.initial.clone(),
            InitDist::Demos => demos.initial_distribution(n).ok_or_else(not_tabular)?,
        };
        let initial = initial.as_slice().expect("contiguous").to_vec();
        let n_in = mdp.features.dim();
        let mut sizes = vec![n_in];
        sizes.extend(&c.hidden);
        sizes.push(1);
        crate::nn::ensure_fits(n_in, &c.hidden, 1)?;
        let mut rng = ChaCha8Rng::seed_from_u64(c.seed);
        let mut net = Mlp::new(&sizes, Init::value(), &mut rng);
        let mut adam = Adam::new(
            net.n_params(),
            AdamConfig {
                lr: c.lr,
                ..AdamConfig::default()
            },
        );
        let mut ws = net.workspace();
        let mut grad = vec![0.0; net.n_params()];
        let mut dout = Array2::<f64>::zeros((n, 1));
        let scale = mu_d
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()))
            .max(f64::MIN_POSITIVE);
        let mut curve = Vec::with_capacity(c.iterations.min(1 << 16));
        let mut stop = Stop::MaxIters;
        progress.set_len(c.iterations as u64);
        let mut reward = Array1::zeros(n);
        let made_by = format!(
            "deep-maxent\n{c:?}\nstates {n}, features {n_in}, horizon {:?}, discount {}\nstarts and demonstrations {:016x}",
            mdp.horizon,
            mdp.discount,
            crate::checkpoint::fingerprint(mu_d.iter().chain(&initial).map(|v| v.to_bits()))
        );
        let total = c.iterations as u64;
        let mut start = 0;
        if let Some(st) = Checkpoint::resume(self.checkpoint.as_ref(), &made_by)? {
            start = st.count("loop.steps", total)?;
            net.load_state("net", &st)?;
            adam.load_state("adam", &st)?;
            let v = st.floats("loop.curve", 3 * start as usize)?;
            curve = v
                .chunks(3)
                .map(|r| Record {
                    objective: r[0],
                    residual: r[1],
                    theta_norm: r[2],
                })
                .collect();
            progress.inc(start);
        }
        for done in start..total {
            if let Some(k) = &self.checkpoint
                && done > start
                && k.due(done, total)
            {
                let mut st = State::new();
                st.put_count("loop.steps", done);
                net.save_state("net", &mut st);
                adam.save_state("adam", &mut st);
                let v: Vec<f64> = curve
                    .iter()
                    .flat_map(|r| [r.objective, r.residual, r.theta_norm])
                    .collect();
                st.put("loop.curve", &v);
                k.save(st, &made_by)?;
            }
            reward.assign(&forward(&net, &mdp.features, &mut ws).column(0));
            let (log_z, occ) = soft_visitation(
                mdp,
                reward.as_slice().expect("contiguous"),
                &initial,
                c.method,
                final_state,
            )?;
            // ascent direction on r: μ_D − E[μ]; Adam descends, so pull back its negative
            let mut residual = 0.0f64;
            for s in 0..n {
                let g = mu_d[s] - occ[s];
                residual = residual.max(g.abs());
                dout[[s, 0]] = -g;
            }
            let residual = residual / scale;
            let phi_sq: f64 = net.params().iter().map(|p| p * p).sum();
            let objective = mu_d.dot(&reward) - log_z - 0.5 * c.weight_decay * phi_sq;
            curve.push(Record {
                objective,
                residual,
                theta_norm: reward.iter().fold(0.0f64, |m, v| m.max(v.abs())),
            });
            progress.inc(1);
            progress.check()?;
            progress.message(&format!("residual {residual:.2e}"));
            if !objective.is_finite() {
                return Err(Error::Numeric("deep-maxent: objective not finite".into()));
            }
            if residual <= c.tol {
                stop = Stop::Stationary;
                break;
            }
            net.vjp(&mut ws, dout.view(), &mut grad, None);
            for (g, p) in grad.iter_mut().zip(net.params()) {
                *g += c.weight_decay * p;
            }
            adam.step(net.params_mut(), &mut grad);
        }
        reward.assign(&forward(&net, &mdp.features, &mut ws).column(0));
        let (_, occ) = soft_visitation(
            mdp,
            reward.as_slice().expect("contiguous"),
            &initial,
            c.method,
            final_state,
        )?;
        let residual = (&mu_d - &occ).iter().fold(0.0f64, |m, v| m.max(v.abs())) / scale;
        let matched = residual <= c.tol;
        let mut warnings = Vec::new();
        if !matched {
            let w = format!(
                "deep-maxent: feature matching not reached after {} steps (relative residual {residual:.3e} > {:.1e})",
                curve.len(),
                c.tol
            );
            progress.warn(&w);
            warnings.push(w);
        }
        Ok(FittedNet {
            fitted: Fitted {
                reward,
                theta: Array1::zeros(0),
                log: FitLog {
                    algo: "deep-maxent",
                    stop,
                    matched,
                    residual,
                    curve,
                    evaluations: c.iterations,
                    mixture: None,
                    warnings,
                    final_state,
                    l2: None,
                    l2_selection: None,
                },
            },
            net,
        })
    }
}

impl Learner for DeepMaxEnt {
    fn name(&self) -> &'static str {
        "deep-maxent"
    }

    fn fit(&self, mdp: &Mdp, demos: &Trajectories, progress: &dyn Progress) -> Result<Fitted> {
        Ok(self.fit_net(mdp, demos, progress)?.fitted)
    }
}

/// The reward a network gives states with features `x` (S, d).
pub fn reward_of_net(net: &Mlp, x: ArrayView2<'_, f64>) -> Array1<f64> {
    net.predict(x).column(0).to_owned()
}

#[cfg(test)]
mod tests {
    use super::*;
    use irl::demos::{Teacher, sample, teacher_policy};
    use irl::worlds::{GridFeatures, GridReward, GridworldConfig, gridworld};

    fn world() -> Mdp {
        gridworld(&GridworldConfig {
            size: 6,
            slip: 0.1,
            reward: GridReward::Goal,
            features: GridFeatures::Coords,
            horizon: Some(12),
            ..GridworldConfig::default()
        })
        .unwrap()
    }

    /// The analytic gradient of the (unpenalised) likelihood equals finite differences of
    /// Σ μ_D r_φ − log Z(r_φ), through the network.
    #[test]
    fn gradient_matches_finite_differences() {
        let mdp = world();
        let truth = mdp.reward.clone().unwrap();
        let pol = teacher_policy(&mdp, &truth, &Teacher::default()).unwrap();
        let demos = sample(&mdp, &pol, 50, 12, 3, None, true, &NoProgress).unwrap();
        let mu_d = demos.occupancy(mdp.n_states(), 1.0, true).unwrap();
        let x = match &mdp.features {
            Features::Dense(f) => f.clone(),
            Features::OneHot(_) => unreachable!("coordinate features"),
        };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut net = Mlp::new(&[x.ncols(), 8, 1], Init::value(), &mut rng);
        let init = mdp.initial.to_vec();
        let objective = |net: &Mlp| {
            let r = reward_of_net(net, x.view());
            let (log_z, _) = soft_visitation(
                &mdp,
                r.as_slice().unwrap(),
                &init,
                Method::Causal,
                FinalState::Unrewarded,
            )
            .unwrap();
            mu_d.dot(&r) - log_z
        };
        let mut ws = net.workspace();
        let r = net.forward(x.view(), &mut ws).column(0).to_owned();
        let (_, occ) = soft_visitation(
            &mdp,
            r.as_slice().unwrap(),
            &init,
            Method::Causal,
            FinalState::Unrewarded,
        )
        .unwrap();
        let dout = (&mu_d - &occ).insert_axis(ndarray::Axis(1));
        let mut grad = vec![0.0; net.n_params()];
        net.vjp(&mut ws, dout.view(), &mut grad, None);
        let eps = 1e-6;
        let mut worst = 0.0f64;
        for (k, &g) in grad.iter().enumerate() {
            let p = net.params()[k];
            net.params_mut()[k] = p + eps;
            let up = objective(&net);
            net.params_mut()[k] = p - eps;
            let down = objective(&net);
            net.params_mut()[k] = p;
            let fd = (up - down) / (2.0 * eps);
            worst = worst.max((fd - g).abs());
        }
        let scale = grad.iter().fold(0.0f64, |m, g| m.max(g.abs()));
        assert!(scale > 1e-3, "a trivial gradient tests nothing ({scale})");
        assert!(
            worst < 1e-7 * scale,
            "gradient error {worst} at scale {scale}"
        );
    }

    /// With coordinate features (a linear reward cannot place a corner goal), the network
    /// recovers a reward whose greedy policy is near-optimal for the true one.
    #[test]
    fn learns_a_goal_reward_from_coordinates() {
        let mdp = world();
        let truth = mdp.reward.clone().unwrap();
        let pol = teacher_policy(
            &mdp,
            &truth,
            &Teacher::Soft {
                beta: 5.0,
                method: Method::Causal,
            },
        )
        .unwrap();
        let demos = sample(&mdp, &pol, 200, 12, 7, None, true, &NoProgress).unwrap();
        let learner = DeepMaxEnt::default();
        let fit = learner.fit(&mdp, &demos, &NoProgress).unwrap();
        assert!(fit.reward.iter().all(|r| r.is_finite()));
        let first = fit.log.curve.first().unwrap().residual;
        assert!(
            fit.log.residual < 0.5 * first,
            "residual {} from {first}",
            fit.log.residual
        );
        let evd = irl::metrics::evd(&mdp, &truth, &fit.reward).unwrap();
        let v_star = irl::metrics::evd(&mdp, &truth, &Array1::zeros(mdp.n_states())).unwrap();
        assert!(
            evd <= 0.1 * v_star.max(1e-9),
            "EVD {evd} vs {v_star} for a zero reward"
        );
    }

    /// Stopped at step 13 after saves every 5 steps, then resumed: the fit of a run never
    /// stopped, bit for bit.
    #[test]
    fn a_resumed_fit_is_the_uninterrupted_one() {
        let mdp = world();
        let truth = mdp.reward.clone().unwrap();
        let pol = teacher_policy(&mdp, &truth, &Teacher::default()).unwrap();
        let demos = sample(&mdp, &pol, 50, 12, 5, None, true, &NoProgress).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let ck = Checkpoint {
            dir: dir.path().to_path_buf(),
            every: 5,
            resume: false,
        };
        let mut learner = DeepMaxEnt {
            config: DeepMaxEntConfig {
                iterations: 30,
                tol: 0.0,
                ..DeepMaxEntConfig::default()
            },
            checkpoint: None,
        };
        let whole = learner.fit(&mdp, &demos, &NoProgress).unwrap();
        learner.checkpoint = Some(ck.clone());
        let stopped = learner.fit(&mdp, &demos, &crate::checkpoint::StopAfter::new(13));
        assert!(matches!(stopped, Err(Error::Interrupted)));
        learner.checkpoint = Some(Checkpoint { resume: true, ..ck });
        let resumed = learner.fit(&mdp, &demos, &NoProgress).unwrap();
        assert_eq!(resumed.reward, whole.reward);
        assert_eq!(resumed.log.curve, whole.log.curve);
        // Other settings: refused.
        learner.config.lr *= 2.0;
        let e = learner
            .fit(&mdp, &demos, &NoProgress)
            .unwrap_err()
            .to_string();
        assert!(e.contains("other settings"), "{e}");
    }

    /// One-hot states (the identity batch) fit exactly as dense identity features do.
    #[test]
    fn one_hot_states_fit_as_the_dense_identity() {
        let mut mdp = world();
        let truth = mdp.reward.clone().unwrap();
        let pol = teacher_policy(&mdp, &truth, &Teacher::default()).unwrap();
        let demos = sample(&mdp, &pol, 50, 12, 5, None, true, &NoProgress).unwrap();
        let learner = DeepMaxEnt {
            config: DeepMaxEntConfig {
                iterations: 30,
                ..DeepMaxEntConfig::default()
            },
            checkpoint: None,
        };
        let n = mdp.n_states();
        mdp.features = Features::OneHot(n);
        let one_hot = learner.fit(&mdp, &demos, &NoProgress).unwrap();
        mdp.features = Features::Dense(Array2::eye(n));
        let dense = learner.fit(&mdp, &demos, &NoProgress).unwrap();
        assert_eq!(one_hot.reward, dense.reward);
        assert_eq!(one_hot.log.curve.len(), 30);
    }
}
