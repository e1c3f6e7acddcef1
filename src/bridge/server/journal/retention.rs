//! The journal's retention policy ([`Retention`]): by age and by size, so
//! that a journal recording every frame at up to 1 kHz (≈ 65 kB/s while
//! streaming) does not grow without bound.
//!
//! The journal applies it ([`Journal::prune`](super::Journal::prune)) on
//! its own connection, with the time passed in (tests inject it), in this
//! order:
//! 1. executions that ended (or, if they never did, were created) more
//!    than `max_age` ago are deleted with their frames and events;
//! 2. while the database holds more than `max_bytes` of live pages, the
//!    frames of the oldest finished execution are deleted (its row stays,
//!    with a `pruned` event saying so), then, once no finished execution
//!    has frames left, the oldest finished executions themselves.
//!
//! A `pending` or `running` execution is never touched, whatever its age
//! or size. Each step commits on its own; afterwards the freed pages are
//! returned to the file system with `PRAGMA incremental_vacuum` and the
//! WAL is checkpointed (`TRUNCATE`), both outside any transaction. The
//! journal is created with `auto_vacuum = INCREMENTAL`; one made before
//! that setting is converted once, by a `VACUUM` when it is opened.

use std::time::Duration;

use rusqlite::{Connection, OptionalExtension, params};

use super::JournalError;

/// Default of [`Retention::max_age`]: 30 days.
pub const DEFAULT_MAX_AGE: Duration = Duration::from_secs(30 * 86_400);
/// Default of [`Retention::max_bytes`]: 1 GiB.
pub const DEFAULT_MAX_BYTES: u64 = 1 << 30;
/// Shortest accepted `max_age`: an hour (a shorter one would delete the
/// record of an experiment before anyone looked at it).
pub const MIN_MAX_AGE: Duration = Duration::from_secs(3_600);
/// Smallest accepted `max_bytes`: 1 MiB.
pub const MIN_MAX_BYTES: u64 = 1 << 20;
/// How often a running server applies the policy.
pub const PRUNE_EVERY: Duration = Duration::from_secs(600);

/// How long and how much the journal keeps; `None` keeps everything.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Retention {
    /// Finished executions older than this are deleted.
    pub max_age: Option<Duration>,
    /// Live database pages beyond this are freed, oldest frames first.
    pub max_bytes: Option<u64>,
}

impl Default for Retention {
    fn default() -> Self {
        Retention {
            max_age: Some(DEFAULT_MAX_AGE),
            max_bytes: Some(DEFAULT_MAX_BYTES),
        }
    }
}

/// What a pass of [`Journal::prune`](super::Journal::prune) deleted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PruneReport {
    /// Executions deleted (with their frames and events).
    pub executions: u64,
    /// Executions whose frames were deleted, their rows kept.
    pub frames_of: u64,
    /// Live bytes after pruning.
    pub bytes: u64,
}

/// A whole number of one of `units` (name, multiple), at least `min`
/// (named `min_name` in the message), or `off` (`None`).
fn with_unit(
    text: &str,
    units: &[(&str, u64)],
    min: u64,
    min_name: &str,
) -> Result<Option<u64>, String> {
    let text = text.trim();
    if text.eq_ignore_ascii_case("off") {
        return Ok(None);
    }
    let split = text
        .find(|c: char| !c.is_ascii_digit())
        .unwrap_or(text.len());
    let (digits, unit) = text.split_at(split);
    let n: u64 = digits
        .parse()
        .map_err(|_| format!("{text:?} is not a whole number with a unit"))?;
    let names: Vec<&str> = units
        .iter()
        .map(|u| u.0)
        .filter(|u| !u.is_empty())
        .collect();
    let &(_, multiple) = units.iter().find(|u| u.0 == unit.trim()).ok_or_else(|| {
        format!(
            "unknown unit {:?} (use {} or off)",
            unit.trim(),
            names.join(", ")
        )
    })?;
    let value = n
        .checked_mul(multiple)
        .ok_or_else(|| format!("{text:?} is too large"))?;
    if value < min {
        return Err(format!(
            "{text:?} is below the {min_name} minimum (or say off)"
        ));
    }
    Ok(Some(value))
}

/// A bytes flag value: a whole number with an optional unit `B`, `kB`,
/// `MB`, `GB`, `KiB`, `MiB`, `GiB` or `TiB`, or `off`.
pub fn parse_bytes(text: &str) -> Result<Option<u64>, String> {
    const UNITS: [(&str, u64); 9] = [
        ("", 1),
        ("B", 1),
        ("kB", 1_000),
        ("MB", 1_000_000),
        ("GB", 1_000_000_000),
        ("KiB", 1 << 10),
        ("MiB", 1 << 20),
        ("GiB", 1 << 30),
        ("TiB", 1 << 40),
    ];
    with_unit(text, &UNITS, MIN_MAX_BYTES, "1 MiB")
}

/// An age flag value: a whole number with a unit `s`, `m`, `h` or `d`,
/// or `off`.
pub fn parse_age(text: &str) -> Result<Option<Duration>, String> {
    const UNITS: [(&str, u64); 4] = [("s", 1), ("m", 60), ("h", 3_600), ("d", 86_400)];
    with_unit(text, &UNITS, MIN_MAX_AGE.as_secs(), "1 h").map(|s| s.map(Duration::from_secs))
}

