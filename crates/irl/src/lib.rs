//! `irl`: inverse reinforcement learning on tabular MDPs.
//!
//! The modules follow the lecture's data path, one way:
//!
//! ```text
//! problem ──► demonstrations ──► learner ──► reward ──► planner ──► policy ──► metrics
//!  (mdp, worlds)   (demos)        (learn)                 (plan)                 (metrics)
//! ```
//!
//! Simulators live in `irl-gym`, neural networks, RL and adversarial imitation in `irl-deep`,
//! the command line in `irl-cli`.

#[macro_use]
mod multiversion;
pub mod demos;
pub mod error;
pub mod io;
pub mod learn;
pub mod mdp;
pub mod mem;
pub mod metrics;
pub mod plan;
pub mod progress;
pub mod worlds;

pub use error::{Error, Result};
pub use mdp::{Features, Mdp, Transitions};
pub use progress::{NoProgress, Progress};
