//! TRPO's step: the natural-gradient direction scaled to the trust region's edge, then a
//! backtracking line search that keeps the step only where the mean KL stays within
//! `max_kl` and the surrogate objective really improves (Schulman et al. 2015, §6 and app. C).

/// The scale β that puts the step β·s on the edge of the quadratic trust region
/// ½ (βs)ᵀ F (βs) = max_kl, given `s_f_s` = sᵀ F s. Zero when the curvature is not positive.
pub fn trust_region_scale(s_f_s: f64, max_kl: f64) -> f64 {
    if s_f_s > 0.0 && s_f_s.is_finite() {
        (2.0 * max_kl / s_f_s).sqrt()
    } else {
        0.0
    }
}

/// Settings of the backtracking search.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineSearch {
    /// The largest mean KL(π_old ‖ π_new) a step may reach.
    pub max_kl: f64,
    /// Each retry multiplies the step fraction by this (0 < shrink < 1).
    pub shrink: f64,
    /// Number of fractions tried: 1, shrink, shrink², …
    pub max_backtracks: usize,
    /// Accept only when the actual improvement is at least this fraction of the linear
    /// model's prediction (0 = any improvement).
    pub accept_ratio: f64,
}

impl Default for LineSearch {
    fn default() -> Self {
        LineSearch {
            max_kl: 0.01,
            shrink: 0.8,
            max_backtracks: 10,
            accept_ratio: 0.0,
        }
    }
}

/// What the search found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineSearchOutcome {
    /// The accepted fraction of the full step, or `None` when every trial failed (the caller
    /// then keeps the old parameters).
    pub fraction: Option<f64>,
    /// Improvement of the surrogate at the last trial evaluated.
    pub improvement: f64,
    /// Mean KL(π_old ‖ π_new) at the last trial evaluated.
    pub kl: f64,
    /// Trials evaluated.
    pub trials: usize,
}

/// Backtrack along a full step whose linear model predicts `expected_improvement`
/// (g·full_step > 0). `trial(fraction)` sets the parameters to θ + fraction·full_step and
/// returns (surrogate(θ') − surrogate(θ), mean KL(π_θ ‖ π_θ')).
pub fn backtracking_line_search(
    ls: &LineSearch,
    expected_improvement: f64,
    mut trial: impl FnMut(f64) -> (f64, f64),
) -> LineSearchOutcome {
    let mut frac = 1.0;
    let mut out = LineSearchOutcome {
        fraction: None,
        improvement: 0.0,
        kl: 0.0,
        trials: 0,
    };
    for _ in 0..ls.max_backtracks {
        let (imp, kl) = trial(frac);
        out.trials += 1;
        out.improvement = imp;
        out.kl = kl;
        let ratio_ok = ls.accept_ratio <= 0.0
            || (expected_improvement > 0.0
                && imp / (frac * expected_improvement) >= ls.accept_ratio);
        if kl.is_finite() && imp.is_finite() && kl <= ls.max_kl && imp > 0.0 && ratio_ok {
            out.fraction = Some(frac);
            return out;
        }
        frac *= ls.shrink;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_puts_quadratic_kl_on_the_boundary() {
        // F = diag(2, 8), s = (1, 1): sᵀFs = 10; ½ β² sᵀFs must equal max_kl.
        let b = trust_region_scale(10.0, 0.01);
        assert!((0.5 * b * b * 10.0 - 0.01).abs() < 1e-15);
        assert_eq!(trust_region_scale(0.0, 0.01), 0.0);
        assert_eq!(trust_region_scale(f64::NAN, 0.01), 0.0);
    }

    #[test]
    fn backtracks_until_kl_fits_and_objective_improves() {
        // Objective f(θ) = −(θ − 1)², θ₀ = 0, full step 4 (overshoots); "KL" = ½ (Δθ)².
        let ls = LineSearch {
            max_kl: 0.5,
            shrink: 0.5,
            max_backtracks: 10,
            accept_ratio: 0.0,
        };
        let f = |t: f64| -(t - 1.0) * (t - 1.0);
        let mut seen = vec![];
        let out = backtracking_line_search(&ls, 8.0, |frac| {
            seen.push(frac);
            let t = 4.0 * frac;
            (f(t) - f(0.0), 0.5 * t * t)
        });
        // frac 1: θ=4, kl 8 ✗; 0.5: θ=2, kl 2 ✗; 0.25: θ=1, kl 0.5 ✓ and improves by 1.
        assert_eq!(seen, vec![1.0, 0.5, 0.25]);
        assert_eq!(out.fraction, Some(0.25));
        assert!((out.improvement - 1.0).abs() < 1e-15);
        assert_eq!(out.trials, 3);
    }

    #[test]
    fn gives_up_when_nothing_improves() {
        let ls = LineSearch {
            max_backtracks: 4,
            ..LineSearch::default()
        };
        let out = backtracking_line_search(&ls, 1.0, |_| (-1.0, 0.0));
        assert_eq!(out.fraction, None);
        assert_eq!(out.trials, 4);
        // the acceptance ratio rejects a real but tiny improvement
        let ls = LineSearch {
            accept_ratio: 0.5,
            ..LineSearch::default()
        };
        let out = backtracking_line_search(&ls, 1.0, |frac| (0.1 * frac, 0.0));
        assert_eq!(out.fraction, None);
        let out = backtracking_line_search(&ls, 1.0, |frac| (0.6 * frac, 0.0));
        assert_eq!(out.fraction, Some(1.0));
    }
}
