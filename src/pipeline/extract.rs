//! A scenario for a route over an `.osm.pbf` extract, without writing one by hand
//! (`plan --osm-pbf`, `riskroute scenario`): the grid [`choose_grid`] picked, the two points as
//! the route, the extract as the city and documented values for what OSM does not hold.
//!
//! The scenario is produced as TOML text, commented, and `plan --osm-pbf` plans on that very
//! text parsed back ([`crate::scenario::Scenario::parse`]): what `riskroute scenario` writes
//! is the same choice, by construction, and editing it is the way to change anything else.

use super::area::{AreaError, GridChoice};
use crate::city::osm_bounds::ExtractBounds;
use crate::scenario::DEFAULT_BUILDING_HEIGHT_M;
use std::fmt::Write as _;

/// The city values an OSM extract does not hold, used outside every district (an extract has
/// none): `[city.defaults]` and `[city.files] default_building_height_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CityValues {
    /// Population density, people per km².
    pub population_density_per_km2: f64,
    /// Road traffic density, vehicles per km².
    pub traffic_density_per_km2: f64,
    /// Sheltering factor S_c in (0, 1].
    pub sheltering: f64,
    /// Height of buildings without a height tag, metres.
    pub default_building_height_m: f64,
}

/// Population density when none is given, people per km²: a town centre's order of magnitude
/// (issue 12's Finnish-town case). A placeholder to replace with the city's own figure.
pub const DEFAULT_POPULATION_DENSITY_PER_KM2: f64 = 3000.0;
/// Traffic density when none is given, vehicles per km² (issue 12's case).
pub const DEFAULT_TRAFFIC_DENSITY_PER_KM2: f64 = 2000.0;
/// Sheltering factor when none is given (the scenario default, `[city.defaults] sheltering`).
pub const DEFAULT_SHELTERING: f64 = 0.5;

impl Default for CityValues {
    fn default() -> Self {
        CityValues {
            population_density_per_km2: DEFAULT_POPULATION_DENSITY_PER_KM2,
            traffic_density_per_km2: DEFAULT_TRAFFIC_DENSITY_PER_KM2,
            sheltering: DEFAULT_SHELTERING,
            default_building_height_m: DEFAULT_BUILDING_HEIGHT_M,
        }
    }
}

impl CityValues {
    /// Refuse a value the scenario would refuse, naming the quantity (the scenario's ranges,
    /// missions/README.md `[city.defaults]`, `[city.files]`).
    pub fn check(&self) -> Result<(), AreaError> {
        let value = |what, value: f64, ok: bool, range| {
            if value.is_finite() && ok {
                Ok(())
            } else {
                Err(AreaError::Value { what, value, range })
            }
        };
        let (p, t, s, h) = (
            self.population_density_per_km2,
            self.traffic_density_per_km2,
            self.sheltering,
            self.default_building_height_m,
        );
        value(
            "population density",
            p,
            (0.0..=1e6).contains(&p),
            "in [0, 1000000] people per km²",
        )?;
        value(
            "traffic density",
            t,
            (0.0..=1e6).contains(&t),
            "in [0, 1000000] vehicles per km²",
        )?;
        value("sheltering", s, s > 0.0 && s <= 1.0, "in (0, 1]")?;
        value(
            "default building height",
            h,
            h > 0.0 && h <= 1000.0,
            "in (0, 1000] metres",
        )
    }
}

/// An endpoint of the route, as the scenario writes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoutePoint {
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Layer index k.
    pub layer: i64,
}

/// Everything the scenario is written from.
#[derive(Debug, Clone, Copy)]
pub struct ExtractScenario<'a> {
    /// Scenario name (base name of the mission files).
    pub name: &'a str,
    /// The extract's path as the scenario should name it (absolute, or relative to the folder
    /// the scenario is read from).
    pub osm_pbf: &'a str,
    /// Where the extract has data, and where that came from.
    pub bounds: &'a ExtractBounds,
    /// The grid chosen.
    pub choice: &'a GridChoice,
    /// Start.
    pub from: RoutePoint,
    /// Goal.
    pub to: RoutePoint,
    /// The city values.
    pub city: CityValues,
    /// `[limits] memory_budget_mib` (None: the machine's default, not written).
    pub memory_budget_mib: Option<u64>,
}

