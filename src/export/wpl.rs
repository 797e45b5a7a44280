//! `QGC WPL 110` `.waypoints` files, as pymavlink's `mavwp` and MAVProxy load them
//! (PROTOCOLS.md §4, https://mavlink.io/en/file_formats/).
//!
//! `QGC WPL 110` header, then one line per item, 12 tab-separated fields:
//! `INDEX CURRENT FRAME COMMAND P1 P2 P3 P4 LAT LON ALT AUTOCONTINUE`. Line 0 is home (current 1,
//! frame 0, NAV_WAYPOINT, altitude AMSL), as ArduPilot stores it; mission item *n* (1-based, the
//! `.plan` `doJumpId`) is line *n*. Latitude/longitude are written with 10 decimals (~11 µm),
//! altitudes with 6, params in Rust's shortest round-trip form; a NaN param is written `nan`,
//! which is what pymavlink's own `save()` (`%f`) writes and what Python's `float()` reads.

use crate::geo::LatLonAlt;
use crate::mission::{cmd, Mission, MissionItem};
use thiserror::Error;

/// Decimals for latitude and longitude.
pub const LATLON_DECIMALS: usize = 10;

fn param(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else {
        format!("{x}")
    }
}

/// The mission as a `QGC WPL 110` document (trailing newline).
pub fn to_waypoints(m: &Mission) -> String {
    let mut s = String::from("QGC WPL 110\n");
    let h = m.home;
    s.push_str(&format!(
        "0\t1\t0\t{}\t0\t0\t0\t0\t{:.d$}\t{:.d$}\t{:.6}\t1\n",
        cmd::NAV_WAYPOINT,
        h.lat_deg,
        h.lon_deg,
        h.alt_m,
        d = LATLON_DECIMALS
    ));
    for (n, it) in m.items.iter().enumerate() {
        s.push_str(&format!(
            "{}\t0\t{}\t{}\t{}\t{}\t{}\t{}\t{:.d$}\t{:.d$}\t{:.6}\t{}\n",
            n + 1,
            it.frame,
            it.command,
            param(it.params[0]),
            param(it.params[1]),
            param(it.params[2]),
            param(it.params[3]),
            it.lat_deg,
            it.lon_deg,
            it.alt_m,
            u8::from(it.autocontinue),
            d = LATLON_DECIMALS
        ));
    }
    s
}

/// A malformed `.waypoints` file.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("line {line}: {message}")]
pub struct WplError {
    /// 1-based line number in the file.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

/// Read a `QGC WPL 110` document back: (home, items). Like pymavlink: `#` lines are skipped,
/// fields split on any whitespace, exactly 12 per line, indices 0, 1, 2… in order.
pub fn read_waypoints(text: &str) -> Result<(LatLonAlt, Vec<MissionItem>), WplError> {
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, l)) if l.trim() == "QGC WPL 110" => {}
        _ => {
            return Err(WplError {
                line: 1,
                message: "expected the header \"QGC WPL 110\"".into(),
            })
        }
    }
    let mut home = None;
    let mut items = Vec::new();
    for (n, l) in lines {
        let line = n + 1;
        let l = l.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let f: Vec<&str> = l.split_whitespace().collect();
        if f.len() != 12 {
            return Err(WplError {
                line,
                message: format!("expected 12 fields, got {}", f.len()),
            });
        }
        let int = |k: usize| {
            f[k].parse::<u64>().map_err(|_| WplError {
                line,
                message: format!("field {} ({:?}) is not an integer", k + 1, f[k]),
            })
        };
        let flt = |k: usize| {
            f[k].parse::<f64>().map_err(|_| WplError {
                line,
                message: format!("field {} ({:?}) is not a number", k + 1, f[k]),
            })
        };
        let idx = int(0)? as usize;
        let expect = items.len() + usize::from(home.is_some());
        if idx != expect {
            return Err(WplError {
                line,
                message: format!("index {idx}, expected {expect}"),
            });
        }
        let item = MissionItem {
            command: int(3)? as u16,
            frame: int(2)? as u8,
            params: [flt(4)?, flt(5)?, flt(6)?, flt(7)?],
            lat_deg: flt(8)?,
            lon_deg: flt(9)?,
            alt_m: flt(10)?,
            autocontinue: int(11)? != 0,
        };
        if home.is_none() {
            home = Some(LatLonAlt {
                lat_deg: item.lat_deg,
                lon_deg: item.lon_deg,
                alt_m: item.alt_m,
            });
        } else {
            items.push(item);
        }
    }
    let home = home.ok_or(WplError {
        line: 1,
        message: "no home line (index 0)".into(),
    })?;
    Ok((home, items))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::tests::sample_mission;

    #[test]
    fn format_and_round_trip() {
        let m = sample_mission();
        let text = to_waypoints(&m);
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("QGC WPL 110"));
        let home: Vec<&str> = lines.next().unwrap().split('\t').collect();
        assert_eq!(home.len(), 12);
        assert_eq!(&home[..4], &["0", "1", "0", "16"]);
        assert_eq!(home[8].split('.').nth(1).unwrap().len(), 10);
        for l in lines {
            assert_eq!(l.split('\t').count(), 12, "{l}");
        }
        let (h, items) = read_waypoints(&text).unwrap();
        assert!(
            (h.lat_deg - m.home.lat_deg).abs() < 1e-10 && (h.alt_m - m.home.alt_m).abs() < 1e-6
        );
        assert_eq!(items.len(), m.items.len());
        for (a, b) in items.iter().zip(&m.items) {
            assert_eq!(
                (a.command, a.frame, a.autocontinue),
                (b.command, b.frame, b.autocontinue)
            );
            for (x, y) in a.params.iter().zip(&b.params) {
                assert!(x == y || (x.is_nan() && y.is_nan()), "{x} {y}");
            }
            assert!((a.lat_deg - b.lat_deg).abs() < 1e-10 && (a.lon_deg - b.lon_deg).abs() < 1e-10);
            assert!((a.alt_m - b.alt_m).abs() < 1e-6);
        }
        assert!(text.contains("\tnan\t"));
    }

    #[test]
    fn bad_files_are_refused() {
        assert!(read_waypoints("QGC WPL 100\n").is_err());
        let e = read_waypoints("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\n").unwrap_err();
        assert_eq!(e.to_string(), "line 2: expected 12 fields, got 10");
    }
}
