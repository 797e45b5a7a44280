//! MAVLink over UDP, one datagram at a time.
//!
//! The `mavlink` 0.21 crate reads UDP through its stream decoder: a datagram that ends in what
//! looks like the start of a long frame (e.g. `0xFD 0xFF …`) makes it wait for the rest, so the
//! *following* datagrams are held back until ~280 bytes have arrived (found by the chaos soak:
//! exit-11 timeouts on a quiet link). Here every datagram is parsed on its own:
//!
//! - every MAVLink 2 frame in it is delivered, in order (several frames per datagram are fine);
//! - garbage, CRC-failing candidates and a trailing partial frame are dropped with that
//!   datagram and never affect the next one. A candidate that fails (bad CRC, or longer than
//!   what is left of the datagram) is retried from its second byte, like the crate's own
//!   decoder does with bad candidates, so a good frame after garbage that looks like a frame
//!   header is still found;
//! - the CRC check, signature check and message decoding are the crate's
//!   ([`MavlinkReader`] over the candidate's bytes, [`SigningData::verify_signature`],
//!   [`Message::parse`]); a CRC-valid frame this dialect cannot decode is skipped;
//! - only MAVLink 2 frames are accepted (as before: the connection was set to V2), and only with
//!   the standard incompatibility flags (signed or not): the crate's non-standard 32-bit system
//!   id frames are dropped, since their system id does not fit MAVLink's u8.
//!
//! Addresses as the crate's: `udpin:HOST:PORT` binds there and replies to the source of the
//! first datagram that held a valid frame (the crate followed the latest datagram, so any
//! other sender could divert our replies); sending before that is an error (exit 15);
//! `udpout:HOST:PORT` binds an ephemeral port and sends to HOST:PORT; `udpbcast:HOST:PORT` is
//! `udpout` with SO_BROADCAST. Datagrams from any source are received.

use super::error::LinkError;
use mavlink::dialects::common::MavMessage;
use mavlink::{
    MAVLinkMessageRaw, MavHeader, MavlinkReader, MavlinkVersion, Message, SigningConfig,
    SigningData,
};
use std::collections::VecDeque;
use std::net::{SocketAddr, ToSocketAddrs};
use std::sync::atomic::{AtomicU64, AtomicU8, Ordering};
use std::sync::Mutex;
use tokio::net::UdpSocket;

const STX_V2: u8 = 0xFD;
const IFLAG_SIGNED: u8 = 0x01;
/// STX + 9 header bytes.
const HEADER_LEN: usize = 10;
const CHECKSUM_LEN: usize = 2;
const SIGNATURE_LEN: usize = 13;

/// The length of the MAVLink 2 frame whose header starts `b` (at `b[0] == 0xFD`), if the header
/// is complete, has only standard flags, and the whole frame fits in `b`.
fn frame_len(b: &[u8]) -> Option<usize> {
    if b.len() < 3 || b[0] != STX_V2 || b[2] & !IFLAG_SIGNED != 0 {
        return None;
    }
    let signed = if b[2] & IFLAG_SIGNED != 0 {
        SIGNATURE_LEN
    } else {
        0
    };
    let len = HEADER_LEN + b[1] as usize + CHECKSUM_LEN + signed;
    (len <= b.len()).then_some(len)
}

#[allow(clippy::large_enum_variant)] // short-lived, moved once
enum Candidate {
    /// A frame of the dialect, correctly signed if signing is on.
    Good(MavHeader, MavMessage),
    /// A CRC-valid frame to skip whole (unknown content, or bad / missing signature).
    Skip,
    /// Not a frame here.
    Bad,
}

