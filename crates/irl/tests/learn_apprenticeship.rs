//! Apprenticeship learning and MCE recover a near-optimal policy from hard-optimal
//! demonstrations: EVD within 10 % of V* on an 8×8 slip gridworld with 6 random features.

use ndarray::Array1;

use irl::learn::Learner;
use irl::learn::max_margin::{MaxMargin, closest_mixture, max_margin_step};
use irl::learn::mce::Mce;
use irl::learn::projection::Projection;
use irl::plan::{Policy, evaluate_policy};

mod common;
use common::*;

#[test]
fn hard_optimal_demonstrations_give_small_evd() {
    let m = with_random_features(slip_grid(8, 0.2, 20), 6, 7);
    let r = m.reward.clone().unwrap();
    let demos = hard_demos(&m, 300, 9);
    let init = m.initial.as_slice().unwrap();
    let n = m.n_states();
    let uniform = Policy::Stochastic(ndarray::Array3::from_elem((1, n, 4), 0.25));
    let v_rand = evaluate_policy(
        &m.transitions,
        r.as_slice().unwrap(),
        &uniform,
        m.horizon,
        1.0,
        init,
        1e-12,
    )
    .unwrap();
    let hp = irl::plan::hard_value_iteration(
        &m.transitions,
        r.as_slice().unwrap(),
        m.horizon,
        1.0,
        1e-12,
    )
    .unwrap();
    let v_star = evaluate_policy(
        &m.transitions,
        r.as_slice().unwrap(),
        &Policy::Deterministic(hp.policy),
        m.horizon,
        1.0,
        init,
        1e-12,
    )
    .unwrap();
    let learners: Vec<Box<dyn Learner>> = vec![
        Box::new(Mce::default()),
        Box::new(Projection::default()),
        Box::new(MaxMargin::default()),
    ];
    for l in learners {
        let w = Warnings::default();
        let fit = l.fit(&m, &demos, &w).unwrap();
        let evd = irl::metrics::evd(&m, &r, &fit.reward).unwrap();
        eprintln!(
            "{}: EVD {evd:.4} = {:.2} % of V* = {v_star:.3} ({:.2} % of V* − V_uniform), stop {:?}, residual {:.2e}",
            l.name(),
            100.0 * evd / v_star.abs(),
            100.0 * evd / (v_star - v_rand),
            fit.log.stop,
            fit.log.residual
        );
        assert!(
            evd <= 0.1 * v_star.abs(),
            "{}: {evd} vs V* {v_star}",
            l.name()
        );
        assert!(fit.reward.iter().all(|v| v.is_finite()));
        if let Some(mix) = &fit.log.mixture {
            assert!(
                (mix.iter().sum::<f64>() - 1.0).abs() < 1e-9 && mix.iter().all(|&x| x >= 0.0),
                "{mix:?}"
            );
        }
    }
}

#[test]
fn max_margin_socp_and_mixture_qp_match_hand_solutions() {
    // μ_E = (1, 1), μ_0 = (0, 0): w = (1, 1)/√2, t = √2.
    let mu_e = Array1::from(vec![1.0, 1.0]);
    let (w, t) = max_margin_step(&mu_e, &[Array1::zeros(2)]).unwrap();
    assert!((t - 2f64.sqrt()).abs() < 1e-6, "{t}");
    assert!(
        (w[0] - 0.5f64.sqrt()).abs() < 1e-6 && (w[1] - 0.5f64.sqrt()).abs() < 1e-6,
        "{w:?}"
    );
    // two points (2, 0), (0, 2): the margin direction is (1, 1)/√2 and t = 0 (μ_E between them)
    let mus = [Array1::from(vec![2.0, 0.0]), Array1::from(vec![0.0, 2.0])];
    let (_, t) = max_margin_step(&mu_e, &mus).unwrap();
    assert!(t.abs() < 1e-6, "{t}");
    // the closest mixture of the two is (½, ½), exactly μ_E
    let l = closest_mixture(&mu_e, &mus).unwrap();
    assert!(
        (l[0] - 0.5).abs() < 1e-6 && (l[1] - 0.5).abs() < 1e-6,
        "{l:?}"
    );
    // μ_E outside the hull: projection onto the segment from (0,0) to (2,0) is (1,0) → (½, ½)
    let mus = [Array1::zeros(2), Array1::from(vec![2.0, 0.0])];
    let l = closest_mixture(&mu_e, &mus).unwrap();
    assert!((l[0] - 0.5).abs() < 1e-6, "{l:?}");
}
