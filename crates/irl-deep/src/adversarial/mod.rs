//! Adversarial imitation from demonstrations on a simulator: GAIL ([`gail`]) and AIRL
//! ([`airl`]); behaviour cloning and DAgger, which need no discriminator, are
//! [`crate::bc`] and [`crate::dagger`], and the demonstrations as transitions
//! [`crate::expert`].
//!
//! Shared pieces live here: the discriminator's cross-entropy ([`discriminator_loss`]), the running
//! reward normaliser ([`RewardNorm`]) and the discriminator's input normaliser
//! ([`InputStats`]). The generator is [`crate::rl::on_policy`]'s loop, the same as RL's: each
//! rollout goes to the discriminator (a [`crate::rl::RewardSource`]), which learns from it and
//! rewards it, then one TRPO or PPO step is taken on that reward.
//!
//! Convention (the lecture's): the discriminator's logit z gives D = σ(z) = p(learner | s, a),
//! so it is trained to say "learner" on the policy's samples and "teacher" on the
//! demonstrations, and GAIL's reward −log D is high where D takes the policy for the teacher.
//!
//! Episode ends ([`absorbing`]): a reward of fixed sign is a bonus (−log D > 0) or a penalty
//! (log(1 − D) < 0) for every step survived, which alone decides whether the generator ends
//! episodes early — right on CartPole, wrong on Acrobot and MountainCar. So by default a
//! terminated episode goes on in an absorbing state that the discriminator sees like any other
//! (Kostrikov et al. 2019, §4): the generator bootstraps a terminal step from the absorbing
//! state's learned reward, every episode is then of infinite length, and the sign of the
//! reward no longer rewards or punishes ending.

pub mod absorbing;
pub mod airl;
pub mod discriminator;
pub mod gail;
pub mod reward_file;

use ndarray::{Array2, ArrayView2};

use irl::Result;

use crate::adversarial::absorbing::Occupancy;
use crate::checkpoint::{State, Stateful};
use crate::expert::obs_normalizer_of;
use crate::policy::{ActionSpace, ObsNormalizer, RunningObsNorm};

/// The generator of GAIL and AIRL: an on-policy optimiser, run by the one loop
/// ([`crate::rl::on_policy`]) on the discriminator's reward — TRPO as in Ho & Ermon, or PPO as
/// imitation does by default.
pub type Generator = crate::rl::OnPolicy;

/// How the discriminator's observation inputs are standardised (then clipped to ±10).
///
/// By the demonstrations' statistics alone, a good expert's tiny spread (seals/CartPole-v0:
/// θ std 0.005 rad) clips every state it never visits — slightly tilted and fallen alike — to
/// the same input, where the generator's reward is flat and it learns nothing. The default
/// (`first-rollout`) takes, per coordinate, the wider of the demonstrations' statistics and
/// those of the demonstrations and the first rollout together, then freezes: never narrower
/// than the demonstrations' (the pooled ones alone lost a MountainCar-v0 seed;
/// docs/design/defaults.md). `running` updates with every rollout (imitation's
/// `RunningNorm`); `demos` is the demonstrations' alone.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum InputNorm {
    /// The demonstrations' statistics alone.
    #[serde(rename = "demos")]
    Demos,
    /// Per coordinate, the wider of the demonstrations' statistics and those of the
    /// demonstrations and the first rollout together, then frozen (the default).
    #[serde(rename = "first-rollout")]
    FirstRollout,
    /// Updated with every rollout (imitation's `RunningNorm`).
    #[serde(rename = "running")]
    Running,
}

/// Per coordinate, the statistics (mean and std) of `a` or `b`, whichever has the larger std.
fn wider(a: &ObsNormalizer, b: &ObsNormalizer) -> ObsNormalizer {
    let (mut mean, mut std) = (a.mean.clone(), a.std.clone());
    for j in 0..mean.len() {
        if b.std[j] > std[j] {
            mean[j] = b.mean[j];
            std[j] = b.std[j];
        }
    }
    ObsNormalizer { mean, std }
}

/// The discriminator's input normaliser under an [`InputNorm`] rule.
#[derive(Clone, Debug)]
pub struct InputStats {
    rule: InputNorm,
    norm: ObsNormalizer,
    /// The running statistics (`InputNorm::Running`).
    running: Option<RunningObsNorm>,
    /// Whether a rollout has been seen.
    fitted: bool,
}

