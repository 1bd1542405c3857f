//! The tabular half: MDPs, soft planning, demonstrations, the tabular learners, metrics.

use std::path::PathBuf;

use ndarray::{Array1, Array2, Axis};
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use irl::demos::{Actions, Observations, TabularPolicy, Teacher, Trajectories as Demos};
use irl::plan::{FinalState, Keys, Method, PlanConfig, soft_plan};
use irl::{Features, Transitions};
use irl_deep::tabular::{TabularFit, TabularSettings};

use crate::{bad, detached, in_pool, py_anyhow, py_err};

/// A tabular MDP (interfaces §1): sparse transitions, features, initial distribution.
#[pyclass(name = "Mdp", module = "irl._irl")]
#[derive(Clone)]
pub struct PyMdp {
    pub(crate) inner: irl::Mdp,
}

fn transitions_of(obj: &Bound<'_, PyAny>) -> PyResult<Transitions> {
    if obj.hasattr("tocsr")? {
        // scipy.sparse, shape (S·A, S), row s·A + a.
        let csr = obj.call_method0("tocsr")?;
        csr.call_method0("sum_duplicates")?;
        let (rows, n): (usize, usize) = csr.getattr("shape")?.extract()?;
        let as_i64 = |key: &str| -> PyResult<Vec<i64>> {
            let a = csr.getattr(key)?.call_method1("astype", ("int64",))?;
            let a: PyReadonlyArray1<i64> = a.extract()?;
            Ok(a.as_array().to_vec())
        };
        let indptr = as_i64("indptr")?;
        let indices = as_i64("indices")?;
        let data = csr.getattr("data")?.call_method1("astype", ("float64",))?;
        let data: PyReadonlyArray1<f64> = data.extract()?;
        let data = data.as_array();
        if n == 0 || rows % n != 0 {
            return Err(bad(format!(
                "transition: a sparse matrix of shape ({rows}, {n}), expected (S·A, S)"
            )));
        }
        let na = rows / n;
        if let Some(j) = indices.iter().find(|&&j| j < 0 || j as usize >= n) {
            return Err(bad(format!(
                "transition: successor index {j}, expected one in [0, {n})"
            )));
        }
        let t = Transitions::from_rows(n, na, |s, a, out| {
            let r = s * na + a;
            for k in indptr[r] as usize..indptr[r + 1] as usize {
                out.push((indices[k] as u32, data[k]));
            }
        })
        .map_err(py_err)?;
        t.check_rows()
            .map_err(|e| bad(format!("transition: {e}")))?;
        return Ok(t);
    }
    let p: PyReadonlyArray3<f64> = obj.extract().map_err(|_| {
        bad("transition: expected a float array of shape (S, A, S) or a scipy.sparse matrix of shape (S·A, S)")
    })?;
    Transitions::from_dense(p.as_array()).map_err(|e| {
        bad(e
            .to_string()
            .replace("key `transition_matrix`", "transition"))
    })
}

#[pymethods]
impl PyMdp {
    #[new]
    #[pyo3(signature = (transition, initial, *, features=None, reward=None, horizon=None, discount=1.0))]
    fn new(
        transition: &Bound<'_, PyAny>,
        initial: PyReadonlyArray1<f64>,
        features: Option<PyReadonlyArray2<f64>>,
        reward: Option<PyReadonlyArray1<f64>>,
        horizon: Option<usize>,
        discount: f64,
    ) -> PyResult<Self> {
        let t = transitions_of(transition)?;
        let n = t.n_states();
        let mut m = irl::Mdp {
            transitions: t,
            features: Features::OneHot(n),
            initial: initial.as_array().to_owned(),
            reward: reward.map(|r| r.as_array().to_owned()),
            horizon,
            discount,
        };
        if let Some(f) = features {
            m.features = Features::Dense(f.as_array().to_owned());
        }
        m.validate().map_err(py_err)?;
        Ok(PyMdp { inner: m })
    }

