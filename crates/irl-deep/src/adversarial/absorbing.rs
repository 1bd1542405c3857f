//! Absorbing states for adversarial imitation (Kostrikov et al. 2019, "Discriminator-Actor-
//! Critic", §4): why the sign of a learned reward need not decide how long episodes last.
//!
//! A terminated episode s_0 … s_T is completed by an absorbing state s_a that loops on
//! itself forever: s_T → s_a → s_a → …. The discriminator's inputs get one more column, an
//! indicator that is 1 at s_a and 0 elsewhere (s_a's observation and action parts are 0),
//! and each terminated trajectory adds one (s_a, s_a) row to its side's training rows. The
//! generator treats a terminal step as a step into s_a: its return goes on as
//! γ·V(s_a) with V(s_a) = r(s_a) / (1 − γ) ([`absorbing_value`]).
//!
//! r(s_a) is not read from the network, though. s_a has no features to generalise over, so
//! the optimal discriminator's log-ratio there is a count: f(s_a) = ln(ρ_T(s_a)/ρ_L(s_a))
//! ([`absorbing_log_ratio`]), ρ each side's fixed-horizon occupancy ([`Occupancy`]: a
//! termination at step t holds the steps left to the time limit), the teacher's from the
//! demonstrations and the learner's pooled over every rollout so far (the `learner_decay`
//! setting weighs the earlier rollouts down; pooled is the default, docs/design/absorbing.md).
//! The network's logit on the live states is learnt on batches of rows that are nearly all
//! alive, so it is a ratio conditional on being alive; [`live_log_ratio`]'s shift
//! c = ln(L_T/L_L) puts it in s_a's measure (the `live_shift` setting).
//!
//! Only terminations get an absorbing state: a time-limit truncation is not the end of the
//! task, and is bootstrapped from the value of its final observation as before.

use ndarray::{Array2, ArrayView2, s};

use irl::Result;

use crate::checkpoint::{State, Stateful};
use crate::policy::ActionSpace;

/// The discriminator inputs `x` (whose last column is the absorbing indicator, 0 on every
/// row) followed by `n` absorbing rows (all 0 but the indicator).
pub fn with_absorbing_rows(x: ArrayView2<'_, f64>, n: usize) -> Array2<f64> {
    let (rows, w) = x.dim();
    let mut out = Array2::zeros((rows + n, w));
    out.slice_mut(s![..rows, ..]).assign(&x);
    if w > 0 {
        out.slice_mut(s![rows.., w - 1]).fill(1.0);
    }
    out
}

/// The absorbing state's input row of width `w`: all 0 but the indicator (last column).
pub fn absorbing_input(w: usize) -> Array2<f64> {
    with_absorbing_rows(Array2::zeros((0, w)).view(), 1)
}

pub use crate::rl::gae::absorbing_value;

/// How much occupancy the absorbing state gets (`absorbing_weight`).
///
/// `one`: one (s_a, s_a) row per termination (Kostrikov et al.'s replay of one absorbing
/// transition). `remaining`: the steps left to the time limit H, the fixed-horizon occupancy —
/// the episode would have gone on in s_a until H, as seals' fixed-horizon tasks play it out.
/// With `one`, an early failure (CartPole-v1, 20 of 500 steps) weighs as one state among the
/// twenty it followed, and r(s_a) stays close to the reward of the states around it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum AbsorbingWeight {
    /// One absorbing transition per termination.
    #[serde(rename = "one")]
    One,
    /// The steps left to the time limit H per termination.
    #[serde(rename = "remaining")]
    Remaining,
}

/// The absorbing state's occupancy (in transitions) from the rows that `terminated`, whose
/// episodes had `episode_len` steps, under a time limit `time_limit`.
pub fn absorbing_mass(
    weight: AbsorbingWeight,
    terminated: &[bool],
    episode_len: &[usize],
    time_limit: usize,
) -> f64 {
    terminated
        .iter()
        .zip(episode_len)
        .filter(|(t, _)| **t)
        .map(|(_, &len)| match weight {
            AbsorbingWeight::One => 1.0,
            AbsorbingWeight::Remaining => time_limit.saturating_sub(len) as f64,
        })
        .sum()
}

/// One side's occupancy, in transitions, over what it has seen: the absorbing state's
/// ([`absorbing_mass`]) and the other states'.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Occupancy {
    /// The absorbing state's occupancy.
    pub absorbing: f64,
    /// The other transitions.
    pub others: f64,
}

impl Occupancy {
    /// `others` transitions, whose rows that `terminated` (of episodes of `episode_len` steps,
    /// under the time limit `time_limit`) lead to the absorbing state weighted by `weight`.
    pub fn of(
        weight: AbsorbingWeight,
        terminated: &[bool],
        episode_len: &[usize],
        time_limit: usize,
        others: usize,
    ) -> Self {
        Occupancy {
            absorbing: absorbing_mass(weight, terminated, episode_len, time_limit),
            others: others as f64,
        }
    }
}

