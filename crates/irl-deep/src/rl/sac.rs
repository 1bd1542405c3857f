//! Soft actor-critic (Haarnoja et al. 2018, "Soft Actor-Critic Algorithms and Applications"):
//! twin Q critics with Polyak-averaged targets, a tanh-squashed Gaussian actor, and the
//! temperature α tuned to a target entropy of −|A|, on a replay buffer.
//!
//! ```text
//! every environment step (after `learning_starts` uniformly random ones):
//!   act a ~ π(·|s) (squashed), store (s, a, r, s′, terminated, truncated)
//!   gradient_steps times, on a uniform minibatch:
//!     a~, log π(a~|s) fresh from the actor                      (reparameterised: u = μ + σ ε)
//!     log α ← Adam on −log α · mean(log π + H̄)                  (SB3's form of J(α))
//!     y = r + γ (1 − terminated) [min_i Q′_i(s′, a′) − α log π(a′|s′)],  a′ ~ π(·|s′)
//!     Q_i ← Adam on ½ Σ_i mean (Q_i(s, a) − y)²
//!     π ← Adam on mean [α log π(a~|s) − min_i Q_i(s, a~)]       (with the updated critics)
//!     Q′_i ← τ Q_i + (1 − τ) Q′_i
//! ```
//!
//! The order and the defaults are Stable-Baselines3's (`SAC.train`), so that its zoo's tuned
//! settings carry over: ReLU networks of 256 × 256 with torch's default initialisation, Adam
//! (ε = 1e-8) at 3e-4 for all three, α starting at 1, batch 256, τ = 0.005, the actor's
//! log σ clamped to [−20, 2]. Actions live in the squashed (−1, 1)ᵈ in the buffer and the
//! critics; the environment gets low + (a + 1)(high − low)/2.
//!
//! The maths are [`crate::rl::soft`]'s (the squashed sample and its derivatives, the
//! temperature) and [`crate::rl::td`]'s (the target, Polyak); a truncated step bootstraps, a
//! terminated one does not ([`crate::rl::replay`]).
//!
//! Seeds: networks from stream 2³² + 1 of the seed, the environments' resets from streams
//! 0…n−1, the acting draws from 2³², minibatches from 2³² + 3 ([`replay::sampler`]) and the
//! update's noise from 2³² + 4: the same seed gives the same bytes whatever the thread count.

// Index loops over the batch and the action components read like the formulas they apply.
#![allow(clippy::needless_range_loop)]

use ndarray::{Array2, ArrayView2, s};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use irl::{Error, Progress, Result};

use crate::checkpoint::{Checkpoint, State, Stateful};
use crate::nn::{Activation, Adam, AdamConfig, Init, Mlp, Precision, Workspace};
use crate::policy::{ActionSpace, LOG_STD_MAX, LOG_STD_MIN, Policy};
use crate::rl::Simulator;
use crate::rl::off_policy::{self, LogRow, LoopSettings, OffPolicyLearner, Stats};
use crate::rl::replay::{self, Batch, Minibatches, ReplayBuffer};
use crate::rl::rollout::RewardSource;
use crate::rl::soft::{Bounds, squashed_sample, target_entropy};
use crate::rl::td::{polyak, td_target};

/// SAC's settings: Stable-Baselines3's `SAC` defaults ([`SacConfig::default`]), and
/// rl-baselines3-zoo's tuned entries per task ([`SacConfig::for_env`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SacConfig {
    /// Parallel environments (one lane of the buffer each).
    pub n_envs: usize,
    /// Transitions the replay buffer holds (the oldest are overwritten); it takes
    /// (2·obs_dim + act_dim + 1)·8 + 1 bytes each.
    pub buffer_size: usize,
    /// Transitions per gradient step.
    pub batch_size: usize,
    /// Environment steps of uniformly random actions before the first update.
    pub learning_starts: u64,
    /// Adam's learning rate (actor, critics and temperature).
    pub learning_rate: f64,
    /// Adam's ε.
    pub adam_eps: f64,
    /// Polyak coefficient τ of the target critics, in (0, 1].
    pub tau: f64,
    /// Discount γ.
    pub gamma: f64,
    /// Steps of every environment between updates.
    pub train_freq: usize,
    /// Gradient steps per update.
    pub gradient_steps: usize,
    /// A fixed temperature α; unset: tuned to `target_entropy` ("auto").
    pub ent_coef: Option<f64>,
    /// The tuned temperature's start.
    pub ent_coef_init: f64,
    /// The tuned temperature's target entropy H̄; unset: −|A|.
    pub target_entropy: Option<f64>,
    /// Gradient steps between target updates.
    pub target_update_interval: usize,
    /// The critics' target sums this many rewards before it bootstraps (n-step returns).
    pub n_step: usize,
    /// Hidden widths of the actor and of each critic.
    pub hidden: Vec<usize>,
    /// The networks' arithmetic: `f32` (the default, several times faster) or `f64`; the
    /// parameters, files and checkpoints are f64 either way.
    pub precision: Precision,
    /// Evaluations of the current policy over the run, evenly spaced, the last at the end
    /// (deterministic episodes on their own seeds; 0: none; only on the built-in simulators).
    pub evaluations: usize,
    /// Episodes per evaluation.
    pub eval_episodes: usize,
    /// Return the best-evaluated policy instead of the last one.
    pub keep_best: bool,
}

