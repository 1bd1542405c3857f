//! The maximum-entropy parts of soft Q-learning and SAC, as small pure functions: the soft
//! value and Boltzmann policy over discrete actions, the tanh-squashed Gaussian with its
//! log-density and reparameterised derivatives, the map to an action box, and the automatic
//! temperature's loss.
//!
//! **Soft value** (Haarnoja et al. 2017): V(s) = α log Σ_a exp(Q(s, a)/α), the policy
//! π(a|s) = exp((Q(s, a) − V(s))/α), so that V = E_π\[Q\] + α H(π). Computed around max Q, so
//! Q/α of 10⁵ neither overflows nor loses the small terms; α → 0 gives max_a Q (DQN).
//!
//! **Squashed Gaussian** (Haarnoja et al. 2018, appendix C): u = μ + σ ε, a = tanh u, and
//! log π(a) = log N(u; μ, σ) − log(1 − tanh² u) per dimension (a diagonal policy's log π is
//! the sum over dimensions). The Jacobian term is written 2 (log 2 − u − softplus(−2u)),
//! exact where 1 − tanh² u rounds to 0 (|u| > 19), so a saturated action keeps a finite
//! log-probability — the pre-tanh u is passed, not recovered by atanh from a ±1.
//!
//! **Temperature** (Haarnoja et al. 2018b, §5): α is learned as exp(log α) by minimising
//! J = E[−α (log π(a|s) + H̄)] with target entropy H̄ = −|A|; the gradient is negative (α
//! grows) while the policy's entropy −E[log π] is below H̄.

use irl::{Error, Result};

use crate::policy::ActionSpace;

/// ln 2π.
const LN_2PI: f64 = 1.837_877_066_409_345_3;

/// (max q, log Σ_a exp((q_a − max q)/α)): the soft value's parts, each exact in its own
/// scale (no large number is subtracted from another to recover the small one).
fn shifted_log_sum(q: &[f64], alpha: f64) -> (f64, f64) {
    assert!(alpha > 0.0, "soft value: α = {alpha} must be > 0");
    let m = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !m.is_finite() {
        return (m, 0.0);
    }
    (
        m,
        q.iter().map(|&x| ((x - m) / alpha).exp()).sum::<f64>().ln(),
    )
}

/// V = α log Σ_a exp(q_a/α), numerically stable (shifted by max q) for α > 0. Entries of −∞
/// (masked actions) drop out; at least one entry must be finite.
pub fn soft_value(q: &[f64], alpha: f64) -> f64 {
    let (m, log_sum) = shifted_log_sum(q, alpha);
    m + alpha * log_sum
}

/// The Boltzmann policy π_a = exp((q_a − V)/α) written into `probs` (sums to 1); returns
/// V = [`soft_value`]. Panics when the lengths differ.
pub fn soft_policy(q: &[f64], alpha: f64, probs: &mut [f64]) -> f64 {
    assert_eq!(
        q.len(),
        probs.len(),
        "soft policy: q and probs differ in length"
    );
    let (m, log_sum) = shifted_log_sum(q, alpha);
    // (q − V)/α = (q − max q)/α − log Σ exp((q − max q)/α).
    for (p, &x) in probs.iter_mut().zip(q) {
        *p = ((x - m) / alpha - log_sum).exp();
    }
    m + alpha * log_sum
}

/// softplus(x) = log(1 + eˣ), stable for any x.
pub fn softplus(x: f64) -> f64 {
    x.max(0.0) + (-x.abs()).exp().ln_1p()
}

/// log(1 − tanh² u) = log |d tanh u / du|, as 2 (log 2 − u − softplus(−2u)): finite for
/// every finite u.
pub fn log_tanh_jacobian(u: f64) -> f64 {
    2.0 * (std::f64::consts::LN_2 - u - softplus(-2.0 * u))
}

