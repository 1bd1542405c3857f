//! Adversarial inverse reinforcement learning (Fu, Luo & Levine 2018).
//!
//! The discriminator has a special form: with f(s, a, s') = g(s) + γ·h(s') − h(s) (a
//! state-only reward g and a shaping potential h, h(s') = 0 at terminal states),
//!
//!   D_T(s, a, s') = exp f / (exp f + π(a|s))   (the teacher's probability),
//!
//! so in the lecture's convention D = p(learner) = σ(z) with logit z = log π(a|s) − f. The
//! generator's reward is log D_T − log(1 − D_T) = f − log π(a|s) (an entropy-regularised
//! reward f; other forms: [`RewardForm`]). At optimum g recovers the reward up to a constant
//! and h the value function. π(a|s) is the acting policy's, refreshed before every rollout.
//!
//! The generator's reward weighs log π by w = 0.5 (`entropy_weight`): f − w·log π. At the
//! optimum f = log π_T and w = 1 makes the generator minimise KL(π ‖ π_T), but g + γh' − h
//! cannot be that sharp: with w = 1 the entropy bonus kept Pendulum-v1's policy far too wide,
//! and Fu et al.'s own scripts' 0.1 lost the CartPoles (docs/design/defaults.md).
//!
//! Absorbing states (the default, see [`crate::adversarial::absorbing`]): g and h see the
//! absorbing indicator as one more input; a terminated step's s' is the absorbing state s_a,
//! and each termination adds one (s_a, s_a) transition, for the demonstrations and the
//! rollouts alike, where the learner's log π is [`absorbing_log_prob`] (0 for discrete
//! actions, s_a's single action; for continuous ones the rollout's mean log π, so that s_a's
//! reward carries the level of log π that f carries on the states alive). Two choices make
//! the exported g rank ending against going on, so that it can be optimised again:
//! - h(s_a) = 0, as a terminal state's potential is without absorbing states: a learned
//!   h(s_a) makes f(s_a, s_a) = g(s_a) − (1 − γ)h(s_a) and leaves g(s_a) free;
//! - g(s_a) is not g's network's but the optimal discriminator's at that single point,
//!   g(s_a) = f(s_a, s_a) = ln(ρ_T(s_a) / ρ_L(s_a)) + log π(s_a) ([`absorbing_log_ratio`]),
//!   with ρ(s_a) the absorbing state's share of each side's occupancy ([`AbsorbingWeight`]),
//!   the learner's pooled over every rollout so far. Computed by the network (whose inputs
//!   at s_a are the demonstrations' mean state plus the indicator), it followed the
//!   demonstrations' rising g once the learner stopped terminating, above the g of a random
//!   policy's states, and a fresh policy re-optimising g learned to fall at once; a learned
//!   scalar moved too slowly (Adam's steps are at most its learning rate).
//!   docs/design/defaults.md has the numbers.

use ndarray::{Array1, Array2, ArrayView2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use irl::{Progress, Result};

pub use crate::adversarial::absorbing::absorbing_log_ratio;
use crate::adversarial::absorbing::{
    AbsorbingWeight, Occupancy, absorbing_input, absorbing_log_prob,
};
use crate::adversarial::gail::sample_indices;
use crate::adversarial::reward_file::{LearnedReward, RewardModel};
use crate::adversarial::{
    Generator, InputNorm, InputStats, RewardForm, RewardNorm, SourceState, discriminator_loss,
    interpolates, side_accuracies, state_inputs,
};
use crate::checkpoint::{Checkpoint, State, Stateful};
use crate::expert::ExpertData;
use crate::nn::{Adam, AdamConfig, Init, Mlp, Workspace};
use crate::policy::{ActionSpace, Dist, ObsNormalizer, Policy};
use crate::rl::{PpoConfig, RewardSource, Trained, TransitionBatch, TrpoConfig};

/// AIRL's settings (imitation's `AIRL` / `BasicShapedRewardNet` defaults where it has them).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AirlConfig {
    /// The generator and its settings (TRPO as in Fu et al.; PPO as imitation).
    #[serde(skip)]
    pub generator: Generator,
    /// Hidden widths of g(s) (imitation: 32).
    pub reward_hidden: Vec<usize>,
    /// Hidden widths of h(s) (imitation: 32, 32).
    pub potential_hidden: Vec<usize>,
    /// Adam's learning rate for g and h (torch default 1e-3).
    pub disc_lr: f64,
    /// Discriminator minibatch steps per round.
    pub n_disc_updates_per_round: usize,
    /// Teacher transitions (and as many learner transitions) per discriminator step.
    pub demo_batch_size: usize,
    /// Standardise the generator's reward by its running mean / std, then clip to ±reward_clip.
    pub normalize_reward: bool,
    /// Also subtract the running mean (see [`RewardNorm`]; off by default).
    pub center_reward: bool,
    /// Clip the (standardised) reward to ±this.
    pub reward_clip: f64,
    /// The generator's reward as a function of the logit z = log π − f (`logit`: f − log π).
    pub reward_form: RewardForm,
    /// Complete terminated episodes with an absorbing state.
    pub absorbing: bool,
    /// The absorbing state's occupancy per termination (see [`AbsorbingWeight`]).
    pub absorbing_weight: AbsorbingWeight,
    /// How g's and h's observation inputs are standardised (see [`InputNorm`]).
    pub input_norm: InputNorm,
    /// Weight λ of the gradient penalty (λ/2)·E(‖∇g(ŝ)‖² + ‖∇h(ŝ)‖²) at states ŝ between
    /// the learner's and the teacher's (see [`interpolates`]; 0 = none).
    pub grad_penalty: f64,
    /// Weight w of log π in the generator's reward, which takes the logit w·log π − f (the
    /// `logit` form: f − w·log π, an entropy bonus of weight w); the discriminator keeps
    /// w = 1. See the module doc.
    pub entropy_weight: f64,
    /// With `absorbing`: f on the states alive is put in the fixed-horizon measure of
    /// g(s_a), f + ln(L_T/L_L)
    /// ([`live_log_ratio`](crate::adversarial::absorbing::live_log_ratio)).
    pub live_shift: bool,
    /// With `absorbing`: the weight per rollout of the learner's earlier rollouts in its
    /// absorbing occupancy, in (0, 1]: 1 pools every rollout alike, less weighs the recent
    /// ones (about 1/(1 − decay) rollouts).
    pub learner_decay: f64,
}

