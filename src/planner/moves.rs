//! Which of the 26 moves a planner may make (SPEC §1, revised decision).
//!
//! - [`Moves::Safe`] (default): a move from `u` to `u + (di, dj, dk)` is allowed only when every
//!   voxel of its bounding box is free, i.e. every `u + (a, b, c)` with `a ∈ {0, di}`,
//!   `b ∈ {0, dj}`, `c ∈ {0, dk}`: a face move needs its two voxels, an edge diagonal the four
//!   voxels around the edge it crosses, a space diagonal the eight voxels around the corner it
//!   crosses. The straight line between the two centroids touches exactly these voxels' closed
//!   boxes (it passes through the shared edge or corner), so a diagonal never grazes an obstacle
//!   voxel at an edge or a corner: a flown diagonal past a blocked voxel's corner has zero
//!   clearance, and a real autopilot (PX4 SITL) was seen 0.1 m inside one (issue 11).
//! - [`Moves::Eq21`]: the paper's Eq. 21 graph as written: any in-grid move into a free voxel.
//!
//! Safe is symmetric (the bounding box of `u → v` is that of `v → u`), so the exact-predecessor
//! path recovery can test a move from either end.
//!
//! In the planners' hot loop the test costs nothing away from obstacles: [`CostField`] marks
//! every voxel that has an obstacle among its 26 neighbours (`near` bits); only those voxels
//! compute the allowed-move mask ([`safe_mask`]) from their neighbours' obstacle pattern.
//!
//! [`CostField`]: super::CostField

use crate::grid::{GridSpec, Voxel, MOVES};
use serde::{Deserialize, Serialize};

/// The move set of a search (SPEC §1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Moves {
    /// A move is allowed only when every voxel of its bounding box is free (default).
    #[default]
    Safe,
    /// Eq. 21 as written: any of the 26 moves into a free voxel (corner cutting allowed).
    Eq21,
}

impl Moves {
    /// The CLI name (`safe`, `eq21`).
    pub fn name(self) -> &'static str {
        match self {
            Moves::Safe => "safe",
            Moves::Eq21 => "eq21",
        }
    }
}

impl std::str::FromStr for Moves {
    type Err = String;

    fn from_str(s: &str) -> Result<Moves, String> {
        match s {
            "safe" => Ok(Moves::Safe),
            "eq21" => Ok(Moves::Eq21),
            other => Err(format!("unknown move set {other:?} (use safe or eq21)")),
        }
    }
}

