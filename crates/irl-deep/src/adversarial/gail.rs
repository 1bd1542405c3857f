//! Generative adversarial imitation learning (Ho & Ermon 2016), as the lecture gives it:
//!
//! ```text
//! repeat
//!   D_L ← roll out π_θ
//!   discriminator steps: max_φ E_{D_L}[log D_φ(s,a)] + E_{D_T}[log(1 − D_φ(s,a))]
//!   entropy-regularised policy-gradient step (TRPO, or PPO) with reward r = −log D_φ(s,a)
//! ```
//!
//! D_φ = σ(z_φ) is p(learner | s, a), so r = −log D is large where the discriminator takes the
//! policy for the teacher (other forms of the reward: [`RewardForm`]). What keeps it from being
//! fragile: the discriminator's inputs are standardised by the demonstrations' statistics
//! (actions one-hot), each round it takes a few minibatch steps on balanced learner/teacher
//! samples (not to convergence), the reward is scaled by its running root mean square and
//! clipped so the generator's step size does not depend on how sure D has become, and
//! terminated episodes go on in an absorbing state (see [`crate::adversarial::absorbing`])
//! whose reward is the optimal discriminator's there, from both sides' fixed-horizon
//! occupancy of it (as AIRL's g(s_a)), so the reward's sign does not decide the episodes'
//! length.

use ndarray::Array2;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use irl::{Progress, Result};
use irl_gym::Space;

use crate::adversarial::absorbing::{
    AbsorbingWeight, Occupancy, absorbing_log_ratio, count, with_absorbing_rows,
};
use crate::adversarial::discriminator::Discriminator;
use crate::adversarial::reward_file::{LearnedReward, RewardModel};
use crate::adversarial::{
    Generator, InputNorm, InputStats, RewardForm, RewardNorm, SourceState, clip_action_inputs,
    interpolates, state_action_inputs,
};
use crate::checkpoint::{Checkpoint, State, Stateful};
use crate::expert::ExpertData;
use crate::policy::{ActionSpace, ObsNormalizer};
use crate::rl::rollout::action_space_of;
use crate::rl::{PpoConfig, RewardSource, Trained, TransitionBatch, TrpoConfig};

/// GAIL's settings (imitation's `GAIL` / `BasicRewardNet` defaults where it has them).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GailConfig {
    /// The generator and its settings (TRPO as in the paper; PPO as imitation).
    #[serde(skip)]
    pub generator: Generator,
    /// Hidden widths of the discriminator (imitation: 32, 32).
    pub disc_hidden: Vec<usize>,
    /// Adam's learning rate for the discriminator (torch default 1e-3).
    pub disc_lr: f64,
    /// Discriminator minibatch steps per round.
    pub n_disc_updates_per_round: usize,
    /// Teacher samples (and as many learner samples) per discriminator step.
    pub demo_batch_size: usize,
    /// L2 weight decay of the discriminator.
    pub disc_weight_decay: f64,
    /// Weight λ of the discriminator's gradient penalty (λ/2)·E‖∇_x z‖² between learner and
    /// teacher samples (see [`interpolates`]; 0 = none). Default 0.1: without it, on tasks
    /// whose experts can fall (Walker2d-v5), D separates the living states so well that falling
    /// early, into the absorbing state, is where the learner looks most like the expert; λ ≥ 1
    /// flattens D so much on the tasks where ending is success (MountainCar-v0) that the
    /// reward no longer leads to the goal, and even 0.1 slows them (docs/design/defaults.md).
    pub grad_penalty: f64,
    /// Standardise the reward by its running mean / std.
    pub normalize_reward: bool,
    /// Also subtract the running mean (see [`RewardNorm`]; off by default).
    pub center_reward: bool,
    /// Clip the (standardised) reward to ±this.
    pub reward_clip: f64,
    /// The reward as a function of D (see [`RewardForm`]).
    pub reward_form: RewardForm,
    /// Complete terminated episodes with an absorbing state (see
    /// [`crate::adversarial::absorbing`]); off: a terminal step has no future (the fixed sign
    /// of the reward then decides whether ending early pays).
    pub absorbing: bool,
    /// How the discriminator's observation inputs are standardised (see [`InputNorm`]).
    pub input_norm: InputNorm,
    /// With `absorbing`: the live states' logits are put in the fixed-horizon measure of the
    /// absorbing state's, f(s) = f_net(s) + ln(L_T/L_L)
    /// ([`live_log_ratio`](crate::adversarial::absorbing::live_log_ratio)).
    pub live_shift: bool,
    /// With `absorbing`: the weight per rollout of the learner's earlier rollouts in its
    /// absorbing occupancy, in (0, 1]: 1 pools every rollout alike, less weighs the recent
    /// ones (about 1/(1 − decay) rollouts).
    pub learner_decay: f64,
}

