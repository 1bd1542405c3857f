//! GAIL: the discriminator's gradient against finite differences, its reward's sign
//! convention, and imitation of a hand-written CartPole controller.

use irl::demos::{Actions, Observations, Trajectories};
use irl_deep::adversarial::discriminator::Discriminator;
use irl_deep::adversarial::gail::{GailConfig, GailReward, train_gail};
use irl_deep::expert::expert_data;
use irl_deep::rl::run_episodes;
use irl_gym::make;
use ndarray::Array2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[path = "common/cartpole.rs"]
mod cartpole;
use cartpole::scripted_demos;

/// ∇φ of −mean_L log σ(z) − mean_T log(1 − σ(z)) + ½λ‖φ‖² by central differences.
#[test]
fn discriminator_gradient_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut d = Discriminator::new(4, &[6, 5], 1e-3, 0.02, &mut rng);
    let xl = Array2::from_shape_fn((9, 4), |(i, j)| ((i * 4 + j) as f64 * 0.53).sin() * 2.0);
    let xt = Array2::from_shape_fn((5, 4), |(i, j)| ((i * 4 + j) as f64 * 0.29).cos());
    let n = d.net.n_params();
    let mut g = vec![0.0; n];
    let (_, acc) = d.loss_and_grad(xl.view(), xt.view(), &mut g);
    assert!((0.0..=1.0).contains(&acc));
    let th = d.net.params().to_vec();
    let mut scratch = vec![0.0; n];
    let h = 1e-6;
    for k in 0..n {
        let mut t = th.clone();
        t[k] += h;
        d.net.set_params(&t);
        let (lp, _) = d.loss_and_grad(xl.view(), xt.view(), &mut scratch);
        t[k] -= 2.0 * h;
        d.net.set_params(&t);
        let (lm, _) = d.loss_and_grad(xl.view(), xt.view(), &mut scratch);
        let fd = (lp - lm) / (2.0 * h);
        assert!(
            (fd - g[k]).abs() < 1e-7 * (1.0 + fd.abs()),
            "param {k}: fd {fd} vs {}",
            g[k]
        );
    }
}

/// After training on well-separated sets, D says "learner" on the learner's samples, and the
/// reward −log D is higher on the teacher's.
#[test]
fn the_reward_is_high_where_the_discriminator_sees_the_teacher() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let xl = Array2::from_shape_fn((64, 2), |(i, _)| 1.0 + 0.01 * i as f64);
    let xt = Array2::from_shape_fn((64, 2), |(i, _)| -1.0 - 0.01 * i as f64);
    let mut d = Discriminator::new(2, &[8], 1e-2, 0.0, &mut rng);
    let mut first = f64::NAN;
    let mut last = (0.0, 0.0);
    for k in 0..300 {
        last = d.step(xl.view(), xt.view(), None);
        if k == 0 {
            first = last.0;
        }
    }
    assert!(last.0 < 0.1 * first, "loss {first} → {}", last.0);
    assert_eq!(last.1, 1.0);
    let zl = d.logits(xl.view());
    let zt = d.logits(xt.view());
    assert!(zl.iter().all(|&z| z > 0.0) && zt.iter().all(|&z| z < 0.0));
    let r = |z: f64| -(1.0 / (1.0 + (-z).exp())).ln();
    assert!(r(zt[0]) > r(zl[0]));
}

