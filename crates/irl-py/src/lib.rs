//! `irl._irl`: the Python package's native module, a thin layer over the `irl` crates.
//!
//! Why a layer and not a rewrite: every call lands in the same library functions as the
//! command line (`irl_deep::tabular::fit` for `irl learn`, `irl::plan::soft_plan` for `irl
//! plan`, ...), so Python and the CLI give the same bytes. What this crate adds is only the
//! crossing: numpy arrays in and out (read in place where numpy's layout allows, results
//! handed to numpy without a copy), errors as Python exceptions, the GIL released during long
//! calls, and Ctrl-C (`Progress` polls Python's signal handlers).
//!
//! The Python-facing API (keyword arguments, Gymnasium classes, docs) is `python/irl`.

mod sim;
mod tabular;
mod threads;

pub(crate) use threads::in_pool;

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use pyo3::exceptions::{
    PyFileNotFoundError, PyKeyboardInterrupt, PyOSError, PyRuntimeError, PyValueError,
};
use pyo3::prelude::*;

/// A library error as the Python exception a user expects: bad input → `ValueError`, a
/// missing file → `FileNotFoundError`, Ctrl-C → `KeyboardInterrupt`.
pub(crate) fn py_err(e: irl::Error) -> PyErr {
    match e {
        irl::Error::Invalid(m) => PyValueError::new_err(m),
        irl::Error::Io { ref cause, .. } if cause.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(e.to_string())
        }
        irl::Error::Io { .. } => PyOSError::new_err(e.to_string()),
        irl::Error::Numeric(_) => PyRuntimeError::new_err(e.to_string()),
        irl::Error::Interrupted => PyKeyboardInterrupt::new_err("interrupted"),
    }
}

/// An `anyhow` error from the CLI's parsers: its library error if it holds one, else a
/// `ValueError` (the parsers fail only on bad input).
pub(crate) fn py_anyhow(e: anyhow::Error) -> PyErr {
    let line = format!("{e:#}");
    match e.downcast::<irl::Error>() {
        Ok(irl::Error::Invalid(_)) => PyValueError::new_err(line),
        Ok(inner) => py_err(inner),
        Err(_) => PyValueError::new_err(line),
    }
}

pub(crate) fn bad(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// Progress for a call running without the GIL: a bar on a terminal (none with `quiet`),
/// and Ctrl-C: at most every 50 ms it re-attaches and runs Python's signal handlers; a raised
/// `KeyboardInterrupt` makes [`irl::Progress::interrupted`] true, and the learner stops at its
/// next step.
pub(crate) struct Progress {
    bar: Option<indicatif::ProgressBar>,
    last_poll: Mutex<Instant>,
    interrupted: AtomicBool,
    /// The calling Python thread: only there does `check_signals` run the handlers (from a
    /// worker thread it returns at once, and would use up the poll's 50 ms window).
    caller: std::thread::ThreadId,
}

impl Progress {
    pub(crate) fn new(quiet: bool, what: &str) -> Self {
        let bar = (!quiet && std::io::IsTerminal::is_terminal(&std::io::stderr())).then(|| {
            let b = indicatif::ProgressBar::with_draw_target(
                None,
                indicatif::ProgressDrawTarget::stderr(),
            );
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} {msg}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b.set_prefix(what.to_string());
            b
        });
        Progress {
            bar,
            last_poll: Mutex::new(Instant::now()),
            caller: std::thread::current().id(),
            interrupted: AtomicBool::new(false),
        }
    }

    pub(crate) fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl irl::Progress for Progress {
    fn set_len(&self, len: u64) {
        if let Some(b) = &self.bar {
            b.set_length(len);
        }
    }
    fn inc(&self, n: u64) {
        if let Some(b) = &self.bar {
            b.inc(n);
        }
    }
    fn message(&self, msg: &str) {
        if let Some(b) = &self.bar {
            b.set_message(msg.to_string());
        }
    }
    fn warn(&self, msg: &str) {
        let msg = msg.to_string();
        Python::attach(|py| -> PyResult<()> {
            py.import("warnings")?.call_method1("warn", (msg,))?;
            Ok(())
        })
        .unwrap_or(());
    }
    fn interrupted(&self) -> bool {
        if self.interrupted.load(Ordering::Relaxed) {
            return true;
        }
        if std::thread::current().id() != self.caller {
            return false;
        }
        let Ok(mut last) = self.last_poll.try_lock() else {
            return false;
        };
        if last.elapsed() < Duration::from_millis(50) {
            return false;
        }
        *last = Instant::now();
        let hit = Python::attach(|py| py.check_signals().is_err());
        if hit {
            self.interrupted.store(true, Ordering::Relaxed);
        }
        hit
    }
}

/// Run `f` without the GIL, with a [`Progress`]; its errors as Python exceptions.
pub(crate) fn detached<T: Send>(
    py: Python<'_>,
    quiet: bool,
    what: &str,
    f: impl FnOnce(&Progress) -> irl::Result<T> + Send,
) -> PyResult<T> {
    let progress = Progress::new(quiet, what);
    let out = py.detach(|| {
        in_pool(
            || {
                let r = f(&progress);
                progress.finish();
                r
            },
            // On the calling thread while the work runs on the configured pool's: Ctrl-C.
            || {
                irl::Progress::interrupted(&progress);
            },
        )
    });
    out.map_err(py_err)
}

#[pymodule]
fn _irl(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    tabular::register(m)?;
    sim::register(m)?;
    threads::register(m)?;
    Ok(())
}
