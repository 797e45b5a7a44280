//! The output files as named byte buffers: the risk-map files, the pictures of a plan and the
//! geometry they are drawn from. Writing them to disk is the caller's.

use super::context::Geography;
use super::saved_map::{hex, Hashing, CITY_LOCAL_FILE, POPULATION_FILE, TERRAIN_FILE};
use super::PipelineError;
use crate::city::local_json::{city_to_local_json, population_array, terrain_array};
use crate::grid::{GridSpec, Voxel};
use crate::npy::{encode_f64, encode_u8};
use crate::render::{
    render_layer_in_range, render_paths, render_profile, value_range, LabelledPath, LayerView,
};
use crate::risk::sidecar::RiskSidecar;
use crate::risk::RiskMap;

/// One output file: a name relative to the output folder (no subfolders) and its bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NamedFile {
    /// File name.
    pub name: String,
    /// Contents.
    pub bytes: Vec<u8>,
}

impl NamedFile {
    /// A file.
    pub fn new(name: impl Into<String>, bytes: impl Into<Vec<u8>>) -> NamedFile {
        NamedFile {
            name: name.into(),
            bytes: bytes.into(),
        }
    }
}

/// What an [`OutputFile`] holds: bytes, or an f64 array that is encoded as `.npy` while it is
/// written ([`Contents::write_to`]), so a city-scale array is never held twice in memory.
#[derive(Debug, Clone, PartialEq)]
pub enum Contents<'a> {
    /// The file's bytes.
    Bytes(Vec<u8>),
    /// The bytes of [`encode_f64`]`(shape, values)`.
    F64Npy {
        /// The array's shape (nz, ny, nx).
        shape: [u64; 3],
        /// Its values, C order.
        values: &'a [f64],
    },
}

impl Contents<'_> {
    /// Write the bytes to `w`.
    pub fn write_to(&self, w: &mut impl std::io::Write) -> std::io::Result<()> {
        match self {
            Contents::Bytes(b) => w.write_all(b),
            Contents::F64Npy { shape, values } => crate::npy::write_f64(shape, values, w),
        }
    }

    /// Length of the bytes.
    pub fn len(&self) -> usize {
        match self {
            Contents::Bytes(b) => b.len(),
            Contents::F64Npy { shape, values } => crate::npy::f64_npy_len(shape, values),
        }
    }

    /// True when there are no bytes.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The bytes, in memory.
    pub fn into_bytes(self) -> Vec<u8> {
        match self {
            Contents::Bytes(b) => b,
            Contents::F64Npy { shape, values } => encode_f64(&shape, values),
        }
    }

    /// SHA-256 of the bytes, hex (streamed: an array is not encoded whole).
    pub fn sha256_hex(&self) -> String {
        use sha2::Digest;
        let mut h = Hashing {
            inner: std::io::sink(),
            hash: sha2::Sha256::new(),
        };
        self.write_to(&mut h)
            .expect("writing into a sink does not fail");
        hex(&h.hash.finalize())
    }
}

/// One output file whose contents may borrow from the map ([`Contents`]).
#[derive(Debug, Clone, PartialEq)]
pub struct OutputFile<'a> {
    /// File name (relative to the output folder, no subfolders).
    pub name: String,
    /// Contents.
    pub contents: Contents<'a>,
}

impl From<NamedFile> for OutputFile<'_> {
    fn from(f: NamedFile) -> Self {
        OutputFile {
            name: f.name,
            contents: Contents::Bytes(f.bytes),
        }
    }
}

impl From<OutputFile<'_>> for NamedFile {
    fn from(f: OutputFile<'_>) -> Self {
        NamedFile::new(f.name, f.contents.into_bytes())
    }
}

fn render_error(
    what: impl Into<String>,
) -> impl FnOnce(crate::render::RenderError) -> PipelineError {
    let what = what.into();
    move |source| PipelineError::Render { what, source }
}

