//! The simulators against Gymnasium 1.4.0 itself: trajectories recorded by
//! `tools/make_gym_fixtures.py` from given states and action sequences (random ones, ones
//! far beyond the bounds, and controllers that reach the goal or the time limit).
//! Observations and rewards must agree to 1e-5, terminated / truncated exactly. The `seals/`
//! ids are checked the same way against `seals==0.2.1` (`tools/make_seals_fixtures.py`).

use std::fs::File;
use std::path::PathBuf;

use ndarray::{Array1, Array2, Ix0, Ix1, Ix2};
use ndarray_npy::NpzReader;

use irl_gym::{Action, CLASSIC_IDS, Space, make};

/// One recorded trajectory: the start state, the actions and what Gymnasium returned.
struct Case {
    state: Array1<f64>,
    actions: Acts,
    /// The observations, the start one first (one more row than actions taken).
    obs: Array2<f32>,
    rews: Array1<f64>,
    terminated: Array1<bool>,
    truncated: Array1<bool>,
    /// Whether the recording stopped at termination.
    stop: bool,
}

/// A case's actions, in the dtype they were recorded with.
enum Acts {
    Discrete(Array1<i64>),
    F32(Array2<f32>),
    F64(Array2<f64>),
}

fn fixture(id: &str) -> Vec<Case> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(format!("{id}.npz"));
    let mut z = NpzReader::new(File::open(&path).unwrap()).unwrap();
    let n: ndarray::Array0<i64> = z.by_name("ncases").unwrap();
    (0..n[()])
        .map(|k| {
            let key = |s: &str| format!("case{k}_{s}");
            let actions = if let Ok(a) = z.by_name::<ndarray::OwnedRepr<i64>, Ix1>(&key("actions"))
            {
                Acts::Discrete(a)
            } else if let Ok(a) = z.by_name::<ndarray::OwnedRepr<f32>, Ix2>(&key("actions")) {
                Acts::F32(a)
            } else {
                Acts::F64(z.by_name(&key("actions")).unwrap())
            };
            let stop: ndarray::Array<bool, Ix0> = z.by_name(&key("stop")).unwrap();
            Case {
                state: z.by_name(&key("state")).unwrap(),
                actions,
                obs: z.by_name(&key("obs")).unwrap(),
                rews: z.by_name(&key("rews")).unwrap(),
                terminated: z.by_name(&key("terminated")).unwrap(),
                truncated: z.by_name(&key("truncated")).unwrap(),
                stop: stop[()],
            }
        })
        .collect()
}

