//! The one on-policy loop: PPO, TRPO and the adversarial generators (GAIL's, AIRL's) all run
//!
//! ```text
//! repeat
//!   the reward source sees the acting policy             (AIRL needs log π(a|s))
//!   collect n_envs × n_steps transitions; the source rewards the whole batch
//!       (a discriminator first learns from it), scaled, bootstrapped, GAE(λ) advantages
//!   one policy update: TRPO's natural-gradient step or PPO's clipped epochs
//! ```
//!
//! Seeds: the networks are drawn from stream 2³² + 1 of the seed, resets and actions from the
//! collector's streams, minibatches from the optimiser's; a discriminator keeps its own, so a
//! run is repeatable bit for bit whatever the reward.
//!
//! Checkpoints ([`train_with`]): after every few updates the loop saves the optimiser, the
//! collector (environments included), the reward source and its own log; a resumed run
//! builds itself as a fresh one would, loads them all and goes on at the next update, so its
//! bytes are those of a run never stopped.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use irl::{Error, Progress, Result};

use crate::checkpoint::{Checkpoint, State, Stateful};
use crate::policy::{Policy, ValueNet};
use crate::rl::rollout::{Collector, RewardSource, RolloutBuffer, action_space_of};
use crate::rl::{
    LogRow, Ppo, PpoConfig, Simulator, Trained, Trpo, TrpoConfig, UpdateStats, gym_err, report,
};

/// Which on-policy optimiser, with its settings.
#[derive(Clone, Debug, PartialEq)]
pub enum OnPolicy {
    /// TRPO (Schulman et al. 2015), Ho & Ermon's generator.
    Trpo(TrpoConfig),
    /// PPO (Schulman et al. 2017), imitation's default generator.
    Ppo(PpoConfig),
}

impl Default for OnPolicy {
    /// TRPO, as in Ho & Ermon, with sb3-contrib's defaults.
    fn default() -> Self {
        OnPolicy::Trpo(TrpoConfig::default())
    }
}

/// The settings the loop itself reads (both optimisers have them).
struct LoopSettings {
    n_envs: usize,
    n_steps: usize,
    norm_obs: bool,
    norm_reward: bool,
    gamma: f64,
    lambda: f64,
    hidden: Vec<usize>,
    log_std_init: f64,
    evaluations: usize,
    eval_episodes: usize,
    keep_best: bool,
}

impl OnPolicy {
    /// Environment steps per update (one rollout).
    pub fn steps_per_round(&self) -> usize {
        let s = self.settings();
        s.n_envs * s.n_steps
    }

    /// Discount γ.
    pub fn gamma(&self) -> f64 {
        self.settings().gamma
    }

    /// Episodes per evaluation when the run evaluates its policy (`evaluations` > 0).
    pub fn eval_episodes(&self) -> Option<usize> {
        let s = self.settings();
        (s.evaluations > 0).then_some(s.eval_episodes)
    }

    /// The optimiser's name, as in messages.
    pub fn name(&self) -> &'static str {
        match self {
            OnPolicy::Trpo(_) => "TRPO",
            OnPolicy::Ppo(_) => "PPO",
        }
    }

    /// Check the settings; the error names the optimiser and the first bad field.
    pub fn validate(&self) -> Result<()> {
        match self {
            OnPolicy::Trpo(c) => c.validate(),
            OnPolicy::Ppo(c) => c.validate(),
        }
        .map_err(|m| Error::invalid(format!("{} settings: {m}", self.name())))
    }

    /// The same settings with `n` environments.
    pub fn with_n_envs(&self, n: usize) -> OnPolicy {
        let mut o = self.clone();
        match &mut o {
            OnPolicy::Trpo(c) => c.n_envs = n,
            OnPolicy::Ppo(c) => c.n_envs = n,
        }
        o
    }

    fn settings(&self) -> LoopSettings {
        macro_rules! of {
            ($c:expr) => {
                LoopSettings {
                    n_envs: $c.n_envs,
                    n_steps: $c.n_steps,
                    norm_obs: $c.norm_obs,
                    norm_reward: $c.norm_reward,
                    gamma: $c.gamma,
                    lambda: $c.gae_lambda,
                    hidden: $c.hidden.clone(),
                    log_std_init: $c.log_std_init,
                    evaluations: $c.evaluations,
                    eval_episodes: $c.eval_episodes,
                    keep_best: $c.keep_best,
                }
            };
        }
        match self {
            OnPolicy::Trpo(c) => of!(c),
            OnPolicy::Ppo(c) => of!(c),
        }
    }
}

enum Learner {
    Trpo(Box<Trpo>),
    Ppo(Box<Ppo>),
}

