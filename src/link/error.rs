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
//! |   16 | [`LinkError::ReadbackFailed`] | uploaded and ACCEPTED, but the read-back failed: on the vehicle, unverified |
//! |   17 | [`LinkError::Unconfirmed`] | every item sent, the vehicle answered ERROR instead of ACCEPTED, and no read-back settled it: probably stored, not verified |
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
    #[error("vehicle refused {mission_type}: MAV_MISSION_{result}{}{}", seq_suffix(*.seq), repeated_suffix(*.repeated_ms))]
    Nack {
        /// MAV_MISSION_RESULT name without the `MAV_MISSION_` prefix (e.g. `NO_SPACE`).
        result: String,
        /// Mission type of the transfer.
        mission_type: MissionType,
        /// The last item sent before the NACK, if any.
        seq: Option<u16>,
        /// For how long the vehicle kept giving this answer to re-sent requests, ms (0: the
        /// first answer was final).
        repeated_ms: u64,
    },
    /// The vehicle violated the protocol.
    #[error("protocol error ({mission_type}): {0}", mission_type = .1)]
    Protocol(String, MissionType),
    /// We cancelled the transfer.
    #[error("transfer cancelled ({0})")]
    Cancelled(MissionType),
}

fn signing_hint(signed_frames: u64) -> String {
    match signed_frames {
        0 => String::new(),
        n => format!(
            "; the vehicle signs its messages ({n} signed frame{} received) and ours are \
             unsigned: it probably requires --signing-key",
            if n == 1 { "" } else { "s" }
        ),
    }
}

fn repeated_suffix(ms: u64) -> String {
    match ms {
        0 => String::new(),
        ms => format!(
            ", still after {:.1} s of re-sending MISSION_COUNT",
            ms as f64 / 1000.0
        ),
    }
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
    #[error("{error}{}", signing_hint(*.signed_frames))]
    Timeout {
        /// What we waited for.
        error: TransferError,
        /// Signed frames received from the vehicle while we do not sign (the driver counts
        /// them on UDP): the vehicle probably ignores our unsigned messages.
        signed_frames: u64,
    },
    /// The vehicle refused (MAV_MISSION_RESULT other than ACCEPTED).
    #[error("{0}")]
    Nack(TransferError),
    /// Read-back differs from what was sent.
    #[error("verification failed: {0}")]
    VerifyMismatch(String),
    /// Protocol violation by the vehicle (or we cancelled).
    #[error("{0}")]
    Protocol(TransferError),
    /// The vehicle ACCEPTED the upload but reading it back failed: the list is on the vehicle,
    /// unverified.
    #[error("{ty} read-back failed (the {ty} is on the vehicle, ACCEPTED, but unverified)")]
    ReadbackFailed {
        /// The list.
        ty: MissionType,
        /// Why the read-back failed.
        #[source]
        source: Box<LinkError>,
    },
    /// Every item was sent, then the vehicle answered `result` (ERROR) instead of ACCEPTED, and
    /// no read-back settled it: probably stored, not verified.
    #[error(
        "{ty} probably stored, not verified: every item was sent, then the vehicle answered \
         MAV_MISSION_{result} instead of ACCEPTED (ArduPilot's answer to an item once it holds \
         the whole list: its ACCEPTED was probably lost){}",
        match .readback { None => "; read it back (riskroute download) to check", Some(_) => "; the read-back failed" }
    )]
    Unconfirmed {
        /// The list.
        ty: MissionType,
        /// MAV_MISSION_RESULT name.
        result: String,
        /// Why the read-back failed (None: verification was off).
        #[source]
        readback: Option<Box<LinkError>>,
    },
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
    /// Protocol 14, Io 15, ReadbackFailed 16, Unconfirmed 17 (see the module docs).
    pub fn exit_code(&self) -> u8 {
        match self {
            LinkError::BadInput(_) => 2,
            LinkError::NoHeartbeat { .. } => 10,
            LinkError::Timeout { .. } => 11,
            LinkError::Nack(_) => 12,
            LinkError::VerifyMismatch(_) => 13,
            LinkError::Protocol(_) => 14,
            LinkError::Io { .. } => 15,
            LinkError::ReadbackFailed { .. } => 16,
            LinkError::Unconfirmed { .. } => 17,
        }
    }
}

impl From<TransferError> for LinkError {
    fn from(e: TransferError) -> Self {
        match e {
            TransferError::Timeout { .. } => LinkError::Timeout {
                error: e,
                signed_frames: 0,
            },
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
