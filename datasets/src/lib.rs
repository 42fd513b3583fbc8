//! Paired datasets for ambient: D_p (high-quality, GCS) and D_q (cheap, raw RRT) plans on
//! the same scene and query stream, stored as safetensors shards with a JSON manifest.
//!
//! - [`generate`]: the maze's D_p (GCS) and D_q (RRT); [`arm`]: the arm's D_p
//!   (trajectory optimisation) and D_q (raw RRTConnect); both on [`slots`]: parallel,
//!   sharded, resumable generation, byte-identical for a seed whatever the thread count.
//! - [`Dataset`]: the loader later crates use — index or iterate samples, get bounds.
//! - [`plot`]: an SVG of a scene with a sample of plans from one or more datasets.
//!
//! The on-disk format is specified in `docs/FORMATS.md`.
//!
//! ```no_run
//! use ambient_datasets::Dataset;
//! let dq = Dataset::open("data/maze/dq".as_ref())?;
//! let s = dq.get(0).unwrap();
//! assert_eq!(s.plan.len(), dq.horizon() * dq.dof());
//! let bounds = dq.bounds();
//! # Ok::<(), ambient_datasets::DatasetError>(())
//! ```

pub mod arm;
pub mod atomic;
pub mod builtin;
pub mod error;
pub mod generate;
pub mod loader;
pub mod manifest;
pub mod pair;
pub mod plot;
pub mod psd;
pub mod shard;
pub mod slots;

pub use builtin::BuiltInScene;
pub use error::DatasetError;
pub use loader::{Bounds, Dataset, DatasetScene, Sample};
pub use manifest::Manifest;
