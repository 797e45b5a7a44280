//! `plan --osm-pbf`, `risk-map --osm-pbf` and `riskroute scenario`: the flags of a route over an
//! `.osm.pbf` extract, turned into the library's scenario ([`extract_scenario`]: the grid choice
//! and the text). Here are the flags, the flag named in each refusal and the printing.

use super::{classify, ExitClass};
use anyhow::Result;
use clap::Args;
use riskroute::fsio::{extract_scenario, ExtractError, ExtractRoute, Generated};
use riskroute::pipeline::{
    AreaError, CityValues, PipelineError, Place, RoutePoint, DEFAULT_CELL_M, DEFAULT_LAYER_M,
};
use riskroute::planner::Endpoint;
use std::path::{Path, PathBuf};

/// The flags of a route over an extract (shared by `plan`, `risk-map` and `scenario`). Each value flag
/// needs `--osm-pbf`; its default is the library's.
#[derive(Debug, Clone, Args)]
pub struct ExtractArgs {
    /// This OpenStreetMap extract instead of a scenario file: the grid is chosen around
    /// --from and --to (both LAT,LON), with a margin, cut back to the extract's data; the city
    /// values below have documented defaults. `riskroute scenario` writes the same choice as a
    /// scenario file to edit.
    #[arg(long, value_name = "CITY.osm.pbf")]
    pub osm_pbf: Option<PathBuf>,
    /// With --osm-pbf: horizontal cell size, metres (default 10).
    #[arg(long, value_name = "METRES", requires = "osm_pbf")]
    pub cell_m: Option<f64>,
    /// With --osm-pbf: layer thickness, metres (default 10; 12 layers up to the 120 m ceiling).
    #[arg(long, value_name = "METRES", requires = "osm_pbf")]
    pub layer_m: Option<f64>,
    /// With --osm-pbf: room around the two points to detour, metres (default max(500 m, 25 % of
    /// the distance between them)); each side is cut back to the extract's data.
    #[arg(long, value_name = "METRES", requires = "osm_pbf")]
    pub margin_m: Option<f64>,
    /// With --osm-pbf: population density, people per km² (default 3000), everywhere.
    #[arg(long, value_name = "PER_KM2", requires = "osm_pbf")]
    pub population_density: Option<f64>,
    /// With --osm-pbf: road traffic density, vehicles per km² (default 2000).
    #[arg(long, value_name = "PER_KM2", requires = "osm_pbf")]
    pub traffic_density: Option<f64>,
    /// With --osm-pbf: sheltering factor S_c in (0, 1] (default 0.5).
    #[arg(long, value_name = "FACTOR", requires = "osm_pbf")]
    pub sheltering: Option<f64>,
    /// With --osm-pbf: height of buildings with no height or levels tag, metres (default 10).
    #[arg(long, value_name = "METRES", requires = "osm_pbf")]
    pub building_height_m: Option<f64>,
}

/// Flags of `riskroute scenario`.
#[derive(Debug, Args)]
pub struct ScenarioArgs {
    /// Where the route starts: LAT,LON (degrees WGS84).
    #[arg(long, value_name = "LAT,LON")]
    pub from: String,
    /// Where the route ends: LAT,LON.
    #[arg(long, value_name = "LAT,LON")]
    pub to: String,
    /// Layer of the start (0 = the lowest), default 0.
    #[arg(long, value_name = "K")]
    pub from_layer: Option<i64>,
    /// Layer of the goal, default 0.
    #[arg(long, value_name = "K")]
    pub to_layer: Option<i64>,
    /// The extract and the grid's and city's values (--osm-pbf is required).
    #[command(flatten)]
    pub extract: ExtractArgs,
    /// Memory budget in MiB written as [limits] memory_budget_mib (default: not written, half
    /// the machine's memory when planned).
    #[arg(long, value_name = "MIB")]
    pub memory_budget_mib: Option<u64>,
}

