//! Stochastic MLP policies (categorical over logits, diagonal Gaussian with a state-independent
//! log-std), a value network, running observation normalisation, and the policy file.
//!
//! One [`Policy`] type covers both action kinds so that PPO / TRPO / GAIL / BC code is written
//! once. Actions are always an `(batch, act_dim)` f64 array; for discrete actions `act_dim` is 1
//! and the entry is the action index (0, 1, …) as a float.
//!
//! Training methods take *network inputs* (observations already normalised by the trainer's
//! [`RunningObsNorm`]); the user-facing [`Policy::act_deterministic`] and
//! [`Policy::sample_actions`] take raw observations and apply the policy's frozen
//! [`ObsNormalizer`], as a user of the saved file would.
//!
//! The policy file (spec §5) is safetensors with tensors `layers.{i}.weight` `(out, in)`,
//! `layers.{i}.bias`, `log_std` (continuous), `obs_mean` / `obs_std` (optional), all **F64**:
//! the file holds exactly the numbers the policy acts with, so a policy acts bit-for-bit the
//! same after a round trip. numpy users get float64 arrays (`.astype(np.float32)` if they want
//! torch's default dtype). [`Policy::load`] also accepts F32 files.

use std::path::Path;

use irl::{Error, Result};
use ndarray::{Array1, Array2, ArrayView1, ArrayView2, ArrayViewMut2, Axis};
use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};

pub use crate::netfile::Metadata;
use crate::netfile::{
    json_list, mlp_blobs, normalizer_blobs, open, read_mlp, read_normalizer, read_tensor,
    vector_blob, write_file,
};
use crate::nn::{Init, Mlp, Workspace};

/// Inputs are clipped to ±this after normalisation (spec §5, as SB3's VecNormalize).
pub const OBS_CLIP: f64 = 10.0;
/// Added to the running variance before the square root (SB3 / Gymnasium).
pub const OBS_VAR_EPS: f64 = 1e-8;

const LN_2PI: f64 = 1.837_877_066_409_345_3;

/// What the policy outputs.
#[derive(Clone, Debug, PartialEq)]
pub enum ActionSpace {
    /// `n` discrete actions; the network gives `n` logits.
    Discrete(usize),
    /// A box; the network gives the mean. Bounds are used to clip deterministic actions and
    /// actions sent to the environment (±inf for unbounded).
    Continuous {
        /// Lower bound per dimension.
        low: Vec<f64>,
        /// Upper bound per dimension.
        high: Vec<f64>,
    },
}

impl ActionSpace {
    /// Width of an action row: 1 for discrete, the box dimension for continuous.
    pub fn act_dim(&self) -> usize {
        match self {
            ActionSpace::Discrete(_) => 1,
            ActionSpace::Continuous { low, .. } => low.len(),
        }
    }
    /// Width of the network output: number of actions (logits) or box dimension (mean).
    pub fn n_outputs(&self) -> usize {
        match self {
            ActionSpace::Discrete(n) => *n,
            ActionSpace::Continuous { low, .. } => low.len(),
        }
    }
    /// Whether this is a discrete space.
    pub fn is_discrete(&self) -> bool {
        matches!(self, ActionSpace::Discrete(_))
    }
}

// ---------------------------------------------------------------------------------------------
// Observation normalisation

/// Running mean / variance of observations (parallel-merge form of Welford's update, as SB3's
/// `RunningMeanStd`: starts at mean 0, var 1, count 1e-4).
#[derive(Clone, Debug, PartialEq)]
pub struct RunningObsNorm {
    /// Running mean per coordinate.
    pub mean: Vec<f64>,
    /// Running variance per coordinate.
    pub var: Vec<f64>,
    /// Number of observations merged in (a prior of 1e-4 at the start).
    pub count: f64,
}

impl RunningObsNorm {
    /// Fresh statistics for `dim`-dimensional observations.
    pub fn new(dim: usize) -> Self {
        Self {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            count: 1e-4,
        }
    }

