//! The arm's state space, validity checker and motion validator over the batched
//! sphere checker, as VAMP's planner checks: states within the URDF joint limits and
//! free of collision, motions at 1/32 rad spacing, coarse to fine in blocks of eight.

use ambient_scenes::arm::{ArmChecker, BatchChecker};

use crate::space::BoxSpace;
use crate::validity::{MotionValidator, StateValidityChecker};

/// VAMP's motion-check spacing for the Panda (rad).
pub const ARM_MOTION_SPACING: f64 = 1.0 / 32.0;

/// Why an [`ArmValidity`] cannot serve a `D`-dimensional planner.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ArmValidityError {
    #[error("the robot has {dof} joints but the planner's space has {dim} dimensions")]
    Dimension { dof: usize, dim: usize },
    #[error("motion spacing {0} rad is not a positive finite number")]
    Spacing(f64),
}

/// The arm's validity checker and motion validator (one value serves as both in a
/// [`crate::space_information::SpaceInformation`]).
///
/// A state is valid when it lies within the robot's joint limits and the sphere model
/// is free (environment and SRDF-enabled self pairs); a motion is valid when its end
/// state is and [`BatchChecker::motion_is_free`] finds every configuration at
/// `spacing` free. Like any discrete check this can miss a collision thinner than
/// the spacing; at 1/32 rad the Panda's hand moves at most about 3 cm between checks.
///
/// ```
/// use ambient_planners::arm_validity::{ArmValidity, ARM_MOTION_SPACING};
/// use ambient_planners::prelude::*;
/// use ambient_scenes::arm::{ArmScene, PANDA_HOME};
/// use rand::SeedableRng;
///
/// let scene = ArmScene::default_shelf();
/// let arm = ArmValidity::new(scene.checker(), ARM_MOTION_SPACING)?;
/// let si = SpaceInformation::new(arm.space::<7>()?, &arm, &arm);
/// let mut goal = PANDA_HOME;
/// goal[0] += 0.3;
/// let planner = RrtConnect::new(RrtConnectConfig::arm());
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
/// let path = planner.solve(&si, PANDA_HOME, goal, &Termination::default(), &mut rng).unwrap();
/// assert_eq!(path.states.last(), Some(&goal));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct ArmValidity {
    batch: BatchChecker,
    lower: Vec<f64>,
    upper: Vec<f64>,
    spacing: f64,
    /// With [`ArmValidity::certifying`]: the f64 checker and the minimum clearance (m)
    /// every motion is also certified at.
    certify: Option<(ArmChecker, f64)>,
}

impl ArmValidity {
    /// The checker for `checker`'s robot and scene, checking motions at `spacing` rad.
    pub fn new(checker: &ArmChecker, spacing: f64) -> Result<Self, ArmValidityError> {
        if !(spacing.is_finite() && spacing > 0.0) {
            return Err(ArmValidityError::Spacing(spacing));
        }
        let robot = checker.robot();
        Ok(Self {
            batch: BatchChecker::new(checker),
            lower: robot.lower().to_vec(),
            upper: robot.upper().to_vec(),
            spacing,
            certify: None,
        })
    }

    /// This validator, also certifying every motion that passes the discrete check
    /// ([`ArmChecker::certify_segment`]: conservative advancement, clearance at least
    /// `min_clearance` m all along it). A planner or simplifier over it then accepts only
    /// certified motions, so a motion that grazes between the spacing's configurations
    /// is rejected where it is proposed instead of failing the finished path. Costs one
    /// certification (hundreds of f64 distance queries for a long motion) per motion the
    /// discrete check passes.
    ///
    /// ```
    /// use ambient_planners::arm_validity::{ArmValidity, ARM_MOTION_SPACING};
    /// use ambient_scenes::arm::{ArmScene, PANDA_HOME};
    /// let scene = ArmScene::default_shelf();
    /// let arm = ArmValidity::new(scene.checker(), ARM_MOTION_SPACING)?.certifying(scene.checker(), 1e-4);
    /// let mut b = PANDA_HOME;
    /// b[0] += 0.2;
    /// assert!(arm.check_motion_slice(&PANDA_HOME, &b));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn certifying(mut self, checker: &ArmChecker, min_clearance: f64) -> Self {
        self.certify = Some((checker.clone(), min_clearance));
        self
    }

    /// The joint-limit box as a planner state space (rad).
    pub fn space<const D: usize>(&self) -> Result<BoxSpace<D>, ArmValidityError> {
        if self.lower.len() != D {
            return Err(ArmValidityError::Dimension {
                dof: self.lower.len(),
                dim: D,
            });
        }
        Ok(BoxSpace::new(
            std::array::from_fn(|i| self.lower[i]),
            std::array::from_fn(|i| self.upper[i]),
        ))
    }

    /// The motion-check spacing (rad).
    pub fn spacing(&self) -> f64 {
        self.spacing
    }

    /// The batched checker underneath.
    pub fn batch(&self) -> &BatchChecker {
        &self.batch
    }

    /// [`StateValidityChecker::is_valid`] for a configuration of any length (false
    /// when the length is not the robot's).
    pub fn is_valid_slice(&self, q: &[f64]) -> bool {
        self.in_limits(q) && self.batch.is_free_block(&[q])[0]
    }

    /// [`MotionValidator::check_motion`] for configurations of any length (false when
    /// a length is not the robot's).
    pub fn check_motion_slice(&self, a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len()
            && self.in_limits(b)
            && self.batch.motion_is_free(a, b, self.spacing)
            && self.certify.as_ref().is_none_or(|(checker, clearance)| {
                checker.certify_segment(a, b, *clearance).is_ok()
            })
    }

    /// Whether `q` has the robot's length and lies within its joint limits.
    fn in_limits(&self, q: &[f64]) -> bool {
        q.len() == self.lower.len()
            && q.iter()
                .zip(self.lower.iter().zip(&self.upper))
                .all(|(v, (lo, hi))| v >= lo && v <= hi)
    }
}

impl<const D: usize> StateValidityChecker<D> for ArmValidity {
    #[inline]
    fn is_valid(&self, q: &[f64; D]) -> bool {
        self.is_valid_slice(q)
    }
}

impl<const D: usize> MotionValidator<D> for ArmValidity {
    /// The end state within limits and every configuration at the spacing free; `a`
    /// is taken as valid (a tree's states are).
    #[inline]
    fn check_motion(&self, a: &[f64; D], b: &[f64; D]) -> bool {
        self.check_motion_slice(a, b)
    }
}
