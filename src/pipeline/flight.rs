//! One flight on a prepared map: route → planner → metrics → checked mission → files.

use super::context::{reweight, MapContext};
use super::endpoints::{resolve, vertical_leg, Resolved, Snap};
use super::files::{
    local_polyline, plan_pictures, risk_map_outputs, Contents, NamedFile, OutputFile,
};
use super::request::{tie_label, Choice, PlanRequest};
use super::{EndpointLocation, PipelineError};
use crate::export::path_json::{
    indices, FlightTimeJson, LatLonJson, PathJson, PlaceJson, SnapJson,
};
use crate::flight::endurance::{self, EnduranceMargin};
use crate::flight::FlightEstimate;
use crate::geo::LatLonAlt;
use crate::grid::Voxel;
use crate::metrics::PathMetrics;
use crate::mission::build::{build_mission, skeleton_mission, End};
use crate::mission::check::CheckContext;
use crate::mission::Mission;
use crate::planner::{self, Endpoint, PlanError, PlanResult, PlannerKind, Query};
use crate::report::PlanSource;
use crate::risk::model::UavProfile;
use crate::risk::RiskMap;
use crate::waypoints::WaypointReport;
use std::borrow::Cow;
use std::time::Instant;

/// What one flight produced. `'m` is the map's lifetime: the risk-map arrays among the files
/// borrow it ([`Contents::F64Npy`]) instead of holding a 32 B/voxel encoded copy.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanOutput<'m> {
    /// Base name of the mission files.
    pub name: String,
    /// The planner that ran: the one asked for, or for `auto` the exact planner it chose.
    pub planner_ran: PlannerKind,
    /// Start voxel.
    pub start: Voxel,
    /// Goal voxel.
    pub goal: Voxel,
    /// The start on Earth: where it is, what was asked, whether it moved.
    pub start_info: EndpointInfo,
    /// The goal on Earth.
    pub goal_info: EndpointInfo,
    /// The planner's result.
    pub result: PlanResult,
    /// Metrics of the voxel path.
    pub metrics: PathMetrics,
    /// Wall-clock time of the planner call, seconds.
    pub plan_seconds: f64,
    /// The checked mission (None for a raw cost grid).
    pub mission: Option<Mission>,
    /// The waypoint report (None for a raw cost grid).
    pub waypoints: Option<WaypointReport>,
    /// The mission's flight-time estimate (None for a raw cost grid).
    pub flight: Option<FlightEstimate>,
    /// The estimate against the UAV's endurance (None for a raw cost grid).
    pub endurance: Option<EnduranceMargin>,
    /// `.plan`, `.waypoints`, `.geojson`, `path_top.png`, `path_profile.png` (when asked for,
    /// with a mission).
    pub mission_files: Vec<NamedFile>,
    /// The risk-map files with the flown path drawn (when asked for, with a geography), the
    /// f64 arrays borrowed from the map planned on ([`super::risk_map_outputs`]).
    pub risk_map_files: Vec<OutputFile<'m>>,
    /// `path.json` (when the mission files were asked for).
    pub path_json: Option<NamedFile>,
    /// The offline HTML report `NAME.html`, built from all the files above (when the mission
    /// and the risk-map files were both asked for, with a geography).
    pub report_file: Option<NamedFile>,
}

impl<'m> PlanOutput<'m> {
    /// The name of every file, in the order `plan --out` writes and lists them: the mission
    /// files and pictures, the risk map, `path.json`, the report.
    pub fn file_names(&self) -> impl Iterator<Item = &str> {
        self.mission_files
            .iter()
            .map(|f| f.name.as_str())
            .chain(self.risk_map_files.iter().map(|f| f.name.as_str()))
            .chain(self.path_json.iter().map(|f| f.name.as_str()))
            .chain(self.report_file.iter().map(|f| f.name.as_str()))
    }

