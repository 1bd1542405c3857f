//! `HalfCheetah-v5` as in Gymnasium 1.4.0's `half_cheetah_v5.py`: `half_cheetah.xml`, frame
//! skip 5, reward `x velocity − 0.1 Σa²`, never terminates. Observation: `qpos[1:]` then
//! `qvel` (17). Reset noise: uniform ±0.1 on qpos, `0.1 · N(0, 1)` on qvel.

use super::{Sim, VelNoise, control_cost, unbounded, unit_actions};
use crate::{Action, ActionKind, ChaCha8Rng, Dynamics, Error, Space};

const CTRL_COST_WEIGHT: f64 = 0.1;
const RESET_NOISE_SCALE: f64 = 0.1;

/// The cheetah without its time limit.
pub struct HalfCheetah {
    sim: Sim,
}

impl HalfCheetah {
    /// Load Gymnasium's `half_cheetah.xml` (frame skip 5); an error if the model file is missing or
    /// does not load.
    pub fn new() -> Result<Self, Error> {
        Ok(HalfCheetah {
            sim: Sim::load(Self::ID, "half_cheetah.xml", 5)?,
        })
    }
}

impl Dynamics for HalfCheetah {
    const ID: &'static str = "HalfCheetah-v5";
    const ACTIONS: ActionKind = ActionKind::Continuous(6);
    const MAX_EPISODE_STEPS: usize = 1000;
    const MIN_ENVS_PER_THREAD: usize = 1;
    const OBS_DIM: usize = 17;
    const STATE_DIM: usize = 18;

    fn observation_space() -> Space {
        unbounded(Self::OBS_DIM)
    }
    fn action_space() -> Space {
        unit_actions(6)
    }
    fn reset(&mut self, rng: &mut ChaCha8Rng) {
        self.sim.reset(rng, RESET_NOISE_SCALE, VelNoise::Normal);
    }
    fn step(&mut self, action: Action<'_>) -> (f64, bool) {
        let x_before = self.sim.qpos()[0];
        self.sim.do_simulation(action);
        let x_velocity = (self.sim.qpos()[0] - x_before) / self.sim.dt();
        (x_velocity - control_cost(CTRL_COST_WEIGHT, action), false)
    }
    fn observe(&self, obs: &mut [f64]) {
        let (q, v) = (self.sim.qpos(), self.sim.qvel());
        obs[..8].copy_from_slice(&q[1..]);
        obs[8..].copy_from_slice(v);
    }
    fn terminal_obs(_obs: &[f64]) -> bool {
        false
    }
    sim_state!();
}
