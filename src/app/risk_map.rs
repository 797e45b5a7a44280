//! `riskroute risk-map`: build the risk map of a scenario and write it out.

use super::io::OutputSet;
use super::scenario_input::{self, Loaded};
use super::{ClassExt, ExitClass};
use anyhow::{Context, Result};
use clap::Args;
use riskroute::render::render_layer;
use riskroute::risk::build::build_risk_map;
use riskroute::risk::RiskMap;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Flags of `risk-map`.
#[derive(Debug, Args)]
pub struct RiskMapArgs {
    /// Scenario file (TOML; see missions/README.md). Default: the embedded paper case
    /// missions/paper-6km.toml.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Output folder (created; files in it are replaced atomically).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Memory budget in MiB: a grid whose estimated peak need is larger is refused before
    /// anything is allocated (default: the scenario's [limits] memory_budget_mib, else half the
    /// machine's memory).
    #[arg(long, value_name = "MIB")]
    pub memory_budget_mib: Option<u64>,
}

/// Run `risk-map`.
pub fn run(args: RiskMapArgs) -> Result<()> {
    let loaded = scenario_input::load(args.scenario.as_deref(), args.memory_budget_mib)?;
    let t = std::time::Instant::now();
    let map = build_risk_map(&loaded.airspace, &loaded.city, &loaded.scenario.risk);
    let build_ms = t.elapsed().as_secs_f64() * 1e3;
    let mut out = OutputSet::new();
    add_risk_outputs(&mut out, &loaded, &map, None)?;
    out.commit(&args.out).class(ExitClass::BadInput)?;
    print!("{}", summary_table(&map));
    println!(
        "risk map of {:?}: {}×{}×{} voxels built in {build_ms:.1} ms; wrote {} files to {}",
        loaded.scenario.name,
        map.grid.nx,
        map.grid.ny,
        map.grid.nz,
        out.names().count(),
        args.out.display()
    );
    Ok(())
}

/// The risk-map files: `.npy` layers, `risk.json`, `city.geojson` and the pictures (one PNG per
/// layer of the total cost, one per category for the lowest layer), with `path` (local metres)
/// drawn on every picture when given.
pub fn add_risk_outputs(
    out: &mut OutputSet,
    loaded: &Loaded,
    map: &RiskMap,
    path: Option<&[(f64, f64)]>,
) -> Result<()> {
    let g = map.grid;
    let shape = [g.nz as u64, g.ny as u64, g.nx as u64];
    out.add("risk.npy", riskroute::npy::encode_f64(&shape, &map.total));
    out.add(
        "risk_fatality.npy",
        riskroute::npy::encode_f64(&shape, &map.fatality),
    );
    out.add(
        "risk_property.npy",
        riskroute::npy::encode_f64(&shape, &map.property),
    );
    out.add(
        "risk_noise.npy",
        riskroute::npy::encode_f64(&shape, &map.noise),
    );
    let obs: Vec<u8> = map.obstacle.iter().map(|&o| o as u8).collect();
    out.add("obstacles.npy", riskroute::npy::encode_u8(&shape, &obs));
    out.add(
        "risk.json",
        serde_json::to_string_pretty(&risk_json(loaded, map))? + "\n",
    );
    out.add(
        "city.geojson",
        riskroute::city::geojson_out::city_to_geojson(&loaded.city, &loaded.airspace.frame),
    );
    let name = &loaded.scenario.name;
    for k in 0..g.nz {
        let title = format!("{name}: total risk");
        let png = render_layer(
            map,
            &map.total,
            k,
            &title,
            &loaded.city,
            path,
            "C_total (normalised)",
        )
        .with_context(|| format!("rendering layer {k}"))?;
        out.add(format!("risk_layer{k}.png"), png);
    }
    for (file, values, what, label) in [
        (
            "risk_fatality_layer0.png",
            &map.fatality,
            "fatality",
            "expected fatalities per flight hour",
        ),
        (
            "risk_property_layer0.png",
            &map.property,
            "property damage",
            "C_r_pd (unnormalised)",
        ),
        (
            "risk_noise_layer0.png",
            &map.noise,
            "noise",
            "C_r_n (unnormalised)",
        ),
    ] {
        let title = format!("{name}: {what}");
        let png = render_layer(map, values, 0, &title, &loaded.city, path, label)
            .with_context(|| format!("rendering {file}"))?;
        out.add(file, png);
    }
    Ok(())
}

