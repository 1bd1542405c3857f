//! `irl learn gail|airl|bc|dagger|sqil --env ID --demos D.npz --seed S --out P.safetensors`:
//! a policy from demonstrations on a simulator.
//!
//! Each learner has its own flags (`irl learn gail --help` lists GAIL's), and all take
//! `--config file.toml` / `--set key=value` over the keys of their settings struct
//! (`GailConfig`, `AirlConfig`, `BcConfig`, `DaggerConfig`; the generator's PPO / TRPO keys
//! under `[generator]`, or `--set generator.KEY=VALUE`); `--show-config` prints them. A flag
//! such as `--disc-lr` is a shorthand for its `--set`, applied last.
//!
//! The demonstrations (interfaces §3: `irl rollout`'s files or imitation's npz) are checked
//! against the environment's spaces first (observation width, action kind / range): a
//! mismatch exits 2 with one line. Output: the policy file (§5; metadata also records algo,
//! seed, steps or epochs and the settings), for gail and airl optionally the reward file
//! (`--reward-out`, §5b), and one JSON line on stdout with the training statistics.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use irl::demos::Trajectories;
use irl_deep::adversarial::airl::{AirlConfig, train_airl};
use irl_deep::adversarial::gail::{GailConfig, train_gail};
use irl_deep::adversarial::{Generator, RewardForm};
use irl_deep::bc::{BcConfig, train_bc};
use irl_deep::dagger::{DaggerConfig, train_dagger};
use irl_deep::expert::{ExpertData, expert_data};
use irl_deep::policy::Policy;
use irl_deep::rl::rollout::action_space_of;

use super::settings::{Layers, layers, merge, split_generator};
use super::write_csv;
use crate::ui::{Ui, bad_input};
use irl_deep::rl::LogRow;

/// What every learner on a simulator takes.
#[derive(clap::Args)]
pub struct Common {
    /// Gymnasium id: CartPole-v1, Acrobot-v1, MountainCar-v0, MountainCarContinuous-v0,
    /// Pendulum-v1, seals' fixed-horizon seals/CartPole-v0, seals/MountainCar-v0, or (built
    /// with `--features mujoco`) Hopper-v5, HalfCheetah-v5, Walker2d-v5, Swimmer-v5, Ant-v5,
    /// Humanoid-v5, InvertedPendulum-v5, InvertedDoublePendulum-v5, Reacher-v5.
    #[arg(long)]
    env: String,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output policy file (.safetensors).
    #[arg(long, required_unless_present = "show_config")]
    out: Option<PathBuf>,
    /// TOML file of settings (the learner's keys; the generator's under `[generator]`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override one setting, `key=value` with a TOML value (repeatable; `generator.KEY` for
    /// the generator's).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Print the effective settings (TOML) and exit.
    #[arg(long)]
    show_config: bool,
    /// Write the learning curve as CSV (gail, airl: per round env steps, mean return of the
    /// episodes finished, policy and discriminator diagnostics; bc: per epoch; dagger: per
    /// round).
    #[arg(long)]
    log: Option<PathBuf>,
}

