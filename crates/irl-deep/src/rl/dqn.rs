//! DQN (Mnih et al. 2015), with double-Q targets (van Hasselt et al. 2016) as an option, and
//! soft Q-learning (Haarnoja et al. 2017), for discrete actions, on a replay buffer.
//!
//! ```text
//! every environment step: act ε-greedily (DQN; ε annealed linearly from 1 to its final
//!   value over `exploration_fraction` of the run) or from the Boltzmann policy
//!   π(a|s) ∝ exp(Q(s, a)/α) (soft Q); store the transition
//! every `train_freq` steps, `gradient_steps` times on a uniform minibatch:
//!   DQN:    y = r + γ (1 − terminated) max_a Q′(s′, a)   (double_q: Q′(s′, argmax_a Q(s′, a)))
//!   soft Q: y = r + γ (1 − terminated) α log Σ_a exp(Q′(s′, a)/α)
//!   Q ← Adam on mean Huber(Q(s, a) − y), the gradient's norm clipped to `max_grad_norm`
//! every `target_update_interval` environment steps: Q′ ← τ Q + (1 − τ) Q′ (τ = 1: a copy)
//! ```
//!
//! The defaults are Stable-Baselines3's `DQN`'s (ReLU 64 × 64, Adam at 1e-4, batch 32, train
//! every 4 steps, the target copied every 10 000, ε from 1 to 0.05 over the first 10 %),
//! with rl-baselines3-zoo's `dqn.yml` entries per task ([`DqnConfig::for_env`]), which were
//! tuned for SB3's target: `double_q = true` is there, not the default (on CartPole-v1 with
//! the zoo's settings it ended at 115 where SB3's target ended at 500, seed 0:
//! docs/design/defaults.md). The soft backup is
//! [`crate::rl::soft::soft_value`], the target [`crate::rl::td::td_target`].
//!
//! The policy file is the categorical policy of every discrete `irl` policy (interfaces §5):
//! its logits are Q (DQN) or Q/α (soft Q, so that sampling the file is the Boltzmann policy
//! and its argmax the greedy one); the metadata's `ent_coef` says α.
//!
//! Seeds: the network from stream 2³² + 1 of the seed, minibatches from 2³² + 3, the acting
//! draws (ε, the random action, the Boltzmann draw) from the loop's 2³².

use ndarray::{Array2, ArrayView2};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use irl::{Error, Progress, Result};

use crate::checkpoint::{Checkpoint, State, Stateful};
use crate::nn::{Activation, Adam, AdamConfig, Init, Mlp, Workspace};
use crate::policy::{ActionSpace, Policy};
use crate::rl::Simulator;
use crate::rl::off_policy::{self, LoopSettings, OffPolicyLearner, Run, Stats};
use crate::rl::replay::{self, Batch, Minibatches, ReplayBuffer};
use crate::rl::rollout::RewardSource;
use crate::rl::soft::{soft_policy, soft_value};
use crate::rl::td::{polyak, td_target};

/// DQN's and soft Q-learning's settings: Stable-Baselines3's `DQN` defaults
/// ([`DqnConfig::default`]) and rl-baselines3-zoo's tuned entries ([`DqnConfig::for_env`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DqnConfig {
    /// Parallel environments (one lane of the buffer each).
    pub n_envs: usize,
    /// Transitions the replay buffer holds; (2·obs_dim + 2)·8 + 1 bytes each.
    pub buffer_size: usize,
    /// Transitions per gradient step.
    pub batch_size: usize,
    /// Environment steps of uniformly random actions before the first update.
    pub learning_starts: u64,
    /// Adam's learning rate.
    pub learning_rate: f64,
    /// Adam's ε.
    pub adam_eps: f64,
    /// Discount γ.
    pub gamma: f64,
    /// Steps of every environment between updates.
    pub train_freq: usize,
    /// Gradient steps per update; −1: as many as environment steps since the last update.
    pub gradient_steps: i64,
    /// Environment steps between target updates.
    pub target_update_interval: u64,
    /// Polyak coefficient of the target update, in (0, 1] (1: a copy).
    pub tau: f64,
    /// The fraction of the run over which ε falls from `exploration_initial_eps` to
    /// `exploration_final_eps` (DQN).
    pub exploration_fraction: f64,
    /// ε at the start (DQN).
    pub exploration_initial_eps: f64,
    /// ε from the end of the schedule on (DQN).
    pub exploration_final_eps: f64,
    /// Clip the gradient's norm to this.
    pub max_grad_norm: f64,
    /// Double-Q targets (van Hasselt et al. 2016): the online network picks the action, the
    /// target network values it (DQN; `false`, SB3's: the target network's max).
    pub double_q: bool,
    /// Soft Q-learning's temperature α (`irl train soft-q`; unset for DQN).
    pub ent_coef: Option<f64>,
    /// Rewards summed before the bootstrap (n-step returns).
    pub n_step: usize,
    /// Hidden widths of the Q network.
    pub hidden: Vec<usize>,
    /// Evaluations of the greedy policy over the run, evenly spaced, the last at the end
    /// (0: none; built-in simulators only).
    pub evaluations: usize,
    /// Episodes per evaluation.
    pub eval_episodes: usize,
    /// Return the best-evaluated policy instead of the last one.
    pub keep_best: bool,
}