/// Column centroids (local metres) of voxels: a path as drawn on a top view.
pub fn local_polyline(g: &GridSpec, pts: &[Voxel]) -> Vec<(f64, f64)> {
    pts.iter().map(|&v| g.column_centroid(v.i, v.j)).collect()
}

/// The risk-map files: the `.npy` layers, `population.npy` and `terrain.npy` when the city has
/// those rasters,
/// `city_local.json`, `risk.json` (with the SHA-256 of each of those), `city.geojson` and the
/// pictures (one PNG per layer of the total cost, one per category for the lowest layer), with
/// `path` (local metres) drawn on every picture when given. [`super::load_map`] reads the folder
/// back. All in memory: [`risk_map_outputs`] gives the same files with the four f64 arrays
/// borrowed from `map` instead of encoded.
pub fn risk_map_files(
    geo: &Geography,
    map: &RiskMap,
    path: Option<&[(f64, f64)]>,
) -> Result<Vec<NamedFile>, PipelineError> {
    Ok(risk_map_outputs(geo, map, path)?
        .into_iter()
        .map(NamedFile::from)
        .collect())
}

/// The files of [`risk_map_files`], in the same order with the same bytes, but `risk.npy` and
/// its three category siblings as [`Contents::F64Npy`] borrowing `map`'s arrays: their SHA-256
/// for `risk.json` is taken from the encoding as it streams, and the writer encodes them again
/// as it writes, so the `risk-map` command never holds the 4 × 8 bytes per voxel of encoded
/// arrays beside the map.
pub fn risk_map_outputs<'a>(
    geo: &Geography,
    map: &'a RiskMap,
    path: Option<&[(f64, f64)]>,
) -> Result<Vec<OutputFile<'a>>, PipelineError> {
    use rayon::prelude::*;
    let g = map.grid;
    let shape = [g.nz as u64, g.ny as u64, g.nx as u64];
    let name = &geo.scenario.name;
    // The arrays drawn (total, then the categories) and the pictures: one per layer of the
    // total (array 0), one per category (arrays 1-3) of the lowest layer.
    let drawn: [&[f64]; 4] = [&map.total, &map.fatality, &map.property, &map.noise];
    let mut pictures: Vec<(String, usize, usize, String, &str)> = (0..g.nz)
        .map(|k| {
            (
                format!("risk_layer{k}.png"),
                0,
                k,
                format!("{name}: total risk"),
                "C_total (normalised)",
            )
        })
        .collect();
    for (a, file, what, label) in [
        (
            1,
            "risk_fatality_layer0.png",
            "fatality",
            "expected fatalities per flight hour",
        ),
        (
            2,
            "risk_property_layer0.png",
            "property damage",
            "C_r_pd (unnormalised)",
        ),
        (3, "risk_noise_layer0.png", "noise", "C_r_n (unnormalised)"),
    ] {
        pictures.push((file.into(), a, 0, format!("{name}: {what}"), label));
    }
    // Every file is independent of the others: encoded (and the data files hashed for
    // risk.json, each on the worker that encoded it) and rendered in parallel, listed in the
    // fixed order below.
    let hashed = |f: OutputFile<'a>| {
        let sha = f.contents.sha256_hex();
        (f, sha)
    };
    let bytes = |name: &str, b: Vec<u8>| OutputFile {
        name: name.to_string(),
        contents: Contents::Bytes(b),
    };
    let arrays: [(&str, &[f64]); 4] = [
        ("risk.npy", &map.total),
        ("risk_fatality.npy", &map.fatality),
        ("risk_property.npy", &map.property),
        ("risk_noise.npy", &map.noise),
    ];
    let ((npys, (obstacles, city)), pngs) = rayon::join(
        || {
            rayon::join(
                || {
                    arrays
                        .par_iter()
                        .map(|&(file, values)| {
                            hashed(OutputFile {
                                name: file.to_string(),
                                contents: Contents::F64Npy { shape, values },
                            })
                        })
                        .collect::<Vec<_>>()
                },
                || {
                    rayon::join(
                        || {
                            let obstacles: Vec<u8> =
                                map.obstacle.iter().map(|&o| o as u8).collect();
                            hashed(bytes("obstacles.npy", encode_u8(&shape, &obstacles)))
                        },
                        || {
                            crate::city::geojson_out::city_to_geojson(
                                &geo.city,
                                &geo.airspace.frame,
                            )
                        },
                    )
                },
            )
        },
        || {
            // The colour scale spans the whole array: one scan per array, not per picture.
            let ranges: Vec<(f64, f64)> = drawn
                .par_iter()
                .map(|v| value_range(v, &map.obstacle))
                .collect();
            pictures
                .par_iter()
                .map(|(file, a, k, title, label)| {
                    let (values, range) = (drawn[*a], ranges[*a]);
                    render_layer_in_range(map, values, range, *k, title, &geo.city, path, label)
                        .map(|png| NamedFile::new(file.clone(), png))
                        .map_err(render_error(if file.starts_with("risk_layer") {
                            format!("layer {k}")
                        } else {
                            file.clone()
                        }))
                })
                .collect::<Result<Vec<_>, _>>()
        },
    );
    // The data files `plan --map` reads back, each recorded in risk.json with its SHA-256.
    let mut data = npys;
    data.push(obstacles);
    if let Some(p) = &geo.city.population {
        data.push(hashed(bytes(
            POPULATION_FILE,
            encode_f64(&[1, g.ny as u64, g.nx as u64], &population_array(p)),
        )));
    }
    if let Some(t) = &geo.city.terrain {
        data.push(hashed(bytes(
            TERRAIN_FILE,
            encode_f64(&[3, g.ny as u64, g.nx as u64], &terrain_array(t)),
        )));
    }
    data.push(hashed(bytes(
        CITY_LOCAL_FILE,
        city_to_local_json(&geo.city).into(),
    )));
    let mut sidecar = RiskSidecar::new(&geo.sidecar_source(), map);
    sidecar.sha256 = data
        .iter()
        .map(|(f, sha)| (f.name.clone(), sha.clone()))
        .collect();
    let mut out: Vec<OutputFile<'a>> = data.into_iter().map(|(f, _)| f).collect();
    let sidecar = sidecar.to_json().map_err(|source| PipelineError::Json {
        what: "risk.json",
        source,
    })?;
    out.push(bytes("risk.json", sidecar.into()));
    out.push(bytes("city.geojson", city.into()));
    out.extend(pngs?.into_iter().map(OutputFile::from));
    Ok(out)
}

