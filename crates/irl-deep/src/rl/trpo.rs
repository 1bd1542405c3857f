//! Trust region policy optimisation (Schulman et al. 2015) with GAE advantages: the
//! entropy-regularised policy gradient that GAIL uses as its generator.
//!
//! Per update, on the whole batch: the surrogate L(θ) = mean ρ_θ A + c_H·mean H(π_θ) and its
//! gradient g; the natural direction s = (F + damping·I)⁻¹ g by conjugate gradient on the
//! exact Fisher-vector product of the mean KL; the step β·s with β = √(2δ / sᵀFs) at the
//! trust region's edge; a backtracking line search that keeps it only where the mean
//! KL(π_old ‖ π_new) ≤ δ and L improves. The value function is fitted by Adam epochs on the
//! returns. [`Trpo::update`] works on any collected batch, so a caller with its own rewards
//! (GAIL) can use it directly.

use ndarray::{Array1, Array2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use irl::{Progress, Result};

use crate::checkpoint::{State, Stateful};

use crate::nn::{Adam, AdamConfig, Workspace, shuffle};
use crate::policy::{Policy, PolicyWorkspace, ValueNet};
use crate::rl::cg::{conjugate_gradient, dot};
use crate::rl::config::TrpoConfig;
use crate::rl::linesearch::{LineSearch, backtracking_line_search, trust_region_scale};
use crate::rl::objectives::normalize_advantages;
use crate::rl::rollout::{RewardSource, RolloutBuffer};
use crate::rl::{Trained, UpdateStats};

/// TRPO's learner state: policy, value function, the value optimiser and scratch buffers.
pub struct Trpo {
    /// The settings.
    pub cfg: TrpoConfig,
    /// The policy π_θ, over network inputs.
    pub policy: Policy,
    /// The value function V, over network inputs.
    pub value: ValueNet,
    val_adam: Adam,
    rng: ChaCha8Rng,
    pws: PolicyWorkspace,
    vws: Workspace,
}

/// The surrogate mean(ρ A) + c_H mean(H) from log-probs and entropies.
fn surrogate(lp: &[f64], lp_old: &[f64], adv: &[f64], ent: &[f64], ent_coef: f64) -> f64 {
    let n = lp.len() as f64;
    let s: f64 = lp
        .iter()
        .zip(lp_old)
        .zip(adv)
        .map(|((l, o), a)| (l - o).exp() * a)
        .sum();
    (s + ent_coef * ent.iter().sum::<f64>()) / n
}

impl Trpo {
    /// A learner on `policy` and `value`; the value fit's minibatches are shuffled from `seed`.
    pub fn new(cfg: TrpoConfig, policy: Policy, value: ValueNet, seed: u64) -> Self {
        let adam = AdamConfig {
            lr: cfg.learning_rate,
            ..AdamConfig::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream((1 << 32) + 2);
        Trpo {
            val_adam: Adam::new(value.net.n_params(), adam),
            pws: policy.workspace(),
            vws: Workspace::default(),
            rng,
            cfg,
            policy,
            value,
        }
    }

    /// One TRPO step of the policy and the value-function fit on a collected batch.
    pub fn update(&mut self, buf: &RolloutBuffer) -> UpdateStats {
        let mut stats = self.policy_step(buf);
        let (vl, steps) = self.fit_value(buf);
        stats.value_loss = vl;
        stats.updates = steps;
        stats
    }

    /// The natural-gradient step with the KL-bounded line search (the policy only).
    pub fn policy_step(&mut self, buf: &RolloutBuffer) -> UpdateStats {
        let cfg = self.cfg.clone();
        let n = buf.len();
        let x = buf.x.view();
        let acts = buf.acts.view();
        let mut adv = buf.advantages.clone();
        if cfg.normalize_advantage {
            normalize_advantages(&mut adv);
        }
        let theta0 = self.policy.params();
        let np = theta0.len();
        let old = self.policy.dist(x, &mut self.pws);
        let (lp0, ent0) = {
            let (l, e) = self.policy.logp_entropy(x, acts, &mut self.pws);
            (l.to_vec(), e.to_vec())
        };
        let surr0 = surrogate(&lp0, &buf.logp, &adv, &ent0, cfg.ent_coef);
        let inv_n = 1.0 / n as f64;
        let c_logp: Array1<f64> = (0..n)
            .map(|i| (lp0[i] - buf.logp[i]).exp() * adv[i] * inv_n)
            .collect();
        let c_ent = Array1::from_elem(n, cfg.ent_coef * inv_n);
        let mut g = vec![0.0; np];
        self.policy
            .backward(&mut self.pws, acts, c_logp.view(), c_ent.view(), &mut g);
        let grad_norm = dot(&g, &g).sqrt();

        let mut s = vec![0.0; np];
        let s_f_s = {
            let mut fisher = self.policy.fisher(x);
            let damping = cfg.cg_damping;
            let mut fvp = |v: &[f64], out: &mut [f64]| {
                fisher.apply(v, out);
                for (o, vi) in out.iter_mut().zip(v) {
                    *o += damping * vi;
                }
            };
            conjugate_gradient(&mut fvp, &g, cfg.cg_max_steps, 1e-10, &mut s);
            let mut fs = vec![0.0; np];
            fvp(&s, &mut fs);
            dot(&s, &fs)
        };
        let beta = trust_region_scale(s_f_s, cfg.max_kl);
        let full: Vec<f64> = s.iter().map(|v| beta * v).collect();
        let expected = dot(&g, &full);
        let ls = LineSearch {
            max_kl: cfg.max_kl,
            shrink: cfg.line_search_shrinking_factor,
            max_backtracks: cfg.line_search_max_iter,
            accept_ratio: 0.0,
        };
        let mut theta = theta0.clone();
        let policy = &mut self.policy;
        let pws = &mut self.pws;
        let outcome = backtracking_line_search(&ls, expected, |frac| {
            for ((t, t0), f) in theta.iter_mut().zip(&theta0).zip(&full) {
                *t = t0 + frac * f;
            }
            policy.set_params(&theta);
            let (lp, ent) = {
                let (l, e) = policy.logp_entropy(x, acts, pws);
                (l.to_vec(), e.to_vec())
            };
            let surr = surrogate(&lp, &buf.logp, &adv, &ent, cfg.ent_coef);
            let new = policy.dist(x, pws);
            let kl = old.kl(&new).mean().unwrap_or(0.0);
            (surr - surr0, kl)
        });
        if outcome.fraction.is_none() {
            self.policy.set_params(&theta0);
        }
        UpdateStats {
            policy_loss: -surr0,
            entropy: ent0.iter().sum::<f64>() * inv_n,
            approx_kl: if outcome.fraction.is_some() {
                outcome.kl
            } else {
                0.0
            },
            grad_norm,
            step_fraction: outcome.fraction.unwrap_or(0.0),
            samples: n,
            ..UpdateStats::default()
        }
    }

    /// Fit V to the batch's returns: `n_critic_updates` epochs of shuffled minibatches of
    /// mean squared error, Adam. Returns (mean loss of the last epoch, gradient steps).
    pub fn fit_value(&mut self, buf: &RolloutBuffer) -> (f64, usize) {
        let n = buf.len();
        let mb = self.cfg.batch_size.min(n);
        let obs_dim = buf.x.ncols();
        let mut idx: Vec<usize> = (0..n).collect();
        let mut x = Array2::<f64>::zeros((mb, obs_dim));
        let mut dv = Array1::<f64>::zeros(mb);
        let mut gv = vec![0.0; self.value.net.n_params()];
        let mut last = 0.0;
        let mut steps = 0;
        for _ in 0..self.cfg.n_critic_updates {
            shuffle(&mut idx, &mut self.rng);
            let mut loss = 0.0;
            for chunk in idx.chunks(mb) {
                let m = chunk.len();
                for (r, &k) in chunk.iter().enumerate() {
                    x.row_mut(r).assign(&buf.x.row(k));
                }
                let inv_m = 1.0 / m as f64;
                {
                    let v = self
                        .value
                        .forward(x.slice(ndarray::s![..m, ..]), &mut self.vws);
                    for (r, &k) in chunk.iter().enumerate() {
                        let e = v[r] - buf.returns[k];
                        loss += e * e;
                        dv[r] = 2.0 * e * inv_m;
                    }
                }
                self.value
                    .backward(&mut self.vws, dv.slice(ndarray::s![..m]), &mut gv);
                self.val_adam.step(self.value.net.params_mut(), &mut gv);
                steps += 1;
            }
            last = loss / n as f64;
        }
        (last, steps)
    }
}

/// Train TRPO on `env_id` for (at least) `total_steps` environment steps with rewards from
/// `reward` (the one loop, [`crate::rl::on_policy::train`]). The returned policy carries the
/// frozen observation normaliser.
pub fn train_trpo<'a>(
    env: impl Into<crate::rl::Simulator<'a>>,
    cfg: &TrpoConfig,
    total_steps: u64,
    seed: u64,
    reward: &mut dyn RewardSource,
    progress: &dyn Progress,
) -> Result<Trained> {
    let algo = crate::rl::OnPolicy::Trpo(cfg.clone());
    crate::rl::on_policy::train(env, &algo, total_steps, seed, reward, progress)
}

impl Stateful for Trpo {
    fn save_state(&self, key: &str, s: &mut State) {
        self.policy.save_state(&format!("{key}.policy"), s);
        self.value.save_state(&format!("{key}.value"), s);
        self.val_adam.save_state(&format!("{key}.val_adam"), s);
        s.put_rng(&format!("{key}.rng"), &self.rng);
    }
    fn load_state(&mut self, key: &str, s: &State) -> Result<()> {
        self.policy.load_state(&format!("{key}.policy"), s)?;
        self.value.load_state(&format!("{key}.value"), s)?;
        self.val_adam.load_state(&format!("{key}.val_adam"), s)?;
        self.rng = s.rng(&format!("{key}.rng"))?;
        Ok(())
    }
}