    /// Move every file out (in the order of [`PlanOutput::file_names`]), leaving the rest: a
    /// caller that writes them need not hold two copies of a large map.
    pub fn take_files(&mut self) -> Vec<OutputFile<'m>> {
        let mut all: Vec<OutputFile<'m>> = std::mem::take(&mut self.mission_files)
            .into_iter()
            .map(OutputFile::from)
            .collect();
        all.append(&mut self.risk_map_files);
        all.extend(self.path_json.take().map(OutputFile::from));
        all.extend(self.report_file.take().map(OutputFile::from));
        all
    }

    /// The same output with every file's bytes held (the arrays encoded): for a map that does
    /// not outlive the plan (a copy reweighted for `--risks`).
    pub fn into_owned(self) -> PlanOutput<'static> {
        PlanOutput {
            risk_map_files: self
                .risk_map_files
                .into_iter()
                .map(|f| OutputFile::from(NamedFile::from(f)))
                .collect(),
            ..self
        }
    }
}

/// An endpoint of a planned flight on Earth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EndpointInfo {
    /// The voxel centroid: lat/lon of its column centroid, altitude AMSL (None for a raw cost
    /// grid).
    pub position: Option<LatLonAlt>,
    /// The point asked for as LAT,LON (degrees).
    pub asked_latlon: Option<(f64, f64)>,
    /// The move to the nearest free column, if there was one.
    pub snap: Option<Snap>,
}

impl EndpointInfo {
    fn new(ctx: &MapContext, r: &Resolved) -> EndpointInfo {
        EndpointInfo {
            position: ctx.geography().map(|g| g.airspace.voxel_position(r.voxel)),
            asked_latlon: r.asked_latlon,
            snap: r.snap,
        }
    }

    /// The endpoint in `path.json` (None without a place on Earth).
    pub fn to_json(&self) -> Option<PlaceJson> {
        Some(PlaceJson {
            position: self.position?,
            asked: self
                .asked_latlon
                .map(|(lat_deg, lon_deg)| LatLonJson { lat_deg, lon_deg }),
            snapped: self.snap.map(|s| SnapJson {
                from: indices(s.from),
                moved_m: s.moved_m,
                radius_m: s.radius_m,
            }),
        })
    }
}

/// The files of one flight, as a [`PlanSource`] for the report (borrowed, nothing copied: the
/// risk-map arrays are handed over as the map's values, [`PlanSource::f64_array`]).
struct Produced<'a, 'm>(&'a PlanOutput<'m>);

impl PlanSource for Produced<'_, '_> {
    fn read(&self, name: &str) -> std::io::Result<Option<Cow<'_, [u8]>>> {
        let o = self.0;
        if let Some(f) = o
            .mission_files
            .iter()
            .chain(&o.path_json)
            .chain(&o.report_file)
            .find(|f| f.name == name)
        {
            return Ok(Some(Cow::Borrowed(f.bytes.as_slice())));
        }
        Ok(o.risk_map_files
            .iter()
            .find(|f| f.name == name)
            .map(|f| match &f.contents {
                Contents::Bytes(b) => Cow::Borrowed(b.as_slice()),
                array => Cow::Owned(array.clone().into_bytes()),
            }))
    }

    fn f64_array(&self, name: &str) -> Option<([usize; 3], &[f64])> {
        self.0
            .risk_map_files
            .iter()
            .find(|f| f.name == name)
            .and_then(|f| match f.contents {
                Contents::F64Npy { shape, values } => Some((shape.map(|d| d as usize), values)),
                Contents::Bytes(_) => None,
            })
    }
}

/// The map a request plans on: the context's, or for a restriction to some risk categories a
/// copy with the total rebuilt (the same bytes as building the map with those weights).
pub(super) fn map_for<'a>(
    ctx: &'a MapContext,
    req: &PlanRequest,
) -> Result<Cow<'a, RiskMap>, PipelineError> {
    let Some(categories) = &req.risks else {
        return Ok(Cow::Borrowed(ctx.map()));
    };
    let Some(geo) = ctx.geography() else {
        return Err(PipelineError::RisksOnRawGrid);
    };
    let w = geo
        .scenario
        .risk
        .weights
        .restrict(categories)
        .map_err(|error| PipelineError::Risks {
            categories: categories.clone(),
            error,
        })?;
    Ok(if w == ctx.map().weights {
        Cow::Borrowed(ctx.map())
    } else {
        Cow::Owned(reweight(ctx.map(), w))
    })
}

