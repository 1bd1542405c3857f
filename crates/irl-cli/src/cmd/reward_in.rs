//! Reading a tabular reward for an MDP (`--reward R` of `irl eval`, `irl plan` and `irl
//! demos`): from the file's model when it holds one, so a learned reward transfers to a
//! new world with the same kind of features.
//!
//! `irl learn` writes `model` (interfaces §4): `linear` (r = Fθ over the MDP's features),
//! `network` (deep-maxent's `layers.{i}.*` over the features) or `table` (a per-state reward:
//! one-hot features, or ψ's per-state rewards). A model is evaluated on the given MDP's
//! features; a table, an `.npy`, or an older file without `model` is read as it is, and must
//! have one entry per state.

use std::path::Path;

use ndarray::{Array1, Array2, Ix1, Ix2};

use crate::ui::{Ui, bad_input};
use irl::{Features, Mdp};
use irl_deep::nn::Mlp;

/// The per-state reward of `path` for `mdp` (read from `mdp_path`) and the kind of model it
/// was computed by (`None`: the file's table); says so on stderr when it was a model.
pub fn read_reward(
    path: &Path,
    mdp: &Mdp,
    mdp_path: &Path,
    ui: &Ui,
) -> anyhow::Result<(Array1<f64>, Option<&'static str>)> {
    let (r, from) = reward_for(path, mdp, mdp_path)?;
    if let Some(what) = from {
        ui.note(&format!(
            "{}: reward computed by the file's {what} model on {}'s features",
            path.display(),
            mdp_path.display()
        ));
    }
    Ok((r, from))
}

/// [`read_reward`] without the note.
fn reward_for(
    path: &Path,
    mdp: &Mdp,
    mdp_path: &Path,
) -> anyhow::Result<(Array1<f64>, Option<&'static str>)> {
    let (r, from) = evaluate(path, mdp, mdp_path)?;
    if let Some(s) = r.iter().position(|v| !v.is_finite()) {
        return Err(bad_input(format!(
            "{}: the reward of state {s} is {} (expected a finite number)",
            path.display(),
            r[s]
        )));
    }
    Ok((r, from))
}

fn evaluate(
    path: &Path,
    mdp: &Mdp,
    mdp_path: &Path,
) -> anyhow::Result<(Array1<f64>, Option<&'static str>)> {
    let p = path.display();
    let model = irl::io::read_text(path, "model")?;
    let dense = |what: &str| -> anyhow::Result<&Array2<f64>> {
        match &mdp.features {
            Features::Dense(f) => Ok(f),
            Features::OneHot(_) => Err(bad_input(format!(
                "{p}: a {what} over state features, but {} has none (one-hot states)",
                mdp_path.display()
            ))),
        }
    };
    match model.as_deref() {
        Some("linear") => {
            let theta: Array1<f64> = irl::io::NpzIn::open(path)?.f64_array::<Ix1>("theta")?;
            let f = dense("linear model")?;
            if theta.len() != f.ncols() {
                return Err(bad_input(format!(
                    "{p}: key `theta` has {} entries (a linear model over {} features), but {} has {} features",
                    theta.len(),
                    theta.len(),
                    mdp_path.display(),
                    f.ncols()
                )));
            }
            Ok((f.dot(&theta), Some("linear")))
        }
        Some("network") => {
            let net = read_net(path)?;
            let f = dense("network")?;
            if net.n_in() != f.ncols() || net.n_out() != 1 {
                return Err(bad_input(format!(
                    "{p}: key `layers.0.weight`: a network of {} inputs and {} outputs, but {} has {} features (expected 1 output)",
                    net.n_in(),
                    net.n_out(),
                    mdp_path.display(),
                    f.ncols()
                )));
            }
            Ok((net.predict(f.view()).column(0).to_owned(), Some("network")))
        }
        Some("table") | None => {
            let r = irl::io::read_vector(path, "reward")?;
            if r.len() != mdp.n_states() {
                return Err(bad_input(format!(
                    "{p}: a per-state reward of length {} (no model to evaluate on other states), but {} has {} states",
                    r.len(),
                    mdp_path.display(),
                    mdp.n_states()
                )));
            }
            Ok((r, None))
        }
        Some(other) => Err(bad_input(format!(
            "{p}: key `model` is `{other}`, expected `linear`, `network` or `table`"
        ))),
    }
}

/// deep-maxent's network: `layers.{i}.weight` (out, in) and `layers.{i}.bias` (out,).
fn read_net(path: &Path) -> anyhow::Result<Mlp> {
    let p = path.display();
    let mut f = irl::io::NpzIn::open(path)?;
    let mut layers: Vec<(Array2<f64>, Array1<f64>)> = Vec::new();
    while f.has(&format!("layers.{}.weight", layers.len())) {
        let i = layers.len();
        let w: Array2<f64> = f.f64_array::<Ix2>(&format!("layers.{i}.weight"))?;
        let b: Array1<f64> = f.f64_array::<Ix1>(&format!("layers.{i}.bias"))?;
        if w.is_empty() {
            return Err(bad_input(format!(
                "{p}: key `layers.{i}.weight` has shape {:?}, expected a non-empty (out, in)",
                w.dim()
            )));
        }
        if b.len() != w.nrows() {
            return Err(bad_input(format!(
                "{p}: key `layers.{i}.bias` has {} entries, expected {} (the rows of `layers.{i}.weight`)",
                b.len(),
                w.nrows()
            )));
        }
        if let Some((prev, _)) = layers.last()
            && prev.nrows() != w.ncols()
        {
            return Err(bad_input(format!(
                "{p}: key `layers.{i}.weight` has {} columns, expected {} (the outputs of layer {})",
                w.ncols(),
                prev.nrows(),
                i - 1
            )));
        }
        layers.push((w, b));
    }
    if layers.is_empty() {
        return Err(bad_input(format!(
            "{p}: `model` is `network` but key `layers.0.weight` is missing"
        )));
    }
    let mut sizes = vec![layers[0].0.ncols()];
    sizes.extend(layers.iter().map(|(w, _)| w.nrows()));
    let mut net = Mlp::zeros(&sizes);
    let flat: Vec<f64> = layers
        .iter()
        .flat_map(|(w, b)| w.iter().chain(b.iter()).copied().collect::<Vec<_>>())
        .collect();
    net.set_params(&flat);
    Ok(net)
}