impl GailConfig {
    /// Defaults for a Gymnasium id with a TRPO generator (the per-env TRPO settings).
    pub fn trpo(env_id: &str) -> Self {
        GailConfig {
            generator: Generator::Trpo(TrpoConfig::for_env(env_id)),
            ..Self::base()
        }
    }

    /// Defaults for a Gymnasium id with a PPO generator (the per-env PPO settings).
    pub fn ppo(env_id: &str) -> Self {
        GailConfig {
            generator: Generator::Ppo(PpoConfig::for_env(env_id)),
            ..Self::base()
        }
    }

    pub(crate) fn base() -> Self {
        GailConfig {
            generator: Generator::Trpo(TrpoConfig::default()),
            disc_hidden: vec![32, 32],
            disc_lr: 1e-3,
            n_disc_updates_per_round: 4,
            demo_batch_size: 1024,
            disc_weight_decay: 0.0,
            grad_penalty: 0.1,
            normalize_reward: true,
            center_reward: false,
            reward_clip: 10.0,
            reward_form: RewardForm::NegLogD,
            absorbing: true,
            input_norm: InputNorm::FirstRollout,
            live_shift: true,
            learner_decay: 1.0,
        }
    }

    /// Check the settings; the error names the first bad field.
    pub fn validate(&self) -> std::result::Result<(), String> {
        if self.disc_hidden.contains(&0) {
            return Err("`disc_hidden` widths must be positive".into());
        }
        if !(self.disc_lr > 0.0 && self.disc_lr.is_finite()) {
            return Err("`disc_lr` must be positive".into());
        }
        if self.demo_batch_size == 0 {
            return Err("`demo_batch_size` must be at least 1".into());
        }
        if !(self.disc_weight_decay >= 0.0 && self.disc_weight_decay.is_finite()) {
            return Err("`disc_weight_decay` must be ≥ 0".into());
        }
        if !(self.grad_penalty >= 0.0 && self.grad_penalty.is_finite()) {
            return Err(format!(
                "`grad_penalty` must be ≥ 0, got {}",
                self.grad_penalty
            ));
        }
        if self.reward_clip.is_nan() || self.reward_clip <= 0.0 {
            return Err("`reward_clip` must be positive".into());
        }
        if !(self.learner_decay > 0.0 && self.learner_decay <= 1.0) {
            return Err(format!(
                "`learner_decay` must be in (0, 1], got {}",
                self.learner_decay
            ));
        }
        if self.absorbing && self.generator.gamma() >= 1.0 {
            return Err("absorbing states need the generator's `gamma` below 1".into());
        }
        Ok(())
    }
}

/// GAIL's discriminator as the generator's reward source.
pub struct GailReward {
    /// The settings.
    pub cfg: GailConfig,
    /// The discriminator D_φ = σ(z_φ).
    pub disc: Discriminator,
    /// The action space: discrete actions enter one-hot, the learner's continuous ones clipped
    /// to the box ([`clip_action_inputs`]).
    space: ActionSpace,
    /// The demonstrations' discriminator inputs, then one absorbing row per terminated
    /// trajectory (with `absorbing`).
    pub expert_x: Array2<f64>,
    expert: ExpertData,
    /// The last rollout's inputs, then one absorbing row per terminated step (with `absorbing`).
    pub learner_x: Array2<f64>,
    /// The demonstrations' absorbing occupancy (the fixed-horizon occupancy,
    /// [`AbsorbingWeight::Remaining`], as the learner's in `state`).
    teacher_abs: Occupancy,
    /// Normalisers, stream, the learner's absorbing occupancy, the last step.
    state: SourceState,
}

impl GailReward {
    /// A fresh discriminator for `expert` on an environment with `act_space`.
    pub fn new(cfg: GailConfig, expert: &ExpertData, act_space: &Space, seed: u64) -> Self {
        let inputs = InputStats::new(cfg.input_norm, expert.obs.view());
        let expert_x = expert_inputs(inputs.norm(), expert, act_space.n(), cfg.absorbing);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream((1 << 32) + 16);
        let mut disc = Discriminator::new(
            expert_x.ncols(),
            &cfg.disc_hidden,
            cfg.disc_lr,
            cfg.disc_weight_decay,
            &mut rng,
        );
        disc.grad_penalty = cfg.grad_penalty;
        GailReward {
            state: SourceState::new(
                inputs,
                RewardNorm::new(cfg.reward_clip, cfg.center_reward),
                rng,
            ),
            cfg,
            disc,
            space: action_space_of(act_space),
            expert_x,
            expert: expert.clone(),
            learner_x: Array2::zeros((0, 0)),
            teacher_abs: Occupancy::of(
                AbsorbingWeight::Remaining,
                &expert.terminal,
                &expert.episode_len,
                expert.time_limit,
                expert.terminal.len(),
            ),
        }
    }

