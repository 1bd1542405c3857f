//! The `irl` command's clap tree: its global flags and its verbs. It lives in the library, not
//! in `main.rs`, so that the tests can walk the same tree the binary parses with (the
//! command-line reference and the man pages are rendered from it: `tests/cli_reference.rs`).

use clap::{Parser, Subcommand};

use crate::cmd;

/// Inverse reinforcement learning: learn the reward that explains demonstrated behaviour.
#[derive(Parser)]
#[command(name = "irl", version)]
pub struct Cli {
    /// No progress bars or warnings on stderr.
    #[arg(long, global = true)]
    pub quiet: bool,
    /// The verb and its flags.
    #[command(subcommand)]
    pub verb: Verb,
}

/// The verbs of `irl` (docs/interfaces.md §7), each with its own flags.
#[derive(Subcommand)]
pub enum Verb {
    /// Write a benchmark MDP (gridworld, objectworld, random).
    Env(cmd::env::Args),
    /// Soft planning (control as inference): V, Q, π, occupancy.
    Plan(cmd::plan::Args),
    /// Sample demonstrations on a tabular MDP from a (bounded, fallible) teacher.
    Demos(cmd::demos::Args),
    /// Learn a reward (tabular IRL) or a policy (adversarial imitation, behaviour cloning).
    Learn(cmd::learn::Args),
    /// Score a learned tabular reward: EVD, reward correlation, feature gap, likelihood.
    Eval(cmd::eval::Args),
    /// Step a Gymnasium simulator from a given state through given actions.
    Simulate(cmd::simulate::Args),
    /// Reinforcement learning on a simulator's true reward (PPO, TRPO).
    Train(cmd::train::Args),
    /// Demonstrations from a policy on a simulator.
    Rollout(cmd::rollout::Args),
    /// Mean and spread of a policy's return on a simulator.
    Evaluate(cmd::evaluate::Args),
    /// Pictures: reward heatmaps, learning curves, visitation.
    Plot(cmd::plot::Args),
    /// The end-to-end tour on built-in defaults, with plots and a report.
    Tour(cmd::tour::Args),
}