impl InputStats {
    /// Statistics of the demonstrations' observations `demos` under `rule`.
    pub fn new(rule: InputNorm, demos: ArrayView2<'_, f64>) -> Self {
        let running = (rule == InputNorm::Running).then(|| {
            let mut r = RunningObsNorm::new(demos.ncols());
            r.update(demos);
            r
        });
        let norm = match &running {
            Some(r) => r.frozen(),
            None => obs_normalizer_of(demos),
        };
        InputStats {
            rule,
            norm,
            running,
            fitted: false,
        }
    }

    /// The normaliser in force.
    pub fn norm(&self) -> &ObsNormalizer {
        &self.norm
    }

    /// Take in a rollout's observations; true when the normaliser changed (the caller then
    /// re-standardises the demonstrations' inputs).
    pub fn update(&mut self, demos: ArrayView2<'_, f64>, rollout: ArrayView2<'_, f64>) -> bool {
        let refit = match (self.rule, &mut self.running) {
            (InputNorm::Running, Some(stats)) => {
                stats.update(rollout);
                Some(stats.frozen())
            }
            (InputNorm::FirstRollout, _) if !self.fitted => {
                let both = ndarray::concatenate(ndarray::Axis(0), &[demos, rollout])
                    .expect("same observation width");
                Some(wider(&self.norm, &obs_normalizer_of(both.view())))
            }
            _ => None,
        };
        self.fitted = true;
        match refit {
            Some(norm) => {
                self.norm = norm;
                true
            }
            None => false,
        }
    }
}

/// Points on the segments between paired learner and teacher rows, x̂_r = u_r·x_l,r +
/// (1 − u_r)·x_t,r with u_r ~ U(0, 1) (the first min(n_l, n_t) rows of each): where the
/// discriminators' gradient penalty (λ/2)·E‖∇_x z(x̂)‖² is taken.
///
/// Why a penalty: an unregularised discriminator separates the two sample sets ever more
/// sharply, and its logit's slope between them, not the teacher's behaviour, then shapes the
/// generator's reward (Kostrikov et al. 2019 add one to GAIL for this). Why zero-centred and
/// between the sets: for the cross-entropy the optimal discriminator is flat where the sets
/// agree, and a penalty at the data and between them is what makes the adversarial game
/// converge locally (Mescheder et al. 2018; Thanh-Tung et al. 2019); the one-centred
/// penalty of WGAN-GP is for a Wasserstein critic.
pub fn interpolates<R: rand::Rng + ?Sized>(
    x_l: ArrayView2<'_, f64>,
    x_t: ArrayView2<'_, f64>,
    rng: &mut R,
) -> Array2<f64> {
    let n = x_l.nrows().min(x_t.nrows());
    let mut out = x_t.slice(ndarray::s![..n, ..]).to_owned();
    for (mut o, l) in out.rows_mut().into_iter().zip(x_l.rows()) {
        let u: f64 = rand::RngExt::random(rng);
        o.zip_mut_with(&l, |t, &l| *t = u * l + (1.0 - u) * *t);
    }
    out
}

/// The fractions of learner logits `z_l` above 0 and of teacher logits `z_t` below 0: the
/// discriminator's accuracy on each side.
pub fn side_accuracies(z_l: &[f64], z_t: &[f64]) -> (f64, f64) {
    let frac = |z: &[f64], right: fn(f64) -> bool| {
        z.iter().filter(|&&v| right(v)).count() as f64 / z.len().max(1) as f64
    };
    (frac(z_l, |v| v > 0.0), frac(z_t, |v| v < 0.0))
}

/// log σ(z) without overflow.
pub fn log_sigmoid(z: f64) -> f64 {
    if z >= 0.0 {
        -(-z).exp().ln_1p()
    } else {
        z - z.exp().ln_1p()
    }
}

pub use irl::learn::psi::sigmoid;

