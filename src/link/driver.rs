//! Tokio and sockets live here and in [`udp`](super::udp): connects (MAVLink 2), waits for the
//! vehicle's HEARTBEAT, sends ours (MAV_TYPE_GCS) at 1 Hz, optionally signs, and runs the
//! [`transfer`](super::transfer) state machines.
//!
//! Transports ([`Conn`]): UDP (`udpin:`, `udpout:`, `udpbcast:`) is our own
//! datagram-at-a-time [`UdpConn`], because the `mavlink` 0.21 crate decodes UDP as a byte stream
//! and a datagram ending in a partial frame held back the following ones; TCP and serial use
//! the crate's connection ([`MavConn`]).
//!
//! Every receive may wait forever (the crate's UDP `recv()` retries every error, ours waits for
//! the next datagram), so every wait is bounded by `tokio::time::timeout_at`. On `udpin` the
//! peer is unknown until a datagram arrives: a send then fails (exit 15; the crate returned
//! `Ok(0)` and sent nothing, which [`MavConn`] also reports as an error), so we wait for a
//! HEARTBEAT first; the heartbeat task alone tolerates it, because with `udpout` our heartbeat
//! is what tells the vehicle where we are.

use super::error::LinkError;
use super::outcome::{self, Ack, UploadReport};
use super::proto::{self, Autopilot, ItemInt, MissionType};
use super::storage;
use super::transfer::{
    Action, Clear, Download, Event, Ids, Outcome, RetryPolicy, Transfer, Upload,
};
pub use super::udp::UdpConn;
use mavlink::dialects::common::{
    MavAutopilot, MavMessage, MavModeFlag, MavState, MavType, HEARTBEAT_DATA,
};
use mavlink::{AsyncMavConnection, MavHeader};
use sha2::{Digest, Sha256};
use std::future::Future;
use std::path::Path;
use std::sync::Arc;
use tokio::time::{Duration, Instant};

/// Connection settings.
#[derive(Debug, Clone)]
pub struct LinkConfig {
    /// mavlink address: `udpin:HOST:PORT`, `udpout:HOST:PORT`, `tcpout:…`, `tcpin:…`.
    pub address: String,
    /// Vehicle system id (None: the first autopilot HEARTBEAT decides).
    pub target_system: Option<u8>,
    /// Vehicle component id (None: from that HEARTBEAT).
    pub target_component: Option<u8>,
    /// Protocol timeouts and retries.
    pub policy: RetryPolicy,
    /// How long to wait for the vehicle's HEARTBEAT, ms.
    pub heartbeat_timeout_ms: u64,
    /// MAVLink 2 signing secret: sign everything we send, accept only correctly signed messages.
    pub signing_key: Option<[u8; 32]>,
    /// Our system id.
    pub gcs_system: u8,
    /// Our component id.
    pub gcs_component: u8,
}

impl LinkConfig {
    /// Defaults for `address`: auto-detect target, protocol timeouts, 5 s heartbeat wait,
    /// unsigned, GCS ids 255/190.
    pub fn new(address: &str) -> Self {
        LinkConfig {
            address: address.to_string(),
            target_system: None,
            target_component: None,
            policy: RetryPolicy::default(),
            heartbeat_timeout_ms: 5000,
            signing_key: None,
            gcs_system: 255,
            gcs_component: 190,
        }
    }
}

/// The vehicle we talk to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Vehicle {
    /// System id.
    pub system: u8,
    /// Component id.
    pub component: u8,
    /// Conventions, from HEARTBEAT.autopilot.
    pub autopilot: Autopilot,
}

/// Reads a signing key file: 64 hex characters are the 32-byte secret itself; anything else is
/// a passphrase, hashed like MAVProxy's `signing setup` / pymavlink
/// (`hashlib.sha256(passphrase.encode()).digest()`). Surrounding whitespace (e.g. the trailing
/// newline) is ignored; an empty file is refused.
pub fn load_signing_key(path: &Path) -> Result<[u8; 32], LinkError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| LinkError::BadInput(format!("signing key {}: {e}", path.display())))?;
    signing_key_from_text(&text)
        .map_err(|e| LinkError::BadInput(format!("signing key {}: {e}", path.display())))
}

/// See [`load_signing_key`].
pub fn signing_key_from_text(text: &str) -> Result<[u8; 32], String> {
    let t = text.trim();
    if t.is_empty() {
        return Err("empty key file".into());
    }
    if t.len() == 64 && t.bytes().all(|b| b.is_ascii_hexdigit()) {
        let mut k = [0u8; 32];
        for (i, k) in k.iter_mut().enumerate() {
            *k = u8::from_str_radix(&t[2 * i..2 * i + 2], 16).map_err(|e| e.to_string())?;
        }
        return Ok(k);
    }
    let digest = Sha256::digest(t.as_bytes());
    let mut k = [0u8; 32];
    k.copy_from_slice(&digest);
    Ok(k)
}

