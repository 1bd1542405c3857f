//! What the user sees: progress bars on stderr (hidden when stderr is not a terminal or with
//! `--quiet`), warnings, and the one-line error with its exit status.

use std::io::IsTerminal;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressStyle};

/// Settings shared by every verb.
pub struct Ui {
    /// `--quiet`: no progress bars, notes or warnings.
    pub quiet: bool,
}

impl Ui {
    /// Settings from `--quiet`.
    pub fn new(quiet: bool) -> Self {
        Ui { quiet }
    }

    /// A progress bar of `len` units labelled `what`; hidden when quiet or not a terminal.
    pub fn bar(&self, len: u64, what: &str) -> Bar {
        let pb = if self.quiet || !std::io::stderr().is_terminal() {
            ProgressBar::hidden()
        } else {
            let pb = ProgressBar::new(len);
            pb.set_style(
                ProgressStyle::with_template(
                    "{prefix:>10} [{elapsed_precise}] {wide_bar} {pos}/{len} ({eta}) {msg}",
                )
                .expect("static template")
                .progress_chars("=> "),
            );
            pb.enable_steady_tick(Duration::from_millis(200));
            pb
        };
        pb.set_prefix(what.to_string());
        Bar {
            pb,
            quiet: self.quiet,
        }
    }

    /// A note on stderr (unless quiet).
    pub fn note(&self, msg: &str) {
        if !self.quiet {
            eprintln!("irl: {msg}");
        }
    }

    /// A warning on stderr (unless quiet).
    pub fn warn(&self, msg: &str) {
        if !self.quiet {
            eprintln!("irl: warning: {msg}");
        }
    }
}

/// A progress bar that the library reports into.
pub struct Bar {
    pb: ProgressBar,
    quiet: bool,
}

impl Bar {
    /// Clear the bar from the terminal.
    pub fn finish(&self) {
        self.pb.finish_and_clear();
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        self.pb.finish_and_clear();
    }
}

impl irl::Progress for Bar {
    fn set_len(&self, len: u64) {
        self.pb.set_length(len);
    }
    fn inc(&self, n: u64) {
        self.pb.inc(n);
    }
    fn message(&self, msg: &str) {
        self.pb.set_message(msg.to_string());
    }
    fn warn(&self, msg: &str) {
        if !self.quiet {
            self.pb.suspend(|| eprintln!("irl: warning: {msg}"));
        }
    }
}

/// A bad-input error raised by the CLI itself (an inconsistent flag, say): exit status 2.
pub fn bad_input(msg: impl Into<String>) -> anyhow::Error {
    irl::Error::invalid(msg).into()
}

/// Print `e` as one line on stderr and return the exit status: 2 for bad input, 1 otherwise.
pub fn report(e: &anyhow::Error) -> i32 {
    eprintln!("irl: error: {e:#}");
    let bad = e.chain().any(|c| {
        c.downcast_ref::<irl::Error>()
            .is_some_and(irl::Error::is_bad_input)
            || c.downcast_ref::<BadInput>().is_some()
    });
    if bad { 2 } else { 1 }
}

/// Marker for bad input from crates other than `irl` (wrap their errors in it).
#[derive(Debug)]
pub struct BadInput(pub String);

impl std::fmt::Display for BadInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BadInput {}
