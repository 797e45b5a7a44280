//! Test utilities: an in-process, sans-IO fake autopilot and a seeded lossy network simulator.
//!
//! [`FakeAutopilot`] implements the vehicle side of the mission protocol with ArduPilot or PX4
//! conventions (the same ones `sitl_scripts/fake_vehicle.py` emulates) and stores every item
//! through the autopilot's storage model ([`storage::store`]): it refuses what the autopilot
//! refuses and reads back what the autopilot reads back. [`simulate`] runs a GCS [`Transfer`]
//! against it over a simulated link with loss, duplication and reordering on a simulated
//! millisecond clock. Not part of the stable API.
//!
//! ArduPilot mode answers like `libraries/GCS_MAVLink/GCS_Common.cpp` and
//! `MissionItemProtocol.cpp`: requests with the legacy MISSION_REQUEST, re-requests every
//! ~1 s, cancels after 8 s without an item (ACK OPERATION_CANCELLED); an item with the wrong seq
//! gets ACK INVALID_SEQUENCE (the upload goes on), an item from another GCS DENIED, and **any
//! item while it is not receiving that mission type gets ACK ERROR**
//! (`GCS_MAVLINK::handle_mission_item`: `if (!prot->receiving) send_mission_ack(...,
//! MAV_MISSION_ERROR)`) — so a GCS whose final ACCEPTED was lost and re-sends the last item
//! hears ERROR; a refused item ends the upload (`receiving = false`); a download while
//! receiving is DENIED. PX4 mode: MISSION_REQUEST_INT, 250 ms re-requests, 5 s protocol
//! timeout, a wrong seq is ignored, a duplicate last item after completion is re-ACKed ACCEPTED
//! (`mavlink_mission.cpp`).

// The legacy MISSION_REQUEST / MISSION_ITEM are deprecated in common.xml but the protocol
// still requires answering them (ArduPilot sends MISSION_REQUEST).
#![allow(deprecated)]

