//! [`Runs`]: the hub's handle on one kind of run — executions
//! ([`Hub::executions`]) or calibration runs ([`Hub::calibrations`]) — with
//! one set of methods for both: `start`, `get`, `list` and `stop`. A run is
//! read from its live record ([`Live`]) while the hub keeps it, else from
//! the journal's row ([`Run`]); `start` and `stop` are each kind's own, in
//! its file.

use std::sync::Arc;

use super::error::HubError;
use super::recent::Recent;
use super::registry::Hub;
use crate::bridge::server::journal::Run;

/// The live record of a run, shared by the hub and what drives the run.
pub trait Live: Send + Sync + 'static {
    /// Its status, as the journal keeps it.
    type Status: Run;
    /// A snapshot of its status.
    fn status(&self) -> Self::Status;
    /// The error of an id no run of this kind has.
    fn not_found(id: u64) -> HubError;
}

/// The runs of one kind (`T`: their live record), borrowed from a hub.
pub struct Runs<'a, T> {
    pub(super) hub: &'a Hub,
    live: &'a Recent<T>,
}

impl<'a, T: Live> Runs<'a, T> {
    /// The runs of `live`, the hub's record of one kind.
    pub(super) fn new(hub: &'a Hub, live: &'a Recent<T>) -> Self {
        Runs { hub, live }
    }
}

impl<T: Live> Runs<'_, T> {
    /// Keeps the live record of the new run `id`.
    pub(super) fn insert(&self, id: u64, record: Arc<T>) {
        self.live.insert(id, record);
    }

    /// The live record of run `id`, while the hub keeps it.
    pub(super) fn live(&self, id: u64) -> Option<Arc<T>> {
        self.live.get(id)
    }

    /// A run's status (live, else from the journal).
    pub async fn get(&self, id: u64) -> Result<T::Status, HubError> {
        if let Some(run) = self.live(id) {
            return Ok(run.status());
        }
        self.hub
            .journal()
            .get(id)
            .await?
            .ok_or_else(|| T::not_found(id))
    }

    /// Runs, newest first, optionally of one rig, at most `limit`
    /// (journal, overlaid with live state).
    pub async fn list(
        &self,
        rig: Option<String>,
        limit: usize,
    ) -> Result<Vec<T::Status>, HubError> {
        let mut rows: Vec<T::Status> = self.hub.journal().list(rig, limit).await?;
        for row in &mut rows {
            if let Some(run) = self.live(row.id()) {
                *row = run.status();
            }
        }
        Ok(rows)
    }
}
