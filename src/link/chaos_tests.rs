//! Invariant checks of the sans-IO [`Upload`] and [`Download`] machines under arbitrary MAVLink
//! traffic (issue 7: "the upload state machine fed arbitrary MAVLink message sequences and
//! ticks").
//!
//! A seeded generator (deterministic, fast, thousands of cases in `cargo test`) mixes a mostly
//! helpful vehicle (so that success paths are reached often) with adversarial traffic: requests
//! for random seqs including beyond the count and `u16::MAX`, legacy MISSION_REQUEST, ACKs of every
//! MAV_MISSION_RESULT and every mission type (including early ACCEPTED), the same messages from
//! other system / component ids or addressed to another GCS, unrelated messages, and ticks at
//! random times. A monitor checks every action the machine returns:
//!
//! Upload
//! - an item is only sent with `seq < count`, with the right mission type, target and content,
//!   and only after the target requested that seq (MISSION_REQUEST_INT or MISSION_REQUEST);
//! - MISSION_COUNT is never sent once an item has been sent;
//! - success (`Done(Uploaded)`) is only ever the answer to an ACCEPTED ack for the upload's
//!   mission type, from the target, addressed to us, fed after every item had been sent, and
//!   reports the right count;
//! - once finished it stays silent; while running it always has a deadline; after traffic stops
//!   it finishes within `retries + 2` deadline ticks.
//!
//! Download
//! - requests only `seq < count` of a COUNT received from the target for the right type;
//! - success returns exactly `count` items, item `i` with seq `i`, the right mission type and the
//!   content of an item message the target really sent for that seq, and sends ACK ACCEPTED;
//! - the same silence / deadline / termination rules.

#![allow(deprecated)] // MISSION_REQUEST / MISSION_ITEM are deprecated but part of the protocol.

use super::fake::{simulate, FakeAutopilot, FakeConfig, NetConfig};
use super::proto::{self, Autopilot, ItemInt, MissionType};
use super::transfer::{Action, Download, Event, Ids, Outcome, RetryPolicy, Transfer, Upload};
use super::TransferError;
use mavlink::dialects::common::{
    MavAutopilot, MavMessage, MavMissionResult, MavModeFlag, MavState, MavType, HEARTBEAT_DATA,
    MISSION_ACK_DATA, MISSION_COUNT_DATA, MISSION_REQUEST_DATA, MISSION_REQUEST_INT_DATA,
};
use mavlink::Message;
use num_traits::FromPrimitive;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const GCS: (u8, u8) = (255, 190);
const VEH: (u8, u8) = (1, 1);

fn ids() -> Ids {
    Ids {
        gcs_system: GCS.0,
        gcs_component: GCS.1,
        target_system: VEH.0,
        target_component: VEH.1,
    }
}

const TYPES: [MissionType; 4] = [
    MissionType::Mission,
    MissionType::Fence,
    MissionType::Rally,
    MissionType::All,
];

/// `n` distinct valid-looking wire items of type `ty` (content is irrelevant to the machines,
/// but distinct so that a wrong item is noticed).
fn items(n: usize, ty: MissionType) -> Vec<ItemInt> {
    (0..n)
        .map(|i| ItemInt {
            seq: i as u16,
            frame: 6,
            command: 16,
            current: (i == 0 && ty == MissionType::Mission) as u8,
            autocontinue: 1,
            params: [0.0, i as f32, 0.0, f32::NAN],
            x: 12_700_000 + i as i32,
            y: 1_038_000_000 - i as i32,
            z: 30.0 + i as f32 * 0.01,
            mission_type: ty,
        })
        .collect()
}

/// Who a generated message claims to come from and whom it addresses.
#[derive(Debug, Clone, Copy)]
struct Hdr {
    from: (u8, u8),
    to_sys: u8,
}

impl Hdr {
    fn valid_from_target(&self) -> bool {
        self.from == VEH && (self.to_sys == 0 || self.to_sys == GCS.0)
    }
}

