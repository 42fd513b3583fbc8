//! The bytes our encoder writes decode to what meshcat-python's own command classes
//! produce for the same objects (`python/ambient_ref/meshcat_protocol.py`, run in the
//! project's venv with the pinned meshcat wheel).

use std::path::PathBuf;
use std::process::Command as Process;

use ambient_scenes::arm::{ArmScene, PANDA_HOME};
use ambient_viewer::mesh::TriangleMesh;
use ambient_viewer::protocol::{
    Command, Geometry, Material, ObjectKind, PropertyValue, SceneObject,
};
use ambient_viewer::view::{arm_animation, ViewPlan};
use ambient_viewer::Style;
use nalgebra::{Isometry3, Vector3};

fn venv_python() -> PathBuf {
    ambient_venv::venv_dir().join("bin").join("python")
}

fn script() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../python/ambient_ref/meshcat_protocol.py")
}

#[test]
fn commands_decode_to_what_meshcat_python_writes() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, cmd: &Command| {
        std::fs::write(
            dir.path().join(format!("{name}.msgpack")),
            cmd.encode().unwrap(),
        )
        .unwrap();
    };
    write(
        "box",
        &Command::set_object(
            "/a/box",
            SceneObject::mesh(
                Geometry::box_([1.0, 2.0, 3.0]),
                Material::phong(0xff0000, 1.0),
            ),
        ),
    );
    write(
        "sphere",
        &Command::set_object(
            "/a/sphere",
            SceneObject::mesh(Geometry::sphere(0.25), Material::phong(0x00ff00, 0.5)),
        ),
    );
    write(
        "cylinder",
        &Command::set_object(
            "/a/cylinder",
            SceneObject::mesh(Geometry::cylinder(0.1, 0.4), Material::phong(0x0000ff, 1.0)),
        ),
    );
    let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\n";
    write(
        "obj_mesh",
        &Command::set_object(
            "/a/obj",
            SceneObject::mesh(Geometry::obj(obj), Material::phong(0x808080, 1.0)),
        ),
    );
    let tri = TriangleMesh::from_obj(obj, "tetra.obj").unwrap();
    write(
        "triangles",
        &Command::set_object(
            "/a/triangles",
            SceneObject::mesh(Geometry::triangles(&tri), Material::phong(0x5050e0, 1.0)),
        ),
    );
    let pts = [[0.0f32, 0.0, 0.0], [1.0, 0.5, 0.25], [2.0, 1.0, 0.0]];
    write(
        "line",
        &Command::set_object(
            "/a/line",
            SceneObject::new(
                ObjectKind::Line,
                Geometry::points(&pts, None),
                Material::line(0x12a33a),
            ),
        ),
    );
    let colors = [[1.0f32, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    write(
        "points",
        &Command::set_object(
            "/a/points",
            SceneObject::new(
                ObjectKind::Points,
                Geometry::points(&pts, Some(&colors)),
                Material::points(0.01),
            ),
        ),
    );
    let pose = Isometry3::new(Vector3::new(1.0, 2.0, 3.0), Vector3::new(0.0, 0.0, 0.5));
    write("transform", &Command::set_transform("/a/box", &pose));
    write(
        "visible",
        &Command::set_property("/a/box", "visible", PropertyValue::Bool(false)),
    );
    write(
        "color",
        &Command::set_property(
            "/a/box",
            "color",
            PropertyValue::Vector(vec![1.0, 0.5, 0.0, 1.0]),
        ),
    );
    write("delete", &Command::delete("/a"));

    // An arm plan's animation against meshcat-python's Animation built from the same
    // link frames at the same frames.
    let scene = ArmScene::default_shelf();
    let mut q1 = PANDA_HOME.to_vec();
    q1[0] += 0.6;
    q1[3] += 0.3;
    let plan = ViewPlan::new(
        "p",
        vec![PANDA_HOME.to_vec(), q1.clone()],
        Some(vec![0.0, 1.5]),
    );
    let style = Style::default();
    write("animation", &arm_animation(&scene, &plan, &style));
    let robot = scene.robot();
    let mut frames = serde_json::Map::new();
    for (t, q) in [(0.0, PANDA_HOME.to_vec()), (1.5, q1)] {
        let poses = robot.link_poses(scene.base(), &q);
        for (l, link) in robot.links().iter().enumerate() {
            for root in ["/robot", "/robot_spheres"] {
                let carries = if root == "/robot" {
                    robot.visuals().iter().any(|v| v.link == l)
                } else {
                    robot.spheres().iter().any(|s| s.link == l)
                };
                if !carries {
                    continue;
                }
                let m = poses[l].to_homogeneous();
                let rows: Vec<Vec<f64>> = (0..4)
                    .map(|r| (0..4).map(|c| m[(r, c)]).collect())
                    .collect();
                frames
                    .entry(format!("{root}/{}", link.name))
                    .or_insert_with(|| serde_json::Value::Array(vec![]))
                    .as_array_mut()
                    .unwrap()
                    .push(serde_json::json!({"frame": t * style.fps, "matrix": rows}));
            }
        }
    }
    std::fs::write(
        dir.path().join("animation.json"),
        serde_json::to_string(&serde_json::json!({"fps": style.fps, "paths": frames})).unwrap(),
    )
    .unwrap();
    std::fs::write(
        dir.path().join("cases.json"),
        serde_json::to_string(&serde_json::json!({
            "obj": obj,
            "triangles": {"positions": tri.positions, "normals": tri.normals, "faces": tri.triangles},
            "points": pts, "colors": colors,
            "transform": (0..4).map(|r| (0..4).map(|c| pose.to_homogeneous()[(r, c)]).collect::<Vec<f64>>()).collect::<Vec<_>>(),
        }))
        .unwrap(),
    )
    .unwrap();

    let out = Process::new(venv_python())
        .arg(script())
        .arg(dir.path())
        .output()
        .expect("the venv's python runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "meshcat_protocol.py failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Every case was compared, none skipped.
    assert!(stdout.contains("12 of 12 commands equal"), "{stdout}");
}
