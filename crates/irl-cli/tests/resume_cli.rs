//! kill -9 and `--resume`: a run killed at any moment, then resumed from its checkpoint
//! (killed again, resumed again, on another number of threads), writes the same policy bytes
//! as a run never stopped with the same seed, and a killed run leaves no output file.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use irl_deep::checkpoint::State;

fn irl() -> Command {
    Command::new(env!("CARGO_BIN_EXE_irl"))
}

fn run(args: &[String]) {
    run_on(args, None);
}

/// `args`, on `threads` threads (default: all).
fn run_on(args: &[String], threads: Option<usize>) {
    let mut c = irl();
    if let Some(t) = threads {
        c.env("RAYON_NUM_THREADS", t.to_string());
    }
    let o = c.args(args).output().unwrap();
    assert!(
        o.status.success(),
        "irl {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The updates (or epochs, rounds) a checkpoint has done, if it exists.
fn done(ck: &Path) -> Option<u64> {
    let s = State::read(&ck.join("checkpoint.npz")).ok()?;
    [
        "loop.updates",
        "loop.epochs",
        "loop.rounds",
        "loop.steps",
        "loop.rows",
    ]
    .iter()
    .find_map(|k| s.count(k, u64::MAX >> 1).ok())
}

/// Start `args`, kill it (SIGKILL) once its checkpoint has done at least `at` updates.
fn kill_at(args: &[String], ck: &Path, at: u64) -> u64 {
    let mut child: Child = irl()
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        if let Some(k) = done(ck).filter(|&k| k >= at) {
            child.kill().unwrap();
            child.wait().unwrap();
            return k;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "irl {args:?} ended before its checkpoint reached {at}"
        );
        assert!(start.elapsed() < Duration::from_secs(300), "no checkpoint");
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// The whole run, and the same run killed at a third and at two thirds of its updates (each
/// time resumed): the same bytes in every output. `outs` are output flags with the file's
/// extension (`--out.safetensors`); the first `.csv` is the learning curve, one row per update.
fn killed_twice_and_resumed(base: &[&str], outs: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let file = |tag: &str, o: &str| dir.path().join(format!("{tag}{}", &o[1..]));
    let with_outs = |tag: &str| -> Vec<String> {
        let mut a: Vec<String> = base.iter().map(|s| s.to_string()).collect();
        for o in outs {
            let flag = o.split_once('.').expect("flag.ext").0;
            a.push(flag.to_string());
            a.push(file(tag, o).display().to_string());
        }
        a
    };
    let out_files = |tag: &str| -> Vec<PathBuf> { outs.iter().map(|o| file(tag, o)).collect() };
    run(&with_outs("full"));
    let log = out_files("full")
        .into_iter()
        .find(|f| f.extension().is_some_and(|e| e == "csv"))
        .expect("a learning curve");
    let updates = std::fs::read_to_string(log).unwrap().lines().count() as u64 - 1;
    assert!(updates >= 20, "{updates} updates");
    let ck = dir.path().join("ck");
    let mut part = with_outs("part");
    part.extend([
        "--checkpoint".to_string(),
        ck.display().to_string(),
        "--checkpoint-every".to_string(),
        "1".to_string(),
    ]);
    let first = kill_at(&part, &ck, updates / 3);
    assert!(first < updates, "killed after the end");
    for f in out_files("part") {
        assert!(!f.exists(), "a killed run wrote {}", f.display());
    }
    let mut resume = part.clone();
    resume.push("--resume".to_string());
    let second = kill_at(&resume, &ck, 2 * updates / 3);
    assert!(second > first && second < updates, "{first} then {second}");
    for f in out_files("part") {
        assert!(!f.exists(), "a killed run wrote {}", f.display());
    }
    // The last stretch on one thread: the bytes do not depend on the thread count either.
    run_on(&resume, Some(1));
    for (a, b) in out_files("full").iter().zip(out_files("part")) {
        assert!(
            std::fs::read(a).unwrap() == std::fs::read(&b).unwrap(),
            "{} and {} differ",
            a.display(),
            b.display()
        );
    }
}

#[test]
fn train_ppo_killed_and_resumed_writes_the_same_policy() {
    let steps = "100000";
    killed_twice_and_resumed(
        &[
            "train",
            "ppo",
            "--env",
            "CartPole-v1",
            "--steps",
            steps,
            "--seed",
            "0",
            "--quiet",
        ],
        &["--out.safetensors", "--log.csv"],
    );
}

/// SAC's checkpoint holds the replay buffer (its own file, named in the checkpoint).
#[test]
fn train_sac_killed_and_resumed_writes_the_same_policy() {
    killed_twice_and_resumed(
        &[
            "train",
            "sac",
            "--env",
            "Pendulum-v1",
            "--steps",
            "24000",
            "--seed",
            "0",
            "--set",
            "hidden=[32,32]",
            "--set",
            "batch_size=64",
            "--set",
            "evaluations=0",
            "--quiet",
        ],
        &["--out.safetensors", "--log.csv"],
    );
}

#[test]
fn learn_gail_killed_and_resumed_writes_the_same_policy_and_reward() {
    let demos = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../irl-deep/tests/fixtures/sb3/CartPole-v1.npz"
    );
    killed_twice_and_resumed(
        &[
            "learn",
            "gail",
            "--env",
            "CartPole-v1",
            "--demos",
            demos,
            "--steps",
            "60000",
            "--seed",
            "0",
            "--quiet",
        ],
        &["--out.safetensors", "--reward-out.safetensors", "--log.csv"],
    );
}

#[test]
fn resume_refuses_another_runs_checkpoint_and_a_missing_one() {
    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("ck");
    let p = |f: &str| dir.path().join(f).display().to_string();
    let args = |steps: &str, seed: &str, every: &str, resume: bool| -> Vec<String> {
        let mut a: Vec<String> = [
            "train",
            "ppo",
            "--env",
            "CartPole-v1",
            "--steps",
            steps,
            "--seed",
            seed,
            "--quiet",
            "--checkpoint",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        a.extend([
            ck.display().to_string(),
            "--out".into(),
            p("out.safetensors"),
        ]);
        a.extend(["--checkpoint-every".into(), every.into()]);
        if resume {
            a.push("--resume".into());
        }
        a
    };
    let refused = |a: &[String], needle: &str| {
        let o = irl().args(a).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{a:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.contains(needle), "{err}");
        assert!(!dir.path().join("out.safetensors").exists());
    };
    refused(
        &args("4096", "0", "1", true),
        "no checkpoint to resume from",
    );
    run(&args("4096", "0", "1", false));
    std::fs::remove_file(dir.path().join("out.safetensors")).unwrap();
    refused(
        &args("4096", "1", "1", true),
        "it has `seed 0`, this run `seed 1`",
    );
    refused(
        &args("8192", "0", "1", true),
        "it has `steps 4096`, this run `steps 8192`",
    );
    refused(&args("4096", "0", "0", false), "--checkpoint-every 0");
    // --resume needs --checkpoint (clap's refusal: exit 2 too).
    let o = irl()
        .args([
            "train",
            "ppo",
            "--env",
            "CartPole-v1",
            "--resume",
            "--out",
            &p("o"),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}
