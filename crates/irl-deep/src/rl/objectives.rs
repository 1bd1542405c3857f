//! The per-sample losses of the policy-gradient methods, with their derivatives, as small
//! pure functions (so the training loops only compose them and the maths is tested alone).

/// PPO's clipped surrogate for one sample (Schulman et al. 2017, eq. 7), as a loss to minimise:
/// ℓ = −min(ρ A, clip(ρ, 1−ε, 1+ε) A) with ρ = exp(log π_new − log π_old).
/// Returns (ℓ, ∂ℓ/∂log π_new, whether the clipped branch is the active one).
pub fn clipped_surrogate(logp_new: f64, logp_old: f64, adv: f64, clip: f64) -> (f64, f64, bool) {
    let ratio = (logp_new - logp_old).exp();
    let unclipped = ratio * adv;
    let clipped = ratio.clamp(1.0 - clip, 1.0 + clip) * adv;
    if clipped < unclipped {
        // The clipped term is smaller, so it is the min; it is flat in ρ.
        (-clipped, 0.0, true)
    } else {
        (-unclipped, -unclipped, false)
    }
}

/// The value loss for one sample: ½ (V − R)², or with clipping range `clip` (PPO2's
/// value clipping) ½ max((V − R)², (V_old + clip(V − V_old, −c, c) − R)²).
/// Returns (loss, ∂loss/∂V).
pub fn value_loss(v: f64, v_old: f64, ret: f64, clip: Option<f64>) -> (f64, f64) {
    let e = v - ret;
    match clip {
        None => (0.5 * e * e, e),
        Some(c) => {
            let d = v - v_old;
            let vc = v_old + d.clamp(-c, c);
            let ec = vc - ret;
            if ec * ec > e * e {
                // the clipped branch is flat in V when the clamp is active
                let g = if d.abs() < c { ec } else { 0.0 };
                (0.5 * ec * ec, g)
            } else {
                (0.5 * e * e, e)
            }
        }
    }
}

/// Normalise advantages to mean 0 and standard deviation 1 (population std + 1e-8, as SB3).
pub fn normalize_advantages(adv: &mut [f64]) {
    let n = adv.len();
    if n < 2 {
        return;
    }
    let mean = adv.iter().sum::<f64>() / n as f64;
    let var = adv.iter().map(|a| (a - mean) * (a - mean)).sum::<f64>() / n as f64;
    let s = var.sqrt() + 1e-8;
    for a in adv.iter_mut() {
        *a = (*a - mean) / s;
    }
}

/// A linearly annealed value: `start` at progress 0, `start·(1 − progress)` at the end
/// (progress ∈ [0, 1], the fraction of training done before this update).
pub fn linear_schedule(start: f64, progress: f64, anneal: bool) -> f64 {
    if anneal {
        start * (1.0 - progress.clamp(0.0, 1.0))
    } else {
        start
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::clip_grad_norm;

    fn fd(f: impl Fn(f64) -> f64, x: f64) -> f64 {
        let h = 1e-6;
        (f(x + h) - f(x - h)) / (2.0 * h)
    }

    #[test]
    fn surrogate_gradient_matches_finite_differences() {
        for &(lo, adv) in &[
            (0.0, 1.3),
            (0.5, 1.3),
            (-0.5, 1.3),
            (0.0, -0.7),
            (0.5, -0.7),
            (-0.5, -0.7),
        ] {
            for &lp in &[-1.2, -0.8, -0.5, -0.3] {
                let (l, g, _) = clipped_surrogate(lp + lo, lp, adv, 0.2);
                let want = fd(|x| clipped_surrogate(x, lp, adv, 0.2).0, lp + lo);
                assert!((g - want).abs() < 1e-6, "lo {lo} adv {adv}: {g} vs {want}");
                // the textbook value
                let r: f64 = lo.exp();
                let t = -(r * adv).min(r.clamp(0.8, 1.2) * adv);
                assert!((l - t).abs() < 1e-12);
            }
        }
        // inside the trust region: ∂ℓ/∂log π = −ρA; at ρ = 1 that is −A
        let (_, g, c) = clipped_surrogate(-0.3, -0.3, 2.0, 0.2);
        assert!((g + 2.0).abs() < 1e-12 && !c);
        // ρ = e^0.5 > 1.2 with A > 0: clipped, no gradient
        let (_, g, c) = clipped_surrogate(0.5, 0.0, 2.0, 0.2);
        assert!(g == 0.0 && c);
    }

    #[test]
    fn value_loss_gradient_matches_finite_differences() {
        for &(v, vo, r) in &[
            (1.0, 0.9, 2.0),
            (1.5, 0.9, 2.0),
            (0.2, 0.9, 2.0),
            (3.0, 0.9, 2.0),
            (0.5, 1.0, 0.0),
        ] {
            for clip in [None, Some(0.2)] {
                let (_, g) = value_loss(v, vo, r, clip);
                let want = fd(|x| value_loss(x, vo, r, clip).0, v);
                assert!(
                    (g - want).abs() < 1e-6,
                    "{v} {vo} {r} {clip:?}: {g} vs {want}"
                );
            }
        }
        assert_eq!(value_loss(3.0, 0.0, 1.0, None), (2.0, 2.0));
        // V 0 → 3, target 1: clipped V = 0.2, error 0.8 < 2, so the unclipped term is the max
        assert_eq!(value_loss(3.0, 0.0, 1.0, Some(0.2)), (2.0, 2.0));
        // V 0 → −0.5, target −1.5: clipped V = −0.2, error 1.3 > 1.0, so the clipped term wins
        let (l, g) = value_loss(-0.5, 0.0, -1.5, Some(0.2));
        assert!((l - 0.5 * 1.3f64.powi(2)).abs() < 1e-12 && g == 0.0);
    }

    #[test]
    fn advantages_normalise_and_grad_clip() {
        let mut a = vec![1.0, 2.0, 3.0, 4.0];
        normalize_advantages(&mut a);
        let m: f64 = a.iter().sum::<f64>() / 4.0;
        let v: f64 = a.iter().map(|x| x * x).sum::<f64>() / 4.0;
        assert!(m.abs() < 1e-12 && (v - 1.0).abs() < 1e-7);
        let mut g1 = vec![3.0];
        let mut g2 = vec![4.0, 0.0];
        let n = clip_grad_norm(&mut [&mut g1, &mut g2], 1.0);
        assert_eq!(n, 5.0);
        let after = (g1[0] * g1[0] + g2[0] * g2[0]).sqrt();
        assert!((after - 1.0).abs() < 1e-6);
        assert!((g1[0] / g2[0] - 0.75).abs() < 1e-12);
        assert_eq!(linear_schedule(1e-3, 0.25, true), 0.75e-3);
        assert_eq!(linear_schedule(1e-3, 0.25, false), 1e-3);
    }
}