/// The discriminator's cross-entropy (to minimise) on learner logits `z_l` and teacher
/// logits `z_t`, D = σ(z) = p(learner):
///   L = −mean_L log D − mean_T log(1 − D),
/// with its derivatives ∂L/∂z written into `dz_l`, `dz_t` (σ(z) − 1 over n_L, σ(z) over n_T).
/// Returns (L, accuracy: the fraction of both sets on the right side of 0).
pub fn discriminator_loss(
    z_l: &[f64],
    z_t: &[f64],
    dz_l: &mut [f64],
    dz_t: &mut [f64],
) -> (f64, f64) {
    let nl = z_l.len().max(1) as f64;
    let nt = z_t.len().max(1) as f64;
    let mut loss = 0.0;
    let mut right = 0usize;
    for (z, d) in z_l.iter().zip(dz_l.iter_mut()) {
        loss -= log_sigmoid(*z) / nl;
        *d = (sigmoid(*z) - 1.0) / nl;
        right += usize::from(*z > 0.0);
    }
    for (z, d) in z_t.iter().zip(dz_t.iter_mut()) {
        loss -= log_sigmoid(-*z) / nt;
        *d = sigmoid(*z) / nt;
        right += usize::from(*z < 0.0);
    }
    (loss, right as f64 / (z_l.len() + z_t.len()).max(1) as f64)
}

/// How the generator's reward is made from the discriminator's logit z (D = σ(z) =
/// p(learner | s, a)), and what each form does on its own to the length of episodes when
/// there are no absorbing states:
/// - `-log-d`: r = −log D ≥ 0, the lecture's GAIL reward: a bonus for every step survived;
/// - `log-1-d`: r = log(1 − D) ≤ 0, the original GAN generator's: a penalty for every step;
/// - `logit`: r = log(1 − D) − log D = −z, of either sign (AIRL's f − log π): the
///   discriminator's log-odds of the teacher.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum RewardForm {
    /// r = −log D ≥ 0.
    #[serde(rename = "-log-d")]
    NegLogD,
    /// r = log(1 − D) ≤ 0.
    #[serde(rename = "log-1-d")]
    Log1mD,
    /// r = −z = log(1 − D) − log D.
    #[serde(rename = "logit")]
    Logit,
}

impl std::str::FromStr for RewardForm {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        RewardForm::ALL
            .into_iter()
            .find(|f| f.name() == s)
            .ok_or_else(|| format!("unknown reward form `{s}` (known: -log-d, log-1-d, logit)"))
    }
}

impl RewardForm {
    /// Every form.
    pub const ALL: [RewardForm; 3] = [RewardForm::NegLogD, RewardForm::Log1mD, RewardForm::Logit];

    /// The reward of logit z.
    pub fn reward(self, z: f64) -> f64 {
        match self {
            RewardForm::NegLogD => -log_sigmoid(z),
            RewardForm::Log1mD => log_sigmoid(-z),
            RewardForm::Logit => -z,
        }
    }

    /// The name used by `--reward-form` and in files.
    pub fn name(self) -> &'static str {
        match self {
            RewardForm::NegLogD => "-log-d",
            RewardForm::Log1mD => "log-1-d",
            RewardForm::Logit => "logit",
        }
    }
}

/// Running normalisation of rewards: with `center`, standardised by the mean and std of all
/// rewards seen so far (imitation's `NormalizedRewardNet`); without, divided by their root
/// mean square (so r ↦ r / √E\[r²\]), then clipped. Not centring keeps the sign of GAIL's
/// −log D ≥ 0 and the ratios between rewards: a centred reward is
/// negative on the states the discriminator is sure about, which on tasks that end early
/// (CartPole) teaches the generator to end episodes once D wins.
#[derive(Clone, Debug)]
pub struct RewardNorm {
    mean: f64,
    var: f64,
    count: f64,
    clip: f64,
    center: bool,
}

impl Stateful for InputStats {
    fn save_state(&self, key: &str, s: &mut State) {
        s.put(&format!("{key}.mean"), &self.norm.mean);
        s.put(&format!("{key}.std"), &self.norm.std);
        s.put_count(&format!("{key}.fitted"), u64::from(self.fitted));
        if let Some(r) = &self.running {
            r.save_state(&format!("{key}.running"), s);
        }
    }
    fn load_state(&mut self, key: &str, s: &State) -> Result<()> {
        let d = self.norm.mean.len();
        self.norm.mean = s.finite(&format!("{key}.mean"), d)?.to_vec();
        self.norm.std = s.finite(&format!("{key}.std"), d)?.to_vec();
        self.fitted = s.count(&format!("{key}.fitted"), 1)? == 1;
        if let Some(r) = &mut self.running {
            r.load_state(&format!("{key}.running"), s)?;
        }
        Ok(())
    }
}

