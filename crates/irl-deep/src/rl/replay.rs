//! A replay buffer for the off-policy learners (DQN, soft Q-learning, TD3, SAC): a ring of
//! transitions in flat arrays, sampled uniformly from a seeded stream, with n-step returns.
//!
//! Why it is shaped so:
//!
//! - **One lane per environment.** Lane `e` is a ring holding environment `e`'s steps in
//!   the order they happened, so the transition after `i` is the same episode's next step
//!   and an n-step return never mixes two environments (SB3 lays its buffer out as
//!   `(size / n_envs, n_envs)` for the same reason). Lanes advance independently: absorbing-
//!   state imitation may add a transition to one lane only.
//! - **`terminated` and `truncated` apart** (Pardo et al. 2018, "Time limits in RL"): a
//!   time-limit truncation is not the end of the task and still bootstraps from `next_obs` —
//!   with the vector environments' same-step autoreset that is `VecStep::final_obs`, the
//!   observation the step really reached, not the reset one. Only a termination stops the
//!   bootstrap ([`ReplayBuffer::n_step`], [`crate::rl::td::td_target`]).
//! - **An `absorbing` flag** per transition, for absorbing-state imitation (Kostrikov et al.
//!   2019, [`crate::adversarial::absorbing`]): stored and returned, never interpreted here.
//! - **Flat storage.** Each field of a lane is one contiguous `f64` array (flags one byte),
//!   so a transition costs [`ReplayBuffer::bytes_for`] and nothing per transition besides.
//!   Discrete actions are stored as their index in an `f64` column of width 1 (exact below
//!   2⁵³), the crate's convention for action rows, so a gathered batch goes straight to
//!   `Dist::log_prob`.
//! - **Refused, not aborted.** The size is checked against the machine's memory and every
//!   array reserved with `try_reserve_exact` before anything is stored: a capacity that cannot
//!   fit is one [`irl::Error::Invalid`] naming the size. The arrays fill as transitions come
//!   (pages are touched on first write), then the oldest is overwritten.
//!
//! A transition is named by its *slot*, `lane · per_lane + row`, stable until overwritten.
//! [`ReplayBuffer::sample`] draws slots with replacement, every stored transition equally
//! likely (as SB3's `randint`), from a caller's stream; [`sampler`] is the conventional one.

use ndarray::Array2;
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use irl::{Error, Result};

use crate::policy::ActionSpace;

const TERMINATED: u8 = 1;
const TRUNCATED: u8 = 2;
const ABSORBING: u8 = 4;

/// An action as stored: a continuous vector, or a discrete index.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ActionRef<'a> {
    /// A box action, one component per dimension.
    Continuous(&'a [f64]),
    /// A discrete action's index in `0..n`.
    Discrete(usize),
}

/// One transition (s, a, r, s′) with how its step ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition<'a> {
    /// The observation acted on, s.
    pub obs: &'a [f64],
    /// The action taken, a.
    pub action: ActionRef<'a>,
    /// The reward of the step, r.
    pub reward: f64,
    /// The observation the step reached, s′ (the final one where the episode ended).
    pub next_obs: &'a [f64],
    /// The step reached a terminal state: nothing follows, no bootstrap.
    pub terminated: bool,
    /// The step hit the time limit: the episode stops here but s′ is still bootstrapped.
    pub truncated: bool,
    /// Reserved for absorbing-state imitation: the transition leads into (or stays in) the
    /// absorbing state.
    pub absorbing: bool,
}

/// The n-step return from a transition: Σ_{j<k} γ^j r_{i+j}, with k ≤ n steps, stopping at
/// the first terminated or truncated step (or at the newest stored step of the lane).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NStep {
    /// Σ_{j<k} γ^j r_{i+j}.
    pub ret: f64,
    /// k, the rewards summed (1 ≤ k ≤ n).
    pub steps: usize,
    /// γ^k, the discount of the bootstrap value.
    pub discount: f64,
    /// The slot of the k-th transition: its `next_obs` is the bootstrap state s_{i+k}.
    pub last: usize,
    /// The k-th step terminated: no bootstrap (a truncated one still bootstraps).
    pub terminated: bool,
}

/// Transitions gathered for a gradient step: row `j` is slot `slots[j]`'s n-step target parts,
/// y_j = `rewards[j]` + `discounts[j]` · (1 − `terminated[j]`) · V(`next_obs[j]`)
/// ([`crate::rl::td::td_target`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Batch {
    /// Observations s_i `(batch, obs_dim)`.
    pub obs: Array2<f64>,
    /// Actions a_i `(batch, act_dim)` (discrete: the index as f64).
    pub acts: Array2<f64>,
    /// n-step returns Σ_{j<k} γ^j r_{i+j} (with n = 1: the reward).
    pub rewards: Vec<f64>,
    /// The bootstrap states s_{i+k} `(batch, obs_dim)`.
    pub next_obs: Array2<f64>,
    /// γ^k.
    pub discounts: Vec<f64>,
    /// The return ended at a termination: no bootstrap.
    pub terminated: Vec<bool>,
    /// The first transition's `absorbing` flag.
    pub absorbing: Vec<bool>,
}

