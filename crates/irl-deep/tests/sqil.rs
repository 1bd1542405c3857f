//! SQIL: the demonstrations' buffer (reward 1, terminations where they ended so), balanced
//! minibatches, and imitation of a hand-written CartPole controller.

use irl::demos::Trajectories;
use irl_deep::expert::expert_data;
use irl_deep::policy::ActionSpace;
use irl_deep::rl::replay::{ActionRef, Batch, Minibatches, ReplayBuffer, Transition};
use irl_deep::sqil::{SqilAgent, demo_buffer, learn_sqil};
use irl_gym::make;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[path = "common/cartpole.rs"]
mod cartpole;
use cartpole::{controller, demos};

/// `n` episodes of the controller, each cut at `cut` steps, every end flagged `terminal`.
fn scripted_demos(n: usize, cut: usize, seed: u64) -> Trajectories {
    demos(n, seed, cut, true, controller)
}

/// Every demonstrated step is a row with reward 1; only a trajectory that ended in a fall
/// is terminated (a cut one bootstraps), whatever its `terminal` flag says.
#[test]
fn demonstrations_buffer_rewards_one_and_keeps_terminations() {
    let env = make("CartPole-v1").unwrap();
    // Cut at 30 steps: none falls by then; then uncut ones, which run to the time limit.
    for (cut, want_terminal) in [(30, 0), (usize::MAX, 0)] {
        let demos = expert_data(&scripted_demos(3, cut, 1), env.as_ref()).unwrap();
        let buf = demo_buffer(&demos, 4, &ActionSpace::Discrete(2)).unwrap();
        assert_eq!(buf.len(), demos.obs.nrows());
        let mut terminated = 0;
        for slot in 0..buf.len() {
            let t = buf.get(slot);
            assert_eq!(t.reward, 1.0);
            assert_eq!(t.obs, demos.obs.row(slot).as_slice().unwrap());
            terminated += usize::from(t.terminated);
        }
        assert_eq!(terminated, want_terminal, "cut at {cut}");
    }
    // Always pushing right falls: every episode ends in a termination.
    let falls = scripted_demos_pushing_right();
    let demos = expert_data(&falls, env.as_ref()).unwrap();
    let buf = demo_buffer(&demos, 4, &ActionSpace::Discrete(2)).unwrap();
    let terminated = (0..buf.len()).filter(|&s| buf.get(s).terminated).count();
    assert_eq!(terminated, 2);
}

/// Two episodes of always pushing right: CartPole falls within a few dozen steps.
fn scripted_demos_pushing_right() -> Trajectories {
    demos(2, 3, usize::MAX, true, |_| 1)
}

/// A balanced batch: ⌈b/2⌉ rows from the agent's buffer (its reward 0), ⌊b/2⌋ from the
/// demonstrations' (reward 1), and the same stream gives the same batch.
#[test]
fn balanced_batches_take_half_from_each() {
    let space = ActionSpace::Discrete(2);
    let mut agent = ReplayBuffer::new(100, 1, 4, &space).unwrap();
    for i in 0..50 {
        let o = [i as f64; 4];
        agent
            .push(
                0,
                &Transition {
                    obs: &o,
                    action: ActionRef::Discrete(0),
                    reward: 0.0,
                    next_obs: &o,
                    terminated: false,
                    truncated: false,
                    absorbing: false,
                },
            )
            .unwrap();
    }
    let env = make("CartPole-v1").unwrap();
    let demos = expert_data(&scripted_demos(2, 40, 4), env.as_ref()).unwrap();
    let m = Minibatches::Balanced {
        demos: demo_buffer(&demos, 4, &space).unwrap(),
        absorbing: false,
    };
    let (mut a, mut b) = (Batch::default(), Batch::default());
    m.draw(
        &agent,
        9,
        1,
        0.99,
        &mut ChaCha8Rng::seed_from_u64(5),
        &mut a,
    )
    .unwrap();
    m.draw(
        &agent,
        9,
        1,
        0.99,
        &mut ChaCha8Rng::seed_from_u64(5),
        &mut b,
    )
    .unwrap();
    assert_eq!(a, b);
    assert_eq!(a.rewards, [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0]);
    assert_eq!(a.obs.nrows(), 9);
}

