//! The MLP's derivatives against finite differences and against candle (f64), its init, Adam.

// Index loops read like the formulas they check.
#![allow(clippy::needless_range_loop)]

use irl_deep::nn::{
    Activation, Adam, AdamConfig, Init, Mlp, Precision, linear_schedule, tanh, tanh_inplace,
};
use ndarray::{Array1, Array2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

fn randn(rng: &mut ChaCha8Rng, shape: (usize, usize)) -> Array2<f64> {
    Array2::from_shape_fn(shape, |_| StandardNormal.sample(rng))
}

fn randv(rng: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
    (0..n).map(|_| StandardNormal.sample(rng)).collect()
}

/// A network with O(1) weights so every tanh is in its curved region.
fn net(sizes: &[usize], seed: u64) -> (Mlp, ChaCha8Rng) {
    net_with(sizes, seed, Activation::Tanh)
}

/// The same with another activation (ReLU: random inputs sit away from its kink by far more
/// than the finite differences' step, with probability ≈ 1).
fn net_with(sizes: &[usize], seed: u64, act: Activation) -> (Mlp, ChaCha8Rng) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut mlp = Mlp::new(sizes, Init::Uniform, &mut rng).with_activation(act);
    let p: Vec<f64> = randv(&mut rng, mlp.n_params())
        .iter()
        .map(|x| 0.7 * x)
        .collect();
    mlp.set_params(&p);
    (mlp, rng)
}

/// Loss L(θ, x) = Σ c ⊙ f(x; θ) + ½ Σ f²: dL/dout = c + f.
fn loss(mlp: &Mlp, x: &Array2<f64>, c: &Array2<f64>) -> f64 {
    let y = mlp.predict(x.view());
    (&y * c).sum() + 0.5 * y.mapv(|v| v * v).sum()
}

#[test]
fn fast_tanh_matches_libm() {
    let mut max_abs: f64 = 0.0;
    let mut max_rel_away_from_0: f64 = 0.0;
    for i in -400_000..=400_000 {
        let x = i as f64 * 5e-5; // [-20, 20]
        let (a, b) = (tanh(x), x.tanh());
        max_abs = max_abs.max((a - b).abs());
        if x.abs() >= 0.1 {
            max_rel_away_from_0 = max_rel_away_from_0.max(((a - b) / b).abs());
        }
    }
    assert!(max_abs <= 4.5e-16, "max abs error {max_abs:e}");
    assert!(
        max_rel_away_from_0 <= 2.5e-15,
        "max rel error {max_rel_away_from_0:e}"
    );
    for x in [20.0, 40.0, 300.0, 710.0, 1e5, 1e300, f64::INFINITY] {
        assert_eq!(tanh(x), 1.0, "tanh({x})");
        assert_eq!(tanh(-x), -1.0, "tanh(-{x})");
    }
    assert_eq!(tanh(0.0), 0.0);
    // The slice version (vectorised where the CPU allows) gives the same bits.
    let xs: Vec<f64> = (-30_000..30_000).map(|i| i as f64 * 7.3e-4).collect();
    let mut ys = xs.clone();
    tanh_inplace(&mut ys);
    for (x, y) in xs.iter().zip(&ys) {
        assert_eq!(tanh(*x).to_bits(), y.to_bits(), "tanh_inplace({x})");
    }
    assert!(tanh(f64::NAN).is_nan());
    // Odd within rounding.
    for x in [1e-3, 0.3, 1.7, 9.0] {
        assert!((tanh(x) + tanh(-x)).abs() <= 2.3e-16);
    }
    eprintln!(
        "fast tanh: max abs error {max_abs:e}, max rel error (|x|>=0.1) {max_rel_away_from_0:e}"
    );
}

#[test]
fn vjp_matches_finite_differences() {
    for act in [Activation::Tanh, Activation::Relu] {
        vjp_matches_finite_differences_with(act);
    }
}

