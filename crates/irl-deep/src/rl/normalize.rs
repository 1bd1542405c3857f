//! Running statistics for scaling rewards (SB3's `VecNormalize(norm_reward=True)`): rewards are
//! divided by the running standard deviation of the discounted return, which keeps value targets
//! of order one on MountainCar (−1 per step for 200 steps) and Pendulum (down to −16 per step).

/// Running mean and variance over a stream of batches (Chan et al.'s parallel update).
#[derive(Clone, Debug, PartialEq)]
pub struct RunningMeanStd {
    /// Running mean per coordinate.
    pub mean: Vec<f64>,
    /// Running variance per coordinate.
    pub var: Vec<f64>,
    /// Number of rows folded in (a prior of 1e-4 at the start).
    pub count: f64,
}

impl RunningMeanStd {
    /// Statistics of `dim` coordinates, starting at mean 0, variance 1 and a tiny prior count
    /// (as SB3, so the first batch almost replaces them).
    pub fn new(dim: usize) -> Self {
        RunningMeanStd {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            count: 1e-4,
        }
    }

    /// Fold in a batch of rows (`batch.len()` a multiple of the dimension).
    pub fn update(&mut self, batch: &[f64]) {
        let d = self.mean.len();
        if d == 0 || batch.is_empty() {
            return;
        }
        let n = (batch.len() / d) as f64;
        for j in 0..d {
            let col = batch.iter().skip(j).step_by(d);
            let m = col.clone().sum::<f64>() / n;
            let v = col.map(|x| (x - m) * (x - m)).sum::<f64>() / n;
            let delta = m - self.mean[j];
            let tot = self.count + n;
            self.mean[j] += delta * n / tot;
            let m2 = self.var[j] * self.count + v * n + delta * delta * self.count * n / tot;
            self.var[j] = m2 / tot;
        }
        self.count += n;
    }
}

/// Divides each environment's reward by the running std of its discounted return.
#[derive(Clone, Debug)]
pub struct RewardScaler {
    gamma: f64,
    returns: Vec<f64>,
    rms: RunningMeanStd,
    clip: f64,
    /// The divisor of the last `scale`.
    last_std: f64,
}

impl RewardScaler {
    /// A scaler for `n_envs` environments with discount `gamma`; scaled rewards are clipped
    /// to ±10.
    pub fn new(n_envs: usize, gamma: f64) -> Self {
        RewardScaler {
            gamma,
            returns: vec![0.0; n_envs],
            rms: RunningMeanStd::new(1),
            clip: 10.0,
            last_std: 1.0,
        }
    }

    /// A reward scaled as the last `scale` scaled its rewards (not folded into the statistics).
    pub fn scale_one(&self, r: f64) -> f64 {
        (r / self.last_std).clamp(-self.clip, self.clip)
    }

    /// Scale one vector step's rewards in place (`done[i]`: episode i ended at this step,
    /// by termination or truncation).
    pub fn scale(&mut self, rewards: &mut [f64], done: &[bool]) {
        for (ret, &r) in self.returns.iter_mut().zip(rewards.iter()) {
            *ret = *ret * self.gamma + r;
        }
        self.rms.update(&self.returns);
        let s = (self.rms.var[0] + 1e-8).sqrt();
        for r in rewards.iter_mut() {
            *r = (*r / s).clamp(-self.clip, self.clip);
        }
        self.last_std = s;
        for (ret, &d) in self.returns.iter_mut().zip(done) {
            if d {
                *ret = 0.0;
            }
        }
    }

    /// The current divisor.
    pub fn scale_factor(&self) -> f64 {
        (self.rms.var[0] + 1e-8).sqrt()
    }
}

impl crate::checkpoint::Stateful for RewardScaler {
    fn save_state(&self, key: &str, s: &mut crate::checkpoint::State) {
        s.put(&format!("{key}.returns"), &self.returns);
        s.put(&format!("{key}.last_std"), &[self.last_std]);
        self.rms.save_state(&format!("{key}.rms"), s);
    }
    fn load_state(&mut self, key: &str, s: &crate::checkpoint::State) -> irl::Result<()> {
        let n = self.returns.len();
        self.returns = s.finite(&format!("{key}.returns"), n)?.to_vec();
        self.last_std = s.finite(&format!("{key}.last_std"), 1)?[0];
        self.rms.load_state(&format!("{key}.rms"), s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn running_stats_match_the_whole_sample() {
        let xs: Vec<f64> = (0..60)
            .map(|i| ((i * 37 % 11) as f64) * 0.3 - 1.0)
            .collect();
        let mut rms = RunningMeanStd::new(2);
        rms.count = 0.0;
        rms.var = vec![0.0; 2];
        for chunk in xs.chunks(8) {
            rms.update(chunk);
        }
        for j in 0..2 {
            let col: Vec<f64> = xs.iter().skip(j).step_by(2).copied().collect();
            let m = col.iter().sum::<f64>() / col.len() as f64;
            let v = col.iter().map(|x| (x - m).powi(2)).sum::<f64>() / col.len() as f64;
            assert!((rms.mean[j] - m).abs() < 1e-12, "{} vs {m}", rms.mean[j]);
            assert!((rms.var[j] - v).abs() < 1e-12, "{} vs {v}", rms.var[j]);
        }
        assert_eq!(rms.count, 30.0);
    }

    #[test]
    fn rewards_are_divided_by_return_std() {
        let mut s = RewardScaler::new(2, 0.9);
        let mut r = vec![-1.0, -1.0];
        s.scale(&mut r, &[false, true]);
        // both returns −1 after one step: variance ≈ 0 so the divisor is ~1e-4 → clipped at −10
        assert_eq!(r, vec![-10.0, -10.0]);
        for _ in 0..200 {
            let mut r = vec![-1.0, -2.0];
            s.scale(&mut r, &[false, false]);
        }
        let f = s.scale_factor();
        let mut r = vec![-1.0, -2.0];
        s.scale(&mut r, &[false, false]);
        assert!(f > 1.0 && (r[0] * s.scale_factor() + 1.0).abs() < 1e-9);
    }
}
