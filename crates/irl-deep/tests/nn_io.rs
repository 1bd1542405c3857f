//! The policy file (spec §5): round trips, files written by numpy + safetensors
//! (fixtures from tools/make_nn_fixtures.py), numpy reading irl's files, and bad files.

// Index loops read like the formulas they check.
#![allow(clippy::needless_range_loop)]

use std::path::{Path, PathBuf};

use irl_deep::policy::{ActionSpace, ObsNormalizer, Policy};
use ndarray::{Array2, Ix2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/nn")
}

fn randn(rng: &mut ChaCha8Rng, shape: (usize, usize)) -> Array2<f64> {
    Array2::from_shape_fn(shape, |_| StandardNormal.sample(rng))
}

fn trained_like(discrete: bool, seed: u64) -> (Policy, ChaCha8Rng) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let space = if discrete {
        ActionSpace::Discrete(3)
    } else {
        ActionSpace::Continuous {
            low: vec![-2.0, f64::NEG_INFINITY],
            high: vec![2.0, 0.5],
        }
    };
    let mut pol = Policy::new(4, space, &[16, 8], -0.5, &mut rng);
    let p: Vec<f64> = (0..pol.n_params())
        .map(|_| {
            let z: f64 = StandardNormal.sample(&mut rng);
            0.8 * z
        })
        .collect();
    pol.set_params(&p);
    pol.set_normalizer(Some(ObsNormalizer {
        mean: vec![0.1, -0.3, 1.0, 0.0],
        std: vec![0.7, 1.3, 0.2, 2.0],
    }));
    (pol, rng)
}

#[test]
fn round_trip_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    for discrete in [true, false] {
        let (pol, mut rng) = trained_like(discrete, 1);
        let path = dir.path().join("p.safetensors");
        pol.save(&path, "Pendulum-v1", &[("seed", "7")]).unwrap();
        let (back, meta) = Policy::load(&path).unwrap();
        assert_eq!(back, pol, "policy differs after a round trip");
        let obs = randn(&mut rng, (64, 4)) * 3.0;
        assert_eq!(
            back.act_deterministic(obs.view()),
            pol.act_deterministic(obs.view())
        );
        let s1 = pol.sample_actions(obs.view(), &mut ChaCha8Rng::seed_from_u64(2));
        let s2 = back.sample_actions(obs.view(), &mut ChaCha8Rng::seed_from_u64(2));
        assert_eq!(s1, s2);
        assert_eq!(meta["env"], "Pendulum-v1");
        assert_eq!(
            meta["action"],
            if discrete { "discrete" } else { "continuous" }
        );
        assert_eq!(meta["activation"], "tanh");
        assert_eq!(meta["hidden"], "[16,8]");
        assert_eq!(meta["dtype"], "F64");
        assert_eq!(meta["seed"], "7");
        if !discrete {
            assert_eq!(meta["action_low"], "[-2.0,null]");
            assert_eq!(meta["action_high"], "[2.0,0.5]");
        }
        // Same policy, same bytes (the header's order is fixed).
        let again = dir.path().join("q.safetensors");
        for _ in 0..3 {
            pol.save(&again, "Pendulum-v1", &[("seed", "7")]).unwrap();
            assert_eq!(
                std::fs::read(&again).unwrap(),
                std::fs::read(&path).unwrap()
            );
        }
        std::fs::remove_file(&again).unwrap();
        // No temporary file left behind.
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(left.len(), 1);
    }
}

