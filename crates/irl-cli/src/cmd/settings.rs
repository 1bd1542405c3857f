//! Settings from defaults, a TOML file and `--set key=value` flags, for every verb with a
//! settings struct (`irl train`, `irl learn gail|airl|bc|dagger`): one merge, one error format
//! (the first user key that fails, and where it came from).
//!
//! The learners on a simulator have two structs: their own (top-level keys) and their
//! generator's (PPO / TRPO keys under a `[generator]` table in the file, `--set
//! generator.KEY=VALUE` on the command line); [`split_generator`] separates the two.

use std::path::Path;

use anyhow::{Context, Result};
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::ui::bad_input;

/// User settings: tables of keys with where each came from (a file, or one `--set` flag).
pub type Layers = Vec<(toml::Table, String)>;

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

/// The learner's layers and its generator's (`[generator]` in a file, `generator.KEY` in a
/// `--set`).
pub fn split_generator(layers: Layers) -> (Layers, Layers) {
    let (mut own, mut generator) = (Layers::new(), Layers::new());
    for (mut t, from) in layers {
        if let Some(toml::Value::Table(g)) = t.remove("generator") {
            generator.push((g, from.clone()));
        }
        if !t.is_empty() {
            own.push((t, from));
        }
    }
    (own, generator)
}

/// `defaults`, overridden by the file's keys, then by the `--set` pairs (interfaces §7).
pub fn merged<C: Serialize + DeserializeOwned>(
    defaults: &C,
    file: Option<&std::path::PathBuf>,
    sets: &[String],
    what: &str,
) -> Result<C> {
    merge(
        defaults,
        layers(file.map(|p| p.as_path()), sets, what)?,
        what,
    )
}

/// `defaults` overridden by each layer in order; an error names the first user key that fails
/// on its own and where it came from.
pub fn merge<C: Serialize + DeserializeOwned>(
    defaults: &C,
    layers: Layers,
    what: &str,
) -> Result<C> {
    let base = toml::Table::try_from(defaults).context("serialising the defaults")?;
    let mut table = base.clone();
    let mut user_keys: Vec<(String, String)> = Vec::new();
    for (t, from) in layers {
        for (k, v) in t {
            user_keys.push((k.clone(), from.clone()));
            table.insert(k, v);
        }
    }
    let parse = |t: &toml::Table| -> std::result::Result<C, String> {
        let text = toml::to_string(t).map_err(|e| e.to_string())?;
        toml::from_str::<C>(&text).map_err(|e| one_line(&e.to_string()))
    };
    parse(&table).map_err(|e| {
        for (k, from) in &user_keys {
            let mut t = base.clone();
            if let Some(v) = table.get(k) {
                t.insert(k.clone(), v.clone());
            }
            if let Err(e1) = parse(&t) {
                return bad_input(format!("{from}: {what} setting `{k}`: {e1}"));
            }
        }
        bad_input(format!("{what} settings: {e}"))
    })
}

/// A multi-line parser message as one line (the detail is the last non-empty line).
pub fn one_line(e: &str) -> String {
    let lines: Vec<&str> = e.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
    match lines.as_slice() {
        [] => String::new(),
        [one] => one.to_string(),
        [first, .., last] => format!("{first}: {last}"),
    }
}