fn vjp_matches_finite_differences_with(act: Activation) {
    let (mlp, mut rng) = net_with(&[5, 7, 6, 3], 1, act);
    let x = randn(&mut rng, (9, 5));
    let c = randn(&mut rng, (9, 3));
    let mut ws = mlp.workspace();
    let y = mlp.forward(x.view(), &mut ws).to_owned();
    let dout = &c + &y;
    let mut grad = vec![0.0; mlp.n_params()];
    let mut dx = Array2::zeros((9, 5));
    mlp.vjp(&mut ws, dout.view(), &mut grad, Some(dx.view_mut()));

    let h = 1e-5;
    let mut worst: f64 = 0.0;
    for k in 0..mlp.n_params() {
        let mut m = mlp.clone();
        m.params_mut()[k] += h;
        let up = loss(&m, &x, &c);
        m.params_mut()[k] -= 2.0 * h;
        let down = loss(&m, &x, &c);
        let fd = (up - down) / (2.0 * h);
        worst = worst.max((fd - grad[k]).abs() / (1.0 + grad[k].abs()));
    }
    let mut worst_x: f64 = 0.0;
    for i in 0..9 {
        for j in 0..5 {
            let mut xp = x.clone();
            xp[[i, j]] += h;
            let up = loss(&mlp, &xp, &c);
            xp[[i, j]] -= 2.0 * h;
            let down = loss(&mlp, &xp, &c);
            let fd = (up - down) / (2.0 * h);
            worst_x = worst_x.max((fd - dx[[i, j]]).abs() / (1.0 + dx[[i, j]].abs()));
        }
    }
    eprintln!("vjp vs central differences ({act:?}): params {worst:e}, inputs {worst_x:e}");
    assert!(worst < 1e-8, "param gradient error {worst:e}");
    assert!(worst_x < 1e-8, "input gradient error {worst_x:e}");
}

/// The f32 passes are the f64 ones (checked against finite differences above) to f32's
/// rounding: outputs, parameter and input gradients, and the input gradient alone; a change
/// of parameters reaches the f32 copy.
#[test]
fn f32_passes_match_the_f64_ones() {
    for act in [Activation::Tanh, Activation::Relu] {
        let (mut exact, mut rng) = net_with(&[5, 64, 32, 3], 4, act);
        let x = randn(&mut rng, (40, 5));
        let c = randn(&mut rng, (40, 3));
        let mut fast = exact.clone().with_precision(Precision::F32);
        assert_eq!(fast.precision(), Precision::F32);
        for round in 0..2 {
            if round == 1 {
                // A parameter change (an optimiser's step) must reach the f32 copy.
                let p: Vec<f64> = randv(&mut rng, exact.n_params())
                    .iter()
                    .map(|v| 0.7 * v)
                    .collect();
                exact.set_params(&p);
                fast.params_mut().copy_from_slice(&p);
            }
            let (mut we, mut wf) = (exact.workspace(), fast.workspace());
            let ye = exact.forward(x.view(), &mut we).to_owned();
            let yf = fast.forward(x.view(), &mut wf).to_owned();
            let rel = |a: f64, b: f64| (a - b).abs() / (1.0 + a.abs());
            let worst_y = ye
                .iter()
                .zip(&yf)
                .map(|(&a, &b)| rel(a, b))
                .fold(0.0, f64::max);
            assert_eq!(fast.output(&wf), yf.view());
            let mut ge = vec![0.0; exact.n_params()];
            let mut gf = vec![0.0; exact.n_params()];
            let (mut dxe, mut dxf, mut dxi) = (
                Array2::zeros((40, 5)),
                Array2::zeros((40, 5)),
                Array2::zeros((40, 5)),
            );
            exact.vjp(&mut we, c.view(), &mut ge, Some(dxe.view_mut()));
            fast.vjp(&mut wf, c.view(), &mut gf, Some(dxf.view_mut()));
            fast.vjp_input(&mut wf, c.view(), dxi.view_mut());
            let scale = ge.iter().fold(0.0f64, |m, g| m.max(g.abs()));
            let worst_g = ge
                .iter()
                .zip(&gf)
                .map(|(a, b)| (a - b).abs() / scale)
                .fold(0.0, f64::max);
            let worst_x = dxe
                .iter()
                .zip(&dxf)
                .map(|(&a, &b)| rel(a, b))
                .fold(0.0, f64::max);
            eprintln!(
                "f32 vs f64 ({act:?}, round {round}): outputs {worst_y:e}, params {worst_g:e}, inputs {worst_x:e}"
            );
            assert!(worst_y < 1e-5, "outputs {worst_y:e}");
            assert!(worst_g < 1e-5, "parameter gradient {worst_g:e}");
            assert!(worst_x < 1e-5, "input gradient {worst_x:e}");
            assert_eq!(dxi, dxf, "vjp_input is vjp's input gradient");
            // Rounding to f32 really happened (the test would not see a silent f64 path).
            assert!(worst_y > 0.0);
        }
    }
}

