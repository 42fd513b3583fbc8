//! The one validation path for starts and goals given by a user: finite, the scene's
//! dof, inside the bounds or joint limits, and not in collision — for the maze outside
//! the padded walls (where the sampler puts queries), for the arm free by the scene's
//! clearance. Every command and library entry point that takes a start or goal calls
//! [`Maze::check_query`] or [`ArmScene::check_query`], so nothing downstream sees a NaN.

use crate::arm::ArmScene;
use crate::maze::Maze;

/// Why a start or goal is refused: the argument (with the coordinate or joint at fault)
/// and the rule it breaks, with the value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{argument} {rule}")]
pub struct QueryError {
    pub argument: String,
    pub rule: String,
}

impl Maze {
    /// Checks a start or goal `p` named `argument` (for example `--start`).
    ///
    /// ```
    /// use ambient_scenes::Maze;
    /// let maze = Maze::default_maze();
    /// assert!(maze.check_query(&[0.5, 0.5], "--start").is_ok());
    /// let e = maze.check_query(&[99.0, 4.5], "--goal").unwrap_err();
    /// assert!(e.to_string().starts_with("--goal = [99.0, 4.5] is outside the maze's bounds"));
    /// assert!(maze.check_query(&[0.5, f64::NAN], "--start").is_err());
    /// ```
    pub fn check_query(&self, p: &[f64], argument: &str) -> Result<(), QueryError> {
        let fail = |argument: String, rule: String| Err(QueryError { argument, rule });
        if p.len() != 2 {
            return fail(
                argument.into(),
                format!("has {} values; the maze's dof is 2 (x, y in m)", p.len()),
            );
        }
        for (i, v) in p.iter().enumerate() {
            if !v.is_finite() {
                return fail(
                    format!("{argument}[{i}]"),
                    format!("= {v} is not a finite number"),
                );
            }
        }
        let q = [p[0], p[1]];
        let b = self.bounds();
        if !self.in_bounds(q) {
            return fail(
                argument.into(),
                format!(
                    "= {p:?} is outside the maze's bounds [{}, {}] × [{}, {}] m",
                    b.lower[0], b.upper[0], b.lower[1], b.upper[1]
                ),
            );
        }
        if !self.is_free(q) {
            return fail(
                argument.into(),
                format!(
                    "= {p:?} is inside a wall or its {} m padding (signed distance {:.3} m to the padded walls); starts and goals must lie in the padded free space",
                    self.padding(),
                    self.signed_distance_padded(q)
                ),
            );
        }
        Ok(())
    }
}

impl ArmScene {
    /// Checks a start or goal configuration `q` (rad) named `argument`: the robot's
    /// length, finite, inside the joint limits, and free with the scene's clearance.
    ///
    /// ```
    /// use ambient_scenes::arm::{ArmScene, PANDA_HOME};
    /// let scene = ArmScene::default_shelf();
    /// assert!(scene.check_query(&PANDA_HOME, "--start").is_ok());
    /// let mut q = PANDA_HOME.to_vec();
    /// q[3] = 1.0; // past panda_joint4's upper limit (−0.0698 rad)
    /// assert!(scene.check_query(&q, "--goal").unwrap_err().to_string().contains("panda_joint4"));
    /// ```
    pub fn check_query(&self, q: &[f64], argument: &str) -> Result<(), QueryError> {
        self.robot()
            .check_configuration(q, argument)
            .map_err(|e| QueryError {
                argument: e.what,
                rule: e.reason,
            })?;
        let d = self.checker().signed_distance(q);
        if d < self.clearance() {
            return Err(QueryError {
                argument: argument.into(),
                rule: format!(
                    "= {q:?} has clearance {d:.4} m (negative: penetration), below the scene's {} m; starts and goals must be free",
                    self.clearance()
                ),
            });
        }
        Ok(())
    }
}