impl Default for SacConfig {
    /// Stable-Baselines3's `SAC` defaults.
    fn default() -> Self {
        SacConfig {
            n_envs: 1,
            buffer_size: 1_000_000,
            batch_size: 256,
            learning_starts: 100,
            learning_rate: 3e-4,
            adam_eps: 1e-8,
            tau: 0.005,
            gamma: 0.99,
            train_freq: 1,
            gradient_steps: 1,
            ent_coef: None,
            ent_coef_init: 1.0,
            target_entropy: None,
            target_update_interval: 1,
            n_step: 1,
            hidden: vec![256, 256],
            precision: Precision::F32,
            evaluations: 20,
            eval_episodes: 10,
            keep_best: false,
        }
    }
}

impl SacConfig {
    /// The defaults for a Gymnasium id: rl-baselines3-zoo's `sac.yml` (Pendulum-v1: learning
    /// rate 1e-3; the MuJoCo tasks: 10 000 random steps first; Swimmer: γ = 0.9999), SB3's
    /// defaults elsewhere.
    pub fn for_env(id: &str) -> Self {
        let d = SacConfig::default();
        match id {
            "Pendulum-v1" => SacConfig {
                learning_rate: 1e-3,
                ..d
            },
            "Hopper-v5" | "HalfCheetah-v5" | "Walker2d-v5" | "Ant-v5" | "Humanoid-v5" => {
                SacConfig {
                    learning_starts: 10_000,
                    ..d
                }
            }
            "Swimmer-v5" => SacConfig {
                learning_starts: 10_000,
                gamma: 0.9999,
                ..d
            },
            _ => d,
        }
    }

    /// The loop's settings.
    pub fn loop_settings(&self) -> LoopSettings {
        LoopSettings {
            buffer_size: self.buffer_size,
            learning_starts: self.learning_starts,
            train_freq: self.train_freq,
            gradient_steps: self.gradient_steps,
            evaluations: self.evaluations,
            eval_episodes: self.eval_episodes,
            keep_best: self.keep_best,
        }
    }

    /// Check the settings; the message names the first bad field and what it must be.
    pub fn validate(&self) -> std::result::Result<(), String> {
        let pos = |name: &str, v: usize| {
            if v == 0 {
                Err(format!("`{name}` must be at least 1"))
            } else {
                Ok(())
            }
        };
        pos("target_update_interval", self.target_update_interval)?;
        pos("n_step", self.n_step)?;
        self.loop_settings().check(
            self.n_envs,
            self.batch_size,
            self.tau,
            self.gamma,
            self.learning_rate,
            self.adam_eps,
            &self.hidden,
        )?;
        if !(self.ent_coef_init > 0.0 && self.ent_coef_init.is_finite()) {
            return Err(format!(
                "`ent_coef_init` is {}; it must be a finite number > 0",
                self.ent_coef_init
            ));
        }
        if let Some(a) = self.ent_coef
            && !(a > 0.0 && a.is_finite())
        {
            return Err(format!("`ent_coef` is {a}; it must be a finite number > 0"));
        }
        if let Some(h) = self.target_entropy
            && !h.is_finite()
        {
            return Err(format!("`target_entropy` is {h}; it must be finite"));
        }
        Ok(())
    }
}

/// The CSV header of SAC's learning curve (`--log`): the loop's columns
/// ([`off_policy::LogRow::csv`]) with SAC's statistics, means over the gradient steps since
/// the previous row: the actor's loss, the critics' loss, the policy's entropy −log π of the
/// fresh actions, the temperature α.
pub const LOG_HEADER: &str = "steps,episodes,mean_return,actor_loss,critic_loss,entropy,ent_coef,eval_mean_return,eval_std_return";

/// What a SAC run produced.
#[derive(Clone, Debug)]
pub struct SacTrained {
    /// The squashed Gaussian policy (the best-evaluated one with `keep_best`).
    pub policy: Policy,
    /// The two critics Q₁, Q₂ over (observation, squashed action).
    pub critics: [Mlp; 2],
    /// The temperature α at the end.
    pub ent_coef: f64,
    /// Return of every finished training episode (simulator reward), in order.
    pub episode_returns: Vec<f64>,
    /// Environment steps taken.
    pub steps: u64,
    /// Gradient steps taken.
    pub gradient_steps: u64,
    /// The learning curve (columns: [`LOG_HEADER`]).
    pub log: Vec<LogRow>,
    /// With `keep_best`: the steps at which the returned policy was evaluated best, and the
    /// evaluation's mean return.
    pub best: Option<(u64, f64)>,
}

