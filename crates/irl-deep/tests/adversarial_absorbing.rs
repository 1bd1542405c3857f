//! Absorbing states (Kostrikov et al. 2019): which demonstrations terminate (a time-limit end
//! flagged `terminal`, as imitation writes it, is a truncation), the same absorbing rows for
//! the expert's and the learner's discriminator samples, the generator's bootstrap from the
//! absorbing reward, and a short GAIL run on Acrobot, whose episodes end on success.

use irl::demos::{Actions, Observations, Trajectories};
use irl_deep::adversarial::absorbing::{AbsorbingWeight, absorbing_value};
use irl_deep::adversarial::airl::Transitions;
use irl_deep::adversarial::gail::{GailConfig, GailReward, train_gail};
use irl_deep::expert::expert_data;
use irl_deep::policy::{Policy, ValueNet};
use irl_deep::rl::rollout::action_space_of;
use irl_deep::rl::{Collector, RewardSource, RolloutBuffer, TransitionBatch, run_episodes};
use irl_gym::make;
use ndarray::{Array2, s};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// CartPole trajectories of the given lengths and `terminal` flags; the last observation of
/// trajectory i has pole angle `last_theta[i]`.
fn cartpole_demos(lengths: &[usize], terminal: &[bool], last_theta: &[f64]) -> Trajectories {
    let mut obs = Vec::new();
    for (&t, &th) in lengths.iter().zip(last_theta) {
        for k in 0..=t {
            let theta = if k == t { th } else { 0.01 };
            obs.extend_from_slice(&[0.0, 0.1, theta, -0.1]);
        }
    }
    let rows = obs.len() / 4;
    let acts = (0..lengths.iter().sum::<usize>()).map(|i| i % 2).collect();
    Trajectories::new(
        Observations::Vectors(Array2::from_shape_vec((rows, 4), obs).unwrap()),
        Actions::Discrete(acts),
        lengths,
        terminal.to_vec(),
        None,
    )
    .unwrap()
}

/// Terminated: flagged and ending in a state where the pole has fallen. Truncated: flagged at
/// the time limit with the pole up (imitation's `terminal` for a time-limit end), or not
/// flagged at all.
#[test]
fn truncation_is_not_termination() {
    let env = make("CartPole-v1").unwrap();
    let demos = cartpole_demos(
        &[500, 30, 500, 40],
        &[true, true, true, false],
        &[0.05, 0.25, 0.3, 0.25],
    );
    let e = expert_data(&demos, env.as_ref()).unwrap();
    let ends: Vec<usize> = (0..e.len()).filter(|&k| e.terminal[k]).collect();
    assert_eq!(ends, vec![500 + 30 - 1, 500 + 30 + 500 - 1]);
    assert_eq!(e.n_terminated(), 2);
}

/// A trajectory cut short with the pole up (imitation's files cut to their first steps flag
/// every end) is a truncation, whatever its length; the file's own `terminated` key decides
/// when present, and one that calls a trajectory terminated where the task's test says the
/// episode goes on is refused, naming the key and the index.
#[test]
fn a_cut_is_not_a_fall_and_the_files_key_decides() {
    use irl::demos::Ends;
    let env = make("CartPole-v1").unwrap();
    let demos = cartpole_demos(&[30, 40], &[true, true], &[0.01, 0.25]);
    let e = expert_data(&demos, env.as_ref()).unwrap();
    assert_eq!(e.n_terminated(), 1);
    assert!(e.terminal[30 + 40 - 1]);
    assert!(e.termination_rule.contains("termination test"));
    let keyed = demos
        .clone()
        .with_ends(Ends {
            terminated: vec![false, false],
            truncated: vec![true, true],
        })
        .unwrap();
    let e = expert_data(&keyed, env.as_ref()).unwrap();
    assert_eq!(e.n_terminated(), 0);
    assert!(e.termination_rule.contains("`terminated`"));
    let wrong = demos
        .with_ends(Ends {
            terminated: vec![true, true],
            truncated: vec![false, false],
        })
        .unwrap();
    let err = expert_data(&wrong, env.as_ref()).unwrap_err().to_string();
    assert!(
        err.contains("key `terminated`: index 0") && err.contains("termination test"),
        "{err}"
    );
}

