//! The fused kernels under every soft planner and likelihood learner: one backward step (CSR
//! backup + log-sum-exp over actions + the policy) and one forward step (the occupancy
//! gather).
//!
//! Why blocks: a step walks the states in blocks of about [`BLOCK`] (s, a) entries. For each
//! block the backup writes Q, then the per-state shift, the exponentials, the sums and their
//! logarithms each run as one loop over the block, which stays in L1 and which the compiler
//! vectorises ([`exp_fast`], [`ln_fast`]): one exponential per (s, a) and one logarithm per
//! state, never a libm call per entry. Nothing is allocated per step. Large problems split
//! the states into chunks over rayon's threads; small ones run on one thread, because waking
//! the workers each step costs more than it saves.

use rayon::iter::Either;
use rayon::prelude::*;

use super::fast_math::{exp_fast, ln_fast};
use super::{FinalState, Method};
use crate::mdp::Transitions;

/// Defines `fn $name` that runs `$any` (an `#[inline(always)]` function with the same
/// arguments) compiled for the widest vector extension the CPU has: AVX-512, AVX2, or the
/// baseline. The numbers are the same bit for bit, because the kernels have no fused
/// multiply-adds: only the vector width changes (the exponentials run 2.4× faster with
/// AVX-512 than with AVX2, and AVX2 twice as fast as SSE2, on this project's machines).
macro_rules! multiversion {
    ($(#[$m:meta])* fn $name:ident($($arg:ident: $ty:ty),* $(,)?) => $any:ident) => {
        $(#[$m])*
        fn $name($($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f")]
                fn avx512($($arg: $ty),*) {
                    $any($($arg),*)
                }
                #[target_feature(enable = "avx2")]
                fn avx2($($arg: $ty),*) {
                    $any($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx512f") {
                    // SAFETY: the CPU has AVX-512F, checked just above.
                    return unsafe { avx512($($arg),*) };
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU has AVX2, checked just above.
                    return unsafe { avx2($($arg),*) };
                }
            }
            $any($($arg),*)
        }
    };
}

/// Below this much work (non-zeros plus 4 per (s, a) entry) a step runs on one thread. Two
/// threads measured faster from here: one MCE gradient on a 32×32 gridworld (3.3·10^4)
/// 1.2–1.7 ms against 1.9–2.2 ms, a 48×48 `irl plan` (7·10^4) 1 ms faster of 13. The plan
/// and the gradient run on rayon's workers as a whole, so each step's fork costs little.
const PAR_MIN_WORK: usize = 1 << 14;

/// States per rayon task: about four tasks per thread, within [256, 4096]. Each state's
/// numbers are computed alone, so the chunking never changes them.
fn chunk_states(n_states: usize) -> usize {
    n_states
        .div_ceil(4 * rayon::current_num_threads())
        .clamp(256, 4096)
}
/// (s, a) entries per block of the backward step.
const BLOCK: usize = 512;
/// Below this, Σ P exp(V' − max V') is recomputed exactly instead of taking its logarithm.
const Z_TINY: f64 = 1e-280;

/// The fixed inputs of a backward step: Q_t(s, a) = r(s) + γ Σ P V_{t+1} (causal) or
/// r(s) + log Σ P exp V_{t+1} (maxent), then V_t = log Σ_a w exp Q_t.
#[derive(Clone, Copy)]
pub(crate) struct Backup<'a> {
    pub p: &'a Transitions,
    pub method: Method,
    pub reward: &'a [f64],
    pub gamma: f64,
    /// log w(s, a) of a reference policy, S·A; `None`: counting measure.
    pub log_w: Option<&'a [f64]>,
    /// Whether the last step backs up the final state's reward.
    pub final_state: FinalState,
}

impl Backup<'_> {
    /// What step t of H backs up: V_{t+1}, or at the last step the final state's reward
    /// when it is rewarded (`None`: Q_{H−1} = r). `z` is scratch for maxent.
    pub fn next<'b>(
        &'b self,
        t: usize,
        h: usize,
        v_next: &'b [f64],
        z: &'b mut Vec<f64>,
    ) -> Option<Next<'b>> {
        match (t + 1 < h, self.final_state) {
            (true, _) => Some(Next::new(self.method, v_next, z)),
            (false, FinalState::Rewarded) => Some(Next::new(self.method, self.reward, z)),
            (false, FinalState::Unrewarded) => None,
        }
    }
}