/// The learner's state: networks, optimisers, temperature, streams.
pub struct Sac {
    cfg: SacConfig,
    act_dim: usize,
    /// The actor: observations → (means, log-stds) of the pre-tanh u.
    pub actor: Policy,
    critics: [Mlp; 2],
    targets: [Mlp; 2],
    actor_opt: Adam,
    critic_opt: [Adam; 2],
    log_alpha: f64,
    alpha_opt: Option<Adam>,
    target_entropy: f64,
    sampler: ChaCha8Rng,
    noise: ChaCha8Rng,
    gradient_steps: u64,
    ws: UpdateWorkspace,
    minibatches: Minibatches,
}

/// Reused buffers of an update.
#[derive(Default)]
struct UpdateWorkspace {
    batch: Batch,
    actor_obs: Workspace,
    actor_next: Workspace,
    critic: [Workspace; 2],
    target: [Workspace; 2],
    /// Critic inputs (batch, obs_dim + act_dim) at s and at s′.
    sa: Array2<f64>,
    sa_next: Array2<f64>,
    grad_actor: Vec<f64>,
    grad_critic: [Vec<f64>; 2],
}

/// A fresh reparameterised draw for each row of an actor's output `(batch, 2·act_dim)`:
/// the squashed actions `(batch, act_dim)`, log π per row, and per component the
/// derivatives of log π and of the action by μ and log σ (with the clamp's zero outside
/// [`LOG_STD_MIN`, `LOG_STD_MAX`]).
struct Draw {
    actions: Array2<f64>,
    log_probs: Vec<f64>,
    /// (dlogp/dμ, dlogp/dlogσ, da/dμ, da/dlogσ) per component, row-major.
    derivs: Vec<[f64; 4]>,
}

fn draw(out: ArrayView2<'_, f64>, m: usize, eps: &[f64]) -> Draw {
    let b = out.nrows();
    assert_eq!(eps.len(), b * m, "sac draw: one ε per action component");
    let mut actions = Array2::zeros((b, m));
    let mut log_probs = Vec::with_capacity(b);
    let mut derivs = Vec::with_capacity(b * m);
    for i in 0..b {
        let mut lp = 0.0;
        for j in 0..m {
            let raw = out[[i, m + j]];
            let ls = raw.clamp(LOG_STD_MIN, LOG_STD_MAX);
            let through = if (LOG_STD_MIN..=LOG_STD_MAX).contains(&raw) {
                1.0
            } else {
                0.0
            };
            let d = squashed_sample(out[[i, j]], ls, eps[i * m + j]);
            actions[[i, j]] = d.action;
            lp += d.log_prob;
            derivs.push([
                d.dlogp_dmu,
                d.dlogp_dlog_std * through,
                d.da_dmu,
                d.da_dlog_std * through,
            ]);
        }
        log_probs.push(lp);
    }
    Draw {
        actions,
        log_probs,
        derivs,
    }
}

/// A copy of `actor` whose passes run in f64, as its file's readers run it.
pub(crate) fn f64_policy(actor: &Policy) -> Policy {
    let mut p = actor.clone();
    p.net_mut().set_precision(Precision::F64);
    p
}

/// `n` standard normal draws.
fn normals<R: Rng + ?Sized>(n: usize, rng: &mut R) -> Vec<f64> {
    (0..n).map(|_| StandardNormal.sample(rng)).collect()
}

/// [s, a] rows into `sa` `(batch, obs_dim + act_dim)`.
pub(crate) fn concat_into(
    obs: ArrayView2<'_, f64>,
    acts: ArrayView2<'_, f64>,
    sa: &mut Array2<f64>,
) {
    let (b, d, m) = (obs.nrows(), obs.ncols(), acts.ncols());
    if sa.dim() != (b, d + m) {
        *sa = Array2::zeros((b, d + m));
    }
    sa.slice_mut(s![.., ..d]).assign(&obs);
    sa.slice_mut(s![.., d..]).assign(&acts);
}

/// Statistics of one gradient step.
#[derive(Clone, Copy, Debug, Default)]
struct StepStats {
    actor_loss: f64,
    critic_loss: f64,
    entropy: f64,
    alpha: f64,
}

