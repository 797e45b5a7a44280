//! `riskroute plan`: scenario (or raw cost grid) → risk map → planner → metrics, and with
//! `--out` the mission files (.plan, .waypoints, GeoJSON), path.json, pictures and the risk map.

use super::io::{self, OutputSet};
use super::risk_map::add_risk_outputs;
use super::scenario_input::{self, Loaded};
use super::{classify, ClassExt, ExitClass};
use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use riskroute::grid::{GridSpec, Voxel};
use riskroute::metrics::PathMetrics;
use riskroute::mission::build::{
    build_mission, End, MissionError, MissionOptions, DEFAULT_MAX_ITEMS,
};
use riskroute::mission::check::{CheckContext, ViolationKind};
use riskroute::mission::{AltFrame, Mission};
use riskroute::planner::{self, Moves, Objective, PlanError, PlanResult, Query, Tie};
use riskroute::render::{render_paths, render_profile, LayerView};
use riskroute::risk::build::{build_risk_map, columns_overlapping};
use riskroute::risk::{RiskMap, Weights};
use riskroute::waypoints::{Simplify, WaypointReport, DEFAULT_MAX_RISK_INCREASE};
use serde_json::json;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

/// Planner choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PlannerKind {
    /// Exact Dijkstra (bucket queue or radix heap), stops when the goal is settled.
    Dijkstra,
    /// Exact A* with an admissible, consistent heuristic; same cost as Dijkstra.
    Astar,
    /// The paper's EDA-RA* (Algorithm 1): masks sampled by an EDA, A* restricted to each; seeded.
    EdaRa,
    /// The paper's EDA-FRA* (Algorithms 2-3): EDA + k-means + RiskA*; seeded.
    EdaFra,
    /// Ant colony optimisation baseline (paper §5.2); seeded.
    Aco,
}

impl PlannerKind {
    fn name(self) -> &'static str {
        match self {
            PlannerKind::Dijkstra => "dijkstra",
            PlannerKind::Astar => "astar",
            PlannerKind::EdaRa => "eda-ra",
            PlannerKind::EdaFra => "eda-fra",
            PlannerKind::Aco => "aco",
        }
    }
}

/// Objective choice (SPEC §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ObjectiveKind {
    /// Σ C_total over the voxels entered (paper Eq. 20/24).
    Vertex,
    /// Σ ½(C(u)+C(v)) · edge length / cruise speed: risk × time.
    Exposure,
    /// Shortest obstacle-free path; risk only breaks ties (--tie).
    Distance,
}

/// Tie rule for `--objective distance`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TieKind {
    /// Least risky of the shortest paths.
    LeastRisk,
    /// Most risky of the shortest paths.
    MostRisk,
}

/// Waypoint simplification.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SimplifyKind {
    /// Every voxel centroid is a waypoint.
    None,
    /// Drop centroids where the direction does not change.
    Collinear,
    /// The fewest waypoints whose legs touch no obstacle voxel (edges and corners count), stay
    /// under the ceiling and within --risk-tolerance and --max-risk-increase.
    LineOfSight,
}

/// Altitude frame of the mission.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FrameKind {
    /// Above home (MAV_FRAME_GLOBAL_RELATIVE_ALT).
    Relative,
    /// Above the terrain below (MAV_FRAME_GLOBAL_TERRAIN_ALT).
    Terrain,
    /// Above mean sea level (MAV_FRAME_GLOBAL).
    Amsl,
}

/// End of the mission.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EndKind {
    /// NAV_LAND at the destination.
    Land,
    /// NAV_RETURN_TO_LAUNCH.
    Rtl,
}

