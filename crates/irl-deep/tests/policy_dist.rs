//! Action distributions: log-probabilities and entropies against closed forms, KL against
//! closed forms, sampling seeded and with the right law.

// Index loops read like the formulas they check.
#![allow(clippy::needless_range_loop)]

mod common;

use common::*;
use irl_deep::policy::Dist;
use ndarray::{Array2, array};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn logp_entropy_match_closed_forms() {
    for discrete in [true, false] {
        let (pol, mut rng) = policy(discrete, 10);
        let x = randn(&mut rng, (8, 5));
        let a = actions(&pol, &x, &mut rng);
        let mut ws = pol.workspace();
        let (lp, ent) = pol.logp_entropy(x.view(), a.view(), &mut ws);
        let (lp, ent) = (lp.to_owned(), ent.to_owned());
        let out = pol.net().predict(x.view());
        for i in 0..8 {
            let (elp, eent) = if discrete {
                let z = out.row(i);
                let norm: f64 = z.iter().map(|v| v.exp()).sum();
                let p: Vec<f64> = z.iter().map(|v| v.exp() / norm).collect();
                let k = a[[i, 0]] as usize;
                (p[k].ln(), -p.iter().map(|q| q * q.ln()).sum::<f64>())
            } else {
                let mut l = 0.0;
                let mut h = 0.0;
                for j in 0..3 {
                    let sd = pol.log_std()[j].exp();
                    let d = a[[i, j]] - out[[i, j]];
                    l += (-(d * d) / (2.0 * sd * sd)).exp().ln()
                        - (sd * (2.0 * std::f64::consts::PI).sqrt()).ln();
                    h += 0.5 * (2.0 * std::f64::consts::PI * std::f64::consts::E * sd * sd).ln();
                }
                (l, h)
            };
            assert!(
                (lp[i] - elp).abs() < 1e-12,
                "logp row {i}: {} vs {elp}",
                lp[i]
            );
            assert!((ent[i] - eent).abs() < 1e-12, "entropy row {i}");
        }
        // Dist's own methods agree with the training pass.
        let d = pol.dist(x.view(), &mut ws);
        assert!((&d.log_prob(a.view()) - &lp).mapv(f64::abs).sum() < 1e-12);
        assert!((&d.entropy() - &ent).mapv(f64::abs).sum() < 1e-12);
        assert_eq!(d.len(), 8);
    }
}

#[test]
fn kl_closed_forms() {
    // Categorical: KL(p‖q) = Σ p log(p/q).
    let d0 = Dist::from_logits(array![[0.0, 1.0, 2.0]].view());
    let d1 = Dist::from_logits(array![[1.0, 1.0, -1.0]].view());
    let p = |z: [f64; 3]| {
        let s: f64 = z.iter().map(|v| v.exp()).sum();
        z.map(|v| v.exp() / s)
    };
    let (pa, pb) = (p([0.0, 1.0, 2.0]), p([1.0, 1.0, -1.0]));
    let expect: f64 = (0..3).map(|k| pa[k] * (pa[k] / pb[k]).ln()).sum();
    assert!((d0.kl(&d1)[0] - expect).abs() < 1e-14);
    assert!(d0.kl(&d0)[0].abs() < 1e-15);
    // Gaussian: ½[tr(Σ1⁻¹Σ0) + (μ1−μ0)ᵀΣ1⁻¹(μ1−μ0) − k + ln det Σ1/det Σ0].
    let g0 = Dist::Gaussian {
        mean: array![[0.5, -1.0]],
        log_std: vec![0.2, -0.4],
    };
    let g1 = Dist::Gaussian {
        mean: array![[-0.5, 0.3]],
        log_std: vec![-0.1, 0.6],
    };
    let (s0, s1) = (
        [0.2f64.exp(), (-0.4f64).exp()],
        [(-0.1f64).exp(), 0.6f64.exp()],
    );
    let (m0, m1) = ([0.5, -1.0], [-0.5, 0.3]);
    let mut e = 0.0;
    for j in 0..2 {
        e += 0.5
            * ((s0[j] / s1[j]).powi(2) + ((m1[j] - m0[j]) / s1[j]).powi(2) - 1.0
                + 2.0 * (s1[j] / s0[j]).ln());
    }
    assert!((g0.kl(&g1)[0] - e).abs() < 1e-14);
    assert!(g0.kl(&g0)[0].abs() < 1e-15);
    assert_eq!(g0.mode(), array![[0.5, -1.0]]);
    assert_eq!(d0.mode(), array![[2.0]]);
}

#[test]
fn sampling_is_seeded_and_has_the_right_law() {
    // Categorical frequencies.
    let d =
        Dist::from_logits(Array2::from_shape_fn((20_000, 3), |(_, k)| [0.0, 1.0, -0.5][k]).view());
    let a = d.sample(&mut ChaCha8Rng::seed_from_u64(1));
    let again = d.sample(&mut ChaCha8Rng::seed_from_u64(1));
    assert_eq!(a, again);
    let s: f64 = [0.0f64, 1.0, -0.5].iter().map(|v| v.exp()).sum();
    for k in 0..3 {
        let p = [0.0f64, 1.0, -0.5][k].exp() / s;
        let f = a.iter().filter(|&&v| v == k as f64).count() as f64 / 20_000.0;
        let sd = (p * (1.0 - p) / 20_000.0).sqrt();
        assert!((f - p).abs() < 4.0 * sd, "action {k}: {f} vs {p}");
    }
    // Gaussian moments.
    let g = Dist::Gaussian {
        mean: Array2::from_elem((20_000, 2), 0.7),
        log_std: vec![0.0, (0.1f64).ln()],
    };
    let a = g.sample(&mut ChaCha8Rng::seed_from_u64(2));
    for (j, sd) in [1.0, 0.1].iter().enumerate() {
        let col = a.column(j);
        let m = col.mean().unwrap();
        let s = col.std(0.0);
        assert!((m - 0.7).abs() < 4.0 * sd / (20_000f64).sqrt());
        assert!((s / sd - 1.0).abs() < 0.03);
    }
}
