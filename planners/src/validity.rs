//! Validity checking: which states and which straight-line motions are collision-free.

use ambient_scenes::Maze;

/// Decides whether a single state is valid (in bounds and collision-free).
pub trait StateValidityChecker<const D: usize> {
    fn is_valid(&self, q: &[f64; D]) -> bool;
}

/// Decides whether the straight motion between two valid states is valid.
pub trait MotionValidator<const D: usize> {
    fn check_motion(&self, a: &[f64; D], b: &[f64; D]) -> bool;
}

/// OMPL's `DiscreteMotionValidator`: checks states along the segment at spacing at most
/// `resolution` (same units as the space), plus the end state.
///
/// Runtime grows linearly with segment length / `resolution`. Not exact: pair it with
/// a checker whose clearance margin is at least `resolution / 2` (see
/// [`MazeValidity::with_margin`]) to make every accepted segment collision-free.
pub struct DiscreteMotionValidator<'a, C> {
    pub checker: &'a C,
    pub resolution: f64,
}

impl<const D: usize, C: StateValidityChecker<D>> MotionValidator<D>
    for DiscreteMotionValidator<'_, C>
{
    fn check_motion(&self, a: &[f64; D], b: &[f64; D]) -> bool {
        let len = crate::space::distance(a, b);
        let n = (len / self.resolution).ceil() as usize;
        // Same order as OMPL: interior states first, then the end state.
        (1..n).all(|k| {
            let t = k as f64 / n as f64;
            self.checker
                .is_valid(&std::array::from_fn(|i| a[i] + t * (b[i] - a[i])))
        }) && self.checker.is_valid(b)
    }
}

/// The maze's validity checker for a point robot.
///
/// States are valid when [`Maze::is_free`] holds with the padding grown by `margin`
/// metres; motions are checked exactly by [`Maze::segment_is_free`] with the same
/// margin. A margin of `r / 2` also makes OMPL's discrete motion checks at resolution
/// `r` exact: clearance is 1-Lipschitz, so every point of a segment lies within `r / 2`
/// of a checked state.
pub struct MazeValidity<'a> {
    maze: &'a Maze,
    margin: f64,
}

impl<'a> MazeValidity<'a> {
    /// Checker at the maze's own padding.
    pub fn new(maze: &'a Maze) -> Self {
        Self { maze, margin: 0.0 }
    }

    /// Checker with the padding grown by a further `margin` metres.
    pub fn with_margin(maze: &'a Maze, margin: f64) -> Self {
        Self { maze, margin }
    }
}

impl StateValidityChecker<2> for MazeValidity<'_> {
    #[inline]
    fn is_valid(&self, q: &[f64; 2]) -> bool {
        if self.margin == 0.0 {
            self.maze.is_free(*q)
        } else {
            self.maze.is_free_with_margin(*q, self.margin)
        }
    }
}

impl MotionValidator<2> for MazeValidity<'_> {
    #[inline]
    fn check_motion(&self, a: &[f64; 2], b: &[f64; 2]) -> bool {
        if self.margin == 0.0 {
            self.maze.segment_is_free(*a, *b)
        } else {
            self.maze.in_bounds(*a)
                && self.maze.in_bounds(*b)
                && !self
                    .maze
                    .padded_walls()
                    .iter()
                    .any(|w| w.inflated(self.margin).segment_hits_interior(*a, *b))
        }
    }
}
