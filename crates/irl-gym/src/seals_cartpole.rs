//! `seals/CartPole-v0` as in `seals==0.2.1` (`FixedHorizonCartPole`) on Gymnasium 1.4.0:
//! Gymnasium's cart-pole that never terminates, for learners that must not read the reward
//! off the episode length (imitation's benchmarks). Each step is `CartPole-v1`'s step, then
//! θ is wrapped to [−π, π] (`(θ + π) % 2π − π`, floored: Pendulum's `angle_normalize`),
//! and the reward is 1 while `|x| < 2.4` and `|θ| < 12°` (strict, on the wrapped θ), else
//! 0. Resets are CartPole-v1's (uniform ±0.05); the observation box is ±f32::MAX except for
//! θ, ±π rounded to f32; the time limit is 500.

use crate::cartpole::{THETA_THRESHOLD_RADIANS, X_THRESHOLD};
use crate::pendulum::angle_normalize;
use crate::{Action, ActionKind, CartPole, ChaCha8Rng, Dynamics, Space};

/// The fixed-horizon cart-pole without its time limit: Gymnasium's cart-pole inside (seals
/// subclasses it), state `[x, x_dot, theta, theta_dot]` with θ wrapped after every step.
#[derive(Debug, Clone, Default)]
pub struct SealsCartPole {
    /// Gymnasium's cart-pole; its `state` is this environment's state.
    pub inner: CartPole,
}

impl Dynamics for SealsCartPole {
    const ID: &'static str = "seals/CartPole-v0";
    const ACTIONS: ActionKind = CartPole::ACTIONS;
    const MAX_EPISODE_STEPS: usize = 500;
    const OBS_DIM: usize = 4;
    const STATE_DIM: usize = 4;

    fn observation_space() -> Space {
        let high = [f32::MAX, f32::MAX, std::f64::consts::PI as f32, f32::MAX];
        Space::boxed(&high.map(|v| -v), &high)
    }

    fn action_space() -> Space {
        CartPole::action_space()
    }

    fn reset(&mut self, rng: &mut ChaCha8Rng) {
        // seals calls `super().reset()` and does not wrap the (small) start angle.
        self.inner.reset(rng);
    }

    fn step(&mut self, action: Action<'_>) -> (f64, bool) {
        // The parent's reward and termination are discarded, as seals discards them.
        self.inner.step(action);
        let s = &mut self.inner.state;
        s[2] = angle_normalize(s[2]);
        let ok = s[0].abs() < X_THRESHOLD && s[2].abs() < THETA_THRESHOLD_RADIANS;
        (if ok { 1.0 } else { 0.0 }, false)
    }

    fn terminal_obs(_obs: &[f64]) -> bool {
        false
    }

    fn observe(&self, obs: &mut [f64]) {
        self.inner.observe(obs);
    }

    fn state(&self) -> Vec<f64> {
        self.inner.state()
    }

    fn set_state(&mut self, state: &[f64]) {
        // Like `env.unwrapped.state = x`: not wrapped until the next step.
        self.inner.set_state(state);
    }

    fn snapshot(&self) -> Vec<f64> {
        self.inner.snapshot()
    }

    fn restore(&mut self, snapshot: &[f64]) {
        self.inner.restore(snapshot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn steps_like_cartpole_then_wraps_theta() {
        let start = [0.3, -0.2, 3.1, 5.0];
        let mut plain = CartPole {
            state: start,
            ..Default::default()
        };
        let mut env = SealsCartPole::default();
        env.set_state(&start);
        plain.step(Action::Discrete(1));
        let (r, t) = env.step(Action::Discrete(1));
        // θ = 3.1 + 0.02·5 = 3.2 > π: wrapped to 3.2 − 2π; the pole is down, so reward 0.
        assert_eq!((r, t), (0.0, false));
        assert_eq!(env.inner.state[..2], plain.state[..2]);
        assert_eq!(env.inner.state[3], plain.state[3]);
        assert_eq!(env.inner.state[2], angle_normalize(plain.state[2]));
        assert!((env.inner.state[2] - (plain.state[2] - 2.0 * PI)).abs() < 1e-12);
    }

    #[test]
    fn reward_is_one_inside_the_bounds_and_never_terminates() {
        let mut env = SealsCartPole::default();
        env.set_state(&[0.0, 0.0, 0.01, 0.0]);
        assert_eq!(env.step(Action::Discrete(0)), (1.0, false));
        // Off the track: reward 0, but the episode goes on.
        env.set_state(&[2.5, 1.0, 0.0, 0.0]);
        assert_eq!(env.step(Action::Discrete(0)), (0.0, false));
        // Back on the track: reward 1 again (CartPole-v1 would pay 0 from here on).
        env.set_state(&[2.0, 0.0, 0.0, 0.0]);
        assert_eq!(env.step(Action::Discrete(0)), (1.0, false));
    }

    #[test]
    fn observation_bounds_are_seals() {
        let Space::Box { low, high } = SealsCartPole::observation_space() else {
            panic!("a box")
        };
        assert_eq!(high[0], f64::from(f32::MAX));
        assert_eq!(high[2], f64::from(PI as f32));
        assert!(high[2] > PI);
        assert_eq!(low, high.iter().map(|v| -v).collect::<Vec<_>>());
    }
}
