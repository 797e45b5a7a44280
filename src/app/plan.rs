//! `riskroute plan`: flags → [`PlanRequest`] → [`pipeline::plan`] → files, summary, optional
//! upload. Everything between the flags and the files is the library's.

use super::extract::{generate, generated_name, place, ExtractArgs};
use super::{classify, ClassExt, ExitClass};
use anyhow::Result;
use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use clap::Args;
use riskroute::flight::endurance;
use riskroute::fsio::{self, Generated, OutputSet};
use riskroute::mission::build::End;
use riskroute::mission::AltFrame;
use riskroute::pipeline::{
    self, Choice, EndpointInfo, FileSet, MapContext, MissionRequest, ObjectiveKind, PipelineError,
    PlanOutput, PlanRequest, SimplifyKind, DEFAULT_SEED,
};
use riskroute::planner::{Endpoint, Moves, PlannerKind, Tie};
use riskroute::risk::RiskCategory;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A clap parser for a library [`Choice`]: its names, with their help, are the possible values.
pub fn choice<T: Choice + Send + Sync>() -> impl TypedValueParser<Value = T> {
    PossibleValuesParser::new(
        T::ALL
            .iter()
            .map(|c| PossibleValue::new(c.name()).help(c.help())),
    )
    .map(|s| {
        *T::ALL
            .iter()
            .find(|c| c.name() == s)
            .expect("clap accepts only the possible values")
    })
}

fn defaults() -> PlanRequest {
    PlanRequest::default()
}