/// Checks the frame that is exactly `bytes` (from [`frame_len`]).
fn check_frame(bytes: &[u8], signing: Option<&SigningData>) -> Candidate {
    let mut r = MavlinkReader::with_capacity(bytes.len(), bytes);
    let raw = match r.read_raw_message::<MavMessage>(MavlinkVersion::V2) {
        Ok(MAVLinkMessageRaw::V2(raw)) => raw,
        _ => return Candidate::Bad,
    };
    // The reader scans forward past a bad candidate; only a frame of exactly this length
    // starts at byte 0 (any frame found later in `bytes` is shorter).
    if raw.raw_bytes().len() != bytes.len() {
        return Candidate::Bad;
    }
    if let Some(sd) = signing {
        if !sd.verify_signature(&raw) {
            return Candidate::Skip;
        }
    }
    let Ok(system_id) = u8::try_from(raw.system_id()) else {
        return Candidate::Skip;
    };
    match MavMessage::parse(MavlinkVersion::V2, raw.message_id(), raw.payload()) {
        Ok(m) => Candidate::Good(
            MavHeader {
                system_id: system_id as u32,
                component_id: raw.component_id(),
                sequence: raw.sequence(),
            },
            m,
        ),
        Err(_) => Candidate::Skip,
    }
}

/// Every frame in one datagram, in order (see the module doc). With `signing`, only correctly
/// signed frames (unsigned ones only if the config allows them).
pub fn parse_datagram(buf: &[u8], signing: Option<&SigningData>) -> Vec<(MavHeader, MavMessage)> {
    parse_frames(buf, signing)
        .into_iter()
        .map(|f| (f.header, f.message))
        .collect()
}

/// One frame of a datagram.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Its header.
    pub header: MavHeader,
    /// Its message.
    pub message: MavMessage,
    /// Whether it carried a signature (checked against our key if we sign).
    pub signed: bool,
}

/// [`parse_datagram`], telling which frames were signed.
pub fn parse_frames(buf: &[u8], signing: Option<&SigningData>) -> Vec<Frame> {
    let mut out = Vec::new();
    let mut i = 0;
    while let Some(k) = buf[i..].iter().position(|&b| b == STX_V2) {
        i += k;
        let step = match frame_len(&buf[i..]) {
            Some(len) => match check_frame(&buf[i..i + len], signing) {
                Candidate::Good(header, message) => {
                    out.push(Frame {
                        header,
                        message,
                        signed: buf[i + 2] & IFLAG_SIGNED != 0,
                    });
                    len
                }
                Candidate::Skip => len,
                Candidate::Bad => 1,
            },
            None => 1,
        };
        i += step;
    }
    out
}

/// Which end of the link we are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// Bound to the given address; the peer is learnt from the first datagram.
    In,
    /// Ephemeral port; the peer is the given address.
    Out,
}

/// A MAVLink 2 UDP connection that parses each datagram on its own.
pub struct UdpConn {
    socket: UdpSocket,
    mode: Mode,
    peer: Mutex<Option<SocketAddr>>,
    signing: Option<SigningData>,
    header: MavHeader,
    sequence: AtomicU8,
    /// Frames of the last datagram not handed out yet.
    pending: Mutex<VecDeque<(u8, u8, MavMessage)>>,
    /// Signed frames received while we do not sign.
    signed_seen: AtomicU64,
}

fn resolve(addr: &str) -> Result<SocketAddr, LinkError> {
    addr.to_socket_addrs()
        .map_err(|e| LinkError::io_from(format!("address {addr}"), e))?
        .next()
        .ok_or_else(|| LinkError::io(format!("address {addr}: no such host")))
}

impl UdpConn {
    /// Whether `address` is one this transport opens (`udpin:`, `udpout:`, `udpbcast:`).
    pub fn handles(address: &str) -> bool {
        ["udpin:", "udpout:", "udpbcast:"]
            .iter()
            .any(|p| address.starts_with(p))
    }