/// One environment's ring: contiguous arrays, rows in time order from `head` (when full).
#[derive(Clone, Debug, Default)]
struct Lane {
    obs: Vec<f64>,
    next_obs: Vec<f64>,
    acts: Vec<f64>,
    rewards: Vec<f64>,
    flags: Vec<u8>,
    /// The row the next push writes: the oldest once the lane is full, else its length.
    head: usize,
    /// Rows flagged terminated.
    terminated: usize,
}

impl Lane {
    fn len(&self) -> usize {
        self.rewards.len()
    }
}

/// A ring of transitions, one lane per environment (see the module docs).
#[derive(Clone, Debug)]
pub struct ReplayBuffer {
    obs_dim: usize,
    act_dim: usize,
    /// The number of discrete actions; `None` for a box.
    n_actions: Option<usize>,
    per_lane: usize,
    lanes: Vec<Lane>,
}

/// The conventional sampling stream: `ChaCha8Rng::seed_from_u64(seed)` on stream 2³² + 3
/// (streams below 2³² are the environments', 2³² + 1 and + 2 initialisation and minibatches).
pub fn sampler(seed: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream((1 << 32) + 3);
    rng
}

impl ReplayBuffer {
    /// Bytes the arrays of `capacity` transitions take: per transition, s and s′ (`obs_dim`
    /// f64 each), the action (`act_dim` f64; 1 for discrete), the reward (one f64) and a flag
    /// byte. Saturates rather than overflows.
    pub fn bytes_for(capacity: usize, obs_dim: usize, act_dim: usize) -> u128 {
        let floats = 2 * obs_dim as u128 + act_dim as u128 + 1;
        (capacity as u128).saturating_mul(irl::mem::f64_bytes(floats).saturating_add(1))
    }

    /// An empty buffer of `capacity` transitions over `n_lanes` lanes (environments),
    /// `capacity / n_lanes` each (rounded down, as SB3), for observations of width `obs_dim`
    /// and actions of `space`. Err(`Invalid`) when a lane would hold nothing or the arrays
    /// would not fit in memory (the message names the size).
    pub fn new(
        capacity: usize,
        n_lanes: usize,
        obs_dim: usize,
        space: &ActionSpace,
    ) -> Result<Self> {
        let act_dim = space.act_dim();
        if n_lanes == 0 || capacity < n_lanes {
            return Err(Error::invalid(format!(
                "a replay buffer of {capacity} transitions cannot hold one per environment \
                 of {n_lanes}"
            )));
        }
        let per_lane = capacity / n_lanes;
        let what = format!(
            "a replay buffer of {} transitions (observations of {obs_dim}, actions of {act_dim})",
            per_lane * n_lanes
        );
        let bytes = Self::bytes_for(per_lane * n_lanes, obs_dim, act_dim);
        irl::mem::ensure_fits(bytes, &what)?;
        let refuse = |_| {
            Error::invalid(format!(
                "{what} would need {} of memory, which could not be reserved",
                irl::mem::human(bytes)
            ))
        };
        let mut lanes = Vec::new();
        lanes.try_reserve_exact(n_lanes).map_err(refuse)?;
        for _ in 0..n_lanes {
            let mut lane = Lane::default();
            // `ensure_fits` bounded the total by the address space, so these products do not
            // overflow.
            lane.obs
                .try_reserve_exact(per_lane * obs_dim)
                .map_err(refuse)?;
            lane.next_obs
                .try_reserve_exact(per_lane * obs_dim)
                .map_err(refuse)?;
            lane.acts
                .try_reserve_exact(per_lane * act_dim)
                .map_err(refuse)?;
            lane.rewards.try_reserve_exact(per_lane).map_err(refuse)?;
            lane.flags.try_reserve_exact(per_lane).map_err(refuse)?;
            lanes.push(lane);
        }
        Ok(ReplayBuffer {
            obs_dim,
            act_dim,
            n_actions: space.n(),
            per_lane,
            lanes,
        })
    }

    /// Transitions it holds at most (`per_lane · n_lanes`).
    pub fn capacity(&self) -> usize {
        self.per_lane * self.lanes.len()
    }

    /// Lanes (environments).
    pub fn n_lanes(&self) -> usize {
        self.lanes.len()
    }

    /// Transitions stored, over every lane.
    pub fn len(&self) -> usize {
        self.lanes.iter().map(Lane::len).sum()
    }

    /// Transitions stored that terminated, over every lane.
    pub fn terminated(&self) -> usize {
        self.lanes.iter().map(|l| l.terminated).sum()
    }

