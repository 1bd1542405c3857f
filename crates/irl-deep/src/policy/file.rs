//! The policy file (interfaces §5): safetensors of F64 tensors and JSON metadata.

use std::path::Path;

use irl::{Error, Result};

use super::{ActionSpace, Metadata, Policy};
use crate::netfile::{
    json_list, matrix_blob, mlp_blobs, normalizer_blobs, open, read_mlp, read_normalizer,
    read_tensor, vector_blob, write_file,
};
use crate::nn::{Activation, Mlp};

/// A bound as JSON: a number, or `null` for ±inf (JSON has no infinity).
fn json_bounds(xs: &[f64]) -> String {
    let items: Vec<String> = xs
        .iter()
        .map(|x| {
            if x.is_finite() {
                format!("{x:?}")
            } else {
                "null".to_string()
            }
        })
        .collect();
    format!("[{}]", items.join(","))
}

impl Policy {
    /// Write the policy file (spec §5) at `path`, atomically. Metadata: `env`, `action`
    /// (`discrete` | `continuous`), `activation` (`tanh` | `relu`), `hidden` (JSON list of
    /// widths), `obs_dim`, `n_actions` or `act_dim`, `action_low` / `action_high` (JSON lists,
    /// `null` for unbounded), `dtype` (`F64`), `format` (`irl-policy/1`), plus `extra`.
    ///
    /// A squashed policy's last layer is split: `layers.{L−1}` keeps the means (so the layers
    /// give the mean, as every policy file's do), `log_std_layer.weight` / `.bias` the
    /// log-std rows; metadata `squash` = `tanh`, `log_std_min` / `log_std_max`.
    pub fn save(&self, path: &Path, env: &str, extra: &[(&str, &str)]) -> Result<()> {
        let mut blobs = if self.is_deterministic() {
            mlp_blobs(&self.net, "layers")
        } else if self.squash {
            let (mean, w, b) = split_last_layer(&self.net, self.act_dim());
            let mut blobs = mlp_blobs(&mean, "layers");
            blobs.push(matrix_blob(
                "log_std_layer.weight",
                b.len(),
                w.len() / b.len(),
                &w,
            ));
            blobs.push(vector_blob("log_std_layer.bias", &b));
            blobs
        } else {
            mlp_blobs(&self.net, "layers")
        };
        if !self.space.is_discrete() && !self.squash {
            blobs.push(vector_blob("log_std", &self.log_std));
        }
        if let Some(n) = &self.normalizer {
            blobs.extend(normalizer_blobs(n));
        }
        let mut meta: Metadata = Metadata::new();
        meta.insert("env".into(), env.into());
        meta.insert("activation".into(), self.net.activation().name().into());
        if self.squash {
            meta.insert("squash".into(), "tanh".into());
        }
        if self.squash && !self.is_deterministic() {
            meta.insert("log_std_min".into(), format!("{:?}", super::LOG_STD_MIN));
            meta.insert("log_std_max".into(), format!("{:?}", super::LOG_STD_MAX));
        }
        let sizes = self.net.sizes();
        meta.insert("hidden".into(), json_list(&sizes[1..sizes.len() - 1]));
        meta.insert("obs_dim".into(), sizes[0].to_string());
        meta.insert("dtype".into(), "F64".into());
        meta.insert("format".into(), "irl-policy/1".into());
        match &self.space {
            ActionSpace::Discrete(n) => {
                meta.insert("action".into(), "discrete".into());
                meta.insert("n_actions".into(), n.to_string());
            }
            ActionSpace::Continuous { low, high } => {
                meta.insert("action".into(), "continuous".into());
                meta.insert("act_dim".into(), low.len().to_string());
                meta.insert("action_low".into(), json_bounds(low));
                meta.insert("action_high".into(), json_bounds(high));
            }
        }
        for (k, v) in extra {
            meta.insert((*k).into(), (*v).into());
        }
        write_file(path, blobs, &meta)
    }

