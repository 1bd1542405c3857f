//! `Acrobot-v1` (Sutton 1996, "book" dynamics) as in Gymnasium 1.4.0's `acrobot.py`: one
//! step of classical RK4 over `dt = 0.2` (the source's `rk4` with `t = [0, dt]`), then the
//! angles wrapped to [−π, π] and the velocities bounded by 4π and 9π. Reward −1 per step,
//! 0 on the terminating one (tip above the bar: `−cos θ₁ − cos(θ₁+θ₂) > 1`).

use std::f64::consts::PI;

use crate::numpy::pow2;
use crate::{Action, ActionKind, ChaCha8Rng, Dynamics, Space, uniform};

const DT: f64 = 0.2;
const LINK_LENGTH_1: f64 = 1.0;
const LINK_MASS_1: f64 = 1.0;
const LINK_MASS_2: f64 = 1.0;
const LINK_COM_POS_1: f64 = 0.5;
const LINK_COM_POS_2: f64 = 0.5;
const LINK_MOI: f64 = 1.0;
const MAX_VEL_1: f64 = 4.0 * PI;
const MAX_VEL_2: f64 = 9.0 * PI;
const AVAIL_TORQUE: [f64; 3] = [-1.0, 0.0, 1.0];

/// The acrobot without its time limit: state `[theta1, theta2, dtheta1, dtheta2]`.
#[derive(Debug, Clone, Default)]
pub struct Acrobot {
    /// Gymnasium's `state`: joint angles θ₁ (0 hanging down), θ₂ (relative to link 1) in rad,
    /// and their angular velocities in rad/s.
    pub state: [f64; 4],
}

/// Gymnasium's `_dsdt`: the time derivative of `[θ₁, θ₂, θ̇₁, θ̇₂, torque]`.
pub fn dsdt(s: &[f64; 5]) -> [f64; 5] {
    let m1 = LINK_MASS_1;
    let m2 = LINK_MASS_2;
    let l1 = LINK_LENGTH_1;
    let lc1 = LINK_COM_POS_1;
    let lc2 = LINK_COM_POS_2;
    let i1 = LINK_MOI;
    let i2 = LINK_MOI;
    let g = 9.8;
    let a = s[4];
    let [theta1, theta2, dtheta1, dtheta2] = [s[0], s[1], s[2], s[3]];
    let d1 =
        m1 * (lc1 * lc1) + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * theta2.cos()) + i1 + i2;
    let d2 = m2 * (lc2 * lc2 + l1 * lc2 * theta2.cos()) + i2;
    let phi2 = m2 * lc2 * g * (theta1 + theta2 - PI / 2.0).cos();
    let phi1 = -m2 * l1 * lc2 * pow2(dtheta2) * theta2.sin()
        - 2.0 * m2 * l1 * lc2 * dtheta2 * dtheta1 * theta2.sin()
        + (m1 * lc1 + m2 * l1) * g * (theta1 - PI / 2.0).cos()
        + phi2;
    let ddtheta2 = (a + d2 / d1 * phi1 - m2 * l1 * lc2 * pow2(dtheta1) * theta2.sin() - phi2)
        / (m2 * (lc2 * lc2) + i2 - pow2(d2) / d1);
    let ddtheta1 = -(d2 * ddtheta2 + phi1) / d1;
    [dtheta1, dtheta2, ddtheta1, ddtheta2, 0.0]
}

