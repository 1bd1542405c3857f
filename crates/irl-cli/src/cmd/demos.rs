//! `irl demos --mdp M.npz [--reward R] --episodes N --seed S --out D.npz`: demonstrations on a
//! tabular MDP from a teacher — the lecture's bounded teacher (soft-optimal for β·r; default),
//! hard-optimal, ε-fallible, or a given tabular policy. Finite horizon: episodes of H actions
//! (`terminal` true); infinite horizon: `--length` actions (`terminal` false). Episode e draws
//! from its own random stream of the seed, so the file does not depend on the thread count.

use std::path::PathBuf;

use clap::ValueEnum;

use super::eval::read_mdp;
use crate::ui::{Ui, bad_input};
use irl::demos::{Teacher, read_policy, sample, teacher_policy};
use irl::plan::Method;

#[derive(Clone, Copy, Debug, ValueEnum)]
enum TeacherKind {
    /// Soft-optimal for β·r (control as inference), the bounded teacher.
    Soft,
    /// Hard-optimal (greedy, ties to the lowest action index).
    Optimal,
    /// Hard-optimal, a uniformly random action with probability --epsilon.
    Fallible,
    /// The tabular policy of --policy.
    Policy,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum PlanMethod {
    Causal,
    Maxent,
}

/// `irl demos`'s flags.
#[derive(clap::Args)]
pub struct Args {
    /// The MDP (§1 file).
    #[arg(long)]
    mdp: PathBuf,
    /// The teacher's reward: `.npy` (S,) or `.npz` with key `reward`; default the MDP's `reward_matrix`.
    #[arg(long)]
    reward: Option<PathBuf>,
    /// Number of episodes.
    #[arg(long)]
    episodes: usize,
    /// Random seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output demonstrations (npz, imitation's layout).
    #[arg(long)]
    out: PathBuf,
    /// Who demonstrates.
    #[arg(long, value_enum, default_value_t = TeacherKind::Soft)]
    teacher: TeacherKind,
    /// Soft teacher: inverse temperature β (the reward is scaled by β; large β → near-optimal).
    #[arg(long, default_value_t = 1.0)]
    beta: f64,
    /// Soft teacher: causal (maximum causal entropy) or maxent (the lecture's Z recursion; γ = 1).
    #[arg(long, value_enum, default_value_t = PlanMethod::Causal)]
    method: PlanMethod,
    /// Fallible teacher: probability of a random action.
    #[arg(long, default_value_t = 0.1)]
    epsilon: f64,
    /// Policy teacher: `.npy` (S, A) or (H, S, A).
    #[arg(long)]
    policy: Option<PathBuf>,
    /// Episode length (actions) for an infinite-horizon MDP.
    #[arg(long)]
    length: Option<usize>,
    /// Override the file's horizon H.
    #[arg(long)]
    horizon: Option<usize>,
    /// Override the file's discount γ.
    #[arg(long)]
    discount: Option<f64>,
}

/// `irl demos`: sample the demonstrations and write them to `--out`.
pub fn run(args: Args, ui: &Ui) -> anyhow::Result<()> {
    let mdp = read_mdp(&args.mdp, args.horizon, args.discount)?;
    let length = match (mdp.horizon, args.length) {
        (Some(h), None) => h,
        (Some(h), Some(l)) if l == h => h,
        (Some(h), Some(l)) => {
            return Err(bad_input(format!(
                "--length {l} differs from the horizon H = {h}: finite-horizon episodes take H actions"
            )));
        }
        (None, Some(0)) => return Err(bad_input("--length 0: expected at least one action")),
        (None, Some(l)) => l,
        (None, None) => {
            return Err(bad_input(
                "the MDP has no horizon: give --length (actions per episode) or --horizon",
            ));
        }
    };
    if args.episodes == 0 {
        return Err(bad_input("--episodes 0: expected at least one episode"));
    }
    if mdp.horizon.is_none()
        && mdp.discount.partial_cmp(&1.0) != Some(std::cmp::Ordering::Less)
        && !matches!(args.teacher, TeacherKind::Policy)
    {
        return Err(bad_input(
            "the MDP has no horizon and discount 1: the teacher cannot plan (give --horizon or --discount < 1)",
        ));
    }
    let reward = match &args.reward {
        Some(p) => Some(super::reward_in::read_reward(p, &mdp, &args.mdp, ui)?.0),
        None => mdp.reward.clone(),
    };
    let teacher = match args.teacher {
        TeacherKind::Soft => Teacher::Soft {
            beta: args.beta,
            method: match args.method {
                PlanMethod::Causal => Method::Causal,
                PlanMethod::Maxent => Method::MaxEnt,
            },
        },
        TeacherKind::Optimal => Teacher::Optimal,
        TeacherKind::Fallible => Teacher::Fallible {
            epsilon: args.epsilon,
        },
        TeacherKind::Policy => {
            let p = args
                .policy
                .as_ref()
                .ok_or_else(|| bad_input("--teacher policy needs --policy P.npy"))?;
            Teacher::Policy(read_policy(p)?)
        }
    };
    let policy = match (&teacher, &reward) {
        (Teacher::Policy(p), r) => teacher_policy(
            &mdp,
            &r.clone()
                .unwrap_or_else(|| ndarray::Array1::zeros(mdp.n_states())),
            &Teacher::Policy(p.clone()),
        )?,
        (t, Some(r)) => teacher_policy(&mdp, r, t)?,
        (_, None) => {
            return Err(bad_input(format!(
                "{}: no `reward_matrix` and no --reward: the teacher needs a reward",
                args.mdp.display()
            )));
        }
    };
    let bar = ui.bar(args.episodes as u64, "demos");
    let demos = sample(
        &mdp,
        &policy,
        args.episodes,
        length,
        args.seed,
        reward.as_ref(),
        mdp.horizon.is_some(),
        &bar,
    )?;
    bar.finish();
    demos.write(&args.out)?;
    Ok(())
}