impl Learner {
    fn policy(&self) -> &Policy {
        match self {
            Learner::Trpo(t) => &t.policy,
            Learner::Ppo(p) => &p.policy,
        }
    }
    fn value(&self) -> &ValueNet {
        match self {
            Learner::Trpo(t) => &t.value,
            Learner::Ppo(p) => &p.value,
        }
    }
    fn save_state(&self, s: &mut State) {
        match self {
            Learner::Trpo(t) => t.save_state("trpo", s),
            Learner::Ppo(p) => p.save_state("ppo", s),
        }
    }
    fn load_state(&mut self, s: &State) -> Result<()> {
        match self {
            Learner::Trpo(t) => t.load_state("trpo", s),
            Learner::Ppo(p) => p.load_state("ppo", s),
        }
    }
}

/// Train `algo` on `sim` (a simulator id, or the caller's environments) for (at least)
/// `total_steps` environment steps with the rewards of `reward`. The returned policy carries
/// the frozen observation normaliser.
pub fn train<'a>(
    sim: impl Into<Simulator<'a>>,
    algo: &OnPolicy,
    total_steps: u64,
    seed: u64,
    reward: &mut dyn RewardSource,
    progress: &dyn Progress,
) -> Result<Trained> {
    train_with(sim, algo, total_steps, seed, reward, None, progress)
}

