//! `MountainCarContinuous-v0` as in Gymnasium 1.4.0's `continuous_mountain_car.py`.
//!
//! The source stores its state as float32 after every step but starts from a float64 one
//! (`reset` and `env.unwrapped.state = x`), and mixes Python floats with numpy float32 /
//! float64 scalars, so the rounding of each operation depends on the types in play; the
//! step below follows them with [`Num`]. The reward uses the unclipped action, as the source
//! does: `100·[goal] − 0.1·a²`.

use crate::numpy::{Num, pow2};
use crate::{Action, ActionKind, ChaCha8Rng, Dynamics, Space, uniform};

const MIN_ACTION: f64 = -1.0;
const MAX_ACTION: f64 = 1.0;
const MIN_POSITION: f64 = -1.2;
const MAX_POSITION: f64 = 0.6;
const MAX_SPEED: f64 = 0.07;
const GOAL_POSITION: f64 = 0.45;
const GOAL_VELOCITY: f64 = 0.0;
const POWER: f64 = 0.0015;

/// The continuous mountain car without its time limit: state `[position, velocity]`.
#[derive(Debug, Clone, Default)]
pub struct MountainCarContinuous {
    /// Gymnasium's `state`: the car's position along the x-axis and its velocity.
    pub state: [f64; 2],
    /// Whether the state is held as float32 (true after any step), as numpy holds it.
    pub state_is_f32: bool,
}

impl Dynamics for MountainCarContinuous {
    const ID: &'static str = "MountainCarContinuous-v0";
    const ACTIONS: ActionKind = ActionKind::Continuous(1);
    const MAX_EPISODE_STEPS: usize = 999;
    const OBS_DIM: usize = 2;
    const STATE_DIM: usize = 2;

    fn observation_space() -> Space {
        Space::boxed(
            &[MIN_POSITION as f32, -MAX_SPEED as f32],
            &[MAX_POSITION as f32, MAX_SPEED as f32],
        )
    }

    fn action_space() -> Space {
        Space::boxed(&[MIN_ACTION as f32], &[MAX_ACTION as f32])
    }

    fn reset(&mut self, rng: &mut ChaCha8Rng) {
        self.state = [uniform(rng, -0.6, -0.4), 0.0];
        self.state_is_f32 = false;
    }

    fn step(&mut self, action: Action<'_>) -> (f64, bool) {
        let py = Num::Py;
        let (mut position, mut velocity) = if self.state_is_f32 {
            (
                Num::F32(self.state[0] as f32),
                Num::F32(self.state[1] as f32),
            )
        } else {
            (Num::F64(self.state[0]), Num::F64(self.state[1]))
        };
        let a = match action {
            Action::Continuous(a) => Num::F64(a[0]),
            Action::Continuous32(a) => Num::F32(a[0]),
            Action::Discrete(_) => unreachable!("validated by TimeLimit::step"),
        };
        // force = min(max(action[0], min_action), max_action)
        let mut force = a;
        if py(MIN_ACTION).gt(force) {
            force = py(MIN_ACTION);
        }
        if py(MAX_ACTION).lt(force) {
            force = py(MAX_ACTION);
        }
        // velocity += force * power - 0.0025 * math.cos(3 * position)
        let c = py(0.0025 * py(3.0).mul(position).f64().cos());
        velocity = velocity.add(force.mul(py(POWER)).sub(c));
        if velocity.gt(py(MAX_SPEED)) {
            velocity = py(MAX_SPEED);
        }
        if velocity.lt(py(-MAX_SPEED)) {
            velocity = py(-MAX_SPEED);
        }
        position = position.add(velocity);
        if position.gt(py(MAX_POSITION)) {
            position = py(MAX_POSITION);
        }
        if position.lt(py(MIN_POSITION)) {
            position = py(MIN_POSITION);
        }
        if position.eq(py(MIN_POSITION)) && velocity.lt(py(0.0)) {
            velocity = py(0.0);
        }
        let terminated = position.ge(py(GOAL_POSITION)) && velocity.ge(py(GOAL_VELOCITY));
        let base = if terminated { 100.0 } else { 0.0 };
        let reward = base - pow2(a.f64()) * 0.1;
        self.state = [
            f64::from(position.f64() as f32),
            f64::from(velocity.f64() as f32),
        ];
        self.state_is_f32 = true;
        (reward, terminated)
    }

    fn terminal_obs(obs: &[f64]) -> bool {
        obs[0] >= GOAL_POSITION && obs[1] >= GOAL_VELOCITY
    }

    fn observe(&self, obs: &mut [f64]) {
        for (o, &s) in obs.iter_mut().zip(&self.state) {
            *o = f64::from(s as f32);
        }
    }

    fn state(&self) -> Vec<f64> {
        self.state.to_vec()
    }

    fn set_state(&mut self, state: &[f64]) {
        self.state.copy_from_slice(state);
        self.state_is_f32 = false;
    }

    /// The state, then whether it is float32 (1) or float64 (0).
    fn snapshot(&self) -> Vec<f64> {
        vec![
            self.state[0],
            self.state[1],
            f64::from(u8::from(self.state_is_f32)),
        ]
    }

    fn restore(&mut self, snapshot: &[f64]) {
        self.state.copy_from_slice(&snapshot[..2]);
        self.state_is_f32 = snapshot[2] != 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipped_force_unclipped_reward_and_goal() {
        // From rest at the bottom, an action of 3 pushes like 1 but costs 0.1 * 9.
        let mut a = MountainCarContinuous {
            state: [-0.5, 0.0],
            ..Default::default()
        };
        let mut b = a.clone();
        let (ra, _) = a.step(Action::Continuous(&[3.0]));
        let (rb, _) = b.step(Action::Continuous(&[1.0]));
        assert_eq!(a.state, b.state);
        assert!((ra + 0.9).abs() < 1e-15 && (rb + 0.1).abs() < 1e-15);
        let v = 0.0015 - 0.0025 * (-1.5f64).cos();
        assert!((a.state[1] - v).abs() < 1e-9);
        // Reaching the goal pays 100 minus the action cost.
        let mut g = MountainCarContinuous {
            state: [0.44, 0.03],
            ..Default::default()
        };
        let (r, t) = g.step(Action::Continuous32(&[0.5]));
        assert!(t);
        assert!((r - (100.0 - 0.025)).abs() < 1e-12);
        assert!(g.state_is_f32);
    }
}