    /// Read an MDP file (`.npz`, interfaces §1).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        Ok(PyMdp {
            inner: irl::Mdp::read_npz(&path).map_err(py_err)?,
        })
    }

    /// Write the MDP file (dense when S·S·A ≤ 4e6, else sparse), atomically.
    fn save(&self, path: PathBuf) -> PyResult<()> {
        self.inner.write_npz(&path).map_err(py_err)
    }

    #[getter]
    fn n_states(&self) -> usize {
        self.inner.n_states()
    }

    #[getter]
    fn n_actions(&self) -> usize {
        self.inner.n_actions()
    }

    #[getter]
    fn horizon(&self) -> Option<usize> {
        self.inner.horizon
    }

    #[setter]
    fn set_horizon(&mut self, h: Option<usize>) -> PyResult<()> {
        if h == Some(0) {
            return Err(bad("horizon 0: expected at least one step, or None"));
        }
        self.inner.horizon = h;
        Ok(())
    }

    #[getter]
    fn discount(&self) -> f64 {
        self.inner.discount
    }

    #[setter]
    fn set_discount(&mut self, g: f64) -> PyResult<()> {
        if !(0.0..=1.0).contains(&g) {
            return Err(bad(format!("discount {g}: expected a number in [0, 1]")));
        }
        self.inner.discount = g;
        Ok(())
    }

    #[getter]
    fn initial<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.initial.clone().into_pyarray(py)
    }

    /// The true reward r(s), if the MDP has one.
    #[getter]
    fn reward<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner.reward.clone().map(|r| r.into_pyarray(py))
    }

    /// The dense features (S, d), or None for one-hot (tabular) features.
    #[getter]
    fn features<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyAny>> {
        match &self.inner.features {
            Features::OneHot(_) => None,
            Features::Dense(f) => Some(f.clone().into_pyarray(py).into_any()),
        }
    }

    /// Number of stored transitions (non-zero P(s' | s, a)).
    #[getter]
    fn nnz(&self) -> usize {
        self.inner.transitions.nnz()
    }

    /// The transitions as CSR arrays (indptr, indices, data) of the (S·A, S) matrix.
    fn csr<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>) {
        let (start, next, prob) = self.inner.transitions.csr();
        let start: Vec<i64> = start.iter().map(|&v| v as i64).collect();
        let next: Vec<i64> = next.iter().map(|&v| i64::from(v)).collect();
        (
            start.into_pyarray(py).into_any(),
            next.into_pyarray(py).into_any(),
            prob.to_vec().into_pyarray(py).into_any(),
        )
    }

    /// The transitions as a dense (S, A, S) array (S²·A floats: small MDPs only).
    fn to_dense<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let (s, a) = (self.inner.n_states(), self.inner.n_actions());
        let need = s.saturating_mul(s).saturating_mul(a);
        if need > 1 << 28 {
            return Err(bad(format!(
                "to_dense: S·S·A = {need} entries is more than 2 GiB; use csr()"
            )));
        }
        Ok(self
            .inner
            .transitions
            .to_dense()
            .into_pyarray(py)
            .into_any())
    }

    fn __repr__(&self) -> String {
        let m = &self.inner;
        format!(
            "Mdp(n_states={}, n_actions={}, features={}, horizon={:?}, discount={})",
            m.n_states(),
            m.n_actions(),
            match &m.features {
                Features::OneHot(_) => "onehot".to_string(),
                Features::Dense(f) => f.ncols().to_string(),
            },
            m.horizon,
            m.discount
        )
    }
}

fn final_state_of(s: &str) -> PyResult<FinalState> {
    s.parse()
        .map_err(|e: irl::Error| bad(format!("final_state: {e}")))
}