#[test]
fn jvp_matches_finite_differences_and_vjp() {
    for act in [Activation::Tanh, Activation::Relu] {
        jvp_matches_finite_differences_and_vjp_with(act);
    }
}

fn jvp_matches_finite_differences_and_vjp_with(act: Activation) {
    let (mlp, mut rng) = net_with(&[4, 8, 8, 5], 2, act);
    let x = randn(&mut rng, (11, 4));
    let v = randv(&mut rng, mlp.n_params());
    let mut ws = mlp.workspace();
    mlp.forward(x.view(), &mut ws);
    let jv = mlp.jvp(&mut ws, &v).to_owned();

    let h = 1e-5;
    let shifted = |s: f64| {
        let mut m = mlp.clone();
        let p: Vec<f64> = m.params().iter().zip(&v).map(|(p, d)| p + s * d).collect();
        m.set_params(&p);
        m.predict(x.view())
    };
    let fd = (shifted(h) - shifted(-h)) / (2.0 * h);
    let err = (&fd - &jv).mapv(f64::abs).fold(0.0f64, |a, &b| a.max(b));
    let scale = jv.mapv(f64::abs).fold(0.0f64, |a, &b| a.max(b));
    eprintln!("jvp vs central differences ({act:?}): {err:e} (scale {scale:.3})");
    assert!(err < 1e-8 * (1.0 + scale), "jvp error {err:e}");

    // Duality: <u, J v> = <Jᵀ u, v>.
    let u = randn(&mut rng, (11, 5));
    let mut jtu = vec![0.0; mlp.n_params()];
    mlp.vjp(&mut ws, u.view(), &mut jtu, None);
    let lhs = (&u * &jv).sum();
    let rhs: f64 = jtu.iter().zip(&v).map(|(a, b)| a * b).sum();
    assert!(
        (lhs - rhs).abs() < 1e-12 * (1.0 + lhs.abs()),
        "duality {lhs} vs {rhs}"
    );
}

#[test]
fn single_layer_and_workspace_reuse() {
    // A linear model: forward is x Wᵀ + b exactly, gradient dW = doutᵀ x.
    let (lin, mut rng) = net(&[3, 2], 3);
    let x = randn(&mut rng, (4, 3));
    let y = lin.predict(x.view());
    let expect = x.dot(&lin.weight(0).t()) + lin.bias(0);
    assert!((&y - &expect).mapv(f64::abs).sum() < 1e-13);
    let dout = randn(&mut rng, (4, 2));
    let mut ws = lin.workspace();
    lin.forward(x.view(), &mut ws);
    let mut g = vec![0.0; lin.n_params()];
    lin.vjp(&mut ws, dout.view(), &mut g, None);
    let gw = dout.t().dot(&x);
    let gb = dout.sum_axis(ndarray::Axis(0));
    for (k, e) in gw.iter().chain(gb.iter()).enumerate() {
        assert!((g[k] - e).abs() < 1e-13);
    }

    // One workspace over batches of changing size gives what fresh workspaces give.
    let (mlp, mut rng) = net(&[3, 5, 2], 4);
    let mut ws = mlp.workspace();
    for b in [7, 2, 13, 1, 7] {
        let x = randn(&mut rng, (b, 3));
        let d = randn(&mut rng, (b, 2));
        let y1 = mlp.forward(x.view(), &mut ws).to_owned();
        let mut g1 = vec![0.0; mlp.n_params()];
        mlp.vjp(&mut ws, d.view(), &mut g1, None);
        let mut fresh = mlp.workspace();
        let y2 = mlp.forward(x.view(), &mut fresh).to_owned();
        let mut g2 = vec![0.0; mlp.n_params()];
        mlp.vjp(&mut fresh, d.view(), &mut g2, None);
        assert_eq!(y1, y2);
        assert_eq!(g1, g2);
    }
}

