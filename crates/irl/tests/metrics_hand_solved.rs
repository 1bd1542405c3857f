//! The metrics on a hand-solved 2-state MDP and against a dense textbook computation.

use ndarray::{Array1, Array2, array};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use irl::demos::{Actions, Observations, Trajectories};
use irl::metrics::{demo_nll, evd, feature_gap, reward_pearson, score};
use irl::plan::FinalState;
use irl::{Mdp, Transitions};

/// Two states; action 0 stays, action 1 switches; start in state 0.
fn two_state(h: usize) -> Mdp {
    let t = Transitions::from_rows(2, 2, |s, a, out| {
        out.push(((if a == 0 { s } else { 1 - s }) as u32, 1.0))
    })
    .unwrap();
    let mut m = Mdp::new(t, array![1.0, 0.0]).unwrap();
    m.horizon = Some(h);
    m.reward = Some(array![0.0, 1.0]);
    m
}

#[test]
fn evd_on_two_states() {
    let m = two_state(3);
    let r = m.reward.clone().unwrap();
    // optimal: switch, then stay: rewards at s0, s1, s2 = 0 + 1 + 1
    assert_eq!(evd(&m, &r, &array![0.0, 1.0]).unwrap(), 0.0);
    assert_eq!(evd(&m, &r, &array![-1.0, 5.0]).unwrap(), 0.0);
    // preferring state 0 stays there: return 0
    assert!((evd(&m, &r, &array![1.0, 0.0]).unwrap() - 2.0).abs() < 1e-12);
    // a flat reward: ties go to action 0 (stay)
    assert!((evd(&m, &r, &array![0.0, 0.0]).unwrap() - 2.0).abs() < 1e-12);
    let s = score(&m, &array![0.0, 0.0], None, FinalState::Unrewarded).unwrap();
    assert!(s.reward_pearson.is_none() && s.feature_gap.is_none());
}

#[test]
fn nll_and_feature_gap_on_two_states() {
    // s0 = 0, a0 = switch, s1 = 1, a1 = stay, s2 = 1
    let demos = Trajectories::new(
        Observations::States(vec![0, 1, 1]),
        Actions::Discrete(vec![1, 0]),
        &[2],
        vec![true],
        None,
    )
    .unwrap();
    let m = two_state(2);
    let rhat = array![0.0, 1.0];
    // t = 0: π(switch | 0) = e / (1 + e) (V_1 = r + ln 2 on both states); t = 1: uniform
    let e = 1f64.exp();
    let expect = (-(e / (1.0 + e)).ln() + 2f64.ln()) / 2.0;
    assert!((demo_nll(&m, &rhat, &demos, FinalState::Unrewarded).unwrap() - expect).abs() < 1e-12);
    // H = 1: D0 = (1, 0), D1 = (½, ½), Dcum = (1.5, 0.5); the demonstration visits (1, 1)
    let m1 = two_state(1);
    let d1 = Trajectories::new(
        Observations::States(vec![0, 1]),
        Actions::Discrete(vec![1]),
        &[1],
        vec![true],
        None,
    )
    .unwrap();
    assert!(
        (feature_gap(&m1, &rhat, &d1, FinalState::Unrewarded).unwrap() - 0.5f64.sqrt()).abs()
            < 1e-12
    );
    assert!((demo_nll(&m1, &rhat, &d1, FinalState::Unrewarded).unwrap() - 2f64.ln()).abs() < 1e-12);
}

#[test]
fn pearson_closed_form() {
    let a = array![1.0, 2.0, 3.0, 4.0];
    assert!((reward_pearson(&a, &(&a * 3.0 + 1.0)).unwrap() - 1.0).abs() < 1e-15);
    assert!((reward_pearson(&a, &(-&a)).unwrap() + 1.0).abs() < 1e-15);
    // (1,2,3,4) vs (1,3,2,4): cov = 4, var = 5 → 0.8
    assert!((reward_pearson(&a, &array![1.0, 3.0, 2.0, 4.0]).unwrap() - 0.8).abs() < 1e-12);
    assert!(reward_pearson(&a, &array![2.0, 2.0, 2.0, 2.0]).is_none());
}

/// Dense policy evaluation V = (I − γ P_π)^{-1} r by Gaussian elimination.
fn dense_value(p: &ndarray::Array3<f64>, pi: &[usize], r: &Array1<f64>, gamma: f64) -> Array1<f64> {
    let n = r.len();
    let mut a = Array2::<f64>::eye(n);
    for s in 0..n {
        for j in 0..n {
            a[[s, j]] -= gamma * p[[s, pi[s], j]];
        }
    }
    let mut b = r.clone();
    for c in 0..n {
        let piv = (c..n)
            .max_by(|&x, &y| a[[x, c]].abs().total_cmp(&a[[y, c]].abs()))
            .unwrap();
        for k in 0..n {
            a.swap([c, k], [piv, k]);
        }
        b.swap(c, piv);
        for row in 0..n {
            if row != c {
                let f = a[[row, c]] / a[[c, c]];
                for k in 0..n {
                    a[[row, k]] -= f * a[[c, k]];
                }
                b[row] -= f * b[c];
            }
        }
    }
    (0..n).map(|s| b[s] / a[[s, s]]).collect()
}

#[test]
fn discounted_evd_matches_a_dense_solve() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let (n, na, gamma) = (15, 3, 0.9);
    let t = Transitions::from_rows(n, na, |_, _, out| {
        for _ in 0..3 {
            out.push((rng.random_range(0..n) as u32, 1.0 / 3.0));
        }
    })
    .unwrap();
    let mut m = Mdp::new(t, Array1::from_elem(n, 1.0 / n as f64)).unwrap();
    m.discount = gamma;
    let r: Array1<f64> = (0..n).map(|_| rng.random::<f64>()).collect();
    let rhat: Array1<f64> = (0..n).map(|_| rng.random::<f64>()).collect();
    let p = m.transitions.to_dense();
    // greedy policies by dense value iteration
    let greedy = |x: &Array1<f64>| -> Vec<usize> {
        let mut v = Array1::<f64>::zeros(n);
        let mut pol = vec![0; n];
        for _ in 0..2000 {
            let mut nv = Array1::<f64>::zeros(n);
            for s in 0..n {
                let (mut best, mut arg) = (f64::NEG_INFINITY, 0);
                for a in 0..na {
                    let q = x[s] + gamma * (0..n).map(|j| p[[s, a, j]] * v[j]).sum::<f64>();
                    if q > best {
                        best = q;
                        arg = a;
                    }
                }
                nv[s] = best;
                pol[s] = arg;
            }
            v = nv;
        }
        pol
    };
    let v_star = dense_value(&p, &greedy(&r), &r, gamma).dot(&m.initial);
    let v_hat = dense_value(&p, &greedy(&rhat), &r, gamma).dot(&m.initial);
    let got = evd(&m, &r, &rhat).unwrap();
    assert!(
        (got - (v_star - v_hat)).abs() < 1e-8,
        "{got} vs {}",
        v_star - v_hat
    );
    assert!(got > 0.0);
}