/// log π(tanh u) of one dimension of the squashed Gaussian with mean `mu` and log standard
/// deviation `log_std` of its pre-tanh u: log N(u; μ, σ) − log(1 − tanh² u).
pub fn squashed_log_prob(u: f64, mu: f64, log_std: f64) -> f64 {
    let z = (u - mu) / log_std.exp();
    -0.5 * z * z - log_std - 0.5 * LN_2PI - log_tanh_jacobian(u)
}

/// The partial derivatives of [`squashed_log_prob`], each with the other two arguments held:
/// (∂/∂u, ∂/∂μ, ∂/∂log σ) = (−(u − μ)/σ² + 2 tanh u, (u − μ)/σ², ((u − μ)/σ)² − 1).
pub fn squashed_log_prob_grad(u: f64, mu: f64, log_std: f64) -> (f64, f64, f64) {
    let sigma = log_std.exp();
    let z = (u - mu) / sigma;
    (-z / sigma + 2.0 * u.tanh(), z / sigma, z * z - 1.0)
}

/// One dimension of a reparameterised draw from the squashed Gaussian, with the derivatives
/// of the action and its log-probability through u = μ + σ ε (ε held): what SAC's actor loss
/// α log π(a|s) − Q(s, a) back-propagates into μ and log σ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SquashedSample {
    /// The pre-tanh value u = μ + σ ε.
    pub u: f64,
    /// The action a = tanh u ∈ (−1, 1).
    pub action: f64,
    /// log π(a) ([`squashed_log_prob`]).
    pub log_prob: f64,
    /// d log π / dμ = 2 tanh u (the Gaussian's terms cancel along the reparameterisation).
    pub dlogp_dmu: f64,
    /// d log π / d log σ = 2 tanh(u) σ ε − 1.
    pub dlogp_dlog_std: f64,
    /// da/dμ = 1 − tanh² u.
    pub da_dmu: f64,
    /// da/d log σ = (1 − tanh² u) σ ε.
    pub da_dlog_std: f64,
}

/// The reparameterised draw a = tanh(μ + σ ε) for a standard normal `eps` (one dimension).
pub fn squashed_sample(mu: f64, log_std: f64, eps: f64) -> SquashedSample {
    let sigma = log_std.exp();
    let u = mu + sigma * eps;
    let a = u.tanh();
    let log_jac = log_tanh_jacobian(u);
    // 1 − tanh² u from its logarithm: no cancellation where a is near ±1.
    let jac = log_jac.exp();
    SquashedSample {
        u,
        action: a,
        log_prob: -0.5 * eps * eps - log_std - 0.5 * LN_2PI - log_jac,
        dlogp_dmu: 2.0 * a,
        dlogp_dlog_std: 2.0 * a * sigma * eps - 1.0,
        da_dmu: jac,
        da_dlog_std: jac * sigma * eps,
    }
}

/// The affine map between the squashed actions' (−1, 1)ᵈ and a finite action box:
/// x = low + (a + 1)(high − low)/2, so log π(x) = log π(a) − [`Bounds::log_det`].
#[derive(Clone, Debug, PartialEq)]
pub struct Bounds {
    low: Vec<f64>,
    high: Vec<f64>,
    log_det: f64,
}

impl Bounds {
    /// The box [low, high]. Err(`Invalid`) naming the first dimension whose bounds are not
    /// finite or not increasing, or when the lengths differ.
    pub fn new(low: &[f64], high: &[f64]) -> Result<Self> {
        if low.len() != high.len() {
            return Err(Error::invalid(format!(
                "action bounds: {} lower and {} upper bounds",
                low.len(),
                high.len()
            )));
        }
        for (j, (&l, &h)) in low.iter().zip(high).enumerate() {
            if !(l.is_finite() && h.is_finite() && l < h) {
                return Err(Error::invalid(format!(
                    "action bounds: dimension {j} is [{l}, {h}]; a squashed policy needs \
                     finite bounds with low < high"
                )));
            }
        }
        let log_det = low
            .iter()
            .zip(high)
            .map(|(l, h)| ((h - l) / 2.0).ln())
            .sum();
        Ok(Bounds {
            low: low.to_vec(),
            high: high.to_vec(),
            log_det,
        })
    }

