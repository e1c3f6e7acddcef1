//! The execution journal: every execution's request, timing, outcome and
//! every frame sent, appended to an embedded SQLite database, so that a lab
//! can reconstruct what the motors were told.
//!
//! Schema (version 2):
//! - `executions(id, rig, created, request, state, reason, started, ended,
//!   frames_sent, status, credential)`: `request` is the `POST /v1/executions` body as
//!   JSON, `status` the latest [`ExecutionStatus`](musculoplan_api::bridge::ExecutionStatus) as JSON, `credential`
//!   the id of the operator credential that started it;
//! - `frames(execution, first_seq, count, data)`: the frames sent, in
//!   batches; `data` is `count` records of 65 bytes, little-endian:
//!   `u64 seq, f64 t, u8 phase (0 ramp, 1 hold, 2 release, 3 safe),
//!   6 × f64 tension \[N\]` — the exact values sent, not the sink's `f32`;
//! - `events(execution, time, kind, detail, credential)`: stops, e-stops,
//!   aborts; `credential` is who caused it (the operator who stopped, the
//!   credential that pressed the e-stop, the rig session's credential for
//!   what its side caused), `NULL` for the server's own (shutdown); also
//!   which calibration pose an execution held (`calibration`);
//! - `calibrations(id, rig, created, request, state, status, credential)`:
//!   calibration runs, `request` the `POST /v1/calibrations` body, `status`
//!   the latest [`CalibrationRunStatus`](musculoplan_api::calibration_run::CalibrationRunStatus) (poses and fit included) as JSON,
//!   `credential` the operator who started it.
//!
//! A version-1 database gains the `credential` columns when opened; its
//! earlier rows keep `NULL` there (recorded before credentials existed).
//!
//! SQLite calls block, so they never run on the async runtime: creation and
//! reads run on `spawn_blocking`; updates, frame batches and events go
//! through a queue to one writer task (which also uses `spawn_blocking`),
//! keeping them in order without making a streaming session wait for the
//! disk. The database runs in WAL mode with `synchronous = FULL`.
//! Executions and calibrations a crashed server left unfinished are marked
//! `aborted` ("server restarted") when the journal is opened. What it
//! keeps, and for how long, is [`retention`]'s policy.
//!
//! The journal owns all of its SQL, one file per part:
//! - `schema`: the tables, the migration and the connection's settings,
//!   and the crash recovery;
//! - [`Run`] (`run`): the row both kinds of run share, and how it is
//!   brought up to a new status;
//! - `frames`: the frame records;
//! - `writer`: the queue and the task that writes it;
//! - [`retention`]: the policy, and the pruning the journal applies.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use musculoplan_api::bridge::Frame;
use rusqlite::{Connection, OptionalExtension, params};
use tokio::sync::{mpsc, oneshot};

mod frames;
pub mod retention;
mod run;
mod schema;
mod writer;

use self::frames::decode_frames;
pub use self::frames::{FRAME_BATCH, FRAME_RECORD, encode_frame};
use self::retention::{PruneReport, Retention};
use self::run::RowUpdate;
pub use self::run::Run;
use self::writer::{Op, writer};

/// Where the journal lives.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum JournalPath {
    /// An in-memory database (tests; nothing survives the process).
    Memory,
    /// A database file, created if absent.
    File(PathBuf),
}

/// A journal operation that failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum JournalError {
    /// SQLite failed.
    #[error("journal: {0}")]
    Sqlite(#[from] rusqlite::Error),
    /// A stored record does not decode.
    #[error("journal record {id}: {reason}")]
    Corrupt {
        /// Execution id.
        id: u64,
        /// What is wrong.
        reason: String,
    },
    /// The blocking task or the writer is gone.
    #[error("journal task failed: {0}")]
    Task(String),
}

/// A journalled event: `(time, kind, detail, credential)`.
pub type Event = (f64, String, String, Option<String>);

/// Handle to the journal (cheap to clone).
#[derive(Clone)]
pub struct Journal {
    conn: Arc<Mutex<Connection>>,
    queue: mpsc::UnboundedSender<Op>,
}

fn lock(conn: &Mutex<Connection>) -> std::sync::MutexGuard<'_, Connection> {
    // A panic while holding the lock leaves a usable connection (SQLite
    // rolls back the open statement), so a poisoned lock is taken over.
    conn.lock().unwrap_or_else(|p| p.into_inner())
}

