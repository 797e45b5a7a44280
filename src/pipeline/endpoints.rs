//! Where a flight starts and ends: a [`Place`] (voxel or lat/lon) resolved on the map, and the
//! check that the mission's vertical legs stand on free columns.
//!
//! The mission takes off vertically from the ground of the start column and, ending with
//! NAV_LAND, lands vertically in the goal column (src/mission/build.rs `build_mission`; the safety
//! check walks both legs through the obstacle mask, src/mission/check.rs `check_with_context`).
//! So before planning, every voxel of the start column from layer 0 up to the start's layer must
//! be free, and the same for the goal column when the mission lands there. When one is not, the
//! error names the nearest free column; with a snap radius the endpoint moves there (same layer).
//!
//! "Nearest" is by horizontal distance between column centroids; ties go to the smaller north
//! index j, then the smaller east index i (the southern, then western, column). A free column is
//! enough: whether the planner can reach it is the planner's answer (no path is its own error).

use super::context::MapContext;
use super::request::Place;
use super::PipelineError;
use crate::airspace::Airspace;
use crate::geo::LatLonAlt;
use crate::grid::{GridSpec, Voxel};
use crate::planner::Endpoint;
use crate::risk::RiskMap;
use std::fmt;

/// A resolved endpoint and how it was found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Resolved {
    /// The voxel planned from or to.
    pub voxel: Voxel,
    /// The point asked for, (lat, lon) degrees, when it was given as LAT,LON (a flag, or the
    /// scenario's `[route]`).
    pub asked_latlon: Option<(f64, f64)>,
    /// Set when the endpoint was moved to a free column.
    pub snap: Option<Snap>,
}

/// An endpoint moved to the nearest free column.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Snap {
    /// The voxel asked for (its column is not free down to the ground).
    pub from: Voxel,
    /// Horizontal distance between the two column centroids, metres.
    pub moved_m: f64,
    /// The snap radius allowed, metres.
    pub radius_m: f64,
}

/// A column free from the ground up to the endpoint's layer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeColumn {
    /// East index.
    pub i: usize,
    /// North index.
    pub j: usize,
    /// Its centroid on the ground.
    pub position: LatLonAlt,
    /// Horizontal distance from the endpoint's column centroid, metres.
    pub distance_m: f64,
}

/// An endpoint whose column is not free down to the ground.
#[derive(Debug, Clone, PartialEq)]
pub struct NotFree {
    /// Start or goal.
    pub which: Endpoint,
    /// The endpoint's voxel.
    pub voxel: Voxel,
    /// Its column centroid on the ground.
    pub position: LatLonAlt,
    /// The lowest obstacle layer in the column, at or below the endpoint's.
    pub obstacle_layer: usize,
    /// True when the endpoint's own voxel is an obstacle.
    pub in_obstacle: bool,
    /// The nearest free column (None: no column of the grid is free up to that layer).
    pub nearest: Option<FreeColumn>,
    /// The snap radius that was given (and was too small), metres.
    pub snap_m: Option<f64>,
}

impl NotFree {
    /// The message; `flag` names the command line's snap flag in the hint (None: plain words).
    pub fn message(&self, flag: Option<&str>) -> String {
        let (leg, verb) = match self.which {
            Endpoint::Start => ("the takeoff", "takes off"),
            Endpoint::Goal => ("the landing", "lands"),
        };
        let p = self.position;
        let mut s = format!(
            "{} voxel {} at lat {:.6}, lon {:.6}",
            self.which, self.voxel, p.lat_deg, p.lon_deg
        );
        if self.in_obstacle {
            s.push_str(" is an obstacle: a building or no-fly zone occupies it");
        } else {
            s.push_str(&format!(
                ": its column is not free down to the ground (obstacle at layer {})",
                self.obstacle_layer
            ));
        }
        s.push_str(&format!(", and the mission {verb} vertically there"));
        match &self.nearest {
            None => s.push_str(&format!(
                "; no column of the grid is free from the ground up to layer {}",
                self.voxel.k
            )),
            Some(n) => {
                s.push_str(&format!(
                    "; nearest free column: {:.6},{:.6}, {:.1} m away",
                    n.position.lat_deg, n.position.lon_deg, n.distance_m
                ));
                let need = snap_radius_for(n.distance_m);
                let hint = match (self.snap_m, flag) {
                    (Some(r), Some(f)) => format!("beyond {f} {r}; {f} {need} moves {leg} there"),
                    (Some(r), None) => {
                        format!("beyond the snap radius of {r} m; {need} m moves {leg} there")
                    }
                    (None, Some(f)) => format!("{f} {need} moves {leg} there"),
                    (None, None) => format!("a snap radius of {need} m moves {leg} there"),
                };
                s.push_str(&format!(" ({hint})"));
            }
        }
        s
    }
}

