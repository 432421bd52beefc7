//! Running observation normalisation: Welford's mean and variance over every observation seen,
//! applied as clip((x − mean)/std, ±clip).

use serde::{Deserialize, Serialize};

/// Running mean and variance per component (in f64, so long runs do not drift).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunningNorm {
    count: u64,
    mean: Vec<f64>,
    m2: Vec<f64>,
    /// Smallest standard deviation divided by (a component that never varied, such as a
    /// contact flag early on, is not blown up).
    pub min_std: f64,
    /// Normalised values are clipped to ±clip.
    pub clip: f64,
}

impl RunningNorm {
    /// For `n` components, with the floor `min_std` and the clip `clip`.
    pub fn new(n: usize, min_std: f64, clip: f64) -> Self {
        Self { count: 0, mean: vec![0.0; n], m2: vec![0.0; n], min_std, clip }
    }
    /// Observations seen.
    pub fn count(&self) -> u64 {
        self.count
    }
    /// Mean per component.
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }
    /// Standard deviation per component (population), floored at `min_std`.
    pub fn std(&self) -> Vec<f64> {
        self.m2
            .iter()
            .map(|m2| if self.count > 1 { (m2 / self.count as f64).sqrt().max(self.min_std) } else { 1.0 })
            .collect()
    }
    /// Sums of squared deviations per component (Welford's M₂).
    pub fn m2(&self) -> &[f64] {
        &self.m2
    }
    /// Set the statistics (a checkpoint's).
    pub(crate) fn restore(&mut self, count: u64, mean: &[f64], m2: &[f64]) {
        self.count = count;
        self.mean.copy_from_slice(mean);
        self.m2.copy_from_slice(m2);
    }
    /// Add one observation.
    pub fn update(&mut self, x: &[f64]) {
        self.count += 1;
        let n = self.count as f64;
        for ((m, m2), &x) in self.mean.iter_mut().zip(&mut self.m2).zip(x) {
            let d = x - *m;
            *m += d / n;
            *m2 += d * (x - *m);
        }
    }
    /// `out[i] = clip((x[i] − mean[i]) / std[i])` with today's statistics, as
    /// [`frozen`](Self::frozen)`().apply` computes it, without allocating.
    pub fn apply(&self, x: &[f64], out: &mut [f32]) {
        for (((o, &x), m), m2) in out.iter_mut().zip(x).zip(&self.mean).zip(&self.m2) {
            let s = if self.count > 1 { (m2 / self.count as f64).sqrt().max(self.min_std) } else { 1.0 };
            *o = ((x - m) / s).clamp(-self.clip, self.clip) as f32;
        }
    }
    /// The normaliser frozen at today's statistics.
    pub fn frozen(&self) -> FrozenNorm {
        FrozenNorm { mean: self.mean.clone(), std: self.std(), clip: self.clip }
    }
}

/// A fixed affine normalisation (what a saved policy carries).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrozenNorm {
    /// Subtracted.
    pub mean: Vec<f64>,
    /// Divided by.
    pub std: Vec<f64>,
    /// Clip of the result.
    pub clip: f64,
}

impl FrozenNorm {
    /// `out[i] = clip((x[i] − mean[i]) / std[i])` in f32.
    pub fn apply(&self, x: &[f64], out: &mut [f32]) {
        for (((o, &x), m), s) in out.iter_mut().zip(x).zip(&self.mean).zip(&self.std) {
            *o = ((x - m) / s).clamp(-self.clip, self.clip) as f32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn welford_matches_the_two_pass_formulas() {
        let xs: Vec<[f64; 2]> = (0..1000).map(|i| [1e6 + (i % 7) as f64, -(i as f64).sin()]).collect();
        let mut r = RunningNorm::new(2, 1e-8, 10.0);
        xs.iter().for_each(|x| r.update(x));
        for c in 0..2 {
            let m = xs.iter().map(|x| x[c]).sum::<f64>() / 1000.0;
            let v = xs.iter().map(|x| (x[c] - m).powi(2)).sum::<f64>() / 1000.0;
            assert!((r.mean()[c] - m).abs() < 1e-9 * m.abs().max(1.0));
            assert!((r.std()[c] - v.sqrt()).abs() < 1e-9);
        }
        let mut out = [0.0f32; 2];
        r.frozen().apply(&[1e9, r.mean()[1]], &mut out);
        assert_eq!(out, [10.0, 0.0]);
    }
}
