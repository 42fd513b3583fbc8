//! A pool of worker processes answering bridge queries in parallel.
//!
//! Each pool thread owns one child process. A child that dies (a C++ abort inside
//! Drake, say) or overruns the job timeout fails that one job, is replaced, and the run
//! goes on; results come back in job order.

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use super::protocol::{WorkerInit, WorkerRequest, WorkerResponse};
use super::BridgeError;

/// How to start a worker process: a program and its arguments.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkerCommand {
    pub program: PathBuf,
    pub args: Vec<String>,
}

impl WorkerCommand {
    /// This executable with `args`, for binaries that serve as their own workers.
    pub fn current_exe(args: &[&str]) -> std::io::Result<Self> {
        Ok(Self {
            program: std::env::current_exe()?,
            args: args.iter().map(|s| s.to_string()).collect(),
        })
    }
}

/// Pool parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct PoolConfig {
    /// Worker processes (≥ 1); each holds its own interpreter.
    pub workers: usize,
    /// A job running longer than this is killed and failed.
    pub job_timeout: Duration,
    /// Longest wait for a new worker to report ready (imports included).
    pub startup_timeout: Duration,
}

impl Default for PoolConfig {
    fn default() -> Self {
        Self {
            workers: std::thread::available_parallelism().map_or(2, |n| n.get()),
            job_timeout: Duration::from_secs(60),
            startup_timeout: Duration::from_secs(180),
        }
    }
}

/// A solved job.
#[derive(Debug, Clone, PartialEq)]
pub struct Solved {
    pub path: Vec<Vec<f64>>,
    pub times: Vec<f64>,
    pub dense: Vec<Vec<f64>>,
    pub solve_time_s: f64,
    pub checks: u64,
}

/// A job's outcome: the solution, or why it failed.
pub type JobResult = Result<Solved, String>;

/// Runs [`WorkerRequest`]s on worker processes.
pub struct WorkerPool {
    command: WorkerCommand,
    init: String,
    config: PoolConfig,
}

struct Worker {
    child: Child,
    stdin: ChildStdin,
    lines: Receiver<String>,
    stderr_tail: Arc<Mutex<VecDeque<String>>>,
}

