//! Tabular problems: the MDP of the lecture, with transitions stored sparsely.
//!
//! The Python peers store P as a dense S×A×S array, which caps them at a few thousand states.
//! Here P is CSR: one row per (s, a) pair (row index `s * A + a`), u32 successor indices and
//! f64 probabilities, so memory is O(nnz) and a backup touches each non-zero once. The forward
//! (occupancy) pass gathers over the transpose, [`Incoming`], built once on first use.
//! Features are dense S×d or implicitly one-hot (tabular), never materialised.
//!
//! Files follow the interfaces page §1: a dense `transition_matrix` (S, A, S) or the sparse
//! COO form (`n_states`, `n_actions`, `transition_from/action/to/prob`, duplicates add up).
//! Every check names the file, the key and the first offending index.

use std::path::Path;
use std::sync::OnceLock;

use ndarray::{Array1, Array2, Array3, ArrayView3, Ix1, Ix2, Ix3};

use crate::error::{Error, Result};
use crate::io::{NpzIn, write_npz};

mod fanout;
pub use fanout::Fanout;

/// Tolerance on the sum of a probability row (transitions, initial distribution, policies).
pub const ROW_SUM_TOL: f64 = 1e-8;

/// P(s' | s, a) in compressed sparse rows, one row per (s, a).
#[derive(Clone, Debug)]
pub struct Transitions {
    n_states: usize,
    n_actions: usize,
    /// `row_start[s * A + a] .. row_start[s * A + a + 1]` indexes `next` and `prob`.
    row_start: Vec<usize>,
    next: Vec<u32>,
    prob: Vec<f64>,
    /// The transpose, built on first use by the forward pass.
    incoming: OnceLock<Incoming>,
    /// The rows regrouped by state, built on first use when it is smaller.
    fanout: OnceLock<Option<Fanout>>,
}

impl PartialEq for Transitions {
    fn eq(&self, o: &Self) -> bool {
        self.n_states == o.n_states
            && self.n_actions == o.n_actions
            && self.row_start == o.row_start
            && self.next == o.next
            && self.prob == o.prob
    }
}

/// The transpose of [`Transitions`]: for each successor s', the (s, a) rows leading to it.
/// `start[s'] .. start[s' + 1]` indexes `row` (the row index `s * A + a`) and `prob`.
#[derive(Clone, Debug)]
pub struct Incoming {
    pub(crate) start: Vec<usize>,
    pub(crate) row: Vec<u32>,
    pub(crate) prob: Vec<f64>,
}

/// Accessors of the four COO arrays' entries.
struct Coo<F, A, T, P> {
    from: F,
    action: A,
    to: T,
    prob: P,
}

/// Row r = s·A + a of the COO triples must sum to 1.
fn check_row_sum(r: usize, n_actions: usize, sum: f64) -> Result<()> {
    if (sum - 1.0).abs() > ROW_SUM_TOL {
        return Err(Error::invalid(format!(
            "key `transition_prob`: row (s = {}, a = {}) sums to {sum}, expected 1 (within {ROW_SUM_TOL:e})",
            r / n_actions,
            r % n_actions
        )));
    }
    Ok(())
}

fn check_sizes(n_states: usize, n_actions: usize) -> Result<()> {
    if n_states == 0 || n_actions == 0 {
        return Err(Error::invalid(format!(
            "an MDP needs at least one state and one action (got S = {n_states}, A = {n_actions})"
        )));
    }
    if n_states > u32::MAX as usize || n_states.saturating_mul(n_actions) > u32::MAX as usize {
        return Err(Error::invalid(format!(
            "at most {} (state, action) pairs are supported (got S = {n_states}, A = {n_actions})",
            u32::MAX
        )));
    }
    Ok(())
}

impl Transitions {
    /// Build row by row: `row(s, a, out)` pushes the (s', P(s'|s,a)) pairs of one row.
    /// Duplicate successors within a row are added up; zero probabilities are dropped.
    /// Rows must be probability distributions (see [`Transitions::check_rows`]).
    pub fn from_rows(
        n_states: usize,
        n_actions: usize,
        mut row: impl FnMut(usize, usize, &mut Vec<(u32, f64)>),
    ) -> Result<Self> {
        check_sizes(n_states, n_actions)?;
        let mut row_start = Vec::with_capacity(n_states * n_actions + 1);
        let mut next = Vec::new();
        let mut prob = Vec::new();
        let mut buf = Vec::new();
        row_start.push(0);
        for s in 0..n_states {
            for a in 0..n_actions {
                buf.clear();
                row(s, a, &mut buf);
                buf.sort_unstable_by_key(|&(j, _)| j);
                let mut k = 0;
                while k < buf.len() {
                    let (j, mut p) = buf[k];
                    k += 1;
                    while k < buf.len() && buf[k].0 == j {
                        p += buf[k].1;
                        k += 1;
                    }
                    if (j as usize) >= n_states {
                        return Err(Error::invalid(format!(
                            "transition ({s}, {a}) -> {j}: successor index out of range 0..{n_states}"
                        )));
                    }
                    if p != 0.0 {
                        next.push(j);
                        prob.push(p);
                    }
                }
                row_start.push(next.len());
            }
        }
        let t = Transitions::from_csr_unchecked(n_states, n_actions, row_start, next, prob);
        t.check_rows()?;
        Ok(t)
    }

