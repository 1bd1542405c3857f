//! Demonstrations: one trajectory dataset type for every learner, its npz file (the layout of
//! the Python `imitation` library), validation against a tabular MDP, and sampling from
//! teachers.
//!
//! A dataset holds `n` trajectories; trajectory `i` takes `T_i` actions and has `T_i + 1`
//! observations. Observations are tabular state indices or real vectors, actions discrete
//! indices or real vectors, so the tabular learners and the simulator-based ones (behaviour
//! cloning, GAIL, AIRL) read the same files.
//!
//! File layout (imitation's npz path): `obs` and `acts` concatenated over trajectories,
//! `indices` the split points into `acts` (cumulative lengths without the last), `terminal`
//! one flag per trajectory, optional `rews` (one per action), and `infos`, which we write as an
//! int64 zero per action (imitation's loader needs the key and splits it like `acts`) and
//! never read (imitation writes it as a pickled object array, which `ndarray-npy` cannot read).
//! Our own extension, optional: `terminated` and `truncated`, one bool per trajectory, how each
//! ended (imitation's reader ignores them). imitation's `terminal` marks every episode that
//! ended, a time-limit end or a cut as much as a fall, so it cannot tell them apart.
//!
//! Sampling is reproducible regardless of the number of threads: episode `e` draws from its
//! own ChaCha8 stream `e` of the seed.

use std::path::Path;

use ndarray::{Array1, Array2, Array3, ArrayView2, Axis, Ix1, Ix2, IxDyn};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::io::{NpzIn, write_npz};
use crate::mdp::Mdp;
use crate::progress::Progress;

/// The observations of a dataset, all trajectories concatenated.
#[derive(Clone, Debug, PartialEq)]
pub enum Observations {
    /// Tabular state indices.
    States(Vec<usize>),
    /// Real vectors, one row per observation.
    Vectors(Array2<f64>),
}

