//! The simulator half: Gymnasium-exact environments (one, or a vector with same-step
//! autoreset), policies, reinforcement learning and imitation.

use std::path::PathBuf;
use std::sync::Mutex;

use ndarray::{Array2, ArrayView2};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use irl::Progress as _;
use irl_deep::adversarial::airl::{AirlConfig, train_airl};
use irl_deep::adversarial::gail::{GailConfig, train_gail};
use irl_deep::adversarial::reward_file::LearnedReward;
use irl_deep::bc::{BcConfig, train_bc};
use irl_deep::checkpoint::Checkpoint;
use irl_deep::dagger::{DaggerConfig, train_dagger};
use irl_deep::expert::{TerminalTest, expert_data, expert_data_for};
use irl_deep::policy::Policy;
use irl_deep::rl::off_policy::LogRow;
use irl_deep::rl::rollout::action_space_of;
use irl_deep::rl::{DqnConfig, OnPolicy, PpoConfig, SacConfig, Td3Config, Trained, TrpoConfig};
use irl_deep::settings::{Layers, merge, split_generator};
use irl_gym::{Action, Actions, Space, VecEnv, VecStep};

use crate::tabular::PyTrajectories;
use crate::{bad, detached, in_pool, py_err};

fn gym_err(e: irl_gym::Error) -> PyErr {
    bad(e.to_string())
}

fn known_env(id: &str) -> PyResult<()> {
    irl_gym::check_id(id).map_err(gym_err)
}

/// A space as `("discrete", n)` or `("box", low, high)`.
fn space_tuple<'py>(py: Python<'py>, s: &Space) -> PyResult<Bound<'py, PyAny>> {
    Ok(match s {
        Space::Discrete { n } => ("discrete", *n).into_pyobject(py)?.into_any(),
        Space::Box { low, high } => (
            "box",
            low.clone().into_pyarray(py),
            high.clone().into_pyarray(py),
        )
            .into_pyobject(py)?
            .into_any(),
    })
}

/// One simulator with its time limit (Gymnasium's `make(id)`).
#[pyclass(name = "Env", module = "irl._irl")]
pub struct PyEnv {
    // (A Mutex only to make the class Sync: methods take &mut self and use get_mut.)
    env: Mutex<Box<dyn irl_gym::Env>>,
    rng: ChaCha8Rng,
    obs: Vec<f64>,
}

#[pymethods]
impl PyEnv {
    #[new]
    fn new(id: &str) -> PyResult<Self> {
        known_env(id)?;
        let env = irl_gym::make(id).map_err(gym_err)?;
        let obs = vec![0.0; env.obs_dim()];
        Ok(PyEnv {
            env: Mutex::new(env),
            rng: ChaCha8Rng::seed_from_u64(rand::random()),
            obs,
        })
    }

    /// Start an episode; `seed` restarts the environment's random stream.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> Bound<'py, PyArray1<f64>> {
        if let Some(s) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(s);
        }
        let env = self.env.get_mut().unwrap_or_else(|p| p.into_inner());
        env.reset(&mut self.rng, &mut self.obs);
        self.obs.clone().into_pyarray(py)
    }

    /// One step: `(obs, reward, terminated, truncated)`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64, bool, bool)> {
        let env = self.env.get_mut().unwrap_or_else(|p| p.into_inner());
        let step = if env.action_space().is_discrete() {
            let a: i64 = action
                .extract()
                .or_else(|_| action.call_method0("item")?.extract())?;
            env.step(Action::Discrete(a), &mut self.obs)
        } else {
            let a: Vec<f64> = py
                .import("numpy")?
                .call_method1("asarray", (action, "float64"))?
                .call_method0("ravel")?
                .extract()?;
            env.step(Action::Continuous(&a), &mut self.obs)
        }
        .map_err(gym_err)?;
        Ok((
            self.obs.clone().into_pyarray(py),
            step.reward,
            step.terminated,
            step.truncated,
        ))
    }

    /// The internal state (Gymnasium's `env.unwrapped.state`).
    #[getter]
    fn get_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.lock().state().into_pyarray(py)
    }

    #[setter]
    fn set_state(&mut self, state: Vec<f64>) -> PyResult<()> {
        let env = self.env.get_mut().unwrap_or_else(|p| p.into_inner());
        env.set_state(&state).map_err(gym_err)?;
        env.observe(&mut self.obs);
        Ok(())
    }

    #[getter]
    fn id(&self) -> &'static str {
        self.lock().id()
    }
    #[getter]
    fn max_episode_steps(&self) -> usize {
        self.lock().max_episode_steps()
    }
    #[getter]
    fn observation_space<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        space_tuple(py, &self.lock().observation_space())
    }
    #[getter]
    fn action_space<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        space_tuple(py, &self.lock().action_space())
    }
}

impl PyEnv {
    fn lock(&self) -> std::sync::MutexGuard<'_, Box<dyn irl_gym::Env>> {
        self.env.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// `n` simulators stepped in one call, same-step autoreset (see `irl_gym::VecEnv`).
#[pyclass(name = "VecEnv", module = "irl._irl")]
pub struct PyVecEnv {
    id: String,
    // (A Mutex only to make the class Sync: stepping takes &mut self and uses get_mut.)
    env: Mutex<VecEnv>,
    out: VecStep,
    discrete: bool,
}

impl PyVecEnv {
    /// The observations as a new numpy array (copied straight into numpy's memory: cheaper
    /// per step than handing over a Vec).
    fn obs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let n = self.out.rewards.len();
        let d = self.out.obs.len() / n.max(1);
        let view = ArrayView2::from_shape((n, d), &self.out.obs).expect("n × d");
        PyArray2::from_array(py, &view)
    }
}

#[pymethods]
impl PyVecEnv {
    #[new]
    #[pyo3(signature = (id, num_envs, seed=0))]
    fn new(id: &str, num_envs: usize, seed: u64) -> PyResult<Self> {
        known_env(id)?;
        let env = VecEnv::new(id, num_envs, seed).map_err(gym_err)?;
        let out = env.buffers();
        let discrete = env.action_space().is_discrete();
        Ok(PyVecEnv {
            id: id.to_string(),
            env: Mutex::new(env),
            out,
            discrete,
        })
    }

