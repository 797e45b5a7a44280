//! Sans-IO state machines for the MAVLink mission protocol: [`Upload`], [`Download`], [`Clear`].
//!
//! A machine never touches a socket or a clock: the driver feeds it [`Event`]s with the current
//! time in milliseconds and performs the [`Action`]s it returns. Time only moves through the
//! `now` argument, so tests run with a fake clock.
//!
//! Protocol (mavlink-devguide `services/mission.md`), with these decisions:
//! - Upload: MISSION_COUNT → answer MISSION_REQUEST_INT **and legacy MISSION_REQUEST (40)** with
//!   MISSION_ITEM_INT → MISSION_ACK. Silence after COUNT re-sends COUNT every `timeout_ms`;
//!   silence after an item re-sends the newest item sent every `item_timeout_ms` (not an
//!   earlier one answered to a stale re-request: once all are out, only the last item can bring
//!   back a lost final ACK). A re-request of an earlier
//!   item is answered again and counts as a retry of the current item; a request beyond the next
//!   item is ignored. A new (next) request resets the retry budget. After `retries` re-sends the
//!   machine sends MISSION_ACK(OPERATION_CANCELLED) and fails with a timeout.
//! - An ACCEPTED ack before the last item was sent is a protocol error; an ACCEPTED ack before
//!   the first request (while still sending COUNT) is taken as a stale ack of an earlier transfer
//!   and ignored. Every other result is a NACK and ends the transfer, except ArduPilot's
//!   INVALID_SEQUENCE, which ArduPilot sends for an out-of-order item and then carries on (it
//!   also refunds the retry that provoked it: ArduPilot re-requests only every ~1 s).
//! - Traffic from other systems/components, addressed to other GCSs, or for another mission type
//!   is ignored.
//! - Download: MISSION_REQUEST_LIST → MISSION_COUNT → MISSION_REQUEST_INT(i) → MISSION_ITEM_INT
//!   (or legacy MISSION_ITEM) → MISSION_ACK(ACCEPTED). Out-of-sequence items are dropped and the
//!   expected one re-requested on the item timeout. An INVALID_SEQUENCE ack is ignored too (we
//!   never request beyond the count, so it is a late answer to the preceding upload).
//! - Clear: MISSION_CLEAR_ALL → MISSION_ACK, re-sent on `timeout_ms`.

// The legacy MISSION_REQUEST / MISSION_ITEM are deprecated in common.xml but the protocol
// still requires answering them (ArduPilot sends MISSION_REQUEST).
#![allow(deprecated)]

use super::error::TransferError;
use super::proto::{self, Autopilot, ItemInt, MissionType};
use mavlink::dialects::common::{
    MavMessage, MavMissionResult, MISSION_ACK_DATA, MISSION_CLEAR_ALL_DATA, MISSION_COUNT_DATA,
    MISSION_REQUEST_INT_DATA, MISSION_REQUEST_LIST_DATA,
};

/// Timeouts and retries (defaults: the protocol's recommendation, 1500 ms / 250 ms / 5).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RetryPolicy {
    /// Timeout for COUNT / REQUEST_LIST / CLEAR_ALL, ms.
    pub timeout_ms: u64,
    /// Timeout per item, ms.
    pub item_timeout_ms: u64,
    /// Re-sends of one message before giving up.
    pub retries: u32,
}

impl Default for RetryPolicy {
    fn default() -> Self {
        RetryPolicy {
            timeout_ms: 1500,
            item_timeout_ms: 250,
            retries: 5,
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
    fn is_from_target(&self, sys: u8, comp: u8) -> bool {
        sys == self.target_system && (self.target_component == 0 || comp == self.target_component)
    }

    fn addressed_to_us(&self, target_system: u8) -> bool {
        target_system == 0 || target_system == self.gcs_system
    }
}

/// Input to a machine.
// Messages are moved through once; boxing them would only add allocations.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Event {
    /// A message from (system, component).
    Msg(u8, u8, MavMessage),
    /// Time passed (the machine checks its deadline).
    Tick,
}

/// Result of a finished transfer.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The vehicle accepted `count` items.
    Uploaded {
        /// Items sent.
        count: u16,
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

/// Common interface of the three machines (the driver runs any of them).
pub trait Transfer {
    /// Sends the first message.
    fn start(&mut self, now: u64) -> Vec<Action>;
    /// Feeds an event.
    fn handle(&mut self, ev: Event, now: u64) -> Vec<Action>;
    /// Aborts: tells the vehicle (MISSION_ACK OPERATION_CANCELLED where the protocol has it).
    fn cancel(&mut self, now: u64) -> Vec<Action>;
    /// When the next [`Event::Tick`] is due (None when finished).
    fn deadline(&self) -> Option<u64>;
}

/// `now + ms`, saturating: a timeout of any size (the CLI takes any u64) means "that much
/// later, or never", not an overflow panic (debug) or a deadline in the past (release).
/// Fuzz finding, see docs/FUZZING.md.
fn later(now: u64, ms: u64) -> u64 {
    now.saturating_add(ms)
}

fn ack_msg(ids: &Ids, ty: MissionType, result: MavMissionResult) -> MavMessage {
    MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: ids.target_system,
        target_component: ids.target_component,
        mavtype: result,
        mission_type: ty.to_mav(),
        opaque_id: 0,
    })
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
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum UpStep {
    Idle,
    SendCount,
    SendItems,
    Finished,
}

/// Upload of one mission type.
#[derive(Debug)]
pub struct Upload {
    ids: Ids,
    policy: RetryPolicy,
    ap: Autopilot,
    ty: MissionType,
    items: Vec<ItemInt>,
    step: UpStep,
    /// Number of distinct items sent (the next new request must be for this seq).
    sent_upto: u16,
    /// The item sent last (a re-request may have been answered after the newest item).
    last_sent: u16,
    attempts: u32,
    deadline: u64,
}

impl Upload {
    /// A new upload; `items` must have passed [`proto::validate`].
    pub fn new(
        ids: Ids,
        policy: RetryPolicy,
        ap: Autopilot,
        ty: MissionType,
        items: Vec<ItemInt>,
    ) -> Self {
        Upload {
            ids,
            policy,
            ap,
            ty,
            items,
            step: UpStep::Idle,
            sent_upto: 0,
            last_sent: 0,
            attempts: 0,
            deadline: u64::MAX,
        }
    }

