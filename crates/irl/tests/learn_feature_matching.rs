//! The likelihood learners reach feature matching where the theory says they must (MCE on
//! any MDP, MaxEnt on deterministic ones), stop cleanly with a finite reward and a warning
//! where no maximiser exists, and their gradients agree with finite differences.

use ndarray::Array1;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use irl::learn::maxent::MaxEnt;
use irl::learn::mce::{Mce, MceConfig};
use irl::learn::{InitDist, Learner, Stop};
use irl::plan::{FinalState, Keys, Method, PlanConfig, soft_plan_mdp};
use irl::{Features, Mdp, NoProgress};

mod common;
use common::*;

/// Dcum (H + 1 states) of the soft-optimal policy of `reward` with the learners' default
/// convention, the final state rewarded.
fn dcum(m: &Mdp, reward: &Array1<f64>, method: Method) -> Array1<f64> {
    plan(m, reward, method, FinalState::Rewarded).0
}

/// Dcum (H + 1 states) and Σ_{t<H} D_t (the acting states).
fn plan(
    m: &Mdp,
    reward: &Array1<f64>,
    method: Method,
    final_state: FinalState,
) -> (Array1<f64>, Array1<f64>) {
    let cfg = PlanConfig {
        method,
        final_state,
        keys: Keys {
            d: true,
            dcum: true,
            ..Keys::NONE
        },
        ..PlanConfig::for_mdp(m)
    };
    let p = soft_plan_mdp(m, reward.as_slice().unwrap(), &cfg).unwrap();
    let (dcum, d) = (p.dcum.unwrap(), p.d.unwrap());
    let acting = &dcum - &d.row(d.nrows() - 1);
    (dcum, acting)
}

/// MCE as the theory states it: no penalty, planned from the MDP's initial distribution
/// (the CLI's defaults choose the L2 weight by cross-validation and plan from the
/// demonstrations' first states; see `default_mce_on_random_stochastic_mdps`).
fn plain_mce() -> Mce {
    Mce {
        config: MceConfig {
            select_l2: false,
            init: InitDist::Mdp,
            ..MceConfig::default()
        },
    }
}

fn linf(a: &Array1<f64>, b: &Array1<f64>) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

#[test]
fn mce_matches_the_empirical_occupancy_on_random_stochastic_mdps() {
    for seed in [1, 2, 3] {
        let m = random_mdp(30, 4, 3, 10, seed);
        let demos = soft_demos(&m, 1000, seed + 100);
        let emp = demos.occupancy(30, 1.0, false).unwrap();
        let emp_act = demos.occupancy(30, 1.0, true).unwrap();
        // The default model rewards the final state too: the whole Dcum (s_0 .. s_H) is fitted.
        let fit = plain_mce().fit(&m, &demos, &NoProgress).unwrap();
        assert!(
            fit.log.matched,
            "seed {seed}: {:?} residual {}",
            fit.log.stop, fit.log.residual
        );
        assert_eq!(fit.log.final_state, FinalState::Rewarded);
        let d = dcum(&m, &fit.reward, Method::Causal);
        assert!((d.sum() - 11.0).abs() < 1e-9);
        let err = linf(&d, &emp);
        // imitation's convention (Q_{H−1} = r) fits the acting states s_0 .. s_{H−1} only
        let mut unrewarded = plain_mce();
        unrewarded.config.final_state = FinalState::Unrewarded;
        let fit_u = unrewarded.fit(&m, &demos, &NoProgress).unwrap();
        assert!(fit_u.log.matched);
        let (d_u, act_u) = plan(&m, &fit_u.reward, Method::Causal, FinalState::Unrewarded);
        let (err_u, err_act) = (linf(&d_u, &emp), linf(&act_u, &emp_act));
        eprintln!(
            "seed {seed}: L∞ Dcum (H+1 states) {err:.2e} in {} iterations; unrewarded final state: acting states {err_act:.2e}, H+1 states {err_u:.2e}",
            fit.log.curve.len()
        );
        assert!(err <= 1e-3, "seed {seed}: {err}");
        assert!(err_act <= 1e-3, "seed {seed}: {err_act}");
        // There s_H's count is predicted, not fitted (the last action is uniform): it differs
        // from the sample by the sampling noise of s_H, about sqrt(p / N) ≈ 0.006 per state.
        assert!(err_u > err && err_u <= 2.5e-2, "seed {seed}: {err_u}");
    }
}

