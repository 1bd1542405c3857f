//! `Walker2d-v5` as in Gymnasium 1.4.0's `walker2d_v5.py`: `walker2d_v5.xml`, frame skip 4,
//! reward `x velocity + 1 (healthy) − 0.001 Σa²`, terminated when the height leaves
//! (0.8, 2) or the angle (−1, 1). Observation: `qpos[1:]` then `qvel` clipped to ±10 (17).

use super::{Sim, VelNoise, control_cost, unbounded, unit_actions};
use crate::{Action, ActionKind, ChaCha8Rng, Dynamics, Error, Space};

const CTRL_COST_WEIGHT: f64 = 0.001;
const HEALTHY_REWARD: f64 = 1.0;
const HEALTHY_Z_RANGE: (f64, f64) = (0.8, 2.0);
const HEALTHY_ANGLE_RANGE: (f64, f64) = (-1.0, 1.0);
const RESET_NOISE_SCALE: f64 = 0.005;

/// The walker without its time limit.
pub struct Walker2d {
    sim: Sim,
}

impl Walker2d {
    /// Load Gymnasium's `walker2d_v5.xml` (frame skip 4); an error if the model file is missing or
    /// does not load.
    pub fn new() -> Result<Self, Error> {
        Ok(Walker2d {
            sim: Sim::load(Self::ID, "walker2d_v5.xml", 4)?,
        })
    }
}

/// Gymnasium's `is_healthy` (strict bounds).
fn healthy(z: f64, angle: f64) -> bool {
    let ((zl, zh), (al, ah)) = (HEALTHY_Z_RANGE, HEALTHY_ANGLE_RANGE);
    zl < z && z < zh && al < angle && angle < ah
}

impl Dynamics for Walker2d {
    const ID: &'static str = "Walker2d-v5";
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
        self.sim.reset(rng, RESET_NOISE_SCALE, VelNoise::Uniform);
    }
    fn step(&mut self, action: Action<'_>) -> (f64, bool) {
        let x_before = self.sim.qpos()[0];
        self.sim.do_simulation(action);
        let q = self.sim.qpos();
        let x_velocity = (q[0] - x_before) / self.sim.dt();
        let healthy = healthy(q[1], q[2]);
        let healthy_reward = if healthy { HEALTHY_REWARD } else { 0.0 };
        let reward = (x_velocity + healthy_reward) - control_cost(CTRL_COST_WEIGHT, action);
        (reward, !healthy)
    }
    fn observe(&self, obs: &mut [f64]) {
        let (q, v) = (self.sim.qpos(), self.sim.qvel());
        obs[..8].copy_from_slice(&q[1..]);
        for (o, &x) in obs[8..].iter_mut().zip(v) {
            *o = x.clamp(-10.0, 10.0);
        }
    }
    fn terminal_obs(obs: &[f64]) -> bool {
        !healthy(obs[0], obs[1])
    }
    sim_state!();
}
