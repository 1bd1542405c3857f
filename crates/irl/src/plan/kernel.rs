//! The fused kernels under every soft planner and likelihood learner: one backward step (CSR
//! or [`Fanout`] backup + log-sum-exp over actions + the policy) and one forward step (the
//! occupancy gather, and the next step's weights in the same pass).
//!
//! Why blocks: a step walks the states in blocks of about [`BLOCK`] (s, a) entries. For each
//! block the backup writes Q, then the per-state shift, the exponentials, the sums and their
//! logarithms each run as one loop over the block, which stays in L1 and which the compiler
//! vectorises ([`exp_fast`], [`ln_fast`]): one exponential per (s, a) and one logarithm per
//! state, never a libm call per entry. Nothing is allocated per step. Large problems split
//! the states into chunks over rayon's threads; small ones run on one thread, because waking
//! the workers each step costs more than it saves.

use super::fast_math::{exp_fast, ln_fast};
use super::{FinalState, Method};
use crate::mdp::{Fanout, Transitions};

/// Below this much work (non-zeros plus 4 per (s, a) entry) a step runs on one thread; from
/// here two threads are faster (docs/design/defaults.md). The plan and the gradient run on
/// rayon's workers as a whole, so each step's fork costs little.
pub(crate) const PAR_MIN_WORK: usize = 1 << 14;

/// States per rayon task: about four tasks per thread, within [256, 4096]. Each state's
/// numbers are computed alone, so the chunking never changes them.
pub(crate) fn chunk_states(n_states: usize) -> usize {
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
    /// P regrouped by state ([`Transitions::fanout`]): when given, the backup reads it
    /// instead of the CSR rows (the same sums in the same order, so the same numbers).
    pub fanout: Option<&'a Fanout>,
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
                z.resize(v.len(), 0.0);
                shifted_exp(v, c, z);
                Next { v, z, c }
            }
        }
    }
}

multiversion! {
    /// out = exp(x − c) (x ≤ c).
    pub(crate) fn shifted_exp(x: &[f64], c: f64, out: &mut [f64]) => shifted_exp_any
}

#[inline(always)]
fn shifted_exp_any(x: &[f64], c: f64, out: &mut [f64]) {
    for (y, &x) in out.iter_mut().zip(x) {
        *y = exp_fast(x - c);
    }
}

impl<'a> Next<'a> {
    /// V_{t+1} with Z' = exp(V' − c) already computed (maxent; `z` empty for causal).
    pub fn with_z(v: &'a [f64], z: &'a [f64], c: f64) -> Next<'a> {
        Next { v, z, c }
    }
}

/// States per block: as many rows of A as fit in [`BLOCK`] entries, at least one.
fn block_states(na: usize) -> usize {
    (BLOCK / na).max(1)
}