/// Replays every case of `id`; returns the largest |error| on observations and rewards.
fn replay(id: &str) -> (f64, f64) {
    let cases = fixture(id);
    assert!(cases.len() >= 4, "{id}");
    let (mut max_obs, mut max_rew) = (0.0f64, 0.0f64);
    let (mut saw_term, mut saw_trunc, mut saw_absorb) = (false, false, false);
    for (k, c) in cases.iter().enumerate() {
        let mut env = make(id).unwrap();
        env.set_state(c.state.as_slice().unwrap()).unwrap();
        let mut obs = vec![0.0; env.obs_dim()];
        env.observe(&mut obs);
        let cmp_obs = |obs: &[f64], t: usize, max: &mut f64| {
            for (j, &o) in obs.iter().enumerate() {
                let e = (o - f64::from(c.obs[[t, j]])).abs();
                assert!(
                    e <= 1e-5,
                    "{id} case {k} obs[{t}][{j}]: {o} vs {}",
                    c.obs[[t, j]]
                );
                *max = max.max(e);
            }
        };
        cmp_obs(&obs, 0, &mut max_obs);
        let steps = c.rews.len();
        for t in 0..steps {
            let action = match &c.actions {
                Acts::Discrete(a) => Action::Discrete(a[t]),
                Acts::F32(a) => Action::Continuous32(a.row(t).to_slice().unwrap()),
                Acts::F64(a) => Action::Continuous(a.row(t).to_slice().unwrap()),
            };
            let s = env.step(action, &mut obs).unwrap();
            cmp_obs(&obs, t + 1, &mut max_obs);
            let e = (s.reward - c.rews[t]).abs();
            assert!(
                e <= 1e-5,
                "{id} case {k} reward[{t}]: {} vs {}",
                s.reward,
                c.rews[t]
            );
            max_rew = max_rew.max(e);
            assert_eq!(
                s.terminated, c.terminated[t],
                "{id} case {k} terminated[{t}]"
            );
            assert_eq!(s.truncated, c.truncated[t], "{id} case {k} truncated[{t}]");
            saw_term |= s.terminated;
            saw_trunc |= s.truncated;
            // seals' mountain car pays 0 only once absorbed; before the time limit, only
            // after the goal
            saw_absorb |= s.reward == 0.0 && t + 1 < env.max_episode_steps();
        }
        if c.stop && steps > 0 {
            // the recording stopped at termination or ran out of actions
            let n_actions = match &c.actions {
                Acts::Discrete(a) => a.len(),
                Acts::F32(a) => a.nrows(),
                Acts::F64(a) => a.nrows(),
            };
            assert!(c.terminated[steps - 1] || steps == n_actions);
        }
    }
    // Every env's fixtures reach a time limit; all but those that never terminate (Pendulum,
    // seals') also a termination.
    assert!(saw_trunc, "{id}: no truncation exercised");
    let never_terminates = id == "Pendulum-v1" || id.starts_with("seals/");
    assert_eq!(saw_term, !never_terminates, "{id}: terminations");
    if id == "seals/MountainCar-v0" {
        assert!(saw_absorb, "{id}: no absorption after the goal exercised");
    }
    eprintln!("{id}: max |obs error| {max_obs:e}, max |reward error| {max_rew:e}");
    (max_obs, max_rew)
}

#[test]
fn cartpole_matches_gymnasium() {
    replay("CartPole-v1");
}

#[test]
fn acrobot_matches_gymnasium() {
    replay("Acrobot-v1");
}

#[test]
fn mountain_car_matches_gymnasium() {
    replay("MountainCar-v0");
}

#[test]
fn mountain_car_continuous_matches_gymnasium() {
    replay("MountainCarContinuous-v0");
}

#[test]
fn pendulum_matches_gymnasium() {
    replay("Pendulum-v1");
}

#[test]
fn seals_cartpole_matches_seals() {
    replay("seals/CartPole-v0");
}

#[test]
fn seals_mountain_car_matches_seals() {
    replay("seals/MountainCar-v0");
}

#[test]
fn every_env_has_fixtures() {
    for id in CLASSIC_IDS {
        assert!(!fixture(id).is_empty(), "{id}");
    }
}

/// Observation and action spaces and time limits as Gymnasium declares them.
#[test]
fn spaces_and_time_limits_match_gymnasium() {
    for id in CLASSIC_IDS {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("tests/fixtures")
            .join(format!("{id}.npz"));
        let mut z = NpzReader::new(File::open(&path).unwrap()).unwrap();
        let env = make(id).unwrap();
        let f64s = |a: Array1<f32>| a.iter().map(|&v| f64::from(v)).collect::<Vec<_>>();
        let low: Array1<f32> = z.by_name("obs_low").unwrap();
        let high: Array1<f32> = z.by_name("obs_high").unwrap();
        assert_eq!(
            env.observation_space(),
            Space::Box {
                low: f64s(low),
                high: f64s(high)
            },
            "{id}"
        );
        let want = if let Ok(n) = z.by_name::<ndarray::OwnedRepr<i64>, Ix0>("act_n") {
            Space::Discrete { n: n[()] as usize }
        } else {
            let low: Array1<f32> = z.by_name("act_low").unwrap();
            let high: Array1<f32> = z.by_name("act_high").unwrap();
            Space::Box {
                low: f64s(low),
                high: f64s(high),
            }
        };
        assert_eq!(env.action_space(), want, "{id}");
        let limit: ndarray::Array0<i64> = z.by_name("max_episode_steps").unwrap();
        assert_eq!(env.max_episode_steps() as i64, limit[()], "{id}");
    }
}
