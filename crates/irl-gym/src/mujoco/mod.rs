//! Gymnasium 1.4.0's MuJoCo tasks (`Hopper-v5`, `HalfCheetah-v5`, `Walker2d-v5`,
//! `Swimmer-v5`, `Ant-v5`, `Humanoid-v5`, `InvertedPendulum-v5`, `InvertedDoublePendulum-v5`,
//! `Reacher-v5`, default arguments), on MuJoCo 3.17.0 through `mujoco-rs`.
//!
//! Why these are exact: the physics is MuJoCo's own library, the very file the PyPI wheel
//! ships (the build script links it), loaded from Gymnasium's own model files, and stepped
//! with the calls Gymnasium's `MujocoEnv` makes (`mj_step` `frame_skip` times, then
//! `mj_rnePostConstraint`; `mj_resetData` and `mj_forward` on reset). What is left is
//! Gymnasium's numpy arithmetic around it — observations, rewards, health tests — which the
//! task files repeat operation by operation, including float32 control costs for float32
//! actions and numpy's pairwise summation (`np_sum`). `tools/make_mujoco_fixtures.py`
//! records Gymnasium's steps from set states; `tests/mujoco_fixtures.rs` compares.
//!
//! State: `qpos` then `qvel` (`set_state` is Gymnasium's `set_state(qpos, qvel)`). Actions go
//! to `data.ctrl` unclipped, as Gymnasium passes them: MuJoCo clamps them to the control
//! range, and the control cost sees the raw action. Reset noise is drawn from our generator.
//!
//! The model files are read at run time from `IRL_MUJOCO_ASSETS`, or else from the Gymnasium
//! package the build found; they are not copied into this repository. A model is loaded once
//! per process and shared by every environment (MuJoCo only reads `mjModel` while stepping).

/// The [`crate::Dynamics`] methods every task hands to its `sim`: the state (qpos then
/// qvel) and the snapshot of MuJoCo's integration state.
macro_rules! sim_state {
    () => {
        fn state(&self) -> Vec<f64> {
            self.sim.state()
        }
        fn set_state(&mut self, state: &[f64]) {
            self.sim.set_state(state);
        }
        fn snapshot(&self) -> Vec<f64> {
            self.sim.snapshot()
        }
        fn restore(&mut self, snapshot: &[f64]) {
            self.sim.restore(snapshot);
        }
    };
}

mod ant;
mod half_cheetah;
mod hopper;
mod humanoid;
mod inverted_double_pendulum;
mod inverted_pendulum;
mod reacher;
mod swimmer;
mod walker2d;

pub use ant::Ant;
pub use half_cheetah::HalfCheetah;
pub use hopper::Hopper;
pub use humanoid::Humanoid;
pub use inverted_double_pendulum::InvertedDoublePendulum;
pub use inverted_pendulum::InvertedPendulum;
pub use reacher::Reacher;
pub use swimmer::Swimmer;
pub use walker2d::Walker2d;

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use mujoco_rs::prelude::{MjData, MjModel, MjtLogLevel};

use crate::{Action, ChaCha8Rng, Error, Space, uniform};

/// The model file folder: `IRL_MUJOCO_ASSETS`, else the one the build found.
fn assets_dir(id: &str) -> Result<PathBuf, Error> {
    if let Some(dir) = std::env::var_os("IRL_MUJOCO_ASSETS") {
        return Ok(PathBuf::from(dir));
    }
    match option_env!("IRL_GYMNASIUM_MUJOCO_ASSETS") {
        Some(dir) => Ok(PathBuf::from(dir)),
        None => Err(Error::invalid(format!(
            "{id}: no MuJoCo model files: set IRL_MUJOCO_ASSETS to the \
             gymnasium/envs/mujoco/assets folder of Gymnasium 1.4.0 \
             (pip install \"gymnasium[mujoco]==1.4.0\")"
        ))),
    }
}

/// MuJoCo's messages: warnings to stderr (not MuJoCo's default, which also appends to
/// `MUJOCO_LOG.TXT` in the working folder). Deprecation notices are about Gymnasium's model
/// files, which a user cannot change; they are dropped.
fn log_message(msg: &mujoco_rs::prelude::MjLogMessage) {
    let body = msg.body().unwrap_or_default();
    if msg.level() != MjtLogLevel::mjLOG_DEBUG
        && msg.level() != MjtLogLevel::mjLOG_INFO
        && !body.contains("deprecated")
    {
        eprintln!("MuJoCo: {}", body.trim_end());
    }
}