/// What one pass over the states writes, cut between its tasks by state: up to two arrays
/// with a number per state (`s`), two with A per state (`sa`), and one with a number per
/// entry (`e`: a fanout's (state, successor) entries, or A per state without a fanout).
#[derive(Default)]
struct Parts<'a> {
    s: [Option<&'a mut [f64]>; 2],
    sa: [Option<&'a mut [f64]>; 2],
    e: Option<&'a mut [f64]>,
}

impl<'a> Parts<'a> {
    /// The parts of the first `at` states, and of the rest; their entries start at `e_at`.
    fn split(self, at: usize, na: usize, e_at: usize) -> (Parts<'a>, Parts<'a>) {
        fn cut(x: Option<&mut [f64]>, at: usize) -> (Option<&mut [f64]>, Option<&mut [f64]>) {
            x.map(|x| x.split_at_mut(at)).unzip()
        }
        let [s0, s1] = self.s;
        let [sa0, sa1] = self.sa;
        let ((s0l, s0r), (s1l, s1r)) = (cut(s0, at), cut(s1, at));
        let ((a0l, a0r), (a1l, a1r)) = (cut(sa0, at * na), cut(sa1, at * na));
        let (el, er) = cut(self.e, e_at);
        (
            Parts {
                s: [s0l, s1l],
                sa: [a0l, a1l],
                e: el,
            },
            Parts {
                s: [s0r, s1r],
                sa: [a0r, a1r],
                e: er,
            },
        )
    }
}

/// Where the entries of state s start: in the fanout, or at s·A.
pub(crate) fn entry_start(fanout: Option<&Fanout>, na: usize, s: usize) -> usize {
    fanout.map_or(s * na, |f| f.start[s])
}

/// Run `body(s0, n, parts)` over chunks of the states `0 .. n`: on this thread when `work`
/// is below [`PAR_MIN_WORK`], else halving with `rayon::join` down to [`chunk_states`]. Each
/// state's numbers are computed alone, so the chunking never changes them.
fn for_states<F>(n: usize, work: usize, fanout: Option<&Fanout>, na: usize, parts: Parts, body: &F)
where
    F: Fn(usize, usize, Parts) + Sync,
{
    fn halve<F: Fn(usize, usize, Parts) + Sync>(
        s0: usize,
        n: usize,
        c: usize,
        fanout: Option<&Fanout>,
        na: usize,
        parts: Parts,
        body: &F,
    ) {
        if n <= c {
            return body(s0, n, parts);
        }
        let mid = n / 2;
        let e_at = entry_start(fanout, na, s0 + mid) - entry_start(fanout, na, s0);
        let (left, right) = parts.split(mid, na, e_at);
        rayon::join(
            || halve(s0, mid, c, fanout, na, left, body),
            || halve(s0 + mid, n - mid, c, fanout, na, right, body),
        );
    }
    if work < PAR_MIN_WORK {
        body(0, n, parts);
    } else {
        halve(0, n, chunk_states(n), fanout, na, parts, body);
    }
}

/// One backward step over all states: V_t into `v` (S), and when asked Q_t, π_t (S·A,
/// row-major [s, a]) and, with a fanout, the policy's state transitions
/// P^π_t(e) = Σ_a π_t(a | s) P_e(a) (one per entry). `next` is `None` at the last step
/// (Q_{H−1} = r).
pub(crate) fn backward_step(b: &Backup, next: Option<Next>, v: &mut [f64], out: StepOut) {
    let na = b.p.n_actions();
    let n = v.len();
    assert!(
        out.p_pi.is_none() || b.fanout.is_some(),
        "P^π needs a fanout"
    );
    let parts = Parts {
        s: [Some(v), None],
        sa: [out.q, out.pi],
        e: out.p_pi,
    };
    let work = b.p.nnz() + 4 * n * na;
    for_states(n, work, b.fanout, na, parts, &|s0, _, parts| {
        let ([Some(v), _], [q, pi]) = (parts.s, parts.sa) else {
            unreachable!("V is always given")
        };
        backward_chunk(b, next, s0, q, v, pi, parts.e)
    });
}

/// The optional outputs of [`backward_step`].
#[derive(Default)]
pub(crate) struct StepOut<'a> {
    pub q: Option<&'a mut [f64]>,
    pub pi: Option<&'a mut [f64]>,
    pub p_pi: Option<&'a mut [f64]>,
}

multiversion! {
    /// [`backward_step`] for the states `s0 .. s0 + v.len()`.
    pub(crate) fn backward_chunk(
        b: &Backup,
        next: Option<Next>,
        s0: usize,
        q: Option<&mut [f64]>,
        v: &mut [f64],
        pi: Option<&mut [f64]>,
        p_pi: Option<&mut [f64]>,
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
    mut p_pi: Option<&mut [f64]>,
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
        if let (Some(pp), Some(f)) = (p_pi.as_deref_mut(), b.fanout) {
            let base = f.start[s0];
            let out = &mut pp[f.start[sb] - base..f.start[sb + vb.len()] - base];
            match (na, f.width) {
                (4, Some(4)) => policy_transitions_fixed::<4, 4>(x, &f.prob[sb * 16..], out),
                (5, Some(5)) => policy_transitions_fixed::<5, 5>(x, &f.prob[sb * 25..], out),
                (4, _) => policy_transitions::<4>(f, sb, x, out),
                (5, _) => policy_transitions::<5>(f, sb, x, out),
                _ => policy_transitions_any(f, na, sb, x, out),
            }
        }
    }
}

