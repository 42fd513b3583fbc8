//! What a view shows for one query: its start, goal and plans (`[H, dof]` waypoints
//! with their times), the plain data the camera framing and the scene drawing both read.

/// One plan: waypoints `[H, dof]` and their times (s).
#[derive(Debug, Clone, PartialEq)]
pub struct ViewPlan {
    /// Its name in the controls (`/plans/<label>`): letters, digits, `-` and `_`.
    pub label: String,
    pub waypoints: Vec<Vec<f64>>,
    /// Waypoint times (s), increasing; `None`: for the arm, the fastest constant speed
    /// per segment within the joint velocity limits; for the maze, k / (H − 1).
    pub times: Option<Vec<f64>>,
    /// Drawn in the plan colour (the selected candidate); the others in the other colour.
    pub highlight: bool,
}

impl ViewPlan {
    /// A highlighted plan.
    pub fn new(label: &str, waypoints: Vec<Vec<f64>>, times: Option<Vec<f64>>) -> Self {
        Self {
            label: label.to_string(),
            waypoints,
            times,
            highlight: true,
        }
    }
}

/// A start, a goal and the plans to show for them.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewQuery {
    pub start: Vec<f64>,
    pub goal: Vec<f64>,
    pub plans: Vec<ViewPlan>,
}
