//! Learned rewards as files, to be optimised again (the lecture's "learn a reward for
//! downstream tasks"): `irl learn gail|airl --reward-out R.safetensors` writes one, `irl train
//! ppo|trpo --reward R.safetensors` trains a fresh policy on it.
//!
//! What is written is the reward the generator was trained on, before its running scaling:
//! - GAIL: the discriminator's logit z(s, a) and the reward form (r = −log σ(z), log σ(−z) or
//!   −z, see [`RewardForm`]);
//! - AIRL: the state-only g(s), Fu et al.'s disentangled reward (the one that transfers to new
//!   dynamics), with the shaping potential h(s) beside it for inspection.
//!
//! Layout (interfaces §5b): tensors `reward.{i}.weight` / `reward.{i}.bias` (the logit net or
//! g), `potential.{i}.*` (AIRL's h), `absorbing_reward` (1,) (with absorbing states: AIRL's
//! g(s_a), which for continuous actions holds the level of log π that g holds, see
//! [`absorbing_log_prob`]; GAIL's form of the optimal discriminator's logit at s_a; older
//! files without it take the network at s_a's input), `obs_mean` / `obs_std` (the inputs are
//! clip((obs − mean)/std, −10, 10), then for GAIL the action, one-hot when discrete, then, with
//! absorbing states, a 0 column: the absorbing state's input is that column alone set to 1).
//! With absorbing states also `live_shift` (1,): c = ln(L_T/L_L), what puts the network's
//! log-ratio on the states alive in the absorbing state's fixed-horizon measure (see
//! [`crate::adversarial::absorbing::live_log_ratio`]): GAIL's reward there is the form of
//! z − c, AIRL's g + c (files without it: 0).
//! Metadata: `format` `irl-reward/1`, `env`, `learner` (`gail` | `airl`), `reward_form`,
//! `absorbing` (`true` | `false`), `gamma`, `obs_dim`, `n_actions` or `act_dim`, and
//! `entropy_weight` (AIRL's w; absent in older files: 0).
//!
//! Re-optimised ([`LearnedRewardSource`]), a reward gets the entropy bonus of the problem it
//! was learned for: r − w·log π(a|s) per step. AIRL's g is the reward of a soft problem (the
//! generator's reward is f − w·log π); optimised without the bonus, PPO's policy on
//! Pendulum-v1 left the teacher's swing-up for g's other bumps (docs/design/defaults.md).

use std::path::Path;

use ndarray::{Array2, ArrayView2};

use irl::{Error, Result};

use crate::adversarial::absorbing::{absorbing_input, absorbing_log_prob};
use crate::adversarial::airl::log_probs;
use crate::adversarial::{RewardForm, RewardNorm, state_action_inputs, state_inputs};
use crate::netfile::{
    Metadata, mlp_blobs, normalizer_blobs, open, read_mlp, read_normalizer, read_tensor,
    vector_blob, write_file,
};
use crate::nn::Mlp;
use crate::policy::{ObsNormalizer, Policy};
use crate::rl::{RewardSource, TransitionBatch};

/// An optional (1,) tensor `name` of a file with absorbing states (`absorbing_reward`,
/// `live_shift`): absent is `None`; present, it must be one value, and only where the file has
/// absorbing states.
fn absorbing_scalar(
    st: &safetensors::SafeTensors<'_>,
    name: &str,
    absorbing: bool,
    p: &str,
) -> Result<Option<f64>> {
    match read_tensor(st, name, p)? {
        None => Ok(None),
        // (read_tensor refuses non-finite values)
        Some((shape, v)) if absorbing && shape == [1] => Ok(Some(v[0])),
        Some((shape, _)) => {
            let want = if absorbing {
                "shape (1,)"
            } else {
                "none without absorbing states"
            };
            Err(Error::invalid(format!(
                "{p}: tensor `{name}` has shape {shape:?}, expected {want}"
            )))
        }
    }
}

