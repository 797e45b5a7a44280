//! [`Upload`]: MISSION_COUNT, then the items the vehicle requests, until its MISSION_ACK.
//!
//! Two endings besides ACCEPTED and a refusal (issue 11):
//! - MAV_MISSION_ERROR once every item has been sent is [`Outcome::Unconfirmed`], not a
//!   refusal: ArduPilot, once it has the whole list, answers any further item (our re-send of
//!   the last one when its ACCEPTED was lost, or a duplicate) with ERROR
//!   (`GCS_MAVLINK::handle_mission_item`, `GCS_Common.cpp`). The read-back settles it.
//! - MAV_MISSION_NO_SPACE to MISSION_COUNT (before any request) is retried: COUNT is re-sent
//!   every `timeout_ms` for `no_space_retry_ms` after the first NO_SPACE, then it is final.
//!   ArduCopter SITL answered NO_SPACE within ~1 s of boot and accepted the same upload 2 s
//!   later. (`MissionItemProtocol::handle_mission_count` answers NO_SPACE for
//!   `count > max_items()`, `AP_Mission::num_commands_max()` = storage size / 15 bytes; the
//!   source read does not show why that is smaller right after boot, see `src/link/README.md`.)

use super::{nack, Action, Core, Ids, Inbound, Outcome, RetryPolicy, Steps};
use crate::link::error::TransferError;
use crate::link::proto::{self, ItemInt};
use crate::link::types::{Autopilot, MissionType};
use mavlink::dialects::common::{MavMessage, MavMissionResult, MISSION_COUNT_DATA};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    /// MISSION_COUNT sent, no request seen yet.
    Count,
    /// At least one item requested.
    Items,
}

/// Upload of one mission type.
#[derive(Debug)]
pub struct Upload {
    core: Core,
    ap: Autopilot,
    items: Vec<ItemInt>,
    phase: Phase,
    /// Number of distinct items sent (the next new request must be for this seq).
    sent_upto: u16,
    /// The item sent last (a re-request may have been answered after the newest item).
    last_sent: u16,
    /// When the first NO_SPACE answered our COUNT, ms.
    no_space_since_ms: Option<u64>,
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
            core: Core::new(ids, policy, ty),
            ap,
            items,
            phase: Phase::Count,
            sent_upto: 0,
            last_sent: 0,
            no_space_since_ms: None,
        }
    }

    fn item_msg(&self, seq: u16) -> MavMessage {
        proto::item_message(
            &self.items[seq as usize],
            self.core.ids.target_system,
            self.core.ids.target_component,
        )
    }

    fn on_request(&mut self, seq: u16, now_ms: u64) -> Vec<Action> {
        if seq as usize >= self.items.len() || seq > self.sent_upto {
            return vec![]; // beyond the next item: ignore
        }
        self.phase = Phase::Items;
        let timeout = self.core.policy.item_timeout_ms;
        let mut out = Vec::new();
        if seq == self.sent_upto {
            self.sent_upto += 1;
            self.core.fresh(now_ms, timeout);
            out.push(Action::Progress {
                done: seq,
                total: self.items.len() as u16,
            });
        } else {
            // Re-request of an earlier item: answer again, it costs a retry.
            if self.core.out_of_retries() {
                return self.core.give_up(self.waiting_for(), true);
            }
            self.core.retry(now_ms, timeout);
        }
        self.last_sent = seq;
        out.push(Action::Send(self.item_msg(seq)));
        out
    }

    /// NO_SPACE to our COUNT: re-send COUNT on the timeout while within the window (the vehicle
    /// answers, so it is alive: the retry budget starts again), else final.
    fn on_no_space(&mut self, now_ms: u64) -> Vec<Action> {
        let since = *self.no_space_since_ms.get_or_insert(now_ms);
        let waited = now_ms.saturating_sub(since);
        if waited >= self.core.policy.no_space_retry_ms {
            return self.no_space_final(now_ms);
        }
        self.core.fresh(now_ms, self.core.policy.timeout_ms);
        vec![]
    }

    fn no_space_final(&mut self, now_ms: u64) -> Vec<Action> {
        let waited = self
            .no_space_since_ms
            .map_or(0, |t| now_ms.saturating_sub(t));
        let mut e = nack(MavMissionResult::MAV_MISSION_NO_SPACE, self.core.ty, None);
        if let TransferError::Nack { repeated_ms, .. } = &mut e {
            *repeated_ms = waited;
        }
        self.core.end(Action::Failed(e))
    }

    fn on_ack(&mut self, result: MavMissionResult, now_ms: u64) -> Vec<Action> {
        let n = self.items.len() as u16;
        let ty = self.core.ty;
        match result {
            MavMissionResult::MAV_MISSION_NO_SPACE if self.phase == Phase::Count => {
                self.on_no_space(now_ms)
            }
            MavMissionResult::MAV_MISSION_ERROR if self.sent_upto == n && n > 0 => {
                // Every item is out: ArduPilot's answer to an item it no longer expects.
                self.core.end(Action::Done(Outcome::Unconfirmed {
                    count: n,
                    result: proto::result_name(result as u8),
                }))
            }
            MavMissionResult::MAV_MISSION_ACCEPTED => {
                if self.phase == Phase::Count && n > 0 {
                    vec![] // stale ack of an earlier transfer
                } else if self.sent_upto == n {
                    let mut v = vec![Action::Progress { done: n, total: n }];
                    v.extend(self.core.end(Action::Done(Outcome::Uploaded { count: n })));
                    v
                } else {
                    let msg = format!(
                        "MISSION_ACK ACCEPTED after only {} of {n} items were sent",
                        self.sent_upto
                    );
                    self.core
                        .end(Action::Failed(TransferError::Protocol(msg, ty)))
                }
            }
            MavMissionResult::MAV_MISSION_INVALID_SEQUENCE if self.ap == Autopilot::ArduPilot => {
                // Not final: ArduPilot answers an item it already has with INVALID_SEQUENCE and
                // re-requests the one it wants on its own ~1 s timer. The vehicle is alive, so
                // the re-send that caused this does not count against the retry budget (its
                // 8 s cancel still bounds the wait).
                if self.phase == Phase::Items && self.core.attempts > 1 {
                    self.core.attempts -= 1;
                }
                vec![]
            }
            r => {
                let seq = (self.phase == Phase::Items).then_some(self.last_sent);
                self.core.end(Action::Failed(nack(r, ty, seq)))
            }
        }
    }
}

