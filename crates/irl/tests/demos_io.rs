//! Demonstration files: imitation's npz layout both ways, validation against an MDP, and the
//! teachers' samples (statistics, reproducibility across thread counts).

use std::path::PathBuf;

use ndarray::{Array1, Array2};

use irl::demos::{
    Actions, Observations, TabularPolicy, Teacher, Trajectories, sample, teacher_policy,
};
use irl::plan::{Keys, PlanConfig, soft_plan_mdp};
use irl::{Mdp, NoProgress};

mod common;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join("data")
        .join(name)
}

/// The shared random MDP with its reward scaled to U(0, 2) (× 2 is exact, so the same numbers
/// as drawing U(0, 2)).
fn random_mdp(n: usize, na: usize, branching: usize, horizon: usize, seed: u64) -> Mdp {
    let mut m = common::random_mdp(n, na, branching, horizon, seed);
    m.reward = m.reward.map(|r| r * 2.0);
    m
}

#[test]
fn loads_files_imitation_wrote() {
    // written by tools/make_demo_fixtures.py with imitation's types (infos pickled, compressed)
    let t = Trajectories::read(&data("imitation_tabular.npz")).unwrap();
    assert_eq!(t.n_traj(), 3);
    assert_eq!((t.len_of(0), t.len_of(1), t.len_of(2)), (3, 5, 2));
    assert_eq!(t.states(1).unwrap(), &[3, 3, 4, 0, 1, 2]);
    assert_eq!(t.discrete_actions(2).unwrap(), &[2, 2]);
    assert_eq!(t.terminal(), &[true, false, true]);
    let r = t.rewards().unwrap();
    assert_eq!(r.len(), 10);
    assert_eq!(r[4], 0.5); // second trajectory, second action: 1 · 0.5
    let v = Trajectories::read(&data("imitation_vector.npz")).unwrap();
    assert_eq!(v.n_traj(), 2);
    let rows = v.obs_rows(0).unwrap();
    assert_eq!(rows.dim(), (5, 3));
    assert!(matches!(v.actions(), Actions::Discrete(a) if a.len() == 6));
    assert!(v.states(0).is_none());
}

#[test]
fn round_trip_tabular_and_vector() {
    let dir = tempfile::tempdir().unwrap();
    let t = Trajectories::new(
        Observations::States(vec![0, 1, 2, 3, 4, 0, 1, 2]),
        Actions::Discrete(vec![1, 0, 1, 1, 0]),
        &[3, 0, 2],
        vec![true, true, false],
        Some(vec![0.5, 1.0, 1.5, 2.0, 2.5]),
    )
    .unwrap();
    // a trajectory with no actions has one observation
    assert_eq!(t.states(1).unwrap(), &[4]);
    let p = dir.path().join("t.npz");
    t.write(&p).unwrap();
    assert_eq!(Trajectories::read(&p).unwrap().states(2), t.states(2));
    let mut back = Trajectories::read(&p).unwrap();
    assert_eq!(back.n_traj(), 3);
    assert_eq!(back.rewards(), t.rewards());
    back = Trajectories::read(&p).unwrap();
    assert_eq!(back.discrete_actions(0), t.discrete_actions(0));
    let v = Trajectories::new(
        Observations::Vectors(Array2::from_shape_fn((5, 2), |(i, j)| {
            (i * 2 + j) as f64 * 0.25
        })),
        Actions::Continuous(Array2::from_shape_fn((3, 1), |(i, _)| i as f64 - 1.0)),
        &[2, 1],
        vec![false, true],
        None,
    )
    .unwrap();
    let p = dir.path().join("v.npz");
    v.write(&p).unwrap();
    let w = Trajectories::read(&p).unwrap();
    assert_eq!(w.obs_rows(1).unwrap(), v.obs_rows(1).unwrap());
    assert_eq!(w.act_rows(0).unwrap(), v.act_rows(0).unwrap());
}

fn write_raw(
    p: &std::path::Path,
    obs: Array1<i64>,
    acts: Array1<i64>,
    indices: Array1<i64>,
    n_traj: usize,
) {
    irl::io::write_npz(p, |o| {
        o.add("obs", &obs)?;
        o.add("acts", &acts)?;
        o.add("indices", &indices)?;
        o.add("terminal", &Array1::from_elem(n_traj, true))
    })
    .unwrap();
}

