//! The run record: what the journal keeps of either kind of run, an
//! execution (table `executions`) or a calibration run (`calibrations`).
//! Each is one row whose `status` column holds the run's latest status as
//! JSON, next to the columns a query filters on or a reader of the
//! database sees at a glance (`rig`, `created`, `state`, and for an
//! execution its `reason`, `started`, `ended` and `frames_sent`).

use musculoplan_api::bridge::{ExecutionState, ExecutionStatus};
use musculoplan_api::calibration_run::{CalibrationRunStatus, CalibrationState};
use rusqlite::types::Value;
use rusqlite::{Connection, params_from_iter};

use super::{JournalError, i64_of, to_json};

/// A kind of run the journal keeps, by its status.
pub trait Run:
    serde::Serialize + serde::de::DeserializeOwned + Clone + Send + Sync + 'static
{
    /// The table of its rows.
    const TABLE: &'static str;
    /// Its states that are not yet terminal, as an SQL list.
    const UNFINISHED: &'static str;
    /// The reason a run a crash left unfinished is aborted with.
    const RESTARTED: &'static str;

    /// Its id (its row's).
    fn id(&self) -> u64;
    /// Sets its id to its new row's.
    fn set_id(&mut self, id: u64);
    /// The rig it runs on.
    fn rig(&self) -> &str;
    /// When it was created (seconds since the Unix epoch).
    fn created(&self) -> f64;
    /// Its state's wire name.
    fn state(&self) -> &'static str;
    /// Whether it has ended (its state is terminal).
    fn finished(&self) -> bool;
    /// Ends it `aborted` for `reason`.
    fn abort(&mut self, reason: &str);
    /// The columns besides `state` and `status` that mirror its status.
    fn columns(&self) -> Vec<(&'static str, Value)>;
}

/// The methods of [`Run`] that read the fields both statuses name alike
/// (`id`, `rig`, `created`, `state`).
macro_rules! status_fields {
    () => {
        fn id(&self) -> u64 {
            self.id
        }
        fn set_id(&mut self, id: u64) {
            self.id = id;
        }
        fn rig(&self) -> &str {
            &self.rig
        }
        fn created(&self) -> f64 {
            self.created
        }
        fn state(&self) -> &'static str {
            self.state.as_str()
        }
        fn finished(&self) -> bool {
            self.state.is_terminal()
        }
    };
}

impl Run for ExecutionStatus {
    const TABLE: &'static str = "executions";
    const UNFINISHED: &'static str = "'pending', 'running'";
    const RESTARTED: &'static str = "server restarted during the execution";

    status_fields!();
    fn abort(&mut self, reason: &str) {
        self.state = ExecutionState::Aborted;
        self.reason = Some(reason.into());
    }
    fn columns(&self) -> Vec<(&'static str, Value)> {
        vec![
            ("reason", self.reason.clone().into()),
            ("started", self.started.into()),
            ("ended", self.ended.into()),
            ("frames_sent", i64_of(self.frames_sent).into()),
        ]
    }
}

impl Run for CalibrationRunStatus {
    const TABLE: &'static str = "calibrations";
    const UNFINISHED: &'static str = "'pending', 'measuring', 'fitting'";
    const RESTARTED: &'static str = "server restarted during the calibration";

    status_fields!();
    fn abort(&mut self, reason: &str) {
        self.state = CalibrationState::Aborted;
        self.reason = Some(reason.into());
    }
    fn columns(&self) -> Vec<(&'static str, Value)> {
        Vec::new()
    }
}

/// A run's row brought up to its status, ready to be written.
pub(super) struct RowUpdate {
    table: &'static str,
    id: u64,
    state: &'static str,
    status: String,
    columns: Vec<(&'static str, Value)>,
}

impl RowUpdate {
    /// The update that brings `run`'s row up to it.
    pub(super) fn of<R: Run>(run: &R) -> Result<RowUpdate, JournalError> {
        Ok(RowUpdate {
            table: R::TABLE,
            id: run.id(),
            state: run.state(),
            status: to_json(run.id(), run)?,
            columns: run.columns(),
        })
    }

    /// Writes it (inside the caller's transaction, if any).
    pub(super) fn write(self, conn: &Connection) -> rusqlite::Result<()> {
        let mut set = String::from("state = ?1, status = ?2");
        for (i, (name, _)) in self.columns.iter().enumerate() {
            set.push_str(&format!(", {name} = ?{}", i + 3));
        }
        let id = self.columns.len() + 3;
        let values = [
            Value::from(self.state.to_string()),
            Value::from(self.status),
        ]
        .into_iter()
        .chain(self.columns.into_iter().map(|(_, v)| v))
        .chain([Value::from(i64_of(self.id))]);
        conn.execute(
            &format!("UPDATE {} SET {set} WHERE id = ?{id}", self.table),
            params_from_iter(values),
        )?;
        Ok(())
    }
}
