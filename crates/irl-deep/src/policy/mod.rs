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
//!
//! One file each: the action spaces (`space.rs`, [`ActionSpace`]), observation normalisation
//! (`normalize.rs`, [`RunningObsNorm`], [`ObsNormalizer`]), the action distributions
//! (`dist.rs`, [`Dist`]), the Fisher-vector product (`fisher.rs`, [`Fisher`]), the value
//! network (`value.rs`, [`ValueNet`]) and the policy file (`file.rs`); this one is the
//! policy itself.

mod dist;
mod file;
mod fisher;
mod normalize;
mod space;
mod value;

pub use crate::netfile::Metadata;
pub use dist::Dist;
pub use fisher::Fisher;
pub use normalize::{OBS_CLIP, OBS_VAR_EPS, ObsNormalizer, RunningObsNorm};
pub use space::ActionSpace;
pub use value::ValueNet;

use dist::{LN_2PI, gaussian_entropy, log_softmax_into};
use ndarray::{Array1, Array2, ArrayView1, ArrayView2, ArrayViewMut2};
use rand::Rng;
use rand_distr::Distribution;

use crate::nn::{Init, Mlp, Workspace};

/// A stochastic MLP policy: categorical over the network's logits, a diagonal Gaussian with
/// the network's mean and a state-independent `log_std` parameter vector, or (SAC's) a
/// tanh-squashed Gaussian whose network gives the mean and the log-std of the pre-tanh u.
///
/// Flat parameters (for optimisers, CG, line search) are the network's, then `log_std`.
#[derive(Clone, Debug, PartialEq)]
pub struct Policy {
    net: Mlp,
    space: ActionSpace,
    log_std: Vec<f64>,
    normalizer: Option<ObsNormalizer>,
    /// The squashed Gaussian: the network's outputs are the means (first `act_dim`), then the
    /// log-stds (clamped to [`LOG_STD_MIN`, `LOG_STD_MAX`]) of u; the action is
    /// low + (tanh u + 1)(high − low)/2.
    squash: bool,
}

/// The clamp of a squashed policy's state-dependent log-std (SB3's SAC: −20 and 2).
pub const LOG_STD_MIN: f64 = -20.0;
/// See [`LOG_STD_MIN`].
pub const LOG_STD_MAX: f64 = 2.0;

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
            squash: false,
        }
    }

    /// A tanh-squashed policy around `net`: a Gaussian whose outputs are the `act_dim` means
    /// then the `act_dim` log-stds of the pre-tanh u (SAC), or, with `act_dim` outputs, the
    /// deterministic a = tanh(net(x)) (TD3). Err(`Invalid`) unless `space` is a box with finite
    /// bounds; panics if the network's width is neither.
    pub fn squashed(net: Mlp, space: ActionSpace) -> irl::Result<Self> {
        crate::rl::soft::Bounds::from_space(&space)?;
        let m = space.act_dim();
        assert!(
            net.n_out() == 2 * m || net.n_out() == m,
            "Policy: a squashed policy's network gives means (and log-stds)"
        );
        Ok(Self {
            net,
            space,
            log_std: Vec::new(),
            normalizer: None,
            squash: true,
        })
    }

    /// Whether this is a tanh-squashed policy ([`Policy::squashed`]).
    pub fn is_squashed(&self) -> bool {
        self.squash
    }

    /// Whether this is a deterministic squashed policy (TD3's: no log-std head).
    pub fn is_deterministic(&self) -> bool {
        self.squash && self.net.n_out() == self.act_dim()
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

    /// The action distributions for network inputs `x` `(batch, obs_dim)`. Panics for a
    /// squashed policy (its distribution is not a [`Dist`]; SAC works on its network).
    pub fn dist(&self, x: ArrayView2<'_, f64>, ws: &mut PolicyWorkspace) -> Dist {
        assert!(
            !self.squash,
            "Policy::dist: a squashed policy's distribution is not a Dist"
        );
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
        self.space.clip(acts.view_mut());
    }

    /// Deterministic actions for raw observations `(batch, obs_dim)`: argmax of the logits,
    /// the mean clipped to the bounds, or low + (tanh(mean) + 1)(high − low)/2 for a squashed
    /// policy (spec §5).
    pub fn act_deterministic(&self, obs: ArrayView2<'_, f64>) -> Array2<f64> {
        let x = self.normalize(obs);
        let mut ws = self.workspace();
        if self.squash {
            let out = self.net.forward(x.view(), &mut ws.net);
            let m = self.act_dim();
            let bounds = crate::rl::soft::Bounds::from_space(&self.space).expect("checked");
            let mut a = Array2::zeros((out.nrows(), m));
            let mut unit = vec![0.0; m];
            for (row, mut dst) in out.rows().into_iter().zip(a.rows_mut()) {
                for j in 0..m {
                    unit[j] = crate::nn::tanh(row[j]);
                }
                bounds.to_env(&unit, dst.as_slice_mut().expect("contiguous"));
            }
            return a;
        }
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
        if self.is_deterministic() {
            // Nothing to draw: the action is the policy's, its log-density not defined (0).
            let a = self.act_deterministic(obs);
            let n = a.nrows();
            return (a, Array1::zeros(n));
        }
        if self.squash {
            return self.sample_squashed(x.view(), rng, &mut ws);
        }
        let d = self.dist(x.view(), &mut ws);
        let a = d.sample(rng);
        let lp = d.log_prob(a.view());
        (a, lp)
    }

    /// A squashed policy's draws for network inputs `x`: a = low + (tanh u + 1)(high − low)/2
    /// with u = μ + σ ε, and log π(a) in the environment's units (the box's log-det
    /// subtracted).
    fn sample_squashed<R: Rng + ?Sized>(
        &self,
        x: ArrayView2<'_, f64>,
        rng: &mut R,
        ws: &mut PolicyWorkspace,
    ) -> (Array2<f64>, Array1<f64>) {
        use crate::rl::soft::{Bounds, squashed_sample};
        let out = self.net.forward(x, &mut ws.net);
        let m = self.act_dim();
        let bounds = Bounds::from_space(&self.space).expect("checked");
        let mut a = Array2::zeros((out.nrows(), m));
        let mut lp = Array1::zeros(out.nrows());
        let mut unit = vec![0.0; m];
        for ((row, mut dst), l) in out.rows().into_iter().zip(a.rows_mut()).zip(lp.iter_mut()) {
            let mut sum = 0.0;
            for j in 0..m {
                let eps: f64 = rand_distr::StandardNormal.sample(rng);
                let ls = row[m + j].clamp(LOG_STD_MIN, LOG_STD_MAX);
                let s = squashed_sample(row[j], ls, eps);
                unit[j] = s.action;
                sum += s.log_prob;
            }
            bounds.to_env(&unit, dst.as_slice_mut().expect("contiguous"));
            *l = sum - bounds.log_det();
        }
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
        assert!(
            !self.squash,
            "Policy::logp_entropy: not for a squashed policy"
        );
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
}
