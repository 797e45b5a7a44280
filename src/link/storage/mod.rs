//! What an autopilot keeps of each mission, fence and rally item, and what it returns when the
//! item is read back: one pure model per autopilot, taken from its own source
//! ([`ardupilot`]: `libraries/AP_Mission/AP_Mission.cpp`, `libraries/GCS_MAVLink/
//! MissionItemProtocol_{Fence,Rally}.cpp`; [`px4`]: `src/modules/mavlink/mavlink_mission.cpp`).
//!
//! Three users, one model:
//! - the read-back comparison ([`compare`]): expected = [`store`]`(sent)`, compared on the fields
//!   the autopilot keeps, at its precision, and nothing else;
//! - both fake vehicles store through it (the Rust [`FakeAutopilot`](super::fake::FakeAutopilot)
//!   calls [`store`]; `sitl_scripts/fake_vehicle.py` implements the same rules, kept in step by
//!   `sitl_scripts/test_upload.py`'s strict read-back test);
//! - the CLI warns about fields the user set that the autopilot drops or rounds ([`notes`]), and
//!   refuses before any I/O an item the autopilot would refuse ([`check`]).
//!
//! [`Autopilot::Generic`] has no model: everything sent is expected back, compared as strictly
//! as before the models existed (frames up to their INT / non-INT twins, frames of items sent
//! with MAV_FRAME_MISSION not compared, params exactly as f32 with NaN equal to NaN, altitude
//! within 1 cm).

pub mod ardupilot;
pub mod px4;

use super::error::LinkError;
use super::proto::{non_int_frame, ItemInt};
use super::types::{Autopilot, MissionType};
use crate::mission::{cmd, MAV_FRAME_MISSION};
use mavlink::dialects::common::MavMissionResult;

/// MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION (param1 = radius, m).
pub const NAV_FENCE_CIRCLE_INCLUSION: u16 = 5003;
/// MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION (param1 = radius, m).
pub const NAV_FENCE_CIRCLE_EXCLUSION: u16 = 5004;

/// Which fields of a read-back item carry what was sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Kept {
    /// The frame (where the altitude is measured from).
    pub frame: bool,
    /// param1–param4.
    pub params: [bool; 4],
    /// x / y (latitude / longitude degE7, or the raw ints of items without a position).
    pub lat_lon: bool,
    /// z (altitude, m, or the raw param7 of items without a position).
    pub alt: bool,
}

impl Kept {
    /// Nothing but the command.
    pub const NOTHING: Kept = Kept {
        frame: false,
        params: [false; 4],
        lat_lon: false,
        alt: false,
    };
    /// Every field.
    pub const ALL: Kept = Kept {
        frame: true,
        params: [true; 4],
        lat_lon: true,
        alt: true,
    };
}

/// What the vehicle keeps of one item.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stored {
    /// The item as the vehicle returns it on read-back (MISSION_ITEM_INT). Fields it does not
    /// keep hold what it sends instead (mostly 0).
    pub readback: ItemInt,
    /// The fields that carry what was sent, at the precision of `readback`.
    pub kept: Kept,
    /// How far a read-back param may differ from `readback` (0 = exactly; PX4's yaw goes
    /// through degrees → radians → degrees in f32).
    pub param_tolerance: [f32; 4],
    /// How far the read-back altitude may differ from `readback`, m.
    pub alt_tolerance_m: f32,
}

impl Stored {
    /// Kept exactly as sent.
    fn verbatim(it: &ItemInt) -> Stored {
        Stored {
            readback: *it,
            kept: Kept::ALL,
            param_tolerance: [0.0; 4],
            alt_tolerance_m: 0.0,
        }
    }
}

/// The vehicle refuses the item with this MISSION_ACK result.
#[derive(Debug, Clone, PartialEq)]
pub struct Refusal {
    /// MAV_MISSION_RESULT.
    pub result: MavMissionResult,
    /// Why, citing the autopilot's source.
    pub why: String,
}

impl Refusal {
    fn new(result: MavMissionResult, why: impl Into<String>) -> Self {
        Refusal {
            result,
            why: why.into(),
        }
    }
}