    /// Merge a batch `(n, dim)` of observations into the statistics.
    pub fn update(&mut self, obs: ArrayView2<'_, f64>) {
        let n = obs.nrows();
        if n == 0 {
            return;
        }
        assert_eq!(
            obs.ncols(),
            self.mean.len(),
            "RunningObsNorm: observation width"
        );
        let nb = n as f64;
        let tot = self.count + nb;
        for (j, col) in obs.axis_iter(Axis(1)).enumerate() {
            let bm = col.sum() / nb;
            let bv = col.iter().map(|x| (x - bm).powi(2)).sum::<f64>() / nb;
            let delta = bm - self.mean[j];
            let m2 = self.var[j] * self.count + bv * nb + delta * delta * self.count * nb / tot;
            self.mean[j] += delta * nb / tot;
            self.var[j] = m2 / tot;
        }
        self.count = tot;
    }

    /// The current statistics as a fixed normaliser (`std = √(var + 1e-8)`).
    pub fn frozen(&self) -> ObsNormalizer {
        ObsNormalizer {
            mean: self.mean.clone(),
            std: self.var.iter().map(|v| (v + OBS_VAR_EPS).sqrt()).collect(),
        }
    }
}

/// A fixed observation normaliser: `clip((obs − mean) / std, −10, 10)` (spec §5).
#[derive(Clone, Debug, PartialEq)]
pub struct ObsNormalizer {
    /// Mean subtracted, per coordinate.
    pub mean: Vec<f64>,
    /// Std divided by, per coordinate.
    pub std: Vec<f64>,
}

impl ObsNormalizer {
    /// Normalise a batch `(n, dim)` into `out` (same shape).
    pub fn apply_into(&self, obs: ArrayView2<'_, f64>, mut out: ArrayViewMut2<'_, f64>) {
        assert_eq!(
            obs.ncols(),
            self.mean.len(),
            "ObsNormalizer: observation width"
        );
        assert_eq!(obs.dim(), out.dim(), "ObsNormalizer: output shape");
        for (o, mut r) in obs.rows().into_iter().zip(out.rows_mut()) {
            for j in 0..o.len() {
                r[j] = ((o[j] - self.mean[j]) / self.std[j]).clamp(-OBS_CLIP, OBS_CLIP);
            }
        }
    }

    /// Normalise a batch into a new array.
    pub fn apply(&self, obs: ArrayView2<'_, f64>) -> Array2<f64> {
        let mut out = Array2::zeros(obs.dim());
        self.apply_into(obs, out.view_mut());
        out
    }
}

// ---------------------------------------------------------------------------------------------
// Distributions

/// A batch of action distributions (one per row of inputs).
#[derive(Clone, Debug, PartialEq)]
pub enum Dist {
    /// Categorical with the given log-probabilities `(batch, n)` (normalised logits).
    Categorical {
        /// Log-probabilities `(batch, n)`.
        log_probs: Array2<f64>,
    },
    /// Diagonal Gaussian with means `(batch, d)` and one log-std per dimension.
    Gaussian {
        /// Means `(batch, d)`.
        mean: Array2<f64>,
        /// Log std per dimension `(d,)`, shared by every row.
        log_std: Vec<f64>,
    },
}

/// Row-wise log-softmax, written into `out`.
fn log_softmax_into(z: ArrayView1<'_, f64>, mut out: ndarray::ArrayViewMut1<'_, f64>) {
    let m = z.fold(f64::NEG_INFINITY, |a, &b| a.max(b));
    let lse = m + z.iter().map(|&x| (x - m).exp()).sum::<f64>().ln();
    for (o, &x) in out.iter_mut().zip(z.iter()) {
        *o = x - lse;
    }
}

