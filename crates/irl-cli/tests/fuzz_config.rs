//! The TOML settings readers (`--config F.toml` of `irl train` and `irl learn gail|airl|bc`)
//! take any bytes: real configuration files (each verb's `--show-config`), mutated by property
//! tests (bytes overwritten, cut short, inserted), give exit 0 or exit 2 with one line on
//! stderr — never a panic or an abort. `cargo test` runs a quick slice (`PROPTEST_CASES`, 60
//! by default here: each case is a process); `bench/fuzz_readers.sh` runs more.

use std::process::Command;

use proptest::prelude::*;

#[path = "../../irl/tests/common/mutate.rs"]
mod mutate;
use mutate::{apply, cases, mutation};

/// (the verb's arguments before `--config`, its `--show-config` output)
fn originals() -> Vec<(Vec<&'static str>, Vec<u8>)> {
    let verbs: [&[&str]; 4] = [
        &["train", "ppo", "--env", "CartPole-v1"],
        &["train", "trpo", "--env", "Pendulum-v1"],
        &[
            "learn",
            "airl",
            "--env",
            "CartPole-v1",
            "--demos",
            "unused.npz",
        ],
        &[
            "learn",
            "bc",
            "--env",
            "CartPole-v1",
            "--demos",
            "unused.npz",
        ],
    ];
    verbs
        .iter()
        .map(|v| {
            let o = Command::new(env!("CARGO_BIN_EXE_irl"))
                .args(*v)
                .arg("--show-config")
                .output()
                .unwrap();
            assert!(
                o.status.success(),
                "{v:?}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            (v.to_vec(), o.stdout)
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(60), failure_persistence: None, ..ProptestConfig::default() })]

    // Printable bytes most of the time (TOML is text), any byte sometimes.
    #[test]
    fn mutated_configs_are_read_or_refused(which in 0usize..4, m in mutation(prop_oneof![4 => 0x20u8..0x7f, 1 => any::<u8>()], 6, 12)) {
        let files = originals();
        let (verb, bytes) = &files[which % files.len()];
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.toml");
        std::fs::write(&path, apply(bytes, &m)).unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_irl"))
            .args(verb)
            .arg("--config")
            .arg(&path)
            .arg("--show-config")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        match o.status.code() {
            Some(0) => {}
            Some(2) => prop_assert_eq!(err.trim().lines().count(), 1, "{}", err),
            c => prop_assert!(false, "{:?}: exit {:?}: {}", verb, c, err),
        }
    }
}
