//! Upload benchmark against `sitl_scripts/fake_vehicle.py` on loopback (harness = false).
//!
//!     PYTHON=/tmp/venv-link/bin/python cargo bench --bench upload
//!
//! Needs a Python with pymavlink (`sitl_scripts/requirements.txt`); `PYTHON` defaults to
//! `python3`. Prints a table: a 200-item mission (PX4 conventions, plus one ArduPilot run)
//! uploaded **and verified by read-back**, timed from MISSION_COUNT to the verified read-back
//! (the HEARTBEAT wait is excluded); with no loss, and with 30 % loss each way (median over 20
//! seeded runs). `BENCH_RUNS` overrides the 20.

use riskroute::link::proto::{self, Autopilot, MissionType};
use riskroute::link::{Link, LinkConfig, RetryPolicy};
use riskroute::mission::{cmd, AltFrame, Mission, MissionItem};
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn mission(n: usize) -> Mission {
    let items = (0..n)
        .map(|i| MissionItem {
            command: cmd::NAV_WAYPOINT,
            frame: 3,
            params: [0.0, 2.0, 0.0, f64::NAN],
            lat_deg: 47.397742 + i as f64 * 1.234_567_8e-5,
            lon_deg: 8.545594 + i as f64 * 2.345_678_9e-5,
            alt_m: 30.0 + (i % 50) as f64 * 1.237,
            autocontinue: true,
        })
        .collect();
    Mission {
        home: riskroute::geo::LatLonAlt {
            lat_deg: 47.397742,
            lon_deg: 8.545594,
            alt_m: 488.0,
        },
        items,
        frame: AltFrame::Relative,
        ceiling_m: 120.0,
        cruise_speed_mps: 10.0,
        fence: vec![],
        rally: vec![],
    }
}

struct Vehicle(Child, u16);

impl Drop for Vehicle {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn spawn(args: &[&str]) -> Vehicle {
    let py = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/sitl_scripts/fake_vehicle.py");
    let mut child = Command::new(py)
        .arg(script)
        .args(["--listen", "127.0.0.1:0", "--lifetime", "300"])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("start fake_vehicle.py (set PYTHON to a python with pymavlink)");
    let mut line = String::new();
    BufReader::new(child.stdout.take().expect("stdout"))
        .read_line(&mut line)
        .expect("READY line");
    let port = line
        .split_whitespace()
        .nth(1)
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("fake vehicle did not start: {line:?}"));
    Vehicle(child, port)
}

async fn one(ap: &str, extra: &[&str], policy: RetryPolicy) -> Result<Duration, String> {
    let mut args = vec!["--autopilot", ap];
    args.extend_from_slice(extra);
    let v = spawn(&args);
    let mut cfg = LinkConfig::new(&format!("udpout:127.0.0.1:{}", v.1));
    cfg.policy = policy;
    let link = Link::connect(&cfg).await.map_err(|e| e.to_string())?;
    let items =
        proto::mission_items(&mission(200), link.vehicle().autopilot).map_err(|e| e.to_string())?;
    let t0 = Instant::now();
    let report = link
        .upload_verified(MissionType::Mission, &items, true, &mut |_, _| {})
        .await
        .map_err(|e| e.to_string())?;
    assert!(report.verified);
    Ok(t0.elapsed())
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

fn main() {
    let _ = Autopilot::Px4;
    let runs: u64 = std::env::var("BENCH_RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("runtime");
    rt.block_on(async {
        println!("| case (200 items, upload + verify) | settings | runs | median s | min s | max s | failures |");
        println!("|---|---|---:|---:|---:|---:|---:|");
        let default = RetryPolicy::default();
        let tuned = RetryPolicy {
            timeout_ms: 150,
            item_timeout_ms: 20,
            retries: 30,
            ..RetryPolicy::default()
        };
        let cases: Vec<(&str, &str, Vec<String>, RetryPolicy, u64)> = vec![
            ("no loss, PX4", "protocol defaults", vec![], default, 3),
            ("no loss, ArduPilot", "protocol defaults", vec![], default, 3),
            (
                "30 % loss each way, PX4",
                "--item-timeout-ms 20 --timeout-ms 150 --retries 30; vehicle --resend-ms 20",
                vec![],
                tuned,
                runs,
            ),
        ];
        for (name, settings, _, policy, n) in cases {
            let ap = if name.contains("ArduPilot") {
                "ardupilot"
            } else {
                "px4"
            };
            let mut times = Vec::new();
            let mut failures = 0;
            for seed in 0..n {
                let seed_s = seed.to_string();
                let lossy = name.contains("30 %");
                let extra: Vec<&str> = if lossy {
                    vec![
                        "--seed",
                        &seed_s,
                        "--drop-in",
                        "30",
                        "--drop-out",
                        "30",
                        "--resend-ms",
                        "20",
                    ]
                } else {
                    vec![]
                };
                match one(ap, &extra, policy).await {
                    Ok(d) => times.push(d.as_secs_f64()),
                    Err(e) => {
                        eprintln!("{name} seed {seed}: {e}");
                        failures += 1;
                    }
                }
            }
            if times.is_empty() {
                println!("| {name} | {settings} | {n} | – | – | – | {failures} |");
                continue;
            }
            let min = times.iter().cloned().fold(f64::INFINITY, f64::min);
            let max = times.iter().cloned().fold(0.0, f64::max);
            println!(
                "| {name} | {settings} | {n} | {:.3} | {min:.3} | {max:.3} | {failures} |",
                median(times.clone())
            );
        }
    });
}