/// GAIL's and AIRL's flags.
#[derive(clap::Args)]
pub struct AdversarialArgs {
    #[command(flatten)]
    common: Common,
    /// Demonstrations (.npz, imitation's layout: obs, acts, indices, terminal).
    #[arg(long)]
    demos: PathBuf,
    /// Environment steps of the generator (rounded up to whole rollouts).
    #[arg(long, default_value_t = 300_000)]
    steps: u64,
    /// The generator's policy optimiser, with its per-environment defaults.
    #[arg(long, value_enum, default_value_t = GenAlgo::Trpo)]
    generator: GenAlgo,
    /// Entropy bonus of the generator (`--set generator.ent_coef=…`).
    #[arg(long)]
    ent_coef: Option<f64>,
    /// Discriminator minibatch steps per round (`n_disc_updates_per_round`).
    #[arg(long)]
    disc_updates: Option<usize>,
    /// Teacher (and learner) samples per discriminator step (`demo_batch_size`).
    #[arg(long)]
    demo_batch_size: Option<usize>,
    /// Adam's learning rate of the discriminator (`disc_lr`).
    #[arg(long)]
    disc_lr: Option<f64>,
    /// Weight λ of the discriminator's gradient penalty (λ/2)·E‖∇_x z‖² at points between
    /// learner and teacher samples (airl: on g and h) (`grad_penalty`; gail 0.1, airl 0).
    #[arg(long)]
    grad_penalty: Option<f64>,
    /// Use the raw discriminator reward (clipped) instead of scaling it (`normalize_reward`).
    #[arg(long)]
    no_reward_norm: bool,
    /// Also subtract the reward's running mean when scaling it (`center_reward`).
    #[arg(long)]
    center_reward: bool,
    /// The generator's reward from D = p(learner | s, a): `-log-d` (the lecture's, ≥ 0),
    /// `log-1-d` (≤ 0) or `logit` (log(1 − D) − log D). Default: gail -log-d, airl logit.
    #[arg(long, value_parser = parse_form)]
    reward_form: Option<RewardForm>,
    /// Let a terminal step have no future, as in the simulator, instead of going on in an
    /// absorbing state whose reward the discriminator learns. Without absorbing states the
    /// reward's fixed sign decides whether ending episodes early pays.
    #[arg(long)]
    no_absorbing: bool,
    /// Also write the learned reward (gail: the discriminator with its reward form; airl: g
    /// and h) as a reward file (.safetensors) for `irl train --reward`.
    #[arg(long)]
    reward_out: Option<PathBuf>,
    #[command(flatten)]
    checkpoint: super::CheckpointArgs,
}

/// GAIL's flags: the adversarial ones and the discriminator's weight decay.
#[derive(clap::Args)]
pub struct GailArgs {
    #[command(flatten)]
    adv: AdversarialArgs,
    /// L2 weight decay of the discriminator (`disc_weight_decay`).
    #[arg(long)]
    disc_weight_decay: Option<f64>,
}

/// AIRL's flags: the adversarial ones and the entropy weight of the generator's reward.
#[derive(clap::Args)]
pub struct AirlArgs {
    #[command(flatten)]
    adv: AdversarialArgs,
    /// Weight w of log π in the generator's reward f − w·log π (`entropy_weight`; the
    /// discriminator keeps w = 1).
    #[arg(long)]
    entropy_weight: Option<f64>,
}

/// BC's flags (also DAgger's learner).
#[derive(clap::Args)]
pub struct BcFlags {
    /// Minibatch size (`batch_size`).
    #[arg(long)]
    batch_size: Option<usize>,
    /// Adam's learning rate (`learning_rate`).
    #[arg(long)]
    lr: Option<f64>,
    /// Entropy bonus weight (`ent_weight`).
    #[arg(long)]
    ent_weight: Option<f64>,
    /// L2 penalty weight (`l2_weight`).
    #[arg(long)]
    l2_weight: Option<f64>,
    /// Hidden widths of the policy, comma-separated (`hidden`).
    #[arg(long)]
    hidden: Option<String>,
}

/// Behaviour cloning's flags.
#[derive(clap::Args)]
pub struct BcArgs {
    #[command(flatten)]
    common: Common,
    /// Demonstrations (.npz, imitation's layout).
    #[arg(long)]
    demos: PathBuf,
    /// Passes over the demonstrations (`epochs`).
    #[arg(long)]
    epochs: Option<usize>,
    #[command(flatten)]
    bc: BcFlags,
    #[command(flatten)]
    checkpoint: super::CheckpointArgs,
}

/// SQIL's flags.
#[derive(clap::Args)]
pub struct SqilArgs {
    #[command(flatten)]
    common: Common,
    /// Demonstrations (.npz, imitation's layout).
    #[arg(long)]
    demos: PathBuf,
    /// Environment steps.
    #[arg(long, default_value_t = 100_000)]
    steps: u64,
    #[command(flatten)]
    checkpoint: super::CheckpointArgs,
}

