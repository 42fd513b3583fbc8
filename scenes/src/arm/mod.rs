//! The 7-DoF arm: the Franka Panda's kinematics and sphere collision model, obstacle
//! primitives, arm scene files, the procedural shelf scene, MotionBenchMaker import,
//! native IK and the start/goal sampler.
//!
//! ```
//! use ambient_scenes::arm::{ArmScene, BatchChecker, PANDA_HOME};
//! let scene = ArmScene::default_shelf();
//! let checker = scene.checker();
//! assert!(checker.is_free(&PANDA_HOME));
//! let d = checker.signed_distance(&PANDA_HOME); // metres; negative = penetration
//! assert!(d >= scene.clearance());
//! let batch = BatchChecker::new(checker);
//! assert_eq!(batch.is_free_many(&[PANDA_HOME.to_vec()]), vec![true]);
//! ```

pub mod batch;
pub mod bench;
pub mod checker;
pub mod files;
pub mod ik;
pub mod kinematics;
pub mod mbm;
pub mod queries;
pub mod robot;
pub mod scene;
pub mod shape;
pub mod shelf;
pub mod shelf_config;
mod simd;
pub mod srdf;

pub use batch::{BatchChecker, LANES};
pub use checker::{ArmChecker, Clearance, SphereClearance, TooDeep};
pub use robot::{ConfigurationError, Robot, Visual, VisualGeometry, PANDA_HOME};
pub use scene::{ArmScene, ArmSceneSpec, PointOfInterest, TargetClass};
pub use shape::{Obstacle, Pose, Shape};
pub use shelf::ShelfConfig;