#[test]
fn loads_files_written_by_numpy() {
    let mut npz = irl::io::NpzIn::open(&fixtures().join("expected.npz")).unwrap();
    for kind in ["discrete", "continuous"] {
        let (pol, meta) = Policy::load(&fixtures().join(format!("{kind}.safetensors"))).unwrap();
        let obs = npz.f64_array::<Ix2>(&format!("{kind}_obs")).unwrap();
        let out = npz.f64_array::<Ix2>(&format!("{kind}_out")).unwrap();
        let act = npz.f64_array::<Ix2>(&format!("{kind}_act")).unwrap();
        let x = pol.normalize(obs.view());
        let ours = pol.net().predict(x.view());
        let err = (&ours - &out).mapv(f64::abs).fold(0.0f64, |a, &b| a.max(b));
        eprintln!("{kind} fixture: max |out − numpy| = {err:e}");
        assert!(err < 1e-12, "{kind}: outputs differ from numpy by {err:e}");
        // Same actions (argmax exactly; clipped means to rounding: numpy's tanh is libm's).
        let ours_act = pol.act_deterministic(obs.view());
        let act_err = (&ours_act - &act)
            .mapv(f64::abs)
            .fold(0.0f64, |a, &b| a.max(b));
        assert!(act_err < 1e-12, "{kind}: actions differ by {act_err:e}");
        if kind == "discrete" {
            assert_eq!(ours_act, act);
        }
        assert_eq!(meta["action"], kind);
        if kind == "discrete" {
            assert_eq!(pol.space(), &ActionSpace::Discrete(3));
            assert!(pol.normalizer().is_some());
            assert_eq!(meta["env"], "CartPole-v1");
        } else {
            assert_eq!(
                pol.space(),
                &ActionSpace::Continuous {
                    low: vec![-2.0, -1.0],
                    high: vec![2.0, 1.0]
                }
            );
            assert_eq!(pol.log_std(), &[-0.5f32 as f64, 0.2f32 as f64]);
            assert!(pol.normalizer().is_none());
        }
    }
}

/// numpy + safetensors reproduce the forward pass and actions of a file irl wrote.
/// Needs Python with numpy and safetensors (`IRL_PYTHON`, default /work/venvs/gym/bin/python).
#[test]
#[ignore = "needs Python with numpy + safetensors"]
fn numpy_reads_our_files() {
    let python =
        std::env::var("IRL_PYTHON").unwrap_or_else(|_| "/work/venvs/gym/bin/python".into());
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tools/make_nn_fixtures.py");
    let dir = tempfile::tempdir().unwrap();
    for discrete in [true, false] {
        let (pol, mut rng) = trained_like(discrete, 3);
        let p = dir.path().join("p.safetensors");
        pol.save(&p, "CartPole-v1", &[]).unwrap();
        let obs = randn(&mut rng, (50, 4)) * 3.0;
        let out = pol.net().predict(pol.normalize(obs.view()).view());
        let act = pol.act_deterministic(obs.view());
        let files = ["obs.npy", "act.npy", "out.npy"].map(|f| dir.path().join(f));
        irl::io::write_npy(&files[0], &obs).unwrap();
        irl::io::write_npy(&files[1], &act).unwrap();
        irl::io::write_npy(&files[2], &out).unwrap();
        let run = std::process::Command::new(&python)
            .arg(&script)
            .arg("check")
            .arg(&p)
            .args(&files)
            .output()
            .expect("running Python");
        let stdout = String::from_utf8_lossy(&run.stdout);
        eprintln!("{stdout}{}", String::from_utf8_lossy(&run.stderr));
        assert!(run.status.success(), "numpy check failed: {stdout}");
    }
}

/// A tensor to write: name, shape, data.
type Raw<'a> = (&'a str, Vec<usize>, Vec<f64>);

