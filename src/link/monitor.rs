//! Invariant monitor for the sans-IO [`Upload`] and [`Download`] machines: the one copy of the
//! rules that both `cargo test` (`chaos_tests.rs`, a seeded generator) and the cargo-fuzz target
//! (`fuzz/fuzz_targets/upload.rs`, arbitrary bytes) check on every action a machine returns
//! (issue 7: "the upload state machine fed arbitrary MAVLink message sequences and ticks").
//!
//! Wrap a machine in [`Checked`] ([`upload`] / [`download`]), drive it with
//! [`Checked::start`] / [`Checked::feed`] / [`Checked::cancel`] at non-decreasing times, then
//! call [`Checked::finish`]. Every call returns the machine's actions, or the first broken rule
//! as a [`Violation`] message. Nothing here panics on a broken rule; the callers do.
//!
//! Upload
//! - an item is only sent with `seq < count`, addressed to the target, with the right mission
//!   type and exactly the content of that item, and only after the target requested that seq
//!   (MISSION_REQUEST_INT or legacy MISSION_REQUEST, from the target, addressed to us, for the
//!   upload's mission type);
//! - an item re-sent on a tick (timeout) is the newest item sent so far (the vehicle has every
//!   earlier one once it asked for the newest; after the last item only that one can bring a
//!   lost final ACK back);
//! - MISSION_COUNT (with the right count and type) is never sent once an item has been sent;
//! - the only ACK it sends is OPERATION_CANCELLED, in the same answer as its failure;
//! - success (`Done(Uploaded)`) is only ever the answer to an ACCEPTED ack for the upload's
//!   mission type, from the target, addressed to us, fed after every item had been sent, and
//!   reports the right count; an unclear end (`Done(Unconfirmed)`) likewise, but to an ERROR
//!   ack (ArduPilot's answer to an item once it has them all), never to anything else.
//!
//! Download
//! - MISSION_REQUEST_LIST only before a COUNT was taken; MISSION_REQUEST_INT only for
//!   `seq < count` of a COUNT received from the target, addressed to us, for the right type;
//! - ACK ACCEPTED only together with success, otherwise only OPERATION_CANCELLED with a failure;
//! - success returns exactly `count` items, item `i` with seq `i`, the right mission type and
//!   exactly the content of an item message (MISSION_ITEM_INT or legacy MISSION_ITEM) the target
//!   really sent to us for that seq.
//!
//! Both
//! - nothing after `Done`/`Failed` (within an answer or later: every later event, tick and
//!   cancel gets no actions, and the deadline is gone);
//! - while running there is always a deadline, never more than the longest timeout ahead;
//! - once traffic stops, [`Checked::finish`] ticks at each deadline and the machine must finish
//!   within `retries + 2` ticks.
//!
//! `#[doc(hidden)]`: a test utility, like [`super::fake`]; it has no test-only dependencies.

// MISSION_REQUEST / MISSION_ITEM are deprecated but part of the protocol.
#![allow(deprecated)]

use super::proto::{self, Autopilot, ItemInt, MissionType};
use super::transfer::{Action, Download, Event, Ids, Outcome, RetryPolicy, Transfer, Upload};
use super::TransferError;
use mavlink::dialects::common::{
    MavMessage, MavMissionResult, MISSION_ACK_DATA, MISSION_COUNT_DATA, MISSION_REQUEST_INT_DATA,
};

/// A broken invariant, described for a human.
pub type Violation = String;

/// What the machine was given.
#[derive(Debug, Clone, Copy)]
pub enum Input<'a> {
    /// [`Transfer::start`].
    Start,
    /// [`Transfer::handle`] with this event.
    Event(&'a Event),
    /// [`Transfer::cancel`].
    Cancel,
}