    /// (loss, accuracy) of the last discriminator step.
    pub fn last(&self) -> (f64, f64) {
        self.state.last
    }

    /// The absorbing state's raw reward: the reward form at the optimal discriminator's
    /// logit there, z* = ln(ρ_L(s_a) / ρ_T(s_a)), from both sides' fixed-horizon occupancy
    /// ([`absorbing_log_ratio`]). Not the network's output at s_a: one indicator input seen
    /// once per termination, it stayed less sure of the learner than the falling states
    /// around it, and on Hopper-v5 the bootstrapped r(s_a)/(1 − γ) paid the generator to fall.
    fn absorbing_raw_reward(&self) -> f64 {
        let z = -absorbing_log_ratio(self.teacher_abs, self.state.learner);
        self.cfg.reward_form.reward(z)
    }

    /// What is subtracted from the network's logit on the states alive: ln(L_T/L_L) (see
    /// [`live_log_ratio`](crate::adversarial::absorbing::live_log_ratio))
    /// with absorbing states and `live_shift`, else 0.
    fn logit_shift(&self) -> f64 {
        let on = self.cfg.absorbing && self.cfg.live_shift;
        self.state.live_shift(on, self.teacher_abs)
    }

    /// The unnormalised reward (its [`RewardForm`] of the logit) of discriminator inputs `x`.
    pub fn raw_reward(&mut self, x: ndarray::ArrayView2<'_, f64>) -> Vec<f64> {
        let form = self.cfg.reward_form;
        let c = self.logit_shift();
        self.disc
            .logits(x)
            .into_iter()
            .map(|z| form.reward(z - c))
            .collect()
    }
}

impl GailReward {
    /// The learned reward as a file's contents ([`LearnedReward`]) for `env`.
    pub fn learned(&self, env: &str) -> LearnedReward {
        LearnedReward {
            env: env.into(),
            model: RewardModel::Discriminator {
                net: self.disc.net.clone(),
                form: self.cfg.reward_form,
                r_abs: self.cfg.absorbing.then(|| self.absorbing_raw_reward()),
            },
            norm: self.state.inputs.norm().clone(),
            n_actions: self.space.n(),
            act_dim: self.space.act_dim(),
            absorbing: self.cfg.absorbing,
            gamma: self.cfg.generator.gamma(),
            entropy_weight: 0.0,
            live_shift: self.logit_shift(),
        }
    }
}

/// The demonstrations' discriminator inputs under `norm`, then one absorbing row per
/// terminated trajectory (with `absorbing`). Their actions are within the bounds already
/// (`expert_data` refuses others).
fn expert_inputs(
    norm: &ObsNormalizer,
    expert: &ExpertData,
    n_actions: Option<usize>,
    absorbing: bool,
) -> Array2<f64> {
    let mut x = Array2::zeros((0, 0));
    state_action_inputs(
        norm,
        expert.obs.view(),
        expert.acts.view(),
        n_actions,
        absorbing,
        &mut x,
    );
    if absorbing {
        with_absorbing_rows(x.view(), expert.n_terminated())
    } else {
        x
    }
}

/// Rows `idx` of `src` into `dst` (resized when needed).
fn gather(src: &Array2<f64>, idx: &[usize], dst: &mut Array2<f64>) {
    if dst.dim() != (idx.len(), src.ncols()) {
        *dst = Array2::zeros((idx.len(), src.ncols()));
    }
    for (r, &k) in idx.iter().enumerate() {
        dst.row_mut(r).assign(&src.row(k));
    }
}

/// `m` distinct indices of `0..n` (all of them, shuffled, when m ≥ n): partial Fisher–Yates.
pub(crate) fn sample_indices(
    rng: &mut ChaCha8Rng,
    n: usize,
    m: usize,
    pool: &mut Vec<usize>,
) -> Vec<usize> {
    pool.clear();
    pool.extend(0..n);
    let m = m.min(n);
    for i in 0..m {
        let j = rng.random_range(i..n);
        pool.swap(i, j);
    }
    pool[..m].to_vec()
}

