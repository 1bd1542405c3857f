//! SQIL (Reddy, Dragan & Levine 2020, "SQIL: Imitation Learning via Reinforcement Learning
//! with Sparse Rewards"): an off-policy learner on balanced minibatches, half the
//! demonstrations with reward 1 and half its own transitions with reward 0.
//!
//! ```text
//! demonstrations → a buffer of (s, a, s′), r = 1, terminated where the demonstration
//!                  ended in a termination (the rule of `expert::expert_data`)
//! every environment step: act, store (s, a, s′) with r = 0 in the agent's buffer
//! every update: ⌈b/2⌉ agent transitions + ⌊b/2⌋ demonstrations, the agent's update on them
//! ```
//!
//! Why it imitates: the soft Bellman backup with reward 1 on the demonstrated (s, a) and 0
//! elsewhere makes returning to demonstrated states worth more than anything the agent finds
//! by itself, and the 0 on its own transitions keeps the value of leaving them from growing
//! (the paper's §3: a regularised behaviour cloning whose error does not compound). No
//! adversary, no reward network.
//!
//! The agent is soft Q-learning for discrete actions and SAC for a box, each with all its
//! settings (the task's defaults of `irl train soft-q|sac`), on the one off-policy loop
//! ([`crate::rl::off_policy`]): its logging, evaluations and checkpoints. The environment's
//! reward is never used to learn; it is only logged (the training curve's returns).
//!
//! Terminations lead to an absorbing state (Kostrikov et al. 2019) whose value comes from
//! both sides' shares of terminations ([`crate::rl::replay::balanced_absorbing_value`]):
//! without it a goal the demonstrator reaches (Acrobot, MountainCar) is worth one reward of
//! 1 against up to 1/(1 − γ) for staying in its states, and the agent learns to put the goal
//! off. Which
//! demonstrations terminated is `expert::expert_data`'s rule; one cut short or at the time
//! limit bootstraps from its last observation. Box actions are stored in the squashed
//! (−1, 1)ᵈ, the demonstrations' clipped to the box first.

use irl::{Error, Progress, Result};

use crate::checkpoint::Checkpoint;
use crate::expert::ExpertData;
use crate::policy::ActionSpace;
use crate::rl::Simulator;
use crate::rl::dqn::{Dqn, DqnConfig};
use crate::rl::off_policy::{self, Run};
use crate::rl::replay::{ActionRef, Minibatches, ReplayBuffer, Transition};
use crate::rl::rollout::ConstantReward;
use crate::rl::sac::{Sac, SacConfig};
use crate::rl::soft::Bounds;

/// The agents' temperature α under SQIL's rewards of 0 and 1.
pub const SQIL_ENT_COEF: f64 = 0.1;

/// The learner SQIL runs on: soft Q-learning for discrete actions, SAC for a box.
#[derive(Clone, Debug, PartialEq)]
pub enum SqilAgent {
    /// SAC with these settings.
    Sac(SacConfig),
    /// Soft Q-learning (`ent_coef` set) with these settings.
    SoftQ(DqnConfig),
}

impl SqilAgent {
    /// The agent for `id`'s action space with the task's defaults: SAC for a box, soft Q
    /// for discrete actions, either with the fixed temperature α = 0.1 for SQIL's rewards of
    /// 0 and 1 (soft Q's 0.01 let CartPole reach 500 and fall apart as Q grew; SAC's tuned α
    /// never learned Pendulum: docs/design/defaults.md).
    pub fn for_env(id: &str, discrete: bool) -> Self {
        if discrete {
            SqilAgent::SoftQ(DqnConfig {
                ent_coef: Some(SQIL_ENT_COEF),
                ..DqnConfig::soft_for_env(id)
            })
        } else {
            SqilAgent::Sac(SacConfig {
                ent_coef: Some(SQIL_ENT_COEF),
                ..SacConfig::for_env(id)
            })
        }
    }

    /// `sac` or `soft-q`.
    pub fn name(&self) -> &'static str {
        match self {
            SqilAgent::Sac(_) => "sac",
            SqilAgent::SoftQ(_) => "soft-q",
        }
    }

    /// Err(`Invalid`) naming the setting: the agent's own checks, and SQIL's n-step 1 (a
    /// demonstration's rows are not kept in trajectory order).
    fn validate(&self) -> Result<()> {
        let (checked, n_step) = match self {
            SqilAgent::Sac(c) => (c.validate(), c.n_step),
            SqilAgent::SoftQ(c) => {
                if c.ent_coef.is_none() {
                    return Err(Error::invalid(
                        "sqil settings: `ent_coef` must be set (SQIL's discrete agent is soft \
                         Q-learning)",
                    ));
                }
                (c.validate(), c.n_step)
            }
        };
        checked.map_err(|m| Error::invalid(format!("sqil settings: {m}")))?;
        if n_step != 1 {
            return Err(Error::invalid(format!(
                "sqil settings: `n_step` is {n_step}; SQIL takes one-step targets only"
            )));
        }
        Ok(())
    }
}

