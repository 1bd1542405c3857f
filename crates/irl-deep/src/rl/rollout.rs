//! On-policy rollouts over a [`VecEnv`]: the batch PPO and TRPO learn from, with GAE(λ)
//! advantages, bootstrapping on truncation, running observation normalisation and optional
//! reward scaling. The reward is pluggable ([`RewardSource`]): RL uses the simulator's,
//! GAIL / AIRL put a discriminator's in its place.
//!
//! Layout: time-major, row `t·n_envs + i` is environment `i` at step `t`.
//!
//! Episode boundaries: the vector env resets in the same step that ends an episode (and gives
//! the true final observation), so no stored step straddles two episodes. A *terminated* step
//! has no future, unless the reward source has an absorbing state (then its future is worth
//! V(s_a) = r(s_a)/(1 − γ)); a *truncated* one (time limit) still has one, worth V(final
//! obs). Either future is added to that step's reward as γ·V (as SB3 does for truncation), and
//! GAE is cut there in every case.

use ndarray::{Array2, ArrayView2, Axis};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use irl_gym::{Actions, Space, VecEnv, VecStep, VectorEnv};

use crate::checkpoint::{State, Stateful};
use crate::nn::Workspace;
use crate::policy::{ActionSpace, ObsNormalizer, Policy, RunningObsNorm, ValueNet};
use crate::rl::gae::{absorbing_value, gae};
use crate::rl::normalize::RewardScaler;

/// A batch of transitions handed to a [`RewardSource`] (rows aligned).
pub struct TransitionBatch<'a> {
    /// Raw observations s_t `(n, obs_dim)` (before normalisation).
    pub obs: ArrayView2<'a, f64>,
    /// Actions a_t `(n, act_dim)` as sampled (discrete: the index as f64; continuous:
    /// before clipping to the bounds).
    pub acts: ArrayView2<'a, f64>,
    /// Raw observations s_{t+1} the step reached (the true final observation at an episode's
    /// end, not the reset one).
    pub next_obs: ArrayView2<'a, f64>,
    /// The simulator's rewards.
    pub env_rewards: &'a [f64],
    /// Whether the step ended its episode by termination.
    pub terminated: &'a [bool],
    /// Whether the step ended its episode by truncation (the time limit).
    pub truncated: &'a [bool],
    /// The episode's length where it ended in this step (terminated or truncated), else 0.
    pub episode_len: &'a [usize],
}

impl TransitionBatch<'_> {
    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.env_rewards.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.env_rewards.is_empty()
    }
}