/// Soft planning: the dict of `irl plan`'s keys.
#[pyfunction]
#[pyo3(signature = (mdp, reward, *, method="causal", horizon=None, infinite=false, discount=None, reference_policy=None, final_state="unrewarded", keys=None, tol=1e-10, quiet=true))]
#[allow(clippy::too_many_arguments)]
fn plan<'py>(
    py: Python<'py>,
    mdp: &PyMdp,
    reward: PyReadonlyArray1<'py, f64>,
    method: &str,
    horizon: Option<usize>,
    infinite: bool,
    discount: Option<f64>,
    reference_policy: Option<PyReadonlyArray2<'py, f64>>,
    final_state: &str,
    keys: Option<Vec<String>>,
    tol: f64,
    quiet: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let m = &mdp.inner;
    let method: Method = method
        .parse()
        .map_err(|e: irl::Error| bad(format!("method: {e}")))?;
    if !(tol.is_finite() && tol > 0.0) {
        return Err(bad(format!("tol {tol}: expected a positive number")));
    }
    let mut cfg = PlanConfig::for_mdp(m);
    cfg.method = method;
    cfg.tol = tol;
    cfg.final_state = final_state_of(final_state)?;
    if horizon == Some(0) {
        return Err(bad("horizon 0: expected a positive number of steps"));
    }
    if infinite {
        cfg.horizon = None;
    } else if horizon.is_some() {
        cfg.horizon = horizon;
    }
    if let Some(g) = discount {
        if !(0.0..=1.0).contains(&g) {
            return Err(bad(format!("discount {g}: expected a number in [0, 1]")));
        }
        cfg.discount = g;
    }
    cfg.keys = match &keys {
        Some(k) => Keys::parse(&k.join(",")).map_err(py_err)?,
        None if cfg.horizon.is_none() => Keys {
            d: false,
            ..Keys::ALL
        },
        None => Keys::ALL,
    };
    let reward = reward.as_array();
    let reward_owned;
    let r: &[f64] = match reward.as_slice() {
        Some(r) => r,
        None => {
            reward_owned = reward.to_vec();
            &reward_owned
        }
    };
    let reference = reference_policy.as_ref().map(|p| p.as_array());
    cfg.reference = reference;
    let init = m.initial.as_slice().unwrap_or_default();
    let plan = detached(py, quiet, "plan", |p| {
        soft_plan(&m.transitions, r, init, &cfg, p)
    })?;
    let stationary = plan.horizon.is_none();
    let d = PyDict::new(py);
    if let Some(v) = plan.v {
        if stationary {
            d.set_item("V", v.index_axis_move(Axis(0), 0).into_pyarray(py))?;
        } else {
            d.set_item("V", v.into_pyarray(py))?;
        }
    }
    for (key, x) in [("Q", plan.q), ("pi", plan.pi)] {
        if let Some(x) = x {
            if stationary {
                d.set_item(key, x.index_axis_move(Axis(0), 0).into_pyarray(py))?;
            } else {
                d.set_item(key, x.into_pyarray(py))?;
            }
        }
    }
    if let Some(x) = plan.d {
        d.set_item("D", x.into_pyarray(py))?;
    }
    if let Some(x) = plan.dcum {
        d.set_item("Dcum", x.into_pyarray(py))?;
    }
    Ok(d)
}

/// Demonstrations in imitation's layout (interfaces §3).
#[pyclass(name = "Trajectories", module = "irl._irl")]
#[derive(Clone)]
pub struct PyTrajectories {
    pub(crate) inner: Demos,
}

fn int_rows(x: &Bound<'_, PyAny>, what: &str, i: usize) -> PyResult<Option<Vec<usize>>> {
    let np = x.py().import("numpy")?;
    let a = np.call_method1("asarray", (x,))?;
    let kind: String = a.getattr("dtype")?.getattr("kind")?.extract()?;
    let ndim: usize = a.getattr("ndim")?.extract()?;
    if !(ndim == 1 && (kind == "i" || kind == "u")) {
        return Ok(None);
    }
    let a = a.call_method1("astype", ("int64",))?;
    let a: PyReadonlyArray1<i64> = a.extract()?;
    let v = a.as_array();
    if let Some((k, &bad_v)) = v.iter().enumerate().find(|(_, v)| **v < 0) {
        return Err(bad(format!(
            "{what}[{i}][{k}] = {bad_v}: expected an index ≥ 0"
        )));
    }
    Ok(Some(v.iter().map(|&x| x as usize).collect()))
}

