//! A fleet's day (issue 15 point 4): the 48 M-voxel city of `benches/city-20km.toml` built once,
//! then seeded flights from 10 depots to random free destinations, each planned, built into a
//! mission and checked by `pipeline::plan` on the shared `MapContext`, in parallel on every core
//! (one flight per task; no search is shared between flights). Prints the wall time, flights per
//! second, peak memory and the share of flights refused and why.
//!
//! Run: `cargo bench --bench fleet`. Environment: `FLEET_FLIGHTS=N` (default 1000),
//! `FLEET_SEED=S` (default 1), `FLEET_SIMPLIFY=collinear` (waypoints by collinear merging
//! instead of the default line of sight, to see what the waypoint search costs per flight).

use rand::SeedableRng;
use rayon::prelude::*;
use riskroute::pipeline::{self, Geography, MissionRequest, Place, PlanRequest, SimplifyKind};
use riskroute::scenario::Scenario;
use riskroute::seeded::StableDraws;
use std::collections::BTreeMap;
use std::time::Instant;

mod common;
use common::{status_kib, CITY_TOML};

fn env_or(key: &str, default: u64) -> u64 {
    std::env::var(key)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Why a flight was refused, as a short label: the error's kind and its variant.
fn reason(e: &pipeline::PipelineError) -> String {
    let debug = format!("{e:?}");
    let variant = debug
        .split(|c: char| !c.is_alphanumeric())
        .next()
        .unwrap_or("?");
    format!("{:?}: {variant}", e.kind())
}

fn main() {
    let flights = env_or("FLEET_FLIGHTS", 1000) as usize;
    let seed = env_or("FLEET_SEED", 1);
    let scenario = Scenario::parse(CITY_TOML, "benches/city-20km.toml").expect("bench scenario");
    let t = Instant::now();
    let geo = Geography::synthetic(scenario, "city-20km".into()).unwrap();
    let ctx = pipeline::prepare(geo);
    let build_s = t.elapsed().as_secs_f64();
    let g = ctx.map().grid;
    let map = ctx.map();
    // Depots and destinations: free voxels of the lowest layer, seeded.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut free_ground = || loop {
        let (i, j) = (rng.index(g.nx), rng.index(g.ny));
        if !map.obstacle[j * g.nx + i] {
            return Place::Voxel {
                i: i as i64,
                j: j as i64,
                k: 0,
            };
        }
    };
    let depots: Vec<Place> = (0..10).map(|_| free_ground()).collect();
    let collinear = std::env::var("FLEET_SIMPLIFY").is_ok_and(|v| v == "collinear");
    let mission = MissionRequest {
        simplify: if collinear {
            SimplifyKind::Collinear
        } else {
            MissionRequest::default().simplify
        },
        ..MissionRequest::default()
    };
    let requests: Vec<PlanRequest> = (0..flights)
        .map(|n| PlanRequest {
            from: Some(depots[n % depots.len()]),
            to: Some(free_ground()),
            mission,
            ..PlanRequest::default()
        })
        .collect();
    println!(
        "fleet benchmark: {}×{}×{} = {:.1} M voxels; map built in {build_s:.1} s; {flights} flights from {} depots, seed {seed}, {} threads, waypoints by {}",
        g.nx,
        g.ny,
        g.nz,
        g.len() as f64 / 1e6,
        depots.len(),
        rayon::current_num_threads(),
        if collinear { "collinear merging" } else { "line of sight (default)" }
    );
    let _ = std::fs::write("/proc/self/clear_refs", "5");
    let rss_before = status_kib("VmRSS:");
    let t = Instant::now();
    let outcomes: Vec<(Result<f64, String>, usize)> = requests
        .par_iter()
        .map(|req| match pipeline::plan(&ctx, req) {
            Ok(out) => (Ok(out.metrics.distance_km), out.result.expanded),
            Err(e) => (Err(reason(&e)), 0),
        })
        .collect();
    let wall_s = t.elapsed().as_secs_f64();
    let peak_kib = status_kib("VmHWM:");
    let ok = outcomes.iter().filter(|(r, _)| r.is_ok()).count();
    let mut refused: BTreeMap<String, usize> = BTreeMap::new();
    for (r, _) in &outcomes {
        if let Err(why) = r {
            *refused.entry(why.clone()).or_default() += 1;
        }
    }
    let expanded: usize = outcomes.iter().map(|(_, e)| e).sum();
    let km: f64 = outcomes.iter().filter_map(|(r, _)| r.as_ref().ok()).sum();
    println!(
        "{:<40} {:>12}",
        "flights planned, built and checked", flights
    );
    println!("{:<40} {:>12.1}", "wall time, s", wall_s);
    println!(
        "{:<40} {:>12.2}",
        "flights per second",
        flights as f64 / wall_s
    );
    println!(
        "{:<40} {:>12.0}",
        "projected wall time for 1000 flights, s",
        1000.0 * wall_s / flights as f64
    );
    println!(
        "{:<40} {:>12.1}",
        "peak RSS, GiB (map included)",
        peak_kib as f64 / 1048576.0
    );
    println!(
        "{:<40} {:>12.1}",
        "  of which while planning, GiB",
        peak_kib.saturating_sub(rss_before) as f64 / 1048576.0
    );
    println!(
        "{:<40} {:>12.1}",
        "mean voxels expanded per flight, M",
        expanded as f64 / flights as f64 / 1e6
    );
    println!(
        "{:<40} {:>11.1}%",
        "missions accepted",
        100.0 * ok as f64 / flights as f64
    );
    if ok > 0 {
        println!("{:<40} {:>12.2}", "  mean path length, km", km / ok as f64);
    }
    for (why, n) in &refused {
        println!(
            "  refused ({why}) {:>w$.1}%",
            100.0 * *n as f64 / flights as f64,
            w = 38usize.saturating_sub(why.len() + 11)
        );
    }
}
