//! PPO and TRPO learn: quick checks on CartPole (seconds in a release build), the
//! same-seed-same-bytes check across thread counts, and (ignored) the full training table.

use irl::NoProgress;
use irl_deep::rl::{EnvReward, PpoConfig, TrpoConfig, run_episodes, train_ppo, train_trpo};

fn mean_return(p: &irl_deep::policy::Policy, env: &str, n: usize) -> f64 {
    run_episodes(p, env, n, 12345, true)
        .unwrap()
        .mean_std_return()
        .0
}

#[test]
fn ppo_improves_cartpole_quickly() {
    let cfg = PpoConfig::for_env("CartPole-v1");
    let t = train_ppo("CartPole-v1", &cfg, 25_000, 0, &mut EnvReward, &NoProgress).unwrap();
    let first = t.episode_returns[..20].iter().sum::<f64>() / 20.0;
    let after = mean_return(&t.policy, "CartPole-v1", 10);
    eprintln!("ppo cartpole: first episodes {first:.1}, after 25k steps {after:.1}");
    assert!(first < 40.0, "{first}");
    assert!(after > 150.0, "{after}");
}

#[test]
fn trpo_improves_cartpole_quickly() {
    let cfg = TrpoConfig::for_env("CartPole-v1");
    let t = train_trpo("CartPole-v1", &cfg, 25_000, 0, &mut EnvReward, &NoProgress).unwrap();
    let first = t.episode_returns[..20].iter().sum::<f64>() / 20.0;
    let after = mean_return(&t.policy, "CartPole-v1", 10);
    eprintln!("trpo cartpole: first episodes {first:.1}, after 25k steps {after:.1}");
    assert!(first < 40.0, "{first}");
    assert!(after > 150.0, "{after}");
}

fn bytes_with_threads(threads: usize, algo: &str, env: &str) -> Vec<u8> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.safetensors");
    pool.install(|| {
        let t = if algo == "ppo" {
            let cfg = PpoConfig {
                n_envs: 4,
                n_steps: 64,
                ..PpoConfig::for_env(env)
            };
            train_ppo(env, &cfg, 2_048, 7, &mut EnvReward, &NoProgress).unwrap()
        } else {
            let cfg = TrpoConfig {
                n_envs: 4,
                n_steps: 128,
                ..TrpoConfig::for_env(env)
            };
            train_trpo(env, &cfg, 2_048, 7, &mut EnvReward, &NoProgress).unwrap()
        };
        t.policy.save(&path, env, &[]).unwrap();
    });
    std::fs::read(&path).unwrap()
}

#[test]
fn same_seed_same_policy_bytes_whatever_the_thread_count() {
    for (algo, env) in [
        ("ppo", "Pendulum-v1"),
        ("trpo", "Acrobot-v1"),
        ("ppo", "MountainCar-v0"),
        ("ppo", "CartPole-v1"),
    ] {
        let a = bytes_with_threads(1, algo, env);
        let b = bytes_with_threads(2, algo, env);
        let c = bytes_with_threads(2, algo, env);
        assert!(a == b, "{algo} {env}: the files of 1 and 2 threads differ");
        assert!(b == c, "{algo} {env}: a repeat differs");
        assert!(a.len() > 1000);
    }
}