impl Dist {
    /// Number of distributions in the batch.
    pub fn len(&self) -> usize {
        match self {
            Dist::Categorical { log_probs } => log_probs.nrows(),
            Dist::Gaussian { mean, .. } => mean.nrows(),
        }
    }
    /// Whether the batch is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// A categorical batch from raw logits `(batch, n)`.
    pub fn from_logits(logits: ArrayView2<'_, f64>) -> Self {
        let mut lp = Array2::zeros(logits.dim());
        for (z, o) in logits.rows().into_iter().zip(lp.rows_mut()) {
            log_softmax_into(z, o);
        }
        Dist::Categorical { log_probs: lp }
    }

    /// log π(a) per row; `acts` `(batch, act_dim)` (discrete: the index as f64).
    pub fn log_prob(&self, acts: ArrayView2<'_, f64>) -> Array1<f64> {
        assert_eq!(acts.nrows(), self.len(), "Dist::log_prob: batch size");
        match self {
            Dist::Categorical { log_probs } => Array1::from_iter(
                log_probs
                    .rows()
                    .into_iter()
                    .zip(acts.rows())
                    .map(|(lp, a)| lp[a[0] as usize]),
            ),
            Dist::Gaussian { mean, log_std } => Array1::from_iter(
                mean.rows()
                    .into_iter()
                    .zip(acts.rows())
                    .map(|(m, a)| gaussian_log_prob(m, a, log_std)),
            ),
        }
    }

    /// Entropy per row.
    pub fn entropy(&self) -> Array1<f64> {
        match self {
            Dist::Categorical { log_probs } => log_probs
                .rows()
                .into_iter()
                .map(|lp| -lp.iter().map(|&l| l.exp() * l).sum::<f64>())
                .collect(),
            Dist::Gaussian { mean, log_std } => {
                let h = gaussian_entropy(log_std);
                Array1::from_elem(mean.nrows(), h)
            }
        }
    }

    /// The most likely action per row: argmax (first on ties) or the mean (not clipped).
    pub fn mode(&self) -> Array2<f64> {
        match self {
            Dist::Categorical { log_probs } => {
                let mut a = Array2::zeros((log_probs.nrows(), 1));
                for (i, lp) in log_probs.rows().into_iter().enumerate() {
                    a[[i, 0]] = argmax(lp) as f64;
                }
                a
            }
            Dist::Gaussian { mean, .. } => mean.clone(),
        }
    }

    /// One action per row, drawn from `rng` row by row (so a seed fixes the draws).
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> Array2<f64> {
        match self {
            Dist::Categorical { log_probs } => {
                let mut a = Array2::zeros((log_probs.nrows(), 1));
                for (i, lp) in log_probs.rows().into_iter().enumerate() {
                    let u: f64 = rng.random();
                    let mut acc = 0.0;
                    let mut k = lp.len() - 1;
                    for (j, &l) in lp.iter().enumerate() {
                        acc += l.exp();
                        if u < acc {
                            k = j;
                            break;
                        }
                    }
                    a[[i, 0]] = k as f64;
                }
                a
            }
            Dist::Gaussian { mean, log_std } => {
                let mut a = mean.clone();
                for mut row in a.rows_mut() {
                    for (x, s) in row.iter_mut().zip(log_std) {
                        let z: f64 = StandardNormal.sample(rng);
                        *x += s.exp() * z;
                    }
                }
                a
            }
        }
    }

    /// KL(self ‖ other) per row. Panics if the kinds or shapes differ.
    pub fn kl(&self, other: &Dist) -> Array1<f64> {
        match (self, other) {
            (Dist::Categorical { log_probs: p }, Dist::Categorical { log_probs: q }) => {
                assert_eq!(p.dim(), q.dim(), "Dist::kl: shapes");
                p.rows()
                    .into_iter()
                    .zip(q.rows())
                    .map(|(lp, lq)| {
                        lp.iter()
                            .zip(lq.iter())
                            .map(|(&a, &b)| a.exp() * (a - b))
                            .sum::<f64>()
                    })
                    .collect()
            }
            (
                Dist::Gaussian {
                    mean: m0,
                    log_std: s0,
                },
                Dist::Gaussian {
                    mean: m1,
                    log_std: s1,
                },
            ) => {
                assert_eq!(m0.dim(), m1.dim(), "Dist::kl: shapes");
                m0.rows()
                    .into_iter()
                    .zip(m1.rows())
                    .map(|(a, b)| {
                        (0..a.len())
                            .map(|j| gaussian_kl_1d(a[j], s0[j], b[j], s1[j]))
                            .sum::<f64>()
                    })
                    .collect()
            }
            _ => panic!("Dist::kl: distributions of different kinds"),
        }
    }
}

