//! Scenario TOML loader. Invariant: a scenario that parses has finite, in-range values, a grid
//! that fits its memory budget (computed here independently, without overflow), the grid under
//! the 120 m ceiling, and endpoints inside the grid.
#![no_main]

use libfuzzer_sys::fuzz_target;
use riskroute::grid::{BYTES_PER_VOXEL_ESTIMATE, MAX_CEILING_M};
use riskroute::scenario::{CitySource, Scenario};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let s = match Scenario::parse(text, "fuzz.toml") {
        Ok(s) => s,
        Err(e) => {
            // Errors are one line and name the source.
            let m = e.to_string();
            assert!(m.starts_with("fuzz.toml"), "{m}");
            assert!(!m.contains('\n'), "{m:?}");
            return;
        }
    };
    let o = s.origin;
    assert!(o.lat_deg.is_finite() && o.lat_deg.abs() <= 90.0, "{o:?}");
    assert!(o.lon_deg.is_finite() && o.lon_deg.abs() <= 180.0, "{o:?}");
    assert!(o.alt_m.is_finite(), "{o:?}");
    let g = s.grid;
    assert!(g.nx >= 1 && g.ny >= 1 && g.nz >= 1, "{g:?}");
    assert!(g.l_xy_m.is_finite() && g.l_xy_m > 0.0, "{g:?}");
    assert!(g.l_z_m.is_finite() && g.l_z_m > 0.0, "{g:?}");
    assert!(
        s.ceiling_m.is_finite() && s.ceiling_m > 0.0 && s.ceiling_m <= MAX_CEILING_M,
        "ceiling {}",
        s.ceiling_m
    );
    assert!(
        g.nz as f64 * g.l_z_m <= s.ceiling_m + 1e-6,
        "grid top {} above ceiling {}",
        g.nz as f64 * g.l_z_m,
        s.ceiling_m
    );
    // Memory budget, recomputed with checked arithmetic.
    let voxels = (g.nx as u128)
        .checked_mul(g.ny as u128)
        .and_then(|v| v.checked_mul(g.nz as u128))
        .expect("voxel count overflows u128 but the grid was accepted");
    let need = voxels * BYTES_PER_VOXEL_ESTIMATE;
    assert!(
        need <= s.memory_budget_mib as u128 * 1024 * 1024,
        "grid {g:?} needs {need} bytes, over the {} MiB budget",
        s.memory_budget_mib
    );
    assert!(g
        .nx
        .checked_mul(g.ny)
        .and_then(|c| c.checked_mul(g.nz))
        .is_some());
    let x = g.x_m();
    let y = g.y_m();
    assert!(x.is_finite() && y.is_finite() && x > 0.0 && y > 0.0);
    // Risk parameters.
    let r = &s.risk;
    r.weights.validate().expect("weights validated");
    for v in [
        r.property_radius_m,
        r.road_buffer_m,
        r.vertical_clearance_m,
        r.uav.mass_kg,
        r.uav.p_crash_per_h,
        r.uav.impact_area_m2,
        r.uav.drag_coefficient,
        r.uav.cruise_speed_mps,
    ] {
        assert!(v.is_finite() && v >= 0.0, "{r:?}");
    }
    assert!(r.uav.cruise_speed_mps > 0.0 && r.uav.mass_kg > 0.0);
    let d = s.defaults;
    assert!(d.population_density_per_km2.is_finite() && d.population_density_per_km2 >= 0.0);
    assert!(d.traffic_density_per_km2.is_finite() && d.traffic_density_per_km2 >= 0.0);
    assert!(d.sheltering > 0.0 && d.sheltering <= 1.0);
    match &s.city {
        CitySource::Synthetic(p) => p.validate().expect("synthetic params validated"),
        CitySource::Files(f) => {
            assert!(!f.geojson.is_empty() || f.osm_pbf.is_some());
            assert!(f.default_building_height_m.is_finite() && f.default_building_height_m > 0.0);
        }
    }
    // Endpoints resolve to voxels inside the grid.
    let (a, b) = s.route();
    for v in [a, b] {
        assert!(v.i < g.nx && v.j < g.ny && v.k < g.nz, "{v} outside {g:?}");
    }
});
