//! Seeded start/goal sampling, uniform in the padded free space.

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::maze::Maze;
use crate::seed::derived_rng;

/// One planning query for a point robot (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Query {
    pub start: [f64; 2],
    pub goal: [f64; 2],
}

/// Parameters of the start/goal sampler.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SamplerConfig {
    /// Minimum straight-line distance between start and goal (m), so that no query is
    /// trivial.
    pub min_separation: f64,
}

impl Default for SamplerConfig {
    fn default() -> Self {
        Self {
            min_separation: 1.0,
        }
    }
}

/// Draws queries uniformly from the padded free space by rejection.
///
/// Query `index` under `seed` is the same whatever else is drawn, so parallel jobs
/// reproduce it exactly.
///
/// ```
/// use ambient_scenes::{Maze, QuerySampler, SamplerConfig};
/// let maze = Maze::default_maze();
/// let sampler = QuerySampler::new(&maze, SamplerConfig::default());
/// let q = sampler.query(7, 3);
/// assert_eq!(q, sampler.query(7, 3));
/// assert!(maze.is_free(q.start) && maze.is_free(q.goal));
/// ```
pub struct QuerySampler<'a> {
    maze: &'a Maze,
    config: SamplerConfig,
}

impl<'a> QuerySampler<'a> {
    pub fn new(maze: &'a Maze, config: SamplerConfig) -> Self {
        Self { maze, config }
    }

    /// A uniformly random padded-free point.
    pub fn free_point(&self, rng: &mut impl Rng) -> [f64; 2] {
        let b = self.maze.bounds();
        loop {
            let p = [
                rng.gen_range(b.lower[0]..b.upper[0]),
                rng.gen_range(b.lower[1]..b.upper[1]),
            ];
            if self.maze.is_free(p) {
                return p;
            }
        }
    }

    /// Query number `index` of the stream `seed`.
    pub fn query(&self, seed: u64, index: u64) -> Query {
        let mut rng = derived_rng(seed, &[0x0071_7565_7279, index]);
        loop {
            let start = self.free_point(&mut rng);
            let goal = self.free_point(&mut rng);
            let d = ((start[0] - goal[0]).powi(2) + (start[1] - goal[1]).powi(2)).sqrt();
            if d >= self.config.min_separation {
                return Query { start, goal };
            }
        }
    }
}