#[test]
fn mce_matches_linear_features_on_a_slip_gridworld() {
    let m = with_random_features(slip_grid(8, 0.2, 20), 6, 7);
    let demos = soft_demos(&m, 300, 8);
    let fit = plain_mce().fit(&m, &demos, &NoProgress).unwrap();
    let Features::Dense(f) = &m.features else {
        unreachable!()
    };
    let mu_pi = f.t().dot(&dcum(&m, &fit.reward, Method::Causal));
    let mu_d = f.t().dot(&demos.occupancy(64, 1.0, false).unwrap());
    let gap = linf(&mu_d, &mu_pi) / mu_d.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    eprintln!(
        "linear features: relative feature gap {gap:.2e} after {} iterations ({:?})",
        fit.log.curve.len(),
        fit.log.stop
    );
    assert!(gap <= 1e-2, "{gap}");
    assert!(fit.log.matched);
}

#[test]
fn maxent_matches_on_deterministic_mdps_and_coincides_with_mce() {
    let mut m = random_mdp(30, 4, 1, 10, 11);
    let demos = soft_demos(&m, 1000, 12);
    let w = Warnings::default();
    // A state without incoming transitions is visited only at t = 0: its occupancy is its
    // start frequency, so plan from the demonstrations' start distribution.
    let mut learner = MaxEnt::default();
    learner.config.init = InitDist::Demos;
    let fit = learner.fit(&m, &demos, &w).unwrap();
    assert!(fit.log.matched, "{:?} {}", fit.log.stop, fit.log.residual);
    m.initial = demos.initial_distribution(30).unwrap();
    assert!(w.0.lock().unwrap().is_empty());
    let err = linf(
        &dcum(&m, &fit.reward, Method::MaxEnt),
        &demos.occupancy(30, 1.0, false).unwrap(),
    );
    eprintln!("maxent deterministic: L∞ Dcum (H+1 states) {err:.2e}");
    assert!(err <= 1e-2, "{err}");
    // on a deterministic MDP the maxent and causal recursions are the same
    let a = dcum(&m, &fit.reward, Method::MaxEnt);
    let b = dcum(&m, &fit.reward, Method::Causal);
    assert!(linf(&a, &b) < 1e-9);
    // With no flags it plans from the MDP's uniform start: what is left is the start
    // states' sampling noise (about √(p / N) ≈ 6e-3), within 1e-2.
    let m = random_mdp(30, 4, 1, 10, 11);
    let fit = MaxEnt::default().fit(&m, &demos, &NoProgress).unwrap();
    let plain = linf(
        &dcum(&m, &fit.reward, Method::MaxEnt),
        &demos.occupancy(30, 1.0, false).unwrap(),
    );
    eprintln!(
        "maxent deterministic, no flags: L∞ Dcum {plain:.2e} ({:?})",
        fit.log.stop
    );
    assert!(plain <= 1e-2, "{plain}");
}

#[test]
fn maxent_on_a_stochastic_mdp_stops_finite_and_warns() {
    let m = random_mdp(30, 4, 3, 10, 21);
    let demos = soft_demos(&m, 1000, 22);
    let w = Warnings::default();
    let fit = MaxEnt::default().fit(&m, &demos, &w).unwrap();
    let warns = w.0.lock().unwrap().clone();
    eprintln!(
        "maxent stochastic: stop {:?}, residual {:.3e}, ‖θ‖∞ {:.2}, {} iterations",
        fit.log.stop,
        fit.log.residual,
        fit.theta.iter().fold(0.0f64, |a, v| a.max(v.abs())),
        fit.log.curve.len()
    );
    assert!(!fit.log.matched);
    assert!(fit.log.residual > 1e-2, "{}", fit.log.residual);
    assert!(fit.reward.iter().all(|v| v.is_finite()));
    assert!(fit.theta.iter().all(|v| v.abs() <= 100.0));
    assert_eq!(warns.len(), 1, "{warns:?}");
    assert!(
        warns[0].contains("feature matching not reached"),
        "{warns:?}"
    );
    assert_eq!(fit.log.warnings, warns);
    // MCE on the same data does match
    let mce = plain_mce().fit(&m, &demos, &NoProgress).unwrap();
    assert!(mce.log.matched);
}