impl std::ops::AddAssign for Occupancy {
    fn add_assign(&mut self, o: Occupancy) {
        self.absorbing += o.absorbing;
        self.others += o.others;
    }
}

impl Stateful for Occupancy {
    fn save_state(&self, key: &str, s: &mut State) {
        s.put(key, &[self.absorbing, self.others]);
    }
    fn load_state(&mut self, key: &str, s: &State) -> Result<()> {
        let v = s.finite(key, 2)?;
        (self.absorbing, self.others) = (v[0], v[1]);
        Ok(())
    }
}

/// The optimal discriminator's f at the absorbing state, ln(ρ_T(s_a) / ρ_L(s_a)), from each
/// side's [`Occupancy`]; each share is smoothed by half a transition (Jeffreys' prior), so a
/// side that never terminates gives a finite value. Without a termination on either side
/// there is no evidence, and it is 0.
pub fn absorbing_log_ratio(teacher: Occupancy, learner: Occupancy) -> f64 {
    if teacher.absorbing == 0.0 && learner.absorbing == 0.0 {
        return 0.0;
    }
    let share = |o: Occupancy| (o.absorbing + 0.5) / (o.absorbing + o.others + 1.0);
    (share(teacher) / share(learner)).ln()
}

/// ln(L_T / L_L), L each side's share of its fixed-horizon occupancy outside the absorbing
/// state (smoothed as in [`absorbing_log_ratio`]): what turns the discriminator network's
/// log-ratio on the states alive into the fixed-horizon one, f(s) = f_net(s) + ln(L_T/L_L).
///
/// Why: the network is trained on balanced batches of rows, nearly all of them alive, so it
/// learns ln(p_T(s | alive) / p_L(s | alive)); the absorbing state's log-ratio
/// ([`absorbing_log_ratio`]) is over the whole fixed-horizon occupancy. Compared unshifted, a
/// learner that falls at once (L_L ≈ 0) finds its few live states rated by their conditional
/// ratio, as unlike the teacher's as ever, and the absorbing state, which a teacher that falls
/// often occupies, rated near the teacher's: falling pays. 0 without a termination on either
/// side.
pub fn live_log_ratio(teacher: Occupancy, learner: Occupancy) -> f64 {
    if teacher.absorbing == 0.0 && learner.absorbing == 0.0 {
        return 0.0;
    }
    let share = |o: Occupancy| (o.others + 0.5) / (o.absorbing + o.others + 1.0);
    (share(teacher) / share(learner)).ln()
}

/// The acting policy's log π in the absorbing state, from its log π over the rollout's
/// actions `lp`: for discrete actions 0, s_a's single action (as in the tabular MDP); for
/// continuous ones their mean, as if the policy went on acting in s_a with its usual spread.
///
/// Why: a density's log π has no zero: scaling d action units by c moves it by −d·ln c, and
/// at σ ≈ 1 on 6 actions it is ≈ −7.5. AIRL's discriminator puts that level into f (its logit
/// is log π − f, so f ≈ ln(ρ_T/ρ_L) + log π), and the generator's reward f − w·log π then
/// carries (1 − w)·log π on every step alive. With log π(s_a) = 0, s_a's reward does not, and
/// the action units decide whether ending the episode pays (AIRL's learner on Walker2d-v5
/// learned to fall at once; docs/design/defaults.md). With the learner's log π in s_a,
/// f(s_a) = ln(ρ_T(s_a)/ρ_L(s_a)) + log π(s_a) and both carry the same level.
pub fn absorbing_log_prob(space: &ActionSpace, lp: &[f64]) -> f64 {
    match space {
        ActionSpace::Continuous { .. } if !lp.is_empty() => {
            lp.iter().sum::<f64>() / lp.len() as f64
        }
        _ => 0.0,
    }
}

