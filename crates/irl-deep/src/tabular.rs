//! Every tabular learner by its name, from one settings struct: what `irl learn
//! maxent|mce|projection|max-margin|deep-maxent|psi` and Python's `irl.learn` both call, so the
//! two give the same reward bytes for the same inputs.
//!
//! [`TabularSettings`] holds the command line's flags under the same names (Python's keyword
//! arguments, `max_iters=200`); [`fit`] checks them, builds the learner and runs it;
//! [`TabularFit::write`] writes the reward file (interfaces §4: `reward`, `theta`, the curves,
//! `stop`, `final_state`, `model`, `settings` as JSON, ...).

use std::fmt;
use std::str::FromStr;
use std::time::Instant;

use ndarray::Array1;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use irl::demos::Trajectories;
use irl::learn::max_margin::{MaxMargin, MaxMarginConfig};
use irl::learn::maxent::{MaxEnt, MaxEntConfig};
use irl::learn::mce::{Mce, MceConfig};
use irl::learn::projection::{Projection, ProjectionConfig};
use irl::learn::psi::{Psi, PsiConfig, PsiLearner};
use irl::learn::{Fitted, InitDist, Learner, OptimConfig, Optimizer};
use irl::plan::FinalState;
use irl::{Error, Features, Mdp, Progress, Result};

use crate::deep_maxent::{DeepMaxEnt, DeepMaxEntConfig};
use crate::nn::Mlp;

/// The tabular learners, by their command-line names.
pub const ALGOS: [&str; 6] = [
    "maxent",
    "mce",
    "projection",
    "max-margin",
    "deep-maxent",
    "psi",
];

/// `init`: the initial distribution to plan from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Init(pub InitDist);

impl FromStr for Init {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "mdp" => Ok(Init(InitDist::Mdp)),
            "demos" => Ok(Init(InitDist::Demos)),
            _ => Err(format!("expected `mdp` or `demos`, got `{s}`")),
        }
    }
}

impl fmt::Display for Init {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self.0 {
            InitDist::Mdp => "mdp",
            InitDist::Demos => "demos",
        })
    }
}

/// `optimizer`: the ascent of maxent / mce / psi.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Opt {
    /// L-BFGS with a Moré–Thuente line search (argmin).
    #[default]
    Lbfgs,
    /// Adam.
    Adam,
    /// Plain gradient ascent.
    Gd,
}

impl FromStr for Opt {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "lbfgs" => Ok(Opt::Lbfgs),
            "adam" => Ok(Opt::Adam),
            "gd" => Ok(Opt::Gd),
            _ => Err(format!("expected `lbfgs`, `adam` or `gd`, got `{s}`")),
        }
    }
}

impl fmt::Display for Opt {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Opt::Lbfgs => "lbfgs",
            Opt::Adam => "adam",
            Opt::Gd => "gd",
        })
    }
}

/// `l2`: a fixed L2 weight λ ≥ 0, or `auto` (mce: chosen by cross-validation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum L2 {
    /// mce's default: the λ of [`irl::learn::mce::L2_GRID`] chosen by cross-validated
    /// occupancy, among those whose bias stays within the demonstrations' standard error
    /// ([`irl::learn::mce::select_l2`]).
    Auto,
    /// This weight.
    Fixed(f64),
}

impl FromStr for L2 {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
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

impl Serialize for L2 {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            L2::Auto => s.serialize_str("auto"),
            L2::Fixed(v) => s.serialize_f64(*v),
        }
    }
}

impl<'de> Deserialize<'de> for L2 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Num(f64),
            Text(String),
        }
        let text = match Raw::deserialize(d)? {
            Raw::Num(v) => v.to_string(),
            Raw::Text(t) => t,
        };
        text.parse().map_err(serde::de::Error::custom)
    }
}

/// Serde through `FromStr` / `Display`, for the settings that are names.
mod by_name {
    use super::*;

