//! Tests of the driver over an in-memory transport to the in-process fake vehicle, on tokio
//! paused time.

use super::*;
use crate::link::fake::{FakeAutopilot, FakeConfig};
use crate::link::outcome::Ack;
use crate::link::proto::tests::sample_mission;
use tokio::sync::{mpsc, Mutex};

/// In-memory transport to an in-process [`FakeAutopilot`] task.
pub(crate) struct ChanTransport {
    to_vehicle: mpsc::UnboundedSender<MavMessage>,
    from_vehicle: Mutex<mpsc::UnboundedReceiver<(u8, u8, MavMessage)>>,
    /// What [`MavTransport::signed_frames_seen`] reports.
    signed: u64,
}

impl MavTransport for ChanTransport {
    async fn send(&self, msg: &MavMessage) -> Result<(), LinkError> {
        self.to_vehicle
            .send(msg.clone())
            .map_err(|_| LinkError::io("vehicle gone"))
    }
    async fn recv(&self) -> Result<(u8, u8, MavMessage), LinkError> {
        self.from_vehicle
            .lock()
            .await
            .recv()
            .await
            .ok_or_else(|| LinkError::io("vehicle gone"))
    }
    fn signed_frames_seen(&self) -> u64 {
        self.signed
    }
}

/// Spawns a fake vehicle task (heartbeat at 1 Hz unless `heartbeat` is false).
pub(crate) fn spawn_vehicle(
    cfg: FakeConfig,
    heartbeat: bool,
) -> (ChanTransport, tokio::sync::oneshot::Receiver<FakeAutopilot>) {
    let (up_tx, mut up_rx) = mpsc::unbounded_channel::<MavMessage>();
    let (down_tx, down_rx) = mpsc::unbounded_channel();
    let (done_tx, done_rx) = tokio::sync::oneshot::channel();
    tokio::spawn(async move {
        let mut v = FakeAutopilot::new(cfg.clone());
        let t0 = Instant::now();
        let mut hb = tokio::time::interval(Duration::from_secs(1));
        let mut tick = tokio::time::interval(Duration::from_millis(10));
        let autopilot = match cfg.autopilot {
            Autopilot::ArduPilot => MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            Autopilot::Px4 => MavAutopilot::MAV_AUTOPILOT_PX4,
            Autopilot::Generic => MavAutopilot::MAV_AUTOPILOT_GENERIC,
        };
        loop {
            let now_ms = t0.elapsed().as_millis() as u64;
            tokio::select! {
                m = up_rx.recv() => match m {
                    Some(m) => for r in v.handle(255, 190, &m, now_ms) {
                        let _ = down_tx.send((cfg.system, cfg.component, r));
                    },
                    None => break,
                },
                _ = hb.tick(), if heartbeat => {
                    let _ = down_tx.send((cfg.system, cfg.component, MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                        custom_mode: 0,
                        mavtype: MavType::MAV_TYPE_QUADROTOR,
                        autopilot,
                        base_mode: MavModeFlag::empty(),
                        system_status: MavState::MAV_STATE_STANDBY,
                        mavlink_version: 3,
                    })));
                }
                _ = tick.tick() => for r in v.tick(now_ms) {
                    let _ = down_tx.send((cfg.system, cfg.component, r));
                },
            }
        }
        let _ = done_tx.send(v);
    });
    (
        ChanTransport {
            to_vehicle: up_tx,
            from_vehicle: Mutex::new(down_rx),
            signed: 0,
        },
        done_rx,
    )
}

/// A link to a fake vehicle with `fc` (heartbeating), and ArduPilot items of an n-item
/// sample mission.
async fn connected(
    fc: FakeConfig,
    n: usize,
) -> (
    Link<ChanTransport>,
    Vec<ItemInt>,
    tokio::sync::oneshot::Receiver<FakeAutopilot>,
) {
    let ap = fc.autopilot;
    let (t, done) = spawn_vehicle(fc, true);
    let link = Link::over(t, &LinkConfig::new("mem")).await.unwrap();
    (
        link,
        proto::mission_items(&sample_mission(n), ap).unwrap(),
        done,
    )
}

