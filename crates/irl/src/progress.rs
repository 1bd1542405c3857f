//! Progress reporting without printing: long library calls report through [`Progress`];
//! the CLI turns it into a progress bar, tests pass [`NoProgress`].

/// Receives progress from long computations. Implementations must be cheap and thread-safe.
pub trait Progress: Sync {
    /// The total amount of work, in the caller's units (iterations, steps).
    fn set_len(&self, _len: u64) {}
    /// `n` more units are done.
    fn inc(&self, _n: u64) {}
    /// A short status (a running loss, a mean return).
    fn message(&self, _msg: &str) {}
    /// A warning the user must see (the CLI prints it on stderr).
    fn warn(&self, _msg: &str) {}
    /// Whether the caller asked to stop (Python's Ctrl-C). Long loops ask at every step
    /// through [`Progress::check`] and stop with [`crate::Error::Interrupted`], writing
    /// nothing.
    fn interrupted(&self) -> bool {
        false
    }
    /// `Err(Interrupted)` once [`Progress::interrupted`].
    fn check(&self) -> crate::Result<()> {
        if self.interrupted() {
            Err(crate::Error::Interrupted)
        } else {
            Ok(())
        }
    }
}

/// Reports nothing.
pub struct NoProgress;

impl Progress for NoProgress {}
