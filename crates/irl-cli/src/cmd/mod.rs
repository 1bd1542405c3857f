//! One file per verb: its clap arguments and a `run` that calls the library.

pub mod demos;
pub mod env;
pub mod eval;
pub mod evaluate;
pub mod learn;
pub mod learn_imitation;
pub mod learn_tabular;
pub mod plan;
pub mod plot;
pub mod rollout;
pub mod settings;
pub mod simulate;
pub mod tour;
pub mod train;
