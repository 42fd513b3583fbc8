//! Where a view's camera stands: the maze from above; the arm from the side of the
//! robot that looks into the cavities its plan reaches, chosen so that the plan's
//! end-effector path is not hidden behind the shelf's boards or the robot itself.
//!
//! A fixed camera cannot frame the arm: the shelf's open front faces the robot, so a
//! camera placed beyond the shelf looks at its back panel, and one placed straight behind
//! the robot looks through the robot. [`arm_camera`] therefore tries a grid of viewing
//! directions around the line from the plan to the robot's base ([`ArmFraming`]), counts
//! for each how many points of the plan (and the query's ends) it sees with a clear line
//! of sight, and keeps the best, nearest the preferred direction among ties.
//!
//! ```
//! use ambient_scenes::arm::ArmScene;
//! use ambient_viewer::camera::{arm_camera, ArmFraming};
//! let scene = ArmScene::default_shelf();
//! let (target, eye) = arm_camera(&scene, None, &ArmFraming::default());
//! assert!((0..3).any(|k| (eye[k] - target[k]).abs() > 0.1));
//! ```

use nalgebra::{Isometry3, Vector3};
use serde::{Deserialize, Serialize};

use ambient_scenes::arm::ArmScene;
use ambient_scenes::Maze;

use crate::protocol::{Command, PropertyValue};
use crate::query::ViewQuery;

/// Top-level paths of a view, moved together by [`camera`].
/// (meshcat's own `/Axes` moves too, so it keeps marking the world origin.)
const GROUPS: [&str; 6] = [
    "/scene",
    "/robot",
    "/robot_spheres",
    "/query",
    "/plans",
    "/Axes",
];

/// meshcat's default camera: `PerspectiveCamera(75, …)`, vertical field of view (deg).
pub const MESHCAT_VERTICAL_FOV_DEG: f64 = 75.0;

/// The camera looks at `target` from `eye` (world, m).
///
/// meshcat's orbit controls always turn the camera towards the viewer's origin (three.js
/// `lookAt` takes world coordinates, whatever frame the camera sits in), so the view's
/// groups are shifted by −`target` instead, and the camera is placed at `eye − target`
/// in its frame, which meshcat rotates to three.js's y-up: its (x, y, z) is world
/// (x, −z, y), so a world offset d is (d.x, d.z, −d.y) there.
pub fn camera(target: [f64; 3], eye: [f64; 3]) -> Vec<Command> {
    let d = [eye[0] - target[0], eye[1] - target[1], eye[2] - target[2]];
    let mut out: Vec<Command> = GROUPS
        .iter()
        .map(|g| {
            Command::set_transform(
                g,
                &Isometry3::translation(-target[0], -target[1], -target[2]),
            )
        })
        .collect();
    out.push(Command::set_property(
        "/Cameras/default/rotated/<object>",
        "position",
        PropertyValue::Vector(vec![d[0], d[2], -d[1]]),
    ));
    out
}

/// Where the maze view's camera looks from and at (world, maze units): from above and
/// slightly south of the centre.
pub fn maze_camera(maze: &Maze) -> ([f64; 3], [f64; 3]) {
    let b = maze.bounds();
    let (lo, hi) = (b.lower, b.upper);
    let c = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, 0.0];
    let size = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    (c, [c[0], c[1] - 0.35 * size, 1.15 * size])
}

/// How [`arm_camera`] searches for a viewpoint. Every candidate looks at the centre of
/// the framed points from the distance that fits them in the field of view; it costs
/// about `azimuths × elevations × points × (sight line / step) × (obstacles + robot
/// spheres)` distance evaluations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ArmFraming {
    /// Azimuth offsets tried (deg), about +z, from the horizontal direction that points
    /// from the framed points back to the robot's base (0: straight behind the robot).
    pub azimuths_deg: Vec<f64>,
    /// Elevations tried (deg above the horizontal plane through the target).
    pub elevations_deg: Vec<f64>,
    /// Among equally clear viewpoints, the one nearest this (azimuth, elevation), deg.
    pub preferred_deg: [f64; 2],
    /// Vertical field of view the framing fits into (deg; meshcat's default camera).
    pub vertical_fov_deg: f64,
    /// Distance = this × (the framed points' radius / sin(fov / 2)): room at the edges.
    pub margin: f64,
    /// Smallest framing radius (m): a plan that barely moves still shows the robot.
    pub min_radius: f64,
    /// Spacing of the samples along a sight line (m).
    pub sight_step: f64,
    /// The last stretch of a sight line that is not checked (m): the point's own
    /// surroundings (a goal just above an object, the hand at the start).
    pub near_point: f64,
    /// Points of a plan's end-effector path that are framed and checked, at most.
    pub max_points: usize,
}

impl Default for ArmFraming {
    fn default() -> Self {
        Self {
            azimuths_deg: vec![
                -75.0, -60.0, -45.0, -30.0, -15.0, 0.0, 15.0, 30.0, 45.0, 60.0, 75.0,
            ],
            elevations_deg: vec![10.0, 20.0, 30.0, 40.0, 55.0],
            preferred_deg: [35.0, 30.0],
            vertical_fov_deg: MESHCAT_VERTICAL_FOV_DEG,
            margin: 1.15,
            min_radius: 0.35,
            sight_step: 0.01,
            near_point: 0.06,
            max_points: 24,
        }
    }
}

