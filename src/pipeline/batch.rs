//! Many flights on one map (`plan --map DIR --requests flights.csv --out OUT/`): the requests
//! file, the batch run and its summary.
//!
//! **Requests file**: plain comma-separated text (no quoting), a header row, then one flight per
//! row. Columns, in any order: `id` (a safe folder name: letters, digits, `-`, `_`, `.`, not
//! starting with `.`, at most 64 characters, not `summary.csv`), the start as `from_lat,from_lon`
//! (degrees, optional `from_layer`, default 0) or as a voxel `from_i,from_j,from_k`, the goal
//! likewise (`to_…`), and an optional `end` (`land` or `rtl`; empty = the command line's). Blank
//! lines are skipped. A file with a bad row (a missing or unknown column, a number that does not
//! parse, a duplicate or unsafe id) is refused whole, before anything is planned, naming the
//! line ([`RequestsError`]); a flight that cannot be planned is a `refused` row of the summary
//! and never stops the others.
//!
//! **Run** ([`plan_batch`]): every flight is the base request with its own endpoints, end and
//! name (its id). With the Dijkstra planner and the vertex or exposure objective, the flights
//! that start from the same voxel share one search ([`crate::planner::tree`]): one tree, stopped
//! once their goals are all settled, every path read off it, each the path a search of its own
//! returns (so the mission and its files
//! are the same; `expanded` and the planning time are the shared search's). Other planners and
//! objectives plan each flight alone. Searches and flights run in parallel on all cores (rayon).

use super::endpoints::Resolved;
use super::flight::{endpoints, finish, map_for, plan_error, query, run_planner, within_reach};
use super::{MapContext, PipelineError, Place, PlanOutput, PlanRequest};
use crate::mission::build::End;
use crate::planner::kind::PlannerRun;
use crate::planner::tree::dijkstra_tree_to;
use crate::planner::{self, CostField, Objective, PlannerKind};
use crate::risk::RiskMap;
use rayon::prelude::*;
use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::sync::Mutex;
use std::time::Instant;
use thiserror::Error;

/// One flight of a requests file.
#[derive(Debug, Clone, PartialEq)]
pub struct Flight {
    /// Its id (the name of its folder and of its mission files).
    pub id: String,
    /// Start.
    pub from: Place,
    /// Goal.
    pub to: Place,
    /// How the mission ends (None: the base request's).
    pub end: Option<End>,
}

impl Flight {
    /// The base request for this flight.
    pub fn request(&self, base: &PlanRequest) -> PlanRequest {
        let mut r = base.clone();
        r.from = Some(self.from);
        r.to = Some(self.to);
        if let Some(e) = self.end {
            r.mission.end = e;
        }
        r.name = Some(self.id.clone());
        r
    }
}

/// Why a requests file was refused (the whole file).
#[derive(Debug, Error)]
#[error("line {line}: {problem}")]
pub struct RequestsError {
    /// 1-based line number.
    pub line: usize,
    /// What is wrong.
    pub problem: RowProblem,
}

/// What is wrong with a line of a requests file.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RowProblem {
    /// The file has no header row.
    #[error("no header row (expected id,from_lat,from_lon,to_lat,to_lon)")]
    NoHeader,
    /// The header names a column twice.
    #[error("column {0:?} appears twice in the header")]
    DuplicateColumn(String),
    /// The header names a column this file format does not have.
    #[error("unknown column {0:?} (known: id, from_lat, from_lon, from_layer, from_i, from_j, from_k, to_lat, to_lon, to_layer, to_i, to_j, to_k, end)")]
    UnknownColumn(String),
    /// A required column is missing.
    #[error("no {0} column in the header")]
    MissingColumn(&'static str),
    /// An endpoint given both ways, or half of one.
    #[error(
        "give the {0} either as {0}_lat,{0}_lon (and optionally {0}_layer) or as {0}_i,{0}_j,{0}_k"
    )]
    PlaceColumns(&'static str),
    /// A row with another number of fields than the header.
    #[error("{got} fields, but the header has {expected}")]
    FieldCount {
        /// Fields in the header.
        expected: usize,
        /// Fields in the row.
        got: usize,
    },
    /// A quote character (the format has no quoting).
    #[error("quotes are not supported (plain comma-separated values only)")]
    Quote,
    /// A value that is not a finite number.
    #[error("{column} {value:?} is not a finite number")]
    Number {
        /// The column.
        column: &'static str,
        /// The text.
        value: String,
    },
    /// A value that is not an integer.
    #[error("{column} {value:?} is not an integer")]
    Integer {
        /// The column.
        column: &'static str,
        /// The text.
        value: String,
    },
    /// A latitude or longitude out of range.
    #[error("{column} {value} is out of range ({range})")]
    Range {
        /// The column.
        column: &'static str,
        /// The value.
        value: f64,
        /// The range, in words.
        range: &'static str,
    },
    /// An `end` that is neither land nor rtl.
    #[error("end {0:?}: expected land or rtl (or empty)")]
    End(String),
    /// An id that is not a safe folder name.
    #[error("id {id:?} {why}")]
    Id {
        /// The id.
        id: String,
        /// Why not.
        why: &'static str,
    },
    /// An id used before.
    #[error("id {id:?} is used on line {first} too")]
    DuplicateId {
        /// The id.
        id: String,
        /// Where it was first used.
        first: usize,
    },
    /// A header and no flight.
    #[error("no flights after the header")]
    NoFlights,
}

