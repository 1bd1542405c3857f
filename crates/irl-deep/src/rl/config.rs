//! Hyper-parameters of PPO and TRPO: one struct each with the papers' / Stable-Baselines3's
//! defaults, and per-environment defaults tuned from rl-baselines3-zoo so that
//! `irl train ALGO --env ID --steps N --seed S` with nothing else learns the classic-control
//! tasks. Both deserialize from TOML (partial tables override the defaults).

use serde::{Deserialize, Serialize};

/// The initial log σ of PPO's and TRPO's Gaussian policy (and so GAIL's / AIRL's generator)
/// on a MuJoCo task: −1 on Ant-v5, 0 elsewhere. −1: with σ = 1 on Ant's eight joints PPO never
/// learned to walk and GAIL's learner fell (docs/design/defaults.md).
fn mujoco_log_std_init(id: &str) -> f64 {
    if id == "Ant-v5" { -1.0 } else { 0.0 }
}

/// The evaluation settings of either optimiser: episodes to run when evaluating, and a best
/// policy only where there are evaluations.
fn check_eval(evaluations: usize, episodes: usize, keep_best: bool) -> Result<(), String> {
    if evaluations > 0 && episodes == 0 {
        return Err("`eval_episodes` must be at least 1 when `evaluations` is".into());
    }
    if keep_best && evaluations == 0 {
        return Err("`keep_best` needs `evaluations` of at least 1".into());
    }
    Ok(())
}

/// PPO (Schulman et al. 2017) as in CleanRL / SB3.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PpoConfig {
    /// Parallel environments.
    pub n_envs: usize,
    /// Steps per environment per rollout (the batch is n_envs·n_steps).
    pub n_steps: usize,
    /// Minibatch size of the gradient steps.
    pub batch_size: usize,
    /// Passes over each batch.
    pub n_epochs: usize,
    /// Adam's learning rate (policy and value).
    pub learning_rate: f64,
    /// Anneal the learning rate linearly to 0.
    pub anneal_lr: bool,
    /// Adam's ε (SB3 / CleanRL: 1e-5).
    pub adam_eps: f64,
    /// Discount γ.
    pub gamma: f64,
    /// GAE's λ.
    pub gae_lambda: f64,
    /// The ratio clipping range ε.
    pub clip_range: f64,
    /// Anneal the clipping range linearly to 0.
    pub anneal_clip: bool,
    /// Clip the value function's change around its old prediction (PPO2), if set.
    pub clip_range_vf: Option<f64>,
    /// Weight of the entropy bonus.
    pub ent_coef: f64,
    /// Weight of the value loss.
    pub vf_coef: f64,
    /// Clip the gradient's global norm (policy and value together).
    pub max_grad_norm: f64,
    /// Normalise advantages per minibatch.
    pub normalize_advantage: bool,
    /// Normalise observations with running statistics (frozen into the saved policy).
    pub norm_obs: bool,
    /// Scale rewards by the running std of the discounted return.
    pub norm_reward: bool,
    /// Stop the epochs of an update early once the approximate KL exceeds this, if set.
    pub target_kl: Option<f64>,
    /// Hidden layer widths of the policy and of the value network.
    pub hidden: Vec<usize>,
    /// Initial log standard deviation of a Gaussian policy.
    pub log_std_init: f64,
    /// Evaluations of the current policy over the run, evenly spaced, the last after the last
    /// update (deterministic episodes on their own seeds, as SB3's `EvalCallback`; 0: none;
    /// only on the built-in simulators).
    pub evaluations: usize,
    /// Episodes per evaluation.
    pub eval_episodes: usize,
    /// Return the best-evaluated policy instead of the last one.
    pub keep_best: bool,
}

impl Default for PpoConfig {
    /// SB3's `PPO` defaults.
    fn default() -> Self {
        PpoConfig {
            n_envs: 1,
            n_steps: 2048,
            batch_size: 64,
            n_epochs: 10,
            learning_rate: 3e-4,
            anneal_lr: false,
            adam_eps: 1e-5,
            gamma: 0.99,
            gae_lambda: 0.95,
            clip_range: 0.2,
            anneal_clip: false,
            clip_range_vf: None,
            ent_coef: 0.0,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            normalize_advantage: true,
            norm_obs: false,
            norm_reward: false,
            target_kl: None,
            hidden: vec![64, 64],
            log_std_init: 0.0,
            evaluations: 20,
            eval_episodes: 10,
            keep_best: false,
        }
    }
}

