//! [`LabError`]: why a benchmark or fuzzing run stopped.

use std::path::PathBuf;

/// Why a benchmark stopped: a lower layer's error, or a check the benchmark makes on
/// its own figures (two computations that must agree and did not).
#[derive(Debug, thiserror::Error)]
pub enum LabError {
    /// A bad setting, named as the flag or field a user gave it.
    #[error("{0}")]
    Config(String),
    /// A benchmark's own consistency check failed (its figures would be wrong).
    #[error("{0}")]
    Mismatch(String),
    /// An outside reference (the PyTorch script, a worker) failed.
    #[error("{what}: {message}")]
    Reference { what: String, message: String },
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{context}: {source}")]
    Context {
        context: String,
        #[source]
        source: Box<LabError>,
    },
    #[error(transparent)]
    Scene(#[from] ambient_scenes::SceneError),
    #[error(transparent)]
    Bridge(#[from] ambient_planners::bridge::BridgeError),
    #[error(transparent)]
    ArmPlan(#[from] ambient_planners::arm_plan::ArmPlanError),
    #[error(transparent)]
    Mbm(#[from] ambient_planners::mbm_bench::MbmBenchError),
    #[error(transparent)]
    TrajOpt(#[from] ambient_planners::trajopt::native::TrajOptError),
    #[error(transparent)]
    Dataset(#[from] ambient_datasets::DatasetError),
    #[error(transparent)]
    Train(#[from] ambient_nmp::trainer::TrainError),
    #[error(transparent)]
    Members(#[from] ambient_nmp::member_unet::MemberError),
    #[error(transparent)]
    Env(#[from] ambient_eval::environment::EnvError),
    #[error(transparent)]
    Harness(#[from] ambient_eval::harness::HarnessError),
    #[error(transparent)]
    Tch(#[from] tch::TchError),
    #[error(transparent)]
    Json(#[from] serde_json::Error),
}

impl LabError {
    /// This error with `context` (say, which checkpoint and query) in front.
    pub fn context(self, context: impl Into<String>) -> Self {
        Self::Context {
            context: context.into(),
            source: Box::new(self),
        }
    }
}