impl Default for DqnConfig {
    /// Stable-Baselines3's `DQN` defaults.
    fn default() -> Self {
        DqnConfig {
            n_envs: 1,
            buffer_size: 1_000_000,
            batch_size: 32,
            learning_starts: 100,
            learning_rate: 1e-4,
            adam_eps: 1e-8,
            gamma: 0.99,
            train_freq: 4,
            gradient_steps: 1,
            target_update_interval: 10_000,
            tau: 1.0,
            exploration_fraction: 0.1,
            exploration_initial_eps: 1.0,
            exploration_final_eps: 0.05,
            max_grad_norm: 10.0,
            double_q: false,
            ent_coef: None,
            n_step: 1,
            hidden: vec![64, 64],
            evaluations: 20,
            eval_episodes: 10,
            keep_best: false,
        }
    }
}

impl DqnConfig {
    /// The defaults for a Gymnasium id: rl-baselines3-zoo's `dqn.yml` entries (the seals
    /// variants take their Gymnasium task's), SB3's defaults elsewhere.
    pub fn for_env(id: &str) -> Self {
        let d = DqnConfig::default();
        match id {
            "CartPole-v1" | "seals/CartPole-v0" => DqnConfig {
                learning_rate: 2.3e-3,
                batch_size: 64,
                buffer_size: 100_000,
                learning_starts: 1000,
                target_update_interval: 10,
                train_freq: 256,
                gradient_steps: 128,
                exploration_fraction: 0.16,
                exploration_final_eps: 0.04,
                hidden: vec![256, 256],
                ..d
            },
            "Acrobot-v1" => DqnConfig {
                learning_rate: 6.3e-4,
                batch_size: 128,
                buffer_size: 50_000,
                learning_starts: 0,
                target_update_interval: 250,
                train_freq: 4,
                gradient_steps: -1,
                exploration_fraction: 0.12,
                exploration_final_eps: 0.1,
                hidden: vec![256, 256],
                ..d
            },
            "MountainCar-v0" | "seals/MountainCar-v0" => DqnConfig {
                learning_rate: 4e-3,
                batch_size: 128,
                buffer_size: 10_000,
                learning_starts: 1000,
                gamma: 0.98,
                target_update_interval: 600,
                train_freq: 16,
                gradient_steps: 8,
                exploration_fraction: 0.2,
                exploration_final_eps: 0.07,
                hidden: vec![256, 256],
                ..d
            },
            _ => d,
        }
    }

    /// The defaults of `irl train soft-q`: [`DqnConfig::for_env`] with α = 0.01.
    pub fn soft_for_env(id: &str) -> Self {
        DqnConfig {
            ent_coef: Some(0.01),
            ..DqnConfig::for_env(id)
        }
    }

    /// Gradient steps per update, with −1 resolved (steps of every environment since the
    /// last update).
    pub fn gradient_steps_per_update(&self) -> usize {
        if self.gradient_steps < 0 {
            self.train_freq * self.n_envs
        } else {
            self.gradient_steps as usize
        }
    }

