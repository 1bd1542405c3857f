//! AIRL's shaped discriminator: f = g(s) + γ(1 − done)h(s') − h(s), logit log π − f; its
//! gradient against finite differences and the shaping's terminal rule.

use irl_deep::adversarial::airl::{AirlConfig, ShapedBatch, ShapedDiscriminator};
use ndarray::Array2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn batch_data(n: usize, phase: f64) -> (Array2<f64>, Array2<f64>, Vec<bool>, Vec<f64>) {
    let s = Array2::from_shape_fn((n, 3), |(i, j)| ((i * 3 + j) as f64 * 0.41 + phase).sin());
    let s2 = Array2::from_shape_fn((n, 3), |(i, j)| ((i * 3 + j) as f64 * 0.23 + phase).cos());
    let term = (0..n).map(|i| i % 3 == 2).collect();
    let logp = (0..n).map(|i| -0.2 - 0.1 * (i % 4) as f64).collect();
    (s, s2, term, logp)
}

#[test]
fn shaped_discriminator_gradient_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let cfg = AirlConfig {
        reward_hidden: vec![4],
        potential_hidden: vec![5, 3],
        ..AirlConfig::trpo("CartPole-v1")
    };
    let mut d = ShapedDiscriminator::new(3, &cfg, 0.9, &mut rng);
    let (a, b, tl, ll) = batch_data(7, 0.0);
    let (c, e, tt, lt) = batch_data(5, 1.0);
    let lb = ShapedBatch {
        s: a.view(),
        s_next: b.view(),
        terminal: &tl,
        logp: &ll,
    };
    let tb = ShapedBatch {
        s: c.view(),
        s_next: e.view(),
        terminal: &tt,
        logp: &lt,
    };
    let n = d.n_params();
    let mut g = vec![0.0; n];
    d.loss_and_grad(&lb, &tb, &mut g);
    let th = d.params();
    let mut scratch = vec![0.0; n];
    let h = 1e-6;
    for k in 0..n {
        let mut t = th.clone();
        t[k] += h;
        d.set_params(&t);
        let (lp, _) = d.loss_and_grad(&lb, &tb, &mut scratch);
        t[k] -= 2.0 * h;
        d.set_params(&t);
        let (lm, _) = d.loss_and_grad(&lb, &tb, &mut scratch);
        let fd = (lp - lm) / (2.0 * h);
        assert!(
            (fd - g[k]).abs() < 1e-7 * (1.0 + fd.abs()),
            "param {k}: fd {fd} vs {}",
            g[k]
        );
    }
}

#[test]
fn f_is_reward_plus_discounted_potential_difference() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let cfg = AirlConfig::trpo("CartPole-v1");
    let mut d = ShapedDiscriminator::new(3, &cfg, 0.9, &mut rng);
    let (a, b, t, l) = batch_data(6, 0.5);
    let f = d.f(&ShapedBatch {
        s: a.view(),
        s_next: b.view(),
        terminal: &t,
        logp: &l,
    });
    let g = d.g.predict(a.view());
    let hs = d.h.predict(a.view());
    let hn = d.h.predict(b.view());
    for i in 0..6 {
        let want = g[[i, 0]] + if t[i] { 0.0 } else { 0.9 * hn[[i, 0]] } - hs[[i, 0]];
        assert!((f[i] - want).abs() < 1e-12, "row {i}");
    }
}

