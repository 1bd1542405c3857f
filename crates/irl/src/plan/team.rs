//! A sequence of dependent passes over the states, run by a team of threads that stays
//! together from the first pass to the last.
//!
//! Why: a 32×32 gradient is 100 passes of ~10 µs. Forking and joining rayon's workers for
//! each pass cost a third of the time on two cores. Here the threads claim chunks in order
//! from one counter, and a chunk of pass k waits only until every chunk of pass k − 1 is
//! done (a second counter): one cache line per chunk instead of a fork and a join per pass.
//! A thread that finds no partner does every chunk itself, so nothing waits on a thread that
//! never came; each chunk's numbers are computed alone, so the team's size never changes
//! them.
//!
//! When other work shares the cores, a chunk may be claimed by a thread that is then off the
//! CPU, and every pass after it waits for a time slice: maxent on the tour's world at a load
//! of 3 on 2 cores took 30 s with the team against 3 s on one thread (1.9 s with the team when
//! idle). So each call measures its time per chunk, and the next call runs as a team or
//! alone, whichever has been faster lately, trying the other one every [`EXPLORE`] calls.

use std::marker::PhantomData;
use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::Instant;

/// Every this many calls, the mode that has been slower lately runs once, to see whether the
/// machine's load has changed.
pub(crate) const EXPLORE: usize = 64;

/// Recent seconds per chunk of the team's calls and of the calls run alone (f64 bits, 0: none
/// yet; an average with weight 1/8 on the newest), and the number of calls.
static TEAM_SECS: AtomicU64 = AtomicU64::new(0);
static ALONE_SECS: AtomicU64 = AtomicU64::new(0);
static CALLS: AtomicUsize = AtomicUsize::new(0);

/// Whether this call should run as a team: the faster mode lately, the other one every
/// [`EXPLORE`] calls, the team first and then once alone when nothing is known yet.
fn choose_team() -> bool {
    let k = CALLS.fetch_add(1, Ordering::Relaxed);
    let (team, alone) = (
        f64::from_bits(TEAM_SECS.load(Ordering::Relaxed)),
        f64::from_bits(ALONE_SECS.load(Ordering::Relaxed)),
    );
    if team == 0.0 {
        return true;
    }
    if alone == 0.0 {
        return false;
    }
    (team <= alone) != k.is_multiple_of(EXPLORE)
}

fn record(cell: &AtomicU64, secs_per_chunk: f64) {
    let old = f64::from_bits(cell.load(Ordering::Relaxed));
    let new = if old == 0.0 {
        secs_per_chunk
    } else {
        old + (secs_per_chunk - old) / 8.0
    };
    cell.store(new.max(f64::MIN_POSITIVE).to_bits(), Ordering::Relaxed);
}

/// Run `body(pass, chunk)` for every pass in order and every chunk of it, on up to
/// `rayon::current_num_threads()` threads. All chunks of a pass may run at once; a pass
/// starts after the previous one has ended (its writes are then visible to every thread).
pub(crate) fn run_passes<F>(n_passes: usize, n_chunks: usize, body: &F)
where
    F: Fn(usize, usize) + Sync,
{
    let total = n_passes * n_chunks;
    let claimed = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let work = || {
        loop {
            let id = claimed.fetch_add(1, Ordering::Relaxed);
            if id >= total {
                return;
            }
            let ready = id / n_chunks * n_chunks;
            let mut spins = 0u32;
            while done.load(Ordering::Acquire) < ready {
                if failed.load(Ordering::Relaxed) {
                    return;
                }
                spins += 1;
                // A short spin, then yield: when other processes share the cores, the chunk
                // waited for may be on a thread that is off the CPU. (Four gradients at once
                // on two cores: 0.8–1.1 s with 2^7 spins, 1.1–1.4 s with 2^12.)
                if spins < 1 << 7 {
                    std::hint::spin_loop();
                } else {
                    std::thread::yield_now();
                }
            }
            // A panicking chunk never counts as done: tell the others not to wait for it.
            let guard = FailOnUnwind(&failed);
            body(id / n_chunks, id % n_chunks);
            std::mem::forget(guard);
            done.fetch_add(1, Ordering::Release);
        }
    };
    let helpers = rayon::current_num_threads().min(n_chunks).saturating_sub(1);
    if helpers == 0 || total == 0 {
        return work();
    }
    let (team, t0) = (choose_team(), Instant::now());
    if team {
        rayon::scope(|s| {
            for _ in 0..helpers {
                s.spawn(|_| work());
            }
            work();
        });
    } else {
        work();
    }
    let per_chunk = t0.elapsed().as_secs_f64() / total as f64;
    record(if team { &TEAM_SECS } else { &ALONE_SECS }, per_chunk);
}