impl AirlConfig {
    /// Defaults for a Gymnasium id with a TRPO generator (the per-env TRPO settings).
    pub fn trpo(env_id: &str) -> Self {
        AirlConfig {
            generator: Generator::Trpo(TrpoConfig::for_env(env_id)),
            ..Self::for_env(env_id)
        }
    }
    /// Defaults for a Gymnasium id with a PPO generator (the per-env PPO settings).
    pub fn ppo(env_id: &str) -> Self {
        AirlConfig {
            generator: Generator::Ppo(PpoConfig::for_env(env_id)),
            ..Self::for_env(env_id)
        }
    }
    fn for_env(env_id: &str) -> Self {
        match env_id {
            // Without terminations nothing but the states tells a fallen pole, and 4 steps
            // per round of 1024 samples let D follow the noise (some seeds learned to drop the
            // pole); 2 only here, as they are too few on CartPole-v1 (docs/design/defaults.md).
            "seals/CartPole-v0" => AirlConfig {
                n_disc_updates_per_round: 2,
                ..Self::base()
            },
            _ => Self::base(),
        }
    }
    pub(crate) fn base() -> Self {
        AirlConfig {
            generator: Generator::Trpo(TrpoConfig::default()),
            reward_hidden: vec![32],
            potential_hidden: vec![32, 32],
            disc_lr: 1e-3,
            n_disc_updates_per_round: 4,
            demo_batch_size: 1024,
            normalize_reward: true,
            center_reward: false,
            reward_clip: 10.0,
            reward_form: RewardForm::Logit,
            absorbing: true,
            absorbing_weight: AbsorbingWeight::Remaining,
            input_norm: InputNorm::Demos,
            grad_penalty: 0.0,
            entropy_weight: 0.5,
            live_shift: true,
            learner_decay: 1.0,
        }
    }

    /// The absorbing-state weighting when absorbing states are on.
    pub fn absorbing_use(&self) -> Option<AbsorbingWeight> {
        self.absorbing.then_some(self.absorbing_weight)
    }

    /// Check the settings; the error names the first bad field.
    pub fn validate(&self) -> std::result::Result<(), String> {
        if self.reward_hidden.contains(&0) || self.potential_hidden.contains(&0) {
            return Err("`reward_hidden` and `potential_hidden` widths must be positive".into());
        }
        if !(self.disc_lr > 0.0 && self.disc_lr.is_finite()) {
            return Err(format!("`disc_lr` must be positive, got {}", self.disc_lr));
        }
        if !(self.learner_decay > 0.0 && self.learner_decay <= 1.0) {
            return Err(format!(
                "`learner_decay` must be in (0, 1], got {}",
                self.learner_decay
            ));
        }
        if self.demo_batch_size == 0 || self.n_disc_updates_per_round == 0 {
            return Err(
                "`demo_batch_size` and `n_disc_updates_per_round` must be at least 1".into(),
            );
        }
        if self.reward_clip.is_nan() || self.reward_clip <= 0.0 {
            return Err("`reward_clip` must be positive".into());
        }
        if !(self.grad_penalty >= 0.0 && self.grad_penalty.is_finite()) {
            return Err(format!(
                "`grad_penalty` must be ≥ 0, got {}",
                self.grad_penalty
            ));
        }
        if !(self.entropy_weight >= 0.0 && self.entropy_weight.is_finite()) {
            return Err(format!(
                "`entropy_weight` must be ≥ 0, got {}",
                self.entropy_weight
            ));
        }
        if self.absorbing && self.generator.gamma() >= 1.0 {
            return Err("absorbing states need the generator's `gamma` below 1".into());
        }
        Ok(())
    }
}

