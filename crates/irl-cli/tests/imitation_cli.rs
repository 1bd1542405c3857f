//! `irl learn bc|gail|airl` end to end: policy files that `irl evaluate` runs, reproducible
//! bytes, and bad demonstrations refused with exit 2 and one line (nothing written).

use std::path::Path;
use std::process::{Command, Output};

use irl::demos::{Actions, Observations, Trajectories};
use irl_gym::{Action, make};
use ndarray::Array2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn irl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_irl"))
        .args(args)
        .output()
        .expect("run irl")
}

fn ok(args: &[&str]) -> serde_json::Value {
    let o = irl(args);
    assert!(
        o.status.success(),
        "irl {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("one JSON line")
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

/// `n` episodes of a balancing linear rule on CartPole-v1, written as imitation's npz.
fn write_cartpole_demos(path: &Path, n: usize) {
    let mut env = make("CartPole-v1").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let (mut obs, mut acts, mut lengths, mut terminal, mut rews) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut o = vec![0.0; 4];
    for _ in 0..n {
        env.reset(&mut rng, &mut o);
        obs.extend_from_slice(&o);
        let mut t = 0;
        loop {
            let a = usize::from(0.1 * o[0] + 0.5 * o[1] + 10.0 * o[2] + 2.0 * o[3] > 0.0);
            let st = env.step(Action::Discrete(a as i64), &mut o).unwrap();
            obs.extend_from_slice(&o);
            acts.push(a);
            rews.push(st.reward);
            t += 1;
            if st.terminated || st.truncated {
                terminal.push(st.terminated);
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
    .write(path)
    .unwrap();
}

#[test]
fn bc_from_ten_trajectories_plays_cartpole() {
    let dir = tempfile::tempdir().unwrap();
    let demos = dir.path().join("d.npz");
    write_cartpole_demos(&demos, 10);
    let pol = dir.path().join("bc.safetensors");
    let line = ok(&[
        "learn",
        "bc",
        "--env",
        "CartPole-v1",
        "--demos",
        s(&demos),
        "--epochs",
        "10",
        "--seed",
        "0",
        "--out",
        s(&pol),
        "--quiet",
    ]);
    assert_eq!(line["algo"], "bc");
    assert_eq!(line["demo_transitions"], 5000);
    assert_eq!(line["demo_mean_return"], 500.0);
    assert!(line["final_neglogp"].as_f64().unwrap() < 0.25, "{line}");
    let ev = ok(&[
        "evaluate",
        "--env",
        "CartPole-v1",
        "--policy",
        s(&pol),
        "--episodes",
        "20",
        "--seed",
        "5",
    ]);
    assert!(ev["mean_return"].as_f64().unwrap() >= 475.0, "{ev}");
    // Same seed, same bytes; another seed, other bytes.
    let again = dir.path().join("bc2.safetensors");
    ok(&[
        "learn",
        "bc",
        "--env",
        "CartPole-v1",
        "--demos",
        s(&demos),
        "--epochs",
        "10",
        "--seed",
        "0",
        "--out",
        s(&again),
        "--quiet",
    ]);
    assert_eq!(std::fs::read(&pol).unwrap(), std::fs::read(&again).unwrap());
    let other = dir.path().join("bc3.safetensors");
    ok(&[
        "learn",
        "bc",
        "--env",
        "CartPole-v1",
        "--demos",
        s(&demos),
        "--epochs",
        "10",
        "--seed",
        "1",
        "--out",
        s(&other),
        "--quiet",
    ]);
    assert_ne!(std::fs::read(&pol).unwrap(), std::fs::read(&other).unwrap());
}

#[test]
fn gail_and_airl_write_reproducible_policy_files() {
    let dir = tempfile::tempdir().unwrap();
    let demos = dir.path().join("d.npz");
    write_cartpole_demos(&demos, 2);
    for (algo, generator) in [("gail", "trpo"), ("gail", "ppo"), ("airl", "trpo")] {
        let a = dir.path().join(format!("{algo}-{generator}-a.safetensors"));
        let b = dir.path().join(format!("{algo}-{generator}-b.safetensors"));
        for p in [&a, &b] {
            let line = ok(&[
                "learn",
                algo,
                "--env",
                "CartPole-v1",
                "--demos",
                s(&demos),
                "--steps",
                "2048",
                "--seed",
                "4",
                "--generator",
                generator,
                "--out",
                s(p),
                "--quiet",
            ]);
            assert_eq!(line["algo"], algo);
            assert!(line["steps"].as_u64().unwrap() >= 2048);
            assert!(line["disc_loss"].as_f64().unwrap().is_finite(), "{line}");
        }
        assert_eq!(
            std::fs::read(&a).unwrap(),
            std::fs::read(&b).unwrap(),
            "{algo} with {generator}"
        );
        let ev = ok(&[
            "evaluate",
            "--env",
            "CartPole-v1",
            "--policy",
            s(&a),
            "--episodes",
            "3",
        ]);
        assert!(ev["mean_return"].as_f64().unwrap() >= 1.0);
    }
}

#[test]
fn bad_demonstrations_and_flags_exit_2_without_output() {
    let dir = tempfile::tempdir().unwrap();
    let demos = dir.path().join("d.npz");
    write_cartpole_demos(&demos, 1);
    let out = dir.path().join("p.safetensors");
    let o = s(&out);
    let d = s(&demos);
    // CartPole demonstrations (4-wide) for Pendulum (3-wide).
    bad(
        &[
            "learn",
            "gail",
            "--env",
            "Pendulum-v1",
            "--demos",
            d,
            "--steps",
            "100",
            "--out",
            o,
        ],
        "`obs`",
    );
    bad(
        &[
            "learn",
            "bc",
            "--env",
            "Acrobot-v1",
            "--demos",
            d,
            "--out",
            o,
        ],
        "width 6",
    );
    // Actions out of range: MountainCar has 3 actions, fine; a 2-action file with action 5.
    let wrong = dir.path().join("w.npz");
    Trajectories::new(
        Observations::Vectors(Array2::zeros((3, 4))),
        Actions::Discrete(vec![1, 5]),
        &[2],
        vec![false],
        None,
    )
    .unwrap()
    .write(&wrong)
    .unwrap();
    bad(
        &[
            "learn",
            "bc",
            "--env",
            "CartPole-v1",
            "--demos",
            s(&wrong),
            "--out",
            o,
        ],
        "index 1",
    );
    bad(
        &[
            "learn", "airl", "--env", "Nope-v0", "--demos", d, "--out", o,
        ],
        "unknown environment",
    );
    bad(
        &[
            "learn",
            "gail",
            "--env",
            "CartPole-v1",
            "--demos",
            d,
            "--steps",
            "0",
            "--out",
            o,
        ],
        "--steps",
    );
    bad(
        &[
            "learn",
            "bc",
            "--env",
            "CartPole-v1",
            "--demos",
            d,
            "--epochs",
            "0",
            "--out",
            o,
        ],
        "`epochs` must be at least 1",
    );
    bad(
        &[
            "learn",
            "bc",
            "--env",
            "CartPole-v1",
            "--demos",
            d,
            "--hidden",
            "32,x",
            "--out",
            o,
        ],
        "--hidden",
    );
    for (algo, flag, needle) in [
        ("gail", "--grad-penalty=-1", "`grad_penalty` must be ≥ 0"),
        ("airl", "--grad-penalty=nan", "`grad_penalty` must be ≥ 0"),
        (
            "airl",
            "--entropy-weight=-0.5",
            "`entropy_weight` must be ≥ 0",
        ),
    ] {
        bad(
            &[
                "learn",
                algo,
                "--env",
                "CartPole-v1",
                "--demos",
                d,
                flag,
                "--out",
                o,
            ],
            needle,
        );
    }
    let missing = dir.path().join("missing.npz");
    let o2 = irl(&[
        "learn",
        "bc",
        "--env",
        "CartPole-v1",
        "--demos",
        s(&missing),
        "--out",
        o,
    ]);
    assert_eq!(o2.status.code(), Some(2));
    assert!(!out.exists(), "nothing written on bad input");
}

/// `--reward-out` writes the learned reward; `irl train --reward` trains on it (or on a
/// constant), reproducibly; a reward of another task, a bad constant and bc's missing reward
/// are refused with exit 2, one line, nothing written.
#[test]
fn learned_rewards_are_files_that_train_again() {
    let dir = tempfile::tempdir().unwrap();
    let demos = dir.path().join("d.npz");
    write_cartpole_demos(&demos, 2);
    let d = s(&demos);
    for algo in ["gail", "airl"] {
        let pol = dir.path().join(format!("{algo}.safetensors"));
        let rew = dir.path().join(format!("{algo}-reward.safetensors"));
        let line = ok(&[
            "learn",
            algo,
            "--env",
            "CartPole-v1",
            "--demos",
            d,
            "--steps",
            "2048",
            "--seed",
            "1",
            "--out",
            s(&pol),
            "--reward-out",
            s(&rew),
            "--quiet",
        ]);
        assert_eq!(line["reward_out"], s(&rew));
        let mut runs = Vec::new();
        for k in 0..2 {
            let out = dir.path().join(format!("{algo}-re{k}.safetensors"));
            let line = ok(&[
                "train",
                "ppo",
                "--env",
                "CartPole-v1",
                "--reward",
                s(&rew),
                "--steps",
                "1024",
                "--seed",
                "2",
                "--out",
                s(&out),
                "--quiet",
            ]);
            assert_eq!(line["reward"], s(&rew));
            runs.push(std::fs::read(&out).unwrap());
        }
        assert_eq!(runs[0], runs[1], "{algo}: same seed, same bytes");
        let out = dir.path().join("other.safetensors");
        bad(
            &[
                "train",
                "ppo",
                "--env",
                "Acrobot-v1",
                "--reward",
                s(&rew),
                "--steps",
                "1024",
                "--out",
                s(&out),
            ],
            "does not fit Acrobot-v1",
        );
        assert!(!out.exists());
    }
    let out = dir.path().join("c.safetensors");
    for spec in ["constant:abc", "constant:inf", "nonexistent.safetensors"] {
        let o = irl(&[
            "train",
            "ppo",
            "--env",
            "CartPole-v1",
            "--reward",
            spec,
            "--steps",
            "1024",
            "--out",
            s(&out),
        ]);
        assert_eq!(o.status.code(), Some(2), "{spec}");
        assert_eq!(String::from_utf8_lossy(&o.stderr).trim().lines().count(), 1);
        assert!(!out.exists());
    }
    // A policy file is not a reward file.
    let pol = dir.path().join("gail.safetensors");
    bad(
        &[
            "train",
            "ppo",
            "--env",
            "CartPole-v1",
            "--reward",
            s(&pol),
            "--steps",
            "1024",
            "--out",
            s(&out),
        ],
        "expected `irl-reward/1`",
    );
    ok(&[
        "train",
        "ppo",
        "--env",
        "CartPole-v1",
        "--reward",
        "constant:-1",
        "--steps",
        "1024",
        "--out",
        s(&out),
        "--quiet",
    ]);
    bad(
        &[
            "learn",
            "bc",
            "--env",
            "CartPole-v1",
            "--demos",
            d,
            "--out",
            s(&pol),
            "--reward-out",
            s(&out),
        ],
        "--reward-out",
    );
    bad(
        &[
            "learn",
            "gail",
            "--env",
            "CartPole-v1",
            "--demos",
            d,
            "--reward-form",
            "sqrt",
            "--out",
            s(&pol),
        ],
        "sqrt",
    );
}

/// The balancing rule of `write_cartpole_demos` as a policy file: one linear layer whose logit
/// difference is the rule's score.
fn write_rule_policy(path: &Path) {
    use irl_deep::nn::Mlp;
    use irl_deep::policy::{ActionSpace, Policy};
    let mut net = Mlp::zeros(&[4, 2]);
    let mut p = vec![0.0; net.n_params()];
    // weight (2, 4) row-major, then bias (2,)
    p[4..8].copy_from_slice(&[0.1, 0.5, 10.0, 2.0]);
    net.set_params(&p);
    Policy::from_parts(net, ActionSpace::Discrete(2), 0.0)
        .save(path, "CartPole-v1", &[])
        .unwrap();
}

/// DAgger with an expert policy file: expert-level play from the learner's own states,
/// reproducible bytes, and an expert of another task refused.
#[test]
fn dagger_learns_from_an_expert_policy() {
    let dir = tempfile::tempdir().unwrap();
    let expert = dir.path().join("expert.safetensors");
    write_rule_policy(&expert);
    let ev = ok(&[
        "evaluate",
        "--env",
        "CartPole-v1",
        "--policy",
        s(&expert),
        "--episodes",
        "10",
    ]);
    assert_eq!(
        ev["mean_return"].as_f64().unwrap(),
        500.0,
        "the rule balances"
    );
    let mut files = Vec::new();
    for k in 0..2 {
        let out = dir.path().join(format!("dagger{k}.safetensors"));
        let line = ok(&[
            "learn",
            "dagger",
            "--env",
            "CartPole-v1",
            "--expert",
            s(&expert),
            "--seed",
            "0",
            "--out",
            s(&out),
            "--quiet",
        ]);
        assert_eq!(line["rounds"], 10);
        files.push(std::fs::read(&out).unwrap());
    }
    assert_eq!(files[0], files[1]);
    let ev = ok(&[
        "evaluate",
        "--env",
        "CartPole-v1",
        "--policy",
        s(&dir.path().join("dagger0.safetensors")),
        "--episodes",
        "50",
        "--seed",
        "5",
    ]);
    let m = ev["mean_return"].as_f64().unwrap();
    assert!(m >= 475.0, "DAgger: {m}");
    let out = dir.path().join("bad.safetensors");
    bad(
        &[
            "learn",
            "dagger",
            "--env",
            "Acrobot-v1",
            "--expert",
            s(&expert),
            "--out",
            s(&out),
        ],
        "do not fit Acrobot-v1",
    );
    bad(
        &[
            "learn",
            "dagger",
            "--env",
            "CartPole-v1",
            "--expert",
            s(&expert),
            "--rounds",
            "0",
            "--out",
            s(&out),
        ],
        "`rounds` must be at least 1",
    );
    assert!(!out.exists());
}

/// `--log FILE.csv`: one row per round with the discriminator's diagnostics (gail), per update
/// (train), per epoch (bc); `irl plot curve` draws a column of it.
#[test]
fn learning_curves_are_csv_files_that_plot() {
    let dir = tempfile::tempdir().unwrap();
    let demos = dir.path().join("d.npz");
    write_cartpole_demos(&demos, 2);
    let p = dir.path().join("p.safetensors");
    let runs: [(&str, Vec<&str>); 3] = [
        (
            "gail",
            vec!["learn", "gail", "--demos", s(&demos), "--steps", "3072"],
        ),
        ("train", vec!["train", "ppo", "--steps", "1024"]),
        (
            "bc",
            vec!["learn", "bc", "--demos", s(&demos), "--epochs", "3"],
        ),
    ];
    for (name, args) in runs {
        let log = dir.path().join(format!("{name}.csv"));
        let mut a = args.clone();
        a.extend([
            "--env",
            "CartPole-v1",
            "--out",
            s(&p),
            "--log",
            s(&log),
            "--quiet",
        ]);
        ok(&a);
        let text = std::fs::read_to_string(&log).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let width = lines[0].split(',').count();
        assert!(
            lines[1..].iter().all(|l| l.split(',').count() == width),
            "{name}"
        );
        match name {
            "gail" => {
                assert!(lines[0].ends_with(
                    "disc_loss,disc_acc_learner,disc_acc_expert,eval_mean_return,eval_std_return"
                ));
                assert_eq!(lines.len(), 1 + 3, "3 rounds of 1024 steps");
                let last: Vec<&str> = lines[3].split(',').collect();
                assert_eq!(last[0], "3072");
                let acc: f64 = last[width - 3].parse().unwrap();
                assert!((0.0..=1.0).contains(&acc));
                // 20 evaluations over 3 updates: one after each, the last after the last.
                let eval: f64 = last[width - 2].parse().unwrap();
                assert!((1.0..=500.0).contains(&eval), "{eval}");
            }
            "bc" => assert_eq!(lines.len(), 1 + 3),
            _ => assert!(lines.len() >= 2),
        }
        let png = dir.path().join(format!("{name}.png"));
        let o = irl(&["plot", "curve", "--input", s(&log), "--out", s(&png)]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(std::fs::metadata(&png).unwrap().len() > 1000);
    }
}