fn gen_hdr(rng: &mut ChaCha8Rng) -> Hdr {
    let from = match rng.gen_range(0..10) {
        0 => (2, 1),                      // a second vehicle
        1 => (1, rng.gen_range(2..=255)), // another component of the target (camera, gimbal)
        2 => (rng.gen(), rng.gen()),
        _ => VEH,
    };
    let to_sys = match rng.gen_range(0..10) {
        0 => 254, // another GCS
        1 => rng.gen(),
        2 => 0, // broadcast
        _ => GCS.0,
    };
    Hdr { from, to_sys }
}

fn gen_type(rng: &mut ChaCha8Rng, own: MissionType) -> MissionType {
    if rng.gen_bool(0.75) {
        own
    } else {
        TYPES[rng.gen_range(0..TYPES.len())]
    }
}

fn gen_seq(rng: &mut ChaCha8Rng, count: u16, natural: u16) -> u16 {
    match rng.gen_range(0..10) {
        0 => rng.gen_range(count..=count.saturating_add(3)), // beyond the count
        1 => u16::MAX,
        2 | 3 => rng.gen_range(0..count.max(1)), // any earlier / later item
        _ => natural,
    }
}

fn request(hdr: Hdr, ty: MissionType, seq: u16, legacy: bool) -> Event {
    let msg = if legacy {
        MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
            seq,
            target_system: hdr.to_sys,
            target_component: GCS.1,
            mission_type: ty.to_mav(),
        })
    } else {
        MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: hdr.to_sys,
            target_component: GCS.1,
            mission_type: ty.to_mav(),
        })
    };
    Event::Msg(hdr.from.0, hdr.from.1, msg)
}

fn ack(hdr: Hdr, ty: MissionType, result: u8) -> Event {
    Event::Msg(
        hdr.from.0,
        hdr.from.1,
        MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: hdr.to_sys,
            target_component: GCS.1,
            mavtype: MavMissionResult::from_u8(result).expect("result 0..=15"),
            mission_type: ty.to_mav(),
            opaque_id: 0,
        }),
    )
}

fn unrelated(rng: &mut ChaCha8Rng, hdr: Hdr) -> Event {
    let msg = match rng.gen_range(0..4) {
        0 => MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_STANDBY,
            mavlink_version: 3,
        }),
        1 => MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: rng.gen(),
            target_system: hdr.to_sys,
            target_component: GCS.1,
            mission_type: gen_type(rng, MissionType::Mission).to_mav(),
            opaque_id: rng.gen(),
        }),
        2 => proto::item_message(&items(1, MissionType::Mission)[0], hdr.to_sys, GCS.1),
        _ => loop {
            // any message of the dialect, default content
            if let Some(m) = MavMessage::default_message_from_id(rng.gen_range(0..500)) {
                break m;
            }
        },
    };
    Event::Msg(hdr.from.0, hdr.from.1, msg)
}

fn is_valid_request_for(ev: &Event, ty: MissionType) -> Option<u16> {
    let Event::Msg(s, c, msg) = ev else {
        return None;
    };
    let (seq, to, t) = match msg {
        MavMessage::MISSION_REQUEST_INT(d) => (d.seq, d.target_system, d.mission_type),
        MavMessage::MISSION_REQUEST(d) => (d.seq, d.target_system, d.mission_type),
        _ => return None,
    };
    let hdr = Hdr {
        from: (*s, *c),
        to_sys: to,
    };
    (hdr.valid_from_target() && MissionType::from_mav(t) == Some(ty)).then_some(seq)
}

fn is_valid_accepted(ev: &Event, ty: MissionType) -> bool {
    match ev {
        Event::Msg(s, c, MavMessage::MISSION_ACK(d)) => {
            let hdr = Hdr {
                from: (*s, *c),
                to_sys: d.target_system,
            };
            hdr.valid_from_target()
                && MissionType::from_mav(d.mission_type) == Some(ty)
                && d.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED
        }
        _ => false,
    }
}

