//! `irl-gym`: Gymnasium's classic-control simulators with Gymnasium's exact arithmetic, and a
//! vector of them stepped in one call.
//!
//! Why exact: imitation learning compares against demonstrations and experts made with
//! Gymnasium, so our `CartPole-v1` must be Gymnasium's `CartPole-v1`, not a look-alike. Every
//! environment reproduces Gymnasium 1.4.0's source operation by operation, including where
//! numpy computes in float32 (numpy 2's promotion rules: a Python float next to a float32 is
//! cast to float32) and where it calls `pow` for `x**2` (not always equal to `x * x`), so
//! trajectories agree with Gymnasium's to rounding over hundreds of steps. The fixtures in
//! `tests/fixtures/` (made by `tools/make_gym_fixtures.py`) check that.
//!
//! The `seals/` ids are the fixed-horizon variants of `seals==0.2.1` (imitation's benchmark
//! environments): never terminating, so that an episode's length gives nothing away. They
//! reuse the Gymnasium simulators and are checked the same way against the seals package
//! (`tools/make_seals_fixtures.py`).
//!
//! What is ours: the random number generator (ChaCha8 instead of numpy's PCG64) — reset
//! distributions are Gymnasium's, the draws are not numpy's.
//!
//! Conventions:
//! - Observations are written into `&mut [f64]` slices and hold the float32-rounded values
//!   Gymnasium returns (every environment returns float32 observations).
//! - Rewards are f64. The registered `TimeLimit` is part of every environment ([`make`]):
//!   `truncated` is true once `elapsed_steps >= max_episode_steps` (and stays true, as
//!   Gymnasium's `TimeLimit` does, if one keeps stepping).
//! - [`VecEnv`] resets an environment in the same step that ends its episode (Gymnasium's
//!   `AutoresetMode.SAME_STEP`) and hands back the true final observation, which is what
//!   bootstrapping on truncation needs.
//!
//! ```
//! use irl_gym::{Actions, VecEnv};
//! let mut envs = VecEnv::new("CartPole-v1", 8, 0).unwrap();
//! let mut out = envs.buffers(); // allocated once
//! envs.reset(&mut out).unwrap();
//! let mut returns = vec![];
//! for t in 0..200 {
//!     let actions: Vec<i64> = (0..8).map(|i| ((i + t) % 2) as i64).collect();
//!     envs.step(Actions::Discrete(&actions), &mut out).unwrap();
//!     for i in 0..8 {
//!         if out.done(i) {
//!             // out.final_obs[i*4..i*4+4] is where the episode ended, out.obs the new start
//!             returns.push(out.episode_return[i]);
//!         }
//!     }
//! }
//! assert!(!returns.is_empty());
//! ```

mod acrobot;
mod cartpole;
mod continuous_mountain_car;
mod mountain_car;
#[cfg(feature = "mujoco")]
pub mod mujoco;
mod numpy;
mod pendulum;
mod seals_cartpole;
mod seals_mountain_car;
mod vec_env;

pub use acrobot::Acrobot;
pub use cartpole::CartPole;
pub use continuous_mountain_car::MountainCarContinuous;
pub use mountain_car::MountainCar;
pub use pendulum::Pendulum;
pub use seals_cartpole::SealsCartPole;
pub use seals_mountain_car::SealsMountainCar;
pub use vec_env::{Actions, VecEnv, VecSnapshot, VecStep, VectorEnv};

pub use rand_chacha::ChaCha8Rng;

/// Gymnasium's classic-control ids and seals' variants (with their `seals/` namespace).
pub const CLASSIC_IDS: [&str; 7] = [
    "CartPole-v1",
    "Acrobot-v1",
    "MountainCar-v0",
    "MountainCarContinuous-v0",
    "Pendulum-v1",
    "seals/CartPole-v0",
    "seals/MountainCar-v0",
];

/// Gymnasium's MuJoCo ids, built with the `mujoco` feature (the `mujoco` module).
pub const MUJOCO_IDS: [&str; 9] = [
    "Hopper-v5",
    "HalfCheetah-v5",
    "Walker2d-v5",
    "Swimmer-v5",
    "Ant-v5",
    "Humanoid-v5",
    "InvertedPendulum-v5",
    "InvertedDoublePendulum-v5",
    "Reacher-v5",
];

