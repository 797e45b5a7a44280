//! Mission upload/download over MAVLink (SPEC §9).
//!
//! Layers, top to bottom:
//! - [`proto`]: [`Mission`](crate::mission::Mission) → wire items ([`proto::ItemInt`]), the one
//!   degree → degE7 conversion, autopilot conventions, validation.
//! - [`storage`]: what ArduPilot and PX4 keep of each item and return on read-back (from their
//!   source), the read-back comparison, warnings for dropped fields.
//! - [`transfer`]: sans-IO state machines (upload, download, clear) driven by events and a
//!   millisecond clock.
//! - [`driver`]: tokio and sockets: connects, waits for the vehicle's HEARTBEAT, sends ours at
//!   1 Hz, signs, and runs the state machines; [`udp`] is its datagram-at-a-time UDP transport.
//! - [`outcome`]: what an upload achieved (ACCEPTED, verified, unclear, read-back failed).
//! - [`session`]: a whole upload or download over a [`Link`] as the commands run it: the safety
//!   check first, then per list clear, upload, verify, strict read-back; progress as [`Step`]s.
//! - [`error`]: [`LinkError`] and its exit codes; [`types`]: [`MissionType`] and [`Autopilot`],
//!   shared by all of the above.
//!
//! See `src/link/README.md` for decisions and measured numbers.

#[cfg(test)]
mod chaos_tests;
pub mod driver;
pub mod error;
#[doc(hidden)]
pub mod fake;
#[doc(hidden)]
pub mod monitor;
pub mod outcome;
pub mod proto;
pub mod session;
pub mod storage;
pub mod transfer;
pub mod types;
pub mod udp;

pub use driver::{load_signing_key, Conn, Link, LinkConfig, MavTransport, Vehicle};
pub use error::{IoCause, LinkError, TransferError};
pub use outcome::{Ack, UploadReport};
pub use proto::ItemInt;
pub use session::{Downloaded, PreparedUpload, Step, UploadError, UploadOptions, Uploaded};
pub use transfer::{Action, Event, Ids, Outcome, Received, RetryPolicy, Transfer};
pub use types::{Autopilot, MissionType};