    pub fn serialize<T: fmt::Display, S: Serializer>(
        v: &T,
        s: S,
    ) -> std::result::Result<S::Ok, S::Error> {
        s.collect_str(v)
    }

    pub fn deserialize<'de, T, D>(d: D) -> std::result::Result<T, D::Error>
    where
        T: FromStr,
        T::Err: fmt::Display,
        D: Deserializer<'de>,
    {
        String::deserialize(d)?
            .parse()
            .map_err(serde::de::Error::custom)
    }

    pub mod option {
        use super::*;

        pub fn serialize<T: fmt::Display, S: Serializer>(
            v: &Option<T>,
            s: S,
        ) -> std::result::Result<S::Ok, S::Error> {
            match v {
                Some(v) => s.collect_str(v),
                None => s.serialize_none(),
            }
        }

        pub fn deserialize<'de, T, D>(d: D) -> std::result::Result<Option<T>, D::Error>
        where
            T: FromStr,
            T::Err: fmt::Display,
            D: Deserializer<'de>,
        {
            Option::<String>::deserialize(d)?
                .map(|s| s.parse().map_err(serde::de::Error::custom))
                .transpose()
        }
    }
}

/// The settings of every tabular learner (each uses its own; the defaults are the command
/// line's). Names as on the command line with `_` for `-`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TabularSettings {
    /// Initial distribution to plan from: `mdp` or `demos` (default: `demos` for mce and
    /// deep-maxent, `mdp` for the others).
    #[serde(with = "by_name::option")]
    pub init: Option<Init>,
    /// Override the MDP's horizon H (≥ 1).
    pub horizon: Option<usize>,
    /// Override the MDP's discount γ ∈ [0, 1].
    pub discount: Option<f64>,
    /// maxent / mce / psi: the ascent.
    #[serde(with = "by_name")]
    pub optimizer: Opt,
    /// Step size: maxent / mce with adam or gd (default 0.05), deep-maxent's Adam (0.01).
    pub lr: Option<f64>,
    /// deep-maxent: hidden layer widths of the reward network.
    pub hidden: Vec<usize>,
    /// deep-maxent: L2 weight decay on the network parameters.
    pub weight_decay: f64,
    /// Most iterations (default 500; psi 2000).
    pub max_iters: Option<usize>,
    /// Relative tolerance (maxent / mce: feature matching; psi: the gradient, 1e-6;
    /// projection / max-margin: the margin).
    pub tol: Option<f64>,
    /// maxent / mce: the L2 penalty λ, or `auto` (mce's default).
    pub l2: Option<L2>,
    /// maxent / mce: the L1 penalty λ.
    pub l1: f64,
    /// maxent / mce: iterates stay in ‖θ‖∞ ≤ this.
    pub theta_bound: f64,
    /// maxent / mce / psi: stop when the best relative residual has not fallen by 1% over
    /// this many iterations (maxent's default 5).
    pub patience: Option<usize>,
    /// projection / max-margin: most rounds.
    pub rounds: usize,
    /// Whether s_H carries its reward in the learner's model: `rewarded` or `unrewarded`.
    #[serde(with = "by_name")]
    pub final_state: FinalState,
    /// deep-maxent: the network's initialisation (recorded by the others, which draw none).
    pub seed: u64,
    /// psi: the regulariser `none`, `linear`, `ga` or `l2`.
    #[serde(with = "by_name")]
    pub psi: Psi,
    /// psi: λ (l2's weight, default 1; linear's L2 penalty, default 0).
    pub weight: Option<f64>,
    /// deep-maxent: save the fit every few steps, or go on from the last save (not a
    /// setting of the fit: not recorded in the output).
    #[serde(skip)]
    pub checkpoint: Option<crate::checkpoint::Checkpoint>,
}

