//! `MountainCar-v0` (Moore 1990) as in Gymnasium 1.4.0's `mountain_car.py`: float64 state,
//! reward −1 per step, terminated on reaching position 0.5 with non-negative velocity.

use crate::{Action, ActionKind, ChaCha8Rng, Dynamics, Space, uniform};

const MIN_POSITION: f64 = -1.2;
const MAX_POSITION: f64 = 0.6;
const MAX_SPEED: f64 = 0.07;
const GOAL_POSITION: f64 = 0.5;
const GOAL_VELOCITY: f64 = 0.0;
const FORCE: f64 = 0.001;
const GRAVITY: f64 = 0.0025;

/// The discrete mountain car without its time limit: state `[position, velocity]`.
#[derive(Debug, Clone, Default)]
pub struct MountainCar {
    /// Gymnasium's `state`: the car's position along the x-axis and its velocity.
    pub state: [f64; 2],
}

impl Dynamics for MountainCar {
    const ID: &'static str = "MountainCar-v0";
    const ACTIONS: ActionKind = ActionKind::Discrete(3);
    const MAX_EPISODE_STEPS: usize = 200;
    const OBS_DIM: usize = 2;
    const STATE_DIM: usize = 2;

    fn observation_space() -> Space {
        Space::boxed(
            &[MIN_POSITION as f32, -MAX_SPEED as f32],
            &[MAX_POSITION as f32, MAX_SPEED as f32],
        )
    }

    fn action_space() -> Space {
        Space::Discrete { n: 3 }
    }

    fn reset(&mut self, rng: &mut ChaCha8Rng) {
        self.state = [uniform(rng, -0.6, -0.4), 0.0];
    }

    fn step(&mut self, action: Action<'_>) -> (f64, bool) {
        let Action::Discrete(a) = action else {
            unreachable!("validated by TimeLimit::step")
        };
        let [mut position, mut velocity] = self.state;
        velocity += (a - 1) as f64 * FORCE + (3.0 * position).cos() * (-GRAVITY);
        velocity = velocity.clamp(-MAX_SPEED, MAX_SPEED);
        position += velocity;
        position = position.clamp(MIN_POSITION, MAX_POSITION);
        if position == MIN_POSITION && velocity < 0.0 {
            velocity = 0.0;
        }
        let terminated = position >= GOAL_POSITION && velocity >= GOAL_VELOCITY;
        self.state = [position, velocity];
        (-1.0, terminated)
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
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn left_wall_stops_the_car_and_the_goal_terminates() {
        let mut env = MountainCar {
            state: [-1.19, -0.05],
        };
        let (r, t) = env.step(Action::Discrete(0));
        assert_eq!((r, t), (-1.0, false));
        assert_eq!(env.state, [-1.2, 0.0]);
        let mut env = MountainCar {
            state: [0.49, 0.02],
        };
        let (_, t) = env.step(Action::Discrete(2));
        assert!(t);
        // velocity: 0.02 + 0.001 - 0.0025 cos(1.47)
        let v = 0.02 + 0.001 + (3.0f64 * 0.49).cos() * -0.0025;
        assert!((env.state[1] - v).abs() < 1e-15);
        assert!((env.state[0] - (0.49 + v)).abs() < 1e-15);
    }
}