fn float_rows(x: &Bound<'_, PyAny>, what: &str, i: usize) -> PyResult<Array2<f64>> {
    let np = x.py().import("numpy")?;
    let a = np.call_method1("asarray", (x, "float64"))?;
    let ndim: usize = a.getattr("ndim")?.extract()?;
    let a = match ndim {
        1 => a.call_method1("reshape", ((-1i64, 1i64),))?,
        2 => a,
        _ => {
            return Err(bad(format!(
                "{what}[{i}]: an array of {ndim} dimensions, expected 1 (indices) or 2 (rows)"
            )));
        }
    };
    let a: PyReadonlyArray2<f64> = a.extract()?;
    Ok(a.as_array().to_owned())
}

#[pymethods]
impl PyTrajectories {
    /// From per-trajectory arrays: `obs[i]` has T_i + 1 entries (state indices, or rows of
    /// an observation vector), `acts[i]` T_i (action indices, or rows), `terminal[i]`
    /// whether trajectory i ended in a terminal state, `rews[i]` T_i rewards; `terminated[i]`
    /// / `truncated[i]` how it ended (a termination, or a time limit or cut: the file's
    /// `terminated` / `truncated` keys, interfaces §3; `truncated` defaults to the others).
    #[new]
    #[pyo3(signature = (obs, acts, terminal=None, rews=None, terminated=None, truncated=None))]
    fn new(
        obs: &Bound<'_, PyList>,
        acts: &Bound<'_, PyList>,
        terminal: Option<Vec<bool>>,
        rews: Option<&Bound<'_, PyList>>,
        terminated: Option<Vec<bool>>,
        truncated: Option<Vec<bool>>,
    ) -> PyResult<Self> {
        let n = obs.len();
        if acts.len() != n {
            return Err(bad(format!(
                "obs has {n} trajectories, acts {}: expected one action array per trajectory",
                acts.len()
            )));
        }
        if n == 0 {
            return Err(bad("no trajectories (a dataset needs at least one)"));
        }
        let first_obs = obs.get_item(0)?;
        let first_act = acts.get_item(0)?;
        let tabular_obs = int_rows(&first_obs, "obs", 0)?.is_some();
        let discrete = int_rows(&first_act, "acts", 0)?.is_some();
        let mut lengths = Vec::with_capacity(n);
        let observations = if tabular_obs {
            let mut all = Vec::new();
            for (i, o) in obs.iter().enumerate() {
                let v = int_rows(&o, "obs", i)?.ok_or_else(|| {
                    bad(format!(
                        "obs[{i}]: expected integer state indices like obs[0]"
                    ))
                })?;
                all.extend(v);
            }
            Observations::States(all)
        } else {
            let mut rows: Vec<Array2<f64>> = Vec::with_capacity(n);
            for (i, o) in obs.iter().enumerate() {
                rows.push(float_rows(&o, "obs", i)?);
            }
            let views: Vec<_> = rows.iter().map(|r| r.view()).collect();
            Observations::Vectors(
                ndarray::concatenate(Axis(0), &views)
                    .map_err(|_| bad("obs: trajectories with different observation sizes"))?,
            )
        };
        let actions = if discrete {
            let mut all = Vec::new();
            for (i, a) in acts.iter().enumerate() {
                let v = int_rows(&a, "acts", i)?.ok_or_else(|| {
                    bad(format!(
                        "acts[{i}]: expected integer action indices like acts[0]"
                    ))
                })?;
                lengths.push(v.len());
                all.extend(v);
            }
            Actions::Discrete(all)
        } else {
            let mut rows: Vec<Array2<f64>> = Vec::with_capacity(n);
            for (i, a) in acts.iter().enumerate() {
                let r = float_rows(&a, "acts", i)?;
                lengths.push(r.nrows());
                rows.push(r);
            }
            let views: Vec<_> = rows.iter().map(|r| r.view()).collect();
            Actions::Continuous(
                ndarray::concatenate(Axis(0), &views)
                    .map_err(|_| bad("acts: trajectories with different action sizes"))?,
            )
        };
        let terminal = terminal.unwrap_or_else(|| vec![true; n]);
        let rews = match rews {
            None => None,
            Some(r) => {
                let mut all = Vec::new();
                for (i, x) in r.iter().enumerate() {
                    let v = float_rows(&x, "rews", i)?;
                    all.extend(v.iter().copied());
                }
                Some(all)
            }
        };
        let mut inner =
            Demos::new(observations, actions, &lengths, terminal, rews).map_err(py_err)?;
        match (terminated, truncated) {
            (Some(terminated), truncated) => {
                let truncated =
                    truncated.unwrap_or_else(|| terminated.iter().map(|t| !t).collect());
                inner = inner
                    .with_ends(irl::demos::Ends {
                        terminated,
                        truncated,
                    })
                    .map_err(py_err)?;
            }
            (None, Some(_)) => return Err(bad("truncated needs terminated beside it")),
            (None, None) => {}
        }
        Ok(PyTrajectories { inner })
    }