/// What `ap` keeps of `it` (its `mission_type` and `seq` say which list and where), or how it
/// refuses it.
pub fn store(it: &ItemInt, ap: Autopilot) -> Result<Stored, Refusal> {
    match ap {
        Autopilot::ArduPilot => ardupilot::store(it),
        Autopilot::Px4 => px4::store(it),
        Autopilot::Generic => Ok(Stored::verbatim(it)),
    }
}

/// Before any I/O: the first item `ap` would refuse, as a [`LinkError::BadInput`] naming the
/// item, the field and the autopilot's reason.
pub fn check(items: &[ItemInt], ap: Autopilot) -> Result<(), LinkError> {
    for it in items {
        if let Err(r) = store(it, ap) {
            return Err(LinkError::BadInput(format!(
                "{} item {} ({}): {ap} would refuse it with MAV_MISSION_{}: {}",
                it.mission_type,
                it.seq,
                crate::mission::cmd::name(it.command),
                super::proto::result_name(r.result as u8),
                r.why
            )));
        }
    }
    Ok(())
}

fn same_f32(a: f32, b: f32, tolerance: f32) -> bool {
    a == b || (a.is_nan() && b.is_nan()) || (a - b).abs() <= tolerance
}

fn compare_generic(s: &ItemInt, g: &ItemInt) -> Result<(), (String, String, String)> {
    if s.frame != MAV_FRAME_MISSION && non_int_frame(s.frame) != non_int_frame(g.frame) {
        return Err(("frame".into(), s.frame.to_string(), g.frame.to_string()));
    }
    if s.x != g.x || s.y != g.y {
        return Err((
            "lat/lon (degE7)".into(),
            format!("{},{}", s.x, s.y),
            format!("{},{}", g.x, g.y),
        ));
    }
    for k in 0..4 {
        if !same_f32(s.params[k], g.params[k], 0.0) {
            return Err((
                format!("param{}", k + 1),
                s.params[k].to_string(),
                g.params[k].to_string(),
            ));
        }
    }
    if !same_f32(s.z, g.z, 0.0101) {
        return Err((
            "altitude".into(),
            format!("{} m", s.z),
            format!("{} m", g.z),
        ));
    }
    Ok(())
}

/// Compares the fields `k` of `want` (the model's read-back) with `got`.
fn compare_modelled(want: &Stored, g: &ItemInt, k: Kept) -> Result<(), (String, String, String)> {
    let w = &want.readback;
    if k.frame && w.frame != g.frame {
        return Err(("frame".into(), w.frame.to_string(), g.frame.to_string()));
    }
    if k.lat_lon && (w.x != g.x || w.y != g.y) {
        return Err((
            "lat/lon (degE7)".into(),
            format!("{},{}", w.x, w.y),
            format!("{},{}", g.x, g.y),
        ));
    }
    for i in 0..4 {
        if k.params[i] && !same_f32(w.params[i], g.params[i], want.param_tolerance[i]) {
            return Err((
                format!("param{}", i + 1),
                w.params[i].to_string(),
                g.params[i].to_string(),
            ));
        }
    }
    if k.alt && !same_f32(w.z, g.z, want.alt_tolerance_m) {
        return Err((
            "altitude".into(),
            format!("{} m", w.z),
            format!("{} m", g.z),
        ));
    }
    Ok(())
}

/// Compares what was sent with what was read back, item by item, as `ap` stores items: the
/// expected read-back is [`store`]`(sent)`, compared on the fields `ap` keeps, at its precision
/// (see [`Stored`]). ArduPilot's home (mission seq 0) is compared by command only: ArduPilot
/// returns its own home there. [`Autopilot::Generic`]: see the module doc. Returns a description
/// of the first difference ("mission item 3: param2 expected 2, read back 0").
pub fn compare(sent: &[ItemInt], got: &[ItemInt], ap: Autopilot) -> Result<(), String> {
    compare_with(sent, got, ap, false)
}

/// [`compare`] on every field, kept or not: the read-back must be exactly what the model says
/// the vehicle returns. For testing fake vehicles against the model (`upload
/// --strict-readback`); never right against a real vehicle, whose defaults may differ.
pub fn compare_strict(sent: &[ItemInt], got: &[ItemInt], ap: Autopilot) -> Result<(), String> {
    compare_with(sent, got, ap, true)
}