/// The loaded models, by file; the lock also serialises MuJoCo's XML parser.
static MODELS: Mutex<Vec<(PathBuf, Arc<MjModel>)>> = Mutex::new(Vec::new());

/// Gymnasium's model file `file` for task `id`, loaded once.
fn model(id: &str, file: &str) -> Result<Arc<MjModel>, Error> {
    let path = assets_dir(id)?.join(file);
    let mut models = MODELS.lock().unwrap_or_else(|e| e.into_inner());
    if models.is_empty() {
        // SAFETY: no MuJoCo call runs in another thread now: every model comes from this
        // cache, it is empty, and we hold its lock (so no other thread is loading one).
        unsafe { mujoco_rs::prelude::set_log_handler(log_message) };
    }
    if let Some((_, m)) = models.iter().find(|(p, _)| *p == path) {
        return Ok(m.clone());
    }
    if !path.is_file() {
        return Err(Error::invalid(format!(
            "{id}: the model file {} does not exist (IRL_MUJOCO_ASSETS names the \
             gymnasium/envs/mujoco/assets folder of Gymnasium 1.4.0)",
            path.display()
        )));
    }
    let m = MjModel::from_xml(&path)
        .map_err(|e| Error::invalid(format!("{id}: loading {}: {e}", path.display())))?;
    let m = Arc::new(m);
    models.push((path, m.clone()));
    Ok(m)
}

/// The state components a snapshot carries (`mjSTATE_INTEGRATION`).
const INTEGRATION: u32 = mujoco_rs::mujoco_c::mjtState::mjSTATE_INTEGRATION as u32;

/// What every task shares: Gymnasium's `MujocoEnv` (model, data, initial state, frame skip).
pub(crate) struct Sim {
    data: MjData<Arc<MjModel>>,
    init_qpos: Box<[f64]>,
    init_qvel: Box<[f64]>,
    frame_skip: usize,
    /// `model.opt.timestep * frame_skip`, Gymnasium's `dt`.
    dt: f64,
}

/// How a task draws its reset noise on `qvel`.
#[derive(Clone, Copy)]
pub(crate) enum VelNoise {
    /// `uniform(-scale, scale)` (Hopper, Walker2d, Swimmer, Humanoid, InvertedPendulum).
    Uniform,
    /// `scale * standard_normal()` (HalfCheetah, Ant, InvertedDoublePendulum).
    Normal,
}

impl Sim {
    pub(crate) fn load(id: &str, file: &str, frame_skip: usize) -> Result<Sim, Error> {
        let model = model(id, file)?;
        let dt = model.opt().timestep * frame_skip as f64;
        let data = MjData::new(model);
        Ok(Sim {
            init_qpos: data.qpos().into(),
            init_qvel: data.qvel().into(),
            data,
            frame_skip,
            dt,
        })
    }

    pub(crate) fn qpos(&self) -> &[f64] {
        self.data.qpos()
    }
    pub(crate) fn qvel(&self) -> &[f64] {
        self.data.qvel()
    }
    pub(crate) fn dt(&self) -> f64 {
        self.dt
    }
    pub(crate) fn data(&self) -> &MjData<Arc<MjModel>> {
        &self.data
    }

    /// `mj_resetData`, the start of every reset (a task's own `reset_model` follows).
    pub(crate) fn reset_data(&mut self) {
        self.data.reset();
    }

    /// The model's initial qpos and qvel (`init_qpos`, `init_qvel`).
    pub(crate) fn initial_state(&self) -> (&[f64], &[f64]) {
        (&self.init_qpos, &self.init_qvel)
    }

    /// `mj_resetData`, then `reset_model`: `init + uniform(-scale, scale)` on qpos, the
    /// task's noise on qvel, `set_state`.
    pub(crate) fn reset(&mut self, rng: &mut ChaCha8Rng, scale: f64, vel: VelNoise) {
        use rand::RngExt;
        self.reset_data();
        let (nq, nv) = (self.init_qpos.len(), self.init_qvel.len());
        let mut state = [0.0; 64]; // nq + nv: at most 47 (Humanoid)
        for (s, q0) in state.iter_mut().zip(self.init_qpos.iter()) {
            *s = q0 + uniform(rng, -scale, scale);
        }
        for (s, v0) in state[nq..].iter_mut().zip(self.init_qvel.iter()) {
            *s = match vel {
                VelNoise::Uniform => v0 + uniform(rng, -scale, scale),
                VelNoise::Normal => v0 + scale * rng.sample::<f64, _>(rand_distr::StandardNormal),
            };
        }
        self.set_state(&state[..nq + nv]);
    }

