//! Behaviour cloning: maximum likelihood of the demonstrated actions, imitation's `BC`.
//!
//! Loss per minibatch (imitation's `BehaviorCloningLossCalculator`):
//!
//!   L(θ) = −mean log π_θ(a|s) − ent_weight·mean H(π_θ(·|s)) + l2_weight·½‖θ‖²
//!
//! minimised by Adam over shuffled minibatches for a number of epochs. The inputs are the
//! observations standardised by the demonstrations' mean and std; that normaliser is frozen
//! into the policy file (`obs_mean`, `obs_std`), so the saved policy acts on raw observations.

use ndarray::{Array1, Array2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use irl::{Error, Progress, Result};

use crate::checkpoint::{Checkpoint, State, Stateful};
use crate::expert::ExpertData;
use crate::nn::{Adam, AdamConfig, shuffle};
use crate::policy::{ActionSpace, Policy};

/// BC's settings (imitation 1.0's defaults).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BcConfig {
    /// Minibatch size.
    pub batch_size: usize,
    /// Passes over the demonstrations.
    pub epochs: usize,
    /// Adam's learning rate.
    pub learning_rate: f64,
    /// Weight of the entropy bonus.
    pub ent_weight: f64,
    /// Weight of the L2 penalty ½‖θ‖².
    pub l2_weight: f64,
    /// Hidden widths of the policy (imitation's `FeedForward32Policy`: 32, 32).
    pub hidden: Vec<usize>,
    /// Initial log std of a Gaussian policy.
    pub log_std_init: f64,
}

impl Default for BcConfig {
    fn default() -> Self {
        BcConfig {
            batch_size: 32,
            epochs: 10,
            learning_rate: 1e-3,
            ent_weight: 1e-3,
            l2_weight: 0.0,
            hidden: vec![32, 32],
            log_std_init: 0.0,
        }
    }
}

impl BcConfig {
    /// Check the settings; the error names the first bad field.
    pub fn validate(&self) -> std::result::Result<(), String> {
        if self.batch_size == 0 {
            return Err("`batch_size` must be at least 1".into());
        }
        if self.epochs == 0 {
            return Err("`epochs` must be at least 1".into());
        }
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return Err("`learning_rate` must be positive".into());
        }
        if !(self.ent_weight.is_finite() && self.l2_weight >= 0.0 && self.l2_weight.is_finite()) {
            return Err("`ent_weight` must be finite and `l2_weight` ≥ 0".into());
        }
        if self.hidden.contains(&0) {
            return Err("`hidden` widths must be positive".into());
        }
        Ok(())
    }
}

/// One epoch's means over its minibatches.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BcEpoch {
    /// The loss L: negative log-likelihood, entropy bonus and L2 penalty.
    pub loss: f64,
    /// −mean log π_θ(a|s) of the demonstrated actions.
    pub neglogp: f64,
    /// mean H(π_θ(·|s)).
    pub entropy: f64,
}

/// A cloned policy (with the demonstrations' normaliser) and its training log.
pub struct BcFit {
    /// The cloned policy, with the demonstrations' normaliser (acts on raw observations).
    pub policy: Policy,
    /// Each epoch's means.
    pub epochs: Vec<BcEpoch>,
    /// Minibatch gradient steps taken.
    pub updates: usize,
}

/// The BC loss on inputs `x` (normalised) and actions `acts`, and its gradient (len n_params).
pub fn bc_loss_and_grad(
    policy: &Policy,
    x: ndarray::ArrayView2<'_, f64>,
    acts: ndarray::ArrayView2<'_, f64>,
    cfg: &BcConfig,
    grad: &mut [f64],
) -> BcEpoch {
    let m = x.nrows();
    let inv = 1.0 / m as f64;
    let mut ws = policy.workspace();
    let (nlp, ent) = {
        let (lp, e) = policy.logp_entropy(x, acts, &mut ws);
        (-lp.sum() * inv, e.sum() * inv)
    };
    let c_logp = Array1::from_elem(m, -inv);
    let c_ent = Array1::from_elem(m, -cfg.ent_weight * inv);
    policy.backward(&mut ws, acts, c_logp.view(), c_ent.view(), grad);
    let mut loss = nlp - cfg.ent_weight * ent;
    if cfg.l2_weight > 0.0 {
        let p = policy.params();
        loss += 0.5 * cfg.l2_weight * p.iter().map(|v| v * v).sum::<f64>();
        for (g, v) in grad.iter_mut().zip(&p) {
            *g += cfg.l2_weight * v;
        }
    }
    BcEpoch {
        loss,
        neglogp: nlp,
        entropy: ent,
    }
}

/// A BC learner that can go on learning as its data grows (DAgger): the policy with its Adam
/// state and minibatch stream.
pub struct Bc {
    /// The settings.
    pub cfg: BcConfig,
    /// The policy, on inputs already normalised (no normaliser of its own).
    pub policy: Policy,
    adam: Adam,
    rng: ChaCha8Rng,
    theta: Vec<f64>,
    /// The sample order, shuffled in place each epoch (kept across `fit` calls on data of
    /// one size, so that epochs one call at a time are the same epochs as in one call).
    order: Vec<usize>,
    /// Minibatch gradient steps taken.
    pub updates: usize,
    /// Epochs taken (over every `fit` call).
    pub epochs: usize,
}