    /// Read a policy file (spec §5) written by [`Policy::save`] or by anyone following the
    /// spec (F32 or F64 tensors). Returns the policy and the file's metadata. Every problem is
    /// an [`Error::Invalid`] naming the file and the tensor or key.
    pub fn load(path: &Path) -> Result<(Policy, Metadata)> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let p = path.display().to_string();
        let (st, meta) = open(&bytes, &p)?;
        let get = |name: &str| read_tensor(&st, name, &p);
        let need = |name: &str| -> Result<(Vec<usize>, Vec<f64>)> {
            get(name)?.ok_or_else(|| Error::invalid(format!("{p}: missing tensor `{name}`")))
        };
        let mut net = read_mlp(&st, "layers", &p)?;
        let n_out = net.n_out();
        let obs_dim = net.n_in();
        if let Some(act) = meta.get("activation") {
            let a = Activation::from_name(act).ok_or_else(|| {
                Error::invalid(format!(
                    "{p}: metadata `activation` is `{act}`, expected `tanh` or `relu`"
                ))
            })?;
            net = net.with_activation(a);
        }
        let squash = match meta.get("squash").map(String::as_str) {
            None => false,
            Some("tanh") => true,
            Some(other) => {
                return Err(Error::invalid(format!(
                    "{p}: metadata `squash` is `{other}`, expected `tanh` (or no key)"
                )));
            }
        };
        let action = meta.get("action").ok_or_else(|| {
            Error::invalid(format!(
                "{p}: metadata key `action` missing, expected `discrete` or `continuous`"
            ))
        })?;
        let (space, log_std) = match action.as_str() {
            "discrete" => (ActionSpace::Discrete(n_out), Vec::new()),
            "continuous" if squash => {
                let deterministic =
                    get("log_std_layer.weight")?.is_none() && get("log_std_layer.bias")?.is_none();
                let n_hidden = net.sizes()[net.n_layers() - 1];
                let (ws, w, bs, b) = if deterministic {
                    (vec![n_out, n_hidden], Vec::new(), vec![n_out], Vec::new())
                } else {
                    let (ws, w) = need("log_std_layer.weight")?;
                    let (bs, b) = need("log_std_layer.bias")?;
                    (ws, w, bs, b)
                };
                if ws != [n_out, n_hidden] || bs != [n_out] {
                    return Err(Error::invalid(format!(
                        "{p}: tensors `log_std_layer.weight` {ws:?} and `.bias` {bs:?}, expected \
                         ({n_out}, {n_hidden}) and ({n_out},) (the mean layer's shapes)"
                    )));
                }
                let bound = |key: &str| -> Result<Vec<f64>> {
                    let s = meta.get(key).ok_or_else(|| {
                        Error::invalid(format!(
                            "{p}: metadata `{key}` missing; a squashed policy needs finite bounds"
                        ))
                    })?;
                    parse_bounds(s, n_out, f64::NAN)
                        .map_err(|m| Error::invalid(format!("{p}: metadata `{key}`: {m}")))
                };
                let space = ActionSpace::Continuous {
                    low: bound("action_low")?,
                    high: bound("action_high")?,
                };
                if !deterministic {
                    net = join_last_layer(&net, &w, &b);
                }
                crate::rl::soft::Bounds::from_space(&space)
                    .map_err(|e| Error::invalid(format!("{p}: {e}")))?;
                (space, Vec::new())
            }
            "continuous" => {
                let (ls_shape, ls) = need("log_std")?;
                if ls_shape != [n_out] {
                    return Err(Error::invalid(format!(
                        "{p}: tensor `log_std` has shape {ls_shape:?}, expected ({n_out},) (the last layer's outputs)"
                    )));
                }
                let bound = |key: &str, default: f64| -> Result<Vec<f64>> {
                    match meta.get(key) {
                        None => Ok(vec![default; n_out]),
                        Some(s) => parse_bounds(s, n_out, default)
                            .map_err(|m| Error::invalid(format!("{p}: metadata `{key}`: {m}"))),
                    }
                };
                let low = bound("action_low", f64::NEG_INFINITY)?;
                let high = bound("action_high", f64::INFINITY)?;
                if let Some(j) = (0..n_out).find(|&j| low[j] > high[j]) {
                    return Err(Error::invalid(format!(
                        "{p}: metadata `action_low` entry {j} exceeds `action_high`"
                    )));
                }
                (ActionSpace::Continuous { low, high }, ls)
            }
            other => {
                return Err(Error::invalid(format!(
                    "{p}: metadata `action` is `{other}`, expected `discrete` or `continuous`"
                )));
            }
        };
        let normalizer = read_normalizer(&st, obs_dim, &p)?;
        let mut pol = if squash {
            Policy::squashed(net, space)?
        } else {
            Policy::from_parts(net, space, 0.0)
        };
        pol.log_std = log_std;
        pol.normalizer = normalizer;
        Ok((pol, meta))
    }
}

/// A squashed policy's network as the file holds it: the network with the mean rows of its
/// last layer (`layers`), and the log-std rows' weight and bias (`log_std_layer`).
fn split_last_layer(net: &Mlp, m: usize) -> (Mlp, Vec<f64>, Vec<f64>) {
    let l = net.n_layers() - 1;
    let n_in = net.sizes()[l];
    let mut sizes = net.sizes().to_vec();
    *sizes.last_mut().unwrap() = m;
    let mut mean = Mlp::zeros(&sizes).with_activation(net.activation());
    let (w, b) = (
        &net.params()[net.weight_range(l)],
        &net.params()[net.bias_range(l)],
    );
    let mut p = net.params()[..net.weight_range(l).start].to_vec();
    p.extend_from_slice(&w[..m * n_in]);
    p.extend_from_slice(&b[..m]);
    mean.set_params(&p);
    (mean, w[m * n_in..].to_vec(), b[m..].to_vec())
}

/// The inverse of [`split_last_layer`]: `net`'s last layer with the log-std rows `w`, `b`
/// appended.
fn join_last_layer(net: &Mlp, w: &[f64], b: &[f64]) -> Mlp {
    let l = net.n_layers() - 1;
    let mut sizes = net.sizes().to_vec();
    *sizes.last_mut().unwrap() *= 2;
    let mut joined = Mlp::zeros(&sizes).with_activation(net.activation());
    let mut p = net.params()[..net.bias_range(l).start].to_vec();
    p.extend_from_slice(w);
    p.extend_from_slice(&net.params()[net.bias_range(l)]);
    p.extend_from_slice(b);
    joined.set_params(&p);
    joined
}

/// Parse a JSON list of numbers / nulls (null = `default`) of length `n`.
fn parse_bounds(s: &str, n: usize, default: f64) -> std::result::Result<Vec<f64>, String> {
    let v: Vec<Option<f64>> = serde_json::from_str(s)
        .map_err(|e| format!("`{s}` is not a JSON list of numbers ({e})"))?;
    if v.len() != n {
        return Err(format!("has {} entries, expected {n}", v.len()));
    }
    Ok(v.into_iter().map(|x| x.unwrap_or(default)).collect())
}