/// log N(a; m, diag(e^{2s})).
fn gaussian_log_prob(m: ArrayView1<'_, f64>, a: ArrayView1<'_, f64>, log_std: &[f64]) -> f64 {
    let mut lp = 0.0;
    for j in 0..m.len() {
        let z = (a[j] - m[j]) * (-log_std[j]).exp();
        lp += -0.5 * z * z - log_std[j] - 0.5 * LN_2PI;
    }
    lp
}

/// Entropy of a diagonal Gaussian: Σ (s + ½ ln 2πe).
fn gaussian_entropy(log_std: &[f64]) -> f64 {
    log_std.iter().map(|s| s + 0.5 * (LN_2PI + 1.0)).sum()
}

/// KL(N(m0, e^{2 s0}) ‖ N(m1, e^{2 s1})) in one dimension.
fn gaussian_kl_1d(m0: f64, s0: f64, m1: f64, s1: f64) -> f64 {
    // ½(e^{2(s0−s1)} − 1) − (s0 − s1) with expm1: no cancellation for nearby distributions.
    let ds = s0 - s1;
    let d = (m0 - m1) * (-s1).exp();
    0.5 * (2.0 * ds).exp_m1() - ds + 0.5 * d * d
}

fn argmax(x: ArrayView1<'_, f64>) -> usize {
    let mut best = 0;
    for (i, &v) in x.iter().enumerate() {
        if v > x[best] {
            best = i;
        }
    }
    best
}

// ---------------------------------------------------------------------------------------------
// Policy

/// A stochastic MLP policy: categorical over the network's logits, or a diagonal Gaussian
/// with the network's mean and a state-independent `log_std` parameter vector.
///
/// Flat parameters (for optimisers, CG, line search) are the network's, then `log_std`.
#[derive(Clone, Debug, PartialEq)]
pub struct Policy {
    net: Mlp,
    space: ActionSpace,
    log_std: Vec<f64>,
    normalizer: Option<ObsNormalizer>,
}

/// Reusable buffers for [`Policy`]'s training passes.
#[derive(Clone, Debug, Default)]
pub struct PolicyWorkspace {
    net: Workspace,
    /// log-softmax (categorical) or (a − μ)/σ² (Gaussian), `(batch, n_out)`.
    aux: Vec<f64>,
    dout: Vec<f64>,
    logp: Vec<f64>,
    ent: Vec<f64>,
    batch: usize,
}

impl Policy {
    /// A policy over `space` for `obs_dim`-dimensional inputs with the given hidden sizes,
    /// SB3 / CleanRL init (orthogonal, gains √2 and 0.01) and `log_std` = `log_std_init`.
    pub fn new<R: Rng + ?Sized>(
        obs_dim: usize,
        space: ActionSpace,
        hidden: &[usize],
        log_std_init: f64,
        rng: &mut R,
    ) -> Self {
        let mut sizes = vec![obs_dim];
        sizes.extend_from_slice(hidden);
        sizes.push(space.n_outputs());
        let net = Mlp::new(&sizes, Init::policy(), rng);
        Self::from_parts(net, space, log_std_init)
    }

    /// A policy around an existing network (`log_std` filled with `log_std_init` for
    /// continuous spaces). Panics if the network's output width does not fit the space.
    pub fn from_parts(net: Mlp, space: ActionSpace, log_std_init: f64) -> Self {
        assert_eq!(
            net.n_out(),
            space.n_outputs(),
            "Policy: network output width"
        );
        let log_std = match &space {
            ActionSpace::Discrete(_) => Vec::new(),
            ActionSpace::Continuous { low, .. } => vec![log_std_init; low.len()],
        };
        Self {
            net,
            space,
            log_std,
            normalizer: None,
        }
    }