/// Flags of `plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// Scenario file (TOML; see missions/README.md). Default: the embedded paper case.
    #[arg(long, value_name = "FILE", conflicts_with = "cost_grid")]
    pub scenario: Option<PathBuf>,
    /// Plan on a raw cost grid instead: a .npy of shape (nz, ny, nx), float64 or float32,
    /// +inf or NaN = obstacle; optional sidecar FILE.json with l_xy_m and l_z_m (metres,
    /// default 1). Writes path.json only (no mission: a raw grid has no place on Earth).
    #[arg(long, value_name = "FILE.npy")]
    pub cost_grid: Option<PathBuf>,
    /// Planner.
    #[arg(long, value_enum, default_value = "dijkstra")]
    pub planner: PlannerKind,
    /// Seed of the stochastic planners (eda-ra, eda-fra, aco): same seed, same path.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// What the path minimises.
    #[arg(long, value_enum, default_value = "vertex")]
    pub objective: ObjectiveKind,
    /// Tie rule among the shortest paths of --objective distance.
    #[arg(long, value_enum, default_value = "least-risk")]
    pub tie: TieKind,
    /// Move set: safe = a move only when every voxel of its bounding box is free, so no diagonal
    /// passes an obstacle's edge or corner; eq21 = the paper's Eq. 21 graph (corner cutting
    /// allowed; a mission whose leg touches an obstacle voxel is then refused, exit 4).
    #[arg(long, value_name = "safe|eq21", default_value = "safe", value_parser = parse_moves)]
    pub moves: Moves,
    /// Distance weight λ: cost added per metre flown (≥ 0), for vertex and exposure.
    #[arg(long, value_name = "PER_METRE", default_value_t = 0.0)]
    pub distance_weight: f64,
    /// Risk categories that make up the cost, comma-separated (fatality,property,noise); their
    /// scenario weights are renormalised to sum to 1 (the paper's Table 2 ablation).
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub risks: Option<Vec<String>>,
    /// Start voxel i,j,k (overrides the scenario's route.from).
    #[arg(long, value_name = "I,J,K")]
    pub from: Option<String>,
    /// Goal voxel i,j,k (overrides the scenario's route.to).
    #[arg(long, value_name = "I,J,K")]
    pub to: Option<String>,
    /// Output folder for the mission files, path.json, pictures and risk map.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Base name of the mission files (default: the scenario name).
    #[arg(long, value_name = "NAME")]
    pub name: Option<String>,
    /// Waypoint simplification.
    #[arg(long, value_enum, default_value = "line-of-sight")]
    pub simplify: SimplifyKind,
    /// For --simplify line-of-sight: highest C_total a leg may touch (default: the highest
    /// voxel risk on the planned path).
    #[arg(long, value_name = "C_TOTAL")]
    pub risk_tolerance: Option<f64>,
    /// For --simplify line-of-sight: how much the flown risk index may exceed the voxel path's,
    /// percent (each leg may cost at most this much more than the voxels it replaces).
    #[arg(long, value_name = "PERCENT", default_value_t = DEFAULT_MAX_RISK_INCREASE * 100.0)]
    pub max_risk_increase: f64,
    /// Most mission items (home not counted) the vehicle can store; a longer mission is refused
    /// (exit 4). The default fits ArduPilot boards with 8 kB of storage or more (303 commands
    /// with home) and PX4 boards with an SD card (2000).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_MAX_ITEMS)]
    pub max_items: usize,
    /// Altitude frame of the mission items.
    #[arg(long, value_enum, default_value = "relative")]
    pub frame: FrameKind,
    /// NAV_WAYPOINT acceptance radius, metres.
    #[arg(long, value_name = "METRES", default_value_t = 2.0)]
    pub acceptance_radius: f64,
    /// How the mission ends.
    #[arg(long, value_enum, default_value = "land")]
    pub end: EndKind,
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
}

/// `--moves safe|eq21` (SPEC §1).
pub fn parse_moves(s: &str) -> std::result::Result<Moves, String> {
    s.parse()
}

fn parse_voxel(flag: &str, s: &str) -> Result<[i64; 3]> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let nums: Option<Vec<i64>> = parts.iter().map(|p| p.parse().ok()).collect();
    match nums {
        Some(v) if v.len() == 3 => Ok([v[0], v[1], v[2]]),
        _ => Err(classify(
            anyhow::anyhow!("{flag} {s:?}: expected three integers i,j,k"),
            ExitClass::BadInput,
        )),
    }
}

