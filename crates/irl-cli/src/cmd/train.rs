//! `irl train ppo|trpo|sac|td3|dqn|soft-q --env ID --steps N --seed S --out P.safetensors`:
//! reinforcement learning on a simulator's true reward.
//!
//! Hyper-parameters: the per-environment defaults of `irl_deep::rl::config` and
//! `irl_deep::rl::sac` (tuned from rl-baselines3-zoo), then a TOML file (`--config`, keys of
//! `PpoConfig` / `TrpoConfig` / `SacConfig`), then
//! `--set key=value` flags (TOML values: `--set learning_rate=3e-4 --set hidden=[32,32]`).
//! `--show-config` prints the settings that would be used and exits.
//!
//! Output: the policy file (interfaces §5; metadata also records algo, seed, steps and the
//! settings), and one JSON line on stdout with the final training statistics.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use irl_deep::adversarial::reward_file::{LearnedReward, LearnedRewardSource};
use irl_deep::checkpoint::Checkpoint;
use irl_deep::rl::on_policy::train_with;
use irl_deep::rl::{
    ConstantReward, DqnConfig, EnvReward, OnPolicy, PpoConfig, RewardSource, SacConfig, Td3Config,
    Trained, TrpoConfig, sac::train_sac_with, train_dqn, train_td3,
};

use super::settings::merged;
use crate::ui::{Ui, bad_input};

/// The RL algorithm of `irl train`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Algo {
    /// Proximal policy optimisation (clipped surrogate, minibatch epochs).
    Ppo,
    /// Trust region policy optimisation (natural gradient, KL-bounded line search).
    Trpo,
    /// Soft actor-critic (off-policy, replay buffer; continuous actions).
    Sac,
    /// Twin delayed DDPG (off-policy, deterministic actor; continuous actions).
    Td3,
    /// Deep Q-network (off-policy, replay buffer, target network; discrete actions).
    Dqn,
    /// Soft Q-learning: the soft Bellman backup and a Boltzmann policy (discrete actions).
    SoftQ,
}

impl Algo {
    fn name(self) -> &'static str {
        match self {
            Algo::Ppo => "ppo",
            Algo::Trpo => "trpo",
            Algo::Sac => "sac",
            Algo::Td3 => "td3",
            Algo::Dqn => "dqn",
            Algo::SoftQ => "soft-q",
        }
    }
}

/// `irl train`'s flags.
#[derive(clap::Args)]
pub struct Args {
    /// The algorithm.
    #[arg(value_enum)]
    algo: Algo,
    /// Gymnasium id: CartPole-v1, Acrobot-v1, MountainCar-v0, MountainCarContinuous-v0,
    /// Pendulum-v1, seals' fixed-horizon seals/CartPole-v0, seals/MountainCar-v0, or (built
    /// with `--features mujoco`) Hopper-v5, HalfCheetah-v5, Walker2d-v5, Swimmer-v5, Ant-v5,
    /// Humanoid-v5, InvertedPendulum-v5, InvertedDoublePendulum-v5, Reacher-v5.
    #[arg(long)]
    env: String,
    /// Environment steps to train for (rounded up to whole rollouts; sac: to a step of every
    /// environment).
    #[arg(long, default_value_t = 100_000)]
    steps: u64,
    /// Seed of every random draw (networks, resets, actions, minibatches).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output policy file (.safetensors).
    #[arg(long, required_unless_present = "show_config")]
    out: Option<PathBuf>,
    /// TOML file of hyper-parameters overriding the environment's defaults.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override one hyper-parameter, `key=value` with a TOML value (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Print the effective hyper-parameters (TOML) and exit.
    #[arg(long)]
    show_config: bool,
    /// Train on this reward instead of the simulator's (still reported as the return): a
    /// learned reward file (`irl learn gail|airl --reward-out`) or `constant:C`.
    #[arg(long)]
    reward: Option<String>,
    /// With a learned reward file: the weight w of the entropy bonus, r − w·log π(a|s) per
    /// step (default: the file's `entropy_weight`, the soft problem the reward was learned
    /// for: AIRL's w, GAIL 0).
    #[arg(long)]
    reward_entropy: Option<f64>,
    /// Write the learning curve as CSV: per update env steps, episodes, mean return of the
    /// episodes finished, and the update's diagnostics.
    #[arg(long)]
    log: Option<PathBuf>,
    #[command(flatten)]
    checkpoint: super::CheckpointArgs,
}