    fn count_msg(&self) -> MavMessage {
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: self.items.len() as u16,
            target_system: self.ids.target_system,
            target_component: self.ids.target_component,
            mission_type: self.ty.to_mav(),
            opaque_id: 0,
        })
    }

    fn item_msg(&self, seq: u16) -> MavMessage {
        proto::item_message(
            &self.items[seq as usize],
            self.ids.target_system,
            self.ids.target_component,
        )
    }

    fn finish(&mut self, a: Action) -> Vec<Action> {
        self.step = UpStep::Finished;
        vec![a]
    }

    fn give_up(&mut self, waiting_for: String) -> Vec<Action> {
        self.step = UpStep::Finished;
        vec![
            Action::Send(ack_msg(
                &self.ids,
                self.ty,
                MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
            )),
            Action::Failed(TransferError::Timeout {
                waiting_for,
                attempts: self.attempts,
                mission_type: self.ty,
            }),
        ]
    }

    fn waiting_for(&self) -> String {
        if self.step == UpStep::SendCount {
            format!(
                "first MISSION_REQUEST after MISSION_COUNT({})",
                self.items.len()
            )
        } else if self.sent_upto as usize == self.items.len() {
            format!("MISSION_ACK after the last item ({})", self.sent_upto - 1)
        } else {
            format!("MISSION_REQUEST for item {}", self.sent_upto)
        }
    }

    fn on_request(&mut self, seq: u16, now: u64) -> Vec<Action> {
        if seq as usize >= self.items.len() || seq > self.sent_upto {
            return vec![]; // beyond the next item: ignore
        }
        self.step = UpStep::SendItems;
        let mut out = Vec::new();
        if seq == self.sent_upto {
            self.sent_upto += 1;
            self.attempts = 1;
            out.push(Action::Progress {
                done: seq,
                total: self.items.len() as u16,
            });
        } else {
            // Re-request of an earlier item: answer again, it costs a retry.
            if self.attempts > self.policy.retries {
                return self.give_up(self.waiting_for());
            }
            self.attempts += 1;
        }
        self.last_sent = seq;
        self.deadline = later(now, self.policy.item_timeout_ms);
        out.push(Action::Send(self.item_msg(seq)));
        out
    }

    fn on_ack(&mut self, result: MavMissionResult) -> Vec<Action> {
        let n = self.items.len() as u16;
        match result {
            MavMissionResult::MAV_MISSION_ACCEPTED => {
                if self.step == UpStep::SendCount && n > 0 {
                    vec![] // stale ack of an earlier transfer
                } else if self.sent_upto == n {
                    let mut v = vec![Action::Progress { done: n, total: n }];
                    v.extend(self.finish(Action::Done(Outcome::Uploaded { count: n })));
                    v
                } else {
                    let msg = format!(
                        "MISSION_ACK ACCEPTED after only {} of {n} items were sent",
                        self.sent_upto
                    );
                    self.finish(Action::Failed(TransferError::Protocol(msg, self.ty)))
                }
            }
            MavMissionResult::MAV_MISSION_INVALID_SEQUENCE if self.ap == Autopilot::ArduPilot => {
                // Not final: ArduPilot answers an item it already has with INVALID_SEQUENCE and
                // re-requests the one it wants on its own ~1 s timer. The vehicle is alive, so
                // the re-send that caused this does not count against the retry budget (its
                // 8 s cancel still bounds the wait).
                if self.step == UpStep::SendItems && self.attempts > 1 {
                    self.attempts -= 1;
                }
                vec![]
            }
            r => {
                let seq = (self.step == UpStep::SendItems).then_some(self.last_sent);
                self.finish(Action::Failed(nack(r, self.ty, seq)))
            }
        }
    }
}

impl Transfer for Upload {
    fn start(&mut self, now: u64) -> Vec<Action> {
        self.step = UpStep::SendCount;
        self.attempts = 1;
        self.deadline = later(now, self.policy.timeout_ms);
        vec![Action::Send(self.count_msg())]
    }

    fn handle(&mut self, ev: Event, now: u64) -> Vec<Action> {
        if matches!(self.step, UpStep::Idle | UpStep::Finished) {
            return vec![];
        }
        match ev {
            Event::Msg(sys, comp, msg) => {
                if !self.ids.is_from_target(sys, comp) {
                    return vec![];
                }
                let ty = Some(self.ty);
                match msg {
                    MavMessage::MISSION_REQUEST_INT(d)
                        if self.ids.addressed_to_us(d.target_system)
                            && MissionType::from_mav(d.mission_type) == ty =>
                    {
                        self.on_request(d.seq, now)
                    }
                    MavMessage::MISSION_REQUEST(d)
                        if self.ids.addressed_to_us(d.target_system)
                            && MissionType::from_mav(d.mission_type) == ty =>
                    {
                        self.on_request(d.seq, now)
                    }
                    MavMessage::MISSION_ACK(d)
                        if self.ids.addressed_to_us(d.target_system)
                            && MissionType::from_mav(d.mission_type) == ty =>
                    {
                        self.on_ack(d.mavtype)
                    }
                    _ => vec![],
                }
            }
            Event::Tick => {
                if now < self.deadline {
                    return vec![];
                }
                if self.attempts > self.policy.retries {
                    return self.give_up(self.waiting_for());
                }
                self.attempts += 1;
                if self.step == UpStep::SendCount {
                    self.deadline = later(now, self.policy.timeout_ms);
                    vec![Action::Send(self.count_msg())]
                } else {
                    // Re-send the newest item, not the last one answered: a vehicle that asked
                    // for item j already has 0..j-1, so a later request for an earlier item is a
                    // stale duplicate, and once every item is out only the last one can bring
                    // the final ACK back (PX4 re-ACKs a duplicate last item). Chaos soak finding.
                    self.deadline = later(now, self.policy.item_timeout_ms);
                    vec![Action::Send(self.item_msg(self.sent_upto - 1))]
                }
            }
        }
    }

