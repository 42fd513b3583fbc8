//! The procedural shelf-and-bin scene of the paper's arm experiment: a table, a shelf
//! unit in front of the robot, one or two open bins within reach, and objects on the
//! shelves, in the bins and on the table, with the points of interest the start/goal
//! sampler draws targets from.
//!
//! Every range is a field of [`ShelfConfig`]; the defaults follow the proportions of
//! MπNets' cubby and tabletop generators scaled to the Panda's reach (0.855 m). A
//! sampled scene is kept only if the home configuration is free and every target class
//! has a reachable IK solution; otherwise the next attempt (its own seeded stream) is
//! drawn, so the result depends on the seed alone.

use nalgebra::{Isometry3, Point3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::path::Path;

use super::ik::{self, IkConfig};
use super::scene::{
    ArmScene, ArmSceneSpec, ObstacleSpec, PointOfInterest, RobotSpec, TargetClass,
    ARM_SCENE_FORMAT, ARM_SCENE_FORMAT_VERSION,
};
use super::shape::{Pose, Shape};
use crate::error::SceneError;
use crate::seed::derived_rng;

pub use super::shelf_config::{Range, ShelfConfig};

fn uniform(rng: &mut ChaCha8Rng, r: Range) -> f64 {
    if r[0] == r[1] {
        r[0]
    } else {
        rng.gen_range(r[0]..=r[1])
    }
}

fn count(rng: &mut ChaCha8Rng, r: [usize; 2]) -> usize {
    rng.gen_range(r[0]..=r[1])
}

/// A horizontal support surface: a rectangle in a frame whose z is the surface height.
struct Support {
    frame: Isometry3<f64>,
    half: [f64; 2],
    /// Height available above the surface (m).
    headroom: f64,
    /// Index of the obstacle it belongs to (never tested against the object on it).
    obstacle: Option<usize>,
}

struct Builder {
    obstacles: Vec<ObstacleSpec>,
    pois: Vec<PointOfInterest>,
}

impl Builder {
    fn add(
        &mut self,
        name: String,
        shape: Shape,
        frame: &Isometry3<f64>,
        local: [f64; 3],
    ) -> usize {
        let pose = frame * Isometry3::translation(local[0], local[1], local[2]);
        self.obstacles.push(ObstacleSpec {
            name,
            shape,
            pose: Pose::from_isometry(&pose),
        });
        self.obstacles.len() - 1
    }

    fn poi(
        &mut self,
        name: String,
        class: TargetClass,
        frame: &Isometry3<f64>,
        local: [f64; 3],
        half: [f64; 3],
    ) {
        if half.iter().all(|h| *h > 0.0) {
            let pose = frame * Isometry3::translation(local[0], local[1], local[2]);
            self.pois.push(PointOfInterest {
                name,
                class,
                pose: Pose::from_isometry(&pose),
                half_extents: half,
            });
        }
    }
}

/// One sampled (not yet validated) scene.
fn sample(cfg: &ShelfConfig, rng: &mut ChaCha8Rng) -> ArmSceneSpec {
    let mut b = Builder {
        obstacles: Vec::new(),
        pois: Vec::new(),
    };
    let world = Isometry3::identity();
    // Table: top face at z = 0, starting table_gap in front of the base.
    let [tx, ty] = cfg.table_half_extents;
    b.add(
        "table".into(),
        Shape::Box {
            half_extents: [tx, ty, 0.5 * cfg.table_thickness],
        },
        &world,
        [cfg.table_gap + tx, 0.0, -0.5 * cfg.table_thickness],
    );
    let mut supports = vec![Support {
        frame: Isometry3::translation(cfg.table_gap + tx, 0.0, 0.0),
        half: [tx - 0.05, ty - 0.05],
        headroom: 0.3,
        obstacle: Some(0),
    }];

    // Shelf frame: origin at the bottom centre of the open front, +x into the shelf.
    let dist = uniform(rng, cfg.shelf_distance);
    let az = uniform(rng, cfg.shelf_azimuth);
    let yaw = az + uniform(rng, cfg.shelf_yaw);
    let shelf = Isometry3::from_parts(
        nalgebra::Translation3::new(dist * az.cos(), dist * az.sin(), 0.0),
        nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
    );
    let levels = count(rng, cfg.levels);
    let columns = count(rng, cfg.columns);
    let lh = uniform(rng, cfg.level_height);
    let cw = uniform(rng, cfg.column_width);
    let depth = uniform(rng, cfg.depth);
    let t = uniform(rng, cfg.board_thickness);
    let base = uniform(rng, cfg.base_height);
    let width = columns as f64 * cw + (columns + 1) as f64 * t;
    let top = base + levels as f64 * (lh + t) + t;
    if base > 0.01 {
        b.add(
            "shelf_plinth".into(),
            Shape::Box {
                half_extents: [0.5 * depth, 0.5 * width, 0.5 * base],
            },
            &shelf,
            [0.5 * depth, 0.0, 0.5 * base],
        );
    }
    let mut boards = Vec::new();
    for k in 0..=levels {
        let z = base + k as f64 * (lh + t) + 0.5 * t;
        boards.push(b.add(
            format!("shelf_board_{k}"),
            Shape::Box {
                half_extents: [0.5 * depth, 0.5 * width, 0.5 * t],
            },
            &shelf,
            [0.5 * depth, 0.0, z],
        ));
    }
    let wall_h = top - base;
    for i in 0..=columns {
        let y = -0.5 * width + 0.5 * t + i as f64 * (cw + t);
        b.add(
            format!("shelf_wall_{i}"),
            Shape::Box {
                half_extents: [0.5 * depth, 0.5 * t, 0.5 * wall_h],
            },
            &shelf,
            [0.5 * depth, y, base + 0.5 * wall_h],
        );
    }
    b.add(
        "shelf_back".into(),
        Shape::Box {
            half_extents: [0.5 * t, 0.5 * width, 0.5 * wall_h],
        },
        &shelf,
        [depth + 0.5 * t, 0.0, base + 0.5 * wall_h],
    );
    for (k, &board) in boards.iter().enumerate().take(levels) {
        let z0 = base + k as f64 * (lh + t) + t;
        for i in 0..columns {
            let y = -0.5 * width + t + (i as f64 + 0.5) * cw + i as f64 * t;
            // Targets keep ~4-5 cm from the boards and walls.
            b.poi(
                format!("shelf_cavity_{k}_{i}"),
                TargetClass::ShelfCavity,
                &shelf,
                [0.5 * depth, y, z0 + 0.5 * lh],
                [0.5 * depth - 0.06, 0.5 * cw - 0.05, 0.5 * lh - 0.05],
            );
            supports.push(Support {
                frame: shelf * Isometry3::translation(0.5 * depth, y, z0),
                half: [0.5 * depth - 0.02, 0.5 * cw - 0.02],
                headroom: lh,
                obstacle: Some(board),
            });
        }
    }

    // Bins: left and right of the shelf.
    let n_bins = count(rng, cfg.bins);
    let side0: f64 = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
    for j in 0..n_bins {
        let side = if j == 0 { side0 } else { -side0 };
        let bin_az = az + side * uniform(rng, cfg.bin_offset_azimuth);
        let bd = uniform(rng, cfg.bin_distance);
        let size = uniform(rng, cfg.bin_size);
        let h = uniform(rng, cfg.bin_height);
        let w = uniform(rng, cfg.bin_wall);
        let frame = Isometry3::from_parts(
            nalgebra::Translation3::new(bd * bin_az.cos(), bd * bin_az.sin(), 0.0),
            nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, bin_az),
        );
        let half = 0.5 * size;
        let floor = b.add(
            format!("bin_{j}_base"),
            Shape::Box {
                half_extents: [half, half, 0.5 * w],
            },
            &frame,
            [0.0, 0.0, 0.5 * w],
        );
        for (k, (x, y, hx, hy)) in [
            (half - 0.5 * w, 0.0, 0.5 * w, half),
            (-half + 0.5 * w, 0.0, 0.5 * w, half),
            (0.0, half - 0.5 * w, half, 0.5 * w),
            (0.0, -half + 0.5 * w, half, 0.5 * w),
        ]
        .into_iter()
        .enumerate()
        {
            b.add(
                format!("bin_{j}_wall_{k}"),
                Shape::Box {
                    half_extents: [hx, hy, 0.5 * h],
                },
                &frame,
                [x, y, 0.5 * h],
            );
        }
        let inner = half - w;
        // From 3 cm above the floor to 5 cm above the rim.
        let (z0, z1) = (w + 0.03, h + 0.05);
        b.poi(
            format!("bin_{j}_interior"),
            TargetClass::BinInterior,
            &frame,
            [0.0, 0.0, 0.5 * (z0 + z1)],
            [inner - 0.03, inner - 0.03, 0.5 * (z1 - z0)],
        );
        supports.push(Support {
            frame: frame * Isometry3::translation(0.0, 0.0, w),
            half: [inner - 0.01, inner - 0.01],
            headroom: 0.3,
            obstacle: Some(floor),
        });
    }

    // Objects on random supports, clear of everything but their support.
    let n_objects = count(rng, cfg.objects);
    let mut placed = 0;
    for _ in 0..n_objects * 20 {
        if placed == n_objects {
            break;
        }
        let s = &supports[rng.gen_range(0..supports.len())];
        let (shape, half_height, footprint) = if rng.gen_bool(0.5) {
            let h = [
                uniform(rng, cfg.box_half_extent),
                uniform(rng, cfg.box_half_extent),
                uniform(rng, cfg.box_half_extent),
            ];
            (Shape::Box { half_extents: h }, h[2], h[0].hypot(h[1]))
        } else {
            let r = uniform(rng, cfg.cylinder_radius);
            let len = uniform(rng, cfg.cylinder_height);
            (
                Shape::Cylinder {
                    radius: r,
                    length: len,
                },
                0.5 * len,
                r,
            )
        };
        if 2.0 * half_height + 0.02 > s.headroom || footprint >= s.half[0].min(s.half[1]) {
            continue;
        }
        let x = rng.gen_range(-(s.half[0] - footprint)..=(s.half[0] - footprint));
        let y = rng.gen_range(-(s.half[1] - footprint)..=(s.half[1] - footprint));
        let spin = rng.gen_range(-std::f64::consts::PI..std::f64::consts::PI);
        let frame = s.frame
            * Isometry3::from_parts(
                nalgebra::Translation3::new(x, y, half_height),
                nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, spin),
            );
        let center = frame.translation.vector;
        let bound = footprint.hypot(half_height);
        let clear = b.obstacles.iter().enumerate().all(|(k, o)| {
            Some(k) == s.obstacle || {
                let pose = o.pose.isometry().expect("built from isometries");
                let local = pose.inverse_transform_point(&Point3::from(center)).coords;
                o.shape.signed_distance(&local) > bound + 0.01
            }
        });
        // Keep objects off the robot's base (within 25 cm of its axis).
        if !clear || center.xy().norm() < 0.25 {
            continue;
        }
        let name = format!("object_{placed}");
        b.obstacles.push(ObstacleSpec {
            name: name.clone(),
            shape,
            pose: Pose::from_isometry(&frame),
        });
        let room = (s.headroom - 2.0 * half_height - 0.03).min(0.1);
        if room > 0.03 {
            b.poi(
                format!("{name}_top"),
                TargetClass::ObjectTop,
                &frame,
                [0.0, 0.0, half_height + 0.02 + 0.5 * room],
                [footprint, footprint, 0.5 * room - 0.005],
            );
        }
        placed += 1;
    }
    // Free space: the reachable box in front of and beside the robot; targets closer
    // than 5 cm to an obstacle are rejected when sampled.
    b.poi(
        "free_space".into(),
        TargetClass::FreeSpace,
        &world,
        [0.35, 0.0, 0.55],
        [0.4, 0.6, 0.4],
    );
    ArmSceneSpec {
        format: ARM_SCENE_FORMAT.into(),
        version: ARM_SCENE_FORMAT_VERSION,
        name: format!("shelf-seed{}", cfg.seed),
        generator: Some(cfg.clone()),
        source: None,
        robot: RobotSpec {
            model: "panda".into(),
            base: Pose::IDENTITY,
        },
        clearance: cfg.clearance,
        obstacles: b.obstacles,
        points_of_interest: b.pois,
    }
}