/// The shaped discriminator: g and h, with one Adam over both parameter vectors.
#[derive(Clone, Debug)]
pub struct ShapedDiscriminator {
    /// g(s): the state-only reward.
    pub g: Mlp,
    /// h(s): the shaping potential.
    pub h: Mlp,
    /// Discount γ of the shaping term γ·h(s') (the generator's).
    pub gamma: f64,
    /// Whether the inputs end with the absorbing indicator (h(s_a) is then pinned at 0).
    pub absorbing: bool,
    /// g(s_a), the absorbing state's reward (with `absorbing`; set by the caller, see the
    /// module doc).
    pub g_abs: f64,
    /// Weight λ of the gradient penalty on g and h (see [`AirlConfig::grad_penalty`]).
    pub grad_penalty: f64,
    adam: Adam,
    ws_g: Workspace,
    ws_h: Workspace,
    ws_h2: Workspace,
    /// Accuracy on the learner's and the teacher's rows of the last loss evaluation.
    pub last_accuracies: (f64, f64),
}

/// One batch of discriminator inputs: normalised s and s', terminal flags, log π(a|s).
pub struct ShapedBatch<'a> {
    /// Normalised states s `(n, n_in)`.
    pub s: ArrayView2<'a, f64>,
    /// Normalised states reached s' `(n, n_in)` (s_a after a termination, with absorbing states).
    pub s_next: ArrayView2<'a, f64>,
    /// Where h(s') is pinned at 0: a termination without absorbing states.
    pub terminal: &'a [bool],
    /// log π(a|s) of the acting policy, per row.
    pub logp: &'a [f64],
}

impl ShapedDiscriminator {
    /// g and h over `n_in` inputs (the observation, plus the absorbing indicator when used).
    pub fn new(n_in: usize, cfg: &AirlConfig, gamma: f64, rng: &mut ChaCha8Rng) -> Self {
        let sizes = |hidden: &[usize]| {
            let mut s = vec![n_in];
            s.extend_from_slice(hidden);
            s.push(1);
            s
        };
        let g = Mlp::new(&sizes(&cfg.reward_hidden), Init::Uniform, rng);
        let h = Mlp::new(&sizes(&cfg.potential_hidden), Init::Uniform, rng);
        let adam = Adam::new(
            g.n_params() + h.n_params(),
            AdamConfig {
                lr: cfg.disc_lr,
                ..AdamConfig::default()
            },
        );
        ShapedDiscriminator {
            g,
            h,
            gamma,
            absorbing: cfg.absorbing,
            g_abs: 0.0,
            grad_penalty: cfg.grad_penalty,
            adam,
            ws_g: Workspace::default(),
            ws_h: Workspace::default(),
            ws_h2: Workspace::default(),
            last_accuracies: (f64::NAN, f64::NAN),
        }
    }

    /// Number of parameters (g's then h's).
    pub fn n_params(&self) -> usize {
        self.g.n_params() + self.h.n_params()
    }

    /// 1 where h counts, 0 where the potential is pinned at 0: at the absorbing state (its
    /// indicator, the last input, is 1) and, for s', after a termination without one.
    fn potential_mask(&self, x: ArrayView2<'_, f64>, terminal: Option<&[bool]>) -> Vec<f64> {
        let w = x.ncols();
        (0..x.nrows())
            .map(|i| {
                let pinned = terminal.is_some_and(|t| t[i])
                    || (self.absorbing && w > 0 && x[[i, w - 1]] == 1.0);
                if pinned { 0.0 } else { 1.0 }
            })
            .collect()
    }

    /// The potential masks of a batch's s and s' rows.
    fn masks(&self, b: &ShapedBatch<'_>) -> (Vec<f64>, Vec<f64>) {
        (
            self.potential_mask(b.s, None),
            self.potential_mask(b.s_next, Some(b.terminal)),
        )
    }

    /// f(s, a, s') = g(s) + γ·h(s') − h(s) for each row, h pinned at 0 where
    /// `potential_mask` says and g(s_a) = `g_abs` (forward passes kept).
    pub fn f(&mut self, b: &ShapedBatch<'_>) -> Vec<f64> {
        let (ms, mn) = self.masks(b);
        self.f_masked(b, &ms, &mn)
    }

    /// [`Self::f`] with the batch's masks already computed.
    fn f_masked(&mut self, b: &ShapedBatch<'_>, ms: &[f64], mn: &[f64]) -> Vec<f64> {
        let g = self.g.forward(b.s, &mut self.ws_g).column(0).to_owned();
        let hs = self.h.forward(b.s, &mut self.ws_h).column(0).to_owned();
        let hn = self
            .h
            .forward(b.s_next, &mut self.ws_h2)
            .column(0)
            .to_owned();
        (0..g.len())
            .map(|i| {
                let g = if ms[i] == 0.0 { self.g_abs } else { g[i] };
                g + self.gamma * mn[i] * hn[i] - ms[i] * hs[i]
            })
            .collect()
    }

