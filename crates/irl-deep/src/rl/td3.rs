//! TD3 (Fujimoto, van Hoof and Meger 2018, "Addressing Function Approximation Error in
//! Actor-Critic Methods"): a deterministic actor a = tanh(μ(s)), twin critics, on a replay
//! buffer.
//!
//! ```text
//! every environment step (after `learning_starts` uniformly random ones):
//!   act a = clip(tanh μ(s) + N(0, action_noise²), −1, 1), store the transition
//!   gradient_steps times, on a uniform minibatch:
//!     a′ = clip(tanh μ′(s′) + clip(N(0, target_policy_noise²), ±target_noise_clip), −1, 1)
//!     y = r + γ (1 − terminated) min_k Q′_k(s′, a′)                  (target smoothing, clipped double Q)
//!     Q_k ← Adam on Σ_k mean (Q_k(s, a) − y)²
//!     every `policy_delay` steps: μ ← Adam on −mean Q₁(s, tanh μ(s)); μ′, Q′_k ← Polyak (τ)
//! ```
//!
//! Stable-Baselines3's `TD3` defaults (ReLU 400 × 300 with torch's initialisation, Adam at
//! 1e-3, batch 256, τ 0.005, policy delay 2, target noise 0.2 clipped at 0.5) and
//! rl-baselines3-zoo's `td3.yml` MuJoCo entries (10 000 random steps first, Gaussian action
//! noise 0.1). Actions live in (−1, 1)ᵈ in the buffer and the critics, as SAC's. The policy
//! file is the squashed policy without a log-std head: its layers give μ, the action is
//! low + (tanh μ + 1)(high − low)/2 (interfaces §5).
//!
//! Seeds: networks from stream 2³² + 1 of the seed, minibatches from 2³² + 3, the update's
//! noise from 2³² + 4, the acting noise from the loop's 2³².

// Index loops over the batch read like the formulas they apply.
#![allow(clippy::needless_range_loop)]

use ndarray::{Array2, ArrayView2, s};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use irl::{Error, Progress, Result};

use crate::checkpoint::{Checkpoint, State, Stateful};
use crate::nn::{Activation, Adam, AdamConfig, Init, Mlp, Precision, Workspace, tanh};
use crate::policy::{ActionSpace, Policy};
use crate::rl::Simulator;
use crate::rl::off_policy::{self, LoopSettings, OffPolicyLearner, Run, Stats};
use crate::rl::replay::{self, Batch, ReplayBuffer};
use crate::rl::rollout::RewardSource;
use crate::rl::sac::concat_into;
use crate::rl::soft::Bounds;
use crate::rl::td::{polyak, td_target};

/// TD3's settings: Stable-Baselines3's `TD3` defaults ([`Td3Config::default`]) and
/// rl-baselines3-zoo's tuned entries ([`Td3Config::for_env`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Td3Config {
    /// Parallel environments (one lane of the buffer each).
    pub n_envs: usize,
    /// Transitions the replay buffer holds.
    pub buffer_size: usize,
    /// Transitions per gradient step.
    pub batch_size: usize,
    /// Environment steps of uniformly random actions before the first update.
    pub learning_starts: u64,
    /// Adam's learning rate (actor and critics).
    pub learning_rate: f64,
    /// Adam's ε.
    pub adam_eps: f64,
    /// Polyak coefficient τ of the targets, in (0, 1].
    pub tau: f64,
    /// Discount γ.
    pub gamma: f64,
    /// Steps of every environment between updates.
    pub train_freq: usize,
    /// Gradient steps per update.
    pub gradient_steps: usize,
    /// Critic steps per actor (and target) step.
    pub policy_delay: usize,
    /// Standard deviation of the exploring action's Gaussian noise, in the (−1, 1) units.
    pub action_noise: f64,
    /// Standard deviation of the target action's smoothing noise.
    pub target_policy_noise: f64,
    /// The smoothing noise's clip.
    pub target_noise_clip: f64,
    /// Rewards summed before the bootstrap (n-step returns).
    pub n_step: usize,
    /// Hidden widths of the actor and of each critic.
    pub hidden: Vec<usize>,
    /// The networks' arithmetic: `f32` (the default, several times faster) or `f64`; the
    /// parameters, files and checkpoints are f64 either way.
    pub precision: Precision,
    /// Evaluations of the current policy over the run (0: none; built-in simulators only).
    pub evaluations: usize,
    /// Episodes per evaluation.
    pub eval_episodes: usize,
    /// Return the best-evaluated policy instead of the last one.
    pub keep_best: bool,
}

