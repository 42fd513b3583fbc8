//! Obstacle primitives (oriented box, cylinder, capsule, sphere), their poses, and the
//! exact signed distance from a point to each, with its gradient.
//!
//! A robot sphere of radius r centred at c has signed distance `sd(c) − r` to a convex
//! primitive — exact both apart and in penetration — so these point queries are all the
//! collision model needs.

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// A rigid pose: position (m) and orientation as a unit quaternion `[x, y, z, w]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pose {
    pub position: [f64; 3],
    pub quat_xyzw: [f64; 4],
}

impl Default for Pose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Pose {
    /// No translation, no rotation.
    pub const IDENTITY: Pose = Pose {
        position: [0.0; 3],
        quat_xyzw: [0.0, 0.0, 0.0, 1.0],
    };

    /// The pose as an isometry, or why it is not one (non-finite values, or a
    /// quaternion whose norm is not 1 within 1e-6).
    pub fn isometry(&self) -> Result<Isometry3<f64>, String> {
        if !self
            .position
            .iter()
            .chain(&self.quat_xyzw)
            .all(|v| v.is_finite())
        {
            return Err("values must be finite".into());
        }
        let [x, y, z, w] = self.quat_xyzw;
        let q = Quaternion::new(w, x, y, z);
        if (q.norm() - 1.0).abs() > 1e-6 {
            return Err(format!("quaternion norm {} is not 1", q.norm()));
        }
        Ok(Isometry3::from_parts(
            Translation3::new(self.position[0], self.position[1], self.position[2]),
            UnitQuaternion::from_quaternion(q),
        ))
    }

    /// The pose of an isometry.
    pub fn from_isometry(iso: &Isometry3<f64>) -> Self {
        let q = iso.rotation.quaternion();
        Pose {
            position: iso.translation.vector.into(),
            quat_xyzw: [q.i, q.j, q.k, q.w],
        }
    }
}

/// An obstacle primitive in its own frame (metres).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    /// Box centred on the origin, edges along the axes.
    Box { half_extents: [f64; 3] },
    /// Solid cylinder along z, centred on the origin; `length` is end face to end face.
    Cylinder { radius: f64, length: f64 },
    /// Capsule: the segment from z = −length/2 to +length/2 swept by a ball of `radius`
    /// (caps reach `radius` beyond the segment's ends).
    Capsule { radius: f64, length: f64 },
    /// Ball centred on the origin.
    Sphere { radius: f64 },
}

impl Shape {
    /// Why the shape's dimensions are not usable, naming the field.
    pub fn check(&self) -> Result<(), (&'static str, f64)> {
        let positive = |name, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err((name, v))
            }
        };
        match *self {
            Shape::Box { half_extents } => {
                for v in half_extents {
                    positive("half_extents", v)?;
                }
                Ok(())
            }
            Shape::Cylinder { radius, length } | Shape::Capsule { radius, length } => {
                positive("radius", radius)?;
                positive("length", length)
            }
            Shape::Sphere { radius } => positive("radius", radius),
        }
    }

    /// Radius (m) of the smallest ball about the shape frame's origin that holds the
    /// shape.
    ///
    /// ```
    /// use ambient_scenes::arm::Shape;
    /// assert_eq!(Shape::Box { half_extents: [3.0, 4.0, 0.0] }.bounding_radius(), 5.0);
    /// assert_eq!(Shape::Capsule { radius: 1.0, length: 2.0 }.bounding_radius(), 2.0);
    /// ```
    pub fn bounding_radius(&self) -> f64 {
        match *self {
            Shape::Box {
                half_extents: [x, y, z],
            } => (x * x + y * y + z * z).sqrt(),
            Shape::Cylinder { radius, length } => radius.hypot(length / 2.0),
            Shape::Capsule { radius, length } => radius + length / 2.0,
            Shape::Sphere { radius } => radius,
        }
    }

    /// Signed distance (m) from `p` (shape frame) to the shape: positive outside,
    /// minus the penetration depth inside.
    ///
    /// ```
    /// use ambient_scenes::arm::Shape;
    /// let b = Shape::Box { half_extents: [1.0, 1.0, 1.0] };
    /// assert_eq!(b.signed_distance(&[3.0, 0.0, 0.0].into()), 2.0);
    /// assert_eq!(b.signed_distance(&[0.5, 0.0, 0.0].into()), -0.5);
    /// ```
    pub fn signed_distance(&self, p: &Vector3<f64>) -> f64 {
        self.signed_distance_and_gradient(p).0
    }

    /// Signed distance and its gradient with respect to `p` (a unit vector wherever the
    /// distance is differentiable; on a medial set one of the equal directions).
    pub fn signed_distance_and_gradient(&self, p: &Vector3<f64>) -> (f64, Vector3<f64>) {
        match *self {
            Shape::Box { half_extents } => {
                let h = Vector3::from(half_extents);
                let q = p.abs() - h;
                let outside = q.map(|v| v.max(0.0));
                let n = outside.norm();
                if n > 0.0 {
                    let g = outside.component_mul(&p.map(sign)) / n;
                    (n, g)
                } else {
                    let k = q.imax();
                    let mut g = Vector3::zeros();
                    g[k] = sign(p[k]);
                    (q[k], g)
                }
            }
            Shape::Cylinder { radius, length } => {
                let r = (p.x * p.x + p.y * p.y).sqrt();
                let er = if r > 0.0 {
                    Vector3::new(p.x / r, p.y / r, 0.0)
                } else {
                    Vector3::x()
                };
                let ez = Vector3::new(0.0, 0.0, sign(p.z));
                let dr = r - radius;
                let dz = p.z.abs() - 0.5 * length;
                if dr > 0.0 && dz > 0.0 {
                    let n = dr.hypot(dz);
                    (n, (er * dr + ez * dz) / n)
                } else if dr >= dz {
                    // Outside through the curved side, or inside nearer to it.
                    (dr, er)
                } else {
                    (dz, ez)
                }
            }
            Shape::Capsule { radius, length } => {
                let half = 0.5 * length;
                let c = Vector3::new(0.0, 0.0, p.z.clamp(-half, half));
                let d = p - c;
                let n = d.norm();
                let g = if n > 0.0 { d / n } else { Vector3::x() };
                (n - radius, g)
            }
            Shape::Sphere { radius } => {
                let n = p.norm();
                let g = if n > 0.0 { p / n } else { Vector3::x() };
                (n - radius, g)
            }
        }
    }
}

fn sign(v: f64) -> f64 {
    if v < 0.0 {
        -1.0
    } else {
        1.0
    }
}

/// A placed primitive: what a scene's obstacle becomes once its pose is checked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstacle {
    pub shape: Shape,
    /// Pose of the shape frame in the world (robot base frame for MotionBenchMaker).
    pub pose: Isometry3<f64>,
}

impl Obstacle {
    /// Signed distance (m) from the world point `p` to the obstacle.
    pub fn signed_distance(&self, p: &Vector3<f64>) -> f64 {
        let local = self.pose.inverse_transform_point(&Point3::from(*p)).coords;
        self.shape.signed_distance(&local)
    }

    /// Signed distance and its world-frame gradient at the world point `p`.
    pub fn signed_distance_and_gradient(&self, p: &Vector3<f64>) -> (f64, Vector3<f64>) {
        let local = self.pose.inverse_transform_point(&Point3::from(*p)).coords;
        let (d, g) = self.shape.signed_distance_and_gradient(&local);
        (d, self.pose.rotation * g)
    }
}