/// Flags of `plan`. Every default comes from [`PlanRequest::default`] (and through it from the
/// library's `Default` impls).
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// Scenario file (TOML; see missions/README.md). Default: the embedded paper case.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["cost_grid", "osm_pbf"])]
    pub scenario: Option<PathBuf>,
    /// Plan on a raw cost grid instead: a .npy of shape (nz, ny, nx), float64 or float32,
    /// +inf or NaN = obstacle; optional sidecar FILE.json with l_xy_m and l_z_m (metres,
    /// default 1) and, if it states them, nx, ny, nz matching the array (a risk-map's risk.json
    /// is one). Writes path.json only (no mission: a raw grid has no place on Earth).
    #[arg(long, value_name = "FILE.npy", conflicts_with_all = ["osm_pbf", "map"])]
    pub cost_grid: Option<PathBuf>,
    /// Plan on a saved risk map instead: a `risk-map --out` folder (its arrays, risk.json,
    /// city_local.json, city.geojson and terrain.npy, checked against each other). Writes what
    /// a plan on the scenario that built it writes.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["scenario", "osm_pbf"])]
    pub map: Option<PathBuf>,
    /// Planner.
    #[arg(long, value_parser = choice::<PlannerKind>(), default_value = defaults().planner.name())]
    pub planner: PlannerKind,
    /// Seed of the stochastic planners (eda-ra, eda-fra, aco): same seed, same path.
    #[arg(long, default_value_t = DEFAULT_SEED)]
    pub seed: u64,
    /// What the path minimises.
    #[arg(long, value_parser = choice::<ObjectiveKind>(), default_value = defaults().objective.name())]
    pub objective: ObjectiveKind,
    /// Tie rule among the shortest paths of --objective distance.
    #[arg(long, value_parser = choice::<Tie>(), default_value = defaults().tie.name())]
    pub tie: Tie,
    /// Move set (SPEC §1).
    #[arg(long, value_parser = choice::<Moves>(), default_value = defaults().moves.name())]
    pub moves: Moves,
    /// Distance weight λ: cost added per metre flown (≥ 0), for vertex and exposure.
    #[arg(long, value_name = "PER_METRE", default_value_t = defaults().distance_weight_per_m)]
    pub distance_weight: f64,
    /// Risk categories that make up the cost, comma-separated (fatality,property,noise); their
    /// scenario weights are renormalised to sum to 1 (the paper's Table 2 ablation).
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub risks: Option<Vec<String>>,
    /// Start: a voxel I,J,K, or LAT,LON (degrees WGS84: the column containing the point, layer
    /// 0 or --from-layer); overrides the scenario's route.from.
    #[arg(long, value_name = "I,J,K|LAT,LON")]
    pub from: Option<String>,
    /// Goal: a voxel I,J,K, or LAT,LON (layer 0 or --to-layer); overrides the scenario's
    /// route.to.
    #[arg(long, value_name = "I,J,K|LAT,LON")]
    pub to: Option<String>,
    /// Layer of a LAT,LON --from (0 = the lowest layer).
    #[arg(long, value_name = "K")]
    pub from_layer: Option<i64>,
    /// Layer of a LAT,LON --to.
    #[arg(long, value_name = "K")]
    pub to_layer: Option<i64>,
    /// When the start column (or, with --end land, the goal column) is not free down to the
    /// ground, move it to the nearest free column within this many metres (same layer) and say
    /// so; without it such an endpoint is refused (exit 3) naming the nearest free column.
    #[arg(long, value_name = "METRES")]
    pub snap_m: Option<f64>,
    /// A route over an OpenStreetMap extract, without a scenario file.
    #[command(flatten)]
    pub extract: ExtractArgs,
    /// Output folder for the mission files, path.json, pictures, risk map and the offline HTML
    /// report NAME.html.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Plan many flights on the map instead of one: a CSV file with a header row and one flight
    /// per row (id,from_lat,from_lon,to_lat,to_lon; optional from_layer, to_layer, end; or
    /// voxels from_i,from_j,from_k / to_i,to_j,to_k). Writes OUT/ID/ per flight and
    /// OUT/summary.csv; needs --out. Every other flag applies to every flight.
    #[arg(long, value_name = "FILE.csv", requires = "out", conflicts_with_all = ["from", "to", "upload", "name"])]
    pub requests: Option<PathBuf>,
    /// Base name of the mission files (default: the scenario name).
    #[arg(long, value_name = "NAME")]
    pub name: Option<String>,
    /// Waypoint simplification.
    #[arg(long, value_parser = choice::<SimplifyKind>(), default_value = defaults().mission.simplify.name())]
    pub simplify: SimplifyKind,
    /// For --simplify line-of-sight: highest C_total a leg may touch (default: the highest
    /// voxel risk on the planned path).
    #[arg(long, value_name = "C_TOTAL")]
    pub risk_tolerance: Option<f64>,
    /// For --simplify line-of-sight: how much the flown risk index may exceed the voxel path's,
    /// percent (each leg may cost at most this much more than the voxels it replaces).
    #[arg(long, value_name = "PERCENT", default_value_t = defaults().mission.max_risk_increase * 100.0)]
    pub max_risk_increase: f64,
    /// Most mission items (home not counted) the vehicle can store; a longer mission is refused
    /// (exit 4). The default fits ArduPilot boards with 8 kB of storage or more (302 items
    /// besides home) and PX4 boards with an SD card (2000).
    #[arg(long, value_name = "N", default_value_t = defaults().mission.max_items)]
    pub max_items: usize,
    /// Altitude frame of the mission items.
    #[arg(long, value_parser = choice::<AltFrame>(), default_value = Choice::name(defaults().mission.frame))]
    pub frame: AltFrame,
    /// NAV_WAYPOINT acceptance radius, metres.
    #[arg(long, value_name = "METRES", default_value_t = defaults().mission.acceptance_radius_m)]
    pub acceptance_radius: f64,
    /// How the mission ends.
    #[arg(long, value_parser = choice::<End>(), default_value = defaults().mission.end.name())]
    pub end: End,
    /// Leave out the DO_CHANGE_SPEED to the UAV profile's cruise speed (m/s) that every mission
    /// has right after takeoff (without it PX4 flies at its own MPC_XY_CRUISE, ArduPilot at
    /// WPNAV_SPEED).
    #[arg(long)]
    pub no_change_speed: bool,
    /// Accepted and ignored: DO_CHANGE_SPEED is the default now (kept so that existing command
    /// lines keep working).
    #[arg(long, conflicts_with = "no_change_speed")]
    pub change_speed: bool,
    /// After planning, upload the mission and its geofence to the vehicle at ADDR
    /// (udpin:HOST:PORT, udpout:HOST:PORT, tcpout:HOST:PORT) with the default link settings and
    /// verify both by read-back; for other link settings use `riskroute upload --plan`.
    #[arg(long, value_name = "ADDR", conflicts_with = "cost_grid")]
    pub upload: Option<String>,
    /// Memory budget in MiB: a grid (scenario or --cost-grid header) whose estimated peak need
    /// is larger is refused before anything is allocated (default: the scenario's [limits]
    /// memory_budget_mib, else half the machine's memory).
    #[arg(long, value_name = "MIB")]
    pub memory_budget_mib: Option<u64>,
    /// Write (and upload) the mission even when its estimated flight time exceeds the UAV's
    /// endurance less its reserve (refused with exit 4 otherwise).
    #[arg(long)]
    pub allow_beyond_endurance: bool,
}