/// The learner's batch and the demonstrations get the same treatment: one absorbing row (all
/// 0 but the indicator) per termination, none for a truncation, for GAIL's inputs and AIRL's
/// transitions alike.
#[test]
fn expert_and_learner_samples_get_the_same_absorbing_rows() {
    let env = make("CartPole-v1").unwrap();
    let demos = cartpole_demos(&[20, 500], &[true, true], &[0.3, 0.0]);
    let expert = expert_data(&demos, env.as_ref()).unwrap();
    let mut gail = GailReward::new(
        GailConfig::trpo("CartPole-v1"),
        &expert,
        &env.action_space(),
        0,
    );
    // Inputs: 4 observation columns, 2 one-hot actions, the indicator.
    assert_eq!(gail.expert_x.dim(), (520 + 1, 7));
    let abs = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
    assert_eq!(gail.expert_x.row(520).to_vec(), abs);
    assert!(gail.expert_x.slice(s![..520, 6]).iter().all(|&v| v == 0.0));

    let n = 6;
    let obs = Array2::from_shape_fn((n, 4), |(i, j)| 0.01 * (i + j) as f64);
    let acts = Array2::from_shape_fn((n, 1), |(i, _)| (i % 2) as f64);
    let zeros = vec![0.0; n];
    let terminated = [false, true, false, false, false, false];
    let truncated = [false, false, false, true, false, false];
    let batch = TransitionBatch {
        obs: obs.view(),
        acts: acts.view(),
        next_obs: obs.view(),
        env_rewards: &zeros,
        terminated: &terminated,
        truncated: &truncated,
        episode_len: &[0, 2, 0, 4, 0, 0],
    };
    let mut out = vec![0.0; n];
    gail.rewards(&batch, &mut out);
    assert_eq!(gail.learner_x.nrows(), n + 1);
    assert_eq!(gail.learner_x.row(n).to_vec(), abs);
    let r_abs = gail.absorbing_reward().expect("absorbing reward");
    assert!(r_abs.is_finite() && r_abs >= 0.0, "{r_abs}");

    // Without absorbing states: no indicator, no extra rows, no absorbing reward.
    let cfg = GailConfig {
        absorbing: false,
        ..GailConfig::trpo("CartPole-v1")
    };
    let mut plain = GailReward::new(cfg, &expert, &env.action_space(), 0);
    assert_eq!(plain.expert_x.dim(), (520, 6));
    plain.rewards(&batch, &mut out);
    assert_eq!(plain.learner_x.nrows(), n);
    assert_eq!(plain.absorbing_reward(), None);

    // AIRL: a terminated step leads to s_a, which then holds the occupancy of the steps left
    // to the time limit (or one transition per termination), on both sides alike.
    let norm = expert.obs_normalizer();
    let len = [0, 2, 0, 4, 0, 0];
    let remaining = Some((AbsorbingWeight::Remaining, 500));
    let t = Transitions::new(&norm, obs.view(), obs.view(), &terminated, &len, remaining);
    assert_eq!((t.len(), t.occupancy.absorbing), (n, 498.0));
    let abs5 = [0.0, 0.0, 0.0, 0.0, 1.0];
    assert_eq!(t.s_next.row(1).to_vec(), abs5);
    assert_ne!(t.s_next.row(3).to_vec(), abs5, "a truncation goes on");
    assert!(
        t.terminal.iter().all(|&f| !f),
        "h(s_a) is pinned by the input, not a flag"
    );
    let one = Some((AbsorbingWeight::One, 500));
    let t1 = Transitions::new(&norm, obs.view(), obs.view(), &terminated, &len, one);
    assert_eq!(t1.occupancy.absorbing, 1.0);
    let te = Transitions::of_demos(&norm, &expert, Some(AbsorbingWeight::Remaining));
    assert_eq!((te.len(), te.occupancy.absorbing), (520, 480.0));
    assert_eq!(te.s_next.row(19).to_vec(), abs5);
    assert_eq!(te.s_next.row(519).slice(s![4]).into_scalar(), &0.0);
    let none = Transitions::of_demos(&norm, &expert, None);
    assert_eq!((none.s.ncols(), none.occupancy.absorbing), (4, 0.0));
    assert!(
        none.terminal[19] && !none.terminal[519],
        "without: h(s') = 0 at termination"
    );
}

/// A reward source with reward 0 everywhere and absorbing reward 1.
struct Absorbing1;
impl RewardSource for Absorbing1 {
    fn rewards(&mut self, _b: &TransitionBatch<'_>, out: &mut [f64]) {
        out.fill(0.0);
    }
    fn absorbing_reward(&self) -> Option<f64> {
        Some(1.0)
    }
}