/// Where the rewards of a rollout come from: called once per rollout with all its
/// transitions; writes one reward per transition into `out`.
pub trait RewardSource {
    /// Write the reward of each transition of `batch` into `out` (`batch.len()` of them).
    fn rewards(&mut self, batch: &TransitionBatch<'_>, out: &mut [f64]);
    /// The reward per step of the absorbing state that terminated episodes go on in, in the
    /// units of `rewards`' output and as of its last call (`None`: a terminated episode has
    /// no future, as in the simulator). See `adversarial::absorbing`.
    fn absorbing_reward(&self) -> Option<f64> {
        None
    }
    /// The policy about to act, and the normaliser that turns raw observations into its
    /// inputs (AIRL's reward needs log π(a|s)).
    fn set_policy(&mut self, _policy: &Policy, _inputs: Option<&ObsNormalizer>) {}
    /// A short status for the progress bar (a discriminator's loss and accuracy).
    fn status(&self) -> String {
        String::new()
    }
    /// A discriminator's last loss and accuracies on the learner's and the demonstrations'
    /// samples, for the learning curve.
    fn disc_stats(&self) -> Option<(f64, f64, f64)> {
        None
    }
    /// Write what the next rewards depend on (a discriminator, its optimiser, its streams)
    /// into a checkpoint under `key`; nothing by default (a reward without a state).
    fn save_state(&self, _key: &str, _s: &mut State) {}
    /// Read back a [`RewardSource::save_state`].
    fn load_state(&mut self, _key: &str, _s: &State) -> irl::Result<()> {
        Ok(())
    }
}

/// The simulator's own reward.
pub struct EnvReward;

impl RewardSource for EnvReward {
    fn rewards(&mut self, batch: &TransitionBatch<'_>, out: &mut [f64]) {
        out.copy_from_slice(batch.env_rewards);
    }
}

/// The same reward at every step (the controls of fixed sign: +1 pays for surviving, −1 for
/// ending early); a terminated episode has no future.
pub struct ConstantReward(pub f64);

impl RewardSource for ConstantReward {
    fn rewards(&mut self, _batch: &TransitionBatch<'_>, out: &mut [f64]) {
        out.fill(self.0);
    }
}

impl<F: FnMut(&TransitionBatch<'_>, &mut [f64])> RewardSource for F {
    fn rewards(&mut self, batch: &TransitionBatch<'_>, out: &mut [f64]) {
        self(batch, out)
    }
}

/// One rollout of `n_steps × n_envs` transitions, ready for an update.
#[derive(Clone, Debug)]
pub struct RolloutBuffer {
    /// Steps per environment.
    pub n_steps: usize,
    /// Parallel environments (row `t·n_envs + i` is environment `i` at step `t`).
    pub n_envs: usize,
    /// Network inputs (normalised observations) `(n, obs_dim)`.
    pub x: Array2<f64>,
    /// Raw observations s_t `(n, obs_dim)`.
    pub raw_obs: Array2<f64>,
    /// Raw observations s_{t+1} reached `(n, obs_dim)` (the true final one at an episode's end).
    pub next_obs: Array2<f64>,
    /// Sampled actions `(n, act_dim)` (unclipped).
    pub acts: Array2<f64>,
    /// log π_old(a|s) at collection time.
    pub logp: Vec<f64>,
    /// V_old(s) at collection time.
    pub values: Vec<f64>,
    /// The simulator's rewards.
    pub env_rewards: Vec<f64>,
    /// The rewards learned from (source, scaled, bootstrapped).
    pub rewards: Vec<f64>,
    /// Whether the step ended its episode by termination.
    pub terminated: Vec<bool>,
    /// Whether the step ended its episode by truncation (the time limit).
    pub truncated: Vec<bool>,
    /// The episode's length where it ended in this step, else 0.
    pub episode_len: Vec<usize>,
    /// V(final obs) where the episode was truncated (not terminated), V(s_a) where it
    /// terminated into the reward source's absorbing state, else 0.
    pub bootstrap: Vec<f64>,
    /// V of the observations after the last step, per env.
    pub last_values: Vec<f64>,
    /// GAE(λ) advantages A_t.
    pub advantages: Vec<f64>,
    /// Value targets R_t = A_t + V(s_t).
    pub returns: Vec<f64>,
}

impl RolloutBuffer {
    /// A zeroed buffer for `n_steps` steps of `n_envs` environments, observations of width
    /// `obs_dim` and actions of width `act_dim`.
    pub fn new(n_steps: usize, n_envs: usize, obs_dim: usize, act_dim: usize) -> Self {
        let n = n_steps * n_envs;
        RolloutBuffer {
            n_steps,
            n_envs,
            x: Array2::zeros((n, obs_dim)),
            raw_obs: Array2::zeros((n, obs_dim)),
            next_obs: Array2::zeros((n, obs_dim)),
            acts: Array2::zeros((n, act_dim)),
            logp: vec![0.0; n],
            values: vec![0.0; n],
            env_rewards: vec![0.0; n],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            episode_len: vec![0; n],
            bootstrap: vec![0.0; n],
            last_values: vec![0.0; n_envs],
            advantages: vec![0.0; n],
            returns: vec![0.0; n],
        }
    }

    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.logp.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.logp.is_empty()
    }
}

/// The action space of the policy for a simulator's action space.
pub fn action_space_of(space: &Space) -> ActionSpace {
    match space {
        Space::Discrete { n } => ActionSpace::Discrete(*n),
        Space::Box { low, high } => ActionSpace::Continuous {
            low: low.clone(),
            high: high.clone(),
        },
    }
}