fn parse_risks(risks: &Option<Vec<String>>) -> Result<Option<Vec<RiskCategory>>> {
    risks
        .as_ref()
        .map(|list| {
            list.iter()
                .map(|r| r.parse::<RiskCategory>())
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| classify(anyhow::anyhow!("--risks: {e}"), ExitClass::BadInput))
        })
        .transpose()
}

/// The flags as a library request.
pub fn request(args: &PlanArgs) -> Result<PlanRequest> {
    Ok(PlanRequest {
        from: place("--from", args.from.as_deref(), args.from_layer)?,
        to: place("--to", args.to.as_deref(), args.to_layer)?,
        planner: args.planner,
        seed: args.seed,
        objective: args.objective,
        tie: args.tie,
        moves: args.moves,
        distance_weight_per_m: args.distance_weight,
        risks: parse_risks(&args.risks)?,
        mission: MissionRequest {
            simplify: args.simplify,
            risk_tolerance: args.risk_tolerance,
            max_risk_increase: args.max_risk_increase / 100.0,
            frame: args.frame,
            acceptance_radius_m: args.acceptance_radius,
            end: args.end,
            change_speed: !args.no_change_speed,
            max_items: args.max_items,
        },
        snap_m: args.snap_m,
        name: args.name.clone(),
        files: if args.out.is_some() {
            FileSet::ALL
        } else {
            FileSet::NONE
        },
        allow_beyond_endurance: args.allow_beyond_endurance,
    })
}

/// A pipeline error as the command line says it: refusals of a flag's value name the flag.
pub(super) fn cli_error(e: PipelineError) -> anyhow::Error {
    let flag = |w: &Endpoint| match w {
        Endpoint::Start => "--from",
        Endpoint::Goal => "--to",
    };
    let msg = match &e {
        PipelineError::OutsideGrid {
            which,
            at: [i, j, k],
            nx,
            ny,
            nz,
        } => format!(
            "{} ({i}, {j}, {k}) is outside the grid (0..{nx}, 0..{ny}, 0..{nz})",
            flag(which)
        ),
        PipelineError::DistanceWeight(v) => {
            format!("--distance-weight {v}: must be a finite number ≥ 0")
        }
        PipelineError::AcceptanceRadius(v) => {
            format!("--acceptance-radius {v}: must be a positive number of metres")
        }
        PipelineError::MaxItems(n) => {
            format!("--max-items {n}: must be at least 3 (takeoff, a waypoint and the end)")
        }
        PipelineError::RiskTolerance(t) => {
            format!("--risk-tolerance {t}: must be a finite C_total ≥ 0")
        }
        PipelineError::MaxRiskIncrease(v) => format!(
            "--max-risk-increase {}: must be a finite number of percent ≥ 0",
            v * 100.0
        ),
        PipelineError::Risks { categories, error } => {
            let names: Vec<&str> = categories.iter().map(|c| c.name()).collect();
            format!("--risks {}: {error}", names.join(","))
        }
        PipelineError::RisksOnRawGrid => format!("--risks: {e}"),
        PipelineError::NoDefaultRoute { which } => format!(
            "{} not given, and the map records no default route: give --from and --to",
            flag(which)
        ),
        PipelineError::SnapRadius(v) => {
            format!("--snap-m {v}: must be a finite number of metres ≥ 0")
        }
        PipelineError::PlaceOutsideGrid { which, .. }
        | PipelineError::LayerOutside { which, .. }
        | PipelineError::PlaceOnRawGrid { which, .. } => format!("{}: {e}", flag(which)),
        PipelineError::NotFree(nf) => {
            let msg = nf.message(Some("--snap-m"));
            return classify(anyhow::anyhow!(msg), ExitClass::NoPlan);
        }
        _ => return anyhow::Error::new(e),
    };
    classify(anyhow::anyhow!(msg), ExitClass::BadInput)
}

