//! Benchmark worlds: the MDPs that IRL papers test on, built as [`Mdp`](crate::Mdp) values.
//!
//! - [`gridworld()`]: an N×N grid with slippery compass moves (and optionally "stay"), a goal /
//!   corners / random reward, one-hot, coordinate or random features. Linear in N² and never
//!   S×S, so a 1000×1000 grid (10⁶ states) is cheap to build.
//! - [`objectworld()`]: Levine, Popović & Koltun (2011), as their original MATLAB toolkit builds
//!   it (details and the choices we made in the module doc).
//! - [`random`]: Garnet-style random MDPs: b distinct random successors per (s, a) with
//!   Dirichlet(α) probabilities, random features and reward.
//!
//! Conventions shared by the grid worlds: state `s = y * N + x` (row-major, y the row from the
//! top, x the column); moves are indexed 0 = right (+x), 1 = down (+y), 2 = left (−x),
//! 3 = up (−y), 4 = stay ([`MOVES`]); a move off the grid leaves the agent in place.
//!
//! Reproducibility: every builder takes a seed; each independent part of a world (transitions,
//! objects, features, reward, initial distribution) draws from its own ChaCha8 stream of that
//! seed ([`stream_rng`]), so changing, say, the feature dimension does not change the
//! transitions, and nothing depends on the number of threads.

pub mod gridworld;
pub mod objectworld;
pub mod random;

pub use gridworld::{GridFeatures, GridReward, GridworldConfig, gridworld};
pub use objectworld::{Object, ObjectFeatures, Objectworld, ObjectworldConfig, objectworld};
pub use random::{RandomFeatures, RandomMdpConfig, RandomReward, random_mdp};

use ndarray::{Array1, Array2};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Gamma, StandardNormal};

use crate::error::{Error, Result};

/// Grid moves as (dx, dy): right, down, left, up, stay.
pub const MOVES: [(i64, i64); 5] = [(1, 0), (0, 1), (-1, 0), (0, -1), (0, 0)];

/// Index of the "stay" move in [`MOVES`].
pub const STAY: usize = 4;

/// Independent random streams of one seed, one per part of a world.
pub(crate) mod stream {
    pub const TRANSITIONS: u64 = 0;
    pub const OBJECTS: u64 = 1;
    pub const FEATURES: u64 = 2;
    pub const REWARD: u64 = 3;
    pub const INITIAL: u64 = 4;
}

/// The ChaCha8 generator of `seed`, stream `stream`.
pub fn stream_rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// The state reached from `s` by move `m` on an N×N grid (off the grid: stay in place).
#[inline]
pub fn grid_step(n: usize, s: usize, m: usize) -> usize {
    let (x, y) = ((s % n) as i64, (s / n) as i64);
    let (dx, dy) = MOVES[m];
    let (nx, ny) = (x + dx, y + dy);
    let n = n as i64;
    if (0..n).contains(&nx) && (0..n).contains(&ny) {
        (ny * n + nx) as usize
    } else {
        s
    }
}

/// The starting distribution of a world.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Initial {
    /// Uniform over all states.
    #[default]
    Uniform,
    /// Always state 0 (the top-left corner of a grid, the first state of a random MDP).
    Start,
    /// A random distribution over all states: Dirichlet(1, …, 1) (uniform on the simplex).
    Random,
}

/// How random feature values are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FeatureDist {
    /// Standard normal N(0, 1).
    #[default]
    Gaussian,
    /// Uniform on [0, 1).
    Uniform,
}

/// The initial distribution `init` over `n` states.
pub(crate) fn initial_distribution(init: Initial, n: usize, seed: u64) -> Array1<f64> {
    match init {
        Initial::Uniform => Array1::from_elem(n, 1.0 / n as f64),
        Initial::Start => {
            let mut d = Array1::zeros(n);
            d[0] = 1.0;
            d
        }
        Initial::Random => {
            let mut rng = stream_rng(seed, stream::INITIAL);
            let mut d = vec![0.0; n];
            dirichlet_symmetric(&mut rng, 1.0, &mut d);
            Array1::from(d)
        }
    }
}

/// An S×d matrix of i.i.d. random feature values.
pub(crate) fn random_features(n: usize, d: usize, dist: FeatureDist, seed: u64) -> Array2<f64> {
    let mut rng = stream_rng(seed, stream::FEATURES);
    match dist {
        FeatureDist::Gaussian => {
            Array2::from_shape_simple_fn((n, d), || rng.sample::<f64, _>(StandardNormal))
        }
        FeatureDist::Uniform => Array2::from_shape_simple_fn((n, d), || rng.random::<f64>()),
    }
}

/// A vector of i.i.d. standard normal draws (reward weights θ, per-state rewards).
pub(crate) fn gaussian_vector(rng: &mut ChaCha8Rng, n: usize) -> Array1<f64> {
    Array1::from_shape_simple_fn(n, || rng.sample::<f64, _>(StandardNormal))
}