/// Plan one flight on `ctx`: resolve the route, run the planner, compute the metrics, build and
/// check the mission (scenario input), and render the files `req.files` asks for. Pure: reads
/// only `ctx` and `req`, writes nothing to disk, so flights can run in parallel on one context.
pub fn plan<'c>(ctx: &'c MapContext, req: &PlanRequest) -> Result<PlanOutput<'c>, PipelineError> {
    req.check()?;
    let map = map_for(ctx, req)?;
    let (start, goal) = endpoints(ctx, req, &map)?;
    within_reach(ctx, req, start.voxel, goal.voxel)?;
    let q = query(ctx, req, start.voxel, goal.voxel);
    let t = Instant::now();
    let run = run_planner(req, &map, &q).map_err(|error| plan_error(ctx, error))?;
    let plan_seconds = t.elapsed().as_secs_f64();
    let ends = (start, goal);
    match map {
        Cow::Borrowed(map) => finish(ctx, req, map, ends, run, plan_seconds),
        Cow::Owned(map) => {
            finish(ctx, req, &map, ends, run, plan_seconds).map(PlanOutput::into_owned)
        }
    }
}

/// The planner `req` names on `map` (what `auto` chose, in the result).
pub(super) fn run_planner(
    req: &PlanRequest,
    map: &RiskMap,
    q: &Query,
) -> Result<planner::kind::PlannerRun, PlanError> {
    planner::kind::run_with(
        req.planner,
        &map.grid,
        &map.total,
        q,
        &planner::kind::PlannerParams::default(),
        req.seed,
    )
}

/// The start and goal of `req` on `map`: the places resolved, then the takeoff and landing
/// columns checked (and snapped, with `req.snap_m`).
pub(super) fn endpoints(
    ctx: &MapContext,
    req: &PlanRequest,
    map: &RiskMap,
) -> Result<(Resolved, Resolved), PipelineError> {
    let g = map.grid;
    let route = ctx.route();
    let mut start = resolve(ctx, &g, Endpoint::Start, req.from, route.map(|r| r.start))?;
    let mut goal = resolve(ctx, &g, Endpoint::Goal, req.to, route.map(|r| r.goal))?;
    // The mission's vertical legs: takeoff from the start column, landing in the goal column.
    if let Some(geo) = ctx.geography() {
        start = vertical_leg(&geo.airspace, map, Endpoint::Start, start, req.snap_m)?;
        if req.mission.end == End::Land {
            goal = vertical_leg(&geo.airspace, map, Endpoint::Goal, goal, req.snap_m)?;
        }
    }
    Ok((start, goal))
}

/// The planner's query of `req` from `start` to `goal`.
pub(super) fn query(ctx: &MapContext, req: &PlanRequest, start: Voxel, goal: Voxel) -> Query {
    Query::new(
        start,
        goal,
        req.objective.objective(ctx.cruise_speed_mps(), req.tie),
    )
    .with_distance_weight(req.distance_weight_per_m)
    .with_moves(req.moves)
}

