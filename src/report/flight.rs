//! The flight as the report shows it: every mission item with its numbers (position, altitude
//! and frame, height above ground, distance and time from takeoff, the risk around it) and the
//! altitude profile along the flown legs with the buildings under them.
//!
//! Geometry of the flight, as `mission::check` flies it: the takeoff climbs from the ground at
//! home to its altitude; straight legs join consecutive positional items; the NAV_LAND leg flies
//! at the previous height to the landing point and descends there. Distances are horizontal
//! along the legs; the time without a flight-time estimate is the 3-D length flown (climb and
//! descent included) over the mission's cruise speed — no acceleration, turn or climb-rate model,
//! and labelled so.

use super::inputs::PlanFolder;
use crate::grid::GridSpec;
use crate::mission::{cmd, AltFrame};
use crate::risk::build::columns_overlapping;
use serde::Serialize;

/// Risk of the voxels around an item (from the full-precision `.npy` arrays).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RiskAround {
    /// The item's voxel: (i, j, k).
    pub voxel: [usize; 3],
    /// Its C_total (None for an obstacle voxel).
    pub total: Option<f64>,
    /// Its C_r_f, expected fatalities per flight hour.
    pub fatality: f64,
    /// Its C_r_pd.
    pub property: f64,
    /// Its C_r_n.
    pub noise: f64,
    /// Highest C_total of the free voxels of the 3 × 3 × 3 block around it.
    pub max_total_around: f64,
    /// Mean C_total of those voxels.
    pub mean_total_around: f64,
    /// Obstacle voxels in that block.
    pub obstacles_around: usize,
}

/// One mission item.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Item {
    /// 1-based item number (QGC's doJumpId; ArduPilot's mission seq, home being 0).
    pub seq: usize,
    /// MAV_CMD.
    pub command: u16,
    /// MAV_CMD name.
    pub command_name: String,
    /// True for items drawn on the map.
    pub has_position: bool,
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Altitude in the item's frame, metres.
    pub alt_m: f64,
    /// The frame's name (`relative`, `terrain`, `amsl`, or `mission` for items without a
    /// position).
    pub frame: String,
    /// Local metres east of the grid's south-west corner.
    pub x_m: f64,
    /// Local metres north.
    pub y_m: f64,
    /// Height above the ground of its column, metres.
    pub agl_m: Option<f64>,
    /// Where `agl_m` comes from.
    pub agl_source: &'static str,
    /// Horizontal distance from takeoff along the legs, metres.
    pub distance_m: Option<f64>,
    /// Time from takeoff, seconds (see `Flight::time_source`).
    pub time_s: Option<f64>,
    /// Risk around it.
    pub risk: Option<RiskAround>,
}

/// The items, the profile and how times were found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Flight {
    /// Every mission item, in order.
    pub items: Vec<Item>,
    /// `estimate` (path.json's flight_time) or `cruise`.
    pub time_source: &'static str,
    /// Short text for the time source (`at cruise speed 10 m/s`).
    pub time_label: String,
    /// How the times were found, one sentence.
    pub time_note: String,
    /// The mission's cruise speed, m/s.
    pub cruise_speed_mps: f64,
    /// Profile vertices (distance m, height above ground m), the climb and descent included.
    pub profile: Vec<[f64; 2]>,
    /// Buildings under the legs: (from m, to m, height m) runs of one column each.
    pub buildings: Vec<[f64; 3]>,
}

const AGL_FROM_ALT: &str = "from the item's altitude";
const AGL_PLANNED: &str =
    "planned: its voxel layer's centroid above the column's ground (the folder has no terrain raster)";

fn column_of(g: &GridSpec, x: f64, y: f64) -> (usize, usize) {
    let c = |v: f64, n: usize| ((v / g.l_xy_m).floor().max(0.0) as usize).min(n - 1);
    (c(x, g.nx), c(y, g.ny))
}

fn risk_around(f: &PlanFolder, v: [usize; 3]) -> RiskAround {
    let g = f.risk.grid();
    let a = &f.arrays;
    let idx = |i: usize, j: usize, k: usize| (k * g.ny + j) * g.nx + i;
    let (mut max, mut sum, mut n, mut obst) = (0.0f64, 0.0, 0usize, 0usize);
    for k in v[2].saturating_sub(1)..=(v[2] + 1).min(g.nz - 1) {
        for j in v[1].saturating_sub(1)..=(v[1] + 1).min(g.ny - 1) {
            for i in v[0].saturating_sub(1)..=(v[0] + 1).min(g.nx - 1) {
                let c = idx(i, j, k);
                if a.obstacle[c] {
                    obst += 1;
                } else {
                    max = max.max(a.total[c]);
                    sum += a.total[c];
                    n += 1;
                }
            }
        }
    }
    let c = idx(v[0], v[1], v[2]);
    RiskAround {
        voxel: v,
        total: (!a.obstacle[c]).then_some(a.total[c]),
        fatality: a.fatality[c],
        property: a.property[c],
        noise: a.noise[c],
        max_total_around: max,
        mean_total_around: if n > 0 { sum / n as f64 } else { 0.0 },
        obstacles_around: obst,
    }
}

/// Tallest building per column (metres; 0 where none).
fn building_heights(f: &PlanFolder) -> Vec<f64> {
    let g = f.risk.grid();
    let mut h = vec![0.0f64; g.columns()];
    for b in &f.city.buildings {
        for (i, j) in columns_overlapping(&g, &b.footprint) {
            let c = j * g.nx + i;
            h[c] = h[c].max(b.height_m);
        }
    }
    h
}

