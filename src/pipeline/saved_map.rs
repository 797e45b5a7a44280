//! A saved risk map (`risk-map --out DIR`) read back for planning (`plan --map DIR`), checked
//! file against file so that a plan on it is the plan of the run that built it.
//!
//! What the folder gives back, and from where:
//! - the arrays: `risk_fatality.npy`, `risk_property.npy`, `risk_noise.npy` (the categories),
//!   `risk.npy` (the total, whose +inf voxels are the obstacles) and `obstacles.npy`;
//! - the city, bit for bit in local metres: `city_local.json` ([`crate::city::local_json`]);
//!   `city.geojson` (the same city in WGS84, which does not convert back exactly) must be what
//!   that city writes;
//! - the terrain, when the map was built with one: `terrain.npy`, shape (3, ny, nx);
//! - the population raster, when the map was built with one: `population.npy`, shape
//!   (1, ny, nx), people/km², NaN where the raster has no data (its presence is its digest in
//!   `risk.json`: nothing else there records it);
//! - the scenario: `risk.json` (name, description, origin, grid, ceiling, every model parameter
//!   with the weights, densities outside the districts, the height of untagged buildings and the
//!   default route). A `risk.json` without a route gives a map without one: every flight then
//!   names both endpoints ([`PipelineError::NoDefaultRoute`]).
//!
//! Checks, each refusal naming the file and the reason ([`SavedMapError`]): every data file has
//! the SHA-256 `risk.json` records for it; every array has the shape `risk.json` records; the
//! total is what the categories, obstacles and weights give, bit for bit; `obstacles.npy` is
//! `risk.npy`'s +inf voxels; `city.geojson` is the city's; and `risk.json` is, field for field,
//! what the map, its city and its scenario write (all but `riskroute_version`, so a map written
//! by another version of riskroute is read if it is otherwise the same).

use super::context::{Geography, MapContext, Route};
use super::PipelineError;
use crate::city::geojson_out::city_to_geojson;
use crate::city::local_json::{city_from_local_json, population_from_array, terrain_from_array};
use crate::grid::{GridError, GridSpec, Voxel};
use crate::npy::{encode_u8, read_cost_grid, NpyError};
use crate::risk::sidecar::{RiskSidecar, SidecarEndpoint};
use crate::risk::RiskMap;
use crate::scenario::{CityFiles, CitySource, RawEndpoint, Scenario};
use sha2::{Digest, Sha256};
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;
use thiserror::Error;

/// The total cost.
pub const TOTAL_FILE: &str = "risk.npy";
/// The fatality category.
pub const FATALITY_FILE: &str = "risk_fatality.npy";
/// The property-damage category.
pub const PROPERTY_FILE: &str = "risk_property.npy";
/// The noise category.
pub const NOISE_FILE: &str = "risk_noise.npy";
/// The obstacle mask.
pub const OBSTACLES_FILE: &str = "obstacles.npy";
/// The population raster (when the map was built with one).
pub const POPULATION_FILE: &str = "population.npy";
/// The terrain (when the map has one).
pub const TERRAIN_FILE: &str = "terrain.npy";
/// The city in local metres.
pub const CITY_LOCAL_FILE: &str = "city_local.json";
/// The sidecar.
pub const SIDECAR_FILE: &str = "risk.json";
/// The city in WGS84.
pub const CITY_GEOJSON_FILE: &str = "city.geojson";

/// Largest `risk.json` read (a real one is a few kB).
const SIDECAR_MAX_BYTES: u64 = 1 << 20;