/// The map `args` plan on: the scenario's (from a file or generated from `--osm-pbf`), built
/// here, a saved map folder's, or the raw cost grid's.
fn context(args: &PlanArgs, generated: Option<&Generated>) -> Result<MapContext> {
    let budget = args.memory_budget_mib;
    let budget_or_default =
        || budget.unwrap_or_else(riskroute::scenario::default_memory_budget_mib);
    let geo = if let (Some(g), Some(pbf)) = (generated, &args.extract.osm_pbf) {
        fsio::load_scenario_text(&g.text, generated_name(pbf), Path::new("."), budget)
    } else if let Some(dir) = &args.map {
        return Ok(pipeline::load_map(dir, budget_or_default())?);
    } else if let Some(path) = &args.cost_grid {
        return fsio::load_cost_grid_file(path, budget_or_default()).class(ExitClass::BadInput);
    } else {
        fsio::load_scenario(args.scenario.as_deref(), budget)
    };
    Ok(pipeline::prepare(geo.class(ExitClass::BadInput)?))
}

/// Run `plan`.
pub fn run(args: PlanArgs) -> Result<()> {
    let req = request(&args)?;
    // Refuse bad flag values before anything is loaded.
    req.check().map_err(cli_error)?;
    let generated = match &args.extract.osm_pbf {
        Some(_) => Some(generate(
            &args.extract,
            req.from,
            req.to,
            args.memory_budget_mib,
        )?),
        None => None,
    };
    if let Some(g) = &generated {
        println!("grid chosen around the route: {}", g.choice.describe());
    }
    let ctx = context(&args, generated.as_ref())?;
    if let (Some(requests), Some(out)) = (&args.requests, &args.out) {
        return super::batch::run(&ctx, req, requests, out);
    }
    let mut outcome = pipeline::plan(&ctx, &req).map_err(cli_error)?;
    let mut written = Vec::new();
    if let Some(dir) = &args.out {
        let mut out: OutputSet = outcome.take_files().into_iter().collect();
        if let Some(g) = &generated {
            // The scenario planned on, to edit and plan again with --scenario.
            out.add("scenario.toml", g.text.clone());
        }
        // An output folder that cannot be written is a bad --out (exit 2), not a bug.
        out.commit(dir).class(ExitClass::BadInput)?;
        written = out.names().map(String::from).collect();
    }
    print!("{}", summary(&req, &outcome, args.out.as_deref(), &written));
    if let (Some(addr), Some(mission)) = (&args.upload, &outcome.mission) {
        super::upload::send(mission, &super::upload::UploadArgs::plan_upload(addr))?;
    }
    Ok(())
}

/// The planner as the summary names it: `auto → dijkstra` for what `auto` chose.
fn planner_label(asked: PlannerKind, ran: PlannerKind) -> String {
    if asked == ran {
        asked.name().to_string()
    } else {
        format!("{} → {}", asked.name(), ran.name())
    }
}

/// An endpoint on one line: its voxel, where that is on Earth, what was asked and any move.
fn endpoint(v: riskroute::grid::Voxel, info: &EndpointInfo) -> String {
    riskroute::export::path_json::endpoint_line(
        riskroute::export::path_json::indices(v),
        info.to_json().as_ref(),
    )
}

