//! Building the risk map from a city on an airspace (SPEC §3).
//!
//! Work is organised per column (nx·ny) and then per layer, so a 4.3 M-voxel grid costs a few
//! column passes: nearest amenity through an R-tree, road mask by rasterising each segment's
//! neighbourhood, local building statistics through per-cell bins with row prefix sums
//! ([`super::property`]), and obstacles by walking each footprint's bounding box.

use super::fit::SIGMA_LN_MIN;
use super::map::{RiskMap, Weights};
use super::model::{self, Constants, UavProfile};
use crate::airspace::Airspace;
use crate::city::City;
use crate::grid::GridSpec;
use geo::{BoundingRect, Contains, Coord, LineString, MultiPolygon, Point, Polygon};
use rstar::RTree;
use serde::{Deserialize, Serialize};

/// Parameters of the risk model beyond the UAV profile and constants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RiskParams {
    /// UAV profile.
    pub uav: UavProfile,
    /// Physical/model constants.
    pub constants: Constants,
    /// Category weights α.
    pub weights: Weights,
    /// Radius for the local building fit, metres (default 300).
    pub property_radius_m: f64,
    /// Road buffer for the traffic mask, metres (default 20).
    pub road_buffer_m: f64,
    /// Vertical clearance added to building heights for obstacles, metres (default 0).
    pub vertical_clearance_m: f64,
    /// Fallback log-normal μ when the city has fewer than 5 buildings.
    pub fallback_mu: f64,
    /// Fallback log-normal σ_ln.
    pub fallback_sigma: f64,
    /// Floor of every fitted σ_ln, local or city-wide (SPEC §3, Decision (revised); default
    /// [`SIGMA_LN_MIN`] = 0.1). Not a scenario key: recorded so that `risk.json` says what was
    /// used.
    #[serde(default = "default_sigma_ln_min")]
    pub sigma_ln_min: f64,
    /// Minimum buildings for a local (or city-wide) fit.
    pub min_fit_buildings: usize,
}

impl Default for RiskParams {
    fn default() -> Self {
        RiskParams {
            uav: UavProfile::phantom4(),
            constants: Constants::default(),
            weights: Weights::default(),
            property_radius_m: 300.0,
            road_buffer_m: 20.0,
            vertical_clearance_m: 0.0,
            fallback_mu: 3.0467,
            fallback_sigma: 0.5,
            sigma_ln_min: SIGMA_LN_MIN,
            min_fit_buildings: 5,
        }
    }
}

fn default_sigma_ln_min() -> f64 {
    SIGMA_LN_MIN
}

/// Per-column inputs of the model (everything that does not depend on altitude).
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnFields {
    /// Population density after the gravity model, people/km².
    pub population_per_km2: Vec<f64>,
    /// Traffic density after the gravity model and road mask, vehicles/km².
    pub traffic_per_km2: Vec<f64>,
    /// Sheltering coefficient S_c.
    pub sheltering: Vec<f64>,
    /// Distance to the nearest amenity, km (+inf with no amenities).
    pub amenity_distance_km: Vec<f64>,
    /// Local log-normal μ of ln h.
    pub mu: Vec<f64>,
    /// Local log-normal σ_ln of ln h, before the floor `RiskParams::sigma_ln_min`.
    pub sigma_ln: Vec<f64>,
    /// Local building coverage ρ_b ∈ [0, 1].
    pub coverage: Vec<f64>,
    /// True when the column is near a road (all true without roads).
    pub on_road: Vec<bool>,
}

