//! `irl rollout --env ID --policy P.safetensors --episodes N --seed S [--deterministic]
//! --out D.npz`: demonstrations from a policy, in imitation's npz layout (interfaces §3):
//! `obs` (N_obs, obs_dim) f64, `acts` (N_acts,) i64 or (N_acts, act_dim) f64 (the actions
//! the simulator received, clipped to the bounds), `indices`, `terminal`, `rews`, `infos`.
//!
//! Actions are sampled from the policy unless `--deterministic` (experts for imitation are
//! usually run stochastically, as SB3's are). Episode `e` resets from stream `e` of the seed.
//! One JSON line on stdout summarises the file.

use std::path::PathBuf;

use anyhow::{Context, Result};
use irl_deep::policy::Policy;
use irl_deep::rl::run_episodes;

use crate::cmd::evaluate::resolve_env;
use crate::ui::{Ui, bad_input};

/// `irl rollout`'s flags.
#[derive(clap::Args)]
pub struct Args {
    /// Gymnasium id (default: the policy file's `env` metadata).
    #[arg(long)]
    env: Option<String>,
    /// Policy file (.safetensors, interfaces §5).
    #[arg(long)]
    policy: PathBuf,
    /// Number of episodes (trajectories).
    #[arg(long, default_value_t = 10)]
    episodes: usize,
    /// Seed of the resets and the sampled actions.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Deterministic actions (argmax / clipped mean) instead of sampled ones.
    #[arg(long)]
    deterministic: bool,
    /// Output demonstrations (.npz).
    #[arg(long)]
    out: PathBuf,
}

/// `irl rollout`: sample the episodes, write them to `--out` and print the summary line.
pub fn run(args: Args, ui: &Ui) -> Result<()> {
    if args.episodes == 0 {
        return Err(bad_input("--episodes must be at least 1"));
    }
    let (policy, meta) = Policy::load(&args.policy)?;
    let env = resolve_env(args.env.as_deref(), &meta, &args.policy, ui)?;
    let set = run_episodes(&policy, &env, args.episodes, args.seed, args.deterministic)
        .with_context(|| args.policy.display().to_string())?;
    let traj = set.to_trajectories(policy.space().is_discrete())?;
    let lengths: Vec<usize> = set.rews.iter().map(Vec::len).collect();
    traj.write(&args.out)?;
    let (mean, std) = set.mean_std_return();
    let line = serde_json::json!({
        "env": env,
        "episodes": args.episodes,
        "transitions": lengths.iter().sum::<usize>(),
        "mean_return": mean,
        "std_return": std,
        "out": args.out.display().to_string(),
    });
    println!("{line}");
    Ok(())
}