impl Sac {
    /// A learner for observations of `obs_dim` and the box `space`, its networks drawn from
    /// `seed`. Err(`Invalid`) for a discrete or unbounded action space or bad settings.
    pub fn new(cfg: &SacConfig, obs_dim: usize, space: &ActionSpace, seed: u64) -> Result<Self> {
        cfg.validate()
            .map_err(|m| Error::invalid(format!("sac settings: {m}")))?;
        Bounds::from_space(space).map_err(|e| {
            Error::invalid(format!(
                "sac: {e} (SAC needs a continuous action space; for discrete actions use dqn, soft-q, ppo or trpo)"
            ))
        })?;
        let m = space.act_dim();
        let mut init = ChaCha8Rng::seed_from_u64(seed);
        init.set_stream((1 << 32) + 1);
        let sizes = |n_in: usize, n_out: usize| {
            let mut v = vec![n_in];
            v.extend_from_slice(&cfg.hidden);
            v.push(n_out);
            v
        };
        let actor_net = Mlp::new(&sizes(obs_dim, 2 * m), Init::Uniform, &mut init)
            .with_activation(Activation::Relu)
            .with_precision(cfg.precision);
        let actor = Policy::squashed(actor_net, space.clone())?;
        let critic = |rng: &mut ChaCha8Rng| {
            Mlp::new(&sizes(obs_dim + m, 1), Init::Uniform, rng)
                .with_activation(Activation::Relu)
                .with_precision(cfg.precision)
        };
        let critics = [critic(&mut init), critic(&mut init)];
        let targets = critics.clone();
        let adam = |n: usize| {
            Adam::new(
                n,
                AdamConfig {
                    lr: cfg.learning_rate,
                    eps: cfg.adam_eps,
                    max_grad_norm: None,
                    ..AdamConfig::default()
                },
            )
        };
        let mut noise = ChaCha8Rng::seed_from_u64(seed);
        noise.set_stream((1 << 32) + 4);
        Ok(Sac {
            act_dim: m,
            actor_opt: adam(actor.net().n_params()),
            critic_opt: [adam(critics[0].n_params()), adam(critics[1].n_params())],
            log_alpha: cfg.ent_coef.unwrap_or(cfg.ent_coef_init).ln(),
            alpha_opt: cfg.ent_coef.is_none().then(|| adam(1)),
            target_entropy: cfg.target_entropy.unwrap_or(target_entropy(m)),
            actor,
            critics,
            targets,
            sampler: replay::sampler(seed),
            noise,
            gradient_steps: 0,
            ws: UpdateWorkspace::default(),
            minibatches: Minibatches::Agent,
            cfg: cfg.clone(),
        })
    }

    /// The same learner drawing its minibatches from `m` (SQIL's balanced batches).
    pub fn with_minibatches(mut self, m: Minibatches) -> Self {
        self.minibatches = m;
        self
    }

    /// The temperature α.
    pub fn ent_coef(&self) -> f64 {
        self.log_alpha.exp()
    }

    /// Squashed actions in (−1, 1)ᵈ for network inputs `x`, drawn from the actor.
    pub fn act<R: Rng + ?Sized>(&mut self, x: ArrayView2<'_, f64>, rng: &mut R) -> Array2<f64> {
        let eps = normals(x.nrows() * self.act_dim, rng);
        let out = self.actor.net().forward(x, &mut self.ws.actor_obs);
        draw(out, self.act_dim, &eps).actions
    }

    /// Everything the rest of the run's updates depend on, under `sac.`.
    fn save_state(&self, st: &mut State) {
        self.actor.save_state("sac.actor", st);
        for k in 0..2 {
            self.critics[k].save_state(&format!("sac.critic{k}"), st);
            self.targets[k].save_state(&format!("sac.target{k}"), st);
            self.critic_opt[k].save_state(&format!("sac.critic{k}_opt"), st);
        }
        self.actor_opt.save_state("sac.actor_opt", st);
        if let Some(o) = &self.alpha_opt {
            o.save_state("sac.alpha_opt", st);
        }
        st.put("sac.log_alpha", &[self.log_alpha]);
        st.put_rng("sac.sampler", &self.sampler);
        st.put_rng("sac.noise", &self.noise);
        st.put_count("sac.gradient_steps", self.gradient_steps);
    }

    /// [`Sac::save_state`]'s keys back into a learner built from the same settings.
    fn load_state(&mut self, st: &State) -> Result<()> {
        self.actor.load_state("sac.actor", st)?;
        for k in 0..2 {
            self.critics[k].load_state(&format!("sac.critic{k}"), st)?;
            self.targets[k].load_state(&format!("sac.target{k}"), st)?;
            self.critic_opt[k].load_state(&format!("sac.critic{k}_opt"), st)?;
        }
        self.actor_opt.load_state("sac.actor_opt", st)?;
        if let Some(o) = &mut self.alpha_opt {
            o.load_state("sac.alpha_opt", st)?;
        }
        self.log_alpha = st.finite("sac.log_alpha", 1)?[0];
        self.sampler = st.rng("sac.sampler")?;
        self.noise = st.rng("sac.noise")?;
        self.gradient_steps = st.count("sac.gradient_steps", u64::MAX >> 1)?;
        Ok(())
    }