/// [`train`], saving itself to `checkpoint` every few updates (or going on from its last
/// save). `checkpoint.1` names what else made the run (the reward source's settings and
/// data); a resumed run must have been made by the same.
pub fn train_with<'a>(
    sim: impl Into<Simulator<'a>>,
    algo: &OnPolicy,
    total_steps: u64,
    seed: u64,
    reward: &mut dyn RewardSource,
    checkpoint: Option<(&Checkpoint, &str)>,
    progress: &dyn Progress,
) -> Result<Trained> {
    let sim = sim.into();
    let custom;
    let algo = match &sim {
        Simulator::Custom(v) => {
            custom = algo.with_n_envs(v.num_envs());
            &custom
        }
        Simulator::Id(_) => algo,
    };
    algo.validate()?;
    let s = algo.settings();
    // Each environment's state, then the rollout's rows (observations, actions and a dozen
    // scalars per step, at least).
    irl::mem::ensure_fits(
        s.n_envs as u128 * 4096 + irl::mem::f64_bytes(s.n_envs as u128 * s.n_steps as u128 * 16),
        &format!(
            "a rollout of {} steps in {} environments",
            s.n_steps, s.n_envs
        ),
    )?;
    let sim_name = sim.name().to_string();
    // Evaluations need a simulator to make afresh: the built-in ones.
    let eval_env = match &sim {
        Simulator::Id(id) if s.evaluations > 0 => Some(id.to_string()),
        _ => None,
    };
    let mut collector = match sim {
        Simulator::Id(env_id) => Collector::new(
            env_id,
            s.n_envs,
            seed,
            s.norm_obs,
            s.norm_reward.then_some(s.gamma),
        ),
        Simulator::Custom(venv) => {
            Collector::on(venv, seed, s.norm_obs, s.norm_reward.then_some(s.gamma))
        }
    }
    .map_err(gym_err)?;
    let obs_dim = collector.venv.obs_dim();
    let space = action_space_of(&collector.venv.action_space());
    let mut init = ChaCha8Rng::seed_from_u64(seed);
    init.set_stream((1 << 32) + 1);
    crate::nn::ensure_fits(obs_dim, &s.hidden, space.n_outputs())?;
    let policy = Policy::new(obs_dim, space, &s.hidden, s.log_std_init, &mut init);
    let value = ValueNet::new(obs_dim, &s.hidden, &mut init);
    let mut learner = match algo {
        OnPolicy::Trpo(c) => Learner::Trpo(Box::new(Trpo::new(c.clone(), policy, value, seed))),
        OnPolicy::Ppo(c) => Learner::Ppo(Box::new(Ppo::new(c.clone(), policy, value, seed))),
    };
    let act_dim = learner.policy().act_dim();
    let mut buf = RolloutBuffer::new(s.n_steps, s.n_envs, obs_dim, act_dim);
    let per = (s.n_steps * s.n_envs) as u64;
    let n_updates = total_steps.div_ceil(per).max(1);
    progress.set_len(n_updates * per);
    // (capacity capped: a huge step count is a long run, not a huge allocation)
    let cap = n_updates.min(1 << 16) as usize;
    let mut curve = Vec::with_capacity(cap);
    let mut log = Vec::with_capacity(cap);
    let mut last = UpdateStats::default();
    // With `keep_best`: the best-evaluated policy (its normaliser set), its steps and mean.
    let mut best: Option<(Policy, u64, f64)> = None;
    // The checkpoint with the whole of what makes this run.
    let checkpoint = checkpoint.map(|(ck, other)| {
        let made_by = format!(
            "on-policy run on {sim_name}\nsteps {total_steps}\nseed {seed}\n{algo:?}\n{other}"
        );
        (ck, made_by)
    });
    let mut start = 0;
    if let Some((ck, made_by)) = &checkpoint {
        if !collector.can_checkpoint() {
            return Err(Error::invalid(
                "these environments cannot be checkpointed (only the built-in simulators can)",
            ));
        }
        if let Some(st) = ck.load(made_by)? {
            start = st.count("loop.updates", n_updates)?;
            learner.load_state(&st)?;
            collector.load_state("collector", &st)?;
            reward.load_state("reward", &st)?;
            log = load_log(&st)?;
            curve = load_curve(&st)?;
            check_log(&log, &curve, start, collector.episode_returns.len())?;
            last = log.last().map_or(UpdateStats::default(), |r| r.update);
            if s.keep_best {
                best = load_best(&st, learner.policy())?;
            }
            progress.inc(start * per);
        }
    }
    for k in start..n_updates {
        // 1. Roll out π_θ; the reward source (a discriminator learns first) rewards the batch.
        let inputs = collector.obs_norm.as_ref().map(|r| r.frozen());
        reward.set_policy(learner.policy(), inputs.as_ref());
        collector
            .collect(
                learner.policy(),
                learner.value(),
                reward,
                s.gamma,
                s.lambda,
                &mut buf,
            )
            .map_err(gym_err)?;
        // 2. The policy update on those rewards.
        last = match &mut learner {
            Learner::Trpo(t) => t.update(&buf),
            Learner::Ppo(p) => p.update(&buf, k as f64 / n_updates as f64),
        };
        if !last.is_finite() {
            return Err(Error::Numeric(format!(
                "{} diverged at update {k} (non-finite loss); try a smaller learning rate or step size",
                algo.name()
            )));
        }
        // 3. The evaluation, when one is due: the policy as a save now would write it.
        let eval = match &eval_env {
            Some(id) if crate::rl::evaluation::is_due(k, n_updates, s.evaluations) => {
                let mut p = learner.policy().clone();
                p.set_normalizer(collector.obs_norm.as_ref().map(|r| r.frozen()));
                let e = crate::rl::evaluation::evaluate(&p, id, s.eval_episodes, seed)?;
                if s.keep_best && best.as_ref().is_none_or(|b| e.0 > b.2) {
                    best = Some((p, collector.steps, e.0));
                }
                Some(e)
            }
            _ => None,
        };
        let row = (last, reward.disc_stats(), eval);
        report(
            &collector,
            &mut curve,
            &mut log,
            row,
            &reward.status(),
            progress,
            per,
        );
        if let Some((ck, made_by)) = &checkpoint
            && ck.due(k + 1, n_updates)
        {
            let mut st = State::new();
            st.put_count("loop.updates", k + 1);
            learner.save_state(&mut st);
            collector.save_state("collector", &mut st);
            reward.save_state("reward", &mut st);
            save_log(&log, &curve, &mut st);
            if let Some(b) = &best {
                save_best(b, &mut st);
            }
            ck.save(st, made_by)?;
        }
        progress.check()?;
    }
    let (mut policy, value) = match learner {
        Learner::Trpo(t) => (t.policy, t.value),
        Learner::Ppo(p) => (p.policy, p.value),
    };
    policy.set_normalizer(collector.obs_norm.as_ref().map(|r| r.frozen()));
    let kept = best.map(|(p, steps, mean)| {
        policy = p;
        (steps, mean)
    });
    Ok(Trained {
        policy,
        value,
        curve,
        episode_returns: collector.episode_returns,
        steps: collector.steps,
        last,
        log,
        best: kept,
    })
}

/// The best-evaluated policy (`keep_best`) into a checkpoint: its parameters, normaliser,
/// steps and mean return.
fn save_best(b: &(Policy, u64, f64), s: &mut State) {
    let (p, steps, mean) = b;
    p.save_state("loop.best.policy", s);
    if let Some(n) = p.normalizer() {
        s.put("loop.best.obs_mean", &n.mean);
        s.put("loop.best.obs_std", &n.std);
    }
    s.put_count("loop.best.steps", *steps);
    s.put("loop.best.mean", &[*mean]);
}