/// The reward source scales −log D to a unit root mean square (running statistics), keeping
/// it ≥ 0 and its ratios;
/// with `center_reward` it is standardised to mean 0.
#[test]
fn gail_reward_is_standardised() {
    use irl_deep::rl::{RewardSource, TransitionBatch};
    let demos = scripted_demos(2, 0);
    let env = make("CartPole-v1").unwrap();
    let expert = expert_data(&demos, env.as_ref()).unwrap();
    let mut src = GailReward::new(
        GailConfig::trpo("CartPole-v1"),
        &expert,
        &env.action_space(),
        0,
    );
    let n = 500;
    let obs = Array2::from_shape_fn((n, 4), |(i, j)| ((i + j) as f64 * 0.1).sin() * 0.2);
    let acts = Array2::from_shape_fn((n, 1), |(i, _)| (i % 2) as f64);
    let zeros = vec![0.0; n];
    let flags = vec![false; n];
    let batch = TransitionBatch {
        obs: obs.view(),
        acts: acts.view(),
        next_obs: obs.view(),
        env_rewards: &zeros,
        terminated: &flags,
        truncated: &flags,
        episode_len: &vec![0; n],
    };
    let mut out = vec![0.0; n];
    src.rewards(&batch, &mut out);
    let m = out.iter().sum::<f64>() / n as f64;
    let ms = out.iter().map(|x| x * x).sum::<f64>() / n as f64;
    assert!((ms - 1.0).abs() < 1e-2, "mean square {ms}");
    assert!(out.iter().all(|&r| r >= 0.0) && m > 0.0, "mean {m}");
    let cfg = GailConfig {
        center_reward: true,
        ..GailConfig::trpo("CartPole-v1")
    };
    let mut src = GailReward::new(cfg, &expert, &env.action_space(), 0);
    src.rewards(&batch, &mut out);
    let m = out.iter().sum::<f64>() / n as f64;
    let v = out.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n as f64;
    assert!(m.abs() < 1e-3 && (v - 1.0).abs() < 1e-2, "mean {m} var {v}");
    assert!(src.last().0.is_finite());
}

/// A small budget (40k steps, TRPO generator) already lifts the return well above a random
/// policy's (~22); the seed fixes the run.
#[test]
fn gail_improves_the_return_on_cartpole_in_a_small_budget() {
    let demos = scripted_demos(10, 0);
    let env = make("CartPole-v1").unwrap();
    let expert = expert_data(&demos, env.as_ref()).unwrap();
    let cfg = GailConfig::trpo("CartPole-v1");
    let fit = train_gail(
        "CartPole-v1",
        &expert,
        &cfg,
        40_000,
        0,
        None,
        &irl::NoProgress,
    )
    .unwrap();
    let r = &fit.trained.episode_returns;
    let early: f64 = r[..20].iter().sum::<f64>() / 20.0;
    let eps = run_episodes(&fit.trained.policy, "CartPole-v1", 20, 7, true).unwrap();
    let (mean, _) = eps.mean_std_return();
    assert!(early < 60.0, "first episodes {early}");
    assert!(mean > 3.0 * early && mean > 100.0, "{early} → {mean}");
}

/// The discriminator compares executed actions: a learner's continuous action past the bound
/// (Pendulum's ±2) enters as the bound, as the demonstrations' actions are (files with others
/// are refused); the observation and absorbing columns are untouched.
#[test]
fn gail_discriminator_sees_executed_actions() {
    use irl_deep::rl::{RewardSource, TransitionBatch};
    let env = make("Pendulum-v1").unwrap();
    let (steps, d) = (4, 3);
    let obs = Array2::from_shape_fn((steps + 1, d), |(i, j)| 0.1 * (i + j) as f64);
    let acts = Array2::from_shape_vec((steps, 1), vec![2.0, -2.0, 1.0, 2.0]).unwrap();
    let demos = Trajectories::new(
        Observations::Vectors(obs.clone()),
        Actions::Continuous(acts),
        &[steps],
        vec![false],
        None,
    )
    .unwrap();
    let expert = expert_data(&demos, env.as_ref()).unwrap();
    let mut gail = GailReward::new(
        GailConfig::trpo("Pendulum-v1"),
        &expert,
        &env.action_space(),
        0,
    );
    let l_obs = obs.slice(ndarray::s![..steps, ..]).to_owned();
    let l_acts = Array2::from_shape_vec((steps, 1), vec![-7.0, 0.5, 2.5, -1.0]).unwrap();
    let zeros = vec![0.0; steps];
    let flags = vec![false; steps];
    let batch = TransitionBatch {
        obs: l_obs.view(),
        acts: l_acts.view(),
        next_obs: l_obs.view(),
        env_rewards: &zeros,
        terminated: &flags,
        truncated: &flags,
        episode_len: &[0; 4],
    };
    let mut out = vec![0.0; steps];
    gail.rewards(&batch, &mut out);
    // Columns: 3 observation, 1 action, the absorbing indicator.
    let x = &gail.learner_x;
    assert_eq!(x.column(d).to_vec(), vec![-2.0, 0.5, 2.0, -1.0]);
    assert_eq!(x.column(d + 1).to_vec(), vec![0.0; steps]);
    for i in 0..steps {
        for j in 0..d {
            assert_eq!(x[[i, j]], gail.expert_x[[i, j]], "observation ({i}, {j})");
        }
    }
}
