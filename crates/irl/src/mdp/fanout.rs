//! P regrouped by state: for each state s, the successors U_s that any of its actions
//! reaches, and the |U_s| × A probabilities P(u | s, a).
//!
//! Why: in the slip worlds (gridworld, objectworld) every action of a state reaches the same
//! few cells, so the CSR rows repeat one successor list A times. A backup then gathers V' once
//! per successor and multiplies by a small dense block (vectorised over the actions) instead
//! of A·|U_s| scattered loads; the forward pass sums the actions first and gathers over a
//! transpose A times shorter. It is built only when the dense blocks are about as small as
//! the CSR non-zeros ([`MAX_FILL`]); random MDPs, whose actions reach different states, keep
//! the CSR rows.

use super::Transitions;

/// Build a fanout only when its dense blocks hold at most this many numbers per CSR non-zero
/// (the rest are zeros that the products multiply for nothing).
const MAX_FILL: f64 = 1.25;

/// See the module docs. Entry e (one per state and successor) has successor `succ[e]` and the
/// probabilities `prob[e·A .. e·A + A]` of reaching it under each action.
#[derive(Clone, Debug)]
pub struct Fanout {
    /// `start[s] .. start[s + 1]`: the entries of state s, successors ascending.
    pub(crate) start: Vec<usize>,
    pub(crate) succ: Vec<u32>,
    pub(crate) prob: Vec<f64>,
    /// The transpose: `in_start[s'] .. in_start[s' + 1]` indexes `in_entry`, the entries e
    /// with `succ[e] = s'`, ascending (padding left out).
    pub(crate) in_start: Vec<usize>,
    pub(crate) in_entry: Vec<u32>,
    /// `Some(K)` when every state has K entries (`start[s] = s·K`): states with fewer
    /// successors are padded with entries of probability 0 (on their last successor), so
    /// that the kernels run loops of a length known at compile time.
    pub(crate) width: Option<usize>,
}

impl Fanout {
    /// The fanout of `p`, or `None` when it would not be smaller (see [`MAX_FILL`]).
    pub(super) fn build(p: &Transitions) -> Option<Fanout> {
        let (n, na) = (p.n_states(), p.n_actions());
        let (rows, next, prob) = p.csr();
        // mark[j] = s + 1 once state s has counted successor j
        let mut mark = vec![0u32; n];
        let (mut entries, mut widest) = (0usize, 0usize);
        for s in 0..n {
            let before = entries;
            for &j in &next[rows[s * na]..rows[(s + 1) * na]] {
                if mark[j as usize] != s as u32 + 1 {
                    mark[j as usize] = s as u32 + 1;
                    entries += 1;
                }
            }
            widest = widest.max(entries - before);
        }
        let small = |entries: usize| (entries * na) as f64 <= MAX_FILL * p.nnz() as f64;
        let width = small(widest * n).then_some(widest);
        if let Some(k) = width {
            entries = k * n;
        }
        if !small(entries) || entries > u32::MAX as usize {
            return None;
        }
        let mut start = Vec::with_capacity(n + 1);
        let mut succ = Vec::with_capacity(entries);
        let mut fprob = vec![0.0; entries * na];
        // local[j]: j's entry within the current state
        let mut local = vec![0u32; n];
        mark.fill(0);
        start.push(0);
        // where each state's real entries end (the rest is padding)
        let mut real_end = Vec::with_capacity(n);
        for s in 0..n {
            let lo = succ.len();
            let row_lo = rows[s * na];
            for &j in &next[row_lo..rows[(s + 1) * na]] {
                if mark[j as usize] != s as u32 + 1 {
                    mark[j as usize] = s as u32 + 1;
                    succ.push(j);
                }
            }
            succ[lo..].sort_unstable();
            for (k, &j) in succ[lo..].iter().enumerate() {
                local[j as usize] = k as u32;
            }
            real_end.push(succ.len());
            if let Some(k) = width {
                let last = *succ
                    .last()
                    .expect("a row sums to 1, so a state has a successor");
                succ.resize(lo + k, last);
            }
            for a in 0..na {
                let r = s * na + a;
                for i in rows[r]..rows[r + 1] {
                    let e = lo + local[next[i] as usize] as usize;
                    fprob[e * na + a] = prob[i];
                }
            }
            start.push(succ.len());
        }
        let real = || (0..n).flat_map(|s| start[s]..real_end[s]);
        let mut in_start = vec![0usize; n + 1];
        for e in real() {
            in_start[succ[e] as usize + 1] += 1;
        }
        for i in 0..n {
            in_start[i + 1] += in_start[i];
        }
        let mut fill = in_start.clone();
        let mut in_entry = vec![0u32; in_start[n]];
        for e in real() {
            let j = succ[e] as usize;
            in_entry[fill[j]] = e as u32;
            fill[j] += 1;
        }
        Some(Fanout {
            start,
            succ,
            prob: fprob,
            in_start,
            in_entry,
            width,
        })
    }

    /// Number of (state, successor) entries.
    pub fn entries(&self) -> usize {
        self.succ.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::worlds::gridworld::gridworld_transitions;

    #[test]
    fn fanout_holds_the_same_probabilities() {
        let p = gridworld_transitions(7, 4, 0.3).unwrap();
        let f = Fanout::build(&p).expect("a slip gridworld shares its successors");
        // corners have 3 successors, the others 4: padded to 4
        assert_eq!(f.width, Some(4));
        assert_eq!(f.entries(), 4 * 49);
        let (n, na) = (p.n_states(), p.n_actions());
        let dense = p.to_dense();
        let mut seen = 0;
        for s in 0..n {
            let es = f.start[s]..f.start[s + 1];
            assert!(f.succ[es.clone()].windows(2).all(|w| w[0] <= w[1]));
            assert_eq!(es.start, 4 * s);
            for e in es {
                if e > f.start[s] && f.succ[e] == f.succ[e - 1] {
                    continue; // padding
                }
                for a in 0..na {
                    assert_eq!(f.prob[e * na + a], dense[[s, a, f.succ[e] as usize]]);
                }
            }
            for a in 0..na {
                seen += p.row(s, a).0.len();
            }
        }
        assert_eq!(seen, p.nnz());
        // every (s, a, s') with P > 0 has an entry
        for s in 0..n {
            for s2 in 0..n {
                let has = f.succ[f.start[s]..f.start[s + 1]].contains(&(s2 as u32));
                let reach = (0..na).any(|a| dense[[s, a, s2]] > 0.0);
                assert_eq!(has, reach, "({s}, {s2})");
            }
        }
        // the transpose lists each entry once, under its successor
        let mut count = vec![0; f.entries()];
        for s2 in 0..n {
            for &e in &f.in_entry[f.in_start[s2]..f.in_start[s2 + 1]] {
                assert_eq!(f.succ[e as usize] as usize, s2);
                count[e as usize] += 1;
            }
        }
        // real entries once, padding (a repeated successor, probability 0) never
        for (e, &c) in count.iter().enumerate() {
            let pad = e % 4 > 0 && f.succ[e] == f.succ[e - 1];
            assert_eq!(c, if pad { 0 } else { 1 }, "entry {e}");
            if pad {
                assert!(f.prob[e * 4..e * 4 + 4].iter().all(|&x| x == 0.0));
            }
        }
    }

    #[test]
    fn random_successors_keep_the_csr_rows() {
        // each action reaches its own state: the blocks would be A times the non-zeros
        let p = Transitions::from_rows(50, 4, |s, a, out| {
            out.push((((s * 4 + a) * 7 % 50) as u32, 1.0))
        })
        .unwrap();
        assert!(Fanout::build(&p).is_none());
    }
}
