//! Reinforcement learning on a simulator's reward: PPO and TRPO over vectorised rollouts.
//!
//! One algorithm per file with a `Config` of the papers' / rl-baselines3-zoo's defaults
//! ([`config`]); the maths (clipped surrogate, conjugate gradient, KL-bounded line search,
//! GAE, reward scaling) are small pure functions in their own files, tested alone.
//!
//! One loop runs both ([`on_policy::train`]), and the reward is pluggable ([`RewardSource`]):
//! `train_ppo(…, &mut EnvReward, …)` is RL on the true reward; GAIL / AIRL pass a
//! discriminator's reward to the same loop.
//!
//! The off-policy learners (DQN, soft Q-learning, TD3, SAC) are to stand on three files,
//! tested alone like the rest: a replay buffer with n-step returns ([`replay`]), TD targets and
//! Polyak-averaged target networks ([`td`]), and the maximum-entropy maths — soft value,
//! tanh-squashed Gaussian, automatic temperature ([`soft`]).
//!
//! Reproducibility: environment `i` resets from stream `i` of the seed, actions are drawn
//! from one stream on the calling thread, minibatches are shuffled from another, so the same
//! seed gives the same policy bytes whatever the number of threads.

// `!(x > 0.0)` is meant: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod cg;
pub mod config;
pub mod dqn;
pub mod episodes;
pub mod evaluation;
pub mod gae;
pub mod linesearch;
pub mod normalize;
pub mod objectives;
pub mod off_policy;
pub mod on_policy;
pub mod ppo;
pub mod replay;
pub mod rollout;
pub mod sac;
pub mod soft;
pub mod td;
pub mod td3;
pub mod trpo;

pub use config::{PpoConfig, TrpoConfig};
pub use dqn::{DqnConfig, train_dqn};
pub use episodes::{EpisodeSet, run_episodes, run_episodes_with};
pub use on_policy::{OnPolicy, train};
pub use ppo::{Ppo, train_ppo};
pub use rollout::{
    Collector, ConstantReward, EnvReward, RewardSource, RolloutBuffer, TransitionBatch,
};
pub use sac::{SacConfig, SacTrained, train_sac};
pub use td3::{Td3Config, train_td3};
pub use trpo::{Trpo, train_trpo};

use irl::{Error, Progress};
use irl_gym::{Space, VectorEnv};

use crate::policy::{Policy, ValueNet};

/// Where the rollouts come from.
pub enum Simulator<'a> {
    /// A built-in simulator by its Gymnasium id: the settings' `n_envs` copies, env `i`
    /// resetting from stream `i` of the seed.
    Id(&'a str),
    /// Environments the caller made (the Python package adapts a Gymnasium `VectorEnv`);
    /// their number replaces the settings' `n_envs`.
    Custom(Box<dyn VectorEnv>),
}

impl<'a> From<&'a str> for Simulator<'a> {
    fn from(id: &'a str) -> Self {
        Simulator::Id(id)
    }
}

impl Simulator<'_> {
    /// The observation and action spaces and the time limit.
    pub fn spaces(&self) -> irl::Result<(Space, Space, usize)> {
        Ok(match self {
            Simulator::Id(id) => {
                let env = irl_gym::make(id).map_err(gym_err)?;
                (
                    env.observation_space(),
                    env.action_space(),
                    env.max_episode_steps(),
                )
            }
            Simulator::Custom(v) => (
                v.observation_space(),
                v.action_space(),
                v.max_episode_steps(),
            ),
        })
    }

    /// The id for messages and files (`custom` for the caller's environments).
    pub fn name(&self) -> &str {
        match self {
            Simulator::Id(id) => id,
            Simulator::Custom(_) => "custom",
        }
    }
}

/// What a training run produced.
#[derive(Clone, Debug)]
pub struct Trained {
    /// The policy, with the frozen observation normaliser when observations were normalised.
    pub policy: Policy,
    /// The value function V over network inputs (observations through the policy's normaliser,
    /// if any).
    pub value: ValueNet,
    /// (environment steps so far, mean return of the last 100 episodes) after each update.
    pub curve: Vec<(u64, f64)>,
    /// Return of every finished training episode (true simulator reward), in order.
    pub episode_returns: Vec<f64>,
    /// Environment steps taken.
    pub steps: u64,
    /// Statistics of the last update.
    pub last: UpdateStats,
    /// The learning curve: one row per update.
    pub log: Vec<LogRow>,
    /// With `keep_best`: the environment steps at which the returned policy was evaluated
    /// best, and that evaluation's mean return.
    pub best: Option<(u64, f64)>,
}