    /// The bounds of a continuous action space (Err(`Invalid`) for a discrete one or an
    /// unbounded box).
    pub fn from_space(space: &ActionSpace) -> Result<Self> {
        match space {
            ActionSpace::Continuous { low, high } => Bounds::new(low, high),
            ActionSpace::Discrete(n) => Err(Error::invalid(format!(
                "action bounds: a squashed policy needs a box, not {n} discrete actions"
            ))),
        }
    }

    /// Dimensions.
    pub fn dim(&self) -> usize {
        self.low.len()
    }

    /// x = low + (a + 1)(high − low)/2 per dimension, into `out`.
    pub fn to_env(&self, a: &[f64], out: &mut [f64]) {
        assert!(
            a.len() == self.dim() && out.len() == self.dim(),
            "bounds: widths"
        );
        for j in 0..self.dim() {
            out[j] = self.low[j] + (a[j] + 1.0) * 0.5 * (self.high[j] - self.low[j]);
        }
    }

    /// The inverse: a = 2 (x − low)/(high − low) − 1 per dimension, into `out`.
    pub fn to_unit(&self, x: &[f64], out: &mut [f64]) {
        assert!(
            x.len() == self.dim() && out.len() == self.dim(),
            "bounds: widths"
        );
        for j in 0..self.dim() {
            out[j] = 2.0 * (x[j] - self.low[j]) / (self.high[j] - self.low[j]) - 1.0;
        }
    }

    /// log |det ∂x/∂a| = Σ_j log((high_j − low_j)/2). (CleanRL's SAC subtracts it from
    /// log π; SB3's does not, which only shifts the entropy by this constant.)
    pub fn log_det(&self) -> f64 {
        self.log_det
    }
}

/// SAC's target entropy H̄ = −|A| for `act_dim` action dimensions.
pub fn target_entropy(act_dim: usize) -> f64 {
    -(act_dim as f64)
}

