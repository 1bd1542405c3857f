//! One MCE / MaxEnt objective-and-gradient evaluation (backward soft recursion + forward
//! occupancy + feature counts) on n×n slip gridworlds, H = 50: the unit of work of every
//! likelihood learner. bench/learn_vs_imitation.py times it against Python's `imitation`
//! in one script.
//!
//! `cargo bench -p irl --bench learn`

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use std::hint::black_box;

use irl::NoProgress;
use irl::demos::{Teacher, sample, teacher_policy};
use irl::learn::maxent::MaxEnt;
use irl::learn::mce::Mce;
use irl::worlds::{GridReward, GridworldConfig, gridworld};

fn gradient(c: &mut Criterion) {
    let mut g = c.benchmark_group("gradient_h50");
    g.sample_size(20);
    for side in [32usize, 64, 128] {
        let m = gridworld(&GridworldConfig {
            size: side,
            slip: 0.2,
            reward: GridReward::Goal,
            horizon: Some(50),
            ..GridworldConfig::default()
        })
        .expect("gridworld");
        let r = m.reward.clone().expect("reward");
        let pol = teacher_policy(&m, &r, &Teacher::default()).expect("teacher");
        let demos = sample(&m, &pol, 100, 50, 0, None, true, &NoProgress).expect("demos");
        let theta = vec![0.1; m.n_states()];
        let mce = Mce::default();
        g.bench_with_input(BenchmarkId::new("mce", side), &side, |b, _| {
            b.iter(|| black_box(mce.objective(&m, &demos, &theta).expect("objective")))
        });
        let maxent = MaxEnt::default();
        g.bench_with_input(BenchmarkId::new("maxent", side), &side, |b, _| {
            b.iter(|| black_box(maxent.objective(&m, &demos, &theta).expect("objective")))
        });
    }
    g.finish();
}

criterion_group!(benches, gradient);
criterion_main!(benches);
