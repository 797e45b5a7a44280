//! The sans-IO mission transfer machines (`riskroute::link::transfer::{Upload, Download}`) fed
//! arbitrary MAVLink traffic and ticks. Every answer goes through the invariant monitor
//! (`riskroute::link::monitor`, the same code `cargo test` runs in `src/link/chaos_tests.rs`):
//! an item only after its request and only with seq < count, MISSION_COUNT never after an item,
//! success only as the answer to an ACCEPTED ack for the right type from the target to us, fed
//! after every item had been sent; a download returns exactly what the target sent; nothing after
//! finishing; always a deadline while running; and once traffic stops the machine ends within
//! retries + 2 deadline ticks.
//!
//! Input layout (bytes past the end read as 0):
//! - byte 0: bit 0 download (else upload), bits 1-2 mission type (mission, fence, rally,
//!   mission), bits 3-4 autopilot (ArduPilot, PX4, generic, generic)
//! - u16: item count (upload: the mission; download: what the helpful vehicle holds), mod 301
//! - policy: timeout_ms, item_timeout_ms (each: a tag byte, then 0..2047 ms for tags < 0xF0,
//!   else a full u64), retries (u8)
//! - ids: flag byte; bit 0 set → gcs system, gcs component, target system, target component
//!   follow (target component 0 means any), else 255/190 → 1/1
//! - u32: start time
//! - then events until the input ends: an op byte, low nibble the event, high nibble how far
//!   the clock moves first (see `advance_ms` and `event`).
#![no_main]
#![allow(deprecated)] // MISSION_REQUEST / MISSION_ITEM are part of the protocol

use libfuzzer_sys::fuzz_target;
use mavlink::dialects::common::{
    MavAutopilot, MavMessage, MavMissionResult, MavModeFlag, MavState, MavType,
    HEARTBEAT_DATA, MISSION_ACK_DATA, MISSION_COUNT_DATA, MISSION_REQUEST_DATA,
    MISSION_REQUEST_INT_DATA,
};
use mavlink::{MavlinkVersion, Message};
use num_traits::FromPrimitive;
use riskroute::link::monitor::{self, sample_items, Checked, Monitor};
use riskroute::link::proto::{self, Autopilot, ItemInt, MissionType};
use riskroute::link::{Action, Event, Ids, RetryPolicy, Transfer};

/// A cursor over the fuzz input; reads past the end give zeros.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        match self.0.split_first() {
            Some((b, rest)) => {
                self.0 = rest;
                *b
            }
            None => 0,
        }
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes([self.u8(), self.u8()])
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
    fn u64(&mut self) -> u64 {
        (self.u32() as u64) | ((self.u32() as u64) << 32)
    }
    fn take(&mut self, n: usize) -> &[u8] {
        let n = n.min(self.0.len());
        let (a, b) = self.0.split_at(n);
        self.0 = b;
        a
    }
    fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

fn ms(b: &mut Bytes) -> u64 {
    match b.u8() {
        t if t < 0xF0 => (b.u16() & 0x7FF) as u64,
        _ => b.u64(),
    }
}

/// What the traffic generator knows about the transfer (for "natural" seqs and counts).
struct World {
    ids: Ids,
    ty: MissionType,
    n: u16,
    /// Download: the items the vehicle holds.
    stored: Vec<ItemInt>,
    /// Upload: the next item the vehicle wants (one past the highest item sent in order).
    next: u16,
    /// Download: the seq last requested.
    asked: Option<u16>,
    /// Download: whether a request was seen (so a COUNT has been taken).
    counted: bool,
}

impl World {
    fn saw(&mut self, out: &[Action]) {
        for a in out {
            match a {
                Action::Send(MavMessage::MISSION_ITEM_INT(d)) if d.seq == self.next => {
                    self.next += 1
                }
                Action::Send(MavMessage::MISSION_REQUEST_INT(d)) => {
                    self.asked = Some(d.seq);
                    self.counted = true;
                }
                _ => {}
            }
        }
    }

    /// (system, component) of a message and the system it addresses.
    fn hdr(&self, b: &mut Bytes) -> (u8, u8, u8) {
        let sel = b.u8();
        let comp = self.ids.target_component.max(1);
        let (s, c) = match sel & 3 {
            1 => (self.ids.target_system, b.u8()),
            2 => (b.u8(), b.u8()),
            _ => (self.ids.target_system, comp),
        };
        let to = match (sel >> 2) & 3 {
            1 => 0,
            2 => b.u8(),
            _ => self.ids.gcs_system,
        };
        (s, c, to)
    }

