//! `irl eval --mdp M.npz --reward R.npz [--demos D.npz]`: score a learned tabular reward.
//! Prints one JSON object: `evd`, `reward_pearson` (null when a reward is constant),
//! `feature_gap` and `demo_nll` (null without demonstrations), the last two under the soft
//! policy of the learner's final-state convention (`--final-state`, default from the file).

use std::path::{Path, PathBuf};

use crate::ui::Ui;

/// `irl eval`'s flags.
#[derive(clap::Args)]
pub struct Args {
    /// The MDP (§1 file); its `reward_matrix` is the true reward.
    #[arg(long)]
    mdp: PathBuf,
    /// The learned reward: an `.npz` with key `reward` (S,), or an `.npy` (S,).
    #[arg(long)]
    reward: PathBuf,
    /// Demonstrations (for `feature_gap` and `demo_nll`).
    #[arg(long)]
    demos: Option<PathBuf>,
    /// Override the file's horizon H.
    #[arg(long)]
    horizon: Option<usize>,
    /// Override the file's discount γ.
    #[arg(long)]
    discount: Option<f64>,
    /// The convention for the final state s_H of the soft policy behind `feature_gap` and
    /// `demo_nll`: `rewarded` or `unrewarded`; default: the reward file's `final_state` key
    /// (written by `irl learn`), else `unrewarded` (interfaces §2).
    #[arg(long)]
    final_state: Option<irl::plan::FinalState>,
}

/// Read the MDP and apply `--horizon` / `--discount`.
pub fn read_mdp(
    path: &Path,
    horizon: Option<usize>,
    discount: Option<f64>,
) -> anyhow::Result<irl::Mdp> {
    let mut m = irl::Mdp::read_npz(path)?;
    if let Some(h) = horizon {
        if h == 0 {
            return Err(crate::ui::bad_input(
                "--horizon 0: expected at least one step",
            ));
        }
        m.horizon = Some(h);
    }
    if let Some(g) = discount {
        if !(0.0..=1.0).contains(&g) {
            return Err(crate::ui::bad_input(format!(
                "--discount {g}: expected a number in [0, 1]"
            )));
        }
        m.discount = g;
    }
    Ok(m)
}

fn json_num(x: Option<f64>) -> serde_json::Value {
    match x {
        Some(v) if v.is_finite() => serde_json::json!(v),
        _ => serde_json::Value::Null,
    }
}

/// `irl eval`: score the reward and print the JSON object on stdout.
pub fn run(args: Args, ui: &Ui) -> anyhow::Result<()> {
    let mdp = read_mdp(&args.mdp, args.horizon, args.discount)?;
    let (learned, model) = super::reward_in::read_reward(&args.reward, &mdp, &args.mdp, ui)?;
    let demos = args
        .demos
        .as_deref()
        .map(irl::demos::Trajectories::read)
        .transpose()?;
    let final_state = match args.final_state {
        Some(f) => f,
        None => match irl::io::read_text(&args.reward, "final_state")? {
            Some(t) => t.parse().map_err(|e: irl::Error| {
                crate::ui::bad_input(format!("{}: key `final_state`: {e}", args.reward.display()))
            })?,
            None => irl::plan::FinalState::Unrewarded,
        },
    };
    let s = irl::metrics::score(&mdp, &learned, demos.as_ref(), final_state)?;
    let out = serde_json::json!({
        "evd": json_num(Some(s.evd)),
        "reward_pearson": json_num(s.reward_pearson),
        "feature_gap": json_num(s.feature_gap),
        "demo_nll": json_num(s.demo_nll),
        "reward_from": model.unwrap_or("table"),
    });
    println!("{out}");
    Ok(())
}