    /// Reset every environment; `seed` restarts all their streams (env i: stream i of the
    /// seed).
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.out.rewards.len();
        if let Some(s) = seed {
            self.env = Mutex::new(VecEnv::new(&self.id, n, s).map_err(gym_err)?);
        }
        let env = self.env.get_mut().unwrap_or_else(|p| p.into_inner());
        let out = &mut self.out;
        // The GIL stays held: irl's simulators never need it, and the buffers stay ours.
        in_pool(|| env.reset(out), || ()).map_err(gym_err)?;
        Ok(self.obs(py))
    }

    /// One step of every environment: `(obs, rewards, terminated, truncated, info)`, with
    /// Gymnasium's same-step `info`: where an episode ended, `info["final_obs"]` (an object
    /// array) holds the observation the step reached and `info["_final_obs"]` masks it;
    /// `{}` when none ended.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyDict>,
    )> {
        let env = self.env.get_mut().unwrap_or_else(|p| p.into_inner());
        if self.discrete {
            // Fast path: an int64 array as it comes; anything else through numpy.
            let a = match actions.cast::<PyArray1<i64>>() {
                Ok(a) if a.is_c_contiguous() => a.clone(),
                _ => py
                    .import("numpy")?
                    .call_method1("ascontiguousarray", (actions, "int64"))?
                    .cast_into::<PyArray1<i64>>()?,
            };
            let a = a.readonly();
            let (a, out) = (a.as_slice()?, &mut self.out);
            in_pool(|| env.step(Actions::Discrete(a), out), || ()).map_err(gym_err)?;
        } else {
            let a = py
                .import("numpy")?
                .call_method1("ascontiguousarray", (actions, "float64"))?
                .call_method0("ravel")?;
            let a = a.cast::<PyArray1<f64>>()?.readonly();
            let (a, out) = (a.as_slice()?, &mut self.out);
            in_pool(|| env.step(Actions::Continuous(a), out), || ()).map_err(gym_err)?;
        }
        let n = self.out.rewards.len();
        let d = self.out.obs.len() / n.max(1);
        let obs = self.obs(py);
        let info = PyDict::new(py);
        let done: Vec<bool> = (0..n).map(|i| self.out.done(i)).collect();
        if done.iter().any(|&x| x) {
            let rows: Vec<Py<PyAny>> = (0..n)
                .map(|i| {
                    if done[i] {
                        PyArray1::from_slice(py, &self.out.final_obs[i * d..(i + 1) * d])
                            .into_any()
                            .unbind()
                    } else {
                        py.None()
                    }
                })
                .collect();
            info.set_item(pyo3::intern!(py, "final_obs"), PyArray1::from_vec(py, rows))?;
            info.set_item(
                pyo3::intern!(py, "_final_obs"),
                PyArray1::from_slice(py, &done),
            )?;
        }
        Ok((
            obs,
            PyArray1::from_slice(py, &self.out.rewards),
            PyArray1::from_slice(py, &self.out.terminated),
            PyArray1::from_slice(py, &self.out.truncated),
            info,
        ))
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.out.rewards.len()
    }
    #[getter]
    fn id(&self) -> &str {
        &self.id
    }
    #[getter]
    fn max_episode_steps(&self) -> usize {
        self.lock().max_episode_steps()
    }
    #[getter]
    fn observation_space<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        space_tuple(py, &self.lock().observation_space())
    }
    #[getter]
    fn action_space<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        space_tuple(py, &self.lock().action_space())
    }
}

impl PyVecEnv {
    fn lock(&self) -> std::sync::MutexGuard<'_, VecEnv> {
        self.env.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// A trained policy (interfaces §5 file).
#[pyclass(name = "Policy", module = "irl._irl", dict)]
pub struct PyPolicy {
    inner: Policy,
    env: String,
    metadata: Vec<(String, String)>,
}

#[pymethods]
impl PyPolicy {
    /// Read a policy file (`.safetensors`).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        let (inner, meta) = Policy::load(&path).map_err(py_err)?;
        let env = meta.get("env").cloned().unwrap_or_default();
        Ok(PyPolicy {
            inner,
            env,
            metadata: meta.into_iter().collect(),
        })
    }

    /// Write the policy file, atomically, with its metadata (a loaded policy's metadata also
    /// holds the keys the file derives from the network; they are the same values).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        let extra: Vec<(&str, &str)> = self
            .metadata
            .iter()
            .map(|(k, v)| (k.as_str(), v.as_str()))
            .collect();
        self.inner.save(&path, &self.env, &extra).map_err(py_err)
    }

    /// Actions for a batch of observations `(n, obs_dim)` (or one `(obs_dim,)`): the mode
    /// (`deterministic=True`) or draws from `seed`. Discrete: int64 indices; continuous: rows,
    /// clipped to the bounds.
    #[pyo3(signature = (obs, deterministic=true, seed=0))]
    fn act<'py>(
        &self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
        deterministic: bool,
        seed: u64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let np = py.import("numpy")?;
        let a = np.call_method1("asarray", (obs, "float64"))?;
        let ndim: usize = a.getattr("ndim")?.extract()?;
        let a2 = match ndim {
            1 => a.call_method1("reshape", ((1i64, -1i64),))?,
            2 => a,
            _ => {
                return Err(bad(format!(
                    "obs: {ndim} dimensions, expected (n, obs_dim) or (obs_dim,)"
                )));
            }
        };
        let x: PyReadonlyArray2<f64> = a2.extract()?;
        let x = x.as_array();
        if x.ncols() != self.inner.obs_dim() {
            return Err(bad(format!(
                "obs: {} columns, the policy takes {} (env {})",
                x.ncols(),
                self.inner.obs_dim(),
                self.env
            )));
        }
        if let Some(v) = x.iter().find(|v| !v.is_finite()) {
            return Err(bad(format!(
                "obs: an entry is {v}, expected finite numbers"
            )));
        }
        let p = &self.inner;
        let acts = in_pool(|| act(p, x, deterministic, seed), || ());
        let discrete = self.inner.space().is_discrete();
        let out = if discrete {
            acts.column(0)
                .iter()
                .map(|&v| v as i64)
                .collect::<Vec<i64>>()
                .into_pyarray(py)
                .into_any()
        } else {
            acts.into_pyarray(py).into_any()
        };
        // One observation in, one action out (an int, or a row).
        if ndim == 1 {
            return out.get_item(0);
        }
        Ok(out)
    }

    /// The Gymnasium id the policy was trained on.
    #[getter]
    fn env_id(&self) -> &str {
        &self.env
    }
    #[getter]
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }
    /// The file's metadata (algo, seed, steps, config, ...).
    #[getter]
    fn metadata<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in &self.metadata {
            d.set_item(k, v)?;
        }
        Ok(d)
    }
    fn __repr__(&self) -> String {
        format!(
            "Policy(env={:?}, obs_dim={})",
            self.env,
            self.inner.obs_dim()
        )
    }
}

fn act(p: &Policy, x: ArrayView2<'_, f64>, deterministic: bool, seed: u64) -> Array2<f64> {
    if deterministic {
        p.act_deterministic(x)
    } else {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (mut a, _) = p.sample_actions(x, &mut rng);
        p.clip_actions(&mut a);
        a
    }
}

fn layer_of(settings_json: &str, what: &str) -> PyResult<Layers> {
    let v: serde_json::Value =
        serde_json::from_str(settings_json).map_err(|e| bad(format!("{what} settings: {e}")))?;
    let t = toml::Table::try_from(v)
        .map_err(|e| bad(format!("{what} settings: not TOML values: {e}")))?;
    Ok(if t.is_empty() {
        vec![]
    } else {
        vec![(t, "keyword arguments".to_string())]
    })
}

/// A policy with its run's metadata (`env` first, then `meta`), as the CLI writes it.
fn policy_of(inner: Policy, env: &str, meta: Vec<(String, String)>) -> PyPolicy {
    let mut metadata = vec![("env".to_string(), env.to_string())];
    metadata.extend(meta);
    PyPolicy {
        inner,
        env: env.to_string(),
        metadata,
    }
}

