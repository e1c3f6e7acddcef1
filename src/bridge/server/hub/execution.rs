//! Executions: a tension command (a constant target or a tracking
//! command) run on one rig. [`Runs::start`] validates the request against
//! the rig's limits and hands the session a [`Profile`]; the live record
//! ([`ExecShared`]) is shared with the session that streams it and
//! overlaid on the journal for reads; stopping asks the session for a
//! smooth release.

use std::sync::{Arc, Mutex};

use musculoplan_api::bridge::{ExecutionRequest, ExecutionState, ExecutionStatus};

use super::config::{FRAMES_PER_WATCHDOG, SLEW_HEADROOM};
use super::error::HubError;
use super::registry::Hub;
use super::runs::{Live, Runs};
use super::session::Command;
use super::{lock, unix_now};
use crate::bridge::server::credentials::Credential;
use crate::bridge::shared::profile::{Profile, ProfileError, ProfileSpec, Target};
use crate::bridge::shared::safety::LimitError;

/// Live record of one execution, shared by the hub and the session.
#[derive(Debug)]
pub struct ExecShared {
    pub(super) status: Mutex<ExecutionStatus>,
}

impl Live for ExecShared {
    type Status = ExecutionStatus;

    fn status(&self) -> ExecutionStatus {
        lock(&self.status).clone()
    }

    fn not_found(id: u64) -> HubError {
        HubError::NotFound { id }
    }
}

impl ExecShared {
    pub(super) fn update<T>(&self, f: impl FnOnce(&mut ExecutionStatus) -> T) -> T {
        f(&mut lock(&self.status))
    }
}

/// Refuses a rate too slow to feed the rig's watchdog
/// [`FRAMES_PER_WATCHDOG`] frames per timeout.
pub(super) fn check_rate(rate_hz: f64, watchdog_ms: u64) -> Result<(), HubError> {
    let min_rate = (FRAMES_PER_WATCHDOG * 1000.0 / watchdog_ms as f64).max(1.0);
    if rate_hz.is_nan() || rate_hz < min_rate {
        return Err(HubError::invalid(
            "rate_hz",
            format!(
                "{rate_hz} Hz is below {min_rate:.1} Hz: the rig's {watchdog_ms} ms watchdog needs a frame at least every {:.1} ms",
                watchdog_ms as f64 / FRAMES_PER_WATCHDOG
            ),
        ));
    }
    Ok(())
}

impl Runs<'_, ExecShared> {
    /// Starts an execution of `target` (the request's tension, its plan's
    /// tension or command, or its command) on the rig of `req`, for the
    /// operator credential `by`. `request` is the request body as the
    /// client sent it (for the journal, with `by`'s id).
    pub async fn start(
        &self,
        req: &ExecutionRequest,
        target: impl Into<Target>,
        request: String,
        by: &Credential,
    ) -> Result<ExecutionStatus, HubError> {
        self.hub
            .start_for(req, target.into(), request, by, None)
            .await
    }

    /// Asks the session to release the execution smoothly, for the
    /// operator credential `by`.
    pub async fn stop(&self, id: u64, by: &Credential) -> Result<ExecutionStatus, HubError> {
        by.require_operator()?;
        let Some(exec) = self.live(id) else {
            // Finished long ago (or never existed).
            return self.get(id).await;
        };
        let status = exec.status();
        if status.state.is_terminal() {
            return Ok(status);
        }
        if let Some((_, commands)) = self.hub.rig(&status.rig) {
            let _ = commands.send(Command::Stop {
                id,
                by: by.shared_id(),
            });
        }
        Ok(exec.status())
    }
}

