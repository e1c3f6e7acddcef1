//! The controller PC's side of the bridge (`musculoplan bridge`): it
//! connects to the server, checks every frame again and writes the
//! set-points to the rig.
//!
//! - [`client`]: the command line, the frame-by-frame decisions (watchdog,
//!   latch) and the async loop with its reconnection;
//! - [`jitter`]: the re-timing of set-points on the controller's clock;
//! - [`sink`]: where set-points go (UDP, serial, stdout, the simulated rig,
//!   ROS 2), and `sink::runner`, the thread that owns the sink (real-time
//!   if asked);
//! - [`rig`]: the simulated rig behind the `sim` sink, integrating Eq. (9)
//!   under the streamed tension.

pub mod client;
pub mod jitter;
pub mod rig;
pub mod sink;