/// V_{t+1} as the backup reads it; for maxent also Z' = exp(V' − c) with c = max V'.
#[derive(Clone, Copy)]
pub(crate) struct Next<'a> {
    v: &'a [f64],
    z: &'a [f64],
    c: f64,
}

impl<'a> Next<'a> {
    /// Prepare V_{t+1} for a backup; `z` (length S) is filled for maxent only.
    pub fn new(method: Method, v: &'a [f64], z: &'a mut Vec<f64>) -> Next<'a> {
        match method {
            Method::Causal => Next { v, z: &[], c: 0.0 },
            Method::MaxEnt => {
                let c = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                z.clear();
                z.extend(v.iter().map(|&x| exp_fast(x - c)));
                Next { v, z, c }
            }
        }
    }
}

/// States per block: as many rows of A as fit in [`BLOCK`] entries, at least one.
fn block_states(na: usize) -> usize {
    (BLOCK / na).max(1)
}

/// Run `body(first_state, chunk)` over `w` (A numbers per state): on this thread when `work`
/// is small, else over rayon's chunks of states.
fn for_state_chunks<F>(work: usize, na: usize, w: &mut [f64], body: F)
where
    F: Fn(usize, &mut [f64]) + Sync + Send,
{
    if work < PAR_MIN_WORK {
        body(0, w);
    } else {
        let c = chunk_states(w.len() / na);
        w.par_chunks_mut(c * na)
            .enumerate()
            .for_each(|(i, wc)| body(i * c, wc));
    }
}

/// Chunks of `x` for rayon, or `n` Nones when there is no `x`.
fn opt_chunks(
    x: Option<&mut [f64]>,
    size: usize,
    n: usize,
) -> impl IndexedParallelIterator<Item = Option<&mut [f64]>> {
    match x {
        Some(x) => Either::Left(x.par_chunks_mut(size).map(Some)),
        None => Either::Right((0..n).into_par_iter().map(|_| None)),
    }
}

/// One backward step over all states: V_t into `v` (S), and Q_t, π_t into `q`, `pi` (S·A,
/// row-major [s, a]) when given. `next` is `None` at the last step (Q_{H−1} = r).
pub(crate) fn backward_step(
    b: &Backup,
    next: Option<Next>,
    q: Option<&mut [f64]>,
    v: &mut [f64],
    pi: Option<&mut [f64]>,
) {
    let na = b.p.n_actions();
    if b.p.nnz() + 4 * v.len() * na < PAR_MIN_WORK {
        backward_chunk(b, next, 0, q, v, pi);
        return;
    }
    let c = chunk_states(v.len());
    let n_chunks = v.len().div_ceil(c);
    v.par_chunks_mut(c)
        .zip(opt_chunks(q, c * na, n_chunks))
        .zip(opt_chunks(pi, c * na, n_chunks))
        .enumerate()
        .for_each(|(i, ((vc, qc), pc))| backward_chunk(b, next, i * c, qc, vc, pc));
}

multiversion! {
    /// [`backward_step`] for the states `s0 .. s0 + v.len()`.
    fn backward_chunk(
        b: &Backup,
        next: Option<Next>,
        s0: usize,
        q: Option<&mut [f64]>,
        v: &mut [f64],
        pi: Option<&mut [f64]>,
    ) => backward_chunk_any
}

#[inline(always)]
fn backward_chunk_any(
    b: &Backup,
    next: Option<Next>,
    s0: usize,
    mut q: Option<&mut [f64]>,
    v: &mut [f64],
    mut pi: Option<&mut [f64]>,
) {
    let na = b.p.n_actions();
    let per = block_states(na);
    let mut stack = [0.0; BLOCK];
    let mut heap = Vec::new();
    let tmp: &mut [f64] = if per * na <= BLOCK {
        &mut stack
    } else {
        heap.resize(per * na, 0.0);
        &mut heap
    };
    for (i, vb) in v.chunks_mut(per).enumerate() {
        let (sb, lo) = (s0 + i * per, i * per * na);
        let hi = lo + vb.len() * na;
        let x: &mut [f64] = match pi.as_deref_mut() {
            Some(p) => &mut p[lo..hi],
            None => &mut tmp[..hi - lo],
        };
        q_block(b, next, sb, x);
        if let Some(q) = q.as_deref_mut() {
            q[lo..hi].copy_from_slice(x);
        }
        let lw = b.log_w.map(|w| &w[sb * na..sb * na + x.len()]);
        softmax_block(x, vb, lw, na);
    }
}

