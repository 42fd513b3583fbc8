//! What a planner knows about its problem (OMPL's `SpaceInformation`): the state space,
//! which states are valid and which straight motions are, kept apart from the space
//! itself so the space and the validity checkers do not depend on each other.

use crate::space::BoxSpace;
use crate::validity::{MotionValidator, StateValidityChecker};

/// Everything a planner needs to know about the problem's geometry: the space, which
/// states are valid, and which straight motions are valid.
pub struct SpaceInformation<'a, const D: usize> {
    pub space: BoxSpace<D>,
    pub validity: &'a (dyn StateValidityChecker<D> + Sync),
    pub motion: &'a (dyn MotionValidator<D> + Sync),
}

impl<'a, const D: usize> SpaceInformation<'a, D> {
    pub fn new(
        space: BoxSpace<D>,
        validity: &'a (dyn StateValidityChecker<D> + Sync),
        motion: &'a (dyn MotionValidator<D> + Sync),
    ) -> Self {
        Self {
            space,
            validity,
            motion,
        }
    }
}
