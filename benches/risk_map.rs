//! Risk-map benchmark (issue 2): time to build the map for the paper grid (60×60×4) and for a
//! 10 m-cell version of the same 6 km area (600×600×12 = 4.3 M voxels) with a denser city, with
//! peak memory per voxel. Each workload runs in its own child process so that its peak RSS is
//! its own. Baseline, same process: a brute-force column pass (every amenity and every building
//! per column) on the paper grid, which must give the same fields.
//!
//! Run: `cargo bench --bench risk_map`

use riskroute::airspace::Airspace;
use riskroute::city::synthetic::{generate, SyntheticParams};
use riskroute::geo::{GeoFrame, LatLonAlt};
use riskroute::grid::GridSpec;
use riskroute::risk::build::{build_risk_map, column_fields, RiskParams};
use std::time::Instant;

fn workload(name: &str) -> (Airspace, riskroute::city::City) {
    let (l, p) = match name {
        "paper" => (100.0, SyntheticParams::default()),
        // Denser city for 10 m cells: 20 000 buildings (≈ 39 % ground coverage) and 300 amenities.
        "10m" => (
            10.0,
            SyntheticParams {
                buildings: 20_000,
                amenities: 300,
                ..SyntheticParams::default()
            },
        ),
        other => panic!("unknown workload {other}"),
    };
    let grid = GridSpec::from_extent(
        6000.0,
        6000.0,
        l,
        if l < 50.0 { 10.0 } else { 30.0 },
        120.0,
        16 * 1024,
    )
    .unwrap();
    let city = generate(&grid, &p, &[(0, 0), (grid.nx - 1, grid.ny - 1)]);
    let airspace = Airspace {
        grid,
        frame: GeoFrame::new(LatLonAlt {
            lat_deg: 1.27,
            lon_deg: 103.8,
            alt_m: 0.0,
        }),
        ceiling_m: 120.0,
        terrain: None,
    };
    (airspace, city)
}

fn peak_rss_bytes() -> u64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse::<u64>().ok())
        .map(|kb| kb * 1024)
        .unwrap_or(0)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn child(name: &str) {
    let (airspace, city) = workload(name);
    let before = peak_rss_bytes();
    let runs = if name == "paper" { 21 } else { 5 };
    let mut times = Vec::new();
    let mut voxels = 0;
    for _ in 0..runs {
        let t = Instant::now();
        let map = build_risk_map(&airspace, &city, &RiskParams::default());
        times.push(t.elapsed().as_secs_f64() * 1e3);
        voxels = map.grid.len();
        std::hint::black_box(&map);
    }
    let peak = peak_rss_bytes();
    println!("{name} {voxels} {:.3} {} {}", median(times), before, peak);
}

fn brute_force_ratio() -> (f64, f64) {
    let (airspace, city) = workload("paper");
    let g = airspace.grid;
    let p = RiskParams::default();
    let t = Instant::now();
    let fast = column_fields(&g, &city, &p);
    let fast_ms = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    use geo::Centroid;
    let cents: Vec<(f64, f64, f64)> = city
        .buildings
        .iter()
        .map(|b| {
            let c = b.footprint.centroid().unwrap();
            (c.x(), c.y(), b.height_m.ln())
        })
        .collect();
    let mut max_err: f64 = 0.0;
    for j in 0..g.ny {
        for i in 0..g.nx {
            let (x, y) = g.column_centroid(i, j);
            let r = city
                .amenities
                .iter()
                .map(|a| (a.pos.x() - x).hypot(a.pos.y() - y))
                .fold(f64::INFINITY, f64::min)
                / 1000.0;
            let near: Vec<f64> = cents
                .iter()
                .filter(|c| (c.0 - x).hypot(c.1 - y) <= p.property_radius_m)
                .map(|c| c.2)
                .collect();
            let col = j * g.nx + i;
            max_err = max_err.max((r - fast.amenity_distance_km[col]).abs());
            if near.len() >= 5 {
                // Two-pass fit of ln h: the exact fixed-point fit must agree to ~1e-15.
                let n = near.len() as f64;
                let m = near.iter().sum::<f64>() / n;
                let s = (near.iter().map(|l| (l - m).powi(2)).sum::<f64>() / n).sqrt();
                max_err = max_err.max((m - fast.mu[col]).abs());
                max_err = max_err.max((s - fast.sigma_ln[col]).abs());
            }
        }
    }
    let slow_ms = t.elapsed().as_secs_f64() * 1e3;
    assert!(
        max_err < 1e-9,
        "fast column pass differs from brute force by {max_err}"
    );
    (fast_ms, slow_ms)
}

fn main() {
    if let Ok(name) = std::env::var("RISKROUTE_BENCH_CHILD") {
        child(&name);
        return;
    }
    let exe = std::env::current_exe().unwrap();
    println!("risk-map benchmark (release build; median of repeated runs; each workload in its own process)");
    println!(
        "{:<8} {:>10} {:>12} {:>14} {:>14}",
        "grid", "voxels", "median ms", "peak RSS MiB", "bytes/voxel"
    );
    for name in ["paper", "10m"] {
        let out = std::process::Command::new(&exe)
            .env("RISKROUTE_BENCH_CHILD", name)
            .output()
            .unwrap();
        let line = String::from_utf8_lossy(&out.stdout);
        let f: Vec<&str> = line.split_whitespace().collect();
        assert!(
            f.len() == 5,
            "child {name} failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let voxels: f64 = f[1].parse().unwrap();
        let (before, peak): (f64, f64) = (f[3].parse().unwrap(), f[4].parse().unwrap());
        println!(
            "{:<8} {:>10} {:>12} {:>14.1} {:>14.1}",
            name,
            f[1],
            f[2],
            peak / 1048576.0,
            (peak - before) / voxels
        );
    }
    let (fast, slow) = brute_force_ratio();
    println!("column pass on the paper grid: {fast:.2} ms vs brute force {slow:.2} ms (same fields): {:.1}× faster", slow / fast);
    println!("(bytes/voxel = peak RSS growth while building the map, over the city and process baseline)");
}
