//! The likelihood learners' inner loop: one finite-horizon soft backward pass that keeps π_t,
//! then one forward pass that accumulates the acting-state occupancy Σ_{t<H} γ^t D_t. It is
//! `plan::soft_plan` specialised to what a gradient needs (the tests compare the two),
//! because the gradient is evaluated hundreds of times per fit: the same fused kernels
//! (`plan::kernel`), buffers reused across calls, π kept so that the forward pass is a
//! gather.

use crate::mdp::Transitions;
use crate::plan::kernel::{Backup, StepOut, backward_step, forward_step, forward_weights};
use crate::plan::{FinalState, Method};

/// Reusable buffers of [`soft_gradient`].
#[derive(Default)]
pub struct Workspace {
    pi: Vec<f64>,
    v: Vec<f64>,
    v_next: Vec<f64>,
    z: Vec<f64>,
    w: Vec<f64>,
    w_next: Vec<f64>,
    d_next: Vec<f64>,
}

/// The causal or maxent soft policy of `reward` over horizon `h` (counting-measure weights,
/// as `plan`), then the occupancy of the rewarded states from `initial` into `occ`:
/// Σ_{t<H} γ^t D_t, or Σ_{t≤H} γ^t D_t when the final state is rewarded (V_H = r).
/// Returns V_0 · initial.
#[allow(clippy::too_many_arguments)]
pub fn soft_gradient(
    p: &Transitions,
    method: Method,
    reward: &[f64],
    initial: &[f64],
    h: usize,
    gamma: f64,
    final_state: FinalState,
    ws: &mut Workspace,
    occ: &mut [f64],
) -> f64 {
    // On rayon's workers as a whole: each step's parallel chunks then need no hand-over from
    // the calling thread (which cost more than the second core saved at 32×32).
    let (value, ()) = rayon::join(
        || gradient(p, method, reward, initial, h, gamma, final_state, ws, occ),
        || {},
    );
    value
}