/// The temperature loss J(log α) = mean_i[−α (log π_i + H̄)] with α = exp(log α), and
/// dJ/d log α (equal to J, J being linear in α). `log_probs` are log π(a_i|s_i) of fresh
/// actions (for a discrete policy, E_π[log π] per state); they are constants here, as the
/// policy's gradient does not flow into α. (SB3 minimises −log α · mean(log π + H̄) instead:
/// the same sign of gradient, scaled by 1/α.) Panics on an empty batch.
pub fn temperature_loss(log_alpha: f64, log_probs: &[f64], target_entropy: f64) -> (f64, f64) {
    assert!(!log_probs.is_empty(), "temperature loss: an empty batch");
    let gap = log_probs.iter().map(|lp| lp + target_entropy).sum::<f64>() / log_probs.len() as f64;
    let j = -log_alpha.exp() * gap;
    (j, j)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * (1.0 + b.abs())
    }

    /// Hand-solved: Q = (0, ln 3), α = 1 gives V = ln 4 and π = (¼, ¾); α = 2 with 2Q the
    /// same π and V = 2 ln 4. And on any Q the soft Bellman identity V = E_π[Q] + α H(π).
    #[test]
    fn soft_value_is_expected_q_plus_entropy() {
        let mut p = [0.0; 2];
        let v = soft_policy(&[0.0, 3f64.ln()], 1.0, &mut p);
        assert!(close(v, 4f64.ln(), 1e-15) && close(p[0], 0.25, 1e-15) && close(p[1], 0.75, 1e-15));
        let v = soft_policy(&[0.0, 2.0 * 3f64.ln()], 2.0, &mut p);
        assert!(close(v, 2.0 * 4f64.ln(), 1e-15) && close(p[1], 0.75, 1e-15));
        let q: Vec<f64> = (0..7).map(|k| (k as f64 * 1.3).sin() * 4.0).collect();
        let mut p = vec![0.0; 7];
        for alpha in [0.05, 0.7, 3.0] {
            let v = soft_policy(&q, alpha, &mut p);
            let eq: f64 = p.iter().zip(&q).map(|(p, q)| p * q).sum();
            let h: f64 = -p
                .iter()
                .filter(|&&p| p > 0.0)
                .map(|p| p * p.ln())
                .sum::<f64>();
            assert!(close(p.iter().sum(), 1.0, 1e-14));
            assert!(
                close(v, eq + alpha * h, 1e-12),
                "α {alpha}: {v} vs {}",
                eq + alpha * h
            );
        }
    }

    /// Where exp(Q/α) overflows (Q/α = 800, 1000, 10⁶) the value is still the closed form;
    /// α → 0 is max Q, α → ∞ is mean Q + α log |A|; −∞ entries drop out.
    #[test]
    fn soft_value_is_stable_at_large_q_over_alpha() {
        assert!(((800f64).exp()).is_infinite());
        assert_eq!(soft_value(&[800.0, 800.0], 1.0), 800.0 + 2f64.ln());
        let mut p = [0.0; 2];
        assert_eq!(soft_policy(&[1.0, 0.0], 1e-3, &mut p), 1.0);
        assert_eq!(p, [1.0, 0.0]);
        let v = soft_value(&[1e6, 1e6 - 1.0], 1e-6);
        assert_eq!(v, 1e6);
        let q = [1.0, 2.0, 3.0];
        let alpha = 1e6;
        // α log Σ e^{q/α} = α log 3 + mean q + var q/(2α) + O(α⁻²).
        let want = alpha * 3f64.ln() + 2.0 + (2.0 / 3.0) / (2.0 * alpha);
        assert!(close(soft_value(&q, alpha), want, 1e-12));
        let mut p = [0.0; 3];
        let v = soft_policy(&[f64::NEG_INFINITY, 1.0, 1.0], 0.5, &mut p);
        assert!(close(v, 1.0 + 0.5 * 2f64.ln(), 1e-15));
        assert!(p[0] == 0.0 && close(p[1], 0.5, 1e-15) && close(p[2], 0.5, 1e-15));
        assert_eq!(soft_value(&[f64::NEG_INFINITY; 2], 1.0), f64::NEG_INFINITY);
    }

    /// The stable form against log(1 − tanh² u) where that is accurate, against the closed
    /// form −2 log cosh u = 2 log 2 − 2|u| − 2 log(1 + e^{−2|u|}) where 1 − tanh² u rounds
    /// to 0, and even in u; softplus against log(1 + eˣ) and at ±800.
    #[test]
    fn the_tanh_jacobian_is_stable() {
        for k in -50..=50 {
            let u = k as f64 * 0.1;
            let naive = (1.0 - u.tanh().powi(2)).ln();
            assert!(close(log_tanh_jacobian(u), naive, 1e-10), "u {u}");
            assert!(close(log_tanh_jacobian(u), log_tanh_jacobian(-u), 1e-14));
        }
        for u in [25.0f64, -30.0, 400.0] {
            assert_eq!((1.0 - u.tanh().powi(2)).ln(), f64::NEG_INFINITY);
            let want =
                2.0 * std::f64::consts::LN_2 - 2.0 * u.abs() - 2.0 * (-2.0 * u.abs()).exp().ln_1p();
            assert!(close(log_tanh_jacobian(u), want, 1e-15), "u {u}");
        }
        for x in [-30.0, -1.0, 0.0, 0.5, 20.0] {
            assert!(close(softplus(x), f64::ln_1p(f64::exp(x)), 1e-15));
        }
        assert_eq!(softplus(800.0), 800.0);
        assert!(softplus(-800.0) >= 0.0 && softplus(-800.0) < 1e-300);
    }

    /// The partials of log π(tanh u) against central differences, on a grid of (u, μ, log σ).
    #[test]
    fn squashed_log_prob_partials_match_central_differences() {
        let h = 1e-5;
        for u in [-3.0, -0.7, 0.0, 0.4, 2.5] {
            for mu in [-1.0, 0.2, 1.5] {
                for s in [-1.5, 0.0, 0.7] {
                    let f = squashed_log_prob;
                    let (du, dmu, ds) = squashed_log_prob_grad(u, mu, s);
                    let fd_u = (f(u + h, mu, s) - f(u - h, mu, s)) / (2.0 * h);
                    let fd_mu = (f(u, mu + h, s) - f(u, mu - h, s)) / (2.0 * h);
                    let fd_s = (f(u, mu, s + h) - f(u, mu, s - h)) / (2.0 * h);
                    assert!(close(du, fd_u, 1e-6), "∂u at {u} {mu} {s}: {du} vs {fd_u}");
                    assert!(
                        close(dmu, fd_mu, 1e-6),
                        "∂μ at {u} {mu} {s}: {dmu} vs {fd_mu}"
                    );
                    assert!(
                        close(ds, fd_s, 1e-6),
                        "∂logσ at {u} {mu} {s}: {ds} vs {fd_s}"
                    );
                }
            }
        }
    }

    /// The reparameterised derivatives (ε held) against central differences of the draw, and
    /// the draw's log π against `squashed_log_prob` at its u.
    #[test]
    fn reparameterised_derivatives_match_central_differences() {
        let h = 1e-5;
        for (mu, s, eps) in [
            (0.3, -0.5, 1.2),
            (-1.1, 0.4, -0.3),
            (2.0, -2.0, 0.8),
            (0.0, 0.0, 0.0),
        ] {
            let d = squashed_sample(mu, s, eps);
            assert!(close(d.log_prob, squashed_log_prob(d.u, mu, s), 1e-13));
            assert_eq!(d.action, (mu + s.exp() * eps).tanh());
            let at = |mu: f64, s: f64| squashed_sample(mu, s, eps);
            let fd = |g: &dyn Fn(SquashedSample) -> f64, dm: f64, ds: f64| {
                (g(at(mu + dm, s + ds)) - g(at(mu - dm, s - ds))) / (2.0 * h)
            };
            let lp = |x: SquashedSample| x.log_prob;
            let a = |x: SquashedSample| x.action;
            assert!(close(d.dlogp_dmu, fd(&lp, h, 0.0), 1e-6), "{mu} {s} {eps}");
            assert!(
                close(d.dlogp_dlog_std, fd(&lp, 0.0, h), 1e-6),
                "{mu} {s} {eps}"
            );
            assert!(close(d.da_dmu, fd(&a, h, 0.0), 1e-6), "{mu} {s} {eps}");
            assert!(close(d.da_dlog_std, fd(&a, 0.0, h), 1e-6), "{mu} {s} {eps}");
        }
        // Saturated: the log-probability stays finite where tanh u rounds to 1.
        let d = squashed_sample(30.0, 0.0, 0.0);
        assert_eq!(d.action, 1.0);
        assert!(d.log_prob.is_finite() && d.da_dmu > 0.0);
    }

    /// The midpoint rule over a fine grid: exp(log π) integrates to 1 over (−1, 1), and with
    /// the bounds' log-det over [low, high]; without the tanh term it would not.
    #[test]
    fn the_squashed_density_integrates_to_one() {
        let n = 200_000;
        let quad = |f: &dyn Fn(f64) -> f64, lo: f64, hi: f64| {
            let w = (hi - lo) / n as f64;
            (0..n).map(|k| f(lo + (k as f64 + 0.5) * w)).sum::<f64>() * w
        };
        for (mu, s) in [(0.0, 0.0), (0.3, -0.5), (-1.2, -0.9), (0.8, -0.3)] {
            let p = |a: f64| squashed_log_prob(a.atanh(), mu, s).exp();
            let mass = quad(&p, -1.0, 1.0);
            assert!((mass - 1.0).abs() < 1e-8, "μ {mu} log σ {s}: {mass}");
            let wrong =
                |a: f64| (squashed_log_prob(a.atanh(), mu, s) + log_tanh_jacobian(a.atanh())).exp();
            assert!((quad(&wrong, -1.0, 1.0) - 1.0).abs() > 1e-2);
        }
        let b = Bounds::new(&[-2.0], &[3.0]).unwrap();
        let p = |x: f64| {
            let mut a = [0.0];
            b.to_unit(&[x], &mut a);
            (squashed_log_prob(a[0].atanh(), 0.3, -0.5) - b.log_det()).exp()
        };
        let mass = quad(&p, -2.0, 3.0);
        assert!((mass - 1.0).abs() < 1e-8, "{mass}");
    }

    #[test]
    fn bounds_map_the_unit_box_and_refuse_what_cannot_be_squashed() {
        let b = Bounds::new(&[-2.0, 0.0], &[3.0, 1.0]).unwrap();
        let mut x = [0.0; 2];
        b.to_env(&[-1.0, 1.0], &mut x);
        assert_eq!(x, [-2.0, 1.0]);
        b.to_env(&[0.0, 0.0], &mut x);
        assert_eq!(x, [0.5, 0.5]);
        let mut a = [0.0; 2];
        b.to_env(&[0.37, -0.81], &mut x);
        b.to_unit(&x, &mut a);
        assert!(close(a[0], 0.37, 1e-15) && close(a[1], -0.81, 1e-15));
        // Hand-solved: log(5/2) + log(1/2).
        assert!(close(b.log_det(), 2.5f64.ln() + 0.5f64.ln(), 1e-15));
        let msg = Bounds::new(&[-1.0, -1.0], &[1.0, f64::INFINITY])
            .unwrap_err()
            .to_string();
        assert!(msg.contains("dimension 1 is [-1, inf]"), "{msg}");
        assert!(
            Bounds::new(&[1.0], &[1.0])
                .unwrap_err()
                .to_string()
                .contains("dimension 0")
        );
        assert!(Bounds::new(&[0.0], &[1.0, 2.0]).is_err());
        assert!(Bounds::from_space(&ActionSpace::Discrete(4)).is_err());
        assert_eq!(
            Bounds::from_space(&ActionSpace::Continuous {
                low: vec![-2.0, 0.0],
                high: vec![3.0, 1.0]
            })
            .unwrap(),
            b
        );
    }

    /// J against its closed form and its derivative against central differences in log α;
    /// the gradient raises α while the entropy −mean log π is below the target, lowers it
    /// above.
    #[test]
    fn the_temperature_gradient_matches_and_points_the_right_way() {
        assert_eq!(target_entropy(6), -6.0);
        let lps = [-1.0, 0.5, -2.5];
        let h_bar = target_entropy(2);
        let la = 0.3f64;
        let (j, g) = temperature_loss(la, &lps, h_bar);
        let want = -la.exp() * ((-1.0 - 2.0) + (0.5 - 2.0) + (-2.5 - 2.0)) / 3.0;
        assert!(close(j, want, 1e-15));
        let eps = 1e-6;
        let fd = (temperature_loss(la + eps, &lps, h_bar).0
            - temperature_loss(la - eps, &lps, h_bar).0)
            / (2.0 * eps);
        assert!(close(g, fd, 1e-8), "{g} vs {fd}");
        // Entropy 0.5 < H̄ = 1: a descent step −g raises log α. Entropy 3 > 1: it lowers it.
        assert!(temperature_loss(0.0, &[-0.5], 1.0).1 < 0.0);
        assert!(temperature_loss(0.0, &[-3.0], 1.0).1 > 0.0);
    }
}
