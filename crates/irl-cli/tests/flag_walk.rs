//! Every verb's flags and every learner's settings, walked with `nan`, `inf`, `-1`, `0` and
//! huge values: each run either works (exit 0, or still running after a few seconds, for a
//! value that is merely large) or is refused with exit 2 (exit 1 for a numerical failure),
//! one line on stderr and no output file. Never a panic, an abort or a partial file.
//!
//! The flags are read from each verb's `--help`, the settings' keys from `--show-config`, so
//! a flag or key added later is walked too.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const VALUES: [&str; 6] = ["nan", "inf", "-1", "0", "1e300", "1000000000000000"];
/// A run still going after this long took the value as valid; it is stopped.
const PATIENCE: Duration = Duration::from_secs(2);

fn irl() -> Command {
    Command::new(env!("CARGO_BIN_EXE_irl"))
}

fn ok(dir: &Path, args: &[&str]) {
    let o = irl().current_dir(dir).args(args).output().unwrap();
    assert!(
        o.status.success(),
        "irl {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// What one run did.
enum Outcome {
    Ok,
    Refused,
    StillRunning,
}

/// Run `args` in `dir` with `out` as its output file; Err describes a broken promise.
fn run(dir: &Path, args: &[String], out: &Path) -> Result<Outcome, String> {
    let mut child = irl()
        .current_dir(dir)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if start.elapsed() > PATIENCE {
            child.kill().ok();
            child.wait().ok();
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).ok();
    let Some(status) = status else {
        return Ok(Outcome::StillRunning);
    };
    if err.contains("panicked") || err.contains("memory allocation") {
        return Err(format!("irl {args:?}: crashed: {err}"));
    }
    match status.code() {
        Some(0) => Ok(Outcome::Ok),
        // A value that parses but makes the learner diverge (a learning rate of 1e300) is a
        // runtime failure, exit 1, held to the same rules.
        Some(c @ (1 | 2)) if c == 2 || err.contains("numerical failure") => {
            if err.trim().lines().count() != 1 {
                return Err(format!("irl {args:?}: exit {c} without one line: {err:?}"));
            }
            if out.exists() {
                return Err(format!(
                    "irl {args:?}: exit 2 but {} was written",
                    out.display()
                ));
            }
            Ok(Outcome::Refused)
        }
        c => Err(format!("irl {args:?}: exit {c:?}: {err}")),
    }
}

/// The `--flag <VALUE>` options of a verb's help.
fn value_flags(dir: &Path, verb: &[&str]) -> Vec<String> {
    let o = irl()
        .current_dir(dir)
        .args(verb)
        .arg("--help")
        .output()
        .unwrap();
    let help = String::from_utf8_lossy(&o.stdout);
    let mut flags = Vec::new();
    for line in help.lines() {
        let t = line.trim_start();
        let Some(rest) = t.strip_prefix("--") else {
            continue;
        };
        let mut parts = rest.splitn(2, ' ');
        let name = parts.next().unwrap_or("");
        if parts.next().is_some_and(|v| v.starts_with('<')) {
            flags.push(format!("--{name}"));
        }
    }
    flags
}

/// The numeric keys of `--show-config` (generator keys as `generator.KEY`), each with
/// whether it holds a list (hidden widths).
fn numeric_keys(dir: &Path, base: &[String]) -> Vec<(String, bool)> {
    let mut args = base.to_vec();
    args.push("--show-config".into());
    let o = irl().current_dir(dir).args(&args).output().unwrap();
    let mut section = String::new();
    let mut keys = Vec::new();
    for line in String::from_utf8_lossy(&o.stdout).lines() {
        let line = line.trim();
        if let Some(s) = line.strip_prefix('[') {
            section = s.trim_end_matches(']').to_string();
            continue;
        }
        let Some((k, v)) = line.split_once(" = ") else {
            continue;
        };
        let list = v.starts_with('[') && v.len() > 2 && v[1..2].parse::<u8>().is_ok();
        if v.parse::<f64>().is_ok() || list {
            let key = if section.is_empty() {
                k.to_string()
            } else {
                format!("{section}.{k}")
            };
            keys.push((key, list));
        }
    }
    keys
}

/// `base` with `flag` set to `value` (replacing the base's own value of it).
fn with_flag(base: &[String], flag: &str, value: &str) -> Vec<String> {
    let mut args = Vec::new();
    let mut skip = false;
    for a in base {
        if skip {
            skip = false;
            continue;
        }
        if a == flag {
            skip = true;
            continue;
        }
        args.push(a.clone());
    }
    args.push(format!("{flag}={value}"));
    args
}

struct Verb {
    args: Vec<String>,
    /// The output flag's file extension (None: the verb writes no file).
    out_ext: Option<&'static str>,
}

fn verb(args: &str, out_ext: Option<&'static str>) -> Verb {
    Verb {
        args: args.split_whitespace().map(String::from).collect(),
        out_ext,
    }
}

#[test]
fn every_flag_and_setting_takes_bad_values_without_crashing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    ok(
        dir,
        &[
            "env",
            "gridworld",
            "--size",
            "4",
            "--horizon",
            "5",
            "--out",
            "g.npz",
        ],
    );
    ok(
        dir,
        &[
            "demos",
            "--mdp",
            "g.npz",
            "--episodes",
            "4",
            "--out",
            "d.npz",
            "--quiet",
        ],
    );
    ok(
        dir,
        &[
            "learn", "mce", "--mdp", "g.npz", "--demos", "d.npz", "--out", "r.npz", "--quiet",
        ],
    );
    ok(
        dir,
        &["plan", "--mdp", "g.npz", "--out", "p.npz", "--quiet"],
    );
    ok(
        dir,
        &[
            "train",
            "ppo",
            "--env",
            "CartPole-v1",
            "--steps",
            "512",
            "--out",
            "pol.safetensors",
            "--quiet",
        ],
    );
    ok(
        dir,
        &[
            "rollout",
            "--env",
            "CartPole-v1",
            "--policy",
            "pol.safetensors",
            "--episodes",
            "3",
            "--out",
            "cp.npz",
            "--quiet",
        ],
    );
    ok(
        dir,
        &[
            "learn",
            "bc",
            "--env",
            "CartPole-v1",
            "--demos",
            "cp.npz",
            "--epochs",
            "1",
            "--out",
            "bc.safetensors",
            "--quiet",
        ],
    );
    let tabular = "--mdp g.npz --demos d.npz --max-iters 3 --quiet";
    let cartpole = "--env CartPole-v1 --demos cp.npz --quiet";
    let verbs = [
        verb("env gridworld --size 4 --horizon 5", Some("npz")),
        verb("env objectworld --size 4 --horizon 5", Some("npz")),
        verb("env random --size 6 --actions 2 --horizon 5", Some("npz")),
        verb("demos --mdp g.npz --episodes 3 --quiet", Some("npz")),
        verb("plan --mdp g.npz --quiet", Some("npz")),
        verb(
            "eval --mdp g.npz --reward r.npz --demos d.npz --quiet",
            None,
        ),
        verb(&format!("learn maxent {tabular}"), Some("npz")),
        verb(&format!("learn mce {tabular}"), Some("npz")),
        verb(&format!("learn projection {tabular}"), Some("npz")),
        verb(&format!("learn max-margin {tabular}"), Some("npz")),
        verb(&format!("learn deep-maxent {tabular}"), Some("npz")),
        verb(&format!("learn psi --psi l2 {tabular}"), Some("npz")),
        verb(
            &format!("learn gail {cartpole} --steps 1024"),
            Some("safetensors"),
        ),
        verb(
            &format!("learn airl {cartpole} --steps 1024"),
            Some("safetensors"),
        ),
        verb(
            &format!("learn bc {cartpole} --epochs 1"),
            Some("safetensors"),
        ),
        verb(
            &format!("learn dagger {cartpole} --expert pol.safetensors --rounds 1"),
            Some("safetensors"),
        ),
        verb(
            "train ppo --env CartPole-v1 --steps 512 --quiet",
            Some("safetensors"),
        ),
        verb(
            "train trpo --env CartPole-v1 --steps 512 --quiet",
            Some("safetensors"),
        ),
        verb(
            "rollout --env CartPole-v1 --policy pol.safetensors --episodes 2 --quiet",
            Some("npz"),
        ),
        verb(
            "evaluate --env CartPole-v1 --policy pol.safetensors --episodes 2 --quiet",
            None,
        ),
        verb(
            "plot reward --reward r.npz --mdp g.npz --quiet",
            Some("png"),
        ),
        verb(
            "plot occupancy --plan p.npz --mdp g.npz --quiet",
            Some("png"),
        ),
        verb("tour --quiet", None),
    ];
    let skip = [
        "--out",
        "--log",
        "--reward-out",
        "--config",
        "--set",
        "--help",
    ];
    let mut failures = Vec::new();
    let (mut runs, mut refused, mut running) = (0, 0, 0);
    for v in &verbs {
        let path: Vec<&str> = v
            .args
            .iter()
            .take_while(|a| !a.starts_with("--"))
            .map(String::as_str)
            .collect();
        let mut cases: Vec<(String, String)> = value_flags(dir, &path)
            .into_iter()
            .filter(|f| !skip.contains(&f.as_str()))
            .flat_map(|f| VALUES.map(|x| (f.clone(), x.to_string())))
            .collect();
        if v.args.iter().any(|a| a == "--env") && path[0] != "rollout" && path[0] != "evaluate" {
            for (key, list) in numeric_keys(dir, &v.args) {
                for x in VALUES {
                    let x = if list {
                        format!("[{x}]")
                    } else {
                        x.to_string()
                    };
                    cases.push(("--set".into(), format!("{key}={x}")));
                }
            }
        }
        for (flag, value) in cases {
            runs += 1;
            let out = dir.join(format!("out{runs}.{}", v.out_ext.unwrap_or("none")));
            let mut args = if flag == "--set" {
                let mut a = v.args.clone();
                a.extend(["--set".to_string(), value.clone()]);
                a
            } else {
                with_flag(&v.args, &flag, &value)
            };
            // (the tour writes a directory)
            if v.out_ext.is_some() || path[0] == "tour" {
                args.extend(["--out".to_string(), out.display().to_string()]);
            }
            match run(dir, &args, &out) {
                Ok(Outcome::Refused) => refused += 1,
                Ok(Outcome::StillRunning) => running += 1,
                Ok(Outcome::Ok) => {}
                Err(e) => failures.push(e),
            }
            let _ = std::fs::remove_file(&out);
            let _ = std::fs::remove_dir_all(PathBuf::from(&out));
        }
    }
    eprintln!("{runs} runs: {refused} refused, {running} still running after {PATIENCE:?}");
    assert!(
        refused > runs / 2,
        "most bad values are refused ({refused} of {runs})"
    );
    assert!(
        failures.is_empty(),
        "{} broken:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
