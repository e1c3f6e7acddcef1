//! Calibration runs: a calibration experiment carried out on a connected
//! rig (docs/calibration.md). [`Hub::start_calibration`] checks the run
//! against the rig and holds the rig for it; a task then, for each tension,
//! starts an execution that ramps to it and holds it, polls the rig's
//! reported pose until the [`RestDetector`] says it is at rest (or the
//! settle time runs out), stops the execution (a smooth release), and goes
//! on to the next; the poses at rest are then fitted by the caller's
//! [`Fitter`] (the compute pool). Every pose is an ordinary execution —
//! limits, slew, watchdog, e-stop and journal apply unchanged — and the run
//! itself is journalled with its poses and fit.
//!
//! A run ends `stopped` when asked to (the current pose released), and
//! `aborted` when a pose's execution does not end as the run asked (e-stop,
//! silence, disconnection, a watchdog trip, shutdown).

use std::sync::{Arc, Mutex};
use std::time::Duration;

use futures_util::future::BoxFuture;
use musculoplan_api::bridge::{ExecutionRequest, ExecutionState, Phase, Telemetry};
use musculoplan_api::calibration::{CalibrateRequest, CalibrateResponse, Measurement, NoiseSpec};
use musculoplan_api::calibration_run::{
    CalibrationRunRequest, CalibrationRunStatus, CalibrationState, MeasuredPose,
};
use tokio_util::sync::CancellationToken;

use super::error::HubError;
use super::execution::check_rate;
use super::registry::Hub;
use super::runs::{Live, Runs};
use super::{lock, unix_now};
use crate::bridge::server::credentials::Credential;
use crate::bridge::server::journal::Journal;
use crate::bridge::shared::profile::Target;
use crate::bridge::shared::settling::{Pose, RestDetector, RestSettings, Step};
use crate::error::Error;

/// Fits the measured rest poses (`POST /v1/calibrate`'s computation, run
/// where the caller runs CPU work).
pub type Fitter = Box<
    dyn FnOnce(CalibrateRequest) -> BoxFuture<'static, Result<CalibrateResponse, Error>> + Send,
>;

/// How often the run looks at its execution and the rig's pose: well
/// inside the rig's report interval (the bridge heartbeat, 100 ms by
/// default), so that no report is missed.
const POLL: Duration = Duration::from_millis(20);
/// Hold beyond `settle` given to each pose's execution: the run always
/// stops it before, so the hold ending on its own means the run lost it.
const HOLD_MARGIN: f64 = 5.0;
/// Longest wait for a pose's release (beyond its duration) to end.
const RELEASE_GRACE: Duration = Duration::from_secs(5);

/// Live record of one calibration run, shared by the hub and its task.
#[derive(Debug)]
pub struct CalibrationShared {
    status: Mutex<CalibrationRunStatus>,
    stop: CancellationToken,
}

impl Live for CalibrationShared {
    type Status = CalibrationRunStatus;

    fn status(&self) -> CalibrationRunStatus {
        lock(&self.status).clone()
    }

    fn not_found(id: u64) -> HubError {
        HubError::NoCalibration { id }
    }
}

impl CalibrationShared {
    fn update<T>(&self, f: impl FnOnce(&mut CalibrationRunStatus) -> T) -> T {
        f(&mut lock(&self.status))
    }
}

/// What a run needs besides its status: the request's settings.
struct Run {
    shared: Arc<CalibrationShared>,
    /// The operator who started the run: its poses' executions are theirs.
    by: Credential,
    journal: Journal,
    id: u64,
    rig: String,
    settings: RestSettings,
    ramp: f64,
    release: f64,
    rate_hz: f64,
    fit: CalibrateRequest,
}

impl Run {
    /// Changes the live status and journals the result, under the status
    /// lock: whoever sees the change and then flushes the journal finds it.
    fn set(&self, f: impl FnOnce(&mut CalibrationRunStatus)) -> CalibrationRunStatus {
        self.shared.update(|s| {
            f(s);
            self.journal.update(&*s);
            s.clone()
        })
    }
}

