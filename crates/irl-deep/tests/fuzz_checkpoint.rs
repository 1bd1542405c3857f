//! A damaged checkpoint never panics a resumed run: a real checkpoint of a small PPO run,
//! its bytes mutated (overwritten, cut short, inserted) or its arrays changed (an entry
//! made NaN, infinite, huge or negative, an array cut or lengthened), then `--resume`d. The
//! run either refuses it (an error naming the file and key) or goes on to a finite policy.
//! `cargo test` runs a quick slice (`PROPTEST_CASES`, 100 by default here); the long run is
//! `bench/fuzz_readers.sh`.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use proptest::prelude::*;

#[path = "../../irl/tests/common/mutate.rs"]
mod mutate;
use mutate::{apply, cases, mutation};

use irl_deep::checkpoint::{Checkpoint, State};
use irl_deep::rl::on_policy::train_with;
use irl_deep::rl::{EnvReward, OnPolicy, PpoConfig};

const STEPS: u64 = 128;

fn algo() -> OnPolicy {
    OnPolicy::Ppo(PpoConfig {
        n_envs: 2,
        n_steps: 16,
        batch_size: 16,
        n_epochs: 2,
        hidden: vec![8],
        norm_obs: true,
        norm_reward: true,
        ..PpoConfig::for_env("Pendulum-v1")
    })
}

fn run(dir: &Path, resume: bool) -> irl::Result<irl_deep::rl::Trained> {
    let ck = Checkpoint {
        dir: dir.to_path_buf(),
        every: 1,
        resume,
    };
    train_with(
        "Pendulum-v1",
        &algo(),
        STEPS,
        5,
        &mut EnvReward,
        Some((&ck, "fuzz")),
        &irl::NoProgress,
    )
}

/// The checkpoint a finished run leaves (after its next-to-last update), made once.
fn original() -> &'static (PathBuf, Vec<u8>) {
    static ORIGINAL: OnceLock<(PathBuf, Vec<u8>)> = OnceLock::new();
    ORIGINAL.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("irl-fuzz-checkpoint-{}", std::process::id()));
        run(&dir, false).unwrap();
        let path = dir.join("checkpoint.npz");
        let bytes = std::fs::read(&path).unwrap();
        (path, bytes)
    })
}

/// Resume from `bytes`; a refusal is fine, a policy must be finite.
fn resume_from(bytes: &[u8]) -> Result<(), TestCaseError> {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("checkpoint.npz"), bytes).unwrap();
    if let Ok(t) = run(dir.path(), true) {
        prop_assert!(t.policy.params().iter().all(|p| p.is_finite()));
    }
    Ok(())
}

/// One change to one array of the checkpoint.
#[derive(Clone, Debug)]
enum Change {
    Set(f64, f64),
    Cut,
    Lengthen,
}

fn change() -> impl Strategy<Value = Change> {
    let value = prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(-1.0),
        Just(1e300),
        Just(4e18),
        Just(0.0),
    ];
    prop_oneof![
        (0.0..1.0f64, value).prop_map(|(at, v)| Change::Set(at, v)),
        Just(Change::Cut),
        Just(Change::Lengthen),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(100), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_checkpoints_are_resumed_or_refused(m in mutation(any::<u8>(), 8, 16)) {
        let (_, bytes) = original();
        resume_from(&apply(bytes, &m))?;
    }

    #[test]
    fn changed_arrays_are_resumed_or_refused(key in 0.0..1.0f64, c in change()) {
        let (path, _) = original();
        let mut s = State::read(path).unwrap();
        let (floats, ints) = (s.float_keys(), s.int_keys());
        let all = floats.len() + ints.len();
        let k = ((key * all as f64) as usize).min(all - 1);
        if k < floats.len() {
            let name = &floats[k];
            let mut v = s.floats_any(name).unwrap().to_vec();
            match c {
                Change::Set(at, x) if !v.is_empty() => {
                    let i = ((at * v.len() as f64) as usize).min(v.len() - 1);
                    v[i] = x;
                }
                Change::Set(..) => v.push(f64::NAN),
                Change::Cut => { v.pop(); }
                Change::Lengthen => v.push(0.5),
            }
            s.put(name, &v);
        } else {
            let name = &ints[k - floats.len()];
            let mut v = s.ints_any(name).unwrap().to_vec();
            match c {
                Change::Set(at, x) if !v.is_empty() => {
                    let i = ((at * v.len() as f64) as usize).min(v.len() - 1);
                    v[i] = if x.is_finite() { x as i64 } else { i64::MAX };
                }
                Change::Set(..) => v.push(-1),
                Change::Cut => { v.pop(); }
                Change::Lengthen => v.push(7),
            }
            s.put_ints(name, &v);
        }
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.npz");
        s.write(&p).unwrap();
        resume_from(&std::fs::read(&p).unwrap())?;
    }
}
