//! Calibration runs on a rig through the bridge, with the bearer token:
//! `/v1/calibrations...`.

use super::bridge::NO_BODY;
use super::{Auth, Client, ClientError};
use crate::calibration_run::{CalibrationList, CalibrationRunRequest, CalibrationRunStatus};

impl Client {
    /// `POST /v1/calibrations`: run a calibration experiment on a connected
    /// rig and fit it (201; the first pose starts at once).
    pub async fn start_calibration(
        &self,
        request: &CalibrationRunRequest,
    ) -> Result<CalibrationRunStatus, ClientError> {
        let url = self.url(&["v1", "calibrations"]);
        self.post(url, Auth::Bearer, Some(request)).await
    }

    /// `GET /v1/calibrations`: the runs, newest first, of one rig or all,
    /// at most `limit` (server default 100, at most 1000).
    pub async fn calibrations(
        &self,
        rig: Option<&str>,
        limit: Option<u32>,
    ) -> Result<CalibrationList, ClientError> {
        self.get(self.listing("calibrations", rig, limit), Auth::Bearer)
            .await
    }

    /// `GET /v1/calibrations/{id}`: one run's progress, poses and fit.
    pub async fn calibration_run(&self, id: u64) -> Result<CalibrationRunStatus, ClientError> {
        let id = id.to_string();
        self.get(self.url(&["v1", "calibrations", &id]), Auth::Bearer)
            .await
    }

    /// `POST /v1/calibrations/{id}/stop`: release the current pose and end
    /// the run `stopped`, without a fit (202).
    pub async fn stop_calibration(&self, id: u64) -> Result<CalibrationRunStatus, ClientError> {
        let id = id.to_string();
        let url = self.url(&["v1", "calibrations", &id, "stop"]);
        self.post(url, Auth::Bearer, NO_BODY).await
    }
}
