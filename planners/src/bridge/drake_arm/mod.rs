//! Drake on an arm scene through the embedded interpreter: a `MultibodyPlant` of the
//! spherized Panda welded at the scene's base, the scene's primitives on the world body
//! and the SRDF's disabled pairs filtered — the reference for our kinematics and signed
//! distances, and the reference IK (`InverseKinematics` with a position constraint and
//! `MinimumDistanceLowerBoundConstraint`, SNOPT or IPOPT).

//!
//! The settings and results here need no Python; the model itself ([`DrakeArm`], in
//! `python.rs`) exists with the `python` feature.

use serde::{Deserialize, Serialize};

#[cfg(feature = "python")]
mod python;
#[cfg(feature = "python")]
pub use python::DrakeArm;

/// Which nonlinear solver Drake's IK uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IkSolver {
    Snopt,
    Ipopt,
}

impl IkSolver {
    /// Parses `snopt` or `ipopt`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "snopt" => Some(Self::Snopt),
            "ipopt" => Some(Self::Ipopt),
            _ => None,
        }
    }
}

/// Drake IK parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DrakeIkConfig {
    pub solver: IkSolver,
    /// Random initial guesses (uniform in the joint limits) tried per target.
    pub restarts: usize,
    /// Half-width of the position constraint's box (m).
    pub position_tolerance: f64,
    /// Solver time limit per attempt (s).
    pub time_limit_s: f64,
}

impl Default for DrakeIkConfig {
    fn default() -> Self {
        Self {
            solver: IkSolver::Snopt,
            restarts: 10,
            position_tolerance: 1e-4,
            time_limit_s: 5.0,
        }
    }
}

/// A Drake IK attempt.
#[derive(Debug, Clone, PartialEq)]
pub struct DrakeIkResult {
    /// The solution Drake reports as successful (not yet checked by us).
    pub q: Option<Vec<f64>>,
    /// Initial guesses used.
    pub restarts: usize,
    /// Wall time (s).
    pub seconds: f64,
}

/// Drake `KinematicTrajectoryOptimization` parameters (the problem itself — order,
/// control points, samples, margin — is the native optimiser's
/// [`crate::trajopt::native::TrajOptConfig`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DrakeKtoConfig {
    /// IPOPT (the paper's) or SNOPT.
    pub solver: IkSolver,
    /// Solver CPU / time limit per problem (s).
    pub time_limit_s: f64,
    /// `MinimumDistanceLowerBoundConstraint`'s influence distance offset (m): pairs
    /// closer than margin + this enter the constraint.
    pub influence_distance: f64,
}

impl Default for DrakeKtoConfig {
    fn default() -> Self {
        Self {
            solver: IkSolver::Ipopt,
            time_limit_s: 30.0,
            influence_distance: 0.03,
        }
    }
}

/// One Drake trajectory optimisation.
#[derive(Debug, Clone, PartialEq)]
pub struct DrakeKtoResult {
    /// Drake's own success flag (not yet certified by us).
    pub success: bool,
    /// Drake's `SolutionResult` as text.
    pub status: String,
    /// The final control points (`n × dof`).
    pub control_points: Vec<Vec<f64>>,
    /// Process CPU time of the solve (s).
    pub cpu_s: f64,
}