use super::outcome::{self, Ack, UploadReport};
use super::proto::{self, ItemInt};
use super::storage;
use super::transfer::{Action, Download, Event, Ids, Outcome, RetryPolicy, Transfer, Upload};
use super::types::{Autopilot, MissionType};
use super::LinkError;
use super::TransferError;
use crate::seeded::StableDraws;
use mavlink::dialects::common::{
    MavMessage, MavMissionResult, MISSION_ACK_DATA, MISSION_COUNT_DATA, MISSION_REQUEST_DATA,
    MISSION_REQUEST_INT_DATA,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::{HashMap, VecDeque};

/// Behaviour of the fake vehicle.
#[derive(Debug, Clone)]
pub struct FakeConfig {
    /// Conventions to emulate.
    pub autopilot: Autopilot,
    /// Vehicle system id.
    pub system: u8,
    /// Vehicle component id.
    pub component: u8,
    /// Re-request period while receiving, ms (ArduPilot ~1000, PX4 250).
    pub resend_ms: u64,
    /// NO_SPACE above this many items.
    pub max_items: usize,
    /// NACK with this result when item `seq` arrives.
    pub nack: Option<(MavMissionResult, u16)>,
    /// Never answer mission messages.
    pub silent: bool,
    /// ArduPilot's own home (replaces seq 0 of an uploaded mission).
    pub home: (i32, i32, f32),
    /// Answer every MISSION_COUNT with NO_SPACE until this time (ms on the fake's clock): what
    /// ArduCopter SITL did within ~1 s of boot (issue 11, see `src/link/README.md`).
    pub boot_no_space_until_ms: u64,
    /// Drop this many final ACCEPTED acks (the ack is lost on the way to the GCS).
    pub lose_final_acks: u32,
    /// Stop answering anything once an upload has been accepted (the read-back fails).
    pub silent_after_accept: bool,
}

impl FakeConfig {
    /// Defaults for an autopilot (system 1, component 1).
    pub fn new(autopilot: Autopilot) -> Self {
        FakeConfig {
            autopilot,
            system: 1,
            component: 1,
            resend_ms: if autopilot == Autopilot::ArduPilot {
                1000
            } else {
                250
            },
            max_items: 700,
            nack: None,
            silent: false,
            home: (473_977_000, 85_456_000, 490.0),
            boot_no_space_until_ms: 0,
            lose_final_acks: 0,
            silent_after_accept: false,
        }
    }
}

#[derive(Debug)]
struct Rx {
    ty: MissionType,
    count: u16,
    items: Vec<ItemInt>,
    readback: Vec<ItemInt>,
    partner: (u8, u8),
    last_req_at_ms: u64,
    last_progress_at_ms: u64,
}

/// Vehicle side of the mission protocol.
#[derive(Debug)]
pub struct FakeAutopilot {
    /// Configuration.
    pub cfg: FakeConfig,
    /// Stored lists, exactly as received.
    pub stored: HashMap<MissionType, Vec<ItemInt>>,
    /// What the vehicle returns on read-back ([`storage::store`] of each item; ArduPilot's
    /// seq 0 is its own home).
    pub readback: HashMap<MissionType, Vec<ItemInt>>,
    rx: Option<Rx>,
    last_done: Option<(MissionType, u16, (u8, u8))>,
    /// Number of uploads accepted.
    pub accepted: usize,
    /// Final ACCEPTED acks dropped so far.
    pub lost_acks: u32,
}

fn wire_ty(t: mavlink::dialects::common::MavMissionType) -> MissionType {
    MissionType::from_mav(t).unwrap_or(MissionType::Mission)
}

impl FakeAutopilot {
    /// A vehicle with empty lists.
    pub fn new(cfg: FakeConfig) -> Self {
        FakeAutopilot {
            cfg,
            stored: HashMap::new(),
            readback: HashMap::new(),
            rx: None,
            last_done: None,
            accepted: 0,
            lost_acks: 0,
        }
    }

    fn ardupilot(&self) -> bool {
        self.cfg.autopilot == Autopilot::ArduPilot
    }

    fn ack(&self, to: (u8, u8), ty: MissionType, r: MavMissionResult) -> MavMessage {
        MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: to.0,
            target_component: to.1,
            mavtype: r,
            mission_type: ty.to_mav(),
            opaque_id: 0,
        })
    }

    fn request(&self, to: (u8, u8), ty: MissionType, seq: u16) -> MavMessage {
        if self.ardupilot() {
            MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
                seq,
                target_system: to.0,
                target_component: to.1,
                mission_type: ty.to_mav(),
            })
        } else {
            MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq,
                target_system: to.0,
                target_component: to.1,
                mission_type: ty.to_mav(),
            })
        }
    }

    /// Whether an upload of `ty` is in progress.
    fn receiving(&self, ty: MissionType) -> bool {
        self.rx.as_ref().is_some_and(|rx| rx.ty == ty)
    }

    fn on_item(&mut self, from: (u8, u8), it: ItemInt, now_ms: u64) -> Vec<MavMessage> {
        let ty = it.mission_type;
        if !self.receiving(ty) {
            if self.ardupilot() {
                // GCS_MAVLINK::handle_mission_item: that type's protocol is not receiving.
                return vec![self.ack(from, ty, MavMissionResult::MAV_MISSION_ERROR)];
            }
            // PX4: a duplicate last item after completion is answered with ACCEPTED again.
            if let Some((t, count, partner)) = self.last_done {
                if t == ty && it.seq + 1 == count && partner == from {
                    return vec![self.ack(from, ty, MavMissionResult::MAV_MISSION_ACCEPTED)];
                }
            }
            return vec![];
        }
        let Some(rx) = self.rx.as_ref() else {
            return vec![];
        };
        let expected = rx.items.len() as u16;
        let partner = rx.partner;
        if it.seq != expected {
            // MissionItemProtocol::handle_mission_item checks the seq first.
            return if self.ardupilot() {
                vec![self.ack(from, ty, MavMissionResult::MAV_MISSION_INVALID_SEQUENCE)]
            } else {
                vec![]
            };
        }
        if partner != from {
            return if self.ardupilot() {
                vec![self.ack(from, ty, MavMissionResult::MAV_MISSION_DENIED)]
            } else {
                vec![]
            };
        }
        let refused = match self.cfg.nack {
            Some((r, at)) if at == it.seq => Some(r),
            _ => storage::store(&it, self.cfg.autopilot)
                .err()
                .map(|r| r.result),
        };
        if let Some(r) = refused {
            // A refused item ends the upload (ArduPilot: receiving = false).
            self.rx = None;
            return vec![self.ack(from, ty, r)];
        }
        let Some(mut back) = storage::store(&it, self.cfg.autopilot)
            .ok()
            .map(|s| s.readback)
        else {
            return vec![];
        };
        if self.ardupilot() && ty == MissionType::Mission && it.seq == 0 {
            (back.x, back.y, back.z) = self.cfg.home;
        }
        let Some(rx) = self.rx.as_mut() else {
            return vec![];
        };
        rx.items.push(it);
        rx.readback.push(back);
        rx.last_progress_at_ms = now_ms;
        rx.last_req_at_ms = now_ms;
        if rx.items.len() as u16 == rx.count {
            let rx = self.rx.take().expect("rx");
            self.stored.insert(ty, rx.items);
            self.readback.insert(ty, rx.readback);
            self.accepted += 1;
            self.last_done = Some((ty, rx.count, from));
            if self.lost_acks < self.cfg.lose_final_acks {
                self.lost_acks += 1;
                return vec![];
            }
            return vec![self.ack(from, ty, MavMissionResult::MAV_MISSION_ACCEPTED)];
        }
        let next = rx.items.len() as u16;
        vec![self.request(from, ty, next)]
    }

    fn on_count(
        &mut self,
        from: (u8, u8),
        ty: MissionType,
        count: u16,
        now_ms: u64,
    ) -> Vec<MavMessage> {
        if let Some(rx) = &self.rx {
            if rx.partner != from {
                let r = if self.ardupilot() {
                    MavMissionResult::MAV_MISSION_DENIED
                } else {
                    MavMissionResult::MAV_MISSION_ERROR
                };
                return vec![self.ack(from, ty, r)];
            }
        }
        if now_ms < self.cfg.boot_no_space_until_ms || count as usize > self.cfg.max_items {
            self.rx = None;
            return vec![self.ack(from, ty, MavMissionResult::MAV_MISSION_NO_SPACE)];
        }
        if count == 0 {
            self.rx = None;
            self.stored.insert(ty, vec![]);
            self.readback.insert(ty, vec![]);
            return vec![self.ack(from, ty, MavMissionResult::MAV_MISSION_ACCEPTED)];
        }
        self.last_done = None;
        self.rx = Some(Rx {
            ty,
            count,
            items: vec![],
            readback: vec![],
            partner: from,
            last_req_at_ms: now_ms,
            last_progress_at_ms: now_ms,
        });
        vec![self.request(from, ty, 0)]
    }

    fn on_request(
        &self,
        from: (u8, u8),
        ty: MissionType,
        seq: u16,
        legacy: bool,
    ) -> Vec<MavMessage> {
        if self.ardupilot() && self.receiving(ty) {
            // MissionItemProtocol::handle_mission_request_int: no read while receiving.
            return vec![self.ack(from, ty, MavMissionResult::MAV_MISSION_DENIED)];
        }
        match self.readback.get(&ty).and_then(|v| v.get(seq as usize)) {
            Some(it) => {
                let mut r = *it;
                r.mission_type = ty;
                vec![if legacy {
                    proto::legacy_item_message(&r, from.0, from.1)
                } else {
                    proto::item_message(&r, from.0, from.1)
                }]
            }
            None => vec![self.ack(from, ty, MavMissionResult::MAV_MISSION_INVALID_SEQUENCE)],
        }
    }

    /// Handles one message from (sys, comp) at `now_ms`; returns the replies.
    pub fn handle(&mut self, sys: u8, comp: u8, msg: &MavMessage, now_ms: u64) -> Vec<MavMessage> {
        if self.cfg.silent || (self.cfg.silent_after_accept && self.accepted > 0) {
            return vec![];
        }
        let from = (sys, comp);
        match msg {
            MavMessage::MISSION_COUNT(d) => {
                self.on_count(from, wire_ty(d.mission_type), d.count, now_ms)
            }
            MavMessage::MISSION_ITEM_INT(d) => self.on_item(from, proto::from_item_int(d), now_ms),
            MavMessage::MISSION_ITEM(d) => self.on_item(from, proto::from_item_float(d), now_ms),
            MavMessage::MISSION_REQUEST_LIST(d) => {
                let ty = wire_ty(d.mission_type);
                if self.ardupilot() && self.receiving(ty) {
                    return vec![self.ack(from, ty, MavMissionResult::MAV_MISSION_DENIED)];
                }
                let n = self.readback.get(&ty).map_or(0, |v| v.len());
                vec![MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                    count: n as u16,
                    target_system: sys,
                    target_component: comp,
                    mission_type: ty.to_mav(),
                    opaque_id: 0,
                })]
            }
            MavMessage::MISSION_REQUEST_INT(d) => {
                self.on_request(from, wire_ty(d.mission_type), d.seq, false)
            }
            MavMessage::MISSION_REQUEST(d) => {
                self.on_request(from, wire_ty(d.mission_type), d.seq, true)
            }
            MavMessage::MISSION_CLEAR_ALL(d) => {
                let ty = wire_ty(d.mission_type);
                if ty == MissionType::All {
                    self.stored.clear();
                    self.readback.clear();
                } else {
                    self.stored.remove(&ty);
                    self.readback.remove(&ty);
                }
                vec![self.ack(from, ty, MavMissionResult::MAV_MISSION_ACCEPTED)]
            }
            MavMessage::MISSION_ACK(d) => {
                if d.mavtype == MavMissionResult::MAV_MISSION_OPERATION_CANCELLED {
                    self.rx = None;
                }
                vec![]
            }
            _ => vec![],
        }
    }

    /// Timers at `now_ms`: re-request while receiving; ArduPilot cancels after 8 s without an
    /// item, PX4 drops the transfer after 5 s.
    pub fn tick(&mut self, now_ms: u64) -> Vec<MavMessage> {
        let Some(rx) = self.rx.as_mut() else {
            return vec![];
        };
        let (ty, partner, next) = (rx.ty, rx.partner, rx.items.len() as u16);
        let timeout_ms = if self.cfg.autopilot == Autopilot::ArduPilot {
            8000
        } else {
            5000
        };
        if now_ms.saturating_sub(rx.last_progress_at_ms) >= timeout_ms {
            self.rx = None;
            if self.cfg.autopilot == Autopilot::ArduPilot {
                return vec![self.ack(
                    partner,
                    ty,
                    MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                )];
            }
            return vec![];
        }
        if now_ms.saturating_sub(rx.last_req_at_ms) >= self.cfg.resend_ms {
            rx.last_req_at_ms = now_ms;
            return vec![self.request(partner, ty, next)];
        }
        vec![]
    }
}

