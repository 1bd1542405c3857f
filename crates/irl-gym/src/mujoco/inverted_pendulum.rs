//! `InvertedPendulum-v5` as in Gymnasium 1.4.0's `inverted_pendulum_v5.py`:
//! `inverted_pendulum.xml`, frame skip 2, reward 1 while the pole stands (|angle| ≤ 0.2 and
//! the observation finite), else 0 and terminated. Observation: `qpos` then `qvel` (4). Actions
//! in [−3, 3] (the model's control range). Reset noise: uniform ±0.01 on qpos and qvel.

use super::{Sim, VelNoise, unbounded};
use crate::{Action, ActionKind, ChaCha8Rng, Dynamics, Error, Space};

const RESET_NOISE_SCALE: f64 = 0.01;

/// The inverted pendulum without its time limit.
pub struct InvertedPendulum {
    sim: Sim,
}

impl InvertedPendulum {
    /// Load Gymnasium's `inverted_pendulum.xml` (frame skip 2); an error if the model file is
    /// missing or does not load.
    pub fn new() -> Result<Self, Error> {
        Ok(InvertedPendulum {
            sim: Sim::load(Self::ID, "inverted_pendulum.xml", 2)?,
        })
    }
}

/// Gymnasium's test, on the observation it returns: not all finite, or |angle| > 0.2.
fn fallen(obs: &[f64]) -> bool {
    !obs.iter().all(|x| x.is_finite()) || obs[1].abs() > 0.2
}

impl Dynamics for InvertedPendulum {
    const ID: &'static str = "InvertedPendulum-v5";
    const ACTIONS: ActionKind = ActionKind::Continuous(1);
    const MAX_EPISODE_STEPS: usize = 1000;
    const MIN_ENVS_PER_THREAD: usize = 1;
    const OBS_DIM: usize = 4;
    const STATE_DIM: usize = 4;

    fn observation_space() -> Space {
        unbounded(Self::OBS_DIM)
    }
    fn action_space() -> Space {
        Space::Box {
            low: vec![-3.0],
            high: vec![3.0],
        }
    }
    fn reset(&mut self, rng: &mut ChaCha8Rng) {
        self.sim.reset(rng, RESET_NOISE_SCALE, VelNoise::Uniform);
    }
    fn step(&mut self, action: Action<'_>) -> (f64, bool) {
        self.sim.do_simulation(action);
        let mut obs = [0.0; 4];
        self.observe(&mut obs);
        let terminated = fallen(&obs);
        (if terminated { 0.0 } else { 1.0 }, terminated)
    }
    fn observe(&self, obs: &mut [f64]) {
        obs[..2].copy_from_slice(self.sim.qpos());
        obs[2..].copy_from_slice(self.sim.qvel());
    }
    /// Exactly Gymnasium's test: it reads the observation alone.
    fn terminal_obs(obs: &[f64]) -> bool {
        fallen(obs)
    }
    sim_state!();
}