    /// One gradient step on a minibatch of `buffer` (SB3's order, see the module docs).
    fn gradient_step(&mut self, buffer: &ReplayBuffer) -> Result<StepStats> {
        let (b, m) = (self.cfg.batch_size, self.act_dim);
        let ws = &mut self.ws;
        self.minibatches.draw(
            buffer,
            b,
            self.cfg.n_step,
            self.cfg.gamma,
            &mut self.sampler,
            &mut ws.batch,
        )?;
        let bf = b as f64;

        // Fresh actions at s and at s′ (the two forward passes side by side: each has its own
        // workspace and its ε, drawn in this order, so the thread count changes nothing).
        let eps = normals(b * m, &mut self.noise);
        let eps_next = normals(b * m, &mut self.noise);
        let actor = self.actor.net();
        let (obs, next_obs) = (ws.batch.obs.view(), ws.batch.next_obs.view());
        let (pi, next) = rayon::join(
            || draw(actor.forward(obs, &mut ws.actor_obs), m, &eps),
            || draw(actor.forward(next_obs, &mut ws.actor_next), m, &eps_next),
        );

        // The temperature (α of this step is the one before its update).
        let alpha = self.log_alpha.exp();
        if let Some(opt) = self.alpha_opt.as_mut() {
            let gap = pi
                .log_probs
                .iter()
                .map(|lp| lp + self.target_entropy)
                .sum::<f64>()
                / bf;
            let mut p = [self.log_alpha];
            opt.step(&mut p, &mut [-gap]);
            self.log_alpha = p[0];
        }

        // The target y = r + γᵏ (1 − terminated) [min Q′(s′, a′) − α log π(a′|s′)].
        concat_into(next_obs, next.actions.view(), &mut ws.sa_next);
        let [t0, t1] = &self.targets;
        let [tw0, tw1] = &mut ws.target;
        let sa_next = ws.sa_next.view();
        let (q1n, q2n) = rayon::join(
            || t0.forward(sa_next, tw0).column(0).to_vec(),
            || t1.forward(sa_next, tw1).column(0).to_vec(),
        );
        let y: Vec<f64> = (0..b)
            .map(|i| {
                let v = q1n[i].min(q2n[i]) - alpha * next.log_probs[i];
                td_target(
                    ws.batch.rewards[i],
                    ws.batch.discounts[i],
                    ws.batch.terminated[i],
                    v,
                )
            })
            .collect();

        // The critics, side by side: ½ Σ_k mean (Q_k − y)², dL/dQ_k = (Q_k − y)/B.
        concat_into(obs, ws.batch.acts.view(), &mut ws.sa);
        let sa = ws.sa.view();
        let [c0, c1] = &mut self.critics;
        let [o0, o1] = &mut self.critic_opt;
        let [cw0, cw1] = &mut ws.critic;
        let [g0, g1] = &mut ws.grad_critic;
        let step = |c: &mut Mlp, opt: &mut Adam, cws: &mut Workspace, g: &mut Vec<f64>| {
            let q = c.forward(sa, cws);
            let mut dq = Array2::zeros((b, 1));
            let mut loss = 0.0;
            for i in 0..b {
                let e = q[[i, 0]] - y[i];
                loss += 0.5 * e * e / bf;
                dq[[i, 0]] = e / bf;
            }
            g.resize(c.n_params(), 0.0);
            c.vjp(cws, dq.view(), g, None);
            opt.step(c.params_mut(), g);
            loss
        };
        let (l0, l1) = rayon::join(|| step(c0, o0, cw0, g0), || step(c1, o1, cw1, g1));
        let critic_loss = l0 + l1;

        // The actor, with the updated critics; its activations at s are still in `actor_obs`.
        let [cw0, cw1] = &mut ws.critic;
        let (actor_loss, entropy) = actor_loss_grad(
            self.actor.net(),
            &self.critics,
            obs,
            &pi,
            alpha,
            ActorWorkspaces {
                actor: &mut ws.actor_obs,
                critics: [cw0, cw1],
                sa: &mut ws.sa,
                grad: &mut ws.grad_actor,
            },
        );
        self.actor_opt
            .step(self.actor.net_mut().params_mut(), &mut ws.grad_actor);

        self.gradient_steps += 1;
        if self
            .gradient_steps
            .is_multiple_of(self.cfg.target_update_interval as u64)
        {
            for k in 0..2 {
                polyak(
                    self.targets[k].params_mut(),
                    self.critics[k].params(),
                    self.cfg.tau,
                );
            }
        }
        Ok(StepStats {
            actor_loss,
            critic_loss,
            entropy,
            alpha,
        })
    }
}

/// The buffers [`actor_loss_grad`] works in.
struct ActorWorkspaces<'a> {
    /// The actor's activations at the batch's s (from the forward pass that made the draw).
    actor: &'a mut Workspace,
    critics: [&'a mut Workspace; 2],
    sa: &'a mut Array2<f64>,
    grad: &'a mut Vec<f64>,
}