/// Checks the upload invariants on every step; returns the outcome.
struct UploadMonitor {
    ty: MissionType,
    items: Vec<ItemInt>,
    requested: Vec<bool>,
    sent: Vec<bool>,
    finished: Option<Result<u16, TransferError>>,
    ctx: String,
}

impl UploadMonitor {
    fn new(ty: MissionType, items: Vec<ItemInt>, ctx: String) -> Self {
        let n = items.len();
        UploadMonitor {
            ty,
            items,
            requested: vec![false; n],
            sent: vec![false; n],
            finished: None,
            ctx,
        }
    }

    /// `ev` is the event fed (None for start), `out` what the machine answered.
    fn check(&mut self, ev: Option<&Event>, out: &[Action]) {
        let ctx = &self.ctx;
        if self.finished.is_some() {
            assert!(out.is_empty(), "{ctx}: actions after finishing: {out:?}");
            return;
        }
        if let Some(seq) = ev.and_then(|e| is_valid_request_for(e, self.ty)) {
            if let Some(r) = self.requested.get_mut(seq as usize) {
                *r = true;
            }
        }
        let n = self.items.len();
        for a in out {
            assert!(
                self.finished.is_none(),
                "{ctx}: action after Done/Failed: {a:?}"
            );
            match a {
                Action::Send(MavMessage::MISSION_ITEM_INT(d)) => {
                    let s = d.seq as usize;
                    assert!(s < n, "{ctx}: sent item {s} of {n}");
                    assert!(self.requested[s], "{ctx}: sent item {s} never requested");
                    assert_eq!((d.target_system, d.target_component), VEH, "{ctx}");
                    assert_eq!(
                        MissionType::from_mav(d.mission_type),
                        Some(self.ty),
                        "{ctx}"
                    );
                    let it = proto::from_item_int(d);
                    assert!(
                        proto::compare(&self.items[s..=s], &[it], Autopilot::Px4).is_ok()
                            && it.seq == self.items[s].seq
                            && it.current == self.items[s].current,
                        "{ctx}: item {s} content {it:?}"
                    );
                    self.sent[s] = true;
                }
                Action::Send(MavMessage::MISSION_COUNT(d)) => {
                    assert!(
                        !self.sent.iter().any(|&x| x),
                        "{ctx}: MISSION_COUNT after items were sent"
                    );
                    assert_eq!(d.count as usize, n, "{ctx}");
                    assert_eq!(
                        MissionType::from_mav(d.mission_type),
                        Some(self.ty),
                        "{ctx}"
                    );
                }
                Action::Send(MavMessage::MISSION_ACK(d)) => {
                    // only ever our cancel when giving up
                    assert_eq!(
                        d.mavtype,
                        MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                        "{ctx}"
                    );
                }
                Action::Send(m) => panic!("{ctx}: unexpected send {m:?}"),
                Action::Progress { done, total } => {
                    assert!(done <= total && *total as usize == n, "{ctx}: {a:?}")
                }
                Action::Done(o) => {
                    let ev = ev.unwrap_or_else(|| panic!("{ctx}: Done from start()"));
                    assert!(
                        is_valid_accepted(ev, self.ty),
                        "{ctx}: success on {ev:?}, not an ACCEPTED ack from the target"
                    );
                    let missing: Vec<usize> = (0..n).filter(|&i| !self.sent[i]).collect();
                    assert!(
                        missing.is_empty(),
                        "{ctx}: success but items {missing:?} never sent"
                    );
                    assert_eq!(o, &Outcome::Uploaded { count: n as u16 }, "{ctx}");
                    self.finished = Some(Ok(n as u16));
                }
                Action::Failed(e) => self.finished = Some(Err(e.clone())),
            }
        }
    }
}