    fn from_csr_unchecked(
        n_states: usize,
        n_actions: usize,
        row_start: Vec<usize>,
        next: Vec<u32>,
        prob: Vec<f64>,
    ) -> Self {
        Transitions {
            n_states,
            n_actions,
            row_start,
            next,
            prob,
            incoming: OnceLock::new(),
            fanout: OnceLock::new(),
        }
    }

    /// From a dense array indexed [s, a, s'] (imitation's `transition_matrix`).
    /// Errors name `transition_matrix` and the first offending index.
    pub fn from_dense(p: ArrayView3<f64>) -> Result<Self> {
        let (n, na, n2) = p.dim();
        if n != n2 {
            return Err(Error::invalid(format!(
                "key `transition_matrix`: expected shape (S, A, S), found ({n}, {na}, {n2})"
            )));
        }
        check_sizes(n, na)?;
        let mut row_start = Vec::with_capacity(n * na + 1);
        let mut next = Vec::new();
        let mut prob = Vec::new();
        row_start.push(0);
        for s in 0..n {
            for a in 0..na {
                let mut sum = 0.0;
                for (j, &v) in p.slice(ndarray::s![s, a, ..]).iter().enumerate() {
                    if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                        return Err(Error::invalid(format!(
                            "key `transition_matrix`: entry [{s}, {a}, {j}] is {v}, expected a probability in [0, 1]"
                        )));
                    }
                    if v != 0.0 {
                        next.push(j as u32);
                        prob.push(v);
                        sum += v;
                    }
                }
                if (sum - 1.0).abs() > ROW_SUM_TOL {
                    return Err(Error::invalid(format!(
                        "key `transition_matrix`: row [{s}, {a}, :] sums to {sum}, expected 1 (within {ROW_SUM_TOL:e})"
                    )));
                }
                row_start.push(next.len());
            }
        }
        Ok(Transitions::from_csr_unchecked(
            n, na, row_start, next, prob,
        ))
    }

    /// From COO triples (the sparse form of the file): entry k says P(to\[k\] | from\[k\],
    /// action\[k\]) = prob\[k\]; duplicates add up, zeros are dropped. Linear time when the
    /// triples are sorted by (from, action) (a counting sort otherwise). Errors name the key
    /// (`transition_from`, ...) and the first offending entry.
    pub fn from_coo(
        n_states: usize,
        n_actions: usize,
        from: &[i64],
        action: &[i64],
        to: &[i64],
        prob: &[f64],
    ) -> Result<Self> {
        let lens = [from.len(), action.len(), to.len(), prob.len()];
        let coo = Coo {
            from: |k| from[k],
            action: |k| action[k],
            to: |k| to[k],
            prob: |k| prob[k],
        };
        Self::from_coo_with(n_states, n_actions, lens, coo, None)
    }

    /// [`Transitions::from_coo`] over entry accessors (slices, or the little-endian bytes of a
    /// mapped file); `lens` are the four arrays' lengths; canonical input keeps `owned_prob`
    /// (the probabilities again, owned) as it is.
    fn from_coo_with(
        n_states: usize,
        n_actions: usize,
        lens: [usize; 4],
        coo: Coo<
            impl Fn(usize) -> i64,
            impl Fn(usize) -> i64,
            impl Fn(usize) -> i64,
            impl Fn(usize) -> f64,
        >,
        owned_prob: Option<Vec<f64>>,
    ) -> Result<Self> {
        check_sizes(n_states, n_actions)?;
        let Coo {
            from,
            action,
            to,
            prob,
        } = coo;
        let nnz = lens[3];
        for (key, len) in [
            ("transition_from", lens[0]),
            ("transition_action", lens[1]),
            ("transition_to", lens[2]),
        ] {
            if len != nnz {
                return Err(Error::invalid(format!(
                    "key `{key}`: length {len} differs from `transition_prob`'s length {nnz}"
                )));
            }
        }
        let n_rows = n_states * n_actions;
        // Validate every entry, and note whether the triples are already canonical: grouped
        // by row in order, successors strictly increasing within a row, no zeros (what
        // `write_npz` writes). Canonical input becomes CSR in one more linear pass.
        let mut sorted = true;
        let mut canonical = true;
        let mut last = (0usize, -1i64);
        for k in 0..nnz {
            let (s, a, j, p) = (from(k), action(k), to(k), prob(k));
            if s < 0 || s as u64 >= n_states as u64 {
                return Err(Error::invalid(format!(
                    "key `transition_from`: entry {k} is {s}, expected a state index in 0..{n_states}"
                )));
            }
            if a < 0 || a as u64 >= n_actions as u64 {
                return Err(Error::invalid(format!(
                    "key `transition_action`: entry {k} is {a}, expected an action index in 0..{n_actions}"
                )));
            }
            if j < 0 || j as u64 >= n_states as u64 {
                return Err(Error::invalid(format!(
                    "key `transition_to`: entry {k} is {j}, expected a state index in 0..{n_states}"
                )));
            }
            if !(p.is_finite() && (0.0..=1.0).contains(&p)) {
                return Err(Error::invalid(format!(
                    "key `transition_prob`: entry {k} is {p}, expected a probability in [0, 1]"
                )));
            }
            let r = s as usize * n_actions + a as usize;
            sorted &= r >= last.0;
            canonical &= (r > last.0 || (r == last.0 && j > last.1)) && p != 0.0;
            last = (r, j);
        }
        if canonical {
            let mut row_start = Vec::with_capacity(n_rows + 1);
            row_start.push(0);
            let mut sum = 0.0;
            for k in 0..nnz {
                let r = from(k) as usize * n_actions + action(k) as usize;
                while row_start.len() <= r {
                    check_row_sum(row_start.len() - 1, n_actions, sum)?;
                    row_start.push(k);
                    sum = 0.0;
                }
                sum += prob(k);
            }
            while row_start.len() <= n_rows {
                check_row_sum(row_start.len() - 1, n_actions, sum)?;
                row_start.push(nnz);
                sum = 0.0;
            }
            let next = (0..nnz).map(|k| to(k) as u32).collect();
            let prob = owned_prob.unwrap_or_else(|| (0..nnz).map(&prob).collect());
            return Ok(Transitions::from_csr_unchecked(
                n_states, n_actions, row_start, next, prob,
            ));
        }
        let keys: Vec<u32> = (0..nnz)
            .map(|k| (from(k) as usize * n_actions + action(k) as usize) as u32)
            .collect();
        // Order of the entries, grouped by row (stable counting sort unless already grouped).
        let mut counts = vec![0usize; n_rows + 1];
        for &r in &keys {
            counts[r as usize + 1] += 1;
        }
        for i in 0..n_rows {
            counts[i + 1] += counts[i];
        }
        let order: Option<Vec<u32>> = if sorted {
            None
        } else {
            let mut fill = counts.clone();
            let mut order = vec![0u32; nnz];
            for (k, &r) in keys.iter().enumerate() {
                order[fill[r as usize]] = k as u32;
                fill[r as usize] += 1;
            }
            Some(order)
        };
        drop(keys);
        let mut row_start = Vec::with_capacity(n_rows + 1);
        let mut next = Vec::with_capacity(nnz);
        let mut probs = Vec::with_capacity(nnz);
        let mut buf: Vec<(u32, f64)> = Vec::new();
        row_start.push(0);
        for r in 0..n_rows {
            buf.clear();
            for i in counts[r]..counts[r + 1] {
                let k = order.as_ref().map_or(i, |o| o[i] as usize);
                buf.push((to(k) as u32, prob(k)));
            }
            if !buf.windows(2).all(|w| w[0].0 < w[1].0) {
                buf.sort_by_key(|&(j, _)| j);
            }
            let mut i = 0;
            let mut sum = 0.0;
            while i < buf.len() {
                let (j, mut p) = buf[i];
                i += 1;
                while i < buf.len() && buf[i].0 == j {
                    p += buf[i].1;
                    i += 1;
                }
                if p > 1.0 + ROW_SUM_TOL {
                    return Err(Error::invalid(format!(
                        "key `transition_prob`: P({j} | s = {}, a = {}) adds up to {p} over duplicate entries, expected at most 1",
                        r / n_actions,
                        r % n_actions
                    )));
                }
                if p != 0.0 {
                    next.push(j);
                    probs.push(p);
                    sum += p;
                }
            }
            check_row_sum(r, n_actions, sum)?;
            row_start.push(next.len());
        }
        Ok(Transitions::from_csr_unchecked(
            n_states, n_actions, row_start, next, probs,
        ))
    }

    /// Every probability finite and in [0, 1], every row summing to 1 within 1e-8.
    pub fn check_rows(&self) -> Result<()> {
        for s in 0..self.n_states {
            for a in 0..self.n_actions {
                let (next, prob) = self.row(s, a);
                if let Some((&j, &p)) = next
                    .iter()
                    .zip(prob)
                    .find(|&(_, &p)| !(p.is_finite() && (0.0..=1.0 + ROW_SUM_TOL).contains(&p)))
                {
                    // (duplicates added up may exceed 1 by rounding)
                    return Err(Error::invalid(format!(
                        "P({j} | s = {s}, a = {a}) = {p}: expected a probability in [0, 1]"
                    )));
                }
                // (+ 0.0: an empty row sums to −0)
                let sum: f64 = prob.iter().sum::<f64>() + 0.0;
                if (sum - 1.0).abs() > ROW_SUM_TOL {
                    return Err(Error::invalid(format!(
                        "row (s = {s}, a = {a}) of the transitions sums to {sum}, expected 1 (within 1e-8)"
                    )));
                }
            }
        }
        Ok(())
    }

    /// Number of states S.
    pub fn n_states(&self) -> usize {
        self.n_states
    }

    /// Number of actions A.
    pub fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// Number of stored non-zeros.
    pub fn nnz(&self) -> usize {
        self.next.len()
    }

    /// The successors and probabilities of (s, a).
    #[inline]
    pub fn row(&self, s: usize, a: usize) -> (&[u32], &[f64]) {
        let r = s * self.n_actions + a;
        let (lo, hi) = (self.row_start[r], self.row_start[r + 1]);
        (&self.next[lo..hi], &self.prob[lo..hi])
    }

    /// The raw CSR arrays: (row_start, next, prob), rows indexed by `s * A + a`.
    pub fn csr(&self) -> (&[usize], &[u32], &[f64]) {
        (&self.row_start, &self.next, &self.prob)
    }

    /// The transpose (for each s', the rows (s, a) reaching it), built once, in O(nnz).
    pub fn incoming(&self) -> &Incoming {
        self.incoming.get_or_init(|| {
            let n = self.n_states;
            let mut start = vec![0usize; n + 1];
            for &j in &self.next {
                start[j as usize + 1] += 1;
            }
            for i in 0..n {
                start[i + 1] += start[i];
            }
            let mut fill = start.clone();
            let mut row = vec![0u32; self.nnz()];
            let mut prob = vec![0.0; self.nnz()];
            for r in 0..self.n_states * self.n_actions {
                for k in self.row_start[r]..self.row_start[r + 1] {
                    let j = self.next[k] as usize;
                    row[fill[j]] = r as u32;
                    prob[fill[j]] = self.prob[k];
                    fill[j] += 1;
                }
            }
            Incoming { start, row, prob }
        })
    }

    /// The rows regrouped by state ([`Fanout`]), built once, in O(nnz); `None` when the
    /// actions of a state reach different successors, so that it would not be smaller.
    pub fn fanout(&self) -> Option<&Fanout> {
        self.fanout.get_or_init(|| Fanout::build(self)).as_ref()
    }

    /// The dense S×A×S array (small problems and tests only).
    pub fn to_dense(&self) -> Array3<f64> {
        let mut p = Array3::zeros((self.n_states, self.n_actions, self.n_states));
        for s in 0..self.n_states {
            for a in 0..self.n_actions {
                let (next, prob) = self.row(s, a);
                for (&j, &v) in next.iter().zip(prob) {
                    p[[s, a, j as usize]] += v;
                }
            }
        }
        p
    }
}

