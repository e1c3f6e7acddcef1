//! What a study reads of its request, checked before any plan is made: the
//! methods it studies, the fields it refuses rather than ignore, and the
//! bound on each σ of `robustness.perturbation` (docs/model.md §20).
//!
//! One rule per field:
//! - `method` is always studied, as a plan of it would be (its own fields,
//!   `command_dt`, `terminal`, `k_e`, `max_sensitivity`, checked as by
//!   `POST /v1/plan`, so a field that method does not read is refused);
//! - `robustness.methods` omitted: `method`, then the default methods it is
//!   not ([`DEFAULT_METHODS`]); given: exactly those, each once, `method`
//!   among them. A method other than `method` takes the request's fields
//!   it reads (`planner::for_method`);
//! - `potential` is refused: a study draws no grid;
//! - `plant` and `simulate: false` are refused by the study itself.

use musculoplan_api::robustness::{PerturbationSpec, RobustnessSpec};
use musculoplan_api::{Method, PlanRequest};

use super::sampling::Perturbation;
use crate::error::{Error, ErrorCode, Num};
use crate::planner::Model;

/// The methods a study compares with the request's own when
/// `robustness.methods` is omitted.
pub const DEFAULT_METHODS: [Method; 2] = [Method::Conventional, Method::Shaped];

/// Largest relative σ of a link mass, inertia or joint viscosity. A
/// parameter falls to zero or below only at a 4σ draw (probability
/// 3.2·10⁻⁵ per parameter and plant), and such a plant is reported in
/// `failed`, not simulated.
pub const MAX_RELATIVE_SIGMA: f64 = 0.25;

/// Largest σ of an attachment coordinate or a link length, as a fraction
/// of the model's shortest link. The largest of a plant's 24 attachment
/// draws is about 2–3σ, so at the bound an attachment moves by up to about
/// 15 % of a link: several times the default arrangement's levers (10–20
/// mm, docs/model.md §6), a plant far from its model but still an arm; a
/// link reaches zero length only at a 20σ draw. Beyond it, a σ is a unit
/// mistake (millimetres sent as metres) or a different rig.
pub const MAX_LINK_FRACTION: f64 = 0.05;

/// The methods a study of `req` plans and runs, in order (the request's
/// own first when `robustness.methods` is omitted). Errors name
/// `robustness.methods`.
pub fn methods(req: &PlanRequest) -> Result<Vec<Method>, Error> {
    let Some(given) = req.robustness.as_ref().and_then(|s| s.methods.as_ref()) else {
        let mut out = vec![req.method];
        out.extend(DEFAULT_METHODS.iter().filter(|&&m| m != req.method));
        return Ok(out);
    };
    let refuse = |message: String| {
        Err(Error::field(
            ErrorCode::InvalidRequest,
            "robustness.methods",
            message,
        ))
    };
    if given.is_empty() {
        return refuse("name at least one method".into());
    }
    for (k, m) in given.iter().enumerate() {
        if given[..k].contains(m) {
            return refuse("each method at most once".into());
        }
    }
    if !given.contains(&req.method) {
        return refuse(format!(
            "must include the request's method `{}`: a study studies the request it is sent \
             (add it, or omit robustness.methods to study it beside the default methods)",
            name(req.method)
        ));
    }
    Ok(given.clone())
}

/// The request fields no studied method reads, refused with their name.
pub fn refuse_unused(req: &PlanRequest) -> Result<(), Error> {
    if req.potential.is_some() {
        return Err(Error::field(
            ErrorCode::InvalidRequest,
            "potential",
            "a study draws no potential grid (drop potential; POST /v1/potential computes it)",
        ));
    }
    Ok(())
}

/// The perturbation of `spec`, each σ finite, ≥ 0 and within its bound on
/// `model` ([`MAX_LINK_FRACTION`] of the shortest link for the attachments
/// and lengths, [`MAX_RELATIVE_SIGMA`] for the relative ones). Errors name
/// `robustness.perturbation.<σ>` and give the bound.
pub fn perturbation(spec: &RobustnessSpec, model: &Model) -> Result<Perturbation, Error> {
    let p: &PerturbationSpec = &spec.perturbation;
    let shortest = model.arm.links[0].length.min(model.arm.links[1].length);
    let by_link = MAX_LINK_FRACTION * shortest;
    let link_rule = || {
        format!(
            "{} % of the shortest link ({} m): {} m",
            Num(MAX_LINK_FRACTION * 100.0),
            Num(shortest),
            Num(rounded(by_link))
        )
    };
    let relative_rule = || format!("{} (relative, 0.1 = 10 %)", Num(MAX_RELATIVE_SIGMA));
    let sigmas: [(&str, f64, f64, &dyn Fn() -> String); 5] = [
        ("attachment", p.attachment, by_link, &link_rule),
        ("mass", p.mass, MAX_RELATIVE_SIGMA, &relative_rule),
        ("inertia", p.inertia, MAX_RELATIVE_SIGMA, &relative_rule),
        ("viscosity", p.viscosity, MAX_RELATIVE_SIGMA, &relative_rule),
        ("length", p.length, by_link, &link_rule),
    ];
    for (name, value, most, rule) in sigmas {
        let field = format!("robustness.perturbation.{name}");
        if !value.is_finite() {
            return Err(Error::field(
                ErrorCode::NotFinite,
                field,
                "must be a finite number",
            ));
        }
        if value < 0.0 {
            return Err(Error::field(
                ErrorCode::OutOfRange,
                field,
                format!("a standard deviation must be ≥ 0, got {}", Num(value)),
            ));
        }
        if value > most {
            return Err(Error::field(
                ErrorCode::OutOfRange,
                field,
                format!(
                    "must be at most {}, got {}: a larger σ draws plants that are no longer \
                     this arm (docs/model.md §20, \"Bounds on σ\")",
                    rule(),
                    Num(value)
                ),
            ));
        }
    }
    Ok(Perturbation {
        attachment: p.attachment,
        mass: p.mass,
        inertia: p.inertia,
        viscosity: p.viscosity,
        length: p.length,
    })
}

