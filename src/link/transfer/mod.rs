//! Sans-IO state machines for the MAVLink mission protocol: [`Upload`], [`Download`], [`Clear`].
//!
//! A machine never touches a socket or a clock: the driver feeds it [`Event`]s with the current
//! time in milliseconds and performs the [`Action`]s it returns. Time only moves through the
//! `now_ms` argument, so tests run with a fake clock.
//!
//! The three machines share one [`Core`] for what they have in common: the gate that keeps only
//! mission messages from the target, addressed to us, for the transfer's mission type; the retry
//! counter and deadline; giving up and cancelling with `MISSION_ACK(OPERATION_CANCELLED)`. Each
//! machine supplies only its own steps (`Steps`: its opening message, what it re-sends, how it
//! answers a message); the one [`Transfer`] impl over them runs the rest.
//!
//! Protocol (mavlink-devguide `services/mission.md`), with these decisions:
//! - Upload ([`upload`]): MISSION_COUNT → answer MISSION_REQUEST_INT **and legacy
//!   MISSION_REQUEST (40)** with MISSION_ITEM_INT → MISSION_ACK. Silence after COUNT re-sends
//!   COUNT every `timeout_ms`; silence after an item re-sends the newest item sent every
//!   `item_timeout_ms` (not an earlier one answered to a stale re-request: once all are out,
//!   only the last item can bring back a lost final ACK). A re-request of an earlier item is
//!   answered again and counts as a retry of the current item; a request beyond the next item
//!   is ignored. A new (next) request resets the retry budget. After `retries` re-sends the
//!   machine sends MISSION_ACK(OPERATION_CANCELLED) and fails with a timeout.
//! - An ACCEPTED ack before the last item was sent is a protocol error; an ACCEPTED ack before
//!   the first request (while still sending COUNT) is taken as a stale ack of an earlier transfer
//!   and ignored. Every other result is a NACK and ends the transfer, except ArduPilot's
//!   INVALID_SEQUENCE, which ArduPilot sends for an out-of-order item and then carries on (it
//!   also refunds the retry that provoked it: ArduPilot re-requests only every ~1 s).
//! - Traffic from other systems/components, addressed to other GCSs, or for another mission type
//!   is ignored.
//! - Download ([`download`]): MISSION_REQUEST_LIST → MISSION_COUNT → MISSION_REQUEST_INT(i) →
//!   MISSION_ITEM_INT (or legacy MISSION_ITEM) → MISSION_ACK(ACCEPTED). Out-of-sequence items
//!   are dropped and the expected one re-requested on the item timeout. INVALID_SEQUENCE and
//!   ERROR acks are ignored too (we never request beyond the count, so they are ArduPilot's late
//!   answers to items re-sent during the preceding upload).
//! - Clear ([`clear`]): MISSION_CLEAR_ALL → MISSION_ACK, re-sent on `timeout_ms`.

// The legacy MISSION_REQUEST / MISSION_ITEM are deprecated in common.xml but the protocol
// still requires answering them (ArduPilot sends MISSION_REQUEST).
#![allow(deprecated)]

mod clear;
mod download;
mod upload;

pub use clear::Clear;
pub use download::Download;
pub use upload::Upload;

use super::error::TransferError;
use super::proto::{self, ItemInt};
use super::types::MissionType;
use mavlink::dialects::common::{
    MavMessage, MavMissionResult, MISSION_ACK_DATA, MISSION_REQUEST_INT_DATA,
};

/// Timeouts and retries (defaults: the protocol's recommendation, 1500 ms / 250 ms / 5, and
/// 3000 ms of NO_SPACE retries).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RetryPolicy {
    /// Timeout for COUNT / REQUEST_LIST / CLEAR_ALL, ms.
    pub timeout_ms: u64,
    /// Timeout per item, ms.
    pub item_timeout_ms: u64,
    /// Re-sends of one message before giving up.
    pub retries: u32,
    /// How long a MAV_MISSION_NO_SPACE answer to MISSION_COUNT is retried (COUNT re-sent every
    /// `timeout_ms`) before it counts as a refusal, ms: ArduCopter SITL answered NO_SPACE to a
    /// 39-item mission within ~1 s of boot and accepted it 2 s later (issue 11). 0 = never.
    pub no_space_retry_ms: u64,
}