/// Build the full risk map.
pub fn build_risk_map(airspace: &Airspace, city: &City, p: &RiskParams) -> RiskMap {
    let grid = airspace.grid;
    let cols = column_fields(&grid, city, p);
    let obstacle = obstacles(&grid, city, p.vertical_clearance_m);
    let n = grid.len();
    let nc = grid.columns();
    let mut fatality = vec![0.0; n];
    let mut property = vec![0.0; n];
    let mut noise = vec![0.0; n];
    let c = &p.constants;
    // Per layer: altitude h, ln h, impact energy and noise cost.
    let layers: Vec<(f64, f64, f64, f64)> = (0..grid.nz)
        .map(|k| {
            let h = grid.layer_altitude(k);
            let e_imp = model::impact_energy(&p.uav, c, h);
            (h, h.ln(), e_imp, model::noise_cost(c, h))
        })
        .collect();
    // Blocks of columns, each block's layers in turn: a block's column fields are read from
    // memory once and stay in cache for its other layers (layer by layer over the whole grid,
    // they were read once per layer), and each block takes the maxima of its non-obstacle
    // voxels on the way (exact in any order), so the map needs no pass of its own for them.
    let mut blocks: Vec<Vec<[&mut [f64]; 3]>> = (0..nc.div_ceil(COLUMN_BLOCK))
        .map(|_| Vec::with_capacity(grid.nz))
        .collect();
    for ((fat, prop), noi) in fatality
        .chunks_mut(nc)
        .zip(property.chunks_mut(nc))
        .zip(noise.chunks_mut(nc))
    {
        let parts = fat
            .chunks_mut(COLUMN_BLOCK)
            .zip(prop.chunks_mut(COLUMN_BLOCK))
            .zip(noi.chunks_mut(COLUMN_BLOCK));
        for (block, ((f, pr), no)) in blocks.iter_mut().zip(parts) {
            block.push([f, pr, no]);
        }
    }
    let maxima = {
        use rayon::prelude::*;
        blocks
            .into_par_iter()
            .enumerate()
            .map(|(b, block)| {
                let c0 = b * COLUMN_BLOCK;
                let width = block[0][0].len();
                // The property density with its floored σ, e^μ and the density there computed
                // once per column: every layer at or below e^μ has that value, the layers above
                // cost one `exp` per voxel (and no `ln`).
                let densities: Vec<model::PropertyDensity> = (c0..c0 + width)
                    .map(|col| {
                        model::PropertyDensity::new(
                            cols.mu[col],
                            cols.sigma_ln[col],
                            p.sigma_ln_min,
                        )
                    })
                    .collect();
                let mut max = [0.0f64; 3];
                for (k, [fat, prop, noi]) in block.into_iter().enumerate() {
                    let (h, ln_h, e_imp, noise_k) = layers[k];
                    let obst = &obstacle[k * nc + c0..k * nc + c0 + width];
                    // R_f^p depends on the column only through S_c, which takes few values
                    // (one per district): remember the last one instead of a powf per voxel.
                    let mut memo = (f64::NAN, 0.0);
                    for (i, col) in (c0..c0 + width).enumerate() {
                        let sc = cols.sheltering[col];
                        if sc != memo.0 {
                            memo = (sc, model::fatality_probability(c, e_imp, sc));
                        }
                        fat[i] = model::people_cost(&p.uav, cols.population_per_km2[col], memo.1)
                            + model::vehicle_cost(&p.uav, c, cols.traffic_per_km2[col]);
                        // = model::property_cost(coverage, h, μ, σ_ln, σ_min), bit for bit.
                        prop[i] = cols.coverage[col] * densities[i].at(h, ln_h);
                        noi[i] = noise_k;
                        if !obst[i] {
                            max[0] = max[0].max(fat[i]);
                            max[1] = max[1].max(prop[i]);
                            max[2] = max[2].max(noise_k);
                        }
                    }
                }
                max
            })
            .reduce(|| [0.0f64; 3], super::map::max_each)
    };
    // The column fields are not needed for the total: free them before it is allocated.
    drop(cols);
    let categories = super::map::Categories {
        fatality,
        property,
        noise,
        obstacle,
    };
    RiskMap::from_categories_and_maxima(grid, categories, p.weights, maxima)
}

/// Columns per block of the per-voxel pass of [`build_risk_map`]: the block's column fields
/// (about 64 bytes a column) stay in a core's L2 cache while its layers are computed.
const COLUMN_BLOCK: usize = 4096;

