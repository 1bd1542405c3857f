//! The one off-policy loop: SAC and DQN / soft Q-learning all run
//!
//! ```text
//! every step of every environment:
//!   act (uniformly at random for the first `learning_starts` steps, then the learner's
//!   exploring action), store (s, a, r, s′, terminated, truncated) in the environment's lane
//!   after more than `learning_starts` steps, every `train_freq` steps of every environment:
//!     `gradient_steps` of the learner on uniform minibatches of the buffer
//!   every 1000 steps (and at each evaluation, and at the end): a row of the learning curve
//! ```
//!
//! What differs between learners is behind [`OffPolicyLearner`]: how it acts, its gradient
//! step, the policy it writes, its state. Actions are stored as the learner gives them — for
//! a box, in the squashed (−1, 1)ᵈ, mapped to the environment's bounds here; for discrete
//! actions, the index.
//!
//! Checkpoints: every `every` × [`LOG_EVERY`] environment steps the run writes its replay
//! buffer to `DIR/replay.STEPS.npz` straight from the buffer's arrays, then
//! `DIR/checkpoint.npz` naming it, then removes the older buffers, so that a kill at any
//! moment leaves a whole pair; a resumed run ends with the bytes of a run never stopped.
//!
//! Seeds: the environments' resets from streams 0…n−1 of the seed, the acting draws from
//! 2³²; the learner keeps its own streams.

// The loop over environments indexes several of the step's arrays at once.
#![allow(clippy::needless_range_loop)]

use ndarray::{Array2, ArrayView2};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use irl::{Error, Progress, Result};
use irl_gym::{Actions, VecStep, VectorEnv};

use crate::checkpoint::{Checkpoint, State, Stateful};
use crate::policy::{ActionSpace, Policy};
use crate::rl::evaluation::{evaluate, is_due};
use crate::rl::gym_err;
use crate::rl::replay::{ActionRef, ReplayBuffer, Transition};
use crate::rl::rollout::{RewardSource, TransitionBatch};
use crate::rl::soft::Bounds;

/// Environment steps between rows of the learning curve.
pub const LOG_EVERY: u64 = 1000;

/// The statistics a learner reports per gradient step (means over the steps since the
/// previous row go to the log; the first two must be finite or the run stops).
pub type Stats = [f64; 4];

/// What the loop asks of an off-policy learner.
pub trait OffPolicyLearner {
    /// Buffer actions for network inputs `x` `(n, obs_dim)` while exploring, `(n, act_dim)`:
    /// squashed actions in (−1, 1) for a box, indices for discrete actions. `progress` is the
    /// fraction of the run's steps done (DQN's ε schedule).
    fn act(&mut self, x: ArrayView2<'_, f64>, progress: f64, rng: &mut ChaCha8Rng) -> Array2<f64>;
    /// One gradient step on a minibatch of `buffer`.
    fn gradient_step(&mut self, buffer: &ReplayBuffer) -> Result<Stats>;
    /// After each step of every environment, with the environment steps so far (DQN's
    /// target network follows environment steps, as SB3's).
    fn after_env_step(&mut self, _env_steps: u64) {}
    /// The policy as its file would act (evaluations, the result).
    fn policy(&self) -> Policy;
    /// Gradient steps taken.
    fn gradient_steps(&self) -> u64;
    /// A status for the progress bar.
    fn status(&self) -> String {
        String::new()
    }
    /// Everything the rest of the run depends on, into `st`.
    fn save_state(&self, st: &mut State);
    /// [`OffPolicyLearner::save_state`]'s keys back.
    fn load_state(&mut self, st: &State) -> Result<()>;
}

/// The loop's own settings (each learner's config has them).
#[derive(Clone, Debug, PartialEq)]
pub struct LoopSettings {
    /// Transitions the buffer holds.
    pub buffer_size: usize,
    /// Uniformly random steps before the first update.
    pub learning_starts: u64,
    /// Steps of every environment between updates.
    pub train_freq: usize,
    /// Gradient steps per update.
    pub gradient_steps: usize,
    /// Evaluations over the run (built-in simulators only).
    pub evaluations: usize,
    /// Episodes per evaluation.
    pub eval_episodes: usize,
    /// Return the best-evaluated policy.
    pub keep_best: bool,
}

impl LoopSettings {
    /// The checks every off-policy learner's settings share, with the learner's own: batch
    /// size, environments, τ, γ, learning rate and Adam's ε, hidden widths, evaluations.
    /// The message names the first bad field and what it must be.
    #[allow(clippy::too_many_arguments)]
    pub fn check(
        &self,
        n_envs: usize,
        batch_size: usize,
        tau: f64,
        gamma: f64,
        learning_rate: f64,
        adam_eps: f64,
        hidden: &[usize],
    ) -> std::result::Result<(), String> {
        for (name, v) in [
            ("n_envs", n_envs),
            ("buffer_size", self.buffer_size),
            ("batch_size", batch_size),
            ("train_freq", self.train_freq),
            ("gradient_steps", self.gradient_steps),
        ] {
            if v == 0 {
                return Err(format!("`{name}` must be at least 1"));
            }
        }
        if batch_size > self.buffer_size {
            return Err(format!(
                "`batch_size` {batch_size} exceeds `buffer_size` {}",
                self.buffer_size
            ));
        }
        if self.buffer_size < n_envs {
            return Err(format!(
                "`buffer_size` {} cannot hold one transition per environment of {n_envs}",
                self.buffer_size
            ));
        }
        if !(tau > 0.0 && tau <= 1.0) {
            return Err(format!("`tau` is {tau}; it must be in (0, 1]"));
        }
        if !(0.0..1.0).contains(&gamma) {
            return Err(format!("`gamma` is {gamma}; it must be in [0, 1)"));
        }
        for (name, v) in [("learning_rate", learning_rate), ("adam_eps", adam_eps)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("`{name}` is {v}; it must be a finite number > 0"));
            }
        }
        if hidden.is_empty() || hidden.contains(&0) {
            return Err("`hidden` must list at least one width, each at least 1".into());
        }
        if self.evaluations > 0 && self.eval_episodes == 0 {
            return Err("`eval_episodes` must be at least 1 when `evaluations` is".into());
        }
        if self.keep_best && self.evaluations == 0 {
            return Err("`keep_best` needs `evaluations` of at least 1".into());
        }
        Ok(())
    }
}