impl Default for TabularSettings {
    fn default() -> Self {
        TabularSettings {
            init: None,
            horizon: None,
            discount: None,
            optimizer: Opt::Lbfgs,
            lr: None,
            hidden: DeepMaxEntConfig::default().hidden,
            weight_decay: DeepMaxEntConfig::default().weight_decay,
            max_iters: None,
            tol: None,
            l2: None,
            l1: 0.0,
            theta_bound: 100.0,
            patience: None,
            rounds: 100,
            final_state: FinalState::Rewarded,
            seed: 0,
            psi: Psi::Ga,
            weight: None,
            checkpoint: None,
        }
    }
}

fn bad(key: &str, v: impl fmt::Display, expected: &str) -> Error {
    Error::invalid(format!("setting `{key}` = {v}: expected {expected}"))
}

impl TabularSettings {
    /// Check every value for `algo` (one of [`ALGOS`]).
    pub fn validate(&self, algo: &str) -> Result<()> {
        if !ALGOS.contains(&algo) {
            return Err(Error::invalid(format!(
                "unknown tabular learner `{algo}` (known: {})",
                ALGOS.join(", ")
            )));
        }
        if self.horizon == Some(0) {
            return Err(bad("horizon", 0, "at least one step"));
        }
        if let Some(g) = self.discount
            && !(0.0..=1.0).contains(&g)
        {
            return Err(bad("discount", g, "a number in [0, 1]"));
        }
        if let Some(lr) = self.lr
            && !(lr.is_finite() && lr > 0.0)
        {
            return Err(bad("lr", lr, "a finite number > 0"));
        }
        if algo == "deep-maxent" && (self.hidden.is_empty() || self.hidden.contains(&0)) {
            return Err(bad(
                "hidden",
                format!("{:?}", self.hidden),
                "one or more layer widths ≥ 1",
            ));
        }
        for (key, v) in [
            ("weight_decay", self.weight_decay),
            ("l1", self.l1),
            ("theta_bound", self.theta_bound),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(key, v, "a finite number ≥ 0"));
            }
        }
        if self.theta_bound <= 0.0 {
            return Err(bad("theta_bound", self.theta_bound, "a number > 0"));
        }
        if self.max_iters == Some(0) {
            return Err(bad("max_iters", 0, "at least 1"));
        }
        if let Some(t) = self.tol
            && !(t.is_finite() && t > 0.0)
        {
            return Err(bad("tol", t, "a finite number > 0"));
        }
        if self.patience == Some(0) {
            return Err(bad("patience", 0, "at least 1"));
        }
        if self.rounds == 0 {
            return Err(bad("rounds", 0, "at least 1"));
        }
        if let Some(w) = self.weight
            && !(w.is_finite() && w >= 0.0)
        {
            return Err(bad("weight", w, "a finite number ≥ 0"));
        }
        if matches!(self.l2, Some(L2::Auto)) && algo != "mce" {
            return Err(Error::invalid(format!(
                "setting `l2` = auto: only mce chooses its weight by cross-validation; give {algo} a number"
            )));
        }
        // Settings a learner has no use for are refused, not ignored.
        let penalised = matches!(algo, "maxent" | "mce");
        if !penalised && algo != "psi" && (self.l2.is_some() || self.l1 != 0.0) {
            return Err(Error::invalid(format!(
                "settings `l2` / `l1`: {algo} has no penalty (only maxent and mce take one)"
            )));
        }
        if algo != "psi" && self.weight.is_some() {
            return Err(Error::invalid(format!(
                "setting `weight`: only psi takes one, not {algo}"
            )));
        }
        if !(penalised || algo == "psi") && self.patience.is_some() {
            return Err(Error::invalid(format!(
                "setting `patience`: only maxent, mce and psi stop on it, not {algo}"
            )));
        }
        if algo == "psi" && (self.l2.is_some() || self.l1 != 0.0) {
            return Err(Error::invalid(
                "settings `l2` / `l1`: psi's penalty is ψ itself (psi = l2 with weight λ, or psi = linear with weight λ)",
            ));
        }
        Ok(())
    }

    /// The initial distribution `algo` plans from.
    pub fn init_for(&self, algo: &str) -> InitDist {
        match self.init {
            Some(i) => i.0,
            None if matches!(algo, "mce" | "deep-maxent") => InitDist::Demos,
            None => InitDist::Mdp,
        }
    }
}