/// Drives a vector of environments with a policy, keeping the running statistics across
/// rollouts.
pub struct Collector {
    /// The environments.
    pub venv: Box<dyn VectorEnv>,
    step: VecStep,
    /// Running observation statistics (when normalising observations).
    pub obs_norm: Option<RunningObsNorm>,
    /// Scales rewards by the running std of the discounted return (when normalising rewards).
    pub reward_scaler: Option<RewardScaler>,
    /// Draws the actions (one stream, on the calling thread: thread-count independent).
    rng: ChaCha8Rng,
    /// Current network inputs `(n_envs, obs_dim)`.
    cur_x: Array2<f64>,
    env_acts_i: Vec<i64>,
    env_acts_f: Vec<f64>,
    vws: Workspace,
    /// Returns of the episodes finished so far (true simulator reward).
    pub episode_returns: Vec<f64>,
    /// Lengths of the episodes finished so far.
    pub episode_lengths: Vec<usize>,
    /// Environment steps taken (over all envs).
    pub steps: u64,
}

impl Collector {
    /// A collector over `n_envs` copies of `env_id`; env `i` resets from stream `i` of
    /// `seed`, actions from a stream of their own.
    pub fn new(
        env_id: &str,
        n_envs: usize,
        seed: u64,
        norm_obs: bool,
        norm_reward: Option<f64>,
    ) -> Result<Self, irl_gym::Error> {
        let venv = VecEnv::new(env_id, n_envs, seed)?;
        Collector::on(Box::new(venv), seed, norm_obs, norm_reward)
    }

    /// A collector over `venv` (reset here); actions from stream 2³² of `seed`.
    pub fn on(
        mut venv: Box<dyn VectorEnv>,
        seed: u64,
        norm_obs: bool,
        norm_reward: Option<f64>,
    ) -> Result<Self, irl_gym::Error> {
        let n_envs = venv.num_envs();
        let mut step = VecStep::new(n_envs, venv.obs_dim());
        venv.reset(&mut step)?;
        let d = venv.obs_dim();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // Streams 0..n_envs belong to the environments.
        rng.set_stream(1 << 32);
        let mut c = Collector {
            obs_norm: norm_obs.then(|| RunningObsNorm::new(d)),
            reward_scaler: norm_reward.map(|g| RewardScaler::new(n_envs, g)),
            rng,
            cur_x: Array2::zeros((n_envs, d)),
            env_acts_i: vec![0; n_envs],
            env_acts_f: vec![0.0; n_envs * venv.act_dim()],
            vws: Workspace::default(),
            episode_returns: Vec::new(),
            episode_lengths: Vec::new(),
            steps: 0,
            venv,
            step,
        };
        c.observe_new();
        Ok(c)
    }

    /// Fold the new observations into the statistics and make the network inputs.
    fn observe_new(&mut self) {
        if let Some(rms) = &mut self.obs_norm {
            let (n, d) = (self.venv.num_envs(), self.venv.obs_dim());
            rms.update(ArrayView2::from_shape((n, d), &self.step.obs).expect("obs buffer"));
        }
        self.make_inputs();
    }

    /// The network inputs of the current observations under the current statistics.
    fn make_inputs(&mut self) {
        let (n, d) = (self.venv.num_envs(), self.venv.obs_dim());
        let obs = ArrayView2::from_shape((n, d), &self.step.obs).expect("obs buffer");
        match &self.obs_norm {
            Some(rms) => rms.frozen().apply_into(obs, self.cur_x.view_mut()),
            None => self.cur_x.assign(&obs),
        }
    }

    /// Whether the environments can be saved in a checkpoint (the built-in ones can; a
    /// caller's may not).
    pub fn can_checkpoint(&self) -> bool {
        self.venv.snapshot().is_some()
    }

    /// Network inputs for raw observations with the current statistics.
    pub fn normalize(&self, obs: ArrayView2<'_, f64>) -> Array2<f64> {
        match &self.obs_norm {
            Some(rms) => rms.frozen().apply(obs),
            None => obs.to_owned(),
        }
    }

    /// Mean return of the last `k` finished episodes (None before the first).
    pub fn recent_mean_return(&self, k: usize) -> Option<f64> {
        let r = &self.episode_returns;
        if r.is_empty() {
            return None;
        }
        let tail = &r[r.len().saturating_sub(k)..];
        Some(tail.iter().sum::<f64>() / tail.len() as f64)
    }