    /// Whether nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Store `t` as lane `lane`'s newest step (overwriting its oldest when full); returns its
    /// slot. Err(`Invalid`) naming the field when a width, the action's kind or index, or a
    /// non-finite reward does not fit the buffer.
    pub fn push(&mut self, lane: usize, t: &Transition<'_>) -> Result<usize> {
        let bad = |msg: String| Err(Error::invalid(format!("replay buffer, lane {lane}: {msg}")));
        if lane >= self.lanes.len() {
            return bad(format!("only {} lanes", self.lanes.len()));
        }
        for (name, x) in [("obs", t.obs), ("next_obs", t.next_obs)] {
            if x.len() != self.obs_dim {
                return bad(format!(
                    "{name} has {} components, expected {}",
                    x.len(),
                    self.obs_dim
                ));
            }
        }
        if !t.reward.is_finite() {
            return bad(format!("reward {} is not finite", t.reward));
        }
        let index;
        let act: &[f64] = match (t.action, self.n_actions) {
            (ActionRef::Continuous(a), None) if a.len() == self.act_dim => a,
            (ActionRef::Continuous(a), None) => {
                return bad(format!(
                    "action has {} components, expected {}",
                    a.len(),
                    self.act_dim
                ));
            }
            (ActionRef::Discrete(k), Some(n)) if k < n => {
                index = [k as f64];
                &index
            }
            (ActionRef::Discrete(k), Some(n)) => {
                return bad(format!("action {k} is not in 0..{n}"));
            }
            (ActionRef::Continuous(_), Some(n)) => {
                return bad(format!("a continuous action for {n} discrete actions"));
            }
            (ActionRef::Discrete(_), None) => {
                return bad("a discrete action for a continuous space".into());
            }
        };
        let flag = |on: bool, bit: u8| if on { bit } else { 0 };
        let flags = flag(t.terminated, TERMINATED)
            | flag(t.truncated, TRUNCATED)
            | flag(t.absorbing, ABSORBING);
        let (d, m, per_lane) = (self.obs_dim, self.act_dim, self.per_lane);
        let l = &mut self.lanes[lane];
        let row = l.head;
        if l.len() < per_lane {
            l.obs.extend_from_slice(t.obs);
            l.next_obs.extend_from_slice(t.next_obs);
            l.acts.extend_from_slice(act);
            l.rewards.push(t.reward);
            l.flags.push(flags);
        } else {
            l.terminated -= usize::from(l.flags[row] & TERMINATED != 0);
            l.obs[row * d..(row + 1) * d].copy_from_slice(t.obs);
            l.next_obs[row * d..(row + 1) * d].copy_from_slice(t.next_obs);
            l.acts[row * m..(row + 1) * m].copy_from_slice(act);
            l.rewards[row] = t.reward;
            l.flags[row] = flags;
        }
        l.terminated += usize::from(t.terminated);
        l.head = (row + 1) % per_lane;
        Ok(lane * per_lane + row)
    }

    /// The (lane, row) of a stored slot; panics on a slot never written (a programming error,
    /// as an out-of-range index).
    fn locate(&self, slot: usize) -> (&Lane, usize) {
        let (lane, row) = (slot / self.per_lane, slot % self.per_lane);
        let l = self
            .lanes
            .get(lane)
            .filter(|l| row < l.len())
            .unwrap_or_else(|| panic!("replay buffer: slot {slot} holds no transition"));
        (l, row)
    }

