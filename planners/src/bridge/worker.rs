//! The worker-process side: read a [`WorkerInit`], then answer requests on stdout.
//!
//! Any binary can serve as a worker by calling [`serve_stdio`]; the `ambient` CLI does
//! so in its hidden `bridge-worker` command, and this crate ships the
//! `ambient-bridge-worker` binary for its own tests and benchmarks.

use std::io::{BufRead, Write};
use std::os::fd::FromRawFd;
use std::sync::Arc;

use ambient_scenes::arm::ArmScene;
use ambient_scenes::Maze;

use super::drake_arm::{DrakeArm, DrakeIkConfig, DrakeKtoConfig};
use super::gcs::GcsPlanner;
use super::ompl::{maze_checkers, OmplPlanner};
use super::protocol::{WorkerInit, WorkerRequest, WorkerResponse};
use crate::trajopt::native::TrajOptConfig;

enum Backend {
    Ompl(OmplPlanner),
    Gcs(GcsPlanner),
    DrakeIk(Box<DrakeArm>, DrakeIkConfig, f64),
    DrakeKto(
        Box<DrakeArm>,
        DrakeKtoConfig,
        Box<TrajOptConfig>,
        Vec<Vec<f64>>,
    ),
}

/// Builds the backend an init message asks for.
fn build(init: WorkerInit) -> Result<Backend, String> {
    let load = |spec| Maze::from_spec(spec, "<worker init>".as_ref()).map_err(|e| e.to_string());
    match init {
        WorkerInit::Ompl { scene, config } => {
            let maze = Arc::new(load(*scene)?);
            let b = maze.bounds();
            let (f, motion) = maze_checkers(&maze, &config);
            OmplPlanner::new(&b.lower, &b.upper, f, motion, &config)
                .map(Backend::Ompl)
                .map_err(|e| e.to_string())
        }
        WorkerInit::Gcs { scene, config } => {
            let maze = load(*scene)?;
            GcsPlanner::new(maze.free_boxes(), &config)
                .map(Backend::Gcs)
                .map_err(|e| e.to_string())
        }
        WorkerInit::DrakeIk {
            scene,
            config,
            clearance,
        } => {
            let scene =
                ArmScene::from_spec(*scene, "<worker init>".as_ref()).map_err(|e| e.to_string())?;
            DrakeArm::new(&scene)
                .map(|arm| Backend::DrakeIk(Box::new(arm), config, clearance))
                .map_err(|e| e.to_string())
        }
        WorkerInit::DrakeKto {
            scene,
            config,
            trajopt,
        } => {
            trajopt.validate().map_err(|e| e.to_string())?;
            let scene =
                ArmScene::from_spec(*scene, "<worker init>".as_ref()).map_err(|e| e.to_string())?;
            let energy =
                crate::trajopt::bspline::BsplineBasis::new(trajopt.order, trajopt.control_points)
                    .energy_matrix();
            DrakeArm::new(&scene)
                .map(|arm| Backend::DrakeKto(Box::new(arm), config, trajopt, energy))
                .map_err(|e| e.to_string())
        }
    }
}

