//! The arm's collision and clearance queries in f64: robot spheres against the scene's
//! primitives, and sphere–sphere self-collision for the enabled link pairs.
//!
//! This is the reference path (exact for the sphere model); [`super::batch`] is the
//! fast path and is tested against it.

use nalgebra::{Isometry3, Vector3};
use std::sync::Arc;

use super::robot::Robot;
use super::shape::Obstacle;

/// One sphere's clearance at a configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphereClearance {
    /// Index into [`Robot::spheres`].
    pub sphere: usize,
    /// Link the sphere belongs to.
    pub link: usize,
    /// World centre (m).
    pub center: Vector3<f64>,
    /// Radius (m).
    pub radius: f64,
    /// Signed distance to the nearest obstacle (m; +∞ without obstacles).
    pub environment: f64,
    /// Index of that obstacle.
    pub obstacle: Option<usize>,
    /// Signed distance to the nearest sphere of an enabled self-collision link (m; +∞
    /// when the link has no enabled pair).
    pub self_collision: f64,
    /// Index of that sphere.
    pub other_sphere: Option<usize>,
}

impl SphereClearance {
    /// The smaller of the environment and self clearances (m).
    pub fn minimum(&self) -> f64 {
        self.environment.min(self.self_collision)
    }
}

/// Every sphere's clearance at one configuration: the detail behind
/// [`ArmChecker::signed_distance`], for the viewer and penetration metrics.
#[derive(Debug, Clone, PartialEq)]
pub struct Clearance {
    pub spheres: Vec<SphereClearance>,
}

impl Clearance {
    /// Minimum signed distance over all spheres (m): negative is penetration depth.
    pub fn minimum(&self) -> f64 {
        self.spheres
            .iter()
            .map(SphereClearance::minimum)
            .fold(f64::INFINITY, f64::min)
    }

    /// Minimum signed distance of each link's spheres (m), indexed by link; +∞ for links
    /// without spheres.
    pub fn per_link(&self, links: usize) -> Vec<f64> {
        let mut out = vec![f64::INFINITY; links];
        for s in &self.spheres {
            out[s.link] = out[s.link].min(s.minimum());
        }
        out
    }
}

/// A robot at a fixed base among fixed obstacles.
///
/// ```
/// use ambient_scenes::arm::{ArmChecker, Obstacle, Robot, Shape, PANDA_HOME};
/// use nalgebra::{Isometry3, Vector3};
/// let wall = Obstacle {
///     shape: Shape::Box { half_extents: [0.05, 1.0, 1.0] },
///     pose: Isometry3::translation(1.0, 0.0, 0.5),
/// };
/// let checker = ArmChecker::new(Robot::panda(), Isometry3::identity(), vec![wall]);
/// assert!(checker.is_free(&PANDA_HOME));
/// assert!(checker.signed_distance(&PANDA_HOME) > 0.0);
/// ```
#[derive(Debug, Clone)]
pub struct ArmChecker {
    robot: Arc<Robot>,
    base: Isometry3<f64>,
    obstacles: Vec<Obstacle>,
    /// Sphere index pairs of the enabled self-collision link pairs.
    self_sphere_pairs: Vec<(usize, usize)>,
    /// Per link: bounding sphere of its spheres (centre in the link frame, radius), for
    /// culling in [`ArmChecker::contacts_within`] and [`ArmChecker::signed_distance`].
    link_bounds: Vec<(Vector3<f64>, f64)>,
    /// Per obstacle: bounding sphere (world centre, radius), for culling.
    obstacle_bounds: Vec<(Vector3<f64>, f64)>,
    /// [`Robot::sphere_reach_bounds`]: per sphere, per joint, m per rad.
    sphere_reach: Vec<Vec<f64>>,
    /// Per link: the range of its spheres in [`Robot::spheres`] (they are grouped by
    /// link), empty for links without spheres.
    link_spheres: Vec<std::ops::Range<usize>>,
}

/// Slack (m) on the culling bounds of [`ArmChecker::signed_distance`], so that rounding
/// in a bound never skips the pair that holds the minimum.
const CULL_SLACK: f64 = 1e-9;