/// The info dict's `steps`, `episodes`, `train_mean_return_last100`, `episode_returns`.
fn episode_items<'py>(py: Python<'py>, steps: u64, r: &[f64]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let tail = &r[r.len().saturating_sub(100)..];
    d.set_item("steps", steps)?;
    d.set_item("episodes", r.len())?;
    d.set_item(
        "train_mean_return_last100",
        (!tail.is_empty()).then(|| tail.iter().sum::<f64>() / tail.len() as f64),
    )?;
    d.set_item("episode_returns", r.to_vec().into_pyarray(py))?;
    Ok(d)
}

fn info_of<'py>(py: Python<'py>, t: &Trained, seconds: f64) -> PyResult<Bound<'py, PyDict>> {
    let d = episode_items(py, t.steps, &t.episode_returns)?;
    d.set_item("curve", t.curve.clone())?;
    // The evaluations of the policy (interfaces §7b): (steps, mean, std) per evaluation.
    let evals = t
        .log
        .iter()
        .filter_map(|r| r.eval.map(|(m, s)| (r.steps, m, s)))
        .collect();
    eval_items(&d, evals, t.best, seconds)?;
    Ok(d)
}

/// The info dict's evaluation keys (`evaluations`, the last one's `eval_mean_return` /
/// `eval_std_return`, with `keep_best` `best_eval_steps` / `best_eval_mean_return`) and
/// `seconds`.
fn eval_items(
    d: &Bound<'_, PyDict>,
    evals: Vec<(u64, f64, f64)>,
    best: Option<(u64, f64)>,
    seconds: f64,
) -> PyResult<()> {
    if let Some(&(_, m, s)) = evals.last() {
        d.set_item("eval_mean_return", m)?;
        d.set_item("eval_std_return", s)?;
    }
    if let Some((steps, m)) = best {
        d.set_item("best_eval_steps", steps)?;
        d.set_item("best_eval_mean_return", m)?;
    }
    d.set_item("evaluations", evals)?;
    d.set_item("seconds", seconds)
}

/// The info dict of an off-policy run: [`info_of`]'s keys, its curve (steps, mean return
/// of the last 100 episodes) per log row.
fn off_info_of<'py>(
    py: Python<'py>,
    steps: u64,
    r: &[f64],
    log: &[LogRow],
    best: Option<(u64, f64)>,
    seconds: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let d = episode_items(py, steps, r)?;
    let curve: Vec<(u64, f64)> = log
        .iter()
        .filter_map(|row| {
            let done = &r[..row.episodes];
            let last = &done[done.len().saturating_sub(100)..];
            (!last.is_empty()).then(|| (row.steps, last.iter().sum::<f64>() / last.len() as f64))
        })
        .collect();
    d.set_item("curve", curve)?;
    let evals = log
        .iter()
        .filter_map(|r| r.eval.map(|(m, s)| (r.steps, m, s)))
        .collect();
    eval_items(&d, evals, best, seconds)?;
    Ok(d)
}

/// What the learner steps: a built-in simulator by id, or the user's Gymnasium VectorEnv.
enum Target {
    Id(String),
    Custom(GymVectorEnv),
}

impl Target {
    fn of(env: &Bound<'_, PyAny>, time_limit: Option<usize>, seed: u64) -> PyResult<Self> {
        if let Ok(id) = env.extract::<String>() {
            known_env(&id)?;
            return Ok(Target::Id(id));
        }
        let limit = time_limit.ok_or_else(|| {
            bad("a custom VectorEnv needs its episodes' time limit (max_episode_steps)")
        })?;
        Ok(Target::Custom(GymVectorEnv::new(env, limit, seed)?))
    }

    /// The id whose tuned defaults apply (`tuned_for`, else generic defaults).
    fn defaults_id(&self, tuned_for: Option<&str>) -> PyResult<String> {
        match (self, tuned_for) {
            (Target::Id(id), _) => Ok(id.clone()),
            (Target::Custom(_), Some(t)) => {
                known_env(t)?;
                Ok(t.to_string())
            }
            (Target::Custom(_), None) => Ok("custom".to_string()),
        }
    }

    /// What the user's environment raised, to end the call with (see [`raised_or`]).
    fn raised(&self) -> Option<Raised> {
        match self {
            Target::Custom(g) => Some(g.raised.clone()),
            Target::Id(_) => None,
        }
    }

    fn spaces(&self) -> PyResult<(Space, Space, usize)> {
        match self {
            Target::Id(id) => {
                let e = irl_gym::make(id).map_err(gym_err)?;
                Ok((
                    e.observation_space(),
                    e.action_space(),
                    e.max_episode_steps(),
                ))
            }
            Target::Custom(g) => {
                use irl_gym::VectorEnv as _;
                Ok((
                    g.observation_space(),
                    g.action_space(),
                    g.max_episode_steps(),
                ))
            }
        }
    }

    /// The id (`custom` for the user's env) and the user's env, if any.
    fn into_parts(self) -> (String, Option<GymVectorEnv>) {
        match self {
            Target::Id(id) => (id, None),
            Target::Custom(g) => ("custom".to_string(), Some(g)),
        }
    }
}

fn simulator(id: &str, custom: Option<GymVectorEnv>) -> irl_deep::rl::Simulator<'_> {
    match custom {
        Some(g) => irl_deep::rl::Simulator::Custom(Box::new(g)),
        None => irl_deep::rl::Simulator::Id(id),
    }
}

/// What a user's environment raised while a learner stepped it, shared between the
/// [`GymVectorEnv`] (which the learner owns, without the GIL) and the call that returns.
#[derive(Clone, Default)]
pub(crate) struct Raised {
    /// Set when the environment's Python code raised KeyboardInterrupt (anywhere, also in
    /// irl's reading of what it returned).
    interrupted: std::sync::Arc<std::sync::atomic::AtomicBool>,
    /// The first exception the environment's own `reset` / `step` raised, and which call.
    first: std::sync::Arc<Mutex<Option<(PyErr, String)>>>,
}

impl Raised {
    fn keep(&self, py: Python<'_>, e: &PyErr, what: String) {
        let mut first = self.first.lock().unwrap_or_else(|p| p.into_inner());
        if first.is_none() {
            *first = Some((e.clone_ref(py), what));
        }
    }
}

/// The error a call that stepped a user's environment ends with: a KeyboardInterrupt raised
/// inside the environment as every Ctrl-C (`KeyboardInterrupt("interrupted")`); an exception
/// the environment's `reset` / `step` raised as itself (its class, message and traceback),
/// with irl's context as a PEP 678 note; else `e`, irl's own error (the run stopped on it).
fn raised_or(py: Python<'_>, raised: &Option<Raised>, call: &str, e: PyErr) -> PyErr {
    let Some(r) = raised else { return e };
    if r.interrupted.load(std::sync::atomic::Ordering::Relaxed) {
        return pyo3::exceptions::PyKeyboardInterrupt::new_err("interrupted");
    }
    let first = r.first.lock().unwrap_or_else(|p| p.into_inner()).take();
    let Some((own, what)) = first else { return e };
    add_note(
        py,
        &own,
        format!(
            "irl: raised by the environment's {what} during {call}; the run stopped and returned nothing"
        ),
    );
    own
}

