//! RRT (LaValle 1998): a single tree grown towards random samples, as OMPL's `RRT`.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::time::Instant;

use crate::nearest::Nearest;
use crate::problem::{check_endpoints, Path, PlanError, Planner, Termination};
use crate::space_information::SpaceInformation;

/// RRT parameters, named and defaulted as OMPL's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RrtConfig {
    /// Longest edge added to the tree (m or rad). Smaller ranges give more, shorter and
    /// more jagged segments and more iterations; 0 means OMPL's default of 0.2 × the
    /// space's maximum extent.
    pub range: f64,
    /// Probability of sampling the goal instead of a uniform state.
    pub goal_bias: f64,
}

impl Default for RrtConfig {
    fn default() -> Self {
        Self {
            range: 0.0,
            goal_bias: 0.05,
        }
    }
}

impl RrtConfig {
    /// The range actually used in `si`'s space.
    pub fn effective_range<const D: usize>(&self, si: &SpaceInformation<'_, D>) -> f64 {
        si.space.range_or_default(self.range)
    }
}

/// The RRT planner. The path it returns is the raw tree branch, not simplified.
#[derive(Debug, Clone, Copy, Default)]
pub struct Rrt {
    pub config: RrtConfig,
}

impl Rrt {
    pub fn new(config: RrtConfig) -> Self {
        Self { config }
    }
}

impl<const D: usize> Planner<D> for Rrt {
    fn name(&self) -> &'static str {
        "rrt"
    }

    fn solve(
        &self,
        si: &SpaceInformation<'_, D>,
        start: [f64; D],
        goal: [f64; D],
        termination: &Termination,
        rng: &mut ChaCha8Rng,
    ) -> Result<Path<D>, PlanError> {
        check_endpoints(si, &start, &goal)?;
        let range = self.config.effective_range(si);
        let t0 = Instant::now();
        let mut tree = Nearest::new();
        let mut parent: Vec<usize> = Vec::new();
        tree.push(start);
        parent.push(usize::MAX);
        for iteration in 0..termination.max_iterations {
            termination.check(iteration, t0)?;
            let target = if rng.gen::<f64>() < self.config.goal_bias {
                goal
            } else {
                si.space.sample_uniform(rng)
            };
            let near = tree.nearest(&target).expect("tree holds the start");
            let d = tree.distance_to(near, &target);
            let new = if d > range {
                si.space.interpolate(tree.get(near), &target, range / d)
            } else {
                target
            };
            if !si.motion.check_motion(tree.get(near), &new) {
                continue;
            }
            tree.push(new);
            parent.push(near);
            if new == goal {
                return Ok(trace(&tree, &parent, tree.len() - 1));
            }
        }
        Err(termination.exhausted())
    }
}

/// The branch from the root to node `leaf`, root first.
pub(crate) fn trace<const D: usize>(tree: &Nearest<D>, parent: &[usize], leaf: usize) -> Path<D> {
    let mut states = Vec::new();
    let mut i = leaf;
    while i != usize::MAX {
        states.push(*tree.get(i));
        i = parent[i];
    }
    states.reverse();
    Path { states }
}
