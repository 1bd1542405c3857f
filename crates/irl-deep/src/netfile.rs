//! The safetensors files of networks: one writer and one reader of MLPs (`{prefix}.{i}.weight`
//! `(out, in)`, `{prefix}.{i}.bias`), observation normalisers and metadata, shared by the
//! policy file (`layers`, interfaces §5) and the learned-reward file (`reward`, `potential`).
//!
//! Written files have a reproducible header (sorted keys), F64 tensors, and are renamed into
//! place; reading accepts F32 or F64 and names the file and the tensor on every problem.

use std::collections::BTreeMap;
use std::path::Path;

use irl::{Error, Result};
use safetensors::{Dtype, SafeTensors};

use crate::nn::Mlp;
use crate::policy::ObsNormalizer;

/// Metadata key → value of a file's `__metadata__`.
pub type Metadata = BTreeMap<String, String>;

/// One tensor to write: name, shape, little-endian F64 bytes.
pub type Blob = (String, Vec<usize>, Vec<u8>);

/// A JSON list of displayable items.
pub fn json_list<T: std::fmt::Display>(xs: &[T]) -> String {
    let items: Vec<String> = xs.iter().map(|x| x.to_string()).collect();
    format!("[{}]", items.join(","))
}

fn f64_bytes(xs: &[f64]) -> Vec<u8> {
    xs.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// A vector tensor.
pub fn vector_blob(name: &str, xs: &[f64]) -> Blob {
    (name.into(), vec![xs.len()], f64_bytes(xs))
}

/// A matrix tensor `(rows, cols)` of row-major `xs`.
pub fn matrix_blob(name: &str, rows: usize, cols: usize, xs: &[f64]) -> Blob {
    assert_eq!(xs.len(), rows * cols, "matrix_blob: {name}'s length");
    (name.into(), vec![rows, cols], f64_bytes(xs))
}

/// The tensors of `net` under `prefix`: `{prefix}.{i}.weight` (out, in), `{prefix}.{i}.bias`.
pub fn mlp_blobs(net: &Mlp, prefix: &str) -> Vec<Blob> {
    let mut blobs = Vec::new();
    for i in 0..net.n_layers() {
        let w = net.weight(i);
        blobs.push((
            format!("{prefix}.{i}.weight"),
            vec![w.nrows(), w.ncols()],
            f64_bytes(&net.params()[net.weight_range(i)]),
        ));
        blobs.push(vector_blob(
            &format!("{prefix}.{i}.bias"),
            &net.params()[net.bias_range(i)],
        ));
    }
    blobs
}

/// `obs_mean` and `obs_std`.
pub fn normalizer_blobs(n: &ObsNormalizer) -> Vec<Blob> {
    vec![
        vector_blob("obs_mean", &n.mean),
        vector_blob("obs_std", &n.std),
    ]
}

/// Write `blobs` and `meta` as a safetensors file at `path`, atomically.
pub fn write_file(path: &Path, blobs: Vec<Blob>, meta: &Metadata) -> Result<()> {
    let bytes = serialize_sorted(blobs, meta);
    irl::io::atomic_write(path, |w| {
        use std::io::Write;
        w.write_all(&bytes).map_err(|e| Error::io(path, e))
    })
}

/// The safetensors bytes with a reproducible header: safetensors' own `serialize` takes the
/// metadata as a `HashMap`, whose order changes from run to run. Here the header's keys are
/// sorted (`__metadata__` first, then tensors by name, data in that order), the header padded
/// with spaces to a multiple of 8 bytes, as the format asks. All tensors are F64.
fn serialize_sorted(mut blobs: Vec<Blob>, meta: &Metadata) -> Vec<u8> {
    use serde_json::{Map, Value, json};
    blobs.sort_by(|a, b| a.0.cmp(&b.0));
    let mut header = Map::new();
    header.insert("__metadata__".into(), json!(meta));
    let mut offset = 0usize;
    for (name, shape, data) in &blobs {
        header.insert(
            name.clone(),
            json!({"dtype": "F64", "shape": shape, "data_offsets": [offset, offset + data.len()]}),
        );
        offset += data.len();
    }
    // serde_json's Map is a BTreeMap (no `preserve_order` feature): keys come out sorted.
    let mut head = serde_json::to_vec(&Value::Object(header)).expect("JSON of strings and numbers");
    head.resize(head.len().next_multiple_of(8), b' ');
    let mut out = Vec::with_capacity(8 + head.len() + offset);
    out.extend((head.len() as u64).to_le_bytes());
    out.extend(head);
    for (_, _, data) in &blobs {
        out.extend_from_slice(data);
    }
    out
}

/// The tensors and metadata of a safetensors file's bytes (`p`: the file, for messages).
pub fn open<'a>(bytes: &'a [u8], p: &str) -> Result<(SafeTensors<'a>, Metadata)> {
    let st = SafeTensors::deserialize(bytes)
        .map_err(|e| Error::invalid(format!("{p}: not a safetensors file: {e}")))?;
    let (_, header) = SafeTensors::read_metadata(bytes)
        .map_err(|e| Error::invalid(format!("{p}: not a safetensors file: {e}")))?;
    let meta: Metadata = header
        .metadata()
        .clone()
        .unwrap_or_default()
        .into_iter()
        .collect();
    Ok((st, meta))
}