    /// The network.
    pub fn net(&self) -> &Mlp {
        &self.net
    }
    /// The network, mutable.
    pub fn net_mut(&mut self) -> &mut Mlp {
        &mut self.net
    }
    /// The action space.
    pub fn space(&self) -> &ActionSpace {
        &self.space
    }
    /// Observation width.
    pub fn obs_dim(&self) -> usize {
        self.net.n_in()
    }
    /// Width of an action row (1 for discrete).
    pub fn act_dim(&self) -> usize {
        self.space.act_dim()
    }
    /// The log standard deviations (empty for discrete).
    pub fn log_std(&self) -> &[f64] {
        &self.log_std
    }
    /// The log standard deviations, mutable.
    pub fn log_std_mut(&mut self) -> &mut [f64] {
        &mut self.log_std
    }
    /// The frozen observation normaliser used by the raw-observation methods and saved in
    /// the file as `obs_mean` / `obs_std`.
    pub fn normalizer(&self) -> Option<&ObsNormalizer> {
        self.normalizer.as_ref()
    }
    /// Set (or clear) the frozen observation normaliser.
    pub fn set_normalizer(&mut self, n: Option<ObsNormalizer>) {
        if let Some(n) = &n {
            assert_eq!(n.mean.len(), self.obs_dim(), "Policy: normaliser width");
        }
        self.normalizer = n;
    }

    /// Number of flat parameters: network, then `log_std`.
    pub fn n_params(&self) -> usize {
        self.net.n_params() + self.log_std.len()
    }
    /// The flat parameters (a copy).
    pub fn params(&self) -> Vec<f64> {
        let mut p = self.net.params().to_vec();
        p.extend_from_slice(&self.log_std);
        p
    }
    /// Overwrite the flat parameters. Panics on a length mismatch.
    pub fn set_params(&mut self, p: &[f64]) {
        assert_eq!(p.len(), self.n_params(), "Policy: parameter count");
        let n = self.net.n_params();
        self.net.set_params(&p[..n]);
        self.log_std.copy_from_slice(&p[n..]);
    }

    /// A workspace for the training passes.
    pub fn workspace(&self) -> PolicyWorkspace {
        PolicyWorkspace::default()
    }

    /// Raw observations → network inputs with the frozen normaliser (or a copy without one).
    pub fn normalize(&self, obs: ArrayView2<'_, f64>) -> Array2<f64> {
        match &self.normalizer {
            Some(n) => n.apply(obs),
            None => obs.to_owned(),
        }
    }

    /// The action distributions for network inputs `x` `(batch, obs_dim)`.
    pub fn dist(&self, x: ArrayView2<'_, f64>, ws: &mut PolicyWorkspace) -> Dist {
        let out = self.net.forward(x, &mut ws.net);
        match self.space {
            ActionSpace::Discrete(_) => Dist::from_logits(out),
            ActionSpace::Continuous { .. } => Dist::Gaussian {
                mean: out.to_owned(),
                log_std: self.log_std.clone(),
            },
        }
    }

    /// Clip actions to the box (no-op for discrete): what the environment is given.
    pub fn clip_actions(&self, acts: &mut Array2<f64>) {
        if let ActionSpace::Continuous { low, high } = &self.space {
            for mut row in acts.rows_mut() {
                for j in 0..row.len() {
                    row[j] = row[j].max(low[j]).min(high[j]);
                }
            }
        }
    }

    /// Deterministic actions for raw observations `(batch, obs_dim)`: argmax of the logits, or
    /// the mean clipped to the bounds (spec §5).
    pub fn act_deterministic(&self, obs: ArrayView2<'_, f64>) -> Array2<f64> {
        let x = self.normalize(obs);
        let mut ws = self.workspace();
        let mut a = self.dist(x.view(), &mut ws).mode();
        self.clip_actions(&mut a);
        a
    }