/// DAgger's flags.
#[derive(clap::Args)]
pub struct DaggerArgs {
    #[command(flatten)]
    common: Common,
    /// The expert that labels the visited states (a policy file, §5).
    #[arg(long)]
    expert: PathBuf,
    /// Demonstrations to start the data set with (optional).
    #[arg(long)]
    demos: Option<PathBuf>,
    /// Rounds of roll out, label, retrain (`rounds`).
    #[arg(long)]
    rounds: Option<usize>,
    /// Episodes per round (`episodes_per_round`).
    #[arg(long)]
    episodes_per_round: Option<usize>,
    /// Rounds over which the expert's share β falls from 1 to 0 (`beta_rampdown`).
    #[arg(long)]
    beta_rampdown: Option<usize>,
    /// BC epochs per round on the aggregated data (`epochs_per_round`).
    #[arg(long)]
    epochs_per_round: Option<usize>,
    #[command(flatten)]
    bc: BcFlags,
    #[command(flatten)]
    checkpoint: super::CheckpointArgs,
}

/// The generator's RL algorithm (`--generator`) for GAIL and AIRL.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum GenAlgo {
    /// Trust region policy optimisation (Ho & Ermon's generator).
    Trpo,
    /// Proximal policy optimisation (imitation's default generator).
    Ppo,
}

fn parse_form(s: &str) -> std::result::Result<RewardForm, String> {
    s.parse()
}

/// A flag given as a shorthand of `--set key=value`.
fn flag<T: Into<toml::Value>>(layers: &mut Layers, key: &str, flag: &str, v: Option<T>) {
    if let Some(v) = v {
        let mut t = toml::Table::new();
        t.insert(key.into(), v.into());
        layers.push((t, format!("--{flag}")));
    }
}

fn bc_flags(layers: &mut Layers, f: &BcFlags, prefix: Option<&str>) -> Result<()> {
    let hidden = match &f.hidden {
        None => None,
        Some(h) => Some(
            h.split(',')
                .map(|s| s.trim().parse::<i64>().ok().filter(|&w| w > 0))
                .collect::<Option<Vec<i64>>>()
                .ok_or_else(|| {
                    bad_input(format!(
                        "--hidden {h}: expected comma-separated positive widths"
                    ))
                })?,
        ),
    };
    let mut own = Layers::new();
    flag(
        &mut own,
        "batch_size",
        "batch-size",
        f.batch_size.map(|v| v as i64),
    );
    flag(&mut own, "learning_rate", "lr", f.lr);
    flag(&mut own, "ent_weight", "ent-weight", f.ent_weight);
    flag(&mut own, "l2_weight", "l2-weight", f.l2_weight);
    flag(&mut own, "hidden", "hidden", hidden);
    for (t, from) in own {
        match prefix {
            Some(p) => {
                let mut outer = toml::Table::new();
                outer.insert(p.into(), toml::Value::Table(t));
                layers.push((outer, from));
            }
            None => layers.push((t, from)),
        }
    }
    Ok(())
}

/// The environment, checked against the known ids.
fn environment(id: &str) -> Result<Box<dyn irl_gym::Env>> {
    irl_gym::make(id).map_err(|e| bad_input(format!("--env: {e}")))
}

fn demos_of(path: &std::path::Path, env: &dyn irl_gym::Env) -> Result<(ExpertData, f64)> {
    let demos = Trajectories::read(path)?;
    let expert = expert_data(&demos, env)?;
    let ret = demos
        .rewards()
        .map(|r| r.iter().sum::<f64>() / expert.n_traj as f64)
        .unwrap_or(f64::NAN);
    Ok((expert, ret))
}

fn mean_last(r: &[f64], k: usize) -> serde_json::Value {
    let tail = &r[r.len().saturating_sub(k)..];
    if tail.is_empty() {
        serde_json::Value::Null
    } else {
        serde_json::json!(tail.iter().sum::<f64>() / tail.len() as f64)
    }
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// The metadata a run's output files carry: `algo`, `seed`, then `extra`.
fn run_metadata<'a>(
    algo: &'a str,
    seed: &'a str,
    extra: &'a [(&'a str, String)],
) -> Vec<(&'a str, &'a str)> {
    let mut meta = vec![("algo", algo), ("seed", seed)];
    meta.extend(extra.iter().map(|(k, v)| (*k, v.as_str())));
    meta
}