/// Compute the altitude-independent per-column fields.
pub fn column_fields(grid: &GridSpec, city: &City, p: &RiskParams) -> ColumnFields {
    let nc = grid.columns();
    let c = &p.constants;
    let tree: RTree<[f64; 2]> = RTree::bulk_load(
        city.amenities
            .iter()
            .map(|a| [a.pos.x(), a.pos.y()])
            .collect(),
    );
    let on_road = road_mask(grid, &city.roads, p.road_buffer_m);
    let fits = super::property::local_fits(grid, city, p);
    let mut f = ColumnFields {
        population_per_km2: vec![0.0; nc],
        traffic_per_km2: vec![0.0; nc],
        sheltering: vec![0.0; nc],
        amenity_distance_km: vec![f64::INFINITY; nc],
        mu: fits.mu,
        sigma_ln: fits.sigma_ln,
        coverage: fits.coverage,
        on_road,
    };
    // District lookup: first district in file order containing the column centroid.
    let district_bbox: Vec<_> = city
        .districts
        .iter()
        .map(|d| d.area.bounding_rect())
        .collect();
    let per_column: Vec<(f64, f64, f64, f64)> = {
        use rayon::prelude::*;
        (0..nc)
            .into_par_iter()
            .map(|col| {
                let (i, j) = (col % grid.nx, col / grid.nx);
                let (x, y) = grid.column_centroid(i, j);
                let pt = Point::new(x, y);
                let (pop, traffic, shelter) = city
                    .districts
                    .iter()
                    .zip(&district_bbox)
                    .find(|(d, bb)| {
                        bb.is_some_and(|b| {
                            x >= b.min().x && x <= b.max().x && y >= b.min().y && y <= b.max().y
                        }) && d.area.contains(&pt)
                    })
                    .map(|(d, _)| {
                        (
                            d.population_density_per_km2,
                            d.traffic_density_per_km2,
                            d.sheltering,
                        )
                    })
                    .unwrap_or((
                        city.defaults.population_density_per_km2,
                        city.defaults.traffic_density_per_km2,
                        city.defaults.sheltering,
                    ));
                // A population raster replaces σ_p,avg where it has data (SPEC §2, issue 12).
                let pop = city
                    .population
                    .as_ref()
                    .and_then(|r| r.density_per_km2[col])
                    .unwrap_or(pop);
                let r_km = tree
                    .nearest_neighbor([x, y])
                    .map(|a| ((a[0] - x).hypot(a[1] - y)) / 1000.0)
                    .unwrap_or(f64::INFINITY);
                (pop, traffic, shelter, r_km)
            })
            .collect()
    };
    for (col, &(pop, traffic, shelter, r_km)) in per_column.iter().enumerate() {
        let g = model::gravity_factor(c, r_km);
        f.amenity_distance_km[col] = r_km;
        f.population_per_km2[col] = pop * g;
        f.traffic_per_km2[col] = if f.on_road[col] { traffic * g } else { 0.0 };
        f.sheltering[col] = shelter;
    }
    f
}

/// Columns whose centroid lies within `buffer` of a road line; all true when there are no roads.
pub fn road_mask(grid: &GridSpec, roads: &[crate::city::Road], buffer: f64) -> Vec<bool> {
    let nc = grid.columns();
    if roads.is_empty() {
        return vec![true; nc];
    }
    let mut mask = vec![false; nc];
    let l = grid.l_xy_m;
    for road in roads {
        for seg in road.line.lines() {
            let (a, b) = (seg.start, seg.end);
            let i0 = (((a.x.min(b.x) - buffer) / l - 0.5).floor().max(0.0)) as usize;
            let i1 = (((a.x.max(b.x) + buffer) / l - 0.5).ceil().max(0.0) as usize)
                .min(grid.nx.saturating_sub(1));
            let j0 = (((a.y.min(b.y) - buffer) / l - 0.5).floor().max(0.0)) as usize;
            let j1 = (((a.y.max(b.y) + buffer) / l - 0.5).ceil().max(0.0) as usize)
                .min(grid.ny.saturating_sub(1));
            if a.x.max(b.x) + buffer < 0.0 || a.y.max(b.y) + buffer < 0.0 {
                continue;
            }
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let (x, y) = grid.column_centroid(i, j);
                    if point_segment_distance(x, y, a, b) <= buffer {
                        mask[j * grid.nx + i] = true;
                    }
                }
            }
        }
    }
    mask
}

