//! From a voxel path to the waypoints flown (SPEC §7, issue 11 point 6).
//!
//! [`Simplify::LineOfSight`] (the default) gives the **fewest waypoints** among the
//! simplifications whose waypoints are turn points of the voxel path (the collinear waypoints)
//! and whose every leg is a qualifying shortcut: the shortest path, in legs, of the visibility
//! DAG over the turn points, where `p → q` is an edge when
//!
//! 1. **clear** ([`shortcut_ok`]): every voxel whose closed box the leg touches is free and in
//!    the grid (edges and corners count), the leg stays under the ceiling above the lowest ground
//!    and above the highest ground of every column it crosses, and outside every no-fly polygon
//!    within its height band;
//! 2. **no riskier voxel**: every voxel it touches has C_total ≤ the per-voxel cap (default: the
//!    highest C_total on the voxel path, so no leg flies through a voxel riskier than one the
//!    planner chose);
//! 3. **risk budget**: the leg's risk (Σ C_total of the voxels whose interior it enters, its start
//!    voxel excluded) is at most `(1 + max_risk_increase)` × the risk of the planner's straight
//!    runs it replaces, measured the same way. On flat ground and in the terrain-following frame a
//!    run enters exactly its own voxels, so, summed over the legs, the flown risk index
//!    ([`flown_risk`](super::flown_risk)) is at most `(1 + max_risk_increase)` × the voxel path's
//!    risk index: the documented tolerance (default [`DEFAULT_MAX_RISK_INCREASE`], 10 %). Over
//!    terrain in the relative and AMSL frames the runs themselves, flown as straight AMSL lines,
//!    can clip voxels of other layers; the bound is then against the collinear flight's legs
//!    (start voxel plus the runs' risks). A leg's own risk is counted with multiplicity where the
//!    walk reports a voxel twice, which can only make the test stricter.
//!
//! Consecutive turn points are always an edge (the planner's own straight run), so a solution
//! always exists; among the solutions with the fewest legs the one with the lowest summed leg
//! risk is kept (ties: the earliest predecessor). Why the exact DAG rather than the greedy
//! "farthest visible point next": visibility along a path is not monotone (a point can see a far
//! point but not a nearer one past an obstacle), and then greedy can need more waypoints; the DAG
//! gives the minimum for the same rules. The edges of all `O(m²)` pairs of the `m` turn points
//! are tested in parallel (rayon), each walk stopping at its first failure; results are
//! identical for any thread count.

use super::traverse::{
    centroid_point, for_each_flat, for_each_open_flat, for_each_touch, SegPoint, Touch, Touched,
    Vertical,
};
use crate::airspace::Airspace;
use crate::city::NoFlyZone;
use crate::grid::Voxel;
use crate::mission::clearance::{segment_height_extremes_agl, segment_hits_no_fly};
use crate::risk::map::RiskMap;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;

/// Default of [`Simplify::LineOfSight::max_risk_increase`]: the flown risk index may exceed the
/// voxel path's by at most 10 %.
pub const DEFAULT_MAX_RISK_INCREASE: f64 = 0.10;

/// How a voxel path is reduced to waypoints (`--simplify`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum Simplify {
    /// Every voxel centroid is a waypoint.
    None,
    /// Drop centroids where the direction of travel does not change.
    Collinear,
    /// The fewest waypoints whose legs are clear, touch no voxel above the per-voxel cap and keep
    /// the flown risk index within `max_risk_increase` of the voxel path's (module docs). The
    /// default.
    LineOfSight {
        /// Per-voxel bound on C_total for every voxel a leg touches; None = the highest C_total
        /// on the voxel path ([`path_max_risk`](super::path_max_risk)).
        risk_tolerance: Option<f64>,
        /// Allowed relative increase of the flown risk index over the voxel path's (0.1 = 10 %).
        max_risk_increase: f64,
    },
}

impl Default for Simplify {
    fn default() -> Self {
        Simplify::LineOfSight {
            risk_tolerance: None,
            max_risk_increase: DEFAULT_MAX_RISK_INCREASE,
        }
    }
}

/// Errors of the simplification.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimplifyError {
    /// The per-voxel tolerance is not a number ≥ 0.
    #[error("line-of-sight risk tolerance must be a number ≥ 0, got {0}")]
    BadTolerance(f64),
    /// The allowed risk increase is not a finite number ≥ 0.
    #[error("line-of-sight maximum risk increase must be a finite number ≥ 0 (a fraction, 0.1 = 10 %), got {0}")]
    BadRiskIncrease(f64),
}

