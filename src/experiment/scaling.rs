//! Time and cost ratio of the planners against grid size: the scenario's synthetic city over
//! the same extent at several cell sizes.

use super::patterns::{build_map, synthetic_base};
use super::plot::{line_plot, Scale, Series};
use super::run::{run_all, PlannerConfig, Run, TABLE4_PLANNERS};
use super::{drawing, note_lines, pct, ExperimentError, Progress, Report};
use crate::grid::{GridSpec, Voxel};
use crate::pipeline::{Geography, NamedFile};
use std::fmt::Write as _;

/// Cell sizes of the scaling experiment unless told otherwise, metres (each divides the paper
/// scenario's 6 km extent).
pub const SCALING_CELLS_M: [f64; 4] = [100.0, 50.0, 25.0, 10.0];

/// The runs at one cell size.
struct SizeRuns {
    cell_m: f64,
    grid: GridSpec,
    /// [`TABLE4_PLANNERS`]' runs, Dijkstra first.
    runs: Vec<Run>,
}

/// The planners of Table 4 on the scenario's synthetic city rebuilt at each of `cells_m`
/// (metres; each must divide the extent), the route's endpoints moved to the voxels holding
/// their centroids. The table, `scaling.csv` (one row per size and planner) and, when every
/// time is positive, `scaling_time.png` and `scaling_cost.png`. One progress step per size.
pub fn scaling(
    geo: &Geography,
    cells_m: &[f64],
    cfg: &PlannerConfig,
    progress: &mut dyn FnMut(Progress),
) -> Result<Report, ExperimentError> {
    let base = synthetic_base(geo)?;
    let sc = &geo.scenario;
    let (s0, g0) = sc.route();
    progress(Progress::Begin {
        experiment: "scaling",
        steps: cells_m.len(),
    });
    let mut rows: Vec<SizeRuns> = Vec::new();
    for &cell in cells_m {
        progress(Progress::Step {
            label: &format!("{cell} m"),
        });
        let grid = GridSpec::from_extent(
            sc.grid.x_m(),
            sc.grid.y_m(),
            cell,
            sc.grid.l_z_m,
            sc.ceiling_m,
            sc.memory_budget_mib,
        )
        .map_err(|source| ExperimentError::Cells {
            cell_m: cell,
            source,
        })?;
        let scale = |v: Voxel| {
            let (x, y) = sc.grid.column_centroid(v.i, v.j);
            Voxel::new(
                ((x / cell) as usize).min(grid.nx - 1),
                ((y / cell) as usize).min(grid.ny - 1),
                v.k.min(grid.nz - 1),
            )
        };
        let (start, goal) = (scale(s0), scale(g0));
        let (_, map) = build_map(
            sc,
            &grid,
            &base,
            &sc.risk,
            &[(start.i, start.j), (goal.i, goal.j)],
        );
        let q = cfg.query(start, goal);
        let runs = run_all(&TABLE4_PLANNERS, &grid, &map.total, &q, cfg)?;
        rows.push(SizeRuns {
            cell_m: cell,
            grid,
            runs,
        });
        progress(Progress::Done);
    }
    progress(Progress::End);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Scaling — {} area, default synthetic city, seed {}: time and cost ratio against grid size",
        sc.name, cfg.seed
    );
    s.push_str(&text(&rows));
    let mut files = vec![NamedFile::new("scaling.csv", csv(&rows))];
    let positive = rows.iter().all(|r| r.runs.iter().all(|x| x.time_s > 0.0));
    if positive && !rows.is_empty() {
        let series = |f: fn(&Run, &Run) -> f64| -> Vec<Series> {
            (0..TABLE4_PLANNERS.len())
                .map(|p| Series {
                    label: TABLE4_PLANNERS[p].label().to_string(),
                    points: rows
                        .iter()
                        .map(|r| (r.grid.len() as f64, f(&r.runs[p], &r.runs[0])))
                        .collect(),
                })
                .collect()
        };
        let time = line_plot(
            "Planner time against grid size",
            "voxels",
            "time (s)",
            &series(|r, _| r.time_s),
            Scale::Log,
            Scale::Log,
        )
        .map_err(drawing("scaling_time.png"))?;
        let cost = line_plot(
            "Cost ratio to Dijkstra against grid size",
            "voxels",
            "cost / Dijkstra cost",
            &series(|r, d| r.cost / d.cost),
            Scale::Log,
            Scale::Linear,
        )
        .map_err(drawing("scaling_cost.png"))?;
        files.push(NamedFile::new("scaling_time.png", time));
        files.push(NamedFile::new("scaling_cost.png", cost));
    }
    Ok(Report { text: s, files })
}

/// One row per size, the notes of its runs, and which metaheuristic beat Dijkstra's time.
fn text(rows: &[SizeRuns]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| {:>6} | {:>14} | {:>10} | {:>11} | {:>11} | {:>11} | {:>10} | {:>10} | {:>10} | {:>10} |",
        "cell m", "grid", "voxels", "Dijkstra s", "EDA-RA* s", "EDA-FRA* s", "RA* cost", "FRA* cost", "RA* open", "FRA* open"
    );
    let _ = writeln!(s, "|{}|", "-".repeat(134));
    for SizeRuns {
        cell_m,
        grid: g,
        runs,
    } in rows
    {
        let d = &runs[0];
        let _ = writeln!(
            s,
            "| {:>6} | {:>14} | {:>10} | {:>11.4} | {:>11.4} | {:>11.4} | {:>10} | {:>10} | {:>10.3} | {:>10.3} |",
            cell_m,
            format!("{}×{}×{}", g.nx, g.ny, g.nz),
            g.len(),
            d.time_s,
            runs[1].time_s,
            runs[2].time_s,
            pct(runs[1].cost / d.cost),
            pct(runs[2].cost / d.cost),
            runs[1].mean_open_share(),
            runs[2].mean_open_share()
        );
        s.push_str(&note_lines(runs));
    }
    let faster: Vec<String> = rows
        .iter()
        .flat_map(|r| {
            r.runs[1..]
                .iter()
                .filter(|x| x.time_s < r.runs[0].time_s)
                .map(move |x| format!("{} at {} m", x.planner.label(), r.cell_m))
        })
        .collect();
    let _ = writeln!(
        s,
        "metaheuristics faster than exact Dijkstra: {}",
        if faster.is_empty() {
            "none at these sizes".to_string()
        } else {
            faster.join(", ")
        }
    );
    s
}

/// `scaling.csv`: one row per size and planner.
fn csv(rows: &[SizeRuns]) -> String {
    let mut csv = String::from(
        "cell_m,nx,ny,nz,voxels,planner,cost,cost_ratio,distance_km,time_s,time_ratio,expanded,mean_open_share,notes\n",
    );
    for SizeRuns {
        cell_m,
        grid: g,
        runs,
    } in rows
    {
        let d = &runs[0];
        for r in runs {
            let _ = writeln!(
                csv,
                "{cell_m},{},{},{},{},{},{},{},{},{},{},{},{},\"{}\"",
                g.nx,
                g.ny,
                g.nz,
                g.len(),
                r.planner.label(),
                r.cost,
                r.cost / d.cost,
                r.distance_km,
                r.time_s,
                r.time_s / d.time_s,
                r.expanded,
                r.mean_open_share(),
                r.notes()
            );
        }
    }
    csv
}
