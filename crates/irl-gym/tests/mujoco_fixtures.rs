//! The MuJoCo tasks against Gymnasium 1.4.0 with mujoco 3.17.0: steps recorded by
//! `tools/make_mujoco_fixtures.py` from set states (qpos, qvel) with random actions beyond
//! the bounds, in float32 and float64. Observations and rewards within 1e-8, `terminated`
//! identical, at every step (also after a termination).
#![cfg(feature = "mujoco")]

use std::fs::File;
use std::path::PathBuf;

use ndarray::{Array1, Array2, Ix2};
use ndarray_npy::NpzReader;
use rand::SeedableRng;

use irl_gym::{Action, ChaCha8Rng, MUJOCO_IDS, Space, make};

enum Acts {
    F32(Array2<f32>),
    F64(Array2<f64>),
}

#[test]
fn steps_equal_gymnasiums() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/mujoco");
    for id in MUJOCO_IDS {
        let ends = compare(&dir, id);
        if matches!(
            id,
            "Hopper-v5"
                | "Walker2d-v5"
                | "Ant-v5"
                | "Humanoid-v5"
                | "InvertedPendulum-v5"
                | "InvertedDoublePendulum-v5"
        ) {
            assert!(ends > 0, "{id}: the fixtures should include terminations");
        }
    }
}

/// Fresh cases on every run: the fixture script, with a seed from the clock, run by
/// `IRL_MUJOCO_PYTHON` (or `python3`), which must have Gymnasium 1.4.0 and mujoco 3.17.0.
#[test]
fn fresh_cases_equal_gymnasiums() {
    let seed = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64
        % 1_000_000_007;
    let dir = tempfile::tempdir().unwrap();
    let python = std::env::var("IRL_MUJOCO_PYTHON").unwrap_or_else(|_| "python3".into());
    let script =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tools/make_mujoco_fixtures.py");
    let out = std::process::Command::new(&python)
        .arg(&script)
        .args([
            "--cases",
            "3",
            "--steps",
            "40",
            "--seed",
            &seed.to_string(),
            "--out",
        ])
        .arg(dir.path())
        .current_dir(dir.path()) // where MuJoCo's Python side writes its MUJOCO_LOG.TXT
        .output()
        .unwrap_or_else(|e| panic!("running {python}: {e}"));
    assert!(
        out.status.success(),
        "{python} {} (needs Gymnasium 1.4.0 and mujoco 3.17.0): {}",
        script.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("fresh cases, seed {seed}");
    for id in MUJOCO_IDS {
        compare(dir.path(), id);
    }
}

/// Step every case of `dir/<id>.npz` and compare; returns the number of terminations.
fn compare(dir: &std::path::Path, id: &str) -> usize {
    let path = dir.join(format!("{id}.npz"));
    let mut z = NpzReader::new(File::open(&path).unwrap()).unwrap();
    let n: ndarray::Array0<i64> = z.by_name("ncases").unwrap();
    let mut env = make(id).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let (mut worst_obs, mut worst_rew, mut ends) = (0.0f64, 0.0f64, 0);
    for k in 0..n[()] {
        let key = |s: &str| format!("case{k}_{s}");
        let state: Array1<f64> = z.by_name(&key("state")).unwrap();
        let acts = match z.by_name::<ndarray::OwnedRepr<f32>, Ix2>(&key("actions")) {
            Ok(a) => Acts::F32(a),
            Err(_) => Acts::F64(z.by_name(&key("actions")).unwrap()),
        };
        let obs: Array2<f64> = z.by_name(&key("obs")).unwrap();
        let rews: Array1<f64> = z.by_name(&key("rews")).unwrap();
        let terms: Array1<bool> = z.by_name(&key("terminated")).unwrap();
        // As the script does: a reset (any noise), then the set state.
        let mut o = vec![0.0; env.obs_dim()];
        env.reset(&mut rng, &mut o);
        env.set_state(state.as_slice().unwrap()).unwrap();
        assert_eq!(env.state(), state.to_vec(), "{id} case {k}: state");
        env.observe(&mut o);
        let diff = |o: &[f64], t: usize| {
            o.iter()
                .zip(obs.row(t))
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        };
        worst_obs = worst_obs.max(diff(&o, 0));
        for t in 0..rews.len() {
            let step = match &acts {
                Acts::F32(a) => {
                    env.step(Action::Continuous32(a.row(t).as_slice().unwrap()), &mut o)
                }
                Acts::F64(a) => env.step(Action::Continuous(a.row(t).as_slice().unwrap()), &mut o),
            }
            .unwrap();
            worst_obs = worst_obs.max(diff(&o, t + 1));
            worst_rew = worst_rew.max((step.reward - rews[t]).abs());
            assert_eq!(
                step.terminated, terms[t],
                "{id} case {k} step {t}: terminated"
            );
            assert!(!step.truncated);
            // Where the observation shows every health condition, it agrees.
            if id != "Hopper-v5" {
                assert_eq!(env.terminates_at(&o), terms[t], "{id} case {k} step {t}");
            }
            ends += usize::from(terms[t]);
        }
    }
    eprintln!("{id}: max |obs diff| {worst_obs:.1e}, max |reward diff| {worst_rew:.1e}");
    assert!(
        worst_obs <= 1e-8 && worst_rew <= 1e-8,
        "{id}: {worst_obs} {worst_rew}"
    );
    ends
}

/// Spaces and sizes as Gymnasium declares them (float64 observations, unbounded; actions
/// in the model's control range), and the time limit.
#[test]
fn spaces_are_gymnasiums() {
    // (observation, action, state) sizes, the control range's bound, the time limit.
    let dims = [
        (11, 3, 12, 1.0, 1000),
        (17, 6, 18, 1.0, 1000),
        (17, 6, 18, 1.0, 1000),
        (8, 2, 10, 1.0, 1000),
        (105, 8, 29, 1.0, 1000),
        (348, 17, 47, f64::from(0.4f32), 1000),
        (4, 1, 4, 3.0, 1000),
        (9, 1, 6, 1.0, 1000),
        (10, 2, 8, 1.0, 50),
    ];
    assert_eq!(dims.len(), MUJOCO_IDS.len());
    for (id, (od, ad, sd, bound, limit)) in MUJOCO_IDS.iter().zip(dims) {
        let env = make(id).unwrap();
        assert_eq!(
            (env.obs_dim(), env.action_space().dim(), env.state_dim()),
            (od, ad, sd),
            "{id}"
        );
        assert_eq!(env.max_episode_steps(), limit, "{id}");
        match env.observation_space() {
            Space::Box { low, high } => {
                assert!(low.iter().all(|v| *v == f64::NEG_INFINITY));
                assert!(high.iter().all(|v| *v == f64::INFINITY));
            }
            s => panic!("{id}: {s:?}"),
        }
        assert_eq!(
            env.action_space(),
            Space::Box {
                low: vec![-bound; ad],
                high: vec![bound; ad]
            },
            "{id}"
        );
    }
}

/// Reset noise as Gymnasium draws it: qpos uniform around the initial state (±0.005 for
/// Hopper and Walker2d, ±0.01 for Humanoid and InvertedPendulum, ±0.1 for the others); qvel
/// uniform of the same scale for Hopper, Walker2d, Swimmer, Humanoid and InvertedPendulum, and `0.1 · N(0, 1)` for
/// HalfCheetah, Ant and InvertedDoublePendulum. Reacher's reset has a test of its own.
#[test]
fn reset_noise_is_gymnasiums() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for (id, scale, normal) in [
        ("Hopper-v5", 0.005, false),
        ("HalfCheetah-v5", 0.1, true),
        ("Walker2d-v5", 0.005, false),
        ("Swimmer-v5", 0.1, false),
        ("Ant-v5", 0.1, true),
        ("Humanoid-v5", 0.01, false),
        ("InvertedPendulum-v5", 0.01, false),
        ("InvertedDoublePendulum-v5", 0.1, true),
    ] {
        let mut env = make(id).unwrap();
        let mut o = vec![0.0; env.obs_dim()];
        let n = 2000;
        let sd = env.state_dim();
        let (mut sum, mut sq) = (vec![0.0; sd], vec![0.0; sd]);
        let mut init = vec![0.0; sd];
        for _ in 0..n {
            env.reset(&mut rng, &mut o);
            for (j, x) in env.state().into_iter().enumerate() {
                sum[j] += x;
                sq[j] += x * x;
            }
        }
        // Gymnasium's initial states: upright at 1.25 (Hopper, Walker2d), the ant's torso
        // at 0.75 with the identity quaternion, zero elsewhere.
        match id {
            "Hopper-v5" | "Walker2d-v5" => init[1] = 1.25,
            "Ant-v5" => {
                init[2] = 0.75;
                init[3] = 1.0;
            }
            "Humanoid-v5" => {
                init[2] = 1.4;
                init[3] = 1.0;
            }
            _ => {}
        }
        let nq = match id {
            "Hopper-v5" => 6,
            "Ant-v5" => 15,
            "Swimmer-v5" => 5,
            "Humanoid-v5" => 24,
            "InvertedPendulum-v5" => 2,
            "InvertedDoublePendulum-v5" => 3,
            _ => 9,
        };
        for j in 0..sd {
            let mean = sum[j] / n as f64 - init[j];
            let var = sq[j] / n as f64 - (sum[j] / n as f64).powi(2);
            let want = if j >= nq && normal {
                scale * scale
            } else {
                scale * scale / 3.0
            };
            assert!(
                mean.abs() < 5.0 * (want / n as f64).sqrt(),
                "{id} {j}: mean {mean}"
            );
            assert!(
                (var - want).abs() < 0.12 * want,
                "{id} {j}: var {var} vs {want}"
            );
        }
    }
}

