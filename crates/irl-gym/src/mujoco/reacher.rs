//! `Reacher-v5` as in Gymnasium 1.4.0's `reacher_v5.py`: `reacher.xml`, frame skip 2, reward
//! `−‖fingertip − target‖ − Σa²`, never terminates, time limit 50. Observation: cos and sin
//! of the two joint angles, the target's position (`qpos[2:]`), the joints' velocities, and
//! the first two components of fingertip − target (10). Reset: uniform ±0.1 on qpos, the
//! target drawn uniformly in the disc of radius 0.2 (rejection from the square), uniform
//! ±0.005 on the joints' velocities and 0 on the target's.

use super::{Sim, control_cost, unbounded, unit_actions};
use crate::{Action, ActionKind, ChaCha8Rng, Dynamics, Error, Space, uniform};

/// Bodies: the world, body0, body1, the fingertip, the target.
const FINGERTIP: usize = 3;
const TARGET: usize = 4;

/// The reacher without its time limit.
pub struct Reacher {
    sim: Sim,
}

impl Reacher {
    /// Load Gymnasium's `reacher.xml` (frame skip 2); an error if the model file is missing or
    /// does not load.
    pub fn new() -> Result<Self, Error> {
        Ok(Reacher {
            sim: Sim::load(Self::ID, "reacher.xml", 2)?,
        })
    }

    /// `get_body_com("fingertip") − get_body_com("target")`.
    fn to_target(&self) -> [f64; 3] {
        let x = self.sim.data().xpos();
        let (f, t) = (x[FINGERTIP], x[TARGET]);
        [f[0] - t[0], f[1] - t[1], f[2] - t[2]]
    }
}

/// `np.linalg.norm` of a 3-vector: √(x·x), the dot product as numpy's BLAS forms it (in
/// order, from 0).
fn norm3(v: [f64; 3]) -> f64 {
    (((0.0 + v[0] * v[0]) + v[1] * v[1]) + v[2] * v[2]).sqrt()
}

impl Dynamics for Reacher {
    const ID: &'static str = "Reacher-v5";
    const ACTIONS: ActionKind = ActionKind::Continuous(2);
    const MAX_EPISODE_STEPS: usize = 50;
    const MIN_ENVS_PER_THREAD: usize = 1;
    const OBS_DIM: usize = 10;
    const STATE_DIM: usize = 8;

    fn observation_space() -> Space {
        unbounded(Self::OBS_DIM)
    }
    fn action_space() -> Space {
        unit_actions(2)
    }
    fn reset(&mut self, rng: &mut ChaCha8Rng) {
        self.sim.reset_data();
        let (q0, v0) = self.sim.initial_state();
        let mut state = [0.0; 8];
        for (s, q) in state[..4].iter_mut().zip(q0) {
            *s = q + uniform(rng, -0.1, 0.1);
        }
        let goal = loop {
            let g = [uniform(rng, -0.2, 0.2), uniform(rng, -0.2, 0.2)];
            if norm3([g[0], g[1], 0.0]) < 0.2 {
                break g;
            }
        };
        state[2..4].copy_from_slice(&goal);
        for (s, v) in state[4..6].iter_mut().zip(v0) {
            *s = v + uniform(rng, -0.005, 0.005);
        }
        self.sim.set_state(&state);
    }
    fn step(&mut self, action: Action<'_>) -> (f64, bool) {
        self.sim.do_simulation(action);
        let reward_dist = -norm3(self.to_target());
        // `-np.square(action).sum() * 1`: the weight 1 changes nothing.
        let reward_ctrl = -control_cost(1.0, action);
        (reward_dist + reward_ctrl, false)
    }
    fn observe(&self, obs: &mut [f64]) {
        let (q, v) = (self.sim.qpos(), self.sim.qvel());
        obs[0] = q[0].cos();
        obs[1] = q[1].cos();
        obs[2] = q[0].sin();
        obs[3] = q[1].sin();
        obs[4..6].copy_from_slice(&q[2..]);
        obs[6..8].copy_from_slice(&v[..2]);
        obs[8..].copy_from_slice(&self.to_target()[..2]);
    }
    fn terminal_obs(_obs: &[f64]) -> bool {
        false
    }
    sim_state!();
}
