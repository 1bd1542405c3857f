//! `irl train`, `irl evaluate`, `irl rollout` end to end: files, JSON, demonstrations layout,
//! reproducibility and bad input (exit 2, one line, nothing written).

use std::path::Path;
use std::process::{Command, Output};

use irl::io::NpzIn;
use ndarray::{Ix1, Ix2};

fn irl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_irl"))
        .args(args)
        .output()
        .expect("run irl")
}

fn ok(args: &[&str]) -> String {
    let o = irl(args);
    assert!(
        o.status.success(),
        "irl {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

fn bad(args: &[&str], needle: &str) {
    let o = irl(args);
    assert_eq!(
        o.status.code(),
        Some(2),
        "irl {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    assert!(err.contains(needle), "{err} should mention {needle}");
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn train_evaluate_rollout_cartpole() {
    let dir = tempfile::tempdir().unwrap();
    let pol = dir.path().join("p.safetensors");
    let line = ok(&[
        "train",
        "ppo",
        "--env",
        "CartPole-v1",
        "--steps",
        "4096",
        "--seed",
        "3",
        "--out",
        s(&pol),
        "--set",
        "n_epochs=4",
    ]);
    let v: serde_json::Value = serde_json::from_str(line.trim()).unwrap();
    assert_eq!(v["algo"], "ppo");
    assert!(v["steps"].as_u64().unwrap() >= 4096);
    // same seed, same file bytes
    let pol2 = dir.path().join("p2.safetensors");
    ok(&[
        "train",
        "ppo",
        "--env",
        "CartPole-v1",
        "--steps",
        "4096",
        "--seed",
        "3",
        "--out",
        s(&pol2),
        "--set",
        "n_epochs=4",
    ]);
    let (a, b) = (std::fs::read(&pol).unwrap(), std::fs::read(&pol2).unwrap());
    assert!(a == b, "same seed, different policy files");

    let e = ok(&[
        "evaluate",
        "--env",
        "CartPole-v1",
        "--policy",
        s(&pol),
        "--episodes",
        "5",
        "--seed",
        "0",
    ]);
    let e: serde_json::Value = serde_json::from_str(e.trim()).unwrap();
    let returns: Vec<f64> = e["returns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(returns.len(), 5);
    let mean = returns.iter().sum::<f64>() / 5.0;
    assert!((e["mean_return"].as_f64().unwrap() - mean).abs() < 1e-9);
    assert!(e["std_return"].as_f64().unwrap() >= 0.0);
    assert!((1.0..=500.0).contains(&mean));

    let demos = dir.path().join("d.npz");
    let r = ok(&[
        "rollout",
        "--env",
        "CartPole-v1",
        "--policy",
        s(&pol),
        "--episodes",
        "4",
        "--seed",
        "1",
        "--out",
        s(&demos),
    ]);
    let r: serde_json::Value = serde_json::from_str(r.trim()).unwrap();
    let mut f = NpzIn::open(&demos).unwrap();
    let obs = f.f64_array::<Ix2>("obs").unwrap();
    let acts = f.i64_array::<Ix1>("acts").unwrap();
    let idx = f.i64_array::<Ix1>("indices").unwrap();
    let term = f.bool_array::<Ix1>("terminal").unwrap();
    let rews = f.f64_array::<Ix1>("rews").unwrap();
    assert!(f.has("infos"));
    let n = r["transitions"].as_u64().unwrap() as usize;
    assert_eq!(acts.len(), n);
    assert_eq!(obs.dim(), (n + 4, 4));
    assert_eq!(idx.len(), 3);
    assert_eq!(term.len(), 4);
    assert_eq!(rews.len(), n);
    assert!(acts.iter().all(|&a| a == 0 || a == 1));
    // CartPole pays 1 per step; an episode that did not reach 500 steps terminated
    assert!(rews.iter().all(|&x| x == 1.0));
    let mut start = 0;
    for (k, &end) in idx.iter().chain(std::iter::once(&(n as i64))).enumerate() {
        let len = (end - start) as usize;
        assert_eq!(term[k], len < 500, "trajectory {k} of {len} steps");
        start = end;
    }
}

#[test]
fn trpo_pendulum_continuous_rollout() {
    let dir = tempfile::tempdir().unwrap();
    let pol = dir.path().join("p.safetensors");
    ok(&[
        "train",
        "trpo",
        "--env",
        "Pendulum-v1",
        "--steps",
        "2048",
        "--seed",
        "0",
        "--out",
        s(&pol),
    ]);
    let demos = dir.path().join("d.npz");
    ok(&[
        "rollout",
        "--policy",
        s(&pol),
        "--episodes",
        "2",
        "--seed",
        "0",
        "--out",
        s(&demos),
    ]);
    let mut f = NpzIn::open(&demos).unwrap();
    let acts = f.f64_array::<Ix2>("acts").unwrap();
    assert_eq!(acts.dim(), (400, 1));
    assert!(acts.iter().all(|a| (-2.0..=2.0).contains(a)));
    let term = f.bool_array::<Ix1>("terminal").unwrap();
    assert!(term.iter().all(|t| !t), "Pendulum only truncates");
    let e = ok(&["evaluate", "--policy", s(&pol), "--episodes", "3"]);
    assert!(e.contains("\"mean_return\""));
}

#[test]
fn bad_input_is_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.safetensors");
    bad(
        &[
            "train",
            "ppo",
            "--env",
            "Nope-v0",
            "--steps",
            "10",
            "--out",
            s(&out),
        ],
        "Nope-v0",
    );
    bad(
        &[
            "train",
            "ppo",
            "--env",
            "CartPole-v1",
            "--set",
            "not_a_key=1",
            "--out",
            s(&out),
        ],
        "not_a_key",
    );
    bad(
        &[
            "train",
            "ppo",
            "--env",
            "CartPole-v1",
            "--set",
            "gamma=2.0",
            "--out",
            s(&out),
        ],
        "gamma",
    );
    bad(
        &[
            "train",
            "trpo",
            "--env",
            "CartPole-v1",
            "--set",
            "max_kl",
            "--out",
            s(&out),
        ],
        "KEY=VALUE",
    );
    let cfg = dir.path().join("c.toml");
    std::fs::write(&cfg, "n_envs = \"four\"\n").unwrap();
    bad(
        &[
            "train",
            "ppo",
            "--env",
            "CartPole-v1",
            "--config",
            s(&cfg),
            "--out",
            s(&out),
        ],
        "n_envs",
    );
    assert!(!out.exists());
    let missing = dir.path().join("missing.safetensors");
    bad(
        &["evaluate", "--env", "CartPole-v1", "--policy", s(&missing)],
        "missing.safetensors",
    );
    let junk = dir.path().join("junk.safetensors");
    std::fs::write(&junk, b"not a policy").unwrap();
    bad(
        &[
            "rollout",
            "--env",
            "CartPole-v1",
            "--policy",
            s(&junk),
            "--out",
            s(&dir.path().join("d.npz")),
        ],
        "junk",
    );
    assert!(!dir.path().join("d.npz").exists());
    // a CartPole policy on Pendulum: the shapes do not fit
    let pol = dir.path().join("cp.safetensors");
    ok(&[
        "train",
        "ppo",
        "--env",
        "CartPole-v1",
        "--steps",
        "256",
        "--out",
        s(&pol),
    ]);
    bad(
        &[
            "--quiet",
            "evaluate",
            "--env",
            "Pendulum-v1",
            "--policy",
            s(&pol),
        ],
        "observations",
    );
}

#[test]
fn show_config_merges_file_and_flags() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("c.toml");
    std::fs::write(&cfg, "[trpo]\nmax_kl = 0.02\nn_envs = 4\n").unwrap();
    let t = ok(&[
        "train",
        "trpo",
        "--env",
        "Acrobot-v1",
        "--config",
        s(&cfg),
        "--set",
        "n_envs=8",
        "--show-config",
    ]);
    let v: toml::Table = toml::from_str(&t).unwrap();
    assert_eq!(v["max_kl"].as_float(), Some(0.02));
    assert_eq!(v["n_envs"].as_integer(), Some(8));
    assert_eq!(v["norm_obs"].as_bool(), Some(true)); // Acrobot's default kept
}

/// The result line says what the written file does: the log's last evaluation and the file's
/// own (read back, the same episodes) are one number; with `keep_best` the file is the
/// best-evaluated policy, and `irl evaluate` on the evaluation seed gives its return again.
#[test]
fn the_result_line_evaluates_the_written_file() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, extra: &[&str]| -> serde_json::Value {
        let pol = dir.path().join(name);
        let mut a = vec![
            "train",
            "ppo",
            "--env",
            "CartPole-v1",
            "--steps",
            "20000",
            "--seed",
            "1",
            "--out",
            s(&pol),
            "--quiet",
            "--set",
            "evaluations=5",
        ];
        a.extend_from_slice(extra);
        serde_json::from_str(ok(&a).trim()).unwrap()
    };
    let last = run("last.safetensors", &[]);
    assert_eq!(last["saved_eval_mean_return"], last["eval_mean_return"]);
    assert_eq!(last["saved_eval_std_return"], last["eval_std_return"]);
    assert!(last.get("best_eval_steps").is_none());
    let best = run("best.safetensors", &["--set", "keep_best=true"]);
    let b = best["best_eval_mean_return"].as_f64().unwrap();
    assert_eq!(best["saved_eval_mean_return"].as_f64().unwrap(), b);
    assert!(b >= last["eval_mean_return"].as_f64().unwrap());
    // Evaluation episodes are seeded `seed ^ 0xe7a1000000000000`: `irl evaluate` reproduces.
    let seed = (1u64 ^ 0xe7a1_0000_0000_0000).to_string();
    let pol = dir.path().join("best.safetensors");
    let e: serde_json::Value = serde_json::from_str(
        ok(&[
            "evaluate",
            "--policy",
            s(&pol),
            "--episodes",
            "10",
            "--seed",
            &seed,
        ])
        .trim(),
    )
    .unwrap();
    assert_eq!(e["mean_return"].as_f64().unwrap(), b);
    // Evaluations change no training output: the same policy tensors without them.
    let none = run("none.safetensors", &["--set", "evaluations=0"]);
    assert!(none.get("eval_mean_return").is_none());
    let tensors = |p: &str| {
        irl_deep::policy::Policy::load(&dir.path().join(p))
            .unwrap()
            .0
            .params()
    };
    assert_eq!(tensors("none.safetensors"), tensors("last.safetensors"));
}
