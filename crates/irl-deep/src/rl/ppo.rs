//! Proximal policy optimisation (Schulman et al. 2017), CleanRL-style: the loop is visible,
//! the hyper-parameters are one [`PpoConfig`].
//!
//! Per update: collect `n_envs × n_steps` transitions (GAE(λ) advantages, bootstrapping on
//! truncation, running observation normalisation, optional reward scaling: see
//! [`super::rollout`]), then `n_epochs` passes of shuffled minibatches minimising
//!
//!   L = −mean min(ρA, clip(ρ, 1±ε)A) − c_H·mean H(π) + c_V·mean (V − R)²
//!
//! (advantages normalised per minibatch, optional value clipping, the joint gradient norm
//! clipped, Adam with an optional linear learning-rate and clip-range anneal).

use ndarray::{Array1, Array2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use irl::{Progress, Result};

use crate::checkpoint::{State, Stateful};

use crate::nn::{Adam, AdamConfig, Workspace, clip_grad_norm, shuffle};
use crate::policy::{Policy, PolicyWorkspace, ValueNet};
use crate::rl::config::PpoConfig;
use crate::rl::objectives::{clipped_surrogate, linear_schedule, normalize_advantages, value_loss};
use crate::rl::rollout::{RewardSource, RolloutBuffer};
use crate::rl::{Trained, UpdateStats};

/// PPO's learner state: policy, value function, their optimisers and scratch buffers.
pub struct Ppo {
    /// The settings.
    pub cfg: PpoConfig,
    /// The policy π_θ, over network inputs.
    pub policy: Policy,
    /// The value function V, over network inputs.
    pub value: ValueNet,
    pol_adam: Adam,
    val_adam: Adam,
    rng: ChaCha8Rng,
    theta: Vec<f64>,
    gp: Vec<f64>,
    gv: Vec<f64>,
    parts: [Part; 2],
}

impl Ppo {
    /// Fresh networks for `obs_dim` inputs and `policy`'s action space, drawn from `seed`.
    pub fn new(cfg: PpoConfig, policy: Policy, value: ValueNet, seed: u64) -> Self {
        let adam = AdamConfig {
            lr: cfg.learning_rate,
            eps: cfg.adam_eps,
            ..AdamConfig::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream((1 << 32) + 2);
        Ppo {
            pol_adam: Adam::new(policy.n_params(), adam),
            val_adam: Adam::new(value.net.n_params(), adam),
            theta: policy.params(),
            gp: vec![0.0; policy.n_params()],
            gv: vec![0.0; value.net.n_params()],
            parts: [Part::default(), Part::default()],
            rng,
            cfg,
            policy,
            value,
        }
    }

    /// One PPO update on a collected batch; `progress` ∈ [0, 1) is the fraction of training
    /// done (for the anneals).
    pub fn update(&mut self, buf: &RolloutBuffer, progress: f64) -> UpdateStats {
        let cfg = self.cfg.clone();
        let lr = linear_schedule(cfg.learning_rate, progress, cfg.anneal_lr);
        self.pol_adam.set_lr(lr);
        self.val_adam.set_lr(lr);
        let clip = linear_schedule(cfg.clip_range, progress, cfg.anneal_clip);
        let n = buf.len();
        let mb = cfg.batch_size.min(n);
        let obs_dim = buf.x.ncols();
        let act_dim = buf.acts.ncols();
        let mut idx: Vec<usize> = (0..n).collect();
        let mut batch = Minibatch::new(mb, obs_dim, act_dim);
        let mut stats = UpdateStats::default();
        let mut n_mb = 0usize;
        'epochs: for _ in 0..cfg.n_epochs {
            shuffle(&mut idx, &mut self.rng);
            let mut kl_sum = 0.0;
            let mut kl_n = 0usize;
            for chunk in idx.chunks(mb) {
                let m = chunk.len();
                batch.gather(buf, chunk, cfg.normalize_advantage);
                let inv_m = 1.0 / m as f64;
                // Two halves on two threads when the minibatch is large enough; the split
                // depends only on m, and the halves are summed in order, so the result does
                // not depend on the number of threads.
                let split = if m >= 2 * MIN_ROWS_PER_PART { m / 2 } else { m };
                let (p0, p1) = self.parts.split_at_mut(1);
                let (s0, s1) = if split < m {
                    rayon::join(
                        || {
                            p0[0].grad(
                                &self.policy,
                                &self.value,
                                &cfg,
                                clip,
                                inv_m,
                                &batch,
                                0..split,
                            )
                        },
                        || {
                            p1[0].grad(
                                &self.policy,
                                &self.value,
                                &cfg,
                                clip,
                                inv_m,
                                &batch,
                                split..m,
                            )
                        },
                    )
                } else {
                    let s0 = p0[0].grad(&self.policy, &self.value, &cfg, clip, inv_m, &batch, 0..m);
                    (s0, PartStats::default())
                };
                self.gp.copy_from_slice(&p0[0].gp);
                self.gv.copy_from_slice(&p0[0].gv);
                if split < m {
                    for (g, h) in self.gp.iter_mut().zip(&p1[0].gp) {
                        *g += h;
                    }
                    for (g, h) in self.gv.iter_mut().zip(&p1[0].gv) {
                        *g += h;
                    }
                }
                kl_sum += s0.kl + s1.kl;
                kl_n += m;
                stats.clip_fraction += s0.clipped + s1.clipped;
                stats.grad_norm +=
                    clip_grad_norm(&mut [&mut self.gp, &mut self.gv], cfg.max_grad_norm);
                self.pol_adam.step(&mut self.theta, &mut self.gp);
                self.policy.set_params(&self.theta);
                self.val_adam
                    .step(self.value.net.params_mut(), &mut self.gv);
                stats.policy_loss += (s0.pg_loss + s1.pg_loss) * inv_m;
                stats.value_loss += (s0.v_loss + s1.v_loss) * inv_m;
                stats.entropy += (s0.entropy + s1.entropy) * inv_m;
                stats.samples += m;
                n_mb += 1;
                if let Some(t) = cfg.target_kl
                    && kl_sum / kl_n as f64 > 1.5 * t
                {
                    stats.approx_kl = kl_sum / kl_n as f64;
                    break 'epochs;
                }
            }
            stats.approx_kl = kl_sum / kl_n.max(1) as f64;
        }
        let k = n_mb.max(1) as f64;
        stats.clip_fraction /= stats.samples.max(1) as f64;
        stats.policy_loss /= k;
        stats.value_loss /= k;
        stats.entropy /= k;
        stats.grad_norm /= k;
        stats.updates = n_mb;
        stats
    }
}

/// Below this many rows per half, a minibatch is not split across threads.
const MIN_ROWS_PER_PART: usize = 32;

/// One minibatch gathered from the rollout (advantages already normalised).
struct Minibatch {
    m: usize,
    x: Array2<f64>,
    a: Array2<f64>,
    adv: Vec<f64>,
    logp_old: Vec<f64>,
    v_old: Vec<f64>,
    ret: Vec<f64>,
}

impl Minibatch {
    fn new(mb: usize, obs_dim: usize, act_dim: usize) -> Self {
        Minibatch {
            m: 0,
            x: Array2::zeros((mb, obs_dim)),
            a: Array2::zeros((mb, act_dim)),
            adv: vec![0.0; mb],
            logp_old: vec![0.0; mb],
            v_old: vec![0.0; mb],
            ret: vec![0.0; mb],
        }
    }

    fn gather(&mut self, buf: &RolloutBuffer, rows: &[usize], normalize: bool) {
        self.m = rows.len();
        for (r, &k) in rows.iter().enumerate() {
            self.x.row_mut(r).assign(&buf.x.row(k));
            self.a.row_mut(r).assign(&buf.acts.row(k));
            self.adv[r] = buf.advantages[k];
            self.logp_old[r] = buf.logp[k];
            self.v_old[r] = buf.values[k];
            self.ret[r] = buf.returns[k];
        }
        if normalize {
            normalize_advantages(&mut self.adv[..self.m]);
        }
    }
}

/// Sums over a part of a minibatch.
#[derive(Clone, Copy, Debug, Default)]
struct PartStats {
    pg_loss: f64,
    v_loss: f64,
    entropy: f64,
    kl: f64,
    clipped: f64,
}

/// Scratch of one thread's share of a minibatch: workspaces and its gradient.
#[derive(Default)]
struct Part {
    pws: PolicyWorkspace,
    vws: Workspace,
    gp: Vec<f64>,
    gv: Vec<f64>,
    c_logp: Array1<f64>,
    c_ent: Array1<f64>,
    dv: Array1<f64>,
}

impl Part {
    /// The loss gradient (policy into `gp`, value into `gv`) of rows `rows` of the minibatch,
    /// each sample weighted 1/m of the whole minibatch.
    #[allow(clippy::too_many_arguments)]
    fn grad(
        &mut self,
        policy: &Policy,
        value: &ValueNet,
        cfg: &PpoConfig,
        clip: f64,
        inv_m: f64,
        b: &Minibatch,
        rows: std::ops::Range<usize>,
    ) -> PartStats {
        let k = rows.len();
        if self.gp.len() != policy.n_params() {
            self.gp = vec![0.0; policy.n_params()];
            self.gv = vec![0.0; value.net.n_params()];
        }
        if self.c_logp.len() < k {
            self.c_logp = Array1::zeros(k);
            self.c_ent = Array1::zeros(k);
            self.dv = Array1::zeros(k);
        }
        let x = b.x.slice(ndarray::s![rows.clone(), ..]);
        let a = b.a.slice(ndarray::s![rows.clone(), ..]);
        let mut st = PartStats::default();
        {
            let (lp, ent) = policy.logp_entropy(x, a, &mut self.pws);
            for (r, i) in rows.clone().enumerate() {
                let (l, g, clipped) = clipped_surrogate(lp[r], b.logp_old[i], b.adv[i], clip);
                st.pg_loss += l;
                st.entropy += ent[r];
                self.c_logp[r] = g * inv_m;
                self.c_ent[r] = -cfg.ent_coef * inv_m;
                let log_ratio = lp[r] - b.logp_old[i];
                st.kl += log_ratio.exp() - 1.0 - log_ratio;
                if clipped {
                    st.clipped += 1.0;
                }
            }
        }
        policy.backward(
            &mut self.pws,
            a,
            self.c_logp.slice(ndarray::s![..k]),
            self.c_ent.slice(ndarray::s![..k]),
            &mut self.gp,
        );
        {
            let v = value.forward(x, &mut self.vws);
            for (r, i) in rows.clone().enumerate() {
                let (l, g) = value_loss(v[r], b.v_old[i], b.ret[i], cfg.clip_range_vf);
                // SB3's value loss is the mean squared error: 2·(½e²).
                st.v_loss += 2.0 * l;
                self.dv[r] = cfg.vf_coef * 2.0 * g * inv_m;
            }
        }
        value.backward(&mut self.vws, self.dv.slice(ndarray::s![..k]), &mut self.gv);
        st
    }
}

/// Train PPO on `env_id` for (at least) `total_steps` environment steps with rewards from
/// `reward` (the one loop, [`crate::rl::on_policy::train`]). The returned policy carries the
/// frozen observation normaliser.
pub fn train_ppo<'a>(
    env: impl Into<crate::rl::Simulator<'a>>,
    cfg: &PpoConfig,
    total_steps: u64,
    seed: u64,
    reward: &mut dyn RewardSource,
    progress: &dyn Progress,
) -> Result<Trained> {
    let algo = crate::rl::OnPolicy::Ppo(cfg.clone());
    crate::rl::on_policy::train(env, &algo, total_steps, seed, reward, progress)
}

impl Stateful for Ppo {
    fn save_state(&self, key: &str, s: &mut State) {
        self.policy.save_state(&format!("{key}.policy"), s);
        self.value.save_state(&format!("{key}.value"), s);
        self.pol_adam.save_state(&format!("{key}.pol_adam"), s);
        self.val_adam.save_state(&format!("{key}.val_adam"), s);
        s.put_rng(&format!("{key}.rng"), &self.rng);
    }
    fn load_state(&mut self, key: &str, s: &State) -> Result<()> {
        self.policy.load_state(&format!("{key}.policy"), s)?;
        self.theta = self.policy.params();
        self.value.load_state(&format!("{key}.value"), s)?;
        self.pol_adam.load_state(&format!("{key}.pol_adam"), s)?;
        self.val_adam.load_state(&format!("{key}.val_adam"), s)?;
        self.rng = s.rng(&format!("{key}.rng"))?;
        Ok(())
    }
}