    /// The loop's settings.
    pub fn loop_settings(&self) -> LoopSettings {
        LoopSettings {
            buffer_size: self.buffer_size,
            learning_starts: self.learning_starts,
            train_freq: self.train_freq,
            gradient_steps: self.gradient_steps_per_update(),
            evaluations: self.evaluations,
            eval_episodes: self.eval_episodes,
            keep_best: self.keep_best,
        }
    }

    /// Check the settings; the message names the first bad field and what it must be.
    pub fn validate(&self) -> std::result::Result<(), String> {
        if self.n_envs == 0 {
            return Err("`n_envs` must be at least 1".into());
        }
        if self.n_step == 0 {
            return Err("`n_step` must be at least 1".into());
        }
        if self.gradient_steps == 0 || self.gradient_steps < -1 {
            return Err(format!(
                "`gradient_steps` is {}; it must be at least 1, or -1 (as many as steps)",
                self.gradient_steps
            ));
        }
        if self.target_update_interval == 0 {
            return Err("`target_update_interval` must be at least 1".into());
        }
        self.loop_settings().check(
            self.n_envs,
            self.batch_size,
            self.tau,
            self.gamma,
            self.learning_rate,
            self.adam_eps,
            &self.hidden,
        )?;
        if !(self.max_grad_norm > 0.0 && self.max_grad_norm.is_finite()) {
            return Err(format!(
                "`max_grad_norm` is {}; it must be a finite number > 0",
                self.max_grad_norm
            ));
        }
        for (name, v) in [
            ("exploration_fraction", self.exploration_fraction),
            ("exploration_initial_eps", self.exploration_initial_eps),
            ("exploration_final_eps", self.exploration_final_eps),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(format!("`{name}` is {v}; it must be in [0, 1]"));
            }
        }
        if let Some(a) = self.ent_coef
            && !(a > 0.0 && a.is_finite())
        {
            return Err(format!("`ent_coef` is {a}; it must be a finite number > 0"));
        }
        Ok(())
    }
}

/// The CSV header of the learning curve (`--log`): the loop's columns with the means over
/// the gradient steps since the previous row of the Huber TD loss and of Q(s, a) on the
/// minibatch, then ε (DQN; empty for soft Q) and α (soft Q; empty for DQN).
pub const LOG_HEADER: &str = "steps,episodes,mean_return,loss,q_mean,exploration_eps,ent_coef,eval_mean_return,eval_std_return";

/// Huber's loss of a residual e with δ = 1 (torch's `smooth_l1_loss`), and its derivative.
pub fn huber(e: f64) -> (f64, f64) {
    if e.abs() <= 1.0 {
        (0.5 * e * e, e)
    } else {
        (e.abs() - 0.5, e.signum())
    }
}

/// ε of the linear schedule at `progress` (the fraction of the run done): from `start` to
/// `end` over the first `fraction` of the run, then `end` (SB3's `get_linear_fn`).
pub fn linear_eps(start: f64, end: f64, fraction: f64, progress: f64) -> f64 {
    if fraction <= 0.0 {
        return end;
    }
    start + (end - start) * (progress / fraction).min(1.0)
}

/// The learner's state: the Q network, its target, the optimiser, the streams.
pub struct Dqn {
    cfg: DqnConfig,
    n_actions: usize,
    q: Mlp,
    target: Mlp,
    opt: Adam,
    sampler: ChaCha8Rng,
    gradient_steps: u64,
    eps: f64,
    ws: Workspace,
    ws_next: Workspace,
    ws_target: Workspace,
    batch: Batch,
    grad: Vec<f64>,
    minibatches: Minibatches,
}

