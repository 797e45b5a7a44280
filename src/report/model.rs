//! The data the report embeds (one JSON block, `<script type="application/json"
//! id="report-data">`): everything the page draws, in local metres of the grid, and the numbers
//! it shows.

use super::basemap::{basemap, dm, Basemap};
use super::flight::{flight, Flight};
use super::inputs::PlanFolder;
use super::layers::{self, Layer, Pooling};
use super::safety::{self, SafetyOutcome};
use crate::export::path_json::endpoint_line;
use crate::mission::cmd;
use crate::render::colormap::viridis;
use serde::Serialize;

/// Schema version of the embedded data.
pub const DATA_VERSION: u32 = 1;

/// The grid as drawn.
#[derive(Debug, Clone, Serialize)]
pub struct GridInfo {
    /// Columns east.
    pub nx: usize,
    /// Columns north.
    pub ny: usize,
    /// Layers.
    pub nz: usize,
    /// Cell size, metres.
    pub l_xy_m: f64,
    /// Layer height, metres.
    pub l_z_m: f64,
    /// Extent east, metres.
    pub x_m: f64,
    /// Extent north, metres.
    pub y_m: f64,
    /// Ceiling above ground, metres.
    pub ceiling_m: f64,
    /// Centroid height of each layer, metres above ground.
    pub layer_altitudes_m: Vec<f64>,
    /// Origin (south-west corner) latitude.
    pub origin_lat_deg: f64,
    /// Origin longitude.
    pub origin_lon_deg: f64,
    /// Ground altitude at the origin, AMSL.
    pub origin_ground_m_amsl: f64,
    /// How the layers are embedded.
    pub pooling: Pooling,
}

/// One fence polygon in local metres.
#[derive(Debug, Clone, Serialize)]
pub struct FenceRing {
    /// Inclusion or exclusion.
    pub inclusion: bool,
    /// Vertices, decimetres `[x0, y0, …]`.
    pub r: Vec<i64>,
}

/// Who planned it and how well.
#[derive(Debug, Clone, Serialize)]
pub struct PlannerInfo {
    /// Planner name.
    pub name: String,
    /// Objective.
    pub objective: String,
    /// Proven optimal.
    pub optimal: bool,
}

/// The scenario.
#[derive(Debug, Clone, Serialize)]
pub struct ScenarioInfo {
    /// Name.
    pub name: String,
    /// Description.
    pub description: Option<String>,
    /// Source file.
    pub source: Option<String>,
    /// UAV model.
    pub uav: String,
}

/// Everything the page needs.
#[derive(Debug, Clone, Serialize)]
pub struct ReportData {
    /// [`DATA_VERSION`].
    pub data_version: u32,
    /// riskroute version that built the report.
    pub riskroute_version: &'static str,
    /// Plan name (base name of the mission files).
    pub name: String,
    /// Scenario.
    pub scenario: ScenarioInfo,
    /// Planner.
    pub planner: PlannerInfo,
    /// Summary rows (label, value), the numbers `plan` prints.
    pub summary: Vec<[String; 2]>,
    /// The safety checker's outcome.
    pub safety: SafetyOutcome,
    /// Grid.
    pub grid: GridInfo,
    /// Voxel layers: total, fatality, property, noise.
    pub layers: Vec<Layer>,
    /// Obstacle flags of the pooled grid (one byte each, 1 = obstacle), base64.
    pub obstacles: String,
    /// The colour scale: 256 sRGB colours `[r, g, b]`, index = ⌊t · 255⌉.
    pub colour_scale: Vec<[u8; 3]>,
    /// Basemap.
    pub basemap: Basemap,
    /// Fence polygons of the mission.
    pub fence: Vec<FenceRing>,
    /// Voxel path: (i, j, k) per voxel.
    pub voxel_path: Vec<[usize; 3]>,
    /// The flight: items, profile.
    pub flight: Flight,
}