/// The one-screen summary.
pub fn summary(req: &PlanRequest, o: &PlanOutput, out: Option<&Path>, files: &[String]) -> String {
    let m = &o.metrics;
    let mut s = String::new();
    let row = |s: &mut String, k: &str, v: String| {
        let _ = writeln!(s, "  {k:<28} {v}");
    };
    let _ = writeln!(
        s,
        "plan ({} planner, {} objective, {} moves)",
        planner_label(req.planner, o.planner_ran),
        req.objective.label(),
        req.moves.name()
    );
    for (k, v, info) in [
        ("start", o.start, &o.start_info),
        ("goal", o.goal, &o.goal_info),
    ] {
        row(&mut s, k, endpoint(v, info));
    }
    row(
        &mut s,
        "risk index (Σ C_total)",
        format!("{:.4}", m.risk_index),
    );
    row(&mut s, "objective cost", format!("{:.6}", o.result.cost));
    row(&mut s, "distance", format!("{:.3} km", m.distance_km));
    if let Some(r) = &o.waypoints {
        row(
            &mut s,
            "flown distance",
            format!("{:.3} km between the waypoints", r.flown_length_m / 1000.0),
        );
    }
    match &o.flight {
        Some(f) => row(
            &mut s,
            &format!("flight time ({})", f.autopilot.name()),
            format!(
                "{} airborne; {:.0} s at cruise speed alone",
                endurance::clock(f.airborne_s),
                m.flight_time_s
            ),
        ),
        None => row(
            &mut s,
            "flight time at cruise speed",
            endurance::clock(m.flight_time_s),
        ),
    }
    if let Some(e) = &o.endurance {
        let verdict = if e.within() {
            format!("{:.0} s to spare", e.margin_s)
        } else {
            format!(
                "{:.0} s BEYOND it (written with --allow-beyond-endurance)",
                -e.margin_s
            )
        };
        row(
            &mut s,
            "endurance margin",
            format!(
                "{verdict}; usable {:.0} s = {:.0} s less {:.0} % reserve",
                e.usable_s,
                e.endurance_s,
                100.0 * e.reserve
            ),
        );
    }
    row(
        &mut s,
        "expected fatalities",
        format!("{:.3e} per flight", m.expected_fatalities),
    );
    row(
        &mut s,
        "voxel risk max / mean",
        format!("{:.4} / {:.4}", m.max_voxel_risk, m.mean_voxel_risk),
    );
    row(&mut s, "voxels on path", m.voxels.to_string());
    if let Some(r) = &o.waypoints {
        row(
            &mut s,
            "waypoints",
            format!(
                "{} (collinear {}), flown risk index {:.4} (collinear {:.4}, {:+.1} %)",
                r.waypoints.len(),
                r.collinear_waypoints,
                r.flown_risk,
                r.collinear_flown_risk,
                if r.collinear_flown_risk > 0.0 {
                    100.0 * (r.flown_risk / r.collinear_flown_risk - 1.0)
                } else {
                    0.0
                }
            ),
        );
    }
    if let Some(mi) = &o.mission {
        row(
            &mut s,
            "mission items",
            format!(
                "{} of at most {} ({:?} frame, ceiling {} m)",
                mi.items.len(),
                req.mission.max_items,
                mi.frame,
                mi.ceiling_m
            ),
        );
    }
    row(&mut s, "voxels expanded", o.result.expanded.to_string());
    row(
        &mut s,
        "planning time",
        format!("{:.2} ms", o.plan_seconds * 1e3),
    );
    row(
        &mut s,
        "optimal",
        if o.result.optimal { "yes" } else { "no" }.into(),
    );
    if let (Some(dir), false) = (out, files.is_empty()) {
        let _ = writeln!(
            s,
            "wrote {} files to {}: {}",
            files.len(),
            dir.display(),
            files.join(", ")
        );
    }
    s
}