impl PpoConfig {
    /// Defaults for a Gymnasium id (rl-baselines3-zoo's `ppo.yml`, adapted where noted).
    pub fn for_env(id: &str) -> Self {
        let d = PpoConfig::default();
        match tuned_as(id) {
            "CartPole-v1" => PpoConfig {
                n_envs: 8,
                n_steps: 32,
                batch_size: 256,
                n_epochs: 20,
                gamma: 0.98,
                gae_lambda: 0.8,
                learning_rate: 1e-3,
                anneal_lr: true,
                clip_range: 0.2,
                anneal_clip: true,
                ..d
            },
            "Acrobot-v1" => PpoConfig {
                n_envs: 16,
                n_steps: 256,
                n_epochs: 4,
                gamma: 0.99,
                gae_lambda: 0.94,
                norm_obs: true,
                ..d
            },
            "MountainCar-v0" => PpoConfig {
                n_envs: 16,
                n_steps: 16,
                n_epochs: 4,
                gamma: 0.99,
                gae_lambda: 0.98,
                norm_obs: true,
                // Not in the zoo: scaling the −1-per-step reward makes 1M-step runs reach the
                // goal reliably (docs/design/defaults.md).
                norm_reward: true,
                ..d
            },
            "Pendulum-v1" => PpoConfig {
                n_envs: 4,
                n_steps: 1024,
                n_epochs: 10,
                gamma: 0.9,
                gae_lambda: 0.95,
                learning_rate: 1e-3,
                clip_range: 0.2,
                norm_reward: true,
                ..d
            },
            "MountainCarContinuous-v0" => PpoConfig {
                n_envs: 1,
                n_steps: 8,
                batch_size: 256,
                n_epochs: 10,
                gamma: 0.9999,
                gae_lambda: 0.9,
                learning_rate: 7.77e-5,
                clip_range: 0.1,
                ent_coef: 0.00429,
                vf_coef: 0.19,
                max_grad_norm: 5.0,
                norm_obs: true,
                norm_reward: true,
                log_std_init: -3.29,
                ..d
            },
            // MuJoCo locomotion: CleanRL's `ppo_continuous_action` (its MuJoCo benchmark's
            // settings), which is the zoo's `mujoco-defaults` (SB3's defaults with
            // VecNormalize) plus a linearly annealed learning rate; Swimmer's γ is the zoo's.
            // The zoo's tuned Hopper/HalfCheetah/Walker2d entries use 256×256 ReLU networks
            // and 4–8× as many gradient steps, too slow for the 15-minute-on-2-cores target.
            "Hopper-v5" | "HalfCheetah-v5" | "Walker2d-v5" | "Swimmer-v5" | "Ant-v5" => PpoConfig {
                n_envs: 1,
                n_steps: 2048,
                batch_size: 64,
                n_epochs: 10,
                learning_rate: 3e-4,
                anneal_lr: true,
                gamma: if id == "Swimmer-v5" { 0.9999 } else { 0.99 },
                gae_lambda: 0.95,
                clip_range: 0.2,
                norm_obs: true,
                norm_reward: true,
                log_std_init: mujoco_log_std_init(id),
                ..d
            },
            _ => d,
        }
    }

    /// Check the settings; an error names the first bad field.
    pub fn validate(&self) -> Result<(), String> {
        let pos = [
            ("n_envs", self.n_envs),
            ("n_steps", self.n_steps),
            ("batch_size", self.batch_size),
            ("n_epochs", self.n_epochs),
        ];
        for (k, v) in pos {
            if v == 0 {
                return Err(format!("`{k}` must be at least 1"));
            }
        }
        check_common(
            self.learning_rate,
            self.gamma,
            self.gae_lambda,
            &self.hidden,
        )?;
        check_eval(self.evaluations, self.eval_episodes, self.keep_best)?;
        if !(self.clip_range > 0.0 && self.clip_range.is_finite()) {
            return Err(format!(
                "`clip_range` must be positive, got {}",
                self.clip_range
            ));
        }
        if let Some(c) = self.clip_range_vf
            && !(c > 0.0 && c.is_finite())
        {
            return Err(format!("`clip_range_vf` must be positive, got {c}"));
        }
        for (k, v) in [("ent_coef", self.ent_coef), ("vf_coef", self.vf_coef)] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(format!("`{k}` must be a non-negative number, got {v}"));
            }
        }
        if !(self.max_grad_norm > 0.0) {
            return Err(format!(
                "`max_grad_norm` must be positive, got {}",
                self.max_grad_norm
            ));
        }
        if !(self.adam_eps > 0.0 && self.adam_eps.is_finite()) {
            return Err(format!(
                "`adam_eps` must be positive, got {}",
                self.adam_eps
            ));
        }
        if !self.log_std_init.is_finite() {
            return Err("`log_std_init` must be finite".into());
        }
        Ok(())
    }
}

