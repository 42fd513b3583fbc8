//! Scenes and plans as meshcat commands: the maze and the arm, one or several plans of a
//! query, collisions marked with their depth.
//!
//! Paths (each a toggle in meshcat's controls):
//! - `/scene/walls`, `/scene/padded_walls`, `/scene/bounds` (maze); `/scene/obstacles/<name>`,
//!   `/scene/points_of_interest/<name>` (arm, hidden at first);
//! - `/robot/<link>` (the Panda's meshes, moved by the animation), `/robot_spheres/<link>`
//!   (its collision spheres, hidden at first);
//! - `/query/start`, `/query/goal`;
//! - `/plans/<label>/path` (the plan, or the end-effector path for the arm),
//!   `/plans/<label>/waypoints`, and `/plans/<label>/collisions/waypoint_<k>_depth_<d>m`
//!   for each waypoint in collision, red beyond the success threshold.
//!
//! ```
//! use ambient_viewer::view::{build_view, ViewPlan, ViewQuery, ViewScene};
//! use ambient_viewer::Style;
//! let scene = ViewScene::Maze(Box::new(ambient_scenes::Maze::default_maze()));
//! let query = ViewQuery {
//!     start: vec![0.5, 0.5],
//!     goal: vec![4.5, 4.5],
//!     plans: vec![ViewPlan::new("plan", vec![vec![0.5, 0.5], vec![4.5, 4.5]], None)],
//! };
//! let commands = build_view(&scene, Some(&query), &Style::default()).unwrap();
//! assert!(commands.iter().any(|c| matches!(c,
//!     ambient_viewer::Command::SetObject { path, .. } if path == "/plans/plan/path")));
//! ```

use nalgebra::{Isometry3, Matrix4, Rotation3, UnitQuaternion, Vector3};

use ambient_scenes::arm::{ArmScene, Shape, VisualGeometry};
use ambient_scenes::Maze;

use crate::assets;
use crate::camera::{arm_camera, camera, maze_camera};
use crate::error::{Result, ViewerError};
use crate::mesh::TriangleMesh;
use crate::protocol::{
    Clip, Command, Geometry, Key, Material, ObjectKind, PathClip, PropertyValue, SceneObject, Track,
};
pub use crate::query::{ViewPlan, ViewQuery};
use crate::style::Style;

/// The success rule's penetration threshold of the arm (m), as `SuccessCriteria::arm()`.
pub const ARM_PENETRATION_THRESHOLD: f64 = 0.02;

/// A scene to draw: the datasets' scene enum (a maze or an arm scene).
pub type ViewScene = ambient_datasets::DatasetScene;

/// Checks that every configuration of `query` has the scene's dof and finite values.
pub fn check_query(scene: &ViewScene, query: &ViewQuery) -> Result<()> {
    let dof = scene.dof();
    let check = |what: String, q: &[f64]| -> Result<()> {
        if q.len() != dof {
            return Err(ViewerError::argument(
                &what,
                format!("{} values", q.len()),
                format!("scene {} has {dof} coordinates per waypoint", scene.name()),
            ));
        }
        if let Some(v) = q.iter().find(|v| !v.is_finite()) {
            return Err(ViewerError::argument(&what, v, "values must be finite"));
        }
        Ok(())
    };
    check("start".into(), &query.start)?;
    check("goal".into(), &query.goal)?;
    for p in &query.plans {
        if p.label.is_empty()
            || !p
                .label
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(ViewerError::argument(
                "plan label",
                &p.label,
                "use letters, digits, '-' and '_' (it is a meshcat path)",
            ));
        }
        if p.waypoints.is_empty() {
            return Err(ViewerError::argument(
                &format!("plan {}", p.label),
                "0 waypoints",
                "a plan needs at least one waypoint",
            ));
        }
        for (k, w) in p.waypoints.iter().enumerate() {
            check(format!("plan {} waypoint {k}", p.label), w)?;
        }
        if let Some(t) = &p.times {
            if t.len() != p.waypoints.len() {
                return Err(ViewerError::argument(
                    &format!("plan {} times", p.label),
                    format!("{} values", t.len()),
                    format!("the plan has {} waypoints", p.waypoints.len()),
                ));
            }
            if t.iter().any(|v| !v.is_finite()) || t.windows(2).any(|w| w[1] < w[0]) {
                return Err(ViewerError::argument(
                    &format!("plan {} times", p.label),
                    format!("{t:?}"),
                    "times must be finite and non-decreasing",
                ));
            }
        }
    }
    Ok(())
}

