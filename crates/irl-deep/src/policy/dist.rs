//! A batch of action distributions: categorical over log-probabilities, or a diagonal
//! Gaussian with one log-std per dimension; log-probabilities, entropies, KL, sampling.

use ndarray::{Array1, Array2, ArrayView1, ArrayView2};
use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};

pub(super) const LN_2PI: f64 = 1.837_877_066_409_345_3;

/// A batch of action distributions (one per row of inputs).
#[derive(Clone, Debug, PartialEq)]
pub enum Dist {
    /// Categorical with the given log-probabilities `(batch, n)` (normalised logits).
    Categorical {
        /// Log-probabilities `(batch, n)`.
        log_probs: Array2<f64>,
    },
    /// Diagonal Gaussian with means `(batch, d)` and one log-std per dimension.
    Gaussian {
        /// Means `(batch, d)`.
        mean: Array2<f64>,
        /// Log std per dimension `(d,)`, shared by every row.
        log_std: Vec<f64>,
    },
}

/// Row-wise log-softmax, written into `out`.
pub(super) fn log_softmax_into(z: ArrayView1<'_, f64>, mut out: ndarray::ArrayViewMut1<'_, f64>) {
    let m = z.fold(f64::NEG_INFINITY, |a, &b| a.max(b));
    let lse = m + z.iter().map(|&x| (x - m).exp()).sum::<f64>().ln();
    for (o, &x) in out.iter_mut().zip(z.iter()) {
        *o = x - lse;
    }
}

impl Dist {
    /// Number of distributions in the batch.
    pub fn len(&self) -> usize {
        match self {
            Dist::Categorical { log_probs } => log_probs.nrows(),
            Dist::Gaussian { mean, .. } => mean.nrows(),
        }
    }
    /// Whether the batch is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// A categorical batch from raw logits `(batch, n)`.
    pub fn from_logits(logits: ArrayView2<'_, f64>) -> Self {
        let mut lp = Array2::zeros(logits.dim());
        for (z, o) in logits.rows().into_iter().zip(lp.rows_mut()) {
            log_softmax_into(z, o);
        }
        Dist::Categorical { log_probs: lp }
    }

    /// log π(a) per row; `acts` `(batch, act_dim)` (discrete: the index as f64).
    pub fn log_prob(&self, acts: ArrayView2<'_, f64>) -> Array1<f64> {
        assert_eq!(acts.nrows(), self.len(), "Dist::log_prob: batch size");
        match self {
            Dist::Categorical { log_probs } => Array1::from_iter(
                log_probs
                    .rows()
                    .into_iter()
                    .zip(acts.rows())
                    .map(|(lp, a)| lp[a[0] as usize]),
            ),
            Dist::Gaussian { mean, log_std } => Array1::from_iter(
                mean.rows()
                    .into_iter()
                    .zip(acts.rows())
                    .map(|(m, a)| gaussian_log_prob(m, a, log_std)),
            ),
        }
    }

    /// Entropy per row.
    pub fn entropy(&self) -> Array1<f64> {
        match self {
            Dist::Categorical { log_probs } => log_probs
                .rows()
                .into_iter()
                .map(|lp| -lp.iter().map(|&l| l.exp() * l).sum::<f64>())
                .collect(),
            Dist::Gaussian { mean, log_std } => {
                let h = gaussian_entropy(log_std);
                Array1::from_elem(mean.nrows(), h)
            }
        }
    }

    /// The most likely action per row: argmax (first on ties) or the mean (not clipped).
    pub fn mode(&self) -> Array2<f64> {
        match self {
            Dist::Categorical { log_probs } => {
                let mut a = Array2::zeros((log_probs.nrows(), 1));
                for (i, lp) in log_probs.rows().into_iter().enumerate() {
                    a[[i, 0]] = argmax(lp) as f64;
                }
                a
            }
            Dist::Gaussian { mean, .. } => mean.clone(),
        }
    }