/// The environment ids [`make`] knows: [`CLASSIC_IDS`], then [`MUJOCO_IDS`] when built
/// with the `mujoco` feature.
#[cfg(feature = "mujoco")]
pub const ENV_IDS: &[&str] = &concat_ids::<16>(&CLASSIC_IDS, &MUJOCO_IDS);
/// The environment ids [`make`] knows: [`CLASSIC_IDS`] (the MuJoCo tasks need the
/// `mujoco` feature).
#[cfg(not(feature = "mujoco"))]
pub const ENV_IDS: &[&str] = &CLASSIC_IDS;

#[cfg(feature = "mujoco")]
const fn concat_ids<const N: usize>(a: &[&'static str], b: &[&'static str]) -> [&'static str; N] {
    let mut out = [""; N];
    let mut i = 0;
    while i < N {
        out[i] = if i < a.len() { a[i] } else { b[i - a.len()] };
        i += 1;
    }
    out
}

/// `Ok` if [`make`] knows `id`; else the error [`make`] gives (which names the known ids,
/// or the `mujoco` feature for a MuJoCo id in a build without it).
pub fn check_id(id: &str) -> Result<(), Error> {
    if ENV_IDS.contains(&id) {
        return Ok(());
    }
    if MUJOCO_IDS.contains(&id) {
        return Err(Error::invalid(format!(
            "environment `{id}` needs irl built with the MuJoCo tasks \
             (cargo build --release --features mujoco, after pip install mujoco==3.17.0)"
        )));
    }
    Err(Error::invalid(format!(
        "unknown environment `{id}` (known: {})",
        ENV_IDS.join(", ")
    )))
}

/// Errors a caller can cause: an unknown id, an invalid action or state.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// Bad input; the message says what and where.
    #[error("{0}")]
    Invalid(String),
}

impl Error {
    fn invalid(msg: impl Into<String>) -> Self {
        Error::Invalid(msg.into())
    }
}

/// An observation or action space, as Gymnasium's `spaces.Box` / `spaces.Discrete`.
#[derive(Debug, Clone, PartialEq)]
pub enum Space {
    /// Actions `0..n`.
    Discrete {
        /// Number of actions.
        n: usize,
    },
    /// A box of `low.len()` dimensions; the bounds are Gymnasium's float32 bounds as f64
    /// (infinite where Gymnasium's are).
    Box {
        /// Lower bound of each dimension.
        low: Vec<f64>,
        /// Upper bound of each dimension.
        high: Vec<f64>,
    },
}

impl Space {
    /// Number of components: the box's dimension, 1 for a discrete space.
    pub fn dim(&self) -> usize {
        match self {
            Space::Discrete { .. } => 1,
            Space::Box { low, .. } => low.len(),
        }
    }

    /// Whether this is a discrete space.
    pub fn is_discrete(&self) -> bool {
        matches!(self, Space::Discrete { .. })
    }

    /// The number of discrete actions, if discrete.
    pub fn n(&self) -> Option<usize> {
        match self {
            Space::Discrete { n } => Some(*n),
            Space::Box { .. } => None,
        }
    }

    fn boxed(low: &[f32], high: &[f32]) -> Space {
        Space::Box {
            low: low.iter().map(|&v| f64::from(v)).collect(),
            high: high.iter().map(|&v| f64::from(v)).collect(),
        }
    }
}

/// One action for one environment.
///
/// `Continuous` follows numpy's arithmetic for a float64 action array, `Continuous32` for a
/// float32 one (the dtype of Gymnasium's action boxes, and what Stable-Baselines3 passes);
/// the two differ only in rounding. Continuous actions outside the bounds are clipped the way
/// the Gymnasium source clips them (the reward of `MountainCarContinuous` uses the unclipped
/// action, as Gymnasium's does).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action<'a> {
    /// An action of a discrete space, in `0..n`.
    Discrete(i64),
    /// A continuous action given as float64 components.
    Continuous(&'a [f64]),
    /// A continuous action given as float32 components.
    Continuous32(&'a [f32]),
}

/// What one step returns besides the observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// The step's reward.
    pub reward: f64,
    /// Gymnasium's `terminated`: the episode reached a terminal state.
    pub terminated: bool,
    /// Gymnasium's `truncated`: the time limit is reached.
    pub truncated: bool,
}