/// One row of a learning curve, after an update: what `--log FILE.csv` writes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LogRow {
    /// Environment steps so far.
    pub steps: u64,
    /// Episodes finished so far.
    pub episodes: usize,
    /// Mean (simulator) return of the episodes finished since the previous row (NaN if none).
    pub mean_return: f64,
    /// The policy update's diagnostics.
    pub update: UpdateStats,
    /// The discriminator's (adversarial learners): loss, accuracy on the learner's samples and
    /// on the demonstrations'.
    pub disc: Option<(f64, f64, f64)>,
    /// The evaluation after this update, if one was due: mean and standard deviation of the
    /// deterministic episodes' returns ([`evaluation`]).
    pub eval: Option<(f64, f64)>,
}

impl LogRow {
    /// The CSV header of [`LogRow::csv`].
    pub const HEADER: &'static str = "steps,episodes,mean_return,policy_loss,value_loss,entropy,approx_kl,clip_fraction,step_fraction,disc_loss,disc_acc_learner,disc_acc_expert,eval_mean_return,eval_std_return";

    /// The row as CSV (empty fields for what does not apply).
    pub fn csv(&self) -> String {
        let f = csv_number;
        let u = &self.update;
        let (dl, da, de) = self.disc.map_or(
            (String::new(), String::new(), String::new()),
            |(a, b, c)| (f(a), f(b), f(c)),
        );
        let (em, es) = self
            .eval
            .map_or((String::new(), String::new()), |(m, s)| (f(m), f(s)));
        format!(
            "{},{},{},{},{},{},{},{},{},{dl},{da},{de},{em},{es}",
            self.steps,
            self.episodes,
            f(self.mean_return),
            f(u.policy_loss),
            f(u.value_loss),
            f(u.entropy),
            f(u.approx_kl),
            f(u.clip_fraction),
            f(u.step_fraction),
        )
    }
}

/// A number as a CSV field: empty when it is not finite (what does not apply, or no data).
pub fn csv_number(x: f64) -> String {
    if x.is_finite() {
        format!("{x}")
    } else {
        String::new()
    }
}

/// Diagnostics of one update (means over its minibatches).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UpdateStats {
    /// PPO: the clipped surrogate loss −min(ρA, clip(ρ, 1±ε)A); TRPO: −L before the step.
    pub policy_loss: f64,
    /// Mean squared error (V − R)² of the value function (PPO: value-clipped if set; TRPO: its
    /// last epoch).
    pub value_loss: f64,
    /// Mean entropy H(π) of the policy on the batch.
    pub entropy: f64,
    /// Mean KL(π_old ‖ π_new) estimate (PPO: (ρ − 1) − log ρ; TRPO: exact).
    pub approx_kl: f64,
    /// Fraction of samples on the clipped branch (PPO).
    pub clip_fraction: f64,
    /// Gradient norm: PPO's joint (policy and value) before clipping; TRPO's of the surrogate.
    pub grad_norm: f64,
    /// Accepted line-search fraction, 0 when the step was rejected (TRPO).
    pub step_fraction: f64,
    /// Minibatch gradient steps taken.
    pub updates: usize,
    /// Samples the update used (PPO: summed over epochs).
    pub samples: usize,
}

impl UpdateStats {
    /// Whether the losses are finite (a diverged run is reported, not saved).
    pub fn is_finite(&self) -> bool {
        self.policy_loss.is_finite() && self.value_loss.is_finite() && self.entropy.is_finite()
    }
}

/// A simulator error (bad id, bad action) as the library's bad-input error.
pub(crate) fn gym_err(e: irl_gym::Error) -> Error {
    Error::invalid(e.to_string())
}

/// What an update adds to its [`LogRow`]: its statistics, the discriminator's, the
/// evaluation's.
pub(crate) type RowParts = (UpdateStats, Option<(f64, f64, f64)>, Option<(f64, f64)>);

/// Record the learning curve (and its log row) and advance the progress bar by one update.
pub(crate) fn report(
    collector: &Collector,
    curve: &mut Vec<(u64, f64)>,
    log: &mut Vec<LogRow>,
    row: RowParts,
    status: &str,
    progress: &dyn Progress,
    per: u64,
) {
    let before = log.last().map_or(0, |r| r.episodes);
    let now = collector.episode_returns.len();
    let fresh = &collector.episode_returns[before..now];
    log.push(LogRow {
        steps: collector.steps,
        episodes: now,
        mean_return: if fresh.is_empty() {
            f64::NAN
        } else {
            fresh.iter().sum::<f64>() / fresh.len() as f64
        },
        update: row.0,
        disc: row.1,
        eval: row.2,
    });
    let mean = collector.recent_mean_return(100);
    if let Some(m) = mean {
        curve.push((collector.steps, m));
        let eval = log
            .iter()
            .rev()
            .find_map(|r| r.eval)
            .map_or(String::new(), |(e, _)| format!(" eval {e:.1}"));
        progress.message(&format!("mean return {m:.1}{eval} {status}"));
    }
    progress.inc(per);
}
