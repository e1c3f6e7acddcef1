//! What both ends of the bridge share: pure logic, no I/O, built with or
//! without the `server` feature.
//!
//! - [`safety`]: validated rig limits and the slew limiter, applied on both
//!   ends of the link;
//! - [`profile`]: the set-point generator (smooth ramp, hold or a tracking
//!   command, release);
//! - [`command`]: the checks a tracking command passes before it is
//!   streamed (shape, values, the slew of its resampled frames);
//! - [`codec`]: the binary, line and JSON encodings of a rig frame;
//! - [`settling`]: when a rig has settled at rest under a constant tension,
//!   and its averaged pose (a calibration run's measurement);
//! - [`rig_id`]: which rig ids are valid;
//! - [`timing`]: interval statistics (the jitter) of a frame stream, and
//!   how late a frame may be before the controller re-anchors;
//! - [`token`]: the bearer token, which `Debug` never prints.

pub mod codec;
pub mod command;
pub mod profile;
pub mod rig_id;
pub mod safety;
pub mod settling;
pub mod timing;
pub mod token;