/// The network a learned reward is computed from.
#[derive(Clone, Debug)]
pub enum RewardModel {
    /// GAIL: the discriminator's logit over (s, a); the reward is `form` of it; with
    /// absorbing states, the absorbing state's reward (the optimal discriminator's there).
    Discriminator {
        /// The logit z(s, a) over the inputs (layout in the module doc).
        net: Mlp,
        /// The reward as a function of z.
        form: RewardForm,
        /// The absorbing state's raw reward (`None`, older files: `form` of z at s_a's input).
        r_abs: Option<f64>,
    },
    /// AIRL: the state-only reward g(s), the shaping potential h(s) (0 at the absorbing
    /// state) and, with absorbing states, the absorbing state's reward g(s_a).
    Shaped {
        /// g(s), the state-only reward.
        g: Mlp,
        /// h(s), the shaping potential.
        h: Mlp,
        /// g(s_a), the absorbing state's reward (`None`, older files: g at s_a's input).
        g_abs: Option<f64>,
    },
}

/// A learned reward, as written by `--reward-out`.
#[derive(Clone, Debug)]
pub struct LearnedReward {
    /// The environment it was learned on.
    pub env: String,
    /// The network the reward is computed from.
    pub model: RewardModel,
    /// The input normaliser (the demonstrations' statistics).
    pub norm: ObsNormalizer,
    /// Number of discrete actions (one-hot inputs), or `None` for continuous ones.
    pub n_actions: Option<usize>,
    /// Width of a continuous action.
    pub act_dim: usize,
    /// Whether the inputs carry the absorbing-state indicator.
    pub absorbing: bool,
    /// The generator's discount during learning (AIRL's shaping used it).
    pub gamma: f64,
    /// Weight w of the entropy term of the soft problem the reward was learned for: AIRL's
    /// generator maximised g-shaped f − w·log π, so g is the reward of E\[g\] + w·H(π), and is
    /// re-optimised with the same bonus (0: GAIL, whose reward carries none).
    pub entropy_weight: f64,
    /// c = ln(L_T/L_L), added to the network's log-ratio on the states alive (GAIL: the
    /// reward is the form of z − c; AIRL: g + c); 0 without absorbing states.
    pub live_shift: f64,
}

impl LearnedReward {
    /// The raw reward of each transition: GAIL form(z(s, a)), AIRL g(s).
    pub fn reward(&self, obs: ArrayView2<'_, f64>, acts: ArrayView2<'_, f64>) -> Vec<f64> {
        match &self.model {
            RewardModel::Discriminator { net, form, .. } => {
                let mut x = Array2::zeros((0, 0));
                state_action_inputs(
                    &self.norm,
                    obs,
                    acts,
                    self.n_actions,
                    self.absorbing,
                    &mut x,
                );
                let c = self.live_shift;
                net.predict(x.view())
                    .column(0)
                    .iter()
                    .map(|&z| form.reward(z - c))
                    .collect()
            }
            RewardModel::Shaped { g, .. } => {
                let x = state_inputs(&self.norm, obs, self.absorbing);
                let c = self.live_shift;
                g.predict(x.view())
                    .column(0)
                    .iter()
                    .map(|&v| v + c)
                    .collect()
            }
        }
    }

    /// The absorbing state's raw reward (with absorbing states).
    pub fn absorbing_reward(&self) -> Option<f64> {
        if !self.absorbing {
            return None;
        }
        Some(match &self.model {
            RewardModel::Discriminator { net, form, r_abs } => r_abs.unwrap_or_else(|| {
                form.reward(net.predict(absorbing_input(net.n_in()).view())[[0, 0]])
            }),
            RewardModel::Shaped { g, g_abs, .. } => {
                g_abs.unwrap_or_else(|| g.predict(absorbing_input(g.n_in()).view())[[0, 0]])
            }
        })
    }