/// With absorbing states h(s_a) = 0 and g(s_a) = `g_abs`: f(s, s_a) = g(s) − h(s) and
/// f(s_a, s_a) = g_abs, whatever the networks say at s_a's input; the gradient still matches
/// finite differences with absorbing rows on both sides.
#[test]
fn absorbing_potential_is_pinned_at_zero() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let cfg = AirlConfig::trpo("CartPole-v1");
    assert!(cfg.absorbing);
    let mut d = ShapedDiscriminator::new(3, &cfg, 0.9, &mut rng);
    d.g_abs = -2.5;
    // Rows: an ordinary step, a step into s_a, and (s_a, s_a); the last input is the indicator.
    let s = ndarray::array![[0.3, -0.2, 0.0], [0.1, 0.4, 0.0], [0.0, 0.0, 1.0]];
    let s2 = ndarray::array![[0.5, 0.1, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0]];
    let term = [false; 3];
    let logp = [-0.5, -0.7, 0.0];
    let b = ShapedBatch {
        s: s.view(),
        s_next: s2.view(),
        terminal: &term,
        logp: &logp,
    };
    let f = d.f(&b);
    let g = d.g.predict(s.view());
    let hs = d.h.predict(s.view());
    let hn = d.h.predict(s2.view());
    assert!(
        hn[[1, 0]].abs() > 1e-3,
        "the net's h(s_a) is not 0 by itself"
    );
    assert!((f[0] - (g[[0, 0]] + 0.9 * hn[[0, 0]] - hs[[0, 0]])).abs() < 1e-12);
    assert!((f[1] - (g[[1, 0]] - hs[[1, 0]])).abs() < 1e-12);
    assert!(
        (g[[2, 0]] - d.g_abs).abs() > 1e-3,
        "the net's g(s_a) is not g_abs by itself"
    );
    assert!((f[2] - d.g_abs).abs() < 1e-12);

    let n = d.n_params();
    let mut grad = vec![0.0; n];
    d.loss_and_grad(&b, &b, &mut grad);
    let th = d.params();
    let mut scratch = vec![0.0; n];
    for k in (0..n).step_by(7) {
        let mut t = th.clone();
        t[k] += 1e-6;
        d.set_params(&t);
        let (lp, _) = d.loss_and_grad(&b, &b, &mut scratch);
        t[k] -= 2e-6;
        d.set_params(&t);
        let (lm, _) = d.loss_and_grad(&b, &b, &mut scratch);
        let fd = (lp - lm) / 2e-6;
        assert!((fd - grad[k]).abs() < 1e-7 * (1.0 + fd.abs()), "param {k}");
    }
}

/// The gradient penalty on g and h: its value is (λ/2)·mean(‖∇g‖² + ‖∇h‖²) by central
/// differences in s, and its gradient (g's parameters then h's) matches central differences
/// of that value.
#[test]
fn shaped_gradient_penalty_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let cfg = AirlConfig {
        reward_hidden: vec![4],
        potential_hidden: vec![5, 3],
        grad_penalty: 3.0,
        ..AirlConfig::trpo("CartPole-v1")
    };
    let mut d = ShapedDiscriminator::new(3, &cfg, 0.9, &mut rng);
    let (s, _, _, _) = batch_data(6, 0.4);
    let n = d.n_params();
    let mut grad = vec![0.0; n];
    let p = d.penalty_and_grad(s.view(), &mut grad);
    let eps = 1e-5;
    let mut sq = 0.0;
    for net in [&d.g, &d.h] {
        for r in 0..s.nrows() {
            for j in 0..s.ncols() {
                let (mut sp, mut sm) = (s.clone(), s.clone());
                sp[[r, j]] += eps;
                sm[[r, j]] -= eps;
                let dz =
                    (net.predict(sp.view())[[r, 0]] - net.predict(sm.view())[[r, 0]]) / (2.0 * eps);
                sq += dz * dz;
            }
        }
    }
    let expect = 0.5 * 3.0 * sq / s.nrows() as f64;
    assert!((p - expect).abs() <= 1e-8 * (1.0 + p), "{p} vs {expect}");
    let th = d.params();
    let mut scratch = vec![0.0; n];
    for k in 0..n {
        let mut t = th.clone();
        t[k] += eps;
        d.set_params(&t);
        scratch.fill(0.0);
        let lp = d.penalty_and_grad(s.view(), &mut scratch);
        t[k] -= 2.0 * eps;
        d.set_params(&t);
        scratch.fill(0.0);
        let lm = d.penalty_and_grad(s.view(), &mut scratch);
        let fd = (lp - lm) / (2.0 * eps);
        assert!(
            (fd - grad[k]).abs() < 1e-7 * (1.0 + fd.abs()),
            "param {k}: fd {fd} vs {}",
            grad[k]
        );
    }
}