impl Worker {
    fn spawn(pool: &WorkerPool) -> Result<Self, BridgeError> {
        let mut child = Command::new(&pool.command.program)
            .args(&pool.command.args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| {
                BridgeError::Worker(format!(
                    "cannot start {}: {e}",
                    pool.command.program.display()
                ))
            })?;
        let stdout = child.stdout.take().expect("piped");
        let stderr = child.stderr.take().expect("piped");
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let stderr_tail = Arc::new(Mutex::new(VecDeque::new()));
        let tail = stderr_tail.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                // nanobind reports its interned objects at every interpreter exit.
                if line.contains("nanobind: leaked") || line.starts_with(" - leaked") {
                    continue;
                }
                tracing::debug!(target: "ambient::worker", "{line}");
                let mut t = tail.lock().expect("stderr tail lock");
                if t.len() == 8 {
                    t.pop_front();
                }
                t.push_back(line);
            }
        });
        let mut w = Worker {
            stdin: child.stdin.take().expect("piped"),
            child,
            lines,
            stderr_tail,
        };
        w.send(&pool.init)
            .map_err(|e| BridgeError::Worker(format!("worker init: {e}")))?;
        match w.recv(pool.config.startup_timeout) {
            Ok(WorkerResponse::Ready { .. }) => Ok(w),
            Ok(WorkerResponse::Fatal { reason }) => Err(BridgeError::Worker(reason)),
            Ok(other) => Err(BridgeError::Worker(format!("unexpected {other:?}"))),
            Err(e) => {
                let why = w.death_note(&e);
                w.kill();
                Err(BridgeError::Worker(format!(
                    "worker failed to start: {why}"
                )))
            }
        }
    }

    fn send(&mut self, line: &str) -> std::io::Result<()> {
        writeln!(self.stdin, "{line}")?;
        self.stdin.flush()
    }

    fn recv(&self, timeout: Duration) -> Result<WorkerResponse, RecvTimeoutError> {
        loop {
            let line = self.lines.recv_timeout(timeout)?;
            if let Ok(r) = serde_json::from_str(&line) {
                return Ok(r);
            }
            tracing::warn!("ignoring unparsable worker line: {line}");
        }
    }

    /// Why the worker stopped answering, with the end of its stderr.
    fn death_note(&mut self, e: &RecvTimeoutError) -> String {
        let status = match e {
            RecvTimeoutError::Timeout => "timed out".to_string(),
            RecvTimeoutError::Disconnected => {
                // Give the reaper a moment: stdout closes just before exit.
                std::thread::sleep(Duration::from_millis(50));
                match self.child.try_wait() {
                    Ok(Some(s)) => format!("worker exited ({s})"),
                    _ => "worker closed its output".to_string(),
                }
            }
        };
        let tail: Vec<String> = self
            .stderr_tail
            .lock()
            .expect("stderr tail lock")
            .iter()
            .cloned()
            .collect();
        if tail.is_empty() {
            status
        } else {
            format!("{status}; last stderr: {}", tail.join(" | "))
        }
    }

    fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl WorkerPool {
    /// A pool whose workers are started with `command` and set up by `init`.
    pub fn new(command: WorkerCommand, init: &WorkerInit, config: PoolConfig) -> Self {
        Self {
            command,
            init: serde_json::to_string(init).expect("init serialises"),
            config,
        }
    }

    /// Runs every job, calling `on_done` after each, and returns outcomes in job order.
    ///
    /// Fails as a whole only when no worker can be started at all (a missing venv, a
    /// bad scene): that is a set-up error, not a failed query.
    pub fn run(
        &self,
        jobs: &[WorkerRequest],
        on_done: &(dyn Fn() + Sync),
    ) -> Result<Vec<JobResult>, BridgeError> {
        let next = AtomicUsize::new(0);
        let results: Mutex<Vec<Option<JobResult>>> = Mutex::new(vec![None; jobs.len()]);
        let fatal: Mutex<Option<BridgeError>> = Mutex::new(None);
        let stop = AtomicBool::new(false);
        let n = self.config.workers.max(1).min(jobs.len().max(1));
        std::thread::scope(|s| {
            for _ in 0..n {
                s.spawn(|| {
                    let mut worker: Option<Worker> = None;
                    while !stop.load(Ordering::Relaxed) {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= jobs.len() {
                            break;
                        }
                        if worker.is_none() {
                            match Worker::spawn(self) {
                                Ok(w) => worker = Some(w),
                                Err(e) => {
                                    stop.store(true, Ordering::Relaxed);
                                    fatal.lock().expect("lock").get_or_insert(e);
                                    break;
                                }
                            }
                        }
                        let w = worker.as_mut().expect("worker started");
                        let outcome = self.run_one(w, &jobs[i]);
                        if outcome.as_ref().is_err_and(|(_, dead)| *dead) {
                            if let Some(mut w) = worker.take() {
                                w.kill();
                            }
                        }
                        results.lock().expect("lock")[i] = Some(outcome.map_err(|(e, _)| e));
                        on_done();
                    }
                    if let Some(mut w) = worker {
                        drop(w.stdin);
                        let _ = w.child.wait();
                    }
                });
            }
        });
        if let Some(e) = fatal.into_inner().expect("lock") {
            return Err(e);
        }
        Ok(results
            .into_inner()
            .expect("lock")
            .into_iter()
            .map(|r| r.expect("every job ran"))
            .collect())
    }

    /// One job; the error's flag says whether the worker must be replaced.
    fn run_one(&self, w: &mut Worker, job: &WorkerRequest) -> Result<Solved, (String, bool)> {
        let line = serde_json::to_string(job).expect("request serialises");
        if let Err(e) = w.send(&line) {
            return Err((format!("worker input closed: {e}"), true));
        }
        match w.recv(self.config.job_timeout) {
            Ok(WorkerResponse::Solved {
                id,
                path,
                times,
                dense,
                solve_time_s,
                checks,
            }) if id == job.id => Ok(Solved {
                path,
                times,
                dense,
                solve_time_s,
                checks,
            }),
            Ok(WorkerResponse::Failed { id, reason }) if id == job.id => Err((reason, false)),
            Ok(other) => Err((format!("unexpected worker answer {other:?}"), true)),
            Err(e) => Err((w.death_note(&e), true)),
        }
    }
}
