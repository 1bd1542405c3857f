//! Settings from defaults, a TOML file and `--set key=value` flags, for every verb with a
//! settings struct (`irl train`, `irl learn gail|airl|bc|dagger`): one merge, one error format
//! (the first user key that fails, and where it came from).
//!
//! The learners on a simulator have two structs: their own (top-level keys) and their
//! generator's (PPO / TRPO keys under a `[generator]` table in the file, `--set
//! generator.KEY=VALUE` on the command line); [`split_generator`] separates the two.

use std::path::Path;

use anyhow::Result;
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::ui::bad_input;

pub use irl_deep::settings::{Layers, merge, one_line, split_generator};

/// The layers of a `--config` file and of the `--set` flags, in that order. A file may hold
/// its keys at the top level or under one `[what]` table.
pub fn layers(file: Option<&Path>, sets: &[String], what: &str) -> Result<Layers> {
    let mut out = Layers::new();
    if let Some(path) = file {
        let text = std::fs::read_to_string(path).map_err(|e| irl::Error::io(path, e))?;
        let user: toml::Table = toml::from_str(&text).map_err(|e| {
            bad_input(format!(
                "{}: not a TOML table of settings: {}",
                path.display(),
                one_line(&e.to_string())
            ))
        })?;
        let user = match user.get(what) {
            Some(toml::Value::Table(t)) if user.len() == 1 => t.clone(),
            _ => user,
        };
        out.push((user, path.display().to_string()));
    }
    for s in sets {
        let (k, v) = s
            .split_once('=')
            .ok_or_else(|| bad_input(format!("--set {s}: expected KEY=VALUE")))?;
        let k = k.trim();
        let parsed: toml::Table = toml::from_str(&format!("{k} = {v}"))
            .or_else(|_| toml::from_str(&format!("{k} = {:?}", v.trim())))
            .map_err(|e| {
                bad_input(format!(
                    "--set {s}: not a TOML value: {}",
                    one_line(&e.to_string())
                ))
            })?;
        out.push((parsed, format!("--set {s}")));
    }
    Ok(out)
}

/// `defaults`, overridden by the file's keys, then by the `--set` pairs (interfaces §7).
pub fn merged<C: Serialize + DeserializeOwned>(
    defaults: &C,
    file: Option<&std::path::PathBuf>,
    sets: &[String],
    what: &str,
) -> Result<C> {
    Ok(merge(
        defaults,
        layers(file.map(|p| p.as_path()), sets, what)?,
        what,
    )?)
}
