//! Mission files (SPEC §8): QGroundControl `.plan`, `QGC WPL 110` `.waypoints`, GeoJSON.
//!
//! The `to_*` writers are pure functions of a [`Mission`] returning the file text; they do not
//! check anything, so tests can write broken files on purpose. Programs go through [`render`],
//! which runs [`check_mission`] first and refuses a mission with any violation; the CLI writes the
//! files atomically (`fsio::OutputSet`). No file I/O here.

pub mod geojson_path;
pub mod mission_json;
pub mod path_json;
pub mod plan_file;
pub mod wpl;

use crate::geo::LatLonAlt;
use crate::mission::check::{check_mission, CheckContext, Violations};
use crate::mission::Mission;

/// The three mission files, rendered.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    /// QGroundControl `.plan` JSON.
    pub plan: String,
    /// `QGC WPL 110` text.
    pub waypoints: String,
    /// GeoJSON FeatureCollection.
    pub geojson: String,
}

/// Check the mission ([`check_mission`], with `ctx` when known) and render every file; nothing
/// is rendered for a mission with a violation.
pub fn render(
    m: &Mission,
    ctx: Option<&CheckContext>,
    path_amsl: Option<&[LatLonAlt]>,
) -> Result<Rendered, Violations> {
    check_mission(m, ctx).map_err(Violations)?;
    Ok(Rendered {
        plan: plan_file::to_plan_json(m),
        waypoints: wpl::to_waypoints(m),
        geojson: geojson_path::to_geojson(m, path_amsl),
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::airspace::Airspace;
    use crate::city::NoFlyZone;
    use crate::geo::GeoFrame;
    use crate::grid::{GridSpec, Voxel};
    use crate::mission::build::{build_mission, MissionOptions};
    use crate::risk::map::RiskMap;
    use serde_json::Value;

    /// A small synthetic airspace: 8 × 6 columns of 100 m, 4 layers of 30 m, origin Singapore at
    /// 10 m AMSL, a full-height no-fly zone over column i = 3, j = 1..=4, and a hand-made legal
    /// path around it from (0, 2) to (7, 2) (safe moves: no diagonal passes the zone's corners).
    pub(crate) fn sample_setup() -> (Airspace, RiskMap, Vec<NoFlyZone>, Vec<Voxel>) {
        let grid = GridSpec::from_extent(800.0, 600.0, 100.0, 30.0, 120.0, 64).unwrap();
        let air = Airspace {
            grid,
            frame: GeoFrame::new(LatLonAlt {
                lat_deg: 1.27,
                lon_deg: 103.8,
                alt_m: 10.0,
            }),
            ceiling_m: 120.0,
            terrain: None,
        };
        let zone = NoFlyZone {
            name: "zone".into(),
            area: geo::Polygon::new(
                geo::LineString::from(vec![
                    (310.0, 110.0),
                    (390.0, 110.0),
                    (390.0, 490.0),
                    (310.0, 490.0),
                    (310.0, 110.0),
                ]),
                vec![],
            ),
            floor_m: None,
            ceiling_m: None,
        };
        let costs: Vec<f64> = (0..grid.len())
            .map(|idx| {
                let v = grid.voxel(idx);
                if v.i == 3 && (1..=4).contains(&v.j) {
                    f64::INFINITY
                } else {
                    0.05 + 0.01 * ((v.i * 7 + v.j * 3 + v.k * 5) % 11) as f64
                }
            })
            .collect();
        let map = RiskMap::from_raw_costs(grid, costs);
        let path = [
            (0, 2, 1),
            (1, 3, 2),
            (2, 4, 3),
            (2, 5, 3),
            (3, 5, 3),
            (4, 5, 3),
            (5, 4, 2),
            (6, 3, 1),
            (7, 2, 1),
        ]
        .iter()
        .map(|&(i, j, k)| Voxel::new(i, j, k))
        .collect();
        (air, map, vec![zone], path)
    }

    pub(crate) fn sample_options() -> MissionOptions {
        // Collinear waypoints, so the sample keeps its six waypoints (9 items).
        MissionOptions {
            simplify: crate::waypoints::Simplify::Collinear,
            ..MissionOptions::default()
        }
    }

    pub(crate) fn sample_mission() -> Mission {
        let (air, map, zones, path) = sample_setup();
        build_mission(&air, &map, &zones, &path, &sample_options())
            .unwrap()
            .0
    }

    fn data(name: &str) -> std::path::PathBuf {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data")
            .join(name)
    }

    /// JSON equality with a 1e-9 relative tolerance on numbers (libm may differ in the last ulp
    /// between platforms).
    fn json_close(a: &Value, b: &Value, path: &str) -> Result<(), String> {
        match (a, b) {
            (Value::Number(x), Value::Number(y)) => {
                let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
                if (x - y).abs() <= 1e-9 * x.abs().max(1.0) {
                    Ok(())
                } else {
                    Err(format!("{path}: {x} vs {y}"))
                }
            }
            (Value::Array(x), Value::Array(y)) if x.len() == y.len() => x
                .iter()
                .zip(y)
                .enumerate()
                .try_for_each(|(n, (p, q))| json_close(p, q, &format!("{path}[{n}]"))),
            (Value::Object(x), Value::Object(y)) if x.keys().eq(y.keys()) => x
                .iter()
                .try_for_each(|(k, p)| json_close(p, &y[k], &format!("{path}.{k}"))),
            _ if a == b => Ok(()),
            _ => Err(format!("{path}: {a} vs {b}")),
        }
    }

    /// Golden files for the Python checker and for QGC-schema regressions. Regenerate with
    /// `RISKROUTE_BLESS=1 cargo test golden`.
    #[test]
    fn golden_plan_and_waypoints() {
        let r = render(&sample_mission(), None, None).unwrap();
        let (pp, wp) = (data("good.plan"), data("good.waypoints"));
        if std::env::var("RISKROUTE_BLESS").as_deref() == Ok("1") {
            std::fs::write(&pp, &r.plan).unwrap();
            std::fs::write(&wp, &r.waypoints).unwrap();
            return;
        }
        let gp = std::fs::read_to_string(&pp)
            .expect("tests/data/good.plan missing: run with RISKROUTE_BLESS=1");
        if gp != r.plan {
            let (a, b): (Value, Value) = (
                serde_json::from_str(&gp).unwrap(),
                serde_json::from_str(&r.plan).unwrap(),
            );
            json_close(&a, &b, "").unwrap_or_else(|e| panic!("good.plan differs from the writer's output ({e}); bless with RISKROUTE_BLESS=1 if intended"));
        }
        let gw = std::fs::read_to_string(&wp).unwrap();
        if gw != r.waypoints {
            let (h0, a) = wpl::read_waypoints(&gw).unwrap();
            let (h1, b) = wpl::read_waypoints(&r.waypoints).unwrap();
            assert!(
                (h0.lat_deg - h1.lat_deg).abs() < 1e-9 && a.len() == b.len(),
                "good.waypoints differs; bless with RISKROUTE_BLESS=1 if intended"
            );
            for (x, y) in a.iter().zip(&b) {
                assert!(
                    (x.command, x.frame) == (y.command, y.frame)
                        && (x.lat_deg - y.lat_deg).abs() < 1e-9
                        && (x.alt_m - y.alt_m).abs() < 1e-6
                );
            }
        }
        // The golden plan reads back to the same mission.
        assert!(
            plan_file::read_plan(&gp)
                .unwrap()
                .same_as(&sample_mission())
                || gp != r.plan
        );
    }

    #[test]
    fn render_refuses_a_bad_mission() {
        let mut m = sample_mission();
        m.items[3].alt_m = 131.0;
        let e = render(&m, None, None).unwrap_err();
        assert_eq!(e.to_string(), "item 4 (NAV_WAYPOINT): altitude 131.0 m above home exceeds the 120 m ceiling by 11.0 m");
    }
}