/// A vehicle model that mostly asks for what it needs, so that success is reachable.
struct HelpfulVehicle {
    count: u16,
    next: u16,
}

impl HelpfulVehicle {
    fn on_sent(&mut self, out: &[Action], rng: &mut ChaCha8Rng, loss: f64) {
        for a in out {
            if let Action::Send(MavMessage::MISSION_ITEM_INT(d)) = a {
                if d.seq == self.next && !rng.gen_bool(loss) {
                    self.next += 1;
                }
            }
        }
    }
}

fn gen_upload_event(
    rng: &mut ChaCha8Rng,
    v: &HelpfulVehicle,
    ty: MissionType,
    adversity: f64,
) -> Option<Event> {
    if !rng.gen_bool(adversity) {
        // helpful: request what is needed, or ACCEPTED once everything arrived
        if v.next >= v.count {
            return Some(ack(
                Hdr {
                    from: VEH,
                    to_sys: GCS.0,
                },
                ty,
                0,
            ));
        }
        let hdr = Hdr {
            from: VEH,
            to_sys: GCS.0,
        };
        return Some(request(hdr, ty, v.next, rng.gen_bool(0.3)));
    }
    let hdr = gen_hdr(rng);
    Some(match rng.gen_range(0..10) {
        0..=3 => request(
            hdr,
            gen_type(rng, ty),
            gen_seq(rng, v.count, v.next),
            rng.gen_bool(0.5),
        ),
        4..=6 => {
            let result = if rng.gen_bool(0.4) {
                0 // (early) ACCEPTED
            } else {
                rng.gen_range(0..=15)
            };
            ack(hdr, gen_type(rng, ty), result)
        }
        7 | 8 => unrelated(rng, hdr),
        _ => return None, // a tick
    })
}

fn policy(rng: &mut ChaCha8Rng) -> RetryPolicy {
    RetryPolicy {
        timeout_ms: rng.gen_range(1..=2000),
        item_timeout_ms: rng.gen_range(1..=500),
        retries: rng.gen_range(0..=8),
    }
}

/// Runs one random upload case; returns whether it succeeded.
fn upload_case(seed: u64) -> bool {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let ty = TYPES[rng.gen_range(0..3)];
    let n = match rng.gen_range(0..10) {
        0 => 1,
        1 => rng.gen_range(100..=300),
        _ => rng.gen_range(2..=30),
    };
    let ap = if rng.gen_bool(0.5) {
        Autopilot::ArduPilot
    } else {
        Autopilot::Px4
    };
    let pol = policy(&mut rng);
    let adversity = [0.05, 0.3, 0.7, 1.0][rng.gen_range(0..4)];
    let loss = rng.gen_range(0.0..0.4);
    let its = items(n, ty);
    let ctx = format!("upload seed {seed} ({ty}, {n} items, {ap}, {pol:?}, adversity {adversity})");
    let mut m = Upload::new(ids(), pol, ap, ty, its.clone());
    let mut mon = UploadMonitor::new(ty, its, ctx.clone());
    let mut v = HelpfulVehicle {
        count: n as u16,
        next: 0,
    };
    let mut now = rng.gen_range(0..1_000_000u64);
    let out = m.start(now);
    mon.check(None, &out);
    v.on_sent(&out, &mut rng, loss);
    let steps = rng.gen_range(1..=(n * 6 + 50));
    for _ in 0..steps {
        if mon.finished.is_some() {
            break;
        }
        // time moves by 0, a little, or past the deadline
        now += match rng.gen_range(0..4) {
            0 => 0,
            1 | 2 => rng.gen_range(0..=pol.item_timeout_ms),
            _ => rng.gen_range(0..=2 * pol.timeout_ms.max(pol.item_timeout_ms)),
        };
        let ev = gen_upload_event(&mut rng, &v, ty, adversity).unwrap_or(Event::Tick);
        let out = m.handle(ev.clone(), now);
        mon.check(Some(&ev), &out);
        v.on_sent(&out, &mut rng, loss);
        if mon.finished.is_none() {
            let d = m.deadline();
            assert!(d.is_some(), "{ctx}: running without a deadline");
        }
    }
    // Traffic stops: it must finish within retries + 2 deadline ticks.
    let mut ticks = 0;
    while mon.finished.is_none() {
        let d = m.deadline().unwrap_or_else(|| panic!("{ctx}: no deadline"));
        assert!(
            d <= now + pol.timeout_ms.max(pol.item_timeout_ms),
            "{ctx}: deadline {d} too far after {now}"
        );
        now = now.max(d);
        let out = m.handle(Event::Tick, now);
        mon.check(Some(&Event::Tick), &out);
        ticks += 1;
        assert!(
            ticks <= pol.retries + 2,
            "{ctx}: no end after {ticks} ticks"
        );
    }
    // Finished machines stay finished.
    assert!(m.deadline().is_none(), "{ctx}");
    for ev in [
        Event::Tick,
        ack(
            Hdr {
                from: VEH,
                to_sys: GCS.0,
            },
            ty,
            0,
        ),
        request(
            Hdr {
                from: VEH,
                to_sys: GCS.0,
            },
            ty,
            0,
            false,
        ),
    ] {
        assert!(m.handle(ev, now + 10_000_000).is_empty(), "{ctx}");
    }
    assert!(m.cancel(now).is_empty(), "{ctx}");
    matches!(mon.finished, Some(Ok(_)))
}