/// A fitted tabular reward, with what its file records.
pub struct TabularFit {
    /// The reward, θ and the log.
    pub fitted: Fitted,
    /// deep-maxent's network.
    pub net: Option<Mlp>,
    /// `linear`, `network` or `table` ([`model_kind`]).
    pub model: &'static str,
    /// Seconds in the learner.
    pub seconds: f64,
    /// The settings in force, as the file's `settings` JSON (callers may add keys: the CLI
    /// adds the input paths).
    pub settings: serde_json::Value,
    /// The seed recorded.
    pub seed: u64,
}

/// Learn a reward with `algo` (one of [`ALGOS`]) from `demos` on `mdp`, with `s`'s
/// `horizon` / `discount` overriding the MDP's.
pub fn fit(
    algo: &str,
    mdp: &Mdp,
    demos: &Trajectories,
    s: &TabularSettings,
    progress: &dyn Progress,
) -> Result<TabularFit> {
    s.validate(algo)?;
    let overridden;
    let mdp = if s.horizon.is_some() || s.discount.is_some() {
        let mut m = mdp.clone();
        if let Some(h) = s.horizon {
            m.horizon = Some(h);
        }
        if let Some(g) = s.discount {
            m.discount = g;
        }
        overridden = m;
        &overridden
    } else {
        mdp
    };
    let init = s.init_for(algo);
    // The learner's own defaults, where a setting is not given.
    let defaults = match algo {
        "psi" => PsiConfig::default().optim,
        "maxent" => MaxEntConfig::default().optim,
        _ => OptimConfig::default(),
    };
    let optim = OptimConfig {
        optimizer: match s.optimizer {
            Opt::Lbfgs => Optimizer::Lbfgs { memory: 10 },
            Opt::Adam => Optimizer::Adam {
                lr: s.lr.unwrap_or(0.05),
            },
            Opt::Gd => Optimizer::Gradient {
                lr: s.lr.unwrap_or(0.05),
            },
        },
        max_iters: s.max_iters.unwrap_or(defaults.max_iters),
        tol: s.tol.unwrap_or(defaults.tol),
        l2: match s.l2 {
            Some(L2::Fixed(v)) => v,
            _ => 0.0,
        },
        l1: s.l1,
        theta_bound: s.theta_bound,
        patience: s.patience.or(defaults.patience),
        curvature: defaults.curvature,
    };
    progress.set_len(optim.max_iters as u64);
    let start = Instant::now();
    let (fitted, net) = match algo {
        "deep-maxent" => {
            let deep = DeepMaxEnt {
                config: DeepMaxEntConfig {
                    hidden: s.hidden.clone(),
                    lr: s.lr.unwrap_or(DeepMaxEntConfig::default().lr),
                    weight_decay: s.weight_decay,
                    iterations: s.max_iters.unwrap_or(OptimConfig::default().max_iters),
                    tol: s.tol.unwrap_or(DeepMaxEntConfig::default().tol),
                    init,
                    seed: s.seed,
                    final_state: s.final_state,
                    ..DeepMaxEntConfig::default()
                },
                checkpoint: s.checkpoint.clone(),
            };
            let f = deep.fit_net(mdp, demos, progress)?;
            (f.fitted, Some(f.net))
        }
        _ => {
            let learner: Box<dyn Learner> = match algo {
                "maxent" => Box::new(MaxEnt {
                    config: MaxEntConfig {
                        optim: optim.clone(),
                        init,
                        final_state: s.final_state,
                    },
                }),
                "mce" => Box::new(Mce {
                    config: MceConfig {
                        optim: optim.clone(),
                        select_l2: !matches!(s.l2, Some(L2::Fixed(_))),
                        init,
                        final_state: s.final_state,
                    },
                }),
                "projection" => Box::new(Projection {
                    config: ProjectionConfig {
                        max_rounds: s.rounds,
                        tol: s.tol.unwrap_or(ProjectionConfig::default().tol),
                        init,
                    },
                }),
                "max-margin" => Box::new(MaxMargin {
                    config: MaxMarginConfig {
                        max_rounds: s.rounds,
                        tol: s.tol.unwrap_or(MaxMarginConfig::default().tol),
                        init,
                    },
                }),
                _ => Box::new(PsiLearner {
                    config: PsiConfig {
                        psi: s.psi,
                        weight: s.weight,
                        optim: optim.clone(),
                        init,
                        final_state: s.final_state,
                    },
                }),
            };
            (learner.fit(mdp, demos, progress)?, None)
        }
    };
    let seconds = start.elapsed().as_secs_f64();
    // The tolerance in force: each learner's own default where none was given.
    let tol_used = s.tol.unwrap_or(match algo {
        "deep-maxent" => DeepMaxEntConfig::default().tol,
        "projection" => ProjectionConfig::default().tol,
        "max-margin" => MaxMarginConfig::default().tol,
        _ => optim.tol,
    });
    let is_psi = algo == "psi";
    let settings = serde_json::json!({
        "algo": algo,
        "init": Init(init).to_string(),
        "optimizer": s.optimizer.to_string(),
        "lr": s.lr, "hidden": s.hidden, "weight_decay": s.weight_decay,
        "max_iters": optim.max_iters, "tol": tol_used,
        "l2": fitted.log.l2.unwrap_or(optim.l2), "l1": s.l1,
        "theta_bound": s.theta_bound, "rounds": s.rounds,
        "final_state": fitted.log.final_state.to_string(),
        "psi": is_psi.then(|| s.psi.name()), "weight": if is_psi { s.weight } else { None },
        "horizon": mdp.horizon, "discount": mdp.discount,
    });
    let per_state = is_psi && s.psi != Psi::Linear;
    let model = model_kind(mdp, &fitted, net.as_ref(), per_state);
    Ok(TabularFit {
        fitted,
        net,
        model,
        seconds,
        settings,
        seed: s.seed,
    })
}

