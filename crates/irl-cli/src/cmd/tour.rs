//! `irl tour --out DIR`: the lecture's data path end to end on built-in defaults.
//!
//! world (objectworld, Levine et al. 2011) → demonstrations from the bounded (soft-optimal)
//! teacher → each tabular learner → metrics → PNG pictures and a Markdown report in DIR.
//! Every file it writes is one a user could have made with the other verbs, so the tour
//! doubles as a worked example of them.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use ndarray::Array1;

use irl::demos::{Teacher, sample, teacher_policy};
use irl::learn::max_margin::MaxMargin;
use irl::learn::maxent::MaxEnt;
use irl::learn::mce::{Mce, MceConfig};
use irl::learn::projection::Projection;
use irl::learn::{Fitted, Learner, OptimConfig};
use irl::metrics::score;
use irl::plan::{FinalState, Keys, PlanConfig, soft_plan_mdp};
use irl::worlds::{ObjectworldConfig, objectworld};
use irl_deep::deep_maxent::DeepMaxEnt;

use crate::plot::{Heatmap, Series, curves, heatmaps};
use crate::ui::{Ui, bad_input};
use irl_deep::tabular::{TabularFit, model_kind};

/// `irl tour`'s flags.
#[derive(clap::Args)]
pub struct Args {
    /// Directory for the files, pictures and `report.md` (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// Seed of the world and of the demonstrations.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Objectworld grid side.
    #[arg(long, default_value_t = 32)]
    size: usize,
    /// Horizon H (actions per demonstration).
    #[arg(long, default_value_t = 50)]
    horizon: usize,
    /// Number of demonstrations.
    #[arg(long, default_value_t = 64)]
    episodes: usize,
}

struct Row {
    name: &'static str,
    fit: Fitted,
    seconds: f64,
    scores: irl::metrics::Scores,
}

/// `irl tour`: run the tour and write its files, pictures and report into `--out`.
pub fn run(args: Args, ui: &Ui) -> Result<()> {
    if args.episodes == 0 || args.horizon == 0 {
        return Err(bad_input("--episodes and --horizon must be at least 1"));
    }
    // 1. The problem.
    let world = objectworld(&ObjectworldConfig {
        size: args.size,
        horizon: Some(args.horizon),
        seed: args.seed,
        ..ObjectworldConfig::default()
    })?;
    let mdp = world.mdp;
    let truth = mdp
        .reward
        .clone()
        .context("objectworld has a true reward")?;

    // 2. Demonstrations from the lecture's bounded teacher.
    let teacher = teacher_policy(&mdp, &truth, &Teacher::default())?;
    let bar = ui.bar(args.episodes as u64, "demos");
    let demos = sample(
        &mdp,
        &teacher,
        args.episodes,
        args.horizon,
        args.seed,
        Some(&truth),
        true,
        &bar,
    )?;
    bar.finish();
    // The directory only once the settings have proved good.
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let dir = args.out.as_path();
    mdp.write_npz(&dir.join("mdp.npz"))?;
    demos.write(&dir.join("demos.npz"))?;

    // 3. The learners, 4. their metrics.
    let learners: Vec<(&'static str, Box<dyn Learner>)> = vec![
        ("maxent", Box::new(MaxEnt::default())),
        ("mce", Box::new(Mce::default())),
        ("mce-l2", Box::new(mce_l2())),
        ("projection", Box::new(Projection::default())),
        ("max-margin", Box::new(MaxMargin::default())),
        ("deep-maxent", Box::new(DeepMaxEnt::default())),
    ];
    let mut rows = Vec::new();
    for (name, learner) in learners {
        let bar = ui.bar(0, name);
        let t0 = Instant::now();
        // (deep-maxent's file carries its network, as `irl learn deep-maxent` writes it)
        let (fit, net) = match name {
            "deep-maxent" => {
                let f = DeepMaxEnt::default().fit_net(&mdp, &demos, &bar)?;
                (f.fitted, Some(f.net))
            }
            _ => (learner.fit(&mdp, &demos, &bar)?, None),
        };
        let seconds = t0.elapsed().as_secs_f64();
        bar.finish();
        let scores = score(&mdp, &fit.reward, Some(&demos), fit.log.final_state)?;
        let file = TabularFit {
            model: model_kind(&mdp, &fit, net.as_ref(), false),
            fitted: fit,
            net,
            seconds,
            settings: serde_json::json!({"algo": name, "source": "irl tour"}),
            seed: args.seed,
        };
        file.write(&dir.join(format!("reward_{name}.npz")))?;
        let fit = file.fitted;
        rows.push(Row {
            name,
            fit,
            seconds,
            scores,
        });
    }

    // 5. Pictures.
    let width = args.size;
    let truth_s = truth.as_slice().context("contiguous reward")?;
    for r in &rows {
        heatmaps(
            &[
                Heatmap {
                    title: format!("{} reward", r.name),
                    values: r.fit.reward.as_slice().context("contiguous reward")?,
                    width,
                },
                Heatmap {
                    title: "true reward".into(),
                    values: truth_s,
                    width,
                },
            ],
            &dir.join(format!("reward_{}.png", r.name)),
        )?;
    }
    let series: Vec<Series> = rows
        .iter()
        .map(|r| Series {
            name: r.name.to_string(),
            points: r
                .fit
                .log
                .curve
                .iter()
                .enumerate()
                .map(|(i, c)| (i as f64, c.residual.max(1e-16).log10()))
                .collect(),
        })
        .collect();
    curves(
        "feature-matching residual",
        "iteration (round)",
        "log10 max|μ_D − μ_π| / max|μ_D|",
        &series,
        &dir.join("curves.png"),
    )?;
    let occupancy = |reward: &Array1<f64>, final_state| -> Result<Array1<f64>> {
        let cfg = PlanConfig {
            final_state,
            keys: Keys {
                dcum: true,
                ..Keys::NONE
            },
            ..PlanConfig::for_mdp(&mdp)
        };
        let plan = soft_plan_mdp(&mdp, reward.as_slice().context("contiguous")?, &cfg)?;
        plan.dcum.context("Dcum was asked for")
    };
    let d_true = occupancy(&truth, FinalState::Unrewarded)?;
    let mce = rows
        .iter()
        .find(|r| r.name == "mce-l2")
        .context("mce-l2 ran")?;
    let d_mce = occupancy(&mce.fit.reward, mce.fit.log.final_state)?;
    heatmaps(
        &[
            Heatmap {
                title: "teacher visitation".into(),
                values: d_true.as_slice().context("contiguous")?,
                width,
            },
            Heatmap {
                title: "visitation under the mce-l2 reward".into(),
                values: d_mce.as_slice().context("contiguous")?,
                width,
            },
        ],
        &dir.join("occupancy.png"),
    )?;

    // 6. The report.
    let report = report(&args, &mdp, &rows);
    irl::io::atomic_write(&dir.join("report.md"), |w| {
        use std::io::Write;
        w.write_all(report.as_bytes())
            .map_err(|e| irl::Error::io(&dir.join("report.md"), e))
    })?;
    if !ui.quiet {
        eprintln!("{report}");
        eprintln!("irl: tour written to {}", dir.display());
    }
    Ok(())
}