/// log of one Gamma(α, 1) draw, accurate for tiny α where the draw itself underflows to 0:
/// for α < 1, X = Y · U^{1/α} with Y ~ Gamma(α + 1) (Marsaglia & Tsang's boost), so
/// log X = log Y + log U / α.
fn log_gamma_draw(rng: &mut ChaCha8Rng, alpha: f64) -> f64 {
    if alpha >= 1.0 {
        let g = Gamma::new(alpha, 1.0).expect("alpha >= 1 is a valid shape");
        g.sample(rng).ln()
    } else {
        let g = Gamma::new(alpha + 1.0, 1.0).expect("alpha + 1 > 1 is a valid shape");
        let u: f64 = rng.sample(rand::distr::Open01);
        g.sample(rng).ln() + u.ln() / alpha
    }
}

/// Fill `out` with one draw of the symmetric Dirichlet(α, …, α), computed in log space (so a
/// small α gives a peaked but valid distribution, never 0/0). Every entry is made at least
/// the smallest positive normal f64, so a row built from it keeps all its successors.
pub(crate) fn dirichlet_symmetric(rng: &mut ChaCha8Rng, alpha: f64, out: &mut [f64]) {
    if out.len() == 1 {
        out[0] = 1.0;
        return;
    }
    for v in out.iter_mut() {
        *v = log_gamma_draw(rng, alpha);
    }
    let max = out.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut sum = 0.0;
    for v in out.iter_mut() {
        *v = (*v - max).exp();
        sum += *v;
    }
    for v in out.iter_mut() {
        *v = (*v / sum).max(f64::MIN_POSITIVE);
    }
}

/// An [`Error::Invalid`] unless `lo <= v <= hi` (and v finite).
pub(crate) fn check_range(name: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(Error::invalid(format!(
            "{name} = {v}: expected a number in [{lo}, {hi}]"
        )))
    }
}

/// An [`Error::Invalid`] unless the discount is in (0, 1].
pub(crate) fn check_discount(discount: f64) -> Result<()> {
    if discount.is_finite() && discount > 0.0 && discount <= 1.0 {
        Ok(())
    } else {
        Err(Error::invalid(format!(
            "discount = {discount}: expected a number in (0, 1]"
        )))
    }
}

/// The most dense feature values a world may hold (2³⁰ f64 = 8 GiB): beyond this the user
/// asked for something that cannot be useful, and we say so instead of running out of memory.
pub(crate) const MAX_FEATURE_VALUES: usize = 1 << 30;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_step_moves_and_walls() {
        // 3×3: s = y*3 + x; centre is 4
        assert_eq!(grid_step(3, 4, 0), 5);
        assert_eq!(grid_step(3, 4, 1), 7);
        assert_eq!(grid_step(3, 4, 2), 3);
        assert_eq!(grid_step(3, 4, 3), 1);
        assert_eq!(grid_step(3, 4, STAY), 4);
        // walls: the top-left corner cannot go up or left, the bottom-right not down or right
        assert_eq!(grid_step(3, 0, 2), 0);
        assert_eq!(grid_step(3, 0, 3), 0);
        assert_eq!(grid_step(3, 8, 0), 8);
        assert_eq!(grid_step(3, 8, 1), 8);
        // the right edge does not wrap to the next row
        assert_eq!(grid_step(3, 2, 0), 2);
    }

    #[test]
    fn dirichlet_rows_are_distributions_even_for_tiny_alpha() {
        let mut rng = stream_rng(7, 0);
        for &alpha in &[1e-3, 0.1, 1.0, 10.0] {
            let mut p = vec![0.0; 6];
            for _ in 0..200 {
                dirichlet_symmetric(&mut rng, alpha, &mut p);
                let sum: f64 = p.iter().sum();
                assert!((sum - 1.0).abs() < 1e-12, "alpha {alpha}: sum {sum}");
                assert!(p.iter().all(|&v| v > 0.0 && v.is_finite()));
            }
        }
    }

    #[test]
    fn dirichlet_mean_and_variance_match_theory() {
        // Dirichlet(α·1_k): E p_i = 1/k, Var p_i = (k−1) / (k² (kα + 1)).
        let (k, alpha, n) = (4usize, 0.5, 40_000);
        let mut rng = stream_rng(11, 3);
        let mut p = vec![0.0; k];
        let (mut m, mut m2) = (0.0, 0.0);
        for _ in 0..n {
            dirichlet_symmetric(&mut rng, alpha, &mut p);
            m += p[0];
            m2 += p[0] * p[0];
        }
        let mean = m / n as f64;
        let var = m2 / n as f64 - mean * mean;
        let kf = k as f64;
        let want_var = (kf - 1.0) / (kf * kf * (kf * alpha + 1.0));
        assert!((mean - 0.25).abs() < 0.005, "mean {mean}");
        assert!(
            (var - want_var).abs() < 0.05 * want_var,
            "var {var} vs {want_var}"
        );
    }

    #[test]
    fn streams_are_independent_and_repeatable() {
        use rand::Rng;
        let a = stream_rng(5, 1).next_u64();
        assert_eq!(a, stream_rng(5, 1).next_u64());
        assert_ne!(a, stream_rng(5, 2).next_u64());
        assert_ne!(a, stream_rng(6, 1).next_u64());
    }
}
