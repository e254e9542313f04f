//! Running observation normalisation, like stable-baselines3's `VecNormalize` (spec §5).

use serde::{Deserialize, Serialize};

/// Observations are clipped to ±this after normalisation.
pub const CLIP_OBS: f32 = 10.0;
const EPSILON: f64 = 1e-8;

/// Running mean and variance per dimension (Chan et al.'s parallel update), in f64.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObsNormalizer {
    /// Running mean.
    pub mean: Vec<f64>,
    /// Running variance.
    pub var: Vec<f64>,
    /// Number of samples seen (starting at 1e-4, as stable-baselines3).
    pub count: f64,
}

impl ObsNormalizer {
    /// A normaliser for `dim` values: mean 0, variance 1.
    pub fn new(dim: usize) -> Self {
        ObsNormalizer {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            count: 1e-4,
        }
    }

    /// Folds a batch of observations (row-major, `dim` per row) into the statistics.
    pub fn update(&mut self, batch: &[f32]) {
        let dim = self.mean.len();
        let n = (batch.len() / dim) as f64;
        if n == 0.0 {
            return;
        }
        for d in 0..dim {
            let column = batch.iter().skip(d).step_by(dim).map(|&v| f64::from(v));
            let batch_mean = column.clone().sum::<f64>() / n;
            let batch_var = column.map(|v| (v - batch_mean).powi(2)).sum::<f64>() / n;
            let delta = batch_mean - self.mean[d];
            let total = self.count + n;
            self.mean[d] += delta * n / total;
            let m2 =
                self.var[d] * self.count + batch_var * n + delta * delta * self.count * n / total;
            self.var[d] = m2 / total;
        }
        self.count += n;
    }

    /// Normalises observations in place: clip((x − mean) / √(var + 1e-8), ±10).
    pub fn normalize(&self, obs: &mut [f32]) {
        let dim = self.mean.len();
        for (i, v) in obs.iter_mut().enumerate() {
            let d = i % dim;
            let z = (f64::from(*v) - self.mean[d]) / (self.var[d] + EPSILON).sqrt();
            *v = (z as f32).clamp(-CLIP_OBS, CLIP_OBS);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn running_statistics_match_the_whole_sample() {
        let data: Vec<f32> = (0..300)
            .map(|i| ((i * 37) % 101) as f32 * 0.1 - 3.0)
            .collect();
        let mut norm = ObsNormalizer::new(3);
        for chunk in data.chunks(30) {
            norm.update(chunk);
        }
        for d in 0..3 {
            let col: Vec<f64> = data
                .iter()
                .skip(d)
                .step_by(3)
                .map(|&v| f64::from(v))
                .collect();
            let mean = col.iter().sum::<f64>() / col.len() as f64;
            let var = col.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / col.len() as f64;
            assert!((norm.mean[d] - mean).abs() < 1e-5, "mean {d}");
            assert!((norm.var[d] - var).abs() < 1e-4, "var {d}");
        }
        let mut x = vec![
            norm.mean[0] as f32 + 2.0 * norm.var[0].sqrt() as f32,
            1e6,
            -1e6,
        ];
        norm.normalize(&mut x);
        assert!((x[0] - 2.0).abs() < 1e-4 && x[1] == CLIP_OBS && x[2] == -CLIP_OBS);
    }
}
