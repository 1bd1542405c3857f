//! `seals/MountainCar-v0` as in `seals==0.2.1` on Gymnasium 1.4.0: Gymnasium's
//! `MountainCar-v0` made fixed-horizon, so that an episode's length says nothing about the
//! reward. seals wraps `gym.make("MountainCar-v0")` (with its own 200-step `TimeLimit`) in
//! `AbsorbAfterDoneWrapper`: the step that reaches the goal (or the inner time limit) is
//! Gymnasium's, reward −1; from then on every step ignores its action, repeats that step's
//! observation and pays 0. `terminated` is always false; the outer registered time limit
//! (200) truncates. Resets, spaces and dynamics are MountainCar-v0's.

use crate::{Action, ActionKind, ChaCha8Rng, Dynamics, MountainCar, Space};

/// The absorbing mountain car without its outer time limit: Gymnasium's mountain car inside,
/// state `[position, velocity]`.
#[derive(Debug, Clone, Default)]
pub struct SealsMountainCar {
    /// Gymnasium's mountain car; its `state` is this environment's state.
    pub inner: MountainCar,
    /// Steps the inner environment has taken since the reset (its own `TimeLimit`'s count).
    pub inner_steps: usize,
    /// The observation repeated once absorbed (seals' `absorb_obs_this_episode`).
    pub absorbed: Option<[f64; 2]>,
}

impl Dynamics for SealsMountainCar {
    const ID: &'static str = "seals/MountainCar-v0";
    const ACTIONS: ActionKind = MountainCar::ACTIONS;
    const MAX_EPISODE_STEPS: usize = 200;
    const OBS_DIM: usize = 2;
    const STATE_DIM: usize = 2;

    fn observation_space() -> Space {
        MountainCar::observation_space()
    }

    fn action_space() -> Space {
        MountainCar::action_space()
    }

    fn reset(&mut self, rng: &mut ChaCha8Rng) {
        self.inner.reset(rng);
        self.inner_steps = 0;
        self.absorbed = None;
    }

    fn step(&mut self, action: Action<'_>) -> (f64, bool) {
        if self.absorbed.is_some() {
            return (0.0, false);
        }
        let (reward, terminated) = self.inner.step(action);
        self.inner_steps += 1;
        // The inner `TimeLimit` truncates at MountainCar-v0's limit: that absorbs too.
        if terminated || self.inner_steps >= MountainCar::MAX_EPISODE_STEPS {
            let mut obs = [0.0; 2];
            self.inner.observe(&mut obs);
            self.absorbed = Some(obs);
        }
        (reward, false)
    }

    fn terminal_obs(_obs: &[f64]) -> bool {
        false
    }

    fn observe(&self, obs: &mut [f64]) {
        // Once absorbed seals returns the stored observation, even if the state is set.
        match self.absorbed {
            Some(a) => obs.copy_from_slice(&a),
            None => self.inner.observe(obs),
        }
    }

    fn state(&self) -> Vec<f64> {
        self.inner.state()
    }

    fn set_state(&mut self, state: &[f64]) {
        // `env.unwrapped.state = x` reaches the inner env only: absorption and the inner
        // step count stay.
        self.inner.set_state(state);
    }

    /// The state, the inner step count, then whether absorbed (1 or 0) and the observation
    /// repeated.
    fn snapshot(&self) -> Vec<f64> {
        let mut s = self.inner.state();
        s.push(self.inner_steps as f64);
        let (flag, a) = self.absorbed.map_or((0.0, [0.0; 2]), |a| (1.0, a));
        s.extend([flag, a[0], a[1]]);
        s
    }

    fn restore(&mut self, snapshot: &[f64]) {
        self.inner.set_state(&snapshot[..2]);
        self.inner_steps = snapshot[2] as usize;
        self.absorbed = (snapshot[3] != 0.0).then_some([snapshot[4], snapshot[5]]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_goal_step_pays_minus_one_then_absorbs() {
        let mut env = SealsMountainCar::default();
        env.set_state(&[0.49, 0.05]);
        assert_eq!(env.step(Action::Discrete(2)), (-1.0, false));
        let mut first = [0.0; 2];
        env.observe(&mut first);
        assert!(first[0] >= 0.5);
        let state = env.state();
        for a in [0, 1, 2, 0] {
            assert_eq!(env.step(Action::Discrete(a)), (0.0, false));
            let mut o = [0.0; 2];
            env.observe(&mut o);
            assert_eq!(o, first);
            assert_eq!(env.state(), state);
        }
    }

    #[test]
    fn the_inner_time_limit_absorbs_too() {
        let mut env = SealsMountainCar::default();
        env.set_state(&[-0.5, 0.0]);
        for _ in 0..MountainCar::MAX_EPISODE_STEPS {
            assert_eq!(env.step(Action::Discrete(1)), (-1.0, false));
        }
        assert!(env.absorbed.is_some());
        assert_eq!(env.step(Action::Discrete(2)), (0.0, false));
        let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
        env.reset(&mut rng);
        assert_eq!((env.absorbed, env.inner_steps), (None, 0));
        assert_eq!(env.step(Action::Discrete(1)).0, -1.0);
    }
}