    fn learner(&self) -> &'static str {
        match self.model {
            RewardModel::Discriminator { .. } => "gail",
            RewardModel::Shaped { .. } => "airl",
        }
    }

    /// Write the file (layout in the module doc) at `path`, atomically; `extra` metadata too.
    pub fn save(&self, path: &Path, extra: &[(&str, &str)]) -> Result<()> {
        let mut blobs = normalizer_blobs(&self.norm);
        let mut meta = Metadata::new();
        let form = match &self.model {
            RewardModel::Discriminator { net, form, r_abs } => {
                blobs.extend(mlp_blobs(net, "reward"));
                if let Some(r) = r_abs {
                    blobs.push(vector_blob("absorbing_reward", &[*r]));
                }
                form.name()
            }
            RewardModel::Shaped { g, h, g_abs } => {
                blobs.extend(mlp_blobs(g, "reward"));
                blobs.extend(mlp_blobs(h, "potential"));
                if let Some(r) = g_abs {
                    blobs.push(vector_blob("absorbing_reward", &[*r]));
                }
                "g"
            }
        };
        if self.absorbing {
            blobs.push(vector_blob("live_shift", &[self.live_shift]));
        }
        meta.insert("format".into(), "irl-reward/1".into());
        meta.insert("env".into(), self.env.clone());
        meta.insert("learner".into(), self.learner().into());
        meta.insert("reward_form".into(), form.into());
        meta.insert("absorbing".into(), self.absorbing.to_string());
        meta.insert("gamma".into(), format!("{:?}", self.gamma));
        meta.insert(
            "entropy_weight".into(),
            format!("{:?}", self.entropy_weight),
        );
        meta.insert("obs_dim".into(), self.norm.mean.len().to_string());
        match self.n_actions {
            Some(n) => meta.insert("n_actions".into(), n.to_string()),
            None => meta.insert("act_dim".into(), self.act_dim.to_string()),
        };
        for (k, v) in extra {
            meta.insert((*k).into(), (*v).into());
        }
        write_file(path, blobs, &meta)
    }

    /// Read a reward file. Every problem is an [`Error::Invalid`] naming the file and the key
    /// or tensor.
    pub fn load(path: &Path) -> Result<LearnedReward> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let p = path.display().to_string();
        let (st, meta) = open(&bytes, &p)?;
        let key = |k: &str| -> Result<&String> {
            meta.get(k)
                .ok_or_else(|| Error::invalid(format!("{p}: metadata key `{k}` missing (not a reward file of `irl learn gail|airl --reward-out`?)")))
        };
        if key("format")? != "irl-reward/1" {
            return Err(Error::invalid(format!(
                "{p}: metadata `format` is `{}`, expected `irl-reward/1`",
                key("format")?
            )));
        }
        let count = |k: &str| -> Result<usize> {
            key(k)?
                .parse::<usize>()
                .ok()
                .filter(|&n| n > 0)
                .ok_or_else(|| {
                    Error::invalid(format!(
                        "{p}: metadata `{k}` is `{}`, expected a positive integer",
                        meta[k]
                    ))
                })
        };
        let absorbing = match key("absorbing")?.as_str() {
            "true" => true,
            "false" => false,
            v => {
                return Err(Error::invalid(format!(
                    "{p}: metadata `absorbing` is `{v}`, expected `true` or `false`"
                )));
            }
        };
        let gamma: f64 = key("gamma")?
            .parse()
            .ok()
            .filter(|g: &f64| (0.0..1.0).contains(g) || (*g == 1.0 && !absorbing))
            .ok_or_else(|| {
                Error::invalid(format!(
                    "{p}: metadata `gamma` is `{}`, expected a discount in [0, 1)",
                    meta["gamma"]
                ))
            })?;
        let entropy_weight = match meta.get("entropy_weight") {
            None => 0.0,
            Some(v) => v
                .parse()
                .ok()
                .filter(|w: &f64| *w >= 0.0 && w.is_finite())
                .ok_or_else(|| {
                    Error::invalid(format!(
                        "{p}: metadata `entropy_weight` is `{v}`, expected a finite number ≥ 0"
                    ))
                })?,
        };
        let obs_dim = count("obs_dim")?;
        let (n_actions, act_dim) = if meta.contains_key("n_actions") {
            (Some(count("n_actions")?), 1)
        } else {
            (None, count("act_dim")?)
        };
        let norm = read_normalizer(&st, obs_dim, &p)?.ok_or_else(|| {
            Error::invalid(format!("{p}: missing tensors `obs_mean` / `obs_std`"))
        })?;
        let reward = read_mlp(&st, "reward", &p)?;
        let extra = usize::from(absorbing);
        let r_abs = absorbing_scalar(&st, "absorbing_reward", absorbing, &p)?;
        let live_shift = absorbing_scalar(&st, "live_shift", absorbing, &p)?.unwrap_or(0.0);
        let (model, width) = match key("learner")?.as_str() {
            "gail" => {
                let form: RewardForm = key("reward_form")?
                    .parse()
                    .map_err(|m| Error::invalid(format!("{p}: metadata `reward_form`: {m}")))?;
                let width = obs_dim + n_actions.unwrap_or(act_dim) + extra;
                (
                    RewardModel::Discriminator {
                        net: reward,
                        form,
                        r_abs,
                    },
                    width,
                )
            }
            "airl" => {
                let h = read_mlp(&st, "potential", &p)?;
                if h.n_in() != reward.n_in() {
                    return Err(Error::invalid(format!(
                        "{p}: tensor `potential.0.weight` has {} inputs, expected {} (those of `reward.0.weight`)",
                        h.n_in(),
                        reward.n_in()
                    )));
                }
                (
                    RewardModel::Shaped {
                        g: reward,
                        h,
                        g_abs: r_abs,
                    },
                    obs_dim + extra,
                )
            }
            v => {
                return Err(Error::invalid(format!(
                    "{p}: metadata `learner` is `{v}`, expected `gail` or `airl`"
                )));
            }
        };
        let net = match &model {
            RewardModel::Discriminator { net, .. } => net,
            RewardModel::Shaped { g, .. } => g,
        };
        if net.n_in() != width || net.n_out() != 1 {
            return Err(Error::invalid(format!(
                "{p}: tensor `reward.0.weight` has {} inputs and the last layer {} outputs, expected {width} inputs (obs_dim, action, absorbing indicator) and 1 output",
                net.n_in(),
                net.n_out()
            )));
        }
        Ok(LearnedReward {
            env: key("env")?.clone(),
            model,
            norm,
            n_actions,
            act_dim,
            absorbing,
            gamma,
            entropy_weight,
            live_shift,
        })
    }

    /// Check that the reward fits an environment's spaces (`irl train --reward` on another
    /// task): same observation width and action kind and width.
    pub fn check_fits(&self, env: &dyn irl_gym::Env, path: &Path) -> Result<()> {
        let p = path.display();
        let fits = self.norm.mean.len() == env.obs_dim()
            && match env.action_space() {
                irl_gym::Space::Discrete { n } => self.n_actions == Some(n),
                irl_gym::Space::Box { low, .. } => {
                    self.n_actions.is_none() && self.act_dim == low.len()
                }
            };
        if fits {
            Ok(())
        } else {
            Err(Error::invalid(format!(
                "{p}: a reward learned on {} (observations of width {}), which does not fit {}'s spaces",
                self.env,
                self.norm.mean.len(),
                env.id()
            )))
        }
    }
}

