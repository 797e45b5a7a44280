//! The flight-time model against a real ArduCopter SITL flight of the default mission
//! (`tests/data/sitl-tracks/paper-6km/`, see its README): the whole airborne time within 10 %,
//! and leg by leg against the MISSION_ITEM_REACHED times.
//!
//! Airborne time from the track (10 Hz GLOBAL_POSITION_INT): lift-off is the first time the
//! altitude above home rises [`GROUND_MARGIN_M`] above where the vehicle stood at arming (the
//! mean of the first second of samples), touchdown the first time after the last waypoint is
//! reached that it comes back within [`GROUND_MARGIN_M`] of where it stands after landing (the
//! mean of the last second); both interpolated linearly between samples.

use super::{estimate, Autopilot, FlightEstimate, NavParams};
use crate::export::plan_file::read_plan;
use crate::mission::Mission;

/// Height above the standing altitude that counts as airborne, m.
const GROUND_MARGIN_M: f64 = 0.2;

fn data(name: &str) -> String {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/sitl-tracks/paper-6km")
        .join(name);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// (time s, altitude above home m) per track sample.
fn track() -> Vec<(f64, f64)> {
    let text = data("track.csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (t, alt) = (col("time_boot_ms"), col("relative_alt_mm"));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[t].parse::<f64>().unwrap() / 1000.0,
                f[alt].parse::<f64>().unwrap() / 1000.0,
            )
        })
        .collect()
}

/// (seq, time s) per MISSION_ITEM_REACHED.
fn reached() -> Vec<(usize, f64)> {
    let v: serde_json::Value = serde_json::from_str(&data("reached.json")).unwrap();
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| {
            (
                r["seq"].as_u64().unwrap() as usize,
                r["time_boot_ms"].as_f64().unwrap() / 1000.0,
            )
        })
        .collect()
}

/// Time at which `alt` first crosses `level` going up (`rising`) or down, from sample `from`.
fn crossing(tr: &[(f64, f64)], from: usize, level: f64, rising: bool) -> f64 {
    for w in tr[from..].windows(2) {
        let ((t0, a0), (t1, a1)) = (w[0], w[1]);
        let crossed = if rising {
            a0 < level && a1 >= level
        } else {
            a0 > level && a1 <= level
        };
        if crossed {
            return t0 + (t1 - t0) * (level - a0) / (a1 - a0);
        }
    }
    panic!("the track never crosses {level} m");
}

/// Lift-off and touchdown times, s since boot.
fn airborne(tr: &[(f64, f64)], last_reached_s: f64) -> (f64, f64) {
    let mean = |s: &[(f64, f64)]| s.iter().map(|x| x.1).sum::<f64>() / s.len() as f64;
    let start = mean(&tr[..10]);
    let end = mean(&tr[tr.len() - 10..]);
    let liftoff = crossing(tr, 0, start + GROUND_MARGIN_M, true);
    let after = tr.iter().position(|x| x.0 >= last_reached_s).unwrap();
    let touchdown = crossing(tr, after, end + GROUND_MARGIN_M, false);
    (liftoff, touchdown)
}

fn flown() -> Mission {
    read_plan(&data("flown.plan")).expect("flown.plan reads")
}

fn ardupilot_estimate() -> FlightEstimate {
    estimate(&flown(), Autopilot::ArduPilot, &NavParams::default()).unwrap()
}

/// The recorded airborne time, s, and the recorded item times relative to lift-off.
fn recorded() -> (f64, Vec<(usize, f64)>) {
    let tr = track();
    let r = reached();
    let (up, down) = airborne(&tr, r.last().unwrap().1);
    (down - up, r.iter().map(|&(seq, t)| (seq, t - up)).collect())
}

#[test]
fn recorded_airborne_time() {
    let (airborne_s, _) = recorded();
    // The 1 082 s; our thresholds give a second or two more.
    assert!((1080.0..1088.0).contains(&airborne_s), "{airborne_s}");
}

#[test]
fn estimate_is_within_10_percent_of_the_recorded_flight() {
    let (airborne_s, _) = recorded();
    let e = ardupilot_estimate();
    let err = (e.airborne_s - airborne_s) / airborne_s;
    eprintln!(
        "recorded {airborne_s:.1} s, estimated {:.1} s ({:+.2} %)",
        e.airborne_s,
        100.0 * err
    );
    assert!(err.abs() <= 0.10, "{:.1} vs {airborne_s:.1}", e.airborne_s);
    // The old distance / cruise-speed estimate (885 s) must fail the same test.
    let m = flown();
    let cruise_only = 8853.0 / m.cruise_speed_mps;
    assert!(((cruise_only - airborne_s) / airborne_s).abs() > 0.10);
}

#[test]
fn estimate_per_leg_against_mission_item_reached() {
    let (airborne_s, rec) = recorded();
    let e = ardupilot_estimate();
    // ArduPilot's seq is the item index + 1 (seq 0 is home).
    let mut errors = Vec::new();
    let mut prev = (0.0, 0.0); // (recorded, estimated) time of the previous event
    for &(seq, t_rec) in &rec {
        let item = e.items.iter().find(|i| i.index + 1 == seq).unwrap();
        let leg_rec = t_rec - prev.0;
        let leg_est = item.reached_s - prev.1;
        errors.push((seq, leg_rec, leg_est - leg_rec));
        prev = (t_rec, item.reached_s);
    }
    // The landing: last waypoint to touchdown.
    let land = e.items.last().unwrap();
    errors.push((
        land.index + 1,
        airborne_s - prev.0,
        (land.reached_s - prev.1) - (airborne_s - prev.0),
    ));
    let mut abs: Vec<f64> = errors.iter().map(|e| e.2.abs()).collect();
    abs.sort_by(f64::total_cmp);
    let pct = |q: f64| abs[((abs.len() - 1) as f64 * q).round() as usize];
    eprintln!("item  recorded_s  error_s");
    for (seq, rec, err) in &errors {
        eprintln!("{seq:>4}  {rec:>10.1}  {err:>+7.2}");
    }
    eprintln!(
        "per-leg |error|: median {:.2} s, 90th percentile {:.2} s, max {:.2} s; sum of errors {:+.1} s",
        pct(0.5),
        pct(0.9),
        pct(1.0),
        errors.iter().map(|e| e.2).sum::<f64>()
    );
    // Physically right leg by leg, not only in total.
    assert!(pct(0.5) < 1.0, "median {}", pct(0.5));
    assert!(pct(0.9) < 2.0, "90th percentile {}", pct(0.9));
    assert!(pct(1.0) < 3.0, "max {}", pct(1.0));
}

/// PX4 has no recorded track here, only issue 11's report that this same mission flew 1 924 s
/// airborne on PX4 SITL (SIH quadrotor, default parameters, no DO_CHANGE_SPEED: 5 m/s cruise,
/// a stop at every waypoint where the altitude changes). A reported total, not a track: the
/// check is looser than the ArduPilot one and leg times are not compared.
#[test]
fn px4_estimate_against_the_reported_px4_flight() {
    let e = estimate(&flown(), Autopilot::Px4, &NavParams::default()).unwrap();
    let reported_s = 1924.0;
    assert!(
        ((e.airborne_s - reported_s) / reported_s).abs() <= 0.10,
        "{}",
        e.airborne_s
    );
    // Flying it at PX4's 5 m/s instead of ArduCopter's 10 m/s: much longer than ArduPilot.
    assert!(e.airborne_s > 1.6 * ardupilot_estimate().airborne_s);
}