/// P^π(e) = Σ_a π(a | s) P_e(a) for the entries of the states from `s0` (`pi`: A per state).
#[inline(always)]
fn policy_transitions<const N: usize>(f: &Fanout, s0: usize, pi: &[f64], out: &mut [f64]) {
    let base = f.start[s0];
    for (k, ps) in pi.chunks_exact(N).enumerate() {
        let (lo, hi) = (f.start[s0 + k], f.start[s0 + k + 1]);
        let ps: &[f64; N] = ps.try_into().expect("N actions");
        for (o, pr) in out[lo - base..hi - base]
            .iter_mut()
            .zip(f.prob[lo * N..hi * N].chunks_exact(N))
        {
            let mut m = 0.0;
            for a in 0..N {
                m += ps[a] * pr[a];
            }
            *o = m;
        }
    }
}

/// [`policy_transitions`] when every state has K entries (`prob` from the block's first
/// state): loops of known length, which the compiler vectorises across states.
#[inline(always)]
fn policy_transitions_fixed<const N: usize, const K: usize>(
    pi: &[f64],
    prob: &[f64],
    out: &mut [f64],
) {
    for ((ps, os), pr) in pi
        .chunks_exact(N)
        .zip(out.chunks_exact_mut(K))
        .zip(prob.chunks_exact(K * N))
    {
        for k in 0..K {
            let mut m = 0.0;
            for a in 0..N {
                m += ps[a] * pr[k * N + a];
            }
            os[k] = m;
        }
    }
}