/// Q(s, a) for the states `s0 ..` of one block into `out` (A per state).
#[inline(always)]
fn q_block(b: &Backup, next: Option<Next>, s0: usize, out: &mut [f64]) {
    let na = b.p.n_actions();
    let reward = &b.reward[s0..s0 + out.len() / na];
    let Some(nx) = next else {
        for (qs, &r) in out.chunks_exact_mut(na).zip(reward) {
            qs.fill(r);
        }
        return;
    };
    let (rs, succ, prob) = b.p.csr();
    let rows = &rs[s0 * na..=s0 * na + out.len()];
    // Σ_{s'} P(s' | s, a) x(s') row by row, x = V' (causal) or Z' (maxent).
    let x = match b.method {
        Method::Causal => nx.v,
        Method::MaxEnt => nx.z,
    };
    assert_eq!(x.len(), b.p.n_states(), "V_{{t+1}} has one entry per state");
    for (o, w) in out.iter_mut().zip(rows.windows(2)) {
        *o = row_dot(&succ[w[0]..w[1]], &prob[w[0]..w[1]], x);
    }
    match b.method {
        Method::Causal => {
            for (qs, &r) in out.chunks_exact_mut(na).zip(reward) {
                qs.iter_mut().for_each(|q| *q = r + b.gamma * *q);
            }
        }
        Method::MaxEnt => {
            let underflow = out.iter().any(|&e| e <= Z_TINY);
            for (qs, &r) in out.chunks_exact_mut(na).zip(reward) {
                let base = r + nx.c;
                qs.iter_mut()
                    .for_each(|q| *q = base + ln_fast(q.max(f64::MIN_POSITIVE)));
            }
            if underflow {
                // Z' underflowed on every successor of some row: exact log Σ P exp V' there.
                for (k, (o, w)) in out.iter_mut().zip(rows.windows(2)).enumerate() {
                    let (succ, prob) = (&succ[w[0]..w[1]], &prob[w[0]..w[1]]);
                    let e = succ
                        .iter()
                        .zip(prob)
                        .fold(0.0, |acc, (&j, &p)| acc + p * nx.z[j as usize]);
                    if e <= Z_TINY {
                        let vs = || succ.iter().map(|&j| nx.v[j as usize]);
                        let m = vs().fold(f64::NEG_INFINITY, f64::max);
                        let sum: f64 = vs().zip(prob).map(|(v, &p)| p * (v - m).exp()).sum();
                        *o = reward[k / na] + m + sum.ln();
                    }
                }
            }
        }
    }
}

/// Σ_k p_k x(j_k) over one CSR row. The caller checks once per step that `x` has an entry
/// per state; the indices are below the state count by [`Transitions`]' invariant.
#[inline(always)]
fn row_dot(succ: &[u32], prob: &[f64], x: &[f64]) -> f64 {
    let mut acc = 0.0;
    for (&j, &p) in succ.iter().zip(prob) {
        debug_assert!((j as usize) < x.len());
        // SAFETY: j < n_states (checked when the transitions were built) = x.len() (asserted
        // by the caller).
        acc += p * unsafe { *x.get_unchecked(j as usize) };
    }
    acc
}