impl Default for RetryPolicy {
    fn default() -> Self {
        RetryPolicy {
            timeout_ms: 1500,
            item_timeout_ms: 250,
            retries: 5,
            no_space_retry_ms: 3000,
        }
    }
}

/// Who talks to whom.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ids {
    /// Our system id (GCS, 255 by default).
    pub gcs_system: u8,
    /// Our component id (190, MAV_COMP_ID_MISSIONPLANNER, by default).
    pub gcs_component: u8,
    /// The vehicle's system id.
    pub target_system: u8,
    /// The vehicle's component id (0 = accept any component of the target system).
    pub target_component: u8,
}

impl Ids {
    /// Whether (system, component) is the vehicle we talk to.
    pub fn is_from_target(&self, system: u8, component: u8) -> bool {
        system == self.target_system
            && (self.target_component == 0 || component == self.target_component)
    }

    /// Whether a message with this `target_system` is for us (ours or broadcast 0).
    pub fn addressed_to_us(&self, target_system: u8) -> bool {
        target_system == 0 || target_system == self.gcs_system
    }
}

/// A message as it arrived, with the sender from its MAVLink header.
#[derive(Debug, Clone)]
pub struct Received {
    /// Sender's system id.
    pub system: u8,
    /// Sender's component id.
    pub component: u8,
    /// The message.
    pub message: MavMessage,
}

/// Input to a machine.
// Messages are moved through once; boxing them would only add allocations.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Event {
    /// A message from the link.
    Msg(Received),
    /// Time passed (the machine checks its deadline).
    Tick,
}

impl Event {
    /// [`Event::Msg`] of `message` from (`system`, `component`).
    pub fn msg(system: u8, component: u8, message: MavMessage) -> Self {
        Event::Msg(Received {
            system,
            component,
            message,
        })
    }
}

/// Result of a finished transfer.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The vehicle accepted `count` items.
    Uploaded {
        /// Items sent.
        count: u16,
    },
    /// Every item was sent, then the vehicle answered `result` instead of ACCEPTED: ArduPilot's
    /// answer to an item it no longer expects (`GCS_MAVLINK::handle_mission_item` in
    /// `GCS_Common.cpp`: `if (!prot->receiving) send_mission_ack(..., MAV_MISSION_ERROR)`), so
    /// most likely it finished, stored the list, and its ACCEPTED was lost; but a refusal of the
    /// last item reads the same. Only a read-back can tell.
    Unconfirmed {
        /// Items sent.
        count: u16,
        /// MAV_MISSION_RESULT name of the answer (`ERROR`).
        result: String,
    },
    /// The items read from the vehicle.
    Downloaded(Vec<ItemInt>),
    /// The vehicle cleared the list.
    Cleared,
}

/// What the driver must do.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Action {
    /// Send this message to the target.
    Send(MavMessage),
    /// `done` of `total` items transferred (for a progress bar).
    Progress {
        /// Items done.
        done: u16,
        /// Items in the transfer.
        total: u16,
    },
    /// Finished successfully.
    Done(Outcome),
    /// Finished with an error.
    Failed(TransferError),
}

/// Common interface of the three machines (the driver runs any of them). Every time is in
/// milliseconds on the driver's clock.
pub trait Transfer {
    /// Sends the first message.
    fn start(&mut self, now_ms: u64) -> Vec<Action>;
    /// Feeds an event.
    fn handle(&mut self, ev: Event, now_ms: u64) -> Vec<Action>;
    /// Aborts: tells the vehicle (MISSION_ACK OPERATION_CANCELLED where the protocol has it).
    fn cancel(&mut self, now_ms: u64) -> Vec<Action>;
    /// When the next [`Event::Tick`] is due, ms (None when finished).
    fn deadline_ms(&self) -> Option<u64>;
}

