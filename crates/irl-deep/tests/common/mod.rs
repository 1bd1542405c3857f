//! Helpers shared by the policy tests: random arrays and a small policy far from uniform.

#![allow(dead_code)]

use irl_deep::policy::{ActionSpace, Dist, Policy};
use ndarray::Array2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

pub fn randn(rng: &mut ChaCha8Rng, shape: (usize, usize)) -> Array2<f64> {
    Array2::from_shape_fn(shape, |_| StandardNormal.sample(rng))
}

pub fn randv(rng: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
    (0..n).map(|_| StandardNormal.sample(rng)).collect()
}

/// A small policy with O(1) parameters (so the outputs are far from uniform / zero).
pub fn policy(discrete: bool, seed: u64) -> (Policy, ChaCha8Rng) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let space = if discrete {
        ActionSpace::Discrete(4)
    } else {
        ActionSpace::Continuous {
            low: vec![-1.0, -2.0, -0.5],
            high: vec![1.0, 2.0, 0.5],
        }
    };
    let mut pol = Policy::new(5, space, &[6, 6], -0.3, &mut rng);
    let p: Vec<f64> = randv(&mut rng, pol.n_params())
        .iter()
        .map(|x| 0.6 * x)
        .collect();
    pol.set_params(&p);
    (pol, rng)
}

pub fn actions(pol: &Policy, x: &Array2<f64>, rng: &mut ChaCha8Rng) -> Array2<f64> {
    let mut ws = pol.workspace();
    pol.dist(x.view(), &mut ws).sample(rng)
}

pub fn mean_kl(old: &Dist, pol: &Policy, x: &Array2<f64>) -> f64 {
    let mut ws = pol.workspace();
    old.kl(&pol.dist(x.view(), &mut ws)).mean().unwrap()
}

pub fn with_params(pol: &Policy, p: &[f64]) -> Policy {
    let mut q = pol.clone();
    q.set_params(p);
    q
}
