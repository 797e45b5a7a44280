//! A fleet's day (issue 15 point 4): the 48 M-voxel city of `benches/city-20km.toml` built once,
//! then seeded flights from 10 depots to random free ground voxels, planned as a batch
//! (`pipeline::plan_batch`, what `plan --map DIR --requests flights.csv` runs): one Dijkstra tree
//! per depot answers all of its flights, then every flight's mission is built and checked, in
//! parallel on every core. Prints the wall time, flights per second, peak memory and the share of
//! flights refused and why.
//!
//! Baseline in the same process: the first `FLEET_ALONE` flights (default 3) are also planned one
//! by one with `pipeline::plan` (a search of their own each, as before batch planning), and their
//! missions are asserted identical to the batch's; the table gives the ratio.
//!
//! Run: `cargo bench --bench fleet`. Environment: `FLEET_FLIGHTS=N` (default 1000),
//! `FLEET_SEED=S` (default 1), `FLEET_ALONE=N` (default 3, 0 skips the baseline),
//! `FLEET_SIMPLIFY=collinear` (waypoints by collinear merging instead of the default line of
//! sight, to see what the waypoint search costs per flight).

use rand::SeedableRng;
use riskroute::pipeline::{
    self, Flight, Geography, MissionRequest, PipelineError, Place, PlanOutput, PlanRequest,
    SimplifyKind,
};
use riskroute::scenario::Scenario;
use riskroute::seeded::StableDraws;
use riskroute::waypoints::simplify;
use sha2::{Digest, Sha256};
use std::collections::{BTreeMap, BTreeSet};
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
fn reason(e: &PipelineError) -> String {
    let debug = format!("{e:?}");
    let variant = debug
        .split(|c: char| !c.is_alphanumeric())
        .next()
        .unwrap_or("?");
    match e {
        PipelineError::Endurance { error, .. } if error.lower_bound => {
            format!("{:?}: {variant}, out of reach before the search", e.kind())
        }
        _ => format!("{:?}: {variant}", e.kind()),
    }
}

/// What the bench keeps of a planned flight.
struct Summary {
    distance_km: f64,
    search_s: f64,
    mission: riskroute::mission::Mission,
    /// The voxel path, for timing the waypoint stage alone.
    path: Vec<riskroute::grid::Voxel>,
    /// The waypoints the batch chose.
    waypoints: Vec<riskroute::grid::Voxel>,
}

fn keep(r: Result<PlanOutput, PipelineError>) -> Result<Summary, String> {
    r.map(|o| Summary {
        distance_km: o.metrics.distance_km,
        search_s: o.plan_seconds,
        mission: o.mission.expect("a scenario map builds a mission"),
        path: o.result.path,
        waypoints: o.waypoints.expect("a mission's waypoints").waypoints,
    })
    .map_err(|e| reason(&e))
}

fn row(label: &str, value: String) {
    println!("{label:<44} {value:>12}");
}