/// `now_ms + ms`, saturating: a timeout of any size means "that much later, or never", not an
/// overflow panic (debug) or a deadline in the past (release). The CLI bounds its timeout flags
/// to one hour, but the library takes any u64. Fuzz finding, see docs/FUZZING.md.
fn later(now_ms: u64, ms: u64) -> u64 {
    now_ms.saturating_add(ms)
}

fn request_int_msg(ids: &Ids, ty: MissionType, seq: u16) -> MavMessage {
    MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq,
        target_system: ids.target_system,
        target_component: ids.target_component,
        mission_type: ty.to_mav(),
    })
}

fn nack(result: MavMissionResult, ty: MissionType, seq: Option<u16>) -> TransferError {
    TransferError::Nack {
        result: proto::result_name(result as u8),
        mission_type: ty,
        seq,
        repeated_ms: 0,
    }
}

/// A mission-protocol message that passed the [`Core::gate`].
#[derive(Debug)]
enum Inbound {
    /// MISSION_REQUEST_INT, or the legacy MISSION_REQUEST, for this seq.
    Request(u16),
    /// MISSION_ACK with this result.
    Ack(MavMissionResult),
    /// MISSION_COUNT.
    Count(u16),
    /// MISSION_ITEM_INT, or the legacy MISSION_ITEM (converted to degE7).
    Item(ItemInt),
}

/// What every machine does the same way: the gate, the retry counter, the deadline, giving up
/// and cancelling.
#[derive(Debug)]
struct Core {
    ids: Ids,
    policy: RetryPolicy,
    ty: MissionType,
    /// Between `start` and the end (Done or Failed).
    running: bool,
    /// Sends of the message we wait on an answer for (1 = sent once).
    attempts: u32,
    deadline_ms: u64,
}

impl Core {
    fn new(ids: Ids, policy: RetryPolicy, ty: MissionType) -> Self {
        Core {
            ids,
            policy,
            ty,
            running: false,
            attempts: 0,
            deadline_ms: u64::MAX,
        }
    }

    /// Starts running: the first message is sent now, answered within `timeout_ms`.
    fn begin(&mut self, now_ms: u64, timeout_ms: u64) {
        self.running = true;
        self.attempts = 1;
        self.arm(now_ms, timeout_ms);
    }

    fn arm(&mut self, now_ms: u64, timeout_ms: u64) {
        self.deadline_ms = later(now_ms, timeout_ms);
    }

    /// A fresh wait (a new item): one send, a new deadline.
    fn fresh(&mut self, now_ms: u64, timeout_ms: u64) {
        self.attempts = 1;
        self.arm(now_ms, timeout_ms);
    }

    /// A re-send now: one more attempt, a new deadline.
    fn retry(&mut self, now_ms: u64, timeout_ms: u64) {
        self.attempts += 1;
        self.arm(now_ms, timeout_ms);
    }

    fn due(&self, now_ms: u64) -> bool {
        now_ms >= self.deadline_ms
    }

    fn out_of_retries(&self) -> bool {
        self.attempts > self.policy.retries
    }

    /// Ends the transfer with `a`.
    fn end(&mut self, a: Action) -> Vec<Action> {
        self.running = false;
        vec![a]
    }