/// What GAIL's and AIRL's reward sources keep alike beside their discriminators, saved as one
/// part of a checkpoint.
pub(crate) struct SourceState {
    /// Discriminator input normaliser.
    pub inputs: InputStats,
    pub reward_norm: RewardNorm,
    /// The discriminator's minibatches and interpolates.
    pub rng: rand_chacha::ChaCha8Rng,
    /// The absorbing state's reward after the last rollout (generator units).
    pub r_abs: Option<f64>,
    /// The learner's absorbing occupancy over the rollouts so far, each earlier one weighted
    /// down by the `learner_decay` setting per rollout (1: all alike).
    pub learner: Occupancy,
    /// (loss, accuracy) of the last discriminator step.
    pub last: (f64, f64),
}

impl SourceState {
    pub fn new(inputs: InputStats, reward_norm: RewardNorm, rng: rand_chacha::ChaCha8Rng) -> Self {
        SourceState {
            inputs,
            reward_norm,
            rng,
            r_abs: None,
            learner: Occupancy::default(),
            last: (f64::NAN, f64::NAN),
        }
    }
}

impl SourceState {
    /// Add a rollout's occupancy `o` to the learner's, the earlier ones weighted by `decay`.
    pub fn add_learner(&mut self, o: Occupancy, decay: f64) {
        self.learner.absorbing = decay * self.learner.absorbing + o.absorbing;
        self.learner.others = decay * self.learner.others + o.others;
    }

    /// The shift c = ln(L_T/L_L) of the network's log-ratio on the states alive, against the
    /// teacher's occupancy `teacher` ([`absorbing::live_log_ratio`]), when `on` (absorbing
    /// states and `live_shift`); else 0.
    pub fn live_shift(&self, on: bool, teacher: Occupancy) -> f64 {
        if on {
            absorbing::live_log_ratio(teacher, self.learner)
        } else {
            0.0
        }
    }
}

impl Stateful for SourceState {
    fn save_state(&self, key: &str, s: &mut State) {
        self.inputs.save_state(&format!("{key}.inputs"), s);
        self.reward_norm
            .save_state(&format!("{key}.reward_norm"), s);
        s.put_rng(&format!("{key}.rng"), &self.rng);
        s.put(
            &format!("{key}.r_abs"),
            &self.r_abs.map_or(vec![], |r| vec![r]),
        );
        self.learner.save_state(&format!("{key}.learner_abs"), s);
        s.put(&format!("{key}.last"), &[self.last.0, self.last.1]);
    }
    fn load_state(&mut self, key: &str, s: &State) -> Result<()> {
        self.inputs.load_state(&format!("{key}.inputs"), s)?;
        self.reward_norm
            .load_state(&format!("{key}.reward_norm"), s)?;
        self.rng = s.rng(&format!("{key}.rng"))?;
        self.r_abs = s.floats_any(&format!("{key}.r_abs"))?.first().copied();
        self.learner.load_state(&format!("{key}.learner_abs"), s)?;
        let l = s.floats(&format!("{key}.last"), 2)?;
        self.last = (l[0], l[1]);
        Ok(())
    }
}

impl Stateful for RewardNorm {
    fn save_state(&self, key: &str, s: &mut State) {
        s.put(key, &[self.mean, self.var, self.count]);
    }
    fn load_state(&mut self, key: &str, s: &State) -> Result<()> {
        let v = s.finite(key, 3)?;
        (self.mean, self.var, self.count) = (v[0], v[1], v[2]);
        Ok(())
    }
}

impl RewardNorm {
    /// A normaliser that clips the standardised rewards to ±`clip`.
    pub fn new(clip: f64, center: bool) -> Self {
        RewardNorm {
            mean: 0.0,
            var: 1.0,
            count: 1e-4,
            clip,
            center,
        }
    }

