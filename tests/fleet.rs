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
    // A DEM rising from 5 m (west) to 65 m (east), as in the terrain input test.
    let mut asc = String::from(
        "ncols 11\nnrows 11\nxllcorner 103.79\nyllcorner 1.26\ncellsize 0.01\nNODATA_value -9999\n",
    );
    for _ in 0..11 {
        let row: Vec<String> = (0..11).map(|c| format!("{}", 5 + 6 * c)).collect();
        asc.push_str(&row.join(" "));
        asc.push('\n');
    }
    d.write("dem.asc", &asc);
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

#[test]
fn a_saved_map_with_a_changed_array_is_refused() {
    let d = Dir::new("fleet-map-changed");
    let m = d.join("M");
    ok(&["risk-map", "--out", path_str(&m)]);
    let p = m.join("risk_fatality.npy");
    let mut bytes = std::fs::read(&p).unwrap();
    let n = bytes.len();
    bytes[n - 3] ^= 0x10;
    std::fs::write(&p, &bytes).unwrap();
    let e = fails(&["plan", "--map", path_str(&m)], 2);
    assert!(e.contains("risk_fatality.npy: SHA-256 "), "{e}");
    assert!(
        e.contains("the file changed after the map was written"),
        "{e}"
    );
}

#[test]
fn a_saved_map_without_a_route_needs_from_and_to() {
    let d = Dir::new("fleet-map-noroute");
    let m = d.join("M");
    ok(&["risk-map", "--out", path_str(&m)]);
    let side = m.join("risk.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&side).unwrap()).unwrap();
    v.as_object_mut().unwrap().remove("route");
    std::fs::write(&side, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    let e = fails(&["plan", "--map", path_str(&m), "--to", "59,59,3"], 2);
    assert!(
        e.contains("--from not given, and the map records no default route: give --from and --to"),
        "{e}"
    );
    let s = ok(&[
        "plan",
        "--map",
        path_str(&m),
        "--from",
        "0,0,0",
        "--to",
        "59,59,3",
    ]);
    assert!(s.contains("optimal"), "{s}");
}