/// The commands that draw `scene` and, if given, `query` with its plans.
pub fn build_view(
    scene: &ViewScene,
    query: Option<&ViewQuery>,
    style: &Style,
) -> Result<Vec<Command>> {
    if let Some(q) = query {
        check_query(scene, q)?;
    }
    let mut out = Vec::new();
    for (property, color) in [
        ("top_color", style.background_top),
        ("bottom_color", style.background_bottom),
    ] {
        out.push(Command::set_property(
            "/Background",
            property,
            PropertyValue::Vector(rgb(color).map(f64::from).to_vec()),
        ));
    }
    match scene {
        ViewScene::Maze(m) => {
            maze_scene(m, style, &mut out);
            if let Some(q) = query {
                maze_query(m, q, style, &mut out);
            }
        }
        ViewScene::Arm(a) => {
            arm_scene(a, style, &mut out)?;
            match query {
                Some(q) => arm_query(a, q, style, &mut out),
                None => pose_robot(a, &a.home(), &mut out),
            }
            let (target, eye) = arm_camera(a, query, &style.arm_framing);
            out.extend(camera(target, eye));
        }
    }
    Ok(out)
}

fn mesh(path: &str, geometry: Geometry, color: u32, opacity: f64) -> Command {
    Command::set_object(
        path,
        SceneObject::mesh(geometry, Material::phong(color, opacity)),
    )
}

fn hide(path: &str) -> Command {
    Command::set_property(path, "visible", PropertyValue::Bool(false))
}

fn f32_point(p: [f64; 3]) -> [f32; 3] {
    [p[0] as f32, p[1] as f32, p[2] as f32]
}

fn line(path: &str, points: &[[f64; 3]], color: u32) -> Command {
    let pts: Vec<[f32; 3]> = points.iter().map(|p| f32_point(*p)).collect();
    Command::set_object(
        path,
        SceneObject::new(
            ObjectKind::Line,
            Geometry::points(&pts, None),
            Material::line(color),
        ),
    )
}

fn points(path: &str, points: &[[f64; 3]], color: u32, size: f64) -> Command {
    let pts: Vec<[f32; 3]> = points.iter().map(|p| f32_point(*p)).collect();
    let colors = vec![rgb(color); pts.len()];
    Command::set_object(
        path,
        SceneObject::new(
            ObjectKind::Points,
            Geometry::points(&pts, Some(&colors)),
            Material::points(size),
        ),
    )
}

/// 0xRRGGBB as RGB in [0, 1].
fn rgb(color: u32) -> [f32; 3] {
    [
        ((color >> 16) & 0xff) as f32 / 255.0,
        ((color >> 8) & 0xff) as f32 / 255.0,
        (color & 0xff) as f32 / 255.0,
    ]
}

fn ball(path: &str, at: [f64; 3], radius: f64, color: u32) -> Vec<Command> {
    vec![
        mesh(path, Geometry::sphere(radius), color, 1.0),
        Command::set_transform(path, &Isometry3::translation(at[0], at[1], at[2])),
    ]
}

/// A depth as a path element: `0.0312m` (meshcat shows it in the controls).
fn depth_name(depth: f64) -> String {
    format!("{depth:.4}m")
}

// ---------------------------------------------------------------- maze

fn maze_scene(maze: &Maze, style: &Style, out: &mut Vec<Command>) {
    let h = style.wall_height;
    for (k, w) in maze.walls().iter().enumerate() {
        let path = format!("/scene/walls/wall_{k:03}");
        out.push(mesh(
            &path,
            Geometry::box_([2.0 * w.half_extents[0], 2.0 * w.half_extents[1], h]),
            style.walls,
            1.0,
        ));
        out.push(Command::set_transform(
            &path,
            &Isometry3::translation(w.center[0], w.center[1], h / 2.0),
        ));
    }
    for (k, w) in maze.padded_walls().iter().enumerate() {
        let path = format!("/scene/padded_walls/wall_{k:03}");
        // Slightly lower than the walls so the walls' tops stay visible through it.
        out.push(mesh(
            &path,
            Geometry::box_([2.0 * w.half_extents[0], 2.0 * w.half_extents[1], 0.5 * h]),
            style.padded_walls,
            style.padded_wall_opacity,
        ));
        out.push(Command::set_transform(
            &path,
            &Isometry3::translation(w.center[0], w.center[1], h / 4.0),
        ));
    }
    let b = maze.bounds();
    let (lo, hi) = (b.lower, b.upper);
    out.push(line(
        "/scene/bounds",
        &[
            [lo[0], lo[1], 0.0],
            [hi[0], lo[1], 0.0],
            [hi[0], hi[1], 0.0],
            [lo[0], hi[1], 0.0],
            [lo[0], lo[1], 0.0],
        ],
        style.walls,
    ));
    let (target, eye) = maze_camera(maze);
    out.extend(camera(target, eye));
}