impl std::fmt::Display for Moves {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Index in [`MOVES`] of (di, dj, dk) ≠ 0 (the order of `MOVES`: k, then j, then i ascending).
pub(crate) const fn move_index(di: i8, dj: i8, dk: i8) -> usize {
    let t = ((dk + 1) * 9 + (dj + 1) * 3 + (di + 1)) as usize;
    if t < 13 {
        t
    } else {
        t - 1
    }
}

/// `BOX[d]`: the moves whose displacement is a non-empty component-wise part of move `d`'s
/// (move `d` included): the other voxels of its bounding box, as offsets from the start voxel.
pub(crate) const BOX: [u32; 26] = {
    let mut out = [0u32; 26];
    let mut d = 0;
    while d < 26 {
        let (di, dj, dk) = MOVES[d];
        let mut m = 0u32;
        let mut e = 0;
        while e < 26 {
            let (ei, ej, ek) = MOVES[e];
            if (ei == 0 || ei == di) && (ej == 0 || ej == dj) && (ek == 0 || ek == dk) {
                m |= 1 << e;
            }
            e += 1;
        }
        out[d] = m;
        d += 1;
    }
    out
};

// `move_index` agrees with `MOVES` (checked at compile time).
const _: () = {
    let mut d = 0;
    while d < 26 {
        let (di, dj, dk) = MOVES[d];
        assert!(move_index(di, dj, dk) == d);
        d += 1;
    }
};

/// The moves allowed under [`Moves::Safe`] from a voxel whose neighbours in direction `d` are
/// obstacles exactly for the set bits of `blocked` (neighbours outside the grid: bit clear; the
/// caller masks out-of-grid moves separately).
#[inline]
pub(crate) fn safe_mask(blocked: u32) -> u32 {
    let mut m = 0u32;
    for (d, &b) in BOX.iter().enumerate() {
        m |= ((blocked & b == 0) as u32) << d;
    }
    m
}

/// One bit per voxel (flat index): set when the voxel has an obstacle among its 26 neighbours or
/// is one itself. A superset is harmless (those voxels take the exact slow path), so the dilation
/// runs on the flat index and may spill across row and layer ends. Empty when `obstacle` has no
/// set bit.
pub(crate) fn near_obstacle_bits(n: usize, nx: usize, ny: usize, obstacle: &[u64]) -> Vec<u64> {
    if obstacle.iter().all(|&w| w == 0) {
        return Vec::new();
    }
    let words = n.div_ceil(64);
    debug_assert_eq!(obstacle.len(), words);
    // dst = src | src << s | src >> s on the flat bitset (bit idx = voxel idx).
    let dilate = |src: &[u64], s: usize| -> Vec<u64> {
        let mut dst = src.to_vec();
        let (q, r) = (s / 64, (s % 64) as u32);
        for w in 0..words {
            // Bits shifted towards higher indices (voxel idx gets idx - s).
            let up = if w >= q {
                let lo = src[w - q] << r;
                let carry = if r != 0 && w > q {
                    src[w - q - 1] >> (64 - r)
                } else {
                    0
                };
                lo | carry
            } else {
                0
            };
            // Towards lower indices (voxel idx gets idx + s).
            let down = if w + q < words {
                let hi = src[w + q] >> r;
                let carry = if r != 0 && w + q + 1 < words {
                    src[w + q + 1] << (64 - r)
                } else {
                    0
                };
                hi | carry
            } else {
                0
            };
            dst[w] |= up | down;
        }
        dst
    };
    let a = dilate(obstacle, 1);
    let b = dilate(&a, nx);
    let mut c = dilate(&b, nx * ny);
    if !n.is_multiple_of(64) {
        if let Some(last) = c.last_mut() {
            *last &= (1u64 << (n % 64)) - 1;
        }
    }
    c
}

/// True for an obstacle cost (+inf or NaN).
#[inline(always)]
pub(crate) fn is_obstacle(c: f64) -> bool {
    c.is_nan() || c == f64::INFINITY
}

/// Is bit `idx` of a bitset set (false past its end, e.g. for an empty set)?
#[inline(always)]
pub(crate) fn bit(bits: &[u64], idx: usize) -> bool {
    bits.get(idx >> 6)
        .is_some_and(|w| (w >> (idx & 63)) & 1 != 0)
}

/// Is the move `a → b` allowed under `moves` on the cost field `cost` (+inf or NaN = obstacle)?
/// False when it is not one of the 26 moves, leaves the grid or enters an obstacle.
pub fn move_allowed(grid: &GridSpec, cost: &[f64], a: Voxel, b: Voxel, moves: Moves) -> bool {
    let inside = |v: Voxel| v.i < grid.nx && v.j < grid.ny && v.k < grid.nz;
    if !(GridSpec::is_move(a, b) && inside(a) && inside(b)) {
        return false;
    }
    let free = |v: Voxel| cost[grid.index(v)] < f64::INFINITY;
    match moves {
        Moves::Eq21 => free(b),
        Moves::Safe => bounding_box(a, b).all(free),
    }
}

/// The voxels of the bounding box of the move `a → b` (both endpoints included).
pub fn bounding_box(a: Voxel, b: Voxel) -> impl Iterator<Item = Voxel> {
    let pick = |x: usize, y: usize, take: bool| if take { y } else { x };
    (0..8u8).filter_map(move |c| {
        let (ti, tj, tk) = (c & 1 != 0, c & 2 != 0, c & 4 != 0);
        // Skip duplicates: a component that does not change contributes one choice only.
        if (ti && a.i == b.i) || (tj && a.j == b.j) || (tk && a.k == b.k) {
            return None;
        }
        Some(Voxel::new(
            pick(a.i, b.i, ti),
            pick(a.j, b.j, tj),
            pick(a.k, b.k, tk),
        ))
    })
}

/// The first step of `path` that is not an allowed move under `moves`, as (index of its first
/// voxel, from, to); None when every step is allowed.
pub fn first_disallowed_step(
    grid: &GridSpec,
    cost: &[f64],
    path: &[Voxel],
    moves: Moves,
) -> Option<(usize, Voxel, Voxel)> {
    path.windows(2)
        .enumerate()
        .find(|(_, w)| !move_allowed(grid, cost, w[0], w[1], moves))
        .map(|(n, w)| (n, w[0], w[1]))
}

/// The allowed-move mask (bit `d` = move `MOVES[d]`) from voxel `u` on `cost`: in-grid moves into
/// free voxels, restricted by [`safe_mask`] under [`Moves::Safe`]. For the simple planners (ACO,
/// RiskA*) that do not keep their own records.
pub(crate) fn allowed_mask(grid: &GridSpec, cost: &[f64], u: Voxel, moves: Moves) -> u32 {
    let mut inside = 0u32;
    let mut blocked = 0u32;
    for (d, &(di, dj, dk)) in MOVES.iter().enumerate() {
        let (i, j, k) = (
            u.i as i64 + di as i64,
            u.j as i64 + dj as i64,
            u.k as i64 + dk as i64,
        );
        if !grid.contains(i, j, k) {
            continue;
        }
        inside |= 1 << d;
        let v = Voxel::new(i as usize, j as usize, k as usize);
        if is_obstacle(cost[grid.index(v)]) {
            blocked |= 1 << d;
        }
    }
    let free = inside & !blocked;
    match moves {
        Moves::Eq21 => free,
        Moves::Safe => free & safe_mask(blocked),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(nx: usize, ny: usize, nz: usize) -> GridSpec {
        crate::planner::tests::g(nx, ny, nz, 100.0, 30.0)
    }

    #[test]
    fn box_sizes() {
        for (d, &(di, dj, dk)) in MOVES.iter().enumerate() {
            let nonzero = [di, dj, dk].iter().filter(|&&x| x != 0).count();
            // 1, 3 or 7 moves: the box's voxels other than the start.
            assert_eq!(BOX[d].count_ones() as usize, (1 << nonzero) - 1, "{d}");
            assert!(BOX[d] & (1 << d) != 0);
        }
    }

    #[test]
    fn bounding_box_voxels() {
        let a = Voxel::new(4, 3, 0);
        let b = Voxel::new(3, 4, 1);
        let mut bx: Vec<Voxel> = bounding_box(a, b).collect();
        bx.sort();
        assert_eq!(bx.len(), 8);
        assert!(bx.contains(&Voxel::new(3, 3, 0)) && bx.contains(&Voxel::new(4, 4, 1)));
        assert_eq!(bounding_box(a, Voxel::new(5, 3, 0)).count(), 2);
        assert_eq!(bounding_box(a, Voxel::new(5, 4, 0)).count(), 4);
    }

    /// The PX4 observation of issue 11: (4, 3, 0) → (3, 4, 1) passes over the shared corner of the
    /// blocked column (3, 3): allowed by Eq. 21, refused under Safe.
    #[test]
    fn corner_of_a_blocked_column() {
        let g = grid(6, 6, 3);
        let mut cost = vec![0.1; g.len()];
        for k in 0..3 {
            cost[g.index(Voxel::new(3, 3, k))] = f64::INFINITY;
        }
        let (a, b) = (Voxel::new(4, 3, 0), Voxel::new(3, 4, 1));
        assert!(move_allowed(&g, &cost, a, b, Moves::Eq21));
        assert!(!move_allowed(&g, &cost, a, b, Moves::Safe));
        // The default plan's hop over (11, 11, 1): both moves pass its top corner.
        let g = grid(14, 14, 4);
        let mut cost = vec![0.1; g.len()];
        cost[g.index(Voxel::new(11, 11, 1))] = f64::INFINITY;
        for (a, b) in [
            (Voxel::new(10, 10, 1), Voxel::new(11, 11, 2)),
            (Voxel::new(11, 11, 2), Voxel::new(12, 12, 1)),
        ] {
            assert!(move_allowed(&g, &cost, a, b, Moves::Eq21));
            assert!(!move_allowed(&g, &cost, a, b, Moves::Safe));
        }
        // An obstacle off the box does not matter.
        assert!(move_allowed(
            &g,
            &cost,
            Voxel::new(10, 10, 1),
            Voxel::new(9, 9, 2),
            Moves::Safe
        ));
    }

    #[test]
    fn safe_mask_matches_move_allowed() {
        let g = grid(3, 3, 3);
        let centre = Voxel::new(1, 1, 1);
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        for _ in 0..2000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let mut cost = vec![0.1; g.len()];
            for (d, &(di, dj, dk)) in MOVES.iter().enumerate() {
                if (state >> d) & 1 != 0 && (state >> (d + 30)) & 1 != 0 {
                    let v = Voxel::new(
                        (1 + di as i64) as usize,
                        (1 + dj as i64) as usize,
                        (1 + dk as i64) as usize,
                    );
                    cost[g.index(v)] = f64::INFINITY;
                }
            }
            let m = allowed_mask(&g, &cost, centre, Moves::Safe);
            for (d, &(di, dj, dk)) in MOVES.iter().enumerate() {
                let b = Voxel::new(
                    (1 + di as i64) as usize,
                    (1 + dj as i64) as usize,
                    (1 + dk as i64) as usize,
                );
                assert_eq!(
                    m & (1 << d) != 0,
                    move_allowed(&g, &cost, centre, b, Moves::Safe)
                );
            }
        }
    }

    #[test]
    fn near_bits_cover_every_neighbour_of_an_obstacle() {
        for &(nx, ny, nz) in &[(5usize, 4usize, 3usize), (70, 3, 2), (9, 9, 9), (1, 1, 65)] {
            let g = grid(nx, ny, nz);
            let n = g.len();
            for seed in 0..20u64 {
                let mut obst = vec![0u64; n.div_ceil(64)];
                let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
                let mut ob = vec![false; n];
                for (idx, o) in ob.iter_mut().enumerate() {
                    s ^= s << 13;
                    s ^= s >> 7;
                    s ^= s << 17;
                    if s % 17 == 0 {
                        *o = true;
                        obst[idx >> 6] |= 1 << (idx & 63);
                    }
                }
                let near = near_obstacle_bits(n, nx, ny, &obst);
                for idx in 0..n {
                    let v = g.voxel(idx);
                    let has = ob[idx] || g.neighbours(v).any(|(w, _)| ob[g.index(w)]);
                    if has {
                        assert!(bit(&near, idx), "{nx}x{ny}x{nz} seed {seed}: {v}");
                    }
                }
            }
        }
        assert!(near_obstacle_bits(10, 5, 2, &[0]).is_empty());
    }
}
