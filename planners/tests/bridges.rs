//! The OMPL and Drake bridges against our native code on the same problems, and the
//! worker pool's isolation of crashing jobs. Needs the venv (`cargo xtask test`).

use std::sync::Arc;
use std::time::Duration;

use ambient_planners::bridge::gcs::{GcsConfig, GcsPlanner};
use ambient_planners::bridge::ompl::{
    maze_checkers, MotionCheck, OmplConfig, OmplPlanner, OmplPlannerKind,
};
use ambient_planners::bridge::pool::{PoolConfig, WorkerCommand, WorkerPool};
use ambient_planners::bridge::protocol::{WorkerInit, WorkerRequest};
use ambient_planners::prelude::*;
use ambient_scenes::{Maze, QuerySampler, SamplerConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const RANGE: f64 = 0.3;
const RESOLUTION: f64 = 0.01;

fn ompl_config(planner: OmplPlannerKind) -> OmplConfig {
    OmplConfig {
        planner,
        range: RANGE,
        goal_bias: 0.05,
        motion_check: MotionCheck::Exact,
        resolution: RESOLUTION,
        time_limit_s: 10.0,
    }
}

fn ompl_with(maze: &Arc<Maze>, config: &OmplConfig) -> OmplPlanner {
    let (f, motion) = maze_checkers(maze, config);
    let b = maze.bounds();
    OmplPlanner::new(&b.lower, &b.upper, f, motion, config).expect("venv with ompl")
}

fn ompl_on(maze: &Arc<Maze>, planner: OmplPlannerKind) -> OmplPlanner {
    ompl_with(maze, &ompl_config(planner))
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

#[test]
fn native_and_ompl_agree_on_200_queries() {
    let maze = Arc::new(Maze::default_maze());
    let sampler = QuerySampler::new(&maze, SamplerConfig::default());
    // Both use the same checker: our exact state and segment checks.
    let checker = MazeValidity::new(&maze);
    let b = maze.bounds();
    let si = SpaceInformation::new(BoxSpace::new(b.lower, b.upper), &checker, &checker);
    for (kind, native) in [
        (
            OmplPlannerKind::Rrt,
            &Rrt::new(RrtConfig {
                range: RANGE,
                goal_bias: 0.05,
            }) as &dyn Planner<2>,
        ),
        (
            OmplPlannerKind::RrtConnect,
            &RrtConnect::new(RrtConnectConfig {
                range: RANGE,
                ..Default::default()
            }),
        ),
    ] {
        let ompl = ompl_on(&maze, kind);
        let (mut len_native, mut len_ompl) = (Vec::new(), Vec::new());
        for i in 0..200 {
            let q = sampler.query(42, i);
            let mut rng = ChaCha8Rng::seed_from_u64(i);
            let p = native
                .solve(&si, q.start, q.goal, &Termination::default(), &mut rng)
                .unwrap_or_else(|e| panic!("native {kind:?} query {i}: {e}"));
            len_native.push(p.length());
            let s = ompl
                .solve(&q.start, &q.goal, i as u32 + 1)
                .unwrap_or_else(|e| panic!("OMPL {kind:?} query {i}: {e}"));
            let states: Vec<[f64; 2]> = s.path.iter().map(|v| [v[0], v[1]]).collect();
            assert_eq!(states[0], q.start);
            assert_eq!(*states.last().unwrap(), q.goal);
            for w in states.windows(2) {
                assert!(
                    maze.segment_is_free(w[0], w[1]),
                    "OMPL {kind:?} query {i}: segment {w:?} enters the padding"
                );
                assert!(
                    (w[0][0] - w[1][0]).hypot(w[0][1] - w[1][1]) <= RANGE + 1e-9,
                    "OMPL honours the range"
                );
            }
            assert!(s.checks > 0, "OMPL called our checker");
            len_ompl.push(Path { states }.length());
        }
        let (mn, mo) = (median(&mut len_native), median(&mut len_ompl));
        assert!(
            (mn - mo).abs() / mo < 0.10,
            "{kind:?}: median path length native {mn:.3} m vs OMPL {mo:.3} m"
        );
    }
}

#[test]
fn ompl_discrete_checking_at_a_metric_resolution_gives_exactly_valid_paths() {
    let maze = Arc::new(Maze::default_maze());
    let sampler = QuerySampler::new(&maze, SamplerConfig::default());
    let config = OmplConfig {
        motion_check: MotionCheck::Discrete,
        resolution: 0.05,
        ..ompl_config(OmplPlannerKind::Rrt)
    };
    let ompl = ompl_with(&maze, &config);
    let (mut solved, mut checks) = (0, 0);
    for i in 0..100 {
        let q = sampler.query(9, i);
        // Starts within resolution / 2 of the padding are invalid for this checker.
        let Ok(s) = ompl.solve(&q.start, &q.goal, i as u32 + 1) else {
            continue;
        };
        solved += 1;
        checks += s.checks;
        for w in s.path.windows(2) {
            assert!(maze.segment_is_free([w[0][0], w[0][1]], [w[1][0], w[1][1]]));
        }
    }
    assert!(solved > 80, "{solved}/100");
    // At 5 cm spacing a 0.3 m motion takes about 6 checks, so OMPL did the stepping.
    assert!(checks as f64 / solved as f64 > 100.0);
}

#[test]
fn ompl_is_reproducible_by_seed() {
    let maze = Arc::new(Maze::default_maze());
    let ompl = ompl_on(&maze, OmplPlannerKind::Rrt);
    let q = QuerySampler::new(&maze, SamplerConfig::default()).query(1, 1);
    let a = ompl.solve(&q.start, &q.goal, 5).unwrap();
    let b = ompl.solve(&q.start, &q.goal, 9).unwrap();
    let c = ompl.solve(&q.start, &q.goal, 5).unwrap();
    assert_eq!(a.path, c.path);
    assert_ne!(a.path, b.path);
}

#[test]
fn gcs_trajectories_are_collision_free_endpoint_exact_and_within_velocity_limits() {
    let maze = Maze::default_maze();
    let gcs = GcsPlanner::new(maze.free_boxes(), &GcsConfig::default()).expect("venv with drake");
    let sampler = QuerySampler::new(&maze, SamplerConfig::default());
    for i in 0..20 {
        let q = sampler.query(3, i);
        let s = gcs.solve(q.start, q.goal, 64).unwrap();
        let (first, last) = (s.plan.waypoint(0), s.plan.waypoint(63));
        for d in 0..2 {
            assert!(
                (first[d] - q.start[d]).abs() < 1e-6,
                "start {first:?} vs {q:?}"
            );
            assert!((last[d] - q.goal[d]).abs() < 1e-6, "goal {last:?} vs {q:?}");
        }
        // Re-check densely (≤ 5 mm apart) against the padded walls, 1 mm tolerance.
        assert!(s.dense.len() >= 2);
        for w in s.dense.windows(2) {
            assert!((w[0][0] - w[1][0]).hypot(w[0][1] - w[1][1]) <= 0.005 + 1e-9);
        }
        for p in &s.dense {
            assert!(maze.penetration_padded(*p) <= 1e-3, "query {i}: {p:?}");
        }
        // 1 m/s per axis between equally spaced waypoints, and zero speed at the ends.
        let dt = s.plan.duration() / 63.0;
        for k in 1..64 {
            let (a, b) = (s.plan.waypoint(k - 1), s.plan.waypoint(k));
            for d in 0..2 {
                assert!((b[d] - a[d]).abs() <= dt * (1.0 + 1e-3) + 1e-6);
            }
        }
        // Zero velocity at both ends: over the first and last ~1 ms the mean speed is
        // a few cm/s at most (without the end constraints GCS leaves at up to 1 m/s).
        if i < 5 {
            let fine = gcs.solve(q.start, q.goal, 4001).unwrap();
            let dt = fine.plan.duration() / 4000.0;
            let speed = |a: &[f64], b: &[f64]| (a[0] - b[0]).hypot(a[1] - b[1]) / dt;
            let v0 = speed(fine.plan.waypoint(0), fine.plan.waypoint(1));
            let v1 = speed(fine.plan.waypoint(3999), fine.plan.waypoint(4000));
            assert!(v0 < 0.1 && v1 < 0.1, "query {i}: end speeds {v0}, {v1} m/s");
        }
    }
}

#[test]
fn worker_pool_runs_ompl_in_processes_matching_in_process_results() {
    let maze = Arc::new(Maze::default_maze());
    let init = WorkerInit::Ompl {
        scene: Box::new(maze.spec().clone()),
        config: ompl_config(OmplPlannerKind::Rrt),
    };
    let cmd = WorkerCommand {
        program: env!("CARGO_BIN_EXE_ambient-bridge-worker").into(),
        args: vec![],
    };
    let pool = WorkerPool::new(
        cmd,
        &init,
        PoolConfig {
            workers: 2,
            ..PoolConfig::default()
        },
    );
    let sampler = QuerySampler::new(&maze, SamplerConfig::default());
    let jobs: Vec<WorkerRequest> = (0..20)
        .map(|i| {
            let q = sampler.query(8, i);
            WorkerRequest {
                id: i,
                start: q.start.to_vec(),
                goal: q.goal.to_vec(),
                seed: 100 + i as u32,
                horizon: 0,
                initial: Vec::new(),
            }
        })
        .collect();
    let results = pool.run(&jobs, &|| {}).unwrap();
    let local = ompl_on(&maze, OmplPlannerKind::Rrt);
    for (job, r) in jobs.iter().zip(&results) {
        let here = local.solve(&job.start, &job.goal, job.seed).unwrap();
        assert_eq!(r.as_ref().unwrap().path, here.path, "job {}", job.id);
    }
}

#[test]
fn a_crashing_worker_fails_only_its_own_job() {
    // A fake worker that aborts on odd ids and refuses even ones.
    let script = r#"read init; echo '{"status":"ready","backend":"fake"}';
while read req; do
  id=$(echo "$req" | sed 's/.*"id":\([0-9]*\).*/\1/')
  if [ $((id % 2)) -eq 1 ]; then echo "dying on $id" >&2; kill -ABRT $$; fi
  echo "{\"status\":\"failed\",\"id\":$id,\"reason\":\"no path\"}"
done"#;
    let cmd = WorkerCommand {
        program: "/bin/sh".into(),
        args: vec!["-c".into(), script.into()],
    };
    let init = WorkerInit::Gcs {
        scene: Box::new(Maze::default_maze().spec().clone()),
        config: GcsConfig::default(),
    };
    let pool = WorkerPool::new(
        cmd,
        &init,
        PoolConfig {
            workers: 2,
            job_timeout: Duration::from_secs(10),
            startup_timeout: Duration::from_secs(10),
        },
    );
    let jobs: Vec<WorkerRequest> = (0..6)
        .map(|id| WorkerRequest {
            id,
            start: vec![0.5, 0.5],
            goal: vec![4.5, 4.5],
            seed: 1,
            horizon: 64,
            initial: Vec::new(),
        })
        .collect();
    let results = pool.run(&jobs, &|| {}).unwrap();
    for (id, r) in results.iter().enumerate() {
        let e = r.as_ref().unwrap_err();
        if id % 2 == 1 {
            assert!(
                e.contains("signal") && e.contains("dying on"),
                "job {id}: {e}"
            );
        } else {
            assert_eq!(e, "no path");
        }
    }
}

#[test]
fn a_worker_that_cannot_start_is_a_setup_error() {
    let cmd = WorkerCommand {
        program: "/nonexistent/worker".into(),
        args: vec![],
    };
    let init = WorkerInit::Gcs {
        scene: Box::new(Maze::default_maze().spec().clone()),
        config: GcsConfig::default(),
    };
    let pool = WorkerPool::new(cmd, &init, PoolConfig::default());
    let job = WorkerRequest {
        id: 0,
        start: vec![0.5, 0.5],
        goal: vec![4.5, 4.5],
        seed: 1,
        horizon: 64,
        initial: Vec::new(),
    };
    let e = pool.run(&[job], &|| {}).unwrap_err().to_string();
    assert!(e.contains("/nonexistent/worker"), "{e}");
}