/// Rows of A numbers, in place: x ← w exp(x − m) / Σ w exp(x − m) (m the row's maximum of
/// x + log w), and v ← log Σ w exp x. The policy is normalised directly rather than as
/// exp(Q − V), so that each row sums to 1 to rounding even when |Q| is huge.
#[inline(always)]
fn softmax_block(x: &mut [f64], v: &mut [f64], log_w: Option<&[f64]>, na: usize) {
    if let Some(lw) = log_w {
        x.iter_mut().zip(lw).for_each(|(a, &l)| *a += l);
    }
    for (xs, vs) in x.chunks_exact_mut(na).zip(v.iter_mut()) {
        // (a plain comparison: the inputs are finite or −∞, never NaN, and f64::max's NaN
        // handling costs two more instructions per entry)
        let m = xs
            .iter()
            .fold(f64::NEG_INFINITY, |m, &a| if a > m { a } else { m });
        *vs = m;
        xs.iter_mut().for_each(|a| *a -= m);
    }
    x.iter_mut().for_each(|a| *a = exp_fast(*a));
    // Each sum is in [1, A] (its largest term is exp 0), where ln_fast is exact to rounding;
    // a block has at most BLOCK states.
    let mut sums = [0.0; BLOCK];
    let sums = &mut sums[..v.len()];
    for (z, xs) in sums.iter_mut().zip(x.chunks_exact(na)) {
        *z = xs.iter().sum();
    }
    for (vs, &z) in v.iter_mut().zip(sums.iter()) {
        *vs += ln_fast(z);
    }
    for (xs, &z) in x.chunks_exact_mut(na).zip(sums.iter()) {
        let k = 1.0 / z;
        xs.iter_mut().for_each(|a| *a *= k);
    }
}

/// w(s, a) = D_t(s) π_t(a | s) with π_t recomputed from V_{t+1} (nothing per step kept): the
/// forward pass of the lean planner. Blocks where D_t is zero cost nothing.
pub(crate) fn occupancy_weights(b: &Backup, next: Option<Next>, d_t: &[f64], w: &mut [f64]) {
    let work = b.p.nnz() + 4 * w.len();
    for_state_chunks(work, b.p.n_actions(), w, |s0, wc| {
        occupancy_chunk(b, next, d_t, s0, wc)
    });
}

multiversion! {
    /// [`occupancy_weights`] for the states from `s0`.
    fn occupancy_chunk(b: &Backup, next: Option<Next>, d_t: &[f64], s0: usize, w: &mut [f64])
        => occupancy_chunk_any
}

#[inline(always)]
fn occupancy_chunk_any(b: &Backup, next: Option<Next>, d_t: &[f64], s0: usize, w: &mut [f64]) {
    let na = b.p.n_actions();
    let per = block_states(na);
    let mut v_tmp = [0.0; BLOCK];
    for (i, wb) in w.chunks_mut(per * na).enumerate() {
        let sb = s0 + i * per;
        let d = &d_t[sb..sb + wb.len() / na];
        if d.iter().all(|&x| x == 0.0) {
            wb.fill(0.0);
            continue;
        }
        q_block(b, next, sb, wb);
        let lw = b.log_w.map(|l| &l[sb * na..sb * na + wb.len()]);
        softmax_block(wb, &mut v_tmp[..d.len()], lw, na);
        for (ws, &ds) in wb.chunks_exact_mut(na).zip(d) {
            ws.iter_mut().for_each(|x| *x *= ds);
        }
    }
}

/// w(s, a) = d(s) π(a | s) for all states.
pub(crate) fn weight_by_state(d: &[f64], pi: &[f64], na: usize, w: &mut [f64]) {
    let body = |s0: usize, wc: &mut [f64]| {
        let rows = wc.chunks_exact_mut(na).zip(pi[s0 * na..].chunks_exact(na));
        for ((ws, ps), &ds) in rows.zip(&d[s0..]) {
            ws.iter_mut().zip(ps).for_each(|(x, &p)| *x = ds * p);
        }
    };
    for_state_chunks(w.len(), na, w, body);
}

/// One forward step from the weights w(s, a) = D_t(s) π_t(a | s):
/// d_next(s') = Σ_{s, a} w(s, a) P(s' | s, a), and `acc += coef · d_next` when given. It
/// gathers over the transpose ([`Transitions::incoming`], built once): measured faster than
/// pushing along the rows, whose adds to a shared successor wait on each other.
pub(crate) fn propagate(
    p: &Transitions,
    w: &[f64],
    d_next: &mut [f64],
    acc: Option<&mut [f64]>,
    coef: f64,
) {
    assert_eq!(w.len(), p.n_states() * p.n_actions(), "w has S·A entries");
    assert_eq!(d_next.len(), p.n_states(), "d_next has S entries");
    let inc = p.incoming();
    let fill = |s0: usize, dc: &mut [f64], ac: Option<&mut [f64]>| {
        let starts = &inc.start[s0..=s0 + dc.len()];
        for (x, se) in dc.iter_mut().zip(starts.windows(2)) {
            // (inc.row < S·A = w.len(), asserted above)
            *x = row_dot(&inc.row[se[0]..se[1]], &inc.prob[se[0]..se[1]], w);
        }
        if let Some(ac) = ac {
            ac.iter_mut()
                .zip(dc.iter())
                .for_each(|(c, &x)| *c += coef * x);
        }
    };
    if p.nnz() + d_next.len() < PAR_MIN_WORK {
        fill(0, d_next, acc);
        return;
    }
    let c = chunk_states(d_next.len());
    let n_chunks = d_next.len().div_ceil(c);
    d_next
        .par_chunks_mut(c)
        .zip(opt_chunks(acc, c, n_chunks))
        .enumerate()
        .for_each(|(i, (dc, ac))| fill(i * c, dc, ac));
}

