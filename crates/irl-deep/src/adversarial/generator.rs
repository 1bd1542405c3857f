//! The generator's loop shared by GAIL and AIRL: roll out the policy, hand the whole batch to
//! the discriminator (which learns from it and returns its rewards), then one entropy-
//! regularised policy-gradient step on those rewards — TRPO as in Ho & Ermon, or PPO as
//! imitation does by default.
//!
//! Seeds: the networks, resets and actions use the same streams as `rl::train_trpo` /
//! `rl::train_ppo`, the discriminator its own, so a run is repeatable bit for bit.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use irl::{Error, Progress, Result};

use crate::policy::{ObsNormalizer, Policy, ValueNet};
use crate::rl::rollout::{Collector, RewardSource, RolloutBuffer, action_space_of};
use crate::rl::{Ppo, PpoConfig, Trained, Trpo, TrpoConfig, UpdateStats, gym_err, report};

/// Which policy optimiser plays the generator, with its settings.
#[derive(Clone, Debug, PartialEq)]
pub enum Generator {
    Trpo(TrpoConfig),
    Ppo(PpoConfig),
}

impl Default for Generator {
    /// TRPO, as in Ho & Ermon, with sb3-contrib's defaults.
    fn default() -> Self {
        Generator::Trpo(TrpoConfig::default())
    }
}

impl Generator {
    /// Environment steps per round (one rollout, one discriminator phase, one policy step).
    pub fn steps_per_round(&self) -> usize {
        match self {
            Generator::Trpo(c) => c.n_envs * c.n_steps,
            Generator::Ppo(c) => c.n_envs * c.n_steps,
        }
    }

    /// Discount γ of the generator.
    pub fn gamma(&self) -> f64 {
        match self {
            Generator::Trpo(c) => c.gamma,
            Generator::Ppo(c) => c.gamma,
        }
    }

    fn validate(&self) -> Result<()> {
        match self {
            Generator::Trpo(c) => c
                .validate()
                .map_err(|m| Error::invalid(format!("TRPO settings: {m}"))),
            Generator::Ppo(c) => c
                .validate()
                .map_err(|m| Error::invalid(format!("PPO settings: {m}"))),
        }
    }
}

/// A discriminator's reward: a [`RewardSource`] that also sees the acting policy before each
/// rollout (AIRL needs log π(a|s)), and reports a short status for the progress bar.
pub trait AdversarialReward: RewardSource {
    /// The policy about to act, and the normaliser that turns raw observations into its inputs.
    fn set_policy(&mut self, _policy: &Policy, _inputs: Option<&ObsNormalizer>) {}
    /// A short status (discriminator loss / accuracy).
    fn status(&self) -> String {
        String::new()
    }
    /// The last discriminator step's loss and accuracies on the learner's and the
    /// demonstrations' samples.
    fn disc_stats(&self) -> Option<(f64, f64, f64)> {
        None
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
}

/// Train the generator on `env_id` for (at least) `total_steps` environment steps with the
/// rewards of `reward`. The returned policy carries the frozen observation normaliser.
pub fn train_generator(
    env_id: &str,
    generator: &Generator,
    total_steps: u64,
    seed: u64,
    reward: &mut dyn AdversarialReward,
    progress: &dyn Progress,
) -> Result<Trained> {
    generator.validate()?;
    let (n_envs, n_steps, norm_obs, norm_reward, gamma, lambda, hidden, log_std) = match generator {
        Generator::Trpo(c) => (
            c.n_envs,
            c.n_steps,
            c.norm_obs,
            c.norm_reward,
            c.gamma,
            c.gae_lambda,
            c.hidden.clone(),
            c.log_std_init,
        ),
        Generator::Ppo(c) => (
            c.n_envs,
            c.n_steps,
            c.norm_obs,
            c.norm_reward,
            c.gamma,
            c.gae_lambda,
            c.hidden.clone(),
            c.log_std_init,
        ),
    };
    let mut collector =
        Collector::new(env_id, n_envs, seed, norm_obs, norm_reward.then_some(gamma))
            .map_err(gym_err)?;
    let obs_dim = collector.venv.obs_dim();
    let space = action_space_of(&collector.venv.action_space());
    let mut init = ChaCha8Rng::seed_from_u64(seed);
    init.set_stream((1 << 32) + 1);
    let policy = Policy::new(obs_dim, space, &hidden, log_std, &mut init);
    let value = ValueNet::new(obs_dim, &hidden, &mut init);
    let mut learner = match generator {
        Generator::Trpo(c) => Learner::Trpo(Box::new(Trpo::new(c.clone(), policy, value, seed))),
        Generator::Ppo(c) => Learner::Ppo(Box::new(Ppo::new(c.clone(), policy, value, seed))),
    };
    let act_dim = learner.policy().act_dim();
    let mut buf = RolloutBuffer::new(n_steps, n_envs, obs_dim, act_dim);
    let per = (n_steps * n_envs) as u64;
    let n_rounds = total_steps.div_ceil(per).max(1);
    progress.set_len(n_rounds * per);
    let mut curve = Vec::with_capacity(n_rounds as usize);
    let mut log = Vec::with_capacity(n_rounds as usize);
    let mut last = UpdateStats::default();
    for k in 0..n_rounds {
        // 1. Roll out π_θ; the discriminator learns from the batch and rewards it.
        let inputs = collector.obs_norm.as_ref().map(|r| r.frozen());
        reward.set_policy(learner.policy(), inputs.as_ref());
        collector
            .collect(
                learner.policy(),
                learner.value(),
                reward,
                gamma,
                lambda,
                &mut buf,
            )
            .map_err(gym_err)?;
        // 2. The policy step on the discriminator's reward.
        last = match &mut learner {
            Learner::Trpo(t) => t.update(&buf),
            Learner::Ppo(p) => p.update(&buf, k as f64 / n_rounds as f64),
        };
        if !last.is_finite() {
            return Err(Error::Numeric(format!(
                "the generator diverged at round {k} (non-finite loss)"
            )));
        }
        report(
            &collector,
            &mut curve,
            &mut log,
            (last, reward.disc_stats()),
            progress,
            0,
        );
        let status = reward.status();
        if let Some(m) = collector.recent_mean_return(100) {
            progress.message(&format!("return {m:.1} {status}"));
        }
        progress.inc(per);
    }
    let (mut policy, value) = match learner {
        Learner::Trpo(t) => (t.policy, t.value),
        Learner::Ppo(p) => (p.policy, p.value),
    };
    policy.set_normalizer(collector.obs_norm.as_ref().map(|r| r.frozen()));
    Ok(Trained {
        policy,
        value,
        curve,
        episode_returns: collector.episode_returns,
        steps: collector.steps,
        last,
        log,
    })
}