impl Observations {
    /// Number of observations.
    pub fn len(&self) -> usize {
        match self {
            Observations::States(v) => v.len(),
            Observations::Vectors(m) => m.nrows(),
        }
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The actions of a dataset, all trajectories concatenated.
#[derive(Clone, Debug, PartialEq)]
pub enum Actions {
    /// Discrete action indices.
    Discrete(Vec<usize>),
    /// Real vectors, one row per action.
    Continuous(Array2<f64>),
}

impl Actions {
    /// Number of actions.
    pub fn len(&self) -> usize {
        match self {
            Actions::Discrete(v) => v.len(),
            Actions::Continuous(m) => m.nrows(),
        }
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// How each trajectory of a dataset ended: by the task's termination (`terminated`), by a time
/// limit or a cut (`truncated`), or neither (it was still going: an episode in progress).
#[derive(Clone, Debug, PartialEq)]
pub struct Ends {
    /// Per trajectory: it ended in a terminal state.
    pub terminated: Vec<bool>,
    /// Per trajectory: it was cut short of a terminal state.
    pub truncated: Vec<bool>,
}

/// A set of trajectories (demonstrations).
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectories {
    obs: Observations,
    acts: Actions,
    /// `starts[i] .. starts[i + 1]` are trajectory i's actions; its observations are
    /// `starts[i] + i ..= starts[i + 1] + i`.
    starts: Vec<usize>,
    terminal: Vec<bool>,
    /// How each trajectory ended, when recorded (keys `terminated`, `truncated`).
    ends: Option<Ends>,
    rews: Option<Vec<f64>>,
    /// Where the data came from (a path), for error messages.
    source: String,
}

impl Trajectories {
    /// Assemble a dataset from concatenated observations and actions and the number of actions
    /// of each trajectory. Checks that the pieces agree (T_i + 1 observations per trajectory,
    /// one flag per trajectory, one reward per action, finite values).
    pub fn new(
        obs: Observations,
        acts: Actions,
        lengths: &[usize],
        terminal: Vec<bool>,
        rews: Option<Vec<f64>>,
    ) -> Result<Self> {
        let mut starts = Vec::with_capacity(lengths.len() + 1);
        starts.push(0);
        for &l in lengths {
            starts.push(starts[starts.len() - 1] + l);
        }
        let t = Trajectories {
            obs,
            acts,
            starts,
            terminal,
            ends: None,
            rews,
            source: "demonstrations".into(),
        };
        t.check_shapes()?;
        Ok(t)
    }

    fn err(&self, key: &str, msg: impl std::fmt::Display) -> Error {
        Error::invalid(format!("{}: key `{key}`: {msg}", self.source))
    }

    fn check_shapes(&self) -> Result<()> {
        let n = self.n_traj();
        if n == 0 {
            return Err(Error::invalid(format!(
                "{}: no trajectories (a dataset needs at least one)",
                self.source
            )));
        }
        let n_acts = self.starts[n];
        if self.acts.len() != n_acts {
            return Err(self.err(
                "acts",
                format!(
                    "{} actions, but `indices` implies {n_acts} (the last split point must not exceed the number of actions)",
                    self.acts.len()
                ),
            ));
        }
        if self.obs.len() != n_acts + n {
            return Err(self.err(
                "obs",
                format!(
                    "{} observations, expected {} (one more than the actions in each of the {n} trajectories)",
                    self.obs.len(),
                    n_acts + n
                ),
            ));
        }
        if self.terminal.len() != n {
            return Err(self.err(
                "terminal",
                format!(
                    "{} flags, expected one per trajectory ({n})",
                    self.terminal.len()
                ),
            ));
        }
        if let Some(e) = &self.ends {
            for (key, v) in [("terminated", &e.terminated), ("truncated", &e.truncated)] {
                if v.len() != n {
                    return Err(self.err(
                        key,
                        format!("{} flags, expected one per trajectory ({n})", v.len()),
                    ));
                }
            }
            if let Some(i) = (0..n).find(|&i| e.terminated[i] && e.truncated[i]) {
                return Err(self.err(
                    "truncated",
                    format!("index {i}: trajectory {i} is both terminated and truncated"),
                ));
            }
        }
        if let Some(r) = &self.rews {
            if r.len() != n_acts {
                return Err(self.err(
                    "rews",
                    format!("{} rewards, expected one per action ({n_acts})", r.len()),
                ));
            }
            if let Some(i) = r.iter().position(|v| !v.is_finite()) {
                return Err(self.err(
                    "rews",
                    format!("entry {i} is {}, expected a finite number", r[i]),
                ));
            }
        }
        if let Observations::Vectors(m) = &self.obs
            && let Some(i) = m.iter().position(|v| !v.is_finite())
        {
            let (row, col) = (i / m.ncols().max(1), i % m.ncols().max(1));
            return Err(self.err(
                "obs",
                format!(
                    "observation {row} component {col} is {}, expected a finite number",
                    m[[row, col]]
                ),
            ));
        }
        if let Actions::Continuous(m) = &self.acts
            && let Some(i) = m.iter().position(|v| !v.is_finite())
        {
            let (row, col) = (i / m.ncols().max(1), i % m.ncols().max(1));
            return Err(self.err(
                "acts",
                format!(
                    "action {row} component {col} is {}, expected a finite number",
                    m[[row, col]]
                ),
            ));
        }
        Ok(())
    }

    /// The trajectories `idx` (in that order), as a dataset of their own with the same source.
    pub fn subset(&self, idx: &[usize]) -> Result<Self> {
        let obs_range = |i: usize| self.starts[i] + i..=self.starts[i + 1] + i;
        let act_range = |i: usize| self.starts[i]..self.starts[i + 1];
        let obs = match &self.obs {
            Observations::States(v) => {
                Observations::States(idx.iter().flat_map(|&i| v[obs_range(i)].to_vec()).collect())
            }
            Observations::Vectors(m) => {
                let rows: Vec<usize> = idx.iter().flat_map(|&i| obs_range(i)).collect();
                Observations::Vectors(m.select(ndarray::Axis(0), &rows))
            }
        };
        let rows: Vec<usize> = idx.iter().flat_map(|&i| act_range(i)).collect();
        let acts = match &self.acts {
            Actions::Discrete(v) => Actions::Discrete(rows.iter().map(|&k| v[k]).collect()),
            Actions::Continuous(m) => Actions::Continuous(m.select(ndarray::Axis(0), &rows)),
        };
        let lengths: Vec<usize> = idx.iter().map(|&i| self.len_of(i)).collect();
        let terminal = idx.iter().map(|&i| self.terminal[i]).collect();
        let rews = self
            .rews
            .as_ref()
            .map(|r| rows.iter().map(|&k| r[k]).collect());
        let mut t = Trajectories::new(obs, acts, &lengths, terminal, rews)?;
        t.source = self.source.clone();
        t.ends = self.ends.as_ref().map(|e| Ends {
            terminated: idx.iter().map(|&i| e.terminated[i]).collect(),
            truncated: idx.iter().map(|&i| e.truncated[i]).collect(),
        });
        Ok(t)
    }

    /// Number of trajectories.
    pub fn n_traj(&self) -> usize {
        self.starts.len() - 1
    }

    /// Total number of actions over all trajectories.
    pub fn n_actions_total(&self) -> usize {
        self.starts[self.n_traj()]
    }

    /// Number of actions of trajectory `i`.
    pub fn len_of(&self, i: usize) -> usize {
        self.starts[i + 1] - self.starts[i]
    }

    /// The longest trajectory's number of actions.
    pub fn max_len(&self) -> usize {
        (0..self.n_traj())
            .map(|i| self.len_of(i))
            .max()
            .unwrap_or(0)
    }

    /// All observations.
    pub fn observations(&self) -> &Observations {
        &self.obs
    }

    /// All actions.
    pub fn actions(&self) -> &Actions {
        &self.acts
    }

    /// Per-trajectory terminal flags.
    pub fn terminal(&self) -> &[bool] {
        &self.terminal
    }

    /// How each trajectory ended, when the file records it (`terminated`, `truncated`).
    pub fn ends(&self) -> Option<&Ends> {
        self.ends.as_ref()
    }

    /// The same trajectories with how each ended recorded (checked: one flag per trajectory,
    /// none both terminated and truncated).
    pub fn with_ends(mut self, ends: Ends) -> Result<Self> {
        self.ends = Some(ends);
        self.check_shapes()?;
        Ok(self)
    }

    /// Per-action rewards, when recorded.
    pub fn rewards(&self) -> Option<&[f64]> {
        self.rews.as_deref()
    }

    /// Where the data came from (a path, or "demonstrations").
    pub fn source(&self) -> &str {
        &self.source
    }

    /// Trajectory `i`'s tabular states (T_i + 1 of them); `None` for vector observations.
    pub fn states(&self, i: usize) -> Option<&[usize]> {
        match &self.obs {
            Observations::States(s) => Some(&s[self.starts[i] + i..=self.starts[i + 1] + i]),
            Observations::Vectors(_) => None,
        }
    }

    /// Trajectory `i`'s discrete actions (T_i of them); `None` for continuous actions.
    pub fn discrete_actions(&self, i: usize) -> Option<&[usize]> {
        match &self.acts {
            Actions::Discrete(a) => Some(&a[self.starts[i]..self.starts[i + 1]]),
            Actions::Continuous(_) => None,
        }
    }

    /// Trajectory `i`'s observation rows (vector observations only).
    pub fn obs_rows(&self, i: usize) -> Option<ArrayView2<'_, f64>> {
        match &self.obs {
            Observations::Vectors(m) => {
                Some(m.slice(ndarray::s![self.starts[i] + i..=self.starts[i + 1] + i, ..]))
            }
            Observations::States(_) => None,
        }
    }

    /// Trajectory `i`'s action rows (continuous actions only).
    pub fn act_rows(&self, i: usize) -> Option<ArrayView2<'_, f64>> {
        match &self.acts {
            Actions::Continuous(m) => {
                Some(m.slice(ndarray::s![self.starts[i]..self.starts[i + 1], ..]))
            }
            Actions::Discrete(_) => None,
        }
    }

    /// Read an npz in imitation's layout (`obs`, `acts`, `indices`, `terminal`, optional
    /// `rews`; `infos` is ignored). Integer 1-d `obs` are tabular states, float `obs` vectors
    /// (trailing dimensions flattened); likewise for `acts`.
    pub fn read(path: &Path) -> Result<Self> {
        let mut f = NpzIn::open(path)?;
        let obs = read_obs(&mut f)?;
        let acts = read_acts(&mut f)?;
        let n_acts = acts.len();
        let indices: Array1<i64> = f.i64_array::<Ix1>("indices")?;
        let mut lengths = Vec::with_capacity(indices.len() + 1);
        let mut prev = 0i64;
        for (i, &v) in indices.iter().enumerate() {
            if v < prev || v as usize > n_acts {
                return Err(f.err(
                    "indices",
                    format!(
                        "entry {i} is {v}: split points must be non-decreasing and within 0..={n_acts} (the number of actions)"
                    ),
                ));
            }
            lengths.push((v - prev) as usize);
            prev = v;
        }
        lengths.push(n_acts - prev as usize);
        let terminal: Vec<bool> = if f.has("terminal") {
            f.bool_array::<Ix1>("terminal")?.to_vec()
        } else {
            vec![true; lengths.len()]
        };
        let rews = if f.has("rews") {
            Some(f.f64_array::<Ix1>("rews")?.to_vec())
        } else {
            None
        };
        let ends = if f.has("terminated") {
            let terminated = f.bool_array::<Ix1>("terminated")?.to_vec();
            let truncated = if f.has("truncated") {
                f.bool_array::<Ix1>("truncated")?.to_vec()
            } else {
                terminated.iter().map(|t| !t).collect()
            };
            Some(Ends {
                terminated,
                truncated,
            })
        } else {
            None
        };
        let mut t = Trajectories {
            obs,
            acts,
            starts: Vec::new(),
            terminal,
            ends,
            rews,
            source: path.display().to_string(),
        };
        t.starts.push(0);
        for &l in &lengths {
            t.starts.push(t.starts[t.starts.len() - 1] + l);
        }
        t.check_shapes()?;
        Ok(t)
    }

    /// Write the npz (atomically) so that `imitation.data.serialize.load` reads it.
    pub fn write(&self, path: &Path) -> Result<()> {
        let n = self.n_traj();
        let indices: Array1<i64> = self.starts[1..n].iter().map(|&v| v as i64).collect();
        write_npz(path, |o| {
            match &self.obs {
                Observations::States(s) => {
                    o.add("obs", &s.iter().map(|&v| v as i64).collect::<Array1<i64>>())?
                }
                Observations::Vectors(m) => o.add("obs", m)?,
            }
            match &self.acts {
                Actions::Discrete(a) => o.add(
                    "acts",
                    &a.iter().map(|&v| v as i64).collect::<Array1<i64>>(),
                )?,
                Actions::Continuous(m) => o.add("acts", m)?,
            }
            o.add("indices", &indices)?;
            o.add("terminal", &Array1::from(self.terminal.clone()))?;
            if let Some(e) = &self.ends {
                o.add("terminated", &Array1::from(e.terminated.clone()))?;
                o.add("truncated", &Array1::from(e.truncated.clone()))?;
            }
            if let Some(r) = &self.rews {
                o.add("rews", &Array1::from(r.clone()))?;
            }
            o.add("infos", &Array1::<i64>::zeros(self.n_actions_total()))
        })
    }

    /// Check that the dataset fits a tabular MDP: tabular states below S, discrete actions
    /// below A, and (for a finite horizon H) no trajectory longer than H actions.
    pub fn validate_tabular(&self, mdp: &Mdp, horizon: Option<usize>) -> Result<()> {
        let (ns, na) = (mdp.n_states(), mdp.n_actions());
        let states = match &self.obs {
            Observations::States(s) => s,
            Observations::Vectors(m) => {
                return Err(self.err(
                    "obs",
                    format!(
                        "vector observations (shape [{}, {}]), but a tabular MDP needs integer state indices",
                        m.nrows(),
                        m.ncols()
                    ),
                ));
            }
        };
        let acts = match &self.acts {
            Actions::Discrete(a) => a,
            Actions::Continuous(m) => {
                return Err(self.err(
                    "acts",
                    format!(
                        "continuous actions (shape [{}, {}]), but a tabular MDP needs integer action indices",
                        m.nrows(),
                        m.ncols()
                    ),
                ));
            }
        };
        if let Some(i) = states.iter().position(|&s| s >= ns) {
            return Err(self.err(
                "obs",
                format!(
                    "entry {i} is state {}, but the MDP has {ns} states (expected 0..{ns})",
                    states[i]
                ),
            ));
        }
        if let Some(i) = acts.iter().position(|&a| a >= na) {
            return Err(self.err(
                "acts",
                format!(
                    "entry {i} is action {}, but the MDP has {na} actions (expected 0..{na})",
                    acts[i]
                ),
            ));
        }
        if let Some(h) = horizon
            && let Some(i) = (0..self.n_traj()).find(|&i| self.len_of(i) > h)
        {
            return Err(self.err(
                "indices",
                format!(
                    "trajectory {i} takes {} actions, longer than the MDP's horizon H = {h}",
                    self.len_of(i)
                ),
            ));
        }
        Ok(())
    }

    /// The empirical distribution of the first states (tabular only).
    pub fn initial_distribution(&self, n_states: usize) -> Option<Array1<f64>> {
        let mut d = Array1::zeros(n_states);
        for i in 0..self.n_traj() {
            d[self.states(i)?[0]] += 1.0;
        }
        d /= self.n_traj() as f64;
        Some(d)
    }

    /// The empirical (discounted) state occupancy: the mean over trajectories of
    /// Σ_t γ^t e_{s_t} over the observations t = 0..=T_i (all of them, as `Dcum` counts
    /// D_0..D_H), or over t = 0..T_i − 1 (the states where actions were taken) when
    /// `acting_only`. Tabular only.
    pub fn occupancy(&self, n_states: usize, gamma: f64, acting_only: bool) -> Option<Array1<f64>> {
        let mut d = Array1::zeros(n_states);
        for i in 0..self.n_traj() {
            for (x, w) in self.visits(i, gamma, acting_only)? {
                d[x] += w;
            }
        }
        d /= self.n_traj() as f64;
        Some(d)
    }

    /// Trajectory `i`'s counted states with their weights (s_t, γ^t), as [`Self::occupancy`]
    /// counts them: every observation, or the acting ones. Tabular only.
    pub fn visits(
        &self,
        i: usize,
        gamma: f64,
        acting_only: bool,
    ) -> Option<impl Iterator<Item = (usize, f64)> + '_> {
        let s = self.states(i)?;
        let s = if acting_only { &s[..s.len() - 1] } else { s };
        Some(s.iter().scan(1.0, move |w, &x| {
            let here = *w;
            *w *= gamma;
            Some((x, here))
        }))
    }
}

fn read_obs(f: &mut NpzIn) -> Result<Observations> {
    Ok(match read_column(f, "obs")? {
        Column::Indices(s) => Observations::States(s),
        Column::Rows(a) => Observations::Vectors(a),
    })
}

fn read_acts(f: &mut NpzIn) -> Result<Actions> {
    Ok(match read_column(f, "acts")? {
        Column::Indices(a) => Actions::Discrete(a),
        Column::Rows(a) => Actions::Continuous(a),
    })
}

/// `obs` or `acts`: tabular indices or real rows, as the file stores them.
enum Column {
    Indices(Vec<usize>),
    Rows(Array2<f64>),
}

fn read_column(f: &mut NpzIn, key: &str) -> Result<Column> {
    match f.i64_array::<Ix1>(key) {
        Ok(a) => Ok(Column::Indices(nonneg(f, key, &a)?)),
        // Not integers: floats (whose values must then be finite), or the integer error.
        Err(int_err) => match f.float_array::<IxDyn>(key) {
            Ok(a) => {
                let a = f.finite(key, a)?;
                Ok(Column::Rows(as_rows(f, key, a)?))
            }
            Err(_) => Err(int_err),
        },
    }
}

fn nonneg(f: &NpzIn, key: &str, a: &Array1<i64>) -> Result<Vec<usize>> {
    if let Some(i) = a.iter().position(|&v| v < 0) {
        return Err(f.err(
            key,
            format!("entry {i} is {}, expected a non-negative index", a[i]),
        ));
    }
    Ok(a.iter().map(|&v| v as usize).collect())
}

/// A float array as rows: (N,) → (N, 1), (N, d1, d2, ...) → (N, d1·d2·...).
fn as_rows(f: &NpzIn, key: &str, a: ndarray::ArrayD<f64>) -> Result<Array2<f64>> {
    if a.ndim() == 0 {
        return Err(f.err(
            key,
            "expected an array with one row per step, found a scalar",
        ));
    }
    let n = a.shape()[0];
    let d: usize = a.shape()[1..].iter().product();
    let a = a.as_standard_layout().into_owned();
    Array2::from_shape_vec((n, d), a.into_raw_vec_and_offset().0)
        .map_err(|e| f.err(key, format!("cannot view as rows: {e}")))
}

/// A tabular policy π_t(a | s): stationary (one S×A table) or time-dependent (H tables; step t
/// uses table min(t, H − 1)).
#[derive(Clone, Debug, PartialEq)]
pub struct TabularPolicy {
    probs: Array3<f64>,
}

impl TabularPolicy {
    /// A stationary policy from an S×A table.
    pub fn stationary(p: Array2<f64>) -> Result<Self> {
        let (s, a) = p.dim();
        Self::time_varying(
            p.into_shape_with_order((1, s, a))
                .map_err(|e| Error::Numeric(e.to_string()))?,
        )
    }