fn endpoint(grid: &GridSpec, flag: &str, s: Option<&str>, default: Voxel) -> Result<Voxel> {
    let Some(s) = s else { return Ok(default) };
    let [i, j, k] = parse_voxel(flag, s)?;
    if !grid.contains(i, j, k) {
        return Err(classify(
            anyhow::anyhow!(
                "{flag} ({i}, {j}, {k}) is outside the grid (0..{}, 0..{}, 0..{})",
                grid.nx,
                grid.ny,
                grid.nz
            ),
            ExitClass::BadInput,
        ));
    }
    Ok(Voxel::new(i as usize, j as usize, k as usize))
}

/// Weights restricted to the chosen categories, renormalised.
pub fn select_weights(base: Weights, risks: &[String]) -> Result<Weights> {
    let mut w = Weights {
        fatality: 0.0,
        property: 0.0,
        noise: 0.0,
    };
    for r in risks {
        match r.trim() {
            "fatality" => w.fatality = base.fatality,
            "property" => w.property = base.property,
            "noise" => w.noise = base.noise,
            other => {
                anyhow::bail!("--risks: unknown category {other:?} (use fatality, property, noise)")
            }
        }
    }
    let s = w.fatality + w.property + w.noise;
    if s <= 0.0 {
        anyhow::bail!(
            "--risks {}: the chosen categories all have weight 0",
            risks.join(",")
        );
    }
    Ok(Weights {
        fatality: w.fatality / s,
        property: w.property / s,
        noise: w.noise / s,
    })
}

/// Run the chosen planner (the stochastic ones with their documented default parameters and
/// `seed`).
pub fn run_planner(
    kind: PlannerKind,
    grid: &GridSpec,
    cost: &[f64],
    q: &Query,
    seed: u64,
) -> Result<PlanResult, PlanError> {
    match kind {
        PlannerKind::Dijkstra => planner::dijkstra(grid, cost, q),
        PlannerKind::Astar => planner::astar(grid, cost, q),
        PlannerKind::EdaRa => {
            planner::eda::eda_ra(grid, cost, q, &planner::eda::EdaParams::default(), seed)
                .map(|r| r.plan)
        }
        PlannerKind::EdaFra => {
            planner::fra::eda_fra(grid, cost, q, &planner::fra::FraParams::default(), seed)
                .map(|r| r.plan)
        }
        PlannerKind::Aco => {
            planner::aco::aco(grid, cost, q, &planner::aco::AcoParams::default(), seed)
                .map(|r| r.plan)
        }
    }
}

/// The planning problem after loading: map, endpoints and where it came from.
struct Problem {
    map: RiskMap,
    loaded: Option<Loaded>,
    start: Voxel,
    goal: Voxel,
    cruise_speed_mps: f64,
    name: String,
}

