//! Test utilities: an in-process, sans-IO fake autopilot and a seeded lossy network simulator.
//!
//! [`FakeAutopilot`] implements the vehicle side of the mission protocol with ArduPilot or PX4
//! conventions (the same ones `sitl_scripts/fake_vehicle.py` emulates). [`simulate`] runs a
//! GCS [`Transfer`] against it over a simulated link with loss, duplication and reordering on a
//! simulated millisecond clock. Not part of the stable API.

// The legacy MISSION_REQUEST / MISSION_ITEM are deprecated in common.xml but the protocol
// still requires answering them (ArduPilot sends MISSION_REQUEST).
#![allow(deprecated)]

use super::proto::{self, Autopilot, ItemInt, MissionType};
use super::transfer::{Action, Event, Outcome, Transfer};
use super::TransferError;
use mavlink::dialects::common::{
    MavMessage, MavMissionResult, MISSION_ACK_DATA, MISSION_COUNT_DATA, MISSION_REQUEST_DATA,
    MISSION_REQUEST_INT_DATA,
};
use rand::{Rng, SeedableRng};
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
        }
    }
}

#[derive(Debug)]
struct Rx {
    ty: MissionType,
    count: u16,
    items: Vec<ItemInt>,
    partner: (u8, u8),
    last_req_at: u64,
    last_progress_at: u64,
}

