//! Start/goal sampling for the arm, as the paper: draw an end-effector target in one of
//! four classes (shelf cavity, bin interior, near an object, free space) with equal
//! probability, then solve IK for it with the scene's clearance.

use nalgebra::Vector3;
use rand::Rng;
use serde::{Deserialize, Serialize};

use super::ik::{self, IkConfig};
use super::scene::{ArmScene, TargetClass};
use crate::seed::derived_rng;

/// Free-space targets keep at least this distance (m) from every obstacle, so that the
/// class means "out in the open".
pub const FREE_SPACE_MARGIN: f64 = 0.05;

/// Query sampler parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArmQueryConfig {
    /// Target points tried per query end before the end's class is redrawn.
    pub targets_per_end: usize,
    /// Spacing (rad, Euclidean in joint space) of the straight-segment check.
    pub segment_resolution: f64,
    pub ik: IkConfig,
}

impl Default for ArmQueryConfig {
    fn default() -> Self {
        Self {
            targets_per_end: 10,
            segment_resolution: 1.0 / 32.0,
            ik: IkConfig::default(),
        }
    }
}

/// One end of a query.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct QueryEnd {
    pub q: Vec<f64>,
    pub class: TargetClass,
    /// The sampled end-effector target (world, m).
    pub target: [f64; 3],
    /// ‖FK_pos(q) − target‖ (m).
    pub position_error: f64,
    /// Signed distance at q (m).
    pub clearance: f64,
}

/// A start/goal pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmQuery {
    pub start: Vec<f64>,
    pub goal: Vec<f64>,
    pub start_end: QueryEnd,
    pub goal_end: QueryEnd,
    /// Whether the straight joint-space segment start→goal is collision-free at
    /// `segment_resolution`.
    pub straight_line_free: bool,
}

/// A target point of `class` in `scene`, or `None` if the scene has no such volume (or
/// no free-space point was found in 100 draws).
pub fn sample_target<R: Rng>(
    scene: &ArmScene,
    class: TargetClass,
    rng: &mut R,
) -> Option<Vector3<f64>> {
    let pois = scene.points_of_interest(class);
    if pois.is_empty() {
        return None;
    }
    for _ in 0..100 {
        let poi = pois[rng.gen_range(0..pois.len())];
        let u = [
            rng.gen_range(-1.0..=1.0),
            rng.gen_range(-1.0..=1.0),
            rng.gen_range(-1.0..=1.0),
        ];
        let p = poi.point_at(u);
        if class != TargetClass::FreeSpace {
            return Some(p);
        }
        if scene
            .checker()
            .obstacles()
            .iter()
            .all(|o| o.signed_distance(&p) >= FREE_SPACE_MARGIN)
        {
            return Some(p);
        }
    }
    None
}

/// Whether the straight joint-space segment a→b is free, checked at configurations at
/// most `resolution` apart (both ends included).
pub fn segment_is_free(scene: &ArmScene, a: &[f64], b: &[f64], resolution: f64) -> bool {
    let len = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt();
    let n = ((len / resolution).ceil() as usize).max(1);
    let configs: Vec<Vec<f64>> = (0..=n)
        .map(|k| {
            let t = k as f64 / n as f64;
            a.iter().zip(b).map(|(x, y)| x + t * (y - x)).collect()
        })
        .collect();
    let batch = super::batch::BatchChecker::new(scene.checker());
    batch.is_free_many(&configs).into_iter().all(|f| f)
}

/// Samples one query end: class uniform over the classes the scene has, then target
/// points until IK succeeds.
pub fn sample_end<R: Rng>(scene: &ArmScene, cfg: &ArmQueryConfig, rng: &mut R) -> Option<QueryEnd> {
    let classes: Vec<TargetClass> = TargetClass::ALL
        .into_iter()
        .filter(|c| !scene.points_of_interest(*c).is_empty())
        .collect();
    if classes.is_empty() {
        return None;
    }
    for _ in 0..20 {
        let class = classes[rng.gen_range(0..classes.len())];
        for _ in 0..cfg.targets_per_end {
            let Some(p) = sample_target(scene, class, rng) else {
                break;
            };
            if let Some(sol) = ik::solve(scene.checker(), &p, scene.clearance(), &cfg.ik, rng) {
                return Some(QueryEnd {
                    q: sol.q,
                    class,
                    target: p.into(),
                    position_error: sol.position_error,
                    clearance: sol.clearance,
                });
            }
        }
    }
    None
}

/// `n` queries from `seed`; query i draws from its own stream, so any prefix of a
/// longer run is the same.
///
/// ```no_run
/// use ambient_scenes::arm::{queries::{sample_queries, ArmQueryConfig}, ArmScene};
/// let scene = ArmScene::default_shelf();
/// let qs = sample_queries(&scene, 4, 0, &ArmQueryConfig::default());
/// assert_eq!(qs.len(), 4);
/// ```
pub fn sample_queries(
    scene: &ArmScene,
    n: usize,
    seed: u64,
    cfg: &ArmQueryConfig,
) -> Vec<ArmQuery> {
    (0..n as u64)
        .filter_map(|i| sample_query(scene, seed, i, cfg))
        .collect()
}

/// Query `index` of the stream `seed`, or `None` if no end could be found.
pub fn sample_query(
    scene: &ArmScene,
    seed: u64,
    index: u64,
    cfg: &ArmQueryConfig,
) -> Option<ArmQuery> {
    let mut rng = derived_rng(seed, &[0xA4, index]);
    let start_end = sample_end(scene, cfg, &mut rng)?;
    let goal_end = sample_end(scene, cfg, &mut rng)?;
    let straight = segment_is_free(scene, &start_end.q, &goal_end.q, cfg.segment_resolution);
    Some(ArmQuery {
        start: start_end.q.clone(),
        goal: goal_end.q.clone(),
        start_end,
        goal_end,
        straight_line_free: straight,
    })
}
