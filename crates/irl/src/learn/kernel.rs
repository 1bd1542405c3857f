//! The likelihood learners' inner loop: one finite-horizon soft backward pass that keeps π_t,
//! then one forward pass that accumulates the acting-state occupancy Σ_{t<H} γ^t D_t. It is
//! `plan::soft_plan` specialised to what a gradient needs (the tests compare the two),
//! because the gradient is evaluated hundreds of times per fit: the same fused kernels
//! (`plan::kernel`), buffers reused across calls, π kept so that the forward pass is a
//! gather, and all passes run by one team of threads (`plan::team`), which costs less than a
//! fork and a join per pass.

use crate::mdp::Transitions;
use crate::plan::kernel::{
    Backup, Next, PAR_MIN_WORK, backward_chunk, chunk_states, entry_start, forward_chunk,
    shifted_exp, weights_chunk,
};
use crate::plan::team::{At, Shared, run_passes};
use crate::plan::{FinalState, Method};

/// Reusable buffers of [`soft_gradient`].
#[derive(Default)]
pub struct Workspace {
    /// π_t, or with a fanout P^π_t, for every step
    pi: Vec<f64>,
    /// V_t in slot t mod 2
    v: Vec<f64>,
    /// maxent: Z' = exp(V_{t+1} − c), and each chunk's max of V_t in slot t mod 2
    z: Vec<f64>,
    chunk_max: Vec<f64>,
    /// the forward weights of step t in slot t mod 2
    w: Vec<f64>,
    d: Vec<f64>,
    coef: Vec<f64>,
}

/// One pass of the gradient over the states (see [`run_passes`]).
#[derive(Clone, Copy)]
enum Pass {
    /// maxent: Z' for the backup of step t
    Z(usize),
    /// the backup of step t: V_t and π_t (or P^π_t)
    Back(usize),
    /// the weights of D_0 π_0
    Weights,
    /// D_{t+1}, the occupancy sum and the weights of D_{t+1} π_{t+1}
    Forward(usize),
}