#[test]
fn upload_invariants_under_arbitrary_traffic() {
    let cases = 3000u64;
    let mut ok = 0;
    for seed in 0..cases {
        ok += upload_case(seed) as u64;
    }
    // The generator must reach both outcomes often, or it checks nothing.
    assert!(
        ok > cases / 10 && ok < cases * 9 / 10,
        "{ok} of {cases} succeeded"
    );
}

/// Download monitor: what the target really sent, per seq, and the COUNT it announced.
struct DownloadMonitor {
    ty: MissionType,
    count: Option<u16>,
    offered: Vec<Vec<ItemInt>>,
    finished: bool,
    succeeded: bool,
    ctx: String,
}

impl DownloadMonitor {
    fn check(&mut self, ev: Option<&Event>, out: &[Action]) {
        let ctx = self.ctx.clone();
        if self.finished {
            assert!(out.is_empty(), "{ctx}: actions after finishing: {out:?}");
            return;
        }
        if let Some(Event::Msg(s, c, msg)) = ev {
            let from_target = (*s, *c) == VEH;
            match msg {
                MavMessage::MISSION_COUNT(d)
                    if from_target
                        && (d.target_system == 0 || d.target_system == GCS.0)
                        && MissionType::from_mav(d.mission_type) == Some(self.ty)
                        && self.count.is_none()
                        // the first valid COUNT decides (later ones are duplicates/noise)
                        && out
                            .iter()
                            .any(|a| matches!(a, Action::Send(_) | Action::Done(_))) =>
                {
                    self.count = Some(d.count);
                }
                MavMessage::MISSION_ITEM_INT(d)
                    if from_target
                        && (d.target_system == 0 || d.target_system == GCS.0)
                        && MissionType::from_mav(d.mission_type) == Some(self.ty) =>
                {
                    let it = proto::from_item_int(d);
                    let s = it.seq as usize;
                    if self.offered.len() <= s {
                        self.offered.resize(s + 1, vec![]);
                    }
                    self.offered[s].push(it);
                }
                _ => {}
            }
        }
        for a in out {
            assert!(!self.finished, "{ctx}: action after Done/Failed: {a:?}");
            match a {
                Action::Send(MavMessage::MISSION_REQUEST_LIST(d)) => {
                    assert!(self.count.is_none(), "{ctx}: REQUEST_LIST after COUNT");
                    assert_eq!(MissionType::from_mav(d.mission_type), Some(self.ty));
                }
                Action::Send(MavMessage::MISSION_REQUEST_INT(d)) => {
                    let c = self
                        .count
                        .unwrap_or_else(|| panic!("{ctx}: request before COUNT"));
                    assert!(d.seq < c, "{ctx}: requested {} of {c}", d.seq);
                    assert_eq!(MissionType::from_mav(d.mission_type), Some(self.ty));
                }
                Action::Send(MavMessage::MISSION_ACK(_)) => {}
                Action::Send(m) => panic!("{ctx}: unexpected send {m:?}"),
                Action::Progress { done, total } => assert!(done <= total, "{ctx}"),
                Action::Done(Outcome::Downloaded(v)) => {
                    let c = self
                        .count
                        .unwrap_or_else(|| panic!("{ctx}: done without COUNT"));
                    assert_eq!(v.len(), c as usize, "{ctx}");
                    for (i, it) in v.iter().enumerate() {
                        assert_eq!(it.seq as usize, i, "{ctx}");
                        assert_eq!(it.mission_type, self.ty, "{ctx}");
                        assert!(
                            self.offered.get(i).is_some_and(|o| o.iter().any(|x| x == it
                                || x.seq == it.seq
                                    && proto::compare(&[*x], &[*it], Autopilot::Px4).is_ok())),
                            "{ctx}: item {i} was never sent by the target: {it:?}"
                        );
                    }
                    assert!(
                        out.iter()
                            .any(|a| matches!(a, Action::Send(MavMessage::MISSION_ACK(k))
                            if k.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED)),
                        "{ctx}: no ACK ACCEPTED at the end"
                    );
                    self.finished = true;
                    self.succeeded = true;
                }
                Action::Done(o) => panic!("{ctx}: {o:?}"),
                Action::Failed(_) => self.finished = true,
            }
        }
    }
}