/// Why a saved map folder was refused. Each message starts with the file concerned.
#[derive(Debug, Error)]
pub enum SavedMapError {
    /// A file cannot be read (missing, or an I/O error).
    #[error("{file}: cannot read (is it a `risk-map --out` folder?)")]
    Read {
        /// The file.
        file: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// `risk.json` is not a sidecar riskroute can read.
    #[error("{file}: not a risk.json riskroute wrote")]
    Sidecar {
        /// The file.
        file: String,
        /// Why.
        #[source]
        source: serde_json::Error,
    },
    /// `risk.json` records no digests (written before riskroute recorded them).
    #[error("{file} records no SHA-256 of the map's files (written by an older riskroute): write the map again with risk-map --out")]
    NoDigests {
        /// The sidecar.
        file: String,
    },
    /// The digests do not name exactly the map's data files.
    #[error("{file}: sha256 names {listed}, but a map {terrain} has the data files {expected}")]
    DigestList {
        /// The sidecar.
        file: String,
        /// The names it lists.
        listed: String,
        /// The names expected.
        expected: String,
        /// "with terrain" or "without terrain" (`city.terrain`).
        terrain: &'static str,
    },
    /// A file's digest is not the recorded one.
    #[error("{file}: SHA-256 {actual} differs from the {recorded} that risk.json records: the file changed after the map was written")]
    Digest {
        /// The file.
        file: String,
        /// Its digest.
        actual: String,
        /// The recorded digest.
        recorded: String,
    },
    /// The grid `risk.json` records is not a grid.
    #[error("{file}: grid {nx}×{ny}×{nz} of {l_xy_m} m × {l_z_m} m: every count must be ≥ 1 and every size a positive number of metres")]
    Grid {
        /// The sidecar.
        file: String,
        /// Cells east.
        nx: usize,
        /// Cells north.
        ny: usize,
        /// Layers.
        nz: usize,
        /// Cell size.
        l_xy_m: f64,
        /// Layer thickness.
        l_z_m: f64,
    },
    /// The grid is over the memory budget.
    #[error("{file}")]
    Budget {
        /// The sidecar.
        file: String,
        /// The budget error.
        #[source]
        source: GridError,
    },
    /// An array cannot be decoded.
    #[error("{file}")]
    Npy {
        /// The file.
        file: String,
        /// Why.
        #[source]
        source: Box<NpyError>,
    },
    /// An array's shape is not the recorded one.
    #[error("{file}: shape ({}, {}, {}) differs from the ({}, {}, {}) that risk.json records", got[0], got[1], got[2], expected[0], expected[1], expected[2])]
    Shape {
        /// The file.
        file: String,
        /// Its shape.
        got: [usize; 3],
        /// The recorded shape.
        expected: [usize; 3],
    },
    /// The total is not what the categories, obstacles and weights give.
    #[error("{file}: voxel {voxel} holds {stored}, but the categories, obstacles and risk.json's weights give {derived}")]
    Total {
        /// `risk.npy`.
        file: String,
        /// The first such voxel.
        voxel: Voxel,
        /// Its value in the file.
        stored: f64,
        /// The value derived.
        derived: f64,
    },
    /// The obstacle mask is not `risk.npy`'s +inf voxels.
    #[error("{file} differs from the obstacles of risk.npy (its +inf voxels)")]
    Obstacles {
        /// `obstacles.npy`.
        file: String,
    },
    /// `city_local.json` is not a city riskroute wrote.
    #[error("{file}: not a city riskroute wrote")]
    City {
        /// The file.
        file: String,
        /// Why.
        #[source]
        source: serde_json::Error,
    },
    /// `city.geojson` is not what the city writes.
    #[error("{file} differs from the city of city_local.json at line {line}: the city changed after the map was written")]
    CityGeojson {
        /// `city.geojson`.
        file: String,
        /// First line (1-based) that differs.
        line: usize,
    },
    /// A field of `risk.json` disagrees with what the map's files give.
    #[error(
        "{file}: {field} is {recorded}, but the map's arrays, city and scenario give {derived}"
    )]
    Field {
        /// The sidecar.
        file: String,
        /// The field's path (`city.buildings`).
        field: String,
        /// Its value in the file (JSON).
        recorded: String,
        /// The value derived (JSON).
        derived: String,
    },
    /// The recorded route is not a route on the grid.
    #[error("{file}: {reason}")]
    Route {
        /// The sidecar.
        file: String,
        /// Why (names the key, `route.from` or `route.to`).
        reason: String,
    },
}