/// TRPO (Schulman et al. 2015) as in sb3-contrib, with GAE and an Adam-fitted value function.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrpoConfig {
    /// Parallel environments.
    pub n_envs: usize,
    /// Steps per environment per rollout.
    pub n_steps: usize,
    /// Minibatch size of the value-function fit.
    pub batch_size: usize,
    /// Adam epochs over the batch for the value function.
    pub n_critic_updates: usize,
    /// Adam's learning rate for the value function.
    pub learning_rate: f64,
    /// Discount γ.
    pub gamma: f64,
    /// GAE's λ.
    pub gae_lambda: f64,
    /// Trust-region size δ: the mean KL a step may reach.
    pub max_kl: f64,
    /// Conjugate-gradient iterations.
    pub cg_max_steps: usize,
    /// Damping added to the Fisher matrix: (F + damping·I) x = g.
    pub cg_damping: f64,
    /// Line-search shrink factor of the step per trial.
    pub line_search_shrinking_factor: f64,
    /// Line-search trials at most.
    pub line_search_max_iter: usize,
    /// Weight of the entropy bonus in the surrogate (the entropy-regularised policy gradient).
    pub ent_coef: f64,
    /// Normalise advantages over the batch.
    pub normalize_advantage: bool,
    /// Normalise observations with running statistics (frozen into the saved policy).
    pub norm_obs: bool,
    /// Scale rewards by the running std of the discounted return.
    pub norm_reward: bool,
    /// Hidden layer widths of the policy and of the value network.
    pub hidden: Vec<usize>,
    /// Initial log standard deviation of a Gaussian policy.
    pub log_std_init: f64,
    /// Evaluations of the current policy over the run, evenly spaced, the last after the last
    /// update (deterministic episodes on their own seeds, as SB3's `EvalCallback`; 0: none;
    /// only on the built-in simulators).
    pub evaluations: usize,
    /// Episodes per evaluation.
    pub eval_episodes: usize,
    /// Return the best-evaluated policy instead of the last one.
    pub keep_best: bool,
}

impl Default for TrpoConfig {
    /// sb3-contrib's `TRPO` defaults.
    fn default() -> Self {
        TrpoConfig {
            n_envs: 1,
            n_steps: 2048,
            batch_size: 128,
            n_critic_updates: 10,
            learning_rate: 1e-3,
            gamma: 0.99,
            gae_lambda: 0.95,
            max_kl: 0.01,
            cg_max_steps: 15,
            cg_damping: 0.1,
            line_search_shrinking_factor: 0.8,
            line_search_max_iter: 10,
            ent_coef: 0.0,
            normalize_advantage: true,
            norm_obs: false,
            norm_reward: false,
            hidden: vec![64, 64],
            log_std_init: 0.0,
            evaluations: 20,
            eval_episodes: 10,
            keep_best: false,
        }
    }
}

impl TrpoConfig {
    /// Defaults for a Gymnasium id (rl-baselines3-zoo's `trpo.yml`, adapted where noted).
    pub fn for_env(id: &str) -> Self {
        let d = TrpoConfig::default();
        match tuned_as(id) {
            "CartPole-v1" => TrpoConfig {
                n_envs: 2,
                n_steps: 512,
                cg_damping: 1e-3,
                gamma: 0.99,
                // Not the zoo's batch 512, λ 0.98, 20 critic epochs and δ 0.01, which reached
                // 500 on some seeds only: a better-fitted critic and a larger trust region
                // (docs/design/defaults.md).
                batch_size: 128,
                gae_lambda: 0.95,
                n_critic_updates: 30,
                max_kl: 0.02,
                ..d
            },
            "Acrobot-v1" => TrpoConfig {
                n_envs: 2,
                n_steps: 1024,
                batch_size: 128,
                norm_obs: true,
                ..d
            },
            "MountainCar-v0" => TrpoConfig {
                n_envs: 2,
                n_steps: 1024,
                norm_obs: true,
                norm_reward: true,
                ..d
            },
            "Pendulum-v1" => TrpoConfig {
                n_envs: 2,
                n_steps: 1024,
                gamma: 0.9,
                gae_lambda: 0.95,
                learning_rate: 1e-3,
                norm_reward: true,
                ..d
            },
            "MountainCarContinuous-v0" => TrpoConfig {
                n_envs: 2,
                n_steps: 1024,
                norm_obs: true,
                norm_reward: true,
                ..d
            },
            // MuJoCo locomotion: the zoo's `mujoco-defaults` of `trpo.yml`.
            "Hopper-v5" | "HalfCheetah-v5" | "Walker2d-v5" | "Swimmer-v5" | "Ant-v5" => {
                TrpoConfig {
                    n_envs: 2,
                    n_steps: 1024,
                    batch_size: 128,
                    gamma: if id == "Swimmer-v5" { 0.9999 } else { 0.99 },
                    gae_lambda: 0.95,
                    cg_max_steps: 25,
                    cg_damping: 0.1,
                    n_critic_updates: 20,
                    learning_rate: 1e-3,
                    norm_obs: true,
                    norm_reward: true,
                    log_std_init: mujoco_log_std_init(id),
                    ..d
                }
            }
            _ => d,
        }
    }

