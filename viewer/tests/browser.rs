//! A real browser draws our self-contained HTML: headless Chromium screenshots an arm plan
//! and a maze plan, and the robot, the obstacles, the walls and the markers appear in the
//! colours of the style at the pixels where the camera's projection puts them.
//!
//! Needs Debian's `chromium` (`cargo xtask test` installs it when missing).

use std::path::{Path, PathBuf};
use std::process::Command as Process;

use ambient_scenes::arm::queries::{sample_query, ArmQueryConfig};
use ambient_scenes::arm::{ArmScene, TargetClass, PANDA_HOME};
use ambient_scenes::Maze;
use ambient_viewer::assets::ViewerFiles;
use ambient_viewer::camera::{arm_camera, maze_camera, robot_spheres, MESHCAT_VERTICAL_FOV_DEG};
use ambient_viewer::html::write_html;
use ambient_viewer::view::{build_view, ViewPlan, ViewQuery, ViewScene};
use ambient_viewer::Style;
use nalgebra::{Point3, Vector3};

const WIDTH: usize = 800;
const HEIGHT: usize = 600;
/// meshcat's default camera: `PerspectiveCamera(75, …)`, vertical field of view in degrees.
const FOV_DEG: f64 = MESHCAT_VERTICAL_FOV_DEG;

struct Image {
    rgb: Vec<[u8; 3]>,
}

impl Image {
    fn at(&self, x: usize, y: usize) -> [u8; 3] {
        self.rgb[y * WIDTH + x]
    }

    /// Fraction of the pixels in the (2r+1)² window around (x, y) that pass `test`.
    fn window(&self, (x, y): (usize, usize), r: usize, test: impl Fn([u8; 3]) -> bool) -> f64 {
        let (mut hit, mut all) = (0, 0);
        for yy in y.saturating_sub(r)..(y + r + 1).min(HEIGHT) {
            for xx in x.saturating_sub(r)..(x + r + 1).min(WIDTH) {
                all += 1;
                hit += test(self.at(xx, yy)) as usize;
            }
        }
        hit as f64 / all as f64
    }

    fn fraction(&self, test: impl Fn([u8; 3]) -> bool) -> f64 {
        self.rgb.iter().filter(|p| test(**p)).count() as f64 / self.rgb.len() as f64
    }
}