/// PEP 678's `add_note` (Python ≥ 3.11). Before 3.11 the note goes to `__notes__`, the same
/// attribute, which the `exceptiongroup` backport (pytest's there) prints and the bare
/// interpreter ignores; an exception that takes no attributes is left as is.
fn add_note(py: Python<'_>, e: &PyErr, note: String) {
    let v = e.value(py);
    let _ = if v.hasattr("add_note").unwrap_or(false) {
        v.call_method1("add_note", (note,)).map(drop)
    } else {
        (|| -> PyResult<()> {
            let notes = match v.getattr("__notes__") {
                Ok(n) => n,
                Err(_) => {
                    let n = pyo3::types::PyList::empty(py);
                    v.setattr("__notes__", &n)?;
                    n.into_any()
                }
            };
            notes.call_method1("append", (note,))?;
            Ok(())
        })()
    };
}

/// The checkpoint settings of `checkpoint=`, `checkpoint_every=`, `resume=`.
fn checkpoint_of(dir: Option<PathBuf>, every: u64, resume: bool) -> PyResult<Option<Checkpoint>> {
    match dir {
        None if resume => Err(bad("resume=True needs checkpoint= a directory")),
        None => Ok(None),
        Some(dir) => {
            let c = Checkpoint { dir, every, resume };
            c.validate().map_err(py_err)?;
            Ok(Some(c))
        }
    }
}