/// Tensor `name` as (shape, finite f64 values), `None` when absent.
pub fn read_tensor(
    st: &SafeTensors<'_>,
    name: &str,
    p: &str,
) -> Result<Option<(Vec<usize>, Vec<f64>)>> {
    let t = match st.tensor(name) {
        Ok(t) => t,
        Err(_) => return Ok(None),
    };
    let data: Vec<f64> = match t.dtype() {
        Dtype::F64 => t
            .data()
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect(),
        Dtype::F32 => t
            .data()
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()) as f64)
            .collect(),
        d => {
            return Err(Error::invalid(format!(
                "{p}: tensor `{name}` has dtype {d:?}, expected F32 or F64"
            )));
        }
    };
    if let Some(i) = data.iter().position(|v| !v.is_finite()) {
        return Err(Error::invalid(format!(
            "{p}: tensor `{name}` entry {i} (flat index) is {}, expected a finite number",
            data[i]
        )));
    }
    Ok(Some((t.shape().to_vec(), data)))
}

/// The MLP stored under `prefix` (layers 0..L−1, contiguous, shapes chained).
pub fn read_mlp(st: &SafeTensors<'_>, prefix: &str, p: &str) -> Result<Mlp> {
    let need = |name: &str| -> Result<(Vec<usize>, Vec<f64>)> {
        read_tensor(st, name, p)?
            .ok_or_else(|| Error::invalid(format!("{p}: missing tensor `{name}`")))
    };
    let mut layers: Vec<(Vec<usize>, Vec<f64>, Vec<f64>)> = Vec::new();
    while st
        .tensor(&format!("{prefix}.{}.weight", layers.len()))
        .is_ok()
    {
        let i = layers.len();
        let (ws, w) = need(&format!("{prefix}.{i}.weight"))?;
        let (bs, b) = need(&format!("{prefix}.{i}.bias"))?;
        if ws.len() != 2 {
            return Err(Error::invalid(format!(
                "{p}: tensor `{prefix}.{i}.weight` has shape {ws:?}, expected (out, in)"
            )));
        }
        if bs != [ws[0]] {
            return Err(Error::invalid(format!(
                "{p}: tensor `{prefix}.{i}.bias` has shape {bs:?}, expected ({},)",
                ws[0]
            )));
        }
        if let Some(prev) = layers.last().map(|(s, _, _)| s[0])
            && prev != ws[1]
        {
            return Err(Error::invalid(format!(
                "{p}: tensor `{prefix}.{i}.weight` has {} inputs, expected {prev} (the outputs of layer {})",
                ws[1],
                i - 1
            )));
        }
        if ws.contains(&0) {
            return Err(Error::invalid(format!(
                "{p}: tensor `{prefix}.{i}.weight` has an empty shape {ws:?}"
            )));
        }
        layers.push((ws, w, b));
    }
    if layers.is_empty() {
        return Err(Error::invalid(format!(
            "{p}: missing tensor `{prefix}.0.weight`"
        )));
    }
    let dotted = format!("{prefix}.");
    for name in st.names() {
        if let Some(rest) = name.strip_prefix(&dotted) {
            let idx = rest.split('.').next().and_then(|s| s.parse::<usize>().ok());
            if idx.is_none_or(|i| i >= layers.len()) {
                return Err(Error::invalid(format!(
                    "{p}: tensor `{name}` does not follow layers 0..{} (a gap in the layer numbers?)",
                    layers.len() - 1
                )));
            }
        }
    }
    let mut sizes = vec![layers[0].0[1]];
    sizes.extend(layers.iter().map(|(s, _, _)| s[0]));
    let mut net = Mlp::zeros(&sizes);
    let mut flat = Vec::with_capacity(net.n_params());
    for (_, w, b) in &layers {
        flat.extend_from_slice(w);
        flat.extend_from_slice(b);
    }
    net.set_params(&flat);
    Ok(net)
}

/// The optional `obs_mean` / `obs_std` pair, both of shape (`dim`,), the std positive.
pub fn read_normalizer(st: &SafeTensors<'_>, dim: usize, p: &str) -> Result<Option<ObsNormalizer>> {
    Ok(
        match (
            read_tensor(st, "obs_mean", p)?,
            read_tensor(st, "obs_std", p)?,
        ) {
            (None, None) => None,
            (Some((ms, mean)), Some((ss, std))) => {
                for (name, s) in [("obs_mean", &ms), ("obs_std", &ss)] {
                    if s.as_slice() != [dim] {
                        return Err(Error::invalid(format!(
                            "{p}: tensor `{name}` has shape {s:?}, expected ({dim},) (the first layer's inputs)"
                        )));
                    }
                }
                if let Some(i) = std.iter().position(|&s| s <= 0.0) {
                    return Err(Error::invalid(format!(
                        "{p}: tensor `obs_std` entry {i} is {}, expected a positive number",
                        std[i]
                    )));
                }
                Some(ObsNormalizer { mean, std })
            }
            (Some(_), None) => {
                return Err(Error::invalid(format!(
                    "{p}: tensor `obs_mean` without `obs_std`"
                )));
            }
            (None, Some(_)) => {
                return Err(Error::invalid(format!(
                    "{p}: tensor `obs_std` without `obs_mean`"
                )));
            }
        },
    )
}
