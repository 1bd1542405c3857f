//! DAgger (Ross, Gordon & Bagnell 2011), the interactive baseline: behaviour cloning on the
//! states the learner itself visits, labelled by the expert.
//!
//! ```text
//! D ← the demonstrations (if any)
//! for round i = 0, 1, …:
//!   β_i = max(0, 1 − i / β_rampdown)
//!   roll out the mixture: at each step the expert's action with probability β_i, else the
//!     learner's (sampled)
//!   D ← D ∪ {(s, π_expert(s)) for every visited s}
//!   a few BC epochs on D, continuing from the current policy
//! ```
//!
//! imitation's `SimpleDAggerTrainer` defaults: β decays linearly over 15 rounds, 4 BC epochs per
//! round. The inputs are normalised by the first data set's statistics (the demonstrations',
//! or the first round's), frozen into the policy file as BC does.

use ndarray::{Array2, Axis, concatenate};

use irl::{Error, Progress, Result};

use crate::bc::{Bc, BcConfig};
use crate::checkpoint::{Checkpoint, State, Stateful};
use crate::expert::{ExpertData, obs_normalizer_of};
use crate::policy::{ObsNormalizer, Policy};
use crate::rl::rollout::action_space_of;
use crate::rl::run_episodes_with;

/// DAgger's settings.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DaggerConfig {
    /// Rounds of roll out, label, retrain.
    pub rounds: usize,
    /// Episodes rolled out per round.
    pub episodes_per_round: usize,
    /// Rounds over which β falls linearly from 1 to 0 (imitation: 15).
    pub beta_rampdown: usize,
    /// BC epochs on the aggregated data per round (imitation: 4).
    pub epochs_per_round: usize,
    /// The BC learner inside (its `epochs` is unused: see `epochs_per_round`).
    pub bc: BcConfig,
}

impl Default for DaggerConfig {
    fn default() -> Self {
        DaggerConfig {
            rounds: 10,
            episodes_per_round: 5,
            beta_rampdown: 15,
            epochs_per_round: 4,
            bc: BcConfig::default(),
        }
    }
}

impl DaggerConfig {
    /// Check the settings; the error names the first bad field.
    pub fn validate(&self) -> std::result::Result<(), String> {
        for (k, v) in [
            ("rounds", self.rounds),
            ("episodes_per_round", self.episodes_per_round),
            ("beta_rampdown", self.beta_rampdown),
            ("epochs_per_round", self.epochs_per_round),
        ] {
            if v == 0 {
                return Err(format!("`{k}` must be at least 1"));
            }
        }
        self.bc.validate()
    }

    /// β of round `i`: the probability that the expert acts.
    pub fn beta(&self, i: usize) -> f64 {
        (1.0 - i as f64 / self.beta_rampdown as f64).max(0.0)
    }
}

/// One round's log.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DaggerRound {
    /// β_i: the probability that the expert acted in the round.
    pub beta: f64,
    /// Size of the aggregated data set after the round.
    pub samples: usize,
    /// Mean return (simulator's) of the round's mixture episodes.
    pub mean_return: f64,
    /// The last BC epoch's loss.
    pub loss: f64,
}

/// The learned policy and the rounds' log.
pub struct DaggerFit {
    /// The learned policy, with the first data set's normaliser (acts on raw observations).
    pub policy: Policy,
    /// Each round's log.
    pub rounds: Vec<DaggerRound>,
    /// Environment steps taken.
    pub steps: u64,
}