/// The reward to train on: the simulator's, a constant, or a learned reward file.
pub fn reward_source(
    spec: Option<&str>,
    entropy: Option<f64>,
    env: &str,
) -> Result<Box<dyn RewardSource>> {
    let learned_only = || {
        bad_input(
            "--reward-entropy: applies only to a learned reward file (--reward R.safetensors)",
        )
    };
    let Some(spec) = spec else {
        return match entropy {
            Some(_) => Err(learned_only()),
            None => Ok(Box::new(EnvReward)),
        };
    };
    if let Some(c) = spec.strip_prefix("constant:") {
        let c: f64 = c
            .trim()
            .parse()
            .ok()
            .filter(|c: &f64| c.is_finite())
            .ok_or_else(|| {
                bad_input(format!(
                    "--reward {spec}: expected constant:C with C a finite number"
                ))
            })?;
        if entropy.is_some() {
            return Err(learned_only());
        }
        return Ok(Box::new(ConstantReward(c)));
    }
    let path = std::path::Path::new(spec);
    let mut learned = LearnedReward::load(path)?;
    if let Some(w) = entropy {
        if !(w >= 0.0 && w.is_finite()) {
            return Err(bad_input(format!(
                "--reward-entropy {w}: expected a finite number ≥ 0"
            )));
        }
        learned.entropy_weight = w;
    }
    let sim = irl_gym::make(env).map_err(|e| bad_input(e.to_string()))?;
    learned.check_fits(sim.as_ref(), path)?;
    Ok(Box::new(LearnedRewardSource::new(learned)))
}

/// The checkpoint, if any, with what else makes a training run for it: the reward it trains
/// on (a learned reward file by a hash of its bytes, so that a copy or a temporary file of
/// the same reward resumes) and the entropy weight. Without a checkpoint the file is not read.
pub fn checkpoint_made_by<'a>(
    checkpoint: Option<&'a Checkpoint>,
    spec: Option<&str>,
    entropy: Option<f64>,
) -> Result<Option<(&'a Checkpoint, String)>> {
    let Some(checkpoint) = checkpoint else {
        return Ok(None);
    };
    let reward = match spec {
        None => "env".to_string(),
        Some(s) if s.starts_with("constant:") => s.to_string(),
        Some(path) => {
            let bytes = std::fs::read(path).map_err(|e| bad_input(format!("{path}: {e}")))?;
            let words = bytes.chunks(8).map(|c| {
                let mut w = [0u8; 8];
                w[..c.len()].copy_from_slice(c);
                u64::from_le_bytes(w)
            });
            format!("file {:016x}", irl_deep::checkpoint::fingerprint(words))
        }
    };
    let made_by = format!("reward {reward}\nreward entropy {entropy:?}");
    Ok(Some((checkpoint, made_by)))
}

