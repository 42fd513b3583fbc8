//! The batched collision path: forward kinematics and sphere checks for blocks of
//! [`LANES`] configurations at once, in f32 structure-of-arrays form (every quantity is
//! a `[f32; LANES]`, one lane per configuration), the layout VAMP uses so that one
//! vector instruction serves eight configurations.
//!
//! Each link carries a bounding sphere of its collision spheres; a link's spheres are
//! only tested against an obstacle that its bounding sphere touches in some lane. Links
//! are checked from the hand back to the base (the distal links collide most often), and
//! a block stops as soon as its question is answered. On x86-64 the kernel is compiled a
//! second time for AVX2 + FMA and chosen at run time.
//!
//! Exact for the sphere model up to f32 rounding (about 1e-6 m); the f64 path in
//! [`super::checker`] is the reference.

use nalgebra::Vector3;

use super::checker::ArmChecker;
use super::robot::JointMotion;
use super::shape::Shape;

/// Configurations per block.
pub const LANES: usize = 8;

type V = [f32; LANES];

#[derive(Debug, Clone)]
enum Motion {
    Fixed,
    /// Revolute about the joint frame's z axis (every Panda joint): cheaper than the
    /// general form.
    RevoluteZ(usize),
    Revolute(usize, [f32; 3]),
    Prismatic(usize, [f32; 3]),
}

#[derive(Debug, Clone)]
struct LinkOp {
    parent: Option<usize>,
    /// Row-major rotation of the joint origin in the parent frame.
    rot: [f32; 9],
    trans: [f32; 3],
    motion: Motion,
    /// Spheres of this link: index range into the sphere arrays.
    spheres: std::ops::Range<usize>,
    /// Bounding sphere of the link's spheres, in the link frame.
    bound_center: [f32; 3],
    bound_radius: f32,
}

#[derive(Debug, Clone, Copy)]
enum Kind {
    /// Half extents.
    Box([f32; 3]),
    /// Radius, half length.
    Cylinder(f32, f32),
    /// Radius, half length.
    Capsule(f32, f32),
    /// Radius.
    Sphere(f32),
}

#[derive(Debug, Clone, Copy)]
struct Prim {
    kind: Kind,
    /// World-to-local rotation, row-major.
    rot: [f32; 9],
    /// World position of the shape frame.
    trans: [f32; 3],
}

/// What a block check answers.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Question {
    /// Which lanes collide (stop when all active lanes do).
    EachLane,
    /// Whether any lane collides (stop at the first).
    AnyLane,
}

/// The batched checker for one robot, base and set of obstacles.
///
/// ```
/// use ambient_scenes::arm::{ArmChecker, BatchChecker, Robot, PANDA_HOME};
/// let checker = ArmChecker::new(Robot::panda(), nalgebra::Isometry3::identity(), vec![]);
/// let batch = BatchChecker::new(&checker);
/// let free = batch.is_free_many(&[PANDA_HOME; 3]);
/// assert_eq!(free, vec![true; 3]);
/// ```
#[derive(Debug, Clone)]
pub struct BatchChecker {
    dof: usize,
    links: Vec<LinkOp>,
    /// Links checked against the environment, hand first.
    check_order: Vec<usize>,
    sphere_local: Vec<[f32; 3]>,
    sphere_radius: Vec<f32>,
    /// Sphere index of each entry of `sphere_local` in [`super::Robot::spheres`] order.
    sphere_index: Vec<usize>,
    prims: Vec<Prim>,
    /// Enabled link pairs (link indices).
    link_pairs: Vec<(usize, usize)>,
    avx2: bool,
}

fn rows(m: &nalgebra::Matrix3<f64>) -> [f32; 9] {
    let mut out = [0.0f32; 9];
    for r in 0..3 {
        for c in 0..3 {
            out[3 * r + c] = m[(r, c)] as f32;
        }
    }
    out
}

