//! Problem definition, termination conditions, paths and planning errors.

use rand_chacha::ChaCha8Rng;

use crate::space::distance;
use crate::space_information::SpaceInformation;

/// A piecewise-linear path through the states, start first.
#[derive(Debug, Clone, PartialEq)]
pub struct Path<const D: usize> {
    pub states: Vec<[f64; D]>,
}

impl<const D: usize> Path<D> {
    /// Sum of segment lengths (m or rad).
    pub fn length(&self) -> f64 {
        self.states.windows(2).map(|w| distance(&w[0], &w[1])).sum()
    }
}

/// When a planner gives up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Termination {
    /// Iteration cap (samples drawn); runtime grows linearly with it until a solution.
    pub max_iterations: usize,
    /// Wall-clock cap (s).
    pub time_limit_s: f64,
}

impl Termination {
    /// `Err(Timeout)` once the wall-clock limit has passed; the clock is read every 256
    /// iterations to keep it off the planners' hot path.
    pub fn check(&self, iteration: usize, started: std::time::Instant) -> Result<(), PlanError> {
        if iteration % 256 == 255 && started.elapsed().as_secs_f64() > self.time_limit_s {
            return Err(PlanError::Timeout {
                iterations: iteration,
                elapsed_s: started.elapsed().as_secs_f64(),
            });
        }
        Ok(())
    }

    /// The error for a search that used all `max_iterations`.
    pub fn exhausted(&self) -> PlanError {
        PlanError::IterationLimit {
            iterations: self.max_iterations,
        }
    }
}

impl Default for Termination {
    fn default() -> Self {
        Self {
            max_iterations: 1_000_000,
            time_limit_s: 10.0,
        }
    }
}

/// Why no path was returned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("start state {0:?} is invalid")]
    InvalidStart(Vec<f64>),
    #[error("goal state {0:?} is invalid")]
    InvalidGoal(Vec<f64>),
    /// The wall clock ended the search: where it stops depends on the machine's speed.
    #[error("no solution after {iterations} iterations ({elapsed_s:.3} s)")]
    Timeout { iterations: usize, elapsed_s: f64 },
    /// Every allowed iteration was used: the same seed stops here on every machine, so
    /// the message carries no time.
    #[error("no solution after {iterations} iterations (the iteration cap)")]
    IterationLimit { iterations: usize },
    #[error("{0}")]
    Backend(String),
    #[error("segment {segment} of the path comes within {min_clearance} m of a collision at t = {t:.3} (certified motion check)")]
    Uncertified {
        segment: usize,
        t: f64,
        min_clearance: f64,
    },
}

/// A motion planner over a D-dimensional space.
pub trait Planner<const D: usize> {
    /// Short name, e.g. `rrt`, recorded in dataset manifests.
    fn name(&self) -> &'static str;

    /// Plans from `start` to `goal` (exactly: the path ends at `goal`).
    fn solve(
        &self,
        si: &SpaceInformation<'_, D>,
        start: [f64; D],
        goal: [f64; D],
        termination: &Termination,
        rng: &mut ChaCha8Rng,
    ) -> Result<Path<D>, PlanError>;
}

/// Checks that start and goal are valid states.
pub(crate) fn check_endpoints<const D: usize>(
    si: &SpaceInformation<'_, D>,
    start: &[f64; D],
    goal: &[f64; D],
) -> Result<(), PlanError> {
    if !si.space.contains(start) || !si.validity.is_valid(start) {
        return Err(PlanError::InvalidStart(start.to_vec()));
    }
    if !si.space.contains(goal) || !si.validity.is_valid(goal) {
        return Err(PlanError::InvalidGoal(goal.to_vec()));
    }
    Ok(())
}