/// The causal or maxent soft policy of `reward` over horizon `h` (counting-measure weights,
/// as `plan`), then the occupancy of the rewarded states from `initial` into `occ`:
/// Σ_{t<H} γ^t D_t, or Σ_{t≤H} γ^t D_t when the final state is rewarded (V_H = r).
/// Returns V_0 · initial. `h` ≥ 1 (an MDP's horizon is validated so).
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
    assert!(h >= 1, "soft_gradient needs a horizon of at least one step");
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
    // Per step π_t (S·A), or with a fanout P^π_t (one per entry), which the forward pass
    // reads without summing the actions again.
    let m = b.fanout.map_or(n * na, |f| f.entries());
    let ent = |s: usize| entry_start(b.fanout, na, s);
    // one thread below PAR_MIN_WORK per pass, else chunks of states
    let c = if p.nnz() + 4 * n * na < PAR_MIN_WORK {
        n
    } else {
        chunk_states(n)
    };
    let n_chunks = n.div_ceil(c);
    let steps = match final_state {
        FinalState::Rewarded => h,
        FinalState::Unrewarded => h - 1,
    };
    ws.pi.resize(h * m, 0.0);
    ws.v.resize(2 * n, 0.0);
    ws.chunk_max.resize(2 * n_chunks, 0.0);
    ws.w.resize(2 * m, 0.0);
    ws.d.resize(n, 0.0);
    ws.coef.clear();
    ws.coef.extend((0..steps).scan(1.0, |c, _| {
        *c *= gamma;
        Some(*c)
    }));
    occ.copy_from_slice(initial);
    // The passes: backward from t = H − 1 (maxent: Z' before each backup that reads V'),
    // then the forward pass.
    let maxent = method == Method::MaxEnt;
    ws.z.resize(if maxent { n } else { 0 }, 0.0);
    let backed_up = |t: usize| t + 1 < h || final_state == FinalState::Rewarded;
    let mut passes = Vec::with_capacity(2 * h + 1 + steps);
    for t in (0..h).rev() {
        if maxent && backed_up(t) {
            passes.push(Pass::Z(t));
        }
        passes.push(Pass::Back(t));
    }
    passes.push(Pass::Weights);
    passes.extend((0..steps).map(Pass::Forward));
    // (maxent's c for the rewarded final state)
    let reward_max = match maxent {
        true => reward.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        false => 0.0,
    };
    {
        let (pi, v, z) = (
            Shared::new(&mut ws.pi),
            Shared::new(&mut ws.v),
            Shared::new(&mut ws.z),
        );
        let (chunk_max, w, d) = (
            Shared::new(&mut ws.chunk_max),
            Shared::new(&mut ws.w),
            Shared::new(&mut ws.d),
        );
        let acc = Shared::new(occ);
        let coef = &ws.coef;
        let slot = |t: usize| t % 2 * n..t % 2 * n + n;
        let maxima = |t: usize| t % 2 * n_chunks..t % 2 * n_chunks + n_chunks;
        // max V_t from the chunks' maxima (max is exact: the same c as one pass over V_t)
        let max_of = |at: At, t: usize| {
            // SAFETY: Back(t) wrote them in an earlier pass; Back(t − 2) writes them again.
            let m = unsafe { chunk_max.read(at, maxima(t)) };
            m.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        };
        // Each pass writes only its chunk's states (or entries) of one buffer slot, and reads
        // slots that no chunk of the pass writes: Back(t) writes V_t, its chunk's max (slots
        // t mod 2) and π_t, and reads V_{t+1}, its maxima (the other slots) and Z'; Z(t)
        // writes Z' and reads V_{t+1} and its maxima; Forward(t) writes D_{t+1}, the occupancy
        // and the weights of step t + 1 (slot t + 1 mod 2), and reads the weights of step t
        // and π_{t+1}. Checked builds verify every access below against that.
        run_passes(passes.len(), n_chunks, &|k, i| {
            let at = (k, i);
            let (lo, hi) = (i * c, (i * c + c).min(n));
            match passes[k] {
                Pass::Z(t) => {
                    let (src, max) = if t + 1 < h {
                        // SAFETY: V_{t+1}, written by Back(t + 1) before.
                        let v1 = unsafe { v.read(at, slot(t + 1)) };
                        (&v1[lo..hi], max_of(at, t + 1))
                    } else {
                        (&reward[lo..hi], reward_max)
                    };
                    // SAFETY: this chunk's states of Z'.
                    shifted_exp(src, max, unsafe { z.write(at, lo..hi) });
                }
                Pass::Back(t) => {
                    let next = backed_up(t).then(|| {
                        let src = if t + 1 < h {
                            // SAFETY: V_{t+1}, the other slot.
                            unsafe { v.read(at, slot(t + 1)) }
                        } else {
                            reward
                        };
                        let max = match (maxent, t + 1 < h) {
                            (false, _) => 0.0,
                            (true, true) => max_of(at, t + 1),
                            (true, false) => reward_max,
                        };
                        let zs = if maxent {
                            // SAFETY: Z', written by Z(t) before.
                            unsafe { z.read(at, 0..n) }
                        } else {
                            &[][..]
                        };
                        Next::with_z(src, zs, max)
                    });
                    // SAFETY: this chunk's states of V_t.
                    let v_t = unsafe { v.write(at, t % 2 * n + lo..t % 2 * n + hi) };
                    // SAFETY: the entries of π_t of this chunk's states.
                    let pol = unsafe { pi.write(at, t * m + ent(lo)..t * m + ent(hi)) };
                    let (pi_t, p_pi) = match b.fanout {
                        Some(_) => (None, Some(pol)),
                        None => (Some(pol), None),
                    };
                    backward_chunk(&b, next, lo, None, v_t, pi_t, p_pi);
                    if maxent {
                        let max = v_t.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                        let k = t % 2 * n_chunks + i;
                        // SAFETY: this chunk's own maximum.
                        let own = unsafe { chunk_max.write(at, k..k + 1) };
                        own[0] = max;
                    }
                }
                Pass::Weights => {
                    // SAFETY: π_0, written by Back(0) before; this chunk's entries of the
                    // weights.
                    let (pol, w0) = unsafe { (pi.read(at, 0..m), w.write(at, ent(lo)..ent(hi))) };
                    weights_chunk(na, b.fanout, lo, &initial[lo..hi], pol, w0);
                }
                Pass::Forward(t) => {
                    // SAFETY: the weights of step t, written by the pass before.
                    let w_t = unsafe { w.read(at, t % 2 * m..t % 2 * m + m) };
                    let then = (t + 1 < steps).then(|| {
                        let base = (t + 1) % 2 * m;
                        // SAFETY: π_{t+1}, written by Back(t + 1); this chunk's entries of
                        // the other slot of weights.
                        unsafe {
                            (
                                pi.read(at, (t + 1) * m..(t + 2) * m),
                                w.write(at, base + ent(lo)..base + ent(hi)),
                            )
                        }
                    });
                    let (pol, w_next) = then.unzip();
                    // SAFETY: this chunk's states of D_{t+1} and of the occupancy.
                    let (d_c, acc_c) = unsafe { (d.write(at, lo..hi), acc.write(at, lo..hi)) };
                    forward_chunk(p, b.fanout, lo, w_t, d_c, Some(acc_c), coef[t], pol, w_next);
                }
            }
        });
    }
    // V_0 is in slot 0
    ws.v[..n].iter().zip(initial).map(|(v, d)| v * d).sum()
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
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let big_random = Transitions::from_rows(3000, 3, |_, _, out| {
            for _ in 0..3 {
                out.push((rng.random_range(0..3000) as u32, 1.0 / 3.0));
            }
        })
        .unwrap();
        check_against_planner(&big_random);
        // actions that share their successors: the fanout kernels, for A = 4 and 5 (the
        // compiled-in sizes) and 3 (any A)
        // (40×40: several chunks per pass, run by a team of threads)
        for (side, na) in [(6, 4), (6, 5), (40, 4)] {
            let grid = gridworld_transitions(side, na, 0.3).unwrap();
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
                let run = || {
                    let mut occ = vec![0.0; n];
                    let (ws, fs) = (&mut Workspace::default(), final_state);
                    let v = soft_gradient(&p, method, &r, &init, h, gamma, fs, ws, &mut occ);
                    (v, occ)
                };
                let (got, occ) = run();
                assert!((got - v0).abs() < 1e-11, "{method:?}: {got} vs {v0}");
                // the same bits whatever the number of threads (and chunks of work)
                for threads in [1, 3] {
                    let pool = rayon::ThreadPoolBuilder::new()
                        .num_threads(threads)
                        .build()
                        .unwrap();
                    let (got2, occ2) = pool.install(run);
                    assert_eq!(got.to_bits(), got2.to_bits(), "{threads} threads");
                    assert_eq!(occ, occ2, "{threads} threads");
                }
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