/// What the driver needs from a MAVLink connection; implemented for our UDP transport
/// ([`UdpConn`]), the `mavlink` crate's async connection ([`MavConn`], TCP and serial), either
/// of them ([`Conn`]) and, in tests, for in-memory channels.
pub trait MavTransport: Send + Sync + 'static {
    /// Sends one message; a send that writes nothing is an error.
    fn send(&self, msg: &MavMessage) -> impl Future<Output = Result<(), LinkError>> + Send;
    /// Receives the next message with its sender (system, component). May wait forever; the
    /// driver always bounds it with a timeout.
    fn recv(&self) -> impl Future<Output = Result<(u8, u8, MavMessage), LinkError>> + Send;
    /// How many signed frames arrived while this end does not sign (0 where the transport
    /// cannot tell).
    fn signed_frames_seen(&self) -> u64 {
        0
    }
}

/// A `mavlink` crate async connection with our header (used for TCP and serial).
pub struct MavConn {
    conn: mavlink::AsyncConnection<MavMessage>,
    header: MavHeader,
}

impl MavConn {
    /// Opens `address` (MAVLink 2, signing if `key` is given).
    pub async fn open(
        address: &str,
        gcs_system: u8,
        gcs_component: u8,
        key: Option<[u8; 32]>,
    ) -> Result<Self, LinkError> {
        let mut conn = mavlink::connect_async::<MavMessage>(address)
            .await
            .map_err(|e| LinkError::io_from(format!("connect {address}"), e))?;
        conn.set_protocol_version(mavlink::MavlinkVersion::V2);
        if let Some(k) = key {
            conn.setup_signing(Some(mavlink::SigningConfig::new(k, 0, true, false)));
        }
        Ok(MavConn {
            conn,
            header: MavHeader {
                system_id: gcs_system as u32,
                component_id: gcs_component,
                sequence: 0,
            },
        })
    }
}

impl MavTransport for MavConn {
    async fn send(&self, msg: &MavMessage) -> Result<(), LinkError> {
        match self.conn.send(&self.header, msg).await? {
            0 => Err(LinkError::io(
                "send wrote 0 bytes (no peer address yet on udpin)",
            )),
            _ => Ok(()),
        }
    }

    async fn recv(&self) -> Result<(u8, u8, MavMessage), LinkError> {
        loop {
            match self.conn.recv().await {
                Ok((h, m)) => return Ok((h.system_id as u8, h.component_id, m)),
                // A CRC-valid frame this dialect cannot parse (e.g. an enum value from a newer
                // dialect); the crate has already consumed it. Over UDP the crate skips these
                // itself, over TCP it returns them: skip them on every transport rather than
                // ending the transfer with an I/O error.
                Err(mavlink::error::MessageReadError::Parse(_)) => continue,
                Err(e) => return Err(e.into()),
            }
        }
    }
}

impl MavTransport for UdpConn {
    async fn send(&self, msg: &MavMessage) -> Result<(), LinkError> {
        UdpConn::send(self, msg).await
    }

    async fn recv(&self) -> Result<(u8, u8, MavMessage), LinkError> {
        UdpConn::recv(self).await
    }

    fn signed_frames_seen(&self) -> u64 {
        UdpConn::signed_frames_seen(self)
    }
}

/// The transport for an address: [`UdpConn`] for `udp*:` addresses, [`MavConn`] otherwise.
pub enum Conn {
    /// `udpin:`, `udpout:`, `udpbcast:`.
    Udp(UdpConn),
    /// `tcpin:`, `tcpout:`, `serial:` (the `mavlink` crate's connection).
    Mav(MavConn),
}

impl Conn {
    /// Opens `address` (MAVLink 2, signing if `key` is given).
    pub async fn open(
        address: &str,
        gcs_system: u8,
        gcs_component: u8,
        key: Option<[u8; 32]>,
    ) -> Result<Self, LinkError> {
        if UdpConn::handles(address) {
            Ok(Conn::Udp(
                UdpConn::open(address, gcs_system, gcs_component, key).await?,
            ))
        } else {
            Ok(Conn::Mav(
                MavConn::open(address, gcs_system, gcs_component, key).await?,
            ))
        }
    }
}

impl MavTransport for Conn {
    async fn send(&self, msg: &MavMessage) -> Result<(), LinkError> {
        match self {
            Conn::Udp(c) => c.send(msg).await,
            Conn::Mav(c) => MavTransport::send(c, msg).await,
        }
    }