impl Bc {
    /// A fresh policy over `obs_dim` inputs (already normalised) and `space`.
    pub fn new(obs_dim: usize, space: ActionSpace, cfg: &BcConfig, seed: u64) -> Result<Self> {
        cfg.validate()
            .map_err(|m| Error::invalid(format!("BC settings: {m}")))?;
        let mut init = ChaCha8Rng::seed_from_u64(seed);
        init.set_stream((1 << 32) + 1);
        crate::nn::ensure_fits(obs_dim, &cfg.hidden, space.n_outputs())?;
        let policy = Policy::new(obs_dim, space, &cfg.hidden, cfg.log_std_init, &mut init);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream((1 << 32) + 2);
        let adam = Adam::new(
            policy.n_params(),
            AdamConfig {
                lr: cfg.learning_rate,
                ..AdamConfig::default()
            },
        );
        Ok(Bc {
            cfg: cfg.clone(),
            theta: policy.params(),
            policy,
            adam,
            rng,
            order: Vec::new(),
            updates: 0,
            epochs: 0,
        })
    }

    /// `epochs` passes of shuffled minibatches over inputs `x` and actions `acts`; the log of
    /// each epoch.
    pub fn fit(
        &mut self,
        x: ndarray::ArrayView2<'_, f64>,
        acts: ndarray::ArrayView2<'_, f64>,
        epochs: usize,
        progress: &dyn Progress,
    ) -> Result<Vec<BcEpoch>> {
        let n = x.nrows();
        let mb = self.cfg.batch_size.min(n).max(1);
        if self.order.len() != n {
            self.order = (0..n).collect();
        }
        let mut idx = std::mem::take(&mut self.order);
        let mut xb = Array2::<f64>::zeros((mb, x.ncols()));
        let mut ab = Array2::<f64>::zeros((mb, acts.ncols()));
        let mut grad = vec![0.0; self.policy.n_params()];
        let mut log = Vec::with_capacity(epochs.min(1 << 16));
        for _ in 0..epochs {
            let epoch = self.epochs;
            self.epochs += 1;
            shuffle(&mut idx, &mut self.rng);
            let mut sum = BcEpoch {
                loss: 0.0,
                neglogp: 0.0,
                entropy: 0.0,
            };
            let mut k = 0usize;
            for chunk in idx.chunks(mb) {
                let m = chunk.len();
                for (r, &i) in chunk.iter().enumerate() {
                    xb.row_mut(r).assign(&x.row(i));
                    ab.row_mut(r).assign(&acts.row(i));
                }
                let s = bc_loss_and_grad(
                    &self.policy,
                    xb.slice(ndarray::s![..m, ..]),
                    ab.slice(ndarray::s![..m, ..]),
                    &self.cfg,
                    &mut grad,
                );
                if !s.loss.is_finite() {
                    return Err(Error::Numeric(format!(
                        "BC diverged in epoch {epoch} (non-finite loss); try a smaller learning rate"
                    )));
                }
                self.adam.step(&mut self.theta, &mut grad);
                self.policy.set_params(&self.theta);
                sum.loss += s.loss;
                sum.neglogp += s.neglogp;
                sum.entropy += s.entropy;
                k += 1;
                self.updates += 1;
                progress.inc(1);
                progress.check()?;
            }
            let kf = k as f64;
            let e = BcEpoch {
                loss: sum.loss / kf,
                neglogp: sum.neglogp / kf,
                entropy: sum.entropy / kf,
            };
            progress.message(&format!("epoch {} loss {:.4}", epoch + 1, e.loss));
            log.push(e);
        }
        self.order = idx;
        Ok(log)
    }
}

impl Stateful for Bc {
    fn save_state(&self, key: &str, s: &mut State) {
        self.policy.save_state(&format!("{key}.policy"), s);
        self.adam.save_state(&format!("{key}.adam"), s);
        s.put_rng(&format!("{key}.rng"), &self.rng);
        let order: Vec<u64> = self.order.iter().map(|&i| i as u64).collect();
        s.put_words(&format!("{key}.order"), &order);
        s.put_count(&format!("{key}.updates"), self.updates as u64);
        s.put_count(&format!("{key}.epochs"), self.epochs as u64);
    }
    fn load_state(&mut self, key: &str, s: &State) -> Result<()> {
        self.policy.load_state(&format!("{key}.policy"), s)?;
        self.theta = self.policy.params();
        self.adam.load_state(&format!("{key}.adam"), s)?;
        self.rng = s.rng(&format!("{key}.rng"))?;
        let order = s.words_any(&format!("{key}.order"))?;
        let n = order.len();
        let mut seen = vec![false; n];
        for &i in &order {
            if i as usize >= n || std::mem::replace(&mut seen[i as usize], true) {
                return Err(Error::invalid(format!(
                    "checkpoint: key `{key}.order`: not a permutation of 0..{n}"
                )));
            }
        }
        self.order = order.into_iter().map(|i| i as usize).collect();
        self.updates = s.count(&format!("{key}.updates"), u64::MAX >> 1)? as usize;
        self.epochs = s.count(&format!("{key}.epochs"), u64::MAX >> 1)? as usize;
        Ok(())
    }
}