/// Vehicle side of the mission protocol.
#[derive(Debug)]
pub struct FakeAutopilot {
    /// Configuration.
    pub cfg: FakeConfig,
    /// Stored lists, as received (before read-back conversions).
    pub stored: HashMap<MissionType, Vec<ItemInt>>,
    rx: Option<Rx>,
    last_done: Option<(MissionType, u16, (u8, u8))>,
    /// Number of uploads accepted.
    pub accepted: usize,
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
            rx: None,
            last_done: None,
            accepted: 0,
        }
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
        if self.cfg.autopilot == Autopilot::ArduPilot {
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

    /// The item as the vehicle reports it on read-back.
    fn readback(&self, it: &ItemInt) -> ItemInt {
        let mut r = *it;
        if self.cfg.autopilot == Autopilot::ArduPilot {
            r.frame = proto::non_int_frame(r.frame);
            r.z = ((r.z as f64 * 100.0).trunc() / 100.0) as f32;
            r.autocontinue = 1;
        }
        r
    }

    fn on_item(&mut self, from: (u8, u8), it: ItemInt, now: u64) -> Vec<MavMessage> {
        let Some(rx) = self.rx.as_mut() else {
            // PX4: a duplicate last item after completion is answered with ACCEPTED again.
            if let Some((ty, count, partner)) = self.last_done {
                if ty == it.mission_type && it.seq + 1 == count && partner == from {
                    return vec![self.ack(from, ty, MavMissionResult::MAV_MISSION_ACCEPTED)];
                }
            }
            return vec![];
        };
        if rx.ty != it.mission_type || rx.partner != from {
            return vec![];
        }
        let expected = rx.items.len() as u16;
        let rx_ty = rx.ty;
        if it.seq != expected {
            return if self.cfg.autopilot == Autopilot::ArduPilot {
                vec![self.ack(from, rx_ty, MavMissionResult::MAV_MISSION_INVALID_SEQUENCE)]
            } else {
                vec![]
            };
        }
        let ty = rx_ty;
        if let Some((r, at)) = self.cfg.nack {
            if at == it.seq {
                self.rx = None;
                return vec![self.ack(from, ty, r)];
            }
        }
        let Some(rx) = self.rx.as_mut() else {
            return vec![];
        };
        rx.items.push(it);
        rx.last_progress_at = now;
        rx.last_req_at = now;
        if rx.items.len() as u16 == rx.count {
            let rx = self.rx.take().expect("rx");
            let mut items = rx.items;
            if self.cfg.autopilot == Autopilot::ArduPilot && ty == MissionType::Mission {
                items[0].x = self.cfg.home.0;
                items[0].y = self.cfg.home.1;
                items[0].z = self.cfg.home.2;
            }
            self.stored.insert(ty, items);
            self.accepted += 1;
            self.last_done = Some((ty, rx.count, from));
            return vec![self.ack(from, ty, MavMissionResult::MAV_MISSION_ACCEPTED)];
        }
        let next = rx.items.len() as u16;
        vec![self.request(from, ty, next)]
    }

    /// Handles one message from (sys, comp); returns the replies.
    pub fn handle(&mut self, sys: u8, comp: u8, msg: &MavMessage, now: u64) -> Vec<MavMessage> {
        if self.cfg.silent {
            return vec![];
        }
        let from = (sys, comp);
        match msg {
            MavMessage::MISSION_COUNT(d) => {
                let ty = wire_ty(d.mission_type);
                if let Some(rx) = &self.rx {
                    if rx.partner != from {
                        let r = if self.cfg.autopilot == Autopilot::ArduPilot {
                            MavMissionResult::MAV_MISSION_DENIED
                        } else {
                            MavMissionResult::MAV_MISSION_ERROR
                        };
                        return vec![self.ack(from, ty, r)];
                    }
                }
                if d.count as usize > self.cfg.max_items {
                    self.rx = None;
                    return vec![self.ack(from, ty, MavMissionResult::MAV_MISSION_NO_SPACE)];
                }
                if d.count == 0 {
                    self.rx = None;
                    self.stored.insert(ty, vec![]);
                    return vec![self.ack(from, ty, MavMissionResult::MAV_MISSION_ACCEPTED)];
                }
                self.last_done = None;
                self.rx = Some(Rx {
                    ty,
                    count: d.count,
                    items: vec![],
                    partner: from,
                    last_req_at: now,
                    last_progress_at: now,
                });
                vec![self.request(from, ty, 0)]
            }
            MavMessage::MISSION_ITEM_INT(d) => self.on_item(from, proto::from_item_int(d), now),
            MavMessage::MISSION_ITEM(d) => self.on_item(from, proto::from_item_float(d), now),
            MavMessage::MISSION_REQUEST_LIST(d) => {
                let ty = wire_ty(d.mission_type);
                let n = self.stored.get(&ty).map_or(0, |v| v.len());
                vec![MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                    count: n as u16,
                    target_system: sys,
                    target_component: comp,
                    mission_type: ty.to_mav(),
                    opaque_id: 0,
                })]
            }
            MavMessage::MISSION_REQUEST_INT(d) => {
                let ty = wire_ty(d.mission_type);
                match self.stored.get(&ty).and_then(|v| v.get(d.seq as usize)) {
                    Some(it) => vec![proto::item_message(&self.readback(it), sys, comp)],
                    None => {
                        vec![self.ack(from, ty, MavMissionResult::MAV_MISSION_INVALID_SEQUENCE)]
                    }
                }
            }
            MavMessage::MISSION_REQUEST(d) => {
                let ty = wire_ty(d.mission_type);
                match self.stored.get(&ty).and_then(|v| v.get(d.seq as usize)) {
                    Some(it) => {
                        let mut r = self.readback(it);
                        r.mission_type = ty;
                        vec![proto::legacy_item_message(&r, sys, comp)]
                    }
                    None => {
                        vec![self.ack(from, ty, MavMissionResult::MAV_MISSION_INVALID_SEQUENCE)]
                    }
                }
            }
            MavMessage::MISSION_CLEAR_ALL(d) => {
                let ty = wire_ty(d.mission_type);
                if ty == MissionType::All {
                    self.stored.clear();
                } else {
                    self.stored.remove(&ty);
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

    /// Timers: re-request while receiving; ArduPilot cancels after 8 s without an item.
    pub fn tick(&mut self, now: u64) -> Vec<MavMessage> {
        let Some(rx) = self.rx.as_mut() else {
            return vec![];
        };
        let (ty, partner, next) = (rx.ty, rx.partner, rx.items.len() as u16);
        let timeout = if self.cfg.autopilot == Autopilot::ArduPilot {
            8000
        } else {
            5000
        };
        if now.saturating_sub(rx.last_progress_at) >= timeout {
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
        if now.saturating_sub(rx.last_req_at) >= self.cfg.resend_ms {
            rx.last_req_at = now;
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
               now: u64,
               up: bool,
               msg: MavMessage| {
        let loss = if up { net.loss_up } else { net.loss_down };
        let copies = if rng.gen_range(0..100) < net.duplicate {
            2
        } else {
            1
        };
        for _ in 0..copies {
            if rng.gen_range(0..100) < loss {
                continue;
            }
            let extra = if rng.gen_range(0..100) < net.reorder {
                rng.gen_range(1..=30)
            } else {
                0
            };
            wire.push_back((now + net.latency_ms + extra, up, msg.clone()));
        }
    };
    let mut now = 0u64;
    let mut pending = m.start(now);
    loop {
        for a in pending.drain(..) {
            match a {
                Action::Send(msg) => put(&mut wire, &mut rng, now, true, msg),
                Action::Progress { .. } => {}
                Action::Done(o) => return (Ok(o), now),
                Action::Failed(e) => return (Err(e), now),
            }
        }
        if now > limit_ms {
            panic!("simulation exceeded {limit_ms} ms");
        }
        // Deliver everything due now, in arrival order.
        let mut due: Vec<(u64, bool, MavMessage)> = Vec::new();
        wire.retain(|(t, up, msg)| {
            if *t <= now {
                due.push((*t, *up, msg.clone()));
                false
            } else {
                true
            }
        });
        due.sort_by_key(|(t, _, _)| *t);
        for (_, up, msg) in due {
            if up {
                for r in v.handle(255, 190, &msg, now) {
                    put(&mut wire, &mut rng, now, false, r);
                }
            } else {
                pending.extend(m.handle(Event::msg(vs, vc, msg), now));
            }
        }
        for r in v.tick(now) {
            put(&mut wire, &mut rng, now, false, r);
        }
        if pending.is_empty() {
            pending = m.handle(Event::Tick, now);
        }
        if pending.is_empty() {
            now += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::proto::tests::sample_mission;
    use crate::link::transfer::test_util::{ids, items};
    use crate::link::transfer::{Download, RetryPolicy, Upload};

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
