//! `irl learn gail|airl|bc --env ID --demos D.npz --steps N --seed S --out P.safetensors`:
//! a policy from demonstrations on a simulator (bc: `--epochs` instead of `--steps`).
//!
//! The demonstrations (interfaces §3: `irl rollout`'s files or imitation's npz) are checked
//! against the environment's spaces first (observation width, action kind / range): a
//! mismatch exits 2 with one line. Output: the policy file (§5; metadata also records algo,
//! seed, steps or epochs and the settings) and one JSON line on stdout with the training
//! statistics.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use irl::demos::Trajectories;
use irl_deep::adversarial::airl::{AirlConfig, train_airl};
use irl_deep::adversarial::bc::{BcConfig, train_bc};
use irl_deep::adversarial::gail::{GailConfig, train_gail};
use irl_deep::adversarial::{Generator, RewardForm, expert_data};
use irl_deep::rl::Trained;
use irl_deep::rl::rollout::action_space_of;

use crate::ui::{Ui, bad_input};

/// Imitation on a simulator.
#[derive(Clone, Copy, Debug)]
pub enum Algo {
    Gail,
    Airl,
    Bc,
}

impl Algo {
    fn name(self) -> &'static str {
        match self {
            Algo::Gail => "gail",
            Algo::Airl => "airl",
            Algo::Bc => "bc",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum GenAlgo {
    /// Trust region policy optimisation (Ho & Ermon's generator).
    Trpo,
    /// Proximal policy optimisation (imitation's default generator).
    Ppo,
}

#[derive(clap::Args)]
pub struct Args {
    /// Gymnasium id: CartPole-v1, Acrobot-v1, MountainCar-v0, MountainCarContinuous-v0,
    /// Pendulum-v1, or seals' fixed-horizon seals/CartPole-v0, seals/MountainCar-v0.
    #[arg(long)]
    env: String,
    /// Demonstrations (.npz, imitation's layout: obs, acts, indices, terminal).
    #[arg(long)]
    demos: PathBuf,
    /// Environment steps of the generator (gail, airl; rounded up to whole rollouts).
    #[arg(long, default_value_t = 300_000)]
    steps: u64,
    /// Passes over the demonstrations (bc).
    #[arg(long, default_value_t = 10)]
    epochs: usize,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output policy file (.safetensors).
    #[arg(long)]
    out: PathBuf,
    /// Also write the learned reward (gail: the discriminator with its reward form; airl: g
    /// and h) as a reward file (.safetensors) for `irl train --reward`.
    #[arg(long)]
    reward_out: Option<PathBuf>,
    /// The generator's policy optimiser (gail, airl), with its per-environment defaults.
    #[arg(long, value_enum, default_value_t = GenAlgo::Trpo)]
    generator: GenAlgo,
    /// Entropy bonus of the generator (default: the generator's per-environment setting).
    #[arg(long)]
    ent_coef: Option<f64>,
    /// Discriminator minibatch steps per round (gail, airl).
    #[arg(long, default_value_t = 4)]
    disc_updates: usize,
    /// Teacher (and learner) samples per discriminator step (gail, airl).
    #[arg(long, default_value_t = 1024)]
    demo_batch_size: usize,
    /// Adam's learning rate of the discriminator (gail, airl).
    #[arg(long, default_value_t = 1e-3)]
    disc_lr: f64,
    /// L2 weight decay of GAIL's discriminator.
    #[arg(long, default_value_t = 0.0)]
    disc_weight_decay: f64,
    /// Use the raw discriminator reward (clipped) instead of standardising it.
    #[arg(long)]
    no_reward_norm: bool,
    /// Also subtract the reward's running mean when standardising it (imitation's way; by
    /// default it is only scaled by its root mean square).
    #[arg(long)]
    center_reward: bool,
    /// The generator's reward from D = p(learner | s, a): `-log-d` (the lecture's, ≥ 0),
    /// `log-1-d` (≤ 0) or `logit` (log(1 − D) − log D). Default: gail -log-d, airl logit.
    #[arg(long, value_parser = parse_form)]
    reward_form: Option<RewardForm>,
    /// Let a terminal step have no future, as in the simulator, instead of going on in an
    /// absorbing state whose reward the discriminator learns (gail, airl). Without absorbing
    /// states the reward's fixed sign decides whether ending episodes early pays.
    #[arg(long)]
    no_absorbing: bool,
    /// Minibatch size (bc).
    #[arg(long, default_value_t = 32)]
    batch_size: usize,
    /// Adam's learning rate (bc).
    #[arg(long, default_value_t = 1e-3)]
    lr: f64,
    /// Entropy bonus weight (bc).
    #[arg(long, default_value_t = 1e-3)]
    ent_weight: f64,
    /// L2 penalty weight (bc).
    #[arg(long, default_value_t = 0.0)]
    l2_weight: f64,
    /// Hidden widths of the policy (bc), comma-separated.
    #[arg(long, default_value = "32,32")]
    hidden: String,
}

fn parse_form(s: &str) -> std::result::Result<RewardForm, String> {
    s.parse()
}

fn generator(args: &Args) -> Generator {
    use irl_deep::rl::{PpoConfig, TrpoConfig};
    match args.generator {
        GenAlgo::Trpo => {
            let mut c = TrpoConfig::for_env(&args.env);
            if let Some(e) = args.ent_coef {
                c.ent_coef = e;
            }
            Generator::Trpo(c)
        }
        GenAlgo::Ppo => {
            let mut c = PpoConfig::for_env(&args.env);
            if let Some(e) = args.ent_coef {
                c.ent_coef = e;
            }
            Generator::Ppo(c)
        }
    }
}

fn mean_last(r: &[f64], k: usize) -> serde_json::Value {
    let tail = &r[r.len().saturating_sub(k)..];
    if tail.is_empty() {
        serde_json::Value::Null
    } else {
        serde_json::json!(tail.iter().sum::<f64>() / tail.len() as f64)
    }
}

pub fn run(algo: Algo, args: Args, ui: &Ui) -> Result<()> {
    let env_id = args.env.as_str();
    if !irl_gym::ENV_IDS.contains(&env_id) {
        return Err(bad_input(format!(
            "--env {env_id}: unknown environment (known: {})",
            irl_gym::ENV_IDS.join(", ")
        )));
    }
    if !matches!(algo, Algo::Bc) && args.steps == 0 {
        return Err(bad_input("--steps must be at least 1"));
    }
    if matches!(algo, Algo::Bc) && args.epochs == 0 {
        return Err(bad_input("--epochs must be at least 1"));
    }
    if args.disc_updates == 0 || args.demo_batch_size == 0 {
        return Err(bad_input(
            "--disc-updates and --demo-batch-size must be at least 1",
        ));
    }
    if let Some(e) = args.ent_coef
        && !e.is_finite()
    {
        return Err(bad_input("--ent-coef must be finite"));
    }
    let env = irl_gym::make(env_id).map_err(|e| bad_input(e.to_string()))?;
    let demos = Trajectories::read(&args.demos)?;
    let expert = expert_data(&demos, env.as_ref())?;
    let name = algo.name();
    let demo_return = demos
        .rewards()
        .map(|r| r.iter().sum::<f64>() / expert.n_traj as f64)
        .unwrap_or(f64::NAN);
    let seed = args.seed.to_string();
    let start = Instant::now();
    let mut line = serde_json::json!({
        "algo": name,
        "env": env_id,
        "demo_trajectories": expert.n_traj,
        "demo_transitions": expert.len(),
        "demo_mean_return": demo_return.is_finite().then_some(demo_return),
    });
    if args.reward_out.is_some() && matches!(algo, Algo::Bc) {
        return Err(bad_input(
            "--reward-out: bc learns no reward (gail and airl do)",
        ));
    }
    let mut learned = None;
    let (policy, extra): (_, Vec<(String, String)>) = match algo {
        Algo::Bc => {
            let hidden: Vec<usize> = args
                .hidden
                .split(',')
                .map(|s| s.trim().parse::<usize>())
                .collect::<std::result::Result<_, _>>()
                .map_err(|_| {
                    bad_input(format!(
                        "--hidden {}: expected comma-separated positive widths",
                        args.hidden
                    ))
                })?;
            let cfg = BcConfig {
                batch_size: args.batch_size,
                epochs: args.epochs,
                learning_rate: args.lr,
                ent_weight: args.ent_weight,
                l2_weight: args.l2_weight,
                hidden,
                ..BcConfig::default()
            };
            cfg.validate()
                .map_err(|m| bad_input(format!("bc settings: {m}")))?;
            let bar = ui.bar(0, "learn bc");
            let fit = train_bc(
                &expert,
                action_space_of(&env.action_space()),
                &cfg,
                args.seed,
                &bar,
            )?;
            bar.finish();
            let last = fit.epochs.last().copied();
            line["epochs"] = serde_json::json!(args.epochs);
            line["updates"] = serde_json::json!(fit.updates);
            line["final_loss"] = serde_json::json!(last.map(|e| e.loss));
            line["final_neglogp"] = serde_json::json!(last.map(|e| e.neglogp));
            let settings = format!("{cfg:?}");
            (
                fit.policy,
                vec![
                    ("epochs".into(), args.epochs.to_string()),
                    ("config".into(), settings),
                ],
            )
        }
        Algo::Gail | Algo::Airl => {
            let gen_cfg = generator(&args);
            let bar = ui.bar(args.steps, &format!("learn {name}"));
            let (trained, disc, settings): (Trained, (f64, f64), String) = if let Algo::Gail = algo
            {
                let cfg = GailConfig {
                    generator: gen_cfg,
                    n_disc_updates_per_round: args.disc_updates,
                    demo_batch_size: args.demo_batch_size,
                    disc_lr: args.disc_lr,
                    disc_weight_decay: args.disc_weight_decay,
                    normalize_reward: !args.no_reward_norm,
                    center_reward: args.center_reward,
                    absorbing: !args.no_absorbing,
                    ..GailConfig::trpo(env_id)
                };
                let cfg = GailConfig {
                    reward_form: args.reward_form.unwrap_or(cfg.reward_form),
                    ..cfg
                };
                cfg.validate()
                    .map_err(|m| bad_input(format!("gail settings: {m}")))?;
                let fit = train_gail(env_id, &expert, &cfg, args.steps, args.seed, &bar)?;
                learned = Some(fit.reward.learned(env_id));
                (fit.trained, fit.reward.last, format!("{cfg:?}"))
            } else {
                let cfg = AirlConfig {
                    generator: gen_cfg,
                    n_disc_updates_per_round: args.disc_updates,
                    demo_batch_size: args.demo_batch_size,
                    disc_lr: args.disc_lr,
                    normalize_reward: !args.no_reward_norm,
                    center_reward: args.center_reward,
                    absorbing: !args.no_absorbing,
                    ..AirlConfig::trpo(env_id)
                };
                let cfg = AirlConfig {
                    reward_form: args.reward_form.unwrap_or(cfg.reward_form),
                    ..cfg
                };
                cfg.validate()
                    .map_err(|m| bad_input(format!("airl settings: {m}")))?;
                let fit = train_airl(env_id, &expert, &cfg, args.steps, args.seed, &bar)?;
                learned = Some(fit.reward.learned(env_id, &env.action_space()));
                (fit.trained, fit.reward.last, format!("{cfg:?}"))
            };
            bar.finish();
            line["steps"] = serde_json::json!(trained.steps);
            line["episodes"] = serde_json::json!(trained.episode_returns.len());
            line["train_mean_return_last100"] = mean_last(&trained.episode_returns, 100);
            // First point of the learning curve (mean of the last 100 training episodes,
            // true reward) at or above 95% of the demonstrations' mean return.
            let target = 0.95 * demo_return;
            line["steps_to_95pct_demo_return"] = serde_json::json!(
                demo_return
                    .is_finite()
                    .then(|| trained
                        .curve
                        .iter()
                        .find(|(_, m)| *m >= target)
                        .map(|p| p.0))
                    .flatten()
            );
            line["disc_loss"] = serde_json::json!(disc.0);
            line["disc_accuracy"] = serde_json::json!(disc.1);
            (
                trained.policy,
                vec![
                    ("steps".into(), trained.steps.to_string()),
                    ("config".into(), settings),
                ],
            )
        }
    };
    let mut meta: Vec<(&str, &str)> = vec![("algo", name), ("seed", &seed)];
    meta.extend(extra.iter().map(|(k, v)| (k.as_str(), v.as_str())));
    policy.save(&args.out, env_id, &meta)?;
    if let (Some(path), Some(r)) = (&args.reward_out, &learned) {
        r.save(path, &meta)?;
        line["reward_out"] = serde_json::json!(path.display().to_string());
    }
    line["seconds"] = serde_json::json!((start.elapsed().as_secs_f64() * 100.0).round() / 100.0);
    line["out"] = serde_json::json!(args.out.display().to_string());
    println!("{line}");
    Ok(())
}