impl ArmChecker {
    /// A checker for `robot` with its root at `base` among `obstacles` (world frame).
    pub fn new(robot: Robot, base: Isometry3<f64>, obstacles: Vec<Obstacle>) -> Self {
        let spheres = robot.spheres();
        let mut self_sphere_pairs = Vec::new();
        for &(a, b) in robot.self_collision_pairs() {
            for (i, _) in spheres.iter().enumerate().filter(|(_, s)| s.link == a) {
                for (j, _) in spheres.iter().enumerate().filter(|(_, s)| s.link == b) {
                    self_sphere_pairs.push((i, j));
                }
            }
        }
        let link_bounds = (0..robot.links().len())
            .map(|l| {
                let mine: Vec<_> = spheres.iter().filter(|s| s.link == l).collect();
                if mine.is_empty() {
                    return (Vector3::zeros(), -1.0);
                }
                let c = mine.iter().map(|s| s.center).sum::<Vector3<f64>>() / mine.len() as f64;
                let r = mine
                    .iter()
                    .map(|s| (s.center - c).norm() + s.radius)
                    .fold(0.0, f64::max);
                (c, r)
            })
            .collect();
        let obstacle_bounds = obstacles
            .iter()
            .map(|o| (o.pose.translation.vector, o.shape.bounding_radius()))
            .collect();
        let sphere_reach = robot.sphere_reach_bounds();
        let link_spheres = (0..robot.links().len())
            .map(|l| {
                let first = spheres.iter().position(|s| s.link == l);
                let count = spheres.iter().filter(|s| s.link == l).count();
                match first {
                    // Contiguous only if every sphere of the link lies in the range;
                    // otherwise the culled walk falls back to scanning (see below).
                    Some(f) if spheres[f..f + count].iter().all(|s| s.link == l) => f..f + count,
                    Some(_) => 0..spheres.len(),
                    None => 0..0,
                }
            })
            .collect();
        Self {
            robot: Arc::new(robot),
            base,
            obstacles,
            self_sphere_pairs,
            link_bounds,
            obstacle_bounds,
            sphere_reach,
            link_spheres,
        }
    }