    fn cancel(&mut self, _now: u64) -> Vec<Action> {
        if matches!(self.step, UpStep::Idle | UpStep::Finished) {
            return vec![];
        }
        self.step = UpStep::Finished;
        vec![
            Action::Send(ack_msg(
                &self.ids,
                self.ty,
                MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
            )),
            Action::Failed(TransferError::Cancelled(self.ty)),
        ]
    }

    fn deadline(&self) -> Option<u64> {
        matches!(self.step, UpStep::SendCount | UpStep::SendItems).then_some(self.deadline)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum DownStep {
    Idle,
    RequestList,
    Items,
    Finished,
}

/// Download of one mission type.
#[derive(Debug)]
pub struct Download {
    ids: Ids,
    policy: RetryPolicy,
    ty: MissionType,
    step: DownStep,
    count: u16,
    items: Vec<ItemInt>,
    attempts: u32,
    deadline: u64,
}

impl Download {
    /// A new download.
    pub fn new(ids: Ids, policy: RetryPolicy, ty: MissionType) -> Self {
        Download {
            ids,
            policy,
            ty,
            step: DownStep::Idle,
            count: 0,
            items: Vec::new(),
            attempts: 0,
            deadline: u64::MAX,
        }
    }

    fn list_msg(&self) -> MavMessage {
        MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: self.ids.target_system,
            target_component: self.ids.target_component,
            mission_type: self.ty.to_mav(),
        })
    }

    fn next(&self) -> u16 {
        self.items.len() as u16
    }

    fn done(&mut self) -> Vec<Action> {
        self.step = DownStep::Finished;
        vec![
            Action::Send(ack_msg(
                &self.ids,
                self.ty,
                MavMissionResult::MAV_MISSION_ACCEPTED,
            )),
            Action::Progress {
                done: self.count,
                total: self.count,
            },
            Action::Done(Outcome::Downloaded(std::mem::take(&mut self.items))),
        ]
    }

    fn on_item(&mut self, it: ItemInt, now: u64) -> Vec<Action> {
        if self.step != DownStep::Items || it.seq != self.next() {
            return vec![]; // out of sequence: dropped, re-requested on timeout
        }
        self.items.push(it);
        self.attempts = 1;
        if self.next() == self.count {
            return self.done();
        }
        self.deadline = later(now, self.policy.item_timeout_ms);
        vec![
            Action::Progress {
                done: self.next(),
                total: self.count,
            },
            Action::Send(request_int_msg(&self.ids, self.ty, self.next())),
        ]
    }
}

impl Transfer for Download {
    fn start(&mut self, now: u64) -> Vec<Action> {
        self.step = DownStep::RequestList;
        self.attempts = 1;
        self.deadline = later(now, self.policy.timeout_ms);
        vec![Action::Send(self.list_msg())]
    }

    fn handle(&mut self, ev: Event, now: u64) -> Vec<Action> {
        if matches!(self.step, DownStep::Idle | DownStep::Finished) {
            return vec![];
        }
        match ev {
            Event::Msg(sys, comp, msg) => {
                if !self.ids.is_from_target(sys, comp) {
                    return vec![];
                }
                let ty = Some(self.ty);
                match msg {
                    MavMessage::MISSION_COUNT(d)
                        if self.ids.addressed_to_us(d.target_system)
                            && MissionType::from_mav(d.mission_type) == ty =>
                    {
                        if self.step != DownStep::RequestList {
                            return vec![];
                        }
                        self.count = d.count;
                        if d.count == 0 {
                            return self.done();
                        }
                        self.step = DownStep::Items;
                        self.attempts = 1;
                        self.deadline = later(now, self.policy.item_timeout_ms);
                        vec![Action::Send(request_int_msg(&self.ids, self.ty, 0))]
                    }
                    MavMessage::MISSION_ITEM_INT(d)
                        if self.ids.addressed_to_us(d.target_system)
                            && MissionType::from_mav(d.mission_type) == ty =>
                    {
                        self.on_item(proto::from_item_int(&d), now)
                    }
                    MavMessage::MISSION_ITEM(d)
                        if self.ids.addressed_to_us(d.target_system)
                            && MissionType::from_mav(d.mission_type) == ty =>
                    {
                        self.on_item(proto::from_item_float(&d), now)
                    }
                    MavMessage::MISSION_ACK(d)
                        if self.ids.addressed_to_us(d.target_system)
                            && MissionType::from_mav(d.mission_type) == ty
                            && d.mavtype != MavMissionResult::MAV_MISSION_ACCEPTED
                            // We only request seqs < count, so INVALID_SEQUENCE is never an
                            // answer to this download: it is ArduPilot's late answer to an item
                            // re-sent during the upload just before (seen in the chaos soak).
                            // Ignored like an out-of-sequence item; the retries still bound us.
                            && d.mavtype != MavMissionResult::MAV_MISSION_INVALID_SEQUENCE =>
                    {
                        let seq = (self.step == DownStep::Items).then(|| self.next());
                        self.step = DownStep::Finished;
                        vec![Action::Failed(nack(d.mavtype, self.ty, seq))]
                    }
                    _ => vec![],
                }
            }
            Event::Tick => {
                if now < self.deadline {
                    return vec![];
                }
                if self.attempts > self.policy.retries {
                    self.step = DownStep::Finished;
                    let waiting_for = if self.count == 0 {
                        "MISSION_COUNT after MISSION_REQUEST_LIST".to_string()
                    } else {
                        format!("MISSION_ITEM {} of {}", self.next(), self.count)
                    };
                    return vec![
                        Action::Send(ack_msg(
                            &self.ids,
                            self.ty,
                            MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                        )),
                        Action::Failed(TransferError::Timeout {
                            waiting_for,
                            attempts: self.attempts,
                            mission_type: self.ty,
                        }),
                    ];
                }
                self.attempts += 1;
                if self.step == DownStep::RequestList {
                    self.deadline = later(now, self.policy.timeout_ms);
                    vec![Action::Send(self.list_msg())]
                } else {
                    self.deadline = later(now, self.policy.item_timeout_ms);
                    vec![Action::Send(request_int_msg(
                        &self.ids,
                        self.ty,
                        self.next(),
                    ))]
                }
            }
        }
    }