/// A verified upload of the mission `items` that must succeed.
async fn verified_mission(link: &Link<ChanTransport>, items: &[ItemInt]) -> UploadReport {
    let r = link
        .upload_verified(MissionType::Mission, items, true, &mut |_, _| {})
        .await
        .unwrap();
    assert!(r.verified);
    r
}

#[tokio::test(start_paused = true)]
async fn upload_and_verify_over_driver_ardupilot() {
    let (t, _done) = spawn_vehicle(FakeConfig::new(Autopilot::ArduPilot), true);
    let link = Link::over(t, &LinkConfig::new("mem")).await.unwrap();
    assert_eq!(link.vehicle().autopilot, Autopilot::ArduPilot);
    let m = sample_mission(30);
    let items = proto::mission_items(&m, Autopilot::ArduPilot).unwrap();
    let mut last = (0, 0);
    let ok = link
        .upload_verified(MissionType::Mission, &items, true, &mut |d, t| {
            last = (d, t)
        })
        .await
        .unwrap();
    assert!(ok.verified);
    assert_eq!(ok.ack, Ack::Accepted);
    assert_eq!(last, (31, 31));
    let fence = proto::fence_items(&m, Autopilot::ArduPilot).unwrap();
    link.clear(MissionType::Fence, 100).await.unwrap();
    assert!(
        link.upload_verified(MissionType::Fence, &fence, true, &mut |_, _| {})
            .await
            .unwrap()
            .verified
    );
}

#[tokio::test(start_paused = true)]
async fn huge_timeouts_do_not_overflow_the_clock() {
    // Fuzz finding (docs/FUZZING.md): `clock0 + Duration::from_millis(u64::MAX)` panicked
    // (also in release builds) for --heartbeat-timeout-ms / --timeout-ms near u64::MAX.
    let (t, _done) = spawn_vehicle(FakeConfig::new(Autopilot::Px4), true);
    let mut cfg = LinkConfig::new("mem");
    cfg.heartbeat_timeout_ms = u64::MAX;
    cfg.policy = RetryPolicy {
        timeout_ms: u64::MAX,
        item_timeout_ms: u64::MAX - 1,
        retries: 5,
        no_space_retry_ms: u64::MAX,
    };
    let link = Link::over(t, &cfg).await.unwrap();
    let items = proto::mission_items(&sample_mission(3), Autopilot::Px4).unwrap();
    assert!(
        link.upload_verified(MissionType::Mission, &items, true, &mut |_, _| {})
            .await
            .unwrap()
            .verified
    );
    let far = instant_after(Instant::now(), u64::MAX);
    assert!(far > Instant::now() + Duration::from_secs(86_400 * 365));
}

#[tokio::test(start_paused = true)]
async fn no_heartbeat_is_reported_after_the_timeout() {
    let (t, _done) = spawn_vehicle(FakeConfig::new(Autopilot::Px4), false);
    let mut cfg = LinkConfig::new("mem");
    cfg.heartbeat_timeout_ms = 3000;
    let t0 = Instant::now();
    let e = Link::over(t, &cfg).await.err().unwrap();
    assert_eq!(e.exit_code(), 10);
    assert_eq!(t0.elapsed(), Duration::from_millis(3000));
}

#[tokio::test(start_paused = true)]
async fn silent_vehicle_times_out_within_the_bound() {
    let mut fc = FakeConfig::new(Autopilot::Px4);
    fc.silent = true;
    let (t, _done) = spawn_vehicle(fc, true);
    let link = Link::over(t, &LinkConfig::new("mem")).await.unwrap();
    let items = proto::mission_items(&sample_mission(5), Autopilot::Px4).unwrap();
    let t0 = Instant::now();
    let e = link
        .upload(MissionType::Mission, &items, &mut |_, _| {})
        .await
        .unwrap_err();
    assert_eq!(e.exit_code(), 11, "{e}");
    // (retries + 1) * timeout_ms
    assert_eq!(t0.elapsed(), Duration::from_millis(6 * 1500));
}