impl fmt::Display for NotFree {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message(None))
    }
}

/// The whole metres of snap radius that reach a column `distance_m` away.
fn snap_radius_for(distance_m: f64) -> f64 {
    (distance_m - 1e-9).ceil().max(0.0)
}

/// Resolve `place` (None: `default`) on `ctx`'s grid: a voxel is checked against the grid, a
/// lat/lon becomes the column containing it (through the map's WGS84 frame) at its layer.
pub(super) fn resolve(
    ctx: &MapContext,
    g: &GridSpec,
    which: Endpoint,
    place: Option<Place>,
    default: Voxel,
) -> Result<Resolved, PipelineError> {
    let at = |voxel, asked_latlon| Resolved {
        voxel,
        asked_latlon,
        snap: None,
    };
    match place {
        None => Ok(at(default, scenario_latlon(ctx, which))),
        Some(Place::Voxel { i, j, k }) => {
            if g.contains(i, j, k) {
                Ok(at(Voxel::new(i as usize, j as usize, k as usize), None))
            } else {
                Err(PipelineError::OutsideGrid {
                    which,
                    at: [i, j, k],
                    nx: g.nx,
                    ny: g.ny,
                    nz: g.nz,
                })
            }
        }
        Some(
            p @ Place::LatLon {
                lat_deg,
                lon_deg,
                layer,
            },
        ) => {
            let Some(geo) = ctx.geography() else {
                return Err(PipelineError::PlaceOnRawGrid { which, place: p });
            };
            let air = &geo.airspace;
            let (i, j) =
                air.column_of(lat_deg, lon_deg)
                    .map_err(|by| PipelineError::PlaceOutsideGrid {
                        which,
                        place: p,
                        by,
                        span: air.span(),
                    })?;
            if !(0..g.nz as i64).contains(&layer) {
                return Err(PipelineError::LayerOutside {
                    which,
                    layer,
                    nz: g.nz,
                });
            }
            Ok(at(
                Voxel::new(i, j, layer as usize),
                Some((lat_deg, lon_deg)),
            ))
        }
    }
}

/// The (lat, lon) a scenario's `[route]` gives for the endpoint, when it gives one.
fn scenario_latlon(ctx: &MapContext, which: Endpoint) -> Option<(f64, f64)> {
    let s = &ctx.geography()?.scenario;
    let e = match which {
        Endpoint::Start => &s.from,
        Endpoint::Goal => &s.to,
    };
    Some((e.lat?, e.lon?))
}

/// The lowest obstacle layer of column (i, j) from the ground up to layer `k` (None: free).
pub fn first_obstacle(map: &RiskMap, i: usize, j: usize, k: usize) -> Option<usize> {
    (0..=k).find(|&l| map.obstacle[map.grid.index(Voxel::new(i, j, l))])
}

