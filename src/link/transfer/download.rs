//! [`Download`]: MISSION_REQUEST_LIST, the COUNT, then each item in order, then our ACK.

use super::{nack, request_int_msg, Action, Core, Ids, Inbound, Outcome, RetryPolicy, Steps};
use crate::link::proto::ItemInt;
use crate::link::types::MissionType;
use mavlink::dialects::common::{MavMessage, MavMissionResult, MISSION_REQUEST_LIST_DATA};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    /// MISSION_REQUEST_LIST sent, waiting for the COUNT.
    RequestList,
    /// Requesting items.
    Items,
}

/// Download of one mission type.
#[derive(Debug)]
pub struct Download {
    core: Core,
    phase: Phase,
    count: u16,
    items: Vec<ItemInt>,
}

impl Download {
    /// A new download.
    pub fn new(ids: Ids, policy: RetryPolicy, ty: MissionType) -> Self {
        Download {
            core: Core::new(ids, policy, ty),
            phase: Phase::RequestList,
            count: 0,
            items: Vec::new(),
        }
    }

    fn next(&self) -> u16 {
        self.items.len() as u16
    }

    fn request_msg(&self) -> MavMessage {
        request_int_msg(&self.core.ids, self.core.ty, self.next())
    }

    fn request_next(&self) -> Action {
        Action::Send(self.request_msg())
    }

    fn done(&mut self) -> Vec<Action> {
        self.core.running = false;
        vec![
            self.core.ack(MavMissionResult::MAV_MISSION_ACCEPTED),
            Action::Progress {
                done: self.count,
                total: self.count,
            },
            Action::Done(Outcome::Downloaded(std::mem::take(&mut self.items))),
        ]
    }

    fn on_count(&mut self, count: u16, now_ms: u64) -> Vec<Action> {
        if self.phase != Phase::RequestList {
            return vec![];
        }
        self.count = count;
        if count == 0 {
            return self.done();
        }
        self.phase = Phase::Items;
        self.core.fresh(now_ms, self.core.policy.item_timeout_ms);
        vec![self.request_next()]
    }

    fn on_item(&mut self, it: ItemInt, now_ms: u64) -> Vec<Action> {
        if self.phase != Phase::Items || it.seq != self.next() {
            return vec![]; // out of sequence: dropped, re-requested on timeout
        }
        self.items.push(it);
        if self.next() == self.count {
            return self.done();
        }
        self.core.fresh(now_ms, self.core.policy.item_timeout_ms);
        vec![
            Action::Progress {
                done: self.next(),
                total: self.count,
            },
            self.request_next(),
        ]
    }

    fn on_ack(&mut self, result: MavMissionResult) -> Vec<Action> {
        // We only request seqs < count, so INVALID_SEQUENCE is never an answer to this
        // download: it is ArduPilot's late answer to an item re-sent during the upload just
        // before (seen in the chaos soak). ERROR likewise: ArduPilot answers an item re-sent
        // after it finished the upload with ERROR (GCS_Common.cpp handle_mission_item), and
        // that answer can arrive after its ACCEPTED, during the read-back. Both are ignored
        // like an out-of-sequence item; the retries still bound us (a vehicle that really
        // cannot read its storage ends in a timeout instead).
        if matches!(
            result,
            MavMissionResult::MAV_MISSION_ACCEPTED
                | MavMissionResult::MAV_MISSION_INVALID_SEQUENCE
                | MavMissionResult::MAV_MISSION_ERROR
        ) {
            return vec![];
        }
        let seq = (self.phase == Phase::Items).then(|| self.next());
        let ty = self.core.ty;
        self.core.end(Action::Failed(nack(result, ty, seq)))
    }
}

impl Steps for Download {
    fn core(&self) -> &Core {
        &self.core
    }

    fn core_mut(&mut self) -> &mut Core {
        &mut self.core
    }

    fn reset(&mut self) {
        self.phase = Phase::RequestList;
    }

    fn opening_msg(&self) -> MavMessage {
        MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: self.core.ids.target_system,
            target_component: self.core.ids.target_component,
            mission_type: self.core.ty.to_mav(),
        })
    }

    fn item_resend(&self) -> Option<MavMessage> {
        (self.phase == Phase::Items).then(|| self.request_msg())
    }

    fn on_inbound(&mut self, m: Inbound, now_ms: u64) -> Vec<Action> {
        match m {
            Inbound::Count(n) => self.on_count(n, now_ms),
            Inbound::Item(it) => self.on_item(it, now_ms),
            Inbound::Ack(result) => self.on_ack(result),
            Inbound::Request(_) => vec![],
        }
    }

    fn waiting_for(&self) -> String {
        if self.count == 0 {
            "MISSION_COUNT after MISSION_REQUEST_LIST".to_string()
        } else {
            format!("MISSION_ITEM {} of {}", self.next(), self.count)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_util::*;
    use super::super::{Event, Transfer};
    use super::*;
    use crate::link::error::TransferError;
    use crate::link::proto;
    use crate::link::types::Autopilot;
    use mavlink::dialects::common::MavMissionType;
    use num_traits::FromPrimitive;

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
        let a = d.handle(Event::msg(1, 1, legacy), 301);
        assert!(matches!(sent(&a)[..], [MavMessage::MISSION_ACK(k)]
            if k.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED));
        match done(&a) {
            Some(Outcome::Downloaded(v)) => {
                assert_eq!(v.len(), 3);
                crate::link::storage::compare(&its[..2], &v[..2], Autopilot::Generic).unwrap();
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
        // So is ArduPilot's late ERROR to an item re-sent after it finished the upload.
        let mut d = Download::new(ids(), RetryPolicy::default(), MissionType::Mission);
        d.start(0);
        assert!(d
            .handle(ack(MavMissionResult::MAV_MISSION_ERROR), 1)
            .is_empty());
        // Other error ACKs still end it.
        let a = d.handle(ack(MavMissionResult::MAV_MISSION_DENIED), 2);
        assert!(matches!(failed(&a), Some(TransferError::Nack { .. })));
    }
}