/// The `risk.json` sidecar: everything needed to interpret (and recompute) the arrays.
pub fn risk_json(loaded: &Loaded, map: &RiskMap) -> serde_json::Value {
    let s = &loaded.scenario;
    let g = map.grid;
    serde_json::json!({
        "riskroute_version": env!("CARGO_PKG_VERSION"),
        "scenario": s.name,
        "scenario_source": loaded.source_name,
        "description": s.description,
        "origin": { "lat_deg": s.origin.lat_deg, "lon_deg": s.origin.lon_deg, "ground_alt_m_amsl": s.origin.alt_m },
        "l_xy_m": g.l_xy_m,
        "l_z_m": g.l_z_m,
        "nx": g.nx, "ny": g.ny, "nz": g.nz,
        "ceiling_m": s.ceiling_m,
        "axis_order": "arrays have shape (nz, ny, nx) in C order: value[k][j][i] is voxel (i east, j north, k up); voxel centroid = ((i+0.5)*l_xy_m, (j+0.5)*l_xy_m, (k+0.5)*l_z_m) in ENU metres from the origin, altitude above local ground",
        "layer_altitudes_m": (0..g.nz).map(|k| g.layer_altitude(k)).collect::<Vec<_>>(),
        "arrays": {
            "risk.npy": "C_total = sum_i alpha_i * omega_i * C_i (Eq. 19), +inf at obstacles",
            "risk_fatality.npy": "C_r_f = C_r_p + C_r_v, expected fatalities per flight hour in the voxel (unnormalised)",
            "risk_property.npy": "C_r_pd = rho_b * f(max(h, e^mu); mu, sigma) (unnormalised)",
            "risk_noise.npy": "C_r_n = varpi * L_h / (h^2 + d^2) for h <= h_thr (unnormalised)",
            "obstacles.npy": "uint8, 1 = obstacle (building or no-fly zone)"
        },
        "weights": map.weights,
        "normalisation_maxima": { "fatality": map.maxima[0], "property": map.maxima[1], "noise": map.maxima[2] },
        "uav": s.risk.uav,
        "model": s.risk,
        "noise_weight_varpi": riskroute::risk::model::noise_weight(&s.risk.constants),
        "obstacle_voxels": map.obstacle.iter().filter(|&&o| o).count(),
        "city": {
            "districts": loaded.city.districts.len(),
            "amenities": loaded.city.amenities.len(),
            "buildings": loaded.city.buildings.len(),
            "roads": loaded.city.roads.len(),
            "no_fly_zones": loaded.city.no_fly.len(),
            "terrain": loaded.city.terrain.is_some(),
        }
    })
}

/// Per layer: mean/max of each category and of the total (non-obstacle voxels), obstacle share.
pub fn summary_table(map: &RiskMap) -> String {
    let g = map.grid;
    let nc = g.columns();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:>5} {:>6} | {:>21} | {:>21} | {:>17} | {:>13} | {:>9}",
        "layer",
        "alt m",
        "fatality/h mean  max",
        "property mean   max",
        "noise mean  max",
        "total mean max",
        "obstacles"
    );
    for k in 0..g.nz {
        let r = k * nc..(k + 1) * nc;
        let free: Vec<usize> = r.clone().filter(|&i| !map.obstacle[i]).collect();
        let stat = |v: &[f64]| -> (f64, f64) {
            if free.is_empty() {
                return (0.0, 0.0);
            }
            let sum: f64 = free.iter().map(|&i| v[i]).sum();
            (
                sum / free.len() as f64,
                free.iter().map(|&i| v[i]).fold(0.0, f64::max),
            )
        };
        let (fm, fx) = stat(&map.fatality);
        let (pm, px) = stat(&map.property);
        let (nm, nx) = stat(&map.noise);
        let (tm, tx) = stat(&map.total);
        let _ = writeln!(
            s,
            "{:>5} {:>6.1} | {:>10.3e} {:>10.3e} | {:>10.3e} {:>10.3e} | {:>8.2} {:>8.2} | {:>6.3} {:>6.3} | {:>8.1}%",
            k,
            g.layer_altitude(k),
            fm,
            fx,
            pm,
            px,
            nm,
            nx,
            tm,
            tx,
            100.0 * (nc - free.len()) as f64 / nc as f64
        );
    }
    s
}