fn point_segment_distance(x: f64, y: f64, a: Coord<f64>, b: Coord<f64>) -> f64 {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((x - a.x) * dx + (y - a.y) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (x - (a.x + t * dx)).hypot(y - (a.y + t * dy))
}

/// Obstacle mask (Eq. 22, SPEC §3): buildings whose footprint meets a column square with
/// positive area block every layer whose bottom is below height + clearance; no-fly zones
/// block every voxel whose box they overlap with positive volume.
pub fn obstacles(grid: &GridSpec, city: &City, clearance_m: f64) -> Vec<bool> {
    let mut obstacle = vec![false; grid.len()];
    let nc = grid.columns();
    let mut mark = |area: &MultiPolygon<f64>, layer_blocked: &dyn Fn(usize) -> bool| {
        for (i, j) in columns_overlapping(grid, area) {
            for k in 0..grid.nz {
                if layer_blocked(k) {
                    obstacle[k * nc + j * grid.nx + i] = true;
                }
            }
        }
    };
    for b in &city.buildings {
        let top = b.height_m + clearance_m;
        mark(&b.footprint, &|k| top > grid.layer_bottom(k));
    }
    for z in &city.no_fly {
        let floor = z.floor_m.unwrap_or(f64::NEG_INFINITY);
        let ceil = z.ceiling_m.unwrap_or(f64::INFINITY);
        let area = MultiPolygon(vec![z.area.clone()]);
        mark(&area, &|k| {
            let (b, t) = (grid.layer_bottom(k), grid.layer_bottom(k) + grid.l_z_m);
            ceil.min(t) - floor.max(b) > 0.0
        });
    }
    obstacle
}

/// Columns (i, j) whose square meets `area` with positive area (edge contact does not count).
pub fn columns_overlapping(grid: &GridSpec, area: &MultiPolygon<f64>) -> Vec<(usize, usize)> {
    let Some(bb) = area.bounding_rect() else {
        return Vec::new();
    };
    let l = grid.l_xy_m;
    let clamp_i = |v: f64, n: usize| -> Option<usize> {
        if v < 0.0 {
            Some(0)
        } else if v >= n as f64 {
            None
        } else {
            Some(v as usize)
        }
    };
    if bb.max().x <= 0.0 || bb.max().y <= 0.0 {
        return Vec::new();
    }
    let (Some(i0), Some(j0)) = (
        clamp_i((bb.min().x / l).floor(), grid.nx),
        clamp_i((bb.min().y / l).floor(), grid.ny),
    ) else {
        return Vec::new();
    };
    let i1 = (((bb.max().x / l).ceil() as usize).min(grid.nx)).saturating_sub(1);
    let j1 = (((bb.max().y / l).ceil() as usize).min(grid.ny)).saturating_sub(1);
    let mut out = Vec::new();
    for j in j0..=j1 {
        for i in i0..=i1 {
            let (x0, y0) = (i as f64 * l, j as f64 * l);
            if area
                .0
                .iter()
                .any(|p| polygon_overlaps_rect(p, x0, y0, x0 + l, y0 + l))
            {
                out.push((i, j));
            }
        }
    }
    out
}

/// True when the polygon and the open rectangle (x0, x1) × (y0, y1) share positive area.
///
/// Either some polygon edge passes through the open rectangle (then polygon interior lies on
/// one side of it, inside the rectangle), or no edge does and the rectangle is wholly inside or
/// wholly outside the polygon, which its centre decides.
pub fn polygon_overlaps_rect(poly: &Polygon<f64>, x0: f64, y0: f64, x1: f64, y1: f64) -> bool {
    let rings = std::iter::once(poly.exterior()).chain(poly.interiors().iter());
    for ring in rings {
        if ring_enters_open_rect(ring, x0, y0, x1, y1) {
            return true;
        }
    }
    let centre = Point::new((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    poly.contains(&centre)
}

fn ring_enters_open_rect(ring: &LineString<f64>, x0: f64, y0: f64, x1: f64, y1: f64) -> bool {
    ring.lines().any(|seg| {
        // Liang–Barsky clip to the closed rectangle, then test the clipped chord's midpoint.
        let (ax, ay, dx, dy) = (
            seg.start.x,
            seg.start.y,
            seg.end.x - seg.start.x,
            seg.end.y - seg.start.y,
        );
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (pp, q) in [(-dx, ax - x0), (dx, x1 - ax), (-dy, ay - y0), (dy, y1 - ay)] {
            if pp == 0.0 {
                if q < 0.0 {
                    return false;
                }
            } else {
                let t = q / pp;
                if pp < 0.0 {
                    t0 = t0.max(t);
                } else {
                    t1 = t1.min(t);
                }
            }
        }
        if t0 > t1 {
            return false;
        }
        let tm = 0.5 * (t0 + t1);
        let (mx, my) = (ax + tm * dx, ay + tm * dy);
        mx > x0 && mx < x1 && my > y0 && my < y1
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::city::{Amenity, Building, DefaultDensities, District, NoFlyZone};
    use geo::{polygon, Rect};

    fn grid() -> GridSpec {
        GridSpec::from_extent(1000.0, 1000.0, 100.0, 30.0, 120.0, 1024).unwrap()
    }

    /// A city with nothing in it, 8000 people and 7120 vehicles per km² everywhere.
    pub(crate) fn empty_city() -> City {
        City {
            districts: vec![],
            defaults: DefaultDensities {
                population_density_per_km2: 8000.0,
                traffic_density_per_km2: 7120.0,
                sheltering: 0.5,
            },
            population: None,
            amenities: vec![],
            buildings: vec![],
            roads: vec![],
            no_fly: vec![],
            terrain: None,
        }
    }

    /// The airspace of a grid at an arbitrary place, flat, ceiling 120 m.
    fn airspace_on(g: GridSpec) -> Airspace {
        Airspace {
            grid: g,
            frame: crate::geo::GeoFrame::new(crate::geo::LatLonAlt {
                lat_deg: 1.27,
                lon_deg: 103.8,
                alt_m: 0.0,
            }),
            ceiling_m: 120.0,
            terrain: None,
        }
    }

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> MultiPolygon<f64> {
        MultiPolygon(vec![Rect::new((x0, y0), (x1, y1)).to_polygon()])
    }

    #[test]
    fn overlap_rules() {
        let sq = Rect::new((0.0, 0.0), (100.0, 100.0)).to_polygon();
        assert!(polygon_overlaps_rect(&sq, 0.0, 0.0, 100.0, 100.0));
        assert!(polygon_overlaps_rect(&sq, 50.0, 50.0, 150.0, 150.0));
        // Touching an edge or a corner only does not count.
        assert!(!polygon_overlaps_rect(&sq, 100.0, 0.0, 200.0, 100.0));
        assert!(!polygon_overlaps_rect(&sq, 100.0, 100.0, 200.0, 200.0));
        // A tiny footprint inside a cell still blocks it.
        let tiny = Rect::new((40.0, 40.0), (41.0, 41.0)).to_polygon();
        assert!(polygon_overlaps_rect(&tiny, 0.0, 0.0, 100.0, 100.0));
        // A triangle clipping a corner.
        let tri = polygon![(x: 90.0, y: 90.0), (x: 120.0, y: 90.0), (x: 90.0, y: 120.0)];
        assert!(polygon_overlaps_rect(&tri, 0.0, 0.0, 100.0, 100.0));
        // A cell wholly inside a big polygon.
        let big = Rect::new((-500.0, -500.0), (500.0, 500.0)).to_polygon();
        assert!(polygon_overlaps_rect(&big, 0.0, 0.0, 100.0, 100.0));
    }

    #[test]
    fn building_obstacles_by_height() {
        let g = grid();
        let mut city = empty_city();
        city.buildings.push(Building {
            footprint: rect(110.0, 110.0, 120.0, 120.0),
            height_m: 31.0,
        });
        let obs = obstacles(&g, &city, 0.0);
        let at = |i, j, k| obs[g.index(crate::grid::Voxel::new(i, j, k))];
        assert!(at(1, 1, 0) && at(1, 1, 1) && !at(1, 1, 2));
        assert_eq!(obs.iter().filter(|&&o| o).count(), 2);
        // Exactly 30 m does not reach above the bottom of layer 1 (30 m).
        city.buildings[0].height_m = 30.0;
        let obs = obstacles(&g, &city, 0.0);
        assert_eq!(obs.iter().filter(|&&o| o).count(), 1);
        // Clearance raises it.
        let obs = obstacles(&g, &city, 5.0);
        assert_eq!(obs.iter().filter(|&&o| o).count(), 2);
    }

    #[test]
    fn no_fly_band_overlap() {
        let g = grid();
        let mut city = empty_city();
        city.no_fly.push(NoFlyZone {
            name: "base".into(),
            area: Rect::new((150.0, 150.0), (350.0, 250.0)).to_polygon(),
            floor_m: Some(30.0),
            ceiling_m: Some(60.0),
        });
        let obs = obstacles(&g, &city, 0.0);
        // Columns i 1..=3, j 1..=2; only layer 1 ([30, 60]) overlaps with positive length.
        for k in 0..4 {
            let n = (0..g.columns())
                .filter(|&c| obs[k * g.columns() + c])
                .count();
            assert_eq!(n, if k == 1 { 6 } else { 0 }, "layer {k}");
        }
    }

    #[test]
    fn gravity_and_districts() {
        let g = grid();
        let mut city = empty_city();
        city.amenities.push(Amenity {
            kind: "school".into(),
            pos: Point::new(50.0, 50.0),
        });
        city.districts.push(District {
            name: "west".into(),
            area: rect(0.0, 0.0, 500.0, 1000.0),
            population_density_per_km2: 8358.0,
            traffic_density_per_km2: 7120.0,
            sheltering: 0.5,
        });
        let f = column_fields(&g, &city, &RiskParams::default());
        assert!((f.population_per_km2[0] - 8358.0 * std::f64::consts::E).abs() < 1e-9);
        // Column (9, 0): east, default density, 0.9 km away.
        let r: f64 = 0.9;
        assert!((f.population_per_km2[9] - 8000.0 * (1.0 - r * r).exp()).abs() < 1e-6);
        // Column (0, 9): 0.9 km north, in the district.
        assert!((f.population_per_km2[90] - 8358.0 * (1.0 - r * r).exp()).abs() < 1e-6);
    }

    #[test]
    fn road_mask_buffer() {
        let g = grid();
        let road = crate::city::Road {
            kind: "primary".into(),
            line: LineString::from(vec![(0.0, 160.0), (1000.0, 160.0)]),
        };
        let m = road_mask(&g, &[road], 20.0);
        // Centroids at y = 150 are 10 m away; y = 250 is 90 m away.
        assert!(m[g.nx]);
        assert!(!m[2 * g.nx]);
        assert!(!m[0]);
    }

    #[test]
    fn full_map_is_finite_and_normalised() {
        let g = grid();
        let airspace = airspace_on(g);
        let mut city = empty_city();
        city.buildings.push(Building {
            footprint: rect(410.0, 410.0, 480.0, 480.0),
            height_m: 50.0,
        });
        let m = build_risk_map(&airspace, &city, &RiskParams::default());
        for idx in 0..g.len() {
            if m.obstacle[idx] {
                assert!(m.total[idx].is_infinite());
            } else {
                assert!(
                    m.total[idx].is_finite() && m.total[idx] >= 0.0 && m.total[idx] <= 1.0 + 1e-12
                );
            }
        }
        // Fatality grows with height (impact energy); noise only in layer 0 (15 m ≤ 40 m).
        let c = g.columns();
        assert!(m.fatality[3 * c] > m.fatality[0]);
        assert!(m.noise[0] > 0.0 && m.noise[c] == 0.0);
    }

    /// The per-voxel pass's maxima (taken block by block on the way) and total are those
    /// `RiskMap::from_categories` takes from the same categories, bit for bit; on a grid of
    /// several column blocks with obstacles and districts.
    #[test]
    fn maxima_on_the_way_are_from_categories() {
        let g = GridSpec::from_extent(4000.0, 1000.0, 20.0, 30.0, 120.0, 1024).unwrap();
        assert!(g.columns() > 2 * COLUMN_BLOCK);
        let p = crate::city::synthetic::SyntheticParams {
            seed: 3,
            buildings: 400,
            amenities: 6,
            amenity_centres: 2,
            ..Default::default()
        };
        let city = crate::city::synthetic::generate(&g, &p, &[(0, 0)]);
        let airspace = airspace_on(g);
        let m = build_risk_map(&airspace, &city, &RiskParams::default());
        assert!(m.obstacle.iter().any(|&o| o));
        let again = RiskMap::from_categories(
            g,
            m.fatality.clone(),
            m.property.clone(),
            m.noise.clone(),
            m.obstacle.clone(),
            m.weights,
        );
        assert_eq!(m.maxima.map(f64::to_bits), again.maxima.map(f64::to_bits));
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&m.total), bits(&again.total));
    }

    mod props {
        use super::*;
        use geo::{Area, BooleanOps};
        use proptest::prelude::*;

        fn poly_strategy() -> impl Strategy<Value = Polygon<f64>> {
            // Triangles and quadrilaterals anywhere around a 600 m grid, some thin, some tiny.
            prop::collection::vec((-100.0f64..700.0, -100.0f64..700.0), 3..5).prop_filter_map(
                "degenerate",
                |pts| {
                    let mut ring: Vec<(f64, f64)> = pts.clone();
                    ring.push(pts[0]);
                    let p = Polygon::new(LineString::from(ring), vec![]);
                    (p.unsigned_area() > 1.0).then_some(p)
                },
            )
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(48))]
            /// Obstacles are exactly the voxels whose column square meets a footprint with positive
            /// area (checked by polygon clipping) below the building's top, or a no-fly zone's box.
            #[test]
            fn obstacles_exactly_where_buildings_and_zones_are(
                polys in prop::collection::vec((poly_strategy(), 1.0f64..110.0), 0..6),
                zone in prop::option::of((poly_strategy(), 0.0f64..60.0, 30.0f64..150.0)),
            ) {
                let g = GridSpec::from_extent(600.0, 600.0, 100.0, 30.0, 120.0, 64).unwrap();
                let mut city = empty_city();
                for (p, h) in &polys {
                    city.buildings.push(Building { footprint: MultiPolygon(vec![p.clone()]), height_m: *h });
                }
                if let Some((p, f, c)) = &zone {
                    city.no_fly.push(NoFlyZone { name: "z".into(), area: p.clone(), floor_m: Some(*f), ceiling_m: Some(f + c) });
                }
                let obs = obstacles(&g, &city, 0.0);
                for idx in 0..g.len() {
                    let v = g.voxel(idx);
                    let (x0, y0) = (v.i as f64 * 100.0, v.j as f64 * 100.0);
                    let cell = Rect::new((x0, y0), (x0 + 100.0, y0 + 100.0)).to_polygon();
                    let meets = |p: &Polygon<f64>| p.intersection(&cell).unsigned_area() > 1e-6;
                    let bottom = g.layer_bottom(v.k);
                    let by_building = polys.iter().any(|(p, h)| meets(p) && *h > bottom);
                    let by_zone = zone.as_ref().is_some_and(|(p, f, c)| {
                        meets(p) && (f + c).min(bottom + 30.0) - f.max(bottom) > 0.0
                    });
                    // Clipping areas below 1e-6 m² are numerically ambiguous; skip those cells.
                    let ambiguous = polys.iter().map(|(p, _)| p).chain(zone.iter().map(|z| &z.0)).any(|p| {
                        let a = p.intersection(&cell).unsigned_area();
                        a > 0.0 && a <= 1e-6
                    });
                    if !ambiguous {
                        prop_assert_eq!(obs[idx], by_building || by_zone, "voxel {}", v);
                    }
                }
            }

            /// Off obstacles every cost is finite and ≥ 0 (total in [0, 1] for weights summing to 1).
            #[test]
            fn costs_finite_and_non_negative(seed in 0u64..500, nb in 0usize..200, na in 0usize..10) {
                let g = GridSpec::from_extent(1500.0, 1500.0, 100.0, 30.0, 120.0, 64).unwrap();
                let p = crate::city::synthetic::SyntheticParams { seed, buildings: nb, amenities: na, amenity_centres: 2, ..Default::default() };
                let city = crate::city::synthetic::generate(&g, &p, &[(0, 0)]);
                let m = build_risk_map(&airspace_on(g), &city, &RiskParams::default());
                for idx in 0..g.len() {
                    if m.obstacle[idx] {
                        prop_assert!(m.total[idx].is_infinite());
                    } else {
                        for v in [m.total[idx], m.fatality[idx], m.property[idx], m.noise[idx]] {
                            prop_assert!(v.is_finite() && v >= 0.0);
                        }
                        prop_assert!(m.total[idx] <= 1.0 + 1e-12);
                    }
                }
            }
        }
    }
}