struct FailOnUnwind<'a>(&'a AtomicBool);

impl Drop for FailOnUnwind<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// A buffer that the chunks of one pass write in disjoint pieces and later passes read.
pub(crate) struct Shared<'a> {
    ptr: *mut f64,
    len: usize,
    _buf: PhantomData<&'a mut [f64]>,
}

// SAFETY: access goes through the unsafe methods below, whose callers keep the pieces that
// threads write at once disjoint, and read only what earlier passes wrote.
unsafe impl Send for Shared<'_> {}
// SAFETY: as for Send: shared references only reach the buffer through those methods.
unsafe impl Sync for Shared<'_> {}

impl<'a> Shared<'a> {
    pub fn new(buf: &'a mut [f64]) -> Shared<'a> {
        Shared {
            ptr: buf.as_mut_ptr(),
            len: buf.len(),
            _buf: PhantomData,
        }
    }

    /// # Safety
    /// No other thread reads or writes `r` until the current pass ends.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn write(&self, r: Range<usize>) -> &mut [f64] {
        assert!(
            r.start <= r.end && r.end <= self.len,
            "{r:?} within {}",
            self.len
        );
        // SAFETY: in bounds (asserted); exclusive by the caller's promise.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(r.start), r.len()) }
    }

    /// # Safety
    /// No thread writes `r` during the current pass.
    pub unsafe fn read(&self, r: Range<usize>) -> &[f64] {
        assert!(
            r.start <= r.end && r.end <= self.len,
            "{r:?} within {}",
            self.len
        );
        // SAFETY: in bounds (asserted); not written concurrently by the caller's promise.
        unsafe { std::slice::from_raw_parts(self.ptr.add(r.start), r.len()) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passes_see_the_previous_pass_whole() {
        // x_{k+1}(i) = x_k(i − 1) + x_k(i + 1) (a pass reads its neighbours' chunks)
        let (n, chunk, passes) = (4096, 256, 60);
        let n_chunks = n / chunk;
        let mut buf = vec![0.0; 2 * n];
        buf[n / 2] = 1.0;
        let mut want = buf[..n].to_vec();
        for _ in 0..passes {
            let mut next = vec![0.0; n];
            for i in 0..n {
                next[i] = want[(i + n - 1) % n] + want[(i + 1) % n];
            }
            want = next.iter().map(|x| x * 0.5).collect();
        }
        let x = Shared::new(&mut buf);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(4)
            .build()
            .unwrap();
        pool.install(|| {
            run_passes(passes, n_chunks, &|k, c| {
                let (from, to) = (k % 2 * n, (k + 1) % 2 * n);
                // SAFETY: pass k reads slot k mod 2 whole and writes its chunk of the other.
                let (src, dst) = unsafe {
                    (
                        x.read(from..from + n),
                        x.write(to + c * chunk..to + (c + 1) * chunk),
                    )
                };
                for (j, y) in dst.iter_mut().enumerate() {
                    let i = c * chunk + j;
                    *y = 0.5 * (src[(i + n - 1) % n] + src[(i + 1) % n]);
                }
            })
        });
        let got = &buf[passes % 2 * n..][..n];
        assert_eq!(got, &want[..]);
    }

    #[test]
    fn a_panicking_chunk_stops_the_team() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            pool.install(|| {
                run_passes(10, 4, &|k, c| {
                    if k == 3 && c == 1 {
                        panic!("chunk failed");
                    }
                })
            })
        }));
        assert!(r.is_err());
    }
}