impl Default for Td3Config {
    /// Stable-Baselines3's `TD3` defaults, with rl-baselines3-zoo's Gaussian action noise 0.1
    /// (SB3 has none by default; the zoo sets it on every continuous task).
    fn default() -> Self {
        Td3Config {
            n_envs: 1,
            buffer_size: 1_000_000,
            batch_size: 256,
            learning_starts: 100,
            learning_rate: 1e-3,
            adam_eps: 1e-8,
            tau: 0.005,
            gamma: 0.99,
            train_freq: 1,
            gradient_steps: 1,
            policy_delay: 2,
            action_noise: 0.1,
            target_policy_noise: 0.2,
            target_noise_clip: 0.5,
            n_step: 1,
            hidden: vec![400, 300],
            precision: Precision::F32,
            evaluations: 20,
            eval_episodes: 10,
            keep_best: false,
        }
    }
}

impl Td3Config {
    /// The defaults for a Gymnasium id: rl-baselines3-zoo's `td3.yml` (the MuJoCo tasks: 10 000
    /// random steps first), SB3's defaults elsewhere.
    pub fn for_env(id: &str) -> Self {
        let d = Td3Config::default();
        match id {
            "Hopper-v5" | "HalfCheetah-v5" | "Walker2d-v5" | "Ant-v5" | "Humanoid-v5"
            | "Swimmer-v5" => Td3Config {
                learning_starts: 10_000,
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
        if self.policy_delay == 0 {
            return Err("`policy_delay` must be at least 1".into());
        }
        if self.n_step == 0 {
            return Err("`n_step` must be at least 1".into());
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
        for (name, v) in [
            ("action_noise", self.action_noise),
            ("target_policy_noise", self.target_policy_noise),
            ("target_noise_clip", self.target_noise_clip),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(format!("`{name}` is {v}; it must be a finite number ≥ 0"));
            }
        }
        Ok(())
    }
}

/// The CSV header of TD3's learning curve (`--log`): the loop's columns with the means over
/// the gradient steps since the previous row of the actor's loss −Q₁ (over the delayed
/// steps), the critics' loss, the mean Q₁(s, a) of the minibatch, and an empty column.
pub const LOG_HEADER: &str = "steps,episodes,mean_return,actor_loss,critic_loss,q_mean,unused,eval_mean_return,eval_std_return";

/// The learner's state: networks, targets, optimisers, streams.
pub struct Td3 {
    cfg: Td3Config,
    act_dim: usize,
    actor: Policy,
    actor_target: Mlp,
    critics: [Mlp; 2],
    targets: [Mlp; 2],
    actor_opt: Adam,
    critic_opt: [Adam; 2],
    sampler: ChaCha8Rng,
    noise: ChaCha8Rng,
    gradient_steps: u64,
    last_actor_loss: f64,
    ws: Ws,
}

#[derive(Default)]
struct Ws {
    batch: Batch,
    actor: Workspace,
    critic: [Workspace; 2],
    target: [Workspace; 2],
    sa: Array2<f64>,
    grad: [Vec<f64>; 2],
    grad_actor: Vec<f64>,
}

/// TD3's actor loss L = −mean_i Q₁(s_i, tanh μ(s_i)) from the actor's output `mu` (its forward
/// pass in `actor_ws`), and its gradient by the actor's parameters into `grad`, through the
/// critic's input gradient (the critic held). Returns L.
#[allow(clippy::too_many_arguments)]
fn actor_loss_grad(
    actor: &Mlp,
    critic: &Mlp,
    obs: ArrayView2<'_, f64>,
    mu: ArrayView2<'_, f64>,
    actor_ws: &mut Workspace,
    critic_ws: &mut Workspace,
    sa: &mut Array2<f64>,
    grad: &mut Vec<f64>,
) -> f64 {
    let (b, d) = obs.dim();
    let m = mu.ncols();
    let a = mu.mapv(tanh);
    concat_into(obs, a.view(), sa);
    let q = critic.forward(sa.view(), critic_ws);
    let loss = -q.sum() / b as f64;
    let dq = Array2::from_elem((b, 1), -1.0 / b as f64);
    let mut dx = Array2::zeros((b, d + m));
    critic.vjp_input(critic_ws, dq.view(), dx.view_mut());
    let dmu = ndarray::Zip::from(&dx.slice(s![.., d..]))
        .and(&a)
        .map_collect(|g, a| g * (1.0 - a * a));
    grad.resize(actor.n_params(), 0.0);
    actor.vjp(actor_ws, dmu.view(), grad, None);
    loss
}

impl Td3 {
    /// A learner for observations of `obs_dim` and the box `space`, its networks drawn from
    /// `seed`.
    pub fn new(cfg: &Td3Config, obs_dim: usize, space: &ActionSpace, seed: u64) -> Result<Self> {
        cfg.validate()
            .map_err(|m| Error::invalid(format!("td3 settings: {m}")))?;
        Bounds::from_space(space).map_err(|e| {
            Error::invalid(format!(
                "td3: {e} (TD3 needs a continuous action space; for discrete actions use dqn, soft-q, ppo or trpo)"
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
        let net = |n_in, n_out, rng: &mut ChaCha8Rng| {
            Mlp::new(&sizes(n_in, n_out), Init::Uniform, rng)
                .with_activation(Activation::Relu)
                .with_precision(cfg.precision)
        };
        let actor_net = net(obs_dim, m, &mut init);
        let critics = [
            net(obs_dim + m, 1, &mut init),
            net(obs_dim + m, 1, &mut init),
        ];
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
        Ok(Td3 {
            act_dim: m,
            actor_opt: adam(actor_net.n_params()),
            critic_opt: [adam(critics[0].n_params()), adam(critics[1].n_params())],
            actor_target: actor_net.clone(),
            actor: Policy::squashed(actor_net, space.clone())?,
            targets: critics.clone(),
            critics,
            sampler: replay::sampler(seed),
            noise,
            gradient_steps: 0,
            last_actor_loss: f64::NAN,
            ws: Ws::default(),
            cfg: cfg.clone(),
        })
    }

    fn step(&mut self, buffer: &ReplayBuffer) -> Result<Stats> {
        let (b, m) = (self.cfg.batch_size, self.act_dim);
        let slots = buffer.sample(b, &mut self.sampler)?;
        let ws = &mut self.ws;
        buffer.gather(&slots, self.cfg.n_step, self.cfg.gamma, &mut ws.batch);
        let bf = b as f64;
        // The smoothed target action a′ and y = r + γᵏ (1 − terminated) min_k Q′_k(s′, a′).
        let (sigma, clip) = (self.cfg.target_policy_noise, self.cfg.target_noise_clip);
        let eps: Vec<f64> = (0..b * m)
            .map(|_| {
                let z: f64 = StandardNormal.sample(&mut self.noise);
                (z * sigma).clamp(-clip, clip)
            })
            .collect();
        let mut next_a = self
            .actor_target
            .forward(ws.batch.next_obs.view(), &mut ws.actor)
            .mapv(tanh);
        for (a, e) in next_a.iter_mut().zip(&eps) {
            *a = (*a + e).clamp(-1.0, 1.0);
        }
        concat_into(ws.batch.next_obs.view(), next_a.view(), &mut ws.sa);
        let sa = ws.sa.view();
        let [t0, t1] = &self.targets;
        let [tw0, tw1] = &mut ws.target;
        let (q0, q1) = rayon::join(
            || t0.forward(sa, tw0).column(0).to_vec(),
            || t1.forward(sa, tw1).column(0).to_vec(),
        );
        let bt = &ws.batch;
        let y: Vec<f64> = (0..b)
            .map(|i| {
                td_target(
                    bt.rewards[i],
                    bt.discounts[i],
                    bt.terminated[i],
                    q0[i].min(q1[i]),
                )
            })
            .collect();

        // The critics, side by side: Σ_k mean (Q_k − y)² (SB3's sum of the two MSEs).
        concat_into(bt.obs.view(), bt.acts.view(), &mut ws.sa);
        let sa = ws.sa.view();
        let [c0, c1] = &mut self.critics;
        let [o0, o1] = &mut self.critic_opt;
        let [cw0, cw1] = &mut ws.critic;
        let [g0, g1] = &mut ws.grad;
        let step = |c: &mut Mlp, opt: &mut Adam, cws: &mut Workspace, g: &mut Vec<f64>| {
            let q = c.forward(sa, cws);
            let mut dq = Array2::zeros((b, 1));
            let (mut loss, mut q_mean) = (0.0, 0.0);
            for i in 0..b {
                let e = q[[i, 0]] - y[i];
                loss += e * e / bf;
                q_mean += q[[i, 0]] / bf;
                dq[[i, 0]] = 2.0 * e / bf;
            }
            g.resize(c.n_params(), 0.0);
            c.vjp(cws, dq.view(), g, None);
            opt.step(c.params_mut(), g);
            (loss, q_mean)
        };
        let ((l0, q_mean), (l1, _)) =
            rayon::join(|| step(c0, o0, cw0, g0), || step(c1, o1, cw1, g1));

        // The delayed actor and targets.
        self.gradient_steps += 1;
        if self
            .gradient_steps
            .is_multiple_of(self.cfg.policy_delay as u64)
        {
            let obs = ws.batch.obs.view();
            let mu = self.actor.net().forward(obs, &mut ws.actor).to_owned();
            let [cw0, _] = &mut ws.critic;
            self.last_actor_loss = actor_loss_grad(
                self.actor.net(),
                &self.critics[0],
                obs,
                mu.view(),
                &mut ws.actor,
                cw0,
                &mut ws.sa,
                &mut ws.grad_actor,
            );
            self.actor_opt
                .step(self.actor.net_mut().params_mut(), &mut ws.grad_actor);
            let tau = self.cfg.tau;
            polyak(
                self.actor_target.params_mut(),
                self.actor.net().params(),
                tau,
            );
            for k in 0..2 {
                polyak(self.targets[k].params_mut(), self.critics[k].params(), tau);
            }
        }
        Ok([self.last_actor_loss, l0 + l1, q_mean, f64::NAN])
    }
}

impl OffPolicyLearner for Td3 {
    fn act(&mut self, x: ArrayView2<'_, f64>, _progress: f64, rng: &mut ChaCha8Rng) -> Array2<f64> {
        let sigma = self.cfg.action_noise;
        let mut a = self.actor.net().forward(x, &mut self.ws.actor).mapv(tanh);
        for v in a.iter_mut() {
            let z: f64 = StandardNormal.sample(rng);
            *v = (*v + sigma * z).clamp(-1.0, 1.0);
        }
        a
    }
    fn gradient_step(&mut self, buffer: &ReplayBuffer) -> Result<Stats> {
        let mut st = self.step(buffer)?;
        // Before the first delayed step there is no actor loss yet: report the critics'.
        if !st[0].is_finite() {
            st[0] = 0.0;
        }
        Ok(st)
    }
    fn policy(&self) -> Policy {
        crate::rl::sac::f64_policy(&self.actor)
    }
    fn gradient_steps(&self) -> u64 {
        self.gradient_steps
    }
    fn save_state(&self, st: &mut State) {
        self.actor.save_state("td3.actor", st);
        self.actor_target.save_state("td3.actor_target", st);
        for k in 0..2 {
            self.critics[k].save_state(&format!("td3.critic{k}"), st);
            self.targets[k].save_state(&format!("td3.target{k}"), st);
            self.critic_opt[k].save_state(&format!("td3.critic{k}_opt"), st);
        }
        self.actor_opt.save_state("td3.actor_opt", st);
        st.put_rng("td3.sampler", &self.sampler);
        st.put_rng("td3.noise", &self.noise);
        st.put_count("td3.gradient_steps", self.gradient_steps);
        st.put("td3.last_actor_loss", &[self.last_actor_loss]);
    }
    fn load_state(&mut self, st: &State) -> Result<()> {
        self.actor.load_state("td3.actor", st)?;
        self.actor_target.load_state("td3.actor_target", st)?;
        for k in 0..2 {
            self.critics[k].load_state(&format!("td3.critic{k}"), st)?;
            self.targets[k].load_state(&format!("td3.target{k}"), st)?;
            self.critic_opt[k].load_state(&format!("td3.critic{k}_opt"), st)?;
        }
        self.actor_opt.load_state("td3.actor_opt", st)?;
        self.sampler = st.rng("td3.sampler")?;
        self.noise = st.rng("td3.noise")?;
        self.gradient_steps = st.count("td3.gradient_steps", u64::MAX >> 1)?;
        self.last_actor_loss = st.floats("td3.last_actor_loss", 1)?[0];
        Ok(())
    }
}

/// Train TD3 on `sim` for `steps` environment steps; with a checkpoint as [`off_policy`]
/// saves it (`checkpoint.1` names what else made the run).
pub fn train_td3(
    sim: Simulator<'_>,
    cfg: &Td3Config,
    steps: u64,
    seed: u64,
    reward: &mut dyn RewardSource,
    checkpoint: Option<(&Checkpoint, &str)>,
    progress: &dyn Progress,
) -> Result<Run> {
    cfg.validate()
        .map_err(|m| Error::invalid(format!("td3 settings: {m}")))?;
    let (_, run) = off_policy::train(
        sim,
        cfg.n_envs,
        "td3",
        &format!("{cfg:?}"),
        &cfg.loop_settings(),
        steps,
        seed,
        reward,
        checkpoint,
        progress,
        |obs_dim, space| Td3::new(cfg, obs_dim, space, seed),
    )?;
    Ok(run)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The actor's gradient through tanh and the critic's input gradient, against central
    /// differences of −mean Q₁(s, tanh μ(s)).
    #[test]
    fn actor_gradient_matches_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (d, m, b) = (3, 2, 6);
        let actor = Mlp::new(&[d, 7, m], Init::Uniform, &mut rng).with_activation(Activation::Relu);
        let mut critic =
            Mlp::new(&[d + m, 6, 1], Init::Uniform, &mut rng).with_activation(Activation::Relu);
        let p: Vec<f64> = (0..critic.n_params())
            .map(|_| StandardNormal.sample(&mut rng))
            .collect();
        critic.set_params(&p);
        let obs = Array2::from_shape_fn((b, d), |_| StandardNormal.sample(&mut rng));
        let loss = |a: &Mlp| {
            let act = a.predict(obs.view()).mapv(tanh);
            let mut sa = Array2::zeros((0, 0));
            concat_into(obs.view(), act.view(), &mut sa);
            -critic.predict(sa.view()).sum() / b as f64
        };
        let (mut aw, mut cw, mut sa, mut grad) = (
            Workspace::default(),
            Workspace::default(),
            Array2::zeros((0, 0)),
            Vec::new(),
        );
        let mu = actor.forward(obs.view(), &mut aw).to_owned();
        let l = actor_loss_grad(
            &actor,
            &critic,
            obs.view(),
            mu.view(),
            &mut aw,
            &mut cw,
            &mut sa,
            &mut grad,
        );
        assert!((l - loss(&actor)).abs() < 1e-12);
        let h = 1e-6;
        for k in 0..actor.n_params() {
            let mut a = actor.clone();
            a.params_mut()[k] += h;
            let up = loss(&a);
            a.params_mut()[k] -= 2.0 * h;
            let fd = (up - loss(&a)) / (2.0 * h);
            assert!(
                (fd - grad[k]).abs() < 1e-6 * (1.0 + grad[k].abs()),
                "{k}: {fd} vs {}",
                grad[k]
            );
        }
    }

    /// Stopped after a checkpoint and resumed: the bytes of a run never stopped.
    #[test]
    fn resume_after_a_stop_gives_the_same_bytes() {
        let cfg = Td3Config {
            hidden: vec![16, 16],
            learning_starts: 100,
            batch_size: 32,
            evaluations: 0,
            ..Td3Config::for_env("Pendulum-v1")
        };
        let dir = tempfile::tempdir().unwrap();
        let ck = |resume| Checkpoint {
            dir: dir.path().to_path_buf(),
            every: 1,
            resume,
        };
        let run = |c: Option<&Checkpoint>, p: &dyn Progress| {
            train_td3(
                "Pendulum-v1".into(),
                &cfg,
                2500,
                4,
                &mut crate::rl::EnvReward,
                c.map(|c| (c, "reward env")),
                p,
            )
        };
        let whole = run(None, &irl::progress::NoProgress).unwrap();
        let stopped = run(Some(&ck(false)), &crate::checkpoint::StopAfter::new(1500));
        assert!(matches!(stopped, Err(Error::Interrupted)), "{stopped:?}");
        let resumed = run(Some(&ck(true)), &irl::progress::NoProgress).unwrap();
        assert_eq!(resumed.policy, whole.policy);
        assert_eq!(resumed.episode_returns, whole.episode_returns);
        assert_eq!(resumed.gradient_steps, whole.gradient_steps);
    }

    /// A short run on Pendulum-v1 beats the random policy (≈ −1200) by a clear margin.
    #[test]
    fn learns_pendulum() {
        let cfg = Td3Config {
            hidden: vec![64, 64],
            learning_starts: 500,
            evaluations: 1,
            eval_episodes: 5,
            ..Td3Config::for_env("Pendulum-v1")
        };
        let t = train_td3(
            "Pendulum-v1".into(),
            &cfg,
            6000,
            0,
            &mut crate::rl::EnvReward,
            None,
            &irl::progress::NoProgress,
        )
        .unwrap();
        let (mean, _) = t.log.last().unwrap().eval.unwrap();
        eprintln!("TD3 Pendulum-v1, 6000 steps: eval {mean:.1}");
        assert!(mean > -500.0, "eval mean return {mean}");
        assert!(t.policy.is_deterministic());
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("td3.safetensors");
        t.policy.save(&path, "Pendulum-v1", &[]).unwrap();
        let (back, meta) = Policy::load(&path).unwrap();
        assert_eq!(back, t.policy);
        assert_eq!(meta["squash"], "tanh");
        assert!(!meta.contains_key("log_std_min"));
    }
}