fn compare_with(
    sent: &[ItemInt],
    got: &[ItemInt],
    ap: Autopilot,
    strict: bool,
) -> Result<(), String> {
    if sent.len() != got.len() {
        return Err(format!(
            "vehicle holds {} items, {} were sent",
            got.len(),
            sent.len()
        ));
    }
    for (s, g) in sent.iter().zip(got) {
        let what = format!("{} item {}", s.mission_type, s.seq);
        if s.command != g.command {
            return Err(format!(
                "{what}: command sent {}, read back {}",
                s.command, g.command
            ));
        }
        let home = ap.has_home_item() && s.mission_type == MissionType::Mission && s.seq == 0;
        let diff = match ap {
            _ if home && !strict => Ok(()),
            Autopilot::Generic => compare_generic(s, g).map_err(|(f, a, b)| (f, a, b, "sent")),
            _ => {
                let want = store(s, ap).map_err(|r| {
                    format!(
                        "{what}: {ap} would have refused it (MAV_MISSION_{}: {}), yet it holds it",
                        super::proto::result_name(r.result as u8),
                        r.why
                    )
                })?;
                let fields = match (strict, home) {
                    (false, _) => want.kept,
                    // The vehicle's own home position is not ours to predict.
                    (true, true) => Kept {
                        lat_lon: false,
                        alt: false,
                        ..Kept::ALL
                    },
                    (true, false) => Kept::ALL,
                };
                compare_modelled(&want, g, fields).map_err(|(f, a, b)| (f, a, b, "expected"))
            }
        };
        if let Err((field, a, b, verb)) = diff {
            return Err(format!("{what}: {field} {verb} {a}, read back {b}"));
        }
    }
    Ok(())
}

/// A field the user set that `ap` drops or stores differently, once per (command, field).
#[derive(Debug, Clone, PartialEq)]
pub struct Note {
    /// MAV_CMD.
    pub command: u16,
    /// "param2", "altitude", ...
    pub field: &'static str,
    /// Items concerned.
    pub count: usize,
    /// An example: what was sent.
    pub sent: f32,
    /// What the vehicle keeps of it (None: dropped).
    pub kept: Option<f32>,
    /// Which vehicle parameter governs the behaviour instead, if any.
    pub governed_by: Option<&'static str>,
}

impl std::fmt::Display for Note {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let name = cmd::name(self.command);
        let items = if self.count == 1 { "item" } else { "items" };
        match self.kept {
            None => write!(
                f,
                "{name} {} ({} on {} {items}) is not stored by the vehicle",
                self.field, self.sent, self.count
            )?,
            Some(k) => write!(
                f,
                "{name} {} is stored as {k} (sent {}; {} {items})",
                self.field, self.sent, self.count
            )?,
        }
        if let Some(p) = self.governed_by {
            write!(f, "; {p}")?;
        }
        Ok(())
    }
}

/// The fields of `items` the user set (non-zero, not NaN) that `ap` does not keep, or keeps
/// changed by more than a centimetre / 0.01 (e.g. a hold time in whole seconds, a rally
/// altitude in whole metres), one [`Note`] per (command, field). Items `ap` refuses are left to
/// [`check`]; ArduPilot's home item is its own.
pub fn notes(items: &[ItemInt], ap: Autopilot) -> Vec<Note> {
    let mut out: Vec<Note> = Vec::new();
    let mut add = |it: &ItemInt, field: &'static str, sent: f32, kept: Option<f32>| {
        if let Some(n) = out
            .iter_mut()
            .find(|n| n.command == it.command && n.field == field)
        {
            n.count += 1;
            return;
        }
        out.push(Note {
            command: it.command,
            field,
            count: 1,
            sent,
            kept,
            governed_by: match ap {
                Autopilot::ArduPilot => ardupilot::governed_by(it.command, field),
                Autopilot::Px4 => px4::governed_by(it.command, field),
                Autopilot::Generic => None,
            },
        });
    };
    const PARAM: [&str; 4] = ["param1", "param2", "param3", "param4"];
    for it in items {
        if ap.has_home_item() && it.mission_type == MissionType::Mission && it.seq == 0 {
            continue;
        }
        let Ok(st) = store(it, ap) else { continue };
        for (k, field) in PARAM.into_iter().enumerate() {
            let p = it.params[k];
            if p == 0.0 || p.is_nan() {
                continue;
            }
            let back = st.readback.params[k];
            if !st.kept.params[k] {
                add(it, field, p, None);
            } else if (back - p).abs() > 0.01 + st.param_tolerance[k] {
                add(it, field, p, Some(back));
            }
        }
        if st.kept.alt && (st.readback.z - it.z).abs() > 0.0101 {
            add(it, "altitude", it.z, Some(st.readback.z));
        }
    }
    out
}