/// The file's `model`: `network` for deep-maxent's net over dense features, `linear` for θ
/// over dense features, else `table` (one-hot features, where a network over the states is
/// its table, or a per-state reward).
pub fn model_kind(mdp: &Mdp, fit: &Fitted, net: Option<&Mlp>, per_state: bool) -> &'static str {
    match (net, &mdp.features) {
        (Some(_), Features::Dense(_)) => "network",
        (None, Features::Dense(f)) if !per_state && fit.theta.len() == f.ncols() => "linear",
        _ => "table",
    }
}

impl TabularFit {
    /// Write the reward file to `path`, atomically.
    pub fn write(&self, path: &std::path::Path) -> Result<()> {
        let fit = &self.fitted;
        let log = &fit.log;
        let curve =
            |f: fn(&irl::learn::Record) -> f64| log.curve.iter().map(f).collect::<Array1<f64>>();
        let settings = self.settings.to_string();
        let config = toml_of(&self.settings)?;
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
            o.add_scalar("seed", self.seed as i64)?;
            o.add_scalar("seconds", self.seconds)?;
            if let Some(l2) = log.l2 {
                o.add_scalar("l2", l2)?;
            }
            if let Some(sel) = &log.l2_selection {
                o.add(
                    "l2_candidates",
                    &sel.iter().map(|c| c.l2).collect::<Array1<f64>>(),
                )?;
                o.add(
                    "l2_heldout_nll",
                    &sel.iter().map(|c| c.heldout_nll).collect::<Array1<f64>>(),
                )?;
                o.add(
                    "l2_heldout_occ",
                    &sel.iter().map(|c| c.heldout_occ).collect::<Array1<f64>>(),
                )?;
                o.add(
                    "l2_bias_se",
                    &sel.iter().map(|c| c.bias_se).collect::<Array1<f64>>(),
                )?;
                o.add(
                    "l2_maximiser",
                    &sel.iter().map(|c| c.maximiser).collect::<Array1<bool>>(),
                )?;
            }
            if let Some(m) = &log.mixture {
                o.add("mixture", &Array1::from(m.clone()))?;
            }
            if let Some(net) = &self.net {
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
            o.add("model", &Array1::from(self.model.as_bytes().to_vec()))?;
            o.add("settings", &Array1::from(settings.into_bytes()))?;
            o.add("config", &Array1::from(config.into_bytes()))
        })
    }
}