/// Write the policy (with the run's metadata) and print the JSON line; an on-policy run's
/// line gets its evaluations (the saved file's among them: [`super::eval_fields`]).
fn finish(
    policy: &Policy,
    common: &Common,
    algo: &str,
    extra: Vec<(&str, String)>,
    mut line: serde_json::Value,
    start: Instant,
    on_policy: Option<(&irl_deep::rl::Trained, &Generator)>,
) -> Result<()> {
    let out = common.out.as_ref().expect("clap requires --out");
    let seed = common.seed.to_string();
    policy.save(out, &common.env, &run_metadata(algo, &seed, &extra))?;
    if let Some((trained, generator)) = on_policy {
        super::eval_fields(&mut line, trained, generator, out, &common.env, common.seed)?;
    }
    line["seconds"] = serde_json::json!((start.elapsed().as_secs_f64() * 100.0).round() / 100.0);
    line["out"] = serde_json::json!(out.display().to_string());
    println!("{line}");
    Ok(())
}

/// The generator's settings: the environment's tuned ones, then the `[generator]` layers.
fn generator(args: &AdversarialArgs, mut layers: Layers) -> Result<Generator> {
    flag(&mut layers, "ent_coef", "ent-coef", args.ent_coef);
    let name = match args.generator {
        GenAlgo::Trpo => "trpo",
        GenAlgo::Ppo => "ppo",
    };
    Ok(irl_deep::settings::on_policy(
        name,
        &args.common.env,
        layers,
    )?)
}

fn adversarial_layers(a: &AdversarialArgs, own: &mut Layers) {
    flag(
        own,
        "n_disc_updates_per_round",
        "disc-updates",
        a.disc_updates.map(|v| v as i64),
    );
    flag(
        own,
        "demo_batch_size",
        "demo-batch-size",
        a.demo_batch_size.map(|v| v as i64),
    );
    flag(own, "disc_lr", "disc-lr", a.disc_lr);
    flag(own, "grad_penalty", "grad-penalty", a.grad_penalty);
    flag(
        own,
        "normalize_reward",
        "no-reward-norm",
        a.no_reward_norm.then_some(false),
    );
    flag(
        own,
        "center_reward",
        "center-reward",
        a.center_reward.then_some(true),
    );
    flag(
        own,
        "reward_form",
        "reward-form",
        a.reward_form.map(|f| f.name()),
    );
    flag(
        own,
        "absorbing",
        "no-absorbing",
        a.no_absorbing.then_some(false),
    );
}

/// `irl learn gail`: train the policy, write it to `--out` and print the statistics line
/// (with `--show-config`, print the settings instead).
pub fn run_gail(args: GailArgs, ui: &Ui) -> Result<()> {
    let a = &args.adv;
    let env = environment(&a.common.env)?;
    let (mut own, gen_layers) =
        split_generator(layers(a.common.config.as_deref(), &a.common.set, "gail")?);
    adversarial_layers(a, &mut own);
    flag(
        &mut own,
        "disc_weight_decay",
        "disc-weight-decay",
        args.disc_weight_decay,
    );
    let generator = generator(a, gen_layers)?;
    let cfg = GailConfig {
        generator,
        ..merge(&GailConfig::trpo(&a.common.env), own, "gail")?
    };
    cfg.validate()
        .map_err(|m| bad_input(format!("gail settings: {m}")))?;
    run_adversarial(a, env.as_ref(), ui, Learner::Gail(cfg))
}

/// `irl learn airl`: train the policy, write it to `--out` and print the statistics line
/// (with `--show-config`, print the settings instead).
pub fn run_airl(args: AirlArgs, ui: &Ui) -> Result<()> {
    let a = &args.adv;
    let env = environment(&a.common.env)?;
    let (mut own, gen_layers) =
        split_generator(layers(a.common.config.as_deref(), &a.common.set, "airl")?);
    adversarial_layers(a, &mut own);
    flag(
        &mut own,
        "entropy_weight",
        "entropy-weight",
        args.entropy_weight,
    );
    let generator = generator(a, gen_layers)?;
    let cfg = AirlConfig {
        generator,
        ..merge(&AirlConfig::trpo(&a.common.env), own, "airl")?
    };
    cfg.validate()
        .map_err(|m| bad_input(format!("airl settings: {m}")))?;
    run_adversarial(a, env.as_ref(), ui, Learner::Airl(cfg))
}