/// SAC's actor loss L = mean_i [α log π(a~_i|s_i) − min_k Q_k(s_i, a~_i)] at the draw `pi`
/// (a~ = tanh(μ + σ ε), made from the actor's forward pass still in `w.actor`), and its
/// gradient by the actor's parameters into `w.grad`, through the reparameterisation and the
/// critics' input gradients (the critics held, their own gradient not formed). Returns (L,
/// mean −log π).
fn actor_loss_grad(
    actor: &Mlp,
    critics: &[Mlp; 2],
    obs: ArrayView2<'_, f64>,
    pi: &Draw,
    alpha: f64,
    w: ActorWorkspaces<'_>,
) -> (f64, f64) {
    let (b, d) = obs.dim();
    let m = pi.actions.ncols();
    let bf = b as f64;
    concat_into(obs, pi.actions.view(), w.sa);
    let sa = w.sa.view();
    let [c0, c1] = w.critics;
    let (q0, q1) = rayon::join(
        || critics[0].forward(sa, c0).column(0).to_vec(),
        || critics[1].forward(sa, c1).column(0).to_vec(),
    );
    // dL/dQ_k = −1/B where Q_k is the smaller (the first on ties, as torch's min).
    let mut loss = 0.0;
    let mut dq = [Array2::zeros((b, 1)), Array2::zeros((b, 1))];
    for i in 0..b {
        let k = usize::from(q0[i] > q1[i]);
        dq[k][[i, 0]] = -1.0 / bf;
        loss -= q0[i].min(q1[i]) / bf;
    }
    let input_grad = |c: &Mlp, cws: &mut Workspace, dq: &Array2<f64>| {
        let mut dx = Array2::<f64>::zeros((b, d + m));
        c.vjp_input(cws, dq.view(), dx.view_mut());
        dx
    };
    let (dx0, dx1) = rayon::join(
        || input_grad(&critics[0], c0, &dq[0]),
        || input_grad(&critics[1], c1, &dq[1]),
    );
    let dq_da = &dx0.slice(s![.., d..]) + &dx1.slice(s![.., d..]);
    let mut dout = Array2::zeros((b, 2 * m));
    let mut entropy = 0.0;
    for i in 0..b {
        loss += alpha * pi.log_probs[i] / bf;
        entropy -= pi.log_probs[i] / bf;
        for j in 0..m {
            let [lp_mu, lp_ls, a_mu, a_ls] = pi.derivs[i * m + j];
            // dq_da already carries the −1/B of the loss.
            dout[[i, j]] = alpha * lp_mu / bf + dq_da[[i, j]] * a_mu;
            dout[[i, m + j]] = alpha * lp_ls / bf + dq_da[[i, j]] * a_ls;
        }
    }
    w.grad.resize(actor.n_params(), 0.0);
    actor.vjp(w.actor, dout.view(), w.grad, None);
    (loss, entropy)
}

/// Train SAC on `sim` for `steps` environment steps (rounded up to whole steps of every
/// environment) with the rewards of `reward`, reporting to `progress`.
pub fn train_sac(
    sim: Simulator<'_>,
    cfg: &SacConfig,
    steps: u64,
    seed: u64,
    reward: &mut dyn RewardSource,
    progress: &dyn Progress,
) -> Result<SacTrained> {
    train_sac_with(sim, cfg, steps, seed, reward, None, progress)
}

/// [`train_sac`] with a checkpoint (`checkpoint.1` names what else made the run: the
/// reward's settings): see [`off_policy`] for what is saved and when.
pub fn train_sac_with(
    sim: Simulator<'_>,
    cfg: &SacConfig,
    steps: u64,
    seed: u64,
    reward: &mut dyn RewardSource,
    checkpoint: Option<(&Checkpoint, &str)>,
    progress: &dyn Progress,
) -> Result<SacTrained> {
    cfg.validate()
        .map_err(|m| Error::invalid(format!("sac settings: {m}")))?;
    let (sac, run) = off_policy::train(
        sim,
        cfg.n_envs,
        "sac",
        &format!("{cfg:?}"),
        &cfg.loop_settings(),
        steps,
        seed,
        reward,
        checkpoint,
        progress,
        |obs_dim, space| {
            Bounds::from_space(space).map_err(|e| {
                Error::invalid(format!(
                    "sac: {e} (SAC needs a continuous action space; for discrete actions use dqn, soft-q, ppo or trpo)"
                ))
            })?;
            Sac::new(cfg, obs_dim, space, seed)
        },
    )?;
    Ok(SacTrained {
        policy: run.policy,
        ent_coef: sac.ent_coef(),
        critics: sac.critics.clone(),
        episode_returns: run.episode_returns,
        steps: run.steps,
        gradient_steps: run.gradient_steps,
        log: run.log,
        best: run.best,
    })
}