    /// The transition in `slot` (panics if the slot holds none).
    pub fn get(&self, slot: usize) -> Transition<'_> {
        let (l, row) = self.locate(slot);
        let (d, m) = (self.obs_dim, self.act_dim);
        let acts = &l.acts[row * m..(row + 1) * m];
        let f = l.flags[row];
        Transition {
            obs: &l.obs[row * d..(row + 1) * d],
            action: match self.n_actions {
                Some(_) => ActionRef::Discrete(acts[0] as usize),
                None => ActionRef::Continuous(acts),
            },
            reward: l.rewards[row],
            next_obs: &l.next_obs[row * d..(row + 1) * d],
            terminated: f & TERMINATED != 0,
            truncated: f & TRUNCATED != 0,
            absorbing: f & ABSORBING != 0,
        }
    }

    /// The slot of the step after `slot` in its lane, if it is stored (not the lane's newest).
    fn successor(&self, slot: usize) -> Option<usize> {
        let (l, row) = self.locate(slot);
        let next = (row + 1) % self.per_lane;
        (next != l.head).then(|| slot - row + next)
    }

    /// `batch` slots drawn uniformly with replacement from every stored transition, from
    /// `rng` (the same stream state gives the same slots). Err(`Invalid`) when empty.
    pub fn sample<R: Rng + ?Sized>(&self, batch: usize, rng: &mut R) -> Result<Vec<usize>> {
        let total = self.len();
        if total == 0 {
            return Err(Error::invalid(
                "replay buffer: cannot sample from an empty buffer",
            ));
        }
        Ok((0..batch)
            .map(|_| {
                let mut u = rng.random_range(0..total);
                for (e, l) in self.lanes.iter().enumerate() {
                    if u < l.len() {
                        return e * self.per_lane + u;
                    }
                    u -= l.len();
                }
                unreachable!("u < total")
            })
            .collect())
    }

    /// The n-step return from `slot` (n ≥ 1): Σ_{j<k} γ^j r_{i+j} over k ≤ n steps of its lane,
    /// stopping after the first terminated or truncated step and at the lane's newest; the
    /// bootstrap is γ^k V(s′ of the k-th step), none if that step terminated. With n = 1 it is
    /// the one-step target's parts (r, γ, terminated).
    pub fn n_step(&self, slot: usize, n: usize, gamma: f64) -> NStep {
        assert!(n >= 1, "replay buffer: an n-step return needs n ≥ 1");
        let mut ret = 0.0;
        let mut w = 1.0;
        let mut cur = slot;
        let mut k = 1;
        loop {
            let t = self.get(cur);
            ret += w * t.reward;
            w *= gamma;
            match self.successor(cur) {
                Some(next) if !(t.terminated || t.truncated || k == n) => {
                    cur = next;
                    k += 1;
                }
                _ => {
                    return NStep {
                        ret,
                        steps: k,
                        discount: w,
                        last: cur,
                        terminated: t.terminated,
                    };
                }
            }
        }
    }

    /// Write every stored transition to the `.npz` at `path`, atomically, straight from the
    /// lanes' arrays (no copy of the buffer is made: a checkpoint of a 10⁶-transition buffer
    /// does not double the run's memory). Keys: `per_lane`, `obs_dim`, `act_dim`, and per lane
    /// `e`: `{e}.obs`, `{e}.next_obs`, `{e}.acts`, `{e}.rewards` (flat f64), `{e}.flags`
    /// (i64), `{e}.head`.
    pub fn save_npz(&self, path: &std::path::Path) -> Result<()> {
        use ndarray::ArrayView1;
        irl::io::write_npz(path, |out| {
            out.add_scalar("per_lane", self.per_lane as i64)?;
            out.add_scalar("obs_dim", self.obs_dim as i64)?;
            out.add_scalar("act_dim", self.act_dim as i64)?;
            for (e, l) in self.lanes.iter().enumerate() {
                out.add(&format!("{e}.obs"), &ArrayView1::from(&l.obs[..]))?;
                out.add(&format!("{e}.next_obs"), &ArrayView1::from(&l.next_obs[..]))?;
                out.add(&format!("{e}.acts"), &ArrayView1::from(&l.acts[..]))?;
                out.add(&format!("{e}.rewards"), &ArrayView1::from(&l.rewards[..]))?;
                let flags: ndarray::Array1<i64> = l.flags.iter().map(|&f| i64::from(f)).collect();
                out.add(&format!("{e}.flags"), &flags)?;
                out.add_scalar(&format!("{e}.head"), l.head as i64)?;
            }
            Ok(())
        })
    }

    /// Replace the contents by a [`ReplayBuffer::save_npz`] file of a buffer of the same
    /// shape. Err(`Invalid`) naming the file and the key when a size, a flag or a position
    /// does not fit this buffer (the buffer is then unusable: the run stops).
    pub fn load_npz(&mut self, path: &std::path::Path) -> Result<()> {
        let mut f = irl::io::NpzIn::open(path)?;
        for (key, want) in [
            ("per_lane", self.per_lane),
            ("obs_dim", self.obs_dim),
            ("act_dim", self.act_dim),
        ] {
            let got = f.i64_scalar(key)?;
            if got != want as i64 {
                return Err(f.err(key, format!("is {got}, this buffer's is {want}")));
            }
        }
        let (d, m, per) = (self.obs_dim, self.act_dim, self.per_lane);
        for e in 0..self.lanes.len() {
            let rewards = f
                .f64_array::<ndarray::Ix1>(&format!("{e}.rewards"))?
                .to_vec();
            let rows = rewards.len();
            if rows > per {
                return Err(f.err(
                    &format!("{e}.rewards"),
                    format!("{rows} rows, more than a lane's {per}"),
                ));
            }
            let mut take = |name: &str, width: usize| -> Result<Vec<f64>> {
                let key = format!("{e}.{name}");
                let v = f.f64_array::<ndarray::Ix1>(&key)?;
                if v.len() != rows * width {
                    return Err(f.err(
                        &key,
                        format!("{} values, expected {rows} × {width}", v.len()),
                    ));
                }
                Ok(v.to_vec())
            };
            let obs = take("obs", d)?;
            let next_obs = take("next_obs", d)?;
            let acts = take("acts", m)?;
            let key = format!("{e}.flags");
            let flags = f.i64_array::<ndarray::Ix1>(&key)?;
            if flags.len() != rows || flags.iter().any(|&x| !(0..8).contains(&x)) {
                return Err(f.err(&key, format!("expected {rows} flags in 0..8")));
            }
            let key = format!("{e}.head");
            let head = f.i64_scalar(&key)?;
            let ok = if rows < per {
                head == rows as i64
            } else {
                (0..per as i64).contains(&head)
            };
            if !ok {
                return Err(f.err(&key, format!("{head} does not fit {rows} rows of {per}")));
            }
            let l = &mut self.lanes[e];
            (l.obs, l.next_obs, l.acts, l.rewards) = (obs, next_obs, acts, rewards);
            l.flags = flags.iter().map(|&x| x as u8).collect();
            l.terminated = l.flags.iter().filter(|&&f| f & TERMINATED != 0).count();
            l.head = head as usize;
            // Room for the rest of the lane, reserved now as `new` did (no growth by doubling).
            let refuse = |_| {
                Error::invalid(format!(
                    "{}: no memory for the rest of lane {e}",
                    path.display()
                ))
            };
            l.obs
                .try_reserve_exact(per * d - l.obs.len())
                .map_err(refuse)?;
            l.next_obs
                .try_reserve_exact(per * d - l.next_obs.len())
                .map_err(refuse)?;
            l.acts
                .try_reserve_exact(per * m - l.acts.len())
                .map_err(refuse)?;
            l.rewards
                .try_reserve_exact(per - l.rewards.len())
                .map_err(refuse)?;
            l.flags
                .try_reserve_exact(per - l.flags.len())
                .map_err(refuse)?;
        }
        Ok(())
    }

    /// Gather `slots` into `out` with their `n`-step returns (resized as needed; n = 1 for
    /// the one-step targets).
    pub fn gather(&self, slots: &[usize], n: usize, gamma: f64, out: &mut Batch) {
        let (b, d, m) = (slots.len(), self.obs_dim, self.act_dim);
        if out.obs.dim() != (b, d) {
            out.obs = Array2::zeros((b, d));
            out.next_obs = Array2::zeros((b, d));
        }
        if out.acts.dim() != (b, m) {
            out.acts = Array2::zeros((b, m));
        }
        out.rewards.clear();
        out.discounts.clear();
        out.terminated.clear();
        out.absorbing.clear();
        for (j, &slot) in slots.iter().enumerate() {
            let t = self.get(slot);
            let ns = self.n_step(slot, n, gamma);
            let (l, row) = self.locate(slot);
            out.obs
                .row_mut(j)
                .iter_mut()
                .zip(t.obs)
                .for_each(|(o, &x)| *o = x);
            let a = &l.acts[row * m..(row + 1) * m];
            out.acts
                .row_mut(j)
                .iter_mut()
                .zip(a)
                .for_each(|(o, &x)| *o = x);
            let s_next = self.get(ns.last).next_obs;
            out.next_obs
                .row_mut(j)
                .iter_mut()
                .zip(s_next)
                .for_each(|(o, &x)| *o = x);
            out.rewards.push(ns.ret);
            out.discounts.push(ns.discount);
            out.terminated.push(ns.terminated);
            out.absorbing.push(t.absorbing);
        }
    }
}