impl Steps for Upload {
    fn core(&self) -> &Core {
        &self.core
    }

    fn core_mut(&mut self) -> &mut Core {
        &mut self.core
    }

    fn reset(&mut self) {
        self.phase = Phase::Count;
    }

    fn opening_msg(&self) -> MavMessage {
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: self.items.len() as u16,
            target_system: self.core.ids.target_system,
            target_component: self.core.ids.target_component,
            mission_type: self.core.ty.to_mav(),
            opaque_id: 0,
        })
    }

    /// The newest item, not the last one answered: a vehicle that asked for item j already has
    /// 0..j-1, so a later request for an earlier item is a stale duplicate, and once every item
    /// is out only the last one can bring the final ACK back (PX4 re-ACKs a duplicate last
    /// item). Chaos soak finding.
    fn item_resend(&self) -> Option<MavMessage> {
        (self.phase == Phase::Items).then(|| self.item_msg(self.sent_upto - 1))
    }

    fn on_inbound(&mut self, m: Inbound, now_ms: u64) -> Vec<Action> {
        match m {
            Inbound::Request(seq) => self.on_request(seq, now_ms),
            Inbound::Ack(result) => self.on_ack(result, now_ms),
            _ => vec![],
        }
    }

    fn waiting_for(&self) -> String {
        if self.phase == Phase::Count {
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

    fn expire(&mut self, now_ms: u64) -> Vec<Action> {
        if self.phase == Phase::Count && self.no_space_since_ms.is_some() {
            // The last answer we had was NO_SPACE: that, not the silence since, is the news.
            return self.no_space_final(now_ms);
        }
        self.core.give_up(self.waiting_for(), true)
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_util::*;
    use super::super::{Event, Transfer};
    use super::*;
    use mavlink::dialects::common::{
        MavAutopilot, MavMissionType, MavModeFlag, MavState, MavType, HEARTBEAT_DATA,
        MISSION_REQUEST_INT_DATA,
    };
    use mavlink::Message;
    use num_traits::FromPrimitive;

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
        assert!(u.deadline_ms().is_none());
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
        let no_retry = RetryPolicy {
            no_space_retry_ms: 0,
            ..RetryPolicy::default()
        };
        for v in 1u8..=15 {
            let r = MavMissionResult::from_u8(v).unwrap();
            for at_count in [true, false] {
                let mut u = Upload::new(
                    ids(),
                    no_retry,
                    Autopilot::Px4,
                    MissionType::Mission,
                    items(3, Autopilot::Px4),
                );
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
                        ..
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
        let from = |ev: Event, sys: Option<u8>, comp: Option<u8>| match ev {
            Event::Msg(mut r) => {
                r.system = sys.unwrap_or(r.system);
                r.component = comp.unwrap_or(r.component);
                Event::Msg(r)
            }
            e => e,
        };
        let noise = vec![
            Event::msg(1, 1, hb.clone()),
            // other system / component
            from(req(0), Some(2), None),
            from(req(0), None, Some(42)),
            // addressed to another GCS
            Event::msg(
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
            Event::msg(1, 1, MavMessage::default_message_from_id(0).unwrap()),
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
                    all.push(Event::msg(1, 1, m));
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
    fn error_after_every_item_was_sent_is_unconfirmed_not_a_refusal() {
        // ArduPilot, GCS_Common.cpp GCS_MAVLINK::handle_mission_item: once it has every item it
        // is no longer receiving and answers our re-sent last item with MAV_MISSION_ERROR.
        let error = || ack(MavMissionResult::MAV_MISSION_ERROR);
        let mut u = up(3);
        u.start(0);
        for s in 0..3 {
            u.handle(req(s), 1);
        }
        assert_eq!(sent_item_seq(&u.handle(Event::Tick, 1 + 250)), vec![2]);
        let a = u.handle(error(), 300);
        assert_eq!(
            done(&a),
            Some(&Outcome::Unconfirmed {
                count: 3,
                result: "ERROR".into()
            })
        );
        assert!(u.deadline_ms().is_none());
        // Before the last item was sent, ERROR is a refusal.
        let mut u = up(3);
        u.start(0);
        u.handle(req(0), 1);
        u.handle(req(1), 2);
        assert!(matches!(
            failed(&u.handle(error(), 3)),
            Some(TransferError::Nack { .. })
        ));
        // Other results after the last item stay refusals (an answer to its first send).
        let mut u = up(2);
        u.start(0);
        u.handle(req(0), 1);
        u.handle(req(1), 2);
        let a = u.handle(ack(MavMissionResult::MAV_MISSION_INVALID_PARAM4), 3);
        assert!(
            matches!(failed(&a), Some(TransferError::Nack { result, seq: Some(1), .. }) if result == "INVALID_PARAM4")
        );
    }

    #[test]
    fn no_space_to_the_count_is_retried_within_the_window() {
        let no_space = || ack(MavMissionResult::MAV_MISSION_NO_SPACE);
        let p = RetryPolicy::default();
        let mut u = up(3);
        u.start(0);
        // Right after boot: NO_SPACE, COUNT again on the timeout, then accepted.
        assert!(u.handle(no_space(), 10).is_empty());
        assert!(is_count(&u.handle(Event::Tick, 10 + p.timeout_ms)));
        assert!(u.handle(no_space(), 1600).is_empty());
        assert!(is_count(&u.handle(Event::Tick, 1600 + p.timeout_ms)));
        assert_eq!(sent_item_seq(&u.handle(req(0), 3200)), vec![0]);
        // A vehicle that keeps answering NO_SPACE: final once the window has passed.
        let mut u = up(3);
        u.start(0);
        let mut now = 0;
        let e = loop {
            now += 5;
            let a = u.handle(no_space(), now);
            if let Some(e) = failed(&a) {
                break e.clone();
            }
            now += p.timeout_ms;
            assert!(is_count(&u.handle(Event::Tick, now)));
        };
        assert!(now >= p.no_space_retry_ms && now < p.no_space_retry_ms + 2 * p.timeout_ms);
        let text = e.to_string();
        assert!(
            text.contains("MAV_MISSION_NO_SPACE") && text.contains("still after 3.0 s"),
            "{text}"
        );
        // NO_SPACE then silence: the NO_SPACE is reported when the retries run out.
        let mut u = up(3);
        u.start(0);
        u.handle(no_space(), 1);
        let mut last = vec![];
        for k in 1..=(p.retries as u64 + 1) {
            last = u.handle(Event::Tick, 1 + k * p.timeout_ms);
        }
        assert!(
            matches!(failed(&last), Some(TransferError::Nack { result, .. }) if result == "NO_SPACE"),
            "{last:?}"
        );
    }
}