/// One TRPO step on a real batch: the accepted step stays inside the trust region (exact mean
/// KL ≤ δ) and raises the surrogate; the value fit lowers its loss.
#[test]
fn trpo_step_respects_the_trust_region() {
    use irl_deep::policy::{Policy, ValueNet};
    use irl_deep::rl::{Collector, RolloutBuffer, Trpo, rollout::action_space_of};
    use rand::SeedableRng;
    for env in ["CartPole-v1", "Pendulum-v1"] {
        let cfg = TrpoConfig {
            n_envs: 4,
            n_steps: 256,
            ..TrpoConfig::for_env(env)
        };
        let mut col = Collector::new(env, cfg.n_envs, 5, cfg.norm_obs, None).unwrap();
        let d = col.venv.obs_dim();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let space = action_space_of(&col.venv.action_space());
        let policy = Policy::new(d, space, &cfg.hidden, 0.0, &mut rng);
        let value = ValueNet::new(d, &cfg.hidden, &mut rng);
        let mut trpo = Trpo::new(cfg.clone(), policy, value, 5);
        let mut buf = RolloutBuffer::new(cfg.n_steps, cfg.n_envs, d, trpo.policy.act_dim());
        col.collect(
            &trpo.policy,
            &trpo.value,
            &mut EnvReward,
            cfg.gamma,
            cfg.gae_lambda,
            &mut buf,
        )
        .unwrap();
        let before = trpo.policy.clone();
        let st = trpo.policy_step(&buf);
        assert!(
            st.step_fraction > 0.0,
            "{env}: the line search rejected every step"
        );
        let mut ws = before.workspace();
        let old = before.dist(buf.x.view(), &mut ws);
        let new = trpo.policy.dist(buf.x.view(), &mut ws);
        let kl = old.kl(&new).mean().unwrap();
        assert!(
            kl > 0.0 && kl <= cfg.max_kl * (1.0 + 1e-9),
            "{env}: KL {kl}"
        );
        assert!((kl - st.approx_kl).abs() < 1e-12);
        // the surrogate rose: mean ρ A > mean A·1 (normalised advantages, ent_coef 0)
        let mut adv = buf.advantages.clone();
        irl_deep::rl::objectives::normalize_advantages(&mut adv);
        let lp = new.log_prob(buf.acts.view());
        let surr: f64 = lp
            .iter()
            .zip(&buf.logp)
            .zip(&adv)
            .map(|((l, o), a)| (l - o).exp() * a)
            .sum::<f64>()
            / adv.len() as f64;
        assert!(surr > 0.0, "{env}: surrogate {surr}");
        let (first, _) = {
            let mut t = Trpo::new(
                TrpoConfig {
                    n_critic_updates: 1,
                    ..cfg.clone()
                },
                before.clone(),
                trpo.value.clone(),
                5,
            );
            t.fit_value(&buf)
        };
        let (last, _) = trpo.fit_value(&buf);
        assert!(last < first, "{env}: value loss {first} → {last}");
    }
}

/// Pendulum only truncates (at 200 steps): the bootstrap value is set exactly there, and the
/// learned-from reward is the simulator's plus γ·V(s_final).
#[test]
fn truncation_is_bootstrapped() {
    use irl_deep::policy::{Policy, ValueNet};
    use irl_deep::rl::{Collector, RolloutBuffer, rollout::action_space_of};
    use rand::SeedableRng;
    let env = "Pendulum-v1";
    let mut col = Collector::new(env, 3, 0, false, None).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    let space = action_space_of(&col.venv.action_space());
    let policy = Policy::new(3, space, &[16], 0.0, &mut rng);
    let value = ValueNet::new(3, &[16], &mut rng);
    let mut buf = RolloutBuffer::new(450, 3, 3, 1);
    col.collect(&policy, &value, &mut EnvReward, 0.9, 0.95, &mut buf)
        .unwrap();
    for t in 0..450 {
        for i in 0..3 {
            let k = t * 3 + i;
            assert!(!buf.terminated[k]);
            assert_eq!(buf.truncated[k], t == 199 || t == 399, "t {t}");
            let vf = value
                .net
                .predict(buf.next_obs.slice(ndarray::s![k..k + 1, ..]))[[0, 0]];
            let want = if buf.truncated[k] {
                buf.env_rewards[k] + 0.9 * vf
            } else {
                buf.env_rewards[k]
            };
            assert!((buf.rewards[k] - want).abs() < 1e-12, "t {t}");
            if buf.truncated[k] {
                assert!(vf != 0.0 && buf.bootstrap[k] == vf);
            }
        }
    }
    assert_eq!(col.episode_returns.len(), 6);
}
