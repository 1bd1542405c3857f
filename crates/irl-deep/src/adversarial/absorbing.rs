//! Absorbing states for adversarial imitation (Kostrikov et al. 2019, "Discriminator-Actor-
//! Critic", §4): why the sign of a learned reward need not decide how long episodes last.
//!
//! A terminated episode s_0 … s_T is completed by an absorbing state s_a that loops on
//! itself forever: s_T → s_a → s_a → …. The discriminator's inputs get one more column, an
//! indicator that is 1 at s_a and 0 elsewhere (s_a's observation and action parts are 0), and
//! each terminated trajectory contributes one (s_a, s_a) sample, for the demonstrations and the
//! learner's rollouts alike, so the discriminator learns r(s_a) like any other reward. The
//! generator then treats a terminal step as a step into s_a: its return goes on as
//! γ·V(s_a) with V(s_a) = r(s_a) / (1 − γ) ([`absorbing_value`]).
//!
//! Only terminations get an absorbing state: a time-limit truncation is not the end of the
//! task, and is bootstrapped from the value of its final observation as before.

use ndarray::{Array2, ArrayView2, s};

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

/// V(s_a) = Σ_{k≥0} γ^k r(s_a) = r(s_a) / (1 − γ): the value of staying in the absorbing state
/// for ever (γ < 1).
pub fn absorbing_value(r_abs: f64, gamma: f64) -> f64 {
    debug_assert!(gamma < 1.0, "absorbing states need γ < 1");
    r_abs / (1.0 - gamma)
}

/// Number of `true` flags.
pub fn count(flags: &[bool]) -> usize {
    flags.iter().filter(|f| **f).count()
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn absorbing_value_is_the_geometric_sum() {
        let (r, g) = (0.7f64, 0.9f64);
        let sum: f64 = (0..2000).map(|k| g.powi(k) * r).sum();
        assert!((absorbing_value(r, g) - sum).abs() < 1e-12);
    }
}
