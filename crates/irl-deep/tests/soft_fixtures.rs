//! The soft backup, the Boltzmann policy, the soft Q target and the squashed Gaussian's
//! log-density against scipy's (fixtures from tools/make_soft_fixtures.py): logsumexp and
//! softmax over Q/α from 1e-3 to 1e7 in scale, masked actions among them; the density in its
//! direct form log N(u; μ, σ) − log(1 − tanh² u).

use std::path::PathBuf;

use irl::io::NpzIn;
use ndarray::{Ix1, Ix2};

use irl_deep::rl::soft::{soft_policy, soft_value, squashed_log_prob};
use irl_deep::rl::td::td_target;

fn fixtures() -> NpzIn {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/soft/soft.npz");
    NpzIn::open(&p).unwrap()
}

/// |a − b| relative to the scale of the row's values (V's error is relative to max |Q|).
fn rel(a: f64, b: f64, scale: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / scale.max(1e-300)
    }
}

#[test]
fn soft_backup_matches_scipy() {
    let mut z = fixtures();
    let mut q = z.f64_array::<Ix2>("q").unwrap();
    let masks = z.bool_array::<Ix2>("masked").unwrap();
    ndarray::Zip::from(&mut q).and(&masks).for_each(|q, &m| {
        if m {
            *q = f64::NEG_INFINITY;
        }
    });
    let alpha = z.f64_array::<Ix1>("alpha").unwrap();
    let v = z.f64_array::<Ix1>("v").unwrap();
    let pi = z.f64_array::<Ix2>("pi").unwrap();
    let r = z.f64_array::<Ix1>("r").unwrap();
    let gamma = z.f64_array::<Ix1>("gamma").unwrap();
    let terminated = z.bool_array::<Ix1>("terminated").unwrap();
    let y = z.f64_array::<Ix1>("y").unwrap();
    let (mut worst_v, mut worst_pi, mut worst_y) = (0.0f64, 0.0f64, 0.0f64);
    let mut masked = 0;
    for i in 0..q.nrows() {
        let row = q.row(i).to_vec();
        masked += row.iter().filter(|x| x.is_infinite()).count();
        let scale = row
            .iter()
            .filter(|x| x.is_finite())
            .fold(0.0f64, |m, x| m.max(x.abs()));
        let scale = scale.max(alpha[i]);
        let mut p = vec![0.0; row.len()];
        let got = soft_policy(&row, alpha[i], &mut p);
        assert_eq!(
            got,
            soft_value(&row, alpha[i]),
            "row {i}: soft_policy's V is soft_value's"
        );
        worst_v = worst_v.max(rel(got, v[i], scale));
        for (a, (&pg, &pw)) in p.iter().zip(pi.row(i)).enumerate() {
            worst_pi = worst_pi.max((pg - pw).abs());
            if row[a].is_infinite() {
                assert_eq!(pg, 0.0, "row {i}: a masked action has probability 0");
            }
        }
        let yi = td_target(r[i], gamma[i], terminated[i], got);
        if terminated[i] {
            assert_eq!(yi, r[i], "row {i}: a terminated step does not bootstrap");
        }
        worst_y = worst_y.max(rel(yi, y[i], 1.0 + scale));
    }
    eprintln!(
        "soft backup vs scipy: V {worst_v:e} (of max |Q|), π {worst_pi:e}, target {worst_y:e}; {masked} masked actions"
    );
    assert!(masked > 0 && terminated.iter().any(|&t| t) && !terminated.iter().all(|&t| t));
    assert!(worst_v < 1e-14, "soft value {worst_v:e}");
    assert!(worst_pi < 1e-13, "soft policy {worst_pi:e}");
    assert!(worst_y < 1e-14, "soft target {worst_y:e}");
}

#[test]
fn squashed_log_prob_matches_scipy() {
    let mut z = fixtures();
    let u = z.f64_array::<Ix1>("u").unwrap();
    let mu = z.f64_array::<Ix1>("mu").unwrap();
    let log_std = z.f64_array::<Ix1>("log_std").unwrap();
    let want = z.f64_array::<Ix1>("log_prob").unwrap();
    let mut worst = 0.0f64;
    for i in 0..u.len() {
        let got = squashed_log_prob(u[i], mu[i], log_std[i]);
        worst = worst.max((got - want[i]).abs() / (1.0 + want[i].abs()));
    }
    eprintln!("squashed log-density vs scipy: {worst:e}");
    // The direct form loses up to ~1e-12 to 1 − tanh² u at |u| near 5; the stable one does not.
    assert!(worst < 1e-11, "squashed log-density {worst:e}");
}
