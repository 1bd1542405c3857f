//! Running observation normalisation merges batches as the whole batch would.

// Index loops read like the formulas they check.
#![allow(clippy::needless_range_loop)]

mod common;

use common::*;
use irl_deep::policy::RunningObsNorm;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn running_norm_merges_like_the_whole_batch() {
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let data = randn(&mut rng, (300, 3)) * 2.0 + 5.0;
    let mut whole = RunningObsNorm::new(3);
    whole.update(data.view());
    let mut parts = RunningObsNorm::new(3);
    for (a, b) in [(0, 1), (1, 50), (50, 51), (51, 300)] {
        parts.update(data.slice(ndarray::s![a..b, ..]));
    }
    // The prior (mean 0, var 1, count 1e-4) acts as pseudo-data: the exact pooled moments.
    let c0 = 1e-4;
    for j in 0..3 {
        let col = data.column(j);
        let n = 300.0;
        let m = col.sum() / (n + c0);
        let sq = col.iter().map(|v| v * v).sum::<f64>() + c0 * 1.0;
        let var = sq / (n + c0) - m * m;
        assert!((whole.mean[j] - m).abs() < 1e-12);
        assert!((whole.var[j] - var).abs() < 1e-10);
        assert!((parts.mean[j] - whole.mean[j]).abs() < 1e-12);
        assert!((parts.var[j] - whole.var[j]).abs() < 1e-10);
    }
    assert!((parts.count - (300.0 + c0)).abs() < 1e-9);
    let f = whole.frozen();
    assert!((f.std[0] - (whole.var[0] + 1e-8).sqrt()).abs() < 1e-15);
    let z = f.apply(data.view());
    assert!(z.column(1).mean().unwrap().abs() < 1e-3);
    assert!((z.column(1).std(0.0) - 1.0).abs() < 1e-3);
}
