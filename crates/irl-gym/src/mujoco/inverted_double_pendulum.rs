//! `InvertedDoublePendulum-v5` as in Gymnasium 1.4.0's `inverted_double_pendulum_v5.py`:
//! `inverted_double_pendulum.xml`, frame skip 5; with (x, y) the tip's position (`site_xpos[0]`,
//! its x and height), reward `10 (while y > 1) − (0.01 x² + (y − 2)²) − (1e-3 v₁² + 5e-3 v₂²)`
//! (v the hinges' velocities), terminated once y ≤ 1. Observation: the cart's x, sin and cos of
//! the two hinge angles, `qvel` clipped to ±10, the slider's constraint force clipped to ±10
//! (9). Reset noise: uniform ±0.1 on qpos, `0.1 · N(0, 1)` on qvel.
//!
//! The squares are numpy's: `x**2` of a float64 scalar is libm's `pow(x, 2)`, which is not
//! always x·x in the last bit, so [`sq`] calls `pow` too.

use super::{Sim, VelNoise, unbounded, unit_actions};
use crate::{Action, ActionKind, ChaCha8Rng, Dynamics, Error, Space};

const HEALTHY_REWARD: f64 = 10.0;
const RESET_NOISE_SCALE: f64 = 0.1;
/// The poles' lengths (the model's `fromto`), for the height in [`Dynamics::terminal_obs`].
const POLE: f64 = 0.6;

/// The inverted double pendulum without its time limit.
pub struct InvertedDoublePendulum {
    sim: Sim,
}

impl InvertedDoublePendulum {
    /// Load Gymnasium's `inverted_double_pendulum.xml` (frame skip 5); an error if the model
    /// file is missing or does not load.
    pub fn new() -> Result<Self, Error> {
        Ok(InvertedDoublePendulum {
            sim: Sim::load(Self::ID, "inverted_double_pendulum.xml", 5)?,
        })
    }
}

/// numpy's `x**2` for a float64 scalar: `pow(x, 2.0)` (the exponent hidden from the compiler,
/// which would make it x·x).
fn sq(x: f64) -> f64 {
    x.powf(std::hint::black_box(2.0))
}

impl Dynamics for InvertedDoublePendulum {
    const ID: &'static str = "InvertedDoublePendulum-v5";
    const ACTIONS: ActionKind = ActionKind::Continuous(1);
    const MAX_EPISODE_STEPS: usize = 1000;
    const MIN_ENVS_PER_THREAD: usize = 1;
    const OBS_DIM: usize = 9;
    const STATE_DIM: usize = 6;

    fn observation_space() -> Space {
        unbounded(Self::OBS_DIM)
    }
    fn action_space() -> Space {
        unit_actions(1)
    }
    fn reset(&mut self, rng: &mut ChaCha8Rng) {
        self.sim.reset(rng, RESET_NOISE_SCALE, VelNoise::Normal);
    }
    fn step(&mut self, action: Action<'_>) -> (f64, bool) {
        self.sim.do_simulation(action);
        let tip = self.sim.data().site_xpos()[0];
        let (x, y) = (tip[0], tip[2]);
        let terminated = y <= 1.0;
        let v = self.sim.qvel();
        let dist_penalty = 0.01 * sq(x) + sq(y - 2.0);
        let vel_penalty = 1e-3 * sq(v[1]) + 5e-3 * sq(v[2]);
        let alive_bonus = if terminated { 0.0 } else { HEALTHY_REWARD };
        (alive_bonus - dist_penalty - vel_penalty, terminated)
    }
    fn observe(&self, obs: &mut [f64]) {
        let (q, v) = (self.sim.qpos(), self.sim.qvel());
        obs[0] = q[0];
        obs[1] = q[1].sin();
        obs[2] = q[2].sin();
        obs[3] = q[1].cos();
        obs[4] = q[2].cos();
        for (o, &x) in obs[5..8].iter_mut().zip(v) {
            *o = x.clamp(-10.0, 10.0);
        }
        obs[8] = self.sim.data().qfrc_constraint()[0].clamp(-10.0, 10.0);
    }
    /// The tip's height from the angles the observation holds, 0.6 (cos θ₁ + cos(θ₁ + θ₂)),
    /// against Gymnasium's y ≤ 1: the same test up to rounding (MuJoCo computes the height
    /// from the bodies' frames; a demonstrations file holds the sines and cosines in f32), so
    /// a last observation within about 1e-7 of the threshold may be judged either way.
    fn terminal_obs(obs: &[f64]) -> bool {
        let (s1, s2, c1, c2) = (obs[1], obs[2], obs[3], obs[4]);
        POLE * (c1 + (c1 * c2 - s1 * s2)) <= 1.0
    }
    sim_state!();
}