    /// The robot.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }
    /// Pose of the robot's root link in the world.
    pub fn base(&self) -> &Isometry3<f64> {
        &self.base
    }
    /// The obstacles (world frame).
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }
    /// Sphere index pairs checked for self-collision.
    pub fn self_sphere_pairs(&self) -> &[(usize, usize)] {
        &self.self_sphere_pairs
    }

    /// Whether no sphere penetrates an obstacle or an enabled self-collision partner
    /// (touching counts as free). Joint limits are not checked: see
    /// [`Robot::within_limits`].
    pub fn is_free(&self, q: &[f64]) -> bool {
        let centers = self.robot.sphere_centers(&self.base, q);
        let spheres = self.robot.spheres();
        for (c, s) in centers.iter().zip(spheres) {
            if self
                .obstacles
                .iter()
                .any(|o| o.signed_distance(c) < s.radius)
            {
                return false;
            }
        }
        self.self_sphere_pairs.iter().all(|&(i, j)| {
            (centers[i] - centers[j]).norm_squared()
                >= (spheres[i].radius + spheres[j].radius).powi(2)
        })
    }

    /// Minimum signed distance (m) over the environment and self-collision pairs:
    /// the clearance when positive, minus the deepest penetration when negative.
    ///
    /// Equal to [`Clearance::minimum`] of [`ArmChecker::clearance`] for a finite `q`
    /// (NaN for a non-finite one), computed with bounding-sphere culling: an obstacle is
    /// skipped for a link (or a sphere) whose bounding spheres are farther apart than the
    /// smallest distance found so far, which leaves the minimum unchanged.
    pub fn signed_distance(&self, q: &[f64]) -> f64 {
        if q.iter().any(|v| !v.is_finite()) {
            return f64::NAN;
        }
        let poses = self.robot.link_poses(&self.base, q);
        let centers = self.robot.sphere_centers_from(&poses);
        let spheres = self.robot.spheres();
        let mut best = f64::INFINITY;
        for &(i, j) in &self.self_sphere_pairs {
            best =
                best.min((centers[i] - centers[j]).norm() - spheres[i].radius - spheres[j].radius);
        }
        for (link, (pose, &(local, link_radius))) in poses.iter().zip(&self.link_bounds).enumerate()
        {
            if link_radius < 0.0 {
                continue;
            }
            let link_center = pose * nalgebra::Point3::from(local);
            for (obstacle, &(oc, or)) in self.obstacles.iter().zip(&self.obstacle_bounds) {
                if (link_center.coords - oc).norm() - or - link_radius - CULL_SLACK >= best {
                    continue;
                }
                let range = self.link_spheres[link].clone();
                for i in range.filter(|&i| spheres[i].link == link) {
                    let (c, s) = (&centers[i], &spheres[i]);
                    if (c - oc).norm() - or - s.radius - CULL_SLACK >= best {
                        continue;
                    }
                    best = best.min(obstacle.signed_distance(c) - s.radius);
                }
            }
        }
        best
    }

    /// Certifies the straight joint-space segment `a → b` (rad) collision-free
    /// everywhere, not only at sampled configurations, by conservative advancement:
    /// with `r` = [`Robot::sphere_speed_bounds`], no sphere point moves more than
    /// `V·Δt` for a step `Δt` of the segment's parameter, `V = Σ_j r_j |b_j − a_j|`,
    /// so a distance to an obstacle falls by at most `V·Δt` and one between two of the
    /// robot's spheres by at most `2 V·Δt`. From each visited configuration `q` the
    /// walk steps `Δt = d(q) / (2V)` ([`ArmChecker::signed_distance`]), which keeps
    /// every distance ≥ 0 up to the next; it fails where `d(q) < min_clearance` (m),
    /// which also bounds the number of steps by `2V / min_clearance`.
    ///
    /// Returns the configurations visited, or the segment parameter `t ∈ [0, 1]` where
    /// the clearance fell below `min_clearance`.
    ///
    /// ```
    /// use ambient_scenes::arm::{ArmScene, PANDA_HOME};
    /// let scene = ArmScene::default_shelf();
    /// let mut b = PANDA_HOME.to_vec();
    /// b[0] += 0.2;
    /// assert!(scene.checker().certify_segment(&PANDA_HOME, &b, 1e-4).is_ok());
    /// ```
    pub fn certify_segment(&self, a: &[f64], b: &[f64], min_clearance: f64) -> Result<usize, f64> {
        let r = self.robot.sphere_speed_bounds();
        let v: f64 = r
            .iter()
            .zip(a.iter().zip(b))
            .map(|(rj, (x, y))| rj * (y - x).abs())
            .sum();
        let at = |t: f64| -> Vec<f64> { a.iter().zip(b).map(|(x, y)| x + t * (y - x)).collect() };
        let (mut t, mut visited) = (0.0f64, 0usize);
        loop {
            let d = self.signed_distance(&at(t));
            visited += 1;
            if d.is_nan() || d < min_clearance {
                return Err(t);
            }
            if t >= 1.0 || v == 0.0 {
                return Ok(visited);
            }
            t = (t + d / (2.0 * v)).min(1.0);
        }
    }

    /// Whether the straight joint-space segment `a → b` (rad) penetrates nothing by more
    /// than `allowed` (m) anywhere, by conservative advancement with per-sphere speed
    /// bounds: sphere `i` moves at most `V_i = Σ_j R_ij |b_j − a_j|` per unit of the
    /// segment's parameter ([`Robot::sphere_reach_bounds`]), so from each visited
    /// configuration the walk steps the smallest of `(d_i + allowed) / V_i` over the
    /// spheres' obstacle distances and `(d_ik + allowed) / (V_i + V_k)` over the
    /// self-collision pairs, which keeps every distance ≥ −`allowed` up to the next. It
    /// fails where the minimum distance `d(q)` has `d(q) + allowed` below `resolution`
    /// (m), so a segment whose deepest penetration lies within `resolution` under
    /// `allowed` may be judged too deep (never the reverse). Per-sphere bounds take far
    /// fewer steps than [`ArmChecker::certify_segment`]'s single bound when the spheres
    /// near obstacles move slowly.
    ///
    /// Returns the deepest penetration (m, ≥ 0) at the configurations visited (a lower
    /// bound of the segment's, exact at the ends), or where and how deep it was found
    /// too deep (infinitely, for a non-finite end).
    ///
    /// ```
    /// use ambient_scenes::arm::{ArmScene, PANDA_HOME};
    /// let scene = ArmScene::default_shelf();
    /// let mut b = PANDA_HOME.to_vec();
    /// b[0] += 0.2;
    /// let deepest = scene.checker().segment_penetration(&PANDA_HOME, &b, 0.02, 1e-4).unwrap();
    /// assert_eq!(deepest, 0.0);
    /// ```
    pub fn segment_penetration(
        &self,
        a: &[f64],
        b: &[f64],
        allowed: f64,
        resolution: f64,
    ) -> Result<f64, TooDeep> {
        let too_deep = |t: f64, d: f64| TooDeep {
            t,
            penetration: if d.is_nan() { f64::INFINITY } else { -d },
        };
        if a.iter().chain(b).any(|v| !v.is_finite()) {
            return Err(too_deep(0.0, f64::NAN));
        }
        // Sphere i moves at most V_i = Σ_j R_ij |b_j − a_j| per unit of t.
        let speeds: Vec<f64> = self
            .sphere_reach
            .iter()
            .map(|r| {
                r.iter()
                    .zip(a.iter().zip(b))
                    .map(|(rj, (x, y))| rj * (y - x).abs())
                    .sum()
            })
            .collect();
        let at = |t: f64| -> Vec<f64> { a.iter().zip(b).map(|(x, y)| x + t * (y - x)).collect() };
        let (mut t, mut deepest) = (0.0f64, 0.0f64);
        loop {
            let (d, step) = self.depth_and_step(&at(t), &speeds, allowed);
            if d.is_nan() || d + allowed < resolution {
                return Err(too_deep(t, d));
            }
            deepest = deepest.max(-d);
            if t >= 1.0 {
                return Ok(deepest);
            }
            // The far end is always visited: the last step lands on it exactly.
            t = if step.is_finite() {
                (t + step).min(1.0)
            } else {
                1.0
            };
        }
    }

    /// At `q`: the minimum signed distance (m), and the largest step of the segment's
    /// parameter over which no distance can fall below −`allowed`, given the spheres'
    /// `speeds` (m per unit of the parameter): min over spheres of
    /// `(d_i + allowed) / V_i` against obstacles and `(d_ik + allowed) / (V_i + V_k)` for
    /// self-collision pairs. Obstacles are culled by bounding spheres wherever they can
    /// change neither figure.
    fn depth_and_step(&self, q: &[f64], speeds: &[f64], allowed: f64) -> (f64, f64) {
        let poses = self.robot.link_poses(&self.base, q);
        let centers = self.robot.sphere_centers_from(&poses);
        let spheres = self.robot.spheres();
        let (mut dmin, mut step) = (f64::INFINITY, f64::INFINITY);
        let ratio = |d: f64, v: f64| {
            if v > 0.0 {
                (d + allowed) / v
            } else {
                f64::INFINITY
            }
        };
        for &(i, k) in &self.self_sphere_pairs {
            let d = (centers[i] - centers[k]).norm() - spheres[i].radius - spheres[k].radius;
            dmin = dmin.min(d);
            step = step.min(ratio(d, speeds[i] + speeds[k]));
        }
        for (link, (pose, &(local, link_radius))) in poses.iter().zip(&self.link_bounds).enumerate()
        {
            if link_radius < 0.0 {
                continue;
            }
            let range = self.link_spheres[link].clone();
            let link_speed = speeds[range.clone()].iter().copied().fold(0.0, f64::max);
            let link_center = pose * nalgebra::Point3::from(local);
            for (obstacle, &(oc, or)) in self.obstacles.iter().zip(&self.obstacle_bounds) {
                let lower = (link_center.coords - oc).norm() - or - link_radius - CULL_SLACK;
                if lower >= dmin && ratio(lower, link_speed) >= step {
                    continue;
                }
                for i in range.clone().filter(|&i| spheres[i].link == link) {
                    let c = &centers[i];
                    let lower = (c - oc).norm() - or - spheres[i].radius - CULL_SLACK;
                    if lower >= dmin && ratio(lower, speeds[i]) >= step {
                        continue;
                    }
                    let d = obstacle.signed_distance(c) - spheres[i].radius;
                    dmin = dmin.min(d);
                    step = step.min(ratio(d, speeds[i]));
                }
            }
        }
        (dmin, step)
    }

    /// Every sphere's clearance at `q`.
    pub fn clearance(&self, q: &[f64]) -> Clearance {
        let poses = self.robot.link_poses(&self.base, q);
        self.clearance_from(&self.robot.sphere_centers_from(&poses))
    }

    /// Clearances from already computed world sphere centres.
    pub fn clearance_from(&self, centers: &[Vector3<f64>]) -> Clearance {
        let spheres = self.robot.spheres();
        let mut out: Vec<SphereClearance> = centers
            .iter()
            .zip(spheres)
            .enumerate()
            .map(|(k, (c, s))| {
                let (mut env, mut which) = (f64::INFINITY, None);
                for (o, obstacle) in self.obstacles.iter().enumerate() {
                    let d = obstacle.signed_distance(c) - s.radius;
                    if d < env {
                        env = d;
                        which = Some(o);
                    }
                }
                SphereClearance {
                    sphere: k,
                    link: s.link,
                    center: *c,
                    radius: s.radius,
                    environment: env,
                    obstacle: which,
                    self_collision: f64::INFINITY,
                    other_sphere: None,
                }
            })
            .collect();
        for &(i, j) in &self.self_sphere_pairs {
            let d = (centers[i] - centers[j]).norm() - spheres[i].radius - spheres[j].radius;
            for (a, b) in [(i, j), (j, i)] {
                if d < out[a].self_collision {
                    out[a].self_collision = d;
                    out[a].other_sphere = Some(b);
                }
            }
        }
        Clearance { spheres: out }
    }

    /// The sphere–obstacle and sphere–sphere pairs closer than `threshold` (m) at the
    /// given link poses and sphere centres, each a [`Contact`] (self pairs once). Links whose bounding
    /// sphere is farther than `threshold` from an obstacle skip it, so this is much
    /// cheaper than [`ArmChecker::clearance_from`] when little is near.
    pub fn contacts_within(
        &self,
        poses: &[Isometry3<f64>],
        centers: &[Vector3<f64>],
        threshold: f64,
    ) -> Vec<Contact> {
        let spheres = self.robot.spheres();
        let mut out = Vec::new();
        for (l, (bc, br)) in self.link_bounds.iter().enumerate() {
            if *br < 0.0 {
                continue;
            }
            let c = (poses[l] * nalgebra::Point3::from(*bc)).coords;
            for (o, obstacle) in self.obstacles.iter().enumerate() {
                if obstacle.signed_distance(&c) - br >= threshold {
                    continue;
                }
                for (k, s) in spheres.iter().enumerate().filter(|(_, s)| s.link == l) {
                    let d = obstacle.signed_distance(&centers[k]) - s.radius;
                    if d < threshold {
                        out.push(Contact {
                            sphere: k,
                            obstacle: Some(o),
                            other: None,
                            distance: d,
                        });
                    }
                }
            }
        }
        for &(i, j) in &self.self_sphere_pairs {
            let d = (centers[i] - centers[j]).norm() - spheres[i].radius - spheres[j].radius;
            if d < threshold {
                out.push(Contact {
                    sphere: i,
                    obstacle: None,
                    other: Some(j),
                    distance: d,
                });
            }
        }
        out
    }
}