/// The generator sees a terminal step's future as γ·r(s_a)/(1 − γ); a truncated step's as
/// γ·V(final observation); every other step's reward is the source's.
#[test]
fn terminal_steps_bootstrap_from_the_absorbing_reward() {
    let (n_envs, n_steps, gamma) = (4, 200, 0.9);
    // Acrobot's 500-step limit is never reached here; CartPole's short episodes terminate.
    let mut col = Collector::new("CartPole-v1", n_envs, 3, false, None).unwrap();
    let d = col.venv.obs_dim();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let space = action_space_of(&col.venv.action_space());
    let policy = Policy::new(d, space, &[8], 0.0, &mut rng);
    let value = ValueNet::new(d, &[8], &mut rng);
    let mut buf = RolloutBuffer::new(n_steps, n_envs, d, 1);
    col.collect(&policy, &value, &mut Absorbing1, gamma, 0.95, &mut buf)
        .unwrap();
    let v_abs = absorbing_value(1.0, gamma);
    assert!((v_abs - 10.0).abs() < 1e-12);
    let mut ends = 0;
    for k in 0..buf.len() {
        if buf.terminated[k] {
            ends += 1;
            assert!((buf.rewards[k] - gamma * v_abs).abs() < 1e-12, "{k}");
            // GAE cut there: the return is that reward alone.
            assert!((buf.returns[k] - buf.rewards[k]).abs() < 1e-12);
        } else if !buf.truncated[k] {
            assert_eq!(buf.rewards[k], 0.0);
        }
    }
    assert!(ends > 10, "only {ends} terminations");
}

/// Acrobot's episodes end when the task is done, so a reward that only paid for surviving
/// would teach the generator to never finish. With absorbing states, 60k steps from 10
/// Stable-Baselines3 demonstrations already swing up.
#[test]
fn gail_learns_acrobot_where_ending_is_success() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/sb3/Acrobot-v1.npz"
    );
    let demos = Trajectories::read(std::path::Path::new(path)).unwrap();
    let env = make("Acrobot-v1").unwrap();
    let expert = expert_data(&demos, env.as_ref()).unwrap();
    assert_eq!(expert.n_terminated(), 10);
    let cfg = GailConfig::trpo("Acrobot-v1");
    let fit = train_gail(
        "Acrobot-v1",
        &expert,
        &cfg,
        60_000,
        0,
        None,
        &irl::NoProgress,
    )
    .unwrap();
    let eps = run_episodes(&fit.trained.policy, "Acrobot-v1", 20, 5, true).unwrap();
    let (mean, _) = eps.mean_std_return();
    assert!(mean > -150.0, "mean return {mean}");
}

/// Ten deterministic CartPole-v1 episodes of a PPO policy trained for 8k steps: each falls,
/// well before the time limit (docs/design/absorbing.md has their lengths).
fn falling_cartpole_demos() -> irl_deep::expert::ExpertData {
    use irl_deep::rl::{PpoConfig, train_ppo};
    let cfg = PpoConfig {
        evaluations: 0,
        ..PpoConfig::for_env("CartPole-v1")
    };
    let mut env_reward = irl_deep::rl::EnvReward;
    let t = train_ppo(
        "CartPole-v1",
        &cfg,
        8000,
        0,
        &mut env_reward,
        &irl::NoProgress,
    )
    .unwrap();
    let eps = run_episodes(&t.policy, "CartPole-v1", 10, 0, true).unwrap();
    assert!(eps.terminal.iter().all(|t| *t), "the demonstrator falls");
    let demos = eps.to_trajectories(true).unwrap();
    expert_data(&demos, make("CartPole-v1").unwrap().as_ref()).unwrap()
}

/// Mean deterministic episode length of `policy` on CartPole-v1 (its return).
fn cartpole_length(policy: &Policy) -> f64 {
    run_episodes(policy, "CartPole-v1", 20, 7, true)
        .unwrap()
        .mean_std_return()
        .0
}

/// A demonstrator that falls, but not at once: the learner must not learn to fall at once.
/// The absorbing state, which such a teacher occupies, is rated in the fixed-horizon measure
/// and the live states in the discriminator's (live-conditional) one unless the live logits
/// are shifted by ln(L_T/L_L); unshifted, both learned to fall within a few tens of steps
/// (docs/design/absorbing.md).
#[test]
fn adversarial_learners_do_not_fall_at_once_where_the_teacher_falls_later() {
    use irl_deep::adversarial::airl::{AirlConfig, train_airl};
    let expert = falling_cartpole_demos();
    let teacher = expert.len() as f64 / expert.n_traj as f64;
    assert!((100.0..200.0).contains(&teacher), "{teacher}");
    let gail = train_gail(
        "CartPole-v1",
        &expert,
        &GailConfig::trpo("CartPole-v1"),
        150_000,
        3,
        None,
        &irl::NoProgress,
    )
    .unwrap();
    let l = cartpole_length(&gail.trained.policy);
    assert!(
        l > 0.6 * teacher,
        "GAIL: episodes of {l} steps, teacher {teacher}"
    );
    let airl = train_airl(
        "CartPole-v1",
        &expert,
        &AirlConfig::trpo("CartPole-v1"),
        150_000,
        0,
        None,
        &irl::NoProgress,
    )
    .unwrap();
    let l = cartpole_length(&airl.trained.policy);
    assert!(
        l > 0.4 * teacher,
        "AIRL: episodes of {l} steps, teacher {teacher}"
    );
}

