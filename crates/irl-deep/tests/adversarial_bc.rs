//! Behaviour cloning: its loss gradient against finite differences, demonstrations checked
//! against the environment, and cloning a hand-written CartPole controller.

use irl::demos::{Actions, Observations, Trajectories};
use irl_deep::bc::{BcConfig, bc_loss_and_grad, train_bc};
use irl_deep::expert::expert_data;
use irl_deep::policy::{ActionSpace, Policy};
use irl_deep::rl::rollout::action_space_of;
use irl_deep::rl::run_episodes;
use irl_gym::make;
use ndarray::Array2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[path = "common/cartpole.rs"]
mod cartpole;
use cartpole::scripted_demos;

#[test]
fn the_scripted_controller_balances() {
    let d = scripted_demos(5, 3);
    let total: f64 = d.rewards().unwrap().iter().sum();
    assert_eq!(total, 2500.0);
}

#[test]
fn bc_clones_a_cartpole_controller_from_ten_trajectories() {
    let demos = scripted_demos(10, 0);
    let env = make("CartPole-v1").unwrap();
    let expert = expert_data(&demos, env.as_ref()).unwrap();
    assert_eq!(expert.len(), 5000);
    let cfg = BcConfig::default();
    let fit = train_bc(
        &expert,
        action_space_of(&env.action_space()),
        &cfg,
        0,
        None,
        &irl::NoProgress,
    )
    .unwrap();
    assert_eq!(fit.epochs.len(), 10);
    // The likelihood rises: mean −log π of the demonstrated actions from ln 2 to well below.
    let first = fit.epochs[0].neglogp;
    let last = fit.epochs[9].neglogp;
    assert!(first < 0.7 && last < 0.25, "neglogp {first} → {last}");
    // Deterministic clone agrees with the teacher on most demonstrated states.
    let acts = fit.policy.act_deterministic(expert.obs.view());
    let agree = (0..expert.len())
        .filter(|&i| acts[[i, 0]] == expert.acts[[i, 0]])
        .count() as f64
        / expert.len() as f64;
    assert!(agree > 0.95, "agreement {agree}");
    // And balances on fresh resets.
    let eps = run_episodes(&fit.policy, "CartPole-v1", 20, 99, true).unwrap();
    let (mean, _) = eps.mean_std_return();
    assert!(mean >= 475.0, "mean return {mean}");
    // The demonstrations' normaliser is frozen into the policy.
    let n = fit.policy.normalizer().expect("normaliser");
    let m0 = expert.obs.column(0).mean().unwrap();
    assert!((n.mean[0] - m0).abs() < 1e-12);
}

#[test]
fn bc_is_reproducible() {
    let demos = scripted_demos(2, 1);
    let env = make("CartPole-v1").unwrap();
    let expert = expert_data(&demos, env.as_ref()).unwrap();
    let cfg = BcConfig {
        epochs: 2,
        ..BcConfig::default()
    };
    let sp = action_space_of(&env.action_space());
    let a = train_bc(&expert, sp.clone(), &cfg, 7, None, &irl::NoProgress).unwrap();
    let b = train_bc(&expert, sp.clone(), &cfg, 7, None, &irl::NoProgress).unwrap();
    let c = train_bc(&expert, sp, &cfg, 8, None, &irl::NoProgress).unwrap();
    assert_eq!(a.policy.params(), b.policy.params());
    assert_ne!(a.policy.params(), c.policy.params());
}

