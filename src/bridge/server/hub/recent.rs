//! [`Recent`]: the live records of one kind (executions, calibration
//! runs), kept in memory while they run and for a while after, so that
//! reads see the live state; older ones are read from the journal.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use super::config::KEEP_FINISHED;
use super::lock;
use super::runs::Live;
use crate::bridge::server::journal::Run;

/// Live and recently ended records by id: at most [`KEEP_FINISHED`]
/// beyond the live ones, the oldest ended dropped first.
pub(super) struct Recent<T>(Mutex<HashMap<u64, Arc<T>>>);

impl<T: Live> Recent<T> {
    pub(super) fn new() -> Self {
        Recent(Mutex::new(HashMap::new()))
    }

    pub(super) fn insert(&self, id: u64, record: Arc<T>) {
        let mut map = lock(&self.0);
        map.insert(id, record);
        if map.len() > KEEP_FINISHED {
            let mut ended: Vec<u64> = map
                .iter()
                .filter(|(_, r)| r.status().finished())
                .map(|(&id, _)| id)
                .collect();
            ended.sort_unstable();
            let excess = map.len().saturating_sub(KEEP_FINISHED);
            for id in ended.into_iter().take(excess) {
                map.remove(&id);
            }
        }
    }

    pub(super) fn get(&self, id: u64) -> Option<Arc<T>> {
        lock(&self.0).get(&id).cloned()
    }
}
