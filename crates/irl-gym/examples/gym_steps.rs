//! Steps per second of `VecEnv` with random actions, printed as one JSON line; run by
//! `bench/gym_steps.py` next to Gymnasium's vector envs.
//! Usage: `gym_steps [ID] [N_ENVS] [SECONDS] [MIN_ENVS_PER_THREAD]` (defaults CartPole-v1,
//! 64, 2, the library's choice).

use std::time::Instant;

use irl_gym::{Actions, VecEnv};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let id = args.get(1).map_or("CartPole-v1", String::as_str);
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(64);
    let secs: f64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(2.0);
    let mut v = match VecEnv::new(id, n, 0) {
        Ok(v) => v,
        Err(e) => {
            eprintln!("gym_steps: {e}");
            std::process::exit(2);
        }
    };
    if let Some(m) = args.get(4).and_then(|s| s.parse().ok()) {
        v.set_min_envs_per_thread(m);
    }
    let mut buf = v.buffers();
    v.reset(&mut buf).expect("buffers from this VecEnv");
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let discrete = v.action_space().n();
    let mut ai = vec![0i64; n];
    let mut af = vec![0.0f64; n * v.act_dim()];
    let (mut calls, mut episodes) = (0u64, 0u64);
    let start = Instant::now();
    while start.elapsed().as_secs_f64() < secs {
        for _ in 0..10 {
            if let Some(k) = discrete {
                for a in &mut ai {
                    *a = rng.random_range(0..k as i64);
                }
                v.step(Actions::Discrete(&ai), &mut buf)
                    .expect("valid actions");
            } else {
                for a in &mut af {
                    *a = rng.random_range(-2.0..2.0);
                }
                v.step(Actions::Continuous(&af), &mut buf)
                    .expect("valid actions");
            }
            episodes += (0..n).filter(|&i| buf.done(i)).count() as u64;
        }
        calls += 10;
    }
    let t = start.elapsed().as_secs_f64();
    println!(
        "{{\"impl\": \"irl-gym VecEnv\", \"env\": \"{id}\", \"num_envs\": {n}, \"env_steps_per_s\": {:.1}, \"episodes\": {episodes}, \"seconds\": {t:.3}}}",
        (calls * n as u64) as f64 / t
    );
}
