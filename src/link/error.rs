//! Errors of the link layer and the process exit codes they map to.
//!
//! | code | variant            | meaning                                                        |
//! |-----:|--------------------|----------------------------------------------------------------|
//! |    0 | –                  | success (uploaded, verified unless `--no-verify`)              |
//! |    2 | [`LinkError::BadInput`] | the mission / flags / key file are invalid; nothing was sent |
//! |   10 | [`LinkError::NoHeartbeat`] | no HEARTBEAT from the target within `--heartbeat-timeout-ms` |
//! |   11 | [`LinkError::Timeout`] | the vehicle stopped answering (retries exhausted)          |
//! |   12 | [`LinkError::Nack`] | the vehicle refused with a MAV_MISSION_RESULT (name printed)  |
//! |   13 | [`LinkError::VerifyMismatch`] | read-back differs from what was sent (first item shown) |
//! |   14 | [`LinkError::Protocol`] | the vehicle broke the mission protocol (e.g. early ACCEPTED) |
//! |   15 | [`LinkError::Io`] | socket / file I/O failed (including a send that sent nothing) |
//!
//! Anything else that fails in the CLI glue (e.g. writing the output file) exits with 1.

use super::types::MissionType;
use thiserror::Error;

/// Why a transfer state machine gave up. Pure data (no I/O errors): the state machines never do
/// I/O. Converted into [`LinkError`] by the driver.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum TransferError {
    /// Retries exhausted while waiting for `waiting_for`.
    #[error("timeout: {waiting_for} ({attempts} attempts, {mission_type})")]
    Timeout {
        /// What we were waiting for, e.g. "MISSION_REQUEST for item 3".
        waiting_for: String,
        /// How many times the last message was sent.
        attempts: u32,
        /// Mission type of the transfer.
        mission_type: MissionType,
    },
    /// The vehicle answered with an error MISSION_ACK.
    #[error("vehicle refused {mission_type}: MAV_MISSION_{result}{}", seq_suffix(*.seq))]
    Nack {
        /// MAV_MISSION_RESULT name without the `MAV_MISSION_` prefix (e.g. `NO_SPACE`).
        result: String,
        /// Mission type of the transfer.
        mission_type: MissionType,
        /// The last item sent before the NACK, if any.
        seq: Option<u16>,
    },
    /// The vehicle violated the protocol.
    #[error("protocol error ({mission_type}): {0}", mission_type = .1)]
    Protocol(String, MissionType),
    /// We cancelled the transfer.
    #[error("transfer cancelled ({0})")]
    Cancelled(MissionType),
}

fn seq_suffix(seq: Option<u16>) -> String {
    match seq {
        Some(s) => format!(" (after item {s})"),
        None => String::new(),
    }
}

/// Every way talking to a vehicle can fail. [`LinkError::exit_code`] gives the process exit code.
#[derive(Debug, Error)]
pub enum LinkError {
    /// The mission, a flag or the key file is invalid; detected before any I/O.
    #[error("bad input: {0}")]
    BadInput(String),
    /// No HEARTBEAT from the (requested) target in time.
    #[error("no HEARTBEAT from {target} within {waited_ms} ms on {addr}")]
    NoHeartbeat {
        /// Address we listened on.
        addr: String,
        /// "any system" or "system N component M".
        target: String,
        /// How long we waited.
        waited_ms: u64,
    },
    /// Retries exhausted.
    #[error("{0}")]
    Timeout(TransferError),
    /// The vehicle refused (MAV_MISSION_RESULT other than ACCEPTED).
    #[error("{0}")]
    Nack(TransferError),
    /// Read-back differs from what was sent.
    #[error("verification failed: {0}")]
    VerifyMismatch(String),
    /// Protocol violation by the vehicle (or we cancelled).
    #[error("{0}")]
    Protocol(TransferError),
    /// Socket or transport I/O; `cause` is the underlying error where there is one.
    #[error("I/O: {context}")]
    Io {
        /// What was being done, e.g. "connect udpin:0.0.0.0:14550".
        context: String,
        /// The operating-system or `mavlink` crate error behind it.
        #[source]
        cause: Option<IoCause>,
    },
}

/// The error under a [`LinkError::Io`].
#[derive(Debug, Error)]
pub enum IoCause {
    /// A socket call failed.
    #[error(transparent)]
    Os(#[from] std::io::Error),
    /// The `mavlink` crate could not send.
    #[error(transparent)]
    Send(#[from] mavlink::error::MessageWriteError),
    /// The `mavlink` crate could not receive.
    #[error(transparent)]
    Receive(#[from] mavlink::error::MessageReadError),
}

impl LinkError {
    /// An I/O failure without an underlying error (e.g. a send that wrote nothing).
    pub fn io(context: impl Into<String>) -> Self {
        LinkError::Io {
            context: context.into(),
            cause: None,
        }
    }

    /// An I/O failure caused by `cause`.
    pub fn io_from(context: impl Into<String>, cause: impl Into<IoCause>) -> Self {
        LinkError::Io {
            context: context.into(),
            cause: Some(cause.into()),
        }
    }

    /// Process exit code: BadInput 2, NoHeartbeat 10, Timeout 11, Nack 12, VerifyMismatch 13,
    /// Protocol 14, Io 15 (see the module docs).
    pub fn exit_code(&self) -> u8 {
        match self {
            LinkError::BadInput(_) => 2,
            LinkError::NoHeartbeat { .. } => 10,
            LinkError::Timeout(_) => 11,
            LinkError::Nack(_) => 12,
            LinkError::VerifyMismatch(_) => 13,
            LinkError::Protocol(_) => 14,
            LinkError::Io { .. } => 15,
        }
    }
}

impl From<TransferError> for LinkError {
    fn from(e: TransferError) -> Self {
        match e {
            TransferError::Timeout { .. } => LinkError::Timeout(e),
            TransferError::Nack { .. } => LinkError::Nack(e),
            TransferError::Protocol(..) | TransferError::Cancelled(_) => LinkError::Protocol(e),
        }
    }
}

impl From<mavlink::error::MessageWriteError> for LinkError {
    fn from(e: mavlink::error::MessageWriteError) -> Self {
        LinkError::io_from("send", e)
    }
}

impl From<mavlink::error::MessageReadError> for LinkError {
    fn from(e: mavlink::error::MessageReadError) -> Self {
        LinkError::io_from("receive", e)
    }
}