/// Reacher's reset as Gymnasium's: joint angles uniform ±0.1, the target uniform in the disc
/// of radius 0.2, joint velocities uniform ±0.005, the target's velocity 0.
#[test]
fn reacher_reset_is_gymnasiums() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut env = make("Reacher-v5").unwrap();
    let mut o = vec![0.0; env.obs_dim()];
    let n = 4000;
    let (mut sum, mut sq) = ([0.0; 8], [0.0; 8]);
    for _ in 0..n {
        env.reset(&mut rng, &mut o);
        let s = env.state();
        assert!(s[2].hypot(s[3]) < 0.2, "target outside the disc: {s:?}");
        assert_eq!((s[6], s[7]), (0.0, 0.0), "the target moves");
        for j in 0..8 {
            sum[j] += s[j];
            sq[j] += s[j] * s[j];
        }
    }
    // Variances: uniform ±a is a²/3; a uniform point of the disc of radius r has r²/4 per axis.
    let want = [
        0.01 / 3.0,
        0.01 / 3.0,
        0.01,
        0.01,
        0.005f64.powi(2) / 3.0,
        0.005f64.powi(2) / 3.0,
    ];
    for (j, &w) in want.iter().enumerate() {
        let mean = sum[j] / n as f64;
        let var = sq[j] / n as f64 - mean * mean;
        assert!(mean.abs() < 5.0 * (w / n as f64).sqrt(), "{j}: mean {mean}");
        assert!((var - w).abs() < 0.12 * w, "{j}: var {var} vs {w}");
    }
}