/// How a run ended before its fit.
struct End {
    state: CalibrationState,
    reason: String,
}

impl End {
    fn aborted(reason: impl Into<String>) -> End {
        End {
            state: CalibrationState::Aborted,
            reason: reason.into(),
        }
    }
}

impl Runs<'_, CalibrationShared> {
    /// Starts a calibration run of `tensions` (the request's, or those the
    /// caller designed from its `experiment`) on the request's rig, and
    /// returns its first status, for the operator credential `by`. `field`
    /// names where the tensions came from, for refusals (`tensions` or
    /// `experiment`); `request` is the body as accepted (for the journal,
    /// with `by`'s id). Everything that can be refused
    /// is refused before anything is journalled or the rig moves.
    pub async fn start(
        &self,
        req: &CalibrationRunRequest,
        tensions: Vec<[f64; 6]>,
        field: &str,
        request: String,
        by: &Credential,
        fitter: Fitter,
    ) -> Result<CalibrationRunStatus, HubError> {
        let hub = self.hub;
        by.require_operator()?;
        if hub.estopped() {
            return Err(HubError::Estopped);
        }
        let (info, _) = hub.rig(&req.rig).ok_or_else(|| HubError::RigNotConnected {
            rig: req.rig.clone(),
        })?;
        let status = {
            let mut i = lock(&info);
            check_rate(req.rate_hz, i.watchdog_ms)?;
            if let Some((k, e)) = tensions
                .iter()
                .enumerate()
                .find_map(|(k, t)| i.limits.check("tension", t).err().map(|e| (k, e)))
            {
                let at = if field == "tensions" {
                    format!("tensions[{k}]")
                } else {
                    field.to_string()
                };
                return Err(HubError::invalid(
                    at,
                    format!("tension {} of {}: {e}", k + 1, tensions.len()),
                ));
            }
            if let Some(held) = i.calibration {
                return Err(HubError::RigCalibrating {
                    rig: req.rig.clone(),
                    calibration: held,
                });
            }
            if i.busy {
                return Err(HubError::RigBusy {
                    rig: req.rig.clone(),
                    execution: i.execution,
                });
            }
            // Held from here, so that no execution slips in before the
            // first pose; the id is set once the journal has given it.
            i.calibration = Some(0);
            CalibrationRunStatus {
                id: 0,
                rig: req.rig.clone(),
                state: CalibrationState::Pending,
                reason: None,
                created: unix_now(),
                ended: None,
                tensions,
                execution: None,
                poses: Vec::new(),
                result: None,
            }
        };
        let id = match hub.journal().create(request, &status, by.id()).await {
            Ok(id) => id,
            Err(e) => {
                release_hold(&info, 0);
                return Err(e.into());
            }
        };
        {
            let mut i = lock(&info);
            if i.calibration == Some(0) {
                i.calibration = Some(id);
            }
        }
        let status = CalibrationRunStatus { id, ..status };
        let shared = Arc::new(CalibrationShared {
            status: Mutex::new(status.clone()),
            stop: CancellationToken::new(),
        });
        self.insert(id, shared.clone());
        let run = Run {
            shared,
            by: by.clone(),
            journal: hub.journal().clone(),
            id,
            rig: req.rig.clone(),
            settings: RestSettings {
                rest_speed: req.rest_speed,
                samples: req.samples_per_pose as usize,
                settle: req.settle,
            },
            ramp: req.ramp,
            release: req.release,
            rate_hz: req.rate_hz,
            fit: CalibrateRequest {
                arm: req.arm.clone(),
                prior_sigma: req.prior_sigma,
                measurements: Vec::new(),
                noise: averaged(&req.noise, req.samples_per_pose),
                fit: req.fit,
            },
        };
        tracing::info!(rig = %req.rig, id, poses = status.tensions.len(), "calibration started");
        hub.tracker()
            .spawn(hub.clone().run_calibration(run, fitter));
        Ok(status)
    }

    /// Asks a run to stop, for the operator credential `by`: its current
    /// pose is released smoothly and it ends `stopped`, without a fit.
    pub async fn stop(&self, id: u64, by: &Credential) -> Result<CalibrationRunStatus, HubError> {
        by.require_operator()?;
        let Some(c) = self.live(id) else {
            return self.get(id).await;
        };
        c.stop.cancel();
        Ok(c.status())
    }
}

