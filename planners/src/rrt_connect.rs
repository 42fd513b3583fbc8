//! RRTConnect / BiRRT (Kuffner & LaValle 2000): two trees, one from the start and one
//! from the goal, each greedily connecting to the other's new states, as OMPL's
//! `RRTConnect`.

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::time::Instant;

use crate::nearest::Nearest;
use crate::problem::{check_endpoints, Path, PlanError, Planner, Termination};
use crate::rrt::trace;
use crate::space::SpaceInformation;

/// RRTConnect parameters.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RrtConnectConfig {
    /// Longest edge added per extension (m or rad); 0 means 0.2 × maximum extent.
    pub range: f64,
}

/// The RRTConnect planner. Returns the raw joined branches, not simplified.
#[derive(Debug, Clone, Copy, Default)]
pub struct RrtConnect {
    pub config: RrtConnectConfig,
}

impl RrtConnect {
    pub fn new(config: RrtConnectConfig) -> Self {
        Self { config }
    }
}

struct Tree<const D: usize> {
    nodes: Nearest<D>,
    parent: Vec<usize>,
}

#[derive(PartialEq)]
enum Grow {
    Trapped,
    Advanced,
    Reached,
}

impl<const D: usize> Tree<D> {
    fn rooted(q: [f64; D]) -> Self {
        let mut nodes = Nearest::new();
        nodes.push(q);
        Self {
            nodes,
            parent: vec![usize::MAX],
        }
    }

    /// One step of at most `range` from the nearest node towards `target`.
    fn grow(&mut self, si: &SpaceInformation<'_, D>, target: &[f64; D], range: f64) -> Grow {
        let near = self.nodes.nearest(target).expect("tree holds its root");
        let d = self.nodes.distance_to(near, target);
        let (new, reach) = if d > range {
            (
                si.space
                    .interpolate(self.nodes.get(near), target, range / d),
                false,
            )
        } else {
            (*target, true)
        };
        if !si.motion.check_motion(self.nodes.get(near), &new) {
            return Grow::Trapped;
        }
        self.nodes.push(new);
        self.parent.push(near);
        if reach {
            Grow::Reached
        } else {
            Grow::Advanced
        }
    }
}

impl<const D: usize> Planner<D> for RrtConnect {
    fn name(&self) -> &'static str {
        "rrt_connect"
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
        let range = si.space.range_or_default(self.config.range);
        let t0 = Instant::now();
        let mut trees = [Tree::rooted(start), Tree::rooted(goal)];
        // `a` is the tree that grows towards the sample this iteration.
        let mut a = 0;
        for iteration in 0..termination.max_iterations {
            termination.check(iteration, t0)?;
            let sample = si.space.sample_uniform(rng);
            let b = 1 - a;
            if trees[a].grow(si, &sample, range) != Grow::Trapped {
                let added = *trees[a].nodes.get(trees[a].nodes.len() - 1);
                let mut status = trees[b].grow(si, &added, range);
                while status == Grow::Advanced {
                    status = trees[b].grow(si, &added, range);
                }
                if status == Grow::Reached {
                    return Ok(join(&trees, a));
                }
            }
            a = b;
        }
        Err(termination.exhausted(t0))
    }
}

/// Joins the two trees at their last nodes (which coincide) into a start-to-goal path.
fn join<const D: usize>(trees: &[Tree<D>; 2], _grown: usize) -> Path<D> {
    let from_start = trace(&trees[0].nodes, &trees[0].parent, trees[0].nodes.len() - 1);
    let mut from_goal = trace(&trees[1].nodes, &trees[1].parent, trees[1].nodes.len() - 1);
    from_goal.states.reverse();
    let mut states = from_start.states;
    // The connection state appears at the end of both branches.
    states.extend(from_goal.states.into_iter().skip(1));
    Path { states }
}
