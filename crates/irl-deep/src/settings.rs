//! Settings as layers over defaults: the learners' structs (`PpoConfig`, `GailConfig`, ...)
//! overridden by tables of keys, the first failing key named with where it came from. The
//! command line's `--config` file and `--set` flags and Python's keyword arguments are such
//! layers, so both refuse the same values with the same message.
//!
//! The learners on a simulator have two structs: their own (top-level keys) and their
//! generator's (PPO / TRPO keys under a `generator` table); [`split_generator`] separates the
//! two.

use serde::Serialize;
use serde::de::DeserializeOwned;

use irl::{Error, Result};

use crate::rl::{OnPolicy, PpoConfig, TrpoConfig};

/// User settings: tables of keys with where each came from (a file, one `--set` flag, a
/// keyword argument).
pub type Layers = Vec<(toml::Table, String)>;

/// The learner's layers and its generator's (the `generator` table of each layer).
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

/// `defaults` overridden by each layer in order; an error names the first user key that fails
/// on its own and where it came from.
pub fn merge<C: Serialize + DeserializeOwned>(
    defaults: &C,
    layers: Layers,
    what: &str,
) -> Result<C> {
    let base = toml::Table::try_from(defaults)
        .map_err(|e| Error::Numeric(format!("serialising the {what} defaults: {e}")))?;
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
                return Error::invalid(format!("{from}: {what} setting `{k}`: {e1}"));
            }
        }
        Error::invalid(format!("{what} settings: {e}"))
    })
}

/// The on-policy optimiser `name` (`trpo` or `ppo`) with `env_id`'s tuned defaults, then
/// `layers` (a learner's generator: the `[generator]` tables).
pub fn on_policy(name: &str, env_id: &str, layers: Layers) -> Result<OnPolicy> {
    Ok(match name {
        "trpo" => OnPolicy::Trpo(merge(&TrpoConfig::for_env(env_id), layers, "generator")?),
        "ppo" => OnPolicy::Ppo(merge(&PpoConfig::for_env(env_id), layers, "generator")?),
        _ => {
            return Err(Error::invalid(format!(
                "generator `{name}`: expected trpo or ppo"
            )));
        }
    })
}

/// A learner's settings and its generator's as the TOML its output files record: the
/// learner's keys, then the generator's under `[generator]`.
pub fn toml_with_generator<C: Serialize>(cfg: &C, generator: &OnPolicy) -> Result<String> {
    let text = |e: toml::ser::Error| Error::Numeric(format!("settings as TOML: {e}"));
    let g = match generator {
        OnPolicy::Trpo(c) => toml::to_string(c),
        OnPolicy::Ppo(c) => toml::to_string(c),
    }
    .map_err(text)?;
    Ok(format!(
        "{}\n[generator]\n{g}",
        toml::to_string(cfg).map_err(text)?
    ))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize, serde::Deserialize, Debug, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct C {
        a: f64,
        b: usize,
    }

    fn layer(text: &str, from: &str) -> (toml::Table, String) {
        (toml::from_str(text).unwrap(), from.to_string())
    }

    #[test]
    fn later_layers_win_and_the_failing_key_is_named() {
        let d = C { a: 1.0, b: 2 };
        let c = merge(&d, vec![layer("a = 3.0", "f"), layer("a = 4.0", "g")], "x").unwrap();
        assert_eq!(c, C { a: 4.0, b: 2 });
        let e = merge(&d, vec![layer("a = 3.0\nb = -1", "file.toml")], "x").unwrap_err();
        let e = e.to_string();
        assert!(e.starts_with("file.toml: x setting `b`:"), "{e}");
        let e = merge(&d, vec![layer("c = 1", "--set c=1")], "x").unwrap_err();
        assert!(e.to_string().contains("`c`"), "{e}");
    }

    #[test]
    fn generator_keys_split_off() {
        let (own, generator) = split_generator(vec![layer("a = 1\n[generator]\nb = 2", "f")]);
        assert_eq!(own[0].0.len(), 1);
        assert_eq!(generator[0].0["b"].as_integer(), Some(2));
    }
}