/// Simulated link faults (percentages 0–100, applied independently per message).
#[derive(Debug, Clone, Copy, Default)]
pub struct NetConfig {
    /// Loss GCS → vehicle.
    pub loss_up: u32,
    /// Loss vehicle → GCS.
    pub loss_down: u32,
    /// Duplicate a message.
    pub duplicate: u32,
    /// Delay a message by an extra 1–30 ms (so later ones overtake it).
    pub reorder: u32,
    /// One-way latency, ms.
    pub latency_ms: u64,
}

/// Runs `m` against `v` on a simulated clock until it finishes or `limit_ms` passes.
/// Returns the result and the simulated duration. GCS ids are 255/190.
pub fn simulate(
    m: &mut dyn Transfer,
    v: &mut FakeAutopilot,
    net: NetConfig,
    seed: u64,
    limit_ms: u64,
) -> (Result<Outcome, TransferError>, u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // (deliver_at, to_vehicle, msg)
    let mut wire: VecDeque<(u64, bool, MavMessage)> = VecDeque::new();
    let (vs, vc) = (v.cfg.system, v.cfg.component);
    let put = |wire: &mut VecDeque<(u64, bool, MavMessage)>,
               rng: &mut ChaCha8Rng,
               now_ms: u64,
               up: bool,
               msg: MavMessage| {
        let loss = if up { net.loss_up } else { net.loss_down };
        let copies = if rng.below_u32(100) < net.duplicate {
            2
        } else {
            1
        };
        for _ in 0..copies {
            if rng.below_u32(100) < loss {
                continue;
            }
            let extra = if rng.below_u32(100) < net.reorder {
                rng.uniform_u64_inclusive(1..=30)
            } else {
                0
            };
            wire.push_back((now_ms + net.latency_ms + extra, up, msg.clone()));
        }
    };
    let mut now_ms = 0u64;
    let mut pending = m.start(now_ms);
    loop {
        for a in pending.drain(..) {
            match a {
                Action::Send(msg) => put(&mut wire, &mut rng, now_ms, true, msg),
                Action::Progress { .. } => {}
                Action::Done(o) => return (Ok(o), now_ms),
                Action::Failed(e) => return (Err(e), now_ms),
            }
        }
        if now_ms > limit_ms {
            panic!("simulation exceeded {limit_ms} ms");
        }
        // Deliver everything due now_ms, in arrival order.
        let mut due: Vec<(u64, bool, MavMessage)> = Vec::new();
        wire.retain(|(t, up, msg)| {
            if *t <= now_ms {
                due.push((*t, *up, msg.clone()));
                false
            } else {
                true
            }
        });
        due.sort_by_key(|(t, _, _)| *t);
        for (_, up, msg) in due {
            if up {
                for r in v.handle(255, 190, &msg, now_ms) {
                    put(&mut wire, &mut rng, now_ms, false, r);
                }
            } else {
                pending.extend(m.handle(Event::msg(vs, vc, msg), now_ms));
            }
        }
        for r in v.tick(now_ms) {
            put(&mut wire, &mut rng, now_ms, false, r);
        }
        if pending.is_empty() {
            pending = m.handle(Event::Tick, now_ms);
        }
        if pending.is_empty() {
            now_ms += 1;
        }
    }
}