/// [`policy_transitions`] for any A.
#[inline(always)]
fn policy_transitions_any(f: &Fanout, na: usize, s0: usize, pi: &[f64], out: &mut [f64]) {
    let base = f.start[s0];
    for (k, ps) in pi.chunks_exact(na).enumerate() {
        let (lo, hi) = (f.start[s0 + k], f.start[s0 + k + 1]);
        for (o, pr) in out[lo - base..hi - base]
            .iter_mut()
            .zip(f.prob[lo * na..hi * na].chunks_exact(na))
        {
            *o = ps.iter().zip(pr).map(|(&p, &q)| p * q).sum();
        }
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
    match (b.fanout, na) {
        (Some(f), 4) if f.width == Some(4) => fan_dot_fixed::<4, 4>(f, s0, x, out),
        (Some(f), 5) if f.width == Some(5) => fan_dot_fixed::<5, 5>(f, s0, x, out),
        (Some(f), 4) => fan_dot::<4>(f, s0, x, out),
        (Some(f), 5) => fan_dot::<5>(f, s0, x, out),
        (Some(f), _) => fan_dot_any(f, na, s0, x, out),
        (None, _) => {
            for (o, w) in out.iter_mut().zip(rows.windows(2)) {
                *o = row_dot(&succ[w[0]..w[1]], &prob[w[0]..w[1]], x);
            }
        }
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

/// Σ_k p_k x(j_k) over one CSR row. Every index of `succ` must be below `x.len()`: the
/// callers assert `x`'s length once per chunk against the bound their indices have by
/// [`Transitions`]' invariant (successors below the state count; the rows of `incoming`
/// below S·A).
#[inline(always)]
fn row_dot(succ: &[u32], prob: &[f64], x: &[f64]) -> f64 {
    let mut acc = 0.0;
    for (&j, &p) in succ.iter().zip(prob) {
        debug_assert!((j as usize) < x.len());
        // SAFETY: j < x.len(), the caller's assertion with Transitions' invariant.
        acc += p * unsafe { *x.get_unchecked(j as usize) };
    }
    acc
}

/// [`row_dot`] of every action of the states from `s0` through the fanout: each successor's
/// x is loaded once, and the A sums run side by side (N = A known at compile time, so they
/// vectorise). The sums add the same non-zero terms in the same order as the CSR rows (the
/// fanout's successors ascend like the rows'), plus exact zeros.
#[inline(always)]
fn fan_dot<const N: usize>(f: &Fanout, s0: usize, x: &[f64], out: &mut [f64]) {
    for (k, qs) in out.chunks_exact_mut(N).enumerate() {
        let (lo, hi) = (f.start[s0 + k], f.start[s0 + k + 1]);
        let mut acc = [0.0; N];
        for (&j, pr) in f.succ[lo..hi]
            .iter()
            .zip(f.prob[lo * N..hi * N].chunks_exact(N))
        {
            debug_assert!((j as usize) < x.len());
            // SAFETY: as in row_dot.
            let g = unsafe { *x.get_unchecked(j as usize) };
            for a in 0..N {
                acc[a] += pr[a] * g;
            }
        }
        qs.copy_from_slice(&acc);
    }
}

/// [`fan_dot`] when every state has K entries: loops of known length, unrolled.
#[inline(always)]
fn fan_dot_fixed<const N: usize, const K: usize>(
    f: &Fanout,
    s0: usize,
    x: &[f64],
    out: &mut [f64],
) {
    let succ = &f.succ[s0 * K..s0 * K + out.len() / N * K];
    let prob = &f.prob[s0 * K * N..s0 * K * N + out.len() * K];
    for ((qs, js), pr) in out
        .chunks_exact_mut(N)
        .zip(succ.chunks_exact(K))
        .zip(prob.chunks_exact(K * N))
    {
        let mut acc = [0.0; N];
        for k in 0..K {
            debug_assert!((js[k] as usize) < x.len());
            // SAFETY: as in row_dot.
            let g = unsafe { *x.get_unchecked(js[k] as usize) };
            for a in 0..N {
                acc[a] += pr[k * N + a] * g;
            }
        }
        qs.copy_from_slice(&acc);
    }
}

/// [`fan_dot`] for any A.
#[inline(always)]
fn fan_dot_any(f: &Fanout, na: usize, s0: usize, x: &[f64], out: &mut [f64]) {
    for (k, qs) in out.chunks_exact_mut(na).enumerate() {
        let (lo, hi) = (f.start[s0 + k], f.start[s0 + k + 1]);
        qs.fill(0.0);
        for (&j, pr) in f.succ[lo..hi]
            .iter()
            .zip(f.prob[lo * na..hi * na].chunks_exact(na))
        {
            // SAFETY: as in row_dot.
            let g = unsafe { *x.get_unchecked(j as usize) };
            qs.iter_mut().zip(pr).for_each(|(q, &p)| *q += p * g);
        }
    }
}

/// Rows of A numbers, in place: x ← w exp(x − m) / Σ w exp(x − m) (m the row's maximum of
/// x + log w), and v ← log Σ w exp x. The policy is normalised directly rather than as
/// exp(Q − V), so that each row sums to 1 to rounding even when |Q| is huge.
#[inline(always)]
fn softmax_block(x: &mut [f64], v: &mut [f64], log_w: Option<&[f64]>, na: usize) {
    // A as a constant for the common action counts, so that the per-state loops unroll
    match na {
        4 => softmax_block_na(x, v, log_w, 4),
        5 => softmax_block_na(x, v, log_w, 5),
        _ => softmax_block_na(x, v, log_w, na),
    }
}

#[inline(always)]
fn softmax_block_na(x: &mut [f64], v: &mut [f64], log_w: Option<&[f64]>, na: usize) {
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
    for (vs, z) in v.iter_mut().zip(sums.iter_mut()) {
        *vs += ln_fast(*z);
        *z = 1.0 / *z;
    }
    for (xs, &k) in x.chunks_exact_mut(na).zip(sums.iter()) {
        xs.iter_mut().for_each(|a| *a *= k);
    }
}

/// w(s, a) = D_t(s) π_t(a | s) with π_t recomputed from V_{t+1} (nothing per step kept): the
/// forward pass of the lean planner. Blocks where D_t is zero cost nothing.
pub(crate) fn occupancy_weights(b: &Backup, next: Option<Next>, d_t: &[f64], w: &mut [f64]) {
    let na = b.p.n_actions();
    let parts = Parts {
        sa: [Some(w), None],
        ..Parts::default()
    };
    let work = b.p.nnz() + 4 * d_t.len() * na;
    for_states(d_t.len(), work, None, na, parts, &|s0, _, parts| {
        let [Some(wc), _] = parts.sa else {
            unreachable!("w is given")
        };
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

/// The weights that one forward step gathers into D_{t+1}, one per entry: w(s, a) =
/// D_t(s) π_t(a | s) per CSR row (S·A numbers, `policy` = π_t), or with a fanout
/// u(e) = D_t(s) P^π_t(e) per (state, successor) entry (`entries()` numbers, `policy` =
/// P^π_t from [`backward_step`]): the actions are summed before the gather.
pub(crate) fn forward_weights(
    na: usize,
    fanout: Option<&Fanout>,
    d: &[f64],
    policy: &[f64],
    w: &mut [f64],
) {
    let (n, work) = (d.len(), 2 * w.len());
    let parts = Parts {
        e: Some(w),
        ..Parts::default()
    };
    for_states(n, work, fanout, na, parts, &|s0, n, parts| {
        let w = parts.e.expect("w is given");
        weights_chunk(na, fanout, s0, &d[s0..s0 + n], policy, w)
    });
}

/// One forward step: d_next(s') = Σ over the entries reaching s' of their weight (times
/// P(s' | s, a) for CSR rows), `acc += coef · d_next` when given, and, when `then =
/// (policy_{t+1}, w_next)` is given, the next step's [`forward_weights`] from d_next in the
/// same pass over the states. It gathers over the transpose ([`Transitions::incoming`] or
/// the fanout's): measured faster than pushing along the rows, whose adds to a shared
/// successor wait on each other.
pub(crate) fn forward_step(
    p: &Transitions,
    fanout: Option<&Fanout>,
    w: &[f64],
    d_next: &mut [f64],
    acc: Option<&mut [f64]>,
    coef: f64,
    then: Option<(&[f64], &mut [f64])>,
) {
    let (n, na) = (p.n_states(), p.n_actions());
    let m = fanout.map_or(n * na, Fanout::entries);
    assert_eq!(w.len(), m, "one weight per entry");
    assert_eq!(d_next.len(), n, "d_next has S entries");
    let (policy, w_next) = then.unzip();
    let parts = Parts {
        s: [Some(d_next), acc],
        e: w_next,
        ..Parts::default()
    };
    let work = fanout.map_or(p.nnz(), Fanout::entries) + 2 * n;
    for_states(n, work, fanout, na, parts, &|s0, _, parts| {
        let [Some(d), acc] = parts.s else {
            unreachable!("d_next is given")
        };
        forward_chunk(p, fanout, s0, w, d, acc, coef, policy, parts.e);
    });
}

multiversion! {
    /// [`forward_step`] for the states `s0 .. s0 + d.len()`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn forward_chunk(
        p: &Transitions,
        fanout: Option<&Fanout>,
        s0: usize,
        w: &[f64],
        d: &mut [f64],
        acc: Option<&mut [f64]>,
        coef: f64,
        policy: Option<&[f64]>,
        w_next: Option<&mut [f64]>,
    ) => forward_chunk_any
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn forward_chunk_any(
    p: &Transitions,
    fanout: Option<&Fanout>,
    s0: usize,
    w: &[f64],
    d: &mut [f64],
    acc: Option<&mut [f64]>,
    coef: f64,
    policy: Option<&[f64]>,
    w_next: Option<&mut [f64]>,
) {
    gather_chunk(p, fanout, s0, w, d);
    if let Some(ac) = acc {
        ac.iter_mut()
            .zip(d.iter())
            .for_each(|(c, &x)| *c += coef * x);
    }
    if let (Some(pol), Some(wn)) = (policy, w_next) {
        weights_chunk(p.n_actions(), fanout, s0, d, pol, wn);
    }
}

/// d(s') for the states `s0 ..` of `d`: the gather of [`forward_step`].
#[inline(always)]
fn gather_chunk(p: &Transitions, fanout: Option<&Fanout>, s0: usize, w: &[f64], d: &mut [f64]) {
    match fanout {
        Some(f) => {
            assert_eq!(w.len(), f.entries(), "one weight per fanout entry");
            let starts = &f.in_start[s0..=s0 + d.len()];
            for (x, se) in d.iter_mut().zip(starts.windows(2)) {
                let mut sum = 0.0;
                for &e in &f.in_entry[se[0]..se[1]] {
                    // SAFETY: e < entries() (the fanout's invariant) = w.len() (asserted).
                    sum += unsafe { *w.get_unchecked(e as usize) };
                }
                *x = sum;
            }
        }
        None => {
            let inc = p.incoming();
            assert_eq!(
                w.len(),
                p.n_states() * p.n_actions(),
                "one weight per (s, a)"
            );
            let starts = &inc.start[s0..=s0 + d.len()];
            for (x, se) in d.iter_mut().zip(starts.windows(2)) {
                // (inc.row < S·A = w.len(), asserted above)
                *x = row_dot(&inc.row[se[0]..se[1]], &inc.prob[se[0]..se[1]], w);
            }
        }
    }
}

/// [`forward_weights`] of the states `s0 .. s0 + d.len()` into `w` (their entries).
#[inline(always)]
pub(crate) fn weights_chunk(
    na: usize,
    fanout: Option<&Fanout>,
    s0: usize,
    d: &[f64],
    policy: &[f64],
    w: &mut [f64],
) {
    match fanout {
        None => {
            let pi = &policy[s0 * na..(s0 + d.len()) * na];
            for ((ws, ps), &ds) in w.chunks_exact_mut(na).zip(pi.chunks_exact(na)).zip(d) {
                ws.iter_mut().zip(ps).for_each(|(x, &p)| *x = ds * p);
            }
        }
        Some(f) => {
            let base = f.start[s0];
            let p_pi = &policy[base..f.start[s0 + d.len()]];
            for (k, &ds) in d.iter().enumerate() {
                let (lo, hi) = (f.start[s0 + k] - base, f.start[s0 + k + 1] - base);
                w[lo..hi]
                    .iter_mut()
                    .zip(&p_pi[lo..hi])
                    .for_each(|(u, &m)| *u = ds * m);
            }
        }
    }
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
            fanout: None,
        };
        for vn in [None, Some(&v_next[..])] {
            let (q0, v0, pi0) = reference(&b, vn);
            let (mut q, mut v, mut pi) = (vec![0.0; n * na], vec![0.0; n], vec![0.0; n * na]);
            let mut z = Vec::new();
            let next = vn.map(|x| Next::new(method, x, &mut z));
            backward_step(
                &b,
                next,
                &mut v,
                StepOut {
                    q: Some(&mut q),
                    pi: Some(&mut pi),
                    ..StepOut::default()
                },
            );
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
            backward_step(&b, next, &mut v2, StepOut::default());
            assert_eq!(v, v2);
            // The vectorised (AVX-512 or AVX2) and the portable code give the same bits.
            let (mut v3, mut pi3) = (vec![0.0; n], vec![0.0; n * na]);
            let next = vn.map(|x| Next::new(method, x, &mut z));
            backward_chunk_any(&b, next, 0, None, &mut v3, Some(&mut pi3), None);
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
    #[allow(clippy::needless_range_loop)]
    fn fanout_backup_equals_the_csr_backup() {
        use crate::worlds::gridworld::gridworld_transitions;
        // 4 and 5 actions (compiled-in sizes) and 3 (any A); large enough for two threads
        let shared = Transitions::from_rows(4000, 3, |s, a, out| {
            let w = [0.2 + 0.3 * a as f64, 0.5, 0.3 - 0.1 * a as f64];
            for (k, step) in [0, 1, 7].into_iter().enumerate() {
                out.push((((s + step) % 4000) as u32, w[k] / (1.0 + 0.2 * a as f64)));
            }
        })
        .unwrap();
        let worlds = [
            gridworld_transitions(9, 4, 0.2).unwrap(),
            gridworld_transitions(70, 5, 0.3).unwrap(),
            shared,
        ];
        for p in &worlds {
            let (n, na) = (p.n_states(), p.n_actions());
            let f = p.fanout().expect("shared successors");
            let dense = p.to_dense();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
            let reward: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let v_next: Vec<f64> = (0..n).map(|_| rng.random_range(-3.0..3.0)).collect();
            for method in [Method::Causal, Method::MaxEnt] {
                let mut b = Backup {
                    p,
                    method,
                    reward: &reward,
                    gamma: 0.9,
                    log_w: None,
                    final_state: FinalState::Unrewarded,
                    fanout: None,
                };
                let mut z = Vec::new();
                let (mut v0, mut pi0) = (vec![0.0; n], vec![0.0; n * na]);
                let next = Some(Next::new(method, &v_next, &mut z));
                let out = StepOut {
                    pi: Some(&mut pi0),
                    ..StepOut::default()
                };
                backward_step(&b, next, &mut v0, out);
                b.fanout = Some(f);
                let (mut v1, mut pi1) = (vec![0.0; n], vec![0.0; n * na]);
                let mut p_pi = vec![f64::NAN; f.entries()];
                let next = Some(Next::new(method, &v_next, &mut z));
                let out = StepOut {
                    pi: Some(&mut pi1),
                    p_pi: Some(&mut p_pi),
                    ..StepOut::default()
                };
                backward_step(&b, next, &mut v1, out);
                // the same sums in the same order
                assert_eq!(v0, v1);
                assert_eq!(pi0, pi1);
                for s in 0..n {
                    for e in f.start[s]..f.start[s + 1] {
                        let j = f.succ[e] as usize;
                        let pad = e > f.start[s] && f.succ[e - 1] as usize == j;
                        let want: f64 = match pad {
                            true => 0.0,
                            false => (0..na).map(|a| pi0[s * na + a] * dense[[s, a, j]]).sum(),
                        };
                        assert!((p_pi[e] - want).abs() < 1e-15, "P^π({j} | {s})");
                    }
                }
                // the forward step through the fanout against the CSR transpose
                let d: Vec<f64> = (0..n).map(|s| ((s % 5) as f64) / n as f64).collect();
                let (mut w0, mut w1) = (vec![0.0; n * na], vec![0.0; f.entries()]);
                forward_weights(na, None, &d, &pi0, &mut w0);
                forward_weights(na, Some(f), &d, &p_pi, &mut w1);
                let (mut d0, mut d1) = (vec![0.0; n], vec![0.0; n]);
                let (mut acc0, mut acc1) = (vec![1.0; n], vec![1.0; n]);
                let (mut wn0, mut wn1) = (vec![0.0; n * na], vec![0.0; f.entries()]);
                let then0 = Some((&pi0[..], &mut wn0[..]));
                forward_step(p, None, &w0, &mut d0, Some(&mut acc0), 0.5, then0);
                let then1 = Some((&p_pi[..], &mut wn1[..]));
                forward_step(p, Some(f), &w1, &mut d1, Some(&mut acc1), 0.5, then1);
                for s in 0..n {
                    assert!((d0[s] - d1[s]).abs() < 1e-16, "D_{{t+1}}({s})");
                    assert!((acc0[s] - acc1[s]).abs() < 1e-15, "acc({s})");
                    let want: f64 = (0..na).map(|a| d0[s] * pi0[s * na + a]).sum();
                    let got: f64 = wn1[f.start[s]..f.start[s + 1]].iter().sum();
                    assert!((got - want).abs() < 1e-16, "next weights of {s}");
                }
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
    fn forward_step_pushes_the_mass_along_the_rows() {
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
        forward_step(&p, None, &w, &mut got, Some(&mut acc), 0.5, None);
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
            fanout: None,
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