const COLUMNS: [&str; 14] = [
    "id",
    "from_lat",
    "from_lon",
    "from_layer",
    "from_i",
    "from_j",
    "from_k",
    "to_lat",
    "to_lon",
    "to_layer",
    "to_i",
    "to_j",
    "to_k",
    "end",
];

/// Longest id.
pub const MAX_ID_CHARS: usize = 64;

fn check_id(id: &str) -> Result<(), RowProblem> {
    let bad = |why| {
        Err(RowProblem::Id {
            id: id.to_string(),
            why,
        })
    };
    if id.is_empty() {
        return bad("is empty");
    }
    if id.chars().count() > MAX_ID_CHARS {
        return bad("is longer than 64 characters");
    }
    if id.starts_with('.') {
        return bad("starts with '.' (a hidden or parent folder)");
    }
    if !id
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
    {
        return bad("is not a safe folder name (letters, digits, '-', '_' and '.' only)");
    }
    if id == "summary.csv" {
        return bad("is the summary's file name");
    }
    Ok(())
}

/// Column indices of one endpoint.
enum PlaceCols {
    LatLon(usize, usize, Option<usize>),
    Voxel(usize, usize, usize),
}

fn place_cols(which: &'static str, col: &HashMap<&str, usize>) -> Result<PlaceCols, RowProblem> {
    let get = |s: &str| col.get(format!("{which}_{s}").as_str()).copied();
    match (
        get("lat"),
        get("lon"),
        get("layer"),
        get("i"),
        get("j"),
        get("k"),
    ) {
        (Some(a), Some(b), l, None, None, None) => Ok(PlaceCols::LatLon(a, b, l)),
        (None, None, None, Some(i), Some(j), Some(k)) => Ok(PlaceCols::Voxel(i, j, k)),
        (None, None, None, None, None, None) => {
            Err(RowProblem::MissingColumn(if which == "from" {
                "from_lat/from_lon"
            } else {
                "to_lat/to_lon"
            }))
        }
        _ => Err(RowProblem::PlaceColumns(which)),
    }
}

fn number(column: &'static str, v: &str) -> Result<f64, RowProblem> {
    v.parse::<f64>()
        .ok()
        .filter(|x| x.is_finite())
        .ok_or_else(|| RowProblem::Number {
            column,
            value: v.to_string(),
        })
}

fn integer(column: &'static str, v: &str) -> Result<i64, RowProblem> {
    v.parse::<i64>().map_err(|_| RowProblem::Integer {
        column,
        value: v.to_string(),
    })
}

/// The static name of column `idx` of the header.
fn name_of(header: &[&str], idx: usize) -> &'static str {
    COLUMNS
        .iter()
        .find(|c| **c == header[idx])
        .expect("header columns are known")
}