    /// A time-dependent policy from an H×S×A table. Every row must be a distribution
    /// (entries in [0, 1], summing to 1 within 1e-6).
    pub fn time_varying(p: Array3<f64>) -> Result<Self> {
        let (h, s, a) = p.dim();
        if h == 0 || s == 0 || a == 0 {
            return Err(Error::invalid(format!(
                "policy table of shape [{h}, {s}, {a}]: expected no empty axis"
            )));
        }
        for t in 0..h {
            for x in 0..s {
                let row = p.slice(ndarray::s![t, x, ..]);
                if let Some(j) = row
                    .iter()
                    .position(|v| !(v.is_finite() && (0.0..=1.0).contains(v)))
                {
                    return Err(Error::invalid(format!(
                        "policy entry [t = {t}, s = {x}, a = {j}] is {}, expected a probability in [0, 1]",
                        row[j]
                    )));
                }
                let sum = row.sum();
                if (sum - 1.0).abs() > 1e-6 {
                    return Err(Error::invalid(format!(
                        "policy row [t = {t}, s = {x}] sums to {sum}, expected 1 (within 1e-6)"
                    )));
                }
            }
        }
        Ok(TabularPolicy { probs: p })
    }

    /// The deterministic policy choosing `actions[t][s]` (one row per step; one row = stationary).
    pub fn deterministic(actions: &[Vec<usize>], n_actions: usize) -> Result<Self> {
        let h = actions.len();
        let s = actions.first().map_or(0, Vec::len);
        let mut p = Array3::zeros((h, s, n_actions));
        for (t, row) in actions.iter().enumerate() {
            for (x, &a) in row.iter().enumerate() {
                p[[t, x, a]] = 1.0;
            }
        }
        Self::time_varying(p)
    }

