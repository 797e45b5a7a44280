//! City-scale benchmark (issue 15 point 3): the synthetic 20 km × 20 km city of
//! `benches/city-20km.toml` (2000 × 2000 × 12 = 48 M voxels, 40 000 buildings, 300 amenities).
//! One process, one table: the risk map by stage (column pass, obstacles, per-voxel layers), its
//! peak memory per voxel, the risk-map files (arrays, pictures, GeoJSON; encoded and written to a
//! temporary folder) and the corner-to-corner plan with each exact planner, `auto` beside the
//! ones it chooses between (ratios within this run).
//!
//! Then `auto` against Dijkstra and A* on the paper grid, random-cost grids and the city.
//!
//! Run: `cargo bench --bench city` (a few minutes and ~3 GB). `CITY_BENCH_REPS=N` repeats the
//! map build and the plans N times (median; default 1).

use riskroute::pipeline::{self, Geography, PlanRequest};
use riskroute::planner::PlannerKind;
use riskroute::risk::build::{build_risk_map, column_fields, obstacles, road_mask};
use riskroute::scenario::Scenario;
use std::time::Instant;

mod common;
use common::{status_kib, CITY_TOML};

/// Run `f`, returning its value, seconds and the growth of the peak RSS over the RSS before it.
fn measured<T>(f: impl FnOnce() -> T) -> (T, f64, u64) {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
    let base = status_kib("VmRSS:");
    let t = Instant::now();
    let out = f();
    let s = t.elapsed().as_secs_f64();
    (out, s, status_kib("VmHWM:").saturating_sub(base) * 1024)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() {
    let reps: usize = std::env::var("CITY_BENCH_REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1)
        .max(1);
    let scenario = Scenario::parse(CITY_TOML, "benches/city-20km.toml").expect("bench scenario");
    let (geo, gen_s, _) = measured(|| Geography::synthetic(scenario, "city-20km".into()).unwrap());
    let g = geo.airspace.grid;
    let voxels = g.len() as f64;
    let p = &geo.scenario.risk;
    println!(
        "city benchmark: {}×{}×{} = {:.1} M voxels, {} buildings, {} amenities (release build, {} rep(s), median)",
        g.nx,
        g.ny,
        g.nz,
        voxels / 1e6,
        geo.city.buildings.len(),
        geo.city.amenities.len(),
        reps
    );
    println!("{:<44} {:>10} {:>16}", "stage", "seconds", "peak B/voxel");
    let row = |name: &str, s: f64, peak: Option<u64>| {
        let b = peak.map_or(String::new(), |p| format!("{:.1}", p as f64 / voxels));
        println!("{name:<44} {s:>10.3} {b:>16}");
    };
    row("synthetic city", gen_s, None);
    let (_, s, _) = measured(|| road_mask(&g, &geo.city.roads, p.road_buffer_m));
    row("  road mask", s, None);
    let (_, s, _) = measured(|| column_fields(&g, &geo.city, p));
    row("  column pass (amenity, roads, building fit)", s, None);
    let (_, s, _) = measured(|| obstacles(&g, &geo.city, p.vertical_clearance_m));
    row("  obstacles", s, None);
    let mut times = Vec::new();
    let mut peak = 0;
    let mut map = None;
    for _ in 0..reps {
        drop(map.take());
        let (m, s, pk) = measured(|| build_risk_map(&geo.airspace, &geo.city, p));
        times.push(s);
        peak = peak.max(pk);
        map = Some(m);
    }
    row("risk map (whole build)", median(times), Some(peak));
    let map = map.unwrap();
    let ctx = pipeline::MapContext::with_map(geo, map).unwrap();
    let rss_map = status_kib("VmRSS:") * 1024;
    // What `risk-map --out` runs: the files prepared (the f64 arrays borrowed from the map and
    // hashed as their encoding streams, the pictures and GeoJSON in memory), then the folder
    // committed (arrays encoded into the staging folder as they are written, every file
    // fsynced, the folder renamed into place).
    let (files, s, pk) = measured(|| ctx.risk_map_outputs().unwrap());
    row(
        "risk-map files prepared (hashes, png, geojson)",
        s,
        Some(pk),
    );
    let bytes: usize = files.iter().map(|f| f.contents.len()).sum();
    let n_files = files.len();
    let set: riskroute::fsio::OutputSet = files.into_iter().collect();
    let dir = std::env::temp_dir().join(format!("riskroute-city-bench-{}", std::process::id()));
    let (_, s, pk) = measured(|| set.commit(&dir).unwrap());
    row(
        "  writing them (encode, write + fsync, commit)",
        s,
        Some(pk),
    );
    drop(set);
    let _ = std::fs::remove_dir_all(&dir);
    println!(
        "  ({:.0} MB in {n_files} files; process RSS with the map {:.1} B/voxel)",
        bytes as f64 / 1e6,
        rss_map as f64 / voxels
    );
    let mut plan_s = Vec::new();
    for kind in [PlannerKind::Dijkstra, PlannerKind::Astar, PlannerKind::Auto] {
        let req = PlanRequest {
            planner: kind,
            // 28 km corner to corner is beyond a Phantom 4's battery: plan it anyway.
            allow_beyond_endurance: true,
            ..PlanRequest::default()
        };
        let mut times = Vec::new();
        let mut peak = 0;
        let (mut expanded, mut search, mut ran) = (0, Vec::new(), kind);
        for _ in 0..reps {
            let (out, s, pk) = measured(|| pipeline::plan(&ctx, &req).unwrap());
            times.push(s);
            search.push(out.plan_seconds);
            peak = peak.max(pk);
            expanded = out.result.expanded;
            ran = out.planner_ran;
        }
        let t = median(times);
        plan_s.push(median(search.clone()));
        let label = if ran == kind {
            kind.to_string()
        } else {
            format!("{kind} → {ran}")
        };
        row(&format!("plan corner to corner, {label}"), t, Some(peak));
        row(
            &format!(
                "  of which search ({:.1} M expanded)",
                expanded as f64 / 1e6
            ),
            median(search),
            None,
        );
    }
    println!(
        "  search time astar / dijkstra = {:.2}, auto / fastest = {:.2}",
        plan_s[1] / plan_s[0],
        plan_s[2] / plan_s[0].min(plan_s[1])
    );
    let city_cost = ctx.map().total.clone();
    drop(ctx);
    planner_grids(city_cost, g, reps.max(3));
    println!("(peak B/voxel = growth of the peak RSS during the stage over the RSS before it, per voxel)");
}

/// `auto` against both exact planners on the benchmark's grids: the planner's search alone,
/// corner to corner, median of `reps` interleaved rounds.
fn planner_grids(city: Vec<f64>, city_grid: riskroute::grid::GridSpec, reps: usize) {
    use rand::SeedableRng;
    use riskroute::grid::{GridSpec, Voxel};
    use riskroute::planner::kind::{auto_choice, heuristic_strength, run_with, PlannerParams};
    use riskroute::planner::{CostField, Objective, Query};
    use riskroute::seeded::StableDraws;
    let random = |nx, ny, nz, seed| {
        let g = GridSpec {
            nx,
            ny,
            nz,
            l_xy_m: 10.0,
            l_z_m: 10.0,
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let c: Vec<f64> = (0..g.len())
            .map(|i| {
                if i != 0 && i != g.len() - 1 && rng.chance(0.04) {
                    f64::INFINITY
                } else {
                    rng.uniform_f64(0.01..1.0)
                }
            })
            .collect();
        (g, c)
    };
    let paper = {
        let s = Scenario::default_paper();
        let ctx = pipeline::prepare(Geography::synthetic(s, "paper".into()).unwrap());
        (ctx.map().grid, ctx.map().total.clone())
    };
    let grids: Vec<(&str, GridSpec, Vec<f64>)> = vec![
        ("paper 60×60×4 (default scenario)", paper.0, paper.1),
        {
            let (g, c) = random(600, 600, 12, 7);
            ("random [0.01, 1], 4 % obstacles, 600×600×12", g, c)
        },
        {
            let (g, c) = random(200, 200, 12, 8);
            ("random [0.01, 1], 4 % obstacles, 200×200×12", g, c)
        },
        ("city 2000×2000×12", city_grid, city),
    ];
    println!();
    println!(
        "{:<46} {:>8} {:>9} {:>10} {:>10} {:>10} {:>9}",
        "planner grid (search only)",
        "strength",
        "auto",
        "dijkstra s",
        "astar s",
        "auto s",
        "auto/best"
    );
    for (name, g, cost) in &grids {
        let q = Query::new(
            Voxel::new(0, 0, 0),
            Voxel::new(g.nx - 1, g.ny - 1, g.nz - 1),
            Objective::Vertex,
        );
        let field = CostField::new(g, cost).unwrap();
        let strength = heuristic_strength(&field, &q);
        let choice = auto_choice(&field, &q);
        drop(field);
        let kinds = [PlannerKind::Dijkstra, PlannerKind::Astar, PlannerKind::Auto];
        let mut t = [Vec::new(), Vec::new(), Vec::new()];
        let mut costs = [0.0; 3];
        // The city's searches take seconds each: one round there.
        for _ in 0..if g.len() > 10_000_000 { 1 } else { reps } {
            for (n, &kind) in kinds.iter().enumerate() {
                let start = Instant::now();
                let r = run_with(kind, g, cost, &q, &PlannerParams::default(), 1).unwrap();
                t[n].push(start.elapsed().as_secs_f64());
                costs[n] = r.plan.cost;
            }
        }
        assert!(
            (costs[0] - costs[1]).abs() <= 1e-9 * costs[0],
            "{name}: optima differ"
        );
        let [d, a, au] = t.map(median);
        println!(
            "{name:<46} {strength:>8.3} {:>9} {d:>10.3} {a:>10.3} {au:>10.3} {:>9.2}",
            choice.name(),
            au / d.min(a)
        );
    }
    bidirectional(&grids, reps);
}

/// Dijkstra one way against the bidirectional search it runs by default (`src/planner/bidi.rs`)
/// on the same grids, corner to corner: the search alone on a fresh workspace (as a `plan`
/// command runs it, page faults included), interleaved rounds, median; the same cost bits and
/// path asserted.
fn bidirectional(grids: &[(&str, riskroute::grid::GridSpec, Vec<f64>)], reps: usize) {
    use riskroute::grid::Voxel;
    use riskroute::planner::{CostField, Objective, Query, Workspace};
    println!();
    println!(
        "{:<46} {:>11} {:>11} {:>12} {:>12} {:>9}",
        "dijkstra (search only)", "one-way s", "bidi s", "one-way exp", "bidi exp", "bidi/one"
    );
    for (name, g, cost) in grids {
        let q = Query::new(
            Voxel::new(0, 0, 0),
            Voxel::new(g.nx - 1, g.ny - 1, g.nz - 1),
            Objective::Vertex,
        );
        let field = CostField::new(g, cost).unwrap();
        let mut t = [Vec::new(), Vec::new()];
        let mut exp = [0; 2];
        let mut out = Vec::new();
        for _ in 0..if g.len() > 10_000_000 { 2 } else { reps } {
            for (n, one_way) in [true, false].into_iter().enumerate() {
                let mut ws = Workspace::new();
                ws.set_one_way(one_way);
                let start = Instant::now();
                let r = ws.dijkstra(&field, &q).unwrap();
                t[n].push(start.elapsed().as_secs_f64());
                exp[n] = r.expanded;
                out.push((r.cost.to_bits(), r.path));
            }
        }
        assert!(
            out.windows(2).all(|w| w[0] == w[1]),
            "{name}: the bidirectional search changed the cost or the path"
        );
        let [o, b] = t.map(median);
        println!(
            "{name:<46} {o:>11.3} {b:>11.3} {:>12} {:>12} {:>9.2}",
            exp[0],
            exp[1],
            b / o
        );
    }
}