#[tokio::test(start_paused = true)]
async fn a_lost_final_ack_is_settled_by_the_read_back() {
    // ArduPilot answers our re-sent last item with MAV_MISSION_ERROR (GCS_Common.cpp):
    // not a refusal; the read-back shows the vehicle holds the mission.
    let mut fc = FakeConfig::new(Autopilot::ArduPilot);
    fc.lose_final_acks = 1;
    let (link, items, _done) = connected(fc.clone(), 8).await;
    let r = verified_mission(&link, &items).await;
    assert_eq!(
        r.ack,
        Ack::Unconfirmed {
            result: "ERROR".into()
        }
    );
    // Without verification it is "probably stored, not verified", exit 17.
    let (t, _done) = spawn_vehicle(fc, true);
    let link = Link::over(t, &LinkConfig::new("mem")).await.unwrap();
    let e = link
        .upload_verified(MissionType::Mission, &items, false, &mut |_, _| {})
        .await
        .unwrap_err();
    assert_eq!(e.exit_code(), 17, "{e}");
}

#[tokio::test(start_paused = true)]
async fn a_failed_read_back_after_accepted_is_its_own_exit_code() {
    let mut fc = FakeConfig::new(Autopilot::ArduPilot);
    fc.silent_after_accept = true;
    let (link, items, _done) = connected(fc, 8).await;
    let e = link
        .upload_verified(MissionType::Mission, &items, true, &mut |_, _| {})
        .await
        .unwrap_err();
    assert_eq!(e.exit_code(), 16, "{e}");
    assert!(
        e.to_string()
            .contains("on the vehicle, ACCEPTED, but unverified"),
        "{e}"
    );
}

#[tokio::test(start_paused = true)]
async fn a_timeout_while_the_vehicle_signs_suggests_the_signing_key() {
    let mut fc = FakeConfig::new(Autopilot::ArduPilot);
    fc.silent = true; // the vehicle drops our unsigned messages
    let (mut t, _done) = spawn_vehicle(fc, true);
    t.signed = 12;
    let link = Link::over(t, &LinkConfig::new("mem")).await.unwrap();
    let items = proto::mission_items(&sample_mission(3), Autopilot::ArduPilot).unwrap();
    let e = link
        .upload(MissionType::Mission, &items, &mut |_, _| {})
        .await
        .unwrap_err();
    assert_eq!(e.exit_code(), 11);
    let text = e.to_string();
    assert!(
        text.starts_with("timeout: first MISSION_REQUEST after MISSION_COUNT(4)")
            && text.ends_with(
                "the vehicle signs its messages (12 signed frames received) and ours are \
                 unsigned: it probably requires --signing-key"
            ),
        "{text}"
    );
}

#[tokio::test(start_paused = true)]
async fn no_space_right_after_boot_is_retried() {
    // ArduCopter SITL answered NO_SPACE within ~1 s of boot, accepted 2 s later (issue 11).
    let mut fc = FakeConfig::new(Autopilot::ArduPilot);
    fc.boot_no_space_until_ms = 2000;
    let (link, items, _done) = connected(fc.clone(), 8).await;
    verified_mission(&link, &items).await;
    // Still NO_SPACE after the 3 s window: a refusal, exit 12, saying how long it tried.
    fc.boot_no_space_until_ms = 60_000;
    let (t, _done) = spawn_vehicle(fc, true);
    let link = Link::over(t, &LinkConfig::new("mem")).await.unwrap();
    let e = link
        .upload(MissionType::Mission, &items, &mut |_, _| {})
        .await
        .unwrap_err();
    assert_eq!(e.exit_code(), 12);
    assert!(e.to_string().contains("NO_SPACE, still after 3.0 s"), "{e}");
}