async fn blocking<T: Send + 'static>(
    conn: &Arc<Mutex<Connection>>,
    f: impl FnOnce(&mut Connection) -> Result<T, JournalError> + Send + 'static,
) -> Result<T, JournalError> {
    let conn = conn.clone();
    tokio::task::spawn_blocking(move || f(&mut lock(&conn)))
        .await
        .map_err(|e| JournalError::Task(e.to_string()))?
}

fn i64_of(x: u64) -> i64 {
    i64::try_from(x).unwrap_or(i64::MAX)
}

fn to_json<T: serde::Serialize>(id: u64, value: &T) -> Result<String, JournalError> {
    serde_json::to_string(value).map_err(|e| JournalError::Corrupt {
        id,
        reason: e.to_string(),
    })
}

fn from_json<T: serde::de::DeserializeOwned>(id: u64, json: &str) -> Result<T, JournalError> {
    serde_json::from_str(json).map_err(|e| JournalError::Corrupt {
        id,
        reason: e.to_string(),
    })
}

impl Journal {
    /// Opens (creating if needed) the journal and starts its writer task
    /// (which ends when the last handle drops; [`Journal::flush`] waits
    /// for what is queued).
    pub async fn open(path: JournalPath) -> Result<Journal, JournalError> {
        let conn = tokio::task::spawn_blocking(move || schema::connect(&path))
            .await
            .map_err(|e| JournalError::Task(e.to_string()))??;
        let conn = Arc::new(Mutex::new(conn));
        let (queue, rx) = mpsc::unbounded_channel();
        tokio::spawn(writer(conn.clone(), rx));
        Ok(Journal { conn, queue })
    }

    /// Records a new run started by the credential `credential`, with
    /// its request body `request`, and returns its id. `status.id` is
    /// ignored: the row and its status get the new row's id, in one
    /// transaction.
    pub async fn create<R: Run>(
        &self,
        request: String,
        status: &R,
        credential: &str,
    ) -> Result<u64, JournalError> {
        let credential = credential.to_string();
        let mut status = status.clone();
        blocking(&self.conn, move |c| {
            let tx = c.transaction()?;
            tx.execute(
                &format!(
                    "INSERT INTO {} (rig, created, request, state, status, credential) VALUES (?1, ?2, ?3, ?4, '{{}}', ?5)",
                    R::TABLE
                ),
                params![status.rig(), status.created(), request, status.state(), credential],
            )?;
            let id = tx.last_insert_rowid() as u64;
            status.set_id(id);
            tx.execute(
                &format!("UPDATE {} SET status = ?1 WHERE id = ?2", R::TABLE),
                params![to_json(id, &status)?, i64_of(id)],
            )?;
            tx.commit()?;
            Ok(id)
        })
        .await
    }

    /// Queues the latest status of a run.
    pub fn update<R: Run>(&self, status: &R) {
        match RowUpdate::of(status) {
            Ok(row) => self.queue(Op::Update(row)),
            Err(e) => tracing::error!("journal write failed: {e}"),
        }
    }

    /// One run's last journalled status.
    pub async fn get<R: Run>(&self, id: u64) -> Result<Option<R>, JournalError> {
        let json: Option<String> = blocking(&self.conn, move |c| {
            Ok(c.query_row(
                &format!("SELECT status FROM {} WHERE id = ?1", R::TABLE),
                params![i64_of(id)],
                |r| r.get(0),
            )
            .optional()?)
        })
        .await?;
        json.map(|j| from_json(id, &j)).transpose()
    }

    /// Runs of one kind, newest first, optionally of one rig, at most
    /// `limit`.
    pub async fn list<R: Run>(
        &self,
        rig: Option<String>,
        limit: usize,
    ) -> Result<Vec<R>, JournalError> {
        let rows: Vec<(i64, String)> = blocking(&self.conn, move |c| {
            let mut stmt = c.prepare(&format!(
                "SELECT id, status FROM {} WHERE (?1 IS NULL OR rig = ?1) ORDER BY id DESC LIMIT ?2",
                R::TABLE
            ))?;
            let rows = stmt
                .query_map(params![rig, limit as i64], |r| Ok((r.get(0)?, r.get(1)?)))?
                .collect::<Result<_, _>>()?;
            Ok(rows)
        })
        .await?;
        rows.iter()
            .map(|(id, json)| from_json(*id as u64, json))
            .collect()
    }