/// Lower-case hex SHA-256 of `bytes`, as `sha256sum` prints it, computed directly: the tests'
/// reference for the digests the files stream ([`super::Contents::sha256_hex`]).
#[cfg(test)]
pub(super) fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

pub(super) fn hex(d: &[u8]) -> String {
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// A reader or writer that hashes what passes through it.
pub(super) struct Hashing<R> {
    pub(super) inner: R,
    pub(super) hash: Sha256,
}

impl<W: std::io::Write> std::io::Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hash.update(&buf[..n]);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl<R: Read> Read for Hashing<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.hash.update(&buf[..n]);
        Ok(n)
    }
}

/// The folder being read: its path (for messages) and the digests `risk.json` records.
struct Folder<'a> {
    dir: &'a Path,
    sidecar: &'a RiskSidecar,
}

impl Folder<'_> {
    fn name(&self, file: &str) -> String {
        self.dir.join(file).display().to_string()
    }

    fn open(&self, file: &str) -> Result<Hashing<BufReader<File>>, SavedMapError> {
        let f = File::open(self.dir.join(file)).map_err(|source| SavedMapError::Read {
            file: self.name(file),
            source,
        })?;
        Ok(Hashing {
            inner: BufReader::with_capacity(1 << 20, f),
            hash: Sha256::new(),
        })
    }

    /// Read the rest of `r` into the hash and check the digest of `file`.
    fn finish(&self, file: &str, mut r: Hashing<BufReader<File>>) -> Result<(), SavedMapError> {
        std::io::copy(&mut r, &mut std::io::sink()).map_err(|source| SavedMapError::Read {
            file: self.name(file),
            source,
        })?;
        let actual = hex(&r.hash.finalize());
        let recorded = &self.sidecar.sha256[file];
        if &actual != recorded {
            return Err(SavedMapError::Digest {
                file: self.name(file),
                actual,
                recorded: recorded.clone(),
            });
        }
        Ok(())
    }

    /// The whole of `file` as bytes, digest checked.
    fn bytes(&self, file: &str) -> Result<Vec<u8>, SavedMapError> {
        let mut r = self.open(file)?;
        let mut bytes = Vec::new();
        r.read_to_end(&mut bytes)
            .map_err(|source| SavedMapError::Read {
                file: self.name(file),
                source,
            })?;
        self.finish(file, r)?;
        Ok(bytes)
    }

    /// A file `risk.json` records no digest for (it is checked by re-deriving it).
    fn bytes_unrecorded(&self, file: &str) -> Result<Vec<u8>, SavedMapError> {
        std::fs::read(self.dir.join(file)).map_err(|source| SavedMapError::Read {
            file: self.name(file),
            source,
        })
    }

    /// A float array of shape `shape`, digest checked (a digest that differs is reported
    /// before a file that does not decode: it says why).
    fn array(
        &self,
        file: &str,
        shape: [usize; 3],
        budget_mib: u64,
    ) -> Result<Vec<f64>, SavedMapError> {
        let mut r = self.open(file)?;
        let decoded = read_cost_grid(&mut r, budget_mib);
        self.finish(file, r)?;
        let (got, values) = decoded.map_err(|e| SavedMapError::Npy {
            file: self.name(file),
            source: Box::new(e),
        })?;
        if got != shape {
            return Err(SavedMapError::Shape {
                file: self.name(file),
                got,
                expected: shape,
            });
        }
        Ok(values)
    }
}

/// The data files of a map, in the order `risk-map` writes them.
fn data_files(population: bool, terrain: bool) -> Vec<&'static str> {
    let mut v = vec![
        TOTAL_FILE,
        FATALITY_FILE,
        PROPERTY_FILE,
        NOISE_FILE,
        OBSTACLES_FILE,
    ];
    if population {
        v.push(POPULATION_FILE);
    }
    if terrain {
        v.push(TERRAIN_FILE);
    }
    v.push(CITY_LOCAL_FILE);
    v
}

