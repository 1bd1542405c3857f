//! A vector of environments stepped in one call, for RL rollouts.
//!
//! Autoreset is *same-step* (Gymnasium's `AutoresetMode.SAME_STEP`): when a step ends an
//! episode (terminated or truncated), the environment is reset at once, `obs` holds the
//! first observation of the new episode and `final_obs` the observation the step really
//! reached. PPO/TRPO/GAIL then bootstrap a truncated episode from `V(final_obs)` and never
//! see a step that straddles two episodes (Gymnasium 1.x's default, next-step autoreset,
//! would spend one action on the reset).
//!
//! Environment `i` draws its resets from its own stream (`ChaCha8Rng::seed_from_u64(seed)`
//! with `set_stream(i)`), so results do not depend on the number of threads. Stepping
//! allocates nothing; it runs on rayon only when the vector is large enough to pay for it.

use rand::SeedableRng;
use rayon::prelude::*;

use crate::{Action, ChaCha8Rng, Env, Error, Space, make};

/// Actions for every environment: one per env (discrete), or `n * act_dim` row-major
/// (continuous, numpy float64 semantics).
#[derive(Debug, Clone, Copy)]
pub enum Actions<'a> {
    /// One discrete action per environment.
    Discrete(&'a [i64]),
    /// `n * act_dim` continuous action components, row-major.
    Continuous(&'a [f64]),
}

/// Outputs of [`VecEnv::reset`] / [`VecEnv::step`], allocated once by [`VecEnv::buffers`].
#[derive(Debug, Clone, Default)]
pub struct VecStep {
    /// `n * obs_dim`: the observation to act on next (the reset observation where an
    /// episode just ended).
    pub obs: Vec<f64>,
    /// `n * obs_dim`: the observation this step reached, before any reset (equal to `obs`
    /// where the episode goes on).
    pub final_obs: Vec<f64>,
    /// `n`: this step's rewards.
    pub rewards: Vec<f64>,
    /// `n`: whether the episode reached a terminal state (Gymnasium's `terminated`).
    pub terminated: Vec<bool>,
    /// `n`: whether the time limit is reached (Gymnasium's `truncated`).
    pub truncated: Vec<bool>,
    /// Return of the episode that just ended (valid where terminated or truncated).
    pub episode_return: Vec<f64>,
    /// Length of the episode that just ended (valid where terminated or truncated).
    pub episode_len: Vec<usize>,
}

impl VecStep {
    /// Buffers for `n` environments with observations of width `obs_dim`.
    pub fn new(n: usize, obs_dim: usize) -> Self {
        VecStep {
            obs: vec![0.0; n * obs_dim],
            final_obs: vec![0.0; n * obs_dim],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            episode_return: vec![0.0; n],
            episode_len: vec![0; n],
        }
    }

    /// Whether env `i`'s episode ended in this step.
    pub fn done(&self, i: usize) -> bool {
        self.terminated[i] || self.truncated[i]
    }
}

/// What the learners step: `n` environments with same-step autoreset, written into a
/// [`VecStep`]. [`VecEnv`] (the built-in simulators) is one; the Python package adapts a
/// user's Gymnasium `VectorEnv`, so PPO, TRPO, GAIL and AIRL run on environments `irl` does
/// not ship.
pub trait VectorEnv: Send {
    /// Number of environments.
    fn num_envs(&self) -> usize;
    /// Observation width.
    fn obs_dim(&self) -> usize;
    /// Action components per environment (1 for discrete).
    fn act_dim(&self) -> usize;
    /// One environment's observation space.
    fn observation_space(&self) -> Space;
    /// One environment's action space.
    fn action_space(&self) -> Space;
    /// The time limit of an episode.
    fn max_episode_steps(&self) -> usize;
    /// Reset every environment; writes `obs` (and `final_obs`), clears the rest.
    fn reset(&mut self, out: &mut VecStep) -> Result<(), Error>;
    /// Step every environment with its action; same-step autoreset.
    fn step(&mut self, actions: Actions<'_>, out: &mut VecStep) -> Result<(), Error>;
    /// Everything the environments' next steps depend on, for checkpoints; `None` when
    /// they cannot say (the default: environments made outside `irl`).
    fn snapshot(&self) -> Option<VecSnapshot> {
        None
    }
    /// Continue from a [`VectorEnv::snapshot`] of the same environments.
    fn restore(&mut self, _snapshot: &VecSnapshot) -> Result<(), Error> {
        Err(Error::invalid(
            "these environments cannot be restored from a snapshot",
        ))
    }
}

/// What [`VecEnv::snapshot`] saves, per environment in order: its reset stream as
/// [`crate::rng_words`] and its episode's length so far (8 words each), its episode's return
/// so far and its [`Env::snapshot`] (floats, the same number for each).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VecSnapshot {
    /// 8 words per environment.
    pub words: Vec<u64>,
    /// The return so far, then the environment's snapshot, per environment.
    pub floats: Vec<f64>,
}

impl VectorEnv for VecEnv {
    fn num_envs(&self) -> usize {
        VecEnv::num_envs(self)
    }
    fn obs_dim(&self) -> usize {
        VecEnv::obs_dim(self)
    }
    fn act_dim(&self) -> usize {
        VecEnv::act_dim(self)
    }
    fn observation_space(&self) -> Space {
        VecEnv::observation_space(self)
    }
    fn action_space(&self) -> Space {
        VecEnv::action_space(self)
    }
    fn max_episode_steps(&self) -> usize {
        VecEnv::max_episode_steps(self)
    }
    fn reset(&mut self, out: &mut VecStep) -> Result<(), Error> {
        VecEnv::reset(self, out)
    }
    fn step(&mut self, actions: Actions<'_>, out: &mut VecStep) -> Result<(), Error> {
        VecEnv::step(self, actions, out)
    }
    fn snapshot(&self) -> Option<VecSnapshot> {
        Some(VecEnv::snapshot(self))
    }
    fn restore(&mut self, snapshot: &VecSnapshot) -> Result<(), Error> {
        VecEnv::restore(self, snapshot)
    }
}

struct Slot {
    env: Box<dyn Env>,
    rng: ChaCha8Rng,
    ret: f64,
    len: usize,
}

/// `n` copies of one environment with same-step autoreset.
pub struct VecEnv {
    slots: Vec<Slot>,
    obs_dim: usize,
    act_dim: usize,
    action_space: Space,
    /// Below this many environments per thread, step sequentially.
    min_per_thread: usize,
}

impl VecEnv {
    /// `n` environments `id`, seeded from `seed` (stream `i` for env `i`); call
    /// [`VecEnv::reset`] before stepping.
    pub fn new(id: &str, n: usize, seed: u64) -> Result<Self, Error> {
        if n == 0 {
            return Err(Error::invalid(
                "a vector environment needs at least one env",
            ));
        }
        let mut slots = Vec::with_capacity(n);
        for i in 0..n {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(i as u64);
            slots.push(Slot {
                env: make(id)?,
                rng,
                ret: 0.0,
                len: 0,
            });
        }
        let env = &slots[0].env;
        let action_space = env.action_space();
        let min_per_thread = env.min_envs_per_thread();
        Ok(VecEnv {
            obs_dim: env.obs_dim(),
            act_dim: action_space.dim(),
            action_space,
            slots,
            min_per_thread,
        })
    }

    /// Number of environments.
    pub fn num_envs(&self) -> usize {
        self.slots.len()
    }
    /// Observation width.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    /// Action components per env (1 for discrete).
    pub fn act_dim(&self) -> usize {
        self.act_dim
    }
    /// One environment's observation space.
    pub fn observation_space(&self) -> Space {
        self.slots[0].env.observation_space()
    }
    /// One environment's action space.
    pub fn action_space(&self) -> Space {
        self.action_space.clone()
    }
    /// The time limit of an episode.
    pub fn max_episode_steps(&self) -> usize {
        self.slots[0].env.max_episode_steps()
    }
    /// The environments (e.g. to read their states).
    pub fn env(&self, i: usize) -> &dyn Env {
        self.slots[i].env.as_ref()
    }

    /// Everything the next steps depend on ([`VecSnapshot`]).
    pub fn snapshot(&self) -> VecSnapshot {
        let mut snap = VecSnapshot::default();
        for slot in &self.slots {
            snap.words.extend(crate::rng_words(&slot.rng));
            snap.words.push(slot.len as u64);
            snap.floats.push(slot.ret);
            snap.floats.extend(slot.env.snapshot());
        }
        snap
    }

    /// Continue from a [`VecEnv::snapshot`] of environments like these; nothing changes on
    /// an error (wrong sizes, a bad entry).
    pub fn restore(&mut self, snap: &VecSnapshot) -> Result<(), Error> {
        let n = self.slots.len();
        let per = self.slots[0].env.snapshot().len() + 1;
        if snap.words.len() != 8 * n || snap.floats.len() != per * n {
            return Err(Error::invalid(format!(
                "a snapshot of {} words and {} floats, expected {} and {} ({n} environments of {})",
                snap.words.len(),
                snap.floats.len(),
                8 * n,
                per * n,
                self.slots[0].env.id()
            )));
        }
        let mut restored = Vec::with_capacity(n);
        for (i, (w, f)) in snap
            .words
            .chunks(8)
            .zip(snap.floats.chunks(per))
            .enumerate()
        {
            let mut env = make(self.slots[i].env.id())?;
            env.restore(&f[1..])
                .map_err(|e| Error::invalid(format!("environment {i}: {e}")))?;
            if !f[0].is_finite() {
                return Err(Error::invalid(format!(
                    "environment {i}: the episode's return is {}, expected a finite number",
                    f[0]
                )));
            }
            let words: &[u64; 7] = w[..7].try_into().expect("7 words");
            restored.push(Slot {
                env,
                rng: crate::rng_from_words(words),
                ret: f[0],
                len: w[7] as usize,
            });
        }
        self.slots = restored;
        Ok(())
    }

    /// Override the parallel threshold (environments per rayon task); results do not change.
    pub fn set_min_envs_per_thread(&mut self, m: usize) {
        self.min_per_thread = m.max(1);
    }

    /// Buffers of the right sizes for [`VecEnv::reset`] / [`VecEnv::step`].
    pub fn buffers(&self) -> VecStep {
        VecStep::new(self.num_envs(), self.obs_dim)
    }

    fn check_buffers(&self, out: &VecStep) -> Result<(), Error> {
        let n = self.num_envs();
        let d = n * self.obs_dim;
        if out.obs.len() != d
            || out.final_obs.len() != d
            || out.rewards.len() != n
            || out.terminated.len() != n
            || out.truncated.len() != n
            || out.episode_return.len() != n
            || out.episode_len.len() != n
        {
            return Err(Error::invalid(
                "VecStep buffers do not match this VecEnv (make them with VecEnv::buffers)",
            ));
        }
        Ok(())
    }

    /// Reset every environment; writes `obs` (and `final_obs`), clears the rest.
    pub fn reset(&mut self, out: &mut VecStep) -> Result<(), Error> {
        self.check_buffers(out)?;
        let d = self.obs_dim;
        for (slot, obs) in self.slots.iter_mut().zip(out.obs.chunks_mut(d)) {
            slot.env.reset(&mut slot.rng, obs);
            slot.ret = 0.0;
            slot.len = 0;
        }
        out.final_obs.copy_from_slice(&out.obs);
        out.rewards.fill(0.0);
        out.terminated.fill(false);
        out.truncated.fill(false);
        out.episode_return.fill(0.0);
        out.episode_len.fill(0);
        Ok(())
    }

    /// Check every action first, so an invalid one leaves all environments untouched.
    fn check_actions(&self, actions: Actions<'_>) -> Result<(), Error> {
        let n = self.num_envs();
        match (&self.action_space, actions) {
            (Space::Discrete { n: k }, Actions::Discrete(a)) => {
                if a.len() != n {
                    return Err(Error::invalid(format!(
                        "expected {n} discrete actions, got {}",
                        a.len()
                    )));
                }
                if let Some((i, v)) = a
                    .iter()
                    .enumerate()
                    .find(|(_, v)| **v < 0 || **v >= *k as i64)
                {
                    return Err(Error::invalid(format!(
                        "action {v} of env {i} is out of the discrete range 0..{k}"
                    )));
                }
            }
            (Space::Box { low, .. }, Actions::Continuous(a)) => {
                if a.len() != n * low.len() {
                    return Err(Error::invalid(format!(
                        "expected {n}×{} continuous actions, got {}",
                        low.len(),
                        a.len()
                    )));
                }
                if let Some((i, v)) = a.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                    return Err(Error::invalid(format!(
                        "action entry {i} is {v}, expected a finite number"
                    )));
                }
            }
            (Space::Discrete { .. }, Actions::Continuous(_)) => {
                return Err(Error::invalid("this environment takes discrete actions"));
            }
            (Space::Box { .. }, Actions::Discrete(_)) => {
                return Err(Error::invalid("this environment takes continuous actions"));
            }
        }
        Ok(())
    }

    /// Step every environment with its action; same-step autoreset (module docs).
    pub fn step(&mut self, actions: Actions<'_>, out: &mut VecStep) -> Result<(), Error> {
        self.check_buffers(out)?;
        self.check_actions(actions)?;
        let n = self.num_envs();
        let d = self.obs_dim;
        let ad = self.act_dim;
        let VecStep {
            obs,
            final_obs,
            rewards,
            terminated,
            truncated,
            episode_return,
            episode_len,
        } = out;
        let one = |i: usize,
                   slot: &mut Slot,
                   obs: &mut [f64],
                   fin: &mut [f64],
                   rew: &mut f64,
                   term: &mut bool,
                   trunc: &mut bool,
                   eret: &mut f64,
                   elen: &mut usize| {
            let action = match actions {
                Actions::Discrete(a) => Action::Discrete(a[i]),
                Actions::Continuous(a) => Action::Continuous(&a[i * ad..(i + 1) * ad]),
            };
            let s = slot
                .env
                .step(action, fin)
                .expect("actions were checked above");
            slot.ret += s.reward;
            slot.len += 1;
            *rew = s.reward;
            *term = s.terminated;
            *trunc = s.truncated;
            if s.terminated || s.truncated {
                *eret = slot.ret;
                *elen = slot.len;
                slot.ret = 0.0;
                slot.len = 0;
                slot.env.reset(&mut slot.rng, obs);
            } else {
                obs.copy_from_slice(fin);
            }
        };
        let threads = rayon::current_num_threads();
        if threads <= 1 || n / 2 < self.min_per_thread {
            for (i, ((((((slot, o), f), r), te), tr), (er, el))) in self
                .slots
                .iter_mut()
                .zip(obs.chunks_mut(d))
                .zip(final_obs.chunks_mut(d))
                .zip(rewards.iter_mut())
                .zip(terminated.iter_mut())
                .zip(truncated.iter_mut())
                .zip(episode_return.iter_mut().zip(episode_len.iter_mut()))
                .enumerate()
            {
                one(i, slot, o, f, r, te, tr, er, el);
            }
        } else {
            self.slots
                .par_iter_mut()
                .zip(obs.par_chunks_mut(d))
                .zip(final_obs.par_chunks_mut(d))
                .zip(rewards.par_iter_mut())
                .zip(terminated.par_iter_mut())
                .zip(truncated.par_iter_mut())
                .zip(
                    episode_return
                        .par_iter_mut()
                        .zip(episode_len.par_iter_mut()),
                )
                .enumerate()
                .with_min_len(self.min_per_thread)
                .for_each(|(i, ((((((slot, o), f), r), te), tr), (er, el)))| {
                    one(i, slot, o, f, r, te, tr, er, el)
                });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ENV_IDS;

    fn actions_for(v: &VecEnv, t: usize) -> (Vec<i64>, Vec<f64>) {
        let n = v.num_envs();
        let disc = (0..n)
            .map(|i| ((i * 7 + t * 3) % 3) as i64 % v.action_space().n().unwrap_or(1) as i64)
            .collect();
        let cont = (0..n * v.act_dim())
            .map(|i| (((i * 13 + t * 5) % 17) as f64 / 8.0 - 1.0) * 2.5)
            .collect();
        (disc, cont)
    }

    fn run(id: &str, n: usize, per_thread: usize, steps: usize) -> Vec<f64> {
        let mut v = VecEnv::new(id, n, 42).unwrap();
        v.set_min_envs_per_thread(per_thread);
        let mut b = v.buffers();
        v.reset(&mut b).unwrap();
        let mut trace = b.obs.clone();
        for t in 0..steps {
            let (d, c) = actions_for(&v, t);
            let a = if v.action_space().is_discrete() {
                Actions::Discrete(&d)
            } else {
                Actions::Continuous(&c)
            };
            v.step(a, &mut b).unwrap();
            trace.extend_from_slice(&b.obs);
            trace.extend_from_slice(&b.final_obs);
            trace.extend_from_slice(&b.rewards);
        }
        trace
    }

    /// Step `v` from update `t0` to `t1` with [`actions_for`], tracing every output.
    fn trace(v: &mut VecEnv, b: &mut VecStep, t0: usize, t1: usize) -> Vec<u64> {
        let mut out = Vec::new();
        for t in t0..t1 {
            let (d, c) = actions_for(v, t);
            let a = if v.action_space().is_discrete() {
                Actions::Discrete(&d)
            } else {
                Actions::Continuous(&c)
            };
            v.step(a, b).unwrap();
            for x in b.obs.iter().chain(&b.final_obs).chain(&b.rewards) {
                out.push(x.to_bits());
            }
            out.extend(
                b.terminated
                    .iter()
                    .chain(&b.truncated)
                    .map(|&f| u64::from(f)),
            );
            // (an episode's return and length are written where it ends)
            for i in (0..v.num_envs()).filter(|&i| b.done(i)) {
                out.extend([b.episode_return[i].to_bits(), b.episode_len[i] as u64]);
            }
        }
        out
    }

    #[test]
    fn a_restored_snapshot_steps_as_the_original_bit_for_bit() {
        for id in ENV_IDS {
            let mut v = VecEnv::new(id, 6, 42).unwrap();
            let mut b = v.buffers();
            v.reset(&mut b).unwrap();
            trace(&mut v, &mut b, 0, 137);
            let snap = v.snapshot();
            let rest = trace(&mut v, &mut b, 137, 400);
            // Other seeds and states before: everything comes from the snapshot.
            let mut w = VecEnv::new(id, 6, 7).unwrap();
            let mut c = w.buffers();
            w.reset(&mut c).unwrap();
            trace(&mut w, &mut c, 0, 11);
            w.restore(&snap).unwrap();
            assert_eq!(w.snapshot(), snap, "{id}");
            let again = trace(&mut w, &mut c, 137, 400);
            let first = again.iter().zip(&rest).position(|(a, b)| a != b);
            assert_eq!(first, None, "{id}: the traces part at entry {first:?}");
            // A snapshot of other environments is refused, and changes nothing.
            let mut bad = snap.clone();
            bad.floats.pop();
            assert!(w.restore(&bad).is_err(), "{id}");
            let mut bad = snap.clone();
            bad.floats[1] = f64::NAN;
            assert!(w.restore(&bad).is_err(), "{id}");
            let mut bad = snap.clone();
            let per = bad.floats.len() / 6;
            bad.floats[per - 1] = 1e9; // elapsed steps beyond the limit
            assert!(w.restore(&bad).is_err(), "{id}");
            assert_eq!(w.snapshot(), v.snapshot(), "{id}");
        }
    }

    #[test]
    fn results_do_not_depend_on_threads() {
        let pool = |k: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(k)
                .build()
                .unwrap()
        };
        for id in ENV_IDS {
            let seq = pool(1).install(|| run(id, 24, 1, 60));
            let par = pool(3).install(|| run(id, 24, 1, 60));
            let default = run(id, 24, 1_000_000, 60);
            assert_eq!(seq, par, "{id}");
            assert_eq!(seq, default, "{id}");
        }
    }

    #[test]
    fn same_step_autoreset_matches_a_single_env() {
        // Env 3 of the vector replays exactly as a lone env with stream 3.
        let id = "CartPole-v1";
        let mut v = VecEnv::new(id, 5, 9).unwrap();
        let mut b = v.buffers();
        v.reset(&mut b).unwrap();
        let mut env = make(id).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        rng.set_stream(3);
        let mut o = [0.0; 4];
        env.reset(&mut rng, &mut o);
        assert_eq!(&b.obs[12..16], &o);
        let mut episodes = 0;
        let mut len = 0;
        let mut ret = 0.0;
        for t in 0..400 {
            let a: Vec<i64> = (0..5).map(|i| ((t * 31 + i * 17) % 7 % 2) as i64).collect();
            v.step(Actions::Discrete(&a), &mut b).unwrap();
            let s = env.step(Action::Discrete(a[3]), &mut o).unwrap();
            len += 1;
            ret += s.reward;
            assert_eq!(&b.final_obs[12..16], &o, "step {t}");
            assert_eq!(
                (b.terminated[3], b.truncated[3]),
                (s.terminated, s.truncated)
            );
            if s.terminated || s.truncated {
                assert_eq!((b.episode_return[3], b.episode_len[3]), (ret, len));
                env.reset(&mut rng, &mut o);
                episodes += 1;
                len = 0;
                ret = 0.0;
            }
            assert_eq!(&b.obs[12..16], &o);
        }
        assert!(episodes >= 3);
    }

    #[test]
    fn bad_actions_change_nothing() {
        let mut v = VecEnv::new("Pendulum-v1", 3, 0).unwrap();
        let mut b = v.buffers();
        v.reset(&mut b).unwrap();
        let before: Vec<Vec<f64>> = (0..3).map(|i| v.env(i).state()).collect();
        assert!(
            v.step(Actions::Continuous(&[0.0, f64::NAN, 0.0]), &mut b)
                .is_err()
        );
        assert!(v.step(Actions::Continuous(&[0.0, 0.0]), &mut b).is_err());
        assert!(v.step(Actions::Discrete(&[0, 0, 0]), &mut b).is_err());
        let after: Vec<Vec<f64>> = (0..3).map(|i| v.env(i).state()).collect();
        assert_eq!(before, after);
        let mut w = VecEnv::new("Acrobot-v1", 2, 0).unwrap();
        let mut c = w.buffers();
        w.reset(&mut c).unwrap();
        assert!(w.step(Actions::Discrete(&[0, 3]), &mut c).is_err());
        assert!(VecEnv::new("Nope-v0", 2, 0).is_err());
    }
}