    /// Our MISSION_ACK with `result` for this transfer's type.
    fn ack(&self, result: MavMissionResult) -> Action {
        Action::Send(MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: self.ids.target_system,
            target_component: self.ids.target_component,
            mavtype: result,
            mission_type: self.ty.to_mav(),
            opaque_id: 0,
        }))
    }

    /// Ends the transfer failing with `error`, after MISSION_ACK(OPERATION_CANCELLED) with `ack`.
    fn fail(&mut self, error: TransferError, ack: bool) -> Vec<Action> {
        self.running = false;
        let mut out = Vec::with_capacity(2);
        if ack {
            out.push(self.ack(MavMissionResult::MAV_MISSION_OPERATION_CANCELLED));
        }
        out.push(Action::Failed(error));
        out
    }

    /// Retries exhausted: (with `ack`, tell the vehicle we cancel, then) fail with a timeout.
    fn give_up(&mut self, waiting_for: String, ack: bool) -> Vec<Action> {
        let error = TransferError::Timeout {
            waiting_for,
            attempts: self.attempts,
            mission_type: self.ty,
        };
        self.fail(error, ack)
    }

    /// [`Transfer::cancel`]: nothing once finished; else (with `ack`, the cancel ack and) a
    /// [`TransferError::Cancelled`] failure.
    fn cancel(&mut self, ack: bool) -> Vec<Action> {
        if !self.running {
            return vec![];
        }
        self.fail(TransferError::Cancelled(self.ty), ack)
    }

    fn deadline_ms(&self) -> Option<u64> {
        self.running.then_some(self.deadline_ms)
    }

    /// The mission message in `r`, if it is from the target and addressed to us, with its
    /// mission type (None for a wire value we do not know). Everything else is None.
    fn gate(&self, r: &Received) -> Option<(Inbound, Option<MissionType>)> {
        if !self.ids.is_from_target(r.system, r.component) {
            return None;
        }
        let (to, t, m) = match &r.message {
            MavMessage::MISSION_REQUEST_INT(d) => {
                (d.target_system, d.mission_type, Inbound::Request(d.seq))
            }
            MavMessage::MISSION_REQUEST(d) => {
                (d.target_system, d.mission_type, Inbound::Request(d.seq))
            }
            MavMessage::MISSION_ACK(d) => {
                (d.target_system, d.mission_type, Inbound::Ack(d.mavtype))
            }
            MavMessage::MISSION_COUNT(d) => {
                (d.target_system, d.mission_type, Inbound::Count(d.count))
            }
            MavMessage::MISSION_ITEM_INT(d) => (
                d.target_system,
                d.mission_type,
                Inbound::Item(proto::from_item_int(d)),
            ),
            MavMessage::MISSION_ITEM(d) => (
                d.target_system,
                d.mission_type,
                Inbound::Item(proto::from_item_float(d)),
            ),
            _ => return None,
        };
        self.ids
            .addressed_to_us(to)
            .then(|| (m, MissionType::from_mav(t)))
    }
}

/// What a machine does its own way. The [`Transfer`] impl over it does what every machine does
/// the same way: start by sending the opening message, ignore everything once finished, gate
/// the messages, and at the deadline re-send (the opening message on `timeout_ms` until the
/// first answer, then the machine's item message on `item_timeout_ms`) or give up; cancel.
trait Steps {
    /// Whether giving up and cancelling tell the vehicle with MISSION_ACK(OPERATION_CANCELLED)
    /// (the clear protocol has no such ack).
    const CANCEL_ACK: bool = true;
    fn core(&self) -> &Core;
    fn core_mut(&mut self) -> &mut Core;
    /// Back to the opening phase (at `start`).
    fn reset(&mut self) {}
    /// The message that opens the transfer: MISSION_COUNT, MISSION_REQUEST_LIST or
    /// MISSION_CLEAR_ALL.
    fn opening_msg(&self) -> MavMessage;
    /// Past the opening phase, the message re-sent on the item timeout (None before).
    fn item_resend(&self) -> Option<MavMessage>;
    /// Whether a gated message for mission type `t` (None: unknown) is for this transfer.
    fn takes(&self, t: Option<MissionType>) -> bool {
        t == Some(self.core().ty)
    }
    /// A message that passed the gate and [`Steps::takes`].
    fn on_inbound(&mut self, m: Inbound, now_ms: u64) -> Vec<Action>;
    /// What the machine waits for, for the timeout error.
    fn waiting_for(&self) -> String;
    /// The deadline passed with the retries used up.
    fn expire(&mut self, _now_ms: u64) -> Vec<Action> {
        let waiting_for = self.waiting_for();
        self.core_mut().give_up(waiting_for, Self::CANCEL_ACK)
    }
}