/// Reinforcement learning: `(policy, info)`.
#[pyfunction]
#[pyo3(signature = (algo, env, steps, seed=0, settings_json="{}", reward=None, reward_entropy=None, time_limit=None, tuned_for=None, quiet=true, checkpoint=None, checkpoint_every=10, resume=false))]
#[allow(clippy::too_many_arguments)]
fn train<'py>(
    py: Python<'py>,
    algo: &str,
    env: &Bound<'py, PyAny>,
    steps: u64,
    seed: u64,
    settings_json: &str,
    reward: Option<String>,
    reward_entropy: Option<f64>,
    time_limit: Option<usize>,
    tuned_for: Option<&str>,
    quiet: bool,
    checkpoint: Option<PathBuf>,
    checkpoint_every: u64,
    resume: bool,
) -> PyResult<(PyPolicy, Bound<'py, PyDict>)> {
    let ck = checkpoint_of(checkpoint, checkpoint_every, resume)?;
    let target = Target::of(env, time_limit, seed)?;
    let defaults = target.defaults_id(tuned_for)?;
    if steps == 0 {
        return Err(bad("steps must be at least 1"));
    }
    let custom = matches!(target, Target::Custom(_));
    if custom
        && reward
            .as_deref()
            .is_some_and(|r| !r.starts_with("constant:"))
    {
        return Err(bad(
            "reward: a learned reward file needs the built-in simulator it was learned on",
        ));
    }
    let layers = layer_of(settings_json, algo)?;
    enum Cfg {
        Ppo(PpoConfig),
        Trpo(TrpoConfig),
        Sac(SacConfig),
        Td3(Td3Config),
        Dqn(DqnConfig),
    }
    let (cfg, text) = match algo {
        "ppo" => {
            let c: PpoConfig =
                merge(&PpoConfig::for_env(&defaults), layers, algo).map_err(py_err)?;
            c.validate()
                .map_err(|m| bad(format!("ppo settings: {m}")))?;
            let t = toml::to_string(&c).map_err(|e| bad(e.to_string()))?;
            (Cfg::Ppo(c), t)
        }
        "trpo" => {
            let c: TrpoConfig =
                merge(&TrpoConfig::for_env(&defaults), layers, algo).map_err(py_err)?;
            c.validate()
                .map_err(|m| bad(format!("trpo settings: {m}")))?;
            let t = toml::to_string(&c).map_err(|e| bad(e.to_string()))?;
            (Cfg::Trpo(c), t)
        }
        "sac" | "td3" | "dqn" | "soft-q" if reward_entropy.is_some() => {
            return Err(bad(format!(
                "reward_entropy: not for {algo} (a learned reward goes in without its w·log π term; sac's and soft-q's temperature is ent_coef)"
            )));
        }
        "sac" => {
            let c: SacConfig =
                merge(&SacConfig::for_env(&defaults), layers, algo).map_err(py_err)?;
            c.validate()
                .map_err(|m| bad(format!("sac settings: {m}")))?;
            let t = toml::to_string(&c).map_err(|e| bad(e.to_string()))?;
            (Cfg::Sac(c), t)
        }
        "td3" => {
            let c: Td3Config =
                merge(&Td3Config::for_env(&defaults), layers, algo).map_err(py_err)?;
            c.validate()
                .map_err(|m| bad(format!("td3 settings: {m}")))?;
            let t = toml::to_string(&c).map_err(|e| bad(e.to_string()))?;
            (Cfg::Td3(c), t)
        }
        "dqn" | "soft-q" => {
            let base = if algo == "dqn" {
                DqnConfig::for_env(&defaults)
            } else {
                DqnConfig::soft_for_env(&defaults)
            };
            let c: DqnConfig = merge(&base, layers, algo).map_err(py_err)?;
            match (algo, c.ent_coef) {
                ("dqn", Some(_)) => {
                    return Err(bad(
                        "dqn settings: `ent_coef` is soft-q's temperature; dqn has none",
                    ));
                }
                ("soft-q", None) => {
                    return Err(bad("soft-q settings: `ent_coef` must be set"));
                }
                _ => {}
            }
            c.validate()
                .map_err(|m| bad(format!("{algo} settings: {m}")))?;
            let t = toml::to_string(&c).map_err(|e| bad(e.to_string()))?;
            (Cfg::Dqn(c), t)
        }
        _ => {
            return Err(bad(format!(
                "unknown algorithm `{algo}`: expected ppo, trpo, sac, td3, dqn or soft-q"
            )));
        }
    };
    // The off-policy learners' entropy bonus is their own: a learned reward goes in without
    // its w·log π term.
    let reward_entropy = match (&cfg, reward.as_deref()) {
        (Cfg::Sac(_) | Cfg::Td3(_) | Cfg::Dqn(_), Some(r)) if !r.starts_with("constant:") => {
            Some(0.0)
        }
        _ => reward_entropy,
    };
    /// An off-policy run's parts for the info dict.
    struct OffRun {
        policy: irl_deep::policy::Policy,
        steps: u64,
        gradient_steps: u64,
        extra: Vec<(&'static str, f64)>,
        log: Vec<LogRow>,
        returns: Vec<f64>,
        best: Option<(u64, f64)>,
    }
    enum Out {
        On(Trained),
        Off(OffRun),
    }
    let raised = target.raised();
    let (env_id, user_env) = target.into_parts();
    let start = std::time::Instant::now();
    let spec = reward.clone();
    let id = env_id.as_str();
    let trained = detached(py, quiet, &format!("train {algo}"), move |p| {
        let sim = simulator(id, user_env);
        let mut source = irl_cli::cmd::train::reward_source(spec.as_deref(), reward_entropy, id)
            .map_err(|e| match e.downcast::<irl::Error>() {
                Ok(e) => e,
                Err(e) => irl::Error::invalid(format!("{e:#}")),
            })?;
        let ck =
            irl_cli::cmd::train::checkpoint_made_by(ck.as_ref(), spec.as_deref(), reward_entropy)
                .map_err(|e| irl::Error::invalid(format!("{e:#}")))?;
        p.set_len(steps);
        let algo = match &cfg {
            Cfg::Ppo(c) => OnPolicy::Ppo(c.clone()),
            Cfg::Trpo(c) => OnPolicy::Trpo(c.clone()),
            Cfg::Sac(c) => {
                let ck = ck.as_ref().map(|(c, m)| (*c, m.as_str()));
                let t =
                    irl_deep::rl::sac::train_sac_with(sim, c, steps, seed, source.as_mut(), ck, p)?;
                return Ok(Out::Off(OffRun {
                    policy: t.policy,
                    steps: t.steps,
                    gradient_steps: t.gradient_steps,
                    extra: vec![("ent_coef", t.ent_coef)],
                    log: t.log,
                    returns: t.episode_returns,
                    best: t.best,
                }));
            }
            Cfg::Td3(c) => {
                let ck = ck.as_ref().map(|(c, m)| (*c, m.as_str()));
                let t = irl_deep::rl::train_td3(sim, c, steps, seed, source.as_mut(), ck, p)?;
                return Ok(Out::Off(OffRun {
                    policy: t.policy,
                    steps: t.steps,
                    gradient_steps: t.gradient_steps,
                    extra: vec![],
                    log: t.log,
                    returns: t.episode_returns,
                    best: t.best,
                }));
            }
            Cfg::Dqn(c) => {
                let ck = ck.as_ref().map(|(c, m)| (*c, m.as_str()));
                let t = irl_deep::rl::train_dqn(sim, c, steps, seed, source.as_mut(), ck, p)?;
                return Ok(Out::Off(OffRun {
                    policy: t.policy,
                    steps: t.steps,
                    gradient_steps: t.gradient_steps,
                    extra: c.ent_coef.map(|a| ("ent_coef", a)).into_iter().collect(),
                    log: t.log,
                    returns: t.episode_returns,
                    best: t.best,
                }));
            }
        };
        let ck = ck.as_ref().map(|(c, m)| (*c, m.as_str()));
        irl_deep::rl::on_policy::train_with(sim, &algo, steps, seed, source.as_mut(), ck, p)
            .map(Out::On)
    })
    .map_err(|e| raised_or(py, &raised, &format!("irl.train(\"{algo}\")"), e))?;
    let seconds = start.elapsed().as_secs_f64();
    let done = match &trained {
        Out::On(t) => t.steps,
        Out::Off(t) => t.steps,
    };
    let mut meta = vec![
        ("algo".to_string(), algo.to_string()),
        ("seed".to_string(), seed.to_string()),
        ("steps".to_string(), done.to_string()),
        ("config".to_string(), text),
        ("reward".to_string(), reward.unwrap_or_else(|| "env".into())),
    ];
    let (policy, info) = match trained {
        Out::On(t) => (t.policy.clone(), info_of(py, &t, seconds)?),
        Out::Off(t) => {
            let d = off_info_of(py, t.steps, &t.returns, &t.log, t.best, seconds)?;
            d.set_item("gradient_steps", t.gradient_steps)?;
            for (k, v) in &t.extra {
                d.set_item(*k, *v)?;
                meta.push((k.to_string(), format!("{v:?}")));
            }
            (t.policy, d)
        }
    };
    Ok((policy_of(policy, &env_id, meta), info))
}

/// A learned reward on a simulator (GAIL's discriminator, AIRL's g and h).
#[pyclass(name = "LearnedReward", module = "irl._irl", dict)]
pub struct PyLearnedReward {
    inner: LearnedReward,
    metadata: Vec<(String, String)>,
}

#[pymethods]
impl PyLearnedReward {
    /// Write the reward file (`.safetensors`, for `irl train --reward`), atomically.
    fn save(&self, path: PathBuf) -> PyResult<()> {
        let extra: Vec<(&str, &str)> = self
            .metadata
            .iter()
            .map(|(k, v)| (k.as_str(), v.as_str()))
            .collect();
        self.inner.save(&path, &extra).map_err(py_err)
    }
    /// The weight w of the entropy bonus when re-optimised (AIRL's w, GAIL 0).
    #[getter]
    fn entropy_weight(&self) -> f64 {
        self.inner.entropy_weight
    }
    #[getter]
    fn env_id(&self) -> &str {
        &self.inner.env
    }
}

/// Imitation on a simulator: `(policy, learned reward or None, info)`.
#[pyfunction]
#[pyo3(signature = (algo, env, demos, steps=300_000, seed=0, settings_json="{}", generator="trpo", expert=None, time_limit=None, tuned_for=None, quiet=true, checkpoint=None, checkpoint_every=10, resume=false, demo_terminal=None))]
#[allow(clippy::too_many_arguments)]
fn imitate<'py>(
    py: Python<'py>,
    algo: &str,
    env: &Bound<'py, PyAny>,
    demos: Option<&PyTrajectories>,
    steps: u64,
    seed: u64,
    settings_json: &str,
    generator: &str,
    expert: Option<&PyPolicy>,
    time_limit: Option<usize>,
    tuned_for: Option<&str>,
    quiet: bool,
    checkpoint: Option<PathBuf>,
    checkpoint_every: u64,
    resume: bool,
    demo_terminal: Option<&str>,
) -> PyResult<(PyPolicy, Option<PyLearnedReward>, Bound<'py, PyDict>)> {
    // A user's environment has no termination test: the demonstrations' `terminated` key, or
    // the rule the caller names, tells a fall from a time limit (see `TerminalTest`).
    let rule = match demo_terminal {
        None => TerminalTest::Unknown,
        Some("flags") => TerminalTest::Flags,
        Some("never") => TerminalTest::Never,
        Some(o) => {
            return Err(bad(format!(
                "demo_terminal={o:?}: expected \"flags\" (every `terminal` flag a termination) or \"never\""
            )));
        }
    };
    let ck = checkpoint_of(checkpoint, checkpoint_every, resume)?;
    let ck = ck.as_ref();
    let target = Target::of(env, time_limit, seed)?;
    let defaults = target.defaults_id(tuned_for)?;
    let (obs_space, act_space, limit) = target.spaces()?;
    let custom = matches!(target, Target::Custom(_));
    let layers = layer_of(settings_json, algo)?;
    let expert_of = |d: &PyTrajectories| -> PyResult<irl_deep::expert::ExpertData> {
        match &target {
            Target::Id(id) => {
                let e = irl_gym::make(id).map_err(gym_err)?;
                expert_data(&d.inner, e.as_ref()).map_err(py_err)
            }
            Target::Custom(_) => {
                expert_data_for(&d.inner, &obs_space, &act_space, limit, rule).map_err(py_err)
            }
        }
    };
    let start = std::time::Instant::now();
    let base = |name: &str, steps: u64| {
        vec![
            ("algo".to_string(), name.to_string()),
            ("seed".to_string(), seed.to_string()),
            ("steps".to_string(), steps.to_string()),
        ]
    };
    let raised = target.raised();
    let call = format!("irl.imitate(\"{algo}\")");
    match algo {
        "gail" | "airl" => {
            if steps == 0 {
                return Err(bad("steps must be at least 1"));
            }
            let d = demos.ok_or_else(|| bad(format!("{algo} needs demos")))?;
            let expert = expert_of(d)?;
            let (own, gen_layers) = split_generator(layers);
            let g =
                irl_deep::settings::on_policy(generator, &defaults, gen_layers).map_err(py_err)?;
            let (env_id, user_env) = target.into_parts();
            let id = env_id.as_str();
            let (trained, learned, text) = if algo == "gail" {
                // As the command line: the learner's defaults of the TRPO setup, the
                // generator replaced.
                let cfg = GailConfig {
                    generator: g,
                    ..merge(&GailConfig::trpo(&defaults), own, "gail").map_err(py_err)?
                };
                cfg.validate()
                    .map_err(|m| bad(format!("gail settings: {m}")))?;
                let text = irl_deep::settings::toml_with_generator(&cfg, &cfg.generator)
                    .map_err(py_err)?;
                let fit = detached(py, quiet, "learn gail", |p| {
                    p.set_len(steps);
                    train_gail(simulator(id, user_env), &expert, &cfg, steps, seed, ck, p)
                })
                .map_err(|e| raised_or(py, &raised, &call, e))?;
                let learned = fit.reward.learned(id);
                (fit.trained, learned, text)
            } else {
                let cfg = AirlConfig {
                    generator: g,
                    ..merge(&AirlConfig::trpo(&defaults), own, "airl").map_err(py_err)?
                };
                cfg.validate()
                    .map_err(|m| bad(format!("airl settings: {m}")))?;
                let text = irl_deep::settings::toml_with_generator(&cfg, &cfg.generator)
                    .map_err(py_err)?;
                let fit = detached(py, quiet, "learn airl", |p| {
                    p.set_len(steps);
                    train_airl(simulator(id, user_env), &expert, &cfg, steps, seed, ck, p)
                })
                .map_err(|e| raised_or(py, &raised, &call, e))?;
                let learned = fit.reward.learned(id, &act_space);
                (fit.trained, learned, text)
            };
            let mut meta = base(algo, trained.steps);
            meta.push(("config".to_string(), text));
            let info = info_of(py, &trained, start.elapsed().as_secs_f64())?;
            let reward = PyLearnedReward {
                inner: learned,
                metadata: meta.clone(),
            };
            Ok((policy_of(trained.policy, &env_id, meta), Some(reward), info))
        }
        "bc" => {
            let d = demos.ok_or_else(|| bad("bc needs demos"))?;
            let expert = expert_of(d)?;
            let cfg: BcConfig = merge(&BcConfig::default(), layers, "bc").map_err(py_err)?;
            cfg.validate()
                .map_err(|m| bad(format!("bc settings: {m}")))?;
            let space = action_space_of(&act_space);
            let fit = detached(py, quiet, "learn bc", |p| {
                train_bc(&expert, space, &cfg, seed, ck, p)
            })?;
            let mut meta = base("bc", 0);
            meta.retain(|(k, _)| k != "steps");
            meta.push(("epochs".to_string(), cfg.epochs.to_string()));
            meta.push((
                "config".to_string(),
                toml::to_string(&cfg).map_err(|e| bad(e.to_string()))?,
            ));
            let info = PyDict::new(py);
            info.set_item("updates", fit.updates)?;
            info.set_item(
                "losses",
                fit.epochs.iter().map(|e| e.loss).collect::<Vec<_>>(),
            )?;
            info.set_item("seconds", start.elapsed().as_secs_f64())?;
            let env_id = target.into_parts().0;
            Ok((policy_of(fit.policy, &env_id, meta), None, info))
        }
        "dagger" => {
            if custom {
                return Err(bad(
                    "dagger: queries its expert on a built-in simulator; give an env id",
                ));
            }
            let teacher = expert.ok_or_else(|| bad("dagger needs expert= a Policy to query"))?;
            let extra = demos.map(expert_of).transpose()?;
            let env_id = target.into_parts().0;
            let cfg: DaggerConfig =
                merge(&DaggerConfig::default(), layers, "dagger").map_err(py_err)?;
            cfg.validate()
                .map_err(|m| bad(format!("dagger settings: {m}")))?;
            let fit = detached(py, quiet, "learn dagger", |p| {
                p.set_len(cfg.rounds as u64);
                train_dagger(&env_id, &teacher.inner, extra.as_ref(), &cfg, seed, ck, p)
            })?;
            let mut meta = base("dagger", fit.steps);
            meta.push((
                "config".to_string(),
                toml::to_string(&cfg).map_err(|e| bad(e.to_string()))?,
            ));
            let info = PyDict::new(py);
            info.set_item("steps", fit.steps)?;
            info.set_item(
                "round_returns",
                fit.rounds.iter().map(|r| r.mean_return).collect::<Vec<_>>(),
            )?;
            info.set_item("seconds", start.elapsed().as_secs_f64())?;
            Ok((policy_of(fit.policy, &env_id, meta), None, info))
        }
        "sqil" => {
            use irl_deep::sqil::{SqilAgent, learn_sqil};
            if steps == 0 {
                return Err(bad("steps must be at least 1"));
            }
            let d = demos.ok_or_else(|| bad("sqil needs demos"))?;
            let expert = expert_of(d)?;
            // As the command line: the agent's defaults for the task, then the settings.
            let discrete = matches!(act_space, Space::Discrete { .. });
            let (agent, text) = match SqilAgent::for_env(&defaults, discrete) {
                SqilAgent::Sac(base) => {
                    let c: SacConfig = merge(&base, layers, "sqil").map_err(py_err)?;
                    let t = toml::to_string(&c).map_err(|e| bad(e.to_string()))?;
                    (SqilAgent::Sac(c), t)
                }
                SqilAgent::SoftQ(base) => {
                    let c: DqnConfig = merge(&base, layers, "sqil").map_err(py_err)?;
                    let t = toml::to_string(&c).map_err(|e| bad(e.to_string()))?;
                    (SqilAgent::SoftQ(c), t)
                }
            };
            let (env_id, user_env) = target.into_parts();
            let run = detached(py, quiet, "learn sqil", |p| {
                p.set_len(steps);
                let ck = ck.map(|c| (c, "sqil"));
                learn_sqil(
                    simulator(&env_id, user_env),
                    &expert,
                    &agent,
                    steps,
                    seed,
                    ck,
                    p,
                )
            })
            .map_err(|e| raised_or(py, &raised, &call, e))?;
            let seconds = start.elapsed().as_secs_f64();
            let info = off_info_of(
                py,
                run.steps,
                &run.episode_returns,
                &run.log,
                run.best,
                seconds,
            )?;
            info.set_item("gradient_steps", run.gradient_steps)?;
            info.set_item("agent", agent.name())?;
            let meta = vec![
                ("algo".to_string(), "sqil".to_string()),
                ("agent".to_string(), agent.name().to_string()),
                ("seed".to_string(), seed.to_string()),
                ("steps".to_string(), run.steps.to_string()),
                ("config".to_string(), text),
            ];
            Ok((policy_of(run.policy, &env_id, meta), None, info))
        }
        _ => Err(bad(format!(
            "unknown imitation learner `{algo}`: expected gail, airl, bc, dagger or sqil"
        ))),
    }
}