#[test]
fn hard_optimal_demonstrations_are_detected_and_theta_stays_finite() {
    let m = slip_grid(8, 0.2, 20);
    let mut m = m;
    let mut r = Array1::zeros(64);
    r[63] = 1.0;
    m.reward = Some(r.clone());
    let demos = hard_demos(&m, 300, 5);
    let w = Warnings::default();
    let fit = plain_mce().fit(&m, &demos, &w).unwrap();
    let norm = fit.theta.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let evd = irl::metrics::evd(&m, &r, &fit.reward).unwrap();
    let vstar = irl::metrics::evd(&m, &r, &Array1::zeros(64)).unwrap();
    eprintln!(
        "hard demos: stop {:?}, ‖θ‖∞ {norm:.1}, residual {:.2e}, EVD {evd:.4} (V* − V(action 0) = {vstar:.3})",
        fit.log.stop, fit.log.residual
    );
    assert!(norm <= 100.0 && fit.reward.iter().all(|v| v.is_finite()));
    assert!(!w.0.lock().unwrap().is_empty(), "no warning");
    assert!(!fit.log.matched);
    // with the L2 option there is a maximiser
    let mut l2 = plain_mce();
    l2.config.optim.l2 = 1e-2;
    let fit2 = l2.fit(&m, &demos, &NoProgress).unwrap();
    assert_eq!(fit2.log.stop, Stop::Stationary, "{:?}", fit2.log.stop);
    let evd2 = irl::metrics::evd(&m, &r, &fit2.reward).unwrap();
    eprintln!(
        "hard demos, l2 = 1e-2: ‖θ‖∞ {:.2}, EVD {evd2:.4}",
        fit2.theta.iter().fold(0.0f64, |a, v| a.max(v.abs()))
    );
    assert!(evd <= 0.1 * vstar.max(1e-9) + 1e-9 || evd <= 0.5, "{evd}");
}

/// Central differences of `f` at θ along each coordinate.
fn fd(f: &dyn Fn(&[f64]) -> f64, theta: &[f64], h: f64) -> Vec<f64> {
    (0..theta.len())
        .map(|i| {
            let (mut a, mut b) = (theta.to_vec(), theta.to_vec());
            a[i] += h;
            b[i] -= h;
            (f(&a) - f(&b)) / (2.0 * h)
        })
        .collect()
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

#[test]
fn mce_gradient_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    // one-hot finite horizon, dense features finite horizon with discount, infinite horizon
    let mut cases = vec![random_mdp(12, 3, 3, 6, 31)];
    let mut b = with_random_features(random_mdp(12, 3, 3, 6, 32), 4, 33);
    b.discount = 0.9;
    cases.push(b);
    let mut c = random_mdp(12, 3, 3, 6, 34);
    c.horizon = None;
    c.discount = 0.8;
    cases.push(c);
    for (k, m) in cases.iter().enumerate() {
        let mut with_h = m.clone();
        with_h.horizon.get_or_insert(6);
        let demos = soft_demos(&with_h, 50, 40 + k as u64);
        let theta: Vec<f64> = (0..m.features.dim())
            .map(|_| rng.random::<f64>() - 0.5)
            .collect();
        for final_state in [FinalState::Rewarded, FinalState::Unrewarded] {
            let mut learner = plain_mce();
            learner.config.final_state = final_state;
            let g = learner.objective(m, &demos, &theta).unwrap().direction;
            let num = fd(
                &|t| learner.objective(m, &demos, t).unwrap().objective,
                &theta,
                1e-5,
            );
            let err = max_abs_diff(&g, &num);
            eprintln!("mce case {k}, final state {final_state}: max |grad − fd| = {err:.2e}");
            assert!(err < 1e-6, "case {k}: {err}");
        }
    }
}