    /// Read a demonstrations file (`.npz`, imitation's layout).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        Ok(PyTrajectories {
            inner: Demos::read(&path).map_err(py_err)?,
        })
    }

    /// From imitation's `Trajectory` / `TrajectoryWithRew` objects (anything with `obs`,
    /// `acts`, `terminal` and, optionally, `rews`): what imitation loads from its datasets.
    #[staticmethod]
    fn from_imitation(trajs: &Bound<'_, PyAny>) -> PyResult<Self> {
        let py = trajs.py();
        let (obs, acts) = (PyList::empty(py), PyList::empty(py));
        let rews = PyList::empty(py);
        let mut terminal = Vec::new();
        let mut all_rews = true;
        for (i, t) in trajs.try_iter()?.enumerate() {
            let t = t?;
            let get = |k: &str| {
                t.getattr(k).map_err(|_| {
                    bad(format!(
                        "trajectory {i}: no attribute `{k}` (expected imitation's Trajectory)"
                    ))
                })
            };
            obs.append(get("obs")?)?;
            acts.append(get("acts")?)?;
            terminal.push(get("terminal")?.is_truthy()?);
            match t.getattr("rews") {
                Ok(r) if !r.is_none() => rews.append(r)?,
                _ => all_rews = false,
            }
        }
        PyTrajectories::new(
            &obs,
            &acts,
            Some(terminal),
            all_rews.then_some(&rews),
            None,
            None,
        )
    }

    /// Write the demonstrations file, atomically.
    fn save(&self, path: PathBuf) -> PyResult<()> {
        self.inner.write(&path).map_err(py_err)
    }

    fn __len__(&self) -> usize {
        self.inner.n_traj()
    }

    /// Trajectory i's observations: state indices (T_i + 1,) or rows (T_i + 1, d).
    fn obs<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyAny>> {
        self.check(i)?;
        Ok(match self.inner.states(i) {
            Some(s) => s
                .iter()
                .map(|&v| v as i64)
                .collect::<Vec<i64>>()
                .into_pyarray(py)
                .into_any(),
            None => self
                .inner
                .obs_rows(i)
                .map(|r| r.to_owned())
                .unwrap_or_default()
                .into_pyarray(py)
                .into_any(),
        })
    }

    /// Trajectory i's actions: indices (T_i,) or rows (T_i, k).
    fn acts<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyAny>> {
        self.check(i)?;
        Ok(match self.inner.discrete_actions(i) {
            Some(a) => a
                .iter()
                .map(|&v| v as i64)
                .collect::<Vec<i64>>()
                .into_pyarray(py)
                .into_any(),
            None => self
                .inner
                .act_rows(i)
                .map(|r| r.to_owned())
                .unwrap_or_default()
                .into_pyarray(py)
                .into_any(),
        })
    }

    /// Trajectory i's rewards (T_i,), if the dataset has them.
    fn rews<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        self.check(i)?;
        let (lo, hi) = self.span(i);
        Ok(self
            .inner
            .rewards()
            .map(|r| r[lo..hi].to_vec().into_pyarray(py)))
    }

    /// Whether each trajectory ended in a terminal state.
    #[getter]
    fn terminal(&self) -> Vec<bool> {
        self.inner.terminal().to_vec()
    }

    /// Whether each trajectory ended by termination, when recorded (the `terminated` key).
    #[getter]
    fn terminated(&self) -> Option<Vec<bool>> {
        self.inner.ends().map(|e| e.terminated.clone())
    }

    fn __repr__(&self) -> String {
        format!(
            "Trajectories({} trajectories, {} actions)",
            self.inner.n_traj(),
            self.inner.n_actions_total()
        )
    }
}

