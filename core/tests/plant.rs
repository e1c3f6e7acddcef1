//! A plan run on another arm (`plant`), its rest-point equilibrium, and the
//! linearised drift of that rest point per attachment error
//! (docs/model.md §19).

use musculoplan_api::{ArmSpec, Method, PlanRequest, PlanResponse, Simulate, SimulateOptions};
use musculoplan_core::equilibrium::{self, ATTACHMENT_COORDINATES};
use musculoplan_core::planner::{self, Model, defaults};
use musculoplan_core::scenarios;
use nalgebra::{SVector, Vector2, Vector6};

/// SplitMix64, with Box–Muller normals: deterministic and dependency-free.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in (0, 1].
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (a, b) = (self.uniform(), self.uniform());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }
    fn normals(&mut self) -> SVector<f64, ATTACHMENT_COORDINATES> {
        SVector::from_fn(|_, _| self.normal())
    }
}

/// The default arm with attachment coordinate `4j + c` moved by `dp[4j + c]`
/// (origin x, y, insertion x, y of muscle j).
fn perturbed(dp: &SVector<f64, ATTACHMENT_COORDINATES>) -> ArmSpec {
    let mut spec = defaults();
    for (j, m) in spec.muscles.as_mut().unwrap().iter_mut().enumerate() {
        for c in 0..2 {
            m.origin.at[c] += dp[4 * j + c];
            m.insertion.at[c] += dp[4 * j + 2 + c];
        }
    }
    spec
}

fn request(name: &str, method: Method) -> PlanRequest {
    PlanRequest {
        method,
        simulate: Some(Simulate::Enabled(false)),
        ..scenarios::get(name).unwrap()
    }
}

fn plan(req: &PlanRequest) -> PlanResponse {
    planner::plan(req).unwrap_or_else(|e| panic!("{e}"))
}

/// The linearised drift `J K⁻¹ S(v)` of a plan, from the library.
fn sensitivity_of(p: &PlanResponse) -> equilibrium::Sensitivity {
    let model = Model::paper();
    equilibrium::sensitivity(
        &model.arm,
        &model.muscles,
        &Vector2::from(p.goal_joint),
        &Vector6::from(p.tension),
    )
    .expect("stable goal")
}

#[test]
fn linearised_drift_matches_rest_points_of_perturbed_plants() {
    let mut rng = Rng(0x5eed_0001);
    for name in ["fig4", "table3-a", "table3-e"] {
        for method in [Method::Conventional, Method::Shaped] {
            let req = request(name, method);
            let base = plan(&req);
            let s = sensitivity_of(&base);
            assert_eq!(base.sensitivity.drift_per_mm, Some(s.drift_per_mm));
            let d = rng.normals().normalize();
            let linear = s.matrix * d;
            let goal = Model::paper().arm.forward(&Vector2::from(base.goal_joint));
            let mut errors = Vec::new();
            for h in [1e-4, 1e-5, 1e-6] {
                let p = plan(&PlanRequest {
                    plant: Some(perturbed(&(d * h))),
                    ..req.clone()
                });
                // The plan itself is made on `arm`, whatever the plant.
                assert_eq!(p.tension, base.tension);
                let rest = p.plant_equilibrium.expect("rest point");
                assert!(rest.stable);
                let shift = (Vector2::from(rest.point) - goal) / h;
                errors.push((shift - linear).norm() / linear.norm());
            }
            eprintln!("{name} {method:?}: |ratio − 1| at h = 1e-4, 1e-5, 1e-6: {errors:?}");
            assert!(errors[2] < 1e-3, "{name} {method:?}: {errors:?}");
            assert!(errors[1] < errors[0], "{name} {method:?}: {errors:?}");
        }
    }
}

#[test]
fn drift_per_mm_is_the_rms_drift_of_gaussian_attachment_errors() {
    let mut rng = Rng(0x5eed_0002);
    let sigma = 1e-3;
    for method in [Method::Conventional, Method::Shaped] {
        let p = plan(&request("fig4", method));
        let s = sensitivity_of(&p);
        let n = 2000;
        let mean = (0..n)
            .map(|_| (s.matrix * (rng.normals() * sigma)).norm_squared())
            .sum::<f64>()
            / n as f64;
        let expected = (p.sensitivity.drift_per_mm.unwrap() * sigma / 1e-3).powi(2);
        assert!(
            (mean / expected - 1.0).abs() < 0.1,
            "{method:?}: mean {mean:e} vs {expected:e}"
        );
        let shares = p.sensitivity.muscles.unwrap();
        assert!(
            (shares.iter().sum::<f64>() - 1.0).abs() < 1e-12,
            "{shares:?}"
        );
        assert!(shares.iter().all(|&x| (0.0..=1.0).contains(&x)));
    }
}

