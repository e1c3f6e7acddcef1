//! Calibration figures for the performance targets (docs/benchmarks.md):
//! `cargo bench --bench calibration`.
//!
//! Inputs: the default arm; the true arm is the default one with every
//! attachment coordinate off by σ = 1 mm (seed 1), measured at the rest
//! poses of a design with 0.1° of joint noise, as in
//! core/tests/calibration.rs.

use criterion::{Criterion, criterion_group, criterion_main};
use musculoplan::calibration::experiment::{self, DesignOptions, Region};
use musculoplan::calibration::fit::{self, FitOptions, Measurement, Noise, Observed};
use musculoplan::calibration::residual::PoseNoise;
use musculoplan::equilibrium::rest_point;
use musculoplan::planner::{self, Model};
use musculoplan::robustness::sampling::{Perturbation, Rng, perturbed};
use nalgebra::{Vector2, Vector6};
use std::hint::black_box;

fn options(count: usize) -> DesignOptions {
    DesignOptions {
        count,
        candidates: 2000,
        lower: Vector6::repeat(10.0),
        upper: Vector6::repeat(300.0),
        region: Region::PAPER,
        seed: 7,
        min_stiffness: 0.5,
        noise: PoseNoise::Joints(0.1_f64.to_radians()),
        prior_sigma: 0.002,
    }
}

fn design(c: &mut Criterion) {
    let model = Model::paper();
    let opts = options(24);
    let mut g = c.benchmark_group("calibration");
    g.sample_size(20);
    g.bench_function("design/24-of-2000", |b| {
        b.iter(|| experiment::design(black_box(&model), black_box(&opts)).expect("design"))
    });
    g.finish();
}

fn fits(c: &mut Criterion) {
    let model = Model::paper();
    let truth = Model::from_spec(Some(&perturbed(
        &planner::defaults(),
        &Perturbation {
            attachment: 1e-3,
            ..Perturbation::default()
        },
        &mut Rng::new(1),
    )))
    .expect("truth");
    // 40 rest poses: the design's tensions that come to a stable rest on
    // the truth, topped up from a second design.
    let sigma = 0.1_f64.to_radians();
    let mut noise = Rng::new(101);
    let mut measurements = Vec::new();
    for seed in [7, 8] {
        let chosen = experiment::design(
            &model,
            &DesignOptions {
                seed,
                ..options(40)
            },
        )
        .expect("design")
        .chosen;
        for c in chosen {
            let Ok(rest) = rest_point(&truth.arm, &truth.muscles, &c.tension, &c.theta) else {
                continue;
            };
            if rest.stable && measurements.len() < 40 {
                let e = Vector2::new(sigma * noise.gaussian(), sigma * noise.gaussian());
                measurements.push(Measurement {
                    tension: c.tension,
                    pose: Observed::Joints(rest.theta + e),
                });
            }
        }
    }
    assert_eq!(measurements.len(), 40);
    let opts = FitOptions {
        prior_sigma: 0.002,
        noise: Noise {
            joints: Some(sigma),
            point: None,
        },
    };
    c.bench_function("calibration/fit/40-poses", |b| {
        b.iter(|| fit::fit(black_box(&model), black_box(&measurements), &opts).expect("fit"))
    });
}

criterion_group!(calibration_benches, design, fits);
criterion_main!(calibration_benches);
