//! `irl-deep`: the neural parts of `irl` (MLP, policies, PPO, TRPO, adversarial imitation).

pub mod adversarial;
pub mod bc;
pub mod checkpoint;
pub mod dagger;
pub mod deep_maxent;
pub mod expert;
pub mod netfile;
pub mod nn;
pub mod policy;
pub mod rl;
pub mod settings;
pub mod sqil;
pub mod tabular;