/// [`softmax_block`] over all states of `x` (rows of A), the values discarded.
pub(crate) fn softmax_rows(x: &mut [f64], log_w: Option<&[f64]>, na: usize) {
    let per = block_states(na);
    let mut v = [0.0; BLOCK];
    for (i, xb) in x.chunks_mut(per * na).enumerate() {
        let lw = log_w.map(|l| &l[i * per * na..i * per * na + xb.len()]);
        softmax_block(xb, &mut v[..xb.len() / na], lw, na);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::log_sum_exp;
    use rand::{RngExt, SeedableRng};

    /// A random MDP with `k` successors per row.
    fn random(n: usize, na: usize, k: usize, seed: u64) -> Transitions {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        Transitions::from_rows(n, na, |_, _, out| {
            let w: Vec<f64> = (0..k).map(|_| rng.random_range(0.1..1.0)).collect();
            let z: f64 = w.iter().sum();
            for x in w {
                out.push((rng.random_range(0..n) as u32, x / z));
            }
        })
        .unwrap()
    }

    /// The textbook backup, one state and action at a time with libm.
    fn reference(b: &Backup, v_next: Option<&[f64]>) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (n, na) = (b.p.n_states(), b.p.n_actions());
        let (mut q, mut v, mut pi) = (vec![0.0; n * na], vec![0.0; n], vec![0.0; n * na]);
        for s in 0..n {
            for a in 0..na {
                let (succ, prob) = b.p.row(s, a);
                q[s * na + a] = b.reward[s]
                    + match (v_next, b.method) {
                        (None, _) => 0.0,
                        (Some(vn), Method::Causal) => {
                            b.gamma
                                * succ
                                    .iter()
                                    .zip(prob)
                                    .map(|(&j, &p)| p * vn[j as usize])
                                    .sum::<f64>()
                        }
                        (Some(vn), Method::MaxEnt) => {
                            let xs: Vec<f64> = succ
                                .iter()
                                .zip(prob)
                                .map(|(&j, &p)| p.ln() + vn[j as usize])
                                .collect();
                            log_sum_exp(&xs)
                        }
                    };
            }
            let xs: Vec<f64> = (0..na)
                .map(|a| q[s * na + a] + b.log_w.map_or(0.0, |w| w[s * na + a]))
                .collect();
            v[s] = log_sum_exp(&xs);
            for a in 0..na {
                pi[s * na + a] = (xs[a] - v[s]).exp();
            }
        }
        (q, v, pi)
    }

    fn check(n: usize, na: usize, method: Method, weights: bool, spread: f64) {
        let p = random(n, na, 3, n as u64 + na as u64);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let reward: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let v_next: Vec<f64> = (0..n).map(|_| rng.random_range(-spread..spread)).collect();
        let log_w: Vec<f64> = (0..n * na)
            .map(|i| {
                if i % 3 == 1 {
                    f64::NEG_INFINITY
                } else {
                    rng.random_range(-2.0..0.0)
                }
            })
            .collect();
        let b = Backup {
            p: &p,
            method,
            reward: &reward,
            gamma: 0.9,
            log_w: weights.then_some(&log_w[..]),
            final_state: FinalState::Unrewarded,
        };
        for vn in [None, Some(&v_next[..])] {
            let (q0, v0, pi0) = reference(&b, vn);
            let (mut q, mut v, mut pi) = (vec![0.0; n * na], vec![0.0; n], vec![0.0; n * na]);
            let mut z = Vec::new();
            let next = vn.map(|x| Next::new(method, x, &mut z));
            backward_step(&b, next, Some(&mut q), &mut v, Some(&mut pi));
            let close = |a: &[f64], b: &[f64], what: &str| {
                for (i, (x, y)) in a.iter().zip(b).enumerate() {
                    let tol = 1e-12 * y.abs().max(1.0);
                    assert!(
                        (x - y).abs() <= tol,
                        "{what}[{i}] {x} vs {y} ({method:?}, A = {na})"
                    );
                }
            };
            close(&q, &q0, "Q");
            close(&v, &v0, "V");
            close(&pi, &pi0, "pi");
            // Without π or Q asked, the same V.
            let mut v2 = vec![0.0; n];
            let next = vn.map(|x| Next::new(method, x, &mut z));
            backward_step(&b, next, None, &mut v2, None);
            assert_eq!(v, v2);
            // The vectorised (AVX-512 or AVX2) and the portable code give the same bits.
            let (mut v3, mut pi3) = (vec![0.0; n], vec![0.0; n * na]);
            let next = vn.map(|x| Next::new(method, x, &mut z));
            backward_chunk_any(&b, next, 0, None, &mut v3, Some(&mut pi3));
            assert_eq!(v, v3);
            assert_eq!(pi, pi3);
        }
    }

    #[test]
    fn backward_step_matches_the_textbook_backup() {
        for method in [Method::Causal, Method::MaxEnt] {
            for weights in [false, true] {
                // blocks that do not divide S, and one action row wider than a block
                check(301, 4, method, weights, 3.0);
                check(37, 5, method, weights, 3.0);
                check(5, 700, method, weights, 3.0);
            }
        }
    }

    #[test]
    fn maxent_backup_survives_underflow_of_z() {
        // V' spread over ±2000: exp(V' − max V') underflows on most successors, so the
        // exact fallback runs on those rows.
        check(200, 3, Method::MaxEnt, false, 2000.0);
        check(200, 3, Method::MaxEnt, true, 2000.0);
    }

    #[test]
    fn propagate_pushes_the_mass_along_the_rows() {
        // large enough for the parallel chunks
        let (n, na) = (30_000, 3);
        let p = random(n, na, 4, 11);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let w: Vec<f64> = (0..n * na)
            .map(|i| {
                if i % 7 == 0 {
                    0.0
                } else {
                    rng.random_range(0.0..1.0)
                }
            })
            .collect();
        let mut want = vec![0.0; n];
        for s in 0..n {
            for a in 0..na {
                let (succ, prob) = p.row(s, a);
                for (&j, &pr) in succ.iter().zip(prob) {
                    want[j as usize] += w[s * na + a] * pr;
                }
            }
        }
        let mut got = vec![f64::NAN; n];
        let mut acc = vec![1.0; n];
        propagate(&p, &w, &mut got, Some(&mut acc), 0.5);
        for s in 0..n {
            assert!((got[s] - want[s]).abs() <= 1e-14 * want[s].max(1.0), "{s}");
            assert!(
                (acc[s] - 1.0 - 0.5 * want[s]).abs() <= 1e-14 * acc[s],
                "{s}"
            );
        }
    }

    #[test]
    fn occupancy_weights_are_d_times_pi() {
        let (n, na) = (301, 4);
        let p = random(n, na, 3, 3);
        let reward: Vec<f64> = (0..n).map(|s| (s % 7) as f64 * 0.3).collect();
        let v_next: Vec<f64> = (0..n).map(|s| (s % 11) as f64 * 0.2).collect();
        // zero occupancy on whole blocks and on single states
        let d: Vec<f64> = (0..n)
            .map(|s| {
                if s < 200 || s % 5 == 0 {
                    0.0
                } else {
                    1.0 / 81.0
                }
            })
            .collect();
        let b = Backup {
            p: &p,
            method: Method::Causal,
            reward: &reward,
            gamma: 1.0,
            log_w: None,
            final_state: FinalState::Unrewarded,
        };
        let (_, _, pi) = reference(&b, Some(&v_next));
        let mut w = vec![f64::NAN; n * na];
        let mut z = Vec::new();
        occupancy_weights(
            &b,
            Some(Next::new(Method::Causal, &v_next, &mut z)),
            &d,
            &mut w,
        );
        for i in 0..n * na {
            assert!((w[i] - d[i / na] * pi[i]).abs() < 1e-15, "{i}");
        }
    }
}