impl OffPolicyLearner for Sac {
    fn act(&mut self, x: ArrayView2<'_, f64>, _progress: f64, rng: &mut ChaCha8Rng) -> Array2<f64> {
        Sac::act(self, x, rng)
    }
    fn gradient_step(&mut self, buffer: &ReplayBuffer) -> Result<Stats> {
        let st = Sac::gradient_step(self, buffer)?;
        Ok([st.actor_loss, st.critic_loss, st.entropy, st.alpha])
    }
    fn policy(&self) -> Policy {
        f64_policy(&self.actor)
    }
    fn gradient_steps(&self) -> u64 {
        self.gradient_steps
    }
    fn status(&self) -> String {
        format!("α {:.3}", self.ent_coef())
    }
    fn save_state(&self, st: &mut State) {
        Sac::save_state(self, st)
    }
    fn load_state(&mut self, st: &State) -> Result<()> {
        Sac::load_state(self, st)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small(seed: u64) -> (Mlp, [Mlp; 2], Array2<f64>, Vec<f64>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (d, m, b) = (3, 2, 7);
        let actor =
            Mlp::new(&[d, 6, 5, 2 * m], Init::Uniform, &mut rng).with_activation(Activation::Relu);
        let critic = |rng: &mut ChaCha8Rng| {
            let mut c =
                Mlp::new(&[d + m, 6, 5, 1], Init::Uniform, rng).with_activation(Activation::Relu);
            // O(1) weights: the two critics disagree and their minimum switches between rows.
            let p: Vec<f64> = normals(c.n_params(), rng);
            c.set_params(&p);
            c
        };
        let critics = [critic(&mut rng), critic(&mut rng)];
        let obs = Array2::from_shape_vec((b, d), normals(b * d, &mut rng)).unwrap();
        (actor, critics, obs, normals(b * m, &mut rng))
    }

    /// The loss the gradient is of, computed directly: forward, draw, critics, mean.
    fn actor_loss(
        actor: &Mlp,
        critics: &[Mlp; 2],
        obs: &Array2<f64>,
        eps: &[f64],
        alpha: f64,
    ) -> f64 {
        let m = actor.n_out() / 2;
        let out = actor.predict(obs.view());
        let pi = draw(out.view(), m, eps);
        let mut sa = Array2::zeros((0, 0));
        concat_into(obs.view(), pi.actions.view(), &mut sa);
        let (q1, q2) = (critics[0].predict(sa.view()), critics[1].predict(sa.view()));
        (0..obs.nrows())
            .map(|i| alpha * pi.log_probs[i] - q1[[i, 0]].min(q2[[i, 0]]))
            .sum::<f64>()
            / obs.nrows() as f64
    }

    /// The actor's gradient (reparameterised, through the critics' input gradients and the
    /// minimum) against central differences of the loss at the same ε.
    #[test]
    fn actor_gradient_matches_finite_differences() {
        for seed in 0..3 {
            let (actor, critics, obs, eps) = small(seed);
            let alpha = 0.3;
            let mut ws = Workspace::default();
            let out = actor.forward(obs.view(), &mut ws).to_owned();
            let pi = draw(out.view(), 2, &eps);
            let (mut c0, mut c1) = (Workspace::default(), Workspace::default());
            let (mut sa, mut grad) = (Array2::zeros((0, 0)), Vec::new());
            let (loss, _) = actor_loss_grad(
                &actor,
                &critics,
                obs.view(),
                &pi,
                alpha,
                ActorWorkspaces {
                    actor: &mut ws,
                    critics: [&mut c0, &mut c1],
                    sa: &mut sa,
                    grad: &mut grad,
                },
            );
            assert!((loss - actor_loss(&actor, &critics, &obs, &eps, alpha)).abs() < 1e-12);
            let h = 1e-6;
            let mut worst: f64 = 0.0;
            for k in 0..actor.n_params() {
                let mut a = actor.clone();
                a.params_mut()[k] += h;
                let up = actor_loss(&a, &critics, &obs, &eps, alpha);
                a.params_mut()[k] -= 2.0 * h;
                let down = actor_loss(&a, &critics, &obs, &eps, alpha);
                let fd = (up - down) / (2.0 * h);
                worst = worst.max((fd - grad[k]).abs() / (1.0 + grad[k].abs()));
            }
            assert!(worst < 1e-6, "seed {seed}: actor gradient error {worst:e}");
        }
    }

    /// Bad settings are refused with the field named.
    #[test]
    fn settings_are_validated_with_the_field_named() {
        let bad = |f: &dyn Fn(&mut SacConfig), word: &str| {
            let mut c = SacConfig::default();
            f(&mut c);
            let e = c.validate().expect_err(word);
            assert!(e.contains(word), "{e}");
        };
        bad(&|c| c.tau = 0.0, "`tau`");
        bad(&|c| c.tau = 1.5, "`tau`");
        bad(&|c| c.batch_size = 2_000_000, "`batch_size`");
        bad(&|c| c.gamma = 1.0, "`gamma`");
        bad(&|c| c.ent_coef = Some(-1.0), "`ent_coef`");
        bad(&|c| c.hidden = vec![], "`hidden`");
        assert!(SacConfig::default().validate().is_ok());
        assert!(SacConfig::for_env("Hopper-v5").validate().is_ok());
        // A buffer larger than memory is refused when it is made, naming its size.
        let space = ActionSpace::Continuous {
            low: vec![-1.0],
            high: vec![1.0],
        };
        let e = ReplayBuffer::new(usize::MAX / 4, 1, 3, &space).unwrap_err();
        assert!(e.to_string().contains("replay buffer"), "{e}");
    }

    /// The same seed gives the same bytes on one thread and on three (the update's passes run
    /// side by side on a pool).
    #[test]
    fn the_thread_count_changes_nothing() {
        let cfg = SacConfig {
            hidden: vec![16, 16],
            learning_starts: 50,
            batch_size: 32,
            evaluations: 0,
            ..SacConfig::for_env("Pendulum-v1")
        };
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                train_sac(
                    "Pendulum-v1".into(),
                    &cfg,
                    300,
                    3,
                    &mut crate::rl::EnvReward,
                    &irl::progress::NoProgress,
                )
                .unwrap()
            })
        };
        let (one, three) = (run(1), run(3));
        assert_eq!(one.policy, three.policy);
        assert_eq!(one.critics, three.critics);
        assert_eq!(one.ent_coef.to_bits(), three.ent_coef.to_bits());
    }

    /// A run stopped after a checkpoint (as by a kill: nothing after the checkpoint survives)
    /// and resumed ends with the bytes of a run never stopped; the buffer's older files go.
    #[test]
    fn resume_after_a_stop_gives_the_same_bytes() {
        let cfg = SacConfig {
            hidden: vec![16, 16],
            learning_starts: 100,
            batch_size: 32,
            evaluations: 3,
            eval_episodes: 1,
            keep_best: true,
            ..SacConfig::for_env("Pendulum-v1")
        };
        let dir = tempfile::tempdir().unwrap();
        let ck = |resume: bool| Checkpoint {
            dir: dir.path().to_path_buf(),
            every: 1,
            resume,
        };
        let run = |resume: bool, progress: &dyn Progress| {
            let c = ck(resume);
            train_sac_with(
                "Pendulum-v1".into(),
                &cfg,
                3500,
                5,
                &mut crate::rl::EnvReward,
                Some((&c, "reward env")),
                progress,
            )
        };
        let whole = train_sac(
            "Pendulum-v1".into(),
            &cfg,
            3500,
            5,
            &mut crate::rl::EnvReward,
            &irl::progress::NoProgress,
        )
        .unwrap();
        let stopped = run(false, &crate::checkpoint::StopAfter::new(2500));
        assert!(matches!(stopped, Err(Error::Interrupted)), "{stopped:?}");
        let replays: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|f| f.starts_with("replay."))
            .collect();
        assert_eq!(replays, vec!["replay.2000.npz".to_string()]);
        let resumed = run(true, &irl::progress::NoProgress).unwrap();
        assert_eq!(resumed.policy, whole.policy);
        assert_eq!(resumed.critics, whole.critics);
        assert_eq!(resumed.episode_returns, whole.episode_returns);
        // (as CSV: a row without finished episodes has a NaN mean, which is not == itself)
        let csv = |t: &SacTrained| t.log.iter().map(LogRow::csv).collect::<Vec<_>>();
        assert_eq!(csv(&resumed), csv(&whole));
        assert_eq!(resumed.best, whole.best);
        // Another seed's run refuses the checkpoint, naming what differs.
        let c = ck(true);
        let other = train_sac_with(
            "Pendulum-v1".into(),
            &cfg,
            3500,
            6,
            &mut crate::rl::EnvReward,
            Some((&c, "reward env")),
            &irl::progress::NoProgress,
        )
        .unwrap_err();
        assert!(other.to_string().contains("seed"), "{other}");
    }

    /// A short run on Pendulum-v1 beats the random policy (≈ −1200) by a clear margin:
    /// rl-baselines3-zoo's SAC reaches −157 in 20k steps; here 64 × 64 networks for 6000.
    #[test]
    fn learns_pendulum() {
        let cfg = SacConfig {
            hidden: vec![64, 64],
            learning_starts: 500,
            evaluations: 1,
            eval_episodes: 5,
            ..SacConfig::for_env("Pendulum-v1")
        };
        let t = train_sac(
            "Pendulum-v1".into(),
            &cfg,
            6000,
            0,
            &mut crate::rl::EnvReward,
            &irl::progress::NoProgress,
        )
        .unwrap();
        let (mean, _) = t.log.last().unwrap().eval.unwrap();
        eprintln!(
            "SAC Pendulum-v1, 6000 steps: eval {mean:.1}, α {:.3}",
            t.ent_coef
        );
        assert!(mean > -500.0, "eval mean return {mean}");
        // The saved policy acts as the trained one.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.safetensors");
        t.policy.save(&path, "Pendulum-v1", &[]).unwrap();
        let (back, meta) = Policy::load(&path).unwrap();
        assert_eq!(meta["squash"], "tanh");
        assert_eq!(meta["activation"], "relu");
        assert_eq!(back, t.policy);
    }
}