impl<M: Steps> Transfer for M {
    fn start(&mut self, now_ms: u64) -> Vec<Action> {
        self.reset();
        let timeout_ms = self.core().policy.timeout_ms;
        self.core_mut().begin(now_ms, timeout_ms);
        vec![Action::Send(self.opening_msg())]
    }

    fn handle(&mut self, ev: Event, now_ms: u64) -> Vec<Action> {
        if !self.core().running {
            return vec![];
        }
        match ev {
            Event::Msg(r) => match self.core().gate(&r) {
                Some((m, t)) if self.takes(t) => self.on_inbound(m, now_ms),
                _ => vec![],
            },
            Event::Tick if !self.core().due(now_ms) => vec![],
            Event::Tick if self.core().out_of_retries() => self.expire(now_ms),
            Event::Tick => {
                let p = self.core().policy;
                let (timeout_ms, msg) = match self.item_resend() {
                    Some(m) => (p.item_timeout_ms, m),
                    None => (p.timeout_ms, self.opening_msg()),
                };
                self.core_mut().retry(now_ms, timeout_ms);
                vec![Action::Send(msg)]
            }
        }
    }

    fn cancel(&mut self, _now_ms: u64) -> Vec<Action> {
        self.core_mut().cancel(Self::CANCEL_ACK)
    }

    fn deadline_ms(&self) -> Option<u64> {
        self.core().deadline_ms()
    }
}

/// Helpers shared by the machines' tests.
#[cfg(test)]
pub(crate) mod test_util {
    use super::*;
    use crate::link::proto::tests::sample_mission;
    use crate::link::types::Autopilot;
    use mavlink::dialects::common::{MISSION_COUNT_DATA, MISSION_REQUEST_DATA};

    pub const V: (u8, u8) = (1, 1);

    pub fn ids() -> Ids {
        Ids {
            gcs_system: 255,
            gcs_component: 190,
            target_system: 1,
            target_component: 1,
        }
    }

    pub fn items(n: usize, ap: Autopilot) -> Vec<ItemInt> {
        let mut m = sample_mission(n);
        m.items.truncate(n);
        proto::mission_items(&m, ap).unwrap()
    }

    pub fn up(n: usize) -> Upload {
        Upload::new(
            ids(),
            RetryPolicy::default(),
            Autopilot::Px4,
            MissionType::Mission,
            items(n, Autopilot::Px4),
        )
    }

    pub fn req(seq: u16) -> Event {
        req_t(seq, MissionType::Mission)
    }