/// A voxel path seen from the side: distance along it, altitude and the buildings beneath.
#[derive(Debug, Clone, PartialEq)]
pub struct SideProfile {
    /// Horizontal distance from the start to each voxel, metres.
    pub distances_m: Vec<f64>,
    /// Each voxel's centroid altitude above ground, metres.
    pub altitudes_agl_m: Vec<f64>,
    /// (distance, tallest building height in the voxel's column or 0), metres.
    pub ground_m: Vec<(f64, f64)>,
}

/// The side profile of `path` over per-column building heights `heights_m` (index `j * nx + i`).
pub fn side_profile(g: &GridSpec, path: &[Voxel], heights_m: &[f64]) -> SideProfile {
    let mut p = SideProfile {
        distances_m: Vec::with_capacity(path.len()),
        altitudes_agl_m: Vec::with_capacity(path.len()),
        ground_m: Vec::with_capacity(path.len()),
    };
    let mut d = 0.0;
    for (n, &v) in path.iter().enumerate() {
        if n > 0 {
            let a = path[n - 1];
            d += g.l_xy_m
                * (((v.i as f64 - a.i as f64).powi(2) + (v.j as f64 - a.j as f64).powi(2)).sqrt());
        }
        p.distances_m.push(d);
        p.altitudes_agl_m.push(g.layer_altitude(v.k));
        p.ground_m.push((d, heights_m[v.j * g.nx + v.i]));
    }
    p
}