/// Everything after the search: metrics, the mission and its check, the files `req` asks for.
pub(super) fn finish<'m>(
    ctx: &MapContext,
    req: &PlanRequest,
    map: &'m RiskMap,
    (start, goal): (Resolved, Resolved),
    run: planner::kind::PlannerRun,
    plan_seconds: f64,
) -> Result<PlanOutput<'m>, PipelineError> {
    let (planner_ran, result) = (run.kind, run.plan);
    let g = map.grid;
    let (start_info, goal_info) = (
        EndpointInfo::new(ctx, &start),
        EndpointInfo::new(ctx, &goal),
    );
    let (start, goal) = (start.voxel, goal.voxel);
    let cruise = ctx.cruise_speed_mps();
    let metrics = PathMetrics::compute(map, &result.path, cruise);
    let name = req.name.clone().unwrap_or_else(|| ctx.name().to_string());

    let mut out = PlanOutput {
        name,
        planner_ran,
        start,
        goal,
        start_info,
        goal_info,
        metrics,
        plan_seconds,
        mission: None,
        waypoints: None,
        flight: None,
        endurance: None,
        mission_files: Vec::new(),
        risk_map_files: Vec::new(),
        path_json: None,
        report_file: None,
        result,
    };
    if let Some(geo) = ctx.geography() {
        let path = &out.result.path;
        let opts = req.mission.options(cruise);
        let (mission, report) = build_mission(&geo.airspace, map, &geo.city.no_fly, path, &opts)
            .map_err(|error| PipelineError::Mission {
                error,
                moves: req.moves,
            })?;
        let (estimate, margin) = flight_time(&mission, &geo.scenario.risk.uav, req)?;
        out.flight = Some(estimate);
        out.endurance = Some(margin);
        if req.files.mission {
            let check = CheckContext {
                airspace: &geo.airspace,
                obstacles: Some(&map.obstacle),
            };
            let flown: Vec<_> = report
                .waypoints
                .iter()
                .map(|&v| geo.airspace.voxel_position(v))
                .collect();
            let files = crate::export::render(&mission, Some(&check), Some(&flown))
                .map_err(PipelineError::Refused)?;
            let n = &out.name;
            out.mission_files = vec![
                NamedFile::new(format!("{n}.plan"), files.plan),
                NamedFile::new(format!("{n}.waypoints"), files.waypoints),
                NamedFile::new(format!("{n}.geojson"), files.geojson),
            ];
            out.mission_files
                .extend(plan_pictures(geo, map, path, &report.waypoints)?);
        }
        if req.files.risk_map {
            let drawn = local_polyline(&g, &report.waypoints);
            out.risk_map_files = risk_map_outputs(geo, map, Some(&drawn))?;
        }
        out.mission = Some(mission);
        out.waypoints = Some(report);
    }
    if req.files.mission {
        let text = path_json(req, &out, map)
            .to_json()
            .map_err(|source| PipelineError::Json {
                what: "path.json",
                source,
            })?;
        out.path_json = Some(NamedFile::new("path.json", text));
        if req.files.risk_map && out.mission.is_some() {
            let r = crate::report::build(&Produced(&out)).map_err(PipelineError::Report)?;
            out.report_file = Some(NamedFile::new(r.file_name(), r.html));
        }
    }
    Ok(out)
}

fn path_json(req: &PlanRequest, out: &PlanOutput<'_>, map: &RiskMap) -> PathJson {
    let r = &out.result;
    PathJson {
        riskroute_version: env!("CARGO_PKG_VERSION").to_string(),
        name: out.name.clone(),
        planner: req.planner.name().to_string(),
        planner_ran: out.planner_ran.name().to_string(),
        objective: Choice::name(req.objective).to_string(),
        tie: tie_label(req.tie).to_string(),
        distance_weight_per_m: req.distance_weight_per_m,
        moves: req.moves,
        start: indices(out.start),
        goal: indices(out.goal),
        start_place: out.start_info.to_json(),
        goal_place: out.goal_info.to_json(),
        path: r.path.iter().map(|&v| indices(v)).collect(),
        cost: r.cost,
        optimal: r.optimal,
        expanded: r.expanded,
        plan_seconds: out.plan_seconds,
        metrics: out.metrics.clone(),
        waypoints: out
            .waypoints
            .as_ref()
            .map(|w| w.waypoints.iter().map(|&v| indices(v)).collect()),
        flown_risk_index: out.waypoints.as_ref().map(|w| w.flown_risk),
        flown_distance_km: out.waypoints.as_ref().map(|w| w.flown_length_m / 1000.0),
        simplify: out.waypoints.as_ref().map(|w| w.simplify),
        waypoints_collinear: out.waypoints.as_ref().map(|w| w.collinear_waypoints),
        flown_risk_index_collinear: out.waypoints.as_ref().map(|w| w.collinear_flown_risk),
        max_items: out.mission.as_ref().map(|_| req.mission.max_items),
        flight_time: out
            .flight
            .as_ref()
            .map(|f| FlightTimeJson::new(f, out.metrics.flight_time_s)),
        endurance: out.endurance,
        weights: map.weights,
    }
}