/// `irl train`: train the policy, write it to `--out` and print the statistics line
/// (with `--show-config`, print the settings instead).
pub fn run(args: Args, ui: &Ui) -> Result<()> {
    let env = args.env.as_str();
    irl_gym::check_id(env).map_err(|e| bad_input(format!("--env: {e}")))?;
    if args.steps == 0 {
        return Err(bad_input("--steps must be at least 1"));
    }
    let algo = args.algo.name();
    let (settings, validated) = match args.algo {
        Algo::Ppo => {
            let c: PpoConfig = merged(
                &PpoConfig::for_env(env),
                args.config.as_ref(),
                &args.set,
                algo,
            )?;
            (toml::to_string(&c)?, c.validate())
        }
        Algo::Trpo => {
            let c: TrpoConfig = merged(
                &TrpoConfig::for_env(env),
                args.config.as_ref(),
                &args.set,
                algo,
            )?;
            (toml::to_string(&c)?, c.validate())
        }
        Algo::Sac => {
            let c: SacConfig = merged(
                &SacConfig::for_env(env),
                args.config.as_ref(),
                &args.set,
                algo,
            )?;
            (toml::to_string(&c)?, c.validate())
        }
        Algo::Td3 => {
            let c: Td3Config = merged(
                &Td3Config::for_env(env),
                args.config.as_ref(),
                &args.set,
                algo,
            )?;
            (toml::to_string(&c)?, c.validate())
        }
        Algo::Dqn | Algo::SoftQ => {
            let defaults = if args.algo == Algo::Dqn {
                DqnConfig::for_env(env)
            } else {
                DqnConfig::soft_for_env(env)
            };
            let c: DqnConfig = merged(&defaults, args.config.as_ref(), &args.set, algo)?;
            let kind = match (args.algo, c.ent_coef) {
                (Algo::Dqn, Some(_)) => Err(
                    "`ent_coef` is soft-q's temperature; dqn has none (irl train soft-q)"
                        .to_string(),
                ),
                (Algo::SoftQ, None) => {
                    Err("`ent_coef` must be set: soft-q's temperature α".to_string())
                }
                _ => Ok(()),
            };
            (toml::to_string(&c)?, kind.and_then(|_| c.validate()))
        }
    };
    validated.map_err(|m| bad_input(format!("{algo} settings: {m}")))?;
    if args.show_config {
        print!("{settings}");
        return Ok(());
    }
    if matches!(args.algo, Algo::Sac | Algo::Td3 | Algo::Dqn | Algo::SoftQ) {
        // The off-policy learners' own entropy bonus (SAC's and soft Q's α) is the soft
        // problem's: a learned reward goes in without the file's w·log π term.
        if args.reward_entropy.is_some() {
            return Err(bad_input(format!(
                "--reward-entropy: not for {algo} (a learned reward goes in without its w·log π term; sac's and soft-q's temperature is `ent_coef`)"
            )));
        }
        let entropy = match args.reward.as_deref() {
            Some(s) if !s.starts_with("constant:") => Some(0.0),
            _ => None,
        };
        let mut reward = reward_source(args.reward.as_deref(), entropy, env)?;
        return run_off_policy(&args, &settings, reward.as_mut(), entropy, ui);
    }
    let mut reward = reward_source(args.reward.as_deref(), args.reward_entropy, env)?;
    let checkpoint = args.checkpoint.get()?;
    let checkpoint = checkpoint_made_by(
        checkpoint.as_ref(),
        args.reward.as_deref(),
        args.reward_entropy,
    )?;
    let out = args.out.expect("clap requires --out");
    let start = Instant::now();
    let bar = ui.bar(args.steps, &format!("train {algo}"));
    let algo_settings = match args.algo {
        Algo::Ppo => OnPolicy::Ppo(toml::from_str(&settings)?),
        Algo::Trpo => OnPolicy::Trpo(toml::from_str(&settings)?),
        Algo::Sac | Algo::Td3 | Algo::Dqn | Algo::SoftQ => {
            unreachable!("off-policy runs in run_off_policy")
        }
    };
    let trained: Trained = train_with(
        env,
        &algo_settings,
        args.steps,
        args.seed,
        reward.as_mut(),
        checkpoint.as_ref().map(|(c, m)| (*c, m.as_str())),
        &bar,
    )?;
    bar.finish();
    if let Some(path) = &args.log {
        let rows: Vec<String> = trained.log.iter().map(|r| r.csv()).collect();
        super::write_csv(path, irl_deep::rl::LogRow::HEADER, &rows)?;
    }
    let seed = args.seed.to_string();
    let steps = trained.steps.to_string();
    trained.policy.save(
        &out,
        env,
        &[
            ("algo", algo),
            ("seed", &seed),
            ("steps", &steps),
            ("config", &settings),
            ("reward", args.reward.as_deref().unwrap_or("env")),
        ],
    )?;
    let last100 = {
        let r = &trained.episode_returns;
        let tail = &r[r.len().saturating_sub(100)..];
        if tail.is_empty() {
            serde_json::Value::Null
        } else {
            serde_json::json!(tail.iter().sum::<f64>() / tail.len() as f64)
        }
    };
    let mut line = serde_json::json!({
        "algo": algo,
        "env": env,
        "reward": args.reward.as_deref().unwrap_or("env"),
        "steps": trained.steps,
        "episodes": trained.episode_returns.len(),
        "train_mean_return_last100": last100,
    });
    super::eval_fields(&mut line, &trained, &algo_settings, &out, env, args.seed)?;
    line["seconds"] = serde_json::json!((start.elapsed().as_secs_f64() * 100.0).round() / 100.0);
    line["out"] = serde_json::json!(out.display().to_string());
    println!("{line}");
    Ok(())
}