enum Learner {
    Gail(GailConfig),
    Airl(AirlConfig),
}

fn run_adversarial(
    a: &AdversarialArgs,
    env: &dyn irl_gym::Env,
    ui: &Ui,
    learner: Learner,
) -> Result<()> {
    let (name, settings) = match &learner {
        Learner::Gail(c) => (
            "gail",
            irl_deep::settings::toml_with_generator(c, &c.generator)?,
        ),
        Learner::Airl(c) => (
            "airl",
            irl_deep::settings::toml_with_generator(c, &c.generator)?,
        ),
    };
    if a.common.show_config {
        print!("{settings}");
        return Ok(());
    }
    if a.steps == 0 {
        return Err(bad_input("--steps must be at least 1"));
    }
    let env_id = a.common.env.as_str();
    let ck = a.checkpoint.get()?;
    let (expert, demo_return) = demos_of(&a.demos, env)?;
    let start = Instant::now();
    let bar = ui.bar(a.steps, &format!("learn {name}"));
    let (trained, disc, learned) = match &learner {
        Learner::Gail(cfg) => {
            let fit = train_gail(
                env_id,
                &expert,
                cfg,
                a.steps,
                a.common.seed,
                ck.as_ref(),
                &bar,
            )?;
            (fit.trained, fit.reward.last(), fit.reward.learned(env_id))
        }
        Learner::Airl(cfg) => {
            let fit = train_airl(
                env_id,
                &expert,
                cfg,
                a.steps,
                a.common.seed,
                ck.as_ref(),
                &bar,
            )?;
            let learned = fit.reward.learned(env_id, &env.action_space());
            (fit.trained, fit.reward.last(), learned)
        }
    };
    bar.finish();
    if let Some(path) = &a.common.log {
        let rows: Vec<String> = trained.log.iter().map(|r| r.csv()).collect();
        write_csv(path, LogRow::HEADER, &rows)?;
    }
    // First point of the learning curve (mean of the last 100 training episodes, true
    // reward) within 5% of the demonstrations' mean return (below it: 0.95× a positive return,
    // 1.05× a negative one).
    let target = demo_return - 0.05 * demo_return.abs();
    let to_95 = demo_return
        .is_finite()
        .then(|| {
            trained
                .curve
                .iter()
                .find(|(_, m)| *m >= target)
                .map(|p| p.0)
        })
        .flatten();
    let mut line = serde_json::json!({
        "algo": name,
        "env": env_id,
        "demo_trajectories": expert.n_traj,
        "demo_transitions": expert.len(),
        "demo_terminated": expert.n_terminated(),
        "demo_termination_rule": expert.termination_rule,
        "demo_mean_return": finite(demo_return),
        "steps": trained.steps,
        "episodes": trained.episode_returns.len(),
        "train_mean_return_last100": mean_last(&trained.episode_returns, 100),
        "steps_to_95pct_demo_return": to_95,
        "disc_loss": disc.0,
        "disc_accuracy": disc.1,
    });
    let steps = trained.steps.to_string();
    let meta = vec![("steps", steps), ("config", settings)];
    if let Some(path) = &a.reward_out {
        let seed = a.common.seed.to_string();
        learned.save(path, &run_metadata(name, &seed, &meta))?;
        line["reward_out"] = serde_json::json!(path.display().to_string());
    }
    let generator = match &learner {
        Learner::Gail(c) => &c.generator,
        Learner::Airl(c) => &c.generator,
    };
    finish(
        &trained.policy,
        &a.common,
        name,
        meta,
        line,
        start,
        Some((&trained, generator)),
    )
}