impl Dqn {
    /// A learner for observations of `obs_dim` and `n_actions` discrete actions, its network
    /// drawn from `seed`.
    pub fn new(cfg: &DqnConfig, obs_dim: usize, n_actions: usize, seed: u64) -> Result<Self> {
        cfg.validate()
            .map_err(|m| Error::invalid(format!("{} settings: {m}", name(cfg))))?;
        let mut init = ChaCha8Rng::seed_from_u64(seed);
        init.set_stream((1 << 32) + 1);
        let mut sizes = vec![obs_dim];
        sizes.extend_from_slice(&cfg.hidden);
        sizes.push(n_actions);
        let q = Mlp::new(&sizes, Init::Uniform, &mut init).with_activation(Activation::Relu);
        let opt = Adam::new(
            q.n_params(),
            AdamConfig {
                lr: cfg.learning_rate,
                eps: cfg.adam_eps,
                max_grad_norm: Some(cfg.max_grad_norm),
                ..AdamConfig::default()
            },
        );
        Ok(Dqn {
            n_actions,
            target: q.clone(),
            q,
            opt,
            sampler: replay::sampler(seed),
            gradient_steps: 0,
            eps: cfg.exploration_initial_eps,
            ws: Workspace::default(),
            ws_next: Workspace::default(),
            ws_target: Workspace::default(),
            batch: Batch::default(),
            grad: Vec::new(),
            minibatches: Minibatches::Agent,
            cfg: cfg.clone(),
        })
    }

    /// The same learner drawing its minibatches from `m` (SQIL's balanced batches).
    pub fn with_minibatches(mut self, m: Minibatches) -> Self {
        self.minibatches = m;
        self
    }

    /// The Q network.
    pub fn q(&self) -> &Mlp {
        &self.q
    }

    /// One gradient step on a minibatch: (mean Huber loss, mean Q(s, a)).
    fn step(&mut self, buffer: &ReplayBuffer) -> Result<(f64, f64)> {
        let b = self.cfg.batch_size;
        self.minibatches.draw(
            buffer,
            b,
            self.cfg.n_step,
            self.cfg.gamma,
            &mut self.sampler,
            &mut self.batch,
        )?;
        let bt = &self.batch;
        let k = self.n_actions;
        // The value of s′: soft, double-Q or max over the target network.
        let qt = self.target.forward(bt.next_obs.view(), &mut self.ws_target);
        let v_next: Vec<f64> = match (self.cfg.ent_coef, self.cfg.double_q) {
            (Some(alpha), _) => qt
                .rows()
                .into_iter()
                .map(|r| soft_value(r.as_slice().expect("contiguous"), alpha))
                .collect(),
            (None, true) => {
                let qo = self.q.forward(bt.next_obs.view(), &mut self.ws_next);
                qo.rows()
                    .into_iter()
                    .zip(qt.rows())
                    .map(|(o, t)| t[argmax(o.as_slice().expect("contiguous"))])
                    .collect()
            }
            (None, false) => qt
                .rows()
                .into_iter()
                .map(|r| r.iter().copied().fold(f64::NEG_INFINITY, f64::max))
                .collect(),
        };
        let q = self.q.forward(bt.obs.view(), &mut self.ws);
        let mut dq = Array2::zeros((b, k));
        let (mut loss, mut q_mean) = (0.0, 0.0);
        for i in 0..b {
            let a = bt.acts[[i, 0]] as usize;
            let y = td_target(bt.rewards[i], bt.discounts[i], bt.terminated[i], v_next[i]);
            let (l, dl) = huber(q[[i, a]] - y);
            loss += l / b as f64;
            q_mean += q[[i, a]] / b as f64;
            dq[[i, a]] = dl / b as f64;
        }
        self.grad.resize(self.q.n_params(), 0.0);
        self.q.vjp(&mut self.ws, dq.view(), &mut self.grad, None);
        self.opt.step(self.q.params_mut(), &mut self.grad);
        self.gradient_steps += 1;
        Ok((loss, q_mean))
    }
}

/// The first index of the largest entry.
fn argmax(xs: &[f64]) -> usize {
    let mut best = 0;
    for (i, &x) in xs.iter().enumerate() {
        if x > xs[best] {
            best = i;
        }
    }
    best
}

/// `dqn` or `soft-q`, for messages.
fn name(cfg: &DqnConfig) -> &'static str {
    if cfg.ent_coef.is_some() {
        "soft-q"
    } else {
        "dqn"
    }
}

