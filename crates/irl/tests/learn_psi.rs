//! The ψ family reaches its saddle point: on random stochastic MDPs with 2000 soft
//! demonstrations, each ψ's optimality condition holds for the learned reward, with ρ_π
//! computed by a dense textbook recursion (independent of the sparse planner) and ρ_T
//! counted from the trajectories directly; `linear` is MCE.

use ndarray::{Array1, Array2, Array3};

use irl::demos::Trajectories;
use irl::learn::mce::{Mce, MceConfig};
use irl::learn::psi::{Psi, PsiConfig, PsiLearner};
use irl::learn::{Learner, OptimConfig};
use irl::{Mdp, NoProgress};

mod common;
use common::*;

/// ρ_π = Σ_{t=0}^{H} D_t of the causal soft-optimal policy of r with the final state
/// rewarded (V_H = r, Q_t = r + E V_{t+1}), over a dense (S, A, S) array.
fn dense_rho(p: &Array3<f64>, r: &[f64], init: &[f64], h: usize) -> Array1<f64> {
    let (n, na, _) = p.dim();
    let mut v = Array2::<f64>::zeros((h + 1, n));
    let mut pi = Array3::<f64>::zeros((h, n, na));
    for s in 0..n {
        v[[h, s]] = r[s];
    }
    for t in (0..h).rev() {
        for s in 0..n {
            let q: Vec<f64> = (0..na)
                .map(|a| r[s] + (0..n).map(|j| p[[s, a, j]] * v[[t + 1, j]]).sum::<f64>())
                .collect();
            let m = q.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let z: f64 = q.iter().map(|q| (q - m).exp()).sum();
            v[[t, s]] = m + z.ln();
            for a in 0..na {
                pi[[t, s, a]] = (q[a] - v[[t, s]]).exp();
            }
        }
    }
    let mut d = Array1::from(init.to_vec());
    let mut rho = d.clone();
    for t in 0..h {
        let mut next = Array1::<f64>::zeros(n);
        for s in 0..n {
            for a in 0..na {
                for j in 0..n {
                    next[j] += d[s] * pi[[t, s, a]] * p[[s, a, j]];
                }
            }
        }
        d = next;
        rho += &d;
    }
    rho
}

/// ρ_T: mean visits per trajectory, every state s_0 .. s_H counted.
fn counted(demos: &Trajectories, n: usize) -> Array1<f64> {
    let mut rho = Array1::<f64>::zeros(n);
    for i in 0..demos.n_traj() {
        for &s in demos.states(i).unwrap() {
            rho[s] += 1.0;
        }
    }
    rho / demos.n_traj() as f64
}

fn fit(m: &Mdp, demos: &Trajectories, psi: Psi, weight: Option<f64>) -> Array1<f64> {
    let learner = PsiLearner {
        config: PsiConfig {
            psi,
            weight,
            ..PsiConfig::default()
        },
    };
    let f = learner.fit(m, demos, &NoProgress).unwrap();
    assert!(
        f.log.matched,
        "{psi:?}: {:?} residual {:.2e}",
        f.log.stop, f.log.residual
    );
    assert!(f.reward.iter().all(|r| r.is_finite()));
    f.reward
}

fn linf(a: &Array1<f64>, b: &Array1<f64>) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

#[test]
fn each_psi_reaches_its_saddle_point_on_random_stochastic_mdps() {
    for seed in [1, 2] {
        let m = random_mdp(30, 4, 3, 10, seed);
        let demos = soft_demos(&m, 2000, seed + 100);
        let p = m.transitions.to_dense();
        let init = m.initial.to_vec();
        let h = m.horizon.unwrap();
        let rho_t = counted(&demos, 30);
        assert!(rho_t.iter().all(|&v| v > 0.0), "every state visited");
        let rho = |r: &Array1<f64>| dense_rho(&p, r.as_slice().unwrap(), &init, h);

        // none: ρ_π = ρ_T
        let r = fit(&m, &demos, Psi::None, None);
        let gap = linf(&rho(&r), &rho_t);
        // l2: r = (ρ_T − ρ_π)/λ
        let lambda = 0.5;
        let r2 = fit(&m, &demos, Psi::L2, Some(lambda));
        let l2 = linf(&r2, &((&rho_t - &rho(&r2)) / lambda));
        // ga: r = −log D, D = ρ_π/(ρ_π + ρ_T)
        let rg = fit(&m, &demos, Psi::Ga, None);
        let rho_g = rho(&rg);
        let want: Array1<f64> = rho_g
            .iter()
            .zip(&rho_t)
            .map(|(pp, pt)| -(pp / (pp + pt)).ln())
            .collect();
        let ga = linf(&rg, &want);
        eprintln!("seed {seed}: none {gap:.2e}, l2 {l2:.2e}, ga {ga:.2e}");
        assert!(gap < 1e-4, "none: max|ρ_π − ρ_T| = {gap}");
        assert!(l2 < 1e-4, "l2: max|r − (ρ_T − ρ_π)/λ| = {l2}");
        assert!(ga < 1e-4, "ga: max|r + log D| = {ga}");
        assert!(rg.iter().all(|&r| r > 0.0));
        // The three rewards differ: ψ decides which reward explains the same teacher.
        assert!(linf(&r, &rg) > 0.1 && linf(&r2, &rg) > 0.1);
    }
}