    /// Cross-entropy of z = log π − f on learner rows `l` and teacher rows `t`, its gradient
    /// (g's parameters then h's) in `grad`; returns (loss, accuracy).
    pub fn loss_and_grad<'a>(
        &mut self,
        l: &ShapedBatch<'a>,
        t: &ShapedBatch<'a>,
        grad: &mut [f64],
    ) -> (f64, f64) {
        grad.fill(0.0);
        let mut dzs = Vec::new();
        let mut zs = Vec::new();
        let masks = [self.masks(l), self.masks(t)];
        for (b, (ms, mn)) in [l, t].into_iter().zip(&masks) {
            let f = self.f_masked(b, ms, mn);
            zs.push(
                f.iter()
                    .zip(b.logp)
                    .map(|(f, lp)| lp - f)
                    .collect::<Vec<f64>>(),
            );
        }
        let mut dl = vec![0.0; zs[0].len()];
        let mut dt = vec![0.0; zs[1].len()];
        let out = discriminator_loss(&zs[0], &zs[1], &mut dl, &mut dt);
        self.last_accuracies = side_accuracies(&zs[0], &zs[1]);
        dzs.push(dl);
        dzs.push(dt);
        let (ng, nh) = (self.g.n_params(), self.h.n_params());
        let mut tmp_g = vec![0.0; ng];
        let mut tmp_h = vec![0.0; nh];
        for ((b, dz), (ms, mn)) in [l, t].into_iter().zip(&dzs).zip(&masks) {
            // dL/df = −dL/dz (none reaches g's network from s_a, where g is `g_abs`).
            let df: Array1<f64> = dz.iter().map(|d| -d).collect();
            let n = df.len();
            self.g.forward(b.s, &mut self.ws_g);
            let dg = Array2::from_shape_fn((n, 1), |(i, _)| ms[i] * df[i]);
            self.g.vjp(&mut self.ws_g, dg.view(), &mut tmp_g, None);
            for (a, v) in grad[..ng].iter_mut().zip(&tmp_g) {
                *a += v;
            }
            self.h.forward(b.s, &mut self.ws_h);
            let dhs: Array2<f64> = Array2::from_shape_fn((n, 1), |(i, _)| -ms[i] * df[i]);
            self.h.vjp(&mut self.ws_h, dhs.view(), &mut tmp_h, None);
            for (a, v) in grad[ng..ng + nh].iter_mut().zip(&tmp_h) {
                *a += v;
            }
            self.h.forward(b.s_next, &mut self.ws_h2);
            let dhn: Array2<f64> =
                Array2::from_shape_fn((n, 1), |(i, _)| self.gamma * mn[i] * df[i]);
            self.h.vjp(&mut self.ws_h2, dhn.view(), &mut tmp_h, None);
            for (a, v) in grad[ng..ng + nh].iter_mut().zip(&tmp_h) {
                *a += v;
            }
        }
        out
    }

    /// Flat parameters (g's then h's).
    pub fn params(&self) -> Vec<f64> {
        let mut p = self.g.params().to_vec();
        p.extend_from_slice(self.h.params());
        p
    }

    /// Set the flat parameters (g's then h's).
    pub fn set_params(&mut self, p: &[f64]) {
        let ng = self.g.n_params();
        self.g.set_params(&p[..ng]);
        self.h.set_params(&p[ng..]);
    }

    /// (λ/2)·mean_r (‖∇g(ŝ_r)‖² + ‖∇h(ŝ_r)‖²) over the rows of `s_hat`, its gradient added
    /// to `grad` (g's parameters then h's).
    pub fn penalty_and_grad(&mut self, s_hat: ArrayView2<'_, f64>, grad: &mut [f64]) -> f64 {
        let c = vec![self.grad_penalty / s_hat.nrows().max(1) as f64; s_hat.nrows()];
        let (gg, gh) = grad.split_at_mut(self.g.n_params());
        self.g.input_grad_penalty(s_hat, &c, &mut self.ws_g, gg)
            + self.h.input_grad_penalty(s_hat, &c, &mut self.ws_h, gh)
    }

    /// One Adam step on the cross-entropy, plus the gradient penalty at the rows of `s_hat`
    /// (None: no penalty; the caller passes [`interpolates`] of the two batches' s when
    /// `grad_penalty` > 0); returns the cross-entropy and accuracy before the step.
    pub fn step<'a>(
        &mut self,
        l: &ShapedBatch<'a>,
        t: &ShapedBatch<'a>,
        s_hat: Option<ArrayView2<'_, f64>>,
    ) -> (f64, f64) {
        let mut grad = vec![0.0; self.n_params()];
        let out = self.loss_and_grad(l, t, &mut grad);
        if let Some(s_hat) = s_hat {
            self.penalty_and_grad(s_hat, &mut grad);
        }
        let mut p = self.params();
        self.adam.step(&mut p, &mut grad);
        self.set_params(&p);
        out
    }
}

