//! The planner's routes: `POST /v1/plan`, `/v1/batch`, `/v1/potential`,
//! `/v1/plot/{kind}` and `/v1/robustness`.

use reqwest::header::CONTENT_TYPE;

use super::{Auth, Client, ClientError};
use crate::batch::{BatchRequest, BatchResponse};
use crate::robustness::RobustnessReport;
use crate::{OMITTED_METHOD_HEADER, PlanRequest, PlanResponse, PotentialGrid};

/// A figure of `POST /v1/plot/{kind}`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Figure {
    /// Its media type, as the server sent it (`image/svg+xml`).
    pub content_type: String,
    /// The image.
    pub bytes: Vec<u8>,
    /// The methods left out of the figure because they could not plan,
    /// each with its error code (`conventional: infeasible`); `None` when
    /// every method is drawn.
    pub omitted_method: Option<String>,
}

impl Client {
    /// `POST /v1/plan`: plan a motion (and simulate it, unless `simulate`
    /// is `false`).
    pub async fn plan(&self, request: &PlanRequest) -> Result<PlanResponse, ClientError> {
        self.post(self.url(&["v1", "plan"]), Auth::None, Some(request))
            .await
    }

    /// `POST /v1/batch`: 1 to 64 plans in one call, answered in order, each
    /// a plan or its own error object.
    pub async fn batch(&self, batch: &BatchRequest) -> Result<BatchResponse, ClientError> {
        self.post(self.url(&["v1", "batch"]), Auth::None, Some(batch))
            .await
    }

    /// `POST /v1/potential`: the task-space potential grid of the request's
    /// `potential`.
    pub async fn potential(&self, request: &PlanRequest) -> Result<PotentialGrid, ClientError> {
        self.post(self.url(&["v1", "potential"]), Auth::None, Some(request))
            .await
    }

    /// `POST /v1/robustness`: a Monte Carlo study of the plan on the
    /// request's `robustness` plants.
    pub async fn robustness(&self, request: &PlanRequest) -> Result<RobustnessReport, ClientError> {
        self.post(self.url(&["v1", "robustness"]), Auth::None, Some(request))
            .await
    }

    /// `POST /v1/plot/{kind}`: one of the paper's figures (`path`,
    /// `timeseries`, `tension`, `potential`, `robustness`) for the request.
    pub async fn plot(&self, kind: &str, request: &PlanRequest) -> Result<Figure, ClientError> {
        let url = self.url(&["v1", "plot", kind]);
        let response = self
            .send(self.post_request(url, Auth::None, Some(request)))
            .await?;
        let header = |name: &str| {
            response
                .headers()
                .get(name)
                .and_then(|v| v.to_str().ok())
                .map(str::to_owned)
        };
        let content_type = header(CONTENT_TYPE.as_str()).unwrap_or_default();
        let omitted_method = header(OMITTED_METHOD_HEADER);
        let bytes = response.bytes().await.map_err(ClientError::Transport)?;
        Ok(Figure {
            content_type,
            bytes: bytes.to_vec(),
            omitted_method,
        })
    }
}