    /// One action per row, drawn from `rng` row by row (so a seed fixes the draws).
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> Array2<f64> {
        match self {
            Dist::Categorical { log_probs } => {
                let mut a = Array2::zeros((log_probs.nrows(), 1));
                for (i, lp) in log_probs.rows().into_iter().enumerate() {
                    let u: f64 = rng.random();
                    let mut acc = 0.0;
                    let mut k = lp.len() - 1;
                    for (j, &l) in lp.iter().enumerate() {
                        acc += l.exp();
                        if u < acc {
                            k = j;
                            break;
                        }
                    }
                    a[[i, 0]] = k as f64;
                }
                a
            }
            Dist::Gaussian { mean, log_std } => {
                let mut a = mean.clone();
                for mut row in a.rows_mut() {
                    for (x, s) in row.iter_mut().zip(log_std) {
                        let z: f64 = StandardNormal.sample(rng);
                        *x += s.exp() * z;
                    }
                }
                a
            }
        }
    }

    /// KL(self ‖ other) per row. Panics if the kinds or shapes differ.
    pub fn kl(&self, other: &Dist) -> Array1<f64> {
        match (self, other) {
            (Dist::Categorical { log_probs: p }, Dist::Categorical { log_probs: q }) => {
                assert_eq!(p.dim(), q.dim(), "Dist::kl: shapes");
                p.rows()
                    .into_iter()
                    .zip(q.rows())
                    .map(|(lp, lq)| {
                        lp.iter()
                            .zip(lq.iter())
                            .map(|(&a, &b)| a.exp() * (a - b))
                            .sum::<f64>()
                    })
                    .collect()
            }
            (
                Dist::Gaussian {
                    mean: m0,
                    log_std: s0,
                },
                Dist::Gaussian {
                    mean: m1,
                    log_std: s1,
                },
            ) => {
                assert_eq!(m0.dim(), m1.dim(), "Dist::kl: shapes");
                m0.rows()
                    .into_iter()
                    .zip(m1.rows())
                    .map(|(a, b)| {
                        (0..a.len())
                            .map(|j| gaussian_kl_1d(a[j], s0[j], b[j], s1[j]))
                            .sum::<f64>()
                    })
                    .collect()
            }
            _ => panic!("Dist::kl: distributions of different kinds"),
        }
    }
}

/// log N(a; m, diag(e^{2s})).
pub(super) fn gaussian_log_prob(
    m: ArrayView1<'_, f64>,
    a: ArrayView1<'_, f64>,
    log_std: &[f64],
) -> f64 {
    let mut lp = 0.0;
    for j in 0..m.len() {
        let z = (a[j] - m[j]) * (-log_std[j]).exp();
        lp += -0.5 * z * z - log_std[j] - 0.5 * LN_2PI;
    }
    lp
}

/// Entropy of a diagonal Gaussian: Σ (s + ½ ln 2πe).
pub(super) fn gaussian_entropy(log_std: &[f64]) -> f64 {
    log_std.iter().map(|s| s + 0.5 * (LN_2PI + 1.0)).sum()
}

/// KL(N(m0, e^{2 s0}) ‖ N(m1, e^{2 s1})) in one dimension.
pub(super) fn gaussian_kl_1d(m0: f64, s0: f64, m1: f64, s1: f64) -> f64 {
    // ½(e^{2(s0−s1)} − 1) − (s0 − s1) with expm1: no cancellation for nearby distributions.
    let ds = s0 - s1;
    let d = (m0 - m1) * (-s1).exp();
    0.5 * (2.0 * ds).exp_m1() - ds + 0.5 * d * d
}

pub(super) fn argmax(x: ArrayView1<'_, f64>) -> usize {
    let mut best = 0;
    for (i, &v) in x.iter().enumerate() {
        if v > x[best] {
            best = i;
        }
    }
    best
}