/// A simulator with Gymnasium's semantics, including the registered time limit.
pub trait Env: Send {
    /// Gymnasium id, e.g. `"CartPole-v1"`.
    fn id(&self) -> &'static str;
    /// Gymnasium's `observation_space`.
    fn observation_space(&self) -> Space;
    /// Gymnasium's `action_space`.
    fn action_space(&self) -> Space;
    /// Length of an observation.
    fn obs_dim(&self) -> usize;
    /// Length of the internal state (`env.unwrapped.state` in Gymnasium).
    fn state_dim(&self) -> usize;
    /// The registered `TimeLimit`.
    fn max_episode_steps(&self) -> usize;
    /// Steps since the last reset.
    fn elapsed_steps(&self) -> usize;
    /// Start an episode: Gymnasium's reset distribution drawn from `rng`; writes the
    /// observation.
    fn reset(&mut self, rng: &mut ChaCha8Rng, obs: &mut [f64]);
    /// Apply `action`, write the next observation. An error (and no change) only for an
    /// invalid action: wrong kind or length, out of the discrete range, or not finite.
    fn step(&mut self, action: Action<'_>, obs: &mut [f64]) -> Result<Step, Error>;
    /// The observation of the current state.
    fn observe(&self, obs: &mut [f64]);
    /// The internal state in Gymnasium's `env.unwrapped.state` layout.
    fn state(&self) -> Vec<f64>;
    /// Whether an observation (as this environment returns them) is one where an episode
    /// terminates: how demonstrations whose `terminal` flag also marks time-limit ends
    /// (imitation's and Stable-Baselines3's `done`) are told apart from true terminations.
    fn terminates_at(&self, obs: &[f64]) -> bool;
    /// Set the internal state (Gymnasium's `env.unwrapped.state = x` with a float64 array):
    /// the elapsed-step count is kept, as it is in Gymnasium. Errors on a wrong length or a
    /// non-finite entry.
    fn set_state(&mut self, state: &[f64]) -> Result<(), Error>;
    /// Everything the next steps depend on, for checkpoints: the simulator's
    /// [`Dynamics::snapshot`], then the steps elapsed. Its length is fixed per environment.
    fn snapshot(&self) -> Vec<f64>;
    /// Continue from a [`Env::snapshot`] of the same environment: the next steps are those
    /// that followed it, bit for bit. Errors on a wrong length or a non-finite entry.
    fn restore(&mut self, snapshot: &[f64]) -> Result<(), Error>;
    /// Environments per thread below which [`VecEnv`] steps sequentially.
    fn min_envs_per_thread(&self) -> usize {
        MIN_ENVS_PER_THREAD
    }
}

/// The default environments per thread below which [`VecEnv`] steps sequentially: a rayon
/// fork-join costs a few µs, so only slow steps are worth splitting finely.
const MIN_ENVS_PER_THREAD: usize = 2048;

/// The simulator registered under `id`, with its time limit.
pub fn make(id: &str) -> Result<Box<dyn Env>, Error> {
    Ok(match id {
        "CartPole-v1" => Box::new(TimeLimit::new(CartPole::default())),
        "Acrobot-v1" => Box::new(TimeLimit::new(Acrobot::default())),
        "MountainCar-v0" => Box::new(TimeLimit::new(MountainCar::default())),
        "MountainCarContinuous-v0" => Box::new(TimeLimit::new(MountainCarContinuous::default())),
        "Pendulum-v1" => Box::new(TimeLimit::new(Pendulum::default())),
        "seals/CartPole-v0" => Box::new(TimeLimit::new(SealsCartPole::default())),
        "seals/MountainCar-v0" => Box::new(TimeLimit::new(SealsMountainCar::default())),
        _ => {
            #[cfg(feature = "mujoco")]
            if let Some(env) = mujoco::make(id) {
                return env;
            }
            check_id(id)?;
            return Err(Error::invalid(format!("environment `{id}` is not built")));
        }
    })
}

/// An environment without its time limit (Gymnasium's `env.unwrapped`).
pub trait Dynamics: Send {
    /// Gymnasium id, e.g. `"CartPole-v1"`.
    const ID: &'static str;
    /// The action space's kind and size (allocation-free [`Dynamics::action_space`]).
    const ACTIONS: ActionKind;
    /// The registered `TimeLimit`'s `max_episode_steps`.
    const MAX_EPISODE_STEPS: usize;
    /// Length of an observation.
    const OBS_DIM: usize;
    /// Length of the internal state (`env.unwrapped.state` in Gymnasium).
    const STATE_DIM: usize;
    /// Below this many environments per thread, [`VecEnv`] steps them sequentially.
    const MIN_ENVS_PER_THREAD: usize = MIN_ENVS_PER_THREAD;
    /// Gymnasium's `observation_space`.
    fn observation_space() -> Space;
    /// Gymnasium's `action_space`.
    fn action_space() -> Space;
    /// Set a start state drawn from Gymnasium's reset distribution with `rng`.
    fn reset(&mut self, rng: &mut ChaCha8Rng);
    /// One step; returns (reward, terminated). The action is already validated.
    fn step(&mut self, action: Action<'_>) -> (f64, bool);
    /// Write the observation of the current state into `obs`.
    fn observe(&self, obs: &mut [f64]);
    /// The termination condition evaluated on an observation (f32-rounded, as observed).
    fn terminal_obs(obs: &[f64]) -> bool;
    /// The internal state in Gymnasium's `env.unwrapped.state` layout.
    fn state(&self) -> Vec<f64>;
    /// `state` has length `STATE_DIM` and finite entries (checked by the caller).
    fn set_state(&mut self, state: &[f64]);
    /// Everything the next steps depend on, of the same length whatever the state: `state`
    /// unless the simulator keeps more (flags, counters, a solver's warm start).
    fn snapshot(&self) -> Vec<f64> {
        self.state()
    }
    /// Restore a [`Dynamics::snapshot`] (of the right length and finite, checked by the
    /// caller).
    fn restore(&mut self, snapshot: &[f64]) {
        self.set_state(snapshot)
    }
}

/// Discrete with `n` actions, or continuous with `dim` components.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionKind {
    /// `n` discrete actions.
    Discrete(usize),
    /// Continuous actions of `dim` components.
    Continuous(usize),
}

/// Gymnasium's `TimeLimit` around [`Dynamics`]; what [`make`] returns.
#[derive(Debug, Clone, Default)]
pub struct TimeLimit<D> {
    /// The simulator without its time limit.
    pub env: D,
    elapsed: usize,
}

impl<D: Dynamics> TimeLimit<D> {
    /// `env` with the time limit, no steps elapsed.
    pub fn new(env: D) -> Self {
        TimeLimit { env, elapsed: 0 }
    }
}

/// Check an action against the action kind: kind, length, range, finiteness. Allocates
/// nothing (it runs every step).
fn check_action(kind: ActionKind, action: Action<'_>) -> Result<(), Error> {
    match (kind, action) {
        (ActionKind::Discrete(n), Action::Discrete(a)) => {
            if a < 0 || a >= n as i64 {
                return Err(Error::invalid(format!(
                    "action {a} is out of the discrete range 0..{n}"
                )));
            }
        }
        (ActionKind::Discrete(n), _) => {
            return Err(Error::invalid(format!(
                "expected a discrete action in 0..{n}, got a continuous one"
            )));
        }
        (ActionKind::Continuous(dim), Action::Discrete(a)) => {
            return Err(Error::invalid(format!(
                "expected a continuous action of length {dim}, got the discrete action {a}"
            )));
        }
        (ActionKind::Continuous(dim), Action::Continuous(a)) => {
            check_len_finite(dim, a.len(), a.iter().position(|v| !v.is_finite()), |i| {
                a[i]
            })?
        }
        (ActionKind::Continuous(dim), Action::Continuous32(a)) => {
            check_len_finite(dim, a.len(), a.iter().position(|v| !v.is_finite()), |i| {
                f64::from(a[i])
            })?
        }
    }
    Ok(())
}

fn check_len_finite(
    dim: usize,
    len: usize,
    bad: Option<usize>,
    value: impl Fn(usize) -> f64,
) -> Result<(), Error> {
    if len != dim {
        return Err(Error::invalid(format!(
            "expected a continuous action of length {dim}, got length {len}"
        )));
    }
    if let Some(i) = bad {
        return Err(Error::invalid(format!(
            "action component {i} is {}, expected a finite number",
            value(i)
        )));
    }
    Ok(())
}

impl<D: Dynamics> Env for TimeLimit<D> {
    fn id(&self) -> &'static str {
        D::ID
    }
    fn observation_space(&self) -> Space {
        D::observation_space()
    }
    fn action_space(&self) -> Space {
        D::action_space()
    }
    fn obs_dim(&self) -> usize {
        D::OBS_DIM
    }
    fn state_dim(&self) -> usize {
        D::STATE_DIM
    }
    fn max_episode_steps(&self) -> usize {
        D::MAX_EPISODE_STEPS
    }
    fn elapsed_steps(&self) -> usize {
        self.elapsed
    }
    fn reset(&mut self, rng: &mut ChaCha8Rng, obs: &mut [f64]) {
        self.env.reset(rng);
        self.elapsed = 0;
        self.env.observe(obs);
    }
    fn step(&mut self, action: Action<'_>, obs: &mut [f64]) -> Result<Step, Error> {
        check_action(D::ACTIONS, action)?;
        let (reward, terminated) = self.env.step(action);
        self.elapsed += 1;
        self.env.observe(obs);
        Ok(Step {
            reward,
            terminated,
            truncated: self.elapsed >= D::MAX_EPISODE_STEPS,
        })
    }
    fn observe(&self, obs: &mut [f64]) {
        self.env.observe(obs);
    }
    fn state(&self) -> Vec<f64> {
        self.env.state()
    }
    fn terminates_at(&self, obs: &[f64]) -> bool {
        obs.len() == D::OBS_DIM && D::terminal_obs(obs)
    }
    fn min_envs_per_thread(&self) -> usize {
        D::MIN_ENVS_PER_THREAD
    }
    fn set_state(&mut self, state: &[f64]) -> Result<(), Error> {
        finite_of_len(D::ID, "state", state, D::STATE_DIM)?;
        self.env.set_state(state);
        Ok(())
    }
    fn snapshot(&self) -> Vec<f64> {
        let mut s = self.env.snapshot();
        s.push(self.elapsed as f64);
        s
    }
    fn restore(&mut self, snapshot: &[f64]) -> Result<(), Error> {
        let n = self.env.snapshot().len() + 1;
        finite_of_len(D::ID, "snapshot", snapshot, n)?;
        let elapsed = snapshot[n - 1];
        if elapsed < 0.0 || elapsed.fract() != 0.0 || elapsed > D::MAX_EPISODE_STEPS as f64 {
            return Err(Error::invalid(format!(
                "{}: snapshot's elapsed steps {elapsed}, expected a whole number in 0..={}",
                D::ID,
                D::MAX_EPISODE_STEPS
            )));
        }
        self.env.restore(&snapshot[..n - 1]);
        self.elapsed = elapsed as usize;
        Ok(())
    }
}