impl Hub {
    fn telemetry(&self, rig: &str) -> Option<Telemetry> {
        self.rig(rig).and_then(|(info, _)| lock(&info).telemetry)
    }

    async fn run_calibration(self, run: Run, fitter: Fitter) {
        run.set(|s| s.state = CalibrationState::Measuring);
        let measured = self.measure_all(&run).await;
        if let Some((info, _)) = self.rig(&run.rig) {
            release_hold(&info, run.id);
        }
        let (state, reason, result) = match measured {
            Err(end) => (end.state, Some(end.reason), None),
            Ok(()) => {
                run.set(|s| s.state = CalibrationState::Fitting);
                let mut fit = run.fit.clone();
                fit.measurements = run
                    .shared
                    .status()
                    .poses
                    .iter()
                    .filter(|p| p.at_rest)
                    .map(|p| measurement(p, &fit.noise))
                    .collect();
                match fitter(fit).await {
                    Ok(result) => (CalibrationState::Completed, None, Some(result)),
                    Err(e) => (
                        CalibrationState::Failed,
                        Some(format!(
                            "the fit refused the poses at rest: {}{}",
                            e.field.map(|f| format!("{f}: ")).unwrap_or_default(),
                            e.message
                        )),
                        None,
                    ),
                }
            }
        };
        let s = run.set(|s| {
            s.state = state;
            s.reason = reason;
            s.ended = Some(unix_now());
            s.execution = None;
            s.result = result;
        });
        tracing::info!(rig = %run.rig, id = run.id, state = state.as_str(), reason = ?s.reason, "calibration ended");
    }

    async fn measure_all(&self, run: &Run) -> Result<(), End> {
        let tensions = run.shared.status().tensions;
        let n = tensions.len();
        for (k, tension) in tensions.into_iter().enumerate() {
            // A stop asked for between poses starts no further pose.
            if run.shared.stop.is_cancelled() {
                return Err(End {
                    state: CalibrationState::Stopped,
                    reason: format!("stopped on request before pose {} of {n}", k + 1),
                });
            }
            let pose = self.measure_pose(run, k, n, tension).await?;
            run.set(|s| {
                s.execution = None;
                s.poses.push(pose);
            });
        }
        Ok(())
    }

    /// Holds pose `k` of `n`, measures it and releases it.
    async fn measure_pose(
        &self,
        run: &Run,
        k: usize,
        n: usize,
        tension: [f64; 6],
    ) -> Result<MeasuredPose, End> {
        let req = ExecutionRequest {
            ramp: run.ramp,
            hold: run.settings.settle + HOLD_MARGIN,
            release: Some(run.release),
            rate_hz: run.rate_hz,
            ..ExecutionRequest::with_tension(&run.rig, tension)
        };
        let raw = serde_json::to_string(&req).unwrap_or_default();
        let exec = self
            .start_for(&req, Target::Constant(tension), raw, &run.by, Some(run.id))
            .await
            .map_err(|e| End::aborted(format!("pose {} of {n}: {e}", k + 1)))?;
        self.journal().event(
            exec.id,
            unix_now(),
            "calibration",
            format!("calibration {} pose {} of {n}", run.id, k + 1),
            Some(run.by.id()),
        );
        run.set(|s| s.execution = Some(exec.id));
        let mut detector = RestDetector::new(run.settings);
        let mut held_since: Option<tokio::time::Instant> = None;
        let pose = loop {
            tokio::select! {
                () = run.shared.stop.cancelled() => {
                    self.release_pose(exec.id, &run.by).await?;
                    return Err(End {
                        state: CalibrationState::Stopped,
                        reason: format!("stopped on request at pose {} of {n}", k + 1),
                    });
                }
                () = self.cancelled() => {
                    return Err(End::aborted("server shutting down"));
                }
                () = tokio::time::sleep(POLL) => {}
            }
            let s = self
                .executions()
                .get(exec.id)
                .await
                .map_err(|e| End::aborted(e.to_string()))?;
            if s.state.is_terminal() {
                return Err(lost(k, n, exec.id, s.state, s.reason));
            }
            if s.phase != Some(Phase::Hold) {
                continue;
            }
            let now = tokio::time::Instant::now();
            let since = *held_since.get_or_insert(now);
            let reading = self.telemetry(&run.rig);
            match detector.poll(reading.as_ref(), (now - since).as_secs_f64()) {
                Step::Wait => {}
                Step::Done(pose) => break pose,
                Step::NoReadings => {
                    self.release_pose(exec.id, &run.by).await?;
                    return Err(End::aborted(format!(
                        "pose {} of {n}: the rig reported no pose within settle = {} s \
                         (a rig must send telemetry to be calibrated)",
                        k + 1,
                        run.settings.settle
                    )));
                }
            }
        };
        self.release_pose(exec.id, &run.by).await?;
        Ok(measured(tension, exec.id, pose))
    }

