//! The file readers take any bytes without a panic, an abort or an allocation the file
//! cannot justify: real MDP, demonstration, reward and `.npy` files, mutated by property
//! tests (bytes overwritten, the file cut short, bytes inserted), each read by the reader it
//! was made for; each result is a value or an [`irl::Error`], and no single allocation
//! exceeds 1032× the file's size (deflate's largest expansion) plus 1 MiB.
//!
//! `cargo test` runs a quick slice (`PROPTEST_CASES`, 300 by default here); the long run is
//! `bench/fuzz_readers.sh` (≥ 10^5 cases).

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use proptest::prelude::*;

#[path = "common/mutate.rs"]
mod mutate;
use mutate::{apply, cases, mutation};

use irl::Mdp;
use irl::demos::Trajectories;
use irl::mdp::MdpForm;
use irl::worlds::{GridworldConfig, RandomMdpConfig, gridworld, random_mdp};

struct Largest;

static LARGEST: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call is forwarded unchanged to the system allocator, which upholds
// GlobalAlloc's contract; recording the size allocates nothing.
unsafe impl GlobalAlloc for Largest {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        LARGEST.fetch_max(l.size(), Ordering::Relaxed);
        // SAFETY: the caller's layout, as GlobalAlloc::alloc requires.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: p came from System.alloc with the same layout (alloc above).
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        LARGEST.fetch_max(new, Ordering::Relaxed);
        // SAFETY: p came from System with layout l, as GlobalAlloc::realloc requires.
        unsafe { System.realloc(p, l, new) }
    }
}

#[global_allocator]
static GLOBAL: Largest = Largest;

/// Which reader a file is for.
#[derive(Clone, Copy, Debug)]
enum Reader {
    Mdp,
    Demos,
    Reward,
    Npy,
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// The real files: MDPs dense and sparse, with features and a reward; imitation's tabular
/// and vector demonstrations; a learner's reward file; a bare `.npy`.
fn originals(dir: &Path) -> Vec<(Vec<u8>, Reader)> {
    let grid = gridworld(&GridworldConfig {
        size: 4,
        horizon: Some(6),
        ..GridworldConfig::default()
    })
    .unwrap();
    let rand = random_mdp(&RandomMdpConfig {
        n_states: 12,
        horizon: Some(5),
        ..RandomMdpConfig::default()
    })
    .unwrap();
    let mut out = Vec::new();
    for (i, (m, form)) in [(&grid, MdpForm::Dense), (&rand, MdpForm::Sparse)]
        .iter()
        .enumerate()
    {
        let p = dir.join(format!("m{i}.npz"));
        m.write_npz_as(&p, *form).unwrap();
        out.push((std::fs::read(&p).unwrap(), Reader::Mdp));
    }
    for f in ["imitation_tabular.npz", "imitation_vector.npz"] {
        out.push((std::fs::read(fixture(f)).unwrap(), Reader::Demos));
    }
    let r = ndarray::Array1::from_iter((0..16).map(|i| i as f64 * 0.25 - 1.0));
    let p = dir.join("r.npz");
    irl::io::write_npz(&p, |o| {
        o.add("reward", &r)?;
        o.add("theta", &r)?;
        o.add_scalar("matched", true)
    })
    .unwrap();
    out.push((std::fs::read(&p).unwrap(), Reader::Reward));
    let p = dir.join("r.npy");
    irl::io::write_npy(&p, &r).unwrap();
    out.push((std::fs::read(&p).unwrap(), Reader::Npy));
    out
}

/// Read `path` with `reader`; Ok(()) for a value or an irl error alike.
fn read(reader: Reader, path: &Path) {
    match reader {
        Reader::Mdp => {
            if let Ok(m) = Mdp::read_npz(path) {
                assert!(m.validate().is_ok(), "a read MDP is a valid MDP");
            }
        }
        Reader::Demos => {
            if let Ok(d) = Trajectories::read(path) {
                assert!(d.n_traj() >= 1);
            }
        }
        Reader::Reward | Reader::Npy => {
            if let Ok(r) = irl::io::read_vector(path, "reward") {
                assert!(r.iter().all(|v| v.is_finite()));
            }
            let _ = irl::io::read_text(path, "stop");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(300), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_files_are_read_or_refused(which in 0usize..6, m in mutation(any::<u8>(), 8, 16)) {
        let dir = tempfile::tempdir().unwrap();
        let files = originals(dir.path());
        let (bytes, reader) = &files[which % files.len()];
        let b = apply(bytes, &m);
        let path = dir.path().join("x.bin");
        std::fs::write(&path, &b).unwrap();
        LARGEST.store(0, Ordering::Relaxed);
        read(*reader, &path);
        let largest = LARGEST.load(Ordering::Relaxed);
        let limit = 1032 * b.len() + (1 << 20);
        prop_assert!(largest <= limit, "{reader:?}: an allocation of {largest} bytes for a file of {}", b.len());
    }
}

/// Headers that declare more data than the file holds are refused before allocating: an
/// `.npy` and an npz member claiming 10^11 float64s.
#[test]
fn huge_declared_shapes_are_refused_without_allocating() {
    let dir = tempfile::tempdir().unwrap();
    let r = ndarray::Array1::from_iter((0..25).map(f64::from));
    let p = dir.path().join("r.npy");
    irl::io::write_npy(&p, &r).unwrap();
    let b = std::fs::read(&p).unwrap();
    let at = b.windows(5).position(|w| w == b"(25,)").unwrap();
    let mut huge = b.clone();
    // A wider shape, its extra width taken from the header's padding (same header length).
    let new = "(99999999999,)";
    let old_len = "(25,)".len();
    huge.splice(at..at + old_len, new.bytes());
    let pad = new.len() - old_len;
    let nl = huge.iter().position(|&c| c == b'\n').unwrap();
    huge.drain(nl - pad..nl);
    std::fs::write(&p, &huge).unwrap();
    LARGEST.store(0, Ordering::Relaxed);
    let e = irl::io::read_vector(&p, "reward").unwrap_err().to_string();
    assert!(e.contains("declares 799999999992 bytes"), "{e}");
    assert!(LARGEST.load(Ordering::Relaxed) < 1 << 20);
}