fn maze_query(maze: &Maze, q: &ViewQuery, style: &Style, out: &mut Vec<Command>) {
    // Markers and plans float just above the walls, so a top view shows them.
    let z = style.wall_height * 1.05;
    let r = style.marker_radius * 2.0;
    out.extend(ball(
        "/query/start",
        [q.start[0], q.start[1], z],
        r,
        style.start,
    ));
    out.extend(ball(
        "/query/goal",
        [q.goal[0], q.goal[1], z],
        r,
        style.goal,
    ));
    for p in &q.plans {
        let base = format!("/plans/{}", p.label);
        let pts: Vec<[f64; 3]> = p.waypoints.iter().map(|w| [w[0], w[1], z]).collect();
        let color = if p.highlight {
            style.plan
        } else {
            style.other_plans
        };
        out.push(line(&format!("{base}/path"), &pts, color));
        out.push(points(&format!("{base}/waypoints"), &pts, color, r * 0.5));
        for (k, w) in p.waypoints.iter().enumerate() {
            let depth = maze.penetration([w[0], w[1]]);
            if depth > 0.0 {
                let path = format!(
                    "{base}/collisions/waypoint_{k:03}_depth_{}",
                    depth_name(depth)
                );
                out.extend(ball(&path, pts[k], r * 0.6, style.collision));
            }
        }
        for (k, s) in p.waypoints.windows(2).enumerate() {
            let (a, b) = ([s[0][0], s[0][1]], [s[1][0], s[1][1]]);
            if maze.penetration(a) <= 0.0
                && maze.penetration(b) <= 0.0
                && !maze.segment_is_free_unpadded(a, b)
            {
                let path = format!("{base}/collisions/segment_{k:03}");
                out.push(line(&path, &[pts[k], pts[k + 1]], style.collision));
            }
        }
    }
}

// ---------------------------------------------------------------- arm

/// three.js cylinders stand along y, ours (and URDF's) along z: a quarter turn about x.
fn y_to_z() -> Matrix4<f64> {
    Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2).to_homogeneous()
}

fn shape_commands(path: &str, shape: &Shape, color: u32, opacity: f64) -> Vec<Command> {
    let y_to_z = y_to_z();
    match *shape {
        Shape::Box { half_extents: h } => vec![mesh(
            path,
            Geometry::box_([2.0 * h[0], 2.0 * h[1], 2.0 * h[2]]),
            color,
            opacity,
        )],
        Shape::Sphere { radius } => vec![mesh(path, Geometry::sphere(radius), color, opacity)],
        Shape::Cylinder { radius, length } => vec![Command::set_object(
            path,
            SceneObject::mesh(
                Geometry::cylinder(radius, length),
                Material::phong(color, opacity),
            )
            .with_matrix(&y_to_z),
        )],
        Shape::Capsule { radius, length } => {
            // meshcat's three.js has no capsule: a cylinder and two end balls.
            let mut v = vec![Command::set_object(
                &format!("{path}/body"),
                SceneObject::mesh(
                    Geometry::cylinder(radius, length),
                    Material::phong(color, opacity),
                )
                .with_matrix(&y_to_z),
            )];
            for (name, z) in [("cap_top", length / 2.0), ("cap_bottom", -length / 2.0)] {
                let p = format!("{path}/{name}");
                v.push(mesh(&p, Geometry::sphere(radius), color, opacity));
                v.push(Command::set_transform(
                    &p,
                    &Isometry3::translation(0.0, 0.0, z),
                ));
            }
            v
        }
    }
}

