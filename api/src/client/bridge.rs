//! The motor bridge, with the bearer token: `GET /v1/bridge/status`, the
//! e-stop, and the executions (`/v1/executions...`).

use reqwest::Url;

use super::{Auth, Client, ClientError};
use crate::bridge::{
    BridgeStatus, EstopResponse, ExecutionList, ExecutionRequest, ExecutionStatus, Frame,
};

/// No body: the routes that act without one.
pub(super) const NO_BODY: Option<&()> = None;

impl Client {
    /// `GET /v1/bridge/status`: connected rigs and the e-stop latch.
    pub async fn bridge_status(&self) -> Result<BridgeStatus, ClientError> {
        self.get(self.url(&["v1", "bridge", "status"]), Auth::Bearer)
            .await
    }

    /// `POST /v1/bridge/estop`: every rig to its safe set-point now, every
    /// execution aborted, new ones refused until [`Client::estop_reset`].
    pub async fn estop(&self) -> Result<EstopResponse, ClientError> {
        self.post(self.url(&["v1", "bridge", "estop"]), Auth::Bearer, NO_BODY)
            .await
    }

    /// `POST /v1/bridge/estop/reset`: release the e-stop latch.
    pub async fn estop_reset(&self) -> Result<BridgeStatus, ClientError> {
        let url = self.url(&["v1", "bridge", "estop", "reset"]);
        self.post(url, Auth::Bearer, NO_BODY).await
    }

    /// `POST /v1/executions`: stream a tension, a plan or a command to a
    /// connected rig (201; streaming starts at once).
    pub async fn start_execution(
        &self,
        request: &ExecutionRequest,
    ) -> Result<ExecutionStatus, ClientError> {
        self.post(self.url(&["v1", "executions"]), Auth::Bearer, Some(request))
            .await
    }

    /// `GET /v1/executions`: the journal, newest first, of one rig or all,
    /// at most `limit` (server default 100, at most 1000).
    pub async fn executions(
        &self,
        rig: Option<&str>,
        limit: Option<u32>,
    ) -> Result<ExecutionList, ClientError> {
        self.get(self.listing("executions", rig, limit), Auth::Bearer)
            .await
    }

    /// `/v1/{resource}?rig=…&limit=…`, each parameter only when given.
    pub(super) fn listing(&self, resource: &str, rig: Option<&str>, limit: Option<u32>) -> Url {
        let mut url = self.url(&["v1", resource]);
        if rig.is_some() || limit.is_some() {
            let mut query = url.query_pairs_mut();
            if let Some(rig) = rig {
                query.append_pair("rig", rig);
            }
            if let Some(limit) = limit {
                query.append_pair("limit", &limit.to_string());
            }
        }
        url
    }

    /// `GET /v1/executions/{id}`: one execution's state and record.
    pub async fn execution(&self, id: u64) -> Result<ExecutionStatus, ClientError> {
        let id = id.to_string();
        self.get(self.url(&["v1", "executions", &id]), Auth::Bearer)
            .await
    }

    /// `GET /v1/executions/{id}/frames`: every frame sent, in order.
    pub async fn execution_frames(&self, id: u64) -> Result<Vec<Frame>, ClientError> {
        let id = id.to_string();
        self.get(self.url(&["v1", "executions", &id, "frames"]), Auth::Bearer)
            .await
    }

    /// `POST /v1/executions/{id}/stop`: release smoothly to the safe
    /// set-point (202; state `stopped` once released).
    pub async fn stop_execution(&self, id: u64) -> Result<ExecutionStatus, ClientError> {
        let id = id.to_string();
        let url = self.url(&["v1", "executions", &id, "stop"]);
        self.post(url, Auth::Bearer, NO_BODY).await
    }
}