fn load_problem(args: &PlanArgs) -> Result<Problem> {
    if let Some(path) = &args.cost_grid {
        // Streamed: the header's shape is checked against the budget before the data is read.
        let budget = args
            .memory_budget_mib
            .unwrap_or_else(riskroute::scenario::default_memory_budget_mib);
        let file = std::fs::File::open(path)
            .with_context(|| format!("{}: cannot read", path.display()))
            .class(ExitClass::BadInput)?;
        let ([nz, ny, nx], values) =
            riskroute::npy::read_cost_grid(std::io::BufReader::new(file), budget)
                .with_context(|| path.display().to_string())
                .class(ExitClass::BadInput)?;
        let sidecar = path.with_extension("json");
        let (mut l_xy, mut l_z) = (1.0, 1.0);
        if sidecar.is_file() {
            let text = io::read_text_limited(&sidecar, io::limits::SIDECAR_BYTES, "sidecar JSON")
                .class(ExitClass::BadInput)?;
            let v: serde_json::Value = serde_json::from_str(&text)
                .with_context(|| format!("{}: not valid JSON", sidecar.display()))
                .class(ExitClass::BadInput)?;
            for (key, slot) in [("l_xy_m", &mut l_xy), ("l_z_m", &mut l_z)] {
                if let Some(x) = v.get(key) {
                    match x.as_f64() {
                        Some(f) if f.is_finite() && f > 0.0 => *slot = f,
                        _ => {
                            return Err(classify(
                                anyhow::anyhow!(
                                    "{}: {key} = {x}: must be a positive number of metres",
                                    sidecar.display()
                                ),
                                ExitClass::BadInput,
                            ))
                        }
                    }
                }
            }
        }
        let grid = GridSpec {
            nx,
            ny,
            nz,
            l_xy_m: l_xy,
            l_z_m: l_z,
        };
        if let Some((idx, v)) = values.iter().enumerate().find(|(_, v)| **v < 0.0) {
            return Err(classify(
                anyhow::anyhow!("{}: voxel {} has negative cost {v}: costs must be ≥ 0 (+inf or NaN = obstacle)", path.display(), grid.voxel(idx)),
                ExitClass::BadInput,
            ));
        }
        let map = RiskMap::from_raw_costs(grid, values);
        let start = endpoint(&grid, "--from", args.from.as_deref(), Voxel::new(0, 0, 0))?;
        let goal = endpoint(
            &grid,
            "--to",
            args.to.as_deref(),
            Voxel::new(nx - 1, ny - 1, nz - 1),
        )?;
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "cost-grid".into());
        return Ok(Problem {
            map,
            loaded: None,
            start,
            goal,
            cruise_speed_mps: 10.0,
            name,
        });
    }
    let loaded = scenario_input::load(args.scenario.as_deref(), args.memory_budget_mib)?;
    let s = &loaded.scenario;
    let mut params = s.risk.clone();
    if let Some(risks) = &args.risks {
        params.weights = select_weights(params.weights, risks).class(ExitClass::BadInput)?;
    }
    let map = build_risk_map(&loaded.airspace, &loaded.city, &params);
    let (s0, g0) = s.route();
    let start = endpoint(&s.grid, "--from", args.from.as_deref(), s0)?;
    let goal = endpoint(&s.grid, "--to", args.to.as_deref(), g0)?;
    let cruise = params.uav.cruise_speed_mps;
    let name = s.name.clone();
    Ok(Problem {
        map,
        loaded: Some(loaded),
        start,
        goal,
        cruise_speed_mps: cruise,
        name,
    })
}

/// Describe a voxel for messages: indices, and lat/lon/alt when the grid is on the Earth.
fn describe(loaded: Option<&Loaded>, v: Voxel) -> String {
    match loaded {
        Some(l) => {
            let p = l.airspace.voxel_position(v);
            format!(
                "{v} at lat {:.6}, lon {:.6}, {:.0} m AMSL",
                p.lat_deg, p.lon_deg, p.alt_m
            )
        }
        None => v.to_string(),
    }
}

fn plan_error(e: PlanError, loaded: Option<&Loaded>) -> anyhow::Error {
    let where_ = match &e {
        PlanError::StartBlocked { voxel, .. } => Some(("start", *voxel)),
        PlanError::GoalBlocked { voxel, .. } => Some(("goal", *voxel)),
        _ => None,
    };
    let msg = match (where_, loaded) {
        (Some((which, v)), Some(_)) => format!("{e} ({which} {})", describe(loaded, v)),
        _ => e.to_string(),
    };
    let class = match e {
        PlanError::StartBlocked { .. }
        | PlanError::GoalBlocked { .. }
        | PlanError::NoPath { .. } => ExitClass::NoPlan,
        _ => ExitClass::BadInput,
    };
    classify(anyhow::anyhow!(msg), class)
}

