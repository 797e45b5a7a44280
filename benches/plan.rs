//! Planner benchmark: riskroute's exact Dijkstra / A* against a textbook Dijkstra, the
//! `pathfinding` crate and scikit-image's `MCP_Geometric`, on seeded synthetic cost grids.
//!
//! Run: `cargo bench --bench plan` (about a minute on 2 cores). Environment:
//! - `PLAN_BENCH_SKIP_HUGE=1` skips the 35 M-voxel grid;
//! - `PLAN_BENCH_PROFILE=1` (Eq. 21) or `PLAN_BENCH_PROFILE=safe` runs only interleaved rounds on
//!   the 4.3 M-voxel grid against the textbook Dijkstra; `PLAN_BENCH_MOVES=1` only the
//!   interleaved safe-vs-Eq. 21 rounds there;
//! - `RISKROUTE_PYTHON=/path/to/python` picks the interpreter for the scikit-image script
//!   (default: `./.venv/bin/python` if present, else `python3`).
//!
//! Every baseline runs on the same grid and the same move set as riskroute and its optimum is
//! checked against riskroute's to 1e-9 relative (the bench panics otherwise). The baselines
//! implement Eq. 21's 26 moves, so the comparison rows use `Moves::Eq21`; the textbook Dijkstra
//! also has a safe-moves mode (its own bounding-box test), compared with riskroute's
//! `Moves::Safe` (the default of `plan`) in the "safe moves" rows. Times are medians of repeated runs
//! of the whole call (validation and allocation included). Peak memory is the growth of the
//! process's peak RSS (`VmHWM`, reset through `/proc/self/clear_refs`) during one run.

use pathfinding::num_traits::Zero;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use riskroute::grid::{GridSpec, Voxel, MOVES};
use riskroute::planner::{self, CostField, Moves, Objective, PlanResult, Query, Tie, Workspace};
use riskroute::seeded::StableDraws;
use std::cmp::{Ordering, Reverse};
use std::collections::BinaryHeap;
use std::time::{Duration, Instant};

// ---------------------------------------------------------------------------------------------
// Synthetic workloads