    fn ty(&self, b: &mut Bytes) -> MissionType {
        [
            self.ty,
            MissionType::Mission,
            MissionType::Fence,
            MissionType::Rally,
            MissionType::All,
        ][b.u8() as usize % 5]
    }

    fn natural_seq(&self, download: bool) -> u16 {
        if download {
            self.asked.unwrap_or(0)
        } else {
            self.next
        }
    }

    fn seq(&self, b: &mut Bytes, download: bool) -> u16 {
        let nat = self.natural_seq(download);
        match b.u8() % 4 {
            0 => nat,
            1 => nat.saturating_sub(1),
            2 => b.u16(),
            _ => self.n.saturating_add((b.u8() % 4) as u16),
        }
    }

    fn item(&self, seq: u16, ty: MissionType, bogus: bool) -> ItemInt {
        let mut it = self.stored.get(seq as usize).copied().unwrap_or_else(|| {
            let mut x = sample_items(1, ty)[0];
            x.seq = seq;
            x
        });
        it.mission_type = ty;
        if bogus {
            it.x = it.x.wrapping_add(1);
        }
        it
    }
}

fn ack(s: u8, c: u8, to: u8, ty: MissionType, r: MavMissionResult) -> Event {
    Event::msg(
        s,
        c,
        MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: to,
            target_component: 190,
            mavtype: r,
            mission_type: ty.to_mav(),
            opaque_id: 0,
        }),
    )
}

/// The next event, or None for "cancel".
fn event(b: &mut Bytes, w: &World, kind: u8, download: bool) -> Option<Event> {
    let t = w.ids.target_system;
    let tc = w.ids.target_component.max(1);
    let us = w.ids.gcs_system;
    Some(match kind {
        1 | 2 => {
            let (s, c, to) = w.hdr(b);
            let ty = w.ty(b).to_mav();
            let seq = w.seq(b, download);
            let msg = if kind == 1 {
                MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                    seq,
                    target_system: to,
                    target_component: 190,
                    mission_type: ty,
                })
            } else {
                MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
                    seq,
                    target_system: to,
                    target_component: 190,
                    mission_type: ty,
                })
            };
            Event::msg(s, c, msg)
        }
        3 => {
            let (s, c, to) = w.hdr(b);
            let ty = w.ty(b);
            let r = MavMissionResult::from_u8(b.u8() % 16).expect("0..=15");
            ack(s, c, to, ty, r)
        }
        4 => {
            let (s, c, to) = w.hdr(b);
            let ty = w.ty(b).to_mav();
            let count = if b.u8() & 1 == 0 { w.n } else { b.u16() };
            Event::msg(
                s,
                c,
                MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                    count,
                    target_system: to,
                    target_component: 190,
                    mission_type: ty,
                    opaque_id: 0,
                }),
            )
        }
        5 | 6 => {
            let (s, c, to) = w.hdr(b);
            let ty = w.ty(b);
            let seq = w.seq(b, download);
            let it = w.item(seq, ty, b.u8() & 1 == 1);
            let msg = if kind == 5 {
                proto::item_message(&it, to, 190)
            } else {
                proto::legacy_item_message(&it, to, 190)
            };
            Event::msg(s, c, msg)
        }
        7 => {
            let (s, c, _) = w.hdr(b);
            let id = b.u16() as u32;
            let msg = MavMessage::default_message_from_id(id).unwrap_or(MavMessage::HEARTBEAT(
                HEARTBEAT_DATA {
                    custom_mode: 0,
                    mavtype: MavType::MAV_TYPE_QUADROTOR,
                    autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
                    base_mode: MavModeFlag::empty(),
                    system_status: MavState::MAV_STATE_STANDBY,
                    mavlink_version: 3,
                },
            ));
            Event::msg(s, c, msg)
        }
        8 => {
            // Any message the dialect can parse, every field from the input.
            let (s, c, _) = w.hdr(b);
            let id = b.u16() as u32;
            let len = b.u8() as usize;
            let payload = b.take(len).to_vec();
            match MavMessage::parse(MavlinkVersion::V2, id, &payload) {
                Ok(m) => Event::msg(s, c, m),
                Err(_) => Event::Tick,
            }
        }
        9 => return None,
        10 => {
            // What a helpful vehicle would send next.
            if download {
                if !w.counted {
                    Event::msg(
                        t,
                        tc,
                        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                            count: w.n,
                            target_system: us,
                            target_component: 190,
                            mission_type: w.ty.to_mav(),
                            opaque_id: 0,
                        }),
                    )
                } else {
                    let seq = w.asked.unwrap_or(0);
                    Event::msg(
                        t,
                        tc,
                        proto::item_message(&w.item(seq, w.ty, false), us, 190),
                    )
                }
            } else if w.next >= w.n {
                ack(t, tc, us, w.ty, MavMissionResult::MAV_MISSION_ACCEPTED)
            } else {
                Event::msg(
                    t,
                    tc,
                    MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                        seq: w.next,
                        target_system: us,
                        target_component: 190,
                        mission_type: w.ty.to_mav(),
                    }),
                )
            }
        }
        _ => Event::Tick,
    })
}

