//! The TOML settings readers (`--config F.toml` of `irl train` and `irl learn gail|airl|bc`)
//! take any bytes: real configuration files (each verb's `--show-config`), mutated by property
//! tests (bytes overwritten, cut short, inserted), give exit 0 or exit 2 with one line on
//! stderr — never a panic or an abort. `cargo test` runs a quick slice (`PROPTEST_CASES`, 60
//! by default here: each case is a process); `bench/fuzz_readers.sh` runs more.

use std::process::Command;

use proptest::prelude::*;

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

#[derive(Clone, Debug)]
struct Mutation {
    writes: Vec<(f64, u8)>,
    cut: Option<f64>,
    insert: Option<(f64, Vec<u8>)>,
}

fn mutation() -> impl Strategy<Value = Mutation> {
    // Printable bytes most of the time (TOML is text), any byte sometimes.
    let byte = prop_oneof![4 => 0x20u8..0x7f, 1 => any::<u8>()];
    (
        prop::collection::vec((0.0..1.0f64, byte.clone()), 0..6),
        prop::option::of(0.0..1.0f64),
        prop::option::of((0.0..1.0f64, prop::collection::vec(byte, 1..12))),
    )
        .prop_map(|(writes, cut, insert)| Mutation {
            writes,
            cut,
            insert,
        })
}

fn apply(bytes: &[u8], m: &Mutation) -> Vec<u8> {
    let mut b = bytes.to_vec();
    let at = |f: f64, n: usize| ((f * n as f64) as usize).min(n.saturating_sub(1));
    for &(f, v) in &m.writes {
        let n = b.len();
        if n > 0 {
            b[at(f, n)] = v;
        }
    }
    if let Some((f, ins)) = &m.insert {
        let k = at(*f, b.len());
        b.splice(k..k, ins.iter().copied());
    }
    if let Some(f) = m.cut {
        b.truncate((f * b.len() as f64) as usize);
    }
    b
}

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(60)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_configs_are_read_or_refused(which in 0usize..4, m in mutation()) {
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