impl PyTrajectories {
    fn check(&self, i: usize) -> PyResult<()> {
        if i >= self.inner.n_traj() {
            return Err(pyo3::exceptions::PyIndexError::new_err(format!(
                "trajectory {i} of {}",
                self.inner.n_traj()
            )));
        }
        Ok(())
    }

    fn span(&self, i: usize) -> (usize, usize) {
        let lo: usize = (0..i).map(|k| self.inner.len_of(k)).sum();
        (lo, lo + self.inner.len_of(i))
    }
}

fn reward_vec(mdp: &irl::Mdp, reward: Option<PyReadonlyArray1<'_, f64>>) -> PyResult<Array1<f64>> {
    let r = match reward {
        Some(r) => r.as_array().to_owned(),
        None => mdp
            .reward
            .clone()
            .ok_or_else(|| bad("the MDP has no true reward and no reward was given"))?,
    };
    irl::mdp::check_reward("reward", r.as_slice(), mdp.n_states()).map_err(py_err)?;
    Ok(r)
}

/// Demonstrations from a teacher on a tabular MDP (`irl demos`).
#[pyfunction]
#[pyo3(signature = (mdp, reward=None, *, episodes, seed=0, teacher="soft", beta=1.0, method="causal", epsilon=0.1, policy=None, length=None, quiet=true))]
#[allow(clippy::too_many_arguments)]
fn sample_demos(
    py: Python<'_>,
    mdp: &PyMdp,
    reward: Option<PyReadonlyArray1<'_, f64>>,
    episodes: usize,
    seed: u64,
    teacher: &str,
    beta: f64,
    method: &str,
    epsilon: f64,
    policy: Option<&Bound<'_, PyAny>>,
    length: Option<usize>,
    quiet: bool,
) -> PyResult<PyTrajectories> {
    let m = &mdp.inner;
    if episodes == 0 {
        return Err(bad("episodes 0: expected at least one episode"));
    }
    let length = match (m.horizon, length) {
        (Some(h), Some(l)) if l != h => {
            return Err(bad(format!(
                "length {l} differs from the horizon H = {h}: finite-horizon episodes take H actions"
            )));
        }
        (Some(h), _) => h,
        (None, Some(0)) => return Err(bad("length 0: expected at least one action")),
        (None, Some(l)) => l,
        (None, None) => {
            return Err(bad(
                "the MDP has no horizon: give length (actions per episode) or set mdp.horizon",
            ));
        }
    };
    let t = match teacher {
        "soft" => {
            if !(beta.is_finite() && beta > 0.0) {
                return Err(bad(format!("beta {beta}: expected a finite number > 0")));
            }
            Teacher::Soft {
                beta,
                method: method
                    .parse()
                    .map_err(|e: irl::Error| bad(format!("method: {e}")))?,
            }
        }
        "optimal" => Teacher::Optimal,
        "fallible" => {
            if !(0.0..=1.0).contains(&epsilon) {
                return Err(bad(format!(
                    "epsilon {epsilon}: expected a number in [0, 1]"
                )));
            }
            Teacher::Fallible { epsilon }
        }
        "policy" => {
            let p = policy.ok_or_else(|| {
                bad("teacher \"policy\" needs policy= an (S, A) or (H, S, A) array")
            })?;
            let np = p.py().import("numpy")?;
            let a = np.call_method1("asarray", (p, "float64"))?;
            let ndim: usize = a.getattr("ndim")?.extract()?;
            let tp = match ndim {
                2 => TabularPolicy::stationary(
                    a.extract::<PyReadonlyArray2<f64>>()?.as_array().to_owned(),
                ),
                3 => TabularPolicy::time_varying(
                    a.extract::<PyReadonlyArray3<f64>>()?.as_array().to_owned(),
                ),
                _ => {
                    return Err(bad(format!(
                        "policy: {ndim} dimensions, expected (S, A) or (H, S, A)"
                    )));
                }
            }
            .map_err(py_err)?;
            Teacher::Policy(tp)
        }
        other => {
            return Err(bad(format!(
                "teacher `{other}`: expected soft, optimal, fallible or policy"
            )));
        }
    };
    if m.horizon.is_none() && m.discount >= 1.0 && !matches!(t, Teacher::Policy(_)) {
        return Err(bad(
            "the MDP has no horizon and discount 1: the teacher cannot plan (set mdp.horizon or a discount < 1)",
        ));
    }
    // The reward recorded in the dataset: the one given, else the MDP's.
    let recorded = match reward {
        Some(r) => Some(reward_vec(m, Some(r))?),
        None => m.reward.clone(),
    };
    let r = match (&t, &recorded) {
        (_, Some(r)) => r.clone(),
        (Teacher::Policy(_), None) => Array1::zeros(m.n_states()),
        (_, None) => {
            return Err(bad(
                "the MDP has no true reward and no reward was given: the teacher needs one",
            ));
        }
    };
    let record = recorded.as_ref();
    let demos = detached(py, quiet, "demos", |p| {
        let policy = irl::demos::teacher_policy(m, &r, &t)?;
        irl::demos::sample(
            m,
            &policy,
            episodes,
            length,
            seed,
            record,
            m.horizon.is_some(),
            p,
        )
    })?;
    Ok(PyTrajectories { inner: demos })
}