#[test]
fn demonstrations_that_do_not_fit_are_rejected_with_file_key_and_index() {
    let dir = tempfile::tempdir().unwrap();
    let m = random_mdp(5, 2, 2, 3, 1);
    let p = dir.path().join("bad.npz");
    let name = p.display().to_string();
    // state 7 ≥ S = 5 at obs index 2
    write_raw(
        &p,
        Array1::from(vec![0, 1, 7, 2]),
        Array1::from(vec![0, 1, 0]),
        Array1::from(vec![]),
        1,
    );
    let e = Trajectories::read(&p)
        .unwrap()
        .validate_tabular(&m, m.horizon)
        .unwrap_err();
    let msg = e.to_string();
    assert!(
        e.is_bad_input()
            && msg.contains(&name)
            && msg.contains("`obs`")
            && msg.contains("entry 2")
            && msg.contains("5 states"),
        "{msg}"
    );
    // action 2 ≥ A = 2
    write_raw(
        &p,
        Array1::from(vec![0, 1, 2, 2]),
        Array1::from(vec![0, 2, 0]),
        Array1::from(vec![]),
        1,
    );
    let msg = Trajectories::read(&p)
        .unwrap()
        .validate_tabular(&m, m.horizon)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("`acts`") && msg.contains("entry 1"), "{msg}");
    // obs length disagrees with indices: 2 trajectories of 3 actions need 5 observations
    write_raw(
        &p,
        Array1::from(vec![0, 1, 2, 3]),
        Array1::from(vec![0, 1, 0]),
        Array1::from(vec![1]),
        2,
    );
    let msg = Trajectories::read(&p).unwrap_err().to_string();
    assert!(
        msg.contains(&name) && msg.contains("`obs`") && msg.contains("expected 5"),
        "{msg}"
    );
    // indices out of range
    write_raw(
        &p,
        Array1::from(vec![0, 1, 2, 3, 4]),
        Array1::from(vec![0, 1, 0]),
        Array1::from(vec![4]),
        2,
    );
    let msg = Trajectories::read(&p).unwrap_err().to_string();
    assert!(
        msg.contains("`indices`") && msg.contains("entry 0"),
        "{msg}"
    );
    // longer than the horizon H = 3
    write_raw(
        &p,
        Array1::from(vec![0, 1, 2, 3, 4]),
        Array1::from(vec![0, 1, 0, 1]),
        Array1::from(vec![]),
        1,
    );
    let msg = Trajectories::read(&p)
        .unwrap()
        .validate_tabular(&m, m.horizon)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("trajectory 0") && msg.contains("H = 3"),
        "{msg}"
    );
    // negative state
    write_raw(
        &p,
        Array1::from(vec![0, -1, 2, 3]),
        Array1::from(vec![0, 1, 0]),
        Array1::from(vec![]),
        1,
    );
    let msg = Trajectories::read(&p).unwrap_err().to_string();
    assert!(msg.contains("`obs`") && msg.contains("entry 1"), "{msg}");
    // NaN in vector observations
    irl::io::write_npz(&p, |o| {
        o.add(
            "obs",
            &Array2::from_shape_vec((3, 2), vec![0.0, 1.0, f64::NAN, 0.0, 1.0, 2.0]).unwrap(),
        )?;
        o.add("acts", &Array1::from(vec![0i64, 1]))?;
        o.add("indices", &Array1::<i64>::from(vec![]))?;
        o.add("terminal", &Array1::from(vec![true]))
    })
    .unwrap();
    let msg = Trajectories::read(&p).unwrap_err().to_string();
    assert!(
        msg.contains(&name) && msg.contains("`obs`") && msg.contains("NaN"),
        "{msg}"
    );
}

