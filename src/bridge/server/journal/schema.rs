//! The journal's schema (version 2, described in the module above) and
//! the connection it is opened with: WAL mode, `synchronous = FULL`,
//! incremental auto-vacuum for the retention, and the runs a crash left
//! unfinished marked `aborted`.

use musculoplan_api::bridge::ExecutionStatus;
use musculoplan_api::calibration_run::CalibrationRunStatus;
use rusqlite::Connection;

use super::run::{RowUpdate, Run};
use super::{JournalError, JournalPath, from_json};

pub(super) const SCHEMA: &str = "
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

/// Opens the database at `path` and brings it to the current schema.
pub(super) fn connect(path: &JournalPath) -> Result<Connection, JournalError> {
    let conn = match path {
        JournalPath::Memory => Connection::open_in_memory()?,
        JournalPath::File(p) => Connection::open(p)?,
    };
    conn.busy_timeout(std::time::Duration::from_secs(5))?;
    // Incremental auto-vacuum lets the retention give freed pages back; a
    // journal made without it is converted once, by a VACUUM (outside any
    // transaction).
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
    recover::<ExecutionStatus>(&conn)?;
    recover::<CalibrationRunStatus>(&conn)?;
    Ok(conn)
}

/// Ends the runs of kind `R` that are still marked as going on: after a
/// restart nothing streams them any more.
fn recover<R: Run>(conn: &Connection) -> Result<(), JournalError> {
    let mut stmt = conn.prepare(&format!(
        "SELECT id, status FROM {} WHERE state IN ({})",
        R::TABLE,
        R::UNFINISHED
    ))?;
    let stale = stmt
        .query_map([], |r| Ok((r.get::<_, i64>(0)?, r.get::<_, String>(1)?)))?
        .collect::<Result<Vec<_>, _>>()?;
    for (id, json) in stale {
        let mut run: R = from_json(id as u64, &json)?;
        run.abort(R::RESTARTED);
        RowUpdate::of(&run)?.write(conn)?;
    }
    Ok(())
}