impl OffPolicyLearner for Dqn {
    fn act(&mut self, x: ArrayView2<'_, f64>, progress: f64, rng: &mut ChaCha8Rng) -> Array2<f64> {
        let c = &self.cfg;
        let q = self.q.forward(x, &mut self.ws);
        let mut acts = Array2::zeros((x.nrows(), 1));
        match c.ent_coef {
            Some(alpha) => {
                let mut p = vec![0.0; self.n_actions];
                for (row, a) in q.rows().into_iter().zip(acts.iter_mut()) {
                    soft_policy(row.as_slice().expect("contiguous"), alpha, &mut p);
                    let u: f64 = rng.random();
                    let mut acc = 0.0;
                    let mut pick = self.n_actions - 1;
                    for (j, pj) in p.iter().enumerate() {
                        acc += pj;
                        if u < acc {
                            pick = j;
                            break;
                        }
                    }
                    *a = pick as f64;
                }
            }
            None => {
                self.eps = linear_eps(
                    c.exploration_initial_eps,
                    c.exploration_final_eps,
                    c.exploration_fraction,
                    progress,
                );
                for (row, a) in q.rows().into_iter().zip(acts.iter_mut()) {
                    *a = if rng.random::<f64>() < self.eps {
                        rng.random_range(0..self.n_actions) as f64
                    } else {
                        argmax(row.as_slice().expect("contiguous")) as f64
                    };
                }
            }
        }
        acts
    }
    fn gradient_step(&mut self, buffer: &ReplayBuffer) -> Result<Stats> {
        let (loss, q_mean) = self.step(buffer)?;
        let (eps, alpha) = match self.cfg.ent_coef {
            Some(a) => (f64::NAN, a),
            None => (self.eps, f64::NAN),
        };
        Ok([loss, q_mean, eps, alpha])
    }
    fn after_env_step(&mut self, env_steps: u64) {
        // SB3 counts the steps of all environments in rounds of n_envs.
        let n = self.cfg.n_envs as u64;
        let every = (self.cfg.target_update_interval / n).max(1);
        if (env_steps / n).is_multiple_of(every) {
            polyak(self.target.params_mut(), self.q.params(), self.cfg.tau);
        }
    }
    fn policy(&self) -> Policy {
        // Logits Q (DQN) or Q/α (soft Q): the last layer scaled, the rest as it is.
        let mut net = self.q.clone();
        if let Some(alpha) = self.cfg.ent_coef {
            let l = net.n_layers() - 1;
            let (w, b) = (net.weight_range(l), net.bias_range(l));
            for p in &mut net.params_mut()[w.start..b.end] {
                *p /= alpha;
            }
        }
        Policy::from_parts(net, ActionSpace::Discrete(self.n_actions), 0.0)
    }
    fn gradient_steps(&self) -> u64 {
        self.gradient_steps
    }
    fn status(&self) -> String {
        match self.cfg.ent_coef {
            Some(a) => format!("α {a}"),
            None => format!("ε {:.3}", self.eps),
        }
    }
    fn save_state(&self, st: &mut State) {
        self.q.save_state("dqn.q", st);
        self.target.save_state("dqn.target", st);
        self.opt.save_state("dqn.opt", st);
        st.put_rng("dqn.sampler", &self.sampler);
        st.put_count("dqn.gradient_steps", self.gradient_steps);
        st.put("dqn.eps", &[self.eps]);
    }
    fn load_state(&mut self, st: &State) -> Result<()> {
        self.q.load_state("dqn.q", st)?;
        self.target.load_state("dqn.target", st)?;
        self.opt.load_state("dqn.opt", st)?;
        self.sampler = st.rng("dqn.sampler")?;
        self.gradient_steps = st.count("dqn.gradient_steps", u64::MAX >> 1)?;
        self.eps = st.finite("dqn.eps", 1)?[0];
        Ok(())
    }
}