/// True when the leg `a → b` between two voxel centroids is clear and touches no voxel with
/// C_total above `tolerance` (rules 1 and 2 of the module docs).
pub fn shortcut_ok(
    air: &Airspace,
    map: &RiskMap,
    zones: &[NoFlyZone],
    a: Voxel,
    b: Voxel,
    vertical: Vertical,
    tolerance: f64,
) -> bool {
    let (pa, pb) = (
        centroid_point(air, a, vertical),
        centroid_point(air, b, vertical),
    );
    voxels_clear(air, map, pa, pb, vertical, tolerance)
        && clear_of_ceiling_and_zones(air, zones, pa, pb, vertical)
}

/// Rule 1's voxel test and rule 2 on every voxel whose closed box the leg `pa → pb` touches (the
/// float walk: any ground), and the leg stays inside the grid.
fn voxels_clear(
    air: &Airspace,
    map: &RiskMap,
    pa: SegPoint,
    pb: SegPoint,
    vertical: Vertical,
    tolerance: f64,
) -> bool {
    let blocked = for_each_touch(air, pa, pb, vertical, Touch::Closed, |t| match t {
        Touched::Voxel(v) if !unsafe_voxel(map, v, tolerance) => ControlFlow::Continue(()),
        _ => ControlFlow::Break(()),
    });
    blocked.is_continue()
}

/// Rule 1's voxel test and rule 2: the voxel is an obstacle or its C_total is not a number ≤
/// `tolerance`. An obstacle's C_total is +inf (every [`RiskMap`] constructor writes it so), so
/// the cost alone decides: the obstacle mask, a second array, is not read on the walks.
#[inline]
fn unsafe_voxel(map: &RiskMap, v: Voxel, tolerance: f64) -> bool {
    safe_cost(map, v, tolerance).is_none()
}

/// The voxel's C_total when [`unsafe_voxel`] passes it (one read of the cost array).
#[inline]
fn safe_cost(map: &RiskMap, v: Voxel, tolerance: f64) -> Option<f64> {
    let c = map.cost(v);
    debug_assert!(
        !map.is_obstacle(v) || c == f64::INFINITY,
        "obstacle {v:?} costs {c}"
    );
    (c.is_finite() && c <= tolerance).then_some(c)
}

/// The rest of rule 1: the leg `pa → pb` stays under the ceiling, above the ground, and outside
/// every no-fly polygon within its height band.
fn clear_of_ceiling_and_zones(
    air: &Airspace,
    zones: &[NoFlyZone],
    pa: SegPoint,
    pb: SegPoint,
    vertical: Vertical,
) -> bool {
    let (hmax, hmin) = segment_height_extremes_agl(air, pa, pb, vertical);
    if hmax > air.ceiling_m || (vertical == Vertical::Amsl && hmin < 0.0) {
        return false;
    }
    segment_hits_no_fly(air, zones, pa, pb, vertical).is_none()
}

/// When a leg's walk may stop on its risk so far (`sum`, which only grows): over the budget
/// (rule 3), or, in the DAG, once `base + sum` is no lower than `beat` (the best way into the
/// leg's end found so far, `base` the risk of the way to its start): adding the rest of the leg
/// (≥ 0, and float addition is monotone) cannot make it lower, so it cannot win.
#[derive(Debug, Clone, Copy)]
struct Stop {
    budget: f64,
    base: f64,
    beat: Option<f64>,
}

impl Stop {
    /// Stop over `budget` only.
    fn budget(budget: f64) -> Stop {
        Stop {
            budget,
            base: 0.0,
            beat: None,
        }
    }

    #[inline]
    fn reached(&self, sum: f64) -> bool {
        sum.is_nan() || sum > self.budget || self.beat.is_some_and(|b| self.base + sum >= b)
    }
}

/// Rules 1 (its voxel test) to 3 for the leg between the centroids of `a` and `b` on flat ground,
/// in one integer walk ([`for_each_flat`]): None as soon as a voxel whose closed box it touches
/// fails [`unsafe_voxel`] or its risk (what [`leg_risk`] sums, over the entered voxels in the same
/// order, so bit for bit) reaches `stop`; else the risk.
fn flat_leg_risk(map: &RiskMap, (a, b): (Voxel, Voxel), stop: Stop, tolerance: f64) -> Option<f64> {
    let mut sum = 0.0;
    let r = for_each_flat(a, b, |v, entered| {
        let Some(c) = safe_cost(map, v, tolerance) else {
            return ControlFlow::Break(());
        };
        if entered && v != a {
            sum += c;
            if stop.reached(sum) {
                return ControlFlow::Break(());
            }
        }
        ControlFlow::Continue(())
    });
    r.is_continue().then_some(sum)
}

