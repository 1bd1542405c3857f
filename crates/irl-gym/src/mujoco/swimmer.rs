//! `Swimmer-v5` as in Gymnasium 1.4.0's `swimmer_v5.py`: `swimmer.xml`, frame skip 4, reward
//! `x velocity − 0.0001 Σa²`, never terminates. Observation: `qpos[2:]` then `qvel` (8).

use super::{Sim, VelNoise, control_cost, unbounded, unit_actions};
use crate::{Action, ActionKind, ChaCha8Rng, Dynamics, Error, Space};

const CTRL_COST_WEIGHT: f64 = 0.0001;
const RESET_NOISE_SCALE: f64 = 0.1;

/// The swimmer without its time limit.
pub struct Swimmer {
    sim: Sim,
}

impl Swimmer {
    /// Load Gymnasium's `swimmer.xml` (frame skip 4); an error if the model file is missing or
    /// does not load.
    pub fn new() -> Result<Self, Error> {
        Ok(Swimmer {
            sim: Sim::load(Self::ID, "swimmer.xml", 4)?,
        })
    }
}

impl Dynamics for Swimmer {
    const ID: &'static str = "Swimmer-v5";
    const ACTIONS: ActionKind = ActionKind::Continuous(2);
    const MAX_EPISODE_STEPS: usize = 1000;
    const MIN_ENVS_PER_THREAD: usize = 1;
    const OBS_DIM: usize = 8;
    const STATE_DIM: usize = 10;

    fn observation_space() -> Space {
        unbounded(Self::OBS_DIM)
    }
    fn action_space() -> Space {
        unit_actions(2)
    }
    fn reset(&mut self, rng: &mut ChaCha8Rng) {
        self.sim.reset(rng, RESET_NOISE_SCALE, VelNoise::Uniform);
    }
    fn step(&mut self, action: Action<'_>) -> (f64, bool) {
        let x_before = self.sim.qpos()[0];
        self.sim.do_simulation(action);
        let x_velocity = (self.sim.qpos()[0] - x_before) / self.sim.dt();
        (x_velocity - control_cost(CTRL_COST_WEIGHT, action), false)
    }
    fn observe(&self, obs: &mut [f64]) {
        let (q, v) = (self.sim.qpos(), self.sim.qvel());
        obs[..3].copy_from_slice(&q[2..]);
        obs[3..].copy_from_slice(v);
    }
    fn terminal_obs(_obs: &[f64]) -> bool {
        false
    }
    sim_state!();
}