fn download_case(seed: u64) -> bool {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xD0D0);
    let ty = TYPES[rng.gen_range(0..3)];
    let n: u16 = match rng.gen_range(0..10) {
        0 => 0,
        1 => rng.gen_range(100..=300),
        _ => rng.gen_range(1..=30),
    };
    let pol = policy(&mut rng);
    let adversity = [0.05, 0.3, 0.7, 1.0][rng.gen_range(0..4)];
    let stored = items(n as usize, ty);
    let ctx = format!("download seed {seed} ({ty}, {n} items, {pol:?}, adversity {adversity})");
    let mut m = Download::new(ids(), pol, ty);
    let mut mon = DownloadMonitor {
        ty,
        count: None,
        offered: vec![],
        finished: false,
        succeeded: false,
        ctx: ctx.clone(),
    };
    let mut now = rng.gen_range(0..1_000_000u64);
    let out = m.start(now);
    mon.check(None, &out);
    // the seq the machine last asked for (helpful answers)
    let mut asked: Option<u16> = None;
    let note = |out: &[Action], asked: &mut Option<u16>| {
        for a in out {
            if let Action::Send(MavMessage::MISSION_REQUEST_INT(d)) = a {
                *asked = Some(d.seq);
            }
        }
    };
    note(&out, &mut asked);
    let steps = rng.gen_range(1..=(n as usize * 15 + 60));
    for _ in 0..steps {
        if mon.finished {
            break;
        }
        now += rng.gen_range(0..=pol.item_timeout_ms + 10);
        let hdr = if rng.gen_bool(adversity) {
            gen_hdr(&mut rng)
        } else {
            Hdr {
                from: VEH,
                to_sys: GCS.0,
            }
        };
        let t = if rng.gen_bool(adversity) {
            gen_type(&mut rng, ty)
        } else {
            ty
        };
        let ev = match rng.gen_range(0..12) {
            0..=1 => Event::Msg(
                hdr.from.0,
                hdr.from.1,
                MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                    count: if rng.gen_bool(adversity) {
                        rng.gen()
                    } else {
                        n
                    },
                    target_system: hdr.to_sys,
                    target_component: GCS.1,
                    mission_type: t.to_mav(),
                    opaque_id: 0,
                }),
            ),
            2..=6 => {
                let seq = if rng.gen_bool(adversity) {
                    gen_seq(&mut rng, n, asked.unwrap_or(0))
                } else {
                    asked.unwrap_or(0)
                };
                let mut it = stored.get(seq as usize).copied().unwrap_or_else(|| {
                    let mut x = items(1, ty)[0];
                    x.seq = seq;
                    x
                });
                it.mission_type = t;
                if rng.gen_bool(adversity * 0.2) {
                    it.x += 1; // a bogus variant of the item
                }
                Event::Msg(
                    hdr.from.0,
                    hdr.from.1,
                    proto::item_message(&it, hdr.to_sys, GCS.1),
                )
            }
            7 if rng.gen_bool(adversity * 0.3) => ack(hdr, t, rng.gen_range(0..=15)),
            7 | 8 => unrelated(&mut rng, hdr),
            _ => Event::Tick,
        };
        let out = m.handle(ev.clone(), now);
        mon.check(Some(&ev), &out);
        note(&out, &mut asked);
        if !mon.finished {
            assert!(m.deadline().is_some(), "{ctx}");
        }
    }
    let mut ticks = 0;
    while !mon.finished {
        let d = m.deadline().unwrap_or_else(|| panic!("{ctx}: no deadline"));
        assert!(d <= now + pol.timeout_ms.max(pol.item_timeout_ms), "{ctx}");
        now = now.max(d);
        let out = m.handle(Event::Tick, now);
        mon.check(Some(&Event::Tick), &out);
        ticks += 1;
        assert!(
            ticks <= pol.retries + 2,
            "{ctx}: no end after {ticks} ticks"
        );
    }
    assert!(m.deadline().is_none(), "{ctx}");
    assert!(m.handle(Event::Tick, now + 10_000_000).is_empty(), "{ctx}");
    mon.succeeded
}

