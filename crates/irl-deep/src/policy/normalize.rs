//! Observation normalisation: the running statistics a trainer keeps, and the frozen
//! normaliser a policy file carries.

use ndarray::{Array2, ArrayView2, ArrayViewMut2, Axis};

/// Inputs are clipped to ±this after normalisation (spec §5, as SB3's VecNormalize).
pub const OBS_CLIP: f64 = 10.0;
/// Added to the running variance before the square root (SB3 / Gymnasium).
pub const OBS_VAR_EPS: f64 = 1e-8;

/// Running mean / variance of observations (parallel-merge form of Welford's update, as SB3's
/// `RunningMeanStd`: starts at mean 0, var 1, count 1e-4).
#[derive(Clone, Debug, PartialEq)]
pub struct RunningObsNorm {
    /// Running mean per coordinate.
    pub mean: Vec<f64>,
    /// Running variance per coordinate.
    pub var: Vec<f64>,
    /// Number of observations merged in (a prior of 1e-4 at the start).
    pub count: f64,
}

impl RunningObsNorm {
    /// Fresh statistics for `dim`-dimensional observations.
    pub fn new(dim: usize) -> Self {
        Self {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            count: 1e-4,
        }
    }

    /// Merge a batch `(n, dim)` of observations into the statistics.
    pub fn update(&mut self, obs: ArrayView2<'_, f64>) {
        let n = obs.nrows();
        if n == 0 {
            return;
        }
        assert_eq!(
            obs.ncols(),
            self.mean.len(),
            "RunningObsNorm: observation width"
        );
        let nb = n as f64;
        let tot = self.count + nb;
        for (j, col) in obs.axis_iter(Axis(1)).enumerate() {
            let bm = col.sum() / nb;
            let bv = col.iter().map(|x| (x - bm).powi(2)).sum::<f64>() / nb;
            let delta = bm - self.mean[j];
            let m2 = self.var[j] * self.count + bv * nb + delta * delta * self.count * nb / tot;
            self.mean[j] += delta * nb / tot;
            self.var[j] = m2 / tot;
        }
        self.count = tot;
    }

    /// The current statistics as a fixed normaliser (`std = √(var + 1e-8)`).
    pub fn frozen(&self) -> ObsNormalizer {
        ObsNormalizer {
            mean: self.mean.clone(),
            std: self.var.iter().map(|v| (v + OBS_VAR_EPS).sqrt()).collect(),
        }
    }
}

/// A fixed observation normaliser: `clip((obs − mean) / std, −10, 10)` (spec §5).
#[derive(Clone, Debug, PartialEq)]
pub struct ObsNormalizer {
    /// Mean subtracted, per coordinate.
    pub mean: Vec<f64>,
    /// Std divided by, per coordinate.
    pub std: Vec<f64>,
}

impl ObsNormalizer {
    /// Normalise a batch `(n, dim)` into `out` (same shape).
    pub fn apply_into(&self, obs: ArrayView2<'_, f64>, mut out: ArrayViewMut2<'_, f64>) {
        assert_eq!(
            obs.ncols(),
            self.mean.len(),
            "ObsNormalizer: observation width"
        );
        assert_eq!(obs.dim(), out.dim(), "ObsNormalizer: output shape");
        for (o, mut r) in obs.rows().into_iter().zip(out.rows_mut()) {
            for j in 0..o.len() {
                r[j] = ((o[j] - self.mean[j]) / self.std[j]).clamp(-OBS_CLIP, OBS_CLIP);
            }
        }
    }

    /// Normalise a batch into a new array.
    pub fn apply(&self, obs: ArrayView2<'_, f64>) -> Array2<f64> {
        let mut out = Array2::zeros(obs.dim());
        self.apply_into(obs, out.view_mut());
        out
    }
}