/// The settings as TOML, as every other output records them (`config`): the JSON object's
/// keys without its nulls (TOML has none: an unset setting is absent).
fn toml_of(settings: &serde_json::Value) -> Result<String> {
    fn strip(v: &serde_json::Value) -> serde_json::Value {
        match v {
            serde_json::Value::Object(m) => serde_json::Value::Object(
                m.iter()
                    .filter(|(_, x)| !x.is_null())
                    .map(|(k, x)| (k.clone(), strip(x)))
                    .collect(),
            ),
            other => other.clone(),
        }
    }
    toml::to_string(&strip(settings))
        .map_err(|e| Error::Numeric(format!("writing the settings as TOML: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_toml_config_is_the_json_settings_without_nulls() {
        let j = serde_json::json!({"algo": "mce", "lr": null, "hidden": [16, 16], "tol": 1e-4,
            "horizon": 50, "discount": 0.99});
        let t: toml::Table = toml::from_str(&toml_of(&j).unwrap()).unwrap();
        assert_eq!(t.len(), 5);
        assert!(!t.contains_key("lr"));
        assert_eq!(t["algo"].as_str(), Some("mce"));
        assert_eq!(t["tol"].as_float(), Some(1e-4));
        assert_eq!(t["horizon"].as_integer(), Some(50));
        assert_eq!(t["hidden"].as_array().unwrap().len(), 2);
    }

    #[test]
    fn settings_parse_by_name_and_refuse_unknown_keys() {
        let s: TabularSettings = serde_json::from_str(
            r#"{"l2": "auto", "init": "mdp", "optimizer": "adam", "final_state": "unrewarded"}"#,
        )
        .unwrap();
        assert_eq!(s.l2, Some(L2::Auto));
        assert_eq!(s.init, Some(Init(InitDist::Mdp)));
        assert_eq!(s.optimizer, Opt::Adam);
        assert_eq!(s.final_state, FinalState::Unrewarded);
        let s: TabularSettings = serde_json::from_str(r#"{"l2": 0.25}"#).unwrap();
        assert_eq!(s.l2, Some(L2::Fixed(0.25)));
        let e = serde_json::from_str::<TabularSettings>(r#"{"max_iter": 3}"#).unwrap_err();
        assert!(e.to_string().contains("unknown field `max_iter`"), "{e}");
        let e = serde_json::from_str::<TabularSettings>(r#"{"l2": -1}"#).unwrap_err();
        assert!(e.to_string().contains("finite number ≥ 0"), "{e}");
    }

    #[test]
    fn validate_names_the_setting() {
        let s = TabularSettings {
            hidden: vec![0],
            ..TabularSettings::default()
        };
        let e = s.validate("deep-maxent").unwrap_err().to_string();
        assert!(e.contains("`hidden`"), "{e}");
        let s = TabularSettings {
            l2: Some(L2::Auto),
            ..TabularSettings::default()
        };
        assert!(s.validate("maxent").is_err());
        assert!(s.validate("mce").is_ok());
        assert!(TabularSettings::default().validate("nope").is_err());
    }
}
