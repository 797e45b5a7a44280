//! k-means with k-means++ seeding (Arthur & Vassilvitskii 2007), for EDA-FRA* (Algorithm 2,
//! Line 10): clusters the open voxels of the best mask to find the main track.
//!
//! Deterministic: seeding draws from the given ChaCha8 stream; Lloyd iterations assign each
//! point to the nearest centroid (lowest index on ties) and stop when no assignment changes (or
//! after `max_iter`). An emptied cluster keeps its previous centroid.

use crate::seeded::StableDraws;
use rand_chacha::ChaCha8Rng;

/// A clustering: centroids, and for every point its cluster.
#[derive(Debug, Clone, PartialEq)]
pub struct Clustering {
    /// Cluster centroids (k of them, fewer when there are fewer distinct points).
    pub centroids: Vec<[f64; 3]>,
    /// Cluster index of each input point.
    pub assignment: Vec<usize>,
    /// Points in each cluster.
    pub sizes: Vec<usize>,
    /// Lloyd iterations run.
    pub iterations: usize,
}

fn d2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

fn nearest(p: &[f64; 3], c: &[[f64; 3]]) -> (usize, f64) {
    let mut best = (0, f64::INFINITY);
    for (i, ci) in c.iter().enumerate() {
        let d = d2(p, ci);
        if d < best.1 {
            best = (i, d);
        }
    }
    best
}

/// k-means++ seeding: the first centre uniformly, each next one with probability ∝ squared
/// distance to the nearest chosen centre. Stops early when every point coincides with a centre.
pub fn kmeans_pp_seeds(points: &[[f64; 3]], k: usize, rng: &mut ChaCha8Rng) -> Vec<[f64; 3]> {
    let mut centres = Vec::with_capacity(k);
    if points.is_empty() || k == 0 {
        return centres;
    }
    centres.push(points[rng.index(points.len())]);
    let mut dist: Vec<f64> = points.iter().map(|p| d2(p, &centres[0])).collect();
    while centres.len() < k {
        let total: f64 = dist.iter().sum();
        if total <= 0.0 {
            break;
        }
        let mut r = rng.unit_f64() * total;
        let mut pick = points.len() - 1;
        for (i, &d) in dist.iter().enumerate() {
            if r < d {
                pick = i;
                break;
            }
            r -= d;
        }
        // Guard against rounding landing on a zero-distance point.
        if dist[pick] == 0.0 {
            if let Some(i) = dist.iter().rposition(|&d| d > 0.0) {
                pick = i;
            }
        }
        let c = points[pick];
        centres.push(c);
        for (d, p) in dist.iter_mut().zip(points) {
            *d = d.min(d2(p, &c));
        }
    }
    centres
}

/// k-means: k-means++ seeds, then Lloyd iterations.
pub fn kmeans(points: &[[f64; 3]], k: usize, max_iter: usize, rng: &mut ChaCha8Rng) -> Clustering {
    let mut centroids = kmeans_pp_seeds(points, k, rng);
    let kk = centroids.len();
    let mut assignment = vec![usize::MAX; points.len()];
    let mut iterations = 0;
    let mut sizes = vec![0usize; kk];
    for _ in 0..max_iter.max(1) {
        iterations += 1;
        let mut changed = false;
        for (a, p) in assignment.iter_mut().zip(points) {
            let (c, _) = nearest(p, &centroids);
            if *a != c {
                *a = c;
                changed = true;
            }
        }
        let mut sum = vec![[0.0f64; 3]; kk];
        sizes = vec![0usize; kk];
        for (&a, p) in assignment.iter().zip(points) {
            sizes[a] += 1;
            for d in 0..3 {
                sum[a][d] += p[d];
            }
        }
        for c in 0..kk {
            if sizes[c] > 0 {
                let n = sizes[c] as f64;
                centroids[c] = [sum[c][0] / n, sum[c][1] / n, sum[c][2] / n];
            }
        }
        if !changed {
            break;
        }
    }
    Clustering {
        centroids,
        assignment,
        sizes,
        iterations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn finds_three_known_clusters() {
        let centres = [[0.0, 0.0, 0.0], [20.0, 0.0, 1.0], [10.0, 30.0, 3.0]];
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut pts = Vec::new();
        for c in &centres {
            for _ in 0..50 {
                pts.push([
                    c[0] + rng.uniform_f64(-1.0..1.0),
                    c[1] + rng.uniform_f64(-1.0..1.0),
                    c[2] + rng.uniform_f64(-0.5..0.5),
                ]);
            }
        }
        for seed in 0..10 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let cl = kmeans(&pts, 3, 100, &mut rng);
            assert_eq!(cl.centroids.len(), 3);
            for c in &centres {
                let (_, d) = nearest(c, &cl.centroids);
                assert!(
                    d < 0.5,
                    "seed {seed}: no centroid near {c:?}: {:?}",
                    cl.centroids
                );
            }
            // Points of one true cluster share a label.
            for t in 0..3 {
                let l = cl.assignment[t * 50];
                assert!(cl.assignment[t * 50..(t + 1) * 50].iter().all(|&a| a == l));
            }
            assert_eq!(cl.sizes, vec![50, 50, 50]);
        }
    }

    #[test]
    fn fewer_distinct_points_than_k() {
        let pts = vec![[1.0, 1.0, 0.0]; 5];
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let cl = kmeans(&pts, 4, 10, &mut rng);
        assert_eq!(cl.centroids, vec![[1.0, 1.0, 0.0]]);
        assert!(cl.assignment.iter().all(|&a| a == 0));
        assert!(kmeans(&[], 3, 10, &mut rng).centroids.is_empty());
    }

    #[test]
    fn deterministic() {
        let pts: Vec<[f64; 3]> = (0..200)
            .map(|i| [(i * 37 % 101) as f64, (i * 11 % 53) as f64, (i % 4) as f64])
            .collect();
        let a = kmeans(&pts, 5, 50, &mut ChaCha8Rng::seed_from_u64(9));
        let b = kmeans(&pts, 5, 50, &mut ChaCha8Rng::seed_from_u64(9));
        assert_eq!(a, b);
    }
}