fn place(cols: &PlaceCols, header: &[&str], f: &[&str]) -> Result<Place, RowProblem> {
    match *cols {
        PlaceCols::LatLon(a, b, l) => {
            let (ca, cb) = (name_of(header, a), name_of(header, b));
            let lat_deg = number(ca, f[a])?;
            let lon_deg = number(cb, f[b])?;
            if !(-90.0..=90.0).contains(&lat_deg) {
                return Err(RowProblem::Range {
                    column: ca,
                    value: lat_deg,
                    range: "-90 to 90 degrees",
                });
            }
            if !(-180.0..=180.0).contains(&lon_deg) {
                return Err(RowProblem::Range {
                    column: cb,
                    value: lon_deg,
                    range: "-180 to 180 degrees",
                });
            }
            let layer = match l {
                Some(l) if !f[l].is_empty() => integer(name_of(header, l), f[l])?,
                _ => 0,
            };
            Ok(Place::LatLon {
                lat_deg,
                lon_deg,
                layer,
            })
        }
        PlaceCols::Voxel(i, j, k) => Ok(Place::Voxel {
            i: integer(name_of(header, i), f[i])?,
            j: integer(name_of(header, j), f[j])?,
            k: integer(name_of(header, k), f[k])?,
        }),
    }
}

fn split(l: &str) -> Vec<&str> {
    l.split(',').map(str::trim).collect()
}

/// Parse a requests file (module doc). The whole file is refused at its first bad line.
pub fn parse_requests(text: &str) -> Result<Vec<Flight>, RequestsError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(n, l)| (n + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty());
    let at = |line| move |problem| RequestsError { line, problem };
    let Some((hline, header)) = lines.next() else {
        return Err(at(1)(RowProblem::NoHeader));
    };
    if header.contains('"') {
        return Err(at(hline)(RowProblem::Quote));
    }
    let names = split(header);
    let mut col: HashMap<&str, usize> = HashMap::new();
    for (i, n) in names.iter().enumerate() {
        if !COLUMNS.contains(n) {
            return Err(at(hline)(RowProblem::UnknownColumn(n.to_string())));
        }
        if col.insert(n, i).is_some() {
            return Err(at(hline)(RowProblem::DuplicateColumn(n.to_string())));
        }
    }
    let id_col = *col
        .get("id")
        .ok_or(RowProblem::MissingColumn("id"))
        .map_err(at(hline))?;
    let from = place_cols("from", &col).map_err(at(hline))?;
    let to = place_cols("to", &col).map_err(at(hline))?;
    let end_col = col.get("end").copied();
    let mut flights = Vec::new();
    let mut seen: HashMap<String, usize> = HashMap::new();
    for (n, line) in lines {
        let row = || -> Result<Flight, RowProblem> {
            if line.contains('"') {
                return Err(RowProblem::Quote);
            }
            let f = split(line);
            if f.len() != names.len() {
                return Err(RowProblem::FieldCount {
                    expected: names.len(),
                    got: f.len(),
                });
            }
            let id = f[id_col];
            check_id(id)?;
            if let Some(&first) = seen.get(id) {
                return Err(RowProblem::DuplicateId {
                    id: id.to_string(),
                    first,
                });
            }
            let end = match end_col.map(|c| f[c]) {
                None | Some("") => None,
                Some("land") => Some(End::Land),
                Some("rtl") => Some(End::Rtl),
                Some(other) => return Err(RowProblem::End(other.to_string())),
            };
            Ok(Flight {
                id: id.to_string(),
                from: place(&from, &names, &f)?,
                to: place(&to, &names, &f)?,
                end,
            })
        };
        let flight = row().map_err(at(n))?;
        seen.insert(flight.id.clone(), n);
        flights.push(flight);
    }
    if flights.is_empty() {
        return Err(at(hline)(RowProblem::NoFlights));
    }
    Ok(flights)
}

/// How the flights of a batch are searched.
enum Job {
    /// Flights (indices) from one start voxel, sharing a search.
    Shared(Vec<usize>),
    /// One flight planned alone.
    Alone(usize),
}