    /// Sampled actions for raw observations: `(actions, log-probs)`; continuous actions are
    /// returned unclipped (their log-prob is of the unclipped draw; clip before stepping).
    pub fn sample_actions<R: Rng + ?Sized>(
        &self,
        obs: ArrayView2<'_, f64>,
        rng: &mut R,
    ) -> (Array2<f64>, Array1<f64>) {
        let x = self.normalize(obs);
        let mut ws = self.workspace();
        let d = self.dist(x.view(), &mut ws);
        let a = d.sample(rng);
        let lp = d.log_prob(a.view());
        (a, lp)
    }

    /// Training forward pass: log π(aᵢ|xᵢ) and the entropy of π(·|xᵢ) for each row, kept in
    /// `ws` for [`Policy::backward`]. Returns views `(logp, entropy)` of length batch.
    pub fn logp_entropy<'w>(
        &self,
        x: ArrayView2<'_, f64>,
        acts: ArrayView2<'_, f64>,
        ws: &'w mut PolicyWorkspace,
    ) -> (ArrayView1<'w, f64>, ArrayView1<'w, f64>) {
        let batch = x.nrows();
        assert_eq!(acts.dim(), (batch, self.act_dim()), "Policy: actions shape");
        let k = self.space.n_outputs();
        ws.batch = batch;
        for b in [&mut ws.aux, &mut ws.dout] {
            if b.len() < batch * k {
                b.resize(batch * k, 0.0);
            }
        }
        for b in [&mut ws.logp, &mut ws.ent] {
            if b.len() < batch {
                b.resize(batch, 0.0);
            }
        }
        let out = self.net.forward(x, &mut ws.net);
        let mut aux = ArrayViewMut2::from_shape((batch, k), &mut ws.aux[..batch * k]).unwrap();
        match self.space {
            ActionSpace::Discrete(_) => {
                for i in 0..batch {
                    log_softmax_into(out.row(i), aux.row_mut(i));
                    let lp = aux.row(i);
                    ws.logp[i] = lp[acts[[i, 0]] as usize];
                    ws.ent[i] = -lp.iter().map(|&l| l.exp() * l).sum::<f64>();
                }
            }
            ActionSpace::Continuous { .. } => {
                let h = gaussian_entropy(&self.log_std);
                for i in 0..batch {
                    let mut lp = 0.0;
                    for j in 0..k {
                        let s = self.log_std[j];
                        let inv_var = (-2.0 * s).exp();
                        let d = acts[[i, j]] - out[[i, j]];
                        aux[[i, j]] = d * inv_var;
                        lp += -0.5 * d * d * inv_var - s - 0.5 * LN_2PI;
                    }
                    ws.logp[i] = lp;
                    ws.ent[i] = h;
                }
            }
        }
        (
            ArrayView1::from(&ws.logp[..batch]),
            ArrayView1::from(&ws.ent[..batch]),
        )
    }

    /// After [`Policy::logp_entropy`] with the same `acts` and `ws`: writes into `grad`
    /// (length [`Policy::n_params`], overwritten) the gradient of
    /// `Σᵢ c_logp[i]·log π(aᵢ|xᵢ) + c_ent[i]·H(π(·|xᵢ))`. A loss like PPO's is handled by
    /// passing its derivatives with respect to each log-prob and entropy.
    pub fn backward(
        &self,
        ws: &mut PolicyWorkspace,
        acts: ArrayView2<'_, f64>,
        c_logp: ArrayView1<'_, f64>,
        c_ent: ArrayView1<'_, f64>,
        grad: &mut [f64],
    ) {
        let batch = ws.batch;
        assert_eq!(acts.dim(), (batch, self.act_dim()), "Policy: actions shape");
        assert_eq!(c_logp.len(), batch, "Policy: c_logp length");
        assert_eq!(c_ent.len(), batch, "Policy: c_ent length");
        assert_eq!(grad.len(), self.n_params(), "Policy: gradient length");
        let k = self.space.n_outputs();
        let aux = ArrayView2::from_shape((batch, k), &ws.aux[..batch * k]).unwrap();
        let mut dout = ArrayViewMut2::from_shape((batch, k), &mut ws.dout[..batch * k]).unwrap();
        let n_net = self.net.n_params();
        match self.space {
            ActionSpace::Discrete(_) => {
                for i in 0..batch {
                    let a = acts[[i, 0]] as usize;
                    let h = ws.ent[i];
                    for j in 0..k {
                        let l = aux[[i, j]];
                        let p = l.exp();
                        let onehot = if j == a { 1.0 } else { 0.0 };
                        dout[[i, j]] = c_logp[i] * (onehot - p) - c_ent[i] * p * (l + h);
                    }
                }
            }
            ActionSpace::Continuous { .. } => {
                let gs = &mut grad[n_net..];
                gs.fill(0.0);
                for i in 0..batch {
                    for j in 0..k {
                        let z = aux[[i, j]]; // (a − μ)/σ²
                        dout[[i, j]] = c_logp[i] * z;
                        let d2 = z * z * (2.0 * self.log_std[j]).exp(); // (a − μ)²/σ²
                        gs[j] += c_logp[i] * (d2 - 1.0) + c_ent[i];
                    }
                }
            }
        }
        let dout = ArrayView2::from_shape((batch, k), &ws.dout[..batch * k]).unwrap();
        self.net.vjp(&mut ws.net, dout, &mut grad[..n_net], None);
    }

    /// The Fisher information of the mean KL at the current parameters on inputs `x`, as an
    /// operator: `F v = (1/N) Σᵢ Jᵢᵀ Mᵢ Jᵢ v`, the Hessian of `mean KL(π_θ ‖ π_{θ+δ})` at δ = 0.
    /// Categorical: `M = diag p − ppᵀ` over logits; Gaussian: `diag 1/σ²` on the mean and
    /// `2·I` on the log-std block.
    pub fn fisher(&self, x: ArrayView2<'_, f64>) -> Fisher<'_> {
        let mut ws = self.net.workspace();
        let out = self.net.forward(x, &mut ws);
        let batch = x.nrows();
        let m = match self.space {
            ActionSpace::Discrete(_) => {
                let mut p = Array2::zeros(out.dim());
                for (z, o) in out.rows().into_iter().zip(p.rows_mut()) {
                    log_softmax_into(z, o);
                }
                p.mapv_inplace(f64::exp);
                p
            }
            ActionSpace::Continuous { .. } => {
                Array2::from_shape_fn((1, out.ncols()), |(_, j)| (-2.0 * self.log_std[j]).exp())
            }
        };
        Fisher {
            policy: self,
            ws,
            m,
            u: Array2::zeros((batch, self.space.n_outputs())),
        }
    }
}