/// Σ C_total over the voxels whose interior the leg between the centroids of `a` and `b` enters
/// (`pa`, `pb`: those centroids in the `vertical` frame), `a` excluded (counted with multiplicity
/// where the walk repeats a voxel), or None as soon as it exceeds `stop`'s budget. On flat ground the
/// voxels come from the integer walk [`for_each_open_flat`], which reports exactly the float
/// walk's sequence (its docs), so the sum is the same bit for bit. None also as soon as the sum
/// reaches `stop`'s other limit ([`Stop`]).
#[allow(clippy::too_many_arguments)]
fn leg_risk(
    air: &Airspace,
    map: &RiskMap,
    (a, b): (Voxel, Voxel),
    pa: SegPoint,
    pb: SegPoint,
    vertical: Vertical,
    stop: Stop,
) -> Option<f64> {
    let mut sum = 0.0;
    let mut add = |v: Voxel| {
        if v != a {
            sum += map.cost(v);
            // NaN (never: costs are finite here) would also stop.
            if stop.reached(sum) {
                return ControlFlow::Break(());
            }
        }
        ControlFlow::Continue(())
    };
    let r = if air.terrain.is_none() {
        for_each_open_flat(a, b, add)
    } else {
        for_each_touch(air, pa, pb, vertical, Touch::Open, |t| match t {
            Touched::Voxel(v) => add(v),
            _ => ControlFlow::Continue(()),
        })
    };
    r.is_continue().then_some(sum)
}

/// Drop the points of `pts` where the direction does not change (integer voxel differences
/// parallel and pointing the same way). Start and end are kept.
pub fn drop_collinear(pts: &[Voxel]) -> Vec<Voxel> {
    turn_points(pts).into_iter().map(|n| pts[n]).collect()
}

/// Indices into `pts` of the points [`drop_collinear`] keeps.
fn turn_points(pts: &[Voxel]) -> Vec<usize> {
    let d = |a: Voxel, b: Voxel| {
        [
            b.i as i64 - a.i as i64,
            b.j as i64 - a.j as i64,
            b.k as i64 - a.k as i64,
        ]
    };
    let mut out: Vec<usize> = Vec::with_capacity(pts.len());
    for (n, &p) in pts.iter().enumerate() {
        if out.last().is_some_and(|&l| pts[l] == p) {
            continue;
        }
        if out.len() >= 2 {
            let (a, b) = (pts[out[out.len() - 2]], pts[out[out.len() - 1]]);
            let (u, v) = (d(a, b), d(b, p));
            let cross = [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ];
            let dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
            if cross == [0, 0, 0] && dot > 0 {
                out.pop();
            }
        }
        out.push(n);
    }
    out
}

/// Check the settings of `how` (what [`simplify`] refuses before looking at a path).
pub fn check(how: Simplify) -> Result<(), SimplifyError> {
    if let Simplify::LineOfSight {
        risk_tolerance,
        max_risk_increase,
    } = how
    {
        if let Some(t) = risk_tolerance.filter(|t| t.is_nan() || *t < 0.0) {
            return Err(SimplifyError::BadTolerance(t));
        }
        if !(max_risk_increase.is_finite() && max_risk_increase >= 0.0) {
            return Err(SimplifyError::BadRiskIncrease(max_risk_increase));
        }
    }
    Ok(())
}

/// Reduce a voxel path to waypoints: voxel centroids, a subsequence of `path` with its start and
/// end (module docs for [`Simplify::LineOfSight`]).
pub fn simplify(
    air: &Airspace,
    map: &RiskMap,
    zones: &[NoFlyZone],
    path: &[Voxel],
    how: Simplify,
    vertical: Vertical,
) -> Result<Vec<Voxel>, SimplifyError> {
    match how {
        Simplify::None => Ok(path.to_vec()),
        Simplify::Collinear => Ok(drop_collinear(path)),
        Simplify::LineOfSight {
            risk_tolerance,
            max_risk_increase,
        } => {
            check(how)?;
            let tol = risk_tolerance.unwrap_or_else(|| super::path_max_risk(map, path));
            Ok(fewest_legs(
                air,
                map,
                zones,
                path,
                vertical,
                tol,
                1.0 + max_risk_increase,
            ))
        }
    }
}

