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
//! mce's `--l2 auto` (its default) writes the weight chosen (`l2`) and the candidates'
//! held-out negative log-likelihood per action (`l2_candidates`, `l2_heldout_nll`).

use std::path::PathBuf;

use clap::ValueEnum;
use ndarray::Array1;

use super::eval::read_mdp;
use crate::ui::Ui;
use irl::demos::Trajectories;
use irl::learn::max_margin::{MaxMargin, MaxMarginConfig};
use irl::learn::maxent::{MaxEnt, MaxEntConfig};
use irl::learn::mce::{Mce, MceConfig};
use irl::learn::projection::{Projection, ProjectionConfig};
use irl::learn::psi::{Psi, PsiConfig, PsiLearner};
use irl::learn::{InitDist, Learner, OptimConfig, Optimizer};
use irl::plan::FinalState;
use irl_deep::deep_maxent::{DeepMaxEnt, DeepMaxEntConfig};

/// The tabular learners.
#[derive(Clone, Copy, Debug)]
pub enum Algo {
    Maxent,
    Mce,
    Projection,
    MaxMargin,
    DeepMaxent,
    Psi,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum Init {
    /// The MDP's `initial_state_dist`.
    Mdp,
    /// The demonstrations' empirical first-state distribution.
    Demos,
}

/// `--l2 auto|λ`.
#[derive(Clone, Copy, Debug)]
enum L2 {
    Auto,
    Fixed(f64),
}

impl std::str::FromStr for L2 {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "auto" {
            return Ok(L2::Auto);
        }
        s.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && *v >= 0.0)
            .map(L2::Fixed)
            .ok_or_else(|| format!("expected `auto` or a finite number ≥ 0, got `{s}`"))
    }
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum Opt {
    /// L-BFGS with a Moré–Thuente line search (argmin).
    Lbfgs,
    /// Adam.
    Adam,
    /// Plain gradient ascent.
    Gd,
}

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
    #[arg(long, value_enum)]
    init: Option<Init>,
    /// Override the file's horizon H.
    #[arg(long)]
    horizon: Option<usize>,
    /// Override the file's discount γ.
    #[arg(long)]
    discount: Option<f64>,
    /// maxent/mce: ascent method.
    #[arg(long, value_enum, default_value_t = Opt::Lbfgs)]
    optimizer: Opt,
    /// Step size: maxent/mce with adam / gd (default 0.05); deep-maxent's Adam (default 0.01).
    #[arg(long)]
    lr: Option<f64>,
    /// deep-maxent: hidden layer widths of the reward network, e.g. `32,32`.
    #[arg(long, value_delimiter = ',', default_values_t = [32usize, 32])]
    hidden: Vec<usize>,
    /// deep-maxent: L2 weight decay on the network parameters.
    #[arg(long, default_value_t = 1e-2)]
    weight_decay: f64,
    /// maxent/mce/psi/deep-maxent: most iterations (default 500; psi 2000).
    #[arg(long)]
    max_iters: Option<usize>,
    /// Relative tolerance (maxent/mce: feature matching; psi: the gradient, default 1e-6;
    /// projection/max-margin: margin).
    #[arg(long)]
    tol: Option<f64>,
    /// maxent/mce: L2 penalty λ (objective − λ/2 ‖θ‖²), or `auto` (mce's default): the λ of
    /// {10, 1, 0.1, 0.01, 0.001, 0} whose fit on 3/4 of the demonstrations best predicts the
    /// other quarter's actions.
    #[arg(long)]
    l2: Option<L2>,
    /// maxent/mce: L1 penalty λ (objective − λ ‖θ‖₁).
    #[arg(long, default_value_t = 0.0)]
    l1: f64,
    /// maxent/mce: iterates must stay in ‖θ‖∞ ≤ this (stops divergence when no maximiser exists).
    #[arg(long, default_value_t = 100.0)]
    theta_bound: f64,
    /// maxent/mce/psi: stop when the best relative residual has not fallen by 1% over this
    /// many iterations (maxent's default 5).
    #[arg(long)]
    patience: Option<usize>,
    /// projection/max-margin: most rounds.
    #[arg(long, default_value_t = 100)]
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

