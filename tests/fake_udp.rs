//! The library's [`FakeAutopilot`] on a loopback UDP port, for tests that run the binary's
//! `upload` / `download` against it (`udpout:127.0.0.1:PORT`). A thread answers each datagram,
//! runs the fake's timers every 5 ms and heartbeats at 1 Hz once it knows the GCS; it stops
//! when the [`UdpVehicle`] is dropped.

use mavlink::dialects::common::{
    MavAutopilot, MavMessage, MavModeFlag, MavState, MavType, HEARTBEAT_DATA,
};
use mavlink::{MavHeader, SigningConfig, SigningData};
use riskroute::link::fake::{FakeAutopilot, FakeConfig};
use riskroute::link::udp::parse_datagram;
use riskroute::link::Autopilot;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A running fake vehicle.
pub struct UdpVehicle {
    pub port: u16,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    vehicle: Arc<Mutex<FakeAutopilot>>,
}

impl UdpVehicle {
    /// Starts a vehicle with `cfg` on a free loopback port.
    pub fn start(cfg: FakeConfig) -> UdpVehicle {
        UdpVehicle::start_signing(cfg, None)
    }

    /// [`UdpVehicle::start`], signing every message it sends with `key` (MAVLink 2 signing,
    /// link id 0). It still reads unsigned messages; use `cfg.silent` for a vehicle that
    /// ignores them.
    pub fn start_signing(cfg: FakeConfig, key: Option<[u8; 32]>) -> UdpVehicle {
        let sock = UdpSocket::bind("127.0.0.1:0").expect("bind");
        sock.set_read_timeout(Some(Duration::from_millis(5)))
            .expect("timeout");
        let port = sock.local_addr().expect("addr").port();
        let stop = Arc::new(AtomicBool::new(false));
        let vehicle = Arc::new(Mutex::new(FakeAutopilot::new(cfg.clone())));
        let (stop2, vehicle2) = (stop.clone(), vehicle.clone());
        let thread = std::thread::spawn(move || serve(sock, cfg, key, stop2, vehicle2));
        UdpVehicle {
            port,
            stop,
            thread: Some(thread),
            vehicle,
        }
    }

    /// `udpout:` address of the vehicle.
    pub fn addr(&self) -> String {
        format!("udpout:127.0.0.1:{}", self.port)
    }

    /// The vehicle's state (what it stored, accepted uploads).
    pub fn with<T>(&self, f: impl FnOnce(&FakeAutopilot) -> T) -> T {
        f(&self.vehicle.lock().unwrap())
    }
}

impl Drop for UdpVehicle {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn heartbeat(ap: Autopilot) -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_QUADROTOR,
        autopilot: match ap {
            Autopilot::ArduPilot => MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            Autopilot::Px4 => MavAutopilot::MAV_AUTOPILOT_PX4,
            Autopilot::Generic => MavAutopilot::MAV_AUTOPILOT_GENERIC,
        },
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_STANDBY,
        mavlink_version: 3,
    })
}

fn serve(
    sock: UdpSocket,
    cfg: FakeConfig,
    key: Option<[u8; 32]>,
    stop: Arc<AtomicBool>,
    vehicle: Arc<Mutex<FakeAutopilot>>,
) {
    let t0 = Instant::now();
    let mut peer: Option<SocketAddr> = None;
    let mut seq = 0u8;
    let mut next_hb = Duration::ZERO;
    let mut buf = vec![0u8; 65_536];
    let signing = key.map(|k| SigningData::from_config(SigningConfig::new(k, 0, true, false)));
    let mut send = |peer: SocketAddr, msg: &MavMessage| {
        let hdr = MavHeader {
            system_id: cfg.system as u32,
            component_id: cfg.component,
            sequence: seq,
        };
        seq = seq.wrapping_add(1);
        let mut out = Vec::new();
        if mavlink::write_v2_msg_signed(&mut out, hdr, msg, signing.as_ref()).is_ok() {
            let _ = sock.send_to(&out, peer);
        }
    };
    while !stop.load(Ordering::SeqCst) {
        let mut replies = Vec::new();
        if let Ok((n, from)) = sock.recv_from(&mut buf) {
            let frames = parse_datagram(&buf[..n], None);
            if !frames.is_empty() && peer.is_none() {
                peer = Some(from);
                next_hb = t0.elapsed();
            }
            let now_ms = t0.elapsed().as_millis() as u64;
            let mut v = vehicle.lock().unwrap();
            for (h, m) in frames {
                replies.extend(v.handle(h.system_id as u8, h.component_id, &m, now_ms));
            }
        }
        let now_ms = t0.elapsed().as_millis() as u64;
        replies.extend(vehicle.lock().unwrap().tick(now_ms));
        if let Some(p) = peer {
            if t0.elapsed() >= next_hb {
                next_hb = t0.elapsed() + Duration::from_secs(1);
                send(p, &heartbeat(cfg.autopilot));
            }
            for r in &replies {
                send(p, r);
            }
        }
    }
}