/// The shortest path in legs of the visibility DAG over the turn points (module docs), found
/// layer by layer: layer `n + 1` is the turn points not in an earlier layer that a point of layer
/// `n` sees. This is what relaxing every edge of the DAG in index order gives, for every label
/// that matters, without testing the edges that cannot change one:
/// - a point's label (fewest legs, then lowest summed leg risk, then earliest predecessor) comes
///   from the points one layer before it, in index order; an edge into a point of the same or an
///   earlier layer gives more legs, so it is never tested;
/// - the goal is tried first in each layer: once a layer reaches it, its label is final and the
///   other points of the next layer are not needed;
/// - a leg's walk stops once its risk cannot beat the best way into its end found so far
///   ([`Stop`]).
///
/// Held to the full DAG by `layers_are_the_full_dag` (random paths, costs and obstacles, bit for
/// bit). Each layer's points are labelled in parallel, each from its own sequence of legs, so
/// results are identical for any thread count.
fn fewest_legs(
    air: &Airspace,
    map: &RiskMap,
    zones: &[NoFlyZone],
    path: &[Voxel],
    vertical: Vertical,
    tol: f64,
    factor: f64,
) -> Vec<Voxel> {
    let legs = Legs::new(air, map, zones, path, vertical, tol, factor);
    let m = legs.turns.len();
    if m <= 2 {
        return legs.turns.iter().map(|&n| path[n]).collect();
    }
    let goal = m - 1;
    // (legs, summed leg risk, predecessor); legs = usize::MAX: not labelled yet.
    let mut best: Vec<Label> = vec![(usize::MAX, f64::INFINITY, usize::MAX); m];
    best[0] = (0, 0.0, 0);
    let mut layer = vec![0];
    for n in 1.. {
        if let Some((risk, p)) = legs.best_into(&layer, &best, goal) {
            best[goal] = (n, risk, p);
            break;
        }
        let open: Vec<usize> = (layer[0] + 1..goal)
            .filter(|&q| best[q].0 == usize::MAX)
            .collect();
        let found: Vec<(usize, Option<(f64, usize)>)> = open
            .into_par_iter()
            .map(|q| (q, legs.best_into(&layer, &best, q)))
            .collect();
        layer.clear();
        for (q, label) in found {
            if let Some((risk, p)) = label {
                best[q] = (n, risk, p);
                layer.push(q);
            }
        }
        // The lowest unlabelled point's predecessor is labelled, so some layer reaches it.
        assert!(!layer.is_empty(), "every turn point is reachable");
    }
    let mut idx = vec![goal];
    let mut q = goal;
    while q != 0 {
        q = best[q].2;
        idx.push(q);
    }
    idx.reverse();
    idx.into_iter().map(|t| path[legs.turns[t]]).collect()
}

/// A turn point's label in the DAG: (legs, summed leg risk, predecessor).
type Label = (usize, f64, usize);

/// The legs between turn points of one path and their rules (module docs).
struct Legs<'a> {
    air: &'a Airspace,
    map: &'a RiskMap,
    zones: &'a [NoFlyZone],
    path: &'a [Voxel],
    vertical: Vertical,
    /// Per-voxel cap on C_total.
    tol: f64,
    /// 1 + the allowed relative risk increase.
    factor: f64,
    /// Indices into `path` of the turn points.
    turns: Vec<usize>,
    /// Their centroids.
    points: Vec<SegPoint>,
    /// `prefix[r]` = Σ of the risks of the planner's runs (legs between consecutive turn points)
    /// before turn point `r`.
    prefix: Vec<f64>,
}

