//! `VecEnv::step` allocates nothing (it sits in every RL rollout's inner loop): counted with
//! a global allocator wrapper, per thread (the test harness's own threads allocate too).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use irl_gym::{Actions, VecEnv};

struct Counting;

thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn allocs() -> usize {
    ALLOCS.with(Cell::get)
}

// SAFETY: every call is forwarded unchanged to the system allocator, which upholds
// GlobalAlloc's contract; the counter allocates nothing.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: the caller's layout, as GlobalAlloc::alloc requires.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: p came from System.alloc with the same layout (alloc above).
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn stepping_allocates_nothing() {
    for id in irl_gym::ENV_IDS {
        let mut v = VecEnv::new(id, 16, 5).unwrap();
        v.set_min_envs_per_thread(usize::MAX); // the sequential path; rayon allocates jobs
        let mut b = v.buffers();
        v.reset(&mut b).unwrap();
        let disc: Vec<i64> = (0..16).map(|i| i % 2).collect();
        let cont: Vec<f64> = (0..16 * v.act_dim())
            .map(|i| (i % 16) as f64 / 4.0 - 2.0)
            .collect();
        let discrete = v.action_space().is_discrete();
        let mut episodes = 0;
        // rayon::current_num_threads() starts rayon's global pool on first use: once.
        let _ = rayon::current_num_threads();
        let before = allocs();
        for _ in 0..1000 {
            let a = if discrete {
                Actions::Discrete(&disc)
            } else {
                Actions::Continuous(&cont)
            };
            v.step(a, &mut b).unwrap();
            episodes += (0..16).filter(|&i| b.done(i)).count();
        }
        assert_eq!(allocs() - before, 0, "{id}");
        assert!(episodes >= 16, "{id}: resets were exercised too");
    }
}
