//! Test helpers: a unique temporary folder per test and a command runner for the binary.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

static NEXT: AtomicUsize = AtomicUsize::new(0);

/// A fresh, empty folder under the target dir, removed when dropped.
pub struct Dir {
    pub path: PathBuf,
}

impl Dir {
    pub fn new(name: &str) -> Dir {
        let n = NEXT.fetch_add(1, Ordering::SeqCst);
        let root = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
            .join(format!("it-{}-{name}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        std::fs::create_dir_all(&root).unwrap();
        Dir { path: root }
    }

    pub fn join(&self, p: &str) -> PathBuf {
        self.path.join(p)
    }

    pub fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.path);
    }
}

/// Run the binary with arguments.
pub fn riskroute(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_riskroute"))
        .args(args)
        .output()
        .expect("run riskroute")
}

/// Run and expect success; returns stdout.
pub fn ok(args: &[&str]) -> String {
    let out = riskroute(args);
    assert!(
        out.status.success(),
        "riskroute {args:?} failed ({:?}):\nstdout:\n{}\nstderr:\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Run and expect failure with `code`; returns the stderr, which must be a single line.
pub fn fails(args: &[&str], code: i32) -> String {
    let out = riskroute(args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(
        out.status.code(),
        Some(code),
        "riskroute {args:?}: wrong exit code; stderr:\n{stderr}"
    );
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "expected a one-line error, got:\n{stderr}");
    stderr
}

/// The embedded default scenario text, for variations.
pub fn default_scenario() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("missions/paper-6km.toml"))
        .unwrap()
}

pub fn path_str(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A test fixture under tests/data.
pub fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// The GeoJSON of [`files_city_scenario`]: a full-height no-fly zone, a district and a school.
pub const ZONES: &str = r#"{"type": "FeatureCollection", "features": [
 {"type": "Feature", "properties": {"riskroute:no_fly": true, "name": "airbase"},
  "geometry": {"type": "Polygon", "coordinates": [[[103.82, 1.29], [103.83, 1.29], [103.83, 1.30], [103.82, 1.30], [103.82, 1.29]]]}},
 {"type": "Feature", "properties": {"population_density": 20000, "traffic_density": 5000, "sheltering": 0.7, "name": "core"},
  "geometry": {"type": "Polygon", "coordinates": [[[103.80, 1.27], [103.83, 1.27], [103.83, 1.30], [103.80, 1.30], [103.80, 1.27]]]}},
 {"type": "Feature", "properties": {"amenity": "school"}, "geometry": {"type": "Point", "coordinates": [103.81, 1.28]}}
]}"#;

/// A file-based city scenario in `d` (`city.toml`): the OSM fixture `small.osm.pbf` plus
/// [`ZONES`], 6 km × 6 km at 100 m × 30 m cells; `extra_files` is added to `[city.files]`.
pub fn files_city_scenario(d: &Dir, extra_files: &str) -> PathBuf {
    d.write("zones.geojson", ZONES);
    let text = format!(
        r#"name = "files-city"
[grid]
origin = {{ lat = 1.27, lon = 103.80, alt_m = 5.0 }}
x_m = 6000.0
y_m = 6000.0
l_xy_m = 100.0
l_z_m = 30.0
ceiling_m = 120.0
[route]
from = {{ voxel = [0, 0, 0] }}
to = {{ lat = 1.32, lon = 103.85, layer = 2 }}
[city]
source = "files"
[city.defaults]
population_density = 8000.0
traffic_density = 7000.0
sheltering = 0.5
[city.files]
osm_pbf = "{pbf}"
geojson = ["zones.geojson"]
{extra_files}
"#,
        pbf = fixture("small.osm.pbf").display()
    );
    d.write("city.toml", &text)
}

/// A 0.1° × 0.1° ESRI ASCII grid over the [`files_city_scenario`] box (from 103.79, 1.26), rising
/// from 5 m (west) to 65 m (east).
pub fn rising_dem_asc() -> String {
    let mut asc = String::from(
        "ncols 11\nnrows 11\nxllcorner 103.79\nyllcorner 1.26\ncellsize 0.01\nNODATA_value -9999\n",
    );
    for _ in 0..11 {
        let row: Vec<String> = (0..11).map(|c| format!("{}", 5 + 6 * c)).collect();
        asc.push_str(&row.join(" "));
        asc.push('\n');
    }
    asc
}

/// The data files of a `risk-map --out` folder (arrays, sidecar, city), without the pictures.
pub const MAP_DATA_FILES: [&str; 8] = [
    "risk.npy",
    "risk_fatality.npy",
    "risk_property.npy",
    "risk_noise.npy",
    "obstacles.npy",
    "risk.json",
    "city.geojson",
    "city_local.json",
];

/// Each of `files` is byte for byte the same in folders `a` and `b`.
pub fn assert_same_bytes(a: &Path, b: &Path, files: &[&str]) {
    for f in files {
        assert!(
            std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(),
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}