/// A seeded cost grid: smooth risk (a few Gaussian "amenity" bumps over a base, varying with
/// altitude like the paper's categories: noise falls off with height, fatality grows) and
/// obstacles from rectangular buildings with log-normal heights, denser near the bumps, until
/// `obstacle_frac` of the voxels are blocked. The start and goal columns are kept free.
fn synthetic(
    nx: usize,
    ny: usize,
    nz: usize,
    l_xy: f64,
    l_z: f64,
    seed: u64,
    obstacle_frac: f64,
) -> (GridSpec, Vec<f64>) {
    let grid = GridSpec {
        nx,
        ny,
        nz,
        l_xy_m: l_xy,
        l_z_m: l_z,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (x_m, y_m) = (grid.x_m(), grid.y_m());
    let centres: Vec<(f64, f64, f64, f64)> = (0..8)
        .map(|_| {
            (
                rng.uniform_f64(0.0..x_m),
                rng.uniform_f64(0.0..y_m),
                rng.uniform_f64(300.0..1200.0),
                rng.uniform_f64(0.3..1.0),
            )
        })
        .collect();
    let mut column = vec![0.0f64; grid.columns()];
    for j in 0..ny {
        for i in 0..nx {
            let (x, y) = grid.column_centroid(i, j);
            let mut s = 0.0;
            for &(cx, cy, sd, a) in &centres {
                let r2 = (x - cx).powi(2) + (y - cy).powi(2);
                s += a * (-r2 / (2.0 * sd * sd)).exp();
            }
            column[j * nx + i] = s;
        }
    }
    let mut cost = vec![0.0f64; grid.len()];
    for k in 0..nz {
        let h = grid.layer_altitude(k);
        let fatality = 0.4 + 0.6 * (1.0 - (-h / 60.0).exp());
        let noise = 0.3 * (-h / 40.0).exp();
        for c in 0..grid.columns() {
            cost[k * grid.columns() + c] =
                0.02 + 0.5 * column[c] * fatality + noise * (0.5 + column[c]);
        }
    }
    let target = (obstacle_frac * grid.len() as f64) as usize;
    let mut blocked = 0usize;
    let keep = |i: usize, j: usize| (i == 0 && j == 0) || (i == nx - 1 && j == ny - 1);
    while blocked < target {
        // Pick a centre, scatter around it.
        let &(cx, cy, sd, _) = &centres[rng.index(centres.len())];
        let x = (cx + rng.uniform_f64(-2.0..2.0) * sd).clamp(0.0, x_m - 1e-6);
        let y = (cy + rng.uniform_f64(-2.0..2.0) * sd).clamp(0.0, y_m - 1e-6);
        let (w, d) = (
            rng.uniform_f64(20.0..90.0f64),
            rng.uniform_f64(20.0..90.0f64),
        );
        // Log-normal height, μ = 3.0467, σ = 0.5 (Box-Muller).
        let (u1, u2): (f64, f64) = (rng.uniform_f64(1e-12..1.0), rng.uniform_f64(0.0..1.0));
        let normal = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
        let height = (3.0467 + 0.5 * normal).exp()
            * (1.0 + 2.0 * (-(((x - cx).powi(2) + (y - cy).powi(2)) / (sd * sd))).exp());
        let (i0, i1) = ((x / l_xy) as usize, (((x + w) / l_xy) as usize).min(nx - 1));
        let (j0, j1) = ((y / l_xy) as usize, (((y + d) / l_xy) as usize).min(ny - 1));
        for j in j0..=j1 {
            for i in i0..=i1 {
                if keep(i, j) {
                    continue;
                }
                for k in 0..nz {
                    if grid.layer_bottom(k) < height {
                        let idx = grid.index(Voxel::new(i, j, k));
                        if cost[idx].is_finite() {
                            cost[idx] = f64::INFINITY;
                            blocked += 1;
                        }
                    }
                }
            }
        }
    }
    (grid, cost)
}

// ---------------------------------------------------------------------------------------------
// Baseline 1: textbook Dijkstra (std BinaryHeap, Vec<f64> distances, parent index per voxel)

#[derive(Clone, Copy, PartialEq, Debug)]
struct F(f64);
impl Eq for F {}
impl PartialOrd for F {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for F {
    fn cmp(&self, o: &Self) -> Ordering {
        self.0.total_cmp(&o.0)
    }
}
impl std::ops::Add for F {
    type Output = F;
    fn add(self, o: F) -> F {
        F(self.0 + o.0)
    }
}
impl Zero for F {
    fn zero() -> F {
        F(0.0)
    }
    fn is_zero(&self) -> bool {
        self.0 == 0.0
    }
}

/// Vertex objective (λ = 0): the cost of a move is the cost of the voxel entered. Eq. 21 moves,
/// or with `safe` only moves whose whole bounding box is free.
fn textbook_dijkstra(
    grid: &GridSpec,
    cost: &[f64],
    s: usize,
    g: usize,
    safe: bool,
) -> Option<(f64, Vec<usize>, usize)> {
    let n = grid.len();
    let mut dist = vec![f64::INFINITY; n];
    let mut parent = vec![usize::MAX; n];
    let mut heap = BinaryHeap::new();
    dist[s] = 0.0;
    heap.push(Reverse((F(0.0), s)));
    let mut expanded = 0;
    while let Some(Reverse((F(d), u))) = heap.pop() {
        if d > dist[u] {
            continue;
        }
        expanded += 1;
        if u == g {
            let mut path = vec![g];
            while let Some(&last) = path.last() {
                if parent[last] == usize::MAX {
                    break;
                }
                path.push(parent[last]);
            }
            path.reverse();
            return Some((d, path, expanded));
        }
        let p = grid.voxel(u);
        for &(di, dj, dk) in &MOVES {
            let (i, j, k) = (
                p.i as i64 + di as i64,
                p.j as i64 + dj as i64,
                p.k as i64 + dk as i64,
            );
            if !grid.contains(i, j, k) {
                continue;
            }
            let v = grid.index(Voxel::new(i as usize, j as usize, k as usize));
            let c = cost[v];
            if !c.is_finite() {
                continue;
            }
            if safe {
                // Every voxel p + (a, b, c), a ∈ {0, di}, b ∈ {0, dj}, c ∈ {0, dk}, is free.
                let mut clear = true;
                for a in [0, di] {
                    for b in [0, dj] {
                        for cc in [0, dk] {
                            let w = Voxel::new(
                                (p.i as i64 + a as i64) as usize,
                                (p.j as i64 + b as i64) as usize,
                                (p.k as i64 + cc as i64) as usize,
                            );
                            clear &= cost[grid.index(w)].is_finite();
                        }
                    }
                }
                if !clear {
                    continue;
                }
            }
            let nd = d + c;
            if nd < dist[v] {
                dist[v] = nd;
                parent[v] = u;
                heap.push(Reverse((F(nd), v)));
            }
        }
    }
    None
}

// ---------------------------------------------------------------------------------------------
// Baseline 2: the pathfinding crate

fn pathfinding_dijkstra(
    grid: &GridSpec,
    cost: &[f64],
    s: usize,
    g: usize,
) -> Option<(f64, Vec<usize>)> {
    let successors = |&u: &usize| {
        let p = grid.voxel(u);
        MOVES.iter().filter_map(move |&(di, dj, dk)| {
            let (i, j, k) = (
                p.i as i64 + di as i64,
                p.j as i64 + dj as i64,
                p.k as i64 + dk as i64,
            );
            if !grid.contains(i, j, k) {
                return None;
            }
            let v = grid.index(Voxel::new(i as usize, j as usize, k as usize));
            cost[v].is_finite().then_some((v, F(cost[v])))
        })
    };
    pathfinding::directed::dijkstra::dijkstra(&s, successors, |&u| u == g).map(|(p, c)| (c.0, p))
}

// ---------------------------------------------------------------------------------------------
// Measurement helpers

fn status_kib(field: &str) -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with(field))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Run `f` once and return its result and the growth of peak RSS in bytes during it.
fn peak_growth<T>(f: impl FnOnce() -> T) -> (T, Option<u64>) {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
    let base = status_kib("VmRSS:");
    let out = f();
    let peak = status_kib("VmHWM:");
    (out, base.zip(peak).map(|(b, p)| p.saturating_sub(b) * 1024))
}

fn median<T>(reps: usize, mut f: impl FnMut() -> T) -> (Duration, T) {
    let mut times = Vec::with_capacity(reps);
    let mut last = None;
    for _ in 0..reps {
        let t = Instant::now();
        let out = f();
        times.push(t.elapsed());
        last = Some(out);
    }
    times.sort();
    (times[reps / 2], last.expect("reps >= 1"))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

struct Row {
    grid: String,
    planner: String,
    time: Duration,
    expanded: Option<usize>,
    cost: f64,
    mem: Option<u64>,
    voxels: usize,
    reference: Option<Duration>,
}

fn print_header() {
    println!(
        "| {:<14} | {:<34} | {:>11} | {:>10} | {:>14} | {:>10} | {:>8} | {:>8} |",
        "grid", "planner", "time (ms)", "expanded", "cost", "peak MiB", "B/voxel", "speed-up"
    );
    println!(
        "|{:-<16}|{:-<36}|{:->13}|{:->12}|{:->16}|{:->12}|{:->10}|{:->10}|",
        "", "", "", "", "", "", "", ""
    );
}

fn print_row(r: &Row) {
    let mem = r
        .mem
        .map(|m| format!("{:.1}", m as f64 / 1048576.0))
        .unwrap_or_else(|| "-".into());
    let per = r
        .mem
        .map(|m| format!("{:.1}", m as f64 / r.voxels as f64))
        .unwrap_or_else(|| "-".into());
    let exp = r
        .expanded
        .map(|e| e.to_string())
        .unwrap_or_else(|| "-".into());
    let speed = r
        .reference
        .map(|t| format!("{:.2}×", t.as_secs_f64() / r.time.as_secs_f64()))
        .unwrap_or_else(|| "1.00×".into());
    println!(
        "| {:<14} | {:<34} | {:>11.3} | {:>10} | {:>14.6} | {:>10} | {:>8} | {:>8} |",
        r.grid,
        r.planner,
        r.time.as_secs_f64() * 1e3,
        exp,
        r.cost,
        mem,
        per,
        speed
    );
}

struct Reps {
    ours: usize,
    textbook: usize,
    pathfinding: usize,
}

/// Riskroute Dijkstra and A* vs the textbook Dijkstra and the pathfinding crate, vertex objective.
fn workload(name: &str, grid: &GridSpec, cost: &[f64], reps: &Reps) -> (PlanResult, Duration) {
    let n = grid.len();
    let s = Voxel::new(0, 0, 0);
    let g = Voxel::new(grid.nx - 1, grid.ny - 1, grid.nz - 1);
    let q = Query::new(s, g, Objective::Vertex).with_moves(Moves::Eq21);
    let (si, gi) = (grid.index(s), grid.index(g));

    let (t_text, (c_text, p_text, e_text)) = median(reps.textbook, || {
        textbook_dijkstra(grid, cost, si, gi, false).expect("textbook: no path")
    });
    let (_, m_text) = peak_growth(|| textbook_dijkstra(grid, cost, si, gi, false));
    let mut rows = vec![Row {
        grid: name.into(),
        planner: "textbook Dijkstra (BinaryHeap)".into(),
        time: t_text,
        expanded: Some(e_text),
        cost: c_text,
        mem: m_text,
        voxels: n,
        reference: None,
    }];
    assert!(p_text.len() >= 2);

    let (t_d, r_d) = median(reps.ours, || {
        planner::dijkstra(grid, cost, &q).expect("dijkstra")
    });
    let (_, m_d) = peak_growth(|| planner::dijkstra(grid, cost, &q).expect("dijkstra"));
    assert!(
        close(r_d.cost, c_text),
        "{name}: riskroute {} vs textbook {}",
        r_d.cost,
        c_text
    );
    rows.push(Row {
        grid: name.into(),
        planner: "riskroute dijkstra".into(),
        time: t_d,
        expanded: Some(r_d.expanded),
        cost: r_d.cost,
        mem: m_d,
        voxels: n,
        reference: Some(t_text),
    });

    // Reused workspace and pre-validated field: the EDA inner-loop situation.
    let field = CostField::new(grid, cost).unwrap();
    let mut ws = Workspace::new();
    let (t_ws, r_ws) = median(reps.ours, || ws.dijkstra(&field, &q).unwrap());
    assert!(close(r_ws.cost, c_text));
    rows.push(Row {
        grid: name.into(),
        planner: "riskroute dijkstra (workspace)".into(),
        time: t_ws,
        expanded: Some(r_ws.expanded),
        cost: r_ws.cost,
        mem: None,
        voxels: n,
        reference: Some(t_text),
    });
    // The same search one way only (the bidirectional search is the default where Dial's
    // buckets apply; it must give the same cost bits and path).
    let mut one = Workspace::new();
    one.set_one_way(true);
    let (t_one, r_one) = median(reps.ours, || one.dijkstra(&field, &q).unwrap());
    assert_eq!(
        r_one.cost.to_bits(),
        r_ws.cost.to_bits(),
        "{name}: one-way cost"
    );
    assert_eq!(r_one.path, r_ws.path, "{name}: one-way path");
    rows.push(Row {
        grid: name.into(),
        planner: "riskroute dijkstra one-way (ws)".into(),
        time: t_one,
        expanded: Some(r_one.expanded),
        cost: r_one.cost,
        mem: None,
        voxels: n,
        reference: Some(t_text),
    });

    let (t_a, r_a) = median(reps.ours, || planner::astar(grid, cost, &q).expect("astar"));
    let (_, m_a) = peak_growth(|| planner::astar(grid, cost, &q).expect("astar"));
    assert!(
        close(r_a.cost, c_text),
        "{name}: astar {} vs textbook {}",
        r_a.cost,
        c_text
    );
    rows.push(Row {
        grid: name.into(),
        planner: "riskroute astar".into(),
        time: t_a,
        expanded: Some(r_a.expanded),
        cost: r_a.cost,
        mem: m_a,
        voxels: n,
        reference: Some(t_text),
    });

    if reps.pathfinding > 0 {
        let (t_p, (c_p, _)) = median(reps.pathfinding, || {
            pathfinding_dijkstra(grid, cost, si, gi).expect("pathfinding: no path")
        });
        let (_, m_p) = peak_growth(|| pathfinding_dijkstra(grid, cost, si, gi));
        assert!(
            close(c_p, c_text),
            "{name}: pathfinding {c_p} vs textbook {c_text}"
        );
        rows.push(Row {
            grid: name.into(),
            planner: "pathfinding::dijkstra".into(),
            time: t_p,
            expanded: None,
            cost: c_p,
            mem: m_p,
            voxels: n,
            reference: Some(t_text),
        });
    }
    // Safe moves (the default of `plan`): riskroute against the textbook's own safe mode, and
    // the time ratio against Eq. 21 in the same run.
    let qs = q.with_moves(Moves::Safe);
    let (t_ts, (c_ts, _, e_ts)) = median(reps.textbook, || {
        textbook_dijkstra(grid, cost, si, gi, true).expect("textbook safe: no path")
    });
    let (t_ds, r_ds) = median(reps.ours, || planner::dijkstra(grid, cost, &qs).unwrap());
    let (_, m_ds) = peak_growth(|| planner::dijkstra(grid, cost, &qs).unwrap());
    let (t_as, r_as) = median(reps.ours, || planner::astar(grid, cost, &qs).unwrap());
    assert!(
        close(r_ds.cost, c_ts) && close(r_as.cost, c_ts),
        "{name}: safe riskroute {} / {} vs textbook {}",
        r_ds.cost,
        r_as.cost,
        c_ts
    );
    assert!(r_ds.cost >= c_text * (1.0 - 1e-12), "safe below eq21");
    for (label, t, e, c, m) in [
        ("textbook Dijkstra, safe moves", t_ts, e_ts, c_ts, None),
        (
            "riskroute dijkstra, safe moves",
            t_ds,
            r_ds.expanded,
            r_ds.cost,
            m_ds,
        ),
        (
            "riskroute astar, safe moves",
            t_as,
            r_as.expanded,
            r_as.cost,
            None,
        ),
    ] {
        rows.push(Row {
            grid: name.into(),
            planner: label.into(),
            time: t,
            expanded: Some(e),
            cost: c,
            mem: m,
            voxels: n,
            reference: Some(t_ts),
        });
    }
    for r in &rows {
        print_row(r);
    }
    println!(
        "| {name:<14} | safe / eq21 time: dijkstra {:.3}, astar {:.3}; cost +{:.3} % |",
        t_ds.as_secs_f64() / t_d.as_secs_f64(),
        t_as.as_secs_f64() / t_a.as_secs_f64(),
        100.0 * (r_ds.cost / r_d.cost - 1.0)
    );
    (r_d, t_d)
}

/// The other objectives on one grid (riskroute only, Dijkstra vs A*).
fn objectives(name: &str, grid: &GridSpec, cost: &[f64], reps: usize) {
    let s = Voxel::new(0, 0, 0);
    let g = Voxel::new(grid.nx - 1, grid.ny - 1, grid.nz - 1);
    for (label, obj, lam) in [
        (
            "exposure 10 m/s",
            Objective::Exposure {
                cruise_speed_mps: 10.0,
            },
            0.0,
        ),
        ("vertex + λ=1e-3/m", Objective::Vertex, 1e-3),
        (
            "distance, least-risk",
            Objective::Distance {
                tie: Tie::LeastRisk,
            },
            0.0,
        ),
        (
            "distance, most-risk",
            Objective::Distance { tie: Tie::MostRisk },
            0.0,
        ),
    ] {
        let q = Query::new(s, g, obj)
            .with_distance_weight(lam)
            .with_moves(Moves::Eq21);
        let (t_d, r_d) = median(reps, || planner::dijkstra(grid, cost, &q).unwrap());
        let (t_a, r_a) = median(reps, || planner::astar(grid, cost, &q).unwrap());
        assert!(
            close(r_d.cost, r_a.cost),
            "{name} {label}: {} vs {}",
            r_d.cost,
            r_a.cost
        );
        for (p, t, r) in [("dijkstra", t_d, &r_d), ("astar", t_a, &r_a)] {
            print_row(&Row {
                grid: name.into(),
                planner: format!("riskroute {p}, {label}"),
                time: t,
                expanded: Some(r.expanded),
                cost: r.cost,
                mem: None,
                voxels: grid.len(),
                reference: Some(t_d),
            });
        }
    }
}

/// Write `cost` as a float64 `.npy` of shape (nz, ny, nx).
fn write_npy(path: &std::path::Path, grid: &GridSpec, cost: &[f64]) -> std::io::Result<()> {
    use npyz::WriterBuilder;
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut w = npyz::WriteOptions::new()
        .default_dtype()
        .shape(&[grid.nz as u64, grid.ny as u64, grid.nx as u64])
        .writer(file)
        .begin_nd()?;
    w.extend(cost.iter().copied())?;
    w.finish()
}

fn python() -> String {
    if let Ok(p) = std::env::var("RISKROUTE_PYTHON") {
        return p;
    }
    let venv = concat!(env!("CARGO_MANIFEST_DIR"), "/.venv/bin/python");
    if std::path::Path::new(venv).exists() {
        venv.to_string()
    } else {
        "python3".to_string()
    }
}

/// scikit-image on the same grid. MCP_Geometric's edge cost is ½(c(u)+c(v))·|step| with the
/// real cell sizes (`sampling`), i.e. riskroute's `exposure` objective at 1 m/s, so the optimum
/// is compared exactly against riskroute's Dijkstra on that objective.
fn skimage(name: &str, grid: &GridSpec, cost: &[f64]) {
    let s = Voxel::new(0, 0, 0);
    let g = Voxel::new(grid.nx - 1, grid.ny - 1, grid.nz - 1);
    // MCP_Geometric(fully_connected=True) is Eq. 21's graph.
    let q = Query::new(
        s,
        g,
        Objective::Exposure {
            cruise_speed_mps: 1.0,
        },
    )
    .with_moves(Moves::Eq21);
    let (t_ours, r) = median(5, || planner::dijkstra(grid, cost, &q).unwrap());
    let (t_astar, ra) = median(5, || planner::astar(grid, cost, &q).unwrap());
    assert!(
        close(ra.cost, r.cost),
        "astar {} vs dijkstra {}",
        ra.cost,
        r.cost
    );
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/sitl_scripts/bench_skimage.py");
    let dir = tempfile::tempdir().expect("tempdir");
    let npy = dir.path().join("costs.npy");
    write_npy(&npy, grid, cost).expect("write npy");
    let py = python();
    let args = [
        script.to_string(),
        npy.display().to_string(),
        "--start".into(),
        format!("{},{},{}", s.i, s.j, s.k),
        "--goal".into(),
        format!("{},{},{}", g.i, g.j, g.k),
        "--lxy".into(),
        grid.l_xy_m.to_string(),
        "--lz".into(),
        grid.l_z_m.to_string(),
        "--reps".into(),
        "3".into(),
    ];
    let has_skimage = std::process::Command::new(&py)
        .args(["-c", "import skimage"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    print_row(&Row {
        grid: name.into(),
        planner: "riskroute dijkstra, exposure 1 m/s".into(),
        time: t_ours,
        expanded: Some(r.expanded),
        cost: r.cost,
        mem: None,
        voxels: grid.len(),
        reference: None,
    });
    print_row(&Row {
        grid: name.into(),
        planner: "riskroute astar, exposure 1 m/s".into(),
        time: t_astar,
        expanded: Some(ra.expanded),
        cost: ra.cost,
        mem: None,
        voxels: grid.len(),
        reference: Some(t_ours),
    });
    if !has_skimage {
        println!(
            "\nscikit-image is not importable with `{py}`: to compare, `python3 -m venv .venv && .venv/bin/pip install -r sitl_scripts/requirements-bench.txt`, then rerun, or run `python3 {} <grid.npy> --start 0,0,0 --goal {},{},{} --lxy {} --lz {}` on a grid exported with `riskroute risk-map`.",
            args[0], g.i, g.j, g.k, grid.l_xy_m, grid.l_z_m
        );
        return;
    }
    let out = std::process::Command::new(&py)
        .args(&args)
        .output()
        .expect("run bench_skimage.py");
    if !out.status.success() {
        println!(
            "bench_skimage.py failed:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        return;
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let field = |key: &str| -> Option<f64> {
        let line = text.lines().find(|l| l.starts_with(key))?;
        line.split_whitespace().nth(1)?.parse().ok()
    };
    let (Some(t_find), Some(t_total), Some(c_sk)) =
        (field("find_costs_s"), field("total_s"), field("cost"))
    else {
        println!("could not parse bench_skimage.py output:\n{text}");
        return;
    };
    let same = close(c_sk, r.cost);
    for (label, t) in [
        ("skimage MCP_Geometric find_costs", t_find),
        ("skimage MCP_Geometric total", t_total),
    ] {
        print_row(&Row {
            grid: name.into(),
            planner: label.into(),
            time: Duration::from_secs_f64(t),
            expanded: None,
            cost: c_sk,
            mem: None,
            voxels: grid.len(),
            reference: Some(t_ours),
        });
    }
    let (d, a) = (t_ours.as_secs_f64(), t_astar.as_secs_f64());
    println!(
        "\nscikit-image vs riskroute (exposure at 1 m/s = MCP_Geometric's cost model): optimum {} ({c_sk} vs {}, rel. diff {:.1e}).\nriskroute dijkstra is {:.1}× faster than find_costs alone and {:.1}× faster than constructor + find_costs; riskroute astar {:.1}× and {:.1}×.",
        if same { "identical to 1e-9" } else { "DIFFERENT" },
        r.cost,
        (c_sk - r.cost).abs() / r.cost,
        t_find / d,
        t_total / d,
        t_find / a,
        t_total / a
    );
}

/// Safe against Eq. 21 moves on one grid in interleaved rounds (so a load change hits both
/// alike): median per-round time ratios, per call and with a reused workspace, Dijkstra and A*.
fn moves_rounds(name: &str, grid: &GridSpec, cost: &[f64], rounds: usize) {
    let q = Query::new(
        Voxel::new(0, 0, 0),
        Voxel::new(grid.nx - 1, grid.ny - 1, grid.nz - 1),
        Objective::Vertex,
    );
    let (qe, qs) = (q.with_moves(Moves::Eq21), q.with_moves(Moves::Safe));
    let field = CostField::new(grid, cost).unwrap();
    let mut ws = Workspace::new();
    let time = |f: &mut dyn FnMut() -> PlanResult| {
        let t = Instant::now();
        let r = f();
        (t.elapsed().as_secs_f64(), r.cost)
    };
    let mut ratios: Vec<[f64; 3]> = Vec::new();
    let mut last = [0.0; 6];
    for _ in 0..rounds {
        let (a, ce) = time(&mut || planner::dijkstra(grid, cost, &qe).unwrap());
        let (b, cs) = time(&mut || planner::dijkstra(grid, cost, &qs).unwrap());
        let (c, _) = time(&mut || ws.dijkstra(&field, &qe).unwrap());
        let (d, _) = time(&mut || ws.dijkstra(&field, &qs).unwrap());
        let (e, _) = time(&mut || ws.astar(&field, &qe).unwrap());
        let (f, _) = time(&mut || ws.astar(&field, &qs).unwrap());
        assert!(cs >= ce * (1.0 - 1e-12));
        ratios.push([b / a, d / c, f / e]);
        last = [a, b, c, d, e, f];
    }
    let med = |k: usize| {
        let mut v: Vec<f64> = ratios.iter().map(|r| r[k]).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "{name}: safe / eq21 time, median of {rounds} interleaved rounds: dijkstra per call {:.3}, dijkstra workspace {:.3}, astar workspace {:.3} (last round ms: {:.1} / {:.1}, {:.1} / {:.1}, {:.1} / {:.1})",
        med(0),
        med(1),
        med(2),
        last[0] * 1e3,
        last[1] * 1e3,
        last[2] * 1e3,
        last[3] * 1e3,
        last[4] * 1e3,
        last[5] * 1e3
    );
}

fn main() {
    // `cargo bench` passes `--bench`; ignore arguments.
    if std::env::var_os("PLAN_BENCH_MOVES").is_some() {
        let (g, c) = synthetic(600, 600, 12, 10.0, 10.0, 3, 0.03);
        moves_rounds("600×600×12", &g, &c, 9);
        return;
    }
    if std::env::var_os("PLAN_BENCH_PROFILE").is_some() {
        // Only riskroute's Dijkstra on the 4.3 M-voxel grid, for `perf record`.
        let (g, c) = synthetic(600, 600, 12, 10.0, 10.0, 3, 0.03);
        let moves = match std::env::var("PLAN_BENCH_PROFILE").as_deref() {
            Ok("safe") => Moves::Safe,
            _ => Moves::Eq21,
        };
        let q = Query::new(
            Voxel::new(0, 0, 0),
            Voxel::new(599, 599, 11),
            Objective::Vertex,
        )
        .with_moves(moves);
        // Interleaved rounds, so that a load change hits both sides alike; per-round ratios.
        let field = CostField::new(&g, &c).unwrap();
        let mut ws = Workspace::new();
        let mut exposure = q;
        exposure.objective = Objective::Exposure {
            cruise_speed_mps: 1.0,
        };
        let mut rows: Vec<[f64; 7]> = Vec::new();
        for _ in 0..9 {
            let t = Instant::now();
            let r = planner::dijkstra(&g, &c, &q).unwrap();
            let a = t.elapsed().as_secs_f64();
            let t = Instant::now();
            ws.dijkstra(&field, &q).unwrap();
            let b = t.elapsed().as_secs_f64();
            let t = Instant::now();
            ws.astar(&field, &q).unwrap();
            let e = t.elapsed().as_secs_f64();
            let t = Instant::now();
            ws.dijkstra(&field, &exposure).unwrap();
            let x = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let ax = ws.astar(&field, &exposure).unwrap();
            let y = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let tb = textbook_dijkstra(&g, &c, 0, g.len() - 1, moves == Moves::Safe).unwrap();
            let z = t.elapsed().as_secs_f64();
            assert!(close(tb.0, r.cost));
            rows.push([a, b, e, x, z, y, ax.expanded as f64]);
        }
        let med = |f: &dyn Fn(&[f64; 7]) -> f64| {
            let mut v: Vec<f64> = rows.iter().map(f).collect();
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        println!(
            "median ms: dijkstra {:.1}  workspace {:.1}  astar {:.1}  exposure {:.1}  textbook {:.1}",
            med(&|r| r[0] * 1e3),
            med(&|r| r[1] * 1e3),
            med(&|r| r[2] * 1e3),
            med(&|r| r[3] * 1e3),
            med(&|r| r[4] * 1e3)
        );
        println!(
            "median per-round speed-up vs textbook: dijkstra {:.2}×  workspace {:.2}×  astar {:.2}×",
            med(&|r| r[4] / r[0]),
            med(&|r| r[4] / r[1]),
            med(&|r| r[4] / r[2])
        );
        let min = |c: usize| rows.iter().map(|r| r[c]).fold(f64::INFINITY, f64::min);
        println!(
            "min ms: dijkstra {:.1}  workspace {:.1}  astar {:.1}  exposure {:.1}  textbook {:.1}  (ratios {:.2}× {:.2}× {:.2}×)",
            min(0) * 1e3,
            min(1) * 1e3,
            min(2) * 1e3,
            min(3) * 1e3,
            min(4) * 1e3,
            min(4) / min(0),
            min(4) / min(1),
            min(4) / min(2)
        );
        println!(
            "min ms: astar exposure {:.1} (expanded {})",
            min(5) * 1e3,
            rows[0][6]
        );
        return;
    }
    println!("riskroute planner benchmark (26-connected, vertex objective unless noted; start (0,0,0) → far top corner)\n");
    print_header();
    let (g, c) = synthetic(60, 60, 4, 100.0, 30.0, 1, 0.03);
    workload(
        "60×60×4",
        &g,
        &c,
        &Reps {
            ours: 201,
            textbook: 51,
            pathfinding: 11,
        },
    );
    objectives("60×60×4", &g, &c, 51);

    let (g, c) = synthetic(300, 300, 12, 20.0, 10.0, 2, 0.03);
    workload(
        "300×300×12",
        &g,
        &c,
        &Reps {
            ours: 7,
            textbook: 3,
            pathfinding: 1,
        },
    );

    let (g6, c6) = synthetic(600, 600, 12, 10.0, 10.0, 3, 0.03);
    workload(
        "600×600×12",
        &g6,
        &c6,
        &Reps {
            ours: 5,
            textbook: 3,
            pathfinding: 1,
        },
    );
    objectives("600×600×12", &g6, &c6, 1);
    skimage("600×600×12", &g6, &c6);
    println!();
    moves_rounds("600×600×12", &g6, &c6, 9);
    drop((g6, c6));

    if std::env::var_os("PLAN_BENCH_SKIP_HUGE").is_none() {
        let (g, c) = synthetic(1200, 1200, 24, 5.0, 5.0, 4, 0.03);
        println!(
            "\n35 M voxels ({} MiB of f64 costs), one run each:",
            c.len() * 8 >> 20
        );
        print_header();
        workload(
            "1200×1200×24",
            &g,
            &c,
            &Reps {
                ours: 1,
                textbook: 1,
                pathfinding: 0,
            },
        );
    }
}
