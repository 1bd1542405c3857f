//! `Humanoid-v5` as in Gymnasium 1.4.0's `humanoid_v5.py`: `humanoid.xml`, frame skip 5,
//! reward `1.25 · (x velocity of the centre of mass) + 5 (healthy) − 0.1 Σ ctrl² −
//! min(5e-7 Σ cfrc_ext², 10)`, terminated when the torso's height qpos[2] leaves (1, 2).
//! Observation (348): `qpos[2:]`, `qvel`, then of every body but the world its `cinert` (10
//! each), `cvel` (6 each), the actuated joints' `qfrc_actuator` (`[6:]`), the bodies'
//! `cfrc_ext` (6 each). Actions in [−0.4, 0.4] (the model's control range, as float32).
//! Reset noise: uniform ±0.01 on qpos and qvel.
//!
//! Gymnasium's sums, repeated: the centre of mass is `einsum("b,bj->j", mass, xipos)` (a
//! running sum over the bodies, in order) over `body_mass.sum()` (numpy's pairwise sum); the
//! control cost squares `data.ctrl`, the action as float64 whatever its dtype.

use super::{Sim, VelNoise, np_sum, unbounded};
use crate::{Action, ActionKind, ChaCha8Rng, Dynamics, Error, Space};

const FORWARD_REWARD_WEIGHT: f64 = 1.25;
const CTRL_COST_WEIGHT: f64 = 0.1;
const CONTACT_COST_WEIGHT: f64 = 5e-7;
const CONTACT_COST_MAX: f64 = 10.0;
const HEALTHY_REWARD: f64 = 5.0;
const HEALTHY_Z_RANGE: (f64, f64) = (1.0, 2.0);
const RESET_NOISE_SCALE: f64 = 1e-2;
const NBODY: usize = 14;
const NU: usize = 17;

/// The humanoid without its time limit.
pub struct Humanoid {
    sim: Sim,
}

impl Humanoid {
    /// Load Gymnasium's `humanoid.xml` (frame skip 5); an error if the model file is missing
    /// or does not load.
    pub fn new() -> Result<Self, Error> {
        Ok(Humanoid {
            sim: Sim::load(Self::ID, "humanoid.xml", 5)?,
        })
    }

    /// Gymnasium's `mass_center`: the mass-weighted mean of the bodies' `xipos`, its x and y.
    fn mass_center(&self) -> [f64; 2] {
        let mass = self.sim.data().model().body_mass();
        let xipos = self.sim.data().xipos();
        let mut num = [0.0; 2];
        for (m, x) in mass.iter().zip(xipos) {
            num[0] += m * x[0];
            num[1] += m * x[1];
        }
        let denom = np_sum(mass);
        [num[0] / denom, num[1] / denom]
    }

    fn contact_cost(&self) -> f64 {
        let mut sq = [0.0; NBODY * 6];
        for (s, f) in sq
            .iter_mut()
            .zip(self.sim.data().cfrc_ext().iter().flatten())
        {
            *s = f * f;
        }
        (CONTACT_COST_WEIGHT * np_sum(&sq)).min(CONTACT_COST_MAX)
    }

    fn control_cost(&self) -> f64 {
        let mut sq = [0.0; NU];
        for (s, c) in sq.iter_mut().zip(self.sim.data().ctrl()) {
            *s = c * c;
        }
        CTRL_COST_WEIGHT * np_sum(&sq)
    }
}

/// Gymnasium's `is_healthy`: 1 < z < 2 (strict).
fn healthy(z: f64) -> bool {
    let (lo, hi) = HEALTHY_Z_RANGE;
    lo < z && z < hi
}

impl Dynamics for Humanoid {
    const ID: &'static str = "Humanoid-v5";
    const ACTIONS: ActionKind = ActionKind::Continuous(NU);
    const MAX_EPISODE_STEPS: usize = 1000;
    const MIN_ENVS_PER_THREAD: usize = 1;
    const OBS_DIM: usize = 348;
    const STATE_DIM: usize = 47;

    fn observation_space() -> Space {
        unbounded(Self::OBS_DIM)
    }
    fn action_space() -> Space {
        // Gymnasium's Box is float32: ±0.4 rounded to f32.
        let b = f64::from(0.4f32);
        Space::Box {
            low: vec![-b; NU],
            high: vec![b; NU],
        }
    }
    fn reset(&mut self, rng: &mut ChaCha8Rng) {
        self.sim.reset(rng, RESET_NOISE_SCALE, VelNoise::Uniform);
    }
    fn step(&mut self, action: Action<'_>) -> (f64, bool) {
        let before = self.mass_center();
        self.sim.do_simulation(action);
        let after = self.mass_center();
        let x_velocity = (after[0] - before[0]) / self.sim.dt();
        let healthy = healthy(self.sim.qpos()[2]);
        let healthy_reward = if healthy { HEALTHY_REWARD } else { 0.0 };
        let rewards = FORWARD_REWARD_WEIGHT * x_velocity + healthy_reward;
        let costs = self.control_cost() + self.contact_cost();
        (rewards - costs, !healthy)
    }
    fn observe(&self, obs: &mut [f64]) {
        let d = self.sim.data();
        let (q, v) = (self.sim.qpos(), self.sim.qvel());
        let parts: [&[f64]; 6] = [
            &q[2..],
            v,
            d.cinert()[1..].as_flattened(),
            d.cvel()[1..].as_flattened(),
            &d.qfrc_actuator()[6..],
            d.cfrc_ext()[1..].as_flattened(),
        ];
        let mut i = 0;
        for p in parts {
            obs[i..i + p.len()].copy_from_slice(p);
            i += p.len();
        }
        debug_assert_eq!(i, Self::OBS_DIM);
    }
    /// Exactly Gymnasium's test: the height qpos[2] is the observation's first entry.
    fn terminal_obs(obs: &[f64]) -> bool {
        !healthy(obs[0])
    }
    fn state(&self) -> Vec<f64> {
        self.sim.state()
    }
    fn set_state(&mut self, state: &[f64]) {
        self.sim.set_state(state);
    }
    /// With the bodies' xipos, which the next step's centre of mass reads.
    fn snapshot(&self) -> Vec<f64> {
        self.sim.snapshot_with_xipos()
    }
    fn restore(&mut self, snapshot: &[f64]) {
        self.sim.restore_with_xipos(snapshot);
    }
}