/// The mission's flight-time estimate and the endurance check: beyond the usable endurance is a
/// safety refusal (before any file is rendered) unless the request allows it.
fn flight_time(
    m: &Mission,
    uav: &UavProfile,
    req: &PlanRequest,
) -> Result<(FlightEstimate, EnduranceMargin), PipelineError> {
    let est = crate::flight::estimate(m, uav.flight_time_autopilot, &uav.nav)
        .map_err(PipelineError::FlightTime)?;
    match endurance::check(
        est.airborne_s,
        uav.endurance_s,
        uav.reserve,
        m.cruise_speed_mps,
    ) {
        Ok(margin) => Ok((est, margin)),
        Err(e) if req.allow_beyond_endurance => Ok((est, e.margin)),
        Err(error) => Err(PipelineError::Endurance {
            error,
            autopilot: est.autopilot.name(),
            uav: uav.name.clone(),
        }),
    }
}

/// Before the search: the endurance check on the lower bound of the airborne time of every
/// mission from `start` to `goal` that `req` could fly ([`crate::flight::bound`]; at most
/// `max_items` waypoints, since a longer mission is refused). Refused when even the bound is
/// beyond the usable endurance; nothing to check for a raw cost grid or with
/// `allow_beyond_endurance`.
pub(super) fn within_reach(
    ctx: &MapContext,
    req: &PlanRequest,
    start: Voxel,
    goal: Voxel,
) -> Result<(), PipelineError> {
    let Some(geo) = ctx.geography() else {
        return Ok(());
    };
    if req.allow_beyond_endurance {
        return Ok(());
    }
    let opts = req.mission.options(ctx.cruise_speed_mps());
    let skeleton =
        skeleton_mission(&geo.airspace, &geo.city.no_fly, start, goal, &opts).map_err(|error| {
            PipelineError::Mission {
                error,
                moves: req.moves,
            }
        })?;
    let uav = &geo.scenario.risk.uav;
    let autopilot = uav.flight_time_autopilot;
    let bound =
        crate::flight::bound::airborne_lower_bound(&skeleton, autopilot, &uav.nav, opts.max_items)
            .map_err(PipelineError::FlightTime)?;
    match endurance::check(bound, uav.endurance_s, uav.reserve, opts.cruise_speed_mps) {
        Ok(_) => Ok(()),
        Err(e) => Err(PipelineError::Endurance {
            error: endurance::BeyondEndurance {
                lower_bound: true,
                ..e
            },
            autopilot: autopilot.name(),
            uav: uav.name.clone(),
        }),
    }
}