/// Plan every flight of `flights` on `ctx` with the settings of `base` (module doc), calling
/// `each` once per flight, from the worker threads, as soon as it is done (to write its files,
/// advance a progress bar); returns what `each` returned, in the order of `flights`. A refusal
/// of the whole batch (bad settings in `base`, risk categories that cannot be restricted) is an
/// `Err`; a flight that cannot be planned is an `Err` passed to `each`.
pub fn plan_batch<R, F>(
    ctx: &MapContext,
    base: &PlanRequest,
    flights: &[Flight],
    each: F,
) -> Result<Vec<R>, PipelineError>
where
    R: Send,
    F: Fn(&Flight, Result<PlanOutput<'_>, PipelineError>) -> R + Sync,
{
    base.check()?;
    let map = map_for(ctx, base)?;
    let requests: Vec<PlanRequest> = flights.iter().map(|f| f.request(base)).collect();
    let results: Mutex<Vec<Option<R>>> = Mutex::new((0..flights.len()).map(|_| None).collect());
    let done = |n: usize, outcome: Result<PlanOutput<'_>, PipelineError>| {
        let r = each(&flights[n], outcome);
        results.lock().expect("no panic while holding the lock")[n] = Some(r);
    };
    // Resolve every flight's endpoints and refuse the goals out of reach (before any search, as
    // a flight planned alone); a flight refused there is done.
    let resolved: Vec<Option<(Resolved, Resolved)>> = requests
        .par_iter()
        .enumerate()
        .map(|(n, req)| {
            match endpoints(ctx, req, &map)
                .and_then(|e| within_reach(ctx, req, e.0.voxel, e.1.voxel).map(|()| e))
            {
                Ok(e) => Some(e),
                Err(e) => {
                    done(n, Err(e));
                    None
                }
            }
        })
        .collect();
    // One tree per origin answers what Dijkstra would for each flight: for the Dijkstra planner,
    // and for `auto` where it would run Dijkstra (its choice depends on the map and the
    // objective, not on the endpoints).
    // The cost field (validation, near-obstacle bits: a pass over the whole map) is built once
    // and shared by every tree. A map it refuses leaves every flight to plan alone, which reports
    // the refusal.
    let field = CostField::new(&map.grid, &map.total).ok();
    let dijkstra = match base.planner {
        PlannerKind::Dijkstra => true,
        PlannerKind::Auto => field.as_ref().is_some_and(|f| {
            let v = crate::grid::Voxel::new(0, 0, 0);
            planner::kind::auto_choice(f, &query(ctx, base, v, v)) == PlannerKind::Dijkstra
        }),
        _ => false,
    };
    let shared = dijkstra
        && field.is_some()
        && !matches!(
            base.objective.objective(1.0, base.tie),
            Objective::Distance { .. }
        );
    let mut by_start: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
    let mut jobs = Vec::new();
    for (n, e) in resolved.iter().enumerate() {
        if let Some((s, _)) = e {
            if shared {
                by_start.entry(map.grid.index(s.voxel)).or_default().push(n);
            } else {
                jobs.push(Job::Alone(n));
            }
        }
    }
    for (_, group) in by_start {
        match group.len() {
            1 => jobs.push(Job::Alone(group[0])),
            _ => jobs.push(Job::Shared(group)),
        }
    }
    let alone = |n: usize| {
        let (s, g) = resolved[n].expect("resolved");
        done(n, plan_alone(ctx, &requests[n], &map, (s, g)));
    };
    jobs.into_par_iter().for_each(|job| match job {
        Job::Alone(n) => alone(n),
        Job::Shared(group) => {
            let req = &requests[group[0]];
            let start = resolved[group[0]].as_ref().expect("resolved").0.voxel;
            let field = field.as_ref().expect("shared searches need the cost field");
            let t = Instant::now();
            let q = query(ctx, req, start, start);
            // The tree stops once its flights' goals are all expanded.
            let goals: Vec<_> = group
                .iter()
                .map(|&n| resolved[n].as_ref().expect("resolved").1.voxel)
                .collect();
            let tree = dijkstra_tree_to(
                field,
                start,
                q.objective,
                q.distance_weight,
                q.moves,
                Some(&goals),
            );
            let seconds = t.elapsed().as_secs_f64();
            match tree {
                Ok(Some(tree)) => group.into_par_iter().for_each(|n| {
                    let ends = resolved[n].expect("resolved");
                    let outcome = tree
                        .path_to(field, ends.1.voxel)
                        .map_err(|e| plan_error(ctx, e))
                        .and_then(|plan| {
                            let run = PlannerRun {
                                kind: PlannerKind::Dijkstra,
                                plan,
                                stats: None,
                            };
                            finish(ctx, &requests[n], &map, ends, run, seconds)
                        });
                    done(n, outcome);
                }),
                Ok(None) => group.into_par_iter().for_each(alone),
                Err(e) => group
                    .into_par_iter()
                    .for_each(|n| done(n, Err(plan_error(ctx, e.clone())))),
            }
        }
    });
    Ok(results
        .into_inner()
        .expect("no panic while holding the lock")
        .into_iter()
        .map(|r| r.expect("every flight is done once"))
        .collect())
}

