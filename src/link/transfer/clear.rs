//! [`Clear`]: MISSION_CLEAR_ALL until the vehicle's MISSION_ACK.

use super::{nack, Action, Core, Event, Ids, Inbound, Outcome, RetryPolicy, Transfer};
use crate::link::types::MissionType;
use mavlink::dialects::common::{MavMessage, MavMissionResult, MISSION_CLEAR_ALL_DATA};

/// MISSION_CLEAR_ALL of one mission type (or ALL).
#[derive(Debug)]
pub struct Clear {
    core: Core,
}

impl Clear {
    /// A new clear.
    pub fn new(ids: Ids, policy: RetryPolicy, ty: MissionType) -> Self {
        Clear {
            core: Core::new(ids, policy, ty),
        }
    }

    fn msg(&self) -> MavMessage {
        MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: self.core.ids.target_system,
            target_component: self.core.ids.target_component,
            mission_type: self.core.ty.to_mav(),
        })
    }
}

impl Transfer for Clear {
    fn start(&mut self, now_ms: u64) -> Vec<Action> {
        self.core.begin(now_ms, self.core.policy.timeout_ms);
        vec![Action::Send(self.msg())]
    }

    fn handle(&mut self, ev: Event, now_ms: u64) -> Vec<Action> {
        if !self.core.running {
            return vec![];
        }
        let ty = self.core.ty;
        match ev {
            Event::Msg(r) => match self.core.gate(&r) {
                // Clearing ALL takes the ACK of any type (vehicles answer with one of them).
                Some((Inbound::Ack(result), t)) if t == Some(ty) || ty == MissionType::All => {
                    if result == MavMissionResult::MAV_MISSION_ACCEPTED {
                        self.core.end(Action::Done(Outcome::Cleared))
                    } else {
                        self.core.end(Action::Failed(nack(result, ty, None)))
                    }
                }
                _ => vec![],
            },
            Event::Tick => {
                if !self.core.due(now_ms) {
                    return vec![];
                }
                if self.core.out_of_retries() {
                    return self
                        .core
                        .give_up("MISSION_ACK after MISSION_CLEAR_ALL".into(), false);
                }
                self.core.retry(now_ms, self.core.policy.timeout_ms);
                vec![Action::Send(self.msg())]
            }
        }
    }

    fn cancel(&mut self, _now_ms: u64) -> Vec<Action> {
        self.core.cancel(false)
    }

    fn deadline_ms(&self) -> Option<u64> {
        self.core.deadline_ms()
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_util::*;
    use super::*;
    use crate::link::error::TransferError;
    use mavlink::dialects::common::MavMissionType;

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

    #[test]
    fn clearing_all_takes_any_types_ack() {
        let mut c = Clear::new(ids(), RetryPolicy::default(), MissionType::All);
        c.start(0);
        let a = c.handle(
            ack_t(MavMissionResult::MAV_MISSION_ACCEPTED, MissionType::Rally),
            1,
        );
        assert_eq!(done(&a), Some(&Outcome::Cleared));
        assert!(c.cancel(2).is_empty());
    }
}