    fn queue(&self, op: Op) {
        if self.queue.send(op).is_err() {
            tracing::error!("journal writer stopped; record lost");
        }
    }

    /// Queues a batch of frames (records of [`encode_frame`]).
    pub fn frames(&self, id: u64, first_seq: u64, count: usize, data: Vec<u8>) {
        if count > 0 {
            self.queue(Op::Frames {
                id,
                first_seq,
                count,
                data,
            });
        }
    }

    /// Queues an event caused by `credential` (`None`: the server's own).
    pub fn event(
        &self,
        id: u64,
        time: f64,
        kind: &'static str,
        detail: String,
        credential: Option<&str>,
    ) {
        self.queue(Op::Event {
            id,
            time,
            kind,
            detail,
            credential: credential.map(str::to_string),
        });
    }

    /// The credential id that started an execution (`None` for an unknown
    /// id or a row recorded before credentials).
    pub async fn credential_of(&self, id: u64) -> Result<Option<String>, JournalError> {
        blocking(&self.conn, move |c| {
            Ok(c.query_row(
                "SELECT credential FROM executions WHERE id = ?1",
                params![i64_of(id)],
                |r| r.get(0),
            )
            .optional()?
            .flatten())
        })
        .await
    }

    /// Applies a retention policy at `now` (seconds since the Unix epoch)
    /// on a blocking thread, between the writer's transactions.
    pub async fn prune(&self, policy: Retention, now: f64) -> Result<PruneReport, JournalError> {
        blocking(&self.conn, move |c| retention::prune(c, &policy, now)).await
    }

    /// Applies `policy` every [`retention::PRUNE_EVERY`] until the last
    /// handle of the journal is dropped.
    pub fn keep_pruning(&self, policy: Retention) {
        let conn = Arc::downgrade(&self.conn);
        tokio::spawn(async move {
            let mut every = tokio::time::interval(retention::PRUNE_EVERY);
            every.tick().await;
            loop {
                every.tick().await;
                let Some(conn) = conn.upgrade() else { break };
                let now = std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0.0, |d| d.as_secs_f64());
                match blocking(&conn, move |c| retention::prune(c, &policy, now)).await {
                    Ok(r) if r.executions + r.frames_of > 0 => tracing::info!(
                        executions = r.executions,
                        frames_of = r.frames_of,
                        bytes = r.bytes,
                        "journal pruned"
                    ),
                    Ok(_) => {}
                    Err(e) => tracing::error!("journal pruning failed: {e}"),
                }
            }
        });
    }

    /// Waits until everything queued so far is committed.
    pub async fn flush(&self) -> Result<(), JournalError> {
        let (done, wait) = oneshot::channel();
        self.queue
            .send(Op::Flush(done))
            .map_err(|_| JournalError::Task("writer stopped".into()))?;
        wait.await
            .map_err(|_| JournalError::Task("writer dropped the flush".into()))
    }

    /// Every journalled frame of an execution, in order.
    pub async fn frames_of(&self, id: u64) -> Result<Vec<Frame>, JournalError> {
        let blobs: Vec<Vec<u8>> = blocking(&self.conn, move |c| {
            let mut stmt =
                c.prepare("SELECT data FROM frames WHERE execution = ?1 ORDER BY first_seq")?;
            let rows = stmt
                .query_map(params![i64_of(id)], |r| r.get(0))?
                .collect::<Result<_, _>>()?;
            Ok(rows)
        })
        .await?;
        let mut out = Vec::new();
        for b in blobs {
            out.extend(decode_frames(id, &b)?);
        }
        Ok(out)
    }

    /// Events of an execution: `(time, kind, detail, credential)`.
    pub async fn events_of(&self, id: u64) -> Result<Vec<Event>, JournalError> {
        blocking(&self.conn, move |c| {
            let mut stmt = c.prepare(
                "SELECT time, kind, detail, credential FROM events WHERE execution = ?1 ORDER BY rowid",
            )?;
            let rows = stmt
                .query_map(params![i64_of(id)], |r| {
                    Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?))
                })?
                .collect::<Result<_, _>>()?;
            Ok(rows)
        })
        .await
    }
}

#[cfg(test)]
mod tests;
