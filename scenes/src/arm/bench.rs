//! Measurements behind `ambient bench arm-collision` and `ambient bench ik`
//! (docs/BENCHMARKS.md): collision checks per second on one core, and native IK time
//! and success per target class.

use rand::{Rng, SeedableRng};
use serde::Serialize;
use std::time::Instant;

use super::batch::{BatchChecker, LANES};
use super::ik::{self, IkConfig};
use super::queries::sample_target;
use super::scene::{ArmScene, TargetClass};

/// Collision-check throughput over a set of scenes (one thread).
#[derive(Debug, Clone, Serialize)]
pub struct CollisionThroughput {
    /// Configurations checked per timed pass.
    pub configs: usize,
    /// Fraction of them free.
    pub free_fraction: f64,
    /// f64 reference path, one configuration at a time (configs/s).
    pub scalar_f64_per_s: f64,
    /// Batched path, one configuration per block (configs/s).
    pub batched_single_per_s: f64,
    /// Batched path, blocks of 8 independent configurations, a label per lane
    /// (configs/s).
    pub batched_each_per_s: f64,
    /// Batched path, blocks of 8, answering "does any collide" as a motion validator
    /// does (configs/s).
    pub batched_any_per_s: f64,
    /// Whether the AVX2 kernel ran.
    pub avx2: bool,
}

/// Times every path on `per_scene` uniform random configurations (within the joint
/// limits) in each scene; `seed` fixes the configurations. Each rate is the median of
/// `repeats` timed passes after one untimed pass.
pub fn collision_throughput(
    scenes: &[ArmScene],
    per_scene: usize,
    seed: u64,
    repeats: usize,
) -> CollisionThroughput {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let work: Vec<(BatchChecker, Vec<Vec<f64>>)> = scenes
        .iter()
        .map(|s| {
            let r = s.robot();
            let qs = (0..per_scene)
                .map(|_| {
                    (0..r.dof())
                        .map(|i| rng.gen_range(r.lower()[i]..=r.upper()[i]))
                        .collect()
                })
                .collect();
            (BatchChecker::new(s.checker()), qs)
        })
        .collect();
    let total = scenes.len() * per_scene;
    let time = |f: &mut dyn FnMut() -> usize| {
        let n = f(); // warm-up
        let mut t: Vec<f64> = (0..repeats.max(1))
            .map(|_| {
                let start = Instant::now();
                std::hint::black_box(f());
                start.elapsed().as_secs_f64()
            })
            .collect();
        t.sort_by(f64::total_cmp);
        (n, t[t.len() / 2])
    };
    let (free, t_scalar) = time(&mut || {
        scenes
            .iter()
            .zip(&work)
            .map(|(s, (_, qs))| qs.iter().filter(|q| s.checker().is_free(q)).count())
            .sum()
    });
    let (_, t_single) = time(&mut || {
        work.iter()
            .map(|(b, qs)| {
                qs.iter()
                    .filter(|q| b.is_free_block(&[q.as_slice()])[0])
                    .count()
            })
            .sum()
    });
    let (_, t_each) = time(&mut || {
        work.iter()
            .map(|(b, qs)| b.is_free_many(qs).into_iter().filter(|f| *f).count())
            .sum()
    });
    let (_, t_any) = time(&mut || {
        work.iter()
            .map(|(b, qs)| {
                qs.chunks(LANES)
                    .filter(|c| {
                        let refs: Vec<&[f64]> = c.iter().map(|q| q.as_slice()).collect();
                        b.any_collision_block(&refs)
                    })
                    .count()
            })
            .sum()
    });
    let rate = |t: f64| total as f64 / t;
    CollisionThroughput {
        configs: total,
        free_fraction: free as f64 / total as f64,
        scalar_f64_per_s: rate(t_scalar),
        batched_single_per_s: rate(t_single),
        batched_each_per_s: rate(t_each),
        batched_any_per_s: rate(t_any),
        avx2: work.first().is_some_and(|(b, _)| b.uses_avx2()),
    }
}

/// Native IK on one class of targets.
#[derive(Debug, Clone, Serialize)]
pub struct IkClassResult {
    pub class: TargetClass,
    pub targets: usize,
    pub solved: usize,
    /// Total solver time over all targets divided by the solved ones (ms).
    pub ms_per_solved: f64,
    /// Median time of a solved target (ms).
    pub median_ms: f64,
}

/// The targets the IK benchmark uses: `per_class` points of each class from `seed`.
pub fn ik_targets(scene: &ArmScene, per_class: usize, seed: u64) -> Vec<(TargetClass, [f64; 3])> {
    let mut out = Vec::new();
    for (c, class) in TargetClass::ALL.into_iter().enumerate() {
        let mut rng = crate::seed::derived_rng(seed, &[0x1B, c as u64]);
        for _ in 0..per_class {
            if let Some(p) = sample_target(scene, class, &mut rng) {
                out.push((class, p.into()));
            }
        }
    }
    out
}

/// Runs native IK on `targets` (as from [`ik_targets`]); returns per-class results and
/// each target's solution (or `None`).
pub fn native_ik(
    scene: &ArmScene,
    targets: &[(TargetClass, [f64; 3])],
    config: &IkConfig,
    seed: u64,
) -> (Vec<IkClassResult>, Vec<Option<Vec<f64>>>) {
    // (class, solve time in ms, solved)
    let mut times: Vec<(TargetClass, f64, bool)> = Vec::new();
    let mut solutions = Vec::new();
    for (k, (class, p)) in targets.iter().enumerate() {
        let mut rng = crate::seed::derived_rng(seed, &[0x1C, k as u64]);
        let t = Instant::now();
        let sol = ik::solve(
            scene.checker(),
            &(*p).into(),
            scene.clearance(),
            config,
            &mut rng,
        );
        let dt = t.elapsed().as_secs_f64() * 1e3;
        times.push((*class, dt, sol.is_some()));
        solutions.push(sol.map(|s| s.q));
    }
    let results = TargetClass::ALL
        .into_iter()
        .filter_map(|class| {
            let mine: Vec<&(TargetClass, f64, bool)> =
                times.iter().filter(|(c, _, _)| *c == class).collect();
            if mine.is_empty() {
                return None;
            }
            let total: f64 = mine.iter().map(|(_, t, _)| t).sum();
            let mut solved: Vec<f64> = mine
                .iter()
                .filter(|(_, _, ok)| *ok)
                .map(|(_, t, _)| *t)
                .collect();
            solved.sort_by(f64::total_cmp);
            Some(IkClassResult {
                class,
                targets: mine.len(),
                solved: solved.len(),
                ms_per_solved: if solved.is_empty() {
                    f64::INFINITY
                } else {
                    total / solved.len() as f64
                },
                median_ms: solved.get(solved.len() / 2).copied().unwrap_or(f64::NAN),
            })
        })
        .collect();
    (results, solutions)
}
