//! [`Clear`]: MISSION_CLEAR_ALL until the vehicle's MISSION_ACK.

use super::{nack, Action, Core, Ids, Inbound, Outcome, RetryPolicy, Steps};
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
}

impl Steps for Clear {
    const CANCEL_ACK: bool = false;

    fn core(&self) -> &Core {
        &self.core
    }

    fn core_mut(&mut self) -> &mut Core {
        &mut self.core
    }

    fn opening_msg(&self) -> MavMessage {
        MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: self.core.ids.target_system,
            target_component: self.core.ids.target_component,
            mission_type: self.core.ty.to_mav(),
        })
    }

    fn item_resend(&self) -> Option<MavMessage> {
        None
    }

    /// Clearing ALL takes the ACK of any type (vehicles answer with one of them).
    fn takes(&self, t: Option<MissionType>) -> bool {
        t == Some(self.core.ty) || self.core.ty == MissionType::All
    }

    fn on_inbound(&mut self, m: Inbound, _now_ms: u64) -> Vec<Action> {
        match m {
            Inbound::Ack(MavMissionResult::MAV_MISSION_ACCEPTED) => {
                self.core.end(Action::Done(Outcome::Cleared))
            }
            Inbound::Ack(result) => {
                let ty = self.core.ty;
                self.core.end(Action::Failed(nack(result, ty, None)))
            }
            _ => vec![],
        }
    }

    fn waiting_for(&self) -> String {
        "MISSION_ACK after MISSION_CLEAR_ALL".into()
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_util::*;
    use super::super::{Event, Transfer};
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