fn episodes_of(
    py: Python<'_>,
    policy: &PyPolicy,
    env: Option<&str>,
    episodes: usize,
    seed: u64,
    deterministic: bool,
) -> PyResult<(String, irl_deep::rl::EpisodeSet)> {
    if episodes == 0 {
        return Err(bad("episodes must be at least 1"));
    }
    let id = env.unwrap_or(&policy.env).to_string();
    known_env(&id)?;
    let p = &policy.inner;
    let set = detached(py, true, "episodes", |_| {
        irl_deep::rl::run_episodes(p, &id, episodes, seed, deterministic)
    })?;
    Ok((id, set))
}

/// Demonstrations from a policy on a simulator (`irl rollout`).
#[pyfunction]
#[pyo3(signature = (policy, env=None, episodes=10, seed=0, deterministic=false))]
fn rollout(
    py: Python<'_>,
    policy: &PyPolicy,
    env: Option<&str>,
    episodes: usize,
    seed: u64,
    deterministic: bool,
) -> PyResult<PyTrajectories> {
    let (_, set) = episodes_of(py, policy, env, episodes, seed, deterministic)?;
    let t = set
        .to_trajectories(policy.inner.space().is_discrete())
        .map_err(py_err)?;
    Ok(PyTrajectories { inner: t })
}

