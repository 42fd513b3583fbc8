//! ambient-viewer: scenes and plans in meshcat, live or as a self-contained HTML file.
//!
//! - [`protocol`]: meshcat's commands (msgpack) and three.js objects;
//! - [`view`]: the maze and the arm as commands, plans with their collisions marked;
//! - [`camera`]: where the camera stands (the arm's chosen to see the plan);
//! - [`plans`]: plans from evaluation files and datasets;
//! - [`html`]: one offline file; [`server`]: the live viewer on 127.0.0.1;
//! - [`assets`]: the Panda's meshes and meshcat's browser files.
//!
//! ```
//! use ambient_viewer::view::{build_view, ViewScene};
//! use ambient_viewer::Style;
//! let shelf = ViewScene::Arm(Box::new(ambient_scenes::arm::ArmScene::default_shelf()));
//! let commands = build_view(&shelf, None, &Style::default()).unwrap();
//! let bytes: usize = commands.iter().map(|c| c.encode().unwrap().len()).sum();
//! assert!(bytes > 1_000_000); // the Panda's meshes travel inline
//! ```

pub mod assets;
pub mod camera;
pub mod error;
pub mod html;
pub mod mesh;
pub mod plans;
pub mod protocol;
pub mod query;
pub mod server;
pub mod style;
pub mod view;

pub use error::{Result, ViewerError};
pub use protocol::Command;
pub use style::Style;