pub fn run_psi(args: PsiArgs, ui: &Ui) -> anyhow::Result<()> {
    if args.base.l2.is_some() || args.base.l1 != 0.0 {
        return Err(crate::ui::bad_input(
            "--l2 / --l1: psi's penalty is ψ itself (--psi l2 --weight λ, or --psi linear --weight λ)",
        ));
    }
    run_with(Algo::Psi, args.base, Some((args.psi, args.weight)), ui)
}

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
            "--l2 auto: only mce chooses its weight by held-out likelihood; give {} a number",
            name(algo)
        )));
    }
    let init = match args.init.unwrap_or(match algo {
        Algo::Mce | Algo::DeepMaxent => Init::Demos,
        _ => Init::Mdp,
    }) {
        Init::Mdp => InitDist::Mdp,
        Init::Demos => InitDist::Demos,
    };
    let optim = OptimConfig {
        optimizer: match args.optimizer {
            Opt::Lbfgs => Optimizer::Lbfgs { memory: 10 },
            Opt::Adam => Optimizer::Adam {
                lr: args.lr.unwrap_or(0.05),
            },
            Opt::Gd => Optimizer::Gradient {
                lr: args.lr.unwrap_or(0.05),
            },
        },
        max_iters: args.max_iters.unwrap_or(match algo {
            Algo::Psi => PsiConfig::default().optim.max_iters,
            _ => OptimConfig::default().max_iters,
        }),
        tol: args.tol.unwrap_or(match algo {
            Algo::Psi => PsiConfig::default().optim.tol,
            _ => OptimConfig::default().tol,
        }),
        l2: match args.l2 {
            Some(L2::Fixed(v)) => v,
            _ => 0.0,
        },
        l1: args.l1,
        theta_bound: args.theta_bound,
        patience: match algo {
            Algo::Maxent => args.patience.or(MaxEntConfig::default().optim.patience),
            _ => args.patience,
        },
    };
    let deep_config = DeepMaxEntConfig {
        hidden: args.hidden.clone(),
        lr: args.lr.unwrap_or(DeepMaxEntConfig::default().lr),
        weight_decay: args.weight_decay,
        iterations: args.max_iters.unwrap_or(OptimConfig::default().max_iters),
        tol: args.tol.unwrap_or(DeepMaxEntConfig::default().tol),
        init,
        seed: args.seed,
        final_state: args.final_state,
        ..DeepMaxEntConfig::default()
    };
    let learner: Box<dyn Learner> = match algo {
        Algo::Maxent => Box::new(MaxEnt {
            config: MaxEntConfig {
                optim: optim.clone(),
                init,
                final_state: args.final_state,
            },
        }),
        Algo::Mce => Box::new(Mce {
            config: MceConfig {
                optim: optim.clone(),
                select_l2: !matches!(args.l2, Some(L2::Fixed(_))),
                init,
                final_state: args.final_state,
            },
        }),
        Algo::Projection => Box::new(Projection {
            config: ProjectionConfig {
                max_rounds: args.rounds,
                tol: args.tol.unwrap_or(ProjectionConfig::default().tol),
                init,
            },
        }),
        Algo::MaxMargin => Box::new(MaxMargin {
            config: MaxMarginConfig {
                max_rounds: args.rounds,
                tol: args.tol.unwrap_or(MaxMarginConfig::default().tol),
                init,
            },
        }),
        Algo::DeepMaxent => Box::new(DeepMaxEnt {
            config: deep_config.clone(),
        }),
        Algo::Psi => {
            let (psi, weight) = psi.expect("psi's settings");
            Box::new(PsiLearner {
                config: PsiConfig {
                    psi,
                    weight,
                    optim: optim.clone(),
                    init,
                    final_state: args.final_state,
                },
            })
        }
    };
    let bar = ui.bar(optim.max_iters as u64, name(algo));
    let start = std::time::Instant::now();
    // deep-maxent also returns its network, written beside the reward.
    let (fit, net) = match algo {
        Algo::DeepMaxent => {
            let deep = DeepMaxEnt {
                config: deep_config,
            };
            let f = deep.fit_net(&mdp, &demos, &bar)?;
            (f.fitted, Some(f.net))
        }
        _ => (learner.fit(&mdp, &demos, &bar)?, None),
    };
    let seconds = start.elapsed().as_secs_f64();
    bar.finish();
    let settings = serde_json::json!({
        "algo": name(algo),
        "init": format!("{:?}", init).to_lowercase(),
        "optimizer": format!("{:?}", args.optimizer).to_lowercase(),
        "lr": args.lr, "hidden": args.hidden, "weight_decay": args.weight_decay, "max_iters": optim.max_iters, "tol": optim.tol, "l2": fit.log.l2.unwrap_or(optim.l2), "l1": args.l1,
        "theta_bound": args.theta_bound, "rounds": args.rounds, "final_state": fit.log.final_state.to_string(),
        "psi": psi.map(|p| p.0.name()), "weight": psi.and_then(|p| p.1),
        "horizon": mdp.horizon, "discount": mdp.discount,
        "mdp": args.mdp.display().to_string(), "demos": args.demos.display().to_string(),
    })
    .to_string();
    let per_state = psi.is_some_and(|(p, _)| p != Psi::Linear);
    let model = model_kind(&mdp, &fit, net.as_ref(), per_state);
    write_fitted(
        &args.out,
        &fit,
        net.as_ref(),
        model,
        args.seed,
        seconds,
        &settings,
    )?;
    Ok(())
}