    /// Opens `address` (see the module doc); signs everything it sends and accepts only
    /// correctly signed frames if `key` is given.
    pub async fn open(
        address: &str,
        gcs_system: u8,
        gcs_component: u8,
        key: Option<[u8; 32]>,
    ) -> Result<Self, LinkError> {
        let (proto, rest) = address
            .split_once(':')
            .ok_or_else(|| LinkError::io(format!("connect {address}: no protocol")))?;
        let io = |e: std::io::Error| LinkError::io_from(format!("connect {address}"), e);
        let (socket, mode, peer) = match proto {
            "udpin" => {
                let at = resolve(rest)?;
                (UdpSocket::bind(at).await.map_err(io)?, Mode::In, None)
            }
            "udpout" | "udpbcast" => {
                let to = resolve(rest)?;
                let any: SocketAddr = if to.is_ipv6() {
                    "[::]:0".parse().expect("literal")
                } else {
                    "0.0.0.0:0".parse().expect("literal")
                };
                let s = UdpSocket::bind(any).await.map_err(io)?;
                if proto == "udpbcast" {
                    s.set_broadcast(true).map_err(io)?;
                }
                (s, Mode::Out, Some(to))
            }
            _ => {
                return Err(LinkError::io(format!(
                    "connect {address}: not a UDP address"
                )))
            }
        };
        Ok(UdpConn {
            socket,
            mode,
            peer: Mutex::new(peer),
            signing: key.map(|k| SigningData::from_config(SigningConfig::new(k, 0, true, false))),
            header: MavHeader {
                system_id: gcs_system as u32,
                component_id: gcs_component,
                sequence: 0,
            },
            sequence: AtomicU8::new(0),
            pending: Mutex::new(VecDeque::new()),
            signed_seen: AtomicU64::new(0),
        })
    }

    /// How many signed frames arrived while we do not sign (a vehicle that signs probably
    /// drops our unsigned messages).
    pub fn signed_frames_seen(&self) -> u64 {
        self.signed_seen.load(Ordering::Relaxed)
    }

    /// The local address (for tests: the port a `udpin:…:0` bound).
    pub fn local_addr(&self) -> Result<SocketAddr, LinkError> {
        self.socket
            .local_addr()
            .map_err(|e| LinkError::io_from("local address", e))
    }