/// A planner error, with the blocked endpoint's place on Earth when the map has one.
pub(super) fn plan_error(ctx: &MapContext, error: PlanError) -> PipelineError {
    let blocked = match &error {
        PlanError::StartBlocked { voxel, .. } => Some((Endpoint::Start, *voxel)),
        PlanError::GoalBlocked { voxel, .. } => Some((Endpoint::Goal, *voxel)),
        _ => None,
    };
    let location = match (blocked, ctx.geography()) {
        (Some((which, voxel)), Some(geo)) => Some(Box::new(EndpointLocation {
            which,
            voxel,
            position: geo.airspace.voxel_position(voxel),
        })),
        _ => None,
    };
    PipelineError::Plan { error, location }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridSpec;
    use crate::pipeline::context::tests::paper;
    use crate::pipeline::{prepare, ErrorKind, FileSet, ObjectiveKind, Place};
    use crate::planner::PlannerKind;

    /// What two runs of one request share (everything but the planner's wall-clock time).
    fn same(a: &PlanOutput, b: &PlanOutput) -> bool {
        a.result == b.result
            && a.metrics == b.metrics
            && a.waypoints == b.waypoints
            && a.mission
                .as_ref()
                .zip(b.mission.as_ref())
                .is_none_or(|(x, y)| x.same_as(y))
            && a.mission_files == b.mission_files
            && encoded(&a.risk_map_files) == encoded(&b.risk_map_files)
    }

    /// Files as their bytes (a borrowed array encoded).
    fn encoded(files: &[OutputFile<'_>]) -> Vec<NamedFile> {
        files.iter().cloned().map(NamedFile::from).collect()
    }

    /// The risk-map arrays of a plan borrow the context's map (no 32 B/voxel encoded copy, and
    /// the report reads them as they are); a plan on a copy reweighted for `risks` holds them
    /// encoded. Both are the bytes the in-memory rendering gives.
    #[test]
    fn plan_borrows_the_maps_arrays() {
        let ctx = prepare(paper());
        let req = PlanRequest {
            files: FileSet::ALL,
            ..PlanRequest::default()
        };
        let out = plan(&ctx, &req).unwrap();
        let borrowed: Vec<(&str, *const f64)> = out
            .risk_map_files
            .iter()
            .filter_map(|f| match f.contents {
                Contents::F64Npy { values, .. } => Some((f.name.as_str(), values.as_ptr())),
                Contents::Bytes(_) => None,
            })
            .collect();
        let m = ctx.map();
        assert_eq!(
            borrowed,
            [
                ("risk.npy", m.total.as_ptr()),
                ("risk_fatality.npy", m.fatality.as_ptr()),
                ("risk_property.npy", m.property.as_ptr()),
                ("risk_noise.npy", m.noise.as_ptr()),
            ]
        );
        let drawn = local_polyline(&m.grid, &out.waypoints.as_ref().unwrap().waypoints);
        let geo = ctx.geography().unwrap();
        let in_memory = super::super::files::risk_map_files(geo, m, Some(&drawn)).unwrap();
        assert_eq!(encoded(&out.risk_map_files), in_memory);
        assert!(out.report_file.is_some());
        let noise_only = PlanRequest {
            risks: Some(vec![crate::risk::RiskCategory::Noise]),
            ..req
        };
        let owned = plan(&ctx, &noise_only).unwrap();
        assert!(owned
            .risk_map_files
            .iter()
            .all(|f| matches!(f.contents, Contents::Bytes(_))));
        assert_eq!(owned.risk_map_files.len(), out.risk_map_files.len());
        assert!(owned.report_file.is_some());
    }

    #[test]
    fn plan_renders_every_file_in_order() {
        let ctx = prepare(paper());
        let req = PlanRequest {
            files: FileSet::ALL,
            ..PlanRequest::default()
        };
        let out = plan(&ctx, &req).unwrap();
        let names: Vec<&str> = out.file_names().collect();
        assert_eq!(names.len(), 22, "{names:?}");
        let mut taken = out.clone();
        let moved: Vec<String> = taken.take_files().into_iter().map(|f| f.name).collect();
        assert_eq!(moved, names);
        assert!(taken.file_names().next().is_none());
        assert_eq!(
            names[..5],
            [
                "paper-6km.plan",
                "paper-6km.waypoints",
                "paper-6km.geojson",
                "path_top.png",
                "path_profile.png"
            ]
        );
        assert_eq!(names[5], "risk.npy");
        assert_eq!(names[20], "path.json");
        assert_eq!(names.last(), Some(&"paper-6km.html"));
        let pj = PathJson::from_json(
            std::str::from_utf8(&out.path_json.as_ref().unwrap().bytes).unwrap(),
        )
        .unwrap();
        assert_eq!(pj.path.len(), out.result.path.len());
        assert_eq!(pj.metrics, out.metrics);
        assert_eq!(
            pj.waypoints.unwrap().len(),
            out.waypoints.unwrap().waypoints.len()
        );
        // Without files: the same mission, nothing rendered.
        let bare = plan(&ctx, &PlanRequest::default()).unwrap();
        assert!(bare.file_names().next().is_none());
        assert!(bare.mission.unwrap().same_as(out.mission.as_ref().unwrap()));
    }

    /// One context, many flights on many threads: each flight's output is what it is alone.
    #[test]
    fn flights_on_one_context_in_parallel_equal_flights_alone() {
        let ctx = prepare(paper());
        let requests: Vec<PlanRequest> = [
            (None, PlannerKind::Dijkstra, ObjectiveKind::Vertex),
            (
                Some([5, 50, 1]),
                PlannerKind::Astar,
                ObjectiveKind::Exposure,
            ),
            (
                Some([30, 2, 0]),
                PlannerKind::Dijkstra,
                ObjectiveKind::Distance,
            ),
            (Some([58, 10, 3]), PlannerKind::EdaRa, ObjectiveKind::Vertex),
        ]
        .into_iter()
        .map(|(to, planner, objective)| PlanRequest {
            to: to.map(|[i, j, k]| Place::Voxel { i, j, k }),
            planner,
            objective,
            files: FileSet {
                mission: true,
                risk_map: false,
            },
            ..PlanRequest::default()
        })
        .collect();
        let alone: Vec<PlanOutput> = requests.iter().map(|r| plan(&ctx, r).unwrap()).collect();
        let together: Vec<PlanOutput> = std::thread::scope(|s| {
            let handles: Vec<_> = requests
                .iter()
                .map(|r| s.spawn(|| plan(&ctx, r).unwrap()))
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        });
        for (n, (a, b)) in alone.iter().zip(&together).enumerate() {
            assert!(same(a, b), "flight {n} differs when planned in parallel");
        }
        assert!(alone[0].result.path != alone[1].result.path);
    }

    #[test]
    fn refusals_have_their_kind() {
        let ctx = prepare(paper());
        let kind = |req: PlanRequest| plan(&ctx, &req).unwrap_err().kind();
        let outside = PlanRequest {
            to: Some(Place::Voxel { i: 60, j: 0, k: 0 }),
            ..PlanRequest::default()
        };
        let e = plan(&ctx, &outside).unwrap_err();
        assert_eq!(
            e.to_string(),
            "goal (60, 0, 0) is outside the grid (0..60, 0..60, 0..4)"
        );
        assert_eq!(e.kind(), ErrorKind::BadInput);
        let bad_lambda = PlanRequest {
            distance_weight_per_m: -1.0,
            ..PlanRequest::default()
        };
        assert_eq!(kind(bad_lambda), ErrorKind::BadInput);
        // A voxel inside a building of the synthetic city.
        let blocked = (0..ctx.map().grid.len())
            .find(|&i| ctx.map().obstacle[i])
            .map(|i| ctx.map().grid.voxel(i))
            .unwrap();
        let req = PlanRequest {
            from: Some(Place::Voxel {
                i: blocked.i as i64,
                j: blocked.j as i64,
                k: blocked.k as i64,
            }),
            ..PlanRequest::default()
        };
        let e = plan(&ctx, &req).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::NoPlan);
        assert!(e.to_string().contains(" at lat "), "{e}");

        // A raw grid: no categories to restrict, no place on Earth to name.
        let raw = MapContext::from_cost_grid(
            RiskMap::from_raw_costs(
                GridSpec {
                    nx: 3,
                    ny: 2,
                    nz: 1,
                    l_xy_m: 1.0,
                    l_z_m: 1.0,
                },
                vec![1.0, f64::INFINITY, 1.0, 1.0, 1.0, 1.0],
            ),
            "raw".into(),
        );
        let e = plan(
            &raw,
            &PlanRequest {
                risks: Some(vec![crate::risk::RiskCategory::Noise]),
                ..PlanRequest::default()
            },
        )
        .unwrap_err();
        assert!(matches!(e, PipelineError::RisksOnRawGrid));
        let e = plan(
            &raw,
            &PlanRequest {
                from: Some(Place::Voxel { i: 1, j: 0, k: 0 }),
                ..PlanRequest::default()
            },
        )
        .unwrap_err();
        assert_eq!(e.kind(), ErrorKind::NoPlan);
        assert!(!e.to_string().contains(" at lat "), "{e}");
        let ok = plan(
            &raw,
            &PlanRequest {
                files: FileSet::ALL,
                ..PlanRequest::default()
            },
        )
        .unwrap();
        assert!(ok.mission.is_none());
        let names: Vec<&str> = ok.file_names().collect();
        assert_eq!(names, ["path.json"]);
    }
}
