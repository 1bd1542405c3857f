//! The simulator half: Gymnasium-exact environments (one, or a vector with same-step
//! autoreset), policies, reinforcement learning and imitation.

use std::path::PathBuf;
use std::sync::Mutex;

use ndarray::{Array2, ArrayView2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use irl::Progress as _;
use irl_deep::adversarial::airl::{AirlConfig, train_airl};
use irl_deep::adversarial::bc::{BcConfig, train_bc};
use irl_deep::adversarial::dagger::{DaggerConfig, train_dagger};
use irl_deep::adversarial::gail::{GailConfig, train_gail};
use irl_deep::adversarial::reward_file::LearnedReward;
use irl_deep::adversarial::{Generator, expert_data};
use irl_deep::policy::Policy;
use irl_deep::rl::rollout::action_space_of;
use irl_deep::rl::{PpoConfig, Trained, TrpoConfig, train_ppo, train_trpo};
use irl_deep::settings::{Layers, merge, split_generator};
use irl_gym::{Action, Actions, Space, VecEnv, VecStep};

use crate::tabular::PyTrajectories;
use crate::{bad, detached, py_err};

fn gym_err(e: irl_gym::Error) -> PyErr {
    bad(e.to_string())
}

fn known_env(id: &str) -> PyResult<()> {
    if irl_gym::ENV_IDS.contains(&id) {
        Ok(())
    } else {
        Err(bad(format!(
            "unknown environment `{id}` (known: {})",
            irl_gym::ENV_IDS.join(", ")
        )))
    }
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
    fn arrays<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>) {
        let d = self.out.obs.len() / self.out.rewards.len().max(1);
        let n = self.out.rewards.len();
        let shape = |v: &Vec<f64>| Array2::from_shape_vec((n, d), v.clone()).expect("n × d");
        (
            shape(&self.out.obs).into_pyarray(py),
            shape(&self.out.final_obs).into_pyarray(py),
        )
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
        env.reset(&mut self.out).map_err(gym_err)?;
        Ok(self.arrays(py).0)
    }

    /// One step of every environment: `(obs, rewards, terminated, truncated, final_obs)`.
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
        Bound<'py, PyArray2<f64>>,
    )> {
        let np = py.import("numpy")?;
        let env = self.env.get_mut().unwrap_or_else(|p| p.into_inner());
        if self.discrete {
            let a = np.call_method1("ascontiguousarray", (actions, "int64"))?;
            let a = a.cast::<PyArray1<i64>>()?.readonly();
            env.step(Actions::Discrete(a.as_slice()?), &mut self.out)
                .map_err(gym_err)?;
        } else {
            let a = np
                .call_method1("ascontiguousarray", (actions, "float64"))?
                .call_method0("ravel")?;
            let a = a.cast::<PyArray1<f64>>()?.readonly();
            env.step(Actions::Continuous(a.as_slice()?), &mut self.out)
                .map_err(gym_err)?;
        }
        let (obs, final_obs) = self.arrays(py);
        Ok((
            obs,
            self.out.rewards.clone().into_pyarray(py),
            self.out.terminated.clone().into_pyarray(py),
            self.out.truncated.clone().into_pyarray(py),
            final_obs,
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

    /// Write the policy file, atomically, with its metadata.
    fn save(&self, path: PathBuf) -> PyResult<()> {
        let extra: Vec<(&str, &str)> = self
            .metadata
            .iter()
            .filter(|(k, _)| !is_structural(k))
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
        let acts = act(&self.inner, x, deterministic, seed);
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
        if ndim == 1 {
            if discrete {
                return out.get_item(0);
            }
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

/// Keys the policy file writes itself (not run metadata).
fn is_structural(k: &str) -> bool {
    matches!(
        k,
        "format"
            | "env"
            | "obs_dim"
            | "act_dim"
            | "action_space"
            | "hidden"
            | "activation"
            | "n_actions"
            | "low"
            | "high"
            | "obs_norm"
            | "version"
    ) || k.starts_with("irl_")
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

fn policy_of(t: &Trained, env: &str, meta: Vec<(String, String)>) -> PyPolicy {
    let mut metadata = vec![("env".to_string(), env.to_string())];
    metadata.extend(meta);
    PyPolicy {
        inner: t.policy.clone(),
        env: env.to_string(),
        metadata,
    }
}

fn info_of<'py>(py: Python<'py>, t: &Trained, seconds: f64) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let r = &t.episode_returns;
    let tail = &r[r.len().saturating_sub(100)..];
    d.set_item("steps", t.steps)?;
    d.set_item("episodes", r.len())?;
    d.set_item(
        "train_mean_return_last100",
        (!tail.is_empty()).then(|| tail.iter().sum::<f64>() / tail.len() as f64),
    )?;
    d.set_item("episode_returns", r.clone().into_pyarray(py))?;
    d.set_item("curve", t.curve.clone())?;
    d.set_item("seconds", seconds)?;
    Ok(d)
}

/// Reinforcement learning: `(policy, info)`.
#[pyfunction]
#[pyo3(signature = (algo, env_id, steps, seed=0, settings_json="{}", reward=None, reward_entropy=None, quiet=true))]
#[allow(clippy::too_many_arguments)]
fn train<'py>(
    py: Python<'py>,
    algo: &str,
    env_id: &str,
    steps: u64,
    seed: u64,
    settings_json: &str,
    reward: Option<String>,
    reward_entropy: Option<f64>,
    quiet: bool,
) -> PyResult<(PyPolicy, Bound<'py, PyDict>)> {
    known_env(env_id)?;
    if steps == 0 {
        return Err(bad("steps must be at least 1"));
    }
    let layers = layer_of(settings_json, algo)?;
    enum Cfg {
        Ppo(PpoConfig),
        Trpo(TrpoConfig),
    }
    let (cfg, text) = match algo {
        "ppo" => {
            let c: PpoConfig = merge(&PpoConfig::for_env(env_id), layers, algo).map_err(py_err)?;
            c.validate()
                .map_err(|m| bad(format!("ppo settings: {m}")))?;
            let t = toml::to_string(&c).map_err(|e| bad(e.to_string()))?;
            (Cfg::Ppo(c), t)
        }
        "trpo" => {
            let c: TrpoConfig =
                merge(&TrpoConfig::for_env(env_id), layers, algo).map_err(py_err)?;
            c.validate()
                .map_err(|m| bad(format!("trpo settings: {m}")))?;
            let t = toml::to_string(&c).map_err(|e| bad(e.to_string()))?;
            (Cfg::Trpo(c), t)
        }
        _ => {
            return Err(bad(format!(
                "unknown algorithm `{algo}`: expected ppo or trpo"
            )));
        }
    };
    let start = std::time::Instant::now();
    let spec = reward.clone();
    let trained = detached(py, quiet, &format!("train {algo}"), move |p| {
        let mut source =
            irl_cli::cmd::train::reward_source(spec.as_deref(), reward_entropy, env_id).map_err(
                |e| match e.downcast::<irl::Error>() {
                    Ok(e) => e,
                    Err(e) => irl::Error::invalid(format!("{e:#}")),
                },
            )?;
        p.set_len(steps);
        match &cfg {
            Cfg::Ppo(c) => train_ppo(env_id, c, steps, seed, source.as_mut(), p),
            Cfg::Trpo(c) => train_trpo(env_id, c, steps, seed, source.as_mut(), p),
        }
    })?;
    let seconds = start.elapsed().as_secs_f64();
    let meta = vec![
        ("algo".to_string(), algo.to_string()),
        ("seed".to_string(), seed.to_string()),
        ("steps".to_string(), trained.steps.to_string()),
        ("config".to_string(), text),
        ("reward".to_string(), reward.unwrap_or_else(|| "env".into())),
    ];
    let info = info_of(py, &trained, seconds)?;
    Ok((policy_of(&trained, env_id, meta), info))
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

fn settings_toml<C: serde::Serialize>(cfg: &C, generator: &Generator) -> PyResult<String> {
    let g = match generator {
        Generator::Trpo(c) => toml::to_string(c),
        Generator::Ppo(c) => toml::to_string(c),
    }
    .map_err(|e| bad(e.to_string()))?;
    let own = toml::to_string(cfg).map_err(|e| bad(e.to_string()))?;
    Ok(format!("{own}\n[generator]\n{g}"))
}

fn generator_of(env_id: &str, name: &str, layers: Layers) -> PyResult<Generator> {
    Ok(match name {
        "trpo" => Generator::Trpo(
            merge(&TrpoConfig::for_env(env_id), layers, "generator").map_err(py_err)?,
        ),
        "ppo" => {
            Generator::Ppo(merge(&PpoConfig::for_env(env_id), layers, "generator").map_err(py_err)?)
        }
        _ => return Err(bad(format!("generator `{name}`: expected trpo or ppo"))),
    })
}

/// Imitation on a simulator: `(policy, learned reward or None, info)`.
#[pyfunction]
#[pyo3(signature = (algo, env_id, demos, steps=300_000, seed=0, settings_json="{}", generator="trpo", expert=None, quiet=true))]
#[allow(clippy::too_many_arguments)]
fn imitate<'py>(
    py: Python<'py>,
    algo: &str,
    env_id: &str,
    demos: Option<&PyTrajectories>,
    steps: u64,
    seed: u64,
    settings_json: &str,
    generator: &str,
    expert: Option<&PyPolicy>,
    quiet: bool,
) -> PyResult<(PyPolicy, Option<PyLearnedReward>, Bound<'py, PyDict>)> {
    known_env(env_id)?;
    let env = irl_gym::make(env_id).map_err(gym_err)?;
    let layers = layer_of(settings_json, algo)?;
    let expert_of = |d: &PyTrajectories| expert_data(&d.inner, env.as_ref()).map_err(py_err);
    let start = std::time::Instant::now();
    let base = |name: &str, steps: u64| {
        vec![
            ("algo".to_string(), name.to_string()),
            ("seed".to_string(), seed.to_string()),
            ("steps".to_string(), steps.to_string()),
        ]
    };
    match algo {
        "gail" | "airl" => {
            if steps == 0 {
                return Err(bad("steps must be at least 1"));
            }
            let d = demos.ok_or_else(|| bad(format!("{algo} needs demos")))?;
            let expert = expert_of(d)?;
            let (own, gen_layers) = split_generator(layers);
            let g = generator_of(env_id, generator, gen_layers)?;
            let (trained, learned, text) = if algo == "gail" {
                // As the command line: the learner's defaults of the TRPO setup, the
                // generator replaced.
                let cfg = GailConfig {
                    generator: g,
                    ..merge(&GailConfig::trpo(env_id), own, "gail").map_err(py_err)?
                };
                cfg.validate()
                    .map_err(|m| bad(format!("gail settings: {m}")))?;
                let text = settings_toml(&cfg, &cfg.generator)?;
                let fit = detached(py, quiet, "learn gail", |p| {
                    p.set_len(steps);
                    train_gail(env_id, &expert, &cfg, steps, seed, p)
                })?;
                let learned = fit.reward.learned(env_id);
                (fit.trained, learned, text)
            } else {
                let cfg = AirlConfig {
                    generator: g,
                    ..merge(&AirlConfig::trpo(env_id), own, "airl").map_err(py_err)?
                };
                cfg.validate()
                    .map_err(|m| bad(format!("airl settings: {m}")))?;
                let text = settings_toml(&cfg, &cfg.generator)?;
                let space = env.action_space();
                let fit = detached(py, quiet, "learn airl", |p| {
                    p.set_len(steps);
                    train_airl(env_id, &expert, &cfg, steps, seed, p)
                })?;
                let learned = fit.reward.learned(env_id, &space);
                (fit.trained, learned, text)
            };
            let mut meta = base(algo, trained.steps);
            meta.push(("config".to_string(), text));
            let info = info_of(py, &trained, start.elapsed().as_secs_f64())?;
            let reward = PyLearnedReward {
                inner: learned,
                metadata: meta.clone(),
            };
            Ok((policy_of(&trained, env_id, meta), Some(reward), info))
        }
        "bc" => {
            let d = demos.ok_or_else(|| bad("bc needs demos"))?;
            let expert = expert_of(d)?;
            let cfg: BcConfig = merge(&BcConfig::default(), layers, "bc").map_err(py_err)?;
            cfg.validate()
                .map_err(|m| bad(format!("bc settings: {m}")))?;
            let space = action_space_of(&env.action_space());
            let fit = detached(py, quiet, "learn bc", |p| {
                train_bc(&expert, space, &cfg, seed, p)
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
            let mut metadata = vec![("env".to_string(), env_id.to_string())];
            metadata.extend(meta);
            let policy = PyPolicy {
                inner: fit.policy,
                env: env_id.to_string(),
                metadata,
            };
            Ok((policy, None, info))
        }
        "dagger" => {
            let teacher = expert.ok_or_else(|| bad("dagger needs expert= a Policy to query"))?;
            let extra = demos.map(expert_of).transpose()?;
            let cfg: DaggerConfig =
                merge(&DaggerConfig::default(), layers, "dagger").map_err(py_err)?;
            cfg.validate()
                .map_err(|m| bad(format!("dagger settings: {m}")))?;
            let fit = detached(py, quiet, "learn dagger", |p| {
                p.set_len(cfg.rounds as u64);
                train_dagger(env_id, &teacher.inner, extra.as_ref(), &cfg, seed, p)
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
            let mut metadata = vec![("env".to_string(), env_id.to_string())];
            metadata.extend(meta);
            let policy = PyPolicy {
                inner: fit.policy,
                env: env_id.to_string(),
                metadata,
            };
            Ok((policy, None, info))
        }
        _ => Err(bad(format!(
            "unknown imitation learner `{algo}`: expected gail, airl, bc or dagger"
        ))),
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyEnv>()?;
    m.add_class::<PyVecEnv>()?;
    m.add_class::<PyPolicy>()?;
    m.add_class::<PyLearnedReward>()?;
    m.add_function(wrap_pyfunction!(train, m)?)?;
    m.add_function(wrap_pyfunction!(imitate, m)?)?;
    m.add("ENV_IDS", irl_gym::ENV_IDS.to_vec())?;
    Ok(())
}