/// Per-column tallest building (metres; 0 where none), for the side profile.
fn building_heights(loaded: &Loaded) -> Vec<f64> {
    let g = loaded.airspace.grid;
    let mut h = vec![0.0f64; g.columns()];
    for b in &loaded.city.buildings {
        for (i, j) in columns_overlapping(&g, &b.footprint) {
            let c = j * g.nx + i;
            h[c] = h[c].max(b.height_m);
        }
    }
    h
}

/// Everything `plan` computed, for the summary and the files.
pub struct PlanOutcome {
    /// The planner's result.
    pub result: PlanResult,
    /// Metrics of the voxel path.
    pub metrics: PathMetrics,
    /// Seconds spent planning.
    pub plan_seconds: f64,
    /// The mission (scenario input only).
    pub mission: Option<Mission>,
    /// Waypoint report (scenario input only).
    pub waypoints: Option<WaypointReport>,
    /// Files written.
    pub files: Vec<String>,
}

/// Run `plan`.
pub fn run(args: PlanArgs) -> Result<()> {
    let outcome = execute(&args)?;
    print!("{}", summary(&args, &outcome));
    if let (Some(addr), Some(mission)) = (&args.upload, &outcome.mission) {
        let up = super::upload::UploadArgs {
            link: super::upload::LinkArgs {
                connect: addr.clone(),
                target_system: None,
                target_component: None,
                signing_key: None,
                timeout_ms: 1500,
                item_timeout_ms: 250,
                retries: 5,
                heartbeat_timeout_ms: 5000,
            },
            plan: None,
            mission_json: None,
            fence: true,
            rally: false,
            clear: false,
            no_verify: false,
        };
        super::upload::send(mission, &up)?;
    }
    Ok(())
}