    pub fn req_t(seq: u16, ty: MissionType) -> Event {
        Event::msg(
            V.0,
            V.1,
            MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq,
                target_system: 255,
                target_component: 190,
                mission_type: ty.to_mav(),
            }),
        )
    }

    pub fn req_legacy(seq: u16) -> Event {
        Event::msg(
            V.0,
            V.1,
            MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
                seq,
                target_system: 255,
                target_component: 190,
                mission_type: MissionType::Mission.to_mav(),
            }),
        )
    }

    pub fn ack(r: MavMissionResult) -> Event {
        ack_t(r, MissionType::Mission)
    }

    pub fn ack_t(r: MavMissionResult, ty: MissionType) -> Event {
        Event::msg(
            V.0,
            V.1,
            MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                target_system: 255,
                target_component: 190,
                mavtype: r,
                mission_type: ty.to_mav(),
                opaque_id: 0,
            }),
        )
    }

    pub fn count_ev(n: u16, ty: MissionType) -> Event {
        Event::msg(
            1,
            1,
            MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count: n,
                target_system: 255,
                target_component: 190,
                mission_type: ty.to_mav(),
                opaque_id: 0,
            }),
        )
    }

    pub fn item_ev(it: &ItemInt) -> Event {
        Event::msg(1, 1, proto::item_message(it, 255, 190))
    }

    pub fn sent(a: &[Action]) -> Vec<&MavMessage> {
        a.iter()
            .filter_map(|a| match a {
                Action::Send(m) => Some(m),
                _ => None,
            })
            .collect()
    }

    pub fn sent_item_seq(a: &[Action]) -> Vec<u16> {
        sent(a)
            .iter()
            .filter_map(|m| match m {
                MavMessage::MISSION_ITEM_INT(d) => Some(d.seq),
                _ => None,
            })
            .collect()
    }

    pub fn failed(a: &[Action]) -> Option<&TransferError> {
        a.iter().find_map(|a| match a {
            Action::Failed(e) => Some(e),
            _ => None,
        })
    }

    pub fn done(a: &[Action]) -> Option<&Outcome> {
        a.iter().find_map(|a| match a {
            Action::Done(o) => Some(o),
            _ => None,
        })
    }

    pub fn is_count(a: &[Action]) -> bool {
        sent(a)
            .iter()
            .any(|m| matches!(m, MavMessage::MISSION_COUNT(_)))
    }

    pub fn is_cancel_ack(a: &[Action]) -> bool {
        sent(a).iter().any(|m| {
            matches!(m, MavMessage::MISSION_ACK(d)
                if d.mavtype == MavMissionResult::MAV_MISSION_OPERATION_CANCELLED)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::test_util::*;
    use super::*;
    use crate::link::types::Autopilot;

    #[test]
    fn huge_timeouts_saturate_instead_of_overflowing() {
        // Fuzz finding (docs/FUZZING.md): `now + item_timeout_ms` overflowed for timeouts near
        // u64::MAX (the library takes any u64): a panic in debug builds, a deadline in the past
        // (immediate re-sends) in release. Now "that much later" saturates at u64::MAX.
        let huge = RetryPolicy {
            timeout_ms: u64::MAX - 3,
            item_timeout_ms: u64::MAX,
            retries: 1,
            no_space_retry_ms: u64::MAX,
        };
        let mut u = Upload::new(
            ids(),
            huge,
            Autopilot::Px4,
            MissionType::Mission,
            items(2, Autopilot::Px4),
        );
        u.start(1000);
        assert_eq!(u.deadline_ms(), Some(u64::MAX));
        assert_eq!(sent_item_seq(&u.handle(req(0), 2000)), vec![0]);
        assert_eq!(u.deadline_ms(), Some(u64::MAX));
        assert!(u.handle(Event::Tick, u64::MAX - 1).is_empty());
        assert_eq!(sent_item_seq(&u.handle(Event::Tick, u64::MAX)), vec![0]);
        assert!(failed(&u.handle(Event::Tick, u64::MAX)).is_some());

        let mut d = Download::new(ids(), huge, MissionType::Mission);
        d.start(2);
        assert_eq!(d.deadline_ms(), Some(u64::MAX - 1));
        d.handle(count_ev(2, MissionType::Mission), 10);
        assert_eq!(d.deadline_ms(), Some(u64::MAX));
        let mut c = Clear::new(ids(), huge, MissionType::Mission);
        c.start(u64::MAX - 1);
        assert_eq!(c.deadline_ms(), Some(u64::MAX));
    }

    #[test]
    fn cancel_sends_cancelled_ack() {
        let mut u = up(3);
        u.start(0);
        u.handle(req(0), 0);
        let a = u.cancel(1);
        assert!(is_cancel_ack(&a));
        assert!(matches!(failed(&a), Some(TransferError::Cancelled(_))));
        assert!(u.handle(req(1), 2).is_empty());
        assert!(u.cancel(3).is_empty());
        let mut d = Download::new(ids(), RetryPolicy::default(), MissionType::Mission);
        d.start(0);
        assert!(is_cancel_ack(&d.cancel(1)));
    }
}