/// One row of the learning curve (`--log`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LogRow {
    /// Environment steps so far.
    pub steps: u64,
    /// Episodes finished so far.
    pub episodes: usize,
    /// Mean (simulator) return of the episodes finished since the previous row (NaN: none).
    pub mean_return: f64,
    /// The learner's [`Stats`], means over the gradient steps since the previous row (NaN:
    /// none yet).
    pub stats: Stats,
    /// The evaluation due at this row, if one was: mean and standard deviation of the
    /// deterministic episodes' returns.
    pub eval: Option<(f64, f64)>,
}

impl LogRow {
    /// The row as CSV, in the order steps, episodes, mean_return, the four stats, the
    /// evaluation's mean and std (empty fields for what is not a number).
    pub fn csv(&self) -> String {
        let f = crate::rl::csv_number;
        let (em, es) = self
            .eval
            .map_or((String::new(), String::new()), |(m, s)| (f(m), f(s)));
        let [a, b, c, d] = self.stats.map(f);
        format!(
            "{},{},{},{a},{b},{c},{d},{em},{es}",
            self.steps,
            self.episodes,
            f(self.mean_return),
        )
    }
}

/// What a run produced (the learner itself stays with the caller): what `train_td3` and
/// `train_dqn` return.
#[derive(Clone, Debug)]
pub struct Run {
    /// The policy (the best-evaluated one with `keep_best`).
    pub policy: Policy,
    /// Return of every finished training episode (simulator reward), in order.
    pub episode_returns: Vec<f64>,
    /// Environment steps taken.
    pub steps: u64,
    /// Gradient steps taken.
    pub gradient_steps: u64,
    /// The learning curve.
    pub log: Vec<LogRow>,
    /// With `keep_best`: the steps at which the returned policy was evaluated best, and the
    /// evaluation's mean return.
    pub best: Option<(u64, f64)>,
}

/// The columns of a [`LogRow`] in a checkpoint (the evaluation's NaN when there was none).
const LOG_COLUMNS: usize = 10;