/// Where a learner's minibatches come from.
#[derive(Clone, Debug, Default)]
pub enum Minibatches {
    /// Uniform over the agent's buffer (RL).
    #[default]
    Agent,
    /// SQIL's balanced batches (Reddy et al. 2019): ⌈b/2⌉ from the agent's buffer, ⌊b/2⌋ from
    /// `demos`, each with the rewards it stores (the agent's 0, the demonstrations' 1).
    Balanced {
        /// The demonstrations.
        demos: ReplayBuffer,
        /// Terminations lead to an absorbing state valued by [`balanced_absorbing_value`].
        absorbing: bool,
    },
}

/// The value of the absorbing state a termination leads to under SQIL's balanced batches:
/// each termination adds one absorbing self-transition (Kostrikov et al. 2019), rewarded 1 on
/// the demonstrations' side and 0 on the agent's, and the minibatches sample both sides
/// equally, so the fixed point of Q(s_a) = r̄ + γ V(s_a) has r̄ = d/(d + a) with d and a each
/// side's share of absorbing transitions (0 when neither side terminated), and V(s_a) =
/// r̄/(1 − γ), no entropy credited (no decision is made there). A demonstrator that reaches a goal makes ending there worth as much
/// as going on in its states (d ≫ a: V → 1/(1 − γ)); one that never falls makes a fall worth
/// nothing (d = 0).
pub fn balanced_absorbing_value(demos: &ReplayBuffer, agent: &ReplayBuffer, gamma: f64) -> f64 {
    let share = |b: &ReplayBuffer| {
        let t = b.terminated() as f64;
        if t == 0.0 {
            0.0
        } else {
            t / (b.len() as f64 + t)
        }
    };
    let (d, a) = (share(demos), share(agent));
    let r = if d + a > 0.0 { d / (d + a) } else { 0.0 };
    crate::rl::gae::absorbing_value(r, gamma)
}

impl Minibatches {
    /// `b` transitions into `out`: the agent's slots drawn first, then the demonstrations',
    /// from `rng`, so the same stream gives the same batch. With absorbing states a
    /// terminated row's reward gains γᵏ · V(s_a) ([`balanced_absorbing_value`]; it still does not
    /// bootstrap from its own next observation).
    #[allow(clippy::too_many_arguments)]
    pub fn draw<R: Rng + ?Sized>(
        &self,
        agent: &ReplayBuffer,
        b: usize,
        n: usize,
        gamma: f64,
        rng: &mut R,
        out: &mut Batch,
    ) -> Result<()> {
        match self {
            Minibatches::Agent => {
                let slots = agent.sample(b, rng)?;
                agent.gather(&slots, n, gamma, out);
            }
            Minibatches::Balanced { demos, absorbing } => {
                let half = b / 2;
                let slots = agent.sample(b - half, rng)?;
                let demo_slots = demos.sample(half, rng)?;
                agent.gather(&slots, n, gamma, out);
                let mut extra = Batch::default();
                demos.gather(&demo_slots, n, gamma, &mut extra);
                out.append(&extra);
                if *absorbing {
                    let v = balanced_absorbing_value(demos, agent, gamma);
                    for i in 0..out.rewards.len() {
                        if out.terminated[i] {
                            out.rewards[i] += out.discounts[i] * v;
                        }
                    }
                }
            }
        }
        Ok(())
    }
}