fn screenshot(html: &Path) -> Image {
    let png = html.with_extension("png");
    let out = Process::new("chromium")
        .args([
            "--headless",
            "--no-sandbox",
            "--hide-scrollbars",
            &format!("--window-size={WIDTH},{HEIGHT}"),
            "--virtual-time-budget=8000",
            &format!("--screenshot={}", png.display()),
        ])
        .arg(format!("file://{}", html.display()))
        .output()
        .expect("chromium runs (cargo xtask test installs Debian's chromium when missing)");
    assert!(
        png.is_file(),
        "no screenshot: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let decoder = png::Decoder::new(std::fs::File::open(&png).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width as usize, info.height as usize), (WIDTH, HEIGHT));
    let channels = info.color_type.samples();
    let rgb = buf[..info.buffer_size()]
        .chunks_exact(channels)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    Image { rgb }
}

/// The pixel where a perspective camera at `eye` looking at `target` (z up) puts `p`.
fn project(eye: [f64; 3], target: [f64; 3], p: [f64; 3]) -> (usize, usize) {
    let (e, t, p) = (Point3::from(eye), Point3::from(target), Point3::from(p));
    let f = (t - e).normalize();
    let r = f.cross(&Vector3::z()).normalize();
    let u = r.cross(&f);
    let d = p - e;
    let (x, y, z) = (d.dot(&r), d.dot(&u), d.dot(&f));
    assert!(z > 0.0, "point behind the camera");
    let tan = (FOV_DEG.to_radians() / 2.0).tan();
    let aspect = WIDTH as f64 / HEIGHT as f64;
    let (nx, ny) = (x / (z * tan * aspect), y / (z * tan));
    assert!(nx.abs() < 1.0 && ny.abs() < 1.0, "point outside the view");
    (
        ((nx + 1.0) / 2.0 * WIDTH as f64) as usize,
        ((1.0 - ny) / 2.0 * HEIGHT as f64) as usize,
    )
}

fn rgb(c: u32) -> [i32; 3] {
    [
        (c >> 16 & 0xff) as i32,
        (c >> 8 & 0xff) as i32,
        (c & 0xff) as i32,
    ]
}

/// The dominant channel of `color` leads the others in the pixel by a margin, as it does
/// in the colour itself (shading scales all channels, it does not change the hue much).
fn hue_of(color: u32) -> impl Fn([u8; 3]) -> bool {
    let c = rgb(color);
    let top = (0..3).max_by_key(|&k| c[k]).unwrap();
    move |p: [u8; 3]| {
        let p = p.map(i32::from);
        (0..3).all(|k| k == top || p[top] - p[k] > (c[top] - c[k]) / 3)
    }
}

/// Nearly grey and dark: the maze's walls.
fn dark_grey(p: [u8; 3]) -> bool {
    let (lo, hi) = (*p.iter().min().unwrap(), *p.iter().max().unwrap());
    hi < 110 && hi - lo < 20
}

fn files() -> ViewerFiles {
    ViewerFiles::from_venv().expect("the venv's meshcat wheel (cargo xtask venv)")
}

fn out_dir() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// The world direction of the ray through pixel `px` of the camera at `eye` looking at
/// `target` (the inverse of [`project`]).
fn ray(eye: [f64; 3], target: [f64; 3], px: (usize, usize)) -> Vector3<f64> {
    let (e, t) = (Point3::from(eye), Point3::from(target));
    let f = (t - e).normalize();
    let r = f.cross(&Vector3::z()).normalize();
    let u = r.cross(&f);
    let tan = (FOV_DEG.to_radians() / 2.0).tan();
    let aspect = WIDTH as f64 / HEIGHT as f64;
    let nx = (px.0 as f64 + 0.5) / WIDTH as f64 * 2.0 - 1.0;
    let ny = 1.0 - (px.1 as f64 + 0.5) / HEIGHT as f64 * 2.0;
    (f + r * (nx * tan * aspect) + u * (ny * tan)).normalize()
}

enum Hit {
    Obstacle,
    /// Inside or within 3 cm of a robot collision sphere (the meshes lie inside them).
    Robot,
    Nothing,
}

/// What a ray from `eye` along `dir` meets first, marched in 2 mm steps up to 5 m.
fn first_hit(
    scene: &ArmScene,
    spheres: &[(Vector3<f64>, f64)],
    eye: [f64; 3],
    dir: Vector3<f64>,
) -> Hit {
    let e = Vector3::from(eye);
    for k in 0..2500 {
        let x = e + dir * (0.002 * k as f64);
        if spheres.iter().any(|(c, r)| (x - c).norm() < r + 0.03) {
            return Hit::Robot;
        }
        if scene
            .checker()
            .obstacles()
            .iter()
            .any(|o| o.signed_distance(&x) < 0.0)
        {
            return Hit::Obstacle;
        }
    }
    Hit::Nothing
}

/// The camera the arm view had before it was chosen per plan: ahead of the base and to
/// its right, beyond the shelf (kept here to show what the choice fixes).
fn fixed_arm_camera(scene: &ArmScene) -> ([f64; 3], [f64; 3]) {
    let b = scene.base().translation.vector;
    (
        [b.x + 0.4, b.y, b.z + 0.4],
        [b.x + 1.7, b.y - 1.2, b.z + 1.0],
    )
}

#[test]
fn an_arm_goal_inside_a_shelf_cavity_is_in_sight_of_the_chosen_camera() {
    let scene = ArmScene::default_shelf();
    let cfg = ArmQueryConfig::default();
    let style = Style::default();
    let queries: Vec<_> = (0..200)
        .filter_map(|i| sample_query(&scene, 5, i, &cfg))
        .filter(|q| q.goal_end.class == TargetClass::ShelfCavity)
        .take(3)
        .collect();
    assert_eq!(queries.len(), 3, "the shelf scene has cavity goals");
    let dir = out_dir();
    let (mut seen, mut seen_before) = (0, 0);
    for (k, aq) in queries.iter().enumerate() {
        // The robot stays at the start, so the goal marker is never under the hand.
        let query = ViewQuery {
            start: aq.start.clone(),
            goal: aq.goal.clone(),
            plans: vec![ViewPlan::new("stay", vec![aq.start.clone(); 2], None)],
        };
        let view = ViewScene::Arm(Box::new(scene.clone()));
        let commands = build_view(&view, Some(&query), &style).unwrap();
        let html = dir.path().join(format!("cavity-{k}.html"));
        write_html(&commands, &files(), "cavity", &html).unwrap();
        let img = screenshot(&html);
        let g = scene.robot().end_effector_position(scene.base(), &aq.goal);
        let g = [g.x, g.y, g.z];
        let (target, eye) = arm_camera(&scene, Some(&query), &style.arm_framing);
        let px = project(eye, target, g);
        let f = img.window(px, 2, hue_of(style.goal));
        seen += (f > 0.5) as usize;
        // The same page under the old fixed camera, for the record.
        let (t0, e0) = fixed_arm_camera(&scene);
        let mut old = commands.clone();
        old.extend(ambient_viewer::camera::camera(t0, e0));
        let html0 = dir.path().join(format!("cavity-{k}-fixed.html"));
        write_html(&old, &files(), "cavity", &html0).unwrap();
        let img0 = screenshot(&html0);
        let f0 = img0.window(project(e0, t0, g), 2, hue_of(style.goal));
        seen_before += (f0 > 0.5) as usize;
        println!("query {k}: goal marker {f:.2} in its colour (fixed camera: {f0:.2})");
    }
    println!("goal markers seen: {seen} of 3 (fixed camera: {seen_before} of 3)");
    assert_eq!(seen, 3, "every cavity goal is in sight");
}

#[test]
fn an_arm_plan_is_drawn_robot_and_obstacles_where_the_camera_puts_them() {
    let scene = ArmScene::default_shelf();
    // The plan stays at home, so the robot is there whatever point of the animation
    // the screenshot catches.
    let q = PANDA_HOME.to_vec();
    let query = ViewQuery {
        start: q.clone(),
        goal: q.clone(),
        plans: vec![ViewPlan::new("home", vec![q.clone(), q.clone()], None)],
    };
    let style = Style::default();
    let view = ViewScene::Arm(Box::new(scene.clone()));
    let commands = build_view(&view, Some(&query), &style).unwrap();
    let dir = out_dir();
    let html: PathBuf = dir.path().join("arm.html");
    write_html(&commands, &files(), "arm", &html).unwrap();
    let img = screenshot(&html);
    let (target, eye) = arm_camera(&scene, Some(&query), &style.arm_framing);

    // The robot: its upper arm and forearm links.
    let poses = scene.robot().link_poses(scene.base(), &q);
    let robot = hue_of(style.robot);
    for link in ["panda_link3", "panda_link4", "panda_link5"] {
        let l = scene.robot().link_index(link).unwrap();
        let p = poses[l].translation.vector;
        let px = project(eye, target, [p.x, p.y, p.z]);
        let f = img.window(px, 6, &robot);
        assert!(
            f > 0.2,
            "{link} at pixel {px:?}: {f:.2} of the window in the robot's colour"
        );
    }
    // The obstacles: wherever a ray through a pixel of a coarse grid first meets an
    // obstacle (marched through the scene's own signed distances), and no robot sphere
    // lies near that ray, the page shows the obstacles' colour.
    let wood = hue_of(style.obstacles);
    let spheres = robot_spheres(&scene, &q);
    let (mut agree, mut rays) = (0, 0);
    for gy in 1..8 {
        for gx in 1..10 {
            let px = (gx * WIDTH / 10, gy * HEIGHT / 8);
            if let Hit::Obstacle = first_hit(&scene, &spheres, eye, ray(eye, target, px)) {
                rays += 1;
                agree += (img.window(px, 1, &wood) > 0.5) as usize;
            }
        }
    }
    assert!(rays >= 10, "only {rays} grid rays meet an obstacle");
    assert!(
        agree as f64 >= 0.85 * rays as f64,
        "{agree} of {rays} pixels whose ray meets an obstacle show its colour"
    );
    // And the page is not blank elsewhere: each kind covers a sensible share.
    assert!(
        img.fraction(&robot) > 0.005,
        "robot pixels {}",
        img.fraction(&robot)
    );
    assert!(
        img.fraction(&wood) > 0.05,
        "obstacle pixels {}",
        img.fraction(&wood)
    );
}

#[test]
fn a_maze_plan_is_drawn_walls_and_markers_where_the_camera_puts_them() {
    let maze = Maze::default_maze();
    let (start, goal) = (vec![0.5, 0.5], vec![4.5, 4.5]);
    let query = ViewQuery {
        start: start.clone(),
        goal: goal.clone(),
        plans: vec![ViewPlan::new(
            "straight",
            vec![start.clone(), goal.clone()],
            None,
        )],
    };
    let style = Style::default();
    let view = ViewScene::Maze(Box::new(maze.clone()));
    let commands = build_view(&view, Some(&query), &style).unwrap();
    let dir = out_dir();
    let html = dir.path().join("maze.html");
    write_html(&commands, &files(), "maze", &html).unwrap();
    let img = screenshot(&html);
    let (target, eye) = maze_camera(&maze);
    let z = style.wall_height;

    let mut seen = 0;
    for w in maze.walls() {
        let px = project(eye, target, [w.center[0], w.center[1], z]);
        seen += (img.window(px, 1, dark_grey) > 0.5) as usize;
    }
    // Walls are drawn where they are (a thin one may be hidden under a marker or a line).
    assert!(
        seen as f64 >= 0.8 * maze.walls().len() as f64,
        "{seen} of {} walls seen at their centres",
        maze.walls().len()
    );
    let zm = style.wall_height * 1.05;
    for (what, p, color) in [("start", &start, style.start), ("goal", &goal, style.goal)] {
        let px = project(eye, target, [p[0], p[1], zm]);
        let f = img.window(px, 3, hue_of(color));
        assert!(
            f > 0.5,
            "{what} marker at pixel {px:?}: {f:.2} in its colour"
        );
    }
    // The straight plan crosses walls: its collisions are marked red somewhere.
    assert!(img.fraction(hue_of(style.collision)) > 0.0005);
}
