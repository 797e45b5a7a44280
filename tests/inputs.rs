//! File inputs end to end: OSM PBF, GeoJSON districts and no-fly zones, terrain rasters.

use crate::util::*;
use std::path::Path;

fn fixture(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
        .display()
        .to_string()
}

fn scenario(d: &Dir, extra_files: &str) -> std::path::PathBuf {
    files_city_scenario(d, extra_files)
}

#[test]
fn osm_and_geojson_city_plans_around_the_zone() {
    let d = Dir::new("inputs-files");
    let sc = scenario(&d, "");
    let out = d.join("out");
    ok(&["plan", "--scenario", path_str(&sc), "--out", path_str(&out)]);
    let city: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("city.geojson")).unwrap()).unwrap();
    let kinds: Vec<&str> = city["features"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["properties"]["kind"].as_str().unwrap())
        .collect();
    let count = |k: &str| kinds.iter().filter(|&&x| x == k).count();
    assert!(count("building") >= 5, "{kinds:?}");
    assert!(count("amenity") >= 4, "{kinds:?}");
    assert_eq!(count("no_fly"), 1);
    assert_eq!(count("district"), 1);
    assert!(count("road") >= 2);
    // The full-height zone is an exclusion polygon of the fence, and the checker passes.
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("files-city.plan")).unwrap())
            .unwrap();
    let polys = plan["geoFence"]["polygons"].as_array().unwrap();
    assert_eq!(polys.iter().filter(|p| p["inclusion"] == false).count(), 1);
    ok(&["check", path_str(&out.join("files-city.plan"))]);
    // The home position carries the origin's ground altitude.
    assert_eq!(plan["mission"]["plannedHomePosition"][2], 5.0);
}

#[test]
fn terrain_raster_is_used() {
    let d = Dir::new("inputs-terrain");
    // 0.1° × 0.1° ESRI grid rising from 5 m (west) to 65 m (east).
    let mut asc = String::from(
        "ncols 11\nnrows 11\nxllcorner 103.79\nyllcorner 1.26\ncellsize 0.01\nNODATA_value -9999\n",
    );
    for _ in 0..11 {
        let row: Vec<String> = (0..11).map(|c| format!("{}", 5 + 6 * c)).collect();
        asc.push_str(&row.join(" "));
        asc.push('\n');
    }
    d.write("dem.asc", &asc);
    let sc = scenario(&d, "terrain = \"dem.asc\"");
    let out = d.join("out");
    ok(&[
        "plan",
        "--scenario",
        path_str(&sc),
        "--frame",
        "terrain",
        "--out",
        path_str(&out),
    ]);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("risk.json")).unwrap()).unwrap();
    assert_eq!(json["city"]["terrain"], true);
    // Terrain frame: every positional altitude is a layer centroid height above ground.
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("files-city.plan")).unwrap())
            .unwrap();
    for it in plan["mission"]["items"].as_array().unwrap() {
        if it["command"] == 16 {
            assert_eq!(it["frame"], 10);
            let alt = it["params"][6].as_f64().unwrap();
            assert!([15.0, 45.0, 75.0, 105.0].contains(&alt), "{alt}");
        }
    }
    // A raster that does not cover the grid is refused, naming the file.
    d.write(
        "small.asc",
        "ncols 2\nnrows 2\nxllcorner 103.80\nyllcorner 1.27\ncellsize 0.001\n1 2\n3 4\n",
    );
    let sc = scenario(&d, "terrain = \"small.asc\"");
    let err = fails(
        &[
            "risk-map",
            "--scenario",
            path_str(&sc),
            "--out",
            path_str(&d.join("o2")),
        ],
        2,
    );
    assert!(err.contains("small.asc"), "{err}");
}

#[test]
fn malformed_inputs_name_the_file() {
    let d = Dir::new("inputs-bad");
    let sc = scenario(&d, "");
    // Malformed GeoJSON.
    d.write(
        "zones.geojson",
        "{\"type\": \"FeatureCollection\", \"features\": [",
    );
    let err = fails(
        &[
            "risk-map",
            "--scenario",
            path_str(&sc),
            "--out",
            path_str(&d.join("o")),
        ],
        2,
    );
    assert!(err.contains("zones.geojson"), "{err}");
    // NaN coordinates are not JSON; a negative density is.
    d.write(
        "zones.geojson",
        &ZONES.replace(
            "\"population_density\": 20000",
            "\"population_density\": -5",
        ),
    );
    let err = fails(
        &[
            "risk-map",
            "--scenario",
            path_str(&sc),
            "--out",
            path_str(&d.join("o")),
        ],
        2,
    );
    assert!(
        err.contains("zones.geojson") && err.contains("population_density"),
        "{err}"
    );
    // Malformed PBF.
    let text = std::fs::read_to_string(&sc).unwrap().replace(
        &fixture("small.osm.pbf"),
        &d.join("bad.osm.pbf").display().to_string(),
    );
    d.write("bad.osm.pbf", "this is not a protobuf");
    let sc2 = d.write("bad.toml", &text);
    d.write("zones.geojson", ZONES);
    let err = fails(
        &[
            "risk-map",
            "--scenario",
            path_str(&sc2),
            "--out",
            path_str(&d.join("o")),
        ],
        2,
    );
    assert!(err.contains("bad.osm.pbf"), "{err}");
    assert!(!d.join("o").exists());
}