impl Batch {
    /// `other`'s rows after this batch's.
    pub fn append(&mut self, other: &Batch) {
        let cat = |a: &Array2<f64>, b: &Array2<f64>| {
            ndarray::concatenate(ndarray::Axis(0), &[a.view(), b.view()])
                .expect("batches of one buffer's widths")
        };
        self.obs = cat(&self.obs, &other.obs);
        self.acts = cat(&self.acts, &other.acts);
        self.next_obs = cat(&self.next_obs, &other.next_obs);
        self.rewards.extend_from_slice(&other.rewards);
        self.discounts.extend_from_slice(&other.discounts);
        self.terminated.extend_from_slice(&other.terminated);
        self.absorbing.extend_from_slice(&other.absorbing);
    }
}

impl Default for Batch {
    fn default() -> Self {
        Batch {
            obs: Array2::zeros((0, 0)),
            acts: Array2::zeros((0, 0)),
            rewards: Vec::new(),
            next_obs: Array2::zeros((0, 0)),
            discounts: Vec::new(),
            terminated: Vec::new(),
            absorbing: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::td::td_target;

    fn boxed(d: usize) -> ActionSpace {
        ActionSpace::Continuous {
            low: vec![-1.0; d],
            high: vec![1.0; d],
        }
    }

    /// Push 1-D steps (x, terminated, truncated) whose s, a, r, s′ read x, 10x, x, x + ½.
    fn push_all(buf: &mut ReplayBuffer, lane: usize, steps: &[(f64, bool, bool)]) -> Vec<usize> {
        steps
            .iter()
            .map(|&(x, terminated, truncated)| {
                buf.push(
                    lane,
                    &Transition {
                        obs: &[x],
                        action: ActionRef::Continuous(&[x * 10.0]),
                        reward: x,
                        next_obs: &[x + 0.5],
                        terminated,
                        truncated,
                        absorbing: false,
                    },
                )
                .unwrap()
            })
            .collect()
    }

    /// The size counted by hand: 10 × (8 × (3 + 3 + 2 + 1) + 1) bytes; what `new` reserves
    /// is that much.
    #[test]
    fn bytes_for_counts_every_array() {
        assert_eq!(ReplayBuffer::bytes_for(10, 3, 2), 730);
        assert_eq!(ReplayBuffer::bytes_for(0, 3, 2), 0);
        assert_eq!(
            ReplayBuffer::bytes_for(usize::MAX, usize::MAX, usize::MAX),
            {
                let per = 8 * (3 * usize::MAX as u128 + 1) + 1;
                (usize::MAX as u128).saturating_mul(per)
            }
        );
        let buf = ReplayBuffer::new(10, 2, 3, &boxed(2)).unwrap();
        let reserved: usize = buf
            .lanes
            .iter()
            .map(|l| {
                8 * (l.obs.capacity()
                    + l.next_obs.capacity()
                    + l.acts.capacity()
                    + l.rewards.capacity())
                    + l.flags.capacity()
            })
            .sum();
        assert!(reserved as u128 >= ReplayBuffer::bytes_for(10, 3, 2));
        assert!(buf.is_empty());
        assert_eq!(buf.capacity(), 10);
    }

    #[test]
    fn an_absurd_capacity_is_refused_in_one_line() {
        let e = ReplayBuffer::new(usize::MAX / 2, 1, 17, &boxed(6)).unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, Error::Invalid(_)));
        assert!(
            msg.starts_with("a replay buffer of 9223372036854775807 transitions")
                && msg.contains("would need")
                && msg.contains("of memory"),
            "{msg}"
        );
        assert!(!msg.contains('\n'), "{msg}");
        // Fewer transitions than lanes is refused too.
        assert!(ReplayBuffer::new(3, 4, 1, &boxed(1)).is_err());
    }

    /// Capacity 3: after five pushes the ring holds steps 2, 3, 4, step 3 and 4 in the slots
    /// of the overwritten 0 and 1.
    #[test]
    fn the_ring_overwrites_the_oldest() {
        let mut buf = ReplayBuffer::new(3, 1, 1, &boxed(1)).unwrap();
        let slots = push_all(
            &mut buf,
            0,
            &[0.0, 1.0, 2.0, 3.0, 4.0].map(|x| (x, false, false)),
        );
        assert_eq!(slots, [0, 1, 2, 0, 1]);
        assert_eq!(buf.len(), 3);
        let read: Vec<f64> = (0..3).map(|s| buf.get(s).reward).collect();
        assert_eq!(read, [3.0, 4.0, 2.0]);
        let t = buf.get(0);
        assert_eq!(t.obs, [3.0]);
        assert_eq!(t.next_obs, [3.5]);
        assert_eq!(t.action, ActionRef::Continuous(&[30.0]));
        // In time order 2 → 3 → 4: step 2's successor is slot 0, the newest has none.
        assert_eq!(buf.successor(2), Some(0));
        assert_eq!(buf.successor(0), Some(1));
        assert_eq!(buf.successor(1), None);
    }