/// The Fisher-vector-product operator of [`Policy::fisher`] (forward pass done once).
pub struct Fisher<'p> {
    policy: &'p Policy,
    ws: Workspace,
    /// Probabilities `(batch, n)` or inverse variances `(1, d)`.
    m: Array2<f64>,
    u: Array2<f64>,
}

impl Fisher<'_> {
    /// `out = F v` (both of length [`Policy::n_params`]).
    pub fn apply(&mut self, v: &[f64], out: &mut [f64]) {
        let pol = self.policy;
        let n_net = pol.net.n_params();
        assert_eq!(v.len(), pol.n_params(), "Fisher: vector length");
        assert_eq!(out.len(), pol.n_params(), "Fisher: output length");
        let batch = self.u.nrows();
        let inv_n = 1.0 / batch.max(1) as f64;
        let t = pol.net.jvp(&mut self.ws, &v[..n_net]);
        match pol.space {
            ActionSpace::Discrete(_) => {
                for ((t, p), mut u) in t
                    .rows()
                    .into_iter()
                    .zip(self.m.rows())
                    .zip(self.u.rows_mut())
                {
                    let pt: f64 = t.iter().zip(p.iter()).map(|(a, b)| a * b).sum();
                    for j in 0..t.len() {
                        u[j] = p[j] * (t[j] - pt) * inv_n;
                    }
                }
            }
            ActionSpace::Continuous { .. } => {
                let iv = self.m.row(0);
                for (t, mut u) in t.rows().into_iter().zip(self.u.rows_mut()) {
                    for j in 0..t.len() {
                        u[j] = t[j] * iv[j] * inv_n;
                    }
                }
                for (o, x) in out[n_net..].iter_mut().zip(&v[n_net..]) {
                    *o = 2.0 * x;
                }
            }
        }
        pol.net
            .vjp(&mut self.ws, self.u.view(), &mut out[..n_net], None);
    }
}