/// A GeoTIFF written with the `tiff` crate's encoder: `values` row-major from the north-west,
/// pixels `dlon` × `dlat` degrees from (`west`, `north`), GDAL_NODATA -9999, GeoKeys for
/// EPSG:4326 or (when `projected`) a projected CRS; `bands` 1 (f64) or 3 (RGB8).
struct Tif {
    ncols: u32,
    nrows: u32,
    west: f64,
    north: f64,
    dlon: f64,
    dlat: f64,
    values: Vec<f64>,
    projected: Option<u16>,
    bands: u8,
}

impl Tif {
    fn write(&self, path: &Path) {
        use tiff::encoder::{colortype, TiffEncoder};
        use tiff::tags::Tag;
        let mut buf = std::io::Cursor::new(Vec::new());
        let mut enc = TiffEncoder::new(&mut buf).unwrap();
        let geokeys: Vec<u16> = match self.projected {
            Some(p) => vec![1, 1, 0, 3, 1024, 0, 1, 1, 1025, 0, 1, 1, 3072, 0, 1, p],
            None => vec![1, 1, 0, 3, 1024, 0, 1, 2, 1025, 0, 1, 1, 2048, 0, 1, 4326],
        };
        let scale = [self.dlon, self.dlat, 0.0];
        let tie = [0.0, 0.0, 0.0, self.west, self.north, 0.0];
        macro_rules! image {
            ($ct:ty, $data:expr) => {{
                let mut img = enc.new_image::<$ct>(self.ncols, self.nrows).unwrap();
                let e = img.encoder();
                e.write_tag(Tag::ModelPixelScaleTag, &scale[..]).unwrap();
                e.write_tag(Tag::ModelTiepointTag, &tie[..]).unwrap();
                e.write_tag(Tag::GeoKeyDirectoryTag, &geokeys[..]).unwrap();
                e.write_tag(Tag::GdalNodata, "-9999").unwrap();
                img.write_data(&$data).unwrap();
            }};
        }
        if self.bands == 3 {
            let rgb: Vec<u8> = self.values.iter().flat_map(|&v| [v as u8; 3]).collect();
            image!(colortype::RGB8, rgb);
        } else {
            image!(colortype::Gray64Float, self.values.clone());
        }
        std::fs::write(path, buf.into_inner()).unwrap();
    }
}