/// AIRL's discriminator as the generator's reward source.
pub struct AirlReward {
    /// The settings.
    pub cfg: AirlConfig,
    /// The shaped discriminator f = g(s) + γ·h(s') − h(s).
    pub disc: ShapedDiscriminator,
    /// The demonstrations as discriminator transitions (absorbing ones appended).
    pub expert: Transitions,
    demos: ExpertData,
    policy: Option<(Policy, Option<ObsNormalizer>)>,
    /// Normalisers, stream, the learner's absorbing occupancy, the last step.
    state: SourceState,
}

/// Transitions as the shaped discriminator's inputs: normalised s and s' (with the absorbing
/// indicator column when used), the flags that zero h(s') without absorbing states, and the
/// absorbing state's occupancy.
#[derive(Clone, Debug)]
pub struct Transitions {
    /// Normalised states s `(n, n_in)`.
    pub s: Array2<f64>,
    /// Normalised states reached s' `(n, n_in)` (s_a after a termination, with absorbing states).
    pub s_next: Array2<f64>,
    /// Where h(s') is pinned at 0: a termination without absorbing states.
    pub terminal: Vec<bool>,
    /// The absorbing state's occupancy and the other transitions'.
    pub occupancy: Occupancy,
}

/// One batch of owned discriminator inputs (see [`ShapedBatch`]).
struct OwnedBatch {
    s: Array2<f64>,
    s_next: Array2<f64>,
    terminal: Vec<bool>,
    logp: Vec<f64>,
}

impl OwnedBatch {
    fn view(&self) -> ShapedBatch<'_> {
        ShapedBatch {
            s: self.s.view(),
            s_next: self.s_next.view(),
            terminal: &self.terminal,
            logp: &self.logp,
        }
    }
}

impl Transitions {
    /// From raw observations, the observations reached, their termination flags and episode
    /// lengths. With `absorbing` = (weight, time limit): a terminated step leads to s_a, whose
    /// occupancy is [`absorbing_mass`](crate::adversarial::absorbing::absorbing_mass); without:
    /// h(s') = 0 at termination.
    pub fn new(
        norm: &ObsNormalizer,
        obs: ArrayView2<'_, f64>,
        next_obs: ArrayView2<'_, f64>,
        terminated: &[bool],
        episode_len: &[usize],
        absorbing: Option<(AbsorbingWeight, usize)>,
    ) -> Self {
        let on = absorbing.is_some();
        let s = state_inputs(norm, obs, on);
        let mut s_next = state_inputs(norm, next_obs, on);
        let Some((weight, time_limit)) = absorbing else {
            return Transitions {
                occupancy: Occupancy {
                    absorbing: 0.0,
                    others: s.nrows() as f64,
                },
                s,
                s_next,
                terminal: terminated.to_vec(),
            };
        };
        let abs = absorbing_input(s.ncols());
        for (i, _) in terminated.iter().enumerate().filter(|(_, t)| **t) {
            s_next.row_mut(i).assign(&abs.row(0));
        }
        Transitions {
            occupancy: Occupancy::of(weight, terminated, episode_len, time_limit, s.nrows()),
            terminal: vec![false; s.nrows()],
            s,
            s_next,
        }
    }

    /// The demonstrations' transitions.
    pub fn of_demos(
        norm: &ObsNormalizer,
        demos: &ExpertData,
        absorbing: Option<AbsorbingWeight>,
    ) -> Self {
        let (obs, next) = (demos.obs.view(), demos.next_obs.view());
        let abs = absorbing.map(|w| (w, demos.time_limit));
        Self::new(norm, obs, next, &demos.terminal, &demos.episode_len, abs)
    }

    /// Number of (non-absorbing) rows.
    pub fn len(&self) -> usize {
        self.terminal.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.terminal.is_empty()
    }

    /// Rows `idx` with their log-probabilities `lp`.
    fn batch(&self, lp: &[f64], idx: &[usize]) -> OwnedBatch {
        OwnedBatch {
            s: rows(&self.s, idx),
            s_next: rows(&self.s_next, idx),
            terminal: idx.iter().map(|&k| self.terminal[k]).collect(),
            logp: idx.iter().map(|&k| lp[k]).collect(),
        }
    }
}

pub(crate) fn log_probs(
    policy: &Policy,
    inputs: Option<&ObsNormalizer>,
    obs: ArrayView2<'_, f64>,
    acts: ArrayView2<'_, f64>,
) -> Vec<f64> {
    let x = match inputs {
        Some(n) => n.apply(obs),
        None => obs.to_owned(),
    };
    let mut ws = policy.workspace();
    if let ActionSpace::Continuous { low, high } = policy.space() {
        // The likelihood of the executed (clipped) action: the unclipped Gaussian density
        // makes −log π (the generator's entropy term) grow with log σ for free once samples
        // saturate at the bounds, and log π alone then separates learner from teacher.
        if let Dist::Gaussian { mean, log_std } = policy.dist(x.view(), &mut ws) {
            return clipped_gaussian_log_probs(mean.view(), &log_std, acts, low, high);
        }
    }
    policy.logp_entropy(x.view(), acts, &mut ws).0.to_vec()
}