    /// Gymnasium's `set_state(qpos, qvel)`: copy both, `mj_forward`. `state` is qpos then
    /// qvel, of the right length (checked by the caller).
    pub(crate) fn set_state(&mut self, state: &[f64]) {
        let nq = self.init_qpos.len();
        self.data.qpos_mut().copy_from_slice(&state[..nq]);
        self.data.qvel_mut().copy_from_slice(&state[nq..]);
        self.data.forward();
    }

    /// Gymnasium's `do_simulation(action, frame_skip)`: `ctrl[:] = action`, `mj_step`
    /// `frame_skip` times, `mj_rnePostConstraint` (which fills `cfrc_ext`).
    pub(crate) fn do_simulation(&mut self, action: Action<'_>) {
        let ctrl = self.data.ctrl_mut();
        match action {
            Action::Continuous(a) => ctrl.copy_from_slice(a),
            Action::Continuous32(a) => {
                for (c, &v) in ctrl.iter_mut().zip(a) {
                    *c = f64::from(v);
                }
            }
            Action::Discrete(_) => unreachable!("validated by TimeLimit::step"),
        }
        for _ in 0..self.frame_skip {
            self.data.step();
        }
        self.data.rne_post_constraint();
    }

    /// qpos then qvel.
    pub(crate) fn state(&self) -> Vec<f64> {
        [self.qpos(), self.qvel()].concat()
    }

    /// MuJoCo's integration state (`mj_getState` with `mjSTATE_INTEGRATION`: time, qpos,
    /// qvel, act, the solver's warm start qacc_warmstart, ctrl, applied forces, …), then the
    /// bodies' positions xpos. The next `mj_step` recomputes everything else, but the
    /// warm start changes the solver's result in the last bits, and Ant reads its torso's
    /// xpos before stepping (left from the last step's `mj_forward`, one substep behind
    /// qpos), so both travel with the snapshot.
    pub(crate) fn snapshot(&self) -> Vec<f64> {
        let mut s = self.data.state(INTEGRATION).into_vec();
        s.extend(self.data.xpos().iter().flatten());
        s
    }

    /// [`Sim::snapshot`], then the bodies' centres of mass xipos: Humanoid reads them before
    /// stepping (its centre of mass before the step), left from the last step's kinematics.
    pub(crate) fn snapshot_with_xipos(&self) -> Vec<f64> {
        let mut s = self.snapshot();
        s.extend(self.data.xipos().iter().flatten());
        s
    }

    /// Restore a [`Sim::snapshot_with_xipos`] (its length checked by the caller).
    pub(crate) fn restore_with_xipos(&mut self, snapshot: &[f64]) {
        let n = snapshot.len() - 3 * self.data.xipos().len();
        self.restore(&snapshot[..n]);
        for (x, s) in self
            .data
            .xipos_mut()
            .iter_mut()
            .flatten()
            .zip(&snapshot[n..])
        {
            *x = *s;
        }
    }

    /// Restore a [`Sim::snapshot`] of this model (its length checked by the caller).
    pub(crate) fn restore(&mut self, snapshot: &[f64]) {
        let n = snapshot.len() - 3 * self.data.xpos().len();
        self.data
            .set_state(&snapshot[..n], INTEGRATION)
            .expect("a snapshot of this model has the integration state's length");
        for (x, s) in self
            .data
            .xpos_mut()
            .iter_mut()
            .flatten()
            .zip(&snapshot[n..])
        {
            *x = *s;
        }
    }
}

/// `weight * np.sum(np.square(action))`: in float32 for a float32 action (numpy 2 casts
/// the Python float `weight` to float32), in float64 otherwise.
pub(crate) fn control_cost(weight: f64, action: Action<'_>) -> f64 {
    match action {
        Action::Continuous(a) => {
            let mut sq = [0.0f64; 16];
            for (s, v) in sq.iter_mut().zip(a) {
                *s = v * v;
            }
            weight * np_sum(&sq[..a.len()])
        }
        Action::Continuous32(a) => {
            let mut sq = [0.0f32; 16];
            for (s, v) in sq.iter_mut().zip(a) {
                *s = v * v;
            }
            f64::from(weight as f32 * np_sum(&sq[..a.len()]))
        }
        Action::Discrete(_) => unreachable!("validated by TimeLimit::step"),
    }
}

