//! Colours and sizes of a view (0xRRGGBB colours, metres).

use serde::{Deserialize, Serialize};

use crate::camera::ArmFraming;

/// How a view draws things. The defaults keep every kind of object a distinct hue, so a
/// screenshot can tell the robot, the obstacles and the plans apart.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Style {
    /// The background gradient, top and bottom (neutral grey: every object's hue stands out).
    pub background_top: u32,
    pub background_bottom: u32,
    /// The arm's links.
    pub robot: u32,
    /// The arm's collision spheres.
    pub robot_spheres: u32,
    /// Show the collision spheres at first (else they wait, hidden, in the controls).
    pub show_robot_spheres: bool,
    /// Show the arm scene's target volumes at first.
    pub show_points_of_interest: bool,
    /// Opacity of the collision spheres.
    pub robot_sphere_opacity: f64,
    /// The arm scene's obstacles.
    pub obstacles: u32,
    /// The arm scene's target volumes (points of interest).
    pub points_of_interest: u32,
    /// The maze's walls.
    pub walls: u32,
    /// The maze's walls grown by the padding (the region plans should avoid).
    pub padded_walls: u32,
    /// Opacity of the padded walls.
    pub padded_wall_opacity: f64,
    /// Wall height (m): the maze is 2-D, drawn as boxes on the z = 0 plane.
    pub wall_height: f64,
    /// A plan drawn alone, or the selected candidate of best-of-N.
    pub plan: u32,
    /// The other candidates and other planners' plans.
    pub other_plans: u32,
    /// Start marker.
    pub start: u32,
    /// Goal marker.
    pub goal: u32,
    /// Radius of the start, goal and waypoint markers (m; maze units for the maze).
    pub marker_radius: f64,
    /// Penetration within the success threshold.
    pub tolerated_collision: u32,
    /// Penetration beyond the success threshold.
    pub collision: u32,
    /// Frames per second of the arm's animation (its key times are real seconds × fps).
    pub fps: f64,
    /// Straight joint-space sub-steps drawn per segment of the end-effector path.
    pub path_substeps: usize,
    /// How the arm view's camera is placed to see the plan (`crate::camera`).
    pub arm_framing: ArmFraming,
}

impl Default for Style {
    fn default() -> Self {
        Self {
            background_top: 0xf4f4f4,
            background_bottom: 0xb8b8b8,
            robot: 0x5050e0,
            robot_spheres: 0x7fbfff,
            show_robot_spheres: false,
            show_points_of_interest: false,
            robot_sphere_opacity: 0.4,
            obstacles: 0xb07a40,
            points_of_interest: 0x40c0c0,
            walls: 0x383838,
            padded_walls: 0x909090,
            padded_wall_opacity: 0.3,
            wall_height: 0.2,
            plan: 0x12a33a,
            other_plans: 0xa0a0a0,
            start: 0x2050ff,
            goal: 0xff7a00,
            marker_radius: 0.04,
            tolerated_collision: 0xffb000,
            collision: 0xe01010,
            fps: 30.0,
            path_substeps: 4,
            arm_framing: ArmFraming::default(),
        }
    }
}
