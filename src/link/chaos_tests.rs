//! Seeded generator of arbitrary MAVLink traffic for the sans-IO `Upload` and `Download`
//! machines (issue 7: "the upload state machine fed arbitrary MAVLink message sequences and
//! ticks"); the invariants themselves live in [`super::monitor`], shared with the fuzz target.
//!
//! The generator (deterministic, fast, thousands of cases in `cargo test`) mixes a mostly
//! helpful vehicle (so that success paths are reached often) with adversarial traffic: requests
//! for random seqs including beyond the count and `u16::MAX`, legacy MISSION_REQUEST, ACKs of every
//! MAV_MISSION_RESULT and every mission type (including early ACCEPTED), the same messages from
//! other system / component ids or addressed to another GCS, unrelated messages, and ticks at
//! random times. Every answer of the machine goes through the monitor.

#![allow(deprecated)] // MISSION_REQUEST / MISSION_ITEM are deprecated but part of the protocol.

use super::fake::{simulate, FakeAutopilot, FakeConfig, NetConfig};
use super::monitor::{self, sample_items};
use super::proto::{self, Autopilot, ItemInt, MissionType};
use super::transfer::{Action, Event, Ids, RetryPolicy, Upload};
use mavlink::dialects::common::{
    MavAutopilot, MavMessage, MavMissionResult, MavModeFlag, MavState, MavType, HEARTBEAT_DATA,
    MISSION_ACK_DATA, MISSION_COUNT_DATA, MISSION_REQUEST_DATA, MISSION_REQUEST_INT_DATA,
};
use mavlink::Message;
use num_traits::FromPrimitive;
use rand::{RngExt, SeedableRng};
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

fn items(n: usize, ty: MissionType) -> Vec<ItemInt> {
    sample_items(n, ty)
}

/// Who a generated message claims to come from and whom it addresses.
#[derive(Debug, Clone, Copy)]
struct Hdr {
    from: (u8, u8),
    to_sys: u8,
}

fn gen_hdr(rng: &mut ChaCha8Rng) -> Hdr {
    let from = match rng.random_range(0..10) {
        0 => (2, 1),                         // a second vehicle
        1 => (1, rng.random_range(2..=255)), // another component of the target (camera, gimbal)
        2 => (rng.random(), rng.random()),
        _ => VEH,
    };
    let to_sys = match rng.random_range(0..10) {
        0 => 254, // another GCS
        1 => rng.random(),
        2 => 0, // broadcast
        _ => GCS.0,
    };
    Hdr { from, to_sys }
}

fn gen_type(rng: &mut ChaCha8Rng, own: MissionType) -> MissionType {
    if rng.random_bool(0.75) {
        own
    } else {
        TYPES[rng.random_range(0..TYPES.len())]
    }
}

fn gen_seq(rng: &mut ChaCha8Rng, count: u16, natural: u16) -> u16 {
    match rng.random_range(0..10) {
        0 => rng.random_range(count..=count.saturating_add(3)), // beyond the count
        1 => u16::MAX,
        2 | 3 => rng.random_range(0..count.max(1)), // any earlier / later item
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
    Event::msg(hdr.from.0, hdr.from.1, msg)
}

fn ack(hdr: Hdr, ty: MissionType, result: u8) -> Event {
    Event::msg(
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
    let msg = match rng.random_range(0..4) {
        0 => MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_STANDBY,
            mavlink_version: 3,
        }),
        1 => MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: rng.random(),
            target_system: hdr.to_sys,
            target_component: GCS.1,
            mission_type: gen_type(rng, MissionType::Mission).to_mav(),
            opaque_id: rng.random(),
        }),
        2 => proto::item_message(&items(1, MissionType::Mission)[0], hdr.to_sys, GCS.1),
        _ => loop {
            // any message of the dialect, default content
            if let Some(m) = MavMessage::default_message_from_id(rng.random_range(0..500)) {
                break m;
            }
        },
    };
    Event::msg(hdr.from.0, hdr.from.1, msg)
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
                if d.seq == self.next && !rng.random_bool(loss) {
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
    if !rng.random_bool(adversity) {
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
        return Some(request(hdr, ty, v.next, rng.random_bool(0.3)));
    }
    let hdr = gen_hdr(rng);
    Some(match rng.random_range(0..10) {
        0..=3 => request(
            hdr,
            gen_type(rng, ty),
            gen_seq(rng, v.count, v.next),
            rng.random_bool(0.5),
        ),
        4..=6 => {
            let result = if rng.random_bool(0.4) {
                0 // (early) ACCEPTED
            } else {
                rng.random_range(0..=15)
            };
            ack(hdr, gen_type(rng, ty), result)
        }
        7 | 8 => unrelated(rng, hdr),
        _ => return None, // a tick
    })
}

fn policy(rng: &mut ChaCha8Rng) -> RetryPolicy {
    RetryPolicy {
        timeout_ms: rng.random_range(1..=2000),
        item_timeout_ms: rng.random_range(1..=500),
        retries: rng.random_range(0..=8),
        no_space_retry_ms: rng.random_range(0..=4000),
    }
}