    /// Mix with the uniform policy: act uniformly at random with probability ε (a fallible
    /// teacher).
    pub fn with_random_actions(mut self, epsilon: f64) -> Result<Self> {
        if !(0.0..=1.0).contains(&epsilon) {
            return Err(Error::invalid(format!(
                "epsilon = {epsilon}: expected a probability in [0, 1]"
            )));
        }
        let u = 1.0 / self.n_actions() as f64;
        self.probs
            .mapv_inplace(|p| (1.0 - epsilon) * p + epsilon * u);
        Ok(self)
    }

    /// Number of tables (1 for a stationary policy).
    pub fn n_steps(&self) -> usize {
        self.probs.dim().0
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.probs.dim().1
    }

    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        self.probs.dim().2
    }

    /// The table used at step t.
    pub fn at(&self, t: usize) -> ArrayView2<'_, f64> {
        self.probs.index_axis(Axis(0), t.min(self.n_steps() - 1))
    }

    /// The whole H×S×A (or 1×S×A) table.
    pub fn table(&self) -> &Array3<f64> {
        &self.probs
    }
}

/// Draw an index from the distribution `p` (inverse CDF; `u` uniform in [0, 1)). Falls back to
/// the last index with positive mass against rounding.
#[inline]
fn draw(p: impl Iterator<Item = f64>, u: f64) -> usize {
    let mut acc = 0.0;
    let mut last = 0;
    for (i, pi) in p.enumerate() {
        if pi > 0.0 {
            last = i;
            acc += pi;
            if u < acc {
                return i;
            }
        }
    }
    last
}

