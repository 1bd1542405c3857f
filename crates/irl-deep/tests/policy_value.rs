//! The value network's gradient against finite differences.

// Index loops read like the formulas they check.
#![allow(clippy::needless_range_loop)]

mod common;

use common::*;
use irl_deep::policy::ValueNet;
use ndarray::Array1;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn value_net_gradient() {
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    let vnet = ValueNet::new(4, &[8, 8], &mut rng);
    let x = randn(&mut rng, (10, 4));
    let target = Array1::from(randv(&mut rng, 10));
    let mut ws = vnet.net.workspace();
    let v = vnet.forward(x.view(), &mut ws).to_owned();
    assert_eq!(v.len(), 10);
    // MSE loss ½ Σ (v − target)²: dv = v − target.
    let dv = &v - &target;
    let mut g = vec![0.0; vnet.net.n_params()];
    vnet.backward(&mut ws, dv.view(), &mut g);
    let loss = |net: &ValueNet| {
        let mut ws = net.net.workspace();
        let v = net.forward(x.view(), &mut ws).to_owned();
        0.5 * (&v - &target).mapv(|e| e * e).sum()
    };
    let h = 1e-5;
    for k in (0..g.len()).step_by(7) {
        let mut n2 = vnet.clone();
        n2.net.params_mut()[k] += h;
        let up = loss(&n2);
        n2.net.params_mut()[k] -= 2.0 * h;
        let down = loss(&n2);
        assert!(((up - down) / (2.0 * h) - g[k]).abs() < 1e-7 * (1.0 + g[k].abs()));
    }
}