/// Train a learner that `make` builds for the simulator's observation width and action
/// space, on `sim` (`n_envs` copies of a built-in one, env `i` resetting from stream `i` of
/// `seed`), for `steps` environment steps with the rewards of `reward`. `what` names the
/// learner and `settings_text` its settings in messages and in what a checkpoint was made by
/// (with `checkpoint.1`: the reward's settings). Returns the learner with the run.
#[allow(clippy::too_many_arguments)]
pub fn train<L: OffPolicyLearner>(
    sim: crate::rl::Simulator<'_>,
    n_envs: usize,
    what: &str,
    settings_text: &str,
    settings: &LoopSettings,
    steps: u64,
    seed: u64,
    reward: &mut dyn RewardSource,
    checkpoint: Option<(&Checkpoint, &str)>,
    progress: &dyn Progress,
    make: impl FnOnce(usize, &ActionSpace) -> Result<L>,
) -> Result<(L, Run)> {
    use crate::rl::Simulator;
    let env_id = match &sim {
        Simulator::Id(id) => Some(id.to_string()),
        Simulator::Custom(_) => None,
    };
    let mut venv: Box<dyn VectorEnv> = match sim {
        Simulator::Id(id) => Box::new(irl_gym::VecEnv::new(id, n_envs, seed).map_err(gym_err)?),
        Simulator::Custom(v) => v,
    };
    let space = crate::rl::rollout::action_space_of(&venv.action_space());
    let mut learner = make(venv.obs_dim(), &space)?;
    let name = env_id.as_deref().unwrap_or("custom");
    let checkpoint = checkpoint.map(|(ck, other)| {
        let made_by =
            format!("{what} run on {name}\nsteps {steps}\nseed {seed}\n{settings_text}\n{other}");
        (ck, made_by)
    });
    let run = run(
        &mut learner,
        venv.as_mut(),
        env_id.as_deref(),
        settings,
        steps,
        seed,
        reward,
        checkpoint,
        progress,
    )?;
    Ok((learner, run))
}