    async fn recv(&self) -> Result<(u8, u8, MavMessage), LinkError> {
        match self {
            Conn::Udp(c) => c.recv().await,
            Conn::Mav(c) => MavTransport::recv(c).await,
        }
    }

    fn signed_frames_seen(&self) -> u64 {
        match self {
            Conn::Udp(c) => c.signed_frames_seen(),
            Conn::Mav(_) => 0,
        }
    }
}

/// `t + ms`, or about 30 years from now if that does not fit an `Instant` (`Instant + Duration`
/// panics on overflow, and [`LinkConfig`] takes any u64; the CLI bounds its flags to one hour).
/// Fuzz finding, docs/FUZZING.md.
fn instant_after(t: Instant, ms: u64) -> Instant {
    t.checked_add(Duration::from_millis(ms))
        .unwrap_or_else(|| Instant::now() + Duration::from_secs(30 * 365 * 86_400))
}

fn gcs_heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_GCS,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

/// A connected vehicle: heartbeat task running, target known.
pub struct Link<T: MavTransport> {
    t: Arc<T>,
    ids: Ids,
    vehicle: Vehicle,
    policy: RetryPolicy,
    /// Whether we sign (for the "the vehicle probably requires --signing-key" hint).
    signing: bool,
    clock0: Instant,
    heartbeat: tokio::task::JoinHandle<()>,
}

impl<T: MavTransport> Drop for Link<T> {
    fn drop(&mut self) {
        self.heartbeat.abort();
    }
}

impl Link<Conn> {
    /// Opens `cfg.address` and waits for the vehicle's HEARTBEAT.
    pub async fn connect(cfg: &LinkConfig) -> Result<Self, LinkError> {
        let t = Conn::open(
            &cfg.address,
            cfg.gcs_system,
            cfg.gcs_component,
            cfg.signing_key,
        )
        .await?;
        Link::over(t, cfg).await
    }
}

impl<T: MavTransport> Link<T> {
    /// Starts our heartbeat on `t` and waits for the vehicle's (the first autopilot HEARTBEAT
    /// that matches the configured ids; GCS heartbeats and MAV_AUTOPILOT_INVALID are skipped).
    pub async fn over(t: T, cfg: &LinkConfig) -> Result<Self, LinkError> {
        let t = Arc::new(t);
        let hb_t = t.clone();
        let heartbeat = tokio::spawn(async move {
            let mut iv = tokio::time::interval(Duration::from_secs(1));
            loop {
                iv.tick().await;
                // Ok(0) before the first packet on udpin is expected here; errors are retried.
                let _ = hb_t.send(&gcs_heartbeat()).await;
            }
        });
        let clock0 = Instant::now();
        let deadline = instant_after(clock0, cfg.heartbeat_timeout_ms);
        let no_hb = || LinkError::NoHeartbeat {
            addr: cfg.address.clone(),
            target: match (cfg.target_system, cfg.target_component) {
                (None, _) => "any autopilot".to_string(),
                (Some(s), None) => format!("system {s}"),
                (Some(s), Some(c)) => format!("system {s} component {c}"),
            },
            waited_ms: cfg.heartbeat_timeout_ms,
        };
        let vehicle = loop {
            let got = tokio::time::timeout_at(deadline, t.recv()).await;
            let (sys, comp, msg) = match got {
                Err(_) => {
                    heartbeat.abort();
                    return Err(no_hb());
                }
                Ok(Err(e)) => {
                    heartbeat.abort();
                    return Err(e);
                }
                Ok(Ok(x)) => x,
            };
            let MavMessage::HEARTBEAT(hb) = msg else {
                continue;
            };
            if hb.mavtype == MavType::MAV_TYPE_GCS
                || hb.autopilot == MavAutopilot::MAV_AUTOPILOT_INVALID
                || cfg.target_system.is_some_and(|s| s != sys)
                || cfg.target_component.is_some_and(|c| c != comp)
            {
                continue;
            }
            break Vehicle {
                system: sys,
                component: comp,
                autopilot: Autopilot::from_heartbeat(hb.autopilot),
            };
        };
        Ok(Link {
            t,
            ids: Ids {
                gcs_system: cfg.gcs_system,
                gcs_component: cfg.gcs_component,
                target_system: vehicle.system,
                target_component: vehicle.component,
            },
            vehicle,
            policy: cfg.policy,
            signing: cfg.signing_key.is_some(),
            clock0,
            heartbeat,
        })
    }

    /// The vehicle found by [`Link::over`].
    pub fn vehicle(&self) -> Vehicle {
        self.vehicle
    }