/// State features f_s.
#[derive(Clone, Debug, PartialEq)]
pub enum Features {
    /// f_s = e_s, d = S: a tabular reward. Never materialised.
    OneHot(usize),
    /// An S×d matrix.
    Dense(Array2<f64>),
}

impl Features {
    /// Feature dimension d.
    pub fn dim(&self) -> usize {
        match self {
            Features::OneHot(n) => *n,
            Features::Dense(f) => f.ncols(),
        }
    }
}

/// How [`Mdp::write_npz_as`] stores the transitions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MdpForm {
    /// Dense when S·S·A ≤ [`DENSE_MAX`], sparse otherwise.
    Auto,
    /// `transition_matrix` (S, A, S).
    Dense,
    /// COO triples sorted by (s, a, s').
    Sparse,
}

/// Largest S·S·A written densely by [`MdpForm::Auto`] (32 MB of f64).
pub const DENSE_MAX: usize = 4_000_000;

/// A tabular MDP: the problem every tabular learner and planner takes.
#[derive(Clone, Debug)]
pub struct Mdp {
    /// P(s' | s, a).
    pub transitions: Transitions,
    /// State features f_s.
    pub features: Features,
    /// Initial state distribution (S,).
    pub initial: Array1<f64>,
    /// The true reward r(s), when known (benchmarks, evaluation).
    pub reward: Option<Array1<f64>>,
    /// Finite horizon H (number of actions taken), if any.
    pub horizon: Option<usize>,
    /// Discount γ (1 when absent from a file).
    pub discount: f64,
}