    /// Check the settings; an error names the first bad field.
    pub fn validate(&self) -> Result<(), String> {
        let pos = [
            ("n_envs", self.n_envs),
            ("n_steps", self.n_steps),
            ("batch_size", self.batch_size),
            ("cg_max_steps", self.cg_max_steps),
            ("line_search_max_iter", self.line_search_max_iter),
        ];
        for (k, v) in pos {
            if v == 0 {
                return Err(format!("`{k}` must be at least 1"));
            }
        }
        check_common(
            self.learning_rate,
            self.gamma,
            self.gae_lambda,
            &self.hidden,
        )?;
        check_eval(self.evaluations, self.eval_episodes, self.keep_best)?;
        if !(self.max_kl > 0.0 && self.max_kl.is_finite()) {
            return Err(format!("`max_kl` must be positive, got {}", self.max_kl));
        }
        if !(self.cg_damping >= 0.0 && self.cg_damping.is_finite()) {
            return Err(format!(
                "`cg_damping` must be non-negative, got {}",
                self.cg_damping
            ));
        }
        let s = self.line_search_shrinking_factor;
        if !(s > 0.0 && s < 1.0) {
            return Err(format!(
                "`line_search_shrinking_factor` must be in (0, 1), got {s}"
            ));
        }
        if !(self.ent_coef >= 0.0 && self.ent_coef.is_finite()) {
            return Err(format!(
                "`ent_coef` must be non-negative, got {}",
                self.ent_coef
            ));
        }
        if !self.log_std_init.is_finite() {
            return Err("`log_std_init` must be finite".into());
        }
        Ok(())
    }
}

/// The task whose tuned settings an id uses: seals' fixed-horizon variants share the dynamics
/// (and so the settings) of the Gymnasium task they vary.
fn tuned_as(id: &str) -> &str {
    match id {
        "seals/CartPole-v0" => "CartPole-v1",
        "seals/MountainCar-v0" => "MountainCar-v0",
        _ => id,
    }
}

fn check_common(lr: f64, gamma: f64, lambda: f64, hidden: &[usize]) -> Result<(), String> {
    if !(lr > 0.0 && lr.is_finite()) {
        return Err(format!("`learning_rate` must be positive, got {lr}"));
    }
    if !(0.0..=1.0).contains(&gamma) {
        return Err(format!("`gamma` must be in [0, 1], got {gamma}"));
    }
    if !(0.0..=1.0).contains(&lambda) {
        return Err(format!("`gae_lambda` must be in [0, 1], got {lambda}"));
    }
    if hidden.contains(&0) {
        return Err("`hidden` widths must be at least 1".into());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_env_default_is_valid() {
        for id in irl_gym::CLASSIC_IDS.iter().chain(&irl_gym::MUJOCO_IDS) {
            PpoConfig::for_env(id).validate().unwrap();
            TrpoConfig::for_env(id).validate().unwrap();
        }
        let bad = PpoConfig {
            gamma: 1.5,
            ..PpoConfig::default()
        };
        assert!(bad.validate().unwrap_err().contains("gamma"));
        let bad = TrpoConfig {
            line_search_shrinking_factor: 1.0,
            ..TrpoConfig::default()
        };
        assert!(bad.validate().unwrap_err().contains("shrinking"));
    }
}
