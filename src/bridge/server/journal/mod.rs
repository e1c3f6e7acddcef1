//! The execution journal: every execution's request, timing, outcome and
//! every frame sent, appended to an embedded SQLite database, so that a lab
//! can reconstruct what the motors were told.
//!
//! Schema (version 2):
//! - `executions(id, rig, created, request, state, reason, started, ended,
//!   frames_sent, status, credential)`: `request` is the `POST /v1/executions` body as
//!   JSON, `status` the latest [`ExecutionStatus`] as JSON, `credential`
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
//!   the latest [`CalibrationRunStatus`] (poses and fit included) as JSON,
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
//! keeps, and for how long, is `crate::bridge::server::journal::retention`'s policy.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use musculoplan_api::bridge::{ExecutionState, ExecutionStatus, Frame, Phase};
use musculoplan_api::calibration_run::{CalibrationRunStatus, CalibrationState};
use rusqlite::{Connection, OptionalExtension, params};
use tokio::sync::{mpsc, oneshot};

pub mod retention;

use self::retention::{PruneReport, Retention};

/// Bytes per journalled frame.
pub const FRAME_RECORD: usize = 65;
/// Frames per journalled batch (≈ 0.25 s at 1 kHz).
pub const FRAME_BATCH: usize = 250;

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

enum Op {
    Update(Box<ExecutionStatus>),
    Frames {
        id: u64,
        first_seq: u64,
        count: usize,
        data: Vec<u8>,
    },
    Event {
        id: u64,
        time: f64,
        kind: &'static str,
        detail: String,
        credential: Option<String>,
    },
    Calibration(Box<CalibrationRunStatus>),
    Flush(oneshot::Sender<()>),
}

/// A journalled event: `(time, kind, detail, credential)`.
pub type Event = (f64, String, String, Option<String>);

/// Handle to the journal (cheap to clone).
#[derive(Clone)]
pub struct Journal {
    conn: Arc<Mutex<Connection>>,
    queue: mpsc::UnboundedSender<Op>,
}

const SCHEMA: &str = "
CREATE TABLE IF NOT EXISTS executions (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    rig TEXT NOT NULL,
    created REAL NOT NULL,
    request TEXT NOT NULL,
    state TEXT NOT NULL,
    reason TEXT,
    started REAL,
    ended REAL,
    frames_sent INTEGER NOT NULL DEFAULT 0,
    status TEXT NOT NULL,
    credential TEXT
);
CREATE INDEX IF NOT EXISTS executions_rig ON executions(rig, id);
CREATE TABLE IF NOT EXISTS frames (
    execution INTEGER NOT NULL REFERENCES executions(id),
    first_seq INTEGER NOT NULL,
    count INTEGER NOT NULL,
    data BLOB NOT NULL
);
CREATE INDEX IF NOT EXISTS frames_execution ON frames(execution, first_seq);
CREATE TABLE IF NOT EXISTS events (
    execution INTEGER NOT NULL REFERENCES executions(id),
    time REAL NOT NULL,
    kind TEXT NOT NULL,
    detail TEXT NOT NULL,
    credential TEXT
);
CREATE TABLE IF NOT EXISTS calibrations (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    rig TEXT NOT NULL,
    created REAL NOT NULL,
    request TEXT NOT NULL,
    state TEXT NOT NULL,
    status TEXT NOT NULL,
    credential TEXT
);
CREATE INDEX IF NOT EXISTS calibrations_rig ON calibrations(rig, id);
";

