//! The `irl` command line's verbs as a library: the `irl` binary parses its flags with them,
//! and the Python package reuses the parsers whose settings it shares with the command line
//! (the benchmark worlds' flags).

pub mod cli;
pub mod cmd;
pub mod plot;
pub mod ui;
