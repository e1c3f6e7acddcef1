//! The journal's frame records: each frame sent is [`FRAME_RECORD`] bytes,
//! little-endian, `u64 seq, f64 t, u8 phase, 6 × f64 tension`, stored in
//! batches of up to [`FRAME_BATCH`] frames per `frames` row.

use musculoplan_api::bridge::{Frame, Phase};

use super::JournalError;

/// Bytes per journalled frame.
pub const FRAME_RECORD: usize = 65;
/// Frames per journalled batch (≈ 0.25 s at 1 kHz).
pub const FRAME_BATCH: usize = 250;

/// Appends one frame to a batch buffer in the journal's record layout.
pub fn encode_frame(buf: &mut Vec<u8>, f: &Frame) {
    buf.extend_from_slice(&f.seq.to_le_bytes());
    buf.extend_from_slice(&f.t.to_le_bytes());
    buf.push(f.phase.code());
    for x in f.tension {
        buf.extend_from_slice(&x.to_le_bytes());
    }
}

pub(super) fn decode_frames(id: u64, data: &[u8]) -> Result<Vec<Frame>, JournalError> {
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