/// Sample `episodes` trajectories of `length` actions from `policy` on `mdp`, starting from
/// `mdp.initial`. Episode e uses ChaCha8 stream e of `seed`, so the result does not depend on
/// the number of threads. `terminal` is set for every trajectory when `terminal` is true
/// (finite-horizon episodes end as the MDP defines); `rews` holds r(s_t) for each action when
/// `reward` is given.
#[allow(clippy::too_many_arguments)]
pub fn sample(
    mdp: &Mdp,
    policy: &TabularPolicy,
    episodes: usize,
    length: usize,
    seed: u64,
    reward: Option<&Array1<f64>>,
    terminal: bool,
    progress: &dyn Progress,
) -> Result<Trajectories> {
    let (ns, na) = (mdp.n_states(), mdp.n_actions());
    if policy.n_states() != ns || policy.n_actions() != na {
        return Err(Error::invalid(format!(
            "policy of shape [{}, {}, {}] does not fit the MDP (S = {ns}, A = {na})",
            policy.n_steps(),
            policy.n_states(),
            policy.n_actions()
        )));
    }
    if episodes == 0 {
        return Err(Error::invalid("--episodes must be at least 1"));
    }
    if let Some(r) = reward
        && r.len() != ns
    {
        return Err(Error::invalid(format!(
            "reward of length {}, expected S = {ns}",
            r.len()
        )));
    }
    // States, actions and rewards of every step, twice over while they are gathered.
    let steps = episodes as u128 * (length as u128 + 1);
    crate::mem::ensure_fits(
        crate::mem::f64_bytes(6 * steps),
        &format!("{episodes} episodes of {length} steps"),
    )?;
    progress.set_len(episodes as u64);
    let t = &mdp.transitions;
    let init = &mdp.initial;
    let one = |e: usize| -> (Vec<usize>, Vec<usize>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(e as u64);
        let mut states = Vec::with_capacity(length + 1);
        let mut acts = Vec::with_capacity(length);
        let mut s = draw(init.iter().copied(), rng.random::<f64>());
        states.push(s);
        for step in 0..length {
            let pi = policy.at(step);
            let a = draw(pi.row(s).iter().copied(), rng.random::<f64>());
            let (next, prob) = t.row(s, a);
            let k = draw(prob.iter().copied(), rng.random::<f64>());
            s = next[k] as usize;
            acts.push(a);
            states.push(s);
        }
        (states, acts)
    };
    let chunk = 256;
    let mut all: Vec<(Vec<usize>, Vec<usize>)> = Vec::with_capacity(episodes);
    for lo in (0..episodes).step_by(chunk) {
        let hi = (lo + chunk).min(episodes);
        let part: Vec<_> = if (hi - lo) * (length + 1) > 20_000 {
            (lo..hi).into_par_iter().map(one).collect()
        } else {
            (lo..hi).map(one).collect()
        };
        all.extend(part);
        progress.inc((hi - lo) as u64);
    }
    let mut obs = Vec::with_capacity(episodes * (length + 1));
    let mut acts = Vec::with_capacity(episodes * length);
    let mut rews = reward.map(|_| Vec::with_capacity(episodes * length));
    for (s, a) in &all {
        if let (Some(rw), Some(r)) = (rews.as_mut(), reward) {
            rw.extend(s[..length].iter().map(|&x| r[x]));
        }
        obs.extend_from_slice(s);
        acts.extend_from_slice(a);
    }
    Trajectories::new(
        Observations::States(obs),
        Actions::Discrete(acts),
        &vec![length; episodes],
        vec![terminal; episodes],
        rews,
    )
}

