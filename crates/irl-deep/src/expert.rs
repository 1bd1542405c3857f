//! Demonstrations on a simulator: the teacher's trajectories as aligned transition rows
//! (s, a, s', terminal), checked against the environment's spaces, and the statistics that
//! normalise a learner's inputs. Every imitation learner reads them: behaviour cloning,
//! DAgger, GAIL and AIRL.

use ndarray::{Array2, ArrayView2};

use irl::demos::{Actions, Trajectories};
use irl::{Error, Result};
use irl_gym::{Env, Space};

use crate::policy::ObsNormalizer;

/// The demonstrations as aligned transition rows (s, a, s', terminal).
#[derive(Clone, Debug)]
pub struct ExpertData {
    /// `(n, obs_dim)` raw observations s_t.
    pub obs: Array2<f64>,
    /// `(n, act_dim)` actions (discrete: the index as f64).
    pub acts: Array2<f64>,
    /// `(n, obs_dim)` the observation the step reached.
    pub next_obs: Array2<f64>,
    /// Whether s' is a true termination: the last step of a trajectory flagged `terminal`
    /// that did not end at the time limit (see [`expert_data`]).
    pub terminal: Vec<bool>,
    /// The trajectory's length at its terminal row, else 0.
    pub episode_len: Vec<usize>,
    /// The environment's time limit.
    pub time_limit: usize,
    /// Number of trajectories.
    pub n_traj: usize,
    /// How the terminations were told from the other ends (see [`TerminalTest`]).
    pub termination_rule: &'static str,
}

/// How a demonstration's end is known to be a termination (a fall, a goal) rather than a
/// time limit or a cut, which get no absorbing state.
///
/// imitation's and Stable-Baselines3's `terminal` (their `done`) flags every end, and a length
/// short of the time limit does not tell either: a file cut to its first 200 steps ends short
/// of it everywhere without one fall. So the file's own `terminated` key decides when it has
/// one; else the task's termination test on the last observation; an environment without such
/// a test needs the caller to say which rule holds.
#[derive(Clone, Copy)]
pub enum TerminalTest<'a> {
    /// The environment's test on an observation (the built-in simulators).
    Observation(&'a dyn Fn(&[f64]) -> bool),
    /// No test: every trajectory flagged `terminal` terminated.
    Flags,
    /// No test: none terminated.
    Never,
    /// No test and no rule given: only a file with the `terminated` key is taken.
    Unknown,
}

impl ExpertData {
    /// A hash of every value (for checkpoints: a run resumes on the data it started on).
    pub fn fingerprint(&self) -> u64 {
        let bits = |a: &Array2<f64>| a.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        crate::checkpoint::fingerprint(
            bits(&self.obs)
                .into_iter()
                .chain(bits(&self.acts))
                .chain(bits(&self.next_obs))
                .chain(self.terminal.iter().map(|&t| u64::from(t)))
                .chain(self.episode_len.iter().map(|&l| l as u64))
                .chain([self.time_limit as u64, self.n_traj as u64]),
        )
    }

    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.terminal.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.terminal.is_empty()
    }
    /// Number of trajectories that ended by termination.
    pub fn n_terminated(&self) -> usize {
        self.terminal.iter().filter(|t| **t).count()
    }

    /// The frozen input normaliser of BC's policy and of the discriminators: the
    /// observations' statistics ([`obs_normalizer_of`]).
    pub fn obs_normalizer(&self) -> ObsNormalizer {
        obs_normalizer_of(self.obs.view())
    }
}

/// Mean and std (√(var + 1e-8), as `RunningObsNorm::frozen`) of the rows of `obs`.
pub fn obs_normalizer_of(obs: ArrayView2<'_, f64>) -> ObsNormalizer {
    let n = obs.nrows().max(1) as f64;
    let d = obs.ncols();
    let mut mean = vec![0.0; d];
    let mut var = vec![0.0; d];
    for r in obs.rows() {
        for j in 0..d {
            mean[j] += r[j] / n;
        }
    }
    for r in obs.rows() {
        for j in 0..d {
            var[j] += (r[j] - mean[j]).powi(2) / n;
        }
    }
    let std = var.iter().map(|v| (v + 1e-8).sqrt()).collect();
    ObsNormalizer { mean, std }
}

/// The demonstrations of `demos` as transitions, after checking them against the simulator's
/// observation space (width) and action space (kind, width, range). Errors are
/// [`Error::Invalid`] naming the file, the key and the first offending row.
///
/// Terminations ([`TerminalTest`]): the file's `terminated` key when it has one (a trajectory
/// it marks terminated must end in a terminal observation); else a trajectory flagged
/// `terminal` terminated when its last observation satisfies the environment's termination
/// test ([`Env::terminates_at`]). The others were truncated, and get no absorbing state.
pub fn expert_data(demos: &Trajectories, env: &dyn Env) -> Result<ExpertData> {
    expert_data_for(
        demos,
        &env.observation_space(),
        &env.action_space(),
        env.max_episode_steps(),
        TerminalTest::Observation(&|o| env.terminates_at(o)),
    )
}