/// ln Φ(z), the standard normal's log CDF, without underflow: erfc's relative accuracy holds
/// until its exponential underflows; far below, the asymptotic series is exact to rounding.
fn log_ndtr(z: f64) -> f64 {
    if z > -30.0 {
        (0.5 * erfc(-z / std::f64::consts::SQRT_2)).ln()
    } else {
        // Asymptotic series: Φ(z) ≈ φ(z)/(−z) · (1 − 1/z² + 3/z⁴ − 15/z⁶).
        let z2 = z * z;
        -0.5 * z2 - (-z).ln() - 0.5 * (2.0 * std::f64::consts::PI).ln()
            + (1.0 - 1.0 / z2 + 3.0 / (z2 * z2) - 15.0 / (z2 * z2 * z2)).ln()
    }
}

/// erfc(x) (Numerical Recipes' erfcc, relative error < 1.2e-7).
fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let r = t
        * (-z * z - 1.26551223
            + t * (1.00002368
                + t * (0.37409196
                    + t * (0.09678418
                        + t * (-0.18628806
                            + t * (0.27886807
                                + t * (-1.13520398
                                    + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277)))))))))
            .exp();
    if x >= 0.0 { r } else { 2.0 - r }
}

/// The log-likelihood of the actions the environment executes, clip(a, low, high), under
/// the clipped Gaussian: the density inside the box, the mass beyond a bound at the bound.
fn clipped_gaussian_log_probs(
    mean: ArrayView2<'_, f64>,
    log_std: &[f64],
    acts: ArrayView2<'_, f64>,
    low: &[f64],
    high: &[f64],
) -> Vec<f64> {
    const LN_2PI: f64 = 1.8378770664093453;
    (0..acts.nrows())
        .map(|i| {
            (0..acts.ncols())
                .map(|j| {
                    let (m, s) = (mean[[i, j]], log_std[j].exp());
                    // f32-stored bounds: an action within their rounding is at the bound.
                    let tol = |b: f64| 1e-6 * (1.0 + b.abs());
                    let a = acts[[i, j]];
                    if high[j].is_finite() && a >= high[j] - tol(high[j]) {
                        log_ndtr((m - high[j]) / s)
                    } else if low[j].is_finite() && a <= low[j] + tol(low[j]) {
                        log_ndtr((low[j] - m) / s)
                    } else {
                        let z = (a - m) / s;
                        -0.5 * z * z - log_std[j] - 0.5 * LN_2PI
                    }
                })
                .sum()
        })
        .collect()
}

fn rows(src: &Array2<f64>, idx: &[usize]) -> Array2<f64> {
    src.select(ndarray::Axis(0), idx)
}

impl Stateful for ShapedDiscriminator {
    fn save_state(&self, key: &str, s: &mut State) {
        self.g.save_state(&format!("{key}.g"), s);
        self.h.save_state(&format!("{key}.h"), s);
        self.adam.save_state(&format!("{key}.adam"), s);
        let (l, t) = self.last_accuracies;
        s.put(&format!("{key}.g_abs"), &[self.g_abs]);
        s.put(&format!("{key}.last_accuracies"), &[l, t]);
    }
    fn load_state(&mut self, key: &str, s: &State) -> Result<()> {
        self.g.load_state(&format!("{key}.g"), s)?;
        self.h.load_state(&format!("{key}.h"), s)?;
        self.adam.load_state(&format!("{key}.adam"), s)?;
        self.g_abs = s.float(&format!("{key}.g_abs"))?;
        let a = s.floats(&format!("{key}.last_accuracies"), 2)?;
        self.last_accuracies = (a[0], a[1]);
        Ok(())
    }
}

impl AirlReward {
    /// A fresh shaped discriminator for `expert`, drawn from `seed` (call `set_policy` before
    /// each rollout).
    pub fn new(cfg: AirlConfig, expert: &ExpertData, seed: u64) -> Self {
        let inputs = InputStats::new(cfg.input_norm, expert.obs.view());
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream((1 << 32) + 17);
        let transitions = Transitions::of_demos(inputs.norm(), expert, cfg.absorbing_use());
        let disc =
            ShapedDiscriminator::new(transitions.s.ncols(), &cfg, cfg.generator.gamma(), &mut rng);
        AirlReward {
            state: SourceState::new(
                inputs,
                RewardNorm::new(cfg.reward_clip, cfg.center_reward),
                rng,
            ),
            expert: transitions,
            demos: expert.clone(),
            policy: None,
            cfg,
            disc,
        }
    }

    /// (loss, accuracy) of the last discriminator step.
    pub fn last(&self) -> (f64, f64) {
        self.state.last
    }

    /// What is added to f on the states alive: ln(L_T/L_L)
    /// ([`live_log_ratio`](crate::adversarial::absorbing::live_log_ratio)) with
    /// absorbing states and `live_shift`, else 0.
    fn live_shift(&self) -> f64 {
        let on = self.cfg.absorbing && self.cfg.live_shift;
        self.state.live_shift(on, self.expert.occupancy)
    }