/// SQIL on soft Q-learning (CartPole's defaults) from 10 demonstrations of the controller,
/// without the environment's reward: far above a random policy (about 22) in 10 000 steps.
#[test]
fn sqil_learns_cartpole() {
    let env = make("CartPole-v1").unwrap();
    let demos = expert_data(&scripted_demos(10, usize::MAX, 0), env.as_ref()).unwrap();
    let SqilAgent::SoftQ(cfg) = SqilAgent::for_env("CartPole-v1", true) else {
        unreachable!()
    };
    let agent = SqilAgent::SoftQ(irl_deep::rl::dqn::DqnConfig {
        evaluations: 4,
        eval_episodes: 5,
        ..cfg
    });
    let run = learn_sqil(
        "CartPole-v1".into(),
        &demos,
        &agent,
        10_000,
        0,
        None,
        &irl::progress::NoProgress,
    )
    .unwrap();
    let evals: Vec<_> = run.log.iter().filter_map(|r| r.eval).collect();
    eprintln!("SQIL (soft-q) CartPole-v1, 10k steps: evaluations {evals:?}");
    let last = evals.last().unwrap().0;
    assert!(last >= 400.0, "last evaluation {last}");
}

/// The absorbing state's value by hand: r̄ = d/(d + a) over both sides' shares of
/// terminations, V = r̄/(1 − γ); a terminated row's target gains γ·V.
#[test]
fn the_absorbing_value_is_the_sides_share_over_one_minus_gamma() {
    use irl_deep::rl::replay::balanced_absorbing_value;
    let space = ActionSpace::Discrete(2);
    let buffer = |n: usize, terminated: usize| {
        let mut b = ReplayBuffer::new(n, 1, 4, &space).unwrap();
        for i in 0..n {
            let o = [i as f64; 4];
            let t = Transition {
                obs: &o,
                action: ActionRef::Discrete(1),
                reward: 0.0,
                next_obs: &o,
                terminated: i < terminated,
                truncated: false,
                absorbing: false,
            };
            b.push(0, &t).unwrap();
        }
        b
    };
    let g = 0.99;
    let (demos, none) = (buffer(9, 1), buffer(9, 0));
    assert_eq!(balanced_absorbing_value(&demos, &none, g), 1.0 / (1.0 - g));
    assert_eq!(balanced_absorbing_value(&none, &demos, g), 0.0);
    assert_eq!(balanced_absorbing_value(&none, &none, g), 0.0);
    // Shares 1/10 and 3/12: r̄ = 0.1 / 0.35.
    let v = balanced_absorbing_value(&demos, &buffer(9, 3), g);
    assert!((v - (0.1 / 0.35) / (1.0 - g)).abs() < 1e-12, "{v}");
    // In a balanced batch every terminated row gains γ·V; the others keep their reward.
    let m = Minibatches::Balanced {
        demos: buffer(9, 9),
        absorbing: true,
    };
    let agent = buffer(9, 0);
    let mut out = Batch::default();
    m.draw(&agent, 8, 1, g, &mut ChaCha8Rng::seed_from_u64(1), &mut out)
        .unwrap();
    let v = balanced_absorbing_value(&buffer(9, 9), &agent, g);
    for (i, &r) in out.rewards.iter().enumerate() {
        let want = if out.terminated[i] { g * v } else { 0.0 };
        assert!((r - want).abs() < 1e-12, "row {i}: {r} vs {want}");
    }
    assert_eq!(out.terminated.iter().filter(|&&t| t).count(), 4);
    // The count follows the ring: overwritten terminations leave it.
    let mut ring = ReplayBuffer::new(3, 1, 4, &space).unwrap();
    for i in 0..5 {
        let o = [0.0; 4];
        let t = Transition {
            obs: &o,
            action: ActionRef::Discrete(0),
            reward: 0.0,
            next_obs: &o,
            terminated: i < 2,
            truncated: false,
            absorbing: false,
        };
        ring.push(0, &t).unwrap();
        assert_eq!(ring.terminated(), [1, 2, 2, 1, 0][i], "after push {i}");
    }
}
