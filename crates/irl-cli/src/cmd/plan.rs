//! `irl plan`: soft planning (control as inference) on a tabular MDP file, interfaces §2.

use std::path::PathBuf;

use anyhow::Result;
use ndarray::Ix2;

use irl::io::{read_npy_f64, write_npz};
use irl::plan::{Keys, Method, PlanConfig, soft_plan};
use irl::{Error, Mdp};

use crate::ui::{Ui, bad_input};

/// Soft value iteration (causal or MaxEnt), the soft-optimal policy and its state occupancy.
#[derive(clap::Args)]
pub struct Args {
    /// The MDP file (.npz, interfaces §1).
    #[arg(long)]
    mdp: PathBuf,
    /// Reward r(s): a .npy of shape (S,) or an .npz with key `reward`; default: the MDP's
    /// `reward_matrix`.
    #[arg(long)]
    reward: Option<PathBuf>,
    /// Finite horizon H (number of actions), overriding the file's; `inf` for the
    /// infinite-horizon discounted problem.
    #[arg(long)]
    horizon: Option<String>,
    /// Discount γ in [0, 1], overriding the file's.
    #[arg(long)]
    discount: Option<f64>,
    /// `causal` (maximum causal entropy) or `maxent` (the Z recursion; needs γ = 1).
    #[arg(long, default_value = "causal")]
    method: String,
    /// Reference policy π0 (S, A) .npy weighting the actions (default: counting measure).
    #[arg(long)]
    reference_policy: Option<PathBuf>,
    /// Outputs to write, comma-separated among V, Q, pi, D, Dcum (default: all; no D for
    /// the infinite horizon).
    #[arg(long)]
    keys: Option<String>,
    /// Finite horizon: `unrewarded` (Q_{H−1} = r, interfaces §2, imitation's) or `rewarded`
    /// (V_H = r: the final state's reward counts, as the likelihood learners model it; plan
    /// with it to reproduce a reward file whose `final_state` is `rewarded`).
    #[arg(long, default_value = "unrewarded")]
    final_state: irl::plan::FinalState,
    /// Infinite horizon: convergence tolerance on V and Dcum.
    #[arg(long, default_value_t = 1e-10)]
    tol: f64,
    /// The output .npz.
    #[arg(long)]
    out: PathBuf,
}

/// `irl plan`: plan on the MDP and write the results to `--out`.
pub fn run(args: Args, ui: &Ui) -> Result<()> {
    let method: Method = args.method.parse()?;
    if !(args.tol.is_finite() && args.tol > 0.0) {
        return Err(bad_input(format!(
            "--tol {}: expected a positive number",
            args.tol
        )));
    }
    let mdp = Mdp::read_npz(&args.mdp)?;
    let reward = match &args.reward {
        Some(p) => super::reward_in::read_reward(p, &mdp, &args.mdp, ui)?.0,
        None => mdp.reward.clone().ok_or_else(|| {
            bad_input(format!(
                "{}: no `reward_matrix` in the MDP file, and no --reward given",
                args.mdp.display()
            ))
        })?,
    };
    let reference = match &args.reference_policy {
        Some(p) => {
            let r = read_npy_f64::<Ix2>(p)?;
            // Checked here, where the file's name is known (the planner checks it again).
            irl::plan::log_weights(r.view(), mdp.n_states(), mdp.n_actions())
                .map_err(|e| Error::Invalid(format!("{}: {e}", p.display())))?;
            Some(r)
        }
        None => None,
    };
    let mut cfg = PlanConfig::for_mdp(&mdp);
    cfg.method = method;
    cfg.tol = args.tol;
    cfg.final_state = args.final_state;
    if let Some(h) = &args.horizon {
        cfg.horizon = match h.as_str() {
            "inf" | "none" => None,
            _ => match h.parse::<usize>() {
                Ok(h) if h >= 1 => Some(h),
                _ => {
                    return Err(bad_input(format!(
                        "--horizon {h}: expected a positive number of steps or `inf`"
                    )));
                }
            },
        };
    }
    if let Some(g) = args.discount {
        if !(0.0..=1.0).contains(&g) {
            return Err(bad_input(format!(
                "--discount {g}: expected a number in [0, 1]"
            )));
        }
        cfg.discount = g;
    }
    cfg.keys = match &args.keys {
        Some(k) => Keys::parse(k)?,
        None if cfg.horizon.is_none() => Keys {
            d: false,
            ..Keys::ALL
        },
        None => Keys::ALL,
    };
    cfg.reference = reference.as_ref().map(|r| r.view());
    let bar = ui.bar(0, "plan");
    let init = mdp.initial.as_slice().unwrap_or_default();
    let plan = soft_plan(
        &mdp.transitions,
        reward.as_slice().unwrap_or_default(),
        init,
        &cfg,
        &bar,
    )?;
    bar.finish();
    let stationary = plan.horizon.is_none();
    write_npz(&args.out, |o| {
        if let Some(v) = &plan.v {
            if stationary {
                o.add("V", &v.row(0))?;
            } else {
                o.add("V", v)?;
            }
        }
        for (key, x) in [("Q", &plan.q), ("pi", &plan.pi)] {
            if let Some(x) = x {
                if stationary {
                    o.add(key, &x.index_axis(ndarray::Axis(0), 0))?;
                } else {
                    o.add(key, x)?;
                }
            }
        }
        if let Some(d) = &plan.d {
            o.add("D", d)?;
        }
        if let Some(c) = &plan.dcum {
            o.add("Dcum", c)?;
        }
        Ok(())
    })?;
    // The process ends next: leave the memory to its exit, which frees it in one go, rather
    // than unmapping each array while rayon's threads still run (docs/design/defaults.md).
    std::mem::forget((mdp, plan));
    Ok(())
}
