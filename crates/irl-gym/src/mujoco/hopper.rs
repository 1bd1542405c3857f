//! `Hopper-v5` as in Gymnasium 1.4.0's `hopper_v5.py`: `hopper.xml`, frame skip 4, reward
//! `x velocity + 1 (healthy) − 0.001 Σa²`, terminated when unhealthy. Observation: `qpos[1:]`
//! then `qvel` clipped to ±10 (11 values).

use super::{Sim, VelNoise, control_cost, unbounded, unit_actions};
use crate::{Action, ActionKind, ChaCha8Rng, Dynamics, Error, Space};

const CTRL_COST_WEIGHT: f64 = 0.001;
const HEALTHY_REWARD: f64 = 1.0;
const HEALTHY_STATE_RANGE: (f64, f64) = (-100.0, 100.0);
const HEALTHY_Z_RANGE: (f64, f64) = (0.7, f64::INFINITY);
const HEALTHY_ANGLE_RANGE: (f64, f64) = (-0.2, 0.2);
const RESET_NOISE_SCALE: f64 = 0.005;

/// The hopper without its time limit.
pub struct Hopper {
    sim: Sim,
}

impl Hopper {
    /// Load Gymnasium's `hopper.xml` (frame skip 4); an error if the model file is missing or
    /// does not load.
    pub fn new() -> Result<Self, Error> {
        Ok(Hopper {
            sim: Sim::load(Self::ID, "hopper.xml", 4)?,
        })
    }

    /// Gymnasium's `is_healthy`: every entry of `state_vector()[2:]` strictly inside ±100,
    /// the height above 0.7 and the angle inside ±0.2 (all strict).
    fn is_healthy(&self) -> bool {
        let (q, v) = (self.sim.qpos(), self.sim.qvel());
        healthy(q[1], q[2], q[2..].iter().chain(v))
    }
}

fn inside((lo, hi): (f64, f64), x: f64) -> bool {
    lo < x && x < hi
}

fn healthy<'a>(z: f64, angle: f64, mut state: impl Iterator<Item = &'a f64>) -> bool {
    state.all(|&s| inside(HEALTHY_STATE_RANGE, s))
        && inside(HEALTHY_Z_RANGE, z)
        && inside(HEALTHY_ANGLE_RANGE, angle)
}

impl Dynamics for Hopper {
    const ID: &'static str = "Hopper-v5";
    const ACTIONS: ActionKind = ActionKind::Continuous(3);
    const MAX_EPISODE_STEPS: usize = 1000;
    const MIN_ENVS_PER_THREAD: usize = 1;
    const OBS_DIM: usize = 11;
    const STATE_DIM: usize = 12;

    fn observation_space() -> Space {
        unbounded(Self::OBS_DIM)
    }
    fn action_space() -> Space {
        unit_actions(3)
    }
    fn reset(&mut self, rng: &mut ChaCha8Rng) {
        self.sim.reset(rng, RESET_NOISE_SCALE, VelNoise::Uniform);
    }
    fn step(&mut self, action: Action<'_>) -> (f64, bool) {
        let x_before = self.sim.qpos()[0];
        self.sim.do_simulation(action);
        let x_velocity = (self.sim.qpos()[0] - x_before) / self.sim.dt();
        let healthy = self.is_healthy();
        let healthy_reward = if healthy { HEALTHY_REWARD } else { 0.0 };
        let reward = (x_velocity + healthy_reward) - control_cost(CTRL_COST_WEIGHT, action);
        (reward, !healthy)
    }
    fn observe(&self, obs: &mut [f64]) {
        let (q, v) = (self.sim.qpos(), self.sim.qvel());
        obs[..5].copy_from_slice(&q[1..]);
        for (o, &x) in obs[5..].iter_mut().zip(v) {
            *o = x.clamp(-10.0, 10.0);
        }
    }
    /// From the observation: height, angle and positions exactly; velocities only as
    /// observed (clipped to ±10, so a |qvel| ≥ 100 termination is not visible).
    fn terminal_obs(obs: &[f64]) -> bool {
        !healthy(obs[0], obs[1], obs[1..].iter())
    }
    sim_state!();
}
