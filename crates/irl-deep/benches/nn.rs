//! MLP forward + backward (obs 8 → 64 → 64 → 2) at PPO-sized batches, and the policy's
//! Fisher-vector product at TRPO's batch of 2048; an off-policy critic's passes (Hopper's
//! 14 → 256 → 256 → 1, ReLU, batch 256) in f64 and f32, in floating-point operations per
//! second (criterion's "elem/s"), beside this CPU's f32 peak measured the same way.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use irl_deep::nn::{Activation, Init, Mlp, Precision};
use irl_deep::policy::{ActionSpace, Policy};
use ndarray::Array2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

fn randn(rng: &mut ChaCha8Rng, shape: (usize, usize)) -> Array2<f64> {
    Array2::from_shape_fn(shape, |_| StandardNormal.sample(rng))
}

fn forward_backward(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mlp = Mlp::new(&[8, 64, 64, 2], Init::policy(), &mut rng);
    let mut group = c.benchmark_group("mlp_forward_backward_8x64x64x2");
    for batch in [64usize, 2048, 4096] {
        let x = randn(&mut rng, (batch, 8));
        let dout = randn(&mut rng, (batch, 2));
        let mut ws = mlp.workspace();
        let mut grad = vec![0.0; mlp.n_params()];
        group.throughput(Throughput::Elements(batch as u64));
        group.bench_with_input(BenchmarkId::from_parameter(batch), &batch, |b, _| {
            b.iter(|| {
                mlp.forward(x.view(), &mut ws);
                mlp.vjp(&mut ws, dout.view(), &mut grad, None);
                black_box(grad[0])
            })
        });
    }
    group.finish();
}

fn fvp(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let batch = 2048;
    let mut group = c.benchmark_group("fisher_vector_product_b2048");
    for (name, space) in [
        ("categorical_8x64x64x4", ActionSpace::Discrete(4)),
        (
            "gaussian_8x64x64x2",
            ActionSpace::Continuous {
                low: vec![-1.0; 2],
                high: vec![1.0; 2],
            },
        ),
    ] {
        let pol = Policy::new(8, space, &[64, 64], 0.0, &mut rng);
        let x = randn(&mut rng, (batch, 8));
        let v: Vec<f64> = (0..pol.n_params())
            .map(|_| StandardNormal.sample(&mut rng))
            .collect();
        let mut out = vec![0.0; pol.n_params()];
        let mut fisher = pol.fisher(x.view());
        group.bench_function(name, |b| {
            b.iter(|| {
                fisher.apply(&v, &mut out);
                black_box(out[0])
            })
        });
    }
    group.finish();
}

/// Multiply-adds of a forward pass of `sizes` on one row.
fn macs(sizes: &[usize]) -> u64 {
    sizes.windows(2).map(|w| (w[0] * w[1]) as u64).sum()
}

/// A SAC critic update's passes: forward, then the parameters' and the input's gradients
/// (3 products per layer but the first's input gradient, ≈ 2 · 3 · MACs · batch FLOPs).
fn critic_256(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let (sizes, batch) = ([14usize, 256, 256, 1], 256usize);
    let flops = 6 * macs(&sizes) * batch as u64;
    let mut group = c.benchmark_group("critic_14x256x256x1_b256");
    group.throughput(Throughput::Elements(flops));
    for precision in [Precision::F64, Precision::F32] {
        let mlp = Mlp::new(&sizes, Init::Uniform, &mut rng)
            .with_activation(Activation::Relu)
            .with_precision(precision);
        let x = randn(&mut rng, (batch, 14));
        let dout = randn(&mut rng, (batch, 1));
        let mut ws = mlp.workspace();
        let mut grad = vec![0.0; mlp.n_params()];
        let mut dx = Array2::zeros((batch, 14));
        group.bench_function(format!("{precision:?}").to_lowercase(), |b| {
            b.iter(|| {
                mlp.forward(x.view(), &mut ws);
                mlp.vjp(&mut ws, dout.view(), &mut grad, Some(dx.view_mut()));
                black_box(grad[0])
            })
        });
    }
    group.finish();
}

/// The CPU's f32 multiply-add peak on one thread: independent fused multiply-adds on the
/// widest vectors it has (16 accumulators, enough to cover the latency), 2 FLOPs each.
fn fma_peak(c: &mut Criterion) {
    const N: u64 = 1 << 16;
    let lanes: u64 =
        if cfg!(target_arch = "x86_64") && std::arch::is_x86_feature_detected!("avx512f") {
            16
        } else {
            8
        };
    let mut group = c.benchmark_group("fma_peak_f32");
    group.throughput(Throughput::Elements(2 * N * 16 * lanes));
    group.bench_function(if lanes == 16 { "avx512" } else { "avx2" }, |b| {
        b.iter(|| black_box(fma_loop(black_box(N), lanes)))
    });
    group.finish();
}

/// `n` rounds of 16 independent vector FMAs: acc ← acc · m + a.
fn fma_loop(n: u64, lanes: u64) -> f32 {
    #[cfg(target_arch = "x86_64")]
    {
        if lanes == 16 {
            // SAFETY: lanes is 16 only when the CPU has AVX-512F (checked by the caller).
            return unsafe { fma_avx512(n) };
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU has AVX2 and FMA, checked just above.
            return unsafe { fma_avx2(n) };
        }
    }
    let _ = (n, lanes);
    0.0
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn fma_avx512(n: u64) -> f32 {
    use std::arch::x86_64::*;
    let (m, a) = (
        _mm512_set1_ps(black_box(0.999_999)),
        _mm512_set1_ps(black_box(1e-7)),
    );
    let mut acc = [_mm512_set1_ps(1.0); 16];
    for _ in 0..n {
        for v in acc.iter_mut() {
            *v = _mm512_fmadd_ps(*v, m, a);
        }
    }
    let mut s = _mm512_setzero_ps();
    for v in acc {
        s = _mm512_add_ps(s, v);
    }
    _mm512_reduce_add_ps(s)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn fma_avx2(n: u64) -> f32 {
    use std::arch::x86_64::*;
    let (m, a) = (
        _mm256_set1_ps(black_box(0.999_999)),
        _mm256_set1_ps(black_box(1e-7)),
    );
    let mut acc = [_mm256_set1_ps(1.0); 16];
    for _ in 0..n {
        for v in acc.iter_mut() {
            *v = _mm256_fmadd_ps(*v, m, a);
        }
    }
    let mut s = _mm256_setzero_ps();
    for v in acc {
        s = _mm256_add_ps(s, v);
    }
    let mut out = [0.0f32; 8];
    // SAFETY: `out` holds 8 f32, the width of the store.
    unsafe { _mm256_storeu_ps(out.as_mut_ptr(), s) };
    out.iter().sum()
}

criterion_group!(benches, forward_backward, fvp, critic_256, fma_peak);
criterion_main!(benches);
