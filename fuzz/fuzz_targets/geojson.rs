//! GeoJSON city loader. Invariant: a loaded city has finite coordinates, finite non-negative
//! building heights, densities in range, and no-fly bands with floor < ceiling; and a small risk
//! map built from it has finite non-negative costs (+inf exactly at obstacles).
#![no_main]

use geo::CoordsIter;
use libfuzzer_sys::fuzz_target;
use riskroute::airspace::Airspace;
use riskroute::city::geojson_in::load_geojson;
use riskroute::city::DefaultDensities;
use riskroute::geo::{GeoFrame, LatLonAlt};
use riskroute::grid::GridSpec;
use riskroute::risk::build::{build_risk_map, RiskParams};

fn finite<'a>(cs: impl Iterator<Item = geo::Coord<f64>> + 'a) -> bool {
    let mut ok = true;
    for c in cs {
        ok &= c.x.is_finite() && c.y.is_finite();
    }
    ok
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let frame = GeoFrame::new(LatLonAlt {
        lat_deg: 1.27,
        lon_deg: 103.8,
        alt_m: 0.0,
    });
    let mut parts = match load_geojson(text, &frame, 10.0, "fuzz.geojson") {
        Ok(p) => p,
        Err(e) => {
            let m = e.chain_message();
            assert!(m.starts_with("fuzz.geojson"), "{m}");
            assert!(!m.contains('\n'), "{m:?}");
            return;
        }
    };
    for b in &parts.buildings {
        assert!(finite(b.footprint.coords_iter()), "{b:?}");
        assert!(b.height_m.is_finite() && b.height_m >= 0.0, "{b:?}");
    }
    for d in &parts.districts {
        assert!(finite(d.area.coords_iter()), "{d:?}");
        assert!(d.population_density_per_km2.is_finite() && d.population_density_per_km2 >= 0.0);
        assert!(d.traffic_density_per_km2.is_finite() && d.traffic_density_per_km2 >= 0.0);
        assert!(d.sheltering > 0.0 && d.sheltering <= 1.0, "{d:?}");
    }
    for a in &parts.amenities {
        assert!(a.pos.x().is_finite() && a.pos.y().is_finite(), "{a:?}");
    }
    for r in &parts.roads {
        assert!(finite(r.line.coords_iter()) && r.line.0.len() >= 2, "{r:?}");
    }
    for z in &parts.no_fly {
        assert!(finite(z.area.coords_iter()), "{z:?}");
        for v in [z.floor_m, z.ceiling_m].into_iter().flatten() {
            assert!(v.is_finite() && v >= 0.0, "{z:?}");
        }
        if let (Some(a), Some(b)) = (z.floor_m, z.ceiling_m) {
            assert!(a < b, "{z:?}");
        }
    }
    // A small risk map over whatever survived the clip to a 1 km grid.
    parts.clip_to_grid(1000.0, 1000.0, 1000.0);
    let grid = GridSpec::from_extent(1000.0, 1000.0, 100.0, 30.0, 120.0, 64).unwrap();
    let city = parts.into_city(
        DefaultDensities {
            population_density_per_km2: 5000.0,
            traffic_density_per_km2: 1000.0,
            sheltering: 0.5,
        },
        None,
    );
    let air = Airspace {
        grid,
        frame,
        ceiling_m: 120.0,
        terrain: None,
    };
    let map = build_risk_map(&air, &city, &RiskParams::default());
    for (idx, &c) in map.total.iter().enumerate() {
        if map.obstacle[idx] {
            assert_eq!(c, f64::INFINITY);
        } else {
            assert!(c.is_finite() && c >= 0.0, "voxel {idx}: cost {c}");
        }
    }
});
