//! The safety checker's verdict on the plan's mission, as the report states it: the mission of
//! `NAME.plan` is run through [`check_mission`] again when the report is built, with as much
//! context as the plan folder carries.

use super::inputs::PlanFolder;
use crate::airspace::Airspace;
use crate::mission::check::{check_mission, CheckContext};
use serde::Serialize;

/// What the checker was run on and what it found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SafetyOutcome {
    /// No violation.
    pub passed: bool,
    /// What was checked, one sentence each.
    pub checked: Vec<String>,
    /// What could not be checked from the folder, and why.
    pub not_checked: Vec<String>,
    /// Each violation, one line each (`item 5 (NAV_WAYPOINT): …`).
    pub violations: Vec<String>,
}

/// Run the checker on the folder's mission. Flat ground (no terrain raster in the scenario):
/// with the airspace rebuilt from `risk.json` and the obstacle voxels of `risk.npy`, the same
/// context `plan` used. With terrain: the raster is not part of the plan folder, so the check
/// runs without context (structure, ceiling in the mission's own frame, fence), and says so.
pub fn check(f: &PlanFolder) -> SafetyOutcome {
    let mut checked = vec![
        "structure: takeoff first, land or RTL last, frames, finite numbers, a ceiling ≤ 120 m"
            .to_string(),
        format!(
            "geofence: every item inside the inclusion polygon and outside the {} exclusion zone(s), no leg through an exclusion zone",
            f.mission.fence.iter().filter(|p| !p.inclusion).count()
        ),
    ];
    let mut not_checked = Vec::new();
    let airspace = Airspace {
        grid: f.risk.grid(),
        frame: f.risk.frame(),
        ceiling_m: f.risk.ceiling_m,
        terrain: None,
    };
    let ctx = CheckContext {
        airspace: &airspace,
        obstacles: Some(&f.arrays.obstacle),
    };
    let result = if f.risk.city.terrain {
        checked.push(format!(
            "ceiling: every item's altitude within {} m in the mission's {} frame",
            f.mission.ceiling_m,
            f.mission.frame.name()
        ));
        not_checked.push(
            "height above the terrain along every leg and the obstacle voxels: the scenario has a terrain raster, which the plan folder does not carry (plan checked both when it wrote the mission)"
                .to_string(),
        );
        check_mission(&f.mission, None)
    } else {
        checked.push(format!(
            "ceiling: every item and every leg within {} m above the (flat) ground, none below it",
            f.mission.ceiling_m
        ));
        checked.push(
            "obstacles: no leg enters an obstacle voxel of the risk map (buildings, no-fly zones)"
                .to_string(),
        );
        check_mission(&f.mission, Some(&ctx))
    };
    let violations: Vec<String> = match result {
        Ok(()) => Vec::new(),
        Err(v) => v.iter().map(ToString::to_string).collect(),
    };
    SafetyOutcome {
        passed: violations.is_empty(),
        checked,
        not_checked,
        violations,
    }
}