/// Run `learner` on `venv` for `steps` environment steps (rounded up to a step of every
/// environment) with the rewards of `reward`. `env_id`: the built-in simulator's id, for
/// evaluations (None: a user's environments, not evaluated). `checkpoint`: where to save,
/// with the text of what made the run.
#[allow(clippy::too_many_arguments)]
pub fn run<L: OffPolicyLearner>(
    learner: &mut L,
    venv: &mut dyn VectorEnv,
    env_id: Option<&str>,
    s: &LoopSettings,
    steps: u64,
    seed: u64,
    reward: &mut dyn RewardSource,
    checkpoint: Option<(&Checkpoint, String)>,
    progress: &dyn Progress,
) -> Result<Run> {
    let n = venv.num_envs();
    let d = venv.obs_dim();
    let space = crate::rl::rollout::action_space_of(&venv.action_space());
    let bounds = match &space {
        ActionSpace::Continuous { .. } => Some(Bounds::from_space(&space)?),
        ActionSpace::Discrete(_) => None,
    };
    let n_actions = space.n();
    let mut buffer = ReplayBuffer::new(s.buffer_size, n, d, &space)?;
    let m = space.act_dim();
    let mut step = VecStep::new(n, d);
    venv.reset(&mut step).map_err(gym_err)?;
    let mut act_rng = ChaCha8Rng::seed_from_u64(seed);
    act_rng.set_stream(1 << 32);

    let rounds = steps.div_ceil(n as u64);
    let mut obs = Array2::from_shape_vec((n, d), step.obs.clone()).expect("shape");
    let mut acts = Array2::<f64>::zeros((n, m));
    let mut env_f = vec![0.0; n * m];
    let mut env_i = vec![0i64; n];
    let mut rewards = vec![0.0; n];
    let mut episode_returns = Vec::new();
    let mut log: Vec<LogRow> = Vec::new();
    let mut since = ([0.0; 4], 0usize);
    let mut best: Option<(u64, f64, Policy)> = None;
    let mut next_log = LOG_EVERY;
    let mut total = 0u64;
    let checkpoint = checkpoint.map(|(ck, made_by)| {
        let every = ck.every.saturating_mul(LOG_EVERY);
        (ck, made_by, every)
    });
    let mut next_ck = checkpoint.as_ref().map_or(u64::MAX, |c| c.2);
    let mut start = 0;
    if let Some((ck, made_by, _)) = &checkpoint {
        if venv.snapshot().is_none() {
            return Err(Error::invalid(
                "these environments cannot be checkpointed (only the built-in simulators can)",
            ));
        }
        if let Some(st) = ck.load(made_by)? {
            start = st.count("loop.round", rounds)?;
            total = st.count("loop.total", u64::MAX >> 1)?;
            next_log = st.count("loop.next_log", u64::MAX >> 1)?;
            next_ck = st.count("loop.next_ck", u64::MAX >> 1)?;
            learner.load_state(&st)?;
            act_rng = st.rng("loop.act_rng")?;
            let snap = irl_gym::VecSnapshot {
                words: st.words_any("loop.envs.words")?,
                floats: st.floats_any("loop.envs.floats")?.to_vec(),
            };
            venv.restore(&snap)
                .map_err(|e| Error::invalid(format!("checkpoint's environments: {e}")))?;
            obs.as_slice_mut()
                .expect("contiguous")
                .copy_from_slice(st.finite("loop.obs", n * d)?);
            let k = st.floats_any("loop.episode_returns")?.len();
            episode_returns = st.finite("loop.episode_returns", k)?.to_vec();
            let acc = st.floats("loop.since", 5)?;
            since = ([acc[0], acc[1], acc[2], acc[3]], acc[4] as usize);
            let rows = st.floats_any("loop.log")?;
            if rows.len() % LOG_COLUMNS != 0 {
                return Err(Error::invalid(format!(
                    "{}: key `loop.log` has {} values, not rows of {LOG_COLUMNS}",
                    ck.path().display(),
                    rows.len()
                )));
            }
            log = rows
                .chunks(LOG_COLUMNS)
                .map(|r| LogRow {
                    steps: r[0] as u64,
                    episodes: r[1] as usize,
                    mean_return: r[2],
                    stats: [r[3], r[4], r[5], r[6]],
                    eval: (r[9] != 0.0).then_some((r[7], r[8])),
                })
                .collect();
            if st.has("loop.best.policy") {
                let b = st.floats("loop.best.at", 2)?;
                let mut p = learner.policy();
                p.load_state("loop.best.policy", &st)?;
                best = Some((b[0] as u64, b[1], p));
            }
            reward.load_state("reward", &st)?;
            buffer.load_npz(&ck.dir.join(st.text("loop.replay")?))?;
            progress.inc(total);
        }
    }
    for round in start..rounds {
        // 1. Act: uniformly at random at first (SB3's `learning_starts`), then the learner.
        if total < s.learning_starts {
            match n_actions {
                Some(k) => acts.mapv_inplace(|_| act_rng.random_range(0..k) as f64),
                None => acts.mapv_inplace(|_| act_rng.random::<f64>() * 2.0 - 1.0),
            }
        } else {
            acts = learner.act(obs.view(), total as f64 / steps as f64, &mut act_rng);
        }
        let prev = obs.clone();
        match &bounds {
            Some(b) => {
                for (i, row) in acts.rows().into_iter().enumerate() {
                    b.to_env(
                        row.as_slice().expect("contiguous"),
                        &mut env_f[i * m..(i + 1) * m],
                    );
                }
                venv.step(Actions::Continuous(&env_f), &mut step)
            }
            None => {
                for (e, a) in env_i.iter_mut().zip(acts.column(0)) {
                    *e = *a as i64;
                }
                venv.step(Actions::Discrete(&env_i), &mut step)
            }
        }
        .map_err(gym_err)?;

        // 2. Reward and store the transitions, one lane per environment.
        let next = ArrayView2::from_shape((n, d), &step.final_obs).expect("shape");
        let env_acts = match &bounds {
            Some(_) => ArrayView2::from_shape((n, m), &env_f).expect("shape"),
            None => acts.view(),
        };
        reward.rewards(
            &TransitionBatch {
                obs: prev.view(),
                acts: env_acts,
                next_obs: next,
                env_rewards: &step.rewards,
                terminated: &step.terminated,
                truncated: &step.truncated,
                episode_len: &step.episode_len,
            },
            &mut rewards,
        );
        for i in 0..n {
            let a = acts.row(i);
            let action = match n_actions {
                Some(_) => ActionRef::Discrete(a[0] as usize),
                None => ActionRef::Continuous(a.to_slice().expect("contiguous")),
            };
            buffer.push(
                i,
                &Transition {
                    obs: prev.row(i).to_slice().expect("contiguous"),
                    action,
                    reward: rewards[i],
                    next_obs: &step.final_obs[i * d..(i + 1) * d],
                    terminated: step.terminated[i],
                    truncated: step.truncated[i],
                    absorbing: false,
                },
            )?;
            if step.terminated[i] || step.truncated[i] {
                episode_returns.push(step.episode_return[i]);
            }
        }
        obs.as_slice_mut()
            .expect("contiguous")
            .copy_from_slice(&step.obs);
        total += n as u64;
        progress.inc(n as u64);
        learner.after_env_step(total);

        // 3. Train: SB3 trains once more than `learning_starts` steps were taken.
        if total > s.learning_starts && (round + 1) % s.train_freq as u64 == 0 {
            for _ in 0..s.gradient_steps {
                let st = learner.gradient_step(&buffer)?;
                if !(st[0].is_finite() && st[1].is_finite()) {
                    return Err(Error::Numeric(format!(
                        "the learner diverged after {total} steps (losses {} and {}); try a \
                         smaller learning_rate",
                        st[0], st[1]
                    )));
                }
                for (a, x) in since.0.iter_mut().zip(st) {
                    *a += x;
                }
                since.1 += 1;
            }
        }

        // 4. Evaluate when due, and log.
        let eval = match env_id {
            Some(id) if is_due(round, rounds, s.evaluations) => {
                let p = learner.policy();
                let e = evaluate(&p, id, s.eval_episodes, seed)?;
                if s.keep_best && best.as_ref().is_none_or(|(_, b, _)| e.0 > *b) {
                    best = Some((total, e.0, p));
                }
                Some(e)
            }
            _ => None,
        };
        if total >= next_log || round + 1 == rounds || eval.is_some() {
            let before = log.last().map_or(0, |r| r.episodes);
            let fresh = &episode_returns[before..];
            let k = since.1 as f64;
            log.push(LogRow {
                steps: total,
                episodes: episode_returns.len(),
                mean_return: if fresh.is_empty() {
                    f64::NAN
                } else {
                    fresh.iter().sum::<f64>() / fresh.len() as f64
                },
                stats: since.0.map(|x| if since.1 == 0 { f64::NAN } else { x / k }),
                eval,
            });
            since = ([0.0; 4], 0);
            while next_log <= total {
                next_log += LOG_EVERY;
            }
            let recent = &episode_returns[episode_returns.len().saturating_sub(100)..];
            if !recent.is_empty() {
                let r = recent.iter().sum::<f64>() / recent.len() as f64;
                let e = log
                    .iter()
                    .rev()
                    .find_map(|r| r.eval)
                    .map_or(String::new(), |(e, _)| format!(" eval {e:.1}"));
                progress.message(&format!("mean return {r:.1}{e} {}", learner.status()));
            }
        }

        // 5. Checkpoint when due: the buffer first, then the state that names it.
        if let Some((ck, made_by, every)) = &checkpoint
            && total >= next_ck
            && round + 1 < rounds
        {
            while next_ck <= total {
                next_ck = next_ck.saturating_add(*every);
            }
            let replay = format!("replay.{total}.npz");
            std::fs::create_dir_all(&ck.dir).map_err(|e| Error::io(&ck.dir, e))?;
            buffer.save_npz(&ck.dir.join(&replay))?;
            let mut st = State::new();
            st.put_count("loop.round", round + 1);
            st.put_count("loop.rows", log.len() as u64);
            st.put_count("loop.total", total);
            st.put_count("loop.next_log", next_log);
            st.put_count("loop.next_ck", next_ck);
            learner.save_state(&mut st);
            st.put_rng("loop.act_rng", &act_rng);
            let snap = venv.snapshot().expect("checked at the start");
            st.put_words("loop.envs.words", &snap.words);
            st.put("loop.envs.floats", &snap.floats);
            st.put("loop.obs", obs.as_slice().expect("contiguous"));
            st.put("loop.episode_returns", &episode_returns);
            let [a, b, c, dd] = since.0;
            st.put("loop.since", &[a, b, c, dd, since.1 as f64]);
            let rows: Vec<f64> = log
                .iter()
                .flat_map(|r| {
                    let (em, es) = r.eval.unwrap_or((f64::NAN, f64::NAN));
                    let [a, b, c, dd] = r.stats;
                    [
                        r.steps as f64,
                        r.episodes as f64,
                        r.mean_return,
                        a,
                        b,
                        c,
                        dd,
                        em,
                        es,
                        f64::from(u8::from(r.eval.is_some())),
                    ]
                })
                .collect();
            st.put("loop.log", &rows);
            if let Some((at, r, p)) = &best {
                st.put("loop.best.at", &[*at as f64, *r]);
                p.save_state("loop.best.policy", &mut st);
            }
            reward.save_state("reward", &mut st);
            st.put_text("loop.replay", &replay);
            ck.save(st, made_by)?;
            // The older buffers: the checkpoint just written no longer names them.
            if let Ok(dir) = std::fs::read_dir(&ck.dir) {
                for e in dir.flatten() {
                    let f = e.file_name();
                    let f = f.to_string_lossy();
                    if f.starts_with("replay.") && f.ends_with(".npz") && f != replay.as_str() {
                        let _ = std::fs::remove_file(e.path());
                    }
                }
            }
        }
        progress.check()?;
    }
    let (policy, best) = match best {
        Some((at, r, p)) => (p, Some((at, r))),
        None => (learner.policy(), None),
    };
    Ok(Run {
        policy,
        episode_returns,
        steps: total,
        gradient_steps: learner.gradient_steps(),
        log,
        best,
    })
}
