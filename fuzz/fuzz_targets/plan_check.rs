//! `.plan` reader + the safety checker (`riskroute check`). Invariants: a plan that `read_plan`
//! accepts and `check_mission(&m, None)` passes really satisfies the rules — re-checked here
//! independently of the checker's code (its own point-in-polygon, its own ceiling arithmetic):
//! ceiling in (0, 120]; NAV_TAKEOFF first, NAV_LAND/RTL last; every positional item finite, at or
//! below the ceiling (relative/terrain: the altitude; AMSL: altitude − home), inside every
//! inclusion polygon and not strictly inside any exclusion polygon. And an accepted plan writes
//! back to a plan that reads to the same mission.
#![no_main]

use libfuzzer_sys::fuzz_target;
use riskroute::export::plan_file::{read_plan, to_plan_json};
use riskroute::mission::check::check_mission;
use riskroute::mission::{cmd, AltFrame, Mission};

/// Where a point lies relative to a polygon (lat/lon as planar x = lon, y = lat).
#[derive(Debug, PartialEq)]
enum Pos {
    Inside,
    Outside,
    /// On (or within 1e-9° of) the boundary: either answer is defensible; not asserted.
    Boundary,
}

fn locate(p: (f64, f64), verts: &[(f64, f64)]) -> Pos {
    let (px, py) = (p.1, p.0);
    let n = verts.len();
    let mut inside = false;
    for k in 0..n {
        let (ay, ax) = verts[k];
        let (by, bx) = verts[(k + 1) % n];
        // Distance from p to the edge a–b.
        let (dx, dy) = (bx - ax, by - ay);
        let len2 = dx * dx + dy * dy;
        let t = if len2 > 0.0 {
            (((px - ax) * dx + (py - ay) * dy) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (cx, cy) = (ax + t * dx - px, ay + t * dy - py);
        if (cx * cx + cy * cy).sqrt() <= 1e-9 {
            return Pos::Boundary;
        }
        // Even–odd crossing of the ray to +x.
        if (ay > py) != (by > py) {
            let x = ax + (py - ay) / (by - ay) * (bx - ax);
            if x > px {
                inside = !inside;
            }
        }
    }
    if inside {
        Pos::Inside
    } else {
        Pos::Outside
    }
}

fn verify(m: &Mission) {
    assert!(
        m.ceiling_m.is_finite() && m.ceiling_m > 0.0 && m.ceiling_m <= 120.0,
        "ceiling {}",
        m.ceiling_m
    );
    let n = m.items.len();
    assert!(n >= 3, "{n} items");
    assert_eq!(m.items[0].command, cmd::NAV_TAKEOFF);
    assert!(matches!(
        m.items[n - 1].command,
        cmd::NAV_LAND | cmd::NAV_RETURN_TO_LAUNCH
    ));
    assert!(m.items.iter().any(|i| i.command == cmd::NAV_WAYPOINT));
    let fence_ok = m.fence.iter().any(|f| f.inclusion);
    assert!(fence_ok, "no inclusion fence");
    for (idx, it) in m.items.iter().enumerate() {
        if !it.has_position() {
            continue;
        }
        assert!(
            it.lat_deg.is_finite() && it.lon_deg.is_finite() && it.alt_m.is_finite(),
            "item {idx}: {it:?}"
        );
        let h = match AltFrame::from_mav_frame(it.frame) {
            Some(AltFrame::Relative) | Some(AltFrame::Terrain) => it.alt_m,
            Some(AltFrame::Amsl) => it.alt_m - m.home.alt_m,
            None => panic!("item {idx}: positional item in frame {}", it.frame),
        };
        assert_eq!(AltFrame::from_mav_frame(it.frame), Some(m.frame));
        assert!(
            h <= m.ceiling_m,
            "item {idx}: {h} m above the reference, ceiling {}",
            m.ceiling_m
        );
        for (fi, f) in m.fence.iter().enumerate() {
            let pos = locate((it.lat_deg, it.lon_deg), &f.vertices);
            if f.inclusion {
                assert_ne!(
                    pos,
                    Pos::Outside,
                    "item {idx} outside inclusion polygon {fi}"
                );
            } else {
                assert_ne!(pos, Pos::Inside, "item {idx} inside exclusion polygon {fi}");
            }
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let m = match read_plan(text) {
        Ok(m) => m,
        Err(e) => {
            assert!(!e.to_string().contains('\n'), "{e:?}");
            return;
        }
    };
    // Whatever the checker says, it must not panic, and its messages are one line each.
    match check_mission(&m, None) {
        Ok(()) => {
            verify(&m);
            let again = read_plan(&to_plan_json(&m)).expect("a written plan reads back");
            assert!(again.same_as(&m), "round trip changed the mission");
            assert_eq!(check_mission(&again, None), Ok(()));
        }
        Err(v) => {
            assert!(!v.is_empty());
            for x in v {
                assert!(!x.to_string().contains('\n'), "{x}");
            }
        }
    }
});
