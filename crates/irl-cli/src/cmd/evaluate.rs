//! `irl evaluate --env ID --policy P.safetensors --episodes N --seed S`: the mean and spread of
//! a policy's return, as one JSON object on stdout (`mean_return`, `std_return`, plus
//! `episodes`, `env`, `deterministic`, `mean_length`, `returns`).
//!
//! Actions are deterministic by default (argmax of the logits, or the mean clipped to the
//! bounds: interfaces §5); `--stochastic` samples them. Episode `e` resets from stream `e` of
//! the seed, so the result does not depend on the number of threads.

use std::path::PathBuf;

use anyhow::{Context, Result};
use irl_deep::policy::Policy;
use irl_deep::rl::run_episodes;

use crate::ui::{Ui, bad_input};

/// `irl evaluate`'s flags.
#[derive(clap::Args)]
pub struct Args {
    /// Gymnasium id (default: the policy file's `env` metadata).
    #[arg(long)]
    env: Option<String>,
    /// Policy file (.safetensors, interfaces §5).
    #[arg(long)]
    policy: PathBuf,
    /// Number of episodes.
    #[arg(long, default_value_t = 50)]
    episodes: usize,
    /// Seed of the resets (and of the actions with --stochastic).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Deterministic actions (the default).
    #[arg(long, conflicts_with = "stochastic")]
    deterministic: bool,
    /// Sample the actions from the policy instead.
    #[arg(long)]
    stochastic: bool,
}

/// The environment to run: `--env`, else the file's metadata; a warning when they differ.
pub fn resolve_env(
    flag: Option<&str>,
    meta: &irl_deep::policy::Metadata,
    policy: &std::path::Path,
    ui: &Ui,
) -> Result<String> {
    let file_env = meta.get("env").map(String::as_str);
    let env = match (flag, file_env) {
        (Some(f), Some(m)) if f != m => {
            ui.warn(&format!(
                "{}: trained on {m}, running on {f}",
                policy.display()
            ));
            f
        }
        (Some(f), _) => f,
        (None, Some(m)) => m,
        (None, None) => {
            return Err(bad_input(format!(
                "{}: no `env` in the metadata; pass --env",
                policy.display()
            )));
        }
    };
    irl_gym::check_id(env).map_err(|e| bad_input(format!("--env: {e}")))?;
    Ok(env.to_string())
}

/// `irl evaluate`: run the policy's episodes and print the JSON object on stdout.
pub fn run(args: Args, ui: &Ui) -> Result<()> {
    if args.episodes == 0 {
        return Err(bad_input("--episodes must be at least 1"));
    }
    let (policy, meta) = Policy::load(&args.policy)?;
    let env = resolve_env(args.env.as_deref(), &meta, &args.policy, ui)?;
    let deterministic = !args.stochastic;
    let set = run_episodes(&policy, &env, args.episodes, args.seed, deterministic)
        .with_context(|| args.policy.display().to_string())?;
    let (mean, std) = set.mean_std_return();
    let lengths: Vec<usize> = set.rews.iter().map(Vec::len).collect();
    let line = serde_json::json!({
        "env": env,
        "episodes": args.episodes,
        "deterministic": deterministic,
        "mean_return": mean,
        "std_return": std,
        "mean_length": lengths.iter().sum::<usize>() as f64 / lengths.len() as f64,
        "returns": set.returns(),
    });
    println!("{line}");
    Ok(())
}