/// The same network, loss and gradients in candle (f64, CPU, its autograd).
#[test]
fn forward_and_gradients_match_candle() {
    use candle_core::{Device, Tensor, Var};
    let sizes = [6, 64, 64, 4];
    let (mlp, mut rng) = net(&sizes, 5);
    let b = 33;
    let x = randn(&mut rng, (b, 6));
    let c = randn(&mut rng, (b, 4));
    let dev = Device::Cpu;

    let vars: Vec<(Var, Var)> = (0..mlp.n_layers())
        .map(|i| {
            let w = mlp.weight(i);
            let w = Var::from_slice(
                &w.iter().copied().collect::<Vec<f64>>(),
                (w.nrows(), w.ncols()),
                &dev,
            )
            .unwrap();
            let bias = Var::from_slice(&mlp.bias(i).to_vec(), mlp.bias(i).len(), &dev).unwrap();
            (w, bias)
        })
        .collect();
    let xt = Tensor::from_slice(x.as_slice().unwrap(), (b, 6), &dev).unwrap();
    let ct = Tensor::from_slice(c.as_slice().unwrap(), (b, 4), &dev).unwrap();
    let mut h = xt;
    for (i, (w, bias)) in vars.iter().enumerate() {
        h = h
            .matmul(&w.as_tensor().t().unwrap())
            .unwrap()
            .broadcast_add(bias.as_tensor())
            .unwrap();
        if i + 1 < vars.len() {
            h = h.tanh().unwrap();
        }
    }
    let loss = ((&h * &ct).unwrap().sum_all().unwrap()
        + (h.sqr().unwrap().sum_all().unwrap() * 0.5).unwrap())
    .unwrap();
    let grads = loss.backward().unwrap();

    let mut ws = mlp.workspace();
    let y = mlp.forward(x.view(), &mut ws).to_owned();
    let yc: Vec<Vec<f64>> = h.to_vec2().unwrap();
    let mut fwd_err: f64 = 0.0;
    for i in 0..b {
        for j in 0..4 {
            fwd_err = fwd_err.max((y[[i, j]] - yc[i][j]).abs());
        }
    }
    let dout = &c + &y;
    let mut grad = vec![0.0; mlp.n_params()];
    mlp.vjp(&mut ws, dout.view(), &mut grad, None);
    let mut grad_err: f64 = 0.0;
    let mut scale: f64 = 0.0;
    for (i, (w, bias)) in vars.iter().enumerate() {
        let gw: Vec<f64> = grads
            .get(w.as_tensor())
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1()
            .unwrap();
        let gb: Vec<f64> = grads.get(bias.as_tensor()).unwrap().to_vec1().unwrap();
        for (a, e) in grad[mlp.weight_range(i)].iter().zip(&gw) {
            grad_err = grad_err.max((a - e).abs());
            scale = scale.max(e.abs());
        }
        for (a, e) in grad[mlp.bias_range(i)].iter().zip(&gb) {
            grad_err = grad_err.max((a - e).abs());
        }
    }
    eprintln!(
        "vs candle (f64): forward max abs diff {fwd_err:e}, gradient max abs diff {grad_err:e} (largest gradient {scale:.2})"
    );
    assert!(
        fwd_err < 1e-12,
        "forward differs from candle by {fwd_err:e}"
    );
    assert!(
        grad_err < 1e-10 * scale.max(1.0),
        "gradient differs from candle by {grad_err:e}"
    );
}

