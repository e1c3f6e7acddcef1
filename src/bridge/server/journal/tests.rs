//! The journal's tests: rows, frames, events, the crash recovery, the
//! version-1 migration and the retention, on real SQLite databases.

use musculoplan_api::bridge::{ExecutionState, ExecutionStatus, Phase, RigLimits};
use musculoplan_api::calibration_run::{CalibrationRunStatus, CalibrationState};

use super::frames::decode_frames;
use super::schema::SCHEMA;
use super::*;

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
    let mut s = j.get::<ExecutionStatus>(a).await.unwrap().unwrap();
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
    assert_eq!(j.get::<ExecutionStatus>(a).await.unwrap().unwrap(), s);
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
    let all = j.list::<ExecutionStatus>(None, 10).await.unwrap();
    assert_eq!(all.iter().map(|s| s.id).collect::<Vec<_>>(), [b, a]);
    assert_eq!(
        j.list::<ExecutionStatus>(Some("b".into()), 10)
            .await
            .unwrap()
            .len(),
        1
    );
    assert_eq!(j.get::<ExecutionStatus>(99).await.unwrap(), None);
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
        let mut s = j.get::<ExecutionStatus>(id).await.unwrap().unwrap();
        s.state = ExecutionState::Running;
        j.update(&s);
        j.flush().await.unwrap();
    }
    let j = Journal::open(JournalPath::File(path.clone()))
        .await
        .unwrap();
    let s = j.get::<ExecutionStatus>(1).await.unwrap().unwrap();
    assert_eq!(s.state, ExecutionState::Aborted);
    assert!(s.reason.unwrap().contains("restarted"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test]
async fn a_version_1_journal_gains_the_credential_columns() {
    let dir = std::env::temp_dir().join(format!("musculoplan-journal-v1-{}", std::process::id()));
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
    assert_eq!(
        j.get::<ExecutionStatus>(1).await.unwrap().unwrap().rig,
        "old"
    );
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
    let dir = std::env::temp_dir().join(format!("musculoplan-cal-journal-{}", std::process::id()));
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
        let done = j.create("{}".into(), &run, "alice").await.unwrap();
        let live = j.create("{}".into(), &run, "bob").await.unwrap();
        assert_eq!((done, live), (1, 2));
        let mut s = j.get::<CalibrationRunStatus>(done).await.unwrap().unwrap();
        assert_eq!(s.id, done);
        s.state = CalibrationState::Completed;
        s.ended = Some(2.0e9);
        j.update(&s);
        let mut m = j.get::<CalibrationRunStatus>(live).await.unwrap().unwrap();
        m.state = CalibrationState::Measuring;
        j.update(&m);
        j.flush().await.unwrap();
        assert_eq!(
            j.get::<CalibrationRunStatus>(done).await.unwrap().unwrap(),
            s
        );
        let listed = j
            .list::<CalibrationRunStatus>(Some("rig".into()), 10)
            .await
            .unwrap();
        assert_eq!(
            listed.iter().map(|c| c.id).collect::<Vec<_>>(),
            [live, done]
        );
        assert!(
            j.list::<CalibrationRunStatus>(Some("other".into()), 10)
                .await
                .unwrap()
                .is_empty()
        );
        assert_eq!(j.get::<CalibrationRunStatus>(99).await.unwrap(), None);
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
        j.get::<CalibrationRunStatus>(1)
            .await
            .unwrap()
            .unwrap()
            .state,
        CalibrationState::Completed
    );
    let m = j.get::<CalibrationRunStatus>(2).await.unwrap().unwrap();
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
    let dir = std::env::temp_dir().join(format!("musculoplan-retention-{}", std::process::id()));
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
    assert_eq!(j.get::<ExecutionStatus>(1).await.unwrap(), None);
    assert_eq!(
        (frames_of(1).await, j.events_of(1).await.unwrap().len()),
        (0, 0)
    );
    assert_eq!(frames_of(2).await, 5000);
    assert_eq!(j.list::<ExecutionStatus>(None, 100).await.unwrap().len(), 7);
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
    assert!(
        j.get::<ExecutionStatus>(3).await.unwrap().is_some(),
        "the row stays"
    );

    // A bound the running execution alone exceeds: every finished
    // execution goes, the running one keeps every frame.
    let tiny = Retention {
        max_age: None,
        max_bytes: Some(one / 2),
    };
    let r = j.prune(tiny, NOW).await.unwrap();
    let left: Vec<u64> = j
        .list::<ExecutionStatus>(None, 100)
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