fn f32x3(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

impl BatchChecker {
    /// Compiles `checker`'s robot, base and obstacles into the batched form.
    pub fn new(checker: &ArmChecker) -> Self {
        let robot = checker.robot();
        let mut sphere_local = Vec::new();
        let mut sphere_radius = Vec::new();
        let mut sphere_index = Vec::new();
        let mut links = Vec::new();
        for (l, link) in robot.links().iter().enumerate() {
            let start = sphere_local.len();
            let mine: Vec<(usize, &super::robot::Sphere)> = robot
                .spheres()
                .iter()
                .enumerate()
                .filter(|(_, s)| s.link == l)
                .collect();
            for (k, s) in &mine {
                sphere_local.push(f32x3(&s.center));
                sphere_radius.push(s.radius as f32);
                sphere_index.push(*k);
            }
            // Bounding sphere: centre of the centres' bounding box, radius to cover all.
            let (mut lo, mut hi) = (Vector3::repeat(f64::INFINITY), Vector3::repeat(-f64::INFINITY));
            for (_, s) in &mine {
                lo = lo.inf(&s.center);
                hi = hi.sup(&s.center);
            }
            let center = if mine.is_empty() { Vector3::zeros() } else { 0.5 * (lo + hi) };
            let radius = mine
                .iter()
                .map(|(_, s)| (s.center - center).norm() + s.radius)
                .fold(0.0, f64::max);
            let (origin, parent) = match link.parent {
                None => (*checker.base(), None),
                Some(p) => (link.origin, Some(p)),
            };
            let motion = match link.motion {
                JointMotion::Fixed => Motion::Fixed,
                JointMotion::Revolute { index, axis } if (axis - Vector3::z()).norm() < 1e-12 => {
                    Motion::RevoluteZ(index)
                }
                JointMotion::Revolute { index, axis } => Motion::Revolute(index, f32x3(&axis)),
                JointMotion::Prismatic { index, axis } => Motion::Prismatic(index, f32x3(&axis)),
            };
            links.push(LinkOp {
                parent,
                rot: rows(origin.rotation.to_rotation_matrix().matrix()),
                trans: f32x3(&origin.translation.vector),
                motion,
                spheres: start..sphere_local.len(),
                // Rounded up by 1e-5 m so f32 rounding never lets the bound miss.
                bound_center: f32x3(&center),
                bound_radius: radius as f32 + 1e-5,
            });
        }
        let mut check_order: Vec<usize> =
            (0..links.len()).filter(|&l| !links[l].spheres.is_empty()).collect();
        check_order.reverse();
        let prims = checker
            .obstacles()
            .iter()
            .map(|o| {
                let kind = match o.shape {
                    Shape::Box { half_extents } => Kind::Box(half_extents.map(|v| v as f32)),
                    Shape::Cylinder { radius, length } => {
                        Kind::Cylinder(radius as f32, 0.5 * length as f32)
                    }
                    Shape::Capsule { radius, length } => {
                        Kind::Capsule(radius as f32, 0.5 * length as f32)
                    }
                    Shape::Sphere { radius } => Kind::Sphere(radius as f32),
                };
                Prim {
                    kind,
                    rot: rows(&o.pose.rotation.to_rotation_matrix().matrix().transpose()),
                    trans: f32x3(&o.pose.translation.vector),
                }
            })
            .collect();
        #[cfg(target_arch = "x86_64")]
        let avx2 = std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma");
        #[cfg(not(target_arch = "x86_64"))]
        let avx2 = false;
        Self {
            dof: robot.dof(),
            links,
            check_order,
            sphere_local,
            sphere_radius,
            sphere_index,
            prims,
            link_pairs: robot.self_collision_pairs().to_vec(),
            avx2,
        }
    }

    /// Whether the AVX2 + FMA kernel is in use.
    pub fn uses_avx2(&self) -> bool {
        self.avx2
    }

    /// Free flags for up to [`LANES`] configurations (same semantics as
    /// [`ArmChecker::is_free`]).
    pub fn is_free_block(&self, qs: &[&[f64]]) -> [bool; LANES] {
        let hit = self.dispatch(qs, Question::EachLane);
        std::array::from_fn(|l| hit & (1 << l) == 0)
    }

    /// Whether any of up to [`LANES`] configurations collides; stops at the first
    /// collision found (what a motion validator needs).
    pub fn any_collision_block(&self, qs: &[&[f64]]) -> bool {
        self.dispatch(qs, Question::AnyLane) != 0
    }

    /// Free flags for any number of configurations, in blocks of [`LANES`].
    pub fn is_free_many<Q: AsRef<[f64]>>(&self, qs: &[Q]) -> Vec<bool> {
        let mut out = Vec::with_capacity(qs.len());
        for chunk in qs.chunks(LANES) {
            let refs: Vec<&[f64]> = chunk.iter().map(|q| q.as_ref()).collect();
            out.extend_from_slice(&self.is_free_block(&refs)[..chunk.len()]);
        }
        out
    }

    /// World sphere centres (f32) of up to [`LANES`] configurations: `[lane][sphere]`,
    /// spheres in [`super::Robot::spheres`] order. For checking this path's kinematics.
    pub fn sphere_centers_block(&self, qs: &[&[f64]]) -> Vec<Vec<[f32; 3]>> {
        let (q, _) = self.load(qs);
        let frames = self.forward(&q);
        let n = self.sphere_local.len();
        let mut out = vec![vec![[0.0f32; 3]; n]; qs.len()];
        for (l, op) in self.links.iter().enumerate() {
            for s in op.spheres.clone() {
                let c = transform(&frames[l], &self.sphere_local[s]);
                for (lane, row) in out.iter_mut().enumerate() {
                    row[self.sphere_index[s]] = [c[0][lane], c[1][lane], c[2][lane]];
                }
            }
        }
        out
    }

    fn dispatch(&self, qs: &[&[f64]], question: Question) -> u8 {
        assert!(
            !qs.is_empty() && qs.len() <= LANES,
            "a block holds 1..={LANES} configurations"
        );
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: the CPU supports AVX2 and FMA (checked in `new`).
            return unsafe { self.check_avx2(qs, question) };
        }
        self.check(qs, question)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn check_avx2(&self, qs: &[&[f64]], question: Question) -> u8 {
        self.check(qs, question)
    }

    /// Joint values as lanes; missing lanes repeat the last configuration.
    #[inline(always)]
    fn load(&self, qs: &[&[f64]]) -> (Vec<V>, u8) {
        let mut q = vec![[0.0f32; LANES]; self.dof];
        for lane in 0..LANES {
            let src = qs[lane.min(qs.len() - 1)];
            assert_eq!(src.len(), self.dof, "configuration length");
            for (j, v) in src.iter().enumerate() {
                q[j][lane] = *v as f32;
            }
        }
        let active = if qs.len() == LANES {
            u8::MAX
        } else {
            (1u8 << qs.len()) - 1
        };
        (q, active)
    }

    #[inline(always)]
    fn forward(&self, q: &[V]) -> Vec<Frame> {
        let mut frames: Vec<Frame> = Vec::with_capacity(self.links.len());
        for op in &self.links {
            let mut f = match op.parent {
                None => Frame::constant(&op.rot, &op.trans),
                Some(p) => frames[p].compose_constant(&op.rot, &op.trans),
            };
            match op.motion {
                Motion::Fixed => {}
                Motion::RevoluteZ(j) => f.rotate_z(&q[j]),
                Motion::Revolute(j, axis) => f.rotate_axis(&axis, &q[j]),
                Motion::Prismatic(j, axis) => f.translate_axis(&axis, &q[j]),
            }
            frames.push(f);
        }
        frames
    }

    /// The colliding lanes as a bit mask.
    #[inline(always)]
    fn check(&self, qs: &[&[f64]], question: Question) -> u8 {
        let (q, active) = self.load(qs);
        let frames = self.forward(&q);
        let done = |hit: u8| match question {
            Question::EachLane => hit & active == active,
            Question::AnyLane => hit & active != 0,
        };
        let mut hit = 0u8;
        // Sphere centres, computed once per link when first needed.
        let mut centers: Vec<Option<Vec<[V; 3]>>> = vec![None; self.links.len()];
        for &l in &self.check_order {
            let op = &self.links[l];
            let bound = transform(&frames[l], &op.bound_center);
            for prim in &self.prims {
                let near = prim.collides(&bound, op.bound_radius) & active & !hit;
                if near == 0 {
                    continue;
                }
                let cs = centers[l].get_or_insert_with(|| self.link_centers(&frames[l], op));
                for (c, s) in cs.iter().zip(op.spheres.clone()) {
                    hit |= prim.collides(c, self.sphere_radius[s]) & near;
                }
                if done(hit) {
                    return hit & active;
                }
            }
        }
        for &(a, b) in &self.link_pairs {
            let (oa, ob) = (&self.links[a], &self.links[b]);
            let ba = transform(&frames[a], &oa.bound_center);
            let bb = transform(&frames[b], &ob.bound_center);
            let near = overlap(&ba, &bb, oa.bound_radius + ob.bound_radius) & active & !hit;
            if near == 0 {
                continue;
            }
            if centers[a].is_none() {
                centers[a] = Some(self.link_centers(&frames[a], oa));
            }
            if centers[b].is_none() {
                centers[b] = Some(self.link_centers(&frames[b], ob));
            }
            let (ca, cb) = (centers[a].as_ref().unwrap(), centers[b].as_ref().unwrap());
            for (x, sa) in ca.iter().zip(oa.spheres.clone()) {
                for (y, sb) in cb.iter().zip(ob.spheres.clone()) {
                    let r = self.sphere_radius[sa] + self.sphere_radius[sb];
                    hit |= overlap(x, y, r) & near;
                }
            }
            if done(hit) {
                return hit & active;
            }
        }
        hit & active
    }

    #[inline(always)]
    fn link_centers(&self, frame: &Frame, op: &LinkOp) -> Vec<[V; 3]> {
        op.spheres
            .clone()
            .map(|s| transform(frame, &self.sphere_local[s]))
            .collect()
    }
}

/// A rigid frame per lane: row-major rotation and translation.
#[derive(Debug, Clone, Copy)]
struct Frame {
    r: [V; 9],
    t: [V; 3],
}

impl Frame {
    #[inline(always)]
    fn constant(rot: &[f32; 9], trans: &[f32; 3]) -> Self {
        Frame {
            r: rot.map(|v| [v; LANES]),
            t: trans.map(|v| [v; LANES]),
        }
    }

    /// self · (rot, trans), with a lane-independent right factor.
    #[inline(always)]
    fn compose_constant(&self, rot: &[f32; 9], trans: &[f32; 3]) -> Self {
        let mut r = [[0.0f32; LANES]; 9];
        let mut t = self.t;
        for i in 0..3 {
            for j in 0..3 {
                for l in 0..LANES {
                    r[3 * i + j][l] = self.r[3 * i][l] * rot[j]
                        + self.r[3 * i + 1][l] * rot[3 + j]
                        + self.r[3 * i + 2][l] * rot[6 + j];
                }
            }
            for l in 0..LANES {
                t[i][l] += self.r[3 * i][l] * trans[0]
                    + self.r[3 * i + 1][l] * trans[1]
                    + self.r[3 * i + 2][l] * trans[2];
            }
        }
        Frame { r, t }
    }

    /// self · Rz(q): columns 0 and 1 turn by q.
    #[inline(always)]
    fn rotate_z(&mut self, q: &V) {
        let (s, c) = sincos(q);
        for i in 0..3 {
            let (a, b) = (self.r[3 * i], self.r[3 * i + 1]);
            for l in 0..LANES {
                self.r[3 * i][l] = a[l] * c[l] + b[l] * s[l];
                self.r[3 * i + 1][l] = b[l] * c[l] - a[l] * s[l];
            }
        }
    }

    /// self · R(axis, q) (Rodrigues).
    #[inline(always)]
    fn rotate_axis(&mut self, axis: &[f32; 3], q: &V) {
        let (s, c) = sincos(q);
        let [x, y, z] = *axis;
        let mut m = [[0.0f32; LANES]; 9];
        for l in 0..LANES {
            let (s, c) = (s[l], c[l]);
            let v = 1.0 - c;
            let e = [
                c + x * x * v,
                x * y * v - z * s,
                x * z * v + y * s,
                y * x * v + z * s,
                c + y * y * v,
                y * z * v - x * s,
                z * x * v - y * s,
                z * y * v + x * s,
                c + z * z * v,
            ];
            for k in 0..9 {
                m[k][l] = e[k];
            }
        }
        let old = self.r;
        for i in 0..3 {
            for j in 0..3 {
                for l in 0..LANES {
                    self.r[3 * i + j][l] = old[3 * i][l] * m[j][l]
                        + old[3 * i + 1][l] * m[3 + j][l]
                        + old[3 * i + 2][l] * m[6 + j][l];
                }
            }
        }
    }

    /// self · Trans(axis · q).
    #[inline(always)]
    fn translate_axis(&mut self, axis: &[f32; 3], q: &V) {
        for i in 0..3 {
            for l in 0..LANES {
                let d = self.r[3 * i][l] * axis[0]
                    + self.r[3 * i + 1][l] * axis[1]
                    + self.r[3 * i + 2][l] * axis[2];
                self.t[i][l] += d * q[l];
            }
        }
    }
}

/// frame · p for a lane-independent point.
#[inline(always)]
fn transform(f: &Frame, p: &[f32; 3]) -> [V; 3] {
    let mut out = f.t;
    for (i, row) in out.iter_mut().enumerate() {
        for l in 0..LANES {
            row[l] += f.r[3 * i][l] * p[0] + f.r[3 * i + 1][l] * p[1] + f.r[3 * i + 2][l] * p[2];
        }
    }
    out
}

/// Lanes where the balls (a, ·) and (b, ·) with radii summing to `r` overlap.
#[inline(always)]
fn overlap(a: &[V; 3], b: &[V; 3], r: f32) -> u8 {
    let mut mask = 0u8;
    for l in 0..LANES {
        let dx = a[0][l] - b[0][l];
        let dy = a[1][l] - b[1][l];
        let dz = a[2][l] - b[2][l];
        mask |= ((dx * dx + dy * dy + dz * dz < r * r) as u8) << l;
    }
    mask
}

impl Prim {
    /// Lanes where a ball of radius `r` at `c` penetrates the primitive.
    #[inline(always)]
    fn collides(&self, c: &[V; 3], r: f32) -> u8 {
        let mut p = [[0.0f32; LANES]; 3];
        for (i, row) in p.iter_mut().enumerate() {
            for l in 0..LANES {
                let dx = c[0][l] - self.trans[0];
                let dy = c[1][l] - self.trans[1];
                let dz = c[2][l] - self.trans[2];
                row[l] = self.rot[3 * i] * dx + self.rot[3 * i + 1] * dy + self.rot[3 * i + 2] * dz;
            }
        }
        let r2 = r * r;
        let mut mask = 0u8;
        match self.kind {
            Kind::Box(h) => {
                for l in 0..LANES {
                    let qx = (p[0][l].abs() - h[0]).max(0.0);
                    let qy = (p[1][l].abs() - h[1]).max(0.0);
                    let qz = (p[2][l].abs() - h[2]).max(0.0);
                    mask |= ((qx * qx + qy * qy + qz * qz < r2) as u8) << l;
                }
            }
            Kind::Cylinder(radius, half) => {
                for l in 0..LANES {
                    let radial = (p[0][l] * p[0][l] + p[1][l] * p[1][l]).sqrt();
                    let dr = (radial - radius).max(0.0);
                    let dz = (p[2][l].abs() - half).max(0.0);
                    mask |= ((dr * dr + dz * dz < r2) as u8) << l;
                }
            }
            Kind::Capsule(radius, half) => {
                let rr = (radius + r) * (radius + r);
                for l in 0..LANES {
                    let dz = p[2][l] - p[2][l].clamp(-half, half);
                    let d2 = p[0][l] * p[0][l] + p[1][l] * p[1][l] + dz * dz;
                    mask |= ((d2 < rr) as u8) << l;
                }
            }
            Kind::Sphere(radius) => {
                let rr = (radius + r) * (radius + r);
                for l in 0..LANES {
                    let d2 = p[0][l] * p[0][l] + p[1][l] * p[1][l] + p[2][l] * p[2][l];
                    mask |= ((d2 < rr) as u8) << l;
                }
            }
        }
        mask
    }
}

/// Lane-wise sine and cosine (f32, |error| < 2e-7 for |x| < 100), branch-free so that
/// it vectorises: Cody–Waite reduction by π/2 and Cephes' minimax polynomials on
/// [−π/4, π/4].
#[inline(always)]
fn sincos(x: &V) -> (V, V) {
    const TWO_OVER_PI: f32 = std::f32::consts::FRAC_2_PI;
    // π/2 split so that j · PIO2_HI is exact for small j.
    const PIO2_HI: f32 = 1.570_312_5;
    const PIO2_LO: f32 = 4.838_267_4e-4;
    let mut s = [0.0f32; LANES];
    let mut c = [0.0f32; LANES];
    for l in 0..LANES {
        let j = (x[l] * TWO_OVER_PI).round();
        let r = (x[l] - j * PIO2_HI) - j * PIO2_LO;
        let z = r * r;
        let sp = r + r * z * (-1.666_665_5e-1 + z * (8.332_161e-3 + z * -1.951_529_6e-4));
        let cp = 1.0 - 0.5 * z + z * z * (4.166_664_6e-2 + z * (-1.388_731_6e-3 + z * 2.443_315_7e-5));
        let k = (j as i32) & 3;
        // Quadrant k: (sin, cos) = (sp, cp), (cp, −sp), (−sp, −cp), (−cp, sp).
        let swap = k & 1 == 1;
        let (a, b) = if swap { (cp, sp) } else { (sp, cp) };
        let sin_neg = k >= 2;
        let cos_neg = k == 1 || k == 2;
        s[l] = if sin_neg { -a } else { a };
        c[l] = if cos_neg { -b } else { b };
    }
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sincos_matches_std() {
        let mut worst = 0.0f32;
        for k in -4000..4000 {
            let base = k as f32 * 1e-3;
            let x: V = std::array::from_fn(|l| base + l as f32 * 1.25e-4);
            let (s, c) = sincos(&x);
            for l in 0..LANES {
                worst = worst.max((s[l] - x[l].sin()).abs()).max((c[l] - x[l].cos()).abs());
            }
        }
        assert!(worst < 3e-7, "worst sincos error {worst}");
    }
}
