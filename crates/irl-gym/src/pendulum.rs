//! `Pendulum-v1` as in Gymnasium 1.4.0's `pendulum.py`: float64 state `[theta, theta_dot]`,
//! torque clipped to ±2, cost `normalize(θ)² + 0.1 θ̇² + 0.001 u²`, never terminates.
//!
//! With a float32 action (Gymnasium's action dtype) the terms `0.001 * u**2` and `3.0 * u`
//! are float32 in numpy; with a float64 action everything is float64.

use std::f64::consts::PI;

use crate::numpy::{floored_mod, pow2, pow2_f32};
use crate::{Action, ActionKind, ChaCha8Rng, Dynamics, Space, uniform};

const MAX_SPEED: f64 = 8.0;
const MAX_TORQUE: f64 = 2.0;
const DT: f64 = 0.05;
const G: f64 = 10.0;
const M: f64 = 1.0;
const L: f64 = 1.0;

/// Gymnasium's `angle_normalize`: `((x + π) mod 2π) − π` with Python's floored modulo.
pub fn angle_normalize(x: f64) -> f64 {
    floored_mod(x + PI, 2.0 * PI) - PI
}

/// The pendulum without its time limit: state `[theta, theta_dot]`.
#[derive(Debug, Clone, Default)]
pub struct Pendulum {
    /// Gymnasium's `state`: angle θ (rad, 0 upright) and angular velocity θ̇ (rad/s).
    pub state: [f64; 2],
}

impl Dynamics for Pendulum {
    const ID: &'static str = "Pendulum-v1";
    const ACTIONS: ActionKind = ActionKind::Continuous(1);
    const MAX_EPISODE_STEPS: usize = 200;
    const OBS_DIM: usize = 3;
    const STATE_DIM: usize = 2;

    fn observation_space() -> Space {
        let high = [1.0, 1.0, MAX_SPEED as f32];
        Space::boxed(&high.map(|v| -v), &high)
    }

    fn action_space() -> Space {
        Space::boxed(&[-MAX_TORQUE as f32], &[MAX_TORQUE as f32])
    }

    fn reset(&mut self, rng: &mut ChaCha8Rng) {
        self.state = [uniform(rng, -PI, PI), uniform(rng, -1.0, 1.0)];
    }

    fn step(&mut self, action: Action<'_>) -> (f64, bool) {
        let [th, thdot] = self.state;
        let base = pow2(angle_normalize(th)) + 0.1 * pow2(thdot);
        // 3 * g / (2 * l) and 3.0 / (m * l**2), as Python folds them.
        let k_th = 3.0 * G / (2.0 * L);
        let k_u = 3.0 / (M * (L * L));
        let (costs, push) = match action {
            Action::Continuous32(a) => {
                let u = a[0].clamp(-MAX_TORQUE as f32, MAX_TORQUE as f32);
                (
                    base + f64::from(0.001f32 * pow2_f32(u)),
                    f64::from(k_u as f32 * u),
                )
            }
            Action::Continuous(a) => {
                let u = a[0].clamp(-MAX_TORQUE, MAX_TORQUE);
                (base + 0.001 * pow2(u), k_u * u)
            }
            Action::Discrete(_) => unreachable!("validated by TimeLimit::step"),
        };
        let newthdot = thdot + (k_th * th.sin() + push) * DT;
        let newthdot = newthdot.clamp(-MAX_SPEED, MAX_SPEED);
        let newth = th + newthdot * DT;
        self.state = [newth, newthdot];
        (-costs, false)
    }

    fn terminal_obs(_obs: &[f64]) -> bool {
        false
    }

    fn observe(&self, obs: &mut [f64]) {
        let [th, thdot] = self.state;
        obs[0] = f64::from(th.cos() as f32);
        obs[1] = f64::from(th.sin() as f32);
        obs[2] = f64::from(thdot as f32);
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
    fn angle_normalize_is_floored() {
        // Rust's `%` would give a value in (−3π, π) for negative inputs.
        let x = -4.0;
        let n = angle_normalize(x);
        assert!((n - (x + 2.0 * PI)).abs() < 1e-12);
        assert!((angle_normalize(7.0) - (7.0 - 2.0 * PI)).abs() < 1e-12);
        assert!((angle_normalize(0.3) - 0.3).abs() < 1e-15);
    }

    #[test]
    fn step_reward_and_clipping() {
        let mut p = Pendulum { state: [-4.0, 7.9] };
        let (r, t) = p.step(Action::Continuous(&[5.0]));
        assert!(!t);
        let an = -4.0 + 2.0 * PI;
        let want = -(an * an + 0.1 * 7.9 * 7.9 + 0.001 * 4.0);
        assert!((r - want).abs() < 1e-12);
        // speed clipped to 8
        assert_eq!(p.state[1], 8.0);
        assert!((p.state[0] - (-4.0 + 8.0 * 0.05)).abs() < 1e-15);
    }
}