/// The two pictures of a plan: the voxel path and the flown waypoints over the max projection
/// of the total cost (`path_top.png`), and the side profile (`path_profile.png`).
pub fn plan_pictures(
    geo: &Geography,
    map: &RiskMap,
    path: &[Voxel],
    waypoints: &[Voxel],
) -> Result<Vec<NamedFile>, PipelineError> {
    let g = map.grid;
    let name = &geo.scenario.name;
    let top = render_paths(
        map,
        &map.total,
        LayerView::MaxProjection,
        &format!("{name}: planned path over the risk map"),
        &geo.city,
        &[
            LabelledPath {
                label: "voxel path",
                polyline_m: local_polyline(&g, path),
                colour: 0,
            },
            LabelledPath {
                label: "flown waypoints",
                polyline_m: local_polyline(&g, waypoints),
                colour: 1,
            },
        ],
        "C_total, max over layers",
    )
    .map_err(render_error("the top view"))?;
    let p = side_profile(&g, path, geo.building_heights_m());
    let profile = render_profile(
        &p.distances_m,
        &p.altitudes_agl_m,
        &p.ground_m,
        geo.airspace.ceiling_m,
        &format!("{name}: side profile"),
    )
    .map_err(render_error("the side profile"))?;
    Ok(vec![
        NamedFile::new("path_top.png", top),
        NamedFile::new("path_profile.png", profile),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The streamed files are the in-memory files: same names, order and bytes, the four f64
    /// arrays borrowed (not encoded) and their SHA-256 in risk.json taken from the stream.
    #[test]
    fn streamed_risk_map_files_are_the_in_memory_ones() {
        let ctx = super::super::prepare(super::super::context::tests::paper());
        let streamed = ctx.risk_map_outputs().unwrap();
        let arrays: Vec<&str> = streamed
            .iter()
            .filter(|f| matches!(f.contents, Contents::F64Npy { .. }))
            .map(|f| f.name.as_str())
            .collect();
        assert_eq!(
            arrays,
            [
                "risk.npy",
                "risk_fatality.npy",
                "risk_property.npy",
                "risk_noise.npy"
            ]
        );
        for f in &streamed {
            let mut written = Vec::new();
            f.contents.write_to(&mut written).unwrap();
            assert_eq!(written.len(), f.contents.len(), "{}", f.name);
            assert_eq!(
                f.contents.sha256_hex(),
                super::super::saved_map::sha256_hex(&written),
                "{}",
                f.name
            );
        }
        let in_memory: Vec<NamedFile> = streamed.into_iter().map(NamedFile::from).collect();
        assert_eq!(in_memory, ctx.risk_map_files().unwrap());
    }

    #[test]
    fn side_profile_measures_horizontal_distance() {
        let g = GridSpec {
            nx: 3,
            ny: 3,
            nz: 2,
            l_xy_m: 10.0,
            l_z_m: 4.0,
        };
        let heights = [0.0, 0.0, 0.0, 0.0, 7.0, 0.0, 0.0, 0.0, 3.0];
        let path = [
            Voxel::new(0, 0, 0),
            Voxel::new(1, 1, 1),
            Voxel::new(2, 2, 1),
            Voxel::new(2, 2, 0),
        ];
        let p = side_profile(&g, &path, &heights);
        let s = 200f64.sqrt();
        assert_eq!(p.distances_m, [0.0, s, 2.0 * s, 2.0 * s]);
        assert_eq!(p.altitudes_agl_m, [2.0, 6.0, 6.0, 2.0]);
        assert_eq!(p.ground_m[1], (s, 7.0));
        assert_eq!(p.ground_m[3], (2.0 * s, 3.0));
    }
}