/// `irl learn bc`: train the policy, write it to `--out` and print the statistics line
/// (with `--show-config`, print the settings instead).
pub fn run_bc(args: BcArgs, ui: &Ui) -> Result<()> {
    let env = environment(&args.common.env)?;
    let mut own = layers(args.common.config.as_deref(), &args.common.set, "bc")?;
    flag(&mut own, "epochs", "epochs", args.epochs.map(|v| v as i64));
    bc_flags(&mut own, &args.bc, None)?;
    let cfg: BcConfig = merge(&BcConfig::default(), own, "bc")?;
    cfg.validate()
        .map_err(|m| bad_input(format!("bc settings: {m}")))?;
    if args.common.show_config {
        print!("{}", toml::to_string(&cfg)?);
        return Ok(());
    }
    let ck = args.checkpoint.get()?;
    let (expert, demo_return) = demos_of(&args.demos, env.as_ref())?;
    let start = Instant::now();
    let bar = ui.bar(0, "learn bc");
    let fit = train_bc(
        &expert,
        action_space_of(&env.action_space()),
        &cfg,
        args.common.seed,
        ck.as_ref(),
        &bar,
    )?;
    bar.finish();
    if let Some(path) = &args.common.log {
        let rows: Vec<String> = fit
            .epochs
            .iter()
            .enumerate()
            .map(|(i, e)| format!("{},{},{},{}", i + 1, e.loss, e.neglogp, e.entropy))
            .collect();
        write_csv(path, "epoch,loss,neglogp,entropy", &rows)?;
    }
    let last = fit.epochs.last().copied();
    let line = serde_json::json!({
        "algo": "bc",
        "env": args.common.env,
        "demo_trajectories": expert.n_traj,
        "demo_transitions": expert.len(),
        "demo_mean_return": finite(demo_return),
        "epochs": cfg.epochs,
        "updates": fit.updates,
        "final_loss": last.map(|e| e.loss),
        "final_neglogp": last.map(|e| e.neglogp),
    });
    let meta = vec![
        ("epochs", cfg.epochs.to_string()),
        ("config", toml::to_string(&cfg)?),
    ];
    finish(&fit.policy, &args.common, "bc", meta, line, start, None)
}

/// `irl learn sqil`: SAC (a box) or soft Q-learning (discrete actions) on balanced batches of
/// demonstrations (reward 1) and the agent's own transitions (reward 0); the agent's settings
/// are `irl train sac|soft-q`'s for the task. Writes the policy, prints the statistics line
/// (with `--show-config`, the settings instead).
pub fn run_sqil(args: SqilArgs, ui: &Ui) -> Result<()> {
    use irl_deep::rl::dqn::DqnConfig;
    use irl_deep::rl::sac::SacConfig;
    use irl_deep::sqil::{SqilAgent, learn_sqil};
    let c = &args.common;
    let env = environment(&c.env)?;
    if args.steps == 0 {
        return Err(bad_input("--steps must be at least 1"));
    }
    let discrete = matches!(env.action_space(), irl_gym::Space::Discrete { .. });
    let (agent, settings) = match SqilAgent::for_env(&c.env, discrete) {
        SqilAgent::Sac(d) => {
            let cfg: SacConfig = super::settings::merged(&d, c.config.as_ref(), &c.set, "sqil")?;
            let s = toml::to_string(&cfg)?;
            (SqilAgent::Sac(cfg), s)
        }
        SqilAgent::SoftQ(d) => {
            let cfg: DqnConfig = super::settings::merged(&d, c.config.as_ref(), &c.set, "sqil")?;
            let s = toml::to_string(&cfg)?;
            (SqilAgent::SoftQ(cfg), s)
        }
    };
    if c.show_config {
        print!("{settings}");
        return Ok(());
    }
    let ck = args.checkpoint.get()?;
    let (expert, demo_return) = demos_of(&args.demos, env.as_ref())?;
    let out = c.out.clone().expect("clap requires --out");
    let start = Instant::now();
    let bar = ui.bar(args.steps, "learn sqil");
    let run = learn_sqil(
        c.env.as_str().into(),
        &expert,
        &agent,
        args.steps,
        c.seed,
        ck.as_ref().map(|ck| (ck, "sqil")),
        &bar,
    )?;
    bar.finish();
    let (header, episodes) = match &agent {
        SqilAgent::Sac(cfg) => (
            irl_deep::rl::sac::LOG_HEADER,
            (cfg.evaluations > 0).then_some(cfg.eval_episodes),
        ),
        SqilAgent::SoftQ(cfg) => (
            irl_deep::rl::dqn::LOG_HEADER,
            (cfg.evaluations > 0).then_some(cfg.eval_episodes),
        ),
    };
    if let Some(path) = &c.log {
        let rows: Vec<String> = run.log.iter().map(|r| r.csv()).collect();
        write_csv(path, header, &rows)?;
    }
    let (seed_s, steps_s) = (c.seed.to_string(), run.steps.to_string());
    let meta = [
        ("algo", "sqil"),
        ("agent", agent.name()),
        ("seed", seed_s.as_str()),
        ("steps", steps_s.as_str()),
        ("config", settings.as_str()),
    ];
    run.policy.save(&out, &c.env, &meta)?;
    let mut line = serde_json::json!({
        "algo": "sqil",
        "agent": agent.name(),
        "env": c.env,
        "demo_trajectories": expert.n_traj,
        "demo_transitions": expert.len(),
        "demo_mean_return": finite(demo_return),
        "demo_terminated": expert.n_terminated(),
        "demo_termination_rule": expert.termination_rule,
        "steps": run.steps,
        "gradient_steps": run.gradient_steps,
        "episodes": run.episode_returns.len(),
        "train_mean_return_last100": mean_last(&run.episode_returns, 100),
    });
    let last = run.log.iter().rev().find_map(|r| r.eval);
    super::eval_fields_of(&mut line, episodes, last, run.best, &out, &c.env, c.seed)?;
    line["seconds"] = serde_json::json!((start.elapsed().as_secs_f64() * 100.0).round() / 100.0);
    line["out"] = serde_json::json!(out.display().to_string());
    println!("{line}");
    Ok(())
}