#[test]
fn maxent_gradient_is_exact_on_deterministic_mdps_and_approximate_otherwise() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for (branching, seed, final_state) in [
        (1, 51, FinalState::Rewarded),
        (3, 52, FinalState::Rewarded),
        (1, 53, FinalState::Unrewarded),
        (3, 54, FinalState::Unrewarded),
    ] {
        let mut learner = MaxEnt::default();
        learner.config.final_state = final_state;
        let m = random_mdp(12, 3, branching, 6, seed);
        let demos = soft_demos(&m, 50, seed + 1);
        let theta: Vec<f64> = (0..12).map(|_| rng.random::<f64>() - 0.5).collect();
        let num = fd(
            &|t| learner.objective(&m, &demos, t).unwrap().objective,
            &theta,
            1e-5,
        );
        let exact = learner.exact_gradient(&m, &demos, &theta).unwrap();
        let lecture = learner.objective(&m, &demos, &theta).unwrap().direction;
        let (e1, e2) = (max_abs_diff(&exact, &num), max_abs_diff(&lecture, &num));
        eprintln!(
            "maxent branching {branching}, final state {final_state}: |exact − fd| {e1:.2e}, |lecture − fd| {e2:.2e}"
        );
        assert!(e1 < 1e-6, "{e1}");
        if branching == 1 {
            assert!(e2 < 1e-6, "{e2}");
        } else {
            assert!(
                e2 > 1e-3,
                "the lecture's direction should differ on a stochastic MDP: {e2}"
            );
        }
    }
}

/// The defaults (L2 weight chosen by cross-validated occupancy among the weights whose bias
/// stays within the demonstrations' standard error, planned from their first states): on
/// random stochastic MDPs with 1000 soft demonstrations the fitted policy's occupancy matches
/// the demonstrations' to 1e-2, although the held-out likelihood would shrink further; on
/// hard-optimal demonstrations, where no penalty means the θ bound, a penalty is chosen and
/// the fit is stationary, without a warning.
#[test]
fn default_mce_on_random_stochastic_mdps() {
    for seed in [1, 2, 3] {
        let mut m = random_mdp(30, 4, 3, 10, seed);
        let demos = soft_demos(&m, 1000, seed + 100);
        let fit = Mce::default().fit(&m, &demos, &NoProgress).unwrap();
        let l2 = fit.log.l2.unwrap();
        let sel = fit.log.l2_selection.as_ref().unwrap();
        assert_eq!(sel.len(), irl::learn::mce::L2_GRID.len());
        let chosen = sel.iter().find(|c| c.l2 == l2).unwrap();
        assert!(chosen.eligible() && chosen.maximiser);
        assert!(sel.iter().all(|c| c.heldout_nll.is_finite()
            && c.heldout_nll > 0.0
            && c.heldout_occ.is_finite()
            && c.heldout_occ > 0.0));
        // The likelihood's favourite, for comparison.
        let best = sel
            .iter()
            .min_by(|a, b| a.heldout_nll.total_cmp(&b.heldout_nll))
            .unwrap();
        m.initial = demos.initial_distribution(30).unwrap();
        let err = linf(
            &dcum(&m, &fit.reward, Method::Causal),
            &demos.occupancy(30, 1.0, false).unwrap(),
        );
        eprintln!(
            "seed {seed}: l2 {l2} (bias {:.2} se; held-out best {} at {:.2} se), L∞ occupancy {err:.2e}",
            chosen.bias_se, best.l2, best.bias_se
        );
        assert!(err <= 1e-2, "seed {seed}: {err}");
    }
    let mut m = slip_grid(8, 0.2, 20);
    let mut r = Array1::zeros(64);
    r[63] = 1.0;
    m.reward = Some(r);
    let demos = hard_demos(&m, 300, 5);
    let w = Warnings::default();
    let fit = Mce::default().fit(&m, &demos, &w).unwrap();
    assert!(fit.log.l2.unwrap() > 0.0);
    assert_eq!(fit.log.stop, Stop::Stationary);
    assert!(w.0.lock().unwrap().is_empty(), "{:?}", w.0.lock().unwrap());
}
