//! `irl learn maxent|mce|projection|max-margin|deep-maxent --mdp M.npz --demos D.npz --out R.npz`.
//!
//! Writes `reward` (S,), `theta` (d,), the training curve (`curve_objective`,
//! `curve_residual` = relative feature-matching residual, `curve_theta_norm`), `residual`,
//! `matched`, `iterations`, `evaluations` (planner calls), `seconds` (time in the learner), `seed`, `mixture` (projection, max-margin: the weights of the
//! policies found), and `stop`, `final_state` (`rewarded` or `unrewarded`, the model's
//! convention for s_H) and `settings` as UTF-8 bytes (uint8; in numpy:
//! `bytes(f["settings"]).decode()`; settings are JSON). deep-maxent (a neural reward over the
//! state features, `irl_deep::deep_maxent`) writes an empty `theta` and its network as
//! `layers.{i}.weight` (out, in) / `layers.{i}.bias`, tanh between layers.
//!
//! `model` (UTF-8 bytes): `linear` (r = Fθ over the MDP's dense features), `network`
//! (deep-maxent) or `table` (a per-state reward); `irl eval|plan|demos --reward` evaluate
//! a model on the given MDP's features ([`super::reward_in`]).
//!
//! `--init mdp|demos`: plan from the MDP's initial distribution or from the demonstrations'
//! empirical first states (mce's default: the likelihood of the trajectories given their
//! starts, which is what μ_D's first term counts; needed for exact feature matching when
//! some states can only be visited at t = 0).
//!
//! mce's `--l2 auto` (its default) writes the weight chosen (`l2`) and each candidate's
//! cross-validated occupancy error (the criterion), held-out negative log-likelihood per
//! action, bias in standard errors and whether its fit was a maximiser (`l2_candidates`,
//! `l2_heldout_occ`, `l2_heldout_nll`, `l2_bias_se`, `l2_maximiser`).

use std::path::PathBuf;

use super::eval::read_mdp;
use crate::ui::Ui;
use irl::demos::Trajectories;
use irl::learn::psi::Psi;
use irl::plan::FinalState;
use irl_deep::tabular::{Init, L2, Opt, TabularSettings};

/// The tabular learners.
#[derive(Clone, Copy, Debug)]
pub enum Algo {
    /// MaxEnt IRL (Ziebart 2008).
    Maxent,
    /// Maximum causal entropy IRL (Ziebart 2010).
    Mce,
    /// Apprenticeship learning by the projection method (Abbeel & Ng 2004).
    Projection,
    /// Apprenticeship learning by max-margin (Abbeel & Ng 2004).
    MaxMargin,
    /// Deep MaxEnt IRL: a neural reward over state features (Wulfmeier et al. 2015).
    DeepMaxent,
    /// The IL = RL∘IRL family with a regulariser ψ.
    Psi,
}

/// `irl learn maxent|mce|projection|max-margin|deep-maxent`'s flags.
#[derive(clap::Args)]
pub struct Args {
    /// The MDP (§1 file) with its features.
    #[arg(long)]
    mdp: PathBuf,
    /// The demonstrations (§3 file).
    #[arg(long)]
    demos: PathBuf,
    /// Output reward file.
    #[arg(long)]
    out: PathBuf,
    /// Initial distribution to plan from (default: `demos` for mce and deep-maxent, `mdp` for
    /// the others).
    #[arg(long)]
    init: Option<Init>,
    /// Override the file's horizon H.
    #[arg(long)]
    horizon: Option<usize>,
    /// Override the file's discount γ.
    #[arg(long)]
    discount: Option<f64>,
    /// maxent/mce: ascent method.
    /// (`lbfgs`: L-BFGS with a Moré–Thuente line search; `adam`; `gd`: plain gradient ascent.)
    #[arg(long, default_value_t = Opt::Lbfgs)]
    optimizer: Opt,
    /// Step size: maxent/mce with adam / gd (default 0.05); deep-maxent's Adam (default 0.01).
    #[arg(long)]
    lr: Option<f64>,
    /// deep-maxent: hidden layer widths of the reward network, e.g. `32,32`.
    #[arg(long, value_delimiter = ',', default_values_t = TabularSettings::default().hidden)]
    hidden: Vec<usize>,
    /// deep-maxent: L2 weight decay on the network parameters.
    #[arg(long, default_value_t = TabularSettings::default().weight_decay)]
    weight_decay: f64,
    /// maxent/mce/psi/deep-maxent: most iterations (default 500; psi 2000).
    #[arg(long)]
    max_iters: Option<usize>,
    /// Relative tolerance (maxent/mce: feature matching; psi: the gradient, default 1e-6;
    /// projection/max-margin: margin).
    #[arg(long)]
    tol: Option<f64>,
    /// maxent/mce: L2 penalty λ (objective − λ/2 ‖θ‖²), or `auto` (mce's default): the λ of
    /// {10, 1, 0.1, 0.01, 0.001, 0} whose fits on 4 folds best predict the state visits of
    /// the demonstrations each fold held out (the weakest within one standard error of the
    /// best), among those whose fit is a maximiser with its bias λθ within one standard error
    /// of the demonstrations' feature counts.
    #[arg(long)]
    l2: Option<L2>,
    /// maxent/mce: L1 penalty λ (objective − λ ‖θ‖₁).
    #[arg(long, default_value_t = 0.0)]
    l1: f64,
    /// maxent/mce: iterates must stay in ‖θ‖∞ ≤ this (stops divergence when no maximiser exists).
    #[arg(long, default_value_t = TabularSettings::default().theta_bound)]
    theta_bound: f64,
    /// maxent/mce/psi: stop when the best relative residual has not fallen by 1% over this
    /// many iterations (maxent's default 5).
    #[arg(long)]
    patience: Option<usize>,
    /// projection/max-margin: most rounds.
    #[arg(long, default_value_t = TabularSettings::default().rounds)]
    rounds: usize,
    /// maxent/mce/deep-maxent: whether the final state s_H of a finite horizon carries its
    /// reward in the learner's model: `rewarded` (V_H = r, every state of a trajectory counts,
    /// as the lecture's f_ξ; Dcum is matched whole, D_H included) or `unrewarded`
    /// (imitation's Q_{H−1} = r; s_0 .. s_{H−1} are matched). Recorded in the output as
    /// `final_state`.
    #[arg(long, default_value = "rewarded")]
    final_state: FinalState,
    /// Recorded in the output (the tabular learners draw no random numbers).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// deep-maxent only.
    #[command(flatten)]
    checkpoint: super::CheckpointArgs,
}

