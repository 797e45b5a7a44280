//! One city map, many flights: `plan --map` on a saved `risk-map --out` folder.

use crate::util::*;
use std::path::Path;

/// `text` with the wall-clock planning time (the one value two runs do not share) blanked:
/// `"plan_seconds": 0.01` in path.json, `planning time","10.06 ms` in the report and the
/// summary's `planning time   10.06 ms`.
fn without_clock(text: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(at) = ["\"plan_seconds\":", "planning time"]
        .iter()
        .filter_map(|k| rest.find(k).map(|p| p + k.len()))
        .min()
    {
        out.push_str(&rest[..at]);
        rest = &rest[at..];
        let skip = rest
            .find(|c: char| !matches!(c, ' ' | '"' | ',' | ':'))
            .filter(|&p| rest[p..].starts_with(|c: char| c.is_ascii_digit()))
            .map(|p| {
                p + rest[p..]
                    .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-'))
                    .unwrap_or(rest.len() - p)
            })
            .unwrap_or(0);
        out.push_str("<clock>");
        rest = &rest[skip..];
    }
    out.push_str(rest);
    out
}

/// Every file of `a` is in `b` with the same bytes (path.json and the report after
/// [`without_clock`]), and `b` has no other file.
fn assert_same_files(a: &Path, b: &Path) {
    let names = |d: &Path| {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        v.sort();
        v
    };
    assert_eq!(names(a), names(b));
    for n in names(a) {
        let (x, y) = (
            std::fs::read(a.join(&n)).unwrap(),
            std::fs::read(b.join(&n)).unwrap(),
        );
        if n == "path.json" || n.ends_with(".html") {
            let (x, y) = (String::from_utf8(x).unwrap(), String::from_utf8(y).unwrap());
            assert!(without_clock(&x) == without_clock(&y), "{n} differs");
            assert!(
                without_clock(&x).contains("<clock>"),
                "{n}: no clock blanked"
            );
        } else {
            assert!(x == y, "{n} differs");
        }
    }
}

/// `plan ARGS --out A` against `risk-map ARGS --out M` + `plan --map M --out B`.
fn same_as_built_in_the_run(d: &Dir, scenario: &[&str], plan_flags: &[&str]) {
    let (a, m, b) = (d.join("A"), d.join("M"), d.join("B"));
    let run = |args: Vec<&str>| ok(&args);
    let sa = run([&["plan"], scenario, plan_flags, &["--out", path_str(&a)]].concat());
    run([&["risk-map"], scenario, &["--out", path_str(&m)]].concat());
    let sb = run([
        &["plan", "--map", path_str(&m)],
        plan_flags,
        &["--out", path_str(&b)],
    ]
    .concat());
    assert_same_files(&a, &b);
    let summary = |s: &str, dir: &Path| without_clock(&s.replace(path_str(dir), "OUT"));
    assert_eq!(summary(&sa, &a), summary(&sb, &b));
    // The saved map's files are the risk-map files of the plan (the plan draws its path on
    // the pictures, so those differ).
    for f in std::fs::read_dir(&m).unwrap() {
        let n = f.unwrap().file_name().into_string().unwrap();
        if !n.ends_with(".png") {
            assert!(
                std::fs::read(m.join(&n)).unwrap() == std::fs::read(a.join(&n)).unwrap(),
                "{n}"
            );
        }
    }
}

#[test]
fn plan_on_a_saved_map_writes_what_a_plan_that_builds_it_writes() {
    let d = Dir::new("fleet-map-default");
    same_as_built_in_the_run(&d, &[], &[]);
}