/// [`save_best`]'s policy back (`None` when none had been evaluated), shaped as `like`.
fn load_best(s: &State, like: &Policy) -> Result<Option<(Policy, u64, f64)>> {
    if !s.has("loop.best.mean") {
        return Ok(None);
    }
    let mut p = like.clone();
    p.load_state("loop.best.policy", s)?;
    let d = p.obs_dim();
    let norm = if s.has("loop.best.obs_mean") {
        Some(crate::policy::ObsNormalizer {
            mean: s.finite("loop.best.obs_mean", d)?.to_vec(),
            std: s.finite("loop.best.obs_std", d)?.to_vec(),
        })
    } else {
        None
    };
    p.set_normalizer(norm);
    let steps = s.count("loop.best.steps", u64::MAX)?;
    let mean = s.floats("loop.best.mean", 1)?[0];
    Ok(Some((p, steps, mean)))
}

// Checkpoints of the loop's own state: the log and the learning curve.

/// Fields of a [`LogRow`] as floats, in order (the discriminator's three, then the
/// evaluation's two, NaN when absent, each group with a flag before it).
const LOG_FIELDS: usize = 19;

/// The learning curve and its log into a checkpoint.
fn save_log(log: &[LogRow], curve: &[(u64, f64)], s: &mut State) {
    let mut rows = Vec::with_capacity(log.len() * LOG_FIELDS);
    for r in log {
        let u = &r.update;
        let (flag, d) = r
            .disc
            .map_or((0.0, (f64::NAN, f64::NAN, f64::NAN)), |d| (1.0, d));
        rows.extend([
            r.steps as f64,
            r.episodes as f64,
            r.mean_return,
            u.policy_loss,
            u.value_loss,
            u.entropy,
            u.approx_kl,
            u.clip_fraction,
            u.grad_norm,
            u.step_fraction,
            u.updates as f64,
            u.samples as f64,
            flag,
            d.0,
            d.1,
            d.2,
            f64::from(u8::from(r.eval.is_some())),
            r.eval.map_or(f64::NAN, |e| e.0),
            r.eval.map_or(f64::NAN, |e| e.1),
        ]);
    }
    s.put("loop.log", &rows);
    s.put_words(
        "loop.curve_steps",
        &curve.iter().map(|c| c.0).collect::<Vec<_>>(),
    );
    s.put(
        "loop.curve_returns",
        &curve.iter().map(|c| c.1).collect::<Vec<_>>(),
    );
}

/// [`save_log`]'s log back.
fn load_log(s: &State) -> Result<Vec<LogRow>> {
    let rows = s.floats_any("loop.log")?;
    if !rows.len().is_multiple_of(LOG_FIELDS) {
        return Err(Error::invalid(format!(
            "checkpoint: key `loop.log`: {} values, expected a multiple of {LOG_FIELDS}",
            rows.len()
        )));
    }
    Ok(rows
        .chunks(LOG_FIELDS)
        .map(|r| LogRow {
            steps: r[0] as u64,
            episodes: r[1] as usize,
            mean_return: r[2],
            update: UpdateStats {
                policy_loss: r[3],
                value_loss: r[4],
                entropy: r[5],
                approx_kl: r[6],
                clip_fraction: r[7],
                grad_norm: r[8],
                step_fraction: r[9],
                updates: r[10] as usize,
                samples: r[11] as usize,
            },
            disc: (r[12] != 0.0).then_some((r[13], r[14], r[15])),
            eval: (r[16] != 0.0).then_some((r[17], r[18])),
        })
        .collect())
}

/// A loaded log must be one row per update done, its episode counts rising to at most the
/// episodes the collector has, and the curve no longer than the log.
fn check_log(log: &[LogRow], curve: &[(u64, f64)], done: u64, episodes: usize) -> Result<()> {
    let bad = |m: String| Err(Error::invalid(format!("checkpoint: key `loop.log`: {m}")));
    if log.len() as u64 != done {
        return bad(format!("{} rows for {done} updates done", log.len()));
    }
    let mut before = 0;
    for (k, r) in log.iter().enumerate() {
        if r.episodes < before || r.episodes > episodes {
            return bad(format!(
                "row {k} counts {} episodes (the row before {before}, the run {episodes})",
                r.episodes
            ));
        }
        before = r.episodes;
    }
    if curve.len() > log.len() {
        return bad(format!(
            "a curve of {} points for {} rows",
            curve.len(),
            log.len()
        ));
    }
    Ok(())
}

/// [`save_log`]'s curve back.
fn load_curve(s: &State) -> Result<Vec<(u64, f64)>> {
    let steps = s.words_any("loop.curve_steps")?;
    let rets = s.floats_any("loop.curve_returns")?;
    if steps.len() != rets.len() {
        return Err(Error::invalid(
            "checkpoint: the learning curve's steps and returns differ in length",
        ));
    }
    Ok(steps.into_iter().zip(rets.iter().copied()).collect())
}