/// Checks one machine's answers.
pub trait Monitor {
    /// `out` is what the machine answered to `input`.
    fn check(&mut self, input: Input<'_>, out: &[Action]) -> Result<(), Violation>;
    /// Whether the machine has returned `Done` or `Failed`.
    fn finished(&self) -> bool;
    /// How it finished, for a human ("running" before that).
    fn outcome(&self) -> String;
}

/// [`Monitor::outcome`] of a machine whose result is `outcome` (`verb` = "uploaded"...).
fn outcome_text<T: std::fmt::Display>(
    verb: &str,
    outcome: &Option<Result<T, TransferError>>,
) -> String {
    match outcome {
        None => "running".into(),
        Some(Ok(n)) => format!("{verb} {n} items"),
        Some(Err(e)) => format!("failed: {e}"),
    }
}

/// Once a machine has finished it must stay silent: `Some(verdict)` when it has finished.
fn silent_after_end<T>(outcome: &Option<T>, out: &[Action]) -> Option<Result<(), Violation>> {
    outcome.as_ref().map(|_| match out.is_empty() {
        true => Ok(()),
        false => Err(format!("actions after finishing: {out:?}")),
    })
}

fn same_f32(a: f32, b: f32) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// Field-by-field equality with NaN equal to NaN (ItemInt's `==` says NaN != NaN).
pub fn same_item(a: &ItemInt, b: &ItemInt) -> bool {
    a.seq == b.seq
        && a.frame == b.frame
        && a.command == b.command
        && a.current == b.current
        && a.autocontinue == b.autocontinue
        && a.params
            .iter()
            .zip(&b.params)
            .all(|(x, y)| same_f32(*x, *y))
        && a.x == b.x
        && a.y == b.y
        && same_f32(a.z, b.z)
        && a.mission_type == b.mission_type
}

/// `n` distinct valid wire items of type `ty` (content is irrelevant to the machines, but
/// distinct, so that a wrong item is noticed).
pub fn sample_items(n: usize, ty: MissionType) -> Vec<ItemInt> {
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

/// The seq of a request from the target, addressed to us, for type `ty`.
fn valid_request(ids: &Ids, ev: &Event, ty: MissionType) -> Option<u16> {
    let Event::Msg(r) = ev else {
        return None;
    };
    let (s, c) = (&r.system, &r.component);
    let (seq, to, t) = match &r.message {
        MavMessage::MISSION_REQUEST_INT(d) => (d.seq, d.target_system, d.mission_type),
        MavMessage::MISSION_REQUEST(d) => (d.seq, d.target_system, d.mission_type),
        _ => return None,
    };
    (ids.is_from_target(*s, *c) && ids.addressed_to_us(to) && MissionType::from_mav(t) == Some(ty))
        .then_some(seq)
}

/// An ack with `result` from the target, addressed to us, for type `ty`.
fn valid_ack(ids: &Ids, ev: &Event, ty: MissionType, result: MavMissionResult) -> bool {
    match ev {
        Event::Msg(r) => {
            let MavMessage::MISSION_ACK(d) = &r.message else {
                return false;
            };
            ids.is_from_target(r.system, r.component)
                && ids.addressed_to_us(d.target_system)
                && MissionType::from_mav(d.mission_type) == Some(ty)
                && d.mavtype == result
        }
        _ => false,
    }
}

fn addressed_to_target(ids: &Ids, m: &MavMessage) -> Result<(), Violation> {
    let (s, c) = match m {
        MavMessage::MISSION_COUNT(d) => (d.target_system, d.target_component),
        MavMessage::MISSION_ITEM_INT(d) => (d.target_system, d.target_component),
        MavMessage::MISSION_ACK(d) => (d.target_system, d.target_component),
        MavMessage::MISSION_REQUEST_LIST(d) => (d.target_system, d.target_component),
        MavMessage::MISSION_REQUEST_INT(d) => (d.target_system, d.target_component),
        _ => return Err(format!("unexpected message sent: {m:?}")),
    };
    if (s, c) != (ids.target_system, ids.target_component) {
        return Err(format!("sent to {s}/{c}, not to the target: {m:?}"));
    }
    Ok(())
}

/// An ACK we send must be OPERATION_CANCELLED and come with the failure (or, for a download,
/// ACCEPTED with the success).
fn check_ack(d: &MISSION_ACK_DATA, out: &[Action], accepted_ok: bool) -> Result<(), Violation> {
    let failed = out.iter().any(|a| matches!(a, Action::Failed(_)));
    let done = out.iter().any(|a| matches!(a, Action::Done(_)));
    match d.mavtype {
        MavMissionResult::MAV_MISSION_OPERATION_CANCELLED if failed => Ok(()),
        MavMissionResult::MAV_MISSION_ACCEPTED if accepted_ok && done => Ok(()),
        r => Err(format!(
            "sent ACK {r:?} (failed in the same answer: {failed}, done: {done})"
        )),
    }
}

/// Upload rules (see the module doc).
#[derive(Debug)]
pub struct UploadMonitor {
    ids: Ids,
    ty: MissionType,
    items: Vec<ItemInt>,
    requested: Vec<bool>,
    sent: Vec<bool>,
    /// `Some` once finished: the count uploaded, or the error.
    pub outcome: Option<Result<u16, TransferError>>,
}

impl UploadMonitor {
    /// For an upload of `items` as type `ty` with `ids`.
    pub fn new(ids: Ids, ty: MissionType, items: Vec<ItemInt>) -> Self {
        let n = items.len();
        UploadMonitor {
            ids,
            ty,
            items,
            requested: vec![false; n],
            sent: vec![false; n],
            outcome: None,
        }
    }
}

impl Monitor for UploadMonitor {
    fn finished(&self) -> bool {
        self.outcome.is_some()
    }

    fn outcome(&self) -> String {
        outcome_text("uploaded", &self.outcome)
    }

    fn check(&mut self, input: Input<'_>, out: &[Action]) -> Result<(), Violation> {
        if let Some(verdict) = silent_after_end(&self.outcome, out) {
            return verdict;
        }
        if let Input::Event(ev) = input {
            if let Some(seq) = valid_request(&self.ids, ev, self.ty) {
                if let Some(r) = self.requested.get_mut(seq as usize) {
                    *r = true;
                }
            }
        }
        // Success must follow items sent by *earlier* answers, not this one.
        let all_sent_before = self.sent.iter().all(|&x| x);
        let newest = self.sent.iter().rposition(|&x| x);
        let tick = matches!(input, Input::Event(Event::Tick));
        let n = self.items.len();
        for a in out {
            if self.outcome.is_some() {
                return Err(format!("action after Done/Failed: {a:?}"));
            }
            if let Action::Send(m) = a {
                addressed_to_target(&self.ids, m)?;
            }
            match a {
                Action::Send(MavMessage::MISSION_ITEM_INT(d)) => {
                    let s = d.seq as usize;
                    if s >= n {
                        return Err(format!("sent item {s} of {n}"));
                    }
                    if !self.requested[s] {
                        return Err(format!("sent item {s}, never requested"));
                    }
                    let it = proto::from_item_int(d);
                    if MissionType::from_mav(d.mission_type) != Some(self.ty)
                        || !same_item(&it, &self.items[s])
                    {
                        return Err(format!("item {s} sent as {it:?}, is {:?}", self.items[s]));
                    }
                    if tick && newest.is_some_and(|k| s != k) {
                        return Err(format!(
                            "re-sent item {s} on a timeout, the newest sent is {newest:?}"
                        ));
                    }
                    self.sent[s] = true;
                }
                Action::Send(MavMessage::MISSION_COUNT(d)) => {
                    if self.sent.iter().any(|&x| x) {
                        return Err("MISSION_COUNT after items were sent".into());
                    }
                    if d.count as usize != n
                        || MissionType::from_mav(d.mission_type) != Some(self.ty)
                    {
                        return Err(format!(
                            "wrong MISSION_COUNT for {n} {} items: {d:?}",
                            self.ty
                        ));
                    }
                }
                Action::Send(MavMessage::MISSION_ACK(d)) => check_ack(d, out, false)?,
                Action::Send(m) => return Err(format!("unexpected send {m:?}")),
                Action::Progress { done, total } => {
                    if done > total || *total as usize != n {
                        return Err(format!("{a:?} for {n} items"));
                    }
                }
                Action::Done(o) => {
                    let Input::Event(ev) = input else {
                        return Err(format!("Done from {input:?}"));
                    };
                    let (want, count) = match o {
                        Outcome::Uploaded { count } => {
                            (MavMissionResult::MAV_MISSION_ACCEPTED, *count)
                        }
                        Outcome::Unconfirmed { count, result } if result == "ERROR" => {
                            (MavMissionResult::MAV_MISSION_ERROR, *count)
                        }
                        o => return Err(format!("upload finished with {o:?}")),
                    };
                    if !valid_ack(&self.ids, ev, self.ty, want) {
                        return Err(format!(
                            "{o:?} on {ev:?}, not an {want:?} ack from the target to us"
                        ));
                    }
                    if !all_sent_before {
                        let missing: Vec<usize> = (0..n).filter(|&i| !self.sent[i]).collect();
                        return Err(format!(
                            "success, but items {missing:?} had not been sent before the ack"
                        ));
                    }
                    if count as usize != n {
                        return Err(format!("success reports {o:?} for {n} items"));
                    }
                    self.outcome = Some(Ok(n as u16));
                }
                Action::Failed(e) => self.outcome = Some(Err(e.clone())),
            }
        }
        Ok(())
    }
}

/// Download rules (see the module doc).
#[derive(Debug)]
pub struct DownloadMonitor {
    ids: Ids,
    ty: MissionType,
    count: Option<u16>,
    /// Every item the target sent to us for our type, by seq.
    offered: Vec<Vec<ItemInt>>,
    /// `Some` once finished: the number of items downloaded, or the error.
    pub outcome: Option<Result<usize, TransferError>>,
}

impl DownloadMonitor {
    /// For a download of type `ty` with `ids`.
    pub fn new(ids: Ids, ty: MissionType) -> Self {
        DownloadMonitor {
            ids,
            ty,
            count: None,
            offered: vec![],
            outcome: None,
        }
    }

    fn offer(&mut self, it: ItemInt) {
        let s = it.seq as usize;
        if self.offered.len() <= s {
            self.offered.resize(s + 1, vec![]);
        }
        self.offered[s].push(it);
    }
}

impl Monitor for DownloadMonitor {
    fn finished(&self) -> bool {
        self.outcome.is_some()
    }

    fn outcome(&self) -> String {
        outcome_text("downloaded", &self.outcome)
    }

    fn check(&mut self, input: Input<'_>, out: &[Action]) -> Result<(), Violation> {
        if let Some(verdict) = silent_after_end(&self.outcome, out) {
            return verdict;
        }
        if let Input::Event(Event::Msg(r)) = input {
            let from_target = self.ids.is_from_target(r.system, r.component);
            let ours = |to: u8, t| {
                from_target
                    && self.ids.addressed_to_us(to)
                    && MissionType::from_mav(t) == Some(self.ty)
            };
            match &r.message {
                // The first valid COUNT that the machine acts on decides (later ones are
                // duplicates or noise, and ignored by the machine).
                MavMessage::MISSION_COUNT(d)
                    if ours(d.target_system, d.mission_type)
                        && self.count.is_none()
                        && out
                            .iter()
                            .any(|a| matches!(a, Action::Send(_) | Action::Done(_))) =>
                {
                    self.count = Some(d.count);
                }
                MavMessage::MISSION_ITEM_INT(d) if ours(d.target_system, d.mission_type) => {
                    self.offer(proto::from_item_int(d))
                }
                MavMessage::MISSION_ITEM(d) if ours(d.target_system, d.mission_type) => {
                    self.offer(proto::from_item_float(d))
                }
                _ => {}
            }
        }
        for a in out {
            if self.outcome.is_some() {
                return Err(format!("action after Done/Failed: {a:?}"));
            }
            if let Action::Send(m) = a {
                addressed_to_target(&self.ids, m)?;
            }
            match a {
                Action::Send(MavMessage::MISSION_REQUEST_LIST(d)) => {
                    if self.count.is_some() {
                        return Err("REQUEST_LIST after COUNT".into());
                    }
                    if MissionType::from_mav(d.mission_type) != Some(self.ty) {
                        return Err(format!("{d:?}"));
                    }
                }
                Action::Send(MavMessage::MISSION_REQUEST_INT(d)) => {
                    let Some(c) = self.count else {
                        return Err("request before COUNT".into());
                    };
                    if d.seq >= c || MissionType::from_mav(d.mission_type) != Some(self.ty) {
                        return Err(format!("requested {d:?} of {c}"));
                    }
                }
                Action::Send(MavMessage::MISSION_ACK(d)) => check_ack(d, out, true)?,
                Action::Send(m) => return Err(format!("unexpected send {m:?}")),
                Action::Progress { done, total } => {
                    if done > total {
                        return Err(format!("{a:?}"));
                    }
                }
                Action::Done(Outcome::Downloaded(v)) => {
                    let Some(c) = self.count else {
                        return Err("done without COUNT".into());
                    };
                    if v.len() != c as usize {
                        return Err(format!("{} items downloaded, COUNT was {c}", v.len()));
                    }
                    for (i, it) in v.iter().enumerate() {
                        if it.seq as usize != i || it.mission_type != self.ty {
                            return Err(format!("item {i} is {it:?}"));
                        }
                        let sent = self
                            .offered
                            .get(i)
                            .is_some_and(|o| o.iter().any(|x| same_item(x, it)));
                        if !sent {
                            return Err(format!("item {i} was never sent by the target: {it:?}"));
                        }
                    }
                    let acked = out.iter().any(|a| {
                        matches!(a, Action::Send(MavMessage::MISSION_ACK(k))
                            if k.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED)
                    });
                    if !acked {
                        return Err("success without ACK ACCEPTED".into());
                    }
                    self.outcome = Some(Ok(v.len()));
                }
                Action::Done(o) => return Err(format!("download finished with {o:?}")),
                Action::Failed(e) => self.outcome = Some(Err(e.clone())),
            }
        }
        Ok(())
    }
}

/// A machine and its monitor, with the clock and deadline rules.
#[derive(Debug)]
pub struct Checked<M, Mon> {
    /// The machine under test.
    pub machine: M,
    /// Its monitor.
    pub monitor: Mon,
    policy: RetryPolicy,
    ids: Ids,
    ty: MissionType,
    now_ms: u64,
}

/// An [`Upload`] of `items` under the [`UploadMonitor`].
pub fn upload(
    ids: Ids,
    policy: RetryPolicy,
    ap: Autopilot,
    ty: MissionType,
    items: Vec<ItemInt>,
) -> Checked<Upload, UploadMonitor> {
    Checked {
        machine: Upload::new(ids, policy, ap, ty, items.clone()),
        monitor: UploadMonitor::new(ids, ty, items),
        policy,
        ids,
        ty,
        now_ms: 0,
    }
}

/// A [`Download`] under the [`DownloadMonitor`].
pub fn download(
    ids: Ids,
    policy: RetryPolicy,
    ty: MissionType,
) -> Checked<Download, DownloadMonitor> {
    Checked {
        machine: Download::new(ids, policy, ty),
        monitor: DownloadMonitor::new(ids, ty),
        policy,
        ids,
        ty,
        now_ms: 0,
    }
}

impl<M: Transfer, Mon: Monitor> Checked<M, Mon> {
    /// Whether the machine has finished.
    pub fn finished(&self) -> bool {
        self.monitor.finished()
    }

    /// The time of the last call.
    pub fn now_ms(&self) -> u64 {
        self.now_ms
    }

    fn after(&mut self, input: Input<'_>, out: &[Action]) -> Result<(), Violation> {
        self.monitor.check(input, out)?;
        let horizon = self
            .now_ms
            .saturating_add(self.policy.timeout_ms.max(self.policy.item_timeout_ms));
        match (self.monitor.finished(), self.machine.deadline_ms()) {
            (false, None) => Err(format!("running without a deadline after {input:?}")),
            (false, Some(d)) if d > horizon => Err(format!(
                "deadline {d} more than the longest timeout after {}",
                self.now_ms
            )),
            (true, Some(d)) => Err(format!("finished but still has a deadline {d}")),
            _ => Ok(()),
        }
    }

    fn clock(&mut self, now_ms: u64) -> Result<(), Violation> {
        if now_ms < self.now_ms {
            return Err(format!(
                "harness bug: time went back from {} to {now_ms}",
                self.now_ms
            ));
        }
        self.now_ms = now_ms;
        Ok(())
    }

    /// [`Transfer::start`] at `now_ms`.
    pub fn start(&mut self, now_ms: u64) -> Result<Vec<Action>, Violation> {
        self.now_ms = now_ms;
        let out = self.machine.start(now_ms);
        self.after(Input::Start, &out)?;
        Ok(out)
    }

    /// [`Transfer::handle`] at `now_ms` (not before the previous call).
    pub fn feed(&mut self, ev: Event, now_ms: u64) -> Result<Vec<Action>, Violation> {
        self.clock(now_ms)?;
        let out = self.machine.handle(ev.clone(), now_ms);
        self.after(Input::Event(&ev), &out)
            .map_err(|e| format!("{e} (fed {ev:?} at {now_ms})"))?;
        Ok(out)
    }

    /// [`Transfer::cancel`] at `now_ms`; it must end a running machine with a failure.
    pub fn cancel(&mut self, now_ms: u64) -> Result<Vec<Action>, Violation> {
        self.clock(now_ms)?;
        let was_running = !self.monitor.finished();
        let out = self.machine.cancel(now_ms);
        self.after(Input::Cancel, &out)?;
        if was_running && !self.monitor.finished() {
            return Err("still running after cancel".into());
        }
        Ok(out)
    }

    /// Traffic stops: ticks at each deadline until the machine finishes (within
    /// `retries + 2` ticks), then checks that it stays silent. Returns the time it finished.
    pub fn finish(&mut self) -> Result<u64, Violation> {
        let mut ticks = 0u64;
        while !self.monitor.finished() {
            let Some(d) = self.machine.deadline_ms() else {
                return Err("running without a deadline".into());
            };
            let now_ms = self.now_ms.max(d);
            self.feed(Event::Tick, now_ms)?;
            ticks += 1;
            if ticks > self.policy.retries as u64 + 2 && !self.monitor.finished() {
                return Err(format!("no end after {ticks} deadline ticks"));
            }
        }
        let done_at = self.now_ms;
        let later = self.now_ms.saturating_add(10_000_000);
        for ev in self.probes() {
            let out = self.machine.handle(ev.clone(), later);
            if !out.is_empty() {
                return Err(format!("finished, but answered {ev:?} with {out:?}"));
            }
        }
        let out = self.machine.cancel(later);
        if !out.is_empty() {
            return Err(format!("finished, but cancel answered {out:?}"));
        }
        if let Some(d) = self.machine.deadline_ms() {
            return Err(format!("finished but still has a deadline {d}"));
        }
        Ok(done_at)
    }

    /// Valid-looking traffic from the target that a finished machine must ignore.
    fn probes(&self) -> Vec<Event> {
        let (ids, ty) = (self.ids, self.ty.to_mav());
        let from = |m| Event::msg(ids.target_system, ids.target_component.max(1), m);
        let mut it = sample_items(1, self.ty)[0];
        it.seq = 0;
        vec![
            Event::Tick,
            from(MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                target_system: ids.gcs_system,
                target_component: ids.gcs_component,
                mavtype: MavMissionResult::MAV_MISSION_ACCEPTED,
                mission_type: ty,
                opaque_id: 0,
            })),
            from(MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq: 0,
                target_system: ids.gcs_system,
                target_component: ids.gcs_component,
                mission_type: ty,
            })),
            from(MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count: 1,
                target_system: ids.gcs_system,
                target_component: ids.gcs_component,
                mission_type: ty,
                opaque_id: 0,
            })),
            from(proto::item_message(&it, ids.gcs_system, ids.gcs_component)),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ids() -> Ids {
        Ids {
            gcs_system: 255,
            gcs_component: 190,
            target_system: 1,
            target_component: 1,
        }
    }

    fn req(seq: u16) -> Event {
        Event::msg(
            1,
            1,
            MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq,
                target_system: 255,
                target_component: 190,
                mission_type: MissionType::Mission.to_mav(),
            }),
        )
    }

    /// The monitor itself catches a machine that breaks the rules (here: a success reported
    /// to a start, and an item sent without a request).
    #[test]
    fn monitor_flags_broken_rules() {
        let its = sample_items(2, MissionType::Mission);
        let mut m = UploadMonitor::new(ids(), MissionType::Mission, its.clone());
        let done = [Action::Done(Outcome::Uploaded { count: 2 })];
        assert!(m.check(Input::Start, &done).is_err());
        let mut m = UploadMonitor::new(ids(), MissionType::Mission, its.clone());
        let item1 = [Action::Send(proto::item_message(&its[1], 1, 1))];
        assert!(m.check(Input::Event(&req(0)), &item1).is_err());
        let mut m = UploadMonitor::new(ids(), MissionType::Mission, its.clone());
        assert!(m.check(Input::Event(&req(1)), &item1).is_ok());
        // an ACK ACCEPTED from us is never right for an upload
        let mut m = UploadMonitor::new(ids(), MissionType::Mission, its);
        let ack = MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: 1,
            target_component: 1,
            mavtype: MavMissionResult::MAV_MISSION_ACCEPTED,
            mission_type: MissionType::Mission.to_mav(),
            opaque_id: 0,
        });
        assert!(m.check(Input::Start, &[Action::Send(ack)]).is_err());
    }
}