/// Live bytes of the database: its pages less the free ones.
fn live_bytes(conn: &Connection) -> Result<u64, JournalError> {
    let pragma = |name: &str| -> Result<u64, JournalError> {
        Ok(conn.query_row(&format!("PRAGMA {name}"), [], |r| r.get::<_, i64>(0))? as u64)
    };
    Ok((pragma("page_count")? - pragma("freelist_count")?) * pragma("page_size")?)
}

const FINISHED: &str = "state NOT IN ('pending', 'running')";

/// Applies `policy` at `now` (seconds since the Unix epoch); see the module
/// docs. Must not run inside a transaction.
pub(super) fn prune(
    conn: &mut Connection,
    policy: &Retention,
    now: f64,
) -> Result<PruneReport, JournalError> {
    let mut report = PruneReport::default();
    if let Some(age) = policy.max_age {
        let cutoff = now - age.as_secs_f64();
        let tx = conn.transaction()?;
        let old =
            format!("SELECT id FROM executions WHERE {FINISHED} AND COALESCE(ended, created) < ?1");
        tx.execute(
            &format!("DELETE FROM frames WHERE execution IN ({old})"),
            params![cutoff],
        )?;
        tx.execute(
            &format!("DELETE FROM events WHERE execution IN ({old})"),
            params![cutoff],
        )?;
        let n = tx.execute(
            &format!("DELETE FROM executions WHERE id IN ({old})"),
            params![cutoff],
        )?;
        tx.commit()?;
        report.executions += n as u64;
    }
    if let Some(max) = policy.max_bytes {
        while live_bytes(conn)? > max {
            let tx = conn.transaction()?;
            let with_frames: Option<i64> = tx
                .query_row(
                    &format!(
                        "SELECT MIN(execution) FROM frames WHERE execution IN
                         (SELECT id FROM executions WHERE {FINISHED})"
                    ),
                    [],
                    |r| r.get(0),
                )
                .optional()?
                .flatten();
            if let Some(id) = with_frames {
                tx.execute("DELETE FROM frames WHERE execution = ?1", params![id])?;
                tx.execute(
                    "INSERT INTO events (execution, time, kind, detail) VALUES (?1, ?2, 'pruned', ?3)",
                    params![
                        id,
                        now,
                        format!("frames deleted: the journal held more than {max} bytes")
                    ],
                )?;
                report.frames_of += 1;
            } else {
                let oldest: Option<i64> = tx
                    .query_row(
                        &format!("SELECT MIN(id) FROM executions WHERE {FINISHED}"),
                        [],
                        |r| r.get(0),
                    )
                    .optional()?
                    .flatten();
                let Some(id) = oldest else {
                    // Only running executions are left: nothing may go.
                    break;
                };
                tx.execute("DELETE FROM events WHERE execution = ?1", params![id])?;
                tx.execute("DELETE FROM executions WHERE id = ?1", params![id])?;
                report.executions += 1;
            }
            tx.commit()?;
        }
    }
    // Each step of the pragma frees pages: it must run to its end.
    let mut vacuum = conn.prepare("PRAGMA incremental_vacuum")?;
    let mut steps = vacuum.query([])?;
    while steps.next()?.is_some() {}
    drop(steps);
    drop(vacuum);
    // The WAL holds the deleted pages until a checkpoint; TRUNCATE also
    // empties the WAL file. (An in-memory database has no WAL: a no-op.)
    conn.query_row("PRAGMA wal_checkpoint(TRUNCATE)", [], |_| Ok(()))?;
    report.bytes = live_bytes(conn)?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flag_values_parse_with_units_and_nonsense_is_refused() {
        assert_eq!(parse_bytes("1GiB"), Ok(Some(1 << 30)));
        assert_eq!(parse_bytes("500 MB"), Ok(Some(500_000_000)));
        assert_eq!(parse_bytes("2097152"), Ok(Some(2 << 20)));
        assert_eq!(parse_bytes("off"), Ok(None));
        assert_eq!(parse_age("30d"), Ok(Some(DEFAULT_MAX_AGE)));
        assert_eq!(parse_age("36h"), Ok(Some(Duration::from_secs(36 * 3600))));
        assert_eq!(parse_age("OFF"), Ok(None));
        for (bad, why) in [
            ("1000", "1 MiB minimum"),
            ("1 PB", "unknown unit"),
            ("-1GiB", "not a whole number"),
            ("1 PiB", "use B, kB, MB, GB, KiB, MiB, GiB, TiB or off"),
            ("99999999999TiB", "too large"),
            ("", "not a whole number"),
        ] {
            let e = parse_bytes(bad).unwrap_err();
            assert!(e.contains(why), "{bad}: {e}");
        }
        for (bad, why) in [
            ("30", "unknown unit \"\" (use s, m, h, d or off)"),
            ("10m", "1 h minimum"),
            ("0d", "1 h minimum"),
            ("1y", "unknown unit"),
            ("1.5d", "unknown unit"),
            ("-3d", "not a whole number"),
        ] {
            let e = parse_age(bad).unwrap_err();
            assert!(e.contains(why), "{bad}: {e}");
        }
    }
}
