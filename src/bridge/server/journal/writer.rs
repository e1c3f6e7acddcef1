//! The journal's writer task: updates, frame batches and events are queued
//! ([`Op`]) and written by one task, in order, each burst of the queue in
//! one transaction, so that a streaming session never waits for the disk.

use std::sync::{Arc, Mutex};

use rusqlite::{Connection, params};
use tokio::sync::{mpsc, oneshot};

use super::run::RowUpdate;
use super::{JournalError, blocking, i64_of};

/// One queued write.
pub(super) enum Op {
    /// A run's latest status.
    Update(RowUpdate),
    /// A batch of frame records of an execution.
    Frames {
        id: u64,
        first_seq: u64,
        count: usize,
        data: Vec<u8>,
    },
    /// An event of an execution.
    Event {
        id: u64,
        time: f64,
        kind: &'static str,
        detail: String,
        credential: Option<String>,
    },
    /// Answers once everything queued before it is committed.
    Flush(oneshot::Sender<()>),
}

fn write(conn: &mut Connection, ops: Vec<Op>) -> Result<Vec<oneshot::Sender<()>>, JournalError> {
    let tx = conn.transaction()?;
    let mut flushed = Vec::new();
    for op in ops {
        match op {
            Op::Update(row) => row.write(&tx)?,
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
            Op::Flush(done) => flushed.push(done),
        }
    }
    tx.commit()?;
    Ok(flushed)
}

pub(super) async fn writer(conn: Arc<Mutex<Connection>>, mut rx: mpsc::UnboundedReceiver<Op>) {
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