/// `v` (a `what` of environment `id`) has length `n` and finite entries, else the error that
/// names the first thing wrong.
fn finite_of_len(id: &str, what: &str, v: &[f64], n: usize) -> Result<(), Error> {
    if v.len() != n {
        return Err(Error::invalid(format!(
            "{id}: expected a {what} of length {n}, got length {}",
            v.len()
        )));
    }
    if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(Error::invalid(format!(
            "{id}: {what} entry {i} is {x}, expected a finite number"
        )));
    }
    Ok(())
}

/// A ChaCha8 generator's whole state as seven words: the seed's four, the stream, and the
/// position in words (low, high), for checkpoints.
pub fn rng_words(rng: &ChaCha8Rng) -> [u64; 7] {
    let seed = rng.get_seed();
    let mut w = [0u64; 7];
    for (k, chunk) in seed.chunks_exact(8).enumerate() {
        w[k] = u64::from_le_bytes(chunk.try_into().expect("8 bytes"));
    }
    w[4] = rng.get_stream();
    let pos = rng.get_word_pos();
    w[5] = pos as u64;
    w[6] = (pos >> 64) as u64;
    w
}

/// The generator [`rng_words`] describes, at the same position.
pub fn rng_from_words(w: &[u64; 7]) -> ChaCha8Rng {
    use rand::SeedableRng;
    let mut seed = [0u8; 32];
    for (k, chunk) in seed.chunks_exact_mut(8).enumerate() {
        chunk.copy_from_slice(&w[k].to_le_bytes());
    }
    let mut rng = ChaCha8Rng::from_seed(seed);
    rng.set_stream(w[4]);
    rng.set_word_pos(u128::from(w[5]) | (u128::from(w[6]) << 64));
    rng
}

