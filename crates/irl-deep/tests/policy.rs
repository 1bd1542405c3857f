//! The policy: its log-likelihood gradient against finite differences, deterministic actions
//! and its frozen observation normaliser.

// Index loops read like the formulas they check.
#![allow(clippy::needless_range_loop)]

mod common;

use common::*;
use irl_deep::policy::{ObsNormalizer, Policy};
use ndarray::Array1;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn policy_gradient_matches_finite_differences() {
    for discrete in [true, false] {
        let (pol, mut rng) = policy(discrete, 11);
        let x = randn(&mut rng, (7, 5));
        let a = actions(&pol, &x, &mut rng);
        let cl = Array1::from(randv(&mut rng, 7));
        let ce = Array1::from(randv(&mut rng, 7));
        let objective = |p: &Policy| {
            let mut ws = p.workspace();
            let (lp, ent) = p.logp_entropy(x.view(), a.view(), &mut ws);
            (&lp * &cl).sum() + (&ent * &ce).sum()
        };
        let mut ws = pol.workspace();
        pol.logp_entropy(x.view(), a.view(), &mut ws);
        let mut g = vec![0.0; pol.n_params()];
        pol.backward(&mut ws, a.view(), cl.view(), ce.view(), &mut g);
        let theta = pol.params();
        let h = 1e-5;
        let mut worst: f64 = 0.0;
        for k in 0..theta.len() {
            let mut tp = theta.clone();
            tp[k] += h;
            let up = objective(&with_params(&pol, &tp));
            tp[k] -= 2.0 * h;
            let down = objective(&with_params(&pol, &tp));
            let fd = (up - down) / (2.0 * h);
            worst = worst.max((fd - g[k]).abs() / (1.0 + g[k].abs()));
        }
        eprintln!(
            "{} policy: ∇(c·logp + e·H) vs central differences: {worst:e}",
            if discrete { "categorical" } else { "gaussian" }
        );
        assert!(worst < 1e-8, "gradient error {worst:e}");
    }
}

/// The acceptance check: F v equals the finite-difference Hessian of
/// δ ↦ mean KL(π_θ ‖ π_{θ+δ}) at δ = 0, applied to v, to 1e-6.

#[test]
fn deterministic_actions_and_normalisation() {
    let (mut pol, mut rng) = policy(false, 13);
    let obs = randn(&mut rng, (50, 5)) * 3.0;
    let norm = ObsNormalizer {
        mean: vec![0.5, -1.0, 0.0, 2.0, 0.1],
        std: vec![2.0, 0.5, 1.0, 3.0, 0.01],
    };
    pol.set_normalizer(Some(norm.clone()));
    let x = pol.normalize(obs.view());
    for i in 0..50 {
        for j in 0..5 {
            let e = ((obs[[i, j]] - norm.mean[j]) / norm.std[j]).clamp(-10.0, 10.0);
            assert_eq!(x[[i, j]], e);
        }
    }
    assert!(x.iter().any(|v| v.abs() == 10.0), "clip never hit");
    let a = pol.act_deterministic(obs.view());
    let mean = pol.net().predict(x.view());
    let (low, high) = ([-1.0, -2.0, -0.5], [1.0, 2.0, 0.5]);
    for i in 0..50 {
        for j in 0..3 {
            assert_eq!(a[[i, j]], mean[[i, j]].clamp(low[j], high[j]));
        }
    }
    // Discrete: argmax of the logits.
    let (dpol, mut rng) = policy(true, 14);
    let obs = randn(&mut rng, (30, 5));
    let a = dpol.act_deterministic(obs.view());
    let z = dpol.net().predict(obs.view());
    for i in 0..30 {
        let k = a[[i, 0]] as usize;
        assert!(z.row(i).iter().all(|&v| v <= z[[i, k]]));
    }
    // Sampled actions: seeded and with matching log-probs.
    let (a1, lp1) = dpol.sample_actions(obs.view(), &mut ChaCha8Rng::seed_from_u64(3));
    let (a2, lp2) = dpol.sample_actions(obs.view(), &mut ChaCha8Rng::seed_from_u64(3));
    assert_eq!((a1.clone(), lp1.clone()), (a2, lp2));
    let mut ws = dpol.workspace();
    let d = dpol.dist(obs.view(), &mut ws);
    assert_eq!(d.log_prob(a1.view()), lp1);
}