/// Plan, build the mission and write the files; returns what was done.
pub fn execute(args: &PlanArgs) -> Result<PlanOutcome> {
    if !(args.distance_weight.is_finite() && args.distance_weight >= 0.0) {
        return Err(classify(
            anyhow::anyhow!(
                "--distance-weight {}: must be a finite number ≥ 0",
                args.distance_weight
            ),
            ExitClass::BadInput,
        ));
    }
    if args.max_items < 3 {
        return Err(classify(
            anyhow::anyhow!(
                "--max-items {}: must be at least 3 (takeoff, a waypoint and the end)",
                args.max_items
            ),
            ExitClass::BadInput,
        ));
    }
    if let Some(t) = args.risk_tolerance {
        if !(t.is_finite() && t >= 0.0) {
            return Err(classify(
                anyhow::anyhow!("--risk-tolerance {t}: must be a finite C_total ≥ 0"),
                ExitClass::BadInput,
            ));
        }
    }
    if !(args.max_risk_increase.is_finite() && args.max_risk_increase >= 0.0) {
        return Err(classify(
            anyhow::anyhow!(
                "--max-risk-increase {}: must be a finite number of percent ≥ 0",
                args.max_risk_increase
            ),
            ExitClass::BadInput,
        ));
    }
    if !(args.acceptance_radius.is_finite() && args.acceptance_radius > 0.0) {
        return Err(classify(
            anyhow::anyhow!(
                "--acceptance-radius {}: must be a positive number of metres",
                args.acceptance_radius
            ),
            ExitClass::BadInput,
        ));
    }
    let p = load_problem(args)?;
    let objective = match args.objective {
        ObjectiveKind::Vertex => Objective::Vertex,
        ObjectiveKind::Exposure => Objective::Exposure {
            cruise_speed_mps: p.cruise_speed_mps,
        },
        ObjectiveKind::Distance => Objective::Distance {
            tie: match args.tie {
                TieKind::LeastRisk => Tie::LeastRisk,
                TieKind::MostRisk => Tie::MostRisk,
            },
        },
    };
    let q = Query::new(p.start, p.goal, objective)
        .with_distance_weight(args.distance_weight)
        .with_moves(args.moves);
    let t = Instant::now();
    let result = run_planner(args.planner, &p.map.grid, &p.map.total, &q, args.seed)
        .map_err(|e| plan_error(e, p.loaded.as_ref()))?;
    let plan_seconds = t.elapsed().as_secs_f64();
    let metrics = PathMetrics::compute(&p.map, &result.path, p.cruise_speed_mps);

    let mut mission = None;
    let mut report = None;
    let mut out = OutputSet::new();
    let name = args.name.clone().unwrap_or_else(|| p.name.clone());
    if let Some(loaded) = &p.loaded {
        let simplify = match args.simplify {
            SimplifyKind::None => Simplify::None,
            SimplifyKind::Collinear => Simplify::Collinear,
            SimplifyKind::LineOfSight => Simplify::LineOfSight {
                risk_tolerance: args.risk_tolerance,
                max_risk_increase: args.max_risk_increase / 100.0,
            },
        };
        let opts = MissionOptions {
            frame: match args.frame {
                FrameKind::Relative => AltFrame::Relative,
                FrameKind::Terrain => AltFrame::Terrain,
                FrameKind::Amsl => AltFrame::Amsl,
            },
            acceptance_radius_m: args.acceptance_radius,
            end: match args.end {
                EndKind::Land => End::Land,
                EndKind::Rtl => End::Rtl,
            },
            change_speed: !args.no_change_speed,
            simplify,
            cruise_speed_mps: p.cruise_speed_mps,
            max_items: args.max_items,
        };
        let (m, rep) = build_mission(
            &loaded.airspace,
            &p.map,
            &loaded.city.no_fly,
            &result.path,
            &opts,
        )
        .map_err(|e| match e {
            // One violation per line in the library; "; " between them on the command line.
            MissionError::Refused(v) => {
                let eq21 = args.moves == Moves::Eq21
                    && v.0.iter().any(|x| x.kind == ViolationKind::Obstacle);
                anyhow::anyhow!(
                    "mission refused: {}{}",
                    v.to_string().replace('\n', "; "),
                    if eq21 {
                        " (planned with --moves eq21, whose diagonals may pass an obstacle's edge or corner: plan with --moves safe)"
                    } else {
                        ""
                    }
                )
            }
            other => anyhow::Error::new(other),
        })
        .class(ExitClass::Safety)?;
        if args.out.is_some() {
            let ctx = CheckContext {
                airspace: &loaded.airspace,
                obstacles: Some(&p.map.obstacle),
            };
            let flown: Vec<_> = rep
                .waypoints
                .iter()
                .map(|&v| loaded.airspace.voxel_position(v))
                .collect();
            let files = riskroute::export::render(&m, Some(&ctx), Some(&flown)).map_err(|v| {
                classify(
                    anyhow::anyhow!("mission refused: {}", v.to_string().replace('\n', "; ")),
                    ExitClass::Safety,
                )
            })?;
            out.add(format!("{name}.plan"), files.plan);
            out.add(format!("{name}.waypoints"), files.waypoints);
            out.add(format!("{name}.geojson"), files.geojson);
            add_pictures(&mut out, loaded, &p.map, &result.path, &rep)?;
            add_risk_outputs(
                &mut out,
                loaded,
                &p.map,
                Some(&local_polyline(&p.map.grid, &rep.waypoints)),
            )?;
        }
        mission = Some(m);
        report = Some(rep);
    }
    let mut files = Vec::new();
    if let Some(dir) = &args.out {
        let path_json = json!({
            "riskroute_version": env!("CARGO_PKG_VERSION"),
            "name": name,
            "planner": args.planner.name(),
            "objective": format!("{:?}", args.objective).to_lowercase(),
            "tie": format!("{:?}", args.tie),
            "distance_weight_per_m": args.distance_weight,
            "moves": args.moves.name(),
            "start": [p.start.i, p.start.j, p.start.k],
            "goal": [p.goal.i, p.goal.j, p.goal.k],
            "path": result.path.iter().map(|v| [v.i, v.j, v.k]).collect::<Vec<_>>(),
            "cost": result.cost,
            "optimal": result.optimal,
            "expanded": result.expanded,
            "plan_seconds": plan_seconds,
            "metrics": metrics,
            "waypoints": report.as_ref().map(|r| r.waypoints.iter().map(|v| [v.i, v.j, v.k]).collect::<Vec<_>>()),
            "flown_risk_index": report.as_ref().map(|r| r.flown_risk),
            "flown_distance_km": report.as_ref().map(|r| r.flown_length_m / 1000.0),
            "simplify": report.as_ref().map(|r| r.simplify),
            "waypoints_collinear": report.as_ref().map(|r| r.collinear_waypoints),
            "flown_risk_index_collinear": report.as_ref().map(|r| r.collinear_flown_risk),
            "max_items": args.max_items,
            "weights": p.map.weights,
        });
        out.add(
            "path.json",
            serde_json::to_string_pretty(&path_json)? + "\n",
        );
        // An output folder that cannot be written is a bad --out (exit 2), not a bug.
        out.commit(dir).class(ExitClass::BadInput)?;
        files = out.names().map(String::from).collect();
    }
    Ok(PlanOutcome {
        result,
        metrics,
        plan_seconds,
        mission,
        waypoints: report,
        files,
    })
}