/// The nearest column to (i, j) that is free from the ground up to layer `k`, within
/// `radius_m` when given: by horizontal distance between column centroids, ties to the smaller
/// j, then the smaller i. Returns (i, j, distance in metres).
pub fn nearest_free_column(
    map: &RiskMap,
    i: usize,
    j: usize,
    k: usize,
    radius_m: Option<f64>,
) -> Option<(usize, usize, f64)> {
    let g = map.grid;
    let reach = match radius_m {
        Some(r) => ((r / g.l_xy_m).floor() as usize).min(g.nx.max(g.ny)),
        None => g.nx.max(g.ny),
    };
    let mut best: Option<(u64, usize, usize)> = None;
    for jj in j.saturating_sub(reach)..=(j + reach).min(g.ny - 1) {
        for ii in i.saturating_sub(reach)..=(i + reach).min(g.nx - 1) {
            let (di, dj) = (ii.abs_diff(i) as u64, jj.abs_diff(j) as u64);
            let d2 = di * di + dj * dj;
            if best.is_some_and(|b| (d2, jj, ii) >= b) {
                continue;
            }
            if radius_m.is_some_and(|r| g.l_xy_m * (d2 as f64).sqrt() > r + 1e-9) {
                continue;
            }
            if first_obstacle(map, ii, jj, k).is_none() {
                best = Some((d2, jj, ii));
            }
        }
    }
    best.map(|(d2, jj, ii)| (ii, jj, g.l_xy_m * (d2 as f64).sqrt()))
}

