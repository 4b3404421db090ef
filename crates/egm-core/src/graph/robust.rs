//! Robust kernels for loop-closure constraints: a wrong closure pulls with a bounded
//! force (Huber) or a vanishing one (Cauchy) instead of a quadratic one. Applied as
//! iteratively reweighted least squares on the Mahalanobis distance `s` of a residual.

use crate::error::{EgmError, Result};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum RobustKernel {
    /// Plain least squares.
    None,
    /// Quadratic up to `delta` (in standard deviations), linear beyond.
    Huber { delta: f64 },
    /// ρ(s²) = c² ln(1 + s²/c²): the pull of a residual fades as it grows.
    Cauchy { c: f64 },
}

impl RobustKernel {
    /// The cost ρ(s²) of a residual of Mahalanobis distance `s`.
    pub fn cost(&self, s: f64) -> f64 {
        let s2 = s * s;
        match *self {
            RobustKernel::None => s2,
            RobustKernel::Huber { delta } => {
                if s <= delta {
                    s2
                } else {
                    2.0 * delta * s - delta * delta
                }
            }
            RobustKernel::Cauchy { c } => c * c * (s2 / (c * c)).ln_1p(),
        }
    }

    /// The IRLS weight ρ'(s²) by which the residual's information is scaled.
    pub fn weight(&self, s: f64) -> f64 {
        match *self {
            RobustKernel::None => 1.0,
            RobustKernel::Huber { delta } => {
                if s <= delta {
                    1.0
                } else {
                    delta / s
                }
            }
            RobustKernel::Cauchy { c } => 1.0 / (1.0 + s * s / (c * c)),
        }
    }

    pub fn validate(&self, field: &str) -> Result<()> {
        let v = match *self {
            RobustKernel::None => return Ok(()),
            RobustKernel::Huber { delta } => delta,
            RobustKernel::Cauchy { c } => c,
        };
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(EgmError::invalid(
                field,
                v,
                "kernel width must be finite and > 0",
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernels_agree_with_least_squares_near_zero_and_bound_the_pull() {
        for k in [
            RobustKernel::Huber { delta: 2.0 },
            RobustKernel::Cauchy { c: 2.0 },
        ] {
            assert!((k.cost(0.1) - 0.01).abs() < 1e-4);
            assert!((k.weight(0.1) - 1.0).abs() < 1e-2);
            // The pull s·w(s) of a far residual is bounded (Huber) or fades (Cauchy).
            assert!(100.0 * k.weight(100.0) <= 2.0 + 1e-9);
            assert!(k.cost(100.0) < RobustKernel::None.cost(100.0));
        }
        assert!(RobustKernel::Huber { delta: 0.0 }.validate("k").is_err());
        assert!(RobustKernel::Cauchy { c: f64::NAN }.validate("k").is_err());
    }
}