/// A policy's returns on a simulator (`irl evaluate`).
#[pyfunction]
#[pyo3(signature = (policy, env=None, episodes=50, seed=0, deterministic=true))]
fn evaluate_policy<'py>(
    py: Python<'py>,
    policy: &PyPolicy,
    env: Option<&str>,
    episodes: usize,
    seed: u64,
    deterministic: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let (id, set) = episodes_of(py, policy, env, episodes, seed, deterministic)?;
    let (mean, std) = set.mean_std_return();
    let lengths: Vec<usize> = set.rews.iter().map(Vec::len).collect();
    let d = PyDict::new(py);
    d.set_item("env", id)?;
    d.set_item("episodes", episodes)?;
    d.set_item("deterministic", deterministic)?;
    d.set_item("mean_return", mean)?;
    d.set_item("std_return", std)?;
    d.set_item(
        "mean_length",
        lengths.iter().sum::<usize>() as f64 / lengths.len() as f64,
    )?;
    d.set_item("returns", set.returns())?;
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(rollout, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate_policy, m)?)?;
    m.add_class::<PyEnv>()?;
    m.add_class::<PyVecEnv>()?;
    m.add_class::<PyPolicy>()?;
    m.add_class::<PyLearnedReward>()?;
    m.add_function(wrap_pyfunction!(train, m)?)?;
    m.add_function(wrap_pyfunction!(imitate, m)?)?;
    m.add("ENV_IDS", irl_gym::ENV_IDS.to_vec())?;
    Ok(())
}

/// A user's Gymnasium `VectorEnv`, stepped from Rust: the GIL is held only inside
/// `reset` / `step`. Same-step autoreset is what the learners expect: an env in
/// `AutoresetMode.SAME_STEP` gives the reached observation in `info["final_obs"]`; one with
/// autoreset `DISABLED` is reset here (`reset(options={"reset_mask": done})`); next-step
/// autoreset (Gymnasium's default) would spend an action on every reset and is refused.
pub(crate) struct GymVectorEnv {
    env: Py<PyAny>,
    n: usize,
    obs_dim: usize,
    obs_space: Space,
    act_space: Space,
    act_dtype: Py<PyAny>,
    time_limit: usize,
    same_step: bool,
    seed: u64,
    ret: Vec<f64>,
    len: Vec<usize>,
    /// The calls of `step` so far (for the note on what the environment raised).
    steps: u64,
    /// What the environment raised: the call that stepped it ends with that.
    raised: Raised,
}

fn box_of(space: &Bound<'_, PyAny>, what: &str) -> PyResult<Space> {
    let np = space.py().import("numpy")?;
    let flat = |k: &str| -> PyResult<Vec<f64>> {
        np.call_method1("asarray", (space.getattr(k)?, "float64"))?
            .call_method0("ravel")?
            .extract()
    };
    let shape: Vec<usize> = space.getattr("shape")?.extract()?;
    if shape.len() != 1 {
        return Err(bad(format!(
            "{what}: a Box of shape {shape:?}; the learners take flat (1-D) boxes"
        )));
    }
    Ok(Space::Box {
        low: flat("low")?,
        high: flat("high")?,
    })
}

impl GymVectorEnv {
    pub(crate) fn new(env: &Bound<'_, PyAny>, time_limit: usize, seed: u64) -> PyResult<Self> {
        let py = env.py();
        let spaces = py.import("gymnasium.spaces")?;
        let n: usize = env.getattr("num_envs")?.extract()?;
        if n == 0 {
            return Err(bad("the VectorEnv has no environments"));
        }
        let obs = env.getattr("single_observation_space")?;
        if !obs.is_instance(&spaces.getattr("Box")?)? {
            return Err(bad(
                "single_observation_space: expected a gymnasium.spaces.Box",
            ));
        }
        let obs_space = box_of(&obs, "single_observation_space")?;
        let act = env.getattr("single_action_space")?;
        let act_space = if act.is_instance(&spaces.getattr("Discrete")?)? {
            let start: i64 = act.getattr("start")?.extract()?;
            if start != 0 {
                return Err(bad("single_action_space: a Discrete space must start at 0"));
            }
            Space::Discrete {
                n: act.getattr("n")?.extract()?,
            }
        } else if act.is_instance(&spaces.getattr("Box")?)? {
            box_of(&act, "single_action_space")?
        } else {
            return Err(bad(
                "single_action_space: expected gymnasium.spaces.Discrete or Box",
            ));
        };
        let mode = env
            .getattr("metadata")?
            .call_method1("get", ("autoreset_mode",))?;
        let modes = py.import("gymnasium.vector")?.getattr("AutoresetMode")?;
        let same_step = if mode.is_none() || mode.eq(modes.getattr("NEXT_STEP")?)? {
            return Err(bad(
                "the VectorEnv resets on the next step (Gymnasium's default); make it with autoreset_mode=gymnasium.vector.AutoresetMode.SAME_STEP (or DISABLED)",
            ));
        } else {
            mode.eq(modes.getattr("SAME_STEP")?)?
        };
        Ok(GymVectorEnv {
            env: env.clone().unbind(),
            n,
            obs_dim: obs_space.dim(),
            obs_space,
            act_dtype: act.getattr("dtype")?.unbind(),
            act_space,
            time_limit,
            same_step,
            seed,
            ret: vec![0.0; n],
            len: vec![0; n],
            steps: 0,
            raised: Raised::default(),
        })
    }

