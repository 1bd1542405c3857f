//! The Fisher-vector product against a finite-difference Hessian of the mean KL.

// Index loops read like the formulas they check.
#![allow(clippy::needless_range_loop)]

mod common;

use common::*;

#[test]
fn fisher_vector_product_is_hessian_of_mean_kl() {
    for discrete in [true, false] {
        let (pol, mut rng) = policy(discrete, 12);
        let x = randn(&mut rng, (6, 5));
        let mut ws = pol.workspace();
        let old = pol.dist(x.view(), &mut ws);
        let theta = pol.params();
        let n = theta.len();
        let v = randv(&mut rng, n);
        let mut fv = vec![0.0; n];
        let mut fisher = pol.fisher(x.view());
        fisher.apply(&v, &mut fv);

        // (H v)_i by the mixed central difference along e_i and v,
        // D(h) = [f(h e_i + h v) − f(h e_i − h v) − f(−h e_i + h v) + f(−h e_i − h v)] / (4h²),
        // with one Richardson step (4 D(h/2) − D(h)) / 3 to cancel the O(h²) error.
        let kl_at = |di: f64, dv: f64, i: usize| {
            let p: Vec<f64> = (0..n)
                .map(|k| theta[k] + dv * v[k] + if k == i { di } else { 0.0 })
                .collect();
            mean_kl(&old, &with_params(&pol, &p), &x)
        };
        let mut worst: f64 = 0.0;
        let mut scale: f64 = 0.0;
        let mixed = |h: f64, i: usize| {
            (kl_at(h, h, i) - kl_at(h, -h, i) - kl_at(-h, h, i) + kl_at(-h, -h, i)) / (4.0 * h * h)
        };
        for i in 0..n {
            let hv = (4.0 * mixed(1e-4, i) - mixed(2e-4, i)) / 3.0;
            worst = worst.max((hv - fv[i]).abs());
            scale = scale.max(fv[i].abs());
        }
        eprintln!(
            "{} policy: FVP vs finite-difference Hessian of mean KL: max abs error {worst:e} (max |Fv| {scale:.3}, {n} params)",
            if discrete { "categorical" } else { "gaussian" }
        );
        assert!(worst < 1e-6, "FVP error {worst:e}");
        assert!(scale > 1e-2, "a degenerate test: |Fv| is tiny");

        // F is symmetric positive semi-definite: <u, F v> = <F u, v>, <v, F v> ≥ 0.
        let u = randv(&mut rng, n);
        let mut fu = vec![0.0; n];
        fisher.apply(&u, &mut fu);
        let ufv: f64 = u.iter().zip(&fv).map(|(a, b)| a * b).sum();
        let fuv: f64 = fu.iter().zip(&v).map(|(a, b)| a * b).sum();
        assert!((ufv - fuv).abs() < 1e-12 * (1.0 + ufv.abs()));
        assert!(v.iter().zip(&fv).map(|(a, b)| a * b).sum::<f64>() >= 0.0);
    }
}