/// The file's `model` (see [`super::reward_in`]): `network` with deep-maxent's net, `linear`
/// for θ over dense features, else `table` (one-hot features, a per-state reward).
pub fn model_kind(
    mdp: &irl::Mdp,
    fit: &irl::learn::Fitted,
    net: Option<&irl_deep::nn::Mlp>,
    per_state: bool,
) -> &'static str {
    match (net, &mdp.features) {
        (Some(_), _) => "network",
        (None, irl::Features::Dense(f)) if !per_state && fit.theta.len() == f.ncols() => "linear",
        _ => "table",
    }
}

/// Write a fitted reward (the keys of the module doc) to `path`, atomically.
pub fn write_fitted(
    path: &std::path::Path,
    fit: &irl::learn::Fitted,
    net: Option<&irl_deep::nn::Mlp>,
    model: &str,
    seed: u64,
    seconds: f64,
    settings: &str,
) -> irl::Result<()> {
    let log = &fit.log;
    let curve =
        |f: fn(&irl::learn::Record) -> f64| log.curve.iter().map(f).collect::<Array1<f64>>();
    irl::io::write_npz(path, |o| {
        o.add("reward", &fit.reward)?;
        o.add("theta", &fit.theta)?;
        o.add("curve_objective", &curve(|r| r.objective))?;
        o.add("curve_residual", &curve(|r| r.residual))?;
        o.add("curve_theta_norm", &curve(|r| r.theta_norm))?;
        o.add_scalar("residual", log.residual)?;
        o.add_scalar("matched", log.matched)?;
        o.add_scalar("iterations", log.curve.len() as i64)?;
        o.add_scalar("evaluations", log.evaluations as i64)?;
        o.add_scalar("seed", seed as i64)?;
        o.add_scalar("seconds", seconds)?;
        if let Some(l2) = log.l2 {
            o.add_scalar("l2", l2)?;
        }
        if let Some(sel) = &log.l2_selection {
            o.add(
                "l2_candidates",
                &sel.iter().map(|c| c.0).collect::<Array1<f64>>(),
            )?;
            o.add(
                "l2_heldout_nll",
                &sel.iter().map(|c| c.1).collect::<Array1<f64>>(),
            )?;
        }
        if let Some(m) = &log.mixture {
            o.add("mixture", &Array1::from(m.clone()))?;
        }
        if let Some(net) = net {
            for i in 0..net.n_layers() {
                o.add(&format!("layers.{i}.weight"), &net.weight(i))?;
                o.add(&format!("layers.{i}.bias"), &net.bias(i))?;
            }
        }
        o.add("stop", &Array1::from(log.stop.to_string().into_bytes()))?;
        o.add(
            "final_state",
            &Array1::from(log.final_state.to_string().into_bytes()),
        )?;
        o.add("model", &Array1::from(model.as_bytes().to_vec()))?;
        o.add("settings", &Array1::from(settings.as_bytes().to_vec()))
    })
}