/// Number of `true` flags.
pub fn count(flags: &[bool]) -> usize {
    flags.iter().filter(|f| **f).count()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ln(ρ_T/ρ_L) minimises the discriminator's loss at a single point, where learner and
    /// teacher weigh it p_L and p_T: −p_L ln σ(z) − p_T ln σ(−z) with z = −f (log π = 0).
    #[test]
    fn absorbing_log_ratio_is_the_optimal_discriminator() {
        let occ = |absorbing, others| Occupancy { absorbing, others };
        let f = absorbing_log_ratio(occ(900.0, 1100.0), occ(40.0, 3000.0));
        let (pt, pl) = (900.5 / 2001.0, 40.5 / 3041.0);
        let loss = |f: f64| {
            -pl * crate::adversarial::log_sigmoid(-f) - pt * crate::adversarial::log_sigmoid(f)
        };
        let best = (-4000..4000)
            .map(|k| k as f64 * 1e-3)
            .min_by(|a, b| loss(*a).total_cmp(&loss(*b)))
            .unwrap();
        assert!((best - f).abs() < 1.1e-3, "grid {best} vs {f}");
        // A teacher that never terminates: very negative, finite.
        let never = absorbing_log_ratio(occ(0.0, 5000.0), occ(5e5, 3e5));
        assert!(never < -8.0 && never.is_finite(), "{never}");
        assert_eq!(absorbing_log_ratio(occ(0.0, 5000.0), occ(0.0, 1e6)), 0.0);
    }

    /// The network's log-ratio on a live state, learnt on live rows, plus ln(L_T/L_L) is
    /// the fixed-horizon one: a teacher alive 100 of 1000 fixed-horizon steps and a learner 10,
    /// both in the one state A, give ln(p_T(A | alive)/p_L(A | alive)) = 0 and ρ_T(A)/ρ_L(A) =
    /// 10; without terminations there is nothing to shift.
    #[test]
    fn live_log_ratio_turns_conditional_ratios_into_fixed_horizon_ones() {
        let occ = |absorbing, others| Occupancy { absorbing, others };
        let c = live_log_ratio(occ(900.0, 100.0), occ(990.0, 10.0));
        assert!((c - (100.5f64 / 10.5).ln()).abs() < 1e-12, "{c}");
        assert!((c - 10f64.ln()).abs() < 0.05);
        // Both shares and the absorbing state's log-ratio describe one occupancy: the teacher's
        // fixed-horizon odds of s_a against A, over the learner's.
        let f_abs = absorbing_log_ratio(occ(900.0, 100.0), occ(990.0, 10.0));
        assert!(f_abs < 0.0 && c > 0.0);
        assert_eq!(live_log_ratio(occ(0.0, 5000.0), occ(0.0, 70.0)), 0.0);
    }

    /// For a Gaussian policy the mean log π over its own samples is −H (here 6 actions at
    /// σ = 0.1, H = 6·(½ln 2πe + ln 0.1)); for discrete actions s_a's single action, 0.
    #[test]
    fn absorbing_log_prob_is_the_policys_mean_log_likelihood() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (d, log_std) = (6, 0.1f64.ln());
        let ln_2pi = (2.0 * std::f64::consts::PI).ln();
        let lp: Vec<f64> = (0..200_000)
            .map(|_| {
                (0..d)
                    .map(|_| {
                        let z: f64 = StandardNormal.sample(&mut rng);
                        -0.5 * z * z - log_std - 0.5 * ln_2pi
                    })
                    .sum()
            })
            .collect();
        let h = d as f64 * (0.5 * (ln_2pi + 1.0) + log_std);
        assert!(h < -5.0);
        let boxed = ActionSpace::Continuous {
            low: vec![-1.0; d],
            high: vec![1.0; d],
        };
        let got = absorbing_log_prob(&boxed, &lp);
        assert!((got + h).abs() < 0.02, "{got} vs {}", -h);
        assert_eq!(absorbing_log_prob(&boxed, &[-1.0, -3.0]), -2.0);
        assert_eq!(absorbing_log_prob(&boxed, &[]), 0.0);
        assert_eq!(
            absorbing_log_prob(&ActionSpace::Discrete(2), &[-0.7, -0.6]),
            0.0
        );
    }

    #[test]
    fn absorbing_rows_are_the_indicator_alone() {
        let x = Array2::from_shape_fn(
            (2, 3),
            |(i, j)| if j < 2 { (i + j + 1) as f64 } else { 0.0 },
        );
        let y = with_absorbing_rows(x.view(), 2);
        assert_eq!(y.dim(), (4, 3));
        assert_eq!(y.slice(s![..2, ..]), x);
        for r in 2..4 {
            assert_eq!(y.row(r).to_vec(), vec![0.0, 0.0, 1.0]);
        }
        assert_eq!(absorbing_input(3).row(0).to_vec(), vec![0.0, 0.0, 1.0]);
    }

    #[test]
    fn absorbing_mass_counts_terminations_or_the_steps_left() {
        let term = [false, true, false, true, true];
        let len = [0, 20, 0, 499, 500];
        assert_eq!(absorbing_mass(AbsorbingWeight::One, &term, &len, 500), 3.0);
        assert_eq!(
            absorbing_mass(AbsorbingWeight::Remaining, &term, &len, 500),
            480.0 + 1.0
        );
    }

    #[test]
    fn absorbing_value_is_the_geometric_sum() {
        let (r, g) = (0.7f64, 0.9f64);
        let sum: f64 = (0..2000).map(|k| g.powi(k) * r).sum();
        assert!((absorbing_value(r, g) - sum).abs() < 1e-12);
    }
}
