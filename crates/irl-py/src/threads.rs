//! `irl.set_num_threads` / `irl.get_num_threads`: the rayon pool the extension computes on.
//!
//! Why a pool of our own: rayon's global pool is sized once per process (RAYON_NUM_THREADS, or
//! one thread per core), and a Python process running many calls side by side (a Ray trial
//! given one CPU) must be able to ask for fewer. Every entry point that computes runs through
//! [`in_pool`], so one setting covers them all. Results do not depend on the thread count (the
//! crates reduce in a fixed order).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyInt};

/// The configured pool; `None`: rayon's global pool.
static POOL: Mutex<Option<Arc<rayon::ThreadPool>>> = Mutex::new(None);

fn pool() -> Option<Arc<rayon::ThreadPool>> {
    POOL.lock().unwrap_or_else(|p| p.into_inner()).clone()
}

/// Sets `done` and wakes the waiting thread when dropped, on return or on a panic.
struct Done<'a> {
    done: &'a AtomicBool,
    waiter: std::thread::Thread,
}

impl Drop for Done<'_> {
    fn drop(&mut self) {
        self.done.store(true, Ordering::Release);
        self.waiter.unpark();
    }
}

/// Run `f` on the configured pool (`irl.set_num_threads`), or here on rayon's global pool
/// when none is set. With a pool, `f` runs on one of its threads while this thread calls
/// `wait` about every 50 ms until `f` ends (the caller polls Python's signal handlers there,
/// which run only on the calling thread). A panic in `f` is re-raised here.
pub(crate) fn in_pool<T: Send>(f: impl FnOnce() -> T + Send, mut wait: impl FnMut()) -> T {
    let Some(pool) = pool().filter(|p| p.current_thread_index().is_none()) else {
        // No pool, or already on one of its threads (a user's environment calling irl from
        // inside a run): here.
        return f();
    };
    let done = AtomicBool::new(false);
    let slot: Mutex<Option<T>> = Mutex::new(None);
    let waiter = std::thread::current();
    pool.in_place_scope(|s| {
        let (done, slot) = (&done, &slot);
        s.spawn(move |_| {
            let _done = Done { done, waiter };
            let r = f();
            *slot.lock().unwrap_or_else(|p| p.into_inner()) = Some(r);
        });
        while !done.load(Ordering::Acquire) {
            wait();
            std::thread::park_timeout(Duration::from_millis(50));
        }
    });
    // in_place_scope re-raised a panic of `f`; otherwise the slot is full.
    slot.into_inner()
        .unwrap_or_else(|p| p.into_inner())
        .expect("the pool's task stored its result")
}

/// Use `n` threads for irl's parallel work in this process (`None`: rayon's global pool,
/// sized by RAYON_NUM_THREADS or one thread per core). Results are the same bytes whatever
/// the count.
#[pyfunction]
#[pyo3(signature = (n))]
fn set_num_threads(n: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
    let Some(n) = n else {
        *POOL.lock().unwrap_or_else(|p| p.into_inner()) = None;
        return Ok(());
    };
    let count = if n.is_instance_of::<PyInt>() && !n.is_instance_of::<PyBool>() {
        n.extract::<i64>().ok().filter(|&v| v >= 1)
    } else {
        None
    };
    let Some(count) = count.and_then(|v| usize::try_from(v).ok()) else {
        let shown = n.repr().map(|r| r.to_string()).unwrap_or_default();
        return Err(PyValueError::new_err(format!(
            "set_num_threads: n = {shown}: expected an int >= 1, or None for rayon's global pool"
        )));
    };
    let built = rayon::ThreadPoolBuilder::new()
        .num_threads(count)
        .thread_name(|i| format!("irl-{i}"))
        .build()
        .map_err(|e| PyValueError::new_err(format!("set_num_threads: n = {count}: {e}")))?;
    *POOL.lock().unwrap_or_else(|p| p.into_inner()) = Some(Arc::new(built));
    Ok(())
}

/// The number of threads irl's parallel work uses: that of the pool `set_num_threads` set,
/// else of rayon's global pool.
#[pyfunction]
fn get_num_threads() -> usize {
    match pool() {
        Some(p) => p.install(rayon::current_num_threads),
        None => rayon::current_num_threads(),
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(set_num_threads, m)?)?;
    m.add_function(wrap_pyfunction!(get_num_threads, m)?)?;
    Ok(())
}