/// The L2 penalty of the `mce-l2` row.
const MCE_L2: f64 = 0.01;

/// MCE with a small L2 penalty, `irl learn mce --l2 0.01`.
fn mce_l2() -> Mce {
    Mce {
        config: MceConfig {
            optim: OptimConfig {
                l2: MCE_L2,
                ..OptimConfig::default()
            },
            select_l2: false,
            ..MceConfig::default()
        },
    }
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("–".into(), |x| format!("{x:.4}"))
}

fn report(args: &Args, mdp: &irl::Mdp, rows: &[Row]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# irl tour\n");
    let _ = writeln!(
        s,
        "Objectworld {n}×{n} ({states} states, {actions} actions, {d} features), horizon {h}, \
         {e} demonstrations from the soft-optimal teacher, seed {seed}.\n",
        n = args.size,
        states = mdp.n_states(),
        actions = mdp.n_actions(),
        d = mdp.features.dim(),
        h = args.horizon,
        e = args.episodes,
        seed = args.seed,
    );
    let _ = writeln!(
        s,
        "| learner | EVD | reward Pearson | feature gap | demo NLL | iterations | stop | seconds |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {:.4} | {} | {} | {} | {} | {} | {:.2} |",
            r.name,
            r.scores.evd,
            fmt_opt(r.scores.reward_pearson),
            fmt_opt(r.scores.feature_gap),
            fmt_opt(r.scores.demo_nll),
            r.fit.log.curve.len(),
            r.fit.log.stop,
            r.seconds,
        );
    }
    let _ = writeln!(
        s,
        "\nEVD: expected value difference of the greedy policy for the learned reward, under the \
         true reward (0 is best). `mce` chooses its L2 weight by cross-validated occupancy, \
         among the weights whose bias stays within the demonstrations' standard error (its \
         default, `--l2 auto`); `mce-l2` is `irl learn mce --l2 {MCE_L2}`. A penalty is needed \
         when the features separate the demonstrations from the other behaviours (indicator \
         features often do): the unpenalised likelihood then has no maximiser, and `--l2 0` \
         ends on its θ bound. Files: `mdp.npz`, `demos.npz`, `reward_<learner>.npz`.\n"
    );
    for r in rows {
        let _ = writeln!(s, "![{0} reward](reward_{0}.png)\n", r.name);
    }
    let _ = writeln!(s, "![feature-matching residual](curves.png)\n");
    let _ = writeln!(s, "![visitation](occupancy.png)");
    s
}
