//! `irl learn maxent|mce|projection|max-margin|deep-maxent`: the written keys, and demonstrations that do
//! not fit the MDP exit 2 with one clear line.

use std::path::Path;
use std::process::{Command, Output};

use ndarray::{Array1, Ix0, Ix1};

fn irl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_irl"))
        .args(args)
        .output()
        .unwrap()
}

fn p(x: &Path) -> &str {
    x.to_str().unwrap()
}

fn setup(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let m = dir.join("m.npz");
    let d = dir.join("d.npz");
    let o = irl(&[
        "env",
        "gridworld",
        "--size",
        "5",
        "--slip",
        "0.1",
        "--horizon",
        "10",
        "--seed",
        "2",
        "--out",
        p(&m),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = irl(&[
        "demos",
        "--mdp",
        p(&m),
        "--episodes",
        "200",
        "--seed",
        "3",
        "--out",
        p(&d),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    (m, d)
}

#[test]
fn every_tabular_learner_writes_its_reward_file() {
    let dir = tempfile::tempdir().unwrap();
    let (m, d) = setup(dir.path());
    for algo in ["mce", "maxent", "projection", "max-margin"] {
        let out = dir.path().join(format!("{algo}.npz"));
        let o = irl(&[
            "learn",
            algo,
            "--mdp",
            p(&m),
            "--demos",
            p(&d),
            "--out",
            p(&out),
            "--init",
            "demos",
            "--seed",
            "9",
        ]);
        assert!(
            o.status.success(),
            "{algo}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let mut f = irl::io::NpzIn::open(&out).unwrap();
        let r: Array1<f64> = f.f64_array::<Ix1>("reward").unwrap();
        let th: Array1<f64> = f.f64_array::<Ix1>("theta").unwrap();
        assert_eq!((r.len(), th.len()), (25, 25), "{algo}");
        assert!(!f.f64_array::<Ix1>("curve_objective").unwrap().is_empty());
        assert!(f.f64_array::<Ix1>("curve_residual").is_ok());
        assert_eq!(f.i64_array::<Ix0>("seed").unwrap().into_scalar(), 9);
        assert!(f.has("settings") && f.has("stop"));
        assert_eq!(
            f.has("mixture"),
            algo == "projection" || algo == "max-margin",
            "{algo}"
        );
    }
    // extra options
    let out = dir.path().join("adam.npz");
    let o = irl(&[
        "learn",
        "mce",
        "--mdp",
        p(&m),
        "--demos",
        p(&d),
        "--out",
        p(&out),
        "--optimizer",
        "adam",
        "--lr",
        "0.1",
        "--max-iters",
        "30",
        "--l2",
        "0.01",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A setting the learner has no use for is refused (exit 2, one line naming it, nothing
/// written), not silently ignored.
#[test]
fn settings_a_learner_does_not_use_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let (m, d) = setup(dir.path());
    let out = dir.path().join("r.npz");
    for (algo, flag, value, key) in [
        ("projection", "--l2", "0.1", "`l2`"),
        ("max-margin", "--l1", "0.1", "`l1`"),
        ("deep-maxent", "--l2", "0.1", "`l2`"),
        ("projection", "--patience", "3", "`patience`"),
    ] {
        let o = irl(&[
            "learn",
            algo,
            "--mdp",
            p(&m),
            "--demos",
            p(&d),
            "--out",
            p(&out),
            flag,
            value,
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{algo} {flag}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.contains(key) && err.contains(algo), "{err}");
        assert!(!out.exists());
    }
}

fn write_demos(p: &Path, obs: Vec<i64>, acts: Vec<i64>) {
    irl::io::write_npz(p, |o| {
        o.add("obs", &Array1::from(obs))?;
        o.add("acts", &Array1::from(acts))?;
        o.add("indices", &Array1::<i64>::from(vec![]))?;
        o.add("terminal", &Array1::from(vec![true]))
    })
    .unwrap();
}

#[test]
fn demonstrations_that_do_not_fit_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let (m, _) = setup(dir.path());
    let bad = dir.path().join("bad.npz");
    let out = dir.path().join("r.npz");
    let cases: Vec<(Vec<i64>, Vec<i64>, &str)> = vec![
        (vec![0, 1, 25, 3], vec![0, 1, 2], "25 states"), // state ≥ S
        (vec![0, 1, 2], vec![0, 1, 2], "observations"),  // obs/acts lengths disagree
        ((0..13).collect(), vec![0; 12], "horizon"),     // longer than H = 10
        (vec![0, 1, 2, 3], vec![0, 7, 2], "actions"),    // action ≥ A
    ];
    for (obs, acts, what) in cases {
        write_demos(&bad, obs, acts);
        for algo in ["mce", "projection"] {
            let o = irl(&[
                "learn",
                algo,
                "--mdp",
                p(&m),
                "--demos",
                p(&bad),
                "--out",
                p(&out),
            ]);
            assert_eq!(o.status.code(), Some(2), "{what}");
            let e = String::from_utf8_lossy(&o.stderr);
            assert!(
                e.trim_end().lines().count() == 1 && e.contains("bad.npz") && e.contains(what),
                "{what}: {e}"
            );
        }
    }
    assert!(!out.exists());
    let o = irl(&[
        "learn",
        "deep-maxent",
        "--mdp",
        p(&m),
        "--demos",
        p(&bad),
        "--out",
        p(&out),
    ]);
    assert_eq!(o.status.code(), Some(2));
}

/// deep-maxent writes the reward and its network (numpy-readable layer tensors); the same
/// seed gives the same reward.
#[test]
fn deep_maxent_writes_reward_and_network() {
    let dir = tempfile::tempdir().unwrap();
    let (m, d) = setup(dir.path());
    let run = |out: &Path| {
        let o = irl(&[
            "learn",
            "deep-maxent",
            "--mdp",
            p(&m),
            "--demos",
            p(&d),
            "--out",
            p(out),
            "--hidden",
            "8,8",
            "--max-iters",
            "40",
            "--seed",
            "4",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let (a, b) = (dir.path().join("a.npz"), dir.path().join("b.npz"));
    run(&a);
    run(&b);
    let mut f = irl::io::NpzIn::open(&a).unwrap();
    let r: Array1<f64> = f.f64_array::<Ix1>("reward").unwrap();
    assert_eq!(r.len(), 25);
    assert!(r.iter().all(|x| x.is_finite()));
    // one-hot features: inputs 25 → 8 → 8 → 1
    let w0 = f.f64_array::<ndarray::Ix2>("layers.0.weight").unwrap();
    assert_eq!(w0.shape(), &[8, 25]);
    let w2 = f.f64_array::<ndarray::Ix2>("layers.2.weight").unwrap();
    assert_eq!(w2.shape(), &[1, 8]);
    let curve = f.f64_array::<Ix1>("curve_residual").unwrap();
    assert_eq!(curve.len(), 40);
    assert!(
        curve[39] < curve[0],
        "residual {} → {}",
        curve[0],
        curve[39]
    );
    let r2: Array1<f64> = irl::io::NpzIn::open(&b)
        .unwrap()
        .f64_array::<Ix1>("reward")
        .unwrap();
    assert_eq!(r, r2);
    // A network over one-hot states is their table: `irl eval` reads it as one.
    assert_eq!(
        irl::io::read_text(&a, "model").unwrap().as_deref(),
        Some("table")
    );
    let o = irl(&["eval", "--mdp", p(&m), "--reward", p(&a)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// One-hot inputs are never an S×S matrix: 6400 states (the former limit was 4096), whose
/// identity would be 328 MB, fit in a few steps.
#[test]
fn deep_maxent_on_many_one_hot_states() {
    let dir = tempfile::tempdir().unwrap();
    let (m, d, r) = (
        dir.path().join("m.npz"),
        dir.path().join("d.npz"),
        dir.path().join("r.npz"),
    );
    let ok = |o: Output| assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    ok(irl(&[
        "env",
        "gridworld",
        "--size",
        "80",
        "--horizon",
        "20",
        "--out",
        p(&m),
    ]));
    ok(irl(&[
        "demos",
        "--mdp",
        p(&m),
        "--episodes",
        "20",
        "--seed",
        "0",
        "--out",
        p(&d),
    ]));
    ok(irl(&[
        "learn",
        "deep-maxent",
        "--mdp",
        p(&m),
        "--demos",
        p(&d),
        "--out",
        p(&r),
        "--max-iters",
        "3",
        "--quiet",
    ]));
    let mut f = irl::io::NpzIn::open(&r).unwrap();
    assert_eq!(f.f64_array::<Ix1>("reward").unwrap().len(), 6400);
    let w0 = f.f64_array::<ndarray::Ix2>("layers.0.weight").unwrap();
    assert_eq!(w0.shape(), &[16, 6400]);
}

/// The fitted convention travels with the reward: `irl learn mce` on a random stochastic MDP
/// (tabular features, 1000 soft demonstrations) writes `final_state = rewarded`, and
/// `irl plan --final-state rewarded` of that reward gives the demonstrations' empirical
/// occupancy over all H + 1 states; `irl eval` reads the key.
#[test]
fn mce_reward_reproduces_the_whole_empirical_occupancy() {
    let dir = tempfile::tempdir().unwrap();
    let (m, d, r, pl) = (
        dir.path().join("m.npz"),
        dir.path().join("d.npz"),
        dir.path().join("r.npz"),
        dir.path().join("p.npz"),
    );
    let ok = |o: Output| assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    ok(irl(&[
        "env",
        "random",
        "--size",
        "30",
        "--actions",
        "4",
        "--branching",
        "3",
        "--features",
        "onehot",
        "--horizon",
        "10",
        "--seed",
        "5",
        "--out",
        p(&m),
    ]));
    ok(irl(&[
        "demos",
        "--mdp",
        p(&m),
        "--episodes",
        "1000",
        "--seed",
        "6",
        "--out",
        p(&d),
    ]));
    ok(irl(&[
        "--quiet",
        "learn",
        "mce",
        "--mdp",
        p(&m),
        "--demos",
        p(&d),
        "--out",
        p(&r),
        // the unpenalised likelihood, planned from the MDP's initial distribution as
        // `irl plan` below does (the defaults choose a weight and plan from the demos' starts)
        "--l2",
        "0",
        "--init",
        "mdp",
    ]));
    assert_eq!(
        irl::io::read_text(&r, "final_state").unwrap().as_deref(),
        Some("rewarded")
    );
    ok(irl(&[
        "plan",
        "--mdp",
        p(&m),
        "--reward",
        p(&r),
        "--final-state",
        "rewarded",
        "--keys",
        "Dcum",
        "--out",
        p(&pl),
    ]));
    let dcum = irl::io::NpzIn::open(&pl)
        .unwrap()
        .f64_array::<Ix1>("Dcum")
        .unwrap();
    let demos = irl::demos::Trajectories::read(&d).unwrap();
    let emp = demos.occupancy(30, 1.0, false).unwrap();
    let err = dcum
        .iter()
        .zip(&emp)
        .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    assert!((dcum.sum() - 11.0).abs() < 1e-9);
    assert!(err <= 1e-3, "L∞ {err}");
    // irl eval plans with the file's convention: the features (here the states) match
    let o = irl(&["eval", "--mdp", p(&m), "--reward", p(&r), "--demos", p(&d)]);
    ok(o.clone());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["feature_gap"].as_f64().unwrap() < 1e-3, "{v}");
    let o = irl(&[
        "eval",
        "--mdp",
        p(&m),
        "--reward",
        p(&r),
        "--demos",
        p(&d),
        "--final-state",
        "unrewarded",
    ]);
    let u: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(u["feature_gap"].as_f64().unwrap() > 1e-2, "{u}");
}

/// `irl learn psi --psi ga` from files alone: the reward file's r, planned by `irl plan`,
/// gives ρ_π with r = −log(ρ_π/(ρ_π + ρ_T)) (GAIL's optimal discriminator, exactly).
#[test]
fn psi_ga_reward_file_is_the_optimal_discriminator() {
    let dir = tempfile::tempdir().unwrap();
    let f = |n: &str| dir.path().join(n);
    let ok = |o: Output| assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (m, d, r, pl) = (f("m.npz"), f("d.npz"), f("r.npz"), f("p.npz"));
    ok(irl(&[
        "env",
        "random",
        "--size",
        "30",
        "--actions",
        "4",
        "--branching",
        "3",
        "--horizon",
        "10",
        "--seed",
        "5",
        "--out",
        p(&m),
    ]));
    ok(irl(&[
        "demos",
        "--mdp",
        p(&m),
        "--episodes",
        "2000",
        "--seed",
        "6",
        "--out",
        p(&d),
    ]));
    ok(irl(&[
        "--quiet",
        "learn",
        "psi",
        "--psi",
        "ga",
        "--mdp",
        p(&m),
        "--demos",
        p(&d),
        "--out",
        p(&r),
    ]));
    let settings = irl::io::read_text(&r, "settings").unwrap().unwrap();
    assert!(settings.contains("\"psi\":\"ga\""), "{settings}");
    ok(irl(&[
        "plan",
        "--mdp",
        p(&m),
        "--reward",
        p(&r),
        "--final-state",
        "rewarded",
        "--keys",
        "Dcum",
        "--out",
        p(&pl),
    ]));
    let rho_pi = irl::io::NpzIn::open(&pl)
        .unwrap()
        .f64_array::<Ix1>("Dcum")
        .unwrap();
    let reward: Array1<f64> = irl::io::NpzIn::open(&r)
        .unwrap()
        .f64_array::<Ix1>("reward")
        .unwrap();
    let demos = irl::demos::Trajectories::read(&d).unwrap();
    let rho_t = demos.occupancy(30, 1.0, false).unwrap();
    let worst = (0..30)
        .map(|s| (reward[s] + (rho_pi[s] / (rho_pi[s] + rho_t[s])).ln()).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-4, "max|r + log D| = {worst}");
    // a weight ψ_GA does not have, and a penalty flag that is ψ's job: exit 2, one line
    for extra in [["--weight", "2"], ["--l2", "0.1"]] {
        let o = irl(&[
            "learn",
            "psi",
            "--psi",
            "ga",
            "--mdp",
            p(&m),
            "--demos",
            p(&d),
            "--out",
            p(&f("x.npz")),
            extra[0],
            extra[1],
        ]);
        assert_eq!(o.status.code(), Some(2));
        assert_eq!(String::from_utf8_lossy(&o.stderr).trim().lines().count(), 1);
        assert!(!f("x.npz").exists());
    }
}

/// A learned model transfers: `irl eval|plan|demos --reward` evaluate a linear θ or a
/// network on the given MDP's features (and say so); a per-state reward on an MDP of another
/// size, a model on features of another width or on an MDP without features, exits 2 with
/// one line.
#[test]
fn learned_models_are_evaluated_on_new_worlds() {
    let dir = tempfile::tempdir().unwrap();
    let f = |n: &str| dir.path().join(n);
    let ok = |o: Output| {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        o
    };
    let world = |seed: &str, size: &str, out: &Path| {
        ok(irl(&[
            "env",
            "objectworld",
            "--size",
            size,
            "--horizon",
            "12",
            "--seed",
            seed,
            "--out",
            p(out),
        ]));
    };
    world("1", "8", &f("a.npz"));
    world("2", "8", &f("b.npz"));
    world("3", "6", &f("c.npz"));
    ok(irl(&[
        "demos",
        "--mdp",
        p(&f("a.npz")),
        "--episodes",
        "40",
        "--seed",
        "4",
        "--out",
        p(&f("d.npz")),
    ]));
    for (algo, model) in [
        ("mce", "linear"),
        ("deep-maxent", "network"),
        ("psi", "table"),
    ] {
        let r = f(&format!("{algo}.npz"));
        ok(irl(&[
            "--quiet",
            "learn",
            algo,
            "--mdp",
            p(&f("a.npz")),
            "--demos",
            p(&f("d.npz")),
            "--out",
            p(&r),
            "--max-iters",
            "30",
        ]));
        assert_eq!(
            irl::io::read_text(&r, "model").unwrap().as_deref(),
            Some(model)
        );
        // On its own world the model gives back the stored reward.
        let stored = irl::io::read_vector(&r, "reward").unwrap();
        irl::io::write_npy(&f("stored.npy"), &stored).unwrap();
        let v = |reward: &Path| {
            ok(irl(&[
                "--quiet",
                "plan",
                "--mdp",
                p(&f("a.npz")),
                "--reward",
                p(reward),
                "--keys",
                "V",
                "--out",
                p(&f("v.npz")),
            ]));
            irl::io::NpzIn::open(&f("v.npz"))
                .unwrap()
                .f64_array::<ndarray::Ix2>("V")
                .unwrap()
        };
        let (from_model, from_stored) = (v(&r), v(&f("stored.npy")));
        let gap = from_model
            .iter()
            .zip(&from_stored)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(gap < 1e-9, "{algo}: V differs by {gap}");
        let o = ok(irl(&["eval", "--mdp", p(&f("b.npz")), "--reward", p(&r)]));
        let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(json["reward_from"], model, "{algo}");
        let note = String::from_utf8_lossy(&o.stderr);
        assert_eq!(
            note.contains("model on"),
            model != "table",
            "{algo}: {note}"
        );
        assert!(json["evd"].as_f64().unwrap().is_finite());
        // Another objectworld size: other states for a table, other features for a model.
        let o = irl(&["eval", "--mdp", p(&f("c.npz")), "--reward", p(&r)]);
        assert_eq!(o.status.code(), Some(2), "{algo}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        let want = match model {
            "table" => "per-state reward of length 64",
            "linear" => "key `theta` has 28 entries",
            _ => "a network of 28 inputs",
        };
        assert!(err.contains(want), "{algo}: {err}");
        ok(irl(&[
            "--quiet",
            "demos",
            "--mdp",
            p(&f("b.npz")),
            "--reward",
            p(&r),
            "--episodes",
            "3",
            "--out",
            p(&f("db.npz")),
        ]));
    }
    // A linear model on one-hot states: exit 2, nothing written.
    ok(irl(&[
        "env",
        "gridworld",
        "--size",
        "4",
        "--horizon",
        "5",
        "--out",
        p(&f("g.npz")),
    ]));
    let o = irl(&[
        "plan",
        "--mdp",
        p(&f("g.npz")),
        "--reward",
        p(&f("mce.npz")),
        "--out",
        p(&f("pg.npz")),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("one-hot"));
    assert!(!f("pg.npz").exists());
}