#[allow(clippy::too_many_arguments)]
fn gradient(
    p: &Transitions,
    method: Method,
    reward: &[f64],
    initial: &[f64],
    h: usize,
    gamma: f64,
    final_state: FinalState,
    ws: &mut Workspace,
    occ: &mut [f64],
) -> f64 {
    let (n, na) = (p.n_states(), p.n_actions());
    let b = Backup {
        p,
        method,
        reward,
        gamma,
        log_w: None,
        final_state,
        fanout: p.fanout(),
    };
    // per step the policy π_t (S·A), or with a fanout P^π_t (one per entry), which the
    // forward pass reads without summing the actions again
    let m = b.fanout.map_or(n * na, |f| f.entries());
    ws.pi.resize(h * m, 0.0);
    ws.v.resize(n, 0.0);
    ws.v_next.resize(n, 0.0);
    for t in (0..h).rev() {
        let pol = Some(&mut ws.pi[t * m..(t + 1) * m]);
        let out = match b.fanout {
            Some(_) => StepOut {
                p_pi: pol,
                ..StepOut::default()
            },
            None => StepOut {
                pi: pol,
                ..StepOut::default()
            },
        };
        let next = b.next(t, h, &ws.v_next, &mut ws.z);
        backward_step(&b, next, &mut ws.v, out);
        std::mem::swap(&mut ws.v, &mut ws.v_next);
    }
    // ws.v_next now holds V_0
    let value: f64 = ws.v_next.iter().zip(initial).map(|(v, d)| v * d).sum();
    // forward: D_{t+1}(s') = Σ_{s, a} D_t(s) π_t(a | s) P(s' | s, a), each step gathering
    // the weights of D_t π_t and weighting D_{t+1} by π_{t+1} for the next
    ws.w.resize(m, 0.0);
    ws.w_next.resize(m, 0.0);
    ws.d_next.resize(n, 0.0);
    occ.copy_from_slice(initial);
    let steps = match final_state {
        FinalState::Rewarded => h,
        FinalState::Unrewarded => h - 1,
    };
    let pi_at = |t: usize| t * m..(t + 1) * m;
    forward_weights(na, b.fanout, initial, &ws.pi[pi_at(0)], &mut ws.w);
    let mut coef = 1.0;
    for t in 0..steps {
        coef *= gamma;
        let then = (t + 1 < steps).then(|| (&ws.pi[pi_at(t + 1)], &mut ws.w_next[..]));
        forward_step(p, b.fanout, &ws.w, &mut ws.d_next, Some(occ), coef, then);
        std::mem::swap(&mut ws.w, &mut ws.w_next);
    }
    value
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{FinalState, Keys, PlanConfig, soft_plan};
    use crate::progress::NoProgress;
    use crate::worlds::gridworld::gridworld_transitions;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn matches_the_planner() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let random = Transitions::from_rows(40, 3, |_, _, out| {
            for _ in 0..3 {
                out.push((rng.random_range(0..40) as u32, 1.0 / 3.0));
            }
        })
        .unwrap();
        assert!(random.fanout().is_none());
        check_against_planner(&random);
        // actions that share their successors: the fanout kernels, for A = 4 and 5 (the
        // compiled-in sizes) and 3 (any A)
        for na in [4, 5] {
            let grid = gridworld_transitions(6, na, 0.3).unwrap();
            assert!(grid.fanout().is_some());
            check_against_planner(&grid);
        }
        let shared = Transitions::from_rows(40, 3, |s, a, out| {
            let w = [0.2 + 0.3 * a as f64, 0.5, 0.3 - 0.1 * a as f64];
            for (k, step) in [0, 1, 7].into_iter().enumerate() {
                out.push((((s + step) % 40) as u32, w[k] / (1.0 + 0.2 * a as f64)));
            }
        })
        .unwrap();
        assert!(shared.fanout().is_some());
        check_against_planner(&shared);
    }

    /// soft_gradient's value and occupancy against soft_plan's (which reads the CSR rows).
    fn check_against_planner(p: &Transitions) {
        let (n, h) = (p.n_states(), 7);
        let p = p.clone();
        let r: Vec<f64> = (0..n)
            .map(|i| ((i * 7919) % 13) as f64 * 0.7 - 3.0)
            .collect();
        let init: Vec<f64> = vec![1.0 / n as f64; n];
        for (method, gamma) in [
            (Method::Causal, 0.9),
            (Method::Causal, 1.0),
            (Method::MaxEnt, 1.0),
        ] {
            for final_state in [FinalState::Unrewarded, FinalState::Rewarded] {
                let cfg = PlanConfig {
                    method,
                    horizon: Some(h),
                    discount: gamma,
                    final_state,
                    keys: Keys {
                        v: true,
                        d: true,
                        dcum: true,
                        ..Keys::NONE
                    },
                    ..PlanConfig::default()
                };
                let plan = soft_plan(&p, &r, &init, &cfg, &NoProgress).unwrap();
                // the rewarded states' occupancy: all H + 1, or s_0 .. s_{H−1}
                let mut want = plan.dcum.unwrap();
                if final_state == FinalState::Unrewarded {
                    want.scaled_add(-gamma.powi(h as i32), &plan.d.unwrap().row(h));
                }
                let v0: f64 = plan
                    .v
                    .unwrap()
                    .row(0)
                    .iter()
                    .zip(&init)
                    .map(|(a, b)| a * b)
                    .sum();
                let mut ws = Workspace::default();
                let mut occ = vec![0.0; n];
                let got = soft_gradient(
                    &p,
                    method,
                    &r,
                    &init,
                    h,
                    gamma,
                    final_state,
                    &mut ws,
                    &mut occ,
                );
                assert!((got - v0).abs() < 1e-11, "{method:?}: {got} vs {v0}");
                for s in 0..n {
                    assert!(
                        (occ[s] - want[s]).abs() < 1e-12,
                        "{method:?} {final_state} state {s}: {} vs {}",
                        occ[s],
                        want[s]
                    );
                }
            }
        }
    }
}
