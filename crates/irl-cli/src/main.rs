//! The `irl` command line: a thin layer over the `irl`, `irl-gym` and `irl-deep` libraries.
//! Each verb parses its flags, calls the library and writes its outputs atomically.
//! Exit status: 0 on success, 2 on bad input or usage (one line on stderr), 1 otherwise.

use irl_cli::cli::{Cli, Verb};
use irl_cli::{cmd, ui};

use clap::Parser;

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