/// Runs one random upload case; returns whether it succeeded.
fn upload_case(seed: u64) -> bool {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let ty = TYPES[rng.random_range(0..3)];
    let n = match rng.random_range(0..10) {
        0 => 1,
        1 => rng.random_range(100..=300),
        _ => rng.random_range(2..=30),
    };
    let ap = if rng.random_bool(0.5) {
        Autopilot::ArduPilot
    } else {
        Autopilot::Px4
    };
    let pol = policy(&mut rng);
    let adversity = [0.05, 0.3, 0.7, 1.0][rng.random_range(0..4)];
    let loss = rng.random_range(0.0..0.4);
    let ctx = format!("upload seed {seed} ({ty}, {n} items, {ap}, {pol:?}, adversity {adversity})");
    let ok = |r: Result<Vec<Action>, String>| r.unwrap_or_else(|e| panic!("{ctx}: {e}"));
    let mut m = monitor::upload(ids(), pol, ap, ty, items(n, ty));
    let mut v = HelpfulVehicle {
        count: n as u16,
        next: 0,
    };
    let mut now_ms = rng.random_range(0..1_000_000u64);
    let out = ok(m.start(now_ms));
    v.on_sent(&out, &mut rng, loss);
    let steps = rng.random_range(1..=(n * 6 + 50));
    for _ in 0..steps {
        if m.finished() {
            break;
        }
        // time moves by 0, a little, or past the deadline
        now_ms += match rng.random_range(0..4) {
            0 => 0,
            1 | 2 => rng.random_range(0..=pol.item_timeout_ms),
            _ => rng.random_range(0..=2 * pol.timeout_ms.max(pol.item_timeout_ms)),
        };
        let ev = gen_upload_event(&mut rng, &v, ty, adversity).unwrap_or(Event::Tick);
        let out = ok(m.feed(ev, now_ms));
        v.on_sent(&out, &mut rng, loss);
    }
    // Traffic stops: it must finish within retries + 2 deadline ticks, then stay silent.
    m.finish().unwrap_or_else(|e| panic!("{ctx}: {e}"));
    matches!(m.monitor.outcome, Some(Ok(_)))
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

fn download_case(seed: u64) -> bool {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xD0D0);
    let ty = TYPES[rng.random_range(0..3)];
    let n: u16 = match rng.random_range(0..10) {
        0 => 0,
        1 => rng.random_range(100..=300),
        _ => rng.random_range(1..=30),
    };
    let pol = policy(&mut rng);
    let adversity = [0.05, 0.3, 0.7, 1.0][rng.random_range(0..4)];
    let stored = items(n as usize, ty);
    let ctx = format!("download seed {seed} ({ty}, {n} items, {pol:?}, adversity {adversity})");
    let ok = |r: Result<Vec<Action>, String>| r.unwrap_or_else(|e| panic!("{ctx}: {e}"));
    let mut m = monitor::download(ids(), pol, ty);
    let mut now_ms = rng.random_range(0..1_000_000u64);
    let out = ok(m.start(now_ms));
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
    let steps = rng.random_range(1..=(n as usize * 15 + 60));
    for _ in 0..steps {
        if m.finished() {
            break;
        }
        now_ms += rng.random_range(0..=pol.item_timeout_ms + 10);
        let hdr = if rng.random_bool(adversity) {
            gen_hdr(&mut rng)
        } else {
            Hdr {
                from: VEH,
                to_sys: GCS.0,
            }
        };
        let t = if rng.random_bool(adversity) {
            gen_type(&mut rng, ty)
        } else {
            ty
        };
        let ev = match rng.random_range(0..12) {
            0..=1 => Event::msg(
                hdr.from.0,
                hdr.from.1,
                MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                    count: if rng.random_bool(adversity) {
                        rng.random()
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
                let seq = if rng.random_bool(adversity) {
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
                if rng.random_bool(adversity * 0.2) {
                    it.x += 1; // a bogus variant of the item
                }
                Event::msg(
                    hdr.from.0,
                    hdr.from.1,
                    proto::item_message(&it, hdr.to_sys, GCS.1),
                )
            }
            7 if rng.random_bool(adversity * 0.3) => ack(hdr, t, rng.random_range(0..=15)),
            7 | 8 => unrelated(&mut rng, hdr),
            _ => Event::Tick,
        };
        let out = ok(m.feed(ev, now_ms));
        note(&out, &mut asked);
    }
    m.finish().unwrap_or_else(|e| panic!("{ctx}: {e}"));
    matches!(m.monitor.outcome, Some(Ok(_)))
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
        let n = rng.random_range(5..=120);
        let net = NetConfig {
            loss_up: rng.random_range(0..25),
            loss_down: rng.random_range(0..25),
            duplicate: rng.random_range(0..20),
            reorder: rng.random_range(0..20),
            latency_ms: rng.random_range(0..5),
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
                assert!(
                    monitor::same_item(a, b),
                    "seed {seed}: sent {a:?}, stored {b:?}"
                );
            }
        }
    }
}