/// numpy's `add.reduce` of a contiguous array (`pairwise_sum` in numpy's loops): below 8
/// terms a plain loop from 0; up to 128, eight running sums added as a tree, then the rest;
/// above, split in halves (a multiple of 8) and recurse.
pub(crate) fn np_sum<T>(a: &[T]) -> T
where
    T: Copy + Default + std::ops::Add<Output = T>,
{
    let n = a.len();
    if n < 8 {
        let mut s = T::default();
        for &v in a {
            s = s + v;
        }
        s
    } else if n <= 128 {
        let mut r = [a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7]];
        let mut i = 8;
        while i < n - n % 8 {
            for j in 0..8 {
                r[j] = r[j] + a[i + j];
            }
            i += 8;
        }
        let mut s = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for &v in &a[i..] {
            s = s + v;
        }
        s
    } else {
        let half = n / 2;
        let half = half - half % 8;
        np_sum(&a[..half]) + np_sum(&a[half..])
    }
}

/// A float64 observation box, unbounded, as Gymnasium declares for these tasks.
pub(crate) fn unbounded(dim: usize) -> Space {
    Space::Box {
        low: vec![f64::NEG_INFINITY; dim],
        high: vec![f64::INFINITY; dim],
    }
}

/// The action box `[-1, 1]^dim`: the `actuator_ctrlrange` of every task but
/// InvertedPendulum's and Humanoid's (a test reads them from the model files).
pub(crate) fn unit_actions(dim: usize) -> Space {
    Space::Box {
        low: vec![-1.0; dim],
        high: vec![1.0; dim],
    }
}

/// Load a task for [`crate::make`], with the registered time limit (1000, Reacher's 50).
pub(crate) fn make(id: &str) -> Option<Result<Box<dyn crate::Env>, Error>> {
    use crate::TimeLimit;
    fn boxed<D: crate::Dynamics + 'static>(
        d: Result<D, Error>,
    ) -> Result<Box<dyn crate::Env>, Error> {
        Ok(Box::new(TimeLimit::new(d?)))
    }
    Some(match id {
        "Hopper-v5" => boxed(Hopper::new()),
        "HalfCheetah-v5" => boxed(HalfCheetah::new()),
        "Walker2d-v5" => boxed(Walker2d::new()),
        "Swimmer-v5" => boxed(Swimmer::new()),
        "Ant-v5" => boxed(Ant::new()),
        "Humanoid-v5" => boxed(Humanoid::new()),
        "InvertedPendulum-v5" => boxed(InvertedPendulum::new()),
        "InvertedDoublePendulum-v5" => boxed(InvertedDoublePendulum::new()),
        "Reacher-v5" => boxed(Reacher::new()),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn np_sum_groups_as_numpy() {
        // Values chosen so that the grouping shows in f32: 1e8 absorbs small terms added
        // one by one, not the ones added in their own running sum first.
        let mut a = [1.0f32; 9];
        a[0] = 1e8;
        // r = [1e8+1, 1, ..., 1] after the 8-block (n % 8 = 1 left over), then the rest.
        let r = [1e8f32 + 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0];
        let want = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7])) + 1.0;
        assert_eq!(np_sum(&a), want);
        let small = [0.1f64, 0.2, 0.3];
        assert_eq!(np_sum(&small), ((0.0 + 0.1) + 0.2) + 0.3);
        let big: Vec<f64> = (0..300).map(|i| i as f64 * 0.37).collect();
        let exact: f64 = big.iter().sum();
        assert!((np_sum(&big) - exact).abs() < 1e-9);
    }

    #[test]
    fn control_cost_rounds_in_the_actions_dtype() {
        let a64 = [0.3, -1.7, 0.05];
        let want = 0.001 * ((0.0 + 0.3 * 0.3) + 1.7 * 1.7 + 0.05 * 0.05);
        assert_eq!(control_cost(0.001, Action::Continuous(&a64)), want);
        let a32 = [0.3f32, -1.7, 0.05];
        let s = (0.0f32 + 0.3 * 0.3) + 1.7 * 1.7 + 0.05 * 0.05;
        assert_eq!(
            control_cost(0.001, Action::Continuous32(&a32)),
            f64::from(0.001f32 * s)
        );
    }
}