/// The demonstrations as a replay buffer with reward 1: one row per demonstrated step, its
/// `terminated` where the trajectory ended in a termination. Err(`Invalid`) when their
/// widths do not fit the task.
pub fn demo_buffer(
    demos: &ExpertData,
    obs_dim: usize,
    space: &ActionSpace,
) -> Result<ReplayBuffer> {
    let n = demos.obs.nrows();
    if n == 0 {
        return Err(Error::invalid(
            "sqil: the demonstrations hold no transition",
        ));
    }
    if demos.obs.ncols() != obs_dim {
        return Err(Error::invalid(format!(
            "sqil: the demonstrations' observations have {} values, the task's {obs_dim}",
            demos.obs.ncols()
        )));
    }
    let bounds = match space {
        ActionSpace::Continuous { .. } => Some(Bounds::from_space(space)?),
        ActionSpace::Discrete(_) => None,
    };
    let mut buf = ReplayBuffer::new(n, 1, obs_dim, space)?;
    let mut unit = vec![0.0; space.act_dim()];
    for i in 0..n {
        let a = demos.acts.row(i);
        let action = match &bounds {
            Some(b) => {
                let x: Vec<f64> = a.iter().copied().collect();
                b.to_unit(&x, &mut unit);
                unit.iter_mut().for_each(|u| *u = u.clamp(-1.0, 1.0));
                ActionRef::Continuous(&unit)
            }
            None => ActionRef::Discrete(a[0] as usize),
        };
        let obs = demos.obs.row(i);
        let next = demos.next_obs.row(i);
        buf.push(
            0,
            &Transition {
                obs: obs.as_slice().expect("contiguous rows"),
                action,
                reward: 1.0,
                next_obs: next.as_slice().expect("contiguous rows"),
                terminated: demos.terminal[i],
                truncated: false,
                absorbing: false,
            },
        )?;
    }
    Ok(buf)
}

/// SQIL's minibatches: the demonstrations' buffer, with absorbing states.
fn balanced(demos: &ExpertData, obs_dim: usize, space: &ActionSpace) -> Result<Minibatches> {
    Ok(Minibatches::Balanced {
        demos: demo_buffer(demos, obs_dim, space)?,
        absorbing: true,
    })
}

/// Learn by SQIL from `demos` on `sim` for `steps` environment steps with `agent`'s
/// settings; `checkpoint.1` names what else made the run (the demonstrations).
pub fn learn_sqil(
    sim: Simulator<'_>,
    demos: &ExpertData,
    agent: &SqilAgent,
    steps: u64,
    seed: u64,
    checkpoint: Option<(&Checkpoint, &str)>,
    progress: &dyn Progress,
) -> Result<Run> {
    agent.validate()?;
    let what = format!("sqil ({})", agent.name());
    let settings = format!("{agent:?} demos {:016x}", demos.fingerprint());
    // The agent's reward is 0: the environment's is only logged.
    let mut zero = ConstantReward(0.0);
    let run =
        match agent {
            SqilAgent::Sac(cfg) => {
                off_policy::train(
                    sim,
                    cfg.n_envs,
                    &what,
                    &settings,
                    &cfg.loop_settings(),
                    steps,
                    seed,
                    &mut zero,
                    checkpoint,
                    progress,
                    |obs_dim, space| {
                        let m = balanced(demos, obs_dim, space)?;
                        Ok(Sac::new(cfg, obs_dim, space, seed)?.with_minibatches(m))
                    },
                )?
                .1
            }
            SqilAgent::SoftQ(cfg) => off_policy::train(
                sim,
                cfg.n_envs,
                &what,
                &settings,
                &cfg.loop_settings(),
                steps,
                seed,
                &mut zero,
                checkpoint,
                progress,
                |obs_dim, space| match space {
                    ActionSpace::Discrete(k) => {
                        let m = balanced(demos, obs_dim, space)?;
                        Ok(Dqn::new(cfg, obs_dim, *k, seed)?.with_minibatches(m))
                    }
                    ActionSpace::Continuous { .. } => Err(Error::invalid(
                        "sqil: soft Q-learning needs discrete actions (a box takes the sac agent)",
                    )),
                },
            )?
            .1,
        };
    Ok(run)
}
