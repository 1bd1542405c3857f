//! The safetensors readers (policy files, learned-reward files) take any bytes without a
//! panic, an abort or an allocation beyond 1032× the file's size plus 1 MiB: real files
//! mutated by property tests (bytes overwritten, cut short, inserted), each read by its
//! reader. `cargo test` runs a quick slice (`PROPTEST_CASES`, 300 by default here); the long
//! run is `bench/fuzz_readers.sh`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use proptest::prelude::*;

#[path = "../../irl/tests/common/mutate.rs"]
mod mutate;
use mutate::{apply, cases, mutation};
use rand::SeedableRng;

use irl_deep::adversarial::RewardForm;
use irl_deep::adversarial::reward_file::{LearnedReward, RewardModel};
use irl_deep::nn::{Init, Mlp};
use irl_deep::policy::{ActionSpace, ObsNormalizer, Policy};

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

#[derive(Clone, Copy, Debug)]
enum Reader {
    Policy,
    Reward,
}

fn originals(dir: &Path) -> Vec<(Vec<u8>, Reader)> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let norm = ObsNormalizer {
        mean: vec![0.1, -0.2, 0.3],
        std: vec![1.0, 2.0, 0.5],
    };
    let mut out = Vec::new();
    let discrete = Policy::new(3, ActionSpace::Discrete(2), &[4], 0.0, &mut rng);
    let mut continuous = Policy::new(
        3,
        ActionSpace::Continuous {
            low: vec![-2.0],
            high: vec![2.0],
        },
        &[4, 4],
        -0.5,
        &mut rng,
    );
    continuous.set_normalizer(Some(norm.clone()));
    for (i, (p, env)) in [(&discrete, "CartPole-v1"), (&continuous, "Pendulum-v1")]
        .iter()
        .enumerate()
    {
        let f = dir.join(format!("p{i}.safetensors"));
        p.save(&f, env, &[("seed", "1")]).unwrap();
        out.push((std::fs::read(&f).unwrap(), Reader::Policy));
    }
    let airl = LearnedReward {
        env: "Pendulum-v1".into(),
        model: RewardModel::Shaped {
            g: Mlp::new(&[4, 5, 1], Init::Uniform, &mut rng),
            h: Mlp::new(&[4, 3, 1], Init::Uniform, &mut rng),
            g_abs: Some(-1.5),
        },
        norm: norm.clone(),
        n_actions: None,
        act_dim: 1,
        absorbing: true,
        gamma: 0.99,
        entropy_weight: 0.5,
        live_shift: 0.0,
    };
    let gail = LearnedReward {
        env: "CartPole-v1".into(),
        model: RewardModel::Discriminator {
            net: Mlp::new(&[6, 4, 1], Init::Uniform, &mut rng),
            form: RewardForm::NegLogD,
            r_abs: None,
        },
        norm,
        n_actions: Some(2),
        act_dim: 1,
        absorbing: true,
        gamma: 0.99,
        entropy_weight: 0.0,
        live_shift: 0.0,
    };
    for (i, r) in [airl, gail].iter().enumerate() {
        let f = dir.join(format!("r{i}.safetensors"));
        r.save(&f, &[]).unwrap();
        out.push((std::fs::read(&f).unwrap(), Reader::Reward));
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(300), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_files_are_read_or_refused(which in 0usize..4, m in mutation(any::<u8>(), 8, 16)) {
        let dir = tempfile::tempdir().unwrap();
        let files = originals(dir.path());
        let (bytes, reader) = &files[which % files.len()];
        let b = apply(bytes, &m);
        let path = dir.path().join("x.safetensors");
        std::fs::write(&path, &b).unwrap();
        LARGEST.store(0, Ordering::Relaxed);
        match reader {
            Reader::Policy => {
                if let Ok((p, _)) = Policy::load(&path) {
                    let x = ndarray::Array2::<f64>::zeros((2, p.obs_dim()));
                    let a = p.act_deterministic(x.view());
                    prop_assert!(a.iter().all(|v| v.is_finite()));
                }
            }
            Reader::Reward => {
                if let Ok(r) = LearnedReward::load(&path) {
                    let obs = ndarray::Array2::<f64>::zeros((2, r.norm.mean.len()));
                    let acts = ndarray::Array2::<f64>::zeros((2, r.act_dim));
                    let _ = r.reward(obs.view(), acts.view());
                }
            }
        }
        let largest = LARGEST.load(Ordering::Relaxed);
        let limit = 1032 * b.len() + (1 << 20);
        prop_assert!(largest <= limit, "{reader:?}: an allocation of {largest} bytes for a file of {}", b.len());
    }
}