    #[test]
    fn push_names_what_does_not_fit() {
        let mut c = ReplayBuffer::new(4, 1, 2, &boxed(2)).unwrap();
        let mut d = ReplayBuffer::new(4, 1, 2, &ActionSpace::Discrete(3)).unwrap();
        let t = Transition {
            obs: &[0.0, 1.0],
            action: ActionRef::Continuous(&[0.1, 0.2]),
            reward: 1.0,
            next_obs: &[1.0, 2.0],
            terminated: false,
            truncated: false,
            absorbing: true,
        };
        assert!(c.push(0, &t).is_ok());
        let err = |b: &mut ReplayBuffer, t: Transition<'_>| b.push(0, &t).unwrap_err().to_string();
        assert!(err(&mut c, Transition { obs: &[0.0], ..t }).contains("obs has 1 components"));
        assert!(
            err(
                &mut c,
                Transition {
                    next_obs: &[0.0; 3],
                    ..t
                }
            )
            .contains("next_obs")
        );
        let one = Transition {
            action: ActionRef::Continuous(&[0.1]),
            ..t
        };
        assert!(err(&mut c, one).contains("action has 1 components, expected 2"));
        let nan = Transition {
            reward: f64::NAN,
            ..t
        };
        assert!(err(&mut c, nan).contains("not finite"));
        assert!(err(&mut d, t).contains("continuous action for 3 discrete"));
        let out = Transition {
            action: ActionRef::Discrete(3),
            ..t
        };
        assert!(err(&mut d, out).contains("action 3 is not in 0..3"));
        assert!(c.push(1, &t).unwrap_err().to_string().contains("lane 1"));
        // A discrete index comes back as it went in, and flags are kept apart.
        let two = Transition {
            action: ActionRef::Discrete(2),
            ..t
        };
        let s = d.push(0, &two).unwrap();
        let back = d.get(s);
        assert_eq!(back.action, ActionRef::Discrete(2));
        assert!(back.absorbing && !back.terminated && !back.truncated);
        assert_eq!(c.len(), 1);
    }

    #[test]
    fn sampling_is_reproducible_by_seed() {
        let mut buf = ReplayBuffer::new(100, 1, 1, &boxed(1)).unwrap();
        let xs: Vec<(f64, bool, bool)> = (0..100).map(|i| (i as f64, false, false)).collect();
        push_all(&mut buf, 0, &xs);
        let a = buf.sample(64, &mut sampler(7)).unwrap();
        let b = buf.sample(64, &mut sampler(7)).unwrap();
        let c = buf.sample(64, &mut sampler(8)).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        let empty = ReplayBuffer::new(4, 1, 1, &boxed(1)).unwrap();
        assert!(empty.sample(1, &mut sampler(7)).is_err());
    }

    /// Pearson's χ² of `counts` against equal expected counts.
    fn chi_square(counts: &[usize]) -> f64 {
        let n: usize = counts.iter().sum();
        let e = n as f64 / counts.len() as f64;
        counts.iter().map(|&c| (c as f64 - e).powi(2) / e).sum()
    }

    /// Three lanes holding 10, 7 and 3 transitions: 200 000 draws from a fixed seed put every
    /// one of the 20 within a χ² bound (19 degrees of freedom: mean 19, sd √38; the bound is 8
    /// sd above, p < 10⁻⁶), and the same bound rejects the classic bug of drawing a lane
    /// uniformly and then a row (which favours the short lane's rows 10 : 3).
    #[test]
    fn sampling_is_uniform_over_transitions() {
        let mut buf = ReplayBuffer::new(30, 3, 1, &boxed(1)).unwrap();
        for (lane, n) in [(0, 10), (1, 7), (2, 3)] {
            let xs: Vec<(f64, bool, bool)> = (0..n).map(|i| (i as f64, false, false)).collect();
            push_all(&mut buf, lane, &xs);
        }
        let stored: Vec<usize> = (0..30).filter(|&s| buf.locate_opt(s)).collect();
        assert_eq!(stored.len(), 20);
        let bound = 19.0 + 8.0 * 38f64.sqrt();
        let draws = 200_000;
        let mut counts = vec![0usize; 30];
        for s in buf.sample(draws, &mut sampler(11)).unwrap() {
            counts[s] += 1;
        }
        let held: Vec<usize> = stored.iter().map(|&s| counts[s]).collect();
        assert_eq!(
            held.iter().sum::<usize>(),
            draws,
            "a slot outside the stored"
        );
        let chi = chi_square(&held);
        assert!(chi < bound, "χ² = {chi} over the bound {bound}");

        let mut rng = sampler(11);
        let mut biased = vec![0usize; 30];
        for _ in 0..draws {
            let lane = rng.random_range(0..3);
            let row = rng.random_range(0..buf.lanes[lane].len());
            biased[lane * 10 + row] += 1;
        }
        let held: Vec<usize> = stored.iter().map(|&s| biased[s]).collect();
        assert!(chi_square(&held) > bound);
    }