    /// The learned state-only reward g(s) on raw observations.
    pub fn state_reward(&mut self, obs: ArrayView2<'_, f64>) -> Vec<f64> {
        let x = state_inputs(self.state.inputs.norm(), obs, self.cfg.absorbing);
        self.disc.g.predict(x.view()).column(0).to_vec()
    }
}

impl AirlReward {
    /// The learned reward as a file's contents ([`LearnedReward`]) for `env`: g(s), with h.
    pub fn learned(&self, env: &str, act_space: &irl_gym::Space) -> LearnedReward {
        LearnedReward {
            env: env.into(),
            model: RewardModel::Shaped {
                g: self.disc.g.clone(),
                h: self.disc.h.clone(),
                g_abs: self.cfg.absorbing.then_some(self.disc.g_abs),
            },
            norm: self.state.inputs.norm().clone(),
            n_actions: act_space.n(),
            act_dim: act_space.dim(),
            absorbing: self.cfg.absorbing,
            gamma: self.disc.gamma,
            // With the `logit` form the generator solved the soft problem E[f] + w·H(π);
            // the other forms fold log π into a non-linear reward.
            entropy_weight: match self.cfg.reward_form {
                RewardForm::Logit => self.cfg.entropy_weight,
                _ => 0.0,
            },
            live_shift: self.live_shift(),
        }
    }
}

impl RewardSource for AirlReward {
    fn rewards(&mut self, batch: &TransitionBatch<'_>, out: &mut [f64]) {
        let (policy, inputs) = self
            .policy
            .as_ref()
            .expect("AirlReward: set_policy before each rollout");
        let absorbing = self.cfg.absorbing;
        if self.state.inputs.update(self.demos.obs.view(), batch.obs) {
            let norm = self.state.inputs.norm();
            self.expert = Transitions::of_demos(norm, &self.demos, self.cfg.absorbing_use());
        }
        let learner = Transitions::new(
            self.state.inputs.norm(),
            batch.obs,
            batch.next_obs,
            batch.terminated,
            batch.episode_len,
            self.cfg.absorbing_use().map(|w| (w, self.demos.time_limit)),
        );
        let lp_l = log_probs(policy, inputs.as_ref(), batch.obs, batch.acts);
        let lp_t = log_probs(
            policy,
            inputs.as_ref(),
            self.demos.obs.view(),
            self.demos.acts.view(),
        );
        self.state
            .add_learner(learner.occupancy, self.cfg.learner_decay);
        let lp_abs = absorbing_log_prob(policy.space(), &lp_l);
        self.disc.g_abs = absorbing_log_ratio(self.expert.occupancy, self.state.learner) + lp_abs;
        let m = self.cfg.demo_batch_size;
        let mut pool = Vec::new();
        for _ in 0..self.cfg.n_disc_updates_per_round {
            let rng = &mut self.state.rng;
            let il = sample_indices(rng, learner.len(), m, &mut pool);
            let it = sample_indices(rng, self.expert.len(), m, &mut pool);
            let (lb, tb) = (learner.batch(&lp_l, &il), self.expert.batch(&lp_t, &it));
            let s_hat =
                (self.disc.grad_penalty > 0.0).then(|| interpolates(lb.s.view(), tb.s.view(), rng));
            self.state.last =
                self.disc
                    .step(&lb.view(), &tb.view(), s_hat.as_ref().map(|x| x.view()));
        }
        // The reward of the logit z = w·log π − f (`logit`: f − w·log π, with w = 1 log D_T −
        // log(1 − D_T)), on the rollout's rows and, last, on the absorbing transition.
        let all = ShapedBatch {
            s: learner.s.view(),
            s_next: learner.s_next.view(),
            terminal: &learner.terminal,
            logp: &lp_l,
        };
        let f = self.disc.f(&all);
        let (form, w, c) = (
            self.cfg.reward_form,
            self.cfg.entropy_weight,
            self.live_shift(),
        );
        for ((o, f), lp) in out.iter_mut().zip(&f).zip(&lp_l) {
            *o = form.reward(w * lp - f - c);
        }
        let r_abs = absorbing.then(|| {
            let abs = absorbing_input(learner.s.ncols());
            let one = ShapedBatch {
                s: abs.view(),
                s_next: abs.view(),
                terminal: &[false],
                logp: &[lp_abs],
            };
            form.reward(w * lp_abs - self.disc.f(&one)[0])
        });
        self.state.r_abs = self
            .state
            .reward_norm
            .finish(self.cfg.normalize_reward, out, r_abs);
    }