fn arm_scene(scene: &ArmScene, style: &Style, out: &mut Vec<Command>) -> Result<()> {
    for (o, spec) in scene
        .checker()
        .obstacles()
        .iter()
        .zip(&scene.spec().obstacles)
    {
        let path = format!("/scene/obstacles/{}", path_name(&spec.name));
        out.extend(shape_commands(&path, &o.shape, style.obstacles, 1.0));
        out.push(Command::set_transform(&path, &o.pose));
    }
    for poi in &scene.spec().points_of_interest {
        let path = format!("/scene/points_of_interest/{}", path_name(&poi.name));
        let lo = poi.point_at([0.0; 3]);
        let hi = poi.point_at([1.0; 3]);
        let size = [
            (hi.x - lo.x).abs().max(1e-3),
            (hi.y - lo.y).abs().max(1e-3),
            (hi.z - lo.z).abs().max(1e-3),
        ];
        let c = (lo + hi) / 2.0;
        out.push(mesh(
            &path,
            Geometry::box_(size),
            style.points_of_interest,
            0.3,
        ));
        out.push(Command::set_transform(
            &path,
            &Isometry3::translation(c.x, c.y, c.z),
        ));
    }
    if !style.show_points_of_interest {
        out.push(hide("/scene/points_of_interest"));
    }
    let robot = scene.robot();
    let links = robot.links();
    for (k, v) in robot.visuals().iter().enumerate() {
        let path = format!("/robot/{}/visual_{k}", path_name(&links[v.link].name));
        let origin = v.origin.to_homogeneous();
        let object = match &v.geometry {
            VisualGeometry::Mesh { filename, scale } => {
                let text = assets::mesh(filename).ok_or_else(|| {
                    ViewerError::invalid(
                        "<robot URDF>",
                        format!("link[{}].visual.mesh.filename", links[v.link].name),
                        filename,
                        "this build ships no such mesh (it ships the Panda's)",
                    )
                })?;
                let s = Matrix4::new_nonuniform_scaling(&Vector3::from(*scale));
                let triangles = TriangleMesh::from_obj(text, filename)?;
                SceneObject::mesh(
                    Geometry::triangles(&triangles),
                    Material::phong(style.robot, 1.0),
                )
                .with_matrix(&(origin * s))
            }
            VisualGeometry::Box { size } => {
                SceneObject::mesh(Geometry::box_(*size), Material::phong(style.robot, 1.0))
                    .with_matrix(&origin)
            }
            VisualGeometry::Sphere { radius } => {
                SceneObject::mesh(Geometry::sphere(*radius), Material::phong(style.robot, 1.0))
                    .with_matrix(&origin)
            }
            VisualGeometry::Cylinder { radius, length }
            | VisualGeometry::Capsule { radius, length } => SceneObject::mesh(
                Geometry::cylinder(*radius, *length),
                Material::phong(style.robot, 1.0),
            )
            .with_matrix(&(origin * y_to_z())),
        };
        out.push(Command::set_object(&path, object));
    }
    for (k, s) in robot.spheres().iter().enumerate() {
        let path = format!(
            "/robot_spheres/{}/sphere_{k:02}",
            path_name(&links[s.link].name)
        );
        out.push(mesh(
            &path,
            Geometry::sphere(s.radius),
            style.robot_spheres,
            style.robot_sphere_opacity,
        ));
        out.push(Command::set_transform(
            &path,
            &Isometry3::translation(s.center.x, s.center.y, s.center.z),
        ));
    }
    if !style.show_robot_spheres {
        out.push(hide("/robot_spheres"));
    }
    Ok(())
}

/// Link paths of the robot that carry meshes or spheres.
fn link_paths(scene: &ArmScene) -> Vec<(usize, Vec<String>)> {
    let robot = scene.robot();
    (0..robot.links().len())
        .map(|l| {
            let name = path_name(&robot.links()[l].name);
            let mut paths = Vec::new();
            if robot.visuals().iter().any(|v| v.link == l) {
                paths.push(format!("/robot/{name}"));
            }
            if robot.spheres().iter().any(|s| s.link == l) {
                paths.push(format!("/robot_spheres/{name}"));
            }
            (l, paths)
        })
        .filter(|(_, p)| !p.is_empty())
        .collect()
}

fn pose_robot(scene: &ArmScene, q: &[f64], out: &mut Vec<Command>) {
    let poses = scene.robot().link_poses(scene.base(), q);
    for (l, paths) in link_paths(scene) {
        for p in paths {
            out.push(Command::set_transform(&p, &poses[l]));
        }
    }
}