/// Read the `risk.json` of `dir`.
fn read_sidecar(dir: &Path) -> Result<RiskSidecar, SavedMapError> {
    let file = dir.join(SIDECAR_FILE).display().to_string();
    let read = |source| SavedMapError::Read {
        file: file.clone(),
        source,
    };
    let mut text = String::new();
    File::open(dir.join(SIDECAR_FILE))
        .map_err(read)?
        .take(SIDECAR_MAX_BYTES)
        .read_to_string(&mut text)
        .map_err(read)?;
    RiskSidecar::from_json(&text).map_err(|source| SavedMapError::Sidecar {
        file: file.clone(),
        source,
    })
}

/// The grid `risk.json` records, checked.
fn checked_grid(s: &RiskSidecar, file: String, budget_mib: u64) -> Result<GridSpec, SavedMapError> {
    let g = s.grid();
    let size_ok = |v: f64| v.is_finite() && v > 0.0;
    if g.nx == 0 || g.ny == 0 || g.nz == 0 || !size_ok(g.l_xy_m) || !size_ok(g.l_z_m) {
        return Err(SavedMapError::Grid {
            file,
            nx: g.nx,
            ny: g.ny,
            nz: g.nz,
            l_xy_m: g.l_xy_m,
            l_z_m: g.l_z_m,
        });
    }
    g.check_budget(budget_mib)
        .map_err(|source| SavedMapError::Budget { file, source })?;
    Ok(g)
}

/// The scenario `risk.json` describes, with its route as written (when it records one). Its city source is
/// "files" with the recorded height of untagged buildings (the one scenario value besides the
/// sidecar's own that a plan reads); no file is read from it.
fn scenario_of(s: &RiskSidecar, grid: GridSpec, budget_mib: u64) -> Scenario {
    let endpoint = |e: Option<SidecarEndpoint>| {
        let e = e.unwrap_or_default();
        RawEndpoint {
            voxel: e.voxel,
            lat: e.lat,
            lon: e.lon,
            layer: e.layer,
        }
    };
    Scenario {
        name: s.scenario.clone(),
        description: s.description.clone(),
        origin: s.origin(),
        grid,
        ceiling_m: s.ceiling_m,
        risk: s.params(),
        from: endpoint(s.route.map(|r| r.from)),
        to: endpoint(s.route.map(|r| r.to)),
        city: CitySource::Files(CityFiles {
            geojson: Vec::new(),
            osm_pbf: None,
            no_fly: Vec::new(),
            terrain: None,
            population: None,
            population_unit: None,
            default_building_height_m: s.default_building_height_m,
        }),
        defaults: s.defaults.into(),
        memory_budget_mib: budget_mib,
    }
}

/// The first field (dotted path) where `a` and `b` differ, with both values.
fn first_difference(
    path: &str,
    a: &serde_json::Value,
    b: &serde_json::Value,
) -> Option<(String, String, String)> {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            keys.into_iter().find_map(|k| {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                let (va, vb) = (
                    x.get(k).unwrap_or(&Value::Null),
                    y.get(k).unwrap_or(&Value::Null),
                );
                first_difference(&p, va, vb)
            })
        }
        _ if a == b => None,
        _ => Some((path.to_string(), a.to_string(), b.to_string())),
    }
}

/// Read the risk-map folder `dir` (written by `risk-map --out`) and check it (module doc),
/// refusing a grid over `budget_mib` before any array is read.
pub fn load_map(dir: &Path, budget_mib: u64) -> Result<MapContext, PipelineError> {
    Ok(load(dir, budget_mib)?)
}