impl ArmChecker {
    /// The gradient (per joint, m per rad or m per m) of a [`Contact`]'s signed
    /// distance at the link poses and sphere centres it was found at: the obstacle's
    /// distance gradient, or the unit vector between two self-pair spheres, through the
    /// spheres' point Jacobians.
    pub fn contact_gradient(
        &self,
        poses: &[Isometry3<f64>],
        centers: &[Vector3<f64>],
        contact: &Contact,
    ) -> Vec<f64> {
        let robot = &self.robot;
        let spheres = robot.spheres();
        let center = centers[contact.sphere];
        let j = robot.point_jacobian(poses, spheres[contact.sphere].link, &center);
        let row = match (contact.obstacle, contact.other) {
            (Some(o), _) => {
                let (_, g) = self.obstacles[o].signed_distance_and_gradient(&center);
                g.transpose() * &j
            }
            (None, Some(other)) => {
                let oc = centers[other];
                let diff = center - oc;
                let n = diff.norm();
                // Coincident centres: any direction is a subgradient.
                let u = if n > 0.0 { diff / n } else { Vector3::x() };
                let jb = robot.point_jacobian(poses, spheres[other].link, &oc);
                u.transpose() * (j - jb)
            }
            (None, None) => unreachable!("a contact is with an obstacle or a sphere"),
        };
        row.iter().copied().collect()
    }
}

/// Where [`ArmChecker::segment_penetration`] found a segment penetrating too deeply.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TooDeep {
    /// Segment parameter in [0, 1].
    pub t: f64,
    /// Penetration there (m; infinite for a non-finite configuration).
    pub penetration: f64,
}

/// A sphere closer than some threshold to an obstacle or to another robot sphere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Index into [`Robot::spheres`].
    pub sphere: usize,
    pub obstacle: Option<usize>,
    /// The other sphere of a self-collision pair.
    pub other: Option<usize>,
    /// Signed distance (m).
    pub distance: f64,
}