/// Waypoint times (s) of an arm plan: its own, or the fastest constant speed per segment
/// within the robot's velocity limits.
fn arm_times(scene: &ArmScene, p: &ViewPlan) -> Vec<f64> {
    if let Some(t) = &p.times {
        return t.clone();
    }
    ambient_planners::time_param::fastest_times(&p.waypoints, scene.robot().velocity_limits())
}

fn arm_query(scene: &ArmScene, q: &ViewQuery, style: &Style, out: &mut Vec<Command>) {
    let robot = scene.robot();
    let ee = |c: &[f64]| -> [f64; 3] {
        let p = robot.end_effector_position(scene.base(), c);
        [p.x, p.y, p.z]
    };
    let r = style.marker_radius * 0.6;
    out.extend(ball("/query/start", ee(&q.start), r, style.start));
    out.extend(ball("/query/goal", ee(&q.goal), r, style.goal));
    for p in &q.plans {
        let base = format!("/plans/{}", p.label);
        let color = if p.highlight {
            style.plan
        } else {
            style.other_plans
        };
        let mut path = Vec::new();
        for (k, w) in p.waypoints.iter().enumerate() {
            path.push(ee(w));
            if let Some(next) = p.waypoints.get(k + 1) {
                for s in 1..style.path_substeps.max(1) {
                    let u = s as f64 / style.path_substeps as f64;
                    let c: Vec<f64> = w.iter().zip(next).map(|(a, b)| a + u * (b - a)).collect();
                    path.push(ee(&c));
                }
            }
        }
        out.push(line(&format!("{base}/path"), &path, color));
        let wps: Vec<[f64; 3]> = p.waypoints.iter().map(|w| ee(w)).collect();
        out.push(points(&format!("{base}/waypoints"), &wps, color, r * 0.5));
        for (k, w) in p.waypoints.iter().enumerate() {
            let clearance = scene.checker().clearance(w);
            let depth = -clearance.minimum();
            if depth <= 0.0 {
                continue;
            }
            let group = format!(
                "{base}/collisions/waypoint_{k:03}_depth_{}",
                depth_name(depth)
            );
            for s in clearance.spheres.iter().filter(|s| s.minimum() < 0.0) {
                let c = if -s.minimum() > ARM_PENETRATION_THRESHOLD {
                    style.collision
                } else {
                    style.tolerated_collision
                };
                out.extend(ball(
                    &format!("{group}/sphere_{:02}", s.sphere),
                    [s.center.x, s.center.y, s.center.z],
                    s.radius,
                    c,
                ));
            }
        }
    }
    // The robot follows the first highlighted plan (else the first plan) at its times.
    let Some(shown) = q.plans.iter().find(|p| p.highlight).or(q.plans.first()) else {
        pose_robot(scene, &q.start, out);
        return;
    };
    pose_robot(scene, &shown.waypoints[0], out);
    out.push(arm_animation(scene, shown, style));
}

/// The link frames of `plan` by forward kinematics at its times, as one animation.
pub fn arm_animation(scene: &ArmScene, plan: &ViewPlan, style: &Style) -> Command {
    let times = arm_times(scene, plan);
    let poses: Vec<Vec<Isometry3<f64>>> = plan
        .waypoints
        .iter()
        .map(|w| scene.robot().link_poses(scene.base(), w))
        .collect();
    let mut clips = Vec::new();
    for (l, paths) in link_paths(scene) {
        let mut position = Vec::new();
        let mut quaternion = Vec::new();
        for (t, pose) in times.iter().zip(&poses) {
            let frame = t * style.fps;
            let p = pose[l].translation.vector;
            let r: UnitQuaternion<f64> = pose[l].rotation;
            position.push(Key {
                time: frame,
                value: vec![p.x, p.y, p.z],
            });
            quaternion.push(Key {
                time: frame,
                value: vec![r.i, r.j, r.k, r.w],
            });
        }
        for path in paths {
            clips.push(PathClip {
                path,
                clip: Clip {
                    fps: style.fps,
                    name: "default".into(),
                    tracks: vec![
                        Track {
                            name: ".position".into(),
                            kind: "vector3",
                            keys: position.clone(),
                        },
                        Track {
                            name: ".quaternion".into(),
                            kind: "quaternion",
                            keys: quaternion.clone(),
                        },
                    ],
                },
            });
        }
    }
    Command::set_animation(clips, true, 1)
}

/// A name safe as one meshcat path element.
fn path_name(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c == '/' || c.is_whitespace() {
                '_'
            } else {
                c
            }
        })
        .collect()
}