/// One verified upload of `items` as `ty` against `v` over the simulated link, then its
/// read-back: what the driver would report ([`outcome::settle`]), the read-back if it completed,
/// and the simulated time, ms. GCS ids 255/190.
pub fn simulate_verified(
    v: &mut FakeAutopilot,
    ty: MissionType,
    items: &[ItemInt],
    net: NetConfig,
    seed: u64,
    policy: RetryPolicy,
) -> (Result<UploadReport, LinkError>, Option<Vec<ItemInt>>, u64) {
    let ap = v.cfg.autopilot;
    let ids = Ids {
        gcs_system: 255,
        gcs_component: 190,
        target_system: v.cfg.system,
        target_component: v.cfg.component,
    };
    let mut u = Upload::new(ids, policy, ap, ty, items.to_vec());
    let (r, t_up) = simulate(&mut u, v, net, seed, 3_600_000);
    let ack = match r {
        Ok(o) => Ack::from_outcome(&o).expect("an upload outcome"),
        Err(e) => return (Err(e.into()), None, t_up),
    };
    let mut d = Download::new(ids, policy, ty);
    let (r, t_down) = simulate(&mut d, v, net, seed ^ 0x5eed, 3_600_000);
    let back = match r {
        Ok(Outcome::Downloaded(b)) => Ok(b),
        Ok(o) => Err(LinkError::io(format!("unexpected outcome {o:?}"))),
        Err(e) => Err(LinkError::from(e)),
    };
    let kept = back.as_ref().ok().cloned();
    (
        outcome::settle(ty, items, ack, Some(back), ap),
        kept,
        t_up + t_down,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::proto::tests::sample_mission;
    use crate::link::transfer::test_util::{ids, items};

    /// Upload then read back `its` over the simulated link; the settled outcome
    /// ([`outcome::settle`], what the driver reports) and the read-back.
    fn sim_upload_download(
        ap: Autopilot,
        ty: MissionType,
        its: Vec<ItemInt>,
        net: NetConfig,
        seed: u64,
        policy: RetryPolicy,
    ) -> (Vec<ItemInt>, u64) {
        let mut v = FakeAutopilot::new(FakeConfig::new(ap));
        let (r, back, t) = simulate_verified(&mut v, ty, &its, net, seed, policy);
        r.unwrap_or_else(|e| panic!("{ap} {net:?} seed {seed}: {e}"));
        (back.expect("read back"), t)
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