/// A learned reward as an RL reward source: the file's raw reward minus w·log π(a|s) of the
/// acting policy (`entropy_weight`, see the module doc), scaled by its running root mean
/// square and clipped (as during adversarial training); the absorbing state's reward minus
/// w·log π(s_a) ([`absorbing_log_prob`] of the rollout), scaled alike.
pub struct LearnedRewardSource {
    /// The learned reward.
    pub reward: LearnedReward,
    norm: RewardNorm,
    r_abs: Option<f64>,
    policy: Option<(Policy, Option<ObsNormalizer>)>,
}

impl LearnedRewardSource {
    /// A source of `reward` (scaled and clipped to ±10, not centred); with an `entropy_weight`
    /// it needs `set_policy` before each rollout.
    pub fn new(reward: LearnedReward) -> Self {
        LearnedRewardSource {
            reward,
            norm: RewardNorm::new(10.0, false),
            r_abs: None,
            policy: None,
        }
    }
}

impl RewardSource for LearnedRewardSource {
    fn rewards(&mut self, batch: &TransitionBatch<'_>, out: &mut [f64]) {
        // GAIL's discriminator saw executed actions (`clip_action_inputs`): clip the samples
        // to the acting policy's bounds.
        let executed = match (&self.reward.model, &self.policy) {
            (RewardModel::Discriminator { .. }, Some((policy, _))) => {
                let mut a = batch.acts.to_owned();
                policy.clip_actions(&mut a);
                Some(a)
            }
            _ => None,
        };
        let acts = executed.as_ref().map_or(batch.acts, |a| a.view());
        out.copy_from_slice(&self.reward.reward(batch.obs, acts));
        let w = self.reward.entropy_weight;
        let mut lp_abs = 0.0;
        if w > 0.0 {
            let (policy, inputs) = self
                .policy
                .as_ref()
                .expect("LearnedRewardSource: set_policy before each rollout");
            let lp = log_probs(policy, inputs.as_ref(), batch.obs, batch.acts);
            for (o, lp) in out.iter_mut().zip(&lp) {
                *o -= w * lp;
            }
            lp_abs = absorbing_log_prob(policy.space(), &lp);
        }
        let r_abs = self.reward.absorbing_reward().map(|r| r - w * lp_abs);
        self.r_abs = self.norm.finish(true, out, r_abs);
    }
    fn absorbing_reward(&self) -> Option<f64> {
        self.r_abs
    }
    fn set_policy(&mut self, policy: &Policy, inputs: Option<&ObsNormalizer>) {
        self.policy = Some((policy.clone(), inputs.cloned()));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::Init;
    use rand::SeedableRng;

    fn airl_reward(g_abs: Option<f64>) -> LearnedReward {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        LearnedReward {
            env: "CartPole-v1".into(),
            model: RewardModel::Shaped {
                g: Mlp::new(&[5, 4, 1], Init::Uniform, &mut rng),
                h: Mlp::new(&[5, 3, 1], Init::Uniform, &mut rng),
                g_abs,
            },
            norm: ObsNormalizer {
                mean: vec![0.1; 4],
                std: vec![2.0; 4],
            },
            n_actions: Some(2),
            act_dim: 1,
            absorbing: true,
            gamma: 0.99,
            entropy_weight: 0.5,
            live_shift: 0.0,
        }
    }

    /// Re-optimised, AIRL's g gets its soft problem's bonus: the source's rewards are
    /// g − w·log π(a|s) of the acting policy, and g(s_a) − w·log π(s_a) in s_a (0 for
    /// discrete actions, the batch's mean log π for continuous ones), then scaled as any
    /// learned reward; w = 0 is g.
    #[test]
    fn learned_reward_source_adds_the_entropy_bonus() {
        use crate::policy::ActionSpace;
        let obs = Array2::from_shape_fn((6, 4), |(i, j)| (i as f64 - 2.5) * 0.3 + j as f64 * 0.1);
        let zeros = [false; 6];
        let boxed = ActionSpace::Continuous {
            low: vec![-1.0],
            high: vec![1.0],
        };
        for space in [ActionSpace::Discrete(2), boxed] {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
            let policy = Policy::new(4, space.clone(), &[8], 0.0, &mut rng);
            let acts = Array2::from_shape_fn((6, 1), |(i, _)| (i % 2) as f64 * 0.5);
            let batch = TransitionBatch {
                obs: obs.view(),
                acts: acts.view(),
                next_obs: obs.view(),
                env_rewards: &[0.0; 6],
                terminated: &zeros,
                truncated: &zeros,
                episode_len: &[0; 6],
            };
            for w in [0.0, 0.5] {
                let mut r = airl_reward(Some(-1.0));
                r.entropy_weight = w;
                let lp = log_probs(&policy, None, obs.view(), acts.view());
                let mut want: Vec<f64> = r
                    .reward(obs.view(), acts.view())
                    .iter()
                    .zip(&lp)
                    .map(|(g, lp)| g - w * lp)
                    .collect();
                let lp_abs = match space {
                    ActionSpace::Discrete(_) => 0.0,
                    _ => lp.iter().sum::<f64>() / 6.0,
                };
                let abs = Some(-1.0 - w * lp_abs);
                let want_abs = RewardNorm::new(10.0, false).finish(true, &mut want, abs);
                let mut src = LearnedRewardSource::new(r);
                src.set_policy(&policy, None);
                let mut got = vec![0.0; 6];
                src.rewards(&batch, &mut got);
                assert_eq!(got, want, "{space:?}, w = {w}");
                assert_eq!(src.absorbing_reward(), want_abs, "{space:?}, w = {w}");
                if w > 0.0 {
                    assert!(lp.iter().all(|l| *l < 0.0));
                }
            }
        }
    }

    /// Re-optimised, GAIL's reward sees the actions executed: a sample past the acting
    /// policy's bound scores as the bound (the discriminator was trained on clipped actions).
    #[test]
    fn learned_gail_reward_source_clips_the_samples() {
        use crate::policy::ActionSpace;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let r = LearnedReward {
            env: "Pendulum-v1".into(),
            model: RewardModel::Discriminator {
                net: Mlp::new(&[5, 4, 1], Init::Uniform, &mut rng),
                form: RewardForm::NegLogD,
                r_abs: None,
            },
            norm: ObsNormalizer {
                mean: vec![0.0; 3],
                std: vec![1.0; 3],
            },
            n_actions: None,
            act_dim: 1,
            absorbing: true,
            gamma: 0.99,
            entropy_weight: 0.0,
            live_shift: 0.0,
        };
        let space = ActionSpace::Continuous {
            low: vec![-2.0],
            high: vec![2.0],
        };
        let policy = Policy::new(3, space, &[8], 0.0, &mut rng);
        let obs = Array2::from_shape_fn((4, 3), |(i, j)| 0.2 * i as f64 - 0.1 * j as f64);
        let sampled = Array2::from_shape_vec((4, 1), vec![-7.0, 0.5, 2.5, 3.0]).unwrap();
        let executed = Array2::from_shape_vec((4, 1), vec![-2.0, 0.5, 2.0, 2.0]).unwrap();
        let flags = [false; 4];
        let rewards = |acts: &Array2<f64>| {
            let batch = TransitionBatch {
                obs: obs.view(),
                acts: acts.view(),
                next_obs: obs.view(),
                env_rewards: &[0.0; 4],
                terminated: &flags,
                truncated: &flags,
                episode_len: &[0; 4],
            };
            let mut src = LearnedRewardSource::new(r.clone());
            src.set_policy(&policy, None);
            let mut out = vec![0.0; 4];
            src.rewards(&batch, &mut out);
            out
        };
        assert_eq!(rewards(&sampled), rewards(&executed));
        assert_ne!(
            r.reward(obs.view(), sampled.view()),
            r.reward(obs.view(), executed.view())
        );
    }

    /// AIRL's g(s_a) is written and read back as `absorbing_reward`; a file without it takes
    /// g's network at s_a's input; a wrong shape is refused with the tensor's name.
    #[test]
    fn airl_absorbing_reward_round_trips() {
        let dir = std::env::temp_dir().join(format!("irl-reward-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("r.safetensors");
        let r = airl_reward(Some(-3.25));
        r.save(&path, &[]).unwrap();
        let back = LearnedReward::load(&path).unwrap();
        assert_eq!(back.absorbing_reward(), Some(-3.25));
        assert_eq!(back.entropy_weight, 0.5);
        let obs = Array2::from_shape_fn((3, 4), |(i, j)| (i + j) as f64 * 0.1);
        let acts = Array2::zeros((3, 1));
        assert_eq!(
            back.reward(obs.view(), acts.view()),
            r.reward(obs.view(), acts.view())
        );

        let old = airl_reward(None);
        old.save(&path, &[]).unwrap();
        let RewardModel::Shaped { g, .. } = &old.model else {
            unreachable!()
        };
        let net = g.predict(absorbing_input(5).view())[[0, 0]];
        assert_eq!(
            LearnedReward::load(&path).unwrap().absorbing_reward(),
            Some(net)
        );

        let mut blobs = normalizer_blobs(&old.norm);
        if let RewardModel::Shaped { g, h, .. } = &old.model {
            blobs.extend(mlp_blobs(g, "reward"));
            blobs.extend(mlp_blobs(h, "potential"));
        }
        blobs.push(vector_blob("absorbing_reward", &[1.0, 2.0]));
        let mut meta = Metadata::new();
        for (k, v) in [
            ("format", "irl-reward/1"),
            ("env", "CartPole-v1"),
            ("learner", "airl"),
            ("reward_form", "g"),
            ("absorbing", "true"),
            ("gamma", "0.99"),
            ("obs_dim", "4"),
            ("n_actions", "2"),
        ] {
            meta.insert(k.into(), v.into());
        }
        write_file(&path, blobs.clone(), &meta).unwrap();
        let err = LearnedReward::load(&path).unwrap_err().to_string();
        assert!(err.contains("`absorbing_reward` has shape [2]"), "{err}");
        // `live_shift` likewise: one finite value.
        blobs.pop();
        blobs.push(vector_blob("live_shift", &[f64::NAN]));
        write_file(&path, blobs, &meta).unwrap();
        let err = LearnedReward::load(&path).unwrap_err().to_string();
        assert!(err.contains("`live_shift` entry 0"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The live states' shift c is written as `live_shift` and read back: AIRL's reward there
    /// is g + c, GAIL's the form of z − c; files without it have c = 0.
    #[test]
    fn live_shift_round_trips_and_shifts_the_live_reward() {
        let dir = std::env::temp_dir().join(format!("irl-shift-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("r.safetensors");
        let obs = Array2::from_shape_fn((3, 4), |(i, j)| (i + j) as f64 * 0.1);
        let acts = Array2::zeros((3, 1));
        let plain = airl_reward(Some(-1.0));
        let shifted = LearnedReward {
            live_shift: 0.75,
            ..plain.clone()
        };
        shifted.save(&path, &[]).unwrap();
        let back = LearnedReward::load(&path).unwrap();
        assert_eq!(back.live_shift, 0.75);
        for (a, b) in back
            .reward(obs.view(), acts.view())
            .iter()
            .zip(plain.reward(obs.view(), acts.view()))
        {
            assert!((a - (b + 0.75)).abs() < 1e-12);
        }
        assert_eq!(
            back.absorbing_reward(),
            Some(-1.0),
            "s_a's reward is not shifted"
        );
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let net = Mlp::new(&[7, 4, 1], Init::Uniform, &mut rng);
        let gail = |c: f64| LearnedReward {
            model: RewardModel::Discriminator {
                net: net.clone(),
                form: RewardForm::NegLogD,
                r_abs: Some(0.1),
            },
            live_shift: c,
            ..plain.clone()
        };
        let mut x = Array2::zeros((0, 0));
        state_action_inputs(&plain.norm, obs.view(), acts.view(), Some(2), true, &mut x);
        let z = net.predict(x.view());
        let got = gail(0.75).reward(obs.view(), acts.view());
        for (r, z) in got.iter().zip(z.column(0)) {
            assert!((r - RewardForm::NegLogD.reward(z - 0.75)).abs() < 1e-12);
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