    /// Fill `buf` with `buf.n_steps` vector steps of `policy`, rewards from `reward`, and
    /// GAE(`gamma`, `lambda`) advantages and returns under `value`.
    pub fn collect(
        &mut self,
        policy: &Policy,
        value: &ValueNet,
        reward: &mut dyn RewardSource,
        gamma: f64,
        lambda: f64,
        buf: &mut RolloutBuffer,
    ) -> Result<(), irl_gym::Error> {
        let n = self.venv.num_envs();
        let d = self.venv.obs_dim();
        let ad = self.venv.act_dim();
        assert_eq!(buf.n_envs, n, "RolloutBuffer: n_envs");
        let discrete = policy.space().is_discrete();
        let mut pws = policy.workspace();
        for t in 0..buf.n_steps {
            let rows = t * n..(t + 1) * n;
            let dist = policy.dist(self.cur_x.view(), &mut pws);
            let acts = dist.sample(&mut self.rng);
            let lp = dist.log_prob(acts.view());
            let v = value.forward(self.cur_x.view(), &mut self.vws);
            buf.values[rows.clone()].copy_from_slice(v.as_slice().expect("contiguous"));
            buf.logp[rows.clone()].copy_from_slice(lp.as_slice().expect("contiguous"));
            buf.x
                .slice_mut(ndarray::s![rows.clone(), ..])
                .assign(&self.cur_x);
            buf.raw_obs
                .slice_mut(ndarray::s![rows.clone(), ..])
                .assign(&ArrayView2::from_shape((n, d), &self.step.obs).expect("obs"));
            buf.acts
                .slice_mut(ndarray::s![rows.clone(), ..])
                .assign(&acts);
            let actions = if discrete {
                for (e, a) in self.env_acts_i.iter_mut().zip(acts.column(0)) {
                    *e = *a as i64;
                }
                Actions::Discrete(&self.env_acts_i)
            } else {
                let mut clipped = acts;
                policy.clip_actions(&mut clipped);
                self.env_acts_f
                    .copy_from_slice(clipped.as_slice().expect("contiguous actions"));
                Actions::Continuous(&self.env_acts_f)
            };
            self.venv.step(actions, &mut self.step)?;
            self.steps += n as u64;
            let s = &self.step;
            buf.env_rewards[rows.clone()].copy_from_slice(&s.rewards);
            buf.terminated[rows.clone()].copy_from_slice(&s.terminated);
            buf.truncated[rows.clone()].copy_from_slice(&s.truncated);
            buf.next_obs
                .slice_mut(ndarray::s![rows.clone(), ..])
                .assign(&ArrayView2::from_shape((n, d), &s.final_obs).expect("obs"));
            buf.bootstrap[rows.clone()].fill(0.0);
            let cut: Vec<usize> = (0..n)
                .filter(|&i| s.truncated[i] && !s.terminated[i])
                .collect();
            if !cut.is_empty() {
                let fin = ArrayView2::from_shape((n, d), &s.final_obs).expect("obs");
                let raw = fin.select(Axis(0), &cut);
                let xf = self.normalize(raw.view());
                let vb = value.forward(xf.view(), &mut self.vws);
                for (j, &i) in cut.iter().enumerate() {
                    buf.bootstrap[t * n + i] = vb[j];
                }
            }
            for i in 0..n {
                buf.episode_len[t * n + i] = 0;
                if s.done(i) {
                    buf.episode_len[t * n + i] = s.episode_len[i];
                    self.episode_returns.push(s.episode_return[i]);
                    self.episode_lengths.push(s.episode_len[i]);
                }
            }
            self.observe_new();
            let _ = ad;
        }
        let v = value.forward(self.cur_x.view(), &mut self.vws);
        buf.last_values
            .copy_from_slice(v.as_slice().expect("contiguous"));

        // Rewards: the source's, then scaled (in time order), then the truncation bootstrap.
        {
            let batch = TransitionBatch {
                obs: buf.raw_obs.view(),
                acts: buf.acts.view(),
                next_obs: buf.next_obs.view(),
                env_rewards: &buf.env_rewards,
                terminated: &buf.terminated,
                truncated: &buf.truncated,
                episode_len: &buf.episode_len,
            };
            reward.rewards(&batch, &mut buf.rewards);
        }
        let dones: Vec<bool> = buf
            .terminated
            .iter()
            .zip(&buf.truncated)
            .map(|(a, b)| *a || *b)
            .collect();
        // The absorbing state's reward takes the scaling of the step that enters it.
        let r_abs = reward.absorbing_reward();
        for t in 0..buf.n_steps {
            let rows = t * n..(t + 1) * n;
            let ra = match &mut self.reward_scaler {
                Some(sc) => {
                    sc.scale(&mut buf.rewards[rows.clone()], &dones[rows.clone()]);
                    r_abs.map(|r| sc.scale_one(r))
                }
                None => r_abs,
            };
            if let Some(ra) = ra {
                for k in rows.filter(|&k| buf.terminated[k]) {
                    buf.bootstrap[k] = absorbing_value(ra, gamma);
                }
            }
        }
        for (r, b) in buf.rewards.iter_mut().zip(&buf.bootstrap) {
            *r += gamma * b;
        }
        gae(
            &buf.rewards,
            &buf.values,
            &dones,
            &buf.last_values,
            gamma,
            lambda,
            &mut buf.advantages,
            &mut buf.returns,
        );
        Ok(())
    }
}