    fn peer(&self) -> Option<SocketAddr> {
        *self.peer.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Sends one message in one datagram.
    pub async fn send(&self, msg: &MavMessage) -> Result<(), LinkError> {
        let Some(to) = self.peer() else {
            return Err(LinkError::io(
                "send before any datagram arrived (udpin does not know the peer yet)",
            ));
        };
        let header = MavHeader {
            sequence: self.sequence.fetch_add(1, Ordering::Relaxed),
            ..self.header
        };
        let mut buf = Vec::with_capacity(mavlink::consts::MAX_FRAME_SIZE);
        mavlink::write_v2_msg_signed(&mut buf, header, msg, self.signing.as_ref())
            .map_err(|e| LinkError::io_from(format!("encode {}", msg.message_name()), e))?;
        let n = self
            .socket
            .send_to(&buf, to)
            .await
            .map_err(|e| LinkError::io_from(format!("send to {to}"), e))?;
        if n != buf.len() {
            return Err(LinkError::io(format!(
                "sent {n} of {} bytes to {to}",
                buf.len()
            )));
        }
        Ok(())
    }

    /// The next frame, waiting for datagrams as needed; never returns on a silent link (the
    /// driver bounds every wait). Cancel-safe: a datagram's frames are queued before the first
    /// is returned, without an await in between.
    pub async fn recv(&self) -> Result<(u8, u8, MavMessage), LinkError> {
        let mut buf = Vec::new();
        loop {
            if let Some(x) = self
                .pending
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .pop_front()
            {
                return Ok(x);
            }
            buf.resize(65_536, 0);
            let (n, from) = self
                .socket
                .recv_from(&mut buf)
                .await
                .map_err(|e| LinkError::io_from("receive", e))?;
            let frames = parse_frames(&buf[..n], self.signing.as_ref());
            if frames.is_empty() {
                continue;
            }
            if self.signing.is_none() {
                let signed = frames.iter().filter(|f| f.signed).count() as u64;
                self.signed_seen.fetch_add(signed, Ordering::Relaxed);
            }
            if self.mode == Mode::In {
                let mut peer = self.peer.lock().unwrap_or_else(|p| p.into_inner());
                peer.get_or_insert(from);
            }
            let mut q = self.pending.lock().unwrap_or_else(|p| p.into_inner());
            q.extend(
                frames
                    .into_iter()
                    .map(|f| (f.header.system_id as u8, f.header.component_id, f.message)),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::MavMissionType;
    use mavlink::dialects::common::{
        MavAutopilot, MavModeFlag, MavState, MavType, HEARTBEAT_DATA, MISSION_COUNT_DATA,
    };

    fn hb() -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_STANDBY,
            mavlink_version: 3,
        })
    }

    fn count(n: u16) -> MavMessage {
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: n,
            target_system: 255,
            target_component: 190,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        })
    }

    fn frame(sys: u8, msg: &MavMessage) -> Vec<u8> {
        let mut v = Vec::new();
        let h = MavHeader {
            system_id: sys as u32,
            component_id: 1,
            sequence: 7,
        };
        mavlink::write_v2_msg(&mut v, h, msg).unwrap();
        v
    }

    fn ids(frames: &[(MavHeader, MavMessage)]) -> Vec<(u32, u32)> {
        frames
            .iter()
            .map(|(h, m)| (h.system_id, m.message_id()))
            .collect()
    }

    #[test]
    fn datagram_frames_garbage_and_partial_tails() {
        let (a, b) = (frame(1, &hb()), frame(2, &count(3)));
        // several frames in one datagram, all delivered in order
        let both = [a.clone(), b.clone(), a.clone()].concat();
        assert_eq!(ids(&parse_datagram(&both, None)), [(1, 0), (2, 44), (1, 0)]);
        // garbage (including a fake long header) before, between and after
        let g = [
            vec![0x11, 0x22, 0xFD, 0xFF, 0x00],
            a.clone(),
            vec![0xFD, 0x30, 0x00, 0x00],
            b.clone(),
            vec![0x11, 0x22, 0xFD, 0xFF, 0x00],
        ]
        .concat();
        assert_eq!(ids(&parse_datagram(&g, None)), [(1, 0), (2, 44)]);
        // a corrupted frame (payload bit flipped: CRC fails) then a good one
        let mut bad = a.clone();
        bad[12] ^= 0x10;
        assert_eq!(
            ids(&parse_datagram(&[bad, b.clone()].concat(), None)),
            [(2, 44)]
        );
        // a truncated frame alone is nothing; with its length byte corrupted too
        assert!(parse_datagram(&a[..a.len() - 1], None).is_empty());
        let mut long = a.clone();
        long[1] = 0xFF;
        assert_eq!(ids(&parse_datagram(&[long, b].concat(), None)), [(2, 44)]);
        // MAVLink 1 frames and the crate's 32-bit system id frames are not taken
        let mut v1 = Vec::new();
        mavlink::write_v1_msg(&mut v1, MavHeader::default(), &hb()).unwrap();
        assert!(parse_datagram(&v1, None).is_empty());
        let mut sys32 = a.clone();
        sys32[2] = 0x02;
        assert!(parse_datagram(&sys32, None).is_empty());
        assert!(parse_datagram(&[], None).is_empty());
        assert!(parse_datagram(&[0xFD; 600], None).is_empty());
    }

    #[test]
    fn signed_datagrams_need_the_key() {
        let key = [7u8; 32];
        let sd = SigningData::from_config(SigningConfig::new(key, 0, true, false));
        let mut signed = Vec::new();
        let h = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 0,
        };
        mavlink::write_v2_msg_signed(&mut signed, h, &hb(), Some(&sd)).unwrap();
        let rx = SigningData::from_config(SigningConfig::new(key, 0, true, false));
        let unsigned = frame(1, &count(1));
        let got = parse_datagram(&[unsigned.clone(), signed.clone()].concat(), Some(&rx));
        assert_eq!(ids(&got), [(1, 0)]);
        // replayed: same timestamp again
        assert!(parse_datagram(&signed, Some(&rx)).is_empty());
        let wrong = SigningData::from_config(SigningConfig::new([8u8; 32], 0, true, false));
        assert!(parse_datagram(&signed, Some(&wrong)).is_empty());
        // without signing, signed frames are accepted (like the crate without a config)
        assert_eq!(ids(&parse_datagram(&signed, None)), [(1, 0)]);
    }
}