// ---------------------------------------------------------------------------------------------
// Value network

/// A state-value MLP (one output; SB3 / CleanRL init: orthogonal, gains √2 and 1).
#[derive(Clone, Debug, PartialEq)]
pub struct ValueNet {
    /// The MLP `obs_dim` → hidden → 1.
    pub net: Mlp,
}

impl ValueNet {
    /// A value network for `obs_dim` inputs with the given hidden sizes.
    pub fn new<R: Rng + ?Sized>(obs_dim: usize, hidden: &[usize], rng: &mut R) -> Self {
        let mut sizes = vec![obs_dim];
        sizes.extend_from_slice(hidden);
        sizes.push(1);
        Self {
            net: Mlp::new(&sizes, Init::value(), rng),
        }
    }

    /// V(xᵢ) for network inputs `x` `(batch, obs_dim)`.
    pub fn forward<'w>(
        &self,
        x: ArrayView2<'_, f64>,
        ws: &'w mut Workspace,
    ) -> ArrayView1<'w, f64> {
        let out = self.net.forward(x, ws);
        out.index_axis_move(Axis(1), 0)
    }

    /// After [`ValueNet::forward`]: the gradient of `Σᵢ dv[i]·V(xᵢ)` into `grad` (overwritten).
    pub fn backward(&self, ws: &mut Workspace, dv: ArrayView1<'_, f64>, grad: &mut [f64]) {
        let dout = dv.insert_axis(Axis(1));
        self.net.vjp(ws, dout, grad, None);
    }
}

// ---------------------------------------------------------------------------------------------
// File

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
    /// (`discrete` | `continuous`), `activation` (`tanh`), `hidden` (JSON list of widths),
    /// `obs_dim`, `n_actions` or `act_dim`, `action_low` / `action_high` (JSON lists, `null`
    /// for unbounded), `dtype` (`F64`), `format` (`irl-policy/1`), plus `extra`.
    pub fn save(&self, path: &Path, env: &str, extra: &[(&str, &str)]) -> Result<()> {
        let mut blobs = mlp_blobs(&self.net, "layers");
        if !self.space.is_discrete() {
            blobs.push(vector_blob("log_std", &self.log_std));
        }
        if let Some(n) = &self.normalizer {
            blobs.extend(normalizer_blobs(n));
        }
        let mut meta: Metadata = Metadata::new();
        meta.insert("env".into(), env.into());
        meta.insert("activation".into(), "tanh".into());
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
        let net = read_mlp(&st, "layers", &p)?;
        let n_out = net.n_out();
        let obs_dim = net.n_in();
        if let Some(act) = meta.get("activation")
            && act != "tanh"
        {
            return Err(Error::invalid(format!(
                "{p}: metadata `activation` is `{act}`, expected `tanh`"
            )));
        }
        let action = meta.get("action").ok_or_else(|| {
            Error::invalid(format!(
                "{p}: metadata key `action` missing, expected `discrete` or `continuous`"
            ))
        })?;
        let (space, log_std) = match action.as_str() {
            "discrete" => (ActionSpace::Discrete(n_out), Vec::new()),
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
        let mut pol = Policy::from_parts(net, space, 0.0);
        pol.log_std = log_std;
        pol.normalizer = normalizer;
        Ok((pol, meta))
    }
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