impl Stateful for Collector {
    /// The environments' snapshot (nothing for environments that cannot give one: a run
    /// checks [`Collector::can_checkpoint`] first), their current observations, the running
    /// statistics, the action stream and the episodes so far (the network inputs follow from
    /// the observations and statistics).
    fn save_state(&self, key: &str, s: &mut State) {
        if let Some(snap) = self.venv.snapshot() {
            s.put_words(&format!("{key}.envs.words"), &snap.words);
            s.put(&format!("{key}.envs.floats"), &snap.floats);
        }
        s.put(&format!("{key}.obs"), &self.step.obs);
        if let Some(r) = &self.obs_norm {
            r.save_state(&format!("{key}.obs_norm"), s);
        }
        if let Some(r) = &self.reward_scaler {
            r.save_state(&format!("{key}.reward_scaler"), s);
        }
        s.put_rng(&format!("{key}.rng"), &self.rng);
        s.put(&format!("{key}.episode_returns"), &self.episode_returns);
        let lens: Vec<u64> = self.episode_lengths.iter().map(|&l| l as u64).collect();
        s.put_words(&format!("{key}.episode_lengths"), &lens);
        s.put_count(&format!("{key}.steps"), self.steps);
    }

    fn load_state(&mut self, key: &str, s: &State) -> irl::Result<()> {
        let snap = irl_gym::VecSnapshot {
            words: s.words_any(&format!("{key}.envs.words"))?,
            floats: s.floats_any(&format!("{key}.envs.floats"))?.to_vec(),
        };
        self.venv
            .restore(&snap)
            .map_err(|e| irl::Error::invalid(format!("checkpoint's environments: {e}")))?;
        let n = self.step.obs.len();
        self.step.obs = s.finite(&format!("{key}.obs"), n)?.to_vec();
        if let Some(r) = &mut self.obs_norm {
            r.load_state(&format!("{key}.obs_norm"), s)?;
        }
        self.make_inputs();
        if let Some(r) = &mut self.reward_scaler {
            r.load_state(&format!("{key}.reward_scaler"), s)?;
        }
        self.rng = s.rng(&format!("{key}.rng"))?;
        let rets = s.floats_any(&format!("{key}.episode_returns"))?;
        let lens = s.words_any(&format!("{key}.episode_lengths"))?;
        if lens.len() != rets.len() {
            return Err(irl::Error::invalid(format!(
                "checkpoint: {} episode returns but {} lengths",
                rets.len(),
                lens.len()
            )));
        }
        self.episode_returns = rets.to_vec();
        self.episode_lengths = lens.iter().map(|&l| l as usize).collect();
        self.steps = s.count(&format!("{key}.steps"), u64::MAX >> 1)?;
        Ok(())
    }
}