/// DAgger on `env_id` with `expert` labelling, starting from `demos` when given.
pub fn train_dagger(
    env_id: &str,
    expert: &Policy,
    demos: Option<&ExpertData>,
    cfg: &DaggerConfig,
    seed: u64,
    checkpoint: Option<&Checkpoint>,
    progress: &dyn Progress,
) -> Result<DaggerFit> {
    cfg.validate()
        .map_err(|m| Error::invalid(format!("DAgger settings: {m}")))?;
    let env = irl_gym::make(env_id).map_err(|e| Error::invalid(e.to_string()))?;
    let space = action_space_of(&env.action_space());
    if expert.obs_dim() != env.obs_dim() || *expert.space() != space {
        return Err(Error::invalid(format!(
            "the expert policy's spaces ({} observations, {:?}) do not fit {env_id}",
            expert.obs_dim(),
            expert.space()
        )));
    }
    let discrete = space.is_discrete();
    let (mut obs, mut acts) = match demos {
        Some(d) => (d.obs.clone(), d.acts.clone()),
        None => (
            Array2::zeros((0, env.obs_dim())),
            Array2::zeros((0, env.action_space().dim())),
        ),
    };
    let mut norm: Option<ObsNormalizer> = demos.map(|d| d.obs_normalizer());
    let mut bc: Option<Bc> = None;
    let mut rounds = Vec::with_capacity(cfg.rounds.min(1 << 16));
    let mut steps = 0u64;
    progress.set_len(cfg.rounds as u64);
    let made_by = format!(
        "DAgger on {env_id}\n{cfg:?}\nseed {seed}\nexpert {:016x}\ndemonstrations {}",
        crate::checkpoint::fingerprint(expert.params().iter().map(|p| p.to_bits())),
        demos.map_or("none".into(), |d| format!("{:016x}", d.fingerprint()))
    );
    let total = cfg.rounds as u64;
    let mut start = 0;
    if let Some(st) = Checkpoint::resume(checkpoint, &made_by)? {
        start = st.count("loop.rounds", total)?;
        let (d, a) = (obs.ncols(), acts.ncols());
        // The rows follow from the data's own length (so no product can overflow); a length
        // that is not whole rows is refused below.
        let n = st.floats_any("loop.obs")?.len() / d.max(1);
        obs = Array2::from_shape_vec((n, d), st.finite("loop.obs", n * d)?.to_vec())
            .expect("checked length");
        acts = Array2::from_shape_vec((n, a), st.finite("loop.acts", n * a)?.to_vec())
            .expect("checked length");
        norm = Some(ObsNormalizer {
            mean: st.finite("loop.norm.mean", d)?.to_vec(),
            std: st.finite("loop.norm.std", d)?.to_vec(),
        });
        let mut b = Bc::new(d, space.clone(), &cfg.bc, seed)?;
        b.load_state("bc", &st)?;
        bc = Some(b);
        let log = st.floats_any("loop.log")?;
        if log.len() != 4 * start as usize {
            return Err(Error::invalid(format!(
                "checkpoint: key `loop.log`: {} values, expected 4 per round done ({start})",
                log.len()
            )));
        }
        rounds = log
            .chunks(4)
            .map(|r| DaggerRound {
                beta: r[0],
                samples: r[1] as usize,
                mean_return: r[2],
                loss: r[3],
            })
            .collect();
        steps = st.count("loop.steps", u64::MAX >> 1)?;
        progress.inc(start);
    }
    for i in start as usize..cfg.rounds {
        let beta = cfg.beta(i);
        // Round i's episodes use the streams of episodes i·K … i·K + K − 1.
        let learner = bc.as_ref().map(|b| {
            let mut p = b.policy.clone();
            p.set_normalizer(norm.clone());
            p
        });
        let round_seed = seed.wrapping_add(i as u64);
        let eps = run_episodes_with(
            env_id,
            cfg.episodes_per_round,
            round_seed,
            discrete,
            &|o, rng| {
                use rand::RngExt;
                let ov = ndarray::ArrayView2::from_shape((1, o.len()), o).expect("obs row");
                let u: f64 = rng.random();
                let a = match &learner {
                    Some(p) if u >= beta => {
                        let (mut a, _) = p.sample_actions(ov, rng);
                        p.clip_actions(&mut a);
                        a
                    }
                    _ => expert.act_deterministic(ov),
                };
                a.row(0).to_vec()
            },
        )?;
        // Label every visited state (not the final observations) with the expert's action.
        let visited: Vec<_> = eps
            .obs
            .iter()
            .map(|o| o.slice(ndarray::s![..o.nrows() - 1, ..]))
            .collect();
        let new_obs = concatenate(Axis(0), &visited).expect("same width");
        let labels = expert.act_deterministic(new_obs.view());
        steps += new_obs.nrows() as u64;
        obs = concatenate(Axis(0), &[obs.view(), new_obs.view()]).expect("same width");
        acts = concatenate(Axis(0), &[acts.view(), labels.view()]).expect("same width");
        let n = norm.get_or_insert_with(|| obs_normalizer_of(obs.view()));
        let x = n.apply(obs.view());
        if bc.is_none() {
            bc = Some(Bc::new(x.ncols(), space.clone(), &cfg.bc, seed)?);
        }
        let b = bc.as_mut().expect("created above");
        let log = b.fit(
            x.view(),
            acts.view(),
            cfg.epochs_per_round,
            &irl::NoProgress,
        )?;
        let (mean_return, _) = eps.mean_std_return();
        let r = DaggerRound {
            beta,
            samples: obs.nrows(),
            mean_return,
            loss: log.last().map_or(f64::NAN, |e| e.loss),
        };
        progress.message(&format!(
            "round {} β {:.2} return {:.1} samples {}",
            i + 1,
            beta,
            r.mean_return,
            r.samples
        ));
        progress.inc(1);
        rounds.push(r);
        if let Some(c) = checkpoint
            && c.due(i as u64 + 1, total)
        {
            let mut st = State::new();
            st.put_count("loop.rounds", i as u64 + 1);
            st.put(
                "loop.obs",
                obs.as_standard_layout().as_slice().expect("standard"),
            );
            st.put(
                "loop.acts",
                acts.as_standard_layout().as_slice().expect("standard"),
            );
            let nm = norm.as_ref().expect("set in the first round");
            st.put("loop.norm.mean", &nm.mean);
            st.put("loop.norm.std", &nm.std);
            b.save_state("bc", &mut st);
            let log: Vec<f64> = rounds
                .iter()
                .flat_map(|r| [r.beta, r.samples as f64, r.mean_return, r.loss])
                .collect();
            st.put("loop.log", &log);
            st.put_count("loop.steps", steps);
            c.save(st, &made_by)?;
        }
        progress.check()?;
    }
    let mut policy = bc.expect("at least one round").policy;
    policy.set_normalizer(norm);
    Ok(DaggerFit {
        policy,
        rounds,
        steps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Stopped after round 4 of 7 with saves every 2 rounds, then resumed: the policy and
    /// log of a run never stopped, bit for bit.
    #[test]
    fn a_resumed_run_is_the_uninterrupted_one() {
        use rand::SeedableRng;
        let mut init = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let expert = Policy::new(
            4,
            crate::policy::ActionSpace::Discrete(2),
            &[8],
            0.0,
            &mut init,
        );
        let cfg = DaggerConfig {
            rounds: 7,
            episodes_per_round: 2,
            epochs_per_round: 2,
            ..DaggerConfig::default()
        };
        let run = |ck: Option<&Checkpoint>, p: &dyn Progress| {
            train_dagger("CartPole-v1", &expert, None, &cfg, 5, ck, p)
        };
        let whole = run(None, &irl::NoProgress).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let ck = Checkpoint {
            dir: dir.path().to_path_buf(),
            every: 2,
            resume: false,
        };
        let r = run(Some(&ck), &crate::checkpoint::StopAfter::new(5));
        assert!(matches!(r, Err(Error::Interrupted)));
        let ck = Checkpoint { resume: true, ..ck };
        let resumed = run(Some(&ck), &irl::NoProgress).unwrap();
        assert_eq!(resumed.policy.params(), whole.policy.params());
        assert_eq!(resumed.rounds, whole.rounds);
        assert_eq!(resumed.steps, whole.steps);
    }

    /// imitation's `LinearBetaSchedule(15)`: 1, 14/15, …, 1/15, then 0.
    #[test]
    fn beta_falls_linearly_to_zero() {
        let c = DaggerConfig::default();
        assert_eq!(c.beta(0), 1.0);
        assert!((c.beta(5) - 10.0 / 15.0).abs() < 1e-15);
        assert_eq!(c.beta(15), 0.0);
        assert_eq!(c.beta(40), 0.0);
    }
}
