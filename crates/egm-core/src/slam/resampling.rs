//! Weights and resampling: log-domain normalisation (eq. 10), the effective sample size
//! (eq. 9) and four resampling schemes.

use rand::Rng;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ResamplingScheme {
    /// N independent draws (the classic scheme of §3.2.1).
    Multinomial,
    /// One uniform offset, N evenly spaced pointers (lowest variance, O(N)).
    Systematic,
    /// One uniform draw inside each of N equal strata.
    Stratified,
    /// ⌊N·wᵢ⌋ copies of each, the rest drawn multinomially from the residuals.
    Residual,
}

/// Turns log weights into normalised weights, scaled by `gain` (w ∝ exp(gain·(l − l_max))).
pub fn normalize_log_weights(log_w: &[f64], gain: f64, out: &mut Vec<f64>) {
    let max = log_w.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    out.clear();
    out.extend(log_w.iter().map(|l| (gain * (l - max)).exp()));
    let sum: f64 = out.iter().sum();
    if !(sum.is_finite() && sum > 0.0) {
        let u = 1.0 / log_w.len() as f64;
        out.iter_mut().for_each(|w| *w = u);
    } else {
        out.iter_mut().for_each(|w| *w /= sum);
    }
}

/// N_eff = 1 / Σ wᵢ² for normalised weights.
pub fn effective_sample_size(w: &[f64]) -> f64 {
    1.0 / w.iter().map(|x| x * x).sum::<f64>()
}

/// Draws `n` parent indices from normalised weights `w`.
pub fn resample(scheme: ResamplingScheme, w: &[f64], n: usize, rng: &mut impl Rng) -> Vec<usize> {
    let mut out = Vec::with_capacity(n);
    let cumulative: Vec<f64> = w
        .iter()
        .scan(0.0, |acc, x| {
            *acc += x;
            Some(*acc)
        })
        .collect();
    let total = cumulative.last().copied().unwrap_or(1.0);
    let pick = |u: f64| {
        cumulative
            .partition_point(|&c| c <= u * total)
            .min(w.len() - 1)
    };
    match scheme {
        ResamplingScheme::Multinomial => {
            for _ in 0..n {
                out.push(pick(rng.gen::<f64>()));
            }
        }
        ResamplingScheme::Systematic => {
            let u0: f64 = rng.gen::<f64>() / n as f64;
            // One sweep: pointers are increasing.
            let mut j = 0;
            for k in 0..n {
                let u = (u0 + k as f64 / n as f64) * total;
                while j + 1 < w.len() && cumulative[j] <= u {
                    j += 1;
                }
                out.push(j);
            }
        }
        ResamplingScheme::Stratified => {
            for k in 0..n {
                out.push(pick((k as f64 + rng.gen::<f64>()) / n as f64));
            }
        }
        ResamplingScheme::Residual => {
            let mut residual = Vec::with_capacity(w.len());
            for (i, &wi) in w.iter().enumerate() {
                let copies = (n as f64 * wi / total).floor() as usize;
                out.extend(std::iter::repeat_n(i, copies));
                residual.push(n as f64 * wi / total - copies as f64);
            }
            let rest = n - out.len().min(n);
            if rest > 0 {
                let extra = resample(ResamplingScheme::Multinomial, &residual, rest, rng);
                out.extend(extra);
            }
            out.truncate(n);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn ess_of_uniform_is_n_and_of_degenerate_is_one() {
        assert!((effective_sample_size(&[0.25; 4]) - 4.0).abs() < 1e-12);
        assert!((effective_sample_size(&[1.0, 0.0, 0.0]) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn normalisation_survives_huge_log_weights() {
        let mut w = Vec::new();
        normalize_log_weights(&[-1e6, -1e6 + 1.0, -2e6], 1.0, &mut w);
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(w[1] > w[0] && w[2] == 0.0);
    }

    #[test]
    fn every_scheme_follows_the_weights() {
        let w = [0.1, 0.6, 0.3, 0.0];
        for scheme in [
            ResamplingScheme::Multinomial,
            ResamplingScheme::Systematic,
            ResamplingScheme::Stratified,
            ResamplingScheme::Residual,
        ] {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
            let idx = resample(scheme, &w, 10_000, &mut rng);
            assert_eq!(idx.len(), 10_000);
            let mut counts = [0usize; 4];
            idx.iter().for_each(|&i| counts[i] += 1);
            assert_eq!(counts[3], 0, "{scheme:?} drew a zero-weight particle");
            for k in 0..3 {
                let f = counts[k] as f64 / 10_000.0;
                assert!((f - w[k]).abs() < 0.03, "{scheme:?}: {f} vs {}", w[k]);
            }
        }
    }

    #[test]
    fn systematic_keeps_exact_proportions() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let idx = resample(
            ResamplingScheme::Systematic,
            &[0.5, 0.25, 0.25],
            4,
            &mut rng,
        );
        assert_eq!(idx, vec![0, 0, 1, 2]);
    }
}