impl<'a> Legs<'a> {
    fn new(
        air: &'a Airspace,
        map: &'a RiskMap,
        zones: &'a [NoFlyZone],
        path: &'a [Voxel],
        vertical: Vertical,
        tol: f64,
        factor: f64,
    ) -> Legs<'a> {
        let turns = turn_points(path);
        let points: Vec<SegPoint> = turns
            .iter()
            .map(|&n| centroid_point(air, path[n], vertical))
            .collect();
        // Each run's risk as flown: its voxels on flat ground and in the terrain frame; over
        // terrain in the AMSL frames the straight line between the centroids can clip other
        // layers, and pays for them.
        let mut prefix = Vec::with_capacity(turns.len());
        prefix.push(0.0f64);
        for r in 0..turns.len().saturating_sub(1) {
            let run = leg_risk(
                air,
                map,
                (path[turns[r]], path[turns[r + 1]]),
                points[r],
                points[r + 1],
                vertical,
                Stop::budget(f64::INFINITY),
            )
            .unwrap_or(f64::INFINITY);
            prefix.push(prefix[r] + run);
        }
        Legs {
            air,
            map,
            zones,
            path,
            vertical,
            tol,
            factor,
            points,
            turns,
            prefix,
        }
    }

    /// Risk of the planner's runs from turn point `p` to turn point `q`, as flown.
    fn replaced(&self, p: usize, q: usize) -> f64 {
        self.prefix[q] - self.prefix[p]
    }

    /// The best way into turn point `q` from the points of `layer` (ascending) before it, with
    /// their labels in `best`: the lowest `best[p].1 + leg risk`, the earliest `p` on ties (the
    /// first edge found is taken whatever its risk, as relaxing in index order does). None when
    /// no point of `layer` sees `q`.
    fn best_into(&self, layer: &[usize], best: &[Label], q: usize) -> Option<(f64, usize)> {
        let mut found: Option<(f64, usize)> = None;
        for &p in layer.iter().take_while(|&&p| p < q) {
            let base = best[p].1;
            let beat = found.map(|f| f.0);
            if let Some(r) = self.leg_within(p, q, base, beat) {
                let cand = base + r;
                if beat.is_none_or(|b| cand < b) {
                    found = Some((cand, p));
                }
            }
        }
        found
    }

    /// The leg from turn point `p` to turn point `q > p`: its risk when it is an edge of the DAG,
    /// None otherwise. Consecutive turn points are the planner's own straight run.
    #[cfg(test)]
    fn leg(&self, p: usize, q: usize) -> Option<f64> {
        self.leg_within(p, q, 0.0, None)
    }

    /// [`Self::leg`], or None as soon as its walk finds that `base` + its risk is no lower than
    /// `beat` ([`Stop`]).
    fn leg_within(&self, p: usize, q: usize, base: f64, beat: Option<f64>) -> Option<f64> {
        if q == p + 1 {
            return Some(self.replaced(p, q));
        }
        let (a, b) = (self.path[self.turns[p]], self.path[self.turns[q]]);
        let (pa, pb) = (self.points[p], self.points[q]);
        let stop = Stop {
            budget: self.factor * self.replaced(p, q),
            base,
            beat,
        };
        let risk = if self.air.terrain.is_none() {
            // One walk for the budget and the voxels: the leg's first failure ends it.
            flat_leg_risk(self.map, (a, b), stop, self.tol)?
        } else {
            let risk = leg_risk(self.air, self.map, (a, b), pa, pb, self.vertical, stop)?;
            voxels_clear(self.air, self.map, pa, pb, self.vertical, self.tol).then_some(risk)?
        };
        clear_of_ceiling_and_zones(self.air, self.zones, pa, pb, self.vertical).then_some(risk)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::waypoints::traverse::tests::{flat_airspace, seg};
    use crate::waypoints::{flown_risk, path_max_risk, voxel_path_risk};
    use geo::Polygon;

    pub(crate) fn map_with(
        air: &Airspace,
        obstacles: &[Voxel],
        cost: impl Fn(Voxel) -> f64,
    ) -> RiskMap {
        let g = air.grid;
        let costs: Vec<f64> = (0..g.len())
            .map(|idx| {
                if obstacles.contains(&g.voxel(idx)) {
                    f64::INFINITY
                } else {
                    cost(g.voxel(idx))
                }
            })
            .collect();
        RiskMap::from_raw_costs(g, costs)
    }

    fn los(tol: Option<f64>, inc: f64) -> Simplify {
        Simplify::LineOfSight {
            risk_tolerance: tol,
            max_risk_increase: inc,
        }
    }

    #[test]
    fn collinear_drops_straight_runs_only() {
        let p: Vec<Voxel> = [
            (0, 0, 0),
            (1, 0, 0),
            (2, 0, 0),
            (3, 1, 0),
            (4, 2, 0),
            (4, 2, 1),
        ]
        .iter()
        .map(|&(i, j, k)| Voxel::new(i, j, k))
        .collect();
        assert_eq!(drop_collinear(&p), vec![p[0], p[2], p[4], p[5]]);
    }

    #[test]
    fn line_of_sight_goes_straight_in_the_open_and_around_a_wall() {
        let air = flat_airspace(10, 10, 2, 100.0, 30.0);
        let map = map_with(&air, &[], |_| 0.1);
        let path: Vec<Voxel> = (0..10).map(|i| Voxel::new(i, i.min(5), 0)).collect();
        // Straight from (0,0) to (9,5): 14 voxels entered against the path's 9, +55 %.
        let w = simplify(
            &air,
            &map,
            &[],
            &path,
            los(Some(0.1), 1.0),
            Vertical::AboveGround,
        )
        .unwrap();
        assert_eq!(w, vec![path[0], path[9]]);
        // Within 10 %: no shortcut over the whole path, but fewer points than collinear ones are
        // not possible here either (two turn points only), so the collinear waypoints.
        let w = simplify(
            &air,
            &map,
            &[],
            &path,
            los(None, 0.1),
            Vertical::AboveGround,
        )
        .unwrap();
        assert_eq!(w, drop_collinear(&path));
        // Tolerance below the costs: nothing is shortened beyond collinear.
        let w = simplify(
            &air,
            &map,
            &[],
            &path,
            los(Some(0.05), 1.0),
            Vertical::AboveGround,
        )
        .unwrap();
        assert_eq!(w, drop_collinear(&path));
        // An obstacle exactly on the straight line.
        let map = map_with(&air, &[Voxel::new(4, 2, 0)], |_| 0.1);
        let w = simplify(
            &air,
            &map,
            &[],
            &path,
            los(Some(1.0), 1.0),
            Vertical::AboveGround,
        )
        .unwrap();
        assert!(w.len() > 2);
        for s in w.windows(2) {
            assert!(!seg(&air, s[0], s[1], Touch::Closed).contains(&Voxel::new(4, 2, 0)));
        }
    }

    /// A leg passing exactly over an obstacle's corner is not a shortcut (closed boxes).
    #[test]
    fn a_leg_over_an_obstacle_corner_is_refused() {
        let air = flat_airspace(6, 6, 1, 100.0, 30.0);
        // Obstacle (2, 1): the leg (1, 0) → (3, 2) passes exactly over its corner at (2, 1)…
        // through the point (250, 150), the corner shared by (1..2, 0..1) and (2, 1).
        let map = map_with(&air, &[Voxel::new(2, 1, 0)], |_| 0.1);
        assert!(!shortcut_ok(
            &air,
            &map,
            &[],
            Voxel::new(1, 0, 0),
            Voxel::new(3, 2, 0),
            Vertical::AboveGround,
            1.0
        ));
        let free = map_with(&air, &[], |_| 0.1);
        assert!(shortcut_ok(
            &air,
            &free,
            &[],
            Voxel::new(1, 0, 0),
            Voxel::new(3, 2, 0),
            Vertical::AboveGround,
            1.0
        ));
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 1000, ..Default::default() })]
        /// On flat ground the one-walk leg test is the float walks' two tests (the risk budget
        /// over the open walk, then every closed-touched voxel): the same verdict and, when it
        /// passes, the same risk bit for bit.
        #[test]
        fn flat_leg_is_the_two_walks(
            (nx, ny, nz) in (1usize..30, 1usize..30, 1usize..8),
            cells in proptest::sample::select(vec![(10.0, 10.0), (7.3, 2.9), (100.0, 30.0)]),
            seed in 0u64..1000,
            blocked in 0u64..8,
            ends in proptest::collection::vec((0f64..1.0, 0f64..1.0, 0f64..1.0), 2),
            limit_scale in 0f64..2.0,
            tol in proptest::sample::select(vec![0.3, 0.6, 0.9, f64::INFINITY]),
            amsl in proptest::bool::ANY,
        ) {
            let air = flat_airspace(nx, ny, nz, cells.0, cells.1);
            let vox = |(x, y, z): (f64, f64, f64)| Voxel::new(
                (x * nx as f64) as usize, (y * ny as f64) as usize, (z * nz as f64) as usize);
            let (a, b) = (vox(ends[0]), vox(ends[1]));
            // Costs in (0, 1) and about one voxel in 40 an obstacle (never an endpoint), from a
            // hash of the voxel and the seed.
            let h = |v: Voxel| {
                let x = (v.i as u64 * 73_856_093) ^ (v.j as u64 * 19_349_663) ^ (v.k as u64 * 83_492_791) ^ seed.wrapping_mul(0x9E37_79B9_7F4A_7C15);
                x.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11
            };
            let obstacles: Vec<Voxel> = (0..air.grid.len())
                .map(|idx| air.grid.voxel(idx))
                .filter(|&v| v != a && v != b && h(v) % 40 < blocked)
                .collect();
            let map = map_with(&air, &obstacles, |v| 0.01 + (h(v) % 1000) as f64 / 1001.0);
            let v = if amsl { Vertical::Amsl } else { Vertical::AboveGround };
            let (pa, pb) = (centroid_point(&air, a, v), centroid_point(&air, b, v));
            let open_len = (a.i.abs_diff(b.i) + a.j.abs_diff(b.j) + a.k.abs_diff(b.k)) as f64;
            let limit = limit_scale * 0.5 * open_len;
            let fused = flat_leg_risk(&map, (a, b), Stop::budget(limit), tol);
            let two = leg_risk(&air, &map, (a, b), pa, pb, v, Stop::budget(limit))
                .and_then(|r| voxels_clear(&air, &map, pa, pb, v, tol).then_some(r));
            proptest::prop_assert_eq!(fused.map(f64::to_bits), two.map(f64::to_bits));
        }
    }

    /// The full DAG, as `fewest_legs` relaxed it before it went layer by layer: every edge `p → q`
    /// tested, relaxed in index order (fewer legs, then a strictly lower summed risk).
    fn full_dag(legs: &Legs<'_>) -> Vec<usize> {
        let m = legs.turns.len();
        if m <= 2 {
            return (0..m).collect();
        }
        let mut best: Vec<Label> = vec![(usize::MAX, f64::INFINITY, usize::MAX); m];
        best[0] = (0, 0.0, 0);
        for p in 0..m - 1 {
            let (n, risk, _) = best[p];
            for q in p + 1..m {
                if let Some(r) = legs.leg(p, q) {
                    let cand = (n + 1, risk + r);
                    if cand.0 < best[q].0 || (cand.0 == best[q].0 && cand.1 < best[q].1) {
                        best[q] = (cand.0, cand.1, p);
                    }
                }
            }
        }
        let mut idx = vec![m - 1];
        while *idx.last().unwrap() != 0 {
            idx.push(best[*idx.last().unwrap()].2);
        }
        idx.reverse();
        idx
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 400, ..Default::default() })]
        /// Layer by layer, with walks stopped once they cannot win, gives the full DAG's
        /// waypoints: random walks as paths (every 26-neighbour move, revisits and all), costs
        /// with ties, obstacles off the path, flat ground or terrain in either frame, and
        /// tolerances and budgets from none to every shortcut.
        #[test]
        fn layers_are_the_full_dag(
            (nx, ny, nz) in (2usize..14, 2usize..14, 1usize..5),
            seed in 0u64..10_000,
            steps in proptest::collection::vec((0usize..3, 0usize..3, 0usize..3), 1..60),
            blocked in 0u64..10,
            levels in 1u64..6,
            inc in proptest::sample::select(vec![0.0, 0.1, 0.5, 10.0]),
            tol in proptest::sample::select(vec![None, Some(0.5), Some(f64::INFINITY)]),
            hills in 0u8..3,
        ) {
            let mut air = flat_airspace(nx, ny, nz, 10.0, 10.0);
            let h = |v: Voxel| {
                let x = (v.i as u64 * 73_856_093) ^ (v.j as u64 * 19_349_663) ^ (v.k as u64 * 83_492_791) ^ seed.wrapping_mul(0x9E37_79B9_7F4A_7C15);
                x.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11
            };
            let mut v = Voxel::new(0, 0, 0);
            let mut path = vec![v];
            for &(di, dj, dk) in &steps {
                let step = |x: usize, d: usize, n: usize| (x + d).saturating_sub(1).min(n - 1);
                let w = Voxel::new(step(v.i, di, nx), step(v.j, dj, ny), step(v.k, dk, nz));
                if w != v {
                    path.push(w);
                    v = w;
                }
            }
            let vertical = if hills == 2 { Vertical::Amsl } else { Vertical::AboveGround };
            if hills > 0 {
                let g = air.grid;
                let ground = |i: usize, j: usize| 3.0 * ((i * 7 + j * 3) as u64 ^ seed) as f64 % 9.0;
                air.terrain = Some(crate::city::Terrain {
                    centroid_amsl_m: (0..g.nx * g.ny).map(|c| ground(c % g.nx, c / g.nx)).collect(),
                    min_amsl_m: (0..g.nx * g.ny).map(|c| ground(c % g.nx, c / g.nx) - 1.0).collect(),
                    max_amsl_m: (0..g.nx * g.ny).map(|c| ground(c % g.nx, c / g.nx) + 1.0).collect(),
                });
                air.ceiling_m += 20.0;
            }
            let obstacles: Vec<Voxel> = (0..air.grid.len())
                .map(|idx| air.grid.voxel(idx))
                .filter(|v| !path.contains(v) && h(*v) % 40 < blocked)
                .collect();
            // Few cost levels, all multiples of 1/4, so sums are exact and equal sums (the ties)
            // common.
            let map = map_with(&air, &obstacles, |v| 0.25 + (h(v) % levels) as f64 * 0.25);
            let tol = tol.unwrap_or_else(|| path_max_risk(&map, &path));
            let legs = Legs::new(&air, &map, &[], &path, vertical, tol, 1.0 + inc);
            let want: Vec<Voxel> = full_dag(&legs).into_iter().map(|t| path[legs.turns[t]]).collect();
            let got = fewest_legs(&air, &map, &[], &path, vertical, tol, 1.0 + inc);
            proptest::prop_assert_eq!(got, want);
        }
    }

    /// The DAG's answer is the fewest legs over every subsequence of the turn points whose legs
    /// all qualify (exhaustive search on a small case with obstacles across the shortcuts).
    #[test]
    fn fewest_legs_is_the_exhaustive_minimum() {
        let air = flat_airspace(9, 9, 1, 100.0, 30.0);
        let obstacles = [
            Voxel::new(4, 2, 0),
            Voxel::new(5, 6, 0),
            Voxel::new(2, 5, 0),
        ];
        let map = map_with(&air, &obstacles, |v| 0.05 + 0.01 * (v.i + v.j) as f64);
        let path: Vec<Voxel> = [
            (0, 0),
            (1, 1),
            (2, 2),
            (3, 3),
            (3, 4),
            (4, 5),
            (4, 6),
            (4, 7),
            (5, 8),
            (6, 7),
            (7, 6),
            (8, 5),
            (8, 4),
            (8, 3),
        ]
        .iter()
        .map(|&(i, j)| Voxel::new(i, j, 0))
        .collect();
        for inc in [0.0, 0.1, 0.5, 10.0] {
            let w = simplify(
                &air,
                &map,
                &[],
                &path,
                los(None, inc),
                Vertical::AboveGround,
            )
            .unwrap();
            let legs = Legs::new(
                &air,
                &map,
                &[],
                &path,
                Vertical::AboveGround,
                path_max_risk(&map, &path),
                1.0 + inc,
            );
            let m = legs.turns.len();
            let mut best = usize::MAX;
            for mask in 0u32..(1 << (m - 2)) {
                let mut pts = vec![0];
                pts.extend((1..m - 1).filter(|i| mask & (1 << (i - 1)) != 0));
                pts.push(m - 1);
                if pts.windows(2).all(|x| legs.leg(x[0], x[1]).is_some()) {
                    best = best.min(pts.len());
                }
            }
            assert_eq!(w.len(), best, "{inc}: {w:?}");
            let (flown, voxel) = (
                flown_risk(&air, &map, &w, Vertical::AboveGround),
                voxel_path_risk(&map, &path),
            );
            assert!(
                flown <= (1.0 + inc) * voxel + 1e-12,
                "{inc}: {flown} vs {voxel}"
            );
        }
    }

    #[test]
    fn no_fly_polygon_is_a_second_guard() {
        // The map has no obstacle, but a zone sits on the straight line: the guard refuses it.
        let air = flat_airspace(10, 10, 2, 100.0, 30.0);
        let map = map_with(&air, &[], |_| 0.1);
        let zone = NoFlyZone {
            name: "z".into(),
            area: Polygon::new(
                geo::LineString::from(vec![
                    (420.0, 180.0),
                    (480.0, 180.0),
                    (480.0, 260.0),
                    (420.0, 260.0),
                ]),
                vec![],
            ),
            floor_m: None,
            ceiling_m: None,
        };
        let path: Vec<Voxel> = (0..10).map(|i| Voxel::new(i, i.min(5), 0)).collect();
        assert!(!shortcut_ok(
            &air,
            &map,
            std::slice::from_ref(&zone),
            path[0],
            path[9],
            Vertical::AboveGround,
            1.0
        ));
        // A zone with a floor above the flight level does not block.
        let high = NoFlyZone {
            floor_m: Some(40.0),
            ..zone.clone()
        };
        assert!(shortcut_ok(
            &air,
            &map,
            &[high],
            path[0],
            path[9],
            Vertical::AboveGround,
            1.0
        ));
    }

    #[test]
    fn bad_parameters_are_refused() {
        let air = flat_airspace(4, 4, 1, 100.0, 30.0);
        let map = map_with(&air, &[], |_| 0.1);
        let path = vec![
            Voxel::new(0, 0, 0),
            Voxel::new(1, 1, 0),
            Voxel::new(2, 1, 0),
        ];
        for (how, e) in [
            (los(Some(-1.0), 0.1), SimplifyError::BadTolerance(-1.0)),
            (los(None, -0.5), SimplifyError::BadRiskIncrease(-0.5)),
            (
                los(None, f64::INFINITY),
                SimplifyError::BadRiskIncrease(f64::INFINITY),
            ),
        ] {
            assert_eq!(
                simplify(&air, &map, &[], &path, how, Vertical::Amsl),
                Err(e)
            );
        }
        let _ = path_max_risk(&map, &path);
    }
}