/// One flight planned alone on `map` with its resolved endpoints (what [`super::plan`] does
/// after resolving them).
fn plan_alone<'m>(
    ctx: &MapContext,
    req: &PlanRequest,
    map: &'m RiskMap,
    ends: (Resolved, Resolved),
) -> Result<PlanOutput<'m>, PipelineError> {
    let q = query(ctx, req, ends.0.voxel, ends.1.voxel);
    let t = Instant::now();
    let run = run_planner(req, map, &q).map_err(|e| plan_error(ctx, e))?;
    finish(ctx, req, map, ends, run, t.elapsed().as_secs_f64())
}

/// One row of `summary.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct SummaryRow {
    /// The flight's id.
    pub id: String,
    /// Its plan, None when refused.
    pub planned: Option<Planned>,
    /// Why it was refused (one line), when it was.
    pub reason: Option<String>,
}

/// The numbers of a planned flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Planned {
    /// Length of the voxel path, km.
    pub distance_km: f64,
    /// Estimated airborne time (the autopilot model's), else at cruise speed alone, s.
    pub flight_time_s: f64,
    /// Σ C_total along the voxel path.
    pub risk_index: f64,
    /// Expected fatalities per flight.
    pub expected_fatalities: f64,
    /// Flown waypoints (NAV_WAYPOINT items), or voxels without a mission.
    pub waypoints: usize,
}

impl SummaryRow {
    /// The row of a planned flight.
    pub fn ok(id: &str, o: &PlanOutput) -> SummaryRow {
        let m = &o.metrics;
        SummaryRow {
            id: id.to_string(),
            planned: Some(Planned {
                distance_km: m.distance_km,
                flight_time_s: o.flight.as_ref().map_or(m.flight_time_s, |f| f.airborne_s),
                risk_index: m.risk_index,
                expected_fatalities: m.expected_fatalities,
                waypoints: o
                    .waypoints
                    .as_ref()
                    .map_or(o.result.path.len(), |w| w.waypoints.len()),
            }),
            reason: None,
        }
    }

    /// The row of a refused flight.
    pub fn refused(id: &str, reason: String) -> SummaryRow {
        SummaryRow {
            id: id.to_string(),
            planned: None,
            reason: Some(reason.replace(['\n', '\r'], " ")),
        }
    }
}