#[test]
fn plan_on_a_saved_file_city_with_rasters_writes_the_same() {
    let d = Dir::new("fleet-map-files");
    d.write("dem.asc", &rising_dem_asc());
    // A population raster over the same box, with NODATA in its first row.
    let mut pop = String::from(
        "ncols 11\nnrows 11\nxllcorner 103.79\nyllcorner 1.26\ncellsize 0.01\nNODATA_value -9999\n",
    );
    for r in 0..11 {
        let row: Vec<String> = (0..11)
            .map(|c| {
                if r == 0 {
                    "-9999".into()
                } else {
                    format!("{}", 1000 * (r + c))
                }
            })
            .collect();
        pop.push_str(&row.join(" "));
        pop.push('\n');
    }
    d.write("pop.asc", &pop);
    let sc = files_city_scenario(
        &d,
        "terrain = \"dem.asc\"\npopulation = \"pop.asc\"\npopulation_unit = \"per_km2\"",
    );
    same_as_built_in_the_run(&d, &["--scenario", path_str(&sc)], &["--frame", "terrain"]);
    let m = d.join("M");
    assert!(m.join("terrain.npy").is_file());
    assert!(m.join("population.npy").is_file());
    let side: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(m.join("risk.json")).unwrap()).unwrap();
    assert_eq!(side["city"]["terrain"], true);
    assert!(side["sha256"]["terrain.npy"].is_string());
    assert!(side["city"]["no_fly_zones"].as_u64().unwrap() >= 1);
}

/// Each flight of a batch writes what `plan --map M` of that flight alone writes (path.json
/// but for the shared search's `expanded` and the planning time), and a refused flight is a row.
#[test]
fn a_batch_writes_what_each_flight_alone_writes() {
    let d = Dir::new("fleet-batch");
    let m = d.join("M");
    ok(&["risk-map", "--out", path_str(&m)]);
    let flights = [
        ("north", "0,0,0", "59,59,3", "land"),
        ("east", "0,0,0", "58,10,3", "rtl"),
        ("mid", "0,0,0", "20,30,2", "rtl"),
        ("from-b", "40,5,1", "2,57,2", "land"),
        ("outside", "0,0,0", "60,0,0", "land"),
    ];
    let mut csv = String::from("id,from_i,from_j,from_k,to_i,to_j,to_k,end\n");
    for (id, from, to, end) in flights {
        csv.push_str(&format!("{id},{from},{to},{end}\n"));
    }
    let req = d.write("flights.csv", &csv);
    let out = d.join("O");
    let s = ok(&[
        "plan",
        "--map",
        path_str(&m),
        "--requests",
        path_str(&req),
        "--out",
        path_str(&out),
    ]);
    assert!(s.starts_with("planned 4 of 5 flights"), "{s}");
    let summary = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let rows: Vec<&str> = summary.lines().collect();
    assert_eq!(
        rows[0],
        "id,status,distance_km,flight_time_s,risk_index,expected_fatalities,waypoints,reason"
    );
    assert_eq!(rows.len(), 6);
    assert!(rows[5].starts_with("outside,refused,,,,,,"), "{}", rows[5]);
    assert!(
        rows[5].contains("goal (60, 0, 0) is outside the grid"),
        "{}",
        rows[5]
    );
    assert!(!out.join("outside").exists());
    let clean = |text: String| {
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let o = v.as_object_mut().unwrap();
        o.remove("expanded").unwrap();
        o.remove("plan_seconds").unwrap();
        v
    };
    for (n, (id, from, to, end)) in flights.into_iter().take(4).enumerate() {
        let alone = d.join(&format!("alone-{id}"));
        let s = ok(&[
            "plan",
            "--map",
            path_str(&m),
            "--from",
            from,
            "--to",
            to,
            "--end",
            end,
            "--name",
            id,
            "--out",
            path_str(&alone),
        ]);
        let risk = s.lines().find(|l| l.contains("risk index")).unwrap();
        let want = risk.split_whitespace().last().unwrap();
        assert!(
            rows[n + 1].starts_with(&format!("{id},ok,")),
            "{}",
            rows[n + 1]
        );
        assert!(
            rows[n + 1].contains(&format!(",{want},")),
            "{} vs {risk}",
            rows[n + 1]
        );
        let dir = out.join(id);
        let mut names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        names.sort();
        assert_eq!(names.len(), 6, "{names:?}");
        for f in &names {
            let (a, b) = (
                std::fs::read(alone.join(f)).unwrap(),
                std::fs::read(dir.join(f)).unwrap(),
            );
            if f == "path.json" {
                let (a, b) = (String::from_utf8(a).unwrap(), String::from_utf8(b).unwrap());
                assert_eq!(clean(a), clean(b), "{id}/{f}");
            } else {
                assert!(a == b, "{id}/{f} differs from the flight planned alone");
            }
        }
    }
}