/// Read a tabular policy from `.npy`: (S, A) stationary or (H, S, A) time-dependent.
pub fn read_policy(path: &Path) -> Result<TabularPolicy> {
    let a: ndarray::ArrayD<f64> = crate::io::read_npy_f64::<IxDyn>(path)?;
    let named = |e: Error| Error::invalid(format!("{}: {e}", path.display()));
    match a.ndim() {
        2 => TabularPolicy::stationary(
            a.into_dimensionality::<Ix2>()
                .map_err(|e| Error::Numeric(e.to_string()))?,
        )
        .map_err(named),
        3 => TabularPolicy::time_varying(
            a.into_dimensionality::<ndarray::Ix3>()
                .map_err(|e| Error::Numeric(e.to_string()))?,
        )
        .map_err(named),
        n => Err(Error::invalid(format!(
            "{}: a policy is (S, A) or (H, S, A), found a {n}-dimensional array",
            path.display()
        ))),
    }
}

/// Who demonstrates.
#[derive(Clone, Debug, PartialEq)]
pub enum Teacher {
    /// The lecture's bounded teacher: soft-optimal for β·r (β the inverse temperature),
    /// planned by the causal or the maxent recursion.
    Soft {
        /// β ≥ 0: the teacher plans for β·r (β = 0: uniform actions).
        beta: f64,
        /// The soft recursion it plans with (causal or maxent).
        method: crate::plan::Method,
    },
    /// Hard-optimal: greedy for r, ties to the lowest action index.
    Optimal,
    /// Hard-optimal, but a uniformly random action with probability ε.
    Fallible {
        /// ε in [0, 1].
        epsilon: f64,
    },
    /// A given tabular policy.
    Policy(TabularPolicy),
}