/// A CSV field, quoted (RFC 4180) when it holds a comma, a quote or a line break.
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The text of `summary.csv`: a header, then one row per flight.
pub fn summary_csv(rows: &[SummaryRow]) -> String {
    let mut s = String::from(
        "id,status,distance_km,flight_time_s,risk_index,expected_fatalities,waypoints,reason\n",
    );
    for r in rows {
        let _ = match &r.planned {
            Some(p) => writeln!(
                s,
                "{},ok,{:.3},{:.1},{:.4},{:.3e},{},",
                field(&r.id),
                p.distance_km,
                p.flight_time_s,
                p.risk_index,
                p.expected_fatalities,
                p.waypoints
            ),
            None => writeln!(
                s,
                "{},refused,,,,,,{}",
                field(&r.id),
                field(r.reason.as_deref().unwrap_or(""))
            ),
        };
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::context::tests::paper;
    use crate::pipeline::{plan, prepare, FileSet};

    fn voxel(i: i64, j: i64, k: i64) -> Place {
        Place::Voxel { i, j, k }
    }

    #[test]
    fn a_requests_file_is_read_with_its_columns_in_any_order() {
        let text = "\
to_lat, to_lon ,id,from_lat,from_lon,from_layer,end
1.3238,103.8534,f1,1.2704,103.8004,2,rtl

1.29,103.81,f-2.b,1.2704,103.8004,,
";
        let f = parse_requests(text).unwrap();
        assert_eq!(f.len(), 2);
        assert_eq!(f[0].id, "f1");
        assert_eq!(
            f[0].from,
            Place::LatLon {
                lat_deg: 1.2704,
                lon_deg: 103.8004,
                layer: 2
            }
        );
        assert_eq!(f[0].end, Some(End::Rtl));
        assert_eq!(f[1].end, None);
        assert!(matches!(f[1].from, Place::LatLon { layer: 0, .. }));
        let v =
            parse_requests("id,from_i,from_j,from_k,to_i,to_j,to_k\na,0,0,0,59,59,3\n").unwrap();
        assert_eq!((v[0].from, v[0].to), (voxel(0, 0, 0), voxel(59, 59, 3)));
    }

    #[test]
    fn a_bad_row_refuses_the_file_naming_its_line() {
        let head = "id,from_lat,from_lon,to_lat,to_lon\n";
        let cases: &[(&str, usize, &str)] = &[
            ("", 1, "no header row"),
            ("id,from_lat,from_lon\n", 1, "no to_lat/to_lon column"),
            (
                "id,from_lat,from_lon,to_lat\n",
                1,
                "give the to either as to_lat,to_lon",
            ),
            (
                "id,from_lat,from_lon,to_lat,to_lon,speed\n",
                1,
                "unknown column \"speed\"",
            ),
            (
                "id,id,from_lat,from_lon,to_lat,to_lon\n",
                1,
                "appears twice",
            ),
            (
                "id,from_lat,from_lon,from_i,to_lat,to_lon\n",
                1,
                "either as from_lat,from_lon",
            ),
            (
                "a,1.27,103.8,1.3,103.85\nb,1.27,x,1.3,103.85\n",
                3,
                "from_lon \"x\" is not a finite number",
            ),
            ("a,1.27,103.8,1.3\n", 2, "4 fields, but the header has 5"),
            (
                "a,1.27,103.8,1.3,NaN\n",
                2,
                "to_lon \"NaN\" is not a finite number",
            ),
            ("a,91,103.8,1.3,103.85\n", 2, "from_lat 91 is out of range"),
            (
                "a,1.27,103.8,1.3,103.85\n\na,1.27,103.8,1.3,103.85\n",
                4,
                "id \"a\" is used on line 2 too",
            ),
            ("../x,1.27,103.8,1.3,103.85\n", 2, "starts with '.'"),
            ("a/b,1.27,103.8,1.3,103.85\n", 2, "not a safe folder name"),
            (
                "summary.csv,1.27,103.8,1.3,103.85\n",
                2,
                "summary's file name",
            ),
            (",1.27,103.8,1.3,103.85\n", 2, "is empty"),
            (
                "\"a\",1.27,103.8,1.3,103.85\n",
                2,
                "quotes are not supported",
            ),
            ("\n", 1, "no flights after the header"),
        ];
        for (rows, line, want) in cases {
            let text = if rows.starts_with("id,") || rows.is_empty() {
                rows.to_string()
            } else {
                format!("{head}{rows}")
            };
            let e = parse_requests(&text).unwrap_err();
            assert_eq!(e.line, *line, "{text:?}: {e}");
            assert!(e.to_string().contains(want), "{text:?}: {e}");
        }
        let e = parse_requests(&format!("{head}a,1,2,3,4,\n")).unwrap_err();
        assert!(matches!(e.problem, RowProblem::FieldCount { .. }), "{e}");
        let e = parse_requests("id,from_i,from_j,from_k,to_i,to_j,to_k,end\na,0,0,0.5,1,1,1,\n")
            .unwrap_err();
        assert!(
            e.to_string().contains("from_k \"0.5\" is not an integer"),
            "{e}"
        );
        let e = parse_requests("id,from_i,from_j,from_k,to_i,to_j,to_k,end\na,0,0,0,1,1,1,hover\n")
            .unwrap_err();
        assert!(e.to_string().contains("end \"hover\""), "{e}");
    }

    /// What two plans of one flight share besides the search's effort and time: the path, its
    /// cost and metrics, the mission and every mission file.
    fn same_flight(a: &PlanOutput, b: &PlanOutput) -> bool {
        a.result.path == b.result.path
            && a.result.cost.to_bits() == b.result.cost.to_bits()
            && a.metrics == b.metrics
            && a.waypoints == b.waypoints
            && a.mission_files == b.mission_files
            && a.mission
                .as_ref()
                .zip(b.mission.as_ref())
                .is_some_and(|(x, y)| x.same_as(y))
    }

    #[test]
    fn a_batch_plans_each_flight_as_it_is_planned_alone() {
        let ctx = prepare(paper());
        let base = PlanRequest {
            files: FileSet {
                mission: true,
                risk_map: false,
            },
            ..PlanRequest::default()
        };
        let blocked = (0..ctx.map().grid.len())
            .find(|&i| ctx.map().obstacle[i])
            .map(|i| ctx.map().grid.voxel(i))
            .unwrap();
        let b = voxel(blocked.i as i64, blocked.j as i64, blocked.k as i64);
        // Five flights from (0, 0, 0) (one shared search; one into a building, one outside the
        // grid), two from (40, 5, 1), one alone.
        let specs = [
            ("a", voxel(0, 0, 0), voxel(59, 59, 3)),
            ("b", voxel(0, 0, 0), voxel(30, 30, 2)),
            ("c", voxel(0, 0, 0), voxel(58, 10, 3)),
            ("d", voxel(0, 0, 0), b),
            ("e", voxel(0, 0, 0), voxel(5, 50, 1)),
            ("f", voxel(40, 5, 1), voxel(2, 57, 2)),
            ("g", voxel(40, 5, 1), voxel(59, 59, 3)),
            ("h", voxel(20, 20, 3), voxel(59, 59, 3)),
            ("i", voxel(0, 0, 0), voxel(60, 0, 0)),
        ];
        let flights: Vec<Flight> = specs
            .iter()
            .map(|&(id, from, to)| Flight {
                id: id.into(),
                from,
                to,
                // b and c return to launch (no landing column to check).
                end: matches!(id, "b" | "c").then_some(End::Rtl),
            })
            .collect();
        let calls = std::sync::atomic::AtomicUsize::new(0);
        let together = plan_batch(&ctx, &base, &flights, |f, o| {
            calls.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            (f.id.clone(), o.map(PlanOutput::into_owned))
        })
        .unwrap();
        assert_eq!(calls.into_inner(), flights.len());
        let mut planned = 0;
        for (f, (id, got)) in flights.iter().zip(&together) {
            assert_eq!(&f.id, id);
            let alone = plan(&ctx, &f.request(&base));
            match (alone, got) {
                (Ok(a), Ok(b)) => {
                    assert!(same_flight(&a, b), "flight {id} differs in the batch");
                    assert_eq!(b.name, f.id);
                    planned += 1;
                }
                (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "flight {id}"),
                (a, b) => panic!(
                    "flight {id}: alone {:?}, batch {:?}",
                    a.err(),
                    b.as_ref().err()
                ),
            }
        }
        assert_eq!(planned, 7);
        // The shared search expanded the whole reachable grid for every flight from (0, 0, 0).
        let exp = |n: usize| together[n].1.as_ref().unwrap().result.expanded;
        assert_eq!(exp(0), exp(1));
        assert!(
            exp(1)
                > plan(&ctx, &flights[1].request(&base))
                    .unwrap()
                    .result
                    .expanded
        );
        // Other planners plan each flight alone, with the same results.
        let astar = PlanRequest {
            planner: PlannerKind::Astar,
            ..base.clone()
        };
        let rows = plan_batch(&ctx, &astar, &flights[..2], |_, o| {
            o.map(PlanOutput::into_owned)
        })
        .unwrap();
        for (f, got) in flights.iter().zip(&rows) {
            let alone = plan(&ctx, &f.request(&astar)).unwrap();
            assert_eq!(alone.result, got.as_ref().unwrap().result.clone());
        }
    }

    #[test]
    fn the_summary_has_a_row_per_flight() {
        let ctx = prepare(paper());
        let out = plan(&ctx, &PlanRequest::default()).unwrap();
        let rows = [
            SummaryRow::ok("a", &out),
            SummaryRow::refused(
                "b",
                "goal (60, 0, 0) is outside, \"really\"\nthe grid".into(),
            ),
        ];
        let csv = summary_csv(&rows);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(
            lines[0],
            "id,status,distance_km,flight_time_s,risk_index,expected_fatalities,waypoints,reason"
        );
        let m = &out.metrics;
        assert_eq!(
            lines[1],
            format!(
                "a,ok,{:.3},{:.1},{:.4},{:.3e},{},",
                m.distance_km,
                out.flight.as_ref().unwrap().airborne_s,
                m.risk_index,
                m.expected_fatalities,
                out.waypoints.as_ref().unwrap().waypoints.len()
            )
        );
        assert_eq!(
            lines[2],
            "b,refused,,,,,,\"goal (60, 0, 0) is outside, \"\"really\"\" the grid\""
        );
        assert_eq!(lines.len(), 3);
    }
}