#[tokio::test(start_paused = true)]
async fn target_system_filter_waits_for_the_right_vehicle() {
    let mut fc = FakeConfig::new(Autopilot::Px4);
    fc.system = 7;
    let (t, _done) = spawn_vehicle(fc, true);
    let mut cfg = LinkConfig::new("mem");
    cfg.target_system = Some(3);
    cfg.heartbeat_timeout_ms = 2500;
    assert_eq!(Link::over(t, &cfg).await.err().unwrap().exit_code(), 10);
}

#[test]
fn signing_key_hex_and_passphrase() {
    let hex = "00112233445566778899aabbccddeeff00112233445566778899AABBCCDDEEFF\n";
    let k = signing_key_from_text(hex).unwrap();
    assert_eq!(k[1], 0x11);
    assert_eq!(k[31], 0xff);
    // hashlib.sha256(b"riskroute").hexdigest()
    let p = signing_key_from_text("riskroute\n").unwrap();
    let want = Sha256::digest(b"riskroute");
    assert_eq!(&p[..], &want[..]);
    assert!(signing_key_from_text("  \n").is_err());
}

/// CRC-16/MCRF4XX (MAVLink's X.25) over `bytes` then the message's CRC_EXTRA.
fn mav_crc(bytes: &[u8], extra: u8) -> u16 {
    let mut crc: u16 = 0xFFFF;
    for &b in bytes.iter().chain(std::iter::once(&extra)) {
        let mut t = b ^ (crc & 0xFF) as u8;
        t ^= t << 4;
        crc = (crc >> 8) ^ ((t as u16) << 8) ^ ((t as u16) << 3) ^ ((t as u16) >> 4);
    }
    crc
}

#[tokio::test]
async fn tcp_frame_with_unparsable_payload_is_skipped() {
    // Regression (chaos soak review): over TCP the crate returns a parse error for a
    // CRC-valid frame with an unknown enum value, which ended the transfer with exit 15.
    use mavlink::dialects::common::{MavMissionResult, MavMissionType, MISSION_ACK_DATA};
    use mavlink::Message;
    use tokio::io::AsyncWriteExt;
    let hdr = MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: 0,
    };
    let ack = MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: 255,
        target_component: 190,
        mavtype: MavMissionResult::MAV_MISSION_ERROR,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    });
    let mut bad = Vec::new();
    mavlink::write_v2_msg(&mut bad, hdr, &ack).unwrap();
    bad[12] = 200; // MISSION_ACK.type: no such MAV_MISSION_RESULT
    let end = bad.len() - 2;
    let crc = mav_crc(&bad[1..end], MavMessage::extra_crc(47));
    bad[end..].copy_from_slice(&crc.to_le_bytes());
    let mut good = Vec::new();
    mavlink::write_v2_msg(&mut good, hdr, &gcs_heartbeat()).unwrap();
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let port = listener.local_addr().unwrap().port();
    let server = tokio::spawn(async move {
        let (mut s, _) = listener.accept().await.unwrap();
        s.write_all(&bad).await.unwrap();
        s.write_all(&good).await.unwrap();
        tokio::time::sleep(Duration::from_secs(5)).await;
    });
    let c = MavConn::open(&format!("tcpout:127.0.0.1:{port}"), 255, 190, None)
        .await
        .unwrap();
    let got = tokio::time::timeout(Duration::from_secs(5), c.recv())
        .await
        .expect("no message within 5 s");
    server.abort();
    assert!(
        matches!(got, Ok((1, 1, MavMessage::HEARTBEAT(_)))),
        "{got:?}"
    );
}

/// A udpin [`Conn`] on a free loopback port, and a socket to send raw datagrams to it.
async fn udpin_pair() -> (Conn, std::net::UdpSocket, u16) {
    let c = Conn::open("udpin:127.0.0.1:0", 255, 190, None)
        .await
        .unwrap();
    let Conn::Udp(u) = &c else {
        panic!("udpin must use the datagram transport")
    };
    let port = u.local_addr().unwrap().port();
    (c, std::net::UdpSocket::bind("127.0.0.1:0").unwrap(), port)
}