impl Hub {
    /// Starts an execution: [`Runs::start`]'s, or one on behalf of
    /// `calibration` (one of its poses), which holds the rig against every
    /// other execution until it ends.
    pub(super) async fn start_for(
        &self,
        req: &ExecutionRequest,
        target: Target,
        request: String,
        by: &Credential,
        calibration: Option<u64>,
    ) -> Result<ExecutionStatus, HubError> {
        by.require_operator()?;
        if self.estopped() {
            return Err(HubError::Estopped);
        }
        let (info, commands) = self
            .rig(&req.rig)
            .ok_or_else(|| HubError::RigNotConnected {
                rig: req.rig.clone(),
            })?;
        // Validate and reserve the rig under one lock, so that two requests
        // cannot both start.
        let (profile, status) = {
            let mut i = lock(&info);
            if i.busy {
                return Err(HubError::RigBusy {
                    rig: req.rig.clone(),
                    execution: i.execution,
                });
            }
            if let Some(held) = i.calibration.filter(|&c| Some(c) != calibration) {
                return Err(HubError::RigCalibrating {
                    rig: req.rig.clone(),
                    calibration: held,
                });
            }
            let headroom = i.limits.slew() * SLEW_HEADROOM;
            let limits = i
                .limits
                .narrow(
                    req.v_min.map(|b| b.per_muscle()).as_ref(),
                    req.v_max.map(|b| b.per_muscle()).as_ref(),
                    Some(req.slew.map_or(headroom, |s| s.min(headroom))),
                )
                .map_err(|e| HubError::invalid("v_min/v_max/slew", e))?;
            check_rate(req.rate_hz, i.watchdog_ms)?;
            let spec = ProfileSpec {
                start: i.setpoint,
                target,
                ramp: req.ramp,
                hold: req.hold,
                release: req.release.unwrap_or(req.ramp),
                rate_hz: req.rate_hz,
            };
            let profile = Profile::new(limits, &spec).map_err(|e| match e {
                ProfileError::Command(source) => HubError::Command {
                    source,
                    planned: req.plan.is_some(),
                },
                e => {
                    let field = match &e {
                        ProfileError::NotFinite { what }
                        | ProfileError::OutOfRange { what, .. } => (*what).to_string(),
                        ProfileError::Limit(LimitError::OutOfRange { what: "target", .. }) => {
                            if req.plan.is_some() {
                                "plan".into()
                            } else {
                                "tension".into()
                            }
                        }
                        _ => "rig".into(),
                    };
                    HubError::invalid(field, e)
                }
            })?;
            i.busy = true;
            if calibration.is_some() {
                i.calibration = calibration;
            }
            let status = ExecutionStatus {
                id: 0,
                rig: req.rig.clone(),
                state: ExecutionState::Pending,
                reason: None,
                created: unix_now(),
                started: None,
                ended: None,
                frames_sent: 0,
                first_seq: None,
                last_seq: None,
                phase: None,
                target: spec.target.last(),
                start_setpoint: Some(spec.start),
                last_setpoint: None,
                limits: *limits.raw(),
                rate_hz: req.rate_hz,
                ramp: profile.ramp(),
                command_duration: profile.command_duration(),
                hold: profile.hold(),
                release: profile.release(),
                timing: None,
            };
            (profile, status)
        };
        let unbusy = || lock(&info).busy = false;
        // Every refusal is decided before the journal is written: a rig
        // whose session has ended is refused here, with no row. A session
        // that ends during the write itself finds a journalled execution,
        // which is answered as such (aborted), never as a refusal.
        if commands.is_closed() {
            unbusy();
            return Err(HubError::RigNotConnected {
                rig: req.rig.clone(),
            });
        }
        let id = match self.journal().create(request, &status, by.id()).await {
            Ok(id) => id,
            Err(e) => {
                unbusy();
                return Err(e.into());
            }
        };
        let status = ExecutionStatus { id, ..status };
        let shared = Arc::new(ExecShared {
            status: Mutex::new(status.clone()),
        });
        lock(&info).execution = Some(id);
        self.executions().insert(id, shared.clone());
        if commands
            .send(Command::Start(Box::new(profile), shared.clone()))
            .is_err()
        {
            let s = shared.update(|s| {
                s.state = ExecutionState::Aborted;
                s.reason = Some("rig disconnected before the start".into());
                s.ended = Some(unix_now());
                self.journal().update(&*s);
                s.clone()
            });
            unbusy();
            return Ok(s);
        }
        Ok(shared.status())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bridge::server::hub::testing::{by, command, connected, hub, request};
    use crate::http::error::status_of;

    #[tokio::test]
    async fn invalid_executions_are_refused_with_the_field() {
        let h = hub().await;
        assert!(matches!(
            h.executions()
                .start(&request("ghost"), [0.0; 6], "{}".into(), &by(&h))
                .await,
            Err(HubError::RigNotConnected { .. })
        ));
        let (_core, _rx) = connected(&h, "r").await;
        let mut too_big = [10.0; 6];
        too_big[3] = 200.5;
        let e = h
            .executions()
            .start(&request("r"), too_big, "{}".into(), &by(&h))
            .await
            .unwrap_err();
        assert_eq!(
            (status_of(e.code()).as_u16(), e.field()),
            (422, Some("tension"))
        );
        assert!(e.to_string().contains("m4"), "{e}");
        let e = h
            .executions()
            .start(&request("r"), [f64::NAN; 6], "{}".into(), &by(&h))
            .await
            .unwrap_err();
        assert_eq!(e.field(), Some("tension"));
        let mut slow = request("r");
        slow.rate_hz = 30.0; // < 2 frames per 50 ms watchdog
        let e = h
            .executions()
            .start(&slow, [1.0; 6], "{}".into(), &by(&h))
            .await
            .unwrap_err();
        assert_eq!(e.field(), Some("rate_hz"));
        let mut fast = request("r");
        fast.rate_hz = 1001.0;
        assert_eq!(
            h.executions()
                .start(&fast, [1.0; 6], "{}".into(), &by(&h))
                .await
                .unwrap_err()
                .field(),
            Some("rate_hz")
        );
        let mut narrow = request("r");
        narrow.v_max = Some(musculoplan_api::Bound::Scalar(100.0));
        assert_eq!(
            h.executions()
                .start(&narrow, [150.0; 6], "{}".into(), &by(&h))
                .await
                .unwrap_err()
                .field(),
            Some("tension")
        );
        // Nothing was reserved by the refusals.
        assert!(
            h.executions()
                .start(&request("r"), [1.0; 6], "{}".into(), &by(&h))
                .await
                .is_ok()
        );
        let e = h
            .executions()
            .start(&request("r"), [1.0; 6], "{}".into(), &by(&h))
            .await
            .unwrap_err();
        assert!(matches!(
            e,
            HubError::RigBusy {
                execution: Some(_),
                ..
            }
        ));
    }

    #[tokio::test]
    async fn a_refused_start_leaves_no_journal_row() {
        let h = hub().await;
        let rows = || async {
            h.journal()
                .list::<ExecutionStatus>(None, 100)
                .await
                .unwrap()
                .len()
        };
        let refused = |r: Result<ExecutionStatus, HubError>| status_of(r.unwrap_err().code());
        assert_eq!(
            refused(
                h.executions()
                    .start(&request("ghost"), [1.0; 6], "{}".into(), &by(&h))
                    .await
            )
            .as_u16(),
            409
        );
        // A session whose task has ended while its slot is still listed.
        let (_core, rx) = connected(&h, "gone").await;
        drop(rx);
        assert_eq!(
            refused(
                h.executions()
                    .start(&request("gone"), [1.0; 6], "{}".into(), &by(&h))
                    .await
            )
            .as_u16(),
            409
        );
        let (_core, _rx) = connected(&h, "r").await;
        assert_eq!(
            refused(
                h.executions()
                    .start(&request("r"), [f64::NAN; 6], "{}".into(), &by(&h))
                    .await
            )
            .as_u16(),
            422
        );
        assert_eq!(rows().await, 0);
        let first = h
            .executions()
            .start(&request("r"), [1.0; 6], "{}".into(), &by(&h))
            .await
            .unwrap();
        assert_eq!(
            refused(
                h.executions()
                    .start(&request("r"), [1.0; 6], "{}".into(), &by(&h))
                    .await
            )
            .as_u16(),
            409
        );
        h.estop("test", &by(&h));
        let (_core2, _rx2) = connected(&h, "r2").await;
        assert_eq!(
            refused(
                h.executions()
                    .start(&request("r2"), [1.0; 6], "{}".into(), &by(&h))
                    .await
            )
            .as_u16(),
            409
        );
        let listed: Vec<u64> = h
            .journal()
            .list::<ExecutionStatus>(None, 100)
            .await
            .unwrap()
            .iter()
            .map(|s| s.id)
            .collect();
        assert_eq!(listed, [first.id], "only the accepted execution");
    }

    #[tokio::test]
    async fn tracking_commands_the_rig_cannot_follow_are_refused_naming_the_field() {
        let h = hub().await;
        let (_core, _rx) = connected(&h, "r").await;
        let refusal = |e: HubError| {
            (
                status_of(e.code()).as_u16(),
                e.code().as_str(),
                e.field().map(str::to_string),
                e.to_string(),
            )
        };
        let mut nan = command();
        nan.tension[1][2] = f64::NAN;
        let (status, code, field, _) = refusal(
            h.executions()
                .start(&request("r"), nan, "{}".into(), &by(&h))
                .await
                .unwrap_err(),
        );
        assert_eq!(
            (status, code, field.as_deref()),
            (422, "not_finite", Some("command.tension[1][2]"))
        );
        let mut high = command();
        high.tension[1][2] = 200.5; // the rig's v_max is 200 N
        let (status, code, field, message) = refusal(
            h.executions()
                .start(&request("r"), high, "{}".into(), &by(&h))
                .await
                .unwrap_err(),
        );
        assert_eq!(
            (status, code, field.as_deref()),
            (422, "out_of_range", Some("command.tension[1]"))
        );
        assert!(
            message.contains("m3") && message.contains("200.5"),
            "{message}"
        );
        let mut backwards = command();
        backwards.t[2] = backwards.t[1];
        let (status, code, field, _) = refusal(
            h.executions()
                .start(&request("r"), backwards, "{}".into(), &by(&h))
                .await
                .unwrap_err(),
        );
        assert_eq!(
            (status, code, field.as_deref()),
            (422, "invalid_request", Some("command.t[2]"))
        );
        // A 20 N step at T within one 10 ms frame: 2000 N/s, above the 90 %
        // of the rig's 2000 N/s the server streams at.
        let mut step = command();
        step.terminal[5] += 20.0;
        let (status, code, field, message) = refusal(
            h.executions()
                .start(&request("r"), step.clone(), "{}".into(), &by(&h))
                .await
                .unwrap_err(),
        );
        assert_eq!(
            (status, code, field.as_deref()),
            (422, "out_of_range", Some("command.terminal"))
        );
        assert!(
            message.contains("m6")
                && message.contains("2000.0 N/s")
                && message.contains("1800.0 N/s"),
            "{message}"
        );
        // Planned from the request's `plan`: the request's culprit is `plan`.
        let planned = ExecutionRequest {
            plan: Some(musculoplan_api::PlanRequest::new([0.2, 0.4], [-0.2, 0.2])),
            tension: None,
            ..request("r")
        };
        let (status, _, field, message) = refusal(
            h.executions()
                .start(&planned, step, "{}".into(), &by(&h))
                .await
                .unwrap_err(),
        );
        assert_eq!((status, field.as_deref()), (422, Some("plan")));
        assert!(
            message.starts_with("the planned command.terminal: m6"),
            "{message}"
        );
        // Nothing was reserved by the refusals; the command as it is starts.
        let st = h
            .executions()
            .start(&request("r"), command(), "{}".into(), &by(&h))
            .await
            .unwrap();
        assert_eq!(st.target, <[f64; 6]>::from(command().terminal));
        assert_eq!(st.command_duration, Some(0.2));
    }
}