/// [`expert_data`] for an environment known by its spaces, time limit and [`TerminalTest`]
/// (a user's Gymnasium environment has no test: [`TerminalTest::Flags`],
/// [`TerminalTest::Never`] or [`TerminalTest::Unknown`]).
pub fn expert_data_for(
    demos: &Trajectories,
    obs_space: &Space,
    act_space: &Space,
    time_limit: usize,
    test: TerminalTest<'_>,
) -> Result<ExpertData> {
    let src = demos.source();
    let obs_dim = obs_space.dim();
    let first = demos
        .obs_rows(0)
        .ok_or_else(|| Error::invalid(format!("{src}: key `obs`: tabular state indices, but the environment needs observation vectors of width {obs_dim}")))?;
    if first.ncols() != obs_dim {
        return Err(Error::invalid(format!(
            "{src}: key `obs`: observations of width {}, but the environment's have width {obs_dim}",
            first.ncols()
        )));
    }
    let act_dim = act_space.dim();
    match (demos.actions(), act_space) {
        (Actions::Discrete(a), Space::Discrete { n }) => {
            if let Some((i, v)) = a.iter().enumerate().find(|(_, v)| **v >= *n) {
                return Err(Error::invalid(format!(
                    "{src}: key `acts`: index {i}: action {v}, but the environment has {n} actions (0..{})",
                    n - 1
                )));
            }
        }
        (Actions::Continuous(m), Space::Box { low, high }) => {
            if m.ncols() != act_dim {
                return Err(Error::invalid(format!(
                    "{src}: key `acts`: actions of width {}, but the environment's have width {act_dim}",
                    m.ncols()
                )));
            }
            for (i, r) in m.rows().into_iter().enumerate() {
                for j in 0..act_dim {
                    // f32-stored bounds: allow their rounding.
                    let tol = 1e-6 * (1.0 + low[j].abs().max(high[j].abs()));
                    if r[j] < low[j] - tol || r[j] > high[j] + tol {
                        return Err(Error::invalid(format!(
                            "{src}: key `acts`: index {i}: component {j} is {}, outside the action range [{}, {}]",
                            r[j], low[j], high[j]
                        )));
                    }
                }
            }
        }
        (Actions::Discrete(_), Space::Box { .. }) => {
            return Err(Error::invalid(format!(
                "{src}: key `acts`: integer (discrete) actions, but the environment's actions are continuous of width {act_dim}"
            )));
        }
        (Actions::Continuous(_), Space::Discrete { n }) => {
            return Err(Error::invalid(format!(
                "{src}: key `acts`: real (continuous) actions, but the environment has {n} discrete actions"
            )));
        }
    }
    let (ended, termination_rule) = terminations(demos, test)?;
    let n: usize = demos.n_actions_total();
    let mut obs = Array2::zeros((n, obs_dim));
    let mut next_obs = Array2::zeros((n, obs_dim));
    let mut acts = Array2::zeros((n, act_dim));
    let mut terminal = vec![false; n];
    let mut episode_len = vec![0; n];
    let mut k = 0;
    for (i, &ends_terminated) in ended.iter().enumerate() {
        let o = demos.obs_rows(i).expect("vector observations");
        let t = demos.len_of(i);
        obs.slice_mut(ndarray::s![k..k + t, ..])
            .assign(&o.slice(ndarray::s![..t, ..]));
        next_obs
            .slice_mut(ndarray::s![k..k + t, ..])
            .assign(&o.slice(ndarray::s![1.., ..]));
        match demos.discrete_actions(i) {
            Some(a) => {
                for (r, &v) in a.iter().enumerate() {
                    acts[[k + r, 0]] = v as f64;
                }
            }
            None => acts
                .slice_mut(ndarray::s![k..k + t, ..])
                .assign(&demos.act_rows(i).expect("continuous actions")),
        }
        if t > 0 && ends_terminated {
            terminal[k + t - 1] = true;
            episode_len[k + t - 1] = t;
        }
        k += t;
    }
    if n == 0 {
        return Err(Error::invalid(format!(
            "{src}: key `acts`: no transitions (every trajectory is empty)"
        )));
    }
    Ok(ExpertData {
        obs,
        acts,
        next_obs,
        terminal,
        episode_len,
        time_limit,
        n_traj: demos.n_traj(),
        termination_rule,
    })
}

/// Per trajectory, whether it ended by termination, and the rule that said so (see
/// [`TerminalTest`]).
fn terminations(demos: &Trajectories, test: TerminalTest<'_>) -> Result<(Vec<bool>, &'static str)> {
    let src = demos.source();
    let last = |i: usize| -> Vec<f64> {
        let o = demos.obs_rows(i).expect("vector observations");
        o.row(o.nrows() - 1).to_vec()
    };
    if let Some(e) = demos.ends() {
        if let TerminalTest::Observation(at) = test
            && let Some(i) = (0..demos.n_traj()).find(|&i| e.terminated[i] && !at(&last(i)))
        {
            return Err(Error::invalid(format!(
                "{src}: key `terminated`: index {i}: trajectory {i} is marked terminated, but its last observation does not satisfy the environment's termination test"
            )));
        }
        return Ok((e.terminated.clone(), "the file's `terminated` key"));
    }
    let flags = demos.terminal();
    Ok(match test {
        TerminalTest::Observation(at) => (
            (0..demos.n_traj())
                .map(|i| flags[i] && at(&last(i)))
                .collect(),
            "`terminal` and the termination test on the last observation",
        ),
        TerminalTest::Flags => (flags.to_vec(), "every `terminal` flag"),
        TerminalTest::Never => (vec![false; flags.len()], "none terminated"),
        TerminalTest::Unknown => {
            return Err(Error::invalid(format!(
                "{src}: key `terminated`: missing, and the environment has no termination test to tell a fall from a time limit or a cut in `terminal`: add the key (one bool per trajectory), or say which rule holds (every `terminal` flag a termination, or none)"
            )));
        }
    })
}
