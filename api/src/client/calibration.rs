//! The arrangement fitted to measured rest poses: `POST /v1/calibrate` and
//! `POST /v1/calibrate/experiment`.

use super::{Auth, Client, ClientError};
use crate::calibration::{
    CalibrateRequest, CalibrateResponse, ExperimentRequest, ExperimentResponse,
};

impl Client {
    /// `POST /v1/calibrate`: fit the muscle arrangement to measured rest
    /// poses.
    pub async fn calibrate(
        &self,
        request: &CalibrateRequest,
    ) -> Result<CalibrateResponse, ClientError> {
        self.post(self.url(&["v1", "calibrate"]), Auth::None, Some(request))
            .await
    }

    /// `POST /v1/calibrate/experiment`: the tensions to measure rest poses
    /// at, most informative first.
    pub async fn calibrate_experiment(
        &self,
        request: &ExperimentRequest,
    ) -> Result<ExperimentResponse, ClientError> {
        let url = self.url(&["v1", "calibrate", "experiment"]);
        self.post(url, Auth::None, Some(request)).await
    }
}