/// One item for the models' tests: seq 1, autocontinue, at 1.27 N 103.8 E.
#[cfg(test)]
pub(crate) fn test_item(
    ty: MissionType,
    command: u16,
    frame: u8,
    params: [f32; 4],
    z: f32,
) -> ItemInt {
    ItemInt {
        seq: 1,
        frame,
        command,
        current: 0,
        autocontinue: 1,
        params,
        x: 12_700_000,
        y: 1_038_000_000,
        z,
        mission_type: ty,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::proto::{fence_items, mission_items, rally_items, tests::sample_mission};

    #[test]
    fn generic_keeps_todays_strict_comparison() {
        let m = sample_mission(6);
        let sent = mission_items(&m, Autopilot::Generic).unwrap();
        let mut got = sent.clone();
        for g in &mut got {
            g.frame = non_int_frame(g.frame);
            g.z = ((g.z as f64 * 100.0).trunc() / 100.0) as f32;
        }
        compare(&sent, &got, Autopilot::Generic).unwrap();
        got[2].params[1] = 0.0;
        let e = compare(&sent, &got, Autopilot::Generic).unwrap_err();
        assert_eq!(e, "mission item 2: param2 sent 2, read back 0");
        assert!(compare(&sent, &got[1..], Autopilot::Generic).is_err());
    }

    #[test]
    fn compare_names_the_first_difference_and_skips_ardupilots_home() {
        let m = sample_mission(6);
        let ap = Autopilot::ArduPilot;
        let sent = mission_items(&m, ap).unwrap();
        let mut got: Vec<ItemInt> = sent
            .iter()
            .map(|s| store(s, ap).unwrap().readback)
            .collect();
        got[0].x += 100; // ArduPilot's own home
        compare(&sent, &got, ap).unwrap();
        got[3].y += 1;
        let e = compare(&sent, &got, ap).unwrap_err();
        assert!(
            e.starts_with("mission item 3: lat/lon (degE7) expected"),
            "{e}"
        );
        got[3].y -= 1;
        got[1].command = cmd::NAV_WAYPOINT;
        let e = compare(&sent, &got, ap).unwrap_err();
        assert_eq!(e, "mission item 1: command sent 22, read back 16");
    }

    #[test]
    fn notes_name_dropped_fields_once_per_command() {
        let m = sample_mission(6);
        let items = mission_items(&m, Autopilot::ArduPilot).unwrap();
        let n = notes(&items, Autopilot::ArduPilot);
        assert_eq!(n.len(), 1, "{n:?}");
        assert_eq!((n[0].command, n[0].field, n[0].count), (16, "param2", 4));
        let text = n[0].to_string();
        assert!(text.contains("WPNAV_RADIUS"), "{text}");
        assert!(notes(&mission_items(&m, Autopilot::Px4).unwrap(), Autopilot::Px4).is_empty());
        assert!(notes(&fence_items(&m, Autopilot::Px4).unwrap(), Autopilot::Px4).is_empty());
        // ArduPilot keeps rally altitudes in whole metres.
        let mut r = m.clone();
        r.rally[0].alt_m = 40.7;
        let n = notes(
            &rally_items(&r, Autopilot::ArduPilot).unwrap(),
            Autopilot::ArduPilot,
        );
        assert_eq!(n.len(), 1);
        assert_eq!(n[0].kept, Some(40.0));
    }

    #[test]
    fn check_refuses_what_the_autopilot_would_refuse_before_any_io() {
        let m = sample_mission(4);
        let mut items = mission_items(&m, Autopilot::ArduPilot).unwrap();
        check(&items, Autopilot::ArduPilot).unwrap();
        items[2].command = cmd::DO_CHANGE_SPEED;
        items[2].params = [1.0, 8.0, -1.0, f32::NAN];
        let e = check(&items, Autopilot::ArduPilot).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        let text = e.to_string();
        assert!(
            text.contains("mission item 2 (DO_CHANGE_SPEED)")
                && text.contains("MAV_MISSION_INVALID_PARAM4"),
            "{text}"
        );
        check(&items, Autopilot::Px4).unwrap();
    }
}
