//! The seeded synthetic city of SPEC §2 (mirrors the paper's §5.1 / §5.3 set-up).
//!
//! Everything derives from one `seed` through ChaCha8 and `libm` (pure-Rust maths), and all
//! generated numbers are rounded (1 cm positions, 0.1 m heights), so the same seed gives a
//! byte-identical city on every machine.

use super::{Amenity, Building, City, DefaultDensities, District, Road};
use crate::grid::GridSpec;
use crate::seeded::StableDraws;
use geo::{LineString, MultiPolygon, Point, Rect};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Parameters of the synthetic generator (scenario section `[city.synthetic]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SyntheticParams {
    /// RNG seed.
    pub seed: u64,
    /// Number of amenities (default 30).
    pub amenities: usize,
    /// Number of amenity centres the amenities cluster around (default 4).
    pub amenity_centres: usize,
    /// Number of buildings (default 900 on the paper's 36 km²).
    pub buildings: usize,
    /// Population density of the west half, people/km² (default 8358).
    pub west_population_density: f64,
    /// Population density of the east half, people/km² (default 7219).
    pub east_population_density: f64,
    /// Traffic density on roads, vehicles/km² (default 7120).
    pub traffic_density: f64,
    /// Sheltering coefficient (default 0.5).
    pub sheltering: f64,
    /// Spacing of the arterial roads, m (default 600).
    pub arterial_spacing_m: f64,
    /// Number of diagonal highways, 0–2 (default 2).
    pub highways: usize,
    /// Log-normal μ of building heights (default 3.0467).
    pub height_mu: f64,
    /// Log-normal σ of building heights (default 0.5).
    pub height_sigma: f64,
    /// Footprint side range, m (default [12, 40]).
    pub footprint_m: [f64; 2],
}

impl Default for SyntheticParams {
    fn default() -> Self {
        SyntheticParams {
            seed: 42,
            amenities: 30,
            amenity_centres: 4,
            buildings: 900,
            west_population_density: 8358.0,
            east_population_density: 7219.0,
            traffic_density: 7120.0,
            sheltering: 0.5,
            arterial_spacing_m: 600.0,
            highways: 2,
            height_mu: 3.0467,
            height_sigma: 0.5,
            footprint_m: [12.0, 40.0],
        }
    }
}

impl SyntheticParams {
    /// Check ranges; the error names the key (under `city.synthetic.`) and the allowed range.
    pub fn validate(&self) -> Result<(), SyntheticParamError> {
        let err = |key: &'static str, value: Option<String>, allowed: &'static str| {
            Err(SyntheticParamError {
                key,
                value,
                allowed,
            })
        };
        let nonneg = |key: &'static str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                err(key, Some(v.to_string()), "must be a finite number ≥ 0")
            }
        };
        nonneg("west_population_density", self.west_population_density)?;
        nonneg("east_population_density", self.east_population_density)?;
        nonneg("traffic_density", self.traffic_density)?;
        if !(self.sheltering.is_finite() && self.sheltering > 0.0 && self.sheltering <= 1.0) {
            return err(
                "sheltering",
                Some(self.sheltering.to_string()),
                "must be in (0, 1]",
            );
        }
        if !(self.arterial_spacing_m.is_finite() && self.arterial_spacing_m >= 10.0) {
            return err(
                "arterial_spacing_m",
                Some(self.arterial_spacing_m.to_string()),
                "must be ≥ 10 m",
            );
        }
        if self.highways > 2 {
            return err(
                "highways",
                Some(self.highways.to_string()),
                "must be 0, 1 or 2",
            );
        }
        if self.amenities > 0 && self.amenity_centres == 0 {
            return err(
                "amenity_centres",
                Some("0".into()),
                "must be ≥ 1 when there are amenities",
            );
        }
        if !(self.height_mu.is_finite()
            && self.height_sigma.is_finite()
            && self.height_sigma > 0.0
            && self.height_sigma <= 3.0)
        {
            return err(
                "height_mu/height_sigma",
                None,
                "μ must be finite and σ in (0, 3]",
            );
        }
        let [a, b] = self.footprint_m;
        if !(a.is_finite() && b.is_finite() && a > 0.0 && a <= b && b <= 1000.0) {
            return err(
                "footprint_m",
                Some(format!("[{a}, {b}]")),
                "must be 0 < min ≤ max ≤ 1000 m",
            );
        }
        if self.buildings > 10_000_000 || self.amenities > 1_000_000 {
            return err(
                "buildings/amenities",
                None,
                "at most 10 000 000 buildings and 1 000 000 amenities",
            );
        }
        Ok(())
    }
}

/// A `[city.synthetic]` value out of range: `city.synthetic.KEY = VALUE: ALLOWED`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("city.synthetic.{key}{}: {allowed}", value.as_ref().map(|v| format!(" = {v}")).unwrap_or_default())]
pub struct SyntheticParamError {
    /// The key (or keys, `a/b`) under `city.synthetic.`.
    pub key: &'static str,
    /// The value as written, when one value is at fault.
    pub value: Option<String>,
    /// The allowed range.
    pub allowed: &'static str,
}

fn round_to(v: f64, step: f64) -> f64 {
    libm::round(v / step) * step
}

/// A standard normal sample (Box–Muller with libm, portable bit for bit).
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.unit_f64(); // (0, 1]
    let u2: f64 = rng.unit_f64();
    libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(2.0 * std::f64::consts::PI * u2)
}

/// Generate the city on `grid`, keeping the columns in `keep_free` (route endpoints) free of
/// buildings.
pub fn generate(grid: &GridSpec, p: &SyntheticParams, keep_free: &[(usize, usize)]) -> City {
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
    let (xm, ym) = (grid.x_m(), grid.y_m());
    let rect = |x0: f64, y0: f64, x1: f64, y1: f64| {
        MultiPolygon(vec![Rect::new((x0, y0), (x1, y1)).to_polygon()])
    };
    let districts = vec![
        District {
            name: "west".into(),
            area: rect(0.0, 0.0, xm / 2.0, ym),
            population_density_per_km2: p.west_population_density,
            traffic_density_per_km2: p.traffic_density,
            sheltering: p.sheltering,
        },
        District {
            name: "east".into(),
            area: rect(xm / 2.0, 0.0, xm, ym),
            population_density_per_km2: p.east_population_density,
            traffic_density_per_km2: p.traffic_density,
            sheltering: p.sheltering,
        },
    ];
    // Roads: an arterial grid and diagonal highways.
    let mut roads = Vec::new();
    // Arterials run along column-centroid lines so that the road mask (centroid within the
    // buffer) sees them at any cell size.
    let mut x = p.arterial_spacing_m + grid.l_xy_m / 2.0;
    while x < xm {
        roads.push(Road {
            kind: "primary".into(),
            line: LineString::from(vec![(x, 0.0), (x, ym)]),
        });
        x += p.arterial_spacing_m;
    }
    let mut y = p.arterial_spacing_m + grid.l_xy_m / 2.0;
    while y < ym {
        roads.push(Road {
            kind: "primary".into(),
            line: LineString::from(vec![(0.0, y), (xm, y)]),
        });
        y += p.arterial_spacing_m;
    }
    if p.highways >= 1 {
        let (a, b) = (rng.uniform_f64(0.05..0.45), rng.uniform_f64(0.55..0.95));
        roads.push(Road {
            kind: "motorway".into(),
            line: LineString::from(vec![
                (0.0, round_to(a * ym, 0.01)),
                (xm, round_to(b * ym, 0.01)),
            ]),
        });
    }
    if p.highways >= 2 {
        let (a, b) = (rng.uniform_f64(0.55..0.95), rng.uniform_f64(0.05..0.45));
        roads.push(Road {
            kind: "motorway".into(),
            line: LineString::from(vec![
                (round_to(a * xm, 0.01), 0.0),
                (round_to(b * xm, 0.01), ym),
            ]),
        });
    }
    // Amenity centres and amenities clustered around them.
    let centres: Vec<(f64, f64)> = (0..p.amenity_centres)
        .map(|_| {
            (
                rng.uniform_f64(0.15..0.85) * xm,
                rng.uniform_f64(0.15..0.85) * ym,
            )
        })
        .collect();
    const KINDS: [&str; 5] = ["shopping_street", "hospital", "school", "station", "square"];
    let spread = 0.066 * xm.min(ym); // 400 m on the paper's 6 km
    let amenities = (0..p.amenities)
        .map(|n| {
            let (cx, cy) = centres[n % centres.len()];
            let x = (cx + spread * normal(&mut rng)).clamp(0.0, xm);
            let y = (cy + spread * normal(&mut rng)).clamp(0.0, ym);
            Amenity {
                kind: KINDS[n % KINDS.len()].into(),
                pos: Point::new(round_to(x, 0.01), round_to(y, 0.01)),
            }
        })
        .collect();
    // Buildings: denser and taller near the centres.
    let free: Vec<(f64, f64, f64, f64)> = keep_free
        .iter()
        .map(|&(i, j)| {
            (
                i as f64 * grid.l_xy_m,
                j as f64 * grid.l_xy_m,
                (i + 1) as f64 * grid.l_xy_m,
                (j + 1) as f64 * grid.l_xy_m,
            )
        })
        .collect();
    let cluster = 0.117 * xm.min(ym); // 700 m
    let mut buildings = Vec::with_capacity(p.buildings);
    let mut attempts = 0usize;
    while buildings.len() < p.buildings && attempts < p.buildings * 20 + 100 {
        attempts += 1;
        let (x, y) = if !centres.is_empty() && rng.chance(0.6) {
            let (cx, cy) = centres[rng.index(centres.len())];
            (
                cx + cluster * normal(&mut rng),
                cy + cluster * normal(&mut rng),
            )
        } else {
            (rng.uniform_f64(0.0..xm), rng.uniform_f64(0.0..ym))
        };
        let w = rng.uniform_f64_inclusive(p.footprint_m[0]..=p.footprint_m[1]);
        let h = rng.uniform_f64_inclusive(p.footprint_m[0]..=p.footprint_m[1]);
        let (x0, y0) = (round_to(x - w / 2.0, 0.01), round_to(y - h / 2.0, 0.01));
        let (x1, y1) = (round_to(x + w / 2.0, 0.01), round_to(y + h / 2.0, 0.01));
        let z = normal(&mut rng);
        if x0 < 0.0 || y0 < 0.0 || x1 > xm || y1 > ym {
            continue;
        }
        if free
            .iter()
            .any(|&(a, b, c, d)| x0 < c && x1 > a && y0 < d && y1 > b)
        {
            continue;
        }
        let d2 = centres
            .iter()
            .map(|&(cx, cy)| (cx - x).powi(2) + (cy - y).powi(2))
            .fold(f64::INFINITY, f64::min);
        let boost = 0.3 * libm::exp(-d2 / (2.0 * (0.133 * xm.min(ym)).powi(2)));
        let height = round_to(libm::exp(p.height_mu + boost + p.height_sigma * z), 0.1).max(3.0);
        buildings.push(Building {
            footprint: rect(x0, y0, x1, y1),
            height_m: height,
        });
    }
    City {
        districts,
        defaults: DefaultDensities {
            population_density_per_km2: p.east_population_density.min(p.west_population_density),
            traffic_density_per_km2: p.traffic_density,
            sheltering: p.sheltering,
        },
        population: None,
        amenities,
        buildings,
        roads,
        no_fly: Vec::new(),
        terrain: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn grid() -> GridSpec {
        GridSpec::from_extent(6000.0, 6000.0, 100.0, 30.0, 120.0, 1024).unwrap()
    }

    #[test]
    fn paper_defaults() {
        let c = generate(&grid(), &SyntheticParams::default(), &[(0, 0), (59, 59)]);
        assert_eq!(c.amenities.len(), 30);
        assert_eq!(c.buildings.len(), 900);
        assert_eq!(c.districts.len(), 2);
        assert_eq!(c.roads.len(), 9 + 9 + 2);
        let lnh: Vec<f64> = c.buildings.iter().map(|b| b.height_m.ln()).collect();
        let mean = lnh.iter().sum::<f64>() / lnh.len() as f64;
        assert!((mean - 3.0467).abs() < 0.2, "mean ln h {mean}");
    }

    /// FNV-1a over the city's numbers printed exactly: a change means every seed's city changed
    /// (or the generator is not portable), which must be a deliberate decision.
    fn fingerprint(c: &City) -> u64 {
        let mut text = String::new();
        for b in &c.buildings {
            for p in b.footprint.0[0].exterior().0.iter() {
                text.push_str(&format!("{:?},{:?};", p.x, p.y));
            }
            text.push_str(&format!("{:?}|", b.height_m));
        }
        for a in &c.amenities {
            text.push_str(&format!("{:?},{:?},{}|", a.pos.x(), a.pos.y(), a.kind));
        }
        for r in &c.roads {
            for p in r.line.0.iter() {
                text.push_str(&format!("{:?},{:?};", p.x, p.y));
            }
        }
        text.bytes().fold(0xcbf29ce484222325u64, |h, b| {
            (h ^ b as u64).wrapping_mul(0x100000001b3)
        })
    }

    #[test]
    fn golden_fingerprint() {
        let c = generate(&grid(), &SyntheticParams::default(), &[(0, 0), (59, 59)]);
        assert_eq!(
            fingerprint(&c),
            GOLDEN,
            "synthetic city changed: fingerprint {:#x}",
            fingerprint(&c)
        );
    }

    const GOLDEN: u64 = 0x7a6d7873315d7d8;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(16))]
        #[test]
        fn deterministic_and_keeps_endpoints_free(seed in 0u64..1000, nb in 0usize..400) {
            let g = GridSpec::from_extent(2000.0, 2000.0, 100.0, 30.0, 120.0, 1024).unwrap();
            let p = SyntheticParams { seed, buildings: nb, ..Default::default() };
            let a = generate(&g, &p, &[(0, 0), (19, 19)]);
            let b = generate(&g, &p, &[(0, 0), (19, 19)]);
            prop_assert_eq!(&a, &b);
            let obs = crate::risk::build::obstacles(&g, &a, 0.0);
            prop_assert!(!obs[g.index(crate::grid::Voxel::new(0, 0, 0))]);
            prop_assert!(!obs[g.index(crate::grid::Voxel::new(19, 19, 0))]);
        }
    }
}
