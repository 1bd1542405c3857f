//! One file per verb: its clap arguments and a `run` that calls the library.

pub mod demos;
pub mod env;
pub mod eval;
pub mod evaluate;
pub mod learn;
pub mod learn_imitation;
pub mod learn_tabular;
pub mod plan;
pub mod plot;
pub mod reward_in;
pub mod rollout;
pub mod settings;
pub mod simulate;
pub mod tour;
pub mod train;

/// Write a CSV file (a header line, then the rows) atomically: the learning curves of
/// `--log FILE.csv`.
pub fn write_csv(path: &std::path::Path, header: &str, rows: &[String]) -> anyhow::Result<()> {
    let mut text = String::with_capacity(64 * (rows.len() + 1));
    text.push_str(header);
    text.push('\n');
    for r in rows {
        text.push_str(r);
        text.push('\n');
    }
    irl::io::atomic_write(path, |w| {
        use std::io::Write;
        w.write_all(text.as_bytes())
            .map_err(|e| irl::Error::io(path, e))
    })?;
    Ok(())
}

/// The result line's evaluation fields of an on-policy run that evaluated its policy
/// ([`eval_fields_of`]).
pub fn eval_fields(
    line: &mut serde_json::Value,
    trained: &irl_deep::rl::Trained,
    algo: &irl_deep::rl::OnPolicy,
    out: &std::path::Path,
    env: &str,
    seed: u64,
) -> anyhow::Result<()> {
    let last = trained.log.iter().rev().find_map(|r| r.eval);
    eval_fields_of(
        line,
        algo.eval_episodes(),
        last,
        trained.best,
        out,
        env,
        seed,
    )
}

/// The result line's evaluation fields of a run that evaluated its policy (`episodes` per
/// evaluation; None: it did not): `eval_mean_return` / `eval_std_return` (the log's last
/// evaluation, `last`), with `keep_best` `best_eval_steps` / `best_eval_mean_return` (the
/// policy kept, `best`), and `saved_eval_mean_return` / `saved_eval_std_return`: the file
/// written to `out`, read back and run on the same episodes, so the line says what the file
/// does.
pub fn eval_fields_of(
    line: &mut serde_json::Value,
    episodes: Option<usize>,
    last: Option<(f64, f64)>,
    best: Option<(u64, f64)>,
    out: &std::path::Path,
    env: &str,
    seed: u64,
) -> anyhow::Result<()> {
    let Some(episodes) = episodes else {
        return Ok(());
    };
    let json = |x: f64| x.is_finite().then_some(x);
    if let Some((m, s)) = last {
        line["eval_mean_return"] = serde_json::json!(json(m));
        line["eval_std_return"] = serde_json::json!(json(s));
    }
    if let Some((steps, m)) = best {
        line["best_eval_steps"] = serde_json::json!(steps);
        line["best_eval_mean_return"] = serde_json::json!(json(m));
    }
    let (policy, _) = irl_deep::policy::Policy::load(out)?;
    let (m, s) = irl_deep::rl::evaluation::evaluate(&policy, env, episodes, seed)?;
    line["saved_eval_mean_return"] = serde_json::json!(json(m));
    line["saved_eval_std_return"] = serde_json::json!(json(s));
    Ok(())
}

/// `--checkpoint DIR`, `--checkpoint-every N`, `--resume`: what the long learners take.
#[derive(clap::Args, Debug, Clone)]
pub struct CheckpointArgs {
    /// Save the run's whole state to DIR/checkpoint.npz (atomically) every few updates, so
    /// that `--resume` can go on after a kill with the same final bytes.
    #[arg(long, value_name = "DIR")]
    checkpoint: Option<std::path::PathBuf>,
    /// Updates (rollouts; bc: epochs; dagger: rounds; deep-maxent: steps; sac: thousands of
    /// environment steps) between checkpoints.
    #[arg(long, value_name = "N", default_value_t = 10, requires = "checkpoint")]
    checkpoint_every: u64,
    /// Go on from DIR's checkpoint, made by a run with the same flags, settings, seed and data.
    #[arg(long, requires = "checkpoint")]
    resume: bool,
}

impl CheckpointArgs {
    /// The library's checkpoint settings (None without `--checkpoint`), validated.
    pub fn get(&self) -> anyhow::Result<Option<irl_deep::checkpoint::Checkpoint>> {
        let Some(dir) = &self.checkpoint else {
            return Ok(None);
        };
        if self.checkpoint_every == 0 {
            return Err(crate::ui::bad_input(
                "--checkpoint-every 0: expected at least 1 update between checkpoints",
            ));
        }
        if dir.exists() && !dir.is_dir() {
            return Err(crate::ui::bad_input(format!(
                "--checkpoint {}: exists and is not a directory",
                dir.display()
            )));
        }
        Ok(Some(irl_deep::checkpoint::Checkpoint {
            dir: dir.clone(),
            every: self.checkpoint_every,
            resume: self.resume,
        }))
    }
}