fn name(algo: Algo) -> &'static str {
    match algo {
        Algo::Maxent => "maxent",
        Algo::Mce => "mce",
        Algo::Projection => "projection",
        Algo::MaxMargin => "max-margin",
        Algo::DeepMaxent => "deep-maxent",
        Algo::Psi => "psi",
    }
}

/// `irl learn psi`: the tabular flags and the regulariser.
#[derive(clap::Args)]
pub struct PsiArgs {
    #[command(flatten)]
    base: Args,
    /// The reward's regulariser ψ: `none` (occupancy matching, a per-state reward), `linear`
    /// (r = Fθ: MCE IRL), `ga` (GAIL's ψ_GA: r = −log D, D = ρ_π/(ρ_π + ρ_T)) or `l2`
    /// (λ/2 ‖r‖²: r = (ρ_T − ρ_π)/λ).
    #[arg(long, default_value = "ga")]
    psi: Psi,
    /// λ: l2's weight (default 1), linear's L2 penalty on θ (default 0).
    #[arg(long)]
    weight: Option<f64>,
}

/// `irl learn psi`: fit the reward and write it to `--out`.
pub fn run_psi(args: PsiArgs, ui: &Ui) -> anyhow::Result<()> {
    if args.base.l2.is_some() || args.base.l1 != 0.0 {
        return Err(crate::ui::bad_input(
            "--l2 / --l1: psi's penalty is ψ itself (--psi l2 --weight λ, or --psi linear --weight λ)",
        ));
    }
    run_with(Algo::Psi, args.base, Some((args.psi, args.weight)), ui)
}

/// `irl learn ALGO` for a tabular learner: fit the reward and write it to `--out`.
pub fn run(algo: Algo, args: Args, ui: &Ui) -> anyhow::Result<()> {
    run_with(algo, args, None, ui)
}

fn run_with(
    algo: Algo,
    args: Args,
    psi: Option<(Psi, Option<f64>)>,
    ui: &Ui,
) -> anyhow::Result<()> {
    let mdp = read_mdp(&args.mdp, args.horizon, args.discount)?;
    let demos = Trajectories::read(&args.demos)?;
    if matches!(args.l2, Some(L2::Auto)) && !matches!(algo, Algo::Mce) {
        return Err(crate::ui::bad_input(format!(
            "--l2 auto: only mce chooses its weight by cross-validation; give {} a number",
            name(algo)
        )));
    }
    let checkpoint = args.checkpoint.get()?;
    if checkpoint.is_some() && !matches!(algo, Algo::DeepMaxent) {
        return Err(crate::ui::bad_input(format!(
            "--checkpoint: only deep-maxent saves itself ({} runs in seconds)",
            name(algo)
        )));
    }
    let defaults = TabularSettings::default();
    let settings = TabularSettings {
        init: args.init,
        // read_mdp applied --horizon / --discount already.
        horizon: None,
        discount: None,
        optimizer: args.optimizer,
        lr: args.lr,
        hidden: args.hidden,
        weight_decay: args.weight_decay,
        max_iters: args.max_iters,
        tol: args.tol,
        l2: args.l2,
        l1: args.l1,
        theta_bound: args.theta_bound,
        patience: args.patience,
        rounds: args.rounds,
        final_state: args.final_state,
        seed: args.seed,
        psi: psi.map_or(defaults.psi, |p| p.0),
        weight: psi.and_then(|p| p.1),
        checkpoint,
    };
    let bar = ui.bar(0, name(algo));
    let mut fit = irl_deep::tabular::fit(name(algo), &mdp, &demos, &settings, &bar)?;
    bar.finish();
    fit.settings["mdp"] = serde_json::json!(args.mdp.display().to_string());
    fit.settings["demos"] = serde_json::json!(args.demos.display().to_string());
    fit.write(&args.out)?;
    Ok(())
}
