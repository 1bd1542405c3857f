//! A sequence of dependent passes over the states, run by a team of threads that stays
//! together from the first pass to the last.
//!
//! Why: a gradient on a small grid is a hundred short passes, and forking and joining
//! rayon's workers for each pass costs a large share of its time (docs/design/defaults.md).
//! Here the threads claim chunks in order from one counter, and a chunk of pass k waits only
//! until every chunk of pass k − 1 is done (a second counter): one cache line per chunk
//! instead of a fork and a join per pass. A thread that finds no partner does every chunk
//! itself, so nothing waits on a thread that never came; each chunk's numbers are computed
//! alone, so the team's size never changes them.
//!
//! When other work shares the cores, a chunk may be claimed by a thread that is then off the
//! CPU, and every pass after it waits for a time slice: under load a team can be many times
//! slower than one thread, idle it is faster (docs/design/defaults.md). So each call measures
//! its time per chunk, and the next call runs as a team or alone, whichever has been faster
//! lately, trying the other one every [`EXPLORE`] calls.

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
                // waited for may be on a thread that is off the CPU (a longer spin was slower
                // under load; docs/design/defaults.md).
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
///
/// Each access names the pass and chunk it is made from ([`At`]). Builds with debug
/// assertions (and this crate's tests) log the accesses of the current pass and panic on one
/// that breaks the promise of [`Shared::write`] / [`Shared::read`]: a range that one chunk
/// writes while another chunk of the same pass reads or writes any part of it. Passes are
/// separated by [`run_passes`]' barrier, so the log only holds the current pass.
pub(crate) struct Shared<'a> {
    ptr: *mut f64,
    len: usize,
    _buf: PhantomData<&'a mut [f64]>,
    #[cfg(any(debug_assertions, test))]
    log: std::sync::Mutex<Vec<Access>>,
}

/// Where an access comes from: (pass, chunk), the arguments of [`run_passes`]' body.
pub(crate) type At = (usize, usize);

#[cfg(any(debug_assertions, test))]
struct Access {
    at: At,
    range: Range<usize>,
    write: bool,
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
            #[cfg(any(debug_assertions, test))]
            log: std::sync::Mutex::new(Vec::new()),
        }
    }

    /// The bounds always; the promise of `write` / `read` in checked builds.
    fn check(&self, at: At, r: &Range<usize>, write: bool) {
        assert!(
            r.start <= r.end && r.end <= self.len,
            "{r:?} within {}",
            self.len
        );
        #[cfg(any(debug_assertions, test))]
        {
            let mut log = self.log.lock().unwrap_or_else(|e| e.into_inner());
            // Every access of an earlier pass happened before the barrier that began this one.
            log.retain(|a| a.at.0 == at.0);
            let clash = log.iter().find(|a| {
                a.at.1 != at.1
                    && (a.write || write)
                    && a.range.start < r.end
                    && r.start < a.range.end
            });
            if let Some(a) = clash {
                panic!(
                    "pass {}: chunk {} {} {r:?} while chunk {} {} {:?}",
                    at.0,
                    at.1,
                    if write { "writes" } else { "reads" },
                    a.at.1,
                    if a.write { "writes" } else { "reads" },
                    a.range
                );
            }
            log.push(Access {
                at,
                range: r.clone(),
                write,
            });
        }
        #[cfg(not(any(debug_assertions, test)))]
        let _ = (at, write);
    }

    /// The piece `r` to write, from chunk `at.1` of pass `at.0`.
    ///
    /// # Safety
    /// No other chunk of the pass reads or writes any part of `r` (checked in debug builds).
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn write(&self, at: At, r: Range<usize>) -> &mut [f64] {
        self.check(at, &r, true);
        // SAFETY: in bounds (checked); exclusive by the caller's promise.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(r.start), r.len()) }
    }

    /// The piece `r` to read, from chunk `at.1` of pass `at.0`.
    ///
    /// # Safety
    /// No other chunk of the pass writes any part of `r` (checked in debug builds).
    pub unsafe fn read(&self, at: At, r: Range<usize>) -> &[f64] {
        self.check(at, &r, false);
        // SAFETY: in bounds (checked); not written concurrently by the caller's promise.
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
                        x.read((k, c), from..from + n),
                        x.write((k, c), to + c * chunk..to + (c + 1) * chunk),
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
    fn checked_builds_catch_a_broken_promise() {
        let mut buf = vec![0.0; 64];
        let x = Shared::new(&mut buf);
        // SAFETY: nothing runs concurrently here; the check must refuse the second access.
        unsafe {
            x.write((0, 0), 0..32);
            x.read((0, 0), 16..24); // the chunk's own piece
            x.read((0, 1), 32..64);
            x.read((0, 2), 40..48); // two chunks may read one piece
            x.write((1, 1), 0..8); // a new pass: the last one's pieces are free again
        }
        for (at, r, write) in [((1, 2), 4..12, false), ((1, 3), 7..9, true)] {
            let got = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| unsafe {
                // SAFETY: as above; refused before any access.
                if write {
                    x.write(at, r);
                } else {
                    x.read(at, r);
                }
            }));
            assert!(got.is_err());
        }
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