/// Check that `r`'s column is free down to the ground; otherwise move it to the nearest free
/// column within `snap_m`, or refuse naming the nearest free column.
pub(super) fn vertical_leg(
    air: &Airspace,
    map: &RiskMap,
    which: Endpoint,
    r: Resolved,
    snap_m: Option<f64>,
) -> Result<Resolved, PipelineError> {
    let v = r.voxel;
    let Some(obstacle_layer) = first_obstacle(map, v.i, v.j, v.k) else {
        return Ok(r);
    };
    if let Some(radius_m) = snap_m {
        if let Some((i, j, moved_m)) = nearest_free_column(map, v.i, v.j, v.k, Some(radius_m)) {
            return Ok(Resolved {
                voxel: Voxel::new(i, j, v.k),
                snap: Some(Snap {
                    from: v,
                    moved_m,
                    radius_m,
                }),
                ..r
            });
        }
    }
    let nearest =
        nearest_free_column(map, v.i, v.j, v.k, None).map(|(i, j, distance_m)| FreeColumn {
            i,
            j,
            position: air.column_ground(i, j),
            distance_m,
        });
    Err(PipelineError::NotFree(Box::new(NotFree {
        which,
        voxel: v,
        position: air.column_ground(v.i, v.j),
        obstacle_layer,
        in_obstacle: map.obstacle[map.grid.index(v)],
        nearest,
        snap_m,
    })))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::GeoFrame;

    /// A 5 × 4 × 3 grid of 10 m cells with obstacles where `blocked` says.
    fn map(blocked: &[(usize, usize, usize)]) -> RiskMap {
        let g = GridSpec::from_extent(50.0, 40.0, 10.0, 10.0, 30.0, 64).unwrap();
        let mut cost = vec![1.0; g.len()];
        for &(i, j, k) in blocked {
            cost[g.index(Voxel::new(i, j, k))] = f64::INFINITY;
        }
        RiskMap::from_raw_costs(g, cost)
    }

    fn air(map: &RiskMap) -> Airspace {
        Airspace {
            grid: map.grid,
            frame: GeoFrame::new(LatLonAlt {
                lat_deg: 60.52,
                lon_deg: 26.93,
                alt_m: 0.0,
            }),
            ceiling_m: 30.0,
            terrain: None,
        }
    }

    #[test]
    fn a_column_is_free_when_every_voxel_up_to_the_layer_is() {
        let m = map(&[(2, 2, 0), (3, 1, 2)]);
        assert_eq!(first_obstacle(&m, 2, 2, 2), Some(0));
        assert_eq!(first_obstacle(&m, 3, 1, 1), None, "the obstacle is above");
        assert_eq!(first_obstacle(&m, 3, 1, 2), Some(2));
    }

    /// Distances between column centroids; the tie between (1, 2) and (3, 2), both 10 m from
    /// (2, 2), and (2, 1) and (2, 3): the smaller j wins, then the smaller i.
    #[test]
    fn the_nearest_free_column_and_its_ties() {
        let m = map(&[(2, 2, 0)]);
        assert_eq!(nearest_free_column(&m, 2, 2, 0, None), Some((2, 1, 10.0)));
        let m = map(&[(2, 2, 0), (2, 1, 0)]);
        assert_eq!(nearest_free_column(&m, 2, 2, 0, None), Some((1, 2, 10.0)));
        let m = map(&[(2, 2, 0), (2, 1, 0), (1, 2, 0), (3, 2, 0), (2, 3, 0)]);
        let (i, j, d) = nearest_free_column(&m, 2, 2, 0, None).unwrap();
        assert_eq!((i, j), (1, 1));
        assert!((d - 200f64.sqrt()).abs() < 1e-12);
        assert_eq!(nearest_free_column(&m, 2, 2, 0, Some(14.0)), None);
        assert_eq!(
            nearest_free_column(&m, 2, 2, 0, Some(14.2)),
            Some((1, 1, d))
        );
        // Nothing free up to layer 0 anywhere.
        let all: Vec<_> = (0..5)
            .flat_map(|i| (0..4).map(move |j| (i, j, 0)))
            .collect();
        assert_eq!(nearest_free_column(&map(&all), 2, 2, 0, None), None);
    }

    #[test]
    fn a_blocked_endpoint_moves_within_the_radius_or_is_refused() {
        let m = map(&[(4, 3, 0), (4, 3, 1), (3, 3, 0)]);
        let a = air(&m);
        let r = Resolved {
            voxel: Voxel::new(4, 3, 1),
            asked_latlon: None,
            snap: None,
        };
        let moved = vertical_leg(&a, &m, Endpoint::Goal, r, Some(10.0)).unwrap();
        assert_eq!(moved.voxel, Voxel::new(4, 2, 1), "same layer, next column");
        assert_eq!(
            moved.snap,
            Some(Snap {
                from: Voxel::new(4, 3, 1),
                moved_m: 10.0,
                radius_m: 10.0
            })
        );
        // A free column is left alone.
        let free = Resolved {
            voxel: Voxel::new(0, 0, 2),
            ..r
        };
        assert_eq!(
            vertical_leg(&a, &m, Endpoint::Start, free, None).unwrap(),
            free
        );
        let e = vertical_leg(&a, &m, Endpoint::Goal, r, Some(9.0)).unwrap_err();
        let PipelineError::NotFree(nf) = &e else {
            panic!("{e}")
        };
        assert_eq!((nf.obstacle_layer, nf.nearest.unwrap().i), (0, 4));
        let msg = e.to_string();
        assert!(
            msg.starts_with("goal voxel (4, 3, 1) at lat 60.52")
                && msg.contains("is an obstacle: a building or no-fly zone occupies it, and the mission lands vertically there")
                && msg.contains(
                    "10.0 m away (beyond the snap radius of 9 m; 10 m moves the landing there)"
                ),
            "{msg}"
        );
        assert_eq!(e.kind(), crate::pipeline::ErrorKind::NoPlan);
        let p = nf.nearest.unwrap().position;
        assert_eq!(a.column_of(p.lat_deg, p.lon_deg), Ok((4, 2)));
        assert!(nf
            .message(Some("--snap-m"))
            .ends_with("(beyond --snap-m 9; --snap-m 10 moves the landing there)"));
        // Free itself, over a blocked voxel: the column is what is refused.
        let over = Resolved {
            voxel: Voxel::new(3, 3, 1),
            ..r
        };
        let e = vertical_leg(&a, &m, Endpoint::Start, over, None).unwrap_err();
        assert!(
            e.to_string().contains(": its column is not free down to the ground (obstacle at layer 0), and the mission takes off vertically there; nearest free column"),
            "{e}"
        );
        let none = NotFree {
            snap_m: None,
            ..(**nf).clone()
        };
        assert!(none
            .message(Some("--snap-m"))
            .ends_with("10.0 m away (--snap-m 10 moves the landing there)"));
    }

    #[test]
    fn snap_radius_rounds_up_to_whole_metres() {
        assert_eq!(snap_radius_for(10.0), 10.0);
        assert_eq!(snap_radius_for(14.142), 15.0);
        assert_eq!(snap_radius_for(0.0), 0.0);
    }
}