/// `x` to nine decimals, as a bound is written (0.01575, not
/// 0.015750000000000001).
fn rounded(x: f64) -> f64 {
    (x * 1e9).round() / 1e9
}

/// A method as the wire spells it.
fn name(m: Method) -> &'static str {
    match m {
        Method::Shaped => "shaped",
        Method::Conventional => "conventional",
        Method::Tracking => "tracking",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use musculoplan_api::robustness::RobustnessSpec;

    fn request(method: Method, methods: Option<Vec<Method>>) -> PlanRequest {
        PlanRequest {
            method,
            robustness: Some(RobustnessSpec {
                methods,
                ..RobustnessSpec::default()
            }),
            ..PlanRequest::new([0.2, 0.4], [-0.2, 0.2])
        }
    }

    #[test]
    fn omitted_methods_are_the_requests_then_the_defaults_others() {
        use Method::*;
        for (method, want) in [
            (Shaped, vec![Shaped, Conventional]),
            (Conventional, vec![Conventional, Shaped]),
            (Tracking, vec![Tracking, Conventional, Shaped]),
        ] {
            assert_eq!(methods(&request(method, None)).unwrap(), want);
        }
        // Without a `robustness` object the default study is the same.
        let bare = PlanRequest {
            method: Tracking,
            ..PlanRequest::new([0.2, 0.4], [-0.2, 0.2])
        };
        assert_eq!(
            methods(&bare).unwrap(),
            vec![Tracking, Conventional, Shaped]
        );
    }

    #[test]
    fn given_methods_are_studied_as_given_with_the_requests_among_them() {
        use Method::*;
        let r = request(Tracking, Some(vec![Shaped, Tracking]));
        assert_eq!(methods(&r).unwrap(), vec![Shaped, Tracking]);
        for (given, says) in [
            (vec![], "at least one"),
            (vec![Tracking, Tracking], "at most once"),
            (vec![Conventional, Shaped], "`tracking`"),
        ] {
            let e = methods(&request(Tracking, Some(given))).unwrap_err();
            assert_eq!(e.field.as_deref(), Some("robustness.methods"));
            assert!(e.message.contains(says), "{}", e.message);
        }
    }

    #[test]
    fn each_sigma_is_bounded_and_the_refusal_names_it_with_the_bound() {
        let model = Model::paper();
        let shortest = model.arm.links[0].length.min(model.arm.links[1].length);
        let at = |f: fn(&mut PerturbationSpec, f64), value: f64| {
            let mut spec = RobustnessSpec::default();
            f(&mut spec.perturbation, value);
            perturbation(&spec, &model)
        };
        type Set = fn(&mut PerturbationSpec, f64);
        let cases: [(&str, Set, f64); 5] = [
            (
                "attachment",
                |p, v| p.attachment = v,
                MAX_LINK_FRACTION * shortest,
            ),
            ("mass", |p, v| p.mass = v, MAX_RELATIVE_SIGMA),
            ("inertia", |p, v| p.inertia = v, MAX_RELATIVE_SIGMA),
            ("viscosity", |p, v| p.viscosity = v, MAX_RELATIVE_SIGMA),
            ("length", |p, v| p.length = v, MAX_LINK_FRACTION * shortest),
        ];
        for (name, set, most) in cases {
            assert!(at(set, most).is_ok(), "{name} at its bound");
            let e = at(set, most * 1.001).unwrap_err();
            assert_eq!(e.code, ErrorCode::OutOfRange);
            assert_eq!(
                e.field.as_deref(),
                Some(format!("robustness.perturbation.{name}").as_str())
            );
            assert!(
                e.message.contains(&Num(rounded(most)).to_string()),
                "{}",
                e.message
            );
            assert_eq!(
                at(set, f64::INFINITY).unwrap_err().code,
                ErrorCode::NotFinite
            );
        }
    }
}