#[test]
fn download_invariants_under_arbitrary_traffic() {
    let cases = 3000u64;
    let ok = (0..cases).filter(|&s| download_case(s)).count() as u64;
    assert!(
        ok > cases / 10 && ok < cases * 9 / 10,
        "{ok} of {cases} succeeded"
    );
}

/// Whole transfers against the in-process [`FakeAutopilot`] on a lossy, duplicating,
/// reordering simulated link: every success is a faithful copy.
#[test]
fn simulated_lossy_uploads_store_exactly_what_was_sent() {
    for seed in 0..40u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let ap = if seed % 2 == 0 {
            Autopilot::ArduPilot
        } else {
            Autopilot::Px4
        };
        let n = rng.gen_range(5..=120);
        let net = NetConfig {
            loss_up: rng.gen_range(0..25),
            loss_down: rng.gen_range(0..25),
            duplicate: rng.gen_range(0..20),
            reorder: rng.gen_range(0..20),
            latency_ms: rng.gen_range(0..5),
        };
        let mut v = FakeAutopilot::new(FakeConfig::new(ap));
        let its = items(n, MissionType::Mission);
        let pol = RetryPolicy {
            retries: 8,
            ..Default::default()
        };
        let mut u = Upload::new(ids(), pol, ap, MissionType::Mission, its.clone());
        let (r, _) = simulate(&mut u, &mut v, net, seed, 3_600_000);
        if r.is_ok() {
            let got = &v.stored[&MissionType::Mission];
            assert_eq!(got.len(), n, "seed {seed}");
            for (a, b) in its
                .iter()
                .zip(got)
                .skip((ap == Autopilot::ArduPilot) as usize)
            {
                assert_eq!(a.x, b.x, "seed {seed}");
                assert!(
                    proto::compare(&[*a], &[*b], Autopilot::Px4).is_ok(),
                    "seed {seed}"
                );
            }
        }
    }
}