#[test]
fn orthogonal_init_is_orthogonal_with_gains() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let mlp = Mlp::new(&[3, 64, 64, 2], Init::policy(), &mut rng);
    let gains = [2.0f64.sqrt(), 2.0f64.sqrt(), 0.01];
    for (i, g) in gains.iter().enumerate() {
        let w = mlp.weight(i);
        // The smaller Gram matrix is g² I.
        let gram = if w.nrows() <= w.ncols() {
            w.dot(&w.t())
        } else {
            w.t().dot(&w)
        };
        let n = gram.nrows();
        let eye = Array2::<f64>::eye(n) * (g * g);
        let err = (&gram - &eye).mapv(f64::abs).fold(0.0f64, |a, &b| a.max(b));
        assert!(
            err < 1e-12 * g * g * 10.0,
            "layer {i}: WWᵀ − g²I max {err:e}"
        );
        assert!(mlp.bias(i).iter().all(|&b| b == 0.0));
    }
    // Seeded: the same seed gives the same network, another seed another one.
    let again = Mlp::new(
        &[3, 64, 64, 2],
        Init::policy(),
        &mut ChaCha8Rng::seed_from_u64(6),
    );
    assert_eq!(mlp, again);
    let other = Mlp::new(
        &[3, 64, 64, 2],
        Init::policy(),
        &mut ChaCha8Rng::seed_from_u64(7),
    );
    assert_ne!(mlp, other);
    // torch-default uniform init stays within ±1/√fan_in.
    let u = Mlp::new(&[16, 4], Init::Uniform, &mut rng);
    assert!(u.params().iter().all(|p| p.abs() <= 0.25));
    assert!(u.params().iter().any(|p| p.abs() > 0.2));
}

#[test]
fn adam_follows_torch_update_and_clips() {
    // Reference: torch.optim.Adam's update written out with scalars, on f(p) = Σ a_k p_k² / 2.
    let a = [1.0, 10.0, 0.1];
    let cfg = AdamConfig {
        lr: 0.05,
        ..AdamConfig::default()
    };
    let mut adam = Adam::new(3, cfg);
    let mut p = vec![1.0, -2.0, 3.0];
    let mut pr = p.clone();
    let (mut m, mut v) = ([0.0; 3], [0.0; 3]);
    for t in 1..=50 {
        let mut g: Vec<f64> = p.iter().zip(&a).map(|(x, a)| a * x).collect();
        adam.step(&mut p, &mut g);
        for k in 0..3 {
            let g = a[k] * pr[k];
            m[k] = 0.9 * m[k] + 0.1 * g;
            v[k] = 0.999 * v[k] + 0.001 * g * g;
            let mh = m[k] / (1.0 - 0.9f64.powi(t));
            let vh = v[k] / (1.0 - 0.999f64.powi(t));
            // torch: denom = sqrt(v)/sqrt(bc2) + eps, step = lr/bc1
            let _ = vh;
            let denom = v[k].sqrt() / (1.0 - 0.999f64.powi(t)).sqrt() + 1e-8;
            pr[k] -= 0.05 * mh / denom;
        }
        for k in 0..3 {
            assert!((p[k] - pr[k]).abs() < 1e-14, "step {t} coord {k}");
        }
    }
    assert_eq!(adam.steps(), 50);
    // It minimises.
    assert!(p.iter().all(|x| x.abs() < 1.0));

    // Clipping: the gradient is rescaled to norm max/(norm+1e-6)·norm.
    let mut adam = Adam::new(
        2,
        AdamConfig {
            max_grad_norm: Some(0.5),
            ..AdamConfig::default()
        },
    );
    let mut g = vec![3.0, 4.0];
    let norm = adam.step(&mut [0.0, 0.0], &mut g);
    assert_eq!(norm, 5.0);
    let coef = 0.5 / (5.0 + 1e-6);
    assert!((g[0] - 3.0 * coef).abs() < 1e-15 && (g[1] - 4.0 * coef).abs() < 1e-15);
    let mut small = vec![0.1, 0.1];
    adam.step(&mut [0.0, 0.0], &mut small);
    assert_eq!(small, vec![0.1, 0.1]);

    adam.set_lr(1e-3);
    assert_eq!(adam.config.lr, 1e-3);
    assert_eq!(linear_schedule(3e-4, 0, 10), 3e-4);
    assert!((linear_schedule(3e-4, 5, 10) - 1.5e-4).abs() < 1e-18);
    let _ = Array1::<f64>::zeros(1);
}