fn answer(backend: &Backend, req: WorkerRequest) -> WorkerResponse {
    let id = req.id;
    let failed = |reason: String| WorkerResponse::Failed { id, reason };
    match backend {
        Backend::Ompl(p) => match p.solve(&req.start, &req.goal, req.seed) {
            Ok(s) => WorkerResponse::Solved {
                id,
                path: s.path,
                times: Vec::new(),
                dense: Vec::new(),
                solve_time_s: s.solve_time_s,
                checks: s.checks,
            },
            Err(e) => failed(e.to_string()),
        },
        Backend::DrakeIk(arm, config, clearance) => {
            let Ok(target) = <[f64; 3]>::try_from(req.goal.as_slice()) else {
                return failed("Drake IK needs a 3-D target in `goal`".into());
            };
            match arm.solve_ik(target, *clearance, u64::from(req.seed), config) {
                // No solution is still an answer: its time counts in benchmarks.
                Ok(r) => WorkerResponse::Solved {
                    id,
                    path: r.q.into_iter().collect(),
                    times: Vec::new(),
                    dense: Vec::new(),
                    solve_time_s: r.seconds,
                    checks: r.restarts as u64,
                },
                Err(e) => failed(e.to_string()),
            }
        }
        Backend::DrakeKto(arm, config, trajopt, energy) => {
            // A wrong-sized guess aborts Drake's process: refuse it here instead.
            let dof = 7;
            if req.initial.len() != trajopt.control_points
                || req
                    .initial
                    .iter()
                    .any(|c| c.len() != dof || c.iter().any(|v| !v.is_finite()))
            {
                return failed(format!(
                    "Drake KTO needs {} finite initial control points of {dof} values",
                    trajopt.control_points
                ));
            }
            match arm.solve_kto(
                &req.initial,
                trajopt.order,
                trajopt.margin,
                trajopt.constraint_samples,
                energy,
                config,
            ) {
                Ok(r) => WorkerResponse::Solved {
                    id,
                    path: r.control_points,
                    times: Vec::new(),
                    dense: Vec::new(),
                    solve_time_s: r.cpu_s,
                    checks: u64::from(r.success),
                },
                Err(e) => failed(e.to_string()),
            }
        }
        Backend::Gcs(p) => {
            if req.start.len() != 2 || req.goal.len() != 2 || req.horizon < 2 {
                return failed("GCS needs 2-D start/goal and horizon >= 2".into());
            }
            match p.solve(
                [req.start[0], req.start[1]],
                [req.goal[0], req.goal[1]],
                req.horizon,
            ) {
                Ok(s) => WorkerResponse::Solved {
                    id,
                    path: (0..s.plan.len())
                        .map(|k| s.plan.waypoint(k).to_vec())
                        .collect(),
                    times: s.plan.times().to_vec(),
                    dense: s.dense.iter().map(|p| p.to_vec()).collect(),
                    solve_time_s: s.solve_time_s,
                    checks: 0,
                },
                Err(e) => failed(e.to_string()),
            }
        }
    }
}

/// Serves the protocol on stdin/stdout until stdin closes; returns the exit code.
///
/// The protocol keeps the original stdout to itself: fd 1 is pointed at stderr, so
/// prints from C++ or Python cannot corrupt it.
pub fn serve_stdio() -> i32 {
    // SAFETY: dup/dup2 on the process's own standard descriptors; the duplicate is
    // owned by the File below and nothing else uses it.
    let mut out = unsafe {
        let fd = libc::dup(1);
        if fd < 0 || libc::dup2(2, 1) < 0 {
            return 3;
        }
        std::fs::File::from_raw_fd(fd)
    };
    let mut send = |r: &WorkerResponse| -> bool {
        let line = serde_json::to_string(r).expect("responses serialise");
        writeln!(out, "{line}").and_then(|_| out.flush()).is_ok()
    };
    let stdin = std::io::stdin();
    let mut lines = stdin.lock().lines();
    let init = match lines.next() {
        Some(Ok(l)) => l,
        _ => return 2,
    };
    let backend = match serde_json::from_str::<WorkerInit>(&init)
        .map_err(|e| format!("bad init message: {e}"))
        .and_then(build)
    {
        Ok(b) => b,
        Err(reason) => {
            send(&WorkerResponse::Fatal { reason });
            return 2;
        }
    };
    let name = match backend {
        Backend::Ompl(_) => "ompl",
        Backend::Gcs(_) => "gcs",
        Backend::DrakeIk(..) => "drake_ik",
        Backend::DrakeKto(..) => "drake_kto",
    };
    if !send(&WorkerResponse::Ready {
        backend: name.into(),
    }) {
        return 2;
    }
    for line in lines {
        let Ok(line) = line else { return 2 };
        let resp = match serde_json::from_str::<WorkerRequest>(&line) {
            Ok(req) => answer(&backend, req),
            Err(e) => WorkerResponse::Fatal {
                reason: format!("bad request: {e}"),
            },
        };
        if !send(&resp) {
            return 2;
        }
    }
    0
}
