//! The harness's error: a setting that cannot be used, or a failure with what was being
//! done when it happened (its cause kept as the error's source, printed once).

use std::fmt::Display;

/// An error of the experiment harness.
#[derive(Debug, thiserror::Error)]
pub enum HarnessError {
    /// A setting, file or input that cannot be used, named with its value.
    #[error("{0}")]
    Invalid(String),
    /// A failure, with what was being done; the cause is the source.
    #[error("{context}")]
    Context {
        context: String,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync + 'static>,
    },
    #[error(transparent)]
    Dataset(#[from] ambient_datasets::DatasetError),
    #[error(transparent)]
    Train(#[from] ambient_nmp::trainer::TrainError),
    #[error(transparent)]
    Torch(#[from] tch::TchError),
    #[error(transparent)]
    Environment(#[from] crate::environment::EnvError),
    #[error(transparent)]
    Plot(#[from] crate::pareto::PlotError),
    #[error(transparent)]
    Json(#[from] serde_json::Error),
}

/// The harness's result type.
pub type Result<T, E = HarnessError> = std::result::Result<T, E>;

/// Attaches what was being done to an error.
pub trait Context<T> {
    /// Wraps the error with `context`.
    fn context<C: Display>(self, context: C) -> Result<T>;
    /// Wraps the error with the context `f` builds (only on failure).
    fn with_context<C: Display, F: FnOnce() -> C>(self, f: F) -> Result<T>;
}

impl<T, E: std::error::Error + Send + Sync + 'static> Context<T> for std::result::Result<T, E> {
    fn context<C: Display>(self, context: C) -> Result<T> {
        self.map_err(|e| HarnessError::Context {
            context: context.to_string(),
            source: Box::new(e),
        })
    }
    fn with_context<C: Display, F: FnOnce() -> C>(self, f: F) -> Result<T> {
        self.map_err(|e| HarnessError::Context {
            context: f().to_string(),
            source: Box::new(e),
        })
    }
}

/// Returns early with [`HarnessError::Invalid`] built like `format!`.
macro_rules! bail {
    ($($arg:tt)*) => {
        return Err($crate::harness::error::HarnessError::Invalid(format!($($arg)*)))
    };
}
pub(crate) use bail;
