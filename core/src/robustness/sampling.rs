//! Random plants for a Monte Carlo robustness study: a seeded generator
//! whose draws are the same on every run and platform, and the perturbation
//! of a nominal arm by Gaussian errors.
//!
//! The generator is SplitMix64 (Steele, Lea & Flood, 2014): integer
//! arithmetic only, so its 64-bit outputs are bit-exact everywhere. Normal
//! deviates come from Box–Muller with one deviate per pair of uniforms
//! (`√(−2 ln u₁)·cos(2π u₂)`): `ln` and `cos` are the platform's libm, so two
//! platforms agree to the last bit only where their libm does (glibc on
//! x86-64 and aarch64 do for these arguments in practice); the study's
//! statistics never depend on that last bit.

use musculoplan_api::{ArmSpec, LinkSpec};

/// SplitMix64: a 64-bit state advanced by a Weyl sequence and mixed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rng {
    state: u64,
}

impl Rng {
    /// A generator started at `seed`.
    pub fn new(seed: u64) -> Self {
        Rng { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform deviate in (0, 1]: never 0, so `ln` of it is finite.
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A standard normal deviate (Box–Muller, the cosine branch).
    pub fn gaussian(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// Standard deviations of the errors a real rig has against its model.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Perturbation {
    /// Each attachment coordinate (origin and insertion, x and y) \[m\].
    pub attachment: f64,
    /// Link masses, relative (0.1 = 10 %).
    pub mass: f64,
    /// Link inertias, relative.
    pub inertia: f64,
    /// Joint viscosities, relative.
    pub viscosity: f64,
    /// Link lengths \[m\]; the centre of gravity keeps its fraction of the length.
    pub length: f64,
}

/// The nominal arm with every parameter perturbed by an independent
/// Gaussian error of the given σ. `nominal` must be complete (links and
/// muscles given, as `Model::to_spec` writes them).
///
/// The draws are always made in the same order, whatever σ is zero: for
/// link 1 then link 2 — length, mass, inertia, viscosity; then for m1..m6 —
/// origin x, origin y, insertion x, insertion y (32 deviates per plant). A
/// zero σ therefore leaves its parameter bit-identical to the nominal one,
/// and the other parameters' draws do not move. A draw can make a parameter
/// invalid (a negative mass at large σ): the plant is returned as drawn and
/// the planner's validation says why, so the study reports it instead of
/// silently clipping it.
pub fn perturbed(nominal: &ArmSpec, p: &Perturbation, rng: &mut Rng) -> ArmSpec {
    let mut plant = nominal.clone();
    if let Some(links) = plant.links.as_mut() {
        for link in links.iter_mut() {
            *link = perturbed_link(link, p, rng);
        }
    }
    if let Some(muscles) = plant.muscles.as_mut() {
        for m in muscles.iter_mut() {
            for at in [&mut m.origin.at, &mut m.insertion.at] {
                at[0] += p.attachment * rng.gaussian();
                at[1] += p.attachment * rng.gaussian();
            }
        }
    }
    plant
}

fn perturbed_link(link: &LinkSpec, p: &Perturbation, rng: &mut Rng) -> LinkSpec {
    let length = link.length + p.length * rng.gaussian();
    let mass = link.mass * (1.0 + p.mass * rng.gaussian());
    let inertia = link.inertia * (1.0 + p.inertia * rng.gaussian());
    let viscosity = link.viscosity * (1.0 + p.viscosity * rng.gaussian());
    let com = if p.length == 0.0 {
        link.com
    } else {
        link.com * length / link.length
    };
    LinkSpec {
        mass,
        length,
        com,
        inertia,
        viscosity,
    }
}

/// Nearest-rank percentiles of a sample: `p50`, `p90`, `p99` and the maximum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Percentiles {
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest value.
    pub max: f64,
}

impl Percentiles {
    /// Percentiles of `values` (nearest rank: the smallest value with at
    /// least `q·n` values at or below it); `None` for an empty sample or one
    /// with a NaN.
    pub fn of(values: &[f64]) -> Option<Self> {
        if values.is_empty() || values.iter().any(|v| v.is_nan()) {
            return None;
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let rank = |q: f64| v[((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
        Some(Percentiles {
            p50: rank(0.5),
            p90: rank(0.9),
            p99: rank(0.99),
            max: v[v.len() - 1],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner;

    #[test]
    fn splitmix64_matches_the_reference_sequence() {
        // The published test vector of the reference implementation.
        let mut r = Rng::new(1_234_567);
        let got: Vec<u64> = (0..5).map(|_| r.next_u64()).collect();
        assert_eq!(
            got,
            [
                6_457_827_717_110_365_317,
                3_203_168_211_198_807_973,
                9_817_491_932_198_370_423,
                4_593_380_528_125_082_431,
                16_408_922_859_458_223_821
            ]
        );
    }

    #[test]
    fn gaussian_deviates_have_the_moments_of_a_standard_normal() {
        let mut r = Rng::new(7);
        let n = 200_000;
        let x: Vec<f64> = (0..n).map(|_| r.gaussian()).collect();
        let mean = x.iter().sum::<f64>() / n as f64;
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
        let kurt = x.iter().map(|v| (v - mean).powi(4)).sum::<f64>() / n as f64 / var.powi(2);
        // Standard errors at n = 2e5: mean 0.0022, variance 0.0032,
        // kurtosis 0.011; the bounds are five of them.
        assert!(mean.abs() < 0.011, "mean {mean}");
        assert!((var - 1.0).abs() < 0.016, "variance {var}");
        assert!((kurt - 3.0).abs() < 0.055, "kurtosis {kurt}");
        let within_1 = x.iter().filter(|v| v.abs() <= 1.0).count() as f64 / n as f64;
        assert!((within_1 - 0.682_689).abs() < 0.005, "{within_1}");
    }

    #[test]
    fn zero_sigma_leaves_the_nominal_arm_bit_identical() {
        let nominal = planner::defaults();
        let mut r = Rng::new(42);
        let plant = perturbed(&nominal, &Perturbation::default(), &mut r);
        assert_eq!(plant, nominal);
        // 32 deviates, 64 uniforms, were drawn all the same.
        let mut fresh = Rng::new(42);
        for _ in 0..64 {
            fresh.next_u64();
        }
        assert_eq!(r, fresh);
    }

    #[test]
    fn each_sigma_moves_only_its_parameters_with_the_same_draws() {
        let nominal = planner::defaults();
        let attach = Perturbation {
            attachment: 1e-3,
            ..Perturbation::default()
        };
        let mass = Perturbation {
            mass: 0.1,
            ..Perturbation::default()
        };
        let a = perturbed(&nominal, &attach, &mut Rng::new(3));
        let m = perturbed(&nominal, &mass, &mut Rng::new(3));
        assert_eq!(a.links, nominal.links);
        assert_ne!(a.muscles, nominal.muscles);
        assert_eq!(m.muscles, nominal.muscles);
        let (ln, lm) = (nominal.links.unwrap(), m.links.unwrap());
        for (n, p) in ln.iter().zip(&lm) {
            assert_ne!(n.mass, p.mass);
            assert_eq!(
                (n.length, n.com, n.inertia, n.viscosity),
                (p.length, p.com, p.inertia, p.viscosity)
            );
        }
        // The same seed gives the same plant.
        assert_eq!(perturbed(&nominal, &attach, &mut Rng::new(3)), a);
    }

    #[test]
    fn percentiles_are_nearest_rank() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        let p = Percentiles::of(&v).unwrap();
        assert_eq!((p.p50, p.p90, p.p99, p.max), (50.0, 90.0, 99.0, 100.0));
        let one = Percentiles::of(&[3.0]).unwrap();
        assert_eq!((one.p50, one.max), (3.0, 3.0));
        assert!(Percentiles::of(&[]).is_none());
        assert!(Percentiles::of(&[1.0, f64::NAN]).is_none());
    }
}
