//! Forward kinematics in f64, the reference every faster path is checked against:
//! link frames, sphere centres, the end-effector point and point Jacobians.

use nalgebra::{Isometry3, Matrix3xX, Point3, Vector3};

use super::robot::{joint_motion, JointMotion, Robot};

impl Robot {
    /// The world pose of every link (in [`Robot::links`] order) at configuration `q`
    /// (rad / m), with the root link at `base`.
    ///
    /// ```
    /// use ambient_scenes::arm::{Robot, PANDA_HOME};
    /// let panda = Robot::panda();
    /// let frames = panda.link_poses(&nalgebra::Isometry3::identity(), &PANDA_HOME);
    /// // The shoulder (panda_link1) sits 0.333 m above the base whatever q is.
    /// let z = frames[panda.link_index("panda_link1").unwrap()].translation.z;
    /// assert!((z - 0.333).abs() < 1e-12);
    /// ```
    pub fn link_poses(&self, base: &Isometry3<f64>, q: &[f64]) -> Vec<Isometry3<f64>> {
        assert_eq!(q.len(), self.dof(), "configuration length");
        let mut poses: Vec<Isometry3<f64>> = Vec::with_capacity(self.links().len());
        for link in self.links() {
            let pose = match link.parent {
                None => *base,
                Some(p) => poses[p] * link.origin * joint_motion(&link.motion, q),
            };
            poses.push(pose);
        }
        poses
    }

    /// World centres of all collision spheres (in [`Robot::spheres`] order).
    pub fn sphere_centers(&self, base: &Isometry3<f64>, q: &[f64]) -> Vec<Vector3<f64>> {
        let poses = self.link_poses(base, q);
        self.sphere_centers_from(&poses)
    }

    /// Sphere centres from already computed link poses.
    pub fn sphere_centers_from(&self, poses: &[Isometry3<f64>]) -> Vec<Vector3<f64>> {
        self.spheres()
            .iter()
            .map(|s| (poses[s.link] * Point3::from(s.center)).coords)
            .collect()
    }

    /// World position of the end-effector link's origin (m).
    pub fn end_effector_position(&self, base: &Isometry3<f64>, q: &[f64]) -> Vector3<f64> {
        self.link_poses(base, q)[self.end_effector()]
            .translation
            .vector
    }

    /// The 3 × dof Jacobian of a world point `p` fixed to link `link`: column i is
    /// ∂p/∂qᵢ (m/rad or m/m), zero for joints that do not move the link.
    pub fn point_jacobian(
        &self,
        poses: &[Isometry3<f64>],
        link: usize,
        p: &Vector3<f64>,
    ) -> Matrix3xX<f64> {
        let mut jac = Matrix3xX::zeros(self.dof());
        let mut current = Some(link);
        while let Some(l) = current {
            let info = &self.links()[l];
            // The joint frame of link l coincides with link l's frame in position, and
            // its axis is invariant under the joint's own motion.
            match info.motion {
                JointMotion::Fixed => {}
                JointMotion::Revolute { index, axis } => {
                    let a = poses[l].rotation * axis;
                    let o = poses[l].translation.vector;
                    jac.set_column(index, &a.cross(&(p - o)));
                }
                JointMotion::Prismatic { index, axis } => {
                    jac.set_column(index, &(poses[l].rotation * axis));
                }
            }
            current = info.parent;
        }
        jac
    }
}