/// numpy's `Generator.uniform(low, high)`: `low + (high - low) * u`, u uniform in [0, 1).
fn uniform(rng: &mut ChaCha8Rng, low: f64, high: f64) -> f64 {
    use rand::RngExt;
    let u: f64 = rng.random();
    low + (high - low) * u
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn make_knows_every_id_and_names_them_on_error() {
        for id in CLASSIC_IDS {
            let env = make(id).unwrap();
            assert_eq!(env.id(), id);
            assert_eq!(env.observation_space().dim(), env.obs_dim());
        }
        let e = make("CartPole-v0").err().unwrap().to_string();
        assert!(
            e.contains("CartPole-v0") && e.contains("Pendulum-v1"),
            "{e}"
        );
    }

    #[test]
    fn time_limits_are_gymnasiums() {
        let limits: Vec<usize> = CLASSIC_IDS
            .iter()
            .map(|id| make(id).unwrap().max_episode_steps())
            .collect();
        assert_eq!(limits, [500, 500, 200, 999, 200, 500, 200]);
    }

    #[test]
    fn invalid_actions_and_states_are_errors_and_change_nothing() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut env = make("CartPole-v1").unwrap();
        let mut obs = [0.0; 4];
        env.reset(&mut rng, &mut obs);
        let before = env.state();
        assert!(env.step(Action::Discrete(2), &mut obs).is_err());
        assert!(env.step(Action::Discrete(-1), &mut obs).is_err());
        assert!(env.step(Action::Continuous(&[1.0]), &mut obs).is_err());
        assert_eq!(env.state(), before);
        assert_eq!(env.elapsed_steps(), 0);
        assert!(env.set_state(&[0.0; 3]).is_err());
        assert!(env.set_state(&[0.0, f64::NAN, 0.0, 0.0]).is_err());
        let mut env = make("Pendulum-v1").unwrap();
        let mut obs = [0.0; 3];
        env.reset(&mut rng, &mut obs);
        assert!(env.step(Action::Continuous(&[f64::NAN]), &mut obs).is_err());
        assert!(env.step(Action::Continuous(&[0.0, 1.0]), &mut obs).is_err());
        assert!(env.step(Action::Discrete(0), &mut obs).is_err());
        assert!(env.step(Action::Continuous32(&[0.5]), &mut obs).is_ok());
    }

    #[test]
    fn truncation_at_the_limit_and_after() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut env = make("Pendulum-v1").unwrap();
        let mut obs = [0.0; 3];
        env.reset(&mut rng, &mut obs);
        for t in 1..=205 {
            let s = env.step(Action::Continuous(&[0.0]), &mut obs).unwrap();
            assert_eq!(s.truncated, t >= 200, "step {t}");
            assert!(!s.terminated);
        }
        env.reset(&mut rng, &mut obs);
        assert_eq!(env.elapsed_steps(), 0);
    }

    fn kinds_match<D: Dynamics>() {
        let ok = match (D::ACTIONS, D::action_space()) {
            (ActionKind::Discrete(n), Space::Discrete { n: m }) => n == m,
            (ActionKind::Continuous(d), Space::Box { low, high }) => {
                d == low.len() && d == high.len()
            }
            _ => false,
        };
        assert!(ok, "{}", D::ID);
        assert_eq!(D::observation_space().dim(), D::OBS_DIM);
    }

    #[test]
    fn action_kinds_match_spaces() {
        kinds_match::<CartPole>();
        kinds_match::<Acrobot>();
        kinds_match::<MountainCar>();
        kinds_match::<MountainCarContinuous>();
        kinds_match::<Pendulum>();
        kinds_match::<SealsCartPole>();
        kinds_match::<SealsMountainCar>();
    }

    /// Gymnasium's (and seals') reset distributions: uniform on these boxes (Acrobot's
    /// rounded to f32).
    #[test]
    fn reset_distributions_are_gymnasiums() {
        let pi = std::f64::consts::PI;
        let boxes: [(&str, Vec<(f64, f64)>); 7] = [
            ("CartPole-v1", vec![(-0.05, 0.05); 4]),
            ("Acrobot-v1", vec![(-0.1, 0.1); 4]),
            ("MountainCar-v0", vec![(-0.6, -0.4), (0.0, 0.0)]),
            ("MountainCarContinuous-v0", vec![(-0.6, -0.4), (0.0, 0.0)]),
            ("Pendulum-v1", vec![(-pi, pi), (-1.0, 1.0)]),
            ("seals/CartPole-v0", vec![(-0.05, 0.05); 4]),
            ("seals/MountainCar-v0", vec![(-0.6, -0.4), (0.0, 0.0)]),
        ];
        assert_eq!(boxes.iter().map(|b| b.0).collect::<Vec<_>>(), CLASSIC_IDS);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let n = 4000;
        for (id, b) in boxes {
            let mut env = make(id).unwrap();
            let mut obs = vec![0.0; env.obs_dim()];
            let mut sum = vec![0.0; b.len()];
            let mut sq = vec![0.0; b.len()];
            for _ in 0..n {
                env.reset(&mut rng, &mut obs);
                let s = env.state();
                for (j, (&v, &(lo, hi))) in s.iter().zip(&b).enumerate() {
                    assert!(v >= lo && (v < hi || lo == hi), "{id} state[{j}] = {v}");
                    sum[j] += v;
                    sq[j] += v * v;
                }
                if id == "Acrobot-v1" {
                    assert!(s.iter().all(|&v| f64::from(v as f32) == v));
                }
                let mut o = vec![0.0; env.obs_dim()];
                env.observe(&mut o);
                assert_eq!(o, obs);
            }
            for (j, &(lo, hi)) in b.iter().enumerate() {
                let (mean, var) = (
                    sum[j] / n as f64,
                    sq[j] / n as f64 - (sum[j] / n as f64).powi(2),
                );
                let (m0, v0) = ((lo + hi) / 2.0, (hi - lo).powi(2) / 12.0);
                // 5 standard errors of the mean; variance within 10 %
                assert!(
                    (mean - m0).abs() <= 5.0 * (v0 / n as f64).sqrt() + 1e-12,
                    "{id} {j}: mean {mean}"
                );
                assert!(
                    (var - v0).abs() <= 0.1 * v0 + 1e-12,
                    "{id} {j}: var {var} vs {v0}"
                );
            }
        }
    }

    /// The observation's termination test agrees with the step's `terminated` along random
    /// and biased episodes (biased so that Acrobot and MountainCar reach their goals).
    #[test]
    fn terminates_at_agrees_with_the_steps() {
        use rand::RngExt;
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for id in CLASSIC_IDS {
            let mut env = make(id).unwrap();
            let mut obs = vec![0.0; env.obs_dim()];
            let (mut ends, mut steps) = (0, 0);
            for ep in 0..40 {
                env.reset(&mut rng, &mut obs);
                assert!(!env.terminates_at(&obs), "{id}: a reset state is terminal");
                loop {
                    let step = match env.action_space() {
                        Space::Discrete { n } => {
                            // Energy pumping: push along the velocity (reaches the goals).
                            let a = if ep % 2 == 0 {
                                rng.random_range(0..n as i64)
                            } else {
                                let v = obs[obs.len() - 1];
                                if v >= 0.0 { n as i64 - 1 } else { 0 }
                            };
                            env.step(Action::Discrete(a), &mut obs).unwrap()
                        }
                        Space::Box { .. } => {
                            let a = [if obs[1] >= 0.0 { 1.0 } else { -1.0 }];
                            env.step(Action::Continuous(&a), &mut obs).unwrap()
                        }
                    };
                    steps += 1;
                    assert_eq!(env.terminates_at(&obs), step.terminated, "{id} at {obs:?}");
                    if step.terminated || step.truncated {
                        ends += usize::from(step.terminated);
                        break;
                    }
                }
            }
            // Pendulum and the seals variants never terminate.
            if id != "Pendulum-v1" && !id.starts_with("seals/") {
                assert!(ends > 0, "{id}: no episode terminated in {steps} steps");
            } else {
                assert_eq!(ends, 0, "{id}");
            }
        }
    }

    #[test]
    fn uniform_is_in_range() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..1000 {
            let u = uniform(&mut rng, -0.05, 0.05);
            assert!((-0.05..0.05).contains(&u));
        }
    }
}