    /// A Python error as the learner's: the run stops on it (the call that stepped the
    /// environment re-raises what the environment raised, see [`raised_or`]).
    fn err(&self, py: Python<'_>, e: PyErr) -> irl_gym::Error {
        if e.is_instance_of::<pyo3::exceptions::PyKeyboardInterrupt>(py) {
            self.raised
                .interrupted
                .store(true, std::sync::atomic::Ordering::Relaxed);
        }
        irl_gym::Error::Invalid(format!("the environment raised {e}"))
    }

    /// The result of the user's own code (`reset`, `step`): an exception it raised is kept,
    /// to reach the caller as itself; `what` names the call.
    fn own<T>(&self, py: Python<'_>, r: PyResult<T>, what: impl FnOnce() -> String) -> PyResult<T> {
        r.inspect_err(|e| self.raised.keep(py, e, what()))
    }

    fn rows(&self, x: &Bound<'_, PyAny>, out: &mut [f64], what: &str) -> PyResult<()> {
        let np = x.py().import("numpy")?;
        let a = np.call_method1("ascontiguousarray", (x, "float64"))?;
        let a = a.call_method0("ravel")?;
        let a = a.cast::<PyArray1<f64>>()?.readonly();
        let a = a.as_slice()?;
        if a.len() != out.len() {
            return Err(bad(format!(
                "{what}: {} numbers, expected {} ({} environments × {})",
                a.len(),
                out.len(),
                self.n,
                out.len() / self.n
            )));
        }
        if let Some(v) = a.iter().find(|v| !v.is_finite()) {
            return Err(bad(format!(
                "{what}: an entry is {v}, expected finite numbers"
            )));
        }
        out.copy_from_slice(a);
        Ok(())
    }
}

impl irl_gym::VectorEnv for GymVectorEnv {
    fn num_envs(&self) -> usize {
        self.n
    }
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    fn act_dim(&self) -> usize {
        self.act_space.dim()
    }
    fn observation_space(&self) -> Space {
        self.obs_space.clone()
    }
    fn action_space(&self) -> Space {
        self.act_space.clone()
    }
    fn max_episode_steps(&self) -> usize {
        self.time_limit
    }

    fn reset(&mut self, out: &mut VecStep) -> Result<(), irl_gym::Error> {
        Python::attach(|py| -> PyResult<()> {
            let kw = PyDict::new(py);
            kw.set_item("seed", self.seed)?;
            let r = self.own(
                py,
                self.env.bind(py).call_method("reset", (), Some(&kw)),
                || format!("reset(seed={})", self.seed),
            )?;
            let obs = r.get_item(0)?;
            self.rows(&obs, &mut out.obs, "reset's observations")
        })
        .map_err(|e| Python::attach(|py| self.err(py, e)))?;
        out.final_obs.copy_from_slice(&out.obs);
        out.rewards.fill(0.0);
        out.terminated.fill(false);
        out.truncated.fill(false);
        out.episode_return.fill(0.0);
        out.episode_len.fill(0);
        self.ret.fill(0.0);
        self.len.fill(0);
        Ok(())
    }

    fn step(&mut self, actions: Actions<'_>, out: &mut VecStep) -> Result<(), irl_gym::Error> {
        let d = self.obs_dim;
        self.steps += 1;
        let call = self.steps;
        Python::attach(|py| -> PyResult<()> {
            let np = py.import("numpy")?;
            let a = match actions {
                Actions::Discrete(a) => a.to_vec().into_pyarray(py).into_any(),
                Actions::Continuous(a) => {
                    let k = self.act_space.dim();
                    Array2::from_shape_vec((self.n, k), a.to_vec())
                        .map_err(|e| bad(e.to_string()))?
                        .into_pyarray(py)
                        .into_any()
                }
            };
            let a = np.call_method1("asarray", (a, self.act_dtype.bind(py)))?;
            let r = self.own(py, self.env.bind(py).call_method1("step", (a,)), || {
                format!("step() (call {call} of the run)")
            })?;
            let (obs, rew, term, trunc, info) = (
                r.get_item(0)?,
                r.get_item(1)?,
                r.get_item(2)?,
                r.get_item(3)?,
                r.get_item(4)?,
            );
            self.rows(&obs, &mut out.obs, "step's observations")?;
            self.rows(&rew, &mut out.rewards, "step's rewards")?;
            let flags = |x: &Bound<'_, PyAny>| -> PyResult<Vec<bool>> {
                np.call_method1("asarray", (x, "bool"))?
                    .call_method0("ravel")?
                    .extract()
            };
            let (te, tr) = (flags(&term)?, flags(&trunc)?);
            if te.len() != self.n || tr.len() != self.n {
                return Err(bad(
                    "step's terminations / truncations: one flag per environment expected",
                ));
            }
            out.terminated.copy_from_slice(&te);
            out.truncated.copy_from_slice(&tr);
            out.final_obs.copy_from_slice(&out.obs);
            let done: Vec<bool> = te.iter().zip(&tr).map(|(a, b)| *a || *b).collect();
            if !done.iter().any(|&x| x) {
                return Ok(());
            }
            if self.same_step {
                let fo = info.get_item("final_obs").map_err(|_| {
                    bad("step: an episode ended but info has no `final_obs` (same-step autoreset)")
                })?;
                for i in (0..self.n).filter(|&i| done[i]) {
                    let row = fo.get_item(i)?;
                    self.rows(
                        &row,
                        &mut out.final_obs[i * d..(i + 1) * d],
                        "info[\"final_obs\"]",
                    )?;
                }
            } else {
                let kw = PyDict::new(py);
                let opts = PyDict::new(py);
                opts.set_item("reset_mask", done.clone().into_pyarray(py))?;
                kw.set_item("options", opts)?;
                let r = self.own(py, self.env.bind(py).call_method("reset", (), Some(&kw)), || {
                    format!("reset(options={{\"reset_mask\": ...}}) (after step() call {call} of the run)")
                })?;
                let mut fresh = vec![0.0; self.n * d];
                self.rows(&r.get_item(0)?, &mut fresh, "reset's observations")?;
                for i in (0..self.n).filter(|&i| done[i]) {
                    out.obs[i * d..(i + 1) * d].copy_from_slice(&fresh[i * d..(i + 1) * d]);
                }
            }
            Ok(())
        })
        .map_err(|e| Python::attach(|py| self.err(py, e)))?;
        for i in 0..self.n {
            self.ret[i] += out.rewards[i];
            self.len[i] += 1;
            if out.terminated[i] || out.truncated[i] {
                out.episode_return[i] = self.ret[i];
                out.episode_len[i] = self.len[i];
                self.ret[i] = 0.0;
                self.len[i] = 0;
            }
        }
        Ok(())
    }
}
