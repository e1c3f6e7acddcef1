//! The arm of a request: its links, muscles and elbow branch, from and to
//! the wire's `ArmSpec` (defaults: Table 1 and docs/model.md §6).

use musculoplan_api::{ArmSpec, AttachmentSpec, Elbow, LinkSpec, MuscleSpec};
use nalgebra::Vector2;

use crate::arm::{Arm, ElbowBranch, Link};
use crate::error::{Error, ErrorCode};
use crate::muscles::{Arrangement, Attachment, Body, Muscle};

/// The arm, its muscles and the IK branch of one request.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// Links (Table 1).
    pub arm: Arm,
    /// Muscle arrangement (Table 2 / docs/model.md §6).
    pub muscles: Arrangement,
    /// Inverse-kinematics branch.
    pub branch: ElbowBranch,
}

impl Model {
    /// The paper's arm with the default arrangement.
    pub fn paper() -> Self {
        let arm = Arm::paper();
        Model {
            muscles: Arrangement::paper(arm.links[0].length),
            arm,
            branch: ElbowBranch::Positive,
        }
    }

    /// The model a request describes (defaults for whatever it omits).
    pub fn from_spec(spec: Option<&ArmSpec>) -> Result<Self, Error> {
        Self::from_spec_at(spec, "arm")
    }

    /// [`Model::from_spec`] of the request field `prefix` (`arm` or
    /// `plant`): errors name `prefix.links[0].mass`, `prefix.muscles[2]`, ...
    pub fn from_spec_at(spec: Option<&ArmSpec>, prefix: &str) -> Result<Self, Error> {
        let mut model = Model::paper();
        let Some(spec) = spec else {
            return Ok(model);
        };
        if let Some(links) = &spec.links {
            model.arm.links = links.map(|l| Link {
                mass: l.mass,
                length: l.length,
                com: l.com,
                inertia: l.inertia,
                viscosity: l.viscosity,
            });
            model.arm.validate().map_err(|e| {
                let field = match &e {
                    crate::error::ModelError::InvalidLink {
                        link, parameter, ..
                    } => {
                        format!("{prefix}.links[{link}].{parameter}")
                    }
                    _ => format!("{prefix}.links"),
                };
                Error::model(field, &e)
            })?;
            // The default elbow origin sits `a` back from the elbow: follow
            // the link length the request gives.
            model.muscles = Arrangement::paper(model.arm.links[0].length);
        }
        if let Some(muscles) = &spec.muscles {
            model.muscles = arrangement_from_spec(muscles, prefix)?;
        }
        model.branch = match spec.elbow.unwrap_or_default() {
            Elbow::Positive => ElbowBranch::Positive,
            Elbow::Negative => ElbowBranch::Negative,
        };
        Ok(model)
    }

    /// This model as a request would carry it.
    pub fn to_spec(&self) -> ArmSpec {
        let att = |a: &Attachment| AttachmentSpec {
            body: a.body as u8,
            at: [a.at[0], a.at[1]],
        };
        ArmSpec {
            links: Some(self.arm.links.map(|l| LinkSpec {
                mass: l.mass,
                length: l.length,
                com: l.com,
                inertia: l.inertia,
                viscosity: l.viscosity,
            })),
            muscles: Some(
                self.muscles
                    .muscles
                    .iter()
                    .map(|m| MuscleSpec {
                        name: m.name.clone(),
                        origin: att(&m.origin),
                        insertion: att(&m.insertion),
                    })
                    .collect(),
            ),
            elbow: Some(match self.branch {
                ElbowBranch::Positive => Elbow::Positive,
                ElbowBranch::Negative => Elbow::Negative,
            }),
        }
    }
}

fn arrangement_from_spec(muscles: &[MuscleSpec], prefix: &str) -> Result<Arrangement, Error> {
    if muscles.len() != 6 {
        return Err(Error::field(
            ErrorCode::InvalidArrangement,
            format!("{prefix}.muscles"),
            format!(
                "exactly six muscles m1..m6 are required, got {}",
                muscles.len()
            ),
        ));
    }
    let att = |j: usize, end: &str, a: &AttachmentSpec| {
        let body = Body::from_index(a.body).ok_or_else(|| {
            Error::field(
                ErrorCode::InvalidArrangement,
                format!("{prefix}.muscles[{j}].{end}.body"),
                format!(
                    "body must be 0 (base), 1 (link 1) or 2 (link 2), got {}",
                    a.body
                ),
            )
        })?;
        Ok(Attachment {
            body,
            at: Vector2::from(a.at),
        })
    };
    let mut out = Vec::with_capacity(6);
    for (j, m) in muscles.iter().enumerate() {
        out.push(Muscle {
            name: m.name.clone(),
            origin: att(j, "origin", &m.origin)?,
            insertion: att(j, "insertion", &m.insertion)?,
        });
    }
    let arrangement = Arrangement {
        muscles: out.try_into().map_err(|_| {
            Error::field(
                ErrorCode::InvalidArrangement,
                format!("{prefix}.muscles"),
                "six muscles",
            )
        })?,
    };
    arrangement
        .validate()
        .map_err(|e| muscle_error(prefix, &format!("{prefix}.muscles"), &e))?;
    Ok(arrangement)
}

/// A model error attributed to the muscle it names (`arm.muscles[j]`, or
/// `plant.muscles[j]` with `prefix` `plant`), or to `otherwise` when it
/// names none.
pub(super) fn muscle_error(prefix: &str, otherwise: &str, e: &crate::error::ModelError) -> Error {
    match e {
        crate::error::ModelError::InvalidMuscle { muscle, .. } => {
            Error::model(format!("{prefix}.muscles[{muscle}]"), e)
        }
        _ => Error::model(otherwise, e),
    }
}

/// The default arm (links, six muscles, elbow branch) exactly as a request
/// would carry it.
pub fn defaults() -> ArmSpec {
    Model::paper().to_spec()
}