/// A `--from` / `--to` value with its `--*-layer`, as a place.
pub fn place(flag: &str, text: Option<&str>, layer: Option<i64>) -> Result<Option<Place>> {
    let Some(text) = text else {
        return match layer {
            Some(_) => Err(classify(
                anyhow::anyhow!("{flag}-layer needs {flag} LAT,LON"),
                ExitClass::BadInput,
            )),
            None => Ok(None),
        };
    };
    let bad = |e| classify(anyhow::anyhow!("{flag} {e}"), ExitClass::BadInput);
    let p: Place = text.parse().map_err(bad)?;
    match layer {
        Some(k) => p.at_layer(k).map(Some).map_err(bad),
        None => Ok(Some(p)),
    }
}

fn route_point(flag: &str, p: Option<Place>) -> Result<RoutePoint> {
    match p {
        Some(Place::LatLon {
            lat_deg,
            lon_deg,
            layer,
        }) => Ok(RoutePoint {
            lat_deg,
            lon_deg,
            layer,
        }),
        other => Err(classify(
            anyhow::anyhow!(
                "--osm-pbf needs {flag} as LAT,LON (degrees){}",
                other
                    .map(|v| format!(", not the voxel {v}"))
                    .unwrap_or_default()
            ),
            ExitClass::BadInput,
        )),
    }
}

/// The flag an area or city value came from.
fn area_error(e: AreaError) -> anyhow::Error {
    let flag = match &e {
        AreaError::Value { what, .. } => match *what {
            "cell size" => Some("--cell-m"),
            "layer thickness" => Some("--layer-m"),
            "margin" => Some("--margin-m"),
            "population density" => Some("--population-density"),
            "traffic density" => Some("--traffic-density"),
            "sheltering" => Some("--sheltering"),
            "default building height" => Some("--building-height-m"),
            _ => None,
        },
        AreaError::OutsideData { which, .. } => Some(match which {
            Endpoint::Start => "--from",
            Endpoint::Goal => "--to",
        }),
        _ => None,
    };
    let e = PipelineError::from(e);
    match flag {
        Some(f) => {
            let class = ExitClass::BadInput;
            classify(anyhow::anyhow!("{f}: {e}"), class)
        }
        None => anyhow::Error::new(e),
    }
}

/// Choose the grid around `from` → `to` over `x.osm_pbf` and write the scenario.
pub fn generate(
    x: &ExtractArgs,
    from: Option<Place>,
    to: Option<Place>,
    memory_budget_mib: Option<u64>,
) -> Result<Generated> {
    let path = x.osm_pbf.as_ref().expect("called with --osm-pbf");
    let d = CityValues::default();
    let route = ExtractRoute {
        osm_pbf: path,
        from: route_point("--from", from)?,
        to: route_point("--to", to)?,
        cell_m: x.cell_m.unwrap_or(DEFAULT_CELL_M),
        layer_m: x.layer_m.unwrap_or(DEFAULT_LAYER_M),
        margin_m: x.margin_m,
        city: CityValues {
            population_density_per_km2: x
                .population_density
                .unwrap_or(d.population_density_per_km2),
            traffic_density_per_km2: x.traffic_density.unwrap_or(d.traffic_density_per_km2),
            sheltering: x.sheltering.unwrap_or(d.sheltering),
            default_building_height_m: x.building_height_m.unwrap_or(d.default_building_height_m),
        },
        memory_budget_mib,
    };
    extract_scenario(&route).map_err(|e| match e {
        ExtractError::Area(e) => area_error(e),
        ExtractError::Bounds(e) => {
            classify(anyhow::anyhow!(e.chain_message()), ExitClass::BadInput)
        }
    })
}

/// The name of the scenario `plan --osm-pbf` chose over `osm_pbf`, for messages.
pub fn generated_name(osm_pbf: &Path) -> String {
    format!("{} (scenario chosen by --osm-pbf)", osm_pbf.display())
}

/// Run `riskroute scenario`: the scenario text on stdout.
pub fn run(args: ScenarioArgs) -> Result<()> {
    if args.extract.osm_pbf.is_none() {
        return Err(classify(
            anyhow::anyhow!("riskroute scenario needs --osm-pbf CITY.osm.pbf"),
            ExitClass::BadInput,
        ));
    }
    let from = place("--from", Some(&args.from), args.from_layer)?;
    let to = place("--to", Some(&args.to), args.to_layer)?;
    let g = generate(&args.extract, from, to, args.memory_budget_mib)?;
    print!("{}", g.text);
    Ok(())
}