/// Build the items and the profile.
pub fn flight(f: &PlanFolder) -> Flight {
    let g = f.risk.grid();
    let m = &f.mission;
    let frame = f.risk.frame();
    let ground0 = f.risk.origin.ground_alt_m_amsl;
    let wps = f.path.waypoints.clone().unwrap_or_default();
    let first_wp_agl = wps.first().map(|v| g.layer_altitude(v[2]));
    let mut next_wp = 0usize;
    let mut items = Vec::with_capacity(m.items.len());
    for (n, it) in m.items.iter().enumerate() {
        let pos = it.has_position();
        let (x, y) = if pos {
            frame.lonlat_to_local(it.lon_deg, it.lat_deg)
        } else {
            (f64::NAN, f64::NAN)
        };
        let planned = match it.command {
            cmd::NAV_WAYPOINT => {
                next_wp += 1;
                wps.get(next_wp - 1).map(|v| g.layer_altitude(v[2]))
            }
            cmd::NAV_TAKEOFF => first_wp_agl,
            cmd::NAV_LAND => Some(0.0),
            _ => None,
        };
        let (agl, src) = if !pos {
            (None, "")
        } else if AltFrame::from_mav_frame(it.frame) == Some(AltFrame::Terrain) {
            (Some(it.alt_m), AGL_FROM_ALT)
        } else if !f.risk.city.terrain {
            (m.item_amsl(it).map(|a| a - ground0), AGL_FROM_ALT)
        } else {
            (planned, AGL_PLANNED)
        };
        let risk = match (pos, agl) {
            (true, Some(h)) if x.is_finite() && y.is_finite() => {
                let (i, j) = column_of(&g, x, y);
                let k = ((h / g.l_z_m).floor().max(0.0) as usize).min(g.nz - 1);
                Some(risk_around(f, [i, j, k]))
            }
            _ => None,
        };
        items.push(Item {
            seq: n + 1,
            command: it.command,
            command_name: cmd::name(it.command).into_owned(),
            has_position: pos,
            lat_deg: it.lat_deg,
            lon_deg: it.lon_deg,
            alt_m: it.alt_m,
            frame: AltFrame::from_mav_frame(it.frame)
                .map(|fr| fr.name().to_string())
                .unwrap_or_else(|| "mission".into()),
            x_m: if pos { x } else { 0.0 },
            y_m: if pos { y } else { 0.0 },
            agl_m: agl,
            agl_source: src,
            distance_m: None,
            time_s: None,
            risk,
        });
    }
    // Distances, 3-D lengths and the profile along the positional items.
    let heights = building_heights(f);
    let mut profile = Vec::new();
    let mut buildings: Vec<[f64; 3]> = Vec::new();
    let (mut d, mut len3) = (0.0f64, 0.0f64);
    let mut prev: Option<(f64, f64, f64)> = None;
    let mut lengths = vec![None; items.len()];
    for (n, it) in items.iter_mut().enumerate() {
        let Some(h) = it.agl_m.filter(|_| it.has_position) else {
            continue;
        };
        match prev {
            None => {
                // Takeoff: the climb from the ground at home.
                profile.push([0.0, 0.0]);
                len3 += h;
            }
            Some((px, py, ph)) => {
                let leg = (it.x_m - px).hypot(it.y_m - py);
                let steps = ((leg / (g.l_xy_m / 4.0)).ceil() as usize).max(1);
                for s in 0..steps {
                    let t = (s as f64 + 0.5) / steps as f64;
                    let (i, j) = column_of(&g, px + (it.x_m - px) * t, py + (it.y_m - py) * t);
                    let hb = heights[j * g.nx + i];
                    let (d0, d1) = (
                        d + leg * s as f64 / steps as f64,
                        d + leg * (s + 1) as f64 / steps as f64,
                    );
                    match buildings.last_mut() {
                        Some(last) if last[2] == hb && (last[1] - d0).abs() < 1e-9 => last[1] = d1,
                        _ => buildings.push([d0, d1, hb]),
                    }
                }
                d += leg;
                if it.command == cmd::NAV_LAND {
                    profile.push([d, ph]);
                    len3 += leg + ph;
                } else {
                    len3 += leg.hypot(h - ph);
                }
            }
        }
        profile.push([d, h]);
        it.distance_m = Some(d);
        lengths[n] = Some(len3);
        prev = Some((it.x_m, it.y_m, h));
    }
    buildings.retain(|b| b[2] > 0.0);
    let cruise = m.cruise_speed_mps;
    let estimate = f.path.flight_time.as_ref();
    let (time_source, time_label, time_note) = match estimate {
        Some(e) => {
            let model = format!(" ({} model)", e.autopilot.name());
            (
                "estimate",
                format!("estimated{model}"),
                format!("times from the flight-time estimate{model} in path.json"),
            )
        }
        None => (
            "cruise",
            format!("at cruise speed {cruise} m/s"),
            format!("times are the 3-D length flown (climb and descent included) over the cruise speed {cruise} m/s, with no acceleration, turn or climb-rate model"),
        ),
    };
    for (n, it) in items.iter_mut().enumerate() {
        it.time_s = match estimate {
            Some(e) => e
                .items
                .iter()
                .find(|t| t.index + 1 == it.seq)
                .map(|t| t.reached_s),
            None => lengths[n].filter(|_| cruise > 0.0).map(|l| l / cruise),
        };
    }
    Flight {
        items,
        time_source,
        time_label,
        time_note,
        cruise_speed_mps: cruise,
        profile,
        buildings,
    }
}