/// Train DQN (`cfg.ent_coef` unset) or soft Q-learning (set) on `sim` for `steps`
/// environment steps; with a checkpoint as [`off_policy`] saves it (`checkpoint.1` names
/// what else made the run).
pub fn train_dqn(
    sim: Simulator<'_>,
    cfg: &DqnConfig,
    steps: u64,
    seed: u64,
    reward: &mut dyn RewardSource,
    checkpoint: Option<(&Checkpoint, &str)>,
    progress: &dyn Progress,
) -> Result<Run> {
    let what = name(cfg);
    cfg.validate()
        .map_err(|m| Error::invalid(format!("{what} settings: {m}")))?;
    let (_, run) = off_policy::train(
        sim,
        cfg.n_envs,
        what,
        &format!("{cfg:?}"),
        &cfg.loop_settings(),
        steps,
        seed,
        reward,
        checkpoint,
        progress,
        |obs_dim, space| match space {
            ActionSpace::Discrete(k) => Dqn::new(cfg, obs_dim, *k, seed),
            ActionSpace::Continuous { .. } => Err(Error::invalid(format!(
                "{what}: needs a discrete action space (for a box use sac, ppo or trpo)"
            ))),
        },
    )?;
    Ok(run)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn huber_and_the_schedule_by_hand() {
        assert_eq!(huber(0.5), (0.125, 0.5));
        assert_eq!(huber(-3.0), (2.5, -1.0));
        assert_eq!(linear_eps(1.0, 0.05, 0.1, 0.0), 1.0);
        assert!((linear_eps(1.0, 0.05, 0.1, 0.05) - 0.525).abs() < 1e-12);
        assert!((linear_eps(1.0, 0.05, 0.1, 0.5) - 0.05).abs() < 1e-15);
        assert_eq!(argmax(&[1.0, 3.0, 3.0, -1.0]), 1);
    }

    #[test]
    fn settings_are_validated_with_the_field_named() {
        let bad = |f: &dyn Fn(&mut DqnConfig), word: &str| {
            let mut c = DqnConfig::default();
            f(&mut c);
            let e = c.validate().expect_err(word);
            assert!(e.contains(word), "{e}");
        };
        bad(&|c| c.tau = 0.0, "`tau`");
        bad(&|c| c.gradient_steps = -2, "`gradient_steps`");
        bad(&|c| c.batch_size = 2_000_000, "`batch_size`");
        bad(
            &|c| c.exploration_final_eps = 1.5,
            "`exploration_final_eps`",
        );
        bad(&|c| c.ent_coef = Some(0.0), "`ent_coef`");
        for id in ["CartPole-v1", "Acrobot-v1", "MountainCar-v0"] {
            assert!(DqnConfig::for_env(id).validate().is_ok());
            assert!(DqnConfig::soft_for_env(id).validate().is_ok());
        }
        assert_eq!(
            DqnConfig::for_env("Acrobot-v1").gradient_steps_per_update(),
            4
        );
    }

    /// The soft-Q file's logits are Q/α: its sampled policy is the Boltzmann policy of Q.
    #[test]
    fn the_soft_q_policy_file_is_the_boltzmann_policy() {
        let cfg = DqnConfig {
            hidden: vec![8],
            ..DqnConfig::soft_for_env("CartPole-v1")
        };
        let d = Dqn::new(&cfg, 4, 2, 1).unwrap();
        let x = Array2::from_shape_vec((3, 4), (0..12).map(|i| i as f64 * 0.3 - 1.0).collect())
            .unwrap();
        let q = d.q().predict(x.view());
        let pol = d.policy();
        let mut ws = pol.workspace();
        let dist = pol.dist(x.view(), &mut ws);
        let lp = dist.log_prob(Array2::zeros((3, 1)).view());
        for i in 0..3 {
            let mut p = [0.0; 2];
            soft_policy(&[q[[i, 0]], q[[i, 1]]], 0.01, &mut p);
            assert!(
                (lp[i].exp() - p[0]).abs() < 1e-9,
                "{} vs {}",
                lp[i].exp(),
                p[0]
            );
        }
    }

    /// DQN with the zoo's CartPole-v1 settings solves it in the zoo's 50 000 steps: the last
    /// evaluation of the greedy policy (the saved file's) reaches 475.
    #[test]
    fn dqn_learns_cartpole() {
        let cfg = DqnConfig {
            evaluations: 5,
            eval_episodes: 5,
            ..DqnConfig::for_env("CartPole-v1")
        };
        let t = train_dqn(
            "CartPole-v1".into(),
            &cfg,
            50_000,
            0,
            &mut crate::rl::EnvReward,
            None,
            &irl::progress::NoProgress,
        )
        .unwrap();
        let evals: Vec<_> = t.log.iter().filter_map(|r| r.eval).collect();
        eprintln!("DQN CartPole-v1, 50k steps: evaluations {evals:?}");
        let last = evals.last().unwrap().0;
        assert!(last >= 475.0, "last evaluation {last}");
    }
}
