//! Byte mutations of real files for the fuzz tests (`fuzz_readers` here, `irl-deep`'s
//! `fuzz_files`, `irl-cli`'s `fuzz_config`, which include this file by path): overwrite
//! bytes at fractional positions, then optionally insert a run or cut the tail.

use proptest::prelude::*;

/// One mutation; positions are fractions of the file's length, so one value fits any file.
#[derive(Clone, Debug)]
pub struct Mutation {
    pub writes: Vec<(f64, u8)>,
    pub cut: Option<f64>,
    pub insert: Option<(f64, Vec<u8>)>,
}

/// Up to `max_writes - 1` overwrites and an inserted run of up to `max_insert - 1` bytes,
/// each byte drawn from `byte`.
pub fn mutation(
    byte: impl Strategy<Value = u8> + Clone,
    max_writes: usize,
    max_insert: usize,
) -> impl Strategy<Value = Mutation> {
    (
        prop::collection::vec((0.0..1.0f64, byte.clone()), 0..max_writes),
        prop::option::of(0.0..1.0f64),
        prop::option::of((0.0..1.0f64, prop::collection::vec(byte, 1..max_insert))),
    )
        .prop_map(|(writes, cut, insert)| Mutation {
            writes,
            cut,
            insert,
        })
}

/// `bytes` with `m` applied.
pub fn apply(bytes: &[u8], m: &Mutation) -> Vec<u8> {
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

/// `PROPTEST_CASES`, else `default` (the quick slice of `cargo test`).
pub fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}
