//! `Ant-v5` as in Gymnasium 1.4.0's `ant_v5.py`: `ant.xml`, frame skip 5, reward
//! `x velocity of the torso + 1 (healthy) − 0.5 Σa² − 0.0005 Σ clip(cfrc_ext, ±1)²`,
//! terminated when the state is not finite or the torso height leaves [0.2, 1]. Observation:
//! `qpos[2:]`, `qvel`, then the clipped external contact forces of every body but the world
//! (13 × 6), 105 values. Reset noise: uniform ±0.1 on qpos, `0.1 · N(0, 1)` on qvel.

use super::{Sim, VelNoise, control_cost, np_sum, unbounded, unit_actions};
use crate::{Action, ActionKind, ChaCha8Rng, Dynamics, Error, Space};

const CTRL_COST_WEIGHT: f64 = 0.5;
const CONTACT_COST_WEIGHT: f64 = 0.0005;
const HEALTHY_REWARD: f64 = 1.0;
const HEALTHY_Z_RANGE: (f64, f64) = (0.2, 1.0);
const CONTACT_FORCE_RANGE: (f64, f64) = (-1.0, 1.0);
const RESET_NOISE_SCALE: f64 = 0.1;
/// Gymnasium's `main_body = 1`, the torso.
const MAIN_BODY: usize = 1;
const NBODY: usize = 14;

/// The ant without its time limit.
pub struct Ant {
    sim: Sim,
}

impl Ant {
    /// Load Gymnasium's `ant.xml` (frame skip 5); an error if the model file is missing or
    /// does not load.
    pub fn new() -> Result<Self, Error> {
        Ok(Ant {
            sim: Sim::load(Self::ID, "ant.xml", 5)?,
        })
    }

    fn torso_xy(&self) -> [f64; 2] {
        let p = self.sim.data().xpos()[MAIN_BODY];
        [p[0], p[1]]
    }

    /// `clip(cfrc_ext, -1, 1)`, body by body (14 × 6, the world first).
    fn contact_forces(&self) -> [f64; NBODY * 6] {
        let mut out = [0.0; NBODY * 6];
        let (lo, hi) = CONTACT_FORCE_RANGE;
        for (o, &f) in out
            .iter_mut()
            .zip(self.sim.data().cfrc_ext().iter().flatten())
        {
            *o = f.clamp(lo, hi);
        }
        out
    }

    fn is_healthy(&self) -> bool {
        let (q, v) = (self.sim.qpos(), self.sim.qvel());
        healthy(q[2], q.iter().chain(v).all(|x| x.is_finite()))
    }
}

/// Gymnasium's `is_healthy` (bounds inclusive).
fn healthy(z: f64, finite: bool) -> bool {
    let (lo, hi) = HEALTHY_Z_RANGE;
    finite && lo <= z && z <= hi
}

impl Dynamics for Ant {
    const ID: &'static str = "Ant-v5";
    const ACTIONS: ActionKind = ActionKind::Continuous(8);
    const MAX_EPISODE_STEPS: usize = 1000;
    const MIN_ENVS_PER_THREAD: usize = 1;
    const OBS_DIM: usize = 105;
    const STATE_DIM: usize = 29;

    fn observation_space() -> Space {
        unbounded(Self::OBS_DIM)
    }
    fn action_space() -> Space {
        unit_actions(8)
    }
    fn reset(&mut self, rng: &mut ChaCha8Rng) {
        self.sim.reset(rng, RESET_NOISE_SCALE, VelNoise::Normal);
    }
    fn step(&mut self, action: Action<'_>) -> (f64, bool) {
        let xy_before = self.torso_xy();
        self.sim.do_simulation(action);
        let x_velocity = (self.torso_xy()[0] - xy_before[0]) / self.sim.dt();
        let healthy = self.is_healthy();
        let healthy_reward = if healthy { HEALTHY_REWARD } else { 0.0 };
        let mut sq = self.contact_forces();
        for f in &mut sq {
            *f *= *f;
        }
        let contact_cost = CONTACT_COST_WEIGHT * np_sum(&sq);
        let costs = control_cost(CTRL_COST_WEIGHT, action) + contact_cost;
        ((x_velocity + healthy_reward) - costs, !healthy)
    }
    fn observe(&self, obs: &mut [f64]) {
        let (q, v) = (self.sim.qpos(), self.sim.qvel());
        obs[..13].copy_from_slice(&q[2..]);
        obs[13..27].copy_from_slice(v);
        obs[27..].copy_from_slice(&self.contact_forces()[6..]);
    }
    /// From the observation: the torso height exactly; finiteness of what is observed.
    fn terminal_obs(obs: &[f64]) -> bool {
        !healthy(obs[0], obs[..27].iter().all(|x| x.is_finite()))
    }
    sim_state!();
}
