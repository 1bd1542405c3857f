//! `CartPole-v1` (Barto, Sutton & Anderson 1983) as in Gymnasium 1.4.0's `cartpole.py`:
//! float64 state, explicit Euler, float32 observation, reward 1 every step including the
//! terminating one, then 0 for steps taken after termination (`steps_beyond_terminated`).

use crate::{Action, ActionKind, ChaCha8Rng, Dynamics, Space, uniform};

const GRAVITY: f64 = 9.8;
const MASSCART: f64 = 1.0;
const MASSPOLE: f64 = 0.1;
const TOTAL_MASS: f64 = MASSPOLE + MASSCART;
const LENGTH: f64 = 0.5; // half the pole's length
const POLEMASS_LENGTH: f64 = MASSPOLE * LENGTH;
const FORCE_MAG: f64 = 10.0;
const TAU: f64 = 0.02;
pub(crate) const THETA_THRESHOLD_RADIANS: f64 = 12.0 * 2.0 * std::f64::consts::PI / 360.0;
pub(crate) const X_THRESHOLD: f64 = 2.4;

/// The cart-pole without its time limit: state `[x, x_dot, theta, theta_dot]`.
#[derive(Debug, Clone, Default)]
pub struct CartPole {
    /// Gymnasium's `state`: cart position (m), cart velocity (m/s), pole angle θ (rad, 0
    /// upright), pole angular velocity (rad/s).
    pub state: [f64; 4],
    /// Gymnasium's `steps_beyond_terminated` (None until a terminating step).
    pub steps_beyond_terminated: Option<u64>,
}

impl Dynamics for CartPole {
    const ID: &'static str = "CartPole-v1";
    const ACTIONS: ActionKind = ActionKind::Discrete(2);
    const MAX_EPISODE_STEPS: usize = 500;
    const OBS_DIM: usize = 4;
    const STATE_DIM: usize = 4;

    fn observation_space() -> Space {
        let high = [
            (X_THRESHOLD * 2.0) as f32,
            f32::INFINITY,
            (THETA_THRESHOLD_RADIANS * 2.0) as f32,
            f32::INFINITY,
        ];
        let low = high.map(|v| -v);
        Space::boxed(&low, &high)
    }

    fn action_space() -> Space {
        Space::Discrete { n: 2 }
    }

    fn reset(&mut self, rng: &mut ChaCha8Rng) {
        for s in &mut self.state {
            *s = uniform(rng, -0.05, 0.05);
        }
        self.steps_beyond_terminated = None;
    }

    fn step(&mut self, action: Action<'_>) -> (f64, bool) {
        let [x, x_dot, theta, theta_dot] = self.state;
        let force = if action == Action::Discrete(1) {
            FORCE_MAG
        } else {
            -FORCE_MAG
        };
        let costheta = theta.cos();
        let sintheta = theta.sin();
        let temp = (force + POLEMASS_LENGTH * (theta_dot * theta_dot) * sintheta) / TOTAL_MASS;
        let thetaacc = (GRAVITY * sintheta - costheta * temp)
            / (LENGTH * (4.0 / 3.0 - MASSPOLE * (costheta * costheta) / TOTAL_MASS));
        let xacc = temp - POLEMASS_LENGTH * thetaacc * costheta / TOTAL_MASS;
        let x = x + TAU * x_dot;
        let x_dot = x_dot + TAU * xacc;
        let theta = theta + TAU * theta_dot;
        let theta_dot = theta_dot + TAU * thetaacc;
        self.state = [x, x_dot, theta, theta_dot];
        #[allow(clippy::manual_range_contains)] // the source's comparisons, verbatim
        let terminated = x < -X_THRESHOLD
            || x > X_THRESHOLD
            || theta < -THETA_THRESHOLD_RADIANS
            || theta > THETA_THRESHOLD_RADIANS;
        let reward = if !terminated {
            1.0
        } else if let Some(n) = self.steps_beyond_terminated.as_mut() {
            *n += 1;
            0.0
        } else {
            self.steps_beyond_terminated = Some(0);
            1.0
        };
        (reward, terminated)
    }

    fn terminal_obs(obs: &[f64]) -> bool {
        let (x, theta) = (obs[0], obs[2]);
        !(-X_THRESHOLD..=X_THRESHOLD).contains(&x)
            || !(-THETA_THRESHOLD_RADIANS..=THETA_THRESHOLD_RADIANS).contains(&theta)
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

    /// The state, then `steps_beyond_terminated` (−1 for None).
    fn snapshot(&self) -> Vec<f64> {
        let mut s = self.state.to_vec();
        s.push(self.steps_beyond_terminated.map_or(-1.0, |k| k as f64));
        s
    }

    fn restore(&mut self, snapshot: &[f64]) {
        self.state.copy_from_slice(&snapshot[..4]);
        self.steps_beyond_terminated = (snapshot[4] >= 0.0).then_some(snapshot[4] as u64);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same equations written the textbook way (Florian 2007, with Gymnasium's constants).
    fn textbook(s: [f64; 4], f: f64) -> [f64; 4] {
        let (m, mp, l, g) = (1.1, 0.1, 0.5, 9.8);
        let (st, ct) = s[2].sin_cos();
        let temp = (f + mp * l * s[3] * s[3] * st) / m;
        let tacc = (g * st - ct * temp) / (l * (4.0 / 3.0 - mp * ct * ct / m));
        let xacc = temp - mp * l * tacc * ct / m;
        [
            s[0] + 0.02 * s[1],
            s[1] + 0.02 * xacc,
            s[2] + 0.02 * s[3],
            s[3] + 0.02 * tacc,
        ]
    }

    #[test]
    fn step_matches_textbook_and_terminates_with_rewards() {
        let mut env = CartPole {
            state: [0.1, -0.3, 0.05, 0.4],
            ..Default::default()
        };
        let want = textbook(env.state, 10.0);
        let (r, t) = env.step(Action::Discrete(1));
        assert_eq!((r, t), (1.0, false));
        for (s, w) in env.state.iter().zip(want) {
            assert!((s - w).abs() < 1e-12);
        }
        // Drive it over: reward 1 on the terminating step, 0 after it.
        let mut rewards = vec![];
        for _ in 0..200 {
            let (r, t) = env.step(Action::Discrete(1));
            if t {
                rewards.push(r);
            }
            if rewards.len() == 3 {
                break;
            }
        }
        assert_eq!(rewards, [1.0, 0.0, 0.0]);
        assert_eq!(env.steps_beyond_terminated, Some(2));
    }
}