const SPARSE_KEYS: [&str; 6] = [
    "n_states",
    "n_actions",
    "transition_from",
    "transition_action",
    "transition_to",
    "transition_prob",
];

impl Mdp {
    /// An MDP with one-hot features, no true reward, no horizon and γ = 1.
    pub fn new(transitions: Transitions, initial: Array1<f64>) -> Result<Self> {
        let n = transitions.n_states();
        let m = Mdp {
            transitions,
            features: Features::OneHot(n),
            initial,
            reward: None,
            horizon: None,
            discount: 1.0,
        };
        m.validate()?;
        Ok(m)
    }

    /// Number of states S.
    pub fn n_states(&self) -> usize {
        self.transitions.n_states()
    }

    /// Number of actions A.
    pub fn n_actions(&self) -> usize {
        self.transitions.n_actions()
    }

    /// Shapes and values of everything beside the transitions (which are checked when built):
    /// the initial distribution (length S, non-negative, sums to 1), features (S rows, finite),
    /// reward (length S, finite), horizon ≥ 1, discount in [0, 1]. Messages name the file key.
    pub fn validate(&self) -> Result<()> {
        let n = self.n_states();
        check_distribution(
            "initial_state_dist",
            self.initial.as_slice_memory_order(),
            n,
        )?;
        match &self.features {
            Features::OneHot(d) if *d != n => {
                return Err(Error::invalid(format!(
                    "one-hot features of dimension {d} for {n} states"
                )));
            }
            Features::Dense(f) => {
                if f.nrows() != n {
                    return Err(Error::invalid(format!(
                        "key `observation_matrix`: {} rows, expected one per state ({n})",
                        f.nrows()
                    )));
                }
                if let Some((i, v)) = f.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                    return Err(Error::invalid(format!(
                        "key `observation_matrix`: entry [{}, {}] is {v}, expected a finite number",
                        i / f.ncols().max(1),
                        i % f.ncols().max(1)
                    )));
                }
            }
            _ => {}
        }
        if let Some(r) = &self.reward {
            check_reward("reward_matrix", r.as_slice_memory_order(), n)?;
        }
        if self.horizon == Some(0) {
            return Err(Error::invalid(
                "key `horizon`: 0, expected at least one step",
            ));
        }
        if !(0.0..=1.0).contains(&self.discount) {
            return Err(Error::invalid(format!(
                "key `discount`: {}, expected a number in [0, 1]",
                self.discount
            )));
        }
        Ok(())
    }

    /// Read an MDP file (interfaces §1), dense or sparse, validating everything; errors are
    /// [`Error::Invalid`] naming the file, the key and the first offending index.
    pub fn read_npz(path: &Path) -> Result<Mdp> {
        let mut f = NpzIn::open(path)?;
        let named = |e: Error| match e {
            Error::Invalid(m) if !m.starts_with(&path.display().to_string()) => {
                Error::Invalid(format!("{}: {m}", path.display()))
            }
            e => e,
        };
        let dense = f.has("transition_matrix");
        let sparse: Vec<&str> = SPARSE_KEYS.iter().copied().filter(|k| f.has(k)).collect();
        let transitions = match (dense, sparse.is_empty()) {
            (true, false) => {
                return Err(f.err(
                    "transition_matrix",
                    format!(
                        "both the dense form and sparse keys ({}) are present, expected exactly one form",
                        sparse.join(", ")
                    ),
                ));
            }
            (false, true) => {
                return Err(Error::invalid(format!(
                    "{}: missing key `transition_matrix` (or the sparse form {}); keys present: {}",
                    path.display(),
                    SPARSE_KEYS.join(", "),
                    f.names().join(", ")
                )));
            }
            (true, true) => {
                let p = f.f64_array::<Ix3>("transition_matrix")?;
                Transitions::from_dense(p.view()).map_err(named)?
            }
            (false, false) => {
                let size = |f: &mut NpzIn, key: &str| -> Result<usize> {
                    let v = f.i64_scalar(key)?;
                    if v < 1 {
                        return Err(f.err(key, format!("{v}, expected at least 1")));
                    }
                    Ok(v as usize)
                };
                let n = size(&mut f, "n_states")?;
                let na = size(&mut f, "n_actions")?;
                if let Some(t) = mapped_coo(path, n, na) {
                    t.map_err(named)?
                } else {
                    let from = f.i64_array::<Ix1>("transition_from")?;
                    let action = f.i64_array::<Ix1>("transition_action")?;
                    let to = f.i64_array::<Ix1>("transition_to")?;
                    let prob = f.f64_array::<Ix1>("transition_prob")?;
                    let lens = [from.len(), action.len(), to.len(), prob.len()];
                    let coo = Coo {
                        from: |k| from[k],
                        action: |k| action[k],
                        to: |k| to[k],
                        prob: |k| prob[k],
                    };
                    Transitions::from_coo_with(n, na, lens, coo, None).map_err(named)?
                }
            }
        };
        let n = transitions.n_states();
        let initial = f.f64_array::<Ix1>("initial_state_dist")?;
        let features = if f.has("observation_matrix") {
            let m = f.f64_array::<Ix2>("observation_matrix")?;
            Features::Dense(m)
        } else {
            Features::OneHot(n)
        };
        let reward = if f.has("reward_matrix") {
            Some(f.f64_array::<Ix1>("reward_matrix")?)
        } else {
            None
        };
        let horizon = if f.has("horizon") {
            let h = f.i64_scalar("horizon")?;
            if h < 1 {
                return Err(f.err("horizon", format!("{h}, expected at least one step")));
            }
            Some(h as usize)
        } else {
            None
        };
        let discount = if f.has("discount") {
            f.f64_scalar("discount")?
        } else {
            1.0
        };
        let m = Mdp {
            transitions,
            features,
            initial,
            reward,
            horizon,
            discount,
        };
        m.validate().map_err(named)?;
        Ok(m)
    }

    /// Write the MDP file, dense when small (S·S·A ≤ [`DENSE_MAX`]), sparse otherwise.
    pub fn write_npz(&self, path: &Path) -> Result<()> {
        self.write_npz_as(path, MdpForm::Auto)
    }

    /// Write the MDP file in the given form, atomically.
    pub fn write_npz_as(&self, path: &Path, form: MdpForm) -> Result<()> {
        let (n, na) = (self.n_states(), self.n_actions());
        let dense = match form {
            MdpForm::Dense => true,
            MdpForm::Sparse => false,
            MdpForm::Auto => n.saturating_mul(n).saturating_mul(na) <= DENSE_MAX,
        };
        write_npz(path, |o| {
            if dense {
                o.add("transition_matrix", &self.transitions.to_dense())?;
            } else {
                let t = &self.transitions;
                let (rs, next, prob) = t.csr();
                let mut from = Vec::with_capacity(t.nnz());
                let mut action = Vec::with_capacity(t.nnz());
                for r in 0..n * na {
                    for _ in rs[r]..rs[r + 1] {
                        from.push((r / na) as i64);
                        action.push((r % na) as i64);
                    }
                }
                o.add_scalar("n_states", n as i64)?;
                o.add_scalar("n_actions", na as i64)?;
                o.add("transition_from", &Array1::from(from))?;
                o.add("transition_action", &Array1::from(action))?;
                o.add(
                    "transition_to",
                    &Array1::from_iter(next.iter().map(|&j| j as i64)),
                )?;
                o.add("transition_prob", &ndarray::ArrayView1::from(prob))?;
            }
            if let Features::Dense(f) = &self.features {
                o.add("observation_matrix", f)?;
            }
            if let Some(r) = &self.reward {
                o.add("reward_matrix", r)?;
            }
            o.add("initial_state_dist", &self.initial)?;
            if let Some(h) = self.horizon {
                o.add_scalar("horizon", h as i64)?;
            }
            o.add_scalar("discount", self.discount)
        })
    }
}