    fn cancel(&mut self, _now: u64) -> Vec<Action> {
        if matches!(self.step, DownStep::Idle | DownStep::Finished) {
            return vec![];
        }
        self.step = DownStep::Finished;
        vec![
            Action::Send(ack_msg(
                &self.ids,
                self.ty,
                MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
            )),
            Action::Failed(TransferError::Cancelled(self.ty)),
        ]
    }

    fn deadline(&self) -> Option<u64> {
        matches!(self.step, DownStep::RequestList | DownStep::Items).then_some(self.deadline)
    }
}

/// MISSION_CLEAR_ALL of one mission type (or ALL).
#[derive(Debug)]
pub struct Clear {
    ids: Ids,
    policy: RetryPolicy,
    ty: MissionType,
    running: bool,
    attempts: u32,
    deadline: u64,
}

impl Clear {
    /// A new clear.
    pub fn new(ids: Ids, policy: RetryPolicy, ty: MissionType) -> Self {
        Clear {
            ids,
            policy,
            ty,
            running: false,
            attempts: 0,
            deadline: u64::MAX,
        }
    }

    fn msg(&self) -> MavMessage {
        MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: self.ids.target_system,
            target_component: self.ids.target_component,
            mission_type: self.ty.to_mav(),
        })
    }
}

impl Transfer for Clear {
    fn start(&mut self, now: u64) -> Vec<Action> {
        self.running = true;
        self.attempts = 1;
        self.deadline = later(now, self.policy.timeout_ms);
        vec![Action::Send(self.msg())]
    }

    fn handle(&mut self, ev: Event, now: u64) -> Vec<Action> {
        if !self.running {
            return vec![];
        }
        match ev {
            Event::Msg(sys, comp, MavMessage::MISSION_ACK(d))
                if self.ids.is_from_target(sys, comp)
                    && self.ids.addressed_to_us(d.target_system) =>
            {
                let t = MissionType::from_mav(d.mission_type);
                if t != Some(self.ty) && self.ty != MissionType::All {
                    return vec![];
                }
                self.running = false;
                if d.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED {
                    vec![Action::Done(Outcome::Cleared)]
                } else {
                    vec![Action::Failed(nack(d.mavtype, self.ty, None))]
                }
            }
            Event::Msg(..) => vec![],
            Event::Tick => {
                if now < self.deadline {
                    return vec![];
                }
                if self.attempts > self.policy.retries {
                    self.running = false;
                    return vec![Action::Failed(TransferError::Timeout {
                        waiting_for: "MISSION_ACK after MISSION_CLEAR_ALL".into(),
                        attempts: self.attempts,
                        mission_type: self.ty,
                    })];
                }
                self.attempts += 1;
                self.deadline = later(now, self.policy.timeout_ms);
                vec![Action::Send(self.msg())]
            }
        }
    }

    fn cancel(&mut self, _now: u64) -> Vec<Action> {
        if !self.running {
            return vec![];
        }
        self.running = false;
        vec![Action::Failed(TransferError::Cancelled(self.ty))]
    }