impl Default for Teacher {
    fn default() -> Self {
        Teacher::Soft {
            beta: 1.0,
            method: crate::plan::Method::Causal,
        }
    }
}

/// The teacher's policy for reward `reward` on `mdp` (its horizon and discount).
pub fn teacher_policy(mdp: &Mdp, reward: &Array1<f64>, teacher: &Teacher) -> Result<TabularPolicy> {
    use crate::plan::{Keys, PlanConfig, hard_value_iteration, soft_plan_mdp};
    let n = mdp.n_states();
    if reward.len() != n {
        return Err(Error::invalid(format!(
            "reward of length {}, expected S = {n}",
            reward.len()
        )));
    }
    let hard = || -> Result<TabularPolicy> {
        let hp = hard_value_iteration(
            &mdp.transitions,
            reward.as_slice().expect("contiguous"),
            mdp.horizon,
            mdp.discount,
            1e-12,
        )?;
        let rows: Vec<Vec<usize>> = hp
            .policy
            .rows()
            .into_iter()
            .map(|r| r.iter().map(|&a| a as usize).collect())
            .collect();
        TabularPolicy::deterministic(&rows, mdp.n_actions())
    };
    match teacher {
        Teacher::Soft { beta, method } => {
            if !(beta.is_finite() && *beta >= 0.0) {
                return Err(Error::invalid(format!(
                    "beta = {beta}: expected a finite non-negative inverse temperature"
                )));
            }
            let scaled = reward * *beta;
            let cfg = PlanConfig {
                method: *method,
                keys: Keys {
                    pi: true,
                    ..Keys::NONE
                },
                ..PlanConfig::for_mdp(mdp)
            };
            let plan = soft_plan_mdp(mdp, scaled.as_slice().expect("contiguous"), &cfg)?;
            TabularPolicy::time_varying(
                plan.pi
                    .ok_or_else(|| Error::Numeric("planner returned no policy".into()))?,
            )
        }
        Teacher::Optimal => hard(),
        Teacher::Fallible { epsilon } => hard()?.with_random_actions(*epsilon),
        Teacher::Policy(p) => {
            if p.n_states() != n || p.n_actions() != mdp.n_actions() {
                return Err(Error::invalid(format!(
                    "policy of shape [{}, {}, {}] does not fit the MDP (S = {n}, A = {})",
                    p.n_steps(),
                    p.n_states(),
                    p.n_actions(),
                    mdp.n_actions()
                )));
            }
            if let Some(h) = mdp.horizon
                && p.n_steps() != 1
                && p.n_steps() < h
            {
                return Err(Error::invalid(format!(
                    "policy has {} steps, but the horizon is {h} (give (S, A) or (H, S, A))",
                    p.n_steps()
                )));
            }
            Ok(p.clone())
        }
    }
}
