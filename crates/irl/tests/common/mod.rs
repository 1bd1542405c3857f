//! Worlds, features and teachers shared by the learner tests.

#![allow(dead_code)] // each test file uses some of them

use std::sync::Mutex;

use ndarray::{Array1, Array2};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use irl::demos::{Teacher, Trajectories, sample, teacher_policy};
use irl::{Features, Mdp, NoProgress, Progress, Transitions};

/// Records warnings.
#[derive(Default)]
pub struct Warnings(pub Mutex<Vec<String>>);

impl Progress for Warnings {
    fn warn(&self, msg: &str) {
        self.0.lock().unwrap().push(msg.to_string());
    }
}

/// A random MDP: `branching` random successors per (s, a) with random probabilities
/// (`branching` = 1: deterministic), uniform initial distribution, reward U(0, 1).
pub fn random_mdp(n: usize, na: usize, branching: usize, horizon: usize, seed: u64) -> Mdp {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut rows = Vec::new();
    for _ in 0..n * na {
        let w: Vec<f64> = (0..branching).map(|_| rng.random::<f64>() + 0.1).collect();
        let z: f64 = w.iter().sum();
        rows.push(
            (0..branching)
                .map(|k| (rng.random_range(0..n) as u32, w[k] / z))
                .collect::<Vec<_>>(),
        );
    }
    let t = Transitions::from_rows(n, na, |s, a, out| out.extend(&rows[s * na + a])).unwrap();
    let mut m = Mdp::new(t, Array1::from_elem(n, 1.0 / n as f64)).unwrap();
    m.reward = Some((0..n).map(|_| rng.random::<f64>()).collect());
    m.horizon = Some(horizon);
    m
}

/// An n×n slip gridworld: 4 compass moves, the intended one w.p. 1 − slip, else a uniformly
/// random one of the four; off-grid moves stay. Start in the top-left corner.
pub fn slip_grid(n: usize, slip: f64, horizon: usize) -> Mdp {
    let moves: [(i64, i64); 4] = [(1, 0), (0, 1), (-1, 0), (0, -1)];
    let step = |s: usize, m: usize| {
        let (x, y) = ((s % n) as i64 + moves[m].0, (s / n) as i64 + moves[m].1);
        if x < 0 || y < 0 || x >= n as i64 || y >= n as i64 {
            s
        } else {
            (y as usize) * n + x as usize
        }
    };
    let t = Transitions::from_rows(n * n, 4, |s, a, out| {
        out.push((step(s, a) as u32, 1.0 - slip));
        for m in 0..4 {
            out.push((step(s, m) as u32, slip / 4.0));
        }
    })
    .unwrap();
    let mut init = Array1::zeros(n * n);
    init[0] = 1.0;
    let mut m = Mdp::new(t, init).unwrap();
    m.horizon = Some(horizon);
    m
}

pub fn with_random_features(mut m: Mdp, d: usize, seed: u64) -> Mdp {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let f = Array2::from_shape_fn((m.n_states(), d), |_| rng.random::<f64>());
    let theta: Array1<f64> = (0..d).map(|_| rng.random::<f64>() * 2.0 - 1.0).collect();
    m.reward = Some(f.dot(&theta));
    m.features = Features::Dense(f);
    m
}

/// `n` demonstrations from `teacher` for the MDP's own reward, over its horizon.
pub fn demos_from(m: &Mdp, teacher: &Teacher, n: usize, seed: u64) -> Trajectories {
    let r = m.reward.clone().unwrap();
    let pol = teacher_policy(m, &r, teacher).unwrap();
    let h = m.horizon.unwrap();
    sample(m, &pol, n, h, seed, Some(&r), true, &NoProgress).unwrap()
}

pub fn soft_demos(m: &Mdp, n: usize, seed: u64) -> Trajectories {
    demos_from(m, &Teacher::default(), n, seed)
}

pub fn hard_demos(m: &Mdp, n: usize, seed: u64) -> Trajectories {
    demos_from(m, &Teacher::Optimal, n, seed)
}
