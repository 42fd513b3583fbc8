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
use std::mem::MaybeUninit;

use super::checker::ArmChecker;
use super::robot::JointMotion;
use super::shape::Shape;
#[cfg(target_arch = "x86_64")]
use super::simd::Avx2;
use super::simd::{Portable, F8};

/// Configurations per block.
pub const LANES: usize = 8;
pub use super::robot::{MAX_DOF, MAX_LINKS, MAX_SPHERES};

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
    /// Moving links checked against the environment, hand first, each with the
    /// obstacles it can reach at all.
    check_order: Vec<(usize, Vec<usize>)>,
    sphere_local: Vec<[f32; 3]>,
    sphere_radius: Vec<f32>,
    /// Sphere index of each entry of `sphere_local` in [`super::Robot::spheres`] order.
    sphere_index: Vec<usize>,
    prims: Vec<Prim>,
    /// Enabled link pairs (link indices) of which at least one link moves.
    link_pairs: Vec<(usize, usize)>,
    /// Links that no joint moves collide whatever the configuration.
    static_collision: bool,
    /// How deep (m, ≥ 0) those links penetrate an obstacle or each other: the same at
    /// every configuration, so decided once in f64.
    static_penetration: f32,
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
        let mut links: Vec<LinkOp> = Vec::new();
        let mut moving = Vec::new();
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
            let (mut lo, mut hi) = (
                Vector3::repeat(f64::INFINITY),
                Vector3::repeat(-f64::INFINITY),
            );
            for (_, s) in &mine {
                lo = lo.inf(&s.center);
                hi = hi.sup(&s.center);
            }
            let center = if mine.is_empty() {
                Vector3::zeros()
            } else {
                0.5 * (lo + hi)
            };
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
            moving
                .push(!matches!(motion, Motion::Fixed) || parent.is_some_and(|p: usize| moving[p]));
            links.push(LinkOp {
                parent,
                rot: rows(origin.rotation.to_rotation_matrix().matrix()),
                trans: f32x3(&origin.translation.vector),
                motion,
                spheres: start..sphere_local.len(),
                bound_center: f32x3(&center),
                // Rounded up by 1e-5 m so f32 rounding never lets the bound miss.
                bound_radius: radius as f32 + 1e-5,
            });
        }
        let reach = link_reach(robot, &links, &moving);
        // Where the first moving joint turns: fixed whatever the configuration.
        let anchor_poses = robot.link_poses(
            checker.base(),
            &robot
                .lower()
                .iter()
                .zip(robot.upper())
                .map(|(a, b)| 0.5 * (a + b))
                .collect::<Vec<_>>(),
        );
        let mut check_order: Vec<(usize, Vec<usize>)> = (0..links.len())
            .filter(|&l| moving[l] && !links[l].spheres.is_empty())
            .map(|l| {
                let (anchor, radius) = reach[l];
                let o = anchor_poses[anchor].translation.vector;
                let prims = (0..checker.obstacles().len())
                    .filter(|&k| checker.obstacles()[k].signed_distance(&o) <= radius + 1e-6)
                    .collect();
                (l, prims)
            })
            .collect();
        check_order.reverse();
        // Static links: decide once, in f64, at any configuration.
        let mid: Vec<f64> = robot
            .lower()
            .iter()
            .zip(robot.upper())
            .map(|(a, b)| 0.5 * (a + b))
            .collect();
        let clearance = checker.clearance(&mid);
        let static_env = clearance
            .spheres
            .iter()
            .any(|s| !moving[s.link] && s.environment < 0.0);
        let spheres = robot.spheres();
        let static_self = checker.self_sphere_pairs().iter().any(|&(i, j)| {
            !moving[spheres[i].link]
                && !moving[spheres[j].link]
                && (clearance.spheres[i].center - clearance.spheres[j].center).norm()
                    < spheres[i].radius + spheres[j].radius
        });
        let static_env_depth = clearance
            .spheres
            .iter()
            .filter(|s| !moving[s.link])
            .map(|s| -s.environment)
            .fold(0.0f64, f64::max);
        let static_self_depth = checker
            .self_sphere_pairs()
            .iter()
            .filter(|&&(i, j)| !moving[spheres[i].link] && !moving[spheres[j].link])
            .map(|&(i, j)| {
                spheres[i].radius + spheres[j].radius
                    - (clearance.spheres[i].center - clearance.spheres[j].center).norm()
            })
            .fold(0.0f64, f64::max);
        let link_pairs = robot
            .self_collision_pairs()
            .iter()
            .copied()
            .filter(|&(a, b)| moving[a] || moving[b])
            .collect();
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
            link_pairs,
            static_collision: static_env || static_self,
            static_penetration: static_env_depth.max(static_self_depth) as f32,
            avx2,
        }
    }

    /// Whether the AVX2 + FMA kernel is in use.
    pub fn uses_avx2(&self) -> bool {
        self.avx2
    }

    /// The same checker forced onto the portable kernel (for testing it on AVX2 CPUs).
    pub fn portable(mut self) -> Self {
        self.avx2 = false;
        self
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
            let mut refs: [&[f64]; LANES] = [&[]; LANES];
            for (r, q) in refs.iter_mut().zip(chunk) {
                *r = q.as_ref();
            }
            out.extend_from_slice(&self.is_free_block(&refs[..chunk.len()])[..chunk.len()]);
        }
        out
    }

    /// The deepest penetration (m, ≥ 0; 0 where nothing touches) of each of up to
    /// [`LANES`] configurations: over every sphere against every obstacle and over the
    /// enabled self-collision pairs, so `max(0, −ArmChecker::signed_distance)` up to
    /// f32 rounding (about 1e-6 m). Unlike [`Self::is_free_block`] it cannot stop early
    /// (every touching pair is measured), but it still skips every link and pair whose
    /// bounding sphere cannot reach deeper than the deepest found so far. Best-of-N's
    /// bound on it runs 19× faster than on the f64 signed distance (docs/BENCHMARKS.md,
    /// "The bound on the batched kernel").
    ///
    /// ```
    /// use ambient_scenes::arm::{ArmScene, BatchChecker, PANDA_HOME};
    /// let scene = ArmScene::default_shelf();
    /// let batch = BatchChecker::new(scene.checker());
    /// let depth = batch.penetration_block(&[&PANDA_HOME]);
    /// assert_eq!(depth[0], 0.0); // home is free
    /// ```
    pub fn penetration_block(&self, qs: &[&[f64]]) -> [f32; LANES] {
        assert!(
            !qs.is_empty() && qs.len() <= LANES,
            "a block holds 1..={LANES} configurations"
        );
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: the CPU supports AVX2 and FMA (checked in `new`).
            return unsafe { self.penetration_avx2(qs) };
        }
        self.penetration::<Portable>(qs)
    }

    /// [`Self::penetration_block`] for any number of configurations, in blocks of
    /// [`LANES`].
    pub fn penetration_many<Q: AsRef<[f64]>>(&self, qs: &[Q]) -> Vec<f32> {
        let mut out = Vec::with_capacity(qs.len());
        for chunk in qs.chunks(LANES) {
            let mut refs: [&[f64]; LANES] = [&[]; LANES];
            for (r, q) in refs.iter_mut().zip(chunk) {
                *r = q.as_ref();
            }
            out.extend_from_slice(&self.penetration_block(&refs[..chunk.len()])[..chunk.len()]);
        }
        out
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn penetration_avx2(&self, qs: &[&[f64]]) -> [f32; LANES] {
        self.penetration::<Avx2>(qs)
    }

    #[inline(always)]
    fn penetration<S: F8>(&self, qs: &[&[f64]]) -> [f32; LANES] {
        let (q, _) = self.load::<S>(qs);
        self.penetration_lanes(&q).to_array()
    }

    /// Every sphere's world centre and every link's bounding-sphere centre at the
    /// configurations `q`, written into the caller's stack buffers (the kernels run per
    /// block of eight, where a heap allocation would cost as much as a link's checks).
    #[inline(always)]
    fn place<'a, S: F8>(
        &self,
        q: &[S; MAX_DOF],
        center_buf: &'a mut [MaybeUninit<[S; 3]>; MAX_SPHERES],
        bound_buf: &'a mut [MaybeUninit<[S; 3]>; MAX_LINKS],
    ) -> (&'a [[S; 3]], &'a [[S; 3]]) {
        let mut frame_buf = [const { MaybeUninit::<Frame<S>>::uninit() }; MAX_LINKS];
        self.forward(q, &mut frame_buf);
        // SAFETY: `forward` wrote the first `links.len()` frames.
        let frames: &[Frame<S>] = unsafe {
            std::slice::from_raw_parts(frame_buf.as_ptr().cast::<Frame<S>>(), self.links.len())
        };
        for (l, op) in self.links.iter().enumerate() {
            for s in op.spheres.clone() {
                center_buf[s].write(transform(&frames[l], &self.sphere_local[s]));
            }
            bound_buf[l].write(transform(&frames[l], &op.bound_center));
        }
        // SAFETY: the spheres' ranges tile 0..sphere_local.len() and every link's bound
        // centre was written, all just above.
        unsafe {
            (
                std::slice::from_raw_parts(
                    center_buf.as_ptr().cast::<[S; 3]>(),
                    self.sphere_local.len(),
                ),
                std::slice::from_raw_parts(bound_buf.as_ptr().cast::<[S; 3]>(), self.links.len()),
            )
        }
    }

    /// Deepest penetration per lane (m, ≥ 0) of the configurations `q`.
    #[inline(always)]
    fn penetration_lanes<S: F8>(&self, q: &[S; MAX_DOF]) -> S {
        let mut center_buf = [const { MaybeUninit::<[S; 3]>::uninit() }; MAX_SPHERES];
        let mut bound_buf = [const { MaybeUninit::<[S; 3]>::uninit() }; MAX_LINKS];
        let (centers, bounds) = self.place(q, &mut center_buf, &mut bound_buf);
        let mut deepest = S::splat(self.static_penetration);
        // A sphere inside a link's bounding ball penetrates a primitive no deeper than
        // the ball does (the signed distance is 1-Lipschitz), so a link whose ball
        // reaches no deeper than the deepest found so far in any lane is skipped.
        let deeper = |deepest: S, reach: S| deepest.lt(reach).mask() != 0;
        for (l, reachable) in &self.check_order {
            let op = &self.links[*l];
            let bound_r = S::splat(op.bound_radius);
            for prim in reachable.iter().map(|&k| &self.prims[k]) {
                if !deeper(deepest, bound_r.sub(prim.signed_distance(&bounds[*l]))) {
                    continue;
                }
                for s in op.spheres.clone() {
                    let r = S::splat(self.sphere_radius[s]);
                    deepest = deepest.max(r.sub(prim.signed_distance(&centers[s])));
                }
            }
        }
        for &(a, b) in &self.link_pairs {
            let (oa, ob) = (&self.links[a], &self.links[b]);
            let (ba, bb) = (&bounds[a], &bounds[b]);
            let reach = S::splat(oa.bound_radius + ob.bound_radius).sub(distance(ba, bb));
            if !deeper(deepest, reach) {
                continue;
            }
            for sa in oa.spheres.clone() {
                let ra = self.sphere_radius[sa];
                let reach = S::splat(ra + ob.bound_radius).sub(distance(&centers[sa], bb));
                if !deeper(deepest, reach) {
                    continue;
                }
                for sb in ob.spheres.clone() {
                    let r = S::splat(ra + self.sphere_radius[sb]);
                    deepest = deepest.max(r.sub(distance(&centers[sa], &centers[sb])));
                }
            }
        }
        deepest
    }

    /// World sphere centres (f32) of up to [`LANES`] configurations: `[lane][sphere]`,
    /// spheres in [`super::Robot::spheres`] order. For checking this path's kinematics.
    pub fn sphere_centers_block(&self, qs: &[&[f64]]) -> Vec<Vec<[f32; 3]>> {
        let (q, _) = self.load::<Portable>(qs);
        let mut frames = [const { MaybeUninit::<Frame<Portable>>::uninit() }; MAX_LINKS];
        self.forward(&q, &mut frames);
        let n = self.sphere_local.len();
        let mut out = vec![vec![[0.0f32; 3]; n]; qs.len()];
        for (l, op) in self.links.iter().enumerate() {
            for s in op.spheres.clone() {
                // SAFETY: `forward` wrote every link's frame.
                let frame = unsafe { frames[l].assume_init_ref() };
                let c = transform(frame, &self.sphere_local[s]).map(F8::to_array);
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
        self.check::<Portable>(qs, question)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn check_avx2(&self, qs: &[&[f64]], question: Question) -> u8 {
        self.check::<Avx2>(qs, question)
    }

    /// Joint values as lanes; missing lanes repeat the last configuration.
    #[inline(always)]
    fn load<S: F8>(&self, qs: &[&[f64]]) -> ([S; MAX_DOF], u8) {
        for q in qs {
            assert_eq!(q.len(), self.dof, "configuration length");
        }
        let mut q = [S::splat(0.0); MAX_DOF];
        for (j, v) in q.iter_mut().enumerate().take(self.dof) {
            let lanes: [f32; LANES] =
                std::array::from_fn(|lane| qs[lane.min(qs.len() - 1)][j] as f32);
            *v = S::from_array(lanes);
        }
        let active = if qs.len() == LANES {
            u8::MAX
        } else {
            (1u8 << qs.len()) - 1
        };
        (q, active)
    }

    /// Every link's frame, written into `frames[..links]`.
    #[inline(always)]
    fn forward<S: F8>(&self, q: &[S], frames: &mut [MaybeUninit<Frame<S>>; MAX_LINKS]) {
        for (l, op) in self.links.iter().enumerate() {
            let mut f = match op.parent {
                None => Frame::constant(&op.rot, &op.trans),
                // SAFETY: a parent's index is smaller than its child's, so it is written.
                Some(p) => {
                    unsafe { frames[p].assume_init_ref() }.compose_constant(&op.rot, &op.trans)
                }
            };
            match op.motion {
                Motion::Fixed => {}
                Motion::RevoluteZ(j) => f.rotate_z(q[j]),
                Motion::Revolute(j, axis) => f.rotate_axis(&axis, q[j]),
                Motion::Prismatic(j, axis) => f.translate_axis(&axis, q[j]),
            }
            frames[l].write(f);
        }
    }

    /// The colliding lanes as a bit mask.
    #[inline(always)]
    fn check<S: F8>(&self, qs: &[&[f64]], question: Question) -> u8 {
        let (q, active) = self.load::<S>(qs);
        self.check_lanes(&q, active, question)
    }

    /// Whether the straight motion `a → b` is free: configurations at fractions
    /// `(j + 1) / 8 − i / (8 n)` of the way (lane `j`, block `i = 0..n`), so the first
    /// block spreads over the whole motion and each later one steps every lane back.
    #[inline(always)]
    fn motion<S: F8>(&self, a: &[f64], b: &[f64], blocks: usize) -> bool {
        assert!(
            a.len() == self.dof && b.len() == self.dof,
            "configuration length"
        );
        let mut q = [S::splat(0.0); MAX_DOF];
        let mut back = [S::splat(0.0); MAX_DOF];
        let fractions: [f32; LANES] = std::array::from_fn(|j| (j + 1) as f32 / LANES as f32);
        let step = 1.0 / (LANES * blocks) as f64;
        for j in 0..self.dof {
            let d = b[j] - a[j];
            let lanes: [f32; LANES] =
                std::array::from_fn(|l| (a[j] + d * fractions[l] as f64) as f32);
            q[j] = S::from_array(lanes);
            back[j] = S::splat((d * step) as f32);
        }
        for i in 0..blocks {
            if i > 0 {
                for j in 0..self.dof {
                    q[j] = q[j].sub(back[j]);
                }
            }
            if self.check_lanes(&q, u8::MAX, Question::AnyLane) != 0 {
                return false;
            }
        }
        true
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn motion_avx2(&self, a: &[f64], b: &[f64], blocks: usize) -> bool {
        self.motion::<Avx2>(a, b, blocks)
    }

    /// Whether the straight joint-space motion from `a` to `b` is free, checked at
    /// spacing at most `spacing` (rad; VAMP's planner uses 1/32): `8 n` configurations
    /// with `n = max(ceil(|b − a| / (8 · spacing)), 1)`, `b` included and `a` not (the
    /// caller has checked it). Coarse to fine in blocks of [`LANES`] (VAMP's "rake"):
    /// the first block already spans the motion, so a collision anywhere along it
    /// usually ends the check after one block. Runtime is linear in `|b − a| / spacing`
    /// for a free motion.
    ///
    /// ```
    /// use ambient_scenes::arm::{ArmChecker, BatchChecker, Robot, PANDA_HOME};
    /// let checker = ArmChecker::new(Robot::panda(), nalgebra::Isometry3::identity(), vec![]);
    /// let batch = BatchChecker::new(&checker);
    /// let mut q = PANDA_HOME;
    /// q[0] += 0.5;
    /// assert!(batch.motion_is_free(&PANDA_HOME, &q, 1.0 / 32.0));
    /// ```
    pub fn motion_is_free(&self, a: &[f64], b: &[f64], spacing: f64) -> bool {
        let len = a
            .iter()
            .zip(b)
            .map(|(x, y)| (y - x) * (y - x))
            .sum::<f64>()
            .sqrt();
        let blocks = ((len / (LANES as f64 * spacing)).ceil() as usize).max(1);
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: the CPU supports AVX2 and FMA (checked in `new`).
            return unsafe { self.motion_avx2(a, b, blocks) };
        }
        self.motion::<Portable>(a, b, blocks)
    }

    /// Colliding lanes of the configurations `q` (lanes in `active`) as a bit mask.
    #[inline(always)]
    fn check_lanes<S: F8>(&self, q: &[S; MAX_DOF], active: u8, question: Question) -> u8 {
        if self.static_collision {
            return active;
        }
        let mut center_buf = [const { MaybeUninit::<[S; 3]>::uninit() }; MAX_SPHERES];
        let mut bound_buf = [const { MaybeUninit::<[S; 3]>::uninit() }; MAX_LINKS];
        let (centers, bounds) = self.place(q, &mut center_buf, &mut bound_buf);
        let done = |hit: u8| match question {
            Question::EachLane => hit & active == active,
            Question::AnyLane => hit & active != 0,
        };
        let mut hit = 0u8;
        for (l, reachable) in &self.check_order {
            let op = &self.links[*l];
            let bound = bounds[*l];
            let bound_r = S::splat(op.bound_radius);
            for prim in reachable.iter().map(|&k| &self.prims[k]) {
                let near = prim.collides(&bound, bound_r) & active & !hit;
                if near == 0 {
                    continue;
                }
                for s in op.spheres.clone() {
                    hit |= prim.collides(&centers[s], S::splat(self.sphere_radius[s])) & near;
                }
                if done(hit) {
                    return hit & active;
                }
            }
        }
        for &(a, b) in &self.link_pairs {
            let (oa, ob) = (&self.links[a], &self.links[b]);
            let (ba, bb) = (&bounds[a], &bounds[b]);
            let near = overlap(ba, bb, S::splat(oa.bound_radius + ob.bound_radius)) & active & !hit;
            if near == 0 {
                continue;
            }
            // Each sphere of a against b's bound first, then against b's spheres.
            for sa in oa.spheres.clone() {
                let ra = self.sphere_radius[sa];
                let close = overlap(&centers[sa], bb, S::splat(ra + ob.bound_radius)) & near & !hit;
                if close == 0 {
                    continue;
                }
                for sb in ob.spheres.clone() {
                    let r = S::splat(ra + self.sphere_radius[sb]);
                    hit |= overlap(&centers[sa], &centers[sb], r) & close;
                }
            }
            if done(hit) {
                return hit & active;
            }
        }
        hit & active
    }
}

/// For each link: the first moving link on its chain (whose frame origin no
/// configuration moves) and the largest distance (m) from that origin any point of the
/// link's spheres can reach: the lengths of the joint offsets after it plus the link's
/// bounding sphere. Infinite past a prismatic joint.
fn link_reach(robot: &super::Robot, links: &[LinkOp], moving: &[bool]) -> Vec<(usize, f64)> {
    let mut out: Vec<(usize, f64)> = Vec::with_capacity(links.len());
    for (l, link) in robot.links().iter().enumerate() {
        let (anchor, mut length) = match link.parent {
            None => (l, 0.0),
            Some(p) if !moving[p] => (l, 0.0),
            Some(p) => {
                let (a, len) = out[p];
                // out[p] includes p's bound; take the chain length alone.
                let chain = len - bound_extent(&links[p]);
                (a, chain + link.origin.translation.vector.norm())
            }
        };
        if matches!(link.motion, JointMotion::Prismatic { .. }) && link.parent.is_some() {
            length = f64::INFINITY;
        }
        out.push((anchor, length + bound_extent(&links[l])));
    }
    out
}

/// Distance from a link's frame origin to the far side of its bounding sphere (m).
fn bound_extent(op: &LinkOp) -> f64 {
    let c = op.bound_center;
    ((c[0] * c[0] + c[1] * c[1] + c[2] * c[2]) as f64).sqrt() + op.bound_radius as f64
}

/// A rigid frame per lane: row-major rotation and translation.
#[derive(Debug, Clone, Copy)]
struct Frame<S> {
    r: [S; 9],
    t: [S; 3],
}

impl<S: F8> Frame<S> {
    #[inline(always)]
    fn constant(rot: &[f32; 9], trans: &[f32; 3]) -> Self {
        Frame {
            r: rot.map(S::splat),
            t: trans.map(S::splat),
        }
    }

    /// self · (rot, trans), with a lane-independent right factor.
    #[inline(always)]
    fn compose_constant(&self, rot: &[f32; 9], trans: &[f32; 3]) -> Self {
        let r = std::array::from_fn(|k| {
            let (i, j) = (k / 3, k % 3);
            self.r[3 * i].mul_add(
                S::splat(rot[j]),
                self.r[3 * i + 1].mul_add(
                    S::splat(rot[3 + j]),
                    self.r[3 * i + 2].mul(S::splat(rot[6 + j])),
                ),
            )
        });
        let t = std::array::from_fn(|i| {
            self.r[3 * i].mul_add(
                S::splat(trans[0]),
                self.r[3 * i + 1].mul_add(
                    S::splat(trans[1]),
                    self.r[3 * i + 2].mul_add(S::splat(trans[2]), self.t[i]),
                ),
            )
        });
        Frame { r, t }
    }

    /// self · Rz(q): columns 0 and 1 turn by q.
    #[inline(always)]
    fn rotate_z(&mut self, q: S) {
        let (s, c) = sincos(q);
        for i in 0..3 {
            let (a, b) = (self.r[3 * i], self.r[3 * i + 1]);
            self.r[3 * i] = a.mul_add(c, b.mul(s));
            self.r[3 * i + 1] = b.mul_add(c, S::splat(0.0).sub(a.mul(s)));
        }
    }

    /// self · R(axis, q) (Rodrigues).
    #[inline(always)]
    fn rotate_axis(&mut self, axis: &[f32; 3], q: S) {
        let (s, c) = sincos(q);
        let [x, y, z] = axis.map(S::splat);
        let v = S::splat(1.0).sub(c);
        let m = [
            c.add(x.mul(x).mul(v)),
            x.mul(y).mul(v).sub(z.mul(s)),
            x.mul(z).mul(v).add(y.mul(s)),
            y.mul(x).mul(v).add(z.mul(s)),
            c.add(y.mul(y).mul(v)),
            y.mul(z).mul(v).sub(x.mul(s)),
            z.mul(x).mul(v).sub(y.mul(s)),
            z.mul(y).mul(v).add(x.mul(s)),
            c.add(z.mul(z).mul(v)),
        ];
        let old = self.r;
        self.r = std::array::from_fn(|k| {
            let (i, j) = (k / 3, k % 3);
            old[3 * i].mul_add(
                m[j],
                old[3 * i + 1].mul_add(m[3 + j], old[3 * i + 2].mul(m[6 + j])),
            )
        });
    }

    /// self · Trans(axis · q).
    #[inline(always)]
    fn translate_axis(&mut self, axis: &[f32; 3], q: S) {
        for i in 0..3 {
            let d = self.r[3 * i].mul_add(
                S::splat(axis[0]),
                self.r[3 * i + 1]
                    .mul_add(S::splat(axis[1]), self.r[3 * i + 2].mul(S::splat(axis[2]))),
            );
            self.t[i] = d.mul_add(q, self.t[i]);
        }
    }
}

/// frame · p for a lane-independent point.
#[inline(always)]
fn transform<S: F8>(f: &Frame<S>, p: &[f32; 3]) -> [S; 3] {
    let [x, y, z] = p.map(S::splat);
    std::array::from_fn(|i| {
        f.r[3 * i].mul_add(
            x,
            f.r[3 * i + 1].mul_add(y, f.r[3 * i + 2].mul_add(z, f.t[i])),
        )
    })
}

/// Lane-wise distance between two points.
#[inline(always)]
fn distance<S: F8>(a: &[S; 3], b: &[S; 3]) -> S {
    let dx = a[0].sub(b[0]);
    let dy = a[1].sub(b[1]);
    let dz = a[2].sub(b[2]);
    dx.mul_add(dx, dy.mul_add(dy, dz.mul(dz))).sqrt()
}

/// Lanes where balls at `a` and `b` whose radii sum to `r` overlap.
#[inline(always)]
fn overlap<S: F8>(a: &[S; 3], b: &[S; 3], r: S) -> u8 {
    let dx = a[0].sub(b[0]);
    let dy = a[1].sub(b[1]);
    let dz = a[2].sub(b[2]);
    dx.mul_add(dx, dy.mul_add(dy, dz.mul(dz)))
        .lt(r.mul(r))
        .mask()
}

impl Prim {
    /// The world point `c` in the primitive's frame.
    #[inline(always)]
    fn local<S: F8>(&self, c: &[S; 3]) -> [S; 3] {
        let d = [
            c[0].sub(S::splat(self.trans[0])),
            c[1].sub(S::splat(self.trans[1])),
            c[2].sub(S::splat(self.trans[2])),
        ];
        std::array::from_fn(|i| {
            d[0].mul_add(
                S::splat(self.rot[3 * i]),
                d[1].mul_add(
                    S::splat(self.rot[3 * i + 1]),
                    d[2].mul(S::splat(self.rot[3 * i + 2])),
                ),
            )
        })
    }

    /// Signed distance (m) from `c` to the primitive's surface, negative inside: the
    /// same exact distance as [`super::shape::Shape::signed_distance`], in f32.
    #[inline(always)]
    fn signed_distance<S: F8>(&self, c: &[S; 3]) -> S {
        let p = self.local(c);
        let zero = S::splat(0.0);
        match self.kind {
            Kind::Box(h) => {
                let q: [S; 3] = std::array::from_fn(|i| p[i].abs().sub(S::splat(h[i])));
                let o: [S; 3] = q.map(|v| v.max(zero));
                let outside = o[0]
                    .mul_add(o[0], o[1].mul_add(o[1], o[2].mul(o[2])))
                    .sqrt();
                outside.add(q[0].max(q[1]).max(q[2]).min(zero))
            }
            Kind::Cylinder(radius, half) => {
                let dr = p[0]
                    .mul_add(p[0], p[1].mul(p[1]))
                    .sqrt()
                    .sub(S::splat(radius));
                let dz = p[2].abs().sub(S::splat(half));
                let (or, oz) = (dr.max(zero), dz.max(zero));
                or.mul_add(or, oz.mul(oz)).sqrt().add(dr.max(dz).min(zero))
            }
            Kind::Capsule(radius, half) => {
                let dz = p[2].abs().sub(S::splat(half)).max(zero);
                p[0].mul_add(p[0], p[1].mul_add(p[1], dz.mul(dz)))
                    .sqrt()
                    .sub(S::splat(radius))
            }
            Kind::Sphere(radius) => p[0]
                .mul_add(p[0], p[1].mul_add(p[1], p[2].mul(p[2])))
                .sqrt()
                .sub(S::splat(radius)),
        }
    }

    /// Lanes where a ball of radius `r` at `c` penetrates the primitive.
    #[inline(always)]
    fn collides<S: F8>(&self, c: &[S; 3], r: S) -> u8 {
        let p = self.local(c);
        let zero = S::splat(0.0);
        match self.kind {
            Kind::Box(h) => {
                let qx = p[0].abs().sub(S::splat(h[0])).max(zero);
                let qy = p[1].abs().sub(S::splat(h[1])).max(zero);
                let qz = p[2].abs().sub(S::splat(h[2])).max(zero);
                qx.mul_add(qx, qy.mul_add(qy, qz.mul(qz)))
                    .lt(r.mul(r))
                    .mask()
            }
            Kind::Cylinder(radius, half) => {
                let radial = p[0].mul_add(p[0], p[1].mul(p[1])).sqrt();
                let dr = radial.sub(S::splat(radius)).max(zero);
                let dz = p[2].abs().sub(S::splat(half)).max(zero);
                dr.mul_add(dr, dz.mul(dz)).lt(r.mul(r)).mask()
            }
            Kind::Capsule(radius, half) => {
                let rr = r.add(S::splat(radius));
                let dz = p[2].abs().sub(S::splat(half)).max(zero);
                p[0].mul_add(p[0], p[1].mul_add(p[1], dz.mul(dz)))
                    .lt(rr.mul(rr))
                    .mask()
            }
            Kind::Sphere(radius) => {
                let rr = r.add(S::splat(radius));
                p[0].mul_add(p[0], p[1].mul_add(p[1], p[2].mul(p[2])))
                    .lt(rr.mul(rr))
                    .mask()
            }
        }
    }
}

/// Lane-wise sine and cosine (|error| < 3e-7 for |x| < 100), branch-free: Cody–Waite
/// reduction by π/2 and Cephes' minimax polynomials on [−π/4, π/4].
#[inline(always)]
fn sincos<S: F8>(x: S) -> (S, S) {
    // π/2 split so that j · PIO2_HI is exact for small j.
    const PIO2_HI: f32 = 1.570_312_5;
    const PIO2_LO: f32 = 4.838_267_4e-4;
    let j = x.mul(S::splat(std::f32::consts::FRAC_2_PI)).round();
    let r = x
        .sub(j.mul(S::splat(PIO2_HI)))
        .sub(j.mul(S::splat(PIO2_LO)));
    let z = r.mul(r);
    let sp = z
        .mul_add(S::splat(-1.951_529_6e-4), S::splat(8.332_161e-3))
        .mul_add(z, S::splat(-1.666_665_5e-1))
        .mul(z)
        .mul_add(r, r);
    let cp = z
        .mul_add(S::splat(2.443_315_7e-5), S::splat(-1.388_731_6e-3))
        .mul_add(z, S::splat(4.166_664_6e-2))
        .mul(z.mul(z))
        .add(S::splat(1.0).sub(S::splat(0.5).mul(z)));
    // Quadrant k = j mod 4: (sin, cos) = (sp, cp), (cp, −sp), (−sp, −cp), (−cp, sp).
    let odd = j.int_bit(0);
    let high = j.int_bit(1);
    let sign = S::splat(-0.0);
    let a = S::select(odd, cp, sp);
    let b = S::select(odd, sp, cp);
    let s = a.xor(high.and(sign));
    // cos is negated in quadrants 1 and 2: where bit0 xor bit1.
    let c = b.xor(odd.xor(high).and(sign));
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_sincos<S: F8>() -> f32 {
        let mut worst = 0.0f32;
        for k in -4000..4000 {
            let base = k as f32 * 1e-3;
            let x: [f32; LANES] = std::array::from_fn(|l| base + l as f32 * 1.25e-4);
            let (s, c) = sincos(S::from_array(x));
            let (s, c) = (s.to_array(), c.to_array());
            for l in 0..LANES {
                worst = worst
                    .max((s[l] - x[l].sin()).abs())
                    .max((c[l] - x[l].cos()).abs());
            }
        }
        worst
    }

    #[test]
    fn sincos_matches_std() {
        let worst = check_sincos::<Portable>();
        assert!(worst < 3e-7, "worst portable sincos error {worst}");
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            #[target_feature(enable = "avx2,fma")]
            unsafe fn avx() -> f32 {
                check_sincos::<Avx2>()
            }
            // SAFETY: features checked above.
            let worst = unsafe { avx() };
            assert!(worst < 3e-7, "worst AVX2 sincos error {worst}");
        }
    }
}
