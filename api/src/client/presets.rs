//! What a first request is built from: `GET /v1/defaults`,
//! `GET /v1/scenarios` and `GET /v1/scenarios/{name}`.

use std::collections::BTreeMap;

use super::{Auth, Client, ClientError};
use crate::{ArmSpec, PlanRequest};

impl Client {
    /// `GET /v1/defaults`: the default arm (the paper's links and the
    /// default muscle arrangement), ready to edit as a request's `arm`.
    pub async fn defaults(&self) -> Result<ArmSpec, ClientError> {
        self.get(self.url(&["v1", "defaults"]), Auth::None).await
    }

    /// `GET /v1/scenarios`: every preset, by name (`fig4`, `table3-a`, ...).
    pub async fn scenarios(&self) -> Result<BTreeMap<String, PlanRequest>, ClientError> {
        self.get(self.url(&["v1", "scenarios"]), Auth::None).await
    }

    /// `GET /v1/scenarios/{name}`: one preset's plan request (404
    /// `not_found` naming `name` for an unknown one).
    pub async fn scenario(&self, name: &str) -> Result<PlanRequest, ClientError> {
        self.get(self.url(&["v1", "scenarios", name]), Auth::None)
            .await
    }
}