    fn now_ms(&self) -> u64 {
        self.clock0.elapsed().as_millis() as u64
    }

    /// Runs a state machine to completion. `progress(done, total)` is called as items move.
    pub async fn run(
        &self,
        m: &mut dyn Transfer,
        progress: &mut dyn FnMut(u16, u16),
    ) -> Result<Outcome, LinkError> {
        let mut actions = m.start(self.now_ms());
        loop {
            for a in std::mem::take(&mut actions) {
                match a {
                    Action::Send(msg) => self.t.send(&msg).await?,
                    Action::Progress { done, total } => progress(done, total),
                    Action::Done(o) => return Ok(o),
                    Action::Failed(e) => return Err(self.explain(e.into())),
                }
            }
            let due = m.deadline_ms().unwrap_or(self.now_ms() + 100);
            let at = instant_after(self.clock0, due);
            match tokio::time::timeout_at(at, self.t.recv()).await {
                Ok(Ok((s, c, msg))) => {
                    actions = m.handle(Event::msg(s, c, msg), self.now_ms());
                    // A steady stream of unrelated messages must not starve the timers.
                    if actions.is_empty() && m.deadline_ms().is_some_and(|d| d <= self.now_ms()) {
                        actions = m.handle(Event::Tick, self.now_ms());
                    }
                }
                Ok(Err(e)) => return Err(e),
                Err(_) => actions = m.handle(Event::Tick, self.now_ms()),
            }
        }
    }

    /// A timeout while the vehicle's own messages arrive signed and ours are not: say so.
    fn explain(&self, e: LinkError) -> LinkError {
        match e {
            LinkError::Timeout { error, .. } if !self.signing => LinkError::Timeout {
                error,
                signed_frames: self.t.signed_frames_seen(),
            },
            e => e,
        }
    }

    /// Uploads `items` (already converted and validated) as mission type `ty`; how the
    /// vehicle ended it ([`Ack::Unconfirmed`]: every item sent, then ERROR instead of ACCEPTED).
    pub async fn upload(
        &self,
        ty: MissionType,
        items: &[ItemInt],
        progress: &mut dyn FnMut(u16, u16),
    ) -> Result<Ack, LinkError> {
        proto::validate(items, ty, self.vehicle.autopilot)?;
        storage::check(items, self.vehicle.autopilot)?;
        let mut m = Upload::new(
            self.ids,
            self.policy,
            self.vehicle.autopilot,
            ty,
            items.to_vec(),
        );
        let o = self.run(&mut m, progress).await?;
        Ack::from_outcome(&o).ok_or_else(|| LinkError::io(format!("unexpected outcome {o:?}")))
    }

    /// Reads the list of mission type `ty` from the vehicle.
    pub async fn download(
        &self,
        ty: MissionType,
        progress: &mut dyn FnMut(u16, u16),
    ) -> Result<Vec<ItemInt>, LinkError> {
        let mut m = Download::new(self.ids, self.policy, ty);
        match self.run(&mut m, progress).await? {
            Outcome::Downloaded(v) => Ok(v),
            o => Err(LinkError::io(format!("unexpected outcome {o:?}"))),
        }
    }

    /// Clears mission type `ty` (or ALL) on the vehicle, then lets late duplicates of its ACK
    /// drain for `settle_ms` so they cannot be mistaken for the next upload's ACK.
    pub async fn clear(&self, ty: MissionType, settle_ms: u64) -> Result<(), LinkError> {
        let mut m = Clear::new(self.ids, self.policy, ty);
        self.run(&mut m, &mut |_, _| {}).await?;
        let until = instant_after(Instant::now(), settle_ms);
        while tokio::time::timeout_at(until, self.t.recv()).await.is_ok() {}
        Ok(())
    }

    /// Uploads, then (unless `verify` is false) reads the list back and compares it with what
    /// the vehicle's autopilot keeps ([`storage::compare`]); [`outcome::settle`] says what that
    /// proves. A read-back failure after ACCEPTED is [`LinkError::ReadbackFailed`] (exit 16), an
    /// unclear end without a matching read-back [`LinkError::Unconfirmed`] (exit 17).
    pub async fn upload_verified(
        &self,
        ty: MissionType,
        items: &[ItemInt],
        verify: bool,
        progress: &mut dyn FnMut(u16, u16),
    ) -> Result<UploadReport, LinkError> {
        let ack = self.upload(ty, items, progress).await?;
        let back = if verify {
            Some(self.download(ty, &mut |_, _| {}).await)
        } else {
            None
        };
        outcome::settle(ty, items, ack, back, self.vehicle.autopilot)
    }
}

#[cfg(test)]
#[path = "driver_tests.rs"]
pub(crate) mod tests;