/// The COO triples straight from a read-only map of the file, when all four are stored
/// uncompressed as 1-D little-endian int64 / float64 (as numpy's `savez` and `irl` write
/// them): no copy of the file, a visible share of a small `irl plan`
/// (docs/design/defaults.md). `None`: read them the general way.
fn mapped_coo(path: &Path, n: usize, na: usize) -> Option<Result<Transitions>> {
    let m = crate::io::MappedNpz::open(path)?;
    let (b'i', from) = m.vector("transition_from")? else {
        return None;
    };
    let (b'i', action) = m.vector("transition_action")? else {
        return None;
    };
    let (b'i', to) = m.vector("transition_to")? else {
        return None;
    };
    let (b'f', prob) = m.vector("transition_prob")? else {
        return None;
    };
    let word = |b: &[u8], k: usize| -> [u8; 8] { b[8 * k..8 * k + 8].try_into().expect("8 bytes") };
    let lens = [
        from.len() / 8,
        action.len() / 8,
        to.len() / 8,
        prob.len() / 8,
    ];
    let coo = Coo {
        from: |k| i64::from_le_bytes(word(from, k)),
        action: |k| i64::from_le_bytes(word(action, k)),
        to: |k| i64::from_le_bytes(word(to, k)),
        prob: |k| f64::from_le_bytes(word(prob, k)),
    };
    Some(Transitions::from_coo_with(n, na, lens, coo, None))
}