/// Brings a version-1 database (no `credential` columns) to version 2.
fn migrate(conn: &Connection) -> Result<(), JournalError> {
    for table in ["executions", "events"] {
        let has: bool = conn.query_row(
            &format!("SELECT count(*) FROM pragma_table_info('{table}') WHERE name = 'credential'"),
            [],
            |r| r.get::<_, i64>(0).map(|n| n > 0),
        )?;
        if !has {
            conn.execute_batch(&format!("ALTER TABLE {table} ADD COLUMN credential TEXT"))?;
        }
    }
    conn.pragma_update(None, "user_version", 2)?;
    Ok(())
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

/// Appends one frame to a batch buffer in the journal's record layout.
pub fn encode_frame(buf: &mut Vec<u8>, f: &Frame) {
    buf.extend_from_slice(&f.seq.to_le_bytes());
    buf.extend_from_slice(&f.t.to_le_bytes());
    buf.push(f.phase.code());
    for x in f.tension {
        buf.extend_from_slice(&x.to_le_bytes());
    }
}

fn decode_frames(id: u64, data: &[u8]) -> Result<Vec<Frame>, JournalError> {
    let corrupt = |reason: String| JournalError::Corrupt { id, reason };
    if !data.len().is_multiple_of(FRAME_RECORD) {
        return Err(corrupt(format!("frame blob of {} bytes", data.len())));
    }
    data.chunks_exact(FRAME_RECORD)
        .map(|r| {
            let u = |at: usize| u64::from_le_bytes(std::array::from_fn(|i| r[at + i]));
            let f = |at: usize| f64::from_le_bytes(std::array::from_fn(|i| r[at + i]));
            Ok(Frame {
                seq: u(0),
                t: f(8),
                phase: Phase::from_code(r[16])
                    .ok_or_else(|| corrupt(format!("phase code {}", r[16])))?,
                tension: std::array::from_fn(|j| f(17 + 8 * j)),
            })
        })
        .collect()
}

fn write(conn: &mut Connection, ops: Vec<Op>) -> Result<Vec<oneshot::Sender<()>>, JournalError> {
    let tx = conn.transaction()?;
    let mut flushed = Vec::new();
    for op in ops {
        match op {
            Op::Update(s) => {
                let json = serde_json::to_string(&*s).map_err(|e| JournalError::Corrupt {
                    id: s.id,
                    reason: e.to_string(),
                })?;
                tx.execute(
                    "UPDATE executions SET state = ?1, reason = ?2, started = ?3, ended = ?4,
                     frames_sent = ?5, status = ?6 WHERE id = ?7",
                    params![
                        s.state.as_str(),
                        s.reason,
                        s.started,
                        s.ended,
                        i64_of(s.frames_sent),
                        json,
                        i64_of(s.id)
                    ],
                )?;
            }
            Op::Frames {
                id,
                first_seq,
                count,
                data,
            } => {
                tx.execute(
                    "INSERT INTO frames (execution, first_seq, count, data) VALUES (?1, ?2, ?3, ?4)",
                    params![i64_of(id), i64_of(first_seq), count as i64, data],
                )?;
            }
            Op::Event {
                id,
                time,
                kind,
                detail,
                credential,
            } => {
                tx.execute(
                    "INSERT INTO events (execution, time, kind, detail, credential) VALUES (?1, ?2, ?3, ?4, ?5)",
                    params![i64_of(id), time, kind, detail, credential],
                )?;
            }
            Op::Calibration(s) => {
                let json = to_json(s.id, &*s)?;
                tx.execute(
                    "UPDATE calibrations SET state = ?1, status = ?2 WHERE id = ?3",
                    params![s.state.as_str(), json, i64_of(s.id)],
                )?;
            }
            Op::Flush(done) => flushed.push(done),
        }
    }
    tx.commit()?;
    Ok(flushed)
}

async fn writer(conn: Arc<Mutex<Connection>>, mut rx: mpsc::UnboundedReceiver<Op>) {
    while let Some(first) = rx.recv().await {
        // Everything already queued goes into one transaction.
        let mut ops = vec![first];
        while let Ok(op) = rx.try_recv() {
            ops.push(op);
        }
        match blocking(&conn, move |c| write(c, ops)).await {
            Ok(flushed) => {
                for done in flushed {
                    let _ = done.send(());
                }
            }
            Err(e) => tracing::error!("journal write failed: {e}"),
        }
    }
}

/// The columns of a new `executions` or `calibrations` row that its
/// status does not hold as JSON alone.
struct NewRow {
    table: &'static str,
    rig: String,
    created: f64,
    state: &'static str,
}

impl NewRow {
    fn of(table: &'static str, rig: &str, created: f64, state: &'static str) -> NewRow {
        NewRow {
            table,
            rig: rig.to_string(),
            created,
            state,
        }
    }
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

/// The `(id, status)` rows `sql` selects: what a crash left unfinished.
fn unfinished(conn: &Connection, sql: &str) -> rusqlite::Result<Vec<(i64, String)>> {
    let mut stmt = conn.prepare(sql)?;
    stmt.query_map([], |r| Ok((r.get(0)?, r.get(1)?)))?
        .collect()
}

impl Journal {
    /// Opens (creating if needed) the journal and starts its writer task
    /// (which ends when the last handle drops; [`Journal::flush`] waits
    /// for what is queued).
    pub async fn open(path: JournalPath) -> Result<Journal, JournalError> {
        let conn = tokio::task::spawn_blocking(move || -> Result<Connection, JournalError> {
            let conn = match &path {
                JournalPath::Memory => Connection::open_in_memory()?,
                JournalPath::File(p) => Connection::open(p)?,
            };
            conn.busy_timeout(std::time::Duration::from_secs(5))?;
            // Incremental auto-vacuum lets retention give freed pages back
            // (crate::bridge::server::journal::retention); a journal made without it is
            // converted once, by a VACUUM (outside any transaction).
            let auto_vacuum: i64 = conn.query_row("PRAGMA auto_vacuum", [], |r| r.get(0))?;
            if auto_vacuum != 2 {
                conn.pragma_update(None, "auto_vacuum", "INCREMENTAL")?;
                conn.execute_batch("VACUUM")?;
            }
            if matches!(path, JournalPath::File(_)) {
                conn.pragma_update(None, "journal_mode", "WAL")?;
            }
            conn.pragma_update(None, "synchronous", "FULL")?;
            conn.execute_batch(SCHEMA)?;
            migrate(&conn)?;
            // Recover from a crash: nothing streams any more.
            let stale = unfinished(
                &conn,
                "SELECT id, status FROM executions WHERE state IN ('pending', 'running')",
            )?;
            for (id, json) in stale {
                let mut s: ExecutionStatus = from_json(id as u64, &json)?;
                s.state = ExecutionState::Aborted;
                s.reason = Some("server restarted during the execution".into());
                conn.execute(
                    "UPDATE executions SET state = 'aborted', reason = ?1, status = ?2 WHERE id = ?3",
                    params![s.reason, to_json(s.id, &s)?, id],
                )?;
            }
            let stale = unfinished(
                &conn,
                "SELECT id, status FROM calibrations WHERE state IN ('pending', 'measuring', 'fitting')",
            )?;
            for (id, json) in stale {
                let mut s: CalibrationRunStatus = from_json(id as u64, &json)?;
                s.state = CalibrationState::Aborted;
                s.reason = Some("server restarted during the calibration".into());
                conn.execute(
                    "UPDATE calibrations SET state = 'aborted', status = ?1 WHERE id = ?2",
                    params![to_json(s.id, &s)?, id],
                )?;
            }
            Ok(conn)
        })
        .await
        .map_err(|e| JournalError::Task(e.to_string()))??;
        let conn = Arc::new(Mutex::new(conn));
        let (queue, rx) = mpsc::unbounded_channel();
        tokio::spawn(writer(conn.clone(), rx));
        Ok(Journal { conn, queue })
    }

    /// Records a new execution started by the credential `credential` and
    /// returns its id. `status.id` is ignored.
    pub async fn create(
        &self,
        request: String,
        status: &ExecutionStatus,
        credential: &str,
    ) -> Result<u64, JournalError> {
        let row = NewRow::of(
            "executions",
            &status.rig,
            status.created,
            status.state.as_str(),
        );
        self.insert(row, request, credential, status.clone(), |s, id| s.id = id)
            .await
    }

    /// Inserts a row of `row.table` and stores `status`, its id set by
    /// `set_id` to the row's, as the row's `status`, in one transaction.
    async fn insert<T: serde::Serialize + Send + 'static>(
        &self,
        row: NewRow,
        request: String,
        credential: &str,
        mut status: T,
        set_id: fn(&mut T, u64),
    ) -> Result<u64, JournalError> {
        let credential = credential.to_string();
        blocking(&self.conn, move |c| {
            let tx = c.transaction()?;
            tx.execute(
                &format!(
                    "INSERT INTO {} (rig, created, request, state, status, credential) VALUES (?1, ?2, ?3, ?4, '{{}}', ?5)",
                    row.table
                ),
                params![row.rig, row.created, request, row.state, credential],
            )?;
            let id = tx.last_insert_rowid() as u64;
            set_id(&mut status, id);
            tx.execute(
                &format!("UPDATE {} SET status = ?1 WHERE id = ?2", row.table),
                params![to_json(id, &status)?, i64_of(id)],
            )?;
            tx.commit()?;
            Ok(id)
        })
        .await
    }

    fn queue(&self, op: Op) {
        if self.queue.send(op).is_err() {
            tracing::error!("journal writer stopped; record lost");
        }
    }

    /// Queues the latest status of an execution.
    pub fn update(&self, status: &ExecutionStatus) {
        self.queue(Op::Update(Box::new(status.clone())));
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

    /// One execution's last journalled status.
    pub async fn get(&self, id: u64) -> Result<Option<ExecutionStatus>, JournalError> {
        self.status_row("executions", id).await
    }

    /// Executions, newest first, optionally of one rig, at most `limit`.
    pub async fn list(
        &self,
        rig: Option<String>,
        limit: usize,
    ) -> Result<Vec<ExecutionStatus>, JournalError> {
        self.status_rows("executions", rig, limit).await
    }

    /// The `status` of row `id` of `table` (`executions` or
    /// `calibrations`, whose rows keep their latest status as JSON).
    async fn status_row<T: serde::de::DeserializeOwned>(
        &self,
        table: &'static str,
        id: u64,
    ) -> Result<Option<T>, JournalError> {
        let json: Option<String> = blocking(&self.conn, move |c| {
            Ok(c.query_row(
                &format!("SELECT status FROM {table} WHERE id = ?1"),
                params![i64_of(id)],
                |r| r.get(0),
            )
            .optional()?)
        })
        .await?;
        json.map(|j| from_json(id, &j)).transpose()
    }

    /// The `status` of the rows of `table`, newest first, optionally of
    /// one rig, at most `limit`.
    async fn status_rows<T: serde::de::DeserializeOwned>(
        &self,
        table: &'static str,
        rig: Option<String>,
        limit: usize,
    ) -> Result<Vec<T>, JournalError> {
        let rows: Vec<(i64, String)> = blocking(&self.conn, move |c| {
            let mut stmt = c.prepare(&format!(
                "SELECT id, status FROM {table} WHERE (?1 IS NULL OR rig = ?1) ORDER BY id DESC LIMIT ?2"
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

    /// Records a new calibration run started by the credential
    /// `credential` and returns its id. `status.id` is ignored.
    pub async fn create_calibration(
        &self,
        request: String,
        status: &CalibrationRunStatus,
        credential: &str,
    ) -> Result<u64, JournalError> {
        let row = NewRow::of(
            "calibrations",
            &status.rig,
            status.created,
            status.state.as_str(),
        );
        self.insert(row, request, credential, status.clone(), |s, id| s.id = id)
            .await
    }

    /// Queues the latest status of a calibration run.
    pub fn update_calibration(&self, status: &CalibrationRunStatus) {
        self.queue(Op::Calibration(Box::new(status.clone())));
    }

    /// One calibration run's last journalled status.
    pub async fn calibration(&self, id: u64) -> Result<Option<CalibrationRunStatus>, JournalError> {
        self.status_row("calibrations", id).await
    }

    /// Calibration runs, newest first, optionally of one rig, at most
    /// `limit`.
    pub async fn calibrations(
        &self,
        rig: Option<String>,
        limit: usize,
    ) -> Result<Vec<CalibrationRunStatus>, JournalError> {
        self.status_rows("calibrations", rig, limit).await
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
mod tests {
    use super::*;
    use musculoplan_api::bridge::RigLimits;

    fn status(rig: &str) -> ExecutionStatus {
        ExecutionStatus {
            id: 0,
            rig: rig.into(),
            state: ExecutionState::Pending,
            reason: None,
            created: 1.0e9,
            started: None,
            ended: None,
            frames_sent: 0,
            first_seq: None,
            last_seq: None,
            phase: None,
            target: [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
            start_setpoint: None,
            last_setpoint: None,
            limits: RigLimits {
                v_min: [0.0; 6],
                v_max: [500.0; 6],
                slew: 2000.0,
                safe: [0.0; 6],
            },
            rate_hz: 500.0,
            ramp: 1.0,
            command_duration: None,
            hold: 2.0,
            release: 1.0,
            timing: None,
        }
    }

    fn frame(seq: u64) -> Frame {
        Frame {
            seq,
            t: seq as f64 / 500.0,
            tension: std::array::from_fn(|j| seq as f64 + j as f64 / 7.0),
            phase: Phase::from_code((seq % 4) as u8).unwrap(),
        }
    }

    #[tokio::test]
    async fn executions_frames_and_events_round_trip() {
        let j = Journal::open(JournalPath::Memory).await.unwrap();
        let a = j
            .create("{\"rig\":\"a\"}".into(), &status("a"), "alice")
            .await
            .unwrap();
        let b = j.create("{}".into(), &status("b"), "bob").await.unwrap();
        assert_eq!(j.credential_of(a).await.unwrap().as_deref(), Some("alice"));
        assert_eq!(j.credential_of(b).await.unwrap().as_deref(), Some("bob"));
        assert_eq!(j.credential_of(99).await.unwrap(), None);
        assert_eq!((a, b), (1, 2));
        let mut s = j.get(a).await.unwrap().unwrap();
        assert_eq!((s.id, s.state), (a, ExecutionState::Pending));
        s.state = ExecutionState::Completed;
        s.frames_sent = 600;
        let mut data = Vec::new();
        for seq in 1..=300 {
            encode_frame(&mut data, &frame(seq));
        }
        j.frames(a, 1, 300, data);
        let mut data = Vec::new();
        for seq in 301..=600 {
            encode_frame(&mut data, &frame(seq));
        }
        j.frames(a, 301, 300, data);
        j.event(a, 2.0e9, "stop", "requested".into(), Some("alice"));
        j.event(a, 2.1e9, "abort", "server shutting down".into(), None);
        j.update(&s);
        j.flush().await.unwrap();
        assert_eq!(j.get(a).await.unwrap().unwrap(), s);
        let frames = j.frames_of(a).await.unwrap();
        assert_eq!(frames.len(), 600);
        assert!(frames.iter().zip(1..).all(|(f, seq)| *f == frame(seq)));
        assert_eq!(
            j.events_of(a).await.unwrap(),
            vec![
                (
                    2.0e9,
                    "stop".to_string(),
                    "requested".to_string(),
                    Some("alice".to_string())
                ),
                (
                    2.1e9,
                    "abort".to_string(),
                    "server shutting down".to_string(),
                    None
                )
            ]
        );
        let all = j.list(None, 10).await.unwrap();
        assert_eq!(all.iter().map(|s| s.id).collect::<Vec<_>>(), [b, a]);
        assert_eq!(j.list(Some("b".into()), 10).await.unwrap().len(), 1);
        assert_eq!(j.get(99).await.unwrap(), None);
    }

    #[tokio::test]
    async fn a_file_journal_survives_reopening_and_recovers_running_executions() {
        let dir = std::env::temp_dir().join(format!("musculoplan-journal-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("j.sqlite3");
        let _ = std::fs::remove_file(&path);
        {
            let j = Journal::open(JournalPath::File(path.clone()))
                .await
                .unwrap();
            let id = j.create("{}".into(), &status("rig"), "op").await.unwrap();
            let mut s = j.get(id).await.unwrap().unwrap();
            s.state = ExecutionState::Running;
            j.update(&s);
            j.flush().await.unwrap();
        }
        let j = Journal::open(JournalPath::File(path.clone()))
            .await
            .unwrap();
        let s = j.get(1).await.unwrap().unwrap();
        assert_eq!(s.state, ExecutionState::Aborted);
        assert!(s.reason.unwrap().contains("restarted"));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[tokio::test]
    async fn a_version_1_journal_gains_the_credential_columns() {
        let dir =
            std::env::temp_dir().join(format!("musculoplan-journal-v1-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("j.sqlite3");
        let _ = std::fs::remove_file(&path);
        {
            let old = Connection::open(&path).unwrap();
            let v1 = SCHEMA.replace(",\n    credential TEXT\n", "\n").replace(
                "CREATE INDEX IF NOT EXISTS executions_rig ON executions(rig, id);",
                "",
            );
            assert!(!v1.contains("credential"), "{v1}");
            old.execute_batch(&v1).unwrap();
            old.pragma_update(None, "user_version", 1).unwrap();
            let json = serde_json::to_string(&ExecutionStatus {
                id: 1,
                state: ExecutionState::Completed,
                ..status("old")
            })
            .unwrap();
            old.execute(
                "INSERT INTO executions (rig, created, request, state, status) VALUES ('old', 1.0, '{}', 'completed', ?1)",
                params![json],
            )
            .unwrap();
            old.execute(
                "INSERT INTO events (execution, time, kind, detail) VALUES (1, 2.0, 'stop', 'x')",
                [],
            )
            .unwrap();
        }
        let j = Journal::open(JournalPath::File(path.clone()))
            .await
            .unwrap();
        // The old rows are kept, with no credential; new rows carry theirs.
        assert_eq!(j.get(1).await.unwrap().unwrap().rig, "old");
        assert_eq!(j.credential_of(1).await.unwrap(), None);
        assert_eq!(j.events_of(1).await.unwrap()[0].3, None);
        let id = j
            .create("{}".into(), &status("new"), "alice")
            .await
            .unwrap();
        j.event(id, 3.0, "stop", "y".into(), Some("alice"));
        j.flush().await.unwrap();
        assert_eq!(j.credential_of(id).await.unwrap().as_deref(), Some("alice"));
        assert_eq!(
            j.events_of(id).await.unwrap()[0].3.as_deref(),
            Some("alice")
        );
        let version: i64 = lock(&j.conn)
            .query_row("PRAGMA user_version", [], |r| r.get(0))
            .unwrap();
        assert_eq!(version, 2);
        drop(j);
        // Opening again is a no-op.
        let j = Journal::open(JournalPath::File(path.clone()))
            .await
            .unwrap();
        assert_eq!(j.credential_of(id).await.unwrap().as_deref(), Some("alice"));
        drop(j);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[tokio::test]
    async fn calibration_runs_round_trip_and_unfinished_ones_are_aborted_on_reopening() {
        let dir =
            std::env::temp_dir().join(format!("musculoplan-cal-journal-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("j.sqlite3");
        let _ = std::fs::remove_file(&path);
        let run = CalibrationRunStatus {
            id: 0,
            rig: "rig".into(),
            state: CalibrationState::Pending,
            reason: None,
            created: 1.0e9,
            ended: None,
            tensions: vec![[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]; 10],
            execution: None,
            poses: Vec::new(),
            result: None,
        };
        {
            let j = Journal::open(JournalPath::File(path.clone()))
                .await
                .unwrap();
            let done = j
                .create_calibration("{}".into(), &run, "alice")
                .await
                .unwrap();
            let live = j
                .create_calibration("{}".into(), &run, "bob")
                .await
                .unwrap();
            assert_eq!((done, live), (1, 2));
            let mut s = j.calibration(done).await.unwrap().unwrap();
            assert_eq!(s.id, done);
            s.state = CalibrationState::Completed;
            s.ended = Some(2.0e9);
            j.update_calibration(&s);
            let mut m = j.calibration(live).await.unwrap().unwrap();
            m.state = CalibrationState::Measuring;
            j.update_calibration(&m);
            j.flush().await.unwrap();
            assert_eq!(j.calibration(done).await.unwrap().unwrap(), s);
            let listed = j.calibrations(Some("rig".into()), 10).await.unwrap();
            assert_eq!(
                listed.iter().map(|c| c.id).collect::<Vec<_>>(),
                [live, done]
            );
            assert!(
                j.calibrations(Some("other".into()), 10)
                    .await
                    .unwrap()
                    .is_empty()
            );
            assert_eq!(j.calibration(99).await.unwrap(), None);
            let who: String = lock(&j.conn)
                .query_row(
                    "SELECT credential FROM calibrations WHERE id = 2",
                    [],
                    |r| r.get(0),
                )
                .unwrap();
            assert_eq!(who, "bob");
        }
        let j = Journal::open(JournalPath::File(path.clone()))
            .await
            .unwrap();
        assert_eq!(
            j.calibration(1).await.unwrap().unwrap().state,
            CalibrationState::Completed
        );
        let m = j.calibration(2).await.unwrap().unwrap();
        assert_eq!(m.state, CalibrationState::Aborted);
        assert!(m.reason.unwrap().contains("restarted"));
        drop(j);
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Journals `batches` batches of 250 frames for execution `id`.
    fn record_frames(j: &Journal, id: u64, batches: u64) {
        for b in 0..batches {
            let mut data = Vec::new();
            for seq in 1 + 250 * b..=250 * (b + 1) {
                encode_frame(&mut data, &frame(seq));
            }
            j.frames(id, 1 + 250 * b, 250, data);
        }
    }

    #[tokio::test]
    async fn retention_deletes_by_age_then_the_oldest_frames_and_never_a_running_execution() {
        const NOW: f64 = 2.0e9;
        const DAY: f64 = 86_400.0;
        let dir =
            std::env::temp_dir().join(format!("musculoplan-retention-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("j.sqlite3");
        let _ = std::fs::remove_file(&path);
        let j = Journal::open(JournalPath::File(path.clone()))
            .await
            .unwrap();
        // 1: finished 100 days ago; 2: running since 100 days ago;
        // 3..=8: finished within the last day, oldest first.
        let mut ids = Vec::new();
        for (n, (age_days, state)) in [
            (100.0, ExecutionState::Completed),
            (100.0, ExecutionState::Running),
        ]
        .into_iter()
        .chain((0..6).map(|k| (1.0 - k as f64 * 0.1, ExecutionState::Completed)))
        .enumerate()
        {
            let mut s = status("rig");
            s.created = NOW - age_days * DAY;
            let id = j.create("{}".into(), &s, "alice").await.unwrap();
            assert_eq!(id, n as u64 + 1);
            s.id = id;
            s.state = state;
            s.ended = state.is_terminal().then_some(s.created + 60.0);
            j.update(&s);
            record_frames(&j, id, 20);
            j.event(id, s.created, "stop", "requested".into(), Some("alice"));
            ids.push(id);
        }
        j.flush().await.unwrap();
        let frames_of = |id| {
            let j = j.clone();
            async move { j.frames_of(id).await.unwrap().len() }
        };

        // By age: execution 1 goes with its frames and events; the running
        // one, as old, stays.
        let age = Retention {
            max_age: Some(std::time::Duration::from_secs(30 * 86_400)),
            max_bytes: None,
        };
        let r = j.prune(age, NOW).await.unwrap();
        assert_eq!((r.executions, r.frames_of), (1, 0));
        assert_eq!(j.get(1).await.unwrap(), None);
        assert_eq!(
            (frames_of(1).await, j.events_of(1).await.unwrap().len()),
            (0, 0)
        );
        assert_eq!(frames_of(2).await, 5000);
        assert_eq!(j.list(None, 100).await.unwrap().len(), 7);
        // Applying it again changes nothing.
        assert_eq!(j.prune(age, NOW).await.unwrap().executions, 0);

        // By size: a bound 2.5 executions' frames below what is held.
        let one = 20 * 250 * FRAME_RECORD as u64;
        let max = r.bytes - 5 * one / 2;
        let size = Retention {
            max_age: None,
            max_bytes: Some(max),
        };
        let r = j.prune(size, NOW).await.unwrap();
        assert!(r.bytes <= max, "{} > {max}", r.bytes);
        let file = std::fs::metadata(&path).unwrap().len();
        assert!(file <= max, "the file holds {file} bytes");
        assert_eq!(r.executions, 0, "frames go before executions");
        // The oldest finished executions lost their frames (and say so),
        // the newer ones kept all of theirs, the running one too.
        let mut kept = Vec::new();
        for id in 3..=8 {
            kept.push(frames_of(id).await);
        }
        let pruned = kept.iter().take_while(|&&n| n == 0).count();
        assert_eq!(pruned as u64, r.frames_of);
        assert!((3..=4).contains(&pruned), "{kept:?}");
        assert!(kept[pruned..].iter().all(|&n| n == 5000), "{kept:?}");
        assert_eq!(frames_of(2).await, 5000);
        let events = j.events_of(3).await.unwrap();
        assert_eq!(events.last().map(|e| e.1.as_str()), Some("pruned"));
        assert!(j.get(3).await.unwrap().is_some(), "the row stays");

        // A bound the running execution alone exceeds: every finished
        // execution goes, the running one keeps every frame.
        let tiny = Retention {
            max_age: None,
            max_bytes: Some(one / 2),
        };
        let r = j.prune(tiny, NOW).await.unwrap();
        let left: Vec<u64> = j
            .list(None, 100)
            .await
            .unwrap()
            .iter()
            .map(|s| s.id)
            .collect();
        assert_eq!(left, [2]);
        assert_eq!(frames_of(2).await, 5000);
        assert!(r.bytes > one / 2);
        // The journal still takes new executions.
        assert_eq!(
            j.create("{}".into(), &status("rig"), "alice")
                .await
                .unwrap(),
            9
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn corrupt_frame_blobs_are_reported() {
        assert!(decode_frames(1, &[0u8; 64]).is_err());
        let mut data = Vec::new();
        encode_frame(&mut data, &frame(1));
        data[16] = 9;
        assert!(matches!(
            decode_frames(1, &data),
            Err(JournalError::Corrupt { id: 1, .. })
        ));
    }
}
