//! Outlying rest poses: measurements whose residual the declared noise
//! cannot explain (an encoder glitch, a wire that slipped, a pose that had
//! not settled), found by a robust fit and left out of the answer
//! (docs/calibration.md §4).
//!
//! Least squares cannot survive one: a pose 0.2 rad off at 0.1° of noise
//! costs `½ (0.2 / σ)² ≈ 6,600` at the right answer, while moving every
//! insertion onto its joint (zero moment arms, `W = 0`: every torque
//! balance of Eq. 12 met) costs only the prior's `½ ‖Δp / σ_p‖² ≈ 1,000`.
//! Cauchy's loss `ρ(r) = ½ c² ln(1 + r²/c²)` of the whitened residual
//! norm `r = ‖e_m‖` bounds what one pose can pull; minimised by
//! iteratively reweighted least squares (each pass weights pose m by
//! `ρ'(r)/r = 1/(1 + r²/c²)` at its reference model), the weighted cost at
//! the start of a pass is below `½ n c²` plus the prior's penalty, so the
//! fit can never descend to the collapse.

use std::fmt;

/// Cauchy's scale `c` in units of the declared noise σ: 95 % efficiency at
/// Gaussian noise.
pub const CAUCHY_SCALE: f64 = 2.385;

/// A pose is an outlier when its whitened residual exceeds this many σ of
/// the noise (× the residual scale, when the residuals are larger than the
/// declared noise): for Gaussian noise of two joints `P(‖e‖ > 5) =
/// e^(−12.5) ≈ 4·10⁻⁶` per pose.
pub const OUTLIER_SIGMAS: f64 = 5.0;

/// Median of `‖e‖` for `e ~ N(0, I₂)`: `√(2 ln 2)`.
const MEDIAN_NORM: f64 = 1.177_410_022_515_474_7;

/// The IRLS weight `ρ'(r)/r` of a whitened residual norm `r`.
pub fn cauchy_weight(r: f64) -> f64 {
    1.0 / (1.0 + (r / CAUCHY_SCALE).powi(2))
}

/// A measurement left out of the fit as an outlier.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outlier {
    /// Index of the measurement.
    pub index: usize,
    /// Its whitened residual norm `‖e_m‖` on the fitted model, in σ of the
    /// declared noise.
    pub residual: f64,
    /// The residual beyond which a pose is an outlier, in the same units.
    pub threshold: f64,
}

impl fmt::Display for Outlier {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "its residual on the fit of the other poses is {:.1} σ of the noise, beyond the \
             {:.1} σ noise explains: a misread pose or tension, or a pose that had not settled",
            self.residual, self.threshold
        )
    }
}

/// The outliers among whitened residual norms (`None`: a pose that is no
/// stable rest pose of the model, judged by the screening instead): those
/// above [`OUTLIER_SIGMAS`] × `max(1, s)`, with `s` the residual scale
/// `median(‖e_m‖) / √(2 ln 2)` — 1 when the noise is as declared, more
/// when it was understated.
pub fn outlying(norms: &[Option<f64>]) -> Vec<Outlier> {
    let mut known: Vec<f64> = norms.iter().flatten().copied().collect();
    if known.is_empty() {
        return Vec::new();
    }
    known.sort_by(f64::total_cmp);
    let n = known.len();
    let median = if n % 2 == 1 {
        known[n / 2]
    } else {
        0.5 * (known[n / 2 - 1] + known[n / 2])
    };
    let threshold = OUTLIER_SIGMAS * (median / MEDIAN_NORM).max(1.0);
    norms
        .iter()
        .enumerate()
        .filter_map(|(index, r)| {
            r.filter(|&r| r > threshold).map(|residual| Outlier {
                index,
                residual,
                threshold,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_threshold_follows_the_residual_scale_but_never_drops_below_the_declared_noise() {
        let mut norms: Vec<Option<f64>> = (0..39).map(|i| Some(0.5 + 0.02 * i as f64)).collect();
        norms.push(Some(6.0));
        norms.push(None);
        let out = outlying(&norms);
        assert_eq!(out.len(), 1);
        assert_eq!((out[0].index, out[0].threshold), (39, OUTLIER_SIGMAS));
        // Residuals three times the declared noise: the threshold scales.
        let scaled: Vec<Option<f64>> = norms.iter().map(|r| r.map(|r| 3.0 * r)).collect();
        let out = outlying(&scaled);
        assert_eq!(out.len(), 1);
        assert!(
            out[0].threshold > 2.0 * OUTLIER_SIGMAS,
            "{}",
            out[0].threshold
        );
        assert!(outlying(&[None, None]).is_empty());
        assert!(cauchy_weight(0.0) == 1.0 && cauchy_weight(100.0) < 1e-3);
    }
}