    fn deadline(&self) -> Option<u64> {
        self.running.then_some(self.deadline)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::fake::{simulate, FakeAutopilot, FakeConfig, NetConfig};
    use crate::link::proto::tests::sample_mission;
    use mavlink::dialects::common::{
        MavAutopilot, MavMissionType, MavModeFlag, MavState, MavType, HEARTBEAT_DATA,
    };
    use mavlink::Message;
    use num_traits::FromPrimitive;

    const V: (u8, u8) = (1, 1);

    fn ids() -> Ids {
        Ids {
            gcs_system: 255,
            gcs_component: 190,
            target_system: 1,
            target_component: 1,
        }
    }

    fn items(n: usize, ap: Autopilot) -> Vec<ItemInt> {
        let mut m = sample_mission(n);
        m.items.truncate(n);
        proto::mission_items(&m, ap).unwrap()
    }

    fn up(n: usize) -> Upload {
        Upload::new(
            ids(),
            RetryPolicy::default(),
            Autopilot::Px4,
            MissionType::Mission,
            items(n, Autopilot::Px4),
        )
    }

    fn req(seq: u16) -> Event {
        req_t(seq, MissionType::Mission)
    }

    fn req_t(seq: u16, ty: MissionType) -> Event {
        Event::Msg(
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

    fn req_legacy(seq: u16) -> Event {
        Event::Msg(
            V.0,
            V.1,
            MavMessage::MISSION_REQUEST(mavlink::dialects::common::MISSION_REQUEST_DATA {
                seq,
                target_system: 255,
                target_component: 190,
                mission_type: MissionType::Mission.to_mav(),
            }),
        )
    }

    fn ack(r: MavMissionResult) -> Event {
        ack_t(r, MissionType::Mission)
    }

    fn ack_t(r: MavMissionResult, ty: MissionType) -> Event {
        Event::Msg(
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

    fn sent(a: &[Action]) -> Vec<&MavMessage> {
        a.iter()
            .filter_map(|a| match a {
                Action::Send(m) => Some(m),
                _ => None,
            })
            .collect()
    }

    fn sent_item_seq(a: &[Action]) -> Vec<u16> {
        sent(a)
            .iter()
            .filter_map(|m| match m {
                MavMessage::MISSION_ITEM_INT(d) => Some(d.seq),
                _ => None,
            })
            .collect()
    }

    fn failed(a: &[Action]) -> Option<&TransferError> {
        a.iter().find_map(|a| match a {
            Action::Failed(e) => Some(e),
            _ => None,
        })
    }

    fn done(a: &[Action]) -> Option<&Outcome> {
        a.iter().find_map(|a| match a {
            Action::Done(o) => Some(o),
            _ => None,
        })
    }

    fn is_count(a: &[Action]) -> bool {
        sent(a)
            .iter()
            .any(|m| matches!(m, MavMessage::MISSION_COUNT(_)))
    }

    fn is_cancel_ack(a: &[Action]) -> bool {
        sent(a).iter().any(|m| {
            matches!(m, MavMessage::MISSION_ACK(d)
                if d.mavtype == MavMissionResult::MAV_MISSION_OPERATION_CANCELLED)
        })
    }

    #[test]
    fn upload_happy_path_sends_count_items_and_finishes_on_ack() {
        let mut u = up(3);
        let a = u.start(0);
        match sent(&a)[..] {
            [MavMessage::MISSION_COUNT(d)] => {
                assert_eq!(d.count, 3);
                assert_eq!(d.target_system, 1);
                assert_eq!(d.mission_type, MavMissionType::MAV_MISSION_TYPE_MISSION);
            }
            _ => panic!("{a:?}"),
        }
        for s in 0..3 {
            let a = u.handle(req(s), 10 + s as u64);
            assert_eq!(sent_item_seq(&a), vec![s]);
        }
        // The item carries degE7 and the INT frame.
        let mut u2 = up(3);
        u2.start(0);
        match sent(&u2.handle(req(0), 1))[..] {
            [MavMessage::MISSION_ITEM_INT(d)] => {
                assert_eq!(d.x, 473_977_420);
                assert_eq!(d.frame as u8, 6);
                assert_eq!(d.current, 1);
            }
            ref o => panic!("{o:?}"),
        }
        let a = u.handle(ack(MavMissionResult::MAV_MISSION_ACCEPTED), 20);
        assert_eq!(done(&a), Some(&Outcome::Uploaded { count: 3 }));
        assert!(u.deadline().is_none());
        assert!(u.handle(Event::Tick, 100_000).is_empty());
    }

    #[test]
    fn upload_answers_legacy_mission_request_with_item_int() {
        let mut u = up(2);
        u.start(0);
        assert_eq!(sent_item_seq(&u.handle(req_legacy(0), 1)), vec![0]);
        assert_eq!(sent_item_seq(&u.handle(req_legacy(1), 2)), vec![1]);
    }

    #[test]
    fn count_resent_on_silence_then_gives_up() {
        let mut u = up(3);
        let p = RetryPolicy::default();
        u.start(0);
        let mut now = 0;
        assert!(u.handle(Event::Tick, p.timeout_ms - 1).is_empty());
        for _ in 0..p.retries {
            now += p.timeout_ms;
            let a = u.handle(Event::Tick, now);
            assert!(is_count(&a), "{a:?}");
        }
        now += p.timeout_ms;
        let a = u.handle(Event::Tick, now);
        assert!(is_cancel_ack(&a));
        assert!(matches!(failed(&a), Some(TransferError::Timeout { .. })));
        assert_eq!(now, 9000, "documented bound: (retries+1) * timeout_ms");
    }

    #[test]
    fn items_resent_on_silence_but_gives_up_after_some_retries() {
        let mut u = up(3);
        let p = RetryPolicy::default();
        u.start(0);
        u.handle(req(0), 0);
        u.handle(req(1), 0);
        let mut now = 0;
        for _ in 0..p.retries {
            now += p.item_timeout_ms;
            assert_eq!(sent_item_seq(&u.handle(Event::Tick, now)), vec![1]);
        }
        now += p.item_timeout_ms;
        let a = u.handle(Event::Tick, now);
        match failed(&a) {
            Some(TransferError::Timeout { waiting_for, .. }) => {
                assert!(waiting_for.contains("item 2"), "{waiting_for}")
            }
            o => panic!("{o:?}"),
        }
    }

    #[test]
    fn items_resent_on_rerequest_and_rerequests_count_as_retries() {
        let mut u = up(3);
        u.start(0);
        u.handle(req(0), 0);
        u.handle(req(1), 0);
        assert_eq!(sent_item_seq(&u.handle(req(0), 1)), vec![0]);
        assert_eq!(sent_item_seq(&u.handle(req(1), 2)), vec![1]);
        for _ in 0..3 {
            assert_eq!(sent_item_seq(&u.handle(req(1), 3)), vec![1]);
        }
        // 6th send of the current item's budget exhausted.
        assert!(failed(&u.handle(req(1), 4)).is_some());
        // A new request resets the budget.
        let mut u = up(3);
        u.start(0);
        u.handle(req(0), 0);
        for _ in 0..5 {
            u.handle(req(0), 0);
        }
        assert_eq!(sent_item_seq(&u.handle(req(1), 1)), vec![1]);
        for _ in 0..5 {
            assert_eq!(sent_item_seq(&u.handle(req(1), 1)), vec![1]);
        }
    }

    #[test]
    fn requests_beyond_the_next_item_are_ignored() {
        let mut u = up(4);
        u.start(0);
        assert!(u.handle(req(1), 1).is_empty());
        assert!(u.handle(req(100), 1).is_empty());
        u.handle(req(0), 2);
        assert!(u.handle(req(3), 3).is_empty());
        assert_eq!(sent_item_seq(&u.handle(req(1), 4)), vec![1]);
    }

    #[test]
    fn ack_arriving_too_early_is_a_protocol_error() {
        let mut u = up(3);
        u.start(0);
        u.handle(req(0), 0);
        let a = u.handle(ack(MavMissionResult::MAV_MISSION_ACCEPTED), 1);
        assert!(
            matches!(failed(&a), Some(TransferError::Protocol(..))),
            "{a:?}"
        );
        // ... but a stale ACCEPTED before the first request is ignored.
        let mut u = up(3);
        u.start(0);
        assert!(u
            .handle(ack(MavMissionResult::MAV_MISSION_ACCEPTED), 1)
            .is_empty());
        assert_eq!(sent_item_seq(&u.handle(req(0), 2)), vec![0]);
    }

    #[test]
    fn every_nack_is_reported_by_name() {
        for v in 1u8..=15 {
            let r = MavMissionResult::from_u8(v).unwrap();
            for at_count in [true, false] {
                let mut u = up(3);
                u.start(0);
                if !at_count {
                    u.handle(req(0), 0);
                    u.handle(req(1), 0);
                }
                let a = u.handle(ack(r), 5);
                match failed(&a) {
                    Some(TransferError::Nack {
                        result,
                        mission_type,
                        seq,
                    }) => {
                        assert_eq!(*result, proto::result_name(v));
                        assert_eq!(*mission_type, MissionType::Mission);
                        assert_eq!(*seq, if at_count { None } else { Some(1) });
                        let e: crate::link::LinkError = failed(&a).unwrap().clone().into();
                        assert_eq!(e.exit_code(), 12);
                        assert!(e.to_string().contains(&format!("MAV_MISSION_{result}")));
                    }
                    o => panic!("{v}: {o:?}"),
                }
            }
        }
        assert_eq!(proto::result_name(4), "NO_SPACE");
        assert_eq!(proto::result_name(15), "OPERATION_CANCELLED");
    }

    #[test]
    fn ardupilot_invalid_sequence_is_not_final() {
        let its = items(3, Autopilot::ArduPilot);
        let mut u = Upload::new(
            ids(),
            RetryPolicy::default(),
            Autopilot::ArduPilot,
            MissionType::Mission,
            its,
        );
        u.start(0);
        u.handle(req_legacy(0), 0);
        assert!(u
            .handle(ack(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE), 1)
            .is_empty());
        assert_eq!(sent_item_seq(&u.handle(req_legacy(1), 2)), vec![1]);
    }

    #[test]
    fn a_stale_re_request_at_the_end_does_not_hide_the_last_item() {
        // Regression (chaos soak): requests 0, 1, 2, then a stale duplicate request for 1
        // (answered), then the final ACK is lost. The re-send on timeout was item 1 (the last
        // one answered), which a vehicle that already finished ignores, so the upload timed
        // out although the vehicle had stored it. It must re-send item 2.
        let mut u = up(3);
        u.start(0);
        for s in 0..3 {
            assert_eq!(sent_item_seq(&u.handle(req(s), 1)), vec![s]);
        }
        assert_eq!(sent_item_seq(&u.handle(req(1), 2)), vec![1]);
        assert_eq!(sent_item_seq(&u.handle(Event::Tick, 2 + 250)), vec![2]);
        assert_eq!(sent_item_seq(&u.handle(Event::Tick, 2 + 500)), vec![2]);
        assert!(done(&u.handle(ack(MavMissionResult::MAV_MISSION_ACCEPTED), 600)).is_some());
    }

    #[test]
    fn huge_timeouts_saturate_instead_of_overflowing() {
        // Fuzz finding (docs/FUZZING.md): `now + item_timeout_ms` overflowed for timeouts near
        // u64::MAX (the CLI takes any u64): a panic in debug builds, a deadline in the past
        // (immediate re-sends) in release. Now "that much later" saturates at u64::MAX.
        let huge = RetryPolicy {
            timeout_ms: u64::MAX - 3,
            item_timeout_ms: u64::MAX,
            retries: 1,
        };
        let mut u = Upload::new(
            ids(),
            huge,
            Autopilot::Px4,
            MissionType::Mission,
            items(2, Autopilot::Px4),
        );
        u.start(1000);
        assert_eq!(u.deadline(), Some(u64::MAX));
        assert_eq!(sent_item_seq(&u.handle(req(0), 2000)), vec![0]);
        assert_eq!(u.deadline(), Some(u64::MAX));
        assert!(u.handle(Event::Tick, u64::MAX - 1).is_empty());
        assert_eq!(sent_item_seq(&u.handle(Event::Tick, u64::MAX)), vec![0]);
        assert!(failed(&u.handle(Event::Tick, u64::MAX)).is_some());

        let mut d = Download::new(ids(), huge, MissionType::Mission);
        d.start(2);
        assert_eq!(d.deadline(), Some(u64::MAX - 1));
        d.handle(count_ev(2, MissionType::Mission), 10);
        assert_eq!(d.deadline(), Some(u64::MAX));
        let mut c = Clear::new(ids(), huge, MissionType::Mission);
        c.start(u64::MAX - 1);
        assert_eq!(c.deadline(), Some(u64::MAX));
    }

    #[test]
    fn random_unrelated_messages_are_ignored() {
        let mut u = up(2);
        u.start(0);
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_STANDBY,
            mavlink_version: 3,
        });
        let noise = vec![
            Event::Msg(1, 1, hb.clone()),
            // other system / component
            match req(0) {
                Event::Msg(_, c, m) => Event::Msg(2, c, m),
                e => e,
            },
            match req(0) {
                Event::Msg(s, _, m) => Event::Msg(s, 42, m),
                e => e,
            },
            // addressed to another GCS
            Event::Msg(
                1,
                1,
                MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                    seq: 0,
                    target_system: 254,
                    target_component: 190,
                    mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                }),
            ),
            // other mission types
            req_t(0, MissionType::Fence),
            ack_t(MavMissionResult::MAV_MISSION_ERROR, MissionType::Rally),
            ack_t(MavMissionResult::MAV_MISSION_ACCEPTED, MissionType::Fence),
            Event::Msg(1, 1, MavMessage::default_message_from_id(0).unwrap()),
        ];
        // Plus every message of the dialect with default content.
        let mut all: Vec<Event> = noise;
        for id in 0..=u16::MAX as u32 {
            if let Some(m) = MavMessage::default_message_from_id(id) {
                if !matches!(
                    m,
                    MavMessage::MISSION_REQUEST_INT(_)
                        | MavMessage::MISSION_REQUEST(_)
                        | MavMessage::MISSION_ACK(_)
                ) {
                    all.push(Event::Msg(1, 1, m));
                }
            }
        }
        for e in all {
            assert!(u.handle(e.clone(), 1).is_empty(), "{e:?}");
        }
        assert_eq!(sent_item_seq(&u.handle(req(0), 2)), vec![0]);
        assert_eq!(sent_item_seq(&u.handle(req(1), 3)), vec![1]);
        assert!(done(&u.handle(ack(MavMissionResult::MAV_MISSION_ACCEPTED), 4)).is_some());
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

    fn count_ev(n: u16, ty: MissionType) -> Event {
        Event::Msg(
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

    fn item_ev(it: &ItemInt) -> Event {
        Event::Msg(1, 1, proto::item_message(it, 255, 190))
    }

    #[test]
    fn download_requests_each_item_and_acks() {
        let its = items(3, Autopilot::Px4);
        let mut d = Download::new(ids(), RetryPolicy::default(), MissionType::Mission);
        let a = d.start(0);
        assert!(matches!(
            sent(&a)[..],
            [MavMessage::MISSION_REQUEST_LIST(_)]
        ));
        let a = d.handle(count_ev(3, MissionType::Mission), 1);
        assert!(matches!(sent(&a)[..], [MavMessage::MISSION_REQUEST_INT(r)] if r.seq == 0));
        // duplicate and out-of-order items are dropped
        d.handle(item_ev(&its[0]), 2);
        assert!(sent(&d.handle(item_ev(&its[0]), 2)).is_empty());
        assert!(sent(&d.handle(item_ev(&its[2]), 2)).is_empty());
        // silence: re-request the expected item
        let a = d.handle(Event::Tick, 2 + 250);
        assert!(matches!(sent(&a)[..], [MavMessage::MISSION_REQUEST_INT(r)] if r.seq == 1));
        d.handle(item_ev(&its[1]), 300);
        // legacy MISSION_ITEM (float degrees) is accepted too
        let l = &its[2];
        let legacy = MavMessage::MISSION_ITEM(mavlink::dialects::common::MISSION_ITEM_DATA {
            param1: l.params[0],
            param2: l.params[1],
            param3: l.params[2],
            param4: l.params[3],
            x: proto::e7_to_deg(l.x) as f32,
            y: proto::e7_to_deg(l.y) as f32,
            z: l.z,
            seq: 2,
            command: mavlink::dialects::common::MavCmd::from_u16(l.command).unwrap(),
            target_system: 255,
            target_component: 190,
            frame: mavlink::dialects::common::MavFrame::from_u8(l.frame).unwrap(),
            current: 0,
            autocontinue: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        });
        let a = d.handle(Event::Msg(1, 1, legacy), 301);
        assert!(matches!(sent(&a)[..], [MavMessage::MISSION_ACK(k)]
            if k.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED));
        match done(&a) {
            Some(Outcome::Downloaded(v)) => {
                assert_eq!(v.len(), 3);
                proto::compare(&its[..2], &v[..2], Autopilot::Px4).unwrap();
                // float32 degrees lose precision: within ~1e-6 deg
                assert!((v[2].x - its[2].x).abs() < 20);
            }
            o => panic!("{o:?}"),
        }
    }

    #[test]
    fn download_empty_list_and_timeouts_and_nack() {
        let mut d = Download::new(ids(), RetryPolicy::default(), MissionType::Rally);
        d.start(0);
        let a = d.handle(count_ev(0, MissionType::Rally), 1);
        assert_eq!(done(&a), Some(&Outcome::Downloaded(vec![])));

        let mut d = Download::new(ids(), RetryPolicy::default(), MissionType::Mission);
        d.start(0);
        for k in 1..=5 {
            let a = d.handle(Event::Tick, k * 1500);
            assert!(matches!(
                sent(&a)[..],
                [MavMessage::MISSION_REQUEST_LIST(_)]
            ));
        }
        assert!(matches!(
            failed(&d.handle(Event::Tick, 9000)),
            Some(TransferError::Timeout { .. })
        ));

        let mut d = Download::new(ids(), RetryPolicy::default(), MissionType::Mission);
        d.start(0);
        d.handle(count_ev(2, MissionType::Mission), 1);
        assert!(d
            .handle(ack(MavMissionResult::MAV_MISSION_ACCEPTED), 2)
            .is_empty());
        let a = d.handle(ack(MavMissionResult::MAV_MISSION_DENIED), 3);
        assert!(
            matches!(failed(&a), Some(TransferError::Nack { result, seq: Some(0), .. }) if result == "DENIED")
        );
    }

    #[test]
    fn download_ignores_a_late_invalid_sequence_ack_of_the_upload() {
        // Regression (chaos soak): ArduPilot answers an item re-sent during the upload with
        // ACK INVALID_SEQUENCE; arriving after the upload finished, it ended the read-back.
        let its = items(2, Autopilot::ArduPilot);
        let mut d = Download::new(ids(), RetryPolicy::default(), MissionType::Mission);
        d.start(0);
        let late = ack(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE);
        assert!(d.handle(late.clone(), 1).is_empty());
        d.handle(count_ev(2, MissionType::Mission), 2);
        assert!(d.handle(late, 3).is_empty());
        d.handle(item_ev(&its[0]), 4);
        let a = d.handle(item_ev(&its[1]), 5);
        assert!(matches!(done(&a), Some(Outcome::Downloaded(v)) if v.len() == 2));
        // Other error ACKs still end it.
        let mut d = Download::new(ids(), RetryPolicy::default(), MissionType::Mission);
        d.start(0);
        let a = d.handle(ack(MavMissionResult::MAV_MISSION_ERROR), 1);
        assert!(matches!(failed(&a), Some(TransferError::Nack { .. })));
    }

    #[test]
    fn clear_acks_retries_and_nacks() {
        let mut c = Clear::new(ids(), RetryPolicy::default(), MissionType::Fence);
        let a = c.start(0);
        assert!(matches!(sent(&a)[..], [MavMessage::MISSION_CLEAR_ALL(d)]
            if d.mission_type == MavMissionType::MAV_MISSION_TYPE_FENCE));
        assert!(c
            .handle(ack(MavMissionResult::MAV_MISSION_ACCEPTED), 1)
            .is_empty()); // wrong type
        let a = c.handle(Event::Tick, 1500);
        assert!(matches!(sent(&a)[..], [MavMessage::MISSION_CLEAR_ALL(_)]));
        let a = c.handle(
            ack_t(MavMissionResult::MAV_MISSION_ACCEPTED, MissionType::Fence),
            1600,
        );
        assert_eq!(done(&a), Some(&Outcome::Cleared));

        let mut c = Clear::new(ids(), RetryPolicy::default(), MissionType::Mission);
        c.start(0);
        let a = c.handle(ack(MavMissionResult::MAV_MISSION_DENIED), 1);
        assert!(matches!(failed(&a), Some(TransferError::Nack { .. })));

        let mut c = Clear::new(ids(), RetryPolicy::default(), MissionType::Mission);
        c.start(0);
        let mut last = vec![];
        for k in 1..=6 {
            last = c.handle(Event::Tick, k * 1500);
        }
        assert!(matches!(failed(&last), Some(TransferError::Timeout { .. })));
    }

    fn sim_upload_download(
        ap: Autopilot,
        ty: MissionType,
        its: Vec<ItemInt>,
        net: NetConfig,
        seed: u64,
        policy: RetryPolicy,
    ) -> (Vec<ItemInt>, u64) {
        let mut v = FakeAutopilot::new(FakeConfig::new(ap));
        let mut u = Upload::new(ids(), policy, ap, ty, its.clone());
        let (r, t_up) = simulate(&mut u, &mut v, net, seed, 600_000);
        assert_eq!(
            r.unwrap_or_else(|e| panic!("{ap} {net:?} seed {seed}: {e}")),
            Outcome::Uploaded {
                count: its.len() as u16
            }
        );
        let mut d = Download::new(ids(), policy, ty);
        let (r, t_down) = simulate(&mut d, &mut v, net, seed + 1, 600_000);
        let Outcome::Downloaded(back) =
            r.unwrap_or_else(|e| panic!("{ap} {net:?} seed {seed}: {e}"))
        else {
            panic!()
        };
        proto::compare(&its, &back, ap).unwrap();
        (back, t_up + t_down)
    }

    #[test]
    fn fence_and_rally_upload_and_download() {
        let m = sample_mission(4);
        for ap in [Autopilot::ArduPilot, Autopilot::Px4] {
            let f = proto::fence_items(&m, ap).unwrap();
            let (back, _) = sim_upload_download(
                ap,
                MissionType::Fence,
                f,
                NetConfig::default(),
                1,
                RetryPolicy::default(),
            );
            assert!(back.iter().all(|i| i.mission_type == MissionType::Fence));
            let r = proto::rally_items(&m, ap).unwrap();
            sim_upload_download(
                ap,
                MissionType::Rally,
                r,
                NetConfig::default(),
                2,
                RetryPolicy::default(),
            );
        }
    }

    #[test]
    fn duplicates_and_reordering_are_survived() {
        let net = NetConfig {
            duplicate: 50,
            reorder: 50,
            latency_ms: 3,
            ..Default::default()
        };
        for ap in [Autopilot::ArduPilot, Autopilot::Px4] {
            for seed in 0..5 {
                sim_upload_download(
                    ap,
                    MissionType::Mission,
                    items(40, ap),
                    net,
                    seed,
                    RetryPolicy::default(),
                );
            }
        }
    }

    #[test]
    fn fake_autopilot_nack_no_space_and_injected() {
        let mut cfg = FakeConfig::new(Autopilot::ArduPilot);
        cfg.max_items = 10;
        let mut v = FakeAutopilot::new(cfg);
        let its = items(20, Autopilot::ArduPilot);
        let mut u = Upload::new(
            ids(),
            RetryPolicy::default(),
            Autopilot::ArduPilot,
            MissionType::Mission,
            its.clone(),
        );
        let (r, _) = simulate(&mut u, &mut v, NetConfig::default(), 0, 60_000);
        assert!(matches!(r, Err(TransferError::Nack { ref result, .. }) if result == "NO_SPACE"));

        let mut cfg = FakeConfig::new(Autopilot::Px4);
        cfg.nack = Some((MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME, 3));
        let mut v = FakeAutopilot::new(cfg);
        let mut u = Upload::new(
            ids(),
            RetryPolicy::default(),
            Autopilot::Px4,
            MissionType::Mission,
            items(8, Autopilot::Px4),
        );
        let (r, _) = simulate(&mut u, &mut v, NetConfig::default(), 0, 60_000);
        assert!(
            matches!(r, Err(TransferError::Nack { ref result, seq: Some(3), .. }) if result == "UNSUPPORTED_FRAME"),
            "{r:?}"
        );
    }

    #[test]
    fn lossy_fake_autopilot_upload_and_download_are_equal() {
        // 30 % loss each way needs a larger retry budget than the protocol's 5: the chance of 6
        // lost round trips in a row is ~2 % per item (see src/link/README.md).
        for (loss, retries) in [(0, 5), (10, 5), (30, 20)] {
            let net = NetConfig {
                loss_up: loss,
                loss_down: loss,
                duplicate: 5,
                reorder: 5,
                latency_ms: 2,
            };
            let policy = RetryPolicy {
                retries,
                ..Default::default()
            };
            for ap in [Autopilot::ArduPilot, Autopilot::Px4] {
                for seed in 0..3 {
                    let its = items(50, ap);
                    let (back, _) = sim_upload_download(
                        ap,
                        MissionType::Mission,
                        its.clone(),
                        net,
                        seed,
                        policy,
                    );
                    assert_eq!(back.len(), its.len(), "loss {loss} {ap} seed {seed}");
                }
            }
        }
    }
}