#[test]
fn the_arm_itself_as_plant_changes_nothing_but_the_equilibrium_field() {
    for method in [Method::Conventional, Method::Shaped] {
        let req = PlanRequest {
            method,
            ..scenarios::get("fig4").unwrap()
        };
        let without = plan(&req);
        let with = plan(&PlanRequest {
            plant: Some(defaults()),
            ..req.clone()
        });
        let json = serde_json::to_value(&without).unwrap();
        assert!(json.get("plant_equilibrium").is_none());
        assert!(json["sensitivity"]["drift_per_mm"].is_f64());
        let (a, b) = (without.simulation.unwrap(), with.simulation.unwrap());
        assert!(a.t == b.t && a.theta == b.theta && a.x == b.x, "simulation");
        let (ma, mb) = (without.metrics.unwrap(), with.metrics.unwrap());
        // Bit for bit, NaN-free: compare the bits themselves.
        let bits = |m: &musculoplan_api::Metrics| {
            [
                m.final_error,
                m.settling_time.unwrap(),
                m.max_deviation,
                m.rms_path_error,
                m.peak_speed,
                m.final_speed,
            ]
            .map(f64::to_bits)
        };
        assert_eq!(bits(&ma), bits(&mb));
        assert_eq!(ma, mb);
        assert_eq!(without.sensitivity, with.sensitivity);
        assert!(without.plant_equilibrium.is_none());
        let rest = with.plant_equilibrium.unwrap();
        assert!(rest.stable);
        assert!((Vector2::from(rest.point) - Vector2::from(req.goal)).norm() < 1e-12);
    }
}

#[test]
fn on_a_perturbed_plant_the_arm_comes_to_rest_at_the_plant_equilibrium() {
    let mut rng = Rng(0x5eed_0003);
    for (name, method) in [
        ("fig4", Method::Conventional),
        ("fig4", Method::Shaped),
        ("table3-c", Method::Conventional),
    ] {
        let dp = rng.normals() * 0.5e-3;
        let req = PlanRequest {
            method,
            plant: Some(perturbed(&dp)),
            simulate: Some(Simulate::Options(SimulateOptions {
                duration: 20.0,
                dt: 0.01,
                ..SimulateOptions::default()
            })),
            ..scenarios::get(name).unwrap()
        };
        let p = plan(&req);
        let rest = p.plant_equilibrium.expect("rest point");
        assert!(rest.stable, "{name} {method:?}");
        let sim = p.simulation.unwrap();
        let last = Vector2::from(*sim.x.last().unwrap());
        let gap = (last - Vector2::from(rest.point)).norm();
        let goal = Vector2::from(req.goal);
        let miss = (Vector2::from(rest.point) - goal).norm();
        eprintln!(
            "{name} {method:?}: rest point {:.2} mm from the goal, run ends {:.2e} mm from it",
            miss * 1e3,
            gap * 1e3
        );
        assert!(gap < 1e-4, "{name} {method:?}: {gap:e} m");
        // The attachment errors really moved the rest point.
        assert!(miss > 1e-3, "{name} {method:?}: {miss:e} m");
        // The simulation starts at the plant's IK of the start, and the
        // metrics measure against the requested goal.
        assert!((Vector2::from(sim.x[0]) - Vector2::from(req.start)).norm() < 1e-12);
        let m = p.metrics.unwrap();
        assert!((m.final_error - (last - goal).norm()).abs() < 1e-15);
    }
}

#[test]
fn plant_input_is_validated_like_arm() {
    let fig4 = scenarios::get("fig4").unwrap();
    let with_plant = |plant: serde_json::Value| {
        let mut req = serde_json::to_value(&fig4).unwrap();
        req["plant"] = plant;
        let req: PlanRequest = serde_json::from_value(req).unwrap();
        planner::plan(&req).unwrap_err()
    };
    let mut links = serde_json::to_value(defaults().links).unwrap();
    links[0]["mass"] = serde_json::json!(-1.0);
    let e = with_plant(serde_json::json!({ "links": links }));
    assert_eq!(e.field.as_deref(), Some("plant.links[0].mass"), "{e}");
    let e = with_plant(serde_json::json!({ "muscles": [] }));
    assert_eq!(e.field.as_deref(), Some("plant.muscles"), "{e}");
    let mut muscles = serde_json::to_value(defaults().muscles).unwrap();
    muscles[2]["origin"]["body"] = serde_json::json!(0);
    let e = with_plant(serde_json::json!({ "muscles": muscles }));
    assert_eq!(e.field.as_deref(), Some("plant.muscles[2]"), "{e}");
    let e = with_plant(serde_json::json!({ "elbow": "negative" }));
    assert_eq!(e.field.as_deref(), Some("plant.elbow"), "{e}");
    // Fig. 4's start, 0.447 m from the shoulder, is out of a short plant's reach.
    let mut short = serde_json::to_value(defaults().links).unwrap();
    short[0]["length"] = serde_json::json!(0.2);
    short[0]["com"] = serde_json::json!(0.1);
    let e = with_plant(serde_json::json!({ "links": short }));
    assert_eq!(e.field.as_deref(), Some("plant"), "{e}");
    assert_eq!(e.code.as_str(), "unreachable");
    assert!(e.message.contains("start"), "{e}");
}

/// The table of docs/model.md §19 (`cargo test -p musculoplan-core --test
/// plant drift_of_the_presets -- --nocapture` prints it).
#[test]
fn drift_of_the_presets() {
    eprintln!("| preset | conventional [mm/mm] | shaped [mm/mm] | shaped / conventional |");
    eprintln!("|---|---|---|---|");
    for (name, _) in scenarios::all() {
        let drift = |method| {
            plan(&request(&name, method))
                .sensitivity
                .drift_per_mm
                .expect("every preset goal is stable under both methods")
        };
        let (c, s) = (drift(Method::Conventional), drift(Method::Shaped));
        eprintln!(
            "| {name} | {:.1} | {:.1} | {:.2} |",
            c * 1e3,
            s * 1e3,
            s / c
        );
        assert!(c > 0.0 && s > 0.0);
    }
}
