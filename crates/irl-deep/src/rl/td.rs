//! Temporal-difference targets and target networks, the parts DQN, soft Q-learning, TD3 and
//! SAC share, as small pure functions.
//!
//!   y = r + γ^k (1 − terminated) V(s′),   θ′ ← τ θ + (1 − τ) θ′.
//!
//! Only a termination drops the bootstrap: a time-limit truncation ends the episode, not the
//! task, so its s′ is still valued (Pardo et al. 2018, "Time limits in RL") — which is why the
//! target takes `terminated` and nothing about truncation. What V(s′) is belongs to the
//! learner: max_a Q′(s′, a) for DQN, α·logsumexp(Q′/α) for soft Q ([`crate::rl::soft`]),
//! min(Q′₁, Q′₂)(s′, a′) − α log π(a′|s′) for SAC, with a′ smoothed for TD3.

/// The TD target y = r + discount · (1 − terminated) · V(s′) (discount γ, or γ^k for an
/// n-step return r = Σ_{j<k} γ^j r_j). A terminated step's target is r exactly, whatever
/// `v_next` is (also NaN or ±∞: it is never read); a truncated one is bootstrapped.
pub fn td_target(reward: f64, discount: f64, terminated: bool, v_next: f64) -> f64 {
    if terminated {
        reward
    } else {
        reward + discount * v_next
    }
}

/// Polyak averaging of a target network's parameters toward the online one's,
/// θ′ ← τ θ + (1 − τ) θ′ elementwise (τ ∈ [0, 1]; τ = 1 copies exactly, τ = 0 keeps θ′).
/// Panics when the lengths differ (two different networks: a programming error).
pub fn polyak(target: &mut [f64], online: &[f64], tau: f64) {
    assert_eq!(
        target.len(),
        online.len(),
        "polyak: target and online parameters differ in length"
    );
    debug_assert!(
        (0.0..=1.0).contains(&tau),
        "polyak: τ = {tau} is not in [0, 1]"
    );
    if tau == 1.0 {
        target.copy_from_slice(online);
        return;
    }
    for (t, &o) in target.iter_mut().zip(online) {
        *t += tau * (o - *t);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn td_target_bootstraps_unless_terminated() {
        // Hand-solved: 1 + 0.9 · 10 and 1 + 0.9³ · 10.
        assert_eq!(td_target(1.0, 0.9, false, 10.0), 10.0);
        assert!((td_target(1.0, 0.729, false, 10.0) - 8.29).abs() < 1e-12);
        assert_eq!(td_target(1.0, 0.9, true, 10.0), 1.0);
        // A terminal step's (meaningless) next value is not read.
        assert_eq!(td_target(-2.0, 0.99, true, f64::NAN), -2.0);
        assert_eq!(td_target(-2.0, 0.99, true, f64::INFINITY), -2.0);
    }

    /// k updates toward a fixed θ: θ′_k = θ + (1 − τ)^k (θ′₀ − θ), the closed form of the
    /// recursion.
    #[test]
    fn polyak_matches_the_closed_form() {
        let online = [1.0, -2.0, 0.5];
        let start = [0.0, 4.0, 0.5];
        let tau = 0.005;
        let mut target = start;
        for _ in 0..300 {
            polyak(&mut target, &online, tau);
        }
        let decay = (1.0 - tau).powi(300);
        for j in 0..3 {
            let want = online[j] + decay * (start[j] - online[j]);
            assert!(
                (target[j] - want).abs() < 1e-12,
                "{j}: {} vs {want}",
                target[j]
            );
        }
        let mut t = [f64::NAN, 3.0, 7.0];
        polyak(&mut t, &online, 1.0);
        assert_eq!(t, online);
        let mut t = start;
        polyak(&mut t, &online, 0.0);
        assert_eq!(t, start);
    }
}