/// A learned tabular reward with its training log (`irl learn`'s reward file).
#[pyclass(name = "LearnResult", module = "irl._irl", dict)]
pub struct PyLearnResult {
    fit: TabularFit,
}

#[pymethods]
impl PyLearnResult {
    /// r(s), (S,).
    #[getter]
    fn reward<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.fit.fitted.reward.clone().into_pyarray(py)
    }
    /// θ, (d,) (empty for deep-maxent).
    #[getter]
    fn theta<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.fit.fitted.theta.clone().into_pyarray(py)
    }
    /// Why the learner stopped.
    #[getter]
    fn stop(&self) -> String {
        self.fit.fitted.log.stop.to_string()
    }
    /// The model's convention for the final state: `rewarded` or `unrewarded`.
    #[getter]
    fn final_state(&self) -> String {
        self.fit.fitted.log.final_state.to_string()
    }
    /// `linear`, `network` or `table`.
    #[getter]
    fn model(&self) -> &'static str {
        self.fit.model
    }
    #[getter]
    fn matched(&self) -> bool {
        self.fit.fitted.log.matched
    }
    #[getter]
    fn residual(&self) -> f64 {
        self.fit.fitted.log.residual
    }
    #[getter]
    fn iterations(&self) -> usize {
        self.fit.fitted.log.curve.len()
    }
    #[getter]
    fn evaluations(&self) -> usize {
        self.fit.fitted.log.evaluations
    }
    #[getter]
    fn seconds(&self) -> f64 {
        self.fit.seconds
    }
    /// The L2 weight in force (maxent, mce).
    #[getter]
    fn l2(&self) -> Option<f64> {
        self.fit.fitted.log.l2
    }
    /// mce's `l2 = "auto"`: (candidate, held-out NLL per action, bias in standard errors,
    /// maximiser) per candidate.
    #[getter]
    fn l2_selection(&self) -> Option<Vec<(f64, f64, f64, bool)>> {
        let sel = self.fit.fitted.log.l2_selection.as_ref()?;
        Some(
            sel.iter()
                .map(|c| (c.l2, c.heldout_nll, c.bias_se, c.maximiser))
                .collect(),
        )
    }
    /// mce's `l2 = "auto"`: each candidate's cross-validated occupancy error, the criterion
    /// (same order as `l2_selection`).
    #[getter]
    fn l2_heldout_occ(&self) -> Option<Vec<f64>> {
        let sel = self.fit.fitted.log.l2_selection.as_ref()?;
        Some(sel.iter().map(|c| c.heldout_occ).collect())
    }
    /// The training curves: `objective`, `residual`, `theta_norm`, one entry per iteration.
    #[getter]
    fn curves<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = &self.fit.fitted.log.curve;
        let d = PyDict::new(py);
        type Field = fn(&irl::learn::Record) -> f64;
        let keys: [(&str, Field); 3] = [
            ("objective", |r| r.objective),
            ("residual", |r| r.residual),
            ("theta_norm", |r| r.theta_norm),
        ];
        for (key, f) in keys {
            d.set_item(key, c.iter().map(f).collect::<Vec<_>>().into_pyarray(py))?;
        }
        Ok(d)
    }
    /// The settings in force, as JSON text.
    #[getter]
    fn settings_json(&self) -> String {
        self.fit.settings.to_string()
    }
    /// Warnings raised during the fit.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.fit.fitted.log.warnings.clone()
    }
    /// Write the reward file (`irl learn`'s keys), atomically.
    fn save(&self, path: PathBuf) -> PyResult<()> {
        self.fit.write(&path).map_err(py_err)
    }
    fn __repr__(&self) -> String {
        format!(
            "LearnResult(algo={}, stop={:?}, residual={:.3e})",
            self.fit.settings["algo"],
            self.fit.fitted.log.stop.to_string(),
            self.fit.fitted.log.residual
        )
    }
}