/// ψ = linear is MCE IRL: the same θ on the MDP's features, with and without MCE's penalty.
#[test]
fn linear_psi_is_mce() {
    let m = with_random_features(random_mdp(30, 4, 3, 10, 5), 6, 9);
    let demos = soft_demos(&m, 2000, 11);
    for l2 in [0.0, 0.1] {
        let optim = OptimConfig {
            tol: 1e-10,
            l2,
            max_iters: 2000,
            ..OptimConfig::default()
        };
        let mce = Mce {
            config: MceConfig {
                optim: optim.clone(),
                select_l2: false,
                init: irl::learn::InitDist::Mdp,
                ..MceConfig::default()
            },
        }
        .fit(&m, &demos, &NoProgress)
        .unwrap();
        let psi = PsiLearner {
            config: PsiConfig {
                psi: Psi::Linear,
                weight: Some(l2),
                optim: OptimConfig {
                    tol: 1e-10,
                    ..PsiConfig::default().optim
                },
                ..PsiConfig::default()
            },
        }
        .fit(&m, &demos, &NoProgress)
        .unwrap();
        assert_eq!(psi.theta.len(), 6);
        let d = linf(&psi.theta, &mce.theta);
        assert!(d < 1e-6, "l2 {l2}: θ differ by {d}");
    }
}

#[test]
fn weights_are_checked() {
    let m = random_mdp(10, 2, 2, 5, 1);
    let demos = soft_demos(&m, 50, 2);
    for (psi, w) in [
        (Psi::Ga, Some(1.0)),
        (Psi::None, Some(0.1)),
        (Psi::L2, Some(0.0)),
        (Psi::L2, Some(f64::NAN)),
        (Psi::Linear, Some(-1.0)),
    ] {
        let l = PsiLearner {
            config: PsiConfig {
                psi,
                weight: w,
                ..PsiConfig::default()
            },
        };
        let e = l.fit(&m, &demos, &NoProgress).unwrap_err();
        assert!(e.to_string().contains("--weight"), "{psi:?} {w:?}: {e}");
    }
}

/// Where the teacher never goes, ψ_GA's optimum is the limit D → 1, r → 0 (reached to
/// tolerance), while ψ = 0 has no maximiser (r → −∞) and stops on the θ bound with a warning.
#[test]
fn unvisited_states_get_zero_gail_reward_and_no_finite_occupancy_matching() {
    let m = random_mdp(30, 4, 3, 10, 3);
    let demos = soft_demos(&m, 3, 4);
    let rho_t = counted(&demos, 30);
    let unvisited: Vec<usize> = (0..30).filter(|&s| rho_t[s] == 0.0).collect();
    assert!(unvisited.len() >= 5, "{unvisited:?}");
    let rg = fit(&m, &demos, Psi::Ga, None);
    let worst = unvisited.iter().map(|&s| rg[s]).fold(0.0, f64::max);
    assert!(worst < 1e-3, "r on unvisited states up to {worst}");
    let rho_g = dense_rho(
        &m.transitions.to_dense(),
        rg.as_slice().unwrap(),
        m.initial.as_slice().unwrap(),
        10,
    );
    for s in (0..30).filter(|&s| rho_t[s] > 0.0) {
        let want = -(rho_g[s] / (rho_g[s] + rho_t[s])).ln();
        assert!(
            (rg[s] - want).abs() < 1e-4,
            "state {s}: {} vs {want}",
            rg[s]
        );
    }
    let warn = Warnings::default();
    let none = PsiLearner {
        config: PsiConfig {
            psi: Psi::None,
            ..PsiConfig::default()
        },
    }
    .fit(&m, &demos, &warn)
    .unwrap();
    assert!(!none.log.matched);
    assert!(none.reward.iter().all(|r| r.is_finite()));
    assert_eq!(warn.0.lock().unwrap().len(), 1);
}
