//! Whole episodes of a (trained or loaded) policy on a simulator: for `irl evaluate` (mean and
//! spread of the return) and `irl rollout` (demonstrations).
//!
//! The policy acts on raw observations through its own frozen normaliser, exactly as a user of
//! the saved file would. Episode `e` resets from stream `e` of the seed and samples its actions
//! (when not deterministic) from stream `2³² + e`, so the episodes do not depend on the number
//! of threads running them.

use ndarray::{Array2, ArrayView2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use irl::{Error, Result};
use irl_gym::{Action, make};

use crate::policy::Policy;

/// Episodes run by [`run_episodes`], in order.
#[derive(Clone, Debug, Default)]
pub struct EpisodeSet {
    /// Per episode: observations `(T + 1, obs_dim)`.
    pub obs: Vec<Array2<f64>>,
    /// Per episode: the actions given to the simulator `(T, act_dim)` (discrete: the index as
    /// f64; continuous: clipped to the bounds).
    pub acts: Vec<Array2<f64>>,
    /// Per episode: rewards `(T,)`.
    pub rews: Vec<Vec<f64>>,
    /// Per episode: whether it ended by termination (not the time limit).
    pub terminal: Vec<bool>,
}

impl EpisodeSet {
    /// The episodes as demonstrations (imitation's layout: `terminal` marks true
    /// terminations, `rews` the rewards; and how each ended, `terminated` / `truncated`);
    /// `discrete` when the actions are indices.
    pub fn to_trajectories(&self, discrete: bool) -> Result<irl::demos::Trajectories> {
        use irl::demos::{Actions, Observations, Trajectories};
        use ndarray::{Axis, concatenate};
        let lengths: Vec<usize> = self.rews.iter().map(Vec::len).collect();
        let views: Vec<_> = self.obs.iter().map(|o| o.view()).collect();
        let obs = concatenate(Axis(0), &views)
            .map_err(|e| Error::invalid(format!("episodes' observations: {e}")))?;
        let acts = if discrete {
            Actions::Discrete(
                self.acts
                    .iter()
                    .flat_map(|a| a.column(0).iter().map(|&v| v as usize).collect::<Vec<_>>())
                    .collect(),
            )
        } else {
            let views: Vec<_> = self.acts.iter().map(|a| a.view()).collect();
            Actions::Continuous(
                concatenate(Axis(0), &views)
                    .map_err(|e| Error::invalid(format!("episodes' actions: {e}")))?,
            )
        };
        let rews: Vec<f64> = self.rews.iter().flatten().copied().collect();
        Trajectories::new(
            Observations::Vectors(obs),
            acts,
            &lengths,
            self.terminal.clone(),
            Some(rews),
        )?
        .with_ends(irl::demos::Ends {
            terminated: self.terminal.clone(),
            truncated: self.terminal.iter().map(|t| !t).collect(),
        })
    }

    /// Undiscounted return of each episode.
    pub fn returns(&self) -> Vec<f64> {
        self.rews.iter().map(|r| r.iter().sum()).collect()
    }

    /// Mean and (population) standard deviation of the returns.
    pub fn mean_std_return(&self) -> (f64, f64) {
        let r = self.returns();
        let n = r.len().max(1) as f64;
        let m = r.iter().sum::<f64>() / n;
        let v = r.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n;
        (m, v.sqrt())
    }
}

/// One episode: observations, actions, rewards, terminated.
type Episode = (Array2<f64>, Array2<f64>, Vec<f64>, bool);

/// Run `episodes` episodes of `policy` on `env_id` (to termination or the time limit),
/// deterministic (argmax / clipped mean) or sampled actions.
pub fn run_episodes(
    policy: &Policy,
    env_id: &str,
    episodes: usize,
    seed: u64,
    deterministic: bool,
) -> Result<EpisodeSet> {
    let probe = make(env_id).map_err(|e| Error::invalid(e.to_string()))?;
    let obs_dim = probe.obs_dim();
    if obs_dim != policy.obs_dim() {
        return Err(Error::invalid(format!(
            "the policy takes {}-dimensional observations, but {env_id} gives {obs_dim}",
            policy.obs_dim()
        )));
    }
    let space = probe.action_space();
    if space.is_discrete() != policy.space().is_discrete()
        || space.dim() != policy.act_dim()
        || space.n().is_some_and(|n| n != policy.space().n_outputs())
    {
        return Err(Error::invalid(format!(
            "the policy's actions ({:?}) do not fit {env_id}'s action space ({space:?})",
            policy.space()
        )));
    }
    let discrete = policy.space().is_discrete();
    run_episodes_with(env_id, episodes, seed, discrete, &|o, rng| {
        let ov = ArrayView2::from_shape((1, o.len()), o).expect("obs row");
        let a = if deterministic {
            policy.act_deterministic(ov)
        } else {
            let (mut a, _) = policy.sample_actions(ov, rng);
            policy.clip_actions(&mut a);
            a
        };
        a.row(0).to_vec()
    })
}

/// Run `episodes` episodes on `env_id` with actions from `act(observation, rng)` (the index as
/// f64 when `discrete`; continuous actions as given to the simulator). Episode `e` resets from
/// stream `e` of `seed` and `act` draws from stream `2³² + e`.
pub fn run_episodes_with(
    env_id: &str,
    episodes: usize,
    seed: u64,
    discrete: bool,
    act: &(dyn Fn(&[f64], &mut ChaCha8Rng) -> Vec<f64> + Sync),
) -> Result<EpisodeSet> {
    let env = make(env_id).map_err(|e| Error::invalid(e.to_string()))?;
    let obs_dim = env.obs_dim();
    // Every episode is kept: at least its first observation and its bookkeeping.
    irl::mem::ensure_fits(
        episodes as u128 * (64 + 8 * obs_dim as u128),
        &format!("{episodes} episodes"),
    )?;
    let one = |e: usize| -> Result<Episode> {
        let mut env = make(env_id).map_err(|e| Error::invalid(e.to_string()))?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(e as u64);
        let mut act_rng = ChaCha8Rng::seed_from_u64(seed);
        act_rng.set_stream((1 << 32) + e as u64);
        let mut o = vec![0.0; obs_dim];
        env.reset(&mut rng, &mut o);
        let mut obs = o.clone();
        let mut acts = Vec::new();
        let mut rews = Vec::new();
        let terminal = loop {
            let a = act(&o, &mut act_rng);
            let action = if discrete {
                Action::Discrete(a[0] as i64)
            } else {
                Action::Continuous(&a)
            };
            let s = env
                .step(action, &mut o)
                .map_err(|e| Error::invalid(e.to_string()))?;
            acts.extend_from_slice(&a);
            rews.push(s.reward);
            obs.extend_from_slice(&o);
            if s.terminated || s.truncated {
                break s.terminated;
            }
        };
        let t = rews.len();
        let ad = acts.len() / t.max(1);
        Ok((
            Array2::from_shape_vec((t + 1, obs_dim), obs).expect("obs rows"),
            Array2::from_shape_vec((t, ad), acts).expect("act rows"),
            rews,
            terminal,
        ))
    };
    let runs: Vec<_> = (0..episodes).into_par_iter().map(one).collect();
    let mut set = EpisodeSet::default();
    for r in runs {
        let (o, a, r, t) = r?;
        set.obs.push(o);
        set.acts.push(a);
        set.rews.push(r);
        set.terminal.push(t);
    }
    Ok(set)
}