fn summary(f: &PlanFolder, fl: &Flight) -> Vec<[String; 2]> {
    let p = &f.path;
    let m = &p.metrics;
    let mut rows: Vec<[String; 2]> = Vec::new();
    let mut row = |k: &str, v: String| rows.push([k.to_string(), v]);
    // The endpoints as `plan` prints them (the path's first and last voxels).
    for (k, v, place) in [
        ("start", p.path.first(), &p.start_place),
        ("goal", p.path.last(), &p.goal_place),
    ] {
        if let Some(&v) = v {
            row(k, endpoint_line(v, place.as_ref()));
        }
    }
    row("risk index (Σ C_total)", format!("{:.4}", m.risk_index));
    row("objective cost", format!("{:.6}", p.cost));
    row("distance", format!("{:.3} km", m.distance_km));
    row(
        "flight time",
        format!(
            "{:.0} s ({:.1} min) at cruise speed",
            m.flight_time_s,
            m.flight_time_s / 60.0
        ),
    );
    if let Some(e) = p.flight_time.as_ref() {
        let t = e.estimated_s;
        row(
            &format!("flight time estimate ({})", e.autopilot.name()),
            format!("{t:.0} s ({:.1} min)", t / 60.0),
        );
    }
    row(
        "expected fatalities",
        format!("{:.3e} per flight", m.expected_fatalities),
    );
    row(
        "voxel risk max / mean",
        format!("{:.4} / {:.4}", m.max_voxel_risk, m.mean_voxel_risk),
    );
    row("voxels on path", m.voxels.to_string());
    if let (Some(w), Some(r)) = (&p.waypoints, p.flown_risk_index) {
        row(
            "waypoints",
            format!("{} (flown risk index {r:.4})", w.len()),
        );
    }
    let mi = &f.mission;
    row(
        "mission items",
        format!(
            "{} ({} frame, ceiling {} m)",
            mi.items.len(),
            mi.frame.name(),
            mi.ceiling_m
        ),
    );
    row("voxels expanded", p.expanded.to_string());
    row("planning time", format!("{:.2} ms", p.plan_seconds * 1e3));
    row("optimal", if p.optimal { "yes" } else { "no" }.into());
    if let Some(last) = fl.items.iter().rev().find_map(|i| i.time_s) {
        row(
            "time to the last item",
            format!("{last:.0} s ({})", fl.time_source),
        );
    }
    rows
}

/// Build the embedded data of a plan folder.
pub fn report_data(f: &PlanFolder) -> ReportData {
    let g = f.risk.grid();
    let pooling = Pooling::for_grid(g.nx, g.ny, g.nz, 4);
    let a = &f.arrays;
    let mut pooled_obstacles = Vec::new();
    let layers: Vec<Layer> = [
        (
            "total",
            "total risk C_total",
            "normalised, dimensionless (Eq. 19)",
            &a.total,
        ),
        (
            "fatality",
            "fatality C_r_f",
            "expected fatalities per flight hour",
            &a.fatality,
        ),
        (
            "property",
            "property damage C_r_pd",
            "unnormalised (building coverage × log-normal density)",
            &a.property,
        ),
        (
            "noise",
            "noise C_r_n",
            "unnormalised (ϖ L_h / (h² + d²))",
            &a.noise,
        ),
    ]
    .into_iter()
    .map(|(key, label, unit, values)| {
        let (v, o) = layers::pool(values, &a.obstacle, g.nx, g.ny, pooling);
        let (min, max) = layers::range(&v, &o);
        if key == "total" {
            pooled_obstacles = o;
        }
        Layer {
            key,
            label,
            unit,
            min,
            max,
            q: layers::encode_u16(&layers::quantise(&v, min, max)),
        }
    })
    .collect();
    let obstacles: Vec<u8> = pooled_obstacles.iter().map(|&o| o as u8).collect();
    let frame = f.risk.frame();
    let fence = f
        .mission
        .fence
        .iter()
        .map(|p| FenceRing {
            inclusion: p.inclusion,
            r: p.vertices
                .iter()
                .flat_map(|&(lat, lon)| {
                    let (x, y) = frame.lonlat_to_local(lon, lat);
                    [dm(x), dm(y)]
                })
                .collect(),
        })
        .collect();
    let fl = flight(f);
    let mut safety = safety::check(f);
    if f.mission.items.last().map(|i| i.command) == Some(cmd::NAV_RETURN_TO_LAUNCH) {
        safety.not_checked.push(
            "the RTL return leg: it is flown at the autopilot's RTL altitude, which the mission does not carry"
                .into(),
        );
    }
    ReportData {
        data_version: DATA_VERSION,
        riskroute_version: env!("CARGO_PKG_VERSION"),
        name: f.path.name.clone(),
        scenario: ScenarioInfo {
            name: f.risk.scenario.clone(),
            description: f.risk.description.clone(),
            source: f.risk.scenario_source.clone(),
            uav: f.risk.uav.name.clone(),
        },
        planner: PlannerInfo {
            name: f.path.planner.clone(),
            objective: f.path.objective.clone(),
            optimal: f.path.optimal,
        },
        summary: summary(f, &fl),
        safety,
        grid: GridInfo {
            nx: g.nx,
            ny: g.ny,
            nz: g.nz,
            l_xy_m: g.l_xy_m,
            l_z_m: g.l_z_m,
            x_m: g.x_m(),
            y_m: g.y_m(),
            ceiling_m: f.risk.ceiling_m,
            layer_altitudes_m: (0..g.nz).map(|k| g.layer_altitude(k)).collect(),
            origin_lat_deg: f.risk.origin.lat_deg,
            origin_lon_deg: f.risk.origin.lon_deg,
            origin_ground_m_amsl: f.risk.origin.ground_alt_m_amsl,
            pooling,
        },
        layers,
        obstacles: layers::encode_u8(&obstacles),
        colour_scale: (0..256)
            .map(|n| {
                let (r, g, b) = viridis(n as f64 / 255.0);
                [r, g, b]
            })
            .collect(),
        basemap: basemap(&f.city),
        fence,
        voxel_path: f.path.path.clone(),
        flight: fl,
    }
}