/// Learn a reward with a tabular learner; `settings_json` holds `irl learn`'s flags.
#[pyfunction]
#[pyo3(signature = (algo, mdp, demos, settings_json="{}", quiet=true))]
fn learn(
    py: Python<'_>,
    algo: &str,
    mdp: &PyMdp,
    demos: &PyTrajectories,
    settings_json: &str,
    quiet: bool,
) -> PyResult<PyLearnResult> {
    let settings: TabularSettings =
        serde_json::from_str(settings_json).map_err(|e| bad(format!("{algo} settings: {e}")))?;
    let (m, d) = (&mdp.inner, &demos.inner);
    let fit = detached(py, quiet, algo, |p| {
        irl_deep::tabular::fit(algo, m, d, &settings, p)
    })?;
    Ok(PyLearnResult { fit })
}

/// `irl eval`: EVD, reward correlation, feature gap and demonstrations' NLL.
#[pyfunction]
#[pyo3(signature = (mdp, reward, demos=None, final_state="unrewarded"))]
fn evaluate_reward<'py>(
    py: Python<'py>,
    mdp: &PyMdp,
    reward: PyReadonlyArray1<'py, f64>,
    demos: Option<&PyTrajectories>,
    final_state: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let fs = final_state_of(final_state)?;
    let r = reward.as_array().to_owned();
    let (m, d) = (&mdp.inner, demos.map(|d| &d.inner));
    let s = py
        .detach(|| in_pool(|| irl::metrics::score(m, &r, d, fs), || ()))
        .map_err(py_err)?;
    let out = PyDict::new(py);
    let num = |x: Option<f64>| x.filter(|v| v.is_finite());
    out.set_item("evd", num(Some(s.evd)))?;
    out.set_item("reward_pearson", num(s.reward_pearson))?;
    out.set_item("feature_gap", num(s.feature_gap))?;
    out.set_item("demo_nll", num(s.demo_nll))?;
    Ok(out)
}

/// A benchmark world from `irl env`'s flags (`["gridworld", "--size", "16", ...]`).
#[pyfunction]
fn world(argv: Vec<String>) -> PyResult<PyMdp> {
    Ok(PyMdp {
        inner: irl_cli::cmd::env::world_from_args(&argv).map_err(py_anyhow)?,
    })
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMdp>()?;
    m.add_class::<PyTrajectories>()?;
    m.add_class::<PyLearnResult>()?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(sample_demos, m)?)?;
    m.add_function(wrap_pyfunction!(learn, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate_reward, m)?)?;
    m.add_function(wrap_pyfunction!(world, m)?)?;
    Ok(())
}