fn frame_from(sys: u8, msg: &MavMessage) -> Vec<u8> {
    let hdr = MavHeader {
        system_id: sys as u32,
        component_id: 1,
        sequence: 0,
    };
    let mut v = Vec::new();
    mavlink::write_v2_msg(&mut v, hdr, msg).unwrap();
    v
}

async fn recv_within(c: &Conn, ms: u64) -> Option<(u8, u8, MavMessage)> {
    tokio::time::timeout(Duration::from_millis(ms), c.recv())
        .await
        .ok()
        .map(|r| r.unwrap())
}

/// Regression (chaos soak): the mavlink 0.21 crate decodes UDP as a byte stream, so a
/// datagram ending in what looks like the start of a long frame (0xFD, length 255) held back
/// every following datagram until ~280 bytes had arrived, stalling a quiet link for several
/// re-request periods (1 % exit-11 timeouts in the soak). [`UdpConn`] parses each datagram
/// on its own.
#[tokio::test]
async fn udp_garbage_tail_does_not_hold_back_the_next_datagram() {
    let (c, tx, port) = udpin_pair().await;
    tx.send_to(&[0x11, 0x22, 0xFD, 0xFF, 0x00], ("127.0.0.1", port))
        .unwrap();
    tx.send_to(&frame_from(1, &gcs_heartbeat()), ("127.0.0.1", port))
        .unwrap();
    let got = recv_within(&c, 500).await;
    assert!(
        matches!(got, Some((1, 1, MavMessage::HEARTBEAT(_)))),
        "the heartbeat after a garbage datagram was held back: {got:?}"
    );
}

#[tokio::test]
async fn udp_several_frames_in_one_datagram_are_all_delivered() {
    let (c, tx, port) = udpin_pair().await;
    let dgram = [1u8, 2, 3]
        .iter()
        .flat_map(|&s| frame_from(s, &gcs_heartbeat()))
        .collect::<Vec<_>>();
    tx.send_to(&dgram, ("127.0.0.1", port)).unwrap();
    for want in [1u8, 2, 3] {
        let got = recv_within(&c, 500).await;
        assert!(
            matches!(got, Some((s, 1, MavMessage::HEARTBEAT(_))) if s == want),
            "{got:?}"
        );
    }
    // and the peer was learnt from that datagram: replies reach the sender
    c.send(&gcs_heartbeat()).await.unwrap();
    let mut buf = [0u8; 300];
    tx.set_read_timeout(Some(std::time::Duration::from_secs(2)))
        .unwrap();
    let (n, _) = tx.recv_from(&mut buf).unwrap();
    let got = crate::link::udp::parse_datagram(&buf[..n], None);
    assert!(matches!(&got[..], [(h, MavMessage::HEARTBEAT(_))] if h.system_id == 255));
}

#[tokio::test]
async fn udp_corrupted_frame_then_a_good_one() {
    let (c, tx, port) = udpin_pair().await;
    let mut bad = frame_from(1, &gcs_heartbeat());
    bad[12] ^= 0x01; // payload bit: the CRC fails
    let good = frame_from(2, &gcs_heartbeat());
    // in one datagram, and in two
    tx.send_to(&[bad.clone(), good.clone()].concat(), ("127.0.0.1", port))
        .unwrap();
    tx.send_to(&bad, ("127.0.0.1", port)).unwrap();
    tx.send_to(&good, ("127.0.0.1", port)).unwrap();
    for _ in 0..2 {
        let got = recv_within(&c, 500).await;
        assert!(
            matches!(got, Some((2, 1, MavMessage::HEARTBEAT(_)))),
            "{got:?}"
        );
    }
    assert!(recv_within(&c, 100).await.is_none());
}

#[tokio::test]
async fn udp_loopback_send_before_peer_is_an_error() {
    // udpin with no peer yet: nowhere to send to; we must report it.
    let c = Conn::open("udpin:127.0.0.1:0", 255, 190, None)
        .await
        .unwrap();
    let e = c.send(&gcs_heartbeat()).await.unwrap_err();
    assert_eq!(e.exit_code(), 15);
}