fn main() {
    let flights = env_or("FLEET_FLIGHTS", 1000) as usize;
    let seed = env_or("FLEET_SEED", 1);
    let alone = (env_or("FLEET_ALONE", 3) as usize).min(flights);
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
    let base = PlanRequest {
        mission: MissionRequest {
            simplify: if collinear {
                SimplifyKind::Collinear
            } else {
                MissionRequest::default().simplify
            },
            ..MissionRequest::default()
        },
        ..PlanRequest::default()
    };
    let fleet: Vec<Flight> = (0..flights)
        .map(|n| Flight {
            id: format!("f{n:04}"),
            from: depots[n % depots.len()],
            to: free_ground(),
            end: None,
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

    // The baseline: a few flights, each with a search of its own.
    let t = Instant::now();
    let baseline: Vec<Result<Summary, String>> = fleet[..alone]
        .iter()
        .map(|f| keep(pipeline::plan(&ctx, &f.request(&base))))
        .collect();
    let alone_s = t.elapsed().as_secs_f64();

    let _ = std::fs::write("/proc/self/clear_refs", "5");
    let rss_before = status_kib("VmRSS:");
    let t = Instant::now();
    let done = pipeline::plan_batch(&ctx, &base, &fleet, |_, r| keep(r)).expect("batch settings");
    let wall_s = t.elapsed().as_secs_f64();
    let peak_kib = status_kib("VmHWM:");

    for (n, (a, b)) in baseline.iter().zip(&done).enumerate() {
        match (a, b) {
            // Debug text: NaN parameters compare equal as text, not as f64.
            (Ok(a), Ok(b)) => assert!(
                format!("{:?}", a.mission) == format!("{:?}", b.mission),
                "flight {n}: the batch's mission differs from planning it alone"
            ),
            (Err(a), Err(b)) => assert_eq!(a, b, "flight {n}: refused for another reason"),
            _ => panic!("flight {n}: the batch and planning alone disagree on refusing it"),
        }
    }
    let ok: Vec<&Summary> = done.iter().filter_map(|d| d.as_ref().ok()).collect();
    let mut refused: BTreeMap<&str, usize> = BTreeMap::new();
    for d in &done {
        if let Err(why) = d {
            *refused.entry(why.as_str()).or_default() += 1;
        }
    }
    // Each depot's flights carry their shared search's time: one figure per depot.
    let searches: BTreeSet<u64> = ok.iter().map(|s| s.search_s.to_bits()).collect();
    let search_total_s: f64 = searches.iter().map(|b| f64::from_bits(*b)).sum();

    row("flights planned, built and checked", flights.to_string());
    row("wall time, s", format!("{wall_s:.1}"));
    row(
        "flights per second",
        format!("{:.2}", flights as f64 / wall_s),
    );
    // The trees are a fixed cost (10 depots whatever the flights): project the rest only, taking
    // the trees' share of the wall time as their thread-seconds over the cores.
    let trees_wall_s = (search_total_s / rayon::current_num_threads() as f64).min(wall_s);
    row(
        "projected for 1000 flights (trees once), s",
        format!(
            "{:.0}",
            trees_wall_s + (wall_s - trees_wall_s) * 1000.0 / flights as f64
        ),
    );
    row(
        "searches (one tree per depot), total s",
        format!("{} / {search_total_s:.1}", searches.len()),
    );
    if alone > 0 {
        let per_alone = alone_s / alone as f64;
        row(
            &format!("baseline: {alone} flights alone, s per flight"),
            format!("{per_alone:.2}"),
        );
        row(
            "batch s per flight (ratio to baseline)",
            format!(
                "{:.3} ({:.1}×)",
                wall_s / flights as f64,
                per_alone / (wall_s / flights as f64)
            ),
        );
        row("baseline missions identical to batch", "yes".into());
    }
    row(
        "peak RSS, GiB (map included)",
        format!("{:.1}", peak_kib as f64 / 1048576.0),
    );
    row(
        "  of which while planning, GiB",
        format!(
            "{:.1}",
            peak_kib.saturating_sub(rss_before) as f64 / 1048576.0
        ),
    );
    // The waypoint stage alone (line of sight is where a flight's own time goes): the first
    // planned paths simplified again one after another, each with every core.
    let geo = ctx.geography().expect("a scenario map");
    let opts = base.mission.options(ctx.cruise_speed_mps());
    let vertical = opts.frame.vertical();
    let sample: Vec<&Summary> = ok.iter().take(20).copied().collect();
    if !sample.is_empty() {
        let t = Instant::now();
        for s in &sample {
            let wps = simplify(
                &geo.airspace,
                map,
                &geo.city.no_fly,
                &s.path,
                opts.simplify,
                vertical,
            )
            .expect("the batch's settings");
            assert_eq!(wps, s.waypoints, "the same waypoints as the batch's");
        }
        row(
            &format!("waypoint stage alone, ms per flight ({})", sample.len()),
            format!(
                "{:.0}",
                1e3 * t.elapsed().as_secs_f64() / sample.len() as f64
            ),
        );
    }
    row(
        "missions accepted",
        format!("{:.1}%", 100.0 * ok.len() as f64 / flights as f64),
    );
    if !ok.is_empty() {
        let km: f64 = ok.iter().map(|s| s.distance_km).sum();
        row(
            "  mean path length, km",
            format!("{:.2}", km / ok.len() as f64),
        );
    }
    // A fingerprint of every flight's outcome (its mission, or why it was refused), so two builds
    // can be compared for the same results on the whole fleet.
    let mut digest = Sha256::new();
    for d in &done {
        match d {
            Ok(s) => digest.update(format!("{:?}", s.mission)),
            Err(why) => digest.update(why),
        }
    }
    let hex: String = digest.finalize()[..8]
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    row("outcomes digest (SHA-256, first 8 bytes)", hex);
    for (why, n) in &refused {
        row(
            &format!("  refused ({why})"),
            format!("{:.1}%", 100.0 * *n as f64 / flights as f64),
        );
    }
}