fn write_raw(path: &Path, tensors: &[Raw<'_>], meta: &[(&str, &str)]) {
    use safetensors::{Dtype, tensor::TensorView};
    let bytes: Vec<(String, Vec<usize>, Vec<u8>)> = tensors
        .iter()
        .map(|(n, s, d)| {
            (
                n.to_string(),
                s.clone(),
                d.iter().flat_map(|x| x.to_le_bytes()).collect(),
            )
        })
        .collect();
    let views: Vec<(String, TensorView<'_>)> = bytes
        .iter()
        .map(|(n, s, d)| {
            (
                n.clone(),
                TensorView::new(Dtype::F64, s.clone(), d).unwrap(),
            )
        })
        .collect();
    let meta = meta
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    std::fs::write(path, safetensors::serialize(views, Some(meta)).unwrap()).unwrap();
}

#[test]
fn bad_files_are_one_line_invalid_errors() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.safetensors");
    let w0 = ("layers.0.weight", vec![2, 3], vec![0.1; 6]);
    let b0 = ("layers.0.bias", vec![2], vec![0.0; 2]);
    let disc = [("env", "CartPole-v1"), ("action", "discrete")];
    // (tensors, metadata, expected part of the message)
    type Case<'a> = (Vec<Raw<'a>>, Vec<(&'a str, &'a str)>, &'a str);
    let cases: Vec<Case> = vec![
        (
            vec![b0.clone()],
            disc.to_vec(),
            "missing tensor `layers.0.weight`",
        ),
        (
            vec![w0.clone()],
            disc.to_vec(),
            "missing tensor `layers.0.bias`",
        ),
        (
            vec![w0.clone(), ("layers.0.bias", vec![3], vec![0.0; 3])],
            disc.to_vec(),
            "`layers.0.bias` has shape [3], expected (2,)",
        ),
        (
            vec![
                w0.clone(),
                b0.clone(),
                ("layers.1.weight", vec![2, 4], vec![0.0; 8]),
                ("layers.1.bias", vec![2], vec![0.0; 2]),
            ],
            disc.to_vec(),
            "`layers.1.weight` has 4 inputs, expected 2",
        ),
        (
            vec![
                w0.clone(),
                b0.clone(),
                ("layers.2.weight", vec![2, 2], vec![0.0; 4]),
            ],
            disc.to_vec(),
            "`layers.2.weight` does not follow layers 0..0",
        ),
        (
            vec![
                (
                    "layers.0.weight",
                    vec![2, 3],
                    vec![0.1, f64::NAN, 0.0, 0.0, 0.0, 0.0],
                ),
                b0.clone(),
            ],
            disc.to_vec(),
            "`layers.0.weight` entry 1 (flat index) is NaN",
        ),
        (
            vec![w0.clone(), b0.clone()],
            vec![("env", "X")],
            "metadata key `action` missing",
        ),
        (
            vec![w0.clone(), b0.clone()],
            vec![("action", "box")],
            "metadata `action` is `box`",
        ),
        (
            vec![w0.clone(), b0.clone()],
            vec![("action", "continuous")],
            "missing tensor `log_std`",
        ),
        (
            vec![w0.clone(), b0.clone(), ("log_std", vec![3], vec![0.0; 3])],
            vec![("action", "continuous")],
            "`log_std` has shape [3], expected (2,)",
        ),
        (
            vec![w0.clone(), b0.clone(), ("log_std", vec![2], vec![0.0; 2])],
            vec![("action", "continuous"), ("action_low", "[-1]")],
            "metadata `action_low`: has 1 entries, expected 2",
        ),
        (
            vec![w0.clone(), b0.clone(), ("obs_mean", vec![3], vec![0.0; 3])],
            disc.to_vec(),
            "`obs_mean` without `obs_std`",
        ),
        (
            vec![
                w0.clone(),
                b0.clone(),
                ("obs_mean", vec![3], vec![0.0; 3]),
                ("obs_std", vec![3], vec![1.0, 0.0, 1.0]),
            ],
            disc.to_vec(),
            "`obs_std` entry 1 is 0, expected a positive number",
        ),
        (
            vec![
                w0.clone(),
                b0.clone(),
                ("obs_mean", vec![4], vec![0.0; 4]),
                ("obs_std", vec![4], vec![1.0; 4]),
            ],
            disc.to_vec(),
            "`obs_mean` has shape [4], expected (3,)",
        ),
        (
            vec![w0.clone(), b0.clone()],
            vec![("action", "discrete"), ("activation", "sigmoid")],
            "metadata `activation` is `sigmoid`, expected `tanh` or `relu`",
        ),
        (
            vec![w0.clone(), b0.clone()],
            vec![("action", "continuous"), ("squash", "cosh")],
            "metadata `squash` is `cosh`, expected `tanh`",
        ),
        (
            vec![
                w0.clone(),
                b0.clone(),
                ("log_std_layer.bias", vec![2], vec![0.0; 2]),
            ],
            vec![
                ("action", "continuous"),
                ("squash", "tanh"),
                ("action_low", "[-1,-1]"),
                ("action_high", "[1,1]"),
            ],
            "missing tensor `log_std_layer.weight`",
        ),
    ];
    for (tensors, meta, expect) in cases {
        write_raw(&p, &tensors, &meta);
        let err = Policy::load(&p).expect_err(expect);
        let msg = err.to_string();
        assert!(err.is_bad_input(), "{msg}");
        assert!(msg.contains(expect), "`{msg}` should contain `{expect}`");
        assert!(
            msg.contains("bad.safetensors"),
            "`{msg}` should name the file"
        );
        assert!(!msg.contains('\n'), "one line: {msg}");
    }
    // Not safetensors at all; a missing file.
    std::fs::write(&p, b"hello").unwrap();
    assert!(
        Policy::load(&p)
            .unwrap_err()
            .to_string()
            .contains("not a safetensors file")
    );
    assert!(
        Policy::load(&dir.path().join("none.safetensors"))
            .unwrap_err()
            .is_bad_input()
    );
    // A good minimal file loads.
    write_raw(&p, &[w0, b0], &disc);
    let (pol, _) = Policy::load(&p).unwrap();
    assert_eq!(pol.net().sizes(), &[3, 2]);
}

/// SAC's squashed Gaussian: the file's `layers` give the mean (the log-std rows are their own
/// tensors), the deterministic action is low + (tanh(mean) + 1)(high − low)/2 computed from
/// the file's tensors alone, and a round trip acts and samples the same.
#[test]
fn squashed_policy_files_give_the_mean_in_their_layers() {
    use irl_deep::nn::{Activation, Init, Mlp};
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let net = Mlp::new(&[4, 16, 8, 4], Init::Uniform, &mut rng).with_activation(Activation::Relu);
    let (low, high) = (vec![-2.0, 0.0], vec![2.0, 0.5]);
    let space = ActionSpace::Continuous {
        low: low.clone(),
        high: high.clone(),
    };
    let pol = Policy::squashed(net, space).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sac.safetensors");
    pol.save(&path, "Pendulum-v1", &[]).unwrap();
    let (back, meta) = Policy::load(&path).unwrap();
    assert_eq!(back, pol);
    assert_eq!(meta["squash"], "tanh");
    assert_eq!(meta["activation"], "relu");
    let obs = randn(&mut rng, (5, 4));
    assert_eq!(
        back.act_deterministic(obs.view()),
        pol.act_deterministic(obs.view())
    );
    let s1 = pol.sample_actions(obs.view(), &mut ChaCha8Rng::seed_from_u64(3));
    let s2 = back.sample_actions(obs.view(), &mut ChaCha8Rng::seed_from_u64(3));
    assert_eq!(s1, s2);
    for (row, a) in s1.0.rows().into_iter().zip(s1.1.iter()) {
        assert!(a.is_finite());
        for j in 0..2 {
            assert!(
                row[j] > low[j] && row[j] < high[j],
                "sample {} outside the box",
                row[j]
            );
        }
    }
    // The numpy reader of interfaces §5, in Rust: relu layers, then the squash.
    let bytes = std::fs::read(&path).unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let t = |name: &str| -> (Vec<usize>, Vec<f64>) {
        let v = st.tensor(name).unwrap();
        let xs = v
            .data()
            .chunks(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        (v.shape().to_vec(), xs)
    };
    assert_eq!(t("layers.2.weight").0, vec![2, 8]);
    assert_eq!(t("log_std_layer.weight").0, vec![2, 8]);
    let want = pol.act_deterministic(obs.view());
    for r in 0..5 {
        let mut x: Vec<f64> = obs.row(r).to_vec();
        for i in 0..3 {
            let ((ws, w), (_, b)) = (
                t(&format!("layers.{i}.weight")),
                t(&format!("layers.{i}.bias")),
            );
            let mut y = b.clone();
            for o in 0..ws[0] {
                for k in 0..ws[1] {
                    y[o] += w[o * ws[1] + k] * x[k];
                }
                if i < 2 {
                    y[o] = y[o].max(0.0);
                }
            }
            x = y;
        }
        for j in 0..2 {
            let a = low[j] + (x[j].tanh() + 1.0) * 0.5 * (high[j] - low[j]);
            assert!((a - want[[r, j]]).abs() < 1e-12, "{a} vs {}", want[[r, j]]);
        }
    }
}