/// `irl learn dagger`: train the policy, write it to `--out` and print the statistics line
/// (with `--show-config`, print the settings instead).
pub fn run_dagger(args: DaggerArgs, ui: &Ui) -> Result<()> {
    let env = environment(&args.common.env)?;
    let mut own = layers(args.common.config.as_deref(), &args.common.set, "dagger")?;
    flag(&mut own, "rounds", "rounds", args.rounds.map(|v| v as i64));
    flag(
        &mut own,
        "episodes_per_round",
        "episodes-per-round",
        args.episodes_per_round.map(|v| v as i64),
    );
    flag(
        &mut own,
        "beta_rampdown",
        "beta-rampdown",
        args.beta_rampdown.map(|v| v as i64),
    );
    flag(
        &mut own,
        "epochs_per_round",
        "epochs-per-round",
        args.epochs_per_round.map(|v| v as i64),
    );
    bc_flags(&mut own, &args.bc, Some("bc"))?;
    let cfg: DaggerConfig = merge(&DaggerConfig::default(), own, "dagger")?;
    cfg.validate()
        .map_err(|m| bad_input(format!("dagger settings: {m}")))?;
    if args.common.show_config {
        print!("{}", toml::to_string(&cfg)?);
        return Ok(());
    }
    let ck = args.checkpoint.get()?;
    let (expert, _) = Policy::load(&args.expert)?;
    let demos = match &args.demos {
        Some(p) => Some(demos_of(p, env.as_ref())?.0),
        None => None,
    };
    let start = Instant::now();
    let bar = ui.bar(cfg.rounds as u64, "learn dagger");
    let fit = train_dagger(
        &args.common.env,
        &expert,
        demos.as_ref(),
        &cfg,
        args.common.seed,
        ck.as_ref(),
        &bar,
    )?;
    bar.finish();
    if let Some(path) = &args.common.log {
        let rows: Vec<String> = fit
            .rounds
            .iter()
            .enumerate()
            .map(|(i, r)| {
                format!(
                    "{},{},{},{},{}",
                    i + 1,
                    r.beta,
                    r.samples,
                    r.mean_return,
                    r.loss
                )
            })
            .collect();
        write_csv(path, "round,beta,samples,mean_return,loss", &rows)?;
    }
    let last = fit.rounds.last().copied();
    let line = serde_json::json!({
        "algo": "dagger",
        "env": args.common.env,
        "rounds": fit.rounds.len(),
        "steps": fit.steps,
        "samples": last.map(|r| r.samples),
        "last_round_mean_return": last.map(|r| r.mean_return),
        "final_loss": last.and_then(|r| finite(r.loss)),
    });
    let meta = vec![
        ("steps", fit.steps.to_string()),
        ("config", toml::to_string(&cfg)?),
    ];
    finish(&fit.policy, &args.common, "dagger", meta, line, start, None)
}