    /// Fold `r` into the statistics, then standardise it in place.
    pub fn apply(&mut self, r: &mut [f64]) {
        if r.is_empty() {
            return;
        }
        let n = r.len() as f64;
        let m = r.iter().sum::<f64>() / n;
        let v = r.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n;
        let tot = self.count + n;
        let delta = m - self.mean;
        self.mean += delta * n / tot;
        self.var = (self.var * self.count + v * n + delta * delta * self.count * n / tot) / tot;
        self.count = tot;
        for x in r.iter_mut() {
            *x = self.transform(*x);
        }
    }

    /// `x` standardised by the statistics so far (not folded into them), then clipped.
    pub fn transform(&self, x: f64) -> f64 {
        let (shift, s) = if self.center {
            (self.mean, (self.var + 1e-8).sqrt())
        } else {
            (0.0, (self.var + self.mean * self.mean + 1e-8).sqrt())
        };
        ((x - shift) / s).clamp(-self.clip, self.clip)
    }

    /// The generator's rewards from raw ones: standardised (`normalize`, folding `out` into the
    /// statistics) or only clipped to ±clip; `absorbing`, the absorbing state's raw reward,
    /// gets the same transform (without being folded in) and is returned.
    pub fn finish(
        &mut self,
        normalize: bool,
        out: &mut [f64],
        absorbing: Option<f64>,
    ) -> Option<f64> {
        if normalize {
            self.apply(out);
            absorbing.map(|r| self.transform(r))
        } else {
            let c = self.clip;
            for v in out.iter_mut() {
                *v = v.clamp(-c, c);
            }
            absorbing.map(|r| r.clamp(-c, c))
        }
    }
}

/// State-only inputs (AIRL's g and h): normalised observations and, with `absorbing`, the
/// indicator column 0.
pub fn state_inputs(
    norm: &ObsNormalizer,
    obs: ArrayView2<'_, f64>,
    absorbing: bool,
) -> Array2<f64> {
    let none = Array2::zeros((obs.nrows(), 0));
    let mut out = Array2::zeros((0, 0));
    state_action_inputs(norm, obs, none.view(), None, absorbing, &mut out);
    out
}

/// Discriminator inputs for a batch: normalised observations, then the action (one-hot for
/// `n_actions` discrete actions, else as is) — imitation's `BasicRewardNet(s, a)` — and, with
/// `absorbing`, a last column 0 (the absorbing-state indicator, see [`absorbing`]).
pub fn state_action_inputs(
    norm: &ObsNormalizer,
    obs: ArrayView2<'_, f64>,
    acts: ArrayView2<'_, f64>,
    n_actions: Option<usize>,
    absorbing: bool,
    out: &mut Array2<f64>,
) {
    let (n, d) = obs.dim();
    let wa = n_actions.unwrap_or(acts.ncols());
    let w = d + wa + usize::from(absorbing);
    if out.dim() != (n, w) {
        *out = Array2::zeros((n, w));
    }
    norm.apply_into(obs, out.slice_mut(ndarray::s![.., ..d]));
    out.slice_mut(ndarray::s![.., d + wa..]).fill(0.0);
    let mut tail = out.slice_mut(ndarray::s![.., d..d + wa]);
    match n_actions {
        Some(k) => {
            tail.fill(0.0);
            for i in 0..n {
                let a = (acts[[i, 0]].max(0.0) as usize).min(k - 1);
                tail[[i, a]] = 1.0;
            }
        }
        None => tail.assign(&acts),
    }
}