    fn absorbing_reward(&self) -> Option<f64> {
        self.state.r_abs
    }
    fn set_policy(&mut self, policy: &Policy, inputs: Option<&ObsNormalizer>) {
        self.policy = Some((policy.clone(), inputs.cloned()));
    }
    fn status(&self) -> String {
        let (loss, acc) = self.state.last;
        format!("D loss {loss:.3} acc {acc:.2}")
    }
    fn disc_stats(&self) -> Option<(f64, f64, f64)> {
        let (l, t) = self.disc.last_accuracies;
        Some((self.state.last.0, l, t))
    }
    fn save_state(&self, key: &str, s: &mut State) {
        self.disc.save_state(&format!("{key}.disc"), s);
        self.state.save_state(key, s);
    }
    fn load_state(&mut self, key: &str, s: &State) -> Result<()> {
        self.disc.load_state(&format!("{key}.disc"), s)?;
        self.state.load_state(key, s)?;
        // The demonstrations' transitions under the restored normaliser.
        let norm = self.state.inputs.norm();
        self.expert = Transitions::of_demos(norm, &self.demos, self.cfg.absorbing_use());
        Ok(())
    }
}

/// What an AIRL run produced: the generator's training and the shaped discriminator.
pub struct AirlFit {
    /// The generator's training: policy, value function and learning curves.
    pub trained: Trained,
    /// The reward source as trained: the shaped discriminator and its input normaliser.
    pub reward: AirlReward,
}

/// AIRL on `sim` (a simulator id, or the caller's environments) from `expert` for (at
/// least) `total_steps` environment steps.
pub fn train_airl<'a>(
    sim: impl Into<crate::rl::Simulator<'a>>,
    expert: &ExpertData,
    cfg: &AirlConfig,
    total_steps: u64,
    seed: u64,
    checkpoint: Option<&Checkpoint>,
    progress: &dyn Progress,
) -> Result<AirlFit> {
    cfg.validate()
        .map_err(|m| irl::Error::invalid(format!("AIRL settings: {m}")))?;
    let n_in = expert.obs.ncols() + usize::from(cfg.absorbing);
    crate::nn::ensure_fits(n_in, &cfg.reward_hidden, 1)?;
    crate::nn::ensure_fits(n_in, &cfg.potential_hidden, 1)?;
    let made_by = format!(
        "AIRL\n{cfg:?}\ndemonstrations {:016x}",
        expert.fingerprint()
    );
    let mut reward = AirlReward::new(cfg.clone(), expert, seed);
    let trained = crate::rl::on_policy::train_with(
        sim,
        &cfg.generator,
        total_steps,
        seed,
        &mut reward,
        checkpoint.map(|c| (c, made_by.as_str())),
        progress,
    )?;
    Ok(AirlFit { trained, reward })
}

impl Default for AirlConfig {
    /// The settings without a task's tuning (a TRPO generator with sb3-contrib's defaults).
    fn default() -> Self {
        Self::base()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    /// Φ against known values (to erfc's 1.2e-7), across the switch to the asymptotic series.
    #[test]
    fn log_ndtr_matches_the_normal_cdf() {
        for (z, phi) in [
            (0.0, 0.5),
            (-1.0, 0.158_655_253_931_457_05),
            (1.5, 0.933_192_798_731_141_9),
            (-4.0, 3.167_124_183_311_996_5e-5),
            (-4.999, 2.881_420_141_464_143_4e-7),
            (-5.001, 2.851_685_632_231_768e-7),
            (-8.0, 6.220_960_574_271_819e-16),
            (-29.0, 3.289_785_266_704_565e-185),
        ] {
            let got: f64 = log_ndtr(z);
            assert!(
                (got - f64::ln(phi)).abs() < 2e-6,
                "z {z}: {got} vs {}",
                f64::ln(phi)
            );
        }
    }

    /// Inside the box the Gaussian density; at a bound the mass beyond it; no bound for an
    /// infinite one.
    #[test]
    fn clipped_gaussian_likelihood() {
        let mean = array![[0.5, 0.0]];
        let log_std = [0.0f64, 1.0f64.ln()];
        let (low, high) = ([-2.0, f64::NEG_INFINITY], [2.0, f64::INFINITY]);
        let inside = clipped_gaussian_log_probs(
            mean.view(),
            &log_std,
            array![[1.0, 3.0]].view(),
            &low,
            &high,
        );
        let dens = |z: f64| -0.5 * z * z - 0.5 * (2.0 * std::f64::consts::PI).ln();
        assert!((inside[0] - (dens(0.5) + dens(3.0))).abs() < 1e-12);
        let at = clipped_gaussian_log_probs(
            mean.view(),
            &log_std,
            array![[2.0, 0.0]].view(),
            &low,
            &high,
        );
        // P(a ≥ 2) for N(0.5, 1) = Φ(−1.5)
        assert!((at[0] - (f64::ln(1.0 - 0.933_192_798_731_141_9) + dens(0.0))).abs() < 2e-6);
        let below = clipped_gaussian_log_probs(
            mean.view(),
            &log_std,
            array![[-2.0, 0.0]].view(),
            &low,
            &high,
        );
        assert!((below[0] - (log_ndtr(-2.5) + dens(0.0))).abs() < 1e-12);
    }
}