impl RewardSource for GailReward {
    fn rewards(&mut self, batch: &TransitionBatch<'_>, out: &mut [f64]) {
        let absorbing = self.cfg.absorbing;
        if self.state.inputs.update(self.expert.obs.view(), batch.obs) {
            let norm = self.state.inputs.norm();
            self.expert_x = expert_inputs(norm, &self.expert, self.space.n(), absorbing);
        }
        let mut x = std::mem::take(&mut self.learner_x);
        state_action_inputs(
            self.state.inputs.norm(),
            batch.obs,
            batch.acts,
            self.space.n(),
            absorbing,
            &mut x,
        );
        clip_action_inputs(&mut x, batch.obs.ncols(), &self.space);
        if absorbing {
            x = with_absorbing_rows(x.view(), count(batch.terminated));
        }
        let m = self.cfg.demo_batch_size;
        let mut pool = Vec::new();
        let mut bl = Array2::zeros((0, 0));
        let mut bt = Array2::zeros((0, 0));
        for _ in 0..self.cfg.n_disc_updates_per_round {
            let rng = &mut self.state.rng;
            let il = sample_indices(rng, x.nrows(), m, &mut pool);
            let it = sample_indices(rng, self.expert_x.nrows(), m, &mut pool);
            gather(&x, &il, &mut bl);
            gather(&self.expert_x, &it, &mut bt);
            let x_hat =
                (self.disc.grad_penalty > 0.0).then(|| interpolates(bl.view(), bt.view(), rng));
            self.state.last =
                self.disc
                    .step(bl.view(), bt.view(), x_hat.as_ref().map(|x| x.view()));
        }
        if absorbing {
            let o = Occupancy::of(
                AbsorbingWeight::Remaining,
                batch.terminated,
                batch.episode_len,
                self.expert.time_limit,
                out.len(),
            );
            self.state.add_learner(o, self.cfg.learner_decay);
        }
        let r = self.raw_reward(x.slice(ndarray::s![..out.len(), ..]));
        out.copy_from_slice(&r);
        let r_abs = absorbing.then(|| self.absorbing_raw_reward());
        self.state.r_abs = self
            .state
            .reward_norm
            .finish(self.cfg.normalize_reward, out, r_abs);
        self.learner_x = x;
    }

    fn absorbing_reward(&self) -> Option<f64> {
        self.state.r_abs
    }
    fn status(&self) -> String {
        let (loss, acc) = self.state.last;
        format!("D loss {loss:.3} acc {acc:.2}")
    }
    fn disc_stats(&self) -> Option<(f64, f64, f64)> {
        let (l, t) = self.disc.last_accuracies;
        Some((self.state.last.0, l, t))
    }
    fn save_state(&self, key: &str, s: &mut State) {
        self.disc.save_state(&format!("{key}.disc"), s);
        self.state.save_state(key, s);
    }
    fn load_state(&mut self, key: &str, s: &State) -> Result<()> {
        self.disc.load_state(&format!("{key}.disc"), s)?;
        self.state.load_state(key, s)?;
        // The demonstrations' inputs under the restored normaliser.
        self.expert_x = expert_inputs(
            self.state.inputs.norm(),
            &self.expert,
            self.space.n(),
            self.cfg.absorbing,
        );
        Ok(())
    }
}

/// What a GAIL run produced: the generator's training and the discriminator.
pub struct GailFit {
    /// The generator's training: policy, value function and learning curves.
    pub trained: Trained,
    /// The reward source as trained: the discriminator and its input normaliser.
    pub reward: GailReward,
}

/// GAIL on `sim` (a simulator id, or the caller's environments) from `expert` for (at least)
/// `total_steps` environment steps.
pub fn train_gail<'a>(
    sim: impl Into<crate::rl::Simulator<'a>>,
    expert: &ExpertData,
    cfg: &GailConfig,
    total_steps: u64,
    seed: u64,
    checkpoint: Option<&Checkpoint>,
    progress: &dyn Progress,
) -> Result<GailFit> {
    cfg.validate()
        .map_err(|m| irl::Error::invalid(format!("GAIL settings: {m}")))?;
    let sim = sim.into();
    let (obs_space, space, _) = sim.spaces()?;
    if expert.obs.ncols() != obs_space.dim() {
        return Err(irl::Error::invalid(format!(
            "GAIL: demonstrations of width {}, but {}'s observations have width {}",
            expert.obs.ncols(),
            sim.name(),
            obs_space.dim()
        )));
    }
    // The discriminator's inputs: observation, action (one-hot when discrete), indicator.
    let n_in = obs_space.dim() + space.n().unwrap_or(space.dim()) + usize::from(cfg.absorbing);
    crate::nn::ensure_fits(n_in, &cfg.disc_hidden, 1)?;
    let made_by = format!(
        "GAIL\n{cfg:?}\ndemonstrations {:016x}",
        expert.fingerprint()
    );
    let mut reward = GailReward::new(cfg.clone(), expert, &space, seed);
    let trained = crate::rl::on_policy::train_with(
        sim,
        &cfg.generator,
        total_steps,
        seed,
        &mut reward,
        checkpoint.map(|c| (c, made_by.as_str())),
        progress,
    )?;
    Ok(GailFit { trained, reward })
}

impl Default for GailConfig {
    /// The settings without a task's tuning (a TRPO generator with sb3-contrib's defaults).
    fn default() -> Self {
        Self::base()
    }
}