fn load(dir: &Path, budget_mib: u64) -> Result<MapContext, SavedMapError> {
    let sidecar = read_sidecar(dir)?;
    let folder = Folder {
        dir,
        sidecar: &sidecar,
    };
    let side_name = folder.name(SIDECAR_FILE);
    if sidecar.sha256.is_empty() {
        return Err(SavedMapError::NoDigests { file: side_name });
    }
    let terrain = sidecar.city.terrain;
    let population = sidecar.sha256.contains_key(POPULATION_FILE);
    let expected = data_files(population, terrain);
    let listed: Vec<&str> = sidecar.sha256.keys().map(String::as_str).collect();
    let mut sorted = expected.clone();
    sorted.sort_unstable();
    if listed != sorted {
        return Err(SavedMapError::DigestList {
            file: side_name,
            listed: listed.join(", "),
            expected: sorted.join(", "),
            terrain: if terrain {
                "with terrain"
            } else {
                "without terrain"
            },
        });
    }
    let g = checked_grid(&sidecar, side_name.clone(), budget_mib)?;
    // The arrays.
    let shape = [g.nz, g.ny, g.nx];
    // Read (and hashed) on all cores; a failure is reported in this order, as if they were
    // read one after the other.
    let [fatality, property, noise, stored_total] = {
        use rayon::prelude::*;
        let files = [FATALITY_FILE, PROPERTY_FILE, NOISE_FILE, TOTAL_FILE];
        let read: Vec<_> = files
            .par_iter()
            .map(|f| folder.array(f, shape, budget_mib))
            .collect();
        let arrays = read.into_iter().collect::<Result<Vec<_>, _>>()?;
        <[Vec<f64>; 4]>::try_from(arrays).expect("four arrays")
    };
    let obstacle: Vec<bool> = stored_total.iter().map(|&c| c == f64::INFINITY).collect();
    let mask: Vec<u8> = obstacle.iter().map(|&o| o as u8).collect();
    let shape_u64 = shape.map(|d| d as u64);
    if folder.bytes(OBSTACLES_FILE)? != encode_u8(&shape_u64, &mask) {
        return Err(SavedMapError::Obstacles {
            file: folder.name(OBSTACLES_FILE),
        });
    }
    drop(mask);
    let map = RiskMap::from_categories(g, fatality, property, noise, obstacle, sidecar.weights);
    if let Some(idx) = (0..g.len()).find(|&i| map.total[i].to_bits() != stored_total[i].to_bits()) {
        return Err(SavedMapError::Total {
            file: folder.name(TOTAL_FILE),
            voxel: g.voxel(idx),
            stored: stored_total[idx],
            derived: map.total[idx],
        });
    }
    drop(stored_total);

    // The city and its terrain.
    let terrain = if terrain {
        let v = folder.array(TERRAIN_FILE, [3, g.ny, g.nx], budget_mib)?;
        Some(terrain_from_array(v).expect("a (3, ny, nx) array splits in three"))
    } else {
        None
    };
    let city_bytes = folder.bytes(CITY_LOCAL_FILE)?;
    let city_err = |source| SavedMapError::City {
        file: folder.name(CITY_LOCAL_FILE),
        source,
    };
    let text = std::str::from_utf8(&city_bytes).map_err(|e| {
        city_err(<serde_json::Error as serde::de::Error>::custom(format!(
            "not UTF-8: {e}"
        )))
    })?;
    let population = if population {
        let v = folder.array(POPULATION_FILE, [1, g.ny, g.nx], budget_mib)?;
        Some(population_from_array(v))
    } else {
        None
    };
    let city = city_from_local_json(text, population, terrain).map_err(city_err)?;
    drop(city_bytes);

    let scenario = scenario_of(&sidecar, g, budget_mib);
    let route = match sidecar.route {
        None => None,
        Some(_) => {
            let end = |key: &str, e| {
                scenario
                    .endpoint(key, e)
                    .map_err(|reason| SavedMapError::Route {
                        file: side_name.clone(),
                        reason,
                    })
            };
            Some(Route {
                start: end("route.from", &scenario.from)?,
                goal: end("route.to", &scenario.to)?,
            })
        }
    };
    let geo = Geography::with_route(scenario, sidecar.scenario_source.clone(), city, route);

    // What the arrays, the city and the scenario write must be what the folder holds.
    let geojson = folder.bytes_unrecorded(CITY_GEOJSON_FILE)?;
    let derived = city_to_geojson(&geo.city, &geo.airspace.frame);
    if geojson != derived.as_bytes() {
        let (a, b): (Vec<&[u8]>, Vec<&[u8]>) = (
            geojson.split(|&c| c == b'\n').collect(),
            derived.as_bytes().split(|&c| c == b'\n').collect(),
        );
        let line = a
            .iter()
            .zip(&b)
            .position(|(x, y)| x != y)
            .unwrap_or(a.len().min(b.len()))
            + 1;
        return Err(SavedMapError::CityGeojson {
            file: folder.name(CITY_GEOJSON_FILE),
            line,
        });
    }
    let mut again = RiskSidecar::new(&geo.sidecar_source(), &map);
    again.sha256 = sidecar.sha256.clone();
    again.riskroute_version = sidecar.riskroute_version.clone();
    let to_value = |s: &RiskSidecar| serde_json::to_value(s).expect("a sidecar serialises");
    if let Some((field, recorded, derived)) =
        first_difference("", &to_value(&sidecar), &to_value(&again))
    {
        return Err(SavedMapError::Field {
            file: side_name,
            field,
            recorded,
            derived,
        });
    }
    Ok(MapContext::with_map(geo, map).expect("the map is on the sidecar's grid"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::context::tests::paper;
    use crate::pipeline::{plan, prepare, FileSet, Place, PlanRequest};

    /// A folder written as `risk-map --out` writes it (the context's risk-map files).
    fn written(ctx: &MapContext) -> tempfile::TempDir {
        let d = tempfile::tempdir().unwrap();
        for f in ctx.risk_map_files().unwrap() {
            std::fs::write(d.path().join(&f.name), &f.bytes).unwrap();
        }
        d
    }

    fn sidecar_json(d: &Path) -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(d.join(SIDECAR_FILE)).unwrap()).unwrap()
    }

    fn write_sidecar(d: &Path, v: &serde_json::Value) {
        std::fs::write(
            d.join(SIDECAR_FILE),
            serde_json::to_string_pretty(v).unwrap(),
        )
        .unwrap();
    }

    /// Replace `file` and record its new digest, so that only the deeper checks can see it.
    fn replace_recorded(d: &Path, file: &str, bytes: &[u8]) {
        std::fs::write(d.join(file), bytes).unwrap();
        let mut v = sidecar_json(d);
        v["sha256"][file] = sha256_hex(bytes).into();
        write_sidecar(d, &v);
    }

    fn refusal(d: &Path) -> SavedMapError {
        load(d, 1024).unwrap_err()
    }

    #[test]
    fn a_saved_map_plans_as_the_map_that_was_built() {
        let ctx = prepare(paper());
        let d = written(&ctx);
        let back = load_map(d.path(), 1024).unwrap();
        assert_eq!(back.map(), ctx.map());
        assert_eq!(back.route(), ctx.route());
        assert_eq!(back.name(), ctx.name());
        let (a, b) = (ctx.geography().unwrap(), back.geography().unwrap());
        assert_eq!(a.city, b.city);
        assert_eq!(a.airspace, b.airspace);
        assert_eq!(a.source_name, b.source_name);
        let req = PlanRequest {
            files: FileSet::ALL,
            ..PlanRequest::default()
        };
        let (x, y) = (plan(&ctx, &req).unwrap(), plan(&back, &req).unwrap());
        assert_eq!(x.result, y.result);
        assert_eq!(x.mission_files, y.mission_files);
        // Byte for byte (the arrays are borrowed from each map: encode them).
        let bytes = |o: &crate::pipeline::PlanOutput<'_>| -> Vec<crate::pipeline::NamedFile> {
            o.risk_map_files.iter().cloned().map(Into::into).collect()
        };
        assert_eq!(bytes(&x), bytes(&y));
    }

    #[test]
    fn every_data_file_has_a_recorded_digest() {
        let ctx = prepare(paper());
        let d = written(&ctx);
        let v = sidecar_json(d.path());
        let names: Vec<&String> = v["sha256"].as_object().unwrap().keys().collect();
        assert_eq!(
            names,
            [
                CITY_LOCAL_FILE,
                OBSTACLES_FILE,
                TOTAL_FILE,
                FATALITY_FILE,
                NOISE_FILE,
                PROPERTY_FILE
            ]
        );
        for (name, digest) in v["sha256"].as_object().unwrap() {
            let bytes = std::fs::read(d.path().join(name)).unwrap();
            assert_eq!(digest, &sha256_hex(&bytes), "{name}");
        }
        // The digest of "abc" (FIPS 180-2, appendix B.1).
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn a_changed_file_is_refused_by_its_digest() {
        let d = written(&prepare(paper()));
        let p = d.path().join(NOISE_FILE);
        let mut bytes = std::fs::read(&p).unwrap();
        let last = bytes.len() - 1;
        bytes[last] ^= 1;
        std::fs::write(&p, &bytes).unwrap();
        let e = refusal(d.path());
        assert!(matches!(e, SavedMapError::Digest { .. }), "{e}");
        assert!(e.to_string().starts_with(&p.display().to_string()), "{e}");
        assert!(
            e.to_string().contains("changed after the map was written"),
            "{e}"
        );
        // The arrays are read in parallel, but of two changed ones the first in reading order
        // (fatality, property, noise, total) is the one named, on every run.
        let flip = |file: &str| {
            let p = d.path().join(file);
            let mut bytes = std::fs::read(&p).unwrap();
            bytes[100] ^= 1;
            std::fs::write(&p, &bytes).unwrap();
        };
        flip(TOTAL_FILE);
        flip(PROPERTY_FILE);
        for _ in 0..3 {
            let e = refusal(d.path()).to_string();
            assert!(e.contains(PROPERTY_FILE) && !e.contains(NOISE_FILE), "{e}");
        }
    }

    #[test]
    fn arrays_that_disagree_are_refused() {
        let ctx = prepare(paper());
        let g = ctx.map().grid;
        // A category of another shape.
        let d = written(&ctx);
        let small = crate::npy::encode_f64(&[1, 2, 3], &[0.0; 6]);
        replace_recorded(d.path(), PROPERTY_FILE, &small);
        let e = refusal(d.path());
        assert!(
            matches!(e, SavedMapError::Shape { got: [1, 2, 3], .. }),
            "{e}"
        );
        // A total that is not the categories' weighted sum.
        let d = written(&ctx);
        let mut total = ctx.map().total.clone();
        let idx = (0..g.len()).find(|&i| total[i].is_finite()).unwrap();
        total[idx] *= 2.0;
        let shape = [g.nz as u64, g.ny as u64, g.nx as u64];
        replace_recorded(
            d.path(),
            TOTAL_FILE,
            &crate::npy::encode_f64(&shape, &total),
        );
        let e = refusal(d.path());
        assert!(
            matches!(e, SavedMapError::Total { voxel, .. } if voxel == g.voxel(idx)),
            "{e}"
        );
        // Obstacles that are not risk.npy's +inf voxels.
        let d = written(&ctx);
        let mask = vec![0u8; g.len()];
        replace_recorded(d.path(), OBSTACLES_FILE, &encode_u8(&shape, &mask));
        assert!(matches!(refusal(d.path()), SavedMapError::Obstacles { .. }));
    }

    #[test]
    fn a_city_that_disagrees_is_refused() {
        let ctx = prepare(paper());
        // city.geojson edited by hand.
        let d = written(&ctx);
        let p = d.path().join(CITY_GEOJSON_FILE);
        let text = std::fs::read_to_string(&p).unwrap();
        std::fs::write(&p, text.replacen("\"building\"", "\"bulding\"", 1)).unwrap();
        let e = refusal(d.path());
        assert!(
            matches!(e, SavedMapError::CityGeojson { line, .. } if line > 1),
            "{e}"
        );
        // A building fewer in city_local.json (digest updated), city.geojson to match: the
        // sidecar's counts and the arrays' origin disagree.
        let d = written(&ctx);
        let mut city = ctx.geography().unwrap().city.clone();
        city.buildings.pop();
        let frame = &ctx.geography().unwrap().airspace.frame;
        replace_recorded(
            d.path(),
            CITY_LOCAL_FILE,
            crate::city::local_json::city_to_local_json(&city).as_bytes(),
        );
        std::fs::write(
            d.path().join(CITY_GEOJSON_FILE),
            city_to_geojson(&city, frame),
        )
        .unwrap();
        let e = refusal(d.path());
        assert!(
            matches!(&e, SavedMapError::Field { field, .. } if field == "city.buildings"),
            "{e}"
        );
        // Not JSON of a city.
        let d = written(&ctx);
        replace_recorded(d.path(), CITY_LOCAL_FILE, b"{\"districts\": 3}");
        assert!(matches!(refusal(d.path()), SavedMapError::City { .. }));
    }

    #[test]
    fn a_sidecar_that_disagrees_is_refused() {
        let ctx = prepare(paper());
        let d = written(&ctx);
        let mut v = sidecar_json(d.path());
        v["model"]["uav"]["mass_kg"] = 99.0.into();
        write_sidecar(d.path(), &v);
        let e = refusal(d.path());
        assert!(
            matches!(&e, SavedMapError::Field { field, .. } if field == "model.uav.mass_kg" || field == "uav.mass_kg"),
            "{e}"
        );
        // No digests: written by an older riskroute.
        let mut v = sidecar_json(d.path());
        v.as_object_mut().unwrap().remove("sha256");
        write_sidecar(d.path(), &v);
        assert!(matches!(refusal(d.path()), SavedMapError::NoDigests { .. }));
        // A digest list without one of the arrays.
        let d = written(&ctx);
        let mut v = sidecar_json(d.path());
        v["sha256"].as_object_mut().unwrap().remove(NOISE_FILE);
        write_sidecar(d.path(), &v);
        let e = refusal(d.path());
        assert!(matches!(e, SavedMapError::DigestList { .. }), "{e}");
        // Not a map folder.
        let e = refusal(&d.path().join("nope"));
        assert!(matches!(e, SavedMapError::Read { .. }), "{e}");
        // A grid over the budget.
        let d = written(&ctx);
        let mut v = sidecar_json(d.path());
        v["nx"] = 100_000.into();
        v["ny"] = 100_000.into();
        write_sidecar(d.path(), &v);
        assert!(matches!(refusal(d.path()), SavedMapError::Budget { .. }));
    }

    #[test]
    fn a_map_without_a_route_needs_both_endpoints() {
        let ctx = prepare(paper());
        let d = written(&ctx);
        let mut v = sidecar_json(d.path());
        v.as_object_mut().unwrap().remove("route");
        write_sidecar(d.path(), &v);
        let back = load_map(d.path(), 1024).unwrap();
        assert_eq!(back.route(), None);
        let e = plan(&back, &PlanRequest::default()).unwrap_err();
        assert!(matches!(e, PipelineError::NoDefaultRoute { .. }), "{e}");
        let r = ctx.route().unwrap();
        let place = |v: Voxel| {
            Some(Place::Voxel {
                i: v.i as i64,
                j: v.j as i64,
                k: v.k as i64,
            })
        };
        let req = PlanRequest {
            from: place(r.start),
            to: place(r.goal),
            ..PlanRequest::default()
        };
        let (x, y) = (plan(&ctx, &req).unwrap(), plan(&back, &req).unwrap());
        assert_eq!(x.result, y.result);
        // A route off the grid.
        let mut v = sidecar_json(d.path());
        v["route"] = serde_json::json!({"from": {"voxel": [0, 0, 0]}, "to": {"voxel": [60, 0, 0]}});
        write_sidecar(d.path(), &v);
        let e = refusal(d.path());
        assert!(
            matches!(&e, SavedMapError::Route { reason, .. } if reason.starts_with("route.to")),
            "{e}"
        );
    }
}