/// A probability vector of length `n`: finite, non-negative, summing to 1 within 1e-8.
/// The message names `key` and the first offending index.
pub fn check_distribution(key: &str, p: Option<&[f64]>, n: usize) -> Result<()> {
    let p = p.ok_or_else(|| Error::invalid(format!("key `{key}`: not contiguous")))?;
    if p.len() != n {
        return Err(Error::invalid(format!(
            "key `{key}`: length {}, expected one entry per state ({n})",
            p.len()
        )));
    }
    if let Some((i, v)) = p
        .iter()
        .enumerate()
        .find(|(_, v)| !(v.is_finite() && **v >= 0.0))
    {
        return Err(Error::invalid(format!(
            "key `{key}`: entry {i} is {v}, expected a non-negative probability"
        )));
    }
    let sum: f64 = p.iter().sum();
    if (sum - 1.0).abs() > ROW_SUM_TOL {
        return Err(Error::invalid(format!(
            "key `{key}`: sums to {sum}, expected 1 (within {ROW_SUM_TOL:e})"
        )));
    }
    Ok(())
}

/// A reward vector of length `n`, every entry finite. The message names `what`.
pub fn check_reward(what: &str, r: Option<&[f64]>, n: usize) -> Result<()> {
    let r = r.ok_or_else(|| Error::invalid(format!("{what}: not contiguous")))?;
    if r.len() != n {
        return Err(Error::invalid(format!(
            "key `{what}`: length {}, expected one entry per state ({n})",
            r.len()
        )));
    }
    if let Some((i, v)) = r.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(Error::invalid(format!(
            "key `{what}`: entry {i} is {v}, expected a finite number"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    fn two_state() -> Mdp {
        let t = Transitions::from_rows(2, 2, |s, a, out| {
            if a == 0 {
                out.push((s as u32, 1.0));
            } else {
                out.push((0, 0.3));
                out.push((1, 0.7));
            }
        })
        .unwrap();
        let mut m = Mdp::new(t, array![0.25, 0.75]).unwrap();
        m.reward = Some(array![1.0, -2.0]);
        m.horizon = Some(5);
        m.discount = 0.9;
        m
    }

    #[test]
    fn coo_sorted_unsorted_and_duplicates_agree() {
        let dense = two_state().transitions;
        // unsorted, with a duplicate split of P(1 | 1, 1) = 0.7 into 0.5 + 0.2 and an explicit zero
        let from = [1, 0, 1, 0, 1, 0, 1, 1];
        let act = [1, 1, 1, 0, 0, 1, 1, 0];
        let to = [1, 1, 0, 0, 1, 0, 1, 0];
        let prob = [0.5, 0.7, 0.3, 1.0, 1.0, 0.3, 0.2, 0.0];
        let t = Transitions::from_coo(2, 2, &from, &act, &to, &prob).unwrap();
        assert_eq!(t, dense);
        assert_eq!(t.to_dense(), dense.to_dense());
        let t2 = Transitions::from_dense(dense.to_dense().view()).unwrap();
        assert_eq!(t2, dense);
        // canonical order (the linear path): rows in order, successors increasing, no zeros
        let (rs, next, probs) = dense.csr();
        let (mut from, mut act) = (vec![], vec![]);
        for r in 0..4 {
            for _ in rs[r]..rs[r + 1] {
                from.push(r as i64 / 2);
                act.push(r as i64 % 2);
            }
        }
        let to: Vec<i64> = next.iter().map(|&j| j as i64).collect();
        let t3 = Transitions::from_coo(2, 2, &from, &act, &to, probs).unwrap();
        assert_eq!(t3, dense);
    }

    #[test]
    fn coo_errors_name_key_and_index() {
        let e = Transitions::from_coo(2, 1, &[0, 1], &[0, 0], &[0, 2], &[1.0, 1.0])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`transition_to`") && e.contains("entry 1"),
            "{e}"
        );
        let e = Transitions::from_coo(2, 1, &[0, 1, 1], &[0, 0, 0], &[0, 1, 0], &[1.0, 1.0, 0.5])
            .unwrap_err()
            .to_string();
        assert!(e.contains("s = 1, a = 0") && e.contains("1.5"), "{e}");
        let e = Transitions::from_coo(2, 1, &[0], &[0], &[0], &[1.0])
            .unwrap_err()
            .to_string();
        assert!(e.contains("s = 1, a = 0") && e.contains("sums to 0"), "{e}");
        // canonical input (no duplicates, in order) is checked as strictly
        let e = Transitions::from_coo(2, 1, &[0, 0, 1], &[0, 0, 0], &[0, 1, 1], &[1.0, 0.5, 1.0])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("s = 0, a = 0") && e.contains("sums to 1.5"),
            "{e}"
        );
        let e = Transitions::from_coo(2, 1, &[0, 1], &[0, 0], &[0, 1], &[1.0, 0.75])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("s = 1, a = 0") && e.contains("sums to 0.75"),
            "{e}"
        );
    }

    #[test]
    fn incoming_is_the_transpose() {
        let m = two_state();
        let inc = m.transitions.incoming();
        let p = m.transitions.to_dense();
        for j in 0..2 {
            let mut col = [[0.0; 2]; 2];
            for k in inc.start[j]..inc.start[j + 1] {
                let r = inc.row[k] as usize;
                col[r / 2][r % 2] += inc.prob[k];
            }
            for s in 0..2 {
                for a in 0..2 {
                    assert_eq!(col[s][a], p[[s, a, j]]);
                }
            }
        }
    }

    #[test]
    fn npz_round_trip_both_forms() {
        let dir = tempfile::tempdir().unwrap();
        let m = two_state();
        for form in [MdpForm::Dense, MdpForm::Sparse, MdpForm::Auto] {
            let p = dir.path().join("m.npz");
            m.write_npz_as(&p, form).unwrap();
            let r = Mdp::read_npz(&p).unwrap();
            assert_eq!(r.transitions, m.transitions);
            assert_eq!(r.initial, m.initial);
            assert_eq!(r.reward, m.reward);
            assert_eq!(r.horizon, Some(5));
            assert_eq!(r.discount, 0.9);
            assert_eq!(r.features, Features::OneHot(2));
        }
    }

    /// Sparse files as `irl` and numpy write them are read in place from a map; other
    /// layouts (compressed, int32) the general way, with the same result and the same errors.
    #[test]
    fn mapped_and_general_sparse_reads_agree() {
        let dir = tempfile::tempdir().unwrap();
        let m = two_state();
        let p = dir.path().join("m.npz");
        m.write_npz_as(&p, MdpForm::Sparse).unwrap();
        let mapped = crate::io::MappedNpz::open(&p).unwrap();
        assert_eq!(mapped.vector("transition_from").unwrap().0, b'i');
        assert_eq!(mapped.vector("transition_prob").unwrap().0, b'f');
        assert!(mapped.vector("n_states").is_none(), "0-d is not a vector");
        assert!(mapped_coo(&p, 2, 2).is_some());
        // the same triples as int32: not mappable, read the general way
        let (rs, next, probs) = m.transitions.csr();
        let (mut from, mut act) = (vec![], vec![]);
        for r in 0..4 {
            for _ in rs[r]..rs[r + 1] {
                from.push(r as i32 / 2);
                act.push(r as i32 % 2);
            }
        }
        let to: Vec<i32> = next.iter().map(|&j| j as i32).collect();
        let q = dir.path().join("m32.npz");
        write_npz(&q, |o| {
            o.add_scalar("n_states", 2i64)?;
            o.add_scalar("n_actions", 2i64)?;
            o.add("transition_from", &Array1::from(from.clone()))?;
            o.add("transition_action", &Array1::from(act.clone()))?;
            o.add("transition_to", &Array1::from(to.clone()))?;
            o.add("transition_prob", &Array1::from(probs.to_vec()))?;
            o.add("initial_state_dist", &m.initial)
        })
        .unwrap();
        assert!(mapped_coo(&q, 2, 2).is_none());
        assert_eq!(Mdp::read_npz(&q).unwrap().transitions, m.transitions);
        assert_eq!(Mdp::read_npz(&p).unwrap().transitions, m.transitions);
        // an out-of-range successor: the same message either way
        let bad = |path: &Path, to: Vec<i64>| {
            write_npz(path, |o| {
                o.add_scalar("n_states", 2i64)?;
                o.add_scalar("n_actions", 2i64)?;
                o.add(
                    "transition_from",
                    &Array1::from(from.iter().map(|&x| x as i64).collect::<Vec<_>>()),
                )?;
                o.add(
                    "transition_action",
                    &Array1::from(act.iter().map(|&x| x as i64).collect::<Vec<_>>()),
                )?;
                o.add("transition_to", &Array1::from(to))?;
                o.add("transition_prob", &Array1::from(probs.to_vec()))?;
                o.add("initial_state_dist", &m.initial)
            })
            .unwrap();
            Mdp::read_npz(path).unwrap_err().to_string()
        };
        let mut to64: Vec<i64> = to.iter().map(|&x| x as i64).collect();
        to64[1] = 7;
        let e = bad(&dir.path().join("bad.npz"), to64);
        assert!(
            e.contains("`transition_to`") && e.contains("entry 1") && e.contains("bad.npz"),
            "{e}"
        );
    }
}
