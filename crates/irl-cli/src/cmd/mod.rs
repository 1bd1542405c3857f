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
