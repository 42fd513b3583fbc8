//! Nearest-neighbour search as RRT uses it: the k-d tree against a linear scan, on
//! trees of uniform random 2-D and 7-D points queried at uniform random points
//! (samples fall anywhere, often far from the tree's nodes).

use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::time::Instant;

use ambient_planners::nearest::{KdTree, LinearNearest};

/// What to time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NearestConfig {
    /// Queries per tree; the time per query is their mean (more: steadier, slower).
    pub queries: usize,
    /// Tree sizes (points).
    pub sizes: Vec<usize>,
}

impl Default for NearestConfig {
    fn default() -> Self {
        Self {
            queries: 20_000,
            sizes: vec![100, 1_000, 10_000],
        }
    }
}

/// One tree: its dimension, the side of the box its points fill, its size and the mean
/// time per query of each structure (ns).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NearestRow {
    pub dim: usize,
    /// Points in `[0, spread]^dim` (0.3: a young tree in one corner); queries anywhere
    /// in the unit box.
    pub spread: f64,
    pub points: usize,
    pub kd_tree_ns: f64,
    pub linear_ns: f64,
}

/// Every tree's row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NearestReport {
    pub queries: usize,
    pub rows: Vec<NearestRow>,
}

impl NearestReport {
    /// The table docs/BENCHMARKS.md shows.
    pub fn markdown(&self) -> String {
        let mut s = String::from(
            "| dim | spread | points | k-d tree ns/query | linear ns/query | speed-up |\n\
             |---|---|---|---|---|---|\n",
        );
        for r in &self.rows {
            s += &format!(
                "| {} | {} | {} | {:.0} | {:.0} | {:.1}x |\n",
                r.dim,
                r.spread,
                r.points,
                r.kd_tree_ns,
                r.linear_ns,
                r.linear_ns / r.kd_tree_ns
            );
        }
        s
    }
}

/// Times both structures on the same trees and queries (seed 1).
///
/// # Panics
/// When the two structures disagree on a neighbour: the k-d tree would be wrong.
pub fn run(config: &NearestConfig) -> NearestReport {
    let mut rows = dim_rows::<2>(config);
    rows.extend(dim_rows::<7>(config));
    NearestReport {
        queries: config.queries,
        rows,
    }
}

fn dim_rows<const D: usize>(config: &NearestConfig) -> Vec<NearestRow> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut rows = Vec::new();
    for spread in [0.3, 1.0] {
        for &n in &config.sizes {
            let (mut kd, mut lin) = (KdTree::<D>::new(), LinearNearest::<D>::new());
            for _ in 0..n {
                let p: [f64; D] = std::array::from_fn(|_| rng.gen_range(0.0..spread));
                kd.push(p);
                lin.push(p);
            }
            let qs: Vec<[f64; D]> = (0..config.queries)
                .map(|_| std::array::from_fn(|_| rng.gen_range(0.0..1.0)))
                .collect();
            let time = |f: &dyn Fn(&[f64; D]) -> Option<usize>| {
                let t0 = Instant::now();
                let mut acc = 0usize;
                for q in &qs {
                    acc = acc.wrapping_add(std::hint::black_box(f(q)).unwrap_or(0));
                }
                (
                    t0.elapsed().as_secs_f64() / qs.len().max(1) as f64 * 1e9,
                    acc,
                )
            };
            let (kd_tree_ns, ak) = time(&|q| kd.nearest(q));
            let (linear_ns, al) = time(&|q| lin.nearest(q));
            assert_eq!(ak, al, "both structures find the same neighbours");
            rows.push(NearestRow {
                dim: D,
                spread,
                points: n,
                kd_tree_ns,
                linear_ns,
            });
        }
    }
    rows
}