/// The continuous action columns of discriminator inputs `x` (from [`state_action_inputs`]:
/// after the observation's `d` columns) clipped to `space`'s box; discrete inputs unchanged.
///
/// Why: the discriminator is to compare what the simulator executed. A Gaussian sample past
/// a bound is the bound to the simulator, and demonstrations hold executed actions (SB3's and
/// imitation's rollouts record the clipped ones); with the samples as drawn, any component
/// past a bound marked a transition as the learner's — at σ ≈ 1 most of Walker2d-v5's 6-d
/// samples — and the reward paid for a narrower policy, not for the expert's behaviour.
pub fn clip_action_inputs(x: &mut Array2<f64>, d: usize, space: &ActionSpace) {
    if let ActionSpace::Continuous { low, .. } = space {
        space.clip(x.slice_mut(ndarray::s![.., d..d + low.len()]));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// decay 1 pools the rollouts; decay d weighs rollout k back by d^k.
    #[test]
    fn learner_occupancy_decays_per_rollout() {
        let rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let demos = Array2::<f64>::zeros((2, 1));
        let new = || {
            let inputs = InputStats::new(InputNorm::Demos, demos.view());
            SourceState::new(inputs, RewardNorm::new(10.0, true), rng.clone())
        };
        let rollouts = [(4.0, 100.0), (0.0, 100.0), (2.0, 50.0)];
        for (decay, want) in [(1.0, (6.0, 250.0)), (0.5, (3.0, 125.0))] {
            let mut s = new();
            for (a, o) in rollouts {
                let occ = Occupancy {
                    absorbing: a,
                    others: o,
                };
                s.add_learner(occ, decay);
            }
            assert_eq!(
                (s.learner.absorbing, s.learner.others),
                want,
                "decay {decay}"
            );
        }
    }

    #[test]
    fn log_sigmoid_is_stable_and_exact() {
        for z in [-800.0f64, -30.0, -1.0, 0.0, 0.5, 30.0, 800.0] {
            let want = if z.abs() < 30.0 {
                (1.0 / (1.0 + (-z).exp())).ln()
            } else if z > 0.0 {
                -(-z).exp()
            } else {
                z
            };
            assert!((log_sigmoid(z) - want).abs() < 1e-12, "{z}");
            assert!(log_sigmoid(z).is_finite());
        }
    }

    #[test]
    fn reward_norm_standardises_a_single_batch() {
        let mut r: Vec<f64> = (0..1000).map(|i| 3.0 + (i as f64 * 0.37).sin()).collect();
        let raw = r.clone();
        let mut rn = RewardNorm::new(10.0, true);
        rn.apply(&mut r);
        let mut scaled = raw.clone();
        RewardNorm::new(10.0, false).apply(&mut scaled);
        // Uncentred: r / √E[r²] — ratios kept, unit second moment.
        let ms = scaled.iter().map(|x| x * x).sum::<f64>() / scaled.len() as f64;
        assert!((ms - 1.0).abs() < 1e-3, "{ms}");
        for (a, b) in scaled.iter().zip(&raw) {
            assert!((a / b - scaled[0] / raw[0]).abs() < 1e-9);
        }
        let m = r.iter().sum::<f64>() / r.len() as f64;
        let v = r.iter().map(|x| x * x).sum::<f64>() / r.len() as f64 - m * m;
        assert!(m.abs() < 1e-3, "{m}");
        assert!((v - 1.0).abs() < 1e-3, "{v}");
    }

    #[test]
    fn discriminator_loss_derivatives_match_finite_differences() {
        let zl = [0.3, -1.2, 2.5];
        let zt = [-0.7, 0.1];
        let mut dl = [0.0; 3];
        let mut dt = [0.0; 2];
        let (l0, acc) = discriminator_loss(&zl, &zt, &mut dl, &mut dt);
        assert!((acc - 0.6).abs() < 1e-12);
        let h = 1e-6;
        let mut sl = [0.0; 3];
        let mut st = [0.0; 2];
        for i in 0..3 {
            let mut z = zl;
            z[i] += h;
            let (lp, _) = discriminator_loss(&z, &zt, &mut sl, &mut st);
            z[i] -= 2.0 * h;
            let (lm, _) = discriminator_loss(&z, &zt, &mut sl, &mut st);
            assert!(((lp - lm) / (2.0 * h) - dl[i]).abs() < 1e-8);
        }
        for i in 0..2 {
            let mut z = zt;
            z[i] += h;
            let (lp, _) = discriminator_loss(&zl, &z, &mut sl, &mut st);
            z[i] -= 2.0 * h;
            let (lm, _) = discriminator_loss(&zl, &z, &mut sl, &mut st);
            assert!(((lp - lm) / (2.0 * h) - dt[i]).abs() < 1e-8);
        }
        // The textbook form −[Σ log σ(z_l)/3 + Σ log(1 − σ(z_t))/2].
        let s = |z: f64| 1.0 / (1.0 + (-z).exp());
        let want = -(zl.iter().map(|&z| s(z).ln()).sum::<f64>() / 3.0
            + zt.iter().map(|&z| (1.0 - s(z)).ln()).sum::<f64>() / 2.0);
        assert!((l0 - want).abs() < 1e-12);
    }
}