impl GridChoice {
    /// One paragraph on the grid chosen: shape, corner, margin, and the sides cut back to the
    /// extract's data.
    pub fn describe(&self) -> String {
        let g = self.grid;
        let mut s = format!(
            "{} × {} × {} voxels of {} m × {} m × {} m ({} m east × {} m north, ceiling {} m), south-west corner {:.7},{:.7}; margin {:.0} m around the {:.0} m between the two points",
            g.nx, g.ny, g.nz, g.l_xy_m, g.l_xy_m, g.l_z_m, self.x_m, self.y_m, self.ceiling_m,
            self.origin.lat_deg, self.origin.lon_deg, self.margin_m, self.od_distance_m
        );
        let cut = self.clipped.names();
        if !cut.is_empty() {
            let _ = write!(
                s,
                "; cut back to the extract's data on the {} side{}",
                cut.join(", "),
                if cut.len() > 1 { "s" } else { "" }
            );
        }
        s
    }
}

/// A TOML string literal (quotes and escapes as TOML needs them).
fn toml_str(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// A TOML float that reads back as the same `f64` (Rust's shortest round-trip form, always
/// with a decimal point or an exponent).
fn toml_f64(v: f64) -> String {
    format!("{v:?}")
}

/// The scenario as TOML text, with comments saying where each choice came from.
pub fn scenario_toml(x: &ExtractScenario) -> String {
    let c = x.choice;
    let point = |p: RoutePoint| {
        format!(
            "{{ lat = {}, lon = {}, layer = {} }}",
            toml_f64(p.lat_deg),
            toml_f64(p.lon_deg),
            p.layer
        )
    };
    let mut t = String::new();
    let w = &mut t;
    let _ = writeln!(
        w,
        "# A route over an OpenStreetMap extract, written by `riskroute scenario --osm-pbf`.\n\
         # Plan on it with `riskroute plan --scenario FILE --out DIR`; missions/README.md lists\n\
         # every key.\n# The extract's data: {} ({}).",
        x.bounds.bounds,
        x.bounds.source.describe()
    );
    let _ = writeln!(w, "name = {}", toml_str(x.name));
    let description = format!(
        "{},{} to {},{} over {}",
        x.from.lat_deg, x.from.lon_deg, x.to.lat_deg, x.to.lon_deg, x.osm_pbf
    );
    let _ = writeln!(w, "description = {}\n", toml_str(&description));
    let _ = writeln!(w, "# {}.", c.describe());
    let _ = writeln!(
        w,
        "[grid]\norigin = {{ lat = {}, lon = {}, alt_m = 0.0 }}\nx_m = {}\ny_m = {}\nl_xy_m = {}\nl_z_m = {}\nceiling_m = {}\n",
        toml_f64(c.origin.lat_deg),
        toml_f64(c.origin.lon_deg),
        toml_f64(c.x_m),
        toml_f64(c.y_m),
        toml_f64(c.grid.l_xy_m),
        toml_f64(c.grid.l_z_m),
        toml_f64(c.ceiling_m)
    );
    let _ = writeln!(
        w,
        "[route]\nfrom = {}\nto = {}\n",
        point(x.from),
        point(x.to)
    );
    let v = x.city;
    let _ = writeln!(
        w,
        "[city]\nsource = \"files\"\n\n[city.files]\nosm_pbf = {}\n# Height of buildings with no height, building:height or building:levels tag, metres.\ndefault_building_height_m = {}\n",
        toml_str(x.osm_pbf),
        toml_f64(v.default_building_height_m)
    );
    let _ = writeln!(
        w,
        "# Used everywhere (an extract has no districts): people per km², vehicles per km² on\n\
         # roads, sheltering factor in (0, 1]. Replace them with the city's own figures.\n\
         [city.defaults]\npopulation_density = {}\ntraffic_density = {}\nsheltering = {}",
        toml_f64(v.population_density_per_km2),
        toml_f64(v.traffic_density_per_km2),
        toml_f64(v.sheltering)
    );
    if let Some(m) = x.memory_budget_mib {
        let _ = writeln!(w, "\n[limits]\nmemory_budget_mib = {m}");
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::city::osm_bounds::BoundsSource;
    use crate::pipeline::area::choose_grid;
    use crate::pipeline::area::tests::{req, FIXTURE};
    use crate::scenario::{CitySource, Scenario};

    /// The text parses back into the scenario it describes: the grid chosen, the route's two
    /// columns containing the points, the extract and the city values.
    #[test]
    fn the_scenario_text_is_the_choice() {
        let from = (60.5225, 26.9351);
        let to = (60.5371, 26.9633);
        let choice = choose_grid(&req(from, to), &FIXTURE).unwrap();
        let bounds = ExtractBounds {
            bounds: FIXTURE,
            source: BoundsSource::Header,
        };
        let city = CityValues {
            population_density_per_km2: 1234.5,
            ..CityValues::default()
        };
        let text = scenario_toml(&ExtractScenario {
            name: "a \"quoted\" town",
            osm_pbf: "/data/x y.osm.pbf",
            bounds: &bounds,
            choice: &choice,
            from: RoutePoint {
                lat_deg: from.0,
                lon_deg: from.1,
                layer: 0,
            },
            to: RoutePoint {
                lat_deg: to.0,
                lon_deg: to.1,
                layer: 2,
            },
            city,
            memory_budget_mib: Some(777),
        });
        let s = Scenario::parse(&text, "generated").unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(s.name, "a \"quoted\" town");
        assert_eq!(s.origin, choice.origin);
        assert_eq!(s.grid, choice.grid);
        assert_eq!(s.memory_budget_mib, 777);
        assert_eq!(s.defaults.population_density_per_km2, 1234.5);
        assert_eq!(s.defaults.traffic_density_per_km2, 2000.0);
        let CitySource::Files(f) = &s.city else {
            panic!()
        };
        assert_eq!(f.osm_pbf.as_deref(), Some("/data/x y.osm.pbf"));
        assert_eq!(f.default_building_height_m, 10.0);
        let air = crate::airspace::Airspace {
            grid: s.grid,
            frame: crate::geo::GeoFrame::new(s.origin),
            ceiling_m: s.ceiling_m,
            terrain: None,
        };
        let (start, goal) = s.route();
        let (i, j) = air.column_of(from.0, from.1).unwrap();
        assert_eq!((start.i, start.j, start.k), (i, j, 0));
        let (i, j) = air.column_of(to.0, to.1).unwrap();
        assert_eq!((goal.i, goal.j, goal.k), (i, j, 2));
        assert!(text.contains("# 2"), "the grid's description: {text}");
        assert!(
            text.contains("cut back to the extract's data on the north, east, south, west sides")
        );
    }

    #[test]
    fn city_values_out_of_range_are_refused() {
        let ok = CityValues::default();
        assert!(ok.check().is_ok());
        for (v, want) in [
            (
                CityValues {
                    population_density_per_km2: -1.0,
                    ..ok
                },
                "population density -1: must be in [0, 1000000] people per km²",
            ),
            (
                CityValues {
                    traffic_density_per_km2: f64::NAN,
                    ..ok
                },
                "traffic density NaN: must be in [0, 1000000] vehicles per km²",
            ),
            (
                CityValues {
                    sheltering: 0.0,
                    ..ok
                },
                "sheltering 0: must be in (0, 1]",
            ),
            (
                CityValues {
                    default_building_height_m: 2000.0,
                    ..ok
                },
                "default building height 2000: must be in (0, 1000] metres",
            ),
        ] {
            assert_eq!(v.check().unwrap_err().to_string(), want);
        }
    }
}