fn advance_ms<M: Transfer, Mon: Monitor>(
    b: &mut Bytes,
    m: &Checked<M, Mon>,
    sel: u8,
    p: &RetryPolicy,
) -> u64 {
    let now_ms = m.now_ms();
    match sel {
        1 => now_ms.saturating_add(1),
        2 => now_ms.saturating_add(p.item_timeout_ms),
        3 => now_ms.saturating_add(p.timeout_ms),
        4 => now_ms.max(m.machine.deadline_ms().unwrap_or(now_ms)),
        5 => now_ms.saturating_add(b.u8() as u64),
        6 => now_ms.saturating_add(b.u16() as u64),
        7 => now_ms.saturating_add(b.u32() as u64),
        _ => now_ms,
    }
}

fn run<M: Transfer, Mon: Monitor>(
    mut m: Checked<M, Mon>,
    b: &mut Bytes,
    w: &mut World,
    p: &RetryPolicy,
    download: bool,
    now_ms: u64,
    ctx: &str,
) {
    let check = |r: Result<Vec<Action>, String>| r.unwrap_or_else(|e| panic!("{ctx}: {e}"));
    let out = check(m.start(now_ms));
    w.saw(&out);
    let mut steps = 0;
    while !b.is_empty() && steps < 20_000 {
        steps += 1;
        let op = b.u8();
        let now_ms = advance_ms(b, &m, op >> 4, p);
        let out = match event(b, w, op & 15, download) {
            Some(ev) => check(m.feed(ev, now_ms)),
            None => check(m.cancel(now_ms)),
        };
        w.saw(&out);
    }
    m.finish().unwrap_or_else(|e| panic!("{ctx}: {e}"));
    if trace() {
        eprintln!("{ctx}: {steps} events, {}", m.monitor.outcome());
    }
}

/// `UPLOAD_FUZZ_TRACE=1` prints each input's outcome (to check what the seeds reach).
fn trace() -> bool {
    static T: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *T.get_or_init(|| std::env::var_os("UPLOAD_FUZZ_TRACE").is_some())
}

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes(data);
    let mode = b.u8();
    let download = mode & 1 == 1;
    let ty = [
        MissionType::Mission,
        MissionType::Fence,
        MissionType::Rally,
        MissionType::Mission,
    ][((mode >> 1) & 3) as usize];
    let ap = [
        Autopilot::ArduPilot,
        Autopilot::Px4,
        Autopilot::Generic,
        Autopilot::Generic,
    ][((mode >> 3) & 3) as usize];
    let n = b.u16() % 301;
    let timeout_ms = ms(&mut b);
    let policy = RetryPolicy {
        timeout_ms,
        item_timeout_ms: ms(&mut b),
        retries: b.u8() as u32,
        // Not read from the input, so that the seeds' layout stays; 0..u64::MAX all the same.
        no_space_retry_ms: timeout_ms.saturating_mul(2),
    };
    let ids = if b.u8() & 1 == 1 {
        Ids {
            gcs_system: b.u8(),
            gcs_component: b.u8(),
            target_system: b.u8(),
            target_component: b.u8(),
        }
    } else {
        Ids {
            gcs_system: 255,
            gcs_component: 190,
            target_system: 1,
            target_component: 1,
        }
    };
    let now_ms = b.u32() as u64;
    let mut w = World {
        ids,
        ty,
        n,
        stored: if download {
            sample_items(n as usize, ty)
        } else {
            vec![]
        },
        next: 0,
        asked: None,
        counted: false,
    };
    let ctx = format!(
        "{} {ty} {n} items {ap} {policy:?} {ids:?}",
        if download { "download" } else { "upload" }
    );
    if download {
        let m = monitor::download(ids, policy, ty);
        run(m, &mut b, &mut w, &policy, true, now_ms, &ctx);
    } else {
        let m = monitor::upload(ids, policy, ap, ty, sample_items(n as usize, ty));
        run(m, &mut b, &mut w, &policy, false, now_ms, &ctx);
    }
});