    /// Stops a pose's execution and waits until its release has ended.
    async fn release_pose(&self, id: u64, by: &Credential) -> Result<(), End> {
        let s = self
            .executions()
            .stop(id, by)
            .await
            .map_err(|e| End::aborted(e.to_string()))?;
        let deadline =
            tokio::time::Instant::now() + Duration::from_secs_f64(s.release) + RELEASE_GRACE;
        loop {
            let s = self
                .executions()
                .get(id)
                .await
                .map_err(|e| End::aborted(e.to_string()))?;
            match s.state {
                ExecutionState::Stopped => return Ok(()),
                state if state.is_terminal() => {
                    return Err(End::aborted(format!(
                        "execution {id} ended {} during its release{}",
                        state.as_str(),
                        s.reason.map(|r| format!(": {r}")).unwrap_or_default()
                    )));
                }
                _ if tokio::time::Instant::now() > deadline => {
                    return Err(End::aborted(format!(
                        "execution {id} did not release within {:.1} s",
                        s.release + RELEASE_GRACE.as_secs_f64()
                    )));
                }
                _ => tokio::time::sleep(POLL).await,
            }
        }
    }
}

/// A pose's execution that ended without being asked to.
fn lost(k: usize, n: usize, id: u64, state: ExecutionState, reason: Option<String>) -> End {
    End::aborted(format!(
        "pose {} of {n}: execution {id} ended {}{}",
        k + 1,
        state.as_str(),
        reason.map(|r| format!(": {r}")).unwrap_or_default()
    ))
}

/// Frees the rig from run `id` (or from a run not yet journalled, `0`).
fn release_hold(info: &Mutex<super::registry::RigInfo>, id: u64) {
    let mut i = lock(info);
    if i.calibration == Some(id) {
        i.calibration = None;
    }
}

/// The noise of a mean of `samples` independent readings.
fn averaged(noise: &NoiseSpec, samples: u32) -> NoiseSpec {
    let scale = 1.0 / f64::from(samples.max(1)).sqrt();
    NoiseSpec {
        joints: noise.joints.map(|s| s * scale),
        point: noise.point.map(|s| s * scale),
    }
}

fn measured(tension: [f64; 6], execution: u64, pose: Pose) -> MeasuredPose {
    MeasuredPose {
        tension,
        execution,
        joints: pose.joints,
        point: pose.point,
        samples: pose.samples as u32,
        at_rest: pose.at_rest,
        settle_time: pose.settle_time,
    }
}

/// A pose as the fit takes it: by its joints or by its end point, as the
/// noise says the rig's readings are to be trusted.
fn measurement(pose: &MeasuredPose, noise: &NoiseSpec) -> Measurement {
    let joints = noise.joints.is_some();
    Measurement {
        tension: pose.tension,
        joints: joints.then_some(pose.joints),
        point: (!joints).then_some(pose.point),
    }
}
