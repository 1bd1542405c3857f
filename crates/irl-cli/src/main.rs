//! The `irl` command line: a thin layer over the `irl`, `irl-gym` and `irl-deep` libraries.
//! Each verb parses its flags, calls the library and writes its outputs atomically.
//! Exit status: 0 on success, 2 on bad input or usage (one line on stderr), 1 otherwise.

use irl_cli::{cmd, ui};

use clap::{Parser, Subcommand};

/// Inverse reinforcement learning: learn the reward that explains demonstrated behaviour.
#[derive(Parser)]
#[command(name = "irl", version)]
struct Cli {
    /// No progress bars or warnings on stderr.
    #[arg(long, global = true)]
    quiet: bool,
    #[command(subcommand)]
    verb: Verb,
}

#[derive(Subcommand)]
enum Verb {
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

/// Parse the command line; a usage error is one line on stderr and exit 2 (help and version
/// print as clap prints them).
fn parse() -> Cli {
    use clap::error::ErrorKind;
    match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) => {
            e.exit()
        }
        Err(e) if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => e.exit(),
        Err(e) => {
            let text = e.render().to_string();
            let first = text
                .lines()
                .find(|l| !l.trim().is_empty())
                .unwrap_or("error: bad usage");
            eprintln!("irl: {}", first.trim_start_matches("error: "));
            std::process::exit(2);
        }
    }
}

fn main() {
    let cli = parse();
    let ui = ui::Ui::new(cli.quiet);
    let result = match cli.verb {
        Verb::Env(a) => cmd::env::run(a, &ui),
        Verb::Plan(a) => cmd::plan::run(a, &ui),
        Verb::Demos(a) => cmd::demos::run(a, &ui),
        Verb::Learn(a) => cmd::learn::run(a, &ui),
        Verb::Eval(a) => cmd::eval::run(a, &ui),
        Verb::Simulate(a) => cmd::simulate::run(a, &ui),
        Verb::Train(a) => cmd::train::run(a, &ui),
        Verb::Rollout(a) => cmd::rollout::run(a, &ui),
        Verb::Evaluate(a) => cmd::evaluate::run(a, &ui),
        Verb::Plot(a) => cmd::plot::run(a, &ui),
        Verb::Tour(a) => cmd::tour::run(a, &ui),
    };
    if let Err(e) = result {
        std::process::exit(ui::report(&e));
    }
}