/// The input-gradient penalty ½ Σ c_r ‖∇_x z(x_r)‖²: its value against central differences
/// of the network in x, its parameter gradient (double backpropagation) against central
/// differences of that value in θ, on a three-layer net in tanh's curved region.
#[test]
fn input_grad_penalty_matches_finite_differences() {
    let (mut mlp, mut rng) = net(&[3, 5, 4, 1], 11);
    let x = randn(&mut rng, (6, 3));
    let c: Vec<f64> = (0..6).map(|r| 0.3 + 0.2 * r as f64).collect();
    let mut ws = mlp.workspace();
    let mut grad = vec![0.0; mlp.n_params()];
    let p = mlp.input_grad_penalty(x.view(), &c, &mut ws, &mut grad);

    let eps = 1e-5;
    let mut p_fd = 0.0;
    for r in 0..x.nrows() {
        let mut sq = 0.0;
        for j in 0..x.ncols() {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[[r, j]] += eps;
            xm[[r, j]] -= eps;
            let d = (mlp.predict(xp.view())[[r, 0]] - mlp.predict(xm.view())[[r, 0]]) / (2.0 * eps);
            sq += d * d;
        }
        p_fd += 0.5 * c[r] * sq;
    }
    assert!(
        (p - p_fd).abs() <= 1e-8 * (1.0 + p.abs()),
        "P {p} vs {p_fd}"
    );

    let theta = mlp.params().to_vec();
    let mut scratch = vec![0.0; mlp.n_params()];
    let mut value = |mlp: &mut Mlp, th: &[f64]| {
        mlp.set_params(th);
        scratch.fill(0.0);
        mlp.input_grad_penalty(x.view(), &c, &mut ws, &mut scratch)
    };
    let mut worst: f64 = 0.0;
    for k in 0..theta.len() {
        let (mut tp, mut tm) = (theta.clone(), theta.clone());
        tp[k] += eps;
        tm[k] -= eps;
        let d = (value(&mut mlp, &tp) - value(&mut mlp, &tm)) / (2.0 * eps);
        worst = worst.max((d - grad[k]).abs() / (1.0 + d.abs()));
    }
    assert!(worst <= 1e-7, "worst relative error {worst:e}");
    // The last layer's bias does not move an input gradient.
    assert_eq!(grad[grad.len() - 1], 0.0);
    // It adds to `grad`.
    let mut twice = grad.clone();
    mlp.set_params(&theta);
    mlp.input_grad_penalty(x.view(), &c, &mut mlp.workspace(), &mut twice);
    for (a, b) in twice.iter().zip(&grad) {
        assert!((a - 2.0 * b).abs() <= 1e-12 * (1.0 + b.abs()));
    }
}

/// The identity batch (one-hot rows, never built) gives what the dense identity matrix
/// gives: the same outputs, parameter gradient, input gradient and tangent, bit for bit.
#[test]
fn identity_batch_equals_the_dense_identity() {
    let (mlp, mut rng) = net(&[7, 5, 3, 2], 11);
    let eye = Array2::<f64>::eye(7);
    let dout = randn(&mut rng, (7, 2));
    let v = randv(&mut rng, mlp.n_params());
    let (mut ws_d, mut ws_i) = (mlp.workspace(), mlp.workspace());
    let y_d = mlp.forward(eye.view(), &mut ws_d).to_owned();
    let y_i = mlp.forward_identity(&mut ws_i).to_owned();
    assert_eq!(y_d, y_i);
    let (mut g_d, mut g_i) = (vec![0.0; mlp.n_params()], vec![0.0; mlp.n_params()]);
    let (mut dx_d, mut dx_i) = (Array2::zeros((7, 7)), Array2::zeros((7, 7)));
    mlp.vjp(&mut ws_d, dout.view(), &mut g_d, Some(dx_d.view_mut()));
    mlp.vjp(&mut ws_i, dout.view(), &mut g_i, Some(dx_i.view_mut()));
    assert_eq!(g_d, g_i);
    assert_eq!(dx_d, dx_i);
    assert_eq!(
        mlp.jvp(&mut ws_d, &v).to_owned(),
        mlp.jvp(&mut ws_i, &v).to_owned()
    );
    // The same workspace serves a dense batch afterwards.
    let x = randn(&mut rng, (4, 7));
    assert_eq!(
        mlp.forward(x.view(), &mut ws_i).to_owned(),
        mlp.predict(x.view())
    );
}