#[test]
fn soft_teacher_occupancy_converges_to_the_planners_dcum() {
    let m = random_mdp(20, 3, 3, 8, 5);
    let r = m.reward.clone().unwrap();
    let pol = teacher_policy(&m, &r, &Teacher::default()).unwrap();
    let n = 20_000;
    let demos = sample(&m, &pol, n, 8, 7, Some(&r), true, &NoProgress).unwrap();
    let cfg = PlanConfig {
        keys: Keys {
            dcum: true,
            ..Keys::NONE
        },
        ..PlanConfig::for_mdp(&m)
    };
    let dcum = soft_plan_mdp(&m, r.as_slice().unwrap(), &cfg)
        .unwrap()
        .dcum
        .unwrap();
    // per-state standard error of the mean visit count
    let mut sum2 = Array1::<f64>::zeros(20);
    for i in 0..n {
        let mut c = Array1::<f64>::zeros(20);
        for &s in demos.states(i).unwrap() {
            c[s] += 1.0;
        }
        sum2 += &c.mapv(|x| x * x);
    }
    let emp = demos.occupancy(20, 1.0, false).unwrap();
    let mut worst_z = 0.0f64;
    let mut linf = 0.0f64;
    for s in 0..20 {
        let var = sum2[s] / n as f64 - emp[s] * emp[s];
        let se = (var / n as f64).sqrt().max(1e-12);
        worst_z = worst_z.max((emp[s] - dcum[s]).abs() / se);
        linf = linf.max((emp[s] - dcum[s]).abs());
    }
    eprintln!("N = {n}: L∞ |empirical − Dcum| = {linf:.2e}, worst z = {worst_z:.2}");
    // 20 states: a |z| > 4.5 happens with probability < 1.4e-4 under the null
    assert!(worst_z < 4.5, "{worst_z}");
    assert!((emp.sum() - 9.0).abs() < 1e-9);
}

#[test]
fn samples_do_not_depend_on_the_thread_count_and_follow_the_seed() {
    let m = random_mdp(50, 4, 3, 30, 9);
    let r = m.reward.clone().unwrap();
    let pol = teacher_policy(&m, &r, &Teacher::default()).unwrap();
    let run = |threads: usize, seed: u64| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| sample(&m, &pol, 3000, 30, seed, None, true, &NoProgress).unwrap())
    };
    let a = run(1, 3);
    assert_eq!(a, run(4, 3));
    assert_ne!(a, run(1, 4));
}

#[test]
fn hard_fallible_and_given_policies() {
    let m = random_mdp(15, 4, 2, 6, 13);
    let r = m.reward.clone().unwrap();
    let hard = teacher_policy(&m, &r, &Teacher::Optimal).unwrap();
    let eps = 0.3;
    let fallible = teacher_policy(&m, &r, &Teacher::Fallible { epsilon: eps }).unwrap();
    let hp = irl::plan::hard_value_iteration(
        &m.transitions,
        r.as_slice().unwrap(),
        m.horizon,
        1.0,
        1e-12,
    )
    .unwrap();
    let n = 20_000;
    for (pol, expect) in [(&hard, 0.0), (&fallible, eps * 3.0 / 4.0)] {
        let d = sample(&m, pol, n, 6, 1, None, true, &NoProgress).unwrap();
        let (mut off, mut total) = (0usize, 0usize);
        for i in 0..d.n_traj() {
            let (s, a) = (d.states(i).unwrap(), d.discrete_actions(i).unwrap());
            for t in 0..a.len() {
                off += (a[t] != hp.policy[[t, s[t]]] as usize) as usize;
                total += 1;
            }
        }
        let rate = off as f64 / total as f64;
        let se = (expect * (1.0 - expect) / total as f64).sqrt();
        assert!(
            (rate - expect).abs() <= 5.0 * se + 1e-12,
            "rate {rate} expected {expect}"
        );
    }
    // a given stationary policy: always action 2
    let mut p = Array2::zeros((15, 4));
    p.column_mut(2).fill(1.0);
    let given = TabularPolicy::stationary(p).unwrap();
    let d = sample(
        &m,
        &teacher_policy(&m, &r, &Teacher::Policy(given)).unwrap(),
        10,
        6,
        0,
        None,
        true,
        &NoProgress,
    )
    .unwrap();
    assert!(matches!(d.actions(), Actions::Discrete(a) if a.iter().all(|&x| x == 2)));
    // a policy that does not fit
    let bad = TabularPolicy::stationary(Array2::from_elem((3, 4), 0.25)).unwrap();
    assert!(
        teacher_policy(&m, &r, &Teacher::Policy(bad))
            .unwrap_err()
            .is_bad_input()
    );
    assert!(TabularPolicy::stationary(Array2::from_elem((3, 4), 0.3)).is_err());
}