/// ∇ of −mean log π − ent_weight·mean H + l2·½‖θ‖² by central differences, for a categorical
/// and a Gaussian policy.
#[test]
fn bc_loss_gradient_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let x = Array2::from_shape_fn((7, 3), |(i, j)| ((i * 3 + j) as f64 * 0.71).sin());
    let spaces = [
        (
            ActionSpace::Discrete(3),
            Array2::from_shape_fn((7, 1), |(i, _)| (i % 3) as f64),
        ),
        (
            ActionSpace::Continuous {
                low: vec![-1.0, -2.0],
                high: vec![1.0, 2.0],
            },
            Array2::from_shape_fn((7, 2), |(i, j)| ((i + 2 * j) as f64 * 0.37).cos()),
        ),
    ];
    let cfg = BcConfig {
        ent_weight: 0.3,
        l2_weight: 0.05,
        ..BcConfig::default()
    };
    for (space, acts) in spaces {
        let mut p = Policy::new(3, space, &[5], -0.3, &mut rng);
        // Larger head weights than the 0.01 init so the logits matter.
        let mut th = p.params();
        for (k, v) in th.iter_mut().enumerate() {
            *v += 0.3 * ((k as f64) * 1.3).sin();
        }
        p.set_params(&th);
        let mut g = vec![0.0; p.n_params()];
        bc_loss_and_grad(&p, x.view(), acts.view(), &cfg, &mut g);
        let mut scratch = vec![0.0; p.n_params()];
        let h = 1e-6;
        for k in 0..th.len() {
            let mut t = th.clone();
            t[k] += h;
            p.set_params(&t);
            let lp = bc_loss_and_grad(&p, x.view(), acts.view(), &cfg, &mut scratch).loss;
            t[k] -= 2.0 * h;
            p.set_params(&t);
            let lm = bc_loss_and_grad(&p, x.view(), acts.view(), &cfg, &mut scratch).loss;
            let fd = (lp - lm) / (2.0 * h);
            assert!(
                (fd - g[k]).abs() < 1e-7 * (1.0 + fd.abs()),
                "param {k}: fd {fd} vs {}",
                g[k]
            );
        }
        p.set_params(&th);
    }
}

#[test]
fn demonstrations_that_do_not_fit_the_environment_are_refused() {
    let env = make("CartPole-v1").unwrap();
    // Three-wide observations.
    let bad = Trajectories::new(
        Observations::Vectors(Array2::zeros((3, 3))),
        Actions::Discrete(vec![0, 1]),
        &[2],
        vec![false],
        None,
    )
    .unwrap();
    let e = expert_data(&bad, env.as_ref()).unwrap_err().to_string();
    assert!(
        e.contains("`obs`") && e.contains("width 3") && e.contains("width 4"),
        "{e}"
    );
    // Action 2 of a two-action environment, at index 1.
    let bad = Trajectories::new(
        Observations::Vectors(Array2::zeros((3, 4))),
        Actions::Discrete(vec![0, 2]),
        &[2],
        vec![false],
        None,
    )
    .unwrap();
    let e = expert_data(&bad, env.as_ref()).unwrap_err().to_string();
    assert!(
        e.contains("`acts`") && e.contains("index 1") && e.contains("2 actions"),
        "{e}"
    );
    // Continuous actions outside Pendulum's ±2.
    let pend = make("Pendulum-v1").unwrap();
    let bad = Trajectories::new(
        Observations::Vectors(Array2::zeros((3, 3))),
        Actions::Continuous(Array2::from_shape_vec((2, 1), vec![1.0, 2.5]).unwrap()),
        &[2],
        vec![false],
        None,
    )
    .unwrap();
    let e = expert_data(&bad, pend.as_ref()).unwrap_err().to_string();
    assert!(e.contains("index 1") && e.contains("2.5"), "{e}");
    // Discrete demonstrations for a continuous environment.
    let bad = Trajectories::new(
        Observations::Vectors(Array2::zeros((3, 3))),
        Actions::Discrete(vec![0, 1]),
        &[2],
        vec![false],
        None,
    )
    .unwrap();
    assert!(expert_data(&bad, pend.as_ref()).is_err());
}

#[test]
fn expert_transitions_line_up() {
    let demos = scripted_demos(2, 4);
    let env = make("CartPole-v1").unwrap();
    let e = expert_data(&demos, env.as_ref()).unwrap();
    let o0 = demos.obs_rows(0).unwrap();
    let t0 = demos.len_of(0);
    assert_eq!(e.obs.row(1), o0.row(1));
    assert_eq!(e.next_obs.row(t0 - 1), o0.row(t0));
    assert_eq!(e.obs.row(t0), demos.obs_rows(1).unwrap().row(0));
    assert_eq!(e.terminal[t0 - 1], demos.terminal()[0]);
    assert_eq!(
        e.acts[[3, 0]] as usize,
        demos.discrete_actions(0).unwrap()[3]
    );
}