/// The points an arm view frames (world, m): the end-effector at the query's ends and
/// along each highlighted plan, else the first (at most `max_points` per plan, evenly
/// spaced); without a query, the centres of the scene's target volumes, else a point
/// ahead of the base.
pub fn arm_focus(scene: &ArmScene, query: Option<&ViewQuery>, max_points: usize) -> Vec<[f64; 3]> {
    let robot = scene.robot();
    let ee = |c: &[f64]| -> [f64; 3] {
        let p = robot.end_effector_position(scene.base(), c);
        [p.x, p.y, p.z]
    };
    if let Some(q) = query {
        let mut out = vec![ee(&q.start), ee(&q.goal)];
        // The highlighted plans (else the first): a best-of-100 view frames its pick,
        // not all 100 candidates (which would also cost 100× the sight lines).
        let shown: Vec<_> = if q.plans.iter().any(|p| p.highlight) {
            q.plans.iter().filter(|p| p.highlight).collect()
        } else {
            q.plans.iter().take(1).collect()
        };
        for p in shown {
            let n = p.waypoints.len();
            let k = n.min(max_points.max(2));
            for i in 0..k {
                let j = if k == 1 { 0 } else { i * (n - 1) / (k - 1) };
                out.push(ee(&p.waypoints[j]));
            }
        }
        return out;
    }
    let pois: Vec<[f64; 3]> = scene
        .spec()
        .points_of_interest
        .iter()
        .map(|p| {
            let c = p.point_at([0.0; 3]);
            [c.x, c.y, c.z]
        })
        .collect();
    if !pois.is_empty() {
        return pois;
    }
    let b = scene.base().translation.vector;
    vec![[b.x + 0.5, b.y, b.z + 0.4]]
}

/// The robot's collision spheres at configuration `q`: world centres (m) and radii (m).
pub fn robot_spheres(scene: &ArmScene, q: &[f64]) -> Vec<(Vector3<f64>, f64)> {
    let robot = scene.robot();
    robot
        .sphere_centers(scene.base(), q)
        .into_iter()
        .zip(robot.spheres())
        .map(|(c, s)| (c, s.radius))
        .collect()
}

fn clear(
    scene: &ArmScene,
    spheres: &[(Vector3<f64>, f64)],
    eye: [f64; 3],
    p: [f64; 3],
    framing: &ArmFraming,
) -> bool {
    let (e, p) = (Vector3::from(eye), Vector3::from(p));
    let len = (p - e).norm();
    let checked = len - framing.near_point;
    if checked <= 0.0 {
        return true;
    }
    let n = (checked / framing.sight_step.max(1e-4)).ceil() as usize;
    let dir = (p - e) / len;
    (0..=n).all(|k| {
        let x = e + dir * (checked * k as f64 / n.max(1) as f64);
        scene
            .checker()
            .obstacles()
            .iter()
            .all(|o| o.signed_distance(&x) > 0.0)
            && spheres.iter().all(|(c, r)| (x - c).norm() > *r)
    })
}

/// Where the arm view's camera looks from and at (world, m), `(target, eye)`: the
/// viewpoint of `framing`'s grid that sees the most framed points ([`arm_focus`]) past
/// the obstacles and the robot (posed at the query's start, where the animation
/// begins), looking at the centre of those points and the robot's shoulder from the
/// distance that fits them all in the field of view.
pub fn arm_camera(
    scene: &ArmScene,
    query: Option<&ViewQuery>,
    framing: &ArmFraming,
) -> ([f64; 3], [f64; 3]) {
    let focus = arm_focus(scene, query, framing.max_points);
    let base = scene.base().translation.vector;
    // The shoulder (joint 2 of the Panda is 0.333 m above its base) is framed too.
    let shoulder = [base.x, base.y, base.z + 0.333];
    let mut lo = shoulder;
    let mut hi = shoulder;
    for p in &focus {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let target: [f64; 3] = std::array::from_fn(|k| (lo[k] + hi[k]) / 2.0);
    let radius =
        (0.5 * (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>().sqrt()).max(framing.min_radius);
    let half_fov = (framing.vertical_fov_deg / 2.0).to_radians();
    let dist = framing.margin * radius / half_fov.sin();
    // 0° azimuth: from the framed points back towards the base (behind the robot).
    let n = focus.len() as f64;
    let centroid = [0, 1].map(|k| focus.iter().map(|p| p[k]).sum::<f64>() / n);
    let (bx, by) = (base.x - centroid[0], base.y - centroid[1]);
    let heading = if bx.hypot(by) > 1e-6 {
        by.atan2(bx)
    } else {
        std::f64::consts::PI
    };
    let robot_at = query.map_or_else(|| scene.home(), |q| q.start.clone());
    let spheres = robot_spheres(scene, &robot_at);
    let eye_at = |az: f64, el: f64| -> [f64; 3] {
        let (a, e) = (heading + az.to_radians(), el.to_radians());
        [
            target[0] + dist * e.cos() * a.cos(),
            target[1] + dist * e.cos() * a.sin(),
            target[2] + dist * e.sin(),
        ]
    };
    let [pa, pe] = framing.preferred_deg;
    let mut best: Option<(usize, f64, [f64; 3])> = None;
    for &az in &framing.azimuths_deg {
        for &el in &framing.elevations_deg {
            let eye = eye_at(az, el);
            let seen = focus
                .iter()
                .filter(|p| clear(scene, &spheres, eye, **p, framing))
                .count();
            let off = (az - pa).powi(2) + (el - pe).powi(2);
            let better = match best {
                None => true,
                Some((s, o, _)) => seen > s || (seen == s && off < o),
            };
            if better {
                best = Some((seen, off, eye));
            }
        }
    }
    let eye = best.map_or_else(|| eye_at(pa, pe), |(_, _, e)| e);
    (target, eye)
}