/// Why a sampled scene was rejected, or `None` if it is usable: the home configuration
/// collides, or some class has no reachable target among `cfg.validation_targets`.
pub fn rejection(scene: &ArmScene, cfg: &ShelfConfig, seed: u64) -> Option<String> {
    let home = scene.home();
    if scene.checker().signed_distance(&home) < scene.clearance() {
        return Some("home configuration is not free".into());
    }
    let ik_cfg = IkConfig {
        restarts: 10,
        ..IkConfig::default()
    };
    for (c, class) in TargetClass::ALL.into_iter().enumerate() {
        let mut rng = derived_rng(seed, &[c as u64]);
        let reachable = (0..cfg.validation_targets).any(|_| {
            super::queries::sample_target(scene, class, &mut rng)
                .and_then(|p| ik::solve(scene.checker(), &p, scene.clearance(), &ik_cfg, &mut rng))
                .is_some()
        });
        if !reachable {
            return Some(format!("no reachable {} target", class.name()));
        }
    }
    None
}

impl ArmScene {
    /// The shipped default shelf scene (generator seed 0), also shipped as
    /// `scenes/assets/shelf-seed0.json`.
    pub fn default_shelf() -> Self {
        Self::generate_shelf(&ShelfConfig::default()).expect("the default shelf scene generates")
    }

    /// Generates the shelf scene of `cfg` (resampling rejected scenes).
    pub fn generate_shelf(cfg: &ShelfConfig) -> Result<Self, SceneError> {
        let invalid = |field: String, value: String, reason: String| SceneError::Invalid {
            path: "<shelf config>".into(),
            field,
            value,
            reason,
        };
        cfg.validate().map_err(|(f, v, r)| invalid(f, v, r))?;
        let mut last = String::new();
        for attempt in 0..cfg.max_attempts as u64 {
            let mut rng = derived_rng(cfg.seed, &[0x5E1F, attempt]);
            let spec = sample(cfg, &mut rng);
            let scene = ArmScene::from_spec(spec, Path::new("<generated>"))?;
            match rejection(
                &scene,
                cfg,
                crate::seed::derive_seed(cfg.seed, &[0x1C, attempt]),
            ) {
                None => return Ok(scene),
                Some(why) => last = why,
            }
        }
        Err(invalid(
            "max_attempts".into(),
            cfg.max_attempts.to_string(),
            format!("no valid scene in that many attempts (last: {last})"),
        ))
    }
}