/// A BC epoch's means as floats, for checkpoints.
pub(crate) fn epochs_to_floats(log: &[BcEpoch]) -> Vec<f64> {
    log.iter()
        .flat_map(|e| [e.loss, e.neglogp, e.entropy])
        .collect()
}

/// [`epochs_to_floats`] back.
pub(crate) fn epochs_of_floats(v: &[f64]) -> Result<Vec<BcEpoch>> {
    if !v.len().is_multiple_of(3) {
        return Err(Error::invalid(
            "checkpoint: the epochs' log is not a whole number of rows",
        ));
    }
    Ok(v.chunks(3)
        .map(|r| BcEpoch {
            loss: r[0],
            neglogp: r[1],
            entropy: r[2],
        })
        .collect())
}

/// Clone the demonstrations `expert` into a policy over `space`.
pub fn train_bc(
    expert: &ExpertData,
    space: ActionSpace,
    cfg: &BcConfig,
    seed: u64,
    checkpoint: Option<&Checkpoint>,
    progress: &dyn Progress,
) -> Result<BcFit> {
    let norm = expert.obs_normalizer();
    let x = norm.apply(expert.obs.view());
    let mut bc = Bc::new(x.ncols(), space, cfg, seed)?;
    let mb = cfg.batch_size.min(x.nrows()).max(1);
    let per_epoch = x.nrows().div_ceil(mb) as u64;
    progress.set_len(per_epoch * cfg.epochs as u64);
    let made_by = format!(
        "BC\n{cfg:?}\nseed {seed}\ndemonstrations {:016x}",
        expert.fingerprint()
    );
    let total = cfg.epochs as u64;
    let mut epochs = Vec::with_capacity(cfg.epochs.min(1 << 16));
    let mut start = 0;
    if let Some(st) = Checkpoint::resume(checkpoint, &made_by)? {
        start = st.count("loop.epochs", total)?;
        bc.load_state("bc", &st)?;
        epochs = epochs_of_floats(st.floats_any("loop.log")?)?;
        if epochs.len() as u64 != start {
            return Err(Error::invalid(format!(
                "checkpoint: key `loop.log`: {} epochs logged, {start} done",
                epochs.len()
            )));
        }
        progress.inc(start * per_epoch);
    }
    for done in start..total {
        epochs.extend(bc.fit(x.view(), expert.acts.view(), 1, progress)?);
        if let Some(c) = checkpoint
            && c.due(done + 1, total)
        {
            let mut st = State::new();
            st.put_count("loop.epochs", done + 1);
            bc.save_state("bc", &mut st);
            st.put("loop.log", &epochs_to_floats(&epochs));
            c.save(st, &made_by)?;
        }
    }
    let mut policy = bc.policy;
    policy.set_normalizer(Some(norm));
    Ok(BcFit {
        policy,
        epochs,
        updates: bc.updates,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::checkpoint::StopAfter;

    /// Stopped in the middle of an epoch after saves every 3 epochs, then resumed: the
    /// policy of a run never stopped, bit for bit.
    #[test]
    fn a_resumed_fit_is_the_uninterrupted_one() {
        let n = 300;
        let obs = Array2::from_shape_fn((n, 3), |(i, j)| ((i * 7 + j * 13) % 17) as f64 * 0.1);
        let acts = Array2::from_shape_fn((n, 1), |(i, _)| ((i * 5) % 3) as f64);
        let expert = ExpertData {
            next_obs: obs.clone(),
            obs,
            acts,
            terminal: vec![false; n],
            episode_len: vec![0; n],
            time_limit: 100,
            n_traj: 3,
            termination_rule: "test",
        };
        let cfg = BcConfig {
            epochs: 12,
            ..BcConfig::default()
        };
        let space = ActionSpace::Discrete(3);
        let whole = train_bc(&expert, space.clone(), &cfg, 4, None, &irl::NoProgress).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let ck = Checkpoint {
            dir: dir.path().to_path_buf(),
            every: 3,
            resume: false,
        };
        // 10 minibatches an epoch: stopped in epoch 8, after the save of epoch 6.
        let stop = StopAfter::new(75);
        let r = train_bc(&expert, space.clone(), &cfg, 4, Some(&ck), &stop);
        assert!(matches!(r, Err(Error::Interrupted)));
        let ck = Checkpoint { resume: true, ..ck };
        let resumed = train_bc(&expert, space, &cfg, 4, Some(&ck), &irl::NoProgress).unwrap();
        assert_eq!(resumed.policy.params(), whole.policy.params());
        assert_eq!(resumed.epochs, whole.epochs);
        assert_eq!(resumed.updates, whole.updates);
    }
}