/// Gymnasium's `rk4(derivs, y0, [0, dt])`: one classical Runge–Kutta step, in the source's
/// order of operations.
pub fn rk4(y0: &[f64; 5], dt: f64) -> [f64; 5] {
    let dt = dt - 0.0;
    let dt2 = dt / 2.0;
    let axpy = |k: &[f64; 5], h: f64| std::array::from_fn::<f64, 5, _>(|i| y0[i] + h * k[i]);
    let k1 = dsdt(y0);
    let k2 = dsdt(&axpy(&k1, dt2));
    let k3 = dsdt(&axpy(&k2, dt2));
    let k4 = dsdt(&axpy(&k3, dt));
    let h = dt / 6.0;
    std::array::from_fn(|i| y0[i] + h * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// Gymnasium's `wrap`: shift by `M − m` until in [m, M].
pub fn wrap(mut x: f64, m: f64, big_m: f64) -> f64 {
    let diff = big_m - m;
    while x > big_m {
        x -= diff;
    }
    while x < m {
        x += diff;
    }
    x
}

/// Gymnasium's `bound`: `min(max(x, m), M)`.
fn bound(x: f64, m: f64, big_m: f64) -> f64 {
    let y = if m > x { m } else { x };
    if big_m < y { big_m } else { y }
}

impl Acrobot {
    fn terminal(&self) -> bool {
        let s = self.state;
        -s[0].cos() - (s[1] + s[0]).cos() > 1.0
    }
}

impl Dynamics for Acrobot {
    const ID: &'static str = "Acrobot-v1";
    const ACTIONS: ActionKind = ActionKind::Discrete(3);
    const MAX_EPISODE_STEPS: usize = 500;
    const OBS_DIM: usize = 6;
    const STATE_DIM: usize = 4;
    // An Acrobot step (four RK4 stages of trigonometry) costs far more than a CartPole step,
    // so fewer environments per thread pay for a split (docs/design/defaults.md).
    const MIN_ENVS_PER_THREAD: usize = 128;

    fn observation_space() -> Space {
        let high = [1.0, 1.0, 1.0, 1.0, MAX_VEL_1 as f32, MAX_VEL_2 as f32];
        Space::boxed(&high.map(|v| -v), &high)
    }

    fn action_space() -> Space {
        Space::Discrete { n: 3 }
    }

    fn reset(&mut self, rng: &mut ChaCha8Rng) {
        // uniform(-0.1, 0.1, size=4).astype(float32)
        for s in &mut self.state {
            *s = f64::from(uniform(rng, -0.1, 0.1) as f32);
        }
    }

    fn step(&mut self, action: Action<'_>) -> (f64, bool) {
        let Action::Discrete(a) = action else {
            unreachable!("validated by TimeLimit::step")
        };
        let s = self.state;
        let augmented = [s[0], s[1], s[2], s[3], AVAIL_TORQUE[a as usize]];
        let ns = rk4(&augmented, DT);
        self.state = [
            wrap(ns[0], -PI, PI),
            wrap(ns[1], -PI, PI),
            bound(ns[2], -MAX_VEL_1, MAX_VEL_1),
            bound(ns[3], -MAX_VEL_2, MAX_VEL_2),
        ];
        let terminated = self.terminal();
        (if terminated { 0.0 } else { -1.0 }, terminated)
    }

    fn terminal_obs(obs: &[f64]) -> bool {
        // cos(θ1 + θ2) from the observed cosines and sines.
        let (c1, s1, c2, s2) = (obs[0], obs[1], obs[2], obs[3]);
        -c1 - (c1 * c2 - s1 * s2) > 1.0
    }

    fn observe(&self, obs: &mut [f64]) {
        let s = self.state;
        let o = [s[0].cos(), s[0].sin(), s[1].cos(), s[1].sin(), s[2], s[3]];
        for (d, v) in obs.iter_mut().zip(o) {
            *d = f64::from(v as f32);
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

    /// Total mechanical energy of the double pendulum (Spong's form, Gymnasium's constants);
    /// with zero torque RK4 over 0.2 s keeps it nearly constant.
    fn energy(s: &[f64; 5]) -> f64 {
        let (t1, t2, w1, w2) = (s[0], s[1], s[2], s[3]);
        let d11 = 0.25 + (1.0 + 0.25 + t2.cos()) + 2.0;
        let d12 = 0.25 + 0.5 * t2.cos() + 1.0;
        let d22 = 0.25 + 1.0;
        let kinetic = 0.5 * (d11 * w1 * w1 + 2.0 * d12 * w1 * w2 + d22 * w2 * w2);
        // heights measured upward, links hanging down at θ = 0
        let potential = -9.8 * (1.5 * t1.cos() + 0.5 * (t1 + t2).cos());
        kinetic + potential
    }

    #[test]
    fn rk4_conserves_energy_without_torque() {
        // The book dynamics are the Lagrangian ones: with zero torque the energy is
        // constant, up to RK4's O(dt^4) error.
        let y0 = [0.3, -0.2, 0.5, -0.4, 0.0];
        let e0 = energy(&y0);
        for (dt, tol) in [(0.01, 1e-8), (0.2, 1e-2)] {
            let mut y = y0;
            for _ in 0..(2.0 / dt) as usize {
                y = rk4(&y, dt);
            }
            let drift = (energy(&y) - e0).abs();
            eprintln!("dt {dt}: drift {drift:e}");
            assert!(drift < tol, "dt {dt}: drift {drift}");
        }
        // A step of dt agrees with two of dt/2 to RK4's local error.
        let one = rk4(&y0, 0.02);
        let half = rk4(&rk4(&y0, 0.01), 0.01);
        for i in 0..4 {
            assert!((one[i] - half[i]).abs() < 1e-7, "{i}");
        }
    }

    #[test]
    fn wrap_bound_and_reward() {
        assert!((wrap(4.0, -PI, PI) - (4.0 - 2.0 * PI)).abs() < 1e-15);
        assert!((wrap(-7.0, -PI, PI) - (-7.0 + 2.0 * PI)).abs() < 1e-12);
        assert!((wrap(-10.0, -PI, PI) - (-10.0 + 4.0 * PI)).abs() < 1e-12);
        assert_eq!(bound(100.0, -MAX_VEL_1, MAX_VEL_1), MAX_VEL_1);
        let mut a = Acrobot {
            state: [0.0, 0.0, 0.0, 0.0],
        };
        assert_eq!(a.step(Action::Discrete(1)), (-1.0, false));
        // hanging at rest without torque: stays (up to cos(-π/2) ≈ 6e-17)
        assert!(a.state.iter().all(|s| s.abs() < 1e-15));
        // Upright: terminal, reward 0
        let mut b = Acrobot {
            state: [PI, 0.0, 0.0, 0.0],
        };
        assert!(b.step(Action::Discrete(1)).1);
    }
}