fn local_polyline(g: &GridSpec, pts: &[Voxel]) -> Vec<(f64, f64)> {
    pts.iter().map(|&v| g.column_centroid(v.i, v.j)).collect()
}

fn add_pictures(
    out: &mut OutputSet,
    loaded: &Loaded,
    map: &RiskMap,
    path: &[Voxel],
    rep: &WaypointReport,
) -> Result<()> {
    let g = map.grid;
    let top = render_paths(
        map,
        &map.total,
        LayerView::MaxProjection,
        &format!("{}: planned path over the risk map", loaded.scenario.name),
        &loaded.city,
        &[
            ("voxel path", local_polyline(&g, path), 0),
            ("flown waypoints", local_polyline(&g, &rep.waypoints), 1),
        ],
        "C_total, max over layers",
    )
    .context("rendering the top view")?;
    out.add("path_top.png", top);
    let heights = building_heights(loaded);
    let mut dist = Vec::with_capacity(path.len());
    let mut alt = Vec::with_capacity(path.len());
    let mut ground = Vec::with_capacity(path.len());
    let mut d = 0.0;
    for (n, &v) in path.iter().enumerate() {
        if n > 0 {
            let a = path[n - 1];
            d += g.l_xy_m
                * (((v.i as f64 - a.i as f64).powi(2) + (v.j as f64 - a.j as f64).powi(2)).sqrt());
        }
        dist.push(d);
        alt.push(g.layer_altitude(v.k));
        ground.push((d, heights[v.j * g.nx + v.i]));
    }
    let prof = render_profile(
        &dist,
        &alt,
        &ground,
        loaded.airspace.ceiling_m,
        &format!("{}: side profile", loaded.scenario.name),
    )
    .context("rendering the side profile")?;
    out.add("path_profile.png", prof);
    Ok(())
}

/// The one-screen summary.
pub fn summary(args: &PlanArgs, o: &PlanOutcome) -> String {
    let m = &o.metrics;
    let mut s = String::new();
    let row = |s: &mut String, k: &str, v: String| {
        let _ = writeln!(s, "  {k:<28} {v}");
    };
    let _ = writeln!(
        s,
        "plan ({} planner, {:?} objective, {} moves)",
        args.planner.name(),
        args.objective,
        args.moves
    );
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
    row(
        &mut s,
        "flight time",
        format!(
            "{:.0} s ({:.1} min)",
            m.flight_time_s,
            m.flight_time_s / 60.0
        ),
    );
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
                args.max_items,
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
        if o.result.optimal {
            "yes".into()
        } else {
            "no".into()
        },
    );
    if !o.files.is_empty() {
        let _ = writeln!(
            s,
            "wrote {} files to {}: {}",
            o.files.len(),
            args.out.as_ref().unwrap().display(),
            o.files.join(", ")
        );
    }
    s
}
