//! Evaluation of the policy being trained (Stable-Baselines3's `EvalCallback`): every so
//! often the current policy runs deterministic episodes on seeds of its own, through the
//! observation normaliser frozen at that moment — exactly the file a save there would write.
//!
//! Why: the training curve (the mean return of the last 100 sampled episodes) mixes policies
//! and draws actions; the saved file acts on its mean. The two can disagree widely (a
//! Hopper-v5 case: docs/design/defaults.md), so the log and the result line report what the
//! file does.

use irl::Result;

use crate::policy::Policy;
use crate::rl::run_episodes;

/// The seed of the evaluation episodes of a run with `seed`: episode e resets from stream e
/// of it ([`run_episodes`]), apart from the training environments' streams of `seed`.
pub fn eval_seed(seed: u64) -> u64 {
    seed ^ 0xe7a1_0000_0000_0000
}

/// Whether evaluation `k` of `evaluations`, evenly spaced over `n_updates` updates, falls
/// after update `k` (0-based): the last always does, and at most one per update.
pub fn is_due(k: u64, n_updates: u64, evaluations: usize) -> bool {
    if evaluations == 0 || n_updates == 0 {
        return false;
    }
    let e = evaluations as u128;
    let (k, n) = (k as u128, n_updates as u128);
    (k + 1) * e / n > k * e / n
}

/// Mean and standard deviation of the return of `episodes` deterministic episodes of
/// `policy` (through its own normaliser, as a saved file acts) on `env_id`, from
/// [`eval_seed`] of `seed`.
pub fn evaluate(policy: &Policy, env_id: &str, episodes: usize, seed: u64) -> Result<(f64, f64)> {
    Ok(run_episodes(policy, env_id, episodes, eval_seed(seed), true)?.mean_std_return())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn evaluations_are_evenly_spaced_and_the_last_is_at_the_end() {
        let due = |n: u64, e: usize| (0..n).filter(|&k| is_due(k, n, e)).collect::<Vec<_>>();
        assert_eq!(due(10, 5), vec![1, 3, 5, 7, 9]);
        assert_eq!(due(10, 20), (0..10).collect::<Vec<_>>());
        assert_eq!(due(7, 1), vec![6]);
        assert_eq!(due(977, 20).len(), 20);
        assert_eq!(*due(977, 20).last().unwrap(), 976);
        assert!(due(10, 0).is_empty());
    }
}