/// Layer 0 of `risk_fatality.npy` (f64, C order (nz, ny, nx)).
fn fatality_layer0(out: &Path, columns: usize) -> Vec<f64> {
    let b = std::fs::read(out.join("risk_fatality.npy")).unwrap();
    let len = u16::from_le_bytes([b[8], b[9]]) as usize;
    b[10 + len..]
        .chunks_exact(8)
        .take(columns)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

/// A 600 m × 600 m grid of 100 m columns at lat 60.52, lon 26.93 (the latitude of the pyrosm
/// test town): no amenities (gravity factor 1), no traffic, so layer-0 fatality is proportional
/// to the population density of each column.
fn population_scenario(d: &Dir, files: &str) -> std::path::PathBuf {
    d.write(
        "empty.geojson",
        r#"{"type": "FeatureCollection", "features": []}"#,
    );
    d.write(
        "pop.toml",
        &format!(
            r#"name = "pop"
[grid]
origin = {{ lat = 60.52, lon = 26.93 }}
x_m = 600.0
y_m = 600.0
l_xy_m = 100.0
l_z_m = 30.0
[route]
from = {{ voxel = [0, 0, 2] }}
to = {{ voxel = [5, 5, 2] }}
[city]
source = "files"
[city.defaults]
population_density = 1000.0
traffic_density = 0.0
[city.files]
geojson = ["empty.geojson"]
{files}
"#
        ),
    )
}

/// Pixels of 0.0055° × 0.0027° (≈ 302 m × 301 m) from the grid's north-west corner at lat
/// 60.5254: grid columns i = 0..2 (centroids 50–250 m east) fall in pixel column 0, i = 3..5 in
/// pixel column 1; rows j = 3..5 in pixel row 0 (north), j = 0..2 in row 1. Every centroid is
/// ≥ 50 m from a pixel edge.
fn tif(ncols: u32, values: Vec<f64>) -> Tif {
    Tif {
        ncols,
        nrows: 2,
        west: 26.93,
        north: 60.5254,
        dlon: 0.0055,
        dlat: 0.0027,
        values,
        projected: None,
        bands: 1,
    }
}

/// Issue 12 point 7: `[city.files] population` replaces the district/default density per
/// column where the raster has data; NODATA, negative values and columns outside keep the
/// default; per-cell counts are divided by the cell's area on the WGS84 ellipsoid.
#[test]
fn population_raster_replaces_default_densities() {
    let d = Dir::new("inputs-pop");
    let ratios = |files: &str, out: &str| -> Vec<f64> {
        let sc = population_scenario(&d, files);
        let out = d.join(out);
        ok(&[
            "risk-map",
            "--scenario",
            path_str(&sc),
            "--out",
            path_str(&out),
        ]);
        let f = fatality_layer0(&out, 36);
        // Reference: a column at the default 1000 people/km² in every case below (i = 5, j = 0:
        // south-east pixel, NODATA-like or outside).
        f.iter().map(|v| v / f[5]).collect()
    };
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b;
    // North-west NODATA (the GDAL_NODATA tag), north-east 9000, south-west 4000, south-east -200
    // (a negative sentinel, as GHSL writes): per km².
    tif(2, vec![-9999.0, 9000.0, 4000.0, -200.0]).write(&d.join("pop.tif"));
    let r = ratios(
        "population = \"pop.tif\"\npopulation_unit = \"per_km2\"",
        "o1",
    );
    for j in 0..6 {
        for i in 0..6 {
            let want = match (i < 3, j < 3) {
                (true, false) => 1.0,  // NODATA: the default
                (false, false) => 9.0, // 9000 / 1000
                (true, true) => 4.0,   // 4000 / 1000
                (false, true) => 1.0,  // negative: the default
            };
            assert!(
                close(r[j * 6 + i], want),
                "column ({i}, {j}): {} vs {want}",
                r[j * 6 + i]
            );
        }
    }
    // Partial coverage: a raster of the western pixel column only; the east is outside.
    tif(1, vec![3000.0, 4000.0]).write(&d.join("west.tif"));
    let r = ratios(
        "population = \"west.tif\"\npopulation_unit = \"per_km2\"",
        "o2",
    );
    for j in 0..6 {
        for i in 0..6 {
            let want = if i >= 3 {
                1.0
            } else if j >= 3 {
                3.0
            } else {
                4.0
            };
            assert!(
                close(r[j * 6 + i], want),
                "column ({i}, {j}): {}",
                r[j * 6 + i]
            );
        }
    }
    // Per cell: 400 people in the south-west pixel (lat 60.5200–60.5227, 0.0055° wide). Its
    // area on the WGS84 ellipsoid, computed by hand (closed form of ∫ M N cos φ dφ dλ in
    // 40-digit arithmetic, mpmath): 90 870.355 17 m², so 4 401.875 61 people/km².
    tif(2, vec![-9999.0, -9999.0, 400.0, -9999.0]).write(&d.join("count.tif"));
    let r = ratios(
        "population = \"count.tif\"\npopulation_unit = \"per_cell\"",
        "o3",
    );
    let want = 4_401.875_608_782_903 / 1000.0;
    for j in 0..3 {
        for i in 0..3 {
            assert!(
                (r[j * 6 + i] - want).abs() <= 1e-9 * want,
                "({i}, {j}): {} vs {want}",
                r[j * 6 + i]
            );
        }
    }
    assert!(close(r[3 * 6], 1.0));
}

#[test]
fn population_raster_errors_are_one_line() {
    let d = Dir::new("inputs-pop-bad");
    let run = |files: &str, out: &str| -> String {
        let sc = population_scenario(&d, files);
        let out = d.join(out);
        let err = fails(
            &[
                "risk-map",
                "--scenario",
                path_str(&sc),
                "--out",
                path_str(&out),
            ],
            2,
        );
        assert!(!out.exists(), "{err}");
        err
    };
    // Three bands.
    Tif {
        bands: 3,
        ..tif(2, vec![1.0, 2.0, 3.0, 4.0])
    }
    .write(&d.join("rgb.tif"));
    let err = run(
        "population = \"rgb.tif\"\npopulation_unit = \"per_km2\"",
        "o1",
    );
    assert!(
        err.contains("rgb.tif: tag SamplesPerPixel (277) is 3: a single-band raster is required"),
        "{err}"
    );
    // Projected (UTM 35N) instead of lon/lat.
    Tif {
        projected: Some(32635),
        ..tif(2, vec![1.0; 4])
    }
    .write(&d.join("utm.tif"));
    let err = run(
        "population = \"utm.tif\"\npopulation_unit = \"per_km2\"",
        "o2",
    );
    assert!(err.contains("utm.tif: tag GeoKeyDirectoryTag (34735): projected CRS EPSG:32635; the raster must be in lon/lat (EPSG:4326)"), "{err}");
    // No unit, a missing file, a raster elsewhere on Earth.
    let err = run("population = \"pop.tif\"", "o3");
    assert!(
        err.contains("city.files.population needs population_unit"),
        "{err}"
    );
    let err = run(
        "population = \"nope.tif\"\npopulation_unit = \"per_cell\"",
        "o4",
    );
    assert!(err.contains("nope.tif: cannot read: No such file"), "{err}");
    Tif {
        west: 10.0,
        north: 50.0,
        ..tif(2, vec![1.0; 4])
    }
    .write(&d.join("far.tif"));
    let err = run(
        "population = \"far.tif\"\npopulation_unit = \"per_km2\"",
        "o5",
    );
    assert!(
        err.contains("far.tif: raster (lon 10.000000..10.011000")
            && err.contains("covers no column"),
        "{err}"
    );
}