    /// Rewards 1, 2, 3, 4 in one episode, γ = ½, n = 3 from the first: 1 + 1 + ¾ = 2.75,
    /// discount ⅛, bootstrapped from the third step's s′.
    #[test]
    fn n_step_is_the_discounted_sum() {
        let mut buf = ReplayBuffer::new(8, 1, 1, &boxed(1)).unwrap();
        push_all(
            &mut buf,
            0,
            &[1.0, 2.0, 3.0, 4.0].map(|x| (x, false, false)),
        );
        let ns = buf.n_step(0, 3, 0.5);
        assert_eq!(
            ns,
            NStep {
                ret: 2.75,
                steps: 3,
                discount: 0.125,
                last: 2,
                terminated: false
            }
        );
        // n = 1 is the one-step target's parts.
        let one = buf.n_step(1, 1, 0.9);
        assert_eq!((one.ret, one.discount, one.last), (2.0, 0.9, 1));
        // From the third step only two are stored: 3 + 4·½, bootstrapped from the newest.
        let short = buf.n_step(2, 5, 0.5);
        assert_eq!((short.ret, short.steps, short.discount), (5.0, 2, 0.25));
        assert!(!short.terminated);
    }

    /// Episode A (rewards 1, 2, 3) is cut by the time limit at its third step, B (5, 7)
    /// terminates at its second: from A's start the return stops at the truncation and
    /// bootstraps from its s′; from B's start it stops at the termination and does not. The
    /// one-step targets say the same through `td_target`.
    #[test]
    fn a_truncated_step_bootstraps_and_a_terminated_one_does_not() {
        let mut buf = ReplayBuffer::new(16, 1, 1, &boxed(1)).unwrap();
        push_all(
            &mut buf,
            0,
            &[
                (1.0, false, false),
                (2.0, false, false),
                (3.0, false, true),
                (5.0, false, false),
                (7.0, true, false),
                (11.0, false, false),
            ],
        );
        let g = 0.9;
        let v = |s: &[f64]| 100.0 + s[0];
        let a = buf.n_step(0, 10, g);
        assert_eq!((a.steps, a.last, a.terminated), (3, 2, false));
        assert!((a.ret - (1.0 + g * 2.0 + g * g * 3.0)).abs() < 1e-12);
        let y = td_target(a.ret, a.discount, a.terminated, v(buf.get(a.last).next_obs));
        assert!((y - (a.ret + g.powi(3) * 103.5)).abs() < 1e-12);
        let b = buf.n_step(3, 10, g);
        assert_eq!((b.steps, b.last, b.terminated), (2, 4, true));
        let y = td_target(b.ret, b.discount, b.terminated, v(buf.get(b.last).next_obs));
        assert_eq!(y, 5.0 + g * 7.0);
        // One step.
        let t = buf.get(2);
        assert_eq!(td_target(t.reward, g, t.terminated, 50.0), 3.0 + g * 50.0);
        let t = buf.get(4);
        assert_eq!(td_target(t.reward, g, t.terminated, 50.0), 7.0);
        // Also in a gathered batch.
        let mut batch = Batch::default();
        buf.gather(&[0, 3, 4], 10, g, &mut batch);
        assert_eq!(batch.terminated, [false, true, true]);
        assert_eq!(batch.next_obs.column(0).to_vec(), [3.5, 7.5, 7.5]);
        assert_eq!(batch.obs.column(0).to_vec(), [1.0, 5.0, 7.0]);
        assert_eq!(batch.acts.column(0).to_vec(), [10.0, 50.0, 70.0]);
        assert!((batch.rewards[0] - a.ret).abs() < 1e-15 && batch.discounts[1] == g * g);
    }

    /// A lane's return follows its own steps only, and stops where the ring's oldest begins.
    #[test]
    fn n_step_stays_in_its_lane_and_its_ring() {
        let mut buf = ReplayBuffer::new(6, 2, 1, &boxed(1)).unwrap();
        push_all(&mut buf, 0, &[(1.0, false, false), (2.0, false, false)]);
        push_all(&mut buf, 1, &[(100.0, false, false)]);
        push_all(&mut buf, 0, &[(4.0, false, false)]);
        let ns = buf.n_step(0, 5, 1.0);
        assert_eq!((ns.ret, ns.steps, ns.last), (7.0, 3, 2));
        // Lane 0 full (rows 1, 2, 0 in time order after one more push): from row 1 the
        // return runs 2 + 4 + 8 and stops at the newest, never wrapping into the overwritten.
        push_all(&mut buf, 0, &[(8.0, false, false)]);
        let ns = buf.n_step(1, 5, 1.0);
        assert_eq!((ns.ret, ns.steps, ns.last), (14.0, 3, 0));
        assert_eq!(buf.n_step(0, 5, 1.0).steps, 1);
        assert_eq!(buf.n_step(3, 5, 1.0).ret, 100.0);
    }

    impl ReplayBuffer {
        fn locate_opt(&self, slot: usize) -> bool {
            let (lane, row) = (slot / self.per_lane, slot % self.per_lane);
            self.lanes.get(lane).is_some_and(|l| row < l.len())
        }
    }
}