/// `irl train sac|td3|dqn|soft-q`: the off-policy loop, its policy file and its result line.
fn run_off_policy(
    args: &Args,
    settings: &str,
    reward: &mut dyn RewardSource,
    entropy: Option<f64>,
    ui: &Ui,
) -> Result<()> {
    let env = args.env.as_str();
    let algo = args.algo.name();
    let checkpoint = args.checkpoint.get()?;
    let checkpoint = checkpoint_made_by(checkpoint.as_ref(), args.reward.as_deref(), entropy)?;
    let ck = checkpoint.as_ref().map(|(c, m)| (*c, m.as_str()));
    let out = args.out.clone().expect("clap requires --out");
    let start = Instant::now();
    let bar = ui.bar(args.steps, &format!("train {algo}"));
    let (steps, seed) = (args.steps, args.seed);
    // What every learner gives: policy, log, header, returns, steps, gradient steps, best,
    // evaluation episodes, and its own fields of the result line and the file's metadata.
    let (policy, log, header, returns, done, grads, best, episodes, extra) = match args.algo {
        Algo::Sac => {
            let cfg: SacConfig = toml::from_str(settings)?;
            let t = train_sac_with(env.into(), &cfg, steps, seed, reward, ck, &bar)?;
            let extra = vec![("ent_coef", t.ent_coef)];
            let ep = (cfg.evaluations > 0).then_some(cfg.eval_episodes);
            let h = irl_deep::rl::sac::LOG_HEADER;
            (
                t.policy,
                t.log,
                h,
                t.episode_returns,
                t.steps,
                t.gradient_steps,
                t.best,
                ep,
                extra,
            )
        }
        Algo::Td3 => {
            let cfg: Td3Config = toml::from_str(settings)?;
            let t = train_td3(env.into(), &cfg, steps, seed, reward, ck, &bar)?;
            let ep = (cfg.evaluations > 0).then_some(cfg.eval_episodes);
            let h = irl_deep::rl::td3::LOG_HEADER;
            (
                t.policy,
                t.log,
                h,
                t.episode_returns,
                t.steps,
                t.gradient_steps,
                t.best,
                ep,
                vec![],
            )
        }
        _ => {
            let cfg: DqnConfig = toml::from_str(settings)?;
            let t = train_dqn(env.into(), &cfg, steps, seed, reward, ck, &bar)?;
            let extra = cfg.ent_coef.map(|a| ("ent_coef", a)).into_iter().collect();
            let ep = (cfg.evaluations > 0).then_some(cfg.eval_episodes);
            let h = irl_deep::rl::dqn::LOG_HEADER;
            (
                t.policy,
                t.log,
                h,
                t.episode_returns,
                t.steps,
                t.gradient_steps,
                t.best,
                ep,
                extra,
            )
        }
    };
    bar.finish();
    if let Some(path) = &args.log {
        let rows: Vec<String> = log.iter().map(|r| r.csv()).collect();
        super::write_csv(path, header, &rows)?;
    }
    let seed_s = seed.to_string();
    let steps_s = done.to_string();
    let extra_s: Vec<(&str, String)> = extra.iter().map(|(k, v)| (*k, format!("{v:?}"))).collect();
    let mut meta: Vec<(&str, &str)> = vec![
        ("algo", algo),
        ("seed", &seed_s),
        ("steps", &steps_s),
        ("config", settings),
        ("reward", args.reward.as_deref().unwrap_or("env")),
    ];
    meta.extend(extra_s.iter().map(|(k, v)| (*k, v.as_str())));
    policy.save(&out, env, &meta)?;
    let tail = &returns[returns.len().saturating_sub(100)..];
    let last100 = (!tail.is_empty()).then(|| tail.iter().sum::<f64>() / tail.len() as f64);
    let mut line = serde_json::json!({
        "algo": algo,
        "env": env,
        "reward": args.reward.as_deref().unwrap_or("env"),
        "steps": done,
        "gradient_steps": grads,
        "episodes": returns.len(),
        "train_mean_return_last100": last100,
    });
    for (k, v) in &extra {
        line[*k] = serde_json::json!(v);
    }
    let last = log.iter().rev().find_map(|r| r.eval);
    super::eval_fields_of(&mut line, episodes, last, best, &out, env, seed)?;
    line["seconds"] = serde_json::json!((start.elapsed().as_secs_f64() * 100.0).round() / 100.0);
    line["out"] = serde_json::json!(out.display().to_string());
    println!("{line}");
    Ok(())
}