/// AIRL with continuous actions: s_a's g is the optimal discriminator's ln(ρ_T/ρ_L) plus the
/// learner's mean log π over the rollout (the level of log π that f carries alive), and its
/// reward (logit form, before scaling) is g(s_a) − w·log π(s_a) = ln(ρ_T/ρ_L) + (1 − w)·log π;
/// with discrete actions log π(s_a) = 0.
#[test]
fn airl_absorbing_reward_carries_the_level_of_log_pi() {
    use irl_deep::adversarial::absorbing::Occupancy;
    use irl_deep::adversarial::airl::{AirlConfig, AirlReward, absorbing_log_ratio};
    use irl_deep::expert::ExpertData;
    use irl_deep::policy::ActionSpace;
    // Two demonstrations of MountainCarContinuous-v0 (time limit 999): 3 steps ending in a
    // termination, then 2 steps truncated.
    let obs = Array2::from_shape_fn((5, 2), |(i, j)| 0.1 * i as f64 - 0.05 * j as f64);
    let expert = ExpertData {
        obs: obs.clone(),
        acts: Array2::from_shape_fn((5, 1), |(i, _)| 0.2 * i as f64 - 0.3),
        next_obs: obs.mapv(|v| v + 0.01),
        terminal: vec![false, false, true, false, false],
        episode_len: vec![0, 0, 3, 0, 0],
        time_limit: 999,
        n_traj: 2,
        termination_rule: "test",
    };
    let boxed = ActionSpace::Continuous {
        low: vec![-1.0],
        high: vec![1.0],
    };
    let n = 6;
    let l_obs = Array2::from_shape_fn((n, 2), |(i, j)| 0.03 * (i + j) as f64);
    let acts = Array2::from_shape_fn((n, 1), |(i, _)| 0.15 * i as f64 - 0.4);
    let zeros = vec![0.0; n];
    let terminated = [false, true, false, false, false, true];
    let batch = TransitionBatch {
        obs: l_obs.view(),
        acts: acts.view(),
        next_obs: l_obs.view(),
        env_rewards: &zeros,
        terminated: &terminated,
        truncated: &[false; 6],
        episode_len: &[0, 2, 0, 0, 0, 4],
    };
    let occ = |absorbing, others| Occupancy { absorbing, others };
    let ratio = absorbing_log_ratio(occ(996.0, 5.0), occ(997.0 + 995.0, 6.0));
    for space in [boxed, ActionSpace::Discrete(2)] {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let policy = Policy::new(2, space.clone(), &[4], -0.5, &mut rng);
        let cfg = AirlConfig {
            normalize_reward: false,
            ..AirlConfig::trpo("MountainCarContinuous-v0")
        };
        let w = cfg.entropy_weight;
        let mut airl = AirlReward::new(cfg, &expert, 0);
        airl.set_policy(&policy, None);
        let mut out = vec![0.0; n];
        airl.rewards(&batch, &mut out);
        let lp_abs = match space {
            ActionSpace::Discrete(_) => 0.0,
            _ => {
                let mut ws = policy.workspace();
                let lp = policy
                    .logp_entropy(l_obs.view(), acts.view(), &mut ws)
                    .0
                    .to_vec();
                assert!(lp.iter().all(|l| *l < 0.0), "{lp:?}");
                lp.iter().sum::<f64>() / n as f64
            }
        };
        let g_abs = airl.disc.g_abs;
        assert!(
            (g_abs - (ratio + lp_abs)).abs() < 1e-12,
            "{space:?}: {g_abs}"
        );
        let r_abs = airl.absorbing_reward().unwrap();
        let want = (ratio + (1.0 - w) * lp_abs).clamp(-10.0, 10.0);
        assert!((r_abs - want).abs() < 1e-12, "{space:?}: {r_abs} vs {want}");
    }
}
