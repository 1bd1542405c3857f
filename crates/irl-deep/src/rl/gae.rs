//! Generalised advantage estimation, GAE(λ) (Schulman et al. 2016), as one pure function over
//! a vectorised rollout laid out time-major (row t·n_envs + i is env i's step t).
//!
//!   δ_t = r_t + γ (1 − done_t) V(s_{t+1}) − V(s_t),   A_t = δ_t + γλ (1 − done_t) A_{t+1},
//!   R_t = A_t + V(s_t) (the value targets).
//!
//! The recursion stops at every episode end (`done` = terminated or truncated). What follows
//! an end is the caller's, folded into r_t beforehand: γ·V(final observation) at a time-limit
//! truncation, γ·V(s_a) at a termination into an absorbing state, nothing at a true one
//! (`rl::rollout::Collector::collect`), so termination and truncation stay apart as in
//! Gymnasium.

/// GAE(λ) (Schulman et al. 2016) on a time-major batch: δ_t = r_t + γ V(s_{t+1}) (1 − done_t)
/// − V(s_t), A_t = δ_t + γλ (1 − done_t) A_{t+1}; returns R_t = A_t + V(s_t). `last_values`
/// are V of the observations after the last step. Writes `adv` and `ret`.
#[allow(clippy::too_many_arguments)]
pub fn gae(
    rewards: &[f64],
    values: &[f64],
    dones: &[bool],
    last_values: &[f64],
    gamma: f64,
    lambda: f64,
    adv: &mut [f64],
    ret: &mut [f64],
) {
    let n_envs = last_values.len();
    let n = rewards.len();
    assert!(
        n_envs > 0 && n.is_multiple_of(n_envs),
        "gae: batch is not n_steps × n_envs"
    );
    let t_max = n / n_envs;
    for (i, &last) in last_values.iter().enumerate() {
        let mut next_adv = 0.0;
        let mut next_v = last;
        for t in (0..t_max).rev() {
            let k = t * n_envs + i;
            let cont = if dones[k] { 0.0 } else { 1.0 };
            let delta = rewards[k] + gamma * next_v * cont - values[k];
            next_adv = delta + gamma * lambda * cont * next_adv;
            adv[k] = next_adv;
            ret[k] = next_adv + values[k];
            next_v = values[k];
        }
    }
}

/// V(s_a) = Σ_{k≥0} γ^k r(s_a) = r(s_a) / (1 − γ): the value of staying in the absorbing state
/// for ever (γ < 1).
pub fn absorbing_value(r_abs: f64, gamma: f64) -> f64 {
    debug_assert!(gamma < 1.0, "absorbing states need γ < 1");
    r_abs / (1.0 - gamma)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// GAE against the definition A_t = Σ_l (γλ)^l δ_{t+l} within an episode.
    #[test]
    #[allow(clippy::needless_range_loop)]
    fn gae_matches_the_sum_of_discounted_deltas() {
        let n_envs = 2;
        let t_max = 6;
        let r: Vec<f64> = (0..12).map(|k| (k as f64 * 0.7).sin()).collect();
        let v: Vec<f64> = (0..12).map(|k| (k as f64 * 0.3).cos()).collect();
        let mut dones = vec![false; 12];
        dones[2 * n_envs] = true; // env 0 ends at t = 2
        dones[4 * n_envs + 1] = true; // env 1 ends at t = 4
        let last = [0.5, -0.25];
        let (g, l) = (0.9, 0.8);
        let mut adv = vec![0.0; 12];
        let mut ret = vec![0.0; 12];
        gae(&r, &v, &dones, &last, g, l, &mut adv, &mut ret);
        for i in 0..n_envs {
            for t in 0..t_max {
                let mut want = 0.0;
                let mut w = 1.0;
                for u in t..t_max {
                    let k = u * n_envs + i;
                    let next_v = if dones[k] {
                        0.0
                    } else if u + 1 < t_max {
                        v[k + n_envs]
                    } else {
                        last[i]
                    };
                    want += w * (r[k] + g * next_v - v[k]);
                    if dones[k] {
                        break;
                    }
                    w *= g * l;
                }
                let k = t * n_envs + i;
                assert!(
                    (adv[k] - want).abs() < 1e-12,
                    "env {i} t {t}: {} vs {want}",
                    adv[k]
                );
                assert!((ret[k] - adv[k] - v[k]).abs() < 1e-15);
            }
        }
        // λ = 1 and γ = 1 on env 0 before its end: the return is the sum of rewards to the end.
        gae(&r, &v, &dones, &last, 1.0, 1.0, &mut adv, &mut ret);
        let want: f64 = (0..=2).map(|u| r[u * n_envs]).sum();
        assert!((ret[0] - want).abs() < 1e-12);
    }
}
