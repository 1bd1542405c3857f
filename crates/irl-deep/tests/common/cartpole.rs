//! Demonstrations of a hand-written CartPole-v1 controller, for the imitation tests.

#![allow(dead_code)]

use irl::demos::{Actions, Observations, Trajectories};
use irl_gym::{Action, make};
use ndarray::Array2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A linear controller that balances the pole for the whole episode.
pub fn controller(o: &[f64]) -> usize {
    usize::from(0.1 * o[0] + 0.5 * o[1] + 10.0 * o[2] + 2.0 * o[3] > 0.0)
}

/// `n` episodes of `act` from resets of stream `seed`, each cut after `cut` steps, with their
/// rewards. `terminal` flags the true terminations only, or with `flag_every_end` every end
/// (as imitation's files do).
pub fn demos(
    n: usize,
    seed: u64,
    cut: usize,
    flag_every_end: bool,
    act: impl Fn(&[f64]) -> usize,
) -> Trajectories {
    let mut env = make("CartPole-v1").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut obs, mut acts, mut lengths, mut terminal, mut rews) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut o = vec![0.0; 4];
    for _ in 0..n {
        env.reset(&mut rng, &mut o);
        obs.extend_from_slice(&o);
        let mut t = 0;
        loop {
            let a = act(&o);
            let s = env.step(Action::Discrete(a as i64), &mut o).unwrap();
            obs.extend_from_slice(&o);
            acts.push(a);
            rews.push(s.reward);
            t += 1;
            if s.terminated || s.truncated || t == cut {
                terminal.push(flag_every_end || s.terminated);
                break;
            }
        }
        lengths.push(t);
    }
    let rows = obs.len() / 4;
    Trajectories::new(
        Observations::Vectors(Array2::from_shape_vec((rows, 4), obs).unwrap()),
        Actions::Discrete(acts),
        &lengths,
        terminal,
        Some(rews),
    )
    .unwrap()
}

/// The controller's whole episodes, `terminal` on true terminations.
pub fn scripted_demos(n: usize, seed: u64) -> Trajectories {
    demos(n, seed, usize::MAX, false, controller)
}
